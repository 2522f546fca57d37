"""The Dubins car's chain program as an MDP: the curvature cone, no-approach rows and the
charged lost mass.

:mod:`pfnav.program.mdp` solves the chain's program by policy iteration; this module holds what the
forward-only car adds to it.

**The curvature cone** ``C |w2| <= w1`` (forward motion only: the blocks are ``u1+``,
``u2+`` and ``u2-``). With ``w = a v`` it reads ``C (a_2+ + a_2-) <= a_1+`` per centre, so
the action set stays per centre and the improvement step is, at every centre, the small
convex problem::

    min  W1 s1^2 + W2 s2^2 + e1 s1 + e2+ a2+ + e2- a2-
    s.t. 0 <= s1 <= L1,  a2+, a2- >= 0,  s2 = a2+ + a2- <= L2,  C s2 <= s1

(``s1 = a_1+``; ``e_b = (M_b^T V)_k`` plus the loss charge of block ``b``). The cost and
the constraints see the turn only through ``s2``, so one turn block carries it, the one
with the smaller coefficient ``e2 = min(e2+, e2-)``; where ``e2 >= 0`` turning does not
pay (``s2 = 0``), so ``e2`` can be taken as ``min(e2, 0)``. ``e1`` keeps its sign: driving
uphill in ``V`` may pay when it buys a turn. What remains is a convex quadratic over the
polygon ``P = {0 <= s1 <= L1, 0 <= s2 <= L2, C s2 <= s1}``. Its minimiser is the
unconstrained one ``(-e1 / 2 W1, -e2 / 2 W2)`` when that lies in ``P``, and otherwise on
the boundary, where it is the best of the four edges' minimisers: each edge is a segment
on which the cost is a quadratic ``alpha t^2 + beta t`` of one parameter, minimised in
closed form by a clip (:func:`curved_speeds`). No iteration, exact up to round-off; with
``W = 0`` (the linear MDP of the smallest gamma) it picks the best vertex.

**No-approach rows** (:func:`no_approach_polygons`): a row ``drift + sum_b r_b a_b <= 0``
at a centre is, with ``w = a v``, a half-plane of that centre's action set. Where it binds
only control ``j``'s two blocks (the car: ``nu . V_2 = 0`` exactly, the turn moves no mass
in position, so every row is one on ``u1+, u1-``; the point robot's face rows) and the
drift does not push towards the face, the controls still decouple without a speed bound,
and control ``j``'s step is ``min W_j (a+ + a-)^2 + e+ a+ + e- a-`` over the polygon ``a >=
0``, ``a+ + a- <= L_j`` and the rows (:func:`polygon_rates`; a singular quadratic: the
rows may make both directions pay at once). A move towards the face is then usable only
beside the opposite one (``needs`` of :func:`pfnav.program.mdp_graph.reachable_centres`). Rows
that bind two controls, rows the drift alone violates, and rows with a speed bound or the
curvature cone are refused.

**Lost mass** (:func:`loss_terms`): where a loss budget is positive the moves that lose
mass (into an obstacle, out through a face) are allowed and the lost mass leaves the chain
like mass reaching the sink, charged ``loss_penalty / mass`` per unit: a running cost
linear in the rates, which *is* an MDP. The budget rows themselves (``lost <= budget x
mass``) couple the centres; one policy iteration drops them and checks the point it
returns against them (:func:`budget_excess`). Where they hold, the point is the optimum
of the program with them (it is optimal for the relaxed program, whose optimum is a lower
bound); a row that binds is solved by the search for its multiplier
(:mod:`pfnav.program.mdp_losses`). The smallest gamma charges lost mass instead
(:func:`loss_charges`) and refuses by name a fixed budget its point exceeds.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pfnav.errors import InputError
from pfnav.program.mdp_graph import ZERO

#: relative slack of the check that the lost mass is within its budget
BUDGET_RTOL = 1e-9
LOSS_KINDS = ("collision_budget", "leak_budget")


def check_curvature(problem) -> None:
    """Raise :class:`InputError` unless the curvature program has the car's form."""
    blocks = [(bl.control, bl.sign) for bl in problem.blocks]
    if (0, -1) in blocks or (0, 1) not in blocks or problem.n_controls != 2:
        raise InputError(
            "policy iteration on the curvature cone needs the forward-only car's blocks "
            f"(u1+, u2+, u2-); got {blocks}"
        )
    if problem.speed_bound is not None:
        raise InputError(
            "policy iteration does not combine the curvature cone with a speed_bound "
            f"(speed_bound={problem.speed_bound:g}); expected None or via='conic'"
        )
    bound = problem.control_bound
    if bound is None or not np.all(np.isfinite(bound)):
        raise InputError(
            "policy iteration on the curvature cone needs a finite control_bound on both "
            "controls; expected control_bound=[L1, L2] or via='conic'"
        )


