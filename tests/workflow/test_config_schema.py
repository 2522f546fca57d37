"""The config schema rejects bad configs before any job, naming the key path."""

from pathlib import Path

import pytest
import yaml

from pfnav.errors import InputError
from pfnav.workflow.config_schema import SCHEMA_DIR, SCHEMA_FILE, config_errors, validate_config
from pfnav.workflow.scenario import load_config, merge

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def cfg():
    return load_config()


def test_the_checkouts_config_and_schemas_are_links_to_the_package_data():
    """One copy of each file: pfnav.defaults (package data, what an installed pfnav reads);
    config/config.yaml (the Snakefile's configfile) and workflow/schemas link to it."""
    from pfnav.defaults import package_file
    from pfnav.workflow.scenario import DEFAULT_CONFIG

    assert DEFAULT_CONFIG == package_file("config.yaml") and SCHEMA_DIR == package_file("schemas")
    assert (ROOT / "config" / "config.yaml").is_symlink()
    assert (ROOT / "config" / "config.yaml").resolve() == DEFAULT_CONFIG.resolve()
    assert (ROOT / "workflow" / "schemas").is_symlink()
    assert (ROOT / "workflow" / "schemas").resolve() == SCHEMA_DIR.resolve()
    with pytest.raises(InputError, match="package data .*missing; reinstall pfnav"):
        package_file("no_such_file.yaml")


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
    from pfnav.control.feedback import FEEDBACKS
    from pfnav.learning.markov import METHOD, STENCILS
    from pfnav.learning.operators import METHODS
    from pfnav.maps.grids import KINDS, ORIENTATIONS
    from pfnav.workflow.scenario import TERRAINS
    from pfnav.world.dynamics import DYNAMICS

    exp = yaml.safe_load((SCHEMA_DIR / "experiment.schema.yaml").read_text())["properties"]
    ter = yaml.safe_load((SCHEMA_DIR / "terrains.schema.yaml").read_text())["$defs"]["scenario"]
    assert set(exp["dynamics"]["properties"]["kind"]["enum"]) == set(DYNAMICS)
    assert set(exp["operators"]["properties"]["method"]["enum"]) == {*METHODS, METHOD}
    assert set(exp["operators"]["properties"]["stencil"]["enum"]) == set(STENCILS)
    assert set(exp["simulation"]["properties"]["feedback"]["enum"]) == {*FEEDBACKS, "auto"}
    assert set(exp["terrain"]["properties"]["kind"]["enum"]) == set(TERRAINS)
    assert set(ter["properties"]["orientation"]["enum"]) == set(ORIENTATIONS)
    assert set(ter["properties"]["kind"]["enum"]) == set(KINDS)


def test_every_top_level_section_has_a_schema(cfg):
    top = yaml.safe_load(SCHEMA_FILE.read_text())
    assert set(cfg) == set(top["properties"])
    for ref in top["properties"].values():
        assert (SCHEMA_DIR / ref["$ref"]).exists()


