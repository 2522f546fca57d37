"""Tests of exact NSDMD (pfnav.learning.nsdmd): the fast solver against the cvxpy reference,
analytic cases, the certificate, the working set, and bad input."""

import numpy as np
import pytest
import scipy.sparse as sp

from pfnav.errors import InputError
from pfnav.learning.basis import GaussianRBFGrid
from pfnav.learning.nsdmd import NSDMDResult, markov_projection, nsdmd, nsdmd_objective
from pfnav.learning.nsdmd_reference import nsdmd_reference
from pfnav.learning.operators import TransferOperatorEstimator, edmd, gram_matrices, row_normalise
from pfnav.learning.simplex import project_rows_to_simplex
from pfnav.world.dynamics import DubinsCar, SingleIntegrator, generate_snapshots
from pfnav.world.sets import Box

SQUARE = Box([-3.0, -3.0], [3.0, 3.0])


def assert_feasible(res: NSDMDResult, p: int):
    """The constraints hold on the output, and the reported fields describe it."""
    assert res.K.shape == (p, p)
    assert np.all(np.isfinite(res.K))
    assert res.K.min() >= 0.0
    assert np.abs(res.K.sum(axis=1) - 1.0).max() <= 1e-8
    assert res.markov_residual == pytest.approx(np.abs(res.K.sum(axis=1) - 1.0).max(), abs=0)
    assert res.min_entry == res.K.min()
    np.testing.assert_array_equal(res.pf, res.K.T)


def gram_pair(shape, flow, dt=0.01, samples_per_rbf=40, seed=0, dynamics=None, domain=SQUARE):
    dyn = dynamics or SingleIntegrator()
    basis = GaussianRBFGrid(domain, shape)
    data = generate_snapshots(dyn, domain, samples_per_rbf * basis.size, dt, seed)
    return gram_matrices(basis.evaluate(data.x), basis.evaluate(data.y[flow]))


# --- the row-wise simplex projection ------------------------------------------------------


def simplex_projection_kkt(v):
    """Slow reference: bisection on the threshold of each row, to machine precision."""
    out = np.empty_like(v)
    for i, row in enumerate(v):
        lo, hi = row.max() - 1.0, row.max()
        for _ in range(200):
            mid = 0.5 * (lo + hi)
            lo, hi = (mid, hi) if np.maximum(row - mid, 0).sum() > 1 else (lo, mid)
        out[i] = np.maximum(row - 0.5 * (lo + hi), 0)
    return out


@pytest.mark.parametrize("scale", [1e-3, 1.0, 50.0])
def test_projection_matches_bisection_reference(rng, scale):
    v = rng.normal(size=(40, 17)) * scale
    ref = simplex_projection_kkt(v)
    for method in ("newton", "sort"):
        x, tau = project_rows_to_simplex(v, method=method)
        np.testing.assert_allclose(x, ref, atol=1e-12 * max(scale, 1))
        np.testing.assert_allclose(x, np.maximum(v - tau[:, None], 0), atol=1e-15)
        assert np.abs(x.sum(axis=1) - 1).max() < 1e-13


def test_projection_warm_start_from_any_threshold(rng):
    v = rng.normal(size=(30, 12))
    exact, tau = project_rows_to_simplex(v)
    for start in (tau + 0.3, tau - 5.0, np.full(30, 1e9), np.full(30, np.nan), tau):
        x, _ = project_rows_to_simplex(v, tau=start)
        np.testing.assert_allclose(x, exact, atol=1e-14)


def test_projection_padding_and_feasible_points(rng):
    v = rng.random((5, 6))
    v /= v.sum(axis=1, keepdims=True)  # already on the simplex: the projection is itself
    np.testing.assert_allclose(project_rows_to_simplex(v)[0], v, atol=1e-15)
    padded = np.hstack([v, np.full((5, 3), -np.inf)])
    x, _ = project_rows_to_simplex(padded)
    np.testing.assert_allclose(x[:, :6], v, atol=1e-15)
    assert np.all(x[:, 6:] == 0)


def test_projection_rejects_bad_rows():
    with pytest.raises(InputError, match="finite"):
        project_rows_to_simplex(np.array([[-np.inf, -np.inf], [0.0, 1.0]]))
    with pytest.raises(InputError, match="NaN"):
        project_rows_to_simplex(np.array([[np.nan, 1.0]]))
    with pytest.raises(InputError, match="method"):
        project_rows_to_simplex(np.ones((2, 2)), method="bisect")


# --- analytic cases -----------------------------------------------------------------------


def test_identity_gram_gives_the_projection_of_a(rng):
    """With G = c I the problem is the row-wise projection of A / c (a closed form)."""
    p = 12
    a = rng.normal(size=(p, p))
    res = nsdmd(3.0 * np.eye(p), a)
    assert res.success and res.status == "optimal"
    assert_feasible(res, p)
    np.testing.assert_allclose(res.K, markov_projection(a / 3.0), atol=1e-7)


