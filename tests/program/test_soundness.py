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


# === mutation-kill tests ==========================================================================
# Written to kill the survivors of the mutation run of pfnav.program.soundness (docs/mutation.md,
# tools/run_mutation.sh). Each is an analytic case or checks a message that a user reads (the key,
# the row, the count), so a one-line change of the code makes it fail; each is marked mutation_kill
# (MUTATION_BASELINE=1 tools/run_mutation.sh leaves them out).


# --- pfnav.program.soundness: a hand-built field (lower_at, estimate_at), the input checks
def _hand_field():
    """Anisotropic grid: x1 nodes -1, 0, 1, 2 (h1 = 1), x2 nodes 0, 3, 6 (h2 = 3); values
    that are not bilinear, so a wrong cell or corner changes the result."""
    from pfnav.program.soundness import GeodesicField

    rng = np.random.default_rng(11)
    axes = (np.array([-1.0, 0.0, 1.0, 2.0]), np.array([0.0, 3.0, 6.0]))
    estimate = rng.uniform(1.0, 9.0, (4, 3))
    estimate[0, 0] = estimate[1, 0] = np.nan  # masked: filled from the nearest reached node
    lower = rng.uniform(0.0, 20.0, (4, 3))
    b_cell = rng.uniform(0.1, 3.0, (3, 2))
    return GeodesicField(axes, estimate, lower, b_cell, 0.0)


def _cell(axis, p):
    """Lower-left node index of the cell holding p (the last cell for the upper edge)."""
    return min(int(np.searchsorted(axis, p, side="right")) - 1, axis.size - 2)


#: inside cells (first, last, middle), on nodes and edges, outside the grid (clipped)
FIELD_POINTS = np.array(
    [
        [-0.7, 0.4],
        [1.6, 5.1],
        [0.3, 3.9],
        [0.0, 3.0],
        [2.0, 6.0],
        [-1.0, 0.0],
        [2.0, 1.0],
        [-5.0, 10.0],
        [7.0, -3.0],
    ]
)


@pytest.mark.mutation_kill
def test_lower_at_is_the_best_corner_bound_of_the_point_cell():
    field = _hand_field()
    (a1, a2), out = field.axes, []
    for x in FIELD_POINTS:
        p = np.clip(x, [a1[0], a2[0]], [a1[-1], a2[-1]])
        i, j = _cell(a1, p[0]), _cell(a2, p[1])
        corners = [
            field.lower[i + di, j + dj]
            - field.b_cell_max[i, j] * np.hypot(p[0] - a1[i + di], p[1] - a2[j + dj])
            for di in (0, 1)
            for dj in (0, 1)
        ]
        out.append(max(max(corners), 0.0))
    np.testing.assert_allclose(field.lower_at(FIELD_POINTS), out, rtol=1e-12)
    # extra state columns are not read; a nan heading is allowed
    with_heading = np.column_stack([FIELD_POINTS, np.full(len(FIELD_POINTS), np.nan)])
    np.testing.assert_allclose(field.lower_at(with_heading), out, rtol=1e-12)


@pytest.mark.mutation_kill
def test_estimate_at_is_bilinear_with_masked_nodes_filled_from_the_nearest_reached_node():
    field = _hand_field()
    (a1, a2), h = field.axes, field.spacing
    assert h == (1.0, 3.0)
    filled = field.estimate.copy()
    # (0, 0) is 2 h1 = 2 from (2, 0) and h2 = 3 from (0, 1): the metric picks (2, 0);
    # (1, 0) is 1 from (2, 0)
    filled[0, 0] = filled[1, 0] = field.estimate[2, 0]
    out = []
    for x in FIELD_POINTS:
        p = np.clip(x, [a1[0], a2[0]], [a1[-1], a2[-1]])
        i, j = _cell(a1, p[0]), _cell(a2, p[1])
        s, t = (p[0] - a1[i]) / h[0], (p[1] - a2[j]) / h[1]
        out.append(
            (1 - s) * (1 - t) * filled[i, j]
            + s * (1 - t) * filled[i + 1, j]
            + (1 - s) * t * filled[i, j + 1]
            + s * t * filled[i + 1, j + 1]
        )
    np.testing.assert_allclose(field.estimate_at(FIELD_POINTS), out, rtol=1e-12)
    assert field.estimate_at([[-1.0, 0.0]])[0] == field.estimate[2, 0]


