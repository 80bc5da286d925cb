"""The global step of surfaces (horizon.globalsurf): kernels against plain NumPy, the
patch solve, and whole surfaces that one wrong crossing put on the wrong reflector."""

import numpy as np
import pytest

from horizon import _kernels_globalsurf as KG
from horizon import globalsurf as GS
from horizon import reference as R


def group_scores_ref(traces, valid, ta, ya, tb, yb, group, halves, max_lag, n_groups):
    """Plain-NumPy twin of KG.group_scores, from reference.lag_ncc_ref."""
    out = np.zeros((n_groups, 2 * max_lag + 1))
    cnt = np.zeros(out.shape, np.int64)
    for k in range(ta.size):
        for h in halves:
            # lag_ncc_ref reads a "section": rows are traces
            c = R.lag_ncc_ref(traces, valid, ta[k], ya[k], tb[k], yb[k], int(h), max_lag)
            ok = np.isfinite(c)
            out[group[k], ok] += c[ok]
            cnt[group[k], ok] += 1
    return out, cnt


def edge_ncc_ref(block, vblock, z, half):
    m, n, _ns = block.shape
    down = np.full((m - 1, n), np.nan)
    right = np.full((m, n - 1), np.nan)
    v = np.ones(block.shape, np.uint8) if vblock.size == 0 else vblock
    for i in range(m):
        for j in range(n):
            for (ib, jb), out in (((i + 1, j), down), ((i, j + 1), right)):
                if ib >= m or jb >= n or not (np.isfinite(z[i, j]) and np.isfinite(z[ib, jb])):
                    continue
                pair = np.stack([block[i, j], block[ib, jb]]).astype(float)
                vp = np.stack([v[i, j], v[ib, jb]])
                out[i, j] = R.lag_ncc_ref(pair, vp, 0, z[i, j], 1, z[ib, jb], half, 0)[0]
    return down, right


def _trace(rng, ns=160):
    return np.convolve(rng.standard_normal(ns), np.hanning(7), mode="same")


def test_group_scores_match_reference():
    rng = np.random.default_rng(0)
    traces = rng.standard_normal((6, 90))
    valid = np.ones(traces.shape, np.uint8)
    valid[2, 30:34] = 0
    ta = np.array([0, 1, 2, 3, 0], np.int64)
    tb = np.array([4, 5, 3, 1, 2], np.int64)
    ya = np.array([40.0, 44.3, 38.5, 50.0, 88.0])
    yb = np.array([41.7, 45.0, 39.0, 47.2, 10.0])
    group = np.array([0, 0, 1, 2, 1], np.int64)
    halves = np.array([5, 9], np.int64)
    out = np.empty((3, 2 * 7 + 1))
    cnt = np.empty(out.shape, np.int64)
    KG.group_scores(traces, valid, ta, ya, tb, yb, group, halves, 7, out, cnt)
    ro, rc = group_scores_ref(traces, valid, ta, ya, tb, yb, group, halves, 7, 3)
    np.testing.assert_allclose(out, ro, atol=1e-12)
    np.testing.assert_array_equal(cnt, rc)


def test_edge_ncc_matches_reference():
    rng = np.random.default_rng(1)
    block = rng.standard_normal((4, 5, 70)).astype(np.float32)
    z = rng.uniform(20, 50, (4, 5))
    z[1, 2] = np.nan
    for vb in (np.zeros((0, 0, 0), np.uint8), (rng.uniform(size=block.shape) > 0.1).astype(np.uint8)):
        d = np.empty((3, 5))
        r = np.empty((4, 4))
        KG.edge_ncc(block, vb, z, 8, d, r)
        rd, rr = edge_ncc_ref(block, vb, z, 8)
        for a, b in ((d, rd), (r, rr)):
            np.testing.assert_array_equal(np.isnan(a), np.isnan(b))
            np.testing.assert_allclose(a[np.isfinite(a)], b[np.isfinite(b)], atol=1e-6)


