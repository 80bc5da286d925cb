"""gen2's several-horizon P1 with the truth before / after the squeezed-ramp rule
(``benchmarks.datasets.gen2.SQUEEZE_MAX``) on the same traced sets. Not a test.

    python benchmarks/multi_mechanism.py trace --store S --heldout-seed 5 --case faulted \\
        --sources gen2
    python benchmarks/multi_truth_rescore.py --store S --seeds 5,6,7 [--case faulted]

The data do not depend on the rule, so a set traced once is scored against both
truths, when the set (``multi_horizon._choose``: horizons and seed trace) is the same
under both; a set that the rule changes is traced again under the new truth. Prints
per set and horizon P1 before -> after, the withheld points, and the min / mean over
the sets' horizons (the ``multi_horizon.py`` figures).
"""

from __future__ import annotations

import argparse
import pickle
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import horizon
from benchmarks import multi_horizon as MH
from benchmarks.datasets import gen2


def _items(seed, case, squeeze_max):
    old = gen2.SQUEEZE_MAX
    gen2.SQUEEZE_MAX = squeeze_max
    try:
        return list(MH._generalise_sources(seed)["gen2"](case))
    finally:
        gen2.SQUEEZE_MAX = old


def _trace(item, ks, seed_ij, case):
    da, h, pol = item["data"], item["horizons"], item["polarity"]
    i0, j0 = seed_ij
    params = horizon.TraceParams.seismic(max_jump=0 if case == "plain" else 16)
    res = horizon.trace_surfaces(da, [(i0, j0, float(h[q, i0, j0])) for q in ks],
                                 params=params, event=["peak" if pol[q] > 0 else "trough"
                                                       for q in ks], workers=1)
    return res.sample_index


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--store", required=True)
    ap.add_argument("--seeds", required=True)
    ap.add_argument("--case", default="faulted")
    ap.add_argument("--squeeze", type=float, default=2.0,
                    help="the new truth's gen2.SQUEEZE_MAX (the default there is inf)")
    args = ap.parse_args(argv)
    before, after = [], []
    print("| set | horizons before -> after | P1 before | P1 after | withheld points |")
    print("|---|---|---|---|---|")
    for s in (int(x) for x in args.seeds.split(",")):
        olds, news = _items(s, args.case, np.inf), _items(s, args.case, args.squeeze)
        for k, (o, n) in enumerate(zip(olds, news, strict=True)):
            tag = f"gen2_g{s}_{k}" + ("" if args.case == "faulted" else f"_{args.case}")
            path = Path(args.store) / f"{tag}.pkl"
            ni, nx = o["horizons"].shape[1:]
            ko, so = MH._choose(o["horizons"], o["polarity"], ni, nx, o["fault_zone"])
            kn, sn = MH._choose(n["horizons"], n["polarity"], ni, nx, n["fault_zone"],
                                n.get("withheld"))
            d = pickle.loads(path.read_bytes()) if path.exists() else None
            z_old = z_new = None
            if d is not None and list(d["ks"]) == list(ko) and tuple(d["seed"]) == so:
                z_old = d["joint"]
            if d is not None and list(d["ks"]) == list(kn) and tuple(d["seed"]) == sn:
                z_new = d["joint"]
            if z_old is None:
                z_old = _trace(o, ko, so, args.case)
            if z_new is None:
                z_new = (z_old if (list(kn) == list(ko) and sn == so)
                         else _trace(n, kn, sn, args.case))
            pb = [MH._p1(z_old[r], o["horizons"][q]) for r, q in enumerate(ko)]
            pa = [MH._p1(z_new[r], n["horizons"][q]) for r, q in enumerate(kn)]
            held = [int(np.sum(np.isfinite(o["horizons"][q]) & ~np.isfinite(n["horizons"][q])))
                    for q in kn]
            before += pb
            after += pa
            print(f"| {tag} | {list(ko)} -> {list(kn)} | {[round(x, 3) for x in pb]} | "
                  f"{[round(x, 3) for x in pa]} | {held} |", flush=True)
    print(f"\nmin / mean over the sets' horizons: before {min(before):.3f} / "
          f"{np.mean(before):.3f}, after {min(after):.3f} / {np.mean(after):.3f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
