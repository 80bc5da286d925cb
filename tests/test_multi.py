"""Several horizons (trace_surfaces) and guided tracing (trace_surface(guide=...))."""

import numpy as np
import pytest

import horizon
import horizon.multi as M
from horizon import synthetic
from horizon._names import FLAG_GUIDE_DISAGREE
from horizon._repick import match_reference, nan_median_filter, reference_wavelet
from horizon.errors import SeedError
from horizon.surface import Surface


@pytest.fixture(scope="module")
def vol3():
    return synthetic.seismic_volume(32, 30, 200, n_reflectors=3, noise=0.1,
                                    amplitude_fold=4, seed=5)


def _seeds(v, i0=12, j0=14):
    return [(i0, j0, float(v.horizons[r, i0, j0])) for r in range(v.horizons.shape[0])]


def test_trace_surfaces_result_and_dataset(vol3):
    da = vol3.to_dataarray()
    seeds = [{"iline": 112, "xline": 314, "twt": float(vol3.horizons[r, 12, 14]) * 4.0}
             for r in range(3)]
    res = horizon.trace_surfaces(da, seeds, names=["top", "mid", "base"], workers=1)
    assert res.sample_index.shape == (3, 32, 30)
    assert res.crossings() == 0
    for r in range(3):
        assert np.mean(np.abs(res.sample_index[r] - vol3.horizons[r]) <= 1) > 0.95
    ds = res.to_dataset()
    assert ds["twt"].dims == ("horizon", "iline", "xline")
    assert list(ds.horizon.values) == ["top", "mid", "base"]
    for v in ("sample_index", "amplitude", "similarity", "confidence", "flags", "dip_iline"):
        assert ds[v].dims == ("horizon", "iline", "xline")
    assert ds["isochron"].dims == ("interval", "iline", "xline")
    np.testing.assert_allclose(ds["isochron"].values[0],
                               ds["twt"].values[1] - ds["twt"].values[0])
    assert ds["cdp_x"].dims == ("iline", "xline")
    assert res["mid"] is res.surfaces[1]


def test_crossing_seeds_refused_before_tracing(vol3, monkeypatch):
    def boom(*a, **k):
        raise AssertionError("traced although the seeds force a crossing")

    monkeypatch.setattr(M, "trace_surface", boom)
    s = _seeds(vol3)
    with pytest.raises(SeedError, match=r"seed 2 .* and seed 1 .* would force horizons 1 "
                                        r"and 2 to cross"):
        M.trace_surfaces(vol3.data, [s[1], s[0]])
    # far apart: seed 2 is 60 samples above seed 1 but only 3 traces away
    far = [(12, 14, s[2][2]), (15, 14, s[0][2])]
    with pytest.raises(SeedError, match="3 traces away"):
        M.trace_surfaces(vol3.data, far)
    with pytest.raises(SeedError, match="would force horizons 1 and 2"):
        M.trace_surfaces(vol3.data, [s[0], s[0]])  # touching


def _as_surface(z, conf, period, event, W=8):
    ni, nx = z.shape
    return Surface(sample_index=z.copy(), similarity=np.where(np.isfinite(z), 0.9, np.nan),
                   confidence=conf.copy(), flags=np.zeros((ni, nx), np.uint8),
                   amplitude=np.zeros((ni, nx)), dip_iline=np.zeros((ni, nx)),
                   dip_xline=np.zeros((ni, nx)), period=period, seed_index=(0, 0, 0.0),
                   params=horizon.TraceParams.seismic(event=event, half_window=W),
                   event=event, _geom={})


