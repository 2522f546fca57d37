"""Fast marching: the eikonal travel time ``T`` of a map, and the planner that descends it.

:func:`travel_time` is pfnav's one set-up of scikit-fmm's eikonal solve ``|grad T| = b``
(the planner below and :func:`pfnav.program.soundness.geodesic_distance` both call it);
:func:`fast_marching` back-traces the continuous optimum of ``∫ b ds`` from it, and
:func:`pooled_fast_marching` runs it on a big map pooled to a grid it can afford. Inputs
and results are those of :mod:`pfnav.baselines.grid_planners`.
"""

from __future__ import annotations

import math
import time

import numpy as np
import skfmm
from scipy.ndimage import distance_transform_edt

from pfnav.baselines.grid_planners import (
    PlannedPath,
    free_path_exists,
    grid_problem,
    unreachable_error,
)
from pfnav.errors import InputError
from pfnav.world.terrain import grid_axes


def travel_time(
    values, phi, spacing, *, b_floor: float, b_max: float | None = None, blocked=None, order=2
) -> tuple[np.ndarray, np.ndarray]:
    """The eikonal travel time: ``|grad T| = max(b, b_floor * b_max)``, ``T = 0`` where ``phi = 0``.

    Parameters
    ----------
    values : ndarray, shape (n1, n2)
        ``b >= 0`` at the grid nodes (axis 0 along x1).
    phi : ndarray, shape (n1, n2)
        Signed distance to the target's boundary, negative inside the target.
    spacing : (float, float)
        Node spacing along x1 and x2.
    b_floor : float
        ``b`` is raised to at least ``b_floor * b_max`` before the speed ``1 / b`` is formed
        (``b`` is zero on the target and may be elsewhere, where the speed would be
        infinite); this raises the cost of a path of length ``L`` by at most
        ``b_floor * b_max * L``. No default: each caller states its own and why.
    b_max : float, optional
        What ``b_floor`` is relative to (default ``max(values)``); when it is 0 the floor is
        1 (``b = 0`` everywhere: any speed-1 field will do).
    blocked : ndarray of bool, shape (n1, n2), optional
        Nodes the front does not enter (walls).
    order : {1, 2}
        Order of the fast-marching stencil.

    Returns
    -------
    travel : ndarray, shape (n1, n2)
        ``T`` at the nodes; ``nan`` where scikit-fmm masks the result.
    masked : ndarray of bool, shape (n1, n2)
        scikit-fmm's mask of the result: the blocked nodes and those it did not reach.
    """
    b_max = float(values.max()) if b_max is None else float(b_max)
    floor = b_floor * b_max if b_max > 0 else 1.0
    # C order: scikit-fmm reads a Fortran-ordered array as its transpose (a block mean
    # of terrain.cell_averages is one)
    speed = np.ascontiguousarray(1.0 / np.maximum(values, floor))
    if blocked is not None and np.any(blocked):
        phi = np.ma.MaskedArray(phi, mask=np.ascontiguousarray(blocked))
    travel = skfmm.travel_time(phi, speed, dx=list(spacing), order=order)
    del speed
    masked = np.ma.getmaskarray(travel)
    return np.ma.filled(np.ma.asarray(travel, dtype=float), np.nan), masked


def _cell_and_weight(u: float, n: int) -> tuple[int, float]:
    """Lower cell index and fractional offset of grid coordinate ``u`` (clamped to the grid)."""
    u = min(max(u, 0.0), n - 1.0)
    i = min(int(u), n - 2)
    return i, u - i


