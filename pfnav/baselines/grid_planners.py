"""Baseline path planners on a traversability grid (the paper's A* comparison, Sec. V).

All three planners read the same grid of values ``b`` of shape ``(n1, n2)`` over
``extent = (x1_min, x1_max, x2_min, x2_max)`` (axis 0 along x1, centres on the extent's
edges; see :mod:`pfnav.world.terrain`), a start point and a goal disc in metres, and return a
:class:`PlannedPath` whose ``path`` is a polyline in metres, shape ``(K, 2)``, from the
start to the first point inside the goal disc.

``astar_paper``
    A* as the paper configures it: 8-connected cells, ``g`` = accumulated ``b`` of the
    cells entered (a diagonal move costs the same as an axial one), ``h`` = Euclidean
    distance in metres to the goal centre. It optimises a different objective from
    ``∫ b ds`` and its heuristic is not admissible in general (see its docstring).
``grid_optimum``
    The exact minimum of ``∫ b ds`` over 8-connected paths on the same grid graph
    (Dijkstra via :class:`skimage.graph.MCP_Geometric`): an edge costs the mean ``b`` of
    its two cells times its length.
``fast_marching``
    The continuous optimum of ``∫ b ds`` (eikonal equation ``|grad T| = b`` solved by
    scikit-fmm), back-traced by RK4 steps down the interpolated gradient of ``T``.

Cells may be blocked with a boolean mask ``blocked`` of shape ``(n1, n2)``: the grid
planners never enter a blocked cell; the fast-marching path may cut a blocked corner by
less than half a cell (the wall lies somewhere between a blocked and a free centre).
"""

from __future__ import annotations

import heapq
import math
import time
from dataclasses import dataclass, field

import numpy as np
import skfmm
from scipy.ndimage import distance_transform_edt, label
from skimage.graph import MCP_Geometric

from pfnav.errors import InputError
from pfnav.world.checks import check_inside_extent, check_point
from pfnav.world.terrain import check_traversability_values, grid_axes, nearest_cell

#: The 8 moves of the grid graph, as (di, dj) index offsets.
MOVES_8 = ((-1, -1), (-1, 0), (-1, 1), (0, -1), (0, 1), (1, -1), (1, 0), (1, 1))


@dataclass(frozen=True)
class PlannedPath:
    """Result of one planner.

    Attributes
    ----------
    planner : str
        ``"astar_paper"``, ``"grid_optimum"`` or ``"fast_marching"``.
    path : ndarray, shape (K, 2)
        Polyline in metres from the start point to the first point inside the goal disc.
    reached : bool
        Whether the last point of ``path`` lies in the goal disc.
    seconds : float
        Wall-clock time of the search (and back-trace), excluding input checks.
    objective : float
        The value the planner minimised, in its own units: ``g`` of the goal cell for
        ``astar_paper`` (sum of ``b`` over entered cells), the graph path cost for
        ``grid_optimum`` (metres x b), the travel time ``T(start)`` for
        ``fast_marching`` (metres x b). Compare planners with
        :func:`pfnav.baselines.path_metrics.score_path`, not with this.
    n_expanded : int
        Nodes expanded by the search (cells popped from the queue; for
        ``fast_marching`` the number of back-trace steps).
    message : str
        How the search ended.
    """

    planner: str
    path: np.ndarray
    reached: bool
    seconds: float
    objective: float
    n_expanded: int
    message: str = field(default="")

    def __post_init__(self):
        path = np.array(self.path, dtype=float)
        path.setflags(write=False)
        object.__setattr__(self, "path", path)


@dataclass(frozen=True)
class _Problem:
    """Checked inputs shared by the planners."""

    values: np.ndarray
    extent: tuple[float, float, float, float]
    axes: tuple[np.ndarray, np.ndarray]
    spacing: tuple[float, float]
    start: np.ndarray
    goal: np.ndarray
    goal_radius: float
    blocked: np.ndarray
    start_cell: tuple[int, int]
    goal_cells: np.ndarray  # (G, 2) integer indices of cells whose centres lie in the disc
    goal_tolerance: float  # > 0 only when the disc holds no centre and the goal's cell stands in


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


