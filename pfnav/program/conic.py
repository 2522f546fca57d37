"""The navigation program in Clarabel's conic form, assembled directly in scipy.sparse.

:func:`pfnav.program.solve.solve` builds the program through cvxpy; at 10^4 centres cvxpy's
canonicalisation and Clarabel's setup from cvxpy's matrices cost ~1.5 s of a ~20 s CPU
solve. This module writes the *same* program (same variables, same constraints, same
objective; :mod:`pfnav.program.problem`'s docstring states it) as the data of Clarabel's

    min  q^T x   s.t.  A x + s = b,   s in K = {0}^n_eq x R+^n_ineq x SOC(m+2)^n_active

and calls ``clarabel.DefaultSolver`` on it. The unknowns, in this order, are ``v``, one
flux per :class:`pfnav.learning.flow_terms.FluxBlock` and the cost epigraph ``t`` (each of length
``n_active``); the minimum-gamma LP (:func:`conic_program` with ``objective="traversability"``)
has no ``t`` and no cost cones.

Two things of the cvxpy build are stated differently, the program staying the same:
``v >= 0`` is left out of the cost program (it follows from the cost cone
``(t + v, 2 sqrt(R) s, t - v) in SOC``: ``t + v >= |t - v|``; the LP keeps it), and a zero
loss budget (``collision <= 0`` or ``leak <= 0``, a sum of non-negative terms) fixes every
flux with a positive coefficient in it at 0, so those fluxes are left out instead of the
row being kept: the row has no interior, and with it Clarabel's iterations cost 2-4x more
(measured on Example 2).

The builder knows every field of :class:`pfnav.program.problem.NavigationProblem` it reads
(:data:`KNOWN_FIELDS`); a problem with any other field set to something but its default
raises :class:`pfnav.errors.InputError` instead of being solved without it.

The tests (tests/program/test_conic.py) check that this path and the cvxpy build agree on every
backend's program (objective, ``v``, ``w``, status, infeasible instances included).
"""

from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from pfnav.errors import InputError

#: Clarabel status -> the status string cvxpy reports for it (cvxpy's CLARABEL.STATUS_MAP)
STATUS = {
    "Solved": "optimal",
    "AlmostSolved": "optimal_inaccurate",
    "PrimalInfeasible": "infeasible",
    "AlmostPrimalInfeasible": "infeasible_inaccurate",
    "DualInfeasible": "unbounded",
    "AlmostDualInfeasible": "unbounded_inaccurate",
    "MaxIterations": "user_limit",
    "MaxTime": "user_limit",
}
#: statuses for which cvxpy reads back a primal point
WITH_SOLUTION = ("optimal", "optimal_inaccurate", "user_limit")
#: the value cvxpy gives a minimisation that ends with this status (None: no value)
OBJECTIVE_WITHOUT_SOLUTION = {
    "infeasible": np.inf,
    "infeasible_inaccurate": np.inf,
    "unbounded": -np.inf,
    "unbounded_inaccurate": -np.inf,
}
OBJECTIVES = ("cost", "traversability")
#: non-zeros per column of the constraint matrix from which Clarabel factors the KKT system
#: with faer (supernodal, threaded) instead of QDLDL (benchmarks/bench_kkt_solver.py, on
#: every program of the backend comparison). The chain programs and the plane's Galerkin
#: programs have 4-17 per column: QDLDL took 0.4-1.1x faer's time (the same iterations).
#: The Dubins car's A-NSDMD programs have 56-62: faer took 0.26-0.34x QDLDL's time (Example
#: 2 with A-NSDMD, 52 iterations: 61 against 232 s). No program measured lies in between.
FAER_FROM_NNZ_PER_COLUMN = 32


