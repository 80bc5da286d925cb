"""Tests for horizon.synthetic: shapes, determinism, exactness of the ground truth."""

import subprocess
import sys

import numpy as np
import pytest

from horizon import synthetic as syn
from horizon.errors import ParameterError

SHAPES = ["flat", "dipping", "folded", "sinusoidal"]


def _parabolic_extremum(trace, z, polarity):
    """Sub-sample position of the extremum of given polarity nearest to ``z``."""
    tr = polarity * np.asarray(trace)
    i = round(z)
    i = i - 1 + int(np.argmax(tr[i - 1 : i + 2]))
    a, b, c = tr[i - 1], tr[i], tr[i + 1]
    return i + 0.5 * (a - c) / (a - 2 * b + c)


# --------------------------------------------------------------------------- section


@pytest.mark.parametrize("shape", SHAPES)
def test_section_shapes_truth_and_margins(shape):
    s = syn.seismic_section(shape=shape, seed=3)
    assert s.data.shape == (201, 301) and s.data.dtype == np.float64
    assert s.horizons.shape == (6, 201) and s.polarity.shape == (6,)
    assert set(np.unique(s.polarity)) <= {-1, 1}
    assert np.all(np.abs(s.coefficients) >= 0.5) and np.all(np.abs(s.coefficients) <= 1.0)
    assert s.period_samples == pytest.approx(10.0)
    # margins and separation
    assert s.horizons.min() >= 20 and s.horizons.max() <= 301 - 1 - 20
    assert np.diff(s.horizons, axis=0).min() >= 2.5 * s.period_samples - 1e-9
    # truth on extrema of the clean data, to sub-sample accuracy
    for r in range(s.horizons.shape[0]):
        for x in range(0, s.n_traces, 7):
            z = s.horizons[r, x]
            p = _parabolic_extremum(s.clean[x], z, s.polarity[r])
            assert abs(p - z) < 0.05
            # and the extremum has the right sign
            assert s.polarity[r] * s.clean[x, round(z)] > 0.3
    assert s.peak_amplitude == pytest.approx(np.abs(s.clean).max())
    assert s.fault_trace is None
    np.testing.assert_array_equal(s.data, s.clean)


def test_section_exact_wavelet_values():
    s = syn.seismic_section(n_reflectors=1, shape="dipping", seed=1)
    k = np.arange(s.n_samples)
    expected = s.coefficients[0] * syn.ricker(k[None, :] - s.horizons[0][:, None])
    np.testing.assert_allclose(s.clean, expected, atol=1e-12)


def test_section_determinism():
    a = syn.seismic_section(noise=0.2, seed=5)
    b = syn.seismic_section(noise=0.2, seed=5)
    c = syn.seismic_section(noise=0.2, seed=6)
    np.testing.assert_array_equal(a.data, b.data)
    np.testing.assert_array_equal(a.horizons, b.horizons)
    assert not np.array_equal(a.data, c.data)
    g1 = syn.seismic_section(seed=np.random.default_rng(9))
    g2 = syn.seismic_section(seed=np.random.default_rng(9))
    np.testing.assert_array_equal(g1.data, g2.data)


def test_section_fault_jump():
    s = syn.seismic_section(shape="folded", fault_throw=7.0, seed=2)
    assert s.fault_trace == int(0.7 * 201) and s.fault_throw == 7.0
    f = s.fault_trace
    # same seed without the fault: same structure, the reflectors may sit at other depths
    # (the throw takes room), so the difference is constant per reflector plus the jump
    unfaulted = syn.seismic_section(shape="folded", fault_throw=0.0, seed=2)
    d = s.horizons - unfaulted.horizons
    np.testing.assert_allclose(d[:, :f], d[:, :1] + np.zeros((1, f)), atol=1e-9)
    np.testing.assert_allclose(d[:, f:] - d[:, :1], 7.0, atol=1e-9)
    # the clean data follow the truth across the fault
    for r in range(s.horizons.shape[0]):
        for x in (f - 1, f):
            p = _parabolic_extremum(s.clean[x], s.horizons[r, x], s.polarity[r])
            assert abs(p - s.horizons[r, x]) < 0.05
    s2 = syn.seismic_section(fault_throw=-4.0, fault_trace=50, seed=2)
    assert s2.fault_trace == 50
    assert s2.horizons.min() >= 20


def test_section_noise_sigma():
    s = syn.seismic_section(noise=0.3, seed=4)
    assert s.noise_sigma == pytest.approx(0.3 * s.peak_amplitude)
    measured = np.std(s.data - s.clean)
    assert measured == pytest.approx(s.noise_sigma, rel=0.03)


