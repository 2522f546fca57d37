"""Seeded random navigation scenarios (issue 9's suite): one full experiment config per seed.

:func:`random_scenario` draws, from ``numpy.random.default_rng([seed, vehicle index])``
and the frozen settings of ``config.yaml``'s ``suite`` section:

- a smooth Gaussian-hill traversability on a coarse grid (``gridded_hills``: the hills'
  elevation sampled on ``grid_shape`` nodes over the extent, normalised to ``[0, 1]``,
  bilinearly interpolated), written into the config as its hill list, so that the map is
  reproducible from the config alone;
- 1-3 obstacle discs (count and radius ranges from the settings);
- a start disc and a target disc whose centres are at least ``min_separation`` apart,
  both clear of every obstacle and of the domain's edges by ``clearance_spacings`` basis
  spacings, and connected through free space;
- the vehicle's frozen sections (dynamics, basis, data, program, simulation) and the
  backend's (operators and its program keys), with every length that depends on the
  basis (obstacle and sink margins, clearances) given in spacings and converted here.

Nothing depends on the seed except the draws: no per-seed tuning.
"""

from __future__ import annotations

import copy

import numpy as np
from scipy.ndimage import label

from pfnav.errors import InputError
from pfnav.learning.basis import spacing_of
from pfnav.planning.methods import pipeline_defaults
from pfnav.world.terrain import GaussianHills, GridTraversability, grid_axes

#: vehicles the generator knows, in the order that enters the seed (their seed streams)
VEHICLES = ("single_integrator", "dubins")


def gridded_hills(spec: dict, extent, target=None) -> GridTraversability:
    """Terrain kind ``gridded_hills``: ``{hills: [{centre, height, width}, ...],
    grid_shape: [n1, n2]}`` -> the hills' elevation on an ``n1 x n2`` grid over ``extent``,
    normalised to ``[0, 1]`` on that grid, bilinearly interpolated."""
    shape = tuple(int(n) for n in spec.get("grid_shape", ()))
    if len(shape) != 2 or min(shape) < 2:
        raise InputError(
            f"gridded_hills grid_shape {spec.get('grid_shape')!r}; expected [n1, n2] with n >= 2"
        )
    hills = GaussianHills.from_config(spec, extent)  # checks the relief is not flat
    g1, g2 = grid_axes(shape, extent)
    pts = np.stack(np.meshgrid(g1, g2, indexing="ij"), axis=-1).reshape(-1, 2)
    e = hills.elevation(pts).reshape(shape)
    if not e.max() > e.min():
        raise InputError("gridded_hills elevation is constant on its grid; expected some relief")
    return GridTraversability((e - e.min()) / (e.max() - e.min()), extent)


def _uniform(rng: np.random.Generator, bounds, name: str) -> float:
    lo, hi = (float(b) for b in bounds)
    if not hi >= lo:
        raise InputError(
            f"suite setting {name} = {list(bounds)}; expected [low, high], low <= high"
        )
    return float(rng.uniform(lo, hi))


def _connected(extent, obstacles, start, goal, cells: int = 101) -> bool:
    """Whether start and goal centres lie in one component of the obstacle-free grid."""
    g1, g2 = np.meshgrid(*grid_axes((cells, cells), extent), indexing="ij")
    free = np.ones_like(g1, dtype=bool)
    for o in obstacles:
        free &= np.hypot(g1 - o["centre"][0], g2 - o["centre"][1]) > o["radius"]
    comp, _ = label(free)
    h = [(extent[1] - extent[0]) / (cells - 1), (extent[3] - extent[2]) / (cells - 1)]

    def node(p):
        return (int(round((p[0] - extent[0]) / h[0])), int(round((p[1] - extent[2]) / h[1])))

    a, b = comp[node(start)], comp[node(goal)]
    return bool(a > 0 and a == b)


def _free_disc(rng, extent, obstacles, radius, clearance, max_draws):
    """Centre of a disc inside ``extent`` clear of ``obstacles`` by ``clearance``, or None."""
    x1min, x1max, x2min, x2max = extent
    edge = radius + clearance
    for _ in range(max_draws):
        c = np.array(
            [rng.uniform(x1min + edge, x1max - edge), rng.uniform(x2min + edge, x2max - edge)]
        )
        if all(
            np.hypot(*(c - ob["centre"])) > ob["radius"] + radius + clearance for ob in obstacles
        ):
            return c
    return None


