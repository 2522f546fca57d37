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
