"""Write the exploration notebooks (no outputs) with nbformat.

    python notebooks/make_notebooks.py

The notebooks are committed as written here, without outputs; tests/test_notebooks.py
executes them. Edit this file, not the .ipynb files, and run it again.
"""

from __future__ import annotations

from pathlib import Path

import nbformat
from nbformat.v4 import new_code_cell, new_markdown_cell, new_notebook

HERE = Path(__file__).resolve().parent

FIND_ROOT = '''\
import sys
from pathlib import Path

# the repository root (for pipelines/make_example_data.py), wherever the kernel started
ROOT = next(p for p in [Path.cwd(), *Path.cwd().parents]
            if (p / "pipelines" / "make_example_data.py").exists())
sys.path.insert(0, str(ROOT / "pipelines"))'''

NB1 = [
    new_markdown_cell("""\
# 01 — The objective function

The tracer minimises, per segment, the mean dissimilarity of neighbouring windows
`L_corr = mean_t (1 − cos(v_t, v_{t+1}))` plus `λ1 L_reg` (Eq. 14) and `λ2 L_cont`
(Eq. 15). As in the paper's Figs. 4–5 we map it over the two coefficients of a quadratic
segment, `y(s) = y0 + β1 s + β2 s²`, with β from −1.5 to 1.5, on a simulated horizontal
edge (20 × 20 pixels, W = 5, N = 2), for the B-spline degrees Ω = 0…3, with and without
the penalty terms, and for Δt = 2 against 4.

The values come from `horizon.reference.segment_objective`, the plain-NumPy statement of
the objective that the numba kernels are tested against. Its coefficients are scaled by
the segment length (`coef_n = β_n Δt^n`)."""),
    new_code_cell("""\
import matplotlib
import matplotlib.pyplot as plt
import numpy as np

from horizon.reference import segment_objective

# a horizontal edge: rows j >= 10 are bright; the tracing axis t runs along the edge
N_PIX, W, T0, Y0 = 20, 5, 4, 10.0
edge = np.zeros((N_PIX, N_PIX))
edge[:, 10:] = 1.0
BETA = np.linspace(-1.5, 1.5, 19)
_CACHE = {}

def surface(omega, dt, lam_reg=0.0, lam_cont=0.0):
    \"\"\"L over the (beta1, beta2) grid for one segment starting on the edge.\"\"\"
    key = (omega, dt, lam_reg, lam_cont)
    if key in _CACHE:
        return _CACHE[key]
    out = np.empty((BETA.size, BETA.size))
    for a, b2 in enumerate(BETA):
        for b, b1 in enumerate(BETA):
            coef = np.array([b1 * dt, b2 * dt**2])
            out[a, b] = segment_objective(
                edge, T0, 1, dt, dt, Y0, 0.0, coef, W=W, omega=omega, demean=False,
                ref=np.zeros(2 * W + 1), anchor_w=0.0, event="none", event_w=0.0, amp=1.0,
                lam_reg=lam_reg, lam_cont=lam_cont, cont_abs=True, has_prev=True,
                prev_d1=0.0, prev_d2=0.0)
    _CACHE[key] = out
    return out

def show(ax, z, title):
    im = ax.imshow(z, origin="lower", extent=[BETA[0], BETA[-1], BETA[0], BETA[-1]],
                   cmap="viridis", aspect="equal")
    ax.plot(0, 0, "r+", ms=10)
    ax.set_title(title, fontsize=9)
    ax.set_xlabel("β1"); ax.set_ylabel("β2")
    return im"""),
    new_markdown_cell("""\
## Ω = 0 … 3, with and without the penalties (Δt = 4)

Rows: `L_corr`, `L_corr + L_reg`, `L_corr + 0.1 L_cont`. Ω = 0 (nearest neighbour) is a
step function — zero gradient almost everywhere — which is why the tracer needs Ω ≥ 1
for gradient descent; higher Ω gives a smoother bowl around the true curve (β = 0, the
red cross)."""),
    new_code_cell("""\
variants = [("L_corr", 0.0, 0.0), ("L_corr + L_reg", 1.0, 0.0),
            ("L_corr + 0.1 L_cont", 0.0, 0.1)]
fig, axes = plt.subplots(3, 4, figsize=(12, 9), constrained_layout=True)
minima = {}
for r, (label, lr, lc) in enumerate(variants):
    for omega in range(4):
        z = surface(omega, 4, lr, lc)
        a, b = np.unravel_index(np.argmin(z), z.shape)
        minima[(label, omega)] = (BETA[b], BETA[a])
        im = show(axes[r, omega], z, f"Ω = {omega}: {label}")
        fig.colorbar(im, ax=axes[r, omega], shrink=0.7)
plt.show()
for k, v in minima.items():
    print(f"{k[0]:>20s}  Ω={k[1]}  argmin (β1, β2) = ({v[0]:+.3f}, {v[1]:+.3f})")"""),
    new_markdown_cell("""\
## Δt = 2 against Δt = 4 (Ω = 2, `L_corr`)

A longer segment averages more window pairs: the valley around the true curve narrows in
β2, whose effect grows with `s²`."""),
    new_code_cell("""\
fig, axes = plt.subplots(1, 2, figsize=(8, 4), constrained_layout=True)
for ax, dt in zip(axes, (2, 4)):
    z = surface(2, dt)
    fig.colorbar(show(ax, z, f"Ω = 2, Δt = {dt}"), ax=ax, shrink=0.8)
plt.show()
z2, z4 = surface(2, 2), surface(2, 4)
print("fraction of the grid below 0.05:", (z2 < 0.05).mean().round(3), "(Δt=2) vs",
      (z4 < 0.05).mean().round(3), "(Δt=4)")"""),
    new_code_cell("""\
# a profile through beta2 = 0: the objective against beta1 for each Ω
fig, ax = plt.subplots(figsize=(6, 3.5))
mid = BETA.size // 2
for omega in range(4):
    ax.plot(BETA, surface(omega, 4)[mid], label=f"Ω = {omega}")
ax.set_xlabel("β1 (β2 = 0)"); ax.set_ylabel("L_corr"); ax.legend()
plt.show()"""),
]

