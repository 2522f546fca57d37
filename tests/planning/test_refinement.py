"""Local refinement (pfnav.planning.refinement): the corridor holds the coarse solution's support,
its walls keep the program inside it, and on a map whose optimum is known (constant b, a
straight run) refining does not make the path worse."""

import numpy as np
import pandas as pd
import pytest

from pfnav.baselines.path_metrics import line_integral
from pfnav.control.feedback import DensityFeedback
from pfnav.control.simulate import simulate
from pfnav.errors import InputError
from pfnav.experiments import scale, scale_refinement
from pfnav.learning.basis import GaussianRBFGrid
from pfnav.learning.markov import UpwindMarkovEstimator
from pfnav.planning.refinement import (
    CorridorWall,
    RefinementSettings,
    corridor_mask,
    corridor_samples,
)
from pfnav.program.problem import build_problem
from pfnav.program.solve import minimum_gamma, solve
from pfnav.workflow.scenario import load_config
from pfnav.world.dynamics import SingleIntegrator, generate_snapshots
from pfnav.world.sets import Box, Disc, initial_density
from pfnav.world.terrain import nearest_cell

DOMAIN = Box([0, 0], [10, 10])
TARGET, START = Disc((8.0, 8.0), 1.0), Disc((2.0, 2.0), 0.6)
B0 = 0.7


def constant(x):
    return np.full(np.atleast_2d(x).shape[0], B0)


def chain(side, data=None):
    basis = GaussianRBFGrid(DOMAIN, (side, side))
    if data is None:
        data = generate_snapshots(SingleIntegrator(), DOMAIN, 30 * side * side, 0.01, seed=1)
    return basis, UpwindMarkovEstimator(basis).fit(data).model_


def tight_solve(basis, model, obstacles=()):
    kw = dict(
        initial=initial_density([START]),
        target=TARGET,
        obstacles=obstacles,
        traversability=constant,
        control_bound=[1.0, 1.0],
        speed_bound=1.0,
        boundary_layers=1,
    )
    g = minimum_gamma(build_problem(basis, model, gamma=None, **kw))
    problem = build_problem(basis, model, gamma=1.05 * g, **kw)
    return g, problem, solve(problem)


def from_start(basis, sol):
    res = simulate(
        SingleIntegrator(),
        DensityFeedback(basis, sol.v, sol.w),
        START.centre[None, :],
        domain=DOMAIN,
        target=TARGET,
        traversability=constant,
        dt=0.01,
        t_max=40.0,
    )
    assert res.metrics["reached"].all()
    states = res.states[0]
    return line_integral(states[~np.isnan(states[:, 0]), :2], constant)


@pytest.fixture(scope="module")
def straight():
    coarse, model_c = chain(11)
    g_c, _, sol_c = tight_solve(coarse, model_c)
    fine = GaussianRBFGrid(DOMAIN, (31, 31))
    settings = RefinementSettings(dilation_cells=2)
    mask = corridor_mask(coarse, sol_c.v, fine, constant, settings=settings, keep=(START, TARGET))
    full = generate_snapshots(SingleIntegrator(), DOMAIN, 30 * fine.size, 0.01, seed=1)
    data = corridor_samples(full, fine, mask, sprinkle_per_cell=1)
    _, model_f = chain(31, data)
    wall = CorridorWall(fine, mask)
    g_f, problem_f, sol_f = tight_solve(fine, model_f, (wall,))
    _, model_u = chain(31, full)
    g_u, _, sol_u = tight_solve(fine, model_u)
    return {
        "coarse": coarse,
        "sol_c": sol_c,
        "g_c": g_c,
        "fine": fine,
        "mask": mask,
        "wall": wall,
        "full": full,
        "data": data,
        "problem_f": problem_f,
        "sol_f": sol_f,
        "g_f": g_f,
        "g_u": g_u,
        "sol_u": sol_u,
        "settings": settings,
    }


@pytest.mark.slow
def test_corridor_contains_the_coarse_support(straight):
    coarse, fine, mask = straight["coarse"], straight["fine"], straight["mask"]
    v = straight["sol_c"].v
    used = coarse.centres[v >= straight["settings"].density_fraction * v.max()]
    assert used.shape[0] > 0
    # the fine cell of every used coarse centre, and its neighbours, are in the corridor
    idx = nearest_cell(fine.axes, fine.spacing, used)
    grid = mask.reshape(fine.shape)
    assert grid[idx[:, 0], idx[:, 1]].all()
    for di in (-1, 0, 1):
        for dj in (-1, 0, 1):
            i = np.clip(idx[:, 0] + di, 0, fine.shape[0] - 1)
            j = np.clip(idx[:, 1] + dj, 0, fine.shape[1] - 1)
            assert grid[i, j].all()
    # h0 and the target always belong to it; a straight run does not need the whole map
    assert mask[START.contains(fine.centres)].all() and mask[TARGET.contains(fine.centres)].all()
    assert 0.05 < mask.mean() < 0.85  # the chain spreads h0 (radius 0.6) on 11 x 11 cells


@pytest.mark.slow
def test_walls_keep_the_fine_solution_in_the_corridor(straight):
    fine, mask, sol = straight["fine"], straight["mask"], straight["sol_f"]
    assert sol.success
    assert np.all(sol.v[~mask] == 0)
    assert sol.collision_mass <= 1e-6  # no mass enters the walls
    # the program's unknowns are the corridor's centres only
    n_active = int(straight["problem_f"].active_mask.sum())
    assert n_active <= int(mask.sum()) < fine.size
    # the snapshots: every sample near the corridor, a sprinkle elsewhere
    data, full = straight["data"], straight["full"]
    assert data.x.shape[0] < full.x.shape[0]
    # every sample inside a corridor centre's basis function (its velocity window) is kept
    psi = fine.evaluate(full.x)[:, np.flatnonzero(mask)]
    near = full.x[np.asarray((psi > 0).sum(axis=1)).ravel() > 0]
    kept = {tuple(p) for p in np.round(data.x, 12)}
    assert all(tuple(p) in kept for p in np.round(near, 12))
    wall = straight["wall"]
    assert not wall.contains(START.centre[None, :])[0]
    assert wall.contains(np.array([[9.5, 0.5]]))[0]  # far off the diagonal


