"""Traced raster curves as GIS vectors: GeoPackage and GeoJSON LineStrings.

Written with shapely geometries and ``pyogrio.raw.write`` (no geopandas), atomically:
GeoPackage in the raster's CRS, GeoJSON as RFC 7946 (WGS 84 longitude/latitude,
reprojected with pyproj) unless the raster's CRS is asked for. Needs the ``gis`` extra
(``pip install horizon[gis]``). :func:`describe_vector` describes such a file
(``horizon info``).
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

__all__ = ["describe_vector", "export_vector", "vector_table"]

_DRIVERS = {".gpkg": "GPKG", ".geojson": "GeoJSON", ".json": "GeoJSON"}

#: What the metadata says of a curve without a CRS (a raster without georeferencing).
PIXEL_UNITS = ("pixel units (the raster is not georeferenced): x = column + 0.5, "
               "y = row + 0.5, rasterio's identity transform; y grows downwards")

#: Decimal degrees written in RFC 7946 GeoJSON (1e-8 deg ~ 1 mm).
_GEOJSON_DECIMALS = 8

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
    if crs is None:
        meta["source_crs"] = PIXEL_UNITS if meta.get("units") in (None, "pixels") else \
            "none (the raster has no CRS)"
        meta.setdefault("units", "pixels")
    else:
        meta["source_crs"] = _crs_name(crs)
    if "info" in ds.attrs:
        try:
            info = json.loads(ds.attrs["info"])
            meta["params_source"] = str(info.get("params_source", ""))
        except (TypeError, ValueError):
            pass
    return {"x": x[ok], "y": y[ok], "vertex": vertex, "crs": crs, "metadata": meta}


def _crs_name(wkt: str) -> str:
    """``"EPSG:32637"`` when the WKT has an authority code, else the CRS's name."""
    try:
        from pyproj import CRS

        c = CRS.from_user_input(wkt)
        auth = c.to_authority(min_confidence=90)
        return ":".join(auth) if auth else str(c.name)
    except Exception:  # noqa: BLE001 - a name for the metadata only
        return "custom"


def _to_wgs84(x: np.ndarray, y: np.ndarray, crs_wkt: str, path) -> tuple:
    """Longitude and latitude (degrees, WGS 84) of map coordinates in ``crs_wkt``."""
    from pyproj import CRS, Transformer

    try:
        tr = Transformer.from_crs(CRS.from_user_input(crs_wkt), CRS.from_epsg(4326),
                                  always_xy=True)
        lon, lat = tr.transform(x, y)
    except Exception as exc:  # pyproj's errors vary by version
        raise HorizonIOError(f"{display(path)}: the curve's CRS cannot be reprojected to "
                             f"WGS 84 for RFC 7946 GeoJSON ({exc}); write .gpkg, or pass "
                             "geojson_crs='raster' (--geojson-crs raster)") from exc
    lon, lat = np.asarray(lon, float), np.asarray(lat, float)
    if not (np.all(np.isfinite(lon)) and np.all(np.isfinite(lat))):
        raise HorizonIOError(f"{display(path)}: reprojecting the curve to WGS 84 gave "
                             "non-finite coordinates; write .gpkg, or pass "
                             "geojson_crs='raster' (--geojson-crs raster)")
    return lon, lat


def _vector_libs(path):
    """``(pyogrio, shapely)``, or a one-line error naming ``path`` and the extra to
    install.

    Parameters
    ----------
    path : str or path-like
        The file being written (for the message).

    Returns
    -------
    tuple of modules
    """
    try:
        import pyogrio
        import shapely
    except ImportError as exc:
        raise HorizonIOError(f"{display(path)}: writing vectors needs shapely and pyogrio "
                             "(pip install 'horizon[gis]')") from exc
    return pyogrio, shapely


