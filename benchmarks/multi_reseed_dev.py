"""The reseed of far patches (:mod:`horizon.multi_reseed`) replayed on stored sets: per
judged part, what the arbiter saw and whether the truth agrees; per horizon, P1 after
the joint step without and with the reseed. Not a test.

    python benchmarks/multi_mechanism.py trace --store S --heldout-seed 8 --case faulted
    python benchmarks/multi_reseed_dev.py --store S --glob "*_g[89]_*.pkl"
        [--set horizon.multi_reseed.MARGIN=0.1 ...]

Stores come from ``multi_mechanism.py trace`` (the horizons alone, the volume, the
truths). Net = points right after minus before (joint step on the reseeded horizons
against the joint step on the stored ones).
"""

from __future__ import annotations

import argparse
import pickle
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from benchmarks import multi_horizon as MH
from benchmarks import multi_mechanism as MM


class _R:
    """The bits of ``horizon.multi._Run`` that :func:`reseed_set` reads."""

    def __init__(self, vol):
        from horizon.surface import _prepare_input

        self.arr, self.g = _prepare_input(vol)
        self.agree_fraction = 0.5


def _right(z, h):
    with np.errstate(invalid="ignore"):
        return np.isfinite(h) & (np.abs(z - h) <= 1)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--store", required=True)
    ap.add_argument("--glob", default="*.pkl")
    ap.add_argument("--set", action="append", default=[])
    args = ap.parse_args(argv)
    import horizon.multi_reseed as RS

    for kv in args.set:
        name, val = kv.split("=", 1)
        setattr(RS, name.rsplit(".", 1)[-1], eval(val))
    tot = {}
    parts_rows = []
    for f in sorted(Path(args.store).glob(args.glob)):
        d = pickle.loads(f.read_bytes())
        src = f.stem.split("_")[0]
        h = d["h"]
        H = h.shape[0]
        RS.RECORD = []
        t = time.process_time()
        new, infos = RS.reseed_set(_R(d["vol"]), list(d["independent"]))
        cpu = time.process_time() - t
        recs = RS.RECORD
        RS.RECORD = None
        Z0, _ = MM._joint(d)
        Z1, _ = MM._joint({**d, "independent": new})
        # which horizon each record belongs to: in order, infos' "parts" per horizon
        owner = [r for r, inf in enumerate(infos) for _ in range(inf["parts"])]
        for rec, r in zip(recs, owner):
            pi, pj = rec["part"]
            hh = h[r][pi, pj]
            ok = np.isfinite(hh)
            rc = float(np.mean(np.abs(rec["zc"][ok] - hh[ok]) <= 1)) if ok.any() else np.nan
            rn = float(np.mean(np.abs(rec["zn"][ok] - hh[ok]) <= 1)) if ok.any() else np.nan
            parts_rows.append((f.stem, r, pi.size, rc, rn, rec["take"], rec["scores"],
                               rec["iso"]))
        line = []
        for r in range(H):
            a0, a1 = _right(Z0[r], h[r]), _right(Z1[r], h[r])
            gain, loss = int((a1 & ~a0).sum()), int((a0 & ~a1).sum())
            p0, p1 = MH._p1(Z0[r], h[r]), MH._p1(Z1[r], h[r])
            line.append(f"h{r} {p0:.3f}->{p1:.3f} (+{gain}/-{loss}, "
                        f"{infos[r]['reseeds']}r {infos[r]['parts']}p {infos[r]['taken']}t)")
            t_ = tot.setdefault(src, {"p0": [], "p1": [], "gain": 0, "loss": 0, "cpu": 0.0})
            t_["p0"].append(p0)
            t_["p1"].append(p1)
            t_["gain"] += gain
            t_["loss"] += loss
        tot[src]["cpu"] += cpu
        cross = int(np.sum(np.diff(Z1, axis=0) <= 0))
        print(f"{f.stem}: " + "; ".join(line) + f"; crossings {cross}; reseed {cpu:.1f} s CPU",
              flush=True)
    print("\n| set | h | part points | P1 current | P1 second | taken | scores (cur, 2nd) per "
          "height | iso step (cur, 2nd) per other |\n|---|---|---|---|---|---|---|---|")
    for st, r, n, rc, rn, take, sc, iso in parts_rows:
        scs = " ".join(f"{a:.2f}/{b:.2f}" for a, b in sc)
        isos = " ".join(f"{a:.1f}/{b:.1f}" for a, b in iso)
        print(f"| {st} | {r} | {n} | {rc:.2f} | {rn:.2f} | {'yes' if take else 'no'} | "
              f"{scs} | {isos} |")
    print("\n| source | horizons | P1 min / mean without | with | net (gained - lost) | "
          "reseed CPU s |\n|---|---|---|---|---|---|")
    for src, t_ in tot.items():
        print(f"| {src} | {len(t_['p0'])} | {np.min(t_['p0']):.3f} / {np.mean(t_['p0']):.3f}"
              f" | {np.min(t_['p1']):.3f} / {np.mean(t_['p1']):.3f} | "
              f"+{t_['gain']} -{t_['loss']} = {t_['gain'] - t_['loss']:+d} | {t_['cpu']:.0f} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
