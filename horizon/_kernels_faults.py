"""Numba kernels of the fault crossing by consensus (see :mod:`horizon.faults`).

Tall-window normalised cross-correlation between trace pairs, as a function of the
vertical lag, summed over many pairs and several window heights: one rigid tall-window
correlation or one trace pair picks a lag one cycle away on about half of the pairs of
a real fault; their sum over several distances across the zone and several heights
(several reflectors at once) does not (Wu & Fomel 2018 correlate many pairs over tall
windows for the same reason). Arrays and scalars only; the NumPy twin of every kernel
is in :mod:`horizon.reference` (``lag_ncc_ref``, ``consensus_scores_ref``).
"""

from __future__ import annotations

import math

import numpy as np

from ._numba import jit, jit_inline, jit_internal


@jit_inline
def _window_into(row, vrow, y0, count, out):
    """``out[i]`` = linear interpolation of ``row`` at ``y0 + i`` (NaN outside or on
    invalid samples), ``i < count``: one fractional part for the whole window."""
    n = row.shape[0]
    k0 = math.floor(y0)
    u = y0 - k0
    for i in range(count):
        k = k0 + i
        if k < 0 or k > n - 1 or (k == n - 1 and u > 0.0):
            out[i] = math.nan
        elif k == n - 1:
            out[i] = row[k] if vrow[k] != 0 else math.nan
        elif vrow[k] == 0 or vrow[k + 1] == 0:
            out[i] = math.nan
        else:
            out[i] = (1.0 - u) * row[k] + u * row[k + 1]


@jit_inline
def _sums_masked(wa, wb, nw, nl, S, mm):
    """Per lag ``li``, the sums of the samples pairs of ``wa[:nw]`` and ``wb[li: li +
    nw]`` where neither is NaN, one lag at a time: ``S[0..4, li]`` = sum a, sum b, sum
    a^2, sum b^2, sum a b (ascending sample), ``mm[li]`` the number of pairs (as a
    float64: exact)."""
    for li in range(nl):
        sa = 0.0
        sb = 0.0
        saa = 0.0
        sbb = 0.0
        sab = 0.0
        m = 0
        for w in range(nw):
            a = wa[w]
            b = wb[w + li]
            if math.isnan(a) or math.isnan(b):
                continue
            sa += a
            sb += b
            saa += a * a
            sbb += b * b
            sab += a * b
            m += 1
        S[0, li] = sa
        S[1, li] = sb
        S[2, li] = saa
        S[3, li] = sbb
        S[4, li] = sab
        mm[li] = m


@jit_inline
def _zero_gaps(w, n, mask):
    """The NaN of ``w[:n]`` set to 0 in place, ``mask[i]`` 1.0 where ``w[i]`` was a
    number and 0.0 where NaN; whether none was NaN."""
    full = True
    for i in range(n):
        if math.isnan(w[i]):
            w[i] = 0.0
            mask[i] = 0.0
            full = False
        else:
            mask[i] = 1.0
    return full


# The lag-innermost sums below give the sums of :func:`_sums_masked` bit for bit: every
# lag has its own accumulators, each summed in ascending sample order, and every term
# is that of the one-lag loop (``x + 0`` and ``x * 1`` are exact, so a pair with a NaN
# adds nothing; a product is always formed from values that vary with the lag, so it is
# fused into the sum as in the one-lag loop -- a loop-invariant ``a * a`` would be
# hoisted and added unfused, one rounding more). The lags vectorise.


@jit_inline
def _b_sums_full(wb, nw, nl, S):
    """``S[1, li]``, ``S[3, li]`` (sum b, sum b^2) of :func:`_sums_masked` for windows
    without NaN."""
    for li in range(nl):
        S[1, li] = 0.0
        S[3, li] = 0.0
    for w in range(nw):
        for li in range(nl):
            b = wb[w + li]
            S[1, li] += b
            S[3, li] += b * b


