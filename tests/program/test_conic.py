"""The direct conic path (pfnav.program.conic) against the cvxpy build of the same program, on
every backend, both Galerkin forms and every constraint kind; and its guard against
constraint kinds it does not know."""

import dataclasses

import numpy as np
import pytest
import scipy.sparse as sp

import pfnav.program.conic as conic
from pfnav.errors import InputError
from pfnav.learning.backends import BACKENDS, make_estimator
from pfnav.learning.basis import GaussianRBFGrid
from pfnav.program.conic import conic_program, direct_solve_method, solve_conic
from pfnav.program.problem import (
    NavigationProblem,
    build_problem,
    minimum_gamma,
    solve,
    solve_via,
)
from tests.navigation_scene import DOMAIN, scene_arguments

#: (backend, estimator options): every backend, the Galerkin ones in both forms
MODELS = [
    (name, {"form": form})
    for name in sorted(BACKENDS)
    if name != "upwind"
    for form in ("moment", "coefficient")
] + [("upwind", {})]
#: program variants: every constraint kind the program has
VARIANTS = {
    "plain": {},
    "gamma": {"gamma": "mid"},
    "curvature": {"curvature": 0.05, "initial_fit": "nonnegative"},
    "no_approach": {"boundary_layers": 1, "obstacle_layers": 1},
    "speed_bound": {"speed_bound": 1.2},
    "speed_bound_gamma": {"speed_bound": 1.2, "gamma": "mid"},
}
CHAIN_ONLY = {"budgets": {"collision_budget": 0.05, "leak_budget": 0.05, "loss_penalty": 10.0}}


_MODELS = {}


def model(method, options, scene_data, basis):
    key = (method, tuple(sorted(options.items())))
    if key not in _MODELS:
        _MODELS[key] = make_estimator(method, basis, **options).fit(scene_data).fetch_model()
    return _MODELS[key]


def problem_for(method, options, scene_data, **kw):
    basis = GaussianRBFGrid(DOMAIN, (7, 7))
    ops = model(method, options, scene_data, basis)
    args = scene_arguments(**{"control_bound": 1.5, **kw})
    if ops.discretisation == "cells":
        args.pop("initial_fit", None)
    return build_problem(basis, ops, **args)


def assert_same(fast, ref):
    assert fast.status == ref.status
    assert fast.success == ref.success
    if not ref.success:
        return
    assert fast.objective == pytest.approx(ref.objective, rel=1e-5, abs=1e-7)
    scale = max(float(np.abs(ref.v).max()), 1e-12)
    np.testing.assert_allclose(fast.v, ref.v, atol=2e-4 * scale)
    np.testing.assert_allclose(fast.w, ref.w, atol=2e-4 * max(scale, np.abs(ref.w).max()))
    assert fast.traversability == pytest.approx(ref.traversability, rel=1e-4, abs=1e-7)
    assert fast.liouville_residual < 1e-6


@pytest.mark.parametrize("variant", [*VARIANTS, *CHAIN_ONLY])
@pytest.mark.parametrize("method,options", MODELS, ids=[f"{m}-{o}" for m, o in MODELS])
def test_conic_path_matches_cvxpy(method, options, variant, scene_data):
    if variant in CHAIN_ONLY and method != "upwind":
        pytest.skip("budgets are the chain's (Galerkin programs keep the lost mass)")
    kw = dict({**VARIANTS, **CHAIN_ONLY}[variant])
    if kw.get("gamma") == "mid":
        free = problem_for(
            method, options, scene_data, **{k: v for k, v in kw.items() if k != "gamma"}
        )
        lo = minimum_gamma(free, via="cvxpy")
        assert minimum_gamma(free, via="conic") == pytest.approx(lo, rel=1e-4, abs=1e-8)
        kw["gamma"] = 0.5 * (solve(free, via="cvxpy").traversability + lo)
    problem = problem_for(method, options, scene_data, **kw)
    fast = solve(problem, via="conic", solver_options={"tol_feas": 1e-7})
    ref = solve(problem, via="cvxpy", solver_options={"tol_feas": 1e-7})
    # NSDMD's moment form under the curvature limit is infeasible: both must say so
    assert ref.status in ("optimal", "infeasible"), ref.status
    assert_same(fast, ref)


@pytest.mark.parametrize("method,options", [("ansdmd", {"form": "moment"}), ("upwind", {})])
def test_infeasible_instance_is_infeasible_on_both_paths(method, options, scene_data):
    free = problem_for(method, options, scene_data)
    lo = minimum_gamma(free, via="conic")
    problem = problem_for(method, options, scene_data, gamma=0.5 * lo)
    fast, ref = solve(problem, via="conic"), solve(problem, via="cvxpy")
    assert ref.status == "infeasible"
    assert fast.status == ref.status
    assert not fast.success and fast.objective == ref.objective == np.inf


