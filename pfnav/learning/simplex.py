"""Euclidean projection of every row of a matrix onto the probability simplex (NSDMD's
constraint set ``K >= 0, K 1 = 1`` is one simplex per row): Michelot's Newton iteration,
warm-started, and the sort-based algorithm of Duchi et al."""

from __future__ import annotations

import numpy as np

from pfnav.errors import InputError


def project_rows_to_simplex(v, tau=None, method: str = "newton") -> tuple[np.ndarray, np.ndarray]:
    """Euclidean projection of every row of ``v`` onto ``{x >= 0, sum(x) = 1}``.

    The projection of a row is ``max(v - tau, 0)`` with the threshold ``tau`` the root of
    the convex, decreasing, piecewise-linear ``phi(tau) = sum_j max(v_j - tau, 0) - 1``.
    One Newton step from *any* ``tau`` lands at or left of the root (the tangent of a convex
    function lies below it), and Newton steps from the left increase monotonically and stop,
    exactly, once the set ``{v_j > tau}`` no longer changes (Michelot's algorithm). So a
    threshold from the previous call (``tau``) warm-starts it: near a solution a couple of
    vectorised passes suffice, instead of a sort per row.

    Parameters
    ----------
    v : ndarray, shape (N, n)
        Rows to project; entries equal to ``-inf`` mark padding (never in the support).
    tau : ndarray, shape (N,), optional
        Starting thresholds for ``"newton"`` (any values; e.g. from the previous call).
    method : {"newton", "sort"}
        ``"sort"``: the sort-based algorithm of Duchi et al. (2008), ``O(n log n)`` per row
        whatever the start; faster on long rows without a good ``tau``.

    Returns
    -------
    x : ndarray, shape (N, n)
        The projections (padding becomes 0).
    tau : ndarray, shape (N,)
        Their thresholds.
    """
    v = np.asarray(v, dtype=float)
    if v.ndim != 2 or v.shape[1] < 1:
        raise InputError(f"v has shape {v.shape}; expected (N, n) with n >= 1")
    vmax = v.max(axis=1)
    if not np.all(np.isfinite(vmax)) or np.isnan(v).any():
        raise InputError("v has a row without a finite entry or a NaN; expected finite rows")
    if method == "sort":
        tau = _simplex_threshold_sort(v)
        return np.maximum(v - tau[:, None], 0.0), tau
    if method != "newton":
        raise InputError(f"method={method!r}; expected 'newton' or 'sort'")
    if tau is None:
        tau = vmax - 1.0  # phi(vmax - 1) >= 0: a lower bound
    else:
        tau = np.asarray(tau, dtype=float).copy()
        if tau.shape != vmax.shape:
            raise InputError(f"tau has shape {tau.shape}; expected ({v.shape[0]},)")
        tau = np.where(np.isfinite(tau) & (tau < vmax), tau, vmax - 1.0)
    # each step before the last strictly shrinks the set {v > tau}: at most n + 1 steps
    for step in range(v.shape[1] + 1):
        active = v > tau[:, None]
        count = active.sum(axis=1)  # >= 1 because tau < max(v) is kept
        new = (np.where(active, v, 0.0).sum(axis=1) - 1.0) / count
        if step > 0 and np.all(new <= tau):
            break  # no row moved: every tau is the Newton fixed point, i.e. the root
        tau = new if step == 0 else np.maximum(new, tau)
    x = np.maximum(v - tau[:, None], 0.0)
    return x, tau


def _simplex_threshold_sort(v: np.ndarray) -> np.ndarray:
    """Thresholds of the row-wise simplex projection by sorting (Duchi et al. 2008)."""
    n = v.shape[1]
    desc = -np.sort(-v, axis=1)
    csum = np.cumsum(np.where(np.isfinite(desc), desc, 0.0), axis=1) - 1.0
    # rho = the last index with desc_rho - csum_rho / (rho + 1) > 0 (always holds at 0)
    positive = desc - csum / np.arange(1, n + 1) > 0
    rho = n - 1 - np.argmax(positive[:, ::-1], axis=1)
    return csum[np.arange(v.shape[0]), rho] / (rho + 1)
