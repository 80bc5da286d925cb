"""Interpreter grids in and out: IRAP / ZMAP (through xtgeo), point files, stores.

:func:`export_surface` writes a traced horizon as the grid formats Petrel, OpendTect,
RMS and DUG exchange; :func:`open_surface` reads them (and point files, and the
project's own ``.nc`` / ``.zarr``) back as a DataArray over ``(iline, xline)``.

Geometry
--------
A survey grid is described the way xtgeo describes a ``RegularSurface``: the node
``(i, j)`` (``i`` = column = iline index, ``j`` = row = xline index) lies at::

    x = xori + i * xinc * cos(r) - j * yinc * yflip * sin(r)
    y = yori + i * xinc * sin(r) + j * yinc * yflip * cos(r)

with ``r`` the rotation (degrees counter-clockwise from east). :func:`grid_geometry`
fits these numbers to the ``cdp_x`` / ``cdp_y`` of a volume or a result by least
squares. Without map coordinates the line numbers themselves are the map
(``x = iline``, ``y = xline``), so such grids still round-trip.

xtgeo is imported inside the functions (an optional extra: ``horizon[grids]``).
"""

from __future__ import annotations

import math
import os
import re
import warnings
from pathlib import Path

import numpy as np
import xarray as xr

from horizon import _names as N
from horizon.errors import DataError, HorizonIOError, HorizonWarning

from ._util import atomic_write, check_readable, check_target, display

__all__ = ["FORMATS", "export_surface", "grid_geometry", "open_surface"]

#: format name -> file suffixes recognised for it
FORMATS = {
    "irap_binary": (".gri", ".irap", ".irapbin"),
    "irap_ascii": (".fgr", ".irapasc", ".grd"),
    "zmap_ascii": (".zmap", ".zmp", ".dat"),
    "points": (".txt", ".xyz", ".pts", ".csv"),
    "geotiff": (".tif", ".tiff"),
    "gpkg": (".gpkg",),
    "store": (".nc", ".zarr"),
}
_XTGEO = ("irap_binary", "irap_ascii", "zmap_ascii")
_VERT = (N.TWT, N.DEPTH, N.SAMPLES)
#: largest distance (in bins) between a grid node and a trace for it to be that trace
_NODE_TOL = 0.02


def _xtgeo():
    try:
        import xtgeo
    except ImportError as exc:  # pragma: no cover - optional extra
        raise ImportError("IRAP / ZMAP grids need xtgeo: pip install 'horizon[grids]'") \
            from exc
    return xtgeo


def format_of(path, fmt: str | None = None) -> str:
    """The format name for ``path`` (``fmt`` wins; else from the suffix)."""
    if fmt is not None:
        f = str(fmt).lower().replace("-", "_")
        if f in ("nc", "zarr", "netcdf"):
            return "store"
        if f not in FORMATS:
            raise DataError(f"format={fmt!r} is unknown: expected one of "
                            f"{', '.join(k for k in FORMATS)}")
        return f
    suf = Path(path).suffix.lower()
    for name, sufs in FORMATS.items():
        if suf in sufs:
            return name
    raise DataError(f"{display(path)}: cannot tell the grid format from the suffix "
                    f"{suf or '(none)'!r}; pass format= (one of {', '.join(FORMATS)})")


