"""Tests of the baseline planners (pfnav.baselines.grid_planners, .fast_marching) against analytic optima and references."""

import math

import numpy as np
import pytest
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import dijkstra

from pfnav.baselines.fast_marching import fast_marching
from pfnav.baselines.grid_planners import (
    MOVES_8,
    PlannedPath,
    astar_paper,
    grid_optimum,
)
from pfnav.baselines.path_metrics import line_integral, score_path
from pfnav.errors import InputError
from pfnav.world.terrain import GaussianHills, GridTraversability, grid_axes, sample_on_grid

PLANNERS = (astar_paper, grid_optimum, fast_marching)


def ones(x):
    return np.ones(np.atleast_2d(x).shape[0])


# --- slow reference: Dijkstra on the explicit cell graph (scipy.sparse.csgraph) -------


def reference_graph_cost(values, spacing, start, goals, kind):
    """Minimum path cost from cell ``start`` to any cell of ``goals`` on the 8-connected grid.

    ``kind="entered"``: an edge costs b of the cell entered (the paper's A* g).
    ``kind="geometric"``: (b_from + b_to) / 2 times the move's length in metres.
    """
    n1, n2 = values.shape
    rows, cols, w = [], [], []
    for i in range(n1):
        for j in range(n2):
            for di, dj in MOVES_8:
                a, c = i + di, j + dj
                if 0 <= a < n1 and 0 <= c < n2:
                    if kind == "entered":
                        cost = values[a, c]
                    else:
                        step = math.hypot(di * spacing[0], dj * spacing[1])
                        cost = 0.5 * (values[i, j] + values[a, c]) * step
                    rows.append(i * n2 + j)
                    cols.append(a * n2 + c)
                    w.append(cost)
    graph = coo_matrix((w, (rows, cols)), shape=(n1 * n2, n1 * n2)).tocsr()
    dist = dijkstra(graph, indices=start[0] * n2 + start[1])
    return min(dist[a * n2 + c] for a, c in goals)


# --- a known optimum: a cheap corridor around a costly block --------------------------
# 9 x 9 cells of 0.5 m over [0, 4]^2; b = 1 except a block of b = 50 over cells
# i = 0..6, j = 3..5 (x1 <= 3, 1.5 <= x2 <= 2.5), open only at i = 7, 8. From (1, 0.5)
# to (1, 3.5) every path must pass a cell with i >= 7 in rows j = 3, 4, 5:
#   fewest cells entered: 5 (to (7, 3)) + 2 (to (7, 5)) + 5 (back to (2, 7)) = 12;
#   shortest geometric length: octile(5, 2) + 2 + octile(5, 2) = 8 + 4 sqrt 2 cells.
CORRIDOR_EXTENT = (0.0, 4.0, 0.0, 4.0)
CORRIDOR_START, CORRIDOR_GOAL = (1.0, 0.5), (1.0, 3.5)


def corridor_map():
    values = np.ones((9, 9))
    values[:7, 3:6] = 50.0
    return values


def crosses_block_row(path):
    """True if the polyline visits the block's rows only through the opening x1 >= 3.5."""
    in_rows = (path[:, 1] >= 1.5) & (path[:, 1] <= 2.5)
    return bool(np.all(path[in_rows, 0] >= 3.5 - 1e-9)) and in_rows.any()


def test_astar_paper_finds_the_corridor_optimum():
    # b >= 1 per cell entered while h drops by at most sqrt(2) * 0.5 m per move: the
    # paper's heuristic is consistent here, so A* must be optimal for its g.
    r = astar_paper(corridor_map(), CORRIDOR_EXTENT, CORRIDOR_START, CORRIDOR_GOAL)
    assert isinstance(r, PlannedPath) and r.reached
    assert r.objective == pytest.approx(12.0)
    assert r.path.shape == (13, 2)  # 12 cells entered after the start cell
    assert crosses_block_row(r.path)
    np.testing.assert_array_equal(r.path[0], CORRIDOR_START)
    np.testing.assert_array_equal(r.path[-1], CORRIDOR_GOAL)


