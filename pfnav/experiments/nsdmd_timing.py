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

Stages and artefacts (``results/nsdmd_timing/``): :func:`stage_table_runs` ->
``table_runs.json``; :func:`stage_scaling` -> ``scaling.json``;
:func:`pfnav.experiments.nsdmd_example1.stage_example1` -> ``example1.json`` (Example 1
rerun with each method); :mod:`pfnav.experiments.nsdmd_table` writes the table's files and
the scaling figure from them.
"""

from __future__ import annotations

import multiprocessing as mp
import os
import platform
import statistics
import time
from pathlib import Path

import numpy as np

from pfnav.io import write_json_atomic
from pfnav.learning.basis import GaussianRBFGrid
from pfnav.learning.nsdmd_reference import nsdmd_reference
from pfnav.learning.operators import (
    TransferOperatorEstimator,
    build_model,
    gram_matrices,
)
from pfnav.learning.quality import operator_quality
from pfnav.workflow.pipeline import (
    log,
)
from pfnav.workflow.scenario import domain_from_config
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
