"""Write the example pipeline's input data next to ``example.toml``.

    python pipelines/make_example_data.py [OUTDIR]          # default: pipelines/

writes

``data/demo.sgy``    a synthetic 3-D SEG-Y (``horizon.synthetic.seismic_volume``): folded
                     reflectors with noise, inlines 100.., crosslines 300.., 4 ms samples,
                     CDP X/Y (centimetres, scalar -100) on a rotated 25 m grid, written
                     with ``segyio.create`` (inline-sorted, IEEE float);
``data/river.tif``   a synthetic GeoTIFF (EPSG:32631, 10 m pixels): a bright meandering
                     "river" across a textured background;
``seeds.csv``        one seed per horizon: two surfaces, two curves in sections, and one
                     raster curve, taken from the synthetic truth;
``data/frames.npy``  a particle image stack (T, H, W) for ``horizon track``.

The functions are reused by the tests, the benchmark and the notebooks.
"""

from __future__ import annotations

import csv
import sys
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
ILINE0, XLINE0 = 100, 300
COORD_SCALAR = -100
RIVER_EPSG = 32631
RIVER_TRANSFORM = (10.0, 0.0, 500_000.0, 0.0, -10.0, 5_700_000.0)  # a, b, c, d, e, f


def demo_volume(n_ilines: int = 32, n_xlines: int = 40, n_samples: int = 150, *,
                noise: float = 0.05, seed: int = 3):
    """The synthetic volume of the example (a ``horizon.synthetic.SyntheticVolume``)."""
    from horizon import synthetic

    return synthetic.seismic_volume(n_ilines, n_xlines, n_samples, shape="folded",
                                    n_reflectors=3, amplitude_fold=6.0, noise=noise,
                                    seed=seed)


def write_segy(volume, path, *, iline0: int = ILINE0, xline0: int = XLINE0) -> Path:
    """Write a ``SyntheticVolume`` as an inline-sorted 3-D SEG-Y with real geometry.

    Inline numbers ``iline0 + i``, crossline numbers ``xline0 + j`` (bytes 189, 193),
    CDP X/Y (bytes 181, 185) from ``volume.cdp_xy()`` in centimetres (scalar -100 at
    byte 71), sample interval ``volume.dt_ms``.
    """
    import segyio

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    data = np.asarray(volume.data, dtype=np.float32)
    ni, nx, ns = data.shape
    cx, cy = volume.cdp_xy()
    spec = segyio.spec()
    spec.sorting = segyio.TraceSortingFormat.INLINE_SORTING
    spec.format = 5
    spec.samples = np.arange(ns) * volume.dt_ms
    spec.ilines = iline0 + np.arange(ni)
    spec.xlines = xline0 + np.arange(nx)
    interval = round(volume.dt_ms * 1000)
    tmp = path.with_name(f".{path.name}.tmp")
    with segyio.create(str(tmp), spec) as f:
        f.text[0] = segyio.tools.create_text_header({
            1: "HORIZON EXAMPLE SYNTHETIC VOLUME (horizon.synthetic.seismic_volume)",
            2: "INLINE BYTE 189 CROSSLINE BYTE 193",
            3: "CDP X BYTE 181 CDP Y BYTE 185 SCALAR -100",
            4: "TIME DOMAIN TWT MS",
        })
        f.bin.update({segyio.BinField.Interval: interval, segyio.BinField.Samples: ns,
                      segyio.BinField.Format: 5, segyio.BinField.MeasurementSystem: 1})
        k = 0
        for i in range(ni):
            for j in range(nx):
                f.header[k] = {
                    segyio.TraceField.TRACE_SEQUENCE_FILE: k + 1,
                    segyio.TraceField.INLINE_3D: int(iline0 + i),
                    segyio.TraceField.CROSSLINE_3D: int(xline0 + j),
                    segyio.TraceField.CDP: k + 1,
                    segyio.TraceField.CDP_X: round(cx[i, j] * 100),
                    segyio.TraceField.CDP_Y: round(cy[i, j] * 100),
                    segyio.TraceField.SourceGroupScalar: COORD_SCALAR,
                    segyio.TraceField.TRACE_SAMPLE_INTERVAL: interval,
                    segyio.TraceField.TRACE_SAMPLE_COUNT: ns,
                }
                f.trace[k] = data[i, j]
                k += 1
    tmp.replace(path)
    return path


