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
lose mass stay, charged ``loss_penalty`` per unit; the budget rows are checked, not
stated) are :mod:`pfnav.program.mdp_car`'s.

What is not an MDP is refused with :class:`pfnav.errors.InputError` (use the conic path): a
Galerkin model (no cell accounting), a loss budget that binds (its row couples the
centres), the curvature cone with a speed bound, and no-approach rows that can bind. A no-approach row is dropped only when it is
implied by the rest (its drift coefficient <= 0 and every flux it could bind has been
removed by a zero budget or has a coefficient <= 0).

Centres from which no allowed move leads to the sink hold no mass in any feasible point; the
solver drops them (and every move into them) and reports the program infeasible when h0 has
mass there.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, replace
from functools import cached_property

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from pfnav.errors import InputError
from pfnav.program import mdp_car
from pfnav.program.mdp_graph import (
    couple,
    leaves_chain,
    moves_to,
    nearest_target,
    reachable_centres,
    spills,
)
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
ZERO = 1e-12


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
class ChainMDP:
    """The program of a chain model as an MDP on the centres that can reach the sink.

    Attributes
    ----------
    keep : ndarray (n,) of int
        Active centres (indices into the program's active variables) the MDP lives on.
    drift : csc_matrix (n, n)
    blocks : tuple of csc_matrix (n, n)
        ``M_b`` restricted to ``keep``.
    allowed : ndarray (n_blocks, n) of bool
        Block ``b`` may move mass out of centre ``k``.
    block_control : ndarray (n_blocks,) of int
    quadratic : ndarray (n_controls, n)
        ``c_k R_j``.
    base : ndarray (n,)
        ``q_weight q_k`` and the charge on the drift's lost mass (the running cost that does
        not depend on the policy).
    d2, m : ndarray (n,)
    control_bound : ndarray (n_controls,)     ``L_j`` (inf: none)
    speed_bound : float or None
    n_active : int
        Active centres of the program (the MDP's ``keep`` index into them).
    unreachable_mass : float
        Mass of h0 on active centres from which the sink cannot be reached (> 0: infeasible).
    block_sign : ndarray (n_blocks,) of int
    curvature : float or None
        ``C`` of the curvature cone ``C s_2 <= s_1`` (:mod:`pfnav.program.mdp_car`).
    loss_rate : ndarray (n_blocks, n) or None
        Charge per unit rate on the mass a block loses (positive budgets only).
    losses : ndarray (2, n_blocks + 1, n) or None
        Mass collided / leaked per unit of ``v`` and of each flux, for the budgets' check.
    budgets : tuple of float
        ``collision_budget``, ``leak_budget``.
    polygons : tuple of :class:`pfnav.program.mdp_car.RowPolygon`
        The no-approach rows that can bind, as half-planes of the centres' action sets.
    """

    keep: np.ndarray
    drift: sp.csc_matrix
    blocks: tuple
    allowed: np.ndarray
    block_control: np.ndarray
    quadratic: np.ndarray
    base: np.ndarray
    d2: np.ndarray
    m: np.ndarray
    control_bound: np.ndarray
    speed_bound: float | None
    n_active: int
    unreachable_mass: float
    block_sign: np.ndarray | None = None
    curvature: float | None = None
    loss_rate: np.ndarray | None = None
    losses: np.ndarray | None = None
    budgets: tuple = (0.0, 0.0)
    polygons: tuple = ()

    @property
    def n(self) -> int:
        return self.keep.size

    @property
    def turn_blocks(self) -> tuple[int, np.ndarray]:
        """The curvature program's forward block and its turn blocks."""
        return mdp_car.turn_coupling(self.block_control, self.block_sign)

    def linear_running(self, rates: np.ndarray) -> np.ndarray:
        """The charge on the mass the blocks lose at ``rates`` (per unit time), ``(n,)``."""
        if self.loss_rate is None:
            return np.zeros(self.n)
        return np.einsum("bk,bk->k", self.loss_rate, rates)

    @property
    def n_controls(self) -> int:
        return self.quadratic.shape[0]

    def speeds(self, per_block: np.ndarray) -> np.ndarray:
        """``s_j = sum_{b of control j}`` of ``per_block`` (rates or fluxes), ``(m, n)``."""
        s = np.zeros((self.n_controls, self.n))
        np.add.at(s, self.block_control, per_block)
        return s

    @cached_property
    def _entries(self):
        """COO entries of the drift and of every block, for :meth:`generator`."""
        coos = [self.drift.tocoo()] + [b.tocoo() for b in self.blocks]
        rows = np.concatenate([c.row for c in coos])
        cols = np.concatenate([c.col for c in coos])
        return rows, cols, [(c.data, c.col) for c in coos]

    @cached_property
    def magnitudes(self):
        """``|M0|^T`` and every ``|M_b|^T`` (CSR), for :func:`coupling`: built once per MDP,
        not at every policy-iteration step."""
        return abs(self.drift).T.tocsr(), [abs(b).T.tocsr() for b in self.blocks]

    def generator(self, rates: np.ndarray) -> sp.csc_matrix:
        """``G(a) = M0 + sum_b M_b diag(a_b)``, shape ``(n, n)``."""
        rows, cols, parts = self._entries
        scales = [None, *rates]
        vals = np.concatenate(
            [
                data if sc is None else data * sc[col]
                for (data, col), sc in zip(parts, scales, strict=True)
            ]
        )
        nonzero = vals != 0  # blocks at rate 0 add no entries (no fill in the LU)
        return sp.csc_matrix(
            (vals[nonzero], (rows[nonzero], cols[nonzero])), shape=(self.n, self.n)
        )


