"""Map readers (pfnav.maps): GeoTIFF through rasterio and ROS map_server YAML + PGM.

The tests write their own small maps and check orientation (north-up: row 0 is the north
edge), extent, nodata / occupied cells as obstacles and the CRS.
"""

import numpy as np
import pytest
from pyproj import Geod
from rasterio.transform import Affine, from_origin

from pfnav.errors import InputError
from pfnav.maps import MapOptions, read_map
from pfnav.maps.georef import local_metric_crs
from pfnav.maps.ros import read_pgm
from tests.map_files import UTM16, diagonal_hill, write_geotiff, write_ros_map


# -- GeoTIFF ------------------------------------------------------------------------------------
def test_projected_geotiff_orientation_extent_and_crs(tmp_path):
    a = np.arange(12.0).reshape(3, 4)  # 3 rows (row 0 = north), 4 columns (west -> east)
    p = write_geotiff(tmp_path / "a.tif", a, from_origin(500000, 4000000, 30, 20))
    g = read_map(p)
    assert g.kind == "elevation" and g.units == "m" and g.shape == (4, 3)
    # cell centres: x from 500000 + 15 to 500000 + 3.5 * 30, y from the south row's centre
    assert g.extent == (500015.0, 500105.0, 3999950.0, 3999990.0)
    np.testing.assert_array_equal(g.values[:, -1], a[0])  # row 0 is the north edge
    np.testing.assert_array_equal(g.values[:, 0], a[-1])
    np.testing.assert_array_equal(g.values[0], a[::-1, 0])  # column 0 is the west edge
    assert g.obstacle_mask is None
    assert g.georef.input_label == UTM16 and not g.georef.input_is_geographic
    np.testing.assert_allclose(g.georef.to_input([[500015.0, 3999950.0]]), [[500015, 3999950]])


def test_geotiff_nodata_cells_are_obstacles_filled_from_their_neighbours(tmp_path):
    a = np.arange(20.0).reshape(4, 5)
    a[0, 4] = -9999.0  # north-east corner
    a[2, 1] = np.nan  # a non-finite value is nodata too
    p = write_geotiff(tmp_path / "n.tif", a, from_origin(0, 40, 10, 10), nodata=-9999.0)
    g = read_map(p)
    assert g.obstacle_mask.sum() == 2
    assert g.obstacle_mask[4, 3] and g.obstacle_mask[1, 1]  # (east, north) indices
    assert np.all(np.isfinite(g.values)) and g.values[4, 3] in (a[0, 3], a[1, 4])
    assert "nodata cell of n.tif" == g.mask_label
    b = read_map(p, MapOptions(kind="traversability"))
    assert b.kind == "traversability" and b.values.min() >= 0


def test_geographic_geotiff_is_planned_in_local_metres(tmp_path):
    # 0.01 degree cells around (-84.2 E, 36.5 N); elevation rising to the north
    rows, cols = 20, 24
    north = np.linspace(1.0, 0.0, rows)[:, None] * np.ones((1, cols))
    t = from_origin(-84.32, 36.6, 0.01, 0.01)
    p = write_geotiff(tmp_path / "g.tif", 100 + 50 * north, t, crs="EPSG:4326")
    g = read_map(p)
    assert g.units == "m" and g.georef.input_is_geographic
    assert g.georef.input_label == "EPSG:4326"
    # extent in metres matches the geodesic size of the raster (within 1 %)
    geod = Geod(ellps="WGS84")
    _, _, width = geod.inv(-84.32, 36.5, -84.08, 36.5)
    _, _, height = geod.inv(-84.2, 36.4, -84.2, 36.6)
    cells = np.array([g.extent[1] - g.extent[0], g.extent[3] - g.extent[2]])
    spacing = cells / (np.array(g.shape) - 1)
    assert (cells + spacing)[0] == pytest.approx(width, rel=0.01)
    assert (cells + spacing)[1] == pytest.approx(height, rel=0.01)
    # north stays north: along x2 the elevation rises, along x1 it is flat (valid cells)
    free = ~g.obstacle_mask if g.obstacle_mask is not None else np.ones(g.shape, bool)
    mid = g.shape[0] // 2
    col = g.values[mid][free[mid]]
    assert np.all(np.diff(col) >= -1e-6) and col[-1] - col[0] > 40
    # the planning CRS is centred on the raster: its origin is the raster's centre
    np.testing.assert_allclose(g.georef.to_input([[0.0, 0.0]]), [[-84.2, 36.5]], atol=1e-9)
    x = g.georef.from_lonlat([-84.2, 36.55])
    assert x[0] == pytest.approx(0.0, abs=1e-6) and x[1] == pytest.approx(5548, rel=2e-3)
    assert "+proj=tmerc" in local_metric_crs(-84.2, 36.5)


