"""Updates of a plan on a fitted 100 x 100 point model against plans from nothing.

Usage::

    python benchmarks/bench_replan.py [--rbf 100] [--tiles 20] [--points 5] [--seed 0]

The map: the seeded hill elevation of ``bench_plan_map.py`` (12 Gaussian hills and pits
and a ripple over [0, 10]^2 m) on 100 x 100 cells, b from its elevation, slope and
roughness as ``pfnav plan --kind elevation`` computes it. One model is fitted
(:meth:`pfnav.planning.Planner.fit`, ``--rbf`` centres a side) and one plan made from
(1, 1) to (9, 9). Then, each from that plan (:meth:`Planner.replan`):

(a) a new goal (``--points`` random goals), (b) a new start (``--points`` random starts),
(c) a changed 10 x 10-cell tile of b (``--tiles`` random tiles: the cells times a random
    factor in [1.5, 4] plus 0.2),

and, for each, the plan from nothing on the changed task with the same fitted model
(:meth:`Planner.plan`: the operators reused, the program solved cold). Per case the
table gives the median and largest seconds of the update and of the cold plan: in all,
and up to the certified solution (everything but the closed loop and the baseline: the
program, the smallest feasible gamma and the solve with its duality gap), the median
sparse LUs of the budgeted solve (update / cold) and of the update's smallest-gamma MDP
(a new goal starts it from nothing: that row is the cold count), and the largest relative
difference of the objective between the two. The
model's fit (snapshots and operators) is printed once: a plan from nothing *without* a
model costs that on top.

Timings on a shared machine are inflated: the load average is printed with the table.
Writes nothing.

Measured: docs/benchmarks.md (section "Updates of a fitted model").
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

from bench_plan_map import EXTENT, GOAL, START, hill_elevation  # noqa: E402

from pfnav.maps.grids import traversability_from_elevation  # noqa: E402
from pfnav.planning import Planner  # noqa: E402

TILE = 10
#: stages outside the certified solution
AFTER = ("closed_loop", "baseline", "baseline_wait", "baseline_process")


def certified_seconds(total: float, stages: dict) -> float:
    """Seconds up to the certified solution: the total less the closed loop and baseline."""
    return total - sum(stages.get(k, 0.0) for k in AFTER)


def _stage_seconds(plan) -> dict:
    return {k: v["seconds"] for k, v in plan.stages.items()}


def measure(planner, base, values, change: dict, task: dict) -> dict:
    """One update and the plan from nothing on the same changed task."""
    t0 = time.perf_counter()
    update = planner.replan(base, **change)
    t_update = time.perf_counter() - t0
    t0 = time.perf_counter()
    cold = planner.plan(values, EXTENT, task["start"], task["goal"], goal_radius=base.goal_radius)
    t_cold = time.perf_counter() - t0
    rec = update.updates[-1]
    return {
        "update": t_update,
        "update_certified": certified_seconds(t_update, rec["seconds_per_stage"]),
        "cold": t_cold,
        "cold_certified": certified_seconds(t_cold, _stage_seconds(cold)),
        "update_lus": rec["iterations"]["solve"],
        "update_min_lus": rec["iterations"]["min_gamma"],
        "cold_lus": cold.solution.timings["iterations"],
        "objective_diff": abs(update.solution.objective / cold.solution.objective - 1),
        "reached": bool(update.reached and cold.reached),
    }


def free_point(rng, base, far_from):
    """A random point in [0.5, 9.5]^2 at least 3 m from ``far_from``."""
    while True:
        p = rng.uniform(0.5, 9.5, 2)
        if np.linalg.norm(p - np.asarray(far_from)) > max(3.0, 2 * base.goal_radius):
            return tuple(float(x) for x in p)


def cases(rng, base, b, n_points: int, n_tiles: int):
    """``(name, change, values, task)`` of every case."""
    out = []
    for _ in range(n_points):
        g = free_point(rng, base, START)
        out.append(("new goal", {"goal": g}, b, {"start": START, "goal": g}))
    for _ in range(n_points):
        s = free_point(rng, base, GOAL)
        out.append(("new start", {"start": s}, b, {"start": s, "goal": GOAL}))
    n = b.shape[0]
    for _ in range(n_tiles):
        i, j = rng.integers(0, n - TILE, 2)
        tile = b[i : i + TILE, j : j + TILE] * rng.uniform(1.5, 4.0) + 0.2
        changed = b.copy()
        changed[i : i + TILE, j : j + TILE] = tile
        window = (int(i), int(i + TILE), int(j), int(j + TILE))
        out.append(
            (
                "10 x 10 tile",
                {"window": window, "values": tile},
                changed,
                {"start": START, "goal": GOAL},
            )
        )
    return out


def table(rows: list[tuple[str, dict]]) -> str:
    lines = [
        f"{'case':<14}{'n':>3}  {'update s (median/max)':>22}  {'certified':>13}  "
        f"{'cold s':>13}  {'certified':>13}  {'solve LUs':>10}  {'min-g LUs':>9}  "
        f"{'max |d obj|':>11}"
    ]
    for name in dict.fromkeys(n for n, _ in rows):
        rs = [r for n, r in rows if n == name]

        def mm(key, rs=rs):
            x = np.array([r[key] for r in rs])
            return f"{np.median(x):.3f}/{x.max():.3f}"

        lus = f"{np.median([r['update_lus'] for r in rs]):.0f}/{np.median([r['cold_lus'] for r in rs]):.0f}"
        min_lus = f"{np.median([r['update_min_lus'] for r in rs]):.0f}"
        diff = max(r["objective_diff"] for r in rs)
        lines.append(
            f"{name:<14}{len(rs):>3}  {mm('update'):>22}  {mm('update_certified'):>13}  "
            f"{mm('cold'):>13}  {mm('cold_certified'):>13}  {lus:>10}  {min_lus:>9}  {diff:>11.1e}"
        )
    return "\n".join(lines)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rbf", type=int, default=100)
    parser.add_argument("--tiles", type=int, default=20)
    parser.add_argument("--points", type=int, default=5)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args(argv)
    b = traversability_from_elevation(hill_elevation(100), EXTENT)
    load0 = os.getloadavg()
    t0 = time.perf_counter()
    planner = Planner(n_rbf=args.rbf).fit(EXTENT)
    fit = time.perf_counter() - t0
    t0 = time.perf_counter()
    base = planner.plan(b, EXTENT, START, GOAL)
    t_base = time.perf_counter() - t0
    print(
        f"model: {' x '.join(map(str, base.basis_shape))} RBFs, fit {fit:.2f} s; first plan "
        f"{t_base:.2f} s ({base.solution.timings['iterations']} LUs), reached {base.reached}"
    )
    rng = np.random.default_rng(args.seed)
    rows = []
    for name, change, values, task in cases(rng, base, b, args.points, args.tiles):
        rows.append((name, measure(planner, base, values, change, task)))
    print(table(rows))
    failed = sum(not r["reached"] for _, r in rows)
    load1 = os.getloadavg()
    print(f"closed loops that did not reach (update or cold): {failed}")
    print(
        f"load average before {', '.join(f'{x:.2f}' for x in load0)}, after "
        f"{', '.join(f'{x:.2f}' for x in load1)} ({os.cpu_count()} cores)"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
