"""Driving into an unknown map (pfnav.planning.drive, pfnav.experiments.replanning): the
sensor model, the drive loop on small maps, the baseline, bad input, the experiment's
tables and figure. Small bases and maps: seconds."""

from __future__ import annotations

import copy
import math

import numpy as np
import pandas as pd
import pytest

from pfnav.baselines.path_metrics import line_integral
from pfnav.errors import InputError
from pfnav.maps.grids import obstacle_cells
from pfnav.planning import Planner
from pfnav.planning.drive import Sensor, drive, drive_fast_marching, sensing_points
from pfnav.workflow.config_schema import validate_config
from pfnav.workflow.scenario import load_config
from pfnav.world.sets import Disc
from pfnav.world.terrain import GridTraversability, grid_axes

EXTENT = (0.0, 10.0, 0.0, 10.0)
START, GOAL = (1.0, 5.0), (9.0, 5.0)
#: a disc on the straight line from START to GOAL, beyond the sensor's reach at the start
WALL = Disc(np.array([5.0, 5.3]), 1.3)


def flat_map(n: int = 41, level: float = 0.2) -> np.ndarray:
    return np.full((n, n), level)


def point_planner(**kw) -> Planner:
    return Planner(vehicle="point", n_rbf=20, baseline="none", **kw)


def blocked_drive(**kw):
    defaults = dict(
        goal_radius=1.0, sensor=Sensor(2.0, "optimistic", 0.0), period=1.0, t_max=40.0,
        horizon=1.0, obstacles=[WALL],
    )  # fmt: skip
    defaults.update(kw)
    return drive(point_planner(), flat_map(), EXTENT, START, GOAL, **defaults)


# -- the sensor ------------------------------------------------------------------------------


def test_sensor_knows_b_within_radius_and_the_prior_elsewhere():
    rng = np.random.default_rng(3)
    values = rng.uniform(0.1, 0.9, (31, 21))
    axes = grid_axes(values.shape, EXTENT)
    for prior, value in (("optimistic", 0.0), ("pessimistic", 1.0)):
        sensor = Sensor(2.5, prior, value)
        seen = sensor.see(axes, [[4.0, 6.0]])
        belief = sensor.belief(values, seen)
        d = np.hypot(*np.meshgrid(axes[0] - 4.0, axes[1] - 6.0, indexing="ij"))
        assert np.array_equal(seen, d <= 2.5)
        assert np.array_equal(belief[d <= 2.5], values[d <= 2.5])
        assert np.all(belief[d > 2.5] == value)
        # what was seen stays known; a second position adds to it
        more = sensor.see(axes, [[8.0, 2.0]], seen)
        assert np.all(more[seen]) and more.sum() > seen.sum()


def test_sensing_points_cover_the_stretch_driven():
    pts = sensing_points([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0]], 0.1)
    assert np.all(np.linalg.norm(np.diff(pts, axis=0), axis=1) <= 0.1 + 1e-12)
    assert np.allclose(pts[0], [0, 0]) and np.allclose(pts[-1], [1, 1])


@pytest.mark.parametrize(
    "args, named",
    [
        ((-1.0, "optimistic", 0.0), "-1.0"),
        ((float("nan"), "optimistic", 0.0), "nan"),
        ((2.0, "unknown", 0.0), "'unknown'"),
        ((2.0, "pessimistic", -0.5), "-0.5"),
    ],
)
def test_bad_sensor_raises_naming_the_value(args, named):
    with pytest.raises(InputError, match=named.replace(".", r"\.")):
        Sensor(*args)


def test_prior_from_config_needs_its_value():
    assert (
        Sensor.from_config(1.0, "pessimistic", {"optimistic": 0, "pessimistic": 2}).prior_value == 2
    )
    with pytest.raises(InputError, match="'pessimistic'"):
        Sensor.from_config(1.0, "pessimistic", {"optimistic": 0})
    with pytest.raises(InputError, match="'hopeful'"):
        Sensor.from_config(1.0, "hopeful", {"optimistic": 0, "pessimistic": 1})


@pytest.mark.parametrize("period", [0.0, -1.0, float("inf")])
def test_bad_period_raises_naming_it(period):
    with pytest.raises(InputError, match=f"replanning period T {period!r}"):
        blocked_drive(period=period)
    with pytest.raises(InputError, match=f"replanning period T {period!r}"):
        drive_fast_marching(
            flat_map(), EXTENT, START, GOAL, goal_radius=1.0, sensor=Sensor(2.0, "optimistic", 0.0),
            period=period, t_max=10.0, speed=1.0,
        )  # fmt: skip


def test_horizon_shorter_than_the_period_is_refused():
    with pytest.raises(InputError, match="horizon 0.5 s"):
        blocked_drive(horizon=0.5)


# -- the drive -------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def optimistic_drive():
    return blocked_drive()


