"""SEG-Y post-stack volumes and lines as lazy :class:`xarray.DataArray` objects.

The reader scans the trace headers once (inline, crossline, CDP number, CDP X/Y and the
coordinate scalar, a few integers per trace), builds the regular grid from the header
values and a ``(iline, xline) -> trace index`` map, and returns a DataArray whose data
is a lazy :class:`SegyBackendArray`: selecting one inline reads only that inline's
traces. Missing traces (irregular surveys) read as NaN. The file is opened through
xarray's :class:`~xarray.backends.CachingFileManager`, so the array pickles as a path
(not a handle) and ``DataArray.close()`` closes the file.

Names follow segysak: dims ``iline``, ``xline`` (``cdp`` for 2-D lines) and ``twt``
(ms) or ``depth`` (m or ft); coords ``cdp_x`` and ``cdp_y``; variable ``data``.
"""

from __future__ import annotations

import os
import re
import struct
from dataclasses import dataclass, field
from typing import Literal

import numpy as np
import xarray as xr
from xarray.backends import BackendArray
from xarray.core import indexing

from horizon import _names as N
from horizon.errors import HorizonIOError, ParameterError

from ._util import check_readable, check_sample_rate, display

__all__ = ["SegyBackendArray", "describe_segy", "open_segy"]

TEXT_HEADER_BYTES = 3200
BINARY_HEADER_BYTES = 400
TRACE_HEADER_BYTES = 240
#: bytes per sample of each SEG-Y data sample format code
FORMAT_BYTES = {1: 4, 2: 4, 3: 2, 5: 4, 6: 8, 8: 1, 9: 8, 10: 4, 11: 2, 12: 8, 16: 1}
FORMAT_NAMES = {1: "4-byte IBM float", 2: "4-byte signed integer", 3: "2-byte signed integer",
                5: "4-byte IEEE float", 6: "8-byte IEEE float", 8: "1-byte signed integer",
                9: "8-byte signed integer", 10: "4-byte unsigned integer",
                11: "2-byte unsigned integer", 12: "8-byte unsigned integer",
                16: "1-byte unsigned integer"}
#: the most data read from the file in one segyio call (bytes of float output)
MAX_BLOCK_BYTES = 32 * 2**20

_DEPTH_TEXT = re.compile(
    r"DOMAIN\W{0,3}DEPTH|DEPTH\W{0,3}DOMAIN|\bPSDM\b|DEPTH[- ]MIGRAT|\bZ\W{0,3}DEPTH\b"
    r"|SAMPLES? (?:IN|UNITS?\W{0,3}) ?(?:M|METRES|METERS|FT|FEET)\b"
)
_TIME_TEXT = re.compile(r"DOMAIN\W{0,3}(?:TIME|TWT)|(?:TIME|TWT)\W{0,3}DOMAIN|\bPSTM\b")


def _fail(path, what: str, fix: str = "") -> HorizonIOError:
    return HorizonIOError(f"{display(path)}: {what}" + (f" — {fix}" if fix else ""))


