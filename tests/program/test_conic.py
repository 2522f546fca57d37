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
from pfnav.program.problem import NavigationProblem, build_problem
from pfnav.program.solve import minimum_gamma, solve, solve_via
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


# === mutation-kill tests ==========================================================================
# Written to kill the survivors of the mutation run of pfnav.program.conic (docs/mutation.md,
# tools/run_mutation.sh). Each is an analytic case or checks a message that a user reads (the key,
# the row, the count), so a one-line change of the code makes it fail; each is marked mutation_kill
# (MUTATION_BASELINE=1 tools/run_mutation.sh leaves them out).


# --- pfnav.program.conic: the guard against unknown fields, split, and Clarabel on analytic programs
def _extended_fields():
    """A dataclass with one known field and unknown ones of every kind of default."""
    import dataclasses

    @dataclasses.dataclass(frozen=True)
    class Extended:
        n_basis: int = 0  # a field the builder knows: never compared
        extra_none: object = None
        extra_zero: float = 0.0
        extra_array: object = dataclasses.field(default_factory=lambda: np.zeros(2))

    return Extended


@pytest.mark.mutation_kill
def test_check_supported_compares_unknown_fields_with_their_defaults():
    from pfnav.program.conic import check_supported

    extended = _extended_fields()
    check_supported(extended())  # every default kept (a fresh default_factory array too)
    check_supported(extended(n_basis=-5))  # known fields are the builder's to read
    check_supported(extended(extra_zero=np.zeros(3)))  # equal by value, another object
    check_supported(extended(extra_array=np.zeros(2)))
    for kw, field in [
        ({"extra_none": np.array([])}, "extra_none"),  # all of nothing == None, but set
        ({"extra_none": 0}, "extra_none"),
        ({"extra_zero": 1.0}, "extra_zero"),
        ({"extra_zero": None}, "extra_zero"),
        ({"extra_array": np.zeros(3)}, "extra_array"),  # the comparison itself fails
        ({"extra_array": np.ones(2)}, "extra_array"),
    ]:
        with pytest.raises(
            InputError,
            match=rf"^the direct conic path does not support the program's '{field}' \(= .*\); "
            r"expected solve\(\.\.\., via='cvxpy'\) for it$",
        ):
            check_supported(extended(**kw))


@pytest.mark.mutation_kill
def test_check_supported_rejects_an_unknown_field_without_default():
    import dataclasses

    from pfnav.program.conic import check_supported

    required = dataclasses.make_dataclass("Required", [("extra", int)], frozen=True)
    with pytest.raises(InputError, match=r"program's 'extra' \(= 3\)"):
        check_supported(required(extra=3))


def _conic(q, A, b, n_zero, n_nonneg, socs=()):
    from pfnav.program.conic import ConicProgram

    q = np.asarray(q, dtype=float)
    return ConicProgram(
        q=q,
        A=sp.csc_matrix(np.asarray(A, dtype=float)),
        b=np.asarray(b, dtype=float),
        n_zero=n_zero,
        n_nonneg=n_nonneg,
        socs=tuple(socs),
        n_active=q.size,
        n_blocks=0,
        columns=np.arange(q.size),
        n_x=q.size,
    )


@pytest.mark.mutation_kill
def test_conic_program_split_puts_the_dropped_columns_back_as_zeros():
    from pfnav.program.conic import ConicProgram

    # 2 active centres, 2 flux blocks and t: x = (v, w1, w2, t); columns 3 and 5 dropped
    program = ConicProgram(
        q=np.zeros(6),
        A=sp.csc_matrix((1, 6)),
        b=np.zeros(1),
        n_zero=1,
        n_nonneg=0,
        socs=(),
        n_active=2,
        n_blocks=2,
        columns=np.array([0, 1, 2, 4, 6, 7]),
        n_x=8,
    )
    v, w = program.split(np.array([10.0, 11.0, 12.0, 14.0, 16.0, 17.0]))
    np.testing.assert_array_equal(v, [10.0, 11.0])
    assert len(w) == 2
    np.testing.assert_array_equal(w[0], [12.0, 0.0])
    np.testing.assert_array_equal(w[1], [14.0, 0.0])