def direct_solve_method(A: sp.spmatrix) -> str:
    """Clarabel's direct KKT solver for the constraint matrix ``A`` (shape ``(rows, n)``):
    ``"qdldl"`` below :data:`FAER_FROM_NNZ_PER_COLUMN` non-zeros per column, else
    ``"faer"``. Clarabel's own default is faer for every program; QDLDL was the faster one
    on sparse programs (the same iterations at 0.3-0.5x the CPU on the Dubins chain)."""
    return "faer" if A.nnz >= FAER_FROM_NNZ_PER_COLUMN * max(A.shape[1], 1) else "qdldl"


#: fields of NavigationProblem this builder turns into rows; any other field must keep its
#: default (a constraint kind added to the program later makes this path raise, never drop it)
KNOWN_FIELDS = frozenset(
    {
        "n_basis",
        "free",
        "active_mask",
        "rows",
        "drift",
        "blocks",
        "drift_outflow",
        "collision",
        "m",
        "d1",
        "d2",
        "q_moment",
        "c",
        "gamma",
        "control_bound",
        "control_weight",
        "n_controls",
        "speed_bound",
        "q_weight",
        "curvature",
        "no_approach",
        "collision_budget",
        "leak_budget",
        "loss_penalty",
        "discretisation",
        "timings",
        "traversability_per",
        "d2_flux",  # the gamma row per distance (pfnav.program.gamma_row)
        "reference_speed",
        "time_weight",
    }
)


def check_supported(problem) -> None:
    """Raise :class:`InputError` if ``problem`` sets a field this builder does not know."""
    for f in dataclasses.fields(problem):
        if f.name in KNOWN_FIELDS:
            continue
        default = f.default
        if default is dataclasses.MISSING and f.default_factory is not dataclasses.MISSING:
            default = f.default_factory()
        value = getattr(problem, f.name)
        if default is dataclasses.MISSING or not _same(value, default):
            raise InputError(
                f"the direct conic path does not support the program's {f.name!r} "
                f"(= {value!r}); expected solve(..., via='cvxpy') for it"
            )


def _same(a, b) -> bool:
    try:
        return bool(np.all(a == b)) if a is not None and b is not None else a is b
    except (TypeError, ValueError):
        return False


@dataclass(frozen=True)
class ConicProgram:
    """Clarabel's data for one program.

    Attributes
    ----------
    q : ndarray (n_x,)
    A : csc_matrix (n_rows, n_x)
    b : ndarray (n_rows,)
    n_zero, n_nonneg : int
        Rows of the zero cone (first) and of the non-negative cone (next).
    socs : tuple of (count, dim)
        The second-order cones after those rows, in order: ``count`` cones of dimension
        ``dim`` each (the cost cones ``(t + v, 2 sqrt(R) s, t - v)``, then the speed bound's
        ``(L v, s)``).
    n_active, n_blocks : int
        Layout of the full ``x`` (``n_x``): ``v``, the ``n_blocks`` fluxes, then ``t``
        (cost only), each ``n_active`` long.
    columns : ndarray
        The columns of the full ``x`` the solver sees (a zero loss budget fixes the fluxes
        that would lose mass at 0; they are left out).
    """

    q: np.ndarray
    A: sp.csc_matrix
    b: np.ndarray
    n_zero: int
    n_nonneg: int
    socs: tuple
    n_active: int
    n_blocks: int
    columns: np.ndarray
    n_x: int

    def split(self, x: np.ndarray) -> tuple[np.ndarray, list[np.ndarray]]:
        """``(v, [w_b])`` from a primal point ``x`` (the dropped columns are 0)."""
        full = np.zeros(self.n_x)
        full[self.columns] = x
        na = self.n_active
        return full[:na], [full[(i + 1) * na : (i + 2) * na] for i in range(self.n_blocks)]