def test_edge_ncc_is_lag_ncc_bit_for_bit():
    # the kernel copies only the samples a window reads: the values must stay those of
    # lag_ncc on the whole pair of traces (float32 and float64, masks, edges of the trace)
    from horizon._kernels_faults import lag_ncc

    rng = np.random.default_rng(4)
    for dtype in (np.float32, np.float64):
        block = rng.standard_normal((5, 6, 60)).astype(dtype)
        z = rng.uniform(-3, 63, (5, 6))
        z[2, 3] = np.nan
        z[0, 0] = 59.0
        z[0, 1] = 0.0
        for vb in (np.zeros((0, 0, 0), np.uint8),
                   (rng.uniform(size=block.shape) > 0.05).astype(np.uint8)):
            d = np.empty((4, 6))
            r = np.empty((5, 5))
            KG.edge_ncc(block, vb, z, 9, d, r)
            v = np.ones(block.shape, np.uint8) if vb.size == 0 else vb
            tmp = np.empty(1)
            for i in range(5):
                for j in range(6):
                    for (ib, jb), out in (((i + 1, j), d), ((i, j + 1), r)):
                        if ib >= 5 or jb >= 6:
                            continue
                        want = np.nan
                        if np.isfinite(z[i, j]) and np.isfinite(z[ib, jb]):
                            pair = np.stack([block[i, j], block[ib, jb]]).astype(float)
                            vp = np.ascontiguousarray(np.stack([v[i, j], v[ib, jb]]))
                            lag_ncc(pair, vp, 0, z[i, j], 1, z[ib, jb], 9, 0, tmp)
                            want = tmp[0]
                        np.testing.assert_array_equal(out[i, j], want)
            assert np.isfinite(d).sum() > 10


def patch_labels_ref(z, tol, keep_down=None, keep_right=None):
    """Patches by a breadth-first flood from each unlabelled traced point in C order."""
    ni, nx = z.shape
    fin = np.isfinite(z)
    kd = np.ones((max(ni - 1, 0), nx), bool) if keep_down is None else keep_down
    kr = np.ones((ni, max(nx - 1, 0)), bool) if keep_right is None else keep_right

    def joined(i, j, ib, jb):
        if not (0 <= ib < ni and 0 <= jb < nx and fin[i, j] and fin[ib, jb]):
            return False
        if abs(z[i, j] - z[ib, jb]) > tol:
            return False
        if ib != i:
            return bool(kd[min(i, ib), j])
        return bool(kr[i, min(j, jb)])

    lab = np.full((ni, nx), -1, np.int64)
    n = 0
    for i0 in range(ni):
        for j0 in range(nx):
            if not fin[i0, j0] or lab[i0, j0] >= 0:
                continue
            lab[i0, j0] = n
            todo = [(i0, j0)]
            while todo:
                i, j = todo.pop()
                for ib, jb in ((i + 1, j), (i - 1, j), (i, j + 1), (i, j - 1)):
                    if joined(i, j, ib, jb) and lab[ib, jb] < 0:
                        lab[ib, jb] = n
                        todo.append((ib, jb))
            n += 1
    return lab, n


def test_patch_labels_match_flood_reference():
    rng = np.random.default_rng(5)
    for shape in ((1, 1), (1, 9), (7, 1), (12, 17), (30, 25)):
        z = np.round(rng.normal(0.0, 1.5, shape).cumsum(axis=-1), 1)
        z[rng.uniform(size=shape) < 0.15] = np.nan
        kd = rng.uniform(size=(shape[0] - 1, shape[1])) > 0.1
        kr = rng.uniform(size=(shape[0], shape[1] - 1)) > 0.1
        for keep in ((None, None), (kd, kr)):
            lab, n = GS.patch_labels(z, 1.0, *keep)
            rl, rn = patch_labels_ref(z, 1.0, *keep)
            assert n == rn
            np.testing.assert_array_equal(lab, rl)