def turn_coupling(block_control: np.ndarray, block_sign: np.ndarray) -> tuple[int, np.ndarray]:
    """The forward block and the turn blocks of the curvature program: a turn block may be
    used at a centre only where the forward block may (``C s2 <= s1``)."""
    forward = int(np.flatnonzero((block_control == 0) & (block_sign > 0))[0])
    return forward, np.flatnonzero(block_control == 1)


def segment_minimum(alpha, beta, lo, hi) -> np.ndarray:
    """``argmin alpha t^2 + beta t`` over ``lo <= t <= hi`` (``alpha >= 0``), elementwise;
    ``alpha = 0``: ``hi`` where ``beta < 0``, else ``lo``."""
    with np.errstate(divide="ignore", invalid="ignore"):
        free = np.where(alpha > 0, -beta / (2.0 * alpha), np.where(beta < 0, np.inf, -np.inf))
    return np.clip(free, lo, hi)


def polygon_minimum(H, g, A, b, rtol: float = 1e-12) -> np.ndarray:
    """The minimiser of ``x^T H x + g x`` over the polygon ``A x <= b`` in the plane, at
    every centre (vectorised; exact up to round-off).

    The minimiser of a convex function over a bounded polygon is its unconstrained one
    where that is feasible, and otherwise lies on an edge, where the function is a
    quadratic ``alpha t^2 + beta t`` of the edge's parameter, minimised by a clip
    (:func:`segment_minimum`); the best of these candidates is the minimum. A singular
    ``H`` (``W (a+ + a-)^2``, or ``W = 0``) needs no interior candidate: a minimiser that
    is interior lies on a line of minimisers that meets an edge.

    Parameters
    ----------
    H : ndarray (n, 2, 2)     symmetric positive semi-definite
    g : ndarray (n, 2)
    A : ndarray (n, K, 2), b : ndarray (n, K)
        Half-planes; the polygon must be bounded and non-empty (``x = 0`` feasible).

    Returns
    -------
    ndarray (n, 2)
    """
    n, k = b.shape
    scale = np.abs(A).sum(axis=2) + np.abs(b) + 1e-300  # (n, K)

    def feasible(x):  # x (n, 2)
        return np.all(
            np.einsum("nkd,nd->nk", A, x) <= b + rtol * scale * (1 + np.abs(x).max(1))[:, None],
            axis=1,
        )

    def cost(x):
        return np.einsum("nd,nde,ne->n", x, H, x) + np.einsum("nd,nd->n", g, x)

    det = H[:, 0, 0] * H[:, 1, 1] - H[:, 0, 1] * H[:, 1, 0]
    regular = det > rtol * (H[:, 0, 0] + H[:, 1, 1]) ** 2
    safe = np.where(regular[:, None, None], H, np.eye(2)[None])
    cands = [np.linalg.solve(safe, -0.5 * g[..., None])[..., 0]]
    valid = [regular & feasible(cands[0])]
    for i in range(k):
        a_i, b_i = A[:, i], b[:, i]
        norm2 = np.einsum("nd,nd->n", a_i, a_i)
        line = norm2 > 0
        p = np.where(line[:, None], a_i * (b_i / np.where(line, norm2, 1.0))[:, None], 0.0)
        d = np.stack([-a_i[:, 1], a_i[:, 0]], axis=1)
        ad = np.einsum("nkd,nd->nk", A, d)  # t (A_k d) <= b_k - A_k p
        room = b - np.einsum("nkd,nd->nk", A, p)
        with np.errstate(divide="ignore", invalid="ignore"):
            ratio = room / ad
        others = np.arange(k) != i
        lo = np.where((ad < 0) & others, ratio, -np.inf).max(axis=1)
        hi = np.where((ad > 0) & others, ratio, np.inf).min(axis=1)
        alpha = np.einsum("nd,nde,ne->n", d, H, d)
        beta = 2.0 * np.einsum("nd,nde,ne->n", p, H, d) + np.einsum("nd,nd->n", g, d)
        t = segment_minimum(alpha, beta, lo, np.maximum(hi, lo))
        x = p + np.where(np.isfinite(t), t, 0.0)[:, None] * d
        cands.append(x)
        valid.append(line & np.isfinite(t) & (lo <= hi + rtol * (1 + np.abs(lo))) & feasible(x))
    x = np.stack(cands)  # (C, n, 2)
    value = np.where(np.stack(valid), np.stack([cost(c) for c in cands]), np.inf)
    best = np.argmin(value, axis=0)
    out = x[best, np.arange(n)]
    if not np.all(np.isfinite(value[best, np.arange(n)])):
        raise InputError("the action set of a centre is empty or unbounded; expected bounds")
    return out


