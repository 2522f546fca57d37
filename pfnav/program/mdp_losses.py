"""Loss budgets in policy iteration: the multipliers of the collision and the leak rows.

On the chain the obstacles' centres are absorbing, and mass moved out through a face
leaves: both are counted (:mod:`pfnav.program.problem`, ``collision`` and the outflows).
With process noise in the program (``noise`` / ``diffusion`` of
:func:`pfnav.program.problem.build_problem`) the absorbed mass *is* the probability that a
vehicle started from h0 enters an (inflated) obstacle before the target, and the mass out
through the faces the exit probability; for the forward-only car it is the mass whose
spread the car cannot take back. A budget on either is the linear row

    lost_i(v, w) = c_i0 . v + sum_b c_ib . w_b  <=  epsilon_i * mass            (1)

(``c_i0``, ``c_ib``: the mass lost that way per unit of ``v`` and of each flux; ``i`` =
collision, leak). The row couples the centres, so policy iteration cannot state it per
centre; a multiplier ``mu_i >= 0`` turns it into a charge ``mu_i / mass`` per unit of lost
mass, a running cost linear in the rates (the same as ``loss_penalty``), which *is* an MDP:
:func:`pfnav.program.mdp.solve_policy_iteration` solves it, with its own search for the gamma
row's multiplier inside.

:func:`solve_loss_budgets` searches ``mu_i`` for every row that can bind (``0 < epsilon_i <
1``; a zero budget removes the moves, a budget of 1 never binds): ``lost_i(mu_i)`` does not
increase with ``mu_i`` (it is minus a supergradient of the concave dual function), so a
bracket ``mu_lo < mu_hi`` with ``lost_i > epsilon_i`` at the low end and ``<=`` at the high
end is narrowed by alternating secant and bisection steps. Where the best policy switches,
``lost_i`` jumps and the optimum mixes the bracket's two points (both meet the other rows,
and the program is linear in ``v, w`` with a jointly convex cost), which is returned. With
both rows the leak row's search is inside the collision row's: each charged solve of the
outer search is an inner search, whose point meets the inner row, so the outer mixture
meets both. Weak duality gives the certificate: for every ``mu_i`` the charged solve's
bound less ``mu_i epsilon_i`` is a lower bound of the budgeted optimum, and the search stops
when the mixture's objective is within ``gap_rtol`` of the best such bound. Each charged
solve starts from the last one's policy and gamma multiplier
(:class:`pfnav.program.mdp_warm.WarmStart`).

The smallest gamma (:func:`minimum_gamma_collision`) searches the collision row alone; a leak
budget below 1 keeps :func:`pfnav.program.mdp.minimum_gamma_pi`'s charge there.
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
    on_active,
    solve_policy_iteration,
)
from pfnav.program.mdp_car import BUDGET_RTOL, LOSS_KINDS
from pfnav.program.mdp_warm import WarmStart

#: factor by which the high end of the multiplier's bracket grows until the budget holds
GROWTH = 10.0
#: growth steps before the budget is declared out of reach
MAX_GROWTH = 40
#: the result's field holding each row's multiplier (rows in the order of ``LOSS_KINDS``)
MULTIPLIER_FIELDS = ("collision_multiplier", "leak_multiplier")
COLLISION, LEAK = 0, 1


def loss_rates(mdp: ChainMDP, row: int) -> tuple[np.ndarray, np.ndarray]:
    """Mass lost by row ``row`` (0: into the blocked centres, 1: out through the faces) per
    unit of ``v`` ``(n,)`` and of each block's flux ``(n_blocks, n)`` on the MDP's centres."""
    return mdp.losses[row, 0], mdp.losses[row, 1:]


def charged(mdp: ChainMDP, multiplier: float, row: int = COLLISION) -> ChainMDP:
    """``mdp`` with the mass lost by ``row`` charged ``multiplier / mass`` per unit more, and
    that row's budget left to the caller (``budgets[row] = 0``: not checked again)."""
    mass = float(mdp.m.sum())
    drift, blocks = loss_rates(mdp, row)
    loss_rate = np.zeros_like(blocks) if mdp.loss_rate is None else mdp.loss_rate
    budgets = list(mdp.budgets)
    budgets[row] = 0.0
    return mdp.costed(
        base=mdp.base + multiplier / mass * drift,
        loss_rate=loss_rate + multiplier / mass * blocks,
        budgets=tuple(budgets),
    )


