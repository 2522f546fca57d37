"""The gamma row per distance in the planning core (``--gamma-per``, ``--time-weight``,
:class:`pfnav.planning.PlanSettings`; the row of :mod:`pfnav.program.gamma_row`): the
settings, the program keys of :class:`pfnav.planning.PlanMethod`, and what a plan reports.
"""

import inspect

import numpy as np
import pytest

import pfnav
from pfnav.errors import InputError
from pfnav.planning import DubinsVehicle, PlanMethod, PlanningFrame, PlanSettings, PointVehicle
from pfnav.planning.methods import pipeline_defaults
from pfnav.program.problem import build_problem
from tests.map_files import diagonal_hill

#: the reversing car on the command-line tests' map, one closed loop (a start heading)
CAR = {"vehicle": "dubins", "reverse": True, "n_rbf": 10, "baseline": "none"}
TASK = {"extent": (0, 6, 0, 6), "start": (1, 5), "goal": (5, 1), "goal_radius": 1.2}
ROW_KEYS = ("traversability_per", "reference_speed", "time_weight")


def _method(vehicle_cls, **settings):
    s = PlanSettings(**settings)
    vehicle = vehicle_cls(s, PlanningFrame(np.zeros(2), 1.0, 1.0))
    return PlanMethod("upwind", s, vehicle)


def test_the_default_row_is_the_vehicles_and_read_not_restated():
    """``--gamma-per auto`` resolves to the vehicle's row: the time row (the program's
    default, no gamma-row key) for the point and the forward-only car, the row per distance
    for the car that backs up; the time weight is build_problem's default (read, not
    restated), and pipeline_defaults passes the same keys as PlanMethod."""
    defaults = inspect.signature(build_problem).parameters
    assert PlanSettings().time_weight == defaults["time_weight"].default
    assert PlanSettings().gamma_per == "auto" and defaults["traversability_per"].default == "time"
    for cls, extra in ((PointVehicle, {}), (DubinsVehicle, {"vehicle": "dubins"})):
        implicit = _method(cls, **extra)
        explicit = _method(cls, gamma_per="time", **extra)
        assert implicit.gamma_per == "time"
        assert implicit.gamma_row_keys() == {} == explicit.gamma_row_keys()
        assert implicit.program_keys() == explicit.program_keys()
        assert not set(ROW_KEYS) & set(implicit.program_keys())
    reversing = _method(DubinsVehicle, vehicle="dubins", reverse=True)
    assert reversing.gamma_per == "distance"
    expected = {"traversability_per": "distance", "time_weight": defaults["time_weight"].default}
    assert reversing.gamma_row_keys() == expected
    assert (
        reversing.program_keys()
        == _method(
            DubinsVehicle, vehicle="dubins", reverse=True, gamma_per="distance"
        ).program_keys()
    )
    noisy = _method(DubinsVehicle, vehicle="dubins", reverse=True, noise=0.1, gamma=4.0)
    assert noisy.gamma_per == "time"  # the distance row is refused under noise
    assert not set(ROW_KEYS) & set(pipeline_defaults("single_integrator")["program"])
    core = pipeline_defaults("dubins")["program"]
    assert {k: core[k] for k in ROW_KEYS if k in core} == expected
    car = _method(DubinsVehicle, vehicle="dubins", gamma_per="distance", time_weight=0.2)
    keys = car.program_keys()
    # no reference_speed: the program's default, the speed's control bound (1 in the frame)
    assert {k: keys[k] for k in ROW_KEYS if k in keys} == {
        "traversability_per": "distance",
        "time_weight": 0.2,
    }


@pytest.mark.parametrize(
    "settings, pattern",
    [
        (
            {"gamma_per": "hours"},
            r"--gamma-per 'hours'; expected one of \['auto', 'time', 'distance'\]",
        ),
        ({"time_weight": -0.1}, r"--time-weight -0.1; expected a number >= 0"),
        ({"time_weight": float("nan")}, r"--time-weight nan; expected a number >= 0"),
        ({"time_weight": "some"}, r"--time-weight 'some'; expected a number >= 0"),
    ],
)
def test_bad_gamma_row_settings(settings, pattern):
    with pytest.raises(InputError, match=pattern):
        PlanSettings(**settings).check()


