"""The paper's Example 2 (Sec. V, Figs. 3 and 4): the Dubins car, with and without the
curvature constraint of Sec. III-C.

Two runs of the generic pipeline (:mod:`pfnav.workflow.pipeline`), config keys ``dubins`` (no
curvature limit) and ``dubins_curvature`` (``C |u2| <= u1``), both on the upwind Markov
chain of :mod:`pfnav.learning.markov` (why: that module's docstring and the config's comments).
This module adds what is particular to the example:

* :func:`check_heading_domain`: the heading must be a periodic coordinate spanning one
  full turn, else the car's wrap (``Box.wrap`` modulo the width) is silently wrong;
* :func:`fig3_dubins` / :func:`save_fig3`: position trajectories over b3 with the sets
  (the paper's Fig. 3); :func:`fig4_dubins_controls` / :func:`save_fig4`: u1 and u2
  against time for every trajectory with the bounds (the paper's Fig. 4), and the path
  curvature ``|u2| / |u1|`` against its bound for the curvature run;
* :func:`summary_table` and :func:`done_criteria`: issue 3's acceptance numbers.

No local controller is used: the P-F feedback alone brings the cars into XT3 (measured,
see the README), so the paper's N_eps (the sink) needs no second law.
"""

from __future__ import annotations

from collections.abc import Mapping

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd

from pfnav.errors import InputError
from pfnav.workflow.names import DUBINS_RUNS as RUNS
from pfnav.workflow.pipeline import load_results
from pfnav.workflow.plotting import draw_sets, draw_terrain, save_figure
from pfnav.workflow.scenario import Scenario
from pfnav.world.sets import Box

TITLES = {"dubins": "no curvature limit", "dubins_curvature": "curvature limited"}
HEADING = 2  # state coordinate of the heading
#: thresholds of issue 3's "done when"
MIN_REACHED_FRACTION = 0.95
MAX_TRAVERSABILITY_ERROR = 0.15
MIN_STARTS = 20


def check_heading_domain(domain: Box) -> Box:
    """Raise :class:`InputError` unless coordinate 2 is periodic over one full turn."""
    if domain.dim != 3:
        raise InputError(f"the Dubins state has 3 coordinates; the domain has {domain.dim}")
    width = float(domain.widths[HEADING])
    if HEADING not in domain.periodic or not np.isclose(width, 2 * np.pi, rtol=0, atol=1e-9):
        raise InputError(
            f"heading coordinate {HEADING}: periodic={HEADING in domain.periodic}, width "
            f"{width:.6g}; expected a periodic coordinate spanning 2 pi (e.g. [-pi, pi))"
        )
    return domain


def scenario(cfg: dict, name: str) -> Scenario:
    """The run's scenario, with the heading checked."""
    sc = Scenario.from_config(cfg, name)
    check_heading_domain(sc.domain)
    return sc


def _trajectory_panel(ax, sc: Scenario, states, metrics, summary, title: str):
    draw_terrain(ax, sc.traversability, sc.extent, label="$b_3(x)$")
    draw_sets(ax, sc, initial_label="initial set $X_{03}$")
    reached = np.asarray(metrics["reached"], dtype=bool)
    failed = ~reached | np.asarray(metrics["collided"], dtype=bool)
    labelled = set()
    for traj, bad in zip(states, failed, strict=True):
        label = "not reached / collided" if bad else "closed loop"
        ax.plot(
            traj[:, 0],
            traj[:, 1],
            color="tab:red" if bad else "tab:purple",
            lw=1.0 if bad else 0.6,
            alpha=0.9 if bad else 0.45,
            label=None if label in labelled else label,
        )
        labelled.add(label)
    s = summary
    ax.set_title(
        f"{title}: {s['n_reached']}/{s['n_trajectories']} reached, {s['n_collided']} "
        f"collided\n$\\int b\\,dt$: {s['traversability_predicted']:.3f} predicted, "
        f"{s['traversability_simulated']:.3f} simulated",
        fontsize=9.5,
    )
    ax.legend(loc="lower right", fontsize=7.5, framealpha=0.9)


