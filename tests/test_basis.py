import numpy as np
import pytest

from pfnav.basis import GaussianRBFGrid
from pfnav.errors import InputError
from pfnav.sets import Box


def dense_reference(basis, x):
    z = (x[:, None, :] - basis.centres[None, :, :]) / basis.sigma
    for i in basis.periodic:
        period = basis.domain.widths[i]
        d = x[:, None, i] - basis.centres[None, :, i]
        z[..., i] = (d - period * np.round(d / period)) / basis.sigma[i]
    return np.exp(-0.5 * np.sum(z**2, axis=-1))


def test_sparse_matches_dense_within_truncation(rng):
    basis = GaussianRBFGrid(Box([-3, -3], [3, 3]), (25, 25))
    x = rng.uniform(-3.2, 3.2, (300, 2))
    err = np.abs(basis(x) - dense_reference(basis, x)).max()
    assert err <= np.exp(-0.5 * basis.cutoff**2) + 1e-12
    assert basis.evaluate(x).nnz <= 300 * 25


def test_sigma_is_half_the_spacing():
    basis = GaussianRBFGrid(Box([-3, -3], [3, 3]), (25, 25))
    assert np.allclose(basis.spacing, 0.25) and np.allclose(basis.sigma, 0.125)


def test_periodic_axis_is_continuous_across_the_wrap(rng):
    box = Box([0, 0, -np.pi], [1, 1, np.pi], periodic=(2,))
    basis = GaussianRBFGrid(box, (5, 5, 8))
    pts = rng.uniform(0, 1, (50, 3))
    a, b = pts.copy(), pts.copy()
    a[:, 2], b[:, 2] = np.pi - 1e-9, -np.pi + 1e-9
    assert np.abs(basis(a) - basis(b)).max() < 1e-6
    err = np.abs(basis(pts) - dense_reference(basis, pts)).max()
    assert err <= np.exp(-0.5 * basis.cutoff**2) + 1e-12


def test_quadrature_integrates_interior_gaussian():
    basis = GaussianRBFGrid(Box([-3, -3], [3, 3]), (25, 25))
    nodes, vol = basis.quadrature(3)
    k = np.argmin(np.linalg.norm(basis.centres, axis=1))  # the centre at the origin
    integral = vol * basis.evaluate(nodes)[:, k].sum()
    assert integral == pytest.approx(2 * np.pi * 0.125**2, rel=1e-3)


def test_bad_shape_is_rejected():
    with pytest.raises(InputError, match="expected 2 counts"):
        GaussianRBFGrid(Box([-1, -1], [1, 1]), (5, 5, 5))
