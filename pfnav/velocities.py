"""Velocities of the sampled flows at the basis centres, learned from snapshot data.

Both backends read them: the chain builds its upwind rates from them, and every program's
no-approach rows (no velocity towards a face or an obstacle next to it) use them instead of
the true vector field, which a data-driven method does not have.
"""

from __future__ import annotations

import numpy as np

from pfnav.basis import GaussianRBFGrid
from pfnav.dynamics import SnapshotData
from pfnav.errors import InputError


def centre_velocities(
    basis: GaussianRBFGrid, data: SnapshotData, bandwidth: float = 1.0
) -> np.ndarray:
    """Kernel-weighted mean velocity of every flow at every centre, shape ``(m+1, P, n)``.

    ``out[j, k] = sum_i K_k(x_i) (y_ji - x_i) / dt / sum_i K_k(x_i)`` with the kernel
    ``K_k = psi_k ** (1 / bandwidth**2)``, a Gaussian of width ``bandwidth * sigma``
    (1: the basis function itself). A window of width s averages the velocity over it and
    so biases it: for the Dubins heading, ``E[cos(th - th_k)] = exp(-s^2 / 2)``, i.e. the
    chain runs 7.5 % slow at s = sigma = 0.39 rad and 2 % slow at s = sigma / 2.
    Differences along periodic coordinates are taken on the circle.
    """
    if data.x.shape[1] != basis.dim:
        raise InputError(
            f"snapshots have {data.x.shape[1]} coordinates; expected {basis.dim} for this basis"
        )
    if not (np.isfinite(bandwidth) and 0 < bandwidth <= 1):
        raise InputError(f"bandwidth={bandwidth!r}; expected 0 < bandwidth <= 1 (units of sigma)")
    psi_t = basis.evaluate(data.x).T.tocsr()  # (P, Q)
    if bandwidth != 1.0:
        psi_t.data **= 1.0 / bandwidth**2
    weight = np.asarray(psi_t.sum(axis=1)).ravel()
    empty = np.flatnonzero(weight <= 0)
    if empty.size:
        raise InputError(
            f"{empty.size} basis functions (first centre {basis.centres[empty[0]].tolist()}) "
            "see no snapshot; expected samples covering the whole domain"
        )
    out = np.empty((data.y.shape[0], basis.size, basis.dim))
    for j, y in enumerate(data.y):
        step = y - data.x
        for i in basis.periodic:
            period = basis.domain.widths[i]
            step[:, i] = (step[:, i] + period / 2) % period - period / 2
        out[j] = (psi_t @ (step / data.dt)) / weight[:, None]
    return out