@jit_inline
def _a_sums_full(wa, wb, nw, nl, S, mm):
    """``S[0]``, ``S[2]``, ``S[4]`` (sum a, sum a^2, sum a b) and ``mm`` of
    :func:`_sums_masked` for windows without NaN: the sums of ``wa`` are the same for
    every lag (one scalar each)."""
    sa = 0.0
    saa = 0.0
    for li in range(nl):
        S[4, li] = 0.0
    for w in range(nw):
        a = wa[w]
        sa += a
        saa += a * a
        for li in range(nl):
            S[4, li] += a * wb[w + li]
    for li in range(nl):
        S[0, li] = sa
        S[2, li] = saa
        mm[li] = nw


@jit_inline
def _b_sums_gaps(wb, mb, ma, nw, nl, S, mm):
    """``S[1]``, ``S[3]`` and ``mm`` of :func:`_sums_masked` for windows with NaN set
    to 0 and masks ``ma``, ``mb`` (:func:`_zero_gaps`)."""
    for li in range(nl):
        S[1, li] = 0.0
        S[3, li] = 0.0
        mm[li] = 0.0
    for w in range(nw):
        c = ma[w]
        for li in range(nl):
            b = wb[w + li] * c
            S[1, li] += b
            S[3, li] += b * b
            mm[li] += mb[w + li] * c


@jit_inline
def _a_sums_gaps(wa, wb, mb, nw, nl, S):
    """``S[0]``, ``S[2]``, ``S[4]`` of :func:`_sums_masked` for windows with NaN set to
    0 and the mask ``mb`` of ``wb`` (:func:`_zero_gaps`)."""
    for li in range(nl):
        S[0, li] = 0.0
        S[2, li] = 0.0
        S[4, li] = 0.0
    for w in range(nw):
        a = wa[w]
        for li in range(nl):
            t = a * mb[w + li]
            S[0, li] += t
            S[2, li] += a * t
            S[4, li] += a * wb[w + li]


@jit_inline
def _ncc_finish(S, mm, half, nl, out):
    """``out[li]``: the correlation from the sums of :func:`_sums_masked`; NaN where
    fewer than ``half + 1`` pairs or a window is flat."""
    for li in range(nl):
        m = mm[li]
        if m < half + 1:
            out[li] = math.nan
            continue
        sa = S[0, li]
        sb = S[1, li]
        ca = S[2, li] - sa * sa / m
        cb = S[3, li] - sb * sb / m
        if ca <= 1e-12 or cb <= 1e-12:
            out[li] = math.nan
            continue
        out[li] = (S[4, li] - sa * sb / m) / math.sqrt(ca * cb)


#: Fewest lags for which the lag-innermost sums are used (below: :func:`_sums_masked`)
MIN_CLEAN_LAGS = 4


@jit_internal
def _lag_ncc_work(data, valid, ta, ya, tb, yb, half, max_lag, out, wa, wb, ma, mb, S, mm):
    """:func:`lag_ncc` with work arrays: ``wa``, ``ma`` (>= 2 half + 1), ``wb``, ``mb``
    (>= 2 half + 1 + 2 max_lag), ``S`` (5, >= 2 max_lag + 1), ``mm`` (>= 2 max_lag +
    1), float64.

    Compiled once and called, not inlined into its three callers: numba's IR inliner
    copies its flattened body (111 blocks) once per block and site, ~5 s of CPU on a
    cold cache; against a window pair's sums a call costs nothing."""
    nw = 2 * half + 1
    nl = 2 * max_lag + 1
    nb = nw + 2 * max_lag
    _window_into(data[ta], valid[ta], ya - half, nw, wa)
    # the lags are whole samples: every window of trace b is a slice of one row of
    # samples interpolated once at the fractional part of yb
    _window_into(data[tb], valid[tb], yb - half - max_lag, nb, wb)
    if nl < MIN_CLEAN_LAGS:
        _sums_masked(wa, wb, nw, nl, S, mm)
    else:
        full_a = _zero_gaps(wa, nw, ma)
        full_b = _zero_gaps(wb, nb, mb)
        if full_a and full_b:
            _b_sums_full(wb, nw, nl, S)
            _a_sums_full(wa, wb, nw, nl, S, mm)
        else:
            _b_sums_gaps(wb, mb, ma, nw, nl, S, mm)
            _a_sums_gaps(wa, wb, mb, nw, nl, S)
    _ncc_finish(S, mm, half, nl, out)