def _line_geometry(tab: dict[str, Any], driver: str, geojson_crs: str, path):
    """The line as written: in the raster's CRS, or for an RFC 7946 GeoJSON reprojected
    to WGS 84 longitude/latitude (:func:`_to_wgs84`).

    Parameters
    ----------
    tab : dict
        :func:`vector_table` of the curve.
    driver : {"GPKG", "GeoJSON"}
    geojson_crs : {"wgs84", "raster"}
    path : str or path-like
        The file being written (for messages).

    Returns
    -------
    geom : shapely.LineString
        In the written CRS.
    crs : str or None
        The written CRS (WKT, ``"EPSG:4326"``, or None without one).
    layer_options : dict or None
        GDAL layer creation options (RFC 7946 GeoJSON only).
    """
    import shapely

    x, y = tab["x"], tab["y"]
    crs = tab["crs"]
    layer_options = None
    gx, gy = x, y
    if driver == "GeoJSON" and crs is not None and geojson_crs == "wgs84":
        gx, gy = _to_wgs84(x, y, crs, path)
        crs = "EPSG:4326"
        layer_options = {"RFC7946": "YES", "COORDINATE_PRECISION": str(_GEOJSON_DECIMALS)}
    return shapely.LineString(np.column_stack([gx, gy])), crs, layer_options


def _line_properties(tab: dict[str, Any], layer: str, length: float, driver: str,
                     reprojected: bool) -> dict[str, Any]:
    """The attributes of the line feature: points, length, similarity, stop reasons,
    scale, parameters and CRS notes from the curve's metadata; for a GeoJSON also the
    per-vertex similarity and flags as JSON lists.

    Parameters
    ----------
    tab : dict
        :func:`vector_table` of the curve.
    layer : str
        Layer name (the feature's ``name``).
    length : float
        Length of the line in map units (of the raster's CRS).
    driver : {"GPKG", "GeoJSON"}
    reprojected : bool
        The coordinates were reprojected to WGS 84 (RFC 7946): say so.

    Returns
    -------
    dict
        Field name -> value (str, float or int).
    """
    v = tab["vertex"]
    meta = tab["metadata"]
    stop = json.loads(meta.get("stop_reason", "{}") or "{}")
    sim = v.get("similarity")
    props: dict[str, Any] = {
        "name": layer,
        "kind": meta.get("kind", "curve"),
        "n_points": np.int32(tab["x"].size),
        "length": length,
        "units": meta.get("units", ""),
        "mean_similarity": float(np.nanmean(sim)) if sim is not None else np.nan,
        "min_similarity": float(np.nanmin(sim)) if sim is not None else np.nan,
        "stop_forward": str(stop.get("forward", "")),
        "stop_backward": str(stop.get("backward", "")),
        "scale": meta.get("scale", ""),
        "params": meta.get("params", ""),
        "source": meta.get("source", ""),
        "source_crs": meta.get("source_crs", ""),
    }
    if reprojected:
        props["coordinates"] = ("WGS 84 longitude/latitude (RFC 7946), reprojected from "
                                "source_crs; length in its units")
    if driver == "GeoJSON":
        for name in ("similarity", "flags"):
            if name in v:
                vals = v[name]
                props[name] = json.dumps([round(float(a), 4) if name == "similarity"
                                          else int(a) for a in vals])
    return props


def _fields_of(props: dict[str, Any]) -> tuple[list[str], list[np.ndarray]]:
    """One feature's attributes as pyogrio's field names and one-element arrays
    (strings as object arrays).

    Parameters
    ----------
    props : dict
        Field name -> value.

    Returns
    -------
    names : list of str
    arrays : list of ndarray (1,)
    """
    names, arrays = [], []
    for k, val in props.items():
        names.append(k)
        if isinstance(val, str):
            arrays.append(np.array([val], dtype=object))
        else:
            arrays.append(np.array([val]))
    return names, arrays


def _write_gpkg(work: Path, layer: str, geom, fields, crs, tab: dict[str, Any]) -> None:
    """Write a GeoPackage: the line layer, then ``<layer>_vertices`` (Points with the
    per-vertex attributes), the metadata on both layers and the dataset.

    Parameters
    ----------
    work : pathlib.Path
        The file written (ends in ``.gpkg``).
    layer : str
    geom : shapely.LineString
        In the raster's CRS.
    fields : (names, arrays)
        :func:`_fields_of` the line's properties.
    crs : str or None
    tab : dict
        :func:`vector_table` of the curve (vertices, metadata).
    """
    import pyogrio
    import shapely

    names, arrays = fields
    meta, v = tab["metadata"], tab["vertex"]
    pyogrio.raw.write(work, shapely.to_wkb(np.array([geom])), arrays, names,
                      driver="GPKG", layer=layer, geometry_type="LineString",
                      crs=crs, layer_metadata=meta, dataset_metadata=meta,
                      layer_options=None)
    if v:
        pts = shapely.to_wkb(shapely.points(np.column_stack([tab["x"], tab["y"]])))
        pyogrio.raw.write(work, pts, [np.ascontiguousarray(a) for a in v.values()],
                          list(v), driver="GPKG", layer=f"{layer}_vertices",
                          geometry_type="Point", crs=crs, append=True,
                          layer_metadata=meta)


