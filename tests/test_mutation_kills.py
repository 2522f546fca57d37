"""Tests written to kill the survivors of the mutation run (docs/mutation.md).

Each test names the module it guards; every one is an analytic case or checks a message
that a user reads (the key, the row, the count), so a one-line change of the code makes it
fail. ``tools/run_mutation.sh MODULE`` reruns the mutation analysis with them.
"""

import numpy as np
import pytest
import scipy.sparse as sp

from pfnav.baselines.path_metrics import line_integral, resample, score_path
from pfnav.errors import InputError


# --- pfnav.baselines.path_metrics ------------------------------------------------------------------
def quadratic_map(x):
    """b(x) = x1^2: not affine, so the trapezoid rule's result depends on the step."""
    return np.atleast_2d(x)[:, 0] ** 2


def test_score_path_uses_its_step_and_counts_vertices():
    path = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0]])
    coarse = score_path(path, quadratic_map, step=0.5)
    # trapezoid on [0, 1] with h = 0.5 of x^2: (0 + 2 * 0.25 + 1) * 0.5 / 2 = 0.375, then
    # b = 1 along the vertical unit segment
    assert coarse.cost == pytest.approx(0.375 + 1.0, abs=1e-12)
    assert coarse.step == 0.5
    assert coarse.n_vertices == 3
    fine = score_path(path, quadratic_map)
    assert fine.cost == pytest.approx(1.0 / 3.0 + 1.0, abs=1e-4)


def test_a_segment_shorter_than_the_step_is_one_piece():
    points, weights = resample([[0.0, 0.0], [0.004, 0.0], [0.004, 0.003]], step=0.01)
    np.testing.assert_allclose(points, [[0.0, 0.0], [0.004, 0.0], [0.004, 0.003]])
    np.testing.assert_allclose(weights, [0.002, 0.0035, 0.0015])


def test_path_errors_name_the_path_and_the_bad_row():
    bad = [[0.0, 0.0], [1.0, 0.0], [np.inf, 2.0], [3.0, 3.0]]
    with pytest.raises(InputError, match=r"^path has a non-finite vertex \[inf, 2.0\] at row 2;"):
        score_path(bad, quadratic_map)
    with pytest.raises(InputError, match=r"^path has 1 point"):
        score_path([[0.0, 0.0]], quadratic_map)


def test_map_errors_name_the_number_of_points_and_the_quantity():
    path = [[0.0, 0.0], [0.05, 0.0]]  # 6 nodes at step 0.01
    with pytest.raises(InputError, match=r"shape \(6, 2\) for 6 points; expected \(6,\)"):
        line_integral(path, lambda x: np.ones((np.atleast_2d(x).shape[0], 2)))
    with pytest.raises(InputError, match=r"^traversability along the path has a negative"):
        line_integral(path, lambda x: -np.ones(np.atleast_2d(x).shape[0]))


# --- pfnav.learning.markov: upwind_generator against a loop over the centres, face_outflow --------
def reference_upwind_generator(basis, velocity, stencil):
    """Dense generator built centre by centre from the rule of the docstring."""
    p, n = basis.size, basis.dim
    gen = np.zeros((p, p))
    for k in range(p):
        idx = np.array(np.unravel_index(k, basis.shape))
        z = np.asarray(velocity[k], dtype=float) / np.asarray(basis.spacing)
        moves = []
        first = 0 if stencil == "axis" else 2
        for i in range(first, n):
            step = np.zeros(n, dtype=int)
            step[i] = 1 if z[i] > 0 else -1
            moves.append((step, abs(z[i])))
        if stencil == "diagonal":
            s = [1 if z[0] > 0 else -1, 1 if z[1] > 0 else -1]
            diagonal_step = np.zeros(n, dtype=int)
            diagonal_step[:2] = s
            moves.append((diagonal_step, min(abs(z[0]), abs(z[1]))))
            straight = np.zeros(n, dtype=int)
            major = 0 if abs(z[0]) > abs(z[1]) else 1
            straight[major] = s[major]
            moves.append((straight, abs(abs(z[0]) - abs(z[1]))))
        for step, rate in moves:
            if rate == 0:
                continue
            gen[k, k] -= rate
            target = idx + step
            for i in basis.periodic:
                target[i] %= basis.shape[i]
            if all(0 <= target[i] < basis.shape[i] for i in range(n)):
                gen[np.ravel_multi_index(tuple(target), basis.shape), k] += rate
    return gen


def plane_basis(periodic=()):
    from pfnav.learning.basis import GaussianRBFGrid
    from pfnav.world.sets import Box

    return GaussianRBFGrid(Box([0.0, -1.0], [2.0, 2.0], periodic=periodic), (5, 4))


def car_basis():
    from pfnav.learning.basis import GaussianRBFGrid
    from pfnav.world.sets import Box

    return GaussianRBFGrid(Box([0.0, -1.0, -np.pi], [2.0, 2.0, np.pi], periodic=(2,)), (4, 5, 6))


def mixed_velocities(basis, seed):
    """Velocities of both signs, small (< 1 step/s) and large, exact zeros and exact ties
    |z0| = |z1| of the two position components."""
    rng = np.random.default_rng(seed)
    v = rng.normal(scale=1.5, size=(basis.size, basis.dim)) * np.asarray(basis.spacing)
    v[::7] *= 0.1
    v[1::5, 0] = 0.0
    v[2::6, 1] = 0.0
    tie = np.arange(3, basis.size, 4)
    v[tie, 1] = -v[tie, 0] / basis.spacing[0] * basis.spacing[1]
    return v


@pytest.mark.parametrize("stencil", ["axis", "diagonal"])
@pytest.mark.parametrize("make_basis", [plane_basis, car_basis])
def test_upwind_generator_equals_the_centre_by_centre_reference(make_basis, stencil):
    from pfnav.learning.markov import upwind_generator

    basis = make_basis()
    for seed in range(3):
        v = mixed_velocities(basis, seed)
        gen = upwind_generator(basis, v, stencil)
        assert gen.shape == (basis.size, basis.size)
        np.testing.assert_allclose(
            gen.toarray(), reference_upwind_generator(basis, v, stencil), atol=1e-12
        )
        # the chain stores only moves: no zero rate off the diagonal
        off = gen.tocoo()
        assert np.all(off.data[off.row != off.col] > 0)


def test_upwind_generator_wraps_a_periodic_position_coordinate_with_the_axis_stencil():
    from pfnav.learning.markov import upwind_generator

    basis = plane_basis(periodic=(0,))
    v = mixed_velocities(basis, 5)
    gen = upwind_generator(basis, v, "axis")
    np.testing.assert_allclose(
        gen.toarray(), reference_upwind_generator(basis, v, "axis"), atol=1e-12
    )


def test_upwind_generator_defaults_to_the_diagonal_stencil():
    from pfnav.learning.markov import upwind_generator

    basis = plane_basis()
    v = mixed_velocities(basis, 1)
    np.testing.assert_array_equal(
        upwind_generator(basis, v).toarray(), upwind_generator(basis, v, "diagonal").toarray()
    )


@pytest.mark.parametrize("periodic", [(0,), (1,)])
def test_diagonal_stencil_on_a_periodic_plane_is_rejected(periodic):
    from pfnav.learning.markov import upwind_generator

    basis = plane_basis(periodic=periodic)
    with pytest.raises(
        InputError,
        match=r"^stencil='diagonal' needs coordinates 0 and 1 to be the \(non-periodic\) position "
        r"plane; expected stencil='axis' for this basis$",
    ):
        upwind_generator(basis, np.zeros((basis.size, 2)), "diagonal")


def test_diagonal_stencil_on_a_line_is_rejected_and_bad_input_is_named():
    from pfnav.learning.basis import GaussianRBFGrid
    from pfnav.learning.markov import upwind_generator
    from pfnav.world.sets import Box

    line = GaussianRBFGrid(Box([0.0], [1.0]), (6,))
    with pytest.raises(InputError, match=r"^stencil='diagonal' needs coordinates 0 and 1"):
        upwind_generator(line, np.ones((6, 1)), "diagonal")
    basis = plane_basis()
    with pytest.raises(InputError, match=r"^velocity has shape \(20, 3\); expected \(20, 2\)$"):
        upwind_generator(basis, np.zeros((20, 3)), "axis")
    with pytest.raises(
        InputError, match=r"^stencil='donor'; expected one of \('axis', 'diagonal'\)$"
    ):
        upwind_generator(basis, np.zeros((20, 2)), "donor")


