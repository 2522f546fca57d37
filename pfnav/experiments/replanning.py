"""Driving into an unknown map (issue 24): the suite's worlds, a sensor radius and a plan
every ``T`` seconds, against fast marching from scratch and the full-knowledge plan.

Per world (:func:`run_world`, rule ``replanning_world``): the world of
:func:`pfnav.workflow.random_scenarios.random_scenario` (its gridded-hill map on the suite's 60 x 60 cells,
start and goal centres, goal radius and obstacle discs, as :mod:`pfnav.experiments.suite_cli`
hands them to ``pfnav plan``), then

* ``pfnav``: :func:`pfnav.planning.drive.drive` with the config's sensor, period and the
  vehicle's plan settings (``replanning.vehicles``);
* ``fast_marching``: :func:`pfnav.planning.drive.drive_fast_marching`, the same sensor and
  period;
* ``full_knowledge``: one pfnav plan on the true map and obstacle cells (the same settings,
  no horizon: the closed loop to the goal);
* the reference: the full-knowledge fast-marching optimum of ∫ b ds
  (:func:`pfnav.baselines.fast_marching.pooled_fast_marching`).

Every path is scored on the true map by :func:`pfnav.baselines.path_metrics.line_integral`.
``summary.json`` holds one row per method (:data:`DRIVE_COLUMNS`) and ``drives.npz`` the
tracks and the successive plans (for the figure).

Aggregation: :func:`write_tables` -> ``figures/table_<set>_drives.csv`` (one row per world
and method), ``figures/table_<set>.csv`` and ``.md`` (per vehicle and method: the issue's
numbers, :func:`statistics`); :func:`save_figure` -> ``figures/fig_<set>.png``.
"""

from __future__ import annotations

import math
import time
from pathlib import Path

import numpy as np
import pandas as pd

from pfnav.baselines.fast_marching import pooled_fast_marching
from pfnav.baselines.path_metrics import line_integral
from pfnav.errors import InfeasibleProblemError, InputError
from pfnav.io import atomic_path, read_json, save_npz_atomic, write_json_atomic
from pfnav.maps.grids import obstacle_cells
from pfnav.planning import Planner, PlanSettings
from pfnav.planning.drive import Sensor, drive, drive_fast_marching
from pfnav.workflow.random_scenarios import gridded_hills, random_scenario
from pfnav.world.sets import Disc
from pfnav.world.terrain import GridTraversability

#: the methods of a world, in the table's order
METHODS = ("pfnav", "fast_marching", "full_knowledge")
#: columns of figures/table_<set>_drives.csv
DRIVE_COLUMNS = (
    "vehicle", "seed", "method", "outcome", "reached", "collided", "traversability",
    "fmm_optimum", "ratio_fmm", "ratio_full", "time", "length", "n_plans", "n_periods",
    "first_plan_seconds", "update_seconds_median", "update_seconds_max", "message",
)  # fmt: skip


def world(vehicle: str, seed: int, suite: dict) -> dict:
    """The suite world of ``(vehicle, seed)``: ``values`` (n1, n2), ``extent``, ``start``,
    ``goal``, ``goal_radius``, ``obstacles`` (discs)."""
    cfg = random_scenario(vehicle, int(seed), suite)
    lo, hi = cfg["domain"]["lower"], cfg["domain"]["upper"]
    extent = (float(lo[0]), float(hi[0]), float(lo[1]), float(hi[1]))
    target = cfg["sets"]["target"]
    return {
        "values": np.asarray(gridded_hills(cfg["terrain"], extent).values, dtype=float),
        "extent": extent,
        "start": np.asarray(cfg["sets"]["initial"][0]["centre"], dtype=float),
        "goal": np.asarray(target["centre"], dtype=float),
        "goal_radius": float(target["radius"]),
        "obstacles": [
            Disc(np.asarray(o["centre"], dtype=float), float(o["radius"]))
            for o in cfg["sets"].get("obstacles", [])
        ],
    }


def sensor_of(settings: dict) -> Sensor:
    """The :class:`Sensor` of the ``replanning`` section."""
    s = settings["sensor"]
    return Sensor.from_config(s["radius"], s["prior"], s["prior_values"])


