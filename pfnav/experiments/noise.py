"""Noise sweep (issues 13 and 22): plans that ignore and plans that know the noise, against
tracking one planned path.

For every example (Example 1, the single integrator; Example 2, the Dubins car) and every
process-noise level ``s`` (``noise.levels``, state units per sqrt(second), the same ``s``
on every state coordinate, the Dubins heading included), four plans drive the same starts
(the example's ``simulation.seed``) under the same noise draws (``noise.noise_seed``;
:func:`pfnav.control.simulate.simulate` draws for every trajectory at every step, so trajectory
``i`` sees the same noise under every law):

* ``noise_free``: the example's noise-free solution (``results/<example>/solution.npz``)
  with its density feedback (the example's ``simulation.feedback``);
* ``noise_aware``: the example's program on the upwind chain learned from the example's
  snapshots (``noise.examples.<example>.noise_aware``: its ``operators``, the ``program``
  settings that replace the example's, the ``feedback`` law) with the diffusion of ``s``
  in the chain (:func:`pfnav.program.problem.build_problem`'s ``noise``): obstacles absorbing, the
  absorbed mass the predicted collision probability, lost mass charged ``loss_penalty``,
  no collision budget (``collision_budget: 1``);
* ``noise_aware_budget``: the same with the collision-probability budget
  ``P(hit) <= noise.collision_probability`` (a row; by policy iteration its multiplier,
  :mod:`pfnav.program.mdp_losses`);
* ``pure_pursuit``: :class:`pfnav.control.followers.PurePursuit` along the fast-marching optimum
  of ``int b ds`` (:func:`pfnav.baselines.fast_marching.fast_marching`) from the centre of each initial
  disc to the target's boundary (then on to its centre), with the obstacles (inflated by
  ``planner.obstacle_clearance``) blocked. The path optimises ``int b ds`` and the
  programs ``int b dt`` plus time and control effort, so their ``int b ds`` compare
  objectives, not only robustness.

Besides the constant levels, ``noise.terrain`` lists terrain-dependent cases ``s(x) = s0 +
s1 r(x)`` (:class:`pfnav.world.noise.TerrainNoise`, ``r`` the map's roughness in ``[0,
1]``; columns ``noise`` = s0, ``noise_rise`` = s1), planned for with their diffusion
``s(c_k)^2 / 2`` at the centres (:func:`pfnav.learning.diffusion.true_diffusion`).

Per (example, law, s): reached, collided, left the domain, stalled (none of these by
``t_max``); the predicted collision and exit probabilities and ``E[int b dt]`` of the plan
(the program's absorbed mass, face outflow and ``d2 v`` per unit mass; the noise-free plan's
are its noise-free program's, pure pursuit has none) beside the simulated ones (the
fraction that entered an obstacle, that left X, and the mean ``int b dt`` of all starts,
each up to its stop); and the mean ``int b ds`` and time of the runs that reached.
"""

from __future__ import annotations

import time
from collections.abc import Mapping

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd

from pfnav.baselines.fast_marching import fast_marching
from pfnav.control.feedback import DensityFeedback, FeedbackData
from pfnav.control.followers import PurePursuit
from pfnav.control.simulate import simulate
from pfnav.io import atomic_path, read_json, write_json_atomic
from pfnav.learning.backends import estimator_from_config
from pfnav.workflow.plotting import save_figure
from pfnav.workflow.scenario import Scenario
from pfnav.world.dynamics import SnapshotData
from pfnav.world.sets import sample_initial
from pfnav.world.terrain import grid_axes

LAWS = ("noise_free", "noise_aware", "noise_aware_budget", "pure_pursuit")
LABELS = {
    "noise_free": "noise-free plan, density feedback",
    "noise_aware": "noise-aware plan",
    "noise_aware_budget": "noise-aware plan, P(hit) budget",
    "pure_pursuit": "pure pursuit of the FMM path",
}
#: the noise-aware plans: the collision budget they are solved with (None: the sweep's
#: ``collision_probability``); 1 states no budget
NOISE_AWARE = {"noise_aware": 1.0, "noise_aware_budget": None}


