"""Terrain input: traversability or elevation grids from CSV / NPY / NPZ files.

File layout (``orientation``)
-----------------------------
A file holds a 2-D array ``A``. How its axes map to the plane is stated, never guessed:

``"lower"`` (default)
    Rows along x2 with row 0 at ``x2_min``, columns along x1: ``A[i, j]`` is the cell at
    ``(x1_j, x2_i)``. This is how the authors' MATLAB code reads its terrain sheets (it
    flattens the sheet as ``A'(:)`` against centres from ``ndgrid(x1, x2)``, so the
    sheet's column index runs along x1) and how ``imshow(A, origin="lower")`` shows it.
``"upper"``
    Rows along x2 with row 0 at ``x2_max`` (north-up rasters, ``imshow`` default).
``"ij"``
    Axis 0 along x1, axis 1 along x2: pfnav's own grid convention (:mod:`pfnav.world.terrain`).

Every loader returns grids in pfnav's convention: shape ``(n1, n2)``, axis 0 along x1,
cell centres uniformly spaced over ``extent = (x1_min, x1_max, x2_min, x2_max)`` with the
first and last centres on the extent's edges.

NPZ files hold exactly one of the arrays ``traversability`` or ``elevation`` and may
carry their own extent, either as ``extent`` (4 numbers, pfnav's order, read with the
given orientation) or as matplotlib's sample-DEM keys ``xmin, xmax, ymin, ymax`` (the x
of the first and last column and the y of the first and last row; a first row with the
larger y means ``"upper"``). An optional boolean ``obstacle_mask`` of the same layout marks
hard obstacles.

Traversability from elevation
-----------------------------
:func:`traversability_from_elevation`::

    b = w_e N(e) + w_s N(|grad e|) + w_r N(r),     N(z) = (z - min z) / (max z - min z)

with ``e`` the elevation, ``|grad e|`` the slope (central differences in the extent's
length units), ``r`` the roughness (standard deviation of ``e`` over a ``k x k`` window of
cells) and the weights ``w >= 0`` normalised to sum to 1, so ``b`` lies in ``[0, 1]``.
A constant component has ``N = 0``. The paper's maps are normalised elevation
(``w = (1, 0, 0)``); its text names slope and roughness as the other ingredients.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np
from scipy.ndimage import binary_erosion, uniform_filter
from scipy.spatial import cKDTree

from pfnav.errors import InputError
from pfnav.world.sets import Disc
from pfnav.world.terrain import (
    check_traversability_values,
    grid_axes,
    nearest_cell,
)

ORIENTATIONS = ("lower", "upper", "ij")
KINDS = ("traversability", "elevation")
#: default weights of normalised elevation, slope and roughness
DEFAULT_WEIGHTS = (0.4, 0.4, 0.2)
#: mean Earth radius (km) for the local flat projection of longitude/latitude grids
EARTH_RADIUS_KM = 6371.0


@dataclass(frozen=True)
class TerrainGrid:
    """A grid read from a file, in pfnav's convention.

    Attributes
    ----------
    values : ndarray, shape (n1, n2)
        Traversability (finite, >= 0) or elevation (finite), axis 0 along x1.
    extent : (x1_min, x1_max, x2_min, x2_max)
        Coordinates of the first and last cell centres.
    kind : {"traversability", "elevation"}
    obstacle_mask : ndarray of bool, shape (n1, n2), or None
        Cells that are hard obstacles.
    source : str
        Where the grid came from (file name).
    units : str
        Length unit of the extent when known ("km" after a longitude/latitude projection).
    georef : pfnav.maps.GeoReference or None
        The input's coordinate reference system and the metric one planned in, when the
        file carries a CRS (GeoTIFF); None otherwise.
    mask_label : str
        What a blocked cell is, for messages ("nodata cell", "occupied cell", ...).
    """

    values: np.ndarray
    extent: tuple[float, float, float, float]
    kind: str
    obstacle_mask: np.ndarray | None = None
    source: str = ""
    units: str = ""
    georef: object | None = None
    mask_label: str = "cell of the obstacle mask"

    @property
    def shape(self) -> tuple[int, int]:
        return self.values.shape

    @property
    def axes(self) -> tuple[np.ndarray, np.ndarray]:
        return grid_axes(self.values.shape, self.extent)

    @property
    def spacing(self) -> tuple[float, float]:
        a1, a2 = self.axes
        return float(a1[1] - a1[0]), float(a2[1] - a2[0])


def check_extent(extent, name: str = "extent") -> tuple[float, float, float, float]:
    """``extent`` as 4 floats ``(x1_min, x1_max, x2_min, x2_max)`` with min < max."""
    arr = np.asarray(extent, dtype=float).ravel()
    if arr.size != 4 or not np.all(np.isfinite(arr)):
        raise InputError(
            f"{name} {np.asarray(extent).ravel().tolist()}; expected 4 finite numbers "
            "XMIN XMAX YMIN YMAX"
        )
    if not (arr[1] > arr[0] and arr[3] > arr[2]):
        raise InputError(f"{name} {arr.tolist()}; expected XMIN < XMAX and YMIN < YMAX")
    return tuple(float(v) for v in arr)


def to_pfnav_layout(array, orientation: str = "lower") -> np.ndarray:
    """Re-index a file's array (see the module docstring) to shape ``(n1, n2)``, axis 0 = x1."""
    if orientation not in ORIENTATIONS:
        raise InputError(f"orientation {orientation!r}; expected one of {ORIENTATIONS}")
    a = np.asarray(array)
    if orientation == "ij":
        return a
    if orientation == "upper":
        a = a[::-1]
    return a.T


