"""The surface kernels (horizon.kernels.surface) against plain Python / NumPy."""

from __future__ import annotations

import os

import numpy as np
import pytest

import horizon
from horizon import reference as ref
from horizon import surface as S
from horizon.kernels import march as K
from horizon.kernels import surface as KS
from horizon.kernels.curve import seed_window
from horizon.synthetic import seismic_volume
from horizon.trace import _kernel_args, _run_march

#: False in the run of these tests with NUMBA_DISABLE_JIT=1 (tests/test_kernels_nojit.py)
JIT = os.environ.get("NUMBA_DISABLE_JIT", "0") != "1"


@pytest.fixture(scope="module")
def vol():
    v = seismic_volume(14, 16, 120, shape="folded", n_reflectors=3, noise=0.3, seed=4,
                       fault_throw=5.0)
    return v, np.ascontiguousarray(v.data / np.std(v.data))


def _ctx(p, demean=False):
    return S._Ctx(p=p, kargs=_kernel_args(p), demean=demean, quality_w=p.anchor_weight)


def _one_section(p, demean, sec, val, t0, y0):
    """What trace_sections must give for one section: the march called from Python,
    forward then backward (the backward run starts at the forward run's first slope)."""
    n = sec.shape[0]
    pos, q, f = np.full(n, np.nan), np.full(n, np.nan), np.zeros(n, np.uint8)
    if not val[t0, round(y0)]:
        return pos, q, f
    ref0 = np.empty(2 * p.half_window + 1)
    amp = seed_window(sec[t0], y0, p.half_window, p.spline_degree,
                      max(p.spline_degree, 1), demean, ref0)
    pos[t0] = y0
    slope = 0.0
    w = p.anchor_weight
    for d, steps in ((1, n - 1 - t0), (-1, t0)):
        if p.max_length is not None:
            steps = min(steps, p.max_length)
        if steps <= 0:
            continue
        r = _run_march(K, sec, val, t0, y0, d, steps, slope, ref0, demean, amp, p,
                       _kernel_args(p))
        if d > 0 and r["n_seg"] > 0:
            slope = -float(r["seg_coef"][0, 0]) / p.segment_length
        m = r["n_pts"]
        idx = t0 + d * np.arange(1, m + 1)
        pos[idx] = r["pos"][1:m + 1]
        q[idx] = (r["sim_nb"][1:m + 1] + w * r["sim_an"][1:m + 1]) / (1 + w)
        f[idx] = r["flags"][1:m + 1]
    return pos, q, f


@pytest.mark.parametrize("axis", [0, 1])
@pytest.mark.parametrize("per_sample", [False, True])
def test_trace_sections_equals_per_section_march(vol, axis, per_sample):
    v, data = vol
    ni, nx, _ = data.shape
    allowed = np.ones((ni, nx), np.uint8)
    allowed[3, 5] = 0  # a dead trace
    valid = np.broadcast_to(allowed[:, :, None], data.shape).astype(np.uint8)
    if per_sample:
        valid[:, :, 75:] = 0  # invalid samples below 75
    d = data * valid
    p = horizon.TraceParams.seismic(event="peak", max_length=9)
    n_lines = nx if axis == 0 else ni
    lines = np.arange(n_lines)
    t0 = 6
    ys = np.array([v.horizons[1, t0, ln] if axis == 0 else v.horizons[1, ln, t0]
                   for ln in lines])
    pos, q, f = S._trace_sections(_ctx(p), (d, 1.0), valid if per_sample else S._NO_VALID,
                                  allowed, axis, lines, t0, ys, workers=2)
    for k, ln in enumerate(lines):
        sec = np.ascontiguousarray(d[:, ln] if axis == 0 else d[ln])
        val = np.ascontiguousarray(valid[:, ln] if axis == 0 else valid[ln])
        ep, eq, ef = _one_section(p, False, sec, val, t0, float(ys[k]))
        if JIT:  # compiled: bit for bit
            np.testing.assert_array_equal(pos[k], ep)
            np.testing.assert_array_equal(q[k], eq)
        else:  # the interpreted kernels round in another order (run_without_jit)
            np.testing.assert_allclose(pos[k], ep, rtol=0, atol=1e-6)
            np.testing.assert_allclose(q[k], eq, rtol=0, atol=1e-6)
        np.testing.assert_array_equal(f[k], ef)
    assert np.isfinite(pos).sum() > 0.5 * pos.size * (0.5 if per_sample else 1.0)