def test_patch_labels_cut_at_steps_and_at_cut_edges():
    z = np.zeros((6, 6))
    z[:, 3:] = 20.0  # a step between columns 2 and 3
    z[0, 0] = np.nan
    lab, n = GS.patch_labels(z, 5.0)
    assert n == 2 and lab[0, 0] == -1
    assert len(np.unique(lab[:, :3][np.isfinite(z[:, :3])])) == 1
    assert (lab[:, 3:] != lab[1, 0]).all()
    # a flat surface cut by the data between rows 2 and 3
    keep_d = np.ones((5, 6), bool)
    keep_d[2] = False
    lab, n = GS.patch_labels(np.zeros((6, 6)), 5.0, keep_d, None)
    assert n == 2 and (lab[:3] == lab[0, 0]).all() and (lab[3:] != lab[0, 0]).all()


def test_straddling_pairs_are_oriented_and_grouped():
    lab = np.zeros((10, 4), np.int64)
    lab[5:] = 1
    use = np.ones(lab.shape, bool)
    pa, pb, group, lo, hi = GS.straddling_pairs(lab, use, gaps=(1, 2), max_pairs=100)
    assert lo.tolist() == [0] and hi.tolist() == [1]
    assert (lab[pa[:, 0], pa[:, 1]] == 0).all() and (lab[pb[:, 0], pb[:, 1]] == 1).all()
    # gap 1: 4 pairs (rows 4-5); gap 2: 8 pairs (rows 3-5, 4-6)
    assert pa.shape[0] == 12 and (group == 0).all()
    pa, pb, group, lo, hi = GS.straddling_pairs(lab, use, gaps=(1,), max_pairs=3)
    assert pa.shape[0] == 3
    assert GS.straddling_pairs(lab, use, gaps=(1,), min_pairs=5)[2].size == 0


def test_best_lags_refines_a_parabola_and_measures_the_margin():
    lags = np.arange(-6, 7)
    s = 1.0 - 0.05 * (lags - 1.3) ** 2
    s[lags == -5] = 0.2 + s.max() - 0.3  # a rival peak a cycle away, 0.3 lower
    lag, margin, best = GS.best_lags(s[None] * 4, np.full((1, 13), 4), 6, 3.0)
    assert abs(lag[0] - 1.3) < 1e-9
    assert margin[0] == pytest.approx(best[0] - s[lags == -5][0])
    # lags with too few terms are left out
    cnt = np.full((1, 13), 4)
    cnt[0, 7] = 1
    lag2, *_ = GS.best_lags(s[None] * cnt, cnt, 6, 3.0)
    assert lag2[0] == 2.0  # lag 1 has too few terms; lag 2 wins, unrefined


def _objective(c, lo, hi, lag, w, fixed):
    return float(np.sum(w * (c[hi] - c[lo] - lag) ** 2))


def test_solve_offsets_exact_robust_and_at_a_stationary_point():
    # a chain 0-1-2-3 and a loop 1-3, consistent: offsets are exact
    lo = np.array([0, 1, 2, 1])
    hi = np.array([1, 2, 3, 3])
    truth = np.array([0.0, 10.0, 10.0, -9.0])
    lag = truth[hi] - truth[lo]
    c, reached, _resid = GS.solve_offsets(5, lo, hi, lag, np.ones(4), 0, delta=1.0)
    np.testing.assert_allclose(c[:4], truth, atol=1e-6)
    assert reached.tolist() == [True] * 4 + [False] and c[4] == 0.0
    # one wrong, weak group does not move a patch held by stronger ones
    bad = lag.copy()
    bad[3] += 10.0
    c, *_ = GS.solve_offsets(4, lo, hi, bad, np.array([1.0, 1.0, 1.0, 0.2]), 0, delta=1.0)
    np.testing.assert_allclose(c, truth, atol=0.5)
    # inconsistent lags, no reweighting (delta large): the weighted least-squares
    # optimum, its gradient (finite differences over the free offsets) zero
    rng = np.random.default_rng(3)
    noisy = lag + rng.normal(0, 1.0, lag.size)
    w = np.array([1.0, 2.0, 0.5, 1.5])
    c, *_ = GS.solve_offsets(4, lo, hi, noisy, w, 0, delta=1e9)
    assert c[0] == 0.0
    eps = 1e-5
    for k in (1, 2, 3):
        e = np.zeros(4)
        e[k] = eps
        g = (_objective(c + e, lo, hi, noisy, w, 0) - _objective(c - e, lo, hi, noisy, w, 0)) / (2 * eps)
        assert abs(g) < 1e-5