def _check_grid(values, name: str, kind: str) -> np.ndarray:
    if values.ndim != 2 or min(values.shape) < 2:
        raise InputError(f"{name} has shape {values.shape}; expected a 2-D grid of at least 2 x 2")
    if not np.issubdtype(values.dtype, np.number) or np.issubdtype(
        values.dtype, np.complexfloating
    ):
        raise InputError(f"{name} has dtype {values.dtype}; expected real numbers")
    values = values.astype(float)
    if kind == "traversability":
        return check_traversability_values(values, name)
    bad = ~np.isfinite(values)
    if np.any(bad):
        idx = tuple(int(i) for i in np.argwhere(bad)[0])
        raise InputError(
            f"{name} has a non-finite value {float(values[idx])!r} at index {idx}; "
            "expected finite elevations (fill no-data cells first)"
        )
    return values


def _read_csv(path: Path) -> np.ndarray:
    text = path.read_text()
    delimiter = "," if "," in text else None
    try:
        return np.loadtxt(path, delimiter=delimiter, ndmin=2)
    except ValueError as exc:
        raise InputError(
            f"cannot read {str(path)!r} as a numeric CSV grid ({str(exc).splitlines()[0]}); "
            "expected rows of comma-separated numbers"
        ) from None


def _read_npz(path: Path, kind: str | None) -> dict:
    try:
        f = np.load(path, allow_pickle=False)
    except (OSError, ValueError) as exc:
        raise InputError(f"cannot read {str(path)!r} as an NPZ archive ({exc})") from None
    with f:
        present = [k for k in KINDS if k in f.files]
        if len(present) != 1:
            raise InputError(
                f"{str(path)!r} holds arrays {sorted(f.files)}; expected exactly one of "
                f"{list(KINDS)}"
            )
        found = present[0]
        if kind is not None and kind != found:
            raise InputError(
                f"--kind {kind} but {str(path)!r} holds an array {found!r}; expected an "
                f"array named {kind!r}"
            )
        out = {"kind": found, "array": f[found]}
        if "extent" in f.files:
            out["extent"] = f["extent"]
        if all(k in f.files for k in ("xmin", "xmax", "ymin", "ymax")):
            out["corners"] = tuple(float(f[k]) for k in ("xmin", "xmax", "ymin", "ymax"))
        if "obstacle_mask" in f.files:
            out["obstacle_mask"] = f["obstacle_mask"]
        return out


