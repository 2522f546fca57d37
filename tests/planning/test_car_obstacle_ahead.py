"""The forward-only car with a turning radius, an obstacle straight ahead (issue 21):
``pfnav plan --vehicle dubins --turning-radius R`` must not report a goal infeasible that
the car reaches, nor fail on solver accuracy.

The family: an obstacle disc 2, 3 and 4 turning radii ahead of the start (clearance from
the start to its edge), the start heading at every one of 8 directions, the goal beyond
the obstacle on the same line. Each is planned with the car's defaults (the chain's
program by policy iteration, the loss budgets relative to the smallest-gamma point's loss, the value
feedback) on a small map at a small resolution, one learned model for all of them; every
closed loop must reach without touching the obstacle, at a curvature within the bound at
every step. The nearest obstacle (2 radii) runs by default, 3 and 4 radii are ``slow``
(about 1.5 s a plan).
"""

import math

import numpy as np
import pytest

from pfnav.control.feedback import candidate_controls
from pfnav.planning import Planner
from pfnav.world.sets import Disc

R = 0.5  # turning radius, m
R_OBSTACLE = 0.4
EXTENT = (0.0, 6.0, 0.0, 6.0)
CENTRE = np.array([3.0, 3.0])
N_RBF = 20  # 0.32 m spacing: R = 1.6 spacings (pfnav.planning.resolution.TURN_SPACINGS)


@pytest.fixture(scope="module")
def planner():
    return Planner(vehicle="dubins", turning_radius=R, yaw_rate=3.0, n_rbf=N_RBF, baseline="none")


@pytest.mark.parametrize(
    "radii", [2, pytest.param(3, marks=pytest.mark.slow), pytest.param(4, marks=pytest.mark.slow)]
)
def test_an_obstacle_ahead_at_every_start_heading_is_avoided(planner, radii):
    values = np.full((24, 24), 0.3)
    for h in range(8):
        theta = 2 * math.pi * h / 8
        u = np.array([math.cos(theta), math.sin(theta)])
        start = CENTRE - 2.0 * u
        obstacle = Disc(start + (radii * R + R_OBSTACLE) * u, R_OBSTACLE)
        goal = obstacle.centre + (R_OBSTACLE + 1.0) * u
        plan = planner.plan(
            values, EXTENT, start, goal, goal_radius=0.8, obstacles=[obstacle],
            start_heading=math.degrees(theta),
        )  # fmt: skip
        rec = plan.record()
        where = f"{radii} turning radii ahead, heading {math.degrees(theta):g} deg"
        assert rec["solver"] == "POLICY_ITERATION" and rec["solver_status"] == "optimal", where
        assert plan.reached and not plan.collided, where
        assert np.all(np.linalg.norm(plan.path - obstacle.centre, axis=1) > R_OBSTACLE), where
        # C |u2| <= u1 at every step of the closed loop (the value feedback's candidates)
        assert rec["curvature_bound"] == pytest.approx(1 / R)
        assert rec["max_curvature"] <= rec["curvature_bound"] * (1 + 1e-9), where
        losses = rec["losses"]
        assert losses["collision_budget"] == pytest.approx(losses["collision_at_min_gamma"] + 0.05)


def test_the_value_feedback_candidates_meet_the_curvature_bound():
    bound = np.array([1.0, 3.0])
    for curvature in (1e-6, 0.25, 0.5, 2.0):
        cands = candidate_controls(bound, None, curvature)
        assert len(cands) > 0 and np.all(cands[:, 0] > 0)
        assert np.all(curvature * np.abs(cands[:, 1]) <= cands[:, 0] * (1 + 1e-12))
        assert np.all(np.abs(cands) <= bound * (1 + 1e-12))


def test_an_update_of_a_car_plan_equals_a_plan_from_nothing(planner):
    """A new start warm-starts the car's policy iteration; its loss budgets (relative to
    the smallest-gamma point's loss) and smallest gamma are the ones a plan from nothing computes."""
    values = np.full((24, 24), 0.3)
    values[10:14, 5:9] = 0.8
    task = dict(goal_radius=0.8, obstacles=[Disc((3.0, 3.0), 0.4)], start_heading=0.0)
    first = planner.plan(values, EXTENT, (1.5, 3.0), (4.5, 3.0), **task)
    updated = planner.replan(first, start=(1.5, 2.5))
    fresh = planner.plan(values, EXTENT, (1.5, 2.5), (4.5, 3.0), **task)
    assert updated.reached and fresh.reached
    assert updated.record()["losses"] == fresh.record()["losses"]
    assert updated.min_gamma == pytest.approx(fresh.min_gamma, rel=1e-9)
    assert updated.solution.objective == pytest.approx(fresh.solution.objective, rel=1e-6)


def _hill_map(seed, n=60):
    """A 10 x 10 m map of 5 random hills (b normalised to [0, 1] on ``n x n`` cells), the
    start (1.5, 1.5), the goal (8.5, 8.5) and an obstacle disc of radius 0.7 near the line
    between them (issue 21's hill maps)."""
    rng = np.random.default_rng(seed)
    a = np.linspace(0, 10, n)
    x1, x2 = np.meshgrid(a, a, indexing="ij")
    e = np.zeros_like(x1)
    for _ in range(5):
        c, h, w = rng.uniform(1, 9, 2), rng.uniform(0.3, 1), rng.uniform(0.8, 2.0)
        e += h * np.exp(-((x1 - c[0]) ** 2 + (x2 - c[1]) ** 2) / (2 * w * w))
    b = (e - e.min()) / (e.max() - e.min())
    t, off = rng.uniform(0.35, 0.65), rng.uniform(-0.4, 0.4)
    start, goal = np.array([1.5, 1.5]), np.array([8.5, 8.5])
    centre = start + t * (goal - start) + off * np.array([-1.0, 1.0]) / np.sqrt(2)
    return b, start, goal, Disc(centre, 0.7)


def test_the_conic_path_solves_the_program_policy_iteration_solves():
    """``--solve-via conic`` for the forward-only car (issue 21): on this map Clarabel
    returned 'optimal_inaccurate' after 200 iterations (primal residual 5e-7) with the fixed
    loss budgets the conic path had, which the smallest-gamma LP spent in full; with the
    policy-iteration path's relative budgets it solves, to the same optimum."""
    values, start, goal, obstacle = _hill_map(0)
    kw = dict(vehicle="dubins", turning_radius=R, n_rbf=20, baseline="none")
    task = dict(goal_radius=1.2, obstacles=[obstacle], start_heading=45.0)
    conic = Planner(**kw, solve_via="conic").plan(values, (0, 10, 0, 10), start, goal, **task)
    pi = Planner(**kw).plan(values, (0, 10, 0, 10), start, goal, **task)
    rec = conic.record()
    assert rec["solver"] == "CLARABEL" and rec["solver_status"] == "optimal"
    assert pi.record()["solver"] == "POLICY_ITERATION"
    assert rec["losses"] == pi.record()["losses"]  # the same budgets ...
    assert conic.min_gamma == pi.min_gamma and conic.gamma == pi.gamma  # ... and gamma
    assert conic.solution.objective == pytest.approx(pi.solution.objective, rel=1e-5)
    residuals = rec["certificate"]["conic_residuals"]
    assert max(residuals[k] for k in ("primal", "dual", "gap")) <= 1e-6
    assert conic.reached and not conic.collided