@jit
def lag_ncc(data, valid, ta, ya, tb, yb, half, max_lag, out):
    """Pearson correlation of two tall windows as a function of the lag.

    ``out[l + max_lag]`` (``l = -max_lag .. max_lag``) is the correlation between the
    ``2 half + 1`` samples of trace ``ta`` centred at ``ya`` and those of trace ``tb``
    centred at ``yb + l`` (linear interpolation; samples outside the trace or invalid in
    either window are left out). NaN where fewer than ``half + 1`` samples remain or a
    window is flat. ``data``, ``valid``: (n_along, n_across) float64 / uint8.
    """
    nw = 2 * half + 1
    nl = 2 * max_lag + 1
    nb = nw + 2 * max_lag
    # two allocations per call, as many as before the work arrays were shared
    w = np.empty(2 * (nw + nb))
    S = np.empty((6, nl))
    _lag_ncc_work(data, valid, ta, ya, tb, yb, half, max_lag, out, w[:nw], w[nw: nw + nb],
                  w[nw + nb: 2 * nw + nb], w[2 * nw + nb:], S[:5], S[5])


@jit
def consensus_scores(data, valid, near_t, near_y, far_t, far_y, halves, max_lag, out, count):
    """Correlation-versus-lag of every far trace against every near trace and height.

    ``out[f, l + max_lag]`` is the sum over near traces ``i`` and heights ``h`` of
    :func:`lag_ncc` ``(near_t[i], near_y[i], far_t[f], far_y[f] + l, halves[h])``
    (NaN terms skipped), ``count[f, l + max_lag]`` the number of terms summed.
    ``far_y`` is where the horizon would be on the far trace without a fault (the
    near-side trend); the lag of the best summed score is the throw.

    Every term is the value of :func:`lag_ncc`, bit for bit: the far window of a height
    and its per-lag sums are shared by all near traces whose window has no NaN (the
    same sums in the same order), and the terms are added in the order (near trace,
    height).
    """
    nl = 2 * max_lag + 1
    n_near = near_t.shape[0]
    nh = halves.shape[0]
    hmax = 0
    for h in range(nh):
        hmax = max(hmax, halves[h])
    nw_max = 2 * hmax + 1
    wa = np.empty(nw_max)
    ma = np.empty(nw_max)
    ones = np.ones(nw_max)
    wb = np.empty(nw_max + 2 * max_lag)
    mb = np.empty(nw_max + 2 * max_lag)
    S = np.empty((5, nl))  # the far window's sums (rows 1, 3, mm) kept across near traces
    mm = np.empty(nl)
    Sm = np.empty((5, nl))
    mmm = np.empty(nl)
    terms = np.empty((n_near, nh, nl))
    for f in range(far_t.shape[0]):
        rb = data[far_t[f]]
        vb = valid[far_t[f]]
        for h in range(nh):
            half = halves[h]
            nw = 2 * half + 1
            nb = nw + 2 * max_lag
            _window_into(rb, vb, far_y[f] - half - max_lag, nb, wb)
            full_b = True
            if nl >= MIN_CLEAN_LAGS:
                full_b = _zero_gaps(wb, nb, mb)
                # the far window's sums against a near window without NaN
                if full_b:
                    _b_sums_full(wb, nw, nl, S)
                else:
                    _b_sums_gaps(wb, mb, ones, nw, nl, S, mm)
            for i in range(n_near):
                _window_into(data[near_t[i]], valid[near_t[i]], near_y[i] - half, nw, wa)
                if nl < MIN_CLEAN_LAGS:
                    _sums_masked(wa, wb, nw, nl, Sm, mmm)
                    _ncc_finish(Sm, mmm, half, nl, terms[i, h])
                elif _zero_gaps(wa, nw, ma):
                    if full_b:
                        _a_sums_full(wa, wb, nw, nl, S, mm)
                    else:
                        _a_sums_gaps(wa, wb, mb, nw, nl, S)
                    _ncc_finish(S, mm, half, nl, terms[i, h])
                else:
                    _b_sums_gaps(wb, mb, ma, nw, nl, Sm, mmm)
                    _a_sums_gaps(wa, wb, mb, nw, nl, Sm)
                    _ncc_finish(Sm, mmm, half, nl, terms[i, h])
        for li in range(nl):
            out[f, li] = 0.0
            count[f, li] = 0
        for i in range(n_near):
            for h in range(nh):
                for li in range(nl):
                    v = terms[i, h, li]
                    if not math.isnan(v):
                        out[f, li] += v
                        count[f, li] += 1


