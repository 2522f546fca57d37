"""Quality figures of learned P-F matrices: signs, the Markov residual, the fit and the
one-step prediction error on held-out snapshots.

Over the ``m + 1`` matrices ``K_j`` (``P_j = K_j^T``):

``min_entry``, ``negative_fraction``
    smallest entry (negative: not a positive operator) and the share of negative entries;
``markov_residual``
    ``max |K_j 1 - 1|``;
``fit_residual``
    ``sqrt(sum_j ||G K_j - A_j||_F^2 / sum_j ||A_j||_F^2)`` on the training data (EDMD
    minimises it without constraints);
``prediction_error``
    ``sqrt(sum_j ||Psi(X) K_j - Psi(Y_j)||_F^2 / sum_j ||Psi(X) - Psi(Y_j)||_F^2)`` on held-out
    snapshots, i.e. relative to standing still (``K = I``); 1 means no better than no model.
"""

from __future__ import annotations

import math

import numpy as np

from pfnav.learning.basis import GaussianRBFGrid
from pfnav.learning.nsdmd import nsdmd_objective
from pfnav.learning.operators import gram_matrices


def operator_quality(basis: GaussianRBFGrid, data, pf: np.ndarray, holdout) -> dict:
    """The quality figures (module docstring) of P-F matrices ``pf``.

    Parameters
    ----------
    basis : GaussianRBFGrid
        ``P`` functions.
    data, holdout : pfnav.world.dynamics.SnapshotData
        The training snapshots (``x`` of shape ``(N, n)``, ``y`` ``(m + 1, N, n)``) and
        held-out ones of the same flows.
    pf : ndarray, shape (m + 1, P, P)
        One P-F matrix per flow.

    Returns
    -------
    dict
        ``min_entry, negative_fraction, markov_residual, fit_residual, prediction_error``.
    """
    psi_x = basis.evaluate(data.x)
    hx = basis.evaluate(holdout.x)
    fit_num = fit_den = pred_num = pred_den = 0.0
    for j, y in enumerate(data.y):
        k = pf[j].T
        g, a = gram_matrices(psi_x, basis.evaluate(y))
        fit_num += nsdmd_objective(g, a, k) ** 2
        fit_den += float(np.sum(a * a))
        hy = basis.evaluate(holdout.y[j])
        r = np.asarray(hx @ k) - hy.toarray()  # dense (N_h, P): K is dense
        pred_num += float(np.sum(r * r))
        pred_den += float((hx - hy).multiply(hx - hy).sum())
    ks = np.transpose(pf, (0, 2, 1))
    return {
        "min_entry": float(pf.min()),
        "negative_fraction": float(np.mean(pf < 0)),
        "markov_residual": float(np.abs(ks.sum(axis=2) - 1.0).max()),
        "fit_residual": math.sqrt(fit_num / fit_den),
        "prediction_error": math.sqrt(pred_num / pred_den) if pred_den > 0 else float("nan"),
    }
