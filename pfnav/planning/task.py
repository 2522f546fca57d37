"""A plan's task and scene: :class:`PlanTask` (the checked map, start, goal and obstacles in
file units) and :class:`PlanScene` (the task in the planning frame at one resolution), and
:func:`model_key` (what a learned model depends on)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pfnav.errors import InputError
from pfnav.learning.basis import GaussianRBFGrid
from pfnav.maps.grids import MaskObstacle, check_extent
from pfnav.planning.results import PlanningFrame
from pfnav.planning.settings import PlanSettings
from pfnav.world.checks import check_inside_extent, check_not_in_obstacles, check_point
from pfnav.world.terrain import check_traversability_values


@dataclass(frozen=True)
class PlanTask:
    """A checked task in file units: the map, start, goal, obstacles and headings."""

    values: np.ndarray
    extent: tuple
    start: np.ndarray
    goal: np.ndarray
    obstacles: tuple
    obstacle_mask: np.ndarray | None
    mask_label: str
    start_heading: float | None
    goal_heading: float | None

    @classmethod
    def make(
        cls,
        values,
        extent,
        start,
        goal,
        obstacles=(),
        obstacle_mask=None,
        mask_label="cell of the obstacle mask",
        start_heading=None,
        goal_heading=None,
    ) -> PlanTask:
        """Check every input (:class:`InputError` naming the value and what was expected)."""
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
                    f"obstacle mask has shape {obstacle_mask.shape} and dtype "
                    f"{obstacle_mask.dtype}; expected a boolean array of shape {values.shape}"
                )
            mask_obs = MaskObstacle(obstacle_mask, extent, mask_label)
        for p, name in ((start, "start"), (goal, "goal")):
            check_inside_extent(p, name, extent)
            check_not_in_obstacles(p, name, obstacles, mask_obs)
        return cls(
            values, extent, start, goal, obstacles, obstacle_mask, mask_label,
            start_heading, goal_heading,
        )  # fmt: skip

    @property
    def widths(self) -> tuple[float, float]:
        return (self.extent[1] - self.extent[0], self.extent[3] - self.extent[2])

    @property
    def cell(self) -> tuple[float, float]:
        """The map's cell sizes (file units)."""
        w, n = self.widths, self.values.shape
        return (w[0] / (n[0] - 1), w[1] / (n[1] - 1))


@dataclass(frozen=True)
class PlanScene:
    """A task in the planning frame at one resolution: what the program is built from."""

    task: PlanTask
    frame: PlanningFrame
    vehicle: object
    basis: GaussianRBFGrid
    resolution: str
    goal_radius: float
    start_radius: float
    target: object
    sink_margin: float
    obstacles: list
    blocked: np.ndarray
    b_frame: object
    b_program: object
    quadrature: int
    #: the grid is solved only in a corridor round the reference path (``--rbf auto`` beyond
    #: the budget); ``corridor_mask`` (P,) once the path is known
    corridor: bool = False
    corridor_mask: np.ndarray | None = None

    @property
    def spacing(self) -> float:
        return float(self.basis.spacing[:2].max())


def model_key(basis: GaussianRBFGrid, settings: PlanSettings, method: str) -> tuple:
    """What a learned model depends on: the vehicle, the basis, the data and the backend."""
    s = settings
    return (
        s.vehicle, method, tuple(basis.shape), tuple(basis.domain.lower.round(12)),
        tuple(basis.domain.upper.round(12)), s.sigma_factor, s.cutoff, s.samples_per_rbf,
        s.seed, s.dt, s.regularization, s.drop_tolerance, s.chain_bandwidth, s.chain_stencil,
    )  # fmt: skip