def test_section_dataarray():
    da = syn.seismic_section(n_traces=50, seed=0).to_dataarray()
    assert da.dims == ("xline", "twt")
    assert da.xline.values[0] == 1000 and da.xline.values[-1] == 1049
    assert da.twt.values[1] == pytest.approx(4.0)


def test_section_errors():
    with pytest.raises(ParameterError):
        syn.seismic_section(shape="wavy")
    with pytest.raises(ParameterError):
        syn.seismic_section(n_samples=100, n_reflectors=10)
    with pytest.raises(ValueError):
        syn.seismic_section(noise=-1)


# --------------------------------------------------------------------------- volume


@pytest.mark.parametrize("shape", SHAPES)
def test_volume_shapes_and_truth(shape):
    v = syn.seismic_volume(n_ilines=30, n_xlines=40, n_samples=200, shape=shape, seed=1)
    assert v.data.shape == (30, 40, 200) and v.data.dtype == np.float32
    assert v.horizons.shape == (5, 30, 40)
    assert v.horizons.min() >= 20 and v.horizons.max() <= 200 - 1 - 20
    assert np.diff(v.horizons, axis=0).min() >= 2.5 * v.period_samples - 1e-9
    rng = np.random.default_rng(0)
    for r in range(5):
        for _ in range(10):
            i, j = rng.integers(30), rng.integers(40)
            z = v.horizons[r, i, j]
            p = _parabolic_extremum(v.data[i, j].astype(np.float64), z, v.polarity[r])
            assert abs(p - z) < 0.05


def test_volume_matches_section_construction():
    v = syn.seismic_volume(n_ilines=4, n_xlines=5, dtype=np.float64, seed=3)
    k = np.arange(v.data.shape[2])
    exp = sum(
        a * syn.ricker(k[None, None, :] - z[:, :, None])
        for a, z in zip(v.coefficients, v.horizons)
    )
    np.testing.assert_allclose(v.data, exp, atol=1e-12)


def test_volume_fault_determinism_noise():
    v = syn.seismic_volume(fault_throw=6.0, noise=0.2, seed=7)
    w = syn.seismic_volume(fault_throw=6.0, noise=0.2, seed=7)
    np.testing.assert_array_equal(v.data, w.data)
    assert v.fault_iline == 42
    clean = syn.seismic_volume(fault_throw=0.0, seed=7)
    d = (v.horizons - clean.horizons).reshape(5, 60 * 60)
    d = d.reshape(5, 60, 60) - d[:, :1, None]
    np.testing.assert_allclose(d[:, :42], 0.0, atol=1e-9)
    np.testing.assert_allclose(d[:, 42:], 6.0, atol=1e-9)
    nclean = syn.seismic_volume(fault_throw=6.0, noise=0.0, seed=7)
    measured = np.std(v.data.astype(np.float64) - nclean.data)
    assert measured == pytest.approx(0.2 * nclean.peak_amplitude, rel=0.03)


def test_volume_dataarray():
    v = syn.seismic_volume(n_ilines=6, n_xlines=8, seed=0)
    da = v.to_dataarray()
    assert da.dims == ("iline", "xline", "twt")
    assert da.iline.values[0] == 100 and da.xline.values[0] == 300
    assert da.cdp_x.dims == ("iline", "xline")
    # 25 m bins in both directions, origin as documented
    assert da.cdp_x.values[0, 0] == pytest.approx(605000.0)
    assert da.cdp_y.values[0, 0] == pytest.approx(6073000.0)
    step_i = np.hypot(np.diff(da.cdp_x.values, axis=0), np.diff(da.cdp_y.values, axis=0))
    step_j = np.hypot(np.diff(da.cdp_x.values, axis=1), np.diff(da.cdp_y.values, axis=1))
    np.testing.assert_allclose(step_i, 25.0)
    np.testing.assert_allclose(step_j, 25.0)


# --------------------------------------------------------------------------- lane