def test_joint_step_repairs_an_uncertain_horizon_and_never_crosses(vol3):
    """The lower horizon skipped up onto the upper one in a patch (touching it) and
    stopped in another: the certain upper one and the isochron put it back."""
    v = vol3
    ev = ["peak" if p > 0 else "trough" for p in v.polarity[:2]]
    z0, z1 = v.horizons[0].copy(), v.horizons[1].copy()
    c0 = np.full(z0.shape, 0.9)
    c1 = np.full(z1.shape, 0.9)
    z1[3:9, 4:12] = z0[3:9, 4:12]  # touching: a crossing for the order
    c1[3:9, 4:12] = 0.2
    z1[20:26, 18:25] = np.nan  # not traced
    surfs = [_as_surface(z0, c0, v.period_samples, ev[0]),
             _as_surface(z1, c1, v.period_samples, ev[1])]
    for vote in (False, True):  # the isochron prior alone, and after the stack's vote
        # (the joint patch offsets, tested on their own below, would fix the patch first)
        Z, _C, F, info = M.joint_step(v.data, surfs, ev, allowed=np.ones(z0.shape, bool),
                                      min_separation=1.0, agree_fraction=0.5, vote=vote,
                                      offsets=False)
        assert np.all(Z[1] - Z[0] >= 1.0)
        assert np.abs(Z[1][3:9, 4:12] - v.horizons[1][3:9, 4:12]).max() < 1.0
        assert np.abs(Z[1][20:26, 18:25] - v.horizons[1][20:26, 18:25]).max() < 1.0
        assert np.all(F[1][3:9, 4:12] & M.FLAG_NEIGHBOUR)
        if vote:
            assert info["voted"][1] + info["repicked"][1] == 48
            assert info["vote_filled"][1] + info["filled"][1] == 42
            assert info["voted"][1] > 0 and info["vote_filled"][1] > 0
        else:
            assert info["repicked"][1] == 48 and info["filled"][1] == 42
        np.testing.assert_array_equal(Z[0], z0)  # the certain one is untouched


def test_stack_vote_certain_horizons_outvote_an_unsure_one(vol3):
    """Three horizons: the middle one is a period off in one block and the top one in
    another, each unsure there; the two others agree and put it back. A sure pick that
    less sure neighbours contradict stays, and does not move them either."""
    v = vol3
    H = v.horizons.astype(float)
    P = float(v.period_samples)
    Z = H.copy()
    C = np.full(Z.shape, 0.9)
    F = np.zeros(Z.shape, np.uint16)
    Z[1, 4:10, 4:10] += P  # a cycle skip of the middle horizon, unsure
    C[1, 4:10, 4:10] = 0.15
    Z[0, 18:24, 16:22] -= P  # the top one skipped up elsewhere, unsure
    C[0, 18:24, 16:22] = 0.15
    Z[2, 25:28, 2:5] += P  # the base one skipped but is sure of it; its two less sure
    C[0, 25:28, 2:5] = C[1, 25:28, 2:5] = 0.35  # neighbours agree: nobody moves
    refs = [reference_wavelet(v.data, H[k], np.ones(H[k].shape, bool), 8) for k in range(3)]
    info = M.stack_vote(v.data, Z, C, F, [P] * 3, refs, allowed=np.ones(Z.shape[1:], bool))
    assert np.abs(Z[1, 4:10, 4:10] - H[1, 4:10, 4:10]).max() < 1.0
    assert np.abs(Z[0, 18:24, 16:22] - H[0, 18:24, 16:22]).max() < 1.0
    assert np.all(F[1, 4:10, 4:10] & M.FLAG_NEIGHBOUR)
    np.testing.assert_array_equal(Z[2, 25:28, 2:5], H[2, 25:28, 2:5] + P)
    assert info["voted"][1] >= 36 and info["voted"][0] >= 36
    # nothing else moved by more than a sample
    moved = np.abs(Z - H) > 1.0
    moved[1, 4:10, 4:10] = moved[0, 18:24, 16:22] = moved[2, 25:28, 2:5] = False
    assert not moved.any()


