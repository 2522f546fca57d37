"""Planning on real terrain: the authors' two maps, a real DEM, and the ``pfnav plan`` CLI.

Two planners from a single start point to a goal disc on a traversability grid:

:func:`plan_to_goal` (the paper's formulation, pfnav's program)
    Sink (centres more than ``sink_margin_spacings`` spacings inside the goal disc dropped),
    obstacles as ``v_k = 0`` (discs and/or a cell mask, inflated by one spacing), control
    bounds ``|w_jk| <= L v_k``, perspective cost with ``c_k = int psi_k``, the traversability
    budget ``d2 v <= gamma``, no outflow through the domain's faces, ratio feedback
    ``u = Psi^T w / Psi^T v``. ``h0`` is uniform on a disc of ``start_radius`` (default one
    RBF spacing) around the start, fitted with non-negative coefficients; the closed loop
    runs from the start point itself.
:func:`plan_authors_variant` (the authors' public MATLAB code, config key ``authors``)
    One RBF per cell, ``exp(-r^2/s^2)`` with ``s = 0.49 dis / (n - 1)``; 2e4 uniform
    samples, one step of ``dt``; ``h = 1e3`` on the centres in a 1 x 1 box around the start;
    the centres within ``s`` of the goal are the sink; the program::

        min  0.001 q'v + 0.999 b'v + 0.01 sum_k (w1_k^2 + w2_k^2) / v_k
        s.t. (I - P_1) w1 + (I - P_2) w2 >= h     (written as -dt (M0 v + M1 w1 + M2 w2) >= h)
             |w_jk| <= 0.3 v_k,  v >= 0

    with ``q_k = |c_k|^2`` and ``b_k = b(c_k)`` at the centres and unit cost weights
    (``c_k = 1``), no traversability budget, no obstacles, no face condition; coefficient-
    wise feedback ``u_j(x) = sum_k (w_jk / v_k) psi_k(x)``. Note their ``q`` is the squared
    distance to the origin, not to the goal (reproduced as it is).

Planning frame. :func:`plan_to_goal` works in any length unit: it maps the extent to a
frame whose longer side is ``frame_size`` (7, as the authors' hill_and_pit domain) and
the speed bound to 1, where the pipeline's ``dt = 0.01`` and sampling density are tuned,
and maps the result back: positions in the file's units, times in seconds for a vehicle
with ``|u_j| <= speed`` (file units per second), ``gamma`` and ``∫ b dt`` in b x seconds.
Because the single integrator is scale-free this changes nothing but the conditioning.

Every path (pfnav's closed loop, the authors' variant, the grid optimum of
:func:`pfnav.planners.grid_optimum`) is scored by one metric: ``∫ b ds`` of the bilinear
map along the path (:func:`pfnav.path_metrics.line_integral`), its length, and its time
(simulated; for the grid optimum the fastest traversal at the speed bound,
``sum max(|dx1|, |dx2|) / speed``).
"""

from __future__ import annotations

import dataclasses
import math
import sys
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import cvxpy as cp
import numpy as np
import pandas as pd

from pfnav.basis import GaussianRBFGrid
from pfnav.dynamics import SingleIntegrator, generate_snapshots
from pfnav.errors import InfeasibleProblemError, InputError
from pfnav.feedback import DensityFeedback
from pfnav.io import atomic_path, read_json, save_npz_atomic, write_json_atomic
from pfnav.operators import TransferOperatorEstimator
from pfnav.path_metrics import line_integral, path_length
from pfnav.planners import fast_marching, grid_optimum
from pfnav.program import (
    NavigationProblem,
    NavigationSolution,
    ProgramVariables,
    build_problem,
    flow_expression,
    initial_coefficients,
    initial_density,
    minimum_gamma,
    read_solution,
    run_solver,
    solve,
)
from pfnav.sets import Box, Disc
from pfnav.simulate import simulate
from pfnav.terrain import (
    GridTraversability,
    ZeroOnTarget,
    check_traversability_values,
    sample_on_grid,
)
from pfnav.terrain_io import (
    DEFAULT_WEIGHTS,
    MaskObstacle,
    TerrainGrid,
    check_extent,
    load_grid,
    load_jacksboro_dem,
    obstacle_cells,
    traversability_grid,
)

EXPERIMENT = "terrains"
REPO = Path(__file__).resolve().parent.parent.parent


def _log(message: str) -> None:
    print(f"[pfnav] {message}", file=sys.stderr, flush=True)


