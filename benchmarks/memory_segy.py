"""Peak memory of opening a >1 GB SEG-Y lazily, loading one inline and tracing on it.

Usage::

    python benchmarks/memory_segy.py                  # 1.12 GB file in a temp dir
    python benchmarks/memory_segy.py --size-gb 2      # bigger
    python benchmarks/memory_segy.py --keep /tmp/big.sgy   # keep (and reuse) the file

The file (inline-sorted, IEEE float, 700 crosslines x 1000 samples x as many inlines as
the size asks for, three Ricker reflectors) is written by a child process with
``segyio.create``, one inline block at a time, so the generator's memory does not count.
This process then measures its RSS after the imports (baseline), opens the file with
``horizon.io.open_segy``, selects and loads one inline, traces a curve on it with
``horizon.trace_curve`` (when that exists), and prints the peak RSS
(``resource.getrusage(RUSAGE_SELF).ru_maxrss``) against the baseline. Target: peak under
300 MB.
"""

from __future__ import annotations

import argparse
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

N_XLINE = 700
N_SAMPLES = 1000
DT_MS = 4.0
IL0, XL0 = 1000, 2000


def _bytes_per_inline() -> int:
    return N_XLINE * (240 + 4 * N_SAMPLES)


def _n_inlines(size_gb: float) -> int:
    return max(2, round(size_gb * 1e9 / _bytes_per_inline()))


def reflector_twt(il, xl):
    """Two-way times (ms) of the three reflectors at inline/crossline numbers."""
    import numpy as np

    u = (np.asarray(il, dtype=float) - IL0) / 400.0
    v = (np.asarray(xl, dtype=float) - XL0) / 700.0
    return [800.0 + 150.0 * u + 100.0 * v + 30.0 * np.sin(6.0 * v),
            1800.0 - 120.0 * u + 60.0 * v,
            2900.0 + 40.0 * np.sin(4.0 * u + 3.0 * v)]


def generate(path: str, size_gb: float) -> None:
    """Write the big SEG-Y (called in a child process)."""
    import numpy as np
    import segyio

    n_il = _n_inlines(size_gb)
    spec = segyio.spec()
    spec.format = 5
    spec.sorting = segyio.TraceSortingFormat.INLINE_SORTING
    spec.samples = DT_MS * np.arange(N_SAMPLES)
    spec.ilines = np.arange(IL0, IL0 + n_il)
    spec.xlines = np.arange(XL0, XL0 + N_XLINE)
    t = DT_MS * np.arange(N_SAMPLES, dtype=np.float32)
    xl = spec.xlines
    rng = np.random.default_rng(0)
    t0 = time.perf_counter()
    with segyio.create(path, spec) as f:
        f.bin.update({segyio.BinField.Interval: int(DT_MS * 1000)})
        tr = 0
        for k, il in enumerate(spec.ilines):
            block = np.zeros((N_XLINE, N_SAMPLES), dtype=np.float32)
            for amp, tt in zip((1.0, -0.8, 0.6), reflector_twt(il, xl)):
                a = (np.pi * 25.0 * (t[None, :] - tt[:, None].astype(np.float32)) / 1000) ** 2
                block += amp * (1 - 2 * a) * np.exp(-a)
            block += rng.normal(0, 0.05, block.shape).astype(np.float32)
            for j in range(N_XLINE):
                f.header[tr] = {
                    segyio.TraceField.INLINE_3D: int(il),
                    segyio.TraceField.CROSSLINE_3D: int(xl[j]),
                    segyio.TraceField.CDP_X: int((500000 + 25.0 * k) * 100),
                    segyio.TraceField.CDP_Y: int((6000000 + 12.5 * j) * 100),
                    segyio.TraceField.SourceGroupScalar: -100,
                    segyio.TraceField.TRACE_SAMPLE_INTERVAL: int(DT_MS * 1000),
                    segyio.TraceField.TRACE_SAMPLE_COUNT: N_SAMPLES,
                }
                tr += 1
            f.iline[int(il)] = block
    print(f"generated {path}: {n_il} x {N_XLINE} x {N_SAMPLES} "
          f"({os.path.getsize(path) / 1e9:.2f} GB) in {time.perf_counter() - t0:.1f} s",
          flush=True)


def rss_mb() -> float:
    """Current RSS (MB) from /proc, where available."""
    try:
        with open("/proc/self/status") as fh:
            for line in fh:
                if line.startswith("VmRSS:"):
                    return int(line.split()[1]) / 1024
    except OSError:
        pass
    return float("nan")