def test_mass_spread_over_far_entries_switches_to_dense():
    """G = I, A = I / 2: the optimum puts 1/(2P) on *every* entry, none of which is in the
    pattern of G (the diagonal); the working set must notice and finish densely."""
    p = 10
    res = nsdmd(np.eye(p), 0.5 * np.eye(p))
    expected = 0.5 * np.eye(p) + 0.5 / p
    assert res.success
    assert res.solver == "apg-local+dense"
    assert_feasible(res, p)
    np.testing.assert_allclose(res.K, expected, atol=1e-7)


def test_markov_data_is_reproduced_exactly(rng):
    """If A = G K* with K* feasible, K* is optimal with objective 0."""
    p = 15
    m = rng.random((40, p))
    g = m.T @ m / 40
    k_true = rng.random((p, p)) ** 4
    k_true /= k_true.sum(axis=1, keepdims=True)
    res = nsdmd(g, g @ k_true, rtol=1e-12, atol=1e-24)
    assert_feasible(res, p)
    assert res.objective < 1e-6 * np.linalg.norm(g @ k_true)
    np.testing.assert_allclose(res.K, k_true, atol=1e-4)


def test_zero_control_flow_gives_identity():
    """u = 0 for the single integrator: Y = X, so A = G and K = I (objective ~ 0)."""
    g, a = gram_pair((6, 6), flow=0)
    res = nsdmd(g, a)
    assert res.success
    assert_feasible(res, 36)
    np.testing.assert_allclose(res.K, np.eye(36), atol=1e-9)


# --- fast solver against the cvxpy reference ------------------------------------------------


@pytest.mark.parametrize(
    "shape, flow, dt",
    [((5, 5), 1, 0.01), ((5, 6), 2, 0.01), ((6, 6), 1, 0.05), ((5, 5), 2, 0.3)],
)
def test_fast_matches_reference_single_integrator(shape, flow, dt):
    g, a = gram_pair(shape, flow, dt=dt)
    p = g.shape[0]
    ref = nsdmd_reference(g, a)
    assert ref.success, ref.status
    for support in ("local", "dense"):
        fast = nsdmd(g, a, support=support)
        assert fast.success
        assert_feasible(fast, p)
        assert abs(fast.objective - ref.objective) <= 1e-6 * ref.objective
        # the certificate is honest: it bounds the excess over the reference's optimum
        assert fast.objective**2 - ref.objective**2 <= fast.gap + 1e-9 * ref.objective**2


def test_fast_matches_reference_dubins_periodic():
    dom = Box([-2.0, -2.0, -np.pi], [2.0, 2.0, np.pi], periodic=(2,))
    g, a = gram_pair((3, 3, 4), flow=1, dt=0.05, dynamics=DubinsCar(), domain=dom)
    ref = nsdmd_reference(g, a)
    fast = nsdmd(g, a)
    assert ref.success and fast.success
    assert_feasible(fast, 36)
    assert abs(fast.objective - ref.objective) <= 1e-6 * ref.objective


def test_working_set_grows_when_the_flow_moves_beyond_the_neighbours():
    """dt = 1.5 moves samples six spacings: the optimum needs entries between centres
    that no sample sees together, outside the first working set (the pattern of G)."""
    g, a = gram_pair((5, 9), flow=2, dt=1.5)
    ref = nsdmd_reference(g, a)
    fast = nsdmd(g, a, support="local")
    first = (sp.csr_matrix(g) != 0).nnz
    assert fast.success and fast.n_rounds > 1 and fast.support > first
    assert np.any((fast.K > 1e-6) & (g == 0))
    assert_feasible(fast, g.shape[0])
    assert abs(fast.objective - ref.objective) <= 1e-6 * ref.objective


@pytest.mark.parametrize("seed", range(3))
def test_fast_matches_reference_random_dense(seed):
    """A generic dense G (auto picks the dense iteration) and a generic A."""
    rng = np.random.default_rng(seed)
    p = 9
    m = rng.normal(size=(30, p))
    g = m.T @ m / 30
    a = g @ rng.normal(size=(p, p)) + 0.1 * rng.normal(size=(p, p))
    ref = nsdmd_reference(g, a)
    fast = nsdmd(g, a)
    assert fast.solver == "apg-dense"
    assert_feasible(fast, p)
    assert abs(fast.objective - ref.objective) <= 1e-6 * ref.objective


# --- NSDMD against A-NSDMD ------------------------------------------------------------------


@pytest.mark.parametrize("seed", range(4))
def test_nsdmd_not_above_ansdmd_when_ansdmd_is_feasible(seed):
    """A positive Koopman matrix with row sums != 1: A-NSDMD's matrix is then feasible, so
    the exact optimum cannot be worse (here it is better: A-NSDMD's matrix is not a KKT point)."""
    rng = np.random.default_rng(seed)
    p = 20
    m = np.abs(rng.normal(size=(60, p)))
    g = m.T @ m / 60
    u = rng.random((p, p)) * rng.uniform(0.5, 1.5, size=(p, 1))
    a = g @ u
    u_hat = row_normalise(edmd(g, a))
    assert u_hat.min() >= 0  # the premise of the test
    ansdmd_objective = nsdmd_objective(g, a, u_hat)
    res = nsdmd(g, a)
    assert_feasible(res, p)
    assert res.objective <= ansdmd_objective * (1 + 1e-12)
    assert res.objective < ansdmd_objective * (1 - 1e-6)


