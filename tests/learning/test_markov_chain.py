"""The upwind chain's estimator at scale: chunked velocity sums, linear construction."""

import numpy as np
import pytest
import scipy.sparse as sp

from pfnav.learning.basis import GaussianRBFGrid
from pfnav.learning.markov import (
    UpwindMarkovEstimator,
    face_outflow,
    stencil_generator,
    upwind_generator,
)
from pfnav.learning.velocities import centre_velocities
from pfnav.world.dynamics import DubinsCar, SingleIntegrator, generate_snapshots
from pfnav.world.sets import Box


def reference_centre_velocities(basis, data, bandwidth):
    """The implementation before chunking: the whole (P, Q) basis matrix at once."""
    psi_t = basis.evaluate(data.x).T.tocsr()
    if bandwidth != 1.0:
        psi_t.data **= 1.0 / bandwidth**2
    weight = np.asarray(psi_t.sum(axis=1)).ravel()
    out = np.empty((data.y.shape[0], basis.size, basis.dim))
    for j, y in enumerate(data.y):
        step = y - data.x
        for i in basis.periodic:
            period = basis.domain.widths[i]
            step[:, i] = (step[:, i] + period / 2) % period - period / 2
        out[j] = (psi_t @ (step / data.dt)) / weight[:, None]
    return out


@pytest.mark.parametrize(
    "dynamics, box, shape",
    [
        (SingleIntegrator(), Box([-1, -1], [2, 1]), (12, 9)),
        (DubinsCar(), Box([0, 0, -np.pi], [2, 2, np.pi], periodic=(2,)), (6, 6, 8)),
    ],
)
@pytest.mark.parametrize("bandwidth", [1.0, 0.5])
def test_chunked_velocities_equal_the_whole_matrix(dynamics, box, shape, bandwidth):
    basis = GaussianRBFGrid(box, shape)
    data = generate_snapshots(dynamics, box, 30 * basis.size, 0.01, seed=4)
    reference = reference_centre_velocities(basis, data, bandwidth)
    for chunk in (None, 1000, 777, data.n_samples):
        got = centre_velocities(basis, data, bandwidth, chunk_size=chunk)
        np.testing.assert_allclose(got, reference, rtol=1e-10, atol=1e-12)


def test_single_integrator_velocities_are_the_unit_inputs():
    # y = x + dt u exactly: every kernel average of (y - x) / dt is u
    box = Box([0, 0], [3, 3])
    basis = GaussianRBFGrid(box, (15, 15))
    data = generate_snapshots(SingleIntegrator(), box, 20 * basis.size, 0.01, seed=1)
    vel = centre_velocities(basis, data, 0.5, chunk_size=500)
    np.testing.assert_allclose(vel[0], 0.0, atol=1e-9)
    np.testing.assert_allclose(vel[1], np.tile([1.0, 0.0], (basis.size, 1)), atol=1e-9)
    np.testing.assert_allclose(vel[2], np.tile([0.0, 1.0], (basis.size, 1)), atol=1e-9)


def test_generator_nonzeros_grow_linearly_with_the_centres():
    # at most 3 entries a column for the diagonal stencil in the plane (stay, axis, diagonal)
    rng = np.random.default_rng(0)
    for side in (20, 60):
        basis = GaussianRBFGrid(Box([0, 0], [1, 1]), (side, side))
        gen = upwind_generator(basis, rng.normal(size=(basis.size, 2)), "diagonal")
        assert gen.nnz <= 3 * basis.size
        off = gen - sp.diags(gen.diagonal())
        assert off.min() >= 0
        assert np.all(np.asarray(gen.sum(axis=0)).ravel() <= 1e-12)


def test_estimator_fit_is_unchanged_by_the_chunked_velocities():
    box = Box([-1, -1], [1, 1])
    basis = GaussianRBFGrid(box, (10, 10))
    data = generate_snapshots(SingleIntegrator(), box, 3000, 0.01, seed=2)
    model = UpwindMarkovEstimator(basis, bandwidth=0.5).fit(data).model_
    vel = reference_centre_velocities(basis, data, 0.5)
    np.testing.assert_allclose(model.velocities, vel, rtol=1e-10, atol=1e-12)
    expected = upwind_generator(basis, vel[1] - vel[0], "diagonal")
    assert abs(model.forward[0] - expected).max() < 1e-8


def test_stencil_generator_reproduces_a_hand_built_generator():
    """2 x 3 centres, axis 0 periodic (2 centres: one step either way lands on the same
    centre, so those rates add up), axis 1 bounded (a move past either face leaves)."""
    basis = GaussianRBFGrid(Box([0, 0], [2, 3], periodic=(0,)), (2, 3))  # k = 3 i + j
    p = basis.size

    def offset(step):
        return np.tile(np.asarray(step, dtype=int), (p, 1))

    moves = [
        (offset((1, 0)), np.arange(1.0, 7.0)),  # rates 1..6
        (offset((-1, 0)), np.full(p, 0.5)),  # to the same centre as (1, 0)
        (offset((0, 1)), np.array([0.0, 1.0, 0.0, 0.0, 0.0, 7.0])),  # k = 5 leaves
        (offset((0, -1)), np.array([0.0, 0.0, 0.0, 2.0, 0.0, 0.0])),  # k = 3 leaves
    ]
    expected = np.zeros((p, p))
    expected[[3, 4, 5, 0, 1, 2], range(p)] = [1.5, 2.5, 3.5, 4.5, 5.5, 6.5]
    expected[2, 1] = 1.0
    expected[range(p), range(p)] = [-1.5, -3.5, -3.5, -6.5, -5.5, -13.5]
    gen = stencil_generator(basis, moves)
    assert isinstance(gen, sp.csr_matrix) and gen.shape == (p, p)
    np.testing.assert_array_equal(gen.toarray(), expected)
    assert gen.nnz == 13  # no entry for a zero rate; the diagonal always stored
    np.testing.assert_array_equal(face_outflow(gen), [0, 0, 0, 2, 0, 7])