# ----------------------------------------------------------------------------------
# geometry
# ----------------------------------------------------------------------------------
def grid_geometry(cdp_x, cdp_y, *, rtol: float = 0.05) -> dict:
    """xtgeo-style geometry of a survey grid from its trace coordinates.

    Parameters
    ----------
    cdp_x, cdp_y : array_like of shape (n_iline, n_xline)
        Map coordinates of the traces (NaN where unknown).
    rtol : float
        Largest residual of the affine fit, as a fraction of the smaller bin size.

    Returns
    -------
    dict
        ``xori``, ``yori`` (the node of iline index 0, xline index 0), ``xinc`` (bin
        size along iline index, map units), ``yinc`` (along xline index), ``rotation``
        (degrees counter-clockwise from east of the iline-index axis, in [0, 360)),
        ``yflip`` (+1 when the xline-index axis is 90 degrees counter-clockwise from
        the iline-index axis, -1 when clockwise).

    Raises
    ------
    DataError
        The coordinates are not a regular, orthogonal grid.
    """
    x = np.asarray(cdp_x, dtype=float)
    y = np.asarray(cdp_y, dtype=float)
    if x.ndim != 2 or x.shape != y.shape:
        raise DataError(f"cdp_x / cdp_y of shapes {x.shape} / {y.shape}: expected two "
                        "equal (iline, xline) grids")
    ii, jj = np.indices(x.shape)
    ok = np.isfinite(x) & np.isfinite(y)
    ni, nx = x.shape
    if ni < 2 or nx < 2 or ok.sum() < 3:
        raise DataError(f"a grid of {ni} x {nx} traces ({int(ok.sum())} with coordinates) "
                        "has no 2-D geometry; at least 2 ilines and 2 xlines are needed")
    A = np.column_stack([np.ones(ok.sum()), ii[ok], jj[ok]])
    if np.linalg.matrix_rank(A) < 3:
        raise DataError("the traces with coordinates lie on one line: the grid's second "
                        "axis is unknown")
    px, *_ = np.linalg.lstsq(A, x[ok], rcond=None)
    py, *_ = np.linalg.lstsq(A, y[ok], rcond=None)
    xinc = float(np.hypot(px[1], py[1]))
    yinc = float(np.hypot(px[2], py[2]))
    if min(xinc, yinc) <= 0:
        raise DataError("cdp_x / cdp_y do not vary along both grid axes")
    res = float(np.hypot(A @ px - x[ok], A @ py - y[ok]).max())
    if res > rtol * min(xinc, yinc):
        raise DataError(f"cdp_x / cdp_y are not a regular grid (largest residual of the "
                        f"affine fit {res:.3g} > {rtol * min(xinc, yinc):.3g} map units)")
    cos_ang = (px[1] * px[2] + py[1] * py[2]) / (xinc * yinc)
    if abs(cos_ang) > 1e-3:
        raise DataError(f"the iline and xline axes are not perpendicular (angle "
                        f"{math.degrees(math.acos(np.clip(cos_ang, -1, 1))):.3f} deg): "
                        "IRAP / ZMAP grids need an orthogonal grid")
    cross = px[1] * py[2] - py[1] * px[2]
    rot = math.degrees(math.atan2(py[1], px[1])) % 360.0
    if abs(rot - 360.0) < 1e-9:
        rot = 0.0
    return {"xori": float(px[0]), "yori": float(py[0]), "xinc": xinc, "yinc": yinc,
            "rotation": rot, "yflip": 1 if cross > 0 else -1}


def _node_xy(geom: dict, i, j):
    r = math.radians(geom["rotation"])
    a = np.asarray(i, dtype=float) * geom["xinc"]
    b = np.asarray(j, dtype=float) * geom["yinc"] * geom["yflip"]
    return (geom["xori"] + a * math.cos(r) - b * math.sin(r),
            geom["yori"] + a * math.sin(r) + b * math.cos(r))


def _xy_to_index(geom: dict, x, y):
    """Inverse of :func:`_node_xy`: fractional (iline index, xline index)."""
    r = math.radians(geom["rotation"])
    dx = np.asarray(x, dtype=float) - geom["xori"]
    dy = np.asarray(y, dtype=float) - geom["yori"]
    u = dx * math.cos(r) + dy * math.sin(r)
    v = -dx * math.sin(r) + dy * math.cos(r)
    return u / geom["xinc"], v / (geom["yinc"] * geom["yflip"])


def _lines_geometry(il, xl) -> dict:
    """Geometry of a grid without map coordinates: x = iline number, y = xline number."""
    il = np.asarray(il, dtype=float)
    xl = np.asarray(xl, dtype=float)
    di = float(il[1] - il[0]) if il.size > 1 else 1.0
    dj = float(xl[1] - xl[0]) if xl.size > 1 else 1.0
    for name, c, d in ((N.ILINE, il, di), (N.XLINE, xl, dj)):
        if c.size > 1 and not np.allclose(np.diff(c), d):
            raise DataError(f"the {name} numbers are not evenly spaced and there are no "
                            "cdp_x / cdp_y coordinates: the grid has no regular geometry")
    # a negative step is a flip of that axis
    return {"xori": float(il[0]), "yori": float(xl[0]), "xinc": abs(di), "yinc": abs(dj),
            "rotation": 0.0 if di > 0 else 180.0,
            "yflip": 1 if (di > 0) == (dj > 0) else -1}


def _geometry_of(obj) -> tuple[dict, np.ndarray, np.ndarray]:
    """(geometry, iline numbers, xline numbers) of a volume / dataset / DataArray."""
    il = np.asarray(obj[N.ILINE].values) if N.ILINE in obj.coords else None
    xl = np.asarray(obj[N.XLINE].values) if N.XLINE in obj.coords else None
    if il is None or xl is None:
        raise DataError(f"expected iline and xline coordinates; got dims "
                        f"{tuple(map(str, obj.dims))}")
    if N.CDP_X in obj.coords and N.CDP_Y in obj.coords:
        cx = obj[N.CDP_X].transpose(N.ILINE, N.XLINE).values
        cy = obj[N.CDP_Y].transpose(N.ILINE, N.XLINE).values
        return grid_geometry(cx, cy), il, xl
    return _lines_geometry(il, xl), il, xl


# ----------------------------------------------------------------------------------
# export
# ----------------------------------------------------------------------------------
def _surface_dataset(result) -> xr.Dataset:
    if hasattr(result, "to_dataset") and not isinstance(result, (xr.Dataset, xr.DataArray)):
        result = result.to_dataset()
    if isinstance(result, xr.DataArray):
        result = result.to_dataset(name=result.name or N.TWT, promote_attrs=True)
    if not isinstance(result, xr.Dataset):
        raise DataError(f"expected a traced surface, a Dataset or a DataArray; got "
                        f"{type(result).__name__}")
    return result


