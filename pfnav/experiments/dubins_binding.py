"""Example 2's car with the planning objective that binds (issue 21), against OMPL's BIT*.

The paper's setting (``program.gamma: 0.7``, Clarabel, the ratio law; the config's
``dubins`` and ``dubins_curvature``) gives a budget that a fast car meets on a costly
route. A *binding* case runs the same run (its map, sets, 200 seeded starts, obstacle
margin, curvature) as ``pfnav plan`` plans its car: every program key and the feedback are
the planning core's (:func:`pfnav.planning.methods.pipeline_defaults`: the chain's program
by policy iteration, ``gamma`` = ``gamma_over_min`` x its smallest feasible gamma, the
core's layers, row and loss budgets, the value feedback;
:func:`pfnav.workflow.names.dubins_binding_config`), at one basis shape (``x, y, heading``
centres), with ``samples_per_rbf`` snapshots per centre.

Stages (Snakemake rules in ``workflow/rules/dubins_planners.smk``):

1. :func:`run_case`, one per basis shape: both runs through the generic pipeline
   (:func:`pfnav.workflow.pipeline.run_experiment`; ``dubins_curvature`` reuses the
   ``dubins`` case's snapshots and operators, as the workflow does), every closed loop scored
   by the OMPL comparison's metric (:func:`pfnav.experiments.dubins_planners.pfnav_per_start`).
   Writes each run's ``summary.json``, ``solution.json``, ``metrics.csv`` and
   ``trajectories.npz`` into ``<case>/<run>/`` and a ``case.json`` of the scores.
2. :func:`convergence_table` / :func:`fig_convergence`: median ∫ b ds over BIT*'s (at the
   largest OMPL budget) against the number of centres, per run.

The table shape's case also gives the ``pfnav_binding`` rows of
``figures/table_dubins_planners.csv`` (:func:`pfnav.experiments.dubins_planners.planner_table`).
"""

from __future__ import annotations

import math
import os
import shutil
import tempfile
from collections.abc import Mapping, Sequence
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd

from pfnav.errors import InputError
from pfnav.experiments.dubins_planners import pfnav_per_start
from pfnav.io import atomic_path, read_json, write_json_atomic
from pfnav.workflow.names import DUBINS_BINDING_KEPT, dubins_binding_config
from pfnav.workflow.names import DUBINS_RUNS as RUNS
from pfnav.workflow.pipeline import artefacts, run_experiment
from pfnav.workflow.plotting import save_figure

CONVERGENCE_COLUMNS = (
    "run",
    "basis_shape",
    "n_centres",
    "n_starts",
    "n_reached",
    "n_collided",
    "median_int_b_ds",
    "bitstar_median_int_b_ds",
    "over_bitstar",
    "min_gamma",
    "gamma",
    "solve_seconds",
    "simulate_seconds",
    "total_seconds",
    "peak_rss_mb",
    "refused",
)


def shape_name(shape: Sequence[int]) -> str:
    """``[36, 36, 16]`` -> ``"36x36x16"`` (a case's folder and wildcard)."""
    shape = [int(n) for n in shape]
    if len(shape) != 3 or min(shape) < 2:
        raise InputError(f"basis shape {shape!r}; expected three integers >= 2 (x, y, heading)")
    return "x".join(str(n) for n in shape)


def parse_shape(name: str) -> list[int]:
    """``"36x36x16"`` -> ``[36, 36, 16]``."""
    try:
        shape = [int(p) for p in str(name).split("x")]
    except ValueError:
        shape = []
    if len(shape) != 3 or min(shape) < 2:
        raise InputError(f"basis shape {name!r}; expected three integers >= 2, e.g. '36x36x16'")
    return shape


def finite_or_none(x) -> float | None:
    x = float(x)
    return x if math.isfinite(x) else None


def case_sections(config: Mapping, shape: Sequence[int]) -> dict:
    """The config a case reads: each run's binding config and the metric step."""
    return {
        "runs": {run: dubins_binding_config(config, run, shape) for run in RUNS},
        "metric_step": float(config["dubins_planners"]["metric_step"]),
    }


