"""Validation of the config against its schema ``config.schema.yaml`` (package data of
:mod:`pfnav.defaults`; ``config/config.yaml`` and ``workflow/schemas/`` in a checkout).

The Snakefile calls :func:`validate_config` (and ``snakemake.utils.validate`` on the same
schema) before it builds any job, so that an unknown key, a wrong type or a value out of
range stops the run with a message naming the key's path and what was expected, e.g.::

    config key single_integrator.data.n_sample: unknown key; expected one of
    ['dt', 'n_samples', 'sampling']

Beyond the schema (types, ranges, closed key sets) a few checks relate keys to each other
(:data:`CROSS_CHECKS`, registered with :func:`cross_check`).
"""

from __future__ import annotations

import functools
from collections.abc import Callable, Iterable
from pathlib import Path

import jsonschema
import yaml
from referencing import Registry, Resource

from pfnav.defaults import package_file
from pfnav.errors import InputError
from pfnav.workflow.names import DUBINS_RUNS, dubins_binding_config, stage_config

#: the schema files, shipped with the package (the checkout's ``workflow/schemas``)
SCHEMA_DIR = package_file("schemas")
SCHEMA_FILE = SCHEMA_DIR / "config.schema.yaml"

#: checks that relate keys of the config to each other: each yields ``(path, message)``
CROSS_CHECKS: list[Callable[[dict], Iterable[tuple[str, str]]]] = []


def cross_check(fn):
    """Register ``fn(cfg) -> iterable of (key path, message)`` as a cross-key check."""
    CROSS_CHECKS.append(fn)
    return fn


@functools.cache
def _load(path: Path) -> dict:
    return yaml.safe_load(path.read_text())


def _missing(uri: str):
    raise InputError(f"schema {uri!r} is not a *.schema.yaml file of {SCHEMA_DIR}")


@functools.cache
def validator(schema_file: Path = SCHEMA_FILE) -> jsonschema.Draft202012Validator:
    """A validator of the schema in ``schema_file``; its relative ``$ref`` resolve to the
    ``*.schema.yaml`` files of its folder (all read once)."""
    resources = []
    for path in sorted(schema_file.parent.glob("*.schema.yaml")):
        contents = {**_load(path), "$id": path.resolve().as_uri()}
        resources.append((contents["$id"], Resource.from_contents(contents)))
    registry = Registry(retrieve=_missing).with_resources(resources)
    schema = {**_load(schema_file), "$id": schema_file.resolve().as_uri()}
    return jsonschema.Draft202012Validator(schema, registry=registry)


def key_path(parts) -> str:
    """``['a', 'b', 0, 'c']`` -> ``'a.b[0].c'``."""
    out = ""
    for p in parts:
        out += f"[{p}]" if isinstance(p, int) else (f".{p}" if out else str(p))
    return out or "<top level>"


def _unexpected_keys(error) -> list[str]:
    allowed = set(error.schema.get("properties", {}))
    return sorted(k for k in error.instance if k not in allowed)


def _expected(error) -> str:
    """What the schema at ``error`` accepts, in words."""
    s = error.schema
    kind = error.validator
    if kind == "type":
        return f"a value of type {s['type']}"
    if kind == "enum":
        return f"one of {s['enum']}"
    if kind == "const":
        return f"{s['const']!r}"
    if kind in ("minimum", "exclusiveMinimum", "maximum", "exclusiveMaximum"):
        sign = {"minimum": ">=", "exclusiveMinimum": ">", "maximum": "<=", "exclusiveMaximum": "<"}
        return f"a number {sign[kind]} {s[kind]}"
    if kind in ("minItems", "maxItems"):
        word = "at least" if kind == "minItems" else "at most"
        return f"a list of {word} {s[kind]} items"
    if kind in ("oneOf", "anyOf"):
        return " or ".join(sorted({_expected(sub) for sub in error.context})) or "another value"
    if kind == "required":
        return f"the keys {s['required']}"
    return error.message


def describe(error) -> str:
    """One line: the key path and what was expected."""
    path = list(error.absolute_path)
    if error.validator in ("additionalProperties", "unevaluatedProperties"):
        keys = _unexpected_keys(error)
        allowed = sorted(error.schema.get("properties", {}))
        if error.validator == "unevaluatedProperties":
            allowed = sorted(set(allowed) | _properties_of_refs(error))
            keys = [k for k in keys if k not in allowed]
        return "; ".join(
            f"config key {key_path([*path, k])}: unknown key; expected one of {allowed}"
            for k in keys
        )
    if error.validator == "required":
        missing = [k for k in error.schema["required"] if k not in error.instance]
        return "; ".join(
            f"config key {key_path([*path, k])}: missing; this section requires it" for k in missing
        )
    if error.validator == "propertyNames":
        return f"config key {key_path(path)}: a name {error.message}"
    return f"config key {key_path(path)}: got {error.instance!r}; expected {_expected(error)}"


