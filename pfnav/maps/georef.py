"""Coordinate reference systems of map files (pyproj): where a plan is, on the Earth."""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np

from pfnav.errors import InputError


def local_metric_crs(lon: float, lat: float) -> str:
    """A transverse Mercator CRS in metres centred at ``(lon, lat)`` (WGS84), as PROJ text.

    Its scale error is below 0.01 % within 90 km of the centre, so a geographic raster of
    a few tens of kilometres is planned in true metres.
    """
    return (
        f"+proj=tmerc +lat_0={lat:.10f} +lon_0={lon:.10f} +k=1 +x_0=0 +y_0=0 "
        "+datum=WGS84 +units=m +no_defs +type=crs"
    )


def crs_label(crs) -> str:
    """``"EPSG:32616"`` when the CRS has an EPSG code, else its name."""
    from pyproj import CRS

    crs = CRS.from_user_input(crs)
    code = crs.to_epsg()
    return f"EPSG:{code}" if code is not None else crs.name


def linear_units(crs) -> str:
    """The length unit of a projected CRS's axes, short (``"m"``, ``"ft"``, ...)."""
    from pyproj import CRS

    crs = CRS.from_user_input(crs)
    unit = crs.axis_info[0].unit_name if crs.axis_info else ""
    return {"metre": "m", "meter": "m", "foot": "ft", "US survey foot": "ftUS"}.get(unit, unit)


@dataclass(frozen=True)
class GeoReference:
    """The input file's CRS and the metric CRS pfnav plans in.

    Attributes
    ----------
    input_crs : str
        WKT of the file's CRS (the GeoJSON output is in it).
    planning_crs : str
        WKT or PROJ text of the CRS whose coordinates are the plan's ``x1, x2``: the
        input's own when it is projected, a local transverse Mercator
        (:func:`local_metric_crs`) when it is geographic.
    """

    input_crs: str
    planning_crs: str

    @cached_property
    def _to_input(self):
        from pyproj import Transformer

        return Transformer.from_crs(self.planning_crs, self.input_crs, always_xy=True)

    @cached_property
    def _from_lonlat(self):
        from pyproj import Transformer

        return Transformer.from_crs("EPSG:4326", self.planning_crs, always_xy=True)

    @property
    def input_label(self) -> str:
        return crs_label(self.input_crs)

    @property
    def input_is_geographic(self) -> bool:
        from pyproj import CRS

        return bool(CRS.from_user_input(self.input_crs).is_geographic)

    def to_input(self, xy) -> np.ndarray:
        """Planning coordinates ``(N, 2)`` -> the input CRS ``(N, 2)`` (x/east or lon first)."""
        xy = np.atleast_2d(np.asarray(xy, dtype=float))
        x, y = self._to_input.transform(xy[:, 0], xy[:, 1])
        return np.column_stack([x, y])

    def from_lonlat(self, lonlat, name: str = "point") -> np.ndarray:
        """A longitude/latitude point (degrees, WGS84) -> planning coordinates ``(2,)``."""
        p = np.asarray(lonlat, dtype=float).ravel()
        if p.size != 2 or not np.all(np.isfinite(p)) or abs(p[0]) > 180 or abs(p[1]) > 90:
            raise InputError(
                f"{name} {np.asarray(lonlat).ravel().tolist()} with --lonlat-points; expected "
                "LON LAT in degrees (|lon| <= 180, |lat| <= 90)"
            )
        x, y = self._from_lonlat.transform(p[0], p[1])
        return np.array([float(x), float(y)])


def geojson_crs(crs) -> dict:
    """The (2008 GeoJSON) named-CRS member for a CRS: its EPSG URN, CRS84 for lon/lat."""
    from pyproj import CRS

    crs = CRS.from_user_input(crs)
    code = crs.to_epsg()
    if code == 4326:
        name = "urn:ogc:def:crs:OGC:1.3:CRS84"  # lon, lat order, as written
    elif code is not None:
        name = f"urn:ogc:def:crs:EPSG::{code}"
    else:
        name = crs.to_wkt()
    return {"type": "name", "properties": {"name": name}}


def path_geojson(georef: GeoReference, path, properties: dict) -> dict:
    """A FeatureCollection holding the path as one LineString in the input's CRS.

    ``path`` is ``(K, 2)`` in planning coordinates; the coordinates written are those of
    the input file's CRS (x/east or longitude first), so the line overlays the input map.
    """
    coords = georef.to_input(path)
    return {
        "type": "FeatureCollection",
        "crs": geojson_crs(georef.input_crs),
        "features": [
            {
                "type": "Feature",
                "geometry": {"type": "LineString", "coordinates": coords.tolist()},
                "properties": properties,
            }
        ],
    }