def test_face_outflow_of_an_analytic_generator():
    from pfnav.learning.markov import face_outflow

    # column 0 conserves with round-off of a large rate, column 1 loses half its rate 2,
    # column 2 conserves exactly, column 3 (not square-symmetric rows) loses all of rate 1
    gen = sp.csr_matrix(
        np.array(
            [
                [-100.0, 0.0, 0.0, 0.0],
                [100.0 - 1e-12, -2.0, 3.0, 0.0],
                [0.0, 1.0, -3.0, 0.0],
                [0.0, 0.0, 0.0, -1.0],
            ]
        )
    )
    np.testing.assert_allclose(face_outflow(gen), [0.0, 1.0, 0.0, 1.0], rtol=0, atol=1e-15)


def test_face_outflow_is_the_rate_through_the_faces_of_the_chain():
    """A plane chain with uniform velocity +x: only the last column of centres leaks, at
    the rate V / spacing."""
    from pfnav.learning.markov import face_outflow, upwind_generator

    basis = plane_basis()
    v = np.tile([0.3, 0.0], (basis.size, 1))
    out = face_outflow(upwind_generator(basis, v, "axis")).reshape(basis.shape)
    expected = np.zeros(basis.shape)
    expected[-1, :] = 0.3 / basis.spacing[0]
    np.testing.assert_allclose(out, expected, rtol=1e-12, atol=0)


# --- pfnav.control.simulate: analytic closed loops ---------------------------------------------
def _integrator_loop(feedback, x0, **kw):
    from pfnav.control.simulate import simulate
    from pfnav.world.dynamics import SingleIntegrator
    from pfnav.world.sets import Box, Disc

    args = dict(
        domain=Box([-3, -3], [3, 3]),
        target=Disc((0.0, 0.0), 0.1),
        traversability=lambda x: np.sum(np.atleast_2d(x)[:, :2] ** 2, axis=1),
        dt=0.01,
        t_max=8.0,
    )
    args.update(kw)
    return simulate(SingleIntegrator(), feedback, np.asarray(x0, dtype=float), **args)


def test_rk4_on_a_linear_feedback_is_exact_and_the_metrics_are_its_integrals():
    """u = -x: x(t) = x0 exp(-t) until |x| < 0.1. RK4 at dt = 0.01 is exact to ~1e-11;
    every metric has a closed form on this trajectory, with b(x) = |x|^2."""
    x0 = np.array([[2.0, 1.0], [1.0, -2.5], [-0.5, 0.2]])
    res = _integrator_loop(lambda x: -x, x0)
    dt = 0.01
    r0 = np.linalg.norm(x0, axis=1)
    t_hit = np.log(r0 / 0.1)
    steps = np.ceil(t_hit / dt - 1e-9).astype(int)  # first sample inside the target
    m = res.metrics
    assert m["reached"].tolist() == [True, True, True]
    assert not m["left_domain"].any() and not m["collided"].any()
    np.testing.assert_allclose(m["time"], steps * dt, rtol=0, atol=1e-12)
    np.testing.assert_allclose(res.t[:5], dt * np.arange(5))
    for i in range(3):
        k = steps[i]
        t = dt * np.arange(k + 1)
        exact = x0[i] * np.exp(-t)[:, None]
        np.testing.assert_allclose(res.states[i, : k + 1], exact, rtol=0, atol=1e-9)
        assert np.isnan(res.states[i, k + 1 :]).all() and np.isnan(res.controls[i, k:]).all()
        np.testing.assert_allclose(res.controls[i, :k], -exact[:-1], rtol=0, atol=1e-9)
        r_end = r0[i] * np.exp(-t[-1])
        assert m["path_length"][i] == pytest.approx(r0[i] - r_end, rel=1e-9)
        # trapezoid rules of int b dt and int b ds, and the rectangle rule of the energy
        b = (r0[i] * np.exp(-t)) ** 2
        assert m["int_b_dt"][i] == pytest.approx(np.sum(b[1:] + b[:-1]) * dt / 2, rel=1e-8)
        assert m["int_b_dt"][i] == pytest.approx(
            r0[i] ** 2 * (1 - np.exp(-2 * t[-1])) / 2, rel=1e-4
        )
        assert m["int_b_ds"][i] == pytest.approx((r0[i] ** 3 - r_end**3) / 3, rel=1e-4)
        assert m["energy"][i] == pytest.approx(np.sum(b[:-1]) * dt, rel=1e-8)
        assert m["max_abs_u"][i] == pytest.approx(np.abs(x0[i]).max(), rel=1e-12)
    assert np.isnan(m["max_curvature"]).all()  # a single integrator has no curvature


def test_leaving_the_domain_and_starting_in_the_target_stop_the_trajectory():
    """u = (1, 0): from x1 = 2.5 the state leaves X = [-3, 3]^2 after 0.5 s; a start in
    the target has reached at t = 0 with zero metrics; a start that neither reaches nor
    leaves runs to t_max."""
    x0 = [[2.5, 1.0], [0.05, 0.0], [-2.9, 2.0]]
    res = _integrator_loop(
        lambda x: np.tile([1.0, 0.0], (len(x), 1)) * (x[:, :1] > -2.95), x0, t_max=2.0
    )
    m = res.metrics
    assert m["reached"].tolist() == [False, True, False]
    assert m["left_domain"].tolist() == [True, False, False]
    assert m["time"][0] == pytest.approx(0.51, abs=1e-9)  # x1 = 3.01 > 3 at the 51st step
    assert m["time"][1] == 0.0 and m["path_length"][1] == 0.0 and m["max_abs_u"][1] == 0.0
    assert m["energy"][1] == 0.0 and np.isnan(res.controls[1]).all()
    assert m["time"][2] == pytest.approx(2.0, abs=1e-9)
    s = res.summary()
    assert (s["n_trajectories"], s["n_reached"], s["n_left_domain"], s["n_collided"]) == (
        3,
        1,
        1,
        0,
    )
    assert s["max_abs_u"] == 1.0
    assert s["mean_time"] == pytest.approx(m["time"].mean())
    assert s["traversability_simulated"] == pytest.approx(m["int_b_dt"].mean())
    assert s["traversability_simulated_sem"] == pytest.approx(
        m["int_b_dt"].std(ddof=1) / np.sqrt(3)
    )
    assert s["mean_path_length"] == pytest.approx(m["path_length"].mean())
    assert s["mean_int_b_ds"] == pytest.approx(m["int_b_ds"].mean())
    assert s["mean_energy"] == pytest.approx(m["energy"].mean())
    one = _integrator_loop(lambda x: -x, [[1.0, 1.0]]).summary()
    assert one["traversability_simulated_sem"] == 0.0


def test_process_noise_is_euler_maruyama_with_one_draw_per_trajectory_and_step():
    """u = 0 and noise s: x_k = x_0 + s sqrt(dt) sum of the first k draws of row i of a
    (N, n) standard normal per step, whichever trajectories are still running."""
    s, dt, seed = np.array([0.3, 0.1]), 0.01, 7
    x0 = np.array([[0.0, 0.0], [1.0, -1.0]])  # the first starts in the target: stops at once
    res = _integrator_loop(
        lambda x: np.zeros_like(x), x0, dt=dt, t_max=0.5, noise=s, noise_seed=seed
    )
    rng = np.random.default_rng(seed)
    draws = np.stack([rng.standard_normal((2, 2)) for _ in range(50)])  # (K, N, n)
    expected = x0[1] + s * np.sqrt(dt) * np.cumsum(draws[:, 1], axis=0)
    np.testing.assert_allclose(res.states[1, 1:51], expected, rtol=0, atol=1e-12)
    assert res.metrics["time"].tolist() == [0.0, pytest.approx(0.5)]


def test_dubins_heading_wraps_and_curvature_is_the_turn_rate_over_the_speed():
    from pfnav.control.simulate import simulate
    from pfnav.world.dynamics import DubinsCar
    from pfnav.world.sets import Box, Disc

    res = simulate(
        DubinsCar(),
        lambda x: np.tile([1.0, 2.0], (len(x), 1)),  # a circle of radius 0.5, 2 rad/s
        np.array([[0.0, 0.0, 3.0]]),
        domain=Box([-3, -3, -np.pi], [3, 3, np.pi], periodic=(2,)),
        target=Disc((2.5, 2.5), 0.1),
        traversability=lambda x: np.ones(len(x)),
        dt=0.01,
        t_max=2.0,
    )
    th = res.states[0, :, 2]
    assert np.all((th >= -np.pi) & (th < np.pi))
    exact = (3.0 + 2.0 * res.t + np.pi) % (2 * np.pi) - np.pi
    np.testing.assert_allclose(th, exact, atol=1e-9)
    assert res.metrics["max_curvature"][0] == pytest.approx(2.0)
    assert res.metrics["path_length"][0] == pytest.approx(2.0, rel=1e-4)


