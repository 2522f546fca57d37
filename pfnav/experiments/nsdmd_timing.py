"""The paper's Table I (Sec. IV-A): exact NSDMD beside A-NSDMD, timed, and what each costs.

Config key ``nsdmd_timing``. Every timing is the wall-clock time to build the P-F matrices
of all ``m + 1`` flows (``u = 0`` and ``u = e_j``) of the single integrator on Example 1's
box, *from the same snapshot data*, with the basis evaluation and the Gram matrices
included: :class:`pfnav.learning.operators.TransferOperatorEstimator` ``fit`` for ``"ansdmd"``
(Cholesky solve, row normalisation, generators) and ``"nsdmd"`` (the same, then the fast
exact solver of :mod:`pfnav.learning.nsdmd` started from A-NSDMD's matrix), and the same pipeline
with :func:`pfnav.learning.nsdmd_reference.nsdmd_reference` (cvxpy + Clarabel) for ``"nsdmd_cvxpy"``. The
reported figure is the median over ``repeats`` runs; the reference runs once, in a child
process stopped after ``cvxpy.time_limit`` seconds.

Operator quality, per method (``edmd``, ``ansdmd``, ``nsdmd``): the figures of
:func:`pfnav.learning.quality.operator_quality` (smallest entry, Markov residual, fit
residual, held-out one-step prediction error relative to standing still).

Example 1 (config ``example1``): the ``single_integrator`` experiment rerun with each
operator method through :func:`pfnav.workflow.pipeline.run_experiment`: solver status, runs that
reach the target, collisions, predicted ``d2 v`` against simulated ``∫ b dt``.

Stages and artefacts (``results/nsdmd_timing/``): :func:`stage_table_runs` ->
``table_runs.json``; :func:`stage_scaling` -> ``scaling.json``; :func:`stage_example1` ->
``example1.json`` (and ``example1_<method>/`` pipeline folders); :func:`stage_table` ->
``figures/table1_nsdmd_timing.{csv,md}`` and ``figures/table1_nsdmd_example1.csv``;
:func:`save_fig_scaling` -> ``figures/fig_operator_scaling.png``.
"""

from __future__ import annotations

import dataclasses
import math
import multiprocessing as mp
import os
import platform
import statistics
import time
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd

from pfnav.control.feedback import FeedbackData
from pfnav.errors import InfeasibleProblemError
from pfnav.io import atomic_path, read_json, write_json_atomic
from pfnav.learning.basis import GaussianRBFGrid
from pfnav.learning.nsdmd_reference import nsdmd_reference
from pfnav.learning.operators import (
    TransferOperatorEstimator,
    TransferOperators,
    build_model,
    gram_matrices,
)
from pfnav.learning.quality import operator_quality
from pfnav.program.problem import minimum_gamma, solve
from pfnav.workflow.pipeline import (
    artefacts,
    load_snapshots,
    log,
    problem_for,
    run_closed_loop,
    run_experiment,
)
from pfnav.workflow.plotting import save_figure
from pfnav.workflow.scenario import Scenario, basis_from_config, domain_from_config, merge
from pfnav.workflow.tables import table_lines
from pfnav.world.dynamics import generate_snapshots, make_dynamics

EXPERIMENT = "nsdmd_timing"
METHODS = ("edmd", "ansdmd", "nsdmd")
LABELS = {
    "edmd": "EDMD",
    "ansdmd": "A-NSDMD",
    "nsdmd": "NSDMD (fast, pfnav.learning.nsdmd)",
    "nsdmd_cvxpy": "NSDMD (cvxpy + Clarabel)",
}
COLOURS = {"ansdmd": "tab:blue", "nsdmd": "tab:red", "nsdmd_cvxpy": "tab:grey"}


def files(results_dir) -> dict[str, Path]:
    d = Path(results_dir)
    return {
        "table_runs": d / "table_runs.json",
        "scaling": d / "scaling.json",
        "example1": d / "example1.json",
    }


# -- data and timing -----------------------------------------------------------------------


