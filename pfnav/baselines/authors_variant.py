"""The authors' code variant (their public MATLAB code, config key ``authors``).

:func:`plan_authors_variant`
    One RBF per cell, ``exp(-r^2/s^2)`` with ``s = 0.49 dis / (n - 1)``; 2e4 uniform
    samples, one step of ``dt``; ``h = 1e3`` on the centres in a 1 x 1 box around the start;
    the centres within ``s`` of the goal are the sink; the program::

        min  0.001 q'v + 0.999 b'v + 0.01 sum_k (w1_k^2 + w2_k^2) / v_k
        s.t. (I - P_1) w1 + (I - P_2) w2 >= h     (written as -dt (M0 v + M1 w1 + M2 w2) >= h)
             |w_jk| <= 0.3 v_k,  v >= 0

    with ``q_k = |c_k|^2`` and ``b_k = b(c_k)`` at the centres and unit cost weights
    (``c_k = 1``), no traversability budget, no obstacles, no face condition; coefficient-
    wise feedback ``u_j(x) = sum_k (w_jk / v_k) psi_k(x)``. Note their ``q`` is the squared
    distance to the origin, not to the goal (reproduced as it is).

The plan it returns is the same record as :func:`pfnav.planning.plan_to_goal`'s
(:class:`pfnav.planning.TerrainPlan`), scored by the same metric.
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Callable
from dataclasses import dataclass

import cvxpy as cp
import numpy as np

from pfnav.control.feedback import DensityFeedback
from pfnav.control.simulate import simulate
from pfnav.errors import InfeasibleProblemError, InputError
from pfnav.learning.basis import GaussianRBFGrid
from pfnav.learning.operators import TransferOperatorEstimator
from pfnav.maps.grids import check_extent
from pfnav.planning import (
    PlanContext,
    PlanningFrame,
    TerrainPlan,
    log_stderr,
)
from pfnav.program.cvxpy_form import (
    ProgramVariables,
    flow_expression,
    read_solution,
    run_solver,
)
from pfnav.program.problem import NavigationProblem, NavigationSolution, build_problem
from pfnav.world.checks import check_inside_extent, check_point
from pfnav.world.dynamics import SingleIntegrator, generate_snapshots
from pfnav.world.sets import Box, Disc
from pfnav.world.terrain import GridTraversability, check_traversability_values


@dataclass(frozen=True)
class AuthorsSettings:
    """Settings of :func:`plan_authors_variant` (the authors' code; README of the data)."""

    dis: float  # their width constant: s = 0.49 dis / (n - 1)
    n_samples: int = 20000
    sampling: str = "uniform"
    dt: float = 0.01
    seed: int = 0
    control_bound: float = 0.3
    h_value: float = 1.0e3
    h_box: float = 1.0  # side of the box around the start whose centres carry h
    weights: tuple = (0.001, 0.999, 0.01)  # q'v, b'v, sum |w|^2 / v
    regularization: float = 1.0e-3
    drop_tolerance: float = 1.0e-3
    sim_dt: float = 0.01
    t_max: float = 120.0
    solver: str = "CLARABEL"

    @classmethod
    def from_config(cls, spec: dict) -> AuthorsSettings:
        spec = dict(spec)
        names = {f.name for f in dataclasses.fields(cls)}
        unknown = sorted(set(spec) - names)
        if unknown:
            raise InputError(
                f"unknown authors settings {unknown}; expected keys among {sorted(names)}"
            )
        if "weights" in spec:
            spec["weights"] = tuple(float(w) for w in spec["weights"])
        return cls(**spec)


# -- the authors' code variant ------------------------------------------------------------------
@dataclass(frozen=True)
class PenaltyProblem:
    """The authors' program data on the free (non-sink) centres, shape ``(n_free,)`` each.

    ``base`` carries the generators, index sets and control bound; ``h`` the right-hand
    side ``(I - P_1) w1 + (I - P_2) w2 >= h``; ``q``, ``b`` the cost vectors at the centres.
    """

    base: NavigationProblem
    h: np.ndarray
    q: np.ndarray
    b: np.ndarray
    weights: tuple
    dt: float


def authors_basis(domain: Box, shape, dis: float, cutoff: float = 4.0) -> GaussianRBFGrid:
    """Their RBFs ``exp(-r^2 / s^2)``, ``s = 0.49 dis / (n - 1)``, as pfnav's Gaussians.

    ``exp(-r^2/s^2) = exp(-r^2 / (2 sigma^2))`` with ``sigma = s / sqrt(2)``; pfnav's
    ``sigma_factor`` is ``sigma / spacing``.
    """
    n = int(max(shape))
    s_width = 0.49 * float(dis) / (n - 1)
    spacing = float(np.max(domain.widths / (np.asarray(shape) - 1)))
    return GaussianRBFGrid(domain, shape, s_width / math.sqrt(2) / spacing, cutoff)


def build_penalty_problem(basis, operators, start, goal, b, settings: AuthorsSettings):
    """Assemble :class:`PenaltyProblem` from the learned operators (their data layout)."""
    n = int(max(basis.shape))
    s_width = 0.49 * settings.dis / (n - 1)
    half = 0.5 * settings.h_box
    start = np.asarray(start, dtype=float)

    def box(x):
        return (np.max(np.abs(np.atleast_2d(x)[:, :2] - start), axis=1) <= half).astype(float)

    base = build_problem(
        basis,
        operators,
        initial=box,
        target=Disc(goal, s_width),  # their sink: centres within s of the goal
        obstacles=(),
        traversability=b,
        gamma=None,
        control_bound=settings.control_bound,
        unit_cost_weights=True,
        boundary_layers=0,
        quadrature_per_spacing=2,
    )
    centres = basis.centres[base.free]
    h = settings.h_value * box(centres)
    if not np.any(h > 0):
        raise InputError(
            f"no RBF centre lies in the {settings.h_box:g} x {settings.h_box:g} box around the "
            f"start {start.tolist()}; expected a start inside the domain"
        )
    return PenaltyProblem(
        base=base,
        h=h,
        q=np.sum(centres**2, axis=1),  # their q = x1^2 + x2^2 (origin-centred)
        b=np.asarray(b(centres), dtype=float),
        weights=tuple(float(w) for w in settings.weights),
        dt=float(operators.dt),
    )


def _penalty_constraints(pp: PenaltyProblem, x: ProgramVariables, dense: bool):
    bound = pp.base.control_bound
    return [x.v >= 0, -pp.dt * flow_expression(pp.base, x, dense) >= pp.h] + [
        cp.abs(w) <= bound[j] * x.v for j, w in enumerate(x.fluxes)
    ]


def solve_penalty(pp: PenaltyProblem, solver: str = "CLARABEL") -> NavigationSolution:
    """The authors' objective, one vectorised cone ``t_k v_k >= |w_.k|^2`` for the last term."""
    x = ProgramVariables.create(pp.base)
    na = pp.h.size
    t = cp.Variable(na)
    cons = _penalty_constraints(pp, x, dense=False)
    w = cp.vstack(list(x.fluxes))
    cons.append(
        cp.SOC(t + x.v, cp.vstack([2.0 * w, cp.reshape(t - x.v, (1, na), order="C")]), axis=0)
    )
    wq, wb, we = pp.weights
    prob = cp.Problem(cp.Minimize(wq * pp.q @ x.v + wb * pp.b @ x.v + we * cp.sum(t)), cons)
    timings = run_solver(prob, solver)
    return read_solution(pp.base, prob, x, solver, timings)


def solve_penalty_reference(pp: PenaltyProblem, solver: str = "CLARABEL") -> NavigationSolution:
    """The same program term by term (dense, a loop of ``quad_over_lin``): test oracle."""
    x = ProgramVariables.create(pp.base)
    na = pp.h.size
    cons = _penalty_constraints(pp, x, dense=True)
    wq, wb, we = pp.weights
    cost = sum(wq * pp.q[k] * x.v[k] + wb * pp.b[k] * x.v[k] for k in range(na))
    for k in range(na):
        cost = cost + we * cp.quad_over_lin(cp.hstack([w[k] for w in x.fluxes]), x.v[k])
    prob = cp.Problem(cp.Minimize(cost), cons)
    timings = run_solver(prob, solver)
    return read_solution(pp.base, prob, x, solver, timings)


def penalty_objective(pp: PenaltyProblem, sol: NavigationSolution) -> float:
    """``0.001 q'v + 0.999 b'v + 0.01 sum |w_k|^2 / v_k`` of a solution (0/0 = 0)."""
    v = sol.v[pp.base.free]
    w = sol.w[:, pp.base.free]
    wq, wb, we = pp.weights
    with np.errstate(divide="ignore", invalid="ignore"):
        energy = np.where(v > 0, np.sum(w**2, axis=0) / v, 0.0)
    return float(wq * pp.q @ v + wb * pp.b @ v + we * energy.sum())


def plan_authors_variant(
    values,
    extent,
    start,
    goal,
    goal_radius: float,
    settings: AuthorsSettings,
    log: Callable[[str], None] | None = log_stderr,
) -> TerrainPlan:
    """Plan as the authors' public code does (module docstring), in the map's own units."""
    say = log or (lambda msg: None)
    t_all = time.perf_counter()
    seconds = {}
    values = check_traversability_values(values, "traversability grid")
    extent = check_extent(extent)
    start, goal = check_point(start, "start"), check_point(goal, "goal")
    check_inside_extent(start, "start", extent)
    check_inside_extent(goal, "goal", extent)
    domain = Box(np.array([extent[0], extent[2]]), np.array([extent[1], extent[3]]))
    basis = authors_basis(domain, values.shape, settings.dis)  # one RBF per cell
    b_map = GridTraversability(values, extent)
    dyn = SingleIntegrator()
    t0 = time.perf_counter()
    data = generate_snapshots(
        dyn,
        domain,
        int(settings.n_samples),
        settings.dt,
        seed=int(settings.seed),
        sampling=settings.sampling,
    )
    ops = (
        TransferOperatorEstimator(basis, "ansdmd", settings.regularization, settings.drop_tolerance)
        .fit(data)
        .model_
    )
    seconds["operators"] = time.perf_counter() - t0
    say(
        f"authors' variant: {basis.shape[0]} x {basis.shape[1]} RBFs ({seconds['operators']:.2f} s)"
    )
    t0 = time.perf_counter()
    pp = build_penalty_problem(basis, ops, start, goal, b_map, settings)
    sol = solve_penalty(pp, settings.solver)
    seconds["solve"] = time.perf_counter() - t0
    say(f"authors' variant: {sol.status} ({seconds['solve']:.2f} s)")
    if not sol.success:
        raise InfeasibleProblemError(
            f"the authors' program was not solved: {settings.solver} returned '{sol.status}'",
            sol.status,
        )
    t0 = time.perf_counter()
    fb = DensityFeedback(basis, sol.v, sol.w, "coefficient")
    target = Disc(goal, goal_radius)
    res = simulate(
        dyn,
        fb,
        start[None],
        domain=domain,
        target=target,
        traversability=b_map,
        dt=settings.sim_dt,
        t_max=settings.t_max,
    )
    seconds["simulate"] = time.perf_counter() - t0
    context = PlanContext(
        planner="authors",
        values=values,
        extent=extent,
        frame=PlanningFrame(np.zeros(2), 1.0, 1.0),  # the authors plan in the map's units
        basis=basis,
        goal_radius=goal_radius,
        start_radius=0.5 * settings.h_box,
        n_samples=settings.n_samples,
        feedback_form="coefficient",
    )
    seconds["total"] = time.perf_counter() - t_all
    plan = context.plan(res, fb, sol, seconds, gamma=None, min_gamma=None)
    say(
        f"authors' variant closed loop: {'reached' if plan.reached else 'did not reach'}, "
        f"int b ds {plan.traversability:.4g}, time {plan.time:.4g} s"
    )
    return plan
