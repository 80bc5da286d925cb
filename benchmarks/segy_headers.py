"""Header scan speed: ``open_segy`` against a raw two-word np.memmap read and segyio.

Usage::

    python benchmarks/segy_headers.py                 # 1,000,000 traces, 10 samples
    python benchmarks/segy_headers.py --traces 250000 --samples 25 --repeat 5

A post-stack SEG-Y of ``--traces`` traces (a square inline-sorted grid, inline and
crossline at bytes 189/193, CDP X/Y at 181/185 with scalar -100, 4-byte IEEE samples)
is written into a temporary directory with NumPy (one structured array written at once,
which is how a 1M-trace file is made in a second) and deleted afterwards. The page
cache is warmed by one untimed raw read, then ``--repeat`` rounds run every contender
once each (interleaved, so load from other processes hits them alike) and the best
time of each is kept:

- ``raw memmap``: ``np.memmap`` with a structured dtype holding only bytes 189 and
  193 (``>i4``, itemsize 240 + 4 ns, offset 3600), both words copied out. The floor.
- ``horizon scan``: the header pass alone (:func:`horizon.io.segy.scan_headers`,
  every word ``open_segy`` needs), when this version of horizon has it.
- ``horizon open_segy``: the whole ``open_segy`` (scan, geometry, coordinates).
- ``segyio attributes``: ``f.attributes(189)[:]`` and ``f.attributes(193)[:]``.

Figures are printed as times and as ratios to the raw read, run in the same process.
With ``--rss`` a fresh process also reports its peak RSS after ``open_segy`` and after
reading one crossline section (traces spread through the whole file), which shows that
neither the header pass nor the reads keep file pages resident.
"""

from __future__ import annotations

import argparse
import shutil
import sys
import tempfile
import time
from pathlib import Path

import numpy as np


def write_file(path: Path, n_traces: int, ns: int) -> tuple[int, int]:
    """Write the test SEG-Y; return its grid shape (n_iline, n_xline)."""
    nx = int(np.ceil(np.sqrt(n_traces)))
    ni = int(np.ceil(n_traces / nx))
    k = np.arange(n_traces)
    il, xl = 1000 + k // nx, 2000 + k % nx
    rec = np.dtype({"names": ["seq", "cdp", "scalar", "ns", "dt", "x", "y", "il", "xl",
                              "data"],
                    "formats": [">i4", ">i4", ">i2", ">u2", ">u2", ">i4", ">i4", ">i4",
                                ">i4", (">f4", (ns,))],
                    "offsets": [0, 20, 70, 114, 116, 180, 184, 188, 192, 240],
                    "itemsize": 240 + 4 * ns})
    tr = np.zeros(n_traces, dtype=rec)
    tr["seq"] = k + 1
    tr["cdp"] = k + 1
    tr["scalar"] = -100
    tr["ns"] = ns
    tr["dt"] = 4000
    tr["x"] = (600_000 + 25.0 * (il - 1000)) * 100
    tr["y"] = (6_000_000 + 12.5 * (xl - 2000)) * 100
    tr["il"], tr["xl"] = il, xl
    t = np.arange(ns, dtype=np.float32)
    tr["data"] = np.sin(0.3 * t[None, :] + 0.001 * k[:, None]).astype(np.float32)
    text = b"".join(f"C{i + 1:2d} HEADER BENCHMARK".ljust(80).encode("cp037")
                    for i in range(40))
    binh = bytearray(400)
    binh[16:18] = (4000).to_bytes(2, "big")
    binh[20:22] = ns.to_bytes(2, "big")
    binh[24:26] = (5).to_bytes(2, "big")
    binh[300:302] = bytes([1, 0])
    with open(path, "wb") as fh:
        fh.write(text)
        fh.write(bytes(binh))
        tr.tofile(fh)
    return ni, nx


