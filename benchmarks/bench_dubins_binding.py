"""Example 2 with a binding budget (issue 21 item 2): the car's chain by policy iteration,
gamma = factor x the smallest feasible gamma, the value feedback; scored by the OMPL
comparison's metric.

Usage: ``python benchmarks/bench_dubins_binding.py [--factor 1.01] [--runs dubins
dubins_curvature] [--shape 18 18 8] [--samples-per-rbf 39] [--traversability-per distance]
[--time-weight 0.05] [--program obstacle_layers=0 ...] [--json out.json]``

Each run is the config's ``dubins`` / ``dubins_curvature`` (its map, sets, 200 seeded
starts, obstacle margin, curvature) with ``program.gamma: null``, ``gamma_over_min:
factor``, ``solver_options: {via: policy_iteration}`` and ``simulation.feedback: value``,
(``--traversability-per distance``: the gamma row per distance,
:mod:`pfnav.program.gamma_row`; ``--program KEY=VALUE``: any other program key, the value
read as YAML) through the generic pipeline (``pfnav.workflow.pipeline.run_experiment``) in a fresh temporary
folder (``dubins_curvature`` reuses the ``dubins`` run's snapshots and operators, as the
workflow does). Every closed loop is scored by
:func:`pfnav.experiments.dubins_planners.pfnav_per_start` (``∫ b ds`` on the exact map,
collisions against Xu5 itself, a failed start counts as ``inf``), so the median compares
with the OMPL rows of ``figures/table_dubins_planners.csv`` (BIT* 5 s: 0.466 / 0.742).
Prints one line per run: reached, collided, median ∫ b ds, its ratio to BIT* 5 s, max
curvature, the smallest feasible gamma, the solve's and the closed loop's seconds.
"""

from __future__ import annotations

import argparse
import copy
import json
import tempfile
import time
from pathlib import Path

import numpy as np
import pandas as pd
import yaml

from pfnav.experiments.dubins_planners import pfnav_per_start
from pfnav.workflow.pipeline import run_experiment
from pfnav.workflow.scenario import load_config

#: BIT*'s median ∫ b ds at 5 CPU s per start (figures/table_dubins_planners.csv)
TABLE = Path(__file__).resolve().parents[1] / "figures" / "table_dubins_planners.csv"


def bitstar(run: str) -> float:
    t = pd.read_csv(TABLE)
    row = t[(t["run"] == run) & (t["planner"] == "bitstar") & (t["budget"] == 5)]
    return float(row["median_int_b_ds"].iloc[0])


def run_config(
    cfg: dict,
    run: str,
    factor: float,
    shape,
    samples_per_rbf,
    per="time",
    time_weight=None,
    program=None,
) -> dict:
    c = copy.deepcopy(cfg[run])
    c["program"].update(
        gamma=None, gamma_over_min=factor, solver_options={"via": "policy_iteration"}
    )
    if per != "time":
        c["program"]["traversability_per"] = per
        if time_weight is not None:
            c["program"]["time_weight"] = time_weight
    c["program"].update(program or {})
    c["simulation"]["feedback"] = "value"
    if shape is not None:
        c["basis"]["shape"] = list(shape)
    n_basis = int(np.prod(c["basis"]["shape"]))
    if samples_per_rbf is not None:
        c["data"]["n_samples"] = int(samples_per_rbf * n_basis)
    return c


def main(argv=None) -> list[dict]:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--factor", type=float, default=1.01)
    ap.add_argument("--runs", nargs="+", default=["dubins", "dubins_curvature"])
    ap.add_argument("--shape", nargs=3, type=int, default=None)
    ap.add_argument("--samples-per-rbf", type=float, default=None)
    ap.add_argument("--traversability-per", choices=("time", "distance"), default="time")
    ap.add_argument("--time-weight", type=float, default=None)
    ap.add_argument("--program", nargs="*", default=[], metavar="KEY=VALUE")
    ap.add_argument("--json", default=None)
    args = ap.parse_args(argv)
    program = {}
    for item in args.program:
        key, sep, value = item.partition("=")
        if not sep:
            raise SystemExit(f"--program {item!r}; expected KEY=VALUE")
        program[key] = yaml.safe_load(value)
    cfg = load_config()
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for run in args.runs:
            c = run_config(
                cfg,
                run,
                args.factor,
                args.shape,
                args.samples_per_rbf,
                args.traversability_per,
                args.time_weight,
                program,
            )
            out = Path(tmp) / run
            scene = None if c.get("scene_from") is None else Path(tmp) / c["scene_from"]
            t0, c0 = time.perf_counter(), time.process_time()
            summary = run_experiment(c, out, run, scene_dir=scene)
            wall, cpu = time.perf_counter() - t0, time.process_time() - c0
            per = pfnav_per_start(c, out, float(cfg["dubins_planners"]["metric_step"]))
            ok = per["reached"].to_numpy(bool) & ~per["collided"].to_numpy(bool)
            cost = np.where(ok, per["int_b_ds"].to_numpy(float), np.inf)
            sol = json.loads((out / "solution.json").read_text())
            median = float(np.median(cost))
            row = {
                "run": run,
                "factor": args.factor,
                "traversability_per": args.traversability_per,
                "time_weight": c["program"].get("time_weight"),
                "program": program,
                "basis_shape": c["basis"]["shape"],
                "n_starts": len(per),
                "reached": int(per["reached"].sum()),
                "collided": int(per["collided"].sum()),
                "median_int_b_ds": median,
                "over_bitstar_5s": median / bitstar(run),
                "max_curvature": float(np.nanmax(per["max_curvature"])),
                "curvature_bound": None
                if c["program"].get("curvature") is None
                else 1.0 / float(c["program"]["curvature"]),
                "gamma": sol["gamma"],
                "min_gamma": sol["min_gamma"],
                "predicted": summary["traversability_predicted"],
                "simulated": summary["traversability_simulated"],
                "median_length": float(np.median(per["length"])),
                "solve_seconds": sol["seconds"],
                "simulate_seconds": summary["seconds"].get("simulate"),
                "run_wall_seconds": wall,
                "run_cpu_seconds": cpu,
            }
            rows.append(row)
            print(json.dumps(row), flush=True)
    if args.json:
        Path(args.json).write_text(json.dumps(rows, indent=1))
    return rows


if __name__ == "__main__":
    main()
