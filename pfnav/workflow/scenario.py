"""A navigation scenario built from one experiment's section of the config
(:data:`DEFAULT_CONFIG`, ``config/config.yaml`` in a checkout).

The config schema (every key is read here, nothing is hidden in notebooks)::

    seed: int                       # snapshot sampling
    dynamics: {kind: single_integrator | dubins}
    domain: {lower: [...], upper: [...], periodic: [...]}
    basis: {shape: [...], sigma_factor: 0.5, cutoff: 4.0}
    data: {n_samples, dt, sampling: sobol | uniform, noise}
    operators: {method: ansdmd | edmd, regularization, drop_tolerance}
    sets: {initial: [disc, ...], target: disc, obstacles: [disc, ...]}
    terrain: {kind: gaussian_hills, hills: [...], zero_on_target_blend}
    program: {gamma, control_bound, control_weight, q_weight, obstacle_margin,
              sink_margin, boundary_layers, quadrature_per_spacing, curvature,
              unit_cost_weights, compare_unconstrained}
    simulation: {n_trajectories, seed, dt, t_max, feedback: ratio | coefficient,
                 noise (state units / sqrt(s), scalar or per coordinate), noise_seed}

A disc is ``{centre: [x1, x2], radius: r}``.
"""

from __future__ import annotations

import copy
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import yaml

from pfnav.defaults import package_file
from pfnav.errors import InputError
from pfnav.learning.basis import GaussianRBFGrid
from pfnav.workflow.random_scenarios import gridded_hills
from pfnav.world.dynamics import ControlAffine, make_dynamics
from pfnav.world.noise import NoiseModel, noise_from_config
from pfnav.world.sets import Box, Disc
from pfnav.world.terrain import GaussianHills, GridTraversability, ZeroOnTarget

#: the default config, shipped with the package (the checkout's ``config/config.yaml``)
DEFAULT_CONFIG = package_file("config.yaml")


def load_config(path=None, experiment: str | None = None, overrides: dict | None = None) -> dict:
    """Read the config file (default: :data:`DEFAULT_CONFIG`, pfnav's own), optionally one
    experiment's section, with ``overrides`` merged in recursively (used by tests for small
    runs)."""
    path = Path(path) if path is not None else DEFAULT_CONFIG
    if not path.exists():
        raise InputError(f"config file {str(path)!r} does not exist; expected a YAML file")
    cfg = yaml.safe_load(path.read_text())
    if experiment is not None:
        if experiment not in cfg:
            raise InputError(
                f"experiment {experiment!r} is not in {path}; expected one of {sorted(cfg)}"
            )
        cfg = cfg[experiment]
    return merge(cfg, overrides or {})


def merge(base: dict, overrides: dict) -> dict:
    """Recursive dict merge; ``overrides`` wins. Returns a new dict."""
    out = copy.deepcopy(base)
    for key, val in overrides.items():
        if isinstance(val, dict) and isinstance(out.get(key), dict):
            out[key] = merge(out[key], val)
        else:
            out[key] = copy.deepcopy(val)
    return out


#: terrain kinds: name -> builder(spec, extent, target) returning b(x)
TERRAINS: dict[str, Callable] = {}


def terrain_kind(name: str):
    def register(fn):
        TERRAINS[name] = fn
        return fn

    return register


@terrain_kind("gaussian_hills")
def _gaussian_hills(spec, extent, target):
    return GaussianHills.from_config(spec, extent)


terrain_kind("gridded_hills")(
    gridded_hills
)  # the random suite's maps (pfnav.workflow.random_scenarios)


# map files as terrains (pfnav.maps.grids, imported when such a terrain is built)
@terrain_kind("grid_file")
def _grid_file(spec, extent, target):
    """``{kind: grid_file, path, grid_kind, orientation, extent (default: the domain),
    normalise_max, weights, window}``: a traversability or elevation file (``grid_kind``,
    default as :func:`load_grid`), bilinearly interpolated; a relative ``path`` is read from
    the current folder (the workflow's, where snakemake runs)."""
    from pfnav.maps.grids import DEFAULT_WEIGHTS, load_grid, traversability_grid

    grid = load_grid(
        spec["path"],
        kind=spec.get("grid_kind"),
        extent=spec.get("extent", extent),
        orientation=spec.get("orientation", "lower"),
    )
    values = traversability_grid(
        grid,
        spec.get("weights", DEFAULT_WEIGHTS),
        int(spec.get("window", 3)),
        bool(spec.get("normalise_max", False)),
    )
    return GridTraversability(values, grid.extent)


