"""Policy iteration on the Dubins car's chain (pfnav.program.mdp, pfnav.program.mdp_car) against the conic
path (Clarabel): the curvature cone, the charged lost mass, no-approach rows as half-planes
of the centres' action sets; the per-centre minimiser against a brute-force search; what
is refused."""

import dataclasses

import numpy as np
import pytest

from pfnav.errors import InputError
from pfnav.program.chain_mdp import chain_mdp
from pfnav.program.mdp import evaluate, minimum_gamma_pi, solve_policy_iteration
from pfnav.program.mdp_car import curved_polygon, curved_speeds, polygon_minimum
from pfnav.program.problem import GAMMA_SLACK, NoApproachRows
from pfnav.program.solve import minimum_gamma, solve
from tests.program.car_scene import (
    CLARABEL,
    both_paths,
    car_chain,
    car_problem,
    lp_minimum_gamma,
)

#: the forward-only car's losses (config dubins_curvature): 5 % each, charged 300 per unit
LOSSES = {"collision_budget": 0.05, "leak_budget": 0.05, "loss_penalty": 300.0}


@pytest.fixture(scope="module")
def chain():
    return car_chain()


def problem(chain, **kw):
    return car_problem(chain, **kw)


VARIANTS = {
    "reverse": {},
    "reverse_face_rows": {"boundary_layers": 2},
    "reverse_obstacle_rows": {"obstacle_layers": 2, "control_weight": [1.0, 3.0]},
    "forward_only": {"curvature": 1e-6, **LOSSES},
    "turning_radius": {"curvature": 0.3, **LOSSES},
    "turning_radius_weighted": {
        "curvature": 0.3,
        **LOSSES,
        "control_weight": [2.0, 0.5],
        "q_weight": 3.0,
    },
}


def assert_feasible(pi, pr):
    """Policy iteration's point meets every row of the program exactly."""
    assert pi.liouville_residual < 1e-9
    assert pi.collision_mass <= pr.collision_budget * (1 + 1e-9)
    assert pi.leak_mass <= pr.leak_budget * (1 + 1e-9)
    if pr.gamma is not None:
        assert pi.traversability <= pr.gamma
    w, v = pi.w[:, pr.active], pi.v[pr.active]
    assert np.all(np.abs(w) <= np.asarray(pr.control_bound)[:, None] * v[None] * (1 + 1e-9))
    if pr.curvature is not None:
        assert np.all(pr.curvature * np.abs(w[1]) <= w[0] * (1 + 1e-9) + 1e-15)


@pytest.mark.slow
@pytest.mark.parametrize("variant", VARIANTS)
@pytest.mark.parametrize("tightness", [None, 1.01, 1.3, 3.0])
def test_policy_iteration_matches_the_conic_path_on_the_car(chain, variant, tightness):
    # a binding loss budget is solved by its multiplier (pfnav.program.mdp_losses)
    pr, ref, pi = both_paths(problem(chain, **VARIANTS[variant]), tightness)
    assert pi.status == "optimal" and ref.status.startswith("optimal")
    assert_feasible(pi, pr)
    cert = pi.certificate
    assert -1e-12 * pi.objective <= cert["gap"] <= 1e-8 * pi.objective  # round-off below 0
    # Next to the obstacle's rows, 1 % above the smallest gamma, Clarabel stops 2e-4 below
    # the optimum (its smallest gamma is 3e-6 below the simplex's there, policy
    # iteration's 1e-8 above it: tests/program/test_mdp_car.py::test_smallest_gamma_is_the_lp_optimum)
    rel = 5e-4 if (variant, tightness) == ("reverse_obstacle_rows", 1.01) else 1e-5
    # weak duality: the bound is below the optimum (Clarabel's, up to its tolerance)
    assert cert["dual_bound"] <= ref.objective * (1 + rel)
    assert pi.objective == pytest.approx(ref.objective, rel=rel)
    assert pi.collision_mass == pytest.approx(ref.collision_mass, abs=1e-5)
    assert pi.leak_mass == pytest.approx(ref.leak_mass, abs=1e-5)
    if variant != "reverse_obstacle_rows":
        np.testing.assert_allclose(pi.v, ref.v, atol=1e-3 * ref.v.max())
    # (with the obstacle's rows the optimum is not unique: at one cell beside the obstacle
    # the two paths spread the same cost over the headings differently)
    if tightness is None:
        assert cert["multiplier"] == 0
    elif cert["multiplier"] > 0:  # the gamma row binds
        assert pi.traversability == pytest.approx(pr.gamma, rel=1e-6)


