"""Real-world map files that ``pfnav plan`` must plan with its defaults (issue 20).

Each test writes a map as a user would have it and runs the command line as a subprocess
with the task only (start, goal, goal radius): no ``--rbf``, ``--budget`` or ``--gamma``.

* A ROS ``map_server`` occupancy map of a building floor (YAML + PGM, 0.05 m cells,
  20 m x 12 m: 400 x 240 cells): outer walls, shelves, a row of shelves across the floor
  with one 1 m aisle, which the route from start to goal (15 m apart, the straight line
  blocked by the row) must use, and an unknown (grey) store room. The path must never be
  in an occupied or unknown cell.
* A geographic GeoTIFF (EPSG:4326, 120 x 100 cells, about 3.8 km x 4.4 km) of a coast:
  elevation on land, nodata in the sea, an irregular coastline and a narrow bay cutting
  into the land; start and goal (``--lonlat-points``) on land either side of the bay, so
  the straight line crosses it and the route must go round its head. The path (its
  GeoJSON, in the file's degrees) must never be in a sea cell of the file.
"""

import csv
import json
import subprocess
import sys

import numpy as np
from rasterio.transform import from_origin

from tests.map_files import write_geotiff, write_ros_map

# -- the floor: ROS map_server ------------------------------------------------------------------
RES = 0.05  # m per cell
FLOOR = (20.0, 12.0)  # m
WALL = 0.2  # outer wall thickness, m
#: occupied rectangles (x0, x1, y0, y1), m: four shelves and the row across the floor
SHELVES = [
    (4.0, 7.0, 2.0, 3.0),
    (4.0, 7.0, 9.0, 10.0),
    (13.0, 16.0, 2.0, 3.0),
    (13.0, 16.0, 9.0, 10.0),
]
ROW_X = (9.6, 10.4)  # the row of shelves across the floor ...
AISLE_Y = (8.0, 9.0)  # ... and its one 1 m aisle
STORE_ROOM = (18.0, 19.8, 10.0, 11.8)  # unknown cells (grey): obstacles by default
FLOOR_START, FLOOR_GOAL = (2.5, 6.0), (17.5, 6.0)  # 15 m apart, the row between them


def floor_cells():
    """``(occupied, unknown)`` boolean grids, axis 0 along x (400), axis 1 along y (240)."""
    n1, n2 = int(round(FLOOR[0] / RES)), int(round(FLOOR[1] / RES))
    x = (np.arange(n1) + 0.5) * RES
    y = (np.arange(n2) + 0.5) * RES
    X, Y = np.meshgrid(x, y, indexing="ij")

    def rect(x0, x1, y0, y1):
        return (X >= x0) & (X <= x1) & (Y >= y0) & (Y <= y1)

    occupied = (X < WALL) | (X > FLOOR[0] - WALL) | (Y < WALL) | (Y > FLOOR[1] - WALL)
    for r in SHELVES:
        occupied |= rect(*r)
    occupied |= rect(*ROW_X, 0.0, FLOOR[1]) & ~rect(*ROW_X, *AISLE_Y)
    unknown = rect(*STORE_ROOM) & ~occupied
    return occupied, unknown


def write_floor(folder):
    """map.yaml + map.pgm (P5, white free 254, black occupied 0, grey unknown 205) and the
    blocked cells (occupied or unknown), axis 0 along x."""
    occupied, unknown = floor_cells()
    pixels = np.full(occupied.shape, 254, dtype=np.uint8)
    pixels[unknown] = 205
    pixels[occupied] = 0
    # PGM rows from the top (+y) edge, columns along x
    return write_ros_map(folder, pixels.T[::-1], resolution=RES), occupied | unknown


def plan(*args):
    """``python -m pfnav plan ARGS`` as a subprocess: (exit code, stderr)."""
    out = subprocess.run(
        [sys.executable, "-m", "pfnav", "plan", *map(str, args)], capture_output=True, text=True
    )
    return out.returncode, out.stderr


