"""Resolution and scale (issue 10): seconds, memory and path quality against the basis size.

One *case* is a map, a backend and a number of centres ``P = side^2``. The case runs the
whole chain, each stage measured by :mod:`pfnav.profiling` (wall-clock and CPU seconds,
peak resident memory): ``data`` (``samples_per_rbf * P`` snapshots), ``operators`` (the
upwind Markov chain, :class:`pfnav.learning.markov.UpwindMarkovEstimator`), ``assembly``,
``min_gamma`` (the program's own smallest feasible gamma, an LP, with
``program.gamma_over_min``) and ``solve`` (the program, through :func:`solve_program`
only), ``simulate`` (the closed loop from the start point and from samples of h0). The
fast-marching baseline (:func:`pfnav.baselines.fast_marching.fast_marching` on a grid of the map's
``fmm_grid_spacing``) runs before the program and is measured too, but is not part of
the total.

Gamma (``scale.program``, at most one rule): ``gamma_over_min`` f: gamma = f x the
program's own smallest feasible gamma (a tight budget that does not depend on the
baseline); ``gamma_over_fmm`` f: f x fast marching's ∫ b ds from the start (ties the
program to the baseline it is scored against); else ``gamma``. ``speed_bound``
(:func:`pfnav.program.problem.build_problem`): ``|u|_2 <= L``, so that at full speed
∫ b dt = ∫ b ds / L in every direction.

Maps (registry :data:`MAPS`, config ``scale.maps``): ``astar``, the A* comparison's b2
(config section ``astar``: its terrain, domain and target, start A); ``jacksboro``, the
terrains experiment's DEM (``terrains.dem``: matplotlib's Jacksboro DEM, b from
elevation, slope and roughness, its start and goal, km).

Per case the record holds ``predicted`` (``d2 v``, the program's E[∫ b dt] for h0),
``simulated`` (mean closed-loop ∫ b dt over samples of h0), ``int_b_ds`` (∫ b ds of the
closed loop from the start point), ``cost_ratio_fmm`` (that over fast marching's ∫ b ds,
both scored on the same fine grid by :func:`pfnav.baselines.path_metrics.score_path`), the
relaxation ratio (predicted over the soundness lower bound, :mod:`pfnav.program.soundness`) and
the diagnostic of the excess (:func:`resolution_diagnostic`).

Refinement (:mod:`pfnav.experiments.scale_refinement`): solve on ``coarse^2`` centres, then
on ``fine^2`` centres restricted to the corridor the coarse solution uses.

Artefacts: ``results/scale/{map}_{backend}_{side}.json`` per case (:func:`stage_case`); the
table and figures of the cases are :mod:`pfnav.experiments.scale_tables`.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import replace
from pathlib import Path

import numpy as np
from scipy.ndimage import uniform_filter

from pfnav.baselines.fast_marching import fast_marching
from pfnav.baselines.path_metrics import score_path
from pfnav.control.feedback import FeedbackData
from pfnav.errors import InfeasibleProblemError, InputError
from pfnav.io import write_json_atomic
from pfnav.learning.backends import estimator_from_config
from pfnav.maps.grids import terrain_of
from pfnav.profiling import StageProfile
from pfnav.program.budget import Budget, solve_budgeted
from pfnav.program.soundness import check_scenario, geodesic_distance
from pfnav.workflow.names import scale_case_name as case_name
from pfnav.workflow.pipeline import log, run_closed_loop, solve_config
from pfnav.workflow.scenario import Scenario, merge
from pfnav.world.dynamics import generate_snapshots
from pfnav.world.sets import sample_initial
from pfnav.world.terrain import GridTraversability, sample_on_grid

EXPERIMENT = "scale"
#: Stages of a case that make up its total, in order.
STAGES = ("data", "operators", "assembly", "min_gamma", "solve", "simulate")
#: Columns of figures/table_scale.csv.
COLUMNS = (
    "map",
    "backend",
    "side",
    "n_rbf",
    "n_samples",
    *(f"seconds_{s}" for s in STAGES),
    "seconds_total",
    "cpu_seconds_total",
    "peak_rss_mb",
    *(f"peak_mb_{s}" for s in STAGES),
    "solver_seconds",
    "solver_gap",
    "objective",
    "reference_seconds",
    "reference_cpu_seconds",
    "objective_vs_reference",
    "speed_bound",
    "min_gamma",
    "gamma",
    "predicted",
    "simulated",
    "lower_bound",
    "relaxation_ratio",
    "reached",
    "int_b_ds",
    "fmm_int_b_ds",
    "cost_ratio_fmm",
    "h0_cost_ratio_fmm",
    "fmm_coarse_ratio",
    "optimum_h0",
    "program_ratio",
    "b_resolution_ratio",
    "chain_ratio",
)


# -- maps: name -> builder(map_cfg, sources, side) returning (case cfg, start) ------------
MAPS: dict[str, Callable] = {}


def scale_map(name: str):
    """Register a map builder under ``name`` (decorator)."""

    def register(builder):
        MAPS[name] = builder
        return builder

    return register


def map_sources(scale_cfg: dict, config: dict, map_name: str) -> dict:
    """The part of the full ``config`` that map ``map_name``'s scene is taken from
    (``{section: config[section]}``, or only the scenario ``scale.maps[map].scenario`` of
    it): the workflow passes no more than this to a case."""
    spec = map_spec(scale_cfg, map_name)
    section = spec["section"]
    if section not in config:
        raise InputError(f"scale.maps.{map_name}.section {section!r}; expected a config section")
    if spec.get("scenario") is None:
        return {section: config[section]}
    return {section: {spec["scenario"]: config[section][spec["scenario"]]}}


def map_spec(scale_cfg: dict, map_name: str) -> dict:
    if map_name not in MAPS:
        raise InputError(f"scale map {map_name!r}; expected one of {sorted(MAPS)}")
    if map_name not in scale_cfg["maps"]:
        raise InputError(
            f"scale map {map_name!r} is not in scale.maps; expected one of {sorted(scale_cfg['maps'])}"
        )
    return scale_cfg["maps"][map_name]


def case_program(scale_cfg: dict, spec: dict) -> dict:
    """The program keys of a case: ``scale.program`` without the scale-only gamma rules,
    the map's ``quadrature_per_spacing``; the chain reads neither h0's projection nor
    unit cost weights."""
    p = {k: v for k, v in scale_cfg["program"].items() if k not in GAMMA_RULES}
    p["quadrature_per_spacing"] = int(spec["quadrature_per_spacing"])
    p["initial_fit"] = None  # the chain's source is h0's mass per cell
    p["unit_cost_weights"] = False
    return p


def chain_settings(scale_cfg: dict, side: int) -> dict:
    """The case's basis, data, seed and operators (the upwind chain) keys."""
    return {
        "basis": {"shape": [side, side]},
        "data": {"n_samples": int(scale_cfg["samples_per_rbf"]) * side * side},
        "seed": int(scale_cfg["seed"]),
        "operators": {
            "method": "upwind",
            "bandwidth": float(scale_cfg["bandwidth"]),
            "stencil": scale_cfg["stencil"],
        },
    }


