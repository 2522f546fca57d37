"""The OMPL baseline (pfnav.baselines.ompl_planners) and its experiment (issue 12).

Analytic cases (curvature of arcs, bilinear grid, the objective on straight motions, the
optimum on a constant map), contract tests of the planner (valid, reaches, respects the
turning radius), bad input, and a tiny end-to-end run of the experiment on Example 2.
Skipped, with the reason, only when the package ``ompl`` is not importable.
"""

import math

import numpy as np
import pandas as pd
import pytest

import pfnav.baselines.ompl_planners as po
from pfnav.errors import InputError
from pfnav.io import save_npz_atomic, write_json_atomic
from pfnav.workflow.pipeline import initial_states
from pfnav.workflow.scenario import Scenario, load_config
from pfnav.world.sets import Box, Disc


def test_missing_ompl_is_reported_by_package_name(monkeypatch):
    monkeypatch.setattr(po, "OMPL_IMPORT_ERROR", ImportError("No module named 'ompl'"))
    with pytest.raises(po.OMPLUnavailableError, match=r"dubins_planners.*'ompl'.*ompl==2\.0\.1"):
        po.require_ompl()


def test_heading_curvature_is_exact_on_arcs_and_zero_on_lines():
    R = 0.25
    s = np.linspace(0, 1.0, 101)  # arc length
    th = s / R
    arc = np.column_stack([R * np.sin(th), R * (1 - np.cos(th)), th])
    np.testing.assert_allclose(po.heading_curvature(arc), 1 / R, rtol=1e-12)
    line = np.column_stack([s, 2 * s, np.full_like(s, math.atan2(2, 1))])
    np.testing.assert_array_equal(po.heading_curvature(line), 0.0)
    spin = np.array([[0.0, 0.0, 0.0], [0.0, 0.0, 0.5]])  # a turn on the spot
    assert po.heading_curvature(spin)[0] == np.inf
    with pytest.raises(InputError, match=r"\(K, 3\)"):
        po.heading_curvature(np.zeros((4, 2)))


def test_bilinear_grid_reproduces_a_bilinear_map_exactly():
    def b(p):
        return 1 + 0.1 * p[:, 0] + 0.2 * p[:, 1] + 0.01 * p[:, 0] * p[:, 1]

    grid = po.BilinearGrid(b, (-3, 9, -3, 9), 0.37)
    pts = np.random.default_rng(0).uniform(-3, 9, (500, 2))
    np.testing.assert_allclose(grid(pts), b(pts), rtol=0, atol=1e-12)


needs_ompl = pytest.mark.skipif(
    po.OMPL_IMPORT_ERROR is not None,
    reason=f"the Python package ompl ({po.OMPL_REQUIREMENT}) is not importable: {po.OMPL_IMPORT_ERROR}",
)
SEED = 5  # OMPL's seed is process-wide: every planner in this test process uses it


def _affine(p):
    p = np.atleast_2d(p)
    return 0.5 + 0.1 * p[:, 0]


def _box(lo=-3.0, hi=9.0):
    return Box([lo, lo, -np.pi], [hi, hi, np.pi], (2,))


@needs_ompl
def test_objective_is_the_line_integral_of_b_not_the_length():
    """A straight Dubins motion from (0, 0) to (3, 0): ∫ (0.5 + 0.1 x) dx = 1.95 exactly
    (the trapezoid rule is exact on an affine map); the length would be 3."""
    planner = po.OMPLCarPlanner("dubins", 0.25, "rrtconnect", seed=SEED).fit(
        _box(), Disc([6.0, 6.0], 1.0), [], _affine
    )
    space, obj = planner._ompl["space"], planner._ompl["obj"]
    a, b = space.allocState(), space.allocState()
    a.setXY(0.0, 0.0)
    a.setYaw(0.0)
    b.setXY(3.0, 0.0)
    b.setYaw(0.0)
    assert obj.motionCost(a, b).value() == pytest.approx(1.95, rel=1e-9)


def _zero_inside(target, base):
    def b(p):
        p = np.atleast_2d(p)
        return np.where(target.contains(p), 0.0, base(p))

    return b


@needs_ompl
def test_bitstar_finds_the_straight_line_on_a_constant_map():
    """No obstacle, b = 0.4 outside the goal disc and 0 inside, the car pointing at the
    disc: the optimum is the straight segment to the disc, cost 0.4 (D - r)."""
    target = Disc([6.0, 0.0], 1.0)
    b = _zero_inside(target, lambda p: np.full(p.shape[0], 0.4))
    planner = po.OMPLCarPlanner("dubins", 0.25, "bitstar", budget=1.0, seed=SEED).fit(
        _box(-3, 9), target, [], b
    )
    res = planner.plan([0.0, 0.0, 0.0])
    assert res.exact
    from pfnav.baselines.path_metrics import line_integral

    cost = line_integral(res.states[:, :2], b)
    optimum = 0.4 * (6.0 - 1.0)
    assert optimum - 1e-6 <= cost <= 1.05 * optimum


