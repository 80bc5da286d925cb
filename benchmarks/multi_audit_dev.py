"""The gen2 fault-block truth audit (``benchmarks/multi_horizon.py``'s
:func:`fault_block_audit`) on stored sets, without tracing again. Not a test.

    python benchmarks/multi_mechanism.py trace --store S --heldout-seed 5 --case faulted \\
        --sources gen2
    python benchmarks/multi_audit_dev.py --store S --seeds 5,6,7 [--case faulted]

For every stored gen2 set ``gen2_g<S>_<k>[_plain].pkl`` the volume is drawn again (the
clean data and the faults are not stored), and per horizon and fault block the audit's
evidence is printed with the stored joint result as the traced map: whether the truth
is the seed's reflector in each block (waveform, polarity, squeeze), and where the
wrong points lie.
"""

from __future__ import annotations

import argparse
import pickle
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from benchmarks import multi_horizon as MH
from benchmarks.datasets.common import Fault


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--store", required=True)
    ap.add_argument("--seeds", required=True, help="comma-separated --heldout-seed values")
    ap.add_argument("--case", default="faulted")
    args = ap.parse_args(argv)
    rows = []
    for s in (int(x) for x in args.seeds.split(",")):
        gen = MH._generalise_sources(s)["gen2"]
        for k, item in enumerate(gen(args.case)):
            tag = f"gen2_g{s}_{k}" + ("" if args.case == "faulted" else f"_{args.case}")
            path = Path(args.store) / f"{tag}.pkl"
            if not path.exists() or not item.get("faults"):
                continue
            d = pickle.loads(path.read_bytes())
            clean = np.asarray(item["clean"], float)
            flts = [Fault.from_describe(f) for f in item["faults"]]
            h, pol = item["horizons"], item["polarity"]
            assert np.array_equal(h[d["ks"]], d["h"], equal_nan=True), tag
            blocks = [MH.fault_block_audit(clean, h[q], int(pol[q]), flts, tuple(d["seed"]),
                                           d["joint"][r]) for r, q in enumerate(d["ks"])]
            rows.append({"source": "gen2", "case": args.case, "k": f"{s}.{k}",
                         "blocks": blocks})
            print(tag, "faults:", "; ".join(
                f"{f.kind} throw {f.throw:.1f} slope {f.slope:+.2f} curvature "
                f"{f.curvature:+.4f} width {f.width:.0f}" for f in flts), flush=True)
    MH.print_block_audit(rows)
    return 0


if __name__ == "__main__":
    sys.exit(main())
