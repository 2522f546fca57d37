"""``pfnav plan --vehicle dubins --turning-radius R`` on random hill maps with an obstacle disc
on the start-goal line (issue 21): reached, refused as infeasible, solver failures.

Usage: ``python benchmarks/bench_car_obstacle.py [--seeds 0 1 2 3 4 5] [--turning-radius 0.5]
[--obstacle-radius 0.6] [--at 0.35] [--solve-via auto]``

Each world is the car suite's scenario of that seed (:func:`pfnav.workflow.random_scenarios.random_scenario`:
its hill map on 60 x 60 cells, start, goal and goal radius, without its obstacles) with one
obstacle disc centred on the start-goal line at the fraction ``--at`` of the way; the car is
planned by the library (:class:`pfnav.planning.Planner`, the command line's core) with its
defaults, a free start heading (the closed loop from every heading centre) and the given
turning radius. Prints one line per map (outcome, runs reached of run, ∫ b ds over fast
marching, seconds, the loss budgets used) and the counts.
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np

from pfnav.errors import InfeasibleProblemError, InputError
from pfnav.experiments.suite_cli import write_scenario_map
from pfnav.planning import Planner
from pfnav.workflow.random_scenarios import random_scenario
from pfnav.workflow.scenario import load_config
from pfnav.world.sets import Disc


def world(seed: int, radius: float, at: float):
    cfg = random_scenario("dubins", seed, load_config()["suite"])
    import tempfile
    from pathlib import Path

    with tempfile.TemporaryDirectory() as tmp:
        path = write_scenario_map(cfg, Path(tmp) / "map.npz")
        with np.load(path) as f:
            values, extent = f["traversability"].T, tuple(f["extent"])
    start = np.asarray(cfg["sets"]["initial"][0]["centre"], float)
    target = cfg["sets"]["target"]
    goal = np.asarray(target["centre"], float)
    obstacle = Disc(start + at * (goal - start), radius)
    return values, extent, start, goal, float(target["radius"]), obstacle


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--seeds", nargs="+", type=int, default=[0, 1, 2, 3, 4, 5])
    ap.add_argument("--turning-radius", type=float, default=0.5)
    ap.add_argument("--obstacle-radius", type=float, default=0.6)
    ap.add_argument("--at", type=float, default=0.35)
    ap.add_argument("--solve-via", default="auto")
    args = ap.parse_args(argv)
    counts = {"reached": 0, "not reached": 0, "refused": 0, "solver": 0}
    for seed in args.seeds:
        values, extent, start, goal, r_goal, obstacle = world(seed, args.obstacle_radius, args.at)
        planner = Planner(
            vehicle="dubins", turning_radius=args.turning_radius, solve_via=args.solve_via
        )
        t0 = time.perf_counter()
        try:
            plan = planner.plan(
                values, extent, start, goal, goal_radius=r_goal, obstacles=[obstacle]
            )
        except InputError as err:
            counts["refused"] += 1
            print(f"seed {seed}: refused: {err}", flush=True)
            continue
        except InfeasibleProblemError as err:
            counts["solver"] += 1
            print(f"seed {seed}: solver: {err}", flush=True)
            continue
        rec = plan.record()
        ok = plan.reached and not plan.collided
        counts["reached" if ok else "not reached"] += 1
        print(
            f"seed {seed}: {'reached' if ok else 'not reached'}, {rec['runs_reached']}/"
            f"{rec['n_runs']} headings, ratio {plan.baseline_ratio:.3f}, "
            f"{rec['solver']} {rec['solver_status']}, max curvature {rec['max_curvature']:.3f} "
            f"(bound {rec['curvature_bound']:g}), {time.perf_counter() - t0:.1f} s, "
            f"losses {json.dumps(rec['losses'])}",
            flush=True,
        )
    print(json.dumps(counts))


if __name__ == "__main__":
    main()
