"""Traced raster curves as GIS vectors: GeoPackage and GeoJSON LineStrings.

Written with shapely geometries and ``pyogrio.raw.write`` (no geopandas), in the
raster's CRS, atomically. Needs the ``gis`` extra (``pip install horizon[gis]``).
"""

from __future__ import annotations

import json
import os
import warnings
from pathlib import Path
from typing import Any

import numpy as np

from horizon.errors import DataError, HorizonIOError

from ._util import atomic_write, check_target, display

__all__ = ["export_vector", "vector_table"]

_DRIVERS = {".gpkg": "GPKG", ".geojson": "GeoJSON", ".json": "GeoJSON"}

#: Per-vertex fields (name, source variable, dtype) written where the format allows.
_VERTEX_FIELDS = (
    ("vertex", None, np.int32),
    ("row", "row", np.float64),
    ("col", "col", np.float64),
    ("similarity", "similarity", np.float64),
    ("anchor_similarity", "anchor_similarity", np.float64),
    ("flags", "flags", np.int32),
    ("branch", "branch", np.int32),
)


def _as_dataset(result):
    if hasattr(result, "to_dataset") and type(result).__name__ != "Dataset":
        return result.to_dataset()
    if type(result).__name__ == "Dataset":
        return result
    raise DataError(f"export_vector needs a traced curve or its Dataset; got "
                    f"{type(result).__name__}")


def vector_table(result) -> dict[str, Any]:
    """The vertices, per-vertex attributes, CRS and metadata of a raster curve.

    ``result``: a :class:`~horizon.freecurve.FreeCurve`, a :class:`~horizon.Curve`
    traced in a raster, or the Dataset of either (with ``x`` and ``y`` over ``point``).

    Returns a dict: ``x``, ``y`` (M,), ``vertex`` (name -> (M,) array), ``crs`` (WKT or
    None), ``metadata`` (str -> str: parameters, stop reasons, scale, units, source).
    """
    ds = _as_dataset(result)
    if "x" not in ds.variables or "y" not in ds.variables or ds["x"].dims != ("point",) \
            or ds["y"].dims != ("point",):
        raise DataError("export_vector needs a curve with map coordinates x and y per "
                        "point (a curve traced in a raster); this one has "
                        f"{sorted(map(str, ds.variables))} — export seismic curves with "
                        "export_points")
    x = np.asarray(ds["x"].values, dtype=float)
    y = np.asarray(ds["y"].values, dtype=float)
    ok = np.isfinite(x) & np.isfinite(y)
    vertex: dict[str, np.ndarray] = {}
    for name, var, dtype in _VERTEX_FIELDS:
        if var is None:
            vertex[name] = np.arange(x.size, dtype=dtype)[ok]
        elif var in ds.variables:
            vertex[name] = np.asarray(ds[var].values).astype(dtype)[ok]
    if "row" not in vertex and "along_index" in ds.variables:
        # an along-axis curve: its index columns
        a = np.asarray(ds["along_index"].values, dtype=float)[ok]
        c = np.asarray(ds["across_index"].values, dtype=float)[ok]
        if ds.attrs.get("along_dim") == "y":
            vertex["row"], vertex["col"] = a, c
        else:
            vertex["row"], vertex["col"] = c, a
    crs = None
    if "spatial_ref" in ds.coords:
        crs = ds["spatial_ref"].attrs.get("crs_wkt") or None
    meta = {"software": str(ds.attrs.get("software", "horizon")),
            "kind": str(ds.attrs.get("kind", "curve"))}
    for key in ("params", "stop_reason", "stop_meanings", "scale", "units", "source",
                "seed_xy", "seed_index", "crs_note"):
        if key in ds.attrs:
            meta[key] = str(ds.attrs[key])
    if "info" in ds.attrs:
        try:
            info = json.loads(ds.attrs["info"])
            meta["params_source"] = str(info.get("params_source", ""))
        except (TypeError, ValueError):
            pass
    return {"x": x[ok], "y": y[ok], "vertex": vertex, "crs": crs, "metadata": meta}


