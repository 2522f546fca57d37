"""``pfnav plan``'s run and outputs: read the map, plan, and write ``path.csv``,
``summary.json``, ``plan.png`` (and ``path.geojson``) into the output directory, all at once
and without touching a file pfnav did not write (see :mod:`pfnav.cli`)."""

from __future__ import annotations

import csv
import json
import math
import os
import shutil
import tempfile
import time
from pathlib import Path

import numpy as np

from pfnav.cli_model import planner_for, save_model_after
from pfnav.cli_options import settings_from_args
from pfnav.errors import InputError

#: what marks a directory as an earlier ``pfnav plan``: summary.json's "written_by"
WRITTEN_BY = "pfnav plan"
#: every file ``pfnav plan`` may write; a rerun replaces (or removes) only these
OUTPUT_FILES = ("path.csv", "path.geojson", "plan.png", "summary.json")


def earlier_outputs(out: Path) -> set[str]:
    """pfnav's own files in ``out`` (from an earlier plan), or raise :class:`InputError`.

    ``out`` may be missing, empty, or an earlier plan (its ``summary.json`` says
    ``"written_by": "pfnav plan"``): then the files it lists under ``"outputs"`` are
    pfnav's and a rerun may replace them. Every other file in ``out`` is the user's and is
    kept. A non-empty directory that is not an earlier plan is refused.
    """
    if out.exists() and not out.is_dir():
        raise InputError(f"--out {str(out)!r} is a file; expected a directory path")
    if not out.is_dir() or not any(out.iterdir()):
        return set()
    summary = out / "summary.json"
    try:
        record = json.loads(summary.read_text())
        ok = isinstance(record, dict) and record.get("written_by") == WRITTEN_BY
    except (OSError, ValueError):
        ok = False
    if not ok:
        raise InputError(
            f"--out {str(out)!r} exists and is not an earlier pfnav plan (no summary.json "
            f"written by {WRITTEN_BY!r}); expected a new or empty directory"
        )
    listed = record.get("outputs", [])
    return {name for name in listed if name in OUTPUT_FILES and (out / name).is_file()}


def task_points(args, grid):
    """Start and goal in planning coordinates (``--lonlat-points`` converts from degrees)
    and the optional headings (degrees): ``(start, goal, start_heading, goal_heading)``."""
    out = []
    for name, raw in (("--start", args.start), ("--goal", args.goal)):
        p = np.asarray(raw, dtype=float)
        if p.size not in (2, 3):
            raise InputError(
                f"{name} {p.tolist()}; expected X Y or X Y HEADING (heading in degrees)"
            )
        if not np.all(np.isfinite(p[:2])):
            raise InputError(f"{name} {p[:2].tolist()}; expected finite coordinates X Y")
        if p.size == 3 and not np.isfinite(p[2]):
            raise InputError(f"{name} heading {float(p[2])!r}; expected a finite angle in degrees")
        out.append((p[:2], float(p[2]) if p.size == 3 else None))
    (start, start_heading), (goal, goal_heading) = out
    if args.lonlat_points:
        if grid.georef is None:
            raise InputError(
                f"--lonlat-points but {Path(grid.source).name} has no coordinate reference "
                "system; expected a GeoTIFF with a CRS, or --start and --goal in the map's "
                "coordinates"
            )
        start = grid.georef.from_lonlat(start, "--start")
        goal = grid.georef.from_lonlat(goal, "--goal")
    return start, goal, start_heading, goal_heading


