"""The experiment pipeline: data -> operators -> solve -> simulate, one artefact per stage.

The Snakemake rules call these stage functions with file paths; :func:`run_experiment`
chains them into one run from nothing (the suite, the backend comparison, Table I's
Example 1, tests and benchmarks): it never reuses an earlier run's artefacts. Every
artefact is written atomically, so a failed stage leaves nothing half-written.

Artefacts in ``results/<experiment>/``: ``snapshots.npz``, ``operators.npz``,
``solution.npz`` + ``solution.json``, ``trajectories.npz`` + ``metrics.csv`` +
``summary.json``.
"""

from __future__ import annotations

import dataclasses
import inspect
import json
import sys
from pathlib import Path

import numpy as np
import pandas as pd

from pfnav.control.feedback import FeedbackData, candidate_controls, feedback_for
from pfnav.control.simulate import ClosedLoopResult, simulate
from pfnav.errors import InputError
from pfnav.io import atomic_path, read_json, save_npz_atomic, write_json_atomic
from pfnav.learning.backends import estimator_from_config, load_model
from pfnav.learning.flow_terms import OperatorModel
from pfnav.profiling import optional_stage, stage
from pfnav.program.budget import Budget, solve_budgeted
from pfnav.program.gamma_row import simulated_row
from pfnav.program.problem import build_problem
from pfnav.program.soundness import check_scenario
from pfnav.workflow.scenario import (
    Scenario,
    basis_from_config,
    domain_from_config,
    experiment_noise,
)
from pfnav.world.dynamics import SnapshotData, generate_snapshots, make_dynamics
from pfnav.world.noise import noise_from_config
from pfnav.world.sets import initial_density, sample_initial


def log(experiment: str, message: str) -> None:
    print(f"[pfnav] {experiment}: {message}", file=sys.stderr, flush=True)


def artefacts(results_dir) -> dict[str, Path]:
    d = Path(results_dir)
    return {
        "snapshots": d / "snapshots.npz",
        "operators": d / "operators.npz",
        "solution": d / "solution.npz",
        "solution_json": d / "solution.json",
        "trajectories": d / "trajectories.npz",
        "metrics": d / "metrics.csv",
        "summary": d / "summary.json",
    }


# -- stage 1: data ---------------------------------------------------------------------------
def stage_snapshots(cfg: dict, out, name: str = "experiment") -> SnapshotData:
    dyn = make_dynamics(cfg["dynamics"])
    domain = domain_from_config(cfg, dyn)
    noise = experiment_noise(cfg, cfg["data"].get("noise", 0.0), domain, "data.noise")
    with stage("snapshots") as meter:
        data = generate_snapshots(
            dyn,
            domain,
            int(cfg["data"]["n_samples"]),
            float(cfg["data"]["dt"]),
            seed=int(cfg["seed"]),
            sampling=cfg["data"].get("sampling", "sobol"),
            noise=noise,
        )
    rec = meter.record
    seconds = rec.seconds
    save_npz_atomic(
        out, x=data.x, y=data.y, dt=data.dt, seconds=seconds, profile=json.dumps(rec.as_dict())
    )
    log(name, f"snapshots: {data.n_samples} samples x {data.y.shape[0]} flows ({seconds:.2f} s)")
    return data


def load_snapshots(path) -> SnapshotData:
    with np.load(path) as f:
        return SnapshotData(x=f["x"], y=f["y"], dt=float(f["dt"]))


