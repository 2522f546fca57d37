"""Tests of the common path metric (pfnav.baselines.path_metrics)."""

import math

import numpy as np
import pytest

from pfnav.baselines.path_metrics import (
    DEFAULT_STEP,
    PathScore,
    line_integral,
    paper_cost,
    path_length,
    resample,
    score_path,
)
from pfnav.errors import InputError
from pfnav.world.terrain import GridTraversability


def constant(value):
    return lambda x: np.full(np.atleast_2d(x).shape[0], float(value))


# --- slow exact reference for bilinear grid maps -------------------------------------


def exact_bilinear_line_integral(path, grid: GridTraversability) -> float:
    """Exact ∫ b ds of a bilinear grid map along a polyline.

    Every segment is cut where it crosses a cell edge; on each piece the bilinear map is
    a quadratic in arc length, which Simpson's rule integrates exactly.
    """
    x1, x2 = grid.axes
    total = 0.0
    for p, q in zip(path[:-1], path[1:], strict=True):
        d = q - p
        length = float(np.linalg.norm(d))
        if length == 0:
            continue
        cuts = [0.0, 1.0]
        for k, edges in ((0, x1), (1, x2)):
            if d[k] != 0:
                t = (edges - p[k]) / d[k]
                cuts.extend(t[(t > 0) & (t < 1)].tolist())
        cuts = np.unique(cuts)
        for a, b in zip(cuts[:-1], cuts[1:], strict=True):
            pts = np.array([p + a * d, p + 0.5 * (a + b) * d, p + b * d])
            f = grid(pts)
            total += (b - a) * length * (f[0] + 4 * f[1] + f[2]) / 6
    return total


# --- straight lines on constant b -----------------------------------------------------


@pytest.mark.parametrize(
    "path",
    [
        [[0.0, 0.0], [3.0, 0.0]],  # axial
        [[-1.0, 2.0], [2.0, -1.0]],  # diagonal
        [[0.3, 0.1], [1.3, 2.6], [1.3, 2.6], [4.0, 0.0]],  # bends, a repeated vertex
    ],
)
def test_constant_map_gives_b_times_length(path):
    path = np.asarray(path)
    length = sum(math.dist(p, q) for p, q in zip(path[:-1], path[1:], strict=True))
    assert path_length(path) == pytest.approx(length, rel=1e-14)
    assert line_integral(path, constant(0.37)) == pytest.approx(0.37 * length, rel=1e-12)


def test_affine_map_is_integrated_exactly():
    # the trapezoid rule is exact for b affine along each segment
    def b(x):
        x = np.atleast_2d(x)
        return 1.0 + 0.5 * x[:, 0] - 0.25 * x[:, 1]

    p, q = np.array([0.0, 0.0]), np.array([2.0, 3.0])
    exact = np.linalg.norm(q - p) * (b(p)[0] + b(q)[0]) / 2
    assert line_integral(np.array([p, q]), b, step=0.7) == pytest.approx(exact, rel=1e-13)


def test_discretisation_error_is_within_bound_and_second_order():
    # b = x1^2 on [0, 1] x {0}: exact 1/3; trapezoid error = L h^2 max|b''| / 12 = h^2 / 6
    def b(x):
        return np.atleast_2d(x)[:, 0] ** 2

    path = np.array([[0.0, 0.0], [1.0, 0.0]])
    errors = []
    for step in (0.1, 0.05, 0.025):
        err = line_integral(path, b, step=step) - 1 / 3
        assert abs(err) <= step**2 / 6 * (1 + 1e-9)
        errors.append(err)
    ratios = np.array(errors[:-1]) / np.array(errors[1:])
    np.testing.assert_allclose(ratios, 4.0, rtol=1e-6)


def test_bilinear_grid_map_matches_exact_reference():
    rng = np.random.default_rng(4)
    grid = GridTraversability(rng.random((7, 9)), (-1.0, 2.0, 0.0, 4.0))
    path = np.column_stack([rng.uniform(-1, 2, 6), rng.uniform(0, 4, 6)])
    exact = exact_bilinear_line_integral(path, grid)
    coarse = abs(line_integral(path, grid, step=0.02) - exact)
    fine = abs(line_integral(path, grid, step=0.005) - exact)
    # O(h^2): the error at the default step is small in absolute terms and shrinks ~16x
    assert abs(line_integral(path, grid) - exact) < 1e-3 * exact
    assert fine < coarse / 8


def test_resample_respects_step_and_weights_sum_to_length():
    path = np.array([[0.0, 0.0], [1.0, 1.0], [1.0, 1.05], [3.0, 0.0]])
    points, weights = resample(path, step=0.1)
    assert np.all(np.linalg.norm(np.diff(points, axis=0), axis=1) <= 0.1 + 1e-12)
    np.testing.assert_array_equal(points[0], path[0])
    np.testing.assert_array_equal(points[-1], path[-1])
    assert weights.sum() == pytest.approx(path_length(path), rel=1e-13)
    assert np.all(weights >= 0)


