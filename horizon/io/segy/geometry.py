"""SEG-Y geometry: line and coordinate header bytes detected, the regular grid and
the ``(iline, xline) -> trace index`` map built from the header values.
"""
from __future__ import annotations

import logging
import os
import struct
from dataclasses import dataclass, field
from functools import partial
from typing import Any, Literal, NamedTuple

import numpy as np

from horizon import _names as N
from horizon.errors import HorizonIOError, ParameterError

from .._util import display
from . import headers as _headers
from .headers import _field_width, _read_words
from .layout import (
    _DEPTH_TEXT,
    _TIME_TEXT,
    CANDIDATE_LINE_BYTES,
    FIELD_WIDTH,
    FORMAT_NAMES,
    TRACE_HEADER_BYTES,
    SegyLayout,
    _fail,
    _warn,
    read_layout,
)
from .samples import _decode, _out_dtype, _pread_traces

logger = logging.getLogger("horizon.io.segy")

#: traces whose candidate line words are read to detect the line bytes (a prefix: in
#: a sorted survey it covers whole lines, so a right guess gives a filled grid)
DETECT_TRACES = 1 << 16
# --------------------------------------------------------------------------------------
# geometry
# --------------------------------------------------------------------------------------
def _axis(values: np.ndarray) -> np.ndarray:
    """Sorted line numbers of a grid axis: the unique values, gaps filled when regular."""
    return _fill_axis(_unique_lines(values))


def _unique_lines(values: np.ndarray) -> np.ndarray:
    """Sorted unique int64 values of (a chunk of) line numbers."""
    lo, hi = int(values.min()), int(values.max())
    if hi - lo <= max(4 * values.size, 1 << 16):  # O(n + span) instead of a sort
        return np.flatnonzero(np.bincount(np.subtract(values, lo, dtype=np.int64),
                                          minlength=hi - lo + 1)) + lo
    return np.unique(np.asarray(values, dtype=np.int64))


def _fill_axis(u: np.ndarray) -> np.ndarray:
    """The axis of sorted unique line numbers ``u``: gaps filled when regular."""
    if u.size < 3:
        return u
    step = int(np.gcd.reduce(np.diff(u)))
    n_full = (int(u[-1]) - int(u[0])) // step + 1
    if step > 0 and n_full <= 2 * u.size + 8:
        return np.arange(int(u[0]), int(u[-1]) + 1, step, dtype=np.int64)
    return u


def _positions(axis: np.ndarray, values: np.ndarray) -> np.ndarray:
    if axis.size > 1:
        step = int(axis[1] - axis[0])
        if np.all(np.diff(axis) == step):
            v = np.subtract(values, int(axis[0]), dtype=np.int64)  # one pass, widened
            return v if step == 1 else v // step
    elif axis.size == 1:
        return np.zeros(values.size, dtype=np.int64)
    return np.searchsorted(axis, np.asarray(values, dtype=np.int64))


@dataclass
class _Grid:
    il_axis: np.ndarray
    xl_axis: np.ndarray
    flat: np.ndarray  # cell index of each trace
    counts: np.ndarray  # traces per cell

    @property
    def shape(self):
        return (self.il_axis.size, self.xl_axis.size)

    @property
    def unique(self) -> bool:
        return bool(self.counts.max(initial=0) <= 1)

    @property
    def fill(self) -> float:
        return float((self.counts > 0).sum()) / max(1, self.counts.size)


#: the largest grid built for n traces: max(64 n, 2^24) cells
def _grid(il: np.ndarray, xl: np.ndarray) -> _Grid | None:
    """The regular grid of (il, xl), or None if it would be absurdly sparse."""
    ax_il, ax_xl = _axis(il), _axis(xl)
    cells = ax_il.size * ax_xl.size
    if cells > max(64 * il.size, 1 << 24):
        return None
    flat = _positions(ax_il, il) * ax_xl.size + _positions(ax_xl, xl)
    return _Grid(ax_il, ax_xl, flat, np.bincount(flat, minlength=cells))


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
    s = np.asarray(s).astype(np.float64)
    return np.where(s < 0, 1.0 / np.where(s < 0, -s, 1.0), np.where(s > 0, s, 1.0))


