import numpy as np
import pytest

from pfnav.errors import InputError
from pfnav.world.sets import Box, Disc
from pfnav.world.terrain import GaussianHills, GridTraversability, ZeroOnTarget, sample_on_grid


def test_disc_contains_and_samples_uniformly(rng):
    d = Disc((1.0, -2.0), 0.5)
    x = d.sample(20000, rng)
    assert np.all(d.contains(x))
    # uniform in area: the fraction within half the radius is 1/4
    frac = np.mean(np.linalg.norm(x - d.centre, axis=1) <= 0.25)
    assert abs(frac - 0.25) < 0.015


def test_box_wraps_periodic_coordinate():
    box = Box([-1, -1, -np.pi], [1, 1, np.pi], periodic=(2,))
    x = box.wrap(np.array([[0.0, 0.0, 3 * np.pi + 0.1], [0.0, 0.0, -np.pi - 0.1]]))
    assert np.allclose(x[:, 2], [-np.pi + 0.1, np.pi - 0.1])
    assert np.all(box.contains(x))


def test_start_outside_domain_is_named():
    box = Box([-3, -3], [3, 3])
    with pytest.raises(InputError, match=r"start \[3.5, 0.0\] lies outside the domain"):
        box.check_inside([3.5, 0.0], "start")


@pytest.mark.parametrize("bad", [np.nan, np.inf, -0.5])
def test_bad_traversability_values_are_rejected(bad):
    values = np.ones((4, 5))
    values[2, 3] = bad
    with pytest.raises(InputError, match=r"index \(2, 3\)"):
        GridTraversability(values, (0, 1, 0, 1))


def test_grid_axis0_is_x1():
    values = np.zeros((3, 5))
    values[2, :] = 1.0  # last row of axis 0 = largest x1
    b = GridTraversability(values, (0.0, 2.0, 0.0, 4.0))
    assert b(np.array([[2.0, 1.0]]))[0] == pytest.approx(1.0)
    assert b(np.array([[0.0, 4.0]]))[0] == pytest.approx(0.0)
    assert b(np.array([[1.5, 2.0]]))[0] == pytest.approx(0.5)  # bilinear


def test_gaussian_hills_normalised_and_zero_on_target():
    terrain = GaussianHills(((0.0, 0.0),), (1.0,), (0.7,), (-3, 3, -3, 3))
    target = Disc((2.0, 2.0), 0.5)
    b = ZeroOnTarget(terrain, target, blend=0.5)
    grid = sample_on_grid(terrain, (-3, 3, -3, 3), (101, 101))
    assert grid.min() == pytest.approx(0.0, abs=1e-9) and grid.max() == pytest.approx(1.0)
    inside = target.sample(500, np.random.default_rng(0))
    assert np.all(b(inside) == 0.0)
    far = np.array([[0.0, 0.0]])
    assert b(far)[0] == pytest.approx(terrain(far)[0])