def lost(mdp: ChainMDP, point: ProgramPoint, row: int = COLLISION) -> float:
    """The fraction of the mass that ``point`` loses by ``row``: (1) / mass."""
    drift, blocks = loss_rates(mdp, row)
    out = drift @ point.v + np.einsum("bk,bk->", blocks, point.fluxes)
    return float(out / mdp.m.sum())


@dataclass(frozen=True)
class _Charged:
    """One charged solve: its result, its point on the MDP's centres, the fraction it
    loses by the searched row and the lower bound it gives on the budgeted optimum."""

    multiplier: float
    result: PolicyIterationResult
    point: ProgramPoint | None
    lost: float
    bound: float

    @property
    def solved(self) -> bool:
        """The charged solve converged to a point."""
        return self.point is not None and self.result.status == "optimal"

    @property
    def broke(self) -> bool:
        """The charged solve gave a point but did not converge (its result is returned as
        it is; a solve without a point, an infeasible charge, is not that)."""
        return self.point is not None and not self.solved


def binding_rows(mdp: ChainMDP) -> list[int]:
    """The loss rows (1) that can bind: budget strictly between 0 and 1, the collision row
    first (the outer search)."""
    if mdp.losses is None:
        return []
    return [i for i in (COLLISION, LEAK) if 0 < mdp.budgets[i] < 1]


def solve_loss_budgets(
    problem, gamma_bound: float | None, options: dict | None = None, warm=None
) -> PolicyIterationResult:
    """The chain's program with its loss rows (1) by policy iteration (module docstring);
    ``gamma_bound``, ``options`` and ``warm`` (the first charged solve's start, a
    :class:`pfnav.program.mdp_warm.WarmStart`) as for
    :func:`pfnav.program.mdp.solve_policy_iteration`.

    Where no row can bind (zero budgets, which remove the moves, or budgets of 1) or none
    binds at ``mu = 0`` the result is :func:`pfnav.program.mdp.solve_policy_iteration`'s,
    unchanged. Otherwise the point returned meets every binding row with equality (a
    mixture of the bracket's two points), its ``value`` and ``rates`` are the policy of the
    bracket's feasible end (the one :class:`pfnav.control.feedback.ValueFeedback` follows),
    and ``collision_multiplier`` / ``leak_multiplier`` are that end's ``mu``. Status
    ``infeasible`` when no charge brings the lost mass within a budget (h0 lies where the
    noise alone carries more than ``epsilon`` into an obstacle).
    """
    base = chain_mdp(problem)

    def solve_rows(mdp: ChainMDP, rows: list[int], warm: WarmStart | None):
        if not rows:
            return solve_policy_iteration(problem, gamma_bound, options, warm=warm, mdp=mdp)
        row, inner = rows[0], rows[1:]

        def solve_charged(multiplier, previous):
            start = warm if previous is None else warm_start(previous)
            return solve_rows(charged(mdp, multiplier, row), inner, start)

        # the objective of this level's MDP: an inner search's point is priced with the
        # outer rows' charges, which its bound includes. An inner search starts round the
        # multiplier of the outer search's last step
        mu0 = 0.0 if warm is None else float(warm.loss_multipliers[row])
        return search_multiplier(
            base, mdp.budgets[row], solve_charged, base_cost(mdp), options, row, mu0
        )

    return solve_rows(base, binding_rows(base), warm)


def warm_start(res: PolicyIterationResult) -> WarmStart | None:
    """An earlier charged solve as the next one's start (its policy and gamma multiplier)."""
    if res.rates is None or res.status != "optimal":
        return None
    return WarmStart(res.rates, res.multiplier, (res.collision_multiplier, res.leak_multiplier))


