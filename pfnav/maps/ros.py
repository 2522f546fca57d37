"""ROS ``map_server`` maps: a YAML file naming a PGM image, its resolution and origin.

YAML keys (as map_server reads them): ``image`` (path, relative to the YAML file),
``resolution`` (metres per cell), ``origin`` ``[x, y, yaw]`` (the pose of the lower-left
cell's lower-left corner; ``yaw`` must be 0, a rotated map is refused), ``negate`` (0/1),
``occupied_thresh``, ``free_thresh`` and optional ``mode`` (``trinary``, the default, or
``scale``). No CRS: plans are in the map frame's metres, without GeoJSON.

Grey level -> occupancy -> traversability (documented mapping). For a pixel value ``x``
of a PGM with maximum ``maxval``, map_server's occupancy probability is
``p = (maxval - x) / maxval`` (``p = x / maxval`` with ``negate: 1``): white is free,
black occupied. Then

* ``p > occupied_thresh``: **occupied**, a hard obstacle (``obstacle_mask``);
* ``p < free_thresh``: **free**, with traversability ``b = p / occupied_thresh`` (0 for
  white, rising linearly with darkness; a cost map's grey shades become costs);
* otherwise (``trinary`` mode): **unknown**, an obstacle with ``--unknown obstacle``
  (default) or free with the same ``b = p / occupied_thresh`` with ``--unknown free``;
  in ``scale`` mode these cells are free with that ``b``.

So ``b`` lies in ``[0, 1]`` on every cell that is not an obstacle. The image's row 0 is
the top (+y) edge, as map_server reads it.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from pfnav.errors import InputError
from pfnav.maps.base import MapOptions, reader
from pfnav.maps.grids import TerrainGrid, check_extent, to_pfnav_layout

UNKNOWN = ("obstacle", "free")
MODES = ("trinary", "scale")
REQUIRED = ("image", "resolution", "origin", "occupied_thresh", "free_thresh")


def _tokens(data: bytes, count: int, name: str):
    """The first ``count`` whitespace-separated header tokens of a PGM (comments skipped)
    and the offset just past the single whitespace byte after the last one."""
    out, i, n = [], 0, len(data)
    while len(out) < count:
        while i < n and data[i : i + 1].isspace():
            i += 1
        if i < n and data[i : i + 1] == b"#":
            while i < n and data[i : i + 1] not in (b"\n", b"\r"):
                i += 1
            continue
        j = i
        while j < n and not data[j : j + 1].isspace():
            j += 1
        if j == i:
            raise InputError(f"{name} ends inside its header; expected a complete PGM header")
        out.append(data[i:j])
        i = j
    return out, i + 1


def read_pgm(path: Path) -> tuple[np.ndarray, int]:
    """A binary (P5) or ASCII (P2) PGM image: ``(array (rows, cols), maxval)``."""
    data = Path(path).read_bytes()
    name = Path(path).name
    magic = data[:2]
    if magic not in (b"P5", b"P2"):
        raise InputError(f"{name} starts with {magic!r}; expected a PGM image (magic P5 or P2)")
    tokens, offset = _tokens(data, 4, name)
    try:
        width, height, maxval = (int(t) for t in tokens[1:])
    except ValueError:
        raise InputError(f"{name} has a header {tokens!r}; expected width height maxval") from None
    if width < 2 or height < 2 or not 0 < maxval < 65536:
        raise InputError(
            f"{name} is {width} x {height} with maxval {maxval}; expected at least 2 x 2 "
            "cells and 0 < maxval < 65536"
        )
    if magic == b"P2":
        pixels = np.array(data[offset:].split(), dtype=np.int64)
    else:
        dtype = np.dtype(">u2") if maxval > 255 else np.dtype("u1")
        pixels = np.frombuffer(data, dtype=dtype, count=-1, offset=offset)
    if pixels.size < width * height:
        raise InputError(
            f"{name} holds {pixels.size} pixels; expected {width} x {height} = {width * height}"
        )
    return pixels[: width * height].reshape(height, width).astype(np.int64), maxval


def _number(meta: dict, key: str, name: str) -> float:
    try:
        value = float(meta[key])
    except (TypeError, ValueError):
        raise InputError(f"{key}: {meta[key]!r} in {name}; expected a number") from None
    if not np.isfinite(value):
        raise InputError(f"{key}: {meta[key]!r} in {name}; expected a finite number")
    return value


@reader(".yaml", ".yml", uses=("unknown",))
def read_ros_map(path: Path, options: MapOptions) -> TerrainGrid:
    """Read a map_server YAML + PGM pair (module docstring) into a :class:`TerrainGrid`."""
    import yaml

    name = path.name
    if options.kind not in (None, "traversability"):
        raise InputError(
            f"--kind {options.kind} for the ROS map {name}; expected traversability (an "
            "occupancy map holds no elevation)"
        )
    if options.unknown not in UNKNOWN:
        raise InputError(f"--unknown {options.unknown!r}; expected one of {UNKNOWN}")
    try:
        meta = yaml.safe_load(path.read_text())
    except yaml.YAMLError as exc:
        raise InputError(f"cannot read {name} as YAML ({str(exc).splitlines()[0]})") from None
    if not isinstance(meta, dict):
        raise InputError(f"{name} holds {type(meta).__name__}; expected a map_server mapping")
    missing = [k for k in REQUIRED if k not in meta]
    if missing:
        raise InputError(f"{name} lacks {missing}; expected the map_server keys {list(REQUIRED)}")
    res = _number(meta, "resolution", name)
    if res <= 0:
        raise InputError(f"resolution: {res:g} in {name}; expected metres per cell > 0")
    origin = meta["origin"]
    if not isinstance(origin, list | tuple) or len(origin) != 3:
        raise InputError(f"origin: {origin!r} in {name}; expected [x, y, yaw]")
    ox, oy, yaw = (_number({"origin": v}, "origin", name) for v in origin)
    if yaw != 0:
        raise InputError(
            f"origin yaw {yaw:g} in {name}; expected 0 (a rotated map is not supported)"
        )
    occ, free = _number(meta, "occupied_thresh", name), _number(meta, "free_thresh", name)
    if not 0 <= free <= occ <= 1 or occ == 0:
        raise InputError(
            f"free_thresh {free:g} and occupied_thresh {occ:g} in {name}; expected "
            "0 <= free_thresh <= occupied_thresh <= 1 and occupied_thresh > 0"
        )
    negate = int(meta.get("negate", 0))
    if negate not in (0, 1):
        raise InputError(f"negate: {meta.get('negate')!r} in {name}; expected 0 or 1")
    mode = str(meta.get("mode", "trinary"))
    if mode not in MODES:
        raise InputError(f"mode: {mode!r} in {name}; expected one of {MODES}")
    image = Path(str(meta["image"]))
    image = image if image.is_absolute() else path.parent / image
    if not image.is_file():
        raise InputError(
            f"image {str(image)!r} named in {name} does not exist; expected the PGM next to "
            "the YAML (or its path in 'image')"
        )
    pixels, maxval = read_pgm(image)
    p = pixels / maxval if negate else (maxval - pixels) / maxval
    occupied = p > occ
    unknown = ~occupied & (p >= free) if mode == "trinary" else np.zeros_like(occupied)
    blocked = occupied | (unknown if options.unknown == "obstacle" else False)
    if blocked.all():
        raise InputError(f"every cell of {image.name} is occupied or unknown; expected free cells")
    b = np.where(blocked, 1.0, np.clip(p / occ, 0.0, 1.0))
    h, w = pixels.shape
    extent = check_extent(
        (ox + 0.5 * res, ox + (w - 0.5) * res, oy + 0.5 * res, oy + (h - 0.5) * res),
        f"extent of {name}",
    )
    mask = to_pfnav_layout(blocked, "upper")
    label = "occupied cell" + (" or unknown cell" if options.unknown == "obstacle" else "")
    return TerrainGrid(
        to_pfnav_layout(b, "upper"),
        extent,
        "traversability",
        mask if mask.any() else None,
        str(path),
        "m",
        None,
        f"{label} of {image.name}",
    )