def run_plan(args, log) -> int:
    from pfnav.maps import MapOptions, read_map
    from pfnav.maps.grids import discs_from_triples, traversability_grid
    from pfnav.planning import PlanSettings, stage_text
    from pfnav.profiling import StageProfile

    t_start = time.perf_counter()
    out = Path(args.out)
    earlier = earlier_outputs(out)
    settings = settings_from_args(PlanSettings, args)
    settings.check()
    obstacles = discs_from_triples(args.obstacle)
    profile = StageProfile()
    log(f"reading terrain {args.terrain}")
    with profile.stage("read"):
        grid = read_map(
            args.terrain,
            MapOptions(
                kind=args.kind,
                extent=None if args.extent is None else tuple(args.extent),
                orientation=args.orientation,
                lonlat=args.lonlat,
                band=args.band,
                unknown=args.unknown,
            ),
        )
    start, goal, start_heading, goal_heading = task_points(args, grid)
    log(
        f"terrain: {grid.kind} grid {grid.shape[0]} x {grid.shape[1]} over "
        f"[{grid.extent[0]:g}, {grid.extent[1]:g}] x [{grid.extent[2]:g}, {grid.extent[3]:g}]"
        + (f" {grid.units}" if grid.units else "")
        + f" ({stage_text(profile.records[-1])})"
    )
    with profile.stage("features"):
        values = traversability_grid(grid, args.weights, args.window, args.normalise_max)
    log(
        "features: "
        + ("b from elevation, slope and roughness" if grid.kind == "elevation" else "b as read")
        + f" ({stage_text(profile.records[-1])})"
    )
    planner, model_record = planner_for(args, settings, log)
    plan = planner.plan(
        values, grid.extent, start, goal, obstacles=obstacles, obstacle_mask=grid.obstacle_mask,
        obstacle_mask_label=grid.mask_label, start_heading=start_heading,
        goal_heading=goal_heading, log=log, profile=profile,
    )  # fmt: skip
    base_path = plan.baseline
    model_record = save_model_after(args, planner, model_record, log)
    from pfnav.world.terrain import GridTraversability

    b_map = GridTraversability(values, grid.extent)
    summary = {
        **{k: v for k, v in plan.record().items() if k != "planner"},
        "seconds": time.perf_counter() - t_start,
        "seconds_per_stage": plan.seconds,
        "terrain": {
            "file": str(args.terrain),
            "kind": grid.kind,
            "shape": list(values.shape),
            "extent": list(grid.extent),
            "units": grid.units or "file units",
            "orientation": args.orientation,
            "weights": list(args.weights) if grid.kind == "elevation" else None,
            "normalise_max": bool(args.normalise_max),
            "obstacle_mask_cells": int(grid.obstacle_mask.sum())
            if grid.obstacle_mask is not None
            else 0,
            "crs": None if grid.georef is None else grid.georef.input_label,
            "planning_crs": None if grid.georef is None else grid.georef.planning_crs,
        },
        "start": list(map(float, start)),
        "goal": list(map(float, goal)),
        "start_heading": start_heading,
        "goal_heading": goal_heading,
        "obstacles": [[*o.centre.tolist(), o.radius] for o in obstacles],
        "speed": settings.speed,
        "baseline": baseline_record(settings.baseline, base_path, plan, b_map),
        **({"model": model_record} if model_record is not None else {}),
    }
    log(f"writing {out}/path.csv, summary.json, plan.png")
    write_outputs(out, earlier, plan, summary, values, grid, obstacles, base_path, profile, log)
    log(
        f"done: {'reached' if plan.reached else 'did NOT reach'} the goal; int b ds "
        f"{plan.traversability:.4g}, length {plan.length:.4g}, time {plan.time:.4g} s, "
        f"{summary['seconds']:.1f} s in all"
    )
    return 0 if plan.reached else 1