def _panels(cfgs: Mapping[str, dict], results_dirs: Mapping[str, object]):
    """(scenario, results, config) per run present in both mappings, in RUNS order."""
    names = [n for n in RUNS if n in cfgs and n in results_dirs]
    if not names:
        raise InputError(f"no Dubins run given; expected configs and results for any of {RUNS}")
    return [(n, scenario(cfgs[n], n), load_results(results_dirs[n]), cfgs[n]) for n in names]


def fig3_dubins(cfgs: Mapping[str, dict], results_dirs: Mapping[str, object]):
    """The paper's Fig. 3: position trajectories over b3 with X03, XT3 and Xu5.

    One panel per run (``dubins``, its solution without gamma when it was solved, and
    ``dubins_curvature``). Trajectories that did not reach XT3 or touched Xu5 are red.
    """
    panels = []
    for name, sc, res, cfg in _panels(cfgs, results_dirs):
        traj, summ = res["trajectories"], res["summary"]
        gamma = cfg["program"].get("gamma")
        budget = "no $\\gamma$" if gamma is None else f"$\\gamma$ = {gamma:g}"
        panels.append((sc, traj["states"], res["metrics"], summ, f"{TITLES[name]}, {budget}"))
        if "states_unconstrained" in traj:
            free = {**summ, **summ["unconstrained"]}
            metrics = _unconstrained_metrics(sc, traj["states_unconstrained"])
            panels.append(
                (sc, traj["states_unconstrained"], metrics, free, f"{TITLES[name]}, no $\\gamma$")
            )
    fig, axes = plt.subplots(1, len(panels), figsize=(5.6 * len(panels), 5.4), squeeze=False)
    for ax, (sc, states, metrics, summ, title) in zip(axes[0], panels, strict=True):
        _trajectory_panel(ax, sc, states, metrics, summ, title)
    fig.suptitle(
        "Example 2: Dubins car, 18 x 18 x 8 RBF centres, upwind Markov chain + Clarabel",
        fontsize=11,
    )
    fig.subplots_adjust(wspace=0.35)
    return fig


def _unconstrained_metrics(sc: Scenario, states) -> pd.DataFrame:
    """Reached / collided flags of stored trajectories (the metrics table holds only the
    constrained run's)."""
    reached = np.zeros(len(states), dtype=bool)
    collided = np.zeros(len(states), dtype=bool)
    for i, traj in enumerate(states):
        traj = traj[~np.isnan(traj[:, 0])]
        reached[i] = bool(sc.target.contains(traj[-1:])[0])
        for obs in sc.obstacles:
            collided[i] |= bool(np.any(obs.contains(traj)))
    return pd.DataFrame({"reached": reached, "collided": collided})


