"""Accuracy of the free-direction raster tracer on roads and rivers from one seed.

Two independent scene generators, reported side by side:

- ``drawn``: vector-drawn RGB scenes (384 x 384): a road 10-40 px wide in any
  direction with dashed centre and solid edge markings, cars, building shadows across
  it, tree crowns over its edges and a crossing road (an intersection); or a
  meandering river 8-30 px wide whose width varies along it, with sandy banks and a
  tributary. Land is a two-colour smooth-noise vegetation texture.
- ``drawn`` city clutter (kinds ``street`` and ``meander``, the tuning source of the
  learnt model's gap, junction, centring and scale rules, seeds 0-3): a street 10-40 px
  wide with two or three crossing streets of similar width (junctions, some T),
  pavements, buildings with shadows cast across the street, paved yards and a parking
  lot touching the pavement (road-like), rows of parked cars and moving ones, tree
  crowns over its edges (sometimes one over all of it), a double yellow centre line and
  dashed lane lines on wide streets (a dashed centre line on narrow ones), zebra
  crossings; the seed on the centre, on the centre marking or 0.2-0.4 half-widths off;
  and a meandering river 8-40 px wide (tightest bend 1.5 widths, width varying along
  it) with point bars of sand on the inside of the bends, mid-channel bars, muddy
  banks, riparian crowns over the banks, a bridge across it, a sediment plume and
  glints; the seed on or off the centre.
- ``drawn`` kind ``avenue`` (tuning, seeds 0-3; the mechanisms the held-out city scenes
  showed): a tree-lined street 12-30 px wide with crowns over both kerbs and their
  shadows, a stretch under a closed canopy, a building row's shadow over one side of
  the carriageway, one or two crossing streets of similar width with zebra crossings,
  parked cars; the seed on the visible carriageway, on or off the centre.
- ``drawn`` kind ``junction`` (tuning, seeds 0-3; the ends where the held-out city
  traces turned off the seeded street): a street 12-28 px wide whose ends are drawn
  from a T-junction (the street ends at a crossing street), a roundabout (a ring with
  a planted island and one or two other arms), a crossroads whose far side lies under
  crowns and their shadow (the street goes on), an L corner (no junction) or the open
  street; one end is always a junction. Truth: the seeded street only, ending on the
  crossing street's centreline or on the ring (a trace that turns onto them is wrong).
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
# generator A, city clutter: streets with junctions, pavements, yards, parked cars,
# trees, building shadows and lane markings; meandering rivers with bars
# ----------------------------------------------------------------------------------
def _oriented_box(rr, cc, ctr, t, length, width):
    """Pixels of the box centred on ``ctr`` with its length along unit ``t``."""
    u = (rr - ctr[0]) * t[0] + (cc - ctr[1]) * t[1]
    v = -(rr - ctr[0]) * t[1] + (cc - ctr[1]) * t[0]
    return (np.abs(u) < length / 2) & (np.abs(v) < width / 2)


def _straightish(rng, c, ang, n=N, bend=(0, 20)):
    """A gently curving street through ``c`` at heading ``ang`` (radians)."""
    d = np.array([math.sin(ang), math.cos(ang)])
    nrm = np.array([-d[1], d[0]])
    s = np.arange(-1.2 * n, 1.2 * n, 0.25)
    a = rng.uniform(*bend)
    off = a * np.sin(2 * np.pi * s / rng.uniform(500, 900) + rng.uniform(0, 6.3))
    off -= np.interp(0.0, s, off)  # through c
    pts = c[None] + s[:, None] * d[None] + off[:, None] * nrm[None]
    inside = np.all((pts > -60) & (pts < n + 60), axis=1)
    seg = np.hypot(*np.diff(pts, axis=0).T)
    arc = np.concatenate([[0.0], np.cumsum(seg)])
    return pts[inside], arc[inside]


def _pave(img, streets, pw, concrete, asphalt, tex):
    """Paint the pavements (``pw`` px each side) of every ``(distance, width)`` street,
    then their asphalt, so crossings lie over the other streets' pavements."""
    for dd, ww in streets:
        pav = _cover(dd, ww / 2 + pw)[..., None]
        img = pav * concrete + (1 - pav) * img
    for dd, ww in streets:
        cov = _cover(dd, ww / 2)[..., None]
        img = cov * (asphalt * (1 + 0.05 * tex)) + (1 - cov) * img
    return img


