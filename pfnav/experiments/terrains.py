"""Planning on real terrain: the authors' two maps and a real DEM (config key ``terrains``).

Per scenario: (a) :func:`pfnav.planning.plan_to_goal` (the paper's formulation), (b)
:func:`pfnav.baselines.authors_variant.plan_authors_variant` (the authors' code variant, where
configured), the grid optimum of :func:`pfnav.baselines.grid_planners.grid_optimum` and fast marching;
then a table and one figure per terrain. Every path is scored by one metric: ``∫ b ds``
of the bilinear map along the path (:func:`pfnav.baselines.path_metrics.line_integral`), its
length, and its time (simulated; for the grid optimum the fastest traversal at the speed
bound, ``sum max(|dx1|, |dx2|) / speed``).
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np
import pandas as pd

from pfnav.baselines.authors_variant import AuthorsSettings, plan_authors_variant
from pfnav.baselines.fast_marching import fast_marching
from pfnav.baselines.path_metrics import line_integral, path_length
from pfnav.io import atomic_path, read_json, save_npz_atomic, write_json_atomic
from pfnav.maps.grids import (
    DEFAULT_WEIGHTS,
    TerrainGrid,
    cell_edges,
    terrain_of,
    traversability_grid,
)
from pfnav.planning import PlanSettings, log_stderr, plan_to_goal
from pfnav.workflow.tables import table_lines
from pfnav.world.terrain import GridTraversability, sample_on_grid

EXPERIMENT = "terrains"
_log = log_stderr


# -- the experiment (config key ``terrains``) ---------------------------------------------------
def scenario_values(spec: dict, grid: TerrainGrid) -> np.ndarray:
    return traversability_grid(
        grid,
        spec.get("weights", DEFAULT_WEIGHTS),
        int(spec.get("window", 3)),
        bool(spec.get("normalise_max", False)),
    )


def grid_time(path: np.ndarray, speed: float) -> float:
    """Fastest traversal of a polyline with ``|u_j| <= speed``: ``sum max(|dx1|, |dx2|) / speed``."""
    return float(np.sum(np.max(np.abs(np.diff(path, axis=0)), axis=1)) / speed)


def continuous_optimum(values, extent, start, goal, goal_radius, max_cells: int = 401):
    """Fast marching on the bilinear map resampled to at most ``max_cells`` per side
    (at least 4 samples per cell of a small grid), so it approximates the continuous
    optimum of ``∫ b ds`` rather than that of the coarse cells."""
    n1, n2 = np.shape(values)
    refine = max(1, min(4, (max_cells - 1) // (max(n1, n2) - 1)))
    shape = ((n1 - 1) * refine + 1, (n2 - 1) * refine + 1)
    fine = sample_on_grid(GridTraversability(values, extent), extent, shape)
    return fast_marching(fine, extent, start, goal, goal_radius)


def run_scenario(cfg: dict, name: str, out_npz, out_json) -> dict:
    """Run (a) pfnav, (b) the authors' variant (if configured) and the grid optimum."""
    spec = cfg[name]
    _log(f"{EXPERIMENT}/{name}: loading terrain")
    grid = terrain_of(spec)
    values = scenario_values(spec, grid)
    # the table's grid-optimum row is the plan's baseline (fast marching is run below)
    settings = PlanSettings.from_config({"baseline": "grid_optimum", **spec["paper"]})

    def say(msg):
        _log(f"{EXPERIMENT}/{name}: {msg}")

    plan, grid_path = plan_to_goal(
        values, grid.extent, spec["start"], spec["goal"], settings=settings, log=say
    )
    b_map = GridTraversability(values, grid.extent)
    arrays = {
        "values": values,
        "extent": np.array(grid.extent),
        "pfnav_t": plan.t,
        "pfnav_path": plan.path,
        "pfnav_controls": plan.controls,
        "grid_path": grid_path.path,
    }
    if grid.kind == "elevation":
        arrays["elevation"] = grid.values
    res = np.linspace(0, 1, 121)
    pts = np.stack(
        np.meshgrid(
            grid.extent[0] + res * (grid.extent[1] - grid.extent[0]),
            grid.extent[2] + res * (grid.extent[3] - grid.extent[2]),
            indexing="ij",
        ),
        axis=-1,
    ).reshape(-1, 2)
    arrays["pfnav_density"] = plan.density(pts).reshape(121, 121)
    rows = {"pfnav": plan.record()}
    rows["grid_optimum"] = {
        "planner": "grid_optimum",
        "reached": bool(grid_path.reached),
        "collided": False,
        "success": bool(grid_path.reached),
        "traversability": line_integral(grid_path.path, b_map),
        "length": path_length(grid_path.path),
        "time": grid_time(grid_path.path, settings.speed),
        "graph_cost": grid_path.objective,
        "seconds": {"total": grid_path.seconds},
    }
    fm = continuous_optimum(values, grid.extent, spec["start"], spec["goal"], plan.goal_radius)
    arrays["fmm_path"] = fm.path
    rows["fast_marching"] = {
        "planner": "fast_marching",
        "reached": bool(fm.reached),
        "collided": False,
        "success": bool(fm.reached),
        "traversability": line_integral(fm.path, b_map),
        "length": path_length(fm.path),
        "time": grid_time(fm.path, settings.speed),
        "eikonal_cost": fm.objective,
        "seconds": {"total": fm.seconds},
    }
    if "authors" in spec:
        auth = plan_authors_variant(
            values,
            grid.extent,
            spec["start"],
            spec["goal"],
            plan.goal_radius,
            AuthorsSettings.from_config(spec["authors"]),
            log=say,
        )
        arrays.update(authors_t=auth.t, authors_path=auth.path, authors_controls=auth.controls)
        x_auth = auth.frame.to_frame(pts)
        arrays["authors_density"] = np.asarray(
            auth.basis.evaluate(x_auth) @ auth.solution.v
        ).reshape(121, 121)
        rows["authors"] = auth.record()
    record = {
        "terrain": name,
        "source": grid.source,
        "grid_shape": list(values.shape),
        "extent": list(grid.extent),
        "units": grid.units or "m",
        "start": list(map(float, spec["start"])),
        "goal": list(map(float, spec["goal"])),
        "speed": settings.speed,
        "planners": rows,
    }
    save_npz_atomic(out_npz, **arrays)
    write_json_atomic(out_json, record)
    return record


