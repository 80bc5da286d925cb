"""Seeded correlation auto-tracker, as in seismic interpretation software.

This is the classical amplitude/correlation horizon tracker found in OpendTect,
Petrel and similar packages: snap a seed onto a seismic *event* (peak, trough or
zero crossing), then propagate trace by trace. For each new trace the window of
the already tracked neighbour (``±half_window`` samples around its pick) is
cross-correlated (zero-mean normalised cross-correlation, i.e. Pearson) against
windows of the new trace at integer shifts ``-search .. search`` around the
neighbour's pick; the best shift is snapped to the nearest event of the same
polarity with parabolic sub-sample refinement; the pick is accepted when the best
correlation reaches ``threshold``.

Two entry points:

- :func:`autotrack_section` marches along a 2-D section in both directions.
- :func:`autotrack_volume` grows a surface through a 3-D volume by a best-first
  seeded flood fill (priority queue on correlation, as OpendTect's tracker does),
  entirely inside a Numba kernel.

All positions are in *samples* (index units along the time/depth axis); picks are
``float64`` with ``NaN`` where nothing was tracked.
"""

from __future__ import annotations

import numbers

import numpy as np

from horizon._numba import jit
from horizon.errors import DataError, ParameterError, SeedError

__all__ = ["EVENTS", "autotrack_section", "autotrack_volume"]

#: Event names accepted by the trackers and the integer codes the kernels use.
#: ``"zc+"`` is the +/- zero crossing (amplitude goes from positive to negative
#: with increasing sample; OpendTect's "Zero Crossing +-"), ``"zc-"`` the -/+ one.
EVENTS = {"none": 0, "peak": 1, "trough": 2, "zc+": 3, "zc-": 4, "zc+-": 3, "zc-+": 4}

_EV_NONE, _EV_PEAK, _EV_TROUGH, _EV_ZCPM, _EV_ZCMP = 0, 1, 2, 3, 4

#: Radius (samples) of the event snap after the correlation search.
_SNAP_RADIUS = 2


# --------------------------------------------------------------------------- kernels


@jit
def _interp(trace, x):
    """Linear interpolation of ``trace`` at float position ``x``; NaN outside."""
    n = trace.shape[0]
    if not (x >= 0.0 and x <= n - 1):  # also catches NaN
        return np.nan
    i = int(np.floor(x))
    if i >= n - 1:
        return float(trace[n - 1])
    f = x - i
    return (1.0 - f) * trace[i] + f * trace[i + 1]


@jit
def _fill_window(trace, center, hw, out):
    """Fill ``out`` (2*hw+1,) with ``trace`` at ``center + k``; False if invalid.

    Invalid means the window leaves the trace or contains NaN.
    """
    n = trace.shape[0]
    if not (center - hw >= 0.0 and center + hw <= n - 1):
        return False
    i0 = int(np.floor(center))
    f = center - i0
    for k in range(2 * hw + 1):
        i = i0 - hw + k
        if f == 0.0 or i >= n - 1:
            v = float(trace[i])
        else:
            v = (1.0 - f) * trace[i] + f * trace[i + 1]
        if np.isnan(v):
            return False
        out[k] = v
    return True


@jit
def _ncc(a, b):
    """Zero-mean normalised cross-correlation of two equal-length vectors.

    Returns 0 when either vector is constant.
    """
    m = a.shape[0]
    sa = 0.0
    sb = 0.0
    for k in range(m):
        sa += a[k]
        sb += b[k]
    ma = sa / m
    mb = sb / m
    sab = 0.0
    saa = 0.0
    sbb = 0.0
    for k in range(m):
        da = a[k] - ma
        db = b[k] - mb
        sab += da * db
        saa += da * da
        sbb += db * db
    den = np.sqrt(saa * sbb)
    if den <= 1e-300:
        return 0.0
    return sab / den


@jit
def _ncc_at(trace_a, pa, trace_b, pb, hw):
    """NCC between the windows of two traces at float positions (NaN if invalid)."""
    wa = np.empty(2 * hw + 1)
    wb = np.empty(2 * hw + 1)
    if not _fill_window(trace_a, pa, hw, wa):
        return np.nan
    if not _fill_window(trace_b, pb, hw, wb):
        return np.nan
    return _ncc(wa, wb)


