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


def _crossing_oracle(cells, pa, dist, axis, grid, cut_down, cut_right):
    """Plain loops: a pair crosses a cut where one row of steps between its cells'
    centres (``c_a <= r + 0.5 < c_b``) is cut on at least CUT_SHARE of the band."""
    out = np.zeros(pa.size, bool)
    for p in range(pa.size):
        a, b = cells[pa[p]]
        cut = cut_down if axis[p] == 0 else cut_right.T
        along, band = (a, b) if axis[p] == 0 else (b, a)
        ca = along * grid + (grid - 1) / 2
        cb = ca + dist[p] * grid
        cols = [c for c in range(band * grid, band * grid + grid) if c < cut.shape[1]]
        for r in range(cut.shape[0]):
            if ca <= r + 0.5 < cb and np.mean([cut[r, c] for c in cols]) >= GR.CUT_SHARE:
                out[p] = True
    return out


@pytest.mark.parametrize("grid,shape", [(4, (30, 26)), (5, (23, 31))])
def test_crossing_pairs_match_plain_loops(grid, shape):
    rng = np.random.default_rng(grid)
    ni, nx = shape
    cut_down = rng.random((ni - 1, nx)) < 0.15
    cut_right = rng.random((ni, nx - 1)) < 0.15
    cut_down[11, :] = True  # a fault line along the xline
    gi, gj = (ni + grid - 1) // grid, (nx + grid - 1) // grid
    cells = np.array([(a, b) for a in range(gi) for b in range(gj)], np.int64)
    pa, pb, dist, axis = GR._cell_pairs(cells)
    got = GR.crossing_pairs(cells, pa, dist, axis, grid, cut_down, cut_right)
    np.testing.assert_array_equal(
        got, _crossing_oracle(cells, pa, dist, axis, grid, cut_down, cut_right))
    assert got.any() and not got.all()
    # every pair along the inline index that spans row 11's steps crosses the line
    c = cells[pa]
    ca = c[:, 0] * grid + (grid - 1) / 2
    spans = (axis == 0) & (ca <= 11.5) & (11.5 < ca + dist * grid)
    assert got[spans].all()


def test_quantised_shift_keeps_only_agreeing_whole_cycles(monkeypatch):
    monkeypatch.setattr(GR, "QUANT_TOL", 0.25)
    T = 10.0
    s = np.array([[[10.5, 5.0, 9.0, 0.5, -19.0, 12.0]],
                  [[9.5, 5.0, 12.0, 0.2, -21.0, 12.0]]])
    got = GR.quantised_shift(s, T)
    # whole cycle, agreeing | half a cycle | disagreeing by 0.3 T | near 0 |
    # two cycles up | 1.2 T: within a quarter of a cycle
    np.testing.assert_allclose(got, [[10.0, 0.0, 0.0, 0.0, -20.0, 12.0]])
    monkeypatch.setattr(GR, "QUANT_TOL", None)  # the agreement alone
    np.testing.assert_allclose(GR.quantised_shift(s, T), [[10.0, 5.0, 0.0, 0.35, -20.0, 12.0]])


def test_rgtq_moves_a_slid_cycle_back_but_not_half_a_cycle(monkeypatch):
    monkeypatch.setattr(GR, "QUANT_TOL", 0.25)
    vol, truth, d = _volume()
    z, far = _slid(truth, d)
    assert GR.rgtq_step(z, _gather(vol), float(d), (8, 8), 8, 2.0) > 0
    assert np.mean(np.abs(z[far] - truth[far]) <= 1.0) > 0.95
    # half a period off is no slide onto another event
    z, far = _slid(truth, d / 2)
    z0 = z.copy()
    assert GR.rgtq_step(z, _gather(vol), float(d), (8, 8), 8, 2.0) == 0
    np.testing.assert_array_equal(z, z0)
    z = truth.copy()
    assert GR.rgtq_step(z, _gather(vol), float(d), (8, 8), 8, 2.0) == 0


def test_rgtq_leaves_out_the_pairs_across_a_cut():
    """A block a cycle off beyond a straight jump (a fault's line): the cut leaves the
    integral no way to it, so the step leaves it to the patch consensus."""
    vol, truth, d = _volume()
    z = truth.copy()
    z[30:] += d
    cuts = GS.cut_steps(z, _gather(vol), 3, 0.0, 2.0)
    assert cuts[0][29].all() and not cuts[0][:29].any() and not cuts[1].any()
    old = GR.SCOPE
    try:
        GR.SCOPE = "all"
        z1 = z.copy()
        assert GR.rgtq_step(z1, _gather(vol), float(d), (8, 8), 8, 2.0, cuts) == 0
        z2 = z.copy()
        assert GR.rgtq_step(z2, _gather(vol), float(d), (8, 8), 8, 2.0) > 0
        # (the cells astride the jump are mixed: rows from the second cell beyond it)
        assert np.mean(np.abs(z2[36:] - truth[36:]) <= 1.0) > 0.95
    finally:
        GR.SCOPE = old


def test_the_rgtq_setting_runs_the_quantised_step_with_the_cut_steps(monkeypatch):
    vol, truth, _d = _volume()
    z = truth.copy()
    calls = []

    def step(z_, gather, period, seed, half_window, tol, cuts):
        calls.append((period, seed, half_window, tol, cuts[0].shape, cuts[1].shape))
        return 5

    monkeypatch.setattr(GS, "IDENTITY", "rgtq")
    monkeypatch.setattr(GS, "rgtq_step", step)
    conf = np.full(z.shape, 0.9)
    flags = np.zeros(z.shape, np.uint16)
    total = GS.global_step(z, conf, flags, _gather(vol), 8.0, (8, 8), 8, 2.0)
    assert calls == [(8.0, (8, 8), 8, 2.0, (47, 40), (48, 39))]
    assert total["rgt_points"] == 5
