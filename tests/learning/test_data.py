"""Transitions as data (pfnav.learning.data): drive logs and their checks, coverage, and the
control-affine estimators against today's fits on designed data and against the true
vector field on a log of a random smooth policy."""

import numpy as np
import pytest

from pfnav.errors import InputError
from pfnav.learning.basis import GaussianRBFGrid
from pfnav.learning.data import (
    DriveLog,
    Transitions,
    control_affine_edmd,
    coverage,
    diffusion_from_transitions,
    load_drive_log,
    local_affine_velocities,
    save_drive_log,
)
from pfnav.learning.markov import centre_velocities, face_outflow, upwind_generator
from pfnav.learning.operators import TransferOperatorEstimator
from pfnav.world.dynamics import (
    DubinsCar,
    SingleIntegrator,
    generate_snapshots,
    random_policy_drives,
)
from pfnav.world.sets import Box

PI = np.pi
PLANE = Box([-1.0, -1.0], [1.0, 1.0])
CAR = Box([-2.0, -2.0, -PI], [2.0, 2.0, PI], periodic=(2,))
CAR_COLUMNS = (["x1", "x2", "heading"], ["u1", "u2"])


def small_log(n=30):
    t = 0.1 * np.arange(n)
    states = np.column_stack([np.linspace(-0.5, 0.5, n), np.zeros(n)])
    return DriveLog(np.zeros(n, dtype=int), t, states, np.ones((n, 2)))


@pytest.fixture(scope="module")
def car_drives():
    """A log of random smooth-policy drives of the Dubins car (noise-free): many short
    drives, so that every window sees many independent ones."""
    return random_policy_drives(
        DubinsCar(), CAR, n_episodes=16000, n_steps=10, dt=0.01, control_bound=[2.0, 2.0], seed=3
    )


@pytest.fixture(scope="module")
def car_log(tmp_path_factory, car_drives):
    path = tmp_path_factory.mktemp("logs") / "drives.npz"
    save_drive_log(path, DriveLog(**car_drives.__dict__), *CAR_COLUMNS)
    return load_drive_log(path, *CAR_COLUMNS, CAR)


# -- transitions and logs ------------------------------------------------------------------
def test_from_snapshots_stacks_the_designed_flows():
    data = generate_snapshots(SingleIntegrator(), PLANE, 50, 0.01, seed=0)
    tr = Transitions.from_snapshots(data)
    assert tr.n_transitions == 150 and tr.control_dim == 2
    np.testing.assert_array_equal(tr.x[100:], data.x)
    np.testing.assert_array_equal(tr.y[50:100], data.y[1])
    np.testing.assert_array_equal(tr.u[50], [1.0, 0.0])
    np.testing.assert_array_equal(tr.u[0], [0.0, 0.0])
    np.testing.assert_allclose(tr.velocity(PLANE)[50:100], np.tile([1.0, 0.0], (50, 1)))


def test_transitions_reject_bad_values():
    x = np.zeros((3, 2))
    with pytest.raises(InputError, match="non-finite x"):
        Transitions(np.array([[0, 0], [np.nan, 0], [0, 0]]), np.zeros((3, 1)), x, 0.1)
    with pytest.raises(InputError, match="dt=0; expected dt > 0"):
        Transitions(x, np.zeros((3, 1)), x, np.array([0.1, 0.0, 0.1]))
    with pytest.raises(InputError, match="expected \\(3, m\\)"):
        Transitions(x, np.zeros((2, 1)), x, 0.1)


@pytest.mark.slow
@pytest.mark.parametrize("suffix", [".csv", ".npz"])
def test_log_round_trip_gives_the_drives_transitions(tmp_path, car_drives, suffix):
    path = tmp_path / f"log{suffix}"
    save_drive_log(path, DriveLog(**car_drives.__dict__), *CAR_COLUMNS)
    tr = load_drive_log(path, *CAR_COLUMNS, CAR)
    assert tr.n_transitions == car_drives.n_transitions
    # every transition is one exact step of the car under its logged control
    pred = CAR.wrap(DubinsCar().step(tr.x, tr.u, 0.01))
    np.testing.assert_allclose(tr.dt, 0.01, rtol=1e-12)
    np.testing.assert_allclose(
        np.abs(np.angle(np.exp(1j * (pred[:, 2] - tr.y[:, 2])))), 0, atol=1e-9
    )
    np.testing.assert_allclose(pred[:, :2], tr.y[:, :2], atol=1e-9)


