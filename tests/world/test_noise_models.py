"""Noise models s(x) (pfnav.world.noise): the Ito step of the closed loop and of the data,
constant and terrain-dependent noise learned back per centre
(pfnav.learning.data.diffusion_from_transitions, pfnav.experiments.diffusion_accuracy), and the
models' input checks."""

import numpy as np
import pytest

from pfnav.control.simulate import simulate
from pfnav.errors import InputError
from pfnav.learning.diffusion import interior_centres, learned_diffusion, true_diffusion
from pfnav.workflow.scenario import experiment_noise, load_config, merge
from pfnav.world.dynamics import (
    DubinsCar,
    SingleIntegrator,
    generate_snapshots,
    random_policy_drives,
)
from pfnav.world.noise import (
    ConstantNoise,
    NoiseModel,
    RoughnessMap,
    TerrainNoise,
    as_noise_model,
    noise_from_config,
    roughness_map,
)
from pfnav.world.sets import Box, Disc

BIG = Box([-50.0, -50.0], [50.0, 50.0])


def ramp(x):
    """A roughness rising linearly along x1 over [-5, 5]."""
    return np.clip((np.atleast_2d(x)[:, 0] + 5.0) / 10.0, 0.0, 1.0)


def flat(x):
    return np.zeros(np.atleast_2d(x).shape[0])


def one_step(noise, n=20000, dt=0.5, seed=3):
    """States after one step of dt from the origin at u = (1, 0), shape (n, 2)."""
    res = simulate(
        SingleIntegrator(),
        lambda x: np.tile([1.0, 0.0], (x.shape[0], 1)),
        np.zeros((n, 2)),
        domain=BIG,
        target=Disc([40.0, 40.0], 1.0),
        traversability=flat,
        dt=dt,
        t_max=2 * dt,
        noise=noise,
        noise_seed=seed,
    )
    return res.states[:, 1]


# -- the Ito step -------------------------------------------------------------------------------
def test_one_step_variance_is_s_at_the_start_squared_dt():
    model = TerrainNoise([0.1, 0.1], [1.0, 0.5], ramp)
    dt, n = 0.5, 20000
    end = one_step(model, n, dt)
    s_start = model(np.zeros((1, 2)))[0]  # (0.6, 0.35); at the step's end it is (0.65, 0.375)
    se = np.sqrt(2 / (n - 1))  # relative standard error of a sample variance
    np.testing.assert_allclose(end.var(axis=0, ddof=1), s_start**2 * dt, rtol=4 * se)
    s_end = model(np.array([[dt, 0.0]]))[0]
    assert end.var(axis=0, ddof=1)[0] < (1 - 6 * se) * s_end[0] ** 2 * dt
    # no noise-induced drift (a Stratonovich step would add s s' dt / 2 = 0.015 along x1)
    for i, expected in enumerate((dt, 0.0)):
        assert abs(end[:, i].mean() - expected) < 4 * s_start[i] * np.sqrt(dt / n)


def test_data_steps_are_ito_too():
    box = Box([-5.0, -5.0], [5.0, 5.0])
    model = TerrainNoise([0.05, 0.05], [0.4, 0.4], ramp)
    data = generate_snapshots(SingleIntegrator(), box, 20000, 0.01, 2, noise=model)
    z = (data.y[1] - data.x - 0.01 * np.array([1.0, 0.0])) / (model(data.x) * np.sqrt(0.01))
    np.testing.assert_allclose(z.var(axis=0), 1.0, rtol=4 * np.sqrt(2 / 20000))
    car = Box([-5.0, -5.0, -np.pi], [5.0, 5.0, np.pi], (2,))
    cmodel = TerrainNoise([0.05] * 3, [0.4] * 3, ramp)
    drives = random_policy_drives(DubinsCar(), car, 400, 20, 0.01, [1.0, 1.0], 5, noise=cmodel)
    same = drives.episode[1:] == drives.episode[:-1]
    x, y, u = drives.states[:-1][same], drives.states[1:][same], drives.controls[:-1][same]
    step = DubinsCar().step(x, u, 0.01) - x
    resid = y - x - step
    resid[:, 2] = (resid[:, 2] + np.pi) % (2 * np.pi) - np.pi
    z = resid / (cmodel(x) * np.sqrt(0.01))
    np.testing.assert_allclose(z.var(axis=0), 1.0, rtol=4 * np.sqrt(2 / z.shape[0]))


