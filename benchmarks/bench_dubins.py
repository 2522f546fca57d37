"""Seconds per stage of Example 2 (the Dubins car), end to end, and its acceptance numbers.

Usage: ``python benchmarks/bench_dubins.py [--runs dubins dubins_curvature] [--seeds 1 2 3 4]
[--ansdmd]``

Each run goes through the generic pipeline (``pfnav.workflow.pipeline.run_experiment``) in a fresh
temporary folder with the full config of config/config.yaml: snapshots, operators (upwind
Markov chain), solve, closed loop (200 starts). Target (issue 10): data through simulation
under 10 s on this 2-core machine (issue 3's was 60 s). Wall time includes writing the
artefacts; the stage times are those the pipeline records; CPU seconds (per stage, from the
pipeline's profile, and of the whole run, ``time.process_time``) and the load average are
printed beside them, since wall time on the shared machine is inflated by other jobs.

Two measurements per run, labelled:

``full run``
    the run as the workflow makes it. For ``dubins`` (``compare_unconstrained: true``) its
    solve stage holds two solves (the plan, and the one without gamma that Fig. 3 compares
    it with) and its simulate stage two closed loops.
``plan``
    the plan alone, end to end: the same config with ``compare_unconstrained`` off, in
    another fresh folder (data -> operators -> the one solve -> the one closed loop).
    This is what issue 10's target is about. A run without the comparison
    (``dubins_curvature``) is its own plan and is measured once.

``--seeds``: after each run, the closed loop again from other start samples (the solution
is reused), to show how much the reach / collision numbers depend on the starts drawn.
``--ansdmd``: the same Example 2 with the paper's A-NSDMD operators and the A-NSDMD
program (same basis, data, sets and map) for comparison (slow: about a minute).
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time

import numpy as np

from pfnav.control.feedback import FeedbackData
from pfnav.experiments.dubins import RUNS, done_criteria
from pfnav.workflow.pipeline import artefacts, run_closed_loop, run_experiment
from pfnav.workflow.scenario import Scenario, load_config, merge

TARGET_SECONDS = 10.0  # issue 10, item 6 (issue 3's was 60 s)
#: the A-NSDMD variant of ``dubins``: the program keys of Example 1 (pfnav.program.problem)
ANSDMD = {
    "operators": {"method": "ansdmd", "regularization": 0.0, "drop_tolerance": 1.0e-3},
    "program": {
        "boundary_layers": 2,
        "obstacle_layers": None,
        "collision_budget": None,
        "leak_budget": None,
        "loss_penalty": None,
        "solver_options": None,
        "compare_unconstrained": False,
    },
}


def _strip_none(d: dict) -> dict:
    return {
        k: (_strip_none(v) if isinstance(v, dict) else v) for k, v in d.items() if v is not None
    }


def cpu_line(s: dict, cpu: float) -> str:
    """CPU seconds per stage (the pipeline's profile) and of the whole run."""
    stages = s.get("stages") or {}
    parts = [
        f"{k} {stages[k]['cpu_seconds']:.2f}"
        for k in ("snapshots", "operators", "solution", "simulation")
        if stages.get(k) and "cpu_seconds" in stages[k]
    ]
    return (
        f"{'':<17} CPU {', '.join(parts)}; run {cpu:.2f} s, load average {os.getloadavg()[0]:.2f}"
    )


def timed_run(cfg: dict, results_dir, name: str) -> tuple[dict, float, float]:
    """``run_experiment`` into an empty folder: (summary, wall s, CPU s)."""
    t0, c0 = time.perf_counter(), time.process_time()
    s = run_experiment(cfg, results_dir, name)
    return s, time.perf_counter() - t0, time.process_time() - c0


def line(name: str, s: dict, wall: float, plan: bool = True) -> str:
    """Stage seconds and outcomes; the 10 s target is checked for a plan only."""
    sec = s["seconds"]
    target = f" ({'<' if wall < TARGET_SECONDS else 'NOT <'} {TARGET_SECONDS:g} s)" if plan else ""
    curv = (
        f", max curvature {s['max_curvature']:.6f} <= {s['curvature_bound']:g}"
        if s.get("curvature_bound") is not None
        else ""
    )
    return (
        f"{name:<17} snapshots {sec['snapshots']:6.2f}  operators {sec['operators']:6.2f}  "
        f"solve {sec['solve']:6.2f}  simulate {sec['simulate']:6.2f}  total {sec['total']:6.2f}  "
        f"wall {wall:6.2f} s{target}\n"
        f"{'':<17} reached {s['n_reached']}/{s['n_trajectories']}, collided {s['n_collided']}, "
        f"left X {s['n_left_domain']}, max |u| {s['max_abs_u']:.4f}{curv}, int b dt "
        f"{s['traversability_simulated']:.4f} simulated vs {s['traversability_predicted']:.4f} "
        f"predicted ({100 * s['traversability_relative_error']:.1f} %)"
    )


def reseed(cfg: dict, name: str, results_dir, seeds) -> None:
    sc = Scenario.from_config(cfg, name)
    with np.load(artefacts(results_dir)["solution"]) as f:
        data = FeedbackData.from_arrays(dict(f))
    for seed in seeds:
        res = run_closed_loop(merge(cfg, {"simulation": {"seed": seed}}), sc, data)
        s = res.summary()
        print(
            f"{'':<17} starts seed {seed}: reached {s['n_reached']}/{s['n_trajectories']}, "
            f"collided {s['n_collided']}, left X {s['n_left_domain']}, int b dt "
            f"{s['traversability_simulated']:.4f}",
            flush=True,
        )


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", nargs="*", default=list(RUNS), choices=list(RUNS))
    parser.add_argument("--seeds", type=int, nargs="*", default=[])
    parser.add_argument("--ansdmd", action="store_true")
    args = parser.parse_args(argv)
    print(f"{os.cpu_count()} cores; load average before: {os.getloadavg()[0]:.2f}", flush=True)
    jobs = [(name, load_config(experiment=name)) for name in args.runs]
    if args.ansdmd:
        base = load_config(experiment="dubins")
        jobs.append(("dubins (A-NSDMD)", _strip_none(merge(base, ANSDMD))))
    with tempfile.TemporaryDirectory(prefix="pfnav-bench-dubins-") as tmp:
        for name, cfg in jobs:
            results_dir = os.path.join(
                tmp, name.split()[0] + ("_ansdmd" if "A-NSDMD" in name else "")
            )
            compares = bool(cfg["program"].get("compare_unconstrained", False))
            s, wall, cpu = timed_run(cfg, results_dir, name)
            label = (
                "full run: the plan + the comparison solve and closed loop" if compares else "plan"
            )
            print(f"{name} ({label})", flush=True)
            print(line(name, s, wall, plan=not compares), flush=True)
            print(cpu_line(s, cpu), flush=True)
            if compares:
                plan_cfg = merge(cfg, {"program": {"compare_unconstrained": False}})
                plan, plan_wall, plan_cpu = timed_run(plan_cfg, results_dir + "_plan", name)
                print(f"{name} (plan: the same config without the comparison solve)", flush=True)
                print(line(name, plan, plan_wall), flush=True)
                print(cpu_line(plan, plan_cpu), flush=True)
            if "A-NSDMD" not in name:
                failed = [k for k, ok in done_criteria(s).items() if not ok]
                print(
                    f"{'':<17} issue 3 criteria: {'all met' if not failed else 'FAILED ' + ', '.join(failed)}"
                )
            if args.seeds:
                reseed(cfg, name, results_dir, args.seeds)
    print(f"load average after: {os.getloadavg()[0]:.2f}")


if __name__ == "__main__":
    main()