@terrain_kind("jacksboro_dem")
def _jacksboro(spec, extent, target):
    """``{kind: jacksboro_dem, weights, window}``: matplotlib's DEM in km (its own extent)."""
    from pfnav.maps.grids import DEFAULT_WEIGHTS, load_jacksboro_dem, traversability_grid

    grid = load_jacksboro_dem()
    values = traversability_grid(
        grid, spec.get("weights", DEFAULT_WEIGHTS), int(spec.get("window", 3))
    )
    return GridTraversability(values, grid.extent)


def make_traversability(spec: dict, domain: Box, target: Disc):
    kind = spec.get("kind")
    if kind not in TERRAINS:
        raise InputError(f"terrain kind {kind!r}; expected one of {sorted(TERRAINS)}")
    extent = (domain.lower[0], domain.upper[0], domain.lower[1], domain.upper[1])
    base = TERRAINS[kind](spec, extent, target)
    blend = spec.get("zero_on_target_blend")
    return base if blend is None else ZeroOnTarget(base, target, float(blend))


@dataclass(frozen=True)
class Scenario:
    """Domain, vehicle, basis, sets and map of one experiment."""

    name: str
    domain: Box
    dynamics: ControlAffine
    basis: GaussianRBFGrid
    initial: tuple[Disc, ...]
    target: Disc
    obstacles: tuple[Disc, ...]
    traversability: Callable
    config: dict

    @property
    def extent(self) -> tuple[float, float, float, float]:
        """``(x1_min, x1_max, x2_min, x2_max)`` of the position plane."""
        lo, hi = self.domain.lower, self.domain.upper
        return (float(lo[0]), float(hi[0]), float(lo[1]), float(hi[1]))

    @classmethod
    def from_config(cls, cfg: dict, name: str = "experiment") -> Scenario:
        dyn = make_dynamics(cfg["dynamics"])
        domain = domain_from_config(cfg, dyn)
        basis = basis_from_config(cfg, domain)
        sets = cfg["sets"]
        target = Disc.from_config(sets["target"])
        obstacles = tuple(Disc.from_config(o) for o in sets.get("obstacles", []))
        initial = tuple(Disc.from_config(s) for s in sets["initial"])
        b = make_traversability(cfg["terrain"], domain, target)
        return cls(name, domain, dyn, basis, initial, target, obstacles, b, cfg)


def domain_from_config(cfg: dict, dyn: ControlAffine) -> Box:
    spec = cfg["domain"]
    lower = np.array(spec["lower"], dtype=float)
    upper = np.array(spec["upper"], dtype=float)
    if lower.size != dyn.state_dim:
        raise InputError(
            f"domain has {lower.size} coordinates; expected {dyn.state_dim} for "
            f"{cfg['dynamics']['kind']}"
        )
    box = Box(lower, upper, tuple(spec.get("periodic", dyn.periodic)))
    for i in dyn.periodic:  # angles of the model (the Dubins heading) must wrap a full turn
        if i not in box.periodic or not np.isclose(box.widths[i], 2 * np.pi, rtol=0, atol=1e-9):
            raise InputError(
                f"coordinate {i} of {cfg['dynamics']['kind']} is an angle; the domain has it "
                f"{'periodic' if i in box.periodic else 'not periodic'} over width "
                f"{box.widths[i]:.6g}; expected a periodic coordinate spanning 2 pi"
            )
    return box


def basis_from_config(cfg: dict, domain: Box) -> GaussianRBFGrid:
    spec = cfg["basis"]
    return GaussianRBFGrid(
        domain, spec["shape"], spec.get("sigma_factor", 0.5), spec.get("cutoff", 4.0)
    )


def experiment_noise(cfg: dict, spec, domain, name: str = "noise") -> NoiseModel:
    """:func:`noise_from_config` for an experiment's ``cfg`` (its ``terrain`` and ``sets``
    give the map for ``kind: terrain``; nothing is built for the other forms)."""
    if not (isinstance(spec, Mapping) and spec.get("kind") == "terrain"):
        return noise_from_config(spec, domain.dim, name=name)
    b = make_traversability(cfg["terrain"], domain, Disc.from_config(cfg["sets"]["target"]))
    extent = (domain.lower[0], domain.upper[0], domain.lower[1], domain.upper[1])
    return noise_from_config(spec, domain.dim, b, extent, name)