def test_a_time_weight_with_the_time_row_is_refused():
    for cls, extra in ((PointVehicle, {}), (DubinsVehicle, {"vehicle": "dubins"})):
        for per in ("auto", "time"):
            with pytest.raises(InputError, match="--time-weight 0.2 with the time row"):
                _method(cls, gamma_per=per, time_weight=0.2, **extra)


def test_the_row_per_distance_is_refused_where_it_does_not_hold():
    with pytest.raises(InputError, match="--gamma-per distance with --vehicle point; expected"):
        _method(PointVehicle, gamma_per="distance")
    for noisy in ({"noise": 0.1, "gamma": 4.0}, {"collision_probability": 0.01}):
        with pytest.raises(InputError, match="--gamma-per distance with --noise / --collision"):
            _method(DubinsVehicle, vehicle="dubins", gamma_per="distance", **noisy)


@pytest.mark.slow  # four plans of the car, about 8 s
def test_a_plan_per_distance_reports_the_row_it_was_solved_under():
    """Under a gamma far above the smallest the row does not bind, so the time row's plan
    and the distance rows' are one solution, and the reported rows must be its
    E[∫ b ds] / --speed + --time-weight E[∫ b dt] in b x seconds: two time weights differ
    by their difference x E[∫ b dt] (the time row's prediction), the distance part is at
    most E[∫ b dt] (|u1| <= --speed), the closed loop's row is near the prediction, and at
    --speed and --yaw-rate 0.5 (the same program in the planning frame) every row is twice
    that at 1 (a reference speed in the wrong units breaks the factor)."""
    b = diagonal_hill()
    slow = {"speed": 0.5, "yaw_rate": 0.5, "gamma": 50.0}
    first = pfnav.Planner(**CAR, **slow)
    plans = {}
    for name, extra in (
        ("time", {"gamma_per": "time"}),  # the reversing car's default is per distance
        ("distance", {"gamma_per": "distance"}),
        ("heavy", {"gamma_per": "distance", "time_weight": 0.2}),
        ("fast", {"gamma_per": "distance", "speed": 1.0, "yaw_rate": 1.0, "gamma": 25.0}),
    ):
        planner = pfnav.Planner(**{**CAR, **slow, **extra})
        planner.models_ = first.models_  # the model does not depend on the row
        plans[name] = planner.plan(b, **TASK, start_heading=-90.0)
    time, dist, heavy, fast = (plans[k] for k in ("time", "distance", "heavy", "fast"))
    assert len(first.models_) == 1
    assert time.gamma_row == {"traversability_per": "time"}
    assert time.traversability_row == time.traversability_dt
    assert dist.gamma_row == {
        "traversability_per": "distance",
        "reference_speed": 0.5,
        "time_weight": 0.05,
    }
    assert dist.record()["gamma_row"] == dist.gamma_row
    assert heavy.gamma_row["time_weight"] == 0.2 and fast.gamma_row["reference_speed"] == 1.0
    for plan in (dist, heavy):  # the row does not bind: the time row's solution
        assert plan.predicted_traversability < 0.5 * plan.gamma
        assert plan.solution.objective == pytest.approx(time.solution.objective, rel=1e-9)
        np.testing.assert_allclose(plan.solution.v, time.solution.v, rtol=1e-9, atol=1e-12)
    t = time.predicted_traversability
    d, h = dist.predicted_traversability, heavy.predicted_traversability
    assert h - d == pytest.approx(0.15 * t, rel=1e-9)
    per_distance = d - 0.05 * t  # E[∫ b ds] / v_ref: the mass moves at up to v_ref
    assert 0.9 * t < per_distance <= t * (1 + 1e-9)  # measured 0.979 t
    # the closed loop's row along the path, below the prediction as the time row's is on
    # this coarse chain (measured 0.94 x for both rows)
    row = dist.traversability / 0.5 + 0.05 * dist.traversability_dt
    assert dist.traversability_row == pytest.approx(row, rel=1e-12)
    assert 0.8 * d < dist.traversability_row <= d
    assert 0.8 * t < time.traversability_row <= t
    for key in ("predicted_traversability", "min_gamma", "traversability_row"):
        assert getattr(dist, key) == pytest.approx(2 * getattr(fast, key), rel=1e-6), key