@scale_map("astar")
def astar_case(scale_cfg: dict, sources: dict, side: int) -> tuple[dict, np.ndarray]:
    """The A* comparison's map b2 with ``side^2`` centres and one start's h0 disc.

    ``sources["astar"]`` is the config section ``astar``; the case keeps its dynamics,
    domain, target and terrain and replaces the basis, the data size, the backend, the
    program (``scale.program``) and the simulation's step.
    """
    spec = map_spec(scale_cfg, "astar")
    base = sources[spec["section"]]
    start = int(spec["start"])
    initial = base["sets"]["initial"]
    if not 0 <= start < len(initial):
        raise InputError(
            f"scale.maps.astar.start {start}; expected an index into "
            f"{spec['section']}.sets.initial (0..{len(initial) - 1})"
        )
    cfg = merge(
        {k: v for k, v in base.items() if k not in ("program", "operators")},
        {
            **chain_settings(scale_cfg, side),
            "sets": {"initial": [initial[start]]},
            "simulation": {
                **spec["simulation"],
                "n_trajectories": int(scale_cfg["n_trajectories"]),
            },
        },
    )
    cfg["program"] = case_program(scale_cfg, spec)
    return cfg, np.array(initial[start]["centre"], dtype=float)


def terrain_spec(scenario: dict) -> dict:
    """The ``terrain`` section of a case for a ``terrains`` scenario: the registered kinds
    of :mod:`pfnav.maps.grids` (``jacksboro_dem`` for matplotlib's DEM, ``grid_file`` for
    a file), with the scenario's weights and window, so b is the terrains experiment's."""
    features = {k: scenario[k] for k in ("weights", "window") if k in scenario}
    if scenario.get("source") == "jacksboro":
        if scenario.get("normalise_max"):
            raise InputError("a jacksboro scenario with normalise_max; expected it off")
        return {"kind": "jacksboro_dem", **features}
    if "file" not in scenario:
        raise InputError(f"terrains scenario {scenario!r}; expected 'source: jacksboro' or 'file'")
    out = {"kind": "grid_file", "path": scenario["file"], **features}
    for key, name in (("kind", "grid_kind"), ("extent", "extent"), ("orientation", "orientation"),
                      ("normalise_max", "normalise_max")):  # fmt: skip
        if key in scenario:
            out[name] = scenario[key]
    return out


