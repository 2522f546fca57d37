"""Seconds and peak memory per stage against the number of centres (issue 10).

Usage: ``python benchmarks/bench_scale.py [--sides 25 50 100] [--map astar]
[--gamma-over-fmm 1.03]``

Runs :func:`pfnav.experiments.scale.run_case` (data -> upwind chain -> program -> closed
loop, each stage measured by :mod:`pfnav.profiling`) for each side with the config's
``scale`` section, and prints one line per case: wall-clock and CPU seconds per stage,
peak RSS, the solver's own seconds, and the closed loop's ∫ b ds over fast marching's.
The workflow's ``figures/table_scale.csv`` holds the same columns
(``snakemake figures/table_scale.csv``; ``figures/table_scale_large.csv`` adds 200^2
and 300^2).

Measured after issue 10's solver work (H9; the 2-core machine shared with ~6 other jobs,
load 7.6-8.8: wall clock inflated 3-4x over CPU), A* map, start A, the config's ``scale``
program (gamma = 1.05 x the smallest feasible gamma, an LP; |u|_2 <= 1), 30 snapshots per
centre, CPU seconds per stage (wall / CPU / peak RSS per stage are printed):

=======  ======  =========  ========  =========  =======  ========  ========  =====  =========
P        data    operators  assembly  min_gamma  solve    simulate  peak RSS  iters  ∫b ds/FMM
=======  ======  =========  ========  =========  =======  ========  ========  =====  =========
625      0.05    0.08       0.02      0.27       0.51     2.11      205 MB    29     1.055
2 500    0.01    0.21       0.03      1.54       2.56     1.66      262 MB    33     1.051
10 000   0.04    0.58       0.09      12.4       22.0     2.64      328 MB    56     1.050
=======  ======  =========  ========  =========  =======  ========  ========  =====  =========

Total 3.0 / 6.0 / 37.7 s CPU (10.6 / 18.5 / 142 s wall under that load). The two
interior-point solves (the min-gamma LP and the program, both Clarabel through
:mod:`pfnav.program.conic`) are 91 % of the CPU at 10^4; Clarabel's KKT factorisation (QDLDL) and
its iterative-refinement solves are ~2/3 of their time. With the zero loss budgets kept as
rows (before :mod:`pfnav.program.conic` dropped the losing fluxes) the same case took 15.1 s (LP)
and 28.5 s (program, 73 iterations) CPU; with the sparse feedback evaluation the simulate
stage took 8.4 s CPU.
"""

from __future__ import annotations

import argparse
import os

import yaml

from pfnav.experiments.scale import STAGES, run_case
from pfnav.experiments.scale_tables import loglog_slope
from pfnav.workflow.scenario import merge

CONFIG = "config/config.yaml"


def stage(record: dict, name: str) -> dict:
    """A stage's measurement (zeros for a stage the case did not run, e.g. min_gamma
    without ``gamma_over_min``)."""
    return record["stages"].get(name, {"seconds": 0.0, "cpu_seconds": 0.0, "peak_rss_mb": 0.0})


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sides", type=int, nargs="+", default=[25, 50, 100, 200, 300])
    parser.add_argument("--map", default="astar")
    parser.add_argument("--backend", default="upwind")
    parser.add_argument("--gamma-over-fmm", type=float, default=None)
    args = parser.parse_args(argv)
    with open(CONFIG) as f:
        cfg = yaml.safe_load(f)
    scale_cfg = cfg["scale"]
    if args.gamma_over_fmm is not None:
        scale_cfg = merge(scale_cfg, {"program": {"gamma_over_fmm": args.gamma_over_fmm}})
    print(f"{os.cpu_count()} cores; load average before: {os.getloadavg()[0]:.2f}", flush=True)
    head = "".join(f"{s:>26}" for s in STAGES)
    print(f"{'P':>8}{head}{'total wall/CPU s':>20}{'peak MB':>9}{'iters':>6}{'/FMM':>7}")
    print(f"{'':>8}" + "".join(f"{'wall / CPU s / MB':>26}" for _ in STAGES))
    rows = []
    for side in args.sides:
        r = run_case(scale_cfg, cfg, args.map, args.backend, side)
        cells = "".join(
            f"{stage(r, s)['seconds']:>10.2f} /{stage(r, s)['cpu_seconds']:>7.2f} /"
            f"{stage(r, s)['peak_rss_mb']:>5.0f}"
            for s in STAGES
        )
        print(
            f"{r['n_rbf']:>8}{cells}{r['seconds_total']:>11.1f} /{r['cpu_seconds_total']:>7.1f}"
            f"{r['peak_rss_mb']:>9.0f}{r['timings'].get('solution_iterations', float('nan')):>6.0f}"
            f"{r['cost_ratio_fmm']:>7.3f}   (load {os.getloadavg()[0]:.1f})",
            flush=True,
        )
        rows.append(r)
    p = [r["n_rbf"] for r in rows]
    big = [i for i, n in enumerate(p) if n >= 10_000]
    for label, values in (
        ("total wall", [r["seconds_total"] for r in rows]),
        ("total CPU", [r["cpu_seconds_total"] for r in rows]),
        ("solve CPU", [stage(r, "solve")["cpu_seconds"] for r in rows]),
        ("peak RSS", [r["peak_rss_mb"] for r in rows]),
    ):
        tail = loglog_slope([p[i] for i in big], [values[i] for i in big])
        print(
            f"slope of {label:<10} against P: {loglog_slope(p, values):.2f} over all sides, "
            f"{tail:.2f} from 10^4 on (target <= 1.5)"
        )
    print(f"load average after: {os.getloadavg()[0]:.2f}")


if __name__ == "__main__":
    main()
