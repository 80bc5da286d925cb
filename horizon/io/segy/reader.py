"""Opening and describing SEG-Y files: :func:`open_segy`, :func:`describe_segy`.
"""
from __future__ import annotations

import os
import warnings
from typing import Literal

import numpy as np
import xarray as xr
from xarray.core import indexing

from horizon import _names as N
from horizon.errors import HorizonWarning

from .._util import display
from .backend import SegyBackendArray
from .geometry import _scan, _Survey


# --------------------------------------------------------------------------------------
# public API
# --------------------------------------------------------------------------------------
def _coords(sv: _Survey) -> dict:
    """The coordinates of a scanned survey: line numbers, the vertical axis, CDP X / Y
    and any extra (inline / crossline numbers of a 2-D line)."""
    units = sv.attrs["measurement_system"]
    coord_attrs = {"units": units if units != "unknown" else ""}
    lat_dims = sv.dims[:-1]
    coords = {}
    for name, vals in sv.axes.items():
        coords[name] = (name, vals, {"long_name": f"{name} number",
                                     "segy_byte": int(sv.line_bytes[name])})
    if sv.vdim == N.TWT:
        vattrs = {"units": "ms", "long_name": "two-way time"}
    else:
        vattrs = {"units": sv.attrs["sample_units"], "long_name": "depth",
                  "positive": "down"}
    coords[sv.vdim] = (sv.vdim, sv.vertical, vattrs)
    coords[N.CDP_X] = (lat_dims, sv.cdp_x, {**coord_attrs,
                                            "long_name": "CDP X coordinate"})
    coords[N.CDP_Y] = (lat_dims, sv.cdp_y, {**coord_attrs,
                                            "long_name": "CDP Y coordinate"})
    coords.update(sv.extra_coords)
    return coords


def open_segy(
    path: str | os.PathLike,
    *,
    iline: int | None = None,
    xline: int | None = None,
    cdp_x: int = 181,
    cdp_y: int = 185,
    cdp: int = 21,
    coord_scalar: int = 71,
    offset_byte: int = 37,
    offset: int | None = None,
    endian: Literal["auto", "big", "little"] = "auto",
    domain: Literal["auto", "time", "depth"] = "auto",
    geometry: Literal["auto", "3d", "2d"] = "auto",
    sample_rate: float | None = None,
    chunks=None,
) -> xr.DataArray:
    """Open a post-stack SEG-Y volume or line lazily as a DataArray.

    Parameters
    ----------
    path : str or path-like
        The SEG-Y file: either byte order, sample formats 1, 2, 3, 5, 6, 7, 8, 9, 10,
        11, 12, 15, 16 (and 4 when it holds 4-byte floats, read as segyio does), extended
        textual headers (a count, or -1 with stanzas ended by ``((SEG: EndText))``),
        rev-2 additional trace headers.
    iline, xline : int, optional
        First bytes of the inline and crossline numbers in the trace header. When
        neither is given, the pairs 189/193 (rev 1), 9/21 and 5/17 are tried and the
        one that gives a filled regular grid is used (189/193 when none does); if two
        give different grids the file is refused as ambiguous.
    cdp_x, cdp_y : int
        First bytes of the CDP X and Y coordinates (181, 185).
    cdp : int
        First byte of the CDP (ensemble) number, used for 2-D lines (21).
    coord_scalar : int
        First byte of the coordinate scalar (71). SEG-Y rule: a positive scalar
        multiplies the stored integers, a negative one divides by its magnitude,
        0 means 1.
    offset_byte : int
        First byte of the source-receiver offset (37), which tells pre-stack traces
        at one location apart.
    offset : int, optional
        Open a pre-stack file at this one offset. Without it a pre-stack file (several
        traces per inline/crossline, with different offsets) is refused.
    endian : {"auto", "big", "little"}
        Byte order. ``"auto"``: the rev-2 byte-order word (bytes 3297-3300), else the
        order in which the sample format code (bytes 3225-3226) is valid.
    domain : {"auto", "time", "depth"}
        The vertical domain. SEG-Y has no standard field for it (the binary
        header's measurement system, bytes 3255-3256, gives the unit of lengths,
        metres or feet, not the domain), so ``"auto"`` reads the text header
        ("DOMAIN: DEPTH", "PSDM", "DEPTH MIGRATED", ...) and falls back to time.
    geometry : {"auto", "3d", "2d"}
        ``"auto"`` gives a 3-D grid when the inline/crossline bytes hold unique
        non-zero pairs (a file of one inline gives an ``iline`` dim of length 1),
        else a 2-D line over the CDP numbers, else (with a warning) a line of the
        traces numbered 1..N in file order. ``"2d"`` forces a line (over CDP
        numbers, or trace numbers 1..N when those are not unique).
    sample_rate : float, optional
        Overrides the header's sample interval (ms, or m / ft in depth). Without it
        the binary header's interval (bytes 3217-3218) is used, the first trace
        header's (bytes 117-118) when the binary one is not positive (a warning when
        both are set and disagree), and 4 ms with a warning when neither is valid.
    chunks : optional
        If given, return a dask-backed array chunked like this (needs dask).

    Returns
    -------
    xarray.DataArray
        Named ``"data"``, float32 (float64 for 4- and 8-byte integers and 8-byte
        floats); dims ``(iline, xline, twt)`` of shape (n_iline, n_xline, n_samples)
        for a 3-D volume, ``(cdp, twt)`` for a line, with ``depth`` instead of
        ``twt`` in depth. Coords: ``iline``, ``xline`` / ``cdp`` (int64 line numbers
        on the regular grid), ``twt`` in ms (delay recording time, scaled by bytes
        215-216, + k * sample interval) or ``depth`` in m/ft, and ``cdp_x``,
        ``cdp_y`` (float64, scalar applied, NaN where a trace is missing) over
        (iline, xline) or (cdp,). Missing traces are NaN. Attrs (JSON-safe scalars
        and strings): ``source`` (absolute path), ``text_header``, ``sample_rate``,
        ``sample_units``, ``domain``, ``geometry``, ``sorting`` ("iline", "xline",
        "cdp" or "unsorted"), ``segy_format``, ``endian``,
        ``n_extended_text_headers``, ``measurement_system``, ``n_traces``,
        ``n_missing_traces`` and the header byte locations used.

    Raises
    ------
    HorizonIOError
        The file is missing, empty, truncated, not SEG-Y, pre-stack (without
        ``offset``), holds duplicate traces, or its headers do not give a geometry
        with the bytes given.

    Examples
    --------
    >>> da = open_segy("f3.sgy")                      # doctest: +SKIP
    >>> section = da.sel(iline=120).load()  # reads 18 traces only  # doctest: +SKIP
    """
    sv = _scan(path, iline=iline, xline=xline, cdp_x=cdp_x, cdp_y=cdp_y, cdp=cdp,
               coord_scalar=coord_scalar, offset_byte=offset_byte, offset=offset,
               domain=domain, geometry=geometry, sample_rate=sample_rate, endian=endian)
    backend = SegyBackendArray(sv.layout, sv.trace_map, sv.out_dtype)
    var = xr.Variable(sv.dims, indexing.LazilyIndexedArray(backend))
    coords = _coords(sv)
    # the DataArray constructor deep-copies its coords (CDP X / Y: 16 bytes per trace);
    # coords assigned afterwards as Variables are kept as they are
    grid_names = [k for k in coords if k not in sv.axes and k != sv.vdim]
    da = xr.DataArray(var, coords={k: v for k, v in coords.items() if k not in grid_names},
                      name=N.DATA_VAR, attrs=sv.attrs)
    da = da.assign_coords({k: xr.Variable(*coords[k]) for k in grid_names})
    da.set_close(backend.close)
    if chunks is not None:
        try:
            import dask  # noqa: F401
        except ImportError as exc:
            raise ImportError("open_segy(chunks=...) needs dask: "
                              "pip install 'horizon[distributed]'") from exc
        da = da.chunk(chunks)
        da.set_close(backend.close)
    return da