def test_grid_optimum_finds_the_corridor_optimum():
    r = grid_optimum(corridor_map(), CORRIDOR_EXTENT, CORRIDOR_START, CORRIDOR_GOAL)
    expected = 0.5 * (8 + 4 * math.sqrt(2))  # b = 1 along the whole path, cells of 0.5 m
    assert r.reached and r.objective == pytest.approx(expected, rel=1e-12)
    assert crosses_block_row(r.path)
    # on b = 1 the path's line integral is its length
    grid = GridTraversability(corridor_map(), CORRIDOR_EXTENT)
    assert score_path(r.path, grid).length == pytest.approx(expected, rel=1e-12)


def test_fast_marching_finds_the_corridor_optimum():
    # Finer grid (81 x 81, 0.05 m), b = 1, the block as blocked cells (x1 <= 3,
    # 1.5 <= x2 <= 2.5): the continuous optimum is the taut string around the block's
    # corners. The wall's surface lies between the last blocked centre (x1 = 3.0) and the
    # first free one (3.05), so the analytic length is bracketed by these two walls.
    n = 81
    x1, x2 = np.meshgrid(*grid_axes((n, n), CORRIDOR_EXTENT), indexing="ij")
    blocked = (x1 <= 3.0 + 1e-9) & (x2 >= 1.5 - 1e-9) & (x2 <= 2.5 + 1e-9)
    radius = 0.25

    def taut(wall, margin):
        leg = math.hypot(wall - 1.0, 1.0 + margin)
        return 2 * leg + 1.0 + 2 * margin - radius

    lo, hi = taut(3.0, 0.0), taut(3.05, 0.05)
    r = fast_marching(
        np.ones((n, n)), CORRIDOR_EXTENT, CORRIDOR_START, CORRIDOR_GOAL, radius, blocked=blocked
    )
    assert r.reached, r.message
    length = score_path(r.path, ones).length
    assert lo - 0.02 <= length <= hi + 0.02
    assert lo - 0.02 <= r.objective <= hi + 0.02
    # it goes round through the opening: no vertex deeper than half a cell in the block
    deep = (r.path[:, 0] < 3.0 - 0.025) & (r.path[:, 1] > 1.525) & (r.path[:, 1] < 2.475)
    assert not deep.any()
    assert np.linalg.norm(r.path[-1] - CORRIDOR_GOAL) == pytest.approx(radius, abs=1e-9)


# --- A* against the slow reference ------------------------------------------------------


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_admissible_astar_and_grid_optimum_match_reference_dijkstra(seed):
    rng = np.random.default_rng(seed)
    values = 1.0 + 4.0 * rng.random((12, 10))  # b >= 1: h (metres, 0.1 m cells) consistent
    extent = (0.0, 1.1, 0.0, 0.9)
    axes = grid_axes(values.shape, extent)
    start, goal = (0.0, 0.9), (1.0, 0.1)
    si = (0, 9)
    gi = [(10, 1)]
    r = astar_paper(values, extent, start, goal)
    assert r.objective == pytest.approx(
        reference_graph_cost(values, (0.1, 0.1), si, gi, "entered"), rel=1e-12
    )
    # the returned path's own g matches its objective
    cells = [
        (int(np.argmin(abs(axes[0] - p[0]))), int(np.argmin(abs(axes[1] - p[1])))) for p in r.path
    ]
    assert sum(values[c] for c in cells[1:]) == pytest.approx(r.objective)
    m = grid_optimum(values, extent, start, goal)
    assert m.objective == pytest.approx(
        reference_graph_cost(values, (0.1, 0.1), si, gi, "geometric"), rel=1e-12
    )


def test_paper_heuristic_is_not_admissible_on_a_low_b_map():
    # b = 0.02 per cell with a b = 0.5 ridge between start and goal, cells of 1 m: each
    # move lowers h by ~1 m but costs at most 0.5, so A* with the paper's h runs straight
    # through the ridge while the optimum of its own g (h = 0, Dijkstra) walks around it.
    values = np.full((21, 21), 0.02)
    values[3:18, 10] = 0.5
    extent = (0.0, 20.0, 0.0, 20.0)
    paper = astar_paper(values, extent, (10.0, 2.0), (10.0, 18.0))
    dijkstra_g = astar_paper(values, extent, (10.0, 2.0), (10.0, 18.0), heuristic_weight=0.0)
    reference = reference_graph_cost(values, (1.0, 1.0), (10, 2), [(10, 18)], "entered")
    assert dijkstra_g.objective == pytest.approx(reference, rel=1e-12)
    assert paper.objective > 1.5 * reference
    assert paper.n_expanded < dijkstra_g.n_expanded


