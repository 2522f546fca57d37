"""Terrain input (pfnav.maps.grids) and the terrain planners (pfnav.planning, pfnav.baselines.authors_variant, pfnav.experiments.terrains)."""

from pathlib import Path

import numpy as np
import pytest

from pfnav import planning as P
from pfnav.baselines import authors_variant as A
from pfnav.errors import InputError
from pfnav.experiments import terrains as T
from pfnav.maps.grids import (
    MaskObstacle,
    check_weights,
    discs_from_triples,
    load_grid,
    load_jacksboro_dem,
    lonlat_extent_to_km,
    normalise,
    obstacle_cells,
    roughness,
    slope,
    to_pfnav_layout,
    traversability_from_elevation,
    traversability_grid,
)
from pfnav.program.problem import build_problem
from pfnav.workflow.scenario import make_traversability
from pfnav.world.sets import Box, Disc, initial_density
from pfnav.world.terrain import GridTraversability

DATA = Path(__file__).resolve().parents[2] / "data" / "terrains"
HILL = DATA / "hill_and_pit.csv"
CSHAPE = DATA / "c_shaped.csv"


def _write_csv(path, array):
    np.savetxt(path, array, delimiter=",")
    return path


# -- orientation ------------------------------------------------------------------------------
def test_orientations_map_file_axes_as_documented(tmp_path):
    a = np.arange(12.0).reshape(3, 4)  # 3 rows (x2), 4 columns (x1) in the file
    ext = (0.0, 3.0, 0.0, 2.0)  # x1 centres 0..3 (4), x2 centres 0..2 (3)
    p = _write_csv(tmp_path / "a.csv", a)
    lower = load_grid(p, extent=ext, orientation="lower")
    assert lower.shape == (4, 3)
    # A[i, j] is the cell at x1 = j, x2 = i (row 0 at x2_min)
    for i in range(3):
        for j in range(4):
            assert lower.values[j, i] == a[i, j]
    upper = load_grid(p, extent=ext, orientation="upper")
    assert upper.values[0, 0] == a[2, 0]  # row 0 of the file is at x2_max
    ij = load_grid(p, extent=(0.0, 2.0, 0.0, 3.0), orientation="ij")
    np.testing.assert_array_equal(ij.values, a)
    # and the interpolated map reads the cell at its coordinates
    b = GridTraversability(lower.values, ext)
    assert b(np.array([[3.0, 0.0]]))[0] == a[0, 3]
    assert b(np.array([[0.0, 2.0]]))[0] == a[2, 0]
    with pytest.raises(InputError, match="orientation 'sideways'"):
        to_pfnav_layout(a, "sideways")


def test_authors_c_shaped_orientation():
    """The start lies in the C's pocket, the pocket opens towards -x1, the straight line
    to the goal crosses the C's back. The transposed reading puts the start on the band."""
    ext = (-2.5, 2.5, -2.5, 2.5)
    start, goal = np.array([-0.875, 0.125]), np.array([1.625, 0.125])

    def checks(values):
        b = GridTraversability(values, ext)
        at_start = b(start[None])[0]
        left = np.column_stack([np.linspace(-2.5, start[0], 60), np.full(60, start[1])])
        line = np.column_stack([np.linspace(start[0], goal[0], 200), np.full(200, start[1])])
        return (
            np.isclose(at_start, 0.025),
            b(left).max() <= 0.05 + 1e-12,
            b(line).max() >= 0.13,
        )

    lower = load_grid(CSHAPE, extent=ext, orientation="lower").values
    assert all(checks(lower))
    in_pocket, open_left, _ = checks(lower.T)
    assert not in_pocket and not open_left
    assert GridTraversability(lower.T, ext)(start[None])[0] >= 0.13  # on the band


def test_authors_hill_and_pit_orientation():
    """The 8 x 8 raised block (0.25, core 1.0) sits left of and below the centre and the
    six 1.5 pillars lie where the sheet puts them in x1 = column, x2 = row."""
    ext = (-3.5, 3.5, -3.5, 3.5)
    g = load_grid(HILL, extent=ext)
    raw = np.loadtxt(HILL, delimiter=",")
    assert g.shape == (28, 28)
    block = np.argwhere(g.values == 1.0)
    a1, a2 = g.axes
    assert a1[block[:, 0]].mean() < 0 and a2[block[:, 1]].mean() < 0
    pillars = {tuple(ix) for ix in np.argwhere(g.values == 1.5)}
    assert pillars == {(j, i) for i, j in np.argwhere(raw == 1.5)}
    # the pillar at sheet rows 1-2, columns 13-14 is at the low-x2, central-x1 edge
    assert (13, 1) in pillars and (1, 13) not in pillars
    b = traversability_grid(g, normalise_max=True)
    assert b.max() == 1.0 and np.isclose(b[13, 1], 1.0)


