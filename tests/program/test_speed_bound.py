"""The Euclidean speed bound ``|u|_2 <= L`` of the program (build_problem's ``speed_bound``):
the fast cone against the per-centre reference, the pointwise guarantee of the feedback,
and the analytic straight run on a constant map (min int b dt = b * distance / L)."""

import numpy as np
import pytest

from pfnav.control.feedback import DensityFeedback
from pfnav.control.simulate import simulate
from pfnav.errors import InputError
from pfnav.learning.backends import make_estimator
from pfnav.learning.basis import GaussianRBFGrid
from pfnav.program.cvxpy_form import solve_reference
from pfnav.program.problem import build_problem
from pfnav.program.solve import minimum_gamma, solve
from pfnav.world.dynamics import SingleIntegrator, generate_snapshots
from pfnav.world.sets import Box, Disc, initial_density, sample_initial
from tests.navigation_scene import dense_grid, scene_problem


def small_problem(method, **kw):
    args = dict(control_bound=1.0, speed_bound=1.0)
    if method == "upwind":
        args.update(leak_budget=0.05, collision_budget=0.05, loss_penalty=10.0)
    args.update(kw)
    return scene_problem(method, **args)


@pytest.mark.slow
@pytest.mark.parametrize("method", ["ansdmd", "upwind"])
def test_speed_cone_matches_the_reference_and_binds(method):
    basis, problem = small_problem(method)
    assert problem.speed_bound == 1.0
    fast, ref = solve(problem), solve_reference(problem)
    assert fast.status == ref.status == "optimal"
    assert fast.objective == pytest.approx(ref.objective, rel=1e-5)
    assert fast.traversability == pytest.approx(ref.traversability, rel=1e-4, abs=1e-6)
    # the bound binds: the box alone lets the optimum move faster than 1 somewhere
    _, boxed = small_problem(method, speed_bound=None)
    box_only = solve(boxed)
    assert fast.objective > box_only.objective * (1 + 1e-3)
    speed_box = np.linalg.norm(DensityFeedback(basis, box_only.v, box_only.w)(dense_grid()), axis=1)
    assert speed_box.max() > 1.05
    # and holds pointwise for the ratio feedback (a convex combination of w_k / v_k)
    speed = np.linalg.norm(DensityFeedback(basis, fast.v, fast.w)(dense_grid(240)), axis=1)
    assert speed.max() <= 1.0


def test_bad_speed_bound_is_named():
    for bad in (0.0, -1.0, np.inf):
        with pytest.raises(InputError, match=r"speed_bound=.*expected a positive finite"):
            small_problem("upwind", speed_bound=bad)


B0, L = 0.7, 1.0


def constant(x):
    return np.full(np.atleast_2d(x).shape[0], B0)


@pytest.fixture(scope="module")
def straight_run():
    """A diagonal run (45 degrees: the box's fastest direction) on a constant map."""
    dom = Box([0, 0], [10, 10])
    side = 21  # spacing h = 0.5
    basis = GaussianRBFGrid(dom, (side, side))
    data = generate_snapshots(SingleIntegrator(), dom, 30 * side * side, 0.01, seed=1)
    model = make_estimator("upwind", basis).fit(data).fetch_model()
    target, start = Disc((8.0, 8.0), 1.0), Disc((2.0, 2.0), 0.5)
    x0 = sample_initial([start], dom, 40, 0)
    exact = B0 * np.mean(np.hypot(*(x0 - target.centre).T) - target.radius) / L
    out = {"exact": exact, "h": 0.5}
    for name, sb in (("speed", L), ("box", None)):
        kw = dict(
            initial=initial_density([start]),
            target=target,
            traversability=constant,
            control_bound=[L, L],
            speed_bound=sb,
            boundary_layers=1,
        )
        g_min = minimum_gamma(build_problem(basis, model, gamma=None, **kw))
        sol = solve(build_problem(basis, model, gamma=1.05 * g_min, **kw))
        res = simulate(
            SingleIntegrator(),
            DensityFeedback(basis, sol.v, sol.w),
            x0,
            domain=dom,
            target=target,
            traversability=constant,
            dt=0.01,
            t_max=40.0,
        )
        assert res.metrics["reached"].all()
        out[name] = {
            "min_gamma": g_min,
            "predicted": sol.traversability,
            "simulated": float(res.metrics["int_b_dt"].mean()),
        }
    return out


@pytest.mark.slow
def test_straight_run_with_the_speed_bound_is_distance_times_b_over_L(straight_run):
    exact, h = straight_run["exact"], straight_run["h"]
    run = straight_run["speed"]
    # discretisation error: the chain's sink is the first centre inside the disc, up to a
    # diagonal step sqrt(2) h beyond its edge (measured 0.37 at h = 0.5, 0.23 at h = 0.25)
    tol = B0 * 1.5 * h
    assert exact - 1e-9 <= run["min_gamma"] <= exact + tol
    assert run["predicted"] <= 1.05 * run["min_gamma"] * (1 + 1e-9)
    # the vehicles: never faster than L (physics), and as fast as the program allows
    assert 0.99 * exact <= run["simulated"] <= exact + tol


@pytest.mark.slow
def test_box_bound_alone_runs_diagonally_faster_than_L(straight_run):
    """Without the speed bound a budget on int b dt does not pin down int b ds: along the
    diagonal the box |u_j| <= L allows speed sqrt(2) L."""
    exact = straight_run["exact"]
    box = straight_run["box"]
    assert box["simulated"] < 0.85 * exact
    assert box["simulated"] >= 0.99 * exact / np.sqrt(2)
    assert box["min_gamma"] < 0.85 * straight_run["speed"]["min_gamma"]