def peak_mb() -> float:
    r = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    return r / 1024 if sys.platform != "darwin" else r / 2**20


def measure(path: str) -> dict:
    import numpy as np
    import segyio  # noqa: F401 - count the imports in the baseline
    import xarray

    import horizon
    import horizon.io as hio

    tracer = getattr(horizon, "trace_curve", None)
    if tracer is not None:  # import the tracer's modules before the baseline too
        try:
            import horizon.trace
        except ImportError:
            pass
    base = peak_mb()
    print(f"baseline after imports: peak RSS {base:.1f} MB (current {rss_mb():.1f} MB)")
    warm = None
    if tracer is not None:  # compile (or load from cache) the tracer on a tiny section
        t = DT_MS * np.arange(64)
        tiny = np.exp(-(((t[None, :] - 120.0 - 0.5 * np.arange(48)[:, None]) / 8.0) ** 2))
        tiny = xarray.DataArray(tiny, dims=("xline", "twt"),
                                coords={"xline": np.arange(48), "twt": t})
        t0 = time.perf_counter()
        try:
            tracer(tiny, {"xline": 24, "twt": 132.0})
        except Exception as exc:  # noqa: BLE001
            print(f"tracer warm-up failed: {type(exc).__name__}: {exc}")
        warm = peak_mb()
        print(f"after tracer warm-up (numba compile/cache load, "
              f"{time.perf_counter() - t0:.1f} s): peak RSS {warm:.1f} MB")

    t0 = time.perf_counter()
    da = hio.open_segy(path)
    t_open = time.perf_counter() - t0
    print(f"open_segy: {dict(da.sizes)} in {t_open:.2f} s; peak RSS {peak_mb():.1f} MB")

    il = int(da.iline[da.sizes["iline"] // 2])
    t0 = time.perf_counter()
    section = da.sel(iline=il).load()
    t_sel = time.perf_counter() - t0
    print(f"sel(iline={il}).load(): {section.shape} {section.dtype} "
          f"({section.nbytes / 1e6:.1f} MB) in {t_sel:.2f} s; peak RSS {peak_mb():.1f} MB")

    result = {"baseline_mb": base, "open_s": t_open, "select_s": t_sel}
    if tracer is not None:
        xl = int(section.xline[section.sizes["xline"] // 2])
        t_seed = float(reflector_twt(il, xl)[1])
        twt = section.twt.values
        seed_twt = float(twt[np.argmin(np.abs(twt - t_seed))])
        t0 = time.perf_counter()
        try:
            curve = tracer(section, {"xline": xl, "twt": seed_twt})
            n = len(curve.to_dataset().get("point", [])) if hasattr(
                curve, "to_dataset") else "?"
            print(f"trace_curve from xline {xl}, twt {seed_twt} ms: {n} points in "
                  f"{time.perf_counter() - t0:.2f} s; peak RSS {peak_mb():.1f} MB")
        except Exception as exc:  # noqa: BLE001 - report, do not hide the memory numbers
            print(f"trace_curve failed: {type(exc).__name__}: {exc}")
    else:
        print("horizon.trace_curve not available: skipped tracing")
    da.close()
    peak = peak_mb()
    size = os.path.getsize(path) / 1e6
    result.update(peak_mb=peak, file_mb=size)
    if warm is not None:
        print(f"peak - (baseline + tracer warm-up) = {peak - warm:.1f} MB")
    print(f"\nfile {size:.0f} MB | baseline {base:.1f} MB | peak {peak:.1f} MB | "
          f"peak - baseline {peak - base:.1f} MB | peak / baseline {peak / base:.2f} | "
          f"peak / file {peak / size:.3f} | target peak < 300 MB: "
          f"{'OK' if peak < 300 else 'MISSED'}")
    return result


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--size-gb", type=float, default=1.12, help="file size (default 1.12)")
    ap.add_argument("--keep", metavar="PATH", help="write the file here and keep it "
                    "(reused if it exists)")
    ap.add_argument("--generate-only", metavar="PATH", help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.generate_only:
        generate(args.generate_only, args.size_gb)
        return 0
    tmpdir = None
    if args.keep:
        path = args.keep
    else:
        tmpdir = tempfile.TemporaryDirectory(prefix="horizon_mem_")
        path = str(Path(tmpdir.name) / "big.sgy")
    try:
        if not os.path.exists(path):
            subprocess.run([sys.executable, __file__, "--size-gb", str(args.size_gb),
                            "--generate-only", path], check=True)
        measure(path)
    finally:
        if tmpdir is not None:
            tmpdir.cleanup()
    return 0


if __name__ == "__main__":
    sys.exit(main())
