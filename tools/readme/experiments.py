"""Renderers of the experiments' pages (docs/results/): the paper's examples, the A* comparison,
the terrains, the backends and the suite, logged drives and noise, the OMPL comparison."""

from __future__ import annotations

import math
from pathlib import Path

import pandas as pd

from pfnav.workflow.tables import markdown_table

from .core import bullets, fmt, include, pct_above, read_csv, table

# experiments that write their own markdown table: the page includes it as it is
include("table1", "table1_nsdmd_timing.md")
include("table1_scaling", "table1_nsdmd_scaling.md")
include("astar", "table2_astar_comparison.md")
include("terrains", "table_terrains.md")
include("dubins_logged", "table_dubins_logged.md")
include("replanning", "table_replanning.md")


# -- Example 1 ---------------------------------------------------------------------------------
@table("example1")
def example1(figures: Path) -> str:
    t = read_csv(figures, "table_single_integrator_summary.csv").set_index("run")
    g, f = t.loc["gamma"], t.loc["unconstrained"]

    def sim(r):
        err = 100 * (r.traversability_simulated / r.traversability_predicted - 1)
        where = "below" if err < 0 else "above"
        return (
            f"{r.traversability_simulated:.3f} ± {r.traversability_simulated_sem:.3f} "
            f"({abs(err):.1f} % {where})"
        )

    def outcome(r):
        return f"{r.n_reached:.0f} / {r.n_collided:.0f} / {r.n_left_domain:.0f}"

    rows = [
        ["reached / collided / left domain", outcome(g), outcome(f)],
        [
            "predicted `d2 v` = E[∫ b dt]",
            fmt(g.traversability_predicted),
            fmt(f.traversability_predicted),
        ],
        ["simulated mean ∫ b dt (± s.e.)", sim(g), sim(f)],
        [
            "max \\|u_j\\| along all runs",
            f"{g.max_abs_u:.10f} (bound {g.control_bound:g})",
            f"{f.max_abs_u:.10f}",
        ],
        [
            "mean time to XT / path length",
            f"{g.mean_time:.2f} s / {g.mean_path_length:.2f} m",
            f"{f.mean_time:.2f} s / {f.mean_path_length:.2f} m",
        ],
    ]
    head = (
        f"Measured (workflow run, `figures/table_single_integrator_summary.csv`, "
        f"{g.n_trajectories:.0f} starts):\n\n"
    )
    return head + markdown_table(["", f"with gamma = {g.gamma:g}", "without gamma"], rows)


# -- Example 2 ---------------------------------------------------------------------------------
@table("dubins")
def dubins(figures: Path) -> str:
    d = read_csv(figures, "table_dubins_summary.csv").set_index("run").loc["gamma"]
    c = read_csv(figures, "table_dubins_curvature_summary.csv").set_index("run").loc["gamma"]

    def outcome(r):
        stalled = r.n_trajectories - r.n_reached - r.n_collided - r.n_left_domain
        tail = f" ({stalled:.0f} stall)" if stalled > 0 else ""
        return f"{r.n_reached:.0f} / {r.n_collided:.0f} / {r.n_left_domain:.0f}{tail}"

    def budget(r):
        return (
            f"{r.traversability_simulated:.3f} vs {r.traversability_predicted:.3f} "
            f"({100 * r.traversability_relative_error:.1f} %)"
        )

    rows = [
        ["reached XT3 / entered Xu5 / left X", outcome(d), outcome(c)],
        [f"max \\|u_j\\| (bound {d.control_bound:g})", f"{d.max_abs_u:.4f}", f"{c.max_abs_u:.7f}"],
        [
            "max curvature \\|u2/u1\\| along every run",
            "-",
            f"{c.max_curvature:.9f} (bound {c.curvature_bound:g})",
        ],
        ["∫ b dt simulated vs predicted", budget(d), budget(c)],
        [
            "seconds in stages (data, operators, solve, simulate; inflated on a shared machine)",
            f"{d.seconds_total:.1f}",
            f"{c.seconds_total:.1f}",
        ],
    ]
    return markdown_table(
        [
            "",
            "`dubins`",
            f"`dubins_curvature` (C = {1 / c.curvature_bound:g} m, curvature <= "
            f"{c.curvature_bound:g} /m, forward only)",
        ],
        rows,
    )


# -- A* comparison -----------------------------------------------------------------------------
ASTAR_PLANNERS = ("pf", "pf_tight", "astar_paper", "grid_optimum", "fast_marching")


def _astar(figures: Path) -> pd.DataFrame:
    return read_csv(figures, "table2_astar_comparison.csv").set_index(["start", "planner"])


