"""A collision-probability budget in policy iteration: the multiplier of the collision row.

On the chain the obstacles' centres are absorbing: mass the chain moves into them leaves
it and is counted (:mod:`pfnav.program.problem`, ``collision``). With process noise in the program
(``noise`` / ``diffusion`` of :func:`pfnav.program.problem.build_problem`, the generator of
:func:`pfnav.learning.diffusion.diffusion_generator` added to the drift) that absorbed mass *is*
the probability that a vehicle started from h0 enters an (inflated) obstacle before the
target, and the budget ``P(hit) <= epsilon`` is the linear row

    collided(v, w) = c_0 . v + sum_b c_b . w_b  <=  epsilon * mass            (1)

(``c_0``, ``c_b``: the inflow into the blocked centres per unit of ``v`` and of each
flux). The row couples the centres, so policy iteration cannot state it per centre; a
multiplier ``mu >= 0`` turns it into a charge ``mu / mass`` per unit of collided mass, a
running cost linear in the rates (the same as ``loss_penalty``), which *is* an MDP:
:func:`pfnav.program.mdp.solve_policy_iteration` solves it, with its own search for the gamma
row's multiplier inside.

:func:`solve_collision_budget` searches ``mu``: ``collided(mu)`` does not increase with
``mu`` (it is minus a supergradient of the concave dual function), so a bracket ``mu_lo <
mu_hi`` with ``collided > epsilon`` at the low end and ``<=`` at the high end is narrowed
by alternating secant and bisection steps. Where the best policy switches, ``collided``
jumps and the optimum mixes the bracket's two points (both meet the other rows, and the
program is linear in ``v, w`` with a jointly convex cost), which is returned. Weak
duality gives the certificate: for every ``mu`` the charged solve's bound less ``mu
epsilon`` is a lower bound of the budgeted optimum, and the search stops when the
mixture's objective is within ``gap_rtol`` of the best such bound.

The leak budget (mass out through the faces, the exit probability) is a row of the conic
path; here it keeps :mod:`pfnav.program.mdp_car`'s treatment (charged ``loss_penalty``, checked at
the point returned, refused by name where it binds).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, replace

import numpy as np

from pfnav.program.chain_mdp import ChainMDP, chain_mdp
from pfnav.program.mdp import (
    PolicyIterationResult,
    ProgramPoint,
    check_options,
    minimum_gamma_pi,
    solve_policy_iteration,
)
from pfnav.program.mdp_car import BUDGET_RTOL

#: factor by which the high end of the multiplier's bracket grows until the budget holds
GROWTH = 10.0
#: growth steps before the budget is declared out of reach
MAX_GROWTH = 40


def collision_rates(mdp: ChainMDP) -> tuple[np.ndarray, np.ndarray]:
    """Mass that enters the blocked centres per unit of ``v`` ``(n,)`` and of each block's
    flux ``(n_blocks, n)`` on the MDP's centres (row 1 of ``mdp.losses``' first axis)."""
    return mdp.losses[0, 0], mdp.losses[0, 1:]


def charged(mdp: ChainMDP, multiplier: float) -> ChainMDP:
    """``mdp`` with the collided mass charged ``multiplier / mass`` per unit more, and its
    collision budget left to the caller (``budgets[0] = 0``: not checked again)."""
    mass = float(mdp.m.sum())
    drift, blocks = collision_rates(mdp)
    loss_rate = np.zeros_like(blocks) if mdp.loss_rate is None else mdp.loss_rate
    return replace(
        mdp,
        base=mdp.base + multiplier / mass * drift,
        loss_rate=loss_rate + multiplier / mass * blocks,
        budgets=(0.0, mdp.budgets[1]),
    )


def collided(mdp: ChainMDP, point: ProgramPoint) -> float:
    """The fraction of the mass that ``point`` moves into the blocked centres: (1) / mass."""
    drift, blocks = collision_rates(mdp)
    lost = drift @ point.v + np.einsum("bk,bk->", blocks, point.fluxes)
    return float(lost / mdp.m.sum())


@dataclass(frozen=True)
class _Charged:
    """One charged solve: its result, its point on the MDP's centres, the fraction it
    collides and the lower bound it gives on the budgeted optimum."""

    multiplier: float
    result: PolicyIterationResult
    point: ProgramPoint | None
    collided: float
    bound: float


def solve_collision_budget(
    problem, gamma_bound: float | None, options: dict | None = None
) -> PolicyIterationResult:
    """The chain's program with its collision row (1) by policy iteration (module
    docstring); ``gamma_bound`` and ``options`` as for
    :func:`pfnav.program.mdp.solve_policy_iteration`.

    Where the budget is 0 (the moves into obstacles removed) or does not bind at ``mu =
    0`` the result is :func:`pfnav.program.mdp.solve_policy_iteration`'s, unchanged. Otherwise
    the point returned meets (1) with equality (a mixture of the bracket's two points), its
    ``value`` and ``rates`` are the policy of the bracket's feasible end (the one
    :class:`pfnav.control.feedback.ValueFeedback` follows) and ``collision_multiplier`` is that
    end's ``mu``. Status ``infeasible`` when no charge brings the collided mass within the
    budget (h0 lies where the noise alone carries more than ``epsilon`` into an obstacle).
    """
    base = chain_mdp(problem)
    if problem.collision_budget == 0:
        return solve_policy_iteration(problem, gamma_bound, options, mdp=base)

    def solve_charged(multiplier):
        return solve_policy_iteration(problem, gamma_bound, options, mdp=charged(base, multiplier))

    return search_multiplier(
        base, problem.collision_budget, solve_charged, base_cost(base), options
    )


def minimum_gamma_collision(problem, options: dict | None = None) -> PolicyIterationResult:
    """The smallest ``d2 v`` under the collision row (1): :func:`pfnav.program.mdp.minimum_gamma_pi`
    (the linear MDP) with the search of :func:`solve_collision_budget` for the row's
    multiplier (``objective`` of the result is the smallest gamma)."""
    if problem.collision_budget == 0:
        return minimum_gamma_pi(problem, options)
    base = replace(chain_mdp(problem), loss_rate=None)
    mass = float(base.m.sum())
    drift, blocks = collision_rates(base)

    def solve_charged(multiplier):
        charge = (multiplier / mass * drift, multiplier / mass * blocks)
        return minimum_gamma_pi(problem, options, charge=charge)

    def traversability(point: ProgramPoint) -> float:
        return base.gamma_of(point.v, point.fluxes)

    return search_multiplier(base, problem.collision_budget, solve_charged, traversability, options)


def base_cost(mdp: ChainMDP):
    """The program's objective of a point (:meth:`pfnav.program.mdp.ProgramPoint.cost`)."""
    return lambda point: point.cost(mdp)


