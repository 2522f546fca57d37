"""The chain's navigation program as a Markov decision problem, solved by policy iteration.

On the upwind Markov chain (:mod:`pfnav.learning.markov`) with zero loss budgets the program of
:mod:`pfnav.program.problem` is a *constrained Markov decision problem*. Write every flux as a rate
times the cell time, ``w_bk = a_bk v_k`` (``a_bk >= 0`` the rate block ``b`` moves mass out
of centre ``k`` at), and ``s_jk = sum_{b of control j} a_bk``. Then ``G(a) = M0 + sum_b M_b
diag(a_b)`` is the generator of the chain under the policy ``a`` and the program reads::

    min_a   sum_k v_k r_k(a_k)           s.t.  -G(a) v = m,   d2 v <= gamma
    r_k(a) = q_weight q_k + c_k sum_j R_j s_jk^2
    a_k in A = {a >= 0 : s_j <= L_j, |s|_2 <= L}     (box, optional speed bound)

(``c_k sum_j R_j s_jk^2 v_k`` is the program's ``c_k sum_j R_j w_jk^2 / v_k``). With a
multiplier ``lambda >= 0`` on the gamma row it is an unconstrained MDP with running cost
``r + lambda d2``, whose value ``V`` (expected cost to go from each centre) solves the
discrete Hamilton-Jacobi-Bellman equation

    0 = min_{a in A}  r_k(a) + lambda d2_k + (G(a)^T V)_k        for every centre k.

:func:`solve_policy_iteration` solves it by Howard's policy iteration: *evaluate* a policy (one
sparse LU of ``G(a)``: ``G(a)^T V = -(r + lambda d2)``, and the primal ``G(a) v = -m`` with the
same factors), *improve* it centre by centre (the minimum over ``A`` has a closed form:
one block per control, ``s_j = clip(-e_j / (2 (c_k R_j + mu)), 0, L_j)`` with ``mu`` the speed
bound's multiplier found by bisection), repeat. The multiplier is found by a safeguarded
secant search on ``d2 v(lambda) = gamma`` (``d2 v`` decreases with ``lambda``), each step
warm-started from the last policy. The smallest feasible gamma (:func:`minimum_gamma_pi`) is
the same iteration with ``r = d2`` and no quadratic term (a linear MDP).

Certificate: by weak duality ``m^T V_lambda - lambda gamma`` is a lower bound of the
program's optimum whenever ``V_lambda`` solves the HJB equation, so every solve reports
``dual_bound`` and ``gap`` (objective minus bound) beside the Bellman residual. Each step
costs one sparse LU of a ``P x P`` matrix with ~5 non-zeros per column, against Clarabel's
KKT system of ~18 ``P`` unknowns.

The Dubins car's curvature cone ``C |w2| <= w1`` is per centre too (``C (a_2+ + a_2-) <=
a_1+``); its improvement step and its lost mass (a positive loss budget: the moves that
lose mass stay, charged ``loss_penalty`` per unit) are :mod:`pfnav.program.mdp_car`'s. The
loss budget rows couple the centres: :func:`solve_policy_iteration` checks its point
against them, and :mod:`pfnav.program.mdp_losses` solves a row that binds by the search
for its multiplier.

The gamma row per distance (``traversability_per='distance'``,
:mod:`pfnav.program.gamma_row`) adds ``sum_b gamma_flux_b w_b`` to ``d2 v``: at a
multiplier ``lambda`` a running cost ``lambda gamma_flux_b`` per unit rate of the speed's
blocks (:meth:`pfnav.program.chain_mdp.ChainMDP.priced`), the smallest gamma's running cost
at ``lambda = 1``.

What is not an MDP is refused with :class:`pfnav.errors.InputError` (use the conic path): a
Galerkin model (no cell accounting), the curvature cone with a speed bound, and
no-approach rows that can bind. A no-approach row is dropped only when it is
implied by the rest (its drift coefficient <= 0 and every flux it could bind has been
removed by a zero budget or has a coefficient <= 0).

Centres from which no allowed move leads to the sink hold no mass in any feasible point; the
solver drops them (and every move into them) and reports the program infeasible when h0 has
mass there.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, replace

import numpy as np
import scipy.sparse.linalg as spla

from pfnav.errors import InputError
from pfnav.program import mdp_car
from pfnav.program.chain_mdp import ChainMDP, best_rates, chain_mdp, initial_policy
from pfnav.program.mdp_warm import start_policy, warm_bracket

#: options of :func:`solve_policy_iteration` (``program.solver_options`` with
#: ``via: policy_iteration``) and their defaults
OPTIONS = {
    "max_iter": 200,  # policy iterations per multiplier (and for the smallest-gamma MDP)
    "bellman_rtol": 1e-10,  # stop when the HJB residual x expected time <= this x objective
    "gap_rtol": 1e-8,  # the multiplier search stops when objective - dual bound <= this x objective
    "max_multiplier_steps": 200,
    # the smallest gamma's charge per unit of lost mass under positive loss budgets, in
    # units of the proper start policy's largest cost to go (pfnav.program.mdp_car.loss_charges)
    "loss_charge": mdp_car.LOSS_CHARGE,
}
#: a coefficient below this (relative to the row's largest) counts as zero


def check_options(options: dict | None) -> dict:
    """The solver's options with defaults; unknown keys raise :class:`InputError`."""
    out = dict(OPTIONS)
    for key, value in (options or {}).items():
        if key not in OPTIONS:
            raise InputError(f"policy-iteration option {key!r}; expected one of {sorted(OPTIONS)}")
        number = isinstance(value, (int, float)) and not isinstance(value, bool)
        if not (number and np.isfinite(value) and value > 0):
            raise InputError(f"policy-iteration option {key}={value!r}; expected a positive number")
        out[key] = type(OPTIONS[key])(value)
    return out


