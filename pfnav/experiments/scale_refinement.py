"""Resolution where it matters (config ``scale.refinement``): solve on ``coarse^2`` centres,
then on ``fine^2`` centres restricted to the corridor the coarse solution uses
(:mod:`pfnav.planning.refinement`).

``figures/table_refinement.csv`` (:func:`stage_table_refinement`) and
``figures/fig_refinement.png`` set it against the uniform grids of
:mod:`pfnav.experiments.scale` at equal CPU seconds. Artefacts:
``results/scale/refined/{map}_{backend}_{coarse}_{fine}.json`` (:func:`stage_refined_case`).
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import matplotlib.pyplot as plt
import pandas as pd

from pfnav.errors import InputError
from pfnav.experiments.scale import (
    EXPERIMENT,
    build_case,
    case_snapshots,
    check_case,
    closed_loops,
    fit_chain,
    fmm_baseline,
    gamma_rule,
    quality_record,
    resolution_diagnostic,
    solve_program,
)
from pfnav.io import atomic_path, read_json, write_json_atomic
from pfnav.planning.refinement import (
    CorridorWall,
    RefinementSettings,
    corridor_mask,
    corridor_samples,
)
from pfnav.profiling import StageProfile
from pfnav.workflow.names import scale_refined_name as refined_name
from pfnav.workflow.pipeline import log
from pfnav.workflow.plotting import save_figure

#: Columns of figures/table_refinement.csv.
REFINEMENT_COLUMNS = (
    "map",
    "method",
    "coarse_side",
    "side",
    "n_rbf",
    "n_active",
    "corridor_fraction",
    "cpu_seconds_total",
    "seconds_total",
    "peak_rss_mb",
    "predicted",
    "simulated",
    "relaxation_ratio",
    "int_b_ds",
    "fmm_int_b_ds",
    "cost_ratio_fmm",
    "h0_cost_ratio_fmm",
    "program_ratio",
    "b_resolution_ratio",
    "chain_ratio",
)


def refined_path(results_dir, map_name: str, backend: str, coarse: int, fine: int) -> Path:
    return Path(results_dir) / "refined" / f"{refined_name(map_name, backend, coarse, fine)}.json"


def run_refined_case(
    scale_cfg: dict, experiments: dict, map_name: str, backend: str, coarse: int, fine: int
) -> dict:
    """Solve on ``coarse^2`` centres, then on ``fine^2`` centres restricted to the corridor
    the coarse solution uses (:mod:`pfnav.planning.refinement`); returns the record of the fine
    solve, its seconds counting both solves (``coarse_stages`` and ``stages``).

    The fine program's data are the corridor's snapshots (:func:`corridor_samples`), its
    walls an obstacle of the program (:class:`CorridorWall`, no inflow allowed); the
    closed loop, the soundness bound and fast marching see the map's own obstacles only.
    """
    coarse = check_case(scale_cfg, map_name, backend, coarse)
    fine = check_case(scale_cfg, map_name, backend, fine)
    if fine <= coarse:
        raise InputError(f"refinement {coarse} -> {fine}; expected a finer side than {coarse}")
    settings = RefinementSettings.from_config(scale_cfg["refinement"])
    name = refined_name(map_name, backend, coarse, fine)
    rule = gamma_rule(scale_cfg)
    if rule[0] == "gamma_over_fmm":
        raise InputError(
            "scale.program.gamma_over_fmm with refinement; expected gamma_over_min or gamma"
        )
    program = scale_cfg["program"]
    if program.get("obstacle_layers") or program.get("collision_budget"):
        raise InputError(
            "refinement needs obstacle_layers = 0 and collision_budget = 0 (no mass may enter "
            "the corridor's walls); expected neither set in scale.program"
        )

    coarse_profile = StageProfile(log=lambda line: log(EXPERIMENT, f"{name} coarse: {line}"))
    cfg_c, sc_c, start = build_case(scale_cfg, experiments, map_name, coarse, f"{name}/coarse")
    model_c = fit_chain(cfg_c, sc_c, coarse_profile)
    sol_c, _, _, _ = solve_program(cfg_c, sc_c, model_c, coarse_profile, rule)
    del model_c

    profile = StageProfile(log=lambda line: log(EXPERIMENT, f"{name} fine: {line}"))
    cfg, sc, _ = build_case(scale_cfg, experiments, map_name, fine, name)
    with profile.stage("corridor"):
        mask = corridor_mask(
            sc_c.basis,
            sol_c.v,
            sc.basis,
            sc.traversability,
            settings=settings,
            keep=(*sc.initial, sc.target),
        )
        wall = CorridorWall(sc.basis, mask)
    with profile.stage("data"):
        data = case_snapshots(cfg, sc)
        data = corridor_samples(data, sc.basis, mask, sprinkle_per_cell=settings.sprinkle_per_cell)
    model = fit_chain(cfg, sc, profile, data=data)
    walled = replace(sc, obstacles=(*sc.obstacles, wall))
    solution, timings, min_gamma, problem = solve_program(cfg, walled, model, profile, rule)
    gamma = problem.gamma
    from_start, from_h0 = closed_loops(cfg, sc, solution, problem, start, profile)
    fmm = fmm_baseline(scale_cfg, sc, start, map_name)
    b_grid = fmm.pop("scoring_map")
    quality = quality_record(
        scale_cfg, sc, solution, from_start, from_h0, fmm["fmm_int_b_ds"], b_grid
    )
    quality.update(resolution_diagnostic(scale_cfg, sc, map_name, min_gamma, quality["v_max"]))
    stages, coarse_stages = profile.summary(), coarse_profile.summary()
    every = [*coarse_stages.values(), *stages.values()]
    return {
        "map": map_name,
        "backend": backend,
        "method": "refined",
        "coarse_side": coarse,
        "side": fine,
        "n_rbf": int(sc.basis.size),
        "n_active": timings["n_active"],
        "n_corridor": wall.n_inside,
        "corridor_fraction": wall.n_inside / sc.basis.size,
        "n_samples": int(data.x.shape[0]),
        "stages": stages,
        "coarse_stages": coarse_stages,
        "seconds_total": float(sum(r["seconds"] for r in every)),
        "cpu_seconds_total": float(sum(r["cpu_seconds"] for r in every)),
        "peak_rss_mb": float(max(r["peak_rss_mb"] for r in every)),
        "timings": timings,
        "status": solution.status,
        "solver": solution.solver,
        "objective": float(solution.objective),
        **quality,
        **fmm,
        "coarse_predicted": float(sol_c.traversability),
        "start": start.tolist(),
        "gamma": gamma,
        "gamma_rule": rule[0],
        "min_gamma": min_gamma,
        "speed_bound": cfg["program"].get("speed_bound"),
        "solver_options": cfg["program"].get("solver_options"),
        "settings": {k: getattr(settings, k) for k in settings.__dataclass_fields__},
    }


def stage_refined_case(
    scale_cfg: dict, experiments: dict, map_name: str, backend: str, coarse, fine, out_json
) -> dict:
    """Run one refined case and write its record (atomically)."""
    record = run_refined_case(scale_cfg, experiments, map_name, backend, coarse, fine)
    write_json_atomic(out_json, record)
    log(
        EXPERIMENT,
        f"{refined_name(map_name, backend, coarse, fine)}: {record['cpu_seconds_total']:.1f} "
        f"CPU s, {record['n_active']} of {record['n_rbf']} centres, int b ds "
        f"{record['cost_ratio_fmm']:.3f} x fast marching, relaxation ratio "
        f"{record['relaxation_ratio']:.3f}",
    )
    return record


def refinement_row(record: dict) -> dict:
    """A row of the refinement table from a uniform or a refined case record."""
    row = {k: record.get(k) for k in REFINEMENT_COLUMNS}
    row["method"] = record.get("method", "uniform")
    if row["method"] == "uniform":
        row["coarse_side"] = None
        row["corridor_fraction"] = 1.0
    return row


def stage_table_refinement(case_jsons, refined_jsons, out_csv) -> pd.DataFrame:
    """``figures/table_refinement.csv``: uniform grids and refined corridors, one row each,
    sorted by map, method and CPU seconds."""
    if not refined_jsons:
        raise InputError("no refined cases; expected at least one refined case record")
    records = [read_json(p) for p in (*case_jsons, *refined_jsons)]
    table = pd.DataFrame([refinement_row(r) for r in records], columns=list(REFINEMENT_COLUMNS))
    table = table.sort_values(["map", "method", "cpu_seconds_total"]).reset_index(drop=True)
    with atomic_path(out_csv) as tmp:
        table.to_csv(tmp, index=False, float_format="%.6g")
    return table


def fig_refinement(table: pd.DataFrame):
    """Per map: ∫ b ds over fast marching against CPU seconds, uniform grids and refined
    corridors (labelled coarse -> fine side)."""
    maps = sorted(table["map"].unique())
    fig, axes = plt.subplots(1, len(maps), figsize=(5.5 * len(maps), 4.2), squeeze=False)
    for ax, map_name in zip(axes[0], maps, strict=True):
        t = table[table["map"] == map_name]
        for method, marker in (("uniform", "o-"), ("refined", "s")):
            g = t[t["method"] == method].sort_values("cpu_seconds_total")
            ax.semilogx(g["cpu_seconds_total"], g["cost_ratio_fmm"], marker, label=method)
            for _, r in g.iterrows():
                label = (
                    f"{int(r['side'])}"
                    if method == "uniform"
                    else f"{int(r['coarse_side'])}->{int(r['side'])}"
                )
                ax.annotate(
                    label,
                    (r["cpu_seconds_total"], r["cost_ratio_fmm"]),
                    fontsize=7,
                    xytext=(3, 3),
                    textcoords="offset points",
                )
        ax.axhline(1.0, color="k", lw=0.8)
        ax.set(
            xlabel="CPU seconds (data to closed loop)",
            ylabel="∫ b ds / fast marching",
            title=f"{map_name}: refinement vs uniform grids",
        )
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=8)
    fig.tight_layout()
    return fig


def save_fig_refinement(table_csv, out) -> None:
    save_figure(fig_refinement(pd.read_csv(table_csv)), out)  # save_figure closes it
