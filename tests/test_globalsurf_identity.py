"""The identity flag of the global step (horizon.globalsurf_identity): tiles whose stacked
waveform matches the seed's better a cycle away are flagged suspect; right ones are not."""

import numpy as np
import pytest

from horizon import globalsurf as GS
from horizon import globalsurf_identity as GI
from horizon._names import FLAG_SUSPECT


def _volume(ni=40, nx=30, ns=200, seed=3, noise=0.05):
    """A laterally constant volume (one smooth reflectivity trace, flat events), a flat
    truth on a peak near sample 90 and the next peak below it."""
    rng = np.random.default_rng(seed)
    tr = np.convolve(rng.standard_normal(ns), np.hanning(13), mode="same")
    vol = np.broadcast_to(tr, (ni, nx, ns)).copy()
    vol += noise * np.abs(tr).max() * rng.standard_normal(vol.shape)
    peaks = np.flatnonzero((tr[1:-1] > tr[:-2]) & (tr[1:-1] >= tr[2:])) + 1
    k = int(peaks[np.argmin(np.abs(peaks - 90))])
    below = int(peaks[np.searchsorted(peaks, k + 4)])
    return vol, np.full((ni, nx), float(k)), below - k


def _gather(vol, shape):
    return GS.TraceGatherer(vol, None, np.ones(shape, bool))


def test_tile_lags_match_a_direct_correlation():
    vol, z, _d = _volume(noise=0.0)
    gather = _gather(vol, z.shape)
    ii, jj = np.meshgrid(np.arange(20, 30), np.arange(0, 10), indexing="ij")
    ii, jj = ii.ravel(), jj.ravel()
    zz = z.copy()
    zz[20:30, 0:10] -= 3.0  # the tile sits 3 samples above the seed's event
    lags, ncc = GI.tile_lags(zz, gather, ii, jj, (5, 20), period=10.0, halves=(1.0,))
    assert lags[np.nanargmax(ncc)] == 3
    # the NumPy oracle: Pearson correlation of the seed's window and the tile's at each
    # lag (noise-free, all traces alike: the stack is the trace)
    tr = vol[0, 0]
    k0 = int(z[0, 0])
    ref = tr[k0 - 10:k0 + 11]
    for lag in (-4, 0, 3, 7):
        c = k0 - 3 + lag
        np.testing.assert_allclose(ncc[lags == lag][0],
                                   np.corrcoef(ref, tr[c - 10:c + 11])[0, 1], atol=1e-9)


@pytest.mark.parametrize("on", [True, False])
def test_a_tile_one_cycle_off_is_flagged_and_the_right_ones_are_not(monkeypatch, on):
    vol, truth, d = _volume()
    assert 4 <= d <= 14
    monkeypatch.setattr(GI, "IDENTITY_FLAG", on)
    z = truth.copy()
    z[20:30, 10:20] += d  # one tile on the next peak below
    conf = np.full(z.shape, 0.9)
    flags = np.zeros(z.shape, np.uint16)
    n = GI.identity_flags(z, conf, flags, _gather(vol, z.shape), 10.0, (5, 5))
    off = np.zeros(z.shape, bool)
    off[20:30, 10:20] = True
    if not on:
        assert n == 0 and not flags.any() and (conf == 0.9).all()
        return
    assert n == off.sum()
    assert ((flags & FLAG_SUSPECT) != 0)[off].all() and not flags[~off].any()
    np.testing.assert_allclose(conf[off], 0.45)
    np.testing.assert_allclose(conf[~off], 0.9)
    # flagged once: a second look leaves the confidence as it is
    GI.identity_flags(z, conf, flags, _gather(vol, z.shape), 10.0, (5, 5))
    np.testing.assert_allclose(conf[off], 0.45)


def test_a_right_surface_and_the_global_step_flag_nothing():
    vol, truth, _d = _volume()
    z = truth.copy()
    conf = np.full(z.shape, 0.9)
    flags = np.zeros(z.shape, np.uint8)
    info = GS.global_step(z, conf, flags, _gather(vol, z.shape), period=10.0, seed=(5, 5),
                          half_window=6, tol=3.5)
    assert info["identity_points"] == 0 and not (flags & FLAG_SUSPECT).any()
    # untraced tiles and an untraced seed are left alone
    z2 = truth.copy()
    z2[:, 20:] = np.nan
    z2[5, 5] = np.nan
    assert GI.identity_flags(z2, conf, flags, _gather(vol, z.shape), 10.0, (5, 5)) == 0


def test_large_surfaces_keep_the_number_of_tiles_and_traces_bounded(monkeypatch):
    vol, truth, d = _volume(ni=60, nx=60)
    monkeypatch.setattr(GI, "MAX_TILES", 4)  # tiles of 30 x 30 traces
    monkeypatch.setattr(GI, "TILE_TRACES", 50)
    seen = []
    orig = GI._tile_curve

    def spy(z, gather, ii, jj, *a, **k):
        seen.append(ii.size)
        return orig(z, gather, ii, jj, *a, **k)

    monkeypatch.setattr(GI, "_tile_curve", spy)
    z = truth.copy()
    z[30:, 30:] += d  # the far tile one cycle off
    conf = np.full(z.shape, 0.9)
    flags = np.zeros(z.shape, np.uint16)
    n = GI.identity_flags(z, conf, flags, _gather(vol, z.shape), 10.0, (5, 5))
    assert len(seen) == 3 and max(seen) == 50  # the seed's tile is not looked at
    assert n == 900 and ((flags & FLAG_SUSPECT) != 0)[30:, 30:].all()
    assert not flags[:30].any() and not flags[:, :30].any()