@jit
def lag0_scores(data, valid, pos, gaps, halves, k_start, out):
    """Mean lag-0 correlation of the tall windows of the pairs ``(k - g, k + g)`` centred
    on the path, for every trace ``k >= k_start`` (NaN where no pair is traced): the
    cheap first pass of :func:`path_consistency`."""
    n = pos.shape[0]
    nh = halves.shape[0]
    one = np.empty(1)
    hmax = 0
    gmax = 0
    for h in range(nh):
        hmax = max(hmax, halves[h])
    for gi in range(gaps.shape[0]):
        gmax = max(gmax, gaps[gi])
    S = np.empty((5, 1))
    mm = np.empty(1)
    # every trace's window (per height) interpolated once: with one lag a trace's
    # window is the same as the first or the second of a pair (the values
    # :func:`_lag_ncc_work` interpolates for either), and each trace is in up to
    # 2 len(gaps) pairs
    i0 = min(max(k_start - gmax, 0), n)
    win = np.empty((nh, max(n - i0, 0), 2 * hmax + 1))
    for i in range(i0, n):
        if math.isnan(pos[i]):
            continue
        for h in range(nh):
            _window_into(data[i], valid[i], pos[i] - halves[h], 2 * halves[h] + 1,
                         win[h, i - i0])
    for k in range(n):
        out[k] = math.nan
        if k < k_start:
            continue
        s0 = 0.0
        c0 = 0.0
        for gi in range(gaps.shape[0]):
            a = k - gaps[gi]
            b = k + gaps[gi]
            if a < 0 or b >= n or math.isnan(pos[a]) or math.isnan(pos[b]):
                continue
            for h in range(nh):
                nw = 2 * halves[h] + 1
                _sums_masked(win[h, a - i0], win[h, b - i0], nw, 1, S, mm)
                _ncc_finish(S, mm, halves[h], 1, one)
                if not math.isnan(one[0]):
                    s0 += one[0]
                    c0 += 1.0
        if c0 > 0.0:
            out[k] = s0 / c0


@jit
def screen_todo(c0, thr, max_scans, todo):
    """The traces of a run's screen that :func:`path_consistency` scans: where the lag-0
    match ``c0`` (:func:`lag0_scores`, NaN where not scored) is finite and below ``thr``
    (the run's level less a margin) and is the lowest of its low stretch (no lower
    neighbour); of these, the ``max_scans`` lowest (ties: the first). ``todo[k]`` = 1
    there, else 0; returns how many. One pass for what :mod:`horizon.faults` did with
    ~12 NumPy calls (shifted comparisons, an argsort): the same traces."""
    n = c0.shape[0]
    count = 0
    for k in range(n):
        todo[k] = 0
        v = c0[k]
        if not (math.isfinite(v) and v < thr):
            continue
        if k > 0 and math.isfinite(c0[k - 1]) and c0[k - 1] < thr and c0[k - 1] < v:
            continue
        if k < n - 1 and math.isfinite(c0[k + 1]) and c0[k + 1] < thr and c0[k + 1] < v:
            continue
        todo[k] = 1
        count += 1
    while count > max_scans:  # drop the highest (ties: the last) until max_scans remain
        worst = -1
        for k in range(n):
            if todo[k] != 0 and (worst < 0 or c0[k] >= c0[worst]):
                worst = k
        todo[worst] = 0
        count -= 1
    return count


