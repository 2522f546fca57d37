"""Write sample map files for ``pfnav plan`` (the README's map commands use them).

    python tools/make_sample_maps.py results/maps

writes into the given directory

* ``jacksboro_lonlat.tif``: matplotlib's Jacksboro DEM as it is published, a geographic
  (EPSG:4326, 3 arc-second) elevation raster, north-up;
* ``jacksboro_utm.tif``: the same DEM reprojected (bilinear) to UTM zone 16 N
  (EPSG:32616), 90 m cells, nodata (-9999) where the rotated footprint leaves the grid;
* ``c_shaped.yaml`` + ``c_shaped.pgm``: a ROS map_server map made from the authors'
  c_shaped sheet (``data/terrains/c_shaped.csv``; the cell centres of its CSV reading with
  ``--extent -2.5 2.5 -2.5 2.5``: 5/19 m cells, origin at -2.5 - 5/38 in both axes):
  cells with at least a quarter of the sheet's maximum (the C) are occupied, the others free grey
  with occupancy ``p = 0.19 b / (b_max / 4)`` (so ``b = p / 0.65`` when read back).
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent


def jacksboro(out: Path) -> None:
    import rasterio
    from matplotlib import cbook
    from rasterio.transform import from_origin
    from rasterio.warp import Resampling, calculate_default_transform, reproject

    with np.load(cbook.get_sample_data("jacksboro_fault_dem.npz", asfileobj=False)) as f:
        e = f["elevation"].astype("float32")  # rows from the north (ymin > ymax)
        dx, dy = float(f["dx"]), float(f["dy"])
        # xmin..xmax spans 403 dx and ymin..ymax 344 dy: the outer cell edges
        west, north = float(f["xmin"]), float(f["ymin"])
    src_t = from_origin(west, north, dx, dy)
    profile = dict(driver="GTiff", count=1, dtype="float32", height=e.shape[0], width=e.shape[1])
    with rasterio.open(
        out / "jacksboro_lonlat.tif", "w", crs="EPSG:4326", transform=src_t, **profile
    ) as ds:
        ds.write(e, 1)
    bounds = rasterio.transform.array_bounds(e.shape[0], e.shape[1], src_t)
    dst_t, w, h = calculate_default_transform(
        "EPSG:4326", "EPSG:32616", e.shape[1], e.shape[0], *bounds, resolution=90
    )
    dst = np.full((h, w), -9999.0, dtype="float32")
    reproject(
        e,
        dst,
        src_transform=src_t,
        src_crs="EPSG:4326",
        dst_transform=dst_t,
        dst_crs="EPSG:32616",
        dst_nodata=-9999.0,
        resampling=Resampling.bilinear,
    )
    profile.update(height=h, width=w, nodata=-9999.0)
    with rasterio.open(
        out / "jacksboro_utm.tif", "w", crs="EPSG:32616", transform=dst_t, **profile
    ) as ds:
        ds.write(dst, 1)


def c_shaped_ros(out: Path) -> None:
    b = np.loadtxt(ROOT / "data" / "terrains" / "c_shaped.csv", delimiter=",")  # row 0: x2_min
    rel = b / b.max()
    p = np.where(rel >= 0.25, 1.0, 0.19 * rel / 0.25)
    pixels = np.round(255 * (1 - p)).astype(np.uint8)[::-1]  # PGM row 0 is the top (north)
    h, w = pixels.shape
    (out / "c_shaped.pgm").write_bytes(f"P5\n{w} {h}\n255\n".encode() + pixels.tobytes())
    (out / "c_shaped.yaml").write_text(
        f"image: c_shaped.pgm\nresolution: {5 / 19!r}\norigin: [{-2.5 - 5 / 38!r}, "
        f"{-2.5 - 5 / 38!r}, 0.0]\nnegate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196\n"
    )


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    out = Path(argv[0] if argv else "results/maps")
    out.mkdir(parents=True, exist_ok=True)
    jacksboro(out)
    c_shaped_ros(out)
    print(f"wrote {', '.join(sorted(p.name for p in out.iterdir()))} in {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
