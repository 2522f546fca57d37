"""End to end: Example 1 (small) reaches the target, avoids the obstacle, respects the
bound, and what the density predicts matches what simulation measures."""

import numpy as np
import pytest

from pfnav.control.feedback import DensityFeedback
from pfnav.control.simulate import simulate
from pfnav.errors import InputError


def test_reach_avoid_and_bound(example1, example1_closed_loop):
    s = example1_closed_loop.summary()
    assert s["n_reached"] == s["n_trajectories"] == 24
    assert s["n_collided"] == 0 and s["n_left_domain"] == 0
    assert s["max_abs_u"] <= 1.0


def test_predicted_traversability_matches_simulation(example1, example1_closed_loop):
    predicted = example1["solution"].traversability
    simulated = example1_closed_loop.summary()["traversability_simulated"]
    assert simulated == pytest.approx(predicted, rel=0.15)


def test_trajectories_stay_out_of_the_obstacle(example1, example1_closed_loop):
    obstacle = example1["scenario"].obstacles[0]
    pos = example1_closed_loop.states.reshape(-1, 2)
    pos = pos[~np.isnan(pos[:, 0])]
    assert np.all(obstacle.signed_distance(pos) > 0)


def _simulate(example1, x0):
    e = example1
    sc = e["scenario"]
    fb = DensityFeedback(sc.basis, e["solution"].v, e["solution"].w)
    return simulate(
        sc.dynamics,
        fb,
        x0,
        domain=sc.domain,
        target=sc.target,
        obstacles=sc.obstacles,
        traversability=sc.traversability,
        t_max=1.0,
    )


def test_start_inside_obstacle_is_rejected(example1):
    with pytest.raises(InputError, match=r"start \[0.1, -0.2\] lies inside the obstacle"):
        _simulate(example1, [[0.1, -0.2]])


def test_start_outside_domain_is_rejected(example1):
    with pytest.raises(InputError, match=r"start \[4.0, 0.0\] lies outside the domain"):
        _simulate(example1, [[4.0, 0.0]])


def test_nonfinite_start_is_rejected(example1):
    with pytest.raises(InputError, match="non-finite point"):
        _simulate(example1, [[np.nan, 0.0]])


def test_simulation_on_a_known_field_is_exact():
    """u = const on a single integrator: straight lines, time = distance / speed."""
    from pfnav.world.dynamics import SingleIntegrator
    from pfnav.world.sets import Box, Disc

    res = simulate(
        SingleIntegrator(),
        lambda x: np.tile([0.5, 0.0], (len(x), 1)),
        np.array([[-2.0, 0.0], [-2.0, 1.0]]),
        domain=Box([-3, -3], [3, 3]),
        target=Disc((2.0, 0.0), 0.5),
        traversability=lambda x: np.full(len(x), 2.0),
        dt=0.01,
        t_max=20.0,
    )
    m = res.metrics
    assert bool(m.reached[0]) and not bool(m.reached[1])
    assert m.time[0] == pytest.approx(3.5 / 0.5, abs=0.011)
    assert m.int_b_dt[0] == pytest.approx(2.0 * m.time[0])
    assert m.int_b_ds[0] == pytest.approx(2.0 * m.path_length[0])
    assert m.energy[0] == pytest.approx(0.25 * m.time[0])


def test_a_trajectory_entering_an_obstacle_is_counted_as_collided():
    """u = (0.5, 0): the start on x2 = 0 drives through the disc at the origin, the one on
    x2 = 1.5 passes above it; only the first is collided, in metrics and summary."""
    from pfnav.world.dynamics import SingleIntegrator
    from pfnav.world.sets import Box, Disc

    res = simulate(
        SingleIntegrator(),
        lambda x: np.tile([0.5, 0.0], (len(x), 1)),
        np.array([[-2.0, 0.0], [-2.0, 1.5], [-2.0, -0.95]]),
        domain=Box([-3, -3], [3, 3]),
        target=Disc((2.5, 0.0), 0.4),
        obstacles=(Disc((0.0, 0.0), 1.0),),
        traversability=lambda x: np.ones(len(x)),
        dt=0.01,
        t_max=12.0,
    )
    assert res.metrics["collided"].tolist() == [True, False, True]
    assert res.summary()["n_collided"] == 2
    # entering is recorded, not stopped: the first trajectory still reaches the target
    assert res.metrics["reached"].tolist() == [True, False, False]


