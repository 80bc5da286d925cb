"""Attributes along horizons, and isochrons between them.

:func:`attributes` samples a volume along one or several traced horizons and returns
the maps interpreters look at: amplitude, RMS amplitude in a window, a waveform
similarity (coherence along the horizon), dip and azimuth; :func:`isochrons` gives the
thickness between consecutive horizons. Both accept a :class:`horizon.Surface`, the
result of :func:`horizon.trace_surfaces`, a Dataset written by either, or a DataArray
of twt over ``(iline, xline)`` (as :func:`horizon.io.open_surface` returns).
"""

from __future__ import annotations

import itertools
import math

import numpy as np

from . import _names as N
from .errors import DataError, ParameterError

__all__ = ["attributes", "dip_azimuth", "isochrons", "rms_along", "similarity_along"]

_VERT = (N.TWT, N.DEPTH, N.SAMPLES)


def _as_dataset(result):
    import xarray as xr

    if hasattr(result, "to_dataset") and not isinstance(result, (xr.Dataset, xr.DataArray)):
        result = result.to_dataset()
    if isinstance(result, xr.DataArray):
        result = result.to_dataset(name=result.name or N.TWT, promote_attrs=True)
    if not isinstance(result, xr.Dataset):
        raise DataError(f"expected a traced surface, a Dataset or a twt DataArray; got "
                        f"{type(result).__name__}")
    return result


def _vertical_name(ds) -> str:
    for v in _VERT:
        if v in ds.data_vars:
            return v
    raise DataError(f"the result has no twt / depth variable ({sorted(map(str, ds.data_vars))})")


def _cubic(vol: np.ndarray, z: np.ndarray) -> np.ndarray:
    """Keys cubic interpolation of every trace ``vol[i, j, :]`` at ``z[i, j]`` (NaN out)."""
    from .surface import _cubic_at

    ns = vol.shape[2]
    out = _cubic_at(vol, np.where((z >= 0) & (z <= ns - 1), z, np.nan))
    return out


def rms_along(vol: np.ndarray, z: np.ndarray, half: int) -> np.ndarray:
    """RMS amplitude of ``vol`` over ``z - half .. z + half`` samples (cubic, 1-sample steps).

    Parameters
    ----------
    vol : ndarray of shape (n_il, n_xl, n_samples)
    z : ndarray of shape (n_il, n_xl)
        Horizon in fractional sample index (NaN where undefined).
    half : int
        Half window in samples.

    Returns
    -------
    ndarray of shape (n_il, n_xl)
        NaN where the horizon is undefined or the window leaves the trace.
    """
    acc = np.zeros(z.shape)
    for k in range(-half, half + 1):
        a = _cubic(vol, z + k)
        acc += a * a
    return np.sqrt(acc / (2 * half + 1))


def _windows(vol: np.ndarray, z: np.ndarray, half: int) -> np.ndarray:
    """(n_il, n_xl, 2 half + 1) windows of the traces centred on the horizon."""
    return np.stack([_cubic(vol, z + k) for k in range(-half, half + 1)], axis=-1)


def similarity_along(vol: np.ndarray, z: np.ndarray, half: int) -> np.ndarray:
    """Mean cosine between the window at each point and those of its 4 neighbours.

    Each window (``2 half + 1`` samples, centred on the horizon at that trace) is
    compared with the neighbours' windows centred on *their* horizon positions, so a
    continuous pick scores near 1 and a cycle skip or a pick across a fault low.

    Parameters
    ----------
    vol : ndarray, shape (n_il, n_xl, n_samples)
        The volume, data units.
    z : ndarray, shape (n_il, n_xl)
        The horizon (samples, fractional), NaN where undefined.
    half : int
        Half window (samples).

    Returns
    -------
    ndarray of shape (n_il, n_xl)
        In [-1, 1]; NaN where the horizon or every neighbour is undefined.
    """
    w = _windows(vol, z, half)
    norm = np.sqrt(np.sum(w * w, axis=-1))
    acc = np.zeros(z.shape)
    cnt = np.zeros(z.shape)
    ni, nx = z.shape
    for di, dj in ((1, 0), (-1, 0), (0, 1), (0, -1)):
        a = (slice(max(di, 0), ni + min(di, 0)), slice(max(dj, 0), nx + min(dj, 0)))
        b = (slice(max(-di, 0), ni + min(-di, 0)), slice(max(-dj, 0), nx + min(-dj, 0)))
        with np.errstate(invalid="ignore", divide="ignore"):
            c = np.sum(w[a] * w[b], axis=-1) / (norm[a] * norm[b])
        ok = np.isfinite(c)
        acc[b] += np.where(ok, c, 0.0)
        cnt[b] += ok
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(cnt > 0, acc / cnt, np.nan)