# --- straight lines and the continuous optimum ------------------------------------------


def test_constant_map_paths_are_straight_with_cost_b_times_length():
    values = np.full((41, 41), 0.3)
    extent = (0.0, 4.0, 0.0, 4.0)
    b = GridTraversability(values, extent)
    start, goal, radius = (0.2, 0.2), (3.8, 3.8), 0.3
    straight = math.dist(start, goal) - radius
    # the diagonal is a grid line: both grid planners walk it exactly
    for planner in (astar_paper, grid_optimum):
        r = planner(values, extent, start, goal, radius)
        dist_to_end = math.dist(start, r.path[-1])
        assert score_path(r.path, b).cost == pytest.approx(0.3 * dist_to_end, rel=1e-9)
        assert score_path(r.path, b).length == pytest.approx(dist_to_end, rel=1e-12)
    r = fast_marching(values, extent, start, goal, radius)
    s = score_path(r.path, b)
    assert s.cost == pytest.approx(0.3 * straight, rel=2e-3)
    assert r.objective == pytest.approx(0.3 * straight, rel=1e-2)
    # every vertex on the line x2 = x1
    assert np.max(np.abs(r.path[:, 0] - r.path[:, 1])) < 1e-6


SMOOTH_EXTENT = (0.0, 5.0, 0.0, 5.0)


def smooth_map(n: int) -> np.ndarray:
    """Three Gaussian hills and a pit over :data:`SMOOTH_EXTENT` on ``n x n`` cells."""
    hills = GaussianHills(
        centres=((2.5, 2.5), (1.0, 3.5), (3.8, 1.2)),
        heights=(1.0, 0.7, -0.5),
        widths=(0.8, 0.6, 0.7),
        extent=SMOOTH_EXTENT,
    )
    return sample_on_grid(hills, SMOOTH_EXTENT, (n, n))


def test_fast_marching_is_no_worse_than_grid_optimum_on_a_smooth_map():
    extent = SMOOTH_EXTENT
    values = smooth_map(51)
    b = GridTraversability(values, extent)
    for start in ((4.5, 4.5), (0.5, 4.8)):
        fmm = fast_marching(values, extent, start, (0.7, 0.5), 0.3)
        grid = grid_optimum(values, extent, start, (0.7, 0.5), 0.3)
        astar = astar_paper(values, extent, start, (0.7, 0.5), 0.3)
        assert fmm.reached and grid.reached and astar.reached
        c_fmm, c_grid, c_astar = (score_path(r.path, b).cost for r in (fmm, grid, astar))
        assert c_fmm <= c_grid + 1e-3
        assert c_grid <= c_astar + 1e-9
        # the back-trace follows the field: its cost is the travel time it started from
        assert c_fmm == pytest.approx(fmm.objective, rel=2e-2)


def test_fast_marching_floors_zero_b():
    # b = 0 on a disc around the goal would make the speed infinite
    values = np.full((31, 31), 0.5)
    values[:8, :8] = 0.0
    extent = (0.0, 3.0, 0.0, 3.0)
    r = fast_marching(values, extent, (2.5, 2.5), (0.3, 0.3), 0.2)
    assert r.reached
    assert np.isfinite(r.objective) and r.objective > 0
    line = line_integral(r.path, GridTraversability(values, extent))
    assert line <= r.objective + 1e-2


def test_result_is_frozen():
    r = grid_optimum(corridor_map(), CORRIDOR_EXTENT, CORRIDOR_START, CORRIDOR_GOAL)
    with pytest.raises(AttributeError):
        r.reached = False
    with pytest.raises(ValueError):
        r.path[0, 0] = 9.0


# --- bad input --------------------------------------------------------------------------