def load_grid(
    path,
    *,
    kind: str | None = None,
    extent=None,
    orientation: str = "lower",
    lonlat: bool = False,
) -> TerrainGrid:
    """Read a traversability or elevation grid from a ``.csv``, ``.npy`` or ``.npz`` file.

    Parameters
    ----------
    path : str or Path
    kind : {"traversability", "elevation"} or None
        What the values are. None: the NPZ array's name, or ``"traversability"`` for CSV
        and NPY files.
    extent : (x1_min, x1_max, x2_min, x2_max) or None
        Coordinates of the first and last cell centres. Required unless the NPZ carries
        its own; given, it overrides the NPZ's.
    orientation : {"lower", "upper", "ij"}
        How the file's array axes map to x1 and x2 (module docstring). Ignored for an NPZ
        whose extent comes from ``xmin, xmax, ymin, ymax``.
    lonlat : bool
        The extent is longitude/latitude in degrees: project it to kilometres east and
        north of the extent's south-west corner (:func:`lonlat_extent_to_km`).

    Returns
    -------
    TerrainGrid
    """
    path = Path(path)
    if kind is not None and kind not in KINDS:
        raise InputError(f"kind {kind!r}; expected one of {KINDS}")
    if not path.is_file():
        where = "" if path.is_absolute() else f" (relative to the current folder {Path.cwd()})"
        raise InputError(
            f"terrain file {str(path)!r} does not exist{where}; expected a readable file "
            "(the config's relative paths name files of the workflow's folder)"
        )
    suffix = path.suffix.lower()
    mask = None
    corners = None
    file_extent = None
    if suffix == ".csv":
        array, found = _read_csv(path), kind or "traversability"
    elif suffix == ".npy":
        try:
            array = np.load(path, allow_pickle=False)
        except (OSError, ValueError) as exc:
            raise InputError(f"cannot read {str(path)!r} as an NPY array ({exc})") from None
        found = kind or "traversability"
    elif suffix == ".npz":
        rec = _read_npz(path, kind)
        array, found = rec["array"], rec["kind"]
        mask = rec.get("obstacle_mask")
        corners = rec.get("corners")
        file_extent = rec.get("extent")
    else:
        raise InputError(
            f"terrain file {str(path)!r} has suffix {suffix!r}; expected .csv, .npy or .npz"
        )
    name = f"{found} grid in {path.name}"
    if np.ndim(array) != 2:
        raise InputError(
            f"{name} has shape {np.shape(array)}; expected a 2-D grid of at least 2 x 2"
        )
    if extent is None and corners is not None:
        x_first, x_last, y_first, y_last = corners
        orientation = "upper" if y_first > y_last else "lower"
        if x_first > x_last:
            array = np.asarray(array)[:, ::-1]
            mask = None if mask is None else np.asarray(mask)[:, ::-1]
        ext = (
            min(x_first, x_last),
            max(x_first, x_last),
            min(y_first, y_last),
            max(y_first, y_last),
        )
        extent = check_extent(ext, f"extent stored in {path.name}")
    elif extent is None and file_extent is not None:
        extent = check_extent(file_extent, f"extent stored in {path.name}")
    elif extent is None:
        raise InputError(
            f"{path.name} carries no extent; expected --extent XMIN XMAX YMIN YMAX "
            "(or an NPZ with 'extent' or 'xmin, xmax, ymin, ymax')"
        )
    else:
        extent = check_extent(extent)
    # checked in the file's layout, so that an index in a message is the file's (row, column)
    values = to_pfnav_layout(_check_grid(np.asarray(array), name, found), orientation)
    if mask is not None:
        mask = to_pfnav_layout(np.asarray(mask), orientation)
        if mask.shape != values.shape or mask.dtype != bool:
            raise InputError(
                f"obstacle_mask in {path.name} has shape {mask.shape} and dtype {mask.dtype}; "
                f"expected a boolean array of the grid's shape"
            )
    units = ""
    if lonlat:
        extent, units = lonlat_extent_to_km(extent), "km"
    return TerrainGrid(values, extent, found, mask, str(path), units)