def disc_cells(axes, centre, radius: float) -> np.ndarray:
    """Indices of the grid cells whose centres lie in a disc, in row-major order.

    Only the disc's bounding box is visited, so the cost is O(cells of the box), not
    O(cells of the grid) (a 4000 x 4000 map with a small goal disc).

    Parameters
    ----------
    axes : (ndarray (n1,), ndarray (n2,))
        Increasing cell-centre coordinates.
    centre : array_like, shape (2,)
    radius : float

    Returns
    -------
    ndarray of int, shape (G, 2)
    """
    box = []
    for k in range(2):
        lo = int(np.searchsorted(axes[k], centre[k] - radius, side="left"))
        hi = int(np.searchsorted(axes[k], centre[k] + radius, side="right"))
        box.append(np.arange(lo, hi))
    i, j = np.meshgrid(box[0], box[1], indexing="ij")
    inside = np.hypot(axes[0][i] - centre[0], axes[1][j] - centre[1]) <= radius
    return np.column_stack([i[inside], j[inside]]).astype(np.intp)


def _prepare(values, extent, start, goal, goal_radius, blocked) -> _Problem:
    values = check_traversability_values(values, "traversability grid")
    if values.ndim != 2 or min(values.shape) < 2:
        raise InputError(
            f"traversability grid has shape {values.shape}; expected (n1, n2) with n1, n2 >= 2"
        )
    extent = tuple(float(e) for e in extent)
    if len(extent) != 4:
        raise InputError(f"extent {extent}; expected (x1_min, x1_max, x2_min, x2_max)")
    axes = grid_axes(values.shape, extent)
    spacing = (float(axes[0][1] - axes[0][0]), float(axes[1][1] - axes[1][0]))
    start, goal = check_point(start, "start"), check_point(goal, "goal")
    check_inside_extent(start, "start", extent)
    check_inside_extent(goal, "goal", extent)
    if not (np.isfinite(goal_radius) and goal_radius >= 0):
        raise InputError(f"goal_radius {goal_radius!r}; expected a finite number >= 0")
    goal_radius = float(goal_radius)
    if np.linalg.norm(start - goal) <= goal_radius:
        raise InputError(
            f"start {start.tolist()} lies inside the goal disc (centre {goal.tolist()}, "
            f"radius {goal_radius:g}); expected a start outside it"
        )
    if blocked is None:
        blocked = np.zeros(values.shape, dtype=bool)
    else:
        blocked = np.asarray(blocked)
        if blocked.shape != values.shape or blocked.dtype != bool:
            raise InputError(
                f"blocked mask has shape {blocked.shape} and dtype {blocked.dtype}; "
                f"expected a boolean array of shape {values.shape}"
            )
    start_cell = tuple(int(c) for c in nearest_cell(axes, spacing, start)[0])
    if blocked[start_cell]:
        raise InputError(f"start {start.tolist()} lies in blocked cell {start_cell}")
    goal_cells = disc_cells(axes, goal, goal_radius)
    goal_tolerance = 0.0
    if goal_cells.shape[0] == 0:  # disc smaller than a cell: the goal's own cell is the target
        goal_cells = nearest_cell(axes, spacing, goal).astype(np.intp)
        goal_tolerance = 0.5 * math.hypot(*spacing)
    goal_cells = goal_cells[~blocked[goal_cells[:, 0], goal_cells[:, 1]]]
    if goal_cells.size == 0:
        raise InputError(f"every cell of the goal disc at {goal.tolist()} is blocked")
    return _Problem(
        values,
        extent,
        axes,
        spacing,
        start,
        goal,
        goal_radius,
        blocked,
        start_cell,
        goal_cells,
        goal_tolerance,
    )


def _cells_to_path(prob: _Problem, cells) -> np.ndarray:
    """Polyline in metres: the exact start point, then the cell centres of ``cells``."""
    cells = np.asarray(cells, dtype=int)
    centres = np.column_stack([prob.axes[0][cells[:, 0]], prob.axes[1][cells[:, 1]]])
    if np.allclose(centres[0], prob.start):
        return centres if len(centres) >= 2 else np.vstack([prob.start, centres])
    return np.vstack([prob.start, centres])


def _reached(prob: _Problem, point: np.ndarray) -> bool:
    tol = prob.goal_tolerance + 1e-9 * max(prob.spacing)
    return bool(np.linalg.norm(point - prob.goal) <= prob.goal_radius + tol)


def _unreachable(prob: _Problem) -> InputError:
    return InputError(
        f"goal disc (centre {prob.goal.tolist()}, radius {prob.goal_radius:g}) cannot be "
        f"reached from start {prob.start.tolist()}: blocked cells separate them; "
        "expected a connected free region"
    )


