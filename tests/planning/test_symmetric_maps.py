"""Maps symmetric about the start-goal line must still be planned to the goal (issue 20).

On such a map the optimal density splits evenly between two mirror-image routes, and the
ratio feedback's net flux where they part can cancel: with the chain backend the closed
loop once stalled 0.5 m from the start on ``tests/cli/test_cli.py``'s elevation map (the
``test_npz_elevation_with_its_own_extent`` case, symmetric about its start-goal
diagonal). Each map here is planned by :func:`pfnav.planning.plan_to_goal` with the
default settings (only the task: the goal radius where the map needs one) and again with
the upwind Markov chain (``operators="upwind"``); the closed loop must reach the goal
without a collision and stay off the obstacle.

Every map is symmetric on its cells to rounding (checked: 2e-10 for the elevation map's
slope and roughness, exact for the others), so a planner cannot be lucky through an
asymmetry of the map itself. The elevation case is also run at the resolution of
``test_cli.py`` (``--rbf 10``), where the chain's closed loop stalled.
"""

import numpy as np
import pytest

from pfnav.maps.grids import traversability_from_elevation
from pfnav.planning import PlanSettings, plan_to_goal
from pfnav.world.sets import Disc

N = 40  # cells a side of the new maps (10 m: 0.26 m cells)
EXTENT = (0.0, 10.0, 0.0, 10.0)
CENTRE = np.array([5.0, 5.0])
HALF = 3.5  # start and goal 3.5 m either side of the centre, on the line


def elevation_map():
    """tests/cli/test_cli.py's elevation case: a 16 x 16 DEM on [0, 6]^2 with one hill at the
    centre, start (1, 1) and goal (5, 5) on the diagonal, goal radius 1.2; b from the
    CLI's default weights (elevation, slope, roughness)."""
    a = np.linspace(0, 6, 16)
    x1, x2 = np.meshgrid(a, a, indexing="ij")
    elevation = 300 + 80 * np.exp(-((x1 - 3) ** 2 + (x2 - 3) ** 2) / 1.5)
    extent = (0.0, 6.0, 0.0, 6.0)
    return {
        "values": traversability_from_elevation(elevation, extent),
        "extent": extent,
        "start": (1.0, 1.0),
        "goal": (5.0, 5.0),
        "settings": {"goal_radius": 1.2},
        "mirror": lambda v: v.T,  # about the diagonal x1 = x2
    }


# The other maps are functions b(u, |w|) of line coordinates: u along the start-goal line
# from the map's centre (start at u = -3.5, goal at u = +3.5), w across it. "horizontal":
# the line x2 = 5; "diagonal": the line x1 = x2 (as in the elevation case), where
# u = (x1 + x2 - 10) / sqrt 2 and |w| = |x2 - x1| / sqrt 2 are exactly mirror-symmetric.
LINES = {
    "horizontal": (np.array([1.0, 0.0]), lambda v: v[:, ::-1]),
    "diagonal": (np.array([1.0, 1.0]) / np.sqrt(2.0), lambda v: v.T),
}


def _line_coordinates(line):
    a = np.linspace(EXTENT[0], EXTENT[1], N)
    x1, x2 = np.meshgrid(a, a, indexing="ij")
    if line == "horizontal":
        return x1 - 5.0, np.abs(x2 - 5.0)
    return (x1 + x2 - 10.0) / np.sqrt(2.0), np.abs(x2 - x1) / np.sqrt(2.0)


def mirrored_hills(u, w):
    """A high hill on the line between start and goal and a pair of lower hills mirrored
    about the line."""
    b = 0.1 + 0.9 * np.exp(-(u**2 + w**2) / 2.0)
    return b + 0.5 * np.exp(-((u + 1.0) ** 2 + (w - 3.0) ** 2) / 1.0)


def obstacle_on_the_line(u, w):
    """Uniform b = 0.5; an obstacle disc of radius 1.5 centred on the line, mid-way."""
    return np.full(u.shape, 0.5)


def obstacle_on_a_symmetric_ridge(u, w):
    """An obstacle disc of radius 1.2 on the line, on a ridge along the line (b lowest
    off the axis on both sides): both ways round are equally good."""
    return 0.2 + 0.8 * np.exp(-(w**2) / 4.0)