# -- settings ---------------------------------------------------------------------------------
@dataclass(frozen=True)
class PlanSettings:
    """Settings of :func:`plan_to_goal` (every one is a config key / CLI option).

    Lengths marked *file units* are in the terrain's units; the rest are in basis spacings
    or in the planning frame (module docstring).
    """

    n_rbf: int = 25  # RBF centres along the extent's longer side (the other side in proportion)
    sigma_factor: float = 0.5  # sigma = 0.5 spacing (paper Sec. V)
    cutoff: float = 4.0  # RBFs truncated beyond 4 sigma
    samples_per_rbf: int = 40  # snapshot samples per RBF (Sobol, seeded)
    seed: int = 0
    dt: float = 0.01  # frame time step of the snapshots and of the closed loop
    regularization: float = 1.0e-3  # Tikhonov weight of EDMD (see config comment: essential)
    drop_tolerance: float = 1.0e-3
    gamma: float | str = "auto"  # budget of E[int b dt] in b x seconds, or "auto"
    gamma_factor: float = 1.2  # "auto": gamma = factor x the smallest feasible gamma
    speed: float = 1.0  # |u_j| <= speed, file units per second
    goal_radius: float | None = None  # file units; None: 2.5 spacings
    start_radius: float | None = None  # file units; None: one spacing
    sink_margin_spacings: float = 1.0  # sink: centres more than this inside the goal disc
    obstacle_margin_spacings: float = 1.0
    boundary_layers: int = 2
    quadrature_per_spacing: int | None = None  # None: fine enough to see every grid cell
    q_weight: float = 1.0
    control_weight: float = 1.0
    t_max_factor: float = 3.0  # closed-loop limit: factor x (w1 + w2) / speed
    frame_size: float = 7.0
    solver: str = "CLARABEL"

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
        if int(self.n_rbf) < 4:
            raise InputError(f"--rbf {self.n_rbf!r}; expected an integer >= 4")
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


@dataclass(frozen=True)
class AuthorsSettings:
    """Settings of :func:`plan_authors_variant` (the authors' code; README of the data)."""

    dis: float  # their width constant: s = 0.49 dis / (n - 1)
    n_samples: int = 20000
    sampling: str = "uniform"
    dt: float = 0.01
    seed: int = 0
    control_bound: float = 0.3
    h_value: float = 1.0e3
    h_box: float = 1.0  # side of the box around the start whose centres carry h
    weights: tuple = (0.001, 0.999, 0.01)  # q'v, b'v, sum |w|^2 / v
    regularization: float = 1.0e-3
    drop_tolerance: float = 1.0e-3
    sim_dt: float = 0.01
    t_max: float = 120.0
    solver: str = "CLARABEL"

    @classmethod
    def from_config(cls, spec: dict) -> AuthorsSettings:
        spec = dict(spec)
        names = {f.name for f in dataclasses.fields(cls)}
        unknown = sorted(set(spec) - names)
        if unknown:
            raise InputError(
                f"unknown authors settings {unknown}; expected keys among {sorted(names)}"
            )
        if "weights" in spec:
            spec["weights"] = tuple(float(w) for w in spec["weights"])
        return cls(**spec)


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
            "goal_radius": self.goal_radius,
            "start_radius": self.start_radius,
            "basis_shape": list(self.basis_shape),
            "n_rbf": int(np.prod(self.basis_shape)),
            "n_samples": self.n_samples,
            "frame_scale": self.frame.scale,
            "seconds": self.seconds,
        }


# -- input checks -----------------------------------------------------------------------------
def _point(p, name: str) -> np.ndarray:
    arr = np.asarray(p, dtype=float).ravel()
    if arr.size != 2 or not np.all(np.isfinite(arr)):
        raise InputError(
            f"{name} {np.asarray(p).ravel().tolist()}; expected two finite numbers X Y"
        )
    return arr


def _inside_extent(p: np.ndarray, name: str, extent) -> None:
    x1min, x1max, x2min, x2max = extent
    if not (x1min <= p[0] <= x1max and x2min <= p[1] <= x2max):
        raise InputError(
            f"{name} ({p[0]:g}, {p[1]:g}) lies outside the terrain's extent "
            f"[{x1min:g}, {x1max:g}] x [{x2min:g}, {x2max:g}]; expected a point inside it"
        )


def _not_in_obstacles(p: np.ndarray, name: str, obstacles, mask_obstacle) -> None:
    for obs in obstacles:
        if obs.contains(p)[0]:
            raise InputError(
                f"{name} ({p[0]:g}, {p[1]:g}) lies inside the obstacle centred at "
                f"({obs.centre[0]:g}, {obs.centre[1]:g}) with radius {obs.radius:g}; "
                "expected a point outside every obstacle"
            )
    if mask_obstacle is not None and mask_obstacle.contains(p)[0]:
        raise InputError(
            f"{name} ({p[0]:g}, {p[1]:g}) lies in a cell of the obstacle mask; expected a free cell"
        )


def basis_shape(extent, n_rbf: int) -> tuple[int, int]:
    """``n_rbf`` centres along the longer side, the other side in proportion (>= 4)."""
    w1, w2 = extent[1] - extent[0], extent[3] - extent[2]
    longer = max(w1, w2)
    return tuple(max(4, int(round(n_rbf * w / longer))) for w in (w1, w2))


