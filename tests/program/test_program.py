"""The convex program: fast formulation against the term-by-term reference, its
constraints at the solution, and the pointwise guarantees of the feedback."""

import numpy as np
import pytest

from pfnav.control.feedback import DensityFeedback
from pfnav.errors import InfeasibleProblemError, InputError
from pfnav.program.cvxpy_form import solve_reference
from pfnav.program.solve import minimum_gamma, solve, solve_checked
from pfnav.world.sets import initial_density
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


# === mutation-kill tests ==========================================================================
# Written to kill the survivors of the mutation run of pfnav.program.problem (docs/mutation.md,
# tools/run_mutation.sh). Each is an analytic case or checks a message that a user reads (the key,
# the row, the count), so a one-line change of the code makes it fail; each is marked mutation_kill
# (MUTATION_BASELINE=1 tools/run_mutation.sh leaves them out).


# --- pfnav.program.problem: constraints against a numpy reference, enforce_pointwise, read_solution
def _program_problem(method, **kw):
    from pfnav.learning.backends import make_estimator
    from pfnav.learning.basis import GaussianRBFGrid
    from pfnav.program.problem import build_problem
    from pfnav.world.dynamics import SingleIntegrator, generate_snapshots
    from pfnav.world.sets import Box, Disc
    from pfnav.world.terrain import GaussianHills

    domain = Box([-3, -3], [3, 3])
    basis = GaussianRBFGrid(domain, (8, 8))
    data = generate_snapshots(SingleIntegrator(), domain, 4000, 0.01, seed=1)
    model = make_estimator(method, basis).fit(data).fetch_model()
    args = dict(
        initial=initial_density([Disc((-2.0, 0.0), 0.8)]),
        target=Disc((2.0, 0.0), 0.8),
        obstacles=[Disc((0.0, -1.0), 0.7)],
        traversability=GaussianHills(((0.0, 0.5),), (1.0,), (0.8,), (-3, 3, -3, 3)),
        gamma=None,
        control_bound=[1.0, 0.7],
        obstacle_margin=0.3,
    )
    args.update(kw)
    return build_problem(basis, model, **args)


PROGRAM_CASES = {
    "galerkin": ("ansdmd", {}),
    "chain": (
        "upwind",
        {"collision_budget": 0.03, "leak_budget": 0.02, "boundary_layers": 1, "obstacle_layers": 1},
    ),
    "chain_curvature": ("upwind", {"curvature": 0.4, "collision_budget": 0.01}),
}


@pytest.fixture(scope="module", params=sorted(PROGRAM_CASES))
def program_case(request):
    method, kw = PROGRAM_CASES[request.param]
    return request.param, _program_problem(method, **kw)


def lost_mass(problem, v, fluxes):
    """(mass into obstacles, mass through the faces) per unit time of ``v`` and the block
    fluxes, from the chain's collision and outflow rows."""
    coll = problem.collision[0] @ v + sum(
        problem.collision[i + 1] @ w for i, w in enumerate(fluxes)
    )
    leak = problem.drift_outflow @ v + sum(
        bl.outflow @ w for bl, w in zip(problem.blocks, fluxes, strict=True)
    )
    return coll, leak