# Nested keys of the newer sections (suite, noise, dubins_logged, dubins_planners,
# backend_comparison, resources): an unknown key, a wrong type and a value out of range at
# depth each stop the run naming the full key path.
NESTED_BAD = {
    "suite": [
        (
            {"suite": {"world": {"terrain": {"n_hill": [4, 8]}}}},
            r"config key suite\.world\.terrain\.n_hill: unknown key; expected one of "
            r"\['centre_margin', 'grid_shape', 'height', 'n_hills', 'width', ",
        ),
        (
            {"suite": {"vehicles": {"dubins": {"simulation": {"t_max": "long"}}}}},
            r"config key suite\.vehicles\.dubins\.simulation\.t_max: got 'long'; expected a "
            r"value of type number",
        ),
        (
            {"suite": {"world": {"obstacles": {"radius": [0.4, -0.9]}}}},
            r"config key suite\.world\.obstacles\.radius\[1\]: got -0\.9; expected a number > 0",
        ),
        (
            {"suite": {"seed_sets": {"suite_quick": {"dubins": [0, 0]}}}},
            r"config key suite\.seed_sets\.suite_quick\.dubins\[1\]: got 0; expected a number >= 1",
        ),
        (
            {"suite": {"backends": {"upwind": {"operators": {"stencil": "cross"}}}}},
            r"config key suite\.backends\.upwind\.operators\.stencil: got 'cross'; expected one "
            r"of \['axis', 'diagonal'\]",
        ),
        (
            {"suite": {"vehicles": {"single_integrator": {"program": {"obstacle_margin": 0.1}}}}},
            r"suite\.vehicles\.single_integrator\.program\.obstacle_margin: unknown key",
        ),
        (
            {"suite": {"soundness": {"cells": 2}}},
            r"config key suite\.soundness\.cells: got 2; expected",
        ),
        (
            {"suite": {"default_backend": "edmd"}},
            r"config key suite\.default_backend: got 'edmd'; expected one of suite\.backends "
            r"\['ansdmd', 'upwind'\]",
        ),
        (
            {"suite": {"seed_set_backends": {"suite_quick": ["upwind", "nsdmd"]}}},
            r"config key suite\.seed_set_backends\.suite_quick\[1\]: got 'nsdmd'",
        ),
    ],
    "noise": [
        (
            {"noise": {"examples": {"dubins": {"follower": {"look_ahead": 0.7}}}}},
            r"config key noise\.examples\.dubins\.follower\.look_ahead: unknown key; expected "
            r"one of \['lookahead', 'min_speed_fraction', 'speed', 'turn_bound'\]",
        ),
        (
            {"noise": {"planner": {"grid_spacing": "0.05"}}},
            r"config key noise\.planner\.grid_spacing: got '0\.05'; expected a value of type "
            r"number",
        ),
        (
            {"noise": {"levels": [0.0, -0.1]}},
            r"config key noise\.levels\[1\]: got -0\.1; expected a number >= 0",
        ),
        (
            {"noise": {"examples": {"dubins": {"follower": {"min_speed_fraction": 1.5}}}}},
            r"noise\.examples\.dubins\.follower\.min_speed_fraction: got 1\.5; expected a number "
            r"<= 1",
        ),
        (
            {
                "noise": {
                    "examples": {
                        "example9": {
                            "n_trajectories": 1,
                            "t_max": 1.0,
                            "follower": {"lookahead": 1.0, "speed": 1.0},
                            "noise_aware": {
                                "operators": {"method": "upwind"},
                                "program": {},
                                "feedback": "policy",
                            },
                        }
                    }
                }
            },
            r"config key noise\.examples\.example9: got 'example9'; expected a pipeline experiment",
        ),
        (
            {"noise": {"collision_probability": 1.5}},
            r"config key noise\.collision_probability: got 1\.5; expected a number <= 1",
        ),
        (
            {"noise": {"examples": {"dubins": {"noise_aware": {"program": {"noise_level": 1}}}}}},
            r"config key noise\.examples\.dubins\.noise_aware\.program\.noise_level: unknown key",
        ),
    ],
    "dubins_logged": [
        (
            {"dubins_logged": {"data": {"n_transition": 10}}},
            r"config key dubins_logged\.data\.n_transition: unknown key; expected one of "
            r"\['control_bound', 'correlation_time', 'dt', 'n_steps', 'n_transitions', 'noise'\]",
        ),
        (
            {"dubins_logged": {"operators": {"diffusion": "no"}}},
            r"config key dubins_logged\.operators\.diffusion: got 'no'; expected a value of type "
            r"boolean",
        ),
        (
            {"dubins_logged": {"data": {"correlation_time": 0.0}}},
            r"config key dubins_logged\.data\.correlation_time: got 0\.0; expected a number > 0",
        ),
        (
            {"dubins_logged": {"program": {"collision_budget": 2.0}}},
            r"config key dubins_logged\.program\.collision_budget: got 2\.0; expected a number <= 1",
        ),
        (
            {"dubins_logged": {"operators": {"method": "ansdmd"}}},
            r"config key dubins_logged\.operators\.method: got 'ansdmd'; expected 'upwind'",
        ),
    ],
    "dubins_planners": [
        (
            {"dubins_planners": {"ompl": {"check_stp": 0.05}}},
            r"config key dubins_planners\.ompl\.check_stp: unknown key; expected one of "
            r"\['check_step', 'cost_grid_spacing', 'cost_step', 'log_level', 'n_goal_samples', ",
        ),
        (
            {"dubins_planners": {"runs": {"dubins": {"turning_radius": "small"}}}},
            r"config key dubins_planners\.runs\.dubins\.turning_radius: got 'small'; expected",
        ),
        (
            {"dubins_planners": {"ompl": {"n_goal_samples": 0}}},
            r"config key dubins_planners\.ompl\.n_goal_samples: got 0; expected a number >= 1",
        ),
        (
            {"dubins_planners": {"planners": ["bitstar", "astar"]}},
            r"config key dubins_planners\.planners\[1\]: got 'astar'; expected one of",
        ),
        (
            {"dubins_planners": {"figure": {"budget": 3}}},
            r"config key dubins_planners\.figure\.budget: got 3; expected one of "
            r"dubins_planners\.budgets \[1, 5\]",
        ),
    ],
    "backend_comparison": [
        (
            {"backend_comparison": {"full_only": {"dubins": ["upwnd"], "car": []}}},
            r"config key backend_comparison\.full_only\.dubins\[0\]: got 'upwnd'; expected one "
            r"of backend_comparison\.backends",
        ),
        (
            {"backend_comparison": {"full_only": {"car": []}}},
            r"config key backend_comparison\.full_only\.car: got 'car'; expected one of "
            r"backend_comparison\.experiments",
        ),
        (
            {"backend_comparison": {"backends": {"upwind": {"operator": {}}}}},
            r"config key backend_comparison\.backends\.upwind\.operator: unknown key; expected "
            r"one of \['operators', 'program'\]",
        ),
        (
            {"backend_comparison": {"experiments": "astar"}},
            r"config key backend_comparison\.experiments: got 'astar'; expected a value of type "
            r"array",
        ),
        (
            {"backend_comparison": {"backends": {"ansdmd": {"operators": {"drop_tolerance": 1}}}}},
            r"backend_comparison\.backends\.ansdmd\.operators\.drop_tolerance: got 1; expected a "
            r"number < 1",
        ),
        (
            {"backend_comparison": {"experiments": ["astar", "example_one"]}},
            r"config key backend_comparison\.experiments\[1\]: got 'example_one'; expected a "
            r"pipeline experiment",
        ),
    ],
    "resources": [
        (
            {"resources": {"heavy": {"mem_gb": 4}}},
            r"config key resources\.heavy\.mem_gb: unknown key; expected one of "
            r"\['mem_mb', 'runtime'\]",
        ),
        (
            {"resources": {"stage": {"runtime": "1h"}}},
            r"config key resources\.stage\.runtime: got '1h'; expected a value of type integer",
        ),
        (
            {"resources": {"light": {"mem_mb": 10}}},
            r"config key resources\.light\.mem_mb: got 10; expected a number >= 100",
        ),
    ],
}


