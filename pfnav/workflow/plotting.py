"""Figures: terrain maps with sets and closed-loop trajectories.

Primitives (``draw_terrain``, ``draw_sets``, ``draw_trajectories``, ``save_figure``) are
shared by every experiment; figure functions for one paper figure build on them.
"""

from __future__ import annotations

import matplotlib.pyplot as plt
from matplotlib.patches import Circle

from pfnav.io import atomic_path
from pfnav.workflow.pipeline import load_results
from pfnav.workflow.scenario import Scenario
from pfnav.world.terrain import sample_on_grid


def draw_terrain(ax, b, extent, resolution: int = 241, cmap: str = "YlOrBr", label="b(x)"):
    """Traversability as an image (axis 0 of the grid along x1) with a colour bar."""
    values = sample_on_grid(b, extent, (resolution, resolution))
    im = ax.imshow(
        values.T, origin="lower", extent=extent, cmap=cmap, vmin=0, interpolation="bilinear"
    )
    ax.figure.colorbar(im, ax=ax, fraction=0.046, pad=0.04, label=label)
    ax.set_xlim(extent[0], extent[1])
    ax.set_ylim(extent[2], extent[3])
    ax.set_aspect("equal")
    ax.set_xlabel("$x_1$ [m]")
    ax.set_ylabel("$x_2$ [m]")
    return im


def draw_sets(ax, sc: Scenario, initial_label="initial sets $X_0$"):
    for i, s in enumerate(sc.initial):
        ax.add_patch(
            Circle(
                s.centre,
                s.radius,
                fill=False,
                ls="--",
                lw=1.5,
                color="tab:blue",
                label=initial_label if i == 0 else None,
            )
        )
    ax.add_patch(
        Circle(
            sc.target.centre,
            sc.target.radius,
            fill=False,
            lw=2,
            color="tab:green",
            label="target $X_T$",
        )
    )
    for i, o in enumerate(sc.obstacles):
        ax.add_patch(
            Circle(
                o.centre,
                o.radius,
                color="0.25",
                alpha=0.85,
                label="obstacle $X_u$" if i == 0 else None,
            )
        )


def draw_trajectories(ax, states, color="tab:purple", label="closed loop", lw=0.8, alpha=0.8):
    """Position traces of ``states`` (shape ``(N, K, n)``, NaN after a stop)."""
    for i, traj in enumerate(states):
        ax.plot(
            traj[:, 0], traj[:, 1], color=color, lw=lw, alpha=alpha, label=label if i == 0 else None
        )
        ax.plot(traj[0, 0], traj[0, 1], ".", color=color, ms=3)


def save_figure(fig, path, dpi: int = 150) -> None:
    with atomic_path(path, ".png") as tmp:
        fig.savefig(tmp, dpi=dpi, bbox_inches="tight")
    plt.close(fig)


def fig1_single_integrator(cfg: dict, results_dir, n_show: int = 60):
    """The paper's Fig. 1: trajectories from X01 and X02 over b1, with and without gamma."""
    sc = Scenario.from_config(cfg, "single_integrator")
    res = load_results(results_dir)
    summ = res["summary"]
    traj = res["trajectories"]
    extent = sc.extent
    panels = [("states", summ, f"with $\\gamma$ = {cfg['program']['gamma']:g}")]
    if "states_unconstrained" in traj:
        panels.append(("states_unconstrained", summ["unconstrained"], "without $\\gamma$"))
    fig, axes = plt.subplots(1, len(panels), figsize=(6.2 * len(panels), 5.6), squeeze=False)
    for ax, (key, s, title) in zip(axes[0], panels, strict=True):
        draw_terrain(ax, sc.traversability, extent)
        draw_sets(ax, sc)
        draw_trajectories(ax, traj[key][:n_show])
        ax.set_title(
            f"{title}: {s['n_reached']}/{s['n_trajectories']} reached, "
            f"{s['n_collided']} collided\n"
            f"$\\int b\\,dt$: {s['traversability_predicted']:.3f} predicted, "
            f"{s['traversability_simulated']:.3f} simulated",
            fontsize=10,
        )
        ax.legend(loc="lower center", fontsize=8, framealpha=0.9)
    fig.subplots_adjust(wspace=0.3)
    fig.suptitle("Example 1: single integrator, 625 RBFs, A-NSDMD + Clarabel", fontsize=11)
    return fig


def save_fig1(cfg: dict, results_dir, out) -> None:
    save_figure(fig1_single_integrator(cfg, results_dir), out)
