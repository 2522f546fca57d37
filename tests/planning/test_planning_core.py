"""The planning core: pfnav.Planner / pfnav.plan, the budget, model reuse, the corridor path."""

import numpy as np
import pytest

import pfnav
from pfnav.errors import InputError
from pfnav.learning.basis import GaussianRBFGrid
from pfnav.planning import PlanSettings, choose_resolution, plan_to_goal
from pfnav.planning.refinement import corridor_snapshots, path_corridor
from pfnav.program.budget import Budget, solve_budgeted
from pfnav.program.solve import minimum_gamma, solve
from pfnav.world.dynamics import SingleIntegrator
from pfnav.world.sets import Box, Disc


def _hills(n=40, extent=(0.0, 8.0, 0.0, 8.0)):
    a = np.linspace(extent[0], extent[1], n)
    x1, x2 = np.meshgrid(a, a, indexing="ij")
    b = 0.1 + np.exp(-((x1 - 4) ** 2 + (x2 - 4.5) ** 2) / 2.0)
    return b, extent


def test_budget_checks_and_the_factor_over_the_smallest_gamma():
    from tests.navigation_scene import scene_problem

    with pytest.raises(InputError, match="at most one"):
        Budget(gamma=1.0, over_min=1.1)
    with pytest.raises(InputError, match="gamma_over_min 0.5"):
        Budget(over_min=0.5)
    _, problem = scene_problem("upwind", boundary_layers=1, control_bound=[1.0, 1.0])
    options = {"via": "policy_iteration"}
    g_min = minimum_gamma(problem, solver_options=options)
    solved = solve_budgeted(problem, Budget(over_min=1.2), solver_options=options)
    assert solved.min_gamma == pytest.approx(g_min)
    assert solved.gamma == pytest.approx(1.2 * g_min)
    assert solved.solution.traversability <= solved.gamma * (1 + 1e-7)
    # a given gamma is the same solve as the program's own gamma
    direct = solve(
        problem.__class__(**{**problem.__dict__, "gamma": solved.gamma}), solver_options=options
    )
    again = solve_budgeted(problem, Budget(gamma=solved.gamma), solver_options=options)
    assert again.solution.objective == pytest.approx(direct.objective, rel=1e-9)
    with pytest.raises(InputError, match="is infeasible"):
        solve_budgeted(
            problem, Budget(gamma=0.5 * g_min), solver_options=options, with_minimum=True
        )


def test_top_level_plan_and_planner_reuse_the_model():
    b, extent = _hills()
    plan = pfnav.plan(b, extent=extent, start=(1, 1), goal=(7, 7), goal_radius=0.8, n_rbf=20)
    assert plan.reached and not plan.collided
    assert plan.solution.solver == "POLICY_ITERATION" and plan.feedback_form == "value"
    assert plan.gamma == pytest.approx(1.01 * plan.min_gamma, rel=1e-9)
    assert plan.baseline_ratio is not None and plan.baseline_ratio >= 0.97
    assert plan.certificate["gap"] <= 1e-7 * abs(plan.solution.objective)
    lines = []
    planner = pfnav.Planner(n_rbf=20)
    first = planner.plan(b, extent=extent, start=(1, 1), goal=(7, 7), goal_radius=0.8)
    second = planner.plan(
        b, extent=extent, start=(7, 1), goal=(1, 7), goal_radius=0.8, log=lines.append
    )
    assert len(planner.models_) == 1
    assert any("reused the model" in line for line in lines)
    assert "operators" not in second.stages and "snapshots" not in second.stages
    # reuse changes nothing: the same plan as a fresh planner's
    fresh = pfnav.Planner(n_rbf=20).plan(
        b, extent=extent, start=(7, 1), goal=(1, 7), goal_radius=0.8
    )
    assert np.array_equal(second.path, fresh.path)
    assert np.array_equal(first.path, plan.path)
    fitted = pfnav.Planner(n_rbf=20).fit(extent)
    assert len(fitted.models_) == 1
    with pytest.raises(InputError, match="fit with n_rbf 'auto'"):
        pfnav.Planner().fit(extent)


def test_the_readme_snippet_runs():
    b = np.loadtxt("data/terrains/hill_and_pit.csv", delimiter=",")
    plan = pfnav.plan(b, extent=(0, 7, 0, 7), start=(6, 6), goal=(1, 1), goal_radius=0.5)
    assert plan.reached and plan.baseline_ratio < 1.3
    planner = pfnav.Planner(vehicle="point")
    plan2 = planner.plan(b, extent=(0, 7, 0, 7), start=(5, 1), goal=(1, 6), goal_radius=0.5)
    assert plan2.reached