def timing_problem(cfg: dict, shape, seed_offset: int = 0):
    """Basis on ``shape`` and its snapshot data (``samples_per_rbf`` pairs per function)."""
    dyn = make_dynamics(cfg["dynamics"])
    domain = domain_from_config(cfg, dyn)
    shape = tuple(int(s) for s in shape)
    b = cfg.get("basis", {})
    basis = GaussianRBFGrid(domain, shape, b.get("sigma_factor", 0.5), b.get("cutoff", 4.0))
    d = cfg["data"]
    n = int(d["samples_per_rbf"]) * basis.size
    data = generate_snapshots(
        dyn, domain, n, float(d["dt"]), int(cfg["seed"]) + seed_offset, d.get("sampling", "sobol")
    )
    return basis, data


def holdout_data(cfg: dict, basis: GaussianRBFGrid):
    d = cfg["data"]
    dyn = make_dynamics(cfg["dynamics"])
    return generate_snapshots(
        dyn,
        basis.domain,
        int(d["holdout_samples"]),
        float(d["dt"]),
        int(cfg["seed"]) + 1,
        d.get("sampling", "sobol"),
    )


def fit_reference(basis: GaussianRBFGrid, data, solver: str = "CLARABEL"):
    """The estimator's pipeline with the cvxpy reference in place of the fast solver."""
    psi_x = basis.evaluate(data.x)
    pfs, results, norms = [], [], []
    for y in data.y:
        g, a = gram_matrices(psi_x, basis.evaluate(y))
        res = nsdmd_reference(g, a, solver=solver)
        results.append(res)
        norms.append(float(np.linalg.norm(a)))
        pfs.append(res.K.T)
    return build_model(np.stack(pfs), data.dt, "nsdmd", 1e-3), results, norms


def time_fits(basis, data, methods, repeats: int) -> dict:
    """Estimator fits on the same data, ``repeats`` rounds over ``methods`` in turn (so
    that a change of machine load hits every method alike).

    Returns ``{method: (median seconds, seconds of every run, the last estimator)}``.
    """
    runs = {m: [] for m in methods}
    last = {}
    for _ in range(repeats):
        for m in methods:
            est = TransferOperatorEstimator(basis, method=m).fit(data)
            runs[m].append(est.timings_["total"])
            last[m] = est
    return {m: (statistics.median(runs[m]), runs[m], last[m]) for m in methods}


# -- the cvxpy reference in a child process with a time limit -------------------------------


def _reference_child(conn, cfg, shape, memory_limit_gb):
    try:
        if memory_limit_gb:
            import resource

            limit = int(memory_limit_gb * 2**30)
            resource.setrlimit(resource.RLIMIT_AS, (limit, limit))
        basis, data = timing_problem(cfg, shape)
        nsdmd_reference(np.eye(2), np.eye(2))  # imports and first-call set-up off the clock
        conn.send(("ready", None))
        t0 = time.perf_counter()
        _, results, norms = fit_reference(basis, data, cfg["cvxpy"].get("solver", "CLARABEL"))
        seconds = time.perf_counter() - t0
        conn.send(
            (
                "done",
                {
                    "seconds": seconds,
                    "statuses": [r.status for r in results],
                    "objectives": [r.objective for r in results],
                    "solver_seconds": [r.seconds for r in results],
                    "norms_a": norms,
                },
            )
        )
    except MemoryError:
        conn.send(("memory", f"out of the {memory_limit_gb} GB memory limit"))
    except Exception as exc:  # reported to the parent, which raises or records it
        conn.send(("error", f"{type(exc).__name__}: {exc}"))
    finally:
        conn.close()


def time_reference(cfg: dict, shape, time_limit: float) -> dict:
    """Seconds of the cvxpy pipeline on ``shape`` (the same data as the other methods), or
    a record of why there is none (time or memory limit)."""
    ctx = mp.get_context("spawn")
    parent, child = ctx.Pipe(duplex=False)
    proc = ctx.Process(
        target=_reference_child,
        args=(child, cfg, shape, cfg["cvxpy"].get("memory_limit_gb")),
        daemon=True,
    )
    proc.start()
    child.close()
    try:
        if not parent.poll(300):
            raise RuntimeError("the cvxpy child did not start within 300 s")
        kind, payload = parent.recv()
        if kind == "ready":
            if not parent.poll(time_limit):
                return {"seconds": None, "note": f"stopped after the {time_limit:g} s limit"}
            kind, payload = parent.recv()
        if kind == "done":
            return {**payload, "note": ""}
        if kind == "memory":
            return {"seconds": None, "note": payload}
        raise RuntimeError(f"cvxpy reference failed at {shape}: {payload}")
    except EOFError:
        return {"seconds": None, "note": f"the child process died (exit code {proc.exitcode})"}
    finally:
        if proc.is_alive():
            proc.terminate()
        proc.join(10)
        parent.close()


