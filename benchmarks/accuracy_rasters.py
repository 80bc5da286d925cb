"""Accuracy of the free-direction raster tracer on roads and rivers from one seed.

Two independent scene generators, reported side by side:

- ``drawn``: vector-drawn RGB scenes (384 x 384): a road 10-40 px wide in any
  direction with dashed centre and solid edge markings, cars, building shadows across
  it, tree crowns over its edges and a crossing road (an intersection); or a
  meandering river 8-30 px wide whose width varies along it, with sandy banks and a
  tributary. Land is a two-colour smooth-noise vegetation texture.
- ``landsat``: real texture: the land of the Landsat 7 scene (``--landsat``, default
  ``../shared/data/landsat_coast/RGB.byte.tif``), rotated, zoomed and warped by a
  random smooth displacement field, with a road (a grey version of the scene's sea
  texture) or a river (its sea texture, varying width) painted along a random curve.
- ``drawn`` edges (kind ``edge``, traced with ``feature="edge"``): a meandering
  land/water boundary with small inlets; land a three-colour procedural noise texture
  whose colours drift across the scene, water a dark noise texture with a shallow
  (lighter) strip of varying width along the shore, soft clouds with offset shadows.
  Nothing comes from the Landsat scene; the truth is the boundary polyline. The edge
  mode's look-ahead reach (``BAND_EDGE_REACH``) is chosen on these scenes at seeds 0-3
  (``--kinds edge --edge-reach R``); seeds 100 and 200 and the coast are reported.

Plus the existing synthetic lanes (``horizon.synthetic.lane_image``, the
``paper_table2.py`` images; bright lighting) traced in free mode, and the real Landsat
coast from a seed on the east shore (no reference line exists: its length, its stop
reasons and how much of it runs along the land/sea boundary of a simple colour
classification are reported).

Scores, per scene, against the true centreline: completeness (fraction of the true
centreline within 3 px of the traced curve; the truth is limited to points more than
16 px inside the image), correctness (fraction of traced points within 3 px of the
truth) and the median distance of the traced points to the truth (px). The baseline
is the project's minimal path (``horizon.baselines.minimal_path``, the paper's FMM
metric) run in the same process on the band mean, GIVEN BOTH TRUE END POINTS of the
centreline (the tracer gets one seed).

    python benchmarks/accuracy_rasters.py                 # 8 scenes per kind and generator
    python benchmarks/accuracy_rasters.py --quick         # 2 per kind
    python benchmarks/accuracy_rasters.py --seeds 100     # another set of scenes
    python benchmarks/accuracy_rasters.py -n 4 --seeds 0 --kinds edge --edge-reach 32 \
        --out /tmp/sweep32.md                             # the reach sweep (tuning seeds)

Writes ``benchmarks/results/accuracy_rasters.md``.
"""

from __future__ import annotations

import argparse
import math
import os
import sys
import time
import warnings

if __package__ in (None, ""):
    sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

import itertools

import numpy as np
from scipy.ndimage import gaussian_filter, map_coordinates
from scipy.spatial import cKDTree

N = 384
TOL = 3.0
BORDER = 16
# beside the repository (../shared/data), also from a worktree one level deeper
_HERE = os.path.dirname(os.path.abspath(__file__))
_CANDIDATES = [os.path.join(_HERE, *[".."] * k, "shared", "data", "landsat_coast",
                            "RGB.byte.tif") for k in (2, 3)]
DEFAULT_LANDSAT = next((c for c in _CANDIDATES if os.path.exists(c)), _CANDIDATES[0])