@dataclass(frozen=True)
class PolicyIterationResult:
    """What :func:`solve_policy_iteration` returned (frozen, like ``OptimizeResult``).

    status : str           ``optimal``, ``infeasible`` or ``user_limit``
    objective : float      the program's objective at the point returned
    v : ndarray (n_active,) or None        cell times on the program's active centres
    fluxes : list of ndarray (n_active,) or None   one per flux block
    multiplier : float     lambda of the gamma row (0 when it does not bind)
    dual_bound : float     ``m^T V - lambda gamma``: a lower bound of the optimum
    gap : float            objective - dual_bound
    bellman_residual : float   largest HJB residual of the last value (per unit time)
    iterations : int       policy evaluations (sparse LUs) in all
    timings : dict         seconds: ``reach``, ``solve``
    value : ndarray (n_active,) or None
        ``V``: the expected cost to go (``r + multiplier d2``) from each active centre under
        the policy of the bracket's feasible end (the one :func:`pfnav.control.feedback.ValueFeedback`
        follows); NaN on centres the MDP dropped (no move reaches the sink)
    rates : ndarray (n_blocks, n_active) or None
        That policy's rates ``a_bk`` (0 on dropped centres)
    collision_multiplier, leak_multiplier : float
        The collision / leak budget's multiplier (:mod:`pfnav.program.mdp_losses`; 0 when it
        does not bind)
    """

    status: str
    objective: float
    v: np.ndarray | None
    fluxes: list | None
    multiplier: float
    dual_bound: float
    gap: float
    bellman_residual: float
    iterations: int
    timings: dict
    value: np.ndarray | None = None
    rates: np.ndarray | None = None
    collision_multiplier: float = 0.0
    leak_multiplier: float = 0.0


@dataclass(frozen=True)
class PolicyValue:
    """One evaluated policy: rates ``(n_blocks, n)``, value ``V``, cell times ``v``."""

    rates: np.ndarray
    value: np.ndarray
    v: np.ndarray
    running: np.ndarray


