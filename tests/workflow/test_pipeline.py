"""The pipeline's artefacts: complete, deterministic, and never half-written."""

import json

import numpy as np
import pytest

from pfnav.errors import InfeasibleProblemError
from pfnav.io import read_json
from pfnav.workflow.names import STAGE_KEYS, STAGES, stage_config
from pfnav.workflow.pipeline import (
    artefacts,
    load_results,
    run_experiment,
    stage_operators,
    stage_simulation,
    stage_snapshots,
    stage_solution,
)
from pfnav.workflow.scenario import Scenario, load_config, merge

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
    from pfnav.workflow.pipeline import stage_operators

    stage_operators(cfg, a["snapshots"], a["operators"])
    with pytest.raises(InfeasibleProblemError):
        stage_solution(cfg, a["operators"], a["solution"], a["solution_json"])
    assert not a["solution"].exists() and not a["solution_json"].exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["operators.npz", "snapshots.npz"]


def test_every_pipeline_experiment_builds_its_scenario():
    """Each experiment section of the committed config is plain data (it survives a JSON
    round trip unchanged: Snakemake hashes params) and builds a Scenario whose basis has
    the configured shape."""
    cfg = load_config()
    assert json.loads(json.dumps(cfg)) == cfg
    pipeline_sections = [k for k, v in cfg.items() if "program" in v and "basis" in v]
    assert {"single_integrator", "astar", "dubins", "dubins_curvature"} <= set(pipeline_sections)
    for name in pipeline_sections:
        sc = Scenario.from_config(cfg[name], name)
        assert sc.basis.shape == tuple(cfg[name]["basis"]["shape"])
        assert sc.dynamics.state_dim == len(cfg[name]["domain"]["lower"])


def _run_stage(stage, cfg, d):
    """One stage into folder ``d`` (inputs from the earlier stages' files there)."""
    a = artefacts(d)
    if stage == "snapshots":
        stage_snapshots(cfg, a["snapshots"])
    elif stage == "operators":
        stage_operators(cfg, a["snapshots"], a["operators"])
    elif stage == "solution":
        stage_solution(cfg, a["operators"], a["solution"], a["solution_json"])
    else:
        stage_simulation(
            cfg,
            *(a[k] for k in ("snapshots", "operators", "solution", "solution_json")),
            *(a[k] for k in ("trajectories", "metrics", "summary")),
        )


def _stage_outputs(cfg, d, restrict):
    """Run the four stages (each on ``stage_config(cfg, stage)`` if ``restrict``) into
    ``d``; return every artefact's content without its timings."""
    for stage in STAGES:
        _run_stage(stage, stage_config(cfg, stage) if restrict else cfg, d)
    a = artefacts(d)
    out = {}
    for key in ("snapshots", "operators", "solution", "trajectories"):
        with np.load(a[key]) as f:
            out[key] = {k: f[k] for k in f.files if not _is_measurement(k)}
    for key in ("solution_json", "summary"):
        out[key] = _without_timings(read_json(a[key]))
    out["metrics"] = a["metrics"].read_text()
    return out


def _is_measurement(key: str) -> bool:
    """Timings and memory (pfnav.profiling) differ run to run; every other value must not."""
    return any(w in key for w in ("seconds", "timings", "profile", "peak_", "stages"))


def _without_timings(rec):
    if isinstance(rec, dict):
        return {k: _without_timings(v) for k, v in rec.items() if not _is_measurement(k)}
    return rec


def _assert_same(a, b, where="artefacts"):
    if isinstance(a, dict):
        assert set(a) == set(b), where
        for k in a:
            _assert_same(a[k], b[k], f"{where}.{k}")
    elif isinstance(a, np.ndarray):
        assert np.array_equal(a, b, equal_nan=a.dtype.kind == "f"), where
    elif isinstance(a, float) and np.isnan(a):
        assert np.isnan(b), where
    else:
        assert a == b, where