# ----------------------------------------------------------------------------------
# geometry helpers
# ----------------------------------------------------------------------------------
def _centreline(rng, n=N, amp=(0, 60), wl=(180, 500)):
    """A smooth random curve through the image in a random direction, sampled every
    0.25 px: (M, 2) (row, col) and the arc length (M,)."""
    ang = rng.uniform(0, 2 * np.pi)
    d = np.array([math.sin(ang), math.cos(ang)])
    nrm = np.array([-d[1], d[0]])
    c = np.array([n / 2, n / 2]) + rng.uniform(-n / 8, n / 8, 2)
    s = np.arange(-1.2 * n, 1.2 * n, 0.25)
    a1, a2 = rng.uniform(*amp), rng.uniform(0, amp[1] / 3)
    l1, l2 = rng.uniform(*wl), rng.uniform(wl[0] / 2, wl[1] / 2)
    off = a1 * np.sin(2 * np.pi * s / l1 + rng.uniform(0, 6.3)) + \
        a2 * np.sin(2 * np.pi * s / l2 + rng.uniform(0, 6.3))
    pts = c[None] + s[:, None] * d[None] + off[:, None] * nrm[None]
    seg = np.hypot(*np.diff(pts, axis=0).T)
    arc = np.concatenate([[0.0], np.cumsum(seg)])
    inside = (pts[:, 0] > -60) & (pts[:, 0] < n + 60) & (pts[:, 1] > -60) & \
        (pts[:, 1] < n + 60)
    return pts[inside], arc[inside]


def _distance(pts, n=N):
    """Per pixel: distance to the polyline, the index of the nearest sample."""
    tree = cKDTree(pts)
    rr, cc = np.mgrid[0:n, 0:n]
    d, i = tree.query(np.column_stack([rr.ravel(), cc.ravel()]))
    return d.reshape(n, n), i.reshape(n, n)


def _smooth_noise(rng, sigma, n=N):
    f = gaussian_filter(rng.standard_normal((n, n)), sigma)
    return (f - f.mean()) / (f.std() + 1e-12)


def _cover(d, half):
    return np.clip(half + 0.5 - d, 0.0, 1.0)


def _vegetation(rng, n=N):
    t = _smooth_noise(rng, 12, n)
    fine = _smooth_noise(rng, 1.5, n)
    green = np.array([0.20, 0.34, 0.14])
    brown = np.array([0.42, 0.36, 0.24])
    mix = np.clip(0.5 + 0.35 * t, 0, 1)[..., None]
    img = mix * green + (1 - mix) * brown
    return img * (1 + 0.12 * fine[..., None])


# ----------------------------------------------------------------------------------
# generator A: vector-drawn scenes
# ----------------------------------------------------------------------------------
def drawn_road(seed):
    rng = np.random.default_rng(seed)
    w = rng.uniform(10, 40)
    pts, arc = _centreline(rng)
    d, idx = _distance(pts)
    img = _vegetation(rng)
    # crossing road: the intersection
    pts2, _ = _centreline(np.random.default_rng(seed + 7919), amp=(0, 20))
    d2, _ = _distance(pts2)
    w2 = rng.uniform(8, 30)
    asphalt = np.array([0.36, 0.36, 0.38]) * (1 + 0.05 * _smooth_noise(rng, 3)[..., None])
    for dd, ww in ((d2, w2), (d, w)):
        cov = _cover(dd, ww / 2)[..., None]
        img = cov * asphalt + (1 - cov) * img
    s = arc[idx]
    # markings: dashed centre line, solid edge lines
    dash = (np.mod(s, 24.0) < 12.0)
    centre = _cover(d, 0.75) * dash
    edge = _cover(np.abs(d - (w / 2 - 2.0)), 0.5) * (d < w / 2)
    paint = np.clip(centre + edge, 0, 1)[..., None]
    img = paint * 0.9 + (1 - paint) * img
    # cars on the road
    tang = np.gradient(pts, axis=0)
    tang /= np.linalg.norm(tang, axis=1, keepdims=True)
    rr, cc = np.mgrid[0:N, 0:N]
    cars = []
    for _ in range(rng.integers(3, 9)):
        k = rng.integers(0, len(pts))
        side = rng.choice([-1, 1]) * w / 4
        t, nrm = tang[k], np.array([-tang[k][1], tang[k][0]])
        ctr = pts[k] + side * nrm
        L, Wc = 0.25 * w + 5, 0.12 * w + 2.5
        u = (rr - ctr[0]) * t[0] + (cc - ctr[1]) * t[1]
        v = (rr - ctr[0]) * nrm[0] + (cc - ctr[1]) * nrm[1]
        m = (np.abs(u) < L / 2) & (np.abs(v) < Wc / 2)
        col = [np.array([0.8, 0.1, 0.1]), np.array([0.92, 0.92, 0.92]),
               np.array([0.1, 0.15, 0.5]), np.array([0.05, 0.05, 0.05])][rng.integers(4)]
        img[m] = col
        cars.append(ctr)
    # building shadows: dark bands across the road
    shadows = []
    for _ in range(rng.integers(2, 5)):
        k = rng.integers(0, len(pts))
        ang = rng.uniform(0, np.pi)
        dirv = np.array([math.sin(ang), math.cos(ang)])
        u = (rr - pts[k][0]) * dirv[0] + (cc - pts[k][1]) * dirv[1]
        m = (np.abs(u) < rng.uniform(5, 15)) & (d < w * 1.5)
        img[m] *= 0.55
        shadows.append(pts[k])
    # tree crowns over the road edges
    trees = []
    for _ in range(rng.integers(3, 7)):
        k = rng.integers(0, len(pts))
        r = rng.uniform(0.3, 0.6) * w
        nrm = np.array([-tang[k][1], tang[k][0]])
        ctr = pts[k] + rng.choice([-1, 1]) * (w / 2 + r * rng.uniform(-0.1, 0.6)) * nrm
        m = np.hypot(rr - ctr[0], cc - ctr[1]) < r
        crown = np.array([0.12, 0.26, 0.09]) * (1 + 0.25 * _smooth_noise(rng, 1.2))[..., None]
        img[m] = crown[m]
        trees.append(ctr)
    img = img + 0.03 * rng.standard_normal(img.shape)
    avoid = np.array(cars + shadows + trees)
    return np.moveaxis(np.clip(img, 0, 1), -1, 0), pts, _seed_on(pts, avoid, w, rng), w


