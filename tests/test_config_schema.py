"""The config schema rejects bad configs before any job, naming the key path."""

from pathlib import Path

import pytest
import yaml

from pfnav.config_schema import SCHEMA_DIR, SCHEMA_FILE, config_errors, validate_config
from pfnav.errors import InputError
from pfnav.scenario import load_config, merge

ROOT = Path(__file__).resolve().parent.parent


@pytest.fixture(scope="module")
def cfg():
    return load_config()


def test_committed_config_is_valid(cfg):
    assert config_errors(cfg) == []
    assert validate_config(cfg) is cfg


def test_small_test_configs_are_valid(cfg):
    over = yaml.safe_load((ROOT / "tests" / "notebook_overrides.yaml").read_text())
    assert config_errors(merge(cfg, over)) == []


@pytest.mark.parametrize(
    ("override", "message"),
    [
        # unknown keys, at every depth
        ({"nope": {}}, r"config key nope: unknown key; expected one of \['astar'"),
        (
            {"single_integrator": {"data": {"n_sample": 5}}},
            r"config key single_integrator\.data\.n_sample: unknown key; expected one of "
            r"\['dt', 'n_samples', 'noise', 'sampling'\]",
        ),
        ({"astar": {"comparisons": {}}}, r"config key astar\.comparisons: unknown key"),
        ({"dubins": {"program": {"gama": 0.7}}}, r"config key dubins\.program\.gama: unknown key"),
        (
            {"terrains": {"dem": {"paper": {"nrbf": 3}}}},
            r"config key terrains\.dem\.paper\.nrbf: unknown key",
        ),
        # wrong types
        (
            {"single_integrator": {"data": {"n_samples": "many"}}},
            r"config key single_integrator\.data\.n_samples: got 'many'; expected a value of "
            r"type integer",
        ),
        (
            {"single_integrator": {"program": {"gamma": "0.6"}}},
            r"single_integrator\.program\.gamma: got '0\.6'; expected .*type number",
        ),
        (
            {"dubins": {"sets": {"target": {"centre": [0.0], "radius": 1.0}}}},
            r"config key dubins\.sets\.target\.centre: got \[0\.0\]; expected a list of at least 2",
        ),
        (
            {"single_integrator": {"operators": {"method": "dmd"}}},
            r"single_integrator\.operators\.method: got 'dmd'; expected one of \['edmd', 'ansdmd'",
        ),
        # out of range
        (
            {"single_integrator": {"data": {"dt": 0.0}}},
            r"config key single_integrator\.data\.dt: got 0\.0; expected a number > 0",
        ),
        (
            {"dubins_curvature": {"program": {"leak_budget": 1.5}}},
            r"dubins_curvature\.program\.leak_budget: got 1\.5; expected a number <= 1",
        ),
        (
            {"astar": {"simulation": {"seed": -1}}},
            r"config key astar\.simulation\.seed: got -1; expected a number >= 0",
        ),
        (
            {"terrains": {"c_shaped": {"paper": {"gamma": "automatic"}}}},
            r"terrains\.c_shaped\.paper\.gamma: got 'automatic'; expected 'auto' or",
        ),
        (
            {"nsdmd_timing": {"repeats": 0}},
            r"config key nsdmd_timing\.repeats: got 0; expected a number >= 1",
        ),
        # cross-key checks
        (
            {"single_integrator": {"domain": {"lower": [3.0, -3.0]}}},
            r"config key single_integrator\.domain: lower \[3\.0, -3\.0\] is not below upper",
        ),
        (
            {"nsdmd_timing": {"example1": {"experiment": "example_one"}}},
            r"nsdmd_timing\.example1\.experiment: got 'example_one'; expected one of",
        ),
        (
            {"astar": {"comparison": {"start_names": ["A"]}}},
            r"astar\.comparison\.start_names: has 1 names; expected 2",
        ),
    ],
)
def test_bad_config_is_rejected_naming_the_key(cfg, override, message):
    with pytest.raises(InputError, match=message):
        validate_config(merge(cfg, override))


def test_missing_required_key_is_named(cfg):
    bad = merge(cfg, {})
    del bad["dubins"]["simulation"]["t_max"]
    with pytest.raises(InputError, match=r"config key dubins\.simulation\.t_max: missing"):
        validate_config(bad)


def test_every_problem_is_listed_at_once(cfg):
    bad = merge(cfg, {"single_integrator": {"data": {"dt": -1.0, "n_samples": 0, "x": 1}}})
    errors = config_errors(bad)
    assert len(errors) == 3
    assert all(e.startswith("config key single_integrator.data.") for e in errors)


def test_scene_from_needs_an_equal_scene(cfg):
    bad = merge(cfg, {"dubins_curvature": {"scene_from": "dubins", "data": {"n_samples": 5}}})
    with pytest.raises(InputError, match=r"dubins_curvature\.data: differs from dubins\.data"):
        validate_config(bad)
    with pytest.raises(InputError, match=r"dubins\.scene_from: got 'dubins'; expected another"):
        validate_config(merge(cfg, {"dubins": {"scene_from": "dubins"}}))


def test_schema_enums_match_the_code_registries():
    """The schema's lists of names are the code's registries (no silent drift)."""
    from pfnav.dynamics import DYNAMICS
    from pfnav.feedback import FORMS
    from pfnav.markov import METHOD, STENCILS
    from pfnav.operators import METHODS
    from pfnav.scenario import TERRAINS
    from pfnav.terrain_io import KINDS, ORIENTATIONS

    exp = yaml.safe_load((SCHEMA_DIR / "experiment.schema.yaml").read_text())["properties"]
    ter = yaml.safe_load((SCHEMA_DIR / "terrains.schema.yaml").read_text())["$defs"]["scenario"]
    assert set(exp["dynamics"]["properties"]["kind"]["enum"]) == set(DYNAMICS)
    assert set(exp["operators"]["properties"]["method"]["enum"]) == {*METHODS, METHOD}
    assert set(exp["operators"]["properties"]["stencil"]["enum"]) == set(STENCILS)
    assert set(exp["simulation"]["properties"]["feedback"]["enum"]) == set(FORMS)
    assert set(exp["terrain"]["properties"]["kind"]["enum"]) == set(TERRAINS)
    assert set(ter["properties"]["orientation"]["enum"]) == set(ORIENTATIONS)
    assert set(ter["properties"]["kind"]["enum"]) == set(KINDS)


def test_every_top_level_section_has_a_schema(cfg):
    top = yaml.safe_load(SCHEMA_FILE.read_text())
    assert set(cfg) == set(top["properties"])
    for ref in top["properties"].values():
        assert (SCHEMA_DIR / ref["$ref"]).exists()
