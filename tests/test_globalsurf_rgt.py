"""The long-range identity step of the global step (horizon.globalsurf_rgt): tall-window
lags between cells integrated by least squares move a package that slid a cycle back,
and leave a right surface alone."""

import numpy as np
import pytest

from horizon import globalsurf as GS
from horizon import globalsurf_rgt as GR


def _volume(ni=48, nx=40, ns=240, seed=3, noise=0.05):
    """Laterally constant volume (one smooth reflectivity trace, flat events), a flat
    truth on a peak near sample 120 and the distance to the next peak below it."""
    rng = np.random.default_rng(seed)
    tr = np.convolve(rng.standard_normal(ns), np.hanning(11), mode="same")
    vol = np.broadcast_to(tr, (ni, nx, ns)).copy()
    vol += noise * np.abs(tr).max() * rng.standard_normal(vol.shape)
    peaks = np.flatnonzero((tr[1:-1] > tr[:-2]) & (tr[1:-1] >= tr[2:])) + 1
    k = int(peaks[np.argmin(np.abs(peaks - 120))])
    below = int(peaks[np.searchsorted(peaks, k + 4)])
    return vol.astype(np.float32), np.full((ni, nx), float(k)), below - k


def _gather(vol):
    return GS.TraceGatherer(vol, None, np.ones(vol.shape[:2], bool))


def _slid(truth, d):
    """The truth with its far corner slid ``d`` samples down by a ramp over 12 traces
    (steps of at most d / 12 samples: no step a march would cut)."""
    ni, nx = truth.shape
    ii, jj = np.meshgrid(np.arange(ni), np.arange(nx), indexing="ij")
    ramp = np.clip((ii + jj - 50) / 12.0, 0.0, 1.0)
    return truth + d * ramp, ramp >= 1.0


def _pair_lags_oracle(wa, wb, L):
    """Pearson correlation of ``wa`` with each slice of ``wb`` (plain loops)."""
    n, w = wa.shape
    out = np.full((n, 2 * L + 1), np.nan)
    for r in range(n):
        for m in range(2 * L + 1):
            a, b = wa[r], wb[r, m:m + w]
            ok = np.isfinite(a) & np.isfinite(b)
            if ok.sum() >= (w + 1) // 2:
                out[r, m] = np.corrcoef(a[ok], b[ok])[0, 1]
    return out


def test_pair_lags_match_plain_correlations():
    rng = np.random.default_rng(0)
    L, h = 4, 10
    wb = rng.standard_normal((6, 2 * h + 2 * L + 1))
    wa = wb[:, L + 2:L + 2 + 2 * h + 1] + 0.1 * rng.standard_normal((6, 2 * h + 1))
    wa[1, :3] = np.nan  # samples left out on both sides
    wb[2, -5:] = np.nan
    got = GR.pair_lags(wa, wb, L)
    np.testing.assert_allclose(got, _pair_lags_oracle(wa, wb, L), atol=1e-12)
    lag, val = GR._best(got, L)
    assert np.all(np.abs(lag - 2) < 0.5)  # wa is wb two samples further down
    assert np.all(val > 0.9)


def test_tapered_pair_lags_match_a_weighted_correlation():
    rng = np.random.default_rng(1)
    L, h = 3, 8
    wb = rng.standard_normal((4, 2 * h + 2 * L + 1))
    wa = rng.standard_normal((4, 2 * h + 1))
    wa[0, -2:] = np.nan
    taper = np.exp(-0.5 * (np.arange(-h, h + 1) / (0.5 * h)) ** 2)
    got = GR.pair_lags(wa, wb, L, taper)
    for r in range(4):
        for m in range(2 * L + 1):
            a, b = wa[r], wb[r, m:m + 2 * h + 1]
            ok = np.isfinite(a) & np.isfinite(b)
            t = taper[ok] / taper[ok].sum()
            da, db = a[ok] - (t * a[ok]).sum(), b[ok] - (t * b[ok]).sum()
            want = (t * da * db).sum() / np.sqrt((t * da * da).sum() * (t * db * db).sum())
            assert abs(got[r, m] - want) < 1e-12
    # a flat taper is the plain correlation
    np.testing.assert_allclose(GR.pair_lags(wa, wb, L, np.ones(2 * h + 1)),
                               GR.pair_lags(wa, wb, L), atol=1e-12)


def test_integrate_lags_recovers_shifts_and_resists_an_outlier():
    x_true = np.array([0.0, 1.0, 3.0, 2.0, 6.0])
    pa = np.array([0, 1, 2, 3, 0, 1, 2])
    pb = np.array([1, 2, 3, 4, 2, 3, 4])
    lag = x_true[pb] - x_true[pa]
    w = np.ones(pa.size)
    x = GR.integrate_lags(5, pa, pb, lag, w, anchor=0, robust=0)
    np.testing.assert_allclose(x, x_true, atol=1e-6)
    bad = lag.copy()
    bad[2] += 8.0  # one pair a long way off
    x0 = GR.integrate_lags(5, pa, pb, bad, w, anchor=0, robust=0)
    x3 = GR.integrate_lags(5, pa, pb, bad, w, anchor=0, robust=3, scale=1.0)
    assert np.abs(x3 - x_true).max() < np.abs(x0 - x_true).max()


def test_spread_shifts_is_bilinear_between_cell_centres():
    cells = np.array([[0, 0], [0, 1], [1, 0], [1, 1]])
    sh = np.array([0.0, 4.0, 0.0, 4.0])
    sp = GR.spread_shifts((8, 8), cells, sh, 4)
    # centres at 1.5 and 5.5: constant beyond them, linear between
    np.testing.assert_allclose(sp[:, :2], 0.0)
    np.testing.assert_allclose(sp[:, 6:], 4.0)
    np.testing.assert_allclose(sp[3, 2:6], [0.5, 1.5, 2.5, 3.5])


def test_a_package_slid_a_cycle_is_moved_back():
    vol, truth, d = _volume()
    assert 4 <= d <= 14
    z, far = _slid(truth, d)
    n = GR.rgt_step(z, _gather(vol), float(d), (8, 8), 8, 2.0)
    assert n > 0
    assert np.mean(np.abs(z[far] - truth[far]) <= 1.0) > 0.95


def test_a_right_surface_is_not_moved():
    vol, truth, _d = _volume()
    z = truth.copy()
    assert GR.rgt_step(z, _gather(vol), 8.0, (8, 8), 8, 2.0) == 0
    np.testing.assert_array_equal(z, truth)


@pytest.mark.parametrize("mode", ["off", "rgt"])
def test_the_setting_runs_the_step_last_in_the_global_step(monkeypatch, mode):
    vol, truth, _d = _volume()
    z = truth.copy()
    calls = []

    def step(z_, gather, period, seed, half_window, tol):
        calls.append((period, seed, half_window, tol))
        z_[:] = z_ + 0.0  # the surface as the global step leaves it, edited in place
        return 7

    monkeypatch.setattr(GS, "IDENTITY", mode)
    monkeypatch.setattr(GS, "rgt_step", step)
    conf = np.full(z.shape, 0.9)
    flags = np.zeros(z.shape, np.uint16)
    total = GS.global_step(z, conf, flags, _gather(vol), 8.0, (8, 8), 8, 2.0)
    if mode == "rgt":
        assert calls == [(8.0, (8, 8), 8, 2.0)] and total["rgt_points"] == 7
    else:
        assert not calls and "rgt_points" not in total