def seismic_seeds(volume, *, iline0: int = ILINE0, xline0: int = XLINE0) -> list[dict]:
    """Seeds on the synthetic truth: surfaces on reflectors 0 and 1, two section curves."""
    ni, nx = volume.data.shape[:2]
    i, j = ni // 2, nx // 2
    out = []
    for r, name in ((0, "upper"), (1, "middle")):
        out.append({"name": name, "kind": "surface", "iline": iline0 + i, "xline": xline0 + j,
                        "twt": round(float(volume.horizons[r, i, j]) * volume.dt_ms, 1)})
    i2, j2 = ni // 3, (2 * nx) // 3
    out.append({"name": "middle_il", "kind": "curve", "section": "inline", "iline": iline0 + i2,
                    "xline": xline0 + j2,
                    "twt": round(float(volume.horizons[1, i2, j2]) * volume.dt_ms, 1)})
    out.append({"name": "lower_xl", "kind": "curve", "section": "xline", "iline": iline0 + i2,
                    "xline": xline0 + j2,
                    "twt": round(float(volume.horizons[2, i2, j2]) * volume.dt_ms, 1)})
    return out


def river_image(height: int = 60, width: int = 90, *, seed: int = 5):
    """A bright meandering line (row = f(column)) on a noisy textured background.

    Returns
    -------
    image : ndarray of float32, shape (height, width)
    rows : ndarray of float, shape (width,)
        The true row of the river centre in each column.
    """
    rng = np.random.default_rng(seed)
    cols = np.arange(width, dtype=float)
    rows = height / 2 + 0.22 * height * np.sin(2 * np.pi * cols / (0.9 * width) + 0.4)
    r = np.arange(height, dtype=float)[:, None]
    line = np.exp(-0.5 * ((r - rows[None, :]) / 1.3) ** 2)
    texture = 0.15 * np.sin(r / 3.0) * np.cos(cols[None, :] / 5.0)
    img = 0.3 + 0.6 * line + texture + 0.05 * rng.standard_normal((height, width))
    return img.astype(np.float32), rows


def write_geotiff(image, path, *, transform=RIVER_TRANSFORM, epsg: int = RIVER_EPSG) -> Path:
    """Write a 2-D array as a float32 GeoTIFF with a CRS and an affine transform."""
    import rasterio
    from affine import Affine
    from rasterio.crs import CRS

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.tmp")
    with rasterio.open(tmp, "w", driver="GTiff", width=image.shape[1], height=image.shape[0],
                       count=1, dtype="float32", crs=CRS.from_epsg(epsg),
                       transform=Affine(*transform), nodata=-9999.0) as dst:
        dst.write(np.asarray(image, dtype=np.float32), 1)
    tmp.replace(path)
    return path


def pixel_to_map(row: float, col: float, transform=RIVER_TRANSFORM) -> tuple[float, float]:
    """Map coordinates (x, y) of the centre of pixel (row, col)."""
    a, b, c, d, e, f = transform
    return (c + a * (col + 0.5) + b * (row + 0.5), f + d * (col + 0.5) + e * (row + 0.5))


def river_seed(rows, col: int | None = None) -> dict:
    """A raster seed on the river, in map coordinates."""
    col = len(rows) // 2 if col is None else col
    x, y = pixel_to_map(round(float(rows[col])), col)
    return {"name": "river", "kind": "curve", "x": x, "y": y}


def write_seeds_csv(seeds: list[dict], path) -> Path:
    """Write seeds as a CSV with the columns the pipeline reads."""
    cols = ["name", "kind", "section", "iline", "xline", "twt", "x", "y"]
    path = Path(path)
    with open(path, "w", newline="", encoding="utf-8") as fh:
        w = csv.DictWriter(fh, fieldnames=cols)
        w.writeheader()
        for s in seeds:
            w.writerow({k: s.get(k, "") for k in cols})
    return path


def make(outdir=HERE, *, n_ilines: int = 32, n_xlines: int = 40,
         n_samples: int = 150) -> dict[str, Path]:
    """Write ``data/demo.sgy``, ``data/river.tif`` and ``seeds.csv`` into ``outdir``."""
    outdir = Path(outdir)
    vol = demo_volume(n_ilines, n_xlines, n_samples)
    segy = write_segy(vol, outdir / "data" / "demo.sgy")
    img, rows = river_image()
    tif = write_geotiff(img, outdir / "data" / "river.tif")
    seeds = seismic_seeds(vol) + [river_seed(rows)]
    csv_path = write_seeds_csv(seeds, outdir / "seeds.csv")
    frames = write_frames(outdir / "data" / "frames.npy")
    return {"segy": segy, "geotiff": tif, "seeds_csv": csv_path, "frames": frames}


def write_frames(path) -> Path:
    """A particle image stack ``(T, H, W)`` as ``.npy``, for ``horizon track`` (the
    README's example; its seed is :data:`FRAMES_SEED`)."""
    from horizon import synthetic

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    ps = synthetic.particle_stack(30, 32, noise=0.1, rng=3)
    np.save(path, np.asarray(ps.stack, dtype=np.float32))
    return path


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    outdir = Path(argv[0]) if argv else HERE
    paths = make(outdir)
    for k, p in paths.items():
        print(f"wrote {k}: {p}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
