"""The value feedback (pfnav.control.feedback.ValueFeedback), its interpolation and candidates, and the
value function policy iteration returns (pfnav.program.mdp, NavigationSolution.value)."""

import numpy as np
import pytest
from scipy.interpolate import RegularGridInterpolator

from pfnav.control.feedback import (
    FeedbackData,
    GridValues,
    ValueFeedback,
    candidate_controls,
    feedback_for,
)
from pfnav.control.simulate import simulate
from pfnav.errors import InputError
from pfnav.learning.basis import GaussianRBFGrid
from pfnav.program.solve import solve
from pfnav.world.dynamics import DubinsCar, SingleIntegrator
from pfnav.world.sets import Box
from tests.navigation_scene import DOMAIN, TARGET, scene_problem


def test_grid_values_match_scipy_and_wrap_the_periodic_axis():
    rng = np.random.default_rng(0)
    box = Box([-3, -2, -np.pi], [3, 2, np.pi], (2,))
    basis = GaussianRBFGrid(box, (7, 5, 8))
    values = rng.normal(size=basis.size)
    interp = GridValues(basis, values, outside=99.0)
    x = rng.uniform([-3, -2, -np.pi], [3, 2, np.pi], (500, 3))
    # scipy on the grid extended by one heading layer (the periodic wrap made explicit)
    axes = [*basis.axes[:2], np.append(basis.axes[2], np.pi)]
    grid = values.reshape(basis.shape)
    grid = np.concatenate([grid, grid[:, :, :1]], axis=2)
    ref = RegularGridInterpolator(axes, grid)(x)
    assert np.allclose(interp(x), ref, atol=1e-12)
    # a heading one period away reads the same value; a point beyond a face reads `outside`
    assert np.allclose(interp(x + [0, 0, 2 * np.pi]), ref, atol=1e-12)
    assert interp(np.array([[3.5, 0.0, 0.0]]))[0] == 99.0
    # exact at the centres
    assert np.allclose(interp(basis.centres), values)
    with pytest.raises(InputError, match="centre values"):
        GridValues(basis, np.full(basis.size, np.nan), 0.0)


def test_candidates_respect_box_ball_and_curvature():
    point = candidate_controls([1.0, 1.0], speed_bound=1.0)
    assert np.all(np.abs(point) <= 1 + 1e-12)
    assert np.all(np.hypot(*point.T) <= 1 + 1e-12)
    assert np.isclose(np.hypot(*point.T).max(), 1.0) and np.all(np.hypot(*point.T) > 0)
    box = candidate_controls([1.0, 2.0])  # no ball: the box's corners are candidates
    assert np.isclose(np.abs(box[:, 1]).max(), 2.0) and np.all(np.abs(box[:, 0]) <= 1 + 1e-12)
    car = candidate_controls([3.0, 1.0], curvature=2.0)
    assert np.all(car[:, 0] > 0) and np.all(2.0 * np.abs(car[:, 1]) <= car[:, 0] + 1e-12)
    with pytest.raises(InputError, match="control bound"):
        candidate_controls([1.0, -1.0])


def _distance_value(basis, goal):
    return np.linalg.norm(basis.centres - goal, axis=1)


def test_on_a_distance_value_the_law_heads_for_the_goal_at_full_speed():
    basis = GaussianRBFGrid(DOMAIN, (31, 31))
    goal = np.array([2.0, 1.0])
    fb = ValueFeedback(
        basis, _distance_value(basis, goal), SingleIntegrator(), candidate_controls([1, 1], 1.0, n_directions=64)
    )  # fmt: skip
    x = np.random.default_rng(1).uniform(-2.5, 2.5, (200, 2))
    x = x[np.linalg.norm(x - goal, axis=1) > 0.8]
    u = fb(x)
    heading = (goal - x) / np.linalg.norm(goal - x, axis=1)[:, None]
    cos = np.sum(u * heading, axis=1) / np.linalg.norm(u, axis=1)
    assert np.all(np.linalg.norm(u, axis=1) == pytest.approx(1.0))
    assert np.all(cos >= np.cos(2 * np.pi / 64) - 1e-9)  # the best of 64 directions


def test_the_look_ahead_leaves_a_ridge_where_the_ratio_law_cancels():
    """Two routes of equal value (a value symmetric about the x1 axis, a wall in between):
    the ratio law of the two routes' fluxes gives u2 = 0 on the axis; the value law picks
    one side and the closed loop reaches."""
    basis = GaussianRBFGrid(DOMAIN, (41, 41))
    c = basis.centres
    value = np.hypot(c[:, 0] - 2.5, c[:, 1])
    wall = (np.abs(c[:, 0]) < 0.5) & (np.abs(c[:, 1]) < 1.2)
    value = np.where(wall, np.nan, value)
    # the cost to go round the wall from the left: up or down, by symmetry the same
    left = c[:, 0] < -0.5
    detour = np.hypot(c[:, 0] + 0.5, np.abs(c[:, 1]) - 1.4) + np.hypot(3.0, 1.4)
    value = np.where(left & ~wall, detour, value)
    fb = ValueFeedback(basis, value, SingleIntegrator(), candidate_controls([1, 1], 1.0))
    start = np.array([[-2.0, 0.0]])
    u = fb(start)
    assert abs(u[0, 1]) > 0.1  # leaves the axis
    res = simulate(
        SingleIntegrator(), fb, start, domain=DOMAIN, target=TARGET, obstacles=(),
        traversability=lambda x: np.zeros(len(x)), dt=0.01, t_max=20.0,
    )  # fmt: skip
    assert bool(res.metrics["reached"].iloc[0])
    path = res.states[0][np.isfinite(res.states[0, :, 0])]
    # never between the wall's centres (|x1| <= 0.45, |x2| <= 1.05: the hull the law avoids)
    assert not np.any((np.abs(path[:, 0]) < 0.45) & (np.abs(path[:, 1]) < 1.05))
    assert np.abs(path[:, 1]).max() > 1.0  # it went round