# -- machine description ---------------------------------------------------------------------


def machine() -> dict:
    cpu = platform.processor() or platform.machine()
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    try:
        blas = np.show_config(mode="dicts")["Build Dependencies"]["blas"]
        blas = f"{blas.get('name')} {blas.get('version', '')}".strip()
    except Exception:  # numpy without the dict mode
        blas = "unknown"
    threads = {
        k: os.environ[k] for k in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS") if k in os.environ
    }
    return {
        "cpu": cpu,
        "cores": os.cpu_count(),
        "python": platform.python_version(),
        "numpy": np.__version__,
        "blas": blas,
        "blas_threads": threads or "default",
        "platform": platform.platform(),
    }


def _load() -> float:
    return float(os.getloadavg()[0])


# -- stages ----------------------------------------------------------------------------------


def stage_table_runs(cfg: dict, out_json, name: str = EXPERIMENT) -> dict:
    """Timings and quality at the Table-I sizes, and the reference's attempt."""
    tcfg, ccfg = cfg["table"], cfg["cvxpy"]
    repeats = int(cfg["repeats"])
    rows, skip_reference = [], None
    record = {"machine": machine(), "repeats": repeats, "load_before": _load()}
    for i, shape in enumerate(tcfg["shapes"]):
        basis, data = timing_problem(cfg, shape)
        holdout = holdout_data(cfg, basis)
        row = {
            "n_rbf": basis.size,
            "grid": list(basis.shape),
            "n_samples": data.n_samples,
            "paper_nsdmd_matlab_seconds": tcfg["paper_nsdmd_seconds"][i],
            "paper_ansdmd_matlab_seconds": tcfg["paper_ansdmd_seconds"][i],
            "load_before": _load(),
        }
        fits = {
            **time_fits(basis, data, ["edmd"], 1),
            **time_fits(basis, data, ["ansdmd", "nsdmd"], repeats),
        }
        for method in METHODS:
            med, runs, est = fits[method]
            row[f"{method}_seconds"] = med
            row[f"{method}_min_seconds"] = min(runs)
            row[f"{method}_runs"] = runs
            row[f"{method}_stages"] = est.timings_
            row[method] = operator_quality(basis, data, est.model_.pf, holdout)
            if method == "nsdmd":
                res = est.nsdmd_results_
                row["nsdmd_solver_seconds"] = float(sum(r.seconds for r in res))
                row["nsdmd_iterations"] = [r.n_iter for r in res]
                row["nsdmd_status"] = [r.status for r in res]
                row["nsdmd_gap"] = [r.gap for r in res]
                row["nsdmd_objectives"] = [r.objective for r in res]
                if not all(r.success for r in res):
                    raise RuntimeError(f"fast NSDMD not certified at {basis.size} RBFs")
            log(name, f"{basis.size} RBFs: {method} {med:.3f} s (median of {len(runs)})")
        if skip_reference is None:
            ref = time_reference(cfg, shape, float(ccfg["time_limit"]))
            if ref["seconds"] is None:
                skip_reference = f"not run: the {row['n_rbf']}-RBF row already {ref['note']}"
            log(name, f"{basis.size} RBFs: cvxpy {ref['seconds']} s {ref['note']}")
        else:
            ref = {"seconds": None, "note": skip_reference}
        row["nsdmd_cvxpy_seconds"] = ref["seconds"]
        row["nsdmd_cvxpy_note"] = ref["note"]
        if ref["seconds"] is not None:
            row["nsdmd_cvxpy_objectives"] = ref["objectives"]
        row["load_after"] = _load()
        rows.append(row)
    record["rows"] = rows
    record["load_after"] = _load()
    write_json_atomic(out_json, record)
    return record


