"""The layered (realistic) mode of horizon.synthetic: truth, faults, wavelets, errors."""
from __future__ import annotations

import numpy as np
import pytest

from horizon.errors import ParameterError
from horizon.synthetic import (
    Fault,
    make_wavelet,
    ricker,
    seismic_section,
    seismic_volume,
)


def _upsampled_extremum(trace, h, sign, half):
    """Position of the extremum of ``sign * trace`` nearest ``h`` on the band-limited
    (FFT-interpolated, 16x) trace, searched within +-``half`` samples."""
    from scipy.signal import resample

    n = trace.size
    up = resample(trace, 16 * n)
    grid = np.arange(16 * n) / 16.0
    m = (grid >= h - half) & (grid <= h + half)
    seg = sign * up[m]
    inner = np.flatnonzero((seg[1:-1] >= seg[:-2]) & (seg[1:-1] > seg[2:])) + 1
    if not inner.size:
        return np.nan
    pos = grid[m][inner]
    return float(pos[np.argmin(np.abs(pos - h))])


def test_section_shapes_and_fields():
    s = seismic_section(90, 160, reflectivity="layered", n_reflectors=3, noise=0.2,
                        seed=1, faults=[Fault(8, dip=0.3, width=3, position=45)])
    assert s.data.shape == s.clean.shape == (90, 160)
    assert s.horizons.shape == s.undeformed.shape == (3, 90)
    assert s.fault_share.shape == s.fault_throws.shape == (1, 3, 90)
    assert set(np.unique(s.polarity)) <= {-1, 1}
    assert s.reflectivity == "layered" and s.noise_reference == "p99"
    assert s.faults[0].position == 45
    # truth sorted shallow to deep and inside the trace
    fin = np.isfinite(s.horizons)
    assert np.all((s.horizons[fin] >= 3) & (s.horizons[fin] <= 156))
    med = np.nanmedian(s.horizons, axis=1)
    assert np.all(np.diff(med) > 0)
    # noise: sigma relative to the 99th percentile of |clean|
    p99 = np.percentile(np.abs(s.clean), 99)
    assert s.noise_sigma == pytest.approx(0.2 * p99)
    assert np.std(s.data - s.clean) == pytest.approx(s.noise_sigma, rel=0.05)


def test_truth_is_an_extremum_of_the_clean_trace_with_its_polarity():
    for seed in (0, 3):
        s = seismic_section(60, 200, reflectivity="layered", n_reflectors=4, seed=seed)
        P = s.period_samples
        checked = 0
        for k in range(s.horizons.shape[0]):
            for x in range(0, 60, 7):
                h = s.horizons[k, x]
                if not np.isfinite(h):
                    continue
                pos = _upsampled_extremum(s.clean[x], h, s.polarity[k], 0.3 * P)
                assert abs(pos - h) < 0.08, (seed, k, x, pos, h)
                # the stated polarity: a peak is positive, a trough negative
                assert s.polarity[k] * np.interp(h, np.arange(200), s.clean[x]) > 0
                checked += 1
        assert checked >= 30


def test_truth_follows_a_vertical_fault_displacement_exactly():
    s = seismic_section(80, 200, reflectivity="layered", n_reflectors=3, seed=2,
                        faults=[Fault(9.5, kind="normal", dip=0.0, width=1, position=40.5)])
    x = np.arange(80)
    hw = x >= 40.5
    np.testing.assert_allclose(s.horizons[:, hw], s.undeformed[:, hw] + 9.5, atol=1e-6)
    np.testing.assert_allclose(s.horizons[:, ~hw], s.undeformed[:, ~hw], atol=1e-9)
    assert np.array_equal(s.fault_share[0], hw[None].repeat(3, 0).astype(float))
    # the displaced events are still extrema of the (deformed) clean trace
    for k in range(3):
        pos = _upsampled_extremum(s.clean[70], s.horizons[k, 70], s.polarity[k], 2.0)
        assert abs(pos - s.horizons[k, 70]) < 0.08


