"""Shared fixtures: a small but faithful Example 1 (25 x 25 RBFs, fewer samples and runs),
and the ``slow`` marker: ``python -m pytest -m "not slow"`` runs the fast tests only.

A test is slow when it uses one of :data:`SLOW_FIXTURES` (each solves a program or runs a
pipeline), lives in one of :data:`SLOW_MODULES`, is an nbval notebook cell, or is marked
``@pytest.mark.slow`` itself.
"""

from pathlib import Path

import numpy as np
import pytest

from pfnav.control.feedback import FeedbackData
from pfnav.learning.operators import TransferOperatorEstimator
from pfnav.program.solve import solve
from pfnav.workflow.pipeline import problem_for, run_closed_loop
from pfnav.workflow.scenario import Scenario, load_config
from pfnav.world.dynamics import generate_snapshots

#: fixtures that solve a program or run a pipeline (seconds each, idle machine)
SLOW_FIXTURES = {
    "example1",
    "example1_closed_loop",
    "tiny_results",
    "tiny_curvature",
    "fast_cfg",
    "small_penalty_problem",
    "integrator_ops",
}
#: modules (paths below tests/) whose tests plan on terrains or run cvxpy references /
#: snakemake throughout
SLOW_MODULES = {
    "cli/test_cli.py",
    "learning/test_nsdmd.py",
    "maps/test_terrain_io.py",
    "workflow/test_workflow.py",
}
TESTS = Path(__file__).resolve().parent


def check_packages(path: Path) -> None:
    """Stop the session on a test file below tests/ in a folder without ``__init__.py``: it
    would be imported by its bare name, which another folder's file of that name shadows."""
    for folder in path.parents:
        if folder == TESTS.parent:
            return
        if not (folder / "__init__.py").is_file():
            raise pytest.UsageError(
                f"{path.relative_to(TESTS.parent)} lies in {folder.relative_to(TESTS.parent)}/, "
                "which has no __init__.py; expected every folder below tests/ to be a package"
            )


def pytest_collection_modifyitems(config, items):
    for item in items:
        path = Path(str(item.fspath)).resolve()
        if TESTS in path.parents:
            check_packages(path)
        if (
            path.suffix == ".ipynb"
            or (TESTS in path.parents and path.relative_to(TESTS).as_posix() in SLOW_MODULES)
            or SLOW_FIXTURES & set(getattr(item, "fixturenames", ()))
        ):
            item.add_marker(pytest.mark.slow)


SMALL = {
    "data": {"n_samples": 20000},
    "program": {"compare_unconstrained": False},
    "simulation": {"n_trajectories": 24},
}


@pytest.fixture(scope="session")
def example1_config():
    return load_config(experiment="single_integrator", overrides=SMALL)


@pytest.fixture(scope="session")
def example1(example1_config):
    """Scenario, operators, problem and solution of the small Example 1."""
    cfg = example1_config
    sc = Scenario.from_config(cfg, "single_integrator")
    data = generate_snapshots(sc.dynamics, sc.domain, cfg["data"]["n_samples"], 0.01, seed=0)
    ops = TransferOperatorEstimator(sc.basis).fit(data).model_
    problem = problem_for(cfg, sc, ops)
    solution = solve(problem)
    return {
        "cfg": cfg,
        "scenario": sc,
        "data": data,
        "operators": ops,
        "problem": problem,
        "solution": solution,
    }


@pytest.fixture(scope="session")
def example1_closed_loop(example1):
    e = example1
    data = FeedbackData.of(e["solution"], e["problem"])
    return run_closed_loop(e["cfg"], e["scenario"], data)


@pytest.fixture
def rng():
    return np.random.default_rng(12345)