def test_s1_zero_is_the_constant_model_exactly():
    rough = RoughnessMap(np.linspace(0, 1, 20 * 30).reshape(20, 30), (-5, 5, -5, 5))
    x = np.random.default_rng(0).uniform(-6, 6, (500, 2))
    const, terr = ConstantNoise(np.array([0.2, 0.1])), TerrainNoise([0.2, 0.1], 0.0, rough)
    np.testing.assert_array_equal(terr(x), const(x))
    np.testing.assert_array_equal(one_step(terr, n=50), one_step(const, n=50))
    # a number is the constant model, bit for bit, in the loop and in the data
    np.testing.assert_array_equal(one_step(0.2, n=50), one_step(ConstantNoise([0.2, 0.2]), n=50))
    box = Box([-5.0, -5.0], [5.0, 5.0])
    a = generate_snapshots(SingleIntegrator(), box, 300, 0.01, 2, noise=[0.2, 0.1])
    b = generate_snapshots(SingleIntegrator(), box, 300, 0.01, 2, noise=terr)
    np.testing.assert_array_equal(a.y, b.y)
    cfg_model = noise_from_config({"kind": "constant", "s0": [0.2, 0.1]}, 2)
    np.testing.assert_array_equal(cfg_model(x), const(x))


def test_terrain_noise_rises_with_the_roughness():
    rough = RoughnessMap(np.tile(np.linspace(0, 1, 11)[:, None], (1, 5)), (0, 10, 0, 4))
    model = TerrainNoise(0.05, [0.2, 0.2, 0.1], rough)
    x = np.column_stack([np.linspace(0, 10, 50), np.full(50, 2.0), np.zeros(50)])
    s = model(x)
    assert s.shape == (50, 3) and isinstance(model, NoiseModel)
    assert np.all(np.diff(s, axis=0) >= 0)
    np.testing.assert_allclose(s[0], 0.05)
    np.testing.assert_allclose(s[-1], [0.25, 0.25, 0.15])


# -- the roughness feature --------------------------------------------------------------------
def test_roughness_feature_of_the_configured_maps():
    from pfnav.workflow.scenario import Scenario
    from pfnav.world.terrain import GridTraversability

    cfg = load_config(experiment="dubins_logged")
    sc = Scenario.from_config(cfg)
    r = roughness_map(sc.traversability, sc.extent)
    assert r.source == "elevation"  # the hills' elevation, through the zero-on-target blend
    assert r.values.min() == 0 and r.values.max() == pytest.approx(1)
    # the tops of the hills are flat, their flanks rough
    top, flank = np.array([[5.0, 3.0, 0.0]]), np.array([[5.0 + 1.2, 3.0, 0.0]])
    assert r(flank)[0] > 0.5 > 0.1 > r(top)[0]
    grid = GridTraversability(np.outer(np.linspace(0, 1, 30), np.ones(20)) ** 2, sc.extent)
    assert roughness_map(grid, sc.extent).source == "traversability"
    flat_map = GridTraversability(np.full((10, 10), 0.3), sc.extent)
    assert np.all(roughness_map(flat_map, sc.extent).values == 0)
    model = experiment_noise(cfg, {"kind": "terrain", "s0": 0.05, "s1": 0.15}, sc.domain)
    s = model(np.vstack([top, flank]))
    assert s.shape == (2, 3) and s[1, 0] > s[0, 0] >= 0.05


