"""Process-noise models ``s(x)``: constant, or rising with the roughness of the terrain.

The vehicles follow ``dx = (f + g u) dt + s(x) dW`` (Ito), ``s(x)`` of shape ``(n,)`` per
state: one intensity per coordinate, in state units per sqrt(second). Two models share
the :class:`NoiseModel` interface (a callable ``(N, n) -> (N, n)``):

* :class:`ConstantNoise`: ``s(x) = s0``;
* :class:`TerrainNoise`: ``s(x) = s0 + s1 r(x)``, ``r`` in ``[0, 1]`` a roughness feature
  of the terrain (:class:`RoughnessMap`), so the noise rises monotonically with the
  roughness, from ``s0`` on the smoothest ground to ``s0 + s1`` on the roughest.
  ``s1 = 0`` is :class:`ConstantNoise` exactly.

The roughness ``r`` (decided here, for every map): the standard deviation of the terrain's
*surface* over a ``window x window`` block of cells of a grid over the position plane
(:func:`pfnav.maps.grids.roughness`), normalised to ``[0, 1]``
(:func:`pfnav.maps.grids.normalise`) and bilinearly interpolated. The surface is the
map's elevation where the map has one (:class:`pfnav.world.terrain.GaussianHills`), else the
traversability ``b`` itself: a map read from a file keeps only ``b`` (for an elevation
file ``b`` mixes the normalised elevation, slope and roughness), and its local variation
is where the ground changes. A map forced to 0 on the target
(:class:`pfnav.world.terrain.ZeroOnTarget`) is read through to its base map, so the blend at the
target is not counted as rough ground. A flat surface (range below ``FLAT_TOLERANCE`` of
its magnitude: round-off) has ``r = 0`` everywhere.

Config (``data.noise``, ``simulation.noise``, ``diffusion_accuracy.cases.*.noise``)::

    0.1                                      # constant, every coordinate
    [0.1, 0.1, 0.05]                         # constant, one per coordinate
    {kind: constant, s0: 0.1}
    {kind: terrain, s0: 0.05, s1: 0.15, window: 5, resolution: 201}

:func:`noise_from_config` turns any of them into a model (building the experiment's
terrain only for ``kind: terrain``); :func:`pfnav.learning.diffusion.true_diffusion` is the diffusion the chain
should carry, ``D(c_k) = s(c_k)^2 / 2`` per centre ``(P, n)``, and
:func:`pfnav.learning.diffusion.learned_diffusion` (:func:`pfnav.learning.data.diffusion_from_transitions` on the centres
the data cover) learns it back from noisy transitions; :func:`pfnav.learning.diffusion.diffusion_errors` compares
the two over the interior centres. Either ``(P, n)``
array goes to :func:`pfnav.learning.diffusion.diffusion_generator`.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Protocol, runtime_checkable

import numpy as np

from pfnav.errors import InputError
from pfnav.world.sets import as_points

#: noise-model kinds of the config's mapping form
KINDS = ("constant", "terrain")
#: keys of the mapping form, per kind
KEYS = {"constant": {"kind", "s0"}, "terrain": {"kind", "s0", "s1", "window", "resolution"}}
#: default roughness window (cells of the roughness grid) and grid points per axis
ROUGHNESS_WINDOW = 5
ROUGHNESS_RESOLUTION = 201
#: a surface whose range is below this fraction of its magnitude is flat (r = 0)
FLAT_TOLERANCE = 1e-9


@runtime_checkable
class NoiseModel(Protocol):
    """Noise intensity ``s(x)`` per state and coordinate.

    ``model(x)`` takes states ``(N, n)`` and returns ``(N, n)`` values ``>= 0``
    (state units per sqrt(second)); ``dim`` is ``n``; ``is_zero`` is True when ``s``
    vanishes everywhere (the deterministic loop: no noise is drawn).
    """

    @property
    def dim(self) -> int: ...

    @property
    def is_zero(self) -> bool: ...

    def __call__(self, x) -> np.ndarray: ...


def intensity(value, dim: int, name: str) -> np.ndarray:
    """``value`` (a number or ``dim`` numbers) as shape ``(dim,)``, finite and ``>= 0``;
    an :class:`InputError` naming ``name`` and the value otherwise."""
    try:
        s = np.asarray(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise InputError(f"{name}={value!r}; expected a number >= 0 or {dim} numbers") from exc
    if s.ndim == 0:
        s = np.full(dim, float(s))
    if s.shape != (dim,) or not np.all(np.isfinite(s)) or np.any(s < 0):
        raise InputError(
            f"{name}={value!r}; expected a number >= 0 or {dim} numbers >= 0 (state units "
            "per sqrt(second), one per coordinate)"
        )
    return s


@dataclass(frozen=True)
class ConstantNoise:
    """``s(x) = s0`` everywhere.

    Attributes
    ----------
    s0 : ndarray (n,)
    """

    s0: np.ndarray

    def __post_init__(self):
        s = np.asarray(self.s0, dtype=float)
        if s.ndim != 1:
            raise InputError(
                f"noise s0 has shape {s.shape}; expected (n,) (as_noise_model broadcasts a number)"
            )
        object.__setattr__(self, "s0", intensity(s, s.size, "noise s0"))

    @property
    def dim(self) -> int:
        return int(self.s0.size)

    @property
    def is_zero(self) -> bool:
        return not np.any(self.s0 > 0)

    def __call__(self, x) -> np.ndarray:
        """``s0`` for every state: ``(N, n) -> (N, n)``."""
        x = as_points(x, self.dim, "state")
        return np.broadcast_to(self.s0, x.shape).copy()


class RoughnessMap:
    """A roughness feature ``r(x)`` in ``[0, 1]`` on the position plane.

    Parameters
    ----------
    values : array_like (n1, n2)
        Values in ``[0, 1]`` at the grid's cell centres (axis 0 along x1, the grid
        convention of :mod:`pfnav.world.terrain`).
    extent : (x1_min, x1_max, x2_min, x2_max)
        First and last cell centres.
    source : str
        What the roughness was taken of (``"elevation"`` or ``"traversability"``).

    ``r(x)`` reads the position ``x[:, :2]`` of states ``(N, n)`` and returns ``(N,)``,
    bilinear inside the extent and the nearest edge value outside.
    """

    def __init__(self, values, extent, source: str = "traversability"):
        from scipy.interpolate import RegularGridInterpolator

        from pfnav.world.terrain import grid_axes

        v = np.asarray(values, dtype=float)
        if v.ndim != 2 or min(v.shape) < 2:
            raise InputError(f"roughness grid has shape {v.shape}; expected (n1, n2), both >= 2")
        if not (np.all(np.isfinite(v)) and v.min() >= 0 and v.max() <= 1):
            raise InputError(
                f"roughness values span [{np.nanmin(v):g}, {np.nanmax(v):g}]; expected finite "
                "values in [0, 1]"
            )
        self.values = v
        self.extent = tuple(float(e) for e in extent)
        self.axes = grid_axes(v.shape, self.extent)
        self.source = source
        # scipy on first use: the workflow's entry point imports this module (via
        # pfnav.control.simulate) and must not load the solver stack

        self._interp = RegularGridInterpolator(self.axes, v, method="linear")

    def __call__(self, x) -> np.ndarray:
        x = np.atleast_2d(np.asarray(x, dtype=float))
        p = np.column_stack([np.clip(x[:, i], self.axes[i][0], self.axes[i][-1]) for i in (0, 1)])
        return self._interp(p)


def roughness_surface(traversability) -> tuple[Callable, str]:
    """The surface whose roughness is ``r`` (module docstring) and its name: the map's
    elevation where it has one, else the map ``b`` (read through :class:`ZeroOnTarget`)."""
    from pfnav.world.terrain import ZeroOnTarget

    base = traversability
    while isinstance(base, ZeroOnTarget):
        base = base.base
    elevation = getattr(base, "elevation", None)
    if callable(elevation):
        return elevation, "elevation"
    return base, "traversability"


def roughness_map(
    traversability,
    extent,
    window: int = ROUGHNESS_WINDOW,
    resolution: int = ROUGHNESS_RESOLUTION,
) -> RoughnessMap:
    """The normalised roughness of ``traversability``'s surface (:func:`roughness_surface`)
    on a ``resolution x resolution`` grid over ``extent`` with a ``window``-cell block."""
    from pfnav.maps.grids import normalise, roughness
    from pfnav.world.terrain import grid_axes

    if int(resolution) != resolution or resolution < 3:
        raise InputError(f"roughness resolution={resolution!r}; expected an integer >= 3")
    if int(window) != window or not 2 <= window <= resolution:
        raise InputError(
            f"roughness window={window!r}; expected an integer in [2, resolution={resolution}]"
        )
    surface, source = roughness_surface(traversability)
    g1, g2 = grid_axes((int(resolution), int(resolution)), extent)
    pts = np.stack(np.meshgrid(g1, g2, indexing="ij"), axis=-1).reshape(-1, 2)
    z = np.asarray(surface(pts), dtype=float).reshape(int(resolution), int(resolution))
    if not np.all(np.isfinite(z)):
        raise InputError(f"the terrain's {source} is not finite on the roughness grid")
    # flat up to round-off (an interpolated constant map varies by ulps): no rough ground,
    # where normalising the round-off would invent some
    if np.ptp(z) <= FLAT_TOLERANCE * np.abs(z).max():
        return RoughnessMap(np.zeros_like(z), extent, source)
    # shifted so the window's variance is not the difference of two large squares
    return RoughnessMap(
        np.clip(normalise(roughness(z - z.min(), int(window))), 0, 1), extent, source
    )


@dataclass(frozen=True)
class TerrainNoise:
    """``s(x) = s0 + s1 r(x)``: noise rising with the roughness ``r`` in ``[0, 1]``.

    Attributes
    ----------
    s0, s1 : ndarray (n,)
        Intensity on the smoothest ground and its rise to the roughest (``>= 0``).
    roughness : callable
        ``r(x)``: states ``(N, n)`` -> ``(N,)`` in ``[0, 1]`` (:class:`RoughnessMap`).
    """

    s0: np.ndarray
    s1: np.ndarray
    roughness: Callable

    def __post_init__(self):
        s0 = np.asarray(self.s0, dtype=float)
        s1 = np.asarray(self.s1, dtype=float)
        if max(s0.ndim, s1.ndim) != 1:
            raise InputError(
                f"noise s0 {s0.shape}, s1 {s1.shape}; expected (n,) for at least one "
                "(noise_from_config broadcasts numbers)"
            )
        n = max(s0.size, s1.size)
        object.__setattr__(self, "s0", intensity(s0, n, "noise s0"))
        object.__setattr__(self, "s1", intensity(s1, n, "noise s1"))

    @property
    def dim(self) -> int:
        return int(self.s0.size)

    @property
    def is_zero(self) -> bool:
        return not (np.any(self.s0 > 0) or np.any(self.s1 > 0))

    def __call__(self, x) -> np.ndarray:
        """``s0 + s1 r(x)``: ``(N, n) -> (N, n)``."""
        x = as_points(x, self.dim, "state")
        r = np.asarray(self.roughness(x), dtype=float)
        if r.shape != (x.shape[0],) or not (np.all(np.isfinite(r)) and r.min(initial=0) >= 0):
            raise InputError(
                f"roughness returned shape {r.shape} (min {np.min(r, initial=0):g}); expected "
                f"({x.shape[0]},) finite values in [0, 1]"
            )
        return self.s0 + self.s1 * r[:, None]


def as_noise_model(noise, dim: int, name: str = "noise") -> NoiseModel:
    """``noise`` as a :class:`NoiseModel` of dimension ``dim``: a model is checked and
    returned; None, a number or ``dim`` numbers become :class:`ConstantNoise` (None = 0)."""
    if isinstance(noise, NoiseModel):
        if noise.dim != dim:
            raise InputError(f"{name} has dimension {noise.dim}; expected {dim}")
        return noise
    if isinstance(noise, Mapping):
        raise InputError(
            f"{name}={dict(noise)!r} is a config mapping; build its model with "
            "pfnav.world.noise.noise_from_config (kind: terrain needs the terrain)"
        )
    return ConstantNoise(intensity(0.0 if noise is None else noise, dim, name))


def noise_from_config(
    spec, dim: int, traversability=None, extent=None, name: str = "noise"
) -> NoiseModel:
    """The model of a config value (forms: module docstring).

    ``traversability`` (the map ``b``) and ``extent`` (of the position plane) are needed by
    ``kind: terrain`` only. Raises :class:`InputError` naming the value: an unknown kind
    or key, a negative or non-finite ``s0``/``s1``, a bad window or resolution.
    """
    if not isinstance(spec, Mapping):
        return as_noise_model(spec, dim, name)
    kind = spec.get("kind")
    if kind not in KINDS:
        raise InputError(f"{name}.kind={kind!r}; expected one of {list(KINDS)}")
    unknown = sorted(set(spec) - KEYS[kind])
    if unknown:
        raise InputError(f"{name} has unknown key(s) {unknown}; expected {sorted(KEYS[kind])}")
    if "s0" not in spec:
        raise InputError(f"{name} ({kind}) has no s0; expected the intensity s0 >= 0")
    s0 = intensity(spec["s0"], dim, f"{name}.s0")
    if kind == "constant":
        return ConstantNoise(s0)
    if "s1" not in spec:
        raise InputError(f"{name} (terrain) has no s1; expected the rise s1 >= 0")
    s1 = intensity(spec["s1"], dim, f"{name}.s1")
    if traversability is None or extent is None:
        raise InputError(f"{name} is kind: terrain; expected the terrain and its extent")
    rough = roughness_map(
        traversability,
        extent,
        spec.get("window", ROUGHNESS_WINDOW),
        spec.get("resolution", ROUGHNESS_RESOLUTION),
    )
    return TerrainNoise(s0, s1, rough)
