"""The upwind chain's estimator at scale: chunked velocity sums, linear construction."""

import numpy as np
import pytest
import scipy.sparse as sp

from pfnav.errors import InputError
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


# === mutation-kill tests ==========================================================================
# Written to kill the survivors of the mutation run of pfnav.learning.markov (docs/mutation.md,
# tools/run_mutation.sh). Each is an analytic case or checks a message that a user reads (the key,
# the row, the count), so a one-line change of the code makes it fail; each is marked mutation_kill
# (MUTATION_BASELINE=1 tools/run_mutation.sh leaves them out).


# --- pfnav.learning.markov: upwind_generator against a loop over the centres, face_outflow --------
def reference_upwind_generator(basis, velocity, stencil):
    """Dense generator built centre by centre from the rule of the docstring."""
    p, n = basis.size, basis.dim
    gen = np.zeros((p, p))
    for k in range(p):
        idx = np.array(np.unravel_index(k, basis.shape))
        z = np.asarray(velocity[k], dtype=float) / np.asarray(basis.spacing)
        moves = []
        first = 0 if stencil == "axis" else 2
        for i in range(first, n):
            step = np.zeros(n, dtype=int)
            step[i] = 1 if z[i] > 0 else -1
            moves.append((step, abs(z[i])))
        if stencil == "diagonal":
            s = [1 if z[0] > 0 else -1, 1 if z[1] > 0 else -1]
            diagonal_step = np.zeros(n, dtype=int)
            diagonal_step[:2] = s
            moves.append((diagonal_step, min(abs(z[0]), abs(z[1]))))
            straight = np.zeros(n, dtype=int)
            major = 0 if abs(z[0]) > abs(z[1]) else 1
            straight[major] = s[major]
            moves.append((straight, abs(abs(z[0]) - abs(z[1]))))
        for step, rate in moves:
            if rate == 0:
                continue
            gen[k, k] -= rate
            target = idx + step
            for i in basis.periodic:
                target[i] %= basis.shape[i]
            if all(0 <= target[i] < basis.shape[i] for i in range(n)):
                gen[np.ravel_multi_index(tuple(target), basis.shape), k] += rate
    return gen


def plane_basis(periodic=()):
    from pfnav.learning.basis import GaussianRBFGrid
    from pfnav.world.sets import Box

    return GaussianRBFGrid(Box([0.0, -1.0], [2.0, 2.0], periodic=periodic), (5, 4))


def car_basis():
    from pfnav.learning.basis import GaussianRBFGrid
    from pfnav.world.sets import Box

    return GaussianRBFGrid(Box([0.0, -1.0, -np.pi], [2.0, 2.0, np.pi], periodic=(2,)), (4, 5, 6))


def mixed_velocities(basis, seed):
    """Velocities of both signs, small (< 1 step/s) and large, exact zeros and exact ties
    |z0| = |z1| of the two position components."""
    rng = np.random.default_rng(seed)
    v = rng.normal(scale=1.5, size=(basis.size, basis.dim)) * np.asarray(basis.spacing)
    v[::7] *= 0.1
    v[1::5, 0] = 0.0
    v[2::6, 1] = 0.0
    tie = np.arange(3, basis.size, 4)
    v[tie, 1] = -v[tie, 0] / basis.spacing[0] * basis.spacing[1]
    return v


@pytest.mark.mutation_kill
@pytest.mark.parametrize("stencil", ["axis", "diagonal"])
@pytest.mark.parametrize("make_basis", [plane_basis, car_basis])
def test_upwind_generator_equals_the_centre_by_centre_reference(make_basis, stencil):
    from pfnav.learning.markov import upwind_generator

    basis = make_basis()
    for seed in range(3):
        v = mixed_velocities(basis, seed)
        gen = upwind_generator(basis, v, stencil)
        assert gen.shape == (basis.size, basis.size)
        np.testing.assert_allclose(
            gen.toarray(), reference_upwind_generator(basis, v, stencil), atol=1e-12
        )
        # the chain stores only moves: no zero rate off the diagonal
        off = gen.tocoo()
        assert np.all(off.data[off.row != off.col] > 0)