def test_bad_geotiffs(tmp_path):
    a = np.ones((4, 4))
    rot = Affine(10, 2, 0, 1, -10, 40)  # rotated: b = 2, d = 1
    p = write_geotiff(tmp_path / "rot.tif", a, rot)
    with pytest.raises(InputError, match="rotated geotransform .* b = 2, d = 1.*north-up"):
        read_map(p)
    p = write_geotiff(
        tmp_path / "all.tif", np.full((3, 3), -1.0), from_origin(0, 3, 1, 1), nodata=-1
    )
    with pytest.raises(InputError, match="every cell of band 1 of all.tif is nodata"):
        read_map(p)
    p = write_geotiff(tmp_path / "ok.tif", a, from_origin(0, 4, 1, 1))
    with pytest.raises(InputError, match="--band 2; ok.tif has 1 band"):
        read_map(p, MapOptions(band=2))
    with pytest.raises(InputError, match="--extent .* does not apply to a .tif file"):
        read_map(p, MapOptions(extent=(0, 1, 0, 1)))
    (tmp_path / "junk.tif").write_bytes(b"\x00\x01junk")
    with pytest.raises(InputError, match="cannot read .*junk.tif' as a GeoTIFF"):
        read_map(tmp_path / "junk.tif")
    neg = write_geotiff(tmp_path / "neg.tif", -a, from_origin(0, 4, 1, 1))
    with pytest.raises(InputError, match="negative value -1"):
        read_map(neg, MapOptions(kind="traversability"))


# -- ROS map_server -------------------------------------------------------------------------------
def test_ros_map_orientation_extent_and_the_grey_level_mapping(tmp_path):
    px = np.full((4, 6), 254, dtype=np.uint8)  # free (p = 1/255)
    px[0, 5] = 0  # occupied, top-right = north-east
    px[3, 0] = 205  # unknown (p = 50/255, between the thresholds), bottom-left
    px[1, 2] = 230  # free grey: p = 25/255
    y = write_ros_map(tmp_path, px, resolution=0.5, origin=(-1.0, 2.0, 0.0))
    g = read_map(y)
    assert g.kind == "traversability" and g.units == "m" and g.georef is None
    assert g.shape == (6, 4)
    assert g.extent == (-0.75, 1.75, 2.25, 3.75)  # origin is the lower-left cell's corner
    assert g.obstacle_mask[5, 3] and g.obstacle_mask[0, 0] and g.obstacle_mask.sum() == 2
    assert g.values[2, 2] == pytest.approx((25 / 255) / 0.65)  # b = p / occupied_thresh
    assert g.values[1, 1] == pytest.approx((1 / 255) / 0.65)
    free = read_map(y, MapOptions(unknown="free"))
    assert free.obstacle_mask.sum() == 1 and not free.obstacle_mask[0, 0]
    assert free.values[0, 0] == pytest.approx((50 / 255) / 0.65)
    # negate: p = x / 255, so 0 is free and 254 occupied
    y2 = write_ros_map(tmp_path, 254 - px, negate=1)
    neg = read_map(y2)
    assert neg.obstacle_mask[5, 3] and neg.values[1, 1] == pytest.approx((0 / 255) / 0.65)
    # mode scale: the in-between cells are free
    y3 = write_ros_map(tmp_path, px, mode="scale")
    assert read_map(y3).obstacle_mask.sum() == 1


def test_ascii_pgm_reads_like_binary(tmp_path):
    (tmp_path / "a.pgm").write_text("P2\n3 2\n# c\n255\n0 1 2\n3 4 255\n")
    a, maxval = read_pgm(tmp_path / "a.pgm")
    assert maxval == 255
    np.testing.assert_array_equal(a, [[0, 1, 2], [3, 4, 255]])


def test_bad_ros_maps(tmp_path):
    px = np.full((4, 4), 254, dtype=np.uint8)
    y = write_ros_map(tmp_path, px)
    (tmp_path / "map.pgm").unlink()
    with pytest.raises(InputError, match="image .*map.pgm' named in map.yaml does not exist"):
        read_map(y)
    y = write_ros_map(tmp_path, px, origin=(0, 0, 0.3))
    with pytest.raises(InputError, match="origin yaw 0.3 in map.yaml; expected 0"):
        read_map(y)
    y = write_ros_map(tmp_path, np.zeros((3, 3)))
    with pytest.raises(InputError, match="every cell of map.pgm is occupied or unknown"):
        read_map(y)
    (tmp_path / "map.yaml").write_text("image: map.pgm\nresolution: 0.1\n")
    with pytest.raises(InputError, match="lacks \\['origin'"):
        read_map(y)
    (tmp_path / "bad.pgm").write_bytes(b"P6\n2 2\n255\n")
    with pytest.raises(InputError, match="expected a PGM image"):
        read_pgm(tmp_path / "bad.pgm")
    with pytest.raises(InputError, match="--kind elevation for the ROS map"):
        read_map(write_ros_map(tmp_path, px), MapOptions(kind="elevation"))
    with pytest.raises(InputError, match="--band 2 does not apply to a .yaml file"):
        read_map(write_ros_map(tmp_path, px), MapOptions(band=2))


