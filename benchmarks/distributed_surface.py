"""One large surface traced in tiles on 1 and 2 Dask workers (horizon.tiles).

    python benchmarks/distributed_surface.py                  # 1000 x 1000 traces
    python benchmarks/distributed_surface.py --quick          # 300 x 300 traces
    python benchmarks/distributed_surface.py --store /tmp/hz1000 --repeats 3

A synthetic folded volume (``horizon.synthetic.seismic_volume``, float32) is written to
a Zarr store in chunks of 64 x 64 traces x all samples (``--store``: kept there and
reused by the next run). Cases, each on the same store, from one seed:

- ``serial``: ``trace_surface`` in this process on the lazy store, 1 thread (the
  baseline);
- ``threads``: the same with 2 threads (what one process on this machine does);
- ``serial-small``: ``serial`` with numpy asking for no transparent huge pages (as the
  tiled path's client and workers do, :func:`horizon.tiles._small_pages`): the
  baseline with the same memory setting;
- ``dask-1``, ``dask-2``: ``trace_surface_tiled`` on a LocalCluster of 1 / 2
  single-threaded worker processes, each reading its tiles from the store;
  ``dask-2-nocache``: the same, the workers keeping no tile between stages.

The cases run alternately (``--repeats`` rounds of all of them, so a change of the
machine's load hits every case alike) and the ratios are of the medians. Each Dask case
starts its cluster and warms it up (kernels loaded from the numba cache, a small ROI)
before the timing. Printed per run: wall time and the CPU seconds of every process —
this one (the client, split into its main thread and the scheduler / comms threads, as
a LocalCluster's scheduler runs in the client process) and each worker process — with
the workers' CPU by part (read, prepare, trace, stats, amplitude;
:func:`horizon.tiles.worker_cpu`), the tasks and the MB read from the store, and the
load average. The surfaces of every run are checked equal to the first one's.

How to read a Dask case: ``critical path (CPU)`` is the client's CPU working alone
(merge, global step, calibration: nothing runs on the workers meanwhile) plus the
busiest worker's CPU in tile tasks; on a quiet machine the wall time is about that plus
the scheduling latencies, so it is the figure to compare when other jobs share the
cores (wall times then mostly measure the load). ``MB read`` counts blocks decoded
from the store, ``fresh memory`` the part decoded into newly allocated memory (on a
small VM faulting fresh pages in costs 5-10 ms per MB, several times the decoding:
its system CPU is printed).
"""

from __future__ import annotations

import argparse
import logging
import os
import shutil
import statistics
import tempfile
import threading
import time
from pathlib import Path

import numpy as np


def _proc_cpu(pid: int | None = None) -> float:
    import psutil

    t = psutil.Process(pid).cpu_times()
    return t.user + t.system


def _main_thread_cpu() -> float:
    import psutil

    me = threading.main_thread().native_id
    for t in psutil.Process().threads():
        if t.id == me:
            return t.user_time + t.system_time
    return 0.0


def _thread_cpu() -> dict[str, float]:
    """CPU seconds of this process's threads by name (the scheduler's event loop, the
    client's, comms, zarr's I/O pool...), numbered names merged."""
    import re

    import psutil

    names = {t.native_id: re.sub(r"[-_]?\d+$", "", t.name) for t in threading.enumerate()}
    out: dict[str, float] = {}
    for t in psutil.Process().threads():
        name = names.get(t.id, "(native)")
        out[name] = out.get(name, 0.0) + t.user_time + t.system_time
    return out


def _children_cpu() -> dict[int, float]:
    """CPU seconds of every process started by this one (workers, helpers)."""
    import psutil

    out = {}
    for c in psutil.Process().children(recursive=True):
        try:
            t = c.cpu_times()
            out[c.pid] = t.user + t.system
        except psutil.Error:
            pass
    return out


def build_store(store: Path, size) -> dict:
    from horizon import synthetic

    ni, nx, ns = size
    meta = store.with_suffix(".seed.npy")
    if store.exists() and meta.exists():
        s = np.load(meta)
        return {"seed": {"iline": float(s[0]), "xline": float(s[1]), "twt": float(s[2])},
                "event": "peak" if s[3] > 0 else "trough", "built": 0.0}
    t0 = time.perf_counter()
    vol = synthetic.seismic_volume(ni, nx, ns, n_reflectors=3, noise=0.1, seed=4,
                                   amplitude_fold=6.0)
    da = vol.to_dataarray()
    shutil.rmtree(store, ignore_errors=True)
    da.chunk({"iline": 64, "xline": 64, "twt": -1}).to_dataset(name="data").to_zarr(
        store, consolidated=False)
    r = 1
    i0, j0 = ni // 2, nx // 2
    seed = np.array([float(da.iline[i0]), float(da.xline[j0]),
                     float(vol.horizons[r, i0, j0] * vol.dt_ms), float(vol.polarity[r])])
    np.save(meta, seed)
    return {"seed": {"iline": seed[0], "xline": seed[1], "twt": seed[2]},
            "event": "peak" if seed[3] > 0 else "trough",
            "built": time.perf_counter() - t0}


