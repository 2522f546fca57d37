"""Test-session set-up shared by the unit tests and the nbval notebook tests.

The notebooks only load and show the workflow's artefacts. When the session collects them,
it first computes those artefacts for a small configuration: the repository's config with
tests/notebook_overrides.yaml merged in, validated by the config schema, written to a
temporary folder (``config.yaml``) together with the artefacts (``results/``), by the same
stage functions the workflow's rules call. The notebooks then read ``PFNAV_CONFIG`` and
``PFNAV_RESULTS`` pointing there, and the folder is removed at the end of the session, so
``pytest`` never touches the workflow's ``results/``.
"""

import os
import shutil
import sys
import tempfile
import time
from pathlib import Path

import yaml

ROOT = Path(__file__).resolve().parent
OVERRIDES = ROOT / "tests" / "notebook_overrides.yaml"
os.environ.setdefault("MPLBACKEND", "Agg")
_WORKDIR = Path(tempfile.mkdtemp(prefix="pfnav-nbval-"))


def small_config() -> dict:
    """The repository's config with the notebook overrides merged in (validated)."""
    from pfnav.workflow.config_schema import validate_config
    from pfnav.workflow.scenario import load_config, merge

    return validate_config(merge(load_config(), yaml.safe_load(OVERRIDES.read_text()) or {}))


def build_notebook_artefacts(workdir: Path) -> dict:
    """Every artefact the notebooks read, for the small config, under ``workdir/results``
    (the stage functions of the workflow's rules, in their dependency order)."""
    from pfnav.experiments import astar, dubins, nsdmd_table, terrains
    from pfnav.workflow.pipeline import run_experiment

    cfg = small_config()
    (workdir / "config.yaml").write_text(yaml.safe_dump(cfg, sort_keys=False))
    results = workdir / "results"
    seconds = {}
    for name in ("single_integrator", *dubins.RUNS):
        t0 = time.perf_counter()
        run_experiment(cfg[name], results / name, name)
        seconds[name] = time.perf_counter() - t0
    t0 = time.perf_counter()
    astar.run_comparison(cfg["astar"], results / "astar")
    seconds["astar"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    example = cfg[cfg["nsdmd_timing"]["example1"]["experiment"]]
    nsdmd_table.run_all(cfg["nsdmd_timing"], example, results / "nsdmd_timing")
    seconds["nsdmd_timing"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    cwd = os.getcwd()
    os.chdir(ROOT)  # terrain files are named relative to the repository, as in the workflow
    try:
        terrains.run_all(cfg["terrains"], results / "terrains")
    finally:
        os.chdir(cwd)
    seconds["terrains"] = time.perf_counter() - t0
    return seconds


def pytest_collection_finish(session):
    if session.config.option.collectonly or not any(
        str(item.fspath).endswith(".ipynb") for item in session.items
    ):
        return
    seconds = build_notebook_artefacts(_WORKDIR)
    # notebooks that show committed workflow artefacts (06) read the repository's figures/
    (_WORKDIR / "figures").symlink_to(ROOT / "figures")
    print(
        "\n[conftest] notebook artefacts (small config) built in "
        + ", ".join(f"{k} {v:.0f} s" for k, v in seconds.items()),
        file=sys.stderr,
    )
    os.environ["PFNAV_CONFIG"] = str(_WORKDIR / "config.yaml")
    os.environ["PFNAV_RESULTS"] = str(_WORKDIR / "results")


def pytest_unconfigure(config):
    shutil.rmtree(_WORKDIR, ignore_errors=True)