def _properties_of_refs(error) -> set[str]:
    """Keys declared by the schemas an ``unevaluatedProperties`` schema ``$ref``s."""
    ref = error.schema.get("$ref")
    if ref is None:
        return set()
    return set(_load(SCHEMA_DIR / ref.split("#")[0]).get("properties", {}))


def config_errors(cfg: dict, schema_file: Path = SCHEMA_FILE) -> list[str]:
    """Every problem of ``cfg`` (schema, then cross-key checks), one line each, sorted by
    key path; empty when the config is valid."""
    lines = []
    for err in validator(schema_file).iter_errors(cfg):
        lines.append((key_path(err.absolute_path), describe(err)))
    if not lines:  # cross checks assume the types the schema guarantees
        for check in CROSS_CHECKS:
            lines.extend((p, f"config key {p}: {m}") for p, m in check(cfg))
    return [m for _, m in sorted(lines)]


def validate_config(cfg: dict, schema_file: Path = SCHEMA_FILE) -> dict:
    """Raise :class:`~pfnav.errors.InputError` listing every problem of ``cfg``; return
    ``cfg`` unchanged when it is valid."""
    if not isinstance(cfg, dict):
        raise InputError(f"config is a {type(cfg).__name__}; expected a mapping of sections")
    errors = config_errors(cfg, schema_file)
    if errors:
        raise InputError(
            f"{len(errors)} problem(s) in the config ({schema_file.name}):\n  "
            + "\n  ".join(errors)
        )
    return cfg


# -- cross-key checks ------------------------------------------------------------------------
def _pipeline_experiments(cfg: dict) -> dict:
    return {k: v for k, v in cfg.items() if isinstance(v, dict) and "program" in v}


@cross_check
def domain_bounds(cfg: dict):
    """``domain.lower < domain.upper`` coordinate-wise, with as many coordinates."""
    for name, sec in cfg.items():
        dom = sec.get("domain") if isinstance(sec, dict) else None
        if not dom:
            continue
        lo, hi = dom["lower"], dom["upper"]
        if len(lo) != len(hi):
            yield (
                f"{name}.domain",
                f"lower has {len(lo)} and upper {len(hi)} coordinates; expected as many",
            )
        elif any(a >= b for a, b in zip(lo, hi, strict=True)):
            yield f"{name}.domain", f"lower {lo} is not below upper {hi}; expected lower < upper"


@cross_check
def scene_from(cfg: dict):
    """An experiment that reuses another's snapshots and operators has the same scene."""
    for name, sec in _pipeline_experiments(cfg).items():
        src = sec.get("scene_from")
        if src is None:
            continue
        if src not in _pipeline_experiments(cfg) or src == name:
            yield f"{name}.scene_from", f"got {src!r}; expected another pipeline experiment"
            continue
        if cfg[src].get("scene_from") is not None:
            yield f"{name}.scene_from", f"{src!r} reuses a scene itself; expected an owner"
        mine, theirs = stage_config(sec, "operators"), stage_config(cfg[src], "operators")
        for key in sorted(set(mine) | set(theirs)):
            if mine.get(key) != theirs.get(key):
                yield f"{name}.{key}", f"differs from {src}.{key}; scene_from needs it equal"


@cross_check
def nsdmd_example1_experiment(cfg: dict):
    sec = cfg.get("nsdmd_timing")
    if sec is None:
        return
    exp = sec["example1"]["experiment"]
    if exp not in _pipeline_experiments(cfg):
        yield (
            "nsdmd_timing.example1.experiment",
            f"got {exp!r}; expected one of {sorted(_pipeline_experiments(cfg))}",
        )
    n = len(sec["table"]["shapes"])
    for key in ("paper_nsdmd_seconds", "paper_ansdmd_seconds"):
        if key in sec["table"] and len(sec["table"][key]) != n:
            yield (
                f"nsdmd_timing.table.{key}",
                f"has {len(sec['table'][key])} values; expected {n} (one per shape)",
            )


@cross_check
def astar_start_names(cfg: dict):
    sec = cfg.get("astar")
    if sec is None:
        return
    names, starts = sec["comparison"]["start_names"], sec["sets"]["initial"]
    if len(names) != len(starts):
        yield (
            "astar.comparison.start_names",
            f"has {len(names)} names; expected {len(starts)} (one per sets.initial)",
        )


@cross_check
def suite_backend_names(cfg: dict):
    """The suite's backend names and seed-set names refer to its own sections."""
    sec = cfg.get("suite")
    if sec is None:
        return
    backends = sorted(sec["backends"])
    if sec["default_backend"] not in sec["backends"]:
        yield (
            "suite.default_backend",
            f"got {sec['default_backend']!r}; expected one of suite.backends {backends}",
        )
    for seed_set, names in sec["seed_set_backends"].items():
        if seed_set not in sec["seed_sets"]:
            yield (
                f"suite.seed_set_backends.{seed_set}",
                f"unknown seed set; expected one of suite.seed_sets {sorted(sec['seed_sets'])}",
            )
        for i, name in enumerate(names):
            if name not in sec["backends"]:
                yield (
                    f"suite.seed_set_backends.{seed_set}[{i}]",
                    f"got {name!r}; expected one of suite.backends {backends}",
                )


