"""Planning to a goal on a traversability grid: :func:`plan_to_goal` (the paper's formulation).

:func:`plan_to_goal` (pfnav's program)
    Sink (centres more than ``sink_margin_spacings`` spacings inside the goal disc dropped),
    obstacles as ``v_k = 0`` (discs and/or a cell mask, inflated by one spacing), control
    bounds ``|w_jk| <= L v_k``, perspective cost with ``c_k = int psi_k``, the traversability
    budget ``d2 v <= gamma``, no outflow through the domain's faces, ratio feedback
    ``u = Psi^T w / Psi^T v``. ``h0`` is uniform on a disc of ``start_radius`` (default one
    RBF spacing) around the start, fitted with non-negative coefficients; the closed loop
    runs from the start point itself.

Planning frame. :func:`plan_to_goal` works in any length unit: it maps the extent to a
frame whose longer side is ``frame_size`` (7, as the authors' hill_and_pit domain) and
the speed bound to 1, where the pipeline's ``dt = 0.01`` and sampling density are tuned,
and maps the result back: positions in the file's units, times in seconds for a vehicle
with ``|u_j| <= speed`` (file units per second), ``gamma`` and ``∫ b dt`` in b x seconds.
Because the single integrator is scale-free this changes nothing but the conditioning.

Every path is scored by one metric: ``∫ b ds`` of the bilinear map along the path
(:func:`pfnav.path_metrics.line_integral`), its length, and its time.

Vehicles (:data:`VEHICLES`, ``settings.vehicle``). ``"point"``: the single integrator,
``|u_j| <= speed`` per axis. ``"dubins"``: the car of the paper's Example 2 with what that
example needed: the heading a periodic coordinate (``n_headings`` RBF centres, 45 degrees
apart by default, the chain's 8 move directions), the upwind chain, the sink inside the
goal disc; ``|u1| <= speed``, ``|u2| <= yaw_rate``; forward only unless ``reverse``
(implemented as the curvature cone with a negligible radius, :data:`FORWARD_ONLY_RADIUS`);
``turning_radius`` R adds ``|u2 / u1| <= 1 / R``. A start heading restricts h0 to the
nearest heading centre(s); without one h0 is uniform on the circle and the closed loop
runs from every heading centre (the plan's path is the fastest successful run, the record
counts them). The record reports ``max |u2 / u1|`` along the path.

Operator backends (``settings.operators``, any name of :data:`pfnav.backends.BACKENDS`,
chosen by :func:`operator_backend`): ``"ansdmd"``, ``"edmd"``, ``"nsdmd"`` (Galerkin
generators) or ``"upwind"`` (the upwind Markov chain, :mod:`pfnav.markov`; the car's only
one), all through the one program of :mod:`pfnav.program` (:class:`PlanBackend`).

Resolution (``settings.n_rbf``). ``"auto"`` (the default) picks the centres along the
longer side with :func:`choose_resolution`: at least :data:`BASE_N_RBF` (fewer on a map
with fewer cells), enough for a sink inside a given goal disc and for centres across the
narrowest passage between start and goal, at most what :data:`COST_MODELS` predicts to fit
in ``settings.budget`` seconds; the progress line says which bound decided. An integer is
used as given.

Maps of any size. The program sees the map only at its quadrature nodes
(``map_quadrature``: the bilinear sample, or the mean of the map's cells in each
quadrature cell, :func:`pfnav.terrain.cell_averages`); obstacle cells are found on the
discs' bounding boxes; reachability is one connected-component labelling.

Baselines (``settings.baseline``, :data:`BASELINES`). Beside the plan a reference path:
``"fast_marching"`` (the default: the continuous optimum of ``∫ b ds`` on the map pooled
to ``baseline_cells`` a side, about 1 CPU s at 4000 x 4000), ``"grid_optimum"`` (the
exact optimum over 8-connected paths of the full grid, scikit-image, 17-27 CPU s at
4000 x 4000) or ``"none"``; on maps of at least ``baseline_process_cells`` cells it runs
in its own process beside the learning (:class:`BaselineSearch`). Every stage is measured (:class:`pfnav.profiling.StageProfile`:
wall and CPU seconds, peak memory) and logged on one progress line; ``plan.stages`` holds
them.

Settings. Each field of :class:`PlanSettings` carries its help text (and, for those the
command line exposes, its ``--flag``) in ``dataclasses.field(metadata=...)``:
:mod:`pfnav.cli` builds its options from them, so a default and its help are written once.
"""

from __future__ import annotations

import dataclasses
import math
import multiprocessing
import sys
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np

from pfnav import backends
from pfnav.basis import GaussianRBFGrid
from pfnav.dynamics import SingleIntegrator, generate_snapshots
from pfnav.errors import InfeasibleProblemError, InputError
from pfnav.feedback import DensityFeedback
from pfnav.path_metrics import line_integral, path_length
from pfnav.planners import (
    POOLED_MAX_SIDE,
    PlannedPath,
    bottleneck_clearance,
    check_reachable,
    fast_marching_shape,
    grid_optimum,
    pooled_fast_marching,
)
from pfnav.profiling import StageProfile, StageRecord, stage
from pfnav.program import (
    NavigationProblem,
    NavigationSolution,
    build_problem,
    initial_coefficients,
    initial_density,
    minimum_gamma,
    solve,
)
from pfnav.sets import Box, Disc
from pfnav.simulate import simulate
from pfnav.terrain import (
    GridTraversability,
    ZeroOnTarget,
    cell_averages,
    check_traversability_values,
)
from pfnav.terrain_io import MaskObstacle, check_extent, obstacle_cells


def log_stderr(message: str) -> None:
    """The default progress sink: one ``[pfnav] ...`` line on stderr."""
    print(f"[pfnav] {message}", file=sys.stderr, flush=True)


def setting(default, help: str, flag: str | None = None, **cli):
    """A settings field whose ``metadata`` holds its help text and command-line option.

    ``cli`` may give ``metavar``, ``type`` (argparse's, for a ``None`` default),
    ``choices``, ``parse`` (a converter applied after argparse that raises
    :class:`InputError`) and ``default_text`` (how the help states a ``None`` default).
    """
    return field(default=default, metadata={"help": help, "flag": flag, **cli})


def parse_gamma(text):
    """``"auto"`` or a positive number (the ``--gamma`` option)."""
    if text == "auto":
        return "auto"
    try:
        value = float(text)
    except (TypeError, ValueError):
        raise InputError(f"--gamma {text!r}; expected a positive number or 'auto'") from None
    if not (np.isfinite(value) and value > 0):
        raise InputError(f"--gamma {text!r}; expected a positive number or 'auto'")
    return value


def parse_rbf(text):
    """``"auto"`` or an integer >= 4 (the ``--rbf`` option)."""
    if text == "auto":
        return "auto"
    try:
        value = int(str(text))
    except (TypeError, ValueError):
        raise InputError(f"--rbf {text!r}; expected an integer >= 4 or 'auto'") from None
    if value < 4:
        raise InputError(f"--rbf {text!r}; expected an integer >= 4 or 'auto'")
    return value


def parse_budget(text):
    """A positive number of seconds (the ``--budget`` option)."""
    try:
        value = float(text)
    except (TypeError, ValueError):
        raise InputError(f"--budget {text!r}; expected a positive number of seconds") from None
    if not (np.isfinite(value) and value > 0):
        raise InputError(f"--budget {text!r}; expected a positive number of seconds")
    return value


def parse_baseline_cells(text):
    """An integer >= 2 (the ``--baseline-cells`` option)."""
    try:
        value = int(str(text))
    except (TypeError, ValueError):
        raise InputError(
            f"--baseline-cells {text!r}; expected an integer >= 2 (cells a side)"
        ) from None
    if value < 2:
        raise InputError(f"--baseline-cells {text!r}; expected an integer >= 2 (cells a side)")
    return value


# -- baselines --------------------------------------------------------------------------------
class PlanBaseline:
    """A reference planner that ``pfnav plan`` runs beside its plan (:data:`BASELINES`).

    ``name`` is its ``--baseline`` value, ``label`` its name in messages and plots;
    ``costly``: worth a process of its own beside the learning on a large map.
    :meth:`check` refuses a task it cannot do (:class:`InputError`) before any learning;
    :meth:`search` returns its :class:`pfnav.planners.PlannedPath` (or None: no path).
    """

    name = ""
    label = ""
    costly = True

    def __init__(self, settings):
        self.s = settings

    def check(self, shape, extent, goal_radius: float) -> None:
        """Nothing to check by default."""

    def search(self, values, extent, start, goal, goal_radius, blocked) -> PlannedPath | None:
        raise NotImplementedError