@needs_ompl
@pytest.mark.parametrize("planner_name", ["rrtconnect", "bitstar"])
@pytest.mark.parametrize("space", ["dubins", "reeds_shepp"])
def test_paths_are_valid_reach_the_goal_and_keep_the_turning_radius(planner_name, space):
    target, obstacle = Disc([0.0, 0.0], 1.0), Disc([3.0, 4.0], 1.0)
    margin, radius = 0.7, 0.25
    planner = po.OMPLCarPlanner(
        space, radius, planner_name, budget=1.0, seed=SEED, obstacle_margin=margin
    ).fit(_box(), target, [obstacle], _zero_inside(target, _affine))
    res = planner.plan([5.5, 7.5, -2.2])  # heading roughly at Xu5
    assert res.exact and res.status == "Exact solution"
    st = res.states
    np.testing.assert_allclose(st[0], [5.5, 7.5, -2.2], atol=1e-12)
    assert target.contains(st[-1:])[0] and not np.any(target.contains(st[:-1]))
    # validity is checked every 0.05 m: between checks a curve can cut the inflated disc
    # by at most 0.05**2 / (8 * 1.7) < 2e-4 m
    assert np.all(obstacle.distance_to_centre(st) > obstacle.radius + margin - 2e-4)
    assert np.all((st[:, :2] >= -3) & (st[:, :2] <= 9))
    steps = np.linalg.norm(np.diff(st[:, :2], axis=0), axis=1)
    assert steps.max() <= 1.05 * 0.01  # sampled about sample_step apart
    if space == "dubins":  # forward only: the curvature never exceeds 1 / radius
        assert po.heading_curvature(st).max() <= (1 / radius) * (1 + 1e-6)
        forward = np.cos(st[:-1, 2]) * np.diff(st[:, 0]) + np.sin(st[:-1, 2]) * np.diff(st[:, 1])
        assert forward.min() > 0


@needs_ompl
def test_an_exhausted_budget_is_a_counted_failure():
    target = Disc([0.0, 0.0], 1.0)
    planner = po.OMPLCarPlanner("dubins", 0.25, "bitstar", budget=1e-4, seed=SEED).fit(
        _box(), target, [Disc([3.0, 4.0], 1.0)], _affine
    )
    res = planner.plan([5.5, 7.5, 0.0])
    assert not res.exact
    assert res.states.shape[1] == 3


@needs_ompl
def test_bad_input_is_named():
    target = Disc([0.0, 0.0], 1.0)
    with pytest.raises(InputError, match="planner 'astar'"):
        po.OMPLCarPlanner(planner="astar", seed=SEED).fit(_box(), target, [], _affine)
    with pytest.raises(InputError, match="budget = -1"):
        po.OMPLCarPlanner(budget=-1, seed=SEED).fit(_box(), target, [], _affine)
    with pytest.raises(InputError, match="state_space 'se3'"):
        po.OMPLCarPlanner(state_space="se3", seed=SEED).fit(_box(), target, [], _affine)
    planner = po.OMPLCarPlanner(seed=SEED, obstacle_margin=0.5).fit(
        _box(), target, [Disc([3.0, 4.0], 1.0)], _affine
    )
    with pytest.raises(InputError, match=r"inside the obstacle .* radius 1.5"):
        planner.plan([3.0, 5.4, 0.0])
    with pytest.raises(InputError, match="outside the domain"):
        planner.plan([10.0, 0.0, 0.0])
    with pytest.raises(InputError, match="already uses seed 5"):
        po.seed_ompl(SEED + 1)


# -- the experiment, tiny --------------------------------------------------------------------
def _tiny_config(n_starts):
    cfg = load_config()
    cfg["dubins_planners"]["n_starts"] = n_starts
    cfg["dubins_planners"]["seed"] = SEED
    return cfg


