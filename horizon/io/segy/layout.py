"""SEG-Y file layout: byte order, sample format, samples per trace, extended headers,
size, read from the 3600-byte file header and checked against the file size.
"""
from __future__ import annotations

import os
import re
import struct
import warnings
from dataclasses import dataclass, field

from horizon.errors import HorizonIOError, HorizonWarning, ParameterError

from .._util import check_readable, display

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


def _count_extended(path, fh, n_ext_word: int) -> int:
    """The number of extended textual headers: a count, or -1 and stanzas up to
    ((SEG: EndText)) (``fh`` is the open file)."""
    if n_ext_word >= 0:
        return n_ext_word
    if n_ext_word != -1:
        raise _fail(path, f"not a readable SEG-Y file: {n_ext_word} extended text "
                    "headers announced in bytes 3505-3506",
                    "expected 0 or more, or -1 (ended by a ((SEG: EndText)) stanza); "
                    "the binary header is corrupt")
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
            return n_ext


def _truncated(path, size: int, start: int, fmt: int, ns: int, add: int) -> HorizonIOError:
    """The error of a file whose size fits no trace shape the headers allow, naming the
    likely cause (a wrong format code, or a truncated file)."""
    nb = FORMAT_BYTES[fmt]
    body = size - start
    rec = TRACE_HEADER_BYTES * (1 + add) + ns * nb
    n_whole, rest = divmod(body, rec)
    if n_whole == 0:
        return _fail(path, f"holds no complete trace: {body} bytes after the headers, "
                     f"but one trace of {ns} samples ({FORMAT_NAMES[fmt]}) "
                     f"needs {rec}", "the file is truncated or its binary header "
                     "(samples per trace, bytes 3221-3222; format, bytes 3225-3226) is "
                     "wrong")
    fits = sorted({c for c, b in FORMAT_BYTES.items() if b != nb and body % (
        TRACE_HEADER_BYTES * (1 + add) + ns * b) == 0})
    if fits:
        cause = (f"the size fits {FORMAT_BYTES[fits[0]]}-byte samples (format "
                 f"{' or '.join(map(str, fits))}) but the binary header's sample format "
                 f"(bytes 3225-3226) says {fmt} ({FORMAT_NAMES[fmt]}): the format code "
                 "is probably wrong (rewrite it)")
    else:
        cause = ("the file is truncated (re-copy or re-export it), or its samples per "
                 "trace (bytes 3221-3222) or extended text header count (bytes "
                 "3505-3506) is wrong")
    return _fail(path, f"the file looks truncated: {n_whole + 1} traces of {rec} bytes "
                 f"expected from the headers ({TRACE_HEADER_BYTES * (1 + add)}"
                 f"-byte header + {ns} samples of {nb} bytes, after {start} "
                 f"bytes of file headers), file has {size} bytes; the last trace has "
                 f"only {rest} of its {rec} bytes", cause)


def _trace_shape(path, size: int, start: int, fmt: int, rev: tuple[int, int], bin_ns: int,
                 ext_ns: int, tr_ns: int, n_add: int) -> tuple[int, int, int, int]:
    """``(samples per trace, additional trace headers, bytes per sample, bytes of
    traces)``: the first reading of the headers that fits the file size."""
    # SEG-Y rev 2 puts a 32-bit sample count in 3269-3272 (used when the 16-bit one is 0,
    # or when the file says it is rev 2); old files may hold noise there, and some write
    # only the trace header's count: take the first reading that fits the file size.
    primary = ext_ns if ext_ns > 0 and (bin_ns == 0 or rev[0] >= 2) else bin_ns
    ns_cands = [v for v in dict.fromkeys([primary, bin_ns, ext_ns, tr_ns]) if v > 0]
    add_cands = list(dict.fromkeys([n_add if (rev[0] >= 2 and n_add > 0) else 0, 0]))
    nb = FORMAT_BYTES[fmt]
    body = size - start
    if body < 0:
        n_ext = (start - TEXT_HEADER_BYTES - BINARY_HEADER_BYTES) // TEXT_HEADER_BYTES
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
    chosen = next(((ns, add) for add in add_cands for ns in ns_cands
                   if body % (TRACE_HEADER_BYTES * (1 + add) + ns * nb) == 0), None)
    if chosen is None:
        raise _truncated(path, size, start, fmt, ns_cands[0], add_cands[0])
    ns, add = chosen
    if ns != primary and primary > 0:
        _warn(path, f"the binary header says {primary} samples per trace, which does not "
              f"fit the file size; using {ns} (from "
              f"{'the first trace header, bytes 115-116' if ns == tr_ns else 'the binary header'}),"
              " which does")
    return ns, add, nb, body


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
        n_ext = _count_extended(path, fh, n_ext_word)
        ext_texts = []
        for k in range(min(n_ext, 64)):
            fh.seek(TEXT_HEADER_BYTES + BINARY_HEADER_BYTES + TEXT_HEADER_BYTES * k)
            ext_texts.append(_decode_text(fh.read(TEXT_HEADER_BYTES)))
        start = TEXT_HEADER_BYTES + BINARY_HEADER_BYTES + TEXT_HEADER_BYTES * n_ext
        fh.seek(start + 114)
        tr = fh.read(4)
        tr_ns = struct.unpack(e + "H", tr[:2])[0] if len(tr) == 4 else 0

    ns, add, nb, body = _trace_shape(path, size, start, fmt, rev, bin_ns, ext_ns, tr_ns,
                                     n_add)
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