def test_log_episodes_interleaved_and_headings_wrapped(tmp_path):
    # two episodes written interleaved; a heading of 3.5 rad is wrapped to 3.5 - 2 pi
    log = DriveLog(
        np.array([0, 1, 0, 1]),
        np.array([0.0, 0.0, 0.1, 0.2]),
        np.array([[0, 0, 3.5], [1, 1, 0], [0.1, 0, 3.5], [1, 1.2, 0]]),
        np.array([[1, 0], [2, 0], [0, 0], [0, 0]]),
    )
    path = tmp_path / "log.csv"
    save_drive_log(path, log, *CAR_COLUMNS)
    tr = load_drive_log(path, *CAR_COLUMNS, CAR, min_transitions=2)
    np.testing.assert_allclose(tr.dt, [0.1, 0.2])
    np.testing.assert_allclose(tr.u[:, 0], [1, 2])
    np.testing.assert_allclose(tr.x[0, 2], 3.5 - 2 * PI)


def test_log_errors_name_the_problem(tmp_path):
    cols = (["a", "b"], ["u", "v"])
    good = small_log()

    def write(log, name="log.npz"):
        path = tmp_path / name
        save_drive_log(path, log, *cols)
        return path

    back = DriveLog(good.episode, good.t[::-1].copy(), good.states, good.controls)
    with pytest.raises(InputError, match="episode 0 time goes from t = 2.9"):
        load_drive_log(write(back), *cols, PLANE)
    states = good.states.copy()
    states[7] = [1.5, 0.0]
    with pytest.raises(InputError, match="row 7 has state \\[1.5, 0.0\\] outside"):
        load_drive_log(write(DriveLog(good.episode, good.t, states, good.controls)), *cols, PLANE)
    ctrl = good.controls.copy()
    ctrl[4, 1] = np.inf
    with pytest.raises(InputError, match="row 4 has v = inf"):
        load_drive_log(write(DriveLog(good.episode, good.t, good.states, ctrl)), *cols, PLANE)
    with pytest.raises(InputError, match="holds 29 transitions; expected at least 100"):
        load_drive_log(write(good), *cols, PLANE, min_transitions=100)
    with pytest.raises(InputError, match="no column\\(s\\) \\['w'\\]"):
        load_drive_log(write(good, "log.csv"), ["a", "b"], ["w"], PLANE)
    with pytest.raises(InputError, match="expected a .csv or .npz"):
        load_drive_log(tmp_path / "log.txt", *cols, PLANE)


# -- designed data: equal to today's fits ---------------------------------------------------
@pytest.mark.parametrize("bandwidth", [1.0, 0.5])
def test_local_regression_equals_centre_velocities_on_designed_data(bandwidth):
    basis = GaussianRBFGrid(CAR, (6, 6, 8))
    data = generate_snapshots(DubinsCar(), CAR, 6000, 0.01, seed=1)
    tr = Transitions.from_snapshots(data)
    cov = coverage(basis, tr, bandwidth, min_samples=0.0)
    assert cov.covered.all()
    ours = local_affine_velocities(basis, tr, bandwidth, covered=cov.covered)
    ref = centre_velocities(basis, data, bandwidth)
    np.testing.assert_allclose(ours, ref, rtol=0, atol=1e-10)


def test_control_affine_edmd_equals_edmd_on_designed_data():
    basis = GaussianRBFGrid(PLANE, (7, 7))
    data = generate_snapshots(SingleIntegrator(), PLANE, 4000, 0.01, seed=2)
    ref = TransferOperatorEstimator(basis, method="edmd").fit(data).fetch_model().pf
    ours = control_affine_edmd(basis, Transitions.from_snapshots(data))
    assert ours.koopman.shape == (3, 49, 49)
    np.testing.assert_allclose(ours.pf, ref, rtol=0, atol=1e-8 * np.abs(ref).max())


def test_control_affine_edmd_needs_one_dt():
    x = np.random.default_rng(0).uniform(-1, 1, (40, 2))
    tr = Transitions(x, np.zeros((40, 2)), x, np.linspace(0.01, 0.02, 40))
    with pytest.raises(InputError, match="expected one fixed dt"):
        control_affine_edmd(GaussianRBFGrid(PLANE, (3, 3)), tr)


# -- a log of a random smooth policy --------------------------------------------------------
def test_random_policy_drives_stay_in_bounds_and_domain(car_drives):
    assert np.all(np.abs(car_drives.controls) < 2.0)
    assert np.all(CAR.contains(car_drives.states))
    ep = car_drives.episode
    within = (ep[1:-1] == ep[:-2]) & (ep[2:] == ep[1:-1])  # skip each episode's last row
    # smooth: the control changes by a small fraction of its range (4) per step
    jump = np.abs(np.diff(car_drives.controls, axis=0)[:-1][within]).max()
    assert jump < 0.25, jump  # measured 0.157 (rate <= L sum|a| / tau)
    assert car_drives.n_transitions > 0.8 * 16000 * 10