# -- bad input ------------------------------------------------------------------------------------
@pytest.mark.parametrize(
    "spec, message",
    [
        ({"kind": "terrain", "s0": -0.1, "s1": 0.1}, r"noise\.s0=-0\.1"),
        ({"kind": "terrain", "s0": 0.1, "s1": -0.2}, r"noise\.s1=-0\.2"),
        ({"kind": "terrain", "s0": 0.1, "s1": float("nan")}, r"noise\.s1=nan"),
        ({"kind": "gusty", "s0": 0.1}, r"noise\.kind='gusty'"),
        ({"kind": "constant", "s0": 0.1, "s1": 0.1}, r"unknown key\(s\) \['s1'\]"),
        ({"kind": "terrain", "s0": 0.1}, "has no s1"),
        ({"kind": "constant"}, "has no s0"),
        ({"kind": "terrain", "s0": 0.1, "s1": 0.1}, "expected the terrain"),
        ({"kind": "constant", "s0": [0.1, 0.2, 0.3]}, r"expected a number >= 0 or 2 numbers"),
        (-0.3, r"noise=-0\.3"),
    ],
)
def test_bad_noise_raises_naming_the_value(spec, message):
    with pytest.raises(InputError, match=message):
        noise_from_config(spec, 2)


def test_bad_models_and_windows_raise():
    with pytest.raises(InputError, match=r"noise s0"):
        TerrainNoise([0.1, -0.1], [0.1, 0.1], ramp)
    with pytest.raises(InputError, match="dimension 3; expected 2"):
        as_noise_model(ConstantNoise([0.1, 0.1, 0.1]), 2)
    with pytest.raises(InputError, match="config mapping"):
        as_noise_model({"kind": "constant", "s0": 0.1}, 2)
    with pytest.raises(InputError, match="roughness window=1"):
        roughness_map(flat, (0, 1, 0, 1), window=1)
    with pytest.raises(InputError, match=r"expected finite values in \[0, 1\]"):
        RoughnessMap(np.full((3, 3), 1.5), (0, 1, 0, 1))


# -- the diffusion learned back per centre ---------------------------------------------------------
def small_log_config(dynamics="single_integrator", shape=(18, 18), bandwidth=0.5, n=100_000):
    """The diffusion_accuracy section on a small drive-log scene (the dubins_logged map)."""
    cfg = load_config()
    exp = cfg["dubins_logged"]
    if dynamics == "single_integrator":
        exp = merge(
            exp,
            {
                "dynamics": {"kind": "single_integrator"},
                "domain": {"lower": [-3.0, -3.0], "upper": [9.0, 9.0], "periodic": []},
            },
        )
    cfg["small_log"] = merge(exp, {"basis": {"shape": list(shape)}})
    sec = merge(
        cfg["diffusion_accuracy"],
        {"experiment": "small_log", "bandwidth": bandwidth, "n_transitions": [n]},
    )
    return cfg, sec


def test_constant_and_terrain_noise_are_learned_back_per_centre():
    from pfnav.experiments.diffusion_accuracy import accuracy_table

    cfg, sec = small_log_config()
    table = accuracy_table(cfg, sec).set_index("case")
    # measured 5.0 % and 5.6 % (140 effective samples per window); 10 % is issue 22's target
    for case in ("constant", "terrain"):
        row = table.loc[case]
        assert row["compared"] >= 250 and row["unknown"] == 0
        assert row["median_rel_error"] < 0.10, (case, row["median_rel_error"])
        assert abs(row["bias"]) < 0.03, (case, row["bias"])
    # the profile rises: the roughest quarter's D over the smoothest's (true 8.1)
    assert (
        table.loc["terrain", "rough_over_smooth"]
        > 0.8 * table.loc["terrain", "true_rough_over_smooth"]
    )
    assert np.isnan(table.loc["constant", "rough_over_smooth"])


