"""One metric for every planner: the line integral of traversability along a path.

A path is a polyline in the position plane, an array of shape ``(K, 2)`` with one vertex
per row (``K >= 2``). Every planner of the A* comparison (paper Sec. V, Table II) is scored
by the same three numbers:

``cost``
    ``∫ b ds`` along the polyline by arc length (:func:`line_integral`). This does not
    depend on how densely a path is sampled, only on where it goes.
``length``
    Arc length of the polyline (:func:`path_length`).
``paper_cost``
    The paper's figure, ``sum_k b(p_k)`` over the path's own vertices
    (:func:`paper_cost`). It depends on the sampling: the same curve sampled twice as
    densely scores about twice as much, so it only compares paths sampled alike.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pfnav.errors import InputError
from pfnav.world.terrain import check_traversability_values

#: Default resampling step of :func:`line_integral`, in metres.
DEFAULT_STEP = 0.01


@dataclass(frozen=True)
class PathScore:
    """Score of one path under the common metric.

    Attributes
    ----------
    cost : float
        ``∫ b ds`` along the path (line integral by arc length).
    length : float
        Arc length of the path, metres.
    paper_cost : float
        ``sum_k b(p_k)`` over the path's ``n_vertices`` vertices (the paper's figure;
        depends on sampling).
    n_vertices : int
        Number of vertices ``K`` the path was given with.
    step : float
        Resampling step used for ``cost``, metres.
    """

    cost: float
    length: float
    paper_cost: float
    n_vertices: int
    step: float


def check_path(path, name: str = "path") -> np.ndarray:
    """Return ``path`` as a float array of shape ``(K, 2)``, ``K >= 2``, all finite."""
    arr = np.asarray(path, dtype=float)
    if arr.ndim != 2 or arr.shape[1] != 2:
        raise InputError(f"{name} has shape {np.shape(path)}; expected (K, 2) with K >= 2")
    if arr.shape[0] < 2:
        raise InputError(f"{name} has {arr.shape[0]} point(s); expected at least 2")
    finite = np.all(np.isfinite(arr), axis=1)
    if not np.all(finite):
        k = int(np.argmin(finite))
        raise InputError(
            f"{name} has a non-finite vertex {arr[k].tolist()} at row {k}; expected finite values"
        )
    return arr


def _evaluate(b, points: np.ndarray) -> np.ndarray:
    values = np.asarray(b(points), dtype=float)
    if values.shape != (points.shape[0],):
        raise InputError(
            f"traversability map returned shape {values.shape} for {points.shape[0]} points; "
            f"expected ({points.shape[0]},)"
        )
    return check_traversability_values(values, "traversability along the path")


def path_length(path) -> float:
    """Arc length of the polyline ``path`` (shape ``(K, 2)``), metres."""
    p = check_path(path)
    return float(np.sum(np.linalg.norm(np.diff(p, axis=0), axis=1)))


def resample(path, step: float = DEFAULT_STEP) -> tuple[np.ndarray, np.ndarray]:
    """Points along the polyline at most ``step`` apart, and their arc-length weights.

    Each segment of length ``L`` is cut into ``ceil(L / step)`` equal pieces and its
    trapezoid weights are returned, so that ``weights @ b(points)`` is the composite
    trapezoid rule for ``∫ b ds`` on every segment. Segment ends are shared, so a vertex
    where the path bends is a node of the rule (a kink of the integrand there costs no
    accuracy).

    Returns
    -------
    points : ndarray, shape (M, 2)
    weights : ndarray, shape (M,)
        Non-negative; they sum to the path length.
    """
    p = check_path(path)
    if not (np.isfinite(step) and step > 0):
        raise InputError(f"resampling step {step!r}; expected a positive finite length (metres)")
    seg = np.diff(p, axis=0)
    seg_len = np.linalg.norm(seg, axis=1)
    n_pieces = np.maximum(1, np.ceil(seg_len / step).astype(int))
    # node j of segment i sits at p_i + (j / n_i) * seg_i, j = 0..n_i-1; the last vertex
    # is appended once at the end.
    seg_index = np.repeat(np.arange(seg.shape[0]), n_pieces)
    start_of = np.concatenate([[0], np.cumsum(n_pieces)[:-1]])
    local = np.arange(seg_index.size) - start_of[seg_index]
    frac = local / n_pieces[seg_index]
    points = np.vstack([p[seg_index] + frac[:, None] * seg[seg_index], p[-1:]])
    h = seg_len / n_pieces  # piece length on each segment
    weights = np.zeros(points.shape[0])
    # each piece contributes h/2 to both of its end nodes
    piece_h = h[seg_index]
    weights[:-1] += piece_h / 2
    weights[1:] += piece_h / 2
    return points, weights


def line_integral(path, b, step: float = DEFAULT_STEP) -> float:
    """``∫ b ds`` along the polyline ``path`` by arc length.

    Parameters
    ----------
    path : array_like, shape (K, 2)
        Vertices in metres, ``K >= 2``.
    b : callable
        Traversability map taking points of shape ``(N, 2)`` and returning ``(N,)``
        non-negative values (e.g. :class:`pfnav.world.terrain.GridTraversability`).
    step : float
        Maximum resampling step in metres (default :data:`DEFAULT_STEP` = 0.01 m).

    Returns
    -------
    float

    Notes
    -----
    Composite trapezoid rule on every segment with pieces of length ``h <= step``
    (:func:`resample`). For a map whose second derivative along the path is bounded by
    ``M`` the error is at most ``length * h**2 * M / 12``; it is zero where ``b`` is affine
    along the segment. A bilinear grid map is piecewise quadratic along a segment with
    kinks at cell edges; a piece that straddles a kink adds at most ``h**2 * J / 8``
    (``J`` the jump of the slope there), so the error stays ``O(h**2)``. Tested against an
    exact piecewise-quadratic reference in ``tests/baselines/test_path_metrics.py``.
    """
    points, weights = resample(path, step)
    return float(weights @ _evaluate(b, points))


def paper_cost(path, b) -> float:
    """The paper's traversability cost: ``sum_k b(p_k)`` over the path's own vertices.

    This is how the paper's Table II is computed ("summing the traversability values
    b(x(t)) along the trajectories"). It is not a property of the curve: refining the
    sampling of the same curve scales it up. Report it beside :func:`line_integral`,
    never alone.
    """
    p = check_path(path)
    return float(np.sum(_evaluate(b, p)))


def score_path(path, b, step: float = DEFAULT_STEP) -> PathScore:
    """Score ``path`` (shape ``(K, 2)``) on map ``b`` with the common metric."""
    p = check_path(path)
    return PathScore(
        cost=line_integral(p, b, step),
        length=path_length(p),
        paper_cost=paper_cost(p, b),
        n_vertices=int(p.shape[0]),
        step=float(step),
    )