def export_vector(result, path: str | os.PathLike, *, overwrite: bool = False,
                  layer: str = "curve") -> Path:
    """Write a raster curve as a GIS vector: GeoPackage (``.gpkg``) or GeoJSON
    (``.geojson``).

    The curve is one LineString in the raster's CRS (no CRS for a raster without one;
    its coordinates are then in pixel units, as the ``units`` field says). Its feature
    carries the number of points, the length (map units), the mean and minimum
    similarity, the stop reason of each end, the feature scale and the tracing
    parameters (JSON). A GeoPackage also gets a second layer ``<layer>_vertices`` of
    Points with per-vertex attributes (vertex number, row, col, similarity,
    anchor_similarity, flags, branch) and the metadata on both layers; a GeoJSON
    (one LineString feature; GeoJSON has no per-vertex attributes) carries the
    per-vertex similarity and flags as JSON lists in the feature's properties.
    Written atomically: a failed write leaves nothing at ``path``.

    Parameters
    ----------
    result : FreeCurve, Curve or xarray.Dataset
        A curve traced in a raster (or its Dataset).
    path : str or path-like
        Ends in ``.gpkg``, ``.geojson`` (or ``.json``).
    overwrite : bool
    layer : str
        Layer name (GeoPackage) of the line.

    Returns
    -------
    pathlib.Path
    """
    p = Path(path)
    driver = _DRIVERS.get(p.suffix.lower())
    if driver is None:
        raise HorizonIOError(f"{display(path)}: unknown vector format {p.suffix!r}; use "
                             ".gpkg (GeoPackage) or .geojson")
    try:
        import pyogrio
        import shapely
    except ImportError as exc:
        raise HorizonIOError(f"{display(path)}: writing vectors needs shapely and pyogrio "
                             "(pip install 'horizon[gis]')") from exc
    check_target(p, overwrite=overwrite)
    tab = vector_table(result)
    x, y = tab["x"], tab["y"]
    if x.size < 2:
        raise DataError(f"{display(path)}: the curve has {x.size} point(s) with map "
                        "coordinates; a LineString needs at least 2")
    line = shapely.LineString(np.column_stack([x, y]))
    v = tab["vertex"]
    meta = tab["metadata"]
    stop = json.loads(meta.get("stop_reason", "{}") or "{}")
    sim = v.get("similarity")
    props: dict[str, Any] = {
        "name": layer,
        "kind": meta.get("kind", "curve"),
        "n_points": np.int32(x.size),
        "length": float(line.length),
        "units": meta.get("units", ""),
        "mean_similarity": float(np.nanmean(sim)) if sim is not None else np.nan,
        "min_similarity": float(np.nanmin(sim)) if sim is not None else np.nan,
        "stop_forward": str(stop.get("forward", "")),
        "stop_backward": str(stop.get("backward", "")),
        "scale": meta.get("scale", ""),
        "params": meta.get("params", ""),
        "source": meta.get("source", ""),
    }
    if driver == "GeoJSON":
        for name in ("similarity", "flags"):
            if name in v:
                vals = v[name]
                props[name] = json.dumps([round(float(a), 4) if name == "similarity"
                                          else int(a) for a in vals])

    def fields_of(d: dict[str, Any]):
        names, arrays = [], []
        for k, val in d.items():
            names.append(k)
            if isinstance(val, str):
                arrays.append(np.array([val], dtype=object))
            else:
                arrays.append(np.array([val]))
        return names, arrays

    names, arrays = fields_of(props)
    crs = tab["crs"]

    def _write(tmp: Path) -> None:
        # GDAL wants the format's suffix: write beside the temp, then move onto it
        work = tmp.with_name(tmp.name + p.suffix.lower())
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", RuntimeWarning)
                pyogrio.raw.write(work, shapely.to_wkb(np.array([line])), arrays, names,
                                  driver=driver, layer=layer, geometry_type="LineString",
                                  crs=crs, layer_metadata=meta if driver == "GPKG" else None,
                                  dataset_metadata=meta if driver == "GPKG" else None)
                if driver == "GPKG" and v:
                    pts = shapely.to_wkb(shapely.points(np.column_stack([x, y])))
                    pyogrio.raw.write(work, pts, [np.ascontiguousarray(a) for a in v.values()],
                                      list(v), driver=driver, layer=f"{layer}_vertices",
                                      geometry_type="Point", crs=crs, append=True,
                                      layer_metadata=meta)
            os.replace(work, tmp)
        finally:
            for extra in (work, work.with_name(work.name + "-journal"),
                          work.with_name(work.name + "-wal"),
                          work.with_name(work.name + "-shm")):
                if extra.exists():
                    extra.unlink()

    atomic_write(p, _write, what=f"{driver} vector file")
    return p