# -- stage 2: operators ----------------------------------------------------------------------
def stage_operators(cfg: dict, snapshots, out, name: str = "experiment") -> OperatorModel:
    """Fit the backend ``cfg["operators"]["method"]`` names (:mod:`pfnav.learning.backends`)."""
    basis = basis_from_config(cfg, domain_from_config(cfg, make_dynamics(cfg["dynamics"])))
    est = estimator_from_config(cfg.get("operators"), basis)
    with stage("operators") as meter:
        model = est.fit(load_snapshots(snapshots)).fetch_model()
    rec = meter.record
    seconds = rec.seconds
    diag = {
        **model.diagnostics,
        "seconds": seconds,
        "cpu_seconds": rec.cpu_seconds,
        "peak_mb": rec.peak_mb,
        "peak_rss_mb": rec.peak_rss_mb,
    }
    model = dataclasses.replace(model, diagnostics=diag)
    model.save(out)
    d = model.diagnostics
    log(
        name,
        f"operators: {model.method}, {model.n_basis} basis functions, min off-diagonal "
        f"generator entry {d['min_offdiagonal']:.3g} ({seconds:.2f} s)",
    )
    return model


# -- stage 3: the convex program -------------------------------------------------------------
#: program keys and their defaults: the keyword arguments of build_problem (one place)
PROGRAM_DEFAULTS = {
    name: (None if par.default is par.empty else par.default)
    for name, par in inspect.signature(build_problem).parameters.items()
    if par.kind is inspect.Parameter.KEYWORD_ONLY
    and name not in ("initial", "target", "obstacles", "traversability")
}
#: program keys that configure the solve, not the problem
SOLVE_KEYS = (
    "solver",
    "solver_options",
    "compare_unconstrained",
    "gamma_over_min",
    "loss_budget_over_min",
)


def program_kwargs(cfg: dict, sc: Scenario, gamma="config") -> dict:
    """Keyword arguments of :func:`pfnav.program.problem.build_problem` from ``cfg["program"]``
    (``gamma="config"`` takes the config's gamma; pass a number or None to override)."""
    p = cfg["program"]
    unknown = sorted(set(p) - set(PROGRAM_DEFAULTS) - set(SOLVE_KEYS))
    if unknown:
        raise InputError(
            f"program.{unknown[0]} is not a program setting; expected some of "
            f"{sorted([*PROGRAM_DEFAULTS, *SOLVE_KEYS])}"
        )
    kw = {key: p.get(key, default) for key, default in PROGRAM_DEFAULTS.items()}
    if gamma != "config":
        kw["gamma"] = gamma
    return {
        **kw,
        "initial": initial_density(sc.initial),
        "target": sc.target,
        "obstacles": sc.obstacles,
        "traversability": sc.traversability,
    }


def problem_for(cfg: dict, sc: Scenario, model: OperatorModel, gamma="config"):
    return build_problem(sc.basis, model, **program_kwargs(cfg, sc, gamma))


def solution_record(sol) -> dict:
    return {
        "status": sol.status,
        "success": sol.success,
        "solver": sol.solver,
        "objective": sol.objective,
        "traversability": sol.traversability,
        # what traversability (and the closed loop's traversability_simulated) is:
        # E[int b dt], or per distance E[int b ds] / v_ref + time_weight E[int b dt]
        "gamma_row": sol.gamma_row,
        "obstacle_mass": sol.obstacle_mass,
        "expected_time": sol.expected_time,
        "liouville_residual": sol.liouville_residual,
        "collision_mass": sol.collision_mass,
        "leak_mass": sol.leak_mass,
        "timings": sol.timings,
    }


def solve_config(
    cfg: dict, sc: Scenario, model: OperatorModel, budget=None, profile=None, problem=None
):
    """The config's program solved under ``budget`` (default the config's: ``program.gamma``
    or ``program.gamma_over_min``, :class:`pfnav.program.budget.Budget`), checked.

    ``problem``: the program already assembled (its gamma is ignored), else assembled here
    (stage ``assembly`` of ``profile``, a :class:`pfnav.profiling.StageProfile` or None;
    ``min_gamma`` and ``solve`` are its stages too). Returns a
    :class:`pfnav.program.budget.BudgetedSolution` and the problem (without a gamma row).
    """
    p = cfg["program"]
    budget = Budget.from_program(p) if budget is None else budget
    if problem is None:
        with optional_stage(profile, "assembly"):
            problem = problem_for(cfg, sc, model, gamma=None)
    solved = solve_budgeted(
        problem, budget, p.get("solver", "CLARABEL"), p.get("solver_options"), profile
    )
    solved.solution.check(solved.gamma, solved.min_gamma)
    return solved, problem