def test_unknown_constraint_kind_raises(scene_data):
    problem = problem_for("upwind", {}, scene_data)
    extended = dataclasses.make_dataclass(
        "Extended",
        [("speed_limit", object, dataclasses.field(default=None))],
        bases=(NavigationProblem,),
        frozen=True,
    )
    fields = {f.name: getattr(problem, f.name) for f in dataclasses.fields(problem)}
    conic_program(extended(**fields), None)  # at its default it changes nothing
    with pytest.raises(InputError, match="speed_limit"):
        conic_program(extended(**fields, speed_limit=1.0), None)


def test_via_is_checked():
    assert solve_via("CLARABEL", None) == "conic"
    assert solve_via("SCS", None) == "cvxpy"
    with pytest.raises(InputError, match="via"):
        solve_via("CLARABEL", "fast")
    with pytest.raises(InputError, match="solver='SCS'"):
        solve_via("SCS", "conic")


def test_conic_form_drops_only_the_implied_v_rows(scene_data):
    problem = problem_for("upwind", {}, scene_data, boundary_layers=1)
    na = int(problem.active_mask.sum())
    cost = conic_program(problem, 1.0)
    lp = conic_program(problem, None, objective="traversability")
    assert cost.n_zero == lp.n_zero == problem.rows.size
    # the LP has v >= 0 (na rows); the cost program has the gamma row instead
    assert lp.n_nonneg == cost.n_nonneg - 1 + na
    assert cost.socs == ((na, problem.n_controls + 2),) and lp.socs == ()
    assert cost.A.shape == (
        cost.n_zero + cost.n_nonneg + na * (problem.n_controls + 2),
        cost.q.size,
    )
    with_speed = conic_program(dataclasses.replace(problem, speed_bound=2.0), None)
    assert with_speed.socs == ((na, problem.n_controls + 2), (na, problem.n_controls + 1))


def test_zero_budgets_drop_the_losing_fluxes_and_lose_nothing(scene_data):
    problem = problem_for("upwind", {}, scene_data, boundary_layers=1)
    assert problem.collision_budget == problem.leak_budget == 0.0
    program = conic_program(problem, None)
    assert program.columns.size < program.n_x  # the fluxes that would lose mass are out
    lossy = dataclasses.replace(problem, collision_budget=1e-9, leak_budget=1e-9)
    assert conic_program(lossy, None).columns.size == program.n_x
    fast = solve(problem, via="conic")
    assert fast.status == "optimal"
    assert fast.collision_mass == 0.0 and fast.leak_mass == 0.0  # exactly: the columns are out
    ref = solve(problem, via="cvxpy")  # the row form meets the budget to the solver's tolerance
    assert ref.collision_mass < 1e-5 and ref.leak_mass < 1e-5
    assert fast.objective == pytest.approx(ref.objective, rel=1e-4)


def test_solver_options_select_the_build(scene_data):
    # a config selects the cvxpy build with program.solver_options: {via: cvxpy}
    problem = problem_for("upwind", {}, scene_data)
    assert "cvxpy_total" in solve(problem, solver_options={"via": "cvxpy"}).timings
    assert "conic_assemble" in solve(problem).timings


def test_the_kkt_solver_is_chosen_by_the_constraint_matrix_unless_told(
    scene_data, capfd, monkeypatch
):
    """QDLDL for sparse columns, faer from FAER_FROM_NNZ_PER_COLUMN non-zeros per column
    (Clarabel's own default would be faer always); a setting names either, and both reach
    the same optimum to the solver's tolerance."""
    k = conic.FAER_FROM_NNZ_PER_COLUMN
    assert direct_solve_method(sp.random(200, 10, density=(k - 1) / 200, format="csc")) == "qdldl"
    assert direct_solve_method(sp.random(200, 10, density=k / 200, format="csc")) == "faer"
    program = conic_program(problem_for("upwind", {}, scene_data, boundary_layers=1), None)
    assert program.A.nnz < k * program.A.shape[1]
    capfd.readouterr()
    default = solve_conic(program, {"verbose": True})
    assert "direct / qdldl" in capfd.readouterr().out  # Clarabel's own report of its solver
    faer = solve_conic(program, {"verbose": True, "direct_solve_method": "faer"})
    assert "direct / faer" in capfd.readouterr().out
    assert default.status == faer.status == "optimal"
    assert default.objective == pytest.approx(faer.objective, rel=1e-6)
    scale = np.abs(faer.x).max()
    np.testing.assert_allclose(default.x, faer.x, atol=2e-4 * scale)
    # the same program counted as dense: the default becomes faer
    monkeypatch.setattr(conic, "FAER_FROM_NNZ_PER_COLUMN", 1)
    solve_conic(program, {"verbose": True})
    assert "direct / faer" in capfd.readouterr().out
    with pytest.raises(InputError, match="Clarabel setting 'direct_solve'"):
        solve_conic(program, {"direct_solve": "qdldl"})