@pytest.mark.parametrize(
    "kw, match",
    [
        ({"dt": 0.0}, r"^dt=0\.0, t_max=8\.0; expected 0 < dt < t_max$"),
        ({"t_max": 0.01}, r"^dt=0\.01, t_max=0\.01; expected 0 < dt < t_max$"),
        ({"noise": 0.1}, r"^noise=0\.1 with noise_seed=None; expected an integer seed"),
        ({"noise": 0.1, "noise_seed": 1.5}, r"noise_seed=1\.5; expected an integer seed"),
    ],
)
def test_bad_simulation_settings_are_named(kw, match):
    with pytest.raises(InputError, match=match):
        _integrator_loop(lambda x: -x, [[1.0, 1.0]], **kw)


def test_a_start_in_an_obstacle_is_named():
    from pfnav.world.sets import Disc

    with pytest.raises(
        InputError,
        match=r"^start \[1\.0, 1\.0\] lies inside the obstacle centred at \[1\.0, 0\.5\] with "
        r"radius 0\.6; expected a free start$",
    ):
        _integrator_loop(lambda x: -x, [[2.0, 2.0], [1.0, 1.0]], obstacles=(Disc((1.0, 0.5), 0.6),))


# --- pfnav.control.feedback: u = Psi w / Psi v ---------------------------------------------------
def _feedback_case(form):
    from pfnav.control.feedback import DensityFeedback
    from pfnav.learning.basis import GaussianRBFGrid
    from pfnav.world.sets import Box

    basis = GaussianRBFGrid(Box([0.0, 0.0], [1.0, 1.0]), (4, 3))
    rng = np.random.default_rng(2)
    v = rng.uniform(0.5, 2.0, basis.size)
    v[3] = 0.0
    w = rng.normal(size=(2, basis.size))
    return basis, v, w, DensityFeedback(basis, v, w, form=form)


def test_ratio_feedback_is_the_ratio_of_the_expansions_and_zero_where_undefined():
    basis, v, w, fb = _feedback_case("ratio")
    x = np.array([[0.1, 0.2], [0.5, 0.5], [0.9, 0.95], [40.0, 40.0], [-50.0, 3.0]])
    psi = (
        basis.evaluate(x).toarray() if hasattr(basis.evaluate(x), "toarray") else basis.evaluate(x)
    )
    den = psi @ v
    assert np.all(den[:3] > 0) and np.all(den[3:] == 0)  # beyond every cut-off
    u = fb(x)
    assert u.shape == (5, 2)
    np.testing.assert_allclose(u[:3], (psi[:3] @ w.T) / den[:3, None], rtol=1e-12)
    assert np.all(u[3:] == 0.0)
    assert fb.n_undefined == 2
    fb(x[:1])
    assert fb.n_undefined == 2  # counts only undefined evaluations
    np.testing.assert_allclose(fb.density(x), den, rtol=1e-12)
    assert fb.control_dim == 2 and fb.form == "ratio"


def test_coefficient_feedback_sums_the_gains_with_zero_gain_where_v_is_zero():
    basis, v, w, fb = _feedback_case("coefficient")
    x = np.array([[0.1, 0.2], [0.34, 0.0], [0.9, 0.95]])
    psi = basis.evaluate(x)
    psi = psi.toarray() if hasattr(psi, "toarray") else psi
    gain = w / np.where(v > 0, v, 1.0)
    gain[:, 3] = 0.0
    np.testing.assert_allclose(fb(x), psi @ gain.T, rtol=1e-12)
    # a v_k below 1e-12 of max v counts as zero, one above does not
    v2 = v.copy()
    v2[5] = 1e-13 * v.max()
    v2[6] = 1e-11 * v.max()
    from pfnav.control.feedback import DensityFeedback

    fb2 = DensityFeedback(basis, v2, w, form="coefficient")
    g2 = fb2(np.array(basis.centres))
    psi_c = basis.evaluate(np.array(basis.centres))
    psi_c = psi_c.toarray() if hasattr(psi_c, "toarray") else psi_c
    gain2 = np.where(v2 > 1e-12 * v2.max(), w / np.where(v2 > 0, v2, 1.0), 0.0)
    np.testing.assert_allclose(g2, psi_c @ gain2.T, rtol=1e-10)


def test_bad_feedback_input_is_named():
    from pfnav.control.feedback import DensityFeedback

    basis, v, w, _ = _feedback_case("ratio")
    with pytest.raises(
        InputError, match=r"^feedback form 'inverse'; expected one of \('ratio', 'coefficient'\)$"
    ):
        DensityFeedback(basis, v, w, form="inverse")
    with pytest.raises(
        InputError, match=r"^v has shape \(11,\) and w \(2, 12\); expected \(12,\) and \(m, 12\)$"
    ):
        DensityFeedback(basis, v[:-1], w)
    with pytest.raises(InputError, match=r"^v has shape \(12,\) and w \(2, 11\); expected"):
        DensityFeedback(basis, v, w[:, :-1])


# --- pfnav.program.problem: constraints against a numpy reference, enforce_pointwise, read_solution
def _program_problem(method, **kw):
    from pfnav.learning.backends import make_estimator
    from pfnav.learning.basis import GaussianRBFGrid
    from pfnav.program.problem import build_problem, initial_density
    from pfnav.world.dynamics import SingleIntegrator, generate_snapshots
    from pfnav.world.sets import Box, Disc
    from pfnav.world.terrain import GaussianHills

    domain = Box([-3, -3], [3, 3])
    basis = GaussianRBFGrid(domain, (8, 8))
    data = generate_snapshots(SingleIntegrator(), domain, 4000, 0.01, seed=1)
    model = make_estimator(method, basis).fit(data).fetch_model()
    args = dict(
        initial=initial_density([Disc((-2.0, 0.0), 0.8)]),
        target=Disc((2.0, 0.0), 0.8),
        obstacles=[Disc((0.0, -1.0), 0.7)],
        traversability=GaussianHills(((0.0, 0.5),), (1.0,), (0.8,), (-3, 3, -3, 3)),
        gamma=None,
        control_bound=[1.0, 0.7],
        obstacle_margin=0.3,
    )
    args.update(kw)
    return build_problem(basis, model, **args)


PROGRAM_CASES = {
    "galerkin": ("ansdmd", {}),
    "chain": (
        "upwind",
        {"collision_budget": 0.03, "leak_budget": 0.02, "boundary_layers": 1, "obstacle_layers": 1},
    ),
    "chain_curvature": ("upwind", {"curvature": 0.4, "collision_budget": 0.01}),
}


@pytest.fixture(scope="module", params=sorted(PROGRAM_CASES))
def program_case(request):
    method, kw = PROGRAM_CASES[request.param]
    return request.param, _program_problem(method, **kw)


def lost_mass(problem, v, fluxes):
    """(mass into obstacles, mass through the faces) per unit time of ``v`` and the block
    fluxes, from the chain's collision and outflow rows."""
    coll = problem.collision[0] @ v + sum(
        problem.collision[i + 1] @ w for i, w in enumerate(fluxes)
    )
    leak = problem.drift_outflow @ v + sum(
        bl.outflow @ w for bl, w in zip(problem.blocks, fluxes, strict=True)
    )
    return coll, leak


def reference_violations(problem, v, fluxes):
    """Every constraint of ``constraints`` as its violation, from the module docstrings of
    pfnav.program.problem and pfnav.learning.markov, in numpy (an entry 0 where it holds)."""
    pos = lambda a: np.maximum(np.asarray(a, dtype=float), 0.0)  # noqa: E731
    out = [pos(-v)]  # v >= 0
    flow = problem.drift @ v + sum(
        bl.generator @ w for bl, w in zip(problem.blocks, fluxes, strict=True)
    )
    out.append(np.abs(-flow - problem.m))  # -(M0 v + sum_b M_b w_b) = m
    out += [pos(-w) for bl, w in zip(problem.blocks, fluxes, strict=True) if bl.sign != 0]
    speed = {}
    for bl, w in zip(problem.blocks, fluxes, strict=True):
        # the flux magnitude of control j: the signed flux, or w+ + w- of the chain
        speed[bl.control] = speed.get(bl.control, 0.0) + w
    signed = {bl.control for bl in problem.blocks if bl.sign == 0}
    if problem.control_bound is not None:
        for j in range(problem.n_controls):
            s = np.abs(speed[j]) if j in signed else speed[j]
            out.append(pos(s - problem.control_bound[j] * v))
    if problem.curvature is not None:
        net0 = sum(
            bl.direction * w
            for bl, w in zip(problem.blocks, fluxes, strict=True)
            if bl.control == 0
        )
        turn = np.abs(speed[1]) if 1 in signed else speed[1]
        out += [pos(-net0), pos(problem.curvature * turn - net0)]
    for rows in problem.no_approach:
        normal = rows.drift * v[rows.index]
        for coef, w in zip(rows.blocks, fluxes, strict=True):
            normal = normal + coef * w[rows.index]
        out.append(pos(normal))
    if problem.counts_losses:
        mass = problem.m.sum()
        coll, leak = lost_mass(problem, v, fluxes)
        out += [pos(coll - problem.collision_budget * mass), pos(leak - problem.leak_budget * mass)]
    return np.sort(np.concatenate([np.atleast_1d(a) for a in out]))