class GridOptimumBaseline(PlanBaseline):
    """The exact minimum of ``∫ b ds`` over 8-connected paths of the map's cells
    (:func:`pfnav.planners.grid_optimum`, scikit-image ``MCP_Geometric``): about 17-27 CPU s
    and 1.3 GB at 4000 x 4000."""

    name = "grid_optimum"
    label = "grid optimum"

    def search(self, values, extent, start, goal, goal_radius, blocked) -> PlannedPath:
        return grid_optimum(values, extent, start, goal, goal_radius, blocked=blocked)


class FastMarchingBaseline(PlanBaseline):
    """The continuous optimum of ``∫ b ds`` by fast marching on the map pooled to at most
    ``settings.baseline_cells`` cells a side (:func:`pfnav.planners.pooled_fast_marching`):
    about 1 CPU s at 4000 x 4000 (1000 cells a side), and a lower cost than the grid
    optimum's, which the 8 grid directions lengthen."""

    name = "fast_marching"
    label = "fast marching"

    def check(self, shape, extent, goal_radius: float) -> None:
        """Fast marching needs the goal disc resolved (:func:`fast_marching_shape`)."""
        fast_marching_shape(shape, extent, goal_radius, int(self.s.baseline_cells))

    def search(self, values, extent, start, goal, goal_radius, blocked) -> PlannedPath:
        return pooled_fast_marching(
            values,
            extent,
            start,
            goal,
            goal_radius,
            blocked=blocked,
            max_side=int(self.s.baseline_cells),
        )


class NoBaseline(PlanBaseline):
    """No reference path (``--baseline none``): the plan alone."""

    name = "none"
    label = "none"
    costly = False

    def search(self, values, extent, start, goal, goal_radius, blocked) -> None:
        return None


#: ``--baseline`` name -> the reference planner ``pfnav plan`` runs beside its plan
BASELINES = {b.name: b for b in (FastMarchingBaseline, GridOptimumBaseline, NoBaseline)}


def parse_baseline(text):
    """A name of :data:`BASELINES` (the ``--baseline`` option)."""
    if text not in BASELINES:
        raise InputError(f"--baseline {text!r}; expected one of {sorted(BASELINES)}")
    return text


# -- settings ---------------------------------------------------------------------------------
@dataclass(frozen=True)
class PlanSettings:
    """Settings of :func:`plan_to_goal` (every one is a config key / CLI option).

    Lengths marked *file units* are in the terrain's units; the rest are in basis spacings
    or in the planning frame (module docstring).
    """

    n_rbf: int | str = setting(
        "auto",
        "RBF centres along the extent's longer side, the other side in proportion; 'auto' "
        "picks them from the goal radius, the narrowest passage and the map's cells, within "
        "--budget (choose_resolution)",
        "--rbf",
        metavar="N",
        parse=parse_rbf,
    )
    budget: float = setting(
        60.0,
        "--rbf auto: seconds the stages that grow with the resolution (snapshots, operators, "
        "program, solve, closed loop) may take, by the cost model COST_MODELS (measured CPU "
        "seconds on a 2-core machine); the map-sized stages (read, features, baselines, "
        "plot) come on top",
        "--budget",
        metavar="SECONDS",
        parse=parse_budget,
    )
    sigma_factor: float = setting(0.5, "sigma = factor x spacing (paper Sec. V)")
    cutoff: float = setting(4.0, "RBFs truncated beyond this many sigma")
    samples_per_rbf: int = setting(
        40, "snapshot samples per RBF (Sobol, seeded)", "--samples-per-rbf", metavar="Q"
    )
    seed: int = setting(0, "seed of the snapshot samples", "--seed", metavar="S")
    dt: float = setting(0.01, "frame time step of the snapshots and of the closed loop")
    regularization: float = setting(
        1.0e-3, "Tikhonov weight of EDMD (see config comment: essential)"
    )
    drop_tolerance: float = setting(1.0e-3, "generator entries below this fraction are dropped")
    gamma: float | str = setting(
        "auto",
        "budget of the expected accumulated traversability E[∫ b dt] (b x seconds), or "
        "'auto' = gamma factor x the smallest feasible value",
        "--gamma",
        metavar="G",
        parse=parse_gamma,
    )
    gamma_factor: float = setting(1.2, "factor of --gamma auto", "--gamma-factor", metavar="F")
    speed: float = setting(
        1.0,
        "speed bound |u_j| <= V per axis, file units per second",
        "--speed",
        metavar="V",
    )
    goal_radius: float | None = setting(
        None,
        "radius of the goal disc, file units",
        "--goal-radius",
        metavar="R",
        type=float,
        default_text="2.5 RBF spacings",
        group="task",
    )
    start_radius: float | None = setting(
        None,
        "h0 is uniform on a disc of this radius around the start, file units",
        "--start-radius",
        metavar="R",
        type=float,
        default_text="one RBF spacing",
        group="task",
    )
    sink_margin_spacings: float = setting(
        1.0, "sink: centres more than this many spacings inside the goal disc"
    )
    obstacle_margin_spacings: float = setting(1.0, "obstacles inflated by this many spacings")
    boundary_layers: int = setting(2, "layers of centres at each face with no outward flux")
    quadrature_per_spacing: int | None = setting(
        None, "quadrature nodes per spacing (None: fine enough to see every grid cell)"
    )
    q_weight: float = setting(1.0, "weight of the distance-to-sink cost")
    control_weight: float = setting(1.0, "weight of the control cost")
    t_max_factor: float = setting(
        3.0, "closed-loop time limit: factor x (w1 + w2) / speed (frame units)"
    )
    frame_size: float = setting(7.0, "longer side of the planning frame")
    vehicle: str = setting(
        "point",
        "'point' moves in any direction (single integrator, |u_j| <= --speed per axis); "
        "'dubins' is a car (x' = u1 (cos th, sin th), th' = u2; |u1| <= --speed, "
        "|u2| <= --yaw-rate; forward only unless --reverse)",
        "--vehicle",
        choices=("point", "dubins"),
        group="vehicle",
    )
    operators: str | None = setting(
        None,
        "operator backend: 'ansdmd' (the point's default), 'edmd', 'nsdmd' (the paper's "
        "Galerkin generators on the RBFs) or 'upwind' (the project's upwind Markov chain; the "
        "car's default and only one)",
        "--operators",
        choices=("upwind", "ansdmd", "nsdmd", "edmd"),
        type=str,
        default_text="ansdmd for point, upwind for dubins",
    )
    yaw_rate: float = setting(
        1.0, "dubins: yaw-rate bound |u2| <= W, rad/s", "--yaw-rate", metavar="W", group="vehicle"
    )
    turning_radius: float | None = setting(
        None,
        "dubins: smallest turning radius in map units (curvature |u2 / u1| <= 1/R; forward only)",
        "--turning-radius",
        metavar="R",
        type=float,
        default_text="none",
        group="vehicle",
    )
    reverse: bool = setting(
        False,
        "dubins: allow backing up (u1 < 0); not with --turning-radius",
        "--reverse",
        action="store_true",
        group="vehicle",
    )
    n_headings: int = setting(8, "dubins: RBF centres on the heading circle (45 degrees apart)")
    chain_bandwidth: float = setting(0.5, "upwind chain: velocity kernel width / sigma")
    chain_stencil: str = setting("diagonal", "upwind chain: 8-neighbour moves in position")
    obstacle_layers: int = setting(
        2, "upwind chain: layers of centres next to obstacles with no flux towards them"
    )
    loss_budget: float = setting(
        0.05, "upwind chain, forward-only car: fraction of mass allowed into obstacles / out"
    )
    loss_penalty: float = setting(
        300.0, "upwind chain, forward-only car: objective charge per unit of lost mass"
    )
    solver: str = setting("CLARABEL", "cvxpy solver")
    map_quadrature: str = setting(
        "sample",
        "how the program sees the map on its quadrature cells: 'sample' (the bilinear map at "
        "each node) or 'average' (the mean of the map's cells in each quadrature cell)",
    )
    baseline: str = setting(
        "fast_marching",
        "the reference path beside the plan (summary.json 'baseline'): 'fast_marching' (the "
        "continuous optimum of ∫ b ds on the map pooled to --baseline-cells a side, about 1 s "
        "at 4000 x 4000), 'grid_optimum' (the exact optimum over 8-connected paths of the "
        "map's cells, about 20 s at 4000 x 4000) or 'none'",
        "--baseline",
        metavar="NAME",
        parse=parse_baseline,
    )
    baseline_cells: int = setting(
        POOLED_MAX_SIDE,
        "--baseline fast_marching: most cells a side of the grid it runs on (the map's cell "
        "means; finer where a narrow gap or a small goal disc needs it)",
        "--baseline-cells",
        metavar="N",
        parse=parse_baseline_cells,
    )
    baseline_process_cells: int = setting(
        1_000_000,
        "the baseline search runs in a separate process, beside the learning (the second "
        "core), on maps of at least this many cells (0: always, -1: never)",
    )

    @classmethod
    def from_config(cls, spec: dict | None) -> PlanSettings:
        spec = dict(spec or {})
        names = {f.name for f in dataclasses.fields(cls)}
        unknown = sorted(set(spec) - names)
        if unknown:
            raise InputError(
                f"unknown plan settings {unknown}; expected keys among {sorted(names)}"
            )
        return cls(**spec)

    def check(self) -> None:
        if self.n_rbf != "auto":
            parse_rbf(self.n_rbf)
        parse_budget(self.budget)
        if self.map_quadrature not in MAP_QUADRATURES:
            raise InputError(
                f"map quadrature {self.map_quadrature!r}; expected one of {MAP_QUADRATURES}"
            )
        if not (np.isfinite(self.speed) and self.speed > 0):
            raise InputError(f"speed {self.speed!r}; expected a positive number")
        if isinstance(self.gamma, str):
            if self.gamma != "auto":
                raise InputError(f"gamma {self.gamma!r}; expected a positive number or 'auto'")
        elif not (np.isfinite(self.gamma) and self.gamma > 0):
            raise InputError(f"gamma {self.gamma!r}; expected a positive number or 'auto'")
        if not self.gamma_factor >= 1:
            raise InputError(f"gamma factor {self.gamma_factor!r}; expected a number >= 1")
        for name in ("goal_radius", "start_radius"):
            val = getattr(self, name)
            if val is not None and not (np.isfinite(val) and val > 0):
                raise InputError(f"{name.replace('_', ' ')} {val!r}; expected a positive number")
        if int(self.samples_per_rbf) < 1:
            raise InputError(f"samples per RBF {self.samples_per_rbf!r}; expected an integer >= 1")
        parse_baseline(self.baseline)
        parse_baseline_cells(self.baseline_cells)