# -- the paper's formulation --------------------------------------------------------------------
def plan_to_goal(
    values,
    extent,
    start,
    goal,
    *,
    obstacles: Sequence[Disc] = (),
    obstacle_mask=None,
    settings: PlanSettings | None = None,
    log: Callable[[str], None] | None = _log,
) -> tuple[TerrainPlan, object]:
    """Plan with pfnav's program from ``start`` to the goal disc (module docstring).

    Parameters
    ----------
    values : array_like, shape (n1, n2)
        Traversability cells (finite, >= 0), axis 0 along x1.
    extent : (x1_min, x1_max, x2_min, x2_max)
    start, goal : (2,) points in file units
    obstacles : discs in file units
    obstacle_mask : bool array (n1, n2) or None
    settings : PlanSettings
    log : callable or None
        Receives one progress line per stage.

    Returns
    -------
    plan : TerrainPlan
    grid_path : pfnav.planners.PlannedPath
        The grid optimum of ``∫ b ds`` on the same cells (also the reachability check).

    Raises
    ------
    InputError
        Bad values, start or goal outside the extent or inside an obstacle, a goal that
        cannot be reached, or a gamma below the smallest feasible one.
    """
    s = settings or PlanSettings()
    s.check()
    say = log or (lambda msg: None)
    t_all = time.perf_counter()
    seconds = {}
    values = check_traversability_values(values, "traversability grid")
    if values.ndim != 2 or min(values.shape) < 2:
        raise InputError(
            f"traversability grid has shape {values.shape}; expected (n1, n2) >= 2 x 2"
        )
    extent = check_extent(extent)
    start, goal = _point(start, "start"), _point(goal, "goal")
    obstacles = tuple(obstacles)
    mask_obs = None
    if obstacle_mask is not None:
        obstacle_mask = np.asarray(obstacle_mask)
        if obstacle_mask.shape != values.shape or obstacle_mask.dtype != bool:
            raise InputError(
                f"obstacle mask has shape {obstacle_mask.shape} and dtype {obstacle_mask.dtype}; "
                f"expected a boolean array of shape {values.shape}"
            )
        mask_obs = MaskObstacle(obstacle_mask, extent)
    _inside_extent(start, "start", extent)
    _inside_extent(goal, "goal", extent)
    _not_in_obstacles(start, "start", obstacles, mask_obs)
    _not_in_obstacles(goal, "goal", obstacles, mask_obs)

    widths = (extent[1] - extent[0], extent[3] - extent[2])
    frame = PlanningFrame(
        np.array([0.5 * (extent[0] + extent[1]), 0.5 * (extent[2] + extent[3])]),
        s.frame_size / max(widths),
        float(s.speed),
    )
    fext = frame.extent(extent)
    domain = Box(np.array([fext[0], fext[2]]), np.array([fext[1], fext[3]]))
    shape = basis_shape(extent, int(s.n_rbf))
    basis = GaussianRBFGrid(domain, shape, s.sigma_factor, s.cutoff)
    spacing = float(basis.spacing.max())  # frame units
    goal_r = s.goal_radius if s.goal_radius is not None else 2.5 * spacing / frame.scale
    start_r = s.start_radius if s.start_radius is not None else spacing / frame.scale
    if np.linalg.norm(start - goal) <= goal_r:
        raise InputError(
            f"start ({start[0]:g}, {start[1]:g}) lies inside the goal disc of radius {goal_r:g} "
            f"around ({goal[0]:g}, {goal[1]:g}); expected a start outside it"
        )
    target = Disc(frame.to_frame(goal), goal_r * frame.scale)
    sink_margin = -s.sink_margin_spacings * spacing
    if not np.any(target.contains(basis.centres, margin=sink_margin)):
        raise InputError(
            f"goal radius {goal_r:g} leaves no RBF centre more than "
            f"{s.sink_margin_spacings:g} spacing ({s.sink_margin_spacings * spacing / frame.scale:g}) "
            f"inside the goal disc, so the program has no sink; expected a goal radius of at "
            f"least {(s.sink_margin_spacings + 0.75) * spacing / frame.scale:.3g} or a larger --rbf"
        )

    # reachability on the grid graph (and the baseline): fast, before any learning
    t0 = time.perf_counter()
    blocked = obstacle_cells(values.shape, extent, obstacles, obstacle_mask)
    grid_path = grid_optimum(values, extent, start, goal, goal_r, blocked=blocked)
    seconds["grid_optimum"] = time.perf_counter() - t0
    say(
        f"grid optimum: graph cost {grid_path.objective:.4g} on {values.shape[0]} x {values.shape[1]} cells"
    )

    f_obstacles = [Disc(frame.to_frame(o.centre), o.radius * frame.scale) for o in obstacles]
    if obstacle_mask is not None:
        f_obstacles.append(MaskObstacle(obstacle_mask, fext))
    base = GridTraversability(values, fext)
    b_frame = ZeroOnTarget(base, target, 0.0)  # b = 0 on XT (the paper's definition)

    dyn = SingleIntegrator()
    t0 = time.perf_counter()
    n_samples = int(s.samples_per_rbf) * basis.size
    data = generate_snapshots(dyn, domain, n_samples, s.dt, seed=int(s.seed), sampling="sobol")
    seconds["snapshots"] = time.perf_counter() - t0
    say(f"snapshots: {n_samples} samples ({seconds['snapshots']:.2f} s)")
    t0 = time.perf_counter()
    ops = (
        TransferOperatorEstimator(basis, "ansdmd", s.regularization, s.drop_tolerance)
        .fit(data)
        .model_
    )
    seconds["operators"] = time.perf_counter() - t0
    say(f"operators: {shape[0]} x {shape[1]} RBFs, A-NSDMD ({seconds['operators']:.2f} s)")

    cell = min(widths[0] / (values.shape[0] - 1), widths[1] / (values.shape[1] - 1))
    quad = s.quadrature_per_spacing or int(np.clip(math.ceil(spacing / (cell * frame.scale)), 3, 8))
    kw = dict(
        initial=initial_density([Disc(frame.to_frame(start), start_r * frame.scale)]),
        target=target,
        obstacles=f_obstacles,
        traversability=b_frame,
        control_bound=1.0,
        control_weight=s.control_weight,
        q_weight=s.q_weight,
        obstacle_margin=s.obstacle_margin_spacings * spacing,
        sink_margin=sink_margin,
        quadrature_per_spacing=quad,
        boundary_layers=int(s.boundary_layers),
        initial_fit="projection",  # replaced by local_nonnegative_fit below
    )
    t0 = time.perf_counter()
    problem = build_problem(basis, ops, gamma=None, **kw)
    problem = dataclasses.replace(problem, m=local_nonnegative_fit(problem, basis, kw, quad))
    g_min = minimum_gamma(problem, s.solver)
    seconds["min_gamma"] = time.perf_counter() - t0
    tf = frame.time_factor
    if g_min is None:
        raise InputError(
            f"goal ({goal[0]:g}, {goal[1]:g}) cannot be reached from start "
            f"({start[0]:g}, {start[1]:g}) by the learned dynamics: the program is infeasible "
            "even without a traversability budget (start or goal too close to an obstacle, or "
            "a passage narrower than the obstacle margin); expected a reachable goal"
        )
    say(f"smallest feasible gamma: {g_min * tf:.4g} b*s ({seconds['min_gamma']:.2f} s)")
    if s.gamma == "auto":
        gamma_frame = s.gamma_factor * g_min
    else:
        gamma_frame = float(s.gamma) / tf
        if gamma_frame < g_min * (1 + 1e-6):
            raise InputError(
                f"gamma={float(s.gamma):g} is infeasible: the smallest feasible gamma "
                f"(expected accumulated traversability, b x seconds) is about {g_min * tf:.4g}; "
                "expected a larger gamma or 'auto'"
            )
    problem = dataclasses.replace(problem, gamma=float(gamma_frame))
    t0 = time.perf_counter()
    sol = solve(problem, s.solver)
    seconds["solve"] = time.perf_counter() - t0
    say(
        f"solution: {sol.status}, d2 v = {sol.traversability * tf:.4g} b*s ({seconds['solve']:.2f} s)"
    )
    if not sol.success:
        raise InfeasibleProblemError(
            f"the navigation program was not solved: {s.solver} returned '{sol.status}' with "
            f"gamma {gamma_frame * tf:g}",
            sol.status,
        )

    t0 = time.perf_counter()
    fb = DensityFeedback(basis, sol.v, sol.w, "ratio")
    t_max = s.t_max_factor * (fext[1] - fext[0] + fext[3] - fext[2])
    res = simulate(
        dyn,
        fb,
        frame.to_frame(start)[None],
        domain=domain,
        target=target,
        obstacles=f_obstacles,
        traversability=b_frame,
        dt=s.dt,
        t_max=t_max,
    )
    seconds["simulate"] = time.perf_counter() - t0
    plan = _closed_loop_plan(
        "pfnav",
        res,
        fb,
        frame,
        values,
        extent,
        sol,
        basis,
        seconds,
        t_all,
        gamma=gamma_frame * tf,
        min_gamma=g_min * tf,
        goal_r=goal_r,
        start_r=start_r,
        n_samples=n_samples,
        form="ratio",
    )
    say(
        f"closed loop: {'reached' if plan.reached else 'did not reach'} the goal, "
        f"int b ds {plan.traversability:.4g}, length {plan.length:.4g}, time {plan.time:.4g} s "
        f"({seconds['simulate']:.2f} s)"
    )
    return plan, grid_path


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