@pytest.mark.parametrize("planner", PLANNERS)
@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"start": (5.0, 1.0)}, r"start \(5, 1\) lies outside the terrain's extent"),
        ({"goal": (1.0, -0.1)}, r"goal \(1, -0.1\) lies outside"),
        ({"start": (np.nan, 1.0)}, "start .* expected two finite numbers"),
        ({"start": (1.0, 3.4)}, "inside the goal disc"),
        ({"goal_radius": -1.0}, "goal_radius"),
    ],
)
def test_bad_points_raise(planner, kwargs, match):
    args = {"start": CORRIDOR_START, "goal": CORRIDOR_GOAL, "goal_radius": 0.5}
    args.update(kwargs)
    with pytest.raises(InputError, match=match):
        planner(corridor_map(), CORRIDOR_EXTENT, **args)


@pytest.mark.parametrize("planner", PLANNERS)
def test_bad_values_raise(planner):
    for bad, match in (
        (np.nan, r"non-finite value .*nan.* at index \(4, 4\)"),
        (np.inf, r"non-finite value .*inf.* at index \(4, 4\)"),
        (-0.5, r"negative value -0.5 at index \(4, 4\)"),
    ):
        values = corridor_map()
        values[4, 4] = bad
        with pytest.raises(InputError, match=match):
            planner(values, CORRIDOR_EXTENT, CORRIDOR_START, CORRIDOR_GOAL, 0.5)
    with pytest.raises(InputError, match=r"shape \(9,\)"):
        planner(np.ones(9), CORRIDOR_EXTENT, CORRIDOR_START, CORRIDOR_GOAL, 0.5)
    with pytest.raises(InputError, match="blocked mask"):
        planner(
            corridor_map(),
            CORRIDOR_EXTENT,
            CORRIDOR_START,
            CORRIDOR_GOAL,
            0.5,
            blocked=np.zeros((9, 9)),
        )


@pytest.mark.parametrize("planner", PLANNERS)
def test_walled_off_goal_raises(planner):
    blocked = np.zeros((9, 9), dtype=bool)
    blocked[:, 4] = True  # a full wall across x2 = 2
    with pytest.raises(InputError, match="cannot be reached"):
        planner(
            corridor_map(), CORRIDOR_EXTENT, CORRIDOR_START, CORRIDOR_GOAL, 0.5, blocked=blocked
        )


def test_planner_specific_bad_input():
    args = (corridor_map(), CORRIDOR_EXTENT, CORRIDOR_START, CORRIDOR_GOAL)
    with pytest.raises(InputError, match="heuristic_weight -1"):
        astar_paper(*args, heuristic_weight=-1.0)
    with pytest.raises(InputError, match="at least the cell spacing 0.5"):
        fast_marching(*args, 0.2)
    with pytest.raises(InputError, match="b_floor"):
        fast_marching(*args, 0.5, b_floor=0.0)


# --- the experiment's planning grid ------------------------------------------------------


def test_planning_grid_of_the_astar_experiment():
    from pfnav.experiments.astar import planning_grid
    from pfnav.workflow.scenario import Scenario, load_config

    sc = Scenario.from_config(load_config(experiment="astar"), "astar")
    values = planning_grid(sc, 0.5)  # domain [-0.5, 5.5]^2: 13 x 13 centres
    assert values.shape == (13, 13)
    np.testing.assert_allclose(values[0, 0], sc.traversability(np.array([[-0.5, -0.5]]))[0])
    assert values[2, 2] == 0.0  # (0.5, 0.5) lies in the target, where b2 is zero
    # axis 0 along x1: values[4, 2] is b(1.5, 0.5), values[2, 4] is b(0.5, 1.5)
    b_pts = sc.traversability(np.array([[1.5, 0.5], [0.5, 1.5]]))
    np.testing.assert_allclose([values[4, 2], values[2, 4]], b_pts)
    assert abs(b_pts[0] - b_pts[1]) > 0.05
    with pytest.raises(InputError, match="does not divide the domain side 6"):
        planning_grid(sc, 0.7)


# --- the fast paths against the previous implementation (the oracle) -------------------
# `reference_grid_optimum` and `reference_fast_marching` are the implementations before
# the speed-up (forward MCP search with every goal cell an `end`, full meshgrids, a
# numpy-array RK4 back-trace). They are slow on large maps, and exact on small ones.


def reference_goal_cells(values, extent, goal, radius, blocked):
    axes = grid_axes(values.shape, extent)
    g1, g2 = np.meshgrid(axes[0], axes[1], indexing="ij")
    in_disc = np.hypot(g1 - goal[0], g2 - goal[1]) <= radius
    return axes, np.argwhere(in_disc & ~blocked)


