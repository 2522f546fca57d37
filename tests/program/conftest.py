"""Fixtures of the program tests."""

import pytest

from pfnav.world.dynamics import SingleIntegrator, generate_snapshots
from tests.navigation_scene import DOMAIN


@pytest.fixture(scope="module")
def scene_data():
    """4000 single-integrator snapshots over the scene's box (dt 0.01, seed 3): the data of
    test_conic's and test_mdp's models."""
    return generate_snapshots(SingleIntegrator(), DOMAIN, 4000, 0.01, seed=3)