def baseline_record(name: str, path, plan, b_map) -> dict:
    """summary.json's ``baseline``: which reference planner ran (``--baseline``), its
    seconds (stage ``baseline`` or ``baseline_process`` of ``plan.stages``) and, unless it is
    ``none``, its path's ``∫ b ds`` and length on the full map, ``reached``, the planner's
    own ``objective`` and pfnav's ``∫ b ds`` relative to it (``excess``)."""
    from pfnav.baselines.path_metrics import line_integral, path_length
    from pfnav.planning import BASELINE_PROCESS_STAGE, BASELINES

    stage = plan.stages.get(BASELINE_PROCESS_STAGE) or plan.stages.get("baseline") or {}
    record = {
        "name": name,
        "label": BASELINES[name].label,
        "seconds": stage.get("seconds"),
        "cpu_seconds": stage.get("cpu_seconds"),
        "separate_process": BASELINE_PROCESS_STAGE in plan.stages,
    }
    if path is None:
        return record
    cost = line_integral(path.path, b_map)
    return {
        **record,
        "traversability": cost,
        "length": path_length(path.path),
        "reached": bool(path.reached),
        "objective": float(path.objective),
        "message": path.message,
        "excess": plan.traversability / cost - 1 if cost > 0 else None,
    }


def write_outputs(
    out: Path,
    earlier: set[str],
    plan,
    summary,
    values,
    grid,
    obstacles,
    base_path,
    profile=None,
    log=None,
):
    """Write every output into a temporary directory beside ``out``, then move it in.

    A new ``out`` is the renamed temporary directory (all or nothing). Into an earlier
    plan each new file is moved with an atomic rename and the earlier plan's outputs that
    this run does not write are removed; files pfnav did not write are never touched.
    """
    from pfnav.io import write_json_atomic

    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{out.name}.", dir=out.parent))
    try:
        with open(tmp / "path.csv", "w", newline="") as f:
            w = csv.writer(f)
            car = plan.headings is not None
            w.writerow(["t", "x1", "x2", *(["heading_deg"] if car else []), "u1", "u2"])
            for k, (t, x, u) in enumerate(zip(plan.t, plan.path, plan.controls, strict=True)):
                head = [f"{math.degrees(plan.headings[k]):.9g}"] if car else []
                w.writerow(
                    [
                        f"{t:.6g}",
                        f"{x[0]:.12g}",
                        f"{x[1]:.12g}",
                        *head,
                        f"{u[0]:.9g}",
                        f"{u[1]:.9g}",
                    ]
                )
        if profile is None:
            _plot(tmp / "plan.png", plan, summary, values, grid, obstacles, base_path)
        else:
            from pfnav.planning import stage_text

            with profile.stage("plot"):
                _plot(tmp / "plan.png", plan, summary, values, grid, obstacles, base_path)
            if log is not None:
                log(f"plot: plan.png ({stage_text(profile.records[-1])})")
        if grid.georef is not None:
            from pfnav.maps.georef import path_geojson

            props = {
                "reached": bool(plan.reached),
                "traversability_int_b_ds": float(plan.traversability),
                "length": float(plan.length),
                "length_units": grid.units or "map units",
                "time_s": float(plan.time),
                "vehicle": summary["vehicle"],
            }
            write_json_atomic(tmp / "path.geojson", path_geojson(grid.georef, plan.path, props))
        written = sorted(p.name for p in tmp.iterdir()) + ["summary.json"]
        if profile is not None:  # every stage, the plot included
            summary = {**summary, "stages": profile.summary(), "peak_rss_mb": peak_rss(profile)}
        write_json_atomic(
            tmp / "summary.json", {"written_by": WRITTEN_BY, "outputs": written, **summary}
        )
        if not out.exists():
            tmp.rename(out)
            return
        out.mkdir(exist_ok=True)
        for name in written:  # summary.json last: it marks the directory as a complete plan
            if name != "summary.json":
                os.replace(tmp / name, out / name)
        for name in earlier - set(written):
            (out / name).unlink(missing_ok=True)
        os.replace(tmp / "summary.json", out / "summary.json")
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


#: the plot shows at most this many cells a side (block means of the map, any-pooled mask)
PLOT_CELLS = 800