@scale_map("jacksboro")
def jacksboro_case(scale_cfg: dict, sources: dict, side: int) -> tuple[dict, np.ndarray]:
    """The Jacksboro DEM of the terrains experiment (``terrains.<scenario>``: its source,
    weights, window, start and goal) for the single integrator on its whole extent (km),
    h0 uniform on a disc of ``start_radius`` around the start."""
    spec = map_spec(scale_cfg, "jacksboro")
    dem = sources[spec["section"]][spec["scenario"]]
    extent = terrain_of(dem).extent
    start = np.array(dem["start"], dtype=float)
    radius = float(spec["start_radius"])
    if not radius > 0:
        raise InputError(f"scale.maps.jacksboro.start_radius {radius!r}; expected a number > 0")
    cfg = {
        "dynamics": {"kind": "single_integrator"},
        "domain": {"lower": [extent[0], extent[2]], "upper": [extent[1], extent[3]]},
        **chain_settings(scale_cfg, side),
        "sets": {
            "initial": [{"centre": start.tolist(), "radius": radius}],
            "target": {"centre": list(dem["goal"]), "radius": float(dem["paper"]["goal_radius"])},
            "obstacles": [],
        },
        "terrain": terrain_spec(dem),
        "program": case_program(scale_cfg, spec),
        "simulation": {
            **spec["simulation"],
            "n_trajectories": int(scale_cfg["n_trajectories"]),
            "seed": int(scale_cfg["seed"]),
            "feedback": "ratio",
        },
    }
    cfg["data"].update(dt=float(spec["data_dt"]), sampling="sobol")
    return cfg, start


BACKENDS = ("upwind",)
#: scale.program keys that set gamma from a measured value (only one may be set)
GAMMA_RULES = ("gamma_over_min", "gamma_over_fmm")