class RecordingDict(dict):
    """A config section that records which of its top-level keys are read."""

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        self.read = set()

    def __getitem__(self, key):
        self.read.add(key)
        return super().__getitem__(key)

    def get(self, key, default=None):
        self.read.add(key)
        return super().get(key, default)

    def __contains__(self, key):
        self.read.add(key)
        return super().__contains__(key)


@pytest.mark.parametrize("stage", STAGES)
def test_each_stage_reads_only_its_stage_keys(stage, fast_cfg, tmp_path):
    """Given a config that records its reads, a stage reads no top-level key beyond
    ``STAGE_KEYS[stage]`` (else Snakemake would not rerun it when that key changes)."""
    assert set(stage_config(fast_cfg, stage)) == set(STAGE_KEYS[stage]) & set(fast_cfg)
    for earlier in STAGES[: STAGES.index(stage)]:
        _run_stage(earlier, fast_cfg, tmp_path)
    cfg = RecordingDict(fast_cfg)
    _run_stage(stage, cfg, tmp_path)
    assert cfg.read, "the recording config saw no read"
    assert cfg.read <= set(STAGE_KEYS[stage]), sorted(cfg.read - set(STAGE_KEYS[stage]))


def test_stages_on_their_stage_config_write_what_the_whole_section_writes(tmp_path, fast_cfg):
    """Run on ``stage_config(cfg, stage)`` alone, every stage writes exactly what it writes
    from the whole section: no stage falls back to a default for a key it was not given."""
    restricted = _stage_outputs(fast_cfg, tmp_path / "restricted", restrict=True)
    full = _stage_outputs(fast_cfg, tmp_path / "full", restrict=False)
    _assert_same(restricted, full)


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
    from pfnav.errors import InputError
    from pfnav.workflow.scenario import domain_from_config
    from pfnav.world.dynamics import DubinsCar

    with pytest.raises(InputError, match="coordinate 2 of dubins is an angle"):
        domain_from_config({"dynamics": {"kind": "dubins"}, "domain": domain}, DubinsCar())


def test_scene_from_reuses_the_owners_snapshots_and_operators(tmp_path, fast_cfg):
    """run_experiment honours scene_from as the rules do: the owner's snapshots and
    operators (results/<owner>/), none of its own, and the same solution as a run that
    computes that (equal) scene itself; without the owner's artefacts it stops, naming them."""
    from pfnav.errors import InputError

    reuser = merge(fast_cfg, {"scene_from": "owner"})
    with pytest.raises(InputError, match=r"scene_from='owner' but .*owner/snapshots\.npz"):
        run_experiment(reuser, tmp_path / "reuser", "reuser")
    assert not (tmp_path / "reuser").exists()
    run_experiment(fast_cfg, tmp_path / "owner", "owner")
    owner = artefacts(tmp_path / "owner")
    stamps = {k: owner[k].stat().st_mtime_ns for k in ("snapshots", "operators")}
    summary = run_experiment(reuser, tmp_path / "reuser", "reuser")
    mine = artefacts(tmp_path / "reuser")
    assert not mine["snapshots"].exists() and not mine["operators"].exists()
    assert {k: owner[k].stat().st_mtime_ns for k in stamps} == stamps
    with np.load(mine["solution"]) as f, np.load(owner["solution"]) as g:
        np.testing.assert_array_equal(f["v"], g["v"])
    assert (
        summary["traversability_simulated"]
        == read_json(owner["summary"])["traversability_simulated"]
    )
    # an explicit scene folder, and scene_dir without scene_from is a mistake
    other = run_experiment(reuser, tmp_path / "elsewhere" / "r", "r", scene_dir=tmp_path / "owner")
    assert other["traversability_predicted"] == summary["traversability_predicted"]
    with pytest.raises(InputError, match="has no scene_from"):
        run_experiment(fast_cfg, tmp_path / "x", "x", scene_dir=tmp_path / "owner")


