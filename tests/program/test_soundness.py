"""Tests of the soundness check (pfnav.program.soundness) against analytic geodesic distances."""

import math

import numpy as np
import pandas as pd
import pytest

from pfnav.baselines.grid_planners import grid_optimum
from pfnav.baselines.path_metrics import line_integral
from pfnav.control.simulate import simulate
from pfnav.errors import InputError
from pfnav.program.soundness import (
    check_scenario,
    cost_ratio_fmm,
    geodesic_distance,
    lower_bound,
    max_speed,
    soundness_report,
)
from pfnav.world.dynamics import DubinsCar, SingleIntegrator
from pfnav.world.sets import Box, Disc
from pfnav.world.terrain import GaussianHills, sample_on_grid

EXTENT = (0.0, 10.0, 0.0, 10.0)
B0 = 0.7


def constant(x):
    return np.full(np.atleast_2d(x).shape[0], B0)


def disc_distance(points, centre, radius):
    """Analytic T on a constant map: B0 (|x - c| - r), zero inside the disc."""
    return B0 * np.maximum(np.hypot(points[:, 0] - centre[0], points[:, 1] - centre[1]) - radius, 0)


def wrapped_distance(p, c, o, R):
    """Shortest Euclidean path length from p to the point c around the disc (o, R)."""
    p, c, o = (np.asarray(v, dtype=float) for v in (p, c, o))
    a, b = np.linalg.norm(p - o), np.linalg.norm(c - o)
    angle = math.acos(np.dot(p - o, c - o) / (a * b))
    arc = angle - math.acos(R / a) - math.acos(R / b)
    if arc <= 0:  # the straight segment clears the disc
        return float(np.linalg.norm(p - c))
    return math.sqrt(a * a - R * R) + math.sqrt(b * b - R * R) + R * arc


@pytest.fixture(scope="module")
def points():
    return np.random.default_rng(0).uniform(0, 10, (3000, 2))


def test_constant_map_disc_target_is_analytic_and_bounded_below(points):
    target = Disc((2.0, 5.0), 1.0)
    field = geodesic_distance(constant, EXTENT, target, (), 201)
    exact = disc_distance(points, target.centre, target.radius)
    lower = field.lower_at(points)
    assert np.all(lower <= exact + 1e-12)
    # conservative by no more than the subtracted grid error plus one cell of interpolation
    h = 10 / 200
    assert np.all(lower >= exact - field.grid_error - 2 * B0 * h)
    assert np.max(np.abs(field.estimate_at(points) - exact)) < 0.01 * B0 * 10


def test_lower_bound_converges_with_the_grid(points):
    target = Disc((2.0, 5.0), 1.0)
    exact = disc_distance(points, target.centre, target.radius)
    gaps = [
        np.max(exact - geodesic_distance(constant, EXTENT, target, (), n).lower_at(points))
        for n in (51, 101, 201)
    ]
    assert gaps[0] > gaps[1] > gaps[2] > 0


@pytest.mark.parametrize("p", [(8.0, 5.0), (8.0, 6.0), (7.5, 4.2), (9.0, 5.0), (6.2, 3.0)])
def test_wrapping_around_a_disc_obstacle_is_analytic(p):
    target, obstacle = Disc((2.0, 5.0), 1.0), Disc((5.0, 5.0), 1.0)
    field = geodesic_distance(constant, EXTENT, target, (obstacle,), 201)
    # the path to the disc target is the path to its centre less its radius
    exact = B0 * (wrapped_distance(p, target.centre, obstacle.centre, obstacle.radius) - 1.0)
    x = np.array([p])
    assert field.lower_at(x)[0] <= exact
    assert field.lower_at(x)[0] >= exact - field.grid_error - 2 * B0 * 0.05  # two spacings
    assert field.estimate_at(x)[0] == pytest.approx(exact, rel=0.01)
    # without the obstacle the distance is the straight one, shorter behind it
    free = geodesic_distance(constant, EXTENT, target, (), 201)
    assert free.estimate_at(x)[0] == pytest.approx(disc_distance(x, (2, 5), 1)[0], rel=0.01)


def test_lower_bound_is_below_an_admissible_path_on_a_hilly_map():
    """On a non-constant map the grid optimum's path, scored exactly, bounds T from above."""
    hills = GaussianHills(((3.0, 5.0), (6.0, 3.0)), (1.0, -0.8), (1.2, 1.5), EXTENT)
    target, obstacle = Disc((1.5, 1.5), 0.8), Disc((5.0, 5.5), 0.8)
    field = geodesic_distance(hills, EXTENT, target, (obstacle,), 201)
    shape = (101, 101)
    g1, g2 = np.meshgrid(np.linspace(0, 10, 101), np.linspace(0, 10, 101), indexing="ij")
    blocked = np.hypot(g1 - 5.0, g2 - 5.5) <= 0.8 + 0.15  # the path's chords stay clear
    values = sample_on_grid(hills, EXTENT, shape)
    for start in ([8.5, 8.5], [9.0, 2.0], [2.0, 9.0], [6.0, 7.5]):
        path = grid_optimum(values, EXTENT, start, target.centre, target.radius, blocked=blocked)
        assert path.reached
        upper = line_integral(path.path, hills)
        t_low = field.lower_at(np.array([start]))[0]
        assert 0 < t_low <= upper
        assert t_low >= 0.85 * upper  # and a useful bound, not a trivial one


