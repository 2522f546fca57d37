"""Render the generated blocks of README.md and docs/**/*.md from the committed artefacts.

Each generated block sits between ``<!-- table:NAME -->`` and ``<!-- /table:NAME -->``;
NAME is a key of ``TABLES`` (the renderers live in ``tools/readme/``: register a new one
with ``@table("NAME")``, a function of the figures folder returning markdown, or with
``include("NAME", "file.md")`` for a markdown table an experiment writes). Every renderer
has exactly one block over all pages; everything between the markers is replaced.

    python tools/render_readme.py            # rewrite the pages
    python tools/render_readme.py --check    # exit 1 (and show a diff) if any would change

``tests/project/test_readme.py`` runs the check on every page, so a number that disagrees with the
committed artefacts fails the tests. Only committed inputs are read (``results/`` is not
committed: its summaries reach ``figures/table_<experiment>_summary.csv`` through the
workflow rule ``table_summary``).
"""

from __future__ import annotations

import argparse
import difflib
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from readme import *  # noqa: E402, F403  (BLOCK, TABLES, render, pct_above, ... for the tests)
from readme import FIGURES, ROOT, RenderError, pages, render_pages  # noqa: E402


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--check", action="store_true", help="exit 1 if any page would change")
    ap.add_argument("--root", type=Path, default=ROOT, help="the repository (README.md, docs/)")
    ap.add_argument("--figures", type=Path, default=FIGURES)
    args = ap.parse_args(argv)
    old = {str(p.relative_to(args.root)): p.read_text() for p in pages(args.root)}
    try:
        new = render_pages(old, args.figures)
    except RenderError as exc:
        print(f"render_readme: {exc}", file=sys.stderr)
        return 2
    changed = [page for page in old if new[page] != old[page]]
    if args.check:
        for page in changed:
            sys.stdout.writelines(
                difflib.unified_diff(
                    old[page].splitlines(True),
                    new[page].splitlines(True),
                    f"{page} (committed)",
                    f"{page} (from figures/)",
                )
            )
        return 1 if changed else 0
    for page in changed:
        (args.root / page).write_text(new[page])
    return 0


if __name__ == "__main__":
    sys.exit(main())
