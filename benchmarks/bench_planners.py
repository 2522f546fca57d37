"""Seconds and peak memory per planner on n x n traversability grids.

Usage: ``python benchmarks/bench_planners.py [--n 500 1500 4000] [--repeat 1]
[--astar-max 1000]``

Measured (one run each, the 2-core machine shared with ~6 other jobs, load 10-12, so wall
clock is inflated ~6x; CPU seconds are the steadier figure):

=========  ============  =======  =======  ==============  =======  =======
n          grid_optimum                    fast_marching
---------  -------------------------------  ---------------------------------
           wall s        CPU s    peak MB  wall s          CPU s    peak MB
=========  ============  =======  =======  ==============  =======  =======
500        1.81          0.26     14       3.29            0.42     6
1500       21.6          3.30     129      24.4            3.44     77
4000       212           33.5     1038     216             32.5     793
=========  ============  =======  =======  ==============  =======  =======

Before the change, at 1000^2 under the same load: grid_optimum 8.6 s wall, 8.1 s of it in
MCP_Geometric.find_costs with the ~5 800 goal cells as ``ends`` (MCP tests every end at
every step); the reversed search (goal cells as sources, the start as the one end) took
0.63 s on the same grid. The issue's figure: 39 s at 1500^2 on an idle machine.

For each grid size prints the median wall-clock and CPU time of each planner (search + path
extraction, input checks included), of scoring its path with the common metric, and the
peak resident memory of the planner call above the process's resident size before it
(:func:`pfnav.profiling.stage`), on a smooth normalised-elevation map over [-1, 6]^2 from
the Table II start A = (4.5, 3.2) to the target (0.7, 0.5), radius 0.3. The paper's A*
is a pure-Python search and is skipped above ``--astar-max`` cells a side.
"""

from __future__ import annotations

import argparse
import statistics
import time

from pfnav.baselines.fast_marching import fast_marching
from pfnav.baselines.grid_planners import astar_paper, grid_optimum
from pfnav.baselines.path_metrics import score_path
from pfnav.profiling import stage
from pfnav.world.terrain import GaussianHills, GridTraversability, sample_on_grid

EXTENT = (-1.0, 6.0, -1.0, 6.0)
START, GOAL, RADIUS = (4.5, 3.2), (0.7, 0.5), 0.3


def bench_grid(n: int, repeat: int, astar_max: int) -> None:
    hills = GaussianHills(
        centres=((2.5, 2.5), (4.0, 1.5), (1.5, 3.5), (3.5, 4.5), (1.0, 1.8)),
        heights=(1.0, 0.8, -0.6, 0.7, 0.5),
        widths=(0.8, 0.6, 0.7, 0.5, 0.4),
        extent=EXTENT,
    )
    values = sample_on_grid(hills, EXTENT, (n, n))
    b = GridTraversability(values, EXTENT)
    print(f"\ngrid {n} x {n}, spacing {7.0 / (n - 1):.5f} m, {repeat} run(s)")
    print(
        f"{'planner':<15}{'median s':>10}{'CPU s':>8}{'score s':>10}{'peak MB':>9}"
        f"{'cost':>9}{'vertices':>10}"
    )
    planners = (grid_optimum, fast_marching) + ((astar_paper,) if n <= astar_max else ())
    for planner in planners:
        times, cpu, score_times, peaks = [], [], [], []
        for _ in range(repeat):
            with stage(planner.__name__) as record:
                result = planner(values, EXTENT, START, GOAL, RADIUS)
            t1 = time.perf_counter()
            score = score_path(result.path, b)
            times.append(record.seconds)
            cpu.append(record.cpu_seconds)
            peaks.append(record.peak_mb)
            score_times.append(time.perf_counter() - t1)
        print(
            f"{planner.__name__:<15}{statistics.median(times):>10.3f}{statistics.median(cpu):>8.2f}"
            f"{statistics.median(score_times):>10.4f}{max(peaks):>9.0f}{score.cost:>9.4f}"
            f"{result.path.shape[0]:>10d}",
            flush=True,
        )


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n", type=int, nargs="+", default=[500, 1500, 4000])
    parser.add_argument("--repeat", type=int, default=1, help="runs per planner")
    parser.add_argument("--astar-max", type=int, default=1000, help="largest n for A*")
    args = parser.parse_args(argv)
    for n in args.n:
        bench_grid(n, args.repeat, args.astar_max)


if __name__ == "__main__":
    main()
