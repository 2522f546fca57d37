"""pfnav: data-driven convex off-road navigation with Perron-Frobenius transfer operators.

A reproduction and extension of Moyalan, Chen, Vaidya, "Data-Driven Convex Approach to
Off-road Navigation via Linear Transfer Operators".

Array layout, used everywhere in the package: **samples are rows**. A batch of states is
``(N, n)``, controls ``(N, m)``, the basis matrix ``Psi`` is ``(N, P)`` (one row per point,
one column per basis function), trajectories ``(N, K, n)``. Grids of map values are
``(n1, n2)`` with axis 0 along ``x1`` (``numpy.meshgrid(..., indexing="ij")``).

Planning in one call: ``pfnav.plan(b, extent, start, goal, goal_radius=...)``, or
``pfnav.Planner(vehicle=...)`` to reuse one learned model for many plans (:mod:`pfnav.planning`).

Subpackages, one per concept (data flows down the list)::

    world        sets, terrain b(x), control-affine vehicles and their snapshots
    maps         map files (CSV/NPY/NPZ, GeoTIFF, ROS) -> grids, elevation features
    learning     basis, transitions, operators (EDMD, A-NSDMD, NSDMD), the chain
    program      the convex program, its conic and policy-iteration solves, soundness
    control      feedback laws, closed-loop simulation, pure pursuit
    baselines    grid planners and fast marching, OMPL, the authors' variant, metrics
    planning     the planning core: Planner, plan, model files, updates
    workflow     config-driven scenarios and the Snakemake stages
    experiments  one module per experiment: composition, tables, figures

``pfnav.cli`` is the ``pfnav`` command (its options ``cli_options``, the plan command's run
and outputs ``cli_plan``, the fit command ``cli_model``); ``pfnav.errors`` the exceptions.
"""

import importlib

__version__ = "0.1.0"

#: public name -> the module defining it, imported at first access (PEP 562): ``import
#: pfnav.io`` and every workflow job (each reparses the Snakefile in its own process) pay
#: only for the modules they use, not for cvxpy and scipy.stats (2-3 s a process)
_LAZY = {
    "ClosedLoopResult": "pfnav.control.simulate",
    "Box": "pfnav.world.sets",
    "DensityFeedback": "pfnav.control.feedback",
    "Disc": "pfnav.world.sets",
    "DubinsCar": "pfnav.world.dynamics",
    "GaussianRBFGrid": "pfnav.learning.basis",
    "InfeasibleProblemError": "pfnav.errors",
    "InputError": "pfnav.errors",
    "LinearSystem": "pfnav.world.dynamics",
    "NavigationProblem": "pfnav.program.problem",
    "NavigationSolution": "pfnav.program.problem",
    "PlanSettings": "pfnav.planning",
    "Planner": "pfnav.planning",
    "TerrainPlan": "pfnav.planning",
    "SingleIntegrator": "pfnav.world.dynamics",
    "TransferOperatorEstimator": "pfnav.learning.operators",
    "TransferOperators": "pfnav.learning.operators",
    "build_problem": "pfnav.program.problem",
    "generate_snapshots": "pfnav.world.dynamics",
    "plan": "pfnav.planning",
    "simulate": "pfnav.control.simulate",
    "solve": "pfnav.program.solve",
}

__all__ = list(_LAZY)


def __getattr__(name: str):
    try:
        module = _LAZY[name]
    except KeyError:
        raise AttributeError(f"module 'pfnav' has no attribute {name!r}") from None
    value = getattr(importlib.import_module(module), name)
    globals()[name] = value
    return value


def __dir__():
    return sorted({*globals(), *_LAZY})