@pytest.mark.slow
def test_refinement_does_not_make_the_straight_run_worse(straight):
    exact = B0 * (np.linalg.norm(TARGET.centre - START.centre) - TARGET.radius)
    coarse_cost = from_start(straight["coarse"], straight["sol_c"])
    fine_cost = from_start(straight["fine"], straight["sol_f"])
    assert fine_cost >= 0.99 * exact  # physics
    assert fine_cost <= coarse_cost * 1.01
    assert fine_cost <= 1.05 * exact
    # the corridor holds the optimum: restricting the fine grid to it costs nothing
    assert straight["g_f"] == pytest.approx(straight["g_u"], rel=0.01)
    assert straight["g_f"] <= straight["g_c"] * 1.01


def test_corridor_wall_margin_shrinks_the_corridor(straight):
    wall, fine = straight["wall"], straight["fine"]
    inside = fine.centres[straight["mask"]]
    plain = wall.contains(inside)
    grown = wall.contains(inside, margin=float(fine.spacing[0]))
    assert not plain.any() and grown.any() and not grown.all()
    with pytest.raises(InputError, match="obstacle_layers = 0"):
        wall.towards(inside)


def test_bad_refinement_input_is_named(straight):
    coarse, fine = straight["coarse"], straight["fine"]
    with pytest.raises(InputError, match="density_fraction 1.5"):
        RefinementSettings(density_fraction=1.5)
    with pytest.raises(InputError, match="dilation_cells -1"):
        RefinementSettings(dilation_cells=-1)
    with pytest.raises(InputError, match="sprinkle_per_cell 0.5"):
        RefinementSettings(sprinkle_per_cell=0.5)
    with pytest.raises(InputError, match="no mass"):
        corridor_mask(coarse, np.zeros(coarse.size), fine, constant)
    with pytest.raises(InputError, match=r"v has shape \(3,\)"):
        corridor_mask(coarse, np.ones(3), fine, constant)
    with pytest.raises(InputError, match="corridor mask has shape"):
        CorridorWall(fine, np.ones(5, dtype=bool))
    other = GaussianRBFGrid(Box([0, 0], [5, 5]), (11, 11))
    with pytest.raises(InputError, match="different domains"):
        corridor_mask(other, np.ones(other.size), fine, constant)
    car = GaussianRBFGrid(Box([0, 0, -np.pi], [10, 10, np.pi], (2,)), (5, 5, 4))
    with pytest.raises(InputError, match="planar, non-periodic"):
        CorridorWall(car, np.ones(car.size, dtype=bool))


# -- the experiment: a refined case of the scale sweep on the A* map -------------------------
SCALE = load_config(experiment="scale")
TINY = {
    **SCALE,
    "sides": [13],
    "samples_per_rbf": 20,
    "n_trajectories": 4,
    "soundness": {"cells": 121, "grid_error_spacings": 1.5, "h0_samples": 500},
    "refinement": {"pairs": [[13, 21]], **SCALE["refinement"]},
}
TINY["maps"] = {
    "astar": {**TINY["maps"]["astar"], "fmm_grid_spacing": 0.05},
    "jacksboro": TINY["maps"]["jacksboro"],
}


@pytest.mark.slow
def test_refined_case_record_and_table(tmp_path):
    experiments = {"astar": load_config(experiment="astar")}
    uniform = scale.case_path(tmp_path, "astar", "upwind", 13)
    scale.stage_case(TINY, experiments, "astar", "upwind", 13, uniform)
    out = scale_refinement.refined_path(tmp_path, "astar", "upwind", 13, 21)
    rec = scale_refinement.stage_refined_case(TINY, experiments, "astar", "upwind", 13, 21, out)
    assert rec["method"] == "refined" and rec["n_rbf"] == 21 * 21
    assert rec["n_active"] <= rec["n_corridor"] < rec["n_rbf"]
    every = [*rec["coarse_stages"].values(), *rec["stages"].values()]
    assert rec["cpu_seconds_total"] == pytest.approx(sum(r["cpu_seconds"] for r in every))
    assert {"corridor", "data", "operators", "min_gamma", "solve"} <= set(rec["stages"])
    assert rec["status"] == "optimal" and rec["reached"]
    assert rec["cost_ratio_fmm"] > 0.97 and rec["simulated"] >= rec["lower_bound"]
    table = scale_refinement.stage_table_refinement([uniform], [out], tmp_path / "t.csv")
    read = pd.read_csv(tmp_path / "t.csv")
    assert list(read.columns) == list(scale_refinement.REFINEMENT_COLUMNS)
    assert sorted(read["method"]) == ["refined", "uniform"] and len(table) == 2
    scale_refinement.save_fig_refinement(tmp_path / "t.csv", tmp_path / "f.png")
    assert (tmp_path / "f.png").stat().st_size > 10_000
    with pytest.raises(InputError, match="refinement 21 -> 13"):
        scale_refinement.run_refined_case(TINY, experiments, "astar", "upwind", 21, 13)
    with pytest.raises(InputError, match="no refined cases"):
        scale_refinement.stage_table_refinement([uniform], [], tmp_path / "u.csv")