def test_path_corridor_is_the_distance_band():
    basis = GaussianRBFGrid(Box([0, 0], [10, 10]), (51, 51))
    path = np.array([[1.0, 5.0], [9.0, 5.0]])
    mask = path_corridor(basis, path, 1.0, keep=(Disc((1.0, 9.0), 0.5),))
    c = basis.centres
    band = (np.abs(c[:, 1] - 5) <= 1.0 + 1e-9) & (c[:, 0] >= 0.99) & (c[:, 0] <= 9.01)
    assert np.all(mask[band])  # every centre within the band is kept
    far = np.hypot(np.maximum(np.abs(c[:, 0] - 5) - 4, 0), c[:, 1] - 5) > 1.0 + 0.2 + 1e-9
    assert not np.any(mask[far & (np.hypot(c[:, 0] - 1, c[:, 1] - 9) > 0.5)])
    assert np.all(mask[np.hypot(c[:, 0] - 1, c[:, 1] - 9) <= 0.5])
    with pytest.raises(InputError, match="half-width"):
        path_corridor(basis, path, 0.0)


def test_corridor_snapshots_cover_every_cell_and_densely_the_corridor():
    basis = GaussianRBFGrid(Box([0, 0], [10, 10]), (21, 21))
    mask = np.zeros(basis.shape, dtype=bool)
    mask[10, 5:15] = True
    data = corridor_snapshots(SingleIntegrator(), basis, mask.ravel(), 7, 0.01, seed=0)
    idx = np.rint(data.x / basis.spacing).astype(int)
    counts = np.zeros(basis.shape, dtype=int)
    np.add.at(counts, (idx[:, 0], idx[:, 1]), 1)
    assert counts.min() >= 1 and np.all(counts[mask] >= 7)
    assert np.allclose(data.y[1] - data.x, [0.01, 0.0])  # u = e_1 for dt
    again = corridor_snapshots(SingleIntegrator(), basis, mask.ravel(), 7, 0.01, seed=0)
    assert np.array_equal(again.x, data.x)


def test_beyond_the_budget_the_point_plans_in_a_corridor():
    """A passage that needs a grid beyond --budget: planned on that grid in a corridor round
    the fast-marching path, not refused; without the corridor path the same bound is refused."""
    n, extent = 120, (0.0, 12.0, 0.0, 12.0)
    a = np.linspace(0, 12, n)
    x1, x2 = np.meshgrid(a, a, indexing="ij")
    b = np.full((n, n), 0.3)
    wall = (np.abs(x1 - 6) < 0.4) & (np.abs(x2 - 6) > 0.35)
    settings = PlanSettings(budget=0.3, goal_radius=0.8)
    lines = []
    plan, _ = plan_to_goal(
        b, extent, (2, 6), (10, 6), obstacle_mask=wall, settings=settings, log=lines.append
    )
    assert plan.reached and not plan.collided
    assert "corridor" in plan.resolution and any(line.startswith("corridor:") for line in lines)
    path = plan.path
    i = np.clip(np.rint(path / (12 / (n - 1))).astype(int), 0, n - 1)
    assert not wall[i[:, 0], i[:, 1]].any()
    assert plan.baseline_ratio < 1.15
    with pytest.raises(InputError, match="allows at most"):
        choose_resolution(
            PlanSettings(budget=0.3, goal_radius=0.8), extent, b.shape, np.array([2.0, 6]),
            np.array([10.0, 6]), wall, "upwind", 0.0, "policy_iteration", refine=False,
        )  # fmt: skip


@pytest.mark.parametrize("page", ["README.md", "docs/cli.md"])
def test_every_python_block_of_the_page_runs(page):
    """The library snippets a user copies run as written (from the repository's root)."""
    import re
    from pathlib import Path

    text = Path(page).read_text()
    blocks = re.findall(r"```python\n(.*?)```", text, flags=re.S)
    assert blocks, f"{page} has no python block"
    for block in blocks:
        exec(compile(block, page, "exec"), {})