def _closed_loop_plan(
    planner,
    res,
    fb,
    frame,
    values,
    extent,
    sol,
    basis,
    seconds,
    t_all,
    *,
    gamma,
    min_gamma,
    goal_r,
    start_r,
    n_samples,
    form,
) -> TerrainPlan:
    m = res.metrics.iloc[0]
    k = int(np.count_nonzero(np.isfinite(res.states[0, :, 0])))
    y = res.states[0, :k]
    u = res.controls[0, :k].copy()
    u[-1] = fb(y[-1:])[0]  # the control the law gives at the final point
    path = frame.from_frame(y)
    b_map = GridTraversability(values, extent)
    tf = frame.time_factor
    seconds = {**seconds, "total": time.perf_counter() - t_all}
    return TerrainPlan(
        planner=planner,
        t=res.t[:k] * tf,
        path=path,
        controls=u * frame.speed,
        reached=bool(m["reached"]),
        collided=bool(m["collided"]),
        left_domain=bool(m["left_domain"]),
        time=float(m["time"]) * tf,
        length=path_length(path) if k > 1 else 0.0,
        traversability=line_integral(path, b_map) if k > 1 else 0.0,
        traversability_dt=float(m["int_b_dt"]) * tf,
        # d2 v predicts E[int b dt] only for pfnav's unit-mass h0 (the authors' h is not)
        predicted_traversability=float(sol.traversability) * tf if planner == "pfnav" else None,
        gamma=gamma,
        min_gamma=min_gamma,
        solver_status=sol.status,
        goal_radius=float(goal_r),
        start_radius=float(start_r),
        basis_shape=tuple(basis.shape),
        n_samples=int(n_samples),
        seconds=seconds,
        solution=sol,
        basis=basis,
        frame=frame,
        feedback_form=form,
    )


# -- the authors' code variant ------------------------------------------------------------------
@dataclass(frozen=True)
class PenaltyProblem:
    """The authors' program data on the free (non-sink) centres, shape ``(n_free,)`` each.

    ``base`` carries the generators, index sets and control bound; ``h`` the right-hand
    side ``(I - P_1) w1 + (I - P_2) w2 >= h``; ``q``, ``b`` the cost vectors at the centres.
    """

    base: NavigationProblem
    h: np.ndarray
    q: np.ndarray
    b: np.ndarray
    weights: tuple
    dt: float