def run_case(sections: Mapping, case_dir, progress=print) -> dict:
    """Run both runs of one case (:func:`case_sections`) and score them; see the module
    docstring. Returns the ``case.json`` record (per run: reached, collided, median ∫ b ds,
    smallest gamma, seconds and peak memory per stage).

    A run the program refuses by name (:class:`InputError`, e.g. a fixed loss budget below
    what the smallest-gamma point loses) is recorded as ``refused`` with the message and no artefacts; any
    other error fails the case. The runs execute in a temporary folder; the kept artefacts
    are moved into ``case_dir`` only when the case is done (a failed case leaves nothing
    behind).
    """
    case_dir = Path(case_dir)
    case_dir.parent.mkdir(parents=True, exist_ok=True)
    record = {}
    with tempfile.TemporaryDirectory(dir=case_dir.parent, prefix=f".{case_dir.name}.") as tmp:
        for run in RUNS:
            cfg = sections["runs"][run]
            out = Path(tmp) / run
            owner = cfg.get("scene_from")
            scene = None if owner is None else Path(tmp) / owner
            progress(f"[dubins_binding] {case_dir.name} {run}: basis {cfg['basis']['shape']}")
            try:
                summary = run_experiment(cfg, out, run, scene_dir=scene)
            except InputError as e:  # refused by name: recorded, not a failed case
                progress(f"[dubins_binding] {case_dir.name} {run}: refused: {e}")
                record[run] = refused_record(cfg, str(e))
                continue
            per = pfnav_per_start(cfg, out, float(sections["metric_step"]))
            ok = per["reached"].to_numpy(bool) & ~per["collided"].to_numpy(bool)
            cost = np.where(ok, per["int_b_ds"].to_numpy(float), np.inf)
            sol = read_json(artefacts(out)["solution_json"])
            stages = summary.get("stages", {})
            peak = max(
                (float(s["peak_rss_mb"]) for s in stages.values() if s and "peak_rss_mb" in s),
                default=math.nan,
            )
            record[run] = {
                "basis_shape": [int(n) for n in cfg["basis"]["shape"]],
                "n_starts": int(len(per)),
                "n_reached": int(per["reached"].sum()),
                "n_collided": int(per["collided"].sum()),
                "median_int_b_ds": float(np.median(cost)),
                # inf (JSON null) where the car turns on the spot
                "max_curvature": finite_or_none(np.nanmax(per["max_curvature"])),
                "gamma": sol["gamma"],
                "min_gamma": sol["min_gamma"],
                "status": sol["solution"]["status"],
                "predicted_int_b_dt": summary["traversability_predicted"],
                "simulated_int_b_dt": summary["traversability_simulated"],
                "mean_path_length": summary["mean_path_length"],
                "seconds": summary["seconds"],
                "peak_rss_mb": peak,
            }
        write_json_atomic(Path(tmp) / "case.json", record)
        staged = Path(tmp) / "staged"
        for run in RUNS:
            (staged / run).mkdir(parents=True)
            if "refused" in record[run]:
                continue
            for name in DUBINS_BINDING_KEPT:  # the snapshots and operators stay behind
                shutil.move(Path(tmp) / run / name, staged / run / name)
        shutil.move(Path(tmp) / "case.json", staged / "case.json")
        if case_dir.exists():
            shutil.rmtree(case_dir)
        os.replace(staged, case_dir)
    return record


def refused_record(cfg: dict, message: str) -> dict:
    """The ``case.json`` entry of a run the program refused: no start reached."""
    return {
        "basis_shape": [int(n) for n in cfg["basis"]["shape"]],
        "n_starts": int(cfg["simulation"]["n_trajectories"]),
        "n_reached": 0,
        "n_collided": 0,
        "median_int_b_ds": None,
        "refused": message,
    }


# -- convergence -----------------------------------------------------------------------------
def bitstar_medians(table: pd.DataFrame, planner: str = "bitstar") -> dict:
    """Per run, the median ∫ b ds of ``planner`` at its largest budget in the planners'
    table (``figures/table_dubins_planners.csv``), and that budget."""
    out = {}
    for run in RUNS:
        rows = table[(table["run"] == run) & (table["planner"] == planner)]
        if rows.empty:
            raise InputError(f"the planners' table has no {planner!r} row for run {run!r}")
        best = rows.loc[rows["budget"].idxmax()]
        out[run] = (float(best["median_int_b_ds"]), float(best["budget"]))
    return out