def describe_segy(path, *, n_sample_traces: int = 64, **kwargs) -> dict:
    """Geometry, coordinate ranges, layout and an approximate value range of a SEG-Y file.

    The value range is computed from at most ``n_sample_traces`` traces spread
    evenly through the file, so it is cheap for big volumes (and approximate).
    Keyword arguments go to :func:`open_segy`; its warnings (sample interval, format,
    geometry fallbacks) are re-issued and listed under ``"warnings"``.
    """
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", HorizonWarning)
        da = open_segy(path, **kwargs)
    notes = []
    for w in caught:  # re-issued for the caller, and listed in the description
        warnings.warn_explicit(w.message, w.category, w.filename, w.lineno)
        if issubclass(w.category, HorizonWarning):
            notes.append(str(w.message).removeprefix(f"{display(path)}: "))
    try:
        backend = da.variable._data.array
        tm = backend.trace_map
        n = da.attrs["n_traces"]
        take = np.unique(np.linspace(0, n - 1, min(n, n_sample_traces)).astype(np.int64))
        v = backend.read_traces(take).astype(float).ravel()
        v = v[np.isfinite(v)]
        vdim = da.dims[-1]
        a = da.attrs
        out = {
            "path": display(path),
            "format": "segy",
            "geometry": a["geometry"],
            "dims": {d: int(s) for d, s in zip(da.dims, da.shape, strict=True)},
            "sorting": a["sorting"],
            "domain": a["domain"],
            "n_traces": int(n),
            "n_missing_traces": int((tm < 0).sum()),
            "sample_rate": a["sample_rate"],
            "sample_units": a["sample_units"],
            "segy_format": f"{a['segy_format']} ({a['segy_format_name']})",
            "endian": f"{a['endian']} ({a['endian_source']})",
            "extended_text_headers": int(a["n_extended_text_headers"]),
            "header_bytes": {
                "iline": a["iline_byte"], "xline": a["xline_byte"],
                "cdp_x": a["cdp_x_byte"], "cdp_y": a["cdp_y_byte"],
                "coord_scalar": a["coord_scalar_byte"], "offset": a["offset_byte"],
                "cdp": a["cdp_byte"],
                "lines": a["line_bytes_source"]},
            "crs": None,
        }
        if a["n_additional_trace_headers"]:
            out["additional_trace_headers"] = int(a["n_additional_trace_headers"])
        if "offset" in a:
            out["offset"] = f"{a['offset']} (of {a['n_offsets']} offsets)"
        for d in da.dims[:-1]:
            c = da[d].values
            out[d] = {"min": int(c.min()), "max": int(c.max()),
                      "step": int(np.diff(c).min()) if c.size > 1 else 0}
        vv = da[vdim].values
        out[vdim] = {"min": float(vv[0]), "max": float(vv[-1]),
                     "step": float(a["sample_rate"]), "units": a["sample_units"]}
        for c in (N.CDP_X, N.CDP_Y):
            arr = da[c].values
            fin = arr[np.isfinite(arr)]
            out[c] = ({"min": float(fin.min()), "max": float(fin.max())} if fin.size
                      else None)
        out["value_range"] = ({"min": float(v.min()), "max": float(v.max()),
                               "n_traces_sampled": int(take.size)} if v.size else None)
        if notes:
            out["warnings"] = notes
        return out
    finally:
        da.close()