def drawn_river(seed):
    rng = np.random.default_rng(seed)
    w0 = rng.uniform(8, 30)
    pts, arc = _centreline(rng, amp=(20, 70), wl=(150, 320))
    d, idx = _distance(pts)
    s = arc[idx]
    lw = rng.uniform(150, 400)
    width = w0 * (1 + 0.4 * np.sin(2 * np.pi * s / lw + rng.uniform(0, 6.3)))
    img = _vegetation(rng)
    # a tributary joining from one side
    trib, _ = _centreline(np.random.default_rng(seed + 104729), amp=(5, 30))
    dt_, _ = _distance(trib)
    tw = rng.uniform(4, 10)
    water = np.array([0.10, 0.19, 0.28]) * (1 + 0.15 * _smooth_noise(rng, 6)[..., None])
    sand = np.array([0.55, 0.50, 0.38])
    bank = _cover(d, width / 2 + 2.5)[..., None]
    img = bank * sand + (1 - bank) * img
    for dd, half in ((dt_, tw / 2), (d, width / 2)):
        cov = _cover(dd, half)[..., None]
        img = cov * water + (1 - cov) * img
    img = img + 0.03 * rng.standard_normal(img.shape)
    return np.moveaxis(np.clip(img, 0, 1), -1, 0), pts, _seed_on(pts, None, w0, rng), w0


# ----------------------------------------------------------------------------------
# generator C: a land/water (or field) boundary, procedural textures only
# ----------------------------------------------------------------------------------
def _boundary(rng, n=N):
    """A meandering boundary through the image with a few small inlets (narrow
    notches into the land): (M, 2) (row, col), sampled every 0.25 px."""
    ang = rng.uniform(0, 2 * np.pi)
    d = np.array([math.sin(ang), math.cos(ang)])
    nrm = np.array([-d[1], d[0]])
    c = np.array([n / 2, n / 2]) + rng.uniform(-n / 10, n / 10, 2)
    s = np.arange(-1.2 * n, 1.2 * n, 0.25)
    off = np.zeros_like(s)
    for amp, wl in ((rng.uniform(20, 60), rng.uniform(160, 360)),
                    (rng.uniform(4, 20), rng.uniform(50, 120)),
                    (rng.uniform(1, 4), rng.uniform(15, 30))):
        off += amp * np.sin(2 * np.pi * s / wl + rng.uniform(0, 6.3))
    # inlets: smooth notches 6-18 px deep and 8-20 px wide, towards the land (+nrm)
    for s0 in rng.uniform(-n / 2, n / 2, rng.integers(2, 5)):
        off += rng.uniform(6, 18) * np.exp(-0.5 * ((s - s0) / rng.uniform(4, 10)) ** 2)
    pts = c[None] + s[:, None] * d[None] + off[:, None] * nrm[None]
    inside = np.all((pts > -60) & (pts < n + 60), axis=1)
    return pts[inside]


