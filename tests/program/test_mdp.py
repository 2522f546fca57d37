"""The chain's program solved as an MDP by policy iteration (pfnav.program.mdp) against the conic
path (Clarabel) on the same program; its certificate; what it refuses."""

import dataclasses

import numpy as np
import pytest

from pfnav.errors import InputError
from pfnav.learning.backends import make_estimator
from pfnav.learning.basis import GaussianRBFGrid
from pfnav.program.chain_mdp import chain_mdp, onto_speed_ball
from pfnav.program.mdp import check_options, minimum_gamma_pi
from pfnav.program.problem import build_problem
from pfnav.program.solve import minimum_gamma, solve
from pfnav.world.dynamics import SingleIntegrator, generate_snapshots
from pfnav.world.sets import Box, Disc, initial_density
from tests.navigation_scene import DOMAIN, TARGET, scene_arguments

CLARABEL = {"tol_feas": 1e-9, "tol_gap_abs": 1e-10, "tol_gap_rel": 1e-10}


@pytest.fixture(scope="module")
def chain(scene_data):
    basis = GaussianRBFGrid(DOMAIN, (9, 9))
    return basis, make_estimator("upwind", basis).fit(scene_data).fetch_model()


def problem(chain, **kw):
    """The scene's program on the chain, control bound 1.5, updated by ``kw``."""
    basis, model = chain
    return build_problem(basis, model, **scene_arguments(**{"control_bound": 1.5, **kw}))


def assert_same_optimum(pi, ref, rel=2e-6):
    assert pi.status == ref.status == "optimal"
    assert pi.objective == pytest.approx(ref.objective, rel=rel)
    assert pi.traversability == pytest.approx(ref.traversability, rel=1e-5)
    np.testing.assert_allclose(pi.v, ref.v, atol=1e-3 * ref.v.max())
    np.testing.assert_allclose(pi.w, ref.w, atol=1e-3 * np.abs(ref.w).max())
    assert pi.liouville_residual < 1e-9  # a policy's occupation solves the equation exactly
    assert pi.collision_mass == 0.0 and pi.leak_mass == 0.0


VARIANTS = {
    "box": {},
    "speed_bound": {"speed_bound": 1.2},
    "speed_bound_inside_box": {"speed_bound": 1.2, "control_bound": 2.0},
    "box_narrower_than_speed": {"speed_bound": 1.2, "control_bound": 1.0},
    "unequal_weights": {"speed_bound": 1.2, "control_weight": [1.0, 3.0]},
    "implied_face_rows": {"boundary_layers": 1},
    # rows that bind: half-planes of the u_j+, u_j- action sets (pfnav.program.mdp_car.RowPolygon)
    "binding_face_rows": {"boundary_layers": 2},
    # lost mass charged: the budget does not bind at the optimum, its row is checked
    "charged_collisions": {"collision_budget": 0.05, "loss_penalty": 100.0},
    # on this 9 x 9 grid every flux towards the obstacle from its first layer enters it
    "implied_obstacle_rows": {"obstacle_layers": 1},
    "distance_weight": {"q_weight": 5.0},
}


@pytest.mark.slow
@pytest.mark.parametrize("variant", VARIANTS)
@pytest.mark.parametrize("tightness", [None, 1.01, 1.3, 3.0])
def test_policy_iteration_matches_the_conic_path(chain, variant, tightness):
    """Without gamma, and with gamma = 1.01 / 1.3 / 3 x its smallest value (1.3 on this map
    is where the best route switches sides of the hill: the optimum mixes two policies)."""
    free = problem(chain, **VARIANTS[variant])
    pr = free
    if tightness is not None:
        pr = dataclasses.replace(free, gamma=tightness * minimum_gamma(free, via="conic"))
    pi = solve(pr, via="policy_iteration")
    ref = solve(pr, via="conic", solver_options=CLARABEL)
    assert_same_optimum(pi, ref)
    cert = pi.certificate
    # weak duality: the bound is below the optimum (Clarabel's, up to its tolerance)
    assert cert["dual_bound"] <= ref.objective * (1 + 1e-6)
    assert -1e-12 * pi.objective <= cert["gap"] <= 1e-8 * pi.objective + 1e-12  # round-off
    if tightness is not None:
        assert pi.traversability <= pr.gamma
        assert cert["multiplier"] > 0
    else:
        assert cert["multiplier"] == 0


@pytest.mark.parametrize("variant", ["box", "speed_bound", "implied_face_rows"])
def test_smallest_gamma_is_the_lp_optimum(chain, variant):
    pr = problem(chain, **VARIANTS[variant])
    lp = minimum_gamma(pr, via="conic", solver_options=CLARABEL)
    res = minimum_gamma_pi(pr)
    assert res.status == "optimal"
    assert res.objective == pytest.approx(lp, rel=1e-6)
    assert minimum_gamma(pr, via="policy_iteration") == res.objective
    # the linear MDP's value is its own certificate: m^T V = d2 v
    assert abs(res.gap) <= 1e-9 * res.objective


