"""Loss budgets: the noise-aware program (issue 22; the chain plus a diffusion generator,
obstacles absorbing), the collision-probability and exit budgets as rows (conic path) and as
multipliers (policy iteration, pfnav.program.mdp_losses), the forward-only car's binding
loss budgets, and the policy feedback."""

import dataclasses

import numpy as np
import pytest
import scipy.sparse.linalg as spla

from pfnav.control.feedback import DensityFeedback, FeedbackData, feedback_for, policy_feedback
from pfnav.errors import InputError
from pfnav.learning.backends import make_estimator
from pfnav.learning.basis import GaussianRBFGrid
from pfnav.program.mdp import solve_policy_iteration
from pfnav.program.problem import GAMMA_SLACK, build_problem
from pfnav.program.solve import solve
from pfnav.world.dynamics import SingleIntegrator, generate_snapshots
from pfnav.world.sets import Box, Disc, initial_density
from pfnav.world.terrain import GaussianHills, ZeroOnTarget
from tests.program.car_scene import car_chain, car_problem

DOMAIN = Box([-3, -3], [3, 3])
TARGET = Disc((2.0, 0.0), 0.8)
CLARABEL = {"tol_feas": 1e-9, "tol_gap_abs": 1e-10, "tol_gap_rel": 1e-10}


@pytest.fixture(scope="module")
def chain():
    data = generate_snapshots(SingleIntegrator(), DOMAIN, 4000, 0.01, seed=3)
    basis = GaussianRBFGrid(DOMAIN, (9, 9))
    return basis, make_estimator("upwind", basis).fit(data).fetch_model()


def problem(chain, **kw):
    basis, model = chain
    b = ZeroOnTarget(GaussianHills(((0.0, 0.5),), (1.0,), (0.8,), (-3, 3, -3, 3)), TARGET, 0.5)
    args = dict(
        initial=initial_density([Disc((-2.0, 0.0), 0.8)]),
        target=TARGET,
        obstacles=[Disc((0.0, -0.5), 0.9)],
        traversability=b,
        gamma=None,
        control_bound=1.5,
        noise=0.4,
        collision_budget=0.05,
        leak_budget=1.0,
        loss_penalty=30.0,
    )
    args.update(kw)
    return build_problem(basis, model, **args)


def test_pure_diffusion_hits_an_absorbing_wall_with_the_gamblers_ruin_probability():
    """A row of centres between an absorbing obstacle (column 0) and the sink (column
    N - 1), diffusion along x only and no drift: from column i the chain's walk is
    symmetric, so the mass absorbed by the obstacle is (N - 1 - i) / (N - 1)."""
    n = 11
    domain = Box([0.0, 0.0], [1.0, 0.4])
    basis = GaussianRBFGrid(domain, (n, 3))
    d = basis.spacing[0]
    data = generate_snapshots(SingleIntegrator(), domain, 2000, 0.01, seed=1)
    model = make_estimator("upwind", basis).fit(data).fetch_model()
    wall = Disc((-100.0 + 0.1 * d, 0.2), 100.0)  # contains column 0 only
    sink = Disc((1.0 + 100.0 - 0.1 * d, 0.2), 100.0)  # column n - 1 only
    for i in (1, 3, 7):
        pr = build_problem(
            basis,
            model,
            initial=initial_density([Disc((i * d, 0.2), 0.45 * d)]),
            target=sink,
            obstacles=[wall],
            traversability=lambda x: np.ones(len(x)),
            gamma=None,
            control_bound=1.0,
            diffusion=(0.05, 0.0),
            collision_budget=1.0,
        )
        assert pr.m.sum() == pytest.approx(1.0) and pr.m.max() == pytest.approx(1.0)
        v = spla.spsolve(-pr.drift.tocsc(), pr.m)  # the occupation of u = 0
        hit = pr.collision[0] @ v
        assert hit == pytest.approx((n - 1 - i) / (n - 1), rel=1e-10)
        # the expected time to absorption: i (N - 1 - i) d^2 / (2 D)
        assert v.sum() == pytest.approx(i * (n - 1 - i) * d**2 / (2 * 0.05), rel=1e-10)


def test_zero_noise_is_todays_program(chain):
    """s = 0 adds a zero generator: the same program and the same optimum as without it,
    on the conic path and by policy iteration."""
    today = problem(chain, noise=None, collision_budget=0.0, leak_budget=0.0, loss_penalty=0.0)
    zero = problem(chain, noise=0.0, collision_budget=0.0, leak_budget=0.0, loss_penalty=0.0)
    assert abs(today.drift - zero.drift).max() == 0
    np.testing.assert_array_equal(today.collision, zero.collision)
    np.testing.assert_array_equal(today.drift_outflow, zero.drift_outflow)
    for gamma in (None, 1.0):
        a = solve(dataclasses.replace(today, gamma=gamma), via="conic", solver_options=CLARABEL)
        b = solve(dataclasses.replace(zero, gamma=gamma), via="conic", solver_options=CLARABEL)
        assert a.status == b.status == "optimal"
        assert b.objective == pytest.approx(a.objective, rel=1e-9)
        np.testing.assert_allclose(b.v, a.v, atol=1e-7 * a.v.max())
        pa = solve(dataclasses.replace(today, gamma=gamma), via="policy_iteration")
        pb = solve(dataclasses.replace(zero, gamma=gamma), via="policy_iteration")
        assert pb.objective == pa.objective
        np.testing.assert_array_equal(pb.v, pa.v)
        assert pb.objective == pytest.approx(a.objective, rel=1e-6)


