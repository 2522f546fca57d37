"""Process noise: the diffusion generator on the centres (pfnav.learning.diffusion) against the
variance law and mass conservation, seeded Euler-Maruyama noise in the closed loop and in
the snapshot data, and the pure-pursuit path follower (pfnav.control.followers)."""

import numpy as np
import pytest
import scipy.sparse as sp
from scipy.sparse.linalg import expm_multiply

from pfnav.control.followers import PurePursuit
from pfnav.control.simulate import simulate
from pfnav.errors import InputError
from pfnav.learning.basis import GaussianRBFGrid
from pfnav.learning.diffusion import diffusion_generator, noise_diffusion
from pfnav.world.dynamics import DubinsCar, SingleIntegrator, generate_snapshots
from pfnav.world.sets import Box, Disc

PI = np.pi
PLANE = Box([-3.0, -3.0], [3.0, 3.0])


def flat(x):
    return np.zeros(np.atleast_2d(x).shape[0])


# -- the diffusion generator ----------------------------------------------------------------
def test_diffusion_generator_is_metzler_and_conserves_mass_inside():
    basis = GaussianRBFGrid(Box([0, 0, -PI], [1, 1, PI], periodic=(2,)), (5, 6, 4))
    rng = np.random.default_rng(0)
    d = rng.uniform(0.01, 0.1, (basis.size, 3))
    gen = diffusion_generator(basis, d)
    off = gen - sp.diags(gen.diagonal())
    assert off.min() >= 0
    col = np.asarray(gen.sum(axis=0)).ravel()
    idx = np.array(np.unravel_index(np.arange(basis.size), basis.shape)).T
    at_face = np.zeros(basis.size)  # face outflow: one blocked direction per face touched
    for i in (0, 1):
        at_face += (
            ((idx[:, i] == 0) | (idx[:, i] == basis.shape[i] - 1)) * d[:, i] / basis.spacing[i] ** 2
        )
    np.testing.assert_allclose(col, -at_face, atol=1e-12)
    assert np.all(col[at_face == 0] == pytest.approx(0, abs=1e-12))


def test_point_mass_variance_grows_as_2_d_t():
    basis = GaussianRBFGrid(Box([-5, -5], [5, 5]), (41, 41))  # spacing 0.25
    dcoef = np.array([0.02, 0.05])
    gen = diffusion_generator(basis, dcoef)
    start = np.zeros(basis.size)
    k = np.ravel_multi_index((20, 20), basis.shape)
    start[k] = 1.0
    c = basis.centres
    for t in (0.1, 0.5, 2.0):
        mass = expm_multiply(gen * t, start)
        assert mass.sum() == pytest.approx(1.0, abs=1e-9)  # far from the faces
        mean = mass @ c
        var = mass @ (c - mean) ** 2
        np.testing.assert_allclose(mean, 0.0, atol=1e-12)
        np.testing.assert_allclose(var, 2 * dcoef * t, rtol=1e-9)


def test_periodic_axis_wraps_and_conserves():
    basis = GaussianRBFGrid(Box([-PI], [PI], periodic=(0,)), (8,))
    gen = diffusion_generator(basis, 0.3)
    np.testing.assert_allclose(np.asarray(gen.sum(axis=0)).ravel(), 0.0, atol=1e-12)
    assert gen[7, 0] > 0 and gen[0, 7] > 0


def test_diffusion_generator_rejects_unknown_centres():
    basis = GaussianRBFGrid(PLANE, (4, 4))
    d = np.full((16, 2), 0.1)
    d[5] = np.nan
    with pytest.raises(InputError, match="diffusion at centre 5"):
        diffusion_generator(basis, d)
    with pytest.raises(InputError, match="expected \\(\\), \\(2,\\) or \\(16, 2\\)"):
        diffusion_generator(basis, np.ones(3))
    np.testing.assert_allclose(noise_diffusion(0.2, 2), [0.02, 0.02])