def _detect_line_bytes(path, words: dict[int, np.ndarray]):
    """The candidate (iline, xline) bytes that give a filled regular grid, or None.

    Raises when two candidates give different filled grids (ambiguous).
    """
    good = []
    for bi, bx in CANDIDATE_LINE_BYTES:
        il, xl = words[bi], words[bx]
        if il.size > 1 and (il.min() == il.max() and xl.min() == xl.max()):
            continue
        if not il.any() or not xl.any():
            continue
        g = _grid(il, xl)
        if g is None or not g.unique or g.fill < 0.5:
            continue
        if any(np.array_equal(g.flat, h.flat) and np.array_equal(g.il_axis, h.il_axis)
               and np.array_equal(g.xl_axis, h.xl_axis) for _, h in good):
            continue  # the same numbers stored twice (e.g. at 189 and at 9): no ambiguity
        good.append(((bi, bx), g))
    if len(good) > 1:
        desc = " and ".join(f"{bi}/{bx} ({g.shape[0]} x {g.shape[1]})"
                            for (bi, bx), g in good)
        raise _fail(path, f"the inline/crossline header bytes are ambiguous: {desc} both "
                    "give a regular grid of different line numbers",
                    "say which with iline=... and xline=... (CLI: --iline-byte, "
                    "--xline-byte)")
    return good[0][0] if good else None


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
    out_dtype: np.dtype
    layout: SegyLayout
    attrs: dict = field(default_factory=dict)
    extra_coords: dict = field(default_factory=dict)
    line_bytes: dict = field(default_factory=dict)


def _sample_interval(path, layout: SegyLayout, first: dict, sample_rate):
    """(dt in header units/1000, source) by a fixed rule: override, binary, trace, 4 ms."""
    if sample_rate is not None:
        try:
            dt = float(sample_rate)
        except (TypeError, ValueError):
            dt = float("nan")
        if not np.isfinite(dt) or dt <= 0:
            raise ParameterError(f"sample_rate={sample_rate!r}: expected a positive number "
                                 "(ms, or m / ft in depth)")
        return dt, "given"
    b, t = int(layout.binary["interval"]), int(first[117])
    if b > 0:
        if t > 0 and t != b:
            _warn(path, f"the binary header's sample interval (bytes 3217-3218, {b} µs) and "
                  f"the first trace header's (bytes 117-118, {t} µs) disagree; using the "
                  "binary header's (pass sample_rate=... to override)")
        return b / 1000.0, "binary header"
    if t > 0:
        return t / 1000.0, "trace header"
    _warn(path, f"no valid sample interval (binary header bytes 3217-3218: {b}, first trace "
          f"header bytes 117-118: {t}); assuming 4 ms, as segyio does (pass "
          "sample_rate=... for the true one)")
    return 4.0, "assumed"


class _Vertical(NamedTuple):
    """The vertical axis of a survey, from the headers (and the text header's domain)."""

    dt: float  # sample interval (ms, or m / ft in depth)
    dt_source: str
    domain: str  # "time" or "depth"
    dim: str  # twt or depth
    units: str
    length_units: str  # of the measurement system: "m", "ft" or "unknown"
    delay: float  # delay recording time
    values: np.ndarray  # float64, shape (n_samples,)


@dataclass
class _Lines:
    """The per-trace header values a survey is placed from (after an offset selection)."""

    il: np.ndarray
    xl: np.ndarray
    il_b: int
    xl_b: int
    tix: np.ndarray  # the file's trace index of each value
    cx: np.ndarray  # stored CDP X / Y integers
    cy: np.ndarray
    sc: np.ndarray  # coordinate scalars
    factor: np.ndarray  # one factor when the scalar is constant, else one per trace

    def xy(self):  # per-trace map coordinates, only for the (small) 2-D decisions
        return self.cx * self.factor, self.cy * self.factor