def planned_paths(sc: Scenario, planner: Mapping) -> list[np.ndarray]:
    """Fast-marching paths (``(K, 2)``) from every initial disc's centre to the target."""
    h = float(planner["grid_spacing"])
    lo, hi = sc.domain.lower, sc.domain.upper
    shape = (int(round((hi[0] - lo[0]) / h)) + 1, int(round((hi[1] - lo[1]) / h)) + 1)
    extent = sc.extent
    a1, a2 = grid_axes(shape, extent)
    g1, g2 = np.meshgrid(a1, a2, indexing="ij")
    pts = np.zeros((g1.size, sc.domain.dim))
    pts[:, 0], pts[:, 1] = g1.ravel(), g2.ravel()
    values = np.asarray(sc.traversability(pts), dtype=float).reshape(shape)
    blocked = np.zeros(shape, dtype=bool)
    for obs in sc.obstacles:
        blocked |= obs.contains(pts, margin=float(planner["obstacle_clearance"])).reshape(shape)
    paths = []
    for disc in sc.initial:
        start = np.clip(disc.centre, lo[:2], hi[:2])
        res = fast_marching(
            values,
            extent,
            start,
            sc.target.centre,
            sc.target.radius,
            blocked=blocked,
            b_floor=float(planner["b_floor"]),
        )
        if not res.reached:
            raise RuntimeError(f"fast marching from {start.tolist()} failed: {res.message}")
        # the path ends on the target's boundary: run it on to the centre, so that the
        # follower's last aim point lies inside the target, not on its edge
        paths.append(np.vstack([res.path, sc.target.centre[None, :]]))
    return paths


def noise_aware_config(cfg: dict, spec: Mapping, diffusion, collision_budget: float) -> dict:
    """The example's config with the noise-aware program of ``spec``
    (``noise.examples.<example>.noise_aware``): its ``program`` settings replace the
    example's (key by key), with the chain's ``diffusion`` (per centre ``(P, n)``) and
    ``collision_budget``, and its ``feedback``."""
    program = {
        **cfg["program"],
        **spec["program"],
        "noise": None,
        "diffusion": diffusion,
        "collision_budget": float(collision_budget),
    }
    simulation = {**cfg["simulation"], "feedback": spec["feedback"]}
    return {
        **cfg,
        "operators": dict(spec["operators"]),
        "program": program,
        "simulation": simulation,
    }


def noise_cases(noise_cfg: Mapping, sc: Scenario) -> list[tuple[float, float, object]]:
    """``(s0, s1, model)`` per case of the sweep: the constant levels (``s1 = 0``) and the
    terrain-dependent ones ``s(x) = s0 + s1 r(x)`` (``noise.terrain``,
    :class:`pfnav.world.noise.TerrainNoise`, ``r`` the map's roughness), on every
    coordinate."""
    from pfnav.world.noise import noise_from_config

    dim = sc.domain.dim
    cases = [(float(s), 0.0, noise_from_config(float(s), dim)) for s in noise_cfg["levels"]]
    for i, t in enumerate(noise_cfg["terrain"]):
        spec = {"kind": "terrain", **t}
        model = noise_from_config(spec, dim, sc.traversability, sc.extent, f"noise.terrain[{i}]")
        cases.append((float(t["s0"]), float(t["s1"]), model))
    return cases


def prediction(record: Mapping) -> dict:
    """A plan's predicted collision and exit probabilities and ``E[int b dt]`` from its
    solution record (:func:`pfnav.workflow.pipeline.solution_record`)."""
    return {
        "predicted_collision": float(record["collision_mass"]),
        "predicted_exit": float(record["leak_mass"]),
        "predicted_int_b_dt": float(record["traversability"]),
    }