#: how the program sees the map (``PlanSettings.map_quadrature``)
MAP_QUADRATURES = ("sample", "average")


# -- results ----------------------------------------------------------------------------------
@dataclass(frozen=True)
class PlanningFrame:
    """``y = scale (x - centre)``; time ``t = tau / (scale * speed)``; ``u = speed * u_frame``."""

    centre: np.ndarray
    scale: float
    speed: float

    @property
    def time_factor(self) -> float:
        return 1.0 / (self.scale * self.speed)

    def to_frame(self, x) -> np.ndarray:
        return (np.asarray(x, dtype=float) - self.centre) * self.scale

    def from_frame(self, y) -> np.ndarray:
        return self.centre + np.asarray(y, dtype=float) / self.scale

    def extent(self, extent) -> tuple[float, float, float, float]:
        lo = self.to_frame([extent[0], extent[2]])
        hi = self.to_frame([extent[1], extent[3]])
        return (float(lo[0]), float(hi[0]), float(lo[1]), float(hi[1]))


@dataclass(frozen=True)
class TerrainPlan:
    """One planned and simulated path (file units; times in seconds).

    Attributes
    ----------
    planner : str                  ``"pfnav"`` (paper) or ``"authors"`` (their code)
    t : ndarray (K,)               sample times of the closed loop
    path : ndarray (K, 2)          positions
    controls : ndarray (K, 2)      velocity at each sample (file units per second)
    reached, collided, left_domain : bool
    time, length, traversability : float
        travel time, arc length and ``∫ b ds`` of the path
    traversability_dt : float      ``∫ b dt`` along the path (b x seconds)
    predicted_traversability : float or None  ``d2 v`` (b x seconds; pfnav only)
    gamma, min_gamma : float or None  budget used and smallest feasible (b x seconds)
    solver_status : str
    goal_radius, start_radius : float
    basis_shape : tuple of int
    n_samples : int
    seconds : dict                 wall-clock seconds per stage and ``total``
    solution : NavigationSolution  in frame coordinates
    basis : GaussianRBFGrid        in frame coordinates
    frame : PlanningFrame
    feedback_form : str            ``"ratio"`` or ``"coefficient"``
    vehicle : str                  ``"point"`` or ``"dubins"``
    operators : str                the operator backend (``"ansdmd"``, ``"upwind"``, ...)
    headings : ndarray (K,) or None  the car's heading (rad, CCW from +x1); None for a point
    max_curvature, curvature_bound : float or None
        ``max |u2 / u1|`` along the path and ``1 / turning radius`` (1 / file units; car only)
    runs_reached, n_runs : int     closed loops that reached, of those run (one per start
                                   heading when the heading is free)
    stages : dict                  per stage: seconds, cpu_seconds, peak_mb, peak_rss_mb
                                   (:class:`pfnav.profiling.StageProfile`)
    resolution : str               how the number of RBFs was chosen (``--rbf auto``)

    ``controls`` are ``(u1, u2)``: velocities per axis for the point, forward speed (file
    units per second) and yaw rate (rad/s) for the car.
    """

    planner: str
    t: np.ndarray
    path: np.ndarray
    controls: np.ndarray
    reached: bool
    collided: bool
    left_domain: bool
    time: float
    length: float
    traversability: float
    traversability_dt: float
    predicted_traversability: float | None
    gamma: float | None
    min_gamma: float | None
    solver_status: str
    goal_radius: float
    start_radius: float
    basis_shape: tuple
    n_samples: int
    seconds: dict
    solution: NavigationSolution = field(repr=False)
    basis: GaussianRBFGrid = field(repr=False)
    frame: PlanningFrame = field(repr=False)
    feedback_form: str = "ratio"
    vehicle: str = "point"
    operators: str = "ansdmd"
    headings: np.ndarray | None = None
    max_curvature: float | None = None
    curvature_bound: float | None = None
    runs_reached: int = 1
    n_runs: int = 1
    stages: dict = field(default_factory=dict)
    resolution: str = ""

    @property
    def success(self) -> bool:
        return bool(self.reached and not self.collided)

    def density(self, points) -> np.ndarray:
        """The solved density ``rho = Psi^T v`` at points (file units), shape ``(N,)``."""
        y = self.frame.to_frame(np.atleast_2d(points))
        return np.asarray(self.basis.evaluate(y) @ self.solution.v)

    def record(self) -> dict:
        """The scalar results (JSON-ready)."""
        return {
            "planner": self.planner,
            "reached": self.reached,
            "collided": self.collided,
            "left_domain": self.left_domain,
            "success": self.success,
            "traversability": self.traversability,
            "length": self.length,
            "time": self.time,
            "traversability_dt": self.traversability_dt,
            "predicted_traversability": self.predicted_traversability,
            "gamma": self.gamma,
            "min_gamma": self.min_gamma,
            "solver_status": self.solver_status,
            "solver": self.solution.solver,
            "obstacle_mass": self.solution.obstacle_mass,
            "max_abs_u": float(np.nanmax(np.abs(self.controls))) if self.controls.size else 0.0,
            "feedback": self.feedback_form,
            "vehicle": self.vehicle,
            "operators": self.operators,
            "max_curvature": self.max_curvature,
            "curvature_bound": self.curvature_bound,
            "runs_reached": self.runs_reached,
            "n_runs": self.n_runs,
            "goal_radius": self.goal_radius,
            "start_radius": self.start_radius,
            "basis_shape": list(self.basis_shape),
            "n_rbf": int(np.prod(self.basis_shape)),
            "n_samples": self.n_samples,
            "frame_scale": self.frame.scale,
            "seconds": self.seconds,
            "stages": self.stages,
            "resolution": self.resolution,
        }


# -- input checks -----------------------------------------------------------------------------
def check_point(p, name: str) -> np.ndarray:
    arr = np.asarray(p, dtype=float).ravel()
    if arr.size != 2 or not np.all(np.isfinite(arr)):
        raise InputError(
            f"{name} {np.asarray(p).ravel().tolist()}; expected two finite numbers X Y"
        )
    return arr


