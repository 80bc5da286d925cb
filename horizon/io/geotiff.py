"""GeoTIFF rasters as :class:`xarray.DataArray` objects (rioxarray conventions).

Dims ``(y, x)`` (or ``(band, y, x)``) with map coordinates of pixel centres and a CF
``spatial_ref`` scalar coordinate carrying the CRS (``crs_wkt``, ``spatial_ref``) and
the GDAL ``GeoTransform``; the data variable's ``grid_mapping`` attribute names it.
"""

from __future__ import annotations

import math
import os
import warnings
from collections.abc import Sequence
from pathlib import Path

import numpy as np
import xarray as xr

from horizon import _names as N
from horizon.errors import HorizonIOError, ParameterError

from ._util import atomic_write, check_readable, display, write_bytes

__all__ = ["describe_geotiff", "open_geotiff"]

NO_CRS_NOTE = ("the raster has no CRS: x and y are in the raster's own units "
               "(pixel units when it has no geotransform either)")


def _rio_open(path):
    import rasterio

    check_readable(path, "GeoTIFF", min_size=8)
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", rasterio.errors.NotGeoreferencedWarning)
            return rasterio.open(os.fspath(path))
    except Exception as exc:
        raise HorizonIOError(f"{display(path)}: not a readable GeoTIFF or raster "
                             f"(GDAL: {exc}) — the file is corrupt, truncated or of "
                             "another format; expected a GeoTIFF (.tif)") from exc


def gdal_geotransform(t) -> str:
    """The GDAL GeoTransform string ``"c a b f d e"`` of an affine transform."""
    return " ".join(repr(float(v)) for v in (t.c, t.a, t.b, t.f, t.d, t.e))


def spatial_ref_coord(crs_wkt: str | None, transform=None) -> xr.Variable:
    """The CF ``spatial_ref`` scalar coordinate, as rioxarray writes it."""
    attrs = {}
    if crs_wkt:
        attrs["crs_wkt"] = crs_wkt
        attrs["spatial_ref"] = crs_wkt
    else:
        attrs["crs_note"] = NO_CRS_NOTE
    if transform is not None:
        attrs["GeoTransform"] = gdal_geotransform(transform)
    return xr.Variable((), np.int64(0), attrs)


def _out_dtype(dtype) -> np.dtype:
    dt = np.dtype(dtype)
    if dt == np.float64 or (dt.kind in "iu" and dt.itemsize >= 4):
        return np.dtype(np.float64)
    return np.dtype(np.float32)


def open_geotiff(path: str | os.PathLike, *, band: int | Sequence[int] = 1) -> xr.DataArray:
    """Read a GeoTIFF band (or bands) as a float DataArray with NaN for nodata.

    Parameters
    ----------
    path : str or path-like
    band : int or sequence of int
        1-based band number, or a list of them.

    Returns
    -------
    xarray.DataArray
        Named ``"data"``; float32 (float64 for 32/64-bit and float64 rasters);
        dims ``(y, x)`` of shape (height, width) for one band, ``(band, y, x)`` for a
        list. Coords ``x``, ``y``: map coordinates of pixel centres (1-D; for a
        rotated geotransform they are 2-D ``xc``, ``yc`` over (y, x) and ``x``, ``y``
        are pixel indices); ``spatial_ref``: scalar with attrs ``crs_wkt``,
        ``spatial_ref`` and ``GeoTransform`` (no CRS attrs, a ``crs_note`` instead,
        when the raster has none); ``band`` for a list. Nodata and masked pixels are
        NaN. Attrs: ``source``, ``nodata`` (the file's value or None), ``transform``
        (affine a, b, c, d, e, f), ``crs`` (WKT, or ``"none"``), ``crs_note`` (without
        CRS), ``dtype`` (of the file), ``grid_mapping`` = ``"spatial_ref"``.

    Raises
    ------
    HorizonIOError
        Missing, empty, corrupt or non-raster file.
    ParameterError
        ``band`` outside 1..count.
    """
    import rasterio

    src = _rio_open(path)
    try:
        many = not isinstance(band, (int, np.integer))
        bands = [int(b) for b in band] if many else [int(band)]
        bad = [b for b in bands if not 1 <= b <= src.count]
        if bad or not bands:
            raise ParameterError(f"band={band!r}: {display(path)} has bands 1..{src.count}; "
                                 "pass a 1-based band number or a list of them")
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", rasterio.errors.NotGeoreferencedWarning)
                raw = src.read(bands, masked=True)
        except Exception as exc:
            raise HorizonIOError(f"{display(path)}: reading the raster data failed "
                                 f"(GDAL: {exc}) — the file may be truncated or "
                                 "corrupt") from exc
        out_dt = _out_dtype(src.dtypes[bands[0] - 1])
        data = np.ma.filled(raw.astype(out_dt), np.nan)
        t = src.transform
        crs = src.crs
        nodata = src.nodata
        h, w = src.height, src.width
        dtype = src.dtypes[bands[0] - 1]
    finally:
        src.close()

    crs_wkt = crs.to_wkt() if crs else None
    coords: dict = {}
    cols, rows = np.arange(w) + 0.5, np.arange(h) + 0.5
    if t.b == 0 and t.d == 0:
        coords[N.X] = (N.X, t.c + t.a * cols, {"long_name": "x coordinate of pixel centre",
                                               "axis": "X"})
        coords[N.Y] = (N.Y, t.f + t.e * rows, {"long_name": "y coordinate of pixel centre",
                                               "axis": "Y"})
    else:
        cc, rr = np.meshgrid(cols, rows)
        coords[N.X] = (N.X, np.arange(w))
        coords[N.Y] = (N.Y, np.arange(h))
        coords["xc"] = ((N.Y, N.X), t.c + t.a * cc + t.b * rr)
        coords["yc"] = ((N.Y, N.X), t.f + t.d * cc + t.e * rr)
    if crs is not None:
        for c in (N.X, N.Y):
            if c in coords and len(coords[c]) == 3:
                units = crs.linear_units if crs.is_projected else "degrees"
                coords[c][2]["units"] = units
    coords[N.SPATIAL_REF] = spatial_ref_coord(crs_wkt, t)
    attrs = {
        N.SOURCE: os.path.abspath(os.fspath(path)),
        "nodata": None if nodata is None else float(nodata),
        "transform": [float(v) for v in (t.a, t.b, t.c, t.d, t.e, t.f)],
        "crs": crs_wkt if crs_wkt else "none",
        "dtype": str(dtype),
        "grid_mapping": N.SPATIAL_REF,
    }
    if not crs_wkt:
        attrs["crs_note"] = NO_CRS_NOTE
    if many:
        coords[N.BAND] = (N.BAND, np.array(bands, dtype=np.int64))
        dims = (N.BAND, N.Y, N.X)
    else:
        data = data[0]
        dims = (N.Y, N.X)
        attrs["band"] = bands[0]
    return xr.DataArray(data, dims=dims, coords=coords, name=N.DATA_VAR, attrs=attrs)