def authors_basis(domain: Box, shape, dis: float, cutoff: float = 4.0) -> GaussianRBFGrid:
    """Their RBFs ``exp(-r^2 / s^2)``, ``s = 0.49 dis / (n - 1)``, as pfnav's Gaussians.

    ``exp(-r^2/s^2) = exp(-r^2 / (2 sigma^2))`` with ``sigma = s / sqrt(2)``; pfnav's
    ``sigma_factor`` is ``sigma / spacing``.
    """
    n = int(max(shape))
    s_width = 0.49 * float(dis) / (n - 1)
    spacing = float(np.max(domain.widths / (np.asarray(shape) - 1)))
    return GaussianRBFGrid(domain, shape, s_width / math.sqrt(2) / spacing, cutoff)


def build_penalty_problem(basis, operators, start, goal, b, settings: AuthorsSettings):
    """Assemble :class:`PenaltyProblem` from the learned operators (their data layout)."""
    n = int(max(basis.shape))
    s_width = 0.49 * settings.dis / (n - 1)
    half = 0.5 * settings.h_box
    start = np.asarray(start, dtype=float)

    def box(x):
        return (np.max(np.abs(np.atleast_2d(x)[:, :2] - start), axis=1) <= half).astype(float)

    base = build_problem(
        basis,
        operators,
        initial=box,
        target=Disc(goal, s_width),  # their sink: centres within s of the goal
        obstacles=(),
        traversability=b,
        gamma=None,
        control_bound=settings.control_bound,
        unit_cost_weights=True,
        boundary_layers=0,
        quadrature_per_spacing=2,
    )
    centres = basis.centres[base.free]
    h = settings.h_value * box(centres)
    if not np.any(h > 0):
        raise InputError(
            f"no RBF centre lies in the {settings.h_box:g} x {settings.h_box:g} box around the "
            f"start {start.tolist()}; expected a start inside the domain"
        )
    return PenaltyProblem(
        base=base,
        h=h,
        q=np.sum(centres**2, axis=1),  # their q = x1^2 + x2^2 (origin-centred)
        b=np.asarray(b(centres), dtype=float),
        weights=tuple(float(w) for w in settings.weights),
        dt=float(operators.dt),
    )


def _penalty_constraints(pp: PenaltyProblem, x: ProgramVariables, dense: bool):
    bound = pp.base.control_bound
    return [x.v >= 0, -pp.dt * flow_expression(pp.base, x, dense) >= pp.h] + [
        cp.abs(w) <= bound[j] * x.v for j, w in enumerate(x.fluxes)
    ]


def solve_penalty(pp: PenaltyProblem, solver: str = "CLARABEL") -> NavigationSolution:
    """The authors' objective, one vectorised cone ``t_k v_k >= |w_.k|^2`` for the last term."""
    x = ProgramVariables.create(pp.base)
    na = pp.h.size
    t = cp.Variable(na)
    cons = _penalty_constraints(pp, x, dense=False)
    w = cp.vstack(list(x.fluxes))
    cons.append(
        cp.SOC(t + x.v, cp.vstack([2.0 * w, cp.reshape(t - x.v, (1, na), order="C")]), axis=0)
    )
    wq, wb, we = pp.weights
    prob = cp.Problem(cp.Minimize(wq * pp.q @ x.v + wb * pp.b @ x.v + we * cp.sum(t)), cons)
    timings = run_solver(prob, solver)
    return read_solution(pp.base, prob, x, solver, timings)


def solve_penalty_reference(pp: PenaltyProblem, solver: str = "CLARABEL") -> NavigationSolution:
    """The same program term by term (dense, a loop of ``quad_over_lin``): test oracle."""
    x = ProgramVariables.create(pp.base)
    na = pp.h.size
    cons = _penalty_constraints(pp, x, dense=True)
    wq, wb, we = pp.weights
    cost = sum(wq * pp.q[k] * x.v[k] + wb * pp.b[k] * x.v[k] for k in range(na))
    for k in range(na):
        cost = cost + we * cp.quad_over_lin(cp.hstack([w[k] for w in x.fluxes]), x.v[k])
    prob = cp.Problem(cp.Minimize(cost), cons)
    timings = run_solver(prob, solver)
    return read_solution(pp.base, prob, x, solver, timings)


def penalty_objective(pp: PenaltyProblem, sol: NavigationSolution) -> float:
    """``0.001 q'v + 0.999 b'v + 0.01 sum |w_k|^2 / v_k`` of a solution (0/0 = 0)."""
    v = sol.v[pp.base.free]
    w = sol.w[:, pp.base.free]
    wq, wb, we = pp.weights
    with np.errstate(divide="ignore", invalid="ignore"):
        energy = np.where(v > 0, np.sum(w**2, axis=0) / v, 0.0)
    return float(wq * pp.q @ v + wb * pp.b @ v + we * energy.sum())


