"""Tests of the seeded random-scenario generator (pfnav.workflow.random_scenarios)."""

import copy

import numpy as np
import pytest

from pfnav.errors import InputError
from pfnav.learning.basis import spacing_of
from pfnav.planning.methods import pipeline_defaults
from pfnav.workflow.names import scenario_seeds
from pfnav.workflow.random_scenarios import gridded_hills, random_scenario
from pfnav.workflow.scenario import Scenario, load_config
from pfnav.world.terrain import GaussianHills, grid_axes

SEEDS = range(25)


@pytest.fixture(scope="module")
def settings():
    return load_config(experiment="suite")


@pytest.mark.parametrize("vehicle", ["single_integrator", "dubins"])
def test_same_seed_same_scenario_and_seeds_differ(settings, vehicle):
    a = random_scenario(vehicle, 7, settings, "upwind")
    assert a == random_scenario(vehicle, 7, settings, "upwind")
    b = random_scenario(vehicle, 8, settings, "upwind")
    assert a["sets"] != b["sets"] and a["terrain"] != b["terrain"] and a["seed"] != b["seed"]


@pytest.mark.parametrize("vehicle", ["single_integrator", "dubins"])
def test_scenarios_meet_the_world_settings(settings, vehicle):
    w = settings["world"]
    d = spacing_of(w["extent"], settings["vehicles"][vehicle]["basis"]["shape"])
    clear = w["clearance_spacings"] * d
    for seed in SEEDS:
        cfg = random_scenario(vehicle, seed, settings)
        sets = cfg["sets"]
        obstacles = sets["obstacles"]
        assert 1 <= len(obstacles) <= 3
        start, goal = np.array(sets["initial"][0]["centre"]), np.array(sets["target"]["centre"])
        assert np.linalg.norm(start - goal) >= w["min_separation"]
        for disc, r in ((start, w["start_radius"]), (goal, w["target_radius"])):
            assert np.all(disc - r - clear >= 0) and np.all(disc + r + clear <= 10)
            for o in obstacles:
                assert 0.4 <= o["radius"] <= 0.9
                gap = np.linalg.norm(disc - o["centre"]) - o["radius"] - r
                assert gap > clear
        assert cfg["program"]["obstacle_margin"] == pytest.approx(1.0 * d)
        assert cfg["program"]["sink_margin"] == pytest.approx(-0.5 * d)
        n_basis = int(np.prod(cfg["basis"]["shape"]))
        samples = settings["vehicles"][vehicle]["data"]["samples_per_rbf"]
        assert cfg["data"]["n_samples"] == samples * n_basis


def test_dubins_heading_is_a_periodic_full_turn(settings):
    cfg = random_scenario("dubins", 0, settings)
    sc = Scenario.from_config(cfg)
    assert sc.domain.periodic == (2,)
    assert sc.domain.widths[2] == pytest.approx(2 * np.pi)
    assert sc.basis.shape[2] == 8


def test_terrain_is_reproducible_from_the_config_and_normalised(settings):
    cfg = random_scenario("single_integrator", 3, settings)
    spec = cfg["terrain"]
    assert spec["kind"] == "gridded_hills" and spec["grid_shape"] == [60, 60]
    b = gridded_hills(spec, (0, 10, 0, 10))
    g1, g2 = np.meshgrid(*grid_axes((60, 60), (0, 10, 0, 10)), indexing="ij")
    nodes = np.column_stack([g1.ravel(), g2.ravel()])
    values = b(nodes)
    assert values.min() == pytest.approx(0.0) and values.max() == pytest.approx(1.0)
    # slow reference: the hills' elevation at the nodes, normalised by hand
    e = GaussianHills.from_config(spec, (0, 10, 0, 10)).elevation(nodes)
    assert np.allclose(values, (e - e.min()) / (e.max() - e.min()))
    # between nodes: bilinear
    mid = 0.5 * (nodes[0] + nodes[60])  # nodes (0, 0) and (1, 0)
    assert b(mid[None])[0] == pytest.approx(0.5 * (values[0] + values[60]))
    # the scenario's map (through the registered kind) is that map, zero on the target
    sc = Scenario.from_config(cfg)
    far = nodes[sc.target.signed_distance(nodes) > spec["zero_on_target_blend"]]
    assert np.allclose(sc.traversability(far), b(far))
    assert np.all(sc.traversability(sc.target.centre[None]) == 0)


