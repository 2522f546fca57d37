"""GeoTIFF rasters through rasterio: extent from the geotransform, CRS, nodata -> obstacles.

* **Orientation.** The geotransform ``x = c + a col + b row, y = f + d col + e row`` must
  have ``b = d = 0`` (north-up or south-up, no rotation: a rotated raster is refused with
  a message, warp it first). With ``e < 0`` (north-up, the usual) row 0 is the north edge;
  the grid is returned in pfnav's layout (axis 0 east, axis 1 north), cell centres from
  ``c + a/2`` to ``c + a (width - 1/2)`` and likewise in y.
* **CRS.** A projected CRS is planned in as it is (its metres, or its linear unit). A
  geographic CRS (degrees) is reprojected, bilinearly, with ``rasterio.warp.reproject``
  onto a regular grid of the same number of cells in a local transverse Mercator CRS
  centred on the raster (:func:`pfnav.maps.georef.local_metric_crs`), so planning is in
  true metres; cells that fall outside the source become nodata. A raster without CRS is
  planned in its geotransform's units (no GeoJSON, no ``--lonlat-points``).
* **Nodata** (the band's nodata value, its mask, or a non-finite value) marks the cell as a
  hard obstacle (``obstacle_mask``); its value is filled from the nearest valid cell so
  that slope and roughness stay finite next to it. All nodata is an error.
* **Band.** ``options.band`` (1-based); ``kind`` defaults to ``"elevation"``.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from scipy.ndimage import distance_transform_edt

from pfnav.errors import InputError
from pfnav.maps.base import MapOptions, reader
from pfnav.maps.georef import GeoReference, linear_units, local_metric_crs
from pfnav.maps.grids import KINDS, TerrainGrid, check_extent, to_pfnav_layout
from pfnav.world.terrain import check_traversability_values


def fill_from_nearest(values: np.ndarray, invalid: np.ndarray) -> np.ndarray:
    """``values`` with each ``invalid`` cell set to its nearest valid cell's value."""
    if not invalid.any():
        return values
    idx = distance_transform_edt(invalid, return_distances=False, return_indices=True)
    return values[tuple(idx)]


def _read_band(ds, band: int):
    data = ds.read(band, masked=True).astype(np.float64)
    invalid = np.ma.getmaskarray(data) | ~np.isfinite(np.ma.getdata(data))
    return np.ma.getdata(data).copy(), invalid


def _reproject_to_metric(ds, values, invalid):
    """Bilinear reprojection of a geographic raster to a local transverse Mercator grid."""
    from rasterio.warp import Resampling, reproject, transform_bounds

    left, bottom, right, top = ds.bounds
    lon0, lat0 = 0.5 * (left + right), 0.5 * (bottom + top)
    dst_crs = local_metric_crs(lon0, lat0)
    x0, y0, x1, y1 = transform_bounds(ds.crs, dst_crs, left, bottom, right, top, densify_pts=21)
    from rasterio.transform import from_bounds

    height, width = values.shape
    transform = from_bounds(x0, y0, x1, y1, width, height)
    src = np.where(invalid, np.nan, values)
    dst = np.full((height, width), np.nan)
    reproject(
        src,
        dst,
        src_transform=ds.transform,
        src_crs=ds.crs,
        src_nodata=np.nan,
        dst_transform=transform,
        dst_crs=dst_crs,
        dst_nodata=np.nan,
        resampling=Resampling.bilinear,
    )
    return dst, ~np.isfinite(dst), transform, dst_crs


@reader(".tif", ".tiff", uses=("band",))
def read_geotiff(path: Path, options: MapOptions) -> TerrainGrid:
    """Read one band of a GeoTIFF (module docstring) into a :class:`TerrainGrid`."""
    import rasterio
    from rasterio.errors import RasterioIOError

    kind = options.kind or "elevation"
    if kind not in KINDS:
        raise InputError(f"kind {kind!r}; expected one of {KINDS}")
    try:
        ds = rasterio.open(path)
    except RasterioIOError as exc:
        msg = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        raise InputError(f"cannot read {str(path)!r} as a GeoTIFF ({msg})") from None
    with ds:
        if not 1 <= int(options.band) <= ds.count:
            raise InputError(
                f"--band {options.band!r}; {path.name} has {ds.count} band(s), expected 1 to "
                f"{ds.count}"
            )
        t = ds.transform
        if t.b != 0 or t.d != 0:
            raise InputError(
                f"{path.name} has a rotated geotransform (row/column terms b = {t.b:g}, "
                f"d = {t.d:g}); expected a north-up raster without rotation (b = d = 0; "
                "warp it first, e.g. gdalwarp)"
            )
        if t.a == 0 or t.e == 0:
            raise InputError(
                f"{path.name} has a degenerate geotransform (pixel size {t.a:g} x {t.e:g}); "
                "expected non-zero pixel sizes"
            )
        if ds.width < 2 or ds.height < 2:
            raise InputError(
                f"{path.name} has {ds.height} x {ds.width} cells; expected at least 2 x 2"
            )
        values, invalid = _read_band(ds, int(options.band))
        if invalid.all():
            raise InputError(
                f"every cell of band {options.band} of {path.name} is nodata; expected some "
                "valid cells"
            )
        georef, units = None, ""
        if ds.crs is not None and ds.crs.is_geographic:
            values, invalid, t, planning = _reproject_to_metric(ds, values, invalid)
            georef, units = GeoReference(ds.crs.to_wkt(), planning), "m"
        elif ds.crs is not None:
            georef = GeoReference(ds.crs.to_wkt(), ds.crs.to_wkt())
            units = linear_units(ds.crs.to_wkt())
    if invalid.all():
        raise InputError(f"every cell of {path.name} is nodata after reprojection")
    h, w = values.shape
    xs = (t.c + 0.5 * t.a, t.c + (w - 0.5) * t.a)
    ys = (t.f + 0.5 * t.e, t.f + (h - 0.5) * t.e)
    values = fill_from_nearest(values, invalid)
    if t.a < 0:  # columns running west: flip to east
        values, invalid = values[:, ::-1], invalid[:, ::-1]
    orientation = "upper" if t.e < 0 else "lower"  # row 0 north (usual) or south
    extent = check_extent((min(xs), max(xs), min(ys), max(ys)), f"extent of {path.name}")
    name = f"{kind} band {options.band} of {path.name}"
    if kind == "traversability":
        values = check_traversability_values(values, name)
    mask = to_pfnav_layout(invalid, orientation)
    return TerrainGrid(
        to_pfnav_layout(values, orientation),
        extent,
        kind,
        mask if mask.any() else None,
        str(path),
        units,
        georef,
        f"nodata cell of {path.name}",
    )
