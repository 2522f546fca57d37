"""Map files the tests write as a user would have them, and the terrain they share.

:func:`diagonal_hill` is the map of the command-line and planning tests (cli/test_cli.py,
planning/test_planning.py, maps/test_maps.py as a raster); :func:`write_geotiff` and
:func:`write_ros_map` write the files of maps/test_maps.py and cli/test_real_maps.py.
"""

import numpy as np
import rasterio

UTM16 = "EPSG:32616"


def diagonal_hill(n=16):
    """An ``(n, n)`` grid of b on [0, 6]^2, axis 0 along x1: a hill across the diagonal with a
    low pass near (4.5, 1.5), values in [0.05, 1]."""
    a = np.linspace(0, 6, n)
    x1, x2 = np.meshgrid(a, a, indexing="ij")
    hill = np.exp(-((x1 - x2) ** 2) / 0.8) * (
        1 - 0.8 * np.exp(-((x1 - 4.5) ** 2 + (x2 - 1.5) ** 2) / 0.8)
    )
    return 0.05 + 0.95 * hill


def write_geotiff(path, array, transform, crs=UTM16, nodata=None, dtype="float32"):
    """A one-band GeoTIFF of ``array`` (rows, cols) as stored: row 0 first."""
    array = np.asarray(array)
    with rasterio.open(
        path,
        "w",
        driver="GTiff",
        height=array.shape[0],
        width=array.shape[1],
        count=1,
        dtype=dtype,
        crs=crs,
        transform=transform,
        nodata=nodata,
    ) as ds:
        ds.write(array.astype(dtype), 1)
    return path


def write_ros_map(tmp_path, pixels, *, resolution=0.5, origin=(0, 0, 0), negate=0, **extra):
    """A map_server pair: map.pgm (P5, maxval 255) and map.yaml beside it."""
    pixels = np.asarray(pixels, dtype=np.uint8)
    h, w = pixels.shape
    (tmp_path / "map.pgm").write_bytes(
        f"P5\n# written by a test\n{w} {h}\n255\n".encode() + pixels.tobytes()
    )
    lines = [
        "image: map.pgm",
        f"resolution: {resolution}",
        f"origin: [{origin[0]}, {origin[1]}, {origin[2]}]",
        f"negate: {negate}",
        "occupied_thresh: 0.65",
        "free_thresh: 0.196",
        *[f"{k}: {v}" for k, v in extra.items()],
    ]
    (tmp_path / "map.yaml").write_text("\n".join(lines) + "\n")
    return tmp_path / "map.yaml"
