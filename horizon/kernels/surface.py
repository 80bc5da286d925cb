"""Numba kernels for surfaces: many 2-D sections of a volume traced in one call.

:func:`trace_sections` traces a batch of sections of a volume ``data[i, j, k]``
(``i`` iline, ``j`` xline, ``k`` sample): for ``axis=0`` the section of line ``l`` is the
crossline ``data[:, l, :]`` (a curve over iline), for ``axis=1`` the inline
``data[l, :, :]`` (a curve over xline). Each section is traced from its own seed in
both directions with :func:`horizon.kernels.march.march_curve` (forward, then backward from the
forward run's first slope; tested equal to those calls made from Python), without
returning to Python between sections: per-section dispatch and array allocations cost
more than tracing a short section, and, holding the GIL, they kept the thread pool
from using the cores.

Sections are read from the user's array (float32 or float64) and scaled on the fly:
a surface needs no volume-sized copy. The other kernels take per-trace statistics in
one pass, scale a block, and flag lateral steps; they take the place of NumPy passes
that each allocated a volume-sized temporary.

Everything takes arrays, scalars and the knobs struct only; ``valid`` conventions as in
:mod:`horizon.kernels.objective`.
"""

from __future__ import annotations

import math

import numpy as np
from numba import prange

from .._numba import (
    jit,
    jit_exact,
    jit_inline,
    jit_internal_no_nan,
    jit_parallel,
    jit_parallel_sized,
)
from .curve import seed_window
from .march import CurveOut, march_curve
from .state import with_amp

#: Volumes of fewer samples take the serial twin of the whole-volume passes
#: (:func:`trace_stats`, :func:`scale_volume`: exact operations, the same outputs either
#: way): a pass over them takes milliseconds, and the parallel kernel costs ~3x more to
#: compile on a cold cache. Not :func:`cubic_at`: its serial twin fuses the taps'
#: multiply-adds differently (1e-15 apart, measured), and tiles must equal in-memory
PARALLEL_MIN_SAMPLES = 1 << 22


@jit_inline
def _read_section(data, scale, valid, allowed, axis, ln, sec, val):
    """Section ``ln`` of ``data`` and its validity into the contiguous ``sec``, ``val``
    (what the march is compiled for), scaled; samples that are not valid read as 0."""
    ns = data.shape[2]
    full_valid = valid.shape[0] > 0
    for t in range(sec.shape[0]):
        i = t if axis == 0 else ln
        j = ln if axis == 0 else t
        if full_valid:
            for s in range(ns):
                ok = valid[i, j, s]
                val[t, s] = ok
                sec[t, s] = float(data[i, j, s]) * scale if ok != 0 else 0.0
        else:
            # every sample of an allowed trace is finite and valid
            a = allowed[i, j]
            for s in range(ns):
                val[t, s] = a
                sec[t, s] = float(data[i, j, s]) * scale if a != 0 else 0.0


@jit_inline
def _march_out(steps, ncoef, E):
    """C-contiguous outputs of marches of up to ``steps`` steps (not recorded)."""
    return CurveOut(np.full(steps + 1, np.nan), np.ones(steps + 1), np.ones(steps + 1),
                    np.zeros(steps + 1, np.uint8), np.zeros(steps, np.int64),
                    np.zeros(steps, np.int64), np.zeros(steps), np.zeros(steps, np.bool_),
                    np.zeros((steps, ncoef)), np.zeros(steps), np.zeros(steps, np.int64),
                    np.zeros((0, E)), np.zeros((0, 1, ncoef)))


@jit_inline
def _trace_one(sec, val, t0, y0, max_length, k, qn, quality_w, out, pos_k, q_k, f_k):
    """Trace one section from ``(t0, y0)``, forward then backward from the forward
    run's first slope, into the rows ``pos_k``, ``q_k``, ``f_k``. ``out``: the march's
    outputs for the longest run (:func:`_march_out`), reused by every run: a run writes
    every point and segment it returns before they are read."""
    n = sec.shape[0]
    ref0 = np.empty(2 * k.W + 1)
    amp = seed_window(sec[t0], y0, k.W, k.omega, max(k.omega, 1), k.demean, ref0)
    ka = with_amp(k, amp)
    pos_k[t0] = y0
    init_slope = 0.0
    for d in (1, -1):
        steps = n - 1 - t0 if d > 0 else t0
        if max_length >= 0:
            steps = min(steps, max_length)
        if steps <= 0:
            continue
        _stop, m, n_seg = march_curve(sec, val, t0, y0, d, steps, init_slope, ka, ref0, out)
        if d > 0 and n_seg > 0:
            init_slope = -out.seg_coef[0, 0] / k.dt
        for r in range(1, m + 1):
            t = t0 + d * r
            pos_k[t] = out.pos[r]
            q_k[t] = (out.sim_nb[r] + quality_w * out.sim_an[r]) * qn
            f_k[t] = out.flags[r]