@jit
def _parabolic_offset(ym, y0, yp):
    """Vertex offset in [-0.5, 0.5] of the parabola through (-1, ym), (0, y0), (1, yp)."""
    den = ym - 2.0 * y0 + yp
    if den == 0.0 or np.isnan(den):
        return 0.0
    off = 0.5 * (ym - yp) / den
    if off > 0.5:
        off = 0.5
    elif off < -0.5:
        off = -0.5
    return off


@jit
def _snap(trace, x, radius, event):
    """Nearest event of the given type to float position ``x`` within ``radius``.

    Peaks/troughs are refined by a parabola through three samples, zero crossings
    by linear interpolation. Returns NaN if no such event lies within ``radius``
    samples of ``x``; ``event == 0`` returns ``x`` unchanged.
    """
    if event == _EV_NONE:
        return x
    n = trace.shape[0]
    best = np.nan
    bestd = np.inf
    c = int(np.floor(x + 0.5))
    lo = c - radius - 1
    hi = c + radius + 1
    lo = max(lo, 0)
    hi = min(hi, n - 1)
    if event == _EV_PEAK or event == _EV_TROUGH:
        sgn = 1.0 if event == _EV_PEAK else -1.0
        for i in range(max(lo, 1), min(hi, n - 2) + 1):
            ym = sgn * trace[i - 1]
            y0 = sgn * trace[i]
            yp = sgn * trace[i + 1]
            if y0 >= ym and y0 > yp:  # strict on one side: plateaus counted once
                pos = i + _parabolic_offset(ym, y0, yp)
                d = abs(pos - x)
                if d <= radius and d < bestd:
                    bestd = d
                    best = pos
    else:
        for i in range(lo, hi):
            a = trace[i]
            b = trace[i + 1]
            if event == _EV_ZCPM:
                hit = a > 0.0 and b <= 0.0
            else:
                hit = a < 0.0 and b >= 0.0
            if hit:
                pos = i + a / (a - b)
                d = abs(pos - x)
                if d <= radius and d < bestd:
                    bestd = d
                    best = pos
    return best


@jit
def _track_step(trace_a, pa, trace_b, search, hw, event, snap_radius, max_step, wa, wb):
    """Predict the pick on ``trace_b`` from the pick ``pa`` on ``trace_a``.

    Returns ``(pick, corr)``; ``pick`` is NaN when the step fails (invalid source
    window, no valid candidate, no event to snap to, or jump beyond ``max_step``).
    ``corr`` is the best NCC of the integer-shift search (NaN if none valid).
    The threshold test is left to the caller. ``wa``/``wb`` are scratch buffers
    of length ``2*hw+1``.
    """
    if not _fill_window(trace_a, pa, hw, wa):
        return np.nan, np.nan
    nd = 2 * search + 1
    best_d = 0
    best_c = -np.inf
    cs = np.empty(nd)
    for k in range(nd):
        d = k - search
        if _fill_window(trace_b, pa + d, hw, wb):
            c = _ncc(wa, wb)
            cs[k] = c
            if c > best_c:
                best_c = c
                best_d = d
        else:
            cs[k] = np.nan
    if best_c == -np.inf:
        return np.nan, np.nan
    kb = best_d + search
    if event == _EV_NONE:
        # Sub-sample shift from a parabola through the correlation maximum.
        off = 0.0
        if kb > 0 and kb < nd - 1 and not np.isnan(cs[kb - 1]) and not np.isnan(cs[kb + 1]):
            off = _parabolic_offset(cs[kb - 1], cs[kb], cs[kb + 1])
        pick = pa + best_d + off
    else:
        pick = _snap(trace_b, pa + best_d, snap_radius, event)
        if np.isnan(pick):
            return np.nan, best_c
    if max_step > 0.0 and abs(pick - pa) > max_step:
        return np.nan, best_c
    # the new pick must itself carry a valid window to be usable further on
    if not _fill_window(trace_b, pick, hw, wb):
        return np.nan, best_c
    return pick, best_c


