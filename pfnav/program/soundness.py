"""A soundness check for every solve: no vehicle can accumulate less than ``T(x0) / v_max``.

For a start ``x0``, ``T(x0)`` is the smallest ``∫ b ds`` of any path from ``x0`` to the
target that stays in the domain and out of the obstacles (the geodesic distance of the
metric ``b |dx|``). A vehicle whose planar speed is at most ``v_max`` (:func:`max_speed`: from the box bound
``|u_j| <= L_j`` and the Euclidean speed bound ``|u|_2 <= L``) accumulates
``∫ b dt >= ∫ b ds / v_max >= T(x0) / v_max``, so for a unit-mass initial density ``h0``

    lower_bound = E_h0[T(x0)] / v_max <= E_h0[∫ b dt]   (for every feedback).

A program whose predicted ``E[∫ b dt]`` is below this bound found a way to move mass that
no vehicle has (a defect of the learned operator): ``relaxation_ratio = predicted /
lower_bound`` below 0.9 is reported as unsound (and warned about on stderr).

How the bound is made a bound (fast marching over-estimates ``T`` on a grid)
----------------------------------------------------------------------------
``T`` is computed by fast marching (:func:`pfnav.baselines.fast_marching.travel_time`,
scikit-fmm's eikonal equation ``|grad T| = b``) on a grid of ``cells`` nodes per axis over
the extent. Every discretisation choice of the *lower* field errs low:

- ``b`` at a node is the minimum of ``b`` over the node and its 8 neighbours (so a path
  between nodes never sees a cheaper ``b`` than the scheme assumes, up to variation of
  ``b`` below one spacing, which is not bounded);
- obstacles are shrunk by two spacings before their nodes are masked (a wall on the grid
  lies between a masked and a free node; thinner walls only shorten paths);
- the first-order scheme is used: on a constant map its error ``T_h - T`` lies in
  ``[0, 0.9 h b]`` (measured at 61-301 nodes per axis, disc target; the scheme is
  monotone and the exact distance from a convex target is a subsolution of it), and
  ``grid_error_spacings * h * max(b)`` is subtracted from it (default 1.5 spacings);
- ``b`` is floored at ``1e-6 max(b)`` (the speed ``1/b`` must be finite; ``b`` is zero on
  the target), which raises ``T`` by at most ``1e-6 max(b)`` per unit of path length;
- between nodes, ``T(x) >= T(node) - b_cell |x - node|`` (the straight segment to a
  corner node of ``x``'s cell, ``b_cell`` the largest ``b`` at the cell's neighbourhood),
  the largest of the four corner values is taken.

The *estimate* field (second-order scheme on ``b`` at the nodes, true obstacle radii) is
the best value of ``T``, used for the cost ratio of a closed loop to the optimum.
"""

from __future__ import annotations

import math
import sys
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
from scipy.ndimage import distance_transform_edt, maximum_filter, minimum_filter

from pfnav.baselines.fast_marching import travel_time
from pfnav.errors import InputError
from pfnav.world.sets import Disc, sample_initial
from pfnav.world.terrain import check_traversability_values, grid_axes

#: b is raised to at least this fraction of max(b) before the speed 1 / b is formed: 1e-6, far
#: below fast marching's 1e-3, as the floor raises T and every raise loosens the lower bound
B_FLOOR = 1.0e-6
#: relaxation ratios below this are reported as unsound
SOUND_RATIO = 0.9