@jit
def trace_sections(data, scale, valid, allowed, axis, lines, t_seeds, y_seeds, max_length,
                   k, quality_w, out_pos, out_q, out_f):
    """Trace sections ``lines[k]`` of ``data`` from ``(t_seeds[k], y_seeds[k])``.

    Parameters
    ----------
    data : float32 or float64 (n_il, n_xl, n_samples), C-contiguous
        Amplitudes, as the user gave them (no volume-sized scaled copy is made).
    scale : float
        Factor applied to ``data`` as a section is read; samples that are not valid
        read as 0.
    valid : uint8 (n_il, n_xl, n_samples) or (0, 0, 0)
        Per-sample validity; the empty array means "every sample of an allowed trace
        is valid" (then ``allowed`` decides).
    allowed : uint8 (n_il, n_xl)
        Traces that may be used.
    axis : int
        0: sections are crosslines (over iline); 1: inlines (over xline).
    lines, t_seeds : int64 (n_lines,)
        Section index and the seed's index along the section.
    y_seeds : float64 (n_lines,)
        The seed's sample position.
    max_length : int
        Largest number of steps per direction (-1: unlimited).
    k : Knobs
        The march's knobs (:func:`horizon.kernels.state.make_knobs`); ``k.amp`` is
        replaced by each section's own event scale.
    quality_w : float
        Weight of the anchor similarity in the quality ``(nb + w an) / (1 + w)``.
    out_pos, out_q : float64 (n_lines, n_along)
        Output: sample position and quality per point (NaN where not traced; the seed
        point's quality is NaN, the caller knows it).
    out_f : uint8 (n_lines, n_along)
        Output: flags.
    """
    n_il, n_xl, ns = data.shape
    n = n_il if axis == 0 else n_xl
    sec = np.empty((n, ns))
    val = np.empty((n, ns), np.uint8)
    # one set of march outputs for every run (fresh ones per run were ~600 MB of zeroed
    # memory over a 1,200^2 surface)
    out = _march_out(max(n - 1, 0), k.ncoef, k.E)
    qn = 1.0 / (1.0 + quality_w)
    for kk in range(lines.shape[0]):
        t0 = t_seeds[kk]
        y0 = y_seeds[kk]
        for t in range(n):
            out_pos[kk, t] = np.nan
            out_q[kk, t] = np.nan
            out_f[kk, t] = 0
        _read_section(data, scale, valid, allowed, axis, lines[kk], sec, val)
        ky = int(np.rint(y0))
        if ky < 0 or ky >= ns or val[t0, ky] == 0:
            continue
        _trace_one(sec, val, t0, y0, max_length, k, qn, quality_w, out, out_pos[kk],
                   out_q[kk], out_f[kk])


@jit_internal_no_nan  # finite samples only: a max/min that vectorises
def _finite_max_min(arr, i, j):
    """Maximum and minimum of the trace ``arr[i, j]``, every sample of it finite."""
    hi = arr[i, j, 0]
    lo = hi
    for s in range(1, arr.shape[2]):
        v = arr[i, j, s]
        hi = max(hi, v)
        lo = min(lo, v)
    return float(hi), float(lo)


@jit_parallel_sized(PARALLEL_MIN_SAMPLES)
def trace_stats(arr):
    """Per-trace maximum and minimum over the non-NaN samples of ``arr`` (n_il, n_xl,
    n_samples) (NaN where a trace has none; an infinite sample shows as such), and
    whether every sample is finite."""
    n_il, n_xl, ns = arr.shape
    tmax = np.empty((n_il, n_xl))
    tmin = np.empty((n_il, n_xl))
    bad = np.zeros(n_il, np.int64)
    for i in prange(n_il):
        for j in range(n_xl):
            # first the count of non-finite samples (|v| < inf only for a finite v, a
            # comparison that raises no warning without the JIT; an integer sum, it
            # vectorises), then, for the common all-finite trace, a
            # max/min that vectorises too (NaN-free flags): together about half the time
            # of one NaN-aware pass, which does not vectorise
            nonfinite = 0
            for s in range(ns):
                v = arr[i, j, s]
                nonfinite += 0 if abs(v) < np.inf else 1
            bad[i] += nonfinite
            if nonfinite == 0 and ns > 0:
                tmax[i, j], tmin[i, j] = _finite_max_min(arr, i, j)
                continue
            hi = -np.inf
            lo = np.inf
            # a comparison with NaN is false, so NaN never wins
            for s in range(ns):
                v = arr[i, j, s]
                hi = v if v > hi else hi  # noqa: FURB136 (NaN semantics spelled out)
                lo = v if v < lo else lo  # noqa: FURB136
            # every sample NaN <=> nothing moved either bound (a non-NaN sample v
            # leaves lo <= v <= hi)
            if hi == -np.inf and lo == np.inf:
                hi = np.nan
                lo = np.nan
            tmax[i, j] = hi
            tmin[i, j] = lo
    return tmax, tmin, bad.sum() == 0


