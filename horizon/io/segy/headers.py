"""SEG-Y trace headers: one chunked pass over a memmap holding only the words asked for.
"""
from __future__ import annotations

import numpy as np

from .layout import FIELD_WIDTH, TRACE_HEADER_BYTES, SegyLayout, _fail, read_layout
from .samples import _map

#: traces per chunk of the header pass, at most (see CHUNK_BYTES)
CHUNK_TRACES = 1 << 20
#: bytes of file mapped at a time: a mapped page a pass has touched counts in the
#: process's resident memory until it is unmapped, so each chunk is mapped on its own
CHUNK_BYTES = 16 * 2**20
# --------------------------------------------------------------------------------------
# trace headers: one chunked pass over a memmap holding only the words asked for
# --------------------------------------------------------------------------------------
def _field_width(path, byte: int, name: str, param: str) -> int:
    byte = int(byte)
    if byte in FIELD_WIDTH:
        return FIELD_WIDTH[byte]
    if 1 <= byte <= TRACE_HEADER_BYTES:
        first = max(b for b in FIELD_WIDTH if b < byte)
        raise _fail(path, f"could not read {name} at trace-header byte {byte}: it is inside "
                    f"the {FIELD_WIDTH[first]}-byte field at bytes {first}-"
                    f"{first + FIELD_WIDTH[first] - 1}",
                    f"pass {param}=<first byte of the field> (e.g. 189, 193, 181, 185, 21, 9)")
    raise _fail(path, f"could not read {name} at trace-header byte {byte}: a trace header "
                "has bytes 1-240", f"pass {param}=<first byte of the field, 1-240>")


def _read_words(layout: SegyLayout, widths: dict[int, int], start: int = 0,
                stop: int | None = None, chunk: int | None = None) -> dict[int, np.ndarray]:
    """Header words ``{first byte: values}`` of traces ``start:stop`` (native int32/16).

    Adjacent words of one width are read as one field (181-196 is one 16-byte copy), and
    the file is walked ``chunk`` traces at a time (at most CHUNK_BYTES of file), each
    chunk mapped and unmapped on its own, so the resident memory of the pass stays
    bounded by one chunk whatever the file size.
    """
    stop = layout.n_traces if stop is None else stop
    chunk = min(CHUNK_TRACES, max(1, CHUNK_BYTES // layout.record_bytes)) \
        if chunk is None else max(1, int(chunk))
    runs: list[list[int]] = []  # [first byte, width, count]
    for b in sorted(widths):
        w = widths[b]
        if runs and runs[-1][1] == w and 0 <= b - (runs[-1][0] + w * runs[-1][2]) <= 8 \
                and (b - runs[-1][0]) % w == 0:
            # one strided copy costs about the same for 4 or 24 bytes: bridge small gaps
            runs[-1][2] = (b - runs[-1][0]) // w + 1
        else:
            runs.append([b, w, 1])
    dt = np.dtype({"names": [f"r{i}" for i in range(len(runs))],
                   "formats": [(f"{layout.endian}i{w}", (k,)) for _, w, k in runs],
                   "offsets": [b - 1 for b, _, _ in runs],
                   "itemsize": layout.record_bytes})
    # one native array per run, filled chunk by chunk with one strided, byte-swapping
    # copy; the words are its columns (views), so no word is copied twice
    blocks = [np.empty((max(0, stop - start), k), dtype=np.int32 if w == 4 else np.int16)
              for _, w, k in runs]
    for s in range(start, stop, chunk):
        e = min(stop, s + chunk)
        blk = _map(layout, dt, s, e)
        for i, block in enumerate(blocks):
            block[s - start : e - start] = blk[f"r{i}"]
        del blk
    out = {}
    for (b0, w, k), block in zip(runs, blocks, strict=True):
        for j in range(k):
            if b0 + w * j in widths:
                out[b0 + w * j] = block[:, j]
    return out


def scan_headers(path, words=(189, 193, 181, 185, 71), *, endian: str = "auto",
                 chunk: int | None = None) -> dict[int, np.ndarray]:
    """Read trace-header words of every trace in one pass.

    Parameters
    ----------
    path : str or path-like
    words : sequence of int
        First bytes (1-240) of standard trace-header fields; the width (2 or 4 bytes)
        is the field's.
    endian : {"auto", "big", "little"}
    chunk : int, optional
        Traces per chunk (bounds the memory of the pass; default CHUNK_TRACES).

    Returns
    -------
    dict
        ``{byte: ndarray of shape (n_traces,)}``, int32 for 4-byte words, int16 for
        2-byte words.
    """
    layout = read_layout(path, endian)
    widths = {int(b): _field_width(path, b, f"byte {b}", "words") for b in words}
    return _read_words(layout, widths, chunk=chunk)
