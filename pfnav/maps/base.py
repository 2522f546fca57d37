"""The reader registry of :mod:`pfnav.maps` and the options readers take."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class MapOptions:
    """How to read a map file (the command line's terrain options).

    Attributes
    ----------
    kind : {"traversability", "elevation"} or None
        What the values are (None: the format's default).
    extent : 4 numbers or None
        Grids only (CSV/NPY/NPZ): first and last cell centres.
    orientation : {"lower", "upper", "ij"}
        Grids only.
    lonlat : bool
        Grids only: the extent is longitude/latitude (flat local projection to km).
    band : int
        GeoTIFF: the band to read (1-based).
    unknown : {"obstacle", "free"}
        ROS maps: what an unknown cell is.
    """

    kind: str | None = None
    extent: tuple | None = None
    orientation: str = "lower"
    lonlat: bool = False
    band: int = 1
    unknown: str = "obstacle"


#: suffix -> reader(path, options) -> TerrainGrid
READERS: dict = {}
#: options each reader uses, beyond ``kind`` (others given by the user are an error)
USES: dict = {}


def reader(*suffixes: str, uses: tuple[str, ...] = ()):
    """Register a reader for the file suffixes (lower case, with the dot)."""

    def register(fn):
        for suffix in suffixes:
            READERS[suffix] = fn
            USES[suffix] = set(uses) | {"kind"}
        return fn

    return register
