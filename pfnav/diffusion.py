"""Diffusion on the grid of basis centres: the chain's part of ``dx = ... + s dW``.

For process noise of intensity ``s_i`` along coordinate ``i`` the density obeys the
Fokker-Planck equation ``d rho / dt = -div(V rho) + sum_i D_i d^2 rho / dx_i^2`` with
``D_i = s_i^2 / 2``. On the grid of centres (spacing ``d_i``) its Markov-chain
approximation (Kushner-Dupuis) moves mass from centre ``k`` one step in each direction
along ``i`` at rate ``D_ki / d_i^2``: the mean displacement is 0 and the variance grows by
``2 D_ki`` per second along ``i``, exactly. Rates are non-negative (Metzler); a move that
would cross a non-periodic face leaves the chain, so column ``k`` sums to minus its face
outflow (0 in the interior), as in :func:`pfnav.markov.upwind_generator`; periodic axes
wrap. Add it to the drift generator of the chain to model noise in the program.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from pfnav.basis import GaussianRBFGrid
from pfnav.errors import InputError
from pfnav.markov import stencil_generator


def diffusion_generator(basis: GaussianRBFGrid, diffusion) -> sp.csr_matrix:
    """Generator ``(P, P)`` of the diffusion ``diffusion`` on the centres.

    Parameters
    ----------
    basis : GaussianRBFGrid
    diffusion : float, array (n,) or array (P, n)
        Diffusion coefficient ``D`` (state units squared per second; ``s^2 / 2`` for noise
        ``s``) per centre and coordinate, or one for all centres.

    Returns
    -------
    csr_matrix (P, P)
        Off-diagonal entries ``>= 0``; column sums 0 in the interior and minus the face
        outflow ``D_ki / d_i^2`` per blocked direction at a face.
    """
    p, n = basis.size, basis.dim
    d = np.asarray(diffusion, dtype=float)
    if d.ndim == 0:
        d = np.full((p, n), float(d))
    elif d.shape == (n,):
        d = np.broadcast_to(d, (p, n))
    if d.shape != (p, n):
        raise InputError(
            f"diffusion has shape {np.shape(diffusion)}; expected (), ({n},) or ({p}, {n})"
        )
    if not np.all(np.isfinite(d)) or np.any(d < 0):
        k = int(np.flatnonzero(~(np.isfinite(d) & (d >= 0)).all(axis=1))[0])
        raise InputError(
            f"diffusion at centre {k} ({basis.centres[k].tolist()}) is {d[k].tolist()}; "
            "expected finite values >= 0 (unknown centres must be kept out before this)"
        )
    moves = []  # one step each way along every coordinate, at rate D_ki / d_i^2
    for i in range(n):
        rate = d[:, i] / basis.spacing[i] ** 2
        for step in (-1, 1):
            offset = np.zeros((p, n), dtype=int)
            offset[:, i] = step
            moves.append((offset, rate))
    return stencil_generator(basis, moves)


def noise_diffusion(noise, dim: int) -> np.ndarray:
    """``D = s^2 / 2`` per coordinate, shape ``(n,)``, for noise ``s`` (scalar or ``(n,)``)."""
    from pfnav.dynamics import check_noise

    return 0.5 * check_noise(noise, dim) ** 2


def program_diffusion(noise=None, diffusion=None, dim: int | None = None):
    """The diffusion a program adds to its chain: from the noise ``s`` (a number or
    ``(n,)``: ``D = s^2 / 2``) or given directly as ``diffusion`` (a number, ``(n,)`` or
    ``(P, n)``, e.g. learned per centre by :func:`pfnav.data.diffusion_from_transitions`);
    None when both are None. Giving both raises :class:`InputError`."""
    if noise is not None and diffusion is not None:
        raise InputError(
            f"noise={noise!r} and diffusion given together; expected at most one (D = s^2 / 2)"
        )
    if noise is not None:
        return noise_diffusion(noise, dim)
    return diffusion


def with_diffusion(terms, basis: GaussianRBFGrid, diffusion):
    """The flow terms of a chain model with ``diffusion_generator(basis, diffusion)`` added
    to its drift: noise is control-independent, so it adds one fixed generator to the
    drift; mass it carries across a face leaves the chain (``drift_outflow``, recomputed)
    and mass it carries into a blocked centre is counted as a collision by the program.

    ``diffusion`` None returns ``terms`` unchanged. A Galerkin model (which keeps the rows
    of blocked centres instead of counting the mass entering them) raises
    :class:`InputError`: its absorbed mass, the collision probability, is not defined.
    """
    from dataclasses import replace

    from pfnav.markov import face_outflow

    if diffusion is None:
        return terms
    if not terms.counts_losses:
        raise InputError(
            "noise / diffusion in the program needs the Markov chain (operators.method: "
            "upwind), which counts the mass entering obstacles and leaving X; got a Galerkin "
            "model"
        )
    drift = (terms.drift + diffusion_generator(basis, diffusion)).tocsr()
    return replace(terms, drift=drift, drift_outflow=face_outflow(drift))
