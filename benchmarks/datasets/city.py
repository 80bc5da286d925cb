"""Very-high-resolution (0.3-0.5 m) RGB+NIR scenes of towns, roads and rivers, with the
true centrelines (and widths) as vectors: an accuracy source for raster curve tracing
written independently of the tracer and of ``benchmarks/accuracy_rasters.py``.

What a scene holds (as in pan-sharpened aerial / satellite orthophotos):

- ``grid``: a city street grid at any rotation (often exactly north-south), an avenue
  with lanes, sidewalks and kerbs, zebra crossings at the junctions, building blocks
  with gable and flat roofs whose cast shadows fall across the streets, street trees
  overhanging the carriageway, moving and parked cars with their shadows.
- ``suburb``: curved streets, a roundabout with a planted island, a T-junction and a
  cul-de-sac, detached houses in gardens, many trees.
- ``highway``: a four-lane highway on a large-radius curve through fields (Landsat
  texture), dashed lane lines, a double centre line, edge lines, shoulders and verges,
  an at-grade crossing road, cars and trucks, tree rows whose shadows cross the road,
  optionally a no-data corner (an orthophoto tile edge).
- ``rural``: a narrow paved road, two-rut dirt tracks and a stream of 3-8 px through
  fields and hedgerows (the narrow end of the 3-60 px range).
- ``river``: a meandering river (sine-generated curve) whose width varies along its
  course (15-60 px), sand and mud banks, riparian trees overhanging the water, sun glint
  and ripples, a road bridge with its shadow on the water.
- ``canal``: a canal of constant width with concrete banks, a towpath, moored boats and
  bridges.

Materials are reflectances; the rendering then applies illumination changes (sun
elevation, a smooth gain / haze field), shadows (tinted blue by skylight), the sensor
(MTF blur, Brovey pan-sharpening of a 4x coarser multispectral image, signal-dependent
noise) and JPEG-like 8x8 DCT quantisation with 2x chroma subsampling, and quantises to
uint8 (0 = no data).

Coordinates: truth lines are ``(row, col)`` float pixel positions (pixel centres at
integers), sampled every 0.5 px, with a half-width per sample (px). The GeoTIFF is north
up in a UTM CRS, pixel ``(r, c)`` centred at ``x = x0 + (c + 0.5) px``,
``y = y0 - (r + 0.5) px``.

Deterministic from ``(kind, seed)`` (and the texture array, if one is given). Nothing
here reads the tracer's internals; nothing in the ``horizon`` package uses it.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from scipy import fft as sfft
from scipy import ndimage as ndi
from scipy.spatial import cKDTree

__all__ = ["KINDS", "Line", "Scene", "landsat_texture", "make_scene"]

KINDS = ("grid", "suburb", "highway", "rural", "river", "canal")
PIXEL_SIZE = {"grid": 0.3, "suburb": 0.3, "highway": 0.5, "rural": 0.5, "river": 0.5,
              "canal": 0.3}
STEP = 0.5  # px between truth samples

# reflectances (R, G, B, NIR)
ASPHALT = np.array([0.11, 0.11, 0.12, 0.13])
ASPHALT_OLD = np.array([0.24, 0.24, 0.24, 0.26])
CONCRETE = np.array([0.46, 0.45, 0.42, 0.45])
PAINT_WHITE = np.array([0.78, 0.78, 0.75, 0.72])
PAINT_YELLOW = np.array([0.72, 0.60, 0.18, 0.65])
GRASS = np.array([0.13, 0.22, 0.08, 0.42])
SOIL = np.array([0.32, 0.26, 0.19, 0.33])
TREE = np.array([0.07, 0.14, 0.05, 0.48])
WATER = np.array([0.05, 0.09, 0.10, 0.02])
SAND = np.array([0.48, 0.42, 0.31, 0.44])
GRAVEL = np.array([0.36, 0.34, 0.31, 0.35])
ROOFS = np.array([[0.46, 0.20, 0.14, 0.40], [0.30, 0.30, 0.32, 0.31],
                  [0.16, 0.16, 0.17, 0.17], [0.62, 0.62, 0.60, 0.60],
                  [0.38, 0.30, 0.26, 0.36], [0.25, 0.33, 0.36, 0.30]])
CAR_COLOURS = np.array([[0.80, 0.80, 0.80, 0.75], [0.05, 0.05, 0.06, 0.06],
                        [0.45, 0.46, 0.48, 0.45], [0.60, 0.08, 0.07, 0.40],
                        [0.10, 0.18, 0.45, 0.30], [0.70, 0.70, 0.72, 0.66]])


# --------------------------------------------------------------------------- containers


@dataclass
class Line:
    """A true centreline.

    Attributes
    ----------
    name : str
    kind : str
        ``"street"``, ``"avenue"``, ``"highway"``, ``"road"``, ``"track"``,
        ``"ring"`` (a roundabout), ``"river"``, ``"canal"`` or ``"stream"``.
    rc : ndarray of float, shape (n, 2)
        ``(row, col)`` samples every :data:`STEP` px (may run outside the scene).
    hw : ndarray of float, shape (n,)
        Half-width (px) at each sample.
    closed : bool
    level : int
        0 on the ground; 1 a bridge (its crossings with level-0 lines are not junctions).
    """

    name: str
    kind: str
    rc: np.ndarray
    hw: np.ndarray
    closed: bool = False
    level: int = 0
    style: dict = field(default_factory=dict)

    @property
    def arc(self) -> np.ndarray:
        return np.arange(len(self.rc)) * STEP


@dataclass
class Scene:
    """A rendered scene and its truth.

    Attributes
    ----------
    kind : str
    seed : int
    pixel_size : float
        Metres per pixel.
    image : ndarray of uint8, shape (4, H, W)
        R, G, B, NIR; 0 only where there is no data.
    lines : list of Line
    junctions : list of (line_a, line_b, row, col)
        Ground-level crossings and T-junctions between lines.
    occluded : ndarray of bool, shape (H, W)
        Road / water pixels covered by a tree crown, a car or a boat (not clickable).
    shadow : ndarray of bool, shape (H, W)
        Cast shadows.
    valid : ndarray of bool, shape (H, W)
        False on the no-data area.
    crs : str
        ``"EPSG:326zz"``.
    origin : (float, float)
        Map ``(x, y)`` of the top-left corner of the top-left pixel.
    """

    kind: str
    seed: int
    pixel_size: float
    image: np.ndarray
    lines: list
    junctions: list
    occluded: np.ndarray
    shadow: np.ndarray
    valid: np.ndarray
    crs: str
    origin: tuple

    @property
    def shape(self):
        return self.image.shape[1:]

    def line(self, name: str) -> Line:
        return next(ln for ln in self.lines if ln.name == name)

    def to_map(self, row, col):
        """Map ``(x, y)`` of pixel positions ``(row, col)`` (pixel centres at integers)."""
        x0, y0 = self.origin
        px = self.pixel_size
        return (x0 + (np.asarray(col, float) + 0.5) * px,
                y0 - (np.asarray(row, float) + 0.5) * px)

    def to_pixel(self, x, y):
        """Inverse of :meth:`to_map`: ``(row, col)``."""
        x0, y0 = self.origin
        px = self.pixel_size
        return (y0 - np.asarray(y, float)) / px - 0.5, (np.asarray(x, float) - x0) / px - 0.5

    def write(self, directory, name: str | None = None) -> Path:
        """Write ``<name>.tif`` (4-band uint8 GeoTIFF, nodata 0) and ``<name>_truth.gpkg``
        (centrelines as LineStrings in map coordinates with ``name``, ``kind``,
        ``width_m`` (median), ``level``). Returns the GeoTIFF's path."""
        import rasterio
        from affine import Affine
        from rasterio.enums import ColorInterp

        directory = Path(directory)
        directory.mkdir(parents=True, exist_ok=True)
        name = name or f"city_{self.kind}_{self.seed}"
        path = directory / f"{name}.tif"
        h, w = self.shape
        tr = Affine(self.pixel_size, 0.0, self.origin[0], 0.0, -self.pixel_size, self.origin[1])
        with rasterio.open(path, "w", driver="GTiff", width=w, height=h, count=4,
                           dtype="uint8", crs=self.crs, transform=tr, nodata=0,
                           compress="deflate", photometric="RGB", alpha="UNSPECIFIED") as dst:
            dst.write(self.image)
            # band 4 is the near infrared, not an alpha band
            dst.colorinterp = [ColorInterp.red, ColorInterp.green, ColorInterp.blue, ColorInterp.undefined]
            dst.set_band_description(1, "red")
            dst.set_band_description(2, "green")
            dst.set_band_description(3, "blue")
            dst.set_band_description(4, "nir")
        self.write_truth(directory / f"{name}_truth.gpkg")
        return path

    def write_truth(self, path) -> Path:
        """The truth centrelines as a GeoPackage layer ``centrelines``."""
        import pyogrio.raw
        import shapely

        path = Path(path)
        if path.exists():
            path.unlink()
        geoms, names, kinds, widths, levels = [], [], [], [], []
        for ln in self.lines:
            x, y = self.to_map(ln.rc[::4, 0], ln.rc[::4, 1])
            geoms.append(shapely.to_wkb(shapely.linestrings(np.c_[x, y])))
            names.append(ln.name)
            kinds.append(ln.kind)
            widths.append(float(np.median(2 * ln.hw) * self.pixel_size))
            levels.append(ln.level)
        pyogrio.raw.write(str(path), np.array(geoms, dtype=object),
                          [np.array(names, dtype=object), np.array(kinds, dtype=object),
                           np.array(widths), np.array(levels, dtype=np.int32)],
                          ["name", "kind", "width_m", "level"], layer="centrelines",
                          driver="GPKG", geometry_type="LineString", crs=self.crs)
        return path


