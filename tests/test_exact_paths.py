"""Faster twins that must give the same numbers, bit for bit, as the code they replace:
the patch kernel of the local dip, the polarity stack's scalar interpolation, the
all-valid spread, the curve features' NaN replacement."""

import numpy as np
import pytest

from horizon._kernels_structure import local_dip_patch
from horizon.structure import _local_dip_numpy, local_dip
from horizon.tracing.conditioning import _robust_spread
from horizon.tracing.seeds import _interp_unit, stacked_polarity


def _same(a, b):
    """Equal bit for bit (signed zeros and NaN patterns included)."""
    a, b = np.asarray(a, np.float64), np.asarray(b, np.float64)
    return a.shape == b.shape and a.tobytes() == b.tobytes()


def _patches(rng):
    for it in range(120):
        n, m = int(rng.integers(1, 28)), int(rng.integers(1, 50))
        d = rng.standard_normal((n, m)) * 10.0 ** rng.uniform(-3, 3)
        if it % 4 == 0:
            d = np.round(d)  # ties and zeros
        if it % 9 == 0:
            d[:] = 0.0  # tyy all 0: the floor of the denominator
        v = rng.random((n, m)) > (0.25 if it % 2 else 0.0)
        yield d, v


def test_local_dip_patch_is_the_numpy_dip():
    rng = np.random.default_rng(3)
    for d, v in _patches(rng):
        out = np.empty(d.shape)
        local_dip_patch(d, v, 9, 13, 3.0, out)
        assert _same(out, _local_dip_numpy(d, v, (9, 13), 3.0)), d.shape
        # other box sizes and clip (size 1: that axis left alone)
        out2 = np.empty(d.shape)
        local_dip_patch(d, v, 1, 5, 0.5, out2)
        assert _same(out2, _local_dip_numpy(d, v, (1, 5), 0.5))


def test_local_dip_takes_the_kernel_for_patches_only():
    rng = np.random.default_rng(4)
    d = rng.standard_normal((17, 35))
    v = rng.random(d.shape) > 0.1
    assert _same(local_dip(d, v), _local_dip_numpy(d, v, (9, 13), 3.0))
    # float32 data, non-bool validity and whole sections keep the NumPy path
    d32 = d.astype(np.float32)
    assert _same(local_dip(d32, v), _local_dip_numpy(d32, v, (9, 13), 3.0))
    with pytest.raises(IndexError):  # empty: the NumPy path's error, as before
        local_dip(np.zeros((0, 5)), np.zeros((0, 5), bool))
    big = rng.standard_normal((200, 120))
    vb = np.ones(big.shape, bool)
    assert _same(local_dip(big, vb), _local_dip_numpy(big, vb, (9, 13), 3.0))


def test_interp_unit_is_np_interp():
    rng = np.random.default_rng(5)
    for it in range(3000):
        m = int(rng.integers(1, 30))
        row = rng.standard_normal(m) * 10.0 ** rng.uniform(-4, 4)
        if it % 3 == 0:
            row = np.round(row)
        x = float(rng.uniform(-2.0, m + 1.0))
        if it % 7 == 0:
            x = float(rng.integers(-1, m + 1))  # on a sample, and the ends
        if it % 101 == 0:
            x = float("nan")
        want = np.interp(np.array([x]), np.arange(m, dtype=np.float64), row)[0]
        assert _same(_interp_unit(row, x), want), (m, x)


def _dip_stack_numpy(data, valid, t_seed, y_seed, half, reach):
    """The polarity stack as written before its scalar interpolation (np.interp)."""
    n, m = data.shape
    span = 3 * half + reach + 8
    t0, t1 = max(0, t_seed - half - 5), min(n, t_seed + half + 6)
    j = round(y_seed)
    j0, j1 = max(0, j - span), min(m, j + span + 1)
    d = np.ascontiguousarray(data[t0:t1, j0:j1], dtype=np.float64)
    v = np.ascontiguousarray(valid[t0:t1, j0:j1], dtype=bool)
    dip = _local_dip_numpy(np.where(v, d, 0.0), v, (9, 13), 3.0)
    grid = np.arange(j1 - j0, dtype=np.float64)
    off = np.arange(-reach, reach + 1, dtype=np.float64)
    last = j1 - j0 - 1
    acc = np.zeros(off.size)
    count = 0
    for sgn in (1, -1):
        y = y_seed - j0
        for t in range(t_seed, t_seed + sgn * (half + 1), sgn):
            if t < t0 or t >= t1:
                break
            if t != t_seed:
                k = min(max(round(y), 0), last)
                y += sgn * float(dip[t - sgn - t0, k])
            if (t != t_seed or sgn == 1) and -0.5 <= y <= j1 - j0 - 0.5:
                row = v[t - t0]
                if y + off[0] >= 0 and y + off[-1] <= last and \
                        all(row[min(max(round(y + o), 0), last)] for o in off):
                    acc += np.interp(y + off, grid, d[t - t0])
                    count += 1
    return acc, count


