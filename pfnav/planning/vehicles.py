"""The vehicles a plan is for (:data:`VEHICLES`): the point robot and the Dubins car.

A vehicle says what the plan's program and closed loop need of it: its dynamics, its
state domain and basis shape, its control bounds in the planning frame, h0 and the target
(with headings for the car), the closed loop's starts, the candidate controls of the
value feedback, and its defaults (operator backend, the budget's factor).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from pfnav.control.feedback import candidate_controls
from pfnav.errors import InputError
from pfnav.world.dynamics import DubinsCar, SingleIntegrator
from pfnav.world.sets import Box, Disc, initial_density

if TYPE_CHECKING:
    from pfnav.planning.results import PlanningFrame
    from pfnav.planning.settings import PlanSettings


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
    # the suite's winner; the value feedback does not stall where the optimum splits
    default_operators = "upwind"
    #: --gamma auto: 1.01 x the smallest feasible gamma (the scale sweep's measurement: 1.05
    #: left the closed loop 5.1 % above fast marching, 1.01 1.6 %)
    default_gamma_factor = 1.01
    #: --gamma-per auto: the paper's E[∫ b dt] (at full speed ∫ b ds / --speed already)
    default_gamma_per = "time"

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

    def speed_bound(self) -> float | None:
        """``|u|_2 <= 1`` in the frame (``settings.isotropic_speed``), or None."""
        return 1.0 if self.s.isotropic_speed else None

    def curvature(self) -> float | None:
        return None

    def candidates(self) -> np.ndarray:
        """Candidate controls of the value feedback (frame units), shape ``(C, 2)``."""
        return candidate_controls(self.control_bound(), self.speed_bound(), self.curvature())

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

    #: --gamma auto's factor over the smallest feasible gamma, 1.01 as the point's. The
    #: forward-only car: measured on the suite's car scenarios at 25 x 25 x 8, median 1.07 x
    #: fast marching on the dev seeds with 1.01, 1.11 with Clarabel and 1.2. The car that
    #: backs up, with the gamma row per distance (:attr:`default_gamma_per`), on the pipeline
    #: suite's car (15 x 15 x 8, 50 starts per world; dev 0-19 / held-out 1000-1009): 997 /
    #: 1000 and 498 / 500 reached, 0 collided, median 1.091 / 1.067 x fast marching; with 1.2
    #: 999 / 1000 and 500 / 500, 1.134 / 1.153. Per time: 1.01 962 / 1000 (seed 5 12 / 50)
    #: and 500 / 500, 1.098 / 1.097; 1.2 (the default until 2026-12-24) 1000 / 1000 and 500 /
    #: 500, 1.132 / 1.146
    default_gamma_factor = 1.01

    @property
    def default_gamma_per(self) -> str:
        """--gamma-per auto: per distance for the car that backs up (the suite's measurement
        at :attr:`default_gamma_factor`; per time a turn on the spot, which moves no
        distance, costs as much b as a second of driving), per time for the forward-only car
        (not measured per distance) and under noise (the distance row is refused there)."""
        s = self.s
        backs_up = s.reverse and s.turning_radius is None
        noisy = s.noise > 0 or s.collision_probability is not None
        return "distance" if backs_up and not noisy else "time"

    def speed_bound(self) -> float | None:
        return None  # u1 is the speed already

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
        for name, h in (("start", start_heading), ("goal", goal_heading)):
            if h is not None and not np.isfinite(h):
                raise InputError(f"{name} heading {h!r}; expected a finite angle in degrees")

    def dynamics(self):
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