@pytest.mark.parametrize(
    "shape,periodic",
    [((9, 7), ()), ((6, 5, 8), (2,)), ((5, 4, 4), (2,))],  # the last wraps onto itself
)
@pytest.mark.parametrize("form", ["ratio", "coefficient"])
def test_stencil_feedback_equals_the_sparse_basis_evaluation(shape, periodic, form):
    from pfnav.learning.basis import GaussianRBFGrid
    from pfnav.world.sets import Box

    dim = len(shape)
    lower, upper = [-2.0, -1.0, -np.pi][:dim], [2.0, 3.0, np.pi][:dim]
    basis = GaussianRBFGrid(Box(lower, upper, periodic=periodic), shape, cutoff=3.0)
    rng = np.random.default_rng(0)
    v = rng.random(basis.size) * (rng.random(basis.size) < 0.6)  # zeros: undefined points
    v[: basis.size // 3] = 0.0
    w = rng.normal(size=(2, basis.size)) * v
    lo, hi = np.array(lower), np.array(upper)
    x = lo + rng.random((400, dim)) * (hi - lo)
    x[:5, 0] = lo[0]  # on the faces and the first centres
    x[5:10, 1] = hi[1]
    fast = DensityFeedback(basis, v, w, form=form, evaluation="stencil")
    ref = DensityFeedback(basis, v, w, form=form, evaluation="sparse")
    np.testing.assert_allclose(fast(x), ref(x), rtol=1e-12, atol=1e-14)
    assert fast.n_undefined == ref.n_undefined
    if form == "ratio":
        assert ref.n_undefined > 0  # the test covers points where the law is undefined


def test_feedback_evaluation_is_checked(example1):
    basis = example1["scenario"].basis
    with pytest.raises(InputError, match="evaluation"):
        DensityFeedback(basis, np.ones(basis.size), np.ones((2, basis.size)), evaluation="fast")


@pytest.mark.parametrize("form", ["ratio", "coefficient"])
def test_stencil_feedback_off_the_grid_and_on_all_defined_points(form):
    """Points beyond the faces (RK stages step out by a little; far points see no centre)
    and a batch where the law is defined everywhere (no masked copies) agree with the
    sparse evaluation; far points are undefined on both."""
    from pfnav.learning.basis import GaussianRBFGrid
    from pfnav.world.sets import Box

    basis = GaussianRBFGrid(Box([-2.0, -1.0, -np.pi], [2.0, 3.0, np.pi], periodic=(2,)), (6, 5, 8))
    rng = np.random.default_rng(1)
    v = 0.1 + rng.random(basis.size)  # positive everywhere: the ratio is defined wherever Psi > 0
    w = rng.normal(size=(2, basis.size)) * v
    d = basis.spacing
    near = np.array([[-2.0 - 0.4 * d[0], 0.0, 0.3], [2.0 + 1.3 * d[0], 3.0 + 0.2 * d[1], -3.0]])
    far = np.array([[-2.0 - 10 * d[0], 0.0, 0.0], [0.0, 3.0 + 10 * d[1], 1.0]])
    inside = np.array([-1.5, -0.5, -np.pi]) + rng.random((50, 3)) * np.array([3.0, 3.0, 2 * np.pi])
    for x in (inside, near, far, np.vstack([inside, near, far])):
        fast = DensityFeedback(basis, v, w, form=form, evaluation="stencil")
        ref = DensityFeedback(basis, v, w, form=form, evaluation="sparse")
        np.testing.assert_allclose(fast(x), ref(x), rtol=1e-12, atol=1e-14)
        assert fast.n_undefined == ref.n_undefined
    if form == "ratio":
        fast = DensityFeedback(basis, v, w, evaluation="stencil")
        assert np.all(fast(far) == 0.0) and fast.n_undefined == 2
        fast(np.vstack([inside, near]))
        assert fast.n_undefined == 2  # defined everywhere near the grid


def test_stencil_keeps_every_centre_within_the_cutoff_and_drops_only_unreachable_ones():
    """The stencil leaves out the box corners that no point can bring within the cutoff:
    81 of 125 offsets on the Dubins basis, 21 of 25 in 2-D. Points half a spacing off a
    centre on every axis (where the dropped corners come closest) and random points agree
    with a brute-force sum over every centre."""
    from pfnav.control.feedback import StencilWeights
    from pfnav.learning.basis import GaussianRBFGrid
    from pfnav.world.sets import Box

    dubins = GaussianRBFGrid(Box([-3, -3, -np.pi], [9, 9, np.pi], periodic=(2,)), (18, 18, 8))
    assert StencilWeights(dubins).columns[0].size == 81
    plane = GaussianRBFGrid(Box([-3, -3], [3, 3]), (25, 25))
    assert StencilWeights(plane).columns[0].size == 21
    basis = GaussianRBFGrid(Box([-2.0, -1.0, -np.pi], [2.0, 3.0, np.pi], periodic=(2,)), (9, 7, 8))
    rng = np.random.default_rng(2)
    mid = np.stack(np.meshgrid(*[a[1:4] for a in basis.axes], indexing="ij"), -1).reshape(-1, 3)
    x = np.vstack([mid + 0.5 * basis.spacing, mid - 0.5 * basis.spacing * [1, -1, 1]])
    x = np.vstack([x, basis.domain.sample(200, rng)])
    index, weight = StencilWeights(basis)(x)
    v = rng.random(basis.size)
    centres = basis.centres
    d = x[:, None, :] - centres[None, :, :]
    d[..., 2] = np.mod(d[..., 2] + np.pi, 2 * np.pi) - np.pi  # periodic heading
    r2 = ((d / basis.sigma) ** 2).sum(-1)
    brute = (np.where(r2 <= basis.cutoff**2, np.exp(-0.5 * r2), 0.0) * v).sum(1)
    np.testing.assert_allclose((weight * v[index]).sum(1), brute, rtol=1e-12)
