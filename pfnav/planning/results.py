"""What a plan returns: :class:`TerrainPlan` (frozen, file units), the
:class:`PlanningFrame` it was solved in, and :class:`PlanContext`, which turns a closed-loop
run into a plan.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from pfnav.baselines.grid_planners import PlannedPath
from pfnav.baselines.path_metrics import line_integral, path_length
from pfnav.learning.basis import GaussianRBFGrid
from pfnav.program.gamma_row import simulated_row
from pfnav.program.problem import NavigationSolution
from pfnav.world.terrain import GridTraversability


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
    predicted_traversability : float or None  the gamma row's left-hand side ``d2 v``
                                   (b x seconds; pfnav only): E[∫ b dt], or per distance
                                   E[∫ b ds] / v_ref + time_weight E[∫ b dt] (:attr:`gamma_row`)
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
    baseline : PlannedPath or None  the reference path (``settings.baseline``)
    baseline_traversability : float or None
        ``∫ b ds`` of the baseline's path on the same map and by the same metric
    feedback : callable            the closed loop's law (frame coordinates)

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
    baseline: PlannedPath | None = field(default=None, repr=False)
    baseline_traversability: float | None = None
    feedback: object = field(default=None, repr=False)
    #: what :meth:`pfnav.planning.Planner.replan` starts from (:class:`pfnav.planning.update.PlanState`;
    #: None where the plan cannot be updated)
    state: object = field(default=None, repr=False, compare=False)
    #: the updates this plan came from, oldest first (:func:`pfnav.planning.update.replan`):
    #: what changed, seconds, warm-start iterations
    updates: tuple = ()
    #: the forward-only car's loss budgets, relative to the smallest-gamma point's loss
    #: (:func:`pfnav.program.budget.relative_loss_budgets`); None elsewhere
    losses: dict | None = None

    @property
    def success(self) -> bool:
        return bool(self.reached and not self.collided)

    @property
    def baseline_ratio(self) -> float | None:
        """``∫ b ds`` of the plan over the baseline's (None without a baseline path)."""
        ref = self.baseline_traversability
        return None if not ref else float(self.traversability / ref)

    @property
    def gamma_row(self) -> dict:
        """What the gamma row charges (:func:`pfnav.program.gamma_row.row_settings`), in
        file units: ``traversability_per`` and, per distance, ``reference_speed`` (file
        units per second: the frame's speed control bound times the frame's speed) and
        ``time_weight``."""
        row = dict(self.solution.gamma_row)
        if row.get("reference_speed") is not None:
            row["reference_speed"] = float(row["reference_speed"]) * self.frame.speed
        return row

    @property
    def traversability_row(self) -> float:
        """The gamma row's quantity along the path (b x seconds), the closed loop's
        counterpart of ``predicted_traversability``: ``∫ b dt`` (time), or ``∫ b ds /
        v_ref + time_weight ∫ b dt`` (distance)."""
        row = simulated_row(self.gamma_row, [self.traversability_dt], [self.traversability])
        return float(row[0])

    @property
    def certificate(self) -> dict:
        """The solver's optimality certificate (policy iteration: multiplier, dual bound,
        gap, Bellman residual; empty for Clarabel)."""
        return dict(self.solution.certificate)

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
            # which row gamma, min_gamma and predicted_traversability are, and its value
            # along the path
            "gamma_row": self.gamma_row,
            "traversability_row": self.traversability_row,
            "gamma": self.gamma,
            "min_gamma": self.min_gamma,
            "solver_status": self.solver_status,
            "solver": self.solution.solver,
            "obstacle_mass": self.solution.obstacle_mass,
            # the mass the chain absorbs in the (inflated) obstacles and across the faces:
            # with --noise, the predicted collision and exit probabilities
            "predicted_collision_probability": self.solution.collision_mass,
            "predicted_exit_probability": self.solution.leak_mass,
            "losses": self.losses,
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
            "baseline_traversability": self.baseline_traversability,
            "baseline_ratio": self.baseline_ratio,
            "certificate": self.certificate,
            **({"updates": [dict(u) for u in self.updates]} if self.updates else {}),
        }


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
