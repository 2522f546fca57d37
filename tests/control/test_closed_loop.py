"""End to end: Example 1 (small) reaches the target, avoids the obstacle, respects the
bound, and what the density predicts matches what simulation measures."""

import numpy as np
import pytest

from pfnav.control.feedback import DensityFeedback
from pfnav.control.simulate import simulate
from pfnav.errors import InputError


def test_reach_avoid_and_bound(example1, example1_closed_loop):
    s = example1_closed_loop.summary()
    assert s["n_reached"] == s["n_trajectories"] == 24
    assert s["n_collided"] == 0 and s["n_left_domain"] == 0
    assert s["max_abs_u"] <= 1.0


def test_predicted_traversability_matches_simulation(example1, example1_closed_loop):
    predicted = example1["solution"].traversability
    simulated = example1_closed_loop.summary()["traversability_simulated"]
    assert simulated == pytest.approx(predicted, rel=0.15)


def test_trajectories_stay_out_of_the_obstacle(example1, example1_closed_loop):
    obstacle = example1["scenario"].obstacles[0]
    pos = example1_closed_loop.states.reshape(-1, 2)
    pos = pos[~np.isnan(pos[:, 0])]
    assert np.all(obstacle.signed_distance(pos) > 0)


def _simulate(example1, x0):
    e = example1
    sc = e["scenario"]
    fb = DensityFeedback(sc.basis, e["solution"].v, e["solution"].w)
    return simulate(
        sc.dynamics,
        fb,
        x0,
        domain=sc.domain,
        target=sc.target,
        obstacles=sc.obstacles,
        traversability=sc.traversability,
        t_max=1.0,
    )


def test_start_inside_obstacle_is_rejected(example1):
    with pytest.raises(InputError, match=r"start \[0.1, -0.2\] lies inside the obstacle"):
        _simulate(example1, [[0.1, -0.2]])


def test_start_outside_domain_is_rejected(example1):
    with pytest.raises(InputError, match=r"start \[4.0, 0.0\] lies outside the domain"):
        _simulate(example1, [[4.0, 0.0]])


def test_nonfinite_start_is_rejected(example1):
    with pytest.raises(InputError, match="non-finite point"):
        _simulate(example1, [[np.nan, 0.0]])


def test_simulation_on_a_known_field_is_exact():
    """u = const on a single integrator: straight lines, time = distance / speed."""
    from pfnav.world.dynamics import SingleIntegrator
    from pfnav.world.sets import Box, Disc

    res = simulate(
        SingleIntegrator(),
        lambda x: np.tile([0.5, 0.0], (len(x), 1)),
        np.array([[-2.0, 0.0], [-2.0, 1.0]]),
        domain=Box([-3, -3], [3, 3]),
        target=Disc((2.0, 0.0), 0.5),
        traversability=lambda x: np.full(len(x), 2.0),
        dt=0.01,
        t_max=20.0,
    )
    m = res.metrics
    assert bool(m.reached[0]) and not bool(m.reached[1])
    assert m.time[0] == pytest.approx(3.5 / 0.5, abs=0.011)
    assert m.int_b_dt[0] == pytest.approx(2.0 * m.time[0])
    assert m.int_b_ds[0] == pytest.approx(2.0 * m.path_length[0])
    assert m.energy[0] == pytest.approx(0.25 * m.time[0])


def test_a_trajectory_entering_an_obstacle_is_counted_as_collided():
    """u = (0.5, 0): the start on x2 = 0 drives through the disc at the origin, the one on
    x2 = 1.5 passes above it; only the first is collided, in metrics and summary."""
    from pfnav.world.dynamics import SingleIntegrator
    from pfnav.world.sets import Box, Disc

    res = simulate(
        SingleIntegrator(),
        lambda x: np.tile([0.5, 0.0], (len(x), 1)),
        np.array([[-2.0, 0.0], [-2.0, 1.5], [-2.0, -0.95]]),
        domain=Box([-3, -3], [3, 3]),
        target=Disc((2.5, 0.0), 0.4),
        obstacles=(Disc((0.0, 0.0), 1.0),),
        traversability=lambda x: np.ones(len(x)),
        dt=0.01,
        t_max=12.0,
    )
    assert res.metrics["collided"].tolist() == [True, False, True]
    assert res.summary()["n_collided"] == 2
    # entering is recorded, not stopped: the first trajectory still reaches the target
    assert res.metrics["reached"].tolist() == [True, False, False]