def test_constraints_are_the_documented_ones_at_arbitrary_points(program_case):
    """At random points (most constraints violated, by generic amounts) the violations of
    ``constraints`` are those of the numpy reference, entry for entry."""
    from pfnav.program.problem import ProgramVariables, constraints

    name, problem = program_case
    if name == "chain":
        assert problem.no_approach, "the case must exercise the no-approach rows"
    rng = np.random.default_rng(3)
    for _ in range(3):
        x = ProgramVariables.create(problem)
        na = x.v.shape[0]
        x.v.value = rng.normal(0.5, 1.0, na)
        for w in x.fluxes:
            w.value = rng.normal(0.2, 1.0, na)
        fluxes = [w.value for w in x.fluxes]
        for dense in (False, True):
            got = np.sort(
                np.concatenate(
                    [np.atleast_1d(c.violation()) for c in constraints(problem, x, dense)]
                )
            )
            want = reference_violations(problem, x.v.value, fluxes)
            assert got.shape == want.shape, (name, got.shape, want.shape)
            np.testing.assert_allclose(got, want, rtol=1e-9, atol=1e-12)
            assert np.count_nonzero(want) > na  # the points really violate many constraints


def test_enforce_pointwise_clips_onto_the_bound_and_the_curvature_cone():
    from types import SimpleNamespace

    from pfnav.program.problem import ROUNDING, enforce_pointwise

    r = 1 - ROUNDING
    v = np.array([1.0, 2.0, 1.0, 0.0])
    w = np.array([[0.5, -3.0, 2.0, 1.0], [0.5, 1.0, -1.5, 1.0]])
    bound = SimpleNamespace(curvature=None, control_bound=np.array([1.0, 0.5]), speed_bound=None)
    got = enforce_pointwise(bound, v, w)
    np.testing.assert_allclose(
        got, [[0.5, -2.0 * r, 1.0 * r, 0.0], [0.5 * r, 1.0 * r, -0.5 * r, 0.0]], rtol=1e-14
    )
    # the clip lands strictly inside |w_j| <= L_j v wherever it acts: the guarantee is exact
    assert np.all(np.abs(got) <= bound.control_bound[:, None] * v[None, :])
    assert np.abs(got[0, 1]) < 2.0 and np.abs(got[1, 0]) < 0.5
    assert w[0, 1] == -3.0  # the input is not changed
    cone = SimpleNamespace(curvature=2.0, control_bound=None, speed_bound=None)
    got = enforce_pointwise(cone, v, w)
    # w0 >= 0, then |w1| <= r w0 / C
    np.testing.assert_allclose(got, [[0.5, 0.0, 2.0, 1.0], [0.25 * r, 0.0, -1.0 * r, 0.5 * r]])
    both = SimpleNamespace(curvature=2.0, control_bound=np.array([1.0, 0.5]), speed_bound=None)
    got = enforce_pointwise(both, v, w)
    np.testing.assert_allclose(got, [[0.5, 0.0, 1.0 * r, 0.0], [0.25 * r, 0.0, -0.5 * r, 0.0]])
    # |w|_2 <= r L v: a column above it is scaled onto it (direction kept), one below is kept
    speed = SimpleNamespace(curvature=None, control_bound=None, speed_bound=1.0)
    got = enforce_pointwise(speed, v, w)
    norms = np.linalg.norm(w, axis=0)
    want = w * np.minimum(1.0, r * v / norms)[None, :]
    np.testing.assert_allclose(got, want, rtol=1e-14)
    assert np.all(np.linalg.norm(got, axis=0) <= v)


def test_read_solution_maps_the_block_values_onto_the_full_basis(program_case):
    from types import SimpleNamespace

    from pfnav.program.problem import ProgramVariables, enforce_pointwise, read_solution

    name, problem = program_case
    rng = np.random.default_rng(5)
    x = ProgramVariables.create(problem)
    na = x.v.shape[0]
    v = rng.uniform(-0.1, 1.0, na)
    x.v.value = v
    vals = []
    for w in x.fluxes:
        w.value = rng.normal(0.3, 0.5, na)
        vals.append(w.value)
    prob = SimpleNamespace(status="optimal", value=4.25)
    sol = read_solution(problem, prob, x, "CLARABEL", {"solve": 0.5})
    idx = problem.active
    vv = np.maximum(v, 0.0)
    clipped = [
        w if bl.sign == 0 else np.maximum(w, 0.0)
        for bl, w in zip(problem.blocks, vals, strict=True)
    ]
    v_full = np.zeros(problem.n_basis)
    v_full[idx] = vv
    w_full = np.zeros((problem.n_controls, problem.n_basis))
    for bl, w in zip(problem.blocks, clipped, strict=True):
        w_full[bl.control, idx] += bl.direction * w
    np.testing.assert_array_equal(sol.v, v_full)
    np.testing.assert_allclose(sol.w, enforce_pointwise(problem, v_full, w_full), rtol=1e-12)
    assert sol.status == "optimal" and sol.success and sol.solver == "CLARABEL"
    assert sol.objective == 4.25
    flow = problem.drift @ vv + sum(
        bl.generator @ w for bl, w in zip(problem.blocks, clipped, strict=True)
    )
    assert sol.liouville_residual == pytest.approx(np.abs(-flow - problem.m).max(), rel=1e-12)
    vf = v_full[problem.free]
    assert sol.traversability == pytest.approx(problem.d2 @ vf, rel=1e-12)
    assert sol.obstacle_mass == pytest.approx(problem.d1 @ vf, rel=1e-12, abs=1e-15)
    assert sol.expected_time == pytest.approx(problem.c @ vf, rel=1e-12)
    assert sol.timings["solve"] == 0.5 and set(problem.timings) <= set(sol.timings)
    if problem.counts_losses:
        mass = problem.m.sum()
        coll, leak = lost_mass(problem, vv, clipped)
        assert sol.collision_mass == pytest.approx(coll / mass, rel=1e-12)
        assert sol.leak_mass == pytest.approx(leak / mass, rel=1e-12)
        assert sol.collision_mass > 0 and sol.leak_mass > 0
    else:
        assert sol.collision_mass == 0.0 and sol.leak_mass == 0.0
    # a status other than optimal is no success; no values at all: zeros and no residual
    assert not read_solution(
        problem, SimpleNamespace(status="optimal_inaccurate", value=1.0), x, "S", {}
    ).success
    empty = ProgramVariables.create(problem)
    none = read_solution(problem, SimpleNamespace(status="infeasible", value=None), empty, "S", {})
    assert not none.success and np.isnan(none.objective) and none.liouville_residual == np.inf
    assert np.isnan(none.collision_mass) and np.isnan(none.leak_mass)
    assert not none.v.any() and not none.w.any()


# --- pfnav.control.simulate: second round (survivors of the first kill tests) ----------------------
def test_metrics_columns_dtypes_and_shapes_are_the_documented_ones():
    import time

    t0 = time.perf_counter()
    res = _integrator_loop(lambda x: -x, [[1.0, 1.0], [2.9, 0.0]], t_max=1.0)
    assert 0 < res.seconds <= time.perf_counter() - t0  # the run's own duration
    assert list(res.metrics.columns) == [
        "reached",
        "collided",
        "left_domain",
        "time",
        "path_length",
        "int_b_dt",
        "int_b_ds",
        "energy",
        "max_abs_u",
        "max_curvature",
    ]
    for col in ("reached", "collided", "left_domain"):
        assert res.metrics[col].dtype == bool, col
    k = len(res.t)
    assert res.t[-1] == pytest.approx(1.0) and k == 101
    assert res.states.shape == (2, k, 2) and res.controls.shape == (2, k, 2)
    # two trajectories: the standard error uses both
    m = res.metrics
    assert res.summary()["traversability_simulated_sem"] == pytest.approx(
        m["int_b_dt"].std(ddof=1) / np.sqrt(2)
    )
    assert res.summary()["traversability_simulated_sem"] > 0


