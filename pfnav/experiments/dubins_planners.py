"""Example 2's Dubins car against OMPL (issue 12): one metric for OMPL paths and pfnav's
density feedback.

Stages (Snakemake rules in ``workflow/rules/dubins_planners.smk``, config key
``dubins_planners``):

1. :func:`plan_job`, one per (run, planner, budget): OMPL plans from each of the run's
   starts (the same seeded starts as pfnav's closed loop, ``pfnav.workflow.pipeline.initial_states``,
   headings included) and every path is scored (:func:`score_states`). It reads only the
   config (sets, map, starts, planner settings), never pfnav's results, so a change of
   pfnav's program does not rerun it. It runs in its own process
   (``python -m pfnav.experiments.dubins_planners``): OMPL's seed is process-wide and the
   planner's Python callbacks hold the interpreter lock.
2. :func:`planner_table`: one row per (run, planner, budget) and one pfnav row per run, read
   from the jobs' CSVs and from ``results/<run>/`` (``summary.json``, ``metrics.csv``,
   ``trajectories.npz``); :func:`fig_dubins_planners`: paths from a few starts on the map
   and a cost-against-time chart.

The metric, for every path (OMPL or pfnav): ``reached`` (last sample in XT3), ``collided``
(a sample inside Xu5 itself, not inflated), ``int_b_ds`` (:func:`pfnav.baselines.path_metrics.line_integral`
on the exact map), ``length``, ``max_curvature`` (:func:`pfnav.baselines.ompl_planners.heading_curvature`
over the samples). A start that fails counts with ``int_b_ds = inf`` in the medians and
percentiles: failures are counted, not dropped.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from collections.abc import Mapping, Sequence
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd

from pfnav.baselines.ompl_planners import PLANNERS, OMPLCarPlanner, heading_curvature, quiet_ompl
from pfnav.baselines.path_metrics import score_path
from pfnav.errors import InputError
from pfnav.io import atomic_path, read_json, save_npz_atomic
from pfnav.workflow.names import DUBINS_RUNS as RUNS
from pfnav.workflow.pipeline import initial_states
from pfnav.workflow.plotting import draw_sets, draw_terrain, save_figure
from pfnav.workflow.scenario import Scenario, domain_from_config, make_traversability
from pfnav.world.dynamics import make_dynamics
from pfnav.world.sets import Disc

#: the keys of a run's config a planning job reads (narrow: not the basis, data or program
#: beyond the obstacle margin and the curvature)
RUN_KEYS = ("dynamics", "domain", "sets", "terrain", "simulation")
#: the stage seconds of a solve on the conic path (pfnav.program.conic), in its timings
CONIC_PARTS = ("assemble", "conic_assemble", "clarabel_setup", "solve")
TABLE_COLUMNS = (
    "run",
    "planner",
    "budget",
    "n_starts",
    "n_reached",
    "n_collided",
    "median_int_b_ds",
    "p90_int_b_ds",
    "median_length",
    "max_curvature",
    "curvature_bound",
    "seconds_per_start",
    "seconds_total",
    "seconds_one_start",
)


def job_spec(config: Mapping, run: str, planner: str, budget: float) -> dict:
    """The narrow config of one planning job: the run's sets, map and starts, the
    planner settings, the budget (CPU seconds per start)."""
    if run not in RUNS:
        raise InputError(f"run {run!r}; expected one of {RUNS}")
    dp = config["dubins_planners"]
    if planner not in dp["planners"]:
        raise InputError(f"planner {planner!r} is not in dubins_planners.planners {dp['planners']}")
    rc, prog = config[run], config[run]["program"]
    car = dp["runs"][run]
    radius = car.get("turning_radius")
    if radius is None:  # the run's own curvature constraint C |u2| <= u1
        radius = prog.get("curvature")
        if radius is None:
            raise InputError(
                f"dubins_planners.runs.{run}.turning_radius is null but {run}.program.curvature "
                "is null too; expected a turning radius (m)"
            )
    cfg = {k: rc[k] for k in RUN_KEYS}
    cfg["simulation"] = {k: rc["simulation"][k] for k in ("n_trajectories", "seed")}  # the starts
    return {
        "run": run,
        "cfg": cfg,
        "state_space": car["state_space"],
        "turning_radius": float(radius),
        "obstacle_margin": float(prog.get("obstacle_margin", 0.0)),
        "planner": planner,
        "budget": float(budget),
        "n_starts": dp.get("n_starts"),
        "seed": int(dp["seed"]),
        "ompl": dict(dp["ompl"]),
        "metric_step": float(dp["metric_step"]),
    }


def job_scenario(cfg: dict, name: str) -> Scenario:
    """Sets, map and box of a run without its RBF basis (a planning job must not depend on
    the basis; nothing here reads it)."""
    dyn = make_dynamics(cfg["dynamics"])
    domain = domain_from_config(cfg, dyn)
    sets = cfg["sets"]
    target = Disc.from_config(sets["target"])
    obstacles = tuple(Disc.from_config(o) for o in sets.get("obstacles", []))
    initial = tuple(Disc.from_config(s) for s in sets["initial"])
    b = make_traversability(cfg["terrain"], domain, target)
    return Scenario(name, domain, dyn, None, initial, target, obstacles, b, cfg)


def score_states(states: np.ndarray, sc: Scenario, step: float) -> dict:
    """The common metric of one sampled car path ``states`` of shape ``(K, 3)``."""
    states = np.asarray(states, dtype=float)
    states = states[~np.isnan(states[:, 0])]
    reached = bool(sc.target.contains(states[-1:])[0])
    collided = any(bool(np.any(o.contains(states))) for o in sc.obstacles)
    left = bool(np.any(~sc.domain.contains(sc.domain.wrap(states))))
    if states.shape[0] < 2:
        return dict(
            reached=reached,
            collided=collided,
            left_domain=left,
            int_b_ds=math.nan,
            length=0.0,
            max_curvature=math.nan,
        )
    score = score_path(states[:, :2], sc.traversability, step)
    return dict(
        reached=reached,
        collided=collided,
        left_domain=left,
        int_b_ds=score.cost,
        length=score.length,
        max_curvature=float(np.max(heading_curvature(states))),
    )


def plan_job(spec: dict, out_npz, out_csv, progress: bool = False) -> pd.DataFrame:
    """Plan from every start of ``spec`` (see :func:`job_spec`); write the paths (npz:
    ``states`` concatenated, ``offsets``) and one CSV row per start, atomically."""
    quiet_ompl(spec["ompl"].get("log_level", "error"))
    cfg = spec["cfg"]
    sc = job_scenario(cfg, spec["run"])
    starts = initial_states(cfg, sc)
    if spec.get("n_starts") is not None:
        starts = starts[: int(spec["n_starts"])]
    o = spec["ompl"]
    planner = OMPLCarPlanner(
        state_space=spec["state_space"],
        turning_radius=spec["turning_radius"],
        planner=spec["planner"],
        budget=spec["budget"],
        seed=spec["seed"],
        obstacle_margin=spec["obstacle_margin"],
        check_step=float(o["check_step"]),
        cost_step=float(o["cost_step"]),
        cost_grid_spacing=float(o["cost_grid_spacing"]),
        sample_step=float(o["sample_step"]),
        n_goal_samples=int(o["n_goal_samples"]),
    ).fit(sc.domain, sc.target, sc.obstacles, sc.traversability)
    rows, paths = [], []
    # a record of progress for a long job (one row per start as it finishes); not an
    # artefact: overwritten by the next run of the job and removed when the job succeeds
    progress_csv = Path(out_csv).with_suffix(".partial.csv")
    progress_csv.parent.mkdir(parents=True, exist_ok=True)
    progress_csv.unlink(missing_ok=True)
    for i, start in enumerate(starts):
        res = planner.plan(start)
        m = score_states(res.states, sc, spec["metric_step"])
        m["reached"] = m["reached"] and res.exact
        rows.append(
            {
                "start": i,
                "x1": start[0],
                "x2": start[1],
                "heading": start[2],
                "status": res.status,
                "exact": res.exact,
                **m,
                "planner_cost": res.planner_cost,
                "cpu_seconds": res.cpu_seconds,
                "wall_seconds": res.wall_seconds,
            }
        )
        paths.append(res.states)
        pd.DataFrame(rows[-1:]).to_csv(
            progress_csv, mode="a", header=(i == 0), index=False, float_format="%.9g"
        )
        if progress:
            print(
                f"[pfnav] {spec['run']} {spec['planner']} {spec['budget']:g}s: start {i + 1}/"
                f"{len(starts)} {res.status}, int b ds {m['int_b_ds']:.3f}",
                file=sys.stderr,
                flush=True,
            )
    table = pd.DataFrame(rows)
    offsets = np.concatenate([[0], np.cumsum([p.shape[0] for p in paths])])
    save_npz_atomic(out_npz, states=np.vstack(paths), offsets=offsets, starts=starts)
    with atomic_path(out_csv, ".csv") as tmp:
        table.to_csv(tmp, index=False)
    progress_csv.unlink(missing_ok=True)
    return table


def load_paths(npz) -> list[np.ndarray]:
    """The paths a job wrote, one ``(K_i, 3)`` array per start."""
    with np.load(npz) as f:
        states, offsets = f["states"], f["offsets"]
    return [states[a:b] for a, b in zip(offsets[:-1], offsets[1:], strict=True)]


# -- table -----------------------------------------------------------------------------------
def _row(run, planner, budget, per_start: pd.DataFrame, bound, seconds) -> dict:
    ok = per_start["reached"].astype(bool) & ~per_start["collided"].astype(bool)
    cost = np.where(ok, per_start["int_b_ds"], np.inf)  # a failure counts as infinitely bad
    length = np.where(ok, per_start["length"], np.inf)
    return {
        "run": run,
        "planner": planner,
        "budget": budget,
        "n_starts": int(len(per_start)),
        "n_reached": int(per_start["reached"].sum()),
        "n_collided": int(per_start["collided"].sum()),
        "median_int_b_ds": float(np.median(cost)),
        "p90_int_b_ds": float(np.percentile(cost, 90, method="higher")),
        "median_length": float(np.median(length)),
        "max_curvature": float(per_start["max_curvature"].max()),
        "curvature_bound": bound,
        **seconds,
    }


def pfnav_per_start(run_cfg: dict, results_dir, step: float) -> pd.DataFrame:
    """pfnav's closed loops scored by the common metric (from ``trajectories.npz``)."""
    sc = job_scenario({k: run_cfg[k] for k in RUN_KEYS}, "pfnav")
    with np.load(Path(results_dir) / "trajectories.npz") as f:
        states = f["states"]
    metrics = pd.read_csv(Path(results_dir) / "metrics.csv")
    rows = [score_states(s, sc, step) for s in states]
    out = pd.DataFrame(rows)
    if not np.array_equal(out["reached"].to_numpy(), metrics["reached"].to_numpy(bool)):
        raise InputError(f"{results_dir}: reached flags of trajectories.npz and metrics.csv differ")
    return out