@jit
def path_consistency(data, valid, pos, gaps, halves, max_lag, todo, best_lag, gain):
    """Tall-window check of a traced path: does it stay on the same reflector?

    For every trace ``k`` with ``todo[k]`` the windows of the trace pairs ``(k - g,
    k + g)`` (``g`` in ``gaps``), each centred on the path (``pos``, NaN where not
    traced), are correlated over the lags ``-max_lag .. max_lag`` and every height of
    ``halves``; the summed score's best lag goes to ``best_lag[k]`` and its lead over
    lag 0, as a mean correlation, to ``gain[k]`` (0 and 0 where not ``todo`` or no pair
    is traced). A path that stays on its reflector, across a fault too (both windows
    then jump with it), has its best lag at 0; one that slipped to another cycle or
    reflector between ``k - g`` and ``k + g`` does not.
    """
    n = pos.shape[0]
    nl = 2 * max_lag + 1
    tmp = np.empty(nl)
    tot = np.empty(nl)
    cnt = np.empty(nl)
    hmax = 0
    for h in range(halves.shape[0]):
        hmax = max(hmax, halves[h])
    wa = np.empty(2 * hmax + 1)
    ma = np.empty(2 * hmax + 1)
    wb = np.empty(2 * hmax + 1 + 2 * max_lag)
    mb = np.empty(2 * hmax + 1 + 2 * max_lag)
    S = np.empty((5, nl))
    mm = np.empty(nl)
    for k in range(n):
        best_lag[k] = 0
        gain[k] = 0.0
        if todo[k] == 0:
            continue
        for li in range(nl):
            tot[li] = 0.0
            cnt[li] = 0.0
        for gi in range(gaps.shape[0]):
            g = gaps[gi]
            a = k - g
            b = k + g
            if a < 0 or b >= n:
                continue
            if math.isnan(pos[a]) or math.isnan(pos[b]):
                continue
            for h in range(halves.shape[0]):
                _lag_ncc_work(data, valid, a, pos[a], b, pos[b], halves[h], max_lag, tmp,
                              wa, wb, ma, mb, S, mm)
                for li in range(nl):
                    if not math.isnan(tmp[li]):
                        tot[li] += tmp[li]
                        cnt[li] += 1.0
        if cnt[max_lag] == 0.0:
            continue
        bl = max_lag
        bv = tot[max_lag] / cnt[max_lag]
        for li in range(nl):
            if cnt[li] >= cnt[max_lag] and cnt[li] > 0.0:
                v = tot[li] / cnt[li]
                if v > bv:
                    bv = v
                    bl = li
        best_lag[k] = bl - max_lag
        gain[k] = bv - tot[max_lag] / cnt[max_lag]


@jit_inline
def _standardise(w, count):
    """Mean 0, RMS 1 over the finite samples of ``w[:count]`` in place; the number of
    finite samples (0: flat or empty, ``w`` left unscaled)."""
    s = 0.0
    m = 0
    for i in range(count):
        if not math.isnan(w[i]):
            s += w[i]
            m += 1
    if m == 0:
        return 0
    mu = s / m
    ss = 0.0
    for i in range(count):
        if not math.isnan(w[i]):
            w[i] -= mu
            ss += w[i] * w[i]
    if ss <= 1e-12 * m:
        return 0
    r = 1.0 / math.sqrt(ss / m)
    for i in range(count):
        w[i] *= r
    return m


#: Alignment error of a sample pair where either sample is missing: that of two
#: uncorrelated unit-variance samples (E (a - b)^2 = 2), so a gap favours no lag
MISS_ERROR = 2.0


