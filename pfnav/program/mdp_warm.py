"""Warm starts of the policy iteration of :mod:`pfnav.program.mdp`: an earlier solve's policy as the
first policy (:func:`start_policy`) and a bracket of the gamma row's multiplier round the
earlier one (:func:`warm_bracket`).

After a small change of the program (a tile of the map, an obstacle cell, a new start) the
optimal policy and multiplier move little: starting from them, policy iteration needs a few
sparse LUs instead of the dozens of a search from ``lambda = 0``. Neither changes the
optimum the search converges to (it stops on the same duality gap); the warm start is only
where it begins.

A policy is a valid start only where it is *proper* (every centre reaches the sink under it,
so ``G(a)`` is invertible). The earlier policy loses that where the program changed (a move
into a new obstacle is no longer allowed, a centre of the old sink had no action):
:func:`start_policy` keeps it on the centres from which it still reaches the sink and gives
the others the proper moves of :func:`pfnav.program.chain_mdp.initial_policy`, and reports how many.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pfnav.errors import InputError
from pfnav.program.mdp_graph import leaves_chain, moves_to

#: the first bracket round the earlier multiplier: ``lambda (1 +- WARM_STEP)``; each further
#: step widens the log-distance 4x (1.001, 1.004, 1.016, 1.066, 1.29, 2.8, 60, ...)
WARM_STEP = 1e-3
WIDEN = 4.0
#: the search widens up to this factor over the earlier multiplier (the cold search's
#: 10^60) and down to this factor below it before it tries ``lambda = 0``
MAX_FACTOR = 1e60
MIN_FACTOR = 1e-6


@dataclass(frozen=True)
class WarmStart:
    """An earlier solve to start from.

    Attributes
    ----------
    rates : ndarray (n_blocks, n_active) or None
        Its policy's rates on the active centres of the program being solved (0 where it
        had none); None: start from :func:`pfnav.program.chain_mdp.initial_policy` (the multiplier only).
    multiplier : float
        Its gamma row's multiplier (>= 0; 0: the row did not bind).
    loss_multipliers : tuple of float
        Its collision and leak rows' multipliers (:mod:`pfnav.program.mdp_losses`; 0: the
        row did not bind), where the searches of those rows start.
    """

    rates: np.ndarray
    multiplier: float
    loss_multipliers: tuple = (0.0, 0.0)


@dataclass(frozen=True)
class StartPolicy:
    """A proper first policy on an MDP: ``rates`` ``(n_blocks, n)`` and ``reset``, the number
    of centres whose earlier action was replaced by :func:`pfnav.program.chain_mdp.initial_policy`'s."""

    rates: np.ndarray
    reset: int


def proper_centres(mdp, rates: np.ndarray) -> np.ndarray:
    """Centres from which the sink is reached under ``rates`` (and the drift), ``(n,)``: in
    a finite chain a path to the sink from every centre means absorption with probability
    one, so the policy is proper where this holds everywhere."""
    gens = [mdp.drift, *mdp.blocks]
    usable = [np.ones(mdp.n, dtype=bool), *(rates > 0)]
    sources = np.any([leaves_chain(g) & u for g, u in zip(gens, usable, strict=True)], axis=0)
    return np.isfinite(moves_to(gens, usable, sources))


def start_policy(mdp, rates, initial: np.ndarray) -> StartPolicy:
    """The earlier policy ``rates`` ``(n_blocks, n_active)`` as a proper first policy of
    ``mdp`` (module docstring); ``initial`` is the proper policy to patch with and to use
    for None (:func:`pfnav.program.chain_mdp.initial_policy`, passed in by the solver). Raises
    :class:`InputError` for rates of the wrong shape or outside the controls' bounds."""
    if rates is None:
        return StartPolicy(initial, mdp.n)
    rates = np.asarray(rates, dtype=float)
    expected = (len(mdp.blocks), mdp.n_active)
    if rates.shape != expected:
        raise InputError(
            f"warm-start rates of shape {rates.shape}; expected {expected} (blocks x active "
            "centres of the program being solved)"
        )
    if not np.all(np.isfinite(rates) & (rates >= 0)):
        raise InputError("warm-start rates with negative or non-finite values; expected rates >= 0")
    out = np.where(mdp.allowed, rates[:, mdp.keep], 0.0)
    bound = mdp.control_bound[mdp.block_control][:, None] * (1 + 1e-9)
    if np.any(out > bound):
        raise InputError(
            f"warm-start rates up to {float(out.max()):g} above the control bounds "
            f"{mdp.control_bound.tolist()}; expected a policy of this program's controls"
        )
    proper = proper_centres(mdp, out)
    if proper.all():
        return StartPolicy(out, 0)
    first = initial
    out[:, ~proper] = first[:, ~proper]
    if not proper_centres(mdp, out).all():  # not expected (module docstring): start afresh
        return StartPolicy(first, mdp.n)
    return StartPolicy(out, int((~proper).sum()))


