"""pfnav: data-driven convex off-road navigation with Perron-Frobenius transfer operators.

A reproduction and extension of Moyalan, Chen, Vaidya, "Data-Driven Convex Approach to
Off-road Navigation via Linear Transfer Operators".

Array layout, used everywhere in the package: **samples are rows**. A batch of states is
``(N, n)``, controls ``(N, m)``, the basis matrix ``Psi`` is ``(N, P)`` (one row per point,
one column per basis function), trajectories ``(N, K, n)``. Grids of map values are
``(n1, n2)`` with axis 0 along ``x1`` (``numpy.meshgrid(..., indexing="ij")``).

The pipeline, one module per concept::

    sets, terrain      domain, discs, traversability maps b(x)
    dynamics           control-affine vehicles and their snapshot data
    basis              Gaussian RBFs on a grid, sparse evaluation
    operators          EDMD / A-NSDMD estimators -> P-F matrices and generators
    program            the convex program (cvxpy + Clarabel) -> NavigationSolution
    conic, mdp         its solve paths: the conic form for Clarabel; the chain's program
                       as a Markov decision problem, by policy iteration
    feedback           u = k(x) read off the solved density
    simulate           vectorised closed loop with per-trajectory metrics
    scenario, pipeline config-driven experiments, stage by stage
"""

from pfnav.basis import GaussianRBFGrid
from pfnav.dynamics import DubinsCar, LinearSystem, SingleIntegrator, generate_snapshots
from pfnav.errors import InfeasibleProblemError, InputError
from pfnav.feedback import DensityFeedback
from pfnav.operators import TransferOperatorEstimator, TransferOperators
from pfnav.program import NavigationProblem, NavigationSolution, build_problem, solve
from pfnav.sets import Box, Disc
from pfnav.simulate import ClosedLoopResult, simulate

__version__ = "0.1.0"

__all__ = [
    "Box",
    "ClosedLoopResult",
    "DensityFeedback",
    "Disc",
    "DubinsCar",
    "GaussianRBFGrid",
    "InfeasibleProblemError",
    "InputError",
    "LinearSystem",
    "NavigationProblem",
    "NavigationSolution",
    "SingleIntegrator",
    "TransferOperatorEstimator",
    "TransferOperators",
    "build_problem",
    "generate_snapshots",
    "simulate",
    "solve",
]
