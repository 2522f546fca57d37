"""The experiment pipeline: data -> operators -> solve -> simulate, one artefact per stage.

The Snakemake rules call these stage functions with file paths; :func:`run_experiment`
chains them for notebooks and tests, reusing any artefact that already exists. Every
artefact is written atomically, so a failed stage leaves nothing half-written.

Artefacts in ``results/<experiment>/``: ``snapshots.npz``, ``operators.npz``,
``solution.npz`` + ``solution.json``, ``trajectories.npz`` + ``metrics.csv`` +
``summary.json``.
"""

from __future__ import annotations

import sys
import time
from itertools import accumulate
from pathlib import Path

import numpy as np
import pandas as pd

from pfnav.dynamics import SnapshotData, generate_snapshots, make_dynamics
from pfnav.feedback import DensityFeedback
from pfnav.io import atomic_path, read_json, save_npz_atomic, write_json_atomic
from pfnav.operators import TransferOperatorEstimator, TransferOperators
from pfnav.program import build_problem, initial_density, sample_initial, solve_checked
from pfnav.scenario import Scenario, basis_from_config, domain_from_config
from pfnav.simulate import ClosedLoopResult, simulate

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


def stage_config(cfg: dict, stage: str) -> dict:
    """The part of an experiment's config that ``stage`` depends on."""
    return {k: cfg[k] for k in STAGE_KEYS[stage] if k in cfg}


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
    t0 = time.perf_counter()
    data = generate_snapshots(
        dyn,
        domain_from_config(cfg, dyn),
        int(cfg["data"]["n_samples"]),
        float(cfg["data"]["dt"]),
        seed=int(cfg["seed"]),
        sampling=cfg["data"].get("sampling", "sobol"),
    )
    seconds = time.perf_counter() - t0
    save_npz_atomic(out, x=data.x, y=data.y, dt=data.dt, seconds=seconds)
    log(name, f"snapshots: {data.n_samples} samples x {data.y.shape[0]} flows ({seconds:.2f} s)")
    return data


def load_snapshots(path) -> SnapshotData:
    with np.load(path) as f:
        return SnapshotData(x=f["x"], y=f["y"], dt=float(f["dt"]))


# -- stage 2: operators ----------------------------------------------------------------------
def stage_operators(cfg: dict, snapshots, out, name: str = "experiment") -> TransferOperators:
    if cfg.get("operators", {}).get("method") == "upwind":  # Markov chain, pfnav.markov
        from pfnav.markov import stage_upwind_operators

        return stage_upwind_operators(cfg, snapshots, out, name)
    basis = basis_from_config(cfg, domain_from_config(cfg, make_dynamics(cfg["dynamics"])))
    data = load_snapshots(snapshots)
    ocfg = cfg.get("operators", {})
    est = TransferOperatorEstimator(
        basis,
        method=ocfg.get("method", "ansdmd"),
        regularization=float(ocfg.get("regularization", 0.0)),
        drop_tolerance=float(ocfg.get("drop_tolerance", 1e-3)),
    ).fit(data)
    model = est.fetch_model()
    diag = {**model.diagnostics, "seconds": est.timings_["total"]}
    model = TransferOperators(model.pf, model.generators, model.dt, model.method, diag)
    model.save(out)
    log(
        name,
        f"operators: {model.method}, {model.n_basis} RBFs, min entry {diag['min_entry']:.3g}, "
        f"kept {100 * diag['kept_fraction']:.1f} % ({diag['seconds']:.2f} s)",
    )
    return model


# -- stage 3: the convex program -------------------------------------------------------------
def program_kwargs(cfg: dict, sc: Scenario, gamma="config") -> dict:
    """Keyword arguments every program builder shares, read from ``cfg["program"]``
    (``gamma="config"`` takes the config's gamma; pass a number or None to override)."""
    p = cfg["program"]
    return {
        "initial": initial_density(sc.initial),
        "target": sc.target,
        "obstacles": sc.obstacles,
        "traversability": sc.traversability,
        "gamma": p.get("gamma") if gamma == "config" else gamma,
        "control_bound": p.get("control_bound"),
        "control_weight": p.get("control_weight"),
        "q_weight": float(p.get("q_weight", 1.0)),
        "obstacle_margin": float(p.get("obstacle_margin", 0.0)),
        "sink_margin": float(p.get("sink_margin", 0.0)),
        "quadrature_per_spacing": int(p.get("quadrature_per_spacing", 3)),
        "curvature": p.get("curvature"),
    }


def problem_for(cfg: dict, sc: Scenario, operators: TransferOperators, gamma="config"):
    p = cfg["program"]
    return build_problem(
        sc.basis,
        operators,
        **program_kwargs(cfg, sc, gamma),
        unit_cost_weights=bool(p.get("unit_cost_weights", False)),
        dynamics=sc.dynamics,
        boundary_layers=int(p.get("boundary_layers", 1)),
        initial_fit=p.get("initial_fit", "projection"),
    )


def _solution_record(sol) -> dict:
    return {
        "status": sol.status,
        "success": sol.success,
        "solver": sol.solver,
        "objective": sol.objective,
        "traversability": sol.traversability,
        "obstacle_mass": sol.obstacle_mass,
        "expected_time": sol.expected_time,
        "liouville_residual": sol.liouville_residual,
        "timings": sol.timings,
    }


