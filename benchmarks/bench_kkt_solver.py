"""Clarabel's two direct KKT solvers on the workflow's programs: QDLDL against faer.

Usage: ``python benchmarks/bench_kkt_solver.py [--runs single_integrator/upwind ...]
[--methods qdldl faer] [--out docs/bench_kkt_solver.csv]``

For each backend run of the backend comparison (``results/backends/<experiment>/<backend>/``
must hold its operators: run ``snakemake --cores 2 figures/table_backends.csv`` first) the
experiment's program is assembled in conic form (:func:`pfnav.program.conic.conic_program`) and
solved once per direct solver, with the experiment's Clarabel settings. Printed and written
per solve: the constraint matrix's size and non-zeros per column (what
:func:`pfnav.program.conic.direct_solve_method` reads), the status, iterations, objective, wall and
CPU seconds. faer runs on as many threads as BLAS is given; QDLDL is single-threaded.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import pandas as pd

from pfnav.experiments.backend_comparison import backend_config
from pfnav.learning.backends import load_model
from pfnav.program.conic import conic_program, solve_conic
from pfnav.workflow.pipeline import problem_for
from pfnav.workflow.scenario import Scenario, load_config


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", nargs="*", help="experiment/backend pairs (default: all)")
    ap.add_argument("--methods", nargs="+", default=["qdldl", "faer"])
    ap.add_argument("--out", default=None, help="CSV of the rows")
    args = ap.parse_args(argv)
    cfg = load_config()
    bc = cfg["backend_comparison"]
    runs = args.runs or [f"{e}/{b}" for e in bc["experiments"] for b in bc["backends"]]
    rows = []
    for run in runs:
        experiment, backend = run.split("/")
        ecfg = backend_config(cfg[experiment], bc["backends"][backend])
        folder = Path("results/backends") / experiment / backend
        sc = Scenario.from_config(ecfg, run)
        problem = problem_for(ecfg, sc, load_model(folder / "operators.npz"))
        program = conic_program(problem, problem.gamma)
        options = dict(ecfg["program"].get("solver_options") or {})
        per_col = program.A.nnz / program.A.shape[1]
        for method in args.methods:
            t0, c0 = time.perf_counter(), time.process_time()
            res = solve_conic(program, {**options, "direct_solve_method": method})
            row = {
                "run": run,
                "rows": program.A.shape[0],
                "columns": program.A.shape[1],
                "nnz_per_column": round(per_col, 1),
                "method": method,
                "status": res.status,
                "iterations": res.iterations,
                "objective": res.objective,
                "seconds": time.perf_counter() - t0,
                "cpu_seconds": time.process_time() - c0,
            }
            rows.append(row)
            print(
                ", ".join(
                    f"{k}={v:.4g}" if isinstance(v, float) else f"{k}={v}" for k, v in row.items()
                ),
                flush=True,
            )
    table = pd.DataFrame(rows)
    if args.out:
        table.to_csv(args.out, index=False)
    print(table.to_string(index=False))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