def describe_geotiff(path, *, max_pixels: int = 1_000_000) -> dict:
    """Size, bands, bounds, CRS, nodata and the value range of a raster.

    The value range is computed on a decimated read of at most ``max_pixels``
    pixels per band, so it is cheap (and approximate) for big rasters.
    """
    src = _rio_open(path)
    try:
        f = max(1, math.ceil(math.sqrt(src.width * src.height / max_pixels)))
        shape = (src.count, math.ceil(src.height / f), math.ceil(src.width / f))
        try:
            v = src.read(out_shape=shape, masked=True).astype(float)
        except Exception as exc:
            raise HorizonIOError(f"{display(path)}: reading the raster data failed "
                                 f"(GDAL: {exc})") from exc
        v = np.ma.filled(v, np.nan)
        fin = v[np.isfinite(v)]
        b = src.bounds
        crs = src.crs
        return {
            "path": display(path),
            "format": "geotiff",
            "dims": {N.BAND: src.count, N.Y: src.height, N.X: src.width},
            "dtype": src.dtypes[0],
            "x": {"min": float(min(b.left, b.right)), "max": float(max(b.left, b.right))},
            "y": {"min": float(min(b.bottom, b.top)), "max": float(max(b.bottom, b.top))},
            "res": [float(abs(r)) for r in src.res],
            "crs": crs.to_string() if crs else None,
            "nodata": src.nodata,
            "value_range": ({"min": float(fin.min()), "max": float(fin.max()),
                             "decimation": f} if fin.size else None),
        }
    finally:
        src.close()


def write_geotiff(path: Path, data: np.ndarray, *, transform=None, crs_wkt=None,
                  nodata: float = -9999.0, tags: dict | None = None) -> None:
    """Write a 2-D float32 GeoTIFF atomically (NaN -> ``nodata``)."""
    import rasterio
    from rasterio.crs import CRS

    arr = np.asarray(data, dtype=np.float32)
    arr = np.where(np.isfinite(arr), arr, np.float32(nodata)).astype(np.float32)
    crs = CRS.from_wkt(crs_wkt) if crs_wkt else None

    def _write(tmp: Path) -> None:
        kw = {"driver": "GTiff", "width": arr.shape[1], "height": arr.shape[0], "count": 1,
                  "dtype": "float32", "nodata": nodata}
        if transform is not None:
            kw["transform"] = transform
        if crs is not None:
            kw["crs"] = crs
        from rasterio.io import MemoryFile

        # encoded in memory (GDAL's /vsimem/), then written with plain checked writes:
        # GDAL writing to disk only prints "File too large" / "No space left" and
        # leaves a truncated file that looks finished
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", rasterio.errors.NotGeoreferencedWarning)
            with MemoryFile() as mem:
                with mem.open(**kw) as dst:
                    dst.write(arr, 1)
                    if tags:
                        dst.update_tags(**{k: str(v) for k, v in tags.items()})
                encoded = mem.read()
        write_bytes(tmp, encoded)

    atomic_write(Path(path), _write, what="GeoTIFF")