def _vertical_var(ds: xr.Dataset, var: str | None) -> str:
    if var is not None:
        if var not in ds.variables:
            raise DataError(f"var={var!r} is not in the dataset (it has "
                            f"{sorted(map(str, ds.data_vars))})")
        return var
    for v in _VERT:
        if v in ds.data_vars:
            return v
    raise DataError(f"the dataset has no twt / depth variable ({sorted(map(str, ds.data_vars))});"
                    " pass var=")


def _select_horizon(ds: xr.Dataset, horizon) -> xr.Dataset:
    if "horizon" not in ds.dims:
        return ds
    names = [str(v) for v in ds["horizon"].values] if "horizon" in ds.coords else \
        [str(k) for k in range(ds.sizes["horizon"])]
    if horizon is None:
        if ds.sizes["horizon"] == 1:
            return ds.isel(horizon=0)
        raise DataError(f"the result has {ds.sizes['horizon']} horizons ({', '.join(names)});"
                        " choose one with horizon=<name or index> (a grid file holds one)")
    if isinstance(horizon, (int, np.integer)) and not isinstance(horizon, bool) and \
            str(horizon) not in names:
        if not 0 <= horizon < len(names):
            raise DataError(f"horizon={horizon} is out of range (0..{len(names) - 1})")
        return ds.isel(horizon=int(horizon))
    if str(horizon) not in names:
        raise DataError(f"horizon={horizon!r} is not in the result ({', '.join(names)})")
    return ds.isel(horizon=names.index(str(horizon)))


def export_surface(result, path: str | os.PathLike, format: str | None = None, *,
                   var: str | None = None, horizon=None, overwrite: bool = False,
                   **kwargs) -> Path:
    """Write a horizon as an interpreter grid (IRAP, ZMAP), points, GeoTIFF or store.

    Parameters
    ----------
    result : Surface, multi-horizon result, xarray.Dataset or DataArray
        Anything with a twt (or depth) grid over ``(iline, xline)``; ``cdp_x`` /
        ``cdp_y`` coordinates over (iline, xline) give the map geometry (origin,
        increments, rotation, yflip), else the line numbers are the map coordinates.
    path : str or path-like
    format : {"irap_binary", "irap_ascii", "zmap_ascii", "points", "geotiff", "gpkg", \
"store"}, optional
        Default from the suffix (``.gri``/``.irap`` IRAP binary, ``.fgr``/``.irapasc``
        IRAP ASCII, ``.zmap`` ZMAP, ``.txt``/``.xyz`` points, ``.tif`` GeoTIFF,
        ``.gpkg`` GeoPackage points, ``.nc``/``.zarr`` store).
    var : str, optional
        The variable written; default ``twt``, else ``depth``.
    horizon : str or int, optional
        Which horizon of a multi-horizon result (a grid file holds one).
    overwrite : bool
    **kwargs
        Passed to the point / GeoTIFF / GeoPackage writer (e.g. ``crs``).

    Returns
    -------
    pathlib.Path

    Notes
    -----
    Untraced nodes are masked (the format's undefined value). IRAP binary stores
    values and the origin as float32 (about 1e-4 ms at 2000 ms; 0.06 m at 6e6 m).
    ZMAP has no rotation: a rotated survey is resampled onto an unrotated grid that
    covers it (square nodes at the smaller bin size, bilinear, masked traces stay
    masked; a :class:`HorizonWarning` says so), which is what a ZMAP reader expects;
    read it back onto the traces with ``open_surface(path, volume, resample=True)``
    (bilinear again: a plane comes back exactly, curved surfaces to the accuracy of
    two interpolations). Use IRAP for an exact copy.
    """
    fmt = format_of(path, format)
    ds = _surface_dataset(result)
    p = Path(path)
    if fmt == "store":  # a store holds every horizon
        from .store import write

        return write(ds if horizon is None else _select_horizon(ds, horizon), p,
                     overwrite=overwrite)
    ds = _select_horizon(ds, horizon)
    v = _vertical_var(ds, var)
    if fmt == "points":
        from .export import export_points

        return export_points(ds, p, var=v, overwrite=overwrite, **kwargs)
    if fmt == "geotiff":
        from .export import export_geotiff

        return export_geotiff(ds, p, var=v, overwrite=overwrite, **kwargs)
    if fmt == "gpkg":
        return _export_gpkg(ds, p, v, overwrite=overwrite, **kwargs)
    if kwargs:
        raise DataError(f"unexpected options for {fmt}: {sorted(kwargs)}")
    xtgeo = _xtgeo()
    da = ds[v]
    if set(da.dims) != {N.ILINE, N.XLINE}:
        raise DataError(f"{v} has dims {tuple(map(str, da.dims))}: a grid needs (iline, xline)")
    da = da.transpose(N.ILINE, N.XLINE)
    geom, il, xl = _geometry_of(da)
    check_target(p, overwrite=overwrite)
    z = np.asarray(da.values, dtype=np.float64)
    if fmt == "zmap_ascii" and abs(((geom["rotation"] + 180) % 360) - 180) > 1e-6:
        z, geom = _unrotated(z, geom)
        il = xl = np.zeros(0)  # the nodes are no longer traces
        warnings.warn(f"{display(path)}: ZMAP grids have no rotation; the survey (rotated "
                      f"{_rotation_of(da):.4g} deg) is resampled onto an unrotated grid "
                      f"covering it ({z.shape[0]} x {z.shape[1]} nodes every "
                      f"{geom['xinc']:.6g} map units). Use IRAP for an exact copy",
                      HorizonWarning, stacklevel=2)
    vals = np.ma.masked_invalid(z)
    surf = xtgeo.RegularSurface(
        ncol=vals.shape[0], nrow=vals.shape[1], xinc=geom["xinc"], yinc=geom["yinc"],
        xori=geom["xori"], yori=geom["yori"], rotation=geom["rotation"],
        yflip=geom["yflip"], values=vals,
        ilines=np.asarray(il, dtype=np.int32) if _integral(il) else None,
        xlines=np.asarray(xl, dtype=np.int32) if _integral(xl) else None,
        name=str(ds.attrs.get("horizon_name", v)))

    def _write(tmp: Path) -> None:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", UserWarning)  # xtgeo's notes on resampling
            warnings.simplefilter("ignore", DeprecationWarning)
            surf.to_file(tmp, fformat=fmt)

    atomic_write(p, _write, what=f"{fmt} grid")
    return p


