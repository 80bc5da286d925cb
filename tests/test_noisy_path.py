"""The noisy-section path's shortcuts give what the long way gives: the guide pass
against a whole ``trace_curve``, the band's sample indices against a mask, the spread
and the polarity test on those indices, the band smoothing with gaps against NumPy."""

import numpy as np
import pytest

from horizon import TraceParams, trace_curve
from horizon import _kernels_dipband as KB
from horizon import reference as R
from horizon import trace as T
from horizon.synthetic import seismic_section
from horizon.tracing.conditioning import _robust_spread


def _mask(band, shape):
    j = np.arange(shape[1])[None, :]
    return (j >= band[0][:, None]) & (j < band[1][:, None])


@pytest.mark.parametrize("gaps", [False, True])
def test_guide_path_is_the_points_of_a_whole_trace(gaps, monkeypatch):
    sec = seismic_section(120, 160, noise=0.5, n_reflectors=3, shape="folded", seed=21)
    data = sec.data.copy()
    valid = np.ones(data.shape, bool)
    if gaps:
        valid[30:33, :] = False  # the backward run stops there
        valid[:, :12] = False
        data[~valid] = np.nan
    t, y = 70, float(sec.horizons[1, 70])
    valid[t, round(y)] = True
    data[t, round(y)] = sec.data[t, round(y)]
    p = TraceParams.seismic()
    q = p.replace(dip_smoothing=0, fault_consensus=False, smoothing=0.0,
                  smoothing_along=None, record=False, segment_length=2 * p.segment_length)
    g = trace_curve(data, (t, y), axis=0, params=q, mask=~valid)
    # the guide takes its scale from fewer samples: its path moves by bits only
    along, across = T._guide_path(data, valid, t, y, q)
    assert along.size > 20
    assert np.array_equal(along, g.along)
    np.testing.assert_allclose(across, g.across, rtol=0, atol=1e-6)
    # from as many samples as trace_curve: the same points, bit for bit
    monkeypatch.setattr(T, "GUIDE_SPREAD_SAMPLES", 65536)
    along, across = T._guide_path(data, valid, t, y, q)
    assert np.array_equal(along, g.along)
    assert np.array_equal(across, g.across)


def test_band_index_is_the_valid_samples_of_the_band():
    rng = np.random.default_rng(5)
    shape = (40, 57)
    valid = rng.random(shape) > 0.2
    lo = rng.integers(-6, 60, shape[0])
    hi = lo + rng.integers(-4, 40, shape[0])  # empty, inverted and clipped bands too
    idx = T._band_index((lo, hi), valid)
    assert np.array_equal(idx, np.flatnonzero(valid & _mask((lo, hi), shape)))