def test_trace_sections_scales_float32_on_the_fly(vol):
    """Reading float32 samples and scaling them per section gives exactly what a
    scaled float64 copy of the volume gives."""
    v, data = vol
    raw = (data * 3.0).astype(np.float32)
    scaled = raw.astype(np.float64) * (1.0 / 3.0)
    allowed = np.ones(data.shape[:2], np.uint8)
    p = horizon.TraceParams.seismic(event="peak")
    ys = v.horizons[1, :, 7]
    a = S._trace_sections(_ctx(p), (raw, 1.0 / 3.0), S._NO_VALID, allowed, 1,
                          np.arange(data.shape[0]), 7, ys, workers=1)
    b = S._trace_sections(_ctx(p), (scaled, 1.0), S._NO_VALID, allowed, 1,
                          np.arange(data.shape[0]), 7, ys, workers=1)
    for x, y in zip(a, b):
        np.testing.assert_array_equal(x, y)
    assert np.isfinite(a[0]).mean() > 0.9


def test_trace_sections_seed_on_invalid_trace_is_empty(vol):
    _, data = vol
    allowed = np.ones(data.shape[:2], np.uint8)
    allowed[:, 2] = 0
    p = horizon.TraceParams.seismic(event="peak")
    pos, q, f = S._trace_sections(_ctx(p), (data, 1.0), S._NO_VALID, allowed, 1, [4, 5], 2,
                                  [30.0, 30.0], workers=1)
    assert np.isnan(pos).all() and np.isnan(q).all() and not f.any()


@pytest.mark.parametrize("dtype", [np.float32, np.float64])
def test_trace_stats_and_scale_volume(dtype):
    rng = np.random.default_rng(2)
    arr = rng.normal(size=(5, 6, 20)).astype(dtype)
    arr[1, 2] = 0.0
    arr[2, 3, 4] = np.nan
    arr[3, 1] = np.nan
    arr[4, 5, 7] = np.inf  # an infinite sample shows (the NaN-aware path)
    arr[0, 4, 2] = -0.0  # signed zeros: compared equal
    arr[0, 4, 9] = 0.0
    tmax, tmin, all_finite = KS.trace_stats(arr)
    assert not all_finite
    with pytest.warns(RuntimeWarning):  # the all-NaN trace
        want_max = np.nanmax(arr, axis=2).astype(float)
    with pytest.warns(RuntimeWarning):
        want_min = np.nanmin(arr, axis=2).astype(float)
    np.testing.assert_array_equal(tmax, want_max)
    np.testing.assert_array_equal(tmin, want_min)
    assert KS.trace_stats(np.ones((2, 2, 3), dtype))[2]

    allowed = np.ones((5, 6), np.uint8)
    allowed[0, 0] = 0
    out = np.empty(arr.shape)
    KS.scale_volume(arr, 0.5, allowed, S._NO_VALID, out)
    ok = np.isfinite(arr) & (allowed[:, :, None] != 0)
    np.testing.assert_allclose(out, np.where(ok, arr.astype(float) * 0.5, 0.0), rtol=1e-15)
    valid = ok.copy()
    valid[4] = False
    KS.scale_volume(arr, 2.0, allowed, valid.view(np.uint8), out)
    np.testing.assert_allclose(out, np.where(valid, arr.astype(float) * 2.0, 0.0),
                               rtol=1e-15)


