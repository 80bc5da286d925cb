"""SEG-Y post-stack volumes and lines as lazy :class:`xarray.DataArray` objects.

The reader needs no SEG-Y library. It parses the 3600-byte file header itself (byte
order from the rev-2 byte-order word or the sample format code, samples per trace,
extended textual headers, additional trace headers), checks the layout against the
file size, then reads the few trace-header words it needs (inline, crossline, CDP X/Y,
coordinate scalar; offsets and CDP numbers only when the geometry asks for them) in one
chunked pass through an :class:`numpy.memmap` whose structured dtype holds only those
words. It builds the regular grid and a ``(iline, xline) -> trace index`` map from the
header values, and returns a DataArray whose data is a lazy :class:`SegyBackendArray`:
selecting one inline reads only that inline's traces (``pread``, one read per run of
consecutive traces), converted by vectorised NumPy (IBM float included). Missing traces
(irregular surveys) read as NaN. Nothing stays open or mapped between reads, so the
array pickles as its path and layout and its resident memory is what it returns.

Names follow segysak: dims ``iline``, ``xline`` (``cdp`` for 2-D lines) and ``twt``
(ms) or ``depth`` (m or ft); coords ``cdp_x`` and ``cdp_y``; variable ``data``.
"""

from __future__ import annotations

import logging
import os
import re
import struct
import warnings
from dataclasses import dataclass, field
from functools import partial
from typing import Literal

import numpy as np
import xarray as xr
from xarray.backends import BackendArray
from xarray.core import indexing

from horizon import _names as N
from horizon.errors import HorizonIOError, HorizonWarning, ParameterError

from ._util import check_readable, display

__all__ = ["SegyBackendArray", "describe_segy", "ibm_to_float32", "open_segy",
           "scan_headers"]

logger = logging.getLogger(__name__)

TEXT_HEADER_BYTES = 3200
BINARY_HEADER_BYTES = 400
TRACE_HEADER_BYTES = 240
#: bytes per sample of each SEG-Y data sample format code (rev 2)
FORMAT_BYTES = {1: 4, 2: 4, 3: 2, 4: 4, 5: 4, 6: 8, 7: 3, 8: 1, 9: 8, 10: 4, 11: 2,
                12: 8, 15: 3, 16: 1}
FORMAT_NAMES = {1: "4-byte IBM float", 2: "4-byte signed integer", 3: "2-byte signed integer",
                4: "4-byte fixed point with gain (obsolete)", 5: "4-byte IEEE float",
                6: "8-byte IEEE float", 7: "3-byte signed integer",
                8: "1-byte signed integer", 9: "8-byte signed integer",
                10: "4-byte unsigned integer", 11: "2-byte unsigned integer",
                12: "8-byte unsigned integer", 15: "3-byte unsigned integer",
                16: "1-byte unsigned integer"}
#: NumPy type of one sample as stored (3-byte formats are read as 3 bytes)
_FORMAT_CODE = {1: "u4", 2: "i4", 3: "i2", 4: "f4", 5: "f4", 6: "f8", 8: "i1", 9: "i8",
                10: "u4", 11: "u2", 12: "u8", 16: "u1"}
#: the most sample data read from the file in one gather (bytes of output)
MAX_BLOCK_BYTES = 32 * 2**20
#: traces per chunk of the header pass, at most (see CHUNK_BYTES)
CHUNK_TRACES = 1 << 20
#: bytes of file mapped at a time: a mapped page a pass has touched counts in the
#: process's resident memory until it is unmapped, so each chunk is mapped on its own
CHUNK_BYTES = 64 * 2**20
#: traces whose candidate line words are read to detect the line bytes (a prefix: in
#: a sorted survey it covers whole lines, so a right guess gives a filled grid)
DETECT_TRACES = 1 << 16
#: inline/crossline byte pairs tried when none are given (rev 1; field record / CDP;
#: sequence in reel / energy source point)
CANDIDATE_LINE_BYTES = ((189, 193), (9, 21), (5, 17))

# first bytes of the standard (rev 1) trace-header fields, by width; they tile bytes
# 1-240 (233 and 237 are the unassigned words often used for line numbers)
_FOUR = (1, 5, 9, 13, 17, 21, 25, 37, 41, 45, 49, 53, 57, 61, 65, 73, 77, 81, 85, 181,
         185, 189, 193, 197, 205, 219, 225, 233, 237)
_TWO = (29, 31, 33, 35, 69, 71, *range(89, 181, 2), 201, 203, 209, 211, 213, 215, 217,
        223, 229, 231)
