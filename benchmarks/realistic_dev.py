"""Realistic development set: ``horizon.synthetic`` with ``reflectivity="layered"``.

For tuning only (the reported figures come from the independent sources of
``benchmarks/generalise.py``). Used by ``faults_dev.py --realistic`` (sections) and
``globalsurf_dev.py --realistic`` (volumes); runnable on its own::

    python benchmarks/realistic_dev.py sections --seed 0 [--n 2] [--cases F19,U05]
    python benchmarks/realistic_dev.py volumes --seed 0 [--n 1]

Every case is a fixed recipe (fault kinds, throws, dips, zone widths, noise); a
realisation draws the earth model, the wavelet (Ricker 15-45 Hz or a band-pass, phase
rotated up to +-40 degrees), the structure and the fault positions from
``(seed, case, i)``. The tracer runs as a user would: defaults, on an
``xarray.DataArray`` (dims (xline, twt) / (iline, xline, twt)), from one seed on a true
horizon at least 15 traces from every fault zone and inside 15-85 % of the extent (the
rule of ``generalise.py``). Printed per case:

* ``P1`` -- share of the true horizon's points within 1 sample (untraced = wrong);
* ``unflagged ok`` -- share of the traced, unflagged points within 1 sample;
* ``flagged`` -- share of the traced points that carry a flag;
* sections, per crossing of the traced horizon with a fault (|throw| >= 2): flagged
  there, and the throw across the zone right within 1 sample (from the picks).

Noise ``sigma`` is relative to the 99th percentile of ``|clean|`` (band-limited random
plus 20 % of the variance in coherent dipping noise).

The meaning of a case never changes once published; new recipes get new names.
"""

from __future__ import annotations

import argparse
import time
import zlib

import numpy as np

import horizon
from horizon.errors import HorizonError
from horizon.synthetic import Fault, seismic_section, seismic_volume

SHAPES = ("dipping", "folded", "sinusoidal")
MIN_THROW = 2.0


def _F(throw, kind="normal", dip=0.3, width=1, **kw):
    return dict(throw=float(throw), kind=kind, dip=float(dip), width=float(width), **kw)


def _random_section_faults(rng):
    """The issue's benchmark recipe, drawn: 1-3 faults, normal or reverse, throws 5-40,
    dips 0-1 traces per sample either way, zones 1-10 traces, noise 0, 0.2 or 0.5."""
    out = []
    for _ in range(int(rng.integers(1, 4))):
        out.append(_F(rng.uniform(5, 40), str(rng.choice(["normal", "reverse"])),
                      dip=rng.uniform(0.0, 1.0) * rng.choice([-1, 1]),
                      width=int(rng.integers(1, 11))))
    return float(rng.choice([0.0, 0.2, 0.5])), out, {}


def _wide_dipping_faults(rng):
    """The false peaks of the tall-window vote, reproduced: one fault whose zone is wide
    (5-10 traces of drag) and whose plane dips (0.3-1.0 traces per sample either way),
    normal or reverse, throw 8-30 samples (1-2 periods of the drawn wavelets), noise 0.2.
    Tall windows near such a zone straddle the plane (a false peak at lag 0) and cannot
    tell the throw from the one a cycle away."""
    return 0.2, [_F(rng.uniform(8, 30), str(rng.choice(["normal", "reverse"])),
                    dip=rng.uniform(0.3, 1.0) * rng.choice([-1, 1]),
                    width=int(rng.integers(5, 11)))], {}


def _random_volume_faults(rng):
    """1-2 faults of any strike, throws 5-40, dips 0-1, zones 1-8, half with a tip."""
    out = []
    for _ in range(int(rng.integers(1, 3))):
        out.append(_F(rng.uniform(5, 40), str(rng.choice(["normal", "reverse"])),
                      dip=rng.uniform(0.0, 1.0), width=int(rng.integers(1, 9)),
                      tip=bool(rng.random() < 0.5)))
    return 0.2, out, {}


