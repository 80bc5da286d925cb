"""Cost of the reseed (:data:`horizon.multi_reseed.RESEED`) and of the global-step check
(:data:`horizon.multi_global.GLOBAL_CHECK`): one stored set traced with
:func:`horizon.trace_surfaces` with both off and with one on, alternated in the same
process and minutes; wall and CPU seconds per run. Not a test.

    python benchmarks/multi_reseed_cost.py --store S --set gen2_g9_0 [--pairs 2]
"""

from __future__ import annotations

import argparse
import pickle
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))


def main(argv=None) -> int:
    import horizon
    import horizon.multi_global as MG
    import horizon.multi_reseed as RS

    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--store", required=True)
    ap.add_argument("--set", required=True)
    ap.add_argument("--pairs", type=int, default=2)
    ap.add_argument("--what", choices=("reseed", "check"), default="reseed")
    args = ap.parse_args(argv)
    d = pickle.loads((Path(args.store) / f"{args.set}.pkl").read_bytes())
    vol = np.asarray(d["vol"], np.float32)
    i0, j0 = d["seed"]
    seeds = [(i0, j0, float(d["h"][r][i0, j0])) for r in range(len(d["events"]))]
    params = horizon.TraceParams.seismic(max_jump=16)
    horizon.trace_surfaces(vol, seeds, params=params, event=d["events"], workers=1)  # warm
    rows = {False: [], True: []}
    for _ in range(args.pairs):
        for on in (False, True):
            setattr(RS if args.what == "reseed" else MG,
                    "RESEED" if args.what == "reseed" else "GLOBAL_CHECK", on)
            t, c = time.perf_counter(), time.process_time()
            res = horizon.trace_surfaces(vol, seeds, params=params, event=d["events"],
                                         workers=1)
            rows[on].append((time.perf_counter() - t, time.process_time() - c,
                             res.info.get("seconds_reseed")))
            print(args.what, "on" if on else "off", [round(x, 2) if x else x
                                                     for x in rows[on][-1]], flush=True)
    for on, r in rows.items():
        w = np.median([x[0] for x in r])
        c = np.median([x[1] for x in r])
        print(f"{args.what} {'on' if on else 'off'}: median wall {w:.1f} s, CPU {c:.1f} s")
    w0, w1 = (np.median([x[0] for x in rows[k]]) for k in (False, True))
    c0, c1 = (np.median([x[1] for x in rows[k]]) for k in (False, True))
    print(f"ratio on/off: wall {w1 / w0:.3f}, CPU {c1 / c0:.3f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