# -- file formats and bad input -----------------------------------------------------------------
def test_npy_and_npz_inputs(tmp_path):
    a = np.random.default_rng(0).random((5, 7))
    np.save(tmp_path / "a.npy", a)
    g = load_grid(tmp_path / "a.npy", extent=(0, 6, 0, 4))
    np.testing.assert_array_equal(g.values, a.T)
    mask = np.zeros_like(a, dtype=bool)
    mask[2, 3] = True
    np.savez(
        tmp_path / "e.npz", elevation=a, extent=np.array([0.0, 6.0, 0.0, 4.0]), obstacle_mask=mask
    )
    e = load_grid(tmp_path / "e.npz")
    assert e.kind == "elevation" and e.extent == (0.0, 6.0, 0.0, 4.0)
    assert e.obstacle_mask[3, 2] and e.obstacle_mask.sum() == 1
    # matplotlib sample layout: first row at the larger y -> "upper"
    np.savez(tmp_path / "m.npz", elevation=a, xmin=10.0, xmax=16.0, ymin=4.0, ymax=0.0)
    m = load_grid(tmp_path / "m.npz")
    assert m.extent == (10.0, 16.0, 0.0, 4.0)
    np.testing.assert_array_equal(m.values, a[::-1].T)


@pytest.mark.parametrize(
    "content, match",
    [
        ("1,2\n3,nan\n", "non-finite value nan at index \\(1, 1\\)"),
        ("1,2\n3,-0.5\n", "negative value -0.5"),
        ("1,2\n3,x\n", "cannot read .* as a numeric CSV grid"),
        ("1,2,3\n", "shape \\(1, 3\\); expected a 2-D grid of at least 2 x 2"),
    ],
)
def test_bad_csv_cells(tmp_path, content, match):
    p = tmp_path / "bad.csv"
    p.write_text(content)
    with pytest.raises(InputError, match=match):
        g = load_grid(p, extent=(0, 1, 0, 1))
        traversability_grid(g)


def test_bad_files_and_arrays(tmp_path):
    with pytest.raises(InputError, match="does not exist"):
        load_grid(tmp_path / "missing.csv", extent=(0, 1, 0, 1))
    (tmp_path / "a.txt").write_text("1,2\n3,4\n")
    with pytest.raises(InputError, match="suffix '.txt'; expected .csv, .npy or .npz"):
        load_grid(tmp_path / "a.txt", extent=(0, 1, 0, 1))
    np.save(tmp_path / "cube.npy", np.ones((3, 3, 3)))
    with pytest.raises(InputError, match="shape \\(3, 3, 3\\); expected a 2-D grid"):
        load_grid(tmp_path / "cube.npy", extent=(0, 1, 0, 1))
    np.savez(tmp_path / "both.npz", elevation=np.ones((3, 3)), traversability=np.ones((3, 3)))
    with pytest.raises(InputError, match="expected exactly one of"):
        load_grid(tmp_path / "both.npz", extent=(0, 1, 0, 1))
    np.savez(tmp_path / "t.npz", traversability=np.ones((3, 3)))
    with pytest.raises(InputError, match="carries no extent"):
        load_grid(tmp_path / "t.npz")
    with pytest.raises(InputError, match="--kind elevation but"):
        load_grid(tmp_path / "t.npz", kind="elevation", extent=(0, 1, 0, 1))
    np.savez(tmp_path / "mask.npz", traversability=np.ones((3, 3)), obstacle_mask=np.ones((3, 3)))
    with pytest.raises(InputError, match="obstacle_mask .* dtype float64; expected a boolean"):
        load_grid(tmp_path / "mask.npz", extent=(0, 1, 0, 1))
    p = _write_csv(tmp_path / "ok.csv", np.ones((3, 3)))
    with pytest.raises(InputError, match="expected XMIN < XMAX"):
        load_grid(p, extent=(1, 0, 0, 1))
    with pytest.raises(InputError, match="expected 4 finite numbers"):
        load_grid(p, extent=(0, 1, 0))
    e = _write_csv(tmp_path / "e.csv", np.array([[1.0, np.inf], [0.0, 1.0]]))
    with pytest.raises(InputError, match="non-finite value inf .* finite elevations"):
        load_grid(e, kind="elevation", extent=(0, 1, 0, 1))