def noise_aware_plan(cfg: dict, sc: Scenario, chain, spec: Mapping, model, budget: float):
    """The noise-aware plan under the noise model ``model`` (its diffusion ``s(c_k)^2 / 2``
    at the centres in the chain): its feedback law, its prediction and its solve's seconds."""
    from pfnav.learning.diffusion import true_diffusion
    from pfnav.workflow.pipeline import feedback_of, solution_record, solve_config

    c = noise_aware_config(cfg, spec, true_diffusion(sc.basis, model), budget)
    t0 = time.perf_counter()
    solved, problem = solve_config(c, sc, chain)
    law = feedback_of(c, sc, FeedbackData.of(solved.solution, problem))
    return law, prediction(solution_record(solved.solution)), time.perf_counter() - t0


def sweep_example(
    cfg: dict, solution: Mapping, snapshots: SnapshotData, noise_cfg: dict, name: str
) -> pd.DataFrame:
    """Rows (one per law and level) of the sweep for the example of config ``cfg``.

    ``solution``: the noise-free plan, ``v`` ``(P,)``, ``w`` ``(m, P)`` and its solution
    record ``record`` (predictions); ``snapshots``: the example's snapshot data, from which
    the noise-aware plans' chain is learned.
    """
    from pfnav.workflow.pipeline import log

    sc = Scenario.from_config(cfg, name)
    ex = noise_cfg["examples"][name]
    spec = ex["noise_aware"]
    sim = cfg["simulation"]
    x0 = sample_initial(sc.initial, sc.domain, int(ex["n_trajectories"]), int(sim["seed"]))
    paths = planned_paths(sc, noise_cfg["planner"])
    chain = estimator_from_config(spec["operators"], sc.basis).fit(snapshots).fetch_model()
    follower = ex["follower"]
    fixed = {
        "noise_free": (
            DensityFeedback(sc.basis, solution["v"], solution["w"], sim.get("feedback", "ratio")),
            prediction(solution["record"]),
        ),
        "pure_pursuit": (
            PurePursuit(
                paths,
                lookahead=float(follower["lookahead"]),
                speed=float(follower["speed"]),
                turn_bound=follower.get("turn_bound"),
                min_speed_fraction=float(follower.get("min_speed_fraction", 0.2)),
            ),
            dict.fromkeys(("predicted_collision", "predicted_exit", "predicted_int_b_dt"), np.nan),
        ),
    }
    eps = float(noise_cfg["collision_probability"])
    rows = []
    for s, rise, model in noise_cases(noise_cfg, sc):
        plans = {}
        for law in LAWS:
            if law in fixed:
                plans[law] = (*fixed[law], 0.0)
            else:
                budget = eps if NOISE_AWARE[law] is None else NOISE_AWARE[law]
                plans[law] = noise_aware_plan(cfg, sc, chain, spec, model, budget)
        for law, (fb, predicted, solve_seconds) in plans.items():
            t0 = time.perf_counter()
            res = simulate(
                sc.dynamics,
                fb,
                x0,
                domain=sc.domain,
                target=sc.target,
                obstacles=sc.obstacles,
                traversability=sc.traversability,
                dt=float(sim["dt"]),
                t_max=float(ex["t_max"]),
                noise=model,
                noise_seed=int(noise_cfg["noise_seed"]),
            )
            m = res.metrics
            ok = m["reached"]
            n = int(len(m))
            rows.append(
                {
                    "example": name,
                    "law": law,
                    "noise": s,
                    "noise_rise": rise,
                    "n": n,
                    "reached": int(ok.sum()),
                    "collided": int(m["collided"].sum()),
                    "left_domain": int(m["left_domain"].sum()),
                    "stalled": int((~ok & ~m["left_domain"]).sum()),
                    **predicted,
                    "simulated_collision": float(m["collided"].sum()) / n,
                    "simulated_exit": float(m["left_domain"].sum()) / n,
                    "simulated_int_b_dt": float(m["int_b_dt"].mean()),
                    "mean_int_b_ds_reached": float(m.loc[ok, "int_b_ds"].mean()),
                    "mean_time_reached": float(m.loc[ok, "time"].mean()),
                    "solve_seconds": solve_seconds,
                    "seconds": time.perf_counter() - t0 + solve_seconds,
                }
            )
            r = rows[-1]
            log(
                "noise",
                f"{name} s={s:g}{f' + {rise:g} r(x)' if rise else ''} {law}: {r['reached']}/{n} reached, {r['collided']} collided "
                f"(predicted {100 * r['predicted_collision']:.2f} %), {r['left_domain']} left, "
                f"int b dt {r['simulated_int_b_dt']:.3f} (predicted "
                f"{r['predicted_int_b_dt']:.3f})",
            )
    return pd.DataFrame(rows)


