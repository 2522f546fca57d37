"""The random-scenario suite (issue 9): one pipeline run per (vehicle, backend, seed).

Per scenario (:func:`run_scenario`, rule ``suite_scenario``): the config of
:func:`pfnav.workflow.random_scenarios.random_scenario` runs through :func:`pfnav.workflow.pipeline.run_experiment`
(data -> operators -> solve -> closed loop) into ``<dir>/run/``; the soundness check
(:mod:`pfnav.program.soundness`) and the closed loop's cost ratio to fast marching are added, and
one summary ``<dir>/summary.json`` holds the row of the suite's table. A program that is
infeasible is a row too (``solver_status`` and nothing reached), not a crash of the suite.

Aggregation: :func:`write_table_suite` -> ``figures/table_<set>.csv`` (one row per vehicle,
backend, seed), :func:`write_suite_statistics` -> ``figures/table_<set>_statistics.csv``
(the issue's target numbers per vehicle and backend), :func:`save_fig_suite` ->
``figures/fig_<set>.png``.
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np
import pandas as pd

from pfnav.errors import InfeasibleProblemError, InputError
from pfnav.io import atomic_path, read_json, write_json_atomic
from pfnav.program.soundness import check_scenario
from pfnav.workflow.pipeline import load_results, log, run_experiment
from pfnav.workflow.scenario import Scenario

#: columns of figures/table_suite*.csv, in order
TABLE_COLUMNS = (
    "vehicle",
    "backend",
    "seed",
    "solver_status",
    "n_trajectories",
    "n_reached",
    "n_collided",
    "n_left",
    "predicted",
    "simulated",
    "lower_bound",
    "relaxation_ratio",
    "cost_ratio_fmm",
    "seconds",
    "cpu_seconds",
)


def scenario_name(vehicle: str, backend: str, seed: int) -> str:
    return f"suite/{vehicle}/{backend}/{seed}"


def run_scenario(
    cfg: dict, soundness: dict, out_summary, *, vehicle: str, backend: str, seed: int
) -> dict:
    """Run one scenario's pipeline beside ``out_summary`` and write its suite summary.

    Parameters
    ----------
    cfg : dict
        The scenario's experiment config (:func:`pfnav.workflow.random_scenarios.random_scenario`).
    soundness : dict
        The suite's ``soundness`` settings: ``cells``, ``grid_error_spacings``,
        ``h0_samples``.
    out_summary : path
        ``.../summary.json``; the pipeline's artefacts go to ``run/`` beside it.

    Returns
    -------
    dict
        The summary: the table's columns plus ``pipeline`` (the pipeline's own summary),
        ``sound`` and ``cost_ratio_fmm_max``.
    """
    out_summary = Path(out_summary)
    name = scenario_name(vehicle, backend, seed)
    t0, c0 = time.perf_counter(), time.process_time()
    sc = Scenario.from_config(cfg, name)
    settings = {
        "cells": soundness["cells"],
        "grid_error_spacings": float(soundness["grid_error_spacings"]),
        "h0_samples": int(soundness["h0_samples"]),
        "seed": int(cfg["seed"]),
    }
    row = {"vehicle": vehicle, "backend": backend, "seed": int(seed)}
    run_dir = out_summary.parent / "run"
    try:
        summary = run_experiment(cfg, run_dir, name)
    except InfeasibleProblemError as err:  # a row of the table, not a crash of the suite
        log(name, f"program infeasible: {err}")
        check = check_scenario(sc, None, **settings)
        n = int(cfg["simulation"]["n_trajectories"])
        row.update(
            solver_status=err.status,
            n_trajectories=n,
            n_reached=0,
            n_collided=0,
            n_left=0,
            predicted=float("nan"),
            simulated=float("nan"),
            lower_bound=check["lower_bound"],
            relaxation_ratio=float("nan"),
            cost_ratio_fmm=float("nan"),
            sound=False,
            cost_ratio_fmm_max=float("nan"),
            v_max=check["v_max"],
            grid_error=check["grid_error"],
            pipeline=None,
        )
    else:
        res = load_results(run_dir)
        check = check_scenario(
            sc,
            summary["traversability_predicted"],
            res["metrics"],
            res["trajectories"]["states"][:, 0],
            **settings,
        )
        row.update(
            solver_status=summary["solver_status"],
            n_trajectories=summary["n_trajectories"],
            n_reached=summary["n_reached"],
            n_collided=summary["n_collided"],
            n_left=summary["n_left_domain"],
            predicted=summary["traversability_predicted"],
            simulated=summary["traversability_simulated"],
            **check,
            pipeline=summary,
        )
    row["seconds"] = time.perf_counter() - t0
    row["cpu_seconds"] = time.process_time() - c0  # CPU time of this process: less load-bound
    row["config"] = cfg  # the scenario is reproducible from its summary alone
    write_json_atomic(out_summary, row)
    log(
        name,
        f"suite: {row['n_reached']}/{row['n_trajectories']} reached, {row['n_collided']} "
        f"collided, relaxation ratio {row['relaxation_ratio']:.3f}, cost ratio "
        f"{row['cost_ratio_fmm']:.3f} ({row['seconds']:.1f} s)",
    )
    return row


def write_table_suite(summaries, out_csv) -> pd.DataFrame:
    """One row per scenario summary (``TABLE_COLUMNS``), sorted by vehicle, backend, seed."""
    rows = []
    for path in summaries:
        rec = read_json(path)
        missing = [c for c in TABLE_COLUMNS if c not in rec]
        if missing:
            raise InputError(
                f"suite summary {path} lacks {missing}; expected a run_scenario record"
            )
        rows.append({c: rec[c] for c in TABLE_COLUMNS})
    if not rows:
        raise InputError("no suite summaries given; expected at least one")
    table = pd.DataFrame(rows, columns=list(TABLE_COLUMNS)).sort_values(
        ["vehicle", "backend", "seed"], ignore_index=True
    )
    with atomic_path(out_csv, ".csv") as tmp:
        table.to_csv(tmp, index=False)
    return table


def suite_statistics(table: pd.DataFrame) -> pd.DataFrame:
    """Per (vehicle, backend): the issue's target numbers over the table's scenarios."""
    out = []
    for (vehicle, backend), g in table.groupby(["vehicle", "backend"], sort=True):
        n = g["n_trajectories"].sum()
        err = (g["simulated"] - g["predicted"]).abs() / g["predicted"]
        out.append(
            {
                "vehicle": vehicle,
                "backend": backend,
                "scenarios": len(g),
                "no_solution": int(g["predicted"].isna().sum()),
                "reached_pct": 100.0 * g["n_reached"].sum() / n,
                "collided_pct": 100.0 * g["n_collided"].sum() / n,
                "left_pct": 100.0 * g["n_left"].sum() / n,
                "scenarios_all_reached": int((g["n_reached"] == g["n_trajectories"]).sum()),
                "median_rel_error": float(np.nanmedian(err)) if err.notna().any() else np.nan,
                "min_relaxation_ratio": float(g["relaxation_ratio"].min()),
                "n_unsound": int((g["relaxation_ratio"] < 0.9).sum()),
                "median_cost_ratio": float(np.nanmedian(g["cost_ratio_fmm"]))
                if g["cost_ratio_fmm"].notna().any()
                else np.nan,
                "median_seconds": float(g["seconds"].median()),
                "max_seconds": float(g["seconds"].max()),
                "median_cpu_seconds": float(g["cpu_seconds"].median()),
                "max_cpu_seconds": float(g["cpu_seconds"].max()),
            }
        )
    return pd.DataFrame(out)


def write_suite_statistics(table_csv, out_csv, statistics=None) -> pd.DataFrame:
    """``statistics`` (default :func:`suite_statistics`) of a suite table, written to
    ``out_csv``."""
    stats = (statistics or suite_statistics)(pd.read_csv(table_csv))
    with atomic_path(out_csv, ".csv") as tmp:
        stats.to_csv(tmp, index=False, float_format="%.4g")
    return stats


def save_fig_suite(table_csv, out_png) -> None:
    """Four panels: reached fraction, predicted vs simulated, relaxation ratio, cost ratio."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    table = pd.read_csv(table_csv)
    groups = list(table.groupby(["vehicle", "backend"], sort=True))
    fig, axes = plt.subplots(2, 2, figsize=(10, 8))
    colours = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    for k, ((vehicle, backend), g) in enumerate(groups):
        label = f"{vehicle}, {backend}"
        c = colours[k % len(colours)]
        jitter = k + np.linspace(-0.25, 0.25, len(g)) if len(g) > 1 else np.array([k])
        axes[0, 0].scatter(jitter, g["n_reached"] / g["n_trajectories"], s=12, color=c)
        axes[0, 1].scatter(g["predicted"], g["simulated"], s=12, color=c, label=label)
        axes[1, 0].scatter(jitter, g["relaxation_ratio"], s=12, color=c)
        axes[1, 1].scatter(jitter, g["cost_ratio_fmm"], s=12, color=c)
    names = [f"{v}\n{b}" for (v, b), _ in groups]
    for ax, title, ylabel in (
        (axes[0, 0], "reached fraction per scenario", "reached / trajectories"),
        (axes[1, 0], "relaxation ratio (predicted / lower bound)", "ratio"),
        (axes[1, 1], "cost ratio to fast marching (median per scenario)", "closed-loop ∫b ds / T"),
    ):
        ax.set_xticks(range(len(groups)), names, fontsize=7)
        ax.set_title(title, fontsize=9)
        ax.set_ylabel(ylabel)
    axes[1, 0].axhline(0.9, color="k", ls="--", lw=0.8)
    axes[1, 0].set_yscale("log")  # ratios span 0.002 (a cheating program) to 20
    axes[1, 1].axhline(1.15, color="k", ls="--", lw=0.8)
    finite = table[["predicted", "simulated"]].to_numpy(dtype=float)
    finite = finite[np.all(np.isfinite(finite), axis=1)]
    if finite.size:
        lo, hi = float(finite.min()), float(finite.max())
        axes[0, 1].plot([lo, hi], [lo, hi], "k--", lw=0.8)
    axes[0, 1].set_xlabel("predicted E[∫ b dt]")
    axes[0, 1].set_ylabel("simulated mean ∫ b dt")
    axes[0, 1].set_title("prediction vs closed loop", fontsize=9)
    axes[0, 1].legend(fontsize=7)
    fig.suptitle(f"random-scenario suite: {len(table)} scenarios", fontsize=10)
    fig.tight_layout()
    with atomic_path(out_png, ".png") as tmp:
        fig.savefig(tmp, dpi=120)
    plt.close(fig)