def _signed_side(pts, n=N):
    """Per pixel: the distance to the boundary polyline and its side (+1: land, the
    side its left normal points to; -1: water)."""
    d, i = _distance(pts, n)
    tang = np.gradient(pts, axis=0)
    rr, cc = np.mgrid[0:n, 0:n]
    dr, dc = rr - pts[i, 0], cc - pts[i, 1]
    cross = tang[i, 0] * dc - tang[i, 1] * dr
    return d, np.where(cross < 0, 1.0, -1.0)


def drawn_edge(seed):
    """A land/water boundary: land a three-colour noise texture (fields, soil, scrub)
    whose colours drift across the scene, water a dark noise texture with its own drift
    and a shallow (lighter, turquoise-brown) strip of varying width along the shore,
    soft clouds with offset shadows, small inlets; truth: the boundary polyline."""
    rng = np.random.default_rng(seed)
    pts = _boundary(rng)
    d, side = _signed_side(pts)
    land_side = side > 0
    drift = np.stack([_smooth_noise(rng, 60) for _ in range(3)], -1)
    t1, t2 = _smooth_noise(rng, rng.uniform(5, 14)), _smooth_noise(rng, 2.5)
    fine = _smooth_noise(rng, 1.0)
    cols = np.array([[0.30, 0.38, 0.16], [0.50, 0.42, 0.30], [0.22, 0.27, 0.12]])
    cols = cols * rng.uniform(0.8, 1.2, (3, 1))
    wts = np.stack([np.clip(0.5 + 0.5 * t1, 0, 1), np.clip(0.5 - 0.5 * t1, 0, 1),
                    np.clip(0.5 * t2, 0, 1)], -1)
    land = (wts @ cols) / wts.sum(-1, keepdims=True).clip(1e-6)
    land = land * (1 + 0.10 * fine[..., None]) + 0.05 * drift
    deep = np.array([0.06, 0.12, 0.20]) * rng.uniform(0.8, 1.3)
    water = deep * (1 + 0.12 * _smooth_noise(rng, 8)[..., None]) + 0.02 * drift
    shallow = np.array([0.20, 0.30, 0.30]) * rng.uniform(0.8, 1.2)
    sw = rng.uniform(3, 14) * (1 + 0.5 * _smooth_noise(rng, 25))
    fade = np.exp(-np.maximum(d, 0) / np.maximum(sw, 1.0))[..., None] * (~land_side)[..., None]
    water = fade * shallow + (1 - fade) * water
    # a soft (1 px) shore between the two
    cov = gaussian_filter(np.where(land_side, 1.0, 0.0), 0.8)[..., None]
    img = cov * land + (1 - cov) * water
    # clouds (soft white) and their shadows (offset, darker)
    rr, cc = np.mgrid[0:N, 0:N]
    sh = rng.uniform(8, 20, 2) * rng.choice([-1, 1], 2)
    clouds = []
    for _ in range(rng.integers(1, 4)):
        ctr = rng.uniform(40, N - 40, 2)
        rad = rng.uniform(10, 28)
        shape = 1 + 0.3 * _smooth_noise(rng, 6)
        a = np.clip(1.2 - np.hypot(rr - ctr[0], cc - ctr[1]) / (rad * shape), 0, 1)
        a = rng.uniform(0.3, 0.7) * gaussian_filter(a, 2.0)
        s_ = np.clip(1.2 - np.hypot(rr - ctr[0] - sh[0], cc - ctr[1] - sh[1]) /
                     (rad * shape), 0, 1)
        img = img * (1 - 0.4 * gaussian_filter(s_, 2.0)[..., None])
        img = a[..., None] * 0.85 + (1 - a[..., None]) * img
        clouds += [ctr, ctr + sh]
    img = img + 0.025 * rng.standard_normal(img.shape)
    w = 4.0
    return (np.moveaxis(np.clip(img, 0, 1), -1, 0), pts,
            _seed_on(pts, np.array(clouds), 30.0, rng), w)


