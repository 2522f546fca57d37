"""Renderers of the scale pages (docs/results/scale.md, docs/performance.md): the resolution
sweep, issue 10's targets, policy iteration against Clarabel, refinement, the workflow run."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pandas as pd

from pfnav.experiments.scale_tables import loglog_slope  # the slope fig_scale draws
from pfnav.workflow.tables import markdown_table

from . import core
from .core import RenderError, bullets, fmt, pct_above, read_csv, table


# -- scale (issue 10) --------------------------------------------------------------------------
@table("scale")
def scale(figures: Path) -> str:
    t = read_csv(figures, "table_scale.csv")
    rows = []
    for r in t.itertuples():
        rows.append(
            [
                f"{r.map}",
                f"{r.n_rbf:.0f}",
                f"{r.seconds_data:.2f} / {r.seconds_operators:.2f} / {r.seconds_assembly:.2f} / "
                f"{r.seconds_min_gamma:.1f} / {r.seconds_solve:.1f} / {r.seconds_simulate:.1f}",
                f"{r.seconds_total:.1f} ({r.cpu_seconds_total:.1f} CPU)",
                f"{r.peak_rss_mb:.0f}",
                f"{fmt(r.predicted)} vs {fmt(r.simulated)}",
                fmt(r.relaxation_ratio, ".2f"),
                f"{fmt(r.program_ratio, '.3f')} = {fmt(r.b_resolution_ratio, '.3f')} x "
                f"{fmt(r.chain_ratio, '.3f')}",
                fmt(r.cost_ratio_fmm, ".3f"),
            ]
        )
    head = (
        "Measured (workflow run, `figures/table_scale.csv`, upwind chain, gamma = "
        "`gamma_over_min` x the smallest feasible gamma, |u|_2 <= 1):\n\n"
    )
    header = [
        "map",
        "centres P",
        "seconds: data / operators / assembly / smallest gamma / solve / simulate",
        "total seconds",
        "peak RSS MB",
        "E[∫ b dt] predicted vs simulated",
        "relaxation ratio",
        "smallest gamma over the optimum = b's resolution x the chain",
        "closed loop's ∫ b ds over fast marching",
    ]
    return head + markdown_table(header, rows) + scale_summary(t)


@table("scale_large")
def scale_large(figures: Path) -> str:
    t = read_csv(figures, "table_scale_large.csv")
    lines = []
    for name, rows in t.groupby("map", sort=False):
        rows = rows.sort_values("n_rbf")
        big = rows[rows.n_rbf >= 10_000]
        for r in big[big.n_rbf > 10_000].itertuples():
            lines.append(
                f"`{name}`, {r.n_rbf:.0f} centres: {r.seconds_total:.0f} s end to end "
                f"({r.cpu_seconds_total:.0f} CPU s; smallest gamma {r.seconds_min_gamma:.0f} s, "
                f"solve {r.seconds_solve:.0f} s, simulate {r.seconds_simulate:.0f} s), peak "
                f"{r.peak_rss_mb:.0f} MB; the closed loop's ∫ b ds "
                f"{fmt(r.cost_ratio_fmm, '.3f')} x fast marching, relaxation ratio "
                f"{fmt(r.relaxation_ratio, '.2f')}, duality gap {r.solver_gap:.1e}"
            )
        if len(big) >= 2:
            lines.append(
                f"`{name}`: CPU seconds grow as "
                f"P^{loglog_slope(big.n_rbf, big.cpu_seconds_total):.2f} from "
                f"{big.n_rbf.iloc[0]:.0f} to {big.n_rbf.iloc[-1]:.0f} centres (fitted over "
                f"{len(big)} sides)"
            )
    head = "The large sweep (workflow run, `figures/table_scale_large.csv`):\n"
    return head + bullets(lines)


#: issue 10's targets on the sweep: (what, column, sides, bound); "<=" holds when value <= bound
SCALE_TARGETS = (
    ("10^4 centres end to end", "seconds_total", 100, 30.0, "s"),
    ("10^4 centres, peak memory", "peak_rss_mb", 100, 2048.0, "MB"),
    ("9 x 10^4 centres end to end", "seconds_total", 300, 600.0, "s"),
    ("9 x 10^4 centres, peak memory", "peak_rss_mb", 300, 8192.0, "MB"),
)


@table("scale_targets")
def scale_targets(figures: Path) -> str:
    t = read_csv(figures, "table_scale_large.csv")
    lines = []
    for what, column, side, bound, unit in SCALE_TARGETS:
        rows = t[t.side == side]
        values = ", ".join(f"`{r.map}` {getattr(r, column):.1f} {unit}" for r in rows.itertuples())
        met = len(rows) > 0 and bool((rows[column] <= bound).all())
        lines.append(f"{what} <= {bound:g} {unit}: {values} -- {'met' if met else '**not met**'}")
    for name, rows in t.groupby("map", sort=False):
        big = rows[rows.n_rbf >= 10_000].sort_values("n_rbf")
        slope = loglog_slope(big.n_rbf, big.seconds_total)
        lines.append(
            f"`{name}`: wall seconds grow as P^{slope:.2f} from 10^4 to "
            f"{big.n_rbf.iloc[-1]:.0f} centres (target P^1.5) -- "
            f"{'met' if slope <= 1.5 else '**not met**'}"
        )
    for name, bound in (("astar", 1.05), ("jacksboro", 1.10)):
        r = t[t["map"] == name].sort_values("n_rbf").iloc[-1]
        lines.append(
            f"`{name}` at the finest uniform grid ({r.n_rbf:.0f} centres): the closed loop's "
            f"∫ b ds {r.cost_ratio_fmm:.3f} x fast marching (target {bound:g}) -- "
            f"{'met' if r.cost_ratio_fmm <= bound else '**not met**'}"
        )
    head = (
        "Issue 10's targets on the sweep (workflow run, `figures/table_scale_large.csv`; "
        "seconds are wall-clock on the 2-core machine):\n"
    )
    return head + bullets(lines)


@table("workflow_run")
def workflow_run(figures: Path) -> str:
    """The default workflow's duration, from benchmarks/bench_workflow.py's summary of a run
    from an empty results/ (the README's reproduce command in a fresh clone)."""
    if not core.WORKFLOW_RUN.exists():
        raise RenderError(
            f"{core.WORKFLOW_RUN} is missing; write it with benchmarks/bench_workflow.py"
        )
    r = json.loads(core.WORKFLOW_RUN.read_text())
    top = list(r["per_rule"].items())[:6]
    parts = ", ".join(
        f"`{rule}` {v['seconds'] / 60:.1f} ({v['jobs']} job{'s' if v['jobs'] > 1 else ''})"
        for rule, v in top
    )
    longest = r["longest"][0]
    return (
        f"From an empty `results/` in a fresh clone, the README's reproduce command ran "
        f"{r['jobs']} jobs in {r['wall_seconds'] / 60:.1f} minutes of wall clock on the 2-core "
        f"machine ({r['job_seconds'] / 60:.1f} job-minutes; `benchmarks/bench_workflow.py` "
        f"on the run's log, `docs/workflow_run.json`). Job-minutes per rule, largest first: "
        f"{parts}. The longest job: `{longest['rule']}`"
        f"{' (' + longest['wildcards'] + ')' if longest['wildcards'] else ''}, "
        f"{longest['seconds'] / 60:.1f} min.\n"
    )


@table("solver_reference")
def solver_reference(figures: Path) -> str:
    t = read_csv(figures, "table_scale.csv")
    t = t[np.isfinite(t.objective_vs_reference)]
    rows = [
        [
            f"{r.map}",
            f"{r.n_rbf:.0f}",
            f"{r.seconds_min_gamma + r.seconds_solve:.1f}",
            f"{r.reference_seconds:.1f}",
            f"{r.objective_vs_reference:+.1e}",
            f"{r.solver_gap / r.objective:.1e}",
        ]
        for r in t.itertuples()
    ]
    head = (
        "Policy iteration against Clarabel on the same programs (workflow run, "
        "`figures/table_scale.csv`, columns `reference_*`):\n\n"
    )
    header = [
        "map",
        "centres P",
        "policy iteration s (smallest gamma + solve)",
        "Clarabel s (smallest gamma + solve)",
        "objective: policy iteration over Clarabel - 1",
        "duality gap / objective",
    ]
    return head + markdown_table(header, rows)


def scale_summary(t: pd.DataFrame) -> str:
    """Per map: the excess over fast marching at the coarsest and finest P, and the fitted
    slopes of CPU seconds against P."""
    lines = []
    for name, rows in t.groupby("map", sort=False):
        rows = rows.sort_values("n_rbf")
        lo, hi = rows.iloc[0], rows.iloc[-1]
        lines.append(
            f"`{name}`: the closed loop's ∫ b ds is {pct_above(lo.int_b_ds, lo.fmm_int_b_ds)} "
            f"over fast marching at {lo.n_rbf:.0f} centres and "
            f"{pct_above(hi.int_b_ds, hi.fmm_int_b_ds)} at {hi.n_rbf:.0f}; CPU seconds grow as "
            f"P^{loglog_slope(rows.n_rbf, rows.cpu_seconds_total):.2f} over the sweep "
            f"(P^{loglog_slope(rows.n_rbf.iloc[-2:], rows.cpu_seconds_total.iloc[-2:]):.2f} "
            f"between the two largest), peak memory {rows.peak_rss_mb.max():.0f} MB."
        )
    return bullets(lines)


def refinement_summary(t: pd.DataFrame) -> str:
    """Per map: the cheapest refined row that matches the finest uniform grid's excess."""
    lines = []
    for name, rows in t.groupby("map", sort=False):
        uni = rows[rows["method"] == "uniform"].sort_values("n_rbf").iloc[-1]
        ref = rows[(rows["method"] == "refined") & (rows["side"] == uni.side)]
        if ref.empty:
            continue
        r = ref.sort_values("cpu_seconds_total").iloc[0]
        lines.append(
            f"`{name}`: refined {r.coarse_side:.0f}^2 -> {r.side:.0f}^2 reaches "
            f"{r.cost_ratio_fmm:.3f} x fast marching in {r.cpu_seconds_total:.1f} CPU s "
            f"({100 * r.cpu_seconds_total / uni.cpu_seconds_total:.0f} % of the uniform "
            f"{uni.side:.0f}^2 grid's {uni.cpu_seconds_total:.1f} CPU s for "
            f"{uni.cost_ratio_fmm:.3f}), with {100 * r.corridor_fraction:.0f} % of its centres."
        )
    return bullets(lines)


@table("refinement")
def refinement(figures: Path) -> str:
    t = read_csv(figures, "table_refinement.csv")
    rows = []
    for r in t.itertuples():
        method = (
            f"refined {r.coarse_side:.0f}^2 -> {r.side:.0f}^2"
            if r.method == "refined"
            else f"uniform {r.side:.0f}^2"
        )
        rows.append(
            [
                f"{r.map}",
                method,
                f"{r.n_active:.0f} ({100 * r.corridor_fraction:.0f} %)",
                f"{r.cpu_seconds_total:.1f}",
                f"{r.seconds_total:.1f}",
                f"{r.peak_rss_mb:.0f}",
                f"{fmt(r.predicted)} vs {fmt(r.simulated)}",
                fmt(r.cost_ratio_fmm, ".3f"),
            ]
        )
    head = (
        "Measured (workflow run, `figures/table_refinement.csv`; a refined row's seconds "
        "include its coarse solve):\n\n"
    )
    header = [
        "map",
        "grid",
        "active centres (share of the fine grid)",
        "CPU s",
        "wall s",
        "peak RSS MB",
        "E[∫ b dt] predicted vs simulated",
        "closed loop's ∫ b ds over fast marching",
    ]
    return head + markdown_table(header, rows) + refinement_summary(t)


@table("refinement_large")
def refinement_large(figures: Path) -> str:
    t = read_csv(figures, "table_refinement_large.csv")
    small = read_csv(figures, "table_refinement.csv")
    extra = t[t["method"] == "refined"].merge(
        small[small["method"] == "refined"][["map", "coarse_side", "side"]],
        how="left",
        indicator=True,
    )
    extra = extra[extra["_merge"] == "left_only"]
    lines = [
        f"`{r.map}`, refined {r.coarse_side:.0f}^2 -> {r.side:.0f}^2: "
        f"{r.cost_ratio_fmm:.3f} x fast marching, {r.n_active:.0f} active centres "
        f"({100 * r.corridor_fraction:.0f} % of the fine grid), {r.cpu_seconds_total:.1f} CPU s, "
        f"{r.seconds_total:.1f} s wall, peak {r.peak_rss_mb:.0f} MB"
        for r in extra.itertuples()
    ]
    head = "The large refinement target (workflow run, `figures/table_refinement_large.csv`):\n"
    return head + bullets(lines)