@table("astar_gaps")
def astar_gaps(figures: Path) -> str:
    """How far each planner ends above the continuous optimum (fast marching)."""
    t = _astar(figures)
    starts = list(t.index.get_level_values("start").unique())
    names = {
        "pf": "P-F, gamma = 10",
        "pf_tight": "P-F, tight gamma",
        "astar_paper": "A* (paper)",
        "grid_optimum": "grid optimum",
    }
    rows = [
        [label]
        + [pct_above(t.loc[(s, p), "cost"], t.loc[(s, "fast_marching"), "cost"]) for s in starts]
        for p, label in names.items()
    ]
    return markdown_table(["∫ b ds above fast marching"] + [f"from {s}" for s in starts], rows)


# -- terrains ----------------------------------------------------------------------------------
TERRAIN_LABELS = {
    "(a) pfnav: paper's formulation": "(a) paper's formulation",
    "(b) authors' code variant": "(b) authors' code variant",
}


def _terrains(figures: Path) -> pd.DataFrame:
    return read_csv(figures, "table_terrains.csv")


@table("terrain_gaps")
def terrain_gaps(figures: Path) -> str:
    t = _terrains(figures)
    rows = []
    for terrain, g in t.groupby("terrain", sort=False):
        by = {r.planner: r for r in g.itertuples()}
        fm = next(r for p, r in by.items() if p.startswith("continuous optimum")).int_b_ds
        grid = next(r for p, r in by.items() if p.startswith("grid optimum")).int_b_ds
        for planner, label in TERRAIN_LABELS.items():
            if planner in by:
                x = by[planner].int_b_ds
                rows.append([terrain, label, pct_above(x, grid), pct_above(x, fm)])
    return markdown_table(
        ["terrain", "planner", "∫ b ds above grid optimum", "above fast marching"], rows
    )


# -- operator backends and the suite (issue 9) -------------------------------------------------
@table("backends")
def backends(figures: Path) -> str:
    t = read_csv(figures, "table_backends.csv")
    rows = []
    for r in t.itertuples():
        rows.append(
            [
                f"`{r.experiment}`",
                f"`{r.backend}`",
                f"{r.n_reached:.0f} / {r.n_collided:.0f} / {r.n_left:.0f} of {r.n_trajectories:.0f}",
                f"{fmt(r.predicted)} vs {fmt(r.simulated)} ({100 * r.relative_error:.0f} %)"
                if r.solver_status == "optimal"
                else f"program {r.solver_status}",
                fmt(r.relaxation_ratio, ".2f"),
                fmt(r.cost_ratio_fmm, ".3f"),
                fmt(r.min_offdiagonal, ".3g"),
                fmt(r.seconds, ".1f"),
            ]
        )
    head = (
        "Measured (workflow run, `figures/table_backends.csv`; each experiment's own config "
        "with the backend's `operators` section, one solve with gamma):\n\n"
    )
    header = [
        "experiment",
        "backend",
        "reached / collided / left",
        "E[∫ b dt] predicted vs simulated",
        "relaxation ratio",
        "cost ratio to FMM (median)",
        "smallest off-diagonal generator entry",
        "seconds",
    ]
    return head + markdown_table(header, rows)


def suite_rows(t: pd.DataFrame) -> list[list[str]]:
    rows = []
    for r in t.itertuples():
        rows.append(
            [
                r.vehicle,
                f"`{r.backend}`",
                f"{r.scenarios:.0f}",
                f"{r.reached_pct:.1f} %",
                f"{r.collided_pct:.2f} %",
                f"{100 * r.median_rel_error:.1f} %",
                f"{r.min_relaxation_ratio:.2f} ({r.n_unsound:.0f} below 0.9)",
                fmt(r.median_cost_ratio, ".3f"),
                f"{r.median_cpu_seconds:.1f} / {r.max_cpu_seconds:.1f}",
            ]
        )
    return rows


SUITE_HEADER = [
    "vehicle",
    "backend",
    "scenarios",
    "reached",
    "collided",
    "median \\|sim - pred\\| / pred",
    "min relaxation ratio",
    "median cost ratio to FMM",
    "CPU s per scenario (median / max)",
]


def _suite_table(seed_set: str, what: str):
    def render(figures: Path) -> str:
        t = read_csv(figures, f"table_{seed_set}_statistics.csv")
        head = (
            f"Measured (workflow run, `figures/table_{seed_set}_statistics.csv` from "
            f"`figures/table_{seed_set}.csv`, {what}, 50 starts per scenario):\n\n"
        )
        return head + markdown_table(SUITE_HEADER, suite_rows(t))

    return render