def stage_solution(cfg: dict, operators, out_npz, out_json, name: str = "experiment") -> dict:
    """Solve the program (and, if ``compare_unconstrained``, the one without gamma)."""
    if cfg.get("operators", {}).get("method") == "upwind":  # Markov chain, pfnav.markov
        from pfnav.markov import stage_upwind_solution

        return stage_upwind_solution(cfg, operators, out_npz, out_json, name)
    sc = Scenario.from_config(cfg, name)
    ops = TransferOperators.load(operators)
    solver = cfg["program"].get("solver", "CLARABEL")
    t0 = time.perf_counter()
    sol = solve_checked(problem_for(cfg, sc, ops), solver=solver)
    arrays = {"v": sol.v, "w": sol.w}
    record = {"solution": _solution_record(sol)}
    if cfg["program"].get("compare_unconstrained", False):
        free = solve_checked(problem_for(cfg, sc, ops, gamma=None), solver=solver)
        arrays.update(v_unconstrained=free.v, w_unconstrained=free.w)
        record["unconstrained"] = _solution_record(free)
    record["seconds"] = time.perf_counter() - t0
    save_npz_atomic(out_npz, **arrays)
    write_json_atomic(out_json, record)
    log(
        name,
        f"solution: {sol.status}, d2 v = {sol.traversability:.4f} (gamma "
        f"{cfg['program'].get('gamma')}), solver {sol.timings['solve']:.2f} s",
    )
    return record


# -- stage 4: closed loop --------------------------------------------------------------------
def initial_states(cfg: dict, sc: Scenario) -> np.ndarray:
    s = cfg["simulation"]
    return sample_initial(sc.initial, sc.domain, int(s["n_trajectories"]), int(s["seed"]))


def run_closed_loop(cfg: dict, sc: Scenario, v, w, progress=False) -> ClosedLoopResult:
    s = cfg["simulation"]
    fb = DensityFeedback(sc.basis, v, w, form=s.get("feedback", "ratio"))
    return simulate(
        sc.dynamics,
        fb,
        initial_states(cfg, sc),
        domain=sc.domain,
        target=sc.target,
        obstacles=sc.obstacles,
        traversability=sc.traversability,
        dt=float(s["dt"]),
        t_max=float(s["t_max"]),
        progress=progress,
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
    res = run_closed_loop(cfg, sc, sol["v"], sol["w"], progress=sys.stderr.isatty())
    arrays = {"t": res.t, "states": res.states, "controls": res.controls}
    summary = _summary(cfg, rec["solution"], res)
    if "v_unconstrained" in sol:
        free = run_closed_loop(cfg, sc, sol["v_unconstrained"], sol["w_unconstrained"])
        arrays.update(states_unconstrained=free.states, controls_unconstrained=free.controls)
        summary["unconstrained"] = _summary(cfg, rec["unconstrained"], free, short=True)
    with np.load(snapshots) as f:
        t_data = float(f["seconds"])
    with np.load(operators) as f:
        t_ops = float(f["diag_seconds"])
    summary["seconds"] = {
        "snapshots": t_data,
        "operators": t_ops,
        "solve": rec["seconds"],
        "simulate": res.seconds,
    }
    summary["seconds"]["total"] = sum(summary["seconds"].values())
    save_npz_atomic(out_traj, **arrays)
    with atomic_path(out_metrics, ".csv") as tmp:
        res.metrics.to_csv(tmp, index=False)
    write_json_atomic(out_summary, summary)
    log(
        name,
        f"closed loop: {summary['n_reached']}/{summary['n_trajectories']} reached, "
        f"{summary['n_collided']} collided, int b dt {summary['traversability_simulated']:.4f} "
        f"simulated vs {summary['traversability_predicted']:.4f} predicted ({res.seconds:.2f} s)",
    )
    return summary


def _summary(cfg: dict, sol_rec: dict, res: ClosedLoopResult, short: bool = False) -> dict:
    p = cfg["program"]
    out = {**res.summary()}
    out["traversability_predicted"] = sol_rec["traversability"]
    pred, sim = out["traversability_predicted"], out["traversability_simulated"]
    out["traversability_relative_error"] = abs(sim - pred) / pred if pred > 0 else float("nan")
    out["solver_status"] = sol_rec["status"]
    if short:
        return out
    bound = p.get("control_bound")
    out["control_bound"] = float(np.max(bound)) if bound is not None else None
    out["gamma"] = p.get("gamma")
    out["obstacle_mass"] = sol_rec["obstacle_mass"]
    out["expected_time_predicted"] = sol_rec["expected_time"]
    out["solver"] = sol_rec["solver"]
    out["solver_seconds"] = sol_rec["timings"]["solve"]
    if p.get("curvature") is not None:
        out["curvature_bound"] = 1.0 / float(p["curvature"])
        out["max_curvature"] = float(np.nanmax(res.metrics["max_curvature"]))
    return out


# -- all stages ------------------------------------------------------------------------------
def run_experiment(cfg: dict, results_dir, name: str = "experiment") -> dict:
    """Run every stage whose artefact is missing; return the summary."""
    a = artefacts(results_dir)
    if not a["snapshots"].exists():
        stage_snapshots(cfg, a["snapshots"], name)
    if not a["operators"].exists():
        stage_operators(cfg, a["snapshots"], a["operators"], name)
    if not (a["solution"].exists() and a["solution_json"].exists()):
        stage_solution(cfg, a["operators"], a["solution"], a["solution_json"], name)
    if not a["summary"].exists():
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
