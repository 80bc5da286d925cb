"""Peak memory of a one-seed surface on a SEG-Y larger than 2 GB: whole volume vs bricks.

A layered SEG-Y (IEEE float, big-endian, inline-sorted; a few dipping, gently folded
reflectors with a Ricker wavelet and noise) of ``--ilines x --xlines`` traces of
``--samples`` samples is written with ``np.memmap`` into a temporary directory (deleted
at the end). Each case then runs in a fresh Python process which opens the file with
``horizon.io.open_segy`` and traces the surface from one seed (default ``order="both"``)
and reports its peak resident set (``resource.getrusage(RUSAGE_SELF).ru_maxrss``,
which includes the imports and the header scan; also ``VmHWM``, the same for this
process image only). The file is written by another process: Linux carries the
parent's resident set at ``fork`` into the child's ``ru_maxrss``, so a parent that
had the file mapped would inflate every figure.

- ``before``: the old code path, the volume given to ``trace_surface`` in memory
  (``da.load()``, as ``horizon surface`` did and as main's ``trace_surface`` did with a
  lazy DataArray: the whole float32 volume in RAM);
- ``after``: the lazy DataArray itself: ``trace_surface`` reads bricks of sections
  (:mod:`horizon.bricks`).

Both traced surfaces are compared (they must be equal) and the peaks are printed as a
ratio. The kernels are compiled by a warm-up process first, so compilation does not
count. Linux only.

    python benchmarks/memory_surface_segy.py                # 1000 x 1000 x 550: 2.4 GB
    python benchmarks/memory_surface_segy.py --quick        # 200 x 200 x 250 (smoke test)
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np


def trace_dtype(ns: int) -> np.dtype:
    """The SEG-Y trace record: the header words used, then the samples (big-endian)."""
    return np.dtype({"names": ["tracl", "cdp", "scalco", "ns", "dt", "cdpx", "cdpy", "il",
                               "xl", "data"],
                     "formats": [">i4", ">i4", ">i2", ">u2", ">u2", ">i4", ">i4", ">i4",
                                 ">i4", (">f4", ns)],
                     "offsets": [0, 20, 70, 114, 116, 180, 184, 188, 192, 240],
                     "itemsize": 240 + 4 * ns})


def horizons(i: int, nx: int, n_ref: int, ns: int) -> np.ndarray:
    """(n_ref, nx) reflector times (samples) along inline ``i``: dipping, folded."""
    j = np.arange(nx, dtype=np.float64)
    base = np.linspace(0.2, 0.8, n_ref)[:, None] * ns
    fold = 6.0 * np.sin(2 * np.pi * i / 400.0)[None] * np.cos(2 * np.pi * j / 350.0)[None]
    return base + 0.02 * i + 0.015 * j[None] + fold


def write_segy(path: Path, ni: int, nx: int, ns: int, *, dt_us: int = 4000,
               n_ref: int = 5, seed: int = 0) -> None:
    rng = np.random.default_rng(seed)
    text = "".join(f"C{k + 1:2d} {'horizon benchmark: layered synthetic':<76}"
                   for k in range(40)).encode("ascii")
    binhdr = bytearray(400)
    binhdr[16:18] = np.array(dt_us, ">u2").tobytes()
    binhdr[20:22] = np.array(ns, ">u2").tobytes()
    binhdr[24:26] = np.array(5, ">i2").tobytes()  # IEEE float
    binhdr[300:302] = np.array(0x0100, ">u2").tobytes()  # rev 1
    binhdr[302:304] = np.array(1, ">i2").tobytes()  # fixed trace length
    with open(path, "wb") as fh:
        fh.write(text)
        fh.write(bytes(binhdr))
    dt = trace_dtype(ns)
    with open(path, "r+b") as fh:
        fh.truncate(3600 + ni * nx * dt.itemsize)
    mm = np.memmap(path, dtype=dt, mode="r+", offset=3600, shape=(ni * nx,))
    t = np.arange(ns, dtype=np.float64)
    amps = np.array([1.0, -0.8, 0.9, -1.1, 0.7, -0.9, 1.0][:n_ref])
    f = 0.06  # cycles per sample (period ~17 samples)
    for i in range(ni):
        z = horizons(i, nx, n_ref, ns)
        tr = np.zeros((nx, ns))
        for r in range(n_ref):
            u = (t[None] - z[r][:, None]) * np.pi * f
            tr += amps[r] * (1 - 2 * u * u) * np.exp(-u * u)
        tr += 0.05 * rng.standard_normal(tr.shape)
        rec = mm[i * nx:(i + 1) * nx]
        rec["tracl"] = np.arange(i * nx, (i + 1) * nx) + 1
        rec["cdp"] = rec["tracl"]
        rec["scalco"] = -100
        rec["ns"] = ns
        rec["dt"] = dt_us
        rec["il"] = 1000 + i
        rec["xl"] = 2000 + np.arange(nx)
        rec["cdpx"] = (500000.0 + 25.0 * np.arange(nx)) * 100
        rec["cdpy"] = (6000000.0 + 25.0 * i) * 100
        rec["data"] = tr.astype(np.float32)
    mm.flush()
    del mm


CHILD = r"""
import json, resource, sys, time
import numpy as np
from horizon.io import open_segy
from horizon.surface import trace_surface
path, mode, il, xl, twt, out, workers = sys.argv[1:8]
t0 = time.perf_counter()
da = open_segy(path)
if mode == "before":
    da = da.load()