def test_the_default_step_and_horizon_and_no_progress_bar(capsys):
    from pfnav.control.simulate import simulate
    from pfnav.world.dynamics import SingleIntegrator
    from pfnav.world.sets import Box, Disc

    res = simulate(
        SingleIntegrator(),
        lambda x: np.zeros_like(x),
        np.array([[0.0, 0.0]]),  # in the target: nothing to integrate
        domain=Box([-1, -1], [1, 1]),
        target=Disc((0.0, 0.0), 0.5),
        traversability=lambda x: np.ones(len(x)),
    )
    np.testing.assert_allclose(res.t, 0.01 * np.arange(3001))
    assert capsys.readouterr().err == ""


def test_a_collision_with_any_of_several_obstacles_counts():
    """The path along x2 = 0 crosses the first obstacle, not the last one."""
    from pfnav.world.sets import Disc

    res = _integrator_loop(
        lambda x: np.tile([1.0, 0.0], (len(x), 1)),
        [[-2.5, 0.0]],
        target=Disc((2.5, 0.0), 0.3),
        obstacles=(Disc((-1.0, 0.0), 0.3), Disc((0.0, 2.0), 0.3)),
        t_max=6.0,
    )
    assert res.metrics["collided"].tolist() == [True]


def test_one_step_trajectories_have_their_control_metrics():
    """A start one step from the target: max |u| and (Dubins) the curvature of that step;
    a Dubins start in the target has no curvature (NaN)."""
    from pfnav.control.simulate import simulate
    from pfnav.world.dynamics import DubinsCar
    from pfnav.world.sets import Box, Disc

    res = _integrator_loop(lambda x: np.tile([0.5, 0.0], (len(x), 1)), [[-0.104, 0.0]])
    assert res.metrics["time"][0] == pytest.approx(0.01)
    assert res.metrics["max_abs_u"][0] == 0.5
    car = simulate(
        DubinsCar(),
        lambda x: np.tile([1.0, 0.5], (len(x), 1)),
        np.array([[-0.205, 0.0, 0.0], [0.0, 0.0, 0.0]]),
        domain=Box([-3, -3, -np.pi], [3, 3, np.pi], periodic=(2,)),
        target=Disc((0.0, 0.0), 0.2),
        traversability=lambda x: np.ones(len(x)),
        dt=0.01,
        t_max=1.0,
    )
    assert car.metrics["time"].tolist() == [pytest.approx(0.01), 0.0]
    assert car.metrics["max_curvature"][0] == pytest.approx(0.5)
    assert np.isnan(car.metrics["max_curvature"][1])


def test_start_and_noise_errors_name_the_start_and_the_simulation_noise():
    from pfnav.world.sets import Disc

    with pytest.raises(InputError, match=r"^start has shape \(3,\); expected \(N, 2\)"):
        _integrator_loop(lambda x: -x, [1.0, 1.0, 1.0])
    with pytest.raises(InputError, match=r"^start \[4\.0, 0\.0\] lies outside the domain"):
        _integrator_loop(lambda x: -x, [[4.0, 0.0]])
    with pytest.raises(InputError, match=r"^simulation noise=-0\.1; expected a number >= 0"):
        _integrator_loop(lambda x: -x, [[1.0, 1.0]], noise=-0.1, noise_seed=1)
    with pytest.raises(InputError, match=r"expected an integer seed for the noise draws$"):
        _integrator_loop(lambda x: -x, [[1.0, 1.0]], noise=0.1)
    with pytest.raises(InputError, match=r"^start \[1\.234568, 1\.25\] lies inside the obstacle"):
        _integrator_loop(lambda x: -x, [[1.2345678, 1.25]], obstacles=(Disc((1.2, 1.2), 0.3),))


def test_feedback_at_small_densities_and_the_coefficient_threshold_scale_with_v():
    """den = Psi v below 1 is still a density (u is the ratio there); the coefficient form's
    'v_k = 0' threshold is relative to max v; zero v_k warn about nothing."""
    import warnings

    from pfnav.control.feedback import DensityFeedback

    basis, v, w, _ = _feedback_case("ratio")
    small = 1e-3 * v
    fb = DensityFeedback(basis, small, w)
    x = np.array([[0.1, 0.2], [0.5, 0.5]])
    psi = basis.evaluate(x)
    psi = psi.toarray() if hasattr(psi, "toarray") else psi
    assert np.all(psi @ small < 1)
    np.testing.assert_allclose(fb(x), (psi @ w.T) / (psi @ small)[:, None], rtol=1e-12)
    big = 1e3 * v / v.max()  # max v = 1000: the threshold is 1e-9
    big[5] = 1e-10  # below it: gain 0
    w0 = w.copy()
    w0[:, 3] = 0.0  # v_3 = 0 with w_3 = 0 (0/0) and v_3 = 0 elsewhere (w/0)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        coef = DensityFeedback(basis, big, w0, form="coefficient")
        centres = np.array(basis.centres)
        pc = basis.evaluate(centres)
        pc = pc.toarray() if hasattr(pc, "toarray") else pc
        gain = np.where(big > 1e-9, w0 / np.where(big > 0, big, 1.0), 0.0)
        np.testing.assert_allclose(coef(centres), pc @ gain.T, rtol=1e-10)
        zero_v = v.copy()
        zero_v[[3, 7]] = 0.0
        DensityFeedback(basis, zero_v, w0, form="coefficient")


# --- pfnav.program.conic: the guard against unknown fields, split, and Clarabel on analytic programs
def _extended_fields():
    """A dataclass with one known field and unknown ones of every kind of default."""
    import dataclasses

    @dataclasses.dataclass(frozen=True)
    class Extended:
        n_basis: int = 0  # a field the builder knows: never compared
        extra_none: object = None
        extra_zero: float = 0.0
        extra_array: object = dataclasses.field(default_factory=lambda: np.zeros(2))

    return Extended


def test_check_supported_compares_unknown_fields_with_their_defaults():
    from pfnav.program.conic import check_supported

    extended = _extended_fields()
    check_supported(extended())  # every default kept (a fresh default_factory array too)
    check_supported(extended(n_basis=-5))  # known fields are the builder's to read
    check_supported(extended(extra_zero=np.zeros(3)))  # equal by value, another object
    check_supported(extended(extra_array=np.zeros(2)))
    for kw, field in [
        ({"extra_none": np.array([])}, "extra_none"),  # all of nothing == None, but set
        ({"extra_none": 0}, "extra_none"),
        ({"extra_zero": 1.0}, "extra_zero"),
        ({"extra_zero": None}, "extra_zero"),
        ({"extra_array": np.zeros(3)}, "extra_array"),  # the comparison itself fails
        ({"extra_array": np.ones(2)}, "extra_array"),
    ]:
        with pytest.raises(
            InputError,
            match=rf"^the direct conic path does not support the program's '{field}' \(= .*\); "
            r"expected solve\(\.\.\., via='cvxpy'\) for it$",
        ):
            check_supported(extended(**kw))


def test_check_supported_rejects_an_unknown_field_without_default():
    import dataclasses

    from pfnav.program.conic import check_supported

    required = dataclasses.make_dataclass("Required", [("extra", int)], frozen=True)
    with pytest.raises(InputError, match=r"program's 'extra' \(= 3\)"):
        check_supported(required(extra=3))


def _conic(q, A, b, n_zero, n_nonneg, socs=()):
    from pfnav.program.conic import ConicProgram

    q = np.asarray(q, dtype=float)
    return ConicProgram(
        q=q,
        A=sp.csc_matrix(np.asarray(A, dtype=float)),
        b=np.asarray(b, dtype=float),
        n_zero=n_zero,
        n_nonneg=n_nonneg,
        socs=tuple(socs),
        n_active=q.size,
        n_blocks=0,
        columns=np.arange(q.size),
        n_x=q.size,
    )


def test_conic_program_split_puts_the_dropped_columns_back_as_zeros():
    from pfnav.program.conic import ConicProgram

    # 2 active centres, 2 flux blocks and t: x = (v, w1, w2, t); columns 3 and 5 dropped
    program = ConicProgram(
        q=np.zeros(6),
        A=sp.csc_matrix((1, 6)),
        b=np.zeros(1),
        n_zero=1,
        n_nonneg=0,
        socs=(),
        n_active=2,
        n_blocks=2,
        columns=np.array([0, 1, 2, 4, 6, 7]),
        n_x=8,
    )
    v, w = program.split(np.array([10.0, 11.0, 12.0, 14.0, 16.0, 17.0]))
    np.testing.assert_array_equal(v, [10.0, 11.0])
    assert len(w) == 2
    np.testing.assert_array_equal(w[0], [12.0, 0.0])
    np.testing.assert_array_equal(w[1], [14.0, 0.0])


