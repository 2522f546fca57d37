"""The Open Motion Planning Library (OMPL) as a baseline planner for the Dubins car.

One query plans a path of the car from a start state ``(x1, x2, heading)`` to a goal disc
(any heading) that minimises ``∫ b ds``, the line integral of the traversability map by
arc length, the same objective pfnav's paths are scored by (:mod:`pfnav.baselines.path_metrics`).

Pieces, each a registry so that a new one is one entry:

``STATE_SPACES``
    ``"dubins"``: forward motion only, turning radius ``>= r`` (``DubinsStateSpace``);
    ``"reeds_shepp"``: the same car allowed to reverse (``ReedsSheppStateSpace``). Both are
    SE(2) with the position bounded by the domain's box.
``PLANNERS``
    OMPL geometric planners by name, each flagged asymptotically optimal or not.

The validity checker is "position inside the box and outside every obstacle disc inflated
by ``obstacle_margin``"; the goal is the target disc (:class:`DiscGoal`, sampled at a fixed,
seeded set of states for the planners that grow trees from the goal); the objective is
:class:`TraversabilityObjective`.

Notes
-----
Found while building this (ompl 2.0.1 wheels): a Python subclass of
``StateCostIntegralObjective`` that overrides ``stateCost`` is accepted but the override is
never called from C++ (the path cost silently comes out as the path length, the base
class's ``stateCost = 1``). :class:`TraversabilityObjective` therefore subclasses
``OptimizationObjective`` and overrides ``motionCost``, which *is* dispatched to Python, and
integrates ``b`` along OMPL's own interpolation of the motion (trapezoid rule in arc
length). ``tests/baselines/test_planners_ompl.py`` checks that the planner's cost is ``∫ b ds``.

Time budgets are **CPU seconds** of the planning process (``time.process_time``), not
wall-clock seconds: on a loaded machine a wall-clock budget would give the planner less
computation than its nominal budget. A fixed seed fixes OMPL's random sequence, but a time
budget still makes the result depend on the machine's speed (the number of iterations in
the budget does); results are reproducible only in distribution.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from pfnav.errors import InputError
from pfnav.world.sets import Box, Disc

try:  # OMPL is needed only by this module (the dubins_planners target)
    from ompl import base as ob
    from ompl import geometric as og
    from ompl import util as ou

    OMPL_IMPORT_ERROR: ImportError | None = None
except ImportError as exc:  # pragma: no cover - exercised only where the wheel is missing
    ob = og = ou = None
    OMPL_IMPORT_ERROR = exc

#: The pinned version (environment/requirements.txt); named in the error when it is missing.
OMPL_REQUIREMENT = "ompl==2.0.1"


class OMPLUnavailableError(RuntimeError):
    """The Python package ``ompl`` cannot be imported on this platform."""


def require_ompl() -> None:
    """Raise :class:`OMPLUnavailableError` naming the package unless ``ompl`` imports."""
    if OMPL_IMPORT_ERROR is not None:
        raise OMPLUnavailableError(
            f"the OMPL baseline (target dubins_planners) needs the Python package 'ompl' "
            f"({OMPL_REQUIREMENT}, pinned in environment/requirements.txt; install it with "
            f"`pip install {OMPL_REQUIREMENT}`); importing it failed: {OMPL_IMPORT_ERROR}"
        )


_SEED: list[int] = []  # OMPL's seed is process-wide and can be set once, before any sampling


def seed_ompl(seed: int) -> None:
    """Set OMPL's process-wide random seed (once per process; the same seed again is a no-op).

    OMPL derives every sampler's generator from one global seed generator; changing the
    seed after sampling started does not make sampling deterministic, so a second,
    different seed is refused.
    """
    require_ompl()
    seed = int(seed)
    if seed < 1:
        raise InputError(f"OMPL seed {seed}; expected a positive integer (OMPL ignores 0)")
    if _SEED:
        if _SEED[0] != seed:
            raise InputError(
                f"OMPL seed {seed} requested, but this process already uses seed {_SEED[0]}; "
                "OMPL's seed is process-wide: run planners with another seed in another process"
            )
        return
    ou.RNG.setSeed(seed)
    _SEED.append(seed)


def quiet_ompl(level: str = "warn") -> None:
    """Set OMPL's log level (``"error"``, ``"warn"``, ``"info"``, ``"none"``)."""
    require_ompl()
    levels = {"error": ou.LOG_ERROR, "warn": ou.LOG_WARN, "info": ou.LOG_INFO, "none": ou.LOG_NONE}
    if level not in levels:
        raise InputError(f"OMPL log level {level!r}; expected one of {sorted(levels)}")
    ou.setLogLevel(levels[level])