@pytest.mark.slow
def test_a_mixture_of_two_policies_matches_the_conic_optimum(chain):
    """At 1.14 x the smallest gamma the turning-radius car's optimum is no policy's
    occupation: the gamma row's multiplier sits where the best policy switches, and the
    point returned mixes the bracket's two policies (1 % of the largest cell time away from
    the feasible end's occupation)."""
    free = problem(chain, **VARIANTS["turning_radius"])
    pr = dataclasses.replace(free, gamma=1.14 * lp_minimum_gamma(free))
    res = solve_policy_iteration(pr, pr.gamma * (1 - GAMMA_SLACK))
    mdp = chain_mdp(pr)
    end = evaluate(mdp, res.rates[:, mdp.keep], mdp.base + res.multiplier * mdp.d2, mdp.quadratic)
    assert np.abs(end.v - res.v[mdp.keep]).max() > 5e-3 * res.v.max()
    pi = solve(pr, via="policy_iteration")
    ref = solve(pr, via="conic", solver_options=CLARABEL)
    assert pi.objective == pytest.approx(ref.objective, rel=1e-5)
    np.testing.assert_allclose(pi.v, ref.v, atol=1e-3 * ref.v.max())
    assert pi.traversability == pytest.approx(pr.gamma, rel=1e-6)


@pytest.mark.parametrize("variant", ["reverse", "reverse_face_rows", "reverse_obstacle_rows"])
def test_smallest_gamma_is_the_lp_optimum(chain, variant):
    pr = problem(chain, **VARIANTS[variant])
    lp = lp_minimum_gamma(pr)
    res = minimum_gamma_pi(pr)
    assert res.status == "optimal"
    assert res.objective == pytest.approx(lp, rel=1e-7)
    # Clarabel's interior point meets the LP to its tolerance (~1e-5 here, below it)
    assert minimum_gamma(pr, via="conic") == pytest.approx(lp, rel=1e-4)
    assert abs(res.gap) <= 1e-9 * res.objective


def test_a_fixed_loss_budget_below_the_smallest_gamma_points_loss_is_refused(chain):
    """The smallest gamma charges lost mass (it does not search the leak row's multiplier):
    where its charged point loses more than a fixed budget it refuses by name."""
    tight = {**LOSSES, "leak_budget": 0.01}  # the smallest-gamma point loses 1.7 % here
    with pytest.raises(InputError, match="the smallest gamma: .*leak_budget=0.01 binds"):
        minimum_gamma(problem(chain, curvature=0.3, **tight), via="policy_iteration")


@pytest.mark.parametrize("variant", ["forward_only", "turning_radius"])
def test_the_forward_only_smallest_gamma_charges_lost_mass(chain, variant):
    """Under positive loss budgets the smallest gamma is the charged MDP's (lost mass
    charged at the order of the costs to go): above the LP's, which spends the budget on
    lowering d2 v, within the budgets, and a factor of it solves without the budget
    binding (the planner's gamma_over_min)."""
    pr = problem(chain, **VARIANTS[variant])
    res = minimum_gamma_pi(pr)
    assert res.status == "optimal"
    lp = lp_minimum_gamma(pr)
    assert lp < res.objective < 1.35 * lp
    assert res.dual_bound == pytest.approx(res.objective, rel=1e-8)
    at_min = solve(
        dataclasses.replace(pr, gamma=res.objective * (1 + 1e-6)), via="policy_iteration"
    )
    for factor in (1.01, 1.2):
        pi = solve(dataclasses.replace(pr, gamma=factor * res.objective), via="policy_iteration")
        assert pi.status == "optimal"
        assert_feasible(pi, pr if pr.gamma is None else dataclasses.replace(pr, gamma=None))
        assert pi.traversability <= factor * res.objective * (1 + 1e-9)
        assert pi.leak_mass + pi.collision_mass <= 0.05
    assert at_min.leak_mass + at_min.collision_mass <= 0.05


