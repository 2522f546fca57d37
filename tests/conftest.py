"""Shared fixtures: a small but faithful Example 1 (25 x 25 RBFs, fewer samples and runs)."""

import numpy as np
import pytest

from pfnav.dynamics import generate_snapshots
from pfnav.operators import TransferOperatorEstimator
from pfnav.pipeline import problem_for, run_closed_loop
from pfnav.program import solve
from pfnav.scenario import Scenario, load_config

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
    return run_closed_loop(e["cfg"], e["scenario"], e["solution"].v, e["solution"].w)


@pytest.fixture
def rng():
    return np.random.default_rng(12345)