def _faulted_volume(ni=24, nx=20, ns=160, fault=12, throw=13, seed=0):
    """A laterally constant volume (one reflectivity trace), shifted down by ``throw``
    samples from inline ``fault`` on; a horizon at sample 70 above it."""
    rng = np.random.default_rng(seed)
    tr = _trace(rng, ns + 40)
    vol = np.empty((ni, nx, ns))
    vol[:fault] = tr[20:20 + ns]
    vol[fault:] = tr[20 - throw:20 - throw + ns]
    vol += 0.05 * rng.standard_normal(vol.shape)
    k = 20 + 70
    # put the horizon on a peak of the trace near 70
    k = k - 3 + int(np.argmax(tr[k - 3:k + 4]))
    truth = np.full((ni, nx), float(k - 20))
    truth[fault:] += throw
    return vol, truth


def test_global_step_moves_a_side_the_march_carried_flat_across_a_fault():
    vol, truth = _faulted_volume()
    z = truth.copy()
    z[12:] = truth[0, 0]  # the march went on flat: the wrong reflector past the fault
    conf = np.full(z.shape, 0.8)
    flags = np.zeros(z.shape, np.uint8)
    gather = GS.TraceGatherer(vol, None, np.ones(z.shape, bool))
    info = GS.global_step(z, conf, flags, gather, period=7.0, seed=(3, 5), half_window=6,
                          tol=3.5)
    assert info["moved_patches"] >= 1
    assert np.abs(z - truth).max() <= 1.0
    np.testing.assert_array_equal(info["shift"][:12], 0.0)
    # a right surface stays as it is
    z2 = truth.copy()
    info2 = GS.global_step(z2, conf, flags, gather, period=7.0, seed=(3, 5), half_window=6,
                           tol=3.5)
    assert info2["moved_points"] == 0 and np.array_equal(z2, truth)


def test_gatherer_reads_the_same_from_memory_and_from_bricks():
    from horizon.bricks import BrickLoader

    rng = np.random.default_rng(5)
    vol = rng.standard_normal((6, 5, 30)).astype(np.float32)
    allowed = np.ones((6, 5), bool)
    allowed[2, 3] = False
    mem = GS.TraceGatherer(vol, None, allowed)
    lazy = GS.TraceGatherer(None, None, allowed, BrickLoader(vol, allowed, True, None))
    ii, jj = np.array([0, 2, 5]), np.array([1, 3, 4])
    for a, b in zip(mem(ii, jj), lazy(ii, jj)):
        np.testing.assert_array_equal(a, b)
    for a, b in zip(mem.rows(1, 4), lazy.rows(1, 4)):
        np.testing.assert_array_equal(a, b)


def test_untraced_reason_codes():
    from horizon import _names as N

    z = np.zeros((6, 7))
    allowed = np.ones(z.shape, bool)
    allowed[:, 3] = False  # a dead crossline cuts columns 4.. off from the seed
    roi = np.ones(z.shape, bool)
    roi[5] = False
    z[~allowed] = np.nan
    z[:, 4:] = np.nan
    z[0, 1] = np.nan  # the march stopped before it
    z[5] = np.nan  # nothing outside the region is traced
    r = GS.untraced_reason(z, allowed & roi, roi, (2, 1))
    assert r[2, 2] == N.REASON_TRACED and r[0, 1] == N.REASON_STOPPED
    assert (r[:5, 3] == N.REASON_INVALID).all() and (r[5] == N.REASON_OUTSIDE_ROI).all()
    assert (r[:5, 4:] == N.REASON_UNREACHABLE).all()