def bilinear_at(axes, field: np.ndarray, x) -> float:
    """Bilinear interpolant of ``field`` (shape ``(n1, n2)``) at one point ``x`` (shape (2,)).

    Points outside the grid are clamped to its edge.
    """
    i, s = _cell_and_weight((float(x[0]) - axes[0][0]) / (axes[0][1] - axes[0][0]), axes[0].size)
    j, t = _cell_and_weight((float(x[1]) - axes[1][0]) / (axes[1][1] - axes[1][0]), axes[1].size)
    f = field.item
    return float(
        (1 - s) * (1 - t) * f(i, j)
        + s * (1 - t) * f(i + 1, j)
        + (1 - s) * t * f(i, j + 1)
        + s * t * f(i + 1, j + 1)
    )


def descend(axes, v1, v2, start, goal, goal_radius: float, step: float, max_steps: int):
    """Integrate ``dx/ds = v / |v|`` by classical RK4 from ``start`` into a goal disc.

    ``v = (v1, v2)`` is the bilinear interpolant of two grid fields of shape ``(n1, n2)``
    on ``axes``; the path is clamped to the grid's box. The loop is scalar Python floats
    (one RK4 step reads 16 grid values): a step costs a few microseconds, and no array
    of the map's size is allocated.

    Parameters
    ----------
    axes : (ndarray (n1,), ndarray (n2,))
        Uniform, increasing cell-centre coordinates.
    v1, v2 : ndarray, shape (n1, n2)
        Components of the (unnormalised) direction field.
    start, goal : array_like, shape (2,)
    goal_radius : float
    step : float
        RK4 step, metres.
    max_steps : int

    Returns
    -------
    points : list of ndarray (2,)
        From ``start``; the last point is on the disc's boundary when ``reached``.
    reached : bool
    message : str
        How the integration ended.
    """
    x0, y0 = float(axes[0][0]), float(axes[1][0])
    d0, d1 = float(axes[0][1] - axes[0][0]), float(axes[1][1] - axes[1][0])
    n0, n1 = axes[0].size, axes[1].size
    lo0, hi0, lo1, hi1 = x0, float(axes[0][-1]), y0, float(axes[1][-1])
    f1, f2 = v1.item, v2.item
    gx, gy, radius = float(goal[0]), float(goal[1]), float(goal_radius)
    r2 = radius * radius
    h = float(step)

    def direction(p: float, q: float) -> tuple[float, float]:
        i, s = _cell_and_weight((p - x0) / d0, n0)
        j, t = _cell_and_weight((q - y0) / d1, n1)
        w00, w10, w01, w11 = (1 - s) * (1 - t), s * (1 - t), (1 - s) * t, s * t
        a = w00 * f1(i, j) + w10 * f1(i + 1, j) + w01 * f1(i, j + 1) + w11 * f1(i + 1, j + 1)
        b = w00 * f2(i, j) + w10 * f2(i + 1, j) + w01 * f2(i, j + 1) + w11 * f2(i + 1, j + 1)
        norm = math.hypot(a, b)
        return (a / norm, b / norm) if norm > 1e-12 else (0.0, 0.0)

    p, q = float(start[0]), float(start[1])
    points = [np.array([p, q])]
    for _ in range(max_steps):
        a1, b1 = direction(p, q)
        a2, b2 = direction(p + 0.5 * h * a1, q + 0.5 * h * b1)
        a3, b3 = direction(p + 0.5 * h * a2, q + 0.5 * h * b2)
        a4, b4 = direction(p + h * a3, q + h * b3)
        dp = h * (a1 + 2 * a2 + 2 * a3 + a4) / 6
        dq = h * (b1 + 2 * b2 + 2 * b3 + b4) / 6
        if math.hypot(dp, dq) < 1e-6 * h:
            return points, False, f"gradient vanished at {[round(p, 4), round(q, 4)]}"
        pn, qn = min(max(p + dp, lo0), hi0), min(max(q + dq, lo1), hi1)
        if math.hypot(pn - gx, qn - gy) <= radius:
            # cut the last step at the disc's boundary: |x + s (x_new - x) - goal| = R
            ex, ey, fx, fy = pn - p, qn - q, p - gx, q - gy
            aa, bb, cc = ex * ex + ey * ey, 2 * (fx * ex + fy * ey), fx * fx + fy * fy - r2
            s = (-bb - math.sqrt(max(bb * bb - 4 * aa * cc, 0.0))) / (2 * aa)
            s = min(max(s, 0.0), 1.0)
            points.append(np.array([p + s * ex, q + s * ey]))
            return points, True, "entered the goal disc"
        points.append(np.array([pn, qn]))
        p, q = pn, qn
    return points, False, f"stopped after max_steps={max_steps}"


