"""Driving into a map known only near the vehicle: the sensor model and the drive loops.

The sensor (:class:`Sensor`): the vehicle knows b, and the obstacle cells, on every cell
whose centre has been within ``radius`` of its position (the map as seen so far, kept);
everywhere else it assumes b equal to a prior value (``"optimistic"``: low, the unknown is
cheap; ``"pessimistic"``: high) and no obstacle.

The drive (:func:`drive`): a plan on what was seen at the start, then every ``period``
seconds of driving the vehicle senses along the stretch it drove and, where the map it
knows changed (or the plan's simulated horizon ran out), plans again from where it stands:
by :meth:`pfnav.planning.Planner.replan` (warm-started, the operators reused) for a plan
solved by policy iteration (the point), and by :meth:`Planner.plan` on the model learnt by
the first plan for the others (the car, whose program Clarabel solves: nothing to
warm-start). Between plans the vehicle follows the plan's feedback; the dynamics are the
plan's own, without noise, so the stretch driven is the plan's closed loop from that point
(:attr:`TerrainPlan.path`), cut at the end of the period. A plan's closed loop is simulated
for ``horizon`` seconds only (``settings.t_max_factor``); ``horizon=None`` simulates it to
the goal.

The baseline (:func:`drive_fast_marching`): the same sensor and period, each plan the
fast-marching optimum of ∫ b ds on the map as seen (:func:`pfnav.baselines.fast_marching.pooled_fast_marching`,
from scratch), followed at the vehicle's speed along the path as a point (the car's turns
are not modelled: a lower bound on what a car following the path would pay).

Every drive is scored on the true map (:func:`pfnav.baselines.path_metrics.line_integral`) and
checked against the true obstacles.
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
from scipy.ndimage import binary_dilation

from pfnav.baselines.fast_marching import pooled_fast_marching
from pfnav.baselines.path_metrics import line_integral, path_length
from pfnav.errors import InfeasibleProblemError, InputError
from pfnav.maps.grids import check_extent, obstacle_cells
from pfnav.planning.vehicles import wrap_angle
from pfnav.world.terrain import GridTraversability, check_traversability_values, grid_axes

#: the sensor's prior names
PRIORS = ("optimistic", "pessimistic")
#: how a drive ends
OUTCOMES = ("reached", "collided", "left_map", "time_limit", "plan_failed")


def _positive(name: str, value, allow_zero: bool = False) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError):
        v = math.nan
    ok = math.isfinite(v) and (v >= 0 if allow_zero else v > 0)
    if isinstance(value, bool) or not ok:
        kind = "a number >= 0" if allow_zero else "a positive number"
        raise InputError(f"{name} {value!r}; expected {kind}")
    return v


@dataclass(frozen=True)
class Sensor:
    """b and the obstacle cells known within ``radius`` of every position driven through.

    Parameters
    ----------
    radius : float >= 0
        Sensor radius, map units (0: only cells whose centre the vehicle passes exactly).
    prior : {"optimistic", "pessimistic"}
        Which of ``prior_values`` unseen cells take.
    prior_value : float >= 0
        b of every unseen cell.
    """

    radius: float
    prior: str
    prior_value: float

    def __post_init__(self):
        object.__setattr__(self, "radius", _positive("sensor radius", self.radius, True))
        if self.prior not in PRIORS:
            raise InputError(f"prior {self.prior!r}; expected one of {list(PRIORS)}")
        object.__setattr__(self, "prior_value", _positive("prior value", self.prior_value, True))

    @classmethod
    def from_config(cls, radius, prior: str, prior_values: dict) -> Sensor:
        """The sensor of a config: ``prior`` names the entry of ``prior_values`` (b of the
        unseen cells, by prior name)."""
        if prior not in PRIORS:
            raise InputError(f"prior {prior!r}; expected one of {list(PRIORS)}")
        if prior not in prior_values:
            raise InputError(
                f"prior {prior!r} has no value in prior_values {dict(prior_values)!r}; expected "
                f"a value for each of {list(PRIORS)}"
            )
        return cls(radius, prior, prior_values[prior])

    def see(self, axes, points, seen: np.ndarray | None = None) -> np.ndarray:
        """The cells seen from ``points`` (``(K, 2)``, map units) added to ``seen``.

        Parameters
        ----------
        axes : (ndarray (n1,), ndarray (n2,))  cell-centre coordinates (:func:`grid_axes`)
        points : array (K, 2)
        seen : ndarray (n1, n2) of bool, optional   cells seen before (not changed)

        Returns
        -------
        ndarray (n1, n2) of bool
            ``seen`` or every cell whose centre is within ``radius`` of a point.
        """
        a1, a2 = axes
        out = np.zeros((a1.size, a2.size), bool) if seen is None else seen.copy()
        r = self.radius
        for p in np.atleast_2d(np.asarray(points, dtype=float)):
            i = slice(np.searchsorted(a1, p[0] - r), np.searchsorted(a1, p[0] + r, side="right"))
            j = slice(np.searchsorted(a2, p[1] - r), np.searchsorted(a2, p[1] + r, side="right"))
            d1, d2 = a1[i] - p[0], a2[j] - p[1]
            out[i, j] |= d1[:, None] ** 2 + d2[None, :] ** 2 <= r * r
        return out

    def belief(self, values: np.ndarray, seen: np.ndarray) -> np.ndarray:
        """b as known: ``values`` on the seen cells, ``prior_value`` elsewhere (same shape)."""
        return np.where(seen, values, self.prior_value)


def sensing_points(path, spacing: float) -> np.ndarray:
    """Points along ``path`` ``(K, 2)`` at most ``spacing`` apart (its vertices included),
    where the sensor looks while driving it."""
    path = np.atleast_2d(np.asarray(path, dtype=float))[:, :2]
    if len(path) < 2:
        return path
    seg = np.linalg.norm(np.diff(path, axis=0), axis=1)
    arc = np.concatenate([[0.0], np.cumsum(seg)])
    s = np.union1d(np.arange(0.0, arc[-1], max(spacing, 1e-12)), arc)
    return np.column_stack([np.interp(s, arc, path[:, k]) for k in range(2)])


@dataclass(frozen=True)
class DrivePlan:
    """One plan of a drive.

    Attributes
    ----------
    time : float             drive seconds when it was made
    start : ndarray (n,)     the state it was made from (``x, y`` or ``x, y, heading``)
    path : ndarray (K, 2)    its predicted path (the simulated horizon)
    seconds : float          wall seconds of the plan (an update's: the whole replan)
    kind : str               ``"first"``, ``"update"`` (warm-started replan) or ``"plan"``
                             (a plan on the first plan's model)
    new_cells : int          cells seen since the plan before (0 for the first)
    """

    time: float
    start: np.ndarray
    path: np.ndarray
    seconds: float
    kind: str
    new_cells: int


@dataclass(frozen=True)
class DriveResult:
    """A drive (map units, seconds).

    Attributes
    ----------
    method : str                 ``"pfnav"`` or ``"fast_marching"``
    t : ndarray (K,)             drive time of each track sample
    track : ndarray (K, 2)       positions driven
    headings : ndarray (K,) or None   the car's heading (rad); None for a point
    outcome : str                one of :data:`OUTCOMES`
    message : str                why a drive that did not reach ended
    time, length, traversability : float
        drive seconds, arc length and ``∫ b ds`` of the track on the true map
    plans : tuple of DrivePlan
    n_periods : int              sensing steps driven: ``ceil(time / period)``
    period : float
    seen : ndarray (n1, n2) of bool   cells seen by the end
    """

    method: str
    t: np.ndarray
    track: np.ndarray
    headings: np.ndarray | None
    outcome: str
    message: str
    time: float
    length: float
    traversability: float
    plans: tuple
    n_periods: int
    period: float
    seen: np.ndarray

    @property
    def reached(self) -> bool:
        return self.outcome == "reached"

    @property
    def collided(self) -> bool:
        return self.outcome == "collided"

    @property
    def update_seconds(self) -> np.ndarray:
        """Wall seconds of every plan after the first, shape ``(len(plans) - 1,)``."""
        return np.array([p.seconds for p in self.plans[1:]], dtype=float)

    def record(self) -> dict:
        """The drive's numbers (no arrays)."""
        up = self.update_seconds
        return {
            "method": self.method,
            "outcome": self.outcome,
            "message": self.message,
            "reached": self.reached,
            "collided": self.collided,
            "time": self.time,
            "length": self.length,
            "traversability": self.traversability,
            "n_plans": len(self.plans),
            "n_updates": len(self.plans) - 1,
            "n_periods": self.n_periods,
            "first_plan_seconds": self.plans[0].seconds if self.plans else math.nan,
            "update_seconds_median": float(np.median(up)) if up.size else math.nan,
            "update_seconds_max": float(up.max()) if up.size else math.nan,
            "update_seconds": [float(s) for s in up],
        }


@dataclass(frozen=True)
class _Prediction:
    """A plan's predicted motion: times from its start ``(K,)``, states ``(K, n)``, and
    how its simulation ended (``"reached"``, ``"collided"``, ``"left"`` or ``"open"``:
    still driving at the horizon)."""

    t: np.ndarray
    states: np.ndarray
    end: str


def _cut(pred: _Prediction, t0: float, t1: float) -> tuple[np.ndarray, np.ndarray, bool]:
    """The prediction's samples in ``(t0, t1]`` with the state at ``t1`` interpolated
    (headings unwrapped); ``(times, states, ended)``, ``ended``: its simulation ends in it."""
    t, x = pred.t, pred.states
    if t1 >= t[-1]:
        keep = t > t0
        return t[keep], x[keep], True
    keep = (t > t0) & (t < t1)
    cols = []
    for k in range(x.shape[1]):
        col = np.unwrap(x[:, k]) if k == 2 else x[:, k]
        cols.append(np.interp(t1, t, col))
    end = np.array(cols)
    if x.shape[1] > 2:
        end[2] = wrap_angle(end[2])
    return np.append(t[keep], t1), np.vstack([x[keep], end]), False


class _Truth:
    """The true map and obstacles: collisions and the score."""

    def __init__(self, values, extent, obstacles, obstacle_mask):
        self.values = check_traversability_values(values)
        self.extent = check_extent(extent)
        self.axes = grid_axes(self.values.shape, self.extent)
        self.obstacles = tuple(obstacles)
        self.mask = obstacle_cells(self.values.shape, self.extent, self.obstacles, obstacle_mask)
        self.b = GridTraversability(self.values, self.extent)

    def collides(self, points) -> bool:
        """Whether a point lies in an obstacle disc or on a cell of the obstacle mask."""
        p = np.atleast_2d(points)[:, :2]
        for o in self.obstacles:
            if np.any(o.contains(p)):
                return True
        if not self.mask.any():
            return False
        a1, a2 = self.axes
        i = np.clip(np.rint((p[:, 0] - a1[0]) / (a1[1] - a1[0])).astype(int), 0, a1.size - 1)
        j = np.clip(np.rint((p[:, 1] - a2[0]) / (a2[1] - a2[0])).astype(int), 0, a2.size - 1)
        return bool(self.mask[i, j].any())

    def cost(self, track) -> float:
        return line_integral(track, self.b) if len(track) > 1 else 0.0


def _loop(truth, sensor, start, goal, goal_radius, period, t_max, first, update, method, say):
    """The drive loop shared by both methods (module docstring).

    ``first(belief, mask) -> (prediction, seconds, kind)`` plans from the start;
    ``update(belief, mask, changed, state, t_left) -> (...)`` plans again from ``state``
    (``changed``: cells whose belief changed, or None when only the horizon ran out).
    """
    period, t_max = _positive("replanning period T", period), _positive("t_max", t_max)
    axes = truth.axes
    cell = min(axes[0][1] - axes[0][0], axes[1][1] - axes[1][0])
    state = np.asarray(start, dtype=float)
    seen = sensor.see(axes, state[None, :2])
    plans, ts, xs = [], [0.0], [state]
    outcome, message, t_now = None, "", 0.0

    def belief():
        return sensor.belief(truth.values, seen), truth.mask & seen

    def make(fn, *args, new_cells=0):
        b, m = belief()
        try:
            pred, seconds, kind = fn(b, m, *args)
        except (InputError, InfeasibleProblemError) as err:
            return None, f"{type(err).__name__}: {err}"
        plans.append(DrivePlan(t_now, state.copy(), pred.states[:, :2], seconds, kind, new_cells))
        say(f"{method} t = {t_now:.1f} s: {kind} plan in {seconds:.3f} s ({new_cells} new cells)")
        return pred, ""

    pred, message = make(first)
    if pred is not None and pred.states.shape[1] > state.size:  # the plan chose the heading
        state = pred.states[0].copy()
        xs[0] = state
    t_plan = 0.0  # drive time at which the current prediction starts
    while pred is not None:
        t_end = min(t_now + period, t_max)
        seg_t, seg_x, ended = _cut(pred, t_now - t_plan, t_end - t_plan)
        seg_t = seg_t + t_plan
        if len(seg_t):
            ts.extend(seg_t.tolist())
            xs.extend(seg_x)
            state, t_now = seg_x[-1].copy(), float(seg_t[-1])
        if len(seg_t) and truth.collides(seg_x):
            outcome, message = "collided", "the track entered a true obstacle"
            break
        if np.hypot(*(state[:2] - goal)) <= goal_radius:  # the cut's end in the goal disc
            outcome = "reached"
            break
        horizon_out = ended and pred.end == "open"  # the simulated horizon, not the drive, ended
        if ended and not horizon_out:
            outcome = {"reached": "reached", "collided": "collided", "left": "left_map"}[pred.end]
            message = {
                "reached": "",
                "collided": "the plan's closed loop entered an obstacle it knew",
                "left": "the plan's closed loop left the map",
            }[pred.end]
            break
        if t_now >= t_max - 1e-12:
            outcome, message = "time_limit", f"not at the goal after t_max = {t_max:g} s"
            break
        before = seen
        seen = sensor.see(axes, sensing_points(seg_x[:, :2], 0.5 * cell), seen)
        new = seen & ~before
        b_old = sensor.belief(truth.values, before)
        changed = new & ((truth.values != b_old) | truth.mask)
        horizon_out |= pred.end == "open" and t_now + period - t_plan > pred.t[-1] + 1e-12
        if not changed.any() and not horizon_out:
            continue
        pred, message = make(
            update, changed if changed.any() else None, state, t_max - t_now,
            new_cells=int(new.sum()),
        )  # fmt: skip
        t_plan = t_now
    if outcome is None:
        outcome = "plan_failed"
    t = np.array(ts)
    x = np.array(xs)
    return DriveResult(
        method=method, t=t, track=x[:, :2], headings=x[:, 2] if x.shape[1] > 2 else None,
        outcome=outcome, message=message, time=float(t[-1]),
        length=path_length(x[:, :2]) if len(x) > 1 else 0.0,
        traversability=truth.cost(x[:, :2]), plans=tuple(plans),
        n_periods=int(math.ceil(t[-1] / period - 1e-9)), period=period, seen=seen,
    )  # fmt: skip


def _window(changed: np.ndarray) -> tuple[int, int, int, int]:
    """The bounding box ``(i0, i1, j0, j1)`` of the True cells."""
    i = np.flatnonzero(changed.any(axis=1))
    j = np.flatnonzero(changed.any(axis=0))
    return int(i[0]), int(i[-1]) + 1, int(j[0]), int(j[-1]) + 1


def _plan_prediction(plan) -> _Prediction:
    states = plan.path if plan.headings is None else np.column_stack([plan.path, plan.headings])
    end = "reached" if plan.reached else "collided" if plan.collided else "left" if plan.left_domain else "open"  # fmt: skip
    return _Prediction(np.asarray(plan.t, dtype=float), np.asarray(states, dtype=float), end)


def drive(
    planner,
    values,
    extent,
    start,
    goal,
    *,
    goal_radius: float,
    sensor: Sensor,
    period: float,
    t_max: float,
    horizon: float | None = None,
    obstacles: Sequence = (),
    obstacle_mask=None,
    start_heading: float | None = None,
    log: Callable[[str], None] | None = None,
) -> DriveResult:
    """Drive ``planner``'s vehicle from ``start`` to the goal disc on a map it senses.

    Parameters
    ----------
    planner : pfnav.planning.Planner
        Its settings plan every stretch (``n_rbf`` is pinned to the first plan's, and its
        learnt models are shared); ``t_max_factor`` is replaced by ``horizon``.
    values : array (n1, n2)
        The true b on the cells (axis 0 along x1) over ``extent``.
    extent : (x1_min, x1_max, x2_min, x2_max)
    start, goal : array (2,)
    goal_radius : float
    sensor : Sensor
    period : float > 0
        Seconds of driving between two sensings (T).
    t_max : float > 0
        Seconds of driving before the drive is given up (outcome ``"time_limit"``).
    horizon : float or None
        Seconds of each plan's simulated closed loop (>= ``period``; None: to the goal).
    obstacles : sequence of Disc
        The true obstacle discs; with ``obstacle_mask`` (bool ``(n1, n2)``) the true
        obstacle cells, which the vehicle knows once seen.
    start_heading : float or None
        The car's heading at the start, degrees (None: the first plan picks it).

    Returns
    -------
    DriveResult
    """
    from pfnav.planning.planner import Planner

    truth = _Truth(values, extent, obstacles, obstacle_mask)
    period = _positive("replanning period T", period)
    e = truth.extent
    s = planner.settings
    if horizon is not None:
        horizon = _positive("horizon", horizon)
        if horizon < period:
            raise InputError(
                f"horizon {horizon:g} s; expected at least the period T = {period:g} s"
            )
        # the closed loop's limit is t_max_factor x (w1 + w2) / speed seconds
        s = dataclasses.replace(s, t_max_factor=horizon * s.speed / (e[1] - e[0] + e[3] - e[2]))
    base = Planner(s)._share(planner)
    pinned = []
    say = log or (lambda msg: None)
    goal = np.asarray(goal, dtype=float)
    start = np.asarray(start, dtype=float)
    if start_heading is not None:
        start = np.append(start, math.radians(float(start_heading)))

    # a car with a free start heading: its first plan picks the heading whose closed loop
    # reaches fastest (one run per heading centre), which a run cut at the horizon cannot
    # tell: that plan's closed loops run to the goal
    opener = planner if start_heading is None and s.vehicle == "dubins" else base

    def first(b, mask):
        t0 = time.perf_counter()
        plan = opener.plan(
            b, e, start[:2], goal, goal_radius=goal_radius, obstacle_mask=mask,
            start_heading=start_heading,
        )  # fmt: skip
        n = max(plan.basis_shape[:2])
        settings = dataclasses.replace(
            base.settings, n_rbf=n, goal_radius=plan.goal_radius, start_radius=plan.start_radius
        )
        pinned.append([Planner(settings)._share(base), plan])
        return _plan_prediction(plan), time.perf_counter() - t0, "first"

    def update(b, mask, changed, state, t_left):
        p, last = pinned[0]
        t0 = time.perf_counter()
        heading = None if len(state) < 3 else math.degrees(float(state[2]))
        if last.state is not None:  # policy iteration: warm-started
            change = {"start": tuple(float(v) for v in state[:2]), "start_heading": heading}
            if changed is not None:
                i0, i1, j0, j1 = _window(changed)
                change.update(
                    window=(i0, i1, j0, j1),
                    values=b[i0:i1, j0:j1],
                    obstacle_mask=mask[i0:i1, j0:j1],
                )
            plan, kind = p.replan(last, **change), "update"
        else:
            plan = p.plan(b, e, state[:2], goal, obstacle_mask=mask, start_heading=heading)
            kind = "plan"
        pinned[0][1] = plan
        return _plan_prediction(plan), time.perf_counter() - t0, kind

    return _loop(
        truth, sensor, start, goal, goal_radius, period, t_max, first, update, "pfnav", say
    )


def drive_fast_marching(
    values,
    extent,
    start,
    goal,
    *,
    goal_radius: float,
    sensor: Sensor,
    period: float,
    t_max: float,
    speed: float,
    obstacles: Sequence = (),
    obstacle_mask=None,
    max_side: int = 1000,
    clearance: float = 0.0,
    log: Callable[[str], None] | None = None,
) -> DriveResult:
    """The baseline drive: fast marching from scratch on the map as seen, every period.

    Parameters as :func:`drive`; ``speed``: the point's speed along the path (map units per
    second); ``max_side``: :func:`pfnav.baselines.fast_marching.pooled_fast_marching`'s grid limit;
    ``clearance``: the known obstacle cells are grown by this distance (map units) before
    each search (an optimal path hugs the blocked cells, whose centres lie inside the
    obstacle: without a clearance it cuts into the obstacle between them).
    Returns a :class:`DriveResult` (``method="fast_marching"``, no headings).
    """
    truth = _Truth(values, extent, obstacles, obstacle_mask)
    speed = _positive("speed", speed)
    clearance = _positive("clearance", clearance, allow_zero=True)
    goal = np.asarray(goal, dtype=float)
    a1, a2 = truth.axes
    h1, h2 = a1[1] - a1[0], a2[1] - a2[0]
    n1, n2 = int(clearance // h1), int(clearance // h2)
    d1, d2 = np.meshgrid(h1 * np.arange(-n1, n1 + 1), h2 * np.arange(-n2, n2 + 1), indexing="ij")
    grow = d1**2 + d2**2 <= clearance**2

    def search(b, mask, at):
        t0 = time.perf_counter()
        if grow.size > 1 and mask.any():
            # the grown cells, but not those within the clearance of where the vehicle stands
            # (a cell seen now may grow over it): it leaves them on the shortest way out
            near = Sensor(clearance, "optimistic", 0.0).see(truth.axes, np.asarray(at)[None, :2])
            mask = mask | (binary_dilation(mask, structure=grow) & ~near)
        found = pooled_fast_marching(
            b, truth.extent, at[:2], goal, goal_radius, blocked=mask, max_side=int(max_side)
        )
        path = found.path
        arc = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(path, axis=0), axis=1))])
        end = "reached" if found.reached else "open"
        if not found.reached:
            raise InputError(f"fast marching found no path to the goal ({found.message})")
        return _Prediction(arc / speed, path, end), time.perf_counter() - t0

    def first(b, mask):
        pred, seconds = search(b, mask, np.asarray(start, dtype=float))
        return pred, seconds, "first"

    def update(b, mask, changed, state, t_left):
        pred, seconds = search(b, mask, state)
        return pred, seconds, "plan"

    return _loop(
        truth, sensor, np.asarray(start, dtype=float)[:2], goal, goal_radius, period, t_max,
        first, update, "fast_marching", log or (lambda msg: None),
    )  # fmt: skip
