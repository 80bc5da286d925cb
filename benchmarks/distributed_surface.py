"""One large surface traced in tiles on 1 and 2 Dask workers (horizon.tiles).

    python benchmarks/distributed_surface.py                  # 1000 x 1000 traces
    python benchmarks/distributed_surface.py --size 300 300 120 --quick

A synthetic folded volume (``horizon.synthetic.seismic_volume``, float32) is written to
a temporary Zarr store in chunks of 64 x 64 traces x all samples. Cases, each on the
same store, from one seed:

- ``serial``: ``trace_surface`` in this process on the lazy store, 1 thread (the
  baseline);
- ``threads``: the same with 2 threads (what one process on this machine does);
- ``dask-1``, ``dask-2``: ``trace_surface_tiled`` on a LocalCluster of 1 / 2
  single-threaded worker processes, each reading its tiles from the store.

The clusters are started and warmed up (kernels loaded from the numba cache) before the
timing. Wall time and CPU time (this process, plus the workers' ``getrusage`` deltas)
are printed, with the load average before and after: the machine may be shared, and the
wall-clock ratios only mean something when the load is low. For the Dask cases the CPU is
split: the client process into its main thread (its own work, the critical path the
workers cannot shorten, and submitting / collecting tiles) and the scheduler and comms,
the workers by part (read, prepare, trace, stats, amplitude; :func:`horizon.tiles.
worker_cpu`) with the MB read from the store. The surfaces of every case are checked
equal to the first one. About 2-3 minutes on a quiet 2-core machine.
"""

from __future__ import annotations

import argparse
import logging
import os
import resource
import shutil
import tempfile
import time
from pathlib import Path

import numpy as np


def _cpu() -> float:
    r = resource.getrusage(resource.RUSAGE_SELF)
    return r.ru_utime + r.ru_stime


