"""Example 2 (the Dubins car): the heading as an angle in data, basis and simulation; the
upwind Markov chain (pfnav.learning.markov) against its defining properties; the curvature
guarantee pointwise; reach/avoid end to end on a small configuration; notebook 02."""

from pathlib import Path

import numpy as np
import pytest

from pfnav.control.feedback import DensityFeedback
from pfnav.control.simulate import simulate
from pfnav.errors import InputError
from pfnav.experiments import dubins
from pfnav.learning.basis import GaussianRBFGrid
from pfnav.learning.markov import UpwindMarkovEstimator, face_outflow, upwind_generator
from pfnav.learning.operators import TransferOperatorEstimator
from pfnav.learning.velocities import centre_velocities
from pfnav.program.discretisation import Cells, cell_memberships
from pfnav.program.problem import build_problem
from pfnav.program.solve import solve
from pfnav.workflow.pipeline import load_results, problem_for, run_experiment
from pfnav.workflow.scenario import Scenario, load_config
from pfnav.world.dynamics import DubinsCar, SingleIntegrator, generate_snapshots
from pfnav.world.sets import Box, Disc, initial_density

PI = np.pi
REPO = Path(__file__).resolve().parents[2]
DUBINS_DOMAIN = Box([-3, -3, -PI], [9, 9, PI], periodic=(2,))

#: small Example 2 for the end-to-end tests and nbval: half the size, the same structure
#: (start disc, obstacle on the straight line, target), 13 x 13 x 8 centres 0.5 m apart
TINY = {
    "domain": {"lower": [-2.0, -2.0, -PI], "upper": [4.0, 4.0, PI]},
    "basis": {"shape": [13, 13, 8]},
    "data": {"n_samples": 20000},
    "sets": {
        "initial": [{"centre": [2.5, 2.5], "radius": 0.5}],
        "target": {"centre": [-0.5, -0.5], "radius": 0.5},
        "obstacles": [{"centre": [1.0, 1.0], "radius": 0.5}],
    },
    "terrain": {
        "kind": "gaussian_hills",
        "hills": [
            {"centre": [2.5, 0.5], "height": 1.0, "width": 0.6},
            {"centre": [-3.0, 1.0], "height": 1.0, "width": 0.8},
        ],
        "zero_on_target_blend": 0.25,
    },
    "program": {
        "gamma": 1.0,  # inactive here (d2 v is about 0.6), but the notebook checks it
        "obstacle_margin": 0.6,
        "sink_margin": -0.25,
        "compare_unconstrained": False,
    },
    "simulation": {"n_trajectories": 40, "t_max": 15.0},
}
TINY_OVERRIDES = {run: TINY for run in dubins.RUNS}


# -- the heading is an angle -----------------------------------------------------------------
def test_dubins_curvature_is_turn_rate_over_speed():
    car = DubinsCar()
    u = np.array([[2.0, 1.0], [-2.0, 1.0], [1.0, -3.0], [0.0, 0.0], [0.0, 0.5]])
    np.testing.assert_allclose(car.curvature(u)[:4], [0.5, 0.5, 3.0, 0.0])
    assert car.curvature(u)[4] == np.inf  # turning on the spot has no finite radius
    assert car.curvature(u).shape == (5,)


def test_exact_arc_step_matches_fine_rk4_reference():
    car, rng = DubinsCar(), np.random.default_rng(0)
    x = np.column_stack([rng.uniform(-2, 2, (50, 2)), rng.uniform(-PI, PI, 50)])
    u = np.column_stack([rng.uniform(-3, 3, 50), rng.uniform(-3, 3, 50)])
    u[:5, 1] = 0.0  # straight-line branch
    dt, n_sub = 0.3, 3000
    ref = x.copy()
    for _ in range(n_sub):  # slow reference: many tiny RK4 steps of the vector field
        ref = super(DubinsCar, car).step(ref, u, dt / n_sub)
    np.testing.assert_allclose(car.step(x, u, dt), ref, atol=1e-10)