@pytest.mark.mutation_kill
def test_field_points_must_be_finite_positions():
    field = _hand_field()
    for bad in (np.zeros((3, 1)), [[np.nan, 0.0]], [[0.0, np.inf, 0.0]], np.zeros((2, 1, 2))):
        with pytest.raises(
            InputError,
            match=r"^points of shape \(.*\); expected finite \(N, n\) with n >= 2 \(positions "
            r"in the first two columns\)$",
        ):
            field.lower_at(bad)
    with pytest.raises(InputError, match=r"^points of shape \(3, 1\);"):
        field.estimate_at(np.zeros((3, 1)))


@pytest.mark.mutation_kill
def test_geodesic_distance_takes_a_pair_of_node_counts():
    from pfnav.program.soundness import geodesic_distance
    from pfnav.world.sets import Disc

    field = geodesic_distance(
        lambda x: np.ones(len(x)), (0.0, 4.0, 0.0, 6.0), Disc((3.0, 3.0), 1.0), cells=(5, 7)
    )
    assert [a.size for a in field.axes] == [5, 7]
    assert field.lower.shape == field.estimate.shape == (5, 7)
    assert field.spacing == (1.0, 1.0)


@pytest.mark.mutation_kill
def test_max_speed_rejects_zero_bounds_and_names_the_vehicle(monkeypatch):
    from pfnav.program.soundness import MAX_SPEED, max_speed

    with pytest.raises(InputError, match=r"^speed_bound 0; expected a positive finite number$"):
        max_speed("single_integrator", [1.0, 1.0], speed_bound=0)
    with pytest.raises(
        InputError,
        match=r"^control_bound \[1\.0, 0\.0\]; expected two positive finite numbers \[L_1, L_2\]$",
    ):
        max_speed("single_integrator", [1.0, 0.0])
    with pytest.raises(
        InputError,
        match=r"^control_bound None: without a control bound the speed is unbounded and no lower "
        r"bound on the accumulated traversability exists; expected \[L_1, L_2\]$",
    ):
        max_speed("dubins", None)
    # a vehicle with a speed rule but no known relation between its speed and |u|_2
    monkeypatch.setitem(MAX_SPEED, "hovercraft", lambda bound: float(bound.sum()))
    assert max_speed("hovercraft", [1.0, 2.0]) == 3.0
    with pytest.raises(
        InputError,
        match=r"^dynamics kind 'hovercraft': its planar speed is not known to be at most "
        r"\|u\|_2; expected one of \('single_integrator', 'dubins'\) with a speed_bound$",
    ):
        max_speed("hovercraft", [1.0, 2.0], speed_bound=1.0)


@pytest.mark.mutation_kill
def test_lower_bound_is_the_mean_lower_field_over_the_speed():
    from pfnav.program.soundness import lower_bound

    field = _hand_field()
    one = FIELD_POINTS[:1]
    assert lower_bound(field, one, 0.5) == pytest.approx(field.lower_at(one)[0] / 0.5, rel=1e-12)
    assert lower_bound(field, FIELD_POINTS, 2.0) == pytest.approx(
        field.lower_at(FIELD_POINTS).mean() / 2.0, rel=1e-12
    )
    with pytest.raises(
        InputError, match=r"^x0_samples is empty; expected at least one sample of h0$"
    ):
        lower_bound(field, np.zeros((0, 2)), 1.0)
    with pytest.raises(InputError, match=r"^v_max 0\.0; expected a positive finite speed$"):
        lower_bound(field, one, 0.0)


