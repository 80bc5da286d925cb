"""Preparation of a surface trace (:func:`horizon.surface.trace_surface`).

The input volume and its geometry (:func:`_prepare_input`), the seed in index units
(:func:`_seed_index`), the region of interest as a trace mask or a bounding box
(:func:`_roi_mask`, :func:`_roi_crop`), the dominant period near the seed
(:func:`dominant_period`) and the cubic amplitude at a surface (:func:`_cubic_at`).
Moved out of :mod:`horizon.surface`, which re-imports every name.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import numpy as np

from .. import _names
from ..bricks import LazyVolume, is_lazy
from ..errors import DataError, ParameterError, SeedError
from .inputs import _is_dataarray, _seed_from_mapping, _seed_from_sequence

_VERTICAL = (_names.TWT, _names.DEPTH, _names.SAMPLES, "time", "z", "sample")


# ----------------------------------------------------------------------------------
# input handling
# ----------------------------------------------------------------------------------
def _prepare_input(volume) -> tuple[np.ndarray, dict]:
    """-> (array (il, xl, sample) float, geometry dict)."""
    g: dict[str, Any] = {}
    if _is_dataarray(volume):
        da = volume
        if da.ndim != 3:
            raise DataError(
                f"trace_surface needs a 3-D volume (iline, xline, twt|depth|samples); "
                f"got dims {tuple(da.dims)}")
        dims = [str(d) for d in da.dims]
        vert = [d for d in dims if d in _VERTICAL]
        if _names.ILINE in dims and _names.XLINE in dims and len(vert) == 1:
            da = da.transpose(_names.ILINE, _names.XLINE, vert[0])
        elif len(vert) == 1 and dims[2] == vert[0]:
            pass  # other names for the lateral dims: keep the order
        else:
            raise DataError(
                f"cannot tell the axes of a volume with dims {tuple(dims)}: expected "
                "(iline, xline, twt|depth|samples), as open_segy returns")
        dims = [str(d) for d in da.dims]
        g["dims"] = dims
        g["vdim"] = dims[2]
        g["il"] = _coord_values(da, dims[0])
        g["xl"] = _coord_values(da, dims[1])
        vc = _coord_values(da, dims[2])
        g["vcoord"] = vc if dims[2] in da.coords else None
        g["vstep"] = float(np.median(np.diff(vc))) if vc.size > 1 and dims[2] in da.coords \
            else 1.0
        units = (da[dims[2]].attrs.get("units") if dims[2] in da.coords else None) or \
            da.attrs.get(f"units_{dims[2]}")
        if not units:
            units = {"twt": "ms", "depth": "m"}.get(dims[2], "samples")
        if g["vcoord"] is None:
            units = "samples"
        g["vunits"] = str(units)
        aux = {}
        for name, c in da.coords.items():
            if name in dims:
                continue
            if tuple(c.dims) == (dims[0], dims[1]):
                aux[str(name)] = np.asarray(c.values)
        g["aux"] = aux
        for key in ("source", "source_path", "path"):
            if key in da.attrs:
                g["source"] = str(da.attrs[key])
                break
        if "source" not in g and "source" in getattr(da, "encoding", {}):
            g["source"] = str(da.encoding["source"])
        if is_lazy(da):
            # a SEG-Y / Zarr / dask-backed volume stays where it is: the tracer reads
            # bricks of it (horizon.bricks), never the whole volume
            arr = LazyVolume(da)
        else:
            arr = _as_volume_array(da.values)
    else:
        arr = _as_volume_array(volume)
        if arr.ndim != 3:
            raise DataError(
                f"trace_surface needs a 3-D array (iline, xline, sample); got shape "
                f"{arr.shape}")
        g["dims"] = [_names.ILINE, _names.XLINE, _names.SAMPLES]
        g["vdim"] = _names.SAMPLES
        g["il"] = np.arange(arr.shape[0])
        g["xl"] = np.arange(arr.shape[1])
        g["vcoord"] = None
        g["vstep"] = 1.0
        g["vunits"] = "samples"
        g["aux"] = {}
    if arr.size == 0 or arr.shape[0] < 1 or arr.shape[1] < 1 or arr.shape[2] < 4:
        raise DataError(f"volume of shape {arr.shape} is too small to trace")
    if arr.shape[0] < 2 and arr.shape[1] < 2:
        raise DataError(f"volume of shape {arr.shape} has a single trace: nothing to trace")
    return arr, g


def _as_volume_array(values) -> np.ndarray:
    """float32 / float64 kept as they are (no copy of a large volume), else float64."""
    arr = np.asarray(values)
    if arr.dtype.kind not in "fiub":
        raise DataError(f"volume must be numeric; got dtype {arr.dtype}")
    if arr.dtype not in (np.float32, np.float64):
        arr = arr.astype(np.float64)
    return arr


def _coord_values(da, dim: str) -> np.ndarray:
    if dim in da.coords:
        return np.asarray(da[dim].values)
    return np.arange(da.sizes[dim])


def _seed_index(seed, shape, g, is_da: bool) -> tuple[int, int, float]:
    dims = tuple(g["dims"])
    if isinstance(seed, Mapping):
        coords = [np.asarray(g["il"]), np.asarray(g["xl"]),
                  g["vcoord"] if g["vcoord"] is not None else np.arange(shape[2])]
        idx = _seed_from_mapping(seed, dims, coords, integer_dims=(0, 1))
    else:
        vals = _seed_from_sequence(
            seed, shape, ("iline index", "xline index", "sample"), what="volume",
            hint=f", e.g. {{'{dims[0]}': ..., '{dims[1]}': ..., '{dims[2]}': ...}}")
        for v, name in zip(vals[:2], ("iline index", "xline index")):
            if v != int(v):
                raise SeedError(f"seed {name}={v:g} must be a whole trace index")
        idx = vals
    i0, j0 = round(idx[0]), round(idx[1])
    s0 = min(max(float(idx[2]), 0.0), shape[2] - 1.0)
    return i0, j0, s0


def _roi_mask(roi, shape2, g) -> np.ndarray | None:
    """Boolean (n_il, n_xl): True inside the region of interest."""
    if roi is None:
        return None
    ni, nx = shape2
    il = np.asarray(g["il"], dtype=float)
    xl = np.asarray(g["xl"], dtype=float)
    if isinstance(roi, Mapping):
        d0, d1 = g["dims"][0], g["dims"][1]
        unknown = set(roi) - {d0, d1}
        if unknown:
            raise ParameterError(f"roi has unknown dimension(s) {sorted(unknown)}; "
                                 f"use {d0!r} and/or {d1!r}")
        m = np.ones((ni, nx), bool)
        for dim, c, ax in ((d0, il, 0), (d1, xl, 1)):
            if dim not in roi:
                continue
            try:
                a, b = (float(v) for v in roi[dim])
            except (TypeError, ValueError):
                raise ParameterError(f"roi[{dim!r}]={roi[dim]!r}: expected a (low, high) "
                                     "pair of coordinates") from None
            lo, hi = min(a, b), max(a, b)
            inside = (c >= lo) & (c <= hi)
            m &= inside[:, None] if ax == 0 else inside[None, :]
        return m
    try:
        arr = np.asarray(roi, dtype=float)
    except (TypeError, ValueError):
        raise ParameterError(f"roi={roi!r}: expected an index box (il0, il1, xl0, xl1), "
                             "a mapping {'iline': (a, b), 'xline': (c, d)} or a polygon of "
                             "(iline, xline) vertices") from None
    if arr.ndim == 1 and arr.size == 4:
        il0, il1, xl0, xl1 = (round(v) for v in arr)
        m = np.zeros((ni, nx), bool)
        m[max(min(il0, il1), 0): max(il0, il1) + 1, max(min(xl0, xl1), 0): max(xl0, xl1) + 1] = True
        return m
    if arr.ndim == 2 and arr.shape[1] == 2 and arr.shape[0] >= 3:
        I, X = np.meshgrid(il, xl, indexing="ij")
        return _point_in_polygon(I.ravel(), X.ravel(), arr).reshape(ni, nx)
    raise ParameterError(f"roi of shape {arr.shape}: expected an index box (il0, il1, xl0, "
                         "xl1) (inclusive), a coordinate mapping or a polygon (N >= 3 "
                         "vertices (iline, xline) in coordinates)")


def _point_in_polygon(px: np.ndarray, py: np.ndarray, poly: np.ndarray) -> np.ndarray:
    """Even-odd rule, points on the boundary count as inside (vectorised)."""
    inside = np.zeros(px.shape, bool)
    on_edge = np.zeros(px.shape, bool)
    n = poly.shape[0]
    for k in range(n):
        x1, y1 = poly[k]
        x2, y2 = poly[(k + 1) % n]
        cond = (y1 > py) != (y2 > py)
        with np.errstate(divide="ignore", invalid="ignore"):
            xint = x1 + (py - y1) * (x2 - x1) / (y2 - y1)
        inside ^= cond & (px < xint)
        # boundary
        cross = (px - x1) * (y2 - y1) - (py - y1) * (x2 - x1)
        within = ((px >= min(x1, x2) - 1e-9) & (px <= max(x1, x2) + 1e-9)
                  & (py >= min(y1, y2) - 1e-9) & (py <= max(y1, y2) + 1e-9))
        on_edge |= within & (np.abs(cross) <= 1e-9 * max(1.0, abs(x2 - x1) + abs(y2 - y1)))
    return inside | on_edge


# ----------------------------------------------------------------------------------
# period
# ----------------------------------------------------------------------------------
def dominant_period(data: np.ndarray, valid_tr: np.ndarray, i0: int, j0: int,
                    s0: float | None = None, radius: int = 3, half_length: int = 32) -> float:
    """Dominant period (samples) from the mean amplitude spectrum of traces near a seed.

    Parameters
    ----------
    data : ndarray of shape (n_il, n_xl, n_samples)
        Normalised volume (invalid samples 0).
    valid_tr : ndarray of bool of shape (n_il, n_xl)
        Traces that may be used.
    i0, j0 : int
        Seed trace.
    s0 : float, optional
        Seed sample: the spectrum is taken over a Hann-tapered window of
        ``2 * half_length + 1`` samples around it (the event the seed is on dominates),
        else over the whole trace.
    radius : int
        Traces within this many lines of the seed are used.

    Returns
    -------
    float
        ``n_fft / k_peak`` with a parabolic refinement of the spectral peak; clipped to
        [2, window length].
    """
    _ni, _nx, ns = data.shape
    sl = (slice(max(i0 - radius, 0), i0 + radius + 1), slice(max(j0 - radius, 0), j0 + radius + 1))
    tr = data[sl][valid_tr[sl]]
    if tr.size == 0:
        tr = data[i0, j0][None]
    if s0 is not None and ns > 2 * half_length + 1:
        a = round(s0) - half_length
        a = min(max(a, 0), ns - 2 * half_length - 1)
        tr = tr[:, a: a + 2 * half_length + 1]
    n = tr.shape[1]
    tr = tr - tr.mean(axis=1, keepdims=True)
    tr = tr * np.hanning(n)[None]
    nfft = max(512, 1 << math.ceil(math.log2(8 * n)))
    spec = np.abs(np.fft.rfft(tr, n=nfft, axis=1)).mean(axis=0)
    spec[0] = 0.0
    k = int(np.argmax(spec))
    if 0 < k < spec.size - 1:
        a, b, c = spec[k - 1], spec[k], spec[k + 1]
        den = a - 2 * b + c
        kk = k + (0.5 * (a - c) / den if den != 0 else 0.0)
    else:
        kk = float(max(k, 1))
    return float(min(max(nfft / max(kk, 1e-9), 2.0), float(n)))


def _cubic_at(vol: np.ndarray, z: np.ndarray) -> np.ndarray:
    """Keys cubic interpolation of every trace ``vol[i, j, :]`` at ``z[i, j]``.

    One parallel kernel pass (:func:`horizon.kernels.surface.cubic_at`; the NumPy
    version, :func:`horizon.reference.cubic_at`, built a dozen point-sized temporaries
    and cost about as much as tracing the surface's inlines on 2 cores)."""
    from ..kernels import surface as KS

    vol = np.asarray(vol)
    if vol.dtype not in (np.float32, np.float64):
        vol = vol.astype(np.float64)
    out = np.empty(vol.shape[:2])
    KS.cubic_at(np.ascontiguousarray(vol), np.ascontiguousarray(z, dtype=np.float64), out)
    return out


def _roi_crop(roi, g, shape2, i0, j0, s0):
    """-> (il slice, xl slice, roi mask of the box), or None when the box is the grid.

    The seed must be inside the region (checked here, before anything is read)."""
    roi_m = _roi_mask(roi, shape2, g)
    if not roi_m[i0, j0]:
        raise SeedError(f"seed {_seed_where(g, i0, j0, s0)} is outside the region of "
                        "interest")
    rows = np.flatnonzero(roi_m.any(axis=1))
    cols = np.flatnonzero(roi_m.any(axis=0))
    if rows.size == shape2[0] and cols.size == shape2[1]:
        return None
    a, b = int(rows[0]), int(rows[-1]) + 1
    c, d = int(cols[0]), int(cols[-1]) + 1
    return slice(a, b), slice(c, d), roi_m[a:b, c:d]


def _seed_where(g, i0, j0, s0) -> str:
    il, xl = g["il"], g["xl"]
    return (f"({g['dims'][0]}={il[i0]}, {g['dims'][1]}={xl[j0]}, sample {s0:g}; "
            f"index ({i0}, {j0}))")