def test_solve_conic_on_an_lp_with_every_linear_cone():
    """min x1 + 2 x2  s.t.  x1 + x2 = 2,  x1 <= 1.5,  x2 >= 0:  x = (1.5, 0.5), value 2.5."""
    from pfnav.program.conic import solve_conic

    lp = _conic([1, 2], [[1, 1], [1, 0], [0, -1]], [2, 1.5, 0], n_zero=1, n_nonneg=2)
    res = solve_conic(lp)
    assert res.status == "optimal"
    np.testing.assert_allclose(res.x, [1.5, 0.5], atol=1e-7)
    assert res.objective == pytest.approx(2.5, abs=1e-7)
    assert isinstance(res.iterations, int) and res.iterations > 0
    assert set(res.timings) == {"setup", "solve", "clarabel_total"}
    assert all(t >= 0 for t in res.timings.values())
    assert res.timings["clarabel_total"] >= res.timings["setup"]


def test_solve_conic_with_several_second_order_cones_and_no_linear_rows():
    """min t1 + 2 t2  s.t.  (t1, 3, 4), (t2, 5, 12) in SOC(3) (given as two cones of one
    (count, dim) entry; the zero rows fix the legs): t = (5, 13), value 31."""
    from pfnav.program.conic import solve_conic

    # x = (t1, a1, b1, t2, a2, b2); zero rows a1 = 3, b1 = 4, a2 = 5, b2 = 12
    eq = np.zeros((4, 6))
    eq[[0, 1, 2, 3], [1, 2, 4, 5]] = 1.0
    cones = -np.eye(6)  # s = b - A x = x, one cone per triple
    prog = _conic(
        [1, 0, 0, 2, 0, 0], np.vstack([eq, cones]), [3, 4, 5, 12, 0, 0, 0, 0, 0, 0], 4, 0, [(2, 3)]
    )
    res = solve_conic(prog)
    assert res.status == "optimal"
    np.testing.assert_allclose(res.x, [5, 3, 4, 13, 5, 12], atol=1e-6)
    assert res.objective == pytest.approx(31.0, abs=1e-6)
    # only a cone, no zero and no non-negative rows: s = (t, 3, 4) in SOC(3), t = 5
    only = _conic([1], [[-1], [0], [0]], [0, 3, 4], 0, 0, [(1, 3)])
    res = solve_conic(only)
    assert res.status == "optimal"
    assert res.x[0] == pytest.approx(5.0, abs=1e-6) and res.objective == pytest.approx(
        5.0, abs=1e-6
    )


def test_solve_conic_reports_infeasible_unbounded_and_iteration_limit_like_cvxpy():
    from pfnav.program.conic import solve_conic

    infeasible = _conic([1], [[-1], [1]], [-1, 0], 0, 2)  # x >= 1 and x <= 0
    res = solve_conic(infeasible)
    assert res.status == "infeasible" and res.x is None and res.objective == np.inf
    unbounded = _conic([-1], [[-1]], [0], 0, 1)  # min -x, x >= 0
    res = solve_conic(unbounded)
    assert res.status == "unbounded" and res.x is None and res.objective == -np.inf
    lp = _conic([1, 2], [[1, 1], [1, 0], [0, -1]], [2, 1.5, 0], n_zero=1, n_nonneg=2)
    res = solve_conic(lp, {"max_iter": 1})
    assert res.status == "user_limit" and res.iterations == 1
    assert res.x is not None and res.x.shape == (2,) and np.isfinite(res.objective)


def test_solve_conic_settings_are_clarabels_and_checked(capfd):
    from pfnav.program.conic import solve_conic

    lp = _conic([1, 2], [[1, 1], [1, 0], [0, -1]], [2, 1.5, 0], n_zero=1, n_nonneg=2)
    capfd.readouterr()
    solve_conic(lp)
    solve_conic(lp, {"verbose": False, "tol_feas": 1e-9})
    assert capfd.readouterr().out == ""  # quiet unless asked
    solve_conic(lp, {"verbose": 1})  # any truth value, as cvxpy's verbose
    assert "Clarabel" in capfd.readouterr().out
    assert solve_conic(lp, {"max_iter": 1}).iterations == 1  # a setting reaches the solver
    with pytest.raises(
        InputError, match=r"^Clarabel setting 'max_iters'; expected a clarabel.DefaultSettings"
    ):
        solve_conic(lp, {"max_iters": 10})
    with pytest.raises(InputError, match=r"^Clarabel setting max_iter='ten' has the wrong type$"):
        solve_conic(lp, {"max_iter": "ten"})


def test_solve_conic_maps_every_other_clarabel_status_like_cvxpy(monkeypatch):
    """Statuses a small program cannot be driven to, through a stand-in solver: the
    inaccurate ones keep (or drop) the point as cvxpy does; an unknown status is
    'solver_error' with no point and a nan objective."""
    import types

    import clarabel

    from pfnav.program.conic import solve_conic

    def solver_ending_with(status):
        class Solver:
            def __init__(self, *args):
                pass

            def solve(self):
                return types.SimpleNamespace(
                    status=status, obj_val=1.25, x=[1.0, 2.0], iterations=7, solve_time=0.5
                )

        return Solver

    lp = _conic([1, 2], [[1, 1], [1, 0], [0, -1]], [2, 1.5, 0], n_zero=1, n_nonneg=2)
    expected = {
        "AlmostSolved": ("optimal_inaccurate", 1.25, True),
        "MaxTime": ("user_limit", 1.25, True),
        "AlmostPrimalInfeasible": ("infeasible_inaccurate", np.inf, False),
        "AlmostDualInfeasible": ("unbounded_inaccurate", -np.inf, False),
        "NumericalError": ("solver_error", np.nan, False),
        "InsufficientProgress": ("solver_error", np.nan, False),
    }
    for clarabel_status, (status, objective, has_x) in expected.items():
        monkeypatch.setattr(clarabel, "DefaultSolver", solver_ending_with(clarabel_status))
        res = solve_conic(lp)
        assert res.status == status
        np.testing.assert_equal(res.objective, objective)
        assert (res.x is not None) == has_x
        assert res.iterations == 7 and res.timings["solve"] == 0.5
        if has_x:
            np.testing.assert_array_equal(res.x, [1.0, 2.0])


# --- pfnav.program.soundness: a hand-built field (lower_at, estimate_at), the input checks
def _hand_field():
    """Anisotropic grid: x1 nodes -1, 0, 1, 2 (h1 = 1), x2 nodes 0, 3, 6 (h2 = 3); values
    that are not bilinear, so a wrong cell or corner changes the result."""
    from pfnav.program.soundness import GeodesicField

    rng = np.random.default_rng(11)
    axes = (np.array([-1.0, 0.0, 1.0, 2.0]), np.array([0.0, 3.0, 6.0]))
    estimate = rng.uniform(1.0, 9.0, (4, 3))
    estimate[0, 0] = estimate[1, 0] = np.nan  # masked: filled from the nearest reached node
    lower = rng.uniform(0.0, 20.0, (4, 3))
    b_cell = rng.uniform(0.1, 3.0, (3, 2))
    return GeodesicField(axes, estimate, lower, b_cell, 0.0)


def _cell(axis, p):
    """Lower-left node index of the cell holding p (the last cell for the upper edge)."""
    return min(int(np.searchsorted(axis, p, side="right")) - 1, axis.size - 2)


#: inside cells (first, last, middle), on nodes and edges, outside the grid (clipped)
FIELD_POINTS = np.array(
    [
        [-0.7, 0.4],
        [1.6, 5.1],
        [0.3, 3.9],
        [0.0, 3.0],
        [2.0, 6.0],
        [-1.0, 0.0],
        [2.0, 1.0],
        [-5.0, 10.0],
        [7.0, -3.0],
    ]
)


def test_lower_at_is_the_best_corner_bound_of_the_point_cell():
    field = _hand_field()
    (a1, a2), out = field.axes, []
    for x in FIELD_POINTS:
        p = np.clip(x, [a1[0], a2[0]], [a1[-1], a2[-1]])
        i, j = _cell(a1, p[0]), _cell(a2, p[1])
        corners = [
            field.lower[i + di, j + dj]
            - field.b_cell_max[i, j] * np.hypot(p[0] - a1[i + di], p[1] - a2[j + dj])
            for di in (0, 1)
            for dj in (0, 1)
        ]
        out.append(max(max(corners), 0.0))
    np.testing.assert_allclose(field.lower_at(FIELD_POINTS), out, rtol=1e-12)
    # extra state columns are not read; a nan heading is allowed
    with_heading = np.column_stack([FIELD_POINTS, np.full(len(FIELD_POINTS), np.nan)])
    np.testing.assert_allclose(field.lower_at(with_heading), out, rtol=1e-12)


