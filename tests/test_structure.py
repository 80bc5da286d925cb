"""Structure-oriented smoothing: the band kernel's fast path (no gaps) against NumPy."""

import numpy as np

from horizon import _kernels_dipband as KB
from horizon import reference as R


def _section(rng, n=28, m=46, dip=0.7):
    t = np.arange(n)[:, None]
    j = np.arange(m)[None, :]
    return np.cos(2 * np.pi * (j - dip * t) / 9.0) + 0.4 * rng.standard_normal((n, m))


def test_band_smoothing_without_gaps_matches_reference():
    rng = np.random.default_rng(11)
    d = _section(rng)
    v = np.ones(d.shape, np.uint8)
    w = np.array([1.0, 2.0, 3.0, 4.0, 3.0, 2.0, 1.0])
    lo = rng.integers(-3, 30, d.shape[0])  # bands past the edges are clipped
    hi = lo + rng.integers(0, 25, d.shape[0])
    out = np.empty_like(d)
    KB.dip_smooth_band(d, v, lo, hi, 4, 6, 3.0, w, out)
    np.testing.assert_allclose(out, R.dip_smooth_band_ref(d, v, np.maximum(lo, 0), hi, w),
                               atol=1e-9)
    inside = (np.arange(d.shape[1])[None, :] >= lo[:, None]) & \
        (np.arange(d.shape[1])[None, :] < hi[:, None])
    assert np.array_equal(out[~inside], d[~inside])  # outside the band: the input
    assert np.any(out[inside] != d[inside])


def test_band_smoothing_one_gap_takes_the_checked_path():
    rng = np.random.default_rng(12)
    d = _section(rng, dip=-1.3)
    v = np.ones(d.shape, np.uint8)
    v[13, 20] = 0
    w = np.array([1.0, 2.0, 1.0])
    lo = np.full(d.shape[0], 5, np.int64)
    hi = np.full(d.shape[0], 40, np.int64)
    out = np.empty_like(d)
    KB.dip_smooth_band(d, v, lo, hi, 4, 6, 3.0, w, out)
    ref = R.dip_smooth_band_ref(d, v, lo, hi, w)
    np.testing.assert_allclose(out, ref, atol=1e-9)
    assert out[13, 20] == d[13, 20]


def test_confidence_of_a_dip_smoothed_curve_reads_the_smoothed_section():
    """In heavy noise the curve is traced on the dip-smoothed section; its confidence
    (tall-window matches along the path) is measured there too, so a right path is not
    called doubtful because the plain section is noisy."""
    from horizon import TraceParams, trace_curve
    from horizon.faults import path_confidence
    from horizon.synthetic import seismic_section

    sec = seismic_section(90, 140, noise=0.5, n_reflectors=3, shape="dipping", seed=4)
    k, j = 1, 45
    c = trace_curve(sec.data, (j, float(sec.horizons[k, j])), axis=0,
                    params=TraceParams.seismic(dip_smoothing=6))
    assert c.info["dip_smoothing"] == 6
    right = np.abs(c.across - sec.horizons[k, c.along]) <= 1
    assert right.mean() > 0.9
    d = np.ascontiguousarray(sec.data / sec.data.std())
    plain = path_confidence(d, np.ones(d.shape, np.uint8), c.along, c.across, c.flags)
    assert np.nanmedian(c.confidence[right]) > np.nanmedian(plain[right]) + 0.1


def test_smoothed_confidence_still_sees_a_slip():
    """Pairs spanning more than the smoothing: a path that slips one cycle scores low
    around the slip on the dip-smoothed section, high elsewhere."""
    from types import SimpleNamespace

    from horizon.structure import smooth_along_dip
    from horizon.trace import _smoothed_confidence

    rng = np.random.default_rng(3)
    j = np.arange(160)[None, :]
    period = 12.0
    # a "well-log" series of events, shifted with the dip, so one cycle up is not the
    # same waveform
    refl = np.convolve(rng.standard_normal(200), np.hanning(9), "same")
    clean = np.array([np.interp(j[0] - 0.3 * tt, np.arange(200) - 20, refl) for tt in range(80)])
    noisy = clean + 0.3 * rng.standard_normal(clean.shape)
    sm = smooth_along_dip(noisy, np.ones(noisy.shape, bool), 6)
    along = np.arange(80)
    across = 80.0 + 0.3 * along
    across[40:] += period
    curve = SimpleNamespace(along=along, across=across, flags=np.zeros(80, np.uint8))
    conf = _smoothed_confidence(sm, np.ones(sm.shape, np.uint8), curve, 6)
    assert np.nanmin(conf[36:44]) < 0.5
    assert np.nanmedian(conf[8:28]) > 0.8 and np.nanmedian(conf[52:72]) > 0.8