# -- pfnav plan on map files ----------------------------------------------------------------------
FAST = ["--rbf", "10", "--samples-per-rbf", "40", "--quiet"]
X0, Y0, CELL = 500000.0, 4000000.0, 400.0  # UTM zone 16 N, 16 x 16 cells of 400 m


def _hill(n=16):
    """Rows north -> south as a raster stores them: a hill across the diagonal."""
    return diagonal_hill(n).T[::-1]  # (x1, x2) -> raster rows from the north


def _utm(x_km, y_km):
    """Planning-frame point (km from the south-west cell centre) in UTM metres."""
    return [
        X0 + CELL / 2 + 1000 * x_km * (15 * CELL / 6000),
        Y0 - 16 * CELL + CELL / 2 + 1000 * y_km * (15 * CELL / 6000),
    ]


def _cli(argv, capsys):
    from pfnav.cli import main

    code = main([str(a) for a in argv])
    cap = capsys.readouterr()
    return code, cap.err


def _one_line_error(code, err, out, pattern):
    import re

    lines = [ln for ln in err.strip().splitlines() if not ln.startswith("[pfnav] ")]
    assert code == 2 and len(lines) == 1, err
    assert re.search(pattern, lines[0]), lines[0]
    assert not out.exists()


@pytest.mark.slow
def test_plan_on_a_projected_geotiff_writes_geojson_in_its_crs(tmp_path, capsys):
    import json

    raster = _hill()
    raster[6:8, 7:9] = -9999.0  # nodata block: an obstacle near the middle
    tif = write_geotiff(
        tmp_path / "dem.tif", raster, from_origin(X0, Y0, CELL, CELL), nodata=-9999.0
    )
    start, goal = _utm(1, 5), _utm(5, 1)
    out = tmp_path / "run"
    argv = [
        "plan",
        "--terrain",
        tif,
        "--kind",
        "traversability",
        "--start",
        *start,
        "--goal",
        *goal,
    ]
    argv += ["--goal-radius", 1200, "--speed", 10, *FAST, "--out", out]
    code, err = _cli(argv, capsys)
    assert code == 0, err
    s = json.loads((out / "summary.json").read_text())
    assert s["reached"] and not s["collided"]
    assert s["terrain"]["crs"] == UTM16 and s["terrain"]["units"] == "m"
    assert s["terrain"]["obstacle_mask_cells"] == 4
    gj = json.loads((out / "path.geojson").read_text())
    assert gj["crs"]["properties"]["name"] == "urn:ogc:def:crs:EPSG::32616"
    feat = gj["features"][0]
    assert feat["geometry"]["type"] == "LineString"
    props = feat["properties"]
    assert props["reached"] and props["vehicle"] == "point"
    assert props["traversability_int_b_ds"] == pytest.approx(s["traversability"])
    assert props["length"] == pytest.approx(s["length"]) and props["time_s"] == s["time"]
    line = np.array(feat["geometry"]["coordinates"])
    path = np.loadtxt(out / "path.csv", delimiter=",", skiprows=1)[:, 1:3]
    np.testing.assert_allclose(line, path, rtol=0, atol=1e-3)  # projected: the same metres
    np.testing.assert_allclose(line[0], start)
    assert np.hypot(*(line[-1] - goal)) <= 1200
    # the nodata block is avoided: no sample of the path in a nodata cell
    col = np.floor((line[:, 0] - X0) / CELL).astype(int)
    row = np.floor((Y0 - line[:, 1]) / CELL).astype(int)
    assert not np.any(raster[row, col] == -9999.0)
    # a start inside the nodata block is refused
    inside = [X0 + 7.5 * CELL, Y0 - 6.5 * CELL]
    argv[argv.index("--start") + 1 : argv.index("--start") + 3] = inside
    out2 = tmp_path / "bad"
    argv[-1] = out2
    code, err = _cli(argv, capsys)
    _one_line_error(
        code,
        err,
        out2,
        "start \\(503000, 3.9974e\\+06\\) lies in a blocked cell \\(nodata cell of dem.tif",
    )


