"""The gamma row per distance (pfnav.program.gamma_row, ``traversability_per='distance'``):
policy iteration against the conic path (Clarabel), the cvxpy reference and the simplex on
the car's chain; the row's value on constant b and on a straight drive; what is refused;
the default (time) row unchanged."""

import dataclasses

import numpy as np
import pytest

from pfnav.control.simulate import simulate
from pfnav.errors import InputError
from pfnav.learning.backends import make_estimator
from pfnav.learning.basis import GaussianRBFGrid
from pfnav.program.cvxpy_form import solve_reference
from pfnav.program.gamma_row import TIME_WEIGHT, simulated_row
from pfnav.program.mdp import minimum_gamma_pi
from pfnav.program.problem import build_problem
from pfnav.program.solve import minimum_gamma, solve
from pfnav.world.dynamics import DubinsCar, SingleIntegrator, generate_snapshots
from pfnav.world.sets import Box, Disc, initial_density
from tests.program.car_scene import (
    CLARABEL,
    DOMAIN,
    TARGET,
    both_paths,
    car_chain,
    car_problem,
    lp_minimum_gamma,
)

PI = np.pi
DISTANCE = {"traversability_per": "distance", "time_weight": 0.05}


@pytest.fixture(scope="module")
def chain():
    return car_chain()


def problem(chain, **kw):
    return car_problem(chain, **kw)


def test_the_row_charges_b_over_the_reference_speed_on_the_speed_blocks(chain):
    time_row = problem(chain)
    pr = problem(chain, **DISTANCE)
    assert time_row.d2_flux is None and time_row.traversability_per == "time"
    np.testing.assert_allclose(pr.d2, 0.05 * time_row.d2, rtol=1e-15)
    assert pr.reference_speed == 3.0  # the speed's control_bound
    for bl, row in zip(pr.blocks, pr.d2_flux, strict=True):
        expected = time_row.d2[pr.active_mask] / 3.0 if bl.control == 0 else 0.0
        np.testing.assert_allclose(row, expected, rtol=1e-15)
    slow = problem(chain, reference_speed=1.5, **DISTANCE)
    np.testing.assert_allclose(slow.d2_flux, 2.0 * pr.d2_flux, rtol=1e-15)


@pytest.mark.parametrize("variant", [{}, {"obstacle_layers": 2}, {"time_weight": 0.0}])
def test_smallest_gamma_per_distance_is_the_lp_optimum(chain, variant):
    pr = problem(chain, **{**DISTANCE, **variant})
    lp = lp_minimum_gamma(pr)
    res = minimum_gamma_pi(pr)
    assert res.status == "optimal"
    assert res.objective == pytest.approx(lp, rel=1e-7)
    assert abs(res.gap) <= 1e-9 * res.objective
    # the row as each path builds it, to Clarabel's tolerance (through cvxpy its default
    # one: with time_weight = 0 the tight one ends 'optimal_inaccurate' on the free turns)
    assert minimum_gamma(pr, solver_options=CLARABEL, via="conic") == pytest.approx(lp, rel=1e-6)
    assert minimum_gamma(pr, via="cvxpy") == pytest.approx(lp, rel=1e-3)
    # |u_1| <= v_ref at every point: the row is at most (1 + time_weight) x the time row
    layers = {k: v for k, v in variant.items() if k != "time_weight"}
    time_min = minimum_gamma(problem(chain, **layers), via="policy_iteration")
    assert lp <= (1 + pr.time_weight) * time_min * (1 + 1e-9)


#: the forward-only car with a turning radius and charged losses (config dubins_curvature)
CURVED = {"curvature": 0.3, "collision_budget": 0.05, "leak_budget": 0.05, "loss_penalty": 300.0}


@pytest.mark.parametrize("variant", ["reverse", "turning_radius"])
@pytest.mark.parametrize("tightness", [None, 1.01, 1.3])
def test_policy_iteration_per_distance_matches_the_conic_path(chain, tightness, variant):
    free = problem(chain, **DISTANCE, **(CURVED if variant == "turning_radius" else {}))
    pr, ref, pi = both_paths(free, tightness)
    assert pi.status == "optimal" and ref.status.startswith("optimal")
    cert = pi.certificate
    assert -1e-12 * pi.objective <= cert["gap"] <= 1e-8 * pi.objective
    assert cert["dual_bound"] <= ref.objective * (1 + 1e-5)
    assert pi.objective == pytest.approx(ref.objective, rel=1e-5)
    assert pi.traversability == pytest.approx(ref.traversability, rel=1e-4)
    np.testing.assert_allclose(pi.v, ref.v, atol=1e-3 * ref.v.max())
    assert pi.gamma_row == {
        "traversability_per": "distance",
        "reference_speed": 3.0,
        "time_weight": 0.05,
    }
    if tightness is None:
        assert cert["multiplier"] == 0
    elif ref.traversability >= pr.gamma * (1 - 1e-4):  # the row binds, per distance
        assert cert["multiplier"] > 0
        assert pi.traversability == pytest.approx(pr.gamma, rel=1e-6)
    else:  # (the charged losses' optimum at 1.3 x the LP's smallest gamma is inside it)
        assert (variant, tightness) == ("turning_radius", 1.3)
        assert pi.traversability < pr.gamma


def test_the_cvxpy_reference_per_distance_matches_policy_iteration(chain):
    free = problem(chain, **DISTANCE)
    pr = dataclasses.replace(free, gamma=1.3 * lp_minimum_gamma(free))
    ref = solve_reference(pr)  # term by term, Clarabel's default tolerance
    pi = solve(pr, via="policy_iteration")
    assert ref.status == "optimal"
    assert ref.objective == pytest.approx(pi.objective, rel=1e-4)
    assert ref.traversability <= pr.gamma * (1 + 1e-6)
    assert ref.traversability == pytest.approx(pi.traversability, rel=1e-4)