def _write_geojson(work: Path, layer: str, geom, fields, crs, layer_options) -> None:
    """Write a GeoJSON: one LineString feature (GeoJSON has no metadata or per-vertex
    attributes).

    Parameters
    ----------
    work : pathlib.Path
        The file written (ends in ``.geojson`` or ``.json``).
    layer : str
    geom : shapely.LineString
        In ``crs``.
    fields : (names, arrays)
        :func:`_fields_of` the line's properties.
    crs : str or None
    layer_options : dict or None
        RFC 7946 options (:func:`_line_geometry`).
    """
    import pyogrio
    import shapely

    names, arrays = fields
    pyogrio.raw.write(work, shapely.to_wkb(np.array([geom])), arrays, names,
                      driver="GeoJSON", layer=layer, geometry_type="LineString",
                      crs=crs, layer_metadata=None, dataset_metadata=None,
                      layer_options=layer_options)


def _write_with_suffix(tmp: Path, suffix: str, write) -> None:
    """Call ``write(work)`` on ``tmp`` + ``suffix`` (GDAL picks formats by suffix), then
    move it onto ``tmp``; the work file and SQLite's side files never stay behind.

    Parameters
    ----------
    tmp : pathlib.Path
        :func:`~horizon.io._util.atomic_write`'s temporary.
    suffix : str
        The format's suffix (lower case).
    write : callable
        ``write(work: Path) -> None``.
    """
    # GDAL wants the format's suffix: write beside the temp, then move onto it
    work = tmp.with_name(tmp.name + suffix)
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)
            # no CRS is the truth for a raster in pixel units (the metadata says
            # so); pyogrio warns about it unconditionally
            warnings.filterwarnings("ignore", message="'crs' was not provided",
                                    category=UserWarning)
            write(work)
        os.replace(work, tmp)
    finally:
        for extra in (work, work.with_name(work.name + "-journal"),
                      work.with_name(work.name + "-wal"),
                      work.with_name(work.name + "-shm")):
            if extra.exists():
                extra.unlink()


def export_vector(result, path: str | os.PathLike, *, overwrite: bool = False,
                  layer: str = "curve", geojson_crs: str = "wgs84") -> Path:
    """Write a raster curve as a GIS vector: GeoPackage (``.gpkg``) or GeoJSON
    (``.geojson``).

    A GeoPackage holds the curve as one LineString in the raster's CRS. A GeoJSON is
    RFC 7946 by default: longitude and latitude in WGS 84 (reprojected with pyproj,
    8 decimals), no ``crs`` member, so any GeoJSON reader places it; with
    ``geojson_crs="raster"`` it keeps the raster's CRS (GDAL's legacy ``crs`` member,
    read by GDAL/QGIS only). A raster without a CRS gives a file without one (no
    warning): its coordinates are pixel units (``x = column + 0.5``, ``y = row + 0.5``,
    rasterio's identity transform), as the ``units`` and ``source_crs`` fields say
    (GeoJSON cannot say "no CRS": readers take its coordinates as WGS 84 degrees, so
    prefer ``.gpkg`` for such curves). Its feature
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
    geojson_crs : {"wgs84", "raster"}
        GeoJSON only: RFC 7946 WGS 84 longitude/latitude (default), or the raster's
        own CRS and coordinates.

    Returns
    -------
    pathlib.Path
    """
    p = Path(path)
    driver = _DRIVERS.get(p.suffix.lower())
    if driver is None:
        raise HorizonIOError(f"{display(path)}: unknown vector format {p.suffix!r}; use "
                             ".gpkg (GeoPackage) or .geojson")
    _pyogrio, shapely = _vector_libs(path)
    if geojson_crs not in ("wgs84", "raster"):
        raise HorizonIOError(f"geojson_crs={geojson_crs!r}: expected 'wgs84' (RFC 7946) "
                             "or 'raster' (the raster's CRS)")
    check_target(p, overwrite=overwrite)
    tab = vector_table(result)
    x, y = tab["x"], tab["y"]
    if x.size < 2:
        raise DataError(f"{display(path)}: the curve has {x.size} point(s) with map "
                        "coordinates; a LineString needs at least 2")
    line = shapely.LineString(np.column_stack([x, y]))  # map units: its length
    geom, crs, layer_options = _line_geometry(tab, driver, geojson_crs, path)
    fields = _fields_of(_line_properties(tab, layer, float(line.length), driver,
                                         layer_options is not None))

    def write(work: Path) -> None:
        if driver == "GPKG":
            _write_gpkg(work, layer, geom, fields, crs, tab)
        else:
            _write_geojson(work, layer, geom, fields, crs, layer_options)

    atomic_write(p, lambda tmp: _write_with_suffix(tmp, p.suffix.lower(), write),
                 what=f"{driver} vector file")
    return p


