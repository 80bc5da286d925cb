"""Several horizons at once (``horizon.trace_surfaces``): accuracy, crossings, speed, and
interpreter-grid round trips through xtgeo.

Prints markdown tables. Not a test.

    python benchmarks/multi_horizon.py            # 2 volumes per case, 64 x 64 x 200
    python benchmarks/multi_horizon.py --quick    # 1 volume per case, 48 x 48 x 200
    python benchmarks/multi_horizon.py --json out.json
    python benchmarks/multi_horizon.py --dev --seed 5   # the tuning source only
    python benchmarks/multi_horizon.py --sources gen2,realtexture --cases plain,faulted

Sources, side by side (the joint step's defaults were set on ``horizon.synthetic``; the
other two are independent of it):

- ``synthetic``: :func:`horizon.synthetic.seismic_volume` (Ricker, folded / faulted);
- ``gen2``: the second generator (``benchmarks/datasets/gen2.py``: other wavelets,
  reflectivity from a log, folds and normal / reverse faults as displacement fields);
- ``realtexture``: the real F3 inline deformed by known folds and faults
  (``benchmarks/datasets/realtexture.py``; needs the shared F3 data, skipped without).

``--dev`` replaces them by the *development* (tuning) source, kept apart from the
held-out ones above: ``dev`` = the realistic mode of :mod:`horizon.synthetic`
(``reflectivity="layered"``, ``benchmarks/realistic_dev.volume_case``: plain = ``V0``,
faulted = ``VT20`` / ``VR12`` / ``VT2`` / ``VGD`` in turn, faults with tips, dipping
planes; ``--seed`` draws the realisations). Choose numbers there only.

Truths: realtexture's secondary truths are by default followed as one event along the
real section (:func:`tracked_truth`, ``--truth tracked``) and carried through the same
applied deformation as the base truth; ``--truth offset`` keeps realtexture's own (a
fixed offset from the base, snapped to the nearest extremum: they switch events where
the real isochron drifts, see ``--audit``). The data are identical in both modes.
``--audit`` prints the event switches of every truth (along realtexture's section, and
between neighbouring traces of every chosen truth against the clean data).

Cases: ``plain`` (noise sigma 0.2 of the peak amplitude), ``faulted`` (sigma 0.2) and
``faulted@0.3`` (sigma 0.3; synthetic: throw 12 samples instead of 10).

For each volume up to 5 true horizons (shallow to deep, at least 5 samples apart
everywhere, each defined on 80 % of the traces) are seeded on one trace, top first. Per horizon: P1 = fraction of the true positions traced
within 1 sample, for the horizons traced alone (``independent``) and after the joint
step (``joint``); crossings = (trace, neighbour pair) where the lower horizon is not
below the upper one. Guides: the top horizon traced from a damaged copy of its truth
(``trace_surface(volume, guide=...)``). Speed: ``trace_surfaces`` with 5 seeds against 5
``trace_surface`` calls, same process, after a warm-up.
"""

from __future__ import annotations

import argparse
import itertools
import json
import sys
import tempfile
import time
import warnings
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import horizon
from horizon import io

N_MAX = 5
#: plain (sigma 0.2), faulted (sigma 0.2), faulted with sigma 0.3 (synthetic: throw 12)
CASES = ("plain", "faulted", "faulted@0.3")


#: dev cases (``benchmarks/realistic_dev.VOLUME_CASES``) per benchmark case, in turn
DEV_CASES = {"plain": ("V0",), "faulted": ("VT20", "VR12", "VT2", "VGD"),
             "faulted@0.3": ("VRND",)}


def _dev_source(n: int, shape, seed: int):
    """The development source: realistic layered volumes (tuning only)."""
    from benchmarks import realistic_dev as RD

    def dev(case):
        names = DEV_CASES[case]
        for k in range(n):
            v = RD.volume_case(names[k % len(names)], seed, k, shape=shape)
            share = v.fault_share
            zone = (np.any((share > 1e-9) & (share < 1 - 1e-9), axis=0)
                    if share is not None and share.size else np.zeros(v.horizons.shape, bool))
            yield {"data": v.to_dataarray(), "horizons": v.horizons, "polarity": v.polarity,
                   "fault_zone": zone}

    return {"dev": dev}


def _sources(quick: bool, dev: bool = False, seed: int = 5, truth: str = "tracked"):
    n = 1 if quick else 2
    shape = (48, 48, 200) if quick else (64, 64, 200)
    if dev:
        return _dev_source(n, shape, seed)
    out = {}

    def synth(case):
        name, _, nz = case.partition("@")
        for k in range(n):
            fault = 0.0 if name == "plain" else (12.0 if nz else 10.0)
            v = horizon.synthetic.seismic_volume(
                shape[0], shape[1], 300, n_reflectors=5, noise=float(nz or 0.2),
                fault_throw=fault,
                shape=("folded", "sinusoidal")[k % 2], amplitude_fold=5, seed=40 + k)
            zone = np.zeros(v.horizons.shape, bool)
            if v.fault_iline is not None and fault:
                zone[:, v.fault_iline - 1: v.fault_iline + 1] = True
            yield {"data": v.to_dataarray(), "horizons": v.horizons, "polarity": v.polarity,
                   "fault_zone": zone}

    out["synthetic"] = synth
    try:
        from benchmarks.datasets import gen2

        def g2(case):
            for c in gen2.volumes(case, n, seed=11, shape=shape):
                yield {"data": c.to_dataarray(), "horizons": c.horizons,
                       "polarity": c.polarity, "fault_zone": c.fault_zone,
                       "clean": c.clean, "faults": c.faults, "withheld": c.withheld}

        out["gen2"] = g2
    except Exception as exc:  # noqa: BLE001 - an optional source
        print(f"(gen2 source not available: {exc})")
    try:
        from benchmarks.datasets import realtexture

        if Path(realtexture.DEFAULT_F3).exists():
            def rt(case):
                for c in _realtexture_volumes(case, n, 12, shape, truth):
                    yield {"data": c.to_dataarray(), "horizons": c.horizons,
                           "polarity": c.polarity, "fault_zone": c.fault_zone,
                           "clean": c.clean}

            out["realtexture"] = rt
        else:
            print(f"(realtexture source skipped: no data at {realtexture.DEFAULT_F3})")
    except Exception as exc:  # noqa: BLE001
        print(f"(realtexture source not available: {exc})")
    return out


