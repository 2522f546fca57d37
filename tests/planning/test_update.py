"""Incremental plans (pfnav.planning.update, pfnav.program.mdp_warm): an update equals a plan from
nothing on the changed task, to the solver's tolerance."""

import numpy as np
import pytest

from pfnav.errors import InputError
from pfnav.planning import Planner
from pfnav.program.chain_mdp import chain_mdp, initial_policy
from pfnav.program.mdp import solve_policy_iteration
from pfnav.program.mdp_warm import WarmStart, proper_centres, start_policy

EXTENT = (0.0, 8.0, 0.0, 8.0)
START, GOAL = (1.0, 1.0), (7.0, 7.0)


def _hills(n=40):
    a = np.linspace(EXTENT[0], EXTENT[1], n)
    x1, x2 = np.meshgrid(a, a, indexing="ij")
    return 0.1 + np.exp(-((x1 - 4) ** 2 + (x2 - 4.5) ** 2) / 2.0)


@pytest.fixture(scope="module")
def planned():
    planner = Planner(n_rbf=20, baseline="none").fit(EXTENT)
    b = _hills()
    return planner, b, planner.plan(b, EXTENT, START, GOAL, goal_radius=0.8)


def _fresh(planner, values, start=START, goal=GOAL, mask=None):
    return (
        Planner(planner.settings)
        ._share(planner)
        .plan(values, EXTENT, start, goal, goal_radius=0.8, obstacle_mask=mask)
    )


def _assert_same(update, fresh):
    a, b = update.solution, fresh.solution
    assert a.objective == pytest.approx(b.objective, rel=1e-6)
    assert a.traversability == pytest.approx(b.traversability, rel=1e-6)
    assert update.min_gamma == pytest.approx(fresh.min_gamma, rel=1e-8)
    assert update.gamma == pytest.approx(fresh.gamma, rel=1e-8)
    assert np.array_equal(np.isfinite(a.value), np.isfinite(b.value))
    ok = np.isfinite(b.value)
    # the value is the one at the bracket's feasible end: the multiplier is known to the
    # bracket's width, so V agrees to about that relative tolerance
    assert np.abs(a.value[ok] - b.value[ok]).max() <= 1e-4 * np.abs(b.value[ok]).max()
    assert np.abs(a.v - b.v).max() <= 1e-5 * np.abs(b.v).max()
    assert update.certificate["gap"] <= 1e-7 * abs(a.objective)
    assert update.reached == fresh.reached


def test_an_update_of_b_equals_a_plan_from_nothing(planned):
    planner, b, plan = planned
    i, j = _on_path(plan, b)
    window = (i - 4, i + 4, j - 4, j + 4)
    tile = b[i - 4 : i + 4, j - 4 : j + 4] + 0.8  # on the plan's path: the optimum moves
    lines = []
    update = planner.replan(plan, window=window, values=tile, log=lines.append)
    changed = b.copy()
    changed[i - 4 : i + 4, j - 4 : j + 4] = tile
    fresh = _fresh(planner, changed)
    assert update.solution.traversability != pytest.approx(plan.solution.traversability, rel=1e-3)
    _assert_same(update, fresh)
    assert any("reused the model" in line for line in lines)
    (record,) = update.updates
    assert record["changed"] == [f"b on cells [{i - 4}:{i + 4}, {j - 4}:{j + 4}]"]
    its = record["iterations"]
    assert its["solve"] < fresh.solution.timings["iterations"]
    assert update.record()["updates"][0]["iterations"] == its
    assert "updates" not in plan.record()
    # an update of the update starts from its smallest-gamma policy as well
    assert update.state.min_policy is not None
    again = planner.replan(update, window=window, values=b[i - 4 : i + 4, j - 4 : j + 4])
    _assert_same(again, _fresh(planner, b))
    assert len(again.updates) == 2


