"""The paper's A* comparison (Sec. V, Fig. 2, Table II), with the baselines it lacks.

Single integrator on the map b2 (config key ``astar``), starts A = (4.5, 3.2) and
B = (1.7, 4.2), target (0.7, 0.5). Planners, all on the same map:

``pf``
    The P-F planner (pfnav) with the paper's gamma = 10: one convex program per start with
    h0 uniform on a small disc around it, then the closed loop from the start point.
``pf_tight``
    The same with gamma = ``tight_gamma_factor`` x the smallest feasible gamma (an extra
    row: shows what the planner does when its traversability budget is active).
``astar_paper``, ``grid_optimum``, ``fast_marching``
    :mod:`pfnav.baselines.grid_planners` on one grid of b2 (spacing ``comparison.grid_spacing``).

Every path is scored by :func:`pfnav.baselines.path_metrics.score_path` on the bilinear interpolant
of that grid: ``cost`` = ``∫ b ds``, ``length``, and the paper's ``paper_cost`` =
``sum of b over the path's own samples`` (sampling-dependent: cells for the grid
planners, RK4 steps of ``dt`` for P-F, back-trace steps for fast marching).

Stages and artefacts (``results/astar/``): the generic ``snapshots.npz`` and
``operators.npz`` (:mod:`pfnav.workflow.pipeline`), then :func:`stage_comparison` writes
``comparison.npz`` (paths), ``comparison.csv`` (scores) and ``comparison.json``
(settings, P-F diagnostics, the resolution sweep); :func:`stage_table` writes
``figures/table2_astar_comparison.csv`` / ``.md`` and :func:`save_fig2` the figure.
"""

from __future__ import annotations

import time
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
from matplotlib.patches import Circle

from pfnav.baselines.fast_marching import fast_marching
from pfnav.baselines.grid_planners import astar_paper, grid_optimum
from pfnav.baselines.path_metrics import score_path
from pfnav.control.feedback import FeedbackData
from pfnav.errors import InputError
from pfnav.io import atomic_path, read_json, save_npz_atomic, write_json_atomic
from pfnav.learning.operators import TransferOperators
from pfnav.program.solve import minimum_gamma, solve_checked
from pfnav.workflow.pipeline import (
    artefacts,
    log,
    problem_for,
    run_closed_loop,
    stage_operators,
    stage_snapshots,
)
from pfnav.workflow.plotting import draw_terrain, save_figure
from pfnav.workflow.scenario import Scenario, merge
from pfnav.workflow.tables import table_lines
from pfnav.world.terrain import GridTraversability, sample_on_grid

EXPERIMENT = "astar"

#: Row order and display names of the planners.
PLANNERS = {
    "pf": "P-F (pfnav)",
    "pf_tight": "P-F, tight gamma",
    "astar_paper": "A* (paper's g, h)",
    "grid_optimum": "grid optimum (Dijkstra)",
    "fast_marching": "fast marching",
}
COLOURS = {
    "pf": "tab:purple",
    "pf_tight": "tab:pink",
    "astar_paper": "tab:red",
    "grid_optimum": "tab:blue",
    "fast_marching": "k",
}
TABLE_COLUMNS = [
    "planner",
    "start",
    "cost",
    "length",
    "paper_cost",
    "reached",
    "n_vertices",
    "seconds",
]


def comparison_files(results_dir) -> dict[str, Path]:
    d = Path(results_dir)
    return {
        "npz": d / "comparison.npz",
        "csv": d / "comparison.csv",
        "json": d / "comparison.json",
    }


def planning_grid(sc: Scenario, spacing: float) -> np.ndarray:
    """b2 sampled on cell centres ``spacing`` apart over the domain, shape ``(n1, n2)``."""
    ext = sc.extent
    if not (np.isfinite(spacing) and spacing > 0):
        raise InputError(f"grid_spacing {spacing!r}; expected a positive length (metres)")
    shape = []
    for lo, hi in (ext[:2], ext[2:]):
        n = (hi - lo) / spacing
        if abs(n - round(n)) > 1e-6:
            raise InputError(
                f"grid_spacing {spacing:g} does not divide the domain side {hi - lo:g}; "
                "expected a spacing that puts cell centres on both edges"
            )
        shape.append(int(round(n)) + 1)
    return sample_on_grid(sc.traversability, ext, tuple(shape))


