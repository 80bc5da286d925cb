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

__all__ = ["describe_geotiff", "open_geotiff", "parse_bands", "sniff_raster_kind"]

NO_CRS_NOTE = ("the raster has no CRS: x and y are in the raster's own units "
               "(pixel units when it has no geotransform either)")


#: Leading bytes of formats a file named .tif may really be (checked by content).
_MAGIC = (
    (b"II*\x00", "tiff"), (b"MM\x00*", "tiff"), (b"II+\x00", "tiff"), (b"MM\x00+", "tiff"),
    (b"\x89PNG\r\n\x1a\n", "PNG"), (b"\xff\xd8\xff", "JPEG"), (b"GIF8", "GIF"),
    (b"BM", "BMP"), (b"%PDF", "PDF"), (b"\x00\x00\x00\x0cjP  ", "JPEG 2000"),
    (b"CDF\x01", "NetCDF"), (b"CDF\x02", "NetCDF"), (b"\x89HDF", "HDF5/NetCDF-4"),
    (b"PK\x03\x04", "ZIP"),
)
_TIFF_SUFFIXES = (".tif", ".tiff", ".gtiff", ".gtif")


def sniff_raster_kind(path) -> str | None:
    """The file's kind from its first bytes: ``"tiff"``, ``"PNG"``, ``"JPEG"``, ... or
    None when not recognised (GDAL may still read it)."""
    with open(path, "rb") as fh:
        head = fh.read(16)
    for magic, kind in _MAGIC:
        if head.startswith(magic):
            return kind
    return None


def _rio_open(path):
    import rasterio

    check_readable(path, "GeoTIFF", min_size=8)
    if Path(path).suffix.lower() in _TIFF_SUFFIXES:
        # a file named .tif must be a TIFF: GDAL would open a renamed PNG or JPEG
        # silently (without georeferencing), and the user would trace the wrong thing
        kind = sniff_raster_kind(path)
        if kind is not None and kind != "tiff":
            raise HorizonIOError(
                f"{display(path)}: is a {kind} file named like a GeoTIFF (its content is "
                f"not TIFF) — convert it (gdal_translate -of GTiff) or give it its real "
                f"suffix")
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", rasterio.errors.NotGeoreferencedWarning)
            return rasterio.open(os.fspath(path))
    except Exception as exc:
        raise HorizonIOError(f"{display(path)}: not a readable GeoTIFF or raster "
                             f"(GDAL: {exc}) — the file is corrupt, truncated or of "
                             "another format; expected a GeoTIFF (.tif) or another "
                             "raster GDAL reads (.png, .jpg, .jp2, ...)") from exc


def gdal_geotransform(t) -> str:
    """The GDAL GeoTransform string ``"c a b f d e"`` of an affine transform."""
    return " ".join(repr(float(v)) for v in (t.c, t.a, t.b, t.f, t.d, t.e))


def spatial_ref_coord(crs_wkt: str | None, transform=None) -> xr.Variable:
    """The CF ``spatial_ref`` scalar coordinate, as rioxarray writes it."""
    attrs = {}
    if crs_wkt:
        attrs.update(cf_grid_mapping(crs_wkt))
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


def parse_bands(band, count: int, path=None) -> tuple[list[int], bool]:
    """Validated 1-based band numbers from ``band``, and whether a list was asked for.

    ``band`` is an int, a sequence of ints, ``"all"``, or a string of numbers such as
    ``"1"`` or ``"1,2,3"`` (as typed on a command line); ``count`` the raster's bands.
    """
    where = f"{display(path)} has bands 1..{count}" if path is not None else \
        f"the raster has bands 1..{count}"
    many = True
    if isinstance(band, str):
        text = band.strip().lower()
        if text == "all":
            return list(range(1, count + 1)), True
        parts = [t for t in text.replace(" ", ",").split(",") if t]
        if not parts or not all(t.lstrip("+").isdigit() for t in parts):
            raise ParameterError(f"band={band!r} is not a band number: {where}; pass a "
                                 "1-based number, a list of them, or 'all'")
        many = len(parts) > 1
        bands = [int(t) for t in parts]
    elif isinstance(band, bool):
        raise ParameterError(f"band={band!r} is not a band number: {where}")
    elif isinstance(band, (int, np.integer)):
        bands, many = [int(band)], False
    else:
        try:
            bands = [int(b) for b in band]
        except (TypeError, ValueError):
            raise ParameterError(f"band={band!r} is not a band number or a list of them: "
                                 f"{where}") from None
        if any(isinstance(b, (bool, str)) or (isinstance(b, float) and not b.is_integer())
               for b in band):
            raise ParameterError(f"band={band!r}: band numbers must be integers; {where}")
    bad = [b for b in bands if not 1 <= b <= count]
    if bad or not bands:
        raise ParameterError(f"band={band!r}: {where}; pass a 1-based band number or a "
                             "list of them")
    return bands, many