def conic_program(problem, gamma_bound: float | None, objective: str = "cost") -> ConicProgram:
    """Assemble the program (``objective="cost"``) or the minimum-gamma LP
    (``"traversability"``: minimise ``d2 v`` over every constraint but gamma and the cost
    cone) as :class:`ConicProgram`.

    ``gamma_bound``: right-hand side of ``d2 v <= gamma_bound`` (None: no gamma row; the
    caller applies its slack). Cost :math:`O(\\mathrm{nnz})`.
    """
    if objective not in OBJECTIVES:
        raise InputError(f"objective {objective!r}; expected one of {OBJECTIVES}")
    check_supported(problem)
    cost = objective == "cost"
    act = problem.active_mask
    na = int(act.sum())
    blocks = problem.blocks
    nb = len(blocks)
    nx = na * (nb + 1 + int(cost))
    eye = sp.identity(na, format="csr")

    def row(v_part, w_parts, t_part=None):
        """One row block ``[v, w_1..w_nb, (t)]``; None entries are zero blocks."""
        parts = [v_part] + list(w_parts)
        if cost:
            parts.append(t_part)
        n_rows = next(p.shape[0] for p in parts if p is not None)
        return sp.hstack(
            [sp.csr_matrix((n_rows, na)) if p is None else sp.csr_matrix(p) for p in parts],
            format="csr",
        )

    signed = {bl.control for bl in blocks if bl.sign == 0}

    def per_control(j, net: bool):
        """Coefficients of ``u_j v`` (net) or ``s_j`` (magnitude) over the blocks."""
        return [(bl.direction if net else 1.0) * eye if bl.control == j else None for bl in blocks]

    # zero cone: -(M0 v + sum M_b w_b) = m
    eq = row(-problem.drift, [-bl.generator for bl in blocks])
    b_eq = np.asarray(problem.m, dtype=float)

    # non-negative cone: rows G x <= h
    ineq, h = [], []

    def add(mat, rhs):
        ineq.append(mat)
        h.append(np.broadcast_to(np.asarray(rhs, dtype=float), (mat.shape[0],)))

    if not cost:  # in the cost program the cone gives v >= 0
        add(row(-eye, [None] * nb), 0.0)
    for i, bl in enumerate(blocks):
        if bl.sign != 0:
            add(row(None, [-eye if k == i else None for k in range(nb)]), 0.0)
    if problem.control_bound is not None:
        for j in range(problem.n_controls):
            lim = -problem.control_bound[j] * eye
            s = per_control(j, net=False)
            add(row(lim, s), 0.0)
            if j in signed:
                add(row(lim, [None if p is None else -p for p in s]), 0.0)
    if problem.curvature is not None:
        forward = per_control(0, net=True)
        neg_forward = [None if p is None else -p for p in forward]
        add(row(None, neg_forward), 0.0)
        turn = [None if p is None else problem.curvature * p for p in per_control(1, False)]
        add(row(None, [_add(a, f) for a, f in zip(turn, neg_forward, strict=True)]), 0.0)
        if 1 in signed:
            add(row(None, [_add(_neg(a), f) for a, f in zip(turn, neg_forward, strict=True)]), 0.0)
    for rows in problem.no_approach:
        if len(rows.blocks) != nb:
            raise InputError(
                f"no-approach rows carry {len(rows.blocks)} flux coefficients; expected one per "
                f"flux block ({nb})"
            )
        pick = sp.csr_matrix(
            (np.ones(rows.index.size), (np.arange(rows.index.size), rows.index)),
            shape=(rows.index.size, na),
        )
        add(
            row(
                sp.diags(rows.drift) @ pick,
                [sp.diags(coef) @ pick for coef in rows.blocks],
            ),
            0.0,
        )
    zero_columns = np.zeros(nx, dtype=bool)  # fluxes a zero budget forces to 0
    if problem.counts_losses:
        mass = float(problem.m.sum())
        coll = problem.collision
        losses = (
            (coll[0], [coll[i + 1] for i in range(nb)], problem.collision_budget),
            (problem.drift_outflow, [bl.outflow for bl in blocks], problem.leak_budget),
        )
        for on_v, on_w, budget in losses:
            one_signed = np.all(on_v >= 0) and all(np.all(c >= 0) for c in on_w)
            if budget == 0 and one_signed:
                # a sum of non-negative terms (v, w >= 0 and coefficients >= 0, as the
                # chain's are) <= 0: every flux with a positive coefficient is 0. Dropping those columns instead of keeping the row leaves the
                # program the same and gives it an interior (the row has none: measured on
                # Example 2, 2x the interior-point iterations' cost, see the README)
                for i, c in enumerate(on_w):
                    zero_columns[(i + 1) * na : (i + 2) * na] |= c > 0
                if np.any(on_v > 0):
                    add(row(on_v[None, :], [None] * nb), 0.0)
            else:
                add(row(on_v[None, :], [c[None, :] for c in on_w]), budget * mass)
    if cost and gamma_bound is not None:
        flux = problem.d2_flux
        on_w = [None] * nb if flux is None else [flux[i][None, :] for i in range(nb)]
        add(row(problem.d2[act][None, :], on_w), gamma_bound)

    parts = [eq, *ineq]
    rhs = [b_eq, *h]
    socs = []
    mctrl = problem.n_controls

    def add_cones(components):
        """Rows of one cone per active centre from its components (each ``(na, nx)``);
        as Clarabel's ``A`` of ``s = b - A x`` (``b = 0``), cone k's rows consecutive."""
        stacked = sp.vstack(components, format="csr")
        dim = len(components)
        order = np.arange(dim * na).reshape(dim, na).T.ravel()
        parts.append(-stacked[order])
        rhs.append(np.zeros(dim * na))
        socs.append((na, dim))

    q = np.zeros(nx)
    if cost:
        # (t + v, 2 sqrt(R_j) s_j, t - v) in SOC, per active centre
        comp = [row(eye, [None] * nb, eye)]
        for j in range(mctrl):
            scale = 2.0 * np.sqrt(problem.control_weight[j])
            comp.append(
                row(None, [None if p is None else scale * p for p in per_control(j, False)])
            )
        comp.append(row(eye, [None] * nb, -eye))
        add_cones(comp)
        q[:na] = problem.q_weight * problem.q_moment[act]
        q[(nb + 1) * na :] = problem.c[act]
        if problem.counts_losses and problem.loss_penalty != 0:
            charge = problem.loss_penalty / float(problem.m.sum())
            q[:na] += charge * (problem.collision[0] + problem.drift_outflow)
            for i, bl in enumerate(blocks):
                q[(i + 1) * na : (i + 2) * na] += charge * (problem.collision[i + 1] + bl.outflow)
    else:  # the gamma row's left-hand side (pfnav.program.gamma_row)
        q[:na] = problem.d2[act]
        if problem.d2_flux is not None:
            for i in range(nb):
                q[(i + 1) * na : (i + 2) * na] = problem.d2_flux[i]
    if problem.speed_bound is not None:  # |(s_1, ..., s_m)|_2 <= L v
        speeds = [row(None, per_control(j, net=False)) for j in range(mctrl)]
        add_cones([row(problem.speed_bound * eye, [None] * nb), *speeds])
    columns = np.flatnonzero(~zero_columns)
    A = sp.vstack(parts, format="csr")[:, columns]
    A.sum_duplicates()
    A.eliminate_zeros()
    b = np.concatenate(rhs)
    n_zero = eq.shape[0]
    n_nonneg = int(sum(m.shape[0] for m in ineq))
    # non-negative rows left empty by the dropped columns say 0 <= b_i: drop them (a row
    # fixed on the cone's boundary would leave the interior-point method no interior)
    empty = np.zeros(A.shape[0], dtype=bool)
    empty[n_zero : n_zero + n_nonneg] = np.diff(A.indptr)[n_zero : n_zero + n_nonneg] == 0
    if np.any(b[empty] < 0):
        raise InputError("a linear row of the program reads 0 <= negative; expected b >= 0 there")
    keep = ~empty
    return ConicProgram(
        q=q[columns],
        A=A[keep].tocsc(),
        b=b[keep],
        n_zero=n_zero,
        n_nonneg=n_nonneg - int(empty.sum()),
        socs=tuple(socs),
        n_active=na,
        n_blocks=nb,
        columns=columns,
        n_x=nx,
    )


