"""Numba kernel of the section-wide horizon solve (see :mod:`horizon.sectionsolve`).

Many trace pairs at once: the tall-window correlation versus lag of every pair, averaged
over several window heights (one height alone picks a lag one cycle away on many pairs
of a real fault, several reflectors at once do not). Arrays and scalars only; the NumPy
twin is :func:`horizon.reference.sectionsolve.pair_scores_ref`.
"""

from __future__ import annotations

import math

import numpy as np

from ._kernels_faults import _window_into
from ._numba import jit, jit_inline


@jit_inline
def _window_run_sums(row, vrow, y0, count, out, c1, c2):
    """:func:`horizon._kernels_faults._window_into` (the same values, NaN kept), the
    prefix sums of the window and of its squares with NaN as 0 (``c1``, ``c2``, size
    ``count + 1``) and its run of valid samples, in one pass: ``(first, end)`` of the
    valid (non-NaN) samples when they form one run (gaps only at the ends), else
    ``(-1, -1)``; ``(0, 0)``: none valid."""
    n = row.shape[0]
    k0 = math.floor(y0)
    u = y0 - k0
    c1[0] = 0.0
    c2[0] = 0.0
    first = -1
    end = -1
    broken = False
    for i in range(count):
        k = k0 + i
        if k < 0 or k > n - 1 or (k == n - 1 and u > 0.0):
            x = math.nan
        elif k == n - 1:
            x = row[k] if vrow[k] != 0 else math.nan
        elif vrow[k] == 0 or vrow[k + 1] == 0:
            x = math.nan
        else:
            x = (1.0 - u) * row[k] + u * row[k + 1]
        out[i] = x
        if math.isnan(x):
            if first >= 0 and end < 0:
                end = i
            x = 0.0
        elif first < 0:
            first = i
        elif end >= 0:
            broken = True
        c1[i + 1] = c1[i] + x
        c2[i + 1] = c2[i] + x * x
    if broken:
        return -1, -1
    if first < 0:
        return 0, 0
    if end < 0:
        end = count
    return first, end


