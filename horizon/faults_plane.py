"""The fault consensus's second view: the plane-parallel windows, and scale-free margins.

Both are off by default; :func:`horizon.faults._decide` consults them through the
knobs here (:data:`PLANE`, :data:`MARGIN_MODE`), read at call time, so setting
``horizon.faults_plane.PLANE = "sum"`` switches them on.

* *The plane-parallel view* (:func:`_plane_view`): the fault plane is located from the
  discontinuity of the events over a tall window (:func:`_locate_plane`: a pinch-out or
  a noise burst breaks one event, a fault all of them), the throw is read from windows
  at equal distance either side of it (:func:`horizon._kernels_faults.plane_scores`: no
  window straddles a dipping plane). It is summed into the tall-window consensus
  (``PLANE = "sum"``), or arbitrates between the march and the consensus
  (``"arbiter"``); with :data:`PLANE_VETO` it keeps the march's crossing where it sides
  with the march against the consensus (:func:`_plane_overrides`).
* *Scale-free margins* (:func:`_rel_margin`, ``MARGIN_MODE`` "votes" or "t"): how sure a
  vote is, from the agreement of the far traces (each an independent view of the
  throw) instead of the lead of a mean correlation, which depends on the noise, the
  reflector density and the wavelet.

Measured (P1 of the faulted cases): faults_dev.py noise 0.2 n 2 (192 horizons): off
0.911, sum 0.931, sum with PLANE_SURE 0.1 0.937, arbiter 0.933; realistic_dev.py
sections n 6 (48 horizons each), seeds 0 / 1 / 2: off 0.733 / 0.783 / 0.758, sum 0.730 /
0.766 / -, sum with PLANE_SURE 0.05 0.737 / 0.785 / -, 0.1 0.746 / 0.800 / 0.763,
arbiter 0.738 / 0.775 / -. In isolation, with the near side from the truth
(benchmarks/fault_views.py --set dev), the plane view picks the right cycle more often
than the tall windows at noise 0.2 (0.95 against 0.83) but not at 0.5 (0.57 against
0.80: the plane is not found in the noise) -- hence only where its margin is clear. On
the dev sets "sum" (with PLANE_SURE 0.1 and PLANE_VETO) is the best (faults_dev.py
0.943); held out (benchmarks/generalise.py --quick, seeds 0 and 1) it lifts the faulted
gen2 / realtexture sections by up to 0.05 but two unfaulted gen2 sections of seed 0
(sec02) take a false jump (P1 0.916 -> 0.833), a mechanism the dev sets do not show
(realistic_dev.py U02: P1 0.995-1.0 in every mode). The default stays "off" (the old
behaviour) until a dev case reproduces it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .sectionsolve import best_two

#: How the plane-parallel view (:func:`_plane_view`) joins the decision of
#: :func:`horizon.faults._decide`: "off" (not used), "sum" (where its own margin is at
#: least :data:`PLANE_SURE`, its score is averaged with the tall-window consensus),
#: "arbiter" (it settles which of the march's and the consensus's throws is followed
#: when they disagree). The default stays "off" (measured: see the module docstring).
PLANE = "off"
#: Rows (offsets from the near trend, samples) and half height of the discontinuity map
PLANE_ROWS = np.arange(-60, 61, 3, dtype=np.float64)
PLANE_HALF = 8
#: Gap (traces) of the pairs of the discontinuity map: a zone over which the throw ramps
#: in is continuous trace to trace (a few samples of shift each), not over this gap
PLANE_GAP = 8
#: Lags (samples) the continuity test absorbs: the reflectors' dip against the trend
PLANE_LAG = 2
#: Dips of the plane tried (steps along per sample down)
PLANE_DIPS = np.linspace(-1.0, 1.0, 41)
#: Least mean excess discontinuity along the plane (over the median of its rows) for a
#: plane to be found
PLANE_MIN = 0.15
#: Plane-parallel windows: half height, rows, distances from the plane (steps)
PP_HALF = 8
PP_ROWS = np.arange(-56, 57, 8, dtype=np.float64)
PP_DISTS = np.arange(2.0, 15.0)
PP_POWER = 2.0
#: PLANE = "sum": least margin of the plane-parallel view to be summed in (see PLANE)
PLANE_SURE = 0.1
#: The march's crossing stands (flagged split) when the plane-parallel view agrees with
#: it against the tall-window consensus: the tall windows can be swayed by a pinch-out
#: or coherent noise in an unfaulted section and retrace onto another reflector (seen
#: on gen2 sections); the plane view, whose windows are short and many, then sides with
#: the march (realistic_dev.py faulted cases, seeds 0 / 1 / 2: 0.747 / 0.804 / 0.762
#: with, 0.746 / 0.800 / 0.763 without)
PLANE_VETO = True
#: PLANE = "arbiter": when the tall-window consensus and the march disagree, the
#: consensus's throw is followed when the plane-parallel view prefers it by this much
#: (realistic_dev.py seed 0: 0.0 / 0.02 / 0.05 -> P1 0.732 / 0.738 / 0.724)
ARB_MARGIN = 0.02
#: Lead the plane-parallel throw needs over the march's own throw to replace the march's
#: crossing (its scores are means over short windows: smaller leads than the tall ones)
PLANE_MARCH_MARGIN = 0.1
#: Least margin of the summed score (PLANE = "sum") not to be split
PLANE_LONG_MARGIN = 0.1
#: How sure a vote is: "abs" (the lead of the best lag's mean correlation over the
#: other candidate, compared with the fixed SHORT_ / LONG_ / MARCH_MARGIN and
#: ``TraceParams.fault_split_margin``), or a scale-free margin from the agreement of
#: the far traces (each one an independent view of the throw, see :func:`_rel_margin`):
#: "votes" (2 x the weighted share of far traces whose own score prefers the best lag,
#: minus 1: 0 a tie, 1 all agree) or "t" (the weighted mean of the per-trace leads over
#: its standard error). The same statistic then replaces every fixed threshold:
#: REL_SURE for the 0.1 ones (settle, override), REL_SPLIT for the split flag.
MARGIN_MODE = "abs"
REL_SURE = {"votes": 0.6, "t": 4.0}
REL_SPLIT = {"votes": 0.2, "t": 1.5}


def _rel_margin(per, far_steps, ka, span, power, La, Lb, max_lag, mode):
    """Scale-free margin of lag ``La`` over lag ``Lb`` from the far traces' own scores.

    Each far trace (row of ``per``, its mean over near traces and window heights) is a
    view of the throw; the absolute lead of the mean correlation depends on the noise,
    the reflector density and the wavelet, the agreement of the views does not.
    mode "votes": 2 x weighted share of rows preferring ``La`` - 1 (in [-1, 1]);
    "t": weighted mean lead over its standard error. +inf: no alternative."""
    if La == Lb or abs(Lb) > max_lag:
        return np.inf
    a = per[:, La + max_lag]
    b = per[:, Lb + max_lag]
    ok = np.isfinite(a) & np.isfinite(b)
    if not ok.any():
        return 0.0
    w = (((far_steps - ka) / span) ** power)[ok]
    dd = (a - b)[ok]
    if w.sum() <= 0:
        return 0.0
    w = w / w.sum()
    if mode == "votes":
        return float(2.0 * np.sum(w * ((dd > 0) + 0.5 * (dd == 0))) - 1.0)
    mu = float(np.sum(w * dd))
    var = float(np.sum(w * (dd - mu) ** 2))
    n_eff = 1.0 / float(np.sum(w * w))
    se = np.sqrt(var / max(n_eff - 1.0, 1.0))
    return float(mu / se) if se > 1e-12 else (np.inf if mu > 0 else 0.0)


@dataclass
class _Plane:
    """A fault plane found from the discontinuity of several events, and the throw
    read across it by plane-parallel windows (steps counted from the break ``ka``)."""

    s0: float  # step where the plane crosses the horizon
    dip: float  # steps along per sample down
    strength: float  # mean excess discontinuity along it
    score: np.ndarray  # mean correlation versus lag
    L1: int
    L2: int
    margin: float


def _locate_plane(data, valid, near, t_seed, d, ka, span):
    """The straight plane (through the horizon at step ``s0`` past the break, dipping
    ``dip`` steps per sample) along which the continuity of the events above and below
    the horizon breaks most: (s0, dip, strength) or None. A pinch-out or a noise burst
    breaks one event, a fault all of them, so the plane is sought over the whole tall
    window (:data:`PLANE_ROWS`) and its strength is the mean excess, over the rows,
    of the discontinuity along it above each row's median."""
    from . import _kernels_faults as KF

    g = PLANE_GAP
    s_lo = -6 - g // 2
    n_pairs = span + 6
    t0 = t_seed + d * ka
    zs = PLANE_ROWS
    dm = np.empty((n_pairs, zs.size))
    KF.discontinuity_map(data, valid, int(t0), int(d), float(near.y_a), float(near.slope),
                         s_lo, n_pairs, g, zs, PLANE_HALF, PLANE_LAG, dm)
    if not np.isfinite(dm).any():
        return None
    rows = np.isfinite(dm).any(0)
    med = np.full(zs.size, np.nan)
    med[rows] = np.nanmedian(dm[:, rows], axis=0)
    ex = dm - med[None, :]
    ex = np.where(np.isfinite(ex), ex, np.nan)
    s0s = np.arange(-2.0, span - 2.0, 0.5)
    # pair index of every (dip, s0, row): the pair whose gap holds the plane there
    sp = s0s[None, :, None] + PLANE_DIPS[:, None, None] * zs[None, None, :]
    ip = np.round(sp - 0.5 * g).astype(np.int64) - s_lo
    inside = (ip >= 0) & (ip < n_pairs)
    vals = np.where(inside, ex[np.clip(ip, 0, n_pairs - 1), np.arange(zs.size)[None, None, :]],
                    np.nan)
    fin = np.isfinite(vals)
    cnt = fin.sum(-1)
    with np.errstate(all="ignore"):
        mean = np.where(cnt >= zs.size // 2, np.nansum(vals, -1) / np.maximum(cnt, 1), -np.inf)
    i, j = np.unravel_index(int(np.argmax(mean)), mean.shape)
    if not np.isfinite(mean[i, j]):
        return None
    return float(s0s[j]), float(PLANE_DIPS[i]), float(mean[i, j])


def _plane_view(data, valid, near, t_seed, d, ka, span, max_lag) -> _Plane | None:
    """The throw from windows either side of the located plane (:func:`_locate_plane`),
    at equal distance from it, row by row (:func:`horizon._kernels_faults.plane_scores`):
    no window straddles the plane, however steeply it dips. None: no plane."""
    from . import _kernels_faults as KF

    loc = _locate_plane(data, valid, near, t_seed, d, ka, span)
    if loc is None or loc[2] < PLANE_MIN:
        return None
    s0, dip, strength = loc
    # farther from the plane than it moves over a window's height: no window straddles it
    dists = PP_DISTS + np.ceil(abs(dip) * PP_HALF)
    out = np.empty((dists.size, PP_ROWS.size, 2 * max_lag + 1))
    KF.plane_scores(data, valid, int(t_seed + d * ka), int(d), float(near.y_a),
                    float(near.slope), s0, dip, PP_ROWS, PP_HALF, dists, max_lag, out)
    w = np.broadcast_to((PP_DISTS ** PP_POWER)[:, None, None], out.shape)
    wm = np.where(np.isfinite(out), w, 0.0)
    tot = wm.sum((0, 1))
    score = np.where(tot > 0, np.nansum(out * wm, axis=(0, 1)) / np.maximum(tot, 1e-12),
                     np.nan)
    if not np.isfinite(score).any():
        return None
    L1, s1, L2, s2 = best_two(score, max_lag)
    margin = float(s1 - s2) if np.isfinite(s2) else float(s1 + 1.0)
    return _Plane(s0, dip, strength, score, L1, L2, margin)


def _plane_overrides(plane, run, m_lag, kb: int, L1: int, L2, L_m, split: bool,
                     march_ok: bool, max_lag: int):
    """What the plane-parallel view (``PLANE`` "arbiter", ``PLANE_VETO``) changes in a
    decision: whether the march's crossing stands, whether it is split, and the second
    candidate. ``m_lag`` is the march's own offset past the break
    (:func:`horizon.faults._march_lag`). Returns ``(march_ok, split, L2)``."""
    n, pos = run["n_pts"], run["pos"]
    if PLANE == "arbiter" and split and kb <= n:
        # the tall-window consensus and the march disagree: the plane-parallel view
        # (a third, independent view) settles which of the two candidates is followed;
        # the point stays flagged split, with both candidates
        lm = L_m if L_m is not None else m_lag
        if lm is not None and abs(lm - L1) >= 2 and abs(lm) <= max_lag and \
                np.isfinite(plane.score[[L1 + max_lag, lm + max_lag]]).all():
            lead = float(plane.score[L1 + max_lag] - plane.score[lm + max_lag])
            if lead >= ARB_MARGIN:
                march_ok = False
    if PLANE_VETO and not march_ok and kb <= n and \
            np.isfinite(pos[kb]):
        # the plane-parallel view sides with the march against the consensus (a
        # pinch-out or coherent noise can sway the tall windows): the march's crossing
        # stands, flagged split with both candidates
        lm = m_lag
        if lm is not None and abs(plane.L1 - lm) <= 1 and abs(plane.L1 - L1) >= 2:
            march_ok, split, L2 = True, True, lm
    return march_ok, split, L2
