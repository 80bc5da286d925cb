"""The drift check of the global step (horizon.globalsurf_drift): a patch the march
carried onto another cycle by small steps is found by its long trace pairs, split into
tiles, and the patch solve puts the drifted part back."""

import numpy as np
import pytest

from horizon import globalsurf as GS
from horizon import globalsurf_drift as GD


def _drifted(ni=36, nx=20, ns=200, seed=3):
    """A laterally constant volume (one smooth reflectivity trace, flat events), its flat
    truth on a peak, and a march that drifts from it by small steps (inlines 12-20) onto
    the next peak below and stays there."""
    rng = np.random.default_rng(seed)
    tr = np.convolve(rng.standard_normal(ns), np.hanning(13), mode="same")
    vol = np.broadcast_to(tr, (ni, nx, ns)).copy()
    vol += 0.03 * np.abs(tr).max() * rng.standard_normal(vol.shape)
    peaks = np.flatnonzero((tr[1:-1] > tr[:-2]) & (tr[1:-1] >= tr[2:])) + 1
    k = int(peaks[np.argmin(np.abs(peaks - 90))])
    below = int(peaks[np.searchsorted(peaks, k + 4)])
    truth = np.full((ni, nx), float(k))
    z = truth.copy()
    ramp = np.clip((np.arange(ni) - 12) / 8.0, 0.0, 1.0)
    z += (below - k) * ramp[:, None]
    return vol, truth, z, below - k


def test_long_pairs_flag_the_drift_and_nothing_else():
    vol, truth, z, d = _drifted()
    assert 4 <= d <= 14  # steps of at most d / 8 samples: none is cut
    gather = GS.TraceGatherer(vol, None, np.ones(z.shape, bool))
    labels = np.zeros(z.shape, np.int64)
    pa, pb, lag, drifted, _lead = GD.drift_pairs(z, gather, labels, np.array([True]), period=10.0)
    off = np.abs(z[pa[:, 0], pa[:, 1]] - z[pb[:, 0], pb[:, 1]]
                 - (truth[pa[:, 0], pa[:, 1]] - truth[pb[:, 0], pb[:, 1]]))
    # pairs on one side (both right or both drifted) hold the march's lag 0
    same = off < 0.5
    assert same.sum() > 20 and not drifted[same].any()
    np.testing.assert_array_equal(lag[same], 0.0)
    # pairs across the whole ramp measure the drift
    across = off > d - 0.5
    assert across.sum() >= 3 and drifted[across].all()
    np.testing.assert_allclose(lag[across], -d, atol=1.0)


def test_drift_tiles_cut_only_a_drifted_patch_into_tiles():
    vol, truth, z, _d = _drifted()
    gather = GS.TraceGatherer(vol, None, np.ones(z.shape, bool))
    one = np.zeros(z.shape, np.int64)
    tiles, n, parent = GD.drift_tiles(z, gather, one, 1, 10.0, tol=3.5, tile=10)
    assert n == 4 * 2 and (parent == 0).all()  # 36 x 20 traces in tiles of 10: 4 x 2
    for t in range(n):
        ii, jj = np.nonzero(tiles == t)
        assert np.unique(ii // 10).size == 1 and np.unique(jj // 10).size == 1
    # a right surface is left whole
    assert GD.drift_tiles(truth.copy(), gather, one, 1, 10.0, tol=3.5) is None


@pytest.mark.parametrize("split", [True, False])
def test_global_step_puts_the_drifted_part_back(monkeypatch, split):
    vol, truth, z, d = _drifted()
    monkeypatch.setattr(GD, "DRIFT_SPLIT", split)
    conf = np.full(z.shape, 0.8)
    flags = np.zeros(z.shape, np.uint8)
    gather = GS.TraceGatherer(vol, None, np.ones(z.shape, bool))
    zz = z.copy()
    GS.global_step(zz, conf, flags, gather, period=10.0, seed=(3, 5), half_window=6,
                   tol=3.5)
    far = np.s_[22:]  # past the ramp: one cycle off in the march
    if split:
        assert np.abs(zz[far] - truth[far]).max() <= 1.0
        np.testing.assert_array_equal(zz[:10], z[:10])  # the seed's side stays
    else:
        # without the check the seed's patch is never questioned
        assert np.abs(zz[far] - truth[far]).min() >= d - 1.0


def _ricker(n, period):
    t = np.arange(n) - n // 2
    a = (np.pi * t / period) ** 2
    return (1 - 2 * a) * np.exp(-a)


def test_short_windows_keep_a_right_pair_among_dipping_layers(monkeypatch):
    """A flat event between layers that dip: the tall windows of a long pair follow the
    layers (a lag of most of a period), the short ones the event (lag 0); the pair is
    right, and only the agreement of the two keeps it from being called drifted."""
    rng = np.random.default_rng(5)
    ni, nx, ns, period = 20, 12, 200, 8.0
    wav = _ricker(33, period)
    refl = np.zeros(ns + 40)
    for lo, hi in ((30, 75), (125, 170)):
        k = rng.integers(lo, hi, 12)
        refl[k + 20] = rng.choice([-1.0, 1.0], 12) * rng.uniform(0.8, 1.2, 12)
    vol = np.empty((ni, nx, ns))
    flat = np.zeros(ns)
    flat[100] = 0.6
    flat = np.convolve(flat, wav, mode="same")
    for i in range(ni):
        dip = np.convolve(np.roll(refl, round(0.6 * i)), wav, mode="same")[20:20 + ns]
        vol[i] = flat + dip
    z = np.full((ni, nx), 100.0)
    gather = GS.TraceGatherer(vol, None, np.ones(z.shape, bool))
    labels = np.zeros(z.shape, np.int64)
    big = np.array([True])
    monkeypatch.setattr(GD, "DRIFT_SHORT", ())
    _pa, _pb, lag, tall_only, _ = GD.drift_pairs(z, gather, labels, big, period)
    along = np.abs(lag) > 0  # the tall windows are pulled by the dipping layers
    assert tall_only.sum() >= 3 and along.any()
    monkeypatch.setattr(GD, "DRIFT_SHORT", (10,))
    _pa, _pb, _lag, drifted, _ = GD.drift_pairs(z, gather, labels, big, period)
    assert not drifted.any()