def test_on_constant_b_the_row_is_b_times_length_over_speed_plus_time(chain):
    """b = 2 everywhere: the row of any point is 2 (E[length] / v_ref + time_weight E[T]),
    the predicted length being the speed blocks' fluxes."""
    beta = 2.0
    pr = problem(chain, traversability=lambda x: np.full(len(x), beta), **DISTANCE)
    pr = dataclasses.replace(pr, gamma=1.2 * lp_minimum_gamma(pr))
    pi = solve(pr, via="policy_iteration")
    v = pi.v[pr.active]
    # the PI point's fluxes per block: rates x cell times
    speed_flux = sum(
        pi.policy[b, pr.active] * v for b, bl in enumerate(pr.blocks) if bl.control == 0
    )
    length, expected_time = float(speed_flux.sum()), float(pr.c[pr.active_mask] @ v)
    assert pi.traversability == pytest.approx(
        beta * (length / 3.0 + 0.05 * expected_time), rel=1e-6
    )
    assert pi.expected_time == pytest.approx(expected_time, rel=1e-12)


def test_a_straight_drive_on_constant_b_accumulates_b_times_its_length():
    """A car driven straight at 2 m/s for 1.5 s on b = 0.4: int b ds = 0.4 x 3 m, and the
    row's simulated value is 0.4 x 3 / v_ref + time_weight x 0.4 x 1.5."""
    beta, speed = 0.4, 2.0
    res = simulate(
        DubinsCar(),
        lambda x: np.tile([speed, 0.0], (len(x), 1)),
        np.array([[-6.0, 0.0, 0.0]]),
        domain=Box([-10, -10, -PI], [10, 10, PI], periodic=(2,)),
        target=Disc((-2.0, 0.0), 1.0),  # reached after 3 m (at x = -3)
        traversability=lambda x: np.full(len(x), beta),
        dt=0.001,
        t_max=5.0,
    )
    m = res.metrics
    assert bool(m["reached"][0])
    length = float(m["path_length"][0])
    assert length == pytest.approx(3.0, abs=2 * speed * 0.001)
    assert float(m["int_b_ds"][0]) == pytest.approx(beta * length, rel=1e-12)
    settings = {"traversability_per": "distance", "reference_speed": 3.0, "time_weight": 0.05}
    row = simulated_row(settings, m["int_b_dt"].to_numpy(), m["int_b_ds"].to_numpy())
    time = float(m["time"][0])
    assert row[0] == pytest.approx(beta * length / 3.0 + 0.05 * beta * time, rel=1e-9)
    time_row = simulated_row({"traversability_per": "time"}, m["int_b_dt"], m["int_b_ds"])
    assert time_row[0] == pytest.approx(beta * time, rel=1e-9)


def test_what_the_distance_row_refuses(chain):
    basis, model = chain
    with pytest.raises(InputError, match=r"traversability_per='hours'; expected one of"):
        problem(chain, traversability_per="hours")
    with pytest.raises(InputError, match="only with traversability_per='distance'"):
        problem(chain, reference_speed=3.0)
    with pytest.raises(InputError, match="only with traversability_per='distance'"):
        problem(chain, time_weight=0.5)
    with pytest.raises(InputError, match=r"time_weight=-0.1; expected a finite number >= 0"):
        problem(chain, traversability_per="distance", time_weight=-0.1)
    with pytest.raises(InputError, match=r"reference_speed=0.0; expected a positive"):
        problem(chain, traversability_per="distance", reference_speed=0.0)
    with pytest.raises(InputError, match="without reference_speed needs a finite control_bound"):
        problem(chain, traversability_per="distance", control_bound=None)
    # the single integrator: both controls move the position (|u|_2 is not linear)
    domain = Box([-3, -3], [3, 3])
    data = generate_snapshots(SingleIntegrator(), domain, 2000, 0.01, seed=0)
    point = GaussianRBFGrid(domain, (7, 7))
    chain_2d = make_estimator("upwind", point).fit(data).fetch_model()
    with pytest.raises(InputError, match=r"needs a car: .*controls that move it: \[0, 1\]"):
        build_problem(
            point,
            chain_2d,
            initial=initial_density([Disc((1.0, 1.0), 0.6)]),
            target=TARGET,
            traversability=lambda x: np.ones(len(x)),
            gamma=None,
            control_bound=[1.0, 1.0],
            traversability_per="distance",
        )
    # a Galerkin model's speed flux is signed: |u_1| v is not linear in it
    data = generate_snapshots(DubinsCar(), DOMAIN, 6000, 0.01, seed=0)
    galerkin = make_estimator("edmd", basis).fit(data).fetch_model()
    with pytest.raises(InputError, match="signed \\(Galerkin\\) speed flux"):
        problem((basis, galerkin), **DISTANCE)


def test_the_time_row_is_the_default_and_unchanged(chain):
    pr = problem(chain)
    assert pr.traversability_per == "time" and pr.d2_flux is None
    assert pr.reference_speed is None and pr.time_weight is None
    assert TIME_WEIGHT == 0.05
    pr = dataclasses.replace(pr, gamma=1.2 * lp_minimum_gamma(pr))
    pi = solve(pr, via="policy_iteration")
    assert pi.gamma_row == {"traversability_per": "time"}
    assert pi.traversability == pytest.approx(float(pr.d2 @ pi.v[pr.free]), rel=1e-14)