def _add(a, b):
    if a is None:
        return b
    return a if b is None else a + b


def _neg(a):
    return None if a is None else -a


#: an ``optimal_inaccurate`` point (Clarabel's ``AlmostSolved``: its reduced tolerances,
#: 1e-4 / 5e-5, met but not ``tol_feas``) is accepted where pfnav's own residuals of it
#: (:func:`kkt_residuals`) are all at most this: primal rows relative to ``max(1, |b|_inf)``,
#: the dual rows to ``max(1, |q|_inf)``, the duality gap to ``max(1, |q^T x|)``. Measured
#: on the forward-only car's hill maps (issue 21) where Clarabel stalls: primal 1e-7 to
#: 5e-7 at 200 iterations, dual 1e-12, gap 1e-11
ACCEPT_INACCURATE = 1e-6


def kkt_residuals(program: ConicProgram, x, z) -> dict:
    """pfnav's own check of a Clarabel point ``(x, z)`` of ``program`` (``min q^T x``,
    ``A x + s = b``, ``s in K``; the dual ``A^T z + q = 0``, ``z in K*`` = ``K`` but the zero
    cone), each relative as :data:`ACCEPT_INACCURATE` states.

    Returns ``primal`` (the largest of: the equality rows' ``|A x - b|``, the non-negative
    rows' ``max(0, (A x - b)_i)``, the cones' ``max(0, |r_1:| - r_0)`` of ``r = b - A x``:
    the slack recomputed from ``x``, not Clarabel's ``s``), ``dual`` (``|A^T z + q|_inf``
    and ``z``'s distance outside its cones), ``gap`` (``|q^T x + b^T z|``) and
    ``objective`` / ``dual_objective`` (``q^T x``, ``-b^T z``: a lower bound on the optimum
    up to the dual residual).
    """
    x, z = np.asarray(x, dtype=float), np.asarray(z, dtype=float)
    r = program.b - program.A @ x  # the slack the point implies
    nz, nn = program.n_zero, program.n_nonneg
    primal = [np.abs(r[:nz]).max(initial=0.0), np.maximum(-r[nz : nz + nn], 0.0).max(initial=0.0)]
    dual_cone = [np.maximum(-z[nz : nz + nn], 0.0).max(initial=0.0)]
    k = nz + nn
    for count, dim in program.socs:
        rc = r[k : k + count * dim].reshape(count, dim)
        zc = z[k : k + count * dim].reshape(count, dim)
        primal.append(np.maximum(np.linalg.norm(rc[:, 1:], axis=1) - rc[:, 0], 0.0).max())
        dual_cone.append(np.maximum(np.linalg.norm(zc[:, 1:], axis=1) - zc[:, 0], 0.0).max())
        k += count * dim
    pobj, dobj = float(program.q @ x), float(-program.b @ z)
    q_scale = max(1.0, float(np.abs(program.q).max(initial=0.0)))
    return {
        "primal": float(max(primal)) / max(1.0, float(np.abs(program.b).max(initial=0.0))),
        "dual": float(max(np.abs(program.A.T @ z + program.q).max(), max(dual_cone))) / q_scale,
        "gap": abs(pobj - dobj) / max(1.0, abs(pobj)),
        "objective": pobj,
        "dual_objective": dobj,
    }