for _name, _what in (
    ("suite_quick", "seeds 0-9, the default backend"),
    ("suite", "the dev seeds, every backend"),
    ("suite_heldout", "the held-out seeds from 1000, every backend"),
):
    table(_name)(_suite_table(_name, _what))


@table("suite_cli")
def suite_cli(figures: Path) -> str:
    """`pfnav plan` with its defaults on every suite scenario (figures/table_suite_cli*.csv)."""
    t = read_csv(figures, "table_suite_cli_statistics.csv")
    rows = [
        [
            r.vehicle,
            r.seed_set,
            f"{r.scenarios:.0f}",
            f"{r.reached_pct:.1f} %",
            f"{r.collided:.0f}",
            fmt(r.median_ratio, ".3f"),
            fmt(r.max_ratio, ".3f"),
            fmt(r.median_wall_seconds, ".1f"),
            fmt(r.max_peak_mb, ".0f"),
        ]
        for r in t.itertuples()
    ]
    head = (
        "Measured (`snakemake --cores 2 suite_cli`, `figures/table_suite_cli_statistics.csv` "
        "from `figures/table_suite_cli.csv`: each suite scenario written as a map file and "
        "planned by `pfnav plan` with its defaults, one start point):\n\n"
    )
    header = [
        "vehicle",
        "seed set",
        "scenarios",
        "reached",
        "collided",
        "median ∫ b ds / fast marching",
        "max",
        "median wall s",
        "max peak MB",
    ]
    return head + markdown_table(header, rows)


# -- noise and the OMPL comparison ------------------------------------------------------------
@table("noise")
def noise(figures: Path) -> str:
    t = read_csv(figures, "table_noise.csv")
    laws = list(dict.fromkeys(t["law"]))

    def pct(x):
        return fmt(100 * x, ".1f") + (" %" if not math.isnan(x) else "")

    def error(r):
        if math.isnan(r["predicted_int_b_dt"]):
            return "-"
        return f"{100 * (r['simulated_int_b_dt'] / r['predicted_int_b_dt'] - 1):+.0f} %"

    rows = []
    for ex in dict.fromkeys(t["example"]):
        cases = t.loc[t["example"] == ex, ["noise_rise", "noise"]].drop_duplicates()
        for rise, s in sorted(cases.itertuples(index=False, name=None)):
            label = f"{s:g} + {rise:g} r(x)" if rise > 0 else f"{s:g}"
            for law in laws:
                sel = t[
                    (t["noise"] == s)
                    & (t["noise_rise"] == rise)
                    & (t["example"] == ex)
                    & (t["law"] == law)
                ]
                if sel.empty:
                    continue
                r = sel.iloc[0]
                rows.append(
                    [
                        ex,
                        label,
                        law.replace("_", " "),
                        f"{r['reached']:.0f} / {r['collided']:.0f} / {r['left_domain']:.0f}",
                        f"{pct(r['predicted_collision'])} / {pct(r['simulated_collision'])}",
                        f"{pct(r['predicted_exit'])} / {pct(r['simulated_exit'])}",
                        f"{fmt(r['predicted_int_b_dt'], '.3f')} / {r['simulated_int_b_dt']:.3f}",
                        error(r),
                        fmt(r["mean_int_b_ds_reached"], ".2f"),
                    ]
                )
    header = [
        "example",
        "s",
        "plan",
        "reached / collided / left X",
        "P(hit) predicted / simulated",
        "P(exit) predicted / simulated",
        "E[∫ b dt] predicted / simulated",
        "error",
        "∫ b ds (reached)",
    ]
    head = (
        "Measured (workflow run, `figures/table_noise.csv`; of "
        f"{t['n'].iloc[0]:.0f} starts; the noise-free plan's predictions are its noise-free "
        "program's, pure pursuit has none; `s0 + s1 r(x)`: the terrain-dependent noise, `r` "
        "the map's roughness in [0, 1]):\n\n"
    )
    return head + markdown_table(header, rows)