FIELD_WIDTH = {**{b: 4 for b in _FOUR}, **{b: 2 for b in _TWO}}

_DEPTH_TEXT = re.compile(
    r"DOMAIN\W{0,3}DEPTH|DEPTH\W{0,3}DOMAIN|\bPSDM\b|DEPTH[- ]MIGRAT|\bZ\W{0,3}DEPTH\b"
    r"|SAMPLES? (?:IN|UNITS?\W{0,3}) ?(?:M|METRES|METERS|FT|FEET)\b"
)
_TIME_TEXT = re.compile(r"DOMAIN\W{0,3}(?:TIME|TWT)|(?:TIME|TWT)\W{0,3}DOMAIN|\bPSTM\b")
_ENDTEXT = "((SEG:ENDTEXT))"


def _fail(path, what: str, fix: str = "") -> HorizonIOError:
    return HorizonIOError(f"{display(path)}: {what}" + (f" — {fix}" if fix else ""))


def _warn(path, what: str) -> None:
    warnings.warn(f"{display(path)}: {what}", HorizonWarning, stacklevel=4)


# --------------------------------------------------------------------------------------
# file layout: byte order, sample format, samples per trace, extended headers, size
# --------------------------------------------------------------------------------------
@dataclass(frozen=True)
class SegyLayout:
    """Where everything is in a SEG-Y file (from its 3600-byte header and its size).

    Attributes
    ----------
    path : str
    size : int
        File size, bytes, when the layout was read.
    endian : {">", "<"}
        Byte order of every binary number (headers and samples).
    endian_source : str
        How the byte order was found ("byte-order word, bytes 3297-3300",
        "sample format code, bytes 3225-3226" or "given").
    fmt : int
        Sample format code.
    ns : int
        Samples per trace.
    n_ext : int
        Extended textual headers (3200 bytes each) after the binary header.
    n_ext_word : int
        The count as written in bytes 3505-3506 (-1: variable, ended by a stanza).
    n_add_headers : int
        Additional 240-byte trace headers per trace (rev 2, bytes 3507-3508).
    n_traces : int
    text : str
        The textual header, 40 lines of 80 characters, decoded from EBCDIC or ASCII.
    binary : dict
        The binary-header words used (interval, measurement system, revision ...).
    """

    path: str
    size: int
    endian: str
    endian_source: str
    fmt: int
    ns: int
    n_ext: int
    n_ext_word: int
    n_add_headers: int
    n_traces: int
    text: str
    binary: dict = field(default_factory=dict)

    @property
    def trace0(self) -> int:
        """Byte offset of the first trace header."""
        return TEXT_HEADER_BYTES + BINARY_HEADER_BYTES + TEXT_HEADER_BYTES * self.n_ext

    @property
    def header_bytes(self) -> int:
        """Bytes of trace header(s) before each trace's samples."""
        return TRACE_HEADER_BYTES * (1 + self.n_add_headers)

    @property
    def sample_bytes(self) -> int:
        return FORMAT_BYTES[self.fmt]

    @property
    def record_bytes(self) -> int:
        """Bytes of one trace: header(s) and samples."""
        return self.header_bytes + self.ns * self.sample_bytes

    @property
    def endian_name(self) -> str:
        return "big" if self.endian == ">" else "little"


def _decode_text(raw: bytes) -> str:
    """A textual header as 80-character lines, from EBCDIC or ASCII (whichever reads)."""
    def score(s):
        return sum(c.isalnum() or c == " " for c in s)

    asc, ebc = raw.decode("latin-1"), raw.decode("cp037")
    txt = ebc if score(ebc) > score(asc) else asc
    txt = "".join(c if 32 <= ord(c) < 127 else " " for c in txt)
    lines = [txt[i : i + 80].rstrip() for i in range(0, len(txt), 80)]
    return "\n".join(lines).rstrip()


def _is_endtext(block: bytes) -> bool:
    for enc in ("latin-1", "cp037"):
        if _ENDTEXT in re.sub(r"\s+", "", block.decode(enc)).upper():
            return True
    return False