def pfnav_seconds(results_dir) -> dict:
    """pfnav's stage seconds for the gamma-constrained feedback alone.

    ``summary.json`` times the solve stage, which for ``dubins`` also solves the program
    without gamma (``compare_unconstrained``, for Fig. 3); that second solve (its
    ``assemble`` + ``cvxpy_total`` in ``solution.json``) is not part of the feedback
    compared here and is taken out.
    """
    d = Path(results_dir)
    s = dict(read_json(d / "summary.json")["seconds"])
    record = read_json(d / "solution.json")
    if "unconstrained" in record:
        t = record["unconstrained"].get("timings", {})
        # the second solve's seconds: through cvxpy, or Clarabel's own conic path
        parts = next(
            (p for p in (("assemble", "cvxpy_total"), CONIC_PARTS) if set(p) <= set(t)), None
        )
        if parts is None:
            raise InputError(
                f"{d / 'solution.json'}: the unconstrained solve's timings {sorted(t)}; expected "
                f"{['assemble', 'cvxpy_total']} or {list(CONIC_PARTS)} to take it out of the "
                "solve seconds"
            )
        s["solve"] -= sum(float(t[k]) for k in parts)
        s["total"] = s["snapshots"] + s["operators"] + s["solve"] + s["simulate"]
    return s