def stage_scaling(cfg: dict, out_json, name: str = EXPERIMENT) -> dict:
    """Seconds against the number of RBFs (n x n grids) for the three pipelines."""
    scfg, ccfg = cfg["scaling"], cfg["cvxpy"]
    repeats = int(cfg["repeats"])
    record = {"machine": machine(), "repeats": repeats, "load_before": _load()}
    series = {"ansdmd": [], "nsdmd": [], "nsdmd_cvxpy": []}
    sides = sorted(set(scfg["ansdmd_sides"]) | set(scfg["nsdmd_sides"]))
    for n in sides:
        basis, data = timing_problem(cfg, (n, n))
        methods = [
            m for m, key in (("ansdmd", "ansdmd_sides"), ("nsdmd", "nsdmd_sides")) if n in scfg[key]
        ]
        for method, (med, runs, est) in time_fits(basis, data, methods, repeats).items():
            entry = {"n_rbf": basis.size, "seconds": med, "runs": runs, "load": _load()}
            if method == "nsdmd":
                entry["iterations"] = [r.n_iter for r in est.nsdmd_results_]
                entry["objectives"] = [r.objective for r in est.nsdmd_results_]
            series[method].append(entry)
            log(name, f"scaling {basis.size} RBFs: {method} {med:.3f} s")
        del data
    for n in ccfg["scaling_sides"]:
        basis, data = timing_problem(cfg, (n, n))
        ref = time_reference(cfg, (n, n), float(ccfg["time_limit"]))
        fast = TransferOperatorEstimator(basis, method="nsdmd").fit(data)
        fast_obj = [r.objective for r in fast.nsdmd_results_]
        entry = {"n_rbf": basis.size, "seconds": ref["seconds"], "note": ref["note"]}
        if ref["seconds"] is not None:
            entry["objective_rel_diff"] = objective_agreement(
                fast_obj, ref["objectives"], ref["norms_a"]
            )
            entry["statuses"] = ref["statuses"]
        series["nsdmd_cvxpy"].append(entry)
        log(name, f"scaling {basis.size} RBFs: cvxpy {ref['seconds']} s {ref['note']}")
    record["series"] = series
    record["slopes"] = slopes({"series": series})
    record["load_after"] = _load()
    write_json_atomic(out_json, record)
    return record


def objective_agreement(fast, ref, norms_a, floor: float = 1e-9) -> float:
    """Largest ``|fast - ref| / ref`` over the flows whose optimum is not at round-off
    (``ref > floor ||A||_F``; for ``u = 0`` both objectives are ~1e-17)."""
    diffs = [abs(f - r) / r for f, r, n in zip(fast, ref, norms_a, strict=True) if r > floor * n]
    return max(diffs) if diffs else 0.0


def fitted_slope(entries: list[dict], last: int = 3) -> float | None:
    """Least-squares slope of log(seconds) against log(n_rbf) over the ``last`` largest
    sizes (the asymptotic regime; fixed costs dominate the small ones)."""
    pts = sorted((e["n_rbf"], e["seconds"]) for e in entries if e["seconds"])[-last:]
    if len(pts) < 2:
        return None
    x, y = np.log([p[0] for p in pts]), np.log([p[1] for p in pts])
    return float(np.polyfit(x, y, 1)[0])


def slopes(scaling: dict) -> dict:
    return {k: fitted_slope(v) for k, v in scaling["series"].items()}


def example1_config(cfg: dict, example_cfg: dict, method: str) -> dict:
    over = merge(cfg["example1"].get("overrides", {}), {"operators": {"method": method}})
    return merge(example_cfg, over)


def stage_example1(cfg: dict, example_cfg: dict, results_dir, out_json, name: str = EXPERIMENT):
    """Example 1 with each operator method, as configured and with a consistent h0.

    ``as_configured``: :func:`pfnav.workflow.pipeline.run_experiment` with only the method changed.
    ``consistent_h0``: the same operators, with the coefficients of h0 fitted nonnegative
    (``initial_fit: nonnegative``) and set to zero on the blocked (obstacle) centres, at
    the configured gamma and without the gamma constraint. Why: the L2 projection of the
    indicator h0 rings, leaving small coefficients (about 1e-3) on centres inside the
    obstacle and negative ones near the edges. With ``v = w = 0`` on blocked centres, the
    Liouville rows of centres deep inside the obstacle can only be balanced by long-range
    generator entries; A-NSDMD's dense generators have them (as numerical cancellation),
    NSDMD's local, positive ones do not, so the program as configured has no solution
    for any gamma.
    """
    out = {}
    for method in cfg["example1"]["methods"]:
        ecfg = example1_config(cfg, example_cfg, method)
        folder = Path(results_dir) / f"example1_{method}"
        runs = _example1_configured(ecfg, folder, f"{name}/example1_{method}")
        runs += _example1_consistent(ecfg, folder)
        out[method] = {"runs": runs, "quality": _example1_quality(ecfg, folder)}
        for r in runs:
            log(
                name,
                f"example 1, {method}, {r['variant']}, gamma {r['gamma']}: {r['status']}"
                + (f", {r['n_reached']}/{r['n_trajectories']} reached" if "n_reached" in r else ""),
            )
    record = {"gamma": example_cfg["program"].get("gamma"), "methods": out}
    write_json_atomic(out_json, record)
    return record