def nearest_cell(p, axes):
    return (int(np.argmin(np.abs(axes[0] - p[0]))), int(np.argmin(np.abs(axes[1] - p[1]))))


def reference_grid_optimum(values, extent, start, goal, radius, blocked):
    from skimage.graph import MCP_Geometric

    axes, goal_cells = reference_goal_cells(values, extent, goal, radius, blocked)
    spacing = (axes[0][1] - axes[0][0], axes[1][1] - axes[1][0])
    mcp = MCP_Geometric(np.where(blocked, np.inf, values), fully_connected=True, sampling=spacing)
    ends = [tuple(int(v) for v in c) for c in goal_cells]
    cumulative, _ = mcp.find_costs([nearest_cell(start, axes)], ends, find_all_ends=False)
    at_goal = cumulative[goal_cells[:, 0], goal_cells[:, 1]]
    best = tuple(int(v) for v in goal_cells[int(np.argmin(at_goal))])
    return float(cumulative[best]), np.array(mcp.traceback(best))


def reference_fast_marching(values, extent, start, goal, radius, blocked):
    import skfmm
    from scipy.ndimage import distance_transform_edt

    axes = grid_axes(values.shape, extent)
    spacing = (axes[0][1] - axes[0][0], axes[1][1] - axes[1][0])
    speed = 1.0 / np.maximum(values, 1e-3 * values.max())
    g1, g2 = np.meshgrid(axes[0], axes[1], indexing="ij")
    phi = np.ma.MaskedArray(np.hypot(g1 - goal[0], g2 - goal[1]) - radius, mask=blocked)
    travel = skfmm.travel_time(phi, speed, dx=list(spacing), order=2)
    masked = np.ma.getmaskarray(travel)
    travel = np.ma.filled(np.ma.asarray(travel, dtype=float), np.nan)
    reach = np.isfinite(travel) & ~masked
    _, nearest = distance_transform_edt(~reach, sampling=spacing, return_indices=True)
    t_fill = np.where(phi.data < 0, 0.0, travel[nearest[0], nearest[1]])
    grad1, grad2 = np.gradient(t_fill, *spacing)
    fields = (-grad1, -grad2)

    def bilinear(f, x):
        idx = []
        for k in range(2):
            u = min(max((x[k] - axes[k][0]) / spacing[k], 0.0), axes[k].size - 1.0)
            i = min(int(u), axes[k].size - 2)
            idx.append((i, u - i))
        (i, s), (j, t) = idx
        return (
            (1 - s) * (1 - t) * f[i, j]
            + s * (1 - t) * f[i + 1, j]
            + (1 - s) * t * f[i, j + 1]
            + s * t * f[i + 1, j + 1]
        )

    def direction(x):
        d = np.array([bilinear(f, x) for f in fields])
        norm = math.hypot(d[0], d[1])
        return d / norm if norm > 1e-12 else np.zeros(2)

    h = 0.25 * min(spacing)
    lo = np.array([axes[0][0], axes[1][0]])
    hi = np.array([axes[0][-1], axes[1][-1]])
    x = np.array(start, dtype=float)
    points = [x.copy()]
    for _ in range(100_000):
        k1 = direction(x)
        k2 = direction(x + 0.5 * h * k1)
        k3 = direction(x + 0.5 * h * k2)
        k4 = direction(x + h * k3)
        dx = h * (k1 + 2 * k2 + 2 * k3 + k4) / 6
        if np.linalg.norm(dx) < 1e-6 * h:
            break
        x_new = np.clip(x + dx, lo, hi)
        if np.linalg.norm(x_new - goal) <= radius:
            d, f = x_new - x, x - goal
            a, bq, c = d @ d, 2 * f @ d, f @ f - radius**2
            s = (-bq - math.sqrt(max(bq * bq - 4 * a * c, 0.0))) / (2 * a)
            points.append(x + min(max(s, 0.0), 1.0) * d)
            break
        points.append(x_new)
        x = x_new
    return bilinear(t_fill, np.asarray(start, dtype=float)), np.array(points)