def test_straight_line_closed_loops_at_full_speed_respect_the_bound():
    """Single integrator driven diagonally at |u_j| = L (speed L sqrt 2) and a Dubins car
    driven straight at u1 = L1: simulated int b dt >= the lower bound, and close to it."""
    target = Disc((2.0, 2.0), 1.0)
    field = geodesic_distance(constant, EXTENT, target, (), 201)
    L = 0.8
    t = np.linspace(-0.3, 0.3, 9)
    x0 = np.column_stack([6 + t, 6 - t])  # lines of slope 1 that hit the target disc
    v_max = max_speed("single_integrator", [L, L])
    res = simulate(
        SingleIntegrator(),
        lambda x: np.full((x.shape[0], 2), -L),
        x0,
        domain=Box([0, 0], [10, 10]),
        target=target,
        traversability=constant,
        dt=0.01,
        t_max=20,
    )
    assert res.metrics["reached"].all()
    per_start = field.lower_at(x0) / v_max
    assert np.all(per_start <= res.metrics["int_b_dt"].to_numpy())
    assert np.all(per_start >= 0.97 * res.metrics["int_b_dt"].to_numpy())
    assert lower_bound(field, x0, v_max) <= res.metrics["int_b_dt"].mean()

    heading = np.arctan2(2 - x0[:, 1], 2 - x0[:, 0])
    xd = np.column_stack([x0, heading])
    res_d = simulate(
        DubinsCar(),
        lambda x: np.column_stack([np.full(x.shape[0], L), np.zeros(x.shape[0])]),
        xd,
        domain=Box([0, 0, -np.pi], [10, 10, np.pi], (2,)),
        target=target,
        traversability=constant,
        dt=0.01,
        t_max=20,
    )
    v_d = max_speed("dubins", [L, 3.0])
    per_start_d = field.lower_at(xd) / v_d
    assert np.all(per_start_d <= res_d.metrics["int_b_dt"].to_numpy())
    assert np.all(per_start_d >= 0.97 * res_d.metrics["int_b_dt"].to_numpy())
    ratios = cost_ratio_fmm(res_d.metrics, xd, field)
    assert np.allclose(ratios, 1.0, atol=0.01)  # a straight run is the optimum


def test_max_speed_of_each_vehicle():
    assert max_speed("single_integrator", [1.0, 1.0]) == pytest.approx(math.sqrt(2))
    assert max_speed("single_integrator", [3.0, 4.0]) == pytest.approx(5.0)
    assert max_speed("dubins", [3.0, 10.0]) == 3.0
    with pytest.raises(InputError, match="control_bound None"):
        max_speed("dubins", None)
    with pytest.raises(InputError, match="expected two positive"):
        max_speed("single_integrator", [1.0, -1.0])
    with pytest.raises(InputError, match="'linear'"):
        max_speed("linear", [1.0, 1.0])


def test_soundness_report_flags_and_warns_below_the_threshold(capsys):
    ok = soundness_report(1.0, 0.8)
    assert ok == {"lower_bound": 0.8, "relaxation_ratio": 1.25, "sound": True}
    assert capsys.readouterr().err == ""
    bad = soundness_report(0.071, 1.0)
    assert bad["relaxation_ratio"] == pytest.approx(0.071) and bad["sound"] is False
    assert "warning" in capsys.readouterr().err
    assert soundness_report(0.9, 1.0)["sound"] is True  # the threshold itself is sound
    assert soundness_report(0.5, 0.0)["relaxation_ratio"] == math.inf
    with pytest.raises(InputError, match="predicted"):
        soundness_report(float("nan"), 1.0)


def test_cost_ratio_ignores_unreached_and_checks_its_input():
    target = Disc((2.0, 2.0), 1.0)
    field = geodesic_distance(constant, EXTENT, target, (), 101)
    starts = np.array([[8.0, 2.0], [2.0, 8.0]])
    metrics = pd.DataFrame({"int_b_ds": [B0 * 5 * 1.2, 1.0], "reached": [True, False]})
    ratio = cost_ratio_fmm(metrics, starts, field)
    assert ratio[0] == pytest.approx(1.2, rel=0.01) and np.isnan(ratio[1])
    with pytest.raises(InputError, match="int_b_ds"):
        cost_ratio_fmm(metrics.drop(columns="int_b_ds"), starts, field)
    with pytest.raises(InputError, match="one per row"):
        cost_ratio_fmm(metrics, starts[:1], field)