# -- elevation -> traversability ----------------------------------------------------------------
def test_slope_is_exact_for_quadratics():
    a1, a2 = np.linspace(-1, 1, 21), np.linspace(0, 3, 31)
    x1, x2 = np.meshgrid(a1, a2, indexing="ij")
    e = x1**2 + 2 * x2
    s = slope(e, (a1[1] - a1[0], a2[1] - a2[0]))
    np.testing.assert_allclose(s[1:-1, 1:-1], np.hypot(2 * x1, 2.0)[1:-1, 1:-1], atol=1e-12)


def test_roughness_of_a_plane_is_its_window_std():
    d = 0.5
    a1 = d * np.arange(10)
    x1, _ = np.meshgrid(a1, a1, indexing="ij")
    r = roughness(3.0 * x1, window=3)
    # offsets -d, 0, d along x1 (three times each): std = 3 d sqrt(2/3)
    np.testing.assert_allclose(r[1:-1, 1:-1], 3.0 * d * np.sqrt(2 / 3), rtol=1e-9)
    assert np.allclose(roughness(np.full((5, 5), 7.0)), 0.0)
    with pytest.raises(InputError, match="roughness window 1"):
        roughness(x1, window=1)


def test_traversability_from_elevation_is_the_documented_combination():
    rng = np.random.default_rng(1)
    e = rng.random((12, 9)) * 100
    ext = (0.0, 11.0, 0.0, 8.0)
    np.testing.assert_allclose(traversability_from_elevation(e, ext, (1, 0, 0)), normalise(e))
    w = (2.0, 1.0, 1.0)  # normalised to (0.5, 0.25, 0.25)
    expected = (
        0.5 * normalise(e)
        + 0.25 * normalise(slope(e, (1.0, 1.0)))
        + 0.25 * normalise(roughness(e, 3))
    )
    b = traversability_from_elevation(e, ext, w)
    np.testing.assert_allclose(b, expected)
    assert b.min() >= 0 and b.max() <= 1
    # a tilted plane has constant slope: only elevation and (edge) roughness vary
    x1, _ = np.meshgrid(np.arange(6.0), np.arange(5.0), indexing="ij")
    assert np.allclose(traversability_from_elevation(x1, (0, 5, 0, 4), (0, 1, 0)), 0.0)
    for bad in [(1, 1), (-1, 1, 1), (0, 0, 0), (1, np.nan, 1)]:
        with pytest.raises(InputError, match="expected 3 non-negative numbers"):
            check_weights(bad)