@dataclass(frozen=True)
class ConicResult:
    """What one Clarabel solve returned, in cvxpy's terms.

    status : str            cvxpy's status string for Clarabel's status
    objective : float       Clarabel's objective (inf / -inf / nan as cvxpy reports them)
    x : ndarray or None     primal point (None unless ``status`` has a solution)
    iterations : int
    timings : dict          seconds: ``conic_assemble``, ``setup``, ``solve`` (Clarabel's own)
    residuals : dict or None
        :func:`kkt_residuals` of the point where Clarabel returned one (``optimal`` or
        ``optimal_inaccurate``), with ``accepted``: an ``optimal_inaccurate`` point whose
        residuals are within :data:`ACCEPT_INACCURATE` (then :attr:`verified`)
    """

    status: str
    objective: float
    x: np.ndarray | None
    iterations: int
    timings: dict
    residuals: dict | None = None

    @property
    def verified(self) -> bool:
        """``optimal``, or ``optimal_inaccurate`` with pfnav's residuals within
        :data:`ACCEPT_INACCURATE`."""
        if self.status == "optimal":
            return True
        return self.status == "optimal_inaccurate" and bool((self.residuals or {}).get("accepted"))


#: Clarabel's stopping rules are relative to the data's scale: an objective whose largest
#: coefficient is above this (the chain's loss charge: 3000 a unit of lost mass, |q| up to
#: 8e3) is divided down to it for the solve and the objective and duals scaled back. Measured
#: on the forward-only car of tests/planning/test_car_obstacle_ahead.py: unscaled 'almost
#: solved', primal residual 3.9e-7 and the objective 5e-5 below policy iteration's; scaled
#: to 10 optimal, 3e-9 and 1.2e-5; to 100 optimal, 7e-9 and 3.5e-6. Programs at or below it
#: (the point's: 1.5-8) are solved as they are.
OBJECTIVE_SCALE_MAX = 100.0