def _seed_on(pts, avoid, w, rng):
    """A seed on the centreline near the image centre, away from cars, trees, shadows."""
    inside = np.all((pts > 60) & (pts < N - 60), axis=1)
    cand = np.where(inside)[0]
    rng.shuffle(cand)
    for k in cand:
        if avoid is None or np.min(np.hypot(*(avoid - pts[k]).T)) > w + 10:
            return float(pts[k][0]), float(pts[k][1])
    k = cand[0]
    return float(pts[k][0]), float(pts[k][1])


# ----------------------------------------------------------------------------------
# generator B: real Landsat texture, warped
# ----------------------------------------------------------------------------------
class LandsatTextures:
    def __init__(self, path):
        import rasterio

        with rasterio.open(path) as src:
            a = src.read().astype(float) / 255.0
        self.a = a
        # land: the island's interior; sea: the dark water east of it
        self.land = a[:, 480:620, 330:450]
        self.sea = a[:, 260:560, 480:640]

    def _warp(self, rng, tex):
        nb, h, w = tex.shape
        zoom = rng.uniform(1.6, 2.4)
        ang = rng.uniform(0, 2 * np.pi)
        rr, cc = np.mgrid[0:N, 0:N].astype(float)
        rr -= N / 2
        cc -= N / 2
        dr = 10 * _smooth_noise(rng, 30)
        dc = 10 * _smooth_noise(rng, 30)
        r = (math.cos(ang) * rr - math.sin(ang) * cc + dr) / zoom
        c = (math.sin(ang) * rr + math.cos(ang) * cc + dc) / zoom
        r = np.mod(r + h / 2, 2 * h)
        c = np.mod(c + w / 2, 2 * w)
        # mirror tiling: seamless
        r = np.where(r >= h, 2 * h - 1 - r, r)
        c = np.where(c >= w, 2 * w - 1 - c, c)
        return np.stack([map_coordinates(tex[b], [r, c], order=1, mode="nearest")
                         for b in range(nb)])

    def scene(self, seed, kind):
        rng = np.random.default_rng(seed)
        land = self._warp(rng, self.land)
        sea = self._warp(rng, self.sea)
        if kind == "road":
            w = rng.uniform(10, 40)
            pts, arc = _centreline(rng)
            d, idx = _distance(pts)
            grey = sea.mean(0, keepdims=True)
            fill = np.repeat(0.25 + 2.0 * (grey - grey.mean()) + 0.0, 3, 0) * \
                np.array([1.0, 1.0, 1.05])[:, None, None]
            half = w / 2
        else:
            w = rng.uniform(8, 30)
            pts, arc = _centreline(rng, amp=(20, 70), wl=(150, 320))
            d, idx = _distance(pts)
            s = arc[idx]
            half = w / 2 * (1 + 0.4 * np.sin(2 * np.pi * s / rng.uniform(150, 400) +
                                             rng.uniform(0, 6.3)))
            fill = sea
        cov = gaussian_filter(_cover(d, half), 1.0)[None]
        img = cov * fill + (1 - cov) * land
        return np.clip(img, 0, 1), pts, _seed_on(pts, None, w, rng), w


# ----------------------------------------------------------------------------------
# scoring
# ----------------------------------------------------------------------------------
def _densify(rc):
    rc = np.asarray(rc, dtype=float)
    if len(rc) < 2:
        return rc
    out = [rc[:1]]
    for a, b in itertools.pairwise(rc):
        n = max(1, math.ceil(np.hypot(*(b - a)) / 0.5))
        t = np.linspace(0, 1, n + 1)[1:, None]
        out.append(a + t * (b - a))
    return np.concatenate(out)


