"""The convex program: fast formulation against the term-by-term reference, its
constraints at the solution, and the pointwise guarantees of the feedback."""

import numpy as np
import pytest

from pfnav.control.feedback import DensityFeedback
from pfnav.errors import InfeasibleProblemError, InputError
from pfnav.program.problem import (
    minimum_gamma,
    solve,
    solve_checked,
    solve_reference,
)
from tests.navigation_scene import dense_grid, scene_problem


def small_problem(shape=(9, 9), method="ansdmd", **kw):
    return scene_problem(method, shape, **{"control_bound": 1.0, **kw})


@pytest.mark.parametrize("method", ["ansdmd", "upwind"])
@pytest.mark.parametrize("kw", [{}, {"curvature": 0.05}, {"gamma": "mid"}])
def test_fast_formulation_matches_reference(kw, method):
    if kw.get("gamma") == "mid":
        _, free = small_problem(method=method)
        kw = {"gamma": 0.5 * (solve(free).traversability + minimum_gamma(free))}
    if method == "upwind":  # the chain counts lost mass: budget and charge it
        kw = {**kw, "leak_budget": 0.05, "collision_budget": 0.05, "loss_penalty": 10.0}
    _, problem = small_problem(method=method, **kw)
    fast, ref = solve(problem), solve_reference(problem)
    assert fast.status == ref.status == "optimal"
    assert fast.objective == pytest.approx(ref.objective, rel=1e-5)
    assert fast.traversability == pytest.approx(ref.traversability, rel=1e-4, abs=1e-6)


def test_constraints_hold_at_the_solution(example1):
    problem, sol = example1["problem"], example1["solution"]
    assert sol.success
    assert sol.liouville_residual < 1e-6 * max(1.0, np.abs(problem.m).max())
    assert sol.traversability <= problem.gamma
    assert np.all(sol.v >= 0)
    blocked = problem.free[~problem.active_mask]
    assert np.all(sol.v[blocked] == 0) and np.all(sol.w[:, blocked] == 0)
    target_idx = np.setdiff1d(np.arange(problem.n_basis), problem.free)
    assert np.all(sol.v[target_idx] == 0)


def test_gamma_is_active_in_example1(example1):
    """Without gamma the optimum accumulates more traversability: the constraint matters."""
    from pfnav.workflow.pipeline import problem_for

    e = example1
    free = solve(problem_for(e["cfg"], e["scenario"], e["operators"], gamma=None))
    assert free.traversability > 1.3 * e["problem"].gamma
    assert e["solution"].traversability == pytest.approx(e["problem"].gamma, rel=1e-4)
    assert e["solution"].traversability <= e["problem"].gamma  # never above, not even by 1e-10


def test_control_bound_holds_pointwise(example1):
    sc, sol = example1["scenario"], example1["solution"]
    u = DensityFeedback(sc.basis, sol.v, sol.w)(dense_grid(240))
    bound = np.asarray(example1["problem"].control_bound)
    assert np.all(np.abs(u) <= bound)


def test_curvature_holds_pointwise():
    # forward motion only on this coarse 9 x 9 basis is feasible for small C (|u2| <= 20 u1);
    # the guarantee under test does not depend on C
    c = 0.05
    basis, problem = small_problem(curvature=c)
    sol = solve(problem)
    assert sol.success
    u = DensityFeedback(basis, sol.v, sol.w)(dense_grid())
    assert np.all(u[:, 0] >= 0)
    assert np.all(c * np.abs(u[:, 1]) <= u[:, 0])


def test_infeasible_gamma_raises_with_status_and_the_smallest_gamma(example1):
    from pfnav.workflow.pipeline import problem_for

    e = example1
    problem = problem_for(e["cfg"], e["scenario"], e["operators"], gamma=0.01)
    with pytest.raises(
        InfeasibleProblemError, match=r"gamma=0.01; the smallest feasible gamma is about"
    ) as info:
        solve_checked(problem)
    assert info.value.status.startswith("infeasible")


@pytest.mark.parametrize(
    "kw, match",
    [
        ({"gamma": -1.0}, r"gamma=-1.0; expected a positive"),
        ({"control_bound": [1.0, 0.0]}, r"control_bound=\[1.0, 0.0\]; expected positive"),
        ({"curvature": -2.0}, r"curvature C=-2.0"),
        ({"traversability": lambda x: -np.ones(len(x))}, r"traversability value -1 on X"),
        ({"traversability": lambda x: np.full(len(x), np.nan)}, r"traversability value nan"),
        ({"sink_margin": -0.79}, r"no basis centre lies in the sink"),
    ],
)
def test_bad_program_input_is_named(kw, match):
    with pytest.raises(InputError, match=match):
        small_problem(**kw)


def test_unit_cost_weights_option_changes_only_the_weights():
    _, a = small_problem()
    _, b = small_problem(unit_cost_weights=True)
    assert np.all(b.c == 1.0) and not np.allclose(a.c, 1.0)
    assert np.array_equal(a.m, b.m)