def search_multiplier(
    base: ChainMDP, eps: float, solve_charged, objective, options: dict | None
) -> PolicyIterationResult:
    """The search of :func:`solve_collision_budget` for the collision row's multiplier.

    ``solve_charged(mu)`` solves the MDP with the collided mass charged ``mu`` per unit
    fraction (a :class:`pfnav.program.mdp.PolicyIterationResult` on ``base``'s problem, whose
    ``dual_bound`` bounds ``objective + mu collided`` from below); ``objective(point)`` is
    the objective of a :class:`pfnav.program.mdp.ProgramPoint` on ``base``'s centres.
    """
    opts = check_options(options)
    t0 = time.perf_counter()
    its = 0

    def at(multiplier: float) -> _Charged:
        nonlocal its
        res = solve_charged(multiplier)
        its += res.iterations
        if res.v is None:
            return _Charged(multiplier, res, None, np.inf, -np.inf)
        fluxes = np.stack([f[base.keep] for f in res.fluxes])
        point = ProgramPoint(res.v[base.keep], fluxes)
        bound = res.dual_bound - multiplier * eps if res.status == "optimal" else -np.inf
        return _Charged(multiplier, res, point, collided(base, point), bound)

    def finish(status, point, hi: _Charged, best: float, steps: int):
        cost = objective(point)
        res = hi.result
        timings = {**res.timings, "solve": time.perf_counter() - t0, "multiplier_steps": steps}
        return replace(
            res,
            status=status,
            objective=cost,
            v=_full(base, point.v),
            fluxes=[_full(base, f) for f in point.fluxes],
            dual_bound=float(best),
            gap=cost - float(best),
            iterations=its,
            timings=timings,
            collision_multiplier=float(hi.multiplier),
        )

    lo = at(0.0)
    if lo.point is None or lo.result.status != "optimal":
        return replace(lo.result, iterations=its)
    if lo.collided <= eps * (1 + BUDGET_RTOL):
        return lo.result
    best, steps = lo.bound, 1
    # the charge per unit of collided fraction that outweighs the whole trip's cost
    mu = max(abs(lo.result.objective), 1e-12)
    while True:
        hi = at(mu)
        steps += 1
        if hi.point is not None and hi.result.status != "optimal":
            return replace(hi.result, iterations=its)
        best = max(best, hi.bound)
        if hi.point is not None and hi.collided <= eps:
            break
        if steps > MAX_GROWTH:
            res = lo.result
            return replace(
                res, status="infeasible", objective=np.inf, v=None, fluxes=None, iterations=its
            )
        lo, mu = hi, mu * GROWTH
    use_secant = True
    while True:
        theta = (eps - hi.collided) / (lo.collided - hi.collided)  # weight of the low end
        point = lo.point.mix(hi.point, theta)
        cost = objective(point)
        if cost - best <= opts["gap_rtol"] * abs(cost):
            return finish("optimal", point, hi, best, steps)
        if steps >= opts["max_multiplier_steps"]:
            return finish("user_limit", point, hi, best, steps)
        trial = 0.5 * (lo.multiplier + hi.multiplier)
        if use_secant and lo.collided != hi.collided:
            secant = lo.multiplier + (lo.collided - eps) * (hi.multiplier - lo.multiplier) / (
                lo.collided - hi.collided
            )
            if lo.multiplier < secant < hi.multiplier:
                trial = secant
        use_secant = not use_secant
        if not (lo.multiplier < trial < hi.multiplier):
            return finish("optimal_inaccurate", point, hi, best, steps)
        mid = at(trial)
        steps += 1
        if mid.point is None or mid.result.status != "optimal":
            return finish("user_limit", point, hi, best, steps)
        best = max(best, mid.bound)
        if mid.collided <= eps:
            hi = mid
        else:
            lo = mid


def _full(mdp: ChainMDP, x: np.ndarray) -> np.ndarray:
    out = np.zeros(mdp.n_active)
    out[mdp.keep] = x
    return out
