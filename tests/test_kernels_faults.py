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


@pytest.mark.parametrize("max_lag", [1, 2, 12])
def test_consensus_scores_are_the_sum_of_lag_ncc(max_lag):
    """Every term of the consensus is lag_ncc's value bit for bit, whichever way the
    kernel sums it (far-window sums shared by the near traces when no sample is missing,
    one lag at a time otherwise), added in the order (near trace, height)."""
    rng = np.random.default_rng(7)
    d = rng.standard_normal((20, 140))
    v = np.ones(d.shape, np.uint8)
    v[4, 70] = 0  # an invalid sample inside a window
    near_t = np.array([2, 4, 11])
    near_y = np.array([70.2, 66.0, 71.7])
    far_t = np.array([4, 6, 15, 17, 19])
    far_y = np.array([68.4, 70.0, 12.5, 71.1, 131.0])  # window ends off the trace too
    halves = np.array([8, 14, 20])
    nl = 2 * max_lag + 1
    out = np.empty((5, nl))
    cnt = np.empty((5, nl), np.int64)
    KF.consensus_scores(d, v, near_t, near_y, far_t, far_y, halves, max_lag, out, cnt)
    tmp = np.empty(nl)
    for f in range(5):
        tot = np.zeros(nl)
        n = np.zeros(nl, np.int64)
        for i in range(3):
            for h in halves:
                KF.lag_ncc(d, v, near_t[i], near_y[i], far_t[f], far_y[f], h, max_lag, tmp)
                ok = np.isfinite(tmp)
                tot[ok] += tmp[ok]
                n += ok
        assert np.array_equal(out[f], tot) and np.array_equal(cnt[f], n)
    ro, rc = R.consensus_scores_ref(d, v, near_t, near_y, far_t, far_y, halves, max_lag)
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


def test_dip_smooth_band_matches_reference_and_full_smoothing():
    from horizon import _kernels_dipband as KB
    from horizon.structure import smooth_along_dip

    rng = np.random.default_rng(5)
    t = np.arange(30)[:, None]
    j = np.arange(50)[None, :]
    d = np.cos(2 * np.pi * (j - 0.4 * t) / 10.0) + 0.3 * rng.standard_normal((30, 50))
    v = np.ones(d.shape, np.uint8)
    v[6, 11] = 0
    v[0, :4] = 0
    w = np.array([1.0, 2.0, 3.0, 2.0, 1.0])
    lo = rng.integers(0, 25, 30)
    hi = lo + rng.integers(0, 30, 30)
    out = np.empty_like(d)
    KB.dip_smooth_band(d, v, lo, hi, 4, 6, 3.0, w, out)
    np.testing.assert_allclose(out, R.dip_smooth_band_ref(d, v, lo, hi, w), atol=1e-9)
    # the whole band is the whole-section smoothing
    full = np.empty_like(d)
    KB.dip_smooth_band(d, v, np.zeros(30, np.int64), np.full(30, 50, np.int64), 4, 6, 3.0,
                       w, full)
    np.testing.assert_allclose(full, smooth_along_dip(d, v.astype(bool), 2), atol=1e-9)


@pytest.mark.parametrize("d,slope", [(1, 0.0), (-1, 0.4), (1, -0.7)])
def test_discontinuity_map_matches_reference(section, d, slope):
    dd, v = section
    zs = np.array([-20.0, -3.5, 0.0, 7.25, 30.0])
    t0 = 7
    out = np.empty((9, zs.size))
    KF.discontinuity_map(dd, v, t0, d, 45.0, slope, -4, 9, 3, zs, 6, 2, out)
    ref = R.discontinuity_map_ref(dd, v, t0, d, 45.0, slope, -4, 9, 3, zs, 6, 2)
    np.testing.assert_array_equal(np.isnan(out), np.isnan(ref))
    np.testing.assert_allclose(out[np.isfinite(out)], ref[np.isfinite(ref)], atol=1e-12)
    assert np.isfinite(out).any() and np.isnan(out).any()  # the section's edges


def _faulted(throw, x0, dip, n_along=60, n_across=200, seed=0):
    """Layered section (laterally constant) displaced down by ``throw`` past the plane
    ``x = x0 + dip (z - 100)``."""
    rng = np.random.default_rng(seed)
    row = np.convolve(rng.standard_normal(n_across + 40), np.hanning(7), "same")[20:-20]
    z = np.arange(n_across, dtype=float)
    out = np.empty((n_along, n_across))
    for x in range(n_along):
        shift = np.where(x >= x0 + dip * (z - 100.0), throw, 0.0)
        out[x] = np.interp(z - shift, z, row)
    return out


def test_discontinuity_map_breaks_along_a_dipping_plane():
    data = _faulted(9.0, 30.0, 0.3)
    v = np.ones(data.shape, np.uint8)
    zs = np.arange(-40.0, 41.0, 5.0)
    out = np.empty((50, zs.size))
    KF.discontinuity_map(data, v, 0, 1, 100.0, 0.0, 0, 50, 1, zs, 8, 2, out)
    # on every row the break is where the plane crosses it (within the traces the plane
    # crosses over the window's height, 0.3 x 8 samples either way)
    for j, z in enumerate(zs):
        xp = 30.0 + 0.3 * z
        i = int(np.nanargmax(out[:, j]))
        assert abs(i + 0.5 - xp) <= 1.0 + 0.3 * 8
        assert out[i, j] > 0.15 and np.nanmedian(out[:, j]) < 0.02


@pytest.mark.parametrize("d", [1, -1])
def test_plane_scores_match_reference(section, d):
    dd, v = section
    zs = np.array([-15.0, 0.0, 12.5])
    dists = np.array([1.0, 2.5, 4.0])
    out = np.empty((3, 3, 2 * 6 + 1))
    KF.plane_scores(dd, v, 8, d, 40.0, 0.3, 0.5, -0.4, zs, 5, dists, 6, out)
    ref = R.plane_scores_ref(dd, v, 8, d, 40.0, 0.3, 0.5, -0.4, zs, 5, dists, 6)
    np.testing.assert_array_equal(np.isnan(out), np.isnan(ref))
    np.testing.assert_allclose(out[np.isfinite(out)], ref[np.isfinite(ref)], atol=1e-12)


def test_plane_scores_read_the_throw_across_a_dipping_plane():
    data = _faulted(13.0, 30.0, 0.5)
    v = np.ones(data.shape, np.uint8)
    zs = np.arange(-32.0, 25.0, 8.0)
    # farther from the plane than it moves over a window's height (0.5 x 6 samples)
    dists = np.arange(4.0, 8.0)
    out = np.empty((dists.size, zs.size, 2 * 20 + 1))
    # the plane crosses row 0 (sample 100) at trace 30: step 30 from trace 0
    KF.plane_scores(data, v, 0, 1, 100.0, 0.0, 30.0, 0.5, zs, 6, dists, 20, out)
    assert np.isfinite(out).all()
    assert (np.argmax(out, axis=-1) - 20 == 13).all()
    # a vertical plane assumed instead: windows straddle the plane, lag 13 is no longer
    # the answer everywhere
    KF.plane_scores(data, v, 0, 1, 100.0, 0.0, 30.0, 0.0, zs, 6, dists, 20, out)
    assert not (np.argmax(out, axis=-1) - 20 == 13).all()
