"""How the navigation program is solved: the solve paths and their smallest gamma.

:data:`SOLVE_PATHS` names each way of solving a :class:`pfnav.program.problem.NavigationProblem`
(:func:`solve`): its conic form assembled in scipy.sparse and solved by Clarabel directly
(``"conic"``, :mod:`pfnav.program.conic`), the cvxpy build with any solver (``"cvxpy"``,
:mod:`pfnav.program.cvxpy_form`), or, on the chain, policy iteration (``"policy_iteration"``,
:mod:`pfnav.program.mdp`, :mod:`pfnav.program.mdp_losses` for loss budgets). Each path
also gives the program's smallest feasible gamma (:func:`minimum_gamma`).
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Callable
from dataclasses import dataclass, replace

import numpy as np

from pfnav.errors import InputError
from pfnav.program.conic import ACCEPT_INACCURATE, conic_program, solve_conic
from pfnav.program.cvxpy_form import minimum_gamma_cvxpy, solve_cvxpy
from pfnav.program.mdp_losses import minimum_gamma_collision, solve_loss_budgets
from pfnav.program.problem import (
    GAMMA_SLACK,
    NavigationProblem,
    NavigationSolution,
    smallest_gamma_value,
    solution_from_values,
)


def _solve_conic(problem, solver, verbose, options, gamma_bound) -> NavigationSolution:
    """The program's conic form assembled directly and solved by ``clarabel`` (:mod:`pfnav.program.conic`)."""
    t0 = time.perf_counter()
    program = conic_program(problem, gamma_bound)
    assembled = time.perf_counter() - t0
    if verbose:
        options["verbose"] = True
    res = solve_conic(program, options)
    values = None if res.x is None else program.split(res.x)
    timings = {
        "conic_assemble": assembled,
        "solve": res.timings["solve"],
        "clarabel_setup": res.timings["setup"],
        "iterations": res.iterations,
    }
    sol = solution_from_values(problem, res.status, res.objective, values, solver, timings)
    if res.residuals is None:
        return sol
    # the point's own residuals are reported; an 'optimal_inaccurate' point within
    # ACCEPT_INACCURATE of them is a solution (its status stays 'optimal_inaccurate')
    certificate = {"conic_residuals": {**res.residuals, "tolerance": ACCEPT_INACCURATE}}
    return replace(sol, success=sol.success or res.verified, certificate=certificate)


def _warm_policy_iteration(problem, options, gamma_bound, warm) -> NavigationSolution:
    """The chain's program as an MDP, solved by policy iteration (:mod:`pfnav.program.mdp`; loss
    budgets that can bind by the search for their multipliers, :mod:`pfnav.program.mdp_losses`),
    from an earlier solve's policy and multiplier (a :class:`pfnav.program.mdp_warm.WarmStart`,
    or None)."""
    return policy_iteration_solution(
        problem, solve_loss_budgets(problem, gamma_bound, options, warm)
    )


def _solve_policy_iteration(problem, solver, verbose, options, gamma_bound) -> NavigationSolution:
    return _warm_policy_iteration(problem, options, gamma_bound, None)


def policy_iteration_solution(problem, res) -> NavigationSolution:
    """The frozen result of :func:`pfnav.program.mdp.solve_policy_iteration`'s ``res`` on ``problem``
    (its certificate, value function and policy on the full basis)."""
    values = None if res.v is None else (res.v, res.fluxes)
    timings = {**res.timings, "iterations": res.iterations}
    certificate = {
        "multiplier": res.multiplier,
        "dual_bound": res.dual_bound,
        "gap": res.gap,
        "bellman_residual": res.bellman_residual,
        "collision_multiplier": res.collision_multiplier,
        "leak_multiplier": res.leak_multiplier,
    }
    sol = solution_from_values(
        problem, res.status, res.objective, values, POLICY_ITERATION, timings
    )
    value = None
    if res.value is not None:
        value = np.zeros(problem.n_basis)  # the sink: nothing left to pay
        value[problem.free] = np.nan
        value[problem.active] = res.value
    policy = None if res.rates is None else policy_on_basis(problem, res.rates)
    return replace(sol, certificate=certificate, value=value, policy=policy)


def policy_on_basis(problem, rates: np.ndarray) -> np.ndarray:
    """A policy's rates on the program's active centres ``(n_blocks, n_active)`` on the
    whole basis ``(n_blocks, P)`` (0 elsewhere)."""
    out = np.zeros((rates.shape[0], problem.n_basis))
    out[:, problem.active] = rates
    return out


def _minimum_gamma_conic(problem, solver, options):
    res = solve_conic(conic_program(problem, None, objective="traversability"), options)
    # an 'optimal_inaccurate' LP point within ACCEPT_INACCURATE of its residuals is its value
    status = "optimal" if res.verified else res.status
    return smallest_gamma_value(status, res.objective, "CLARABEL")


def _minimum_gamma_policy_iteration(problem, solver, options):
    return minimum_gamma_policy(problem, options)[0]


def minimum_gamma_policy(problem, options: dict | None = None, start=None):
    """The smallest gamma on the policy-iteration path with its policy: ``(gamma or None,
    the :class:`pfnav.program.mdp.PolicyIterationResult`)``; ``start``: rates ``(n_blocks,
    n_active)`` to start the iteration from (an earlier smallest-gamma policy)."""
    res = minimum_gamma_collision(dataclasses.replace(problem, gamma=None), options, start)
    return smallest_gamma_value(res.status, res.objective, POLICY_ITERATION), res


#: the solver name a policy-iteration solution reports
POLICY_ITERATION = "POLICY_ITERATION"