def dip_azimuth(t: np.ndarray, cdp_x: np.ndarray | None = None,
                cdp_y: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray, str]:
    """Dip magnitude and azimuth of a horizon ``t(iline, xline)``.

    Parameters
    ----------
    t : ndarray of shape (n_il, n_xl)
        Horizon time (or depth), NaN where undefined.
    cdp_x, cdp_y : ndarray of shape (n_il, n_xl), optional
        Map coordinates. With them, dip is in units of ``t`` per map unit and the
        azimuth is that of the down-dip direction (``t`` increasing), in degrees
        clockwise from map north, [0, 360). Without them the iline index is "north"
        and the xline index "east", and dip is per trace.

    Returns
    -------
    dip, azimuth : ndarray of shape (n_il, n_xl)
    units : str
        ``"per map unit"`` or ``"per trace"``.
    """
    t = np.asarray(t, dtype=float)
    ni, nx = t.shape
    with np.errstate(invalid="ignore"):
        gi = np.gradient(t, axis=0) if ni > 1 else np.full_like(t, np.nan)
        gj = np.gradient(t, axis=1) if nx > 1 else np.full_like(t, np.nan)
    if cdp_x is not None and cdp_y is not None and ni > 1 and nx > 1:
        from .io.grids import grid_geometry

        g = grid_geometry(cdp_x, cdp_y)
        r = math.radians(g["rotation"])
        # d(x, y)/di and d(x, y)/dj of the survey grid
        ex = np.array([g["xinc"] * math.cos(r), g["xinc"] * math.sin(r)])
        ey = np.array([-g["yinc"] * g["yflip"] * math.sin(r),
                       g["yinc"] * g["yflip"] * math.cos(r)])
        J = np.column_stack([ex, ey])  # [[dx/di, dx/dj], [dy/di, dy/dj]]
        Jinv_T = np.linalg.inv(J).T
        gx = Jinv_T[0, 0] * gi + Jinv_T[0, 1] * gj
        gy = Jinv_T[1, 0] * gi + Jinv_T[1, 1] * gj
        units = "per map unit"
    else:
        gx, gy = gj, gi  # xline index = east, iline index = north
        units = "per trace"
    dip = np.hypot(gx, gy)
    az = np.degrees(np.arctan2(gx, gy)) % 360.0
    az = np.where(dip > 0, az, np.where(np.isfinite(dip), 0.0, np.nan))
    return dip, az, units


def _sample_index(ds, vname: str, volume) -> np.ndarray:
    if "sample_index" in ds.data_vars:
        return np.asarray(ds["sample_index"].values, dtype=float)
    t = np.asarray(ds[vname].values, dtype=float)
    vdims = [d for d in volume.dims if d in _VERT]
    if not vdims or vdims[0] not in volume.coords:
        return t
    c = np.asarray(volume[vdims[0]].values, dtype=float)
    return np.interp(t, c, np.arange(c.size), left=np.nan, right=np.nan) * np.where(
        np.isfinite(t), 1.0, np.nan)


def _volume_on(ds, volume):
    """The volume as (iline, xline, vertical), on the result's traces."""
    if not hasattr(volume, "dims"):
        arr = np.asarray(volume)
        if arr.ndim != 3 or arr.shape[:2] != (ds.sizes.get(N.ILINE), ds.sizes.get(N.XLINE)):
            raise DataError(f"volume of shape {arr.shape} does not fit the result's grid "
                            f"{(ds.sizes.get(N.ILINE), ds.sizes.get(N.XLINE))}")
        return arr
    vdims = [d for d in volume.dims if d not in (N.ILINE, N.XLINE)]
    if len(volume.dims) != 3 or len(vdims) != 1:
        raise DataError(f"volume has dims {tuple(map(str, volume.dims))}: expected "
                        "(iline, xline, twt|depth|samples)")
    v = volume.transpose(N.ILINE, N.XLINE, vdims[0])
    il, xl = ds[N.ILINE].values, ds[N.XLINE].values
    if v.sizes[N.ILINE] != il.size or v.sizes[N.XLINE] != xl.size or not (
            np.array_equal(v[N.ILINE].values, il) and np.array_equal(v[N.XLINE].values, xl)):
        try:
            v = v.sel({N.ILINE: il, N.XLINE: xl})
        except KeyError as exc:
            raise DataError(f"the result's ilines / xlines are not all in the volume "
                            f"({exc})") from None
    return np.asarray(v.values)


def isochrons(result):
    """Thickness between consecutive horizons (lower minus upper).

    Parameters
    ----------
    result : Surfaces or xarray.Dataset
        Two or more horizons over ``(horizon, iline, xline)`` (a result of
        :func:`horizon.trace_surfaces` or its dataset).

    Returns
    -------
    xarray.DataArray
        ``isochron`` over ``(interval, iline, xline)`` in the vertical units (ms for
        twt), with ``interval`` labels ``"upper-lower"``; NaN where either is undefined.
    """
    import xarray as xr

    ds = _as_dataset(result)
    v = _vertical_name(ds)
    if "horizon" not in ds.dims or ds.sizes["horizon"] < 2:
        raise DataError("isochrons need at least two horizons (a result of trace_surfaces)")
    t = ds[v].transpose("horizon", N.ILINE, N.XLINE)
    names = [str(h) for h in ds["horizon"].values]
    th = t.values[1:] - t.values[:-1]
    labels = [f"{a}-{b}" for a, b in itertools.pairwise(names)]
    coords = {k: c for k, c in t.coords.items() if "horizon" not in c.dims}
    coords["interval"] = labels
    out = xr.DataArray(th, dims=("interval", N.ILINE, N.XLINE), coords=coords,
                       name="isochron")
    out.attrs.update(long_name="thickness between consecutive horizons",
                     units=ds[v].attrs.get("units", ""))
    return out