def test_snapshots_wrap_the_heading_across_pi():
    dom = Box([-1, -1, -PI], [1, 1, PI], periodic=(2,))
    data = generate_snapshots(DubinsCar(), dom, 4096, 0.01, seed=3)
    heading = data.y[..., 2]
    assert np.all((heading >= -PI) & (heading < PI))
    # u = e2 turns by +dt: samples just below pi come out just above -pi
    near = data.x[:, 2] > PI - 0.01
    assert near.any()
    expected = data.x[near, 2] + 0.01 - 2 * PI
    np.testing.assert_allclose(data.y[2][near, 2], expected, atol=1e-12)
    # positions do not see the wrap (u = e2 does not move the car)
    np.testing.assert_allclose(data.y[2][:, :2], data.x[:, :2], atol=1e-15)


def _reference_basis(basis, x):
    """Slow periodic-Gaussian evaluation: loop over points and centres, minimum image."""
    out = np.zeros((x.shape[0], basis.size))
    period = basis.domain.widths
    for i, p in enumerate(x):
        for k, c in enumerate(basis.centres):
            d = p - c
            for j in basis.periodic:
                d[j] = (d[j] + period[j] / 2) % period[j] - period[j] / 2
            r2 = np.sum((d / basis.sigma) ** 2)
            out[i, k] = np.exp(-0.5 * r2) if r2 <= basis.cutoff**2 else 0.0
    return out


def test_periodic_basis_matches_slow_reference_and_is_continuous_across_the_wrap():
    basis = GaussianRBFGrid(DUBINS_DOMAIN, (5, 5, 6))
    rng = np.random.default_rng(1)
    x = np.column_stack([rng.uniform(-3, 9, (40, 2)), rng.uniform(-PI, PI, 40)])
    x[:10, 2] = PI - 1e-9  # right at the wrap
    np.testing.assert_allclose(basis(x), _reference_basis(basis, x), atol=1e-14)
    # the same angle written as pi - eps and -pi + eps: the same rows (up to O(eps))
    eps = 1e-7
    lo, hi = x.copy(), x.copy()
    lo[:, 2], hi[:, 2] = -PI + eps, PI - eps
    assert np.abs(basis(lo) - basis(hi)).max() < 1e-5
    # a generic expansion is smooth along a heading sweep through the wrap
    coef = rng.normal(size=basis.size)
    th = np.linspace(PI - 0.5, PI + 0.5, 2001)
    sweep = np.column_stack([np.full_like(th, 2.0), np.full_like(th, 3.0), th])
    f = basis(DUBINS_DOMAIN.wrap(sweep)) @ coef
    step = np.abs(np.diff(f)).max()
    assert step < 50 * np.median(np.abs(np.diff(f))) + 1e-9  # no jump at the wrap


def test_simulation_keeps_the_heading_in_range_and_drives_exact_circles():
    dom = Box([-10, -10, -PI], [10, 10, PI], periodic=(2,))
    x0 = np.array([[0.0, 0.0, 3.0], [1.0, -2.0, -3.0], [2.0, 2.0, 0.0]])
    res = simulate(
        DubinsCar(),
        lambda x: np.tile([1.0, 3.0], (x.shape[0], 1)),  # constant turn: circles of radius 1/3
        x0,
        domain=dom,
        target=Disc((9.0, 9.0), 0.5),
        traversability=lambda x: np.zeros(len(x)),
        dt=0.01,
        t_max=6.0,
    )
    th = res.states[:, :, 2]
    assert np.all((th >= -PI) & (th < PI))
    assert np.abs(np.diff(th, axis=1)).max() > PI  # it wrapped, more than once
    centre = x0[:, :2] + np.column_stack([-np.sin(x0[:, 2]), np.cos(x0[:, 2])]) / 3.0
    radius = np.linalg.norm(res.states[:, :, :2] - centre[:, None, :], axis=2)
    np.testing.assert_allclose(radius, 1.0 / 3.0, atol=1e-6)
    np.testing.assert_allclose(res.metrics["max_curvature"], 3.0)


def test_check_heading_domain_rejects_a_heading_that_is_not_one_turn():
    dubins.check_heading_domain(DUBINS_DOMAIN)
    with pytest.raises(InputError, match="spanning 2 pi"):
        dubins.check_heading_domain(Box([-3, -3, -3], [9, 9, 3], periodic=(2,)))
    with pytest.raises(InputError, match="periodic=False"):
        dubins.check_heading_domain(Box([-3, -3, -PI], [9, 9, PI]))
    with pytest.raises(InputError, match="3 coordinates"):
        dubins.check_heading_domain(Box([-3, -3], [9, 9]))