#: name -> (description, noise, [fault recipes]); dips in traces per sample (sign = the
#: side the plane dips toward), widths in traces, throws in samples; a callable instead
#: of the recipes draws ``(noise, recipes, generator options)`` per realisation
SECTION_CASES = {
    "U02": ("unfaulted, sigma 0.2", 0.2, []),
    "U05": ("unfaulted, sigma 0.5", 0.5, []),
    "F19": ("normal 19, dip 0.5, zone 7 (the issue's fault)", 0.2, [_F(19, dip=0.5, width=7)]),
    "F05": ("normal 5, dip 0.15, sharp", 0.2, [_F(5, dip=0.15)]),
    "R12": ("reverse 12, dip -0.3, sharp", 0.2, [_F(12, "reverse", dip=-0.3)]),
    "F35": ("normal 35, dip 0.8, zone 3", 0.2, [_F(35, dip=0.8, width=3)]),
    "R40": ("reverse 40, dip -1.0, zone 10", 0.2, [_F(40, "reverse", dip=-1.0, width=10)]),
    "F03": ("normal 3, dip -0.2, zone 2", 0.2, [_F(3, dip=-0.2, width=2)]),
    "FR2": ("normal 25 dip 0.4 zone 4 + reverse 8 dip -0.6 zone 2", 0.2,
            [_F(25, dip=0.4, width=4), _F(8, "reverse", dip=-0.6, width=2)]),
    "G3": ("graben: normal 15 dip 0.6 zone 5, normal 10 dip -0.6 zone 3, normal 28 dip 0.3",
           0.2, [_F(15, dip=0.6, width=5), _F(10, dip=-0.6, width=3), _F(28, dip=0.3)]),
    # added later (harder physics: growth faults, damaged zones, lateral change of the
    # wavelet); the rows above keep their meaning
    "U02L": ("unfaulted, sigma 0.2, wavelet changing along the line (+-30 %)", 0.2, [],
             {"frequency_change": 0.3}),
    "GD20": (("growth normal 20 (+60 %/100 samples), dip 0.6, zone 4, damaged 0.6; "
              "wavelet +-25 %"), 0.2, [_F(20, dip=0.6, width=4, growth=0.6, damage=0.6)],
             {"frequency_change": 0.25}),
    "RD15": ("reverse 15, dip -0.8, zone 6, damaged 0.7; wavelet +-25 %", 0.2,
             [_F(15, "reverse", dip=-0.8, width=6, damage=0.7)], {"frequency_change": 0.25}),
    "H2": (("normal 30 dip 1.0 zone 8 growth 0.4 damaged 0.5 + normal 6 dip -0.4 sharp; "
            "wavelet +-25 %"), 0.2, [_F(30, dip=1.0, width=8, growth=0.4, damage=0.5),
                                   _F(6, dip=-0.4)], {"frequency_change": 0.25}),
    "U02F": (("unfaulted, sigma 0.2, every truth horizon fades once (to 0.05-0.2 of its "
              "strength over 12-30 % of the line; a facies change, horizon.synthetic fade)"),
             0.2, [], {"fade": 1.0, "twin": "U02"}),
    "RND": (("drawn per realisation: 1-3 faults, normal/reverse, throws 5-40, dips 0-1 "
             "either way, zones 1-10, noise 0 / 0.2 / 0.5"), None, _random_section_faults),
    "WDZ": (("drawn per realisation: one fault, zone 5-10 traces wide, dip 0.3-1.0 either "
             "way, normal/reverse, throw 8-30, noise 0.2"), None, _wide_dipping_faults),
}
#: the first faulted cases: the "faulted" row always means these
FAULTED_V1 = ("F19", "F05", "R12", "F35", "R40", "F03", "FR2", "G3")

#: volumes: faults strike at a random azimuth; ``tip`` = the throw dies out inside
VOLUME_CASES = {
    "V0": ("unfaulted, sigma 0.2", 0.2, []),
    "VT20": ("normal 20 dip 0.3 zone 3, one tip inside", 0.2, [_F(20, dip=0.3, width=3, tip=True)]),
    "VR12": ("reverse 12 dip 0.5 zone 1, through-going", 0.2, [_F(12, "reverse", dip=0.5)]),
    "VT2": ("normal 30 dip 0.6 zone 5 with a tip + normal 10 dip 0.2 through", 0.2,
            [_F(30, dip=0.6, width=5, tip=True), _F(10, dip=0.2, width=2)]),
    # added later (harder physics); the rows above keep their meaning
    "VGD": (("growth normal 25 (+50 %/100 samples) dip 0.8 zone 6 with a tip, damaged 0.5; "
             "wavelet +-25 %"), 0.2, [_F(25, dip=0.8, width=6, tip=True, growth=0.5,
                                       damage=0.5)], {"frequency_change": 0.25}),
    "VRND": (("drawn per realisation: 1-2 faults of any strike, throws 5-40, dips 0-1, "
              "zones 1-8, half with a tip"), 0.2, _random_volume_faults),
}
VOLUME_FAULTED_V1 = ("VT20", "VR12", "VT2")


