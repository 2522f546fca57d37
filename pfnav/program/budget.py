"""The traversability budget of a solve: none, a given gamma, or a factor over the smallest
feasible gamma (:class:`Budget`), and the solve under it (:func:`solve_budgeted`).

A factor over the smallest feasible gamma (``gamma_over_min``) is the planning objective
that binds on every map: gamma = f x the program's own smallest ``d2 v`` (an LP, or the
linear MDP on the policy-iteration path), so that the program minimises ``E[∫ b dt]``
first and spends the slack ``f - 1`` on time and control effort. A fixed gamma means
different things on different maps (Example 1's 0.6, Example 2's 0.7); no budget lets the
program trade traversability against time freely. One function serves ``pfnav plan``,
the library's :class:`pfnav.planning.Planner` and the workflow's stages.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from pfnav.errors import InfeasibleProblemError, InputError
from pfnav.profiling import optional_stage
from pfnav.program.mdp import minimum_gamma_pi
from pfnav.program.problem import NavigationProblem, NavigationSolution, smallest_gamma_value
from pfnav.program.solve import (
    POLICY_ITERATION,
    SOLVE_PATHS,
    minimum_gamma,
    policy_iteration_solution,
    policy_on_basis,
    solve,
    solve_via,
)


@dataclass(frozen=True)
class Budget:
    """``gamma`` (b x time units of the program, None: no row) or ``over_min`` (a factor
    >= 1 over the smallest feasible gamma); at most one of them. ``loss_over_min``: the
    loss budgets set this fraction of the mass above what the smallest-gamma point loses
    (:func:`relative_loss_budgets`, by policy iteration whichever path solves the budgeted
    program; the forward-only car), None: the problem's own budgets."""

    gamma: float | None = None
    over_min: float | None = None
    loss_over_min: float | None = None

    def __post_init__(self):
        if self.gamma is not None and self.over_min is not None:
            raise InputError(
                f"gamma={self.gamma!r} and gamma_over_min={self.over_min!r}; expected at most one"
            )
        if self.gamma is not None and not (np.isfinite(self.gamma) and self.gamma > 0):
            raise InputError(f"gamma {self.gamma!r}; expected a positive number or none")
        if self.over_min is not None and not (np.isfinite(self.over_min) and self.over_min >= 1):
            raise InputError(f"gamma_over_min {self.over_min!r}; expected a number >= 1")
        lo = self.loss_over_min
        if lo is not None and not (np.isfinite(lo) and 0 <= lo <= 1):
            raise InputError(
                f"loss_budget_over_min {lo!r}; expected a fraction of the mass in [0, 1] or none"
            )

    @classmethod
    def from_program(cls, program: dict) -> Budget:
        """The budget of a config ``program`` section (keys ``gamma``, ``gamma_over_min``,
        ``loss_budget_over_min``)."""
        return cls(
            program.get("gamma"), program.get("gamma_over_min"), program.get("loss_budget_over_min")
        )

    @property
    def needs_minimum(self) -> bool:
        return self.over_min is not None


def infeasible_at_any_gamma() -> InfeasibleProblemError:
    """The error of a program whose smallest-gamma problem is infeasible (status
    ``"infeasible"``: no budget makes it feasible; a planner reports an unreachable goal)."""
    return InfeasibleProblemError(
        "the program has no feasible point at any gamma (its smallest-gamma problem is "
        "infeasible); expected a target reachable from h0",
        "infeasible",
    )


@dataclass(frozen=True)
class BudgetedSolution:
    """A solve under a :class:`Budget`: the solution, the gamma solved with (None: no row)
    and the smallest feasible gamma where it was computed (program units)."""

    solution: NavigationSolution
    gamma: float | None
    min_gamma: float | None
    #: the smallest-gamma MDP's policy ``(n_blocks, P)`` on the policy-iteration path (a
    #: warm start of a later solve, :mod:`pfnav.planning.update`); None otherwise
    min_policy: np.ndarray | None = dataclasses.field(default=None, repr=False)
    #: the loss budgets solved with where they were set relative to the smallest-gamma point's
    #: (:func:`relative_loss_budgets`): ``collision_at_min_gamma``,
    #: ``leak_at_min_gamma``, ``collision_budget``, ``leak_budget`` (fractions of the mass)
    losses: dict | None = None
    #: the sparse LUs of the smallest gamma where its policy was kept
    min_gamma_iterations: int | None = None