def stage_noise_sweep(
    cfgs: Mapping[str, dict],
    solutions: Mapping[str, str],
    records: Mapping[str, str],
    snapshots: Mapping[str, str],
    noise_cfg: dict,
    out_csv,
    out_json,
) -> pd.DataFrame:
    """Run the sweep for every example in ``noise_cfg["examples"]``; write CSV and JSON.

    ``solutions``, ``records``, ``snapshots``: per example the noise-free
    ``solution.npz``, its ``solution.json`` and the ``snapshots.npz`` of the workflow."""
    from pfnav.workflow.pipeline import load_snapshots

    frames = []
    for name in noise_cfg["examples"]:
        with np.load(solutions[name]) as f:
            sol = {"v": f["v"], "w": f["w"]}
        sol["record"] = read_json(records[name])["solution"]
        data = load_snapshots(snapshots[name])
        frames.append(sweep_example(cfgs[name], sol, data, noise_cfg, name))
    table = pd.concat(frames, ignore_index=True)
    with atomic_path(out_csv, ".csv") as tmp:
        table.to_csv(tmp, index=False)
    write_json_atomic(out_json, {"noise": noise_cfg, "rows": table.to_dict(orient="records")})
    return table


def save_table(sweep_csv, out_csv) -> pd.DataFrame:
    """The sweep's table as a committed artefact (``figures/table_noise.csv``, the README's)."""
    table = pd.read_csv(sweep_csv)
    with atomic_path(out_csv, ".csv") as tmp:
        table.to_csv(tmp, index=False, float_format="%.6g")
    return table


STYLES = {
    "noise_free": "o-",
    "noise_aware": "^-",
    "noise_aware_budget": "v-",
    "pure_pursuit": "s--",
}


def fig_noise(table: pd.DataFrame):
    """Per example (columns): success, collisions (simulated, and predicted dotted) and
    ``E[int b dt]`` (simulated, and predicted dotted) against ``s``, one line per law."""
    table = table[table["noise_rise"] == 0]  # the constant levels (the terrain cases: the table)
    examples = list(dict.fromkeys(table["example"]))
    fig, axes = plt.subplots(3, len(examples), figsize=(5.5 * len(examples), 10), squeeze=False)
    for c, name in enumerate(examples):
        for law in LAWS:
            t = table[(table["example"] == name) & (table["law"] == law)].sort_values("noise")
            if t.empty:
                continue
            style = STYLES[law]
            line = axes[0, c].plot(
                t["noise"], 100 * t["reached"] / t["n"], style, label=LABELS[law]
            )
            colour = line[0].get_color()
            axes[1, c].plot(t["noise"], 100 * t["simulated_collision"], style, color=colour)
            axes[2, c].plot(t["noise"], t["simulated_int_b_dt"], style, color=colour)
            if law != "pure_pursuit":
                axes[1, c].plot(t["noise"], 100 * t["predicted_collision"], ":", color=colour)
                axes[2, c].plot(t["noise"], t["predicted_int_b_dt"], ":", color=colour)
        axes[0, c].set_title(name)
        axes[0, c].set_ylabel("reached target [%]")
        axes[1, c].set_ylabel("entered obstacle [%] (dotted: predicted)")
        axes[2, c].set_ylabel("E[int b dt] (dotted: predicted)")
        axes[2, c].set_xlabel("noise s [state units / sqrt(s)]")
        for ax in axes[:, c]:
            ax.grid(alpha=0.3)
    axes[0, 0].legend(loc="lower left", fontsize=8)
    fig.tight_layout()
    return fig


def save_fig_noise(sweep_csv, out) -> None:
    save_figure(fig_noise(pd.read_csv(sweep_csv)), out)