class _Placement(NamedTuple):
    """Where the traces go: the trace map and the dims, axes and coords it implies."""

    kind: str  # "3d" or "2d"
    tmap: np.ndarray  # int64, -1 for missing traces
    dims: tuple[str, ...]
    axes: dict
    sorting: str
    extra: dict
    cell: Any  # the flat cell of each trace (a slice when in grid order)
    full: bool  # every grid cell holds a trace


def _line_words(path, lay: SegyLayout, iline, xline, cdp_x, cdp_y, cdp, coord_scalar,
                offset_byte):
    """The line bytes and the first trace's short words: (il_b, xl_b, how, first), with
    the line bytes given, detected or the default, and words 109, 115, 117, 215 of the
    first trace (all byte locations checked before anything is read)."""
    detect = iline is None and xline is None
    il_b = 189 if iline is None else int(iline)
    xl_b = 193 if xline is None else int(xline)
    _needed(path, il_b, xl_b, cdp_x, cdp_y, coord_scalar)  # bad bytes fail before reading
    _field_width(path, cdp, "CDP numbers", "cdp")
    _field_width(path, offset_byte, "offsets", "offset_byte")
    # --- one pass; its first traces also give the candidate line words for detection
    with open(lay.path, "rb") as fh:
        fh.seek(lay.trace0)
        th = fh.read(TRACE_HEADER_BYTES)
    first = {b: struct.unpack(lay.endian + "h", th[b - 1 : b + 1])[0]
             for b in (109, 115, 117, 215)}
    how = "given"
    if detect:
        head_n = min(lay.n_traces, DETECT_TRACES)
        head = _read_words(lay, {b: 4 for pair in CANDIDATE_LINE_BYTES for b in pair}, 0,
                           head_n)
        found = _detect_line_bytes(path, head)
        del head
        how = "default"
        if found is not None:
            il_b, xl_b = found
            how = "detected"
        if (il_b, xl_b) != (189, 193):
            logger.info("%s: inline/crossline at bytes %d/%d (%s)", display(path), il_b,
                        xl_b, how)
    # the prefix's candidate words are read twice when detecting: 64k traces, cheaper
    # than joining every word of the whole file afterwards
    return il_b, xl_b, how, first


def _needed(path, il_b, xl_b, cdp_x, cdp_y, coord_scalar) -> dict[int, int]:
    """``{first byte: width}`` of the line and coordinate words (checks the bytes)."""
    return {int(il_b): _field_width(path, il_b, "inline numbers", "iline"),
            int(xl_b): _field_width(path, xl_b, "crossline numbers", "xline"),
            int(cdp_x): _field_width(path, cdp_x, "CDP X coordinates", "cdp_x"),
            int(cdp_y): _field_width(path, cdp_y, "CDP Y coordinates", "cdp_y"),
            int(coord_scalar): _field_width(path, coord_scalar, "the coordinate scalar",
                                            "coord_scalar")}