def test_truth_follows_a_dipping_fault_and_is_nan_where_ambiguous():
    n, ns, dip, x0, t = 100, 220, 0.4, 50.0, 14.0
    zc = (ns - 1) / 2
    for kind in ("normal", "reverse"):
        s = seismic_section(n, ns, reflectivity="layered", n_reflectors=4, seed=5,
                            shape="flat", faults=[Fault(t, kind=kind, dip=dip, position=x0)])
        d = t if kind == "normal" else -t
        z = s.horizons
        fin = np.isfinite(z)
        # hanging wall (above the plane, on the side it dips toward): x >= x0 + dip (z - zc)
        xx = np.broadcast_to(np.arange(n), z.shape)
        on_hw = xx - (x0 + dip * (np.nan_to_num(z) - zc)) >= 0
        expect = s.undeformed + np.where(on_hw, d, 0.0)
        np.testing.assert_allclose(z[fin], expect[fin], atol=1e-6)
        # where the truth is NaN: a normal fault has cut the event out (no output depth
        # maps to it), a reverse fault repeats it (two do)
        u = s.undeformed
        foot_ok = (xx - (x0 + dip * (u - zc))) < 0            # z' = u on the footwall
        hang_ok = (xx - (x0 + dip * (u + d - zc))) >= 0       # z' = u + d on the hanging wall
        n_sol = foot_ok.astype(int) + hang_ok.astype(int)
        inside = np.isfinite(u) & (u + min(d, 0) > 4) & (u + max(d, 0) < ns - 5)
        assert not np.any(fin & inside & (n_sol != 1))
        assert (~fin & inside & (n_sol != 1)).sum() >= 4  # the heave / the repeat
        # a unique solution is kept, unless it sits within a grid cell of the plane
        lost = ~fin & inside & (n_sol == 1)
        near = np.abs(xx - (x0 + dip * (u - zc))) < 0.5 + dip * (abs(d) + 1)
        assert not np.any(lost & ~near) and lost.sum() <= 4
        assert np.all(n_sol[~fin & inside & ~lost] == (0 if kind == "normal" else 2))


def test_zone_ramps_the_throw_and_volume_tip_dies_out():
    s = seismic_section(80, 200, reflectivity="layered", n_reflectors=2, seed=4,
                        shape="flat", faults=[Fault(10, dip=0.0, width=9, position=40)])
    sh = s.fault_share[0, 0]
    assert sh[:35].max() == 0 and sh[46:].min() == 1
    assert np.all(np.diff(sh) >= 0) and 0 < sh[40] < 1
    np.testing.assert_allclose(s.horizons[0] - s.undeformed[0], 10 * sh, atol=1e-6)
    v = seismic_volume(30, 30, 140, reflectivity="layered", n_reflectors=2, seed=1,
                       shape="flat", faults=[Fault(12, dip=0.2, position=(15, 5),
                                                   azimuth=0, length=20)])
    assert v.data.shape == (30, 30, 140) and v.data.dtype == np.float32
    assert v.horizons.shape == (2, 30, 30) and v.fault_share.shape == (1, 2, 30, 30)
    thr = v.fault_throws[0, 0]
    # strike along the xline axis; the throw is full at the centre, 0 beyond the tip
    assert np.nanmax(np.abs(thr[:, 5])) == pytest.approx(12, rel=1e-6)
    assert np.nanmax(np.abs(thr[:, 26:])) == 0
    moved = np.abs(v.horizons[0] - v.undeformed[0])
    assert np.nanmax(moved[:, 26:]) < 1e-9 and np.nanmax(moved[25:, :5]) > 11