# --------------------------------------------------------------------------------------
# file-level checks done before segyio, so the messages can say what is wrong
# --------------------------------------------------------------------------------------
def _check_layout(path) -> None:
    """Check the file size against the binary header; explain truncation/corruption."""
    hint = ("a SEG-Y file starts with a 3600-byte header (3200 bytes of text, 400 "
            "binary) followed by the traces")
    p = check_readable(path, "SEG-Y file", min_size=TEXT_HEADER_BYTES + BINARY_HEADER_BYTES,
                       hint=hint)
    size = p.stat().st_size
    with p.open("rb") as fh:
        fh.seek(TEXT_HEADER_BYTES)
        binhdr = fh.read(BINARY_HEADER_BYTES)
    ns, fmt = struct.unpack(">H", binhdr[20:22])[0], struct.unpack(">h", binhdr[24:26])[0]
    n_ext = struct.unpack(">h", binhdr[304:306])[0]
    if fmt not in FORMAT_BYTES:
        raise _fail(path, f"not a readable SEG-Y file: the binary header's sample format "
                    f"code (bytes 3225-3226) is {fmt}",
                    "expected 1 (IBM float), 2/3/8 (integers) or 5 (IEEE float); the file "
                    "is corrupt, not SEG-Y, or little-endian")
    if ns == 0:
        return  # segyio falls back to the first trace header; let it try
    if n_ext < 0 or n_ext > 100:
        raise _fail(path, f"not a readable SEG-Y file: {n_ext} extended text headers "
                    "announced in bytes 3505-3506", "the binary header is corrupt")
    start = TEXT_HEADER_BYTES + BINARY_HEADER_BYTES + TEXT_HEADER_BYTES * n_ext
    tsize = TRACE_HEADER_BYTES + ns * FORMAT_BYTES[fmt]
    body = size - start
    if body < tsize:
        raise _fail(path, f"holds no complete trace: {body} bytes after the headers, but "
                    f"one trace of {ns} samples ({FORMAT_NAMES[fmt]}) needs {tsize}",
                    "the file is truncated or its binary header (samples per trace, bytes "
                    "3221-3222; format, bytes 3225-3226) is wrong")
    if body % tsize:
        raise _fail(path, f"the file looks truncated: {body} bytes of traces is not a whole "
                    f"number of {tsize}-byte traces ({ns} samples, {FORMAT_NAMES[fmt]}); "
                    f"the last trace has only {body % tsize} of its {tsize} bytes",
                    "re-copy or re-export the file (or check samples per trace in bytes "
                    "3221-3222)")


def _segyio_open(path):
    """Open with segyio, no geometry inference (we infer it from the headers ourselves)."""
    import segyio

    try:
        return segyio.open(os.fspath(path), "r", ignore_geometry=True)
    except Exception as exc:
        raise _fail(path, f"segyio could not open the file ({type(exc).__name__}: {exc})",
                    "the file is corrupt, truncated or not SEG-Y") from exc


def _attribute(f, path, byte: int, name: str, param: str) -> np.ndarray:
    try:
        return np.asarray(f.attributes(int(byte))[:])
    except Exception as exc:
        raise _fail(path, f"could not read {name} at trace-header byte {byte} "
                    f"({type(exc).__name__}: {exc})",
                    f"byte {byte} is not the first byte of a trace-header field; pass "
                    f"{param}=<first byte of the field> (e.g. 189, 193, 181, 185, 21, 9)"
                    ) from exc


# --------------------------------------------------------------------------------------
# geometry
# --------------------------------------------------------------------------------------
def _axis(values: np.ndarray) -> np.ndarray:
    """Sorted line numbers of a grid axis: the unique values, gaps filled when regular."""
    u = np.unique(values).astype(np.int64)
    if u.size < 3:
        return u
    step = int(np.gcd.reduce(np.diff(u)))
    n_full = (int(u[-1]) - int(u[0])) // step + 1
    if step > 0 and n_full <= 2 * u.size + 8:
        return np.arange(int(u[0]), int(u[-1]) + 1, step, dtype=np.int64)
    return u


def _covers_area(x: np.ndarray, y: np.ndarray, ratio: float = 0.2) -> bool:
    """True when points spread over an area (a 3-D survey), not along a line."""
    ok = np.isfinite(x) & np.isfinite(y)
    if ok.sum() < 3:
        return False
    pts = np.column_stack([x[ok], y[ok]])
    pts = pts - pts.mean(axis=0)
    sv = np.linalg.svd(pts, compute_uv=False)
    return bool(sv[0] > 0 and sv[1] / sv[0] > ratio)


def _sorting(il: np.ndarray, xl: np.ndarray) -> str:
    if il.size < 2:
        return "iline"

    def monotonic(a):
        d = np.diff(a)
        return bool(np.all(d >= 0) or np.all(d <= 0))

    if monotonic(il):
        return "iline"
    if monotonic(xl):
        return "xline"
    return "unsorted"


def _scalar_factor(s: np.ndarray) -> np.ndarray:
    """SEG-Y coordinate scalar: positive multiplies, negative divides, 0 means 1."""
    s = s.astype(np.float64)
    return np.where(s < 0, 1.0 / np.where(s < 0, -s, 1.0), np.where(s > 0, s, 1.0))