def astar_paper(
    values, extent, start, goal, goal_radius: float = 0.0, *, heuristic_weight=1.0, blocked=None
) -> PlannedPath:
    """A* as configured in the paper (Sec. V): g = sum of b entered, h = Euclidean distance.

    Parameters
    ----------
    values : array_like, shape (n1, n2)
        Traversability of each cell (finite, ``>= 0``), axis 0 along x1.
    extent : (x1_min, x1_max, x2_min, x2_max)
        Coordinates of the first and last cell centres, metres.
    start, goal : array_like, shape (2,)
        Points in metres inside the extent. The search starts at the start's nearest cell.
    goal_radius : float
        Radius of the goal disc, metres. The search ends when a cell whose centre lies in
        the disc is expanded (if no centre does, the goal's nearest cell).
    heuristic_weight : float
        ``h(x) = heuristic_weight * |x - goal|`` in metres. ``1.0`` is the paper's choice.
    blocked : ndarray of bool, shape (n1, n2), optional
        Cells that may not be entered.

    Returns
    -------
    PlannedPath
        ``objective`` is ``g`` of the reached goal cell.

    Notes
    -----
    A move to any of the 8 neighbours costs ``b`` of the cell entered, whatever its length,
    so ``g`` counts cells, not metres: it is the paper's "sum of b over the path" on a path
    sampled once per cell. The heuristic is in metres. It is consistent (and so A* is
    optimal for ``g``) only if every move costs at least the distance it covers times
    ``heuristic_weight``, i.e. ``b >= heuristic_weight * sqrt(d1**2 + d2**2)`` for the cell
    spacings ``d1, d2``. On a normalised map with ``b`` near 0 in valleys and on the target,
    that fails, the search turns greedy there and the result is not optimal even for its
    own ``g``. This is the paper's configuration and is kept on purpose; compare it with
    :func:`grid_optimum` and :func:`fast_marching` under one metric.

    The search is the textbook one: a binary heap ordered by ``(f, g, insertion order)``
    (deterministic ties), a closed set, and no re-opening of closed cells.
    """
    prob = _prepare(values, extent, start, goal, goal_radius, blocked)
    if not (np.isfinite(heuristic_weight) and heuristic_weight >= 0):
        raise InputError(f"heuristic_weight {heuristic_weight!r}; expected a finite number >= 0")
    t0 = time.perf_counter()
    n1, n2 = prob.values.shape
    b = prob.values.tolist()  # Python floats: the inner loop is scalar work
    free = (~prob.blocked).tolist()
    x1, x2 = prob.axes[0].tolist(), prob.axes[1].tolist()
    gx, gy = float(prob.goal[0]), float(prob.goal[1])
    w = float(heuristic_weight)
    is_goal = np.zeros((n1, n2), dtype=bool)
    is_goal[prob.goal_cells[:, 0], prob.goal_cells[:, 1]] = True
    is_goal = is_goal.tolist()

    g_best = [[math.inf] * n2 for _ in range(n1)]
    parent = {}
    closed = [[False] * n2 for _ in range(n1)]
    si, sj = prob.start_cell
    g_best[si][sj] = 0.0
    counter = 0
    heap = [(w * math.hypot(x1[si] - gx, x2[sj] - gy), 0.0, counter, si, sj)]
    n_expanded = 0
    found = None
    while heap:
        _, g, _, i, j = heapq.heappop(heap)
        if closed[i][j]:
            continue
        closed[i][j] = True
        n_expanded += 1
        if is_goal[i][j]:
            found = (i, j)
            break
        for di, dj in MOVES_8:
            a, c = i + di, j + dj
            if 0 <= a < n1 and 0 <= c < n2 and free[a][c] and not closed[a][c]:
                ng = g + b[a][c]
                if ng < g_best[a][c]:
                    g_best[a][c] = ng
                    parent[(a, c)] = (i, j)
                    counter += 1
                    h = w * math.hypot(x1[a] - gx, x2[c] - gy)
                    heapq.heappush(heap, (ng + h, ng, counter, a, c))
    if found is None:
        raise _unreachable(prob)
    cells = [found]
    while cells[-1] != prob.start_cell:
        cells.append(parent[cells[-1]])
    path = _cells_to_path(prob, cells[::-1])
    seconds = time.perf_counter() - t0
    return PlannedPath(
        "astar_paper",
        path,
        _reached(prob, path[-1]),
        seconds,
        float(g_best[found[0]][found[1]]),
        n_expanded,
        f"goal cell {found} expanded",
    )