# -- the upwind Markov chain -----------------------------------------------------------------
@pytest.mark.parametrize("stencil", ["axis", "diagonal"])
def test_upwind_generator_is_metzler_conserving_and_reproduces_the_drift(stencil):
    basis = GaussianRBFGrid(DUBINS_DOMAIN, (7, 6, 8))
    rng = np.random.default_rng(2)
    vel = rng.normal(size=(basis.size, 3))
    gen = upwind_generator(basis, vel, stencil).toarray()
    off = gen - np.diag(np.diag(gen))
    assert off.min() >= 0
    centres, idx = basis.centres, np.array(np.unravel_index(np.arange(basis.size), basis.shape)).T
    interior = np.all((idx[:, :2] > 0) & (idx[:, :2] < np.array(basis.shape[:2]) - 1), axis=1)
    np.testing.assert_allclose(gen.sum(axis=0)[interior], 0.0, atol=1e-12)
    # mean velocity of the chain: sum_k M_kl (c_k - c_l) = V_l (heading difference wrapped)
    for col in np.flatnonzero(interior):
        d = centres - centres[col]
        d[:, 2] = (d[:, 2] + PI) % (2 * PI) - PI
        np.testing.assert_allclose(gen[:, col] @ d, vel[col], atol=1e-12)
    # columns on a face lose exactly the rate of their moves across it
    out = face_outflow(gen)
    assert np.all(out[interior] == 0)
    if stencil == "axis":  # one move per coordinate: lost where it points off the grid
        z = vel / basis.spacing
        step = idx[:, :2] + np.sign(z[:, :2]).astype(int)
        off_grid = (step < 0) | (step >= np.array(basis.shape[:2]))
        np.testing.assert_allclose(out, (np.abs(z[:, :2]) * off_grid).sum(axis=1), atol=1e-12)
    assert out.sum() > 0


def test_diagonal_stencil_moves_a_heading_at_45_degrees_along_itself():
    basis = GaussianRBFGrid(DUBINS_DOMAIN, (6, 6, 8))
    vel = np.zeros((basis.size, 3))
    vel[:, :2] = [1.0, 1.0]  # spacing is equal along x1, x2: exactly diagonal
    gen = upwind_generator(basis, vel, "diagonal")
    k = np.ravel_multi_index((2, 2, 3), basis.shape)
    col = gen[:, k].toarray().ravel()
    targets = np.flatnonzero(col > 0)
    assert targets.tolist() == [np.ravel_multi_index((3, 3, 3), basis.shape)]
    # the donor cell splits it onto two axis moves instead (sideways spread)
    assert np.count_nonzero(upwind_generator(basis, vel, "axis")[:, k].toarray() > 0) == 2


def test_centre_velocities_recover_known_fields():
    dom = Box([-1, -1], [1, 1])
    basis = GaussianRBFGrid(dom, (6, 6))
    data = generate_snapshots(SingleIntegrator(), dom, 4000, 0.01, seed=0)
    vel = centre_velocities(basis, data)
    np.testing.assert_allclose(vel[0], 0.0, atol=1e-12)
    np.testing.assert_allclose(vel[1], np.tile([1.0, 0.0], (basis.size, 1)), atol=1e-9)
    np.testing.assert_allclose(vel[2], np.tile([0.0, 1.0], (basis.size, 1)), atol=1e-9)
    # Dubins: the window average of (cos, sin) shrinks by exp(-s^2 / 2), s = bandwidth sigma
    basis3 = GaussianRBFGrid(DUBINS_DOMAIN, (6, 6, 8))
    data3 = generate_snapshots(DubinsCar(), DUBINS_DOMAIN, 60000, 0.01, seed=0)
    for bw in (1.0, 0.5):
        v = centre_velocities(basis3, data3, bandwidth=bw)[1]
        th = basis3.centres[:, 2]
        s = bw * basis3.sigma[2]
        # the cut-off window (4 sigma) truncates the Gaussian slightly: allow 1 %
        shrink = np.exp(-(s**2) / 2)
        np.testing.assert_allclose(v[:, 0], shrink * np.cos(th), atol=0.01)
        np.testing.assert_allclose(v[:, 1], shrink * np.sin(th), atol=0.01)
        np.testing.assert_allclose(v[:, 2], 0.0, atol=1e-12)