@pytest.mark.slow
@needs_ompl
def test_experiment_end_to_end_on_example_2(tmp_path):
    """Two starts per run with RRT-Connect; the starts are pfnav's closed-loop starts; a
    pfnav results directory holding the same paths scores exactly like the OMPL rows."""
    from pfnav.experiments import dubins_planners as dp

    cfg = _tiny_config(2)
    csvs, npzs, pfnav_dirs = {}, {}, {}
    for run in dp.RUNS:
        spec = dp.job_spec(cfg, run, "rrtconnect", 0.5)
        assert "basis" not in spec["cfg"] and "program" not in spec["cfg"]
        key = (run, "rrtconnect", 0.5)
        csvs[key], npzs[key] = tmp_path / f"{run}.csv", tmp_path / f"{run}.npz"
        per = dp.plan_job(spec, npzs[key], csvs[key])
        sc = Scenario.from_config(cfg[run], run)
        starts = initial_states(cfg[run], sc)[:2]
        np.testing.assert_array_equal(per[["x1", "x2", "heading"]].to_numpy(), starts)
        assert per["reached"].all() and not per["collided"].any()
        if run == "dubins_curvature":  # the same curvature bound as pfnav's program
            assert per["max_curvature"].max() <= 4.0 * (1 + 1e-6)
        assert spec["turning_radius"] == (0.25 if run == "dubins_curvature" else 0.05)
        assert spec["obstacle_margin"] == cfg[run]["program"]["obstacle_margin"]
        # a fake pfnav results directory holding the same paths (NaN-padded, as pfnav's)
        paths = dp.load_paths(npzs[key])
        K = max(p.shape[0] for p in paths)
        states = np.full((len(paths), K, 3), np.nan)
        for i, p in enumerate(paths):
            states[i, : p.shape[0]] = p
        d = tmp_path / f"pfnav_{run}"
        save_npz_atomic(d / "trajectories.npz", states=states)
        pd.DataFrame({"reached": per["reached"]}).to_csv(d / "metrics.csv", index=False)
        secs = {"snapshots": 1.0, "operators": 2.0, "solve": 3.0, "simulate": 4.0, "total": 10.0}
        write_json_atomic(d / "summary.json", {"seconds": secs})
        solution = {"solution": {}, "seconds": 3.0}
        if run == "dubins":  # a second solve without gamma (Fig. 3) is taken out of the seconds
            solution["unconstrained"] = {"timings": {"assemble": 0.5, "cvxpy_total": 1.5}}
        write_json_atomic(d / "solution.json", solution)
        pfnav_dirs[run] = d
    # the binding rows read their own folders the same way (here: the same fake runs)
    table = dp.save_table(cfg, csvs, pfnav_dirs, tmp_path / "table.csv", pfnav_dirs)
    assert list(table.columns) == list(dp.TABLE_COLUMNS)
    assert len(table) == 6 and (table["n_starts"] == 2).all()
    for run in dp.RUNS:
        rows = table[table["run"] == run].set_index("planner")
        for col in ("n_reached", "median_int_b_ds", "p90_int_b_ds", "median_length"):
            for pf in ("pfnav", "pfnav_binding"):
                assert rows.loc[pf, col] == pytest.approx(rows.loc["rrtconnect", col], rel=1e-12)
        second_solve = 2.0 if run == "dubins" else 0.0
        assert rows.loc["pfnav", "seconds_total"] == pytest.approx(10.0 - second_solve)
        assert rows.loc["pfnav", "seconds_one_start"] == pytest.approx(6.0 - second_solve + 2.0)
    dp.save_fig(cfg | {"dubins_planners": {**cfg["dubins_planners"], "figure": {
        "starts": [0, 1], "budget": 0.5}}}, npzs, tmp_path / "table.csv", pfnav_dirs,
        tmp_path / "fig.png", pfnav_dirs)  # fmt: skip
    assert (tmp_path / "fig.png").stat().st_size > 10_000


@needs_ompl
def test_failures_count_as_infinitely_bad_in_the_table(tmp_path):
    from pfnav.experiments import dubins_planners as dp

    cfg = _tiny_config(2)
    spec = dp.job_spec(cfg, "dubins_curvature", "bitstar", 1e-4)
    key = ("dubins_curvature", "bitstar", 1e-4)
    per = dp.plan_job(spec, tmp_path / "j.npz", tmp_path / "j.csv")
    assert len(per) == 2 and not per["reached"].any()
    table = dp.planner_table(cfg, {key: tmp_path / "j.csv"}, {})
    row = table.iloc[0]
    assert row["n_starts"] == 2 and row["n_reached"] == 0
    assert row["median_int_b_ds"] == np.inf and row["p90_int_b_ds"] == np.inf


def test_job_spec_rejects_unknown_runs_and_planners():
    from pfnav.experiments import dubins_planners as dp

    cfg = _tiny_config(None)
    with pytest.raises(InputError, match="run 'astar'"):
        dp.job_spec(cfg, "astar", "bitstar", 1.0)
    with pytest.raises(InputError, match="planner 'prmstar' is not in"):
        dp.job_spec(cfg, "dubins", "prmstar", 1.0)