#: SuperLU's column ordering of ``G(a)``, whose rows and columns are already in
#: :attr:`pfnav.program.chain_mdp.ChainMDP.ordering`'s (minimum degree) order.
#: Measured on the last policy of a plan (idle, ms per LU, COLAMD -> NATURAL in the grid's
#: order): point 50^2 1.6 -> 0.4, 100^2 8.7 -> 2.6, 200^2 45 -> 28, 300^2 121 -> 99; car
#: 35 x 35 x 8 49 -> 27. Ordering the centres by value instead (``G(a)`` nearly
#: triangular) was 17x slower at 10^4 centres: SuperLU's pivoting fills it.
LU_ORDERING = "NATURAL"


def evaluate(
    mdp: ChainMDP, rates: np.ndarray, running_base: np.ndarray, quadratic: np.ndarray
) -> PolicyValue:
    """Value and cell times of the policy ``rates``: one sparse LU of ``G(a)`` in the
    MDP's fill-reducing order (:attr:`pfnav.program.chain_mdp.ChainMDP.ordering`,
    :data:`LU_ORDERING`)."""
    running = running_base + (quadratic * mdp.speeds(rates) ** 2).sum(axis=0)
    running = running + mdp.linear_running(rates)
    order = mdp.ordering[0]
    lu = spla.splu(mdp.generator(rates, ordered=True), permc_spec=LU_ORDERING)
    value, v = np.empty(mdp.n), np.empty(mdp.n)
    value[order] = lu.solve(-running[order], trans="T")
    v[order] = lu.solve(-mdp.m[order])
    return PolicyValue(rates, value, v, running)


def policy_iteration(
    mdp: ChainMDP,
    running_base: np.ndarray,
    quadratic: np.ndarray,
    start: np.ndarray,
    options: dict,
) -> tuple[PolicyValue, float, int, bool]:
    """Howard's iteration from the proper policy ``start``.

    A centre changes its action only where that lowers its HJB term by more than round-off
    (so a flat, cost-free region keeps the start's proper moves). Returns the last evaluated
    policy, its HJB residual (largest per-centre improvement left, per unit time), the
    number of evaluations and whether it converged.
    """
    current = evaluate(mdp, start, running_base, quadratic)
    for it in range(1, int(options["max_iter"]) + 1):
        rates, minimum = best_rates(mdp, current.value, quadratic)
        drift_term = mdp.drift.T @ current.value
        q_new = running_base + minimum + drift_term
        # round-off of the HJB terms is relative to the magnitudes they sum (|M|^T |V|):
        # an "improvement" below that would cycle where the running cost is ~0 (b = 0)
        scale = 1e-12 * (np.abs(current.running) + np.abs(drift_term))
        scale += ROUND_OFF * coupling(mdp, current.value, rates)
        better = q_new < -(scale + 1e-300)
        residual = float(np.max(-np.minimum(q_new, 0.0)))
        expected_time = float(current.v.sum())
        objective = float(current.running @ current.v)
        if residual * expected_time <= options["bellman_rtol"] * max(abs(objective), 1e-300) or (
            not better.any()
        ):
            return current, residual, it, True
        rates = np.where(better[None, :], rates, current.rates)
        current = evaluate(mdp, rates, running_base, quadratic)
    return current, residual, it, False


#: an HJB term's round-off relative to the magnitudes it sums (a few terms of float64's
#: 1.1e-16 each): an "improvement" below it is noise. Measured: at 1e-13 the DEM at 300^2
#: hit the iteration limit (real improvements rejected); at 0 the smallest gamma on a
#: suite map with b = 0 patches cycled on 1e-17 ones; 1e-15 solves both
ROUND_OFF = 1e-15


def coupling(mdp: ChainMDP, value: np.ndarray, rates: np.ndarray) -> np.ndarray:
    """``|M0|^T |V| + sum_b a_b |M_b|^T |V|`` per centre: the size of the terms whose sum
    is a centre's HJB term (:func:`policy_iteration`'s round-off scale)."""
    mag = np.abs(value)
    drift, blocks = mdp.magnitudes
    out = drift @ mag
    for b, block in enumerate(blocks):
        out = out + rates[b] * (block @ mag)
    return out