def check_inside_extent(p: np.ndarray, name: str, extent) -> None:
    x1min, x1max, x2min, x2max = extent
    if not (x1min <= p[0] <= x1max and x2min <= p[1] <= x2max):
        raise InputError(
            f"{name} ({p[0]:g}, {p[1]:g}) lies outside the terrain's extent "
            f"[{x1min:g}, {x1max:g}] x [{x2min:g}, {x2max:g}]; expected a point inside it"
        )


def check_not_in_obstacles(p: np.ndarray, name: str, obstacles, mask_obstacle) -> None:
    for obs in obstacles:
        if obs.contains(p)[0]:
            raise InputError(
                f"{name} ({p[0]:g}, {p[1]:g}) lies inside the obstacle centred at "
                f"({obs.centre[0]:g}, {obs.centre[1]:g}) with radius {obs.radius:g}; "
                "expected a point outside every obstacle"
            )
    if mask_obstacle is not None and mask_obstacle.contains(p)[0]:
        raise InputError(
            f"{name} ({p[0]:g}, {p[1]:g}) lies in a blocked cell ({mask_obstacle.label}); "
            "expected a free cell"
        )


def basis_shape(extent, n_rbf: int) -> tuple[int, int]:
    """``n_rbf`` centres along the longer side, the other side in proportion (>= 4)."""
    w1, w2 = extent[1] - extent[0], extent[3] - extent[2]
    longer = max(w1, w2)
    return tuple(max(4, int(round(n_rbf * w / longer))) for w in (w1, w2))


# -- resolution (--rbf auto) -------------------------------------------------------------------
#: ``--rbf auto`` never goes below this many centres along the longer side unless the map has
#: fewer cells or the budget allows fewer (the default before ``auto``)
BASE_N_RBF = 25
#: a passage needs ``margin + PASSAGE_SPACINGS`` spacings of clearance: the inflated obstacles
#: leave ``2 * PASSAGE_SPACINGS`` spacings across it, two or three centres
PASSAGE_SPACINGS = 1.0
#: the sink needs ``margin + SINK_SPACINGS`` spacings of goal radius: a disc of one spacing
#: of centres inside the goal (three to five centres)
SINK_SPACINGS = 1.0
#: Cost model of the resolution-dependent stages (snapshots, operators, smallest gamma,
#: solve, closed loop) of one plan: CPU seconds ~ a * P ** k for P basis functions, per
#: (vehicle, operator backend). Fitted by ``benchmarks/bench_plan_map.py --fit`` on
#: 2026-12-16 on this project's 2-core machine (24 GB), shared with other jobs (load 9-11:
#: CPU seconds inflated by the contention), on its 200 x 200 hill map, for P from 100 to
#: 1 600 (the car: 288 to 1 568). Beyond that range the model is an extrapolation: the
#: solve grows faster than P ** 1.5 beyond 10^4 centres (README, "Resolution and scale"),
#: so a large P is under-predicted. edmd and nsdmd use A-NSDMD's constants (not measured).
#: The budget is a target, not a limit: a plan's time also depends on the map, the
#: solver's iterations and the machine's load.
COST_MODELS = {
    ("point", "ansdmd"): (0.03507, 0.888),
    ("point", "edmd"): (0.03507, 0.888),
    ("point", "nsdmd"): (0.03507, 0.888),
    ("point", "upwind"): (0.2157, 0.409),
    ("dubins", "upwind"): (0.1602, 0.564),
}


def predicted_seconds(vehicle: str, operators: str, n_basis: int) -> float:
    """CPU seconds of the resolution-dependent stages by :data:`COST_MODELS`."""
    a, k = COST_MODELS[(vehicle, operators)]
    return float(a * float(n_basis) ** k)


@dataclass(frozen=True)
class ResolutionChoice:
    """What ``--rbf auto`` chose and why.

    Attributes
    ----------
    n_rbf : int            centres along the extent's longer side
    n_basis : int          basis functions (headings included)
    predicted_seconds : float  :func:`predicted_seconds` of ``n_basis``
    reasons : tuple of str     one clause per bound that was considered
    """

    n_rbf: int
    n_basis: int
    predicted_seconds: float
    reasons: tuple

    def describe(self) -> str:
        return "; ".join(self.reasons)


def spacing_of(extent, n_rbf: int) -> float:
    """The larger basis spacing (file units) of ``n_rbf`` centres along the longer side."""
    shape = basis_shape(extent, n_rbf)
    return max((extent[1] - extent[0]) / (shape[0] - 1), (extent[3] - extent[2]) / (shape[1] - 1))


def n_rbf_for_spacing(extent, spacing: float) -> int:
    """The fewest centres along the longer side whose spacing is at most ``spacing``."""
    longer = max(extent[1] - extent[0], extent[3] - extent[2])
    n = max(4, int(math.ceil(longer / spacing)) + 1)
    while spacing_of(extent, n) > spacing * (1 + 1e-12):  # the shorter side is rounded
        n += 1
    return n


def choose_resolution(
    settings: PlanSettings,
    extent,
    map_shape: tuple[int, int],
    start,
    goal,
    blocked,
    operators: str,
    mask_cell_diagonal: float = 0.0,
) -> ResolutionChoice:
    """``--rbf auto``: centres along the longer side from the task and the budget.

    Lower bounds: :data:`BASE_N_RBF` (or the map's cells along its longer side, if fewer:
    a basis finer than the map adds no information); a given goal radius R needs a sink,
    spacing <= R / (sink margin + :data:`SINK_SPACINGS`); obstacles need the widest
    passage from start to goal (:func:`pfnav.planners.bottleneck_clearance`, clearance r)
    to keep centres across it after the inflation, spacing <= r / (obstacle margin +
    :data:`PASSAGE_SPACINGS`). Upper bound: the largest resolution whose
    :func:`predicted_seconds` fit in ``settings.budget``. The goal and passage bounds are
    hard (without them the program has no sink or no way through): a budget below them is
    an :class:`InputError` naming both.
    """
    s = settings
    heads = int(s.n_headings) if s.vehicle == "dubins" else 1

    def basis_size(n):
        return int(np.prod(basis_shape(extent, n))) * heads

    reasons = []
    n_cells = max(map_shape)
    base = min(BASE_N_RBF, max(4, n_cells))
    reasons.append(
        f"base {base}" + (f" (the map has {n_cells} cells a side)" if base < BASE_N_RBF else "")
    )
    hard, hard_why = 4, []
    if s.goal_radius is not None:
        n_goal = n_rbf_for_spacing(
            extent, float(s.goal_radius) / (s.sink_margin_spacings + SINK_SPACINGS)
        )
        hard = max(hard, n_goal)
        hard_why.append(f"goal radius {float(s.goal_radius):g} needs >= {n_goal}")
    r = bottleneck_clearance(
        blocked, extent, start, goal, 0.0 if s.goal_radius is None else float(s.goal_radius)
    )
    if np.isfinite(r):
        r_eff = r - mask_cell_diagonal / 2
        if r_eff > 0:
            n_gap = n_rbf_for_spacing(
                extent, r_eff / (s.obstacle_margin_spacings + PASSAGE_SPACINGS)
            )
            hard = max(hard, n_gap)
            hard_why.append(f"narrowest passage (clearance {r:.3g}) needs >= {n_gap}")
    reasons.extend(hard_why)
    want = max(base, hard)
    n_budget = want  # the largest resolution up to want that fits in the budget
    while (
        n_budget >= 4 and predicted_seconds(s.vehicle, operators, basis_size(n_budget)) > s.budget
    ):
        n_budget -= 1
    if n_budget < want:
        reasons.append(f"budget {s.budget:g} s allows <= {max(n_budget, 0)}")
    if n_budget < hard:
        needs = ", ".join(hard_why) or "the smallest basis (4 centres a side) needs"
        raise InputError(
            f"--budget {s.budget:g} s allows at most {max(n_budget, 0)} RBF centres along the "
            f"longer side, but {needs} ({predicted_seconds(s.vehicle, operators, basis_size(hard)):.3g} "
            "s predicted); expected a larger --budget, a larger --goal-radius or an explicit --rbf"
        )
    n = min(want, n_budget)
    size = basis_size(n)
    pred = predicted_seconds(s.vehicle, operators, size)
    reasons.append(f"predicted {pred:.3g} s of {s.budget:g} s")
    return ResolutionChoice(n, size, pred, tuple(reasons))