def test_a_smallest_gamma_not_solved_is_not_reported_unreachable(monkeypatch):
    """An iteration limit in the smallest-gamma problem is a solver failure naming its
    status, not "the goal cannot be reached" (suite seed 34 was reported unreachable)."""
    import dataclasses

    import pfnav.program.problem as program
    from pfnav.errors import InfeasibleProblemError

    assert program.smallest_gamma_value("optimal", 2.5, "X") == 2.5
    assert program.smallest_gamma_value("infeasible", None, "X") is None
    assert program.smallest_gamma_value("infeasible_inaccurate", None, "X") is None
    with pytest.raises(InfeasibleProblemError, match="'user_limit'") as err:
        program.smallest_gamma_value("user_limit", 1.0, "POLICY_ITERATION")
    assert err.value.status == "user_limit"
    import pfnav.program.mdp_losses as mdp_losses  # the policy-iteration path's smallest gamma

    real = mdp_losses.minimum_gamma_pi

    def limited(problem, options=None, start=None):
        return dataclasses.replace(real(problem, options), status="user_limit")

    monkeypatch.setattr(mdp_losses, "minimum_gamma_pi", limited)
    b, extent = _hills(20)
    with pytest.raises(InfeasibleProblemError, match="smallest-gamma problem was not solved"):
        pfnav.plan(b, extent=extent, start=(1, 1), goal=(7, 7), goal_radius=0.8, n_rbf=20)


def test_pipeline_defaults_are_the_core_s_solve_of_each_vehicle():
    """pipeline_defaults restates nothing: its keys are the core's vehicle factor and
    PlanMethod's solve path, layers and budgets (the car without a curvature backs up)."""
    from pfnav.planning.methods import PlanMethod, pipeline_defaults
    from pfnav.planning.vehicles import DubinsVehicle, PointVehicle

    for kind, vehicle in (
        ("dubins", DubinsVehicle(PlanSettings(vehicle="dubins", reverse=True), None)),
        ("single_integrator", PointVehicle(PlanSettings(), None)),
    ):
        d = pipeline_defaults(kind)
        method = PlanMethod("upwind", vehicle.s, vehicle)
        assert d["program"]["gamma"] is None
        assert d["program"]["gamma_over_min"] == vehicle.default_gamma_factor
        assert (
            d["program"]["solver_options"] == {"via": "policy_iteration"} == method.solver_options()
        )
        keys = method.program_keys()
        assert all(d["program"][k] == keys[k] for k in ("boundary_layers", "obstacle_layers"))
        assert d["simulation"] == {"feedback": "value"}
    reversing = pipeline_defaults("dubins")["program"]  # a car that backs up: per distance
    assert reversing["gamma_over_min"] == 1.01 and reversing["traversability_per"] == "distance"
    # a curvature: the forward-only car, its loss budgets relative as PlanMethod.solve's
    from pfnav.planning.settings import LOSS_PENALTIES

    forward = DubinsVehicle(PlanSettings(vehicle="dubins"), None)
    method = PlanMethod("upwind", forward.s, forward)
    d = pipeline_defaults("dubins", 0.5)["program"]
    keys = method.program_keys()
    assert method.forward_only and d["gamma_over_min"] == forward.default_gamma_factor == 1.01
    for k in ("boundary_layers", "obstacle_layers", "collision_budget", "leak_budget"):
        assert d[k] == keys[k]
    assert d["loss_penalty"] == method.loss_penalty() == LOSS_PENALTIES["forward_only"]
    assert d["loss_budget_over_min"] == forward.s.loss_budget
    assert "curvature" not in d  # the pipeline keeps its own, in its own units
    assert "loss_budget_over_min" not in pipeline_defaults("dubins")["program"]
    with pytest.raises(InputError, match="vehicle kind 'tank'"):
        pipeline_defaults("tank")
    with pytest.raises(InputError, match="curvature 0.5 for vehicle kind 'single_integrator'"):
        pipeline_defaults("single_integrator", 0.5)


def test_loss_penalty_defaults_by_what_the_plan_loses_and_is_refused_below_zero():
    from pfnav.planning.methods import PlanMethod
    from pfnav.planning.settings import LOSS_PENALTIES
    from pfnav.planning.vehicles import DubinsVehicle

    def method(**kw):
        s = PlanSettings(vehicle="dubins", **kw)
        return PlanMethod("upwind", s, DubinsVehicle(s, None))

    forward = method()  # forward-only: lost mass is a car that does not arrive
    assert forward.program_keys()["loss_penalty"] == LOSS_PENALTIES["forward_only"] == 3000.0
    noisy = method(noise=0.05, gamma=2.0)  # under noise the sweep's charge
    assert noisy.loss_penalty() == LOSS_PENALTIES["noise"] == 300.0
    assert method(loss_penalty=42.0).program_keys()["loss_penalty"] == 42.0
    assert method(reverse=True).program_keys()["loss_penalty"] == 0.0  # nothing to lose
    with pytest.raises(InputError, match=r"^loss penalty -1\.0; expected a number >= 0"):
        PlanSettings(vehicle="dubins", loss_penalty=-1.0).check()