@dataclass(frozen=True)
class SolvePath:
    """One way of solving the program: the program and its smallest-gamma LP."""

    name: str
    solve: Callable
    minimum_gamma: Callable
    #: the path works with this cvxpy solver name only (None: any)
    only_solver: str | None = None
    #: ``(problem, options, gamma_bound, warm)`` -> solution from an earlier solve's
    #: policy (:class:`pfnav.program.mdp_warm.WarmStart`; None: the path has no warm start)
    warm_solve: Callable | None = None
    #: ``(problem, options, start)`` -> ``(smallest gamma, result with its policy)``
    #: (:func:`minimum_gamma_policy`; None: the path's smallest gamma has no policy)
    minimum_policy: Callable | None = None


#: how :func:`solve` solves the program: its conic form directly with Clarabel, through
#: cvxpy (any solver), or, for the chain, as an MDP by policy iteration
SOLVE_PATHS = {
    p.name: p
    for p in (
        SolvePath("conic", _solve_conic, _minimum_gamma_conic, "CLARABEL"),
        SolvePath("cvxpy", solve_cvxpy, minimum_gamma_cvxpy),
        SolvePath(
            "policy_iteration",
            _solve_policy_iteration,
            _minimum_gamma_policy_iteration,
            warm_solve=_warm_policy_iteration,
            minimum_policy=minimum_gamma_policy,
        ),
    )
}
VIAS = tuple(SOLVE_PATHS)


def solve_via(solver: str, via: str | None) -> str:
    """The path :func:`solve` uses: ``via`` if given, else ``"conic"`` for Clarabel (the
    direct path exists for Clarabel only) and ``"cvxpy"`` for any other solver.
    ``"policy_iteration"`` ignores ``solver`` (it is pfnav's own, :mod:`pfnav.program.mdp`)."""
    if via is None:
        return "conic" if solver == "CLARABEL" else "cvxpy"
    if via not in SOLVE_PATHS:
        raise InputError(f"via={via!r}; expected one of {VIAS}")
    only = SOLVE_PATHS[via].only_solver
    if only is not None and solver != only:
        raise InputError(f"via={via!r} calls {only} directly; got solver={solver!r}")
    return via


def _split_via(solver, via, solver_options):
    options = dict(solver_options or {})
    via = solve_via(solver, via if via is not None else options.pop("via", None))
    options.pop("via", None)
    return SOLVE_PATHS[via], options


def solve(
    problem: NavigationProblem,
    solver: str = "CLARABEL",
    verbose: bool = False,
    solver_options: dict | None = None,
    via: str | None = None,
    warm=None,
) -> NavigationSolution:
    """Solve the program with sparse generators and one vectorised cone for the cost.

    ``via`` (:data:`SOLVE_PATHS`, :func:`solve_via`): ``"conic"`` (the default for Clarabel)
    assembles the program's conic form directly (:mod:`pfnav.program.conic`) and calls ``clarabel``;
    ``"cvxpy"`` builds it through cvxpy (the reference of the fast path; any solver cvxpy
    knows); ``"policy_iteration"`` solves the chain's program with zero loss budgets as a
    Markov decision problem (:mod:`pfnav.program.mdp`; the same optimum, tested against the conic
    path, with a duality gap in ``certificate``). ``solver_options`` may also carry ``via``.
    ``solver_options`` go to the solver (e.g. Clarabel's ``tol_feas``: on coarse chains the
    primal residual can stall just above Clarabel's default 1e-8, which is reported as
    ``optimal_inaccurate``; the residual reached is recorded as ``liouville_residual``).
    On the conic path an ``optimal_inaccurate`` point is a solution (``success``, its
    status kept) where pfnav's own residuals of it are within
    :data:`pfnav.program.conic.ACCEPT_INACCURATE` (:func:`pfnav.program.conic.kkt_residuals`:
    every row and cone recomputed from ``x``, the dual's rows, the duality gap); they are
    the solution's ``certificate["conic_residuals"]``. ``warm``: an earlier solve's policy
    and multiplier to start from (:class:`pfnav.program.mdp_warm.WarmStart`; the
    policy-iteration path only, the optimum does not depend on it).
    """
    path, options = _split_via(solver, via, solver_options)
    gamma_bound = None if problem.gamma is None else problem.gamma * (1 - GAMMA_SLACK)
    if warm is None:
        return path.solve(problem, solver, verbose, options, gamma_bound)
    if path.warm_solve is None:
        raise InputError(
            f"a warm start on the {path.name!r} path; expected via='policy_iteration' (the "
            "only path that starts from an earlier policy)"
        )
    return path.warm_solve(problem, options, gamma_bound, warm)


def minimum_gamma(
    problem: NavigationProblem,
    solver: str = "CLARABEL",
    solver_options: dict | None = None,
    via: str | None = None,
) -> float | None:
    """Smallest ``d2 v`` over the program's other constraints (an LP; on the policy-iteration
    path the linear MDP); None if infeasible. ``via`` as for :func:`solve`."""
    path, options = _split_via(solver, via, solver_options)
    return path.minimum_gamma(problem, solver, options)


def solve_checked(
    problem: NavigationProblem,
    solver: str = "CLARABEL",
    verbose: bool = False,
    solver_options: dict | None = None,
    via: str | None = None,
) -> NavigationSolution:
    """:func:`solve`, raising :class:`InfeasibleProblemError` (with the smallest feasible
    gamma when gamma is what makes it infeasible) instead of returning a failed result."""
    result = solve(problem, solver, verbose, solver_options, via)
    if not result.success:
        min_gamma = None
        if problem.gamma is not None and result.status.startswith("infeasible"):
            min_gamma = minimum_gamma(problem, solver, solver_options, via)
        result.check(problem.gamma, min_gamma)
    return result