def _smeared_faults(rng):
    """1-2 smeared faults: zones 10-24 traces (the throw ramps with no clean step),
    throws 10-35, dips 0-1, each with a tip (the throw dies out inside) at 70 %,
    damaged 0-0.5; thin-bed truth at 50 %."""
    out = []
    for _ in range(int(rng.integers(1, 3))):
        out.append(_F(rng.uniform(10, 35), str(rng.choice(["normal", "reverse"])),
                      dip=rng.uniform(0.0, 1.0), width=int(rng.integers(10, 25)),
                      tip=bool(rng.random() < 0.7), damage=float(rng.uniform(0.0, 0.5))))
    return 0.2, out, {"thin_beds": bool(rng.random() < 0.5)}


def _cycle_zone(rng):
    """One through-going smeared fault whose throw is one period (0.9-1.1; Ricker
    15-30 Hz, so the period is known before the volume is drawn), zone 14-22 traces,
    dip 0-0.5, damaged 0.8-0.95: the march crosses a zone that shows little and comes
    out on the event one cycle up, with no step to cut; thin-bed truth at 50 %."""
    from horizon.synthetic.common import period_samples

    f = float(rng.uniform(15.0, 30.0))
    P = period_samples(f, 4.0)
    out = [_F(P * rng.uniform(0.9, 1.1), str(rng.choice(["normal", "reverse"])),
              dip=rng.uniform(0.0, 0.5), width=int(rng.integers(14, 23)),
              damage=float(rng.uniform(0.8, 0.95)))]
    return 0.2, out, {"thin_beds": bool(rng.random() < 0.5), "wavelet": "ricker",
                      "frequency": f}


#: later volume cases (thin-bed splits and pinch-outs, smeared zones): run only when
#: named (``--cases``), so the default run and its "faulted+" row keep their meaning;
#: ``thin_beds``: the truth horizons are planted weak events between two strong ones
#: (``seismic_volume(thin_beds=True)``, 2 horizons or 1 where 2 do not fit)
VOLUME_CASES_THIN = {
    "VTB": ("thin-bed splits / pinch-outs between strong events, unfaulted, sigma 0.2",
            0.2, [], {"thin_beds": True}),
    "VTBL": ("thin beds, unfaulted, sigma 0.2, wavelet +-25 %", 0.2, [],
             {"thin_beds": True, "frequency_change": 0.25}),
    "VTBS": (("thin beds: slow splits whose larger share climbs into the strong event "
              "above, unfaulted, sigma 0.2"), 0.2, [], {"thin_beds": "slow"}),
    "VSM": ("smeared: normal 25 dip 0.5 zone 16 with a tip, damaged 0.4", 0.2,
            [_F(25, dip=0.5, width=16, tip=True, damage=0.4)]),
    "VSMT": (("thin beds + smeared reverse 18 dip 0.3 zone 12 with a tip + normal 12 dip "
             "0.7 zone 20 through"), 0.2,
             [_F(18, "reverse", dip=0.3, width=12, tip=True, damage=0.3),
              _F(12, dip=0.7, width=20)], {"thin_beds": True}),
    "VSRND": (("drawn per realisation: 1-2 smeared faults (zones 10-24, throws 10-35, "
               "tips at 70 %, damage 0-0.5), thin-bed truth at 50 %"), 0.2,
              _smeared_faults),
    # one full cycle inside the seed's patch (the held-out size of the mechanism)
    "VTBC": (("thin beds: long splits whose climbing branch rides one full cycle "
              "(0.9-1.1 periods) up into the strong event above, unfaulted, sigma 0.2"),
             0.2, [], {"thin_beds": "cycle"}),
    "VSMC": (("a through-going smeared zone (14-22 traces, damaged 0.8-0.95) whose throw "
              "is one period: the march comes out one cycle off"), 0.2, _cycle_zone),
}
ALL_VOLUME_CASES = {**VOLUME_CASES, **VOLUME_CASES_THIN}