def chain_mdp(problem) -> ChainMDP:
    """The MDP of a :class:`pfnav.program.problem.NavigationProblem` on a chain model.

    Raises :class:`InputError` when the program is not an MDP (module docstring).
    """
    if not problem.counts_losses or problem.discretisation != "cells":
        raise InputError(
            "policy iteration solves the chain's program (cell times, counted losses); got a "
            f"{problem.discretisation!r} model; expected via='conic' for it"
        )
    if any(bl.sign == 0 for bl in problem.blocks):
        raise InputError("policy iteration needs one-signed flux blocks; expected the chain's")
    if problem.curvature is not None:
        mdp_car.check_curvature(problem)
    na = int(problem.active_mask.sum())
    allowed, trapped = allowed_moves(problem)
    polygons, needs, allowed = mdp_car.no_approach_polygons(problem, allowed)
    bound = (
        np.full(problem.n_controls, np.inf)
        if problem.control_bound is None
        else np.asarray(problem.control_bound, dtype=float)
    )
    act = problem.active_mask
    block_control = np.array([bl.control for bl in problem.blocks])
    block_sign = np.array([bl.sign for bl in problem.blocks])
    if polygons and not np.all(np.isfinite(bound)):
        raise InputError(
            "policy iteration states no-approach rows that can bind only with a finite "
            "control_bound; expected control_bound or via='conic'"
        )
    if problem.curvature is not None:  # no turn without driving forward (C s2 <= s1)
        forward, turns = mdp_car.turn_coupling(block_control, block_sign)
        needs += [(int(t), forward, np.ones(na, dtype=bool)) for t in turns]
    gens = [problem.drift.tocsc()] + [bl.generator.tocsc() for bl in problem.blocks]
    keep = reachable_centres(gens, allowed, trapped, needs)
    # moves into dropped centres are forbidden (mass there never reaches the sink)
    outside = ~keep
    for b, gen in enumerate(gens[1:]):
        allowed[b] &= ~spills(gen, outside)
    allowed = np.array(couple(allowed, needs))
    idx = np.flatnonzero(keep)
    m = np.asarray(problem.m, dtype=float)

    def sub(gen):
        return gen[idx][:, idx].tocsc()

    drift_charge, loss_rate, losses = mdp_car.loss_terms(problem, idx)
    quadratic = problem.c[act][idx][None, :] * np.asarray(problem.control_weight)[:, None]
    return ChainMDP(
        keep=idx,
        drift=sub(gens[0]),
        blocks=tuple(sub(g) for g in gens[1:]),
        allowed=allowed[:, idx],
        block_control=block_control,
        quadratic=quadratic,
        base=problem.q_weight * problem.q_moment[act][idx] + drift_charge,
        d2=problem.d2[act][idx],
        m=m[idx],
        control_bound=bound,
        speed_bound=problem.speed_bound,
        n_active=na,
        unreachable_mass=float(m[outside].sum()),
        block_sign=block_sign,
        curvature=problem.curvature,
        loss_rate=loss_rate,
        losses=losses,
        budgets=(float(problem.collision_budget), float(problem.leak_budget)),
        polygons=tuple(p for p in (poly.restrict(idx, na) for poly in polygons) if p),
    )


