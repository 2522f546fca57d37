"""The navigation program written in cvxpy: the reference build of every solve path.

:func:`solve_cvxpy` builds :class:`pfnav.program.problem.NavigationProblem` with sparse
generators and one vectorised second-order cone for the cost and solves it with any solver
cvxpy knows (``via="cvxpy"`` of :func:`pfnav.program.solve.solve`); it is the oracle of the
direct conic path. :func:`solve_reference` writes the same program term by term (dense, a
Python loop of ``quad_over_lin``) and is the oracle of :func:`solve_cvxpy`
(tests/program/test_conic.py, tests/program/test_program.py).
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import cvxpy as cp
import numpy as np

from pfnav.program.problem import (
    GAMMA_SLACK,
    NavigationProblem,
    NavigationSolution,
    smallest_gamma_value,
    solution_from_values,
)


@dataclass(frozen=True)
class ProgramVariables:
    """cvxpy variables of a program: ``v`` and one flux per block (active centres)."""

    v: cp.Variable
    fluxes: tuple

    @classmethod
    def create(cls, problem: NavigationProblem) -> ProgramVariables:
        na = int(problem.active_mask.sum())
        fluxes = tuple(
            cp.Variable(na, name=f"w{bl.control}{'+-'[bl.sign < 0] if bl.sign else ''}")
            for bl in problem.blocks
        )
        return cls(cp.Variable(na, name="v"), fluxes)

    def net(self, problem: NavigationProblem, j: int):
        """``u_j v``: the net flux of control ``j``."""
        terms = [
            bl.direction * w
            for bl, w in zip(problem.blocks, self.fluxes, strict=True)
            if bl.control == j
        ]
        return sum(terms[1:], terms[0])

    def speed(self, problem: NavigationProblem, j: int):
        """``s_j``: the flux magnitude of control ``j`` (the net flux of a signed block)."""
        terms = [w for bl, w in zip(problem.blocks, self.fluxes, strict=True) if bl.control == j]
        return sum(terms[1:], terms[0])


def flow_expression(problem: NavigationProblem, x: ProgramVariables, dense: bool = False):
    """``M0 v + sum_b M_b w_b`` on the Liouville rows."""

    def mat(a):
        return a.toarray() if dense else a

    flow = mat(problem.drift) @ x.v
    for bl, w in zip(problem.blocks, x.fluxes, strict=True):
        flow = flow + mat(bl.generator) @ w
    return flow


def lost_mass(problem: NavigationProblem, x: ProgramVariables):
    """(collided, left X) as cvxpy expressions; None if the model keeps that mass."""
    if not problem.counts_losses:
        return None
    coll = problem.collision[0] @ x.v
    leak = problem.drift_outflow @ x.v
    for i, (bl, w) in enumerate(zip(problem.blocks, x.fluxes, strict=True)):
        coll = coll + problem.collision[i + 1] @ w
        leak = leak + bl.outflow @ w
    return coll, leak


def constraints(
    problem: NavigationProblem, x: ProgramVariables, dense: bool = False, speed_cone: bool = True
) -> list:
    """Every constraint but the cost cone and gamma (shared by solve, the reference and
    the smallest-gamma LP). ``speed_cone=False`` leaves out the speed bound's cone (the
    reference states it per centre)."""
    cons = [x.v >= 0, -flow_expression(problem, x, dense) == problem.m]
    cons += [w >= 0 for bl, w in zip(problem.blocks, x.fluxes, strict=True) if bl.sign != 0]
    signed = {bl.control for bl in problem.blocks if bl.sign == 0}
    if problem.control_bound is not None:
        for j in range(problem.n_controls):
            s = x.speed(problem, j)
            lim = problem.control_bound[j] * x.v
            cons += [cp.abs(s) <= lim] if j in signed else [s <= lim]
    if problem.speed_bound is not None and speed_cone:
        speeds = cp.vstack([x.speed(problem, j) for j in range(problem.n_controls)])
        cons.append(cp.SOC(problem.speed_bound * x.v, speeds, axis=0))
    if problem.curvature is not None:
        forward = x.net(problem, 0)
        turn = x.speed(problem, 1)
        cons += [
            forward >= 0,
            problem.curvature * (cp.abs(turn) if 1 in signed else turn) <= forward,
        ]
    for rows in problem.no_approach:
        normal = cp.multiply(rows.drift, x.v[rows.index])
        for coef, w in zip(rows.blocks, x.fluxes, strict=True):
            normal = normal + cp.multiply(coef, w[rows.index])
        cons.append(normal <= 0)
    lost = lost_mass(problem, x)
    if lost is not None:
        mass = float(problem.m.sum())
        cons += [lost[0] <= problem.collision_budget * mass, lost[1] <= problem.leak_budget * mass]
    return cons


def gamma_lhs(problem: NavigationProblem, x: ProgramVariables):
    """The gamma row's left-hand side: ``d2 v`` and, per distance, the flux charges
    (:mod:`pfnav.program.gamma_row`)."""
    out = problem.d2[problem.active_mask] @ x.v
    if problem.d2_flux is not None:
        for row, w in zip(problem.d2_flux, x.fluxes, strict=True):
            out = out + row @ w
    return out


def _gamma_constraint(problem: NavigationProblem, x: ProgramVariables):
    return gamma_lhs(problem, x) <= problem.gamma * (1 - GAMMA_SLACK)


def _loss_charge(problem: NavigationProblem, x: ProgramVariables):
    # lost mass (collided or left X) stops costing anything, so without a charge losing it
    # is a cheap way to lower the cost and the budgets fill up
    lost = lost_mass(problem, x)
    if lost is None or problem.loss_penalty == 0:
        return 0.0
    return problem.loss_penalty * (lost[0] + lost[1]) / float(problem.m.sum())


def run_solver(prob: cp.Problem, solver: str, verbose: bool = False, options=None) -> dict:
    """Solve ``prob``; seconds ``solve`` (the solver's own) and ``cvxpy_total``. A solver
    error leaves the status ``solver_error`` for the caller to report."""
    t0 = time.perf_counter()
    try:
        prob.solve(solver=solver, verbose=verbose, **(options or {}))
    except cp.error.SolverError:
        pass
    total = time.perf_counter() - t0
    stats = prob.solver_stats
    solve_time = stats.solve_time if stats is not None and stats.solve_time else float("nan")
    if prob.status is None:
        prob._status = "solver_error"
    return {"solve": total if np.isnan(solve_time) else solve_time, "cvxpy_total": total}


def read_solution(
    problem: NavigationProblem, prob: cp.Problem, x: ProgramVariables, solver: str, timings
) -> NavigationSolution:
    """The frozen result of a solved cvxpy program on ``problem``."""
    values = None
    if x.v.value is not None:
        values = (x.v.value, [w.value for w in x.fluxes])
    objective = float(prob.value) if prob.value is not None else float("nan")
    return solution_from_values(problem, prob.status, objective, values, solver, timings)


def solve_cvxpy(problem, solver, verbose, options, gamma_bound) -> NavigationSolution:
    """The program built through cvxpy (any solver cvxpy knows)."""
    x = ProgramVariables.create(problem)
    act = problem.active_mask
    na, mctrl = int(act.sum()), problem.n_controls
    t = cp.Variable(na, name="t")
    cons = constraints(problem, x, dense=False)
    if problem.gamma is not None:
        cons.append(_gamma_constraint(problem, x))
    scaled = cp.vstack(
        [2.0 * np.sqrt(problem.control_weight[j]) * x.speed(problem, j) for j in range(mctrl)]
    )
    cons.append(
        cp.SOC(t + x.v, cp.vstack([scaled, cp.reshape(t - x.v, (1, na), order="C")]), axis=0)
    )
    objective = (
        problem.q_weight * (problem.q_moment[act] @ x.v)
        + problem.c[act] @ t
        + _loss_charge(problem, x)
    )
    prob = cp.Problem(cp.Minimize(objective), cons)
    timings = run_solver(prob, solver, verbose, options)
    return read_solution(problem, prob, x, solver, timings)


def minimum_gamma_cvxpy(problem, solver, options):
    x = ProgramVariables.create(problem)
    prob = cp.Problem(cp.Minimize(gamma_lhs(problem, x)), constraints(problem, x))
    run_solver(prob, solver, False, options)
    return smallest_gamma_value(prob.status, prob.value, solver)


def solve_reference(
    problem: NavigationProblem, solver: str = "CLARABEL", solver_options: dict | None = None
) -> NavigationSolution:
    """The same program written term by term (dense, per-basis-function cost): test oracle."""
    x = ProgramVariables.create(problem)
    act = problem.active_mask
    na, mctrl = int(act.sum()), problem.n_controls
    cons = constraints(problem, x, dense=True, speed_cone=False)
    speeds = [x.speed(problem, j) for j in range(mctrl)]
    if problem.speed_bound is not None:
        for k in range(na):
            magnitude = cp.norm(cp.hstack([speeds[j][k] for j in range(mctrl)]), 2)
            cons.append(magnitude <= problem.speed_bound * x.v[k])
    if problem.gamma is not None:
        d2 = problem.d2[act]
        lhs = sum(d2[k] * x.v[k] for k in range(na))
        if problem.d2_flux is not None:  # per distance: b / v_ref on the speed's fluxes
            for row, w in zip(problem.d2_flux, x.fluxes, strict=True):
                lhs = lhs + sum(row[k] * w[k] for k in range(na) if row[k] != 0)
        cons.append(lhs <= problem.gamma * (1 - GAMMA_SLACK))
    c, qm = problem.c[act], problem.q_moment[act]
    cost = problem.q_weight * sum(qm[k] * x.v[k] for k in range(na)) + _loss_charge(problem, x)
    for k in range(na):
        scaled = cp.hstack(
            [np.sqrt(problem.control_weight[j]) * speeds[j][k] for j in range(mctrl)]
        )
        cost = cost + c[k] * cp.quad_over_lin(scaled, x.v[k])
    prob = cp.Problem(cp.Minimize(cost), cons)
    timings = run_solver(prob, solver, False, solver_options)
    return read_solution(problem, prob, x, solver, timings)