def test_what_the_car_path_refuses(chain):
    with pytest.raises(InputError, match="curvature cone with a speed_bound"):
        chain_mdp(problem(chain, curvature=0.3, speed_bound=2.0, **LOSSES))
    with pytest.raises(InputError, match="finite control_bound"):
        chain_mdp(problem(chain, curvature=0.3, control_bound=None, **LOSSES))
    with pytest.raises(InputError, match="speed_bound or the curvature cone"):
        chain_mdp(problem(chain, curvature=0.3, boundary_layers=2, **LOSSES))
    rows = problem(chain, boundary_layers=1)
    base = rows.no_approach[0]
    mixed = dataclasses.replace(
        rows, no_approach=(NoApproachRows(base.index, base.drift, np.abs(base.blocks) + 0.5),)
    )
    with pytest.raises(InputError, match="binds the fluxes of controls \\[0, 1\\]"):
        chain_mdp(mixed)
    pushed = dataclasses.replace(
        rows, no_approach=(NoApproachRows(base.index, base.drift + 0.5, 0 * base.blocks),)
    )
    with pytest.raises(InputError, match="the drift moves towards it"):
        chain_mdp(pushed)


def _brute_force(H, g, A, b, lo, hi, n_grid=241):
    axes = [np.linspace(lo[i], hi[i], n_grid) for i in range(2)]
    grid = np.stack(np.meshgrid(*axes), -1).reshape(-1, 2)
    grid = grid[np.all(grid @ A.T <= b + 1e-12, axis=1)]
    return np.einsum("nd,de,ne->n", grid, H, grid) + grid @ g


def _check(x, H, g, A, b, lo, hi):
    f = x @ H @ x + g @ x
    assert np.all(A @ x <= b + 1e-9 * (1 + np.abs(b)))
    # the grid's spacing bounds how far its best point can be above the minimum
    assert f <= _brute_force(H, g, A, b, lo, hi).min() + 1e-9


def test_curvature_minimiser_against_a_brute_force_search():
    rng = np.random.default_rng(1)
    n = 120
    e = rng.normal(scale=2.0, size=(2, n))
    w = rng.uniform(0.0, 2.0, size=(2, n))
    w[:, :30] = 0.0  # the linear MDP: a vertex
    lim = np.stack([rng.uniform(0.2, 3.0, n), rng.uniform(0.2, 3.0, n)])
    e2 = np.minimum(e[1], 0.0)
    for curvature in (1e-6, 0.3, 2.0):
        s = curved_speeds(e[0], e2, w, lim, curvature)
        A, b = curved_polygon(lim, curvature)
        H = np.zeros((n, 2, 2))
        H[:, 0, 0], H[:, 1, 1] = w
        general = polygon_minimum(H, np.column_stack([e[0], e2]), A, b).T

        def f(x):
            return (w * x**2).sum(0) + e[0] * x[0] + e2 * x[1]

        # the closed form is the general minimiser's candidates written out (a vertex
        # may tie with another where W = 0: compare the minima)
        np.testing.assert_allclose(f(s), f(general), rtol=1e-12, atol=1e-12)
        for k in range(n):
            H = np.diag(w[:, k])
            _check(s[:, k], H, np.array([e[0, k], e2[k]]), A[k], b[k], [0, 0], lim[:, k])