def lonlat_extent_to_km(extent) -> tuple[float, float, float, float]:
    """Local flat projection of a longitude/latitude extent (degrees) to kilometres.

    x1 = R cos(lat_mid) (lon - lon_min), x2 = R (lat - lat_min), with R the mean Earth
    radius; over a few tens of kilometres its distortion is below 0.1 %.
    """
    lon0, lon1, lat0, lat1 = check_extent(extent)
    if not (-180 <= lon0 and lon1 <= 180 and -90 <= lat0 and lat1 <= 90):
        raise InputError(
            f"extent {[lon0, lon1, lat0, lat1]} with --lonlat; expected longitudes in "
            "[-180, 180] and latitudes in [-90, 90] degrees"
        )
    per_deg = EARTH_RADIUS_KM * math.pi / 180
    kx = per_deg * math.cos(math.radians(0.5 * (lat0 + lat1)))
    return (0.0, kx * (lon1 - lon0), 0.0, per_deg * (lat1 - lat0))


def load_jacksboro_dem() -> TerrainGrid:
    """matplotlib's sample DEM ``jacksboro_fault_dem.npz`` (344 x 403 cells, 3 arc-second).

    Returns the elevation (metres) as a :class:`TerrainGrid` of shape (403, 344) in
    pfnav's convention, with x1 east and x2 north in kilometres from the south-west corner.
    """
    from matplotlib import cbook

    path = cbook.get_sample_data("jacksboro_fault_dem.npz", asfileobj=False)
    grid = load_grid(path, kind="elevation", lonlat=True)
    return replace(grid, source="matplotlib sample data: jacksboro_fault_dem.npz")


def terrain_of(spec: dict) -> TerrainGrid:
    """The grid a config's terrain ``spec`` names: a file (``file``, with ``kind``,
    ``extent``, ``orientation``; relative to the folder snakemake runs in) or matplotlib's
    DEM (``source: jacksboro``)."""
    if spec.get("source") == "jacksboro":
        return load_jacksboro_dem()
    return load_grid(
        spec["file"],
        kind=spec.get("kind"),
        extent=spec.get("extent"),
        orientation=spec.get("orientation", "lower"),
    )


# -- elevation -> traversability ------------------------------------------------------------
def normalise(values) -> np.ndarray:
    """``(z - min z) / (max z - min z)``; all zeros for a constant array."""
    z = np.asarray(values, dtype=float)
    lo, hi = float(z.min()), float(z.max())
    return np.zeros_like(z) if hi <= lo else (z - lo) / (hi - lo)


def slope(elevation, spacing) -> np.ndarray:
    """``|grad e|`` by central differences (one-sided at the edges), shape ``(n1, n2)``.

    ``spacing`` is the cell spacing ``(d1, d2)`` in the same length units as ``e`` for a
    true gradient (any common unit once normalised).
    """
    e = np.asarray(elevation, dtype=float)
    g1, g2 = np.gradient(e, float(spacing[0]), float(spacing[1]))
    return np.hypot(g1, g2, out=g1)


def roughness(elevation, window: int = 3) -> np.ndarray:
    """Standard deviation of ``e`` over a ``window x window`` block of cells around each cell.

    Edges are handled by reflecting the grid (``scipy.ndimage.uniform_filter``,
    mode ``"reflect"``).
    """
    window = int(window)
    if window < 2:
        raise InputError(f"roughness window {window!r}; expected an integer >= 2 cells")
    e = np.asarray(elevation, dtype=float)
    mean = uniform_filter(e, size=window, mode="reflect")
    mean_sq = np.square(e)
    uniform_filter(mean_sq, size=window, mode="reflect", output=mean_sq)
    np.square(mean, out=mean)
    mean_sq -= mean
    del mean
    np.maximum(mean_sq, 0.0, out=mean_sq)
    return np.sqrt(mean_sq, out=mean_sq)


