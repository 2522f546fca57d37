"""The scale sweep's table and figures: ``figures/table_scale.csv`` from the case records
(:mod:`pfnav.experiments.scale`), ``figures/fig_scale.png`` (seconds per stage and peak
memory against P, log-log, fitted slopes) and ``figures/fig_convergence.png`` (per map: ∫ b
ds over fast marching, the relaxation ratio, simulated over predicted and the diagnostic,
against P)."""

from __future__ import annotations

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd

from pfnav.errors import InputError
from pfnav.experiments.scale import COLUMNS, STAGES
from pfnav.io import atomic_path, read_json
from pfnav.workflow.plotting import save_figure


def case_row(record: dict) -> dict:
    """One row of the table from a case record."""
    row = {k: record[k] for k in ("map", "backend", "side", "n_rbf", "n_samples")}
    nan = float("nan")
    for s in STAGES:  # min_gamma only with scale.program.gamma_over_min
        row[f"seconds_{s}"] = record["stages"].get(s, {}).get("seconds", nan)
        row[f"peak_mb_{s}"] = record["stages"].get(s, {}).get("peak_mb", nan)
    row["seconds_total"] = record["seconds_total"]
    row["cpu_seconds_total"] = record["cpu_seconds_total"]
    row["peak_rss_mb"] = record["peak_rss_mb"]
    timings = record["timings"]
    row["solver_seconds"] = timings.get("solution_solve", nan)
    row["solver_gap"] = timings.get("certificate_gap", nan)
    reference_stage = record["stages"].get("reference_solve", {})
    row["reference_seconds"] = reference_stage.get("seconds", nan)
    row["reference_cpu_seconds"] = reference_stage.get("cpu_seconds", nan)
    ref = timings.get("reference_objective", nan)
    row["objective"] = record.get("objective", nan)
    row["objective_vs_reference"] = row["objective"] / ref - 1 if np.isfinite(ref) else nan
    for k in COLUMNS[COLUMNS.index("speed_bound") :]:
        row[k] = record[k]
    return {c: row[c] for c in COLUMNS}


def stage_table(case_jsons, out_csv) -> pd.DataFrame:
    """``figures/table_scale.csv`` from the case records, sorted by map, backend, P."""
    if not case_jsons:
        raise InputError("no scale cases; expected at least one case record")
    table = pd.DataFrame([case_row(read_json(p)) for p in case_jsons])
    table = table.sort_values(["map", "backend", "n_rbf"]).reset_index(drop=True)
    with atomic_path(out_csv) as tmp:
        table.to_csv(tmp, index=False, float_format="%.6g")
    return table


def loglog_slope(p, y) -> float:
    """Least-squares slope of ``log y`` against ``log p`` (nan with fewer than 2 points)."""
    p, y = np.asarray(p, dtype=float), np.asarray(y, dtype=float)
    keep = (p > 0) & (y > 0) & np.isfinite(y)
    if keep.sum() < 2:
        return float("nan")
    return float(np.polyfit(np.log(p[keep]), np.log(y[keep]), 1)[0])


def fig_scale(table: pd.DataFrame):
    """Seconds per stage and peak memory against P, log-log, with fitted slopes."""
    fig, (ax_t, ax_m) = plt.subplots(1, 2, figsize=(11, 4.2))
    for (map_name, backend), g in table.groupby(["map", "backend"]):
        p = g["n_rbf"].to_numpy()
        for s, marker in zip(("total", *STAGES), "o^sDv<x", strict=True):
            y = g[f"seconds_{s}"].to_numpy()
            ax_t.loglog(
                p,
                y,
                marker=marker,
                lw=2 if s == "total" else 1,
                label=f"{map_name}/{backend} {s} (slope {loglog_slope(p, y):.2f})",
            )
        y = g["peak_rss_mb"].to_numpy()
        ax_m.loglog(p, y, "o-", label=f"{map_name}/{backend} (slope {loglog_slope(p, y):.2f})")
    ax_t.set(xlabel="centres P", ylabel="seconds (wall clock)", title="time per stage")
    ax_m.set(xlabel="centres P", ylabel="peak RSS (MB)", title="peak memory")
    for ax in (ax_t, ax_m):
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=7)
    fig.tight_layout()
    return fig


def fig_convergence(table: pd.DataFrame):
    """Per map: ∫ b ds of the closed loop over fast marching, the relaxation ratio
    (predicted over the soundness lower bound) and simulated over predicted, against P."""
    maps = sorted(table["map"].unique())
    fig, axes = plt.subplots(1, len(maps), figsize=(5.5 * len(maps), 4.2), squeeze=False)
    for ax, map_name in zip(axes[0], maps, strict=True):
        for backend, g in table[table["map"] == map_name].groupby("backend"):
            p = g["n_rbf"].to_numpy()
            ax.semilogx(p, g["cost_ratio_fmm"], "o-", label=f"{backend}: ∫b ds / FMM (from start)")
            ax.semilogx(p, g["relaxation_ratio"], "s-", label=f"{backend}: predicted / lower bound")
            ax.semilogx(p, g["simulated"] / g["predicted"], "^--", label=f"{backend}: sim / pred")
            # why: the chain's own optimum over the optimum, and the part of it that is
            # the resolution of b (the optimum on b averaged over the chain's cells)
            ax.semilogx(p, g["program_ratio"], "d:", label=f"{backend}: min gamma / E_h0[T]")
            ax.semilogx(
                p, g["b_resolution_ratio"], "x:", label="E_h0[T] on cell-averaged b / E_h0[T]"
            )
        ax.axhline(1.0, color="k", lw=0.8)
        ax.set(xlabel="centres P", ylabel="ratio", title=f"{map_name}: convergence with P")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=8)
    fig.tight_layout()
    return fig


def save_fig_scale(table_csv, out) -> None:
    save_figure(fig_scale(pd.read_csv(table_csv)), out)  # save_figure closes it


def save_fig_convergence(table_csv, out) -> None:
    save_figure(fig_convergence(pd.read_csv(table_csv)), out)  # save_figure closes it