def minimum_gamma_collision(
    problem, options: dict | None = None, start=None
) -> PolicyIterationResult:
    """The smallest ``d2 v`` under the collision row (1): :func:`pfnav.program.mdp.minimum_gamma_pi`
    (the linear MDP) with the search of :func:`solve_loss_budgets` for the row's
    multiplier (``objective`` of the result is the smallest gamma). ``start``: rates
    ``(n_blocks, n_active)`` the first iteration starts from (the optimum does not depend
    on it)."""
    if problem.collision_budget == 0:
        return minimum_gamma_pi(problem, options, start)
    base = replace(chain_mdp(problem), loss_rate=None)
    mass = float(base.m.sum())
    drift, blocks = loss_rates(base, COLLISION)

    def solve_charged(multiplier, previous):
        charge = (multiplier / mass * drift, multiplier / mass * blocks)
        first = start if previous is None or previous.rates is None else previous.rates
        return minimum_gamma_pi(problem, options, start=first, charge=charge)

    def traversability(point: ProgramPoint) -> float:
        return base.gamma_of(point.v, point.fluxes)

    return search_multiplier(base, problem.collision_budget, solve_charged, traversability, options)


def base_cost(mdp: ChainMDP):
    """The program's objective of a point (:meth:`pfnav.program.mdp.ProgramPoint.cost`)."""
    return lambda point: point.cost(mdp)


def search_multiplier(
    base: ChainMDP,
    eps: float,
    solve_charged,
    objective,
    options: dict | None,
    row: int = COLLISION,
    start: float = 0.0,
) -> PolicyIterationResult:
    """The search of :func:`solve_loss_budgets` for the multiplier of loss row ``row``.

    ``solve_charged(mu, previous)`` solves the MDP with the mass lost by ``row`` charged
    ``mu`` per unit fraction (a :class:`pfnav.program.mdp.PolicyIterationResult` on
    ``base``'s problem, whose ``dual_bound`` bounds ``objective + mu lost`` from below),
    starting from ``previous`` (the last charged solve's result, None for the first);
    ``objective(point)`` is the objective of a :class:`pfnav.program.mdp.ProgramPoint` on
    ``base``'s centres. ``start``: an earlier search's multiplier (> 0: the bracket is
    looked for round it, :data:`WARM_STEP`, instead of from ``mu = 0``).

    The dual ``g(mu) = bound(mu) - mu eps`` is concave with supergradient ``lost(mu) -
    eps``; inside the bracket a step goes to where the tangents at its two ends meet (the
    maximiser of the bracket's two-piece model of ``g``; the dual is piecewise linear where
    the policy switches, so that point is the kink once the bracket holds the two pieces
    next to it), every other step to the bracket's middle.
    """
    opts = check_options(options)
    t0 = time.perf_counter()
    its = 0
    last: PolicyIterationResult | None = None

    def at(multiplier: float) -> _Charged:
        nonlocal its, last
        res = solve_charged(multiplier, last)
        its += res.iterations
        if res.v is None:
            return _Charged(multiplier, res, None, np.inf, -np.inf)
        last = res
        fluxes = np.stack([f[base.keep] for f in res.fluxes])
        point = ProgramPoint(res.v[base.keep], fluxes)
        bound = res.dual_bound - multiplier * eps if res.status == "optimal" else -np.inf
        return _Charged(multiplier, res, point, lost(base, point, row), bound)

    def finish(status, point, hi: _Charged, best: float, steps: int):
        cost = objective(point)
        res = hi.result
        timings = {**res.timings, "solve": time.perf_counter() - t0}
        timings[f"{LOSS_KINDS[row]}_steps"] = steps
        return replace(
            res,
            status=status,
            objective=cost,
            v=on_active(base, point.v),
            fluxes=[on_active(base, f) for f in point.fluxes],
            dual_bound=float(best),
            gap=cost - float(best),
            iterations=its,
            timings=timings,
            **{MULTIPLIER_FIELDS[row]: float(hi.multiplier)},
        )

    found = _bracket(at, eps, float(start))
    if isinstance(found, PolicyIterationResult):
        return replace(found, iterations=its)
    lo, hi, best, steps = found
    if lo is None:  # the budget does not bind
        return hi.result
    use_tangents = True
    while True:
        theta = (eps - hi.lost) / (lo.lost - hi.lost)  # weight of the low end
        point = lo.point.mix(hi.point, theta)
        cost = objective(point)
        if cost - best <= opts["gap_rtol"] * abs(cost):
            return finish("optimal", point, hi, best, steps)
        if steps >= opts["max_multiplier_steps"]:
            return finish("user_limit", point, hi, best, steps)
        trial = 0.5 * (lo.multiplier + hi.multiplier)
        if use_tangents:
            slope_lo, slope_hi = lo.lost - eps, hi.lost - eps  # > 0, <= 0
            meet = (hi.bound - lo.bound + slope_lo * lo.multiplier - slope_hi * hi.multiplier) / (
                slope_lo - slope_hi
            )
            if lo.multiplier < meet < hi.multiplier:
                trial = meet
        use_tangents = not use_tangents
        if not (lo.multiplier < trial < hi.multiplier):
            return finish("optimal_inaccurate", point, hi, best, steps)
        mid = at(trial)
        steps += 1
        if not mid.solved:
            return finish("user_limit", point, hi, best, steps)
        best = max(best, mid.bound)
        if mid.lost <= eps:
            hi = mid
        else:
            lo = mid