def test_the_first_plan_drives_into_the_unseen_obstacle_and_a_replan_avoids_it(optimistic_drive):
    d = optimistic_drive
    # the first plan, made with the wall unseen (more than 2 m away), heads for it ...
    first = Planner(vehicle="point", n_rbf=20, baseline="none").plan(
        flat_map(), EXTENT, START, GOAL, goal_radius=1.0
    )
    assert np.any(WALL.contains(first.path)), "the full-speed straight plan should cross the wall"
    assert np.linalg.norm(np.asarray(START) - WALL.centre) - WALL.radius > 2.0
    # ... and the drive, replanning as it sees the wall, goes round it to the goal
    assert d.outcome == "reached", d.message
    assert not np.any(WALL.contains(d.track))
    assert np.linalg.norm(d.track[-1] - np.asarray(GOAL)) <= 1.0 + 1e-9
    assert len(d.plans) >= 2 and d.plans[0].kind == "first"
    assert all(p.kind == "update" for p in d.plans[1:])  # the point's plans: warm-started
    # the wall's cells were seen, and the track stayed clear of them
    mask = obstacle_cells(d.seen.shape, EXTENT, [WALL])
    assert np.any(mask & d.seen)


def test_periods_and_plans_follow_the_period(optimistic_drive):
    d = optimistic_drive
    assert d.n_periods == math.ceil(d.time / d.period - 1e-9)
    assert len(d.plans) <= d.n_periods
    times = np.array([p.time for p in d.plans])
    assert np.allclose(times, np.round(times / d.period) * d.period)
    assert np.all(np.diff(d.t) > 0)
    # the track is continuous: each plan starts where the vehicle stood
    for p in d.plans:
        assert np.min(np.linalg.norm(d.track - p.start[:2], axis=1)) < 1e-9
    rec = d.record()
    assert rec["n_updates"] == len(d.plans) - 1 == len(rec["update_seconds"])
    assert rec["traversability"] == pytest.approx(
        line_integral(d.track, GridTraversability(flat_map(), EXTENT))
    )


def test_the_same_inputs_drive_the_same_track(optimistic_drive):
    again = blocked_drive()
    assert np.array_equal(again.track, optimistic_drive.track)
    assert [p.kind for p in again.plans] == [p.kind for p in optimistic_drive.plans]


def test_a_sensor_covering_the_map_makes_one_plan_equal_to_full_knowledge():
    rng = np.random.default_rng(0)
    values = 0.2 + 0.6 * rng.uniform(size=(41, 41))
    mask = obstacle_cells(values.shape, EXTENT, [WALL])
    d = drive(
        point_planner(), values, EXTENT, START, GOAL, goal_radius=1.0,
        sensor=Sensor(20.0, "optimistic", 0.0), period=1.0, t_max=40.0, horizon=None,
        obstacles=[WALL],
    )  # fmt: skip
    full = point_planner().plan(values, EXTENT, START, GOAL, goal_radius=1.0, obstacle_mask=mask)
    assert len(d.plans) == 1 and d.outcome == "reached"
    assert d.n_periods == math.ceil(full.time / 1.0 - 1e-9)
    b = GridTraversability(values, EXTENT)
    assert d.traversability == pytest.approx(line_integral(full.path, b), rel=1e-9)
    assert np.allclose(d.track[[0, -1]], full.path[[0, -1]])


def test_the_time_limit_ends_a_drive():
    d = blocked_drive(t_max=2.5)
    assert d.outcome == "time_limit" and d.time == pytest.approx(2.5)
    assert d.n_periods == 3


def test_fast_marching_replanning_avoids_the_obstacle():
    d = drive_fast_marching(
        flat_map(), EXTENT, START, GOAL, goal_radius=1.0, sensor=Sensor(2.0, "optimistic", 0.0),
        period=1.0, t_max=40.0, speed=1.0, obstacles=[WALL], clearance=0.36,
    )  # fmt: skip
    assert d.outcome == "reached", d.message
    assert not np.any(WALL.contains(d.track))
    assert len(d.plans) >= 2 and d.n_periods == math.ceil(d.time - 1e-9)
    # at speed 1 the drive's time is its length
    assert d.time == pytest.approx(d.length, rel=1e-6)


# -- the experiment --------------------------------------------------------------------------


def small_settings() -> tuple[dict, dict]:
    cfg = load_config()
    rp = copy.deepcopy(cfg["replanning"])
    rp["vehicles"]["single_integrator"]["n_rbf"] = 20
    rp["t_max"] = 30.0
    return rp, cfg["suite"]