def test_lateral_steps_matches_reference():
    rng = np.random.default_rng(5)
    ii, jj = np.mgrid[0:40, 0:30]
    z = 50 + 0.3 * ii - 0.2 * jj + rng.normal(scale=0.3, size=ii.shape)
    z[10:14, 5:9] += 12.0  # a skipped patch
    z[:, 20:] += 6.0  # a fault
    z[rng.random(z.shape) < 0.1] = np.nan
    z[30:, :3] = np.nan
    for tol in (1.0, 3.0, 7.0):
        got = KS.lateral_steps(z, tol, 2, 5)
        want = ref.lateral_steps(z, tol)
        np.testing.assert_array_equal(got, want)
    got = KS.lateral_steps(z, 3.0, 2, 5)
    assert got[10:14, 5:9].any() and got[:, 19:21].any()  # the patch's rim, the fault
    assert not got[20:30, 8:16].any()  # smooth, away from both


@pytest.mark.parametrize("dtype", [np.float32, np.float64])
def test_cubic_at_matches_reference(dtype):
    rng = np.random.default_rng(7)
    vol = rng.normal(size=(9, 7, 30)).astype(dtype)
    vol[2, 3, 10] = np.nan  # a NaN tap makes its points NaN
    z = rng.uniform(-0.5, 29.5, size=(9, 7))
    z[0, :4] = [0.0, 29.0, 28.7, 0.3]  # at and next to both ends (taps clamped)
    z[2, 3] = 10.4
    z[4, 4] = np.nan
    got = S._cubic_at(vol, z)
    want = ref.cubic_at(vol, z)
    assert np.isnan(got[2, 3]) and np.isnan(got[4, 4])
    np.testing.assert_array_equal(np.isnan(got), np.isnan(want))
    np.testing.assert_allclose(got, want, rtol=1e-13, atol=1e-13)
    # at a whole sample the interpolation is the sample itself
    zi = rng.integers(0, 30, size=(9, 7)).astype(float)
    ii, jj = np.mgrid[0:9, 0:7]
    exact = vol[ii, jj, zi.astype(int)].astype(float)
    np.testing.assert_allclose(S._cubic_at(vol, zi), exact, rtol=1e-12, atol=1e-12)


def test_parallel_and_serial_twins_agree():
    # small volumes take the serial twin of the whole-volume passes, large ones the
    # parallel kernel (horizon._numba.jit_parallel_sized): the same outputs, bit for bit
    rng = np.random.default_rng(11)
    arr = rng.normal(size=(7, 5, 33)).astype(np.float32)
    arr[1, 2, 3] = np.nan
    arr[4, 0] = np.nan
    allowed = (rng.random((7, 5)) > 0.2).astype(np.uint8)
    for kernel, args, outs in (
            (KS.trace_stats, (arr,), ()),
            (KS.scale_volume, (arr, 0.7, allowed, S._NO_VALID), (np.empty(arr.shape),))):
        got = []
        for twin in (kernel.serial, kernel.parallel):
            o = tuple(np.full_like(x, -1.0) for x in outs)
            r = twin(*args, *o)
            got.append(o if r is None else r)
        for a, b in zip(*got, strict=True):
            np.testing.assert_array_equal(a, b)


