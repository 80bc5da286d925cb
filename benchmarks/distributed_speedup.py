"""Seeds per second with 1 and 2 Dask workers (horizon.distributed.trace_many).

    python benchmarks/distributed_speedup.py [--seeds 16] [--workers 1 2] [--size 40 48 150]

Writes a synthetic SEG-Y (pipelines/make_example_data.py) into a temporary folder,
plans ``--seeds`` seeds (half surfaces, half section curves, on the synthetic
reflectors), warms every worker up (numba cache load) with one untimed round, then
times a full round per worker count, each into a fresh output folder. Prints seeds/s
per worker count and the speed-up against one worker. On a 2-core machine expect
less than 2x: the driver, the scheduler and the writes share the cores.
"""

from __future__ import annotations

import argparse
import dataclasses
import importlib.util
import os
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _example():
    spec = importlib.util.spec_from_file_location("make_example_data",
                                                  ROOT / "pipelines" / "make_example_data.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def seeds_for(vol, n: int, iline0: int = 100, xline0: int = 300) -> list[dict]:
    """``n`` seeds spread over the volume on its reflectors, alternating kinds."""
    import numpy as np

    ni, nx = vol.data.shape[:2]
    rng = np.random.default_rng(0)
    out = []
    for k in range(n):
        i, j = int(rng.integers(2, ni - 2)), int(rng.integers(2, nx - 2))
        r = k % vol.horizons.shape[0]
        twt = round(float(vol.horizons[r, i, j]) * vol.dt_ms, 1)
        kind = "surface" if k % 2 == 0 else "curve"
        s = {"name": f"s{k:02d}", "kind": kind, "iline": iline0 + i, "xline": xline0 + j, "twt": twt}
        if kind == "curve":
            s["section"] = "inline" if k % 4 == 1 else "xline"
        out.append(s)
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=16)
    ap.add_argument("--workers", type=int, nargs="+", default=[1, 2])
    ap.add_argument("--size", type=int, nargs=3, default=[40, 48, 150],
                    metavar=("NIL", "NXL", "NS"))
    args = ap.parse_args(argv)

    import distributed

    from horizon import pipeline
    from horizon.distributed import local_cluster, trace_many

    ex = _example()
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        vol = ex.demo_volume(*args.size)
        ex.write_segy(vol, tmp / "data" / "bench.sgy")
        ex.write_seeds_csv(seeds_for(vol, args.seeds), tmp / "seeds.csv")
        cfg_path = tmp / "bench.toml"
        cfg_path.write_text('inputs = ["data/bench.sgy"]\nseeds_csv = "seeds.csv"\n'
                            'output = "out/"\n')
        cfg = pipeline.load_config(cfg_path)
        print(f"volume {args.size[0]} x {args.size[1]} x {args.size[2]}, {args.seeds} seeds "
              f"({sum(s.kind == 'surface' for s in cfg.seeds)} surfaces), "
              f"{os.cpu_count()} cores")
        rates = {}
        for n in args.workers:
            with local_cluster(n) as cluster, distributed.Client(
                    cluster, set_as_default=False) as client:
                for rnd in ("warm", "timed"):
                    out = tmp / f"out_{n}_{rnd}"
                    tasks = [dataclasses.replace(t, output=str(out / Path(t.output).name),
                                                 threads=1)
                             for t in pipeline.plan(cfg)]
                    if rnd == "warm":  # one task per worker: numba cache loads, imports
                        tasks = tasks[:n]
                    t0 = time.perf_counter()
                    recs = trace_many(tasks, fn=pipeline.run_task, client=client)
                    dt = time.perf_counter() - t0
                    bad = [r for r in recs if r["status"] != "ok"]
                    if bad:
                        print(f"  {len(bad)} failed, e.g. {bad[0]['error']}")
                rates[n] = len(tasks) / dt
                print(f"workers={n}: {len(tasks)} seeds in {dt:.2f} s = {rates[n]:.2f} seeds/s")
        base = rates.get(1) or rates[min(rates)]
        for n, r in rates.items():
            print(f"speed-up with {n} worker(s): {r / base:.2f}x")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