def random_map_with_walls(seed, n=40, rough=True):
    """A random map on [0, 4]^2 with a few blocked rectangles, a goal disc of ~50 cells.

    ``rough``: i.i.d. cell values (a unique grid optimum); else random Gaussian hills (a
    smooth travel time that fast marching can descend).
    """
    rng = np.random.default_rng(seed)
    extent = (0.0, 4.0, 0.0, 4.0)
    if rough:
        values = 0.05 + rng.random((n, n)) ** 2
    else:
        hills = GaussianHills(
            centres=rng.uniform(0.5, 3.5, size=(4, 2)),
            heights=rng.uniform(0.3, 1.0, size=4),
            widths=rng.uniform(0.4, 0.9, size=4),
            extent=extent,
        )
        values = 0.1 + sample_on_grid(hills, extent, (n, n))
    blocked = np.zeros((n, n), dtype=bool)
    for _ in range(3):
        i, j = rng.integers(5, n - 12, size=2)
        blocked[i : i + rng.integers(2, 10), j : j + rng.integers(2, 10)] = True
    start, goal = (3.7, 3.6), (0.5, 0.6)
    blocked[nearest_cell(start, grid_axes((n, n), extent))] = False
    return values, extent, start, goal, blocked


@pytest.mark.parametrize("seed", [0, 1, 2, 3])
def test_grid_optimum_matches_previous_implementation_and_dijkstra(seed):
    values, extent, start, goal, blocked = random_map_with_walls(seed)
    radius = 0.4
    fast = grid_optimum(values, extent, start, goal, radius, blocked=blocked)
    ref_cost, ref_cells = reference_grid_optimum(values, extent, start, goal, radius, blocked)
    assert fast.objective == pytest.approx(ref_cost, rel=1e-12)
    # random costs: the optimal path is unique, so the cells agree too
    axes = grid_axes(values.shape, extent)
    fast_cells = np.array([nearest_cell(p, axes) for p in fast.path[1:]])  # path[0]: the start
    np.testing.assert_array_equal(fast_cells, ref_cells)
    # and the brute-force Dijkstra (blocked cells as very expensive: none is on the path)
    spacing = (axes[0][1] - axes[0][0], axes[1][1] - axes[1][0])
    _, goals = reference_goal_cells(values, extent, goal, radius, blocked)
    walled = np.where(blocked, 1e6, values)
    dijkstra_cost = reference_graph_cost(
        walled, spacing, nearest_cell(start, axes), [tuple(c) for c in goals], "geometric"
    )
    assert fast.objective == pytest.approx(dijkstra_cost, rel=1e-12)
    assert not blocked[fast_cells[:, 0], fast_cells[:, 1]].any()


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_fast_marching_matches_previous_implementation(seed):
    values, extent, start, goal, blocked = random_map_with_walls(seed, rough=False)
    radius = 0.4
    fast = fast_marching(values, extent, start, goal, radius, blocked=blocked)
    ref_objective, ref_path = reference_fast_marching(values, extent, start, goal, radius, blocked)
    assert fast.reached
    assert fast.objective == pytest.approx(ref_objective, rel=1e-12)
    assert fast.path.shape == ref_path.shape
    np.testing.assert_allclose(fast.path, ref_path, rtol=0, atol=1e-12)


def test_fast_marching_without_walls_matches_previous_implementation():
    # every cell reached: the fast path skips the nearest-cell fill
    values, extent, start, goal, _ = random_map_with_walls(5, rough=False)
    no_walls = np.zeros(values.shape, dtype=bool)
    fast = fast_marching(values, extent, start, goal, 0.4)
    ref_objective, ref_path = reference_fast_marching(values, extent, start, goal, 0.4, no_walls)
    assert fast.objective == pytest.approx(ref_objective, rel=1e-12)
    np.testing.assert_allclose(fast.path, ref_path, rtol=0, atol=1e-12)


def test_goal_cells_visit_only_the_disc_box():
    from pfnav.baselines.grid_planners import disc_cells

    axes = grid_axes((50, 30), (0.0, 5.0, -1.0, 2.0))
    for centre, radius in (((2.0, 0.5), 0.7), ((0.0, -1.0), 0.35), ((5.0, 2.0), 3.0)):
        g1, g2 = np.meshgrid(*axes, indexing="ij")
        expected = np.argwhere(np.hypot(g1 - centre[0], g2 - centre[1]) <= radius)
        np.testing.assert_array_equal(disc_cells(axes, centre, radius), expected)
    assert disc_cells(axes, (2.02, 0.53), 0.001).shape == (0, 2)