def _rng_for(seed, case, i):
    key = zlib.crc32(f"{case}/{i}".encode())
    return np.random.default_rng([int(seed), key])


def _place_section_faults(recipes, n_traces, rng):
    """Fault objects at drawn positions (spread across the middle of the section)."""
    k = len(recipes)
    if not k:
        return []
    edges = np.linspace(0.3 * n_traces, 0.7 * n_traces, k + 1)
    order = rng.permutation(k)
    out = []
    for slot, r in zip(order, recipes):
        pos = float(rng.uniform(edges[slot], edges[slot + 1]))
        out.append(Fault(r["throw"], kind=r["kind"], dip=r["dip"], width=r["width"],
                         position=pos, growth=r.get("growth", 0.0),
                         damage=r.get("damage", 0.0)))
    return out


def _place_volume_faults(recipes, shape, rng):
    ni, nx = shape[:2]
    out = []
    for r in recipes:
        az = float(rng.uniform(0, 360))
        pos = (float(rng.uniform(0.35, 0.65) * ni), float(rng.uniform(0.35, 0.65) * nx))
        length = None
        if r.get("tip"):
            # half-length so that one tip lies inside, 15-30 traces from the centre
            length = float(rng.uniform(0.6, 0.9) * max(ni, nx))
            # shift the centre along strike so one tip is inside the volume
            a = np.deg2rad(az)
            off = length - float(rng.uniform(0.25, 0.4) * max(ni, nx))
            pos = (pos[0] - off * -np.sin(a), pos[1] - off * np.cos(a))
        out.append(Fault(r["throw"], kind=r["kind"], dip=r["dip"], width=r["width"],
                         position=pos, azimuth=az, length=length,
                         growth=r.get("growth", 0.0), damage=r.get("damage", 0.0)))
    return out


def section_case(name, seed, i, n_traces=240, n_samples=301):
    """One realisation: ``(SyntheticSection, faults)`` of case ``name``."""
    _, noise, recipes, *extra = SECTION_CASES[name]
    extra = dict(extra[0]) if extra else {}
    # "twin": the realisation of that case (same earth, wavelet, noise), changed only
    # by this case's generator options
    rng = _rng_for(seed, extra.pop("twin", name), i)
    if callable(recipes):
        noise, recipes, extra = recipes(rng)
    faults = _place_section_faults(recipes, n_traces, rng)
    shp = str(rng.choice(SHAPES))
    for nr in (4, 3):  # the strongest events: what a user would pick
        try:
            return seismic_section(n_traces, n_samples, shape=shp, n_reflectors=nr,
                                   noise=noise, seed=rng, reflectivity="layered",
                                   faults=faults, **extra)
        except HorizonError:
            continue
    raise RuntimeError(f"case {name} seed {seed}/{i}: no horizons fit")


def volume_case(name, seed, i, shape=(80, 80, 200)):
    """One realisation: a ``SyntheticVolume`` of case ``name``."""
    _, noise, recipes, *extra = ALL_VOLUME_CASES[name]
    extra = extra[0] if extra else {}
    rng = _rng_for(seed, name, i)
    if callable(recipes):
        noise, recipes, extra = recipes(rng)
    faults = _place_volume_faults(recipes, shape, rng)
    shp = str(rng.choice(SHAPES))
    for nr in ((2, 1) if extra.get("thin_beds") else (3, 2)):
        try:
            return seismic_volume(*shape, shape=shp, n_reflectors=nr, noise=noise, seed=rng,
                                  reflectivity="layered", faults=faults,
                                  amplitude_fold=6.0, dip=0.1, **extra)
        except HorizonError:
            continue
    raise RuntimeError(f"case {name} seed {seed}/{i}: no horizons fit")