def attributes(result, volume, *, window: float | None = None, similarity_window: float |
               None = None):
    """Attributes of a volume along each horizon, as dataset variables.

    Parameters
    ----------
    result : Surface, trace_surfaces result, Dataset or DataArray
        The horizon(s): twt (or depth) over ``(iline, xline)`` or
        ``(horizon, iline, xline)``.
    volume : xarray.DataArray or ndarray of shape (n_il, n_xl, n_samples)
        The volume the attributes are taken from (same traces as the result, or a
        superset: it is selected on the result's ilines / xlines).
    window : float, optional
        Full length of the RMS window in the vertical units (ms); default: 5 samples.
    similarity_window : float, optional
        Full length of the waveform window for the similarity; default: 9 samples.

    Returns
    -------
    xarray.Dataset
        The result's vertical variable and, over the same dims: ``amplitude``
        (cubic interpolation at the horizon), ``rms_amplitude``, ``similarity`` (mean
        cosine with the 4 neighbours' windows on their horizon positions), ``dip``
        (vertical units per map unit with cdp_x/cdp_y, else per trace), ``azimuth``
        (of down-dip, degrees clockwise from north); with several horizons also
        ``isochron`` over ``(interval, iline, xline)``.
    """

    ds = _as_dataset(result)
    v = _vertical_name(ds)
    arr = _volume_on(ds, volume)
    if arr.dtype not in (np.float32, np.float64):
        arr = arr.astype(np.float64)
    step = 1.0
    if hasattr(volume, "dims"):
        vd = next(d for d in volume.dims if d not in (N.ILINE, N.XLINE))
        if vd in volume.coords and volume.sizes[vd] > 1:
            step = float(np.median(np.diff(np.asarray(volume[vd].values, dtype=float))))
    for name, val in (("window", window), ("similarity_window", similarity_window)):
        if val is not None and not (isinstance(val, (int, float)) and val > 0):
            raise ParameterError(f"{name}={val!r}: expected a positive length in the "
                                 "volume's vertical units")
    h_rms = 2 if window is None else max(0, round(window / step / 2))
    h_sim = 4 if similarity_window is None else max(1, round(similarity_window / step / 2))
    multi = "horizon" in ds.dims
    dims2 = (N.ILINE, N.XLINE)
    zz = _sample_index(ds, v, volume) if hasattr(volume, "dims") else np.asarray(
        ds["sample_index"].values if "sample_index" in ds else ds[v].values, dtype=float)
    tt = np.asarray(ds[v].values, dtype=float)
    if not multi:
        zz, tt = zz[None], tt[None]
    cx = ds[N.CDP_X].transpose(*dims2).values if N.CDP_X in ds.coords else None
    cy = ds[N.CDP_Y].transpose(*dims2).values if N.CDP_Y in ds.coords else None
    out = {k: [] for k in ("amplitude", "rms_amplitude", "similarity", "dip", "azimuth")}
    units = "per trace"
    for z, t in zip(zz, tt):
        out["amplitude"].append(_cubic(arr, z))
        out["rms_amplitude"].append(rms_along(arr, z, h_rms))
        out["similarity"].append(similarity_along(arr, z, h_sim))
        d, a, units = dip_azimuth(t, cx, cy)
        out["dip"].append(d)
        out["azimuth"].append(a)
    dims = (("horizon",) if multi else ()) + dims2
    res = ds[[v]].copy()
    if multi:
        res[v] = ds[v].transpose("horizon", *dims2)
    for k, vals in out.items():
        arr_k = np.stack(vals) if multi else vals[0]
        res[k] = (dims, arr_k)
    vunits = ds[v].attrs.get("units", "")
    res["amplitude"].attrs["long_name"] = "amplitude at the horizon"
    res["rms_amplitude"].attrs.update(long_name="RMS amplitude in a window",
                                      window_samples=2 * h_rms + 1)
    res["similarity"].attrs.update(long_name="mean cosine of the waveform with the 4 "
                                   "neighbours' along the horizon",
                                   window_samples=2 * h_sim + 1)
    res["dip"].attrs.update(long_name="dip magnitude", units=f"{vunits} {units}".strip())
    res["azimuth"].attrs.update(long_name="azimuth of down-dip, clockwise from north",
                                units="degree")
    if multi and ds.sizes["horizon"] > 1:
        res["isochron"] = isochrons(ds)
    res.attrs = {k: val for k, val in ds.attrs.items()}
    res.attrs["title"] = "horizon attributes"
    return res