@pytest.mark.mutation_kill
def test_soundness_report_checks_both_numbers(capsys):
    from pfnav.program.soundness import soundness_report

    zero = soundness_report(0.0, 2.0)  # a zero prediction is a number, and unsound
    assert zero == {"lower_bound": 2.0, "relaxation_ratio": 0.0, "sound": False}
    assert "is 0.000 x the lower bound 2" in capsys.readouterr().err
    for bad in (np.inf, -1.0, np.nan):
        with pytest.raises(InputError, match=r"^predicted .*; expected a finite number >= 0$"):
            soundness_report(bad, 1.0)
    for bad in (-1.0, np.nan):
        with pytest.raises(InputError, match=rf"^lower_bound {bad!r}; expected a number >= 0$"):
            soundness_report(1.0, bad)


@pytest.mark.mutation_kill
def test_cost_ratio_fmm_on_the_hand_field():
    import warnings

    import pandas as pd

    from pfnav.program.soundness import cost_ratio_fmm

    field = _hand_field()
    field.estimate[3, 2] = 0.0  # a node on the target: T = 0 there
    field.estimate[3, 1] = 0.5  # T below 1 is a ratio like any other
    starts = np.array([[2.0, 6.0], [2.0, 3.0], [0.0, 3.0], [0.0, 3.0], [2.0, 6.0]])
    metrics = pd.DataFrame(
        {"int_b_ds": [1.0, 2.0, 3.0, 4.0, 0.0], "reached": [1.0, 1.0, 1.0, 0.0, 1.0]}
    )
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # x / 0 and 0 / 0 are handled, not warned about
        ratio = cost_ratio_fmm(metrics, starts, field)
    t = field.estimate[1, 1]
    np.testing.assert_allclose(ratio, [np.nan, 4.0, 3.0 / t, np.nan, np.nan], rtol=1e-12)
    with pytest.raises(InputError, match=r"^3 starts for 5 metrics rows; expected one per row$"):
        cost_ratio_fmm(metrics, starts[:3], field)


#: a constant map b = 2 on an anisotropic grid off the origin (h1 = 0.1, h2 = 0.2)
GEO_EXTENT, GEO_CELLS, GEO_B = (-3.0, 1.0, 2.0, 8.0), (41, 31), 2.0


def _constant_geodesic(**kw):
    from pfnav.program.soundness import geodesic_distance
    from pfnav.world.sets import Disc

    target = Disc((-2.0, 4.0), 0.5)
    field = geodesic_distance(
        lambda x: np.full(len(x), GEO_B), GEO_EXTENT, target, cells=GEO_CELLS, **kw
    )
    g1, g2 = np.meshgrid(*field.axes, indexing="ij")
    phi = np.hypot(g1 - target.centre[0], g2 - target.centre[1]) - target.radius
    return field, g1, g2, phi


@pytest.mark.mutation_kill
def test_geodesic_distance_on_a_constant_map_is_b_times_the_distance():
    field, _, _, phi = _constant_geodesic()
    exact = GEO_B * np.maximum(phi, 0.0)
    assert field.spacing == pytest.approx((0.1, 0.2), rel=1e-12)
    h = 0.2  # the larger spacing
    assert field.grid_error == pytest.approx(1.5 * h * GEO_B, rel=1e-12)
    np.testing.assert_allclose(field.estimate, exact, atol=0.12)  # measured 0.09 (second order)
    assert np.all(field.lower <= exact + 1e-12)  # a lower bound ...
    assert np.all(field.lower >= exact - field.grid_error - 0.9 * h * GEO_B)  # ... not too low
    assert field.b_cell_max.shape == (40, 30) and np.all(field.b_cell_max == GEO_B)
    # the subtracted error follows grid_error_spacings, 0 included
    for spacings in (0.0, 0.5):
        other, *_ = _constant_geodesic(grid_error_spacings=spacings)
        assert other.grid_error == pytest.approx(spacings * h * GEO_B, rel=1e-12)
    for bad in (np.inf, -1.0, np.nan):
        with pytest.raises(
            InputError, match=rf"^grid_error_spacings {bad!r}; expected a number >= 0$"
        ):
            _constant_geodesic(grid_error_spacings=bad)


