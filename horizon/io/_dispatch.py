"""``horizon.io.open`` and ``horizon.io.describe``: dispatch on the file suffix."""

from __future__ import annotations

import os
from pathlib import Path
from typing import TYPE_CHECKING

from horizon.errors import HorizonIOError

if TYPE_CHECKING:  # light at import: the command line reads the suffix tables
    import xarray as xr

__all__ = ["describe", "open"]

SEGY_SUFFIXES = (".sgy", ".segy")
GEOTIFF_SUFFIXES = (".tif", ".tiff")
#: Every raster suffix routed to :func:`open_geotiff` (GDAL via rasterio reads them;
#: an image without a geotransform is in pixel units): GeoTIFF, PNG, JPEG, JPEG 2000,
#: GIF, BMP, WebP, Erdas Imagine, VRT.
RASTER_SUFFIXES = GEOTIFF_SUFFIXES + (".gtif", ".gtiff", ".png", ".jpg", ".jpeg", ".jp2",
                                      ".j2k", ".gif", ".bmp", ".webp", ".img", ".vrt")
#: Vector results (:func:`export_vector`), described by :func:`describe`.
VECTOR_SUFFIXES = (".gpkg", ".geojson", ".json")
STORE_SUFFIXES = (".nc", ".zarr")
MDIO_SUFFIXES = (".mdio",)


def _kind(path) -> str:
    suf = Path(path).suffix.lower()
    if suf in SEGY_SUFFIXES:
        return "segy"
    if suf in RASTER_SUFFIXES:
        return "geotiff"
    if suf in VECTOR_SUFFIXES:
        return "vector"
    if suf in MDIO_SUFFIXES:
        return "seismic-zarr"
    if suf in STORE_SUFFIXES:
        if suf == ".zarr":
            from .mdio import is_seismic_store

            if is_seismic_store(path):
                return "seismic-zarr"
        return "store"
    raise HorizonIOError(f"{os.fspath(path)}: unknown file type {suf or '(no suffix)'!r} — "
                         "expected .sgy/.segy (SEG-Y), a raster (.tif/.tiff GeoTIFF, "
                         ".png, .jpg, .jp2, ...), .gpkg/.geojson (a traced curve), .mdio "
                         "(MDIO) or .nc/.zarr (a seismic Zarr volume or a store written by "
                         "horizon.io.write); call open_segy or "
                         "open_geotiff directly for other names")


def open(path: str | os.PathLike, **kwargs) -> xr.DataArray | xr.Dataset:
    """Open a file by its suffix.

    ``.sgy`` / ``.segy`` -> :func:`open_segy` (DataArray), rasters (``.tif``,
    ``.tiff``, ``.png``, ``.jpg``, ``.jp2``, ... see ``RASTER_SUFFIXES``) ->
    :func:`open_geotiff` (DataArray; pixel units without a geotransform), ``.mdio`` and a ``.zarr`` holding a 3-D seismic
    variable -> :func:`open_seismic_zarr` (lazy DataArray, dims ``iline, xline,
    twt|depth``), other ``.nc`` / ``.zarr`` -> :func:`read` (Dataset). Keyword arguments
    go to that function.

    Parameters
    ----------
    path : str or path
        The file (or ``.zarr`` / ``.mdio`` folder).
    **kwargs
        Passed to the reader chosen.

    Returns
    -------
    xarray.DataArray or xarray.Dataset
        As returned by that reader.

    Raises
    ------
    HorizonIOError
        When the file cannot be read (raised by the reader chosen).
    """
    kind = _kind(path)
    if kind == "vector":
        raise HorizonIOError(f"{os.fspath(path)}: is a vector file (a traced curve), not "
                             "data to open; describe it with horizon.io.describe (horizon "
                             "info), read it with pyogrio or geopandas")
    if kind == "seismic-zarr":
        from .mdio import open_seismic_zarr

        return open_seismic_zarr(path, **kwargs)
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

    A ``.gpkg`` / ``.geojson`` curve is described by :func:`describe_vector` (layers,
    feature counts, CRS, the curve's attributes and parameters). Otherwise keys
    include ``path``, ``format`` ("segy", "geotiff" or "store"), ``dims``
    (name -> length), coordinate ranges (``{"min", "max", ...}`` per axis), ``crs``
    (string or None) and ``value_range`` (``{"min", "max"}``, from a sample of
    traces or a decimated read, so cheap on big files).

    Parameters
    ----------
    path : str or path
        The file.
    **kwargs
        Passed to the reader (e.g. ``iline=``, ``xline=`` byte positions for SEG-Y).

    Returns
    -------
    dict
        The description, JSON-safe.
    """
    import numpy as np

    kind = _kind(path)
    if kind == "segy":
        from .segy import describe_segy

        return describe_segy(path, **kwargs)
    if kind == "geotiff":
        from .geotiff import describe_geotiff

        return describe_geotiff(path, **kwargs)
    if kind == "vector":
        from .vector import describe_vector

        return describe_vector(path)
    if kind == "seismic-zarr":
        from .mdio import open_seismic_zarr

        da = open_seismic_zarr(path, **kwargs)
        out = {"path": os.fspath(path), "format": da.attrs.get("format", "zarr"),
               "dims": {str(k): int(v) for k, v in da.sizes.items()},
               "chunks": {str(d): int(c[0]) for d, c in zip(da.dims, da.chunks or (),
                                                            strict=False)},
               "crs": None}
        for d in da.dims:
            if d in da.coords and da[d].size:
                c = da[d].values
                out[str(d)] = {"min": float(c.min()), "max": float(c.max())}
        mid = da.isel({da.dims[0]: da.sizes[da.dims[0]] // 2}).values
        fin = mid[np.isfinite(mid)]
        out["value_range"] = ({"min": float(fin.min()), "max": float(fin.max()),
                               "from": "the middle inline"} if fin.size else None)
        return out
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
