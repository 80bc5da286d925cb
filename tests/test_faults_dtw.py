"""The dynamic-warping kernels of the fault consensus against a plain-NumPy twin."""

import numpy as np
import pytest

from horizon import _kernels_faults as KF
from horizon.reference.dtw import dtw_through_ref


def _run(a, b, i0, k, L):
    out = np.empty(2 * L + 1)
    na = a.size
    e, D, F = (np.empty((na, 2 * L + 1)) for _ in range(3))
    KF.dtw_through(a.copy(), b.copy(), i0, k, out, e, D, F)
    return out


@pytest.mark.parametrize("k", [1, 2, 4])
def test_dtw_through_matches_reference(k):
    rng = np.random.default_rng(k)
    L = 7
    a = rng.standard_normal(31)
    b = rng.standard_normal(31 + 2 * L)
    a[3] = np.nan  # a gap on either side
    b[40:43] = np.nan
    for i0 in (0, 15, 30):
        np.testing.assert_allclose(_run(a, b, i0, k, L), dtw_through_ref(a, b, i0, k, L),
                                   atol=1e-12)


def test_dtw_through_flat_or_empty_is_nan():
    L = 3
    a = np.ones(11)
    b = np.random.default_rng(0).standard_normal(17)
    assert np.isnan(_run(a, b, 5, 2, L)).all()
    a = np.full(11, np.nan)
    a[:4] = [1.0, 2.0, 0.0, 1.0]
    assert np.isnan(_run(a, b, 5, 2, L)).all()


def test_dtw_follows_a_shift_that_changes_with_depth():
    # b is a with a shift of 9 samples above sample 40 and of 3 below (the trace pair
    # across a dipping fault plane): a rigid lag fits one half, the warping both
    rng = np.random.default_rng(1)
    src = np.convolve(rng.standard_normal(200), np.hanning(4), "same")
    L = 12
    a = src[50:131]  # 81 samples
    b = np.empty(81 + 2 * L)
    z = np.arange(b.size) + 50 - L  # source sample of b's first ... last sample
    shift = np.where(np.arange(b.size) - L < 40, 9, 3)
    b[:] = src[np.clip(z - shift, 0, 199)]
    for i0, want in ((8, 9), (70, 3)):
        out = _run(a, b, i0, 2, L)
        assert int(np.nanargmax(out)) - L == want
        assert out[want + L] > 0.9


def test_dtw_consensus_scores_sum_the_pairs():
    rng = np.random.default_rng(2)
    d = rng.standard_normal((12, 80))
    v = np.ones(d.shape, np.uint8)
    v[7, 10:20] = 0
    near_t, near_y = np.array([1, 3]), np.array([40.0, 38.5])
    far_t, far_y = np.array([6, 7, 10]), np.array([41.0, 30.2, 44.0])
    halves, L, k = np.array([6, 10]), 8, 2
    out = np.empty((3, 2 * L + 1))
    cnt = np.empty((3, 2 * L + 1), np.int64)
    KF.dtw_consensus_scores(d, v, near_t, near_y, far_t, far_y, halves, L, k, out, cnt)
    grid = np.arange(80.0)

    def window(t, y0, n):
        x = y0 + np.arange(n)
        w = np.interp(x, grid, d[t])
        k0 = np.floor(x).astype(int)
        bad = (x < 0) | (x > 79)
        k1 = np.clip(k0 + 1, 0, 79)
        k0c = np.clip(k0, 0, 79)
        frac = x - k0
        bad |= (v[t, k0c] == 0) | ((frac > 0) & (v[t, k1] == 0))
        return np.where(bad, np.nan, w)

    for f in range(3):
        tot, c = np.zeros(2 * L + 1), np.zeros(2 * L + 1, int)
        for i in range(2):
            for h in halves:
                wa = window(near_t[i], near_y[i] - h, 2 * h + 1)
                wb = window(far_t[f], far_y[f] - h - L, 2 * h + 1 + 2 * L)
                r = dtw_through_ref(wa, wb, h, k, L)
                tot += np.nan_to_num(r)
                c += np.isfinite(r)
        np.testing.assert_allclose(out[f], tot, atol=1e-10)
        np.testing.assert_array_equal(cnt[f], c)