@pytest.mark.parametrize(
    "shape,periodic",
    [((9, 7), ()), ((6, 5, 8), (2,)), ((5, 4, 4), (2,))],  # the last wraps onto itself
)
@pytest.mark.parametrize("form", ["ratio", "coefficient"])
def test_stencil_feedback_equals_the_sparse_basis_evaluation(shape, periodic, form):
    from pfnav.learning.basis import GaussianRBFGrid
    from pfnav.world.sets import Box

    dim = len(shape)
    lower, upper = [-2.0, -1.0, -np.pi][:dim], [2.0, 3.0, np.pi][:dim]
    basis = GaussianRBFGrid(Box(lower, upper, periodic=periodic), shape, cutoff=3.0)
    rng = np.random.default_rng(0)
    v = rng.random(basis.size) * (rng.random(basis.size) < 0.6)  # zeros: undefined points
    v[: basis.size // 3] = 0.0
    w = rng.normal(size=(2, basis.size)) * v
    lo, hi = np.array(lower), np.array(upper)
    x = lo + rng.random((400, dim)) * (hi - lo)
    x[:5, 0] = lo[0]  # on the faces and the first centres
    x[5:10, 1] = hi[1]
    fast = DensityFeedback(basis, v, w, form=form, evaluation="stencil")
    ref = DensityFeedback(basis, v, w, form=form, evaluation="sparse")
    np.testing.assert_allclose(fast(x), ref(x), rtol=1e-12, atol=1e-14)
    assert fast.n_undefined == ref.n_undefined
    if form == "ratio":
        assert ref.n_undefined > 0  # the test covers points where the law is undefined


def test_feedback_evaluation_is_checked(example1):
    basis = example1["scenario"].basis
    with pytest.raises(InputError, match="evaluation"):
        DensityFeedback(basis, np.ones(basis.size), np.ones((2, basis.size)), evaluation="fast")


@pytest.mark.parametrize("form", ["ratio", "coefficient"])
def test_stencil_feedback_off_the_grid_and_on_all_defined_points(form):
    """Points beyond the faces (RK stages step out by a little; far points see no centre)
    and a batch where the law is defined everywhere (no masked copies) agree with the
    sparse evaluation; far points are undefined on both."""
    from pfnav.learning.basis import GaussianRBFGrid
    from pfnav.world.sets import Box

    basis = GaussianRBFGrid(Box([-2.0, -1.0, -np.pi], [2.0, 3.0, np.pi], periodic=(2,)), (6, 5, 8))
    rng = np.random.default_rng(1)
    v = 0.1 + rng.random(basis.size)  # positive everywhere: the ratio is defined wherever Psi > 0
    w = rng.normal(size=(2, basis.size)) * v
    d = basis.spacing
    near = np.array([[-2.0 - 0.4 * d[0], 0.0, 0.3], [2.0 + 1.3 * d[0], 3.0 + 0.2 * d[1], -3.0]])
    far = np.array([[-2.0 - 10 * d[0], 0.0, 0.0], [0.0, 3.0 + 10 * d[1], 1.0]])
    inside = np.array([-1.5, -0.5, -np.pi]) + rng.random((50, 3)) * np.array([3.0, 3.0, 2 * np.pi])
    for x in (inside, near, far, np.vstack([inside, near, far])):
        fast = DensityFeedback(basis, v, w, form=form, evaluation="stencil")
        ref = DensityFeedback(basis, v, w, form=form, evaluation="sparse")
        np.testing.assert_allclose(fast(x), ref(x), rtol=1e-12, atol=1e-14)
        assert fast.n_undefined == ref.n_undefined
    if form == "ratio":
        fast = DensityFeedback(basis, v, w, evaluation="stencil")
        assert np.all(fast(far) == 0.0) and fast.n_undefined == 2
        fast(np.vstack([inside, near]))
        assert fast.n_undefined == 2  # defined everywhere near the grid


def test_stencil_keeps_every_centre_within_the_cutoff_and_drops_only_unreachable_ones():
    """The stencil leaves out the box corners that no point can bring within the cutoff:
    81 of 125 offsets on the Dubins basis, 21 of 25 in 2-D. Points half a spacing off a
    centre on every axis (where the dropped corners come closest) and random points agree
    with a brute-force sum over every centre."""
    from pfnav.control.feedback import StencilWeights
    from pfnav.learning.basis import GaussianRBFGrid
    from pfnav.world.sets import Box

    dubins = GaussianRBFGrid(Box([-3, -3, -np.pi], [9, 9, np.pi], periodic=(2,)), (18, 18, 8))
    assert StencilWeights(dubins).columns[0].size == 81
    plane = GaussianRBFGrid(Box([-3, -3], [3, 3]), (25, 25))
    assert StencilWeights(plane).columns[0].size == 21
    basis = GaussianRBFGrid(Box([-2.0, -1.0, -np.pi], [2.0, 3.0, np.pi], periodic=(2,)), (9, 7, 8))
    rng = np.random.default_rng(2)
    mid = np.stack(np.meshgrid(*[a[1:4] for a in basis.axes], indexing="ij"), -1).reshape(-1, 3)
    x = np.vstack([mid + 0.5 * basis.spacing, mid - 0.5 * basis.spacing * [1, -1, 1]])
    x = np.vstack([x, basis.domain.sample(200, rng)])
    index, weight = StencilWeights(basis)(x)
    v = rng.random(basis.size)
    centres = basis.centres
    d = x[:, None, :] - centres[None, :, :]
    d[..., 2] = np.mod(d[..., 2] + np.pi, 2 * np.pi) - np.pi  # periodic heading
    r2 = ((d / basis.sigma) ** 2).sum(-1)
    brute = (np.where(r2 <= basis.cutoff**2, np.exp(-0.5 * r2), 0.0) * v).sum(1)
    np.testing.assert_allclose((weight * v[index]).sum(1), brute, rtol=1e-12)


# === mutation-kill tests ==========================================================================
# Written to kill the survivors of the mutation run of pfnav.control.feedback and
# pfnav.control.simulate (docs/mutation.md, tools/run_mutation.sh). Each is an analytic case or
# checks a message that a user reads (the key, the row, the count), so a one-line change of the
# code makes it fail; each is marked mutation_kill (MUTATION_BASELINE=1 tools/run_mutation.sh
# leaves them out).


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


@pytest.mark.mutation_kill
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


@pytest.mark.mutation_kill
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


@pytest.mark.mutation_kill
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


@pytest.mark.mutation_kill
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


@pytest.mark.mutation_kill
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


@pytest.mark.mutation_kill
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


@pytest.mark.mutation_kill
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


@pytest.mark.mutation_kill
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


@pytest.mark.mutation_kill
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


# --- pfnav.control.simulate: second round (survivors of the first kill tests) ----------------------
@pytest.mark.mutation_kill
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


@pytest.mark.mutation_kill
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


@pytest.mark.mutation_kill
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


@pytest.mark.mutation_kill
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


@pytest.mark.mutation_kill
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


@pytest.mark.mutation_kill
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
