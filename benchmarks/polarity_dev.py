"""How often ``event="auto"`` picks the reflector's polarity, per rule (tuning set only).

Seeds on every 4th trace (30..130) of the 4 reflectors of ``horizon.synthetic`` sections
(160 x 251, ``reflectivity`` layered or sparse), conditioned as ``trace_curve`` does with
``TraceParams.seismic()``; counts the seeds whose decided polarity is the reflector's, for
the seed's one sample and for :func:`horizon.trace._stacked_polarity` with several
``(half, reach)`` (the stack decides where its sign differs from the sample's).

Usage::

    python benchmarks/polarity_dev.py --reflectivity layered --noise 0.5 --seeds 0-7
"""

from __future__ import annotations

import argparse

from horizon import TraceParams
from horizon import trace as T
from horizon.kernels.bspline import interp
from horizon.synthetic import seismic_section

COMBOS = [(h, r) for h in (3, 6, 12) for r in (0, 1, 2)]


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--reflectivity", default="layered")
    ap.add_argument("--noise", type=float, default=0.5)
    ap.add_argument("--seeds", default="0-7")
    a = ap.parse_args(argv)
    lo, hi = (int(v) for v in a.seeds.split("-"))
    res = {"sample": 0, **{c: 0 for c in COMBOS}}
    n = 0
    params = TraceParams.seismic()
    for k in range(lo, hi + 1):
        sec = seismic_section(160, 251, n_reflectors=4, noise=a.noise, seed=k,
                              reflectivity=a.reflectivity)
        da = sec.data.T
        for r in range(sec.horizons.shape[0]):
            for t in range(30, 131, 4):
                y = float(sec.horizons[r, t])
                arr, ax, seed_idx, axes = T._curve_input(da, (y, t), None)
                c = T._condition_curve(arr, ax, (y, t), seed_idx, axes, None, params, True,
                                       True)
                v0, _ = interp(c.data[c.t_seed], y, max(params.spline_degree, 1))
                pol = int(sec.polarity[r])
                n += 1
                res["sample"] += (1 if v0 >= 0 else -1) == pol
                for h, rr in COMBOS:
                    vs = T._stacked_polarity(c.data_sm, c.valid, c.t_seed, y, half=h, reach=rr)
                    res[(h, rr)] += (1 if (vs if vs * v0 < 0 else v0) >= 0 else -1) == pol
    print(f"{a.reflectivity} noise {a.noise} seeds {a.seeds}: {n} seeds, polarity right")
    for key, v in res.items():
        name = key if key == "sample" else f"half {key[0]} reach {key[1]}"
        print(f"  {name:>16}: {int(v)}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
