"""The chain's navigation program as a Markov decision problem: its states, actions and
rates (:class:`ChainMDP`, built by :func:`chain_mdp`), each centre's best action given a
value function (:func:`best_rates`) and a proper first policy (:func:`initial_policy`).

A centre's action is the vector of its blocks' rates ``a >= 0`` (one block per control and
direction of the chain's moves), bounded per control (``s_j <= L_j``) and optionally by the
speed ball ``|s|_2 <= L``; the Dubins car's curvature cone and no-approach polygons are
:mod:`pfnav.program.mdp_car`'s. Centres from which no allowed move leads to the sink are
dropped (:func:`pfnav.program.mdp_graph.reachable_centres`), with every move into them.
:mod:`pfnav.program.mdp` solves the MDP by policy iteration.
"""

from __future__ import annotations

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

#: the grid's own order is kept for the LU of ``G(a)`` where every move's pattern is a band
#: of at most this many ``sqrt(n)`` (:attr:`ChainMDP.ordering`): a 2-D stencil's is ~1,
#: the car's 3-D grid's (heading fastest) ``headings x side / sqrt(n)``, 2.8 at 18 x 18 x 8
BAND_WIDTHS = 2.0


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
    gamma_flux : ndarray (n_blocks, n) or None
        The gamma row's charge per unit of each block's flux (per unit rate and time:
        ``traversability_per='distance'``'s ``b / v_ref`` on the speed's blocks,
        :mod:`pfnav.program.gamma_row`); None: the row is ``d2 v`` alone.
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
    gamma_flux: np.ndarray | None = None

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

    def gamma_of(self, v: np.ndarray, fluxes: np.ndarray) -> float:
        """The gamma row's left-hand side ``d2 v + sum_b gamma_flux_b w_b`` at cell times
        ``v`` ``(n,)`` and fluxes ``(n_blocks, n)``."""
        out = float(self.d2 @ v)
        if self.gamma_flux is not None:
            out += float(np.einsum("bk,bk->", self.gamma_flux, fluxes))
        return out

    def priced(self, multiplier: float) -> ChainMDP:
        """This MDP with ``multiplier`` x the gamma row's flux charge added to the charge
        per unit rate (:meth:`linear_running`, :func:`best_rates`); itself when the row has
        none. The running cost per unit of ``v`` (``multiplier d2``) is the caller's."""
        if self.gamma_flux is None or multiplier == 0:
            return self
        extra = float(multiplier) * self.gamma_flux
        return self.costed(loss_rate=extra if self.loss_rate is None else self.loss_rate + extra)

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

    @cached_property
    def ordering(self) -> tuple[np.ndarray, np.ndarray]:
        """A fill-reducing order of the centres for the LU of ``G(a)`` and its inverse
        (``order[i]`` is the centre in place ``i``), one per MDP: the pattern of the
        generator with every allowed move holds that of ``G(a)`` under every policy.

        Where that pattern is a band of width at most :data:`BAND_WIDTHS` x ``sqrt(n)`` in
        the grid's own order (a stencil on a 2-D grid: width ~ its side) the grid's order is
        kept: SuperLU factors a band fastest in it (measured on the 100 x 100 point model
        of ``benchmarks/bench_replan.py``, certified update of a tile 0.31 s median in the
        grid's order, 0.47 s in minimum degree). Otherwise (the car's 3-D grid runs the
        heading fastest, so a move in position spans ``headings x side`` places) it is
        SuperLU's minimum degree on ``A^T + A`` of that generator (rate 1 on every move,
        less the identity: strictly diagonally dominant). ``-G(a)`` is column diagonally
        dominant (a column's off-diagonal entries are the mass its centre sends on, its
        diagonal all it sends), so the LU needs no pivoting and keeps the order. Measured
        on Example 2's curvature car at 36 x 36 x 16 centres (ms per LU, grid order ->
        minimum degree, idle): its first policy 92 -> 36, a late one 615 -> 219 (fill 6.3e6
        -> 2.2e6), at the cost of one LU of the all-moves generator (0.8 s there).
        """
        n = self.n
        rows, cols, _ = self._entries
        width = int(np.max(np.abs(rows - cols), initial=0))
        if width <= BAND_WIDTHS * np.sqrt(n):
            identity = np.arange(n)
            return identity, identity
        union = self.generator(np.ones((len(self.blocks), n))) - sp.identity(n, format="csc")
        lu = spla.splu(
            union.tocsc(),
            permc_spec="MMD_AT_PLUS_A",
            diag_pivot_thresh=0.0,
            options={"SymmetricMode": True},
        )
        order = np.argsort(lu.perm_c)  # perm_c[k]: the place of centre k
        inverse = np.empty_like(order)
        inverse[order] = np.arange(order.size)
        return order, inverse

    def costed(self, **changes) -> ChainMDP:
        """This MDP with other costs or budgets (``base``, ``loss_rate``, ``budgets``, ...;
        not the moves: ``keep``, ``drift``, ``blocks``, ``allowed``), sharing the
        generator's structure (its entries, magnitudes and LU order) instead of
        rebuilding it."""
        moved = sorted(set(changes) & {"keep", "drift", "blocks", "allowed"})
        if moved:
            raise InputError(f"costed() changes {moved}; expected costs or budgets only")
        out = replace(self, **changes)
        for key in ("_entries", "magnitudes", "ordering", "_ordered_places"):
            if key in self.__dict__:
                out.__dict__[key] = self.__dict__[key]
        return out

    @cached_property
    def _ordered_places(self) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`generator`'s entries' rows and columns in :attr:`ordering`'s places,
        mapped once per MDP rather than at every policy evaluation."""
        rows, cols, _ = self._entries
        order, inverse = self.ordering
        if np.array_equal(order, np.arange(self.n)):  # the grid's own order
            return rows, cols
        return inverse[rows], inverse[cols]

    def generator(self, rates: np.ndarray, ordered: bool = False) -> sp.csc_matrix:
        """``G(a) = M0 + sum_b M_b diag(a_b)``, shape ``(n, n)``; ``ordered``: its rows and
        columns in :attr:`ordering`'s order (``G[order][:, order]``)."""
        rows, cols, parts = self._entries
        if ordered:
            rows, cols = self._ordered_places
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
        gamma_flux=None if problem.d2_flux is None else problem.d2_flux[:, idx],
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