@pytest.mark.mutation_kill
def test_solve_conic_on_an_lp_with_every_linear_cone():
    """min x1 + 2 x2  s.t.  x1 + x2 = 2,  x1 <= 1.5,  x2 >= 0:  x = (1.5, 0.5), value 2.5."""
    from pfnav.program.conic import solve_conic

    lp = _conic([1, 2], [[1, 1], [1, 0], [0, -1]], [2, 1.5, 0], n_zero=1, n_nonneg=2)
    res = solve_conic(lp)
    assert res.status == "optimal"
    np.testing.assert_allclose(res.x, [1.5, 0.5], atol=1e-7)
    assert res.objective == pytest.approx(2.5, abs=1e-7)
    assert isinstance(res.iterations, int) and res.iterations > 0
    assert set(res.timings) == {"setup", "solve", "clarabel_total"}
    assert all(t >= 0 for t in res.timings.values())
    assert res.timings["clarabel_total"] >= res.timings["setup"]


@pytest.mark.mutation_kill
def test_a_large_objective_is_scaled_for_the_solve_and_back(monkeypatch):
    """The LP above with its objective x 1e6 (largest coefficient 2e6, above
    OBJECTIVE_SCALE_MAX): the same point, the objective x 1e6, and the residuals of the
    unscaled program (its duals scaled back: A^T z + q = 0 to the tolerance)."""
    from pfnav.program.conic import OBJECTIVE_SCALE_MAX, solve_conic

    big = _conic([1e6, 2e6], [[1, 1], [1, 0], [0, -1]], [2, 1.5, 0], n_zero=1, n_nonneg=2)
    assert np.abs(big.q).max() > OBJECTIVE_SCALE_MAX
    calls = []
    import clarabel

    original = clarabel.DefaultSolver

    def spy(P, q, A, b, cones, settings):
        calls.append(np.abs(q).max())
        return original(P, q, A, b, cones, settings)

    monkeypatch.setattr(clarabel, "DefaultSolver", spy)
    res = solve_conic(big)
    assert calls == [pytest.approx(OBJECTIVE_SCALE_MAX)]
    assert res.status == "optimal"
    np.testing.assert_allclose(res.x, [1.5, 0.5], atol=1e-7)
    assert res.objective == pytest.approx(2.5e6, rel=1e-7)
    assert res.residuals["dual"] <= 1e-8 and res.residuals["gap"] <= 1e-8
    assert res.residuals["dual_objective"] == pytest.approx(2.5e6, rel=1e-8)
    small = solve_conic(_conic([1, 2], [[1, 1], [1, 0], [0, -1]], [2, 1.5, 0], 1, 2))
    assert calls[-1] == 2.0 and small.objective == pytest.approx(2.5, abs=1e-7)  # as it is


@pytest.mark.mutation_kill
def test_solve_conic_with_several_second_order_cones_and_no_linear_rows():
    """min t1 + 2 t2  s.t.  (t1, 3, 4), (t2, 5, 12) in SOC(3) (given as two cones of one
    (count, dim) entry; the zero rows fix the legs): t = (5, 13), value 31."""
    from pfnav.program.conic import solve_conic

    # x = (t1, a1, b1, t2, a2, b2); zero rows a1 = 3, b1 = 4, a2 = 5, b2 = 12
    eq = np.zeros((4, 6))
    eq[[0, 1, 2, 3], [1, 2, 4, 5]] = 1.0
    cones = -np.eye(6)  # s = b - A x = x, one cone per triple
    prog = _conic(
        [1, 0, 0, 2, 0, 0], np.vstack([eq, cones]), [3, 4, 5, 12, 0, 0, 0, 0, 0, 0], 4, 0, [(2, 3)]
    )
    res = solve_conic(prog)
    assert res.status == "optimal"
    np.testing.assert_allclose(res.x, [5, 3, 4, 13, 5, 12], atol=1e-6)
    assert res.objective == pytest.approx(31.0, abs=1e-6)
    # only a cone, no zero and no non-negative rows: s = (t, 3, 4) in SOC(3), t = 5
    only = _conic([1], [[-1], [0], [0]], [0, 3, 4], 0, 0, [(1, 3)])
    res = solve_conic(only)
    assert res.status == "optimal"
    assert res.x[0] == pytest.approx(5.0, abs=1e-6) and res.objective == pytest.approx(
        5.0, abs=1e-6
    )


@pytest.mark.mutation_kill
def test_solve_conic_reports_infeasible_unbounded_and_iteration_limit_like_cvxpy():
    from pfnav.program.conic import solve_conic

    infeasible = _conic([1], [[-1], [1]], [-1, 0], 0, 2)  # x >= 1 and x <= 0
    res = solve_conic(infeasible)
    assert res.status == "infeasible" and res.x is None and res.objective == np.inf
    unbounded = _conic([-1], [[-1]], [0], 0, 1)  # min -x, x >= 0
    res = solve_conic(unbounded)
    assert res.status == "unbounded" and res.x is None and res.objective == -np.inf
    lp = _conic([1, 2], [[1, 1], [1, 0], [0, -1]], [2, 1.5, 0], n_zero=1, n_nonneg=2)
    res = solve_conic(lp, {"max_iter": 1})
    assert res.status == "user_limit" and res.iterations == 1
    assert res.x is not None and res.x.shape == (2,) and np.isfinite(res.objective)