@jit_parallel_sized(PARALLEL_MIN_SAMPLES)
def scale_volume(arr, scale, allowed, valid, out):
    """``out = arr * scale`` where usable, 0 elsewhere (float64, C-contiguous).

    Usable: ``valid`` when it is given (uint8, the volume's shape), otherwise
    ``allowed`` (uint8 per trace) and a finite sample.
    """
    n_il, n_xl, ns = arr.shape
    full = valid.shape[0] > 0
    for i in prange(n_il):
        for j in range(n_xl):
            a = allowed[i, j] != 0
            for s in range(ns):
                v = float(arr[i, j, s])
                ok = (valid[i, j, s] != 0) if full else (a and math.isfinite(v))
                out[i, j, s] = v * scale if ok else 0.0


@jit  # serial: the first pass is serial and the second skips nearly every point
def lateral_steps(z, tol, radius, min_count):
    """Points with a finite 4-neighbour more than ``tol`` away, or more than ``tol``
    from the median of the finite values of their (2 radius + 1)^2 neighbourhood
    (which must hold at least ``min_count`` values). ``z`` (n_il, n_xl), NaN = none."""
    n_il, n_xl = z.shape
    out = np.zeros((n_il, n_xl), np.bool_)
    for i in range(n_il):
        for j in range(n_xl):
            v = z[i, j]
            if not math.isfinite(v):
                continue
            if i + 1 < n_il and math.isfinite(z[i + 1, j]) and abs(z[i + 1, j] - v) > tol:
                out[i, j] = True
                out[i + 1, j] = True
            if j + 1 < n_xl and math.isfinite(z[i, j + 1]) and abs(z[i, j + 1] - v) > tol:
                out[i, j] = True
                out[i, j + 1] = True
    for i in prange(n_il):  # rows are independent here: each writes only its own
        buf = np.empty((2 * radius + 1) ** 2)
        for j in range(n_xl):
            v = z[i, j]
            if not math.isfinite(v):
                continue
            # the finite neighbourhood values; where they all lie within tol of v (a
            # smooth surface: nearly everywhere) so does their median
            m = 0
            lo = v
            hi = v
            for a in range(max(i - radius, 0), min(i + radius + 1, n_il)):
                for b in range(max(j - radius, 0), min(j + radius + 1, n_xl)):
                    w = z[a, b]
                    if math.isfinite(w):
                        buf[m] = w
                        m += 1
                        lo = min(lo, w)
                        hi = max(hi, w)
            if m < min_count or (hi - v <= tol and v - lo <= tol):
                continue
            # sort by insertion (at most 25 values: cheaper than a sort call, and no
            # allocation per point)
            for k in range(1, m):
                w = buf[k]
                q = k
                while q > 0 and buf[q - 1] > w:
                    buf[q] = buf[q - 1]
                    q -= 1
                buf[q] = w
            med = buf[m // 2] if m % 2 == 1 else 0.5 * (buf[m // 2 - 1] + buf[m // 2])
            if abs(v - med) > tol:
                out[i, j] = True
    return out


@jit_parallel
def cubic_at(vol, z, out):
    """Keys cubic interpolation (``a = -0.5``) of every trace ``vol[i, j, :]`` at
    ``z[i, j]`` (samples; taps beyond the ends read the end sample) into ``out`` (NaN
    where ``z`` is not finite; a NaN tap gives NaN). ``vol`` float32 or float64
    (n_il, n_xl, n_samples), ``z`` and ``out`` float64 (n_il, n_xl). Mirrors
    :func:`horizon.reference.cubic_at` (the taps summed in the same order)."""
    n_il, n_xl, ns = vol.shape
    a = -0.5
    for i in prange(n_il):
        for j in range(n_xl):
            x = z[i, j]
            if not math.isfinite(x):
                out[i, j] = np.nan
                continue
            k = math.floor(x)
            u = x - k
            val = 0.0
            for off in range(-1, 3):
                idx = min(max(k + off, 0), ns - 1)
                d = abs(u - off)
                # products, not ``**``: with pow the float32 and float64
                # specialisations (tiles read on workers, the in-memory array) differed
                # in the last bit (measured), and tiled surfaces must equal in-memory ones
                d2 = d * d
                if d <= 1:
                    w = (a + 2) * (d2 * d) - (a + 3) * d2 + 1
                elif d < 2:
                    w = a * (d2 * d) - 5 * a * d2 + 8 * a * d - 4 * a
                else:
                    w = 0.0
                val += w * float(vol[i, j, idx])
            out[i, j] = val


@jit_exact
def merge_orders(za, qa, fa, zb, qb, fb, tol, flag_disagree, z, q, f, agreement):
    """The merge of the two tracing orders of :func:`horizon.surface._merge`, in one
    pass into ``z``, ``q``, ``f``, ``agreement`` (all (n_il, n_xl); ``z``, ``q``,
    ``agreement`` float64, ``f`` uint8). Returns ``(disagreeing, compared)`` points.

    Where both orders traced a point and agree within ``tol`` (samples) the mean is
    taken (``q``: the mean with a NaN quality as -1) and ``agreement`` is ``1 - 0.5
    dz / max(tol, 1e-9)``; where only one did, its values (agreement 0.6); where they
    disagree, the one of higher quality (NaN as -1; ties to ``a``), flagged
    ``flag_disagree`` (agreement 0.25); elsewhere NaN, 0 and 0. Mirrors the NumPy
    spelling in ``tests/test_surface_kernels.py`` bit for bit (no fast-math).
    """
    ni, nx = za.shape
    den = max(tol, 1e-9)
    n_dis = 0
    n_both = 0
    for i in range(ni):
        for j in range(nx):
            a = za[i, j]
            b = zb[i, j]
            ha = math.isfinite(a)
            hb = math.isfinite(b)
            if ha and hb:
                n_both += 1
                qa0 = _nan_to(qa[i, j], -1.0)
                qb0 = _nan_to(qb[i, j], -1.0)
                dz = abs(a - b)
                if dz <= tol:
                    z[i, j] = 0.5 * (a + b)
                    q[i, j] = 0.5 * (qa0 + qb0)
                    f[i, j] = fa[i, j] | fb[i, j]
                    agreement[i, j] = 1.0 - 0.5 * dz / den
                else:
                    n_dis += 1
                    if qa0 >= qb0:
                        z[i, j] = a
                        q[i, j] = qa[i, j]
                    else:
                        z[i, j] = b
                        q[i, j] = qb[i, j]
                    f[i, j] = fa[i, j] | fb[i, j] | flag_disagree
                    agreement[i, j] = 0.25
            elif ha:
                z[i, j] = a
                q[i, j] = qa[i, j]
                f[i, j] = fa[i, j]
                agreement[i, j] = 0.6
            elif hb:
                z[i, j] = b
                q[i, j] = qb[i, j]
                f[i, j] = fb[i, j]
                agreement[i, j] = 0.6
            else:
                z[i, j] = np.nan
                q[i, j] = np.nan
                f[i, j] = 0
                agreement[i, j] = 0.0
    return n_dis, n_both


@jit_inline
def _nan_to(v, nan):
    """``np.nan_to_num(v, nan=nan)`` of one float64 (infinities to the largest finite)."""
    if math.isnan(v):
        return nan
    if v == np.inf:
        return 1.7976931348623157e308
    if v == -np.inf:
        return -1.7976931348623157e308
    return v


@jit_exact
def confidence_into(q, f, agreement, halve, out):
    """``out`` = the uncalibrated confidence of :func:`horizon.surface._confidence`:
    ``clip(q, 0, 1) * agreement`` (NaN ``q``: 0), halved where ``f & halve``, 0 where
    ``q`` is not finite; all (n_il, n_xl). Bit for bit the NumPy spelling."""
    ni, nx = q.shape
    for i in range(ni):
        for j in range(nx):
            v = q[i, j]
            if not math.isfinite(v):
                out[i, j] = 0.0
                continue
            c = min(max(v, 0.0), 1.0) * agreement[i, j]
            if f[i, j] & halve:
                c = 0.5 * c
            out[i, j] = c
