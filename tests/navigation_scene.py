"""The small navigation scene shared by the program, control and planning tests
(program/test_program, test_conic, test_mdp, test_speed_bound, control/test_value_feedback,
planning/test_planning_core, test_update): the box [-3, 3]^2, a target disc at (2, 0), one
hill at (0, 0.5) that is zero on the target, a start disc at (-2, 0) and one disc obstacle
below the hill.

Test modules import it as a module of the ``tests`` package (``from tests.navigation_scene
import ...``): every test folder is a package, so pytest puts the repository's root on
``sys.path``.
"""

import numpy as np

from pfnav.learning.backends import make_estimator
from pfnav.learning.basis import GaussianRBFGrid
from pfnav.program.problem import build_problem
from pfnav.world.dynamics import SingleIntegrator, generate_snapshots
from pfnav.world.sets import Box, Disc, initial_density
from pfnav.world.terrain import GaussianHills, ZeroOnTarget

DOMAIN = Box([-3, -3], [3, 3])
TARGET = Disc((2.0, 0.0), 0.8)
START = Disc((-2.0, 0.0), 0.8)
OBSTACLE = Disc((0.0, -1.5), 0.6)


def hill_map() -> ZeroOnTarget:
    """b(x): one Gaussian hill of height 1 at (0, 0.5), zero on the target (margin 0.5)."""
    return ZeroOnTarget(GaussianHills(((0.0, 0.5),), (1.0,), (0.8,), (-3, 3, -3, 3)), TARGET, 0.5)


def scene_arguments(**overrides) -> dict:
    """Keyword arguments of :func:`pfnav.program.problem.build_problem` for the scene (no gamma,
    obstacle margin 0.3), updated by ``overrides`` (e.g. ``control_bound``)."""
    args = dict(
        initial=initial_density([START]),
        target=TARGET,
        obstacles=[OBSTACLE],
        traversability=hill_map(),
        gamma=None,
        obstacle_margin=0.3,
    )
    args.update(overrides)
    return args


def scene_problem(method, shape=(9, 9), n_samples=6000, seed=1, **overrides):
    """``(basis, problem)``: the scene's program on a ``shape`` RBF grid, the ``method``
    backend fitted to ``n_samples`` single-integrator snapshots (dt 0.01, ``seed``),
    :func:`scene_arguments` updated by ``overrides``."""
    basis = GaussianRBFGrid(DOMAIN, shape)
    data = generate_snapshots(SingleIntegrator(), DOMAIN, n_samples, 0.01, seed=seed)
    model = make_estimator(method, basis).fit(data).fetch_model()
    return basis, build_problem(basis, model, **scene_arguments(**overrides))


def dense_grid(n=150, lo=-3.0, hi=3.0) -> np.ndarray:
    """An ``n x n`` grid of points over ``[lo, hi]^2``, shape ``(n * n, 2)``."""
    g = np.linspace(lo, hi, n)
    return np.stack(np.meshgrid(g, g, indexing="ij"), axis=-1).reshape(-1, 2)
