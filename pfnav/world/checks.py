"""Checks of a task's points: two finite coordinates, inside an extent, outside the obstacles.

Every planner (the planning core, the grid planners, the authors' variant) checks its start
and goal with these, so one bad point reads the same everywhere (clear :class:`InputError` s).
"""

from __future__ import annotations

import numpy as np

from pfnav.errors import InputError


def check_point(p, name: str) -> np.ndarray:
    """``p`` as a float array of shape ``(2,)``; :class:`InputError` unless two finite numbers."""
    arr = np.asarray(p, dtype=float).ravel()
    if arr.size != 2 or not np.all(np.isfinite(arr)):
        raise InputError(
            f"{name} {np.asarray(p).ravel().tolist()}; expected two finite numbers X Y"
        )
    return arr


def check_inside_extent(p: np.ndarray, name: str, extent) -> None:
    """:class:`InputError` unless the point ``p`` ``(2,)`` lies in ``extent = (x1_min, x1_max,
    x2_min, x2_max)`` (edges included)."""
    x1min, x1max, x2min, x2max = extent
    if not (x1min <= p[0] <= x1max and x2min <= p[1] <= x2max):
        raise InputError(
            f"{name} ({p[0]:g}, {p[1]:g}) lies outside the terrain's extent "
            f"[{x1min:g}, {x1max:g}] x [{x2min:g}, {x2max:g}]; expected a point inside it"
        )


def check_not_in_obstacles(p: np.ndarray, name: str, obstacles, mask_obstacle) -> None:
    """:class:`InputError` if the point ``p`` ``(2,)`` lies in a disc of ``obstacles`` or in a
    blocked cell of ``mask_obstacle`` (an :class:`pfnav.maps.grids.MaskObstacle`, or None)."""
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