# -- reachability and passages (pfnav plan --rbf auto) -----------------------------------------
def _wall_with_gap(n=301, lo=3.0, hi=4.0):
    a = np.linspace(0, 6, n)
    x1, x2 = np.meshgrid(a, a, indexing="ij")
    return (np.abs(x1 - 3) < 0.3) & ((x2 < lo) | (x2 > hi))


def test_check_reachable_agrees_with_the_search():
    from pfnav.baselines.grid_planners import check_reachable

    ext, values = (0, 6, 0, 6), np.ones((301, 301))
    check_reachable(values, ext, (1, 1), (5, 1), 0.5, blocked=_wall_with_gap())
    check_reachable(values, ext, (1, 1), (5, 1), 0.5)  # nothing blocked
    full = _wall_with_gap(lo=7, hi=8)
    with pytest.raises(InputError, match="cannot be reached from start"):
        check_reachable(values, ext, (1, 1), (5, 1), 0.5, blocked=full)
    with pytest.raises(InputError, match="cannot be reached from start"):
        grid_optimum(values, ext, (1, 1), (5, 1), 0.5, blocked=full)


def test_bottleneck_clearance_is_half_the_gap():
    from pfnav.baselines.grid_planners import bottleneck_clearance

    ext, cell = (0, 6, 0, 6), 0.02
    gap = _wall_with_gap()  # the gap is x2 in [3, 4]: clearance 0.5 at its middle
    r = bottleneck_clearance(gap, ext, (1, 1), (5, 1), 0.5)
    assert 0.5 - cell <= r <= 0.5 + cell
    # pooled to 50 cells a side: never more, at most a pooled cell's diagonal less
    r50 = bottleneck_clearance(gap, ext, (1, 1), (5, 1), 0.5, max_side=50)
    assert r - 2 * math.hypot(0.12, 0.12) <= r50 <= r
    wide = _wall_with_gap(lo=1.0, hi=4.0)
    assert bottleneck_clearance(wide, ext, (1, 1), (5, 1), 0.5) > 1.4
    assert bottleneck_clearance(np.zeros((9, 9), bool), ext, (1, 1), (5, 1), 0.5) == math.inf
    assert bottleneck_clearance(_wall_with_gap(lo=7, hi=8), ext, (1, 1), (5, 1), 0.5) == 0.0


# --- fast marching on a pooled grid (the default baseline of `pfnav plan`) ---------------


def test_fast_marching_reads_a_fortran_ordered_map_as_itself():
    """scikit-fmm read a Fortran-ordered array as its transpose (a block mean of
    terrain.cell_averages is one): the path then followed the mirrored map."""
    extent = (0.0, 5.0, 0.0, 5.0)
    hills = GaussianHills(((1.5, 3.5),), (1.0,), (0.7,), extent)
    values = 0.05 + sample_on_grid(hills, extent, (61, 61))
    c = fast_marching(values, extent, (0.5, 0.5), (4.5, 4.5), 0.3)
    f = fast_marching(np.asfortranarray(values), extent, (0.5, 0.5), (4.5, 4.5), 0.3)
    np.testing.assert_allclose(f.path, c.path)
    assert f.objective == pytest.approx(c.objective, rel=1e-12)


def test_pooled_fast_marching_on_uniform_b_is_the_straight_line():
    from pfnav.baselines.fast_marching import pooled_fast_marching

    extent, start, goal, r = (0.0, 10.0, 0.0, 10.0), (1.0, 2.0), (8.0, 9.0), 0.5
    values = np.full((401, 401), 0.3)
    cost = 0.3 * (math.hypot(7, 7) - r)
    for side, text in ((101, "101 x 101 cells (pooled 4 x 4)"), (401, "the map's 401 x 401")):
        p = pooled_fast_marching(values, extent, start, goal, r, max_side=side)
        assert p.planner == "fast_marching" and p.reached and text in p.message
        assert line_integral(p.path, GridTraversability(values, extent)) == pytest.approx(
            cost, rel=1e-3
        )
        assert p.objective == pytest.approx(cost, rel=2e-2)