@jit
def _autotrack_section_kernel(section, t0, p0, search, hw, threshold, event, snap_radius,
                              max_step, picks, corr):
    """March from the (already snapped) seed ``(t0, p0)`` in both directions.

    Fills ``picks`` and ``corr`` (n_traces,) in place (NaN = not tracked); the seed
    gets correlation 1.
    """
    n_tr = section.shape[0]
    wa = np.empty(2 * hw + 1)
    wb = np.empty(2 * hw + 1)
    picks[t0] = p0
    corr[t0] = 1.0
    for direction in (1, -1):
        t = t0
        p = p0
        while True:
            tn = t + direction
            if tn < 0 or tn >= n_tr:
                break
            pn, c = _track_step(section[t], p, section[tn], search, hw, event,
                                snap_radius, max_step, wa, wb)
            if np.isnan(pn) or not (c >= threshold):
                break
            picks[tn] = pn
            corr[tn] = c
            t = tn
            p = pn


# ---- binary heap on parallel arrays: max-corr first, FIFO among ties (deterministic)


@jit
def _heap_less(hc, hs, a, b):
    """Entry ``a`` has priority over ``b``: larger corr, then smaller sequence."""
    if hc[a] > hc[b]:
        return True
    if hc[a] < hc[b]:
        return False
    return hs[a] < hs[b]


@jit
def _heap_swap(hc, hs, hn, hp, a, b):
    hc[a], hc[b] = hc[b], hc[a]
    hs[a], hs[b] = hs[b], hs[a]
    hn[a], hn[b] = hn[b], hn[a]
    hp[a], hp[b] = hp[b], hp[a]


@jit
def _heap_push(hc, hs, hn, hp, size, c, s, node, pick):
    i = size
    hc[i] = c
    hs[i] = s
    hn[i] = node
    hp[i] = pick
    while i > 0:
        parent = (i - 1) // 2
        if _heap_less(hc, hs, i, parent):
            _heap_swap(hc, hs, hn, hp, i, parent)
            i = parent
        else:
            break
    return size + 1


@jit
def _heap_pop(hc, hs, hn, hp, size):
    """Remove the top entry (caller reads index 0 first); returns the new size."""
    size -= 1
    if size > 0:
        _heap_swap(hc, hs, hn, hp, 0, size)
        i = 0
        while True:
            l = 2 * i + 1
            r = l + 1
            m = i
            if l < size and _heap_less(hc, hs, l, m):
                m = l
            if r < size and _heap_less(hc, hs, r, m):
                m = r
            if m == i:
                break
            _heap_swap(hc, hs, hn, hp, i, m)
            i = m
    return size


@jit
def _autotrack_volume_kernel(volume, i0, j0, p0, search, hw, threshold, event, snap_radius,
                             surface, corr):
    """Best-first seeded flood fill over 4-neighbours.

    Every accepted node pushes predictions for its untracked 4-neighbours
    (correlation search against its own window + event snap); the best
    prediction in the queue is accepted next, once per node. Fills ``surface``
    and ``corr`` (n_il, n_xl) in place; returns the number of tracked nodes.
    """
    n_il = volume.shape[0]
    n_xl = volume.shape[1]
    n = n_il * n_xl
    cap = 4 * n + 1
    hc = np.empty(cap)
    hs = np.empty(cap, dtype=np.int64)
    hn = np.empty(cap, dtype=np.int64)
    hp = np.empty(cap)
    done = np.zeros(n, dtype=np.bool_)
    wa = np.empty(2 * hw + 1)
    wb = np.empty(2 * hw + 1)
    di = (1, -1, 0, 0)
    dj = (0, 0, 1, -1)
    size = 0
    seq = 0
    size = _heap_push(hc, hs, hn, hp, size, 2.0, seq, i0 * n_xl + j0, p0)
    seq += 1
    n_done = 0
    while size > 0:
        c = hc[0]
        node = hn[0]
        pick = hp[0]
        size = _heap_pop(hc, hs, hn, hp, size)
        if done[node]:
            continue
        done[node] = True
        n_done += 1
        i = node // n_xl
        j = node - i * n_xl
        surface[i, j] = pick
        corr[i, j] = min(c, 1.0)
        for k in range(4):
            ni = i + di[k]
            nj = j + dj[k]
            if ni < 0 or ni >= n_il or nj < 0 or nj >= n_xl:
                continue
            nn = ni * n_xl + nj
            if done[nn]:
                continue
            pn, cn = _track_step(volume[i, j], pick, volume[ni, nj], search, hw, event,
                                 snap_radius, 0.0, wa, wb)
            if np.isnan(pn) or not (cn >= threshold):
                continue
            size = _heap_push(hc, hs, hn, hp, size, cn, seq, nn, pn)
            seq += 1
    return n_done