def grid_optimum(values, extent, start, goal, goal_radius: float = 0.0, *, blocked=None):
    """Exact minimum of ``∫ b ds`` over 8-connected paths on the grid graph.

    Parameters are those of :func:`astar_paper` (without the heuristic).

    Returns
    -------
    PlannedPath
        ``objective`` is the graph cost of the path: the sum over its moves of
        ``(b_from + b_to) / 2 * move length`` (metres), as
        :class:`skimage.graph.MCP_Geometric` with ``fully_connected=True`` and the grid
        spacing as ``sampling`` computes it. The path ends at the cheapest cell of the
        goal disc.

    Notes
    -----
    This is Dijkstra's algorithm: no heuristic, so it is optimal on the graph. It is the
    trapezoid rule of ``∫ b ds`` along the cell-centre polyline, so it approaches the
    line integral of the bilinear map as the cells shrink.

    The search runs from the goal disc (all its cells sources of cost 0) and stops when
    the start cell is settled; edge costs are symmetric, so this is the start-to-disc
    optimum. ``n_expanded`` counts the cells reached by then. Memory: MCP's arrays, about
    65 bytes a cell (1.0 GB peak at 4000 x 4000, measured).
    """
    prob = _prepare(values, extent, start, goal, goal_radius, blocked)
    t0 = time.perf_counter()
    costs = np.where(prob.blocked, np.inf, prob.values) if prob.blocked.any() else prob.values
    mcp = MCP_Geometric(costs, fully_connected=True, sampling=prob.spacing)
    # Search from the whole goal disc (every goal cell a source of cost 0) to the single
    # start cell: the edge costs are symmetric, so the distance found is the minimum over
    # goal cells of the start-to-goal distance, and the search stops as soon as the start
    # cell is settled. (Passing the goal cells as `ends` instead makes MCP test every end
    # on every step: 39 s at 1500^2 against 1.4 s for the search alone.)
    cumulative, _ = mcp.find_costs(prob.goal_cells, [prob.start_cell], find_all_ends=False)
    if not np.isfinite(cumulative[prob.start_cell]):
        raise _unreachable(prob)
    cells = mcp.traceback(prob.start_cell)[::-1]  # traceback runs from a source to the end
    best = tuple(int(v) for v in cells[-1])
    path = _cells_to_path(prob, cells)
    seconds = time.perf_counter() - t0
    return PlannedPath(
        "grid_optimum",
        path,
        _reached(prob, path[-1]),
        seconds,
        float(cumulative[prob.start_cell]),
        int(np.count_nonzero(np.isfinite(cumulative))),
        f"cheapest goal cell {best}",
    )


#: Floor of ``b`` for fast marching, relative to ``max b`` (see :func:`fast_marching`).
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
        ``b`` is raised to at least ``b_floor * max(b)`` before the speed ``1 / b`` is
        formed. Why: the paper's maps are zero on the target and may be zero elsewhere,
        where the speed would be infinite. The floor raises the true cost of any path of
        length ``L`` by at most ``b_floor * max(b) * L``.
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
    prob = _prepare(values, extent, start, goal, goal_radius, blocked)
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
    vmax = float(prob.values.max())
    floor = b_floor * vmax if vmax > 0 else 1.0  # b = 0 everywhere: any speed-1 field will do
    # C order: scikit-fmm reads a Fortran-ordered array as its transpose (a block mean
    # of terrain.cell_averages is one)
    speed = np.ascontiguousarray(1.0 / np.maximum(prob.values, floor))
    # broadcast (n1, 1) against (1, n2): no meshgrid of the whole map
    phi = (
        np.hypot(prob.axes[0][:, None] - prob.goal[0], prob.axes[1][None, :] - prob.goal[1])
        - prob.goal_radius
    )
    if np.any(prob.blocked):
        phi = np.ma.MaskedArray(phi, mask=np.ascontiguousarray(prob.blocked))
    travel = skfmm.travel_time(phi, speed, dx=list(prob.spacing), order=order)
    del speed
    travel_masked = np.ma.getmaskarray(travel)
    travel = np.ma.filled(np.ma.asarray(travel, dtype=float), np.nan)
    reach = np.isfinite(travel) & ~travel_masked
    del travel_masked
    if not reach[prob.start_cell]:
        raise _unreachable(prob)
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
    t_fill = np.where(np.ma.getdata(phi) < 0, 0.0, t_fill)  # inside the disc: the target, T = 0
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


