"""``python -m pfnav``: the command line (see :mod:`pfnav.cli`)."""

import sys

from pfnav.cli import main

sys.exit(main())