@pytest.mark.parametrize("support", [1, 2])
def test_stack_vote_one_neighbour_alone_moves_no_pick_by_a_period(vol3, monkeypatch,
                                                                   support):
    """Two horizons: the lower one a period off and unsure in a block, untraced in
    another. With VOTE_MIN_SUPPORT 2 the one confident neighbour's prediction alone
    does not move a traced pick by a period (it only fills the untraced block); with
    1 it moves it back onto its event."""
    import horizon.multi_vote as MV

    monkeypatch.setattr(MV, "VOTE_MIN_SUPPORT", support)
    v = vol3
    H = v.horizons[:2].astype(float)
    P = float(v.period_samples)
    Z = H.copy()
    C = np.full(Z.shape, 0.9)
    F = np.zeros(Z.shape, np.uint16)
    Z[1, 4:10, 4:10] += P
    C[1, 4:10, 4:10] = 0.15
    Z[1, 20:24, 18:22] = np.nan
    C[1, 20:24, 18:22] = 0.0
    refs = [reference_wavelet(v.data, H[k], np.ones(H[k].shape, bool), 8) for k in range(2)]
    info = M.stack_vote(v.data, Z, C, F, [P] * 2, refs, allowed=np.ones(Z.shape[1:], bool))
    assert np.abs(Z[1, 20:24, 18:22] - H[1, 20:24, 18:22]).max() < 1.0  # filled
    assert info["vote_filled"][1] == 16
    if support == 1:
        assert np.abs(Z[1, 4:10, 4:10] - H[1, 4:10, 4:10]).max() < 1.0
        assert info["voted"][1] >= 36
    else:
        np.testing.assert_array_equal(Z[1, 4:10, 4:10], H[1, 4:10, 4:10] + P)
    np.testing.assert_array_equal(Z[0], H[0])


def test_order_enforced_without_the_joint_step(vol3):
    v = vol3
    z0, z1 = v.horizons[0].copy(), v.horizons[1].copy()
    z1[:5] = z0[:5] - 2.0  # crossing
    surfs = [_as_surface(z0, np.full(z0.shape, 0.9), v.period_samples, "peak"),
             _as_surface(z1, np.full(z1.shape, 0.3), v.period_samples, "peak")]
    Z, _, _, info = M.joint_step(v.data, surfs, ["peak", "peak"],
                                 allowed=np.ones(z0.shape, bool), min_separation=1.0,
                                 agree_fraction=0.5, rounds=0)
    assert info["removed_for_order"] == [0, 5 * z0.shape[1]]
    with np.errstate(invalid="ignore"):
        assert not np.any(Z[1] - Z[0] < 1.0)


def test_match_reference_against_loops():
    rng = np.random.default_rng(0)
    vol = rng.standard_normal((4, 3, 50))
    ref = rng.standard_normal(7)
    ref /= np.linalg.norm(ref)
    ii, jj = np.nonzero(np.ones((4, 3), bool))
    pred = 10 + 30 * rng.random(ii.size)
    pos, ncc = match_reference(vol, ii, jj, pred, ref, 4)
    for n in range(ii.size):
        tr = vol[ii[n], jj[n]]
        k0 = round(pred[n])
        best, bk = -np.inf, None
        for k in range(k0 - 4, k0 + 5):
            w = tr[k - 3: k + 4]
            c = w @ ref / np.linalg.norm(w)
            if c > best:
                best, bk = c, k
        assert ncc[n] == pytest.approx(best)
        assert abs(pos[n] - bk) <= 0.5


def _match_reference_numpy(vol, ii, jj, pred, ref, radius):
    """Plain-NumPy reference of the re-picking kernel (vectorised over the points)."""
    pos = np.full(pred.size, np.nan)
    ncc = np.full(pred.size, np.nan)
    ok = np.isfinite(pred)
    if not ok.any():
        return pos, ncc
    h = (ref.size - 1) // 2
    ns = vol.shape[2]
    ii, jj, p = ii[ok], jj[ok], pred[ok]
    k0 = np.round(p).astype(np.int64)
    shifts = np.arange(-radius - 1, radius + 2)
    centres = k0[:, None] + shifts[None, :]
    idx = centres[..., None] + np.arange(-h, h + 1)
    valid = ((idx >= 0) & (idx < ns)).all(axis=-1)
    w = vol[ii[:, None, None], jj[:, None, None], np.clip(idx, 0, ns - 1)].astype(float)
    nw = np.linalg.norm(w, axis=-1)
    with np.errstate(invalid="ignore", divide="ignore"):
        c = np.where(valid & (nw > 0), (w @ ref) / nw, np.nan)
    inner = np.abs(centres - p[:, None]) <= radius + 0.5
    inner[:, 0] = inner[:, -1] = False
    cc = np.where(inner & np.isfinite(c), c, -np.inf)
    m = np.argmax(cc, axis=1)
    rows = np.arange(p.size)
    good = np.isfinite(cc[rows, m])
    a, b, d = c[rows, m - 1], c[rows, m], c[rows, np.minimum(m + 1, shifts.size - 1)]
    den = a - 2 * b + d
    with np.errstate(invalid="ignore", divide="ignore"):
        frac = np.where(np.isfinite(den) & (den < 0), 0.5 * (a - d) / den, 0.0)
    pos[ok] = np.where(good, centres[rows, m] + np.clip(frac, -0.5, 0.5), np.nan)
    ncc[ok] = np.where(good, b, np.nan)
    return pos, ncc