#: :func:`fast_marching`'s floor of ``b`` relative to ``max b``: 1e-3 keeps the speed ``1 / b``
#: within 1000 x of the slowest, and the committed baseline paths and ratios were made with it
FMM_B_FLOOR = 1e-3


def fast_marching(
    values,
    extent,
    start,
    goal,
    goal_radius: float,
    *,
    blocked=None,
    b_floor: float = FMM_B_FLOOR,
    step: float | None = None,
    max_steps: int | None = None,
    order: int = 2,
) -> PlannedPath:
    """Continuous optimum of ``∫ b ds`` by fast marching, with a gradient back-trace.

    Parameters
    ----------
    values, extent, start, goal, blocked
        As in :func:`astar_paper`; ``values`` is read as samples of a map on the cell
        centres.
    goal_radius : float
        Radius of the goal disc, metres; at least the largest cell spacing, so that the
        disc's boundary (the zero level set the front starts from) is resolved.
    b_floor : float
        The floor of ``b`` relative to ``max(b)`` (:func:`travel_time`). The default
        :data:`FMM_B_FLOOR` = 1e-3: the baseline's committed paths and ratios were made with
        it, and a path of length ``L`` costs at most ``1e-3 max(b) L`` more for it.
    step : float, optional
        Back-trace step, metres (default: a quarter of the smallest cell spacing).
    max_steps : int, optional
        Back-trace step limit (default: enough steps for a path four times the
        perimeter of the extent; an optimal path is far shorter).
    order : {1, 2}
        Order of the fast-marching stencil.

    Returns
    -------
    PlannedPath
        ``objective`` is the travel time ``T`` at the start (the optimal ``∫ b ds`` of
        the discretised eikonal equation). ``reached`` is False when the back-trace
        stalls (a flat or inverted gradient) or runs out of steps.

    Notes
    -----
    ``T`` solves ``|grad T| = max(b, floor)`` with ``T = 0`` on the goal disc's boundary.
    The optimal path follows ``dx/ds = -grad T / |grad T|``; it is integrated by classical
    RK4 with fixed step ``step`` on the bilinear interpolant of ``numpy.gradient(T)``,
    until it enters the goal disc; the last step is cut at the disc's boundary.
    """
    prob = grid_problem(values, extent, start, goal, goal_radius, blocked)
    if goal_radius < max(prob.spacing):
        raise InputError(
            f"goal_radius {goal_radius:g} for fast marching; expected at least the cell "
            f"spacing {max(prob.spacing):g} so the goal disc is resolved on the grid"
        )
    if not (np.isfinite(b_floor) and 0 < b_floor <= 1):
        raise InputError(f"b_floor {b_floor!r}; expected a number in (0, 1]")
    if order not in (1, 2):
        raise InputError(f"order {order!r}; expected 1 or 2")
    h = 0.25 * min(prob.spacing) if step is None else float(step)
    if not (np.isfinite(h) and h > 0):
        raise InputError(f"step {step!r}; expected a positive finite length (metres)")
    if max_steps is None:
        x1min, x1max, x2min, x2max = prob.extent
        max_steps = int(math.ceil(8 * ((x1max - x1min) + (x2max - x2min)) / h))
    max_steps = int(max_steps)

    t0 = time.perf_counter()
    # broadcast (n1, 1) against (1, n2): no meshgrid of the whole map
    phi = (
        np.hypot(prob.axes[0][:, None] - prob.goal[0], prob.axes[1][None, :] - prob.goal[1])
        - prob.goal_radius
    )
    travel, travel_masked = travel_time(
        prob.values, phi, prob.spacing, b_floor=b_floor, blocked=prob.blocked, order=order
    )
    reach = np.isfinite(travel) & ~travel_masked
    del travel_masked
    if not reach[prob.start_cell]:
        raise unreachable_error(prob)
    # Blocked or unreached cells take the travel time of their nearest reached cell, so
    # the gradient next to a wall runs along it (a large fill would push the path off
    # the wall and lengthen it).
    if reach.all():
        t_fill = travel
    else:
        _, nearest = distance_transform_edt(~reach, sampling=prob.spacing, return_indices=True)
        t_fill = travel[nearest[0], nearest[1]]
        del nearest
    del travel, reach
    t_fill = np.where(phi < 0, 0.0, t_fill)  # inside the disc: the target, T = 0
    del phi
    grad1, grad2 = np.gradient(t_fill, *prob.spacing)
    np.negative(grad1, out=grad1)
    np.negative(grad2, out=grad2)
    points, reached, message = descend(
        prob.axes, grad1, grad2, prob.start, prob.goal, prob.goal_radius, h, max_steps
    )
    del grad1, grad2
    path = np.array(points)
    if path.shape[0] < 2:
        path = np.vstack([path, path])
    seconds = time.perf_counter() - t0
    return PlannedPath(
        "fast_marching",
        path,
        reached,
        seconds,
        bilinear_at(prob.axes, t_fill, prob.start),
        len(points) - 1,
        message,
    )


