"""Diffusion on the grid of basis centres: the chain's part of ``dx = ... + s dW``.

For process noise of intensity ``s_i`` along coordinate ``i`` the density obeys the
Fokker-Planck equation ``d rho / dt = -div(V rho) + sum_i D_i d^2 rho / dx_i^2`` with
``D_i = s_i^2 / 2``. On the grid of centres (spacing ``d_i``) its Markov-chain
approximation (Kushner-Dupuis) moves mass from centre ``k`` one step in each direction
along ``i`` at rate ``D_ki / d_i^2``: the mean displacement is 0 and the variance grows by
``2 D_ki`` per second along ``i``, exactly. Rates are non-negative (Metzler); a move that
would cross a non-periodic face leaves the chain, so column ``k`` sums to minus its face
outflow (0 in the interior), as in :func:`pfnav.learning.markov.upwind_generator`; periodic axes
wrap. Add it to the drift generator of the chain to model noise in the program.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from pfnav.errors import InputError
from pfnav.learning.basis import GaussianRBFGrid
from pfnav.learning.markov import stencil_generator
from pfnav.world.noise import NoiseModel, as_noise_model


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
    from pfnav.world.dynamics import check_noise

    return 0.5 * check_noise(noise, dim) ** 2


def program_diffusion(noise=None, diffusion=None, dim: int | None = None):
    """The diffusion a program adds to its chain: from the noise ``s`` (a number or
    ``(n,)``: ``D = s^2 / 2``) or given directly as ``diffusion`` (a number, ``(n,)`` or
    ``(P, n)``, e.g. learned per centre by :func:`pfnav.learning.data.diffusion_from_transitions`);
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

    from pfnav.learning.markov import face_outflow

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


# -- the diffusion of a noise model, and learned back from data ---------------------------
def true_diffusion(basis: GaussianRBFGrid, model: NoiseModel) -> np.ndarray:
    """``D(c_k) = s(c_k)^2 / 2`` per centre and coordinate, shape ``(P, n)``: the diffusion
    of the Fokker-Planck equation of ``dx = ... + s(x) dW`` at the centres."""
    model = as_noise_model(model, basis.dim)
    return 0.5 * model(basis.centres) ** 2


def learned_diffusion(
    basis: GaussianRBFGrid, transitions, bandwidth: float = 1.0, min_samples: float | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """The diffusion learned back from noisy ``transitions`` (:class:`pfnav.learning.data.Transitions`)
    per centre, and where it is known.

    :func:`pfnav.learning.data.coverage` (``min_samples`` effective samples per window, default its
    policy's) then :func:`pfnav.learning.data.diffusion_from_transitions` on the covered centres.

    Returns
    -------
    diffusion : ndarray (P, n)
        ``D_k`` per centre and coordinate; NaN where unknown.
    known : ndarray (P,) of bool
        Covered and determined (the program must keep the other centres out, or give them
        a diffusion of its own choosing explicitly).
    """
    from pfnav.learning.data import MIN_EFFECTIVE_SAMPLES, coverage, diffusion_from_transitions

    n_min = MIN_EFFECTIVE_SAMPLES if min_samples is None else float(min_samples)
    cov = coverage(basis, transitions, bandwidth, min_samples=n_min)
    d = diffusion_from_transitions(basis, transitions, bandwidth, covered=cov.covered)
    return d, np.all(np.isfinite(d), axis=1)


def interior_centres(basis: GaussianRBFGrid, layers: int = 1) -> np.ndarray:
    """Mask ``(P,)`` of the centres at least ``layers`` grid layers inside every
    non-periodic face (periodic coordinates have no face)."""
    if int(layers) != layers or layers < 0:
        raise InputError(f"layers={layers!r}; expected an integer >= 0")
    idx = np.array(np.unravel_index(np.arange(basis.size), basis.shape)).T
    keep = np.ones(basis.size, dtype=bool)
    for i in range(basis.dim):
        if i in basis.domain.periodic:
            continue
        keep &= (idx[:, i] >= layers) & (idx[:, i] <= basis.shape[i] - 1 - layers)
    return keep


def diffusion_errors(learned: np.ndarray, true: np.ndarray, mask: np.ndarray) -> dict:
    """Relative errors ``|D_learned - D_true| / D_true`` over the centres of ``mask``.

    Parameters
    ----------
    learned, true : ndarray (P, n)
        Learned (NaN where unknown) and true diffusion; ``true > 0`` on ``mask``.
    mask : ndarray (P,) of bool
        Centres to compare (e.g. :func:`interior_centres` and covered).

    Returns
    -------
    dict
        ``median`` (over centres and coordinates), ``median_per_coordinate`` (n,),
        ``bias`` (median signed relative error), ``p90``, ``n_centres`` (compared) and
        ``n_unknown`` (centres of ``mask`` with a NaN estimate, left out of the rest).
    """
    learned, true = np.asarray(learned, dtype=float), np.asarray(true, dtype=float)
    mask = np.asarray(mask, dtype=bool)
    if learned.shape != true.shape or mask.shape != learned.shape[:1]:
        raise InputError(
            f"learned {learned.shape}, true {true.shape}, mask {mask.shape}; expected (P, n), "
            "(P, n), (P,)"
        )
    if np.any(true[mask] <= 0):
        raise InputError("true diffusion is 0 at a compared centre; a relative error needs D > 0")
    known = mask & np.all(np.isfinite(learned), axis=1)
    rel = (learned[known] - true[known]) / true[known]
    if rel.size == 0:
        raise InputError("no compared centre has a learned diffusion")
    return {
        "median": float(np.median(np.abs(rel))),
        "median_per_coordinate": np.median(np.abs(rel), axis=0).tolist(),
        "bias": float(np.median(rel)),
        "p90": float(np.quantile(np.abs(rel), 0.9)),
        "n_centres": int(known.sum()),
        "n_unknown": int((mask & ~known).sum()),
    }
