"""Exports interpreters load: ASCII point files and GeoTIFF horizon grids."""

from __future__ import annotations

import datetime as _dt
import os
import warnings
from pathlib import Path

import numpy as np
import xarray as xr

from horizon import _names as N
from horizon.errors import DataError, HorizonWarning

from ._util import atomic_write, check_target, refuse_inputs

__all__ = ["export_geotiff", "export_points", "export_raster_points", "fit_grid_affine",
           "is_raster_curve"]


def _inputs_of(*objs) -> list[str]:
    """The input files recorded in the datasets (``attrs["source"]``, ``encoding``)."""
    from .store import source_paths

    out: list[str] = []
    for o in objs:
        if isinstance(o, (xr.Dataset, xr.DataArray)):
            out += source_paths(o)
    return out

_VERTICAL = (N.TWT, N.DEPTH)


def _as_dataset(obj) -> xr.Dataset:
    if isinstance(obj, xr.DataArray):
        name = obj.name if obj.name is not None else N.TWT
        return obj.to_dataset(name=name, promote_attrs=True)
    if isinstance(obj, xr.Dataset):
        return obj
    raise TypeError(f"expected an xarray Dataset or DataArray, got {type(obj).__name__}")


def _pick_var(ds: xr.Dataset, var: str | None) -> str:
    if var is not None:
        if var not in ds.variables:
            raise DataError(f"var={var!r}: not in the dataset (it has "
                            f"{sorted(map(str, ds.variables))})")
        return var
    for v in _VERTICAL:
        if v in ds.variables and v not in ds.dims:
            return v
    raise DataError("no 'twt' or 'depth' variable in the dataset (as a data variable or a "
                    "non-dimension coordinate); pass var=<name of the vertical values>")


def _fmt(col: np.ndarray, decimals: int) -> str:
    fin = col[np.isfinite(col)]
    return "%d" if fin.size and np.all(fin == np.round(fin)) and decimals < 6 else (
        f"%.{decimals}f")


def export_points(dataset: xr.Dataset | xr.DataArray, path: str | os.PathLike, *,
                  var: str | None = None, survey: xr.Dataset | xr.DataArray | None = None,
                  overwrite: bool = False) -> Path:
    """Write an ASCII point file ``inline xline x y twt`` (OpendTect / Petrel import).

    Whitespace-separated columns, one point a line, header lines starting with
    ``#``; rows with a NaN in any column are dropped. Line numbers are written as
    integers when they are whole numbers, coordinates with 3 decimals and times
    (ms) or depths with 3 decimals. A 2-D line (``cdp`` and no inline/crossline)
    gives columns ``cdp x y twt``. Written atomically.

    Parameters
    ----------
    dataset : xarray.Dataset or DataArray
        Either a surface, ``var`` over (iline, xline) with coords ``cdp_x``, ``cdp_y``
        over (iline, xline), or a curve: ``var`` 1-D over a ``point`` / ``xline`` /
        ``iline`` / ``cdp`` dim, with ``iline``, ``xline`` (or ``cdp``), ``cdp_x``,
        ``cdp_y`` as variables or coords (1-D over the same dim, or scalars such as the
        ``iline`` left by ``da.sel(iline=...)``).
    path : str or path-like
    var : str, optional
        The vertical variable; default ``"twt"``, else ``"depth"``.
    survey : Dataset or DataArray, optional
        A volume from :func:`open_segy` whose ``cdp_x`` / ``cdp_y`` (over (iline,
        xline)) are interpolated at the points when ``dataset`` lacks them.
    overwrite : bool

    Returns
    -------
    pathlib.Path
    """
    ds = _as_dataset(dataset)
    if var is None and is_raster_curve(ds):
        return export_raster_points(ds, path, overwrite=overwrite)
    v = _pick_var(ds, var)
    target = ds[v]
    p = Path(path)
    inputs = _inputs_of(dataset, survey)
    refuse_inputs(p, inputs)
    check_target(p, overwrite=overwrite)

    def get(name):
        if name in ds.variables:
            return ds[name]
        if name in target.coords:
            return target.coords[name]
        return None

    has_lines = get(N.ILINE) is not None and get(N.XLINE) is not None
    line_names = [N.ILINE, N.XLINE] if has_lines else [N.CDP]
    if not has_lines and get(N.CDP) is None:
        raise DataError(f"{v} has dims {target.dims}: expected inline/crossline numbers "
                        "(variables or coords 'iline' and 'xline') or 'cdp' numbers")
    fields = {n: get(n) for n in line_names}
    for c in (N.CDP_X, N.CDP_Y):
        fields[c] = get(c)
    if fields[N.CDP_X] is None or fields[N.CDP_Y] is None:
        if survey is None:
            raise DataError("the dataset has no cdp_x / cdp_y coordinates; pass survey=<the "
                            "volume from open_segy> to interpolate them at the points")
        sv = survey
        idx = {n: fields[n] for n in line_names}
        for c in (N.CDP_X, N.CDP_Y):
            fields[c] = sv[c].interp({n: xr.DataArray(np.asarray(idx[n].broadcast_like(
                target).values, dtype=float).ravel(), dims="_pt") for n in line_names})
    fields[v] = target

    flat = {}
    for name, arr in fields.items():
        if name in (N.CDP_X, N.CDP_Y) and "_pt" in arr.dims:
            flat[name] = np.asarray(arr.values, dtype=float).ravel()
            continue
        try:
            b = arr.broadcast_like(target).transpose(*target.dims)
        except ValueError as exc:
            raise DataError(f"{name} has dims {arr.dims}, which do not fit {v}'s dims "
                            f"{target.dims}") from exc
        flat[name] = np.asarray(b.values, dtype=float).ravel()
    cols = line_names + [N.CDP_X, N.CDP_Y, v]
    table = np.column_stack([flat[c] for c in cols])
    table = table[np.all(np.isfinite(table), axis=1)]
    labels = {N.ILINE: "inline", N.XLINE: "xline", N.CDP: "cdp", N.CDP_X: "x",
              N.CDP_Y: "y"}
    header_cols = " ".join(labels.get(c, c) for c in cols)
    vunits = target.attrs.get("units") or ("ms" if v == N.TWT else "")
    xyunits = (ds[N.CDP_X].attrs.get("units", "") if N.CDP_X in ds.variables else "")
    src = ds.attrs.get(N.SOURCE, "")
    fmts = [_fmt(table[:, k], 3) for k in range(len(line_names))] + ["%.3f"] * 3
    lines = [
        "# horizon point export",
        f"# created: {_dt.datetime.now(_dt.UTC).isoformat(timespec='seconds')}",
        *( [f"# source: {src}"] if src else []),
        f"# units: x y {xyunits or 'map units'}; {v} {vunits or 'as in the data'}",
        f"# points: {table.shape[0]}",
        f"# {header_cols}",
    ]

    def _write(tmp: Path) -> None:
        with open(tmp, "w", encoding="ascii") as fh:
            fh.write("\n".join(lines) + "\n")
            np.savetxt(fh, table, fmt=fmts, delimiter=" ")

    atomic_write(p, _write, what="point file", inputs=inputs)
    return p