#: :func:`pooled_fast_marching`: cells a side of the grid fast marching runs on by default
POOLED_MAX_SIDE = 1000


def fast_marching_shape(shape, extent, goal_radius: float, max_side: int) -> tuple[int, int]:
    """The grid fast marching needs on a map of ``shape`` cells: the map's own, or a finer one
    whose spacing is at most ``goal_radius`` (the goal disc resolved), of at most
    ``max(max_side, max(shape))`` cells a side; otherwise :class:`InputError`."""
    widths = (extent[1] - extent[0], extent[3] - extent[2])
    r = float(goal_radius)

    def cells(n: int, w: float):
        if not r > 0:
            return math.inf
        m = math.ceil(w / r) + 1
        return max(int(n), m + 1 if w / (m - 1) > r else m)  # the rounding of w / r

    fine = tuple(cells(n, w) for n, w in zip(shape, widths, strict=True))
    most = max(int(max_side), *map(int, shape))
    if max(fine) > most:
        raise InputError(
            f"goal radius {r:g} for fast marching on a map {widths[0]:g} x {widths[1]:g} wide; "
            f"expected at least {max(widths) / (most - 1):g} (a spacing of {most} cells a side), "
            "or the grid-optimum baseline"
        )
    return fine


def pooled_fast_marching(
    values,
    extent,
    start,
    goal,
    goal_radius: float,
    *,
    blocked=None,
    max_side: int = POOLED_MAX_SIDE,
    **options,
) -> PlannedPath:
    """:func:`fast_marching` on the map pooled to at most ``max_side`` cells a side.

    The pooled grid spans the same extent with ``m = ceil((n - 1) / k) + 1`` cells along an
    axis of ``n`` cells (pooling factor ``k``); its values are the means of the map's cells
    in each pooled cell and a pooled cell is blocked if any of its cells is
    (:func:`pfnav.world.terrain.cell_averages`), so narrow free gaps may close: ``k`` is halved
    until the pooled free cells join the start to the goal disc (down to ``k = 1``, the map
    itself), and it is at most what keeps the pooled spacing within ``goal_radius``
    (fast marching needs the disc resolved); a disc smaller than a cell of the map has the
    bilinear map sampled finer (:func:`fast_marching_shape`, blocked cells by nearest). Why: the fast-marching cost of a 4000 x 4000
    map is about 18 CPU s (scikit-fmm), a 1000 x 1000 pooled grid's about 1 s, and the
    continuous optimum of a smooth map changes by far less than the 8-connected grid
    optimum's own excess over it (README, big maps).

    Parameters
    ----------
    values, extent, start, goal, goal_radius, blocked
        As in :func:`fast_marching`.
    max_side : int
        Most cells a side of the pooled grid (``>= 2``).
    **options
        Passed to :func:`fast_marching` (``b_floor``, ``step``, ``order``, ``max_steps``).

    Returns
    -------
    PlannedPath
        ``planner`` is ``"fast_marching"``; the path is on the pooled grid's map (score it
        on the full map, :func:`pfnav.baselines.path_metrics.line_integral`); ``objective`` is the
        travel time at the start on the pooled map; ``message`` names the pooled grid.
    """
    from pfnav.world.terrain import cell_averages

    prob = grid_problem(values, extent, start, goal, goal_radius, blocked)
    if int(max_side) != max_side or int(max_side) < 2:
        raise InputError(f"max_side {max_side!r}; expected an integer >= 2 (cells a side)")
    t0 = time.perf_counter()
    shape = prob.values.shape
    widths = (prob.extent[1] - prob.extent[0], prob.extent[3] - prob.extent[2])
    k = max(1, math.ceil((max(shape) - 1) / (int(max_side) - 1)))

    def pooled_shape(k):
        return tuple(max(2, math.ceil((n - 1) / k) + 1) for n in shape)

    def pooled_spacing(k):
        return max(w / (m - 1) for w, m in zip(widths, pooled_shape(k), strict=True))

    while k > 1 and pooled_spacing(k) > prob.goal_radius:
        k -= 1
    while k > 1:
        axes = grid_axes(pooled_shape(k), prob.extent)
        coarse_blocked = (
            cell_averages(prob.blocked.astype(float), prob.extent, axes) > 0
            if prob.blocked.any()
            else np.zeros(pooled_shape(k), dtype=bool)
        )
        if free_path_exists(coarse_blocked, prob.extent, prob.start, prob.goal, prob.goal_radius):
            break
        k //= 2
    fine = fast_marching_shape(shape, prob.extent, prob.goal_radius, int(max_side))
    if k == 1 and fine != shape:
        # a goal disc smaller than a cell: the bilinear map sampled finer, the blocked cells
        # by their nearest cell (the mask's topology unchanged)
        axes = grid_axes(fine, prob.extent)
        near = [
            np.rint((axes[i] - prob.axes[i][0]) / prob.spacing[i]).astype(np.intp) for i in range(2)
        ]
        path = fast_marching(
            cell_averages(prob.values, prob.extent, axes),
            prob.extent,
            prob.start,
            prob.goal,
            prob.goal_radius,
            blocked=prob.blocked[np.ix_(near[0], near[1])],
            **options,
        )
        grid_text = f"{fine[0]} x {fine[1]} cells (the map sampled finer than its cells)"
    elif k == 1:
        path = fast_marching(
            prob.values,
            prob.extent,
            prob.start,
            prob.goal,
            prob.goal_radius,
            blocked=prob.blocked,
            **options,
        )
        grid_text = f"the map's {shape[0]} x {shape[1]} cells"
    else:
        coarse = cell_averages(prob.values, prob.extent, axes)
        path = fast_marching(
            coarse,
            prob.extent,
            prob.start,
            prob.goal,
            prob.goal_radius,
            blocked=coarse_blocked,
            **options,
        )
        grid_text = f"{coarse.shape[0]} x {coarse.shape[1]} cells (pooled {k} x {k})"
    return PlannedPath(
        "fast_marching",
        path.path,
        path.reached,
        time.perf_counter() - t0,
        path.objective,
        path.n_expanded,
        f"{path.message} on {grid_text}",
    )