def test_row_polygon_minimiser_against_a_brute_force_search():
    """``W (a+ + a-)^2 + e+ a+ + e- a-`` (singular) over ``a >= 0``, ``a+ + a- <= L`` and
    one or two no-approach rows through the origin or with slack."""
    rng = np.random.default_rng(2)
    n = 150
    box = np.array([[-1.0, 0.0], [0.0, -1.0], [1.0, 1.0]])
    for k in range(n):
        lim = rng.uniform(0.5, 3.0)
        w = 0.0 if k < 30 else rng.uniform(0.0, 2.0)
        r = rng.normal(size=(1 + k % 2, 2))
        slack = np.where(rng.random(r.shape[0]) < 0.5, 0.0, rng.uniform(0.0, 1.0, r.shape[0]))
        A = np.vstack([box, r])
        b = np.concatenate([[0.0, 0.0, lim], slack])
        H = w * np.ones((2, 2))
        g = rng.normal(scale=2.0, size=2)
        x = polygon_minimum(H[None], g[None], A[None], b[None])[0]
        _check(x, H, g, A, b, [0, 0], [lim, lim])


@pytest.mark.parametrize("variant", ["forward_only", "turning_radius"])
def test_the_smallest_gamma_under_the_collision_search_still_charges_the_leak(chain, variant):
    """minimum_gamma(via="policy_iteration") with a positive collision budget searches the
    collision row's multiplier (pfnav.program.mdp_losses); the leak budget is not that
    search's, so the smallest gamma still charges leaked mass. Without that charge the
    point loses most of the mass through the faces (the forward-only car of Example 2 lost
    90 % at 18 x 18 x 8) and the leak budget is refused as binding."""
    from pfnav.program.mdp_losses import minimum_gamma_collision

    pr = problem(chain, **VARIANTS[variant])
    res = minimum_gamma_collision(pr)  # raises where a loss budget binds
    assert res.status == "optimal"
    assert minimum_gamma(pr, via="policy_iteration") == res.objective
    lp = lp_minimum_gamma(pr)
    assert lp < res.objective < 1.35 * lp
    assert res.dual_bound <= res.objective * (1 + 1e-9)
    pi = solve(dataclasses.replace(pr, gamma=1.01 * res.objective), via="policy_iteration")
    assert pi.status == "optimal" and pi.traversability <= 1.01 * res.objective * (1 + 1e-9)


def test_the_lu_order_is_a_permutation_and_evaluation_matches_a_direct_solve(chain):
    """The car's 3-D grid is no band in its own order, so its MDP takes the minimum-degree
    order (ChainMDP.ordering); a policy's value and cell times in that order equal a direct
    sparse solve of G(a) in the grid's order. costed() shares the order and refuses a
    change of the moves."""
    import scipy.sparse.linalg as spla

    from pfnav.program.chain_mdp import BAND_WIDTHS, initial_policy

    mdp = chain_mdp(problem(chain, curvature=0.3, **LOSSES))
    order, inverse = mdp.ordering
    rows, cols, _ = mdp._entries
    assert np.max(np.abs(rows - cols)) > BAND_WIDTHS * np.sqrt(mdp.n)
    assert not np.array_equal(order, np.arange(mdp.n))
    assert np.array_equal(np.sort(order), np.arange(mdp.n))
    assert np.array_equal(order[inverse], np.arange(mdp.n))
    rates = initial_policy(mdp)
    G = mdp.generator(rates)
    assert abs(mdp.generator(rates, ordered=True) - G[order][:, order]).max() == 0
    pv = evaluate(mdp, rates, mdp.base + mdp.d2, mdp.quadratic)
    np.testing.assert_allclose(pv.v, spla.spsolve(G.tocsc(), -mdp.m), rtol=1e-10, atol=1e-14)
    value = spla.spsolve(G.T.tocsc(), -pv.running)
    np.testing.assert_allclose(pv.value, value, rtol=1e-10, atol=1e-14)
    cheaper = mdp.costed(base=0.5 * mdp.base)
    assert cheaper.ordering is mdp.ordering
    with pytest.raises(InputError, match=r"costed\(\) changes \['blocks'\]"):
        mdp.costed(blocks=mdp.blocks)
