"""Map files: one reader per format, chosen by the file's suffix (:data:`READERS`).

=====================  =========================================================
suffix                 reader
=====================  =========================================================
``.csv .npy .npz``     :func:`pfnav.maps.grids.load_grid` (grids, extent given)
``.tif .tiff``         :func:`pfnav.maps.geotiff.read_geotiff` (rasterio; CRS, nodata)
``.yaml .yml``         :func:`pfnav.maps.ros.read_ros_map` (ROS map_server YAML + PGM)
=====================  =========================================================

Every reader returns a :class:`pfnav.maps.grids.TerrainGrid` in pfnav's layout (axis 0
along x1 = east, x2 = north, cell centres spanning ``extent``), with hard-obstacle cells
(nodata, occupied, unknown if so chosen) in ``obstacle_mask`` and, when the file has a
CRS, a :class:`GeoReference` that maps planning coordinates back to the file's CRS.
"""

from __future__ import annotations

from pathlib import Path

from pfnav.errors import InputError
from pfnav.maps import geotiff, ros
from pfnav.maps.base import READERS, USES, MapOptions, reader
from pfnav.maps.georef import GeoReference
from pfnav.maps.grids import TerrainGrid, load_grid

__all__ = ["READERS", "GeoReference", "MapOptions", "geotiff", "read_map", "reader", "ros"]


@reader(".csv", ".npy", ".npz", uses=("extent", "orientation", "lonlat"))
def _read_grid(path: Path, options: MapOptions) -> TerrainGrid:
    return load_grid(
        path,
        kind=options.kind,
        extent=options.extent,
        orientation=options.orientation,
        lonlat=options.lonlat,
    )


_DEFAULTS = MapOptions()
_FLAGS = {
    "extent": "--extent",
    "orientation": "--orientation",
    "lonlat": "--lonlat",
    "band": "--band",
    "unknown": "--unknown",
}


def read_map(path, options: MapOptions | None = None) -> TerrainGrid:
    """Read any supported map file (module docstring) into a :class:`TerrainGrid`.

    Raises
    ------
    InputError
        A missing file, an unknown suffix, an option the format does not use (e.g.
        ``--extent`` for a GeoTIFF, whose geotransform gives it), or the reader's errors.
    """
    options = options or _DEFAULTS
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix not in READERS:
        raise InputError(
            f"terrain file {str(path)!r} has suffix {suffix!r}; expected one of "
            f"{', '.join(sorted(READERS))}"
        )
    if not path.is_file():
        raise InputError(f"terrain file {str(path)!r} does not exist; expected a readable file")
    for name, flag in _FLAGS.items():
        if name not in USES[suffix] and getattr(options, name) != getattr(_DEFAULTS, name):
            raise InputError(
                f"{flag} {getattr(options, name)!r} does not apply to a {suffix} file; "
                f"expected it left out"
                + (" (the geotransform gives the extent)" if name == "extent" else "")
            )
    return READERS[suffix](path, options)
