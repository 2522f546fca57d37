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
``fast_marching`` (:mod:`pfnav.baselines.fast_marching`)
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
class GridProblem:
    """Checked inputs shared by the planners (:func:`grid_problem`), fast marching's too."""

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


def grid_problem(values, extent, start, goal, goal_radius, blocked) -> GridProblem:
    """The checked inputs of a planner on a grid (every planner of this module and of
    :mod:`pfnav.baselines.fast_marching`); :class:`InputError` on a bad map, point or mask.

    Parameters are those of :func:`astar_paper`; ``blocked`` may be None (nothing blocked).
    """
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
    return GridProblem(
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


def _cells_to_path(prob: GridProblem, cells) -> np.ndarray:
    """Polyline in metres: the exact start point, then the cell centres of ``cells``."""
    cells = np.asarray(cells, dtype=int)
    centres = np.column_stack([prob.axes[0][cells[:, 0]], prob.axes[1][cells[:, 1]]])
    if np.allclose(centres[0], prob.start):
        return centres if len(centres) >= 2 else np.vstack([prob.start, centres])
    return np.vstack([prob.start, centres])


def _reached(prob: GridProblem, point: np.ndarray) -> bool:
    tol = prob.goal_tolerance + 1e-9 * max(prob.spacing)
    return bool(np.linalg.norm(point - prob.goal) <= prob.goal_radius + tol)


def unreachable_error(prob: GridProblem) -> InputError:
    """The error of a goal disc that blocked cells separate from the start."""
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
    prob = grid_problem(values, extent, start, goal, goal_radius, blocked)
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
        raise unreachable_error(prob)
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
    prob = grid_problem(values, extent, start, goal, goal_radius, blocked)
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
        raise unreachable_error(prob)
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


def check_reachable(values, extent, start, goal, goal_radius: float = 0.0, *, blocked=None):
    """Raise :class:`InputError` unless a free 8-connected path of cells joins the start's
    cell to a cell of the goal disc (the grid planners' graph); return None.

    One connected-component labelling of the free cells (``scipy.ndimage.label``): about
    a second at 4000 x 4000, a fraction of one search, so a plan can refuse an
    unreachable goal before it learns anything and leave the search (the baseline) to
    run beside the learning.
    """
    prob = grid_problem(values, extent, start, goal, goal_radius, blocked)
    if not prob.blocked.any():
        return
    labels, _ = label(~prob.blocked, structure=np.ones((3, 3), dtype=bool))
    own = labels[prob.start_cell]
    if not np.any(labels[prob.goal_cells[:, 0], prob.goal_cells[:, 1]] == own):
        raise unreachable_error(prob)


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