def _chunks(lay: SegyLayout, chunk: int | None = None):
    """``(start, stop)`` trace ranges of the chunked geometry passes."""
    n = chunk or min(_headers.CHUNK_TRACES, max(1, _headers.CHUNK_BYTES // lay.record_bytes))
    return [(s, min(lay.n_traces, s + n)) for s in range(0, lay.n_traces, n)]


class _Monotonic:
    """Whether a sequence seen chunk by chunk never decreases / never increases."""

    def __init__(self):
        self.up = self.down = True
        self.last = None

    def add(self, v: np.ndarray) -> None:
        if v.size == 0:
            return
        if self.last is not None:
            self.up &= bool(v[0] >= self.last)
            self.down &= bool(v[0] <= self.last)
        if v.size > 1 and (self.up or self.down):
            d = np.diff(v)
            self.up = self.up and bool(np.all(d >= 0))
            self.down = self.down and bool(np.all(d <= 0))
        self.last = v[-1]

    @property
    def monotonic(self) -> bool:
        return self.up or self.down


def _stream_3d(path, lay: SegyLayout, il_b: int, xl_b: int, cdp_x: int, cdp_y: int,
               coord_scalar: int, chunk: int | None = None):
    """The 3-D placement of a post-stack survey in two chunked passes, or None.

    Pass 1 reads the two line words chunk by chunk and keeps only the unique line
    numbers (the axes) and the sorting; pass 2 reads the line and coordinate words
    again chunk by chunk and writes each trace's index and coordinates straight into
    the grid. Nothing per trace outlives a chunk, so the memory is the result (trace
    map and CDP X / Y, 24 bytes per cell) plus one chunk, whatever the file size.
    None when the values do not make a unique, non-empty grid (repeated pairs:
    pre-stack, duplicates, a 2-D line; all-zero lines; too sparse): the caller then
    takes the in-memory path, which tells those cases apart and words the errors.

    Returns
    -------
    (placement, cdp_x grid, cdp_y grid, first trace's coordinate scalar) or None
    """
    wl = {il_b: FIELD_WIDTH[il_b], xl_b: FIELD_WIDTH[xl_b]}
    parts = _chunks(lay, chunk)
    u_il, u_xl = np.empty(0, np.int64), np.empty(0, np.int64)
    m_il, m_xl = _Monotonic(), _Monotonic()
    lines_ok = False
    for s, e in parts:
        w = _read_words(lay, wl, s, e, chunk=e - s)
        il, xl = w[il_b], w[xl_b]
        lines_ok = lines_ok or bool(il.any()) or bool(xl.any())
        u_il = np.union1d(u_il, _unique_lines(il))
        u_xl = np.union1d(u_xl, _unique_lines(xl))
        m_il.add(il)
        m_xl.add(xl)
        del w, il, xl
    if not lines_ok:
        return None
    ax_il, ax_xl = _fill_axis(u_il), _fill_axis(u_xl)
    cells = ax_il.size * ax_xl.size
    if cells > max(64 * lay.n_traces, 1 << 24):
        return None
    tmap = np.full(cells, -1, dtype=np.int64)
    gx, gy = np.full(cells, np.nan), np.full(cells, np.nan)
    words = _needed(path, il_b, xl_b, cdp_x, cdp_y, coord_scalar)
    sc0 = None
    for s, e in parts:
        w = _read_words(lay, words, s, e, chunk=e - s)
        flat = _positions(ax_il, w[il_b])
        flat *= ax_xl.size
        flat += _positions(ax_xl, w[xl_b])
        tix = np.arange(s, e, dtype=np.int64)
        if bool(np.any(tmap[flat] >= 0)):
            return None  # a pair seen in an earlier chunk
        tmap[flat] = tix
        if not np.array_equal(tmap[flat], tix):
            return None  # a pair repeated inside this chunk
        sc = w[coord_scalar]
        sc0 = int(sc[0]) if sc0 is None else sc0
        # the same float64 products as one factor (or one per trace) over the whole file
        f = _scalar_factor(sc[:1])[0] if sc.min() == sc.max() else _scalar_factor(sc)
        gx[flat] = w[cdp_x] * f
        gy[flat] = w[cdp_y] * f
        del w, flat, tix
    sorting = "iline" if m_il.monotonic else "xline" if m_xl.monotonic else "unsorted"
    full = bool(tmap.size == lay.n_traces)  # unique pairs: every cell has its trace
    shape = (ax_il.size, ax_xl.size)
    place = _Placement("3d", tmap.reshape(shape), (N.ILINE, N.XLINE),
                       {N.ILINE: ax_il, N.XLINE: ax_xl}, sorting, {}, None, full)
    return place, gx.reshape(shape), gy.reshape(shape), sc0


def _vertical(path, lay: SegyLayout, first: dict, sample_rate, domain) -> _Vertical:
    dt, dt_src = _sample_interval(path, lay, first, sample_rate)
    if domain == "auto":
        up = lay.text.upper()
        dom = "depth" if (_DEPTH_TEXT.search(up) and not _TIME_TEXT.search(up)) else "time"
    else:
        dom = "depth" if domain == "depth" else "time"
    msys = int(lay.binary["measurement_system"])
    length_units = {1: "m", 2: "ft"}.get(msys, "unknown")
    if dom == "time":
        vdim, vunits = N.TWT, "ms"
    else:
        vdim, vunits = N.DEPTH, "ft" if msys == 2 else "m"
    delay = float(first[109]) * float(_scalar_factor(first[215]))
    return _Vertical(dt, dt_src, dom, vdim, vunits, length_units, delay,
                     delay + dt * np.arange(lay.ns, dtype=np.float64))


def _select_offset(path, lay: SegyLayout, il, xl, geometry, offset, offset_byte):
    """Pre-stack: several traces per (iline, xline), told apart by their offsets.

    Returns ``(keep, grid, n_offsets)``: the trace indices of the offset asked for
    (None: all), the grid of the kept traces, the number of offsets in the file.
    """
    g = _grid(il, xl) if geometry != "2d" else None
    if geometry == "2d" or (g is not None and g.unique and offset is None):
        return None, g, 1
    off = _read_words(lay, {int(offset_byte): _field_width(
        path, offset_byte, "offsets", "offset_byte")})[int(offset_byte)]
    uoff = np.unique(off)
    if offset is not None:
        sel = np.flatnonzero(off == int(offset))
        if sel.size == 0:
            shown = ", ".join(map(str, uoff[:12])) + (" ..." if uoff.size > 12 else "")
            raise _fail(path, f"offset={offset}: no trace has this offset at byte "
                        f"{offset_byte}", f"the offsets are {shown}")
        return sel, _grid(il[sel], xl[sel]), int(uoff.size)
    triple_unique = g is not None and uoff.size > 1 and np.unique(
        g.flat.astype(np.int64) * uoff.size + np.searchsorted(uoff, off)).size == il.size
    if triple_unique:
        per = int(g.counts.max())
        shown = ", ".join(map(str, uoff[:8])) + (" ..." if uoff.size > 8 else "")
        raise _fail(path, f"pre-stack: {per} offsets per trace location (offsets "
                    f"{shown} at byte {offset_byte}); pick one offset (offset=..., CLI "
                    "--offset) or stack first")
    return None, g, 1


def _dup_error(path, t: _Lines, g: _Grid) -> HorizonIOError:
    c = int(np.flatnonzero(g.counts > 1)[0])
    tr = np.flatnonzero(g.flat == c)
    n_rep = int((g.counts > 1).sum())
    shown = ", ".join(map(str, t.tix[tr[:4]])) + (" ..." if tr.size > 4 else "")
    return _fail(path, f"duplicate traces: traces {shown} (0-based) share inline "
                 f"{int(t.il[tr[0]])} / crossline {int(t.xl[tr[0]])} (bytes {t.il_b}/"
                 f"{t.xl_b}); {n_rep} (inline, crossline) pairs are repeated in all",
                 "the file holds some traces twice, or the line numbers are at other "
                 "bytes (pass iline=... / xline=...; CLI --iline-byte / --xline-byte)")


def _place_3d(path, t: _Lines, g: _Grid | None, lines_ok: bool, selected: bool) -> _Placement:
    if not lines_ok or g is None or not g.unique:
        which = ("all zero" if not lines_ok else
                 "too sparse for a grid" if g is None else None)
        if which is None:
            raise _dup_error(path, t, g)
        raise _fail(path, f"could not read inline/crossline numbers at bytes {t.il_b}/"
                    f"{t.xl_b}: the values are {which}",
                    "the file may use other header bytes; pass iline=... / xline=... "
                    "(CLI --iline-byte / --xline-byte; common alternatives: 9/21, 5/21, "
                    "221/225) or geometry='2d' for a 2-D line")
    full = bool(g.counts.all())  # every cell gets a trace: no fill needed
    # traces in grid order (a full, inline-sorted survey): no scatter needed
    in_order = full and not selected and g.flat.size == g.counts.size and bool(
        np.all(g.flat[1:] > g.flat[:-1]))
    if in_order:
        tmap = t.tix
    else:
        tmap = (np.empty if full else partial(np.full, fill_value=-1))(
            g.counts.size, dtype=np.int64)
        tmap[g.flat] = t.tix
    return _Placement("3d", tmap.reshape(g.shape), (N.ILINE, N.XLINE),
                      {N.ILINE: g.il_axis, N.XLINE: g.xl_axis}, _sorting(t.il, t.xl), {},
                      slice(None) if in_order else g.flat, full)


def _check_2d(path, t: _Lines, g, lines_ok: bool, cdp_ok: bool, cdp) -> None:
    """Refuse (or warn about) a file that is not a 2-D line though it looks like none
    of a 3-D volume either (geometry="auto")."""
    looks_3d = g is not None and g.shape[0] > 1 and g.shape[1] > 1
    pairs_unique = g is not None and g.unique
    if lines_ok and looks_3d and not pairs_unique and not (cdp_ok and not _covers_area(
            *t.xy())):
        raise _dup_error(path, t, g)
    if cdp_ok and _covers_area(*t.xy()):
        raise _fail(path, f"could not read inline/crossline numbers at bytes {t.il_b}/"
                    f"{t.xl_b} (values all zero or not unique), and the CDP coordinates "
                    "cover an area, so this is not a straight 2-D line",
                    "the file may use other header bytes; pass iline=... / xline=... "
                    "(CLI --iline-byte / --xline-byte; common alternatives: 9/21, 5/21, "
                    "221/225), or geometry='2d' for a crooked 2-D line")
    if not cdp_ok:
        if _covers_area(*t.xy()):
            raise _fail(path, f"could not read inline/crossline numbers at bytes "
                        f"{t.il_b}/{t.xl_b} (values all zero or not unique) nor CDP "
                        f"numbers at byte {cdp} (values all zero or repeated)",
                        "the file may use other header bytes; pass iline=... / "
                        "xline=... (CLI --iline-byte / --xline-byte) for a 3-D volume, "
                        "or cdp=... (or geometry='2d', which numbers traces 1..N) for a "
                        "2-D line")
        n_used = t.il.size
        _warn(path, f"no inline/crossline numbers at bytes {t.il_b}/{t.xl_b} and no CDP "
              f"numbers at byte {cdp} (all zero or repeated): opened as a 2-D line of "
              f"{n_used} traces numbered 1..{n_used} in file order (pass iline=... / "
              "xline=..., CLI --iline-byte / --xline-byte, or cdp=... if the numbers "
              "are elsewhere)")


def _place_2d(path, t: _Lines, g, lines_ok: bool, cdps: np.ndarray, cdp,
              geometry: str) -> _Placement:
    n_used = t.il.size
    cdp_ok = bool(cdps.any()) and np.unique(cdps).size == n_used
    if geometry == "auto":
        _check_2d(path, t, g, lines_ok, cdp_ok, cdp)
    cdp_vals = cdps.astype(np.int64) if cdp_ok else np.arange(1, n_used + 1, dtype=np.int64)
    ax = _axis(cdp_vals)
    kk = _positions(ax, cdp_vals)
    tmap = np.full((ax.size,), -1, dtype=np.int64)
    tmap[kk] = t.tix
    d = np.diff(cdp_vals)
    sorting = "cdp" if (n_used < 2 or np.all(d >= 0) or np.all(d <= 0)) else "unsorted"
    extra = {}
    if lines_ok:
        for name, vals in ((N.ILINE, t.il), (N.XLINE, t.xl)):
            arr = np.full(ax.size, -1, dtype=np.int64)
            arr[kk] = vals
            extra[name] = ((N.CDP,), arr, {"long_name": f"{name} number",
                                              "segy_byte": int(t.il_b if name == N.ILINE
                                                               else t.xl_b)})
    return _Placement("2d", tmap, (N.CDP,), {N.CDP: ax}, sorting, extra, kk, False)


def _map_coordinates(p: _Placement, t: _Lines) -> tuple[np.ndarray, np.ndarray]:
    """CDP X / Y on the grid (NaN where no trace), scaled by the coordinate scalar."""
    gx = np.empty(p.tmap.size) if p.full else np.full(p.tmap.size, np.nan)
    gy = np.empty(p.tmap.size) if p.full else np.full(p.tmap.size, np.nan)
    gx[p.cell] = t.cx
    gy[p.cell] = t.cy
    if t.factor.size == 1:
        gx *= t.factor[0]
        gy *= t.factor[0]
    else:
        f = np.ones(p.tmap.size)
        f[p.cell] = t.factor
        gx *= f
        gy *= f
    return gx.reshape(p.tmap.shape), gy.reshape(p.tmap.shape)


def _place_in_memory(path, lay: SegyLayout, il_b, xl_b, cdp_x, cdp_y, cdp, coord_scalar,
                     offset_byte, offset, geometry):
    """Placement from every trace's words held at once (pre-stack offsets, 2-D lines,
    repeated pairs and the errors that name them): (placement, cdp_x grid, cdp_y grid,
    first coordinate scalar, number of offsets)."""
    words = _read_words(lay, _needed(path, il_b, xl_b, cdp_x, cdp_y, coord_scalar))
    il, xl = words[il_b], words[xl_b]
    keep, g, n_offsets = _select_offset(path, lay, il, xl, geometry, offset, offset_byte)
    cx, cy, sc = words[int(cdp_x)], words[int(cdp_y)], words[int(coord_scalar)]
    if keep is not None:
        il, xl, cx, cy, sc = il[keep], xl[keep], cx[keep], cy[keep], sc[keep]
    # one factor when the scalar is constant (the usual case): no per-trace float copies
    factor = _scalar_factor(sc[:1] if sc.min() == sc.max() else sc)
    t = _Lines(il, xl, il_b, xl_b,
               np.arange(lay.n_traces, dtype=np.int64) if keep is None else keep,
               cx, cy, sc, factor)
    lines_ok = not (not il.any() and not xl.any())  # line 0 is a line number (segyio's)
    if geometry == "3d" or (geometry == "auto" and lines_ok and g is not None and g.unique):
        place = _place_3d(path, t, g, lines_ok, keep is not None)
    else:
        cdps = _read_words(lay, {int(cdp): FIELD_WIDTH[int(cdp)]})[int(cdp)]
        place = _place_2d(path, t, g, lines_ok, cdps if keep is None else cdps[keep], cdp,
                          geometry)
    gx, gy = _map_coordinates(place, t)
    return place, gx, gy, int(sc[0]), n_offsets


def _scan(path, *, iline, xline, cdp_x, cdp_y, cdp, coord_scalar, offset_byte, offset,
          domain, geometry, sample_rate, endian) -> _Survey:
    if geometry not in ("auto", "3d", "2d"):
        raise ParameterError(f"geometry={geometry!r}: expected 'auto', '3d' or '2d'")
    if domain not in ("auto", "time", "twt", "depth"):
        raise ParameterError(f"domain={domain!r}: expected 'auto', 'time' or 'depth'")
    lay = read_layout(path, endian)
    il_b, xl_b, how, first = _line_words(path, lay, iline, xline, cdp_x, cdp_y, cdp,
                                         coord_scalar, offset_byte)
    vert = _vertical(path, lay, first, sample_rate, domain)
    streamed = None
    if offset is None and geometry != "2d":  # a post-stack 3-D grid: bounded memory
        streamed = _stream_3d(path, lay, il_b, xl_b, int(cdp_x), int(cdp_y),
                              int(coord_scalar))
    if streamed is not None:
        place, gx, gy, sc0 = streamed
        n_offsets = 1
    else:
        place, gx, gy, sc0, n_offsets = _place_in_memory(
            path, lay, il_b, xl_b, cdp_x, cdp_y, cdp, coord_scalar, offset_byte, offset,
            geometry)
    if lay.fmt == 4:
        _check_format4(path, lay)
    elif lay.fmt in (1, 5, 6):
        _check_float_values(path, lay)
    attrs = {
        N.SOURCE: os.path.abspath(os.fspath(path)),
        "text_header": lay.text,
        "sample_rate": vert.dt,
        "sample_rate_source": vert.dt_source,
        "sample_units": vert.units,
        "domain": vert.domain,
        "geometry": place.kind,
        "sorting": place.sorting,
        "segy_format": lay.fmt,
        "segy_format_name": FORMAT_NAMES.get(lay.fmt, "unknown"),
        "segy_revision": lay.binary["revision"],
        "endian": lay.endian_name,
        "endian_source": lay.endian_source,
        "n_extended_text_headers": lay.n_ext,
        "n_additional_trace_headers": lay.n_add_headers,
        "measurement_system": vert.length_units,
        "n_traces": int(lay.n_traces),
        "n_missing_traces": int((place.tmap < 0).sum()),
        "n_samples": int(lay.ns),
        "delay_recording_time": vert.delay,
        "iline_byte": int(il_b),
        "xline_byte": int(xl_b),
        "line_bytes_source": how,
        "cdp_byte": int(cdp),
        "cdp_x_byte": int(cdp_x),
        "cdp_y_byte": int(cdp_y),
        "coord_scalar_byte": int(coord_scalar),
        "coord_scalar": sc0,
        "offset_byte": int(offset_byte),
    }
    if offset is not None:
        attrs["offset"] = int(offset)
        attrs["n_offsets"] = n_offsets
    if lay.binary["extended_text"]:
        attrs["extended_text_header"] = "\n".join(lay.binary["extended_text"])
    return _Survey(path=os.fspath(path), kind=place.kind, dims=(*place.dims, vert.dim),
                   axes=place.axes, trace_map=place.tmap, n_samples=lay.ns,
                   vertical=vert.values, vdim=vert.dim, cdp_x=gx, cdp_y=gy,
                   out_dtype=_out_dtype(lay.fmt), layout=lay, attrs=attrs,
                   extra_coords=place.extra,
                   line_bytes={N.ILINE: il_b, N.XLINE: xl_b, N.CDP: int(cdp)})


def _check_float_values(path, lay: SegyLayout, n_check: int = 8) -> None:
    """Warn when float samples decode to nonsense (a wrong sample format code).

    Integers read as IBM or IEEE floats give infinities, NaNs and magnitudes beyond
    1e30 or below 1e-30; a few traces spread through the file show it.
    """
    take = np.unique(np.linspace(0, lay.n_traces - 1, min(lay.n_traces, n_check)).astype(int))
    with np.errstate(all="ignore"):
        v = _decode(_pread_traces(lay, take), lay.fmt, lay.endian, np.dtype(np.float64))
    nz = v[v != 0]
    if nz.size == 0:
        return
    a = np.abs(nz)
    bad = float(np.mean(~np.isfinite(nz) | (a > 1e30) | (a < 1e-30)))
    if bad > 0.05:
        _warn(path, f"{100 * bad:.0f}% of the samples checked decode as "
              f"{FORMAT_NAMES[lay.fmt]} to infinities, NaNs or magnitudes beyond 1e30 / "
              "below 1e-30: the sample format code (bytes 3225-3226) is probably wrong "
              "(integers stored as format 2, 3 or 8?)")


def _check_format4(path, lay: SegyLayout) -> None:
    """Format 4 (fixed point with gain): refuse true fixed point, read floats as segyio.

    Fixed-point-with-gain samples have a zero first byte; files that declare format 4
    over 4-byte floats (segyio's own test files do) are read as IEEE floats, which is
    what segyio returns for them.
    """
    take = np.unique(np.linspace(0, lay.n_traces - 1, min(lay.n_traces, 32)).astype(int))
    b = _pread_traces(lay, take).view(np.uint8).reshape(take.size, lay.ns, 4)
    first = b[..., 0] if lay.endian == ">" else b[..., 3]
    if b.any() and not first.any():
        raise _fail(path, "sample format 4 (4-byte fixed point with gain, obsolete) is not "
                    "supported", "convert the file to format 1 or 5 (e.g. with segyio or "
                    "SU's segyread/segywrite)")
    _warn(path, "sample format 4 (fixed point with gain, obsolete) is declared, but the "
          "samples are not fixed point (their first byte is not 0): read as 4-byte IEEE "
          "floats, as segyio does; check the values")