LABELS = {
    "pfnav": "(a) pfnav: paper's formulation",
    "authors": "(b) authors' code variant",
    "grid_optimum": "grid optimum (Dijkstra, 8-connected cells)",
    "fast_marching": "continuous optimum (fast marching)",
}


def terrain_table(records: Sequence[dict]) -> pd.DataFrame:
    rows = []
    for rec in records:
        for key in LABELS:
            r = rec["planners"].get(key)
            if r is None:
                continue
            rows.append(
                {
                    "terrain": rec["terrain"],
                    "planner": LABELS[key],
                    "success": bool(r["success"]),
                    "int_b_ds": r["traversability"],
                    "length": r["length"],
                    "time_s": r["time"],
                    "predicted_int_b_dt": r.get("predicted_traversability"),
                    "simulated_int_b_dt": r.get("traversability_dt"),
                    "n_rbf": r.get("n_rbf"),
                    "seconds": r["seconds"]["total"],
                }
            )
    return pd.DataFrame(rows)


#: the columns of ``figures/table_terrains.md``
TABLE_HEADER = (
    "terrain",
    "planner",
    "success",
    "∫ b ds",
    "length",
    "time [s]",
    "predicted ∫ b dt",
    "simulated ∫ b dt",
    "RBFs",
    "seconds",
)


def stage_table(json_paths, out_csv, out_md) -> pd.DataFrame:
    records = [read_json(p) for p in json_paths]
    table = terrain_table(records)
    with atomic_path(out_csv, ".csv") as tmp:
        table.to_csv(tmp, index=False, float_format="%.4f")
    units = {r["terrain"]: r["units"] for r in records}
    lines = [
        "# Terrains: the paper's formulation (a), the authors' code variant (b), the grid optimum",
        "",
        "One start point per terrain; every path scored by `∫ b ds` of the bilinear map "
        "(length units of the terrain: m for the authors' maps, km for the DEM), its length "
        "and its time (simulated; grid optimum: fastest traversal at the speed bound). "
        "success = reached the goal disc without entering an obstacle. seconds = wall clock "
        "of the whole planner (learning included).",
        "",
    ]

    def f(x, fmt="{:.3f}"):
        return "" if x is None or (isinstance(x, float) and np.isnan(x)) else fmt.format(x)

    lines += table_lines(
        TABLE_HEADER,
        (
            [
                f"{r.terrain} ({units[r.terrain]})",
                r.planner,
                "yes" if r.success else "no",
                f(r.int_b_ds),
                f(r.length, "{:.2f}"),
                f(r.time_s, "{:.1f}"),
                f(r.predicted_int_b_dt),
                f(r.simulated_int_b_dt),
                f(r.n_rbf, "{:.0f}"),
                f(r.seconds, "{:.1f}"),
            ]
            for _, r in table.iterrows()
        ),
    )
    with atomic_path(out_md, ".md") as tmp:
        tmp.write_text("\n".join(lines) + "\n")
    return table