def display_grid(values, max_cells: int, reduce) -> np.ndarray:
    """``values`` pooled by ``k x k`` blocks (``reduce``: ``np.mean``, ``np.any``) so that
    no side exceeds ``max_cells``; the grid itself when it is small enough.

    The edge blocks are partial (the grid is padded with its edge values). Display only:
    every number pfnav reports is computed on the full grid.
    """
    values = np.asarray(values)
    k = max(1, math.ceil(max(values.shape) / int(max_cells)))
    if k == 1:
        return values
    n1, n2 = values.shape
    m1, m2 = -(-n1 // k), -(-n2 // k)
    padded = np.pad(values, ((0, m1 * k - n1), (0, m2 * k - n2)), mode="edge")
    return reduce(padded.reshape(m1, k, m2, k), axis=(1, 3))


def peak_rss(profile) -> float:
    """The run's peak memory, MB: the process's largest peak, plus the peak of the
    baseline search when it ran in its own process beside the learning
    (stage ``baseline_process``, :class:`pfnav.planning.BaselineSearch`)."""
    from pfnav.planning import BASELINE_PROCESS_STAGE

    own = [r.peak_rss_mb for r in profile.records if r.name != BASELINE_PROCESS_STAGE]
    child = [r.peak_rss_mb for r in profile.records if r.name == BASELINE_PROCESS_STAGE]
    return float(max(own, default=0.0) + sum(child))


def _plot(path, plan, summary, values, grid, obstacles, base_path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.patches import Circle

    from pfnav.maps.grids import cell_edges

    ext = grid.extent
    fig, ax = plt.subplots(figsize=(7, 6.2), layout="constrained")
    shown = display_grid(values, PLOT_CELLS, np.mean)
    im = ax.imshow(
        shown.T,
        origin="lower",
        extent=cell_edges(values, ext),
        cmap="YlOrBr",
        vmin=0,
        interpolation="nearest",
    )
    fig.colorbar(im, ax=ax, fraction=0.046, pad=0.04, label="traversability b")
    if grid.obstacle_mask is not None and grid.obstacle_mask.any():
        mask = display_grid(grid.obstacle_mask, PLOT_CELLS, np.any)
        m_axes = (
            np.linspace(ext[0], ext[1], mask.shape[0]),
            np.linspace(ext[2], ext[3], mask.shape[1]),
        )
        ax.contourf(
            *np.meshgrid(*m_axes, indexing="ij"),
            mask.astype(float),
            levels=[0.5, 1.5],
            colors=["0.25"],
            alpha=0.8,
        )
    for i, o in enumerate(obstacles):
        ax.add_patch(
            Circle(
                o.centre, o.radius, color="0.25", alpha=0.85, label="obstacle" if i == 0 else None
            )
        )
    if base_path is not None:
        base = summary["baseline"]
        ax.plot(
            *base_path.path.T,
            "k--",
            lw=1.2,
            label=f"{base['label']}: ∫b ds {base['traversability']:.3g}",
        )
    ax.plot(
        *plan.path.T,
        color="tab:blue",
        lw=1.8,
        label=f"pfnav: ∫b ds {plan.traversability:.3g}, {plan.time:.3g} s",
    )
    ax.plot(*summary["start"], "o", color="tab:green", label="start")
    ax.add_patch(
        Circle(summary["goal"], plan.goal_radius, fill=False, lw=2, color="tab:green", label="goal")
    )
    ax.set_xlim(ext[0], ext[1])
    ax.set_ylim(ext[2], ext[3])
    ax.set_aspect("equal")
    unit = grid.units or "file units"
    ax.set_xlabel(f"$x_1$ [{unit}]")
    ax.set_ylabel(f"$x_2$ [{unit}]")
    ax.set_title(
        f"{Path(grid.source).name}: {'reached' if plan.reached else 'NOT reached'}, "
        f"{plan.vehicle}, {' x '.join(map(str, plan.basis_shape))} RBFs, {plan.operators}, "
        f"gamma {'none' if plan.gamma is None else f'{plan.gamma:.3g}'}",
        fontsize=10,
    )
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.1), fontsize=8, frameon=False, ncol=2)
    fig.savefig(path, dpi=130)
    plt.close(fig)