def _full_knowledge(settings: PlanSettings, w: dict, mask, b) -> dict:
    t0 = time.perf_counter()
    try:
        plan = Planner(settings).plan(
            w["values"], w["extent"], w["start"], w["goal"], goal_radius=w["goal_radius"],
            obstacle_mask=mask,
        )  # fmt: skip
    except (InputError, InfeasibleProblemError) as err:
        row = {"outcome": "plan_failed", "reached": False, "collided": False,
               "traversability": math.nan, "time": math.nan, "length": math.nan,
               "message": f"{type(err).__name__}: {err}"}  # fmt: skip
        return {
            **row,
            "n_plans": 1,
            "n_periods": 0,
            "first_plan_seconds": time.perf_counter() - t0,
        }, None
    outcome = "reached" if plan.reached else "collided" if plan.collided else "not_reached"
    row = {
        "outcome": outcome, "reached": bool(plan.reached), "collided": bool(plan.collided),
        "traversability": line_integral(plan.path, b), "time": float(plan.time),
        "length": float(plan.length), "n_plans": 1, "n_periods": 0,
        "first_plan_seconds": time.perf_counter() - t0, "message": "",
    }  # fmt: skip
    return row, plan


def run_world(
    settings: dict, suite: dict, out_summary, *, vehicle: str, seed: int, log=None
) -> dict:
    """Drive one world by every method (module docstring) and write its summary.

    Parameters
    ----------
    settings : dict   the ``replanning`` config section
    suite : dict      the ``suite`` section (its worlds)
    out_summary : path
        ``.../summary.json``; ``drives.npz`` (tracks, plans, the map) goes beside it.

    Returns
    -------
    dict
        ``{"vehicle", "seed", "rows": [one row per method (DRIVE_COLUMNS)], "seconds"}``.
    """
    say = log or (lambda msg: None)
    if vehicle not in settings["vehicles"]:
        raise InputError(
            f"vehicle {vehicle!r}; expected one of replanning.vehicles {sorted(settings['vehicles'])}"
        )
    t_all = time.perf_counter()
    w = world(vehicle, seed, suite)
    plan_settings = PlanSettings.from_config(settings["vehicles"][vehicle])
    sensor = sensor_of(settings)
    mask = obstacle_cells(w["values"].shape, w["extent"], w["obstacles"])
    b = GridTraversability(w["values"], w["extent"])
    optimum = pooled_fast_marching(
        w["values"], w["extent"], w["start"], w["goal"], w["goal_radius"], blocked=mask,
        max_side=int(settings["fast_marching"]["max_side"]),
    )  # fmt: skip
    fmm = line_integral(optimum.path, b) if optimum.reached else math.nan
    common = dict(
        goal_radius=w["goal_radius"], sensor=sensor, period=float(settings["period"]),
        t_max=float(settings["t_max"]), obstacles=w["obstacles"],
    )  # fmt: skip
    planner = Planner(plan_settings)
    pf = drive(
        planner, w["values"], w["extent"], w["start"], w["goal"], horizon=settings["horizon"],
        log=lambda m: say(f"replanning/{vehicle}/{seed}: {m}"), **common,
    )  # fmt: skip
    cell = np.hypot(
        *(np.subtract(w["extent"][1::2], w["extent"][::2]) / (np.array(w["values"].shape) - 1))
    )
    fm = drive_fast_marching(
        w["values"], w["extent"], w["start"], w["goal"], speed=plan_settings.speed,
        max_side=int(settings["fast_marching"]["max_side"]),
        clearance=float(settings["fast_marching"]["clearance_cells"]) * cell, **common,
    )  # fmt: skip
    full, full_plan = _full_knowledge(plan_settings, w, mask, b)
    rows = []
    for method, rec in (
        ("pfnav", pf.record()),
        ("fast_marching", fm.record()),
        ("full_knowledge", full),
    ):
        row = {"vehicle": vehicle, "seed": int(seed), "method": method, "fmm_optimum": fmm}
        row.update({k: rec.get(k, math.nan) for k in DRIVE_COLUMNS if k not in row})
        row["ratio_fmm"] = row["traversability"] / fmm if row["reached"] else math.nan
        row["ratio_full"] = (
            row["traversability"] / full["traversability"]
            if row["reached"] and full["reached"] else math.nan
        )  # fmt: skip
        if method != "full_knowledge":
            row["update_seconds"] = rec["update_seconds"]
        rows.append(row)
    out_summary = Path(out_summary)
    arrays = {
        "values": w["values"], "extent": np.array(w["extent"]), "start": w["start"],
        "goal": w["goal"], "goal_radius": np.array(w["goal_radius"]),
        "obstacles": np.array([[*o.centre, o.radius] for o in w["obstacles"]]).reshape(-1, 3),
        "optimum": optimum.path,
        "full_knowledge": full_plan.path if full_plan is not None else np.zeros((0, 2)),
    }  # fmt: skip
    for name, d in (("pfnav", pf), ("fast_marching", fm)):
        arrays[f"{name}_track"] = d.track
        arrays[f"{name}_seen"] = d.seen
        arrays[f"{name}_plan_starts"] = np.array([p.start[:2] for p in d.plans]).reshape(-1, 2)
        for k, p in enumerate(d.plans):
            arrays[f"{name}_plan_{k}"] = p.path
    save_npz_atomic(out_summary.parent / "drives.npz", **arrays)
    summary = {"vehicle": vehicle, "seed": int(seed), "rows": rows,
               "seconds": time.perf_counter() - t_all}  # fmt: skip
    write_json_atomic(out_summary, summary)
    say(
        f"replanning/{vehicle}/{seed}: pfnav {pf.outcome}, ratio to full knowledge "
        f"{rows[0]['ratio_full']:.3f}, {len(pf.plans)} plans, update median "
        f"{rows[0]['update_seconds_median']:.3f} s; fast marching {fm.outcome} "
        f"({summary['seconds']:.1f} s)"
    )
    return summary