def score(truth, est):
    """Completeness, correctness (within TOL px) and the median distance (px)."""
    tr = truth[np.all((truth > BORDER) & (truth < N - 1 - BORDER), axis=1)]
    tr = tr[::2]
    est = _densify(est)
    if len(est) == 0 or len(tr) == 0:
        return 0.0, 0.0, float("nan")
    d_te = cKDTree(est).query(tr)[0]
    d_et = cKDTree(truth).query(est)[0]
    return float(np.mean(d_te <= TOL)), float(np.mean(d_et <= TOL)), float(np.median(d_et))


def _ends(truth):
    tr = truth[np.all((truth > BORDER) & (truth < N - 1 - BORDER), axis=1)]
    # the longest inside run's ends
    return tuple(round(v) for v in tr[0]), tuple(round(v) for v in tr[-1])


#: what the tracer traces (``--channel``): the band combination or the seed's colour
CHANNEL = "auto"
#: the coast's feature kind (``--coast-feature``; None: measured at the seed)
COAST_FEATURE = None


def run_tracer(img, seed_rc, feature=None):
    import xarray as xr

    from horizon import trace_curve

    da = xr.DataArray(img, dims=("band", "y", "x"),
                      coords={"band": np.arange(1, img.shape[0] + 1),
                              "y": np.arange(img.shape[1], dtype=float),
                              "x": np.arange(img.shape[2], dtype=float)})
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        c = trace_curve(da, {"row": seed_rc[0], "col": seed_rc[1]}, channel=CHANNEL,
                        feature=feature)
    return np.column_stack([c.row, c.col]), c


def run_baseline(img, truth):
    from benchmarks.baselines.minimal_path import minimal_path

    a, b = _ends(truth)
    gray = img.mean(0)
    return minimal_path(gray, a, b, eps=0.01).astype(float)


def evaluate(name, scenes, feature=None):
    rows = []
    t_tr = t_bl = 0.0
    for img, truth, seed_rc, w in scenes:
        t0 = time.perf_counter()
        est, c = run_tracer(img, seed_rc, feature)
        t_tr += time.perf_counter() - t0
        t0 = time.perf_counter()
        bl = run_baseline(img, truth)
        t_bl += time.perf_counter() - t0
        rows.append((w, score(truth, est), score(truth, bl), c.feature.width,
                     "/".join(sorted(set(c.stop_reason.values())))))
    return rows, t_tr, t_bl


def _fmt_rows(title, rows, t_tr, t_bl):
    comp = np.array([r[1][0] for r in rows])
    corr = np.array([r[1][1] for r in rows])
    med = np.array([r[1][2] for r in rows])
    bcomp = np.array([r[2][0] for r in rows])
    bcorr = np.array([r[2][1] for r in rows])
    bmed = np.array([r[2][2] for r in rows])
    lines = [f"### {title}", "",
             ("| scene | width px | measured px | completeness | correctness | median px | "
             "stops | baseline compl. | baseline corr. | baseline median px |"),
             "|---|---|---|---|---|---|---|---|---|---|"]
    for k, (w, s, b, mw, st) in enumerate(rows):
        lines.append(f"| {k} | {w:.1f} | {mw:.1f} | {s[0]:.3f} | {s[1]:.3f} | {s[2]:.2f} | "
                     f"{st} | {b[0]:.3f} | {b[1]:.3f} | {b[2]:.2f} |")
    lines.append(f"| **mean** | | | **{comp.mean():.3f}** | **{corr.mean():.3f}** | "
                 f"**{np.nanmedian(med):.2f}** | | {bcomp.mean():.3f} | {bcorr.mean():.3f} | "
                 f"{np.nanmedian(bmed):.2f} |")
    lines.append("")
    lines.append(f"time: tracer {t_tr:.1f} s, baseline {t_bl:.1f} s "
                 f"(ratio {t_tr / max(t_bl, 1e-9):.2f})")
    lines.append("")
    summary = (comp.mean(), corr.mean(), float(np.nanmedian(med)), bcomp.mean(),
               bcorr.mean(), float(np.nanmedian(bmed)))
    return lines, summary