def on_active(mdp: ChainMDP, x: np.ndarray) -> np.ndarray:
    """``x`` on the MDP's centres ``(n,)`` as a vector on the program's active centres
    ``(n_active,)``, 0 on the centres the MDP dropped."""
    out = np.zeros(mdp.n_active)
    out[mdp.keep] = x
    return out


@dataclass(frozen=True)
class ProgramPoint:
    """A feasible point of the program on the MDP's centres: ``v`` ``(n,)`` and one flux per
    block ``(n_blocks, n)`` (a policy's occupation, or a mixture of two)."""

    v: np.ndarray
    fluxes: np.ndarray

    @classmethod
    def of(cls, pv: PolicyValue) -> ProgramPoint:
        return cls(pv.v, pv.rates * pv.v[None, :])

    def mix(self, other: ProgramPoint, theta: float) -> ProgramPoint:
        return ProgramPoint(
            theta * self.v + (1 - theta) * other.v,
            theta * self.fluxes + (1 - theta) * other.fluxes,
        )

    def cost(self, mdp: ChainMDP) -> float:
        """The program's objective ``q_weight q v + sum_k c_k sum_j R_j s_jk^2 / v_k`` and
        the charge on the lost mass."""
        s = mdp.speeds(self.fluxes)
        with np.errstate(divide="ignore", invalid="ignore"):
            quad = np.where(self.v > 0, (mdp.quadratic * s**2).sum(axis=0) / self.v, 0.0)
        return float(mdp.base @ self.v + quad.sum() + mdp.linear_running(self.fluxes).sum())


def _result(mdp, status, point, objective, dual, multiplier, residual, iterations, timings, pv):
    value = np.full(mdp.n_active, np.nan)
    value[mdp.keep] = pv.value
    return PolicyIterationResult(
        status=status,
        objective=objective,
        v=on_active(mdp, point.v),
        fluxes=[on_active(mdp, f) for f in point.fluxes],
        multiplier=float(multiplier),
        dual_bound=float(dual),
        gap=objective - float(dual),
        bellman_residual=residual,
        iterations=iterations,
        timings=timings,
        value=value,
        rates=np.stack([on_active(mdp, r) for r in pv.rates]),
    )


def _infeasible(iterations, timings, multiplier=0.0):
    return PolicyIterationResult(
        "infeasible", np.inf, None, None, multiplier, np.nan, np.nan, np.nan, iterations, timings
    )


#: the time cost of :func:`minimum_gamma_pi`, relative to the largest running cost
TIME_REGULARISATION = 1e-9