def solve_budgeted(
    problem: NavigationProblem,
    budget: Budget,
    solver: str = "CLARABEL",
    solver_options: dict | None = None,
    profile=None,
    with_minimum: bool = False,
    units: tuple[float, str] = (1.0, ""),
    min_gamma: float | None = None,
    warm=None,
    min_start: np.ndarray | None = None,
) -> BudgetedSolution:
    """Solve ``problem`` (its own ``gamma`` ignored) under ``budget``.

    ``with_minimum``: compute the smallest feasible gamma even where the budget does not
    need it (to report it, and to refuse a given gamma below it before the solve).
    ``units``: ``(factor, name)`` that turn program gammas into the caller's units in
    messages (a plan's frame -> b x seconds). ``min_gamma``: the smallest feasible gamma
    where the caller computed it already (it is not computed again; under
    ``budget.loss_over_min`` it is :func:`relative_loss_budgets`' own, always computed).
    Stages ``min_gamma`` (where computed) and ``solve`` of ``profile`` (a
    :class:`pfnav.profiling.StageProfile`, or None). Raises
    :class:`pfnav.errors.InfeasibleProblemError` (status ``"infeasible"``) when no gamma is
    feasible, and :class:`InputError` for a given gamma below the smallest feasible one
    (where that was computed).

    On the policy-iteration path the smallest gamma's policy is kept (``min_policy`` of the
    result) and both solves may start from an earlier one's (an update of a plan,
    :mod:`pfnav.planning.update`): ``warm`` the budgeted solve (a
    :class:`pfnav.program.mdp_warm.WarmStart`), ``min_start`` the smallest gamma's (rates
    ``(n_blocks, n_active)``). Neither changes the optimum.
    """
    path = SOLVE_PATHS[solve_via(solver, (solver_options or {}).get("via"))]
    options = {k: v for k, v in (solver_options or {}).items() if k != "via"}
    if min_start is not None and path.minimum_policy is None:
        raise InputError(
            f"a smallest-gamma start on the {path.name!r} path; expected via='policy_iteration'"
        )
    g_min = min_gamma
    gamma = budget.gamma
    losses = least = None
    if budget.loss_over_min is not None:
        # the budgets and the smallest gamma are the smallest-gamma MDP's (policy iteration)
        # whichever path solves the budgeted program
        with optional_stage(profile, "min_gamma"):
            problem, g_min, losses, least = relative_loss_budgets(
                problem, budget.loss_over_min, min_start
            )
    if budget.needs_minimum or with_minimum:
        if g_min is None:
            with optional_stage(profile, "min_gamma"):
                if path.minimum_policy is None:
                    g_min = minimum_gamma(
                        dataclasses.replace(problem, gamma=None), solver, solver_options
                    )
                else:
                    g_min, least = path.minimum_policy(problem, options, min_start)
        if g_min is None:
            raise infeasible_at_any_gamma()
        if budget.needs_minimum:
            gamma = float(budget.over_min) * g_min
        elif gamma is not None and gamma < g_min * (1 + 1e-6):
            f, name = units
            raise InputError(
                f"gamma={gamma * f:g} is infeasible: the smallest feasible gamma (expected "
                f"accumulated traversability{name}) is about {g_min * f:.4g}; expected a "
                "larger gamma or 'auto'"
            )
    with optional_stage(profile, "solve"):
        sol = solve(
            dataclasses.replace(problem, gamma=gamma),
            solver,
            solver_options=solver_options,
            warm=warm,
        )
    min_policy = min_iterations = None
    if least is not None and least.rates is not None:
        min_policy, min_iterations = policy_on_basis(problem, least.rates), int(least.iterations)
    return BudgetedSolution(sol, gamma, g_min, min_policy, losses, min_iterations)


#: the smallest gamma's charge on lost mass for a plan (policy iteration's ``loss_charge``,
#: :func:`pfnav.program.mdp_car.loss_charges`). Measured on the README's car on hill_and_pit: at
#: 100 (the library's default) its smallest gamma was 3.94 against the LP's 0.99 and the
#: plan 8.6 x fast marching (the policies that lose the least mass take costly detours);
#: at 1: 1.04 and 1.37 x. On the car suite's seeds 3 / 16 / 17 / 1003: 1.04 / 1.13 / 1.43 /
#: 1.36 x fast marching at 1, 1.04 / 1.17 / 1.44 / 1.36 at 100
PLAN_LOSS_CHARGE = 1.0


def relative_loss_budgets(problem: NavigationProblem, loss_budget: float, start=None):
    """The forward-only car's loss budgets, ``loss_budget`` above the mass the smallest-gamma
    point loses, and the smallest gamma (policy iteration).

    The chain's jumps spread mass in heading and position however the car steers, and a
    forward-only car cannot take the spread back: next to an obstacle or a face some of it
    is lost (the obstacle-ahead family of tests/planning/test_car_obstacle_ahead.py: 6-26 % at 2-4
    turning radii and 25 x 25 x 8 centres, where every deterministic car reaches). A fixed
    budget then refuses goals the car reaches; so the budget is relative, as the gamma
    budget is: the smallest-gamma MDP charges lost mass at the order of the costs to go
    (:func:`pfnav.program.mdp_car.loss_charges`), its point loses ``collision_at_min_gamma`` /
    ``leak_at_min_gamma``, and the program may lose ``loss_budget`` more of each. ``start``:
    rates ``(n_blocks, n_active)`` to start the smallest-gamma iteration from (an update's
    earlier policy; the optimum does not depend on it). Returns ``(problem with those
    budgets, smallest gamma, losses, the smallest-gamma result)``; raises
    :class:`pfnav.errors.InfeasibleProblemError` (status ``"infeasible"``) where no policy
    reaches the sink.
    """
    probe = dataclasses.replace(problem, gamma=None, collision_budget=1.0, leak_budget=1.0)
    least = minimum_gamma_pi(probe, {"loss_charge": PLAN_LOSS_CHARGE}, start)
    g_min = smallest_gamma_value(least.status, least.objective, POLICY_ITERATION)
    if g_min is None:
        raise infeasible_at_any_gamma()
    point = policy_iteration_solution(probe, least)
    losses = {
        "collision_at_min_gamma": float(point.collision_mass),
        "leak_at_min_gamma": float(point.leak_mass),
        "collision_budget": min(1.0, float(point.collision_mass) + float(loss_budget)),
        "leak_budget": min(1.0, float(point.leak_mass) + float(loss_budget)),
    }
    out = dataclasses.replace(
        problem, collision_budget=losses["collision_budget"], leak_budget=losses["leak_budget"]
    )
    return out, g_min, losses, least