@pytest.mark.parametrize("dtype", [np.float32, np.float64])
def test_match_reference_kernel_against_numpy(dtype):
    rng = np.random.default_rng(3)
    vol = rng.standard_normal((6, 5, 40)).astype(dtype)
    vol[2, 3] = 0.0  # a dead trace: no correlation anywhere
    vol[4, 1, 10:30] = 0.0  # a dead stretch
    ii, jj = np.nonzero(np.ones((6, 5), bool))
    ii, jj = np.repeat(ii, 3), np.repeat(jj, 3)
    for radius, h in ((0, 3), (1, 4), (4, 2)):
        ref = rng.standard_normal(2 * h + 1)
        ref /= np.linalg.norm(ref)
        pred = rng.uniform(-4, 44, ii.size)  # some near and beyond the ends
        pred[::11] = np.nan
        got = match_reference(vol, ii, jj, pred, ref, radius)
        want = _match_reference_numpy(vol, ii, jj, pred, ref, radius)
        for g, w in zip(got, want):
            np.testing.assert_array_equal(np.isnan(g), np.isnan(w))
            np.testing.assert_allclose(g[np.isfinite(g)], w[np.isfinite(w)], atol=1e-9)
        assert np.isnan(got[1][(ii == 2) & (jj == 3)]).all()


def test_reference_and_median_filter():
    t = np.arange(80, dtype=float)
    z = np.full((5, 6), 30.0) + np.arange(6)[None, :] * 0.5
    vol = np.cos(2 * np.pi * (t[None, None] - z[:, :, None]) / 12.0)
    ref = reference_wavelet(vol, z, np.ones(z.shape, bool), 4)
    expect = np.cos(2 * np.pi * np.arange(-4, 5) / 12.0)
    np.testing.assert_allclose(ref, expect / np.linalg.norm(expect), atol=1e-3)
    a = np.arange(30, dtype=float).reshape(5, 6)
    a[2, 2] = np.nan
    med = nan_median_filter(a, 1)
    for i in range(5):
        for j in range(6):
            box = a[max(i - 1, 0): i + 2, max(j - 1, 0): j + 2]
            assert med[i, j] == np.nanmedian(box)


# ---------------------------------------------------------------------------- guides
@pytest.fixture(scope="module")
def faulted():
    return synthetic.seismic_volume(40, 36, 200, n_reflectors=2, noise=0.1, fault_throw=8.0,
                                    amplitude_fold=4, seed=6)