@pytest.mark.mutation_kill
def test_solve_conic_settings_are_clarabels_and_checked(capfd):
    from pfnav.program.conic import solve_conic

    lp = _conic([1, 2], [[1, 1], [1, 0], [0, -1]], [2, 1.5, 0], n_zero=1, n_nonneg=2)
    capfd.readouterr()
    solve_conic(lp)
    solve_conic(lp, {"verbose": False, "tol_feas": 1e-9})
    assert capfd.readouterr().out == ""  # quiet unless asked
    solve_conic(lp, {"verbose": 1})  # any truth value, as cvxpy's verbose
    assert "Clarabel" in capfd.readouterr().out
    assert solve_conic(lp, {"max_iter": 1}).iterations == 1  # a setting reaches the solver
    with pytest.raises(
        InputError, match=r"^Clarabel setting 'max_iters'; expected a clarabel.DefaultSettings"
    ):
        solve_conic(lp, {"max_iters": 10})
    with pytest.raises(InputError, match=r"^Clarabel setting max_iter='ten' has the wrong type$"):
        solve_conic(lp, {"max_iter": "ten"})


@pytest.mark.mutation_kill
def test_solve_conic_maps_every_other_clarabel_status_like_cvxpy(monkeypatch):
    """Statuses a small program cannot be driven to, through a stand-in solver: the
    inaccurate ones keep (or drop) the point as cvxpy does; an unknown status is
    'solver_error' with no point and a nan objective."""
    import types

    import clarabel

    from pfnav.program.conic import solve_conic

    def solver_ending_with(status, x=(1.0, 2.0), z=(0.0, 0.0, 0.0)):
        class Solver:
            def __init__(self, *args):
                pass

            def solve(self):
                return types.SimpleNamespace(
                    status=status, obj_val=1.25, x=list(x), z=list(z), iterations=7,
                    solve_time=0.5,
                )  # fmt: skip

        return Solver

    lp = _conic([1, 2], [[1, 1], [1, 0], [0, -1]], [2, 1.5, 0], n_zero=1, n_nonneg=2)
    expected = {
        "AlmostSolved": ("optimal_inaccurate", 1.25, True),
        "MaxTime": ("user_limit", 1.25, True),
        "AlmostPrimalInfeasible": ("infeasible_inaccurate", np.inf, False),
        "AlmostDualInfeasible": ("unbounded_inaccurate", -np.inf, False),
        "NumericalError": ("solver_error", np.nan, False),
        "InsufficientProgress": ("solver_error", np.nan, False),
    }
    for clarabel_status, (status, objective, has_x) in expected.items():
        monkeypatch.setattr(clarabel, "DefaultSolver", solver_ending_with(clarabel_status))
        res = solve_conic(lp)
        assert res.status == status
        np.testing.assert_equal(res.objective, objective)
        assert (res.x is not None) == has_x
        assert res.iterations == 7 and res.timings["solve"] == 0.5
        if has_x:
            np.testing.assert_array_equal(res.x, [1.0, 2.0])
        # x = (1, 2) breaks the equality row x1 + x2 = 2 by 1: never accepted
        assert not res.verified
        if status == "optimal_inaccurate":
            assert res.residuals["primal"] == pytest.approx(0.5) and not res.residuals["accepted"]
    # the LP's optimum (1.5, 0.5) with its dual (-2, 1, 0), reported 'AlmostSolved': pfnav's
    # own residuals are 0, so the point is accepted (its status kept)
    monkeypatch.setattr(
        clarabel, "DefaultSolver", solver_ending_with("AlmostSolved", (1.5, 0.5), (-2.0, 1.0, 0.0))
    )
    res = solve_conic(lp)
    assert res.status == "optimal_inaccurate" and res.verified
    assert res.residuals["primal"] == res.residuals["dual"] == res.residuals["gap"] == 0.0
    assert res.residuals["objective"] == res.residuals["dual_objective"] == 2.5
    # x2 off by 1e-6: the equality row off by 5e-7 relative to |b|_inf = 2, the gap 8e-7
    # relative to q^T x = 2.5: accepted; off by 3e-6 (1.5e-6, 2.4e-6): not
    for dx, ok in ((1e-6, True), (3e-6, False)):
        monkeypatch.setattr(
            clarabel,
            "DefaultSolver",
            solver_ending_with("AlmostSolved", (1.5, 0.5 + dx), (-2.0, 1.0, 0.0)),
        )
        assert solve_conic(lp).verified == ok