def _generalise_sources(seed: int, n: int = 2, shape=(80, 80, 200)):
    """gen2 and realtexture volumes drawn exactly as ``benchmarks/generalise.py``
    draws its ``vol`` / ``volf`` cases at ``--seed seed`` (``--quick``: 2 volumes, 80 x
    80 x 200), so the several-horizon figures sit next to generalise's one-horizon
    figures on the same volumes (``--heldout-seed``)."""
    from types import SimpleNamespace

    from benchmarks import generalise as G
    from benchmarks.datasets import realtexture

    args = SimpleNamespace(f3=realtexture.DEFAULT_F3, volume_shape=shape)

    def make(src):
        def gen(case):
            gcase = "volf" if case.startswith("faulted") else "vol"
            from benchmarks.datasets import realtexture as RT

            # realtexture's secondary truths followed as one event (``--truth
            # tracked``, as in this benchmark's own draws); the data are the same
            key = str(RT.DEFAULT_F3)
            orig = RT._cached(RT.DEFAULT_F3)
            if src == "realtexture":
                _sec, hs, _pol = realtexture_truths(mode="tracked")
                RT._CACHE[key] = (orig[0], hs) + tuple(orig[2:])
            try:
                cases = list(G._make_cases(src, gcase, n, seed, args))
            finally:
                RT._CACHE[key] = orig
            for c in cases:
                yield {"data": c.to_dataarray(), "horizons": c.horizons,
                       "polarity": c.polarity, "fault_zone": c.fault_zone,
                       "clean": c.clean, "faults": c.faults if src == "gen2" else None,
                       "withheld": getattr(c, "withheld", None)}
        return gen

    return {"gen2": make("gen2"), "realtexture": make("realtexture")}


# ------------------------------------------------------------------ truths (audit, fix)
def _lag_ncc(a, b, c, half=4, search=3):
    """The lag (samples, sub-sample by a parabola) that best aligns trace ``b`` to
    trace ``a`` in a window of ``+-half`` samples around sample ``c`` of ``a``, and the
    normalised correlation there; searched over ``+-search`` samples."""
    n = a.size
    ci = round(float(c))
    w = np.arange(ci - half, ci + half + 1)
    if w[0] - search - 1 < 0 or w[-1] + search + 1 >= n:
        return np.nan, np.nan
    A = a[w] - a[w].mean()
    lags = np.arange(-search, search + 1)
    B = np.stack([b[w + L] for L in lags])
    B = B - B.mean(1, keepdims=True)
    cc = (B @ A) / (np.linalg.norm(A) * np.linalg.norm(B, axis=1) + 1e-12)
    k = int(np.argmax(cc))
    off = 0.0
    if 0 < k < lags.size - 1:
        den = cc[k - 1] - 2 * cc[k] + cc[k + 1]
        if den < 0:
            off = 0.5 * (cc[k - 1] - cc[k + 1]) / den
    return float(lags[k] + off), float(cc[k])


def section_switches(sec, h, period, max_gap=10):
    """Event switches of a truth along a 2-D section (trace-major ``sec``).

    Between consecutive defined traces ``a < b`` (adjacent, or across a gap of at most
    ``max_gap`` traces) the data's own step is the sum of the trace-to-trace lags of
    :func:`_lag_ncc` followed from ``h[a]``; the truth switched event where its step
    departs from the data's by more than half a period.

    Returns
    -------
    dict with ``pairs``, ``switches`` (adjacent traces), ``gaps``, ``gap_switches`` and
    ``where`` (the switching (a, b, truth step, data step)).
    """
    idx = np.flatnonzero(np.isfinite(h))
    out = {"pairs": 0, "switches": 0, "gaps": 0, "gap_switches": 0, "where": []}
    for a, b in itertools.pairwise(idx):
        if b - a - 1 > max_gap:
            continue
        cum, pos = 0.0, float(h[a])
        for t in range(a, b):
            lag, _ = _lag_ncc(sec[t], sec[t + 1], pos)
            if not np.isfinite(lag):
                break
            cum += lag
            pos += lag
        else:
            bad = abs(h[b] - h[a] - cum) > period / 2
            key = "pairs" if b == a + 1 else "gaps"
            out[key] += 1
            out["switches" if b == a + 1 else "gap_switches"] += int(bad)
            if bad:
                out["where"].append((int(a), int(b), round(float(h[b] - h[a]), 2),
                                     round(float(cum), 2)))
    return out