# --- the paper's figure depends on sampling -------------------------------------------


def test_paper_cost_depends_on_sampling_but_line_integral_does_not():
    coarse = np.array([[0.0, 0.0], [2.0, 1.0]])
    fine = np.linspace(coarse[0], coarse[1], 11)
    b = constant(0.5)
    assert paper_cost(coarse, b) == pytest.approx(2 * 0.5)
    assert paper_cost(fine, b) == pytest.approx(11 * 0.5)
    assert line_integral(coarse, b) == pytest.approx(line_integral(fine, b), rel=1e-12)


def test_score_path_fields():
    path = np.array([[0.0, 0.0], [0.0, 2.0]])
    s = score_path(path, constant(2.0))
    assert isinstance(s, PathScore)
    assert (s.cost, s.length, s.paper_cost, s.n_vertices, s.step) == pytest.approx(
        (4.0, 2.0, 4.0, 2, DEFAULT_STEP)
    )
    with pytest.raises(AttributeError):
        s.cost = 0.0  # frozen


# --- bad input ------------------------------------------------------------------------


@pytest.mark.parametrize(
    "path, match",
    [
        ([0.0, 1.0], r"shape \(2,\)"),
        ([[0.0, 1.0, 2.0], [1.0, 1.0, 1.0]], r"shape \(2, 3\)"),
        ([[0.0, 1.0]], "1 point"),
        ([[0.0, 1.0], [np.nan, 1.0]], "non-finite vertex"),
    ],
)
def test_bad_paths_raise(path, match):
    with pytest.raises(InputError, match=match):
        score_path(path, constant(1.0))


def test_bad_step_and_bad_map_raise():
    path = np.array([[0.0, 0.0], [1.0, 0.0]])
    with pytest.raises(InputError, match="step"):
        line_integral(path, constant(1.0), step=0.0)
    with pytest.raises(InputError, match="negative"):
        line_integral(path, constant(-1.0))
    with pytest.raises(InputError, match="returned shape"):
        line_integral(path, lambda x: np.ones((np.atleast_2d(x).shape[0], 2)))
    with pytest.raises(InputError, match="non-finite"):
        paper_cost(path, constant(np.inf))


# === mutation-kill tests ==========================================================================
# Written to kill the survivors of the mutation run of pfnav.baselines.path_metrics
# (docs/mutation.md, tools/run_mutation.sh). Each is an analytic case or checks a message that a
# user reads (the key, the row, the count), so a one-line change of the code makes it fail; each is
# marked mutation_kill (MUTATION_BASELINE=1 tools/run_mutation.sh leaves them out).


# --- pfnav.baselines.path_metrics ------------------------------------------------------------------
def quadratic_map(x):
    """b(x) = x1^2: not affine, so the trapezoid rule's result depends on the step."""
    return np.atleast_2d(x)[:, 0] ** 2


@pytest.mark.mutation_kill
def test_score_path_uses_its_step_and_counts_vertices():
    path = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0]])
    coarse = score_path(path, quadratic_map, step=0.5)
    # trapezoid on [0, 1] with h = 0.5 of x^2: (0 + 2 * 0.25 + 1) * 0.5 / 2 = 0.375, then
    # b = 1 along the vertical unit segment
    assert coarse.cost == pytest.approx(0.375 + 1.0, abs=1e-12)
    assert coarse.step == 0.5
    assert coarse.n_vertices == 3
    fine = score_path(path, quadratic_map)
    assert fine.cost == pytest.approx(1.0 / 3.0 + 1.0, abs=1e-4)


@pytest.mark.mutation_kill
def test_a_segment_shorter_than_the_step_is_one_piece():
    points, weights = resample([[0.0, 0.0], [0.004, 0.0], [0.004, 0.003]], step=0.01)
    np.testing.assert_allclose(points, [[0.0, 0.0], [0.004, 0.0], [0.004, 0.003]])
    np.testing.assert_allclose(weights, [0.002, 0.0035, 0.0015])


@pytest.mark.mutation_kill
def test_path_errors_name_the_path_and_the_bad_row():
    bad = [[0.0, 0.0], [1.0, 0.0], [np.inf, 2.0], [3.0, 3.0]]
    with pytest.raises(InputError, match=r"^path has a non-finite vertex \[inf, 2.0\] at row 2;"):
        score_path(bad, quadratic_map)
    with pytest.raises(InputError, match=r"^path has 1 point"):
        score_path([[0.0, 0.0]], quadratic_map)


@pytest.mark.mutation_kill
def test_map_errors_name_the_number_of_points_and_the_quantity():
    path = [[0.0, 0.0], [0.05, 0.0]]  # 6 nodes at step 0.01
    with pytest.raises(InputError, match=r"shape \(6, 2\) for 6 points; expected \(6,\)"):
        line_integral(path, lambda x: np.ones((np.atleast_2d(x).shape[0], 2)))
    with pytest.raises(InputError, match=r"^traversability along the path has a negative"):
        line_integral(path, lambda x: -np.ones(np.atleast_2d(x).shape[0]))