# -- the paper's formulation --------------------------------------------------------------------
# -- vehicles ---------------------------------------------------------------------------------
#: a turning radius this small (frame units) makes ``C |u2| <= u1`` just ``u1 >= 0``: the
#: forward-only car without a curvature limit (the program needs ``C > 0``)
FORWARD_ONLY_RADIUS = 1e-6


def wrap_angle(theta) -> np.ndarray:
    """Angles in ``[-pi, pi)``."""
    return (np.asarray(theta, dtype=float) + np.pi) % (2 * np.pi) - np.pi


@dataclass(frozen=True)
class HeadingDisc:
    """A goal disc in position with the heading within ``tolerance`` of ``heading`` (rad).

    ``contains(x, margin)`` shrinks or grows only the disc; the heading window is fixed.
    """

    disc: Disc
    heading: float
    tolerance: float

    def contains(self, x, margin: float = 0.0) -> np.ndarray:
        x = np.atleast_2d(np.asarray(x, dtype=float))
        ok = np.abs(wrap_angle(x[:, 2] - self.heading)) <= self.tolerance
        return self.disc.contains(x, margin) & ok

    def signed_distance(self, x) -> np.ndarray:
        return self.disc.signed_distance(x)


class PointVehicle:
    """The single integrator ``x' = u``, ``|u_j| <= speed`` per axis (today's behaviour)."""

    name = "point"
    # Not yet the suite's winner (the chain, figures/table_suite_quick_statistics.csv): in
    # this planner, with gamma auto = 1.2 x the smallest feasible gamma, the chain's closed
    # loop stalled 0.5 m from the start on tests/test_cli.py's elevation map (measured), so
    # the point keeps A-NSDMD until that is understood (README, "Operator backends")
    default_operators = "ansdmd"

    def __init__(self, settings: PlanSettings, frame: PlanningFrame):
        self.s, self.frame = settings, frame

    def check(self, start_heading, goal_heading) -> None:
        if start_heading is not None or goal_heading is not None:
            raise InputError(
                "a heading was given for --vehicle point; expected X Y only (headings are "
                "for --vehicle dubins)"
            )

    def dynamics(self):
        return SingleIntegrator()

    def domain(self, fext) -> Box:
        return Box(np.array([fext[0], fext[2]]), np.array([fext[1], fext[3]]))

    def shape(self, shape2) -> tuple:
        return tuple(shape2)

    def control_bound(self) -> np.ndarray:
        return np.array([1.0, 1.0])

    def curvature(self) -> float | None:
        return None

    def initial(self, start_frame, start_r_frame, start_heading, basis) -> Callable:
        return initial_density([Disc(start_frame, start_r_frame)])

    def target(self, goal_frame, goal_r_frame, goal_heading, basis):
        return Disc(goal_frame, goal_r_frame)

    def starts(self, start_frame, start_heading) -> np.ndarray:
        return np.asarray(start_frame, dtype=float)[None]

    def control_scale(self) -> np.ndarray:
        """Frame controls -> file units per second (per control)."""
        return np.array([self.frame.speed, self.frame.speed])


class DubinsVehicle(PointVehicle):
    """The Dubins car ``x1' = u1 cos th, x2' = u1 sin th, th' = u2`` (paper Example 2).

    ``|u1| <= speed`` (forward only unless ``reverse``), ``|u2| <= yaw_rate``; with a
    ``turning_radius`` R the curvature ``|u2 / u1| <= 1 / R`` (``C |u2| <= u1``, forward
    only). The heading is a periodic coordinate with ``n_headings`` RBF centres. In the
    planning frame ``u1`` is scaled by ``1 / speed`` and ``u2`` by ``1 / (scale speed)``.
    """

    name = "dubins"
    default_operators = "upwind"

    def check(self, start_heading, goal_heading) -> None:
        s = self.s
        if not (np.isfinite(s.yaw_rate) and s.yaw_rate > 0):
            raise InputError(f"--yaw-rate {s.yaw_rate!r}; expected a positive number (rad/s)")
        if s.turning_radius is not None and not (
            np.isfinite(s.turning_radius) and s.turning_radius > 0
        ):
            raise InputError(
                f"--turning-radius {s.turning_radius!r}; expected a positive number (map units)"
            )
        if s.turning_radius is not None and s.reverse:
            raise InputError(
                "--reverse with --turning-radius; expected one of them (the curvature limit "
                "C |u2| <= u1 is for forward motion only)"
            )
        if int(s.n_headings) < 4:
            raise InputError(f"n_headings {s.n_headings!r}; expected an integer >= 4")
        for name, h in (("start", start_heading), ("goal", goal_heading)):
            if h is not None and not np.isfinite(h):
                raise InputError(f"{name} heading {h!r}; expected a finite angle in degrees")

    def dynamics(self):
        from pfnav.dynamics import DubinsCar

        return DubinsCar()

    def domain(self, fext) -> Box:
        return Box(np.array([fext[0], fext[2], -np.pi]), np.array([fext[1], fext[3], np.pi]), (2,))

    def shape(self, shape2) -> tuple:
        return (*shape2, int(self.s.n_headings))

    def control_bound(self) -> np.ndarray:
        return np.array([1.0, self.s.yaw_rate / (self.frame.scale * self.frame.speed)])

    def curvature(self) -> float | None:
        if self.s.turning_radius is not None:
            return float(self.s.turning_radius) * self.frame.scale
        return None if self.s.reverse else FORWARD_ONLY_RADIUS

    def _heading_window(self, basis) -> float:
        return 0.5 * float(basis.spacing[2]) * (1 + 1e-9)

    def initial(self, start_frame, start_r_frame, start_heading, basis) -> Callable:
        disc = initial_density([Disc(start_frame, start_r_frame)])
        if start_heading is None:
            return disc  # headings uniform on the circle
        th0, half = math.radians(start_heading), self._heading_window(basis)

        def h0(x):
            x = np.atleast_2d(x)
            return disc(x) * (np.abs(wrap_angle(x[:, 2] - th0)) <= half)

        return h0

    def target(self, goal_frame, goal_r_frame, goal_heading, basis):
        disc = Disc(goal_frame, goal_r_frame)
        if goal_heading is None:
            return disc
        return HeadingDisc(disc, math.radians(goal_heading), self._heading_window(basis))

    def starts(self, start_frame, start_heading) -> np.ndarray:
        if start_heading is not None:
            headings = np.array([math.radians(start_heading)])
        else:  # one closed loop per heading centre: the plan is for any heading
            headings = -np.pi + 2 * np.pi * np.arange(int(self.s.n_headings)) / self.s.n_headings
        x = np.tile(np.asarray(start_frame, dtype=float), (headings.size, 1))
        return np.column_stack([x, wrap_angle(headings)])

    def control_scale(self) -> np.ndarray:
        return np.array([self.frame.speed, self.frame.scale * self.frame.speed])


#: --vehicle name -> its class
VEHICLES = {v.name: v for v in (PointVehicle, DubinsVehicle)}


# -- operator backends -------------------------------------------------------------------------
#: estimator option of pfnav.backends -> the PlanSettings field that holds it
ESTIMATOR_SETTINGS = {
    "regularization": "regularization",
    "drop_tolerance": "drop_tolerance",
    "bandwidth": "chain_bandwidth",
    "stencil": "chain_stencil",
}
LABELS = {"ansdmd": "A-NSDMD", "edmd": "EDMD", "nsdmd": "NSDMD", "upwind": "upwind Markov chain"}