def _merge_numpy(za, qa, fa, zb, qb, fb, tol):
    """The two orders' merge as NumPy spelt it before merge_orders (the reference)."""
    ha, hb = np.isfinite(za), np.isfinite(zb)
    both = ha & hb
    dz = np.where(both, np.abs(za - zb), np.nan)
    agree = both & (dz <= tol)
    disagree = both & ~agree
    z = np.full(za.shape, np.nan)
    q = np.full(za.shape, np.nan)
    f = np.zeros(za.shape, np.uint8)
    qa0 = np.nan_to_num(qa, nan=-1.0)
    qb0 = np.nan_to_num(qb, nan=-1.0)
    z[agree] = 0.5 * (za[agree] + zb[agree])
    q[agree] = 0.5 * (qa0[agree] + qb0[agree])
    f[agree] = fa[agree] | fb[agree]
    only_a = ha & ~hb
    only_b = hb & ~ha
    z[only_a], q[only_a], f[only_a] = za[only_a], qa[only_a], fa[only_a]
    z[only_b], q[only_b], f[only_b] = zb[only_b], qb[only_b], fb[only_b]
    pick_a = disagree & (qa0 >= qb0)
    pick_b = disagree & ~pick_a
    z[pick_a], q[pick_a] = za[pick_a], qa[pick_a]
    z[pick_b], q[pick_b] = zb[pick_b], qb[pick_b]
    f[disagree] = fa[disagree] | fb[disagree] | S.FLAG_DISAGREE
    agreement = np.zeros(za.shape)
    agreement[agree] = 1.0 - 0.5 * dz[agree] / max(tol, 1e-9)
    agreement[only_a | only_b] = 0.6
    agreement[disagree] = 0.25
    return z, q, f, agreement, int(disagree.sum()), int(both.sum())


def _confidence_numpy(q, f, agreement):
    c = np.clip(np.nan_to_num(q, nan=0.0), 0.0, 1.0) * agreement
    c = np.where(f & (S.FLAG_JUMP | S.FLAG_SUSPECT), 0.5 * c, c)
    return np.where(np.isfinite(q), c, 0.0)


def _two_orders(rng, shape=(37, 29)):
    za = 40.0 + rng.normal(scale=0.7, size=shape).cumsum(axis=1) / 3.0
    zb = za + rng.normal(scale=0.4, size=shape)
    zb[rng.random(shape) < 0.1] += 6.0  # disagreements
    za[rng.random(shape) < 0.15] = np.nan
    zb[rng.random(shape) < 0.15] = np.nan
    qa = rng.uniform(-0.2, 1.0, shape)
    qb = rng.uniform(-0.2, 1.0, shape)
    qa[rng.random(shape) < 0.05] = np.nan  # the seed point's NaN quality
    qb[rng.random(shape) < 0.05] = np.nan
    qb[3, 4], qa[3, 4] = qa[3, 4], qa[3, 4]  # a tie
    fa = rng.integers(0, 8, shape).astype(np.uint8)
    fb = rng.integers(0, 8, shape).astype(np.uint8)
    return za, qa, fa, zb, qb, fb


@pytest.mark.parametrize("tol", [0.0, 0.8, 2.5])
def test_merge_orders_equals_numpy(tol):
    rng = np.random.default_rng(3)
    args = _two_orders(rng)
    want = _merge_numpy(*args, tol)
    got = S._merge(*args, tol, 1.0)  # period tol, agree_fraction 1
    for g, w in zip(got[:4], want[:4], strict=True):
        assert g.dtype == w.dtype
        np.testing.assert_array_equal(g, w)
    assert got[4:] == want[4:]
    assert want[4] > 0  # some disagree
    if tol > 0:
        assert want[5] > 2 * want[4]  # most compared agree
    # written over the first order's quality and flags: the same values
    za, qa, fa, zb, qb, fb = (a.copy() for a in args)
    got = S._merge(za, qa, fa, zb, qb, fb, tol, 1.0, inplace=True)
    assert got[1] is qa and got[2] is fa
    for g, w in zip(got[:4], want[:4], strict=True):
        np.testing.assert_array_equal(g, w)


def test_confidence_into_equals_numpy():
    rng = np.random.default_rng(8)
    _z, q, f, agreement, _, _ = _merge_numpy(*_two_orders(rng), 0.8)
    q[0, :3] = [1.7, -0.4, np.inf]  # clipped, clipped, not finite
    np.testing.assert_array_equal(S._confidence(q, f, agreement),
                                  _confidence_numpy(q, f, agreement))