def stage_solution(cfg: dict, operators, out_npz, out_json, name: str = "experiment") -> dict:
    """Solve the program (and, if ``compare_unconstrained``, the one without gamma)."""
    sc = Scenario.from_config(cfg, name)
    model = load_model(operators)
    p = cfg["program"]
    with stage("solution") as meter:
        solved, problem = solve_config(cfg, sc, model)
        sol = solved.solution
        arrays = FeedbackData.of(sol, problem).arrays()
        record = {"solution": solution_record(sol), "method": model.method}
        record.update(gamma=solved.gamma, min_gamma=solved.min_gamma)
        if solved.losses is not None:  # the relative loss budgets (loss_budget_over_min)
            record["losses"] = solved.losses
        if p.get("compare_unconstrained", False):  # the same program without the gamma row
            free, problem = solve_config(cfg, sc, model, Budget(), problem=problem)
            arrays.update(FeedbackData.of(free.solution, problem).arrays("_unconstrained"))
            record["unconstrained"] = solution_record(free.solution)
    record["seconds"] = meter.record.seconds
    record["profile"] = meter.record.as_dict()
    save_npz_atomic(out_npz, **arrays)
    write_json_atomic(out_json, record)
    log(
        name,
        f"solution ({model.method}): {sol.status}, d2 v = {sol.traversability:.4f} (gamma "
        f"{solved.gamma}), collided {sol.collision_mass:.2g}, left {sol.leak_mass:.2g}, "
        f"solver {sol.timings['solve']:.2f} s",
    )
    return record


# -- stage 4: closed loop --------------------------------------------------------------------
#: the gamma row's quantity in the log, per ``program.traversability_per``
ROW_LABEL = {"time": "int b dt", "distance": "int b ds / v_ref + time_weight int b dt"}


def initial_states(cfg: dict, sc: Scenario) -> np.ndarray:
    s = cfg["simulation"]
    return sample_initial(sc.initial, sc.domain, int(s["n_trajectories"]), int(s["seed"]))


def feedback_of(cfg: dict, sc: Scenario, data: FeedbackData):
    """The config's feedback law (``simulation.feedback``: ``ratio``, ``coefficient``,
    ``value`` or ``auto``) of solved ``data``; the value feedback chooses among the
    program's controls (its ``control_bound``, ``speed_bound``, ``curvature``)."""
    p = cfg["program"]
    form = cfg["simulation"].get("feedback", "ratio")
    candidates = None
    if data.value is not None and form in ("value", "auto"):
        candidates = candidate_controls(
            p["control_bound"], p.get("speed_bound"), p.get("curvature")
        )
    return feedback_for(form, data, sc.basis, sc.dynamics, candidates)


def run_closed_loop(
    cfg: dict, sc: Scenario, data: FeedbackData, progress=False, starts=None
) -> ClosedLoopResult:
    """The closed loop of the feedback of solved ``data`` (:func:`feedback_of`) on the
    scenario, with the config's ``simulation`` settings, from ``starts`` (shape ``(N, n)``;
    default: the config's samples of h0, :func:`initial_states`)."""
    s = cfg["simulation"]
    return simulate(
        sc.dynamics,
        feedback_of(cfg, sc, data),
        initial_states(cfg, sc) if starts is None else starts,
        domain=sc.domain,
        target=sc.target,
        obstacles=sc.obstacles,
        traversability=sc.traversability,
        dt=float(s["dt"]),
        t_max=float(s["t_max"]),
        progress=progress,
        noise=noise_from_config(
            s.get("noise"), sc.domain.dim, sc.traversability, sc.extent, "simulation.noise"
        ),
        noise_seed=s.get("noise_seed"),
    )