def curved_polygon(lim, curvature: float):
    """Half-planes ``A s <= b`` of ``0 <= s1 <= L1``, ``0 <= s2 <= L2``, ``C s2 <= s1``;
    ``lim`` ``(2, n)``. Returns ``A (n, 5, 2)``, ``b (n, 5)``."""
    n = lim.shape[1]
    A = np.array([[-1.0, 0.0], [1.0, 0.0], [0.0, -1.0], [0.0, 1.0], [-1.0, curvature]])
    b = np.column_stack([np.zeros(n), lim[0], np.zeros(n), lim[1], np.zeros(n)])
    return np.broadcast_to(A, (n, 5, 2)), b


def curved_speeds(e1, e2, quadratic, lim, curvature: float) -> np.ndarray:
    """The minimiser of ``W1 s1^2 + W2 s2^2 + e1 s1 + e2 s2`` over the polygon ``0 <= s1
    <= L1``, ``0 <= s2 <= L2``, ``C s2 <= s1`` at every centre (module docstring).

    :func:`polygon_minimum` on this polygon, its five candidates written out (the interior
    point and the four edges: ``s2 = 0``, ``s1 = L1``, ``s2 = L2`` where ``C L2 <= L1``, and
    ``s1 = C s2``), which is 3x faster. ``e1, e2`` ``(n,)`` finite; ``quadratic`` ``(2, n)``
    (``W >= 0``); ``lim`` ``(2, n)`` (finite, ``>= 0``); ``curvature`` ``C > 0``. Returns
    ``(s1, s2)``, shape ``(2, n)``.
    """
    w1, w2 = quadratic
    l1, l2 = lim
    top = np.minimum(l2, l1 / curvature)  # the largest turn the forward bound allows
    zero = np.zeros_like(e1)
    every = np.ones(e1.shape, dtype=bool)
    with np.errstate(divide="ignore", invalid="ignore"):
        s1 = np.where(w1 > 0, -e1 / (2.0 * w1), np.nan)
        s2 = np.where(w2 > 0, -e2 / (2.0 * w2), np.nan)
    inside = (s1 >= 0) & (s1 <= l1) & (s2 >= 0) & (s2 <= l2) & (curvature * s2 <= s1)
    t = segment_minimum(w1 * curvature**2 + w2, e1 * curvature + e2, zero, top)
    cands = [  # (s1, s2, valid)
        (s1, s2, inside),
        (segment_minimum(w1, e1, zero, l1), zero, every),
        (l1, segment_minimum(w2, e2, zero, top), every),
        (segment_minimum(w1, e1, np.minimum(curvature * l2, l1), l1), l2, curvature * l2 <= l1),
        (curvature * t, t, every),
    ]
    s1c = np.stack([np.broadcast_to(c[0], e1.shape) for c in cands])
    s2c = np.stack([np.broadcast_to(c[1], e1.shape) for c in cands])
    valid = np.stack([c[2] for c in cands])
    with np.errstate(invalid="ignore"):
        cost = np.where(valid, w1 * s1c**2 + w2 * s2c**2 + e1 * s1c + e2 * s2c, np.inf)
    best = np.argmin(cost, axis=0)
    k = np.arange(e1.size)
    return np.stack([s1c[best, k], s2c[best, k]])


def curved_best_rates(mdp, coef: np.ndarray, quadratic: np.ndarray):
    """The improvement step of the curvature program: per centre the minimiser of
    ``sum_j W_j s_j^2 + sum_b a_b coef_b`` over the car's action set (module docstring).

    ``coef`` ``(n_blocks, n)``: ``inf`` where a block is not allowed. Returns the rates
    ``(n_blocks, n)`` and the minimum ``(n,)``.
    """
    n = mdp.n
    forward, turns = mdp.turn_blocks
    e1 = coef[forward]
    can_drive = np.isfinite(e1)
    pick = np.argmin(coef[turns], axis=0)
    turn = turns[pick]
    e2 = np.minimum(coef[turns][pick, np.arange(n)], 0.0)  # inf (none allowed) -> 0
    lim = np.where(can_drive[None, :], mdp.control_bound[:, None], 0.0)
    e1 = np.where(can_drive, e1, 0.0)
    s = curved_speeds(e1, e2, quadratic, lim, mdp.curvature)
    rates = np.zeros_like(coef)
    rates[forward] = s[0]
    rates[turn, np.arange(n)] = s[1]
    minimum = (quadratic * s**2).sum(axis=0) + e1 * s[0] + e2 * s[1]
    return rates, minimum