def reference_violations(problem, v, fluxes):
    """Every constraint of ``constraints`` as its violation, from the module docstrings of
    pfnav.program.problem and pfnav.learning.markov, in numpy (an entry 0 where it holds)."""
    pos = lambda a: np.maximum(np.asarray(a, dtype=float), 0.0)  # noqa: E731
    out = [pos(-v)]  # v >= 0
    flow = problem.drift @ v + sum(
        bl.generator @ w for bl, w in zip(problem.blocks, fluxes, strict=True)
    )
    out.append(np.abs(-flow - problem.m))  # -(M0 v + sum_b M_b w_b) = m
    out += [pos(-w) for bl, w in zip(problem.blocks, fluxes, strict=True) if bl.sign != 0]
    speed = {}
    for bl, w in zip(problem.blocks, fluxes, strict=True):
        # the flux magnitude of control j: the signed flux, or w+ + w- of the chain
        speed[bl.control] = speed.get(bl.control, 0.0) + w
    signed = {bl.control for bl in problem.blocks if bl.sign == 0}
    if problem.control_bound is not None:
        for j in range(problem.n_controls):
            s = np.abs(speed[j]) if j in signed else speed[j]
            out.append(pos(s - problem.control_bound[j] * v))
    if problem.curvature is not None:
        net0 = sum(
            bl.direction * w
            for bl, w in zip(problem.blocks, fluxes, strict=True)
            if bl.control == 0
        )
        turn = np.abs(speed[1]) if 1 in signed else speed[1]
        out += [pos(-net0), pos(problem.curvature * turn - net0)]
    for rows in problem.no_approach:
        normal = rows.drift * v[rows.index]
        for coef, w in zip(rows.blocks, fluxes, strict=True):
            normal = normal + coef * w[rows.index]
        out.append(pos(normal))
    if problem.counts_losses:
        mass = problem.m.sum()
        coll, leak = lost_mass(problem, v, fluxes)
        out += [pos(coll - problem.collision_budget * mass), pos(leak - problem.leak_budget * mass)]
    return np.sort(np.concatenate([np.atleast_1d(a) for a in out]))


@pytest.mark.mutation_kill
def test_constraints_are_the_documented_ones_at_arbitrary_points(program_case):
    """At random points (most constraints violated, by generic amounts) the violations of
    ``constraints`` are those of the numpy reference, entry for entry."""
    from pfnav.program.cvxpy_form import ProgramVariables, constraints

    name, problem = program_case
    if name == "chain":
        assert problem.no_approach, "the case must exercise the no-approach rows"
    rng = np.random.default_rng(3)
    for _ in range(3):
        x = ProgramVariables.create(problem)
        na = x.v.shape[0]
        x.v.value = rng.normal(0.5, 1.0, na)
        for w in x.fluxes:
            w.value = rng.normal(0.2, 1.0, na)
        fluxes = [w.value for w in x.fluxes]
        for dense in (False, True):
            got = np.sort(
                np.concatenate(
                    [np.atleast_1d(c.violation()) for c in constraints(problem, x, dense)]
                )
            )
            want = reference_violations(problem, x.v.value, fluxes)
            assert got.shape == want.shape, (name, got.shape, want.shape)
            np.testing.assert_allclose(got, want, rtol=1e-9, atol=1e-12)
            assert np.count_nonzero(want) > na  # the points really violate many constraints


@pytest.mark.mutation_kill
def test_enforce_pointwise_clips_onto_the_bound_and_the_curvature_cone():
    from types import SimpleNamespace

    from pfnav.program.problem import ROUNDING, enforce_pointwise

    r = 1 - ROUNDING
    v = np.array([1.0, 2.0, 1.0, 0.0])
    w = np.array([[0.5, -3.0, 2.0, 1.0], [0.5, 1.0, -1.5, 1.0]])
    bound = SimpleNamespace(curvature=None, control_bound=np.array([1.0, 0.5]), speed_bound=None)
    got = enforce_pointwise(bound, v, w)
    np.testing.assert_allclose(
        got, [[0.5, -2.0 * r, 1.0 * r, 0.0], [0.5 * r, 1.0 * r, -0.5 * r, 0.0]], rtol=1e-14
    )
    # the clip lands strictly inside |w_j| <= L_j v wherever it acts: the guarantee is exact
    assert np.all(np.abs(got) <= bound.control_bound[:, None] * v[None, :])
    assert np.abs(got[0, 1]) < 2.0 and np.abs(got[1, 0]) < 0.5
    assert w[0, 1] == -3.0  # the input is not changed
    cone = SimpleNamespace(curvature=2.0, control_bound=None, speed_bound=None)
    got = enforce_pointwise(cone, v, w)
    # w0 >= 0, then |w1| <= r w0 / C
    np.testing.assert_allclose(got, [[0.5, 0.0, 2.0, 1.0], [0.25 * r, 0.0, -1.0 * r, 0.5 * r]])
    both = SimpleNamespace(curvature=2.0, control_bound=np.array([1.0, 0.5]), speed_bound=None)
    got = enforce_pointwise(both, v, w)
    np.testing.assert_allclose(got, [[0.5, 0.0, 1.0 * r, 0.0], [0.25 * r, 0.0, -0.5 * r, 0.0]])
    # |w|_2 <= r L v: a column above it is scaled onto it (direction kept), one below is kept
    speed = SimpleNamespace(curvature=None, control_bound=None, speed_bound=1.0)
    got = enforce_pointwise(speed, v, w)
    norms = np.linalg.norm(w, axis=0)
    want = w * np.minimum(1.0, r * v / norms)[None, :]
    np.testing.assert_allclose(got, want, rtol=1e-14)
    assert np.all(np.linalg.norm(got, axis=0) <= v)