#: the first bracket round an earlier multiplier: ``mu (1 +- WARM_STEP)``, each further
#: step GROWTH x as far in log (as :mod:`pfnav.program.mdp_warm` does for the gamma row)
WARM_STEP = 1e-2


def _bracket(at, eps: float, start: float):
    """``(lo, hi, best bound, steps)``: charged solves with ``lost > eps`` at ``lo`` and
    ``<= eps`` at ``hi`` (``lo`` None: ``mu = 0`` meets the budget, ``hi`` its solve), or a
    :class:`pfnav.program.mdp.PolicyIterationResult` to return as it is (a failed solve,
    or ``infeasible`` when no charge meets the budget)."""

    def infeasible(trial):
        return replace(trial.result, status="infeasible", objective=np.inf, v=None, fluxes=None)

    steps, best = 0, -np.inf
    if start > 0:  # round an earlier multiplier: widen on the side the first solve falls
        first = at(start)
        steps += 1
        if not first.solved:
            return first.result
        best = first.bound
        meets = first.lost <= eps
        step, last = np.log1p(WARM_STEP), first
        while steps <= MAX_GROWTH:
            mu = start * (np.exp(-step) if meets else np.exp(step))
            trial = at(mu)
            steps += 1
            if trial.broke:
                return trial.result
            best = max(best, trial.bound)
            if meets and trial.point is not None and trial.lost > eps:
                return trial, last, best, steps
            if not meets and trial.point is not None and trial.lost <= eps:
                return last, trial, best, steps
            last, step = trial, step * GROWTH
            if meets and mu < start * 1e-6:
                break  # fall back to mu = 0 below
        if not meets:
            return infeasible(last)
    lo = at(0.0)
    steps += 1
    if not lo.solved:
        return lo.result
    best = max(best, lo.bound)
    if lo.lost <= eps * (1 + BUDGET_RTOL):
        return None, lo, best, steps
    # the charge per unit of lost fraction that outweighs the whole trip's cost
    mu = max(abs(lo.result.objective), 1e-12)
    while True:
        hi = at(mu)
        steps += 1
        if hi.broke:
            return hi.result
        best = max(best, hi.bound)
        if hi.point is not None and hi.lost <= eps:
            return lo, hi, best, steps
        if steps > MAX_GROWTH:
            return infeasible(lo)
        lo, mu = hi, mu * GROWTH