def minimum_gamma_pi(
    problem, options: dict | None = None, start: np.ndarray | None = None, charge=None
) -> PolicyIterationResult:
    """Smallest ``d2 v`` over the program's constraints: the linear MDP with running cost
    ``d2`` (``objective`` of the result; ``multiplier`` is 0).

    ``start`` (optional): a policy's rates ``(n_blocks, n_active)`` on the program's active
    centres to start the iteration from (:func:`pfnav.program.mdp_warm.start_policy`; default: the
    proper policy of :func:`initial_policy`). The optimum does not depend on it.

    A time cost of :data:`TIME_REGULARISATION` x the largest running cost is added: where
    ``b = 0`` over a region (an occupancy map's free cells) every policy there costs 0, and
    an improvement step could close a cycle of moves that never reaches the sink (a
    singular ``G(a)``); with a time cost every such policy costs more than a proper one.
    The smallest ``d2 v`` moves by at most that cost times ``E[T]`` (1e-9 relative); the
    result's ``dual_bound`` is the regularised MDP's ``m^T V`` less its time cost.

    Under a positive loss budget lost mass is charged at the order of the costs to go
    (:func:`pfnav.program.mdp_car.loss_charges`): the result is the ``d2 v`` of the charged
    MDP's optimum (the LP's, which spends the budget on lowering ``d2 v``, is below it), its
    ``dual_bound`` that of the charged MDP less the charge at the point. Where that point
    loses more than a budget :class:`InputError` says so
    (:func:`pfnav.program.mdp_car.budget_excess`).

    ``charge`` (optional, :mod:`pfnav.program.mdp_losses`): ``(per unit of v (n,), per unit of
    each flux (n_blocks, n))`` on the MDP's centres, a charge on the collided mass added to
    the running cost (the collision budget's multiplier); that budget is then not checked
    here (the multiplier's search owns the row), and the loss charge above applies to a
    leak budget below 1 alone.
    """
    opts = check_options(options)
    t0 = time.perf_counter()
    mdp = replace(chain_mdp(problem), loss_rate=None)
    extra = 0.0
    if charge is not None:
        extra = charge[0]
        # the search owns the collision row; a leak budget below 1 can bind, so that one is
        # charged below (a budget of 1, the noise-aware program's exits, never binds)
        leak = mdp.budgets[1] if mdp.budgets[1] < 1 else 0.0
        mdp = mdp.costed(loss_rate=charge[1], budgets=(0.0, leak))
    t1 = time.perf_counter()
    if mdp.unreachable_mass > 0 or not np.any(mdp.m > 0):
        return _infeasible(0, {"reach": t1 - t0, "solve": 0.0})
    zero = np.zeros_like(mdp.quadratic)
    eps = TIME_REGULARISATION * max(
        float(mdp.d2.max()), float(mdp.base.max()), _rate_charge_scale(mdp), 1e-300
    )
    first = (
        initial_policy(mdp)
        if start is None
        else start_policy(mdp, start, initial_policy(mdp)).rates
    )
    running = mdp.d2 + eps + extra
    loss_charge = loss_rate = None
    if mdp.losses is not None and np.any(np.asarray(mdp.budgets) > 0):
        # the scale of the charge from the proper start policy, not a warm start's, so
        # that the result does not depend on where the iteration starts; under a collision
        # charge only the leak budget is charged here (its budget is still positive)
        proper = initial_policy(mdp)
        top = evaluate(mdp.priced(1.0), proper, running, zero).value
        scale = opts["loss_charge"] * max(float(np.max(np.abs(top), initial=0.0)), 1e-300)
        loss_charge, loss_rate = mdp_car.loss_charges(mdp, scale)
        total_rate = loss_rate if mdp.loss_rate is None else mdp.loss_rate + loss_rate
        mdp, running = mdp.costed(loss_rate=total_rate), running + loss_charge
    # the gamma row's charge per unit rate (traversability per distance) is the running cost
    pv, residual, its, ok = policy_iteration(mdp.priced(1.0), running, zero, first, opts)
    point = ProgramPoint.of(pv)
    excess = mdp_car.budget_excess(mdp, point.v, point.fluxes)
    if excess is not None:
        raise InputError(f"the smallest gamma: {excess}")
    timings = {"reach": t1 - t0, "solve": time.perf_counter() - t1}
    status = "optimal" if ok else "user_limit"
    traversability = mdp.gamma_of(point.v, point.fluxes)
    # the regularised MDP's m^T V less the time cost (and the loss charge at the point)
    dual = float(mdp.m @ pv.value) - eps * float(pv.v.sum())
    if loss_charge is not None:
        dual -= float(loss_charge @ pv.v) + float(np.einsum("bk,bk->", loss_rate, point.fluxes))
    return _result(mdp, status, point, traversability, dual, 0.0, residual, its, timings, pv)


def _rate_charge_scale(mdp: ChainMDP) -> float:
    """The largest running cost per unit time of the gamma row's charge per unit rate
    (at the control bound; 0 without one)."""
    if mdp.gamma_flux is None:
        return 0.0
    bound = mdp.control_bound[mdp.block_control]
    bound = np.where(np.isfinite(bound), bound, 1.0)
    return float(np.max(mdp.gamma_flux * bound[:, None], initial=0.0))