def test_surface_records_why_points_are_untraced(tmp_path):
    import horizon
    from horizon import _names as N
    from horizon.synthetic import seismic_volume

    v = seismic_volume(20, 18, 120, n_reflectors=3, noise=0.05, seed=2)
    data = v.data.copy()
    data[:, 9] = 0.0  # a dead crossline
    k = 1
    seed = (5, 4, float(v.horizons[k, 5, 4]))
    ev = "peak" if v.polarity[k] > 0 else "trough"
    s = horizon.trace_surface(data, seed, event=ev, workers=1, roi=(0, 19, 0, 15))
    ds = s.to_dataset()
    r = ds[N.UNTRACED_REASON].values
    assert (r[:, 9] == N.REASON_INVALID).all()
    assert (r[:, 16:] == N.REASON_OUTSIDE_ROI).all()
    assert (r[np.isfinite(s.sample_index)] == N.REASON_TRACED).all()
    assert (r[~np.isfinite(s.sample_index)] != N.REASON_TRACED).all()
    assert ds[N.UNTRACED_REASON].attrs["flag_meanings"].split()[3] == "stopped"
    # with the global step off the surface is the march's alone
    s0 = horizon.trace_surface(data, seed, event=ev, workers=1, roi=(0, 19, 0, 15),
                               params=horizon.TraceParams.seismic(event=ev,
                                                                  surface_global=False))
    assert s0.info["global_step"] is None and s.info["global_step"] is not None


def test_data_cuts_spread_along_a_fault_line_but_not_from_a_lone_bad_trace():
    vol, truth = _faulted_volume()
    rng = np.random.default_rng(9)
    vol[5, 5] = rng.standard_normal(vol.shape[2])  # one trace unlike its neighbours
    z = np.full(truth.shape, truth[0, 0])  # flat: wrong past the fault at inline 12
    gather = GS.TraceGatherer(vol, None, np.ones(z.shape, bool))
    kd, _kr, level = GS.data_cuts(z, gather, 3)
    assert 0 < level < 1
    assert not kd[11].any()  # every step across the fault is cut
    assert kd[:11].sum() + kd[12:].sum() >= kd[:11].size + kd[12:].size - 2  # lone trace
    kd0, _, _ = GS.data_cuts(z, gather, 0)
    assert not kd0[4, 5] and not kd0[5, 5]  # ... whose own steps are cut without spreading
    cut = GS.line_cuts(z, gather, 3, level)
    assert cut[11].all() and cut[12].all()
    assert not cut[5, 5] and cut.sum() == 2 * z.shape[1]


def test_repair_outliers_fixes_islands_and_leaves_a_fault_alone():
    vol, truth = _faulted_volume()
    gather = GS.TraceGatherer(vol, None, np.ones(truth.shape, bool))
    # a 2 x 3 island and a lone point a cycle (7 samples) off, away from the fault
    z = truth.copy()
    z[3:5, 8:11] += 7.0
    z[8, 15] -= 7.0
    moved = GS.repair_outliers(z, gather, period=7.0, seed=(3, 2), half_window=6, tol=3.5)
    assert moved == 7
    assert np.abs(z - truth).max() <= 1.0
    # along the fault the neighbours of the two sides disagree: nothing moves
    z2 = truth.copy()
    assert GS.repair_outliers(z2, gather, 7.0, (3, 2), 6, 3.5) == 0
    np.testing.assert_array_equal(z2, truth)
    # a whole side off is not an outlier (that is the patch solve's job)
    z3 = truth.copy()
    z3[12:] = truth[0, 0]
    GS.repair_outliers(z3, gather, 7.0, (3, 2), 6, 3.5)
    assert np.abs(z3[14:] - truth[0, 0]).max() == 0.0