def test_markov_inputs_are_checked():
    basis = GaussianRBFGrid(DUBINS_DOMAIN, (13, 13, 8))
    data = generate_snapshots(DubinsCar(), DUBINS_DOMAIN, 2000, 0.01, seed=0)
    with pytest.raises(InputError, match="bandwidth"):
        centre_velocities(basis, data, bandwidth=0.0)
    with pytest.raises(InputError, match="stencil"):
        UpwindMarkovEstimator(basis, stencil="hex").fit(data)
    with pytest.raises(InputError, match="velocity has shape"):
        upwind_generator(basis, np.zeros((3, 3)))
    heading_first = Box([-PI, -3, -3], [PI, 9, 9], periodic=(0,))
    with pytest.raises(InputError, match="position"):
        upwind_generator(GaussianRBFGrid(heading_first, (8, 5, 5)), np.zeros((200, 3)))
    model = UpwindMarkovEstimator(basis).fit(data).model_
    over = {"program": {"initial_fit": "nonnegative"}, "basis": {"shape": [13, 13, 8]}}
    cfg = load_config(experiment="dubins", overrides=over)
    with pytest.raises(InputError, match="initial_fit"):
        problem_for(cfg, Scenario.from_config(cfg), model)
    args = dict(
        initial=initial_density([Disc((5.5, 7.5), 1.0)]),
        target=Disc((0.0, 0.0), 1.0),
        traversability=lambda x: np.zeros(len(x)),
        gamma=None,
        control_bound=3.0,
    )
    with pytest.raises(InputError, match="collision_budget"):
        build_problem(basis, model, collision_budget=1.5, **args)
    with pytest.raises(InputError, match="obstacle_layers"):
        build_problem(basis, model, obstacle_layers=-1, **args)
    with pytest.raises(InputError, match="loss_penalty"):
        build_problem(basis, model, loss_penalty=-1.0, **args)


def test_cell_source_is_nonnegative_local_and_unit_mass():
    """The chain's source is the mass of h0 in each centre's cell: every cell that X0
    covers gets its share, and none outside it."""
    basis = GaussianRBFGrid(DUBINS_DOMAIN, (10, 10, 8))
    x0 = Disc((5.5, 7.5), 1.0)
    nodes, volume = basis.quadrature(4)
    h = initial_density([x0])(nodes)
    h = h / (h.sum() * volume)
    free = np.arange(basis.size)
    m = Cells().source(basis, nodes, volume, h, np.ones(len(nodes), bool), free, None)
    assert m.min() >= 0 and np.isclose(m.sum(), 1.0)
    holds_x0 = np.asarray(cell_memberships(basis, nodes[h > 0]).sum(axis=0)).ravel() > 0
    assert np.all(m[~holds_x0] == 0) and np.all(m[holds_x0] > 0)
    # cells of equal size under the disc get equal mass (uniform h0): the heading cells of
    # one position cell share it equally
    pos_cells = m.reshape(10, 10, 8)
    assert np.allclose(pos_cells, pos_cells[..., :1])


@pytest.mark.parametrize("per_spacing", [2, 3])
def test_cell_weights_are_cell_averages_with_unit_time(per_spacing):
    basis = GaussianRBFGrid(DUBINS_DOMAIN, (10, 10, 8))
    nodes, volume = basis.quadrature(per_spacing)
    w = Cells().weights(basis, nodes, volume, np.ones(len(nodes), bool))
    assert np.allclose(np.asarray(w.sum(axis=0)).ravel(), 1.0)  # c_k = 1: time is time
    b = nodes[:, 0] + 2.0 * nodes[:, 1]  # linear: the cell average is b at the cell's centroid
    avg = w.T @ b
    inner = np.all((basis.centres[:, :2] > -3 + 1e-9) & (basis.centres[:, :2] < 9 - 1e-9), axis=1)
    expect = basis.centres[:, 0] + 2.0 * basis.centres[:, 1]
    assert np.allclose(avg[inner], expect[inner], atol=1e-9)