def allowed_moves(problem) -> tuple[np.ndarray, np.ndarray]:
    """Which block may move mass out of which active centre, ``(n_blocks, n_active)``, and
    the centres the drift alone loses mass from under a zero budget, ``(n_active,)``.

    A zero budget forbids every move that loses that mass (as :mod:`pfnav.program.conic` drops those
    columns); under a positive one the move stays and its lost mass is charged
    (:func:`pfnav.program.mdp_car.loss_terms`).
    """
    na, nb = int(problem.active_mask.sum()), len(problem.blocks)
    coll = problem.collision
    no_collision, no_leak = problem.collision_budget == 0, problem.leak_budget == 0
    allowed = np.ones((nb, na), dtype=bool)
    for b, bl in enumerate(problem.blocks):
        allowed[b] &= ~(((coll[b + 1] > 0) & no_collision) | ((bl.outflow > 0) & no_leak))
    trapped = ((coll[0] > 0) & no_collision) | ((problem.drift_outflow > 0) & no_leak)
    return allowed, trapped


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
    collision_multiplier : float
        The collision budget's multiplier (:mod:`pfnav.program.mdp_noise`; 0 when it does not bind)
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


@dataclass(frozen=True)
class PolicyValue:
    """One evaluated policy: rates ``(n_blocks, n)``, value ``V``, cell times ``v``."""

    rates: np.ndarray
    value: np.ndarray
    v: np.ndarray
    running: np.ndarray


def best_rates(
    mdp: ChainMDP, value: np.ndarray, quadratic: np.ndarray, bisection_steps: int = 80
) -> tuple[np.ndarray, np.ndarray]:
    """The per-centre minimiser of ``sum_j W_j s_j^2 + sum_b a_b e_b`` over ``A``, ``e_b =
    (M_b^T V)_b`` plus the charge on the mass block ``b`` loses.

    One block per control carries the rate: the allowed block with the smallest coefficient
    ``e_j`` (the quadratic and the constraints see only ``s_j``). ``s_j = clip(-e_j /
    (2 (W_j + mu)), 0, L_j)``, ``mu >= 0`` the speed bound's multiplier (bisection; 0 when
    ``|s|_2 <= L`` without it). ``W = 0`` (the linear MDP) gives ``s_j = L_j`` where
    ``e_j < 0``. The curvature cone's is :func:`pfnav.program.mdp_car.curved_best_rates`. Returns
    the rates ``(n_blocks, n)`` and the minimum ``(n,)``.
    """
    nb, n = len(mdp.blocks), mdp.n
    coef = np.full((nb, n), np.inf)
    for b, block in enumerate(mdp.blocks):
        e_b = block.T @ value
        if mdp.loss_rate is not None:
            e_b = e_b + mdp.loss_rate[b]
        coef[b] = np.where(mdp.allowed[b], e_b, np.inf)
    if mdp.curvature is not None:
        return mdp_car.curved_best_rates(mdp, coef, quadratic)
    mctrl = mdp.n_controls
    chosen = np.zeros((mctrl, n), dtype=int)
    e = np.zeros((mctrl, n))
    for j in range(mctrl):
        blocks_j = np.flatnonzero(mdp.block_control == j)
        pick = np.argmin(coef[blocks_j], axis=0)
        chosen[j] = blocks_j[pick]
        e[j] = np.minimum(coef[blocks_j][pick, np.arange(n)], 0.0)  # inf (none allowed) -> 0
    lim = mdp.control_bound[:, None]

    def speeds(mu):
        w = quadratic + mu
        with np.errstate(divide="ignore", invalid="ignore"):
            s = np.where(w > 0, -e / (2.0 * w), np.where(e < 0, np.inf, 0.0))
        return np.clip(s, 0.0, lim)

    s = speeds(np.zeros(n))
    if mdp.speed_bound is not None:
        s = onto_speed_ball(s, e, quadratic, lim, mdp.speed_bound, bisection_steps)
    if np.any(~np.isfinite(s)):
        raise InputError(
            "a rate is unbounded: the linear MDP needs a control_bound or a speed_bound"
        )
    rates = np.zeros((nb, n))
    for j in range(mctrl):
        rates[chosen[j], np.arange(n)] = s[j]
    if not mdp.polygons:
        return rates, (quadratic * s**2).sum(axis=0) + (e * s).sum(axis=0)
    rates = mdp_car.polygon_rates(mdp, coef, quadratic, rates)
    linear = (np.where(rates > 0, coef, 0.0) * rates).sum(axis=0)
    return rates, (quadratic * mdp.speeds(rates) ** 2).sum(axis=0) + linear