def test_straddling_pairs_split_the_way_around_from_the_fault_crossing():
    # two patches side by side (rows 0-3 and 4-7); the data forbid the steps between
    # them on columns 0-5 (a fault) and allow them on columns 6-9 (past its tip)
    labels = np.zeros((8, 10), np.int64)
    labels[4:] = 1
    use = np.ones(labels.shape, bool)
    allow_d = np.ones((7, 10), bool)
    allow_d[3, :6] = False
    allow_r = np.ones((8, 9), bool)
    pa, pb, group, lo, hi, full, clean = GS.straddling_pairs(
        labels, use, (1, 2), max_pairs=100, min_pairs=1, details=True,
        allowed_steps=(allow_d, allow_r))
    assert np.array_equal(lo, [0, 0]) and np.array_equal(hi, [1, 1])
    assert sorted(clean.tolist()) == [False, True]
    # gap 1: one pair per column; gap 2: two per column (rows 2-4 and 3-5)
    g_clean = int(np.flatnonzero(clean)[0])
    assert full[g_clean] == 4 * 3 and full[1 - g_clean] == 6 * 3
    cols = pa[group == g_clean, 1]
    assert cols.min() >= 6
    np.testing.assert_array_equal(pa[:, 1], pb[:, 1])
    # without the data's steps every pair is in one group
    out = GS.straddling_pairs(labels, use, (1, 2), max_pairs=100, min_pairs=1, details=True)
    assert out[3].size == 1 and out[5][0] == 30 and not out[6][0]