def write_tables(summaries, out_drives, out_csv, out_md) -> pd.DataFrame:
    """The per-drive table, the statistics (:func:`statistics`) as CSV and Markdown."""
    rows, seconds = [], {}
    for path in summaries:
        rec = read_json(path)
        if "rows" not in rec:
            raise InputError(f"replanning summary {path} has no rows; expected a run_world record")
        for row in rec["rows"]:
            rows.append({c: row.get(c) for c in DRIVE_COLUMNS})
            seconds[(row["vehicle"], row["method"])] = seconds.get(
                (row["vehicle"], row["method"]), []
            ) + list(row.get("update_seconds", []))
    if not rows:
        raise InputError("no replanning summaries given; expected at least one")
    drives = pd.DataFrame(rows, columns=list(DRIVE_COLUMNS))
    drives["method"] = pd.Categorical(drives["method"], METHODS, ordered=True)
    drives = drives.sort_values(["vehicle", "method", "seed"], ignore_index=True)
    with atomic_path(out_drives, ".csv") as tmp:
        drives.to_csv(tmp, index=False)
    stats = statistics(drives, seconds)
    with atomic_path(out_csv, ".csv") as tmp:
        stats.to_csv(tmp, index=False, float_format="%.4g")
    with atomic_path(out_md, ".md") as tmp:
        Path(tmp).write_text(markdown(stats))
    return stats


def _med(x) -> float:
    x = pd.to_numeric(pd.Series(x), errors="coerce").to_numpy(float)
    x = x[np.isfinite(x)]
    return float(np.median(x)) if x.size else math.nan


def statistics(drives: pd.DataFrame, update_seconds: dict) -> pd.DataFrame:
    """Per (vehicle, method): drives, reached %, collided, median / max ∫ b ds over the
    full-knowledge fast-marching optimum, median ∫ b ds over the full-knowledge pfnav plan,
    seconds per update (median and max over every update of every drive) and plans per
    drive (median, max)."""
    out = []
    for (vehicle, method), g in drives.groupby(["vehicle", "method"], sort=True, observed=True):
        ups = np.asarray(update_seconds.get((vehicle, method), []), dtype=float)
        ratio = pd.to_numeric(g["ratio_fmm"], errors="coerce")
        out.append(
            {
                "vehicle": vehicle,
                "method": method,
                "drives": len(g),
                "reached_pct": 100.0 * float(g["reached"].astype(bool).mean()),
                "collided": int(g["collided"].astype(bool).sum()),
                "median_ratio_fmm": _med(ratio),
                "max_ratio_fmm": float(ratio.max()) if ratio.notna().any() else math.nan,
                "median_ratio_full": _med(g["ratio_full"]),
                "update_seconds_median": float(np.median(ups)) if ups.size else math.nan,
                "update_seconds_max": float(ups.max()) if ups.size else math.nan,
                "median_plans": _med(g["n_plans"]),
                "max_plans": int(pd.to_numeric(g["n_plans"]).max()),
                "median_first_plan_seconds": _med(g["first_plan_seconds"]),
            }
        )
    return pd.DataFrame(out)


def _fmt(v, digits: int = 3) -> str:
    if isinstance(v, float):
        return (
            "-"
            if not math.isfinite(v)
            else f"{v:.{digits}g}"
            if abs(v) < 1
            else f"{v:.{digits + 1}g}"
        )
    return str(v)


