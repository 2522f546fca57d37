"""Resolution and scale (issue 10): seconds, memory and path quality against the basis size.

One *case* is a map, a backend and a number of centres ``P = side^2``. The case runs the
whole chain, each stage measured by :mod:`pfnav.profiling` (wall-clock and CPU seconds,
peak resident memory): ``data`` (``samples_per_rbf * P`` snapshots), ``operators`` (the
upwind Markov chain, :class:`pfnav.markov.UpwindMarkovEstimator`), ``assembly`` and
``solve`` (the program, through :func:`solve_program` only), ``simulate`` (the closed
loop from the start point and from samples of h0). The fast-marching baseline
(:func:`pfnav.planners.fast_marching` on a grid of ``fmm_grid_spacing``) runs before the
program and is measured too, but is not part of the total. With
``program.gamma_over_fmm`` set, gamma is that factor times fast marching's ∫ b ds from
the start (an active traversability budget) instead of ``program.gamma``.

Maps (registry :data:`MAPS`): ``astar``, the A* comparison's b2 (config section
``astar``: its terrain, domain and target, start A = ``sets.initial[start]``).

Per case the record holds ``predicted`` (``d2 v``, the program's E[∫ b dt] for h0),
``simulated`` (mean closed-loop ∫ b dt over samples of h0), ``int_b_ds`` (∫ b ds of the
closed loop from the start point) and ``cost_ratio_fmm`` (that over fast marching's
∫ b ds, both scored on the same fine grid by :func:`pfnav.path_metrics.score_path`).

Artefacts: ``results/scale/{map}_{backend}_{side}.json`` per case
(:func:`stage_case`), ``figures/table_scale.csv`` (:func:`stage_table`),
``figures/fig_scale.png`` (time and memory against P, log-log, fitted slopes) and
``figures/fig_convergence.png`` (∫ b ds over fast marching, and simulated over
predicted, against P) (:func:`save_fig_scale`, :func:`save_fig_convergence`).
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd

from pfnav.dynamics import generate_snapshots
from pfnav.errors import InputError
from pfnav.feedback import DensityFeedback
from pfnav.io import atomic_path, read_json, write_json_atomic
from pfnav.markov import UpwindMarkovEstimator
from pfnav.path_metrics import score_path
from pfnav.pipeline import log, problem_for, run_closed_loop
from pfnav.planners import fast_marching
from pfnav.plotting import save_figure
from pfnav.profiling import StageProfile
from pfnav.program import solve_checked
from pfnav.scenario import Scenario, merge
from pfnav.simulate import simulate
from pfnav.terrain import GridTraversability, sample_on_grid

EXPERIMENT = "scale"
#: Stages of a case that make up its total, in order.
STAGES = ("data", "operators", "assembly", "solve", "simulate")
#: Columns of figures/table_scale.csv.
COLUMNS = (
    "map",
    "backend",
    "side",
    "n_rbf",
    "n_samples",
    *(f"seconds_{s}" for s in STAGES),
    "seconds_total",
    "cpu_seconds_total",
    "peak_rss_mb",
    *(f"peak_mb_{s}" for s in STAGES),
    "solver_seconds",
    "gamma",
    "predicted",
    "simulated",
    "reached",
    "int_b_ds",
    "fmm_int_b_ds",
    "cost_ratio_fmm",
)


# -- maps: name -> builder(scale_cfg, experiments_cfg, side) returning (case cfg, start) -----
MAPS: dict[str, Callable] = {}


def scale_map(name: str):
    """Register a map builder under ``name`` (decorator)."""

    def register(builder):
        MAPS[name] = builder
        return builder

    return register


@scale_map("astar")
def astar_case(scale_cfg: dict, base: dict, side: int) -> tuple[dict, np.ndarray]:
    """The A* comparison's map b2 with ``side^2`` centres and one start's h0 disc.

    ``base`` is the config section ``astar``; the case keeps its dynamics, domain, target,
    terrain and program, and replaces the basis, the data size, the backend and the
    program keys that the chain does not read.
    """
    start = int(scale_cfg["start"])
    initial = base["sets"]["initial"]
    if not 0 <= start < len(initial):
        raise InputError(
            f"scale.start {start}; expected an index into astar.sets.initial (0..{len(initial) - 1})"
        )
    p = scale_cfg["program"]
    cfg = merge(
        base,
        {
            "basis": {"shape": [side, side]},
            "data": {"n_samples": int(scale_cfg["samples_per_rbf"]) * side * side},
            "seed": int(scale_cfg["seed"]),
            "operators": {
                "method": "upwind",
                "bandwidth": float(scale_cfg["bandwidth"]),
                "stencil": scale_cfg["stencil"],
            },
            "sets": {"initial": [initial[start]]},
            "program": {
                "initial_fit": None,  # the chain's source is h0 at the centres
                "unit_cost_weights": None,
                "gamma": p["gamma"],
                "boundary_layers": int(p["boundary_layers"]),
                "quadrature_per_spacing": int(p["quadrature_per_spacing"]),
            },
            "simulation": {"n_trajectories": int(scale_cfg["n_trajectories"])},
        },
    )
    return cfg, np.array(initial[start]["centre"], dtype=float)


BACKENDS = ("upwind",)


def case_name(map_name: str, backend: str, side: int) -> str:
    return f"{map_name}_{backend}_{int(side)}"


# -- the program: the one call into pfnav.markov's program builder and solver ----------------
def solve_program(cfg: dict, sc: Scenario, model, profile: StageProfile):
    """Assemble and solve the chain's program, as two measured stages.

    The only place this experiment builds and solves a program
    (:func:`pfnav.pipeline.problem_for` -> :func:`pfnav.program.build_problem` and
    :func:`pfnav.program.solve_checked`, the one program of every backend).

    Returns
    -------
    solution : pfnav.program.NavigationSolution
    timings : dict
        The builder's and the solver's own timings (``assemble``, ``solve``,
        ``cvxpy_total``...), seconds.
    """
    solver = cfg["program"].get("solver", "CLARABEL")
    options = dict(cfg["program"].get("solver_options") or {})
    with profile.stage("assembly"):
        problem = problem_for(cfg, sc, model)
    with profile.stage("solve"):
        solution = solve_checked(problem, solver, solver_options=options)
    timings = {**{f"problem_{k}": float(v) for k, v in problem.timings.items()}}
    timings.update({f"solution_{k}": float(v) for k, v in solution.timings.items()})
    return solution, timings


def fmm_reference(cfg: dict, sc: Scenario, start: np.ndarray, spacing: float):
    """Fast marching on a grid of ``spacing`` over the domain, and that grid's map.

    Returns ``(PlannedPath, GridTraversability)``; every path of the case is scored on the
    returned map.
    """
    lo, hi = sc.domain.lower, sc.domain.upper
    shape = tuple(int(round((hi[i] - lo[i]) / spacing)) + 1 for i in range(2))
    extent = (lo[0], hi[0], lo[1], hi[1])
    values = sample_on_grid(sc.traversability, extent, shape)
    c = cfg["comparison"]
    path = fast_marching(
        values,
        extent,
        start,
        sc.target.centre,
        sc.target.radius,
        b_floor=float(c["fmm_b_floor"]),
        order=int(c["fmm_order"]),
    )
    return path, GridTraversability(values, extent)


def run_case(scale_cfg: dict, experiments: dict, map_name: str, backend: str, side: int) -> dict:
    """Run one case end to end; returns its record (JSON-ready)."""
    if map_name not in MAPS:
        raise InputError(f"scale map {map_name!r}; expected one of {sorted(MAPS)}")
    if backend not in BACKENDS:
        raise InputError(f"scale backend {backend!r}; expected one of {BACKENDS}")
    side = int(side)
    if side < 2:
        raise InputError(f"scale side {side}; expected at least 2 centres a side")
    name = case_name(map_name, backend, side)
    base = experiments[scale_cfg["maps"][map_name]]
    cfg, start = MAPS[map_name](scale_cfg, base, side)
    sc = Scenario.from_config(cfg, name)
    profile = StageProfile(log=lambda line: log(EXPERIMENT, f"{name}: {line}"))
    with profile.stage("data"):
        data = generate_snapshots(
            sc.dynamics,
            sc.domain,
            int(cfg["data"]["n_samples"]),
            float(cfg["data"]["dt"]),
            seed=int(cfg["seed"]),
            sampling=cfg["data"].get("sampling", "sobol"),
        )
    with profile.stage("operators"):
        model = (
            UpwindMarkovEstimator(
                sc.basis, float(cfg["operators"]["bandwidth"]), cfg["operators"]["stencil"]
            )
            .fit(data)
            .model_
        )
    del data
    with profile.stage("fast_marching"):
        fmm, b_grid = fmm_reference(cfg, sc, start, float(scale_cfg["fmm_grid_spacing"]))
    fmm_cost = score_path(fmm.path, b_grid).cost
    factor = scale_cfg["program"].get("gamma_over_fmm")
    if factor is not None:  # an active budget: a little above the continuous optimum
        if not (np.isfinite(factor) and factor > 1):
            raise InputError(f"scale.program.gamma_over_fmm {factor!r}; expected a number > 1")
        cfg = merge(cfg, {"program": {"gamma": float(factor) * fmm_cost}})
    solution, timings = solve_program(cfg, sc, model, profile)
    s = cfg["simulation"]
    with profile.stage("simulate"):
        fb = DensityFeedback(sc.basis, solution.v, solution.w, form=s.get("feedback", "ratio"))
        from_start = simulate(
            sc.dynamics,
            fb,
            start[None, :],
            domain=sc.domain,
            target=sc.target,
            obstacles=sc.obstacles,
            traversability=sc.traversability,
            dt=float(s["dt"]),
            t_max=float(s["t_max"]),
        )
        from_h0 = run_closed_loop(cfg, sc, solution.v, solution.w)
    states = from_start.states[0]
    path = states[~np.isnan(states[:, 0]), :2]
    pf_cost = score_path(path, b_grid).cost
    stages = profile.summary()
    return {
        "map": map_name,
        "backend": backend,
        "side": side,
        "n_rbf": int(sc.basis.size),
        "n_samples": int(cfg["data"]["n_samples"]),
        "stages": stages,
        "seconds_total": float(sum(stages[k]["seconds"] for k in STAGES)),
        "cpu_seconds_total": float(sum(stages[k]["cpu_seconds"] for k in STAGES)),
        "peak_rss_mb": float(max(stages[k]["peak_rss_mb"] for k in STAGES)),
        "timings": timings,
        "status": solution.status,
        "predicted": float(solution.traversability),
        "simulated": float(from_h0.metrics["int_b_dt"].mean()),
        "reached_h0": int(from_h0.metrics["reached"].sum()),
        "n_h0": int(len(from_h0.metrics)),
        "reached": bool(from_start.metrics.iloc[0]["reached"]),
        "int_b_ds": float(pf_cost),
        "fmm_int_b_ds": float(fmm_cost),
        "fmm_reached": bool(fmm.reached),
        "cost_ratio_fmm": float(pf_cost / fmm_cost),
        "start": start.tolist(),
        "gamma": cfg["program"]["gamma"],
        "gamma_over_fmm": factor,
    }


def stage_case(
    scale_cfg: dict, experiments: dict, map_name: str, backend: str, side: int, out_json
) -> dict:
    """Run one case and write its record (atomically)."""
    record = run_case(scale_cfg, experiments, map_name, backend, side)
    write_json_atomic(out_json, record)
    log(
        EXPERIMENT,
        f"{case_name(map_name, backend, side)}: {record['seconds_total']:.1f} s, peak "
        f"{record['peak_rss_mb']:.0f} MB, int b ds {record['int_b_ds']:.4g} = "
        f"{record['cost_ratio_fmm']:.3f} x fast marching",
    )
    return record


def case_row(record: dict) -> dict:
    """One row of the table from a case record."""
    row = {k: record[k] for k in ("map", "backend", "side", "n_rbf", "n_samples")}
    for s in STAGES:
        row[f"seconds_{s}"] = record["stages"][s]["seconds"]
        row[f"peak_mb_{s}"] = record["stages"][s]["peak_mb"]
    row["seconds_total"] = record["seconds_total"]
    row["cpu_seconds_total"] = record["cpu_seconds_total"]
    row["peak_rss_mb"] = record["peak_rss_mb"]
    row["solver_seconds"] = record["timings"].get("solution_solve", float("nan"))
    for k in (
        "gamma",
        "predicted",
        "simulated",
        "reached",
        "int_b_ds",
        "fmm_int_b_ds",
        "cost_ratio_fmm",
    ):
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
        for s, marker in zip(("total", *STAGES), "o^sDvx", strict=True):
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
    """∫ b ds of the closed loop over fast marching, and simulated over predicted, vs P."""
    fig, ax = plt.subplots(figsize=(6, 4.2))
    for (map_name, backend), g in table.groupby(["map", "backend"]):
        p = g["n_rbf"].to_numpy()
        ax.semilogx(p, g["cost_ratio_fmm"], "o-", label=f"{map_name}/{backend}: ∫b ds / FMM")
        ax.semilogx(
            p, g["simulated"] / g["predicted"], "s--", label=f"{map_name}/{backend}: sim / pred"
        )
    ax.axhline(1.0, color="k", lw=0.8)
    ax.set(xlabel="centres P", ylabel="ratio", title="convergence with resolution")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    return fig


def save_fig_scale(table_csv, out) -> None:
    fig = fig_scale(pd.read_csv(table_csv))
    save_figure(fig, out)
    plt.close(fig)


def save_fig_convergence(table_csv, out) -> None:
    fig = fig_convergence(pd.read_csv(table_csv))
    save_figure(fig, out)
    plt.close(fig)


def case_path(results_dir, map_name: str, backend: str, side: int) -> Path:
    return Path(results_dir) / f"{case_name(map_name, backend, side)}.json"