def test_pooled_fast_marching_goes_through_a_gap_the_pooling_would_close():
    """A wall along x1 = 5 (cells of 0.025) with a gap of 4 free cells at x2 in [6.95, 7.05]:
    pooled 8 x 8 every pooled cell across the gap holds a wall cell, so the pooling is
    halved until the gap stays open; the path is the two straight segments through it."""
    from pfnav.baselines.fast_marching import pooled_fast_marching

    n, extent = 401, (0.0, 10.0, 0.0, 10.0)
    x1, x2 = np.meshgrid(*grid_axes((n, n), extent), indexing="ij")
    wall = (np.abs(x1 - 5) < 0.1) & (np.abs(x2 - 7) > 0.06)
    values = np.full((n, n), 0.5)
    start, goal, r = (2.0, 3.0), (8.0, 3.0), 0.5
    p = pooled_fast_marching(values, extent, start, goal, r, blocked=wall, max_side=51)
    assert p.reached and "pooled 8 x 8" not in p.message
    cost = line_integral(p.path, GridTraversability(values, extent))
    ideal = 0.5 * (math.hypot(3, 4) + math.hypot(3, 4) - r)
    assert ideal <= cost * (1 + 1e-3) and cost <= 1.02 * ideal
    at_wall = p.path[np.argmin(np.abs(p.path[:, 0] - 5))]
    assert abs(at_wall[1] - 7) < 0.1
    grid = grid_optimum(values, extent, start, goal, r, blocked=wall)
    assert cost <= line_integral(grid.path, GridTraversability(values, extent)) + 1e-3


def test_pooled_fast_marching_agrees_with_the_grid_optimum_on_a_smooth_map():
    """Within discretisation error: the continuous optimum is below the 8-connected grid
    optimum (its paths take 8 directions) by less than the octile excess 1/cos(22.5°) - 1,
    and pooling 4 x 4 changes it by well under 1 %."""
    from pfnav.baselines.fast_marching import pooled_fast_marching

    extent = SMOOTH_EXTENT
    values = 0.05 + np.maximum(smooth_map(201), 0.0)
    b = GridTraversability(values, extent)
    for start in ((4.5, 4.5), (0.5, 4.8)):
        full = pooled_fast_marching(values, extent, start, (0.7, 0.5), 0.3)
        pooled = pooled_fast_marching(values, extent, start, (0.7, 0.5), 0.3, max_side=51)
        grid = grid_optimum(values, extent, start, (0.7, 0.5), 0.3)
        c_full, c_pooled, c_grid = (line_integral(p.path, b) for p in (full, pooled, grid))
        assert "pooled 4 x 4" in pooled.message
        assert c_pooled == pytest.approx(c_full, rel=1e-2)
        assert c_full <= c_grid + 1e-3
        assert c_grid <= c_full / math.cos(math.pi / 8)


def test_pooled_fast_marching_samples_finer_for_a_goal_smaller_than_a_cell():
    from pfnav.baselines.fast_marching import fast_marching_shape, pooled_fast_marching

    extent, values = (0.0, 10.0, 0.0, 10.0), np.full((11, 11), 0.4)  # cells of 1
    p = pooled_fast_marching(values, extent, (1.0, 1.0), (8.0, 5.0), 0.25)
    assert "41 x 41 cells (the map sampled finer" in p.message and p.reached
    cost = line_integral(p.path, GridTraversability(values, extent))
    assert cost == pytest.approx(0.4 * (math.hypot(7, 4) - 0.25), rel=5e-3)  # cells of 0.25
    assert fast_marching_shape((11, 11), extent, 0.25, 100) == (41, 41)
    with pytest.raises(InputError, match="expected at least 1 \\(a spacing of 11 cells a side"):
        fast_marching_shape((11, 11), extent, 0.25, 10)
    assert fast_marching_shape((11, 11), extent, 2.0, 10) == (11, 11)
    with pytest.raises(InputError, match="goal radius 0.001 for fast marching on a map 10 x 10"):
        fast_marching_shape((11, 11), extent, 0.001, 1000)
    with pytest.raises(InputError, match="max_side 1; expected an integer >= 2"):
        pooled_fast_marching(values, extent, (1.0, 1.0), (8.0, 5.0), 1.0, max_side=1)