# -- the program: the one call into pfnav.learning.markov's program builder and solver ----------------
def solve_program(
    cfg: dict, sc: Scenario, model, profile: StageProfile, gamma_rule=None, reference=None
):
    """Assemble and solve the chain's program, as measured stages.

    The only place this experiment builds and solves a program, through the pipeline's
    :func:`pfnav.workflow.pipeline.solve_config` (the one program of every backend, solved under a
    :class:`pfnav.program.budget.Budget`).
    ``gamma_rule = ("gamma_over_min", f)``: gamma is ``f`` times the program's own smallest
    feasible gamma (:func:`pfnav.program.solve.minimum_gamma`, an LP: stage ``min_gamma``);
    ``("gamma", g)``: gamma ``g`` (None: no budget). ``reference`` (``scale.reference_solve``):
    on cases of at most ``max_side^2`` centres the same program again by that path
    (:func:`reference_solve`).

    Returns
    -------
    solution : pfnav.program.problem.NavigationSolution
    timings : dict
        The builder's and the solver's own timings (``assemble``, ``solve``,
        ``cvxpy_total``...), seconds.
        ``n_active``: the program's centres (free and outside every obstacle or wall).
    min_gamma : float or None
        The smallest feasible gamma when the rule needed it.
    problem : pfnav.program.problem.NavigationProblem
        The program solved (its ``gamma`` the budget solved with).
    """
    rule, value = gamma_rule if gamma_rule is not None else ("gamma", cfg["program"].get("gamma"))
    try:
        solved, free = solve_config(cfg, sc, model, rule_budget(rule, value), profile)
    except InfeasibleProblemError as exc:
        if exc.status != "infeasible":
            raise
        raise InfeasibleProblemError(f"{sc.name}: {exc}", "infeasible") from None
    solution, problem = solved.solution, replace(free, gamma=solved.gamma)
    timings = {**{f"problem_{k}": float(v) for k, v in problem.timings.items()}}
    timings.update({f"solution_{k}": float(v) for k, v in solution.timings.items()})
    for k, v in solution.certificate.items():  # conic_residuals: a dict of residuals
        items = v.items() if isinstance(v, dict) else [("", v)]
        timings.update({f"certificate_{k}{'_' + j if j else ''}": float(x) for j, x in items})
    timings["n_active"] = int(problem.active_mask.sum())
    if reference is not None and sc.basis.size <= int(reference["max_side"]) ** 2:
        timings.update(reference_solve(reference, free, rule, value, profile))
    return solution, timings, solved.min_gamma, problem


def rule_budget(rule: str, value) -> Budget:
    """The :class:`pfnav.program.budget.Budget` of a gamma rule (``gamma_over_min`` f or ``gamma``)."""
    return Budget(over_min=value) if rule == "gamma_over_min" else Budget(gamma=value)


def reference_solve(reference: dict, free, rule, value, profile: StageProfile) -> dict:
    """Stage ``reference_solve`` (not in the total): the same program under the same rule
    (with the reference's own smallest gamma) by the reference path
    ``reference["solver_options"]`` (e.g. Clarabel), so the table shows the sweep's solver
    against it on the sides both can solve."""
    options = dict(reference.get("solver_options") or {})
    solver = reference.get("solver", "CLARABEL")
    out = {}
    with profile.stage("reference_solve"):
        solved = solve_budgeted(free, rule_budget(rule, value), solver, options)
        ref = solved.solution
        ref.check(solved.gamma, solved.min_gamma)
    if rule == "gamma_over_min":
        out["reference_min_gamma"] = solved.min_gamma
    out["reference_objective"] = float(ref.objective)
    out["reference_traversability"] = float(ref.traversability)
    out["reference_solver"] = ref.solver
    return out


def fmm_reference(scale_cfg: dict, sc: Scenario, start: np.ndarray, spacing: float):
    """Fast marching on a grid of ``spacing`` over the domain, and that grid's map.

    Returns ``(PlannedPath, GridTraversability)``; every path of the case is scored on the
    returned map.
    """
    lo, hi = sc.domain.lower, sc.domain.upper
    shape = tuple(int(round((hi[i] - lo[i]) / spacing)) + 1 for i in range(2))
    extent = (lo[0], hi[0], lo[1], hi[1])
    values = sample_on_grid(sc.traversability, extent, shape)
    f = scale_cfg["fmm"]
    path = fast_marching(
        values,
        extent,
        start,
        sc.target.centre,
        sc.target.radius,
        b_floor=float(f["b_floor"]),
        order=int(f["order"]),
    )
    return path, GridTraversability(values, extent)