def test_backends_change_only_operators_and_their_program_keys(settings):
    up = random_scenario("single_integrator", 4, settings, "upwind")
    an = random_scenario("single_integrator", 4, settings, "ansdmd")
    for key in ("seed", "dynamics", "domain", "basis", "data", "sets", "terrain"):
        assert up[key] == an[key]
    # the simulation differs only by the backend's per-vehicle keys (the planning core's:
    # the chain's value feedback)
    per_vehicle = settings["backends"]["upwind"]["vehicles"]["single_integrator"]
    assert per_vehicle["planning_core"] is True
    core = pipeline_defaults("single_integrator")
    assert {k: v for k, v in up["simulation"].items() if k not in core["simulation"]} == {
        k: v for k, v in an["simulation"].items() if k not in core["simulation"]
    }
    assert up["simulation"]["feedback"] == "value" and an["simulation"]["feedback"] == "ratio"
    assert up["operators"]["method"] == "upwind" and an["operators"]["method"] == "ansdmd"
    assert "initial_fit" not in up["program"] and an["program"]["initial_fit"] == "nonnegative"
    shared = set(settings["vehicles"]["single_integrator"]["program"]) - {
        "obstacle_margin_spacings",
        "sink_margin_spacings",
        *per_vehicle["program"],
        *core["program"],
    }
    assert all(up["program"][k] == an["program"][k] for k in shared)
    assert up["program"]["solver_options"] == {"via": "policy_iteration"}


def test_planning_core_gives_the_car_the_core_s_reversing_car(settings):
    """suite.backends.upwind.vehicles.dubins.planning_core: the upwind scenario's program
    and feedback are those of pfnav plan --vehicle dubins --reverse; without the key, and
    with the paper's operator, the vehicle's own sections stand (Clarabel, ratio law)."""
    up = random_scenario("dubins", 3, settings, "upwind")
    core = pipeline_defaults("dubins")
    assert {k: up["program"][k] for k in core["program"]} == core["program"]
    assert up["simulation"]["feedback"] == "value"
    own = settings["vehicles"]["dubins"]
    an = random_scenario("dubins", 3, settings, "ansdmd")
    off = copy.deepcopy(settings)
    del off["backends"]["upwind"]["vehicles"]["dubins"]
    plain = random_scenario("dubins", 3, off, "upwind")
    for cfg in (an, plain):
        assert cfg["program"]["solver_options"] == own["program"]["solver_options"]
        assert cfg["simulation"]["feedback"] == own["simulation"]["feedback"] == "ratio"
        assert "gamma_over_min" not in cfg["program"]
    assert plain["sets"] == up["sets"] and plain["seed"] == up["seed"]


def test_seed_sets_and_bad_input(settings):
    assert scenario_seeds(settings, "suite", "single_integrator") == list(range(50))
    assert len(scenario_seeds(settings, "suite", "dubins")) == 20
    assert len(scenario_seeds(settings, "suite_quick", "dubins")) == 10
    heldout = scenario_seeds(settings, "suite_heldout", "single_integrator")
    assert min(heldout) >= 1000  # disjoint from the dev seeds
    with pytest.raises(InputError, match="seed set"):
        scenario_seeds(settings, "nope", "dubins")
    with pytest.raises(InputError, match="vehicle"):
        random_scenario("tank", 0, settings)
    with pytest.raises(InputError, match="backend"):
        random_scenario("dubins", 0, settings, "magic")
    with pytest.raises(InputError, match="seed"):
        random_scenario("dubins", -1, settings)
    impossible = {**settings, "world": {**settings["world"], "min_separation": 20.0}}
    with pytest.raises(InputError, match="max_draws"):
        random_scenario(
            "single_integrator", 0, {**impossible, "world": {**impossible["world"], "max_draws": 5}}
        )
    with pytest.raises(InputError, match="grid_shape"):
        gridded_hills({"hills": [], "grid_shape": [60]}, (0, 10, 0, 10))