def is_raster_curve(ds: xr.Dataset) -> bool:
    """Whether ``ds`` is a curve traced in a raster: map ``x`` and ``y`` per point, no
    seismic line numbers or vertical values."""
    if not isinstance(ds, xr.Dataset):
        return False
    if any(n in ds.variables for n in (N.ILINE, N.XLINE, N.CDP, N.TWT, N.DEPTH)):
        return False
    return all(n in ds.variables and ds[n].dims == (N.POINT,) for n in (N.X, N.Y))


#: Columns of the raster point CSV, after x and y, when the curve has them.
_RASTER_POINT_COLUMNS = ("row", "col", "similarity", "anchor_similarity", "flags", "branch")


def export_raster_points(dataset: xr.Dataset, path: str | os.PathLike, *,
                         overwrite: bool = False) -> Path:
    """Write the points of a raster curve as CSV in map coordinates.

    One header line ``x,y,row,col,similarity,anchor_similarity,flags,branch`` (the
    columns the curve has), then one point a line, comma-separated, in the curve's
    order; ``x``, ``y`` in the raster's CRS (pixel units for a raster without
    georeferencing), ``row``/``col`` pixel indices. Opens as delimited text in QGIS
    (x and y fields) and in any spreadsheet. Written atomically.

    Parameters
    ----------
    dataset : xarray.Dataset
        A raster curve (``FreeCurve.to_dataset()``, or ``Curve.to_dataset()`` of a
        raster traced along an axis).
    path : str or path-like
    overwrite : bool

    Returns
    -------
    pathlib.Path
    """
    ds = _as_dataset(dataset)
    if not is_raster_curve(ds):
        raise DataError("export_raster_points needs a curve with x and y per point "
                        "(traced in a raster)")
    p = Path(path)
    check_target(p, overwrite=overwrite)
    columns = {N.X: ds[N.X].values, N.Y: ds[N.Y].values}
    if "row" in ds.variables and "col" in ds.variables:
        columns["row"], columns["col"] = ds["row"].values, ds["col"].values
    elif "along_index" in ds.variables and "across_index" in ds.variables:
        # an along-axis raster curve: its index columns under the same names
        a, c = ds["along_index"].values, ds["across_index"].values
        columns["row"], columns["col"] = (a, c) if ds.attrs.get("along_dim") == N.Y else (c, a)
    for name in _RASTER_POINT_COLUMNS[2:]:
        if name in ds.variables and ds[name].dims == (N.POINT,):
            columns[name] = ds[name].values
    cols = list(columns)
    data = [np.asarray(v, dtype=float) for v in columns.values()]
    table = np.column_stack(data)
    table = table[np.all(np.isfinite(table[:, :2]), axis=1)]
    ints = {"flags", "branch"}
    fmts = ["%.3f" if c in (N.X, N.Y, "row", "col") else ("%d" if c in ints else "%.5f")
            for c in cols]

    def _write(tmp: Path) -> None:
        with open(tmp, "w", encoding="ascii", newline="\n") as fh:
            fh.write(",".join(cols) + "\n")
            np.savetxt(fh, table, fmt=fmts, delimiter=",")

    atomic_write(p, _write, what="point CSV")
    return p