# -- registries ------------------------------------------------------------------------------
def _dubins_space(turning_radius: float):
    return ob.DubinsStateSpace(turning_radius)


def _reeds_shepp_space(turning_radius: float):
    return ob.ReedsSheppStateSpace(turning_radius)


#: state-space name -> (builder(turning_radius), may reverse)
STATE_SPACES: dict[str, tuple[Callable, bool]] = {
    "dubins": (_dubins_space, False),
    "reeds_shepp": (_reeds_shepp_space, True),
}


@dataclass(frozen=True)
class PlannerSpec:
    """An OMPL geometric planner: its class name in ``ompl.geometric`` and whether it is
    asymptotically optimal (keeps improving until the budget ends) or stops at the first
    feasible path."""

    ompl_class: str
    asymptotically_optimal: bool


#: planner name -> spec
PLANNERS: dict[str, PlannerSpec] = {
    "bitstar": PlannerSpec("BITstar", True),
    "rrtstar": PlannerSpec("RRTstar", True),
    "informed_rrtstar": PlannerSpec("InformedRRTstar", True),
    "prmstar": PlannerSpec("PRMstar", True),
    "rrtconnect": PlannerSpec("RRTConnect", False),
    "rrt": PlannerSpec("RRT", False),
}


# -- traversability on a grid, for the planner's cost ----------------------------------------
class BilinearGrid:
    """``b`` sampled on a regular grid over the position box and bilinearly interpolated.

    The planner evaluates ``b`` many thousands of times per second; a grid lookup is some
    ten times cheaper than the analytic map. Paths are scored afterwards on the exact map.

    Parameters
    ----------
    b : callable
        Map of points ``(N, 2)`` (or ``(N, n)``, position first) to ``(N,)`` values.
    extent : (x1_min, x1_max, x2_min, x2_max)
    spacing : float
        Grid spacing in metres (the grid includes the extent's edges).
    """

    def __init__(self, b, extent, spacing: float):
        if not (np.isfinite(spacing) and spacing > 0):
            raise InputError(f"cost grid spacing {spacing!r}; expected a positive length (m)")
        x1min, x1max, x2min, x2max = (float(e) for e in extent)
        n1 = int(math.ceil((x1max - x1min) / spacing)) + 1
        n2 = int(math.ceil((x2max - x2min) / spacing)) + 1
        g1, g2 = np.linspace(x1min, x1max, n1), np.linspace(x2min, x2max, n2)
        pts = np.stack(np.meshgrid(g1, g2, indexing="ij"), axis=-1).reshape(-1, 2)
        self.values = np.asarray(b(pts), dtype=float).reshape(n1, n2)
        if not np.all(np.isfinite(self.values)) or self.values.min() < 0:
            raise InputError("traversability on the cost grid has negative or non-finite values")
        self.origin = np.array([x1min, x2min])
        self.step = np.array([(x1max - x1min) / (n1 - 1), (x2max - x2min) / (n2 - 1)])
        self.shape = (n1, n2)

    def __call__(self, p: np.ndarray) -> np.ndarray:
        """Values at positions ``p`` of shape ``(N, 2)`` (clipped onto the grid)."""
        u = (np.asarray(p, dtype=float)[:, :2] - self.origin) / self.step
        n1, n2 = self.shape
        u[:, 0] = np.clip(u[:, 0], 0, n1 - 1)
        u[:, 1] = np.clip(u[:, 1], 0, n2 - 1)
        i = np.minimum(u[:, 0].astype(int), n1 - 2)
        j = np.minimum(u[:, 1].astype(int), n2 - 2)
        s, t = u[:, 0] - i, u[:, 1] - j
        v = self.values
        return (
            (1 - s) * (1 - t) * v[i, j]
            + s * (1 - t) * v[i + 1, j]
            + (1 - s) * t * v[i, j + 1]
            + s * t * v[i + 1, j + 1]
        )