def raw_two_words(path: Path, n_traces: int, ns: int):
    dt = np.dtype({"names": ["il", "xl"], "formats": [">i4", ">i4"],
                   "offsets": [188, 192], "itemsize": 240 + 4 * ns})
    mm = np.memmap(path, dtype=dt, mode="r", offset=3600, shape=(n_traces,))
    il, xl = np.array(mm["il"]), np.array(mm["xl"])
    del mm
    return il, xl


RSS_CHILD = """
import sys
import horizon.io as hio
def peak():  # VmHWM: the peak of this process image (ru_maxrss carries the forking
    # parent's peak across exec)
    for line in open("/proc/self/status"):
        if line.startswith("VmHWM"):
            return int(line.split()[1]) / 1024
import xarray  # noqa: F401  (imported before the baseline, as open_segy needs it)
import horizon.io.segy.reader  # noqa: F401
base = peak()
da = hio.open_segy(sys.argv[1])
a = peak()
sec = da.isel(xline=da.sizes["xline"] // 2).values
b = peak()
n = da.attrs["n_traces"]
print(f"peak RSS (fresh process): {base:.0f} MB after imports, {a:.0f} MB after open_segy "
      f"({(a - base) * 2**20 / n:.1f} bytes per trace above the imports; the result, trace "
      f"map and CDP X / Y, is 24), {b:.0f} MB after reading one crossline section "
      f"({sec.nbytes / 1e6:.1f} MB of samples, {da.sizes['iline']} traces spread through "
      "the file)")
"""


def rss_child(path: Path) -> str:
    """Peak RSS (VmHWM) of open_segy + one crossline in a fresh process."""
    import subprocess

    res = subprocess.run([sys.executable, "-c", RSS_CHILD, str(path)], capture_output=True,
                         text=True, check=False)
    return (res.stdout or res.stderr).strip()


def best(fn, repeat: int) -> float:
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return min(times)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--traces", type=int, default=1_000_000)
    ap.add_argument("--samples", type=int, default=10)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--rss", action="store_true",
                    help="also measure the peak RSS of opening the file and reading one "
                    "crossline, in a fresh process")
    args = ap.parse_args(argv)

    import horizon.io as hio
    import horizon.io.segy as hsegy

    tmp = Path(tempfile.mkdtemp(prefix="segy_headers_"))
    try:
        path = tmp / "headers.sgy"
        t0 = time.perf_counter()
        shape = write_file(path, args.traces, args.samples)
        size_mb = path.stat().st_size / 1e6
        print(f"file: {args.traces:,} traces x {args.samples} samples, grid {shape}, "
              f"{size_mb:.0f} MB, written in {time.perf_counter() - t0:.1f} s")
        raw_two_words(path, args.traces, args.samples)  # warm the page cache

        def open_once():
            da = hio.open_segy(path)
            assert da.shape[:2] == shape, da.shape
            da.close()

        contenders = [("raw memmap, 2 words",
                       lambda: raw_two_words(path, args.traces, args.samples))]
        if hasattr(hsegy, "scan_headers"):
            contenders.append(("horizon scan (header pass)",
                               lambda: hsegy.scan_headers(path)))
        contenders.append(("horizon open_segy (whole)", open_once))
        try:
            import segyio

            def seg():
                with segyio.open(str(path), "r", ignore_geometry=True) as f:
                    f.attributes(189)[:]
                    f.attributes(193)[:]

            contenders.append(("segyio attributes(189, 193)", seg))
        except ImportError:
            print("segyio not installed: its row is skipped")
        # rounds interleave the contenders, so load from other processes on a shared
        # machine hits them alike; the best of the rounds is kept
        times = {name: float("inf") for name, _ in contenders}
        for _ in range(args.repeat):
            for name, fn in contenders:
                times[name] = min(times[name], best(fn, 1))
        rows = list(times.items())
        t_raw = times["raw memmap, 2 words"]
        print()
        print("| contender | time (s) | x raw memmap |")
        print("|---|---:|---:|")
        for name, t in rows:
            print(f"| {name} | {t:.3f} | {t / t_raw:.1f} |")
        if args.rss:
            print()
            print(rss_child(path))
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