def convergence_table(cases: Mapping, planners_table: pd.DataFrame) -> pd.DataFrame:
    """One row per (run, case): ``cases`` maps a shape name to its ``case.json``."""
    ref = bitstar_medians(planners_table)
    rows = []
    for name, path in cases.items():
        rec = read_json(path)
        for run in RUNS:
            r = rec[run]
            shape = r["basis_shape"]
            if shape_name(shape) != name:
                raise InputError(f"{path}: basis shape {shape}; expected the case's {name}")
            s = r.get("seconds") or {}
            median = math.inf if r["median_int_b_ds"] is None else r["median_int_b_ds"]
            rows.append(
                {
                    "run": run,
                    "basis_shape": name,
                    "n_centres": int(math.prod(shape)),
                    "n_starts": r["n_starts"],
                    "n_reached": r["n_reached"],
                    "n_collided": r["n_collided"],
                    "median_int_b_ds": median,
                    "bitstar_median_int_b_ds": ref[run][0],
                    "over_bitstar": median / ref[run][0],
                    "min_gamma": r.get("min_gamma"),
                    "gamma": r.get("gamma"),
                    "solve_seconds": s.get("solve", math.nan),
                    "simulate_seconds": s.get("simulate", math.nan),
                    "total_seconds": s.get("total", math.nan),
                    "peak_rss_mb": r.get("peak_rss_mb", math.nan),
                    "refused": r.get("refused", ""),
                }
            )
    table = pd.DataFrame(rows, columns=list(CONVERGENCE_COLUMNS))
    return table.sort_values(["run", "n_centres", "basis_shape"], kind="stable").reset_index(
        drop=True
    )


def save_convergence_table(cases, planners_csv, out) -> pd.DataFrame:
    table = convergence_table(cases, pd.read_csv(planners_csv))
    with atomic_path(out, ".csv") as tmp:
        table.to_csv(tmp, index=False, float_format="%.6g")
    return table


def fig_convergence(
    table: pd.DataFrame, planners_table: pd.DataFrame, target: float, paper_centres: Mapping
):
    """Median ∫ b ds over BIT*'s against the number of centres, one line per run and
    heading count, the paper-setting pfnav row (``paper_centres[run]`` centres) as a
    marker, the target ratio dashed."""
    ref = bitstar_medians(planners_table)
    runs = [r for r in RUNS if r in set(table["run"])]
    fig, axes = plt.subplots(1, len(runs), figsize=(6.0 * len(runs), 4.4), squeeze=False)
    for ax, run in zip(axes[0], runs, strict=True):
        rows = table[table["run"] == run]
        heads = rows["basis_shape"].str.split("x").str[2].astype(int)
        for h in sorted(set(heads)):
            grp = rows[(heads == h) & np.isfinite(rows["over_bitstar"])].sort_values("n_centres")
            ax.plot(
                grp["n_centres"], grp["over_bitstar"], "o-", label=f"binding budget, {h} headings"
            )
        paper = planners_table[
            (planners_table["run"] == run) & (planners_table["planner"] == "pfnav")
        ]
        if not paper.empty:
            ax.plot(
                [int(paper_centres[run])],
                [float(paper["median_int_b_ds"].iloc[0]) / ref[run][0]],
                "s",
                color="tab:purple",
                label=f"paper setting, {int(paper_centres[run])} centres",
            )
        ax.axhline(1.0, color="k", lw=0.8)
        ax.axhline(target, color="tab:red", ls="--", lw=1.0, label=f"target {target:g} x BIT*")
        ax.set_xscale("log")
        ax.set_xlabel("RBF centres (x, y, heading)")
        ax.set_ylabel(f"median $\\int b\\,ds$ / BIT* {ref[run][1]:g} s")
        ax.set_title(f"{run}: 200 starts, one solve", fontsize=10)
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=7.5)
    fig.tight_layout()
    return fig


def save_fig_convergence(table_csv, planners_csv, target, paper_centres, out) -> None:
    fig = fig_convergence(
        pd.read_csv(table_csv), pd.read_csv(planners_csv), float(target), paper_centres
    )
    save_figure(fig, out)
