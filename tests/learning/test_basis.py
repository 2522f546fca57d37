import numpy as np
import pytest
import scipy.sparse as sp

from pfnav.errors import InputError
from pfnav.learning.basis import GaussianRBFGrid
from pfnav.world.sets import Box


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


# --- chunked evaluation and lazy quadrature -------------------------------------------


def assert_same_csr(a, b):
    a, b = a.tocsr(), b.tocsr()
    assert a.shape == b.shape
    np.testing.assert_array_equal(a.indptr, b.indptr)
    np.testing.assert_array_equal(a.indices, b.indices)
    np.testing.assert_array_equal(a.data, b.data)


@pytest.mark.parametrize(
    "box, shape",
    [
        (Box([-3, -3], [3, 3]), (25, 25)),
        (Box([0, 0, -np.pi], [1, 1, np.pi], periodic=(2,)), (5, 5, 8)),
        (Box([0, -np.pi], [1, np.pi], periodic=(1,)), (6, 3)),  # the stencil wraps onto itself
    ],
)
def test_chunked_evaluation_equals_one_piece(rng, box, shape):
    basis = GaussianRBFGrid(box, shape)
    x = rng.uniform(box.lower - 0.2, box.upper + 0.2, (1001, box.dim))
    whole = basis.evaluate(x, chunk_size=10_000)
    assert whole.nnz < 1001 * basis.stencil_size  # entries beyond the cutoff are not stored
    if basis.stencil_size <= basis.size:  # no self-wrapping stencil: one image per centre
        dense = whole.toarray()
        np.testing.assert_allclose(dense, dense_reference(basis, x) * (dense > 0))
    for chunk in (1, 7, 250, 1000, 1001):
        assert_same_csr(basis.evaluate(x, chunk_size=chunk), whole)
    blocks = list(basis.evaluate_chunks(x, chunk_size=300))
    assert [lo for lo, _ in blocks] == [0, 300, 600, 900]
    assert_same_csr(sp.vstack([b for _, b in blocks]), whole)


def test_chunked_evaluation_bounds_the_intermediates():
    # 200 000 points on 100 x 100 centres: in one piece the (N, 25) stencil arrays take
    # ~200 MB; in chunks of 10 000 points the peak is the result (about 13 entries a row)
    # and its concatenation.
    from pfnav.profiling import stage

    basis = GaussianRBFGrid(Box([0, 0], [1, 1]), (100, 100))
    x = np.random.default_rng(0).uniform(0, 1, (200_000, 2))
    with stage("one piece") as whole:
        psi = basis.evaluate(x, chunk_size=200_000)
    result_mb = (psi.data.nbytes + psi.indices.nbytes + psi.indptr.nbytes) / 2**20
    nnz = psi.nnz
    del psi
    with stage("chunks") as chunked:
        psi = basis.evaluate(x, chunk_size=10_000)
    assert psi.nnz == nnz
    assert chunked.peak_mb < 0.5 * whole.peak_mb
    assert chunked.peak_mb < 2.5 * result_mb + 30


def test_quadrature_chunks_are_the_quadrature_in_order():
    basis = GaussianRBFGrid(Box([0, 0, -np.pi], [1, 2, np.pi], periodic=(2,)), (4, 5, 6))
    nodes, volume = basis.quadrature(3)
    axes, volume_axes = basis.quadrature_axes(3)
    assert volume_axes == volume and nodes.shape[0] == np.prod([a.size for a in axes])
    blocks = list(basis.quadrature_chunks(3, chunk_size=1000))
    assert [lo for lo, _ in blocks] == list(range(0, nodes.shape[0], 1000))
    np.testing.assert_array_equal(np.vstack([b for _, b in blocks]), nodes)
    with pytest.raises(InputError, match="chunk_size 0"):
        next(basis.quadrature_chunks(3, chunk_size=0))
    with pytest.raises(InputError, match="chunk_size -1"):
        basis.evaluate(nodes[:3], chunk_size=-1)