def markdown(stats: pd.DataFrame) -> str:
    """The statistics as a Markdown table."""
    head = (
        "| vehicle | method | drives | reached % | collided | ∫ b ds / FM optimum (median, max) "
        "| ∫ b ds / full-knowledge plan (median) | seconds per update (median, max) | plans (median, max) |"
    )
    lines = [head, "|" + "---|" * 9]
    for r in stats.to_dict("records"):
        lines.append(
            f"| {r['vehicle']} | {r['method']} | {r['drives']} | {r['reached_pct']:.1f} | "
            f"{r['collided']} | {_fmt(r['median_ratio_fmm'])}, {_fmt(r['max_ratio_fmm'])} | "
            f"{_fmt(r['median_ratio_full'])} | {_fmt(r['update_seconds_median'])}, "
            f"{_fmt(r['update_seconds_max'])} | {_fmt(r['median_plans'])}, {r['max_plans']} |"
        )
    return "\n".join(lines) + "\n"


def figure_drive(settings: dict, suite: dict, vehicle: str, seed: int) -> dict:
    """The pfnav drive of ``(vehicle, seed)`` again, each plan's closed loop simulated to the
    goal (``horizon=None``), for the figure: ``{"track": (K, 2), "plans": [(K_i, 2), ...],
    "starts": (n, 2)}``. Its track is the measured drive's wherever every period saw new
    cells (the same updates); where one saw none it follows the plan before instead of a
    plan from the new start on the same map."""
    w = world(vehicle, seed, suite)
    d = drive(
        Planner(PlanSettings.from_config(settings["vehicles"][vehicle])), w["values"],
        w["extent"], w["start"], w["goal"], goal_radius=w["goal_radius"],
        sensor=sensor_of(settings), period=float(settings["period"]),
        t_max=float(settings["t_max"]), obstacles=w["obstacles"], horizon=None,
    )  # fmt: skip
    starts = np.array([p.start[:2] for p in d.plans]).reshape(-1, 2)
    return {"track": d.track, "plans": [p.path for p in d.plans], "starts": starts}


def save_figure(settings: dict, suite: dict, drives_npz: dict, out_png) -> None:
    """One panel per world (``{label: (vehicle, seed, drives.npz of run_world)}``): the
    true map, the obstacles, the cells seen, the successive plans (thin, each simulated to
    the goal by :func:`figure_drive`), the track (thick), the fast-marching drive and the
    full-knowledge plan."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, len(drives_npz), figsize=(6 * len(drives_npz), 5.6), squeeze=False)
    for ax, (label, (vehicle, seed, path)) in zip(axes[0], drives_npz.items(), strict=True):
        with np.load(path) as f:
            d = {k: f[k] for k in f.files}
        shown = figure_drive(settings, suite, vehicle, int(seed))
        e = d["extent"]
        ax.imshow(d["values"].T, origin="lower", extent=tuple(e), cmap="Greys", vmin=0, vmax=1)
        ax.contour(
            np.linspace(e[0], e[1], d["values"].shape[0]), np.linspace(e[2], e[3], d["values"].shape[1]),
            d["pfnav_seen"].T.astype(float), levels=[0.5], colors="tab:cyan", linewidths=0.8,
        )  # fmt: skip
        for x, y, r in d["obstacles"]:
            ax.add_patch(plt.Circle((x, y), r, color="tab:red", alpha=0.6))
        n = len(shown["plans"])
        cmap = plt.get_cmap("viridis")
        for k, p in enumerate(shown["plans"]):
            ax.plot(p[:, 0], p[:, 1], color=cmap(k / max(n - 1, 1)), lw=0.8, alpha=0.8)
        ps = shown["starts"]
        ax.plot(ps[:, 0], ps[:, 1], "o", color="tab:orange", ms=3, label=f"plans ({n})")
        ax.plot(*d["pfnav_track"].T, color="tab:orange", lw=2.2, label="pfnav drive")
        ax.plot(
            *d["fast_marching_track"].T,
            color="tab:blue",
            lw=1.2,
            ls="--",
            label="fast marching drive",
        )
        if len(d["full_knowledge"]):
            ax.plot(*d["full_knowledge"].T, color="k", lw=1.0, ls=":", label="full-knowledge plan")
        ax.add_patch(
            plt.Circle(tuple(d["goal"]), float(d["goal_radius"]), fill=False, color="tab:green")
        )
        ax.plot(*d["start"], "s", color="tab:green")
        ax.set_xlim(e[0], e[1])
        ax.set_ylim(e[2], e[3])
        ax.set_aspect("equal")
        ax.set_title(
            f"{label} ({vehicle}, seed {seed}): track and successive plans (cyan: seen)", fontsize=9
        )
        ax.legend(fontsize=7, loc="best")
    fig.tight_layout()
    with atomic_path(out_png, ".png") as tmp:
        fig.savefig(tmp, dpi=110)
    plt.close(fig)