def _norm(s: np.ndarray) -> np.ndarray:
    return np.sqrt(np.einsum("jk,jk->k", s, s))


def onto_speed_ball(s, e, quadratic, lim, speed, bisection_steps=80):
    """The minimiser of ``sum_j W_j s_j^2 + e_j s_j`` over ``0 <= s_j <= L_j``, ``|s|_2 <= L``,
    given ``s`` the minimiser without the ball; shapes ``(m, n)``.

    Where the ball binds, ``s_j = clip(-e_j / (2 (W_j + mu)), 0, L_j)`` with ``mu > 0``. With
    equal ``W_j`` at a centre and the ball inside the box (``L <= min L_j``) that is ``L`` times
    the direction of ``-min(e, 0)`` exactly; elsewhere ``mu`` is found by bisection.
    """
    over = _norm(s) > speed
    if not np.any(over):
        return s
    s = s.copy()
    e_over, w_over = e[:, over], quadratic[:, over]
    lim_over = np.broadcast_to(lim, s.shape)[:, over]
    equal = np.all(w_over == w_over[:1], axis=0) & np.all(lim_over >= speed, axis=0)
    ray = -np.minimum(e_over[:, equal], 0.0)
    closed = speed * ray / _norm(ray)
    rest = ~equal
    if np.any(rest):
        e_r, w_r, lim_r = e_over[:, rest], w_over[:, rest], lim_over[:, rest]
        lo = np.zeros(int(rest.sum()))
        hi = _norm(e_r) / (2.0 * speed)  # |s(mu)| <= |e| / (2 mu)
        for _ in range(bisection_steps):
            mid = 0.5 * (lo + hi)
            too_fast = _norm(np.clip(-e_r / (2.0 * (w_r + mid)), 0.0, lim_r)) > speed
            lo = np.where(too_fast, mid, lo)
            hi = np.where(too_fast, hi, mid)
        s_r = np.clip(-e_r / (2.0 * (w_r + hi)), 0.0, lim_r)
        norm = _norm(s_r)
        # hi is feasible up to the bisection's width: scale onto the ball exactly
        s_r *= np.where(norm > speed, speed / np.where(norm > 0, norm, 1.0), 1.0)
    block = np.empty_like(e_over)
    block[:, equal] = closed
    if np.any(rest):
        block[:, rest] = s_r
    s[:, over] = block
    return s


def initial_policy(mdp: ChainMDP) -> np.ndarray:
    """A proper policy: at each centre the allowed block that moves mass one step closer to
    the sink (in moves) at the largest rate the constraints allow, shape ``(n_blocks, n)``."""
    n, nb = mdp.n, len(mdp.blocks)
    gens = [mdp.drift, *mdp.blocks]
    usable = [np.ones(n, dtype=bool), *mdp.allowed]
    to_sink = [leaves_chain(g) & u for g, u in zip(gens, usable, strict=True)]
    dist = moves_to(gens, usable, np.any(to_sink, axis=0))
    choice = np.full(n, -1)
    for b in range(nb):
        nearest = nearest_target(mdp.blocks[b], dist)
        step = mdp.allowed[b] & ((nearest == dist - 1) | to_sink[b + 1]) & (choice < 0)
        choice[step] = b
    if mdp.curvature is not None:
        return mdp_car.curved_initial_rates(mdp, choice)
    rates = np.zeros((nb, n))
    has = choice >= 0
    j = mdp.block_control[choice[has]]
    rate = mdp.control_bound[j]
    if mdp.speed_bound is not None:
        rate = np.minimum(rate, mdp.speed_bound)
    rate = np.where(np.isfinite(rate), rate, 1.0)
    rates[choice[has], np.flatnonzero(has)] = rate
    return mdp_car.polygon_initial(mdp, choice, rates) if mdp.polygons else rates