def _start_config(cfg: dict, i: int) -> dict:
    """The experiment's config with h0 restricted to start ``i``'s disc."""
    return merge(cfg, {"sets": {"initial": [cfg["sets"]["initial"][i]]}})


def _trace(states: np.ndarray) -> np.ndarray:
    """Positions of one simulated trajectory up to its stop, shape ``(K, 2)``."""
    keep = ~np.isnan(states[:, 0])
    return states[keep, :2]


def run_pf(cfg: dict, sc: Scenario, ops: TransferOperators, start: np.ndarray, gamma):
    """Solve the program for one start's h0 and simulate the closed loop from ``start``.

    Returns a dict: ``path`` (K, 2), ``reached``, ``seconds`` (solve + simulate),
    ``gamma``, ``predicted`` (d2 v), ``simulated_h0`` (mean ∫ b dt from samples of h0),
    ``int_b_dt`` (from the start point), ``status``.
    """
    solver = cfg["program"].get("solver", "CLARABEL")
    t0 = time.perf_counter()
    problem = problem_for(cfg, sc, ops, gamma=gamma)
    sol = solve_checked(problem, solver=solver)
    data = FeedbackData.of(sol, problem)
    res = run_closed_loop(cfg, sc, data, starts=start[None, :])
    seconds = time.perf_counter() - t0
    check = run_closed_loop(cfg, sc, data)  # samples of h0: predicted vs simulated
    m = res.metrics.iloc[0]
    return {
        "path": _trace(res.states[0]),
        "reached": bool(m["reached"]),
        "seconds": seconds,
        "gamma": gamma,
        "status": sol.status,
        "predicted": float(sol.traversability),
        "simulated_h0": float(check.metrics["int_b_dt"].mean()),
        "reached_h0": int(check.metrics["reached"].sum()),
        "n_h0": int(len(check.metrics)),
        "int_b_dt": float(m["int_b_dt"]),
        "time": float(m["time"]),
        "solve_seconds": float(sol.timings.get("solve", np.nan)),
    }


def _baselines(cfg: dict, values: np.ndarray, extent, start, target):
    c = cfg["comparison"]
    args = (values, extent, start, target.centre, target.radius)
    return {
        "astar_paper": astar_paper(*args, heuristic_weight=float(c["heuristic_weight"])),
        "grid_optimum": grid_optimum(*args),
        "fast_marching": fast_marching(
            *args, b_floor=float(c["fmm_b_floor"]), order=int(c["fmm_order"])
        ),
    }