def _closed_loop_record(summary: dict) -> dict:
    keys = (
        "n_trajectories",
        "n_reached",
        "n_collided",
        "traversability_predicted",
        "traversability_simulated",
        "traversability_relative_error",
    )
    return {k: summary[k] for k in keys}


def _example1_configured(ecfg: dict, folder: Path, name: str) -> list[dict]:
    gamma = ecfg["program"].get("gamma")
    try:
        summary = run_experiment(ecfg, folder, name)
    except InfeasibleProblemError as exc:
        sc = Scenario.from_config(ecfg, "single_integrator")
        ops = TransferOperators.load(artefacts(folder)["operators"])
        low = minimum_gamma(problem_for(ecfg, sc, ops), ecfg["program"].get("solver", "CLARABEL"))
        return [
            {
                "variant": "as configured",
                "gamma": gamma,
                "status": exc.status,
                "min_gamma": low,
                "message": str(exc),
            }
        ]
    runs = [
        {
            "variant": "as configured",
            "gamma": gamma,
            "status": summary["solver_status"],
            **_closed_loop_record(summary),
        }
    ]
    if "unconstrained" in summary:
        free = summary["unconstrained"]
        runs.append(
            {
                "variant": "as configured",
                "gamma": None,
                "status": free["solver_status"],
                **_closed_loop_record(free),
            }
        )
    return runs


def _example1_consistent(ecfg: dict, folder: Path) -> list[dict]:
    cfg = merge(ecfg, {"program": {"initial_fit": "nonnegative"}})
    solver = cfg["program"].get("solver", "CLARABEL")
    sc = Scenario.from_config(cfg, "single_integrator")
    ops = TransferOperators.load(artefacts(folder)["operators"])
    runs = []
    for gamma in (cfg["program"].get("gamma"), None):
        problem = problem_for(cfg, sc, ops, gamma=gamma)
        m = problem.m.copy()
        m[~problem.active_mask] = 0.0  # h0 has no mass in the (inflated) obstacle
        problem = dataclasses.replace(problem, m=m)
        sol = solve(problem, solver=solver)
        run = {"variant": "consistent h0", "gamma": gamma, "status": sol.status}
        if sol.success:
            res = run_closed_loop(cfg, sc, FeedbackData.of(sol, problem))
            summ = res.summary()
            pred, sim = sol.traversability, summ["traversability_simulated"]
            run.update(
                n_trajectories=summ["n_trajectories"],
                n_reached=summ["n_reached"],
                n_collided=summ["n_collided"],
                traversability_predicted=pred,
                traversability_simulated=sim,
                traversability_relative_error=abs(sim - pred) / pred if pred > 0 else None,
            )
        elif gamma is not None:
            run["min_gamma"] = minimum_gamma(problem, solver)
        runs.append(run)
    return runs


def _example1_quality(ecfg: dict, folder: Path) -> dict:
    dyn = make_dynamics(ecfg["dynamics"])
    basis = basis_from_config(ecfg, domain_from_config(ecfg, dyn))
    a = artefacts(folder)
    data = load_snapshots(a["snapshots"])
    ops = TransferOperators.load(a["operators"])
    holdout = generate_snapshots(
        dyn,
        basis.domain,
        20000,
        float(ecfg["data"]["dt"]),
        int(ecfg["seed"]) + 1,
        ecfg["data"].get("sampling", "sobol"),
    )
    return operator_quality(basis, data, ops.pf, holdout)


# -- table -----------------------------------------------------------------------------------

TABLE_COLUMNS = [
    "n_rbf",
    "grid",
    "n_samples",
    "ansdmd_seconds",
    "nsdmd_seconds",
    "ansdmd_min_seconds",
    "nsdmd_min_seconds",
    "nsdmd_solver_seconds",
    "nsdmd_cvxpy_seconds",
    "nsdmd_cvxpy_note",
    "paper_nsdmd_matlab_seconds",
    "paper_ansdmd_matlab_seconds",
]
QUALITY = ("min_entry", "markov_residual", "fit_residual", "prediction_error")