def lanes(n, base):
    """The paper_table2 lane images (bright), traced in free mode; truth = centre line."""
    from horizon import synthetic

    out = []
    for k in range(n):
        lane = synthetic.lane_image(240, 320, lighting="bright", rng=base + k)
        truth = np.column_stack([lane.along, lane.across]).astype(float)
        img = lane.image[None]
        out.append((img, truth, lane.seed, float(lane.line_width.mean())))
    return out


def lane_eval(scenes):
    rows = []
    for img, truth, seed_rc, w in scenes:
        est, _c = run_tracer(img, seed_rc)
        tr = _densify(truth)
        d_te = cKDTree(_densify(est)).query(tr)[0]
        d_et = cKDTree(tr).query(_densify(est))[0]
        rows.append((float(np.mean(d_te <= TOL)), float(np.mean(d_et <= TOL)),
                     float(np.median(d_et))))
    return np.array(rows)


def coast(path):
    """The Landsat coast from a seed on the east shore: length, stops, and the fraction
    of points with both land and sea (a colour rule) within 4 px."""
    from horizon import trace_curve
    from horizon.io import open_geotiff

    da = open_geotiff(path, band=[1, 2, 3])
    seed = {"row": 330.0, "col": 404.0}
    import xarray as xr  # noqa: F401

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        c = trace_curve(da, seed, channel=CHANNEL, feature=COAST_FEATURE)
    a = np.nan_to_num(da.values)
    # sea: blue above red by 10 % of the value range, or dark (deep water); land: else
    sea = (a[2] > a[0] + 8) & (a.sum(0) > 0)
    from scipy.ndimage import maximum_filter, minimum_filter

    both = (maximum_filter(sea.astype(np.uint8), 9) > 0) & \
        (minimum_filter(sea.astype(np.uint8), 9) == 0)
    r = np.clip(np.round(c.row).astype(int), 0, a.shape[1] - 1)
    k = np.clip(np.round(c.col).astype(int), 0, a.shape[2] - 1)
    on = float(np.mean(both[r, k]))
    return c, on