def test_the_car_s_diffusion_is_learned_with_its_drift_removed():
    """Dubins car, constant s = 0.1, a window of one sigma on 8 x 8 x 6 centres: the drift's
    change across a window (u1 cos(heading)) is regressed out (the estimator on [1, u]
    alone, before issue 22, was off by a median 27 % here: +67 % on x1, +37 % on x2)."""
    from pfnav.experiments.diffusion_accuracy import case_config, measure_case

    cfg, sec = small_log_config("dubins", (8, 8, 6), 1.0, 30_000)
    exp = case_config(cfg, "small_log", sec["cases"]["constant"]["noise"], 30_000, sec["seed"])
    res = measure_case(exp, 1.0, 1)
    assert res["median_rel_error"] < 0.10, res["median_rel_error"]  # measured 5.8 %
    np.testing.assert_allclose(res["true"][res["mask"]], 0.1**2 / 2)
    again = measure_case(exp, 1.0, 1)  # the config's seed fixes the drives and the noise
    np.testing.assert_array_equal(again["learned"], res["learned"])
    other = measure_case(merge(exp, {"seed": exp["seed"] + 1}), 1.0, 1)
    assert not np.array_equal(other["learned"], res["learned"])


def test_true_diffusion_and_interior_centres():
    from pfnav.learning.basis import GaussianRBFGrid

    basis = GaussianRBFGrid(Box([0, 0, -np.pi], [10, 4, np.pi], (2,)), (6, 5, 4))
    rough = RoughnessMap(np.tile(np.linspace(0, 1, 11)[:, None], (1, 5)), (0, 10, 0, 4))
    d = true_diffusion(basis, TerrainNoise([0.1] * 3, 0.3, rough))
    assert d.shape == (basis.size, 3)
    s = 0.1 + 0.3 * rough(basis.centres)
    np.testing.assert_allclose(d, np.broadcast_to(0.5 * s[:, None] ** 2, d.shape))
    inner = interior_centres(basis, 1)
    assert inner.sum() == 4 * 3 * 4  # the heading is periodic: no face
    np.testing.assert_allclose(true_diffusion(basis, 0.2), np.full((basis.size, 3), 0.02))


# -- the config's noise reaches the data and the closed loop ------------------------------------
def test_configured_terrain_noise_in_the_snapshots_and_the_closed_loop(example1, tmp_path):
    from pfnav.control.feedback import FeedbackData
    from pfnav.workflow.pipeline import run_closed_loop, stage_snapshots

    e = example1
    spec = {"kind": "terrain", "s0": 0.0, "s1": 0.3}
    cfg = merge(e["cfg"], {"data": {"noise": spec, "n_samples": 4000}})
    data = stage_snapshots(cfg, tmp_path / "snapshots.npz")
    sc = e["scenario"]
    model = experiment_noise(cfg, spec, sc.domain)
    s = model(data.x)
    rough = s[:, 0] > 0.05  # where the noise is not negligible
    moves = np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]]) * data.dt  # u = 0, e_1, e_2
    z = (data.y - data.x[None] - moves[:, None]) / (s * np.sqrt(data.dt))
    z = z[:, rough].reshape(-1, 2)
    np.testing.assert_allclose(z.var(axis=0), 1.0, rtol=4 * np.sqrt(2 / z.shape[0]))
    fb = FeedbackData.of(e["solution"], e["problem"])
    sim = {"noise": spec, "noise_seed": 4, "n_trajectories": 5, "t_max": 2.0}
    noisy = run_closed_loop(merge(e["cfg"], {"simulation": sim}), sc, fb)
    quiet = run_closed_loop(merge(e["cfg"], {"simulation": {**sim, "noise": 0.0}}), sc, fb)
    assert not np.array_equal(np.nan_to_num(noisy.states), np.nan_to_num(quiet.states))
    const = {**sim, "noise": {"kind": "terrain", "s0": 0.1, "s1": 0.0}}
    plain = {**sim, "noise": 0.1}
    a = run_closed_loop(merge(e["cfg"], {"simulation": const}), sc, fb)
    b = run_closed_loop(merge(e["cfg"], {"simulation": plain}), sc, fb)
    np.testing.assert_array_equal(a.states, b.states)