@pytest.mark.slow
def test_plan_on_a_ros_map(tmp_path, capsys):
    import json

    px = np.full((24, 24), 230, dtype=np.uint8)  # free, b = (25/255) / 0.65 = 0.15
    px[:12, 11:13] = 0  # a wall from the top (north) edge down to x2 = 0
    px[20:, 20:] = 205  # unknown corner (south-east)
    y = write_ros_map(tmp_path, px, resolution=0.25, origin=(-3.0, -3.0, 0.0))
    out = tmp_path / "ros"
    argv = ["plan", "--terrain", y, "--start", -2, 1.5, "--goal", 1.8, 1.5]
    argv += ["--goal-radius", 0.9, *FAST, "--rbf", 14]
    code, err = _cli([*argv, "--out", out], capsys)
    assert code == 0, err
    s = json.loads((out / "summary.json").read_text())
    assert s["reached"] and not s["collided"] and s["terrain"]["crs"] is None
    assert not (out / "path.geojson").exists()  # no CRS, no GeoJSON
    path = np.loadtxt(out / "path.csv", delimiter=",", skiprows=1)[:, 1:3]
    assert path[:, 1].min() < 0.0  # went round the bottom of the wall
    out2 = tmp_path / "ros2"
    code, err = _cli([*argv[:4], 2.5, -2.5, *argv[6:], "--out", out2], capsys)
    _one_line_error(
        code,
        err,
        out2,
        "start \\(2.5, -2.5\\) lies in a blocked cell \\(occupied cell or unknown cell of map.pgm",
    )


@pytest.mark.slow
def test_lonlat_points_on_a_geographic_geotiff(tmp_path, capsys):
    import json

    t = from_origin(-84.32, 36.6, 0.005, 0.004)  # 16 x 16 cells, about 7.2 x 7.1 km
    tif = write_geotiff(tmp_path / "g.tif", _hill(), t, crs="EPSG:4326")
    out = tmp_path / "geo"
    argv = ["plan", "--terrain", tif, "--kind", "traversability", "--lonlat-points"]
    argv += ["--start", -84.3067, 36.5893, "--goal", -84.2533, 36.5467, "--goal-radius", 1600]
    code, err = _cli([*argv, "--speed", 10, *FAST, "--out", out], capsys)
    assert code == 0, err
    gj = json.loads((out / "path.geojson").read_text())
    assert gj["crs"]["properties"]["name"] == "urn:ogc:def:crs:OGC:1.3:CRS84"
    line = np.array(gj["features"][0]["geometry"]["coordinates"])
    np.testing.assert_allclose(line[0], [-84.3067, 36.5893], atol=1e-9)  # lon, lat of the start
    geod = Geod(ellps="WGS84")
    _, _, d = geod.inv(line[-1, 0], line[-1, 1], -84.2533, 36.5467)
    assert d <= 1600 * 1.001
    s = json.loads((out / "summary.json").read_text())
    assert s["terrain"]["crs"] == "EPSG:4326" and "+proj=tmerc" in s["terrain"]["planning_crs"]


def test_bad_map_input_on_the_command_line(tmp_path, capsys):
    base = ["--start", 1, 1, "--goal", 3, 3, *FAST]
    out = tmp_path / "out"
    plain = write_geotiff(
        tmp_path / "nocrs.tif", np.ones((5, 5)), from_origin(0, 5, 1, 1), crs=None
    )
    code, err = _cli(["plan", "--terrain", plain, "--lonlat-points", *base, "--out", out], capsys)
    _one_line_error(code, err, out, "--lonlat-points but nocrs.tif has no coordinate reference")
    void = write_geotiff(tmp_path / "void.tif", np.zeros((4, 4)), from_origin(0, 4, 1, 1), nodata=0)
    code, err = _cli(["plan", "--terrain", void, *base, "--out", out], capsys)
    _one_line_error(code, err, out, "every cell of band 1 of void.tif is nodata")
    rot = write_geotiff(tmp_path / "rot.tif", np.ones((4, 4)), Affine(1, 0.5, 0, 0, -1, 4))
    code, err = _cli(["plan", "--terrain", rot, *base, "--out", out], capsys)
    _one_line_error(code, err, out, "rot.tif has a rotated geotransform")
    y = write_ros_map(tmp_path, np.full((8, 8), 254))
    (tmp_path / "map.pgm").unlink()
    code, err = _cli(["plan", "--terrain", y, *base, "--out", out], capsys)
    _one_line_error(code, err, out, "map.pgm' named in map.yaml does not exist")