# -- figures ------------------------------------------------------------------------------------
def terrain_figure(cfg: dict, name: str, npz, json_path):
    import matplotlib.pyplot as plt
    from matplotlib.colors import LightSource, LogNorm
    from matplotlib.patches import Circle

    rec = read_json(json_path)
    with np.load(npz) as f:
        a = dict(f)
    ext = tuple(a["extent"])
    rows = rec["planners"]
    has_dem = "elevation" in a
    panels = ["map", "pfnav_density"] + (["authors_density"] if "authors_density" in a else [])
    if has_dem:
        panels = ["elevation"] + panels
    fig, axes = plt.subplots(
        1, len(panels), figsize=(5.8 * len(panels), 5.6), squeeze=False, layout="constrained"
    )
    styles = {
        "pfnav": ("tab:blue", "-", "pfnav_path"),
        "authors": ("tab:red", "-", "authors_path"),
        "grid_optimum": ("k", "--", "grid_path"),
        "fast_marching": ("tab:purple", ":", "fmm_path"),
    }
    goal_r = rows["pfnav"]["goal_radius"]
    for ax, panel in zip(axes[0], panels, strict=True):
        if panel == "elevation":
            ls = LightSource(azdeg=315, altdeg=45)
            e = a["elevation"].T
            edges = cell_edges(a["elevation"], ext)
            im = ax.imshow(e, origin="lower", extent=edges, cmap="gist_earth")
            ax.imshow(
                ls.hillshade(e, vert_exag=0.05),
                origin="lower",
                extent=edges,
                cmap="gray",
                alpha=0.35,
            )
            fig.colorbar(im, ax=ax, fraction=0.046, pad=0.04, label="elevation [m]")
            ax.set_title("elevation (matplotlib's jacksboro_fault_dem)", fontsize=10)
        elif panel == "map":
            im = ax.imshow(
                a["values"].T,
                origin="lower",
                extent=cell_edges(a["values"], ext),
                cmap="YlOrBr",
                vmin=0,
                interpolation="nearest",
            )
            fig.colorbar(im, ax=ax, fraction=0.046, pad=0.04, label="traversability b")
            ax.set_title("traversability and paths", fontsize=10)
        else:
            dens = np.maximum(a[panel].T, 1e-6 * a[panel].max())
            im = ax.imshow(
                dens,
                origin="lower",
                extent=ext,
                cmap="viridis",
                norm=LogNorm(vmin=dens.max() * 1e-4, vmax=dens.max()),
            )
            fig.colorbar(im, ax=ax, fraction=0.046, pad=0.04, label="density rho (log)")
            which = "pfnav" if panel == "pfnav_density" else "authors"
            ax.set_title(f"density of {LABELS[which]}", fontsize=10)
        for key, (color, ls_, arr) in styles.items():
            if key not in rows or arr not in a:
                continue
            if panel.endswith("density") and key != panel.replace("_density", ""):
                continue
            r = rows[key]
            label = (
                f"{LABELS[key]}: {'reached' if r['success'] else 'failed'}, "
                f"∫b ds {r['traversability']:.3g}"
            )
            ax.plot(*a[arr].T, color=color, ls=ls_, lw=1.6, label=label)
        ax.plot(*rec["start"], "o", color="tab:green", ms=6, label="start")
        ax.add_patch(Circle(rec["goal"], goal_r, fill=False, lw=2, color="tab:green"))
        ax.set_xlim(ext[0], ext[1])
        ax.set_ylim(ext[2], ext[3])
        ax.set_aspect("equal")
        unit = rec["units"]
        ax.set_xlabel(f"$x_1$ [{unit}]")
        ax.set_ylabel(f"$x_2$ [{unit}]")
        if panel == "map":
            ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.13), fontsize=8, frameon=False)
    p = rows["pfnav"]
    fig.suptitle(
        f"{name}: {p['basis_shape'][0]} x {p['basis_shape'][1]} RBFs, gamma = "
        f"{p['gamma']:.3g} (smallest feasible {p['min_gamma']:.3g}), speed bound "
        f"{rec['speed']:g} {rec['units']}/s",
        fontsize=11,
    )
    return fig


def save_terrain_figure(cfg: dict, name: str, npz, json_path, out) -> None:
    from pfnav.workflow.plotting import save_figure

    save_figure(terrain_figure(cfg, name, npz, json_path), out)


def run_all(cfg: dict, results_dir, names: Sequence[str] | None = None) -> list[dict]:
    """Run every scenario whose artefacts are missing (for the notebook); return records."""
    out = []
    for name in names or [k for k in cfg if isinstance(cfg[k], dict) and "start" in cfg[k]]:
        d = Path(results_dir) / name
        npz, js = d / "plans.npz", d / "plans.json"
        if not (npz.exists() and js.exists()):
            run_scenario(cfg, name, npz, js)
        out.append(read_json(js))
    return out