def test_guide_extends_corrects_and_flags(faulted):
    v = faulted
    da = v.to_dataarray()
    true = v.horizons[0]
    gd = true + np.random.default_rng(1).normal(0, 0.5, true.shape)
    gd[3:9, 20:30] += v.period_samples  # one cycle off: the data disagree
    gd[15:20, 3:9] = np.nan  # a hole in the guide
    gd[32:] = np.nan  # the guide stops short of the last ilines
    guide = da.isel(twt=0, drop=True).copy(data=gd * v.dt_ms).rename("twt")
    p = horizon.TraceParams.seismic(max_jump=16)
    s = horizon.trace_surface(da, guide=guide, params=p, workers=1)
    z = s.sample_index
    assert np.mean(np.abs(z - true) <= 1) > 0.97
    assert np.mean(np.abs(z[32:] - true[32:]) <= 1) > 0.95  # extended past the guide
    assert np.mean((s.flags[3:9, 20:30] & FLAG_GUIDE_DISAGREE) != 0) > 0.9
    outside = np.ones(true.shape, bool)
    outside[3:9, 20:30] = False
    assert np.mean((s.flags[outside] & FLAG_GUIDE_DISAGREE) != 0) < 0.05
    assert s.info["guide"]["disagree"] >= 54
    ds = s.to_dataset()
    assert "512 guide_disagree: the data disagree with the guide" in ds["flags"].attrs["flag_descriptions"]


def test_guide_from_a_file_and_no_seed_at_all(faulted, tmp_path):
    pytest.importorskip("xtgeo")
    v = faulted
    da = v.to_dataarray()
    from horizon import io

    ds = da.isel(twt=0, drop=True).copy(data=v.horizons[1] * v.dt_ms).rename("twt")
    io.export_surface(ds, tmp_path / "g.gri")
    s = horizon.trace_surface(da, guide=str(tmp_path / "g.gri"), workers=1)
    assert np.mean(np.abs(s.sample_index - v.horizons[1]) <= 1) > 0.97
    with pytest.raises(SeedError, match="needs a seed"):
        horizon.trace_surface(da)


def test_continuous_region_against_a_flood_fill():
    rng = np.random.default_rng(4)
    th = 50 + np.cumsum(rng.normal(0, 0.3, (12, 14)), axis=1)
    th[:, 9:] += 8.0  # a step: one horizon missed a throw beyond xline index 9
    th[3, 2] = np.nan
    got = M.continuous_region(th, 2.5, (6, 3))
    want = np.zeros(th.shape, bool)
    stack = [(6, 3)]
    want[6, 3] = True
    while stack:
        i, j = stack.pop()
        for a, b in ((i + 1, j), (i - 1, j), (i, j + 1), (i, j - 1)):
            if 0 <= a < 12 and 0 <= b < 14 and not want[a, b] and np.isfinite(th[a, b]) \
                    and abs(th[a, b] - th[i, j]) <= 2.5:
                want[a, b] = True
                stack.append((a, b))
    np.testing.assert_array_equal(got, want)
    assert not got[:, 9:].any() and got[:, :9].sum() == 12 * 9 - 1