def tracked_truth(sec, h0, old, polarity, *, radius=1.5, accept=0.75, memory=7):
    """A secondary truth as one followable event of a real section.

    realtexture's secondary truths are the base truth ``h0`` plus a *fixed* offset,
    snapped to the nearest extremum within 1.5 samples: where the real isochron drifts
    by more than about a sample, the snap lands on another event (the other trough of
    a doublet, the next cycle), mostly across a gap. Here the event is followed trace
    by trace instead, both ways from the middle of the longest defined run of ``old``:
    the prediction is ``h0`` plus the median isochron of the last ``memory`` accepted
    traces, snapped to the nearest extremum of ``polarity`` within ``radius``, accepted
    within ``accept`` samples of the prediction, else NaN (the prediction is kept, so
    a gap is crossed on the isochron, never onto another event). (A prediction from the
    data's own trace-to-trace lags as well was tried: it wanders onto other events,
    2-3 switches per truth by :func:`section_switches`.)

    Parameters
    ----------
    sec : ndarray (n_traces, n_samples)
    h0 : ndarray (n_traces,)
        The base truth (samples); NaN points are bridged linearly.
    old : ndarray (n_traces,)
        The fixed-offset truth (its longest run's middle is the start).
    polarity : int

    Returns
    -------
    ndarray (n_traces,), NaN where the event is not followed.
    """
    from benchmarks.datasets.common import snap_to_extremum

    n = h0.size
    t = np.arange(n)
    f0 = np.isfinite(h0)
    ref = np.interp(t, t[f0], h0[f0])
    fin = np.isfinite(old)
    best, run = (0, 0, 0), 0
    for k in range(n):
        run = run + 1 if fin[k] else 0
        if run > best[0]:
            best = (run, k - run + 1, k)
    t0 = (best[1] + best[2]) // 2
    out = np.full(n, np.nan)
    out[t0] = old[t0]
    for step in (1, -1):
        hist = [old[t0] - ref[t0]]
        k = t0 + step
        while 0 <= k < n:
            pred = ref[k] + float(np.median(hist[-memory:]))
            s = float(snap_to_extremum(sec[k], np.array(pred), polarity, radius))
            if np.isfinite(s) and abs(s - pred) <= accept:
                out[k] = s
                hist.append(s - ref[k])
            k += step
    return out


def realtexture_truths(path=None, mode="tracked"):
    """The source section, its truths (index 0 the base) and polarities.

    ``mode="offset"``: realtexture's own (fixed offsets from the base, snapped);
    ``"tracked"``: the secondary truths re-derived by :func:`tracked_truth` (the base
    truth unchanged). Either is then carried through the same applied deformation.
    """
    from benchmarks.datasets import realtexture as RT

    sec, hs, pol, _xl0, _dt = RT._cached(path or RT.DEFAULT_F3)
    if mode == "offset":
        return sec, hs, pol
    new = [hs[0]] + [tracked_truth(sec, hs[0], hs[k], int(pol[k]))
                     for k in range(1, hs.shape[0])]
    return sec, np.array(new), pol


def _realtexture_volumes(case, n, seed, shape, mode):
    """``realtexture.volumes`` with the truths of ``mode``: the same draws and data
    (the window choice reads the base truth only, which both modes share), only the
    secondary truths differ."""
    from benchmarks.datasets import realtexture as RT

    key = str(RT.DEFAULT_F3)
    orig = RT._cached(RT.DEFAULT_F3)
    if mode != "offset":
        _sec, hs, _pol = realtexture_truths(mode=mode)
        RT._CACHE[key] = (orig[0], hs) + tuple(orig[2:])
    try:
        yield from RT.volumes(case, n, seed=seed, shape=shape)
    finally:
        RT._CACHE[key] = orig


def pair_switches(clean, h, polarity, zone, period):
    """Share of 4-neighbour pairs (both defined, outside the fault zone) where the truth
    steps by more than half a period away from the clean data's local lag
    (:func:`_lag_ncc`), and share of truth points where the clean sample has the wrong
    sign. Per horizon."""
    ni, nx, _ = clean.shape
    out = []
    for k in range(h.shape[0]):
        hk = h[k]
        bad = tot = 0
        for di, dj in ((1, 0), (0, 1)):
            a = np.isfinite(hk[:ni - di, :nx - dj]) & np.isfinite(hk[di:, dj:])
            if zone is not None:
                a &= ~zone[k][:ni - di, :nx - dj] & ~zone[k][di:, dj:]
            for i, j in zip(*np.nonzero(a)):
                lag, _ = _lag_ncc(clean[i, j], clean[i + di, j + dj], hk[i, j])
                if np.isfinite(lag):
                    tot += 1
                    bad += abs(hk[i + di, j + dj] - hk[i, j] - lag) > period[k] / 2
        f = np.isfinite(hk)
        ii, jj = np.nonzero(f)
        s = np.clip(np.round(hk[f]).astype(int), 0, clean.shape[2] - 1)
        wrong = float(np.mean(np.sign(clean[ii, jj, s]) != polarity[k])) if f.any() else 0.0
        out.append({"switch_share": float(bad / max(tot, 1)), "pairs": int(tot),
                    "wrong_sign": wrong})
    return out


#: A truth point's squeeze (source samples per output sample, ``common.source_stretch``)
#: beyond which the audit calls its event aliased: its frequencies times the squeeze
#: pass the 4 ms Nyquist (125 Hz) for gen2's high corners (44-99 Hz) from about 1.3-2.8
SQUEEZE_ALIASED = 2.0