class PlanBackend:
    """Any backend of :mod:`pfnav.backends` and the one program of :mod:`pfnav.program`:
    gamma "auto" = ``gamma_factor`` x the smallest feasible gamma (an LP on the same
    program). A Galerkin model's h0 is fitted non-negatively on the few functions around
    the start (:func:`local_nonnegative_fit`); the chain's is h0's cell masses already."""

    def __init__(self, method: str, settings: PlanSettings):
        self.method, self.s = method, settings

    def label(self) -> str:
        return LABELS.get(self.method, self.method)

    def fit(self, basis, data):
        keys = backends.backend(self.method).keys
        options = {
            k: getattr(self.s, ESTIMATOR_SETTINGS[k]) for k in keys if k in ESTIMATOR_SETTINGS
        }
        return backends.make_estimator(self.method, basis, **options).fit(data).fetch_model()

    def solve(self, basis, model, kw: dict, quad: int, gamma_of, say, profile: StageProfile):
        """Solve; ``gamma_of(g_min)`` turns the smallest feasible gamma (frame units, or
        None when unknown) into the budget (or raises). Returns ``(solution, gamma,
        g_min)`` in frame units."""
        s = self.s
        forward_only = kw.get("curvature") is not None
        loss = dict(
            # a forward-only chain cannot meet no-approach rows next to a face it heads at,
            # and loses a little mass however it steers (config dubins_curvature)
            collision_budget=s.loss_budget if forward_only else 0.0,
            leak_budget=s.loss_budget if forward_only else 0.0,
            loss_penalty=s.loss_penalty if forward_only else 0.0,
            boundary_layers=0 if forward_only else int(s.boundary_layers),
        )
        galerkin = model.discretisation == "coefficients"
        # obstacle rows are a setting of the chain; the paper's program has none (measured
        # with them on A-NSDMD: the plan of tests/test_cli.py's walled map stalled at the wall)
        loss["obstacle_layers"] = 0 if forward_only or galerkin else int(s.obstacle_layers)
        kw = {**kw, **loss, "initial_fit": "projection" if galerkin else None}
        with profile.stage("program"):  # assembly and the smallest feasible gamma
            problem = build_problem(basis, model, gamma=None, **kw)
            if galerkin:  # the projection of a small start disc rings: fit it non-negatively
                problem = dataclasses.replace(
                    problem, m=local_nonnegative_fit(problem, basis, kw, quad)
                )
            options = {"tol_feas": 1e-7} if not galerkin else None
            g_min = minimum_gamma(problem, s.solver, options)
        if g_min is None:
            raise InputError(UNREACHABLE)
        gamma = gamma_of(g_min)
        problem = dataclasses.replace(problem, gamma=None if gamma is None else float(gamma))
        with profile.stage("solve"):
            sol = solve(problem, s.solver, solver_options=options)
        if not galerkin:
            say(
                f"chain: predicted collision mass {sol.collision_mass:.2g}, "
                f"leak {sol.leak_mass:.2g}"
            )
        return sol, gamma, g_min


UNREACHABLE = (
    "goal cannot be reached from start by the learned dynamics: the program is infeasible "
    "even without a traversability budget (start or goal too close to an obstacle, or a "
    "passage narrower than the obstacle margin); expected a reachable goal"
)


def operator_backend(settings: PlanSettings, vehicle) -> PlanBackend:
    """The operator path of a plan: ``settings.operators``, or the vehicle's default."""
    name = settings.operators or vehicle.default_operators
    if name not in backends.BACKENDS:
        raise InputError(f"--operators {name!r}; expected one of {sorted(backends.BACKENDS)}")
    if vehicle.name == "dubins" and name != "upwind":
        raise InputError(
            f"--operators {name} for --vehicle dubins; expected upwind (with the paper's "
            "Galerkin generators only 101 of 200 cars reached the target in Example 2)"
        )
    return PlanBackend(name, settings)