def plan_authors_variant(
    values,
    extent,
    start,
    goal,
    goal_radius: float,
    settings: AuthorsSettings,
    log: Callable[[str], None] | None = _log,
) -> TerrainPlan:
    """Plan as the authors' public code does (module docstring), in the map's own units."""
    say = log or (lambda msg: None)
    t_all = time.perf_counter()
    seconds = {}
    values = check_traversability_values(values, "traversability grid")
    extent = check_extent(extent)
    start, goal = _point(start, "start"), _point(goal, "goal")
    _inside_extent(start, "start", extent)
    _inside_extent(goal, "goal", extent)
    domain = Box(np.array([extent[0], extent[2]]), np.array([extent[1], extent[3]]))
    basis = authors_basis(domain, values.shape, settings.dis)  # one RBF per cell
    b_map = GridTraversability(values, extent)
    dyn = SingleIntegrator()
    t0 = time.perf_counter()
    data = generate_snapshots(
        dyn,
        domain,
        int(settings.n_samples),
        settings.dt,
        seed=int(settings.seed),
        sampling=settings.sampling,
    )
    ops = (
        TransferOperatorEstimator(basis, "ansdmd", settings.regularization, settings.drop_tolerance)
        .fit(data)
        .model_
    )
    seconds["operators"] = time.perf_counter() - t0
    say(
        f"authors' variant: {basis.shape[0]} x {basis.shape[1]} RBFs ({seconds['operators']:.2f} s)"
    )
    t0 = time.perf_counter()
    pp = build_penalty_problem(basis, ops, start, goal, b_map, settings)
    sol = solve_penalty(pp, settings.solver)
    seconds["solve"] = time.perf_counter() - t0
    say(f"authors' variant: {sol.status} ({seconds['solve']:.2f} s)")
    if not sol.success:
        raise InfeasibleProblemError(
            f"the authors' program was not solved: {settings.solver} returned '{sol.status}'",
            sol.status,
        )
    t0 = time.perf_counter()
    fb = DensityFeedback(basis, sol.v, sol.w, "coefficient")
    target = Disc(goal, goal_radius)
    res = simulate(
        dyn,
        fb,
        start[None],
        domain=domain,
        target=target,
        traversability=b_map,
        dt=settings.sim_dt,
        t_max=settings.t_max,
    )
    seconds["simulate"] = time.perf_counter() - t0
    frame = PlanningFrame(np.zeros(2), 1.0, 1.0)
    plan = _closed_loop_plan(
        "authors",
        res,
        fb,
        frame,
        values,
        extent,
        sol,
        basis,
        seconds,
        t_all,
        gamma=None,
        min_gamma=None,
        goal_r=goal_radius,
        start_r=0.5 * settings.h_box,
        n_samples=settings.n_samples,
        form="coefficient",
    )
    say(
        f"authors' variant closed loop: {'reached' if plan.reached else 'did not reach'}, "
        f"int b ds {plan.traversability:.4g}, time {plan.time:.4g} s"
    )
    return plan


# -- the experiment (config key ``terrains``) ---------------------------------------------------
def terrain_of(spec: dict) -> TerrainGrid:
    """The grid of one scenario: a file (``file``) or matplotlib's DEM (``source: jacksboro``)."""
    if spec.get("source") == "jacksboro":
        return load_jacksboro_dem()
    path = Path(spec["file"])
    path = path if path.is_absolute() else REPO / path
    return load_grid(
        path,
        kind=spec.get("kind"),
        extent=spec.get("extent"),
        orientation=spec.get("orientation", "lower"),
    )


def scenario_values(spec: dict, grid: TerrainGrid) -> np.ndarray:
    return traversability_grid(
        grid,
        spec.get("weights", DEFAULT_WEIGHTS),
        int(spec.get("window", 3)),
        bool(spec.get("normalise_max", False)),
    )


def grid_time(path: np.ndarray, speed: float) -> float:
    """Fastest traversal of a polyline with ``|u_j| <= speed``: ``sum max(|dx1|, |dx2|) / speed``."""
    return float(np.sum(np.max(np.abs(np.diff(path, axis=0)), axis=1)) / speed)


