"""SEG-Y breadth: open every file of segyio's own test data and compare with segyio.

Usage::

    python benchmarks/segyio_testdata.py PATH/TO/segyio/test-data [--out table.md]

The folder is ``test-data`` of the segyio repository (github.com/equinor/segyio), 87
SEG-Y files of every byte order, sample format and header oddity. For each ``.sgy``
file (sub-folders included) the script

1. reads it with segyio (``ignore_geometry=True``, big-endian, then little-endian),
   all traces as segyio returns them; with geometry too, to learn whether segyio
   sees several offsets (pre-stack);
2. opens it with ``horizon.io.open_segy`` (everything on auto) and loads it; a
   pre-stack file must be refused as pre-stack, and is then opened again at its first
   offset (``offset=...``);
3. compares horizon's samples with segyio's, trace by trace through horizon's
   (iline, xline) -> trace map, byte for byte as float32; every trace (of the offset)
   must be on the grid exactly once.

Where segyio itself misreads a file, the reference is made independently of both
readers, and the table says so: segyio 1.9 reads sample formats 7 and 15 (3-byte
integers) as IBM floats ("Unknown trace value format ... falling back to ibm float"),
so the reference decodes each 3-byte sample with ``int.from_bytes``; and it takes a
count of -1 extended textual headers (bytes 3505-3506, "ended by a stanza") as -1
headers, so the reference is segyio on a copy whose count word holds the number of
3200-byte blocks up to the ``((SEG: EndText))`` stanza.

Prints a markdown table (file, segyio reads?, pre-stack?, horizon opens?, same
samples?, horizon's error or warning) and the totals.
"""

from __future__ import annotations

import argparse
import re
import shutil
import struct
import sys
import tempfile
import warnings
from pathlib import Path

import numpy as np


def segyio_read(path: Path):
    """(endian, traces, ext count, n offsets, note) as segyio sees the file, or an error."""
    import segyio

    errors = []
    for endian in ("big", "little"):
        try:
            with warnings.catch_warnings(record=True) as w:
                warnings.simplefilter("always")
                with segyio.open(str(path), "r", ignore_geometry=True, endian=endian) as f:
                    traces = np.asarray(f.trace.raw[:])
                    if traces.ndim == 1:
                        traces = traces[None, :]
                    ext = int(f.ext_headers)
                    fmt = int(f.format)
            note = "; ".join(str(x.message) for x in w)
        except Exception as exc:  # noqa: BLE001 - any segyio failure is a "no"
            errors.append(f"{endian}: {type(exc).__name__}: {exc}")
            continue
        n_off = 1
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                with segyio.open(str(path), "r", endian=endian) as f:
                    n_off = len(f.offsets)
        except Exception:  # noqa: BLE001, S110 - no geometry: unstructured, one offset
            pass
        return {"endian": endian, "traces": traces, "ext": ext, "fmt": fmt,
                "n_offsets": n_off, "note": note, "offsets": None}
    return {"error": " | ".join(errors)}


def _endtext_blocks(raw: bytes) -> int:
    """Extended text blocks up to and including the ((SEG: EndText)) stanza."""
    k = 0
    pos = 3600
    while pos + 3200 <= len(raw):
        block = raw[pos : pos + 3200]
        k += 1
        pos += 3200
        for enc in ("latin-1", "cp037"):
            if "((SEG:ENDTEXT))" in re.sub(r"\s+", "", block.decode(enc)).upper():
                return k
    return -1


def reference(path: Path, seg: dict, tmp: Path):
    """Traces to compare with, and why they are not segyio's when they are not."""
    import segyio

    raw = path.read_bytes()
    if "Unknown trace value format" in seg["note"]:
        e = ">" if seg["endian"] == "big" else "<"
        fmt = struct.unpack(e + "h", raw[3224:3226])[0]
        if fmt in (7, 15):
            ns = seg["traces"].shape[1]
            start = 3600 + 3200 * max(0, seg["ext"])
            rec = 240 + 3 * ns
            n = (len(raw) - start) // rec
            out = np.empty((n, ns), dtype=np.float64)
            order = "big" if e == ">" else "little"
            for t in range(n):
                base = start + t * rec + 240
                for s in range(ns):
                    out[t, s] = int.from_bytes(raw[base + 3 * s : base + 3 * s + 3], order,
                                               signed=fmt == 7)
            return out, (f"segyio misreads format {fmt} (as IBM float); reference: "
                         "int.from_bytes per sample")
    if seg["ext"] == -1:
        k = _endtext_blocks(raw)
        e = ">" if seg["endian"] == "big" else "<"
        fixed = bytearray(raw)
        fixed[3504:3506] = struct.pack(e + "h", k)
        copy = tmp / path.name
        copy.write_bytes(bytes(fixed))
        with segyio.open(str(copy), "r", ignore_geometry=True, endian=seg["endian"]) as f:
            tr = np.asarray(f.trace.raw[:])
        return tr, (f"segyio reads ext count -1 as -1; reference: segyio with the count "
                    f"set to {k}")
    return seg["traces"], ""