# --------------------------------------------------------------------------- wrappers


def _check_int(name, value, minimum):
    if isinstance(value, bool) or not isinstance(value, numbers.Integral) or value < minimum:
        raise ParameterError(f"{name} must be an integer >= {minimum}, got {value!r}")
    return int(value)


def _check_common(search, half_window, threshold, event):
    search = _check_int("search", search, 0)
    half_window = _check_int("half_window", half_window, 1)
    try:
        threshold = float(threshold)
    except (TypeError, ValueError):
        raise ParameterError(f"threshold must be a number in [-1, 1], got {threshold!r}") from None
    if not -1.0 <= threshold <= 1.0:
        raise ParameterError(f"threshold must be in [-1, 1] (an NCC value), got {threshold}")
    if not isinstance(event, str) or event.lower() not in EVENTS:
        raise ParameterError(
            f"event must be one of 'peak', 'trough', 'zc+', 'zc-', 'none', got {event!r}"
        )
    return search, half_window, threshold, EVENTS[event.lower()]


def _as_float_array(data, name, ndim):
    arr = np.asarray(data)
    if arr.ndim != ndim:
        raise DataError(f"{name} must be a {ndim}-D array, got shape {arr.shape}")
    if arr.dtype not in (np.float32, np.float64):
        arr = arr.astype(np.float64)
    arr = np.ascontiguousarray(arr)
    if arr.size == 0:
        raise DataError(f"{name} is empty (shape {arr.shape})")
    return arr


def _snap_seed(trace, sample, search, half_window, event, where):
    n = trace.shape[0]
    if not 0.0 <= sample <= n - 1:
        raise SeedError(f"seed sample {sample} is outside the trace [0, {n - 1}] ({where})")
    radius = max(search, _SNAP_RADIUS)
    p0 = float(_snap(trace, sample, radius, event))
    if np.isnan(p0):
        raise SeedError(
            f"no event of the requested type within {radius} samples of the seed "
            f"sample {sample} ({where}); move the seed or use event='none'"
        )
    wa = np.empty(2 * half_window + 1)
    if not _fill_window(trace, p0, half_window, wa):
        raise SeedError(
            f"the seed window (±{half_window} samples around {p0:.2f}, {where}) leaves the "
            f"trace or contains NaN; move the seed or reduce half_window"
        )
    return p0