def test_deterministic_and_seed_dependent():
    kw = {"reflectivity": "layered", "n_reflectors": 3, "noise": 0.3,
          "faults": [Fault(7, kind="reverse", dip=-0.5, width=2)]}
    a = seismic_section(70, 150, seed=11, **kw)
    b = seismic_section(70, 150, seed=11, **kw)
    c = seismic_section(70, 150, seed=12, **kw)
    assert np.array_equal(a.data, b.data)
    assert np.array_equal(a.horizons, b.horizons, equal_nan=True)
    assert a.wavelet.kind == b.wavelet.kind and a.wavelet.phase_deg == b.wavelet.phase_deg
    assert not np.allclose(a.clean, c.clean)


def test_wavelets():
    t = np.linspace(-12, 12, 241)
    w = make_wavelet("ricker", frequency=25, phase_deg=0.0, dt_ms=4.0)
    np.testing.assert_allclose(w(t), ricker(t, 25, 4), atol=1e-4)
    assert w.t_main == 0 and w.sign_main == 1
    w90 = make_wavelet("ricker", frequency=25, phase_deg=90.0)
    np.testing.assert_allclose(w90(t), -w90(-t), atol=1e-4)  # odd: a 90-degree rotation
    np.testing.assert_allclose(w(t, 1), np.gradient(w(t), t), atol=2e-3 * np.abs(w(t, 1)).max())
    bp = make_wavelet("ormsby", band=(5, 10, 40, 55), phase_deg=-30.0, dt_ms=4.0)
    tab = bp.table[::64]
    spec = np.abs(np.fft.rfft(tab, 4096))
    f = np.fft.rfftfreq(4096, d=0.004)
    assert spec[f > 62].max() < 0.02 * spec.max()
    assert spec[(f > 12) & (f < 38)].min() > 0.5 * spec.max()
    rng = np.random.default_rng(0)
    kinds = {make_wavelet("random", rng=rng).kind for _ in range(30)}
    assert kinds == {"ricker", "ormsby", "butterworth"}


def test_bad_arguments_raise_parameter_errors():
    with pytest.raises(ParameterError, match="reflectivity"):
        seismic_section(50, 120, reflectivity="dense")
    with pytest.raises(ParameterError, match="layered"):
        seismic_section(50, 120, faults=[Fault(5)])
    with pytest.raises(ParameterError, match="layered"):
        seismic_volume(10, 10, 120, faults=[Fault(5)])
    with pytest.raises(ParameterError, match="throw"):
        seismic_section(50, 120, reflectivity="layered", faults=[Fault(-5)])
    with pytest.raises(ParameterError, match="kind"):
        seismic_section(50, 120, reflectivity="layered", faults=[Fault(5, kind="thrust")])
    with pytest.raises(ParameterError, match="width"):
        seismic_section(50, 120, reflectivity="layered", faults=[Fault(5, width=0.5)])
    with pytest.raises(ParameterError, match="dip"):
        seismic_volume(10, 10, 120, reflectivity="layered", faults=[Fault(5, dip=-0.2)])
    with pytest.raises(ParameterError, match="position"):
        seismic_volume(10, 10, 120, reflectivity="layered", faults=[Fault(5, position=3)])
    with pytest.raises(ParameterError, match="Fault"):
        seismic_section(50, 120, reflectivity="layered", faults=[(5, 0.3)])
    with pytest.raises(ParameterError, match="wavelet"):
        seismic_section(50, 120, reflectivity="layered", wavelet="gabor")
    with pytest.raises(ParameterError, match="phase"):
        seismic_section(50, 120, reflectivity="layered", phase_deg=120)
    with pytest.raises(ParameterError, match="coherent"):
        seismic_section(50, 120, reflectivity="layered", coherent=1.5)
    with pytest.raises(ParameterError, match="noise"):
        seismic_section(50, 120, reflectivity="layered", noise=-0.1)
    with pytest.raises(ParameterError, match="horizons"):
        seismic_section(50, 80, reflectivity="layered", n_reflectors=12)
    with pytest.raises(ParameterError, match="Ricker"):
        make_wavelet("ricker", frequency=200, dt_ms=4.0)
    with pytest.raises(ParameterError, match="Ormsby"):
        make_wavelet("ormsby", band=(10, 5, 40, 50))