def _rotation_of(da) -> float:
    """Rotation (degrees) of a grid DataArray's map geometry."""
    return float(_geometry_of(da)[0]["rotation"])


def _unrotated(z: np.ndarray, geom: dict) -> tuple[np.ndarray, dict]:
    """``z`` (n_il, n_xl) on the rotated survey grid ``geom``, resampled onto an
    unrotated grid that covers the survey (and 1.5 node spacings around it).

    Nodes are square, spaced by the smaller bin size. A node's value is the bilinear
    interpolation of its four surrounding traces (extended linearly beyond the edge
    traces, so a trace read back by bilinear interpolation from the nodes has four
    defined corners); one undefined corner is replaced by the plane through the other
    three, more by the nearest trace. A node is defined where its nearest trace is, so
    masked traces stay masked (on reading back, the traces right next to a masked one
    may lose a corner and be undefined too). A plane survives the round trip.
    """
    ni, nx = z.shape
    inc = float(min(geom["xinc"], geom["yinc"]))
    # the survey and 1.5 node spacings around it (in bins): every trace's cell of nodes
    ei, ej = 1.5 * inc / geom["xinc"], 1.5 * inc / geom["yinc"]
    ci = np.array([-ei, ni - 1 + ei, ni - 1 + ei, -ei])
    cj = np.array([-ej, -ej, nx - 1 + ej, nx - 1 + ej])
    X, Y = _node_xy(geom, ci, cj)
    x0, y0 = float(X.min()), float(Y.min())
    ncol = math.floor((float(X.max()) - x0) / inc) + 1
    nrow = math.floor((float(Y.max()) - y0) / inc) + 1
    GX, GY = np.meshgrid(x0 + inc * np.arange(ncol), y0 + inc * np.arange(nrow),
                         indexing="ij")
    fi, fj = _xy_to_index(geom, GX, GY)
    inside = (fi >= -ei) & (fi <= ni - 1 + ei) & (fj >= -ej) & (fj <= nx - 1 + ej)
    ri = np.clip(np.round(fi), 0, ni - 1).astype(np.int64)
    rj = np.clip(np.round(fj), 0, nx - 1).astype(np.int64)
    out = np.full(fi.shape, np.nan)
    keep = inside & np.isfinite(z[ri, rj])
    i0 = np.clip(np.floor(fi), 0, max(ni - 2, 0)).astype(np.int64)
    j0 = np.clip(np.floor(fj), 0, max(nx - 2, 0)).astype(np.int64)
    i1, j1 = np.minimum(i0 + 1, ni - 1), np.minimum(j0 + 1, nx - 1)
    a = np.where(i1 > i0, fi - i0, 0.0)
    b = np.where(j1 > j0, fj - j0, 0.0)
    c00, c10, c01, c11 = z[i0, j0], z[i1, j0], z[i0, j1], z[i1, j1]
    # one corner undefined: the plane through the other three (parallelogram rule), so
    # a plane survives next to masked traces too
    c00 = np.where(np.isnan(c00), c10 + c01 - c11, c00)
    c10 = np.where(np.isnan(c10), c00 + c11 - c01, c10)
    c01 = np.where(np.isnan(c01), c00 + c11 - c10, c01)
    c11 = np.where(np.isnan(c11), c10 + c01 - c00, c11)
    corners = [(c00, (1 - a) * (1 - b)), (c10, a * (1 - b)), (c01, (1 - a) * b),
               (c11, a * b)]
    full = np.all([np.isfinite(v) for v, _ in corners], axis=0)
    lin = sum(np.where(full, v, 0.0) * w for v, w in corners)
    # two or more corners undefined: the nearest trace's value
    out[keep] = np.where(full, lin, z[ri, rj])[keep]
    g = {"xori": x0, "yori": y0, "xinc": inc, "yinc": inc, "rotation": 0.0, "yflip": 1}
    return out, g