# -- noise in the closed loop and in the data -----------------------------------------------
def free_run(noise, seed=7, n=2000, t_max=1.0):
    """A single integrator that never moves (u = 0) from the origin; no target in reach."""
    return simulate(
        SingleIntegrator(),
        lambda x: np.zeros((x.shape[0], 2)),
        np.zeros((n, 2)),
        domain=Box([-50, -50], [50, 50]),
        target=Disc([40.0, 40.0], 1.0),
        traversability=flat,
        dt=0.01,
        t_max=t_max,
        noise=noise,
        noise_seed=seed,
    )


def test_zero_noise_leaves_the_closed_loop_unchanged():
    kw = dict(domain=PLANE, target=Disc([0, 2], 0.5), obstacles=(), traversability=flat, t_max=5.0)

    def toward(x):
        return np.clip(np.array([0.0, 2.0]) - x, -1, 1)

    x0 = np.array([[0.5, -2.0], [-1.0, -1.0]])
    base = simulate(SingleIntegrator(), toward, x0, **kw)
    zero = simulate(SingleIntegrator(), toward, x0, noise=0.0, noise_seed=3, **kw)
    np.testing.assert_array_equal(base.states, zero.states)


def test_free_integrator_variance_after_t_is_s2_t():
    s, n = 0.2, 2000
    res = free_run([s, 0.5 * s], n=n)
    end = res.states[:, -1]
    var = end.var(axis=0, ddof=1)
    # the sample variance of 2000 normals has relative s.e. sqrt(2 / 1999) = 3.2 %
    np.testing.assert_allclose(var, [s**2 * 1.0, (0.5 * s) ** 2], rtol=4 * np.sqrt(2 / (n - 1)))
    np.testing.assert_allclose(end.mean(axis=0), 0.0, atol=4 * s / np.sqrt(n))
    # seeded: the same seed gives the same paths, another seed other paths
    np.testing.assert_array_equal(free_run(s, n=50).states, free_run(s, n=50).states)
    assert not np.array_equal(free_run(s, n=50).states, free_run(s, seed=8, n=50).states)


def test_noise_needs_a_seed_and_valid_intensity():
    with pytest.raises(InputError, match="expected an integer seed"):
        free_run(0.1, seed=None, n=3)
    with pytest.raises(InputError, match="expected a number >= 0"):
        free_run(-0.1, n=3)


def test_snapshot_noise():
    quiet = generate_snapshots(DubinsCar(), Box([-3, -3, -PI], [3, 3, PI], (2,)), 500, 0.01, 1)
    zero = generate_snapshots(
        DubinsCar(), Box([-3, -3, -PI], [3, 3, PI], (2,)), 500, 0.01, 1, noise=0.0
    )
    np.testing.assert_array_equal(quiet.y, zero.y)
    s, q = 0.5, 20000
    data = generate_snapshots(SingleIntegrator(), PLANE, q, 0.01, 2, noise=s)
    resid = data.y[1] - (data.x + 0.01 * np.array([1.0, 0.0]))
    np.testing.assert_allclose(resid.var(axis=0), s**2 * 0.01, rtol=4 * np.sqrt(2 / q))


# -- pure pursuit ---------------------------------------------------------------------------
L_PATH = np.array([[-2.0, -2.0], [2.0, -2.0], [2.0, 2.0]])


def test_pure_pursuit_tracks_a_path_with_the_single_integrator():
    follower = PurePursuit([L_PATH], lookahead=0.3, speed=1.0)
    res = simulate(
        SingleIntegrator(),
        follower,
        np.array([[-2.0, -1.8], [-1.5, -2.2]]),
        domain=PLANE,
        target=Disc([2.0, 2.0], 0.2),
        traversability=flat,
        t_max=20.0,
    )
    assert res.metrics["reached"].all()
    # never further from the path than where it started, and cuts the corner by < lookahead
    pos = res.states[~np.isnan(res.states[..., 0])]
    dist = np.minimum(np.abs(pos[:, 1] + 2) + np.maximum(pos[:, 0] - 2, 0), np.abs(pos[:, 0] - 2))
    assert dist.max() < 0.3
    np.testing.assert_allclose(np.linalg.norm(follower(np.array([[0.0, -2.0]])), axis=1), 1.0)