def _near_fault(share, truth, radius=15):
    """Points within ``radius`` traces (Chebyshev) of a zone, a NaN truth or a step."""
    bad = ~np.isfinite(truth)
    for s in share:
        bad |= ~np.isfinite(s) | ((s > 1e-9) & (s < 1 - 1e-9))
        for ax in range(s.ndim):  # sharp planes: a step between neighbours
            d = np.abs(np.diff(np.nan_to_num(s), axis=ax)) > 0.5
            pad_lo = [(0, 0)] * s.ndim
            pad_hi = [(0, 0)] * s.ndim
            pad_lo[ax] = (1, 0)
            pad_hi[ax] = (0, 1)
            bad |= np.pad(d, pad_lo) | np.pad(d, pad_hi)
    from scipy.ndimage import binary_dilation

    return binary_dilation(bad, iterations=radius) if bad.any() else bad


def choose_seed(truth_all, share_all, n_samples, rng):
    """``(k, index)`` of a seed: a horizon with >= 50 % truth, its point >= 15 traces from
    faults, 12 samples from the top and bottom, inside 15-85 % of the extent."""
    nh = truth_all.shape[0]
    for k in rng.permutation(nh):
        h = truth_all[k]
        if np.isfinite(h).mean() < 0.5:
            continue
        ok = ~_near_fault(share_all[:, k] if share_all is not None and share_all.size
                          else np.zeros((0, *h.shape)), h)
        ok &= np.isfinite(h) & (h >= 12) & (h <= n_samples - 13)
        grids = np.meshgrid(*[np.arange(s) for s in h.shape], indexing="ij")
        for g, s in zip(grids, h.shape):
            ok &= (g >= 0.15 * s) & (g <= 0.85 * s)
        idx = np.argwhere(ok)
        if idx.size:
            return int(k), tuple(int(v) for v in idx[rng.integers(idx.shape[0])])
    return None


def _visible(sec):
    """The truth, NaN where the clean event is dimmer than half its median strength."""
    h = sec.horizons.copy()
    for k in range(h.shape[0]):
        ok = np.flatnonzero(np.isfinite(h[k]))
        a = np.abs(sec.clean[ok, np.clip(np.round(h[k, ok]).astype(int), 0,
                                          sec.n_samples - 1)])
        h[k, ok[a < 0.5 * np.median(a)]] = np.nan
    return h


def section_seed(name, seed, i, sec):
    """:func:`choose_seed` for realisation ``i`` of section case ``name``: ``(k, (j,))``
    or None. A twin case draws its seed like its twin; on faded lines (``fade``) the seed
    lies on a visible stretch, not inside (or within 15 traces of) a stretch dimmer than
    half the event's median, as a user would seed."""
    extra = SECTION_CASES[name][3] if len(SECTION_CASES[name]) > 3 else {}
    truth = _visible(sec) if extra.get("fade") else sec.horizons
    return choose_seed(truth, sec.fault_share, sec.n_samples,
                       _rng_for(seed, extra.get("twin", name) + "/seed", i))


def section_lines(seeds, cases, n):
    """Every dev section line with its chosen seed, the loop the section dev scripts share.

    Yields ``(seed, name, i, sec, k, j)`` for realisations ``0 .. n - 1`` of each case
    and seed, in that order: ``sec`` the generated section, ``k`` the seeded horizon,
    ``j`` the seed trace; realisations with no seedable horizon are skipped.
    """
    for s in seeds:
        for name in cases:
            for i in range(n):
                sec = section_case(name, s, i)
                ch = section_seed(name, s, i, sec)
                if ch is not None:
                    k, (j,) = ch
                    yield s, name, i, sec, k, j


def volume_lines(seeds, cases, n):
    """Every dev volume with its chosen seed: yields ``(seed, name, i, vol, k, (a, b))``
    like :func:`section_lines` (``(a, b)`` the seed's inline and crossline index)."""
    for s in seeds:
        for name in cases:
            for i in range(n):
                vol = volume_case(name, s, i)
                ch = choose_seed(vol.horizons, vol.fault_share, vol.data.shape[2],
                                 _rng_for(s, name + "/seed", i))
                if ch is not None:
                    yield s, name, i, vol, ch[0], ch[1]