def _integral(c) -> bool:
    c = np.asarray(c)
    return c.size > 0 and np.issubdtype(c.dtype, np.number) and bool(np.all(c == np.round(c)))


def _export_gpkg(ds: xr.Dataset, p: Path, v: str, *, overwrite: bool, crs=None,
                 layer: str | None = None) -> Path:
    """Points (x, y) with iline, xline and the vertical value, as a GeoPackage layer."""
    # (horizon.io.export_vector, where present, writes curves as LineStrings; a
    # surface grid is a layer of points, written here)
    try:
        import pyogrio.raw as pr
        import shapely
    except ImportError as exc:  # pragma: no cover - optional extra
        raise ImportError("GeoPackage export needs pyogrio and shapely: pip install "
                          "'horizon[gis]'") from exc
    da = ds[v].transpose(N.ILINE, N.XLINE)
    if N.CDP_X not in da.coords or N.CDP_Y not in da.coords:
        raise DataError("a GeoPackage needs map coordinates: the result has no cdp_x / cdp_y")
    z = np.asarray(da.values, dtype=float)
    ok = np.isfinite(z)
    I, X = np.meshgrid(da[N.ILINE].values, da[N.XLINE].values, indexing="ij")
    cx = np.asarray(da[N.CDP_X].values, dtype=float)[ok]
    cy = np.asarray(da[N.CDP_Y].values, dtype=float)[ok]
    geoms = shapely.to_wkb(shapely.points(cx, cy))
    check_target(p, overwrite=overwrite)
    field_data = [I[ok].astype(np.int64) if _integral(I) else I[ok].astype(float),
                  X[ok].astype(np.int64) if _integral(X) else X[ok].astype(float),
                  z[ok]]

    def _write(tmp: Path) -> None:
        # GDAL wants the .gpkg suffix; SEG-Y carries no CRS, so none is a normal case
        named = tmp.with_name(tmp.name + ".gpkg")
        try:
            with warnings.catch_warnings():
                warnings.filterwarnings("ignore", message=".*'crs' was not provided")
                pr.write(str(named), geometry=np.asarray(geoms, dtype=object),
                         field_data=field_data, fields=["inline", "xline", v],
                         layer=layer or v, driver="GPKG", geometry_type="Point", crs=crs)
            os.replace(named, tmp)
        finally:
            if named.exists():
                named.unlink()

    atomic_write(p, _write, what="GeoPackage")
    return p


# ----------------------------------------------------------------------------------
# reading
# ----------------------------------------------------------------------------------
def _grid_dataarray(z: np.ndarray, il, xl, geom: dict | None, name: str, units: str,
                    source: str) -> xr.DataArray:
    coords = {N.ILINE: np.asarray(il), N.XLINE: np.asarray(xl)}
    if geom is not None:
        I, J = np.meshgrid(np.arange(len(il)), np.arange(len(xl)), indexing="ij")
        cx, cy = _node_xy(geom, I, J)
        coords[N.CDP_X] = ((N.ILINE, N.XLINE), cx)
        coords[N.CDP_Y] = ((N.ILINE, N.XLINE), cy)
    return xr.DataArray(z, dims=(N.ILINE, N.XLINE), coords=coords, name=name,
                        attrs={"units": units, N.SOURCE: source,
                               "long_name": f"horizon {name}"})


def _volume_grid(volume):
    if volume is None:
        return None
    if hasattr(volume, "coords") and N.ILINE in volume.coords and N.XLINE in volume.coords:
        return _geometry_of(volume)
    raise DataError("volume= must be a DataArray or Dataset with iline / xline coordinates "
                    "(as open_segy returns)")


def _volume_vertical(volume) -> tuple[str, str]:
    if volume is None:
        return N.TWT, "ms"
    for d in (N.TWT, N.DEPTH):
        if d in volume.dims:
            units = volume[d].attrs.get("units") if d in volume.coords else None
            return d, units or ("ms" if d == N.TWT else "m")
    return N.TWT, "ms"