def _endian_of(path, binh: bytes, endian: str) -> tuple[str, str]:
    e = str(endian).lower()
    if e in ("big", "msb", ">"):
        return ">", "given"
    if e in ("little", "lsb", "<"):
        return "<", "given"
    if e != "auto":
        raise ParameterError(f"endian={endian!r}: expected 'auto', 'big' or 'little'")
    word = struct.unpack(">I", binh[96:100])[0]
    if word == 0x01020304:
        return ">", "byte-order word, bytes 3297-3300"
    if word == 0x04030201:
        return "<", "byte-order word, bytes 3297-3300"
    f_be, f_le = struct.unpack(">h", binh[24:26])[0], struct.unpack("<h", binh[24:26])[0]
    be_ok, le_ok = f_be in FORMAT_BYTES, f_le in FORMAT_BYTES
    if be_ok and not le_ok:
        return ">", "sample format code, bytes 3225-3226"
    if le_ok and not be_ok:
        return "<", "sample format code, bytes 3225-3226"
    raise _fail(path, f"not a readable SEG-Y file: the sample format code (bytes 3225-3226) "
                f"is {f_be} read big-endian and {f_le} read little-endian, neither a SEG-Y "
                "format", "expected 1 (IBM float), 2/3/7/8/9 (signed integers), 5/6 (IEEE "
                "float) or 10/11/12/15/16 (unsigned); the file is corrupt or not SEG-Y")