def autotrack_section(section, seed, *, search=4, half_window=8, threshold=0.6, event="peak",
                      max_step=None):
    """Track a horizon through a 2-D seismic section from one seed.

    Parameters
    ----------
    section : array_like of shape (n_traces, n_samples)
        Amplitudes; axis 0 is the trace (along) axis, axis 1 time/depth samples.
        NaN marks dead or missing samples (tracking stops at them).
    seed : tuple (int, float)
        ``(trace_index, sample)``; the sample may be fractional. The seed is first
        snapped to the nearest event of type ``event`` within ``max(search, 2)``
        samples.
    search : int, default 4
        Half width (samples) of the integer-shift correlation search.
    half_window : int, default 8
        Correlation window is ``2*half_window + 1`` samples centred on the pick.
    threshold : float, default 0.6
        Minimum zero-mean NCC to accept a pick; a direction stops at the first
        trace below it.
    event : {"peak", "trough", "zc+", "zc-", "none"}, default "peak"
        Event picked: amplitude maximum, minimum, +/- zero crossing, -/+ zero
        crossing, or none (sub-sample correlation maximum, no snapping). After the
        shift search the pick is snapped to the event within ±2 samples.
    max_step : float, optional
        Largest accepted pick change (samples) between neighbouring traces; a
        larger jump stops the direction. ``None``: no limit beyond the search.

    Returns
    -------
    picks : ndarray of shape (n_traces,), float64
        Sub-sample pick (samples) per trace, NaN where not tracked.

    Raises
    ------
    SeedError
        Seed outside the section, no event near it, or its window invalid.
    """
    search, half_window, threshold, ev = _check_common(search, half_window, threshold, event)
    sec = _as_float_array(section, "section", 2)
    try:
        t0, s0 = seed
        s0 = float(s0)
    except (TypeError, ValueError):
        raise SeedError(f"seed must be (trace_index, sample), got {seed!r}") from None
    if int(t0) != t0 or not 0 <= int(t0) < sec.shape[0]:
        raise SeedError(f"seed trace index {t0!r} is not an integer in [0, {sec.shape[0] - 1}]")
    t0 = int(t0)
    if max_step is None:
        ms = 0.0
    else:
        ms = float(max_step)
        if not ms > 0:
            raise ParameterError(f"max_step must be > 0 samples or None, got {max_step!r}")
    p0 = _snap_seed(sec[t0], s0, search, half_window, ev, f"trace {t0}")
    picks = np.full(sec.shape[0], np.nan)
    corr = np.full(sec.shape[0], np.nan)
    _autotrack_section_kernel(sec, t0, p0, search, half_window, threshold, ev, _SNAP_RADIUS,
                              ms, picks, corr)
    return picks


def autotrack_volume(volume, seed, *, search=4, half_window=8, threshold=0.6, event="peak"):
    """Grow a horizon surface through a 3-D volume from one seed.

    Best-first seeded flood fill (as OpendTect's horizon tracker): starting from the
    snapped seed, every tracked trace predicts each untracked 4-neighbour
    (inline ±1, crossline ±1) by searching integer shifts ``-search..search`` for the
    best zero-mean NCC between its own window and the neighbour's, then snapping to
    the event within ±2 samples. Predictions above ``threshold`` enter a priority
    queue keyed on correlation; the most correlated one is accepted next (FIFO
    among ties, so the result is deterministic). A trace is accepted at most once,
    from the neighbour that predicts it best at the time it is reached. The whole
    fill runs in one Numba kernel.

    Parameters
    ----------
    volume : array_like of shape (n_il, n_xl, n_samples)
        Amplitudes, float32 or float64 (other dtypes are converted to float64;
        C-contiguous input is used without a copy). NaN marks missing samples.
    seed : tuple (int, int, float)
        ``(il_index, xl_index, sample)``; the sample may be fractional.
    search, half_window, threshold, event
        As in :func:`autotrack_section`.

    Returns
    -------
    surface : ndarray of shape (n_il, n_xl), float64
        Sub-sample pick (samples) per trace, NaN where not tracked.
    correlation : ndarray of shape (n_il, n_xl), float64
        NCC with which each pick was accepted (1 at the seed), NaN where not tracked.

    Raises
    ------
    SeedError
        Seed outside the volume, no event near it, or its window invalid.
    """
    search, half_window, threshold, ev = _check_common(search, half_window, threshold, event)
    vol = _as_float_array(volume, "volume", 3)
    try:
        i0, j0, s0 = seed
        s0 = float(s0)
    except (TypeError, ValueError):
        raise SeedError(f"seed must be (il_index, xl_index, sample), got {seed!r}") from None
    for name, v, n in (("il_index", i0, vol.shape[0]), ("xl_index", j0, vol.shape[1])):
        if int(v) != v or not 0 <= int(v) < n:
            raise SeedError(f"seed {name} {v!r} is not an integer in [0, {n - 1}]")
    i0, j0 = int(i0), int(j0)
    p0 = _snap_seed(vol[i0, j0], s0, search, half_window, ev, f"trace ({i0}, {j0})")
    surface = np.full(vol.shape[:2], np.nan)
    corr = np.full(vol.shape[:2], np.nan)
    _autotrack_volume_kernel(vol, i0, j0, p0, search, half_window, threshold, ev, _SNAP_RADIUS,
                             surface, corr)
    return surface, corr