def curved_initial_rates(mdp, choice: np.ndarray) -> np.ndarray:
    """Rates of the initial policy that uses block ``choice[k]`` at centre ``k`` (-1: none)
    on the curvature program: the forward block at ``L1``; a turn block at the largest rate
    ``s2 <= L2`` with ``C s2 <= L1``, driving forward at ``C s2`` (the least the cone
    allows). Shape ``(n_blocks, n)``."""
    forward, _ = mdp.turn_blocks
    l1, l2 = mdp.control_bound
    rates = np.zeros((len(mdp.blocks), mdp.n))
    at = np.flatnonzero(choice >= 0)
    drive = choice[at] == forward
    rates[forward, at[drive]] = l1
    s2 = min(l2, l1 / mdp.curvature)
    turn = at[~drive]
    rates[choice[turn], turn] = s2
    rates[forward, turn] = mdp.curvature * s2
    return rates


def loss_terms(problem, keep: np.ndarray):
    """The charged lost mass of the chain's program on the centres ``keep`` (indices into
    the active centres).

    Returns ``(drift, blocks, losses)``: the charge ``loss_penalty / mass`` per unit of
    ``v`` (``(n,)``) and per unit of each block's flux (``(n_blocks, n)``) on the losses
    whose budget is positive, and ``losses`` ``(2, n_blocks + 1, n)``: the mass that
    collides / leaks per unit of ``v`` (row 0) and of each flux, for :func:`budget_excess`.
    """
    nb = len(problem.blocks)
    coll = np.asarray(problem.collision)[:, keep]
    leak = np.vstack([problem.drift_outflow, *[bl.outflow for bl in problem.blocks]])[:, keep]
    losses = np.stack([coll, leak]).reshape(2, nb + 1, keep.size)
    mass = float(np.sum(problem.m))
    charge = problem.loss_penalty / mass if mass > 0 else 0.0
    budgets = np.array([problem.collision_budget, problem.leak_budget])
    charged = charge * np.einsum("i,ibk->bk", (budgets > 0).astype(float), losses)
    return charged[0], charged[1:], losses


#: the smallest gamma's charge per unit of lost mass, relative to the largest cost to go
#: (``d2``) of the proper start policy (:func:`loss_charges`; policy iteration's option
#: ``loss_charge``). At 100 losing mass pays only where little else does, so the point
#: loses little and a budgeted solve with fixed loss budgets stays within them (Example
#: 2's curvature run at 1.01 x: with 1 its optimum lost 6.5 % against a 5 % budget). The
#: planner, whose budgets are relative to the point's loss, charges
#: :data:`pfnav.program.budget.PLAN_LOSS_CHARGE` instead
LOSS_CHARGE = 100.0


def loss_charges(mdp, scale: float):
    """The smallest gamma's charge on lost mass under positive loss budgets: ``scale`` per
    unit of mass lost (``(n,)`` per unit of ``v``, ``(n_blocks, n)`` per unit of each flux),
    0 under zero budgets (those moves are removed).

    The linear MDP of the smallest gamma charges nothing for lost mass otherwise, and its
    optimum loses all the budget allows (mass that leaves accumulates no more ``d2``): the
    budget binds and the point is no MDP's. With a charge ``kappa`` of the order of the
    costs to go (``loss_charge`` x the proper start policy's largest), losing mass pays
    only where it saves more ``d2`` than that: the point loses a little mass (a
    forward-only car next to a face heading out, the chain's spread next to an obstacle)
    and its ``d2 v`` is above the LP's, which spends the whole budget on lowering it. That
    is the smallest gamma the planner's budget is a factor of, and the planner's loss
    budgets are set above the mass it loses
    (:func:`pfnav.program.budget.relative_loss_budgets`).
    """
    if mdp.losses is None:
        return np.zeros(mdp.n), None
    on = (np.asarray(mdp.budgets) > 0).astype(float)
    charged = float(scale) * np.einsum("i,ibk->bk", on, mdp.losses)
    return charged[0], charged[1:]