def stage_comparison(cfg: dict, operators, out_npz, out_csv, out_json, name: str = EXPERIMENT):
    """Run every planner from every start, score all paths, write the three artefacts."""
    sc = Scenario.from_config(cfg, name)
    ops = TransferOperators.load(operators)
    c = cfg["comparison"]
    names = list(c["start_names"])
    if len(names) != len(sc.initial):
        raise InputError(
            f"comparison.start_names has {len(names)} names for {len(sc.initial)} initial "
            "sets; expected one name per set"
        )
    extent = sc.extent
    values = planning_grid(sc, float(c["grid_spacing"]))
    b_grid = GridTraversability(values, extent)
    step = float(c["metric_step"])
    paths, rows, pf_info, astar_g = {}, [], {}, {}
    for i, label in enumerate(names):
        start = sc.initial[i].centre
        cfg_i = _start_config(cfg, i)
        sc_i = Scenario.from_config(cfg_i, name)
        results = {}
        log(name, f"start {label} {start.tolist()}: P-F with gamma = {cfg['program']['gamma']}")
        results["pf"] = run_pf(cfg_i, sc_i, ops, start, cfg["program"]["gamma"])
        if c.get("tight_gamma_factor") is not None:
            g_min = minimum_gamma(problem_for(cfg_i, sc_i, ops, gamma=None))
            if g_min is None:
                raise InputError(f"no feasible P-F program for start {label}; expected one")
            gamma = float(c["tight_gamma_factor"]) * g_min
            log(name, f"start {label}: P-F with gamma = {gamma:.4g} (smallest {g_min:.4g})")
            results["pf_tight"] = run_pf(cfg_i, sc_i, ops, start, gamma)
            results["pf_tight"]["gamma_min"] = g_min
        log(name, f"start {label}: grid planners on a {values.shape[0]} x {values.shape[1]} grid")
        for key, r in _baselines(cfg, values, extent, start, sc.target).items():
            results[key] = {
                "path": np.asarray(r.path),
                "reached": r.reached,
                "seconds": r.seconds,
                "objective": r.objective,
                "n_expanded": r.n_expanded,
                "message": r.message,
            }
        for key in PLANNERS:
            if key not in results:
                continue
            r = results[key]
            score = score_path(r["path"], b_grid, step)
            paths[f"{label}__{key}"] = r["path"]
            rows.append(
                {
                    "planner": key,
                    "start": label,
                    "cost": score.cost,
                    "length": score.length,
                    "paper_cost": score.paper_cost,
                    "reached": bool(r["reached"]),
                    "n_vertices": score.n_vertices,
                    "seconds": float(r["seconds"]),
                }
            )
        # the paper's A* against the optimum of its own objective g (h = 0: Dijkstra)
        g_opt = astar_paper(
            values, extent, start, sc.target.centre, sc.target.radius, heuristic_weight=0.0
        )
        astar_g[label] = {
            "g_paper_heuristic": results["astar_paper"]["objective"],
            "g_optimal": g_opt.objective,
            "expanded_paper_heuristic": results["astar_paper"]["n_expanded"],
            "expanded_dijkstra": g_opt.n_expanded,
        }
        pf_info[label] = {
            k: {kk: vv for kk, vv in results[k].items() if kk != "path"}
            for k in ("pf", "pf_tight")
            if k in results
        }
    sweep = resolution_sweep(cfg, sc, b_grid, names)
    table = pd.DataFrame(rows, columns=TABLE_COLUMNS)
    record = {
        "starts": {n: sc.initial[i].centre for i, n in enumerate(names)},
        "h0_radius": {n: sc.initial[i].radius for i, n in enumerate(names)},
        "target": {"centre": sc.target.centre, "radius": sc.target.radius},
        "domain": extent,
        "grid_shape": values.shape,
        "grid_spacing": float(c["grid_spacing"]),
        "metric_step": step,
        "heuristic_weight": float(c["heuristic_weight"]),
        "fmm_b_floor": float(c["fmm_b_floor"]),
        "gamma": cfg["program"]["gamma"],
        "n_rbf": sc.basis.size,
        "pf": pf_info,
        "astar_g": astar_g,
        "resolution_sweep": sweep,
        "operators_seconds": float(ops.diagnostics.get("seconds", np.nan)),
    }
    save_npz_atomic(out_npz, values=values, extent=np.array(extent), **paths)
    with atomic_path(out_csv, ".csv") as tmp:
        table.to_csv(tmp, index=False)
    write_json_atomic(out_json, record)
    for r in rows:
        log(
            name,
            f"{r['start']} {r['planner']:<14} cost {r['cost']:.3f} length {r['length']:.2f} "
            f"paper_cost {r['paper_cost']:.1f} reached {r['reached']}",
        )
    return table, record


def resolution_sweep(cfg: dict, sc: Scenario, b_score, names) -> list[dict]:
    """The three grid planners on coarser/finer grids, scored on the common interpolant."""
    c = cfg["comparison"]
    out = []
    for spacing in c.get("resolution_sweep", []) or []:
        values = planning_grid(sc, float(spacing))
        for i, label in enumerate(names):
            start = sc.initial[i].centre
            for key, r in _baselines(cfg, values, sc.extent, start, sc.target).items():
                s = score_path(r.path, b_score, float(c["metric_step"]))
                out.append(
                    {
                        "grid_spacing": float(spacing),
                        "planner": key,
                        "start": label,
                        "cost": s.cost,
                        "length": s.length,
                        "paper_cost": s.paper_cost,
                        "n_vertices": s.n_vertices,
                        "reached": r.reached,
                    }
                )
    return out


# -- table --------------------------------------------------------------------------------


