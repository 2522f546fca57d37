"""The upwind chain learned from logged transitions: coverage, local-regression velocities,
and the centres without data kept out of the chain.

Logged drives (:mod:`pfnav.learning.data`) do not sample every centre as designed snapshots
do: centres with too little data (:func:`pfnav.learning.data.coverage`) are unknown. Until
the program takes a mask, they are kept out inside the chain
(:func:`pfnav.learning.markov.keep_out`): an unknown centre has no moves of its own, and a
move *into* it leaves the chain like a move across a face of X, so the program counts it as
lost mass. The chain itself is :func:`pfnav.learning.markov.upwind_chain`, the one the
designed data's :class:`pfnav.learning.markov.UpwindMarkovEstimator` builds.
"""

from __future__ import annotations

import time

import numpy as np

from pfnav.learning.basis import GaussianRBFGrid
from pfnav.learning.data import (
    Coverage,
    Transitions,
    coverage,
    diffusion_from_transitions,
    local_affine_velocities,
)
from pfnav.learning.diffusion import diffusion_generator
from pfnav.learning.markov import MarkovGenerators, upwind_chain


def upwind_from_transitions(
    basis: GaussianRBFGrid,
    transitions: Transitions,
    bandwidth: float,
    stencil: str = "diagonal",
    min_samples: float = 10.0,
    diffusion: bool = False,
) -> tuple[MarkovGenerators, Coverage]:
    """Transitions -> coverage -> local-regression velocities -> upwind chain.

    Parameters
    ----------
    basis : GaussianRBFGrid
        ``P`` centres.
    transitions : Transitions
        Logged ``(x, u, x')``, ``N`` of them.
    bandwidth : float
        Width of the regression's kernel window in units of sigma.
    stencil : {"diagonal", "axis"}
        Moves of the chain (:func:`pfnav.learning.markov.upwind_generator`).
    min_samples : float
        Effective samples a centre needs to be covered (:func:`pfnav.learning.data.coverage`).
    diffusion : bool
        Add the per-centre diffusion ``(P, n)`` learned from the residuals
        (:func:`pfnav.learning.data.diffusion_from_transitions`) to the drift generator
        (:func:`pfnav.learning.diffusion.diffusion_generator`); a covered centre whose
        window cannot determine it is kept out as unknown too (``no_diffusion_centres``).

    Returns
    -------
    (MarkovGenerators, Coverage)
        The chain (uncovered centres with velocity 0 in every flow, kept out) and the
        coverage it was learned with.
    """
    t0 = time.perf_counter()
    cov = coverage(basis, transitions, bandwidth, min_samples=min_samples)
    vel = local_affine_velocities(basis, transitions, bandwidth, covered=cov.covered)
    vel = np.where(cov.covered[None, :, None], vel, 0.0)
    added, notes = None, {}
    unknown = ~cov.covered
    if diffusion:
        dcoef = diffusion_from_transitions(basis, transitions, bandwidth, covered=cov.covered)
        # a covered window that cannot determine the residuals' regression is unknown too
        no_diffusion = cov.covered & ~np.all(np.isfinite(dcoef), axis=1)
        unknown = unknown | no_diffusion
        dcoef = np.where(unknown[:, None], 0.0, dcoef)
        added = diffusion_generator(basis, dcoef)
        notes["median_diffusion"] = np.median(dcoef[~unknown], axis=0).tolist()
        notes["no_diffusion_centres"] = int(no_diffusion.sum())
    dt = float(np.median(transitions.dt))
    model = upwind_chain(
        basis, vel, stencil, dt, t0, added_drift=added, unknown=unknown, notes=notes
    )
    return model, cov