def test_estimate_at_is_bilinear_with_masked_nodes_filled_from_the_nearest_reached_node():
    field = _hand_field()
    (a1, a2), h = field.axes, field.spacing
    assert h == (1.0, 3.0)
    filled = field.estimate.copy()
    # (0, 0) is 2 h1 = 2 from (2, 0) and h2 = 3 from (0, 1): the metric picks (2, 0);
    # (1, 0) is 1 from (2, 0)
    filled[0, 0] = filled[1, 0] = field.estimate[2, 0]
    out = []
    for x in FIELD_POINTS:
        p = np.clip(x, [a1[0], a2[0]], [a1[-1], a2[-1]])
        i, j = _cell(a1, p[0]), _cell(a2, p[1])
        s, t = (p[0] - a1[i]) / h[0], (p[1] - a2[j]) / h[1]
        out.append(
            (1 - s) * (1 - t) * filled[i, j]
            + s * (1 - t) * filled[i + 1, j]
            + (1 - s) * t * filled[i, j + 1]
            + s * t * filled[i + 1, j + 1]
        )
    np.testing.assert_allclose(field.estimate_at(FIELD_POINTS), out, rtol=1e-12)
    assert field.estimate_at([[-1.0, 0.0]])[0] == field.estimate[2, 0]


def test_field_points_must_be_finite_positions():
    field = _hand_field()
    for bad in (np.zeros((3, 1)), [[np.nan, 0.0]], [[0.0, np.inf, 0.0]], np.zeros((2, 1, 2))):
        with pytest.raises(
            InputError,
            match=r"^points of shape \(.*\); expected finite \(N, n\) with n >= 2 \(positions "
            r"in the first two columns\)$",
        ):
            field.lower_at(bad)
    with pytest.raises(InputError, match=r"^points of shape \(3, 1\);"):
        field.estimate_at(np.zeros((3, 1)))


def test_geodesic_distance_takes_a_pair_of_node_counts():
    from pfnav.program.soundness import geodesic_distance
    from pfnav.world.sets import Disc

    field = geodesic_distance(
        lambda x: np.ones(len(x)), (0.0, 4.0, 0.0, 6.0), Disc((3.0, 3.0), 1.0), cells=(5, 7)
    )
    assert [a.size for a in field.axes] == [5, 7]
    assert field.lower.shape == field.estimate.shape == (5, 7)
    assert field.spacing == (1.0, 1.0)


def test_max_speed_rejects_zero_bounds_and_names_the_vehicle(monkeypatch):
    from pfnav.program.soundness import MAX_SPEED, max_speed

    with pytest.raises(InputError, match=r"^speed_bound 0; expected a positive finite number$"):
        max_speed("single_integrator", [1.0, 1.0], speed_bound=0)
    with pytest.raises(
        InputError,
        match=r"^control_bound \[1\.0, 0\.0\]; expected two positive finite numbers \[L_1, L_2\]$",
    ):
        max_speed("single_integrator", [1.0, 0.0])
    with pytest.raises(
        InputError,
        match=r"^control_bound None: without a control bound the speed is unbounded and no lower "
        r"bound on the accumulated traversability exists; expected \[L_1, L_2\]$",
    ):
        max_speed("dubins", None)
    # a vehicle with a speed rule but no known relation between its speed and |u|_2
    monkeypatch.setitem(MAX_SPEED, "hovercraft", lambda bound: float(bound.sum()))
    assert max_speed("hovercraft", [1.0, 2.0]) == 3.0
    with pytest.raises(
        InputError,
        match=r"^dynamics kind 'hovercraft': its planar speed is not known to be at most "
        r"\|u\|_2; expected one of \('single_integrator', 'dubins'\) with a speed_bound$",
    ):
        max_speed("hovercraft", [1.0, 2.0], speed_bound=1.0)


def test_lower_bound_is_the_mean_lower_field_over_the_speed():
    from pfnav.program.soundness import lower_bound

    field = _hand_field()
    one = FIELD_POINTS[:1]
    assert lower_bound(field, one, 0.5) == pytest.approx(field.lower_at(one)[0] / 0.5, rel=1e-12)
    assert lower_bound(field, FIELD_POINTS, 2.0) == pytest.approx(
        field.lower_at(FIELD_POINTS).mean() / 2.0, rel=1e-12
    )
    with pytest.raises(
        InputError, match=r"^x0_samples is empty; expected at least one sample of h0$"
    ):
        lower_bound(field, np.zeros((0, 2)), 1.0)
    with pytest.raises(InputError, match=r"^v_max 0\.0; expected a positive finite speed$"):
        lower_bound(field, one, 0.0)


def test_soundness_report_checks_both_numbers(capsys):
    from pfnav.program.soundness import soundness_report

    zero = soundness_report(0.0, 2.0)  # a zero prediction is a number, and unsound
    assert zero == {"lower_bound": 2.0, "relaxation_ratio": 0.0, "sound": False}
    assert "is 0.000 x the lower bound 2" in capsys.readouterr().err
    for bad in (np.inf, -1.0, np.nan):
        with pytest.raises(InputError, match=r"^predicted .*; expected a finite number >= 0$"):
            soundness_report(bad, 1.0)
    for bad in (-1.0, np.nan):
        with pytest.raises(InputError, match=rf"^lower_bound {bad!r}; expected a number >= 0$"):
            soundness_report(1.0, bad)


def test_cost_ratio_fmm_on_the_hand_field():
    import warnings

    import pandas as pd

    from pfnav.program.soundness import cost_ratio_fmm

    field = _hand_field()
    field.estimate[3, 2] = 0.0  # a node on the target: T = 0 there
    field.estimate[3, 1] = 0.5  # T below 1 is a ratio like any other
    starts = np.array([[2.0, 6.0], [2.0, 3.0], [0.0, 3.0], [0.0, 3.0], [2.0, 6.0]])
    metrics = pd.DataFrame(
        {"int_b_ds": [1.0, 2.0, 3.0, 4.0, 0.0], "reached": [1.0, 1.0, 1.0, 0.0, 1.0]}
    )
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # x / 0 and 0 / 0 are handled, not warned about
        ratio = cost_ratio_fmm(metrics, starts, field)
    t = field.estimate[1, 1]
    np.testing.assert_allclose(ratio, [np.nan, 4.0, 3.0 / t, np.nan, np.nan], rtol=1e-12)
    with pytest.raises(InputError, match=r"^3 starts for 5 metrics rows; expected one per row$"):
        cost_ratio_fmm(metrics, starts[:3], field)


#: a constant map b = 2 on an anisotropic grid off the origin (h1 = 0.1, h2 = 0.2)
GEO_EXTENT, GEO_CELLS, GEO_B = (-3.0, 1.0, 2.0, 8.0), (41, 31), 2.0


def _constant_geodesic(**kw):
    from pfnav.program.soundness import geodesic_distance
    from pfnav.world.sets import Disc

    target = Disc((-2.0, 4.0), 0.5)
    field = geodesic_distance(
        lambda x: np.full(len(x), GEO_B), GEO_EXTENT, target, cells=GEO_CELLS, **kw
    )
    g1, g2 = np.meshgrid(*field.axes, indexing="ij")
    phi = np.hypot(g1 - target.centre[0], g2 - target.centre[1]) - target.radius
    return field, g1, g2, phi


def test_geodesic_distance_on_a_constant_map_is_b_times_the_distance():
    field, _, _, phi = _constant_geodesic()
    exact = GEO_B * np.maximum(phi, 0.0)
    assert field.spacing == pytest.approx((0.1, 0.2), rel=1e-12)
    h = 0.2  # the larger spacing
    assert field.grid_error == pytest.approx(1.5 * h * GEO_B, rel=1e-12)
    np.testing.assert_allclose(field.estimate, exact, atol=0.12)  # measured 0.09 (second order)
    assert np.all(field.lower <= exact + 1e-12)  # a lower bound ...
    assert np.all(field.lower >= exact - field.grid_error - 0.9 * h * GEO_B)  # ... not too low
    assert field.b_cell_max.shape == (40, 30) and np.all(field.b_cell_max == GEO_B)
    # the subtracted error follows grid_error_spacings, 0 included
    for spacings in (0.0, 0.5):
        other, *_ = _constant_geodesic(grid_error_spacings=spacings)
        assert other.grid_error == pytest.approx(spacings * h * GEO_B, rel=1e-12)
    for bad in (np.inf, -1.0, np.nan):
        with pytest.raises(
            InputError, match=rf"^grid_error_spacings {bad!r}; expected a number >= 0$"
        ):
            _constant_geodesic(grid_error_spacings=bad)