@pytest.mark.parametrize(
    ("override", "message"),
    [case for cases in NESTED_BAD.values() for case in cases],
    ids=[f"{sec}-{i}" for sec, cases in NESTED_BAD.items() for i in range(len(cases))],
)
def test_nested_keys_of_the_newer_sections_are_checked(cfg, override, message):
    with pytest.raises(InputError, match=message):
        validate_config(merge(cfg, override))


def test_every_section_closes_its_nested_objects():
    """No schema object below the top level leaves its keys open (scale is checked by its
    own tests): an object with properties has additionalProperties false, or is a map
    whose values are themselves closed."""
    open_objects = []

    def walk(node, where):
        if isinstance(node, dict):
            if node.get("type") == "object" and "properties" in node:
                if (
                    node.get("additionalProperties") is not False
                    and "unevaluatedProperties" not in node
                ):
                    open_objects.append(where)
            for k, v in node.items():
                walk(v, f"{where}/{k}")
        elif isinstance(node, list):
            for i, v in enumerate(node):
                walk(v, f"{where}[{i}]")

    for path in sorted(SCHEMA_DIR.glob("*.schema.yaml")):
        if path.name in ("scale.schema.yaml", "experiment.schema.yaml", "config.schema.yaml"):
            continue  # experiment is closed by its users (unevaluatedProperties)
        walk(yaml.safe_load(path.read_text()), path.name)
    assert open_objects == []


def test_config_readme_describes_every_top_level_section(cfg):
    """config/README.md has one table row per top-level section of the config."""
    import re

    text = (ROOT / "config" / "README.md").read_text()
    rows = re.findall(r"^\| `([a-z_]+)` \|", text, re.M)
    assert rows == list(cfg)
