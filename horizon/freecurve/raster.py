"""The raster of the any-direction tracer, read in cached tiles around the curve."""

from __future__ import annotations

import math
from collections import OrderedDict
from typing import Any

import numpy as np

from ..errors import DataError

#: Tile edge (pixels) of the reads around the curve, and the tiles kept in memory.
TILE = 256
MAX_TILES = 48


class _Raster:
    """A 2-D raster of one or more bands, read in cached tiles (NaN = invalid).

    ``image``: ndarray (H, W) or (B, H, W), or an xarray.DataArray with dims (y, x) or
    (band, y, x) (lazily indexed ones read only the tiles they are asked for). The
    affine ``(a, b, c, d, e, f)`` maps pixel-centre indices to map coordinates:
    ``x = c + a col + b row``, ``y = f + d col + e row``. Without georeferencing (an
    ndarray, or a file without a geotransform) x and y are pixel units of rasterio's
    identity transform: ``x = col + 0.5``, ``y = row + 0.5`` (row and col count pixel
    centres from 0; x and y pixel corners).
    """

    def __init__(self, image, mask=None) -> None:
        self.da = None
        self.crs_wkt: str | None = None
        self.spatial_ref = None
        self.attrs: dict[str, Any] = {}
        self.x_name, self.y_name = "x", "y"
        if type(image).__name__ == "DataArray":
            da = image
            dims = tuple(str(d) for d in da.dims)
            if dims == ("y", "x"):
                self.nb = 1
            elif len(dims) == 3 and dims[1:] == ("y", "x"):
                self.nb = int(da.shape[0])
            else:
                raise DataError(f"a raster needs dims (y, x) or (band, y, x); got {dims}")
            self.da = da
            self.h, self.w = int(da.shape[-2]), int(da.shape[-1])
            self.affine, self.georeferenced = _affine_of(da)
            if "spatial_ref" in da.coords:
                self.spatial_ref = da.coords["spatial_ref"]
                self.crs_wkt = self.spatial_ref.attrs.get("crs_wkt") or None
            self.attrs = dict(da.attrs)
            if self.nb > 1 and "band" in da.coords:
                self.band_names = [int(b) if np.issubdtype(np.asarray(b).dtype, np.integer)
                                   else str(b) for b in np.asarray(da["band"].values)]
            else:
                self.band_names = list(range(1, self.nb + 1))
            if self.crs_wkt:
                self.georeferenced = True
        else:
            arr = np.asarray(image)
            if arr.dtype.kind not in "fiub":
                raise DataError(f"image must be numeric; got dtype {arr.dtype}")
            if arr.ndim == 2:
                arr = arr[None]
            if arr.ndim != 3:
                raise DataError(f"a raster needs shape (H, W) or (bands, H, W); got "
                                f"{arr.shape}")
            self.arr = arr
            self.nb, self.h, self.w = (int(v) for v in arr.shape)
            # pixel units as rasterio's identity transform puts them (and open_geotiff
            # for an image without georeferencing): pixel centres at x = col + 0.5
            self.affine = (1.0, 0.0, 0.5, 0.0, 1.0, 0.5)
            self.georeferenced = False
            self.band_names = list(range(1, self.nb + 1))
        if min(self.h, self.w) < 2:
            raise DataError(f"raster of shape {(self.h, self.w)} is too small to trace "
                            "(needs ≥ 2 × 2)")
        self.mask = None
        if mask is not None:
            m = np.asarray(mask).astype(bool)
            if m.shape != (self.h, self.w):
                raise DataError(f"mask has shape {m.shape}; the raster has shape "
                                f"{(self.h, self.w)}")
            self.mask = m
        self._tiles: OrderedDict = OrderedDict()
        self.tiles_read = 0

    # -- coordinates --------------------------------------------------------------
    def to_map(self, row, col):
        a, b, c, d, e, f = self.affine
        row = np.asarray(row, dtype=float)
        col = np.asarray(col, dtype=float)
        return c + a * col + b * row, f + d * col + e * row

    def to_index(self, x, y):
        a, b, c, d, e, f = self.affine
        det = a * e - b * d
        dx, dy = x - c, y - f
        col = (e * dx - b * dy) / det
        row = (-d * dx + a * dy) / det
        return row, col

    def fmt(self, v) -> str:
        """A map coordinate as fixed-point text to 1/100 of a pixel (no exponent: a
        UTM northing printed with 6 significant digits would lose 5-50 m)."""
        ps = self.pixel_size
        dec = 0 if not (math.isfinite(ps) and ps > 0) else \
            min(12, max(0, math.ceil(-math.log10(ps)) + 2))
        text = f"{float(v):.{dec}f}"
        if "." in text:
            text = text.rstrip("0").rstrip(".")
        return "0" if text in ("-0", "") else text

    def describe_xy(self, row, col) -> str:
        x, y = self.to_map(row, col)
        return f"x={self.fmt(x)}, y={self.fmt(y)}"

    def extent(self) -> str:
        """The raster's outer bounds (pixel edges, the seeds accepted) in map units."""
        lo_r, hi_r, lo_c, hi_c = -0.5, self.h - 0.5, -0.5, self.w - 0.5
        xs, ys = self.to_map([lo_r, lo_r, hi_r, hi_r], [lo_c, hi_c, lo_c, hi_c])
        return (f"x runs from {self.fmt(np.min(xs))} to {self.fmt(np.max(xs))}, "
                f"y from {self.fmt(np.min(ys))} to {self.fmt(np.max(ys))}")

    @property
    def pixel_size(self) -> float:
        a, b, _, d, e, _ = self.affine
        return float(math.sqrt(abs(a * e - b * d)))

    # -- pixels -------------------------------------------------------------------
    def _tile(self, ti: int, tj: int) -> np.ndarray:
        key = (ti, tj)
        t = self._tiles.get(key)
        if t is not None:
            self._tiles.move_to_end(key)
            return t
        r0, c0 = ti * TILE, tj * TILE
        r1, c1 = min(self.h, r0 + TILE), min(self.w, c0 + TILE)
        if self.da is not None:
            sub = self.da.isel(y=slice(r0, r1), x=slice(c0, c1)).values
        else:
            sub = self.arr[:, r0:r1, c0:c1]
        sub = np.asarray(sub, dtype=np.float64).reshape(self.nb, r1 - r0, c1 - c0)
        if self.mask is not None:
            sub = np.where(self.mask[r0:r1, c0:c1][None], np.nan, sub)
        self._tiles[key] = sub
        self.tiles_read += 1
        while len(self._tiles) > MAX_TILES:
            self._tiles.popitem(last=False)
        return sub

    def window(self, r0: int, r1: int, c0: int, c1: int) -> np.ndarray:
        """Pixels ``[r0:r1, c0:c1]`` of every band, shape (B, r1 - r0, c1 - c0), NaN
        outside the raster and on invalid pixels."""
        out = np.full((self.nb, r1 - r0, c1 - c0), np.nan)
        rr0, rr1 = max(0, r0), min(self.h, r1)
        cc0, cc1 = max(0, c0), min(self.w, c1)
        if rr1 <= rr0 or cc1 <= cc0:
            return out
        for ti in range(rr0 // TILE, (rr1 - 1) // TILE + 1):
            for tj in range(cc0 // TILE, (cc1 - 1) // TILE + 1):
                t = self._tile(ti, tj)
                a0, a1 = max(rr0, ti * TILE), min(rr1, ti * TILE + t.shape[1])
                b0, b1 = max(cc0, tj * TILE), min(cc1, tj * TILE + t.shape[2])
                out[:, a0 - r0:a1 - r0, b0 - c0:b1 - c0] = \
                    t[:, a0 - ti * TILE:a1 - ti * TILE, b0 - tj * TILE:b1 - tj * TILE]
        return out

    def sample(self, rows: np.ndarray, cols: np.ndarray) -> np.ndarray:
        """Bilinear samples of every band at fractional (row, col) positions, shape
        (B,) + rows.shape; NaN in a band where any of the four neighbours is invalid
        in it."""
        from scipy.ndimage import map_coordinates

        r0 = math.floor(np.nanmin(rows)) - 1
        r1 = math.floor(np.nanmax(rows)) + 3
        c0 = math.floor(np.nanmin(cols)) - 1
        c1 = math.floor(np.nanmax(cols)) + 3
        win = self.window(r0, r1, c0, c1)
        coords = np.stack([rows.ravel() - r0, cols.ravel() - c0])
        out = np.empty((self.nb, rows.size))
        for b in range(self.nb):
            out[b] = map_coordinates(win[b], coords, order=1, mode="constant", cval=np.nan,
                                     prefilter=False)
        return out.reshape((self.nb,) + rows.shape)


def _affine_of(da) -> tuple[tuple[float, ...], bool]:
    """Pixel-index -> map affine of a raster DataArray, and whether it looks
    georeferenced (not plain pixel numbers)."""
    if "xc" in da.coords and "yc" in da.coords and da["xc"].ndim == 2:
        xc = np.asarray(da["xc"].values, dtype=float)
        yc = np.asarray(da["yc"].values, dtype=float)
        a, b = xc[0, 1] - xc[0, 0], xc[1, 0] - xc[0, 0]
        d, e = yc[0, 1] - yc[0, 0], yc[1, 0] - yc[0, 0]
        return (a, b, xc[0, 0], d, e, yc[0, 0]), True
    xs = np.asarray(da["x"].values, dtype=float) if "x" in da.coords else None
    ys = np.asarray(da["y"].values, dtype=float) if "y" in da.coords else None
    if xs is None or ys is None:
        return (1.0, 0.0, 0.0, 0.0, 1.0, 0.0), False
    dx = float(xs[1] - xs[0]) if xs.size > 1 else 1.0
    dy = float(ys[1] - ys[0]) if ys.size > 1 else 1.0
    for c, step, name in ((xs, dx, "x"), (ys, dy, "y")):
        if c.size > 2 and not np.allclose(np.diff(c), step, rtol=1e-6,
                                          atol=1e-9 * max(1.0, abs(float(c[0])))):
            raise DataError(f"the raster's {name} coordinates are not regularly spaced; "
                            "free-direction tracing needs a regular grid")
    affine = (dx, 0.0, float(xs[0]), 0.0, dy, float(ys[0]))
    # plain pixel numbers (0, 1, 2 ... or the 0.5, 1.5 ... of a TIFF without
    # georeferencing) are not map coordinates
    georef = not (dx == 1.0 and dy == 1.0 and float(xs[0]) in (0.0, 0.5)
                  and float(ys[0]) in (0.0, 0.5))
    return affine, georef
