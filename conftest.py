"""Test-session set-up shared by the unit tests and the nbval notebook tests.

Notebooks read ``PFNAV_OVERRIDES`` (small configurations from tests/notebook_overrides.yaml)
and ``PFNAV_RESULTS`` (a temporary folder, removed at the end of the session), so that
``pytest`` executes every notebook quickly and never touches the workflow's ``results/``.
"""

import json
import os
import shutil
import tempfile
from pathlib import Path

import yaml

os.environ.setdefault("MPLBACKEND", "Agg")
_overrides = Path(__file__).parent / "tests" / "notebook_overrides.yaml"
os.environ["PFNAV_OVERRIDES"] = json.dumps(yaml.safe_load(_overrides.read_text()) or {})
_RESULTS = tempfile.mkdtemp(prefix="pfnav-nbval-")
os.environ["PFNAV_RESULTS"] = _RESULTS


def pytest_unconfigure(config):
    shutil.rmtree(_RESULTS, ignore_errors=True)