def read_path(folder):
    with open(folder / "path.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    return np.array([[float(r["x1"]), float(r["x2"])] for r in rows])


def test_ros_floor_map_is_planned_through_the_aisle(tmp_path):
    yaml_path, blocked = write_floor(tmp_path)
    assert blocked.shape == (400, 240)
    out = tmp_path / "plan"
    code, err = plan(
        "--terrain",
        yaml_path,
        "--start",
        *FLOOR_START,
        "--goal",
        *FLOOR_GOAL,
        "--goal-radius",
        0.5,
        "--out",
        out,
    )
    assert code == 0, err[-3000:]
    s = json.loads((out / "summary.json").read_text())
    assert s["reached"] and not s["collided"], err[-3000:]
    assert s["terrain"]["shape"] == [400, 240] and s["terrain"]["units"] == "m"
    assert s["terrain"]["obstacle_mask_cells"] == int(blocked.sum())
    path = read_path(out)
    cells = np.floor(path / RES).astype(int)
    assert np.all((cells >= 0) & (cells < blocked.shape)), "the path leaves the map"
    inside = blocked[cells[:, 0], cells[:, 1]]
    assert not inside.any(), f"the path is in occupied cells at {path[inside][:5].tolist()}"
    crossing = path[(path[:, 0] >= ROW_X[0]) & (path[:, 0] <= ROW_X[1])]
    assert len(crossing) and np.all((crossing[:, 1] > AISLE_Y[0]) & (crossing[:, 1] < AISLE_Y[1]))
    assert np.linalg.norm(path[-1] - FLOOR_GOAL) <= 0.5 + 1e-9


# -- the coast: a geographic GeoTIFF ------------------------------------------------------------
LON0, LAT1 = 10.0, 55.04  # west edge, north edge (degrees)
DLON, DLAT = 0.0005, 0.0004  # cell size, degrees (about 32 m x 44 m at 55 N)
COAST_SHAPE = (100, 120)  # rows (north to south), columns (west to east)
NODATA = -9999.0
BAY_HEAD = 0.72  # the bay reaches this fraction of the width from the west edge


def coast_cells():
    """``(elevation, sea)`` in raster layout (row 0 north) and the normalised coordinates
    of the cells' centres (X east, Y north, both in [0, 1])."""
    h, w = COAST_SHAPE
    X, Y = np.meshgrid((np.arange(w) + 0.5) / w, 1 - (np.arange(h) + 0.5) / h)
    coast = 0.18 + 0.05 * np.sin(3 * np.pi * Y) + 0.02 * np.sin(10.6 * np.pi * Y + 1.0)
    bay_half_width = 0.035 + 0.02 * (X < 0.3)  # narrow: 7 to 11 cells across (300-500 m)
    bay = (np.abs(Y - 0.5 - 0.03 * np.sin(4 * np.pi * X)) < bay_half_width) & (X < BAY_HEAD)
    sea = (X < coast) | bay
    elevation = (
        2.0
        + 80.0 * np.clip(X - 0.18, 0, None)
        + 30.0 * np.exp(-((X - 0.85) ** 2 + (Y - 0.8) ** 2) / 0.02)
        + 20.0 * np.exp(-((X - 0.6) ** 2 + (Y - 0.2) ** 2) / 0.01)
    )
    return np.where(sea, NODATA, elevation).astype(np.float32), sea


def lonlat(X, Y):
    h, w = COAST_SHAPE
    return LON0 + X * w * DLON, LAT1 - (1 - Y) * h * DLAT


def write_coast(folder):
    elevation, sea = coast_cells()
    transform = from_origin(LON0, LAT1, DLON, DLAT)
    return write_geotiff(folder / "coast.tif", elevation, transform, "EPSG:4326", NODATA), sea


def test_geographic_coast_is_planned_round_the_bay(tmp_path):
    tif, sea = write_coast(tmp_path)
    start, goal = lonlat(0.4, 0.78), lonlat(0.4, 0.22)  # land, the bay between them
    h, w = COAST_SHAPE
    for lon, lat in (start, goal):
        assert not sea[int((LAT1 - lat) / DLAT), int((lon - LON0) / DLON)]
    # the straight line crosses the sea
    t = np.linspace(0, 1, 200)
    line = np.array(start)[None] + t[:, None] * (np.array(goal) - np.array(start))[None]
    assert sea[
        ((LAT1 - line[:, 1]) / DLAT).astype(int), ((line[:, 0] - LON0) / DLON).astype(int)
    ].any()
    out = tmp_path / "plan"
    code, err = plan(
        "--terrain",
        tif,
        "--lonlat-points",
        "--start",
        *start,
        "--goal",
        *goal,
        "--goal-radius",
        200,
        "--out",
        out,
    )
    assert code == 0, err[-3000:]
    s = json.loads((out / "summary.json").read_text())
    assert s["reached"] and not s["collided"], err[-3000:]
    assert s["terrain"]["units"] == "m" and s["terrain"]["kind"] == "elevation"
    assert s["terrain"]["obstacle_mask_cells"] >= int(sea.sum()) * 0.9
    geo = json.loads((out / "path.geojson").read_text())
    coords = np.array(geo["features"][0]["geometry"]["coordinates"])  # lon, lat
    rows = np.floor((LAT1 - coords[:, 1]) / DLAT).astype(int)
    cols = np.floor((coords[:, 0] - LON0) / DLON).astype(int)
    assert np.all((rows >= 0) & (rows < h) & (cols >= 0) & (cols < w)), "the path leaves the map"
    wet = sea[rows, cols]
    assert not wet.any(), f"the path is in the sea at {coords[wet][:5].tolist()}"
    # round the bay's head: east of it where the path crosses the bay's latitude
    assert (coords[:, 0].max() - LON0) / (w * DLON) > BAY_HEAD
