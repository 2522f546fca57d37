"""Operators against analytic cases: translation and rotation flows, whose P-F generators
are known in closed form, and the structural properties of A-NSDMD."""

import numpy as np
import pytest

from pfnav.errors import InputError
from pfnav.learning.basis import GaussianRBFGrid
from pfnav.learning.operators import TransferOperatorEstimator, edmd
from pfnav.world.dynamics import LinearSystem, SingleIntegrator, generate_snapshots
from pfnav.world.sets import Box

DOMAIN = Box([-3, -3], [3, 3])


def bump(x, centre=(0.3, -0.4), s=0.6):
    """A smooth density and its gradient, shape (N,) and (N, 2)."""
    d = x - np.asarray(centre)
    val = np.exp(-np.sum(d**2, axis=1) / (2 * s**2))
    return val, -d / s**2 * val[:, None]


@pytest.fixture(scope="module")
def basis():
    return GaussianRBFGrid(DOMAIN, (25, 25))


@pytest.fixture(scope="module")
def interior():
    g = np.linspace(-1.5, 1.5, 13)
    return np.stack(np.meshgrid(g, g, indexing="ij"), axis=-1).reshape(-1, 2)


def coefficients(basis, f):
    """L2 projection of f onto the basis (least squares on a fine grid)."""
    nodes, _ = basis.quadrature(3)
    psi = basis(nodes)
    return np.linalg.lstsq(psi, f(nodes)[0], rcond=None)[0]


@pytest.fixture(scope="module")
def integrator_ops(basis):
    data = generate_snapshots(SingleIntegrator(), DOMAIN, 40000, 0.01, seed=3)
    return TransferOperatorEstimator(basis, drop_tolerance=0.0).fit(data).model_


def test_translation_generator_is_minus_derivative(basis, integrator_ops, interior):
    """u = e_j translates density: M_j acts on coefficients as -d/dx_j."""
    v = coefficients(basis, bump)
    _, grad = bump(interior)
    psi = basis(interior)
    for j in (1, 2):
        predicted = psi @ (integrator_ops.generators[j] @ v)
        exact = -grad[:, j - 1]
        err = np.abs(predicted - exact).max() / np.abs(exact).max()
        assert err < 0.05, f"M{j}: relative error {err:.3f}"


def test_driftless_system_has_zero_drift_generator(integrator_ops):
    assert np.abs(integrator_ops.generators[0].toarray()).max() < 1e-9


def test_ansdmd_conserves_mass(integrator_ops):
    """Row-normalised U, so P = U^T has unit column sums and 1^T M_j = 0."""
    pf = integrator_ops.pf
    assert np.allclose(pf.sum(axis=1), 1.0, atol=1e-10)
    for mat in integrator_ops.generators:
        assert np.abs(np.asarray(mat.sum(axis=0))).max() < 1e-6


@pytest.mark.slow
def test_rotation_drift_generator(basis, interior):
    """xdot = (-x2, x1) is divergence-free: the P-F generator is -f . grad rho."""
    system = LinearSystem([[0.0, -1.0], [1.0, 0.0]], np.eye(2))
    data = generate_snapshots(system, DOMAIN, 40000, 0.01, seed=4)
    ops = TransferOperatorEstimator(basis, drop_tolerance=0.0).fit(data).model_
    v = coefficients(basis, bump)
    _, grad = bump(interior)
    f = system.drift(interior)
    exact = -np.sum(f * grad, axis=1)
    predicted = basis(interior) @ (ops.generators[0] @ v)
    err = np.abs(predicted - exact).max() / np.abs(exact).max()
    assert err < 0.05


def test_edmd_recovers_a_linear_map_in_the_span():
    """If Psi(Y) = Psi(X) B exactly, EDMD returns U = B."""
    rng = np.random.default_rng(0)
    psi_x = rng.random((500, 6))
    b = rng.random((6, 6))
    g, a = psi_x.T @ psi_x / 500, psi_x.T @ (psi_x @ b) / 500
    assert np.allclose(edmd(g, a), b, atol=1e-9)


def test_singular_gram_raises_with_advice():
    g = np.zeros((3, 3))
    with pytest.raises(InputError, match="not positive definite"):
        edmd(g, g)


def test_unknown_method_is_rejected(basis):
    data = generate_snapshots(SingleIntegrator(), DOMAIN, 1000, 0.01, seed=0)
    with pytest.raises(InputError, match="method='dmd'"):
        TransferOperatorEstimator(basis, method="dmd").fit(data)


def dense_ansdmd_reference(centres, sigma, data):
    """A-NSDMD written out densely from its definition (FORMULATION.md section 3), with the
    untruncated Gaussians: the slow reference of the estimator's sparse pipeline."""

    def psi(x):
        d2 = ((x[:, None, :] - centres[None, :, :]) / sigma) ** 2
        return np.exp(-0.5 * d2.sum(axis=2))

    px = psi(data.x)
    q = px.shape[0]
    g = px.T @ px / q
    pfs = []
    for y in data.y:
        u = np.linalg.solve(g, px.T @ psi(y) / q)
        pfs.append((u / u.sum(axis=1, keepdims=True)).T)
    eye = np.eye(len(centres))
    m0 = (pfs[0] - eye) / data.dt
    return np.stack(pfs), [m0] + [(p - eye) / data.dt - m0 for p in pfs[1:]]


def test_fit_matches_a_dense_reference_and_follows_the_seed():
    """The sparse estimator equals the dense definition on a small basis (cutoff so wide
    that truncation is below round-off), and the seed of the data decides the fit."""
    small = GaussianRBFGrid(DOMAIN, (7, 6), cutoff=9.0)
    data = generate_snapshots(SingleIntegrator(), DOMAIN, 3000, 0.01, seed=7)
    model = TransferOperatorEstimator(small, drop_tolerance=0.0).fit(data).model_
    pf_ref, gens_ref = dense_ansdmd_reference(small.centres, small.sigma, data)
    assert np.allclose(model.pf, pf_ref, rtol=0, atol=1e-8)
    scale = max(np.abs(ref).max() for ref in gens_ref)  # M0 of a driftless system is round-off
    for mat, ref in zip(model.generators, gens_ref, strict=True):
        assert np.abs(mat.toarray() - ref).max() <= 1e-8 * scale
    other = generate_snapshots(SingleIntegrator(), DOMAIN, 3000, 0.01, seed=8)
    refit = TransferOperatorEstimator(small, drop_tolerance=0.0).fit(other).model_
    assert np.abs(refit.pf - model.pf).max() > 1e-6