def check_weights(weights) -> np.ndarray:
    w = np.asarray(weights, dtype=float).ravel()
    if w.size != 3 or not np.all(np.isfinite(w)) or np.any(w < 0) or not w.sum() > 0:
        raise InputError(
            f"weights {np.asarray(weights).ravel().tolist()}; expected 3 non-negative numbers "
            "(elevation, slope, roughness), not all zero"
        )
    return w / w.sum()


def traversability_from_elevation(
    elevation, extent, weights=DEFAULT_WEIGHTS, window: int = 3
) -> np.ndarray:
    """``b = w_e N(e) + w_s N(|grad e|) + w_r N(roughness)`` (module docstring), in [0, 1].

    Parameters
    ----------
    elevation : array_like, shape (n1, n2)
        Axis 0 along x1.
    extent : (x1_min, x1_max, x2_min, x2_max)
    weights : 3 non-negative numbers
        Weights of normalised elevation, slope and roughness; normalised to sum to 1.
    window : int
        Roughness window in cells.

    Returns
    -------
    ndarray, shape (n1, n2)
    """
    e = _check_grid(np.asarray(elevation), "elevation grid", "elevation")
    w = check_weights(weights)
    a1, a2 = grid_axes(e.shape, check_extent(extent))
    # in place, one component at a time: a few map-sized arrays at most (a 4000 x 4000 DEM)
    b = np.zeros(e.shape)
    if w[1] > 0:
        add_normalised(b, slope(e, (a1[1] - a1[0], a2[1] - a2[0])), w[1])
    if w[2] > 0:
        add_normalised(b, roughness(e, window), w[2])
    add_normalised(b, e, w[0])  # last: it consumes e
    return np.clip(b, 0.0, 1.0, out=b)


def add_normalised(out: np.ndarray, z: np.ndarray, weight: float) -> None:
    """``out += weight * N(z)`` with ``N`` of :func:`normalise`, overwriting ``z``."""
    lo, hi = float(z.min()), float(z.max())
    if hi > lo and weight > 0:
        z -= lo
        z *= weight / (hi - lo)
        out += z


def traversability_grid(
    grid: TerrainGrid, weights=DEFAULT_WEIGHTS, window: int = 3, normalise_max: bool = False
) -> np.ndarray:
    """Traversability cell values of a grid: as read, or derived from its elevation.

    ``normalise_max`` divides traversability values by their maximum (the authors' code
    does this with its sheets); it has no effect on an elevation grid (already in [0, 1]).
    """
    if grid.kind == "elevation":
        return traversability_from_elevation(grid.values, grid.extent, weights, window)
    values = check_traversability_values(grid.values, f"traversability grid in {grid.source}")
    if normalise_max:
        top = values.max()
        if not top > 0:
            raise InputError(
                f"traversability grid in {grid.source} is all zero; expected a positive cell "
                "to normalise by"
            )
        values = values / top
    return values


def cell_edges(values, extent) -> tuple[float, float, float, float]:
    """``imshow`` extent (outer cell edges) of a grid whose centres span ``extent``."""
    n1, n2 = np.shape(values)
    h1 = 0.5 * (extent[1] - extent[0]) / (n1 - 1)
    h2 = 0.5 * (extent[3] - extent[2]) / (n2 - 1)
    return (extent[0] - h1, extent[1] + h1, extent[2] - h2, extent[3] + h2)