def draw_world(rng: np.random.Generator, world: dict, spacing: float) -> dict:
    """Terrain spec, obstacles, start and target discs of one scenario (config form)."""
    extent = tuple(float(e) for e in world["extent"])
    x1min, x1max, x2min, x2max = extent
    t = world["terrain"]
    n_lo, n_hi = (int(n) for n in t["n_hills"])
    margin = float(t["centre_margin"])
    hills = [
        {
            "centre": [
                _uniform(rng, (x1min - margin, x1max + margin), "centre"),
                _uniform(rng, (x2min - margin, x2max + margin), "centre"),
            ],
            "height": _uniform(rng, t["height"], "terrain.height"),
            "width": _uniform(rng, t["width"], "terrain.width"),
        }
        for _ in range(int(rng.integers(n_lo, n_hi + 1)))
    ]
    o = world["obstacles"]
    c_lo, c_hi = (int(n) for n in o["count"])
    clearance = float(world["clearance_spacings"]) * spacing
    r_start, r_goal = float(world["start_radius"]), float(world["target_radius"])
    for _ in range(int(world["max_draws"])):
        obstacles = []
        for _ in range(int(rng.integers(c_lo, c_hi + 1))):
            r = _uniform(rng, o["radius"], "obstacles.radius")
            centre = [rng.uniform(x1min + r, x1max - r), rng.uniform(x2min + r, x2max - r)]
            obstacles.append({"centre": [float(c) for c in centre], "radius": r})

        start, goal = (
            _free_disc(rng, extent, obstacles, r, clearance, int(world["max_draws"]))
            for r in (r_start, r_goal)
        )
        if start is None or goal is None:
            continue
        if np.linalg.norm(start - goal) < float(world["min_separation"]):
            continue
        if not _connected(extent, obstacles, start, goal):
            continue
        return {
            "extent": extent,
            "terrain": {
                "kind": "gridded_hills",
                "grid_shape": [int(n) for n in t["grid_shape"]],
                "hills": hills,
                "zero_on_target_blend": float(t["zero_on_target_blend"]),
            },
            "sets": {
                "initial": [{"centre": [float(c) for c in start], "radius": r_start}],
                "target": {"centre": [float(c) for c in goal], "radius": r_goal},
                "obstacles": obstacles,
            },
        }
    raise InputError(
        f"no scenario met the suite's world settings in max_draws={world['max_draws']} draws "
        f"(start and target {world['min_separation']} apart, clear of obstacles by "
        f"{world['clearance_spacings']} spacings); expected looser settings"
    )


def _domain(vehicle: str, extent) -> dict:
    lower, upper = [extent[0], extent[2]], [extent[1], extent[3]]
    if vehicle == "dubins":  # the heading: an angle, periodic
        return {"lower": lower + [-np.pi], "upper": upper + [np.pi], "periodic": [2]}
    return {"lower": lower, "upper": upper}


def random_scenario(vehicle: str, seed: int, settings: dict, backend: str | None = None) -> dict:
    """A full experiment config (the schema of :mod:`pfnav.workflow.scenario`) for one seed.

    Parameters
    ----------
    vehicle : {"single_integrator", "dubins"}
    seed : int >= 0
        Draws the world, the snapshot seed and the simulation seed.
    settings : dict
        ``config.yaml``'s ``suite`` section.
    backend : str, optional
        A key of ``settings["backends"]`` (default ``settings["default_backend"]``): its
        ``operators`` section and its ``program`` keys are merged in, then, with its
        ``vehicles.<vehicle>.planning_core: true``, the planning core's keys for the
        vehicle (:func:`pfnav.planning.methods.pipeline_defaults`), then its
        ``vehicles.<vehicle>`` ``program`` and ``simulation`` keys.

    Returns
    -------
    dict
        Keys ``seed, dynamics, domain, basis, data, operators, sets, terrain, program,
        simulation``; the same for every backend except ``operators`` and backend keys
        of ``program``.
    """
    if vehicle not in settings["vehicles"] or vehicle not in VEHICLES:
        raise InputError(
            f"vehicle {vehicle!r}; expected one of {sorted(set(settings['vehicles']) & set(VEHICLES))}"
        )
    backend = settings["default_backend"] if backend is None else backend
    if backend not in settings["backends"]:
        raise InputError(f"backend {backend!r}; expected one of {sorted(settings['backends'])}")
    if isinstance(seed, bool) or not float(seed).is_integer() or int(seed) < 0:
        raise InputError(f"seed {seed!r}; expected an integer >= 0")
    seed = int(seed)
    vs = settings["vehicles"][vehicle]
    extent = tuple(float(e) for e in settings["world"]["extent"])
    d = spacing_of(extent, vs["basis"]["shape"])
    rng = np.random.default_rng([seed, VEHICLES.index(vehicle)])
    world = draw_world(rng, settings["world"], d)
    data_seed, sim_seed = (int(s) for s in rng.integers(0, 2**31 - 1, size=2))
    n_basis = int(np.prod(vs["basis"]["shape"]))
    be = settings["backends"][backend]
    # the backend's keys, then its keys for this vehicle (e.g. the chain's program as an MDP
    # for the single integrator, with the value feedback)
    per_vehicle = be.get("vehicles", {}).get(vehicle, {})
    # planning_core: the planning core's program keys and feedback for this vehicle
    # (pfnav.planning.methods.pipeline_defaults), so that one default lands once
    core = (
        pipeline_defaults(vehicle, vs["program"].get("curvature"))
        if per_vehicle.get("planning_core", False)
        else {"program": {}, "simulation": {}}
    )
    program = {
        **copy.deepcopy(vs["program"]),
        **copy.deepcopy(be.get("program", {})),
        **core["program"],
        **copy.deepcopy(per_vehicle.get("program", {})),
    }
    program.update(
        obstacle_margin=float(program.pop("obstacle_margin_spacings")) * d,
        sink_margin=float(program.pop("sink_margin_spacings")) * d,
    )
    data = {k: v for k, v in vs["data"].items() if k != "samples_per_rbf"}
    data["n_samples"] = int(vs["data"]["samples_per_rbf"]) * n_basis
    return {
        "seed": data_seed,
        "dynamics": {"kind": vehicle},
        "domain": _domain(vehicle, extent),
        "basis": copy.deepcopy(vs["basis"]),
        "data": data,
        "operators": copy.deepcopy(be["operators"]),
        "sets": world["sets"],
        "terrain": world["terrain"],
        "program": program,
        "simulation": {
            **copy.deepcopy(vs["simulation"]),
            **core["simulation"],
            **copy.deepcopy(per_vehicle.get("simulation", {})),
            "seed": sim_seed,
        },
    }
