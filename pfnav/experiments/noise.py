"""Noise sweep (issue 13): pfnav's density feedback against tracking one planned path.

For every example (Example 1, the single integrator; Example 2, the Dubins car) and every
process-noise level ``s`` (``noise.levels``, state units per sqrt(second), the same ``s``
on every state coordinate, the Dubins heading included), two feedback laws drive the same
starts (the example's ``simulation.seed``) under the same noise draws
(``noise.noise_seed``; :func:`pfnav.simulate.simulate` draws for every trajectory at every
step, so trajectory ``i`` sees the same noise under both laws):

* ``density``: the example's solved density feedback (``results/<example>/solution.npz``
  of the noise-free workflow: the program does not know about the noise);
* ``pure_pursuit``: :class:`pfnav.control.followers.PurePursuit` along the fast-marching optimum
  of ``int b ds`` (:func:`pfnav.baselines.fast_marching.fast_marching`) from the centre of each initial
  disc to the target's boundary (then on to its centre), with the obstacles (inflated by
  ``planner.obstacle_clearance``) blocked. The path optimises ``int b ds`` and the density
  feedback ``int b dt`` plus time and control effort, so their ``int b ds`` compare
  objectives, not only robustness.

Per (example, law, s): reached, collided, left the domain, stalled (none of these by
``t_max``), and the mean ``int b ds`` and time of the runs that reached the target.
"""

from __future__ import annotations

import time
from collections.abc import Mapping

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd

from pfnav.baselines.fast_marching import fast_marching
from pfnav.control.feedback import DensityFeedback
from pfnav.control.followers import PurePursuit
from pfnav.control.simulate import simulate
from pfnav.io import atomic_path, write_json_atomic
from pfnav.program.problem import sample_initial
from pfnav.workflow.plotting import save_figure
from pfnav.workflow.scenario import Scenario
from pfnav.world.terrain import grid_axes

LAWS = ("density", "pure_pursuit")
LABELS = {"density": "density feedback (pfnav)", "pure_pursuit": "pure pursuit of the FMM path"}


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


def laws(sc: Scenario, solution: Mapping, paths, follower: Mapping, form: str) -> dict:
    """The two feedback laws of the sweep for one example."""
    return {
        "density": DensityFeedback(sc.basis, solution["v"], solution["w"], form=form),
        "pure_pursuit": PurePursuit(
            paths,
            lookahead=float(follower["lookahead"]),
            speed=float(follower["speed"]),
            turn_bound=follower.get("turn_bound"),
            min_speed_fraction=float(follower.get("min_speed_fraction", 0.2)),
        ),
    }


def sweep_example(cfg: dict, solution: Mapping, noise_cfg: dict, name: str) -> pd.DataFrame:
    """Rows (one per law and level) of the sweep for the example of config ``cfg``."""
    from pfnav.workflow.pipeline import log

    sc = Scenario.from_config(cfg, name)
    ex = noise_cfg["examples"][name]
    sim = cfg["simulation"]
    x0 = sample_initial(sc.initial, sc.domain, int(ex["n_trajectories"]), int(sim["seed"]))
    paths = planned_paths(sc, noise_cfg["planner"])
    rows = []
    for s in noise_cfg["levels"]:
        for law, fb in laws(
            sc, solution, paths, ex["follower"], sim.get("feedback", "ratio")
        ).items():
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
                noise=float(s),
                noise_seed=int(noise_cfg["noise_seed"]),
            )
            m = res.metrics
            ok = m["reached"]
            rows.append(
                {
                    "example": name,
                    "law": law,
                    "noise": float(s),
                    "n": int(len(m)),
                    "reached": int(ok.sum()),
                    "collided": int(m["collided"].sum()),
                    "left_domain": int(m["left_domain"].sum()),
                    "stalled": int((~ok & ~m["left_domain"]).sum()),
                    "mean_int_b_ds_reached": float(m.loc[ok, "int_b_ds"].mean()),
                    "mean_time_reached": float(m.loc[ok, "time"].mean()),
                    "seconds": time.perf_counter() - t0,
                }
            )
            r = rows[-1]
            log(
                "noise",
                f"{name} s={s:g} {law}: {r['reached']}/{r['n']} reached, {r['collided']} "
                f"collided, {r['left_domain']} left, int b ds {r['mean_int_b_ds_reached']:.3f}",
            )
    return pd.DataFrame(rows)


def stage_noise_sweep(
    cfgs: Mapping[str, dict], solutions: Mapping[str, str], noise_cfg: dict, out_csv, out_json
) -> pd.DataFrame:
    """Run the sweep for every example in ``noise_cfg["examples"]``; write CSV and JSON."""
    frames = []
    for name in noise_cfg["examples"]:
        with np.load(solutions[name]) as f:
            sol = {"v": f["v"], "w": f["w"]}
        frames.append(sweep_example(cfgs[name], sol, noise_cfg, name))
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


def fig_noise(table: pd.DataFrame):
    """Success, collisions and ``int b ds`` against ``s``, one column per example."""
    examples = list(dict.fromkeys(table["example"]))
    fig, axes = plt.subplots(3, len(examples), figsize=(5 * len(examples), 9), squeeze=False)
    for c, name in enumerate(examples):
        for law, style in zip(LAWS, ("o-", "s--"), strict=True):
            t = table[(table["example"] == name) & (table["law"] == law)].sort_values("noise")
            axes[0, c].plot(t["noise"], 100 * t["reached"] / t["n"], style, label=LABELS[law])
            axes[1, c].plot(t["noise"], 100 * t["collided"] / t["n"], style, label=LABELS[law])
            axes[2, c].plot(t["noise"], t["mean_int_b_ds_reached"], style, label=LABELS[law])
        axes[0, c].set_title(name)
        axes[0, c].set_ylabel("reached target [%]")
        axes[1, c].set_ylabel("entered obstacle [%]")
        axes[2, c].set_ylabel("mean int b ds (reached)")
        axes[2, c].set_xlabel("noise s [state units / sqrt(s)]")
        for ax in axes[:, c]:
            ax.grid(alpha=0.3)
    axes[0, 0].legend(loc="lower left", fontsize=8)
    fig.tight_layout()
    return fig


def save_fig_noise(sweep_csv, out) -> None:
    save_figure(fig_noise(pd.read_csv(sweep_csv)), out)