def test_growth_fault_damage_and_lateral_frequency_change():
    n, ns, t, g = 80, 200, 10.0, 0.8
    zc = (ns - 1) / 2
    s = seismic_section(n, ns, reflectivity="layered", n_reflectors=3, seed=6, shape="flat",
                        faults=[Fault(t, dip=0.0, position=40.5, growth=g)])
    u = s.undeformed[:, 41:]
    # on the hanging wall z' = u + t (1 + g (z' - zc) / 100), solved for z'
    expect = (u + t - t * g * zc / 100) / (1 - t * g / 100)
    np.testing.assert_allclose(s.horizons[:, 41:], expect, atol=1e-6)
    thr = s.horizons[:, 60] - s.undeformed[:, 60]
    assert np.all(np.diff(thr) > 0)  # a growth fault: more throw deeper
    plain = seismic_section(n, ns, reflectivity="layered", n_reflectors=3, seed=6,
                            faults=[Fault(6, dip=0.0, width=5, position=40)])
    dim = seismic_section(n, ns, reflectivity="layered", n_reflectors=3, seed=6,
                          faults=[Fault(6, dip=0.0, width=5, position=40, damage=0.6)])
    np.testing.assert_allclose(dim.clean[40], 0.4 * plain.clean[40], atol=1e-12)
    np.testing.assert_allclose(dim.clean[5], plain.clean[5], atol=1e-6 * np.abs(plain.clean).max())
    np.testing.assert_array_equal(dim.horizons, plain.horizons)
    fc = seismic_section(60, 200, reflectivity="layered", n_reflectors=3, seed=2,
                         frequency_change=0.3)
    P = fc.period_samples
    for k in range(3):
        for x in (3, 30, 57):
            h = fc.horizons[k, x]
            pos = _upsampled_extremum(fc.clean[x], h, fc.polarity[k], 0.3 * P)
            assert abs(pos - h) < 0.08
    # the wavelet really changes along the line: lobe widths differ between traces
    from scipy.signal import resample

    def width(x):
        k = round(fc.horizons[0, x])
        seg = resample(fc.clean[x] * fc.polarity[0], 16 * 200)[16 * (k - 6):16 * (k + 6)]
        return np.sum(seg > 0.5 * seg.max())
    assert max(width(x) for x in range(0, 60, 6)) > 1.15 * min(width(x) for x in range(0, 60, 6))
    with pytest.raises(ParameterError, match="frequency_change"):
        seismic_section(50, 120, reflectivity="layered", frequency_change=0.9)
    with pytest.raises(ParameterError, match="damage"):
        seismic_section(50, 120, reflectivity="layered", faults=[Fault(5, damage=2)])


def test_render_matches_a_direct_sum_over_every_interface():
    """The support-limited renderer (searchsorted over the rows) against the plain sum."""
    from horizon.synthetic import layered as L

    rng = np.random.default_rng(3)
    w = make_wavelet("butterworth", band=(8, 50), phase_deg=25.0)
    depth = np.sort(rng.uniform(-20, 140, (40, 5, 3)), axis=0)
    depth[10:13] = depth[10]  # a pinched-out pair of layers: equal depths
    coef = rng.normal(0, 0.05, depth.shape)
    pos = rng.uniform(-10, 130, (5, 3, 60))
    stretch = rng.uniform(0.8, 1.25, (5, 3))
    for st in (None, stretch):
        s = np.ones((5, 3)) if st is None else st
        ref = np.zeros(pos.shape)
        for li in range(depth.shape[0]):
            ref += coef[li][..., None] * w((pos - depth[li][..., None]) / s[..., None])
        np.testing.assert_allclose(L._render(depth, coef, pos, w, st), ref, atol=1e-12)