def test_absorb_fragments_takes_a_shattered_side_from_the_trusted_one():
    vol, truth = _faulted_volume()
    gather = GS.TraceGatherer(vol, None, np.ones(truth.shape, bool))
    # past the fault the march wandered from reflector to reflector: 2 x 2 fragments,
    # each a different whole number of cycles (7 samples) and the throw off
    z = truth.copy()
    bi, bj = np.meshgrid(np.arange(12) // 2, np.arange(20) // 2, indexing="ij")
    z[12:] = truth[0, 0] + 7.0 * ((bi + 2 * bj) % 5) - 14.0
    level = GS._edge_level(z, gather)  # the fault's steps are cut (lag-0 tall windows)
    keep_d, keep_r, _ = GS.data_cuts(z, gather, 0, level)
    lab, _n = GS.patch_labels(z, 3.5, keep_d, keep_r)
    assert np.bincount(lab[12:].ravel()).max() < GS.MIN_PATCH  # too small for the solve
    moved = GS.absorb_fragments(z, gather, period=7.0, seed=(3, 5), half_window=6,
                                tol=3.5, level=level)
    assert moved >= 200
    assert np.abs(z - truth).max() <= 1.0
    # a surface that is right as a whole is left alone, fragments of right points too
    z2 = truth.copy()
    assert GS.absorb_fragments(z2, gather, 7.0, (3, 5), 6, 3.5, 0.0) == 0
    np.testing.assert_array_equal(z2, truth)
    z3 = truth.copy()
    z3[5, 7] = np.nan  # holes leave a few points in small patches: they stay right
    z3[6, 6] = np.nan
    GS.absorb_fragments(z3, gather, 7.0, (3, 5), 6, 3.5, 0.0)
    fin = np.isfinite(z3)
    assert np.abs(z3[fin] - truth[fin]).max() <= 1.0


def _dipping_fault_volume(ni=40, nx=8, ns=260, x0=20, dip=0.3, throw=12.0, zc=130.0, seed=1):
    """A laterally continuous reflectivity displaced by ``throw`` samples on the hanging
    side of a plane dipping ``dip`` inlines per sample through inline ``x0`` at ``zc``;
    the true surface (NaN in the gap the dipping plane leaves) -> (data, z)."""
    rng = np.random.default_rng(seed)
    f = np.convolve(rng.standard_normal(ns + 200), np.hanning(9), mode="same")
    zz = np.arange(ns, dtype=float)
    data = np.empty((ni, nx, ns))
    z = np.full((ni, nx), np.nan)
    for i in range(ni):
        hang = i > x0 + dip * (zz - zc)
        data[i, :] = np.interp(zz - np.where(hang, throw, 0.0) + 100, np.arange(ns + 200), f)
        if i <= x0:
            z[i] = zc  # footwall
        elif i > x0 + dip * throw:
            z[i] = zc + throw  # hanging wall
    return data, z


def test_short_window_check_keeps_a_right_crossing_of_a_dipping_plane(monkeypatch):
    # both sides are traced right (true lag 0 between the patches), but the tall windows
    # of the pairs straddle the dipping plane: above and below the event the other side's
    # reflectors are displaced by the throw, so the tall vote says -throw
    data, z = _dipping_fault_volume()
    g = GS.TraceGatherer(data, None, np.ones(data.shape[:2], bool))
    lab, n = GS.patch_labels(z, 3.0)
    assert n == 2
    monkeypatch.setattr(GS, "SHORT_CHECK", "off")
    lag_old = GS._group_lags(z, g, lab, lab >= 0, 10.0)[2]
    assert abs(lag_old[0] + 12.0) < 1.0  # the tall windows alone: biased by the throw
    for mode in ("hold", "drop"):
        monkeypatch.setattr(GS, "SHORT_CHECK", mode)
        _lo, _hi, lag, weight, margin, _ = GS._group_lags(z, g, lab, lab >= 0, 10.0)
        assert lag[0] == 0.0 and margin[0] >= GS.SPLIT_MARGIN and weight[0] > 0
    # a vertical plane, the hanging side traced flat across it (really 12 samples off):
    # short and tall windows agree, and the lag stands
    data, z = _dipping_fault_volume(dip=0.0)
    g = GS.TraceGatherer(data, None, np.ones(data.shape[:2], bool))
    z[np.isfinite(z)] = 130.0
    z[20, :] = np.nan  # keep the two sides apart as patches
    lab, n = GS.patch_labels(z, 3.0)
    assert n == 2
    for mode in ("off", "hold", "drop"):
        monkeypatch.setattr(GS, "SHORT_CHECK", mode)
        lag = GS._group_lags(z, g, lab, lab >= 0, 10.0)[2]
        assert abs(lag[0] - 12.0) < 1.0


def _huber_cost(c, lo, hi, lag, w, delta):
    r = np.abs(c[hi] - c[lo] - lag)
    return float(np.sum(w * np.where(r <= delta, 0.5 * r ** 2, delta * r - 0.5 * delta ** 2)))


def _one_wrong_strong_group():
    """Patch 1 joined to the seed's patch 0 by one strong wrong vote (+29) and by six
    weaker right paths through patches 2..7 (votes 0): the spanning tree of the
    strongest groups starts patch 1 at +29."""
    lo, hi, lag, w = [0], [1], [29.0], [1.0]
    for k in range(2, 8):
        lo += [0, 1]
        hi += [k, k]
        lag += [0.0, 0.0]
        w += [0.5, 0.5]
    return np.array(lo), np.array(hi), np.array(lag), np.array(w)


def test_solve_offsets_reweights_until_the_robust_optimum(monkeypatch):
    lo, hi, lag, w = _one_wrong_strong_group()
    c, reached, _ = GS.solve_offsets(8, lo, hi, lag, w, 0, delta=1.0)
    assert reached.all()
    # the right paths outweigh the one wrong group: patch 1 does not move (|c| < 1)
    assert abs(c[1]) < 1.0
    # the Huber optimum: its gradient (finite differences over the free offsets) is zero
    eps = 1e-5
    for k in range(1, 8):
        e = np.zeros(8)
        e[k] = eps
        g = (_huber_cost(c + e, lo, hi, lag, w, 1.0)
             - _huber_cost(c - e, lo, hi, lag, w, 1.0)) / (2 * eps)
        assert abs(g) < 1e-3
    # four reweightings from the tree's start (the former fixed count) stop half-way:
    # a right patch moved by a compromise no group voted for
    monkeypatch.setattr(GS, "SOLVE_ITERATIONS", 4)
    monkeypatch.setattr(GS, "SOLVE_TOL", 0.0)
    c4, *_ = GS.solve_offsets(8, lo, hi, lag, w, 0, delta=1.0)
    assert c4[1] > 5.0


def _peak(max_lag, at, height, width=2.0, base=0.0):
    lags = np.arange(-max_lag, max_lag + 1)
    return base + height * np.exp(-0.5 * ((lags - at) / width) ** 2)


def test_score_check_vetoes_a_compromise_and_keeps_a_supported_move():
    ml = 30
    # patches: 0 the seed's, 1 big and right, 2 small and held at the march's lag
    # against 1 (its vote 0, though it is off), 3 beyond a fault, 20 samples off
    lo = np.array([0, 1, 0])
    hi = np.array([1, 2, 3])
    curve = np.stack([_peak(ml, 0.0, 0.6),     # 0-1: right at lag 0
                      _peak(ml, 0.0, 0.5),     # 1-2: lag 0 (a held vote)
                      _peak(ml, -20.0, 0.7)])  # 0-3: the throw
    npairs = np.array([16, 6, 16])
    size = np.array([900, 800, 20, 300])
    # the solve's compromise: 1 and 2 moved together by 6.8, 3 by its throw
    c = np.array([0.0, 6.8, 6.8, -20.0])
    move = np.array([False, True, True, True])
    kept = GS.score_check(GS._Groups(lo, hi, curve, npairs, ml), c, move, size, 0)
    assert kept.tolist() == [False, False, False, True]
    # a move its groups support is kept whatever its neighbours
    c2 = np.array([0.0, 0.0, 0.0, -20.0])
    kept2 = GS.score_check(GS._Groups(lo, hi, curve, npairs, ml), c2,
                           np.array([False, False, False, True]), size, 0)
    assert kept2.tolist() == [False, False, False, True]
    # unknown curves (windows off the data) leave the solve's move as it is
    nan_curve = np.full_like(curve, np.nan)
    kept3 = GS.score_check(GS._Groups(lo, hi, nan_curve, npairs, ml), c, move, size, 0)
    assert kept3.tolist() == [False, True, True, True]


def test_group_lags_curves_are_the_mean_scores_of_the_votes():
    vol, truth = _faulted_volume(seed=5)
    z = truth.copy()
    z[12:] -= 13.0  # the march carried flat across the fault
    lab = np.zeros(z.shape, np.int64)
    lab[12:] = 1
    g = GS.TraceGatherer(vol, None, np.ones(z.shape, bool))
    plain = GS._group_lags(z, g, lab, lab >= 0, 10.0)
    lo, hi, lag, _w, _m, _ns, curve, npairs, ml = GS._group_lags(z, g, lab, lab >= 0, 10.0,
                                                                curves=True)
    # the same votes with or without the curves
    np.testing.assert_array_equal(plain[2], lag)
    assert lo.tolist() == [0] and hi.tolist() == [1] and npairs[0] >= GS.MIN_PAIRS
    assert curve.shape == (1, 2 * ml + 1)
    # the vote is the throw and the curve's best lag (refined within half a sample)
    assert abs(lag[0] - 13.0) <= 0.5
    assert abs(lag[0] - (np.nanargmax(curve[0]) - ml)) <= 0.5
    # the curve is the mean correlation of the pairs: at most 1, near 1 at the throw
    assert np.nanmax(curve) <= 1.0 + 1e-9 and curve[0, ml + 13] > 0.8