def test_pure_pursuit_aim_points_equal_the_brute_force_nearest_point():
    """The k-d tree's nearest path point against the full distance matrix (the reference)."""
    rng = np.random.default_rng(3)
    paths = [np.cumsum(rng.normal(size=(40, 2)), axis=0) for _ in range(3)]
    follower = PurePursuit(paths, lookahead=0.4, speed=1.0)
    pos = rng.normal(scale=4.0, size=(500, 2))
    d2 = ((pos[:, None, :] - follower._points[None, :, :]) ** 2).sum(axis=2)
    near = np.argmin(d2, axis=1)
    pid = follower._path_id[near]
    s_aim = np.minimum(follower._arc[near] + 0.4, follower._length[pid])
    expected = np.empty_like(pos)
    for k in range(len(pos)):
        i = pid[k]
        p = follower.paths[i]
        arc = follower._arc[follower._offset[i] : follower._offset[i] + len(p)]
        expected[k] = [np.interp(s_aim[k], arc, p[:, c]) for c in range(2)]
    np.testing.assert_allclose(follower.aim_points(pos), expected, rtol=0, atol=1e-12)


@pytest.mark.slow
def test_pure_pursuit_drives_the_dubins_car_along_the_path():
    follower = PurePursuit([L_PATH], lookahead=0.5, speed=1.0, turn_bound=3.0)
    starts = np.array([[-2.0, -2.0, 0.0], [-2.0, -1.7, PI], [-1.8, -2.2, PI / 2]])
    res = simulate(
        DubinsCar(),
        follower,
        starts,
        domain=Box([-3, -3, -PI], [3, 3, PI], (2,)),
        target=Disc([2.0, 2.0], 0.3),
        traversability=flat,
        t_max=30.0,
    )
    assert res.metrics["reached"].all()
    u = res.controls[~np.isnan(res.controls[..., 0])]
    assert np.abs(u[:, 1]).max() <= 3.0 and u[:, 0].min() >= 0.2 - 1e-12


# -- the sweep, end to end on the small Example 1 ---------------------------------------------
def test_noise_sweep_on_example1(example1):
    from pfnav.experiments import noise
    from pfnav.workflow.scenario import load_config, merge

    cfg = example1["cfg"]
    sc = example1["scenario"]
    ncfg = merge(
        load_config()["noise"],
        {"levels": [0.0, 0.2], "examples": {"single_integrator": {"n_trajectories": 6}}},
    )
    ncfg["examples"] = {"single_integrator": ncfg["examples"]["single_integrator"]}
    paths = noise.planned_paths(sc, ncfg["planner"])
    assert len(paths) == 2  # one per initial disc
    for p in paths:
        clearance = np.linalg.norm(p - sc.obstacles[0].centre, axis=1).min()
        assert clearance > sc.obstacles[0].radius + 0.25 - 0.05  # blocked cells: one cell slack
        assert sc.target.contains(p[-1:])[0]
    from pfnav.workflow.pipeline import solution_record

    solved = example1["solution"]
    sol = {"v": solved.v, "w": solved.w, "record": solution_record(solved)}
    table = noise.sweep_example(cfg, sol, example1["data"], ncfg, "single_integrator")
    assert len(table) == 12 and set(table["law"]) == set(noise.LAWS)  # 2 levels, 1 terrain
    assert (table["noise_rise"] > 0).sum() == 4
    quiet = table[table["noise"] == 0.0]
    assert (quiet["reached"] == 6).all() and (quiet["collided"] == 0).all()
    assert (table["reached"] + table["left_domain"] + table["stalled"] == 6).all()
    aware = table[table["law"].str.startswith("noise_aware")]
    # the noise-aware plans predict collisions and exits (more with more noise) ...
    constant = aware[aware["noise_rise"] == 0]
    loud, calm = constant[constant["noise"] == 0.2], constant[constant["noise"] == 0.0]
    assert (loud["predicted_exit"].to_numpy() > calm["predicted_exit"].to_numpy()).all()
    budgeted = table[table["law"] == "noise_aware_budget"]
    assert (budgeted["predicted_collision"] <= ncfg["collision_probability"] * (1 + 1e-9)).all()
    # ... and pure pursuit predicts nothing
    assert table.loc[table["law"] == "pure_pursuit", "predicted_collision"].isna().all()
    assert (table["simulated_collision"] == table["collided"] / 6).all()
