"""``pfnav plan`` on maps of any size: seconds and peak memory per stage, and the cost model.

Usage::

    python benchmarks/bench_plan_map.py [--sizes 500 1000 2000 4000] [--rbf auto]
        [--baselines fast_marching grid_optimum none]
    python benchmarks/bench_plan_map.py --fit [--fit-rbf 10 15 20 25 30 40]

Sizes: for each n, an n x n elevation map (:func:`hill_elevation`: 12 seeded Gaussian hills
and pits and a faint ripple over [0, 10]^2 km-free units) is written to a temporary
``.npy`` and planned from (1, 1) to (9, 9) with ``python -m pfnav.cli plan --kind
elevation`` in a fresh process (so that each size's memory is its own), once per
``--baselines`` name (``pfnav plan --baseline``; default: the planner's default). The table has, per
stage of the plan's ``summary.json`` (``stages``), wall seconds, CPU seconds and the
process's peak resident memory, and the run's total wall seconds (the subprocess, Python
start-up and imports included) and peak (``peak_rss_mb``: the planner's process plus the
baseline search's own process when it ran beside the learning), and the baseline's
``∫ b ds`` beside pfnav's.

``--fit``: the cost model of ``--rbf auto`` (:data:`pfnav.planning.COST_MODELS`). For each
(vehicle, backend) of :data:`FIT_CASES` and each resolution, :func:`pfnav.planning.plan_to_goal`
on a 200 x 200 map; the CPU seconds of the resolution-dependent stages (snapshots,
operators, program, solve, closed loop) are fitted as ``a * P ** k`` (least squares in log-log)
and printed as the constants to paste into COST_MODELS.

Measured 2026-12-16 (``--sizes 500 1000 2000 4000``, default ``--rbf auto`` = 25 x 25
RBFs, A-NSDMD), the 2-core machine shared with other jobs, load average 7.6-9.5: wall
seconds are inflated 4-5x, read the CPU seconds. Per stage, wall s / CPU s:

=====================  ==========  ==========  ==========  ===========
stage                  500^2       1000^2      2000^2      4000^2
=====================  ==========  ==========  ==========  ===========
read                   0.04/0.01   0.07/0.01   0.50/0.12   2.49/0.62
features               0.20/0.04   0.81/0.16   2.91/0.66   13.2/3.48
reachability           0.02/0.00   0.05/0.01   0.18/0.03   0.68/0.16
snapshots              0.11/0.02   0.39/0.05   0.40/0.05   0.32/0.05
operators              6.91/1.64   10.2/1.62   5.96/0.94   7.78/1.70
program (min gamma)    10.4/2.22   12.1/2.25   14.3/2.24   17.1/2.82
solve                  13.0/2.88   14.6/3.08   21.0/3.33   19.9/3.52
closed_loop            16.5/3.09   14.3/2.79   17.6/3.93   14.9/3.06
grid optimum           1.35/0.27   11.6/1.22   48.1/6.61   137.5/33.3  (own process from 1000^2)
waited for it          0           0           0           77.5/0.00
total wall (process)   74.2        83.6        88.3        184.8
peak MB (with child)   220         436         766         2202
=====================  ==========  ==========  ==========  ===========

At 4000^2 the planner's own process spent about 15 CPU s in its stages and the grid
optimum's process (scikit-image ``MCP_Geometric``, 1.4 GB) 33 CPU s: the baseline search is
the critical path; the program's stages do not depend on the map's size.

That was with the grid-optimum baseline, then the only one. With the default baseline since
(``--baseline fast_marching``, pooled to 1000 cells a side), ``--sizes 1500 4000
--baselines fast_marching grid_optimum none`` at load 7.6-9.0: 4000^2 45.8 s wall, 23.2 CPU
s over both processes, peak 1228 MB, no wait for the baseline (1.85 CPU s), against 74.2 s,
38.9 CPU s, 2202 MB and a 31 s wait with ``grid_optimum`` (docs/benchmarks.md).

Writes nothing outside a temporary directory. Timings on a shared machine are inflated:
read the CPU seconds beside the wall seconds, and the load average printed with the table.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

EXTENT = (0.0, 10.0, 0.0, 10.0)
START, GOAL = (1.0, 1.0), (9.0, 9.0)
#: the stages whose cost grows with the resolution (the cost model's)
RESOLUTION_STAGES = ("snapshots", "operators", "program", "min_gamma", "solve", "closed_loop")
#: (vehicle, backend, solve path, resolutions) of --fit: the keys of COST_MODELS
FIT_CASES = (
    ("point", "upwind", "policy_iteration", (25, 50, 75, 100, 150, 200)),
    ("point", "ansdmd", "conic", (10, 15, 20, 25, 30, 40)),
    ("point", "upwind", "conic", (10, 15, 20, 25, 30, 40)),
    ("dubins", "upwind", "conic", (6, 8, 10, 12, 14)),
)


def hill_elevation(n: int, seed: int = 0) -> np.ndarray:
    """An ``(n, n)`` elevation grid (axis 0 along x1) over :data:`EXTENT`, built from
    separable factors (no ``n x n`` meshgrid): the same map at every ``n``."""
    x = np.linspace(EXTENT[0], EXTENT[1], n)
    rng = np.random.default_rng(seed)
    e = np.zeros((n, n))
    for _ in range(12):
        c = rng.uniform(0, 10, 2)
        s = rng.uniform(0.6, 2.0)
        a = rng.uniform(-1, 1)
        e += a * np.outer(
            np.exp(-((x - c[0]) ** 2) / (2 * s * s)), np.exp(-((x - c[1]) ** 2) / (2 * s * s))
        )
    e += 0.02 * np.outer(np.sin(7 * x), np.cos(5 * x))
    return e


def run_size(n: int, rbf: str, workdir: Path, baseline: str | None = None) -> dict:
    """Plan on the n x n map in a fresh ``python -m pfnav.cli`` process; its summary."""
    path = workdir / f"elevation_{n}.npy"
    np.save(path, hill_elevation(n), allow_pickle=False)  # orientation ij
    out = workdir / f"plan_{n}_{baseline or 'default'}"
    argv = [sys.executable, "-m", "pfnav.cli", "plan", "--terrain", str(path)]
    argv += ["--kind", "elevation", "--orientation", "ij", "--extent", *map(str, EXTENT)]
    argv += ["--start", *map(str, START), "--goal", *map(str, GOAL), "--rbf", rbf]
    argv += ["--out", str(out), "--quiet"] + (["--baseline", baseline] if baseline else [])
    t0, cpu0 = time.perf_counter(), cpu_of_children()
    res = subprocess.run(argv, capture_output=True, text=True, check=False)
    wall = time.perf_counter() - t0
    path.unlink()
    if res.returncode not in (0, 1):
        raise SystemExit(f"pfnav plan failed on {n} x {n}: {res.stderr.strip()}")
    summary = json.loads((out / "summary.json").read_text())
    return {"n": n, "wall": wall, "cpu": cpu_of_children() - cpu0, **summary}


def cpu_of_children() -> float:
    """CPU seconds (user + system) of this process's finished children."""
    t = os.times()
    return t.children_user + t.children_system