def stage_simulation(
    cfg: dict,
    snapshots,
    operators,
    solution_npz,
    solution_json,
    out_traj,
    out_metrics,
    out_summary,
    name: str = "experiment",
) -> dict:
    sc = Scenario.from_config(cfg, name)
    rec = read_json(solution_json)
    with np.load(solution_npz) as f:
        sol = dict(f)
    with stage("simulation") as meter:
        res = run_closed_loop(cfg, sc, FeedbackData.from_arrays(sol), progress=sys.stderr.isatty())
        arrays = {"t": res.t, "states": res.states, "controls": res.controls}
        summary = _summary(cfg, sc, rec["solution"], res, name)
        if "v_unconstrained" in sol:
            free = run_closed_loop(cfg, sc, FeedbackData.from_arrays(sol, "_unconstrained"))
            arrays.update(states_unconstrained=free.states, controls_unconstrained=free.controls)
            summary["unconstrained"] = _summary(
                cfg, sc, rec["unconstrained"], free, name, short=True
            )
    with np.load(snapshots) as f:
        t_data = float(f["seconds"])
        data_profile = json.loads(str(f["profile"])) if "profile" in f.files else None
    with np.load(operators) as f:
        t_ops = float(f["diag_seconds"])
        ops_profile = {
            k: float(f[f"diag_{k}"])
            for k in ("seconds", "cpu_seconds", "peak_mb", "peak_rss_mb")
            if f"diag_{k}" in f.files
        }
    summary["seconds"] = {
        "snapshots": t_data,
        "operators": t_ops,
        "solve": rec["seconds"],
        "simulate": res.seconds,
    }
    summary["seconds"]["total"] = sum(summary["seconds"].values())
    # seconds (wall and CPU) and peak memory of every stage (pfnav.profiling)
    summary["stages"] = {
        "snapshots": data_profile,
        "operators": ops_profile,
        "solution": rec.get("profile"),
        "simulation": meter.record.as_dict(),
    }
    save_npz_atomic(out_traj, **arrays)
    with atomic_path(out_metrics, ".csv") as tmp:
        res.metrics.to_csv(tmp, index=False)
    write_json_atomic(out_summary, summary)
    log(
        name,
        f"closed loop: {summary['n_reached']}/{summary['n_trajectories']} reached, "
        f"{summary['n_collided']} collided, {ROW_LABEL[summary['traversability_per']]} "
        f"{summary['traversability_simulated']:.4f} simulated vs {summary['traversability_predicted']:.4f} predicted ({res.seconds:.2f} s)",
    )
    return summary


def _summary(
    cfg: dict, sc: Scenario, sol_rec: dict, res: ClosedLoopResult, name: str, short: bool = False
) -> dict:
    p = cfg["program"]
    out = {**res.summary()}
    row = sol_rec.get("gamma_row", {"traversability_per": "time"})
    out["traversability_per"] = row["traversability_per"]
    if row["traversability_per"] != "time":  # the gamma row's quantity, as predicted
        m = res.metrics
        per_start = simulated_row(row, m["int_b_dt"].to_numpy(), m["int_b_ds"].to_numpy())
        out["traversability_simulated"] = float(per_start.mean())
        out["traversability_simulated_sem"] = (
            float(per_start.std(ddof=1) / np.sqrt(per_start.size)) if per_start.size > 1 else 0.0
        )
    out["traversability_predicted"] = sol_rec["traversability"]
    pred, sim = out["traversability_predicted"], out["traversability_simulated"]
    out["traversability_relative_error"] = abs(sim - pred) / pred if pred > 0 else float("nan")
    out["solver_status"] = sol_rec["status"]
    out["collision_mass_predicted"] = sol_rec.get("collision_mass", 0.0)
    out["leak_mass_predicted"] = sol_rec.get("leak_mass", 0.0)
    # soundness: the prediction against what physics allows, the closed loop against the
    # optimum (pfnav.program.soundness); the bound needs a control bound
    if p.get("control_bound") is not None:
        starts = res.states[:, 0]
        speed = row.get("reference_speed")
        out.update(check_scenario(sc, pred, res.metrics, starts, reference_speed=speed))
    if short:
        return out
    bound = p.get("control_bound")
    out["control_bound"] = float(np.max(bound)) if bound is not None else None
    gamma = p.get("gamma")
    out["gamma"] = gamma
    if gamma is not None:
        # the budget holds for the prediction by construction; whether the vehicles keep it
        # is a measurement, reported as such
        out["gamma_exceeded"] = bool(sim > gamma)
        out["gamma_excess"] = sim / gamma - 1.0
        if sim > gamma:
            log(
                name,
                f"warning: the closed loop accumulated {ROW_LABEL[row['traversability_per']]} = "
                f"{sim:.4g} > gamma = {gamma:g} "
                f"(+{100 * (sim / gamma - 1):.1f} %; the program predicted {pred:.4g})",
            )
    out["obstacle_mass"] = sol_rec["obstacle_mass"]
    out["expected_time_predicted"] = sol_rec["expected_time"]
    out["solver"] = sol_rec["solver"]
    out["solver_seconds"] = sol_rec["timings"]["solve"]
    if p.get("curvature") is not None:
        out["curvature_bound"] = 1.0 / float(p["curvature"])
        out["max_curvature"] = float(np.nanmax(res.metrics["max_curvature"]))
    return out