# -- OMPL pieces -----------------------------------------------------------------------------
def _disc_goal_class():
    class DiscGoal(ob.GoalSampleableRegion):
        """The target disc, any heading. ``distanceGoal`` is the distance to the disc;
        ``sampleGoal`` cycles through a fixed list of seeded states inside it (planners
        that connect to goal states, e.g. BIT* and RRT-Connect, use these)."""

        def __init__(self, si, disc: Disc, samples: np.ndarray):
            super().__init__(si)
            self.setThreshold(0.0)
            self.centre = (float(disc.centre[0]), float(disc.centre[1]))
            self.radius = float(disc.radius)
            self.samples = samples
            self.next = 0

        def distanceGoal(self, state):
            d = math.hypot(state.getX() - self.centre[0], state.getY() - self.centre[1])
            return max(0.0, d - self.radius)

        def sampleGoal(self, state):
            x, y, th = self.samples[self.next % len(self.samples)]
            self.next += 1
            state.setXY(float(x), float(y))
            state.setYaw(float(th))

        def maxSampleCount(self):
            return len(self.samples)

    return DiscGoal


def _objective_class():
    class TraversabilityObjective(ob.OptimizationObjective):
        """``∫ b ds`` of a motion: ``b`` at OMPL's interpolation of the motion every
        ``step`` metres or less of path length (Dubins and Reeds-Shepp interpolation is
        uniform in path length), trapezoid rule."""

        def __init__(self, si, b: BilinearGrid, step: float):
            super().__init__(si)
            self.space = si.getStateSpace()
            self.b = b
            self.step = float(step)
            self.scratch = self.space.allocState()

        def stateCost(self, state):
            return ob.Cost(float(self.b(np.array([[state.getX(), state.getY()]]))[0]))

        def motionCost(self, s1, s2):
            length = self.space.distance(s1, s2)
            n = max(1, int(math.ceil(length / self.step)))
            pts = np.empty((n + 1, 2))
            pts[0] = s1.getX(), s1.getY()
            pts[n] = s2.getX(), s2.getY()
            tmp = self.scratch
            for k in range(1, n):
                self.space.interpolate(s1, s2, k / n, tmp)
                pts[k] = tmp.getX(), tmp.getY()
            vals = self.b(pts)
            return ob.Cost(float((vals.sum() - 0.5 * (vals[0] + vals[-1])) * length / n))

    return TraversabilityObjective


# -- results ---------------------------------------------------------------------------------
@dataclass(frozen=True)
class CarPath:
    """One OMPL query.

    Attributes
    ----------
    states : ndarray, shape (K, 3)
        ``(x1, x2, heading)`` sampled along the solution about ``sample_step`` apart in
        path length (OMPL shares the count out over the solution's segments, so a step
        may be a few per cent longer), from the start to the first sample inside the target (the rest of
        the solution, inside the target where ``b = 0``, is cut off as pfnav's closed loop
        stops on entering it). ``K = 1`` (the start) when OMPL found no path at all.
    status : str
        OMPL's planner status (``"Exact solution"``, ``"Approximate solution"``, ...).
    exact : bool
        Whether OMPL reports an exact solution (a path that ends in the goal).
    cpu_seconds, wall_seconds : float
        Process CPU time and wall-clock time of the solve.
    planner_cost : float
        The planner's own cost of its (uncut) solution, ``nan`` without one.
    """

    states: np.ndarray
    status: str
    exact: bool
    cpu_seconds: float
    wall_seconds: float
    planner_cost: float


def heading_curvature(states) -> np.ndarray:
    """Curvature of each step of a sampled car path, shape ``(K - 1,)``, in 1/m.

    For consecutive samples ``(p_k, th_k)`` and ``(p_k+1, th_k+1)`` it is
    ``2 sin(|dth| / 2) / |p_k+1 - p_k|``: exactly ``1 / R`` when the step is an arc of a
    circle of radius ``R``, ``0`` on a straight step, and (Schur's comparison theorem) never
    more than the largest curvature of a curve with turning ``|dth| <= pi`` between the two
    samples. A step with no displacement but a heading change (a turn on the spot) is
    ``inf``; a step with neither is ``0``.
    """
    x = np.asarray(states, dtype=float)
    if x.ndim != 2 or x.shape[1] != 3 or x.shape[0] < 2:
        raise InputError(f"car states have shape {x.shape}; expected (K, 3) with K >= 2")
    dth = np.abs(np.angle(np.exp(1j * np.diff(x[:, 2]))))
    chord = np.linalg.norm(np.diff(x[:, :2], axis=0), axis=1)
    num = 2.0 * np.sin(dth / 2.0)
    with np.errstate(divide="ignore", invalid="ignore"):
        kappa = np.where(num > 0, num / chord, 0.0)
    return kappa