def evaluate(
    mdp: ChainMDP, rates: np.ndarray, running_base: np.ndarray, quadratic: np.ndarray
) -> PolicyValue:
    """Value and cell times of the policy ``rates``: one sparse LU of ``G(a)`` (COLAMD
    ordering; ordering the centres by value instead, so that ``G(a)`` is nearly triangular,
    was measured 17x slower at 10^4 centres: SuperLU's pivoting fills it)."""
    running = running_base + (quadratic * mdp.speeds(rates) ** 2).sum(axis=0)
    running = running + mdp.linear_running(rates)
    lu = spla.splu(mdp.generator(rates), permc_spec="COLAMD")
    value = lu.solve(-running, trans="T")
    v = lu.solve(-mdp.m)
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


def _full(mdp: ChainMDP, x: np.ndarray) -> np.ndarray:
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
        v=_full(mdp, point.v),
        fluxes=[_full(mdp, f) for f in point.fluxes],
        multiplier=float(multiplier),
        dual_bound=float(dual),
        gap=objective - float(dual),
        bellman_residual=residual,
        iterations=iterations,
        timings=timings,
        value=value,
        rates=np.stack([_full(mdp, r) for r in pv.rates]),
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

    ``charge`` (optional, :mod:`pfnav.program.mdp_noise`): ``(per unit of v (n,), per unit of
    each flux (n_blocks, n))`` on the MDP's centres, a charge on the collided mass added to
    the running cost (the collision budget's multiplier); that budget is then not checked
    here, and the loss charge above is not applied (the multiplier's search owns the row).
    """
    opts = check_options(options)
    t0 = time.perf_counter()
    mdp = replace(chain_mdp(problem), loss_rate=None)
    extra = 0.0
    if charge is not None:
        extra = charge[0]
        mdp = replace(mdp, loss_rate=charge[1], budgets=(0.0, mdp.budgets[1]))
    t1 = time.perf_counter()
    if mdp.unreachable_mass > 0 or not np.any(mdp.m > 0):
        return _infeasible(0, {"reach": t1 - t0, "solve": 0.0})
    zero = np.zeros_like(mdp.quadratic)
    eps = TIME_REGULARISATION * max(float(mdp.d2.max()), float(mdp.base.max()), 1e-300)
    first = (
        initial_policy(mdp)
        if start is None
        else start_policy(mdp, start, initial_policy(mdp)).rates
    )
    running = mdp.d2 + eps + extra
    loss_charge = None
    if charge is None and mdp.losses is not None and np.any(np.asarray(mdp.budgets) > 0):
        # the scale of the charge from the proper start policy, not a warm start's, so
        # that the result does not depend on where the iteration starts
        proper = initial_policy(mdp)
        top = float(np.max(np.abs(evaluate(mdp, proper, running, zero).value), initial=0.0))
        scale = opts["loss_charge"] * max(top, 1e-300)
        loss_charge, loss_rate = mdp_car.loss_charges(mdp, scale)
        mdp, running = replace(mdp, loss_rate=loss_rate), running + loss_charge
    pv, residual, its, ok = policy_iteration(mdp, running, zero, first, opts)
    point = ProgramPoint.of(pv)
    excess = mdp_car.budget_excess(mdp, point.v, point.fluxes)
    if excess is not None:
        raise InputError(f"the smallest gamma: {excess}")
    timings = {"reach": t1 - t0, "solve": time.perf_counter() - t1}
    status = "optimal" if ok else "user_limit"
    traversability = float(mdp.d2 @ pv.v)
    # the regularised MDP's m^T V less the time cost (and the loss charge at the point)
    dual = float(mdp.m @ pv.value) - eps * float(pv.v.sum())
    if loss_charge is not None:
        dual -= float(loss_charge @ pv.v) + float(mdp.linear_running(point.fluxes).sum())
    return _result(mdp, status, point, traversability, dual, 0.0, residual, its, timings, pv)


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
    :func:`chain_mdp`'s (:mod:`pfnav.program.mdp_noise` passes one with a collision charge).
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
            mdp, mdp.base + multiplier * mdp.d2, mdp.quadratic, rates, opts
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
        return pv, res, ok, float(mdp.d2 @ pv.v)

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
        phi = float(mdp.d2 @ pv.v)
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