def coast_png(path, c, on, out):
    """The traced coast (red) and its seed over the Landsat scene, as a PNG."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from horizon.io import open_geotiff

    a = np.nan_to_num(open_geotiff(path, band=[1, 2, 3]).values)
    fig, ax = plt.subplots(figsize=(8, 8))
    ax.imshow(np.clip(np.moveaxis(a, 0, -1) / 255.0 * 1.5, 0, 1))
    ax.plot(c.col, c.row, "r-", lw=1.0)
    ax.plot([404], [330], "c+", ms=14)
    ax.set_title(f"{c.length:.0f} px, stops {c.stop_reason}, on boundary {on:.2f}", fontsize=9)
    fig.tight_layout()
    fig.savefig(out, dpi=80)
    plt.close(fig)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--seeds", type=int, default=0, help="first scene seed (default 0)")
    ap.add_argument("-n", type=int, default=8, help="scenes per kind and generator")
    ap.add_argument("--landsat", default=DEFAULT_LANDSAT)
    ap.add_argument("--channel", choices=("auto", "bands", "colour", "model"), default="auto",
                    help="what the tracer traces (trace_curve's channel)")
    ap.add_argument("--coast-feature", choices=("auto", "edge"), default="auto",
                    help="the coast's feature kind (auto: measured at the seed)")
    ap.add_argument("--kinds", default="road,river,edge,lanes,coast",
                    help="which parts to run (comma list of road, river, edge, lanes, coast)")
    ap.add_argument("--edge-reach", type=float, default=None,
                    help="override the edge mode's look-ahead reach (px; a tuning sweep on "
                    "the generated edge scenes, seeds 0-3 only)")
    ap.add_argument("--coast-png", default=None,
                    help="also draw the traced Landsat coast over the scene (a visual check)")
    ap.add_argument("--out", default=os.path.join(os.path.dirname(os.path.abspath(__file__)),
                                                  "results", "accuracy_rasters.md"))
    args = ap.parse_args(argv)
    global CHANNEL, COAST_FEATURE
    CHANNEL = args.channel
    COAST_FEATURE = None if args.coast_feature == "auto" else args.coast_feature
    n = 2 if args.quick else args.n
    parts = set(args.kinds.split(","))
    if args.edge_reach is not None:
        from horizon.freecurve import tracer

        tracer.BAND_EDGE_REACH = float(args.edge_reach)
    base = args.seeds
    have_landsat = os.path.exists(args.landsat)
    if not have_landsat:
        print(f"note: {args.landsat} is absent: the landsat generator and the coast are "
              "skipped")
    tex = LandsatTextures(args.landsat) if have_landsat else None
    report = ["# Free-direction raster tracing: roads and rivers from one seed", "",
              (f"command: `python benchmarks/accuracy_rasters.py -n {n} --seeds {base} "
               f"--channel {CHANNEL} --coast-feature {COAST_FEATURE or 'auto'} --kinds {args.kinds}"
               + (f" --edge-reach {args.edge_reach:g}" if args.edge_reach is not None else "")
               + "`"), "",
              (f"completeness / correctness within {TOL:g} px, median distance of traced "
              "points (px). Baseline: minimal path on the band mean given both true "
              "end points."), ""]
    summary = []
    drawn = {"road": drawn_road, "river": drawn_river, "edge": drawn_edge}
    for kind in [k for k in ("road", "river", "edge") if k in parts]:
        gens = [("drawn", drawn[kind])]
        if tex is not None and kind != "edge":
            gens.append(("landsat", (lambda s, k=kind: tex.scene(s, k))))
        for gname, gen in gens:
            scenes = [gen(base + i) for i in range(n)]
            # the boundary scenes test the edge mode (as --coast-feature edge on the coast)
            rows, t_tr, t_bl = evaluate(f"{gname} {kind}", scenes,
                                        "edge" if kind == "edge" else None)
            lines, summ = _fmt_rows(f"{kind}s, generator {gname}", rows, t_tr, t_bl)
            report += lines
            summary.append((kind, gname) + summ)
            print(f"{kind:6s} {gname:8s} completeness {summ[0]:.3f} correctness {summ[1]:.3f} "
                  f"median {summ[2]:.2f} px | baseline {summ[3]:.3f} {summ[4]:.3f} "
                  f"{summ[5]:.2f} px", flush=True)
    if "lanes" in parts:
        lane_rows = lane_eval(lanes(n, 1000 + base))
        report += ["### lanes (horizon.synthetic.lane_image, bright, free mode)", "",
                   (f"completeness {lane_rows[:, 0].mean():.3f}, correctness "
                    f"{lane_rows[:, 1].mean():.3f}, median {np.median(lane_rows[:, 2]):.2f} "
                    f"px ({len(lane_rows)} images, seeds {1000 + base}..)"), ""]
        print(f"lanes  completeness {lane_rows[:, 0].mean():.3f} correctness "
              f"{lane_rows[:, 1].mean():.3f} median {np.median(lane_rows[:, 2]):.2f} px")
    if have_landsat and "coast" in parts:
        c, on = coast(args.landsat)
        report += ["### Landsat coast (real, no reference line)", "",
                   (f"seed row 330, col 404: {len(c)} points, {c.length:.0f} px long, stops "
                   f"{c.stop_reason}, feature {c.feature.kind} {c.feature.width:.1f} px; "
                   f"{on:.3f} of the points lie within 4 px of the land/sea boundary of a "
                   "colour rule (blue > red + 8)."), ""]
        print(f"coast  {len(c)} points, {c.length:.0f} px, stops {c.stop_reason}, on boundary "
              f"{on:.3f}")
        if args.coast_png:
            coast_png(args.landsat, c, on, args.coast_png)
            print(f"wrote {args.coast_png}")
    report += ["## Summary", "", ("| kind | generator | completeness | correctness | median px "
               "| baseline compl. | baseline corr. | baseline median px |"),
               "|---|---|---|---|---|---|---|---|"]
    for row in summary:
        report.append(f"| {row[0]} | {row[1]} | " + " | ".join(f"{v:.3f}" for v in row[2:])
                      + " |")
    os.makedirs(os.path.dirname(args.out), exist_ok=True)
    with open(args.out, "w") as fh:
        fh.write("\n".join(report) + "\n")
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