def budget_excess(mdp, v: np.ndarray, fluxes: np.ndarray) -> str | None:
    """The first loss budget the point ``(v, fluxes)`` exceeds, as a message (None: both
    hold)."""
    if mdp.losses is None:
        return None
    mass = float(mdp.m.sum())
    for i, name in enumerate(LOSS_KINDS):
        budget = mdp.budgets[i]
        if budget == 0:
            continue  # the moves that lose this mass are removed
        lost = (mdp.losses[i, 0] @ v + np.einsum("bk,bk->", mdp.losses[i, 1:], fluxes)) / mass
        if lost > budget * (1 + BUDGET_RTOL):
            return (
                f"policy iteration drops the loss budget rows and checks them afterwards; "
                f"{name}={budget:g} binds (the optimum without it loses {lost:.4g} of the "
                "mass); expected a larger loss_penalty, a larger budget or via='conic'"
            )
    return None


@dataclass(frozen=True)
class RowPolygon:
    """The no-approach rows on control ``j``'s two blocks at some centres, as half-planes
    ``A (a_j+, a_j-) <= b`` of the centres' action sets (each row divided by its scale).

    control, plus, minus : int        ``j`` and its blocks
    index : ndarray (n_c,)            the centres (active centres, then the MDP's)
    A : ndarray (n_c, K, 2), b : ndarray (n_c, K)    (padding rows ``0 <= 1``)
    """

    control: int
    plus: int
    minus: int
    index: np.ndarray
    A: np.ndarray
    b: np.ndarray

    def restrict(self, keep: np.ndarray, n_active: int) -> RowPolygon | None:
        """The polygon on the centres ``keep`` (indices into the active centres)."""
        where = np.full(n_active, -1)
        where[keep] = np.arange(keep.size)
        new = where[self.index]
        on = new >= 0
        if not on.any():
            return None
        return RowPolygon(self.control, self.plus, self.minus, new[on], self.A[on], self.b[on])


def _refuse_row(k, why: str):
    raise InputError(
        f"policy iteration cannot state a no-approach row that can bind (active centre {int(k)}"
        f": {why}); expected boundary_layers / obstacle_layers whose rows the removed fluxes "
        "imply, or via='conic'"
    )


def row_entries(problem, allowed: np.ndarray):
    """The rows that can bind, per control: ``{j: (centres, r+, r-, slack)}`` (each row
    divided by its largest coefficient). Raises :class:`InputError` for a row that is not
    a half-plane of one control's two blocks (module docstring)."""
    controls = np.array([bl.control for bl in problem.blocks])
    signs = np.array([bl.sign for bl in problem.blocks])
    out = {}
    for rows in problem.no_approach:
        scale = max(
            float(np.abs(rows.blocks).max(initial=0.0)),
            float(np.abs(rows.drift).max(initial=0.0)),
            1.0,
        )
        coef, drift = rows.blocks / scale, rows.drift / scale
        live = allowed[:, rows.index] & (np.abs(coef) > ZERO)
        binds = np.flatnonzero(((coef > ZERO) & live).any(axis=0) | (drift > ZERO))
        if binds.size == 0:
            continue
        k0 = rows.index[binds[0]]
        if problem.speed_bound is not None or problem.curvature is not None:
            _refuse_row(k0, "with a speed_bound or the curvature cone the controls do not decouple")
        if np.any(drift[binds] > ZERO):
            _refuse_row(rows.index[binds[drift[binds] > ZERO][0]], "the drift moves towards it")
        for c in binds:
            involved = set(controls[live[:, c]].tolist())
            if len(involved) != 1:
                _refuse_row(rows.index[c], f"it binds the fluxes of controls {sorted(involved)}")
            j = involved.pop()
            pair = [np.flatnonzero((controls == j) & (signs == s)) for s in (1, -1)]
            if any(p.size != 1 for p in pair):
                _refuse_row(rows.index[c], f"control {j} has no two one-signed blocks")
            entry = (rows.index[c], coef[pair[0][0], c], coef[pair[1][0], c], -min(drift[c], 0.0))
            out.setdefault(j, []).append(entry)
    return out