@pytest.mark.parametrize("lighting", ["bright", "dim"])
def test_lane_image(lighting):
    ln = syn.lane_image(lighting=lighting, rng=2)
    assert ln.image.shape == (240, 320) and ln.image.dtype == np.float64
    assert ln.image.min() >= 0.0 and ln.image.max() <= 1.0
    assert ln.axis == 0
    assert ln.along.shape == ln.across.shape == ln.painted.shape
    assert np.all(np.diff(ln.along) == 1) and ln.along[-1] == 239
    assert np.all((ln.across > 5) & (ln.across < 315))
    assert np.all(np.abs(np.diff(ln.across)) < 2.0)  # smooth
    assert 0.3 < ln.painted.mean() <= 1.0
    # truth lies on the bright paint: the background-subtracted centroid of the bright
    # pixels around the truth (clean image) is at the truth
    rows = ln.along[ln.painted]
    xs = ln.across[ln.painted]
    err = []
    for r, x in zip(rows, xs):
        cols = np.arange(round(x) - 10, round(x) + 11)
        win = ln.clean[r, cols]
        bg = np.median(win)
        assert ln.clean[r, round(x)] > bg
        m = win > bg + 0.5 * (win.max() - bg)
        err.append(np.sum(cols[m] * (win[m] - bg)) / np.sum(win[m] - bg) - x)
    err = np.abs(err)
    if lighting == "bright":
        assert err.max() < 0.5
    else:
        assert np.mean(err < 1.0) > 0.97
    # suggested seed is on the painted line near the bottom
    sr, sc = ln.seed
    k = int(sr) - ln.horizon_row
    assert ln.painted[k] and sr > 200 and sc == pytest.approx(ln.across[k])
    assert ln.noise_sigma == (0.05 if lighting == "bright" else 0.15)


def test_lane_dim_is_darker_and_noisier():
    b = syn.lane_image(lighting="bright", rng=1)
    d = syn.lane_image(lighting="dim", rng=1)
    assert d.image.mean() < 0.6 * b.image.mean()
    np.testing.assert_array_equal(b.across, d.across)  # same geometry for the same seed
    diff_b = np.std(b.image - b.clean)
    assert diff_b == pytest.approx(0.05, rel=0.1)


def test_lane_determinism_and_solid():
    a = syn.lane_image(rng=4)
    b = syn.lane_image(rng=4)
    np.testing.assert_array_equal(a.image, b.image)
    s = syn.lane_image(rng=4, dashed=False)
    assert s.painted.all()
    with pytest.raises(ParameterError):
        syn.lane_image(lighting="night")


# --------------------------------------------------------------------------- particle


def test_particle_stack():
    p = syn.particle_stack(rng=3)
    assert p.stack.shape == (50, 32, 32) and p.truth.shape == (50, 2)
    assert p.seed == (0.0, p.truth[0, 0], p.truth[0, 1])
    # margins respected
    m = 4 * 1.5 + 6
    assert p.truth.min() >= m - 1e-9 and p.truth.max() <= 31 - m + 1e-9
    # normalised to 1
    np.testing.assert_allclose(p.clean.max(axis=(1, 2)), 1.0)
    # truth is the PSF centre: centroid of each clean frame
    yy, xx = np.mgrid[0:32, 0:32]
    w = p.clean.sum(axis=(1, 2))
    cy = (p.clean * yy).sum(axis=(1, 2)) / w
    cx = (p.clean * xx).sum(axis=(1, 2)) / w
    np.testing.assert_allclose(cy, p.truth[:, 0], atol=0.05)
    np.testing.assert_allclose(cx, p.truth[:, 1], atol=0.05)
    np.testing.assert_array_equal(p.tyx[:, 0], np.arange(50))


def test_particle_walk_statistics_and_noise():
    p = syn.particle_stack(n_frames=400, size=200, diffusion=0.5, rng=1)
    steps = np.diff(p.truth, axis=0)
    assert np.std(steps) == pytest.approx(np.sqrt(2 * 0.5), rel=0.08)
    q = syn.particle_stack(noise=0.3, background=0.1, rng=2)
    assert np.std(q.stack - q.clean) == pytest.approx(0.3, rel=0.03)
    assert q.clean.min() == pytest.approx(0.1)
    r = syn.particle_stack(noise=0.3, background=0.1, rng=2)
    np.testing.assert_array_equal(q.stack, r.stack)
    with pytest.raises(ParameterError):
        syn.particle_stack(size=16)


def test_reflection_keeps_inside():
    p = syn.particle_stack(n_frames=300, diffusion=5.0, rng=0)
    m = p.margin
    assert p.truth.min() >= m - 1e-9 and p.truth.max() <= 31 - m + 1e-9


# --------------------------------------------------------------------------- misc


def test_import_is_light():
    code = (
        "import sys, horizon.synthetic, horizon.metrics; "
        "bad = [m for m in ('scipy', 'xarray', 'numba') if m in sys.modules]; "
        "print(','.join(bad))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == ""


def test_generators_are_fast():
    import time

    syn.lane_image(rng=0)  # warm the lazy scipy import
    for f in (syn.seismic_section, syn.seismic_volume, syn.lane_image, syn.particle_stack):
        t0 = time.perf_counter()
        f(**({"rng": 0} if f in (syn.lane_image, syn.particle_stack) else {"seed": 0}))
        assert time.perf_counter() - t0 < 0.5, f.__name__
