"""Velocities of the sampled flows at the basis centres, learned from snapshot data.

Both backends read them: the chain builds its upwind rates from them, and every program's
no-approach rows (no velocity towards a face or an obstacle next to it) use them instead of
the true vector field, which a data-driven method does not have.
"""

from __future__ import annotations

import numpy as np

from pfnav.errors import InputError
from pfnav.learning.basis import GaussianRBFGrid
from pfnav.world.dynamics import SnapshotData


def centre_velocities(
    basis: GaussianRBFGrid,
    data: SnapshotData,
    bandwidth: float = 1.0,
    chunk_size: int | None = None,
) -> np.ndarray:
    """Kernel-weighted mean velocity of every flow at every centre, shape ``(m+1, P, n)``.

    ``out[j, k] = sum_i K_k(x_i) (y_ji - x_i) / dt / sum_i K_k(x_i)`` with the kernel
    ``K_k = psi_k ** (1 / bandwidth**2)``, a Gaussian of width ``bandwidth * sigma``
    (1: the basis function itself). A window of width s averages the velocity over it and
    so biases it: for the Dubins heading, ``E[cos(th - th_k)] = exp(-s^2 / 2)``, i.e. the
    chain runs 7.5 % slow at s = sigma = 0.39 rad and 2 % slow at s = sigma / 2.
    Differences along periodic coordinates are taken on the circle.

    The sums run over chunks of ``chunk_size`` samples (default
    :meth:`GaussianRBFGrid.default_chunk_size`); the result depends on the chunking only
    through floating-point summation order. Cost linear in the number of samples (and so
    in the number of centres at fixed samples per centre), memory ``O(chunk + P)``.
    """
    if data.x.shape[1] != basis.dim:
        raise InputError(
            f"snapshots have {data.x.shape[1]} coordinates; expected {basis.dim} for this basis"
        )
    if not (np.isfinite(bandwidth) and 0 < bandwidth <= 1):
        raise InputError(f"bandwidth={bandwidth!r}; expected 0 < bandwidth <= 1 (units of sigma)")
    # Sums over the samples, one chunk of samples at a time: memory O(chunk x stencil + P),
    # not the (P, Q) basis matrix (35 M entries, 0.9 GB, at 300^2 centres x 30 samples each).
    weight = np.zeros(basis.size)
    total = np.zeros((data.y.shape[0], basis.size, basis.dim))
    for lo, psi in basis.evaluate_chunks(data.x, chunk_size):
        if bandwidth != 1.0:
            psi.data **= 1.0 / bandwidth**2
        psi_t = psi.T  # (P, chunk), CSC: no conversion needed for the products
        weight += np.asarray(psi.sum(axis=0)).ravel()
        x = data.x[lo : lo + psi.shape[0]]
        for j, y in enumerate(data.y):
            step = y[lo : lo + psi.shape[0]] - x
            for i in basis.periodic:
                period = basis.domain.widths[i]
                step[:, i] = (step[:, i] + period / 2) % period - period / 2
            total[j] += psi_t @ (step / data.dt)
    empty = np.flatnonzero(weight <= 0)
    if empty.size:
        raise InputError(
            f"{empty.size} basis functions (first centre {basis.centres[empty[0]].tolist()}) "
            "see no snapshot; expected samples covering the whole domain"
        )
    return total / weight[None, :, None]