def test_geodesic_distance_masks_every_obstacle_node_and_shrinks_them_for_the_bound():
    from pfnav.program.soundness import geodesic_distance
    from pfnav.world.sets import Disc

    # one obstacle off the axes' diagonal, one touching the target (nodes with 0 < phi < 1)
    obstacles = [Disc((0.0, 7.0), 0.6), Disc((-2.0, 5.2), 0.5)]
    target = Disc((-2.0, 4.0), 0.5)
    field = geodesic_distance(
        lambda x: np.full(len(x), GEO_B), GEO_EXTENT, target, obstacles, cells=GEO_CELLS
    )
    g1, g2 = np.meshgrid(*field.axes, indexing="ij")
    phi = np.hypot(g1 + 2.0, g2 - 4.0) - 0.5
    h = max(field.spacing)
    inside = np.zeros(g1.shape, dtype=bool)
    shrunk = np.zeros(g1.shape, dtype=bool)
    for obs in obstacles:
        dist = np.hypot(g1 - obs.centre[0], g2 - obs.centre[1])
        inside |= dist < obs.radius
        shrunk |= dist < obs.radius - 2.0 * h
    assert np.any(inside & (phi > 0) & (phi < 1))
    np.testing.assert_array_equal(np.isnan(field.estimate), inside & (phi > 0))
    assert np.all(field.lower[shrunk & (phi > 0)] == 0.0)  # masked nodes
    assert np.all(np.isfinite(field.lower)) and np.all(field.estimate[phi <= 0] == 0.0)


def test_geodesic_distance_floors_b_at_a_millionth_of_its_maximum():
    from pfnav.program.soundness import geodesic_distance
    from pfnav.world.sets import Disc

    # b = 0 on a strip holding the target, 1000 elsewhere: T in the strip is 1e-3 * distance
    field = geodesic_distance(
        lambda x: np.where(x[:, 0] < -0.5, 0.0, 1000.0),
        GEO_EXTENT,
        Disc((-2.0, 4.0), 0.5),
        cells=GEO_CELLS,
    )
    assert field.axes[0][0] == -3.0 and field.axes[1][10] == pytest.approx(4.0)
    assert field.estimate[0, 10] == pytest.approx(1e-3 * 0.5, rel=0.02)  # x = (-3, 4)


def test_geodesic_distance_grid_sizes_and_a_target_with_no_node_inside():
    from pfnav.program.soundness import geodesic_distance
    from pfnav.world.sets import Disc

    def flat(x):
        return np.ones(len(x))

    assert [a.size for a in geodesic_distance(flat, (0, 2, 0, 2), Disc((1, 1), 0.5)).axes] == [
        401,
        401,
    ]
    smallest = geodesic_distance(flat, (0, 2, 0, 2), Disc((1, 1), 0.5), cells=3)
    assert smallest.estimate.shape == (3, 3)
    with pytest.raises(InputError, match=r"^cells 2; expected an integer >= 3 or a pair of them$"):
        geodesic_distance(flat, (0, 2, 0, 2), Disc((1, 1), 0.5), cells=2)
    # nodes (0, 0) and (1, 0) lie on the circle (phi = 0 exactly), none inside it
    with pytest.raises(
        InputError,
        match=r"^target disc \(centre \[0\.5, 0\.0\], radius 0\.5\) holds no node of the 5 x 5 "
        r"grid over \(0, 4, 0, 4\); expected a finer grid or a target inside the extent$",
    ):
        geodesic_distance(flat, (0, 4, 0, 4), Disc((0.5, 0.0), 0.5), cells=5)


# --- pfnav.program.conic: a drift that moves mass (every scene of test_conic has f = 0)
def _windy_chain(**kw):
    """The scene's chain with a wind: the drift is 0.3 x the generator of the first flux
    block (mass drifts towards +x1 with no control), its outflow, collisions and
    no-approach coefficients to match."""
    import dataclasses

    from tests.navigation_scene import scene_problem

    _, problem = scene_problem(
        "upwind", (7, 7), 4000, control_bound=1.5, boundary_layers=1, obstacle_layers=1, **kw
    )
    first = problem.blocks[0]
    collision = np.array(problem.collision, dtype=float)
    collision[0] = collision[0] + 0.3 * collision[1]
    rows = tuple(
        dataclasses.replace(r, drift=r.drift + 0.3 * r.blocks[0]) for r in problem.no_approach
    )
    assert rows and any(np.any(r.drift != 0) for r in rows)
    return dataclasses.replace(
        problem,
        drift=(problem.drift + 0.3 * first.generator).tocsr(),
        drift_outflow=problem.drift_outflow + 0.3 * first.outflow,
        collision=collision,
        no_approach=rows,
    )


@pytest.mark.parametrize(
    "budgets, status",
    [
        # zero budgets: v = 0 wherever the wind alone loses mass, which includes centres
        # that must carry h0's mass: infeasible, and both builds must say so
        ({}, "infeasible"),
        # binding budgets (without them 0.094 leaks and 0.108 collides), and charged ones
        ({"collision_budget": 0.05, "leak_budget": 0.05, "loss_penalty": 0.0}, "optimal"),
        ({"collision_budget": 0.05, "leak_budget": 0.05, "loss_penalty": 10.0}, "optimal"),
    ],
    ids=["zero_budgets", "binding_budgets", "charged_losses"],
)
def test_conic_path_matches_cvxpy_with_a_drift(budgets, status):
    from pfnav.program.problem import solve

    problem = _windy_chain(**budgets)
    assert np.any(problem.drift_outflow > 0) and np.any(problem.collision[0] > 0)
    fast = solve(problem, via="conic", solver_options={"tol_feas": 1e-7})
    ref = solve(problem, via="cvxpy", solver_options={"tol_feas": 1e-7})
    assert ref.status == fast.status == status
    if status != "optimal":
        return
    assert fast.objective == pytest.approx(ref.objective, rel=1e-5)
    scale = float(np.abs(ref.v).max())
    np.testing.assert_allclose(fast.v, ref.v, atol=2e-4 * scale)
    np.testing.assert_allclose(fast.w, ref.w, atol=2e-4 * max(scale, np.abs(ref.w).max()))
    assert fast.leak_mass == pytest.approx(ref.leak_mass, abs=1e-5)
    assert fast.collision_mass == pytest.approx(ref.collision_mass, abs=1e-5)
    assert fast.leak_mass > 1e-3  # the wind loses mass: the budget rows carry v
    if budgets["loss_penalty"] == 0.0:
        assert fast.leak_mass == pytest.approx(0.05, abs=1e-5)
        assert fast.collision_mass == pytest.approx(0.05, abs=1e-5)


def test_conic_program_names_no_approach_rows_of_the_wrong_width():
    import dataclasses

    from pfnav.program.conic import conic_program

    problem = _windy_chain()
    rows = problem.no_approach[0]
    short = dataclasses.replace(rows, blocks=rows.blocks[:-1])
    nb = len(problem.blocks)
    with pytest.raises(
        InputError,
        match=rf"^no-approach rows carry {nb - 1} flux coefficients; expected one per flux "
        rf"block \({nb}\)$",
    ):
        conic_program(dataclasses.replace(problem, no_approach=(short,)), None)


def test_conic_program_keeps_no_empty_linear_row():
    """Zero budgets drop the losing fluxes; a non-negative row left with no entry (0 <= b)
    is dropped too (it would leave the interior-point method no interior)."""
    from pfnav.program.conic import conic_program

    program = conic_program(_windy_chain(), None)
    assert program.columns.size < program.n_x
    counts = np.diff(program.A.tocsr().indptr)
    assert np.all(counts[program.n_zero : program.n_zero + program.n_nonneg] > 0)
    assert (
        program.A.shape[0]
        == program.b.size
        == (program.n_zero + program.n_nonneg + sum(c * d for c, d in program.socs))
    )


def test_geodesic_distance_cell_bound_is_the_largest_b_around_the_cell():
    """b = 4 - x1 on nodes x1 = 0..4: around node i the 3 x 3 maximum is b at node i - 1;
    over a cell's corners, b_cell_max[i] = b at node max(i - 1, 0)."""
    from pfnav.program.soundness import geodesic_distance
    from pfnav.world.sets import Disc

    field = geodesic_distance(
        lambda x: 4.0 - x[:, 0], (0.0, 4.0, 0.0, 2.0), Disc((4.0, 1.0), 0.5), cells=(5, 3)
    )
    np.testing.assert_array_equal(field.b_cell_max, [[4, 4], [4, 4], [3, 3], [2, 2]])