@pytest.mark.parametrize("shape", [(40, 57), (400, 301)])  # one flat step, then k = 2
def test_spread_on_band_indices_is_the_spread_on_the_masked_band(shape):
    rng = np.random.default_rng(6)
    data = rng.standard_normal(shape)
    valid = rng.random(shape) > 0.1
    lo = rng.integers(0, shape[1] // 2, shape[0])
    band = (lo, lo + shape[1] // 3)
    idx = T._band_index(band, valid)
    assert _robust_spread(data, valid, idx) == _robust_spread(data, valid & _mask(band, shape))


def test_weak_polarity_on_band_indices_is_the_masked_test():
    rng = np.random.default_rng(7)
    plain = rng.standard_normal((60, 80))
    smooth = 0.3 * plain + 0.1 * rng.standard_normal(plain.shape)
    valid = rng.random(plain.shape) > 0.05
    lo = rng.integers(0, 40, 60)
    band = (lo, lo + 30)
    idx = T._band_index(band, valid)
    resid = (plain - smooth)[valid & _mask(band, plain.shape)]
    level = 2.0 * np.std(resid) / np.sqrt(10.4 - 1.0)  # N_eff of half-length 6 ~ 10.4
    for v0 in (0.5 * level, 2.0 * level):
        by_index = T._weak_polarity(v0, plain, smooth, valid, None, 6, idx)
        assert by_index == T._weak_polarity(v0, plain, smooth, valid, band, 6)
        assert by_index == (v0 < level)


def test_band_smoothing_with_gaps_and_ragged_bands_matches_reference():
    rng = np.random.default_rng(13)
    n, m = 36, 50
    t = np.arange(n)[:, None]
    j = np.arange(m)[None, :]
    d = np.cos(2 * np.pi * (j - 0.9 * t) / 10.0) + 0.4 * rng.standard_normal((n, m))
    v = (rng.random((n, m)) > 0.03).astype(np.uint8)
    w = np.array([1.0, 2.0, 3.0, 2.0, 1.0])
    lo = rng.integers(-5, 45, n)
    hi = lo + rng.integers(-2, 30, n)
    out = np.empty_like(d)
    KB.dip_smooth_band(d, v, lo, hi, 4, 6, 3.0, w, out)
    np.testing.assert_allclose(out, R.dip_smooth_band_ref(d, v, np.maximum(lo, 0), hi, w),
                               atol=1e-9)
    inside = _mask((lo, hi), d.shape) & (v == 1)
    assert np.array_equal(out[~inside], d[~inside])
    assert np.any(out[inside] != d[inside])


def _low_contrast_whole_image(data, valid, t_seed, j_seed, p):
    """The contrast test with the differences of the whole image (as before)."""
    d = np.diff(data, axis=1)
    dv = valid[:, 1:] & valid[:, :-1]
    step = max(1, -(-d.size // 65536))
    diffs = d.ravel()[::step][dv.ravel()[::step]]
    if diffs.size < 16:
        return False
    noise = 1.4826 * float(np.median(np.abs(diffs - np.median(diffs)))) / np.sqrt(2.0)
    W, L = p.half_window, 3 * p.segment_length
    sl = (slice(max(0, t_seed - L), t_seed + L + 1), slice(max(0, j_seed - W), j_seed + W + 1))
    win = data[sl][valid[sl]]
    if win.size < 4 or noise <= 0:
        return False
    return float(np.percentile(np.abs(win - np.median(win)), 95)) < 4.0 * noise


@pytest.mark.parametrize("shape", [(300, 301), (1000, 140), (40, 30)])
def test_contrast_test_on_sampled_differences_is_the_whole_image_test(shape):
    from horizon.tracing.conditioning import _low_contrast

    rng = np.random.default_rng(shape[0])
    p = TraceParams.lines()
    j = np.arange(shape[1])[None, :]
    for amp in (0.3, 1.0, 3.0):  # both answers occur
        data = amp * np.cos(j / 3.0) + rng.standard_normal(shape)
        valid = rng.random(shape) > 0.05
        t0, j0 = shape[0] // 2, shape[1] // 2
        assert _low_contrast(data, valid, t0, j0, p) == \
            _low_contrast_whole_image(data, valid, t0, j0, p)
    answers = {_low_contrast(a * np.cos(j / 3.0) + rng.standard_normal(shape),
                             np.ones(shape, bool), t0, j0, p) for a in (0.1, 10.0)}
    assert answers == {True, False}


def test_noise_ratio_is_one_minus_the_median_best_pair_correlation():
    """Against the definition, pair by pair with the NumPy reference correlation."""
    from horizon.reference import lag_ncc_ref
    from horizon.structure import noise_ratio

    rng = np.random.default_rng(9)
    for noise, gaps in ((0.0, False), (0.5, False), (0.5, True)):
        sec = seismic_section(60, 200, noise=noise, n_reflectors=3, seed=3)
        valid = np.ones(sec.data.shape, bool)
        if gaps:
            valid[rng.random(valid.shape) < 0.2] = False
            valid[30:34] = False  # pairs with no valid window: left out
        v8 = valid.astype(np.uint8)
        for t0 in (0, 30, 59):
            lo = max(0, min(t0 - 12, 59 - 24))
            best = []
            for t in range(lo, min(lo + 24, 59)):
                c = lag_ncc_ref(sec.data, v8, t, 100.0, t + 1, 100.0, 50, 3)
                if np.isfinite(c).any():
                    best.append(np.nanmax(c))
            want = 1.0 - np.median(best) if best else 0.0
            np.testing.assert_allclose(noise_ratio(sec.data, valid, t0, 100.0), want,
                                       atol=1e-9)
    clean = noise_ratio(seismic_section(60, 200, seed=3).data, np.ones((60, 200), bool),
                        30, 100.0)
    noisy = noise_ratio(seismic_section(60, 200, noise=0.5, seed=3).data,
                        np.ones((60, 200), bool), 30, 100.0)
    assert clean < 0.1
    assert noisy > 0.3


def test_replaced_parameters_are_remembered_and_equal_to_replace():
    p = TraceParams.seismic()
    a = T._replaced(p, event="trough", max_jump=8)
    assert a == p.replace(event="trough", max_jump=8)
    assert T._replaced(p, max_jump=8, event="trough") is a  # the order does not matter
    assert T._replaced(p, event="peak") != a


def _stacked_polarity_arrays(data, valid, t_seed, y_seed, half, reach):
    """The stacked polarity with the offsets as arrays throughout (as before)."""
    from horizon.structure import local_dip

    n, m = data.shape
    span = 3 * half + reach + 8
    t0, t1 = max(0, t_seed - half - 5), min(n, t_seed + half + 6)
    j = round(y_seed)
    j0, j1 = max(0, j - span), min(m, j + span + 1)
    d = np.ascontiguousarray(data[t0:t1, j0:j1], dtype=np.float64)
    v = np.ascontiguousarray(valid[t0:t1, j0:j1], dtype=bool)
    dip = local_dip(np.where(v, d, 0.0), v)
    grid = np.arange(j1 - j0, dtype=np.float64)
    off = np.arange(-reach, reach + 1, dtype=np.float64)
    acc = np.zeros(off.size)
    count = 0
    for sgn in (1, -1):
        y = y_seed - j0
        for t in range(t_seed, t_seed + sgn * (half + 1), sgn):
            if t < t0 or t >= t1:
                break
            if t != t_seed:
                k = min(max(round(y), 0), j1 - j0 - 1)
                y += sgn * float(dip[t - sgn - t0, k])
            if (t != t_seed or sgn == 1) and -0.5 <= y <= j1 - j0 - 0.5:
                ys = y + off
                ks = np.clip(np.round(ys).astype(np.int64), 0, j1 - j0 - 1)
                if v[t - t0, ks].all() and ys[0] >= 0 and ys[-1] <= j1 - j0 - 1:
                    acc += np.interp(ys, grid, d[t - t0])
                    count += 1
    return 0.0 if count == 0 else float(acc[np.argmax(np.abs(acc))]) / count


def test_stacked_polarity_with_scalar_checks_is_the_array_version():
    rng = np.random.default_rng(10)
    nonzero = 0
    for _ in range(120):
        n, m = int(rng.integers(5, 50)), int(rng.integers(10, 100))
        d = rng.standard_normal((n, m))
        v = rng.random((n, m)) > rng.choice([0.0, 0.05, 0.3])
        t, y = int(rng.integers(0, n)), float(rng.uniform(-0.4, m - 0.6))
        half, reach = int(rng.integers(0, 7)), int(rng.integers(0, 4))
        got = T._stacked_polarity(d, v, t, y, half, reach)
        assert got == _stacked_polarity_arrays(d, v, t, y, half, reach)
        nonzero += got != 0.0
    assert nonzero > 60


def test_short_noise_reading_skips_the_smoothing_of_deep_sparse_sections(monkeypatch):
    """``conditioning.NOISE_SHORT_HALF``: where the wide window reads noise between
    sparse reflectors but a window of about the march's reads a coherent reflector, the
    curve is the ``dip_smoothing=0`` curve; where both read noise, the smoothed one;
    with None, the wide reading alone (the default)."""
    from horizon.structure import noise_ratio
    from horizon.tracing import conditioning as CD

    p = TraceParams.seismic()
    deep = seismic_section(240, 1001, noise=0.2, n_reflectors=5, shape="folded", seed=101)
    t, y = 120, float(deep.horizons[2, 120])
    ok = np.ones(deep.data.shape, bool)
    wide, short = noise_ratio(deep.data, ok, t, y), noise_ratio(deep.data, ok, t, y, half=12)
    assert wide > CD.NOISY_RATIO and short <= 0.25  # the misread the setting is for
    default = trace_curve(deep.data, (t, y), axis=0, params=p)
    assert default.info["dip_smoothing"] == 6
    monkeypatch.setattr(CD, "NOISE_SHORT_HALF", 12)
    monkeypatch.setattr(CD, "NOISY_RATIO_SHORT", 0.25)
    got = trace_curve(deep.data, (t, y), axis=0, params=p)
    plain = trace_curve(deep.data, (t, y), axis=0, params=p.replace(dip_smoothing=0))
    assert got.info["dip_smoothing"] == 0
    assert np.array_equal(got.along, plain.along) and np.array_equal(got.across, plain.across)
    # a threshold just below the short reading: the wide reading decides again
    monkeypatch.setattr(CD, "NOISY_RATIO_SHORT", short - 1e-9)
    again = trace_curve(deep.data, (t, y), axis=0, params=p)
    assert again.info["dip_smoothing"] == 6
    assert np.array_equal(again.across, default.across)
    # heavy noise: both readings call it noisy, the section is smoothed
    monkeypatch.setattr(CD, "NOISY_RATIO_SHORT", 0.25)
    noisy = seismic_section(240, 1001, noise=0.5, n_reflectors=5, shape="folded", seed=101)
    yn = float(noisy.horizons[2, 120])
    assert noise_ratio(noisy.data, ok, t, yn, half=12) > 0.25
    assert trace_curve(noisy.data, (t, yn), axis=0, params=p).info["dip_smoothing"] == 6


def test_path_confidence_traces_plain_and_scores_along_the_path(monkeypatch):
    """``conditioning.PATH_CONFIDENCE``: where the short reading is low, a section the
    wide reading would smooth is traced as with ``dip_smoothing=0`` (the same points),
    its confidence the tall-window match on the dip smoothing of the band around that
    path (not the plain section's); below ``PATH_KEEP`` it is traced again with the
    smoothing in that band; None is the default."""
    from horizon.structure import noise_ratio, smooth_along_dip_band
    from horizon.tracing import conditioning as CD

    p = TraceParams.seismic()
    deep = seismic_section(240, 1001, noise=0.2, n_reflectors=5, shape="dipping", seed=100)
    t, y = 120, float(deep.horizons[1, 120])
    ok = np.ones(deep.data.shape, bool)
    short = noise_ratio(deep.data, ok, t, y, half=CD.PATH_SHORT_HALF)
    default = trace_curve(deep.data, (t, y), axis=0, params=p)
    assert default.info["dip_smoothing"] == 6 and "path_confidence" not in default.info
    plain = trace_curve(deep.data, (t, y), axis=0, params=p.replace(dip_smoothing=0))
    monkeypatch.setattr(CD, "PATH_CONFIDENCE", short + 1e-9)
    monkeypatch.setattr(CD, "PATH_KEEP", 0.5)
    monkeypatch.setattr(CD, "PATH_MARCH_SIM", 0.83)  # this march reads ~0.85
    got = trace_curve(deep.data, (t, y), axis=0, params=p)
    assert got.info["path_confidence"] == "kept" and got.info["path_smoothing"] == 6
    assert got.info["dip_smoothing"] == 0
    assert np.array_equal(got.along, plain.along) and np.array_equal(got.across, plain.across)
    # the confidence is scored on the smoothed band: the plain curve's calibrated
    # confidence is lower (the tall windows of the plain section hold more noise)
    assert np.mean(got.flags == 0) >= 0.9 > np.mean(plain.flags == 0)
    assert np.mean(got.confidence) > np.mean(plain.confidence)
    # the raw score: the smoothed band's lag-0 match (T._smoothed_confidence) of the path
    d = deep.data / np.std(deep.data)
    band = T._path_band(got.along, got.across, *d.shape, p)
    sm = smooth_along_dip_band(d, ok, 6, *band)
    raw = T._smoothed_confidence(sm, ok.view(np.uint8), plain, 6)
    raw_plain = T._smoothed_confidence(d, ok.view(np.uint8), plain, 6)
    assert np.nanmean(raw) > np.nanmean(raw_plain) + 0.05
    # a smoothing the user asked for is not skipped
    asked = trace_curve(deep.data, (t, y), axis=0, params=p.replace(dip_smoothing=6))
    assert asked.info["dip_smoothing"] == 6 and "path_confidence" not in asked.info
    # the fallback: an unreachable share traces again, smoothed in the plain path's band
    monkeypatch.setattr(CD, "PATH_KEEP", 1.01)
    again = trace_curve(deep.data, (t, y), axis=0, params=p)
    assert again.info["path_confidence"] == "traced again"
    assert again.info["dip_smoothing"] == 6
    monkeypatch.setattr(CD, "PATH_CONFIDENCE", None)
    banded = T.trace_curve(deep.data, (t, y), axis=0, params=p, _dip_band=band)
    assert np.array_equal(again.across, banded.across)
    # the early exit: march matches below PATH_MARCH_SIM, smoothed in the march's band
    monkeypatch.setattr(CD, "PATH_KEEP", 0.5)
    monkeypatch.setattr(CD, "PATH_CONFIDENCE", short + 1e-9)
    monkeypatch.setattr(CD, "PATH_MARCH_SIM", 0.99)
    early = trace_curve(deep.data, (t, y), axis=0, params=p)
    assert early.info["path_confidence"] == "march" and early.info["dip_smoothing"] == 6
    march = trace_curve(deep.data, (t, y), axis=0,
                        params=p.replace(dip_smoothing=0, fault_consensus=False))
    monkeypatch.setattr(CD, "PATH_CONFIDENCE", None)
    mband = T._path_band(march.along, march.across, *d.shape, p)
    banded = T.trace_curve(deep.data, (t, y), axis=0, params=p, _dip_band=mband)
    assert np.array_equal(early.across, banded.across)
    # a threshold just below the short reading: the default curve
    monkeypatch.setattr(CD, "PATH_CONFIDENCE", short - 1e-9)
    same = trace_curve(deep.data, (t, y), axis=0, params=p)
    assert np.array_equal(same.across, default.across)
    assert np.array_equal(same.confidence, default.confidence)