def test_world_tables_and_figure(tmp_path):
    from pfnav.experiments.replanning import (
        METHODS,
        figure_drive,
        run_world,
        save_figure,
        write_tables,
    )

    rp, suite = small_settings()
    paths = []
    for seed in (0, 1):
        out = tmp_path / f"w{seed}" / "summary.json"
        summary = run_world(rp, suite, out, vehicle="single_integrator", seed=seed)
        assert [r["method"] for r in summary["rows"]] == list(METHODS)
        full = summary["rows"][2]
        assert full["n_plans"] == 1 and full["ratio_full"] == pytest.approx(1.0)
        paths.append(out)
    with np.load(tmp_path / "w0" / "drives.npz") as f:
        assert {"pfnav_track", "pfnav_plan_0", "fast_marching_track", "values"} <= set(f.files)
        track = f["pfnav_track"]
    # the figure's drive: the same updates, each plan simulated to the goal
    shown = figure_drive(rp, suite, "single_integrator", 0)
    assert np.allclose(shown["track"][[0, -1]], track[[0, -1]], atol=0.05)
    assert (
        np.linalg.norm(shown["plans"][0][-1] - track[-1]) < 1.5
    )  # the first plan ends at the goal
    stats = write_tables(paths, tmp_path / "d.csv", tmp_path / "s.csv", tmp_path / "s.md")
    drives = pd.read_csv(tmp_path / "d.csv")
    assert len(drives) == 6 and set(drives["method"]) == set(METHODS)
    assert list(stats["method"]) == list(METHODS) and (stats["drives"] == 2).all()
    row = stats.set_index("method").loc["pfnav"]
    assert row["update_seconds_median"] > 0
    assert "| single_integrator | pfnav | 2 |" in (tmp_path / "s.md").read_text()
    panels = {
        "point": ("single_integrator", 0, tmp_path / "w0" / "drives.npz"),
        "another": ("single_integrator", 1, tmp_path / "w1" / "drives.npz"),
    }
    save_figure(rp, suite, panels, tmp_path / "fig.png")
    assert (tmp_path / "fig.png").stat().st_size > 10_000


def test_unknown_vehicle_is_refused(tmp_path):
    from pfnav.experiments.replanning import run_world

    rp, suite = small_settings()
    with pytest.raises(InputError, match="'tank'"):
        run_world(rp, suite, tmp_path / "s.json", vehicle="tank", seed=0)


@pytest.mark.parametrize(
    "path, value",
    [(("period",), 0.0), (("sensor", "radius"), -1.0), (("sensor", "prior"), "hopeful")],
)
def test_config_schema_refuses_bad_settings(path, value):
    cfg = load_config()
    validate_config(cfg)
    sec = cfg["replanning"]
    for key in path[:-1]:
        sec = sec[key]
    sec[path[-1]] = value
    with pytest.raises(InputError, match="replanning"):
        validate_config(cfg)


def test_a_track_cutting_into_a_true_obstacle_is_a_collision():
    # without a clearance the fast-marching path hugs the blocked cells, whose centres lie
    # inside the disc, and cuts into it between them: the drive says so
    wall = Disc(np.array([5.0, 5.0]), 1.3)
    d = drive_fast_marching(
        flat_map(), EXTENT, START, GOAL, goal_radius=1.0, sensor=Sensor(2.0, "optimistic", 0.0),
        period=1.0, t_max=40.0, speed=1.0, obstacles=[wall], clearance=0.0,
    )  # fmt: skip
    assert d.outcome == "collided" and "true obstacle" in d.message
    assert np.linalg.norm(d.track[-1] - wall.centre) < wall.radius


def test_a_car_that_backs_up_is_updated_warm_and_keeps_its_heading():
    planner = Planner(vehicle="dubins", reverse=True, n_rbf=12, sink_margin_spacings=0.5,
                      baseline="none")  # fmt: skip
    d = drive(
        planner, flat_map(), EXTENT, START, GOAL, goal_radius=1.0,
        sensor=Sensor(2.0, "pessimistic", 1.0), period=1.0, t_max=40.0, horizon=1.0,
        obstacles=[WALL], start_heading=0.0,
    )  # fmt: skip
    assert d.outcome == "reached", d.message
    assert d.headings is not None and d.headings.shape == d.t.shape
    assert d.headings[0] == 0.0
    assert all(p.kind == "update" for p in d.plans[1:]) and len(d.plans) >= 2
    assert all(p.start.shape == (3,) for p in d.plans)
    assert not np.any(WALL.contains(d.track))
    # every update starts from the car's heading: the track's heading has no jumps
    from pfnav.planning.vehicles import wrap_angle

    assert np.abs(wrap_angle(np.diff(d.headings))).max() < 0.1


def test_a_car_with_a_free_start_heading_takes_its_first_plans_best():
    planner = Planner(vehicle="dubins", reverse=True, n_rbf=12, sink_margin_spacings=0.5,
                      baseline="none")  # fmt: skip
    d = drive(
        planner, flat_map(), EXTENT, START, GOAL, goal_radius=1.0,
        sensor=Sensor(20.0, "pessimistic", 1.0), period=1.0, t_max=40.0, horizon=1.0,
    )  # fmt: skip
    full = Planner(planner.settings).plan(flat_map(), EXTENT, START, GOAL, goal_radius=1.0)
    assert d.outcome == "reached"
    assert d.headings[0] == pytest.approx(full.headings[0])
    assert len(d.plans) == 1  # the map was known: the first plan drove to the goal