def no_approach_polygons(problem, allowed: np.ndarray):
    """:class:`RowPolygon` per control from :func:`row_entries`, and what the rows imply for
    the move graph: ``needs`` triples of :func:`pfnav.program.mdp_graph.reachable_centres` (a move
    towards the face is usable only beside the opposite one) and ``allowed`` with the moves
    no action can use cleared. Returns ``(polygons, needs, allowed)``."""
    controls = np.array([bl.control for bl in problem.blocks])
    signs = np.array([bl.sign for bl in problem.blocks])
    na = allowed.shape[1]
    allowed = allowed.copy()
    polygons, needs = [], []
    for j, entries in sorted(row_entries(problem, allowed).items()):
        plus = int(np.flatnonzero((controls == j) & (signs == 1))[0])
        minus = int(np.flatnonzero((controls == j) & (signs == -1))[0])
        k, rp, rm, slack = (np.array(col) for col in zip(*entries, strict=True))
        for block, partner, r_b, r_p in ((plus, minus, rp, rm), (minus, plus, rm, rp)):
            tight = (r_b > ZERO) & (slack <= ZERO)
            need = np.zeros(na, dtype=bool)
            need[k[tight & (r_p < -ZERO)]] = True
            allowed[block, k[tight & (r_p >= -ZERO)]] = False  # no action moves this way
            needs.append((block, partner, need))
        centres = np.unique(k)
        order = np.argsort(k, kind="stable")
        rank = np.empty(k.size, dtype=int)
        counts = np.bincount(np.searchsorted(centres, k[order]), minlength=centres.size)
        rank[order] = np.arange(k.size) - np.repeat(np.cumsum(counts) - counts, counts)
        slot = np.searchsorted(centres, k)
        A = np.zeros((centres.size, int(counts.max()), 2))
        b = np.ones((centres.size, int(counts.max())))
        A[slot, rank, 0], A[slot, rank, 1], b[slot, rank] = rp, rm, slack
        polygons.append(RowPolygon(j, plus, minus, centres, A, b))
    return polygons, needs, allowed


def _pair_polygon(poly: RowPolygon, lim: float, allowed: np.ndarray):
    """The action set of ``(a_j+, a_j-)`` at the polygon's centres: ``a >= 0``, each block
    at most ``L_j`` where allowed (else 0), ``a_j+ + a_j- <= L_j``, and the rows."""
    n = poly.index.size
    box = np.array([[-1.0, 0.0], [0.0, -1.0], [1.0, 0.0], [0.0, 1.0], [1.0, 1.0]])
    upper = np.where(allowed[[poly.plus, poly.minus]][:, poly.index], lim, 0.0)
    b = np.column_stack([np.zeros(n), np.zeros(n), upper[0], upper[1], np.full(n, lim)])
    return np.concatenate([np.broadcast_to(box, (n, 5, 2)), poly.A], axis=1), np.hstack([b, poly.b])


def polygon_rates(mdp, coef: np.ndarray, quadratic: np.ndarray, rates: np.ndarray) -> np.ndarray:
    """``rates`` with control ``j``'s two blocks at the centres of each of ``mdp.polygons``
    replaced by the minimiser of ``W_j (a+ + a-)^2 + e+ a+ + e- a-`` over that centre's
    action set (:func:`polygon_minimum`); ``coef`` ``inf`` where a block is not allowed."""
    rates = rates.copy()
    for poly in mdp.polygons:
        A, b = _pair_polygon(poly, float(mdp.control_bound[poly.control]), mdp.allowed)
        w = quadratic[poly.control, poly.index]
        H = w[:, None, None] * np.ones((1, 2, 2))
        e = coef[[poly.plus, poly.minus]][:, poly.index]
        g = np.where(np.isfinite(e), e, 0.0).T
        x = polygon_minimum(H, g, A, b)
        rates[poly.plus, poly.index], rates[poly.minus, poly.index] = x[:, 0], x[:, 1]
    return rates


def polygon_initial(mdp, choice: np.ndarray, rates: np.ndarray) -> np.ndarray:
    """``rates`` of the initial policy where ``choice[k]`` is a block of a polygon's control:
    the action that moves along it fastest (with the opposite block where a row needs it)."""
    rates = rates.copy()
    for poly in mdp.polygons:
        chosen = choice[poly.index]
        on = (chosen == poly.plus) | (chosen == poly.minus)
        if not on.any():
            continue
        A, b = _pair_polygon(poly, float(mdp.control_bound[poly.control]), mdp.allowed)
        g = -np.column_stack([chosen[on] == poly.plus, chosen[on] == poly.minus]).astype(float)
        x = polygon_minimum(np.zeros((int(on.sum()), 2, 2)), g, A[on], b[on])
        idx = poly.index[on]
        rates[poly.plus, idx], rates[poly.minus, idx] = x[:, 0], x[:, 1]
    return rates