def fault_states(faults, h):
    """Each fault's side at a truth map, from the generator's own displacement.

    Parameters
    ----------
    faults : list of :class:`benchmarks.datasets.common.Fault`
        In the order they were applied (the fold, applied first, moves no side).
    h : ndarray (n_il, n_xl)
        The final truth (output samples), NaN where undefined.

    Returns
    -------
    ndarray of int8, shape (n_faults, n_il, n_xl): 0 footwall, 1 hanging wall, 2 inside
    the ramp zone (0 < ramp < 1), 3 no truth; each at the truth's position right after
    that fault (the later faults undone).
    """
    from benchmarks.datasets.common import source_positions

    ni, nx = h.shape
    ii, jj = np.meshgrid(np.arange(ni, dtype=float), np.arange(nx, dtype=float),
                         indexing="ij")
    fin = np.isfinite(h)
    t = np.where(fin, h, 0.0)
    out = np.full((len(faults), ni, nx), 3, np.int8)
    for f, flt in enumerate(faults):
        r = flt.ramp(ii, jj, source_positions(faults[f + 1:], ii, jj, t))
        st = np.where(r <= 1e-9, 0, np.where(r >= 1 - 1e-9, 1, 2))
        out[f] = np.where(fin, st, 3)
    return out


def _unit_windows(vol, z, half):
    """Mean-free unit windows of ``+-half`` samples at ``round(z)`` per trace, (ni, nx,
    2 half + 1), and where they fit."""
    ns = vol.shape[2]
    c = np.round(np.where(np.isfinite(z), z, -1e6)).astype(np.int64)
    ok = (c - half >= 0) & (c + half < ns)
    idx = np.clip(c[..., None] + np.arange(-half, half + 1), 0, ns - 1)
    w = np.take_along_axis(vol, idx, axis=2).astype(float)
    w -= w.mean(axis=2, keepdims=True)
    w /= np.linalg.norm(w, axis=2, keepdims=True) + 1e-12
    return w, ok


def fault_block_audit(clean, h, polarity, faults, seed_ij, z=None, *, half=8, search=6):
    """Is a gen2 truth the seed's reflector in every fault block? Evidence per block.

    The blocks are the combinations of the faults' sides at the truth
    (:func:`fault_states`); a block with any fault's ramp zone in it is a zone. Per
    block: the clean window (``+-half`` samples) at the truth correlated with the
    seed's (median), the share of traces where that correlation peaks within 1 sample
    of the truth over lags ``+-search``, the share with the polarity's sign at the
    truth, the median squeeze (:func:`benchmarks.datasets.common.source_stretch`) and
    the share of points whose squeeze is >= :data:`SQUEEZE_ALIASED`; with the traced
    map ``z``: P1 and, of the wrong points, how many look more like the seed (by 0.1
    of correlation) at the traced position than at the truth, and the reverse.

    Returns
    -------
    list of dict, one per block (``"sides"``: tuple of 0/1/2 per fault; ``"seed"``:
    the seed's block).
    """
    from benchmarks.datasets.common import source_stretch

    ni, nx = h.shape
    st = fault_states(faults, h)
    code = np.zeros((ni, nx), np.int64)
    for f in range(st.shape[0]):
        code = code * 4 + st[f]
    ii, jj = np.meshgrid(np.arange(ni, dtype=float), np.arange(nx, dtype=float),
                         indexing="ij")
    fin = np.isfinite(h)
    squeeze = np.abs(source_stretch(faults, ii, jj, np.where(fin, h, 0.0)))
    wt, okt = _unit_windows(clean, h, half)
    ref = wt[seed_ij]
    ncc = wt @ ref
    best = np.full((ni, nx), -np.inf)
    at = np.zeros((ni, nx))
    for lag in range(-search, search + 1):
        w, ok = _unit_windows(clean, h + lag, half)
        c = np.where(ok, w @ ref, -np.inf)
        at = np.where(c > best, lag, at)
        best = np.maximum(best, c)
    s_idx = np.clip(np.round(np.where(fin, h, 0)).astype(int), 0, clean.shape[2] - 1)
    sign = np.sign(np.take_along_axis(clean, s_idx[..., None], 2)[..., 0]) == polarity
    if z is not None:
        with np.errstate(invalid="ignore"):
            right = fin & (np.abs(z - h) <= 1)
            wrong = fin & ~right
        wz, okz = _unit_windows(clean, z, half)
        nz = wz @ ref
    rows = []
    for code_k in np.unique(code[fin]):
        m = fin & (code == code_k) & okt
        if not m.any():
            continue
        sides = tuple(int(x) for x in st[:, m][:, 0])
        row = {"sides": sides, "seed": bool(code[seed_ij] == code_k), "n": int(m.sum()),
               "ncc": float(np.median(ncc[m])),
               "peak_within_1": float(np.mean(np.abs(at[m]) <= 1)),
               "right_sign": float(np.mean(sign[m])),
               "squeeze": float(np.median(squeeze[m])),
               "aliased": float(np.mean(squeeze[m] >= SQUEEZE_ALIASED))}
        if z is not None:
            w = m & wrong & okz
            row.update(p1=float(np.mean(right[m])), wrong=int((m & wrong).sum()),
                       traced_likes_seed=int(np.sum(w & (nz > ncc + 0.1))),
                       truth_likes_seed=int(np.sum(w & (ncc > nz + 0.1))))
        rows.append(row)
    return rows