# -- hard obstacles ----------------------------------------------------------------------------
class MaskObstacle:
    """Hard obstacle given as a boolean mask of grid cells, usable wherever a Disc is.

    A cell is the rectangle of one spacing around its centre. ``contains(x, margin)`` is
    true where the nearest cell centre to ``x`` is blocked, or (``margin > 0``) where a
    blocked cell centre lies within ``margin + half a cell diagonal`` of ``x``, a
    conservative inflation.

    Parameters
    ----------
    mask : ndarray of bool, shape (n1, n2)
        Axis 0 along x1.
    extent : (x1_min, x1_max, x2_min, x2_max)
    label : str
        What a blocked cell is, for messages.
    """

    def __init__(self, mask, extent, label: str = "cell of the obstacle mask"):
        mask = np.asarray(mask)
        if mask.ndim != 2 or mask.dtype != bool:
            raise InputError(
                f"obstacle mask has shape {mask.shape} and dtype {mask.dtype}; expected a "
                "2-D boolean array"
            )
        self.mask = mask
        self.label = label
        self.extent = check_extent(extent)
        self.axes = grid_axes(mask.shape, self.extent)
        self.spacing = np.array(
            [self.axes[0][1] - self.axes[0][0], self.axes[1][1] - self.axes[1][0]]
        )
        # The nearest blocked centre to a point whose nearest centre is free is always a
        # blocked cell with a free 8-neighbour (a neighbour one step towards the point is
        # closer otherwise), so the tree holds only those: a large mask's interior is left out.
        edge = mask & ~binary_erosion(mask, structure=np.ones((3, 3), bool), border_value=1)
        i, j = np.nonzero(edge)
        self._blocked = np.column_stack([self.axes[0][i], self.axes[1][j]])
        self._tree = cKDTree(self._blocked) if self._blocked.size else None

    #: position coordinates of the state the mask lives in (as :attr:`pfnav.world.sets.Disc.dims`)
    dims = (0, 1)

    def towards(self, x) -> np.ndarray:
        """Unit vectors from the points ``x`` to the nearest blocked cell, ``(N, 2)``."""
        p = np.atleast_2d(np.asarray(x, dtype=float))[:, :2]
        if self._tree is None:
            raise InputError(f"the obstacle mask has no {self.label}; expected a blocked cell")
        _, k = self._tree.query(p, k=1)
        diff = self._blocked[k] - p
        return diff / np.maximum(np.linalg.norm(diff, axis=1, keepdims=True), 1e-300)

    def contains(self, x, margin: float = 0.0) -> np.ndarray:
        p = np.atleast_2d(np.asarray(x, dtype=float))[:, :2]
        cell = nearest_cell(self.axes, self.spacing, p)
        inside = self.mask[cell[:, 0], cell[:, 1]]
        if margin > 0 and self._tree is not None:
            reach = margin + 0.5 * float(np.hypot(*self.spacing))
            dist, _ = self._tree.query(p, k=1, distance_upper_bound=reach)
            inside = inside | np.isfinite(dist)
        return inside


def obstacle_cells(values_shape, extent, obstacles, mask=None) -> np.ndarray:
    """Boolean grid ``(n1, n2)`` of cells whose centres lie in any obstacle (or the mask).

    Each disc is tested on the cells of its bounding box only, so the cost is the discs'
    area in cells, not one map-sized array of points per call (a 4000 x 4000 map).
    """
    a1, a2 = grid_axes(values_shape, extent)
    blocked = np.zeros(tuple(values_shape), dtype=bool) if mask is None else mask.copy()
    for obs in obstacles:
        r = float(obs.radius)
        c = np.asarray(obs.centre, dtype=float)
        i = slice(np.searchsorted(a1, c[0] - r), np.searchsorted(a1, c[0] + r, side="right"))
        j = slice(np.searchsorted(a2, c[1] - r), np.searchsorted(a2, c[1] + r, side="right"))
        p1, p2 = np.meshgrid(a1[i], a2[j], indexing="ij")
        if p1.size:
            inside = obs.contains(np.column_stack([p1.ravel(), p2.ravel()]))
            blocked[i, j] |= inside.reshape(p1.shape)
    return blocked


def discs_from_triples(values) -> tuple[Disc, ...]:
    """Discs from a flat sequence ``X Y R X Y R ...`` (the CLI's ``--obstacle``)."""
    vals = [float(v) for v in values]
    if len(vals) % 3:
        raise InputError(f"--obstacle got {len(vals)} numbers {vals}; expected triples X Y R")
    out = []
    for k in range(0, len(vals), 3):
        x, y, r = vals[k : k + 3]
        if not (np.isfinite(x) and np.isfinite(y) and np.isfinite(r) and r > 0):
            raise InputError(
                f"obstacle ({x:g}, {y:g}, {r:g}); expected a finite centre and a radius > 0"
            )
        out.append(Disc((x, y), r))
    return tuple(out)