@pytest.mark.slow
def test_learned_f_and_g_are_the_true_ones_where_coverage_is_good(car_log):
    basis = GaussianRBFGrid(CAR, (9, 9, 8))
    bw = 0.5
    cov = coverage(basis, car_log, bw, min_samples=20.0)
    inner = (np.abs(basis.centres[:, :2]) < 1.9).all(axis=1)  # off the faces
    assert cov.covered[inner].all() and cov.covered.mean() > 0.9, cov.report(basis)
    vel = local_affine_velocities(basis, car_log, bw, covered=cov.covered)
    assert np.all(np.isnan(vel[:, ~cov.covered]))
    assert np.all(np.isfinite(vel[:, cov.covered]))
    ok = cov.covered & inner
    c = basis.centres[ok]
    f = vel[0, ok]
    g1 = vel[1, ok] - f
    g2 = vel[2, ok] - f
    # the window averages cos(th - th_k) over a Gaussian of 0.5 sigma_th: exp(-s^2/2) bias
    shrink = np.exp(-0.5 * (0.5 * basis.sigma[2]) ** 2)
    true_g1 = shrink * np.column_stack([np.cos(c[:, 2]), np.sin(c[:, 2]), 0 * c[:, 2]])
    err_g1 = np.abs(g1 - true_g1)
    err_g2 = np.abs(g2 - [0.0, 0.0, 1.0])
    # measured (seed 3, about 77 effective samples per window): max |f| 0.13, max error
    # of g1 0.077 (95th percentile 0.047), of g2 0.13; the error is the velocity's
    # variation inside the window (u1 sin(th - th_k)), which the fit on [1, u] leaves over
    assert np.abs(f).max() < 0.2
    assert err_g1.max() < 0.12 and np.percentile(err_g1, 95) < 0.06
    assert err_g2.max() < 0.2 and np.percentile(err_g2, 95) < 0.08


def test_centres_without_data_are_reported_and_unknown():
    # drives only in the left half of the plane, and with one control never used
    rng = np.random.default_rng(0)
    x = np.column_stack([rng.uniform(-1, -0.2, 4000), rng.uniform(-1, 1, 4000)])
    u = np.column_stack([rng.uniform(-1, 1, 4000), np.zeros(4000)])
    tr = Transitions(x, u, x + 0.01 * u, 0.01)
    basis = GaussianRBFGrid(PLANE, (5, 5))
    cov = coverage(basis, tr, 1.0)
    assert not cov.covered.any()  # u2 never varies: g2 cannot be told from f anywhere
    assert "25 of 25 centres have too little data" in cov.report(basis)
    u[:, 1] = rng.uniform(-1, 1, 4000)
    tr = Transitions(x, u, x + 0.01 * u, 0.01)
    cov = coverage(basis, tr, 1.0)
    right = basis.centres[:, 0] > 0.4
    assert not cov.covered[right].any() and cov.covered[basis.centres[:, 0] < -0.4].all()
    vel = local_affine_velocities(basis, tr, 1.0, covered=cov.covered)
    assert np.isnan(vel[:, right]).all()
    np.testing.assert_allclose(
        vel[1, cov.covered] - vel[0, cov.covered],
        np.tile([1, 0], (cov.covered.sum(), 1)),
        atol=1e-10,
    )


def test_diffusion_from_noisy_transitions():
    s = 0.3
    data = generate_snapshots(SingleIntegrator(), Box([-3, -3], [3, 3]), 20000, 0.01, 4, noise=s)
    basis = GaussianRBFGrid(Box([-3, -3], [3, 3]), (7, 7))
    d = diffusion_from_transitions(basis, Transitions.from_snapshots(data), 1.0)
    # D = s^2 / 2 = 0.045; about 1200 effective samples per centre: 4 % standard error
    np.testing.assert_allclose(d, 0.045, rtol=0.2)
    assert abs(d.mean() / 0.045 - 1) < 0.03
    quiet = generate_snapshots(SingleIntegrator(), Box([-3, -3], [3, 3]), 5000, 0.01, 4)
    d0 = diffusion_from_transitions(basis, Transitions.from_snapshots(quiet), 1.0)
    # exact steps: no residual but the round-off of the moments (~1e-16 |V|^2 dt)
    assert np.abs(d0).max() < 1e-15