def continuous_optimum(values, extent, start, goal, goal_radius, max_cells: int = 401):
    """Fast marching on the bilinear map resampled to at most ``max_cells`` per side
    (at least 4 samples per cell of a small grid), so it approximates the continuous
    optimum of ``∫ b ds`` rather than that of the coarse cells."""
    n1, n2 = np.shape(values)
    refine = max(1, min(4, (max_cells - 1) // (max(n1, n2) - 1)))
    shape = ((n1 - 1) * refine + 1, (n2 - 1) * refine + 1)
    fine = sample_on_grid(GridTraversability(values, extent), extent, shape)
    return fast_marching(fine, extent, start, goal, goal_radius)


def run_scenario(cfg: dict, name: str, out_npz, out_json) -> dict:
    """Run (a) pfnav, (b) the authors' variant (if configured) and the grid optimum."""
    spec = cfg[name]
    _log(f"{EXPERIMENT}/{name}: loading terrain")
    grid = terrain_of(spec)
    values = scenario_values(spec, grid)
    settings = PlanSettings.from_config(spec["paper"])

    def say(msg):
        _log(f"{EXPERIMENT}/{name}: {msg}")

    plan, grid_path = plan_to_goal(
        values, grid.extent, spec["start"], spec["goal"], settings=settings, log=say
    )
    b_map = GridTraversability(values, grid.extent)
    arrays = {
        "values": values,
        "extent": np.array(grid.extent),
        "pfnav_t": plan.t,
        "pfnav_path": plan.path,
        "pfnav_controls": plan.controls,
        "grid_path": grid_path.path,
    }
    if grid.kind == "elevation":
        arrays["elevation"] = grid.values
    res = np.linspace(0, 1, 121)
    pts = np.stack(
        np.meshgrid(
            grid.extent[0] + res * (grid.extent[1] - grid.extent[0]),
            grid.extent[2] + res * (grid.extent[3] - grid.extent[2]),
            indexing="ij",
        ),
        axis=-1,
    ).reshape(-1, 2)
    arrays["pfnav_density"] = plan.density(pts).reshape(121, 121)
    rows = {"pfnav": plan.record()}
    rows["grid_optimum"] = {
        "planner": "grid_optimum",
        "reached": bool(grid_path.reached),
        "collided": False,
        "success": bool(grid_path.reached),
        "traversability": line_integral(grid_path.path, b_map),
        "length": path_length(grid_path.path),
        "time": grid_time(grid_path.path, settings.speed),
        "graph_cost": grid_path.objective,
        "seconds": {"total": grid_path.seconds},
    }
    fm = continuous_optimum(values, grid.extent, spec["start"], spec["goal"], plan.goal_radius)
    arrays["fmm_path"] = fm.path
    rows["fast_marching"] = {
        "planner": "fast_marching",
        "reached": bool(fm.reached),
        "collided": False,
        "success": bool(fm.reached),
        "traversability": line_integral(fm.path, b_map),
        "length": path_length(fm.path),
        "time": grid_time(fm.path, settings.speed),
        "eikonal_cost": fm.objective,
        "seconds": {"total": fm.seconds},
    }
    if "authors" in spec:
        auth = plan_authors_variant(
            values,
            grid.extent,
            spec["start"],
            spec["goal"],
            plan.goal_radius,
            AuthorsSettings.from_config(spec["authors"]),
            log=say,
        )
        arrays.update(authors_t=auth.t, authors_path=auth.path, authors_controls=auth.controls)
        x_auth = auth.frame.to_frame(pts)
        arrays["authors_density"] = np.asarray(
            auth.basis.evaluate(x_auth) @ auth.solution.v
        ).reshape(121, 121)
        rows["authors"] = auth.record()
    record = {
        "terrain": name,
        "source": grid.source,
        "grid_shape": list(values.shape),
        "extent": list(grid.extent),
        "units": grid.units or "m",
        "start": list(map(float, spec["start"])),
        "goal": list(map(float, spec["goal"])),
        "speed": settings.speed,
        "planners": rows,
    }
    save_npz_atomic(out_npz, **arrays)
    write_json_atomic(out_json, record)
    return record


LABELS = {
    "pfnav": "(a) pfnav: paper's formulation",
    "authors": "(b) authors' code variant",
    "grid_optimum": "grid optimum (Dijkstra, 8-connected cells)",
    "fast_marching": "continuous optimum (fast marching)",
}


def terrain_table(records: Sequence[dict]) -> pd.DataFrame:
    rows = []
    for rec in records:
        for key in LABELS:
            r = rec["planners"].get(key)
            if r is None:
                continue
            rows.append(
                {
                    "terrain": rec["terrain"],
                    "planner": LABELS[key],
                    "success": bool(r["success"]),
                    "int_b_ds": r["traversability"],
                    "length": r["length"],
                    "time_s": r["time"],
                    "predicted_int_b_dt": r.get("predicted_traversability"),
                    "simulated_int_b_dt": r.get("traversability_dt"),
                    "n_rbf": r.get("n_rbf"),
                    "seconds": r["seconds"]["total"],
                }
            )
    return pd.DataFrame(rows)


def stage_table(json_paths, out_csv, out_md) -> pd.DataFrame:
    records = [read_json(p) for p in json_paths]
    table = terrain_table(records)
    with atomic_path(out_csv, ".csv") as tmp:
        table.to_csv(tmp, index=False, float_format="%.4f")
    units = {r["terrain"]: r["units"] for r in records}
    lines = [
        "# Terrains: the paper's formulation (a), the authors' code variant (b), the grid optimum",
        "",
        "One start point per terrain; every path scored by `∫ b ds` of the bilinear map "
        "(length units of the terrain: m for the authors' maps, km for the DEM), its length "
        "and its time (simulated; grid optimum: fastest traversal at the speed bound). "
        "success = reached the goal disc without entering an obstacle. seconds = wall clock "
        "of the whole planner (learning included).",
        "",
        "| terrain | planner | success | ∫ b ds | length | time [s] | predicted ∫ b dt | "
        "simulated ∫ b dt | RBFs | seconds |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]

    def f(x, fmt="{:.3f}"):
        return "" if x is None or (isinstance(x, float) and np.isnan(x)) else fmt.format(x)

    for _, r in table.iterrows():
        lines.append(
            f"| {r.terrain} ({units[r.terrain]}) | {r.planner} | {'yes' if r.success else 'no'} | "
            f"{f(r.int_b_ds)} | {f(r.length, '{:.2f}')} | {f(r.time_s, '{:.1f}')} | "
            f"{f(r.predicted_int_b_dt)} | {f(r.simulated_int_b_dt)} | "
            f"{f(r.n_rbf, '{:.0f}')} | {f(r.seconds, '{:.1f}')} |"
        )
    with atomic_path(out_md, ".md") as tmp:
        tmp.write_text("\n".join(lines) + "\n")
    return table


# -- figures ------------------------------------------------------------------------------------
def cell_edges(values, extent) -> tuple[float, float, float, float]:
    """``imshow`` extent (outer cell edges) of a grid whose centres span ``extent``."""
    n1, n2 = np.shape(values)
    h1 = 0.5 * (extent[1] - extent[0]) / (n1 - 1)
    h2 = 0.5 * (extent[3] - extent[2]) / (n2 - 1)
    return (extent[0] - h1, extent[1] + h1, extent[2] - h2, extent[3] + h2)


def terrain_figure(cfg: dict, name: str, npz, json_path):
    import matplotlib.pyplot as plt
    from matplotlib.colors import LightSource, LogNorm
    from matplotlib.patches import Circle

    rec = read_json(json_path)
    with np.load(npz) as f:
        a = dict(f)
    ext = tuple(a["extent"])
    rows = rec["planners"]
    has_dem = "elevation" in a
    panels = ["map", "pfnav_density"] + (["authors_density"] if "authors_density" in a else [])
    if has_dem:
        panels = ["elevation"] + panels
    fig, axes = plt.subplots(
        1, len(panels), figsize=(5.8 * len(panels), 5.6), squeeze=False, layout="constrained"
    )
    styles = {
        "pfnav": ("tab:blue", "-", "pfnav_path"),
        "authors": ("tab:red", "-", "authors_path"),
        "grid_optimum": ("k", "--", "grid_path"),
        "fast_marching": ("tab:purple", ":", "fmm_path"),
    }
    goal_r = rows["pfnav"]["goal_radius"]
    for ax, panel in zip(axes[0], panels, strict=True):
        if panel == "elevation":
            ls = LightSource(azdeg=315, altdeg=45)
            e = a["elevation"].T
            edges = cell_edges(a["elevation"], ext)
            im = ax.imshow(e, origin="lower", extent=edges, cmap="gist_earth")
            ax.imshow(
                ls.hillshade(e, vert_exag=0.05),
                origin="lower",
                extent=edges,
                cmap="gray",
                alpha=0.35,
            )
            fig.colorbar(im, ax=ax, fraction=0.046, pad=0.04, label="elevation [m]")
            ax.set_title("elevation (matplotlib's jacksboro_fault_dem)", fontsize=10)
        elif panel == "map":
            im = ax.imshow(
                a["values"].T,
                origin="lower",
                extent=cell_edges(a["values"], ext),
                cmap="YlOrBr",
                vmin=0,
                interpolation="nearest",
            )
            fig.colorbar(im, ax=ax, fraction=0.046, pad=0.04, label="traversability b")
            ax.set_title("traversability and paths", fontsize=10)
        else:
            dens = np.maximum(a[panel].T, 1e-6 * a[panel].max())
            im = ax.imshow(
                dens,
                origin="lower",
                extent=ext,
                cmap="viridis",
                norm=LogNorm(vmin=dens.max() * 1e-4, vmax=dens.max()),
            )
            fig.colorbar(im, ax=ax, fraction=0.046, pad=0.04, label="density rho (log)")
            which = "pfnav" if panel == "pfnav_density" else "authors"
            ax.set_title(f"density of {LABELS[which]}", fontsize=10)
        for key, (color, ls_, arr) in styles.items():
            if key not in rows or arr not in a:
                continue
            if panel.endswith("density") and key != panel.replace("_density", ""):
                continue
            r = rows[key]
            label = (
                f"{LABELS[key]}: {'reached' if r['success'] else 'failed'}, "
                f"∫b ds {r['traversability']:.3g}"
            )
            ax.plot(*a[arr].T, color=color, ls=ls_, lw=1.6, label=label)
        ax.plot(*rec["start"], "o", color="tab:green", ms=6, label="start")
        ax.add_patch(Circle(rec["goal"], goal_r, fill=False, lw=2, color="tab:green"))
        ax.set_xlim(ext[0], ext[1])
        ax.set_ylim(ext[2], ext[3])
        ax.set_aspect("equal")
        unit = rec["units"]
        ax.set_xlabel(f"$x_1$ [{unit}]")
        ax.set_ylabel(f"$x_2$ [{unit}]")
        if panel == "map":
            ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.13), fontsize=8, frameon=False)
    p = rows["pfnav"]
    fig.suptitle(
        f"{name}: {p['basis_shape'][0]} x {p['basis_shape'][1]} RBFs, gamma = "
        f"{p['gamma']:.3g} (smallest feasible {p['min_gamma']:.3g}), speed bound "
        f"{rec['speed']:g} {rec['units']}/s",
        fontsize=11,
    )
    return fig


def save_terrain_figure(cfg: dict, name: str, npz, json_path, out) -> None:
    from pfnav.plotting import save_figure

    save_figure(terrain_figure(cfg, name, npz, json_path), out)


def run_all(cfg: dict, results_dir, names: Sequence[str] | None = None) -> list[dict]:
    """Run every scenario whose artefacts are missing (for the notebook); return records."""
    out = []
    for name in names or [k for k in cfg if isinstance(cfg[k], dict) and "start" in cfg[k]]:
        d = Path(results_dir) / name
        npz, js = d / "plans.npz", d / "plans.json"
        if not (npz.exists() and js.exists()):
            run_scenario(cfg, name, npz, js)
        out.append(read_json(js))
    return out