def test_nsdmd_not_above_projected_ansdmd_on_real_data():
    """Real operators have negative A-NSDMD entries; the exact fit still beats A-NSDMD's
    matrix projected onto the constraint set (the warm start)."""
    g, a = gram_pair((6, 7), flow=2)
    u_hat = row_normalise(edmd(g, a))
    assert u_hat.min() < 0
    res = nsdmd(g, a)
    assert_feasible(res, 42)
    assert res.objective <= nsdmd_objective(g, a, markov_projection(u_hat))


# --- statuses, estimator, bad input ---------------------------------------------------------


def test_iteration_limit_reports_failure_but_stays_feasible():
    g, a = gram_pair((6, 6), flow=2)
    res = nsdmd(g, a, max_iter=3, check_every=1, rtol=0.0, atol=0.0)
    assert not res.success and res.status == "max_iter"
    assert res.n_iter == 3
    assert_feasible(res, 36)


def test_estimator_nsdmd_method():
    basis = GaussianRBFGrid(SQUARE, (6, 6))
    data = generate_snapshots(SingleIntegrator(), SQUARE, 2000, 0.01, seed=3)
    est = TransferOperatorEstimator(basis, method="nsdmd").fit(data)
    model = est.model_
    assert model.method == "nsdmd"
    assert len(est.nsdmd_results_) == 3 and all(r.success for r in est.nsdmd_results_)
    assert model.diagnostics["min_entry"] >= 0
    assert model.diagnostics["markov_residual"] <= 1e-8
    for r, pf in zip(est.nsdmd_results_, model.pf, strict=True):
        np.testing.assert_array_equal(pf, r.K.T)


@pytest.mark.parametrize("solver", [nsdmd, nsdmd_reference])
def test_bad_gram_input_raises(solver):
    good = np.eye(3)
    with pytest.raises(InputError, match=r"G has shape \(3, 4\)"):
        solver(np.ones((3, 4)), good)
    with pytest.raises(InputError, match="equal shapes"):
        solver(good, np.eye(4))
    with pytest.raises(InputError, match="square"):
        solver(np.ones(3), good)
    bad = good.copy()
    bad[1, 2] = np.nan
    with pytest.raises(InputError, match=r"A\[1, 2\] = nan"):
        solver(good, bad)
    bad[1, 2] = np.inf
    with pytest.raises(InputError, match=r"G\[1, 2\] = inf"):
        solver(bad, good)


def test_bad_options_raise():
    g = np.eye(3)
    with pytest.raises(InputError, match="support"):
        nsdmd(g, g, support="banded")
    with pytest.raises(InputError, match="rtol"):
        nsdmd(g, g, rtol=-1.0)
    with pytest.raises(InputError, match="max_iter"):
        nsdmd(g, g, max_iter=0)
    with pytest.raises(InputError, match="k0 has shape"):
        nsdmd(g, g, k0=np.eye(2))


# --- helpers of the Table-I experiment ------------------------------------------------------


def test_operator_quality_of_standing_still_and_of_edmd():
    """K = I predicts Psi(Y) by Psi(X): prediction error exactly 1; EDMD does better."""
    from pfnav.learning.quality import operator_quality

    basis = GaussianRBFGrid(SQUARE, (6, 6))
    data = generate_snapshots(SingleIntegrator(), SQUARE, 2000, 0.05, seed=1)
    holdout = generate_snapshots(SingleIntegrator(), SQUARE, 2000, 0.05, seed=2)
    eye = np.broadcast_to(np.eye(36), (3, 36, 36)).copy()
    q = operator_quality(basis, data, eye, holdout)
    assert q["prediction_error"] == pytest.approx(1.0, abs=1e-12)
    assert q["markov_residual"] == 0 and q["min_entry"] == 0
    edmd_pf = TransferOperatorEstimator(basis, method="edmd").fit(data).model_.pf
    q = operator_quality(basis, data, edmd_pf, holdout)
    assert q["fit_residual"] < 1e-10
    assert q["prediction_error"] < 0.9


def test_objective_agreement_and_slope():
    from pfnav.experiments.nsdmd_timing import fitted_slope, objective_agreement

    # the u = 0 flow's optimum is at round-off: it must not count
    assert objective_agreement([1e-17, 2.0], [3e-18, 2.0 * (1 + 1e-9)], [1.0, 1.0]) < 2e-9
    entries = [{"n_rbf": n, "seconds": 3e-9 * n**2.5} for n in (100, 400, 1600)]
    assert fitted_slope(entries) == pytest.approx(2.5)
    # only the three largest sizes count: a slow small size does not bend the slope
    assert fitted_slope([{"n_rbf": 10, "seconds": 1.0}] + entries) == pytest.approx(2.5)
    assert fitted_slope(entries[:1]) is None
