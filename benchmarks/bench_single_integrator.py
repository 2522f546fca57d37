"""Seconds per stage of Example 1 end to end (625 RBFs), median of repeated runs.

    python benchmarks/bench_single_integrator.py [--repeats 3]

Every stage runs from scratch in a temporary folder (data through simulation, the
unconstrained comparison solve included), exactly as the workflow runs it.
"""

from __future__ import annotations

import argparse
import os
import platform
import statistics
import tempfile
import time

from pfnav.workflow.pipeline import run_experiment
from pfnav.workflow.scenario import load_config


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--experiment", default="single_integrator")
    args = parser.parse_args()
    cfg = load_config(experiment=args.experiment)
    runs = []
    for _ in range(args.repeats):
        with tempfile.TemporaryDirectory() as tmp:
            t0 = time.perf_counter()
            summary = run_experiment(cfg, tmp, args.experiment)
            wall = time.perf_counter() - t0
        runs.append({**summary["seconds"], "wall": wall})
    print(
        f"# {args.experiment}: {platform.processor() or platform.machine()}, "
        f"{os.cpu_count()} cores, median of {args.repeats} runs"
    )
    for stage in runs[0]:
        print(f"{stage:>10s}  {statistics.median(r[stage] for r in runs):7.2f} s")
    print(
        f"reached {summary['n_reached']}/{summary['n_trajectories']}, "
        f"predicted {summary['traversability_predicted']:.4f}, "
        f"simulated {summary['traversability_simulated']:.4f}"
    )


if __name__ == "__main__":
    main()