def _clean_text(raw) -> str:
    b = bytes(raw)
    txt = b.decode("ascii", errors="replace")
    txt = "".join(c if 32 <= ord(c) < 127 else " " for c in txt)
    lines = [txt[i : i + 80].rstrip() for i in range(0, len(txt), 80)]
    return "\n".join(lines).rstrip()


@dataclass
class _Survey:
    """Everything open_segy learns from the headers (no trace data)."""

    path: str
    kind: Literal["3d", "2d"]
    dims: tuple[str, ...]
    axes: dict[str, np.ndarray]
    trace_map: np.ndarray  # int64, -1 for missing traces, shape = grid shape
    n_samples: int
    vertical: np.ndarray
    vdim: str
    cdp_x: np.ndarray
    cdp_y: np.ndarray
    native_dtype: np.dtype
    out_dtype: np.dtype
    attrs: dict = field(default_factory=dict)
    extra_coords: dict = field(default_factory=dict)


def _scan(path, *, iline, xline, cdp_x, cdp_y, cdp, coord_scalar, domain, geometry,
          sample_rate) -> _Survey:
    if geometry not in ("auto", "3d", "2d"):
        raise ParameterError(f"geometry={geometry!r}: expected 'auto', '3d' or '2d'")
    if domain not in ("auto", "time", "twt", "depth"):
        raise ParameterError(f"domain={domain!r}: expected 'auto', 'time' or 'depth'")
    _check_layout(path)
    f = _segyio_open(path)
    try:
        import segyio

        try:
            n = int(f.tracecount)
            ns = len(f.samples)
            fmt = int(f.bin[segyio.BinField.Format])
            text = _clean_text(f.text[0])
            interval = int(f.bin[segyio.BinField.Interval])
            msys = int(f.bin[segyio.BinField.MeasurementSystem])
            h0 = f.header[0]
            if interval <= 0:
                interval = int(h0[segyio.TraceField.TRACE_SAMPLE_INTERVAL])
            delay = int(h0[segyio.TraceField.DelayRecordingTime])
            native = np.dtype(f.dtype)
        except HorizonIOError:
            raise
        except Exception as exc:
            raise _fail(path, f"could not read the SEG-Y headers ({type(exc).__name__}: "
                        f"{exc})", "the file is corrupt or not SEG-Y") from exc
        if n == 0 or ns == 0:
            raise _fail(path, f"holds {n} traces of {ns} samples",
                        "expected at least one trace with samples")
        il = _attribute(f, path, iline, "inline numbers", "iline")
        xl = _attribute(f, path, xline, "crossline numbers", "xline")
        cx = _attribute(f, path, cdp_x, "CDP X coordinates", "cdp_x").astype(np.float64)
        cy = _attribute(f, path, cdp_y, "CDP Y coordinates", "cdp_y").astype(np.float64)
        sc = _attribute(f, path, coord_scalar, "the coordinate scalar", "coord_scalar")
        order = np.lexsort((xl, il))
        pairs_unique = bool(n < 2 or np.all(
            (np.diff(il[order]) != 0) | (np.diff(xl[order]) != 0)))
        lines_ok = not (np.all(il == 0) or np.all(xl == 0))
        del order
        # CDP numbers matter only for 2-D lines: skip that header pass for 3-D volumes
        need_cdp = geometry == "2d" or (geometry == "auto" and not (lines_ok and pairs_unique))
        cdps = (_attribute(f, path, cdp, "CDP numbers", "cdp") if need_cdp
                else np.zeros(0, dtype=np.int32))
    finally:
        f.close()

    factor = _scalar_factor(sc)
    cx, cy = cx * factor, cy * factor

    # --- vertical axis ------------------------------------------------------------
    if sample_rate is not None:
        dt = float(sample_rate)
    elif interval > 0:
        dt = interval / 1000.0
    else:
        raise _fail(path, "the sample interval is 0 in the binary header (bytes 3217-3218) "
                    "and in the first trace header (bytes 117-118)",
                    "pass sample_rate=<ms, or m for depth>")
    if domain == "auto":
        up = text.upper()
        dom = "depth" if (_DEPTH_TEXT.search(up) and not _TIME_TEXT.search(up)) else "time"
    elif domain in ("time", "twt"):
        dom = "time"
    elif domain == "depth":
        dom = "depth"
    else:  # pragma: no cover - validated above
        raise ParameterError(f"domain={domain!r}")
    length_units = {1: "m", 2: "ft"}.get(msys, "unknown")
    if dom == "time":
        vdim, vunits = N.TWT, "ms"
    else:
        vdim, vunits = N.DEPTH, "ft" if msys == 2 else "m"
    vertical = delay + dt * np.arange(ns, dtype=np.float64)

    # --- lateral geometry ---------------------------------------------------------
    cdp_ok = bool(cdps.size) and not np.all(cdps == 0) and np.unique(cdps).size == n
    if geometry == "3d" or (geometry == "auto" and (lines_ok and pairs_unique)):
        if not lines_ok or not pairs_unique:
            which = ("all zero" if not lines_ok else
                     "not unique: several traces share an (inline, crossline) pair")
            raise _fail(path, f"could not read inline/crossline numbers at bytes {iline}/"
                        f"{xline}: the values are {which}",
                        "the file may use other header bytes; pass iline=... / xline=... "
                        "(common alternatives: 9/21, 5/21, 221/225) or geometry='2d' for "
                        "a 2-D line")
        kind = "3d"
        ax_il, ax_xl = _axis(il), _axis(xl)
        ii = np.searchsorted(ax_il, il)
        jj = np.searchsorted(ax_xl, xl)
        tmap = np.full((ax_il.size, ax_xl.size), -1, dtype=np.int64)
        tmap[ii, jj] = np.arange(n)
        dims = (N.ILINE, N.XLINE, vdim)
        axes = {N.ILINE: ax_il, N.XLINE: ax_xl}
        sorting = _sorting(il, xl)
        extra = {}
    else:
        if geometry == "auto" and cdp_ok and _covers_area(cx, cy):
            raise _fail(path, f"could not read inline/crossline numbers at bytes {iline}/"
                        f"{xline} (values all zero or not unique), and the CDP coordinates "
                        "cover an area, so this is not a straight 2-D line",
                        "the file may use other header bytes; pass iline=... / xline=... "
                        "(common alternatives: 9/21, 5/21, 221/225), or geometry='2d' for "
                        "a crooked 2-D line")
        if geometry == "auto" and not cdp_ok:
            raise _fail(path, f"could not read inline/crossline numbers at bytes {iline}/"
                        f"{xline} (values all zero or not unique) nor CDP numbers at byte "
                        f"{cdp} (values all zero or repeated)",
                        "the file may use other header bytes; pass iline=... / xline=... "
                        "for a 3-D volume, or cdp=... (or geometry='2d', which numbers "
                        "traces 1..N) for a 2-D line")
        kind = "2d"
        cdp_vals = cdps.astype(np.int64) if cdp_ok else np.arange(1, n + 1, dtype=np.int64)
        ax = _axis(cdp_vals)
        kk = np.searchsorted(ax, cdp_vals)
        tmap = np.full((ax.size,), -1, dtype=np.int64)
        tmap[kk] = np.arange(n)
        dims = (N.CDP, vdim)
        axes = {N.CDP: ax}
        d = np.diff(cdp_vals)
        sorting = "cdp" if (n < 2 or np.all(d >= 0) or np.all(d <= 0)) else "unsorted"
        extra = {}
        if lines_ok:
            for name, vals in ((N.ILINE, il), (N.XLINE, xl)):
                arr = np.full(ax.size, -1, dtype=np.int64)
                arr[kk] = vals
                extra[name] = ((N.CDP,), arr, {"long_name": f"{name} number",
                                                  "segy_byte": int(iline if name == N.ILINE
                                                                   else xline)})

    valid = tmap >= 0
    gx = np.full(tmap.shape, np.nan)
    gy = np.full(tmap.shape, np.nan)
    gx[valid] = cx[tmap[valid]]
    gy[valid] = cy[tmap[valid]]

    wide = native.itemsize > 4 or (native.kind in "iu" and native.itemsize == 4)
    out_dtype = np.dtype(np.float64) if wide else np.dtype(np.float32)
    n_missing = int((~valid).sum())
    attrs = {
        N.SOURCE: os.path.abspath(os.fspath(path)),
        "text_header": text,
        "sample_rate": dt,
        "sample_units": vunits,
        "domain": dom,
        "geometry": kind,
        "sorting": sorting,
        "segy_format": fmt,
        "segy_format_name": FORMAT_NAMES.get(fmt, "unknown"),
        "measurement_system": length_units,
        "n_traces": n,
        "n_missing_traces": n_missing,
        "n_samples": ns,
        "delay_recording_time": delay,
        "iline_byte": int(iline),
        "xline_byte": int(xline),
        "cdp_byte": int(cdp),
        "cdp_x_byte": int(cdp_x),
        "cdp_y_byte": int(cdp_y),
        "coord_scalar_byte": int(coord_scalar),
        "coord_scalar": int(sc[0]),
    }
    return _Survey(path=os.fspath(path), kind=kind, dims=dims, axes=axes, trace_map=tmap,
                   n_samples=ns, vertical=vertical, vdim=vdim, cdp_x=gx, cdp_y=gy,
                   native_dtype=native, out_dtype=out_dtype, attrs=attrs,
                   extra_coords=extra)