def _describe_mismatch(g: dict, vg: dict, fi, fj) -> str:
    diffs = []
    drot = ((g["rotation"] - vg["rotation"] + 180) % 360) - 180
    if abs(drot) > 1e-3:
        diffs.append(f"rotation {g['rotation']:.4g} deg vs the volume's {vg['rotation']:.4g}")
    for k, lab in (("xinc", "iline bin"), ("yinc", "xline bin")):
        if not math.isclose(g[k], vg[k], rel_tol=1e-3):
            diffs.append(f"{k} {g[k]:.6g} vs the volume's {lab} {vg[k]:.6g}")
    if g["yflip"] != vg["yflip"]:
        diffs.append(f"yflip {g['yflip']} vs the volume's {vg['yflip']}")
    di, dj = float(fi), float(fj)
    if not diffs or abs(di - round(di)) > _NODE_TOL or abs(dj - round(dj)) > _NODE_TOL:
        diffs.append(f"its origin ({g['xori']:.3f}, {g['yori']:.3f}) falls at iline index "
                     f"{di:.3f}, xline index {dj:.3f} of the volume (not on a trace)")
    return "; ".join(diffs)


def _place_on_volume(z: np.ndarray, g: dict, vol, path, *, resample: bool):
    """Values of grid ``z`` (ncol, nrow) with geometry ``g`` on the volume's traces."""
    vg, il, xl = vol
    ni, nx = len(il), len(xl)
    out = np.full((ni, nx), np.nan)
    I, J = np.meshgrid(np.arange(z.shape[0]), np.arange(z.shape[1]), indexing="ij")
    fi, fj = _xy_to_index(vg, *_node_xy(g, I, J))
    on_trace = (np.abs(fi - np.round(fi)) <= _NODE_TOL) & (np.abs(fj - np.round(fj)) <= _NODE_TOL)
    if on_trace.all():
        ri, rj = np.round(fi).astype(np.int64), np.round(fj).astype(np.int64)
        defined = np.isfinite(z)
        inside = (ri >= 0) & (ri < ni) & (rj >= 0) & (rj < nx)
        n_out = int((defined & ~inside).sum())
        if n_out:
            warnings.warn(f"{display(path)}: {n_out} defined grid nodes lie outside the "
                          "volume and were dropped", HorizonWarning, stacklevel=3)
        keep = defined & inside
        out[ri[keep], rj[keep]] = z[keep]
        return out
    if not resample:
        raise DataError(f"{display(path)}: the grid does not match the volume's geometry: "
                        f"{_describe_mismatch(g, vg, fi[0, 0], fj[0, 0])} — pass "
                        "resample=True to interpolate it onto the traces")
    # bilinear interpolation of the grid at the traces (nodes with 4 defined corners)
    TI, TJ = np.meshgrid(np.arange(ni), np.arange(nx), indexing="ij")
    gi, gj = _xy_to_index(g, *_node_xy(vg, TI, TJ))
    i0 = np.floor(gi).astype(np.int64)
    j0 = np.floor(gj).astype(np.int64)
    ok = (i0 >= 0) & (i0 < z.shape[0] - 1) & (j0 >= 0) & (j0 < z.shape[1] - 1)
    # a trace exactly on the last node
    for arr, n, f in ((i0, z.shape[0], gi), (j0, z.shape[1], gj)):
        last = np.isclose(f, n - 1, atol=1e-6)
        arr[last] = n - 2
    ok = (i0 >= 0) & (i0 < z.shape[0] - 1) & (j0 >= 0) & (j0 < z.shape[1] - 1)
    a, b = gi[ok] - i0[ok], gj[ok] - j0[ok]
    i0k, j0k = i0[ok], j0[ok]
    val = ((1 - a) * (1 - b) * z[i0k, j0k] + a * (1 - b) * z[i0k + 1, j0k]
           + (1 - a) * b * z[i0k, j0k + 1] + a * b * z[i0k + 1, j0k + 1])
    out[ok] = val  # NaN where a corner is undefined
    return out