def _on_path(plan, b):
    """The map cell of the plan's path half-way along it."""
    x = plan.path[len(plan.path) // 2]
    n = b.shape[0] - 1
    return tuple(
        int(round((x[k] - EXTENT[2 * k]) / (EXTENT[2 * k + 1] - EXTENT[2 * k]) * n)) for k in (0, 1)
    )


def test_an_update_of_the_obstacle_mask_equals_a_plan_from_nothing(planned):
    planner, b, plan = planned
    i, j = _on_path(plan, b)
    tile = np.zeros((6, 6), bool)
    tile[1:5, 1:5] = True
    update = planner.replan(plan, window=(i - 3, i + 3, j - 3, j + 3), obstacle_mask=tile)
    mask = np.zeros(b.shape, bool)
    mask[i - 3 : i + 3, j - 3 : j + 3] = tile
    fresh = _fresh(planner, b, mask=mask)
    _assert_same(update, fresh)
    assert update.solution.objective > plan.solution.objective
    assert "+16 / -0 cells" in update.updates[0]["changed"][0]


@pytest.mark.parametrize("change", [{"goal": (6.5, 2.0)}, {"start": (2.0, 6.0)}])
def test_a_new_goal_or_start_reuses_the_operators_and_equals_a_fresh_plan(planned, change):
    planner, b, plan = planned
    update = planner.replan(plan, **change)
    fresh = _fresh(planner, b, start=change.get("start", START), goal=change.get("goal", GOAL))
    _assert_same(update, fresh)
    # the budgeted solve starts cold where the multiplier moves far (pfnav.planning.update)
    assert update.updates[-1]["warm_start"] is False
    # a plan of a new goal on the fitted model is the plan of a planner that learnt afresh
    if "goal" in change:
        lines = []
        reuse = planner.plan(b, EXTENT, START, change["goal"], goal_radius=0.8, log=lines.append)
        assert any("reused the model" in line for line in lines)
        alone = Planner(n_rbf=20, baseline="none").plan(
            b, EXTENT, START, change["goal"], goal_radius=0.8
        )
        assert reuse.solution.objective == alone.solution.objective
        assert np.array_equal(reuse.path, alone.path)


def test_updates_refuse_bad_changes_and_plans_without_state(planned):
    planner, b, plan = planned
    with pytest.raises(InputError, match=r"window \(0, 50, 0, 5\)"):
        planner.replan(plan, window=(0, 50, 0, 5), values=np.ones((50, 5)))
    with pytest.raises(InputError, match=r"values tile of shape \(2, 2\)"):
        planner.replan(plan, window=(0, 3, 0, 3), values=np.ones((2, 2)))
    with pytest.raises(InputError, match="boolean array"):
        planner.replan(plan, window=(0, 2, 0, 2), obstacle_mask=np.ones((2, 2)))
    with pytest.raises(InputError, match="without a window"):
        planner.replan(plan, values=b)
    with pytest.raises(InputError, match="nothing to change"):
        planner.replan(plan)
    conic = Planner(n_rbf=12, baseline="none", solve_via="conic").plan(
        b, EXTENT, START, GOAL, goal_radius=1.2
    )
    with pytest.raises(InputError, match="cannot be updated"):
        planner.replan(conic, goal=(6.0, 6.0))


def test_an_update_of_a_noise_aware_plan_equals_a_plan_from_nothing(planned):
    """A noise-aware plan's update runs the same solve as a plan (the collision row's
    multiplier search, pfnav.program.mdp_losses, warm-started) and ends at its optimum."""
    _, b, _ = planned
    a = np.linspace(EXTENT[0], EXTENT[1], b.shape[0])
    x1, x2 = np.meshgrid(a, a, indexing="ij")
    mask = (x1 - 4) ** 2 + (x2 - 4) ** 2 < 1.0  # a disc on the way: the budget binds
    noisy = Planner(n_rbf=12, baseline="none", noise=0.2, collision_probability=0.002, gamma=20)
    noisy.fit(EXTENT)
    plan = noisy.plan(b, EXTENT, START, GOAL, goal_radius=1.2, obstacle_mask=mask)
    update = noisy.replan(plan, goal=(6.0, 6.5))
    fresh = (
        Planner(noisy.settings)
        ._share(noisy)
        .plan(b, EXTENT, START, (6.0, 6.5), goal_radius=1.2, obstacle_mask=mask)
    )
    _assert_same(update, fresh)
    assert update.certificate["collision_multiplier"] > 0
    assert update.solution.collision_mass == pytest.approx(0.002, rel=1e-9)


def test_a_warm_start_finds_the_cold_optimum_and_checks_its_policy():
    from pfnav.program.mdp import minimum_gamma_pi
    from tests.navigation_scene import scene_problem

    _, problem = scene_problem("upwind", boundary_layers=1, control_bound=[1.0, 1.0])
    least = minimum_gamma_pi(problem)
    again = minimum_gamma_pi(problem, start=least.rates)
    assert again.objective == pytest.approx(least.objective, rel=1e-12)
    assert again.iterations < least.iterations
    bound = 1.2 * least.objective
    cold = solve_policy_iteration(problem, bound)
    assert cold.multiplier > 0
    warm = solve_policy_iteration(problem, bound, warm=WarmStart(cold.rates, cold.multiplier))
    assert warm.objective == pytest.approx(cold.objective, rel=1e-8)
    assert warm.gap <= 1e-8 * abs(warm.objective)
    assert warm.iterations < cold.iterations
    # a bound that does not bind: the warm search ends at lambda = 0 as the cold one
    loose = solve_policy_iteration(problem, 1e6, warm=WarmStart(cold.rates, cold.multiplier))
    assert loose.multiplier == 0.0
    assert loose.objective == pytest.approx(
        solve_policy_iteration(problem, 1e6).objective, rel=1e-9
    )
    mdp = chain_mdp(problem)
    # a policy of zero rates reaches nothing: every centre gets the initial policy's move
    empty = start_policy(mdp, np.zeros_like(cold.rates), initial_policy(mdp))
    assert empty.reset == mdp.n and proper_centres(mdp, empty.rates).all()
    assert np.array_equal(empty.rates, initial_policy(mdp))
    assert start_policy(mdp, cold.rates, initial_policy(mdp)).reset == 0
    with pytest.raises(InputError, match="warm-start rates of shape"):
        start_policy(mdp, cold.rates[:, :5], initial_policy(mdp))
    with pytest.raises(InputError, match="above the control bounds"):
        start_policy(mdp, 10 * cold.rates + 10, initial_policy(mdp))