@pytest.mark.mutation_kill
def test_read_solution_maps_the_block_values_onto_the_full_basis(program_case):
    from types import SimpleNamespace

    from pfnav.program.cvxpy_form import ProgramVariables, read_solution
    from pfnav.program.problem import enforce_pointwise

    name, problem = program_case
    rng = np.random.default_rng(5)
    x = ProgramVariables.create(problem)
    na = x.v.shape[0]
    v = rng.uniform(-0.1, 1.0, na)
    x.v.value = v
    vals = []
    for w in x.fluxes:
        w.value = rng.normal(0.3, 0.5, na)
        vals.append(w.value)
    prob = SimpleNamespace(status="optimal", value=4.25)
    sol = read_solution(problem, prob, x, "CLARABEL", {"solve": 0.5})
    idx = problem.active
    vv = np.maximum(v, 0.0)
    clipped = [
        w if bl.sign == 0 else np.maximum(w, 0.0)
        for bl, w in zip(problem.blocks, vals, strict=True)
    ]
    v_full = np.zeros(problem.n_basis)
    v_full[idx] = vv
    w_full = np.zeros((problem.n_controls, problem.n_basis))
    for bl, w in zip(problem.blocks, clipped, strict=True):
        w_full[bl.control, idx] += bl.direction * w
    np.testing.assert_array_equal(sol.v, v_full)
    np.testing.assert_allclose(sol.w, enforce_pointwise(problem, v_full, w_full), rtol=1e-12)
    assert sol.status == "optimal" and sol.success and sol.solver == "CLARABEL"
    assert sol.objective == 4.25
    flow = problem.drift @ vv + sum(
        bl.generator @ w for bl, w in zip(problem.blocks, clipped, strict=True)
    )
    assert sol.liouville_residual == pytest.approx(np.abs(-flow - problem.m).max(), rel=1e-12)
    vf = v_full[problem.free]
    assert sol.traversability == pytest.approx(problem.d2 @ vf, rel=1e-12)
    assert sol.obstacle_mass == pytest.approx(problem.d1 @ vf, rel=1e-12, abs=1e-15)
    assert sol.expected_time == pytest.approx(problem.c @ vf, rel=1e-12)
    assert sol.timings["solve"] == 0.5 and set(problem.timings) <= set(sol.timings)
    if problem.counts_losses:
        mass = problem.m.sum()
        coll, leak = lost_mass(problem, vv, clipped)
        assert sol.collision_mass == pytest.approx(coll / mass, rel=1e-12)
        assert sol.leak_mass == pytest.approx(leak / mass, rel=1e-12)
        assert sol.collision_mass > 0 and sol.leak_mass > 0
    else:
        assert sol.collision_mass == 0.0 and sol.leak_mass == 0.0
    # a status other than optimal is no success; no values at all: zeros and no residual
    assert not read_solution(
        problem, SimpleNamespace(status="optimal_inaccurate", value=1.0), x, "S", {}
    ).success
    empty = ProgramVariables.create(problem)
    none = read_solution(problem, SimpleNamespace(status="infeasible", value=None), empty, "S", {})
    assert not none.success and np.isnan(none.objective) and none.liouville_residual == np.inf
    assert np.isnan(none.collision_mass) and np.isnan(none.leak_mass)
    assert not none.v.any() and not none.w.any()