def pfnav_row(run: str, planner: str, run_cfg: dict, results_dir, bound, step: float) -> dict:
    """The table row of a pfnav run (its closed loops in ``results_dir``) named ``planner``.

    Seconds in the pipeline's stage seconds (``summary.json``): the solve is done once for
    all starts, so ``seconds_one_start`` = data + operators + solve + one start's share of
    the simulation.
    """
    per = pfnav_per_start(run_cfg, results_dir, step)
    s = pfnav_seconds(results_dir)
    n = len(per)
    fixed = s["total"] - s["simulate"]
    seconds = {
        "seconds_per_start": s["total"] / n,
        "seconds_total": s["total"],
        "seconds_one_start": fixed + s["simulate"] / n,
    }
    return _row(run, planner, math.nan, per, bound, seconds)


def planner_table(
    config: Mapping, job_csvs: Mapping, results_dirs: Mapping, binding_dirs: Mapping | None = None
) -> pd.DataFrame:
    """One row per (run, planner, budget) job, one ``pfnav`` row per run (the paper's
    setting) and, where ``binding_dirs`` has the run, one ``pfnav_binding`` row (the
    planning objective that binds, :mod:`pfnav.experiments.dubins_binding`).

    ``job_csvs`` maps ``(run, planner, budget)`` to a job's CSV; ``results_dirs`` and
    ``binding_dirs`` map a run to its pfnav results directory. Seconds: OMPL rows in CPU
    seconds of the planner (``seconds_one_start`` = median per start); pfnav rows as
    :func:`pfnav_row` says.
    """
    dp = config["dubins_planners"]
    step = float(dp["metric_step"])
    binding_dirs = {} if binding_dirs is None else binding_dirs
    rows = []
    for run in RUNS:
        C = config[run]["program"].get("curvature")
        bound = 1.0 / float(C) if C is not None else math.nan
        if run in results_dirs:
            rows.append(pfnav_row(run, "pfnav", config[run], results_dirs[run], bound, step))
        if run in binding_dirs:
            if not (Path(binding_dirs[run]) / "summary.json").exists():
                raise InputError(
                    f"{binding_dirs[run]}: no binding-budget run (refused by the program? its "
                    "case.json says why); expected its summary.json"
                )
            rows.append(
                pfnav_row(run, "pfnav_binding", config[run], binding_dirs[run], bound, step)
            )
        for (r, planner, budget), csv in job_csvs.items():
            if r != run:
                continue
            per = pd.read_csv(csv)
            sec = per["cpu_seconds"]
            rows.append(
                _row(
                    run,
                    planner,
                    float(budget),
                    per,
                    bound,
                    {
                        "seconds_per_start": float(sec.mean()),
                        "seconds_total": float(sec.sum()),
                        "seconds_one_start": float(sec.median()),
                    },
                )
            )
    return pd.DataFrame(rows, columns=list(TABLE_COLUMNS))


