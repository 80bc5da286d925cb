"""``horizon.io.open`` and ``horizon.io.describe``: dispatch on the file suffix."""

from __future__ import annotations

import os
from pathlib import Path

import xarray as xr

from horizon.errors import HorizonIOError

__all__ = ["describe", "open"]

SEGY_SUFFIXES = (".sgy", ".segy")
GEOTIFF_SUFFIXES = (".tif", ".tiff")
STORE_SUFFIXES = (".nc", ".zarr")


def _kind(path) -> str:
    suf = Path(path).suffix.lower()
    if suf in SEGY_SUFFIXES:
        return "segy"
    if suf in GEOTIFF_SUFFIXES:
        return "geotiff"
    if suf in STORE_SUFFIXES:
        return "store"
    raise HorizonIOError(f"{os.fspath(path)}: unknown file type {suf or '(no suffix)'!r} — "
                         "expected .sgy/.segy (SEG-Y), .tif/.tiff (GeoTIFF) or .nc/.zarr "
                         "(a store written by horizon.io.write); call open_segy or "
                         "open_geotiff directly for other names")


def open(path: str | os.PathLike, **kwargs) -> xr.DataArray | xr.Dataset:
    """Open a file by its suffix.

    ``.sgy`` / ``.segy`` -> :func:`open_segy` (DataArray), ``.tif`` / ``.tiff`` ->
    :func:`open_geotiff` (DataArray), ``.nc`` / ``.zarr`` -> :func:`read` (Dataset).
    Keyword arguments go to that function.
    """
    kind = _kind(path)
    if kind == "segy":
        from .segy import open_segy

        return open_segy(path, **kwargs)
    if kind == "geotiff":
        from .geotiff import open_geotiff

        return open_geotiff(path, **kwargs)
    from .store import read

    return read(path, **kwargs)


def describe(path: str | os.PathLike, **kwargs) -> dict:
    """A small JSON-safe dict describing a file (for ``horizon info FILE``).

    Keys include ``path``, ``format`` ("segy", "geotiff" or "store"), ``dims``
    (name -> length), coordinate ranges (``{"min", "max", ...}`` per axis), ``crs``
    (string or None) and ``value_range`` (``{"min", "max"}``, from a sample of
    traces or a decimated read, so cheap on big files).
    """
    import numpy as np

    kind = _kind(path)
    if kind == "segy":
        from .segy import describe_segy

        return describe_segy(path, **kwargs)
    if kind == "geotiff":
        from .geotiff import describe_geotiff

        return describe_geotiff(path, **kwargs)
    from .store import read

    ds = read(path)
    try:
        out = {"path": os.fspath(path), "format": "store",
               "dims": {str(k): int(v) for k, v in ds.sizes.items()},
               "variables": sorted(map(str, ds.data_vars)), "crs": None}
        if "spatial_ref" in ds.coords:
            out["crs"] = ds["spatial_ref"].attrs.get("crs_wkt")
        for d in ds.dims:
            if d in ds.coords and ds[d].size and np.issubdtype(ds[d].dtype, np.number):
                c = ds[d].values
                out[str(d)] = {"min": float(c.min()), "max": float(c.max())}
        return out
    finally:
        ds.close()
