"""Render the README's results tables from the committed artefacts in ``figures/``.

Each generated block sits between ``<!-- table:NAME -->`` and ``<!-- /table:NAME -->``;
NAME is a key of :data:`TABLES` (register a new one with ``@table("NAME")``: a function
of the figures folder returning markdown). Everything between the markers is replaced.

    python tools/render_readme.py            # rewrite README.md
    python tools/render_readme.py --check    # exit 1 (and show a diff) if it would change

``tests/test_readme.py`` runs the check, so a README number that disagrees with the
committed artefacts fails the tests. Only committed inputs are read (``results/`` is not
committed: its summaries reach ``figures/table_<experiment>_summary.csv`` through the
workflow rule ``table_summary``).
"""

from __future__ import annotations

import argparse
import difflib
import json
import math
import re
import sys
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pandas as pd

from pfnav.experiments.scale import loglog_slope  # the slope fig_scale draws

ROOT = Path(__file__).resolve().parent.parent
README = ROOT / "README.md"
FIGURES = ROOT / "figures"
#: benchmark records (not workflow artefacts): the default workflow's own duration
WORKFLOW_RUN = ROOT / "docs" / "workflow_run.json"

#: block name -> renderer(figures folder) -> markdown
TABLES: dict[str, Callable[[Path], str]] = {}

BLOCK = re.compile(
    r"(<!-- table:(?P<name>[a-z0-9_]+) -->\n)(?P<body>.*?)(<!-- /table:(?P=name) -->)", re.S
)


class RenderError(Exception):
    """A marker without a renderer, a renderer without its marker, or a missing artefact."""


def table(name: str):
    def register(fn):
        TABLES[name] = fn
        return fn

    return register


def read_csv(figures: Path, name: str) -> pd.DataFrame:
    path = figures / name
    if not path.exists():
        raise RenderError(f"{path} is missing; build it with `snakemake --cores 2 figures/{name}`")
    return pd.read_csv(path)


def fmt(x, spec: str = ".3f", missing: str = "-") -> str:
    if x is None or (isinstance(x, float) and math.isnan(x)):
        return missing
    return format(x, spec)


def pct_above(x: float, ref: float) -> str:
    """``x`` relative to ``ref`` as a signed whole percentage, e.g. ``+42 %``."""
    return f"{100 * (x / ref - 1):+.0f} %"