@dataclass(frozen=True)
class GeodesicField:
    """``T(x)``: smallest ``∫ b ds`` from ``x`` to the target, on a grid.

    Attributes
    ----------
    axes : (ndarray (n1,), ndarray (n2,))
        Node coordinates along x1 and x2 (first and last nodes on the extent's edges).
    estimate : ndarray (n1, n2)
        Second-order fast marching on ``b`` at the nodes; ``nan`` on obstacle nodes and
        where the target cannot be reached.
    lower : ndarray (n1, n2)
        A lower bound on ``T`` at the nodes (module docstring); 0 on obstacle nodes and in
        pockets the search cannot reach even with the shrunken obstacles (scikit-fmm masks
        them: 0 is a valid, if weak, bound there); 0 everywhere when ``b`` is 0 everywhere.
    b_cell_max : ndarray (n1 - 1, n2 - 1)
        Largest ``b`` over each cell's corner nodes and their neighbours.
    grid_error : float
        What was subtracted from the first-order travel time (``b * s`` units).
    """

    axes: tuple[np.ndarray, np.ndarray]
    estimate: np.ndarray
    lower: np.ndarray
    b_cell_max: np.ndarray
    grid_error: float

    @property
    def spacing(self) -> tuple[float, float]:
        return (float(self.axes[0][1] - self.axes[0][0]), float(self.axes[1][1] - self.axes[1][0]))

    def _cells(self, x) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Positions clipped to the grid ``(N, 2)`` and lower-left corner indices ``(N,)``."""
        x = np.atleast_2d(np.asarray(x, dtype=float))
        if x.ndim != 2 or x.shape[1] < 2 or not np.all(np.isfinite(x[:, :2])):
            raise InputError(
                f"points of shape {np.shape(x)}; expected finite (N, n) with n >= 2 "
                "(positions in the first two columns)"
            )
        p = np.column_stack([np.clip(x[:, k], self.axes[k][0], self.axes[k][-1]) for k in range(2)])
        idx = [
            np.clip(
                ((p[:, k] - self.axes[k][0]) // self.spacing[k]).astype(int),
                0,
                self.axes[k].size - 2,
            )
            for k in range(2)
        ]
        return p, idx[0], idx[1]

    def lower_at(self, x) -> np.ndarray:
        """Lower bound on ``T`` at points ``x`` (shape ``(N, n)``, position first), ``(N,)``."""
        p, i, j = self._cells(x)
        b = self.b_cell_max[i, j]
        best = np.full(p.shape[0], -np.inf)
        for di in (0, 1):
            for dj in (0, 1):
                node = np.column_stack([self.axes[0][i + di], self.axes[1][j + dj]])
                dist = np.linalg.norm(p - node, axis=1)
                best = np.maximum(best, self.lower[i + di, j + dj] - b * dist)
        return np.maximum(best, 0.0)

    def estimate_at(self, x) -> np.ndarray:
        """Bilinear interpolation of :attr:`estimate` at ``x``, ``(N,)`` (masked nodes take
        the value of their nearest reached node, as next to a wall)."""
        p, i, j = self._cells(x)
        reach = np.isfinite(self.estimate)
        _, nearest = distance_transform_edt(~reach, sampling=self.spacing, return_indices=True)
        filled = self.estimate[nearest[0], nearest[1]]
        s = (p[:, 0] - self.axes[0][i]) / self.spacing[0]
        t = (p[:, 1] - self.axes[1][j]) / self.spacing[1]
        return (
            (1 - s) * (1 - t) * filled[i, j]
            + s * (1 - t) * filled[i + 1, j]
            + (1 - s) * t * filled[i, j + 1]
            + s * t * filled[i + 1, j + 1]
        )


def _grid_cells(cells) -> tuple[int, int]:
    shape = (cells, cells) if np.isscalar(cells) else tuple(cells)
    if len(shape) != 2 or not all(float(c).is_integer() and int(c) >= 3 for c in shape):
        raise InputError(f"cells {cells!r}; expected an integer >= 3 or a pair of them")
    return int(shape[0]), int(shape[1])


def geodesic_distance(
    traversability: Callable[[np.ndarray], np.ndarray],
    extent,
    target: Disc,
    obstacles: Sequence[Disc] = (),
    cells=401,
    *,
    grid_error_spacings: float = 1.5,
) -> GeodesicField:
    """Fast-marching ``T(x) = min ∫ b ds`` to ``target``, obstacles as walls.

    Parameters
    ----------
    traversability : callable
        ``b(x)`` for points ``(N, 2)`` (or more columns; only positions are read) -> ``(N,)``.
    extent : (x1_min, x1_max, x2_min, x2_max)
        The position plane of the domain; paths stay inside it.
    target : Disc
        ``T = 0`` on it.
    obstacles : sequence of Disc
    cells : int or (int, int)
        Grid nodes per axis (spacing ``h = width / (cells - 1)``).
    grid_error_spacings : float
        Subtracted from the first-order travel time, in units of ``h * max(b)``
        (measured first-order error on a constant map: at most 0.9).

    Returns
    -------
    GeodesicField
    """
    n1, n2 = _grid_cells(cells)
    axes = grid_axes((n1, n2), extent)
    if not (np.isfinite(grid_error_spacings) and grid_error_spacings >= 0):
        raise InputError(f"grid_error_spacings {grid_error_spacings!r}; expected a number >= 0")
    spacing = [float(axes[0][1] - axes[0][0]), float(axes[1][1] - axes[1][0])]
    h = max(spacing)
    g1, g2 = np.meshgrid(axes[0], axes[1], indexing="ij")
    pts = np.column_stack([g1.ravel(), g2.ravel()])
    b = check_traversability_values(np.asarray(traversability(pts)).reshape(n1, n2))
    b_max = float(b.max())
    phi = np.hypot(g1 - target.centre[0], g2 - target.centre[1]) - target.radius
    if not np.any(phi < 0):
        raise InputError(
            f"target disc (centre {target.centre.tolist()}, radius {target.radius:g}) holds no "
            f"node of the {n1} x {n2} grid over {tuple(extent)}; expected a finer grid or a "
            "target inside the extent"
        )

    def march(values, shrink, order):
        blocked = np.zeros((n1, n2), dtype=bool)
        for obs in obstacles:
            r = obs.radius - shrink
            if r > 0:
                blocked |= np.hypot(g1 - obs.centre[0], g2 - obs.centre[1]) < r
        blocked &= phi > 0
        # the floor is relative to the map's own max(b), also for its minimum-filtered values
        t, mask = travel_time(
            values, phi, spacing, b_floor=B_FLOOR, b_max=b_max, blocked=blocked, order=order
        )
        t[phi <= 0] = 0.0
        return t, blocked | (mask & (phi > 0))

    estimate, _ = march(b, 0.0, 2)
    b_low = minimum_filter(b, size=3, mode="nearest")
    first, blocked = march(b_low, 2.0 * h, 1)
    grid_error = float(grid_error_spacings * h * b_max)
    lower = np.maximum(first - grid_error, 0.0)
    unreached = ~np.isfinite(first) & ~blocked
    lower[unreached] = np.inf
    lower[blocked & ~unreached] = 0.0
    if b_max == 0:
        # every path costs nothing; the travel times above ran on the floor 1 (a speed of 1)
        estimate = np.where(np.isnan(estimate), np.nan, 0.0)
        lower = np.where(np.isinf(lower), np.inf, 0.0)
    b_high = maximum_filter(b, size=3, mode="nearest")
    b_cell = np.maximum.reduce([b_high[:-1, :-1], b_high[1:, :-1], b_high[:-1, 1:], b_high[1:, 1:]])
    return GeodesicField((axes[0], axes[1]), estimate, lower, b_cell, grid_error)


#: planar speed bound of each vehicle from its control bound: kind -> fn(bound) -> v_max
MAX_SPEED: dict[str, Callable[[np.ndarray], float]] = {}
#: vehicle kinds whose planar speed is at most the Euclidean norm |u|_2 of the control (so a
#: speed bound |u|_2 <= L bounds it by L): x' = u, and the Dubins car's |u1| <= |u|_2
SPEED_AT_MOST_CONTROL_NORM = ("single_integrator", "dubins")


def max_speed_rule(kind: str):
    def register(fn):
        MAX_SPEED[kind] = fn
        return fn

    return register


@max_speed_rule("single_integrator")
def _single_integrator_speed(bound: np.ndarray) -> float:
    # x' = u with |u_j| <= L_j: the fastest direction is a corner of the box
    return float(np.sqrt(np.sum(bound**2)))


@max_speed_rule("dubins")
def _dubins_speed(bound: np.ndarray) -> float:
    # |(x1', x2')| = |u1| <= L_1; the turn rate does not move the car
    return float(bound[0])


def max_speed(kind: str, control_bound, speed_bound: float | None = None) -> float:
    """Largest planar speed a control bound ``|u_j| <= L_j`` and an optional speed bound
    ``|u|_2 <= L`` (:func:`pfnav.program.problem.build_problem`'s ``speed_bound``) allow for
    vehicle ``kind``: the smaller of the two."""
    if kind not in MAX_SPEED:
        raise InputError(
            f"dynamics kind {kind!r} has no planar speed bound; expected one of {sorted(MAX_SPEED)}"
        )
    if speed_bound is not None:
        if not (np.isfinite(speed_bound) and speed_bound > 0):
            raise InputError(f"speed_bound {speed_bound!r}; expected a positive finite number")
        if kind not in SPEED_AT_MOST_CONTROL_NORM:
            raise InputError(
                f"dynamics kind {kind!r}: its planar speed is not known to be at most |u|_2; "
                f"expected one of {SPEED_AT_MOST_CONTROL_NORM} with a speed_bound"
            )
        if control_bound is None:
            return float(speed_bound)
        return min(float(speed_bound), max_speed(kind, control_bound))
    if control_bound is None:
        raise InputError(
            "control_bound None: without a control bound the speed is unbounded and no lower "
            "bound on the accumulated traversability exists; expected [L_1, L_2]"
        )
    bound = np.asarray(control_bound, dtype=float).ravel()
    if bound.size != 2 or not np.all(np.isfinite(bound) & (bound > 0)):
        raise InputError(
            f"control_bound {np.asarray(control_bound).tolist()!r}; expected two positive "
            "finite numbers [L_1, L_2]"
        )
    return MAX_SPEED[kind](bound)


def lower_bound(T: GeodesicField, x0_samples, v_max: float) -> float:
    """``E[T(x0)] / v_max`` over samples of ``h0`` (shape ``(N, n)``), a lower bound on the
    expected ``∫ b dt`` of any vehicle with planar speed ``<= v_max``."""
    if not (np.isfinite(v_max) and v_max > 0):
        raise InputError(f"v_max {v_max!r}; expected a positive finite speed")
    x0 = np.atleast_2d(np.asarray(x0_samples, dtype=float))
    if x0.shape[0] == 0:
        raise InputError("x0_samples is empty; expected at least one sample of h0")
    return float(np.mean(T.lower_at(x0)) / v_max)


def soundness_report(predicted: float, lower_bound: float, threshold: float = SOUND_RATIO) -> dict:
    """``{"lower_bound", "relaxation_ratio", "sound"}``; warns on stderr when unsound.

    ``relaxation_ratio = predicted / lower_bound`` (``inf`` when the bound is 0);
    ``sound`` is ``ratio >= threshold``.
    """
    predicted, lower_bound = float(predicted), float(lower_bound)
    if not (np.isfinite(predicted) and predicted >= 0):
        raise InputError(f"predicted {predicted!r}; expected a finite number >= 0")
    if not (lower_bound >= 0) or np.isnan(lower_bound):
        raise InputError(f"lower_bound {lower_bound!r}; expected a number >= 0")
    ratio = predicted / lower_bound if lower_bound > 0 else math.inf
    sound = bool(ratio >= threshold)
    if not sound:
        print(
            f"[pfnav] warning: predicted E[int b dt] = {predicted:.4g} is {ratio:.3f} x the "
            f"lower bound {lower_bound:.4g} that any vehicle of this speed must accumulate "
            f"(below {threshold}): the program exploits a defect of the learned operator",
            file=sys.stderr,
            flush=True,
        )
    return {"lower_bound": lower_bound, "relaxation_ratio": ratio, "sound": sound}


def cost_ratio_fmm(metrics, starts, T: GeodesicField) -> np.ndarray:
    """Per trajectory: closed-loop ``∫ b ds`` / ``T(x0)`` (the optimal ``∫ b ds`` from its start).

    Parameters
    ----------
    metrics : pandas.DataFrame
        :attr:`pfnav.control.simulate.ClosedLoopResult.metrics` (columns ``int_b_ds``, ``reached``).
    starts : array_like (N, n)
        The trajectories' starts, in the rows' order (``states[:, 0]``).
    T : GeodesicField

    Returns
    -------
    ndarray (N,)
        ``nan`` for trajectories that did not reach the target (their ``∫ b ds`` is partial).
    """
    for col in ("int_b_ds", "reached"):
        if col not in metrics:
            raise InputError(f"metrics has no column {col!r}; expected ClosedLoopResult.metrics")
    starts = np.atleast_2d(np.asarray(starts, dtype=float))
    if starts.shape[0] != len(metrics):
        raise InputError(
            f"{starts.shape[0]} starts for {len(metrics)} metrics rows; expected one per row"
        )
    t0 = T.estimate_at(starts)
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = np.asarray(metrics["int_b_ds"], dtype=float) / t0
    return np.where(np.asarray(metrics["reached"], dtype=bool) & (t0 > 0), ratio, np.nan)


def check_scenario(
    scenario,
    predicted: float | None,
    metrics=None,
    starts=None,
    *,
    cells=241,
    grid_error_spacings: float = 1.5,
    h0_samples: int = 4000,
    seed: int = 0,
    reference_speed: float | None = None,
) -> dict:
    """The soundness fields of one solve of a :class:`pfnav.workflow.scenario.Scenario`, for summaries.

    Parameters
    ----------
    scenario : pfnav.workflow.scenario.Scenario
        Its config's ``dynamics.kind``, ``program.control_bound`` and
        ``program.speed_bound`` give ``v_max``.
    predicted : float or None
        The program's predicted ``E[∫ b dt]`` (``d2 v``); None (no solution): only the
        bound is computed, ``relaxation_ratio`` is nan and ``sound`` False.
    metrics, starts : optional
        A closed loop's :attr:`~pfnav.control.simulate.ClosedLoopResult.metrics` and its starts
        ``(N, n)``: adds the cost ratio to fast marching.
    cells, grid_error_spacings
        As in :func:`geodesic_distance`.
    h0_samples, seed : int
        ``E_h0[T]`` is the mean over this many seeded samples of ``h0``.
    reference_speed : float or None
        The gamma row per distance's ``v_ref`` (:mod:`pfnav.program.gamma_row`): ``predicted``
        is then ``E[∫ b ds] / v_ref + time_weight E[∫ b dt]``, bounded below by its first
        term, ``E[geodesic] / v_ref``, which is the bound used. None: the time row, bound
        ``E[geodesic] / v_max``.

    Returns
    -------
    dict
        ``lower_bound, relaxation_ratio, sound, v_max, grid_error`` and, with a closed
        loop, ``cost_ratio_fmm`` (median over reached trajectories) and
        ``cost_ratio_fmm_max``.
    """
    # the program's h0 sampler (cvxpy-heavy module)

    cfg = scenario.config
    p = cfg["program"]
    v_max = max_speed(cfg["dynamics"]["kind"], p.get("control_bound"), p.get("speed_bound"))
    field = geodesic_distance(
        scenario.traversability,
        scenario.extent,
        scenario.target,
        scenario.obstacles,
        cells,
        grid_error_spacings=grid_error_spacings,
    )
    x0 = sample_initial(scenario.initial, scenario.domain, int(h0_samples), int(seed))
    bound = lower_bound(field, x0, v_max if reference_speed is None else float(reference_speed))
    if predicted is None:
        report = {"lower_bound": bound, "relaxation_ratio": math.nan, "sound": False}
    else:
        report = soundness_report(predicted, bound)
    out = {
        **report,
        "v_max": v_max,
        "grid_error": field.grid_error,
    }
    if metrics is not None:
        ratios = cost_ratio_fmm(metrics, starts, field)
        reached = ratios[np.isfinite(ratios)]
        out["cost_ratio_fmm"] = float(np.median(reached)) if reached.size else math.nan
        out["cost_ratio_fmm_max"] = float(np.max(reached)) if reached.size else math.nan
    return out