def table_frame(record: dict) -> pd.DataFrame:
    rows = []
    for r in record["rows"]:
        row = {k: r[k] for k in TABLE_COLUMNS}
        row["grid"] = "x".join(str(s) for s in r["grid"])
        for method in METHODS:
            for q in QUALITY:
                row[f"{method}_{q}"] = r[method][q]
        rows.append(row)
    return pd.DataFrame(rows)


EXAMPLE_COLUMNS = [
    "method",
    "variant",
    "gamma",
    "status",
    "min_gamma",
    "n_reached",
    "n_trajectories",
    "n_collided",
    "traversability_predicted",
    "traversability_simulated",
    "traversability_relative_error",
]


def example1_frame(record: dict) -> pd.DataFrame:
    rows = []
    for method, e in record["methods"].items():
        for run in e["runs"]:
            row = {k: run.get(k) for k in EXAMPLE_COLUMNS}
            row["method"] = method
            row.update({q: e["quality"][q] for q in QUALITY})
            rows.append(row)
    return pd.DataFrame(rows, columns=EXAMPLE_COLUMNS + list(QUALITY))


def _fmt(v, spec="{:.3g}") -> str:
    if v is None or (isinstance(v, float) and math.isnan(v)):
        return ""
    return spec.format(v) if isinstance(v, int | float) else str(v)


#: the columns of the operator-quality tables
QUALITY_HEADER = ("min entry", "Markov residual", "fit residual", "one-step prediction error")


def quality_cells(q: dict) -> list[str]:
    """The cells of :data:`QUALITY_HEADER` from :func:`pfnav.learning.quality.operator_quality`."""
    return [
        f"{q['min_entry']:.3g}",
        f"{q['markov_residual']:.2g}",
        f"{q['fit_residual']:.4g}",
        f"{q['prediction_error']:.4g}",
    ]


