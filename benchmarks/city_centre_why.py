"""Per-curve side statistics of the centring pass on cached dev traces (city_centre_dev
``--cache``), beside each variant's gain: which curve-level test tells the curves the
centring helps from those it harms. Dev data only (the cache refuses city scenes 0-1).

    python benchmarks/city_centre_why.py --cache /tmp/citylocal/cA --kinds grid,suburb,highway \\
        --first-scene 5 --scenes 3 --seeds 3
"""

from __future__ import annotations

import os
import sys

if __package__ in (None, ""):
    sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

import numpy as np


def side_stats(ras, curve) -> dict:
    """Shares of stations passing each side test, the median side gap / seed width and
    the gap's spread (IQR / median), from the profiles ``centre_on_edges`` reads."""
    from scipy.ndimage import gaussian_filter1d

    from horizon.freecurve import centre

    got = {}
    orig = centre.edge_shifts

    def grab(profiles, vv, width, reach, scales=None):
        got.update(profiles=profiles, vv=vv, width=width, reach=reach)
        return orig(profiles, vv, width, reach, scales)

    centre.edge_shifts = grab
    try:
        centre.centre_on_edges(ras.sample, np.c_[curve.row, curve.col], float(curve.feature.width))
    finally:
        centre.edge_shifts = orig
    if not got:
        return {}
    prof, vv, w, reach = got["profiles"], got["vv"], got["width"], got["reach"]
    dv = float(vv[1] - vv[0])
    ok = np.isfinite(prof).all(axis=(1, 2))
    P = gaussian_filter1d(prof[ok], centre.CENTRE_SMOOTH / dv, axis=2, mode="nearest")
    D = np.gradient(P, dv, axis=2)
    G = np.sqrt((D ** 2).sum(1))
    rows = np.arange(P.shape[0])
    sides, st, inside = [], [], []
    for c in (-0.5 * w, 0.5 * w):
        sel = np.where(np.abs(vv - c) <= reach)[0]
        k = np.argmax(G[:, sel], axis=1)
        sides.append(vv[sel[k]])
        st.append(G[rows, sel[k]])
        inside.append((k >= 1) & (k <= sel.size - 2))
    gap = sides[1] - sides[0]
    med = float(np.median(gap)) if gap.size else np.nan
    q1, q3 = (np.percentile(gap, [25, 75]) if gap.size else (np.nan, np.nan))
    bal = np.minimum(*st) / np.maximum(np.maximum(*st), 1e-12)
    return dict(valid=float(ok.mean()), L0=float((inside[0] & inside[1]).mean()),
                B5=float((bal >= 0.5).mean()),
                p115=float(((gap >= w / 1.15) & (gap <= w * 1.15)).mean()),
                gapw=med / w, spread=float((q3 - q1) / max(med, 1e-9)),
                selfp=float(((gap >= med / 1.15) & (gap <= med * 1.15)).mean()))


def main(argv=None):
    import argparse

    from benchmarks import city_centre_dev as D

    # the cache's scorers were pickled from city_centre_dev run as __main__
    for name in ("_score_city", "_score_tuning", "_score_coast"):
        setattr(sys.modules["__main__"], name, getattr(D, name))

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cache", required=True)
    D.add_case_args(ap)
    a = ap.parse_args(argv)
    a.heldout_once = False          # city_cases' test: scenes 0-1 are refused
    gens = {"city": D.city_cases, "tuning": D.tuning_cases, "coast": D.coast_cases}
    print("case                      est/w  gain(edges) valid  L0    B5    p115  selfp gap/w "
          "spread")
    for sname in a.sets.split(","):
        for group, seed, meta, last, _t, score in D._traced(a, sname, gens[sname]):
            ras, curve, _tr = last
            c0, r0, _ = score(np.c_[curve.row, curve.col])
            cap = D._Capture.__new__(D._Capture)
            cap.last = last
            trc, _ = D.centred(cap, {})
            c1, r1, _ = score(trc)
            s = side_stats(ras, curve)
            tw = meta["true_w"]
            gain = 0.5 * (c1 + r1 - c0 - r0)
            print(f"{group[:10]:10s} s{seed} {meta.get('label', '')[:10]:10s} "
                  f"{curve.feature.width / tw if tw else 0:5.2f} {gain:+7.3f}    "
                  + " ".join(f"{s.get(k, np.nan):5.2f}" for k in
                             ("valid", "L0", "B5", "p115", "selfp", "gapw", "spread")), flush=True)


if __name__ == "__main__":
    main()