def open_surface(path: str | os.PathLike, volume=None, *, format: str | None = None,
                 horizon=None, resample: bool = False) -> xr.DataArray:
    """Read a horizon grid or point file as a DataArray over ``(iline, xline)``.

    Parameters
    ----------
    path : str or path-like
        IRAP binary / ASCII or ZMAP (through xtgeo), a point file (columns ``inline
        xline twt`` or ``x y twt``, optionally more, with a header line naming them, as
        :func:`horizon.io.export_points` writes), or a ``.nc`` / ``.zarr`` result.
    volume : xarray.DataArray or Dataset, optional
        The survey (as :func:`open_segy` returns). Given, the surface is placed on its
        traces (same iline / xline coords and shape); needed for ``x y twt`` points.
        Without it a grid keeps its own nodes (line numbers from the file where it
        stores them, else 1..n) and a store its own coordinates.
    format : str, optional
        Default from the suffix (see :data:`FORMATS`).
    horizon : str or int, optional
        Which horizon of a multi-horizon store (default: all, over a ``horizon`` dim).
    resample : bool
        Interpolate (bilinear) a grid whose nodes do not fall on the volume's traces
        instead of refusing it.

    Returns
    -------
    xarray.DataArray
        Vertical values (ms or m, NaN where undefined) named ``twt`` (or ``depth``),
        dims ``(iline, xline)``, coords ``iline``, ``xline``, ``cdp_x``, ``cdp_y``.

    Raises
    ------
    DataError
        The grid's geometry does not match the volume's (the message says how), a
        point file's columns are not recognised, or its points are off the traces.
    HorizonIOError
        Missing or unreadable file.
    """
    fmt = format_of(path, format)
    vol = _volume_grid(volume)
    name, units = _volume_vertical(volume)
    src = os.path.abspath(path)
    if fmt == "store":
        return _open_store(path, vol, volume, horizon)
    check_readable(path, f"{fmt} file")
    if fmt == "points":
        return _open_points(path, vol, volume, name, units, src)
    if fmt not in _XTGEO:
        raise DataError(f"{display(path)}: open_surface reads IRAP, ZMAP, point files and "
                        f".nc/.zarr, not {fmt}")
    xtgeo = _xtgeo()
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            s = xtgeo.surface_from_file(path, fformat=fmt)
    except Exception as exc:
        raise HorizonIOError(f"{display(path)}: could not be read as {fmt} "
                             f"({type(exc).__name__}: {exc})") from exc
    z = np.ma.filled(np.ma.masked_invalid(np.ma.asarray(s.values, dtype=np.float64)), np.nan)
    g = {"xori": float(s.xori), "yori": float(s.yori), "xinc": float(s.xinc),
         "yinc": float(s.yinc), "rotation": float(s.rotation), "yflip": int(s.yflip)}
    if vol is not None:
        out = _place_on_volume(z, g, vol, path, resample=resample)
        return _grid_dataarray(out, vol[1], vol[2], vol[0], name, units, src)
    il = np.asarray(s.ilines) if s.ilines is not None else np.arange(1, s.ncol + 1)
    xl = np.asarray(s.xlines) if s.xlines is not None else np.arange(1, s.nrow + 1)
    return _grid_dataarray(z, il, xl, g, name, units, src)


def _open_store(path, vol, volume, horizon) -> xr.DataArray:
    from .store import read

    ds = read(path)
    if "horizon" in ds.dims and horizon is not None:
        ds = _select_horizon(ds, horizon)
    v = _vertical_var(ds, None)
    da = ds[v]
    keep = {N.ILINE, N.XLINE, "horizon"}
    if not set(da.dims) >= {N.ILINE, N.XLINE} or not set(da.dims) <= keep:
        raise DataError(f"{display(path)}: {v} has dims {tuple(map(str, da.dims))}; "
                        "expected (iline, xline) or (horizon, iline, xline)")
    order = (["horizon"] if "horizon" in da.dims else []) + [N.ILINE, N.XLINE]
    da = da.transpose(*order).load()
    drop = [c for c in da.coords if c not in (N.ILINE, N.XLINE, N.CDP_X, N.CDP_Y, "horizon")]
    da = da.drop_vars(drop)
    da.attrs.setdefault(N.SOURCE, os.path.abspath(path))
    if vol is None:
        return da
    vg, il, xl = vol
    sg = _geometry_of(da)[0]
    z = da.values
    if z.ndim == 2:
        out = _place_on_volume(np.asarray(z, float), sg, vol, path, resample=False)
    else:
        out = np.stack([_place_on_volume(np.asarray(zk, float), sg, vol, path,
                                         resample=False) for zk in z])
    res = _grid_dataarray(out if out.ndim == 2 else out[0], il, xl, vg, str(v),
                          da.attrs.get("units", ""), da.attrs[N.SOURCE])
    if out.ndim == 3:
        res = xr.concat([res.copy(data=o) for o in out], dim=da["horizon"])
    return res


_ALIASES = {
    "iline": ("iline", "inline", "il", "in-line", "inl", "line", "iline_number"),
    "xline": ("xline", "crossline", "xl", "cross-line", "crl", "trace", "xline_number"),
    "x": ("x", "cdp_x", "easting", "east", "x_coord", "xcoord"),
    "y": ("y", "cdp_y", "northing", "north", "y_coord", "ycoord"),
    "z": ("twt", "time", "z", "depth", "value", "twt_ms", "tvdss"),
}
_EXPECTED = ("expected columns 'inline xline twt' or 'x y twt' (names: inline/iline/il, "
             "xline/crossline/xl, x/cdp_x/easting, y/cdp_y/northing, twt/time/depth/z), "
             "in a header line")


def _read_table(path) -> tuple[list[str] | None, np.ndarray]:
    header = None
    rows = []
    with open(path, encoding="utf-8", errors="replace") as fh:
        for ln, line in enumerate(fh, 1):
            s = line.strip()
            if not s:
                continue
            body = s.lstrip("#!").strip() if s[0] in "#!" else s
            parts = [t for t in re.split(r"[,;\s]+", body) if t]
            if not parts:
                continue
            try:
                vals = [float(t) for t in parts]
            except ValueError:
                if not rows:
                    # the last comment / text line before the numbers names the columns
                    if s[0] not in "#!" or not any(":" in t for t in parts):
                        header = [t.lower() for t in parts]
                    continue
                raise DataError(f"{display(path)}: line {ln} is not numeric ({s[:60]!r})") \
                    from None
            if s[0] in "#!":
                continue
            if rows and len(vals) != len(rows[0]):
                raise DataError(f"{display(path)}: line {ln} has {len(vals)} columns, the "
                                f"first data line {len(rows[0])}")
            rows.append(vals)
    if not rows:
        raise DataError(f"{display(path)}: no data lines (numbers) in the point file")
    return header, np.asarray(rows, dtype=float)