def gamma_rule(scale_cfg: dict):
    """``(key, value)`` of the case's gamma: ``gamma_over_min``, ``gamma_over_fmm`` or
    ``gamma`` (at most one of the two rules may be set)."""
    p = scale_cfg["program"]
    rules = [(k, p.get(k)) for k in GAMMA_RULES if p.get(k) is not None]
    if len(rules) > 1:
        raise InputError(
            f"scale.program sets {[k for k, _ in rules]}; expected at most one of {GAMMA_RULES}"
        )
    if not rules:
        return ("gamma", p.get("gamma"))
    key, factor = rules[0]
    if not (np.isfinite(factor) and factor > 1):
        raise InputError(f"scale.program.{key} {factor!r}; expected a number > 1")
    return (key, float(factor))


def build_case(scale_cfg: dict, sources: dict, map_name: str, side: int, name: str):
    """``(cfg, scenario, start)`` of one case."""
    cfg, start = MAPS[map_name](scale_cfg, sources, side)
    return cfg, Scenario.from_config(cfg, name), start


def case_snapshots(cfg: dict, sc: Scenario):
    """``cfg["data"]["n_samples"]`` snapshots of the case's vehicle over its domain
    (:func:`pfnav.world.dynamics.generate_snapshots`, seeded by ``cfg["seed"]``)."""
    return generate_snapshots(
        sc.dynamics,
        sc.domain,
        int(cfg["data"]["n_samples"]),
        float(cfg["data"]["dt"]),
        seed=int(cfg["seed"]),
        sampling=cfg["data"].get("sampling", "sobol"),
    )


def fit_chain(cfg: dict, sc: Scenario, profile: StageProfile, data=None):
    """Stages ``data`` (``cfg["data"]["n_samples"]`` snapshots over the domain, unless
    ``data`` is given) and ``operators`` (the upwind chain); returns the model."""
    if data is None:
        with profile.stage("data"):
            data = case_snapshots(cfg, sc)
    with profile.stage("operators"):
        return estimator_from_config(cfg["operators"], sc.basis).fit(data).fetch_model()


def closed_loops(cfg: dict, sc: Scenario, solution, problem, start, profile: StageProfile):
    """Stage ``simulate``: the closed loop from the start point and from samples of h0."""
    with profile.stage("simulate"):
        data = FeedbackData.of(solution, problem)
        from_start = run_closed_loop(cfg, sc, data, starts=start[None, :])
        from_h0 = run_closed_loop(cfg, sc, data)
    return from_start, from_h0


def quality_record(scale_cfg, sc, solution, from_start, from_h0, fmm_cost, b_grid) -> dict:
    """Path quality of a solved case: the closed loop against fast marching and the
    prediction against the soundness bound (:mod:`pfnav.program.soundness`)."""
    states = from_start.states[0]
    path = states[~np.isnan(states[:, 0]), :2]
    pf_cost = score_path(path, b_grid).cost
    snd = scale_cfg["soundness"]
    check = check_scenario(
        sc,
        float(solution.traversability),
        from_h0.metrics,
        from_h0.states[:, 0],
        cells=int(snd["cells"]),
        grid_error_spacings=float(snd["grid_error_spacings"]),
        h0_samples=int(snd["h0_samples"]),
        seed=int(scale_cfg["seed"]),
    )
    return {
        "predicted": float(solution.traversability),
        "simulated": float(from_h0.metrics["int_b_dt"].mean()),
        "simulated_int_b_ds": float(from_h0.metrics["int_b_ds"].mean()),
        "reached_h0": int(from_h0.metrics["reached"].sum()),
        "n_h0": int(len(from_h0.metrics)),
        "reached": bool(from_start.metrics.iloc[0]["reached"]),
        "int_b_ds": float(pf_cost),
        "fmm_int_b_ds": float(fmm_cost),
        "cost_ratio_fmm": float(pf_cost / fmm_cost),
        "lower_bound": check["lower_bound"],
        "relaxation_ratio": check["relaxation_ratio"],
        "v_max": check["v_max"],
        "h0_cost_ratio_fmm": check["cost_ratio_fmm"],
    }