# --- pfnav.program.conic: a drift that moves mass (every scene above has f = 0)
def _windy_chain(**kw):
    """The scene's chain with a wind: the drift is 0.3 x the generator of the first flux
    block (mass drifts towards +x1 with no control), its outflow, collisions and
    no-approach coefficients to match."""
    import dataclasses

    from tests.navigation_scene import scene_problem

    _, problem = scene_problem(
        "upwind", (7, 7), 4000, control_bound=1.5, boundary_layers=1, obstacle_layers=1, **kw
    )
    first = problem.blocks[0]
    collision = np.array(problem.collision, dtype=float)
    collision[0] = collision[0] + 0.3 * collision[1]
    rows = tuple(
        dataclasses.replace(r, drift=r.drift + 0.3 * r.blocks[0]) for r in problem.no_approach
    )
    assert rows and any(np.any(r.drift != 0) for r in rows)
    return dataclasses.replace(
        problem,
        drift=(problem.drift + 0.3 * first.generator).tocsr(),
        drift_outflow=problem.drift_outflow + 0.3 * first.outflow,
        collision=collision,
        no_approach=rows,
    )


@pytest.mark.mutation_kill
@pytest.mark.parametrize(
    "budgets, status",
    [
        # zero budgets: v = 0 wherever the wind alone loses mass, which includes centres
        # that must carry h0's mass: infeasible, and both builds must say so
        ({}, "infeasible"),
        # binding budgets (without them 0.094 leaks and 0.108 collides), and charged ones
        ({"collision_budget": 0.05, "leak_budget": 0.05, "loss_penalty": 0.0}, "optimal"),
        ({"collision_budget": 0.05, "leak_budget": 0.05, "loss_penalty": 10.0}, "optimal"),
    ],
    ids=["zero_budgets", "binding_budgets", "charged_losses"],
)
def test_conic_path_matches_cvxpy_with_a_drift(budgets, status):
    from pfnav.program.solve import solve

    problem = _windy_chain(**budgets)
    assert np.any(problem.drift_outflow > 0) and np.any(problem.collision[0] > 0)
    fast = solve(problem, via="conic", solver_options={"tol_feas": 1e-7})
    ref = solve(problem, via="cvxpy", solver_options={"tol_feas": 1e-7})
    assert ref.status == fast.status == status
    if status != "optimal":
        return
    assert fast.objective == pytest.approx(ref.objective, rel=1e-5)
    scale = float(np.abs(ref.v).max())
    np.testing.assert_allclose(fast.v, ref.v, atol=2e-4 * scale)
    np.testing.assert_allclose(fast.w, ref.w, atol=2e-4 * max(scale, np.abs(ref.w).max()))
    assert fast.leak_mass == pytest.approx(ref.leak_mass, abs=1e-5)
    assert fast.collision_mass == pytest.approx(ref.collision_mass, abs=1e-5)
    assert fast.leak_mass > 1e-3  # the wind loses mass: the budget rows carry v
    if budgets["loss_penalty"] == 0.0:
        assert fast.leak_mass == pytest.approx(0.05, abs=1e-5)
        assert fast.collision_mass == pytest.approx(0.05, abs=1e-5)


@pytest.mark.mutation_kill
def test_conic_program_names_no_approach_rows_of_the_wrong_width():
    import dataclasses

    from pfnav.program.conic import conic_program

    problem = _windy_chain()
    rows = problem.no_approach[0]
    short = dataclasses.replace(rows, blocks=rows.blocks[:-1])
    nb = len(problem.blocks)
    with pytest.raises(
        InputError,
        match=rf"^no-approach rows carry {nb - 1} flux coefficients; expected one per flux "
        rf"block \({nb}\)$",
    ):
        conic_program(dataclasses.replace(problem, no_approach=(short,)), None)


@pytest.mark.mutation_kill
def test_conic_program_keeps_no_empty_linear_row():
    """Zero budgets drop the losing fluxes; a non-negative row left with no entry (0 <= b)
    is dropped too (it would leave the interior-point method no interior)."""
    from pfnav.program.conic import conic_program

    program = conic_program(_windy_chain(), None)
    assert program.columns.size < program.n_x
    counts = np.diff(program.A.tocsr().indptr)
    assert np.all(counts[program.n_zero : program.n_zero + program.n_nonneg] > 0)
    assert (
        program.A.shape[0]
        == program.b.size
        == (program.n_zero + program.n_nonneg + sum(c * d for c, d in program.socs))
    )