def solve_conic(program: ConicProgram, settings: dict | None = None) -> ConicResult:
    """Solve ``program`` with ``clarabel.DefaultSolver``; ``settings`` are Clarabel's
    (``clarabel.DefaultSettings`` attribute names: ``tol_feas``, ``max_iter``,
    ``iterative_refinement_reltol``...); ``direct_solve_method`` defaults to
    :func:`direct_solve_method` of the program's constraint matrix."""
    import clarabel

    st = clarabel.DefaultSettings()
    st.verbose = False
    chosen = {"direct_solve_method": direct_solve_method(program.A)}
    for key, value in {**chosen, **(settings or {})}.items():
        if key == "verbose":
            st.verbose = bool(value)
            continue
        if not hasattr(st, key):
            raise InputError(f"Clarabel setting {key!r}; expected a clarabel.DefaultSettings field")
        try:
            setattr(st, key, value)
        except TypeError as err:
            raise InputError(f"Clarabel setting {key}={value!r} has the wrong type") from err
    cones = []
    if program.n_zero:
        cones.append(clarabel.ZeroConeT(program.n_zero))
    if program.n_nonneg:
        cones.append(clarabel.NonnegativeConeT(program.n_nonneg))
    for count, dim in program.socs:
        cones += [clarabel.SecondOrderConeT(dim)] * count
    n = program.q.size
    scale = max(1.0, float(np.abs(program.q).max(initial=0.0)) / OBJECTIVE_SCALE_MAX)
    t0 = time.perf_counter()
    solver = clarabel.DefaultSolver(
        sp.csc_matrix((n, n)), program.q / scale, program.A, program.b, cones, st
    )
    t1 = time.perf_counter()
    sol = solver.solve()
    t2 = time.perf_counter()
    status = STATUS.get(str(sol.status), "solver_error")
    has_x = status in WITH_SOLUTION
    objective = (
        scale * float(sol.obj_val)
        if has_x
        else float(OBJECTIVE_WITHOUT_SOLUTION.get(status, np.nan))
    )
    residuals = None
    if status in ("optimal", "optimal_inaccurate"):
        residuals = kkt_residuals(program, sol.x, scale * np.asarray(sol.z))
        residuals["accepted"] = status == "optimal_inaccurate" and all(
            residuals[k] <= ACCEPT_INACCURATE for k in ("primal", "dual", "gap")
        )
    return ConicResult(
        status=status,
        objective=objective,
        x=np.asarray(sol.x, dtype=float) if has_x else None,
        iterations=int(sol.iterations),
        timings={"setup": t1 - t0, "solve": float(sol.solve_time), "clarabel_total": t2 - t0},
        residuals=residuals,
    )