def print_sizes(rows: list[dict]) -> None:
    names = []
    for r in rows:
        names += [k for k in r["stages"] if k not in names]
    print(f"load average {os.getloadavg()[0]:.2f} {os.getloadavg()[1]:.2f}")
    print("per stage: wall s / CPU s / process peak MB")
    head = f"{'stage':<22}" + "".join(f"{str(r['n']) + '^2':>22}" for r in rows)
    head += "\n" + f"{'baseline':<22}" + "".join(f"{r['baseline']['name']:>22}" for r in rows)
    print(head)
    for name in names:
        cells = []
        for r in rows:
            st = r["stages"].get(name)
            cells.append(
                "-"
                if st is None
                else f"{st['seconds']:.2f}/{st['cpu_seconds']:.2f}/{st['peak_rss_mb']:.0f}"
            )
        print(f"{name:<22}" + "".join(f"{c:>22}" for c in cells))
    print(f"{'RBFs':<22}" + "".join(f"{'x'.join(map(str, r['basis_shape'])):>22}" for r in rows))
    print(f"{'total wall s':<22}" + "".join(f"{r['wall']:>22.1f}" for r in rows))
    print(f"{'total CPU s (all procs)':<22}" + "".join(f"{r['cpu']:>22.1f}" for r in rows))
    cpu = [sum(st["cpu_seconds"] for st in r["stages"].values()) for r in rows]
    print(f"{'sum of stage CPU s':<22}" + "".join(f"{c:>22.1f}" for c in cpu))
    print(f"{'peak MB':<22}" + "".join(f"{r['peak_rss_mb']:>22.0f}" for r in rows))
    print(f"{'reached':<22}" + "".join(f"{str(r['reached']):>22}" for r in rows))
    print(f"{'pfnav int b ds':<22}" + "".join(f"{r['traversability']:>22.4f}" for r in rows))
    base = [r["baseline"].get("traversability") for r in rows]
    print(
        f"{'baseline int b ds':<22}"
        + "".join(f"{'-' if b is None else f'{b:.4f}':>22}" for b in base)
    )