def read_layout(path, endian: str = "auto") -> SegyLayout:
    """Read and check a SEG-Y file's layout (file header, trace size, trace count).

    Parameters
    ----------
    path : str or path-like
    endian : {"auto", "big", "little"}
        ``"auto"`` takes the rev-2 byte-order word (bytes 3297-3300) when it is set,
        else the byte order in which the sample format code (bytes 3225-3226) is a
        SEG-Y format.

    Returns
    -------
    SegyLayout

    Raises
    ------
    HorizonIOError
        Not SEG-Y, no traces, or headers that disagree with the file size (the
        message says how many bytes the headers expect and which word to check).
    """
    hint = ("a SEG-Y file starts with a 3600-byte header (3200 bytes of text, 400 "
            "binary) followed by the traces")
    p = check_readable(path, "SEG-Y file", min_size=TEXT_HEADER_BYTES + BINARY_HEADER_BYTES,
                       hint=hint)
    size = p.stat().st_size
    with p.open("rb") as fh:
        head = fh.read(TEXT_HEADER_BYTES + BINARY_HEADER_BYTES)
        binh = head[TEXT_HEADER_BYTES:]
        e, e_src = _endian_of(path, binh, endian)

        def word(off, f):
            return struct.unpack(e + f, binh[off : off + struct.calcsize(f)])[0]

        fmt = word(24, "h")
        if fmt not in FORMAT_BYTES:
            raise _fail(path, f"not a readable SEG-Y file: read "
                        f"{'big' if e == '>' else 'little'}-endian, the sample format code "
                        f"(bytes 3225-3226) is {fmt}",
                        "try endian='auto'; the file is corrupt or not SEG-Y")
        rev = (binh[300], binh[301])
        bin_ns, ext_ns = word(20, "H"), word(68, "i")
        n_ext_word, n_add = word(304, "h"), word(306, "h")
        # --- extended textual headers: a count, or -1 and stanzas up to ((SEG: EndText))
        if n_ext_word >= 0:
            n_ext = n_ext_word
        elif n_ext_word == -1:
            n_ext, pos = 0, TEXT_HEADER_BYTES + BINARY_HEADER_BYTES
            while True:
                fh.seek(pos)
                block = fh.read(TEXT_HEADER_BYTES)
                if len(block) < TEXT_HEADER_BYTES:
                    raise _fail(path, "bytes 3505-3506 announce a variable number of "
                                "extended text headers (-1), but no ((SEG: EndText)) stanza "
                                f"ends them before the end of the file ({n_ext} read)",
                                "the file is truncated or its binary header is corrupt")
                n_ext += 1
                pos += TEXT_HEADER_BYTES
                if _is_endtext(block):
                    break
        else:
            raise _fail(path, f"not a readable SEG-Y file: {n_ext_word} extended text "
                        "headers announced in bytes 3505-3506",
                        "expected 0 or more, or -1 (ended by a ((SEG: EndText)) stanza); "
                        "the binary header is corrupt")
        ext_texts = []
        for k in range(min(n_ext, 64)):
            fh.seek(TEXT_HEADER_BYTES + BINARY_HEADER_BYTES + TEXT_HEADER_BYTES * k)
            ext_texts.append(_decode_text(fh.read(TEXT_HEADER_BYTES)))
        start = TEXT_HEADER_BYTES + BINARY_HEADER_BYTES + TEXT_HEADER_BYTES * n_ext
        fh.seek(start + 114)
        tr = fh.read(4)
        tr_ns = struct.unpack(e + "H", tr[:2])[0] if len(tr) == 4 else 0

    # --- samples per trace and additional trace headers, checked against the size
    # SEG-Y rev 2 puts a 32-bit sample count in 3269-3272 (used when the 16-bit one is 0,
    # or when the file says it is rev 2); old files may hold noise there, and some write
    # only the trace header's count: take the first reading that fits the file size.
    primary = ext_ns if ext_ns > 0 and (bin_ns == 0 or rev[0] >= 2) else bin_ns
    ns_cands = [v for v in dict.fromkeys([primary, bin_ns, ext_ns, tr_ns]) if v > 0]
    add_cands = list(dict.fromkeys([n_add if (rev[0] >= 2 and n_add > 0) else 0, 0]))
    nb = FORMAT_BYTES[fmt]
    body = size - start
    if body < 0:
        raise _fail(path, f"{n_ext} extended text headers announced (bytes 3505-3506) need "
                    f"{start} bytes, but the file has only {size}",
                    "the file is truncated or its binary header is corrupt")
    if not ns_cands:
        raise _fail(path, "the number of samples per trace is 0 in the binary header "
                    "(bytes 3221-3222 and 3269-3272) and in the first trace header (bytes "
                    "115-116)", "the file is corrupt or not SEG-Y")
    if body == 0:
        raise _fail(path, "holds no traces: the file ends after its headers",
                    "expected at least one trace after the 3600-byte header")
    chosen = None
    for add in add_cands:
        for ns in ns_cands:
            rec = TRACE_HEADER_BYTES * (1 + add) + ns * nb
            if body % rec == 0:
                chosen = (ns, add)
                break
        if chosen:
            break
    if chosen is None:
        rec = TRACE_HEADER_BYTES * (1 + add_cands[0]) + ns_cands[0] * nb
        n_whole, rest = divmod(body, rec)
        if n_whole == 0:
            raise _fail(path, f"holds no complete trace: {body} bytes after the headers, "
                        f"but one trace of {ns_cands[0]} samples ({FORMAT_NAMES[fmt]}) "
                        f"needs {rec}", "the file is truncated or its binary header "
                        "(samples per trace, bytes 3221-3222; format, bytes 3225-3226) is "
                        "wrong")
        fits = sorted({c for c, b in FORMAT_BYTES.items() if b != nb and body % (
            TRACE_HEADER_BYTES * (1 + add_cands[0]) + ns_cands[0] * b) == 0})
        if fits:
            cause = (f"the size fits {FORMAT_BYTES[fits[0]]}-byte samples (format "
                     f"{' or '.join(map(str, fits))}) but the binary header's sample format "
                     f"(bytes 3225-3226) says {fmt} ({FORMAT_NAMES[fmt]}): the format code "
                     "is probably wrong (rewrite it)")
        else:
            cause = ("the file is truncated (re-copy or re-export it), or its samples per "
                     "trace (bytes 3221-3222) or extended text header count (bytes "
                     "3505-3506) is wrong")
        raise _fail(path, f"the file looks truncated: {n_whole + 1} traces of {rec} bytes "
                    f"expected from the headers ({TRACE_HEADER_BYTES * (1 + add_cands[0])}"
                    f"-byte header + {ns_cands[0]} samples of {nb} bytes, after {start} "
                    f"bytes of file headers), file has {size} bytes; the last trace has "
                    f"only {rest} of its {rec} bytes", cause)
    ns, add = chosen
    if ns != primary and primary > 0:
        _warn(path, f"the binary header says {primary} samples per trace, which does not "
              f"fit the file size; using {ns} (from "
              f"{'the first trace header, bytes 115-116' if ns == tr_ns else 'the binary header'}),"
              " which does")
    binary = {
        "interval": word(16, "h"),
        "measurement_system": word(54, "h"),
        "revision": f"{rev[0]}.{rev[1]}",
        "bin_samples": bin_ns,
        "ext_samples": ext_ns,
        "extended_text": ext_texts,
    }
    return SegyLayout(path=os.fspath(path), size=size, endian=e, endian_source=e_src,
                      fmt=fmt, ns=ns, n_ext=n_ext, n_ext_word=n_ext_word, n_add_headers=add,
                      n_traces=body // (TRACE_HEADER_BYTES * (1 + add) + ns * nb),
                      text=_decode_text(head[:TEXT_HEADER_BYTES]), binary=binary)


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