def _score(truth, pick, flags):
    valid = np.isfinite(truth)
    err = np.abs(pick - truth)
    traced = valid & np.isfinite(pick)
    right = traced & (err <= 1.0)
    un = traced & (flags == 0)
    return {"n": int(valid.sum()), "right": int(right.sum()), "traced": int(traced.sum()),
            "unflagged": int(un.sum()), "unflagged_right": int((un & (err <= 1.0)).sum()),
            "flagged": int((traced & (flags != 0)).sum())}


def fault_sides(share):
    """The traces either side of one fault along a row: ``(a, b)``, the footwall trace
    next to the zone and the first hanging-wall trace past it, from the fault's share
    (n_along,) of the hanging wall (0 footwall, 1 hanging wall, between: the zone, NaN:
    no data); None when a side is missing or the row crosses the plane more than once."""
    s = np.asarray(share, float)
    fw = np.flatnonzero(np.isfinite(s) & (s <= 1e-9))
    hw = np.flatnonzero(np.isfinite(s) & (s >= 1 - 1e-9))
    if not fw.size or not hw.size:
        return None
    # one fault's share is monotonic along the row: footwall, zone, hanging wall
    if fw[-1] < hw[0]:
        return int(fw[-1]), int(hw[0])
    if hw[-1] < fw[0]:
        return int(fw[0]), int(hw[-1])
    return None


def _crossings(truth, share, throws, pick, flags):
    """Per fault crossed by this horizon row: (flagged, throw right within 1 sample)."""
    out = []
    for s, t in zip(share, throws):
        ab = fault_sides(s)
        if ab is None:
            continue
        a, b = ab
        true = truth[b] - truth[a]
        if not np.isfinite(true) or abs(np.nan_to_num(t[b])) < MIN_THROW:
            continue
        lo, hi = sorted((a, b))
        flagged = bool(np.any(flags[max(lo - 1, 0):hi + 2] != 0))
        implied = pick[b] - pick[a]
        out.append((flagged, bool(np.isfinite(implied) and abs(implied - true) <= 1.0)))
    return out


def run_sections(seed=0, n=2, cases=None, params=None, verbose=False):
    """Trace every section case ``n`` times; returns ``{case: totals}`` (also printed)."""
    cases = cases or list(SECTION_CASES)
    tot = {}
    t0 = time.perf_counter()
    for name in cases:
        acc = {"n": 0, "right": 0, "traced": 0, "unflagged": 0, "unflagged_right": 0,
               "flagged": 0, "cross": 0, "cross_flagged": 0, "cross_ok": 0, "runs": 0}
        for i in range(n):
            sec = section_case(name, seed, i)
            ch = section_seed(name, seed, i, sec)
            if ch is None:
                continue
            k, (j,) = ch
            truth = sec.horizons[k]
            da = sec.to_dataarray()
            c = horizon.trace_curve(da, {"xline": int(1000 + j), "twt": float(truth[j]) * 4.0},
                                    params=params)
            ds = c.to_dataset()
            pick = np.full(truth.shape, np.nan)
            flags = np.zeros(truth.shape, np.int64)
            ai = ds["along_index"].values.astype(int)
            pick[ai] = ds["across_index"].values
            flags[ai] = ds["flags"].values
            sc = _score(truth, pick, flags)
            cr = _crossings(truth, sec.fault_share[:, k], sec.fault_throws[:, k], pick, flags)
            for key, v in sc.items():
                acc[key] += v
            acc["cross"] += len(cr)
            acc["cross_flagged"] += sum(f for f, _ in cr)
            acc["cross_ok"] += sum(o for _, o in cr)
            acc["runs"] += 1
            if verbose:
                print(f"    {name} {i}: h{k} seed {j} P1 {sc['right'] / max(sc['n'], 1):.3f} "
                      f"wavelet {sec.wavelet.kind} {sec.wavelet.frequency:.0f} Hz "
                      f"{sec.wavelet.phase_deg:+.0f} deg crossings {cr}", flush=True)
        tot[name] = acc
    _print(tot, SECTION_CASES, "sections", seed, time.perf_counter() - t0, FAULTED_V1,
           crossings=True)
    return tot