# -- the curvature guarantee, pointwise --------------------------------------------------------
@pytest.fixture(scope="module")
def tiny_curvature():
    cfg = load_config(experiment="dubins_curvature", overrides=TINY)
    sc = Scenario.from_config(cfg, "dubins_curvature")
    data = generate_snapshots(sc.dynamics, sc.domain, 20000, 0.01, seed=0)
    model = UpwindMarkovEstimator(sc.basis, 0.5).fit(data).model_
    sol = solve(problem_for(cfg, sc, model), solver_options={"tol_feas": 1e-7})
    assert sol.success, sol.status
    return cfg, sc, sol


def _dense_states(domain, n=(31, 31, 24)):
    axes = [
        np.linspace(lo, hi, k, endpoint=(i != 2))
        for i, (lo, hi, k) in enumerate(zip(domain.lower, domain.upper, n, strict=True))
    ]
    return np.stack([g.ravel() for g in np.meshgrid(*axes, indexing="ij")], axis=1)


def test_curvature_bound_holds_pointwise_on_a_dense_grid(tiny_curvature):
    cfg, sc, sol = tiny_curvature
    C = cfg["program"]["curvature"]
    fb = DensityFeedback(sc.basis, sol.v, sol.w)
    x = _dense_states(sc.domain)
    u = fb(x)
    defined = fb.density(x) > 0
    assert defined.mean() > 0.5
    assert np.all(u[:, 0] >= 0)  # forward motion only
    assert np.all(np.abs(u[:, 1]) * C <= u[:, 0])  # |u2| / u1 <= 1 / C, exactly
    assert np.all(np.abs(u) <= 3.0)
    moving = u[:, 0] > 0
    assert np.all(DubinsCar().curvature(u[moving]) <= 1.0 / C)
    # the bound is used: some states turn at the largest curvature allowed
    assert DubinsCar().curvature(u[moving]).max() > 0.9 / C


@pytest.mark.slow
def test_curvature_option_of_the_ansdmd_program_holds_pointwise():
    """The core program's curvature option (A-NSDMD operators), on a coarse basis."""
    dom = Box([-3, -3, -PI], [3, 3, PI], periodic=(2,))
    basis = GaussianRBFGrid(dom, (7, 7, 6))
    data = generate_snapshots(DubinsCar(), dom, 15000, 0.01, seed=0)
    ops = TransferOperatorEstimator(basis).fit(data).model_
    C = 0.5
    problem = build_problem(
        basis,
        ops,
        initial=initial_density([Disc((1.5, 1.5), 1.0)]),
        target=Disc((-1.5, -1.5), 1.0),
        traversability=lambda x: np.zeros(len(x)),
        gamma=None,
        control_bound=3.0,
        curvature=C,
        sink_margin=0.0,  # the 4 x 6 centres inside the target (spacing 1 m)
        initial_fit="nonnegative",
    )
    sol = solve(problem)
    assert sol.success, sol.status
    fb = DensityFeedback(basis, sol.v, sol.w)
    u = fb(_dense_states(dom, (25, 25, 18)))
    assert np.all(u[:, 0] >= 0)
    assert np.all(np.abs(u[:, 1]) * C <= u[:, 0])
    assert np.all(np.abs(u) <= 3.0)


# -- reach / avoid end to end ----------------------------------------------------------------
@pytest.fixture(scope="module")
def tiny_results(tmp_path_factory):
    root = tmp_path_factory.mktemp("dubins_results")
    summaries = {
        run: run_experiment(load_config(experiment=run, overrides=TINY), root / run, run)
        for run in dubins.RUNS
    }
    return root, summaries


@pytest.mark.parametrize("run", dubins.RUNS)
def test_reach_avoid_end_to_end_on_a_small_configuration(tiny_results, run):
    root, summaries = tiny_results
    s = summaries[run]
    assert s["n_trajectories"] == 40
    assert s["n_reached"] >= 0.85 * s["n_trajectories"]
    assert s["n_collided"] == 0
    assert s["max_abs_u"] <= 3.0
    assert s["solver_status"] == "optimal"
    heading = load_results(root / run)["trajectories"]["states"][:, :, 2]
    heading = heading[~np.isnan(heading)]
    assert np.all((heading >= -PI) & (heading < PI))
    if run == "dubins_curvature":
        assert s["curvature_bound"] == 4.0
        assert s["max_curvature"] <= s["curvature_bound"]
        assert (
            load_results(root / run)["trajectories"]["controls"][..., 0][
                ~np.isnan(load_results(root / run)["trajectories"]["controls"][..., 0])
            ].min()
            >= 0
        )