def fit_grid_affine(cdp_x: np.ndarray, cdp_y: np.ndarray, *, rtol: float = 0.05):
    """Fit the affine map ``(col, row) -> (x, y)`` of a grid from its cell centres.

    Parameters
    ----------
    cdp_x, cdp_y : ndarray of shape (n_rows, n_cols)
        Map coordinates of the cell centres (NaN where unknown).
    rtol : float
        The largest residual allowed, as a fraction of the smaller bin size.

    Returns
    -------
    affine.Affine or None
        The GDAL-style transform (of the cell corner (0, 0)), or None when the
        coordinates do not define a regular (possibly rotated) grid.
    str
        Why not, when None.
    """
    from affine import Affine

    x = np.asarray(cdp_x, dtype=float)
    y = np.asarray(cdp_y, dtype=float)
    rows, cols = np.indices(x.shape)
    ok = np.isfinite(x) & np.isfinite(y)
    if ok.sum() < 3:
        return None, "fewer than 3 cells have coordinates"
    A = np.column_stack([np.ones(ok.sum()), cols[ok], rows[ok]])
    if np.linalg.matrix_rank(A) < 3:
        return None, ("the cells with coordinates lie on one line (a single inline or "
                      "crossline), so the grid's second axis is unknown")
    px, *_ = np.linalg.lstsq(A, x[ok], rcond=None)
    py, *_ = np.linalg.lstsq(A, y[ok], rcond=None)
    col_size = float(np.hypot(px[1], py[1]))
    row_size = float(np.hypot(px[2], py[2]))
    if min(col_size, row_size) <= 0 or abs(px[1] * py[2] - px[2] * py[1]) < 1e-12 * max(
            col_size * row_size, 1e-300):
        return None, "the coordinates do not vary along both grid axes (all equal or zero?)"
    res = np.hypot(A @ px - x[ok], A @ py - y[ok]).max()
    tol = rtol * min(col_size, row_size)
    if res > tol:
        return None, (f"the coordinates are not a regular grid (largest residual of the "
                      f"affine fit {res:.3g} > {tol:.3g})")
    # centre of cell (col, row) = p0 + p1 * col + p2 * row; corner = centre - half a cell
    return Affine(px[1], px[2], px[0] - 0.5 * (px[1] + px[2]),
                  py[1], py[2], py[0] - 0.5 * (py[1] + py[2])), ""


def _regular_step(c: np.ndarray) -> float | None:
    if c.size < 2:
        return None
    d = np.diff(c)
    if np.allclose(d, d[0], rtol=1e-6, atol=1e-9 * max(1.0, abs(float(c[0])))):
        return float(d[0])
    return None