@dataclass(frozen=True)
class Bracket:
    """What :func:`warm_bracket` found.

    ``exit`` is None for a bracket ``lo < hi`` (``d2 v > gamma`` at ``lo``, ``<=`` at
    ``hi``), ``"unbound"`` when ``lambda = 0`` is feasible (``pv_lo``: its policy),
    ``"user_limit"`` when a policy iteration did not converge (``pv_hi``) and
    ``"too_small"`` when the multiplier grew :data:`MAX_WIDENING` decades (``hi``, ``pv_hi``).
    """

    exit: str | None
    lo: float = 0.0
    phi_lo: float = np.nan
    pv_lo: object = None
    res_lo: float = np.nan
    hi: float = 0.0
    phi_hi: float = np.nan
    pv_hi: object = None
    res_hi: float = np.nan


def warm_bracket(measure, start: StartPolicy, multiplier: float, gamma_bound: float) -> Bracket:
    """A bracket of the multiplier round ``multiplier`` for ``d2 v <= gamma_bound``.

    ``measure(lam, start)`` -> ``(policy, residual, converged, d2 v)`` is the policy
    iteration at ``lam`` from ``start`` (an object with ``rates``) that also keeps the best
    Lagrangian bound (:func:`pfnav.program.mdp.solve_policy_iteration`). First ``lambda (1 +
    WARM_STEP)``; then, from the side it falls on, steps of growing log-distance
    (:data:`WIDEN`) up while it is infeasible or down while it is feasible (and ``lambda =
    0`` below :data:`MIN_FACTOR`), each from the last policy.
    """
    lam0 = float(multiplier)
    if not (np.isfinite(lam0) and lam0 > 0):  # the row did not bind: try lambda = 0 first
        pv0, res0, ok, phi0 = measure(0.0, start)
        if not ok:
            return Bracket("user_limit", hi=0.0, pv_hi=pv0, res_hi=res0)
        if phi0 <= gamma_bound:
            return Bracket("unbound", pv_lo=pv0, res_lo=res0)
        lam0 = max(float(pv0.running @ pv0.v), 1e-300) / phi0
        start = pv0
    step = np.log1p(WARM_STEP)
    pv, res, ok, phi = measure(lam0 * np.exp(step), start)
    if not ok:
        return Bracket("user_limit", hi=lam0 * np.exp(step), pv_hi=pv, res_hi=res)
    up = phi > gamma_bound  # infeasible: the multiplier must grow
    last = (lam0 * np.exp(step), phi, pv, res)
    while True:
        step *= WIDEN
        factor = np.exp(step) if up else np.exp(-step)
        if up and factor > MAX_FACTOR:
            return Bracket("too_small", hi=last[0], pv_hi=last[2], res_hi=last[3])
        lam = lam0 * factor if factor >= MIN_FACTOR else 0.0
        pv, res, ok, phi = measure(lam, last[2])
        if not ok:
            return Bracket("user_limit", hi=lam, pv_hi=pv, res_hi=res)
        if up and phi <= gamma_bound:
            return Bracket(None, *last, lam, phi, pv, res)
        if not up and phi > gamma_bound:
            return Bracket(None, lam, phi, pv, res, *last)
        if lam == 0.0:  # feasible at lambda = 0: the row does not bind
            return Bracket("unbound", pv_lo=pv, res_lo=res)
        last = (lam, phi, pv, res)