def resolution_diagnostic(
    scale_cfg: dict, sc: Scenario, map_name: str, min_gamma, v_max: float
) -> dict:
    """Where the program's excess over the optimum comes from (measured, per case).

    ``optimum_h0``: ``E_h0[T]``, the optimal ``∫ b ds`` from h0 (fast marching,
    :func:`pfnav.program.soundness.geodesic_distance`); ``optimum_h0_cell_average``: the same on the
    map averaged over boxes of one chain spacing (what the chain's cell weights ``d2`` can
    see of ``b``). Their ratio ``b_resolution_ratio`` is the part of the excess due to
    the resolution of ``b``; ``chain_ratio = v_max min_gamma / optimum_h0_cell_average``
    the part due to the chain itself (its stencil, numerical diffusion, the sink's edge);
    ``program_ratio = v_max min_gamma / optimum_h0`` is their product.
    """
    spacing = float(map_spec(scale_cfg, map_name)["fmm_grid_spacing"])
    snd = scale_cfg["soundness"]
    lo, hi = sc.domain.lower, sc.domain.upper
    extent = (lo[0], hi[0], lo[1], hi[1])
    shape = tuple(int(round((hi[i] - lo[i]) / spacing)) + 1 for i in range(2))
    values = sample_on_grid(sc.traversability, extent, shape)
    size = [max(1, int(round(sc.basis.spacing[i] / spacing))) for i in range(2)]
    averaged = np.maximum(uniform_filter(values, size=size, mode="nearest"), 0.0)
    x0 = sample_initial(sc.initial, sc.domain, int(snd["h0_samples"]), int(scale_cfg["seed"]))
    optimum = []
    for vals in (values, averaged):
        field = geodesic_distance(
            GridTraversability(vals, extent), extent, sc.target, sc.obstacles, int(snd["cells"])
        )
        optimum.append(float(np.mean(field.estimate_at(x0))))
    out = {
        "optimum_h0": optimum[0],
        "optimum_h0_cell_average": optimum[1],
        "b_resolution_ratio": optimum[1] / optimum[0],
        "chain_ratio": None,
        "program_ratio": None,
    }
    if min_gamma is not None:
        out["chain_ratio"] = v_max * float(min_gamma) / optimum[1]
        out["program_ratio"] = v_max * float(min_gamma) / optimum[0]
    return out


def check_case(scale_cfg: dict, map_name: str, backend: str, side) -> int:
    """Validate a case's map, backend and side; returns the side as an int."""
    map_spec(scale_cfg, map_name)
    if backend not in BACKENDS:
        raise InputError(f"scale backend {backend!r}; expected one of {BACKENDS}")
    if int(side) != side or int(side) < 2:
        raise InputError(f"scale side {side}; expected at least 2 centres a side")
    return int(side)