def describe_vector(path: str | os.PathLike) -> dict[str, Any]:
    """A JSON-safe description of a vector file (for ``horizon info``): its layers
    (geometry type, feature count, CRS, bounds, fields), and for a curve written by
    :func:`export_vector` its attributes (points, length, units, similarity, stop
    reasons, scale) and the tracing parameters of its metadata.

    Parameters
    ----------
    path : str or path-like
        A ``.gpkg`` or ``.geojson`` file.

    Returns
    -------
    dict
        Keys ``path``, ``format``, ``layers`` (name -> dict), ``crs`` (of the first
        layer, ``"EPSG:..."`` or None), ``curve`` (the line's attributes) and
        ``metadata`` (str -> str; GeoPackage), when present.
    """
    from ._util import check_readable

    try:
        import pyogrio
    except ImportError as exc:
        raise HorizonIOError(f"{display(path)}: reading vectors needs pyogrio "
                             "(pip install 'horizon[gis]')") from exc
    check_readable(path, "vector file", min_size=8)
    try:
        layers = [str(r[0]) for r in pyogrio.list_layers(os.fspath(path))]
    except Exception as exc:  # GDAL's errors vary by driver
        raise HorizonIOError(f"{display(path)}: not a readable GeoPackage or GeoJSON "
                             f"(GDAL: {exc}) — the file is corrupt, truncated or of "
                             "another format") from exc
    out: dict[str, Any] = {"path": display(path), "format": None, "layers": {}, "crs": None}
    for i, name in enumerate(layers):
        info = pyogrio.read_info(os.fspath(path), layer=name, force_feature_count=True,
                                 force_total_bounds=True)
        out["format"] = out["format"] or str(info.get("driver"))
        crs = info.get("crs")
        b = info.get("total_bounds")
        lay = {"geometry": info.get("geometry_type"), "features": int(info["features"]),
               "crs": str(crs) if crs else None,
               "bounds": None if b is None else [float(v) for v in b],
               "fields": [str(f) for f in info.get("fields", [])]}
        out["layers"][name] = lay
        if i == 0:
            out["crs"] = lay["crs"]
            meta = info.get("layer_metadata") or info.get("dataset_metadata")
            if meta:
                out["metadata"] = {str(k): str(v) for k, v in meta.items()}
            if lay["geometry"] == "LineString" and lay["features"] >= 1:
                out["curve"] = _curve_attributes(path, name)
    if out["crs"] is None and out["layers"]:
        out["crs_note"] = (out.get("metadata", {}).get("source_crs")
                           or out.get("curve", {}).get("source_crs")
                           or "no CRS (pixel units or unknown)")
    return out


def _curve_attributes(path, layer: str) -> dict[str, Any]:
    """The scalar attributes of the first feature of a curve layer (per-vertex lists
    left out)."""
    import pyogrio.raw

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        res = pyogrio.raw.read(os.fspath(path), layer=layer, max_features=1,
                               read_geometry=False)
    meta, fields = res[0], res[-1]
    out: dict[str, Any] = {}
    for name, arr in zip(meta["fields"], fields, strict=False):
        if len(arr) == 0 or name in ("similarity", "flags"):
            continue  # the per-vertex lists of a GeoJSON
        val = arr[0]
        if isinstance(val, np.integer):
            val = int(val)
        elif isinstance(val, (np.floating, float)):
            val = float(val) if np.isfinite(val) else None
        elif isinstance(val, bytes):
            val = val.decode("utf-8", "replace")
        out[str(name)] = val
    return out