@jit
def pair_scores(data, valid, ta, ya, tb, yb, halves, max_lag, lag_step, out):
    """Mean over heights of the tall-window correlation versus lag, for many pairs.

    ``out[i, l + max_lag]`` is the mean over ``h`` (NaN terms left out; NaN if all are)
    of the Pearson correlation between the ``2 halves[h] + 1`` samples of trace
    ``ta[i]`` centred at ``ya[i]`` and those of trace ``tb[i]`` centred at ``yb[i] + l``
    (linear interpolation; samples outside the trace or invalid in either window left
    out; NaN where fewer than ``halves[h] + 1`` remain or a window is flat) -- the same
    value as :func:`horizon._kernels_faults.lag_ncc`. The windows of all heights are
    nested around one centre; the cross products of all lags are summed at once, one
    accumulator per lag (no reduction is reordered), the other sums come from prefix
    sums. ``ta, tb`` (n,) int64, ``ya, yb`` (n,) float64 (samples), ``halves`` (m,)
    int64 ascending, ``out`` (n, 2 max_lag + 1) float64. Only the lags ``l`` with ``(l +
    max_lag) % lag_step == 0`` are given (the others are NaN): a coarse scan.
    """
    nl = 2 * max_lag + 1
    nh = halves.shape[0]
    H = halves[nh - 1]
    nw = 2 * H + 1
    nb = nw + 2 * max_lag
    wa = np.empty(nw)
    wb = np.empty(nb)
    pa1 = np.empty(nw + 1)
    pa2 = np.empty(nw + 1)
    p1 = np.empty(nb + 1)
    p2 = np.empty(nb + 1)
    sab = np.empty(nl)
    acc = np.empty(nl)
    cnt = np.empty(nl, np.int64)
    # a coarse scan (lag_step > 1) accumulates its cross products in a compact array
    # over the trace-b window split by phase (sample m at [m % step, m // step]): the
    # loop over the lags reads and writes contiguous memory; the products and their
    # order are those of the one-lag-at-a-time sums
    ncl = (nl - 1) // lag_step + 1
    wbp = np.empty((lag_step, nb // lag_step + 1))
    sabc = np.empty(ncl)
    # the window of trace a (and its prefix sums) is kept from one pair to the next
    # when the pair starts from the same trace and position (the seed reference, the
    # near x far pairs of the fault crossing): ``a_zero`` says whether its NaNs have
    # been set to 0 (the fast path), which the one-lag path must not see
    a_zero = False
    ga0 = 0
    ga1 = 0
    for i in range(ta.shape[0]):
        same_a = i > 0 and ta[i] == ta[i - 1] and ya[i] == ya[i - 1]
        # the windows, their runs of valid samples and their prefix sums in one pass
        if not same_a:
            ga0, ga1 = _window_run_sums(data[ta[i]], valid[ta[i]], ya[i] - H, nw, wa, pa1,
                                        pa2)
            a_zero = False
        gb0, gb1 = _window_run_sums(data[tb[i]], valid[tb[i]], yb[i] - H - max_lag, nb, wb,
                                    p1, p2)
        if ga0 < 0 or gb0 < 0:
            # a gap inside a window (an invalid sample): one lag at a time
            if a_zero:
                _window_into(data[ta[i]], valid[ta[i]], ya[i] - H, nw, wa)
                a_zero = False
            for li in range(nl):
                out[i, li] = _slow_lag(wa, wb, li, halves, H) if li % lag_step == 0 \
                    else math.nan
            continue
        # gaps only at the ends: as zeros they add nothing to the cross products, and
        # every lag's window of valid pairs is one run of samples (NaN outside it)
        if not a_zero:
            for w in range(ga0):
                wa[w] = 0.0
            for w in range(ga1, nw):
                wa[w] = 0.0
            a_zero = True
        for w in range(gb0):
            wb[w] = 0.0
        for w in range(gb1, nb):
            wb[w] = 0.0
        if lag_step > 1:
            for w in range(nb):
                wbp[w % lag_step, w // lag_step] = wb[w]
            for j in range(ncl):
                sabc[j] = 0.0
        for li in range(nl):
            sab[li] = 0.0
            acc[li] = 0.0
            cnt[li] = 0
        prev = -1
        for k in range(nh):
            h = halves[k]
            # the samples of this height not in the previous one, in ascending order:
            # the whole window first, then the two rings either side of the previous
            if prev < 0:
                r0, r1, r2, r3 = H - h, H + h + 1, 0, 0
            else:
                r0, r1, r2, r3 = H - h, H - prev, H + prev + 1, H + h + 1
            if lag_step == 1:
                for w in range(r0, r1):
                    _mac(sab, wa[w], wb, w, nl)
                for w in range(r2, r3):
                    _mac(sab, wa[w], wb, w, nl)
            else:
                for w in range(r0, r1):
                    _mac(sabc, wa[w], wbp[w % lag_step], w // lag_step, ncl)
                for w in range(r2, r3):
                    _mac(sabc, wa[w], wbp[w % lag_step], w // lag_step, ncl)
            if lag_step > 1:
                for j in range(ncl):
                    sab[j * lag_step] = sabc[j]
            prev = h
            for li in range(0, nl, lag_step):
                # the samples w of this height whose pair is valid at lag li
                w0 = max(H - h, ga0, gb0 - li)
                w1 = min(H + h + 1, ga1, gb1 - li)
                m = w1 - w0
                if m < h + 1:
                    continue
                sa = pa1[w1] - pa1[w0]
                saa = pa2[w1] - pa2[w0]
                sb = p1[w1 + li] - p1[w0 + li]
                sbb = p2[w1 + li] - p2[w0 + li]
                ca = saa - sa * sa / m
                cb = sbb - sb * sb / m
                if ca > 1e-12 and cb > 1e-12:
                    acc[li] += (sab[li] - sa * sb / m) / math.sqrt(ca * cb)
                    cnt[li] += 1
        for li in range(nl):
            if li % lag_step != 0 or cnt[li] == 0:
                out[i, li] = math.nan
            else:
                out[i, li] = acc[li] / cnt[li]


@jit_inline
def _mac(acc, a, row, b0, n):
    """``acc[j] += a * row[b0 + j]`` for ``j < n`` (``b0 >= 0``): the cross products of
    one sample of window a with every lag, over a slice of ``row`` (a contiguous view
    with a known start: ~20 % faster than indexing ``row`` at ``b0 + j``, the same
    products and sums)."""
    seg = row[b0: b0 + n]
    for j in range(n):
        acc[j] += a * seg[j]


@jit_inline
def _slow_lag(wa, wb, li, halves, H):
    """The mean over heights at one lag with gaps in the windows (samples left out)."""
    sa = 0.0
    sb = 0.0
    saa = 0.0
    sbb = 0.0
    sab = 0.0
    m = 0
    acc = 0.0
    cnt = 0
    k = 0
    for o in range(H + 1):
        for sgn in range(2):
            if o == 0 and sgn == 1:
                continue
            w = H + o if sgn == 0 else H - o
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
        while k < halves.shape[0] and halves[k] == o:
            if m >= o + 1:
                ca = saa - sa * sa / m
                cb = sbb - sb * sb / m
                if ca > 1e-12 and cb > 1e-12:
                    acc += (sab - sa * sb / m) / math.sqrt(ca * cb)
                    cnt += 1
            k += 1
    return acc / cnt if cnt > 0 else math.nan