def test_map_kernels_against_their_numpy_references():
    from horizon.reference.repick import continuous_region as region_ref
    from horizon.reference.repick import nan_median_filter as median_ref

    rng = np.random.default_rng(11)
    for trial in range(6):
        ni, nx = rng.integers(1, 14, 2)
        a = rng.normal(0, 3, (ni, nx)).round(1)  # ties: the median of equal values
        a[rng.random((ni, nx)) < 0.3] = np.nan
        where = rng.random((ni, nx)) < 0.6
        for r in (1, 2, 3):
            for w in (None, where):
                got = nan_median_filter(a, r, where=w)
                want = median_ref(a, r, where=w)
                np.testing.assert_array_equal(np.isnan(got), np.isnan(want))
                np.testing.assert_allclose(got[np.isfinite(got)], want[np.isfinite(want)],
                                           rtol=0, atol=1e-12)
        th = 40 + np.cumsum(rng.normal(0, 1.2, (ni, nx)), axis=1)
        th[rng.random((ni, nx)) < 0.15] = np.nan
        for anchor in (None, (int(ni // 2), int(nx // 2)), (0, 0)):
            np.testing.assert_array_equal(M.continuous_region(th, 1.5, anchor),
                                          region_ref(th, 1.5, anchor))


def test_joint_offsets_give_a_horizon_the_throw_its_neighbours_take():
    from horizon.multi_joint import _LazyRefs, joint_offsets

    v = synthetic.seismic_volume(40, 36, 200, n_reflectors=3, noise=0.1, fault_throw=8.0,
                                 amplitude_fold=4, seed=6)
    vol = np.asarray(v.data, dtype=np.float64)
    true = v.horizons[:3].astype(float)
    period = float(v.period_samples)
    Z = true.copy()
    far = np.zeros(Z.shape[1:], bool)
    far[v.fault_iline + 1:] = True  # beyond the fault
    Z[1][far] += period  # the middle horizon took the wrong throw: one cycle off
    C = np.full(Z.shape, 0.9)
    C[1][far] = 0.3  # and is unsure there
    F = np.zeros(Z.shape, np.uint16)
    refs = _LazyRefs(vol, Z.copy(), [~far] * 3, [6, 6, 6])
    seeds = [(5, 18)] * 3
    info = joint_offsets(vol, Z, C, F, [period] * 3, refs, seeds, agree_fraction=0.5,
                         min_separation=1.0)
    assert info["offset_moved"][1] > 0.9 * far.sum()
    assert np.mean(np.abs(Z[1][far] - true[1][far]) <= 1) > 0.95
    assert np.all((F[1][far] & M.FLAG_NEIGHBOUR) != 0)
    for k in (0, 2):  # the certain neighbours stay
        np.testing.assert_array_equal(Z[k], true[k])
    # without the wrong throw nothing moves
    Z2, C2, F2 = true.copy(), np.full(Z.shape, 0.9), np.zeros(Z.shape, np.uint16)
    info = joint_offsets(vol, Z2, C2, F2, [period] * 3, refs, seeds, agree_fraction=0.5,
                         min_separation=1.0)
    assert sum(info["offset_moved"]) == 0
    np.testing.assert_array_equal(Z2, true)


@pytest.mark.parametrize("border", [True, False])
def test_isochron_step_weighed_by_the_whole_border(monkeypatch, border):
    """Two patches of the upper horizon (rows 0-19 / 20-39), one of the lower; the
    isochron steps by 5 samples between them. The step is the median over an even
    subset of at most OFFSET_MAX_PAIRS pairs; its weight counts every pair straddling
    the border (gaps 1, 2, 4, 8 along the ilines: 15 pairs per column) with
    OFFSET_BORDER_WEIGHT, else only the subset's."""
    import horizon.multi_offsets as MO

    monkeypatch.setattr(MO, "OFFSET_BORDER_WEIGHT", border)
    ni, nx = 40, 36
    La = np.zeros((ni, nx), np.int64)
    La[20:] = 1
    Lb = np.zeros((ni, nx), np.int64)
    th = np.full((ni, nx), 30.0)
    th[20:] += 5.0
    th += np.random.default_rng(0).normal(0, 0.1, th.shape)
    q1, p1, q2, p2, d, cnt = MO._isochron_groups(La, Lb, th, small=1.0)
    assert len(d) == 1 and (q1[0], q2[0], p1[0], p2[0]) == (0, 1, 0, 0)
    assert d[0] == pytest.approx(5.0, abs=0.3)
    assert cnt[0] == (nx * (1 + 2 + 4 + 8) if border else MO.OFFSET_MAX_PAIRS)


def test_shared_preparation_gives_the_same_surfaces_as_single_runs(vol3):
    """trace_surfaces prepares the volume once (input, statistics, scale, one thread
    pool): each horizon as traced is bit for bit the one trace_surface gives alone."""
    from horizon.surface import trace_surface as engine

    v = vol3
    da = v.to_dataarray()
    seeds = [(10, 12, float(v.horizons[k, 10, 12])) for k in range(2)]
    res = horizon.trace_surfaces(da, seeds, workers=2)
    shared: dict = {}
    try:
        again = [engine(da, s, workers=2, _shared=shared) for s in seeds]
    finally:
        shared["pool"].shutdown()
    assert "volume_part" in shared
    for a, b, s in zip(res.independent, again, seeds):
        alone = horizon.trace_surface(da, s, workers=2)
        for x in (a, b):
            np.testing.assert_array_equal(x.sample_index, alone.sample_index)
            np.testing.assert_array_equal(x.flags, alone.flags)
            np.testing.assert_array_equal(x.confidence, alone.confidence)
