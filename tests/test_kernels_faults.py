"""Kernels of the fault consensus and of the structure-oriented smoothing against their
plain-NumPy twins in horizon.reference."""

import numpy as np
import pytest

from horizon import _kernels_faults as KF
from horizon import _kernels_structure as KS
from horizon import reference as R


@pytest.fixture
def section():
    rng = np.random.default_rng(3)
    d = rng.standard_normal((16, 90))
    v = np.ones(d.shape, np.uint8)
    v[5, 30:36] = 0  # a masked stretch
    v[9, :] = 0  # a dead trace
    return d, v


@pytest.mark.parametrize("ya,yb", [(40.3, 44.6), (4.0, 80.2), (60.0, 89.0), (0.0, 0.0),
                                   (33.5, 31.25)])
def test_lag_ncc_matches_reference(section, ya, yb):
    d, v = section
    for ta, tb in ((2, 5), (5, 2), (3, 9)):
        out = np.empty(2 * 12 + 1)
        KF.lag_ncc(d, v, ta, ya, tb, yb, 7, 12, out)
        ref = R.lag_ncc_ref(d, v, ta, ya, tb, yb, 7, 12)
        np.testing.assert_array_equal(np.isnan(out), np.isnan(ref))
        np.testing.assert_allclose(out[np.isfinite(out)], ref[np.isfinite(ref)], atol=1e-12)
    # trace 9 is dead: nothing to correlate
    out = np.empty(25)
    KF.lag_ncc(d, v, 2, 40.0, 9, 40.0, 7, 12, out)
    assert np.isnan(out).all()


def test_lag_ncc_finds_a_known_shift():
    rng = np.random.default_rng(0)
    row = rng.standard_normal(200)
    d = np.vstack([row, np.roll(row, 13)])
    v = np.ones(d.shape, np.uint8)
    out = np.empty(41)
    KF.lag_ncc(d, v, 0, 100.0, 1, 100.0, 20, 20, out)
    assert np.argmax(out) - 20 == 13
    assert out[20 + 13] == pytest.approx(1.0)


def test_consensus_scores_match_reference(section):
    d, v = section
    near_t = np.array([1, 3, 14])
    near_y = np.array([40.0, 41.5, 38.2])
    far_t = np.array([6, 8, 9, 12])
    far_y = np.array([43.0, 44.2, 40.0, 2.0])
    halves = np.array([5, 10])
    out = np.empty((4, 21))
    cnt = np.empty((4, 21), np.int64)
    KF.consensus_scores(d, v, near_t, near_y, far_t, far_y, halves, 10, out, cnt)
    ro, rc = R.consensus_scores_ref(d, v, near_t, near_y, far_t, far_y, halves, 10)
    np.testing.assert_allclose(out, ro, atol=1e-12)
    np.testing.assert_array_equal(cnt, rc)


def test_path_checks_match_reference(section):
    d, v = section
    pos = 45.0 + 0.3 * np.arange(16)
    pos[11] = np.nan
    gaps = np.array([1, 3])
    halves = np.array([6, 12])
    c0 = np.empty(16)
    KF.lag0_scores(d, v, pos, gaps, halves, 2, c0)
    ref = R.lag0_scores_ref(d, v, pos, gaps, halves, 2)
    np.testing.assert_array_equal(np.isnan(c0), np.isnan(ref))
    np.testing.assert_allclose(c0[np.isfinite(c0)], ref[np.isfinite(ref)], atol=1e-12)
    todo = (np.arange(16) % 2).astype(np.uint8)
    bl = np.empty(16, np.int64)
    gain = np.empty(16)
    KF.path_consistency(d, v, pos, gaps, halves, 9, todo, bl, gain)
    rb, rg = R.path_consistency_ref(d, v, pos, gaps, halves, 9, todo)
    np.testing.assert_array_equal(bl, rb)
    np.testing.assert_allclose(gain, rg, atol=1e-12)


def test_path_consistency_sees_a_slip():
    """A path that slips by 12 samples on a laterally constant section has its best
    lag at the slip, and lag 0 where it stays on its reflector."""
    rng = np.random.default_rng(1)
    row = np.convolve(rng.standard_normal(220), np.hanning(7), mode="same")
    d = np.repeat(row[None, :], 30, axis=0)
    v = np.ones(d.shape, np.uint8)
    pos = np.full(30, 100.0)
    pos[15:] += 12.0
    bl = np.empty(30, np.int64)
    gain = np.empty(30)
    KF.path_consistency(d, v, pos, np.array([2]), np.array([20, 40]), 20,
                        np.ones(30, np.uint8), bl, gain)
    assert np.all(bl[14:16] == -12)  # pairs straddling the slip
    assert np.all(bl[:12] == 0) and np.all(bl[18:28] == 0)
    assert gain[14] > 0.5


def test_dip_smooth_matches_reference():
    rng = np.random.default_rng(2)
    d = rng.standard_normal((12, 40))
    v = np.ones(d.shape, np.uint8)
    v[4, 7] = 0
    v[0, :5] = 0
    dip = rng.uniform(-1.5, 1.5, d.shape)
    w = np.array([1.0, 2.0, 3.0, 2.0, 1.0])
    out = np.empty_like(d)
    KS.dip_smooth(d, v, dip, w, out)
    np.testing.assert_allclose(out, R.dip_smooth_ref(d, v, dip, w), atol=1e-12)


def test_smoothing_along_dip_keeps_a_dipping_event_and_removes_noise():
    from horizon.structure import smooth_along_dip

    rng = np.random.default_rng(4)
    t = np.arange(80)[:, None]
    j = np.arange(120)[None, :]
    clean = np.cos(2 * np.pi * (j - 0.6 * t) / 12.0)
    noisy = clean + 0.5 * rng.standard_normal(clean.shape)
    out = smooth_along_dip(noisy, np.ones(clean.shape, bool), 4)
    inner = (slice(10, 70), slice(20, 100))
    assert np.std((out - clean)[inner]) < 0.5 * np.std((noisy - clean)[inner])
    # the plain lateral average would smear the 0.6-sample-per-trace dip
    lateral = np.mean([np.roll(noisy, k, axis=0) for k in range(-4, 5)], axis=0)
    assert np.std((out - clean)[inner]) < 0.7 * np.std((lateral - clean)[inner])