NB2 = [
    new_markdown_cell("""\
# 02 — A horizon in a SEG-Y volume

Open a SEG-Y lazily, pick a seed, trace a curve in a section and a surface through the
volume, look at them, write them, and record the tracing to rerun.

By default a small synthetic volume is written to a temporary folder (with real inline
/ crossline numbers and CDP coordinates), removed when the notebook ends. To use a
survey of your own, set the environment variable `HORIZON_SEGY` to its path before
starting Jupyter, or set `SEGY` below (and pick a seed of your own)."""),
    new_code_cell(FIND_ROOT + '''

import tempfile

import matplotlib.pyplot as plt
import numpy as np

import horizon
from horizon import io

import make_example_data as ex

import os

# a temporary folder, deleted by the last cell (and at the latest when the kernel exits)
_TMP = tempfile.TemporaryDirectory(prefix="horizon-nb02-")
WORK = Path(_TMP.name)
SEGY = os.environ.get("HORIZON_SEGY")  # your survey, or None for the synthetic demo
if SEGY:
    path = Path(SEGY)
    truth = None
else:
    truth = ex.demo_volume(32, 40, 150)
    path = ex.write_segy(truth, WORK / "demo.sgy")
vol = io.open_segy(path)   # lazy: headers scanned, samples read on demand
io.describe(path)'''),
    new_code_cell("""\
vol"""),
    new_markdown_cell("## A seed and a curve in the inline section through it"),
    new_code_cell("""\
if truth is not None:
    i, j = 16, 20
    seed = {"iline": int(vol.iline[i]), "xline": int(vol.xline[j]),
            "twt": round(float(truth.horizons[1, i, j]) * truth.dt_ms, 1)}
else:  # F3: a seed of your own
    seed = {"iline": int(vol.iline[vol.sizes["iline"] // 2]),
            "xline": int(vol.xline[vol.sizes["xline"] // 2]), "twt": 1000.0}
print("seed", seed)
section = vol.sel(iline=seed["iline"]).load()
curve = horizon.trace_curve(section, {"xline": seed["xline"], "twt": seed["twt"]},
                            params=horizon.TraceParams.seismic())
print(len(curve), "points, stop:", curve.stop_reason,
      "mean similarity", np.nanmean(curve.similarity).round(3))
cds = curve.to_dataset()"""),
    new_code_cell("""\
fig, ax = plt.subplots(figsize=(8, 4))
lim = float(np.nanpercentile(np.abs(section.values), 99))
ax.imshow(section.values.T, aspect="auto", cmap="seismic", vmin=-lim, vmax=lim,
          extent=[float(section.xline[0]), float(section.xline[-1]),
                  float(section.twt[-1]), float(section.twt[0])])
ax.plot(cds["xline"], cds["twt"], "k-", lw=2, label="traced")
if truth is not None:
    ax.plot(vol.xline, truth.horizons[1, 16] * truth.dt_ms, "y--", lw=1, label="truth")
ax.plot(seed["xline"], seed["twt"], "g*", ms=14, label="seed")
ax.set_xlabel("xline"); ax.set_ylabel("twt (ms)"); ax.set_title(f"inline {seed['iline']}")
ax.legend(); plt.show()"""),
    new_markdown_cell("## The surface from the same seed"),
    new_code_cell("""\
# seismic(): event "auto" (peak or trough after the sign at the seed) and fault jumps
surf = horizon.trace_surface(vol, seed, params=horizon.TraceParams.seismic())
sds = surf.to_dataset()
print(f"coverage {surf.coverage:.3f}, mean similarity {np.nanmean(surf.similarity):.3f}, "
      f"period {surf.period:.1f} samples")
if truth is not None:
    err = surf.sample_index - truth.horizons[1]
    print("median |error| (samples):", float(np.nanmedian(np.abs(err))).__round__(3))"""),
    new_code_cell("""\
fig, axes = plt.subplots(1, 2, figsize=(11, 4), constrained_layout=True)
ext = [float(sds.xline[0]), float(sds.xline[-1]), float(sds.iline[-1]), float(sds.iline[0])]
im = axes[0].imshow(sds["twt"], extent=ext, aspect="auto", cmap="viridis_r")
fig.colorbar(im, ax=axes[0], label="twt (ms)")
axes[0].set_title("horizon twt"); axes[0].set_xlabel("xline"); axes[0].set_ylabel("iline")
im = axes[1].imshow(sds["confidence"], extent=ext, aspect="auto", vmin=0, vmax=1,
                    cmap="magma")
fig.colorbar(im, ax=axes[1], label="confidence")
axes[1].set_title("confidence"); axes[1].set_xlabel("xline")
for ax in axes:
    ax.plot(seed["xline"], seed["iline"], "c*", ms=12)
plt.show()"""),
    new_code_cell("""\
# the surface in a crossline section
xs = vol.sel(xline=seed["xline"]).load()
fig, ax = plt.subplots(figsize=(8, 4))
lim = float(np.nanpercentile(np.abs(xs.values), 99))
ax.imshow(xs.values.T, aspect="auto", cmap="gray", vmin=-lim, vmax=lim,
          extent=[float(xs.iline[0]), float(xs.iline[-1]), float(xs.twt[-1]),
                  float(xs.twt[0])])
ax.plot(sds.iline, sds["twt"].sel(xline=seed["xline"]), "r-", lw=2)
ax.set_xlabel("iline"); ax.set_ylabel("twt (ms)"); ax.set_title(f"xline {seed['xline']}")
plt.show()"""),
    new_markdown_cell("## Write the results, record to rerun"),
    new_code_cell("""\
io.write(cds, WORK / "curve.nc")
io.write(sds, WORK / "surface.zarr")
io.export_points(sds, WORK / "surface.txt")
back = io.read(WORK / "surface.zarr")
assert np.array_equal(back["twt"].values, sds["twt"].values, equal_nan=True)
print(sorted(p.name for p in WORK.iterdir()))"""),
    new_code_cell("""\
try:
    from horizon.log import Recorder
except ImportError:  # rerun-sdk is an optional extra
    Recorder = None
if Recorder is not None:
    with Recorder(WORK / "seismic.rrd") as rec:
        horizon.trace_curve(section, {"xline": seed["xline"], "twt": seed["twt"]},
                            params=horizon.TraceParams.seismic(record=True), recorder=rec)
        horizon.trace_surface(vol, seed, params=horizon.TraceParams.seismic(), recorder=rec)
    print("recording:", WORK / "seismic.rrd", (WORK / "seismic.rrd").stat().st_size, "bytes")
    print("view it with:  rerun", WORK / "seismic.rrd", " (before the next cell deletes it)")"""),
    new_markdown_cell("## Clean up: the temporary folder and everything in it"),
    new_code_cell("""\
_TMP.cleanup()
print("removed", WORK, "-", WORK.exists())"""),
]