@jit
def dtw_through(a, b, i0, k, out, e, D, F):
    """Dynamic warping of two windows: the best alignment through each lag at one sample.

    ``a`` (``na`` samples) and ``b`` (``na + 2 L`` samples, ``L = (out.size - 1) / 2``)
    are standardised (mean 0, RMS 1 over their finite samples); sample ``i`` of ``a``
    at lag ``l`` faces ``b[i + l + L]``, with the squared difference as its error
    (:data:`MISS_ERROR` where either is NaN). The lag may change by one every ``k``
    samples at most (Hale's strain limit ``1 / k``: a shift varying with depth, as
    across a dipping fault plane, is followed; an arbitrary wiggle is not). ``D`` and
    ``F`` accumulate the least error from the top and from the bottom; the least total
    error of an alignment through lag ``l`` at sample ``i0`` is ``D + F - e`` there.

    ``out[l + L]`` = 1 - that error / (2 na): about the correlation along the best
    alignment (1 = identical, 0 = uncorrelated). ``out`` all NaN when ``a`` or ``b``
    is flat or has fewer than ``na // 2 + 1`` finite samples. ``e``, ``D``, ``F``: work
    arrays of shape at least ``(na, 2 L + 1)``. ``a`` and ``b`` are modified.
    """
    na = a.shape[0]
    nl = out.shape[0]
    ma = _standardise(a, na)
    mb = _standardise(b, b.shape[0])
    if ma < na // 2 + 1 or mb < na // 2 + 1:
        for li in range(nl):
            out[li] = math.nan
        return
    for i in range(na):
        for li in range(nl):
            x = a[i]
            y = b[i + li]
            if math.isnan(x) or math.isnan(y):
                e[i, li] = MISS_ERROR
            else:
                e[i, li] = (x - y) * (x - y)
    inf = math.inf
    # from the top
    for li in range(nl):
        D[0, li] = e[0, li]
    for i in range(1, na):
        for li in range(nl):
            best = D[i - 1, li]
            if i >= k:
                run = 0.0
                for j in range(i - k + 1, i):
                    run += e[j, li]
                if li > 0:
                    v = D[i - k, li - 1] + run
                    best = min(best, v)
                if li < nl - 1:
                    v = D[i - k, li + 1] + run
                    best = min(best, v)
            D[i, li] = e[i, li] + best
    # from the bottom
    for li in range(nl):
        F[na - 1, li] = e[na - 1, li]
    for i in range(na - 2, -1, -1):
        for li in range(nl):
            best = F[i + 1, li]
            if i + k <= na - 1:
                run = 0.0
                for j in range(i + 1, i + k):
                    run += e[j, li]
                if li > 0:
                    v = F[i + k, li - 1] + run
                    best = min(best, v)
                if li < nl - 1:
                    v = F[i + k, li + 1] + run
                    best = min(best, v)
            F[i, li] = e[i, li] + best
    for li in range(nl):
        c = D[i0, li] + F[i0, li] - e[i0, li]
        out[li] = 1.0 - c / (2.0 * na) if c < inf else math.nan


@jit
def dtw_consensus_scores(data, valid, near_t, near_y, far_t, far_y, halves, max_lag, k,
                         out, count):
    """Like :func:`consensus_scores`, with the dynamic warping of :func:`dtw_through`
    instead of the rigid-lag correlation: for every far trace ``f``, near trace ``i`` and
    half height ``h``, the window of ``2 h + 1`` samples of ``near_t[i]`` centred on
    ``near_y[i]`` is warped against trace ``far_t[f]`` around ``far_y[f]`` (the
    near-side trend), lags ``-max_lag .. max_lag`` at the centre sample (the horizon),
    strain ``1 / k``. ``out[f, l + max_lag]`` sums the scores (about correlations),
    ``count`` the terms.
    """
    nl = 2 * max_lag + 1
    hmax = 0
    for h in range(halves.shape[0]):
        hmax = max(hmax, halves[h])
    na_max = 2 * hmax + 1
    e = np.empty((na_max, nl))
    D = np.empty((na_max, nl))
    F = np.empty((na_max, nl))
    tmp = np.empty(nl)
    wa_all = np.empty(na_max)
    wb_all = np.empty(na_max + 2 * max_lag)
    for f in range(far_t.shape[0]):
        for li in range(nl):
            out[f, li] = 0.0
            count[f, li] = 0
        for i in range(near_t.shape[0]):
            ra = data[near_t[i]]
            va = valid[near_t[i]]
            rb = data[far_t[f]]
            vb = valid[far_t[f]]
            for h in range(halves.shape[0]):
                half = halves[h]
                na = 2 * half + 1
                wa = wa_all[:na]
                wb = wb_all[:na + 2 * max_lag]
                _window_into(ra, va, near_y[i] - half, na, wa)
                _window_into(rb, vb, far_y[f] - half - max_lag, na + 2 * max_lag, wb)
                dtw_through(wa, wb, half, k, tmp, e, D, F)
                for li in range(nl):
                    if not math.isnan(tmp[li]):
                        out[f, li] += tmp[li]
                        count[f, li] += 1