def fit(rbfs_point, n: int = 200) -> None:
    from pfnav.maps.grids import traversability_from_elevation
    from pfnav.planning import PlanSettings, plan_to_goal

    values = traversability_from_elevation(hill_elevation(n), EXTENT)
    print(f"load average {os.getloadavg()[0]:.2f}; map {n} x {n}")
    for vehicle, operators, via, rbfs in FIT_CASES:
        if vehicle == "point" and rbfs_point:
            rbfs = tuple(rbfs_point)
        sizes, cpu = [], []
        for n_rbf in rbfs:
            settings = PlanSettings(
                n_rbf=n_rbf, vehicle=vehicle, operators=operators, solve_via=via, baseline="none"
            )
            plan, _ = plan_to_goal(values, EXTENT, START, GOAL, settings=settings, log=None)
            c = sum(plan.stages[k]["cpu_seconds"] for k in RESOLUTION_STAGES if k in plan.stages)
            w = sum(plan.stages[k]["seconds"] for k in RESOLUTION_STAGES if k in plan.stages)
            p = int(np.prod(plan.basis_shape))
            sizes.append(p)
            cpu.append(c)
            print(
                f"  {vehicle:>6} {operators:>6} {via:>16} P={p:>6}  CPU {c:7.2f} s  wall {w:7.2f} s  "
                f"reached {plan.reached}",
                flush=True,
            )
        k, log_a = np.polyfit(np.log(sizes), np.log(cpu), 1)
        print(
            f'    ("{vehicle}", "{operators}", "{via}"): ({np.exp(log_a):.4g}, {k:.3f}),',
            flush=True,
        )


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", nargs="+", type=int, default=[500, 1000, 2000, 4000])
    ap.add_argument("--rbf", default="auto")
    ap.add_argument(
        "--baselines", nargs="+", default=[None], help="pfnav plan --baseline names to run"
    )
    ap.add_argument("--fit", action="store_true", help="fit the cost model of --rbf auto")
    ap.add_argument("--fit-rbf", nargs="+", type=int, default=None)
    args = ap.parse_args(argv)
    if args.fit:
        fit(args.fit_rbf)
        return
    with tempfile.TemporaryDirectory(prefix="bench_plan_map.") as tmp:
        rows = []
        for n in args.sizes:
            for baseline in args.baselines:
                rows.append(run_size(n, args.rbf, Path(tmp), baseline))
                print(
                    f"{n} x {n}, baseline {rows[-1]['baseline']['name']}: "
                    f"{rows[-1]['wall']:.1f} s wall, {rows[-1]['cpu']:.1f} s CPU",
                    file=sys.stderr,
                    flush=True,
                )
        print_sizes(rows)


if __name__ == "__main__":
    main()
