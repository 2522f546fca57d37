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

Measured (the 2-core machine shared with ~6 other jobs, load 10-12: wall clock inflated
~4x over CPU), A* map, start A, gamma = 10, 30 snapshots per centre, CPU seconds per
stage (wall clock in ``figures/table_scale.csv``):

=======  ======  =========  ========  =======  ========  ========  =========
P        data    operators  assembly  solve    simulate  peak RSS  ∫b ds/FMM
=======  ======  =========  ========  =======  ========  ========  =========
2 500    0.05    0.30       0.34      2.61     3.83      251 MB    1.342
10 000   0.10    0.84       2.19      13.1     5.61      331 MB    1.343
40 000   0.44    2.77       14.5      310      9.76      801 MB    1.343
=======  ======  =========  ========  =======  ========  ========  =========

At 40 000 centres Clarabel's own time was 1 275 s wall (310 s CPU): the solve grows as
P^2.3 between 10^4 and 4 x 10^4 and is the only stage off the P^1.5 target; 90 000
centres was stopped after the deadline (projected ~2 000 s CPU for the solve). The
assembly's time is mostly one sparse LU (SuperLU ``spsolve``, 6.0 of 6.8 s at 10^4) of
the P x P Gram matrix for the Galerkin h0 projection in ``pfnav.program.build_problem``,
which the chain does not use (it takes h0 at the centres, ``nodal_source``).

With an active budget (``--gamma-over-fmm 1.03``, gamma = 1.631): predicted 1.631 at every
P, simulated 1.568 / 1.619 / 1.622 and ∫ b ds over fast marching 1.273 / 1.283 / 1.283 at
P = 625 / 2 500 / 10 000: the excess does not shrink with resolution (see the report:
the budget is on ∫ b dt, and the box bound |u_j| <= 1 allows speeds up to sqrt 2).
"""

from __future__ import annotations

import argparse
import os

import yaml

from pfnav.experiments.scale import STAGES, loglog_slope, run_case
from pfnav.scenario import merge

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