@table("dubins_planners")
def dubins_planners(figures: Path) -> str:
    t = read_csv(figures, "table_dubins_planners.csv")
    rows = []
    for r in t.itertuples():
        budget = "one solve, all starts" if r.planner.startswith("pfnav") else f"{r.budget:g} CPU s"
        rows.append(
            [
                f"`{r.run}`",
                f"`{r.planner}`",
                budget,
                f"{r.n_reached:.0f} / {r.n_collided:.0f} of {r.n_starts:.0f}",
                fmt(r.median_int_b_ds),
                fmt(r.p90_int_b_ds),
                fmt(r.median_length, ".2f"),
                f"{fmt(r.max_curvature, '.2f')} (bound {fmt(r.curvature_bound, '.0f')})"
                if not math.isnan(r.curvature_bound)
                else fmt(r.max_curvature, ".3g"),
                fmt(r.seconds_one_start, ".3g"),
                fmt(r.seconds_total, ".4g"),
            ]
        )
    head = (
        "Measured (`snakemake --cores 2 dubins_planners`, `figures/table_dubins_planners.csv`; "
        "every path scored by pfnav's metric on the exact map; a start that fails counts as "
        "∫ b ds = inf in the median and 90th percentile; OMPL seconds are CPU seconds of the "
        "planner, pfnav's are its stage seconds):\n\n"
    )
    header = [
        "run",
        "planner",
        "budget",
        "reached / collided",
        "median ∫ b ds",
        "90th pct ∫ b ds",
        "median length",
        "max curvature 1/m",
        "seconds for one start",
        "seconds for all starts",
    ]
    return head + markdown_table(header, rows) + dubins_planners_summary(t)


def dubins_planners_summary(t: pd.DataFrame) -> str:
    """One sentence per run: the cheapest OMPL row and the first-path planner against
    pfnav's paper setting, and the binding-budget row against the cheapest OMPL row."""
    lines = []
    for run, rows in t.groupby("run", sort=False):
        pf = rows[rows["planner"] == "pfnav"].iloc[0]
        ompl = rows[~rows["planner"].str.startswith("pfnav")]
        best = ompl.loc[ompl["median_int_b_ds"].idxmin()]
        worst = ompl.loc[ompl["median_int_b_ds"].idxmax()]
        line = (
            f"`{run}`: the cheapest OMPL row (`{best.planner}`, {best.budget:g} CPU s) has "
            f"median ∫ b ds {best.median_int_b_ds:.3f}, {pf.median_int_b_ds / best.median_int_b_ds:.1f} "
            f"times cheaper than pfnav's paper setting ({pf.median_int_b_ds:.3f}); the costliest "
            f"(`{worst.planner}`, {worst.budget:g} CPU s) {worst.median_int_b_ds:.3f}, "
            f"{worst.median_int_b_ds / pf.median_int_b_ds:.1f} times pfnav's, found in "
            f"{1000 * worst.seconds_one_start:.1f} ms per start"
        )
        binding = rows[rows["planner"] == "pfnav_binding"]
        if not binding.empty:
            b = binding.iloc[0]
            line += (
                f"; pfnav with the binding budget: {b.median_int_b_ds:.3f}, "
                f"{b.median_int_b_ds / best.median_int_b_ds:.2f} x the cheapest OMPL row, "
                f"{b.seconds_total:.0f} s for all {b.n_starts:.0f} starts "
                f"({b.seconds_per_start:.2f} s per start)"
            )
        lines.append(line + ".")
    return bullets(lines)


@table("dubins_convergence")
def dubins_convergence(figures: Path) -> str:
    t = read_csv(figures, "table_dubins_convergence.csv")
    rows = [
        [
            f"`{r.run}`",
            r.basis_shape.replace("x", " x "),
            f"{r.n_centres:.0f}",
            "refused: a loss budget binds"
            if isinstance(r.refused, str) and r.refused
            else f"{r.n_reached:.0f} / {r.n_collided:.0f} of {r.n_starts:.0f}",
            fmt(r.median_int_b_ds),
            fmt(r.over_bitstar, ".2f"),
            fmt(r.min_gamma, ".4f"),
            fmt(r.solve_seconds, ".3g"),
            fmt(r.simulate_seconds, ".3g"),
            fmt(r.total_seconds, ".3g"),
            fmt(r.peak_rss_mb, ".0f"),
        ]
        for r in t.itertuples()
    ]
    header = [
        "run",
        "centres (x, y, heading)",
        "centres",
        "reached / collided",
        "median ∫ b ds",
        "/ BIT* 5 s",
        "smallest gamma",
        "solve s",
        "closed loop s",
        "run s",
        "peak MB",
    ]
    head = (
        "Measured (`snakemake --cores 2 dubins_planners`, `figures/table_dubins_convergence.csv`; "
        "one solve for all 200 starts per row; seconds are stage seconds of the run, data and "
        "operators included in `run s`; measured beside other jobs, but for the table's shape "
        "(`dubins_planners.binding.table_shape`), measured idle):\n\n"
    )
    return head + markdown_table(header, rows)
