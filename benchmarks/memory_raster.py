"""Peak memory of tracing a large GeoTIFF opened lazily (read in windows).

Generates a compressible 3-band uint8 GeoTIFF (default 20,000 x 20,000, tiled, DEFLATE:
a few MB on disk, 1.2 GB of pixels, 4.8 GB as float32) with a long curved road, then,
in a fresh subprocess, opens it with ``open_geotiff(path, band="all", lazy=True)``,
traces the road from one seed and reports the peak resident memory (``ru_maxrss``)
against a baseline subprocess that opens the file lazily and traces a small in-memory
raster (so numba's kernels and GDAL are loaded in both).

    python benchmarks/memory_raster.py                 # 20000 x 20000
    python benchmarks/memory_raster.py --size 8000     # smaller

Writes ``benchmarks/results/memory_raster.md``.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time

if __package__ in (None, ""):
    sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

import numpy as np

ROAD_W = 16.0


def road_centre(size):
    """The road's centre column as a function of the row (a gentle S over the raster)
    and its vertical extent: rows 1000 .. 6000 (a 5,000 px road)."""
    def col(row):
        return size / 2 + 400 * np.sin(np.asarray(row, dtype=float) / 900.0)
    return col, (1000, min(size - 1000, 6000))


def make(path, size):
    import rasterio
    from affine import Affine
    from rasterio.windows import Window

    col, (r0, r1) = road_centre(size)
    block = 512
    prof = {"driver": "GTiff", "width": size, "height": size, "count": 3, "dtype": "uint8",
            "crs": "EPSG:32633", "transform": Affine(0.5, 0.0, 400000.0, 0.0, -0.5, 6000000.0),
            "tiled": True, "blockxsize": block, "blockysize": block, "compress": "deflate",
            "nodata": 0, "BIGTIFF": "IF_SAFER"}
    rng = np.random.default_rng(0)
    with rasterio.open(path, "w", **prof) as dst:
        for i in range(0, size, block):
            h = min(block, size - i)
            rows = np.arange(i, i + h)
            c = col(rows)
            lo = int(max(0, np.floor(c.min() - ROAD_W)))
            hi = int(min(size, np.ceil(c.max() + ROAD_W)))
            for j in range(0, size, block):
                w = min(block, size - j)
                tile = np.empty((3, h, w), np.uint8)
                tile[0], tile[1], tile[2] = 60, 90, 40  # fields
                if r0 - 64 <= i + h and i <= r1 + 64 and j < hi and j + w > lo:
                    cols = np.arange(j, j + w)
                    d = np.abs(cols[None, :] - c[:, None])
                    on = (d < ROAD_W / 2) & ((rows >= r0) & (rows <= r1))[:, None]
                    noise = rng.integers(0, 6, size=(h, w), dtype=np.uint8)
                    for b, v in enumerate((150, 150, 155)):
                        band = tile[b]
                        band[on] = v + noise[on]
                dst.write(tile, window=Window(j, i, w, h))


CHILD = r"""
import json, resource, sys, time
import numpy as np
path, mode = sys.argv[1], sys.argv[2]
from horizon.io import open_geotiff
da = open_geotiff(path, band="all", lazy=True)
out = {"shape": list(da.shape)}
if mode == "open":
    # the same work on a small in-memory raster: numba kernels loaded, GDAL opened
    from horizon import trace_curve
    img = np.full((3, 512, 512), 60.0)
    img[:, :, 248:264] = 150.0
    img += np.random.default_rng(0).uniform(0, 5, img.shape)
    trace_curve(img, (256.0, 256.0), mode="free")
if mode == "trace":
    from horizon import trace_curve
    seed_row, seed_col = float(sys.argv[3]), float(sys.argv[4])
    t0 = time.perf_counter()
    c = trace_curve(da, {"row": seed_row, "col": seed_col}, params=None)
    out.update(points=len(c), seconds=time.perf_counter() - t0, stop=c.stop_reason,
               tiles=c.info["tiles_read"], rows=[float(c.row.min()), float(c.row.max())],
               width=c.feature.width)
    col = lambda r: float(sys.argv[5]) / 2 + 400 * np.sin(np.asarray(r) / 900.0)
    out["median_err_px"] = float(np.median(np.abs(c.col - col(c.row))))
out["maxrss_mb"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
print(json.dumps(out))
"""


def child(path, mode, *extra):
    env = dict(os.environ)
    env.setdefault("NUMBA_NUM_THREADS", "1")
    res = subprocess.run([sys.executable, "-c", CHILD, str(path), mode, *map(str, extra)],
                         capture_output=True, text=True, env=env, check=False)
    if res.returncode != 0:
        raise SystemExit(res.stderr)
    return json.loads(res.stdout.strip().splitlines()[-1])


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--size", type=int, default=20000)
    ap.add_argument("--keep", metavar="PATH", help="write the GeoTIFF here and keep it")
    ap.add_argument("--out", default=os.path.join(os.path.dirname(os.path.abspath(__file__)),
                                                  "results", "memory_raster.md"))
    args = ap.parse_args(argv)
    tmpdir = None
    if args.keep:
        path = args.keep
    else:
        tmpdir = tempfile.TemporaryDirectory()
        path = os.path.join(tmpdir.name, "big.tif")
    t0 = time.perf_counter()
    if not os.path.exists(path):
        make(path, args.size)
    t_make = time.perf_counter() - t0
    mb = os.path.getsize(path) / 2**20
    col, (r0, r1) = road_centre(args.size)
    seed_row = (r0 + r1) / 2
    base = child(path, "open")
    run = child(path, "trace", seed_row, float(col(seed_row)), args.size)
    full_mb = 3 * args.size * args.size * 4 / 2**20
    lines = ["# Lazy GeoTIFF tracing: peak memory", "",
             f"command: `python benchmarks/memory_raster.py --size {args.size}`", "",
             (f"- raster: {args.size} x {args.size} x 3 uint8, tiled 512, DEFLATE: "
             f"{mb:.1f} MB on disk (written in {t_make:.0f} s); as float32 it would be "
             f"{full_mb:.0f} MB"),
             f"- baseline (open lazily, trace a 512 x 512 in-memory raster): peak RSS {base['maxrss_mb']:.0f} MB",
             (f"- trace from one seed: {run['points']} points over rows "
             f"{run['rows'][0]:.0f}..{run['rows'][1]:.0f} in {run['seconds']:.1f} s, stops "
             f"{run['stop']}, {run['tiles']} tiles of 256 px read, measured width "
             f"{run['width']:.1f} px (true {ROAD_W:g}), median error "
             f"{run['median_err_px']:.2f} px"),
             (f"- peak RSS while tracing: {run['maxrss_mb']:.0f} MB "
             f"({run['maxrss_mb'] / base['maxrss_mb']:.2f} x the baseline; "
             f"{run['maxrss_mb'] / full_mb:.3f} of the raster as float32)"), ""]
    print("\n".join(lines))
    os.makedirs(os.path.dirname(args.out), exist_ok=True)
    with open(args.out, "w") as fh:
        fh.write("\n".join(lines) + "\n")
    if tmpdir is not None:
        tmpdir.cleanup()


if __name__ == "__main__":
    main()