def free_path_exists(blocked, extent, start, goal, goal_radius: float) -> bool:
    """Whether a free 8-connected path of cells joins the start's cell to a free cell of
    the goal disc (the goal's own cell when the disc holds no centre); one
    connected-component labelling. ``blocked`` is a bool array ``(n1, n2)`` over ``extent``.
    """
    blocked = np.asarray(blocked, dtype=bool)
    axes = grid_axes(blocked.shape, extent)
    spacing = (axes[0][1] - axes[0][0], axes[1][1] - axes[1][0])
    s_cell = tuple(nearest_cell(axes, spacing, start)[0])
    goal = np.asarray(goal, dtype=float)
    g_cells = disc_cells(axes, goal, float(goal_radius))
    if g_cells.shape[0] == 0:
        g_cells = nearest_cell(axes, spacing, goal).astype(np.intp)
    if blocked[s_cell]:
        return False
    if not blocked.any():
        return True
    labels, _ = label(~blocked, structure=np.ones((3, 3), dtype=bool))
    return bool(np.any(labels[g_cells[:, 0], g_cells[:, 1]] == labels[s_cell]))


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

    prob = _prepare(values, extent, start, goal, goal_radius, blocked)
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


def check_reachable(values, extent, start, goal, goal_radius: float = 0.0, *, blocked=None):
    """Raise :class:`InputError` unless a free 8-connected path of cells joins the start's
    cell to a cell of the goal disc (the grid planners' graph); return None.

    One connected-component labelling of the free cells (``scipy.ndimage.label``): about
    a second at 4000 x 4000, a fraction of one search, so a plan can refuse an
    unreachable goal before it learns anything and leave the search (the baseline) to
    run beside the learning.
    """
    prob = _prepare(values, extent, start, goal, goal_radius, blocked)
    if not prob.blocked.any():
        return
    labels, _ = label(~prob.blocked, structure=np.ones((3, 3), dtype=bool))
    own = labels[prob.start_cell]
    if not np.any(labels[prob.goal_cells[:, 0], prob.goal_cells[:, 1]] == own):
        raise _unreachable(prob)


def bottleneck_clearance(blocked, extent, start, goal, goal_radius: float, max_side: int = 1024):
    """The widest passage from the start to the goal disc: the largest ``r`` such that a path
    of cells at least ``r`` from every blocked cell centre joins them (map units).

    ``inf`` when no cell is blocked, 0 when none exists. Computed on the blocked mask
    pooled to at most ``max_side`` cells a side (a coarse cell is blocked if any of its
    cells is), with Euclidean distance transforms and a bisection over the distances, each
    step one connected-component labelling; the result is lowered by half a pooled cell's
    diagonal, so it never overstates the clearance by more than the pooling.

    Parameters
    ----------
    blocked : ndarray of bool, shape (n1, n2)
    extent : (x1_min, x1_max, x2_min, x2_max)
    start, goal : array_like, shape (2,)
    goal_radius : float
    max_side : int

    Returns
    -------
    float
    """
    blocked = np.asarray(blocked, dtype=bool)
    if not blocked.any():
        return math.inf
    n1, n2 = blocked.shape
    axes = grid_axes(blocked.shape, extent)
    d = (float(axes[0][1] - axes[0][0]), float(axes[1][1] - axes[1][0]))
    k = max(1, math.ceil(max(n1, n2) / int(max_side)))
    m1, m2 = -(-n1 // k), -(-n2 // k)
    padded = np.zeros((m1 * k, m2 * k), dtype=bool)
    padded[:n1, :n2] = blocked
    coarse = padded.reshape(m1, k, m2, k).any(axis=(1, 3))
    h = (k * d[0], k * d[1])
    c_axes = (
        axes[0][0] + d[0] * (0.5 * (k - 1) + k * np.arange(m1)),
        axes[1][0] + d[1] * (0.5 * (k - 1) + k * np.arange(m2)),
    )
    clearance = distance_transform_edt(~coarse, sampling=h)
    if k > 1:
        clearance = np.maximum(clearance - 0.5 * math.hypot(*h), 0.0)
    s_cell = tuple(nearest_cell(c_axes, h, start)[0])
    g_cells = disc_cells(c_axes, np.asarray(goal, dtype=float), float(goal_radius))
    if g_cells.shape[0] == 0:
        g_cells = nearest_cell(c_axes, h, goal)
    structure = np.ones((3, 3), dtype=bool)

    def joined(r: float) -> bool:
        labels, _ = label(clearance >= r, structure=structure)
        own = labels[s_cell]
        return bool(own) and bool(np.any(labels[g_cells[:, 0], g_cells[:, 1]] == own))

    levels = np.unique(clearance[clearance > 0])
    if levels.size == 0 or not joined(float(levels[0])):
        return 0.0
    lo, hi = 0, levels.size - 1  # joined(levels[lo]) holds
    while lo < hi:
        mid = (lo + hi + 1) // 2
        if joined(float(levels[mid])):
            lo = mid
        else:
            hi = mid - 1
    return float(levels[lo])