def md_table(header: list[str], rows: list[list[str]]) -> str:
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(r) + " |" for r in rows]
    return "\n".join(lines) + "\n"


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
    return head + md_table(["", f"with gamma = {g.gamma:g}", "without gamma"], rows)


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
    return md_table(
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


@table("astar")
def astar(figures: Path) -> str:
    t = _astar(figures)
    rows = []
    for start in t.index.get_level_values("start").unique():
        rows.append(
            [f"from {start}"]
            + [
                f"{t.loc[(start, p), 'cost']:.3f} ({t.loc[(start, p), 'length']:.2f} m)"
                for p in ASTAR_PLANNERS
            ]
        )
    head = [
        "∫ b ds (length)",
        "P-F, gamma = 10",
        "P-F, tight gamma",
        "A* (paper)",
        "grid optimum",
        "fast marching",
    ]
    return md_table(head, rows)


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
    return md_table(["∫ b ds above fast marching"] + [f"from {s}" for s in starts], rows)


# -- Table I -----------------------------------------------------------------------------------
@table("table1")
def table1(figures: Path) -> str:
    t = read_csv(figures, "table1_nsdmd_timing.csv")
    rows = []
    for r in t.itertuples():
        note = str(r.nsdmd_cvxpy_note)
        if not pd.isna(r.nsdmd_cvxpy_seconds):
            cvx = f"{r.nsdmd_cvxpy_seconds:.3g}"
        elif note.startswith("stopped"):
            limit = re.search(r"after the (\d+) s limit", note)
            cvx = f"> {limit.group(1)} s (stopped)" if limit else "stopped"
        else:
            cvx = "-"
        rows.append(
            [
                f"{r.n_rbf}",
                f"{r.ansdmd_seconds:.3g}",
                f"{r.nsdmd_seconds:.3g}",
                cvx,
                f"{r.paper_ansdmd_matlab_seconds:g}",
                f"{r.paper_nsdmd_matlab_seconds:g}",
            ]
        )
    head = [
        "RBFs",
        "A-NSDMD (s)",
        "NSDMD, fast (s)",
        "NSDMD, cvxpy",
        "paper A-NSDMD (MATLAB)",
        "paper NSDMD (MATLAB)",
    ]
    return md_table(head, rows)


def _table1_note(figures: Path, pattern: str) -> re.Match:
    path = figures / "table1_nsdmd_timing.md"
    if not path.exists():
        raise RenderError(
            f"{path} is missing; build it with `snakemake --cores 2 {path.relative_to(ROOT)}`"
        )
    m = re.search(pattern, path.read_text())
    if m is None:
        raise RenderError(f"{path.name} has no line matching {pattern!r}")
    return m


@table("table1_machine")
def table1_machine(figures: Path) -> str:
    """The machine and its load as the table's own notes record them."""
    m = _table1_note(figures, r"One-minute load average ([0-9.]+) before and ([0-9.]+) after")
    before, after = float(m.group(1)), float(m.group(2))
    cores = int(_table1_note(figures, r"(\d+) cores").group(1))
    state = (
        "idle"
        if max(before, after) < 0.5 * cores
        else "shared with other processes, so the seconds are inflated"
    )
    return (
        f"Machine: {cores} cores, one-minute load average {before:g} before and {after:g} after "
        f"the timing runs ({state}; `figures/table1_nsdmd_timing.md`).\n"
    )


@table("table1_cvxpy")
def table1_cvxpy(figures: Path) -> str:
    m = _table1_note(figures, r"cvxpy seconds ([^(]*?) \(see")
    return f"(cvxpy + Clarabel reference on the same data: {m.group(1)} RBFs.)\n"


# -- terrains ----------------------------------------------------------------------------------
TERRAIN_LABELS = {
    "(a) pfnav: paper's formulation": "(a) paper's formulation",
    "(b) authors' code variant": "(b) authors' code variant",
}


def _terrains(figures: Path) -> pd.DataFrame:
    return read_csv(figures, "table_terrains.csv")


@table("terrains")
def terrains(figures: Path) -> str:
    t = _terrains(figures)
    rows = []
    for terrain, g in t.groupby("terrain", sort=False):
        unit = "km" if terrain == "dem" else "m"
        cost = ".2f" if terrain == "dem" else ".3f"
        by = {r.planner: r for r in g.itertuples()}
        first = True
        for planner, label in TERRAIN_LABELS.items():
            if planner not in by:
                continue
            r = by[planner]
            rows.append(
                [
                    terrain if first else "",
                    label,
                    "yes" if r.success else "no",
                    f"{r.int_b_ds:{cost}}",
                    f"{r.length:.2f} {unit}",
                ]
            )
            first = False
        grid = next(r for p, r in by.items() if p.startswith("grid optimum"))
        fm = next(r for p, r in by.items() if p.startswith("continuous optimum"))
        rows.append(
            [
                "",
                "grid optimum / fast marching",
                "yes" if grid.success and fm.success else "no",
                f"{grid.int_b_ds:{cost}} / {fm.int_b_ds:{cost}}",
                f"{grid.length:.2f} / {fm.length:.2f} {unit}",
            ]
        )
    return md_table(["terrain", "planner", "reached", "∫ b ds", "length"], rows)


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
    return md_table(
        ["terrain", "planner", "∫ b ds above grid optimum", "above fast marching"], rows
    )


@table("terrain_budget")
def terrain_budget(figures: Path) -> str:
    t = _terrains(figures)
    rows = []
    for r in t.itertuples():
        if not pd.isna(r.predicted_int_b_dt):
            rows.append(
                [
                    r.terrain,
                    TERRAIN_LABELS.get(r.planner, r.planner),
                    f"{r.predicted_int_b_dt:.4g}",
                    f"{r.simulated_int_b_dt:.4g}",
                ]
            )
    return md_table(
        [
            "terrain",
            "planner",
            "predicted E[∫ b dt] over h0 (a disc)",
            "∫ b dt of the one closed loop from the start",
        ],
        rows,
    )


# -- rendering ---------------------------------------------------------------------------------
def render(text: str, figures: Path = FIGURES) -> str:
    """``text`` with every block replaced by its renderer's output."""
    found = [m.group("name") for m in BLOCK.finditer(text)]
    unknown = sorted(set(found) - set(TABLES))
    if unknown:
        raise RenderError(
            f"README markers {unknown} have no renderer; expected names among {sorted(TABLES)}"
        )
    missing = sorted(set(TABLES) - set(found))
    if missing:
        raise RenderError(f"renderers {missing} have no `<!-- table:NAME -->` block in the README")
    dup = sorted({n for n in found if found.count(n) > 1})
    if dup:
        raise RenderError(f"README blocks {dup} appear more than once; expected each once")
    return BLOCK.sub(lambda m: m.group(1) + TABLES[m.group("name")](figures) + m.group(4), text)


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
    return head + md_table(header, rows)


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


@table("suite_quick")
def suite_quick(figures: Path) -> str:
    t = read_csv(figures, "table_suite_quick_statistics.csv")
    head = (
        "Measured (workflow run, `figures/table_suite_quick_statistics.csv` from "
        "`figures/table_suite_quick.csv`, 50 starts per scenario):\n\n"
    )
    return head + md_table(SUITE_HEADER, suite_rows(t))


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
    return head + md_table(header, rows) + scale_summary(t)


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
    return head + "\n" + "\n".join(f"- {line}" for line in lines) + "\n"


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
    return head + "\n" + "\n".join(f"- {line}" for line in lines) + "\n"


@table("workflow_run")
def workflow_run(figures: Path) -> str:
    """The default workflow's duration, from benchmarks/bench_workflow.py's summary of a run
    from an empty results/ (the README's reproduce command in a fresh clone)."""
    if not WORKFLOW_RUN.exists():
        raise RenderError(f"{WORKFLOW_RUN} is missing; write it with benchmarks/bench_workflow.py")
    r = json.loads(WORKFLOW_RUN.read_text())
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
    return head + md_table(header, rows)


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
    return "\n" + "\n".join(f"- {line}" for line in lines) + "\n"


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
    return "\n" + "\n".join(f"- {line}" for line in lines) + "\n"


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
    return head + md_table(header, rows) + refinement_summary(t)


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
    return head + "\n" + "\n".join(f"- {line}" for line in lines) + "\n"


# -- logged drives and noise (issue 13) --------------------------------------------------------
@table("dubins_logged")
def dubins_logged(figures: Path) -> str:
    t = read_csv(figures, "table_dubins_logged.csv").set_index("Unnamed: 0")
    cols = list(t.index)

    def row(label, fn):
        return [label] + [fn(t.loc[c]) for c in cols]

    rows = [
        row(
            "reached XT3 / entered Xu5 / left X",
            lambda r: (
                f"{r['reached']:.0f} / {r['collided']:.0f} / {r['left domain']:.0f} of "
                f"{r['starts']:.0f}"
            ),
        ),
        row("max \\|u_j\\| (bound 3)", lambda r: f"{r['max |u|']:.4f}"),
        row(
            "∫ b dt simulated vs predicted",
            lambda r: (
                f"{r['int b dt simulated']:.3f} vs {r['int b dt predicted']:.3f} "
                f"({100 * r['relative error']:.0f} %)"
            ),
        ),
        row("mean time to XT3", lambda r: f"{r['time simulated [s]']:.2f} s"),
        row(
            "seconds: data, operators, solve",
            lambda r: f"{r['data [s]']:.1f}, {r['operators [s]']:.1f}, {r['solve [s]']:.1f}",
        ),
        row(
            "unknown centres",
            lambda r: "-" if pd.isna(r["uncovered centres"]) else f"{r['uncovered centres']:.0f}",
        ),
    ]
    head = "Measured (workflow run, `figures/table_dubins_logged.csv`):\n\n"
    return head + md_table([""] + [f"`{c}`" for c in cols], rows)


@table("noise")
def noise(figures: Path) -> str:
    t = read_csv(figures, "table_noise.csv")
    examples = list(dict.fromkeys(t["example"]))
    laws = list(dict.fromkeys(t["law"]))
    rows = []
    for s in sorted(t["noise"].unique()):
        row = [f"{s:g}"]
        for ex in examples:
            for law in laws:
                r = t[(t["noise"] == s) & (t["example"] == ex) & (t["law"] == law)].iloc[0]
                row.append(
                    f"{r['reached']:.0f} / {r['collided']:.0f} / {r['left_domain']:.0f} "
                    f"(∫ b ds {fmt(r['mean_int_b_ds_reached'], '.2f')})"
                )
        rows.append(row)
    header = ["s"] + [f"{ex}, {law}" for ex in examples for law in laws]
    head = (
        "Measured (workflow run, `figures/table_noise.csv`; reached / collided / left X of "
        f"{t['n'].iloc[0]:.0f} starts, mean ∫ b ds of the runs that reached):\n\n"
    )
    return head + md_table(header, rows)


@table("dubins_planners")
def dubins_planners(figures: Path) -> str:
    t = read_csv(figures, "table_dubins_planners.csv")
    rows = []
    for r in t.itertuples():
        budget = "one solve, all starts" if r.planner == "pfnav" else f"{r.budget:g} CPU s"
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
    return head + md_table(header, rows) + dubins_planners_summary(t)


def dubins_planners_summary(t: pd.DataFrame) -> str:
    """One sentence per run: the cheapest OMPL row and the first-path planner against pfnav."""
    lines = []
    for run, rows in t.groupby("run", sort=False):
        pf = rows[rows["planner"] == "pfnav"].iloc[0]
        ompl = rows[rows["planner"] != "pfnav"]
        best = ompl.loc[ompl["median_int_b_ds"].idxmin()]
        worst = ompl.loc[ompl["median_int_b_ds"].idxmax()]
        lines.append(
            f"`{run}`: the cheapest OMPL row (`{best.planner}`, {best.budget:g} CPU s) has "
            f"median ∫ b ds {best.median_int_b_ds:.3f}, {pf.median_int_b_ds / best.median_int_b_ds:.1f} "
            f"times cheaper than pfnav's {pf.median_int_b_ds:.3f}; the costliest "
            f"(`{worst.planner}`, {worst.budget:g} CPU s) {worst.median_int_b_ds:.3f}, "
            f"{worst.median_int_b_ds / pf.median_int_b_ds:.1f} times pfnav's, found in "
            f"{1000 * worst.seconds_one_start:.1f} ms per start; pfnav's seconds per start "
            f"over all {pf.n_starts:.0f} starts: {pf.seconds_per_start:.2f}."
        )
    return "\n" + "\n".join(f"- {line}" for line in lines) + "\n"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--check", action="store_true", help="exit 1 if README.md would change")
    ap.add_argument("--readme", type=Path, default=README)
    ap.add_argument("--figures", type=Path, default=FIGURES)
    args = ap.parse_args(argv)
    old = args.readme.read_text()
    try:
        new = render(old, args.figures)
    except RenderError as exc:
        print(f"render_readme: {exc}", file=sys.stderr)
        return 2
    if args.check:
        if new != old:
            sys.stdout.writelines(
                difflib.unified_diff(
                    old.splitlines(True),
                    new.splitlines(True),
                    "README.md (committed)",
                    "README.md (from figures/)",
                )
            )
            return 1
        return 0
    args.readme.write_text(new)
    return 0


if __name__ == "__main__":
    sys.exit(main())