def seeded_volume(name, seed, i, shape=(80, 80, 200)):
    """Volume case ``name`` (realisation ``i`` of ``seed``) with its benchmark seed:
    ``(vol, truth, (a, b), seed_point)`` (``seed_point`` the ``{"iline", "xline",
    "twt"}`` mapping ``trace_surface`` takes), or None where no horizon qualifies
    (:func:`choose_seed`)."""
    vol = volume_case(name, seed, i, shape)
    rng = _rng_for(seed, name + "/seed", i)
    ch = choose_seed(vol.horizons, vol.fault_share, vol.data.shape[2], rng)
    if ch is None:
        return None
    k, (a, b) = ch
    truth = vol.horizons[k]
    return vol, truth, (a, b), {"iline": 100 + a, "xline": 300 + b,
                                "twt": float(truth[a, b]) * 4.0}


def run_volumes(seed=0, n=1, cases=None, params=None, verbose=False, shape=(80, 80, 200)):
    """Trace every volume case ``n`` times with ``trace_surface``; ``{case: totals}``."""
    cases = cases or list(VOLUME_CASES)
    tot = {}
    t0 = time.perf_counter()
    for name in cases:
        acc = {"n": 0, "right": 0, "traced": 0, "unflagged": 0, "unflagged_right": 0,
               "flagged": 0, "runs": 0}
        for i in range(n):
            got = seeded_volume(name, seed, i, shape)
            if got is None:
                continue
            vol, truth, (a, b), point = got
            da = vol.to_dataarray()
            kw = {} if params is None else {"params": params}
            srf = horizon.trace_surface(da, point, workers=1, **kw)
            ds = srf.to_dataset()
            sc = _score(truth, ds["sample_index"].values, ds["flags"].values)
            for key, v in sc.items():
                acc[key] += v
            acc["runs"] += 1
            if verbose:
                print(f"    {name} {i}: h{k} seed {(a, b)} P1 {sc['right'] / max(sc['n'], 1):.3f}"
                      f" wavelet {vol.wavelet.kind} {vol.wavelet.frequency:.0f} Hz "
                      f"{vol.wavelet.phase_deg:+.0f} deg", flush=True)
        tot[name] = acc
    _print(tot, ALL_VOLUME_CASES, "volumes", seed, time.perf_counter() - t0,
           VOLUME_FAULTED_V1)
    return tot


def _print(tot, table, what, seed, el, v1, crossings=False):
    print(f"\nrealistic {what}, seed {seed} ({el:.0f} s)")
    head = "| case | description | runs | P1 | unflagged ok | flagged |"
    head += " crossings flagged | throw ok |" if crossings else ""
    print(head)
    print("|" + "---|" * (head.count("|") - 1))
    allf = {k: 0 for k in next(iter(tot.values()))} if tot else {}
    for name, a in tot.items():
        for k in allf:
            allf[k] += a[k]
        print(_row(name, table[name][0], a, crossings))
    groups = (("faulted", "the first faulted cases: " + ", ".join(v1),
               [nm for nm in tot if nm in v1]),
              ("faulted+", "every faulted case run", [nm for nm in tot if table[nm][2]]))
    for label, desc, names in groups:
        if names:
            af = {k: sum(tot[nm][k] for nm in names) for k in allf}
            print(_row(label, desc, af, crossings))


def _row(name, desc, a, crossings):
    r = (f"| {name} | {desc} | {a['runs']} | {a['right'] / max(a['n'], 1):.3f} | "
         f"{a['unflagged_right'] / max(a['unflagged'], 1):.3f} | "
         f"{a['flagged'] / max(a['traced'], 1):.3f} |")
    if crossings:
        r += f" {a['cross_flagged']}/{a['cross']} | {a['cross_ok']}/{a['cross']} |"
    return r


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("what", choices=["sections", "volumes"])
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--n", type=int, default=None, help="realisations per case")
    ap.add_argument("--cases", default=None, help="comma-separated case names")
    ap.add_argument("--verbose", action="store_true")
    a = ap.parse_args(argv)
    cases = a.cases.split(",") if a.cases else None
    if a.what == "sections":
        run_sections(a.seed, a.n or 3, cases, verbose=a.verbose)
    else:
        run_volumes(a.seed, a.n or 1, cases, verbose=a.verbose)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