def solve_policy_iteration(
    problem, gamma_bound: float | None, options: dict | None = None, warm=None, mdp=None
) -> PolicyIterationResult:
    """Solve the chain's program (module docstring) with ``d2 v <= gamma_bound`` (None: no
    gamma row) by policy iteration and a search for the gamma row's multiplier.

    The search keeps a bracket ``lambda_lo < lambda_hi`` with ``d2 v > gamma`` at the low
    end and ``<=`` at the high end. Where the best route switches (two routes round an
    obstacle), ``d2 v(lambda)`` jumps and the program's optimum *mixes* the two policies'
    occupations (the program is linear in ``v, w`` and its cost jointly convex): the point
    returned is the mixture of the bracket's ends that meets ``d2 v = gamma``, which is
    optimal to within the gap to the best Lagrangian bound ``m^T V_lambda - lambda gamma``
    of the bracket's ends. The search stops when that gap is below ``gap_rtol`` of the
    objective.

    ``warm`` (optional, a :class:`pfnav.program.mdp_warm.WarmStart`): the rates and multiplier of an
    earlier solve; the search then starts from that policy with a bracket round that
    multiplier (:func:`pfnav.program.mdp_warm.warm_bracket`) instead of from ``lambda = 0``. Without
    it the search is the one above, step for step.

    ``mdp`` (optional): the :class:`ChainMDP` of ``problem`` to solve instead of
    :func:`chain_mdp`'s (:mod:`pfnav.program.mdp_losses` passes one with a collision charge).
    """
    opts = check_options(options)
    t0 = time.perf_counter()
    mdp = chain_mdp(problem) if mdp is None else mdp
    t1 = time.perf_counter()
    timings = {"reach": t1 - t0}
    if mdp.unreachable_mass > 0 or not np.any(mdp.m > 0):
        timings["solve"] = 0.0
        return _infeasible(0, timings)
    total_its = 0

    def at(multiplier, start: PolicyValue | None):
        nonlocal total_its
        rates = initial_policy(mdp) if start is None else start.rates
        pv, res, its, ok = policy_iteration(
            mdp.priced(multiplier), mdp.base + multiplier * mdp.d2, mdp.quadratic, rates, opts
        )
        total_its += its
        return pv, res, ok

    def done(status, point, dual, multiplier, residual, policy):
        """The result at ``point``; ``policy`` (a :class:`PolicyValue`) gives its value."""
        timings["solve"] = time.perf_counter() - t1
        excess = mdp_car.budget_excess(mdp, point.v, point.fluxes)
        if excess is not None and status.startswith("optimal"):
            raise InputError(excess)
        cost = point.cost(mdp)
        return _result(
            mdp, status, point, cost, dual, multiplier, residual, total_its, timings, policy
        )

    def row(pv):
        """The gamma row's left-hand side at the policy ``pv``'s occupation."""
        return mdp.gamma_of(pv.v, pv.rates * pv.v[None, :])

    def lagrangian(multiplier, value):
        return float(mdp.m @ value) - multiplier * gamma_bound

    best_dual, steps = -np.inf, 0

    def measure(multiplier, start):
        """The policy at ``multiplier`` (warm-started), its ``d2 v``; updates the bound."""
        nonlocal best_dual, steps
        pv, res, ok = at(multiplier, start)
        steps += 1
        if ok:
            best_dual = max(best_dual, lagrangian(multiplier, pv.value))
        return pv, res, ok, row(pv)

    def give_up(lam, pv_hi, res_hi):
        """lambda grew by 10^60: gamma is below what any policy reaches (or a stall)."""
        nonlocal total_its
        least = minimum_gamma_pi(problem, options)
        total_its += least.iterations
        if least.status == "optimal" and least.objective > gamma_bound:
            timings["solve"] = time.perf_counter() - t1
            return _infeasible(total_its, timings, lam)
        return done("user_limit", ProgramPoint.of(pv_hi), best_dual, lam, res_hi, pv_hi)

    if warm is not None and gamma_bound is not None:
        found = warm_bracket(
            measure,
            start_policy(mdp, warm.rates, initial_policy(mdp)),
            warm.multiplier,
            gamma_bound,
        )
        if found.exit == "user_limit":
            pv_t = found.pv_hi
            return done(
                "user_limit", ProgramPoint.of(pv_t), best_dual, found.hi, found.res_hi, pv_t
            )
        if found.exit == "unbound":  # the gamma row does not bind: lambda = 0
            pv0 = found.pv_lo
            return done("optimal", ProgramPoint.of(pv0), best_dual, 0.0, found.res_lo, pv0)
        if found.exit == "too_small":
            return give_up(found.hi, found.pv_hi, found.res_hi)
        lo, phi_lo, pv_lo = found.lo, found.phi_lo, found.pv_lo
        hi, phi_hi, pv_hi, res_hi = found.hi, found.phi_hi, found.pv_hi, found.res_hi
    else:
        pv, residual, ok = at(
            0.0, None if warm is None else start_policy(mdp, warm.rates, initial_policy(mdp))
        )
        phi = row(pv)
        dual0 = float(mdp.m @ pv.value)
        if gamma_bound is None or phi <= gamma_bound or not ok:
            return done(
                "optimal" if ok else "user_limit", ProgramPoint.of(pv), dual0, 0.0, residual, pv
            )
        best_dual = dual0  # lambda = 0 gives a Lagrangian bound too
        # bracket: lambda_lo infeasible (d2 v > bound), lambda_hi feasible
        lo, phi_lo, pv_lo = 0.0, phi, pv
        lam = max(float(pv.running @ pv.v), 1e-300) / phi
        while True:
            pv_hi, res_hi, ok, phi_hi = measure(lam, pv_lo)
            if not ok:
                return done("user_limit", ProgramPoint.of(pv_hi), best_dual, lam, res_hi, pv_hi)
            if phi_hi <= gamma_bound:
                break
            if steps > 60:
                return give_up(lam, pv_hi, res_hi)
            lo, phi_lo, pv_lo = lam, phi_hi, pv_hi
            lam *= 10.0
        hi = lam
    use_secant = True
    while True:
        theta = (gamma_bound - phi_hi) / (phi_lo - phi_hi)  # in [0, 1): weight of the low end
        point = ProgramPoint.of(pv_lo).mix(ProgramPoint.of(pv_hi), theta)
        cost = point.cost(mdp)
        if cost - best_dual <= opts["gap_rtol"] * abs(cost):
            return done("optimal", point, best_dual, hi, res_hi, pv_hi)
        if steps >= opts["max_multiplier_steps"]:
            return done("user_limit", point, best_dual, hi, res_hi, pv_hi)
        # secant on (lambda, d2 v) between the bracket's ends, bisection every other step
        trial = 0.5 * (lo + hi) if lo > 0 else hi / 10.0
        if use_secant and phi_lo != phi_hi:
            secant = lo + (phi_lo - gamma_bound) * (hi - lo) / (phi_lo - phi_hi)
            if lo < secant < hi:
                trial = secant
        use_secant = not use_secant
        if not (lo < trial < hi):  # the bracket is as narrow as floating point allows
            return done("optimal_inaccurate", point, best_dual, hi, res_hi, pv_hi)
        pv_t, res_t, ok, phi_t = measure(trial, pv_hi)
        if not ok:
            return done("user_limit", ProgramPoint.of(pv_t), best_dual, trial, res_t, pv_t)
        if phi_t <= gamma_bound:
            hi, phi_hi, pv_hi, res_hi = trial, phi_t, pv_t, res_t
        else:
            lo, phi_lo, pv_lo = trial, phi_t, pv_t
