"""Development set for fault crossing: faulted variants of ``horizon.synthetic``.

Only for development and tuning (the reported figures come from independent sources,
``benchmarks/generalise.py``). A clean ``seismic_section`` is displaced by a known fault
field -- normal or reverse, vertical or dipping, a zone of ``width`` traces over which the
throw ramps in -- then noise is added; the true horizons follow from the displacement.

Usage::

    python benchmarks/faults_dev.py [--noise 0.2] [--n 6]
"""

from __future__ import annotations

import argparse
import time

import numpy as np

import horizon
from horizon.synthetic import seismic_section


def faulted_section(seed=0, throw=20.0, width=1, dip=0.0, noise=0.2, n_traces=201,
                    n_samples=301, shape="dipping", fault_x=None, n_reflectors=6):
    """-> (data (n_traces, n_samples), truth (n_reflectors, n_traces), polarity)."""
    sec = seismic_section(n_traces, n_samples, shape=shape, seed=seed, noise=0.0,
                          n_reflectors=n_reflectors)
    clean = sec.clean
    rng = np.random.default_rng(seed + 1000)
    x0 = fault_x if fault_x is not None else int(rng.integers(n_traces // 4, 3 * n_traces // 4))
    z = np.arange(n_samples, dtype=float)
    zc = n_samples / 2.0

    def disp(x, zz):
        xf = x0 + dip * (zz - zc)
        r = np.clip((x - xf) / max(width, 1) + 0.5, 0.0, 1.0) if width > 1 else \
            (x >= xf).astype(float)
        return throw * r

    out = np.empty_like(clean)
    for x in range(n_traces):
        # output sample z shows input sample z - d(x, z)
        src = z - disp(x, z)
        out[x] = np.interp(src, z, clean[x], left=0.0, right=0.0)
    truth = np.empty_like(sec.horizons)
    for r in range(sec.horizons.shape[0]):
        for x in range(n_traces):
            h = sec.horizons[r, x]
            hz = h
            for _ in range(30):
                hz = h + disp(x, np.array([hz]))[0]
            truth[r, x] = hz
    peak = float(np.abs(clean).max())
    data = out + noise * peak * np.random.default_rng(seed + 7).standard_normal(out.shape)
    return data, truth, sec.polarity, x0


def _p1(c, truth_row):
    est = np.full(truth_row.size, np.nan)
    est[c.along] = c.across
    return float(np.mean(np.abs(est - truth_row) <= 1.0))


def _unflagged_ok(c, truth_row):
    err = np.abs(c.across - truth_row[c.along])
    un = c.flags == 0
    return int(np.sum(un & (err > 1))), int(un.sum())


def run(noise, n, params=None, cases=None):
    import xarray as xr

    cases = cases or [(t, w, d) for t in (5, 19, -30, 40) for w in (1, 6) for d in (0.0, 0.02)]
    res = []
    t0 = time.perf_counter()
    for (throw, width, dip) in cases:
        for s in range(n):
            data, truth, _pol, x0 = faulted_section(seed=s, throw=throw, width=width, dip=dip,
                                                   noise=noise)
            da = xr.DataArray(data.T, dims=("twt", "xline"),
                              coords={"twt": np.arange(data.shape[1]) * 4.0,
                                      "xline": np.arange(data.shape[0])})
            for h in range(1, truth.shape[0] - 1):
                mid = data.shape[0] // 2 if abs(data.shape[0] // 2 - x0) > 8 else x0 - 20
                c = horizon.trace_curve(da, (truth[h, mid], mid), params=params)
                bad, un = _unflagged_ok(c, truth[h])
                res.append((throw, width, dip, _p1(c, truth[h]), bad, un))
    el = time.perf_counter() - t0
    r = np.array(res, dtype=float)
    print(f"noise {noise}: P1 {r[:, 3].mean():.3f}  unflagged wrong {int(r[:, 4].sum())}/"
          f"{int(r[:, 5].sum())}  ({el:.1f} s)")
    for key in sorted(set(map(tuple, r[:, :3].tolist()))):
        m = np.all(r[:, :3] == key, axis=1)
        print(f"  throw {key[0]:+.0f} width {key[1]:.0f} dip {key[2]:.2f}: "
              f"P1 {r[m, 3].mean():.3f}  bad-unflagged {int(r[m, 4].sum())}")
    return r


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--noise", type=float, default=0.2)
    ap.add_argument("--n", type=int, default=2)
    args = ap.parse_args()
    run(args.noise, args.n)