# -- all stages ------------------------------------------------------------------------------
def run_experiment(cfg: dict, results_dir, name: str = "experiment", scene_dir=None) -> dict:
    """Run every stage into ``results_dir``; return the summary.

    A run starts from nothing: the artefacts an earlier run left in ``results_dir`` are
    removed first, never reused (another config's or other code's solution would be read as
    this run's, and a workflow rule that declares only ``summary.json`` would not notice).

    An experiment with ``scene_from: owner`` reuses the owner's snapshots and operators, as
    the workflow's rules do: they are read from ``scene_dir`` (default: the owner's folder
    beside ``results_dir``, ``results_dir/../owner``, the workflow's layout) and must exist
    there (run the owner first); they are never recomputed or copied.
    """
    a = artefacts(results_dir)
    owner = cfg.get("scene_from")
    if owner is not None:
        scene = artefacts(Path(results_dir).parent / owner if scene_dir is None else scene_dir)
        missing = [str(scene[k]) for k in ("snapshots", "operators") if not scene[k].exists()]
        if missing:
            raise InputError(
                f"experiment {name!r} has scene_from={owner!r} but {', '.join(missing)} is "
                f"missing; expected the owner's snapshots and operators (run {owner!r} first, "
                f"e.g. snakemake results/{owner}/operators.npz, or pass scene_dir)"
            )
        a["snapshots"], a["operators"] = scene["snapshots"], scene["operators"]
    elif scene_dir is not None:
        raise InputError(f"scene_dir={scene_dir!r} for {name!r}, which has no scene_from")
    scene_inputs = {a["snapshots"], a["operators"]} if owner is not None else set()
    for path in artefacts(results_dir).values():
        if path not in scene_inputs:  # never the owner's snapshots and operators
            path.unlink(missing_ok=True)
    if owner is None:
        stage_snapshots(cfg, a["snapshots"], name)
        stage_operators(cfg, a["snapshots"], a["operators"], name)
    stage_solution(cfg, a["operators"], a["solution"], a["solution_json"], name)
    stage_simulation(
        cfg,
        a["snapshots"],
        a["operators"],
        a["solution"],
        a["solution_json"],
        a["trajectories"],
        a["metrics"],
        a["summary"],
        name,
    )
    return read_json(a["summary"])


def load_results(results_dir) -> dict:
    """Summary, metrics table and trajectories of a finished experiment."""
    a = artefacts(results_dir)
    with np.load(a["trajectories"]) as f:
        traj = dict(f)
    return {
        "summary": read_json(a["summary"]),
        "solution": read_json(a["solution_json"]),
        "metrics": pd.read_csv(a["metrics"]),
        "trajectories": traj,
    }