def test_dip_stack_is_the_numpy_stack():
    from horizon.tracing.seeds import _dip_stack

    rng = np.random.default_rng(6)
    data = rng.standard_normal((40, 90))
    data[:, 30:60] += 3.0 * np.sin(np.arange(30) / 2.0)  # a reflector pattern with dip 0
    valid = rng.random(data.shape) > 0.05
    n_stacked = 0
    for _ in range(60):
        t_seed, y_seed = int(rng.integers(0, 40)), float(rng.uniform(0.0, 89.0))
        half, reach = int(rng.integers(1, 6)), int(rng.integers(0, 3))
        acc, count = _dip_stack(data, valid, t_seed, y_seed, half, reach)
        want, want_count = _dip_stack_numpy(data, valid, t_seed, y_seed, half, reach)
        assert count == want_count
        assert _same(acc, want)
        n_stacked += count > 0
    assert n_stacked > 30
    assert stacked_polarity(np.zeros((10, 20)), np.zeros((10, 20), bool), 5, 10.0) == 0.0


def test_robust_spread_all_valid_is_the_masked_pick():
    rng = np.random.default_rng(7)
    data = rng.standard_normal((300, 301))
    valid = np.ones(data.shape, bool)
    k = -(-data.size // 65536)
    flat = data.reshape(-1)
    want = float(np.std(flat[::k][valid.reshape(-1)[::k]]))
    assert _same(_robust_spread(data, valid)[0], want)
    # the caller's own test of the mask: the same pick
    assert _same(_robust_spread(data, valid, all_valid=True)[0], want)
    valid[5, 7] = False  # one invalid sample: the mask path, the same rule
    want = float(np.std(flat[::k][valid.reshape(-1)[::k]]))
    assert _same(_robust_spread(data, valid)[0], want)
    assert _same(_robust_spread(data, valid, None, 65536, False)[0], want)


def test_nan_to_0_is_nan_to_num():
    from horizon.calibration import _nan_to_0

    x = np.array([0.5, np.nan, -np.inf, np.inf, -0.0, 2.0])
    for a in (x, x[[0, 4, 5]], x.astype(np.float32), np.arange(4)):
        got, want = _nan_to_0(a), np.nan_to_num(a, nan=0.0)
        assert got.dtype == want.dtype and got.tobytes() == want.tobytes()
        assert got is not a


def _small_arrays(rng, count=3000):
    """1-D float64 arrays of a curve's sizes, with ties, signed zeros, infinities and NaNs."""
    for it in range(count):
        n = int(rng.integers(1, 400))
        a = rng.standard_normal(n)
        if it % 3 == 0:
            a = np.round(a)
        if it % 5 == 0:
            a[rng.random(n) < 0.3] = np.nan
        if it % 7 == 0:
            a[rng.random(n) < 0.2] = -0.0
        if it % 11 == 0:
            a[rng.random(n) < 0.1] = np.inf
        if it % 13 == 0:
            a[rng.random(n) < 0.1] = -np.inf
        yield a


def test_small_medians_are_numpys():
    from horizon._smallstats import median, nanmedian

    rng = np.random.default_rng(11)
    n_nan = 0
    for a in _small_arrays(rng):
        keep = a.copy()
        n_nan += bool(np.isnan(a).any())
        assert _same(median(a), float(np.median(a)))
        if not np.isnan(a).all():
            assert _same(nanmedian(a), float(np.nanmedian(a)))
        assert _same(a, keep)  # the input is left alone
    assert n_nan > 500
    # other arrays are NumPy's own
    assert median(np.arange(5)) == 2.0 and nanmedian(np.ones((2, 3))) == 1.0


def _old_run_points(runs, t_seed, y_seed):
    """``trace._run_points`` before it built the arrays by ranges and slices."""
    along = [np.array([t_seed], np.int64)]
    across = [np.array([y_seed])]
    bwd, fwd = runs.get("backward"), runs.get("forward")
    if bwd is not None and bwd["n_pts"] > 0:
        sl = np.arange(bwd["n_pts"], 0, -1)
        along.insert(0, t_seed - sl)
        across.insert(0, bwd["pos"][sl])
    if fwd is not None and fwd["n_pts"] > 0:
        idx = np.arange(1, fwd["n_pts"] + 1)
        along.append(t_seed + idx)
        across.append(fwd["pos"][idx])
    return (np.concatenate(along).astype(np.int64),
            np.concatenate(across).astype(float))


def test_run_points_is_the_concatenation():
    from horizon.trace import _run_points

    rng = np.random.default_rng(5)
    for it in range(200):
        runs = {}
        for name in ("backward", "forward"):
            if it % 5 == 0 and name == "forward":
                continue  # one direction only
            steps = int(rng.integers(0, 40))
            n_pts = int(rng.integers(0, steps + 1))
            pos = np.full(steps + 1, np.nan)
            pos[: n_pts + 1] = rng.standard_normal(n_pts + 1) * 30
            runs[name] = {"n_pts": n_pts, "pos": pos}
        t_seed, y_seed = int(rng.integers(40, 100)), float(rng.uniform(0, 50))
        got, want = _run_points(runs, t_seed, y_seed), _old_run_points(runs, t_seed, y_seed)
        assert got[0].dtype == want[0].dtype == np.int64
        assert np.array_equal(got[0], want[0]) and _same(got[1], want[1])


def _old_noise_ratio(data, valid, t_seed, y_seed, pairs=24, half=50, max_lag=3):
    """``structure.noise_ratio`` before the mask view and the small median."""
    from horizon import _kernels_faults as KF

    n = data.shape[0]
    d = np.ascontiguousarray(data, dtype=np.float64)
    v = np.ascontiguousarray(valid).astype(np.uint8)
    lo = max(0, min(t_seed - pairs // 2, n - 1 - pairs))
    ts = range(lo, min(lo + pairs, n - 1))
    out = np.empty((len(ts), 2 * max_lag + 1))
    for i, t in enumerate(ts):
        KF.lag_ncc(d, v, t, float(y_seed), t + 1, float(y_seed), half, max_lag, out[i])
    out = out[np.isfinite(out).any(axis=1)]
    if out.shape[0] == 0:
        return 0.0
    return float(1.0 - np.median(np.nanmax(out, axis=1)))


def test_noise_ratio_is_the_old_one():
    from horizon.structure import noise_ratio
    from horizon.synthetic import seismic_section

    for i, noise in enumerate((0.0, 0.3, 0.6)):
        sec = seismic_section(60, 120, noise=noise, n_reflectors=3, seed=20 + i)
        data = np.asarray(sec.data, np.float64)
        valid = np.ones(data.shape, bool)
        valid[:, :5] = False
        for t in (0, 17, 59):
            for vv in (valid, valid.T.copy().T, valid.astype(np.uint8)):
                assert _same(noise_ratio(data, vv, t, 40.0), _old_noise_ratio(data, vv, t, 40.0))


def _old_band_index(band, valid):
    """``trace._band_index`` before one repeat and the all-valid shortcut."""
    n, m = valid.shape
    lo = np.clip(np.asarray(band[0], np.int64), 0, m)
    hi = np.clip(np.asarray(band[1], np.int64), 0, m)
    cnt = np.maximum(hi - lo, 0)
    total = int(cnt.sum())
    start = np.repeat(np.arange(n, dtype=np.int64) * m + lo, cnt)
    off = np.arange(total, dtype=np.int64) - np.repeat(np.cumsum(cnt) - cnt, cnt)
    idx = start + off
    return idx[valid.reshape(-1)[idx]]


def test_band_index_is_the_old_one():
    from horizon.trace import _band_index

    rng = np.random.default_rng(9)
    for it in range(300):
        n, m = int(rng.integers(1, 40)), int(rng.integers(1, 60))
        lo = rng.integers(-5, m + 5, n)
        hi = lo + rng.integers(-3, m + 3, n)  # empty, reversed and clipped bands too
        valid = np.ones((n, m), bool) if it % 2 else rng.random((n, m)) > 0.2
        got, want = _band_index((lo, hi), valid), _old_band_index((lo, hi), valid)
        assert got.dtype == want.dtype == np.int64 and np.array_equal(got, want)
        # the caller's all-valid test: no look-up, the same indices
        alls = _band_index((lo, hi), valid, bool(valid.all()))
        assert alls.dtype == np.int64 and np.array_equal(alls, want)



def test_robust_spread_band_is_the_modulo_pick():
    from horizon.tracing.conditioning import _every

    rng = np.random.default_rng(17)
    for k in (1, 2, 3, 4, 7, 8, 16):
        index = np.unique(rng.integers(0, 300_000, 5000)).astype(np.int64)
        assert np.array_equal(_every(index, k), index % k == 0)
    for shape in ((300, 301), (200, 700), (100, 90)):  # k = 2, 3, 1
        data = rng.standard_normal(shape)
        valid = rng.random(shape) > 0.1
        index = np.flatnonzero(valid)[::3]
        k = max(1, -(-data.size // 65536))
        flat = data.reshape(-1)
        sub = flat[index[index % k == 0]] if k > 1 else flat[index]
        got = _robust_spread(data, valid, index)
        assert _same(got[0], float(np.std(sub))) and _same(got[1], float(sub[0]))


def test_stack_columns_is_np_stack():
    from horizon.calibration import _stack_columns

    rng = np.random.default_rng(19)
    for n in (0, 1, 7, 240):
        arrs = [rng.standard_normal(n) for _ in range(23)]
        arrs[3] = np.where(arrs[3] > 0, -0.0, np.nan)  # signed zeros and NaN kept
        got, want = _stack_columns(arrs), np.stack(arrs, axis=-1)
        assert got.flags.c_contiguous and _same(got, want)
    mixed = [np.arange(5), np.ones(5, bool), rng.standard_normal(5)]  # promoted alike
    assert _same(_stack_columns(mixed), np.stack(mixed, axis=-1))
    with pytest.raises(ValueError):
        _stack_columns([np.ones(3), np.ones(4)])


@pytest.mark.parametrize("gaps", [False, True])
def test_backward_rows_cut_to_the_read_columns_change_nothing(gaps, monkeypatch):
    # a deep section: the backward run's rows are copied for the path check over the
    # columns its windows read only; every score of the check and the curve must be
    # those computed from every column
    from horizon import TraceParams, faults, trace_curve
    from horizon import _kernels_faults as KF
    from horizon.synthetic import seismic_section

    sec = seismic_section(160, 700, noise=0.3, n_reflectors=9, shape="dipping", seed=4)
    mask = np.zeros(sec.data.shape, bool)
    if gaps:
        mask[20:23, 300:360] = True
        mask[:, :15] = True
    seed = (100, float(sec.horizons[4, 100]))
    p = TraceParams.seismic()
    seen, cut = [], []
    kernels = {name: getattr(KF, name) for name in ("lag0_scores", "path_consistency")}

    def spying(name):
        def f(*a):
            kernels[name](*a)
            seen.append([np.copy(x) for x in a[-3:]])  # the outputs (and todo/k_start)
        return f

    for name in kernels:
        monkeypatch.setattr(KF, name, spying(name))
    run_columns = faults._run_columns
    monkeypatch.setattr(faults, "_run_columns", lambda *a: cut.append(run_columns(*a))
                        or cut[-1])
    a = trace_curve(sec.data, seed, axis=0, params=p, mask=mask)
    assert any(c is not None and c.stop - c.start < sec.data.shape[1] for c in cut)
    scores, seen = seen, []
    monkeypatch.setattr(faults, "_run_columns", lambda *a: None)
    b = trace_curve(sec.data, seed, axis=0, params=p, mask=mask)
    assert len(scores) == len(seen) > 0
    for x, y in zip(scores, seen):
        assert all(_same(u, v) for u, v in zip(x, y))
    for name in ("along", "across", "flags", "confidence", "similarity"):
        assert _same(getattr(a, name), getattr(b, name)), name


def test_run_columns_hold_every_sample_the_path_check_reads():
    # the consensus kernels on a run's rows cut to faults._run_columns give the scores
    # of the whole rows, at every trace (todo everywhere), with gaps and untraced points
    from horizon import _kernels_faults as KF
    from horizon import faults

    rng = np.random.default_rng(11)
    halves = np.asarray(faults.HALVES, np.int64)
    gaps = np.asarray(faults.GAPS, np.int64)
    max_lag = 45
    cut = 0
    for it in range(12):
        n, m = int(rng.integers(12, 60)), int(rng.integers(300, 900))
        d = rng.standard_normal((n, m))
        v = (rng.random((n, m)) > (0.02 if it % 2 else 0.0)).astype(np.uint8)
        pos = np.clip(m / 2 + np.cumsum(rng.normal(0, 2, n)) + rng.uniform(-100, 100),
                      0, m - 1)
        pos[rng.random(n) < 0.1] = np.nan
        cols = faults._run_columns(pos, m, int(halves.max()), max_lag)
        if cols is None:
            continue
        cut += 1
        dc = np.ascontiguousarray(d[:, cols])
        vc = np.ascontiguousarray(v[:, cols])
        pc = pos - cols.start
        todo = np.ones(n, np.uint8)
        out = [np.zeros(n, np.int64), np.zeros(n), np.zeros(n, np.int64), np.zeros(n)]
        KF.path_consistency(d, v, pos, gaps, halves, max_lag, todo, out[0], out[1])
        KF.path_consistency(dc, vc, pc, gaps, halves, max_lag, todo, out[2], out[3])
        assert np.array_equal(out[0], out[2]) and _same(out[1], out[3])
        c0, c1 = np.empty(n), np.empty(n)
        KF.lag0_scores(d, v, pos, faults.SCREEN_GAPS, faults.SCREEN_HALVES, 0, c0)
        KF.lag0_scores(dc, vc, pc, faults.SCREEN_GAPS, faults.SCREEN_HALVES, 0, c1)
        assert _same(c0, c1)
    assert cut >= 6


def _old_curve_features(conf, similarity, anchor, along, across, flags, t_seed, doubt):
    """``calibration.curve_features`` as written before its rows were written in place
    (the oracle: its columns stacked, np.clip, the strided running median)."""
    from horizon import _names
    from horizon import calibration as CAL
    from horizon._filters import running_max, running_median
    from horizon._smallstats import median

    def nan0(x):
        a = np.array(x)
        return a if np.isfinite(a).all() else np.nan_to_num(a, nan=0.0, copy=False)

    def steps(along, across):
        if along.size < 3:
            return np.zeros(along.size)
        d = np.diff(across) / np.maximum(np.diff(along), 1)
        return np.concatenate(([0.0], np.abs(d - running_median(d, 11))))

    def steps_passed(along, across, t_seed):
        n = along.size
        fw, bw = along >= t_seed, along <= t_seed
        st = np.minimum(steps(along, np.asarray(across, float)), 10.0)
        st_fw = np.where(fw, st, 0.0)
        st_bw = np.where(along < t_seed, np.concatenate((st[1:], [0.0])), 0.0)
        passed_st = np.zeros(n)
        passed_st[fw] = np.maximum.accumulate(st_fw[fw])
        passed_st[bw] = np.maximum(passed_st[bw],
                                   np.maximum.accumulate(st_bw[bw][::-1])[::-1])
        return passed_st, (running_max(st, 9) if n else np.zeros(n))

    def crossing(along, t_seed, fault_jumps):
        a = np.asarray(along, float)
        out = [np.full(a.size, v) for v in CAL._NO_CROSSING]
        dist = np.full(a.size, np.inf)
        for j in fault_jumps:
            pos = float(j.position)
            beyond = (a > pos) if pos > t_seed else (a < pos)
            dj = np.abs(a - pos)
            take = beyond & (dj < dist)
            if not take.any():
                continue
            dist[take] = dj[take]
            for k, v in enumerate(CAL._jump_values(j)):
                out[k + 1][take] = v
        out[0] = np.where(np.isfinite(dist), np.exp(-np.minimum(dist, 1e3) / 10.0), 0.0)
        return out

    def breaks_passed(along, t_seed, breaks):
        a = np.asarray(along, float)
        count, dist = np.zeros(a.size), np.full(a.size, np.inf)
        for b in breaks:
            b = float(b)
            beyond = (a >= b) if b > t_seed else (a <= b)
            count += beyond
            dist = np.where(beyond, np.minimum(dist, np.abs(a - b) + 0.5), dist)
        near = np.where(np.isfinite(dist), np.exp(-np.minimum(dist, 1e3) / 10.0), 0.0)
        return np.minimum(count, 3.0), near

    n = along.size
    c = nan0(np.asarray(conf, float))
    med = max(median(c) if n else 0.0, 1e-3)
    run = CAL._running_mean(c, doubt.smooth) if n else c
    fl = np.asarray(flags).astype(np.uint16)
    passed, marg = CAL._jumps_passed(along, t_seed, (fl & _names.FLAG_JUMP) != 0,
                                     doubt.fault_jumps)
    other = (fl & CAL._OTHER) != 0
    d = CAL._distance_to(other)
    passed_st, near_st = steps_passed(along, across, t_seed)
    return np.stack([
        c, np.clip(c / med, 0.0, 3.0), np.clip(run / med, 0.0, 3.0),
        np.clip(nan0(similarity), -1.0, 1.0), np.clip(nan0(anchor), -1.0, 1.0),
        np.full(n, med), np.asarray(doubt.old_doubt, float), np.minimum(passed, 3.0),
        np.clip(marg, 0.0, 2.0), np.exp(-d / 5.0), other.astype(float),
        np.full(n, float(doubt.weak_polarity)),
        np.minimum(np.abs(along - t_seed) / 100.0, 3.0), np.minimum(passed_st, 5.0),
        np.minimum(near_st, 5.0), *crossing(along, t_seed, doubt.fault_jumps),
        *breaks_passed(along, t_seed, doubt.breaks)], axis=-1)


def _old_logistic(x, m):
    u = (x - np.asarray(m["mean"])) / np.asarray(m["scale"])
    s = u @ np.asarray(m["weights"]) + float(m["bias"])
    return 1.0 / (1.0 + np.exp(-np.clip(s, -40.0, 40.0)))


def _random_curves(rng, count=400):
    """Curves of every length 0-300: gaps in the traces, steps, NaN and infinite
    matches, signed zeros, float32 similarities, every flag bit, crossings on both sides
    of the seed (with and without their views), breaks."""
    from types import SimpleNamespace

    from horizon import _names
    from horizon.calibration import CurveDoubt

    for it in range(count):
        n = int(rng.integers(0, 300)) if it >= 8 else it
        along = np.cumsum(rng.integers(1, 3 if it % 4 else 2, n)) + int(rng.integers(0, 20))
        t_seed = int(along[rng.integers(0, n)]) if n else 5
        across = np.cumsum(rng.standard_normal(n) * (0.3 if it % 3 else 3.0)) + 100.0
        if it % 5 == 0 and n:
            across[rng.integers(0, n):] += 9.0  # a throw crossed without a jump
        if it % 6 == 0:
            across = np.round(across)
        conf = rng.random(n) * 1.2 - 0.1
        sim = rng.random(n) * 2.2 - 1.1
        anchor = rng.random(n) * 2.2 - 1.1
        if it % 7 == 0 and n:
            conf[rng.random(n) < 0.2] = np.nan
            sim[rng.random(n) < 0.1] = np.inf
            anchor[rng.random(n) < 0.1] = -0.0
        if it % 9 == 0:
            sim = sim.astype(np.float32)
        flags = np.zeros(n, np.uint8)
        if it % 2 and n:
            flags[rng.random(n) < 0.05] |= np.uint8(_names.FLAG_JUMP)
            flags[rng.random(n) < 0.05] |= np.uint8(_names.FLAG_DOUBT)
            flags[rng.random(n) < 0.03] |= np.uint8(1 << int(rng.integers(0, 8)))
        jumps = []
        for _ in range(int(rng.integers(0, 4)) if n else 0):
            info = {}
            if rng.random() < 0.6:
                info = {"warp_margin": float(rng.random()), "warp_throw": float(rng.integers(-9, 9)),
                        "ncc_throw": float(rng.integers(-9, 9)),
                        "source": "global" if rng.random() < 0.3 else "vote"}
            jumps.append(SimpleNamespace(position=float(rng.choice(along)) - 0.5,
                                         margin=float(rng.random() * 2.5 - 0.2), info=info,
                                         candidates=tuple(range(int(rng.integers(0, 7))))))
        breaks = [int(b) for b in rng.choice(along, int(rng.integers(0, 3)))] if n else []
        doubt = CurveDoubt(rng.random(n) < 0.2, jumps, int(rng.integers(1, 12)),
                           bool(it % 8 == 0), breaks=breaks)
        yield conf, sim, anchor, along, across, flags, t_seed, doubt


def test_curve_features_are_the_old_columns():
    from horizon import calibration as CAL

    rng = np.random.default_rng(13)
    n_jumps = n_nan = 0
    for args in _random_curves(rng):
        keep = [np.array(a, copy=True) for a in args[:6]]
        got = CAL.curve_features(*args)
        want = _old_curve_features(*args)
        assert got.flags.c_contiguous and got.shape == want.shape
        assert _same(got, want), args[3].size
        assert all(_same(a, k) for a, k in zip(args[:6], keep))  # inputs left alone
        n_jumps += len(args[7].fault_jumps) > 0
        n_nan += bool(np.isnan(args[0]).any())
        if CAL.CURVE_MODEL is not None and got.shape[0]:
            # the probability's clip by np.clip's ufunc: the same values
            m = CAL.CURVE_MODEL["models"][0]
            assert _same(CAL._logistic(got.copy(), m), _old_logistic(got, m))
    assert n_jumps > 100 and n_nan > 20


def test_running_median_is_the_filters_one():
    from horizon._filters import running_median
    from horizon.calibration import _running_median

    rng = np.random.default_rng(17)
    for a in _small_arrays(rng, 600):
        a = a[np.isfinite(a)]  # running_median's input: finite values
        if a.size == 0:
            continue
        for size in (1, 3, 11):
            assert _same(_running_median(a, size), running_median(a, size))


# -- defspeed4: the consensus screen's todo selection and its columns -------------------


def _old_screen_todo(c0, gain, max_scans):
    """The todo of ``faults._break_candidates`` as NumPy chose it (the oracle)."""
    from horizon._smallstats import nanmedian

    level = nanmedian(c0) if np.isfinite(c0).any() else 1.0
    low = np.isfinite(c0) & (c0 < level - 0.5 * gain)
    cc = np.where(low, c0, np.inf)
    inf = np.array([np.inf])
    left = np.concatenate((inf, cc[:-1]))
    right = np.concatenate((cc[1:], inf))
    todo = low & (cc <= left) & (cc <= right)
    idx = np.flatnonzero(todo)
    if idx.size > max_scans:
        todo[:] = False
        todo[idx[np.argsort(c0[idx], kind="stable")[:max_scans]]] = True
    return todo.astype(np.uint8)


def test_screen_todo_is_the_numpy_selection():
    from horizon import _kernels_faults as KF
    from horizon._smallstats import nanmedian

    rng = np.random.default_rng(5)
    for it in range(3000):
        n = int(rng.integers(1, 300))
        kind = it % 5
        if kind == 0:
            c0 = rng.uniform(-1, 1, n)
        elif kind == 1:
            c0 = np.round(rng.uniform(-1, 1, n), 1)  # many ties: median, minima, cut
        elif kind == 2:
            c0 = rng.uniform(0.5, 1, n)
            c0[rng.random(n) < 0.3] = np.nan
        elif kind == 3:
            c0 = np.round(rng.normal(0.7, 0.2, n), 2)
            c0[rng.random(n) < 0.1] = np.nan
            c0[rng.random(n) < 0.05] = rng.choice([np.inf, -np.inf, 0.0, -0.0])
        else:  # nothing finite, or one value
            c0 = np.full(n, np.nan)
            c0[rng.integers(0, n)] = rng.choice([np.inf, -np.inf, 0.3])
        gain = float(rng.choice([0.1, 0.0, 0.3]))
        max_scans = int(rng.choice([4, 1, 0, 10]))
        todo = np.full(n, 7, np.uint8)
        level = nanmedian(c0) if np.isfinite(c0).any() else 1.0
        count = KF.screen_todo(c0, level - 0.5 * gain, max_scans, todo)
        want = _old_screen_todo(c0, gain, max_scans)
        assert np.array_equal(todo, want) and count == int(want.sum()), it


def test_run_columns_is_the_finite_range():
    from horizon import faults

    def old(pos, m, half, max_lag):
        fin = pos[np.isfinite(pos)]
        if fin.size == 0:
            return None
        reach = half + max_lag + 2
        c0 = max(int(np.floor(fin.min())) - reach, 0)
        c1 = min(int(np.ceil(fin.max())) + reach + 1, m)
        return None if c0 == 0 and c1 == m else slice(c0, c1)

    rng = np.random.default_rng(8)
    for it in range(500):
        n = int(rng.integers(0, 40))
        pos = rng.uniform(-50, 1000, n)
        if it % 3 == 0:
            pos[rng.random(n) < 0.3] = np.nan
        if it % 11 == 0 and n:
            pos[0] = rng.choice([np.inf, -np.inf])
        if it % 5 == 0:
            pos = np.round(pos)
        m = int(rng.integers(50, 1200))
        assert faults._run_columns(pos, m, 60, 45) == old(pos, m, 60, 45), it


def test_confidence_from_the_screen_is_path_confidence(monkeypatch):
    # unsmoothed curves (the dip smoothing off or not needed) take their confidence
    # from the consensus screen's scores: the bits path_confidence gives, on plain,
    # faulted (retraced, spliced) and masked sections, both directions and one
    from horizon import TraceParams, faults, trace_curve
    from horizon.synthetic import Fault, seismic_section

    got = []
    fast = faults.path_confidence_of_runs

    def spying(data, valid, runs, t_seed, along, across, flags):
        conf = fast(data, valid, runs, t_seed, along, across, flags)
        got.append((conf, faults.path_confidence(data, valid, along, across, flags)))
        return conf

    monkeypatch.setattr(faults, "path_confidence_of_runs", spying)
    p = TraceParams.seismic(dip_smoothing=0)
    cases = []
    for i in range(6):
        kw = {"fault_throw": 6.0 + 3 * i, "fault_trace": 60 + 10 * i} if i % 2 else {}
        if i == 5:  # a dipping fault with a zone (the layered generator)
            kw = {"faults": [Fault(throw=11.0, dip=0.3, width=4)], "reflectivity": "layered"}
        sec = seismic_section(150, 260, noise=0.1 + 0.05 * i, n_reflectors=6,
                              shape=("dipping", "folded", "sinusoidal")[i % 3],
                              seed=40 + i, **kw)
        cases.append((sec, (75, float(sec.horizons[2, 75])), None, "both"))
    sec = cases[0][0]
    mask = np.zeros(sec.data.shape, bool)
    mask[100:104, :] = True
    cases.append((sec, (50, float(sec.horizons[2, 50])), mask, "both"))
    cases.append((sec, (3, float(sec.horizons[2, 3])), None, "both"))  # seed at the edge
    cases.append((sec, (75, float(sec.horizons[2, 75])), None, "forward"))
    for sec, seed, mask, direction in cases:
        trace_curve(sec.data, seed, axis=0, mask=mask,
                    params=p.replace(direction=direction))
    assert len(got) == len(cases)
    assert sum(c is not None for c, _ in got) >= len(cases) - 2
    for c, want in got:
        assert c is None or _same(c, want)


def test_running_extreme_wide_is_the_running_extreme():
    from horizon._filters import running_extreme_wide, running_max, running_min

    rng = np.random.default_rng(2)
    for it in range(400):
        n = int(rng.integers(1, 300))
        a = rng.normal(0, 50, n) + rng.uniform(0, 500)
        if it % 3 == 0:
            a = np.round(a)  # ties
        size = int(rng.integers(1, 600))
        assert _same(running_extreme_wide(a, size, np.maximum), running_max(a, size)), it
        assert _same(running_extreme_wide(a, size, np.minimum), running_min(a, size)), it