def offsets_of(path: Path, endian: str) -> np.ndarray:
    import segyio

    with segyio.open(str(path), "r", ignore_geometry=True, endian=endian) as f:
        return np.asarray(f.attributes(segyio.TraceField.offset)[:])


def compare(da, ref: np.ndarray, traces: np.ndarray) -> str:
    """'yes' or what differs: horizon's grid vs reference traces ``traces``."""
    backend = da.variable._data.array
    tm = np.asarray(backend.trace_map).ravel()
    vals = np.asarray(da.values).reshape(tm.size, -1)
    on = tm >= 0
    got = np.sort(tm[on])
    if not np.array_equal(got, np.sort(traces)):
        return f"no: {got.size} traces on the grid, {traces.size} expected"
    a = vals[on].astype(np.float32)
    b = ref[tm[on]].astype(np.float32)
    if a.shape != b.shape:
        return f"no: shape {a.shape} vs {b.shape}"
    same = a.view(np.uint32) == b.view(np.uint32)
    if not same.all():
        return f"no: {int((~same).sum())} of {same.size} samples differ"
    return "yes"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("folder", help="segyio's test-data folder")
    ap.add_argument("--out", help="also write the table to this markdown file")
    args = ap.parse_args(argv)
    root = Path(args.folder)
    if not root.is_dir():
        print(f"{root}: no such folder — pass the test-data folder of a segyio checkout "
              "(git clone https://github.com/equinor/segyio; its test-data/)",
              file=sys.stderr)
        return 2
    files = sorted(p for p in root.rglob("*.sgy"))
    if not files:
        print(f"{root}: holds no .sgy files — is it segyio's test-data folder?",
              file=sys.stderr)
        return 2
    import horizon.io as hio

    rows = []
    tot = {"files": len(files), "segyio": 0, "post": 0, "post_ok": 0, "pre": 0,
           "pre_refused": 0, "pre_offset_ok": 0, "extra": 0}
    tmp = Path(tempfile.mkdtemp(prefix="segyio_td_"))
    try:
        for p in files:
            name = str(p.relative_to(root))
            seg = segyio_read(p)
            reads = "error" not in seg
            pre = reads and seg["n_offsets"] > 1
            opened, same, msg = "no", "-", ""
            with warnings.catch_warnings(record=True) as wrec:
                warnings.simplefilter("always")
                try:
                    da = hio.open_segy(p)
                    opened = "yes"
                except Exception as exc:  # noqa: BLE001 - recorded in the table
                    da = None
                    msg = f"{type(exc).__name__}: {str(exc).split(': ', 1)[-1]}"
                if pre and da is None and "pre-stack" in msg:
                    offs = offsets_of(p, seg["endian"])
                    o = int(np.unique(offs)[0])
                    try:
                        da = hio.open_segy(p, offset=o)
                        opened = f"refused as pre-stack; opens at offset={o}"
                    except Exception as exc:  # noqa: BLE001
                        msg += f"; offset={o}: {exc}"
            warn = "; ".join(str(w.message).split(": ", 1)[-1] for w in wrec)
            note = ""
            if reads and da is not None:
                ref, note = reference(p, seg, tmp)
                if pre:
                    traces = np.flatnonzero(offsets_of(p, seg["endian"]) == da.attrs["offset"])
                else:
                    traces = np.arange(ref.shape[0])
                same = compare(da, ref, traces)
            elif da is not None:
                same = "n/a (segyio cannot read it)"
            if da is not None:
                da.close()
            if reads:
                tot["segyio"] += 1
                if pre:
                    tot["pre"] += 1
                    tot["pre_refused"] += "pre-stack" in msg
                    tot["pre_offset_ok"] += same == "yes"
                else:
                    tot["post"] += 1
                    tot["post_ok"] += same == "yes"
            elif da is not None:
                tot["extra"] += 1
            text = "; ".join(t for t in (note, msg if da is None or pre else "",
                                         f"warning: {warn}" if warn else "") if t)
            rows.append((name, "yes" if reads else "no", "yes" if pre else "-", opened,
                         same, text.replace("|", "/")[:300]))
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    lines = [("| file | segyio reads? | pre-stack? | horizon opens? | same samples? | "
              "horizon's error / warning / note |"), "|---|---|---|---|---|---|"]
    lines += ["| " + " | ".join(r) + " |" for r in rows]
    lines += [
        "",
        f"{tot['files']} files; segyio (installed version) reads {tot['segyio']}.",
        (f"Post-stack files segyio reads: {tot['post']}; horizon opens {tot['post_ok']} "
         "of them with the same samples."),
        (f"Pre-stack files segyio reads: {tot['pre']}; horizon refuses "
         f"{tot['pre_refused']} as pre-stack and opens {tot['pre_offset_ok']} at one "
         "offset with the same samples."),
        f"Files segyio cannot read that horizon opens: {tot['extra']}.",
    ]
    table = "\n".join(lines)
    print(table)
    if args.out:
        Path(args.out).write_text(table + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
