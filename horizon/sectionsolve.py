"""A section-wide solve of a horizon: robust least squares of many shift measurements.

Every decision of the march and of the fault consensus (:mod:`horizon.faults`) is local:
one break at a time, against a near side that may itself have drifted after an earlier
wrong crossing. This module solves for the whole horizon through the seed at once, in
the spirit of Wu & Fomel (2018, "Least-squares horizons with local slopes and multigrid
correlations", Geophysics 83(4) IM29), with the seed trace as a reference for every
trace as OpendTect's tracker has it:

* *local slopes* on every trace step, ``z[t+1] - z[t] = (p(t, z_t) + p(t+1, z_t+1)) / 2``
  from the structure tensor (:func:`horizon.structure.local_dip`), weighted by the
  short-window match of the two traces there (low in a fault zone, in noise);
* *shifts of many trace pairs* ``(t, t + g)`` at several distances ``g`` (``GAPS``:
  2 to 32 traces, so every fault zone up to 30 traces wide is straddled by many pairs),
  each the best lag of the tall-window correlation averaged over several window heights
  (:func:`horizon._kernels_sectionsolve.pair_scores`), centred on the current horizon:
  ``z[t+g] - z[t] = z_cur[t+g] - z_cur[t] + lag``;
* the *seed trace as a reference* for every trace: ``z[t] = z_cur[t] + lag`` of the
  tall windows of trace ``t`` against the seed's;
* the seed itself, fixed.

Each measurement weighs ``max(peak, 0)**2`` times how clear its peak is (its lead over
the best lag more than 2 samples away, over ``CLEAR``): a pair that sees two reflectors
alike says little. The system is solved by iteratively reweighted least squares with a
Huber loss (``scipy.sparse``), so the pairs that picked a lag one cycle away (many do on
a real fault) are outvoted by those that did not; then the slopes and shifts are read
again at the new horizon (a few nonlinear iterations; lags searched over the whole
throw range first, then near the current horizon).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

__all__ = ["SectionSolution", "best_two", "pair_best", "solve_section"]

#: Trace-pair distances of the shift measurements (traces)
GAPS = (2, 4, 8, 16, 32)
#: Window half heights of the shift measurements (samples): several reflectors at once
HALVES = (30, 45, 60)
#: Half height of the short window that weighs a slope (samples)
SLOPE_HALF = 10
#: Relative weights of the three kinds of measurement
W_SLOPE = 1.0
W_PAIR = 1.0
W_REF = 1.0
#: Lead of a peak (mean correlation) at which a measurement counts fully
CLEAR = 0.15
#: Huber threshold of the residuals (samples)
HUBER = 0.5
#: Nonlinear iterations (measurements read again at the new horizon) and IRLS
#: iterations per solve
OUTER = 3
INNER = 8
#: Lag range (samples) of the measurements after the first iteration
NEAR_LAG = 6
#: Pairs of distance g start every ``max(1, g // STRIDE_DIV)`` traces (weighted by the
#: stride)
STRIDE_DIV = 4
#: Half height (samples) of the short window that refines every tall-window lag, and
#: the lags it searches around it (None: not refined)
REFINE_HALF = 6
REFINE_LAG = 3
#: Lag step of the first (whole-range) scan of the tall windows (samples), and the
#: best coarse lags whose neighbours are scored too
LAG_STEP = 2
COARSE_TOP = 3
#: The seed reference on every REF_STRIDE-th trace (weighted by the stride)
REF_STRIDE = 1
#: Distance (traces) over which the seed reference's weight falls by e (0: it does not)
REF_DIST = 80.0
#: Traces either side of the solved ones the local dip is computed on (more than the
#: half width of :func:`horizon.structure.local_dip`'s smoothing plus its difference)
DIP_MARGIN = 8


@dataclass
class SectionSolution:
    """The solved horizon of a section.

    Attributes
    ----------
    lo, hi : int
        First and last trace (along index) solved.
    z : ndarray, shape (hi - lo + 1,)
        The horizon, samples (across index), on traces ``lo .. hi``.
    support : ndarray, shape (hi - lo + 1,)
        Per trace: weighted share of the shift measurements touching it that agree with
        the solution within 1 sample (0..1, NaN where none).
    iterations : int
        Nonlinear iterations run.
    first : tuple of ndarray
        The measurements of the first iteration (whole lag range): ``(ia, ib, rhs, w)``,
        row ``r`` says ``z[ib] - z[ia] = rhs`` (``ia = -1``: ``z[ib] = rhs``) with weight
        ``w`` (indices from ``lo``).
    """

    lo: int
    hi: int
    z: np.ndarray
    support: np.ndarray
    iterations: int
    first: tuple = ()

    def votes(self, t: np.ndarray, y: np.ndarray) -> float:
        """Weighted share of the first measurements between the traces ``t`` and the
        rest that agree (within 1 sample) with the horizon ``y`` on ``t`` (the solved
        one elsewhere): how many independent trace pairs, and the seed, vote for this
        placement of ``t``. NaN without such measurements."""
        ia, ib, rhs, w = self.first
        zz = self.z.copy()
        idx = np.asarray(t, int) - self.lo
        zz[idx] = y
        inside = np.zeros(self.z.size + 1, bool)  # slot -1: the seed reference
        inside[idx] = True
        cross = inside[ib] != np.where(ia >= 0, inside[ia], False)
        m = cross & (w > 0)
        if not m.any():
            return np.nan
        za = np.where(ia >= 0, zz[np.maximum(ia, 0)], 0.0)
        ok = np.abs(zz[ib] - za - rhs) <= 1.0
        return float(np.sum(w[m] * ok[m]) / np.sum(w[m]))

    def at(self, t: int) -> float:
        """The solved horizon on trace ``t`` (NaN outside ``lo .. hi``)."""
        return float(self.z[t - self.lo]) if self.lo <= t <= self.hi else np.nan


def pair_best(scores: np.ndarray, max_lag: int, sep: int = 3):
    """Per row of ``scores`` (n, 2 max_lag + 1): best lag (int), its score, the best score
    at a lag ``sep`` or more away (``-inf`` if none). NaN rows: lag 0, score NaN."""
    s = np.where(np.isfinite(scores), scores, -np.inf)
    i = np.argmax(s, axis=1)
    s1 = s[np.arange(s.shape[0]), i]
    lags = np.arange(-max_lag, max_lag + 1)
    far = np.abs(lags[None, :] - lags[i][:, None]) >= sep
    s2 = np.where(far, s, -np.inf).max(axis=1) if s.shape[1] > 1 else \
        np.full(s.shape[0], -np.inf)
    s1 = np.where(np.isfinite(s1), s1, np.nan)
    return lags[i], s1, s2


def best_two(score: np.ndarray, max_lag: int, sep: int = 3):
    """Best lag, its score, the best local maximum more than ``sep - 1`` lags away (and its
    score) of one score curve over the lags ``-max_lag .. max_lag`` (:func:`pair_best`:
    per row)."""
    lags = np.arange(-max_lag, max_lag + 1)
    s = np.where(np.isfinite(score), score, -np.inf)
    i = int(np.argmax(s))
    far = np.abs(lags - lags[i]) >= sep
    if not far.any() or not np.isfinite(s[far]).any():
        return int(lags[i]), float(s[i]), int(lags[i]), -np.inf
    j = int(np.flatnonzero(far)[np.argmax(s[far])])
    return int(lags[i]), float(s[i]), int(lags[j]), float(s[j])


def _scores(data, valid, ta, ya, tb, yb, halves, max_lag, lag_step=1):
    """:func:`horizon._kernels_sectionsolve.pair_scores` of the pairs: (n, 2 L + 1)."""
    from . import _kernels_sectionsolve as KS

    out = np.empty((ta.size, 2 * max_lag + 1))
    KS.pair_scores(data, valid, ta.astype(np.int64), ya.astype(np.float64),
                   tb.astype(np.int64), yb.astype(np.float64),
                   np.sort(np.asarray(halves, np.int64)), int(max_lag), int(lag_step),
                   out)
    return out


def _measure(data, valid, ta, ya, tb, yb, halves, max_lag, refine=None, lag_step=1):
    """(lag, weight) of every pair: best lag of the averaged tall-window scores, weight
    ``max(peak, 0)**2 * clip(lead / CLEAR, 0, 1)``. With ``refine`` (a half height),
    the lag is then refined within ``REFINE_LAG`` samples by a short window at the
    horizon, to a fraction of a sample (parabola through the peak): the tall windows
    pick the cycle, but they measure the mean shift of many reflectors, which differs
    from the horizon's where the layers thicken or the structure changes with depth.
    ``lag_step`` > 1: the tall windows scan every ``lag_step``-th lag only (the short
    window's refinement then finds the event; ``REFINE_LAG`` must cover the step)."""
    out = _scores(data, valid, ta, ya, tb, yb, halves, max_lag, lag_step)
    if lag_step > 1 and ta.size:
        # a coarse scan can miss a sharp peak (a wavelet of a few samples: the lags
        # either side of the peak score below another cycle's): the lags next to the
        # COARSE_TOP best coarse ones are scored too
        s = np.where(np.isfinite(out), out, -np.inf)
        top = np.argsort(-s, axis=1)[:, :COARSE_TOP]
        # all the neighbours in one kernel call, pair by pair (the pairs of one row in a
        # row: the kernel keeps the window of trace a), written back best lag first as
        # one call per best lag would (where two overlap the later one stands)
        rr, jj = np.nonzero(np.isfinite(np.take_along_axis(s, top, axis=1)))
        if rr.size:
            li_all = top[rr, jj]
            nb_all = _scores(data, valid, ta[rr], ya[rr], tb[rr],
                             yb[rr] + (li_all - max_lag), halves, 1)
            for j in range(top.shape[1]):
                m = jj == j
                r_j, li, nb = rr[m], li_all[m], nb_all[m]
                for k, dl in ((0, -1), (2, 1)):
                    col = li + dl
                    ok = (col >= 0) & (col <= 2 * max_lag)
                    out[r_j[ok], col[ok]] = nb[ok, k]
    lag, s1, s2 = pair_best(out, max_lag)
    lead = np.where(np.isfinite(s2), s1 - s2, 1.0)
    w = np.where(np.isfinite(s1), np.maximum(s1, 0.0) ** 2 *
                 np.clip(lead / CLEAR, 0.0, 1.0), 0.0)
    lag = lag.astype(float)
    if refine is not None and ta.size:
        R = REFINE_LAG
        fine = _scores(data, valid, ta, ya, tb, yb + lag, (int(refine),), R)
        f = np.where(np.isfinite(fine), fine, -np.inf)
        i = np.argmax(f, axis=1)
        rows = np.arange(f.shape[0])
        fin = np.isfinite(f[rows, i])
        # parabolic peak between the neighbours (interior peaks only)
        inner = fin & (i > 0) & (i < 2 * R)
        # the neighbours as scores (NaN where undefined), not -inf: no inf - inf below
        a = fine[rows, np.clip(i - 1, 0, 2 * R)]
        c = fine[rows, np.clip(i + 1, 0, 2 * R)]
        b = np.where(fin, f[rows, i], 0.0)
        a = np.where(np.isfinite(a), a, 0.0)
        c_ok = np.isfinite(c)
        inner &= np.isfinite(fine[rows, np.clip(i - 1, 0, 2 * R)]) & c_ok
        c = np.where(c_ok, c, 0.0)
        den = a - 2 * b + c
        ok = inner & np.isfinite(a) & np.isfinite(c) & (den < 0)
        frac = np.where(ok, 0.5 * (a - c) / np.where(ok, den, 1.0), 0.0)
        lag = np.where(fin, lag + (i - R) + np.clip(frac, -0.5, 0.5), lag)
    return lag, w


def _dip_at(dip, t, z):
    """Local dip of the section at the fractional samples ``z`` of traces ``t``."""
    n = dip.shape[1]
    zc = np.clip(z, 0.0, n - 1.0)
    k = np.clip(np.floor(zc).astype(int), 0, n - 2)
    u = zc - k
    return (1.0 - u) * dip[t, k] + u * dip[t, k + 1]


def _irls(ia, ib, rhs, w0, n, i_seed, z_seed, inner):
    """Huber IRLS of ``sum w (z[ib] - z[ia] - rhs)^2`` (``ia < 0``: ``z[ib] - rhs``),
    ``z[i_seed] = z_seed`` held by a stiff spring. The normal matrix is banded (its
    half bandwidth is the largest pair distance): ``scipy.linalg.solveh_banded``,
    ~100x faster here than a general sparse factorisation on every reweighting."""
    from scipy.linalg import LinAlgError, get_lapack_funcs, solveh_banded

    one = ia < 0
    ia_c = np.where(one, ib, ia)
    bw = int(np.max(np.abs(ib - ia_c))) if ib.size else 0
    w = w0.copy()
    z = np.full(n, float(z_seed))
    stiff = 1e6 * max(float(np.max(w0)) if w0.size else 1.0, 1.0)
    two = ~one
    ia2, ib2 = ia[two], ib[two]
    off = np.abs(ib2 - ia2)
    lo_i = np.minimum(ia2, ib2)
    flat = off * n + lo_i  # (band row, column) of each pair's off-diagonal term
    # LAPACK's pbsv, which solveh_banded calls (but for a tridiagonal band: ptsv), looked
    # up once and called on the fresh band and right-hand side of every reweighting
    pbsv = get_lapack_funcs(("pbsv",), (np.zeros((1, 1)), np.zeros(1)))[0] \
        if bw != 1 and n > 0 else None
    for _ in range(inner):
        # diagonal: every end of every row; off-diagonal (lower form): -w at (b, a)
        band = np.zeros((bw + 1) * n)
        band[:n] = np.bincount(ib, w, n) + np.bincount(ia2, w[two], n)
        if bw > 0 and flat.size:
            band -= np.bincount(flat, w[two], (bw + 1) * n)  # flat >= n: off-diagonal
        band = band.reshape(bw + 1, n)
        rhs_v = np.bincount(ib, w * rhs, n) - np.bincount(ia2, (w * rhs)[two], n)
        band[0] += 1e-6  # keeps a stretch without any weighted measurement solvable
        rhs_v += 1e-6 * z_seed
        band[0, i_seed] += stiff
        rhs_v[i_seed] += stiff * z_seed
        if pbsv is None:
            z = solveh_banded(band, rhs_v, lower=True, check_finite=False)
        else:
            _c, z, info = pbsv(band, rhs_v, lower=1, overwrite_ab=1, overwrite_b=1)
            if info > 0:
                raise LinAlgError(f"{info}th leading minor not positive definite")
            if info < 0:
                raise ValueError(f"illegal value in {-info}th argument of internal pbsv")
        r = np.abs(z[ib] - np.where(one, 0.0, z[ia_c]) - rhs)
        hub = np.where(r <= HUBER, 1.0, HUBER / np.maximum(r, 1e-12))
        w_new = w0 * hub
        # np.allclose(w_new, w, rtol=1e-3, atol=1e-9) of finite weights (NaN: not close
        # either way), without its checks and temporaries
        if np.all(np.abs(w_new - w) <= 1e-9 + 1e-3 * np.abs(w)):
            break
        w = w_new
    r = np.abs(z[ib] - np.where(one, 0.0, z[ia_c]) - rhs)
    return z, r


class _SolveView(NamedTuple):
    """What every nonlinear iteration of :func:`solve_section` reads: the section
    ``data`` (n_along, n_across) float64 and its ``valid`` mask (uint8, both
    contiguous), the local ``dip`` (across samples per trace, same shape), the traces
    solved ``t`` (``lo .. hi``), the seed (``t_seed`` trace, ``y_seed`` sample, its
    index ``i_seed`` in ``t``) and ``max_lag`` (samples, the largest throw)."""

    data: np.ndarray
    valid: np.ndarray
    dip: np.ndarray
    t: np.ndarray
    t_seed: int
    y_seed: float
    i_seed: int
    max_lag: int


def solve_section(data: np.ndarray, valid: np.ndarray, t_seed: int, y_seed: float,
                  z0: np.ndarray, lo: int, hi: int, max_lag: int,
                  dip: np.ndarray | None = None) -> SectionSolution:
    """Solve for the horizon through the seed on traces ``lo .. hi`` of a section.

    Parameters
    ----------
    data : ndarray, shape (n_along, n_across), float64
        The section (normalised data units).
    valid : ndarray, shape (n_along, n_across), uint8
        1 where a sample may be used.
    t_seed : int
        Seed trace (along index), ``lo <= t_seed <= hi``.
    y_seed : float
        Seed position (samples).
    z0 : ndarray, shape (hi - lo + 1,)
        Starting horizon (samples; NaN gaps are interpolated), e.g. the marched path.
    lo, hi : int
        Traces solved.
    max_lag : int
        Largest shift searched by the first measurements (samples): the largest throw.
    dip : ndarray, shape (n_along, n_across), optional
        Local dip (across samples per trace); computed when not given.

    Returns
    -------
    SectionSolution
    """
    data = np.ascontiguousarray(data, dtype=np.float64)
    valid = np.ascontiguousarray(valid, dtype=np.uint8)
    n = hi - lo + 1
    t = np.arange(lo, hi + 1)
    i_seed = t_seed - lo
    z = _start_path(z0, t, i_seed, y_seed)
    if dip is None:
        dip = _section_dip(data, valid, z, lo, hi, max_lag)
    sv = _SolveView(data, valid, dip, t, t_seed, y_seed, i_seed, max_lag)
    n_it = 0
    for it in range(OUTER):
        # the measurements are read again at the current horizon each time
        ia_a, ib_a, rhs, w_all = _equations(sv, z, it)
        z_new, r = _irls(ia_a, ib_a, rhs, w_all, n, i_seed, float(y_seed), INNER)
        if it == 0:
            first = (ia_a, ib_a, rhs, w_all)
        n_it = it + 1
        moved = float(np.max(np.abs(z_new - z)))
        z = z_new
        if it > 0 and moved < 0.25:
            break
    return SectionSolution(lo=lo, hi=hi, z=z, support=_support(r, ia_a, ib_a, w_all, n),
                           iterations=n_it, first=first)


def _start_path(z0, t, i_seed, y_seed) -> np.ndarray:
    """The starting horizon on traces ``t``: ``z0`` with its NaN gaps interpolated (the
    seed's depth where it has none), through the seed (index ``i_seed``)."""
    z = np.asarray(z0, float).copy()
    ok = np.isfinite(z)
    if not ok.any():
        z[:] = y_seed
    elif not ok.all():
        z = np.interp(t, t[ok], z[ok])
    z[i_seed] = y_seed
    return z


def _section_dip(data, valid, z, lo, hi, max_lag) -> np.ndarray:
    """The local dip of ``data`` (its shape; zero outside) where the horizon ``z`` of
    traces ``lo .. hi`` can go."""
    from .structure import local_dip

    # the dip only where the horizon can go: the rows the path spans, the largest
    # shift and a margin either side (the structure tensor is local)
    j0 = max(int(np.floor(np.min(z))) - int(max_lag) - 12, 0)
    j1 = min(int(np.ceil(np.max(z))) + int(max_lag) + 13, data.shape[1])
    # and the traces solved, with a margin wider than the tensor's smoothing (a
    # window of a long section costs its own traces only)
    a0, a1 = max(lo - DIP_MARGIN, 0), min(hi + DIP_MARGIN + 1, data.shape[0])
    dip = np.zeros(data.shape)
    dip[a0:a1, j0:j1] = local_dip(data[a0:a1, j0:j1], valid[a0:a1, j0:j1].astype(bool))
    return dip


def _equations(sv: _SolveView, z: np.ndarray, it: int):
    """The rows of the least squares of iteration ``it`` at the horizon ``z``:
    ``(ia, ib, rhs, w)``, the slopes first, then the trace pairs of every distance,
    then the seed reference (``ia = -1``). The first iteration searches the whole
    throw range on a coarse lag grid, the later ones near the current horizon."""
    L = int(sv.max_lag) if it == 0 else min(NEAR_LAG, int(sv.max_lag))
    step = LAG_STEP if it == 0 else 1
    rows = [_slope_rows(sv, z)] if sv.t.size > 1 else []
    rows += _shift_rows(sv, z, L, step)
    A, B, rhs, w0 = zip(*rows)
    return np.concatenate(A), np.concatenate(B), np.concatenate(rhs), np.concatenate(w0)


def _slope_rows(sv: _SolveView, z: np.ndarray):
    """The slope rows of every trace step, weighted by the short-window match at the
    slope (low in a fault zone, in noise)."""
    t = sv.t
    ia = np.arange(t.size - 1)
    p = 0.5 * (_dip_at(sv.dip, t[ia], z[ia]) + _dip_at(sv.dip, t[ia + 1], z[ia + 1]))
    _, q = _measure(sv.data, sv.valid, t[ia], z[ia], t[ia + 1], z[ia] + p, (SLOPE_HALF,),
                    1)
    return ia, ia + 1, p, W_SLOPE * q


def _shift_rows(sv: _SolveView, z: np.ndarray, L: int, step: int) -> list:
    """The shift rows, lags searched within ``L`` on every ``step``-th lag: one
    ``(ia, ib, rhs, w)`` per pair distance, then the seed reference's."""
    t, t_seed, y_seed, i_seed = sv.t, sv.t_seed, sv.y_seed, sv.i_seed
    n = t.size
    # trace pairs at several distances, on a grid that coarsens with the distance
    # (Wu & Fomel's multigrid correlations: a far pair adds little next to its
    # neighbour)
    # (the pairs of all distances and the seed reference are measured in one call:
    # every pair's lag and weight are its own)
    gaps = [g for g in GAPS if g < n]
    i_pairs = [np.arange(0, n - g, max(1, g // STRIDE_DIV)) for g in gaps]
    # the seed trace as a reference for every trace
    ia = np.arange(0, n, REF_STRIDE)
    ia = ia[ia != i_seed]
    m_ta = np.concatenate([t[i] for i in i_pairs] + [np.full(ia.size, t_seed)])
    m_ya = np.concatenate([z[i] for i in i_pairs] + [np.full(ia.size, y_seed)])
    m_tb = np.concatenate([t[i + g] for i, g in zip(i_pairs, gaps)] + [t[ia]])
    m_yb = np.concatenate([z[i + g] for i, g in zip(i_pairs, gaps)] + [z[ia]])
    # measured in the order of their first trace: the pairs of all distances that start
    # from one trace follow each other, and the kernel reads that trace's window once
    # for them (each pair's lag and weight are its own: the same values in any order)
    order = np.argsort(m_ta, kind="stable")
    lag_s, w_s = _measure(sv.data, sv.valid, m_ta[order], m_ya[order], m_tb[order],
                          m_yb[order], HALVES, L, REFINE_HALF, step)
    lag_m = np.empty_like(lag_s)
    w_m = np.empty_like(w_s)
    lag_m[order] = lag_s
    w_m[order] = w_s
    rows = []
    start = 0
    for i_g, g in zip(i_pairs, gaps):
        lag, w = lag_m[start: start + i_g.size], w_m[start: start + i_g.size]
        start += i_g.size
        rows.append((i_g, i_g + g, z[i_g + g] - z[i_g] + lag,
                     W_PAIR * w * max(1, g // STRIDE_DIV)))
    lag, w = lag_m[start:], w_m[start:]
    w = w * REF_STRIDE
    if REF_DIST:
        # the seed's character fades with the distance (the wavelet, the layers change)
        w = w * np.exp(-np.abs(t[ia] - t_seed) / REF_DIST)
    rows.append((np.full(ia.size, -1), ia, z[ia] + lag, W_REF * w))
    return rows


def _support(r, ia, ib, w, n) -> np.ndarray:
    """Per trace (``n``), the weighted share of its measurements (rows ``ia``, ``ib``,
    weights ``w``) whose residual ``r`` is within 1 sample (NaN: none)."""
    agree = (r <= 1.0).astype(float)
    num = np.zeros(n)
    den = np.zeros(n)
    for idx in (ib, ia):
        m_ = idx >= 0
        np.add.at(num, idx[m_], (w * agree)[m_])
        np.add.at(den, idx[m_], w[m_])
    return np.where(den > 0, num / np.maximum(den, 1e-12), np.nan)