# -- the dubins_logged glue -----------------------------------------------------------------
def test_chain_from_designed_transitions_equals_the_upwind_estimator():
    from pfnav.learning.logged_chain import upwind_from_transitions
    from pfnav.learning.markov import UpwindMarkovEstimator

    basis = GaussianRBFGrid(CAR, (6, 6, 8))
    data = generate_snapshots(DubinsCar(), CAR, 6000, 0.01, seed=1)
    ref = UpwindMarkovEstimator(basis, 0.5).fit(data).fetch_model()
    ours, cov = upwind_from_transitions(
        basis, Transitions.from_snapshots(data), 0.5, min_samples=0.0
    )
    assert cov.n_uncovered == 0 and ours.diagnostics["uncovered_centres"] == 0
    np.testing.assert_allclose(ours.velocities, ref.velocities, atol=1e-10)
    for a, b in zip(
        (ours.drift, *ours.forward, *ours.backward),
        (ref.drift, *ref.forward, *ref.backward),
        strict=True,
    ):
        assert abs(a - b).max() < 1e-8


def test_unknown_centres_have_no_moves_and_moves_into_them_leave_the_chain():
    from pfnav.learning.logged_chain import upwind_from_transitions

    rng = np.random.default_rng(1)
    x = np.column_stack([rng.uniform(-1, -0.2, 4000), rng.uniform(-1, 1, 4000)])
    u = rng.uniform(-1, 1, (4000, 2))
    basis = GaussianRBFGrid(PLANE, (5, 5))
    model, cov = upwind_from_transitions(
        basis, Transitions(x, u, x + 0.01 * u, 0.01), 1.0, stencil="axis"
    )
    bad = np.flatnonzero(~cov.covered)
    assert bad.size and model.diagnostics["uncovered_centres"] == bad.size
    ref = upwind_generator(basis, model.velocities[1] - model.velocities[0], "axis")
    gen = model.forward[0]
    assert abs(gen[:, bad]).max() == 0 and abs(gen[bad, :]).max() == 0
    # what a covered centre sent into an unknown one is now its face outflow
    sent = np.asarray(ref[bad][:, cov.covered].sum(axis=0)).ravel()
    np.testing.assert_allclose(
        face_outflow(gen)[cov.covered], face_outflow(ref)[cov.covered] + sent, atol=1e-12
    )
    assert sent.max() > 0


def test_drives_hold_exactly_the_configured_transitions():
    from pfnav.experiments.dubins_logged import drives_with_transitions
    from pfnav.workflow.scenario import load_config

    cfg = load_config(
        experiment="dubins_logged", overrides={"data": {"n_transitions": 5000, "n_steps": 15}}
    )
    drives = drives_with_transitions(cfg)
    assert drives.n_transitions == 5000


def test_chain_with_learned_diffusion():
    from pfnav.learning.diffusion import diffusion_generator
    from pfnav.learning.logged_chain import upwind_from_transitions

    box = Box([-3, -3], [3, 3])
    data = generate_snapshots(SingleIntegrator(), box, 20000, 0.01, 4, noise=0.3)
    basis = GaussianRBFGrid(box, (7, 7))
    tr = Transitions.from_snapshots(data)
    plain, _ = upwind_from_transitions(basis, tr, 1.0, stencil="axis")
    noisy, cov = upwind_from_transitions(basis, tr, 1.0, stencil="axis", diffusion=True)
    d = diffusion_from_transitions(basis, tr, 1.0, covered=cov.covered)
    assert abs(noisy.drift - plain.drift - diffusion_generator(basis, d)).max() < 1e-12
    np.testing.assert_allclose(noisy.diagnostics["median_diffusion"], 0.045, rtol=0.1)
    assert noisy.diagnostics["min_offdiagonal"] >= 0


def test_logged_chain_with_diffusion_round_trips_through_the_registry(tmp_path):
    """The model the logged-drive stage saves (an upwind chain learnt from transitions,
    with diffusion) loads back unchanged, diagnostics included."""
    from pfnav.learning.backends import load_model
    from pfnav.learning.logged_chain import upwind_from_transitions

    box = Box([-3, -3], [3, 3])
    data = generate_snapshots(SingleIntegrator(), box, 8000, 0.01, 4, noise=0.3)
    basis = GaussianRBFGrid(box, (6, 6))
    model, _ = upwind_from_transitions(
        basis, Transitions.from_snapshots(data), 1.0, stencil="axis", diffusion=True
    )
    model.save(tmp_path / "logged.npz")
    back = load_model(tmp_path / "logged.npz")
    assert type(back) is type(model) and back.method == model.method and back.dt == model.dt
    assert np.array_equal(back.velocities, model.velocities)
    for a, b in zip(
        (back.drift, *back.forward, *back.backward),
        (model.drift, *model.forward, *model.backward),
        strict=True,
    ):
        assert (a != b).nnz == 0
    import json

    assert back.diagnostics == json.loads(json.dumps(model.diagnostics))
    assert back.diagnostics["median_diffusion"] == model.diagnostics["median_diffusion"]