def markdown(record: dict, scaling: dict | None, example: dict) -> str:
    m = record["machine"]
    t = table_frame(record)
    lines = [
        "# Table I, reproduced: P-F operator computation time, A-NSDMD against exact NSDMD",
        "",
    ]
    lines += table_lines(
        [
            "# RBF",
            "grid",
            "samples",
            "A-NSDMD (s)",
            "NSDMD fast (s)",
            "NSDMD solver alone, last run (s)",
            "NSDMD cvxpy (s)",
            "paper NSDMD, MATLAB (s)",
            "paper A-NSDMD, MATLAB (s)",
            "fastest run A-NSDMD / NSDMD (s)",
        ],
        (
            [
                r.n_rbf,
                r.grid,
                r.n_samples,
                _fmt(r.ansdmd_seconds),
                _fmt(r.nsdmd_seconds),
                _fmt(r.nsdmd_solver_seconds),
                _fmt(r.nsdmd_cvxpy_seconds) if r.nsdmd_cvxpy_seconds is not None else "—",
                _fmt(r.paper_nsdmd_matlab_seconds),
                _fmt(r.paper_ansdmd_matlab_seconds),
                f"{_fmt(r.ansdmd_min_seconds)} / {_fmt(r.nsdmd_min_seconds)}",
            ]
            for r in t.itertuples(index=False)
        ),
    )
    notes = sorted({r.nsdmd_cvxpy_note for r in t.itertuples() if r.nsdmd_cvxpy_note})
    lines += [
        "",
        "## Operator quality (all m + 1 = 3 flows)",
        "",
    ]
    lines += table_lines(
        ["# RBF", "method", *QUALITY_HEADER],
        ([r["n_rbf"], LABELS[m], *quality_cells(r[m])] for r in record["rows"] for m in METHODS),
    )
    lines += [
        "",
        f"## What the choice does to Example 1 (configured gamma = {example['gamma']})",
        "",
    ]

    def run_cells(method: str, r: dict) -> list:
        reached = f"{r['n_reached']}/{r['n_trajectories']}" if "n_reached" in r else "—"
        low = r.get("min_gamma", "")
        if "min_gamma" in r and low is None:
            low = "none (infeasible for every gamma)"
        return [
            LABELS[method],
            r["variant"],
            "none" if r["gamma"] is None else r["gamma"],
            r["status"],
            _fmt(low, "{:.3f}"),
            reached,
            _fmt(r.get("n_collided"), "{}"),
            _fmt(r.get("traversability_predicted"), "{:.4f}"),
            _fmt(r.get("traversability_simulated"), "{:.4f}"),
            _fmt(r.get("traversability_relative_error"), "{:.3f}"),
        ]

    lines += table_lines(
        [
            "method",
            "h0 coefficients",
            "gamma",
            "solver status",
            "smallest feasible gamma",
            "reached",
            "collided",
            "predicted d2 v",
            "simulated ∫ b dt",
            "rel. error",
        ],
        (run_cells(m, r) for m, e in example["methods"].items() for r in e["runs"]),
    )
    lines.append("")
    lines += table_lines(
        ["method", *QUALITY_HEADER],
        ([LABELS[m], *quality_cells(e["quality"])] for m, e in example["methods"].items()),
    )
    lines += ["", "## Protocol and notes", ""]
    lines += [
        f"- Seconds: median of {record['repeats']} runs in one process (A-NSDMD and NSDMD "
        "runs alternating), on the same snapshot data, to build the P-F matrices of all three flows (u = 0, e1, e2) of the single "
        "integrator on [-3, 3]^2, including basis evaluation, Gram matrices and the "
        "generators (`TransferOperatorEstimator.fit`). NSDMD fast = A-NSDMD's pipeline (its "
        "matrix is the warm start) plus `pfnav.nsdmd.nsdmd`; 'solver alone' is "
        "`pfnav.nsdmd.nsdmd` in the last run (not a median). The cvxpy reference ran once, in a child process.",
        f"- Machine: {m['cpu']}, {m['cores']} cores, Python {m['python']}, numpy "
        f"{m['numpy']} ({m['blas']}, BLAS threads {m['blas_threads']}). One-minute load "
        f"average {record['load_before']:.2f} before and {record['load_after']:.2f} after "
        "(a load above the core count means other processes shared the machine and the "
        "times are inflated).",
        "- The paper's figures are MATLAB on an i7-10700K (8 cores), basis and sample count "
        "not stated.",
        "- Fit residual: sqrt(sum_j ||G K_j - A_j||_F^2 / sum_j ||A_j||_F^2) on the training "
        "data. One-step prediction error: sqrt(sum_j ||Psi(X) K_j - Psi(Y_j)||_F^2 / sum_j "
        "||Psi(X) - Psi(Y_j)||_F^2) on held-out samples (1 = no better than K = I).",
        "- Fast NSDMD: every matrix certified optimal (Frank-Wolfe gap <= 1e-8 of the "
        "squared objective).",
    ]
    lines += [f"- NSDMD cvxpy: {n}." for n in notes]
    if scaling is not None:
        lines += scaling_notes(record, scaling)
    lines.append(
        "- Example 1: the `single_integrator` experiment with only `operators.method` "
        "changed ('as configured'); 'consistent h0' uses the same operators with h0's "
        "coefficients fitted nonnegative and set to zero on the blocked obstacle centres "
        "(the projection of the indicator h0 rings into the obstacle, and NSDMD's local, "
        "positive generators cannot carry that mass out). Quality figures of Example 1's "
        "operators on 20000 held-out samples."
    )
    return "\n".join(lines) + "\n"


def scaling_notes(record: dict, scaling: dict) -> list[str]:
    """The notes of Table I that the scaling sweep gives (agreement with cvxpy, the cvxpy
    power law at the table's sizes, the fitted slopes): the last notes of
    :func:`markdown` with a sweep, and the body of :func:`stage_scaling_notes`."""
    lines = []
    agree = [e for e in scaling["series"]["nsdmd_cvxpy"] if e.get("objective_rel_diff") is not None]
    if agree:
        lines.append(
            "- Fast against cvxpy on the same data: largest relative objective difference "
            + ", ".join(f"{e['objective_rel_diff']:.1e} at {e['n_rbf']}" for e in agree)
            + " RBFs; cvxpy seconds "
            + ", ".join(f"{e['seconds']:.3g} at {e['n_rbf']}" for e in agree)
            + " (see fig_operator_scaling.png)."
        )
    pts = [e for e in scaling["series"]["nsdmd_cvxpy"] if e["seconds"]]
    if len(pts) >= 2:
        coef = np.polyfit(np.log([e["n_rbf"] for e in pts]), np.log([e["seconds"] for e in pts]), 1)
        lines.append(
            f"- A power law fitted to the cvxpy series ({pts[0]['n_rbf']}-{pts[-1]['n_rbf']} "
            "RBFs) predicts "
            + ", ".join(
                f"{math.exp(np.polyval(coef, math.log(r['n_rbf']))):.3g} s at {r['n_rbf']}"
                for r in record["rows"]
            )
            + " RBFs (an extrapolation, not a measurement)."
        )
    sl = slopes(scaling)
    lines.append(
        "- Log-log slopes of seconds against RBFs, fitted to the three largest sizes: "
        + ", ".join(f"{LABELS[k]} {v:.2f}" for k, v in sl.items() if v is not None)
        + "."
    )
    return lines