# -- planning ------------------------------------------------------------------------------------
def plan_to_goal(
    values,
    extent,
    start,
    goal,
    *,
    obstacles: Sequence[Disc] = (),
    obstacle_mask=None,
    obstacle_mask_label: str = "cell of the obstacle mask",
    start_heading: float | None = None,
    goal_heading: float | None = None,
    settings: PlanSettings | None = None,
    log: Callable[[str], None] | None = log_stderr,
    profile: StageProfile | None = None,
) -> tuple[TerrainPlan, object]:
    """Plan from ``start`` to the goal disc for ``settings.vehicle`` (module docstring).

    Parameters
    ----------
    values : array_like, shape (n1, n2)
        Traversability cells (finite, >= 0), axis 0 along x1.
    extent : (x1_min, x1_max, x2_min, x2_max)
    start, goal : (2,) points in file units
    obstacles : discs in file units
    obstacle_mask : bool array (n1, n2) or None
    obstacle_mask_label : str
        What a masked cell is ("nodata cell", ...), for messages.
    start_heading, goal_heading : float or None
        Dubins car only: degrees counter-clockwise from +x1. None: any heading (the start
        density is uniform on the circle and the closed loop runs from every heading
        centre; the goal accepts any heading).
    settings : PlanSettings
    log : callable or None
        Receives one progress line per stage.
    profile : pfnav.profiling.StageProfile or None
        Collects the seconds and peak memory of every stage (a caller's profile may hold
        earlier stages: reading the map, its features); ``plan.stages`` is its summary.

    Returns
    -------
    plan : TerrainPlan
    baseline_path : pfnav.planners.PlannedPath or None
        The reference path of ``settings.baseline`` (:data:`BASELINES`; None for
        ``"none"``): the fast-marching or the grid optimum of ``∫ b ds`` on the same map.

    Raises
    ------
    InputError
        Bad values, start or goal outside the extent or inside an obstacle, a goal that
        cannot be reached, or a gamma below the smallest feasible one.
    """
    s = settings or PlanSettings()
    s.check()
    if s.vehicle not in VEHICLES:
        raise InputError(f"--vehicle {s.vehicle!r}; expected one of {sorted(VEHICLES)}")
    say = log or (lambda msg: None)
    t_all = time.perf_counter()
    seconds = {}
    values = check_traversability_values(values, "traversability grid")
    if values.ndim != 2 or min(values.shape) < 2:
        raise InputError(
            f"traversability grid has shape {values.shape}; expected (n1, n2) >= 2 x 2"
        )
    extent = check_extent(extent)
    start, goal = check_point(start, "start"), check_point(goal, "goal")
    obstacles = tuple(obstacles)
    mask_obs = None
    if obstacle_mask is not None:
        obstacle_mask = np.asarray(obstacle_mask)
        if obstacle_mask.shape != values.shape or obstacle_mask.dtype != bool:
            raise InputError(
                f"obstacle mask has shape {obstacle_mask.shape} and dtype {obstacle_mask.dtype}; "
                f"expected a boolean array of shape {values.shape}"
            )
        mask_obs = MaskObstacle(obstacle_mask, extent, obstacle_mask_label)
    check_inside_extent(start, "start", extent)
    check_inside_extent(goal, "goal", extent)
    check_not_in_obstacles(start, "start", obstacles, mask_obs)
    check_not_in_obstacles(goal, "goal", obstacles, mask_obs)

    widths = (extent[1] - extent[0], extent[3] - extent[2])
    frame = PlanningFrame(
        np.array([0.5 * (extent[0] + extent[1]), 0.5 * (extent[2] + extent[3])]),
        s.frame_size / max(widths),
        float(s.speed),
    )
    vehicle = VEHICLES[s.vehicle](s, frame)
    vehicle.check(start_heading, goal_heading)
    backend = operator_backend(s, vehicle)
    reference: PlanBaseline = BASELINES[s.baseline](s)
    fext = frame.extent(extent)
    domain = vehicle.domain(fext)
    profile = StageProfile() if profile is None else profile

    def timing(name: str) -> str:
        r = next(r for r in profile.records if r.name == name)
        seconds[name] = r.seconds
        return stage_text(r)

    with profile.stage("obstacles"):
        blocked = obstacle_cells(values.shape, extent, obstacles, obstacle_mask)
    if s.n_rbf == "auto":
        cells = (widths[0] / (values.shape[0] - 1), widths[1] / (values.shape[1] - 1))
        with profile.stage("resolution"):
            choice = choose_resolution(
                s,
                extent,
                values.shape,
                start,
                goal,
                blocked,
                backend.method,
                math.hypot(*cells) if obstacle_mask is not None else 0.0,
            )
        n_rbf, why = choice.n_rbf, f"auto: {choice.describe()}"
    else:
        n_rbf, why = int(s.n_rbf), "given (--rbf)"
    shape = basis_shape(extent, n_rbf)
    basis = GaussianRBFGrid(domain, vehicle.shape(shape), s.sigma_factor, s.cutoff)
    say(f"resolution: {' x '.join(map(str, basis.shape))} RBFs ({why})")
    spacing = float(basis.spacing[:2].max())  # frame units, in position
    goal_r = s.goal_radius if s.goal_radius is not None else 2.5 * spacing / frame.scale
    start_r = s.start_radius if s.start_radius is not None else spacing / frame.scale
    if np.linalg.norm(start - goal) <= goal_r:
        raise InputError(
            f"start ({start[0]:g}, {start[1]:g}) lies inside the goal disc of radius {goal_r:g} "
            f"around ({goal[0]:g}, {goal[1]:g}); expected a start outside it"
        )
    target = vehicle.target(frame.to_frame(goal), goal_r * frame.scale, goal_heading, basis)
    sink_margin = -s.sink_margin_spacings * spacing
    if not np.any(target.contains(basis.centres, margin=sink_margin)):
        raise InputError(
            f"goal radius {goal_r:g} leaves no RBF centre more than "
            f"{s.sink_margin_spacings:g} spacing ({s.sink_margin_spacings * spacing / frame.scale:g}) "
            f"inside the goal disc, so the program has no sink; expected a goal radius of at "
            f"least {(s.sink_margin_spacings + 0.75) * spacing / frame.scale:.3g} or a larger --rbf"
        )

    # reachability on the grid graph: fast, before any learning; the baseline search runs
    # beside the learning on a large map (a separate process)
    reference.check(values.shape, extent, goal_r)
    with profile.stage("reachability"):
        check_reachable(values, extent, start, goal, goal_r, blocked=blocked)
    say(f"reachability: the goal is connected to the start ({timing('reachability')})")

    f_obstacles = [Disc(frame.to_frame(o.centre), o.radius * frame.scale) for o in obstacles]
    if obstacle_mask is not None:
        f_obstacles.append(MaskObstacle(obstacle_mask, fext, obstacle_mask_label))
    base = GridTraversability(values, fext)
    b_frame = ZeroOnTarget(base, target, 0.0)  # b = 0 on XT (the paper's definition)

    cell = min(widths[0] / (values.shape[0] - 1), widths[1] / (values.shape[1] - 1))
    quad = s.quadrature_per_spacing or int(np.clip(math.ceil(spacing / (cell * frame.scale)), 3, 8))
    if s.vehicle != "point":
        quad = min(quad, 3)  # nodes per spacing per coordinate, heading included
    b_program = b_frame
    if s.map_quadrature == "average":
        # the program sees the map's cell means on its quadrature cells (terrain.cell_averages)
        q_axes = basis.quadrature_axes(quad)[0][:2]
        coarse = cell_averages(values, fext, q_axes)
        q_ext = (q_axes[0][0], q_axes[0][-1], q_axes[1][0], q_axes[1][-1])
        b_program = ZeroOnTarget(GridTraversability(coarse, q_ext), target, 0.0)

    big = (
        reference.costly
        and s.baseline_process_cells >= 0
        and values.size >= s.baseline_process_cells
    )
    baseline = BaselineSearch(
        reference, values, extent, start, goal, goal_r, blocked, background=big
    )
    if big:
        say(
            f"baseline {reference.label}: searching {values.shape[0]} x {values.shape[1]} "
            "cells in a separate process"
        )
    try:
        dyn = vehicle.dynamics()
        n_samples = int(s.samples_per_rbf) * basis.size
        with profile.stage("snapshots"):
            data = generate_snapshots(
                dyn, domain, n_samples, s.dt, seed=int(s.seed), sampling="sobol"
            )
        say(f"snapshots: {n_samples} samples ({timing('snapshots')})")
        with profile.stage("operators"):
            ops = backend.fit(basis, data)
        say(
            f"operators: {' x '.join(map(str, basis.shape))} RBFs, {backend.label()} "
            f"({timing('operators')})"
        )

        kw = dict(
            initial=vehicle.initial(
                frame.to_frame(start), start_r * frame.scale, start_heading, basis
            ),
            target=target,
            obstacles=f_obstacles,
            traversability=b_program,
            control_bound=vehicle.control_bound(),
            control_weight=s.control_weight,
            q_weight=s.q_weight,
            obstacle_margin=s.obstacle_margin_spacings * spacing,
            sink_margin=sink_margin,
            quadrature_per_spacing=quad,
            curvature=vehicle.curvature(),
        )
        tf = frame.time_factor

        def gamma_of(g_min):
            if g_min is not None:
                say(f"smallest feasible gamma: {g_min * tf:.4g} b*s ({timing('program')})")
            if s.gamma == "auto":
                return None if g_min is None else s.gamma_factor * g_min
            gamma_frame = float(s.gamma) / tf
            if g_min is not None and gamma_frame < g_min * (1 + 1e-6):
                raise InputError(
                    f"gamma={float(s.gamma):g} is infeasible: the smallest feasible gamma "
                    f"(expected accumulated traversability, b x seconds) is about "
                    f"{g_min * tf:.4g}; expected a larger gamma or 'auto'"
                )
            return gamma_frame

        try:
            sol, gamma_frame, g_min = backend.solve(basis, ops, kw, quad, gamma_of, say, profile)
        except InputError as exc:
            if str(exc) == UNREACHABLE:
                raise InputError(
                    f"goal ({goal[0]:g}, {goal[1]:g}) cannot be reached from start "
                    f"({start[0]:g}, {start[1]:g}) by the learned dynamics: the program is "
                    "infeasible even without a traversability budget (start or goal too close "
                    "to an obstacle, or a passage narrower than the obstacle margin); expected "
                    "a reachable goal"
                ) from None
            raise
        timing("program")
        seconds["min_gamma"] = seconds["program"]
        say(f"solution: {sol.status}, d2 v = {sol.traversability * tf:.4g} b*s ({timing('solve')})")
        if not sol.success:
            raise InfeasibleProblemError(
                f"the navigation program was not solved: {s.solver} returned '{sol.status}' "
                f"with gamma {'none' if gamma_frame is None else f'{gamma_frame * tf:g}'}",
                sol.status,
            )

        fb = DensityFeedback(basis, sol.v, sol.w, "ratio")
        t_max = s.t_max_factor * (fext[1] - fext[0] + fext[3] - fext[2])
        with profile.stage("closed_loop"):
            res = simulate(
                dyn,
                fb,
                vehicle.starts(frame.to_frame(start), start_heading),
                domain=domain,
                target=target,
                obstacles=f_obstacles,
                traversability=b_frame,
                dt=s.dt,
                t_max=t_max,
            )
        timing("closed_loop")
        seconds["simulate"] = seconds["closed_loop"]
        with profile.stage("baseline_wait"):  # 0 when it ran inline, before
            base_path, record = baseline.result()
    finally:
        baseline.close()
    profile.records.append(record)
    seconds["baseline"] = record.seconds
    say(
        f"baseline {reference.label}: "
        + ("none run" if base_path is None else describe_baseline(base_path))
        + f" ({stage_text(record)}"
        + (f"; waited {timing('baseline_wait')})" if big else ")")
    )
    runs = res.metrics
    ok = runs["reached"].to_numpy(bool) & ~runs["collided"].to_numpy(bool)
    # the plan's path: the fastest successful run (one run unless the heading is free)
    run = int(np.argmin(np.where(ok, runs["time"].to_numpy(float), np.inf))) if ok.any() else 0
    context = PlanContext(
        planner="pfnav",
        values=values,
        extent=extent,
        frame=frame,
        basis=basis,
        goal_radius=goal_r,
        start_radius=start_r,
        n_samples=n_samples,
        feedback_form="ratio",
        control_scale=vehicle.control_scale(),
        vehicle=vehicle.name,
        operators=backend.method,
        turning_radius=s.turning_radius if s.vehicle == "dubins" else None,
    )
    plan = context.plan(
        res,
        fb,
        sol,
        {**seconds, "total": time.perf_counter() - t_all},
        gamma=None if gamma_frame is None else gamma_frame * tf,
        min_gamma=None if g_min is None else g_min * tf,
        run=run,
    )
    plan = dataclasses.replace(plan, stages=profile.summary(), resolution=why)
    if len(runs) > 1:
        say(f"closed loop from {len(runs)} start headings: {int(ok.sum())} reached")
    say(
        f"closed loop: {'reached' if plan.reached else 'did not reach'} the goal, "
        f"int b ds {plan.traversability:.4g}, length {plan.length:.4g}, time {plan.time:.4g} s "
        f"({stage_text(next(r for r in profile.records if r.name == 'closed_loop'))})"
    )
    return plan, base_path


def describe_baseline(path: PlannedPath) -> str:
    """``"objective 4.219, reached; <how it ended>"`` for a progress line."""
    return (
        f"objective {path.objective:.4g}, {'reached' if path.reached else 'NOT reached'}; "
        f"{path.message}"
    )


def stage_text(record: StageRecord) -> str:
    """``"1.23 s, 0.98 s CPU, peak 456 MB"`` for a progress line."""
    return (
        f"{record.seconds:.2f} s, {record.cpu_seconds:.2f} s CPU, peak {record.peak_rss_mb:.0f} MB"
    )