@cross_check
def suite_cli_names(cfg: dict):
    """``suite_cli`` names seed sets and vehicles of the ``suite`` section."""
    sec = cfg.get("suite_cli")
    if sec is None:
        return
    suite = cfg.get("suite") or {"seed_sets": {}, "vehicles": {}}
    for i, name in enumerate(sec["seed_sets"]):
        if name not in suite["seed_sets"]:
            yield (
                f"suite_cli.seed_sets[{i}]",
                f"got {name!r}; expected one of suite.seed_sets {sorted(suite['seed_sets'])}",
            )
            continue
        for vehicle in sec["vehicles"]:
            if vehicle not in suite["seed_sets"][name]:
                yield (
                    f"suite_cli.seed_sets[{i}]",
                    f"suite.seed_sets.{name} has no seeds for {vehicle!r}; expected "
                    f"[first, count] for every vehicle of suite_cli.vehicles",
                )
    for i, vehicle in enumerate(sec["vehicles"]):
        if vehicle not in suite["vehicles"]:
            yield (
                f"suite_cli.vehicles[{i}]",
                f"got {vehicle!r}; expected one of suite.vehicles {sorted(suite['vehicles'])}",
            )


@cross_check
def experiment_names(cfg: dict):
    """Sections that list pipeline experiments name existing ones."""
    known = sorted(_pipeline_experiments(cfg))
    lists = []
    if "backend_comparison" in cfg:
        lists += [
            (f"backend_comparison.experiments[{i}]", name)
            for i, name in enumerate(cfg["backend_comparison"]["experiments"])
        ]
    if "noise" in cfg:
        lists += [(f"noise.examples.{name}", name) for name in cfg["noise"]["examples"]]
    if "dubins_planners" in cfg:
        lists += [(f"dubins_planners.runs.{name}", name) for name in cfg["dubins_planners"]["runs"]]
    for path, name in lists:
        if name not in known:
            yield path, f"got {name!r}; expected a pipeline experiment, one of {known}"


@cross_check
def backend_full_only(cfg: dict):
    """``backend_comparison.full_only`` names pairs of the comparison."""
    sec = cfg.get("backend_comparison")
    if sec is None:
        return
    for name, backends in sec.get("full_only", {}).items():
        if name not in sec["experiments"]:
            yield (
                f"backend_comparison.full_only.{name}",
                f"got {name!r}; expected one of backend_comparison.experiments "
                f"{sec['experiments']}",
            )
        for i, b in enumerate(backends):
            if b not in sec["backends"]:
                yield (
                    f"backend_comparison.full_only.{name}[{i}]",
                    f"got {b!r}; expected one of backend_comparison.backends "
                    f"{sorted(sec['backends'])}",
                )


@cross_check
def dubins_planners_figure_budget(cfg: dict):
    sec = cfg.get("dubins_planners")
    if sec is None:
        return
    if sec["figure"]["budget"] not in sec["budgets"]:
        yield (
            "dubins_planners.figure.budget",
            f"got {sec['figure']['budget']!r}; expected one of dubins_planners.budgets "
            f"{sec['budgets']}",
        )


@cross_check
def dubins_binding_table_shape(cfg: dict):
    """The binding rows' basis shape is one of the convergence figure's (no extra run)."""
    sec = cfg.get("dubins_planners", {}).get("binding")
    if sec is None:
        return
    experiment = validator(SCHEMA_DIR / "experiment.schema.yaml")
    for run in sec["runs"]:
        if run not in cfg:
            yield f"dubins_planners.binding.runs.{run}", f"got {run!r}; no such experiment"
    for run in DUBINS_RUNS:
        if run not in cfg:
            continue
        merged = dubins_binding_config(cfg, run, sec["table_shape"])
        for err in experiment.iter_errors(merged):
            yield "dubins_planners.binding", f"merged into {run}'s config: {describe(err)}"
    shapes = [list(s) for s in sec["convergence_shapes"]]
    if list(sec["table_shape"]) not in shapes:
        yield (
            "dubins_planners.binding.table_shape",
            f"got {sec['table_shape']!r}; expected one of "
            f"dubins_planners.binding.convergence_shapes {shapes}",
        )


@cross_check
def diffusion_accuracy_experiment(cfg: dict):
    """``diffusion_accuracy.experiment`` names a drive-log experiment (``data.n_transitions``)."""
    sec = cfg.get("diffusion_accuracy")
    if sec is None:
        return
    logs = sorted(
        k for k, v in cfg.items() if isinstance(v, dict) and "n_transitions" in v.get("data", {})
    )
    if sec["experiment"] not in logs:
        yield (
            "diffusion_accuracy.experiment",
            f"got {sec['experiment']!r}; expected a drive-log experiment, one of {logs}",
        )