# --------------------------------------------------------------------------------------
# geometry
# --------------------------------------------------------------------------------------
def _axis(values: np.ndarray) -> np.ndarray:
    """Sorted line numbers of a grid axis: the unique values, gaps filled when regular."""
    lo, hi = int(values.min()), int(values.max())
    if hi - lo <= max(4 * values.size, 1 << 16):  # O(n + span) instead of a sort
        u = np.flatnonzero(np.bincount(np.subtract(values, lo, dtype=np.int64),
                                       minlength=hi - lo + 1)) + lo
    else:
        u = np.unique(np.asarray(values, dtype=np.int64))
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


def _scan(path, *, iline, xline, cdp_x, cdp_y, cdp, coord_scalar, offset_byte, offset,
          domain, geometry, sample_rate, endian) -> _Survey:
    if geometry not in ("auto", "3d", "2d"):
        raise ParameterError(f"geometry={geometry!r}: expected 'auto', '3d' or '2d'")
    if domain not in ("auto", "time", "twt", "depth"):
        raise ParameterError(f"domain={domain!r}: expected 'auto', 'time' or 'depth'")
    lay = read_layout(path, endian)
    n = lay.n_traces
    detect = iline is None and xline is None
    il_b = 189 if iline is None else int(iline)
    xl_b = 193 if xline is None else int(xline)

    def needed(il_b, xl_b) -> dict[int, int]:  # {first byte: width} of the words read
        return {il_b: _field_width(path, il_b, "inline numbers", "iline"),
                xl_b: _field_width(path, xl_b, "crossline numbers", "xline"),
                int(cdp_x): _field_width(path, cdp_x, "CDP X coordinates", "cdp_x"),
                int(cdp_y): _field_width(path, cdp_y, "CDP Y coordinates", "cdp_y"),
                int(coord_scalar): _field_width(path, coord_scalar, "the coordinate "
                                                "scalar", "coord_scalar")}

    needed(il_b, xl_b)  # bad byte locations fail before any reading
    _field_width(path, cdp, "CDP numbers", "cdp")
    _field_width(path, offset_byte, "offsets", "offset_byte")
    # --- one pass; its first traces also give the candidate line words for detection
    with open(lay.path, "rb") as fh:
        fh.seek(lay.trace0)
        th = fh.read(TRACE_HEADER_BYTES)
    first = {b: struct.unpack(lay.endian + "h", th[b - 1 : b + 1])[0]
             for b in (109, 115, 117, 215)}
    head_n = min(n, DETECT_TRACES) if detect else 0
    head = _read_words(lay, {b: 4 for pair in CANDIDATE_LINE_BYTES for b in pair}, 0,
                       head_n) if detect else {}
    how = "given"
    if detect:
        found = _detect_line_bytes(path, head)
        how = "default"
        if found is not None:
            il_b, xl_b = found
            how = "detected"
        if (il_b, xl_b) != (189, 193):
            logger.info("%s: inline/crossline at bytes %d/%d (%s)", display(path), il_b,
                        xl_b, how)
    # the prefix's candidate words are read twice when detecting: 64k traces, cheaper
    # than joining every word of the whole file afterwards
    words = _read_words(lay, needed(il_b, xl_b))
    del head
    il, xl = words[il_b], words[xl_b]

    # --- vertical axis ------------------------------------------------------------
    dt, dt_src = _sample_interval(path, lay, first, sample_rate)
    text = lay.text
    if domain == "auto":
        up = text.upper()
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
    vertical = delay + dt * np.arange(lay.ns, dtype=np.float64)

    # --- pre-stack: several traces per (iline, xline), told apart by their offsets
    keep = None  # trace indices kept (offset selection), None = all
    g = _grid(il, xl) if geometry != "2d" else None
    n_offsets = 1
    if geometry != "2d" and (g is None or not g.unique or offset is not None):
        off = _read_words(lay, {int(offset_byte): _field_width(
            path, offset_byte, "offsets", "offset_byte")})[int(offset_byte)]
        uoff = np.unique(off)
        triple_unique = g is not None and uoff.size > 1 and np.unique(
            g.flat.astype(np.int64) * uoff.size + np.searchsorted(uoff, off)).size == n
        if offset is not None:
            sel = np.flatnonzero(off == int(offset))
            if sel.size == 0:
                shown = ", ".join(map(str, uoff[:12])) + (" ..." if uoff.size > 12 else "")
                raise _fail(path, f"offset={offset}: no trace has this offset at byte "
                            f"{offset_byte}", f"the offsets are {shown}")
            keep = sel
            il, xl = il[sel], xl[sel]
            g = _grid(il, xl)
            n_offsets = int(uoff.size)
        elif triple_unique:
            per = int(g.counts.max())
            shown = ", ".join(map(str, uoff[:8])) + (" ..." if uoff.size > 8 else "")
            raise _fail(path, f"pre-stack: {per} offsets per trace location (offsets "
                        f"{shown} at byte {offset_byte}); pick one offset (offset=..., CLI "
                        "--offset) or stack first")
    n_used = il.size
    zero_il, zero_xl = not il.any(), not xl.any()
    lines_ok = not (zero_il and zero_xl)  # line 0 is a line number (segyio's test files)
    pairs_unique = g is not None and g.unique
    looks_3d = g is not None and g.shape[0] > 1 and g.shape[1] > 1
    cx, cy = words[int(cdp_x)], words[int(cdp_y)]  # stored integers, per trace
    sc = words[int(coord_scalar)]
    if keep is not None:
        cx, cy, sc = cx[keep], cy[keep], sc[keep]
    # one factor when the scalar is constant (the usual case): no per-trace float copies
    factor = _scalar_factor(sc[:1] if sc.min() == sc.max() else sc)

    def xy():  # per-trace map coordinates, only for the (small) 2-D decisions
        return cx * factor, cy * factor
    tix = np.arange(lay.n_traces, dtype=np.int64) if keep is None else keep

    def dup_error():
        c = int(np.flatnonzero(g.counts > 1)[0])
        tr = np.flatnonzero(g.flat == c)
        n_rep = int((g.counts > 1).sum())
        shown = ", ".join(map(str, tix[tr[:4]])) + (" ..." if tr.size > 4 else "")
        return _fail(path, f"duplicate traces: traces {shown} (0-based) share inline "
                     f"{int(il[tr[0]])} / crossline {int(xl[tr[0]])} (bytes {il_b}/{xl_b}); "
                     f"{n_rep} (inline, crossline) pairs are repeated in all",
                     "the file holds some traces twice, or the line numbers are at other "
                     "bytes (pass iline=... / xline=...; CLI --iline-byte / --xline-byte)")

    use_3d = geometry == "3d" or (geometry == "auto" and lines_ok and pairs_unique)
    full = False  # every grid cell holds a trace
    cdps = None
    if not use_3d and geometry == "auto":
        cdps = _read_words(lay, {int(cdp): FIELD_WIDTH[int(cdp)]})[int(cdp)]
        if keep is not None:
            cdps = cdps[keep]
    if use_3d:
        if not lines_ok or not pairs_unique:
            which = ("all zero" if not lines_ok else
                     "too sparse for a grid" if g is None else None)
            if which is None:
                raise dup_error()
            raise _fail(path, f"could not read inline/crossline numbers at bytes {il_b}/"
                        f"{xl_b}: the values are {which}",
                        "the file may use other header bytes; pass iline=... / xline=... "
                        "(CLI --iline-byte / --xline-byte; common alternatives: 9/21, 5/21, "
                        "221/225) or geometry='2d' for a 2-D line")
        kind = "3d"
        full = bool(g.counts.all())  # every cell gets a trace: no fill needed
        # traces in grid order (a full, inline-sorted survey): no scatter needed
        in_order = full and keep is None and g.flat.size == g.counts.size and bool(
            np.all(g.flat[1:] > g.flat[:-1]))
        if in_order:
            tmap = tix
        else:
            tmap = (np.empty if full else partial(np.full, fill_value=-1))(
                g.counts.size, dtype=np.int64)
            tmap[g.flat] = tix
        tmap = tmap.reshape(g.shape)
        dims = (N.ILINE, N.XLINE, vdim)
        axes = {N.ILINE: g.il_axis, N.XLINE: g.xl_axis}
        sorting = _sorting(il, xl)
        extra = {}
        cell = slice(None) if in_order else g.flat
    else:
        if cdps is None:
            cdps = _read_words(lay, {int(cdp): FIELD_WIDTH[int(cdp)]})[int(cdp)]
            if keep is not None:
                cdps = cdps[keep]
        cdp_ok = bool(cdps.any()) and np.unique(cdps).size == n_used
        if geometry == "auto" and lines_ok and looks_3d and not pairs_unique and not (
                cdp_ok and not _covers_area(*xy())):
            raise dup_error()
        if geometry == "auto" and cdp_ok and _covers_area(*xy()):
            raise _fail(path, f"could not read inline/crossline numbers at bytes {il_b}/"
                        f"{xl_b} (values all zero or not unique), and the CDP coordinates "
                        "cover an area, so this is not a straight 2-D line",
                        "the file may use other header bytes; pass iline=... / xline=... "
                        "(CLI --iline-byte / --xline-byte; common alternatives: 9/21, 5/21, "
                        "221/225), or geometry='2d' for a crooked 2-D line")
        if geometry == "auto" and not cdp_ok:
            if _covers_area(*xy()):
                raise _fail(path, f"could not read inline/crossline numbers at bytes "
                            f"{il_b}/{xl_b} (values all zero or not unique) nor CDP numbers "
                            f"at byte {cdp} (values all zero or repeated)",
                            "the file may use other header bytes; pass iline=... / "
                            "xline=... (CLI --iline-byte / --xline-byte) for a 3-D volume, "
                            "or cdp=... (or geometry='2d', which numbers traces 1..N) for a "
                            "2-D line")
            _warn(path, f"no inline/crossline numbers at bytes {il_b}/{xl_b} and no CDP "
                  f"numbers at byte {cdp} (all zero or repeated): opened as a 2-D line of "
                  f"{n_used} traces numbered 1..{n_used} in file order (pass iline=... / "
                  "xline=..., CLI --iline-byte / --xline-byte, or cdp=... if the numbers "
                  "are elsewhere)")
        kind = "2d"
        cdp_vals = cdps.astype(np.int64) if cdp_ok else np.arange(1, n_used + 1,
                                                                  dtype=np.int64)
        ax = _axis(cdp_vals)
        kk = _positions(ax, cdp_vals)
        tmap = np.full((ax.size,), -1, dtype=np.int64)
        tmap[kk] = tix
        dims = (N.CDP, vdim)
        axes = {N.CDP: ax}
        d = np.diff(cdp_vals)
        sorting = "cdp" if (n_used < 2 or np.all(d >= 0) or np.all(d <= 0)) else "unsorted"
        extra = {}
        if lines_ok:
            for name, vals in ((N.ILINE, il), (N.XLINE, xl)):
                arr = np.full(ax.size, -1, dtype=np.int64)
                arr[kk] = vals
                extra[name] = ((N.CDP,), arr, {"long_name": f"{name} number",
                                                  "segy_byte": int(il_b if name == N.ILINE
                                                                   else xl_b)})
        cell = kk

    gx = np.empty(tmap.size) if full else np.full(tmap.size, np.nan)
    gy = np.empty(tmap.size) if full else np.full(tmap.size, np.nan)
    gx[cell] = cx
    gy[cell] = cy
    if factor.size == 1:
        gx *= factor[0]
        gy *= factor[0]
    else:
        f = np.ones(tmap.size)
        f[cell] = factor
        gx *= f
        gy *= f
    gx, gy = gx.reshape(tmap.shape), gy.reshape(tmap.shape)

    out_dtype = _out_dtype(lay.fmt)
    if lay.fmt == 4:
        _check_format4(path, lay)
    elif lay.fmt in (1, 5, 6):
        _check_float_values(path, lay)
    n_missing = int((tmap < 0).sum())
    attrs = {
        N.SOURCE: os.path.abspath(os.fspath(path)),
        "text_header": text,
        "sample_rate": dt,
        "sample_rate_source": dt_src,
        "sample_units": vunits,
        "domain": dom,
        "geometry": kind,
        "sorting": sorting,
        "segy_format": lay.fmt,
        "segy_format_name": FORMAT_NAMES.get(lay.fmt, "unknown"),
        "segy_revision": lay.binary["revision"],
        "endian": lay.endian_name,
        "endian_source": lay.endian_source,
        "n_extended_text_headers": lay.n_ext,
        "n_additional_trace_headers": lay.n_add_headers,
        "measurement_system": length_units,
        "n_traces": int(lay.n_traces),
        "n_missing_traces": n_missing,
        "n_samples": int(lay.ns),
        "delay_recording_time": delay,
        "iline_byte": int(il_b),
        "xline_byte": int(xl_b),
        "line_bytes_source": how,
        "cdp_byte": int(cdp),
        "cdp_x_byte": int(cdp_x),
        "cdp_y_byte": int(cdp_y),
        "coord_scalar_byte": int(coord_scalar),
        "coord_scalar": int(sc[0]),
        "offset_byte": int(offset_byte),
    }
    if offset is not None:
        attrs["offset"] = int(offset)
        attrs["n_offsets"] = n_offsets
    if lay.binary["extended_text"]:
        attrs["extended_text_header"] = "\n".join(lay.binary["extended_text"])
    return _Survey(path=os.fspath(path), kind=kind, dims=dims, axes=axes, trace_map=tmap,
                   n_samples=lay.ns, vertical=vertical, vdim=vdim, cdp_x=gx, cdp_y=gy,
                   out_dtype=out_dtype, layout=lay, attrs=attrs, extra_coords=extra,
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


# --------------------------------------------------------------------------------------
# lazy array
# --------------------------------------------------------------------------------------
class SegyBackendArray(BackendArray):
    """Lazy N-D view of a SEG-Y file's traces on a regular grid.

    Shape ``trace_map.shape + (n_samples,)``; grid cells with trace index -1 read as
    NaN. Supports basic indexing (ints and slices); xarray handles the rest. Each read
    takes the traces asked for with ``pread`` (one read per run of consecutive traces),
    in the file's sample format, and converts them: only those traces are read, and
    the resident memory is the output's.

    Parameters
    ----------
    layout : SegyLayout
        Where the traces are and how their samples are stored.
    trace_map : ndarray of int64, shape (n_iline, n_xline) or (n_cdp,)
        Trace index of each grid cell, -1 where the survey has no trace.
    dtype : numpy dtype of the output (float32 or float64).
    """

    def __init__(self, layout: SegyLayout, trace_map, dtype):
        self.layout = layout
        self.trace_map = trace_map
        self.shape = tuple(trace_map.shape) + (int(layout.ns),)
        self.dtype = np.dtype(dtype)
        self.path = display(layout.path)

    def close(self) -> None:
        """Nothing stays open between reads (kept for ``DataArray.close``)."""

    def _check_unchanged(self) -> None:
        """Refuse to read a file that changed size (a mapped read past its end crashes)."""
        lay = self.layout
        try:
            now = os.stat(lay.path).st_size
        except OSError as exc:
            why = exc.strerror or exc
            raise HorizonIOError(f"{self.path}: cannot be read any more ({why}) — it was "
                                 "moved or deleted since it was opened") from exc
        if now != lay.size:
            raise HorizonIOError(f"{self.path}: the file changed since it was opened ({now} "
                                 f"bytes, {lay.size} before) — open it again")

    def read_traces(self, idx, skey: slice = slice(None), *, out: np.ndarray | None = None,
                    rows: np.ndarray | None = None) -> np.ndarray:
        """Samples ``skey`` of traces ``idx`` (file order), shape (len(idx), n_sel).

        With ``out`` (and ``rows``, one row of ``out`` per trace; default 0..len-1) the
        samples are decoded batch by batch straight into ``out``: reading a whole volume
        then needs the volume plus one batch, not two volumes.
        """
        idx = np.asarray(idx, dtype=np.int64)
        order = (np.arange(idx.size) if idx.size < 2 or bool(np.all(idx[1:] >= idx[:-1]))
                 else np.argsort(idx, kind="stable"))
        nsel = len(range(*skey.indices(self.shape[-1])))
        if out is None:
            out = np.empty((idx.size, nsel), dtype=self.dtype)
            rows = None
        dest = np.arange(idx.size) if rows is None else np.asarray(rows, dtype=np.int64)
        if idx.size == 0 or nsel == 0:
            return out
        self._check_unchanged()
        lay = self.layout
        batch = max(1, MAX_BLOCK_BYTES // max(1, nsel * self.dtype.itemsize))
        try:
            for b0 in range(0, idx.size, batch):
                sel = order[b0 : b0 + batch]
                raw = _read_traces(lay, idx[sel], skey)
                out[dest[sel]] = _decode(raw, lay.fmt, lay.endian, self.dtype)
        except (OSError, ValueError, IndexError) as exc:
            raise HorizonIOError(
                f"{self.path}: reading traces failed ({type(exc).__name__}: {exc}) — the "
                "file may have been modified, truncated or moved since it was opened; open "
                "it again") from exc
        return out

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
            self.read_traces(flat[pos], skey, out=out, rows=pos)  # no second volume
        out = out.reshape(sub.shape + (nsel,))
        return out[..., 0] if squeeze else out


# --------------------------------------------------------------------------------------
# public API
# --------------------------------------------------------------------------------------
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
    da = xr.DataArray(var, coords=coords, name=N.DATA_VAR, attrs=sv.attrs)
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