def test_figures_and_tables_from_the_small_runs(tiny_results, tmp_path):
    root, summaries = tiny_results
    cfgs = {run: load_config(experiment=run, overrides=TINY) for run in dubins.RUNS}
    dirs = {run: root / run for run in dubins.RUNS}
    fig3 = dubins.fig3_dubins(cfgs, dirs)
    fig4 = dubins.fig4_dubins_controls(cfgs, dirs)
    for col, run in enumerate(dubins.RUNS):  # each panel draws exactly the stored runs
        res = load_results(dirs[run])
        states, controls = res["trajectories"]["states"], res["trajectories"]["controls"]
        paths = [ln for ln in fig3.axes[col].lines if len(ln.get_xdata()) == states.shape[1]]
        assert len(paths) == len(states)
        for ln, traj in zip(paths, states, strict=True):
            assert np.array_equal(ln.get_xdata(), traj[:, 0], equal_nan=True)
            assert np.array_equal(ln.get_ydata(), traj[:, 1], equal_nan=True)
        failed = ~res["metrics"]["reached"].to_numpy() | res["metrics"]["collided"].to_numpy()
        red = [ln.get_color() == "tab:red" for ln in paths]
        assert red == failed.tolist()
        u1_axis = fig4.axes[col]  # row 0 of the (rows, runs) grid: u1
        u1 = [ln.get_ydata() for ln in u1_axis.lines if len(ln.get_ydata()) == controls.shape[1]]
        assert np.array_equal(np.array(u1), controls[:, :, 0], equal_nan=True)
    dubins.save_fig3(cfgs, dirs, tmp_path / "fig3.png")
    assert (tmp_path / "fig3.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    table = dubins.summary_table(dirs)
    assert list(table.index) == list(dubins.RUNS)
    assert table.loc["dubins_curvature", "max curvature"] <= 4.0
    crit = dubins.done_criteria(summaries["dubins_curvature"])
    assert crit["none enters Xu5"] and crit["max curvature <= bound"]
    with pytest.raises(InputError, match="no Dubins run"):
        dubins.fig3_dubins({}, {})


def test_no_approach_rows_hold_at_the_solution(tiny_results):
    """Centres next to the faces / the inflated obstacle: their flux does not point at it
    (checked with the geometry recomputed here, not with the program's rows)."""
    root, _ = tiny_results
    cfg = load_config(experiment="dubins", overrides=TINY)
    p = cfg["program"]
    assert p["boundary_layers"] == 2 and p["obstacle_layers"] == 2
    sc = Scenario.from_config(cfg)
    vel = np.load(root / "dubins" / "operators.npz")["velocities"]
    sol = np.load(root / "dubins" / "solution.npz")
    v, w = sol["v"], sol["w"]
    flux = vel[0] * v[:, None] + np.einsum("jkn,jk->kn", vel[1:] - vel[:1], w)  # (P, n)
    c = sc.basis.centres
    carried = v > 1e-9 * v.max()
    obs = sc.obstacles[0]
    dist = obs.distance_to_centre(c)
    near = carried & (dist <= obs.radius + p["obstacle_margin"] + 2 * sc.basis.spacing[0])
    towards = (obs.centre - c[near, :2]) / dist[near, None]
    assert near.sum() > 20
    assert np.all(np.einsum("kn,kn->k", towards, flux[near, :2]) <= 1e-6)
    lo, hi, d = sc.domain.lower, sc.domain.upper, sc.basis.spacing
    for i in (0, 1):
        low = carried & (c[:, i] <= lo[i] + 1.001 * d[i])
        high = carried & (c[:, i] >= hi[i] - 1.001 * d[i])
        assert np.all(flux[low, i] >= -1e-6) and np.all(flux[high, i] <= 1e-6)