NOT_CPU = ("tasks", "read_mb", "fresh_mb", "read_sys", "copied_mb")


def run_dask(n: int, store: Path, seed, ev, kw) -> tuple:
    import distributed

    from horizon.distributed import local_cluster
    from horizon.tiles import trace_surface_tiled, worker_cpu

    # the warm-up's ROI spans 2-3 tiles of each kind, so that every worker (not only
    # the one holding the seed's tiles) loads every kernel before the timing
    small = {"iline": (seed["iline"] - 60, seed["iline"] + 60),
             "xline": (seed["xline"] - 60, seed["xline"] + 60)}
    with local_cluster(n, silence_logs=logging.ERROR) as cluster, \
            distributed.Client(cluster, set_as_default=False) as c:
        # warm-up (kernels loaded in every worker), not timed
        trace_surface_tiled(str(store), seed, event=ev, client=c, roi=small, **kw)
        warm = c.run(worker_cpu, True)
        assert all(d.get("tasks", 0) > 0 for d in warm.values()), warm
        pids = c.run(os.getpid)
        th0 = _thread_cpu()
        k0, m0, p0, t = _children_cpu(), _main_thread_cpu(), _proc_cpu(), time.perf_counter()
        s = trace_surface_tiled(str(store), seed, event=ev, client=c, **kw)
        wall = time.perf_counter() - t
        k1, m1, p1 = _children_cpu(), _main_thread_cpu(), _proc_cpu()
        th1 = _thread_cpu()
        parts = c.run(worker_cpu)
        busy = {a: sum(v for k, v in d.items() if k not in NOT_CPU) for a, d in parts.items()}
    wk = {addr: k1.get(pid, 0.0) - k0.get(pid, 0.0) for addr, pid in pids.items()}
    other = sum(k1[p] - k0.get(p, 0.0) for p in k1 if p not in pids.values())
    rec = {"wall": wall, "client_main": m1 - m0, "client_other": (p1 - p0) - (m1 - m0),
           "workers": wk, "other_procs": other, "parts": parts, "busy": busy,
           "own": s.info["tiles_time"],
           "threads": {k: v - th0.get(k, 0.0) for k, v in th1.items()}}
    rec["cpu"] = (p1 - p0) + sum(wk.values()) + other
    return s, rec


def run_serial(threads: int, store: Path, seed, ev) -> tuple:
    import xarray as xr

    from horizon.surface import trace_surface

    def lazy():
        return xr.open_zarr(store, consolidated=False)["data"]

    trace_surface(lazy(), seed, event=ev, workers=threads,
                  roi={"iline": (seed["iline"] - 8, seed["iline"] + 8),
                       "xline": (seed["xline"] - 8, seed["xline"] + 8)})
    m0, p0, t = _main_thread_cpu(), _proc_cpu(), time.perf_counter()
    s = trace_surface(lazy(), seed, event=ev, workers=threads)
    wall = time.perf_counter() - t
    m1, p1 = _main_thread_cpu(), _proc_cpu()
    return s, {"wall": wall, "cpu": p1 - p0, "client_main": m1 - m0,
               "client_other": (p1 - p0) - (m1 - m0)}


