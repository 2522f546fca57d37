"""What the workflow reads while Snakemake parses it: run lists, artefact names, seed lists
and the config keys each pipeline stage reads.

Every workflow job reparses the Snakefile in its own process, so this module imports only
the standard library and :mod:`pfnav.errors` (with the package's own ``pfnav.control.simulate``:
numpy and pandas); the solver, plotting and planner stacks are imported only by the job that
runs them (seconds a process). The experiment modules take these names from here, so each
is written once.
"""

from __future__ import annotations

import copy
import math
from collections.abc import Mapping
from itertools import accumulate

from pfnav.errors import InputError

#: the generic pipeline's stages, in order (pfnav.workflow.pipeline)
STAGES = ("snapshots", "operators", "solution", "simulation")

#: config keys each stage reads (cumulative): the workflow reruns a stage only when these change
STAGE_KEYS = dict(
    zip(
        STAGES,
        accumulate(
            [
                ("seed", "dynamics", "domain", "data"),
                ("basis", "operators"),
                ("sets", "terrain", "program"),
                ("simulation",),
            ]
        ),
        strict=True,
    )
)

#: Example 2's runs (the paper's Dubins car without and with the curvature limit)
DUBINS_RUNS = ("dubins", "dubins_curvature")


def stage_config(cfg: dict, stage: str) -> dict:
    """The part of an experiment's config that ``stage`` depends on."""
    return {k: cfg[k] for k in STAGE_KEYS[stage] if k in cfg}


def scale_case_name(map_name: str, backend: str, side: int) -> str:
    """Name of one case of the scale sweep (a side x side grid of centres)."""
    return f"{map_name}_{backend}_{int(side)}"


def scale_refined_name(map_name: str, backend: str, coarse: int, fine: int) -> str:
    """Name of one refined case of the scale sweep (coarse side -> fine side)."""
    return f"{map_name}_{backend}_{int(coarse)}_{int(fine)}"


def dubins_planner_job_name(run: str, planner: str, budget: float) -> str:
    """Artefact path stem of one OMPL planner job on one Dubins run."""
    return f"results/dubins_planners/{run}/{planner}_{budget:g}s"


def dubins_binding_case_dir(shape) -> str:
    """Folder of one binding-budget case of Example 2 (:mod:`pfnav.experiments.dubins_binding`)
    at basis ``shape`` (x, y, heading centres)."""
    return "results/dubins_binding/" + "x".join(str(int(n)) for n in shape)


def dubins_binding_config(config: Mapping, run: str, shape) -> dict:
    """``config[run]`` solved as ``pfnav plan`` solves its car: the planning core's program
    keys and feedback (:func:`pfnav.planning.methods.pipeline_defaults`: the reversing car,
    or with the run's ``program.curvature`` the forward-only one), then the keys of
    ``config["dubins_planners"]["binding"]`` (its ``program`` and ``simulation``, then
    ``runs.<run>``'s), the basis ``shape`` (x, y, heading centres) and ``samples_per_rbf``
    snapshots per centre."""
    from pfnav.planning.methods import pipeline_defaults  # the planning core, not the names'

    if run not in DUBINS_RUNS:
        raise InputError(f"run {run!r}; expected one of {list(DUBINS_RUNS)}")
    binding = config["dubins_planners"]["binding"]
    cfg = copy.deepcopy(dict(config[run]))
    core = pipeline_defaults(cfg["dynamics"]["kind"], cfg["program"].get("curvature"))
    for part in (core, binding, binding.get("runs", {}).get(run, {})):
        for section in ("program", "simulation"):
            cfg[section] = {**cfg[section], **copy.deepcopy(part.get(section, {}))}
    shape = [int(n) for n in shape]
    cfg["basis"] = {**cfg["basis"], "shape": shape}
    n = math.prod(shape)
    cfg["data"] = {**cfg["data"], "n_samples": int(round(float(binding["samples_per_rbf"]) * n))}
    return cfg


#: what each run of a binding case keeps of its pipeline artefacts (in ``<case>/<run>/``,
#: beside the case's ``case.json``; none for a run the program refused)
DUBINS_BINDING_KEPT = ("summary.json", "solution.json", "metrics.csv", "trajectories.npz")


def dubins_planner_jobs(config: Mapping) -> list[tuple[str, str, float]]:
    """Every (run, planner, budget) of the config's ``dubins_planners`` section."""
    dp = config["dubins_planners"]
    return [(r, p, float(b)) for r in DUBINS_RUNS for p in dp["planners"] for b in dp["budgets"]]


def scenario_seeds(settings: dict, seed_set: str, vehicle: str) -> list[int]:
    """Seeds of ``settings["seed_sets"][seed_set][vehicle]`` (``[first, count]``)."""
    sets = settings["seed_sets"]
    if seed_set not in sets or vehicle not in sets[seed_set]:
        raise InputError(
            f"seed set {seed_set!r} for {vehicle!r}; expected one of {sorted(sets)} with a "
            f"[first, count] entry per vehicle"
        )
    first, count = (int(n) for n in sets[seed_set][vehicle])
    return list(range(first, first + count))