#: Least separation (samples) of the chosen truths, and whether it is measured outside
#: the fault zones (dilated by 2 traces) only: realtexture's secondary truths are the
#: neighbouring cycles of its base one (3.5-4.4 samples apart) and its smeared fault
#: zones bring them within 0.5 sample, so 5 samples everywhere keeps one of them
#: (``--min-sep``, ``--sep-outside-zones``)
MIN_SEP = 5.0
SEP_OUTSIDE_ZONES = False


def _choose(h, pol, ni, nx, zone=None, withheld=None):
    """(horizon indices top first, seed trace) for up to N_MAX separated horizons; the
    seed trace is the one nearest the centre that is at least 6 traces from any fault
    zone (where the truth itself is smeared). ``withheld`` (like ``h``; ``Case.withheld``):
    the positions of points withheld as unshowable, NaN elsewhere; the horizons are
    chosen on the truth with them put back (coverage, separation, order), so that rule
    changes what is scored, not the set; the seed trace needs scored truth."""
    seed_h = h
    if withheld is not None:
        h = np.where(np.isfinite(withheld), withheld, h)
    away = np.ones((ni, nx), bool)
    if SEP_OUTSIDE_ZONES and zone is not None and np.any(zone):
        from scipy.ndimage import binary_dilation

        away = ~binary_dilation(np.any(zone, axis=0), iterations=2)
    med = [np.nanmedian(x) if np.isfinite(x).any() else np.inf for x in h]
    order = [k for k in np.argsort(med) if np.isfinite(med[k])]
    # a seed trace near the centre where every horizon is defined
    ii, jj = np.meshgrid(np.arange(ni), np.arange(nx), indexing="ij")
    dist = np.hypot(ii - ni / 2, jj - nx / 2)
    chosen = []
    for k in order:
        cand = chosen + [k]
        ok = np.all([np.isfinite(h[c]) for c in cand], axis=0)
        with np.errstate(invalid="ignore"):
            dz = np.where(away, np.diff(h[cand], axis=0), np.nan) if len(cand) > 1 else None
            sep = np.nanmin(dz) if dz is not None and np.isfinite(dz).any() else np.inf
        if ok.sum() < 0.8 * ni * nx or sep < MIN_SEP:
            continue
        chosen = cand
        if len(chosen) == N_MAX:
            break
    ok = np.all([np.isfinite(seed_h[c]) for c in chosen], axis=0)
    if zone is not None and np.any(zone):
        from scipy.ndimage import distance_transform_edt

        far = distance_transform_edt(~np.any(zone, axis=0)) >= 6
        if (ok & far).any():
            ok &= far
    d = np.where(ok, dist, np.inf)
    i0, j0 = np.unravel_index(np.argmin(d), d.shape)
    return chosen, (int(i0), int(j0))


def _p1(est, true):
    m = np.isfinite(true)
    return float(np.mean(np.abs(est[m] - true[m]) <= 1.0)) if m.any() else float("nan")


def _truth_reflector(true, seed_ij, step=1.5):
    """The part of a truth map connected to its seed point by inline / xline steps of
    at most ``step`` samples (across a gap of the truth: between the values of the
    nearest defined points on either side): one continuous reflector. (A truth that is a fixed offset from
    another, snapped to the nearest extremum -- realtexture's secondary horizons -- can
    jump between events where its own event drifts away; a tracer follows the event.)
    Meaningful for unfaulted cases only (a fault steps the truth too)."""
    from horizon.multi_joint import _fill_nearest, continuous_region

    t = np.asarray(true, float)
    return continuous_region(_fill_nearest(t), step, seed_ij) & np.isfinite(t)