def _notes(record: dict) -> list[str]:
    n1, n2 = record["grid_shape"]
    d = record["grid_spacing"]
    notes = [
        f"Map b2 (config key `astar`), domain [{record['domain'][0]:g}, "
        f"{record['domain'][1]:g}] x [{record['domain'][2]:g}, {record['domain'][3]:g}] m; "
        f"target disc centre ({record['target']['centre'][0]:g}, "
        f"{record['target']['centre'][1]:g}), radius {record['target']['radius']:g} m. "
        "Every path ends at its first point in the target disc.",
        "`cost` = line integral of b along the path by arc length (trapezoid rule, step "
        f"<= {record['metric_step']:g} m) on the bilinear interpolant of the planning grid; "
        "`length` = arc length (m).",
        "`paper_cost` = sum of b over the path's own vertices (the paper's Table II figure). "
        "It depends on the sampling: one vertex per grid cell for A* and the grid optimum, "
        "one per RK4 step (dt = 0.01 s) for P-F, one per back-trace step (a quarter cell) "
        "for fast marching. `n_vertices` gives the count.",
        f"Planning grid: {n1} x {n2} cell centres, spacing {d:g} m, 8-connected. A* (paper): "
        "g = sum of b of the cells entered (a diagonal move costs as much as an axial one), "
        f"h = {record['heuristic_weight']:g} x Euclidean distance (m) to the target centre; "
        "not admissible where b < sqrt(2) x spacing x weight (the search turns greedy there).",
        "Grid optimum: Dijkstra (skimage MCP_Geometric, fully connected), edge cost = mean b "
        "of its two cells x step length. Fast marching: scikit-fmm travel time with speed "
        f"1/max(b, {record['fmm_b_floor']:g} max b), order 2, back-traced by RK4 on the "
        "interpolated gradient.",
        f"P-F: {record['n_rbf']} RBFs, A-NSDMD, gamma = {record['gamma']:g}; h0 uniform on a "
        f"disc of radius {next(iter(record['h0_radius'].values())):g} m around the start "
        "(one program per start); the path is the closed loop from the start point. "
        "`pf_tight`: gamma = "
        + ", ".join(
            f"{v['pf_tight']['gamma']:.3f} ({k})"
            for k, v in record["pf"].items()
            if "pf_tight" in v
        )
        + " (1.05 x the smallest feasible).",
        "A* on its own objective g (sum of b over cells entered): "
        + ", ".join(
            f"{v['g_paper_heuristic']:.3f} with the paper's h vs {v['g_optimal']:.3f} optimal ({k})"
            for k, v in record.get("astar_g", {}).items()
        )
        + ".",
        "`seconds`: search + path extraction for the grid planners; solve + closed loop for "
        f"P-F (the shared operators took {record['operators_seconds']:.1f} s more).",
    ]
    return notes


def markdown_page(table: pd.DataFrame, record: dict) -> str:
    """``figures/table2_astar_comparison.md``: the table, the paper's figures, the notes and
    the grid-spacing sweep."""
    shown = table.copy()
    shown["planner"] = [f"{PLANNERS[p]} (`{p}`)" for p in shown["planner"]]
    for col, fmt in (("cost", "{:.3f}"), ("length", "{:.3f}"), ("paper_cost", "{:.2f}")):
        shown[col] = [fmt.format(v) for v in shown[col]]
    shown["seconds"] = [f"{v:.3g}" for v in shown["seconds"]]
    lines = [
        "# Table II, reproduced: P-F against A* and the optima on map b2",
        "",
        *table_lines(shown.columns, shown.itertuples(index=False)),
        "",
        "Paper (Table II): A* 8.24 vs P-F 6.1 from (4.5, 3.2); A* 9.34 vs P-F 4.3 from "
        "(1.7, 4.2) (sum of b along the trajectories).",
        "",
        "## Notes",
        "",
        *(f"- {n}" for n in _notes(record)),
    ]
    sweep = pd.DataFrame(record["resolution_sweep"])
    if not sweep.empty:
        lines += [
            "",
            "## Sensitivity to the grid spacing (scored on the same interpolant)",
            "",
            *table_lines(
                ["grid spacing (m)", "start", "planner", "cost", "paper_cost", "n_vertices"],
                (
                    [
                        f"{r.grid_spacing:g}",
                        r.start,
                        f"`{r.planner}`",
                        f"{r.cost:.3f}",
                        f"{r.paper_cost:.2f}",
                        r.n_vertices,
                    ]
                    for r in sweep.itertuples(index=False)
                ),
            ),
        ]
    return "\n".join(lines) + "\n"


