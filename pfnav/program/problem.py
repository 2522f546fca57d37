"""The finite-dimensional convex navigation program (paper Thm. 1, Sec. IV-B), for every
operator backend.

Unknowns (FORMULATION.md section 4): ``v`` and one flux variable per
:class:`pfnav.learning.flow_terms.FluxBlock` of the model, on the active basis functions (in
``X1 = X \\ N_eps(XT)`` and outside the inflated obstacles). ``u_j v = sum_b dir_b w_b``
over the blocks of control ``j`` (a signed Galerkin flux, or the chain's ``w_j+ - w_j-``)
and ``s_j = sum_b |w_b|`` is its magnitude. With the weights of the model's
discretisation (:mod:`pfnav.program.discretisation`: quadrature moments for Galerkin coefficients,
cell averages for the chain's cell times)::

    min   q_weight * q v + sum_k c_k (sum_j R_j s_jk^2) / v_k + loss_penalty * lost / mass
    s.t.  -(M0 v + sum_b M_b w_b) = m           (Liouville rows)
          d2 v <= gamma                         (expected accumulated traversability;
                                                 per distance: pfnav.program.gamma_row)
          s_j <= L_j v                          (so |u_j(x)| <= L_j everywhere)
          |(s_1, ..., s_m)|_2 <= L v            (optional speed bound: |u(x)|_2 <= L)
          u_1 v >= 0,  C s_2 <= u_1 v           (optional curvature, forward motion)
          nu . V(c_k) u_k <= 0                  (no-approach rows next to faces/obstacles)
          v_k = w_bk = 0 for centres in the inflated obstacles,  v >= 0,  w_b >= 0 (b split)

Galerkin models keep the Liouville rows of the blocked centres (their density is zero and
so is its net inflow); the chain drops them and *counts* what flows into them
(``collision <= collision_budget * mass``) and out through the faces
(``leak <= leak_budget * mass``), charging the lost mass ``loss_penalty`` per unit.

The cost is one vectorised second-order cone ``t_k v_k >= sum_j R_j s_jk^2``.
:func:`pfnav.program.solve.solve` assembles the program's conic form directly in
scipy.sparse and calls Clarabel (:mod:`pfnav.program.conic`, ``via="conic"``, the default for
Clarabel), builds it through cvxpy (:mod:`pfnav.program.cvxpy_form`, ``via="cvxpy"``, any
solver; with :func:`pfnav.program.cvxpy_form.solve_reference`, the same program term by
term, its test oracle, tests/program/test_conic.py), or solves the chain's program by policy iteration
(``via="policy_iteration"``). This module holds the program (:func:`build_problem`), its
frozen result (:class:`NavigationSolution`) and how a solver's values are read into it.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp

from pfnav.errors import InfeasibleProblemError, InputError
from pfnav.learning.basis import GaussianRBFGrid
from pfnav.learning.diffusion import program_diffusion, with_diffusion
from pfnav.learning.flow_terms import FluxBlock, OperatorModel
from pfnav.program.discretisation import discretisation, initial_coefficients
from pfnav.program.gamma_row import (
    TIME_WEIGHT,
    check_traversability_per,
    gamma_row,
    row_settings,
    row_value,
)
from pfnav.world.sets import Disc

SUCCESS = ("optimal",)
#: relative slack that absorbs floating-point rounding in the feedback's ratio
ROUNDING = 1e-9
#: relative slack on gamma: the solver meets ``d2 v <= gamma`` only to its tolerance (~1e-8
#: relative), so the program asks for ``gamma (1 - 1e-7)`` and the solution never exceeds gamma
GAMMA_SLACK = 1e-7

__all__ = [
    "GAMMA_SLACK",
    "NavigationProblem",
    "NavigationSolution",
    "build_problem",
    "initial_coefficients",
    "solution_from_values",
]


@dataclass(frozen=True)
class NoApproachRows:
    """Rows ``a_0 v[index] + sum_b a_b w_b[index] <= 0`` at centres next to a face or an
    obstacle: the velocity of the centre's flux has no component towards it.

    index : ndarray (n_c,)     into the active variables
    drift : ndarray (n_c,)     ``nu . V_0(c_k)``
    blocks : ndarray (n_blocks, n_c)   ``dir_b nu . (V_j - V_0)(c_k)`` per flux block
    """

    index: np.ndarray
    drift: np.ndarray
    blocks: np.ndarray


@dataclass(frozen=True)
class NavigationProblem:
    """All data of the convex program.

    Index sets refer to the full basis of ``P`` functions: ``free`` (in ``X1``, shape
    ``(n_free,)``), ``active_mask`` (free and outside the inflated obstacles) and ``rows``
    (into ``free``: the Liouville rows; all free rows for a Galerkin model, the active ones
    for the chain). Vectors ``d1, d2, q_moment, c`` are over ``free``; the matrices are
    restricted to ``rows x active``.

    Attributes
    ----------
    drift : csr_matrix (n_rows, n_active)
    blocks : tuple of FluxBlock
        Restricted generators ``(n_rows, n_active)`` and outflow ``(n_active,)``.
    drift_outflow : ndarray (n_active,)
    collision : ndarray (n_blocks + 1, n_active) or None
        Inflow into blocked centres per unit of ``v`` (row 0) and of each flux; None when
        the model keeps those rows (Galerkin).
    m : ndarray (n_rows,)
        Source: coefficients of h0 (Galerkin) or its cell masses (chain).
    d1, d2, q_moment, c : ndarray (n_free,)
        Weights of ``1_Xu``, ``b`` (the gamma row's charge per unit of ``v``:
        ``time_weight`` x it with ``traversability_per='distance'``), the distance-to-sink
        ``q`` and ``1`` (time).
    no_approach : tuple of NoApproachRows
    traversability_per : str    ``time`` or ``distance`` (:mod:`pfnav.program.gamma_row`)
    d2_flux : ndarray (n_blocks, n_active) or None
        The gamma row's charge per unit of each block's flux (``b / v_ref`` on the speed's
        blocks per distance); None (time).
    reference_speed, time_weight : float or None     ``v_ref`` and the time charge (distance)
    """

    n_basis: int
    free: np.ndarray
    active_mask: np.ndarray
    rows: np.ndarray
    drift: sp.csr_matrix
    blocks: tuple
    drift_outflow: np.ndarray
    collision: np.ndarray | None
    m: np.ndarray
    d1: np.ndarray
    d2: np.ndarray
    q_moment: np.ndarray
    c: np.ndarray
    gamma: float | None
    control_bound: np.ndarray | None
    control_weight: np.ndarray
    n_controls: int
    #: Euclidean bound L on the control vector, |u|_2 <= L (None: no such bound)
    speed_bound: float | None = None
    q_weight: float = 1.0
    curvature: float | None = None
    no_approach: tuple = ()
    collision_budget: float = 0.0
    leak_budget: float = 0.0
    loss_penalty: float = 0.0
    discretisation: str = "coefficients"
    timings: dict = field(default_factory=dict)
    traversability_per: str = "time"
    d2_flux: np.ndarray | None = None
    reference_speed: float | None = None
    time_weight: float | None = None

    @property
    def active(self) -> np.ndarray:
        return self.free[self.active_mask]

    @property
    def counts_losses(self) -> bool:
        return self.collision is not None

    @property
    def forward_only(self) -> tuple[int, ...]:
        return (0,) if self.curvature is not None else ()

    def control_cost(self) -> np.ndarray:
        """The weights ``c_k R_j`` of the control cost ``sum_j R_j u_j^2`` per unit time at
        every centre, shape ``(m, P)`` (0 off ``free``)."""
        out = np.zeros((self.n_controls, self.n_basis))
        out[:, self.free] = np.asarray(self.control_weight, dtype=float)[:, None] * self.c[None, :]
        return out


@dataclass(frozen=True)
class NavigationSolution:
    """Result of a solve (in the manner of ``scipy.optimize.OptimizeResult``, frozen).

    Attributes
    ----------
    v : ndarray (P,)          density coefficients / cell times on the full basis (0 off
                              ``active``)
    w : ndarray (m, P)        net flux ``u_j v`` per control
    status, success, solver, objective
    traversability : float    the gamma row's left-hand side ``d2 v`` = predicted E[int b
                              dt] for unit-mass h0 (``traversability_per='distance'``:
                              E[int b ds] / v_ref + time_weight E[int b dt])
    obstacle_mass : float     ``d1 v`` (mass of rho in the obstacles; ideally 0)
    expected_time : float     ``c v`` = predicted mean time to reach N_eps(XT)
    liouville_residual : float  ``max |-(M0 v + sum M_b w_b) - m|``
    timings : dict            seconds: ``assemble``, ``solve`` (the solver's own), and
                              ``cvxpy_total`` (cvxpy build) or ``conic_assemble``,
                              ``clarabel_setup`` and ``iterations`` (conic path)
    collision_mass, leak_mass : float
        Predicted fraction of the initial mass entering the obstacles / leaving ``X``
        (counted by the chain; 0 for a Galerkin model, which keeps that mass).
    certificate : dict
        Optimality certificate of the solver, where it gives one (policy iteration).
    value : ndarray (P,) or None
        The value function ``V`` (expected cost to go of the Lagrangian, program units) on
        the full basis where the solver gives one (policy iteration): 0 on the sink (the
        centres outside ``free``), NaN where no mass may be (obstacles, walls, centres from
        which the sink cannot be reached). None for the other solve paths.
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
    collision_mass: float = 0.0
    leak_mass: float = 0.0
    #: the solver's optimality certificate where it gives one (policy iteration: the gamma
    #: row's ``multiplier``, ``dual_bound`` <= optimum, ``gap``, ``bellman_residual``)
    certificate: dict = field(default_factory=dict)
    value: np.ndarray | None = field(default=None, repr=False)
    #: the policy's rates ``(n_blocks, P)`` on the full basis (0 off ``active``) where the
    #: solver gives one (policy iteration): a warm start of a later solve (:mod:`pfnav.program.mdp_warm`)
    policy: np.ndarray | None = field(default=None, repr=False)
    #: what ``traversability`` is (:func:`pfnav.program.gamma_row.row_settings`)
    gamma_row: dict = field(default_factory=lambda: {"traversability_per": "time"})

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


def _vector(value, m_ctrl: int, name: str, default=None):
    if value is None:
        return default
    out = np.broadcast_to(np.asarray(value, dtype=float), (m_ctrl,)).copy()
    if not np.all(np.isfinite(out) & (out > 0)):
        raise InputError(f"{name}={out.tolist()}; expected positive finite values")
    return out


def _check_settings(
    gamma, curvature, collision_budget, leak_budget, loss_penalty, layers, speed_bound=None
):
    if gamma is not None and not (np.isfinite(gamma) and gamma > 0):
        raise InputError(f"gamma={gamma!r}; expected a positive finite number or None")
    if speed_bound is not None and not (np.isfinite(speed_bound) and speed_bound > 0):
        raise InputError(f"speed_bound={speed_bound!r}; expected a positive finite number or None")
    if curvature is not None and not curvature > 0:
        raise InputError(f"curvature C={curvature!r}; expected a positive number or None")
    for name, val in (("collision_budget", collision_budget), ("leak_budget", leak_budget)):
        if not (np.isfinite(val) and 0 <= val <= 1):
            raise InputError(f"{name}={val!r}; expected a probability 0 <= value <= 1")
    if not (np.isfinite(loss_penalty) and loss_penalty >= 0):
        raise InputError(f"loss_penalty={loss_penalty!r}; expected a number >= 0")
    for name, val in layers.items():
        if int(val) != val or val < 0:
            raise InputError(f"{name}={val!r}; expected a non-negative integer")


def build_problem(
    basis: GaussianRBFGrid,
    model: OperatorModel,
    *,
    initial: Callable[[np.ndarray], np.ndarray],
    target: Disc,
    obstacles: Sequence[Disc] = (),
    traversability: Callable[[np.ndarray], np.ndarray],
    gamma: float | None,
    control_bound=None,
    control_weight=None,
    speed_bound: float | None = None,
    q_weight: float = 1.0,
    obstacle_margin: float = 0.0,
    sink_margin: float = 0.0,
    quadrature_per_spacing: int = 3,
    curvature: float | None = None,
    unit_cost_weights: bool = False,
    boundary_layers: int = 0,
    obstacle_layers: int = 0,
    initial_fit: str | None = None,
    collision_budget: float = 0.0,
    leak_budget: float = 0.0,
    loss_penalty: float = 0.0,
    noise=None,
    diffusion=None,
    traversability_per: str = "time",
    reference_speed: float | None = None,
    time_weight: float = TIME_WEIGHT,
) -> NavigationProblem:
    """Assemble the program's data for any backend's ``model``.

    ``initial`` is an (unnormalised) density ``h0(x)``, normalised to unit mass on ``X1``.
    ``initial_fit`` (Galerkin only): ``"projection"`` (default) or ``"nonnegative"``
    (:func:`pfnav.program.discretisation.initial_coefficients`). ``unit_cost_weights=True`` uses
    ``c_k = 1`` in the cost as the authors' code does. ``boundary_layers`` /
    ``obstacle_layers``: no-approach rows on the active centres of the outermost
    ``boundary_layers`` grid layers at each face (normal: the face's outward normal) and on
    those within ``obstacle_layers`` spacings of an inflated obstacle (normal: towards the
    obstacle's centre), with the model's *learned* velocities. ``collision_budget``,
    ``leak_budget``, ``loss_penalty``: the chain's accounting of lost mass (module docstring).
    ``speed_bound`` L: ``|(s_1, ..., s_m)|_2 <= L v`` per centre, one vectorised cone, so the
    ratio feedback has ``|u(x)|_2 <= L`` (for the planar single integrator the speed is at
    most L in every direction, unlike the box ``|u_j| <= L_j`` whose fastest direction is a
    diagonal). On the chain ``s_j = w_j+ + w_j-`` bounds the net flux ``|w_j+ - w_j-|`` and
    the rate the chain actually moves mass at.
    ``noise`` s (a number or one per coordinate, state units per sqrt(second)) or
    ``diffusion`` D (a number, ``(n,)`` or per centre ``(P, n)``; ``D = s^2 / 2``), at most
    one (chain only, :func:`pfnav.learning.diffusion.with_diffusion`): the diffusion generator is
    added to the drift, so the mass the chain carries into the blocked centres is the
    predicted collision probability and the mass across the faces the exit probability.
    ``traversability_per``, ``reference_speed``, ``time_weight``: what the gamma row charges,
    ``"time"`` (the paper's) or ``"distance"`` (:func:`pfnav.program.gamma_row.gamma_row`).
    """
    t0 = time.perf_counter()
    if model.n_basis != basis.size:
        raise InputError(f"operators are on {model.n_basis} basis functions; expected {basis.size}")
    m_ctrl = model.n_controls
    _check_settings(
        gamma,
        curvature,
        collision_budget,
        leak_budget,
        loss_penalty,
        {"boundary_layers": boundary_layers, "obstacle_layers": obstacle_layers},
        speed_bound,
    )
    check_traversability_per(traversability_per, reference_speed, time_weight)
    bound = _vector(control_bound, m_ctrl, "control_bound")
    weight = _vector(control_weight, m_ctrl, "control_weight", np.ones(m_ctrl))
    if curvature is not None and m_ctrl != 2:
        raise InputError(f"curvature needs a car with 2 controls (speed, turn rate); got {m_ctrl}")
    disc = discretisation(model.discretisation)
    terms = model.flow_terms(forward_only=(0,) if curvature is not None else ())
    terms = with_diffusion(terms, basis, program_diffusion(noise, diffusion, basis.dim))

    centres = basis.centres
    free = np.flatnonzero(~target.contains(centres, margin=sink_margin))
    if free.size == basis.size:
        # without a sink a conserving operator has no non-negative solution (FORMULATION.md
        # 4), and one that leaks (dropped entries) would be solved by its leak
        raise InputError(
            f"no basis centre lies in the sink (the target disc of radius {target.radius:g} "
            f"grown by sink_margin={sink_margin:g}); expected a basis spacing below "
            f"{target.radius + sink_margin:g} or a larger sink"
        )
    blocked = np.zeros(free.size, dtype=bool)
    for obs in obstacles:
        blocked |= obs.contains(centres[free], margin=obstacle_margin)
    act = ~blocked
    act_idx = free[act]

    nodes, volume = basis.quadrature(quadrature_per_spacing)
    in_x1 = ~target.contains(nodes, margin=sink_margin)
    b = np.asarray(traversability(nodes), dtype=float)
    if not np.all(np.isfinite(b)) or np.any(b < 0):
        bad = b[~(np.isfinite(b) & (b >= 0))][0]
        raise InputError(f"traversability value {float(bad):g} on X; expected finite values >= 0")
    h = np.asarray(initial(nodes), dtype=float) * in_x1
    if not np.any(h > 0):
        raise InputError("the initial density has no mass in X1; expected X0 outside the target")
    h = h / (h.sum() * volume)
    in_obstacle = np.zeros(nodes.shape[0])
    for obs in obstacles:
        in_obstacle[obs.contains(nodes)] = 1.0
    # distance to the sink N_eps(XT), so that loitering in XT outside the sink still costs
    q = np.maximum(target.signed_distance(nodes) - sink_margin, 0.0)

    weights = disc.weights(basis, nodes, volume, in_x1)[:, free].tocsc()
    c = np.asarray(weights.sum(axis=0)).ravel()
    d1, d2, q_moment = (weights.T @ f for f in (in_obstacle, b, q))
    m_free = disc.source(basis, nodes, volume, h, in_x1, free, initial_fit)
    if unit_cost_weights:
        c = np.ones_like(c)

    rows = np.flatnonzero(act) if terms.counts_losses else np.arange(free.size)
    row_idx = free[rows]

    def restrict(gen):
        return gen[row_idx][:, act_idx].tocsr()

    blocks = tuple(
        FluxBlock(bl.control, bl.sign, restrict(bl.generator), bl.outflow[act_idx])
        for bl in terms.blocks
    )
    collision = None
    if terms.counts_losses:
        blocked_idx = free[blocked]
        gens = [terms.drift] + [bl.generator for bl in terms.blocks]
        collision = np.array(
            [np.asarray(g[blocked_idx][:, act_idx].sum(axis=0)).ravel() for g in gens]
        ).reshape(len(gens), act_idx.size)
    per = (traversability_per, reference_speed, time_weight)
    d2_row, d2_flux, v_ref = gamma_row(per, d2, act, blocks, model.velocities, bound)
    rows_na = no_approach_rows(
        basis, terms, act_idx, obstacles, obstacle_margin, boundary_layers, obstacle_layers
    )
    return NavigationProblem(
        n_basis=basis.size,
        free=free,
        active_mask=act,
        rows=rows,
        drift=restrict(terms.drift),
        blocks=blocks,
        drift_outflow=terms.drift_outflow[act_idx],
        collision=collision,
        m=np.asarray(m_free)[rows],
        d1=d1,
        d2=d2_row,
        q_moment=q_moment,
        c=c,
        gamma=None if gamma is None else float(gamma),
        control_bound=bound,
        control_weight=weight,
        n_controls=m_ctrl,
        speed_bound=None if speed_bound is None else float(speed_bound),
        q_weight=float(q_weight),
        curvature=None if curvature is None else float(curvature),
        no_approach=rows_na,
        collision_budget=float(collision_budget),
        leak_budget=float(leak_budget),
        loss_penalty=float(loss_penalty),
        discretisation=disc.name,
        timings={"assemble": time.perf_counter() - t0},
        traversability_per=traversability_per,
        d2_flux=d2_flux,
        reference_speed=v_ref,
        time_weight=None if v_ref is None else float(time_weight),
    )


def no_approach_rows(
    basis, terms, act_idx, obstacles, obstacle_margin, boundary_layers, obstacle_layers
) -> tuple:
    """:class:`NoApproachRows` next to the faces and the (inflated) obstacles."""
    centres = basis.centres[act_idx]
    pos_dims = [i for i in range(basis.dim) if i not in basis.periodic][:2]
    sets = []  # (index into active centres, unit normals (n_c, n))
    dom = basis.domain
    tol = (boundary_layers - 1 + 1e-9) * basis.spacing
    for i in pos_dims if boundary_layers > 0 else ():
        for bound, sign in ((dom.lower[i], -1.0), (dom.upper[i], 1.0)):
            k = np.flatnonzero(np.abs(centres[:, i] - bound) <= tol[i])
            normal = np.zeros((k.size, basis.dim))
            normal[:, i] = sign
            sets.append((k, normal))
    reach = obstacle_layers * float(np.max(basis.spacing[pos_dims]))
    for obs in obstacles if obstacle_layers > 0 else ():
        k = np.flatnonzero(obs.contains(centres, margin=obstacle_margin + reach + 1e-9))
        toward = np.zeros((k.size, basis.dim))
        toward[:, list(obs.dims)] = obs.towards(centres[k])
        sets.append((k, toward))
    vel = terms.velocities[:, act_idx]  # (m+1, n_active, n)
    out = []
    for k, normal in sets:
        if k.size == 0:
            continue
        drift = np.einsum("kn,kn->k", normal, vel[0, k])
        coef = np.array(
            [
                bl.direction * np.einsum("kn,kn->k", normal, vel[bl.control + 1, k] - vel[0, k])
                for bl in terms.blocks
            ]
        ).reshape(len(terms.blocks), k.size)
        out.append(NoApproachRows(k, drift, coef))
    return tuple(out)


def enforce_pointwise(problem: NavigationProblem, v: np.ndarray, w: np.ndarray) -> np.ndarray:
    """Clip the net fluxes ``w`` onto ``|w_j| <= L_j v`` (and the curvature cone) exactly.

    An interior-point solver meets these constraints only to its tolerance (~1e-8), which
    would let ``|u_j|`` exceed ``L_j`` by as much. The clip moves ``w`` by no more than
    that tolerance and makes the pointwise guarantees of the feedback hold exactly.
    """
    w = w.copy()
    if problem.curvature is not None:
        w[0] = np.maximum(w[0], 0.0)
        lim = (1 - ROUNDING) * w[0] / problem.curvature
        w[1] = np.clip(w[1], -lim, lim)
    if problem.control_bound is not None:
        lim = (1 - ROUNDING) * problem.control_bound[:, None] * v[None, :]
        w = np.clip(w, -lim, lim)
    if problem.speed_bound is not None:  # scaling keeps the box and the curvature cone
        norm = np.linalg.norm(w, axis=0)
        lim = (1 - ROUNDING) * problem.speed_bound * v
        w = w * np.where(norm > lim, lim / np.where(norm > 0, norm, 1.0), 1.0)[None, :]
    return w


def solution_from_values(
    problem: NavigationProblem, status: str, objective: float, values, solver: str, timings
) -> NavigationSolution:
    """The frozen result from a solver's status, objective and primal values.

    ``values`` is ``(v, [w_b])`` on the active centres (one array per flux block, as the
    solver returned them) or None when the solver returned no point. Shared by the cvxpy
    build and the direct conic path (:mod:`pfnav.program.conic`), so both read back alike.
    """
    ok = status in SUCCESS and values is not None
    p = problem.n_basis
    v_full, w_full = np.zeros(p), np.zeros((problem.n_controls, p))
    resid, coll, leak = np.inf, float("nan"), float("nan")
    if values is not None:
        idx = problem.active
        vv = np.maximum(values[0], 0.0)
        vals = [
            w if bl.sign == 0 else np.maximum(w, 0.0)
            for bl, w in zip(problem.blocks, values[1], strict=True)
        ]
        v_full[idx] = vv
        for bl, val in zip(problem.blocks, vals, strict=True):
            w_full[bl.control, idx] += bl.direction * val
        w_full = enforce_pointwise(problem, v_full, w_full)
        flow = problem.drift @ vv
        for bl, val in zip(problem.blocks, vals, strict=True):
            flow = flow + bl.generator @ val
        resid = float(np.abs(-flow - problem.m).max())
        coll = leak = 0.0
        if problem.counts_losses:
            mass = float(problem.m.sum())
            coll = problem.collision[0] @ vv + sum(
                problem.collision[i + 1] @ val for i, val in enumerate(vals)
            )
            leak = problem.drift_outflow @ vv + sum(
                bl.outflow @ val for bl, val in zip(problem.blocks, vals, strict=True)
            )
            coll, leak = float(coll / mass), float(leak / mass)
    vf = v_full[problem.free]
    return NavigationSolution(
        v=v_full,
        w=w_full,
        status=status,
        success=bool(ok),
        solver=solver,
        objective=objective,
        traversability=row_value(problem, vf, vals) if values is not None else 0.0,
        obstacle_mass=float(problem.d1 @ vf),
        expected_time=float(problem.c @ vf),
        liouville_residual=resid,
        timings={**problem.timings, **timings},
        collision_mass=coll,
        leak_mass=leak,
        gamma_row=row_settings(problem),
    )


def smallest_gamma_value(status: str, objective, solver: str) -> float | None:
    """The smallest-gamma problem's value: the objective where it was solved, None where
    it is infeasible (no gamma is feasible); any other end (an iteration limit, an
    inaccurate point) raises :class:`InfeasibleProblemError` with that status, so that a
    caller does not report a reachable goal unreachable."""
    if status in SUCCESS:
        return float(objective)
    if status.startswith("infeasible"):
        return None
    raise InfeasibleProblemError(
        f"the smallest-gamma problem was not solved: {solver} returned {status!r}; expected "
        "'optimal' (a larger iteration limit or another solve path may solve it)",
        status,
    )