def _worker_cpu(client) -> float:
    return float(sum(client.run(_cpu).values()))


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--size", type=int, nargs=3, default=(1000, 1000, 120),
                    metavar=("NI", "NX", "NS"))
    ap.add_argument("--cases", default="serial,threads,dask-1,dask-2")
    ap.add_argument("--quick", action="store_true", help="300 x 300 x 120")
    a = ap.parse_args(argv)
    if a.quick:
        a.size = (300, 300, 120)
    import distributed
    import xarray as xr

    from horizon import synthetic
    from horizon.distributed import local_cluster
    from horizon.surface import trace_surface
    from horizon.tiles import trace_surface_tiled, worker_cpu

    ni, nx, ns = a.size
    tmp = Path(tempfile.mkdtemp(prefix="horizon-dist-"))
    try:
        t0 = time.perf_counter()
        vol = synthetic.seismic_volume(ni, nx, ns, n_reflectors=3, noise=0.1, seed=4,
                                       amplitude_fold=6.0)
        da = vol.to_dataarray()
        store = tmp / "vol.zarr"
        da.chunk({"iline": 64, "xline": 64, "twt": -1}).to_dataset(name="data").to_zarr(
            store, consolidated=False)
        r = 1
        i0, j0 = ni // 2, nx // 2
        seed = {"iline": float(da.iline[i0]), "xline": float(da.xline[j0]),
                "twt": float(vol.horizons[r, i0, j0] * vol.dt_ms)}
        ev = "peak" if vol.polarity[r] > 0 else "trough"
        del vol, da
        print(f"volume {ni} x {nx} x {ns} float32 ({ni * nx * ns * 4 / 2**20:.0f} MB) in "
              f"{store.name}, 64x64 chunks ({time.perf_counter() - t0:.0f} s to build)")
        print(f"load average before: {os.getloadavg()[0]:.2f} (cores: {os.cpu_count()})")

        def lazy():
            return xr.open_zarr(store, consolidated=False)["data"]

        res = {}
        ref = None
        for case in a.cases.split(","):
            if case.startswith("dask-"):
                n = int(case.split("-")[1])
                with local_cluster(n, silence_logs=logging.ERROR) as cluster, \
                        distributed.Client(cluster, set_as_default=False) as c:
                    small = str(store)
                    # warm-up (kernels loaded in every worker), not timed
                    trace_surface_tiled(small, seed, event=ev, client=c,
                                        roi={"iline": (seed["iline"] - 8, seed["iline"] + 8),
                                             "xline": (seed["xline"] - 8,
                                                       seed["xline"] + 8)})
                    c.run(worker_cpu, True)
                    w0, c0, t = _worker_cpu(c), _cpu(), time.perf_counter()
                    s = trace_surface_tiled(str(store), seed, event=ev, client=c)
                    wall = time.perf_counter() - t
                    client_cpu = _cpu() - c0
                    w_cpu = _worker_cpu(c) - w0
                    cpu = client_cpu + w_cpu
                    parts: dict[str, float] = {}
                    for d in c.run(worker_cpu).values():
                        for k, v in d.items():
                            parts[k] = parts.get(k, 0.0) + v
                    tt = s.info["tiles_time"]
                    work = sum(v for k, v in parts.items() if k not in ("tasks", "read_mb"))
                    print(f"{case:>8}  client process {client_cpu:.1f} s CPU = main thread "
                          f"{tt['cpu']:.1f} (own work {tt['own_cpu']:.1f}, submitting / "
                          f"collecting tiles {tt['stages_cpu']:.1f}) + scheduler and comms "
                          f"{client_cpu - tt['cpu']:.1f}; critical path in the client: "
                          f"{tt['own_wall']:.1f} s of {tt['wall']:.1f} s wall alone, "
                          f"{tt['stages_wall']:.1f} s waiting on the workers")
                    print(f"{case:>8}  workers {w_cpu:.1f} s CPU = "
                          + ", ".join(f"{k} {v:.1f}" for k, v in sorted(parts.items())
                                      if k not in ("tasks", "read_mb"))
                          + f" + outside tile tasks {w_cpu - work:.1f} "
                          f"({int(parts.get('tasks', 0))} trace tasks; "
                          f"{parts.get('read_mb', 0.0):.0f} MB read from the store)")
            else:
                threads = 1 if case == "serial" else 2
                trace_surface(lazy(), seed, event=ev, workers=threads,
                              roi={"iline": (seed["iline"] - 8, seed["iline"] + 8),
                                   "xline": (seed["xline"] - 8, seed["xline"] + 8)})
                c0, t = _cpu(), time.perf_counter()
                s = trace_surface(lazy(), seed, event=ev, workers=threads)
                wall = time.perf_counter() - t
                cpu = _cpu() - c0
                inf = s.info
                print(f"{case:>8}  stages (wall): prepare (statistics pass) "
                      f"{inf['seconds_prepare']:.1f} s, trace both orders "
                      f"{inf['seconds_trace']:.1f} s, merge / fill / checks "
                      f"{inf['seconds_fill']:.1f} s, amplitude and result "
                      f"{inf['seconds'] - inf['seconds_prepare'] - inf['seconds_trace'] - inf['seconds_fill']:.1f} s")
            if ref is None:
                ref = s
            same = bool(np.array_equal(ref.sample_index, s.sample_index, equal_nan=True)
                        and np.array_equal(ref.flags, s.flags))
            res[case] = (wall, cpu)
            n_pts = int(np.isfinite(s.sample_index).sum())
            print(f"{case:>8}: {wall:6.1f} s wall, {cpu:6.1f} s CPU, {n_pts} points "
                  f"({n_pts / wall / 1e3:.0f}k/s), tiles {s.info.get('tiles', '-')}, "
                  f"same surface as {a.cases.split(',')[0]}: {same}")
        print(f"load average after: {os.getloadavg()[0]:.2f}")
        base = res.get("serial")
        for case, (wall, cpu) in res.items():
            if base and case != "serial":
                print(f"  {case} vs serial: speed-up {base[0] / wall:.2f}x wall, CPU "
                      f"{cpu / base[1]:.2f}x")
        if "dask-1" in res and "dask-2" in res:
            print(f"  dask-2 vs dask-1: {res['dask-1'][0] / res['dask-2'][0]:.2f}x wall")
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


if __name__ == "__main__":
    main()