def stage_table(comparison_csv, comparison_json, out_csv, out_md) -> pd.DataFrame:
    table = pd.read_csv(comparison_csv)
    record = read_json(comparison_json)
    with atomic_path(out_csv, ".csv") as tmp:
        table.to_csv(tmp, index=False, float_format="%.6g")
    with atomic_path(out_md, ".md") as tmp:
        tmp.write_text(markdown_page(table, record))
    return table


# -- figure -------------------------------------------------------------------------------


def fig2_astar_comparison(cfg: dict, results_dir):
    """All paths over b2 from both starts, and their costs under the common metric."""
    sc = Scenario.from_config(cfg, EXPERIMENT)
    files = comparison_files(results_dir)
    table = pd.read_csv(files["csv"])
    record = read_json(files["json"])
    with np.load(files["npz"]) as f:
        paths = {k: f[k] for k in f.files if "__" in k}
    extent = sc.extent
    fig, (ax, bar) = plt.subplots(
        1, 2, figsize=(13.5, 5.8), gridspec_kw={"width_ratios": [1.25, 1]}
    )
    draw_terrain(ax, sc.traversability, extent, cmap="terrain", label="traversability $b_2$")
    ax.add_patch(Circle(sc.target.centre, sc.target.radius, fill=False, lw=2, color="tab:green"))
    for key in PLANNERS:
        for label in record["starts"]:
            p = paths.get(f"{label}__{key}")
            if p is None:
                continue
            first = label == next(iter(record["starts"]))
            ax.plot(
                p[:, 0],
                p[:, 1],
                color=COLOURS[key],
                lw=1.6,
                ls="--" if key == "pf_tight" else "-",
                label=PLANNERS[key] if first else None,
            )
    for label, xy in record["starts"].items():
        ax.plot(*xy, "o", color="white", mec="k", ms=7)
        ax.annotate(label, xy, xytext=(6, 6), textcoords="offset points", fontsize=11)
    ax.legend(loc="lower right", fontsize=8, framealpha=0.9)
    ax.set_title(
        f"Map $b_2$, target ({sc.target.centre[0]:g}, {sc.target.centre[1]:g}) "
        f"r = {sc.target.radius:g} m",
        fontsize=10,
    )

    keys = [k for k in PLANNERS if k in set(table["planner"])]
    starts = list(record["starts"])
    width = 0.8 / len(keys)
    for j, key in enumerate(keys):
        sub = table[table["planner"] == key].set_index("start").loc[starts]
        xs = np.arange(len(starts)) + (j - (len(keys) - 1) / 2) * width
        bar.bar(xs, sub["cost"], width, color=COLOURS[key], label=PLANNERS[key])
        for x, cst, pc in zip(xs, sub["cost"], sub["paper_cost"], strict=True):
            bar.annotate(f"{cst:.2f}\n({pc:.0f})", (x, cst), ha="center", va="bottom", fontsize=7)
    bar.set_xticks(np.arange(len(starts)))
    bar.set_xticklabels([f"start {s} {tuple(record['starts'][s])}" for s in starts])
    bar.set_ylabel(r"$\int b\,ds$ along the path")
    bar.set_title(
        r"cost $\int b\,ds$ (in brackets: the paper's $\sum b$ over the path's samples)",
        fontsize=10,
    )
    bar.margins(y=0.18)
    fig.tight_layout()
    return fig


def save_fig2(cfg: dict, results_dir, out) -> None:
    save_figure(fig2_astar_comparison(cfg, results_dir), out)


# -- all stages ---------------------------------------------------------------------------


def run_comparison(cfg: dict, results_dir, name: str = EXPERIMENT) -> dict:
    """Run every missing stage (for notebooks and tests); return table and record."""
    a = artefacts(results_dir)
    files = comparison_files(results_dir)
    if not a["snapshots"].exists():
        stage_snapshots(cfg, a["snapshots"], name)
    if not a["operators"].exists():
        stage_operators(cfg, a["snapshots"], a["operators"], name)
    if not all(p.exists() for p in files.values()):
        stage_comparison(cfg, a["operators"], files["npz"], files["csv"], files["json"], name)
    return {"table": pd.read_csv(files["csv"]), "record": read_json(files["json"])}