def fmm_baseline(scale_cfg: dict, sc: Scenario, start, map_name: str) -> dict:
    """Fast marching from the start on the map's grid and on one twice as coarse (the
    baseline's own grid error), both scored on the fine grid's map.

    Returns ``fmm_int_b_ds``, ``fmm_reached``, ``fmm_coarse_ratio`` and ``scoring_map``
    (the :class:`GridTraversability` every path of the case is scored on).
    """
    spacing = float(map_spec(scale_cfg, map_name)["fmm_grid_spacing"])
    fmm, b_grid = fmm_reference(scale_cfg, sc, start, spacing)
    coarse, _ = fmm_reference(scale_cfg, sc, start, 2 * spacing)
    cost = score_path(fmm.path, b_grid).cost
    return {
        "fmm_int_b_ds": float(cost),
        "fmm_reached": bool(fmm.reached),
        "fmm_coarse_ratio": float(score_path(coarse.path, b_grid).cost / cost),
        "scoring_map": b_grid,
    }


def run_case(scale_cfg: dict, experiments: dict, map_name: str, backend: str, side: int) -> dict:
    """Run one case end to end; returns its record (JSON-ready).

    ``experiments`` holds the config sections the map is taken from (the full config or
    :func:`map_sources`).
    """
    side = check_case(scale_cfg, map_name, backend, side)
    rule = gamma_rule(scale_cfg)
    rule_name = rule[0]
    name = case_name(map_name, backend, side)
    cfg, sc, start = build_case(scale_cfg, experiments, map_name, side, name)
    profile = StageProfile(log=lambda line: log(EXPERIMENT, f"{name}: {line}"))
    model = fit_chain(cfg, sc, profile)
    with profile.stage("fast_marching"):
        fmm = fmm_baseline(scale_cfg, sc, start, map_name)
    fmm_cost, b_grid = fmm["fmm_int_b_ds"], fmm.pop("scoring_map")
    if rule[0] == "gamma_over_fmm":  # ties gamma to the baseline it is scored against
        rule = ("gamma", rule[1] * fmm_cost)
    solution, timings, min_gamma, problem = solve_program(
        cfg, sc, model, profile, rule, scale_cfg.get("reference_solve")
    )
    gamma = problem.gamma
    from_start, from_h0 = closed_loops(cfg, sc, solution, problem, start, profile)
    quality = quality_record(scale_cfg, sc, solution, from_start, from_h0, fmm_cost, b_grid)
    quality.update(resolution_diagnostic(scale_cfg, sc, map_name, min_gamma, quality["v_max"]))
    stages = profile.summary()
    total = [k for k in STAGES if k in stages]
    return {
        "map": map_name,
        "backend": backend,
        "side": side,
        "n_rbf": int(sc.basis.size),
        "n_samples": int(cfg["data"]["n_samples"]),
        "stages": stages,
        "seconds_total": float(sum(stages[k]["seconds"] for k in total)),
        "cpu_seconds_total": float(sum(stages[k]["cpu_seconds"] for k in total)),
        "peak_rss_mb": float(max(stages[k]["peak_rss_mb"] for k in total)),
        "timings": timings,
        "n_active": timings["n_active"],
        "status": solution.status,
        "solver": solution.solver,
        "objective": float(solution.objective),
        **quality,
        **fmm,
        "start": start.tolist(),
        "gamma": gamma,
        "gamma_rule": rule_name,
        "min_gamma": min_gamma,
        "speed_bound": cfg["program"].get("speed_bound"),
    }


def stage_case(
    scale_cfg: dict, experiments: dict, map_name: str, backend: str, side: int, out_json
) -> dict:
    """Run one case and write its record (atomically)."""
    record = run_case(scale_cfg, experiments, map_name, backend, side)
    write_json_atomic(out_json, record)
    log(
        EXPERIMENT,
        f"{case_name(map_name, backend, side)}: {record['seconds_total']:.1f} s, peak "
        f"{record['peak_rss_mb']:.0f} MB, int b ds {record['int_b_ds']:.4g} = "
        f"{record['cost_ratio_fmm']:.3f} x fast marching, relaxation ratio "
        f"{record['relaxation_ratio']:.3f}",
    )
    return record


def case_path(results_dir, map_name: str, backend: str, side: int) -> Path:
    return Path(results_dir) / f"{case_name(map_name, backend, side)}.json"