@pytest.mark.mutation_kill
def test_geodesic_distance_masks_every_obstacle_node_and_shrinks_them_for_the_bound():
    from pfnav.program.soundness import geodesic_distance
    from pfnav.world.sets import Disc

    # one obstacle off the axes' diagonal, one touching the target (nodes with 0 < phi < 1)
    obstacles = [Disc((0.0, 7.0), 0.6), Disc((-2.0, 5.2), 0.5)]
    target = Disc((-2.0, 4.0), 0.5)
    field = geodesic_distance(
        lambda x: np.full(len(x), GEO_B), GEO_EXTENT, target, obstacles, cells=GEO_CELLS
    )
    g1, g2 = np.meshgrid(*field.axes, indexing="ij")
    phi = np.hypot(g1 + 2.0, g2 - 4.0) - 0.5
    h = max(field.spacing)
    inside = np.zeros(g1.shape, dtype=bool)
    shrunk = np.zeros(g1.shape, dtype=bool)
    for obs in obstacles:
        dist = np.hypot(g1 - obs.centre[0], g2 - obs.centre[1])
        inside |= dist < obs.radius
        shrunk |= dist < obs.radius - 2.0 * h
    assert np.any(inside & (phi > 0) & (phi < 1))
    np.testing.assert_array_equal(np.isnan(field.estimate), inside & (phi > 0))
    assert np.all(field.lower[shrunk & (phi > 0)] == 0.0)  # masked nodes
    assert np.all(np.isfinite(field.lower)) and np.all(field.estimate[phi <= 0] == 0.0)


@pytest.mark.mutation_kill
def test_geodesic_distance_floors_b_at_a_millionth_of_its_maximum():
    from pfnav.program.soundness import geodesic_distance
    from pfnav.world.sets import Disc

    # b = 0 on a strip holding the target, 1000 elsewhere: T in the strip is 1e-3 * distance
    field = geodesic_distance(
        lambda x: np.where(x[:, 0] < -0.5, 0.0, 1000.0),
        GEO_EXTENT,
        Disc((-2.0, 4.0), 0.5),
        cells=GEO_CELLS,
    )
    assert field.axes[0][0] == -3.0 and field.axes[1][10] == pytest.approx(4.0)
    assert field.estimate[0, 10] == pytest.approx(1e-3 * 0.5, rel=0.02)  # x = (-3, 4)


@pytest.mark.mutation_kill
def test_geodesic_distance_grid_sizes_and_a_target_with_no_node_inside():
    from pfnav.program.soundness import geodesic_distance
    from pfnav.world.sets import Disc

    def flat(x):
        return np.ones(len(x))

    assert [a.size for a in geodesic_distance(flat, (0, 2, 0, 2), Disc((1, 1), 0.5)).axes] == [
        401,
        401,
    ]
    smallest = geodesic_distance(flat, (0, 2, 0, 2), Disc((1, 1), 0.5), cells=3)
    assert smallest.estimate.shape == (3, 3)
    with pytest.raises(InputError, match=r"^cells 2; expected an integer >= 3 or a pair of them$"):
        geodesic_distance(flat, (0, 2, 0, 2), Disc((1, 1), 0.5), cells=2)
    # nodes (0, 0) and (1, 0) lie on the circle (phi = 0 exactly), none inside it
    with pytest.raises(
        InputError,
        match=r"^target disc \(centre \[0\.5, 0\.0\], radius 0\.5\) holds no node of the 5 x 5 "
        r"grid over \(0, 4, 0, 4\); expected a finer grid or a target inside the extent$",
    ):
        geodesic_distance(flat, (0, 4, 0, 4), Disc((0.5, 0.0), 0.5), cells=5)


@pytest.mark.mutation_kill
def test_geodesic_distance_cell_bound_is_the_largest_b_around_the_cell():
    """b = 4 - x1 on nodes x1 = 0..4: around node i the 3 x 3 maximum is b at node i - 1;
    over a cell's corners, b_cell_max[i] = b at node max(i - 1, 0)."""
    from pfnav.program.soundness import geodesic_distance
    from pfnav.world.sets import Disc

    field = geodesic_distance(
        lambda x: 4.0 - x[:, 0], (0.0, 4.0, 0.0, 2.0), Disc((4.0, 1.0), 0.5), cells=(5, 3)
    )
    np.testing.assert_array_equal(field.b_cell_max, [[4, 4], [4, 4], [3, 3], [2, 2]])