s = trace_surface(da, {"iline": int(il), "xline": int(xl), "twt": float(twt)},
                  event="peak", workers=int(workers))
secs = time.perf_counter() - t0
np.save(out, s.sample_index)
peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
hwm = [int(x.split()[1]) / 1024 for x in open("/proc/self/status") if x.startswith("VmHWM")]
print(json.dumps({"peak_mb": peak, "hwm_mb": hwm[0], "seconds": secs, "coverage": s.coverage,
                  "points": int(np.isfinite(s.sample_index).sum())}))
"""


def write_in_child(path: Path, ni: int, nx: int, ns: int) -> None:
    code = ("import sys; sys.path.insert(0, sys.argv[1]); from memory_surface_segy import "
            "write_segy; from pathlib import Path; "
            "write_segy(Path(sys.argv[2]), *map(int, sys.argv[3:6]))")
    subprocess.run([sys.executable, "-c", code, str(Path(__file__).parent), str(path),
                    str(ni), str(nx), str(ns)], check=True)


def run_child(args, env) -> dict:
    r = subprocess.run([sys.executable, "-c", CHILD, *map(str, args)], env=env,
                       capture_output=True, text=True, check=False)
    if r.returncode != 0:
        raise SystemExit(f"child failed:\n{r.stderr[-3000:]}")
    return json.loads(r.stdout.strip().splitlines()[-1])


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--ilines", type=int, default=1000)
    ap.add_argument("--xlines", type=int, default=1000)
    ap.add_argument("--samples", type=int, default=550)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--dir", default=None, help="where to write the SEG-Y (default: a "
                    "temporary directory in /tmp)")
    ap.add_argument("--cases", default="before,after")
    ap.add_argument("--file", default=None, help="use this SEG-Y written by an earlier "
                    "run (--keep) instead of writing one")
    ap.add_argument("--keep", default=None, metavar="PATH", help="move the SEG-Y here "
                    "instead of deleting it")
    a = ap.parse_args(argv)
    if a.quick:
        a.ilines, a.xlines, a.samples = 200, 200, 250
    ni, nx, ns = a.ilines, a.xlines, a.samples
    size = 3600 + ni * nx * (240 + 4 * ns)
    tmp = Path(tempfile.mkdtemp(prefix="horizon-mem-", dir=a.dir))
    free = shutil.disk_usage(tmp).free
    if free < 1.5 * size:
        shutil.rmtree(tmp)
        raise SystemExit(f"{tmp}: {free / 2**30:.1f} GB free, need {1.5 * size / 2**30:.1f}")
    env = dict(os.environ)
    try:
        path = Path(a.file) if a.file else tmp / "layered.sgy"
        t0 = time.perf_counter()
        if not a.file:
            write_in_child(path, ni, nx, ns)
        size = path.stat().st_size
        if a.file:  # the geometry from the file: its headers say it
            from horizon.io import open_segy

            with open_segy(path) as da:
                ni, nx, ns = (int(v) for v in da.shape)
        print(f"{'using' if a.file else 'wrote'} {path}: {ni} x {nx} traces x {ns} samples, "
              f"{size / 2**30:.2f} GiB ({time.perf_counter() - t0:.0f} s)")
        i0, j0 = ni // 2, nx // 2
        z = horizons(i0, nx, 5, ns)[0, j0]  # the first reflector: a peak
        twt = 4.0 * z
        # warm-up: compile the kernels on a small file (not measured)
        small = tmp / "small.sgy"
        write_in_child(small, 30, 30, ns)
        run_child([small, "after", 1015, 2015, 4.0 * horizons(15, 30, 5, ns)[0, 15],
                   tmp / "w.npy", a.workers], env)
        run_child([small, "before", 1015, 2015, 4.0 * horizons(15, 30, 5, ns)[0, 15],
                   tmp / "w.npy", a.workers], env)
        res = {}
        for case in a.cases.split(","):
            res[case] = run_child([path, case, 1000 + i0, 2000 + j0, twt, tmp / f"{case}.npy",
                                   a.workers], env)
            print(f"{case:>6}: peak RSS {res[case]['peak_mb']:7.0f} MB (VmHWM "
                  f"{res[case]['hwm_mb']:.0f} MB), "
                  f"{res[case]['seconds']:6.1f} s, {res[case]['points']} points "
                  f"(coverage {res[case]['coverage']:.3f})")
        if "before" in res and "after" in res:
            za, zb = np.load(tmp / "before.npy"), np.load(tmp / "after.npy")
            same = bool(np.array_equal(za, zb, equal_nan=True))
            print(f"file {size / 2**30:.2f} GiB ({size / 1e9:.2f} GB); after/before peak RSS "
                  f"{res['after']['peak_mb'] / res['before']['peak_mb']:.2f}x, time "
                  f"{res['after']['seconds'] / res['before']['seconds']:.2f}x; "
                  f"surfaces identical: {same}")
        if a.keep and not a.file:
            shutil.move(path, a.keep)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


if __name__ == "__main__":
    main()