def run_case(item, params, do_audit=False, opts=None):
    da, h, pol = item["data"], item["horizons"], item["polarity"]
    ni, nx = da.shape[:2]
    ks, (i0, j0) = _choose(h, pol, ni, nx, item.get("fault_zone"), item.get("withheld"))
    seeds = [(i0, j0, float(h[k, i0, j0])) for k in ks]
    events = ["peak" if pol[k] > 0 else "trough" for k in ks]
    # a volume of another dtype / layout compiles new kernel signatures: not timed
    horizon.trace_surface(da, seeds[0], params=params, event=events[0], workers=2)
    t, c = time.perf_counter(), time.process_time()
    res = horizon.trace_surfaces(da, seeds, params=params, event=events, workers=2,
                                 **(opts or {}))
    t_multi, c_multi = time.perf_counter() - t, time.process_time() - c
    t, c = time.perf_counter(), time.process_time()
    for s, e in zip(seeds, events):
        horizon.trace_surface(da, s, params=params, event=e, workers=2)
    t_single, c_single = time.perf_counter() - t, time.process_time() - c
    z = res.sample_index
    zi = np.stack([s.sample_index for s in res.independent])
    with np.errstate(invalid="ignore"):
        cross_i = int(np.sum(np.diff(zi, axis=0) <= 0))
    # a guide: the top horizon's truth with 0.5-sample noise, a patch one period off
    # (the data disagree there) and the last quarter of the ilines missing (to extend)
    k0 = ks[0]
    rng = np.random.default_rng(7)
    period = res.surfaces[0].period
    gd = h[k0] + rng.normal(0, 0.5, h[k0].shape)
    a, b = ni // 6, nx // 2
    patch = (slice(a, a + ni // 6), slice(b, b + nx // 5))
    gd[patch] += period
    gd[3 * ni // 4:] = np.nan
    twt = np.asarray(da["twt"].values, float)
    guide = da.isel(twt=0, drop=True).copy(data=np.interp(gd, np.arange(twt.size), twt)
                                           * np.where(np.isfinite(gd), 1, np.nan))
    t = time.perf_counter()
    gs = horizon.trace_surface(da, guide=guide.rename("twt"), params=params,
                               event=events[0], workers=2)
    t_guide = time.perf_counter() - t
    in_patch = np.zeros((ni, nx), bool)
    in_patch[patch] = True
    from horizon._names import FLAG_GUIDE_DISAGREE

    flag32 = (gs.flags & FLAG_GUIDE_DISAGREE) != 0
    guide_row = {
        "p1_unguided": _p1(zi[0], h[k0]), "p1_guided": _p1(gs.sample_index, h[k0]),
        "p1_guided_extension": _p1(gs.sample_index[3 * ni // 4:], h[k0][3 * ni // 4:]),
        "flag32_in_wrong_patch": float(flag32[in_patch].mean()),
        "flag32_elsewhere": float(flag32[~in_patch].mean()), "seconds": t_guide,
    }
    reach = [_truth_reflector(h[k], (i0, j0)) for k in ks]
    audit = blocks = None
    if do_audit and item.get("clean") is not None:
        clean = np.asarray(item["clean"], float)
        audit = pair_switches(clean, h[ks], pol[ks],
                              None if item.get("fault_zone") is None else
                              item["fault_zone"][ks], [s.period for s in res.surfaces])
        if item.get("faults"):
            from benchmarks.datasets.common import Fault

            flts = [Fault.from_describe(f) for f in item["faults"]]
            blocks = [fault_block_audit(clean, h[k], int(pol[k]), flts, (i0, j0), z[r])
                      for r, k in enumerate(ks)]
    return {
        "audit": audit,
        "blocks": blocks,
        "guide": guide_row,
        "n": len(ks),
        # share of each truth on the seed's continuous reflector, and P1 there
        "truth_reflector": [float(r_.sum() / max(np.isfinite(h[k]).sum(), 1))
                            for r_, k in zip(reach, ks)],
        "p1_joint_reflector": [_p1(np.where(r_, z[r], np.nan), np.where(r_, h[k], np.nan))
                               for r, (r_, k) in enumerate(zip(reach, ks))],
        "p1_independent": [_p1(zi[r], h[k]) for r, k in enumerate(ks)],
        "p1_joint": [_p1(z[r], h[k]) for r, k in enumerate(ks)],
        "crossings_independent": cross_i,
        "crossings": res.crossings(),
        "repicked": [a + b for a, b in zip(res.info["repicked"], res.info.get(
            "voted", [0] * len(ks)))],
        "filled": [a + b for a, b in zip(res.info["filled"], res.info.get(
            "vote_filled", [0] * len(ks)))],
        "c_multi": c_multi, "c_single": c_single, "t_joint": res.info["seconds_joint"],
        "removed": res.info["removed_for_order"],
        # points the fault-block re-pick moved (horizon.multi_faults), per horizon
        "fault_moved": res.info.get("fault_moved", [0] * len(ks)),
        "throw_moved": res.info.get("throw_moved", [0] * len(ks)),
        "t_multi": t_multi, "t_single": t_single, "res": res,
    }


def round_trips(res, da) -> dict:
    """Max |difference| (ms) and mask equality, every format, every horizon."""
    out = {}
    ds = res.to_dataset()
    with tempfile.TemporaryDirectory() as d:
        for fmt, suf in (("irap_binary", ".gri"), ("irap_ascii", ".fgr"),
                         ("zmap_ascii", ".zmap"), ("points", ".txt"), ("store", ".nc")):
            worst, same, n_ref, n_back = 0.0, True, 0, 0
            for name in ds["horizon"].values:
                p = Path(d) / f"{name}{suf}"
                with warnings.catch_warnings():
                    warnings.simplefilter("ignore")
                    io.export_surface(ds, p, format=fmt, horizon=str(name))
                    back = io.open_surface(p, da, horizon=str(name),
                                           resample=(fmt == "zmap_ascii"))
                ref = ds["twt"].sel(horizon=name).values
                got = back.values
                n_ref += int(np.isfinite(ref).sum())
                n_back += int((np.isfinite(got) & np.isfinite(ref)).sum())
                if fmt == "zmap_ascii":  # resampled when the grid is rotated
                    m = np.isfinite(got) & np.isfinite(ref)
                    same &= not bool(np.any(np.isfinite(got) & np.isnan(ref)))
                else:
                    same &= bool(np.array_equal(np.isnan(got), np.isnan(ref)))
                    m = np.isfinite(ref)
                if m.any():
                    worst = max(worst, float(np.nanmax(np.abs(got[m] - ref[m]))))
            out[fmt] = {"max_abs_ms": worst, "mask_equal": same,
                        "traces_back": n_back / max(n_ref, 1)}
    return out


def print_audit(rows, srcs) -> None:
    """The truth audit: realtexture's section (both truth definitions) and every chosen
    truth of the run between neighbouring traces."""
    if "realtexture" in srcs:
        print("\n## Truth audit: realtexture's source section (F3 inline 362), event "
              "switches per truth (adjacent traces / across gaps <= 10 traces; a switch: "
              "the truth's step departs from the data's own by > P/2, P = 4.3 samples)\n")
        print("| truth | defined (offset) | switches (offset) | defined (tracked) | "
              "switches (tracked) | agree within 0.5 where both |")
        print("|---|---|---|---|---|---|")
        sec, old, pol = realtexture_truths(mode="offset")
        _, new, _ = realtexture_truths(mode="tracked")
        for k in range(old.shape[0]):
            a, b = section_switches(sec, old[k], 4.3), section_switches(sec, new[k], 4.3)
            both = np.isfinite(old[k]) & np.isfinite(new[k])
            agree = float(np.mean(np.abs(old[k][both] - new[k][both]) < 0.5))
            print(f"| h{k} ({'peak' if pol[k] > 0 else 'trough'}) | "
                  f"{np.isfinite(old[k]).mean():.3f} | {a['switches']} / {a['pairs']}, "
                  f"{a['gap_switches']} / {a['gaps']} | {np.isfinite(new[k]).mean():.3f} | "
                  f"{b['switches']} / {b['pairs']}, {b['gap_switches']} / {b['gaps']} | "
                  f"{agree:.3f} |")
    print("\n## Truth audit per volume: share of neighbour pairs (outside fault zones) where "
          "the truth steps > P/2 away from the clean data's lag; wrong-sign share\n")
    print("| source | case | vol | switch share per horizon | wrong sign |")
    print("|---|---|---|---|---|")
    for r in rows:
        if r.get("audit"):
            print(f"| {r['source']} | {r['case']} | #{r['k']} | "
                  f"{[round(a['switch_share'], 4) for a in r['audit']]} | "
                  f"{[round(a['wrong_sign'], 3) for a in r['audit']]} |")
    print_block_audit(rows)


def print_block_audit(rows) -> None:
    """The fault-block audit's table (gen2 rows with ``blocks``) and its totals."""
    if not any(r.get("blocks") for r in rows):
        return
    print("\n## Truth audit per fault block (gen2, clean data; sides per fault: 0 "
          "footwall, 1 hanging wall, 2 ramp zone; ncc: the clean +-8-sample window at "
          "the truth against the seed's; squeeze: source samples per output sample at "
          f"the truth, aliased >= {SQUEEZE_ALIASED})\n")
    print("| source | case | vol | horizon | sides | traces | ncc | peak within 1 | "
          "right sign | squeeze | aliased | P1 | wrong | traced looks like the seed | "
          "truth looks like the seed |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|")
    tot = {}
    for r in rows:
        for k, blocks in enumerate(r.get("blocks") or []):
            for b in blocks:
                kind = ("seed" if b["seed"] else "zone" if 2 in b["sides"] else "far")
                print(f"| {r['source']} | {r['case']} | #{r['k']} | h{k} | "
                      f"{''.join(map(str, b['sides']))}{' (seed)' if b['seed'] else ''} | "
                      f"{b['n']} | {b['ncc']:.2f} | {b['peak_within_1']:.2f} | "
                      f"{b['right_sign']:.2f} | {b['squeeze']:.2f} | {b['aliased']:.2f} | "
                      f"{b.get('p1', np.nan):.3f} | {b.get('wrong', 0)} | "
                      f"{b.get('traced_likes_seed', 0)} | {b.get('truth_likes_seed', 0)} |")
                t = tot.setdefault(kind, [0, 0, 0, 0])
                t[0] += b["n"]
                t[1] += b.get("wrong", 0)
                t[2] += b.get("traced_likes_seed", 0)
                t[3] += round(b["aliased"] * b["n"])
    print("\n| blocks | traces | wrong | traced looks like the seed | aliased truth |")
    print("|---|---|---|---|---|")
    for kind, (n, w, tl, al) in tot.items():
        print(f"| {kind} | {n} | {w} | {tl} | {al} |")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--json", metavar="FILE")
    ap.add_argument("--dev", action="store_true",
                    help="the development (tuning) source instead of the held-out ones")
    ap.add_argument("--seed", type=int, default=5, help="--dev: realisations' seed")
    ap.add_argument("--sources", help="comma-separated subset of the sources")
    ap.add_argument("--cases", help="comma-separated subset of " + ",".join(CASES))
    ap.add_argument("--truth", choices=("tracked", "offset"), default="tracked",
                    help="realtexture's secondary truths: followed as one event of the "
                         "real section (default) or realtexture's fixed offsets from the "
                         "base, snapped (the definition before the audit)")
    ap.add_argument("--audit", action="store_true",
                    help="audit the truths: event switches along realtexture's section "
                         "and between neighbouring traces of every chosen truth")
    ap.add_argument("--min-sep", type=float, default=MIN_SEP,
                    help="least separation of the chosen truths (samples)")
    ap.add_argument("--sep-outside-zones", action="store_true",
                    help="measure that separation outside the fault zones only")
    ap.add_argument("--heldout-seed", type=int, default=None,
                    help="gen2 / realtexture volumes as benchmarks/generalise.py --quick "
                         "--seed S draws its vol / volf cases (default: this benchmark's "
                         "own draws, gen2 seed 11, realtexture seed 12)")
    ap.add_argument("--seed-stack", type=int, default=None,
                    help="trace_surfaces(seed_stack=N) (default: the library's)")
    args = ap.parse_args(argv)
    opts = {} if args.seed_stack is None else {"seed_stack": args.seed_stack}
    globals().update(MIN_SEP=float(args.min_sep),
                     SEP_OUTSIDE_ZONES=bool(args.sep_outside_zones))
    srcs = (_generalise_sources(args.heldout_seed) if args.heldout_seed is not None
            else _sources(args.quick, args.dev, args.seed, args.truth))
    if args.sources:
        keep = args.sources.split(",")
        srcs = {k: v for k, v in srcs.items() if k in keep}
    cases = tuple(args.cases.split(",")) if args.cases else CASES
    # warm-up: compile the kernels outside the timings
    w = horizon.synthetic.seismic_volume(16, 16, 120, n_reflectors=2, seed=0)
    horizon.trace_surfaces(w.data, [(8, 8, float(w.horizons[r, 8, 8])) for r in range(2)])
    rows = []
    first_trip = {}
    for src, gen in srcs.items():
        for case in cases:
            params = horizon.TraceParams.seismic(max_jump=0 if case == "plain" else 16)
            for k, item in enumerate(gen(case)):
                r = run_case(item, params, args.audit, opts)
                if not first_trip and item["data"].coords.get("cdp_x") is not None:
                    first_trip = round_trips(r["res"], item["data"])
                r.pop("res")
                r.update(source=src, case=case, k=k)
                rows.append(r)
                print(f"{src:<11} {case:<8} #{k}: P1 indep "
                      f"{[round(x, 3) for x in r['p1_independent']]} -> joint "
                      f"{[round(x, 3) for x in r['p1_joint']]}; crossings "
                      f"{r['crossings_independent']} -> {r['crossings']}; "
                      f"{r['t_multi']:.1f}s vs {r['t_single']:.1f}s; fault blocks moved "
                      f"{r['fault_moved']}; set throws moved {r['throw_moved']}",
                      flush=True)
    print("\n## Multi-horizon accuracy (P1 per horizon, top first; min over the set)\n")
    print("| source | case | vols | horizons | P1 alone (min / mean) | P1 joint (min / mean) "
          "| crossings alone | crossings joint | re-picked | filled | removed |")
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    for src in srcs:
        for case in cases:
            rs = [r for r in rows if r["source"] == src and r["case"] == case]
            if not rs:
                continue
            pa = np.concatenate([r["p1_independent"] for r in rs])
            pj = np.concatenate([r["p1_joint"] for r in rs])
            print(f"| {src} | {case} | {len(rs)} | {sum(r['n'] for r in rs)} | "
                  f"{pa.min():.3f} / {pa.mean():.3f} | {pj.min():.3f} / {pj.mean():.3f} | "
                  f"{sum(r['crossings_independent'] for r in rs)} | "
                  f"{sum(r['crossings'] for r in rs)} | "
                  f"{sum(sum(r['repicked']) for r in rs)} | {sum(sum(r['filled']) for r in rs)} "
                  f"| {sum(sum(r['removed']) for r in rs)} |")
    if args.audit:
        print_audit(rows, srcs)
    print("\n## Unfaulted truths on one reflector (share of each truth connected to its "
          "seed point by steps <= 1.5 samples, and P1 joint there; per horizon, top first)\n")
    print("| source | case | vol | truth on the seed's reflector | P1 joint there |")
    print("|---|---|---|---|---|")
    for r in rows:
        if r["case"] == "plain":
            print(f"| {r['source']} | plain | #{r['k']} | "
                  f"{[round(x, 3) for x in r['truth_reflector']]} | "
                  f"{[round(x, 3) for x in r['p1_joint_reflector']]} |")
    print("\n## Guides (top horizon; guide = truth + 0.5-sample noise, one patch a period "
          "off, last quarter of the ilines missing)\n")
    print("| source | case | P1 unguided | P1 guided | P1 guided, past the guide | "
          "flag 512 in the wrong patch | flag 512 elsewhere |")
    print("|---|---|---|---|---|---|---|")
    for src in srcs:
        for case in cases:
            gs = [r["guide"] for r in rows if r["source"] == src and r["case"] == case]
            if not gs:
                continue

            def m(key, gs=gs):
                return float(np.mean([g[key] for g in gs]))

            print(f"| {src} | {case} | {m('p1_unguided'):.3f} | {m('p1_guided'):.3f} | "
                  f"{m('p1_guided_extension'):.3f} | {m('flag32_in_wrong_patch'):.2f} | "
                  f"{m('flag32_elsewhere'):.3f} |")
    tm = sum(r["t_multi"] for r in rows)
    ts = sum(r["t_single"] for r in rows)
    cm = sum(r["c_multi"] for r in rows)
    cs = sum(r["c_single"] for r in rows)
    tj = sum(r["t_joint"] for r in rows)
    print(f"\n## Speed\n\ntrace_surfaces (all seeds) {tm:.1f} s vs one trace_surface per seed "
          f"{ts:.1f} s: ratio {tm / ts:.2f} wall, {cm / cs:.2f} CPU ({cm:.1f} vs {cs:.1f} s); "
          f"joint step {tj:.1f} s (over {len(rows)} volumes, "
          f"{sum(r['n'] for r in rows)} horizons)")
    print("\n## Round trips (synthetic, rotated 30 deg, every horizon of the first set)\n")
    print("| format | max abs difference (ms) | masks equal | traced points back |")
    print("|---|---|---|---|")
    for fmt, v in first_trip.items():
        note = (" (ZMAP has no rotation: resampled onto an unrotated grid and back, two "
                "bilinear interpolations; compared where defined)"
                if fmt == "zmap_ascii" else "")
        mask = ("no masked trace filled" if fmt == "zmap_ascii" and v["mask_equal"] else
                "yes" if v["mask_equal"] else "no")
        print(f"| {fmt} | {v['max_abs_ms']:.2e}{note} | {mask} | "
              f"{v['traces_back']:.1%} |")
    if args.json:
        Path(args.json).write_text(json.dumps({"rows": rows, "round_trips": first_trip,
                                               "t_multi": tm, "t_single": ts}, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