def stage_table(table_json, scaling_json, example_json, out_csv, out_md, out_example_csv):
    record = read_json(table_json)
    scaling = read_json(scaling_json) if scaling_json else None
    example = read_json(example_json)
    frame = table_frame(record)
    with atomic_path(out_csv, ".csv") as tmp:
        frame.to_csv(tmp, index=False, float_format="%.6g")
    with atomic_path(out_example_csv, ".csv") as tmp:
        example1_frame(example).to_csv(tmp, index=False, float_format="%.6g")
    with atomic_path(out_md, ".md") as tmp:
        tmp.write_text(markdown(record, scaling, example))
    return frame


def stage_scaling_notes(table_json, scaling_json, out_md) -> str:
    """``figures/table1_nsdmd_scaling.md``: :func:`scaling_notes` of the sweep, the notes
    that :func:`stage_table` leaves out when it is given no sweep."""
    text = (
        "\n".join(
            ["# Table I's scaling sweep (`snakemake --cores 2 table1_scaling`)", ""]
            + scaling_notes(read_json(table_json), read_json(scaling_json))
        )
        + "\n"
    )
    with atomic_path(out_md, ".md") as tmp:
        tmp.write_text(text)
    return text


# -- figure ----------------------------------------------------------------------------------


def fig_operator_scaling(scaling: dict, table: dict | None = None):
    fig, ax = plt.subplots(figsize=(6.5, 4.5))
    for key in ("ansdmd", "nsdmd", "nsdmd_cvxpy"):
        pts = [(e["n_rbf"], e["seconds"]) for e in scaling["series"][key] if e["seconds"]]
        if not pts:
            continue
        x, y = np.array(pts, dtype=float).T
        slope = slopes(scaling).get(key)
        label = LABELS[key] + (f" (slope {slope:.2f})" if slope is not None else "")
        ax.loglog(x, y, "o-", color=COLOURS[key], label=label)
    if table is not None:
        n = [r["n_rbf"] for r in table["rows"]]
        ax.loglog(
            n,
            [r["paper_ansdmd_matlab_seconds"] for r in table["rows"]],
            "s--",
            mfc="none",
            color=COLOURS["ansdmd"],
            label="A-NSDMD, paper (MATLAB)",
        )
        ax.loglog(
            n,
            [r["paper_nsdmd_matlab_seconds"] for r in table["rows"]],
            "s--",
            mfc="none",
            color=COLOURS["nsdmd"],
            label="NSDMD, paper (MATLAB)",
        )
    ax.set_xlabel("number of RBFs P")
    ax.set_ylabel("seconds (3 P-F matrices, basis evaluation included)")
    ax.set_title(
        f"Operator fits on {scaling['machine']['cores']} cores (median of {scaling['repeats']})"
    )
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    return fig


def save_fig_scaling(scaling_json, table_json, out) -> None:
    table = read_json(table_json) if table_json else None
    save_figure(fig_operator_scaling(read_json(scaling_json), table), out)


# -- all stages (notebook) -------------------------------------------------------------------


def run_all(cfg: dict, example_cfg: dict, results_dir, name: str = EXPERIMENT) -> dict:
    """Run every missing stage; return the three records (reuses workflow artefacts)."""
    f = files(results_dir)
    if not f["table_runs"].exists():
        stage_table_runs(cfg, f["table_runs"], name)
    if not f["scaling"].exists():
        stage_scaling(cfg, f["scaling"], name)
    if not f["example1"].exists():
        stage_example1(cfg, example_cfg, results_dir, f["example1"], name)
    return {k: read_json(v) for k, v in f.items()}
