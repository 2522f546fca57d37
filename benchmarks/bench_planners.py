"""Seconds per planner on an n x n traversability grid (default 200 x 200).

Usage: ``python benchmarks/bench_planners.py [--n 200] [--repeat 5]``

Prints the median wall-clock time of each planner (search + path extraction) and of
scoring its path with the common metric, on a smooth normalised-elevation map over
[-1, 6]^2 from the Table II start A = (4.5, 3.2) to the target (0.7, 0.5), radius 0.3.
"""

from __future__ import annotations

import argparse
import statistics
import time

from pfnav.path_metrics import score_path
from pfnav.planners import astar_paper, fast_marching, grid_optimum
from pfnav.terrain import GaussianHills, GridTraversability, sample_on_grid

EXTENT = (-1.0, 6.0, -1.0, 6.0)
START, GOAL, RADIUS = (4.5, 3.2), (0.7, 0.5), 0.3


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n", type=int, default=200, help="cells per axis")
    parser.add_argument("--repeat", type=int, default=5, help="runs per planner")
    args = parser.parse_args(argv)

    hills = GaussianHills(
        centres=((2.5, 2.5), (4.0, 1.5), (1.5, 3.5), (3.5, 4.5), (1.0, 1.8)),
        heights=(1.0, 0.8, -0.6, 0.7, 0.5),
        widths=(0.8, 0.6, 0.7, 0.5, 0.4),
        extent=EXTENT,
    )
    values = sample_on_grid(hills, EXTENT, (args.n, args.n))
    b = GridTraversability(values, EXTENT)
    print(f"grid {args.n} x {args.n}, spacing {7.0 / (args.n - 1):.4f} m, {args.repeat} runs")
    print(f"{'planner':<15}{'median s':>10}{'score s':>10}{'cost':>9}{'vertices':>10}")
    for planner in (astar_paper, grid_optimum, fast_marching):
        times, score_times = [], []
        for _ in range(args.repeat):
            t0 = time.perf_counter()
            result = planner(values, EXTENT, START, GOAL, RADIUS)
            t1 = time.perf_counter()
            score = score_path(result.path, b)
            times.append(t1 - t0)
            score_times.append(time.perf_counter() - t1)
        print(
            f"{planner.__name__:<15}{statistics.median(times):>10.4f}"
            f"{statistics.median(score_times):>10.4f}{score.cost:>9.4f}"
            f"{result.path.shape[0]:>10d}"
        )


if __name__ == "__main__":
    main()