def drawn_street(seed):
    """A city street (10-40 px) with 2-3 crossing streets of similar width (junctions),
    pavements on both sides, yards and a parking lot that look like the road, buildings
    whose shadows fall across it, parked and moving cars, tree crowns (one may cover it
    whole), lane and double centre lines on wide streets and zebra crossings; the seed
    on the centre, on the centre marking or off the centre. Truth: the street's
    centreline."""
    rng = np.random.default_rng(seed)
    w = rng.uniform(10, 40)
    ang = rng.uniform(0, 2 * np.pi)
    c0 = np.array([N / 2, N / 2]) + rng.uniform(-N / 10, N / 10, 2)
    pts, arc = _straightish(rng, c0, ang)
    d, idx = _distance(pts)
    tang = np.gradient(pts, axis=0)
    tang /= np.linalg.norm(tang, axis=1, keepdims=True)
    s = arc[idx]
    rr, cc = np.mgrid[0:N, 0:N]
    tex = _smooth_noise(rng, 3)[..., None]
    lawn = _vegetation(rng)
    concrete = np.array([0.56, 0.55, 0.52]) * rng.uniform(0.85, 1.1)
    asphalt = np.array([0.34, 0.34, 0.36]) * rng.uniform(0.85, 1.15)
    img = lawn.copy()
    # crossing streets through points on the main one, 2.5 widths apart at least
    inner = np.where(np.all((pts > 40) & (pts < N - 40), axis=1))[0]
    cross = []
    for _ in range(rng.integers(2, 4)):
        k = int(rng.choice(inner))
        if any(abs(arc[k] - arc[j]) < 2.5 * w + 40 for j, _w in cross):
            continue
        cross.append((k, rng.uniform(0.6, 1.1) * w))
    streets = []
    for k, w2 in cross:
        a2 = math.atan2(tang[k][1], tang[k][0]) + math.pi / 2 + rng.uniform(-0.5, 0.5)
        p2, _ = _straightish(rng, pts[k], math.pi / 2 - a2 + math.pi, bend=(0, 8))
        p2 = p2 if rng.uniform() < 0.7 else p2[len(p2) // 2:]  # a T junction
        d2, _ = _distance(p2)
        streets.append((d2, w2))
    pw = rng.uniform(2.0, 6.0)
    # blocks: buildings set back from the street, and yards (lawn, paving, a parking lot)
    rough = d - w / 2 - pw
    for d2, w2 in streets:
        rough = np.minimum(rough, d2 - w2 / 2 - pw)
    sun = rng.uniform(0, 2 * np.pi)
    sv = np.array([math.sin(sun), math.cos(sun)])
    bld = np.zeros((N, N), bool)
    shadow = np.zeros((N, N), bool)
    for _ in range(rng.integers(6, 12)):
        k = int(rng.integers(0, len(pts)))
        t = tang[k]
        nrm = np.array([-t[1], t[0]])
        side = rng.choice([-1, 1])
        depth = rng.uniform(15, 45)
        setback = rng.uniform(3, 14)
        ctr = pts[k] + side * (w / 2 + pw + setback + depth / 2) * nrm
        L = rng.uniform(20, 60)
        m = _oriented_box(rr, cc, ctr, t, L, depth) & (rough > 2)
        h = rng.uniform(8, 30)  # shadow length (px)
        ms = _oriented_box(rr, cc, ctr + h * sv, t, L, depth)
        bld |= m
        shadow |= ms
    shadow &= ~bld
    roof = rng.uniform(0.3, 0.7, 3)
    img[bld] = roof * (1 + 0.05 * tex[bld])
    # paved yards, driveways and one parking lot touching the pavement (road-like)
    for _ in range(rng.integers(1, 3)):
        k = int(rng.integers(0, len(pts)))
        t = tang[k]
        nrm = np.array([-t[1], t[0]])
        side = rng.choice([-1, 1])
        depth = rng.uniform(0.8, 2.0) * w
        ctr = pts[k] + side * (w / 2 + pw + depth / 2) * nrm
        m = _oriented_box(rr, cc, ctr, t, rng.uniform(1.5, 4.0) * w, depth) & (rough > -0.5)
        img[m] = (asphalt * rng.uniform(0.95, 1.15)) * (1 + 0.05 * tex[m])
        # parking bays: white lines across the lot
        u = (rr - ctr[0]) * t[0] + (cc - ctr[1]) * t[1]
        bay = m & (np.mod(u, 11.0) < 1.0)
        img[bay] = 0.85
    # pavements, then the streets (the crossings over the main one's pavement)
    img = _pave(img, streets + [(d, w)], pw, concrete, asphalt, tex)
    # markings on the main street: a dashed centre line, or on wide streets a double
    # yellow centre line and dashed lane lines; none inside the junctions
    in_junction = np.zeros((N, N), bool)
    for d2, w2 in streets:
        in_junction |= d2 < w2 / 2 + pw
    if w > 22:
        yellow = np.array([0.85, 0.75, 0.2])
        dbl = (_cover(np.abs(d - 1.5), 0.6))[..., None] * (~in_junction)[..., None]
        img = dbl * yellow + (1 - dbl) * img
        lanes = _cover(np.abs(d - w / 4), 0.6) * (np.mod(s, 20.0) < 9.0) * ~in_junction
        img = lanes[..., None] * 0.9 + (1 - lanes[..., None]) * img
    else:
        cl = _cover(d, 0.7) * (np.mod(s, 24.0) < 12.0) * ~in_junction
        img = cl[..., None] * 0.9 + (1 - cl[..., None]) * img
    # zebra crossings before the junctions
    for k, w2 in cross:
        t = tang[k]
        for sgn in (-1, 1):
            ctr = pts[k] + sgn * (w2 / 2 + pw + 4) * t
            m = _oriented_box(rr, cc, ctr, t, 6, w) & (d < w / 2)
            v = -(rr - ctr[0]) * t[1] + (cc - ctr[1]) * t[0]
            img[m & (np.mod(v, 4.0) < 2.0)] = 0.9
    # building shadows (over street, pavement and yards)
    img[shadow] *= 0.5
    # cars: parked rows along the kerbs and moving ones in the lanes
    car_cols = [np.array([0.8, 0.1, 0.1]), np.array([0.92, 0.92, 0.92]),
                np.array([0.1, 0.15, 0.5]), np.array([0.05, 0.05, 0.05]),
                np.array([0.6, 0.6, 0.62])]
    avoid = []
    Lc, Wc = 9.0 + 0.1 * w, 4.0 + 0.05 * w
    for _ in range(rng.integers(1, 4)):
        k = int(rng.integers(0, len(pts)))
        side = rng.choice([-1, 1])
        for j in range(rng.integers(2, 6)):
            kk = min(len(pts) - 1, k + int(j * (Lc + 2) / 0.25))
            t, nrm = tang[kk], np.array([-tang[kk][1], tang[kk][0]])
            ctr = pts[kk] + side * (w / 2 - Wc / 2 - 0.5) * nrm
            m = _oriented_box(rr, cc, ctr, t, Lc, Wc) & ~in_junction
            img[m] = car_cols[rng.integers(len(car_cols))]
            avoid.append(ctr)
    for _ in range(rng.integers(2, 6)):
        k = int(rng.integers(0, len(pts)))
        t, nrm = tang[k], np.array([-tang[k][1], tang[k][0]])
        ctr = pts[k] + rng.choice([-1, 1]) * w / 4 * nrm
        m = _oriented_box(rr, cc, ctr, t, Lc, Wc)
        img[m] = car_cols[rng.integers(len(car_cols))]
        avoid.append(ctr)
    # tree crowns along the pavements, over the street's edges; sometimes one over all
    for j in range(rng.integers(3, 8)):
        k = int(rng.integers(0, len(pts)))
        t, nrm = tang[k], np.array([-tang[k][1], tang[k][0]])
        if j == 0 and rng.uniform() < 0.5:
            r_, off = rng.uniform(0.55, 0.75) * w + 2, 0.0
        else:
            r_ = rng.uniform(4, 0.5 * w + 6)
            off = rng.choice([-1, 1]) * (w / 2 + pw * rng.uniform(0, 1))
        ctr = pts[k] + off * nrm
        shape = 1 + 0.15 * _smooth_noise(rng, 2)
        m = np.hypot(rr - ctr[0], cc - ctr[1]) < r_ * shape
        crown = np.array([0.12, 0.26, 0.09]) * (1 + 0.25 * _smooth_noise(rng, 1.2))[..., None]
        img[m] = crown[m]
        avoid.append(ctr)
    img = img + 0.03 * rng.standard_normal(img.shape)
    img = np.moveaxis(np.clip(img, 0, 1), -1, 0)
    for k, _w2 in cross:
        avoid.append(pts[k])
    seed = _seed_on(pts, np.array(avoid), w, rng)
    how = rng.choice(["centre", "marking", "offset"])
    if how != "centre":
        k = int(np.argmin(np.hypot(pts[:, 0] - seed[0], pts[:, 1] - seed[1])))
        nrm = np.array([-tang[k][1], tang[k][0]])
        v = (1.5 if w > 22 else 0.0) if how == "marking" else \
            rng.choice([-1, 1]) * rng.uniform(0.2, 0.4) * w / 2
        seed = (float(pts[k][0] + v * nrm[0]), float(pts[k][1] + v * nrm[1]))
    return img, pts, seed, w


def drawn_avenue(seed):
    """A tree-lined street (12-30 px) as the city scenes showed it failing: crowns
    overhanging both kerbs every 10-20 px (their shadows offset by the sun), a row of
    buildings whose shadow covers one side of the carriageway over long stretches, a
    stretch where the canopy closes over the whole street, one or two crossing streets
    of similar width with zebra crossings, parked cars; the seed on the centre, off it
    or in the side shadow. Truth: the street's centreline."""
    rng = np.random.default_rng(seed)
    w = rng.uniform(12, 30)
    ang = rng.uniform(0, 2 * np.pi)
    c0 = np.array([N / 2, N / 2]) + rng.uniform(-N / 10, N / 10, 2)
    pts, arc = _straightish(rng, c0, ang, bend=(0, 12))
    d, idx = _distance(pts)
    tang = np.gradient(pts, axis=0)
    tang /= np.linalg.norm(tang, axis=1, keepdims=True)
    s = arc[idx]
    rr, cc = np.mgrid[0:N, 0:N]
    nr, nc = -tang[idx, 1], tang[idx, 0]
    v = (rr - pts[idx, 0]) * nr + (cc - pts[idx, 1]) * nc      # signed offset
    tex = _smooth_noise(rng, 3)[..., None]
    img = _vegetation(rng)
    concrete = np.array([0.56, 0.55, 0.52]) * rng.uniform(0.85, 1.1)
    asphalt = np.array([0.34, 0.34, 0.36]) * rng.uniform(0.85, 1.15)
    pw = rng.uniform(2.0, 5.0)
    inner = np.where(np.all((pts > 40) & (pts < N - 40), axis=1))[0]
    streets, cross = [], []
    for _ in range(rng.integers(1, 3)):
        k = int(rng.choice(inner))
        if any(abs(arc[k] - arc[j]) < 3 * w + 60 for j in cross):
            continue
        a2 = math.atan2(tang[k][1], tang[k][0]) + math.pi / 2 + rng.uniform(-0.4, 0.4)
        p2, _ = _straightish(rng, pts[k], math.pi / 2 - a2 + math.pi, bend=(0, 6))
        d2, _ = _distance(p2)
        streets.append((d2, rng.uniform(0.7, 1.1) * w))
        cross.append(k)
    in_junction = np.zeros((N, N), bool)
    for d2, w2 in streets:
        in_junction |= d2 < w2 / 2 + pw
    img = _pave(img, streets + [(d, w)], pw, concrete, asphalt, tex)
    cl = _cover(d, 0.7) * (np.mod(s, 24.0) < 12.0) * ~in_junction
    img = cl[..., None] * 0.9 + (1 - cl[..., None]) * img
    for k in cross:
        t = tang[k]
        for sgn in (-1, 1):
            ctr = pts[k] + sgn * (w / 2 + pw + 4) * t
            m = _oriented_box(rr, cc, ctr, t, 6, w) & (d < w / 2)
            vv = -(rr - ctr[0]) * t[1] + (cc - ctr[1]) * t[0]
            img[m & (np.mod(vv, 4.0) < 2.0)] = 0.9
    # parked cars along one kerb
    car_cols = [np.array([0.8, 0.1, 0.1]), np.array([0.92, 0.92, 0.92]),
                np.array([0.1, 0.15, 0.5]), np.array([0.05, 0.05, 0.05])]
    Lc, Wc = 9.0 + 0.1 * w, 4.0 + 0.05 * w
    avoid = []
    for _ in range(rng.integers(4, 10)):
        k = int(rng.integers(0, len(pts)))
        t, nrm = tang[k], np.array([-tang[k][1], tang[k][0]])
        ctr = pts[k] + rng.choice([-1, 1]) * (w / 2 - Wc / 2 - 0.5) * nrm
        img[_oriented_box(rr, cc, ctr, t, Lc, Wc) & ~in_junction] = \
            car_cols[rng.integers(len(car_cols))]
        avoid.append(ctr)
    # a building row's shadow over one side of the carriageway, in long stretches
    side = rng.choice([-1, 1])
    cover_share = rng.uniform(0.3, 0.6)
    runs = np.mod(s + rng.uniform(0, 200), rng.uniform(120, 220)) < rng.uniform(60, 110)
    shadow = runs & (side * v > w / 2 - cover_share * w) & (side * v < w / 2 + pw + 30)
    # street trees over both kerbs, their shadows offset by the sun
    sun = rng.uniform(0, 2 * np.pi)
    sv = np.array([math.sin(sun), math.cos(sun)])
    crowns = np.zeros((N, N), bool)
    crown_sh = np.zeros((N, N), bool)
    spacing = rng.uniform(10, 20)
    k_close = int(rng.integers(len(pts) // 4, 3 * len(pts) // 4))
    for sgn in (-1, 1):
        a0 = rng.uniform(0, spacing)
        for a_ in np.arange(arc[0] + a0, arc[-1], spacing * rng.uniform(0.8, 1.2)):
            k = int(np.searchsorted(arc, a_))
            if k >= len(pts):
                break
            closed = abs(arc[k] - arc[k_close]) < rng.uniform(20, 35)
            if not closed and rng.uniform() < 0.35:
                continue  # a gap in the row
            r_ = rng.uniform(0.2, 0.4) * w + 2 if not closed else 0.6 * w + 3
            nrm = np.array([-tang[k][1], tang[k][0]])
            ctr = pts[k] + sgn * (w / 2 + pw + rng.uniform(-0.5, 1.0) * r_ * 0.5) * nrm
            shape = 1 + 0.15 * _smooth_noise(rng, 2)
            crowns |= np.hypot(rr - ctr[0], cc - ctr[1]) < r_ * shape
            sc = ctr + rng.uniform(4, 10) * sv
            crown_sh |= np.hypot(rr - sc[0], cc - sc[1]) < r_
            avoid.append(ctr)
    img[(shadow | crown_sh) & ~crowns] *= 0.5
    crown = np.array([0.12, 0.26, 0.09]) * (1 + 0.25 * _smooth_noise(rng, 1.2))[..., None]
    img[crowns] = crown[crowns]
    img = img + 0.03 * rng.standard_normal(img.shape)
    img = np.moveaxis(np.clip(img, 0, 1), -1, 0)
    for k in cross:
        avoid.append(pts[k])
    # seeds on the visible carriageway only (as a user clicks)
    ri = np.clip(np.round(pts).astype(int), 0, N - 1)
    ok = np.all((pts >= 0) & (pts <= N - 1), axis=1) & ~crowns[ri[:, 0], ri[:, 1]]
    pts_ok = np.where(ok[:, None], pts, -1e6)
    seed = _seed_on(pts_ok, np.array(avoid), min(w, 12.0), rng)
    if rng.uniform() < 0.5:
        k = int(np.argmin(np.hypot(pts[:, 0] - seed[0], pts[:, 1] - seed[1])))
        nrm = np.array([-tang[k][1], tang[k][0]])
        o = rng.choice([-1, 1]) * rng.uniform(0.2, 0.4) * w / 2
        seed = (float(pts[k][0] + o * nrm[0]), float(pts[k][1] + o * nrm[1]))
    return img, pts, seed, w


def _half_street(rng, c0, ang, end, w, n=N):
    """One half of a street from ``c0`` at heading ``ang`` (radians; unit (sin, cos) in
    (row, col)) that ends as ``end`` says: "T" / "ring" stop after 70-140 px (at the
    crossing street's centreline / on the ring), "cross" and "open" run to beyond the
    image, "bend" turns an L corner (60-100 deg, radius 1-2 widths) after 60-120 px and
    runs on. Returns the (M, 2) points every 0.25 px from ``c0`` and the length (px) to
    the junction / corner (None for "open")."""
    d = np.array([math.sin(ang), math.cos(ang)])
    L = rng.uniform(70, 140) if end in ("T", "ring", "cross") else rng.uniform(60, 120)
    if end in ("T", "ring"):
        s = np.arange(0, L, 0.25)
        return c0[None] + s[:, None] * d[None], L
    if end == "bend":
        turn = rng.choice([-1, 1]) * math.radians(rng.uniform(60, 100))
        rad = rng.uniform(1.0, 2.0) * w
        s = np.arange(0, L, 0.25)
        a = c0[None] + s[:, None] * d[None]
        nrm = np.array([-d[1], d[0]]) * np.sign(turn)
        ctr = a[-1] + rad * nrm
        phi = np.arange(0, abs(turn), 0.25 / rad)
        # the arc: from the end of the straight, round the corner's centre
        arc = ctr[None] - rad * (np.cos(phi)[:, None] * nrm[None] - np.sin(phi)[:, None] * d[None])
        # the heading after the corner (d turned towards nrm)
        d2 = math.cos(abs(turn)) * d + math.sin(abs(turn)) * nrm
        s2 = np.arange(0.25, 1.5 * n, 0.25)
        b = arc[-1][None] + s2[:, None] * d2[None]
        return np.vstack([a, arc, b]), L
    s = np.arange(0, 1.5 * n, 0.25)
    return c0[None] + s[:, None] * d[None], (L if end == "cross" else None)


def drawn_junction(seed):
    """A street (12-28 px) whose two ends meet the situations where the held-out city
    traces left the road: a T-junction where the street ends at a crossing street, a
    roundabout (a ring with a planted island and one or two other arms) where it ends,
    a crossroads whose far side lies under tree crowns and their shadow (the street goes
    on), an L corner (no junction: the street turns) or the open street to the edge.
    One end is always a junction (T, roundabout or crossroads). Pavements, lawns with
    trees, parked cars, a dashed centre line, zebra crossings at the junctions; the seed
    on the visible carriageway, on or off the centre. Truth: the seeded street's
    centreline, ending at the crossing street's centreline or on the ring."""
    rng = np.random.default_rng(seed)
    w = rng.uniform(12, 28)
    ang = rng.uniform(0, 2 * np.pi)
    c0 = np.array([N / 2, N / 2]) + rng.uniform(-N / 12, N / 12, 2)
    ends = [str(rng.choice(["T", "ring", "cross"])),
            str(rng.choice(["T", "ring", "cross", "bend", "open"]))]
    halves, juncs = [], []
    for k, end in enumerate(ends):
        a = ang + k * math.pi
        pts_h, L = _half_street(rng, c0, a, end, w)
        halves.append(pts_h)
        juncs.append((end, a, L))
    pts = np.vstack([halves[0][::-1], halves[1][1:]])
    pts = pts[np.all((pts > -60) & (pts < N + 60), axis=1)]
    d, idx = _distance(pts)
    rr, cc = np.mgrid[0:N, 0:N]
    tex = _smooth_noise(rng, 3)[..., None]
    img = _vegetation(rng)
    concrete = np.array([0.56, 0.55, 0.52]) * rng.uniform(0.85, 1.1)
    asphalt = np.array([0.34, 0.34, 0.36]) * rng.uniform(0.85, 1.15)
    pw = rng.uniform(2.0, 5.0)
    streets = [(d, w)]
    islands, canopy, zebras, wide = [], [], [], []
    for end, a, L in juncs:
        if L is None or end == "bend":
            continue
        dv = np.array([math.sin(a), math.cos(a)])
        jc = c0 + L * dv
        if end in ("T", "cross"):
            a2 = a + math.pi / 2 + rng.uniform(-0.7, 0.7)
            p2, _ = _straightish(rng, jc, a2, bend=(0, 6))
            w2 = rng.uniform(0.8, 1.2) * w
            if end == "cross" and rng.uniform() < 0.5:
                # a wide road of another surface (darker, with light shoulders) crossed
                # at a slant: the seed's model does not know it
                w2 = rng.uniform(1.5, 2.5) * w
                wide.append((_distance(p2)[0], w2))
            else:
                streets.append((_distance(p2)[0], w2))
            zebras.append((jc - (w2 / 2 + pw + 4) * dv, dv))
            if end == "cross":
                # the far side under crowns (closed over the street) and their shadow
                for j in range(rng.integers(1, 3)):
                    ctr = jc + (w2 / 2 + pw + rng.uniform(0.3, 1.2) * w + j * w) * dv + \
                        rng.uniform(-0.3, 0.3) * w * np.array([-dv[1], dv[0]])
                    canopy.append((ctr, rng.uniform(0.5, 0.75) * w + 2))
        else:
            R = rng.uniform(30, 45)
            rw = rng.uniform(0.8, 1.1) * w
            ctr = jc + R * dv
            ring = np.hypot(rr - ctr[0], cc - ctr[1])
            streets.append((np.abs(ring - R), rw))
            islands.append((ctr, R - rw / 2 - 1))
            base = math.atan2(-dv[1], -dv[0])   # back along the arm, as (sin, cos) angle
            for da in rng.choice([2 * np.pi / 3, np.pi, 4 * np.pi / 3], rng.integers(1, 3),
                                 replace=False):
                b = base + da + rng.uniform(-0.2, 0.2)
                db = np.array([math.sin(b), math.cos(b)])
                s = np.arange(0, 1.5 * N, 0.25)
                arm = ctr[None] + (R + s)[:, None] * db[None]
                streets.append((_distance(arm)[0], rng.uniform(0.8, 1.1) * w))
    img = _pave(img, streets, pw, concrete, asphalt, tex)
    for dd, ww in wide:
        sh = _cover(dd, ww / 2 + 4.0)[..., None]
        img = sh * (concrete * 1.1) + (1 - sh) * img
        cov = _cover(dd, ww / 2)[..., None]
        img = cov * (asphalt * 0.45 * (1 + 0.05 * tex)) + (1 - cov) * img
        streets.append((dd, ww))
    in_junction = np.zeros((N, N), bool)
    for dd, ww in streets[1:]:
        in_junction |= dd < ww / 2 + pw
    s_arc = idx * 0.25
    cl = _cover(d, 0.7) * (np.mod(s_arc, 24.0) < 12.0) * ~in_junction
    img = cl[..., None] * 0.9 + (1 - cl[..., None]) * img
    for ctr, dv in zebras:
        m = _oriented_box(rr, cc, ctr, dv, 6, w) & (d < w / 2)
        vv = -(rr - ctr[0]) * dv[1] + (cc - ctr[1]) * dv[0]
        img[m & (np.mod(vv, 4.0) < 2.0)] = 0.9
    # the islands: lawn and a few crowns
    crown_col = np.array([0.12, 0.26, 0.09])
    crowns = np.zeros((N, N), bool)
    shade = np.zeros((N, N), bool)
    sun = rng.uniform(0, 2 * np.pi)
    sv = np.array([math.sin(sun), math.cos(sun)])
    for ctr, r_ in islands:
        isl = np.hypot(rr - ctr[0], cc - ctr[1]) < r_
        img[isl] = (np.array([0.22, 0.36, 0.15]) * (1 + 0.1 * tex[isl]))
        for _ in range(rng.integers(1, 4)):
            tc = ctr + rng.uniform(-0.4, 0.4, 2) * r_
            canopy.append((tc, rng.uniform(0.3, 0.5) * r_))
    # street trees over the kerbs (both sides, with gaps), then the canopies
    tang = np.gradient(pts, axis=0)
    tang /= np.linalg.norm(tang, axis=1, keepdims=True)
    for sgn in (-1, 1):
        for k in range(int(rng.integers(0, 400)), len(pts), int(rng.uniform(15, 30) / 0.25)):
            if rng.uniform() < 0.5:
                continue
            nrm = np.array([-tang[k][1], tang[k][0]])
            canopy.append((pts[k] + sgn * (w / 2 + pw + rng.uniform(0, 4)) * nrm,
                           rng.uniform(0.2, 0.35) * w + 2))
    for ctr, r_ in canopy:
        shape = 1 + 0.15 * _smooth_noise(rng, 2)
        crowns |= np.hypot(rr - ctr[0], cc - ctr[1]) < r_ * shape
        sc = ctr + rng.uniform(4, 10) * sv
        shade |= np.hypot(rr - sc[0], cc - sc[1]) < r_
    img[shade & ~crowns] *= 0.5
    crown = crown_col * (1 + 0.25 * _smooth_noise(rng, 1.2))[..., None]
    img[crowns] = crown[crowns]
    # parked cars along the kerbs of the seeded street
    car_cols = [np.array([0.8, 0.1, 0.1]), np.array([0.92, 0.92, 0.92]),
                np.array([0.1, 0.15, 0.5]), np.array([0.05, 0.05, 0.05])]
    Lc, Wc = 9.0 + 0.1 * w, 4.0 + 0.05 * w
    avoid = [ctr for ctr, _r in canopy]
    for _ in range(rng.integers(2, 6)):
        k = int(rng.integers(0, len(pts)))
        t, nrm = tang[k], np.array([-tang[k][1], tang[k][0]])
        ctr = pts[k] + rng.choice([-1, 1]) * (w / 2 - Wc / 2 - 0.5) * nrm
        img[_oriented_box(rr, cc, ctr, t, Lc, Wc) & ~in_junction & ~crowns] = \
            car_cols[rng.integers(len(car_cols))]
        avoid.append(ctr)
    img = img + 0.03 * rng.standard_normal(img.shape)
    img = np.moveaxis(np.clip(img, 0, 1), -1, 0)
    # the seed between the junctions, on the visible carriageway
    for end, a, L in juncs:
        if L is not None:
            avoid.append(c0 + L * np.array([math.sin(a), math.cos(a)]))
    ri = np.clip(np.round(pts).astype(int), 0, N - 1)
    ok = np.all((pts >= 0) & (pts <= N - 1), axis=1) & ~crowns[ri[:, 0], ri[:, 1]] & \
        ~in_junction[ri[:, 0], ri[:, 1]]
    seed = _seed_on(np.where(ok[:, None], pts, -1e6), np.array(avoid), min(w, 12.0), rng)
    if rng.uniform() < 0.5:
        k = int(np.argmin(np.hypot(pts[:, 0] - seed[0], pts[:, 1] - seed[1])))
        nrm = np.array([-tang[k][1], tang[k][0]])
        o = rng.choice([-1, 1]) * rng.uniform(0.2, 0.4) * w / 2
        seed = (float(pts[k][0] + o * nrm[0]), float(pts[k][1] + o * nrm[1]))
    return img, pts, seed, w


def _meander_line(rng, w, n=N):
    """A meandering centreline whose tightest bend radius is at least 1.5 widths."""
    ang = rng.uniform(0, 2 * np.pi)
    d = np.array([math.sin(ang), math.cos(ang)])
    nrm = np.array([-d[1], d[0]])
    c = np.array([n / 2, n / 2]) + rng.uniform(-n / 10, n / 10, 2)
    s = np.arange(-1.4 * n, 1.4 * n, 0.25)
    lam = rng.uniform(140, 260)
    amp = min(rng.uniform(0.12, 0.3) * lam, lam ** 2 / (4 * np.pi ** 2 * 1.5 * w))
    ph = rng.uniform(0, 6.3)
    off = amp * np.sin(2 * np.pi * s / lam + ph) + 0.3 * amp * np.sin(
        2 * np.pi * s / (0.5 * lam) + rng.uniform(0, 6.3))
    pts = c[None] + s[:, None] * d[None] + off[:, None] * nrm[None]
    # resample by arc length (the meanders stretch it)
    seg = np.hypot(*np.diff(pts, axis=0).T)
    arc = np.concatenate([[0.0], np.cumsum(seg)])
    a2 = np.arange(0, arc[-1], 0.25)
    pts = np.column_stack([np.interp(a2, arc, pts[:, 0]), np.interp(a2, arc, pts[:, 1])])
    inside = np.all((pts > -60) & (pts < n + 60), axis=1)
    return pts[inside], a2[inside]


def drawn_meander(seed):
    """A meandering river (8-40 px, width varying along it) with tight bends, point bars
    of sand on the inside of the bends and small mid-channel bars, muddy banks, riparian
    tree crowns over the banks, a bridge across it, a sediment plume and glints; the
    seed on the centre or off it. Truth: the channel's centreline."""
    rng = np.random.default_rng(seed)
    w0 = rng.uniform(8, 40)
    pts, arc = _meander_line(rng, 1.4 * w0)
    d, idx = _distance(pts)
    s = arc[idx]
    width = w0 * (1 + 0.3 * np.sin(2 * np.pi * s / rng.uniform(200, 500) + rng.uniform(0, 6.3)))
    tang = np.gradient(pts, axis=0)
    tang /= np.linalg.norm(tang, axis=1, keepdims=True)
    # signed curvature along the line and the side of each pixel
    kap = np.gradient(np.arctan2(tang[:, 1], tang[:, 0]))
    kap = np.angle(np.exp(1j * kap)) / 0.25
    kap = gaussian_filter(kap, 20)
    rr, cc = np.mgrid[0:N, 0:N]
    nr, nc = -tang[idx, 1], tang[idx, 0]
    v = (rr - pts[idx, 0]) * nr + (cc - pts[idx, 1]) * nc
    # the normal side towards the bend's centre (heading turning towards +N: kap > 0)
    inside = np.sign(v) == np.sign(kap[idx])
    kmax = np.abs(kap).max() + 1e-9
    barw = np.minimum(0.2 * width, 5.0) * np.clip(np.abs(kap[idx]) / kmax, 0, 1) ** 1.5
    img = _vegetation(rng)
    water = np.array([0.10, 0.19, 0.28]) * rng.uniform(0.8, 1.2) * \
        (1 + 0.15 * _smooth_noise(rng, 6)[..., None])
    plume = np.clip(_smooth_noise(rng, 25), 0, None)[..., None]
    water = water + 0.08 * plume * np.array([0.5, 0.4, 0.2])
    sand = np.array([0.58, 0.52, 0.40]) * (1 + 0.06 * _smooth_noise(rng, 2)[..., None])
    mud = np.array([0.35, 0.30, 0.22])
    bank = _cover(d, width / 2 + rng.uniform(1.5, 4.0))[..., None]
    img = bank * mud + (1 - bank) * img
    cov = _cover(d, width / 2)[..., None]
    img = cov * water + (1 - cov) * img
    bar = (d < width / 2) & inside & (np.abs(v) > width / 2 - barw)
    img[bar] = sand[bar]
    # small mid-channel bars (islands of sand)
    for _ in range(rng.integers(0, 3)):
        k = int(rng.integers(0, len(pts)))
        t = tang[k]
        m = _oriented_box(rr, cc, pts[k], t, rng.uniform(1.0, 2.5) * w0, 0.15 * w0 + 1)
        img[m] = sand[m]
    # glints on the water
    gl = (rng.uniform(size=(N, N)) < 0.002) & (d < width / 2)
    img[gl] = 0.9
    avoid = []
    # riparian trees over the banks
    for _ in range(rng.integers(4, 10)):
        k = int(rng.integers(0, len(pts)))
        nrm = np.array([-tang[k][1], tang[k][0]])
        r_ = rng.uniform(4, 0.4 * w0 + 6)
        ctr = pts[k] + rng.choice([-1, 1]) * (w0 / 2 + r_ * rng.uniform(-0.2, 0.8)) * nrm
        m = np.hypot(rr - ctr[0], cc - ctr[1]) < r_
        crown = np.array([0.12, 0.26, 0.09]) * (1 + 0.25 * _smooth_noise(rng, 1.2))[..., None]
        img[m] = crown[m]
        avoid.append(ctr)
    # a bridge across the river
    if rng.uniform() < 0.7:
        k = int(rng.integers(len(pts) // 4, 3 * len(pts) // 4))
        t = tang[k]
        bw = rng.uniform(6, 14)
        m = _oriented_box(rr, cc, pts[k], np.array([-t[1], t[0]]), 4 * w0 + 80, bw)
        img[m] = np.array([0.45, 0.44, 0.42])
        avoid.append(pts[k])
    img = img + 0.03 * rng.standard_normal(img.shape)
    img = np.moveaxis(np.clip(img, 0, 1), -1, 0)
    sd = _seed_on(pts, np.array(avoid) if avoid else None, w0, rng)
    if rng.uniform() < 0.5:
        k = int(np.argmin(np.hypot(pts[:, 0] - sd[0], pts[:, 1] - sd[1])))
        nrm = np.array([-tang[k][1], tang[k][0]])
        o = rng.choice([-1, 1]) * rng.uniform(0.1, 0.3) * w0 / 2
        sd = (float(pts[k][0] + o * nrm[0]), float(pts[k][1] + o * nrm[1]))
    return img, pts, sd, w0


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
    ap.add_argument("--kinds", default="road,river,street,avenue,junction,meander,edge,lanes,coast",
                    help="which parts to run (comma list of road, river, street, avenue, "
                    "junction, meander, edge, lanes, coast)")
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
    drawn = {"road": drawn_road, "river": drawn_river, "edge": drawn_edge,
             "street": drawn_street, "meander": drawn_meander, "avenue": drawn_avenue,
             "junction": drawn_junction}
    for kind in [k for k in ("road", "river", "street", "avenue", "junction", "meander", "edge")
                 if k in parts]:
        gens = [("drawn", drawn[kind])]
        if tex is not None and kind in ("road", "river"):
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