def save_table(config, job_csvs, results_dirs, out, binding_dirs=None) -> pd.DataFrame:
    table = planner_table(config, job_csvs, results_dirs, binding_dirs)
    with atomic_path(out, ".csv") as tmp:
        table.to_csv(tmp, index=False, float_format="%.6g")
    return table


# -- figure ----------------------------------------------------------------------------------
PLANNER_COLOURS = {
    "pfnav": "tab:purple",
    "pfnav_binding": "tab:red",
    "bitstar": "tab:blue",
    "rrtconnect": "tab:green",
}
PFNAV_LABELS = {"pfnav": "pfnav, paper setting", "pfnav_binding": "pfnav, binding budget"}


def fig_dubins_planners(
    config: Mapping,
    job_npzs: Mapping,
    table: pd.DataFrame,
    results_dirs,
    binding_dirs: Mapping | None = None,
):
    """Top: paths from a few starts (pfnav's closed loops, paper setting and binding budget,
    and each planner at the figure's budget) per run. Bottom: median ∫ b ds against seconds
    for one start, per run."""
    pfnav_dirs = {"pfnav": results_dirs, "pfnav_binding": binding_dirs or {}}
    dp = config["dubins_planners"]
    fig_cfg = dp["figure"]
    show = list(fig_cfg["starts"])
    budget = float(fig_cfg["budget"])
    fig, axes = plt.subplots(2, len(RUNS), figsize=(6.2 * len(RUNS), 10.5), squeeze=False)
    for col, run in enumerate(RUNS):
        sc = job_scenario({k: config[run][k] for k in RUN_KEYS}, run)
        ax = axes[0, col]
        draw_terrain(ax, sc.traversability, sc.extent, label="$b_3(x)$")
        draw_sets(ax, sc, initial_label="$X_{03}$")
        for which, dirs in pfnav_dirs.items():
            if run not in dirs:
                continue
            with np.load(Path(dirs[run]) / "trajectories.npz") as f:
                states = f["states"][show]
            for k, traj in enumerate(states):
                ax.plot(traj[:, 0], traj[:, 1], color=PLANNER_COLOURS[which], lw=1.2,
                        label=PFNAV_LABELS[which] if k == 0 else None)  # fmt: skip
        for (r, planner, b), npz in job_npzs.items():
            if r != run or float(b) != budget:
                continue
            paths = load_paths(npz)
            for k, i in enumerate(show):
                p = paths[i]
                ax.plot(p[:, 0], p[:, 1], color=PLANNER_COLOURS.get(planner, "k"), lw=1.0,
                        ls="--", label=f"OMPL {planner}, {budget:g} s" if k == 0 else None)  # fmt: skip
        starts = initial_states({k: config[run][k] for k in RUN_KEYS}, sc)[show]
        ax.plot(starts[:, 0], starts[:, 1], "k.", ms=5)
        ax.set_title(f"{run}: paths from {len(show)} of the starts", fontsize=10)
        ax.legend(loc="lower right", fontsize=7.5, framealpha=0.9)

        ax = axes[1, col]
        rows = table[table["run"] == run]
        for planner, grp in rows.groupby("planner", sort=False):
            colour = PLANNER_COLOURS.get(planner, "k")
            if planner in PFNAV_LABELS:
                r0 = grp.iloc[0]
                for x, marker, what in (
                    (r0["seconds_one_start"], "s", "one start (with the solve)"),
                    (r0["seconds_per_start"], "D", "per start, all starts"),
                ):
                    ax.plot(x, r0["median_int_b_ds"], marker, color=colour, ms=8,
                            label=f"{PFNAV_LABELS[planner]}, {what}")  # fmt: skip
                continue
            grp = grp.sort_values("budget")
            ax.plot(grp["seconds_one_start"], grp["median_int_b_ds"], "o-", color=colour,
                    label=f"OMPL {planner} (budgets {', '.join(f'{b:g}' for b in grp['budget'])} s)")  # fmt: skip
        ax.set_xscale("log")
        ax.set_xlabel("seconds for one start (OMPL: CPU s; pfnav: stage seconds)")
        ax.set_ylabel("median $\\int b\\,ds$ over the starts (failures = inf)")
        ax.set_title(f"{run}: cost against time", fontsize=10)
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=7.5)
    fig.tight_layout()
    return fig


def save_fig(config, job_npzs, table_csv, results_dirs, out, binding_dirs=None) -> None:
    table = pd.read_csv(table_csv)
    save_figure(fig_dubins_planners(config, job_npzs, table, results_dirs, binding_dirs), out)


def main(argv: Sequence[str] | None = None) -> int:
    """``python -m pfnav.experiments.dubins_planners --spec SPEC.json --npz OUT --csv OUT``"""
    ap = argparse.ArgumentParser(description="Plan Example 2's starts with one OMPL planner.")
    ap.add_argument("--spec", required=True, help="JSON file with the job's spec (job_spec)")
    ap.add_argument("--npz", required=True)
    ap.add_argument("--csv", required=True)
    args = ap.parse_args(argv)
    spec = json.loads(Path(args.spec).read_text())
    if spec["planner"] not in PLANNERS:
        raise InputError(f"planner {spec['planner']!r}; expected one of {sorted(PLANNERS)}")
    plan_job(spec, args.npz, args.csv, progress=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