def measured_baseline(reference, values, extent, start, goal, goal_radius, blocked):
    """``reference.search(...)`` (a :data:`BASELINES` planner) and its :class:`StageRecord`
    (``"baseline"``)."""
    with stage("baseline") as meter:
        path = reference.search(values, extent, start, goal, goal_radius, blocked)
    return path, meter.record


class BaselineSearch:
    """The baseline search of a plan (any planner of :data:`BASELINES`), inline or in a
    separate process.

    ``background=False``: searched now, in this process. ``background=True``: searched in a
    forked child process (scikit-image's search holds the GIL, so a thread would not run
    beside the learning), which reads the map from the parent's memory (copy-on-write, no
    pickling of the map) and sends back the path and its :class:`StageRecord` (the
    child's own seconds, CPU seconds and peak memory). :meth:`result` waits for it;
    :meth:`close` ends a child that is still running (a plan that failed meanwhile).
    Where ``fork`` is not available the search runs inline (same result, no overlap).
    """

    def __init__(
        self, reference, values, extent, start, goal, goal_radius, blocked, background: bool
    ):
        args = (reference, values, extent, start, goal, goal_radius, blocked)
        self._proc = self._conn = self._value = None
        if not background or "fork" not in multiprocessing.get_all_start_methods():
            self._value = measured_baseline(*args)
            return
        ctx = multiprocessing.get_context("fork")
        self._conn, child_end = ctx.Pipe(duplex=False)
        self._proc = ctx.Process(target=_baseline_child, args=(child_end, args), daemon=True)
        self._proc.start()
        child_end.close()

    def result(self):
        """``(PlannedPath or None, StageRecord)``; re-raises the search's :class:`InputError`."""
        if self._value is None:
            try:
                kind, value = self._conn.recv()
            except EOFError:
                code = self._proc.exitcode
                raise InfeasibleProblemError(
                    f"the baseline search process ended without a result (exit code "
                    f"{code}); expected a path",
                    "baseline failed",
                ) from None
            self._proc.join()
            if kind == "error":
                raise value
            path, record = value
            # the child's memory is its own (peak_rss_mb is its high-water mark): a name of
            # its own, so that a run's peak adds it rather than taking the larger one
            self._value = (path, dataclasses.replace(record, name=BASELINE_PROCESS_STAGE))
        return self._value

    def close(self) -> None:
        if self._proc is not None and self._proc.is_alive():
            self._proc.terminate()
            self._proc.join()
        if self._conn is not None:
            self._conn.close()


#: the stage of a baseline searched in its own process (its peak memory is that process's)
BASELINE_PROCESS_STAGE = "baseline_process"


def _baseline_child(conn, args) -> None:
    try:
        conn.send(("ok", measured_baseline(*args)))
    except Exception as exc:  # re-raised in the parent by BaselineSearch.result
        conn.send(("error", exc))
    finally:
        conn.close()


def local_nonnegative_fit(problem: NavigationProblem, basis, kw: dict, quad: int) -> np.ndarray:
    """Non-negative least-squares coefficients of h0 (``initial_fit="nonnegative"`` of
    :func:`pfnav.program.initial_coefficients`), computed on the few basis functions whose
    support meets the small start disc and the quadrature nodes they cover.

    Exact up to the basis cut-off: a function that does not meet ``supp h0`` only adds
    error where it is positive, so its optimal coefficient is 0. On the DEM (30 x 28 RBFs,
    54k nodes) this takes milliseconds instead of about 12 s for the fit over every node.
    """
    nodes, volume = basis.quadrature(quad)
    target, sink_margin = kw["target"], kw["sink_margin"]
    nodes = nodes[~target.contains(nodes, margin=sink_margin)]
    h = kw["initial"](nodes)
    reach = basis.cutoff * float(basis.sigma.max())
    centres = basis.centres[problem.free]
    support = nodes[h > 0]
    lo, hi = support.min(axis=0) - reach, support.max(axis=0) + reach
    near = np.flatnonzero(np.all((centres >= lo) & (centres <= hi), axis=1))
    lo2, hi2 = lo - reach, hi + reach
    local = np.all((nodes >= lo2) & (nodes <= hi2), axis=1)
    h_local = h[local] / (h.sum() * volume)  # unit mass on X1, as build_problem normalises
    psi = basis.evaluate(nodes[local])[:, problem.free[near]].tocsc()
    m = np.zeros(problem.free.size)
    m[near] = initial_coefficients(psi, h_local, volume, "nonnegative")
    return m


@dataclass(frozen=True)
class PlanContext:
    """What turns a closed-loop run into a :class:`TerrainPlan`: the map, the frame, the
    basis and the task of one planner (``"pfnav"`` or ``"authors"``).

    Attributes
    ----------
    planner : str
    values : ndarray (n1, n2)      the map every path is scored on (``∫ b ds``)
    extent : tuple of 4 floats
    frame : PlanningFrame
    basis : GaussianRBFGrid        in frame coordinates
    goal_radius, start_radius : float  file units
    n_samples : int                snapshot samples
    feedback_form : str            ``"ratio"`` or ``"coefficient"``
    control_scale : ndarray (2,) or None
        Frame controls -> file units (default: the frame's speed).
    vehicle, operators : str
    turning_radius : float or None  the car's, file units
    """

    planner: str
    values: np.ndarray = field(repr=False)
    extent: tuple
    frame: PlanningFrame
    basis: GaussianRBFGrid = field(repr=False)
    goal_radius: float
    start_radius: float
    n_samples: int
    feedback_form: str
    control_scale: np.ndarray | None = None
    vehicle: str = "point"
    operators: str = "ansdmd"
    turning_radius: float | None = None

    def plan(self, res, fb, sol, seconds: dict, *, gamma, min_gamma, run: int = 0) -> TerrainPlan:
        """The :class:`TerrainPlan` of closed-loop run ``run`` of ``res`` (frame -> file
        units); ``seconds`` per stage (with ``total``), ``gamma`` and ``min_gamma`` in
        b x seconds (or None)."""
        c = self
        frame, control_scale = c.frame, c.control_scale
        m = res.metrics.iloc[run]
        k = int(np.count_nonzero(np.isfinite(res.states[run, :, 0])))
        y = res.states[run, :k]
        u = res.controls[run, :k].copy()
        u[-1] = fb(y[-1:])[0]  # the control the law gives at the final point
        path = frame.from_frame(y[:, :2])
        headings = y[:, 2].copy() if y.shape[1] > 2 else None
        scale = np.full(2, frame.speed) if control_scale is None else np.asarray(control_scale)
        u = u * scale
        kappa = None
        if headings is not None:
            with np.errstate(divide="ignore", invalid="ignore"):
                kap = np.where(u[:, 1] == 0, 0.0, np.abs(u[:, 1]) / np.abs(u[:, 0]))
            kappa = float(np.max(kap)) if kap.size else 0.0
        ok = res.metrics["reached"].to_numpy(bool) & ~res.metrics["collided"].to_numpy(bool)
        b_map = GridTraversability(c.values, c.extent)
        tf = frame.time_factor
        return TerrainPlan(
            planner=c.planner,
            t=res.t[:k] * tf,
            path=path,
            controls=u,
            reached=bool(m["reached"]),
            collided=bool(m["collided"]),
            left_domain=bool(m["left_domain"]),
            time=float(m["time"]) * tf,
            length=path_length(path) if k > 1 else 0.0,
            traversability=line_integral(path, b_map) if k > 1 else 0.0,
            traversability_dt=float(m["int_b_dt"]) * tf,
            # d2 v predicts E[int b dt] only for pfnav's unit-mass h0 (the authors' h is not)
            predicted_traversability=float(sol.traversability) * tf
            if c.planner == "pfnav"
            else None,
            gamma=gamma,
            min_gamma=min_gamma,
            solver_status=sol.status,
            goal_radius=float(c.goal_radius),
            start_radius=float(c.start_radius),
            basis_shape=tuple(c.basis.shape),
            n_samples=int(c.n_samples),
            seconds=dict(seconds),
            solution=sol,
            basis=c.basis,
            frame=frame,
            feedback_form=c.feedback_form,
            vehicle=c.vehicle,
            operators=c.operators,
            headings=headings,
            max_curvature=kappa,
            curvature_bound=None if c.turning_radius is None else 1.0 / float(c.turning_radius),
            runs_reached=int(ok.sum()),
            n_runs=int(len(ok)),
        )
