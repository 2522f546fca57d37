"""The pipeline's artefacts: complete, deterministic, and never half-written."""

import json

import numpy as np
import pytest

from pfnav.errors import InfeasibleProblemError
from pfnav.pipeline import artefacts, run_experiment, stage_snapshots, stage_solution
from pfnav.scenario import load_config, merge

FAST = {
    "data": {"n_samples": 8000},
    "program": {"compare_unconstrained": False, "gamma": None},
    "simulation": {"n_trajectories": 4, "t_max": 3.0},
}


@pytest.fixture(scope="module")
def fast_cfg():
    return load_config(experiment="single_integrator", overrides=FAST)


def test_summary_has_the_documented_keys(tmp_path, fast_cfg):
    summary = run_experiment(fast_cfg, tmp_path, "t")
    for key in [
        "n_trajectories",
        "n_reached",
        "n_collided",
        "max_abs_u",
        "control_bound",
        "gamma",
        "traversability_predicted",
        "traversability_simulated",
        "solver_status",
        "seconds",
    ]:
        assert key in summary
    assert set(summary["seconds"]) >= {"snapshots", "operators", "solve", "simulate"}
    assert all(p.exists() for p in artefacts(tmp_path).values())


def test_same_config_same_numbers(tmp_path, fast_cfg):
    a = run_experiment(fast_cfg, tmp_path / "a", "a")
    b = run_experiment(fast_cfg, tmp_path / "b", "b")
    for key in ["traversability_predicted", "traversability_simulated", "n_reached"]:
        assert a[key] == b[key]


def test_infeasible_solve_leaves_no_artefact(tmp_path, fast_cfg):
    cfg = merge(fast_cfg, {"program": {"gamma": 1e-4}})
    a = artefacts(tmp_path)
    stage_snapshots(cfg, a["snapshots"])
    from pfnav.pipeline import stage_operators

    stage_operators(cfg, a["snapshots"], a["operators"])
    with pytest.raises(InfeasibleProblemError):
        stage_solution(cfg, a["operators"], a["solution"], a["solution_json"])
    assert not a["solution"].exists() and not a["solution_json"].exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["operators.npz", "snapshots.npz"]


def test_config_file_holds_every_experiment():
    cfg = load_config()
    assert "single_integrator" in cfg
    si = cfg["single_integrator"]
    assert si["basis"]["shape"] == [25, 25] and si["program"]["gamma"] == 0.6
    assert si["data"]["dt"] == 0.01
    json.dumps(cfg)  # plain data only


def test_unknown_experiment_is_named():
    from pfnav.errors import InputError

    with pytest.raises(InputError, match="experiment 'nope' is not in"):
        load_config(experiment="nope")


def test_snapshot_seed_comes_from_config(tmp_path, fast_cfg):
    d1 = stage_snapshots(fast_cfg, tmp_path / "a.npz")
    d2 = stage_snapshots(merge(fast_cfg, {"seed": 1}), tmp_path / "b.npz")
    assert not np.array_equal(d1.x, d2.x)


@pytest.mark.parametrize(
    "domain",
    [
        {"lower": [-3, -3, -3], "upper": [9, 9, 3]},  # the paper's [-3, 3] heading box
        {"lower": [-3, -3, -3.14159], "upper": [9, 9, 3.14159], "periodic": []},
    ],
)
def test_dubins_heading_must_wrap_a_full_turn(domain):
    from pfnav.dynamics import DubinsCar
    from pfnav.errors import InputError
    from pfnav.scenario import domain_from_config

    with pytest.raises(InputError, match="coordinate 2 of dubins is an angle"):
        domain_from_config({"dynamics": {"kind": "dubins"}, "domain": domain}, DubinsCar())