class _RasterioArray(xr.backends.BackendArray):
    """Lazily indexed raster bands: a slice of the DataArray reads only its window."""

    def __init__(self, path: str, bands: list[int], shape: tuple[int, ...], dtype,
                 squeeze: bool) -> None:
        self.path = path
        self.bands = bands
        self.shape = shape
        self.dtype = np.dtype(dtype)
        self.squeeze = squeeze

    def __getitem__(self, key):
        from xarray.core import indexing

        return indexing.explicit_indexing_adapter(
            key, self.shape, indexing.IndexingSupport.BASIC, self._read)

    def _read(self, key):
        import rasterio
        from rasterio.windows import Window

        key = tuple(key)
        if self.squeeze:
            key = (slice(None),) + key
        bkey, rkey, ckey = key
        bands = list(np.asarray(self.bands)[bkey]) if isinstance(bkey, slice) else \
            [self.bands[bkey]]

        def rng(k, n):
            if isinstance(k, slice):
                start, stop, step = k.indices(n)
                return start, max(stop, start), step, False
            return int(k), int(k) + 1, 1, True

        r0, r1, rs, rdrop = rng(rkey, self.shape[-2])
        c0, c1, cs, cdrop = rng(ckey, self.shape[-1])
        if r1 <= r0 or c1 <= c0 or not bands:
            out = np.zeros((len(bands), max(0, r1 - r0), max(0, c1 - c0)), self.dtype)
        else:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", rasterio.errors.NotGeoreferencedWarning)
                with rasterio.open(self.path) as src:
                    raw = src.read([int(b) for b in bands], masked=True,
                                   window=Window(c0, r0, c1 - c0, r1 - r0))
            out = np.ma.filled(raw.astype(self.dtype), np.nan)[:, ::rs, ::cs]
        if rdrop:
            out = out[:, 0]
        if cdrop:
            out = out[..., 0]
        if not isinstance(bkey, slice) or self.squeeze:
            out = out[0]
        return out


def cf_grid_mapping(crs_wkt: str | None) -> dict:
    """CF grid-mapping attributes of a CRS (pyproj's ``CRS.to_cf()``: ``crs_wkt``,
    ``grid_mapping_name``, the projection parameters) plus ``epsg_code``
    (``"EPSG:32618"``) when the CRS has one; {} without a CRS."""
    if not crs_wkt:
        return {}
    try:
        import pyproj
    except ImportError:  # the gis extra is not installed: rasterio still knows the EPSG
        from rasterio.crs import CRS

        code = CRS.from_wkt(crs_wkt).to_epsg()
        return {"epsg_code": f"EPSG:{code}"} if code else {}
    crs = pyproj.CRS.from_wkt(crs_wkt)
    out = {}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        for k, v in crs.to_cf().items():
            out[k] = v
    code = crs.to_epsg()
    if code:
        out["epsg_code"] = f"EPSG:{code}"
    return out


def open_geotiff(path: str | os.PathLike, *, band: int | Sequence[int] | str = 1,
                 lazy: bool = False) -> xr.DataArray:
    """Read a GeoTIFF band (or bands) as a float DataArray with NaN for nodata.

    Parameters
    ----------
    path : str or path-like
    band : int, sequence of int or str
        1-based band number, or a list of them, or ``"all"``; a string of numbers
        (``"1"``, ``"1,2,3"``) is read as those numbers.
    lazy : bool
        If True, the pixels are not read now: the DataArray is lazily indexed, and a
        slice of it (``da.isel(y=slice(...), x=slice(...))``) reads only that window
        from the file. :func:`horizon.trace_curve` traces such rasters window by window
        around the advancing curve, so a raster larger than memory can be traced.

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
        ``band`` outside 1..count, or not a band number.
    """
    import rasterio

    src = _rio_open(path)
    try:
        bands, many = parse_bands(band, src.count, path)
        out_dt = _out_dtype(src.dtypes[bands[0] - 1])
        if lazy:
            from xarray.core import indexing

            shape = (len(bands), src.height, src.width) if many else (src.height, src.width)
            data = indexing.LazilyIndexedArray(_RasterioArray(
                os.path.abspath(os.fspath(path)), bands, shape, out_dt, squeeze=not many))
        else:
            try:
                with warnings.catch_warnings():
                    warnings.simplefilter("ignore", rasterio.errors.NotGeoreferencedWarning)
                    raw = src.read(bands, masked=True)
            except Exception as exc:
                raise HorizonIOError(f"{display(path)}: reading the raster data failed "
                                     f"(GDAL: {exc}) — the file may be truncated or "
                                     "corrupt") from exc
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
        if not lazy:
            data = data[0]
        dims = (N.Y, N.X)
        attrs["band"] = bands[0]
    if lazy:
        data = xr.Variable(dims, data)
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
            "driver": src.driver,  # GTiff, PNG, JPEG, JP2OpenJPEG, ...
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