def test_learned_diffusion_marks_what_it_knows():
    from pfnav.learning.basis import GaussianRBFGrid
    from pfnav.learning.data import Transitions

    box = Box([-3.0, -3.0], [3.0, 3.0])
    data = generate_snapshots(SingleIntegrator(), box, 8000, 0.01, 4, noise=0.3)
    tr = Transitions.from_snapshots(data)
    half = Transitions(tr.x[tr.x[:, 0] < 0], tr.u[tr.x[:, 0] < 0], tr.y[tr.x[:, 0] < 0], 0.01)
    basis = GaussianRBFGrid(box, (6, 6))
    d, known = learned_diffusion(basis, half, 1.0)
    assert d.shape == (36, 2) and 0 < known.sum() < 36
    assert np.all(np.isnan(d[~known])) and np.all(basis.centres[known, 0] < 1.0)
    np.testing.assert_allclose(np.median(d[known], axis=0), 0.045, rtol=0.1)


@pytest.mark.parametrize(
    "override, message",
    [
        (
            {"dubins_logged": {"data": {"noise": {"kind": "gusty", "s0": 0.1}}}},
            r"dubins_logged\.data\.noise: got \{'kind': 'gusty', 's0': 0\.1\}; expected "
            r"'constant' or 'terrain'",
        ),
        (
            {"single_integrator": {"simulation": {"noise": {"kind": "terrain", "s0": 0.1}}}},
            r"single_integrator\.simulation\.noise: got .*the keys \['kind', 's0', 's1'\]",
        ),
        (
            {"diffusion_accuracy": {"experiment": "dubins"}},
            r"diffusion_accuracy\.experiment: got 'dubins'; expected a drive-log experiment, "
            r"one of \['dubins_logged'\]",
        ),
        (
            {"diffusion_accuracy": {"bandwidth": 2.0}},
            r"diffusion_accuracy\.bandwidth: got 2\.0; expected a number <= 1",
        ),
    ],
)
def test_the_config_schema_checks_the_noise_keys(override, message):
    from pfnav.workflow.config_schema import validate_config

    with pytest.raises(InputError, match=message):
        validate_config(merge(load_config(), override))
    spec = {"kind": "terrain", "s0": 0.05, "s1": [0.1, 0.1, 0.05], "window": 3}
    validate_config(merge(load_config(), {"dubins_logged": {"data": {"noise": spec}}}))


def test_the_chain_carries_the_per_centre_diffusion_of_a_terrain_noise_log():
    from pfnav.experiments.diffusion_accuracy import case_config, drive_transitions
    from pfnav.experiments.dubins_logged import drives_with_transitions
    from pfnav.learning.diffusion import diffusion_generator
    from pfnav.learning.logged_chain import upwind_from_transitions
    from pfnav.learning.markov import keep_out
    from pfnav.workflow.scenario import Scenario

    cfg, sec = small_log_config(n=60_000)
    exp = case_config(cfg, "small_log", sec["cases"]["terrain"]["noise"], 60_000, sec["seed"])
    sc = Scenario.from_config(exp)
    tr = drive_transitions(drives_with_transitions(exp), sc.domain)
    plain, _ = upwind_from_transitions(sc.basis, tr, 0.5, "axis", 10.0)
    noisy, cov = upwind_from_transitions(sc.basis, tr, 0.5, "axis", 10.0, diffusion=True)
    d, known = learned_diffusion(sc.basis, tr, 0.5, 10.0)
    assert np.array_equal(known, cov.covered) and noisy.diagnostics["no_diffusion_centres"] == 0
    gen = diffusion_generator(sc.basis, np.where(known[:, None], d, 0.0))
    assert abs(noisy.drift - plain.drift - keep_out(gen, ~known)).max() < 1e-12
    # per centre, not one number: the rough flanks diffuse faster than the smooth tops
    r = experiment_noise(exp, exp["data"]["noise"], sc.domain).roughness(sc.basis.centres)
    inner = known & interior_centres(sc.basis, 1)
    rough, smooth = inner & (r > 0.6), inner & (r < 0.1)
    assert rough.sum() >= 10 and smooth.sum() >= 10
    assert np.median(d[rough]) > 3 * np.median(d[smooth])