def test_jacksboro_dem_orientation_and_extent():
    g = load_jacksboro_dem()
    assert g.kind == "elevation" and g.shape == (403, 344) and g.units == "km"
    # 403 columns x 0.000833 deg of longitude at 36.6 N and 344 rows of latitude
    assert g.extent[1] == pytest.approx(29.98, abs=0.02)
    assert g.extent[3] == pytest.approx(31.88, abs=0.02)
    # the dissected high plateau (Cumberland Mountains) is the south-west part
    n1, n2 = g.shape
    sw = g.values[: n1 // 2, : n2 // 2].mean()
    ne = g.values[n1 // 2 :, n2 // 2 :].mean()
    assert sw > ne + 150
    assert lonlat_extent_to_km((0, 1, 0, 1))[1] == pytest.approx(111.19, abs=0.01)
    with pytest.raises(InputError, match="latitudes in \\[-90, 90\\]"):
        lonlat_extent_to_km((0, 1, 80, 100))


# -- obstacles ----------------------------------------------------------------------------------
def test_mask_obstacle_contains_and_inflation():
    mask = np.zeros((11, 11), dtype=bool)
    mask[5, 5] = True  # the cell centred at (0.5, 0.5) on a 0.1 grid over [0, 1]^2
    obs = MaskObstacle(mask, (0, 1, 0, 1))
    pts = np.array([[0.5, 0.5], [0.54, 0.46], [0.56, 0.5], [0.8, 0.5]])
    np.testing.assert_array_equal(obs.contains(pts), [True, True, False, False])
    # inflated by 0.2: within 0.2 + half the cell diagonal (0.0707) of the centre
    np.testing.assert_array_equal(obs.contains(pts, margin=0.2), [True, True, True, False])
    assert obs.contains(np.array([[0.77, 0.5]]), margin=0.2)[0]
    with pytest.raises(InputError, match="expected a 2-D boolean array"):
        MaskObstacle(mask.astype(int), (0, 1, 0, 1))


def test_obstacle_cells_and_triples():
    discs = discs_from_triples([0.5, 0.5, 0.15, 1, 1, 0.05])
    assert len(discs) == 2 and discs[1].radius == 0.05
    cells = obstacle_cells((11, 11), (0, 1, 0, 1), discs)
    assert cells[5, 5] and cells[10, 10] and cells[6, 6] and not cells[7, 7]
    with pytest.raises(InputError, match="got 4 numbers .* expected triples X Y R"):
        discs_from_triples([1, 2, 3, 4])
    with pytest.raises(InputError, match="radius > 0"):
        discs_from_triples([1, 2, 0])


def test_grid_file_terrain_kind_for_scenario_configs():
    dom = Box(np.array([-2.5, -2.5]), np.array([2.5, 2.5]))
    b = make_traversability(
        {"kind": "grid_file", "path": "data/terrains/c_shaped.csv", "normalise_max": True},
        dom,
        Disc((1.625, 0.125), 0.5),
    )
    assert b(np.array([[-0.875, 0.125]]))[0] == pytest.approx(0.025, abs=5e-3)
    assert b(np.array([[2.5, -2.5]]))[0] == 1.0


# -- the terrain planners -----------------------------------------------------------------------
def test_local_nonnegative_fit_matches_the_full_fit():
    """The shortcut of plan_to_goal against pfnav.program.problem's fit over every node."""
    from pfnav.learning.basis import GaussianRBFGrid
    from pfnav.learning.operators import TransferOperatorEstimator
    from pfnav.world.dynamics import SingleIntegrator, generate_snapshots

    dom = Box(np.array([-3.0, -3.0]), np.array([3.0, 3.0]))
    basis = GaussianRBFGrid(dom, (12, 12))
    ops = (
        TransferOperatorEstimator(basis, regularization=1e-3)
        .fit(generate_snapshots(SingleIntegrator(), dom, 4000, 0.01, seed=0))
        .model_
    )
    kw = dict(
        initial=initial_density([Disc((-2.0, -1.5), 0.55)]),
        target=Disc((2.0, 2.0), 1.2),
        traversability=lambda x: np.ones(len(x)),
        gamma=None,
        sink_margin=-0.55,
    )
    full = build_problem(basis, ops, initial_fit="nonnegative", **kw)
    fast = build_problem(basis, ops, initial_fit="projection", **kw)
    m = P.local_nonnegative_fit(fast, basis, kw, 3)
    assert np.count_nonzero(m > 1e-6 * m.max()) < 30
    np.testing.assert_allclose(m, full.m, atol=1e-4 * full.m.max())


@pytest.fixture(scope="module")
def small_penalty_problem():
    from pfnav.learning.operators import TransferOperatorEstimator
    from pfnav.world.dynamics import SingleIntegrator, generate_snapshots

    values = np.loadtxt(CSHAPE, delimiter=",").T[::2, ::2]  # 10 x 10 cells
    ext = (-2.5, 2.5, -2.5, 2.5)
    st = A.AuthorsSettings(dis=6.0, n_samples=4000)
    dom = Box(np.array([-2.5, -2.5]), np.array([2.5, 2.5]))
    basis = A.authors_basis(dom, values.shape, st.dis)
    ops = (
        TransferOperatorEstimator(basis, regularization=0.0)
        .fit(
            generate_snapshots(
                SingleIntegrator(), dom, st.n_samples, 0.01, seed=0, sampling="uniform"
            )
        )
        .model_
    )
    return A.build_penalty_problem(
        basis, ops, (-0.8, 0.1), (1.6, 0.1), GridTraversability(values, ext), st
    ), basis


def test_authors_basis_width():
    dom = Box(np.array([-3.5, -3.5]), np.array([3.5, 3.5]))
    basis = A.authors_basis(dom, (28, 28), 10.5)
    s = 0.49 * 10.5 / 27
    x = np.array([[0.1, 0.2]])
    c = basis.centres
    k = int(np.argmin(np.linalg.norm(c - x, axis=1)))
    r2 = np.sum((c[k] - x) ** 2)
    assert basis(x)[0, k] == pytest.approx(np.exp(-r2 / s**2), rel=1e-12)


def test_penalty_program_against_its_reference(small_penalty_problem):
    pp, _ = small_penalty_problem
    fast = A.solve_penalty(pp)
    ref = A.solve_penalty_reference(pp)
    assert fast.success and ref.success
    obj_fast, obj_ref = A.penalty_objective(pp, fast), A.penalty_objective(pp, ref)
    assert obj_fast == pytest.approx(fast.objective, rel=1e-5)
    assert obj_fast == pytest.approx(obj_ref, rel=1e-5)
    # constraints: |w| <= 0.3 v and -dt (M0 v + sum Mj wj) >= h
    v, w = fast.v[pp.base.free], fast.w[:, pp.base.free]
    assert np.all(np.abs(w) <= 0.3 * v + 1e-12)
    assert pp.base.active_mask.all()  # no obstacles: the matrices' columns are all of free
    flow = pp.base.drift @ v + sum(bl.generator @ w[bl.control] for bl in pp.base.blocks)
    assert np.min(-pp.dt * flow - pp.h) >= -1e-6 * pp.h.max()
    # their sink: only the centres within s of the goal are dropped
    n_sink = pp.base.n_basis - pp.base.free.size
    assert 1 <= n_sink <= 4


def test_plan_to_goal_rejects_bad_geometry():
    values = np.full((12, 12), 0.1)
    ext = (0.0, 6.0, 0.0, 6.0)
    small = P.PlanSettings(n_rbf=8)
    with pytest.raises(InputError, match="start \\(7, 1\\) lies outside the terrain's extent"):
        P.plan_to_goal(values, ext, (7, 1), (5, 5), settings=small, log=None)
    with pytest.raises(InputError, match="goal \\(5, 5\\) lies inside the obstacle"):
        P.plan_to_goal(
            values, ext, (1, 1), (5, 5), obstacles=[Disc((5, 5), 0.5)], settings=small, log=None
        )
    with pytest.raises(InputError, match="lies inside the goal disc"):
        P.plan_to_goal(values, ext, (1, 1), (1.2, 1.2), settings=small, log=None)
    with pytest.raises(InputError, match="leaves no RBF centre"):
        P.plan_to_goal(
            values, ext, (1, 1), (5, 5), settings=P.PlanSettings(n_rbf=8, goal_radius=0.3), log=None
        )
    with pytest.raises(InputError, match="--rbf 2; expected an integer >= 4"):
        P.plan_to_goal(values, ext, (1, 1), (5, 5), settings=P.PlanSettings(n_rbf=2), log=None)


def test_planning_frame_round_trip():
    f = P.PlanningFrame(np.array([10.0, -5.0]), 0.25, 2.0)
    x = np.array([[12.0, -1.0], [10.0, -5.0]])
    np.testing.assert_allclose(f.from_frame(f.to_frame(x)), x)
    assert f.time_factor == 2.0  # tau / (scale * speed)
    assert P.basis_shape((0, 30, 0, 15), 20) == (20, 10)
    assert T.grid_time(np.array([[0, 0], [3, 1], [3, 5]]), 2.0) == pytest.approx(3.5)


def test_jacksboro_terrain_kind():
    dom = Box(np.array([0.0, 0.0]), np.array([30.0, 31.8]))
    b = make_traversability(
        {"kind": "jacksboro_dem", "weights": [1, 0, 0]}, dom, Disc((15, 30), 1.0)
    )
    g = load_jacksboro_dem()
    i, j = np.unravel_index(np.argmax(g.values), g.shape)
    a1, a2 = g.axes
    assert b(np.array([[a1[i], a2[j]]]))[0] == pytest.approx(1.0)


# -- maps of any size ------------------------------------------------------------------------
def test_obstacle_cells_on_bounding_boxes_equal_the_full_test():
    from pfnav.maps.grids import obstacle_cells
    from pfnav.world.terrain import grid_axes

    shape, ext = (57, 43), (-1.0, 4.0, 0.0, 3.0)
    discs = [Disc((0.3, 1.1), 0.7), Disc((3.9, 2.9), 0.5), Disc((1.5, 1.5), 0.01), Disc((9, 9), 1)]
    mask = np.zeros(shape, bool)
    mask[10:14, 30:33] = True
    a1, a2 = grid_axes(shape, ext)
    pts = np.stack(np.meshgrid(a1, a2, indexing="ij"), -1).reshape(-1, 2)
    ref = np.zeros(pts.shape[0], bool)
    for d in discs:
        ref |= d.contains(pts)
    ref = ref.reshape(shape) | mask
    got = obstacle_cells(shape, ext, discs, mask)
    np.testing.assert_array_equal(got, ref)
    assert got.sum() > mask.sum()
    assert not mask[0, 0] and not obstacle_cells(shape, ext, [], None).any()


def test_mask_obstacle_with_its_edge_tree_equals_brute_force():
    """The KD-tree holds only blocked cells with a free neighbour; contains (with margins)
    and towards (from free points) are those of the nearest of all blocked centres."""
    from pfnav.maps.grids import MaskObstacle

    rng = np.random.default_rng(3)
    mask = np.zeros((40, 30), bool)
    mask[5:20, 8:25] = True  # a thick block: most of it interior
    mask[30:33, 0:4] = True  # touching the map's edge
    ext = (0.0, 3.9, 0.0, 2.9)
    obs = MaskObstacle(mask, ext)
    assert obs._blocked.shape[0] < mask.sum() / 2
    a1, a2 = np.linspace(0, 3.9, 40), np.linspace(0, 2.9, 30)
    i, j = np.nonzero(mask)
    every = np.column_stack([a1[i], a2[j]])
    p = rng.uniform([0, 0], [3.9, 2.9], (400, 2))
    dist = np.linalg.norm(p[:, None] - every[None], axis=2)
    nearest_blocked = obs.contains(p)
    for margin in (0.05, 0.3, 0.8):
        reach = margin + 0.5 * np.hypot(0.1, 0.1)
        np.testing.assert_array_equal(
            obs.contains(p, margin=margin), nearest_blocked | (dist.min(axis=1) <= reach)
        )
    free = p[~nearest_blocked]
    d_free = np.linalg.norm(free[:, None] - every[None], axis=2)
    diff = every[d_free.argmin(axis=1)] - free
    ref = diff / np.linalg.norm(diff, axis=1, keepdims=True)
    np.testing.assert_allclose(np.abs(np.sum(obs.towards(free) * ref, axis=1)), 1.0, atol=1e-9)


def test_cell_averages_are_block_means_or_the_bilinear_map():
    from pfnav.world.terrain import cell_averages, grid_axes

    rng = np.random.default_rng(0)
    v = rng.random((400, 300))
    ext = (0.0, 4.0, 0.0, 3.0)
    axes = (np.linspace(0.05, 3.95, 40), np.linspace(0.05, 2.95, 30))  # cells of 0.1
    got = cell_averages(v, ext, axes)
    a1, a2 = grid_axes(v.shape, ext)
    i = np.clip(np.floor(a1 / 0.1 + 1e-9).astype(int), 0, 39)
    j = np.clip(np.floor(a2 / 0.1 + 1e-9).astype(int), 0, 29)
    total, count = np.zeros((40, 30)), np.zeros((40, 30))
    np.add.at(total, (i[:, None], j[None, :]), v)
    np.add.at(count, (i[:, None], j[None, :]), 1)
    np.testing.assert_allclose(got, total / count, atol=1e-12)
    assert got.mean() == pytest.approx(v.mean(), abs=1e-3)  # equal-size blocks
    # a map coarser than the output cells: the bilinear interpolant at their centres
    coarse = rng.random((5, 7))
    pts = np.stack(np.meshgrid(*axes, indexing="ij"), -1).reshape(-1, 2)
    np.testing.assert_allclose(
        cell_averages(coarse, ext, axes).ravel(), GridTraversability(coarse, ext)(pts), atol=1e-12
    )
    with pytest.raises(InputError, match="negative value"):
        cell_averages(-v, ext, axes)