def _columns(header, table, path) -> dict[str, int]:
    ncol = table.shape[1]
    if header is not None and len(header) == ncol:
        cols: dict[str, int] = {}
        for k, h in enumerate(header):
            for key, names in _ALIASES.items():
                if h in names and key not in cols:
                    cols[key] = k
        if "z" in cols and ({"iline", "xline"} <= set(cols) or {"x", "y"} <= set(cols)):
            return cols
        raise DataError(f"{display(path)}: columns {header} are not recognised; {_EXPECTED}")
    # no header: the layouts horizon writes, by column count
    if ncol == 5:
        return {"iline": 0, "xline": 1, "x": 2, "y": 3, "z": 4}
    if ncol == 3:
        integral = np.all(table[:, :2] == np.round(table[:, :2]))
        return {"iline": 0, "xline": 1, "z": 2} if integral else {"x": 0, "y": 1, "z": 2}
    raise DataError(f"{display(path)}: {ncol} columns without a header line; {_EXPECTED}")


def _open_points(path, vol, volume, name, units, src) -> xr.DataArray:
    header, table = _read_table(path)
    cols = _columns(header, table, path)
    z = table[:, cols["z"]]
    if header is not None and header[cols["z"]] == "depth":
        name, units = N.DEPTH, "m"
    if vol is None:
        if "iline" not in cols:
            raise DataError(f"{display(path)}: x y points need volume= (the survey whose "
                            "traces they are mapped onto)")
        li, lx = table[:, cols["iline"]], table[:, cols["xline"]]
        il = _axis_from_values(li, "inline", path)
        xl = _axis_from_values(lx, "xline", path)
        out = np.full((il.size, xl.size), np.nan)
        ii = _lookup(il, li, "inline", path)
        jj = _lookup(xl, lx, "xline", path)
        out[ii, jj] = z
        geom = None
        if "x" in cols and "y" in cols:
            cx = np.full(out.shape, np.nan)
            cy = np.full(out.shape, np.nan)
            cx[ii, jj] = table[:, cols["x"]]
            cy[ii, jj] = table[:, cols["y"]]
            try:
                geom = grid_geometry(cx, cy)
            except DataError:
                geom = None
        return _grid_dataarray(out, il, xl, geom, name, units, src)
    vg, il, xl = vol
    ni, nx = len(il), len(xl)
    if "iline" in cols:
        li, lx = table[:, cols["iline"]], table[:, cols["xline"]]
        ii = _lookup(np.asarray(il, float), li, "inline", path)
        jj = _lookup(np.asarray(xl, float), lx, "xline", path)
    else:
        fi, fj = _xy_to_index(vg, table[:, cols["x"]], table[:, cols["y"]])
        ii, jj = np.round(fi).astype(np.int64), np.round(fj).astype(np.int64)
        off = np.hypot(fi - ii, fj - jj)
        bad = (off > 0.1) | (ii < 0) | (ii >= ni) | (jj < 0) | (jj >= nx)
        if bad.any():
            k = int(np.flatnonzero(bad)[0])
            raise DataError(f"{display(path)}: {int(bad.sum())} of {len(z)} points are not on "
                            f"the volume's traces (e.g. x={table[k, cols['x']]:.3f}, "
                            f"y={table[k, cols['y']]:.3f} at iline index {fi[k]:.2f}, xline "
                            f"index {fj[k]:.2f})")
    out = np.full((ni, nx), np.nan)
    out[ii, jj] = z
    return _grid_dataarray(out, il, xl, vg, name, units, src)


def _axis_from_values(v: np.ndarray, what: str, path) -> np.ndarray:
    u = np.unique(v)
    if u.size > 1:
        d = np.diff(u)
        step = d.min()
        if not np.allclose(np.round(d / step), d / step, atol=1e-6):
            raise DataError(f"{display(path)}: the {what} numbers are not on a regular step")
        u = u[0] + step * np.arange(round((u[-1] - u[0]) / step) + 1)
    return u


def _lookup(coord: np.ndarray, vals: np.ndarray, what: str, path) -> np.ndarray:
    order = np.argsort(coord)
    pos = np.clip(np.searchsorted(coord[order], vals), 0, coord.size - 1)
    idx = order[pos]
    bad = ~np.isclose(coord[idx], vals)
    if bad.any():
        k = int(np.flatnonzero(bad)[0])
        raise DataError(f"{display(path)}: {int(bad.sum())} points have {what} numbers not in "
                        f"the volume (e.g. {vals[k]:g}; the volume has {coord.min():g}.."
                        f"{coord.max():g})")
    return idx
