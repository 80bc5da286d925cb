"""Surface speed on a large volume: points per second, against baselines in the same process.

Builds a layered synthetic volume (``horizon.synthetic.seismic_volume``, float32, in
memory; default 1200 x 1200 traces x 120 samples, 0.7 GB), traces one seed on a
reflector with ``horizon.trace_surface`` (the whole volume in memory, the input's
dtype kept) and with the project's flood-fill baseline
(``benchmarks.baselines.autotrack.autotrack_volume``: best-first NCC flood fill, one
Numba kernel), and prints points per second, the ratio between them, the accuracy
against the known surface (median / 95th-percentile absolute error in samples over the
traced points, and the coverage), and where ``trace_surface``'s time goes (its
``info`` timings: preparation, the two orders, fill + checks, the rest).

Each tracer runs once on a small volume first, so numba compilation is not timed.

Usage::

    python benchmarks/speed_surface.py                      # 1200 x 1200 x 120
    python benchmarks/speed_surface.py --size 400 --cases horizon
    python benchmarks/speed_surface.py --workers 1,2        # threads for the sections
    python benchmarks/speed_surface.py --cache /tmp/vols    # keep the volume between runs
"""

from __future__ import annotations

import argparse
import os
import resource
import sys
import time
import warnings

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

import horizon
from horizon.synthetic import seismic_volume


class _Vol:
    """The parts of a SyntheticVolume the benchmark uses (loaded from ``--cache``)."""

    def __init__(self, data, horizons, polarity):
        self.data, self.horizons, self.polarity = data, horizons, polarity


def _volume(size: int, samples: int, noise: float, seed: int, cache: str | None = None):
    path = None
    if cache:
        os.makedirs(cache, exist_ok=True)
        path = os.path.join(cache, f"vol_{size}_{samples}_{noise}_{seed}.npz")
        if os.path.exists(path):
            with np.load(path) as f:
                return _Vol(f["data"], f["horizons"], f["polarity"])
    v = seismic_volume(size, size, samples, shape="folded", n_reflectors=3,
                       amplitude_fold=10.0, noise=noise, seed=seed)
    if path:
        np.savez(path + ".tmp.npz", data=v.data, horizons=v.horizons, polarity=v.polarity)
        os.replace(path + ".tmp.npz", path)
    return v


def _seed(v, r: int):
    c = v.data.shape[0] // 2
    ev = "peak" if v.polarity[r] > 0 else "trough"
    return (c, c, float(v.horizons[r, c, c])), ev


def _errors(z, truth):
    ok = np.isfinite(z)
    err = np.abs(z[ok] - truth[ok])
    if err.size == 0:
        return float("nan"), float("nan"), 0.0
    return float(np.median(err)), float(np.percentile(err, 95)), float(ok.mean())


def run_horizon(v, r, workers):
    seed, ev = _seed(v, r)
    t0 = time.perf_counter()
    cpu0 = time.process_time()
    s = horizon.trace_surface(v.data, seed, event=ev, workers=workers)
    cpu = time.process_time() - cpu0
    wall = time.perf_counter() - t0
    return s, wall, cpu


def run_baseline(v, r):
    from benchmarks.baselines.autotrack import autotrack_volume

    seed, ev = _seed(v, r)
    t0 = time.perf_counter()
    cpu0 = time.process_time()
    z, _c = autotrack_volume(v.data, seed, event=ev)
    return z, time.perf_counter() - t0, time.process_time() - cpu0


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--size", type=int, default=1200, help="traces per side (default 1200)")
    ap.add_argument("--samples", type=int, default=120)
    ap.add_argument("--noise", type=float, default=0.1)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--reflector", type=int, default=1)
    ap.add_argument("--cases", default="baseline,horizon")
    ap.add_argument("--cache", help="directory keeping the generated volume between runs")
    ap.add_argument("--workers", default=str(os.cpu_count() or 1),
                    help="comma-separated thread counts for trace_surface")
    a = ap.parse_args(argv)
    cases = a.cases.split(",")
    warnings.simplefilter("ignore")
    # compile / load the cache outside the timing; large enough (> 2^22 samples) for
    # the parallel twins of the whole-volume passes and the large-patch checks, which
    # a tiny volume never reaches
    small = _volume(200, a.samples, a.noise, 1)
    if "horizon" in cases:
        run_horizon(small, a.reflector, 1)
    if "baseline" in cases:
        run_baseline(small, a.reflector)
    t0 = time.perf_counter()
    v = _volume(a.size, a.samples, a.noise, a.seed, a.cache)
    t_gen = time.perf_counter() - t0
    truth = v.horizons[a.reflector]
    n = v.data.shape[0] * v.data.shape[1]
    print(f"volume {v.data.shape} {v.data.dtype} ({v.data.nbytes / 1e9:.2f} GB, built in "
          f"{t_gen:.1f} s), seed on reflector {a.reflector}, noise {a.noise}; "
          f"load average {os.getloadavg()[0]:.2f}")
    print()
    print("| tracer | workers | wall s | CPU s | points | points/s | vs baseline | "
          "median err | p95 err | coverage |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    base_rate = None
    if "baseline" in cases:
        z, wall, cpu = run_baseline(v, a.reflector)
        pts = int(np.isfinite(z).sum())
        base_rate = pts / wall
        med, p95, cov = _errors(z, truth)
        print(f"| flood fill (autotrack_volume) | 1 | {wall:.2f} | {cpu:.2f} | {pts:,} | "
              f"{base_rate:,.0f} | 1.00x | {med:.3f} | {p95:.3f} | {cov:.3f} |")
    rows = []
    if "horizon" in cases:
        for w in (int(x) for x in a.workers.split(",")):
            s, wall, cpu = run_horizon(v, a.reflector, w)
            pts = int(np.isfinite(s.sample_index).sum())
            rate = pts / wall
            med, p95, cov = _errors(s.sample_index, truth)
            ratio = f"{rate / base_rate:.2f}x" if base_rate else "-"
            print(f"| trace_surface | {w} | {wall:.2f} | {cpu:.2f} | {pts:,} | {rate:,.0f} | "
                  f"{ratio} | {med:.3f} | {p95:.3f} | {cov:.3f} |")
            rows.append((w, s.info, wall))
            del s
    for w, info, wall in rows:
        rest = wall - info["seconds_prepare"] - info["seconds_trace"] - info["seconds_fill"]
        print(f"\ntrace_surface workers={w}: prepare {info['seconds_prepare']:.2f} s, "
              f"two orders {info['seconds_trace']:.2f} s, fill+checks "
              f"{info['seconds_fill']:.2f} s, amplitude/result {rest:.2f} s "
              f"({n:,} traces; {info['filled_points']:,} filled)")
    rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    print(f"\npeak RSS {rss:.0f} MB; load average {os.getloadavg()[0]:.2f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