NB3 = [
    new_markdown_cell("""\
# 03 — A feature in a GeoTIFF

Trace a bright meandering line (a river) in a synthetic GeoTIFF with a CRS, plot it in
map coordinates and export it. A GeoTIFF of your own is shown too when the environment
variable `HORIZON_GEOTIFF` names one."""),
    new_code_cell(FIND_ROOT + '''

import tempfile

import matplotlib.pyplot as plt
import numpy as np

import horizon
from horizon import io

import make_example_data as ex

# a temporary folder, deleted by the last cell (and at the latest when the kernel exits)
_TMP = tempfile.TemporaryDirectory(prefix="horizon-nb03-")
WORK = Path(_TMP.name)
image, true_rows = ex.river_image(60, 90)
tif = ex.write_geotiff(image, WORK / "river.tif")   # EPSG:32631, 10 m pixels
raster = io.open_geotiff(tif)
raster'''),
    new_code_cell("""\
seed = ex.river_seed(true_rows, col=20)
print("seed in map coordinates:", seed)
# the default parameters (short segments) follow the meanders; the lines() preset's
# 24-pixel segments suit straight lane markings and cut across tight bends here
p = horizon.TraceParams()
curve = horizon.trace_curve(raster, {"y": seed["y"], "x": seed["x"]}, axis="x", params=p)
ds = curve.to_dataset()
print(len(curve), "points; stop:", curve.stop_reason,
      "; mean similarity", np.nanmean(curve.similarity).round(3))
ds"""),
    new_code_cell("""\
x, y = raster.x.values, raster.y.values
dx, dy = abs(x[1] - x[0]), abs(y[1] - y[0])
extent = [x[0] - dx / 2, x[-1] + dx / 2, y[-1] - dy / 2, y[0] + dy / 2]
fig, ax = plt.subplots(figsize=(9, 6))
ax.imshow(raster.values, extent=extent, cmap="gray")
ax.plot(ds["x"], ds["y"], "r-", lw=2, label="traced")
true_y = y[0] - dy * true_rows   # row -> map y (north-up raster)
ax.plot(x, true_y, "c--", lw=1, label="truth")
ax.plot(seed["x"], seed["y"], "y*", ms=14, label="seed")
ax.set_xlabel("easting (m)"); ax.set_ylabel("northing (m)")
ax.set_title("river traced in EPSG:32631"); ax.legend(); plt.show()
err = np.interp(ds["x"].values, x, true_y) - ds["y"].values
print("median |error|:", round(float(np.median(np.abs(err))), 2), "m")"""),
    new_markdown_cell("## Export"),
    new_code_cell("""\
io.write(ds, WORK / "river_curve.nc")
pts = np.column_stack([ds["x"].values, ds["y"].values, ds["similarity"].values])
np.savetxt(WORK / "river_curve.csv", pts, delimiter=",", header="x,y,similarity",
           comments="", fmt="%.3f")
print(open(WORK / "river_curve.csv").read()[:200])
print(sorted(p.name for p in WORK.iterdir()))"""),
    new_markdown_cell("## A GeoTIFF of your own (only when `HORIZON_GEOTIFF` names one)"),
    new_code_cell("""\
import os

LANDSAT = Path(os.environ.get("HORIZON_GEOTIFF", ""))
if LANDSAT.name and LANDSAT.exists():
    band = io.open_geotiff(LANDSAT, band=1)
    print(dict(band.sizes), band.attrs.get("crs", "")[:60])
    step = max(1, band.sizes["x"] // 400)
    small = band.isel(x=slice(None, None, step), y=slice(None, None, step))
    fig, ax = plt.subplots(figsize=(7, 6))
    ax.imshow(small.values, cmap="gray",
              extent=[float(small.x[0]), float(small.x[-1]), float(small.y[-1]),
                      float(small.y[0])])
    ax.set_title(f"{LANDSAT.name}, band 1 (decimated)"); plt.show()
else:
    print("no HORIZON_GEOTIFF given")"""),
    new_markdown_cell("## Clean up: the temporary folder and everything in it"),
    new_code_cell("""\
_TMP.cleanup()
print("removed", WORK, "-", WORK.exists())"""),
]


def write_all() -> list[Path]:
    out = []
    for name, cells in (("01_objective.ipynb", NB1), ("02_seismic.ipynb", NB2),
                        ("03_raster.ipynb", NB3)):
        nb = new_notebook(cells=cells, metadata={
            "kernelspec": {"name": "python3", "display_name": "Python 3",
                           "language": "python"},
            "language_info": {"name": "python"},
        })
        path = HERE / name
        nbformat.validate(nb)
        nbformat.write(nb, path)
        out.append(path)
    return out


if __name__ == "__main__":
    for p in write_all():
        print("wrote", p)