@pytest.mark.parametrize(
    ("eps", "gamma"), [(0.3, None), (0.05, None), (0.01, None), (0.05, 0.8), (0.02, 0.8)]
)
def test_policy_iteration_meets_the_collision_budget_as_clarabel_does(chain, eps, gamma):
    """The budget's multiplier (policy iteration) against the row (Clarabel) on a noisy
    chain: the same optimum, the budget met with equality where it binds (0.3 does not),
    and with the gamma row binding too (0.8)."""
    pr = problem(chain, collision_budget=eps, gamma=gamma)
    ref = solve(pr, via="conic", solver_options=CLARABEL)
    pi = solve(pr, via="policy_iteration")
    assert ref.status == pi.status == "optimal"
    assert pi.objective == pytest.approx(ref.objective, rel=1e-7)
    assert pi.collision_mass == pytest.approx(ref.collision_mass, abs=1e-7)
    assert pi.leak_mass == pytest.approx(ref.leak_mass, abs=1e-6)
    assert pi.traversability == pytest.approx(ref.traversability, rel=1e-5)
    np.testing.assert_allclose(pi.v, ref.v, atol=1e-4 * ref.v.max())
    cert = pi.certificate
    assert cert["dual_bound"] <= ref.objective * (1 + 1e-7)
    assert cert["gap"] <= 1e-8 * pi.objective
    free = solve_policy_iteration(
        dataclasses.replace(pr, collision_budget=1.0),
        None if gamma is None else gamma * (1 - GAMMA_SLACK),
    )
    free_collided = free.v is not None and pi.collision_mass < eps * (1 - 1e-6)
    if eps == 0.3:  # not binding: the charged optimum already meets it
        assert cert["collision_multiplier"] == 0 and free_collided
    else:
        assert cert["collision_multiplier"] > 0
        assert pi.collision_mass == pytest.approx(eps, rel=1e-9)
    if gamma is not None and cert["multiplier"] > 0:
        assert pi.traversability == pytest.approx(gamma, rel=1e-6)


def test_more_noise_collides_more_and_a_budget_out_of_reach_is_infeasible(chain):
    hits = [
        solve(problem(chain, noise=s, collision_budget=1.0), via="conic").collision_mass
        for s in (0.1, 0.3, 0.6)
    ]
    assert 0 < hits[0] < hits[1] < hits[2]
    # h0 pressed against the obstacle: the noise alone carries more than 1e-4 into it
    near = problem(chain, initial=initial_density([Disc((0.0, 0.7), 0.3)]), collision_budget=1e-4)
    assert solve(near, via="conic").status.startswith("infeasible")
    assert solve(near, via="policy_iteration").status == "infeasible"


def test_bad_noise_settings_name_the_value(chain, tmp_path):
    with pytest.raises(InputError, match="collision_budget=1.5"):
        problem(chain, collision_budget=1.5)
    with pytest.raises(InputError, match="collision_budget=-0.1"):
        problem(chain, collision_budget=-0.1)
    with pytest.raises(InputError, match="noise=-0.2"):
        problem(chain, noise=-0.2)
    with pytest.raises(InputError, match="at most one"):
        problem(chain, noise=0.2, diffusion=0.02)
    with pytest.raises(InputError, match="diffusion at centre"):
        problem(chain, noise=None, diffusion=np.full((81, 2), -1.0))
    basis = chain[0]
    data = generate_snapshots(SingleIntegrator(), DOMAIN, 2000, 0.01, seed=3)
    galerkin = make_estimator("ansdmd", basis).fit(data).fetch_model()
    with pytest.raises(InputError, match="needs the Markov chain"):
        build_problem(
            basis,
            galerkin,
            initial=initial_density([Disc((-2.0, 0.0), 0.8)]),
            target=TARGET,
            traversability=lambda x: np.ones(len(x)),
            gamma=None,
            noise=0.1,
        )


def test_per_centre_diffusion_equals_the_uniform_one(chain):
    """A diffusion given per centre ``(P, n)`` (the learned one's layout) is the same
    program as the scalar ``D = s^2 / 2`` it repeats."""
    basis = chain[0]
    a = problem(chain, noise=0.3)
    b = problem(chain, noise=None, diffusion=np.full((basis.size, 2), 0.045))
    assert abs(a.drift - b.drift).max() < 1e-15


