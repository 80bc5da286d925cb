"""Reading and writing: SEG-Y, GeoTIFF, NetCDF / Zarr, and interpreter exports.

Readers return :class:`xarray.DataArray` objects with segysak / rioxarray names
(dims ``iline``, ``xline``, ``twt`` or ``depth``, ``cdp`` for 2-D lines; ``y``, ``x``
for rasters; coords ``cdp_x``, ``cdp_y``, ``spatial_ref``). Every file failure is a
:class:`horizon.errors.HorizonIOError` (also an ``OSError``) naming the file, what was
wrong and what would be right. Writers are atomic.

Functions
---------
open_segy(path, *, iline=None, xline=None, endian="auto", offset=None, ...) -> DataArray (lazy)
open_geotiff(path, *, band=1) -> DataArray
open_seismic_zarr(path, *, var=None) -> DataArray   (MDIO / Zarr, lazy, chunked)
convert(src.sgy, dst.mdio|dst.zarr) -> Path    (SEG-Y to MDIO / Zarr, atomic)
open(path, **kw) -> DataArray | Dataset        (by suffix)
describe(path) -> dict                         (geometry, ranges, CRS, value range)
write(dataset, path, *, overwrite=False) -> Path    (.nc or .zarr)
read(path) -> Dataset
export_points(dataset, path, ...) -> Path      (ASCII ``inline xline x y twt``)
export_geotiff(dataset, path, var="twt", ...) -> Path
export_surface(result, path, format=None, ...) -> Path  (IRAP, ZMAP, points, GeoTIFF, ...)
open_surface(path, volume=None, ...) -> DataArray     (IRAP, ZMAP, points, .nc/.zarr)
export_vector(curve, path, ...) -> Path       (GeoPackage / GeoJSON LineString)
describe_vector(path) -> dict                  (layers, CRS, a curve's attributes)
provenance(**items) -> dict

The submodules (and xarray, segyio, rasterio) are imported on first use, so
``import horizon.io`` costs nothing.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING

__all__ = [
    "convert",
    "describe",
    "describe_vector",
    "export_geotiff",
    "export_points",
    "export_surface",
    "export_vector",
    "open",
    "open_geotiff",
    "open_segy",
    "open_seismic_zarr",
    "open_surface",
    "provenance",
    "read",
    "write",
]

_WHERE = {
    "open_segy": ".segy",
    "open_seismic_zarr": ".mdio",
    "convert": ".mdio",
    "open_geotiff": ".geotiff",
    "open": "._dispatch",
    "describe": "._dispatch",
    "write": ".store",
    "read": ".store",
    "provenance": ".store",
    "export_points": ".export",
    "export_geotiff": ".export",
    "export_surface": ".grids",
    "open_surface": ".grids",
    "export_vector": ".vector",
    "describe_vector": ".vector",
}

if TYPE_CHECKING:  # pragma: no cover - for type checkers and IDEs
    from ._dispatch import describe, open
    from .export import export_geotiff, export_points
    from .geotiff import open_geotiff
    from .grids import export_surface, open_surface
    from .mdio import convert, open_seismic_zarr
    from .segy import open_segy
    from .store import provenance, read, write
    from .vector import describe_vector, export_vector


def __getattr__(name: str):
    if name in _WHERE:
        value = getattr(importlib.import_module(_WHERE[name], __name__), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__():
    return sorted(list(globals()) + __all__)