@pytest.mark.mutation_kill
def test_upwind_generator_wraps_a_periodic_position_coordinate_with_the_axis_stencil():
    from pfnav.learning.markov import upwind_generator

    basis = plane_basis(periodic=(0,))
    v = mixed_velocities(basis, 5)
    gen = upwind_generator(basis, v, "axis")
    np.testing.assert_allclose(
        gen.toarray(), reference_upwind_generator(basis, v, "axis"), atol=1e-12
    )


@pytest.mark.mutation_kill
def test_upwind_generator_defaults_to_the_diagonal_stencil():
    from pfnav.learning.markov import upwind_generator

    basis = plane_basis()
    v = mixed_velocities(basis, 1)
    np.testing.assert_array_equal(
        upwind_generator(basis, v).toarray(), upwind_generator(basis, v, "diagonal").toarray()
    )


@pytest.mark.mutation_kill
@pytest.mark.parametrize("periodic", [(0,), (1,)])
def test_diagonal_stencil_on_a_periodic_plane_is_rejected(periodic):
    from pfnav.learning.markov import upwind_generator

    basis = plane_basis(periodic=periodic)
    with pytest.raises(
        InputError,
        match=r"^stencil='diagonal' needs coordinates 0 and 1 to be the \(non-periodic\) position "
        r"plane; expected stencil='axis' for this basis$",
    ):
        upwind_generator(basis, np.zeros((basis.size, 2)), "diagonal")


@pytest.mark.mutation_kill
def test_diagonal_stencil_on_a_line_is_rejected_and_bad_input_is_named():
    from pfnav.learning.basis import GaussianRBFGrid
    from pfnav.learning.markov import upwind_generator
    from pfnav.world.sets import Box

    line = GaussianRBFGrid(Box([0.0], [1.0]), (6,))
    with pytest.raises(InputError, match=r"^stencil='diagonal' needs coordinates 0 and 1"):
        upwind_generator(line, np.ones((6, 1)), "diagonal")
    basis = plane_basis()
    with pytest.raises(InputError, match=r"^velocity has shape \(20, 3\); expected \(20, 2\)$"):
        upwind_generator(basis, np.zeros((20, 3)), "axis")
    with pytest.raises(
        InputError, match=r"^stencil='donor'; expected one of \('axis', 'diagonal'\)$"
    ):
        upwind_generator(basis, np.zeros((20, 2)), "donor")


@pytest.mark.mutation_kill
def test_face_outflow_of_an_analytic_generator():
    from pfnav.learning.markov import face_outflow

    # column 0 conserves with round-off of a large rate, column 1 loses half its rate 2,
    # column 2 conserves exactly, column 3 (not square-symmetric rows) loses all of rate 1
    gen = sp.csr_matrix(
        np.array(
            [
                [-100.0, 0.0, 0.0, 0.0],
                [100.0 - 1e-12, -2.0, 3.0, 0.0],
                [0.0, 1.0, -3.0, 0.0],
                [0.0, 0.0, 0.0, -1.0],
            ]
        )
    )
    np.testing.assert_allclose(face_outflow(gen), [0.0, 1.0, 0.0, 1.0], rtol=0, atol=1e-15)


@pytest.mark.mutation_kill
def test_face_outflow_is_the_rate_through_the_faces_of_the_chain():
    """A plane chain with uniform velocity +x: only the last column of centres leaks, at
    the rate V / spacing."""
    from pfnav.learning.markov import face_outflow, upwind_generator

    basis = plane_basis()
    v = np.tile([0.3, 0.0], (basis.size, 1))
    out = face_outflow(upwind_generator(basis, v, "axis")).reshape(basis.shape)
    expected = np.zeros(basis.shape)
    expected[-1, :] = 0.3 / basis.spacing[0]
    np.testing.assert_allclose(out, expected, rtol=1e-12, atol=0)