def test_bad_grids_are_input_errors():
    with pytest.raises(InputError, match="cells"):
        geodesic_distance(constant, EXTENT, Disc((2, 2), 1.0), (), 2)
    with pytest.raises(InputError, match="holds no node"):
        geodesic_distance(constant, EXTENT, Disc((20, 20), 1.0), (), 51)
    with pytest.raises(InputError, match="negative"):
        geodesic_distance(lambda x: -constant(x), EXTENT, Disc((2, 2), 1.0), (), 51)
    with pytest.raises(InputError, match="v_max"):
        lower_bound(geodesic_distance(constant, EXTENT, Disc((2, 2), 1.0), (), 51), [[5, 5]], 0)


def test_check_scenario_fields_for_a_summary(capsys):
    from pfnav.workflow.random_scenarios import random_scenario
    from pfnav.workflow.scenario import Scenario, load_config

    cfg = random_scenario("dubins", 0, load_config(experiment="suite"))
    sc = Scenario.from_config(cfg)
    none = check_scenario(sc, None, cells=81, h0_samples=500)
    assert none["v_max"] == 3.0 and none["sound"] is False and math.isnan(none["relaxation_ratio"])
    assert capsys.readouterr().err == ""  # no solution: nothing to warn about
    low = check_scenario(sc, 0.5 * none["lower_bound"], cells=81, h0_samples=500)
    assert low["relaxation_ratio"] == pytest.approx(0.5) and "warning" in capsys.readouterr().err


@pytest.mark.slow
def test_pipeline_summary_carries_a_sound_relaxation(tmp_path):
    """Every pipeline summary reports the bound; on a small Example 1 no closed-loop run
    accumulates less than its own start's bound and the prediction is above the bound."""
    from pfnav.workflow.pipeline import load_results, run_experiment
    from pfnav.workflow.scenario import Scenario, load_config

    small = {
        "data": {"n_samples": 8000},
        "basis": {"shape": [13, 13]},
        "operators": {"method": "upwind"},
        "program": {"compare_unconstrained": False, "gamma": None},
        "simulation": {"n_trajectories": 12},
    }
    cfg = load_config(experiment="single_integrator", overrides=small)
    cfg["operators"] = {"method": "upwind"}
    summary = run_experiment(cfg, tmp_path, "small")
    for key in ("lower_bound", "relaxation_ratio", "sound", "cost_ratio_fmm", "v_max"):
        assert key in summary
    assert summary["v_max"] == pytest.approx(np.sqrt(2.0))
    assert summary["sound"] and summary["relaxation_ratio"] >= 1.0
    assert summary["cost_ratio_fmm"] >= 1.0 - 0.02  # fast marching is the optimum (grid error)
    sc = Scenario.from_config(cfg)
    field = geodesic_distance(sc.traversability, sc.extent, sc.target, sc.obstacles, 241)
    res = load_results(tmp_path)
    starts = res["trajectories"]["states"][:, 0]
    per_run = field.lower_at(starts) / summary["v_max"]
    assert np.all(res["metrics"]["int_b_dt"].to_numpy() >= per_run)
    assert set(summary["stages"]) == {"snapshots", "operators", "solution", "simulation"}
    assert all(summary["stages"][k]["peak_rss_mb"] > 0 for k in summary["stages"])


def test_max_speed_with_a_speed_bound():
    assert max_speed("single_integrator", [1.0, 1.0], 1.0) == pytest.approx(1.0)
    assert max_speed("single_integrator", [0.5, 0.5], 1.0) == pytest.approx(np.sqrt(0.5))
    assert max_speed("single_integrator", None, 2.0) == 2.0
    assert max_speed("dubins", [3.0, 3.0], 2.0) == 2.0  # |u1| <= |u|_2
    with pytest.raises(InputError, match="speed_bound -1"):
        max_speed("single_integrator", [1.0, 1.0], -1.0)


def test_a_map_that_costs_nothing_has_a_zero_bound():
    """b = 0 everywhere: every path costs 0, so the bound (and the estimate) is 0 (it was
    the Euclidean distance: the travel time ran on the floor 1, found by a mutation run)."""
    field = geodesic_distance(
        lambda x: np.zeros(len(x)), (-3, 1, 2, 8), Disc((-2, 4), 0.5), cells=(41, 31)
    )
    assert field.grid_error == 0
    assert np.nanmax(field.lower) == 0.0
    assert np.nanmax(field.estimate) == 0.0