def export_geotiff(dataset: xr.Dataset | xr.DataArray, path: str | os.PathLike,
                   var: str = "twt", *, crs: str | None = None, nodata: float = -9999.0,
                   overwrite: bool = False) -> Path:
    """Write a horizon grid as a single-band float32 GeoTIFF.

    Parameters
    ----------
    dataset : xarray.Dataset or DataArray
        A surface ``var`` over (iline, xline) with ``cdp_x`` / ``cdp_y`` over (iline,
        xline): rows are inlines, columns crosslines, and the map transform is the
        affine fitted to the CDP coordinates by least squares (a regular, possibly
        rotated survey grid). Or a raster-derived grid over (y, x) with 1-D ``x``,
        ``y`` pixel-centre coords and a ``spatial_ref`` coordinate (its CRS is used).
        A DataArray is used as is.
    path : str or path-like
    var : str
        The variable to write (``"twt"``).
    crs : str, optional
        CRS (WKT, ``"EPSG:xxxx"``) to write; default: the ``spatial_ref`` coordinate's
        ``crs_wkt``, else none (SEG-Y carries no CRS).
    nodata : float
        Value written for NaN cells (and declared as the band's nodata).
    overwrite : bool

    Returns
    -------
    pathlib.Path

    Warns
    -----
    HorizonWarning
        When no affine transform fits the coordinates: the file is written without a
        geotransform (pixel coordinates).
    """
    from .geotiff import write_geotiff

    if isinstance(dataset, xr.DataArray):
        da = dataset
        ds = dataset.to_dataset(name=da.name or var, promote_attrs=True)
    else:
        ds = dataset
        if var not in ds.variables:
            raise DataError(f"var={var!r}: not in the dataset (it has "
                            f"{sorted(map(str, ds.data_vars))})")
        da = ds[var]
    extra = [d for d in da.dims if d not in (N.ILINE, N.XLINE, N.X, N.Y) and da.sizes[d] == 1]
    da = da.squeeze(extra, drop=False) if extra else da
    p = Path(path)
    refuse_inputs(p, _inputs_of(dataset, da))
    check_target(p, overwrite=overwrite)
    tags = {"horizon_var": da.name or var, "units": da.attrs.get("units", "")}
    src = ds.attrs.get(N.SOURCE)
    if src:
        tags["source"] = src
    transform, why = None, ""
    crs_wkt = crs
    if crs_wkt is None and N.SPATIAL_REF in ds.coords:
        crs_wkt = ds[N.SPATIAL_REF].attrs.get("crs_wkt") or None
    if crs_wkt is not None and not crs_wkt.lstrip().upper().startswith(
            ("PROJCS", "GEOGCS", "PROJCRS", "GEOGCRS", "COMPOUNDCRS", "BOUNDCRS")):
        from rasterio.crs import CRS

        try:
            crs_wkt = CRS.from_user_input(crs_wkt).to_wkt()
        except Exception as exc:
            raise DataError(f"crs={crs!r}: not a CRS rasterio understands ({exc})") from exc

    if set(da.dims) == {N.ILINE, N.XLINE}:
        da = da.transpose(N.ILINE, N.XLINE)
        for name in (N.ILINE, N.XLINE):
            c = da[name].values
            tags[f"{name}_first"] = c[0]
            step = _regular_step(c.astype(float))
            if step is not None:
                tags[f"{name}_step"] = step
        if N.CDP_X in da.coords and N.CDP_Y in da.coords:
            cx = da[N.CDP_X].transpose(N.ILINE, N.XLINE).values
            cy = da[N.CDP_Y].transpose(N.ILINE, N.XLINE).values
            transform, why = fit_grid_affine(cx, cy)
        else:
            why = "the grid has no cdp_x / cdp_y coordinates"
        tags["rows"] = "iline"
        tags["cols"] = "xline"
    elif set(da.dims) == {N.Y, N.X}:
        da = da.transpose(N.Y, N.X)
        xs = np.asarray(da[N.X].values, dtype=float) if N.X in da.coords else None
        ys = np.asarray(da[N.Y].values, dtype=float) if N.Y in da.coords else None
        dx = _regular_step(xs) if xs is not None else None
        dy = _regular_step(ys) if ys is not None else None
        if dx is None or dy is None:
            gt = ds[N.SPATIAL_REF].attrs.get("GeoTransform") if N.SPATIAL_REF in ds.coords \
                else None
            if gt and xs is not None and xs.size == 1 and ys is not None and ys.size == 1:
                from affine import Affine

                _c, a, b, _f, d, e = map(float, gt.split())
                transform = Affine(a, b, xs[0] - a / 2, d, e, ys[0] - e / 2)
            else:
                why = "the x / y coordinates are not regularly spaced"
        else:
            from affine import Affine

            transform = Affine(dx, 0.0, xs[0] - dx / 2, 0.0, dy, ys[0] - dy / 2)
    else:
        raise DataError(f"{da.name or var} has dims {da.dims}: expected a grid over "
                        "(iline, xline) or (y, x)")
    if transform is None:
        warnings.warn(f"{os.fspath(path)}: written without a map transform ({why}); "
                      "its pixels are in grid (row, column) units", HorizonWarning,
                      stacklevel=2)
    write_geotiff(p, da.values, transform=transform, crs_wkt=crs_wkt, nodata=nodata,
                  tags=tags)
    return p