def describe(case: str, rec: dict, s) -> str:
    inf = s.info
    line = (f"{case:>8}: {rec['wall']:6.1f} s wall, {rec['cpu']:6.1f} s CPU = this process "
            f"{rec['client_main']:.1f} main thread + {rec['client_other']:.1f} other threads")
    if "workers" in rec:
        line += ("".join(f" + worker {w:.1f}" for w in rec["workers"].values())
                 + f" + other processes {rec['other_procs']:.1f}")
        parts: dict[str, float] = {}
        for d in rec["parts"].values():
            for k, v in d.items():
                parts[k] = parts.get(k, 0.0) + v
        work = sum(v for k, v in parts.items() if k not in NOT_CPU)
        own = rec["own"]
        rounds = inf.get("tiles_rounds", [])
        line += (f"\n{'':>10}{len(rounds)} rounds of section tiles (kind, tiles, sections, "
                 "wall s): " + ", ".join(f"({a}, {n}, {m}, {w:.2f})" for a, n, m, w in rounds))
        line += (f"\n{'':>10}workers by part: "
                 + ", ".join(f"{k} {v:.1f}" for k, v in sorted(parts.items())
                             if k not in NOT_CPU)
                 + f", outside tile tasks {sum(rec['workers'].values()) - work:.1f}; "
                 f"{int(parts.get('tasks', 0))} tasks, "
                 + (f"{parts['copied_mb']:.0f} MB copied from kept tiles, "
                    if "copied_mb" in parts else "")
                 + f"{parts.get('read_mb', 0.0):.0f} MB "
                 + (f"read, {parts['fresh_mb']:.0f} MB of it into fresh memory (system "
                    f"CPU of the reads {parts.get('read_sys', 0.0):.1f} s)"
                    if "fresh_mb" in parts else "read")
                 + f"\n{'':>10}critical path (CPU): client alone {own['own_cpu']:.1f} s + "
                 f"busiest worker's tile tasks {max(rec['busy'].values()):.1f} s = "
                 f"{own['own_cpu'] + max(rec['busy'].values()):.1f} s (workers' tile tasks: "
                 + ", ".join(f"{v:.1f}" for v in rec["busy"].values()) + " s)"
                 f"\n{'':>10}client: {own['own_wall']:.1f} s of {own['wall']:.1f} s "
                 f"wall working alone ({own['own_cpu']:.1f} s CPU), "
                 f"{own['stages_wall']:.1f} s waiting on the workers"
                 f"\n{'':>10}client threads: " + ", ".join(
                     f"{k} {v:.1f}" for k, v in sorted(rec["threads"].items(),
                                                       key=lambda kv: -kv[1]) if v >= 0.05))
    else:
        line += (f"\n{'':>10}stages (wall): statistics {inf['seconds_prepare']:.1f} s, "
                 f"both orders {inf['seconds_trace']:.1f} s, merge / fill / checks "
                 f"{inf['seconds_fill']:.1f} s, rest "
                 f"{inf['seconds'] - inf['seconds_prepare'] - inf['seconds_trace'] - inf['seconds_fill']:.1f} s")
    return line


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--size", type=int, nargs=3, default=(1000, 1000, 120),
                    metavar=("NI", "NX", "NS"))
    ap.add_argument("--cases", default="serial,dask-1,dask-2")
    ap.add_argument("--repeats", type=int, default=2)
    ap.add_argument("--store", type=Path, default=None,
                    help="keep the Zarr store here and reuse it (default: a temporary one)")
    ap.add_argument("--quick", action="store_true", help="300 x 300 x 120")
    a = ap.parse_args(argv)
    if a.quick:
        a.size = (300, 300, 120)
    ni, nx, ns = a.size
    tmp = None
    if a.store is None:
        tmp = Path(tempfile.mkdtemp(prefix="horizon-dist-"))
        store = tmp / "vol.zarr"
    else:
        store = a.store.with_suffix(".zarr")
    try:
        b = build_store(store, a.size)
        seed, ev = b["seed"], b["event"]
        print(f"volume {ni} x {nx} x {ns} float32 ({ni * nx * ns * 4 / 2**20:.0f} MB) in "
              f"{store}, 64x64 chunks ({b['built']:.0f} s to build); cores: {os.cpu_count()}")
        cases = a.cases.split(",")
        res: dict[str, list] = {c: [] for c in cases}
        ref = None
        for rnd in range(a.repeats):
            for case in cases:
                la = os.getloadavg()[0]
                if case.startswith("dask-"):
                    # "dask-2-nocache": the workers keep no tile (every stage decodes
                    # its tiles again, into reused buffers)
                    kw = {"cache_bytes": 0} if case.endswith("-nocache") else {}
                    s, rec = run_dask(int(case.split("-")[1]), store, seed, ev, kw)
                elif case == "serial-small":
                    from horizon.tiles import _small_pages

                    with _small_pages():
                        s, rec = run_serial(1, store, seed, ev)
                else:
                    s, rec = run_serial(1 if case == "serial" else 2, store, seed, ev)
                if ref is None:
                    ref = s
                same = bool(np.array_equal(ref.sample_index, s.sample_index, equal_nan=True)
                            and np.array_equal(ref.flags, s.flags)
                            and np.array_equal(ref.similarity, s.similarity, equal_nan=True))
                res[case].append(rec)
                n_pts = int(np.isfinite(s.sample_index).sum())
                print(f"[round {rnd + 1}, load {la:.2f} -> {os.getloadavg()[0]:.2f}] "
                      + describe(case, rec, s)
                      + f"\n{'':>10}{n_pts} points, tiles {s.info.get('tiles', '-')}, "
                      f"same surface as the first run: {same}", flush=True)
        med = {c: (statistics.median(r["wall"] for r in v),
                   statistics.median(r["cpu"] for r in v)) for c, v in res.items()}
        print("medians over", a.repeats, "rounds:")
        for c, (w, cpu) in med.items():
            print(f"  {c:>8}: {w:6.1f} s wall, {cpu:6.1f} s CPU")
        base = med.get("serial")
        for c, (w, cpu) in med.items():
            if base and c != "serial":
                print(f"  {c} vs serial: {base[0] / w:.2f}x wall, CPU {cpu / base[1]:.2f}x")
        small = med.get("serial-small")
        for c, (w, cpu) in med.items():
            if small and c.startswith("dask-"):
                print(f"  {c} vs serial-small: {small[0] / w:.2f}x wall, "
                      f"CPU {cpu / small[1]:.2f}x")
        if "dask-1" in med and "dask-2" in med:
            print(f"  dask-2 vs dask-1: {med['dask-1'][0] / med['dask-2'][0]:.2f}x wall")
    finally:
        if tmp is not None:
            shutil.rmtree(tmp, ignore_errors=True)


if __name__ == "__main__":
    main()