def test_straight_run_at_full_speed_has_the_analytic_cost():
    """A corridor of cells, b = 1, no control cost weight beyond time, speed bound 1: the
    linear MDP's smallest int b dt from a cell d cells before the sink is d spacings / 1."""
    domain = Box([0.0, 0.0], [9.0, 1.0])
    basis = GaussianRBFGrid(domain, (10, 2))  # centres at x = 0, 1, ..., 9 and y = 0, 1
    data = generate_snapshots(SingleIntegrator(), domain, 2000, 0.01, seed=0)
    model = make_estimator("upwind", basis, stencil="axis").fit(data).fetch_model()
    target = Disc((9.0, 0.5), 0.8)  # the sink: the column x = 9
    start = Disc((0.0, 0.5), 0.3)  # h0 in the cells of the column x = 0
    pr = build_problem(
        basis,
        model,
        initial=initial_density([start]),
        target=target,
        traversability=lambda x: np.ones(len(x)),
        gamma=None,
        control_bound=1.0,
        speed_bound=1.0,
    )
    res = minimum_gamma_pi(pr)
    # mass enters at cell 0 and moves 9 cells of width 1 at speed 1: 9 s at b = 1
    assert res.objective == pytest.approx(9.0, rel=1e-9)


def test_infeasible_gamma_and_unreachable_mass_are_infeasible(chain):
    free = problem(chain)
    low = dataclasses.replace(free, gamma=0.5 * minimum_gamma(free, via="conic"))
    assert solve(low, via="policy_iteration").status == "infeasible"
    assert solve(low, via="conic").status == "infeasible"
    # h0 inside a ring of obstacles: no move leaves it
    walled = problem(
        chain,
        initial=initial_density([Disc((-2.0, 0.0), 0.2)]),
        obstacles=[
            Disc((-2.0 + 1.5 * np.cos(t), 1.5 * np.sin(t)), 0.6) for t in np.arange(8) * np.pi / 4
        ],
    )
    assert solve(walled, via="policy_iteration").status == "infeasible"
    assert solve(walled, via="conic").status.startswith("infeasible")


def test_speed_ball_minimiser_against_a_brute_force_search():
    rng = np.random.default_rng(0)
    m, n = 2, 200
    e = rng.normal(size=(m, n))
    w = rng.uniform(0.0, 2.0, size=(m, n))
    w[:, :50] = 0.0  # the linear problem
    w[1, 50:100] = w[0, 50:100]  # equal weights
    lim = np.array([[1.0], [0.7]])
    speed = 0.9
    e_neg = np.minimum(e, 0.0)
    with np.errstate(divide="ignore", invalid="ignore"):
        s0 = np.clip(np.where(w > 0, -e_neg / (2 * w), np.where(e_neg < 0, np.inf, 0)), 0, lim)
    s = onto_speed_ball(s0, e_neg, w, lim, speed)
    grid = np.stack(np.meshgrid(np.linspace(0, 1, 401), np.linspace(0, 0.7, 281)), -1).reshape(
        -1, 2
    )
    grid = grid[np.linalg.norm(grid, axis=1) <= speed]
    for k in range(n):

        def f(x, k=k):
            return (w[:, k] * x**2).sum(-1) + (e_neg[:, k] * x).sum(-1)

        assert np.linalg.norm(s[:, k]) <= speed * (1 + 1e-12)
        assert np.all(s[:, k] <= lim[:, 0] + 1e-12) and np.all(s[:, k] >= 0)
        assert f(s[:, k]) <= f(grid).min() + 1e-9


def test_what_is_not_an_mdp_is_refused(chain, scene_data):
    # (a binding loss row is solved by its multiplier: tests/program/test_mdp_losses.py)
    # rows towards the obstacle bind both controls' fluxes; with a speed bound no row is
    # a half-plane of one control's action set
    for layers in ({"obstacle_layers": 2}, {"boundary_layers": 2, "speed_bound": 1.2}):
        with pytest.raises(InputError, match="no-approach row that can bind"):
            chain_mdp(problem(chain, **layers))
    with pytest.raises(InputError, match="curvature cone with a speed_bound"):
        chain_mdp(problem(chain, curvature=0.1, speed_bound=1.2))
    basis = GaussianRBFGrid(DOMAIN, (7, 7))
    edmd = make_estimator("ansdmd", basis).fit(scene_data).fetch_model()
    galerkin = build_problem(
        basis,
        edmd,
        initial=initial_density([Disc((-2.0, 0.0), 0.8)]),
        target=TARGET,
        traversability=lambda x: np.ones(len(x)),
        gamma=None,
        control_bound=1.5,
    )
    with pytest.raises(InputError, match="chain's program"):
        solve(galerkin, via="policy_iteration")
    with pytest.raises(InputError, match="policy-iteration option 'tol_feas'"):
        check_options({"tol_feas": 1e-7})
    with pytest.raises(InputError, match="max_iter=0"):
        check_options({"max_iter": 0})
    with pytest.raises(InputError, match="gap_rtol='tight'"):
        check_options({"gap_rtol": "tight"})


def test_a_2d_stencil_keeps_the_grids_order(chain):
    """A 2-D stencil is a band of width ~sqrt(n) in the grid's order, the order SuperLU
    factors fastest: the MDP keeps it (ChainMDP.ordering)."""
    mdp = chain_mdp(problem(chain))
    order, inverse = mdp.ordering
    assert np.array_equal(order, np.arange(mdp.n)) and np.array_equal(inverse, order)