def test_backend_comparison_runs_an_experiment_that_shares_its_owners_scene(tmp_path, fast_cfg):
    """A backend run replaces the operators, so an experiment with scene_from (its owner's
    operators) is run on its own folder (results/backends/<experiment>/<backend>), not
    stopped for the owner's artefacts there (the bug a --forceall run met on
    dubins_curvature)."""
    from pfnav.experiments.backend_comparison import backend_config, run_backend

    reuser = merge(fast_cfg, {"scene_from": "owner"})
    entry = {"operators": dict(fast_cfg["operators"])}
    assert "scene_from" not in backend_config(reuser, entry)
    summary = run_backend(reuser, entry, tmp_path / "reuser" / "backend", "reuser/backend")
    own = artefacts(tmp_path / "reuser" / "backend")
    assert own["snapshots"].exists() and own["operators"].exists()
    assert summary["n_trajectories"] == fast_cfg["simulation"]["n_trajectories"]


def test_backend_run_never_reuses_an_earlier_runs_artefacts(tmp_path, fast_cfg):
    """A rerun (the workflow reruns on a changed config) recomputes every stage: the
    workflow declares only summary.json, and a stale solution left in the folder was reused
    with the new config's closed loop (run_experiment now starts every run from nothing)."""
    from pfnav.experiments.backend_comparison import run_backend

    entry = {"operators": dict(fast_cfg["operators"])}
    folder = tmp_path / "backend"
    run_backend(fast_cfg, entry, folder, "b")
    a = artefacts(folder)
    with np.load(a["solution"]) as f:
        v_first = f["v"].copy()
    stale = {k: a[k].stat().st_mtime_ns for k in ("snapshots", "operators", "solution")}
    a["summary"].unlink()  # what snakemake does before it reruns the job
    other = merge(fast_cfg, {"seed": 1})
    run_backend(other, entry, folder, "b")
    assert all(a[k].stat().st_mtime_ns != t for k, t in stale.items())
    with np.load(a["solution"]) as f:
        assert not np.allclose(f["v"], v_first)


def test_a_distance_row_run_reports_the_same_quantity_predicted_and_simulated(tmp_path):
    """Example 2's reversing car with the gamma row per distance (program.traversability_per,
    pfnav.program.gamma_row), by policy iteration and the value feedback on a coarse chain:
    solution.json says which row ``traversability`` is, and the closed loop's
    ``traversability_simulated`` is that row's quantity, ∫ b ds / v_ref + time_weight ∫ b dt
    per trajectory, below the prediction as the time row's is."""
    small = {
        "data": {"n_samples": 20000},
        "basis": {"shape": [12, 12, 8]},
        "program": {
            "gamma": None,
            "gamma_over_min": 1.2,
            "compare_unconstrained": False,
            "traversability_per": "distance",
            "time_weight": 0.05,
        },
        "simulation": {"n_trajectories": 20, "feedback": "value"},
    }
    cfg = load_config(experiment="dubins", overrides=small)
    cfg["program"]["solver_options"] = {"via": "policy_iteration"}  # not Clarabel's tol_feas
    summary = run_experiment(cfg, tmp_path, "dubins")
    record = read_json(tmp_path / "solution.json")
    row = {"traversability_per": "distance", "reference_speed": 3.0, "time_weight": 0.05}
    assert record["solution"]["gamma_row"] == row
    assert summary["traversability_per"] == "distance"
    m = load_results(tmp_path)["metrics"]
    by_hand = (m["int_b_ds"] / 3.0 + 0.05 * m["int_b_dt"]).mean()
    assert summary["traversability_simulated"] == pytest.approx(by_hand, rel=1e-12)
    assert summary["n_reached"] == 20
    # on this coarse chain the prediction is above the closed loop for either row (0.543
    # predicted / 0.374 simulated with the time row, 0.486 / 0.330 per distance: the value
    # feedback's paths do not spread as the chain's mass does)
    pred, sim = summary["traversability_predicted"], summary["traversability_simulated"]
    assert 0.6 * pred < sim <= pred
    assert summary["sound"]