class OMPLCarPlanner:
    """A seeded OMPL planner for the car, with the estimator contract.

    Parameters
    ----------
    state_space : str
        Key of :data:`STATE_SPACES` (``"dubins"`` or ``"reeds_shepp"``).
    turning_radius : float
        Minimum turning radius, metres.
    planner : str
        Key of :data:`PLANNERS`.
    budget : float
        CPU seconds per query (an asymptotically optimal planner uses all of it; a
        feasible planner stops at its first path).
    seed : int
        OMPL's process-wide seed (:func:`seed_ompl`) and the seed of the goal samples.
    obstacle_margin : float
        Obstacle discs are inflated by this many metres in the validity checker.
    check_step : float
        Motions are checked for validity every ``check_step`` metres or less.
    cost_step : float
        The objective integrates ``b`` every ``cost_step`` metres or less.
    cost_grid_spacing : float
        Spacing of the grid ``b`` is interpolated on for the objective (:class:`BilinearGrid`).
    sample_step : float
        Spacing in path length of the returned states (about; see :class:`CarPath`).
    n_goal_samples : int
        Number of seeded goal states (uniform in the target disc, uniform heading).

    Attributes
    ----------
    domain_, target_, obstacles_ : the sets given to :meth:`fit`
    cost_map_ : BilinearGrid
    """

    def __init__(
        self,
        state_space: str = "dubins",
        turning_radius: float = 0.25,
        planner: str = "bitstar",
        budget: float = 1.0,
        seed: int = 1,
        obstacle_margin: float = 0.0,
        check_step: float = 0.05,
        cost_step: float = 0.05,
        cost_grid_spacing: float = 0.05,
        sample_step: float = 0.01,
        n_goal_samples: int = 64,
    ):
        self.state_space = state_space
        self.turning_radius = turning_radius
        self.planner = planner
        self.budget = budget
        self.seed = seed
        self.obstacle_margin = obstacle_margin
        self.check_step = check_step
        self.cost_step = cost_step
        self.cost_grid_spacing = cost_grid_spacing
        self.sample_step = sample_step
        self.n_goal_samples = n_goal_samples

    def _validate(self):
        if self.state_space not in STATE_SPACES:
            raise InputError(
                f"state_space {self.state_space!r}; expected one of {sorted(STATE_SPACES)}"
            )
        if self.planner not in PLANNERS:
            raise InputError(f"planner {self.planner!r}; expected one of {sorted(PLANNERS)}")
        for name in ("turning_radius", "budget", "check_step", "cost_step", "sample_step"):
            val = getattr(self, name)
            if not (isinstance(val, int | float) and np.isfinite(val) and val > 0):
                raise InputError(f"{name} = {val!r}; expected a positive finite number")
        if not (np.isfinite(self.obstacle_margin) and self.obstacle_margin >= 0):
            raise InputError(f"obstacle_margin = {self.obstacle_margin!r}; expected >= 0 (m)")
        if int(self.n_goal_samples) < 1:
            raise InputError(f"n_goal_samples = {self.n_goal_samples!r}; expected >= 1")

    def fit(self, domain: Box, target: Disc, obstacles: Sequence[Disc], traversability):
        """Build the OMPL problem (state space, validity checker, goal, objective).

        Parameters
        ----------
        domain : Box
            3-D state box; coordinates 0, 1 are the position, 2 the heading.
        target : Disc
            Goal region in the position plane (any heading).
        obstacles : sequence of Disc
            Inflated by ``obstacle_margin`` for the validity checker.
        traversability : callable
            ``b``: points ``(N, 2)`` -> ``(N,)`` non-negative values.
        """
        require_ompl()
        self._validate()
        if domain.dim != 3:
            raise InputError(f"the car's state box has {domain.dim} coordinates; expected 3")
        seed_ompl(self.seed)
        extent = (domain.lower[0], domain.upper[0], domain.lower[1], domain.upper[1])
        self.domain_, self.target_, self.obstacles_ = domain, target, tuple(obstacles)
        self.cost_map_ = BilinearGrid(traversability, extent, float(self.cost_grid_spacing))

        build, _ = STATE_SPACES[self.state_space]
        space = build(float(self.turning_radius))
        bounds = ob.RealVectorBounds(2)
        for i in range(2):
            bounds.setLow(i, float(domain.lower[i]))
            bounds.setHigh(i, float(domain.upper[i]))
        space.setBounds(bounds)
        ss = og.SimpleSetup(space)
        si = ss.getSpaceInformation()
        discs = [
            (float(o.centre[0]), float(o.centre[1]), (o.radius + self.obstacle_margin) ** 2)
            for o in self.obstacles_
        ]

        def valid(state) -> bool:
            if not si.satisfiesBounds(state):
                return False
            x, y = state.getX(), state.getY()
            return all((x - cx) ** 2 + (y - cy) ** 2 > r2 for cx, cy, r2 in discs)

        ss.setStateValidityChecker(valid)
        si.setStateValidityCheckingResolution(float(self.check_step) / si.getMaximumExtent())

        rng = np.random.default_rng(int(self.seed))
        n = int(self.n_goal_samples)
        pos = target.sample(n, rng)
        heading = rng.uniform(domain.lower[2], domain.upper[2], n)
        goal = _disc_goal_class()(si, target, np.column_stack([pos, heading]))
        objective = _objective_class()(si, self.cost_map_, float(self.cost_step))
        ss.setGoal(goal)
        ss.setOptimizationObjective(objective)
        # the Python objects must outlive the C++ setup that refers to them
        self._ompl = {"ss": ss, "si": si, "space": space, "goal": goal, "obj": objective}
        self._valid = valid
        return self

    def _check_start(self, start) -> np.ndarray:
        s = np.asarray(start, dtype=float)
        if s.shape != (3,) or not np.all(np.isfinite(s)):
            raise InputError(f"start {np.shape(start)} {s.tolist()}; expected (x1, x2, heading)")
        lo, hi = self.domain_.lower, self.domain_.upper
        if not (lo[0] <= s[0] <= hi[0] and lo[1] <= s[1] <= hi[1]):
            raise InputError(f"start {s.tolist()} lies outside the domain's position box")
        for o in self.obstacles_:
            if o.distance_to_centre(s[None, :2])[0] <= o.radius + self.obstacle_margin:
                raise InputError(
                    f"start {s.tolist()} lies inside the obstacle centred at "
                    f"{o.centre.tolist()} inflated to radius {o.radius + self.obstacle_margin:g}"
                )
        return s

    def plan(self, start) -> CarPath:
        """Plan from ``start = (x1, x2, heading)`` within the CPU budget."""
        if not hasattr(self, "_ompl"):
            raise InputError("OMPLCarPlanner.plan called before fit")
        s = self._check_start(start)
        o = self._ompl
        ss, si, space = o["ss"], o["si"], o["space"]
        ss.clear()
        ss.clearStartStates()
        st = space.allocState()
        st.setXY(float(s[0]), float(s[1]))
        st.setYaw(float(s[2]))
        ss.setStartState(st)
        ss.setPlanner(getattr(og, PLANNERS[self.planner].ompl_class)(si))
        t_cpu, t_wall = time.process_time(), time.perf_counter()
        deadline = t_cpu + float(self.budget)
        status = ss.solve(ob.PlannerTerminationCondition(lambda: time.process_time() >= deadline))
        cpu, wall = time.process_time() - t_cpu, time.perf_counter() - t_wall
        exact = bool(ss.haveExactSolutionPath())
        if not ss.haveSolutionPath():
            return CarPath(s[None, :].copy(), status.asString(), False, cpu, wall, math.nan)
        path = og.PathGeometric(ss.getSolutionPath())
        cost = float(path.cost(o["obj"]).value())
        path.interpolate(max(2, int(math.ceil(path.length() / float(self.sample_step))) + 1))
        states = np.array([[q.getX(), q.getY(), q.getYaw()] for q in path.getStates()])
        inside = np.flatnonzero(self.target_.contains(states))
        if inside.size:
            states = states[: inside[0] + 1]
        return CarPath(states, status.asString(), exact, cpu, wall, cost)