def obstacle_in_front_of_the_start(u, w):
    """Uniform b = 0.5; an obstacle disc of radius 1.2 on the line 0.5 m in front of the
    start: both routes leave the start sideways, in opposite directions."""
    return np.full(u.shape, 0.5)


def double_valley(u, w):
    """Two low valleys mirrored about the line, a ridge along it; the valleys bend in to
    meet at the start and at the goal (lens-shaped routes 2.5 m off the axis mid-way)."""
    bend = 2.5 * np.cos(0.5 * np.pi * np.clip(u / HALF, -1.0, 1.0))
    return 1.0 - 0.9 * np.exp(-((w - bend) ** 2) / 0.4)


#: map -> its obstacle disc on the line, (u of its centre, radius), or None
LINE_MAPS = {
    mirrored_hills: None,
    obstacle_on_the_line: (0.0, 1.5),
    obstacle_on_a_symmetric_ridge: (0.0, 1.2),
    obstacle_in_front_of_the_start: (-1.8, 1.2),
    double_valley: None,
}


def _line_map(fn, line):
    def build():
        direction, mirror = LINES[line]
        disc = LINE_MAPS[fn]
        return {
            "values": fn(*_line_coordinates(line)),
            "extent": EXTENT,
            "start": tuple(float(c) for c in CENTRE - HALF * direction),
            "goal": tuple(float(c) for c in CENTRE + HALF * direction),
            "obstacles": () if disc is None else (Disc(CENTRE + disc[0] * direction, disc[1]),),
            "mirror": mirror,
        }

    return build


MAPS = {
    "elevation_diagonal": elevation_map,
    **{f"{fn.__name__}_{line}": _line_map(fn, line) for fn in LINE_MAPS for line in LINES},
}

BACKENDS = {"default": {}, "upwind": {"operators": "upwind"}}


@pytest.mark.parametrize("name", list(MAPS))
def test_the_maps_are_symmetric_about_the_start_goal_line(name):
    m = MAPS[name]()
    np.testing.assert_allclose(m["mirror"](m["values"]), m["values"], rtol=0, atol=1e-9)
    assert m["values"].min() >= 0


@pytest.mark.parametrize("backend", list(BACKENDS))
@pytest.mark.parametrize("name", list(MAPS))
def test_symmetric_map_is_planned_to_the_goal(name, backend):
    m = MAPS[name]()
    obstacles = m.get("obstacles", ())
    settings = PlanSettings(**{**m.get("settings", {}), **BACKENDS[backend]})
    plan, _ = plan_to_goal(
        m["values"],
        m["extent"],
        m["start"],
        m["goal"],
        obstacles=obstacles,
        settings=settings,
        log=None,
    )
    end = plan.path[-1]
    where = (
        f"{name}, {plan.operators}, {' x '.join(map(str, plan.basis_shape))} RBFs: ended at "
        f"({end[0]:.2f}, {end[1]:.2f}) after {plan.time:.2f} s, {plan.length:.2f} m from "
        f"start {m['start']} (goal {m['goal']}, radius {plan.goal_radius:.3g})"
    )
    assert plan.reached, where
    assert not plan.collided, where
    assert np.linalg.norm(end - np.asarray(m["goal"])) <= plan.goal_radius * (1 + 1e-9), where
    for ob in obstacles:
        gap = np.linalg.norm(plan.path - ob.centre, axis=1).min() - ob.radius
        assert gap > 0, f"{where}; the path enters the obstacle by {-gap:.3g}"


@pytest.mark.parametrize("backend", list(BACKENDS))
def test_the_elevation_case_at_test_clis_resolution(backend):
    """The stalled run itself: test_cli.py's elevation map with its ``--rbf 10
    --samples-per-rbf 40`` (the chain's closed loop stopped 0.5 m from the start)."""
    m = elevation_map()
    settings = PlanSettings(goal_radius=1.2, n_rbf=10, samples_per_rbf=40, **BACKENDS[backend])
    plan, _ = plan_to_goal(
        m["values"], m["extent"], m["start"], m["goal"], settings=settings, log=None
    )
    end = plan.path[-1]
    where = (
        f"{plan.operators}: ended at ({end[0]:.2f}, {end[1]:.2f}) after {plan.time:.2f} s, "
        f"{plan.length:.2f} m"
    )
    assert plan.reached and not plan.collided, where