def fig4_dubins_controls(cfgs: Mapping[str, dict], results_dirs: Mapping[str, object]):
    """The paper's Fig. 4: u1 and u2 against time for every trajectory, bounds dashed.

    One column per run; the curvature run gets a third row with ``|u2| / |u1|`` and its
    bound ``1 / C``.
    """
    panels = _panels(cfgs, results_dirs)
    has_curv = any(cfg["program"].get("curvature") is not None for *_, cfg in panels)
    rows = 3 if has_curv else 2
    fig, axes = plt.subplots(
        rows, len(panels), figsize=(5.8 * len(panels), 2.4 * rows), squeeze=False, sharex="col"
    )
    for col, (name, _sc, res, cfg) in enumerate(panels):
        t = res["trajectories"]["t"]
        controls = res["trajectories"]["controls"]
        bound = np.broadcast_to(np.asarray(cfg["program"]["control_bound"], float), (2,))
        for j, label in enumerate(("$u_1$ [m/s]", "$u_2$ [rad/s]")):
            ax = axes[j, col]
            ax.plot(t, controls[:, :, j].T, color="tab:purple", lw=0.5, alpha=0.35)
            for sign in (1, -1):
                ax.axhline(sign * bound[j], color="k", ls="--", lw=1)
            ax.set_ylabel(label)
            ax.set_ylim(-1.15 * bound[j], 1.15 * bound[j])
        axes[0, col].set_title(
            f"{TITLES[name]}: {controls.shape[0]} trajectories, "
            f"max $|u|$ = {res['summary']['max_abs_u']:.3f} (bound {bound.max():g})",
            fontsize=9.5,
        )
        C = cfg["program"].get("curvature")
        if has_curv:
            ax = axes[2, col]
            if C is None:
                ax.set_axis_off()
            else:
                with np.errstate(divide="ignore", invalid="ignore"):
                    kappa = np.abs(controls[:, :, 1]) / np.abs(controls[:, :, 0])
                ax.plot(t, kappa.T, color="tab:purple", lw=0.5, alpha=0.35)
                ax.axhline(1.0 / C, color="k", ls="--", lw=1)
                ax.set_ylim(0, 1.15 / C)
                ax.set_ylabel("$|u_2|/|u_1|$ [1/m]")
                ax.set_title(
                    f"path curvature: max {res['summary']['max_curvature']:.4f}, bound 1/C = "
                    f"{1.0 / C:g}",
                    fontsize=9.5,
                )
        bottom = axes[2 if (has_curv and C is not None) else 1, col]
        bottom.set_xlabel("time [s]")
        bottom.xaxis.set_tick_params(labelbottom=True)
        last = np.flatnonzero(np.any(~np.isnan(controls[:, :, 0]), axis=0))
        bottom.set_xlim(0, t[last[-1]] if last.size else t[-1])
    fig.tight_layout()
    return fig


def save_fig3(cfgs, results_dirs, out) -> None:
    save_figure(fig3_dubins(cfgs, results_dirs), out)


def save_fig4(cfgs, results_dirs, out) -> None:
    save_figure(fig4_dubins_controls(cfgs, results_dirs), out)


def summary_table(results_dirs: Mapping[str, object]) -> pd.DataFrame:
    """Issue 3's numbers, one row per run."""
    rows = {}
    for name in RUNS:
        if name not in results_dirs:
            continue
        res = load_results(results_dirs[name])
        s, sol = res["summary"], res["solution"]["solution"]
        rows[name] = {
            "starts": s["n_trajectories"],
            "reached": s["n_reached"],
            "collided": s["n_collided"],
            "left domain": s["n_left_domain"],
            "max |u|": s["max_abs_u"],
            "max curvature": s.get("max_curvature"),
            "curvature bound": s.get("curvature_bound"),
            "int b dt predicted": s["traversability_predicted"],
            "int b dt simulated": s["traversability_simulated"],
            "relative error": s["traversability_relative_error"],
            "time predicted [s]": s["expected_time_predicted"],
            "time simulated [s]": s["mean_time"],
            "chain collision mass": sol.get("collision_mass"),
            "chain leak mass": sol.get("leak_mass"),
            "end to end [s]": s["seconds"]["total"],
        }
    return pd.DataFrame(rows).T


def done_criteria(summary: dict) -> dict:
    """Issue 3's "done when" for one run's summary: criterion -> bool."""
    n = summary["n_trajectories"]
    out = {
        f"at least {MIN_STARTS} starts": n >= MIN_STARTS,
        f">= {MIN_REACHED_FRACTION:.0%} reach XT3": summary["n_reached"]
        >= MIN_REACHED_FRACTION * n,
        "none enters Xu5": summary["n_collided"] == 0,
        "max |u| <= bound": summary["max_abs_u"] <= summary["control_bound"],
        f"int b dt within {MAX_TRAVERSABILITY_ERROR:.0%}": summary["traversability_relative_error"]
        <= MAX_TRAVERSABILITY_ERROR,
    }
    if summary.get("curvature_bound") is not None:
        out["max curvature <= bound"] = summary["max_curvature"] <= summary["curvature_bound"]
    return out