def test_where_no_candidate_descends_the_law_holds_longer_and_crosses_a_ridge():
    """A ridge of raised values one column of centres wide: in front of it (a centre of
    the interpolant's spurious minimum, as a car's V between centres along a diagonal
    move) no one-step candidate descends, so the one-step law backs off or slides
    sideways; held for up to three look-aheads the law crosses the ridge at full speed."""
    basis = GaussianRBFGrid(DOMAIN, (21, 21))
    goal = np.array([2.5, 0.0])
    c = basis.centres
    value = _distance_value(basis, goal) + 3.0 * np.isclose(c[:, 0], basis.axes[0][12])
    start = np.array([[basis.axes[0][11], 0.0]])
    cands = candidate_controls([1, 1], 1.0)
    one_step = ValueFeedback(basis, value, SingleIntegrator(), cands, horizon=1)
    held = ValueFeedback(basis, value, SingleIntegrator(), cands)
    assert one_step(start)[0, 0] < 1e-9  # the least ascent does not cross the ridge
    np.testing.assert_allclose(held(start)[0], [1.0, 0.0], atol=1e-12)
    # where a one-step candidate descends (in the open, off the ridge) both laws agree
    x = np.array([[-1.5, 0.4], [1.5, -0.3]])
    np.testing.assert_array_equal(one_step(x), held(x))


def test_a_car_turns_towards_the_goal():
    box = Box([-3, -3, -np.pi], [3, 3, np.pi], (2,))
    basis = GaussianRBFGrid(box, (21, 21, 16))
    goal = np.array([0.0, 2.5])
    c = basis.centres
    # distance plus a heading penalty: pointing at the goal is cheaper
    bearing = np.arctan2(goal[1] - c[:, 1], goal[0] - c[:, 0])
    mis = np.abs((c[:, 2] - bearing + np.pi) % (2 * np.pi) - np.pi)
    value = np.linalg.norm(c[:, :2] - goal, axis=1) + 0.5 * mis
    fb = ValueFeedback(basis, value, DubinsCar(), candidate_controls([1.0, 1.0], curvature=1e-6))
    u = fb(np.array([[0.0, 0.0, 0.0]]))  # heading +x1, the goal at +x2: turn left
    assert u[0, 0] > 0 and u[0, 1] > 0


def test_policy_iteration_returns_the_value_of_its_certificate():
    """m^T V - lambda gamma is the dual bound the certificate reports; V = 0 on the sink and
    NaN off the active centres; the value feedback is built from it and reaches."""
    basis, problem = scene_problem(
        "upwind", boundary_layers=1, speed_bound=1.0, control_bound=[1.0, 1.0]
    )
    sol = solve(problem, solver_options={"via": "policy_iteration"})
    assert sol.success and sol.value is not None
    v_act = sol.value[problem.active]
    assert np.all(sol.value[np.setdiff1d(np.arange(basis.size), problem.free)] == 0)
    inactive = problem.free[~problem.active_mask]
    assert np.all(np.isnan(sol.value[inactive]))
    finite = np.isfinite(v_act)
    dual = float(problem.m[finite] @ v_act[finite])  # no gamma row: lambda = 0
    assert dual == pytest.approx(sol.certificate["dual_bound"], rel=1e-9)
    assert sol.objective == pytest.approx(dual, rel=1e-6)
    fb = feedback_for(
        "auto",
        FeedbackData.of(sol, problem),
        basis,
        SingleIntegrator(),
        candidate_controls([1, 1], 1.0),
    )
    assert isinstance(fb, ValueFeedback)
    res = simulate(
        SingleIntegrator(), fb, np.array([[-2.0, 0.0], [-2.0, 0.5]]), domain=DOMAIN,
        target=TARGET, obstacles=(), traversability=lambda x: np.zeros(len(x)),
        dt=0.01, t_max=20.0,
    )  # fmt: skip
    assert res.metrics["reached"].all()


def test_feedback_for_names_what_it_needs():
    basis, problem = scene_problem("upwind")
    sol = solve(problem)  # Clarabel: no value function
    data = FeedbackData.of(sol, problem)
    assert data.value is None
    assert feedback_for("auto", data, basis).form == "ratio"
    with pytest.raises(InputError, match="without a value function"):
        feedback_for("value", data, basis, SingleIntegrator(), candidate_controls([1, 1]))
    with pytest.raises(InputError, match="feedback 'nope'"):
        feedback_for("nope", data, basis)
    back = FeedbackData.from_arrays(data.arrays())
    assert np.array_equal(back.v, data.v) and back.value is None