@jit
def discontinuity_map(data, valid, t0, d, y0, slope, s_lo, n_pairs, gap, zs, half, max_lag,
                      out):
    """Break of continuity between neighbouring traces, row by row: where a fault is.

    Step ``s`` is trace ``t0 + d s`` and the near-side trend there is ``y0 + slope s``.
    ``out[i, j]`` (pair ``i``: steps ``s = s_lo + i`` and ``s + gap``; row ``j``: offset
    ``zs[j]`` samples from the trend) is 1 minus the best :func:`lag_ncc` over lags
    ``-max_lag .. max_lag`` of the windows (half height ``half``) of the two traces
    centred at the trend plus ``zs[j]``: about 0 along continuous reflectors (a small
    lag absorbs their dip against the trend), large across a fault at that depth. NaN
    where a trace is outside the section or the windows cannot be compared.
    """
    n_along = data.shape[0]
    nl = 2 * max_lag + 1
    tmp = np.empty(nl)
    for i in range(n_pairs):
        s = s_lo + i
        ta = t0 + d * s
        tb = ta + d * gap
        for j in range(zs.shape[0]):
            out[i, j] = math.nan
        if ta < 0 or ta >= n_along or tb < 0 or tb >= n_along:
            continue
        for j in range(zs.shape[0]):
            ya = y0 + slope * s + zs[j]
            lag_ncc(data, valid, ta, ya, tb, ya + slope * gap, half, max_lag, tmp)
            best = -2.0
            for li in range(nl):
                if not math.isnan(tmp[li]) and tmp[li] > best:
                    best = tmp[li]
            if best > -2.0:
                out[i, j] = 1.0 - best


@jit
def plane_scores(data, valid, t0, d, y0, slope, s_plane, dip, zs, half, dists, max_lag,
                 out):
    """Correlation versus lag of windows taken on either side of a fault plane, at equal
    distance from it, depth by depth: no window straddles the plane, however it dips.

    Step ``s`` is trace ``t0 + d s``, the near-side trend there ``y0 + slope s``; the
    plane crosses the row at offset ``z`` from the trend at step ``s_plane + dip z``.
    For row ``zs[j]``, distance ``D = dists[i]`` (steps) and lag ``l`` the near trace is
    the step ``floor(s_plane + dip zs[j] - D)`` and its window (half height ``half``) is
    centred at its trend plus ``zs[j]``; the far trace is the step ``ceil(s_plane +
    dip (zs[j] + l) + D)`` -- the same reflector is ``l`` samples deeper past the
    plane, where the plane has moved on by ``dip l`` -- and its window is centred at its
    trend plus ``zs[j] + l``. ``out[i, j, l + max_lag]``: their correlation
    (:func:`lag_ncc` at lag 0; NaN where a trace is outside the section or the windows
    cannot be compared). The lag of the best summed score is the throw (positive: down).
    """
    n_along = data.shape[0]
    one = np.empty(1)
    zero = np.int64(0)
    for i in range(dists.shape[0]):
        for j in range(zs.shape[0]):
            sn = math.floor(s_plane + dip * zs[j] - dists[i])
            tn = t0 + d * sn
            for li in range(2 * max_lag + 1):
                out[i, j, li] = math.nan
                lag = li - max_lag
                sf = math.ceil(s_plane + dip * (zs[j] + lag) + dists[i])
                tf = t0 + d * sf
                if tn < 0 or tn >= n_along or tf < 0 or tf >= n_along:
                    continue
                lag_ncc(data, valid, tn, y0 + slope * sn + zs[j], tf,
                        y0 + slope * sf + zs[j] + lag, half, zero, one)
                out[i, j, li] = one[0]