def test_policy_feedback_is_defined_off_the_density_and_keeps_the_bounds(chain):
    basis = chain[0]
    pr = problem(chain, noise=0.2, collision_budget=0.05)
    sol = solve(pr, via="policy_iteration")
    data = FeedbackData.of(sol, pr)
    law = feedback_for("policy", data, basis)
    ratio = DensityFeedback(basis, sol.v, sol.w)
    rng = np.random.default_rng(0)
    x = rng.uniform(-3, 3, (4000, 2))
    x = x[~TARGET.contains(x) & ~Disc((0.0, -0.5), 1.4).contains(x)]
    u = law(x)
    assert np.all(np.abs(u) <= 1.5 * (1 + 1e-9))
    assert law.n_undefined == 0  # every free point has a defined centre within the cutoff
    # where the density is negligible the ratio law has nothing to go on; the policy does
    thin = ratio.density(x) < 1e-6 * sol.v.max()
    assert thin.any() and np.all(np.linalg.norm(u[thin], axis=1) > 0)
    # the policy's own control at a defined centre with all neighbours alike is returned
    constant = np.where(np.isfinite(data.policy), 0.7, np.nan)
    np.testing.assert_allclose(policy_feedback(basis, constant)(x), 0.7, rtol=1e-12)
    with pytest.raises(InputError, match="without a policy"):
        feedback_for("policy", FeedbackData(sol.v, sol.w), basis)


@pytest.mark.parametrize("eps", [0.3, 0.02])
def test_the_smallest_gamma_under_the_collision_budget_is_the_lps(chain, eps):
    """The linear MDP charges nothing for lost mass, so without the budget's multiplier the
    smallest gamma would send mass into the obstacle; with it, it is the LP's optimum."""
    from pfnav.program.solve import minimum_gamma

    pr = problem(chain, collision_budget=eps, loss_penalty=0.0)
    lp = minimum_gamma(pr, via="conic", solver_options=CLARABEL)
    pi = minimum_gamma(pr, via="policy_iteration")
    assert pi == pytest.approx(lp, rel=1e-5)


@pytest.mark.parametrize(
    ("collision", "leak", "gamma"),
    [(1.0, 0.007, None), (1.0, 0.0075, 0.8), (0.05, 0.0075, None), (0.03, 0.009, 0.8)],
)
def test_policy_iteration_meets_binding_exit_budgets_as_clarabel_does(
    chain, collision, leak, gamma
):
    """The exit (leak) row by its multiplier, alone and inside the collision row's search
    (both binding), against Clarabel's rows: the same optimum, each binding budget met with
    equality, a certificate whose gap closes."""
    pr = problem(chain, collision_budget=collision, leak_budget=leak, gamma=gamma)
    free = solve(dataclasses.replace(pr, leak_budget=1.0), via="conic", solver_options=CLARABEL)
    assert free.leak_mass > leak  # the exit budget binds
    ref = solve(pr, via="conic", solver_options=CLARABEL)
    pi = solve(pr, via="policy_iteration")
    assert ref.status == pi.status == "optimal"
    assert pi.objective == pytest.approx(ref.objective, rel=1e-7)
    assert pi.leak_mass == pytest.approx(leak, rel=1e-9)
    assert pi.collision_mass <= collision * (1 + 1e-9)
    assert pi.collision_mass == pytest.approx(ref.collision_mass, abs=1e-6)
    cert = pi.certificate
    assert cert["leak_multiplier"] > 0
    assert (cert["collision_multiplier"] > 0) == (ref.collision_mass >= collision * (1 - 1e-6))
    assert cert["dual_bound"] <= ref.objective * (1 + 1e-7)
    assert cert["gap"] <= 1e-8 * pi.objective
    if gamma is not None and cert["multiplier"] > 0:
        assert pi.traversability == pytest.approx(gamma, rel=1e-6)


@pytest.fixture(scope="module")
def car():
    return car_chain()


@pytest.mark.parametrize(("budget", "curvature"), [(0.05, 0.3), (0.02, 0.3), (0.05, 1e-6)])
def test_the_forward_only_cars_binding_loss_budgets_match_clarabel(car, budget, curvature):
    """Without a charge on lost mass the forward-only car's optimum fills both budgets (the
    cheapest trip loses the mass at once): policy iteration, which refused that program by
    name before the loss rows had multipliers, now meets Clarabel's optimum."""
    pr = car_problem(
        car, curvature=curvature, collision_budget=budget, leak_budget=budget, loss_penalty=0.0
    )
    ref = solve(pr, via="conic", solver_options=CLARABEL)
    assert ref.leak_mass == pytest.approx(budget, rel=1e-4)  # binds
    pi = solve(pr, via="policy_iteration")
    assert pi.status == "optimal" and ref.status.startswith("optimal")
    assert pi.objective == pytest.approx(ref.objective, rel=1e-5)
    assert pi.leak_mass == pytest.approx(budget, rel=1e-9)
    assert pi.collision_mass <= budget * (1 + 1e-9)
    assert pi.certificate["dual_bound"] <= ref.objective * (1 + 1e-5)
    assert pi.certificate["gap"] <= 1e-8 * pi.objective
