"""Seconds to fit the P-F operators: A-NSDMD and exact NSDMD (fast), against the RBF count.

Usage: ``python benchmarks/bench_operators.py [--repeat 3] [--ansdmd 500 1000 1500 2000 5000]
[--nsdmd 500 1000 1500 2000]``

Each figure is the median of ``--repeat`` runs of ``TransferOperatorEstimator.fit`` on the
same snapshot data (A-NSDMD and NSDMD runs alternate, so that load changes hit both): the three P-F matrices (u = 0, e1, e2) of the single integrator on
Example 1's box [-3, 3]^2, with basis evaluation, Gram matrices and generators included, 40
snapshot pairs per RBF (the ``nsdmd_timing`` settings of config/config.yaml). An RBF count
``P`` is laid out as the factor pair ``n1 x n2 = P`` closest to square. Targets (issue 5):
A-NSDMD at 1500 RBFs under 2 s, fast NSDMD at 1500 RBFs under 60 s.
"""

from __future__ import annotations

import argparse
import os

from pfnav.experiments.nsdmd_timing import machine, time_fits, timing_problem
from pfnav.workflow.scenario import load_config

TARGETS = {("ansdmd", 1500): 2.0, ("nsdmd", 1500): 60.0}


def grid_for(n_rbf: int) -> tuple[int, int]:
    """The factor pair ``(n1, n2)``, ``n1 <= n2``, of ``n_rbf`` closest to square."""
    n1 = max(d for d in range(2, int(n_rbf**0.5) + 1) if n_rbf % d == 0)
    return n1, n_rbf // n1


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=3, help="runs per figure")
    parser.add_argument("--ansdmd", type=int, nargs="*", default=[500, 1000, 1500, 2000, 5000])
    parser.add_argument("--nsdmd", type=int, nargs="*", default=[500, 1000, 1500, 2000])
    args = parser.parse_args(argv)

    cfg = load_config(experiment="nsdmd_timing")
    m = machine()
    print(f"{m['cpu']}, {m['cores']} cores, numpy {m['numpy']} ({m['blas']})")
    print(f"load average before: {os.getloadavg()[0]:.2f}; median of {args.repeat} runs")
    print(f"{'method':<8}{'RBFs':>6}{'grid':>9}{'samples':>9}{'median s':>10}{'min s':>8}  target")
    for n_rbf in sorted(set(args.ansdmd) | set(args.nsdmd)):
        shape = grid_for(n_rbf)
        basis, data = timing_problem(cfg, shape)
        methods = [
            m for m, sizes in (("ansdmd", args.ansdmd), ("nsdmd", args.nsdmd)) if n_rbf in sizes
        ]
        for method, (med, runs, _) in time_fits(basis, data, methods, args.repeat).items():
            target = TARGETS.get((method, n_rbf))
            verdict = "" if target is None else f"< {target:g} s: {'yes' if med < target else 'NO'}"
            print(
                f"{method:<8}{n_rbf:>6}{f'{shape[0]}x{shape[1]}':>9}{data.n_samples:>9}"
                f"{med:>10.3f}{min(runs):>8.3f}  {verdict}",
                flush=True,
            )
    print(f"load average after: {os.getloadavg()[0]:.2f}")


if __name__ == "__main__":
    main()