# --------------------------------------------------------------------------- noise, geometry


def fbm(shape, rng, beta=3.0, lo=2.0):
    """Zero-mean, unit-std power-law noise (spectrum ~ f^-beta, flat below ``lo`` cycles
    per image)."""
    h, w = shape
    fy = sfft.fftfreq(h)[:, None] * h
    fx = sfft.rfftfreq(w)[None, :] * w
    f = np.maximum(np.hypot(fy, fx), lo)
    spec = (rng.standard_normal((h, w // 2 + 1)) + 1j * rng.standard_normal((h, w // 2 + 1)))
    out = sfft.irfft2(spec * f ** (-beta / 2), s=(h, w))
    return ((out - out.mean()) / (out.std() + 1e-12)).astype(np.float32)


def resample(pts, step=STEP):
    """A polyline resampled every ``step`` px of arc length, (n, 2)."""
    pts = np.asarray(pts, float)
    seg = np.hypot(*np.diff(pts, axis=0).T)
    s = np.r_[0, np.cumsum(seg)]
    n = max(int(s[-1] / step), 1)
    t = np.linspace(0, n * step, n + 1)
    return np.c_[np.interp(t, s, pts[:, 0]), np.interp(t, s, pts[:, 1])]


def smooth(ctrl, n=4000, closed=False):
    """A smooth curve (cubic spline) through control points, resampled every STEP px."""
    from scipy.interpolate import splev, splprep

    ctrl = np.asarray(ctrl, float)
    if closed:
        ctrl = np.vstack([ctrl, ctrl[:1]])
    k = min(3, len(ctrl) - 1)
    tck, _ = splprep(ctrl.T, s=0, k=k, per=int(closed))
    r, c = splev(np.linspace(0, 1, n), tck)
    return resample(np.c_[r, c])


def straight(p0, p1):
    return resample(np.array([p0, p1], float))


def meander(start, heading, length, wavelength, amp_deg, rng):
    """A sine-generated meander (Langbein & Leopold): direction
    ``theta(s) = heading + amp sin(2 pi s / L)`` with a slowly drifting wavelength."""
    s = np.arange(0, length, STEP)
    lam = wavelength * (1 + 0.25 * np.sin(2 * np.pi * s / (3.1 * wavelength) + rng.uniform(0, 6)))
    phase = 2 * np.pi * np.cumsum(STEP / lam) + rng.uniform(0, 2 * np.pi)
    theta = heading + np.deg2rad(amp_deg) * np.sin(phase)
    dr, dc = -np.sin(theta), np.cos(theta)  # heading 0 = east, pi/2 = north
    return np.c_[start[0] + np.cumsum(dr) * STEP, start[1] + np.cumsum(dc) * STEP]


@dataclass
class Field:
    """Per-pixel coordinates relative to a line, within ``reach`` px of it (NaN beyond)."""

    d: np.ndarray    # distance to the centreline (px)
    s: np.ndarray    # arc length of the nearest sample (px)
    off: np.ndarray  # signed offset (px, left of the direction of travel positive)
    hw: np.ndarray   # half width there (px)


def line_field(line: Line, shape, reach: float) -> Field:
    h, w = shape
    rr, cc = np.mgrid[0:h, 0:w]
    pix = np.c_[rr.ravel(), cc.ravel()].astype(float)
    tree = cKDTree(line.rc)
    dist, idx = tree.query(pix, distance_upper_bound=reach)
    ok = np.isfinite(dist)
    n = len(line.rc)
    idx = np.where(ok, idx, 0)
    tan = np.gradient(line.rc, axis=0)
    tan /= np.hypot(*tan.T)[:, None] + 1e-12
    dv = pix - line.rc[idx]
    cross = tan[idx, 1] * dv[:, 0] - tan[idx, 0] * dv[:, 1]
    along = idx * STEP + (dv * tan[idx]).sum(1)
    out = []
    for a in (dist, along, -cross, line.hw[np.minimum(idx, n - 1)]):
        a = np.where(ok, a, np.nan).astype(np.float32).reshape(h, w)
        out.append(a)
    return Field(*out)


def paint(img, mask_or_alpha, colour, noise=None, amp=0.0):
    """Blend ``colour`` (4,) with coverage ``alpha`` (H, W) into ``img`` (4, H, W)."""
    a = np.nan_to_num(np.asarray(mask_or_alpha, np.float32))
    if not a.any():
        return
    col = np.asarray(colour, np.float32)
    if col.ndim == 1:
        col = col[:, None, None]
    if noise is not None:
        col = col * (1 + amp * noise[None])
    img *= 1 - a[None]
    img += a[None] * col


def cover(d, hw):
    """Antialiased coverage of a band of half-width ``hw`` around ``d = 0``."""
    return np.clip(np.nan_to_num(hw, nan=0.0) - np.nan_to_num(d, nan=1e9) + 0.5, 0, 1)


# --------------------------------------------------------------------------- the painter


class Painter:
    def __init__(self, kind, seed, size, texture):
        self.kind, self.seed = kind, seed
        self.rng = np.random.default_rng([seed, KINDS.index(kind), 1409])
        self.shape = (size, size)
        self.px = PIXEL_SIZE[kind]
        self.img = np.zeros((4, size, size), np.float32)
        self.height = np.zeros(self.shape, np.float32)   # metres above ground
        self.occ = np.zeros(self.shape, bool)
        self.lines: list[Line] = []
        self.fields: dict[str, Field] = {}
        self.texture = texture
        self.n1 = fbm(self.shape, self.rng, beta=2.0)     # fine texture
        self.n2 = fbm(self.shape, self.rng, beta=3.2)     # patches

    # ---- ground
    def ground(self, base_a, base_b, texture_weight=0.6):
        """Background: a mix of two materials by a large-scale field, modulated by a
        Landsat crop (upsampled: the field patchwork of a real scene) when given."""
        rng = self.rng
        mix = 0.5 + 0.35 * fbm(self.shape, rng, beta=3.5)
        tex = None
        if self.texture is not None:
            tex = self._landsat_crop()
        if tex is not None:
            lum = tex.mean(0)
            lum = (lum - lum.mean()) / (lum.std() + 1e-6)
            mix = np.clip(0.5 + 0.25 * lum * texture_weight + 0.2 * (mix - 0.5), 0, 1)
        mix = np.clip(mix, 0, 1)
        g = (1 - mix)[None] * np.asarray(base_a)[:, None, None] + mix[None] * np.asarray(base_b)[:, None, None]
        g *= 1 + 0.12 * self.n1[None] + 0.08 * self.n2[None]
        if tex is not None:
            # the crop's own colour variations (relative), so no two scenes look alike
            rel = tex / (tex.mean(axis=(1, 2), keepdims=True) + 1e-6)
            g[:3] *= np.clip(1 + texture_weight * 0.5 * (rel - 1), 0.5, 1.6)
        self.img[:] = g

    def _landsat_crop(self):
        t = self.texture  # (3, H, W) float, NaN where no data
        rng = self.rng
        h, w = t.shape[1:]
        zoom = rng.uniform(3, 6)
        ch = int(self.shape[0] / zoom) + 2
        for _ in range(50):
            r0, c0 = rng.integers(0, h - ch), rng.integers(0, w - ch)
            crop = t[:, r0:r0 + ch, c0:c0 + ch]
            if np.isfinite(crop).all() and crop.std() > 2:
                break
        else:
            return None
        up = np.stack([ndi.zoom(b, zoom, order=3) for b in crop])[:, :self.shape[0], :self.shape[1]]
        if up.shape[1:] != self.shape:
            return None
        return up.astype(np.float32)

    # ---- lines
    def add(self, line: Line, reach=None):
        self.lines.append(line)
        reach = reach or float(line.hw.max()) + 40
        self.fields[line.name] = line_field(line, self.shape, reach)
        return self.fields[line.name]

    def others_zone(self, name, extra):
        """Pixels inside another ground-level road (plus ``extra`` px): the junction box,
        where this road's markings stop."""
        z = np.zeros(self.shape, bool)
        me = next(ln for ln in self.lines if ln.name == name)
        for ln in self.lines:
            if ln.name == name or ln.level != me.level or ln.kind in ("river", "canal", "stream"):
                continue
            f = self.fields[ln.name]
            z |= np.nan_to_num(f.d, nan=1e9) < f.hw + extra
        return z

    def road(self, line: Line, sidewalk=0.0, verge=None, surface=ASPHALT, wear=True):
        """Paint a paved road (sidewalk/verge first, then the carriageway)."""
        f = self.fields[line.name]
        if sidewalk > 0:
            sw = cover(f.d, f.hw + sidewalk)
            slab = (np.nan_to_num(f.s) % (1.5 / self.px)) < 0.7
            paint(self.img, sw, CONCRETE[:, None, None] * (0.96 + 0.04 * slab[None]), self.n1, 0.08)
            kerb = cover(np.abs(np.nan_to_num(f.d, nan=1e9) - f.hw - 0.6), 0.5)
            paint(self.img, kerb, CONCRETE * 1.25)
        if verge is not None:
            paint(self.img, cover(f.d, f.hw + verge[1]), verge[0], self.n1, 0.15)
        a = cover(f.d, f.hw)
        base = surface
        col = np.asarray(base, np.float32)[:, None, None] * (1 + 0.10 * self.n1[None])
        if wear:
            # worn wheel tracks (lighter), repaired patches, cracks, oil in lane centres
            off = np.nan_to_num(f.off)
            hw = np.nan_to_num(f.hw, nan=1)
            lane = hw / 2 if line.kind in ("street", "road", "ring") else hw / 4
            rut = np.exp(-((np.abs(np.abs(off) - lane) - lane * 0.45) / (0.35 / self.px)) ** 2)
            col = col * (1 + 0.18 * rut[None])
            oil = np.exp(-((np.abs(off) - lane) / (0.4 / self.px)) ** 2) * (self.n2 > 0.3)
            col = col * (1 - 0.25 * oil[None])
            patch = ((np.nan_to_num(f.s) // (18 / self.px)) % 5 == self.rng.integers(0, 5)) \
                & (np.abs(off - self.rng.uniform(-1, 1) * hw / 2) < hw / 2.5)
            col = np.where(patch[None], col * 0.75 + 0.25 * ASPHALT_OLD[:, None, None], col)
            crack = (np.abs(fbm(self.shape, self.rng, beta=2.6)) < 0.03) & (self.n2 > 0.2)
            col = col * (1 - 0.35 * crack[None])
        self.img = self.img * (1 - a[None]) + a[None] * col

    def markings(self, line: Line, centre=None, centre_colour=PAINT_WHITE, lanes=0,
                 edge=False, zebra=False, dash=(3.0, 6.0), lw=0.15):
        """Lane markings in metres: ``centre`` 'dashed'|'solid'|'double'; ``lanes``
        dashed separators each side; solid ``edge`` lines; zebra crossings at each
        junction arm."""
        f = self.fields[line.name]
        px = self.px
        s, off, hw = np.nan_to_num(f.s), np.nan_to_num(f.off, nan=1e9), np.nan_to_num(f.hw)
        inside = np.nan_to_num(f.d, nan=1e9) < f.hw
        box = self.others_zone(line.name, 0.5 / px)
        halfw = max(lw / px / 2, 0.35)
        on, per = dash[0] / px, (dash[0] + dash[1]) / px
        dashed = (s % per) < on
        m = np.zeros(self.shape, np.float32)
        if centre == "dashed":
            m = np.maximum(m, cover(np.abs(off), halfw) * dashed)
        elif centre == "solid":
            m = np.maximum(m, cover(np.abs(off), halfw))
        elif centre == "double":
            m = np.maximum(m, cover(np.abs(np.abs(off) - 1.5 * halfw - 0.1 / px), halfw))
        if lanes:
            for k in range(1, lanes + 1):
                o = hw * k / (lanes + 1)
                m = np.maximum(m, cover(np.abs(np.abs(off) - o), halfw) * dashed)
        if edge:
            m = np.maximum(m, cover(np.abs(np.abs(off) - (hw - 0.3 / px)), halfw))
        m *= inside & ~box
        paint(self.img, m * 0.9, centre_colour if centre else PAINT_WHITE, self.n1, 0.05)
        if zebra:
            z = np.zeros(self.shape, np.float32)
            for a, b, r, c in self.junction_points():
                if line.name not in (a, b):
                    continue
                other = b if a == line.name else a
                sj = self._arc_at(line, r, c)
                ohw = float(np.nanmedian(self.fields[other].hw))
                for sgn in (-1, 1):
                    lo = sj + sgn * (ohw + 2.0 / px)
                    hi = lo + sgn * 3.0 / px
                    lo, hi = min(lo, hi), max(lo, hi)
                    band = (s > lo) & (s < hi)
                    stripes = (np.abs(off) % (1.0 / px)) < 0.5 / px
                    z = np.maximum(z, (band & stripes & inside & (np.abs(off) < hw - 1)).astype(np.float32))
            paint(self.img, z * 0.85, PAINT_WHITE, self.n1, 0.05)

    def _arc_at(self, line, r, c):
        i = int(np.argmin(np.hypot(line.rc[:, 0] - r, line.rc[:, 1] - c)))
        return i * STEP

    def junction_points(self):
        """Ground-level crossings between lines: ``(name_a, name_b, row, col)``."""
        if getattr(self, "_junctions", None) is not None:
            return self._junctions
        out = []
        h, w = self.shape
        for i, a in enumerate(self.lines):
            ta = cKDTree(a.rc)
            for b in self.lines[i + 1:]:
                if a.level != b.level:
                    continue
                pairs = ta.query_ball_tree(cKDTree(b.rc), r=0.75)
                hits = [(ia, ib) for ia, lst in enumerate(pairs) for ib in lst]
                if not hits:
                    continue
                # cluster the hits along a (a crossing gives one run of indices)
                ia = np.array(sorted({h_[0] for h_ in hits}))
                runs = np.split(ia, np.where(np.diff(ia) > 8)[0] + 1)
                for run in runs:
                    r, c = a.rc[int(run[len(run) // 2])]
                    if -5 <= r < h + 5 and -5 <= c < w + 5:
                        out.append((a.name, b.name, float(r), float(c)))
        self._junctions = out
        return out

    # ---- objects
    def tree(self, r, c, radius, height, colour=TREE):
        """A tree crown: an irregular dome with clumped texture, sunlit on the sun side."""
        rng = self.rng
        h, w = self.shape
        R = int(radius * 1.3) + 2
        r0, r1 = max(int(r) - R, 0), min(int(r) + R + 1, h)
        c0, c1 = max(int(c) - R, 0), min(int(c) + R + 1, w)
        if r0 >= r1 or c0 >= c1:
            return
        rr, cc = np.mgrid[r0:r1, c0:c1]
        dr, dc = rr - r, cc - c
        ang = np.arctan2(dr, dc)
        k = rng.uniform(0, 2 * np.pi, 3)
        rad = radius * (1 + 0.12 * np.sin(3 * ang + k[0]) + 0.08 * np.sin(5 * ang + k[1])
                        + 0.05 * np.sin(7 * ang + k[2]))
        q = np.hypot(dr, dc) / rad
        crown = q < 1
        dome = np.sqrt(np.clip(1 - q ** 2, 0, 1))
        # self shading: brighter facing the sun
        sr, sc = self.sun_dir
        lit = 1 + 0.35 * ((-dr * sr - dc * sc) / (rad + 1e-6)) * crown
        clump = 1 + 0.25 * self.n1[r0:r1, c0:c1]
        col = np.asarray(colour)[:, None, None] * (lit * clump * (0.7 + 0.3 * dome))[None]
        a = np.clip((1 - q) * radius, 0, 1)
        sub = self.img[:, r0:r1, c0:c1]
        sub[:] = sub * (1 - a[None]) + a[None] * col
        self.height[r0:r1, c0:c1] = np.maximum(self.height[r0:r1, c0:c1], height * (0.6 + 0.4 * dome) * crown)
        self.occ[r0:r1, c0:c1] |= crown

    def box(self, f: Field, s0, off0, length, width, colour, height, kind="car", line=None):
        """A car/truck/boat as a rounded box in a line's (s, off) frame."""
        if line is not None:
            i = int(np.clip(s0 / STEP, 0, len(line.rc) - 1))
            R = int(max(length, width) / 2 + abs(off0) + 3)
            r, c = np.round(line.rc[i]).astype(int)
            h, w = self.shape
            sl = (slice(max(r - R, 0), max(min(r + R + 1, h), 0)), slice(max(c - R, 0), max(min(c + R + 1, w), 0)))
            if sl[0].start >= sl[0].stop or sl[1].start >= sl[1].stop:
                return
            f = Field(f.d[sl], f.s[sl], f.off[sl], f.hw[sl])
        else:
            sl = (slice(None), slice(None))
        ds = np.nan_to_num(f.s, nan=1e9) - s0
        do = np.nan_to_num(f.off, nan=1e9) - off0
        q = np.minimum(np.abs(ds) / (length / 2), 4) ** 6 + np.minimum(np.abs(do) / (width / 2), 4) ** 6
        body = q < 1
        if not body.any():
            return
        col = np.broadcast_to(np.asarray(colour, np.float32)[:, None, None], (4,) + body.shape).copy()
        if kind == "car":
            glass = ((ds > 0.18 * length) & (ds < 0.34 * length)) | ((ds < -0.28 * length) & (ds > -0.40 * length))
            col = np.where((glass & (np.abs(do) < width * 0.42))[None], np.array([0.04, 0.05, 0.06, 0.05])[:, None, None], col)
        elif kind == "boat":
            cabin = (np.abs(ds) < 0.25 * length) & (np.abs(do) < 0.3 * width)
            col = np.where(cabin[None], col * 0.55, col)
        img = self.img[(slice(None),) + sl]
        img[:] = np.where(body[None], col, img)
        self.height[sl] = np.where(body, np.maximum(self.height[sl], height), self.height[sl])
        self.occ[sl] |= body

    def building(self, mask, height, roof, ridge=None, sl=None):
        """A roof: gable roofs get two tones split along the ridge (sunlit / shaded).
        ``mask`` (and ``ridge``) cover the window ``sl`` of the scene (default: all)."""
        sl = sl or (slice(None), slice(None))
        col = np.asarray(roof, np.float32)[:, None, None] * (1 + 0.06 * self.n1[sl][None])
        if ridge is not None:
            side = ridge > 0
            col = np.where(side[None], col * 1.18, col * 0.82)
        img = self.img[(slice(None),) + sl]
        img[:] = np.where(mask[None], col, img)
        self.height[sl] = np.where(mask, np.maximum(self.height[sl], height), self.height[sl])

    # ---- light and sensor
    def shadows(self):
        """Cast shadows of the height field towards the anti-sun direction."""
        sr, sc = self.sun_dir
        tan_e = np.tan(self.sun_elev)
        hmax = float(self.height.max())
        if hmax <= 0:
            self.shadow = np.zeros(self.shape, bool)
            return
        kmax = int(hmax / (self.px * tan_e)) + 1
        h, w = self.shape
        pad = kmax + 2
        H = np.pad(self.height, pad)
        shadow = np.zeros(self.shape, bool)
        for k in range(1, kmax + 1):
            dr, dc = round(k * sr), round(k * sc)
            src = H[pad + dr:pad + dr + h, pad + dc:pad + dc + w]
            shadow |= src > self.height + k * self.px * tan_e
        self.shadow = shadow
        soft = ndi.gaussian_filter(shadow.astype(np.float32), 0.7)
        # shadow keeps ~30 % (diffuse sky light), bluer than direct sun
        tint = np.array([0.26, 0.29, 0.38, 0.22], np.float32)[:, None, None]
        self.img *= 1 - soft[None] * (1 - tint)

    def sensor(self, valid):
        rng = self.rng
        img = self.img
        # illumination: exposure, smooth gain (thin haze / clouds), additive haze (blue)
        gain = rng.uniform(0.85, 1.15) * (1 + 0.08 * fbm(self.shape, rng, beta=4.0))
        img = img * gain[None] + np.array([0.02, 0.025, 0.04, 0.01], np.float32)[:, None, None] * rng.uniform(0.5, 1.5)
        # MTF
        sig = rng.uniform(0.45, 0.8)
        img = ndi.gaussian_filter(img, (0, sig, sig))
        # Brovey pan-sharpening: multispectral 4x coarser, pan at full resolution
        ms = np.stack([ndi.zoom(ndi.gaussian_filter(b, 1.6)[::4, ::4], 4, order=1)[:self.shape[0], :self.shape[1]] for b in img])
        if ms.shape[1:] != self.shape:
            ms = np.stack([np.pad(b, ((0, self.shape[0] - b.shape[0]), (0, self.shape[1] - b.shape[1])), mode="edge") for b in ms])
        pan = 0.3 * img[0] + 0.35 * img[1] + 0.1 * img[2] + 0.25 * img[3]
        pan_ms = 0.3 * ms[0] + 0.35 * ms[1] + 0.1 * ms[2] + 0.25 * ms[3]
        img = ms * (pan / (pan_ms + 1e-3))[None]
        # sensor noise (shot + read), in reflectance units
        img = img + rng.standard_normal(img.shape).astype(np.float32) * np.sqrt(0.00004 + 0.0004 * np.clip(img, 0, None))
        dn = np.clip(img * 300.0, 0, 255)
        dn[:3] = jpeg_like(dn[:3], rng.uniform(55, 90))
        out = np.clip(np.round(dn), 1, 255).astype(np.uint8)
        out[:, ~valid] = 0
        return out


def jpeg_like(rgb, quality):
    """8x8 DCT quantisation of Y, Cb, Cr (chroma at half resolution), as JPEG does."""
    q = np.array([16, 11, 10, 16, 24, 40, 51, 61, 12, 12, 14, 19, 26, 58, 60, 55, 14, 13, 16, 24,
                  40, 57, 69, 56, 14, 17, 22, 29, 51, 87, 80, 62, 18, 22, 37, 56, 68, 109, 103, 77,
                  24, 35, 55, 64, 81, 104, 113, 92, 49, 64, 78, 87, 103, 121, 120, 101, 72, 92, 95,
                  98, 112, 100, 103, 99], float).reshape(8, 8)
    scale = 5000 / quality if quality < 50 else 200 - 2 * quality
    q = np.clip(np.floor((q * scale + 50) / 100), 1, 255)
    r, g, b = rgb
    y = 0.299 * r + 0.587 * g + 0.114 * b
    cb = 128 - 0.168736 * r - 0.331264 * g + 0.5 * b
    cr = 128 + 0.5 * r - 0.418688 * g - 0.081312 * b

    def quant(ch, qt):
        h, w = ch.shape
        H, W = -(-h // 8) * 8, -(-w // 8) * 8
        p = np.pad(ch - 128, ((0, H - h), (0, W - w)), mode="edge")
        blk = p.reshape(H // 8, 8, W // 8, 8).transpose(0, 2, 1, 3)
        d = sfft.dctn(blk, axes=(2, 3), norm="ortho")
        d = np.round(d / qt) * qt
        blk = sfft.idctn(d, axes=(2, 3), norm="ortho")
        return blk.transpose(0, 2, 1, 3).reshape(H, W)[:h, :w] + 128

    h, w = y.shape
    y = quant(y, q)
    chroma = []
    for ch in (cb, cr):
        small = ch[: h // 2 * 2, : w // 2 * 2].reshape(h // 2, 2, w // 2, 2).mean((1, 3))
        small = quant(small, q * 1.6)
        big = np.repeat(np.repeat(small, 2, 0), 2, 1)
        big = np.pad(big, ((0, h - big.shape[0]), (0, w - big.shape[1])), mode="edge")
        chroma.append(big)
    cb, cr = chroma
    r = y + 1.402 * (cr - 128)
    g = y - 0.344136 * (cb - 128) - 0.714136 * (cr - 128)
    b = y + 1.772 * (cb - 128)
    return np.stack([r, g, b])


# --------------------------------------------------------------------------- scene recipes


def _sun(p: Painter):
    az = p.rng.uniform(110, 250)   # from north, clockwise (northern-hemisphere sun)
    p.sun_elev = np.deg2rad(p.rng.uniform(35, 65))
    a = np.deg2rad(az)
    p.sun_dir = (-np.cos(a), np.sin(a))  # (row, col) towards the sun


def _traffic(p: Painter, line: Line, density, lanes, parked=False, trucks=0.0):
    """Cars in lanes along a road (both directions), and parked cars at the kerb."""
    rng = p.rng
    f = p.fields[line.name]
    px = p.px
    L = line.arc[-1]
    hw = float(np.median(line.hw))
    s = rng.uniform(0, 30 / px)
    while s < L:
        lane = rng.integers(0, 2 * lanes)
        side = 1 if lane % 2 else -1
        k = lane // 2
        off = side * hw * (2 * k + 1) / (2 * lanes)
        truck = rng.random() < trucks
        ln_m, wd_m, ht = (rng.uniform(10, 16), 2.5, 3.6) if truck else (rng.uniform(4.0, 5.0), 1.8, 1.5)
        col = ROOFS[rng.integers(3, 4)] if truck else CAR_COLOURS[rng.integers(0, len(CAR_COLOURS))]
        p.box(f, s, off, ln_m / px, wd_m / px, col, ht, line=line)
        s += rng.exponential(1 / density) / px + ln_m / px + 2 / px
    if parked:
        s = rng.uniform(0, 10 / px)
        while s < L:
            side = rng.choice([-1, 1])
            if rng.random() < 0.6:
                p.box(f, s, side * (hw - 1.1 / px), 4.5 / px, 1.8 / px,
                      CAR_COLOURS[rng.integers(0, len(CAR_COLOURS))], 1.5, line=line)
            s += rng.uniform(5.5, 9) / px


def _street_trees(p: Painter, line: Line, spacing_m, overhang, radius_m=(3, 5.5)):
    rng = p.rng
    px = p.px
    s = rng.uniform(0, spacing_m / px)
    n = len(line.rc)
    tan = np.gradient(line.rc, axis=0)
    tan /= np.hypot(*tan.T)[:, None] + 1e-12
    while s < line.arc[-1]:
        i = min(int(s / STEP), n - 1)
        side = rng.choice([-1, 1])
        nrm = np.array([-tan[i, 1], tan[i, 0]]) * side
        rad = rng.uniform(*radius_m) / px
        dist = line.hw[i] + rad * rng.uniform(1 - overhang, max(1.2, 1.2 - overhang))
        r, c = line.rc[i] + nrm * dist
        p.tree(r, c, rad, rng.uniform(7, 14))
        s += rng.uniform(0.7, 1.3) * spacing_m / px


def _grid(p: Painter):
    rng = p.rng
    size = p.shape[0]
    px = p.px
    p.ground(GRASS, CONCRETE * 0.8, texture_weight=0.3)
    theta = 0.0 if rng.random() < 0.5 else rng.uniform(0, np.pi / 2)
    u_dir = np.array([np.cos(theta), np.sin(theta)])     # (row, col) of family A's direction
    v_dir = np.array([-np.sin(theta), np.cos(theta)])
    centre = np.array([size / 2, size / 2]) + rng.uniform(-20, 20, 2)
    ext = size * 0.8
    streets = []
    for fam, (along, across) in enumerate(((u_dir, v_dir), (v_dir, u_dir))):
        spacing = rng.uniform(130, 190)
        offs = np.arange(-2, 3) * spacing + rng.uniform(-spacing / 2, spacing / 2)
        for j, o in enumerate(offs):
            o = o + rng.uniform(-12, 12)
            p0 = centre + across * o - along * ext
            p1 = centre + across * o + along * ext
            avenue = fam == 0 and j == 2
            w = rng.uniform(30, 40) if avenue else rng.uniform(14, 26)
            rc = straight(p0, p1)
            ln = Line(f"{'ab'[fam]}{j}", "avenue" if avenue else "street", rc, np.full(len(rc), w / 2))
            # keep only streets that cross the scene
            inside = (rc[:, 0] > 0) & (rc[:, 0] < size - 1) & (rc[:, 1] > 0) & (rc[:, 1] < size - 1)
            if inside.sum() * STEP > 60:
                streets.append((ln, avenue))
    sw_w = rng.uniform(1.8, 3.0) / px
    for ln, _ in streets:
        p.add(ln, reach=ln.hw.max() + sw_w + 60)
    # blocks with buildings: in the (u, v) frame
    rr, cc = np.mgrid[0:size, 0:size].astype(np.float32)
    u = (rr - centre[0]) * u_dir[0] + (cc - centre[1]) * u_dir[1]
    v = (rr - centre[0]) * v_dir[0] + (cc - centre[1]) * v_dir[1]
    road_near = np.zeros(p.shape, bool)
    for ln, _ in streets:
        f = p.fields[ln.name]
        road_near |= np.nan_to_num(f.d, nan=1e9) < f.hw + sw_w + 1.5 / px
    lot_u = rng.uniform(40, 70)
    lot_v = rng.uniform(35, 60)
    ucell, vcell = np.floor(u / lot_u), np.floor(v / lot_v)
    ids, lab = np.unique((ucell * 1009 + vcell).astype(np.int64), return_inverse=True)
    lab = lab.reshape(p.shape)
    for k, sl in enumerate(ndi.find_objects(lab + 1)):
        if sl is None:
            continue
        cid = ids[k]
        m = (lab[sl] == k) & ~road_near[sl]
        if m.sum() < 300:
            continue
        typ = rng.random()
        uc, vc = np.floor(cid / 1009), cid - np.floor(cid / 1009) * 1009
        du = u[sl] - (uc + 0.5) * lot_u
        dv = v[sl] - (vc + 0.5) * lot_v
        shrink_u = rng.uniform(0.05, 0.2) * lot_u
        shrink_v = rng.uniform(0.05, 0.2) * lot_v
        inner = m & (np.abs(du) < lot_u / 2 - shrink_u) & (np.abs(dv) < lot_v / 2 - shrink_v)
        if typ < 0.72:
            ridge = du if rng.random() < 0.5 else dv
            gable = rng.random() < 0.55
            p.building(inner, rng.uniform(6, 24), ROOFS[rng.integers(0, len(ROOFS))],
                       ridge if gable else None, sl=sl)
        elif typ < 0.85:   # parking lot
            paint(p.img[(slice(None),) + sl], m.astype(np.float32), ASPHALT_OLD, p.n1[sl], 0.1)
        else:              # green with trees
            paint(p.img[(slice(None),) + sl], m.astype(np.float32), GRASS, p.n1[sl], 0.2)
            pts = np.argwhere(m) + np.array([sl[0].start, sl[1].start])
            for _ in range(rng.integers(1, 4)):
                r, c = pts[rng.integers(0, len(pts))]
                p.tree(r, c, rng.uniform(3, 6) / px, rng.uniform(8, 15))
    for ln, avenue in streets:
        p.road(ln, sidewalk=sw_w)
    for ln, avenue in streets:
        if avenue:
            p.markings(ln, centre="double", centre_colour=PAINT_YELLOW, lanes=1, edge=True, zebra=True)
        else:
            p.markings(ln, centre="dashed" if rng.random() < 0.7 else None, zebra=rng.random() < 0.8)
    for ln, avenue in streets:
        # not every street has kerbside parking or street trees
        _traffic(p, ln, 0.04 if avenue else 0.02, 2 if avenue else 1, parked=not avenue and rng.random() < 0.7)
        if rng.random() < 0.65:
            _street_trees(p, ln, rng.uniform(9, 20), overhang=rng.uniform(0.2, 0.7))


def _suburb(p: Painter):
    rng = p.rng
    size = p.shape[0]
    px = p.px
    p.ground(GRASS, GRASS * 0.75 + SOIL * 0.25, texture_weight=0.4)
    c0 = np.array([size, size]) * rng.uniform(0.35, 0.65, 2)
    R = rng.uniform(38, 55)
    ring_w = rng.uniform(14, 18)
    ang = np.linspace(0, 2 * np.pi, 400)
    ring = resample(np.c_[c0[0] + R * np.sin(ang), c0[1] + R * np.cos(ang)])
    lines = [Line("ring", "ring", ring, np.full(len(ring), ring_w / 2), closed=True)]
    arms = np.sort(rng.uniform(0, 2 * np.pi, 1))[0] + np.arange(3) * 2 * np.pi / 3 + rng.uniform(-0.3, 0.3, 3)
    for k, a in enumerate(arms):
        d = np.array([np.sin(a), np.cos(a)])
        nrm = np.array([-d[1], d[0]])
        bend = rng.uniform(-0.6, 0.6)
        ctrl = [c0 + d * R]
        for t in (0.25, 0.55, 0.85, 1.2):
            ctrl.append(c0 + d * (R + t * size * 0.8) + nrm * bend * (t * size * 0.35) ** 1.3 / 4)
        rc = smooth(ctrl)
        w = rng.uniform(13, 20)
        lines.append(Line(f"arm{k}", "street", rc, np.full(len(rc), w / 2)))
    # a side street: a T-junction onto arm0, ending in a cul-de-sac
    a0 = lines[1]
    i = len(a0.rc) // 3
    tan = a0.rc[min(i + 2, len(a0.rc) - 1)] - a0.rc[i - 2]
    tan /= np.hypot(*tan)
    nrm = np.array([-tan[1], tan[0]]) * rng.choice([-1, 1])
    L = rng.uniform(110, 170)
    ctrl = [a0.rc[i] + nrm * t * L + tan * rng.uniform(-0.2, 0.2) * t * L * t for t in (0, 0.35, 0.7, 1.0)]
    rc = smooth(ctrl)
    w = rng.uniform(11, 15)
    lines.append(Line("side", "street", rc, np.full(len(rc), w / 2)))
    for ln in lines:
        p.add(ln, reach=ln.hw.max() + 80)
    near = np.zeros(p.shape, bool)
    for ln in lines:
        f = p.fields[ln.name]
        near |= np.nan_to_num(f.d, nan=1e9) < f.hw + 5 / px
    # houses: rectangles at a setback, facing the nearest road, in gardens
    for _ in range(int(size * size / 6000)):
        r, c = rng.uniform(0, size, 2)
        ri, ci = int(r), int(c)
        dists = [(np.nan_to_num(p.fields[ln.name].d[ri, ci], nan=1e9), ln) for ln in lines]
        dmin, ln = min(dists, key=lambda t: t[0])
        if dmin < ln.hw[0] + 6 / px or dmin > ln.hw[0] + 25 / px:
            continue
        f = p.fields[ln.name]
        # a straight house frame facing the nearest point of the road (u: towards it)
        k = int(np.clip(f.s[ri, ci] / STEP, 0, len(ln.rc) - 1))
        v = ln.rc[k] - np.array([ri, ci], float)
        dist = float(np.hypot(*v))
        u = v / (dist + 1e-9)
        t = np.array([-u[1], u[0]])
        rr, cc = np.mgrid[0:size, 0:size].astype(np.float32)
        ds = (rr - ri) * t[0] + (cc - ci) * t[1]
        dn = (rr - ri) * u[0] + (cc - ci) * u[1]
        Lh, Wh = rng.uniform(8, 14) / px, rng.uniform(7, 11) / px
        m = (np.abs(ds) < Lh / 2) & (np.abs(dn) < Wh / 2) & ~near
        if m.sum() < 0.7 * Lh * Wh or (p.height[m] > 0).any():
            continue
        garden = (np.abs(ds) < Lh * 0.9) & (np.abs(dn) < Wh) & ~near
        paint(p.img, garden.astype(np.float32) * 0.6, GRASS * 1.2, p.n1, 0.2)
        p.building(m, rng.uniform(5, 9), ROOFS[rng.integers(0, len(ROOFS))], dn if rng.random() < 0.8 else None)
        # a driveway to the road
        drive = (np.abs(ds - Lh / 4) < 1.5 / px) & (dn > Wh / 2) & (dn < dist) & (np.nan_to_num(f.d, nan=1e9) > f.hw)
        paint(p.img, drive.astype(np.float32), CONCRETE * 0.9, p.n1, 0.1)
    for ln in lines:
        p.road(ln, sidewalk=rng.uniform(1.5, 2.2) / px if ln.kind != "ring" else 0.0,
               verge=(GRASS * 1.1, 2.5 / px) if ln.kind == "ring" else None)
    # the roundabout's island
    island = np.hypot(*(np.mgrid[0:size, 0:size] - c0[:, None, None])) < R - ring_w / 2 - 1
    paint(p.img, island.astype(np.float32), GRASS * 1.1, p.n1, 0.2)
    for _ in range(3):
        p.tree(*(c0 + rng.uniform(-0.4, 0.4, 2) * R), rng.uniform(4, 6) / px, rng.uniform(6, 12))
    for ln in lines:
        p.markings(ln, centre="dashed" if ln.kind == "street" and rng.random() < 0.5 else None,
                   edge=ln.kind == "ring")
    for ln in lines:
        _traffic(p, ln, 0.012, 1, parked=rng.random() < 0.5)
        _street_trees(p, ln, rng.uniform(8, 16), overhang=rng.uniform(0.3, 0.9), radius_m=(2.5, 6))


def _fields_with_hedges(p: Painter, n_hedges):
    rng = p.rng
    size = p.shape[0]
    for _ in range(n_hedges):
        a = rng.uniform(0, np.pi)
        d = np.array([np.sin(a), np.cos(a)])
        c = rng.uniform(0, size, 2)
        for t in np.arange(-size, size, rng.uniform(5, 12)):
            r_, c_ = c + d * t
            if -10 < r_ < size + 10 and -10 < c_ < size + 10 and rng.random() < 0.8:
                p.tree(r_, c_, rng.uniform(2, 4.5) / p.px, rng.uniform(5, 12))


def _highway(p: Painter):
    rng = p.rng
    size = p.shape[0]
    px = p.px
    p.ground(GRASS, SOIL, texture_weight=1.0)
    a = np.pi / 2 if rng.random() < 0.35 else rng.uniform(0, np.pi)   # often north-south
    d = np.array([-np.sin(a), np.cos(a)])
    nrm = np.array([-d[1], d[0]])
    c = np.array([size / 2, size / 2]) + rng.uniform(-40, 40, 2)
    bend = rng.uniform(-0.25, 0.25) * size
    ctrl = [c + d * t * size + nrm * bend * t ** 2 for t in (-0.9, -0.45, 0, 0.45, 0.9)]
    hwy = smooth(ctrl)
    w = rng.uniform(32, 40)
    hl = Line("highway", "highway", hwy, np.full(len(hwy), w / 2))
    i = int(len(hwy) * rng.uniform(0.35, 0.65))
    cross_a = a + np.pi / 2 + rng.uniform(-0.5, 0.5)
    cd = np.array([-np.sin(cross_a), np.cos(cross_a)])
    crc = smooth([hwy[i] - cd * size, hwy[i] - cd * size * 0.3, hwy[i], hwy[i] + cd * size * 0.4 + nrm * 20, hwy[i] + cd * size])
    cl = Line("crossroad", "road", crc, np.full(len(crc), rng.uniform(14, 18) / 2))
    _fields_with_hedges(p, 2)
    for ln in (hl, cl):
        p.add(ln, reach=ln.hw.max() + 60)
    p.road(cl, verge=(GRAVEL, 1.2 / px), surface=ASPHALT_OLD * 0.9)
    p.road(hl, verge=(GRAVEL, 2.5 / px))
    p.markings(hl, centre="double", centre_colour=PAINT_YELLOW if rng.random() < 0.5 else PAINT_WHITE,
               lanes=1, edge=True, dash=(3.0, 9.0))
    p.markings(cl, centre="dashed", edge=rng.random() < 0.5)
    _traffic(p, hl, 0.03, 2, trucks=0.2)
    _traffic(p, cl, 0.01, 1)
    # tree rows along the highway whose shadows fall across it
    _street_trees(p, hl, rng.uniform(8, 25), overhang=rng.uniform(-0.5, 0.2), radius_m=(3, 6))


def _rural(p: Painter):
    rng = p.rng
    size = p.shape[0]
    px = p.px
    p.ground(GRASS, SOIL, texture_weight=1.0)
    lines = []
    a = rng.uniform(0, np.pi)
    d = np.array([-np.sin(a), np.cos(a)])
    nrm = np.array([-d[1], d[0]])
    c = np.array([size, size]) * rng.uniform(0.3, 0.7, 2)
    ctrl = [c + d * t * size + nrm * rng.uniform(-0.1, 0.1) * size for t in (-0.8, -0.3, 0.2, 0.8)]
    rc = smooth(ctrl)
    lines.append(Line("road", "road", rc, np.full(len(rc), rng.uniform(10, 14) / 2)))
    for k in range(2):
        a2 = a + rng.uniform(0.6, 2.5)
        d2 = np.array([-np.sin(a2), np.cos(a2)])
        n2 = np.array([-d2[1], d2[0]])
        start = rc[int(len(rc) * rng.uniform(0.25, 0.75))]
        ctrl = [start + d2 * t * size * 0.9 + n2 * rng.uniform(-0.15, 0.15) * size * t for t in (0, 0.3, 0.65, 1.0)]
        trc = smooth(ctrl)
        lines.append(Line(f"track{k}", "track", trc, np.full(len(trc), rng.uniform(3.0, 4.5))))
    srm = meander(np.array([rng.uniform(0, size), -20.0]), rng.uniform(-0.5, 0.5), size * 2, rng.uniform(80, 160), 35, rng)
    sw = 1.5 + 1.5 * (0.5 + 0.5 * np.sin(np.arange(len(srm)) * STEP / 90 + rng.uniform(0, 6)))
    lines.append(Line("stream", "stream", srm, sw))
    _fields_with_hedges(p, 2)
    for ln in lines:
        p.add(ln, reach=ln.hw.max() + 40)
    f = p.fields["stream"]
    paint(p.img, cover(f.d, f.hw + 2.0), GRASS * 0.7 + TREE * 0.3, p.n1, 0.2)
    paint(p.img, cover(f.d, f.hw), WATER * 1.4, p.n2, 0.15)
    for ln in lines:
        if ln.kind == "track":
            f = p.fields[ln.name]
            paint(p.img, cover(f.d, f.hw), SOIL * 1.05, p.n1, 0.15)
            rut = cover(np.abs(np.abs(np.nan_to_num(f.off, nan=1e9)) - f.hw * 0.55), f.hw * 0.25)
            paint(p.img, rut, SOIL * 1.3, p.n1, 0.1)
            mid = cover(np.abs(np.nan_to_num(f.off, nan=1e9)), f.hw * 0.2)
            paint(p.img, mid * 0.7, GRASS, p.n1, 0.2)
    rd = lines[0]
    p.road(rd, verge=(GRAVEL, 1.0 / px), surface=ASPHALT_OLD)
    p.markings(rd, edge=rng.random() < 0.5, centre="dashed" if rng.random() < 0.3 else None)
    _traffic(p, rd, 0.005, 1)
    for ln in lines:
        _street_trees(p, ln, rng.uniform(15, 40), overhang=rng.uniform(0, 0.6), radius_m=(2, 4.5))


def _river(p: Painter):
    rng = p.rng
    size = p.shape[0]
    px = p.px
    p.ground(GRASS, SOIL, texture_weight=1.0)
    heading = rng.uniform(0, 2 * np.pi)
    d = np.array([-np.sin(heading), np.cos(heading)])
    start = np.array([size / 2, size / 2]) - d * size * 0.9
    rc = meander(start, heading, size * 1.9, rng.uniform(180, 320), rng.uniform(30, 60), rng)
    s = np.arange(len(rc)) * STEP
    hw = 0.5 * (rng.uniform(15, 25) + rng.uniform(15, 30) * (0.5 + 0.5 * np.sin(2 * np.pi * s / rng.uniform(250, 500) + rng.uniform(0, 6))))
    river = Line("river", "river", rc, hw)
    # the bridge: a road across the river near the scene centre
    inside = np.where((rc[:, 0] > size * 0.3) & (rc[:, 0] < size * 0.7) & (rc[:, 1] > size * 0.3) & (rc[:, 1] < size * 0.7))[0]
    i = int(rng.choice(inside)) if len(inside) else len(rc) // 2
    t = np.gradient(rc, axis=0)[i]
    t /= np.hypot(*t)
    nrm = np.array([-t[1], t[0]])
    brc = straight(rc[i] - nrm * size, rc[i] + nrm * size)
    bridge = Line("bridge_road", "road", brc, np.full(len(brc), rng.uniform(14, 20) / 2), level=1)
    _fields_with_hedges(p, 1)
    for ln in (river, bridge):
        p.add(ln, reach=ln.hw.max() + 60)
    f = p.fields["river"]
    bank_w = (2 + 6 * (0.5 + 0.5 * fbm(p.shape, rng, beta=4)))
    paint(p.img, cover(f.d, f.hw + bank_w), SAND[:, None, None] * (0.8 + 0.2 * (p.n2[None] > 0)), p.n1, 0.15)
    rel = np.clip(np.nan_to_num(f.d, nan=1e9) / np.nan_to_num(f.hw, nan=1), 0, 1)
    water = WATER[:, None, None] * (1.0 + 0.9 * rel[None] ** 2) * (1 + 0.25 * fbm(p.shape, rng, beta=3.5)[None])
    # turbid (brownish) water in some rivers
    water = water + rng.uniform(0, 0.08) * (SOIL - WATER)[:, None, None]
    ripple = np.sin(2 * np.pi * (np.nan_to_num(f.s) / rng.uniform(3, 8) + 0.3 * p.n1))
    glint = (fbm(p.shape, rng, beta=1.0) > 2.3) & (ripple > 0.5)
    water = water * (1 + 0.06 * ripple[None]) + 0.5 * glint[None]
    a = cover(f.d, f.hw)[None]
    p.img = p.img * (1 - a) + a * water
    _street_trees(p, river, rng.uniform(6, 14), overhang=rng.uniform(0.3, 0.8), radius_m=(3, 7))
    # the bridge (drawn after the riparian trees: it is above them), its deck 5 m high
    fb = p.fields["bridge_road"]
    p.road(bridge, verge=(CONCRETE, 0.6 / px), wear=False, surface=ASPHALT * 1.3)
    p.markings(bridge, centre="dashed", edge=True)
    deck = np.nan_to_num(fb.d, nan=1e9) < fb.hw + 0.6 / px
    over_water = np.nan_to_num(f.d, nan=1e9) < f.hw + 12
    p.height = np.where(deck & over_water, np.maximum(p.height, 5.0), p.height)
    p.occ &= ~deck
    _traffic(p, bridge, 0.01, 1)


def _canal(p: Painter):
    rng = p.rng
    size = p.shape[0]
    px = p.px
    p.ground(GRASS, CONCRETE * 0.7, texture_weight=0.5)
    a = np.pi / 2 if rng.random() < 0.4 else rng.uniform(0, np.pi)
    d = np.array([-np.sin(a), np.cos(a)])
    nrm = np.array([-d[1], d[0]])
    c = np.array([size / 2, size / 2]) + rng.uniform(-50, 50, 2)
    bend = rng.uniform(-0.15, 0.15) * size
    rc = smooth([c + d * t * size + nrm * bend * t ** 2 for t in (-0.9, -0.3, 0.3, 0.9)])
    w = rng.uniform(22, 40)
    canal = Line("canal", "canal", rc, np.full(len(rc), w / 2))
    lines = [canal]
    for k, t in enumerate(rng.uniform(0.3, 0.7, 2) if rng.random() < 0.5 else rng.uniform(0.3, 0.7, 1)):
        i = int(len(rc) * t)
        tg = np.gradient(rc, axis=0)[i]
        tg /= np.hypot(*tg)
        nr = np.array([-tg[1], tg[0]])
        brc = straight(rc[i] - nr * size, rc[i] + nr * size)
        lines.append(Line(f"bridge{k}", "street", brc, np.full(len(brc), rng.uniform(14, 22) / 2), level=1))
    for ln in lines:
        p.add(ln, reach=ln.hw.max() + 60)
    f = p.fields["canal"]
    tow = rng.uniform(2.5, 4) / px
    paint(p.img, cover(f.d, f.hw + 0.8 / px + tow), GRAVEL * 1.1, p.n1, 0.15)
    paint(p.img, cover(f.d, f.hw + 0.8 / px), CONCRETE * 1.1, p.n1, 0.08)
    water = (WATER + rng.uniform(0.0, 0.06) * (GRASS - WATER))[:, None, None] * (1 + 0.15 * p.n2[None])
    a = cover(f.d, f.hw)[None]
    p.img = p.img * (1 - a) + a * water
    # moored boats along one bank
    s = rng.uniform(0, 20 / px)
    side = rng.choice([-1, 1])
    while s < canal.arc[-1]:
        if rng.random() < 0.5:
            bl, bw = rng.uniform(12, 20) / px, rng.uniform(2.2, 3.2) / px
            p.box(f, s, side * (f.hw[~np.isnan(f.hw)].mean() - bw / 2 - 0.3 / px), bl, bw,
                  CAR_COLOURS[rng.choice([0, 3, 4, 5])], 1.5, kind="boat", line=canal)
            s += bl
        s += rng.uniform(5, 25) / px
    _street_trees(p, canal, rng.uniform(8, 14), overhang=rng.uniform(-0.5, 0.0), radius_m=(3, 5))
    for ln in lines[1:]:
        fb = p.fields[ln.name]
        p.road(ln, sidewalk=1.5 / px, wear=False)
        p.markings(ln, centre="dashed")
        deck = np.nan_to_num(fb.d, nan=1e9) < fb.hw + 1.5 / px
        p.height = np.where(deck & (np.nan_to_num(f.d, nan=1e9) < f.hw + 4), np.maximum(p.height, 3.0), p.height)
        p.occ &= ~deck
        _traffic(p, ln, 0.01, 1)


RECIPES = {"grid": _grid, "suburb": _suburb, "highway": _highway, "rural": _rural,
           "river": _river, "canal": _canal}


def make_scene(kind: str, seed: int = 0, *, size: int = 512, texture=None, nodata: bool | None = None) -> Scene:
    """Render one scene.

    Parameters
    ----------
    kind : str
        One of :data:`KINDS`.
    seed : int
    size : int
        Height = width (px).
    texture : ndarray of float, shape (3, H, W), optional
        A real image (e.g. from :func:`landsat_texture`) whose crops give the ground its
        patchwork; NaN marks no data. Without it the ground is power-law noise.
    nodata : bool, optional
        Cut a no-data corner (a tile edge); default: drawn from the seed for ``highway``
        and ``river``.

    Returns
    -------
    Scene
    """
    if kind not in RECIPES:
        raise ValueError(f"kind {kind!r}: expected one of {KINDS}")
    p = Painter(kind, seed, size, texture)
    _sun(p)
    RECIPES[kind](p)
    p.shadows()
    valid = np.ones(p.shape, bool)
    if nodata is None:
        nodata = kind in ("highway", "river") and p.rng.random() < 0.5
    if nodata:
        rr, cc = np.mgrid[0:size, 0:size]
        corner = p.rng.integers(0, 4)
        rr = rr if corner in (0, 1) else size - 1 - rr
        cc = cc if corner in (0, 2) else size - 1 - cc
        valid = rr + cc > p.rng.uniform(0.25, 0.4) * size
    image = p.sensor(valid)
    road_like = np.zeros(p.shape, bool)
    for ln in p.lines:
        f = p.fields[ln.name]
        road_like |= np.nan_to_num(f.d, nan=1e9) < f.hw
    zone = 32 + (seed * 7 + KINDS.index(kind)) % 6
    origin = (float(300000 + 1000 * (seed % 50) + 0.0), float(5600000 + 500 * KINDS.index(kind) + size * p.px))
    return Scene(kind=kind, seed=seed, pixel_size=p.px, image=image, lines=p.lines,
                 junctions=list(p.junction_points()), occluded=p.occ & road_like,
                 shadow=p.shadow, valid=valid, crs=f"EPSG:326{zone:02d}", origin=origin)


def landsat_texture(path) -> np.ndarray | None:
    """The first three bands of a GeoTIFF as float (3, H, W), NaN on no data (0), or None
    when the file is absent."""
    path = Path(path)
    if not path.exists():
        return None
    import rasterio

    with rasterio.open(path) as src:
        a = src.read([1, 2, 3]).astype(np.float32)
    a[:, (a == 0).all(0)] = np.nan
    return a
