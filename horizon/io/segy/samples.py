"""SEG-Y samples: vectorised decoding of every sample format (IBM float included),
read with one ``pread`` per run of consecutive traces.
"""
from __future__ import annotations

import os

import numpy as np

from horizon.errors import HorizonIOError

from .._util import display
from .layout import _FORMAT_CODE, SegyLayout


# --------------------------------------------------------------------------------------
# samples: vectorised decoding of every format
# --------------------------------------------------------------------------------------
def ibm_to_float32(words: np.ndarray) -> np.ndarray:
    """IBM System/360 single-precision floats (as native uint32 words) to float32.

    value = (-1)^sign * 0.mantissa (24 bits, base 16) * 16^(exponent - 64). Exact for
    every IBM number inside float32's range; smaller magnitudes round to float32
    subnormals or zero, larger ones become +-inf.

    Parameters
    ----------
    words : ndarray of uint32, any shape

    Returns
    -------
    ndarray of float32, same shape
    """
    u = np.asarray(words, dtype=np.uint32)
    mant = (u & np.uint32(0x00FFFFFF)).astype(np.float64)
    expo = ((u >> np.uint32(24)) & np.uint32(0x7F)).astype(np.int32)
    val = np.ldexp(mant, 4 * expo - 280)  # 0.m * 16^(e-64) = m * 2^(4e - 256 - 24)
    with np.errstate(over="ignore"):
        out = val.astype(np.float32)
    # negative numbers; a signed zero stays +0 (as segyio reads it)
    neg = ((u & np.uint32(0x80000000)) != 0) & (mant != 0)
    np.negative(out, out=out, where=neg)
    return out


def _out_dtype(fmt: int) -> np.dtype:
    """float32, or float64 where float32 would round the stored values."""
    return np.dtype(np.float64) if fmt in (2, 6, 9, 10, 12) else np.dtype(np.float32)


def _sample_dtype(layout: SegyLayout) -> np.dtype:
    if layout.fmt in (7, 15):
        return np.dtype((np.uint8, (3,)))
    return np.dtype(layout.endian + _FORMAT_CODE[layout.fmt])


def _decode(raw: np.ndarray, fmt: int, endian: str, out: np.dtype) -> np.ndarray:
    """Stored samples (as read from the file) to ``out`` values."""
    if fmt == 1:
        return ibm_to_float32(raw.astype(np.uint32)).astype(out, copy=False)
    if fmt in (7, 15):
        b = raw.astype(np.int32)
        hi, mid, lo = (b[..., 0], b[..., 1], b[..., 2]) if endian == ">" else (
            b[..., 2], b[..., 1], b[..., 0])
        v = (hi << 16) | (mid << 8) | lo
        if fmt == 7:
            v = np.where(v >= 1 << 23, v - (1 << 24), v)
        return v.astype(out)
    return raw.astype(out)


def _map(layout: SegyLayout, dtype: np.dtype, first: int, stop: int) -> np.memmap:
    """A read-only map of traces ``first:stop`` as records of ``dtype``."""
    return np.memmap(layout.path, dtype=dtype, mode="r",
                     offset=layout.trace0 + first * layout.record_bytes,
                     shape=(stop - first,))


def _samples_dtype(layout: SegyLayout) -> np.dtype:
    """A trace record seen as its samples only (headers skipped)."""
    return np.dtype({"names": ["d"], "formats": [(_sample_dtype(layout), (layout.ns,))],
                     "offsets": [layout.header_bytes], "itemsize": layout.record_bytes})


def _pread_traces(layout: SegyLayout, idx: np.ndarray) -> np.ndarray:
    """Stored samples of traces ``idx`` (sorted), read with ``pread``.

    Shape (len(idx), ns) (3-byte formats: (len(idx), ns, 3)), in the file's sample
    format. Runs of consecutive traces are one read each (headers skipped after the
    read), a lone trace reads only its samples. Reading, not mapping: a mapped page
    stays resident (and the kernel maps whole folios around each fault, megabytes for
    one trace), while a read leaves only the output in memory. A file that got shorter
    since it was opened gives a short read, reported as such.
    """
    sd = _sample_dtype(layout)
    rec, hdr, ns = layout.record_bytes, layout.header_bytes, layout.ns
    nbytes = ns * layout.sample_bytes
    out = np.empty((idx.size, ns), dtype=sd)
    if idx.size == 0:
        return out
    breaks = np.flatnonzero(np.diff(idx) != 1) + 1
    starts = np.concatenate([[0], breaks])
    ends = np.concatenate([breaks, [idx.size]])
    fd = os.open(layout.path, os.O_RDONLY)
    try:
        for a, b in zip(starts.tolist(), ends.tolist(), strict=True):
            t0, m = int(idx[a]), b - a
            if m == 1:
                want, pos = nbytes, layout.trace0 + t0 * rec + hdr
                buf = np.empty(want, dtype=np.uint8)
            else:
                want, pos = m * rec, layout.trace0 + t0 * rec
                buf = np.empty(want, dtype=np.uint8)
            got = os.preadv(fd, [buf], pos)
            if got != want:
                raise HorizonIOError(f"{display(layout.path)}: short read at byte {pos} "
                                     f"({got} of {want} bytes) — the file was truncated "
                                     "since it was opened; open it again")
            if m == 1:  # the bytes of one trace's samples, into its row
                out[a].reshape(-1).view(np.uint8)[:] = buf
            else:
                out[a:b] = buf.view(_samples_dtype(layout))["d"]
    finally:
        os.close(fd)
    return out


def _read_traces(layout: SegyLayout, idx: np.ndarray, skey: slice) -> np.ndarray:
    """Stored samples ``skey`` of traces ``idx`` (sorted), as stored in the file.

    The one place the lazy array reads trace data (tests count calls here).
    """
    return _pread_traces(layout, idx)[:, skey]
