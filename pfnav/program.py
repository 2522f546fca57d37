"""The finite-dimensional convex navigation program (paper Thm. 1, Sec. IV-B).

Unknowns (FORMULATION.md section 4): density coefficients ``v`` (``rho = Psi^T v``) and
flux coefficients ``w_j`` (``rho_bar_j = Psi^T w_j``) on the basis functions of
``X1 = X \\ N_eps(XT)``. With ``c_k = int_X1 psi_k``::

    min   q_weight * D1 v + sum_k c_k (sum_j R_j w_jk^2) / v_k
    s.t.  -M0 v - sum_j Mj w_j = m              (Liouville, rows of X1)
          d2 v <= gamma                          (expected accumulated traversability)
          |w_jk| <= L_j v_k                      (so |u_j(x)| <= L_j everywhere)
          w_1 >= 0,  C |w_2k| <= w_1k            (optional curvature, forward motion)
          v_k = w_jk = 0 for centres in the inflated obstacles,   v >= 0.

The cost is one vectorised second-order cone ``t_k v_k >= sum_j R_j w_jk^2``.
:func:`solve_reference` states the same program term by term (dense, a Python loop of
``quad_over_lin``) and is the test oracle of :func:`solve`.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import cvxpy as cp
import numpy as np
import scipy.sparse.linalg as spla
from scipy.optimize import lsq_linear

from pfnav.basis import GaussianRBFGrid
from pfnav.errors import InfeasibleProblemError, InputError
from pfnav.operators import TransferOperators
from pfnav.sets import Box, Disc

SUCCESS = ("optimal",)


@dataclass(frozen=True)
class NavigationProblem:
    """All data of the convex program, restricted to the basis functions of ``X1``.

    Index sets refer to the full basis of ``P`` functions: ``free`` (in ``X1``, shape
    ``(n_free,)``) and ``active`` (free and outside the inflated obstacles). Vectors below
    are over ``free``.

    Attributes
    ----------
    generators : tuple of csr_matrix, each (n_free, n_free)
    m : ndarray (n_free,)        coefficients of h0 (``Lambda m = int_X1 Psi h0``)
    d1, d2, q_moment, c : ndarray (n_free,)
        ``int 1_Xu psi``, ``int b psi``, ``int q psi``, ``int psi`` over ``X1``.
    active_mask : ndarray of bool (n_free,)
    boundary_index, boundary_drift, boundary_input : ndarrays (n_b,), (n_b,), (n_b, m)
        No outward flux through the domain's faces: for each active centre on a face
        (index into the active variables) with outward normal ``nu``,
        ``nu.f(c) v_k + sum_j nu.g_j(c) w_jk <= 0``. By the convex-combination argument of
        the feedback this makes the velocity near a face point inwards, so that mass the
        learned operator keeps on the edge functions is not driven out of ``X``.
    """

    n_basis: int
    free: np.ndarray
    active_mask: np.ndarray
    generators: tuple
    m: np.ndarray
    d1: np.ndarray
    d2: np.ndarray
    q_moment: np.ndarray
    c: np.ndarray
    gamma: float | None
    control_bound: np.ndarray | None
    control_weight: np.ndarray
    q_weight: float = 1.0
    curvature: float | None = None
    boundary_index: np.ndarray | None = None
    boundary_drift: np.ndarray | None = None
    boundary_input: np.ndarray | None = None
    timings: dict = field(default_factory=dict)

    @property
    def n_controls(self) -> int:
        return len(self.generators) - 1

    @property
    def active(self) -> np.ndarray:
        return self.free[self.active_mask]


@dataclass(frozen=True)
class NavigationSolution:
    """Result of a solve (in the manner of ``scipy.optimize.OptimizeResult``, frozen).

    Attributes
    ----------
    v : ndarray (P,)          density coefficients on the full basis (0 off ``active``)
    w : ndarray (m, P)        flux coefficients
    status, success, solver, objective
    traversability : float    ``d2 v`` = predicted E[int b dt] for unit-mass h0
    obstacle_mass : float     ``d1 v`` (mass of rho in the obstacles; ideally 0)
    expected_time : float     ``c v`` = predicted mean time to reach N_eps(XT)
    liouville_residual : float  ``max |-M0 v - sum Mj wj - m|``
    timings : dict            seconds: ``build`` (cvxpy canonicalisation), ``solve``
    """

    v: np.ndarray
    w: np.ndarray
    status: str
    success: bool
    solver: str
    objective: float
    traversability: float
    obstacle_mass: float
    expected_time: float
    liouville_residual: float
    timings: dict

    def check(self, gamma: float | None = None, min_gamma: float | None = None) -> None:
        """Raise :class:`InfeasibleProblemError` unless the solve succeeded."""
        if self.success:
            return
        msg = (
            f"the navigation program was not solved: solver {self.solver} returned '{self.status}'"
        )
        if gamma is not None and self.status.startswith("infeasible"):
            msg += f" with gamma={gamma:g}"
            if min_gamma is not None:
                msg += f"; the smallest feasible gamma is about {min_gamma:.4g}"
            msg += "; expected a larger gamma (or looser control bounds)"
        raise InfeasibleProblemError(msg, self.status)


def initial_density(sets: Sequence[Disc]) -> Callable[[np.ndarray], np.ndarray]:
    """Indicator of the union of ``sets`` (uniform over it; normalised on ``X1``)."""

    def h0(x):
        x = np.atleast_2d(x)
        inside = np.zeros(x.shape[0], dtype=bool)
        for s in sets:
            inside |= s.contains(x)
        return inside.astype(float)

    return h0


def sample_initial(sets: Sequence[Disc], domain: Box, n_samples: int, seed: int) -> np.ndarray:
    """Samples of ``h0``: uniform on the union of ``sets`` within the domain, ``(N, n)``.

    Coordinates the discs do not constrain (the Dubins heading) are uniform over the
    domain. Rejection sampling over the union's bounding box keeps it exactly uniform
    where discs overlap or stick out of the domain (the paper's X01 does).
    """
    rng = np.random.default_rng(seed)
    lo, hi = domain.lower.copy(), domain.upper.copy()
    for i in sets[0].dims:
        lo[i] = max(lo[i], min(s.centre[s.dims.index(i)] - s.radius for s in sets))
        hi[i] = min(hi[i], max(s.centre[s.dims.index(i)] + s.radius for s in sets))
    h0 = initial_density(sets)
    out = np.empty((0, domain.dim))
    while out.shape[0] < n_samples:
        cand = lo + rng.random((4 * n_samples, domain.dim)) * (hi - lo)
        out = np.vstack([out, cand[h0(cand) > 0]])
    return out[:n_samples]


def build_problem(
    basis: GaussianRBFGrid,
    operators: TransferOperators,
    *,
    initial: Callable[[np.ndarray], np.ndarray],
    target: Disc,
    obstacles: Sequence[Disc] = (),
    traversability: Callable[[np.ndarray], np.ndarray],
    gamma: float | None,
    control_bound=None,
    control_weight=None,
    q_weight: float = 1.0,
    obstacle_margin: float = 0.0,
    sink_margin: float = 0.0,
    quadrature_per_spacing: int = 3,
    curvature: float | None = None,
    unit_cost_weights: bool = False,
    dynamics=None,
    boundary_layers: int = 1,
    initial_fit: str = "projection",
) -> NavigationProblem:
    """Assemble the program's data by quadrature over ``X1``.

    ``initial`` is an (unnormalised) density ``h0(x)``; it is normalised to unit mass on
    ``X1``; its coefficients ``m`` are fitted as :func:`initial_coefficients` says.
    ``unit_cost_weights=True`` uses ``c_k = 1`` as the authors' code does.
    With ``dynamics`` given, the no-outflow condition is imposed on the centres of the
    ``boundary_layers`` outermost grid layers at each face (0: none; see
    :class:`NavigationProblem`).
    """
    t0 = time.perf_counter()
    m_ctrl = len(operators.generators) - 1
    if operators.n_basis != basis.size:
        raise InputError(
            f"operators are on {operators.n_basis} basis functions; expected {basis.size}"
        )
    if gamma is not None and not (np.isfinite(gamma) and gamma > 0):
        raise InputError(f"gamma={gamma!r}; expected a positive finite number or None")
    bound = (
        None
        if control_bound is None
        else np.broadcast_to(np.asarray(control_bound, dtype=float), (m_ctrl,)).copy()
    )
    if bound is not None and not np.all(bound > 0):
        raise InputError(f"control_bound={bound.tolist()}; expected positive bounds")
    weight = (
        np.ones(m_ctrl)
        if control_weight is None
        else np.broadcast_to(np.asarray(control_weight, dtype=float), (m_ctrl,)).copy()
    )
    if not np.all(weight > 0):
        raise InputError(f"control_weight={weight.tolist()}; expected positive weights (R > 0)")
    if curvature is not None and not curvature > 0:
        raise InputError(f"curvature C={curvature!r}; expected a positive number or None")

    centres = basis.centres
    free = np.flatnonzero(~target.contains(centres, margin=sink_margin))
    blocked = np.zeros(free.size, dtype=bool)
    for obs in obstacles:
        blocked |= obs.contains(centres[free], margin=obstacle_margin)

    nodes, volume = basis.quadrature(quadrature_per_spacing)
    nodes = nodes[~target.contains(nodes, margin=sink_margin)]
    psi = basis.evaluate(nodes)[:, free].tocsc()
    b = traversability(nodes)
    if not np.all(np.isfinite(b)) or np.any(b < 0):
        bad = b[~(np.isfinite(b) & (b >= 0))][0]
        raise InputError(f"traversability value {float(bad):g} on X1; expected finite values >= 0")
    h = initial(nodes)
    if not np.any(h > 0):
        raise InputError("the initial density has no mass in X1; expected X0 outside the target")
    h = h / (h.sum() * volume)
    in_obstacle = np.zeros(nodes.shape[0], dtype=bool)
    for obs in obstacles:
        in_obstacle |= obs.contains(nodes)
    # distance to the sink N_eps(XT), so that loitering in XT outside the sink still costs
    q = np.maximum(target.signed_distance(nodes) - sink_margin, 0.0)

    c = volume * np.asarray(psi.sum(axis=0)).ravel()
    d1 = volume * (psi.T @ in_obstacle.astype(float))
    d2 = volume * (psi.T @ b)
    q_moment = volume * (psi.T @ q)
    m = initial_coefficients(psi, h, volume, initial_fit)
    gens = tuple(g[free][:, free].tocsr() for g in operators.generators)
    if unit_cost_weights:
        c = np.ones_like(c)
    boundary = {}
    if dynamics is not None and boundary_layers > 0:
        boundary = _boundary_rows(basis, dynamics, centres[free][~blocked], boundary_layers)
    return NavigationProblem(
        n_basis=basis.size,
        free=free,
        active_mask=~blocked,
        generators=gens,
        m=np.asarray(m),
        d1=d1,
        d2=d2,
        q_moment=q_moment,
        c=c,
        gamma=None if gamma is None else float(gamma),
        control_bound=bound,
        control_weight=weight,
        q_weight=float(q_weight),
        curvature=None if curvature is None else float(curvature),
        timings={"assemble": time.perf_counter() - t0},
        **boundary,
    )


def initial_coefficients(psi, h: np.ndarray, volume: float, fit: str = "nonnegative"):
    """Coefficients ``m`` of h0 in the basis, from quadrature nodes ``psi`` (N_q, n_free).

    ``"projection"`` (default): the L2 projection ``Lambda m = int Psi h0`` (FORMULATION.md 4).
    ``"nonnegative"``: the same least-squares fit with ``m >= 0``. The projection
    of a discontinuous h0 (an indicator of X0) rings: it has negative coefficients next
    to the set, which ask the Liouville equation for a sink there and make the program
    infeasible under one-signed controls (the curvature constraint's forward motion).
    Where the projection is non-negative both fits agree.
    """
    if fit == "projection":
        gram = (volume * (psi.T @ psi)).tocsc()
        return np.asarray(spla.spsolve(gram, volume * (psi.T @ h)))
    if fit == "nonnegative":
        scale = np.sqrt(volume)
        res = lsq_linear(psi * scale, h * scale, bounds=(0.0, np.inf), lsmr_tol="auto", tol=1e-10)
        return res.x
    raise InputError(f"initial_fit={fit!r}; expected 'nonnegative' or 'projection'")


def _boundary_rows(basis: GaussianRBFGrid, dynamics, centres: np.ndarray, layers: int) -> dict:
    """Normal components of ``f`` and ``g_j`` at the active centres near the domain's faces."""
    dom = basis.domain
    index, drift, inputs = [], [], []
    f = dynamics.drift(centres)
    g = dynamics.input_matrix(centres)
    tol = (layers - 1 + 1e-9) * basis.spacing
    for i in range(basis.dim):
        if i in basis.periodic:
            continue
        for bound, sign in ((dom.lower[i], -1.0), (dom.upper[i], 1.0)):
            on_face = np.flatnonzero(np.abs(centres[:, i] - bound) <= tol[i])
            index.append(on_face)
            drift.append(sign * f[on_face, i])
            inputs.append(sign * g[on_face, i, :])
    return {
        "boundary_index": np.concatenate(index),
        "boundary_drift": np.concatenate(drift),
        "boundary_input": np.concatenate(inputs),
    }


def _active_blocks(problem: NavigationProblem):
    act = problem.active_mask
    return [g[:, act] for g in problem.generators], act


def _constraints(problem, v, w_rows, blocks, dense: bool):
    """Constraints shared by the fast and the reference program (and the gamma LP)."""
    mats = [b.toarray() if dense else b for b in blocks]
    flow = mats[0] @ v
    for j, wj in enumerate(w_rows):
        flow = flow + mats[j + 1] @ wj
    cons = [v >= 0, -flow == problem.m]
    if problem.control_bound is not None:
        cons += [cp.abs(wj) <= problem.control_bound[j] * v for j, wj in enumerate(w_rows)]
    if problem.curvature is not None:
        cons += [w_rows[0] >= 0, problem.curvature * cp.abs(w_rows[1]) <= w_rows[0]]
    if problem.boundary_index is not None and problem.boundary_index.size:
        k = problem.boundary_index
        normal_flux = cp.multiply(problem.boundary_drift, v[k])
        for j, wj in enumerate(w_rows):
            normal_flux = normal_flux + cp.multiply(problem.boundary_input[:, j], wj[k])
        cons.append(normal_flux <= 0)
    return cons


def _solution(problem, prob, v, w_rows, act, solver, timings) -> NavigationSolution:
    status = prob.status
    ok = status in SUCCESS and v.value is not None
    p, mctrl = problem.n_basis, problem.n_controls
    v_full = np.zeros(p)
    w_full = np.zeros((mctrl, p))
    resid = np.inf
    if v.value is not None:
        idx = problem.free[act]
        v_full[idx] = np.maximum(v.value, 0.0)
        for j, wj in enumerate(w_rows):
            w_full[j, idx] = wj.value
        w_full = _enforce_pointwise(problem, v_full, w_full)
        vf = v_full[problem.free]
        flow = problem.generators[0] @ vf
        for j in range(mctrl):
            flow = flow + problem.generators[j + 1] @ w_full[j, problem.free]
        resid = float(np.abs(-flow - problem.m).max())
    vf = v_full[problem.free]
    return NavigationSolution(
        v=v_full,
        w=w_full,
        status=status,
        success=bool(ok),
        solver=solver,
        objective=float(prob.value) if prob.value is not None else float("nan"),
        traversability=float(problem.d2 @ vf),
        obstacle_mass=float(problem.d1 @ vf),
        expected_time=float(problem.c @ vf),
        liouville_residual=resid,
        timings={**problem.timings, **timings},
    )


#: relative slack that absorbs floating-point rounding in the feedback's ratio
_ROUNDING = 1e-9
#: relative slack on gamma: the solver meets ``d2 v <= gamma`` only to its tolerance (~1e-8
#: relative), so the program asks for ``gamma (1 - 1e-7)`` and the solution never exceeds gamma
GAMMA_SLACK = 1e-7


def _enforce_pointwise(problem: NavigationProblem, v: np.ndarray, w: np.ndarray) -> np.ndarray:
    """Clip ``w`` onto ``|w_j| <= L_j v`` (and the curvature cone) exactly.

    An interior-point solver meets these constraints only to its tolerance (~1e-8), which
    would let ``|u_j|`` exceed ``L_j`` by as much. The clip moves ``w`` by no more than
    that tolerance and makes the pointwise guarantees of the feedback hold exactly.
    """
    w = w.copy()
    if problem.curvature is not None:
        w[0] = np.maximum(w[0], 0.0)
        lim = (1 - _ROUNDING) * w[0] / problem.curvature
        w[1] = np.clip(w[1], -lim, lim)
    if problem.control_bound is not None:
        lim = (1 - _ROUNDING) * problem.control_bound[:, None] * v[None, :]
        w = np.clip(w, -lim, lim)
    return w


def _run(prob: cp.Problem, solver: str, verbose: bool) -> dict:
    t0 = time.perf_counter()
    try:
        prob.solve(solver=solver, verbose=verbose)
    except cp.error.SolverError:
        pass  # status stays unset; reported as 'solver_error' by the caller
    total = time.perf_counter() - t0
    stats = prob.solver_stats
    solve_time = stats.solve_time if stats is not None and stats.solve_time else float("nan")
    return {"solve": total if np.isnan(solve_time) else solve_time, "cvxpy_total": total}


def solve(problem: NavigationProblem, solver: str = "CLARABEL", verbose: bool = False):
    """Solve the program with sparse generators and one vectorised cone for the cost."""
    blocks, act = _active_blocks(problem)
    na, mctrl = int(act.sum()), problem.n_controls
    v = cp.Variable(na, name="v")
    w = cp.Variable((mctrl, na), name="w")
    t = cp.Variable(na, name="t")
    w_rows = [w[j] for j in range(mctrl)]
    cons = _constraints(problem, v, w_rows, blocks, dense=False)
    if problem.gamma is not None:
        cons.append(problem.d2[act] @ v <= problem.gamma * (1 - GAMMA_SLACK))
    scaled = cp.vstack([2.0 * np.sqrt(problem.control_weight[j]) * w[j] for j in range(mctrl)])
    cons.append(cp.SOC(t + v, cp.vstack([scaled, cp.reshape(t - v, (1, na), order="C")]), axis=0))
    objective = problem.q_weight * (problem.q_moment[act] @ v) + problem.c[act] @ t
    prob = cp.Problem(cp.Minimize(objective), cons)
    timings = _run(prob, solver, verbose)
    if prob.status is None:
        prob._status = "solver_error"
    return _solution(problem, prob, v, w_rows, act, solver, timings)


def solve_reference(problem: NavigationProblem, solver: str = "CLARABEL") -> NavigationSolution:
    """The same program written term by term (dense, per-basis-function cost): test oracle."""
    blocks, act = _active_blocks(problem)
    na, mctrl = int(act.sum()), problem.n_controls
    v = cp.Variable(na)
    w_rows = [cp.Variable(na) for _ in range(mctrl)]
    cons = _constraints(problem, v, w_rows, blocks, dense=True)
    if problem.gamma is not None:
        cons.append(
            sum(problem.d2[act][k] * v[k] for k in range(na)) <= problem.gamma * (1 - GAMMA_SLACK)
        )
    c = problem.c[act]
    cost = problem.q_weight * sum(problem.q_moment[act][k] * v[k] for k in range(na))
    for k in range(na):
        scaled = cp.hstack(
            [np.sqrt(problem.control_weight[j]) * w_rows[j][k] for j in range(mctrl)]
        )
        cost = cost + c[k] * cp.quad_over_lin(scaled, v[k])
    prob = cp.Problem(cp.Minimize(cost), cons)
    timings = _run(prob, solver, False)
    if prob.status is None:
        prob._status = "solver_error"
    return _solution(problem, prob, v, w_rows, act, solver, timings)


def minimum_gamma(problem: NavigationProblem, solver: str = "CLARABEL") -> float | None:
    """Smallest ``d2 v`` over the program's other constraints (an LP); None if infeasible."""
    blocks, act = _active_blocks(problem)
    na, mctrl = int(act.sum()), problem.n_controls
    v = cp.Variable(na)
    w_rows = [cp.Variable(na) for _ in range(mctrl)]
    prob = cp.Problem(
        cp.Minimize(problem.d2[act] @ v), _constraints(problem, v, w_rows, blocks, False)
    )
    _run(prob, solver, False)
    return float(prob.value) if prob.status in SUCCESS else None


def solve_checked(problem: NavigationProblem, solver: str = "CLARABEL", verbose: bool = False):
    """:func:`solve`, raising :class:`InfeasibleProblemError` (with the smallest feasible
    gamma when gamma is what makes it infeasible) instead of returning a failed result."""
    result = solve(problem, solver=solver, verbose=verbose)
    if not result.success:
        min_gamma = None
        if problem.gamma is not None and result.status.startswith("infeasible"):
            min_gamma = minimum_gamma(problem, solver)
        result.check(problem.gamma, min_gamma)
    return result