# --------------------------------------------------------------------------------------
# lazy array
# --------------------------------------------------------------------------------------
def _read_block(f, start: int, stop: int, step: int) -> np.ndarray:
    """Read traces ``start:stop:step`` as a 2-D array (n_traces, n_samples).

    The one place trace data is read from a file (tests count calls here).
    """
    out = f.trace.raw[start:stop:step]
    return np.asarray(out).reshape(-1, out.shape[-1]) if out.ndim != 2 else out


def _runs(idx: np.ndarray):
    """Split sorted trace indices into (start, stop, step) arithmetic runs."""
    if idx.size == 0:
        return []
    if idx.size == 1:
        return [(int(idx[0]), int(idx[0]) + 1, 1)]
    d = np.diff(idx)
    if np.all(d == d[0]):
        return [(int(idx[0]), int(idx[-1]) + 1, int(d[0]))]
    breaks = np.flatnonzero(d != 1) + 1
    return [(int(s[0]), int(s[-1]) + 1, 1) for s in np.split(idx, breaks)]


class SegyBackendArray(BackendArray):
    """Lazy N-D view of a SEG-Y file's traces on a regular grid.

    Shape ``trace_map.shape + (n_samples,)``; grid cells with trace index -1 read as
    NaN. Supports basic indexing (ints and slices); xarray handles the rest.

    Parameters
    ----------
    manager : xarray.backends.CachingFileManager
        Opens the file (``segyio.open(path, ignore_geometry=True)``) on demand.
    trace_map : ndarray of int64, shape (n_iline, n_xline) or (n_cdp,)
        Trace index of each grid cell, -1 where the survey has no trace.
    n_samples : int
    dtype : numpy dtype of the output (float32 or float64).
    lock : lock serialising reads on the shared handle.
    """

    def __init__(self, manager, trace_map, n_samples, dtype, lock, path):
        self.manager = manager
        self.trace_map = trace_map
        self.shape = tuple(trace_map.shape) + (int(n_samples),)
        self.dtype = np.dtype(dtype)
        self.lock = lock
        self.path = path

    def __getitem__(self, key):
        return indexing.explicit_indexing_adapter(
            key, self.shape, indexing.IndexingSupport.BASIC, self._raw_indexing_method)

    def _raw_indexing_method(self, key: tuple) -> np.ndarray:
        lead, skey = key[:-1], key[-1]
        squeeze = isinstance(skey, (int, np.integer))
        if squeeze:
            k = int(skey) % self.shape[-1]
            skey = slice(k, k + 1)
        nsel = len(range(*skey.indices(self.shape[-1])))
        sub = np.asarray(self.trace_map[lead])
        flat = sub.ravel()
        out = np.full((flat.size, nsel), np.nan, dtype=self.dtype)
        pos = np.flatnonzero(flat >= 0)
        if pos.size and nsel:
            order = np.argsort(flat[pos], kind="stable")
            idx = flat[pos][order]
            dest = pos[order]
            batch = max(1, MAX_BLOCK_BYTES // max(1, self.shape[-1] * self.dtype.itemsize))
            done = 0
            with self.lock:
                try:
                    f = self.manager.acquire()
                    for start, stop, step in _runs(idx):
                        for b0 in range(start, stop, batch * step):
                            b1 = min(stop, b0 + batch * step)
                            block = _read_block(f, b0, b1, step)
                            m = block.shape[0]
                            out[dest[done : done + m]] = block[:, skey]
                            done += m
                except HorizonIOError:
                    raise
                except Exception as exc:
                    raise HorizonIOError(
                        f"{self.path}: reading traces failed ({type(exc).__name__}: {exc})"
                        " — the file may have been modified, truncated or moved since it "
                        "was opened; open it again") from exc
        out = out.reshape(sub.shape + (nsel,))
        return out[..., 0] if squeeze else out


# --------------------------------------------------------------------------------------
# public API
# --------------------------------------------------------------------------------------
def _open_manager(path):
    import segyio
    from xarray.backends import CachingFileManager

    return CachingFileManager(segyio.open, os.fspath(path), mode="r",
                              kwargs={"ignore_geometry": True})


def open_segy(
    path: str | os.PathLike,
    *,
    iline: int = 189,
    xline: int = 193,
    cdp_x: int = 181,
    cdp_y: int = 185,
    cdp: int = 21,
    coord_scalar: int = 71,
    domain: Literal["auto", "time", "depth"] = "auto",
    geometry: Literal["auto", "3d", "2d"] = "auto",
    sample_rate: float | None = None,
    chunks=None,
) -> xr.DataArray:
    """Open a post-stack SEG-Y volume or line lazily as a DataArray.

    Parameters
    ----------
    path : str or path-like
        The SEG-Y file (big-endian, any of the standard sample formats).
    iline, xline : int
        First bytes of the inline and crossline numbers in the trace header
        (SEG-Y rev 1: 189 and 193).
    cdp_x, cdp_y : int
        First bytes of the CDP X and Y coordinates (181, 185).
    cdp : int
        First byte of the CDP (ensemble) number, used for 2-D lines (21).
    coord_scalar : int
        First byte of the coordinate scalar (71). SEG-Y rule: a positive scalar
        multiplies the stored integers, a negative one divides by its magnitude,
        0 means 1.
    domain : {"auto", "time", "depth"}
        The vertical domain. SEG-Y has no standard field for it (the binary
        header's measurement system, bytes 3255-3256, gives the unit of lengths,
        metres or feet, not the domain), so ``"auto"`` reads the text header
        ("DOMAIN: DEPTH", "PSDM", "DEPTH MIGRATED", ...) and falls back to time.
    geometry : {"auto", "3d", "2d"}
        ``"auto"`` gives a 3-D grid when the inline/crossline bytes hold unique
        non-zero pairs (a file of one inline gives an ``iline`` dim of length 1),
        else a 2-D line over the CDP numbers. ``"2d"`` forces a line (over CDP
        numbers, or trace numbers 1..N when those are not unique).
    sample_rate : float, optional
        Overrides the header's sample interval (ms, or m / ft in depth).
    chunks : optional
        If given, return a dask-backed array chunked like this (needs dask).

    Returns
    -------
    xarray.DataArray
        Named ``"data"``, float32 (float64 for 4-byte integer and 8-byte formats);
        dims ``(iline, xline, twt)`` of shape (n_iline, n_xline, n_samples) for a 3-D
        volume, ``(cdp, twt)`` for a line, with ``depth`` instead of ``twt`` in depth.
        Coords: ``iline``, ``xline`` / ``cdp`` (int64 line numbers on the regular
        grid), ``twt`` in ms (delay recording time + k * sample interval) or
        ``depth`` in m/ft, and ``cdp_x``, ``cdp_y`` (float64, scalar applied, NaN
        where a trace is missing) over (iline, xline) or (cdp,). Missing traces are
        NaN. Attrs (JSON-safe scalars and strings): ``source`` (absolute path),
        ``text_header``, ``sample_rate``, ``sample_units``, ``domain``, ``geometry``,
        ``sorting`` ("iline", "xline", "cdp" or "unsorted"), ``segy_format``,
        ``measurement_system``, ``n_traces``, ``n_missing_traces`` and the header
        byte locations used.

    Raises
    ------
    HorizonIOError
        The file is missing, empty, truncated, not SEG-Y, or its headers do not
        give a geometry with the bytes given.

    Examples
    --------
    >>> da = open_segy("f3.sgy")                      # doctest: +SKIP
    >>> section = da.sel(iline=120).load()            # reads 18 traces only  +SKIP
    """
    from xarray.backends.locks import SerializableLock

    if sample_rate is not None:  # refused before the file is read: 0, < 0, NaN
        sample_rate = check_sample_rate(sample_rate, f"{display(path)}: open_segy")
    sv = _scan(path, iline=iline, xline=xline, cdp_x=cdp_x, cdp_y=cdp_y, cdp=cdp,
               coord_scalar=coord_scalar, domain=domain, geometry=geometry,
               sample_rate=sample_rate)
    manager = _open_manager(path)
    backend = SegyBackendArray(manager, sv.trace_map, sv.n_samples, sv.out_dtype,
                               SerializableLock(), display(path))
    var = xr.Variable(sv.dims, indexing.LazilyIndexedArray(backend))
    units = sv.attrs["measurement_system"]
    coord_attrs = {"units": units if units != "unknown" else "",
                   "long_name": "CDP {} coordinate"}
    lat_dims = sv.dims[:-1]
    coords = {}
    for name, vals in sv.axes.items():
        coords[name] = (name, vals, {"long_name": f"{name} number",
                                     "segy_byte": int({N.ILINE: iline, N.XLINE: xline,
                                                       N.CDP: cdp}[name])})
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
    da = xr.DataArray(var, coords=coords, name=N.DATA_VAR, attrs=sv.attrs)
    da.set_close(manager.close)
    if chunks is not None:
        try:
            import dask  # noqa: F401
        except ImportError as exc:
            raise ImportError("open_segy(chunks=...) needs dask: "
                              "pip install 'horizon[distributed]'") from exc
        da = da.chunk(chunks)
        da.set_close(manager.close)
    return da


def describe_segy(path, *, n_sample_traces: int = 64, **kwargs) -> dict:
    """Geometry, coordinate ranges and an approximate value range of a SEG-Y file.

    The value range is computed from at most ``n_sample_traces`` traces spread
    evenly through the file, so it is cheap for big volumes (and approximate).
    """
    da = open_segy(path, **kwargs)
    try:
        backend = da.variable._data.array
        tm = backend.trace_map
        n = da.attrs["n_traces"]
        take = np.unique(np.linspace(0, n - 1, min(n, n_sample_traces)).astype(np.int64))
        vals = []
        with backend.lock:
            f = backend.manager.acquire()
            for t in take:
                vals.append(np.asarray(_read_block(f, int(t), int(t) + 1, 1), dtype=float))
        v = np.concatenate(vals).ravel()
        v = v[np.isfinite(v)]
        vdim = da.dims[-1]
        out = {
            "path": display(path),
            "format": "segy",
            "geometry": da.attrs["geometry"],
            "dims": {d: int(s) for d, s in zip(da.dims, da.shape, strict=True)},
            "sorting": da.attrs["sorting"],
            "domain": da.attrs["domain"],
            "n_traces": int(n),
            "n_missing_traces": int((tm < 0).sum()),
            "sample_rate": da.attrs["sample_rate"],
            "sample_units": da.attrs["sample_units"],
            "segy_format": da.attrs["segy_format_name"],
            "crs": None,
        }
        for d in da.dims[:-1]:
            c = da[d].values
            out[d] = {"min": int(c.min()), "max": int(c.max()),
                      "step": int(np.diff(c).min()) if c.size > 1 else 0}
        vv = da[vdim].values
        out[vdim] = {"min": float(vv[0]), "max": float(vv[-1]),
                     "step": float(da.attrs["sample_rate"]),
                     "units": da.attrs["sample_units"]}
        for c in (N.CDP_X, N.CDP_Y):
            arr = da[c].values
            fin = arr[np.isfinite(arr)]
            out[c] = ({"min": float(fin.min()), "max": float(fin.max())} if fin.size
                      else None)
        out["value_range"] = ({"min": float(v.min()), "max": float(v.max()),
                               "n_traces_sampled": int(take.size)} if v.size else None)
        return out
    finally:
        da.close()
