"""The issue-11 benchmark data sources: deterministic, truths that follow the displacement.

Nothing here reads real data: the real-texture builder is exercised on a small synthetic
section made in the test.
"""

from __future__ import annotations

import numpy as np
import pytest

from benchmarks.datasets import gen2, realtexture
from benchmarks.datasets.common import (
    Fault,
    Fold,
    band_limited_noise,
    deform,
    lanczos_resample,
    map_horizons,
    snap_to_extremum,
)


def _ricker(t, f=0.09):
    a = (np.pi * f * t) ** 2
    return (1 - 2 * a) * np.exp(-a)


def _source(n_tr=80, n_s=160, dip=0.05):
    """A section of three Ricker events (peak, trough, peak) with known positions."""
    x = np.arange(n_tr)[:, None]
    t = np.arange(n_s)[None, :]
    pos = np.array([50.0, 75.0, 105.0])[:, None] + dip * np.arange(n_tr)[None, :]
    amp = np.array([1.0, -0.8, 0.9])
    sec = sum(a * _ricker(t - p[x[:, 0]][:, None]) for a, p in zip(amp, pos, strict=True))
    return sec, pos, np.array([1, -1, 1])


def _is_extremum(clean, h, pol, tol=0.15):
    """Parabolic sub-sample extremum of ``clean`` within ``tol`` of every finite ``h``."""
    got = snap_to_extremum(clean, h, pol, radius=1.5, fine=True)
    ok = np.isfinite(h)
    return np.all(np.isfinite(got[ok])) and np.nanmax(np.abs(got[ok] - h[ok])) < tol


# --------------------------------------------------------------------------- common


def test_lanczos_exact_at_integers_and_accurate_between():
    rng = np.random.default_rng(0)
    x = rng.standard_normal((3, 64))
    np.testing.assert_allclose(lanczos_resample(x, np.tile(np.arange(64.0), (3, 1))), x,
                               atol=1e-12)
    t = np.arange(200.0)
    s = np.sin(2 * np.pi * t / 9.3)[None]
    pos = (np.arange(40.0, 160.0) + 0.37)[None]
    np.testing.assert_allclose(lanczos_resample(s, pos), np.sin(2 * np.pi * pos / 9.3),
                               atol=1e-3)


def test_pure_shift_truth_is_shifted_positions():
    sec, pos, pol = _source()
    fld = Fold(a0=3.7, gj=0.02)
    out = deform(sec, [fld], 140, offset=10)
    truth, _ = map_horizons(pos, [fld], 140, offset=10)
    expect = pos - 10 + 3.7 + 0.02 * np.arange(sec.shape[0])
    np.testing.assert_allclose(truth, expect, atol=1e-9)
    for k in range(3):
        assert _is_extremum(out, truth[k], pol[k])


def test_vertical_fault_shifts_hanging_wall_exactly():
    sec, pos, _pol = _source(dip=0.0)
    f = Fault("normal", u0=40.0, throw=7.0, width=1.0)
    out = deform(sec, [f], 160)
    # hanging wall (x > 40.5) moved down by exactly 7 samples: integer shift, exact
    np.testing.assert_allclose(out[45, 20:], sec[45, 13:-7], atol=1e-9)
    np.testing.assert_allclose(out[30], sec[30], atol=1e-12)
    truth, _ = map_horizons(pos, [f], 160)
    np.testing.assert_allclose(truth[:, :40], pos[:, :40], atol=1e-9)
    np.testing.assert_allclose(truth[:, 41:], pos[:, 41:] + 7.0, atol=1e-9)


def test_reverse_dipping_fault_truth_and_jumps():
    sec, pos, pol = _source()
    f = Fault("reverse", u0=40.0, throw=9.0, t0=80.0, slope=0.3, width=3.0)
    case = realtexture.build_section(sec, pos, pol, fields=[f], noise=0.0, rng=1)
    h = case.horizons
    x = np.arange(sec.shape[0])
    for k in range(3):
        # away from the plane the truth is the source position, or lifted by the throw
        # on the hanging wall
        u = f.plane(pos[k])
        far_fw = x < u - 6
        far_hw = x > u + 6 + 9 * 0.3
        np.testing.assert_allclose(h[k][far_fw], pos[k][far_fw], atol=1e-6)
        np.testing.assert_allclose(h[k][far_hw], pos[k][far_hw] - 9.0, atol=1e-6)
        assert _is_extremum(case.clean.astype(float), np.where(far_fw | far_hw, h[k], np.nan),
                            pol[k])
    jumps = [j for j in case.jumps if j.horizon == 0]
    assert len(jumps) == 1 and len(jumps[0]) == 1
    j = jumps[0]
    assert j.hanging[0, 0] > j.footwall[0, 0]  # the plane dips to +x: hanging wall at +x
    np.testing.assert_allclose(j.throw, [-9.0], atol=1e-6)
    assert h[0][j.footwall[0, 0]] - h[0][j.hanging[0, 0]] == pytest.approx(
        9.0 + pos[0][j.footwall[0, 0]] - pos[0][j.hanging[0, 0]], abs=1e-6)
    assert case.fault_zone[0][j.footwall[0, 0]] and case.fault_zone[0][j.hanging[0, 0]]


def test_noise_level_relative_to_p99():
    sec, pos, pol = _source()
    case = realtexture.build_section(sec, pos, pol, noise=0.5, rng=3)
    resid = case.data.astype(float) - case.clean
    p99 = np.percentile(np.abs(case.clean), 99)
    assert case.peak_amplitude == pytest.approx(p99, rel=1e-5)
    assert resid.std() == pytest.approx(0.5 * p99, rel=1e-3)
    # band-limited: the noise spectrum follows the data's, little energy above 2 x peak
    n = band_limited_noise(case.clean, 1.0, np.random.default_rng(0))
    spec = np.abs(np.fft.rfft(n, axis=-1)).mean(0)
    f = np.fft.rfftfreq(case.clean.shape[-1])
    assert spec[f > 0.3].mean() < 0.1 * spec.max()


# --------------------------------------------------------------------------- realtexture


def test_realtexture_section_deterministic_and_shaped():
    sec, pos, pol = _source()
    rng = np.random.default_rng(5)
    fields = realtexture.random_faults_2d(rng, 60, 60.0, 2, width=(1, 4), margin=10,
                                          min_gap=15)
    a = realtexture.build_section(sec, pos, pol, x0=10, n_traces=60, t_start=20,
                                  n_samples=120, fields=fields, noise=0.2, rng=7)
    b = realtexture.build_section(sec, pos, pol, x0=10, n_traces=60, t_start=20,
                                  n_samples=120, fields=fields, noise=0.2, rng=7)
    np.testing.assert_array_equal(a.data, b.data)
    np.testing.assert_array_equal(a.horizons, b.horizons)
    assert a.data.shape == (60, 120) and a.data.dtype == np.float32
    assert a.horizons.shape == (3, 60) and a.horizons.dtype == np.float64
    assert a.xline0 == 10 and a.twt0_ms == 80.0
    da = a.to_dataarray()
    assert da.dims == ("xline", "twt") and float(da.twt[1] - da.twt[0]) == 4.0


def test_realtexture_volume_extrudes_real_traces():
    sec, pos, pol = _source()
    shift = np.array([0, 1, 1, 2, 3, 3, 2, 2])
    case = realtexture.build_volume(sec, pos, pol, n_ilines=8, n_xlines=30, n_samples=150,
                                    x0=5, lateral_shift=shift, noise=0.0, rng=0)
    assert case.data.shape == (8, 30, 150) and case.horizons.shape == (3, 8, 30)
    for i in range(8):
        np.testing.assert_allclose(case.clean[i], sec[5 + shift[i]:35 + shift[i], :150],
                                   atol=1e-5)
        np.testing.assert_allclose(case.horizons[:, i], pos[:, 5 + shift[i]:35 + shift[i]])


def test_realtexture_volume_fault_with_tip():
    sec, pos, pol = _source(n_tr=120)
    f = Fault("normal", u0=0.0, throw=12.0, width=2.0, theta_deg=10.0, ci=20.0, cj=30.0,
              tip=(10.0, 15.0))
    case = realtexture.build_volume(sec, pos, pol, n_ilines=40, n_xlines=60, n_samples=150,
                                    fields=[f], noise=0.0, rng=0)
    h0 = pos[0][None, :60]
    thr = case.horizons[0] - h0
    u, v = f.coords(np.arange(40)[:, None], np.arange(60)[None, :])
    full = (u > 2) & (v < -5)
    np.testing.assert_allclose(thr[full], 12.0, atol=1e-6)
    assert np.all(np.abs(thr[v >= 10.0]) < 1e-9)  # beyond the tip: no throw
    assert np.all(np.abs(thr[u < -2]) < 1e-9)  # footwall
    j = [j for j in case.jumps if j.horizon == 0]
    assert j and max(float(np.max(np.abs(x.throw))) for x in j) == pytest.approx(12.0, abs=0.1)


def test_reference_horizons_refines_to_subsample_peaks():
    sec, pos, _pol = _source()
    base = np.round(pos[0]) + np.random.default_rng(0).integers(-1, 2, pos.shape[1])
    hs, p = realtexture.reference_horizons(sec, base, offsets=[(25.0, -1)])
    assert p.tolist() == [1, -1]
    np.testing.assert_allclose(hs[0], pos[0], atol=0.05)
    np.testing.assert_allclose(hs[1], pos[1], atol=0.1)


def test_realtexture_missing_data_message(tmp_path):
    with pytest.raises(FileNotFoundError, match="f3_inline362.sgy"):
        next(realtexture.sections("noise0.2", 1, path=tmp_path))


# --------------------------------------------------------------------------- gen2


def test_gen2_deterministic_and_shapes():
    a = gen2.make_case(11, (50,), 120, noise=0.2, n_faults=1)
    b = gen2.make_case(11, (50,), 120, noise=0.2, n_faults=1)
    np.testing.assert_array_equal(a.data, b.data)
    np.testing.assert_array_equal(a.horizons, b.horizons)
    assert a.data.shape == (50, 120) and a.data.dtype == np.float32
    assert a.horizons.ndim == 2 and a.horizons.shape[1] == 50
    assert a.horizons.dtype == np.float64 and a.polarity.dtype.kind == "i"
    assert len(a.faults) == 1 and a.faults[0]["kind"] in ("normal", "reverse")
    c = gen2.make_case(11, (50,), 120, noise=0.2, n_faults=1, f0=30.0)
    assert not np.array_equal(a.data, c.data) or a.info["f0"] == 30.0
    v = gen2.make_case(2, (12, 14), 100, noise=0.0, n_faults=1)
    assert v.data.shape == (12, 14, 100) and v.horizons.shape[1:] == (12, 14)
    assert v.to_dataarray().dims == ("iline", "xline", "twt")


@pytest.mark.parametrize("kind", gen2.WAVELETS)
def test_gen2_truth_is_an_extremum_of_the_clean_data(kind):
    case = gen2.make_case(3, (60,), 150, noise=0.0, n_faults=0, coherent=False,
                          wavelet_kind=kind)
    assert case.horizons.shape[0] >= 2
    assert np.array_equal(case.data, case.clean)
    for k in range(case.horizons.shape[0]):
        h = case.horizons[k]
        assert np.isfinite(h).mean() >= 0.3
        assert _is_extremum(case.clean.astype(float), h, case.polarity[k], tol=0.12)


def test_gen2_fault_truth_follows_displacement():
    case = gen2.make_case(8, (80,), 160, noise=0.0, n_faults=1, coherent=False,
                          throw=(10.0, 12.0))
    f = case.faults[0]
    jumps = [j for j in case.jumps if len(j)]
    assert jumps, "the fault crosses at least one truth horizon"
    for j in jumps:
        assert 9.0 <= abs(float(j.throw[0])) <= 13.5  # throw range with its depth gradient
        sign = 1 if f["kind"] == "normal" else -1
        assert np.sign(j.throw[0]) == sign
    far = ~np.any(case.fault_zone, axis=0)
    for k in range(case.horizons.shape[0]):
        h = np.where(far, case.horizons[k], np.nan)
        if np.isfinite(h).sum() > 10:
            assert _is_extremum(case.clean.astype(float), h, case.polarity[k], tol=0.25)


def _listric_normal(n):
    """A normal fault whose plane dips toward its hanging wall, with a throw large
    against its zone: a horizon crosses the ramp over ``width + throw * |slope|`` ~ 17
    traces, squeezed there by up to ~1 + throw |slope| / width = 5.8x (the geometry of
    the session-13 audit: gen2 dev volumes squeeze 1.5-20x)."""
    return Fault("normal", u0=0.0, throw=24.0, t0=50.0, slope=-0.6, curvature=-1e-3,
                 width=3.0, theta_deg=0.0, ci=n / 2.0, cj=n / 2.0)


def _capture(monkeypatch):
    """Record the source, fields and offset ``gen2.make_case`` deforms, and the
    source truths it maps."""
    rec = {}
    deform0, map0 = gen2.deform, gen2.map_horizons

    def deform_(src, fields, n, offset=0.0, a=8):
        rec.update(src=src, fields=list(fields), offset=offset)
        return deform0(src, fields, n, offset=offset, a=a)

    def map_(hs, fields, n, offset=0.0):
        rec["hs"] = np.asarray(hs, float)
        return map0(hs, fields, n, offset=offset)

    monkeypatch.setattr(gen2, "deform", deform_)
    monkeypatch.setattr(gen2, "map_horizons", map_)
    return rec


def _case_listric(n=40, squeeze_max=None, monkeypatch=None):
    if squeeze_max is not None:
        monkeypatch.setattr(gen2, "SQUEEZE_MAX", squeeze_max)
    return gen2.make_case(5, (n, n), 100, noise=0.0, coherent=False, fold_amp=2.0,
                          throw=(2.0, 24.0), faults=[_listric_normal(n)],
                          wavelet_kind="ormsby", f0=30.0)


def test_gen2_volume_truth_is_the_source_truth_read_back(monkeypatch):
    """In every fault block, the data at a truth point were read from the source at
    that horizon's own source truth: same interface, no rounding (the audit's check
    that a far block's truth is not another reflector)."""
    from benchmarks.datasets.common import source_positions

    rec = _capture(monkeypatch)
    case = _case_listric(monkeypatch=monkeypatch, squeeze_max=np.inf)
    n = case.horizons.shape[1]
    i, j = np.meshgrid(np.arange(n, dtype=float), np.arange(n, dtype=float), indexing="ij")
    fault = rec["fields"][-1]
    idx = case.info["horizon_interfaces"]
    assert len(idx) == case.horizons.shape[0] >= 2
    sides = set()
    for k in range(case.horizons.shape[0]):
        h = case.horizons[k]
        fin = np.isfinite(h)
        back = source_positions(rec["fields"], i, j, np.where(fin, h, 0.0)) + rec["offset"]
        # the source truth of this horizon (the kept horizons are a subset, in order)
        src_k = [q for q in range(rec["hs"].shape[0])
                 if np.nanmax(np.abs(np.where(fin, back - rec["hs"][q], 0))) < 1e-6]
        assert len(src_k) == 1
        r = fault.ramp(i, j, np.where(fin, h, 0.0))
        sides |= {int(s) for s in np.unique(np.where(r <= 0, 0, np.where(r >= 1, 1, 2))[fin])}
    assert sides == {0, 1, 2}  # both blocks and the zone were checked


def test_gen2_squeezed_ramp_truth_is_withheld(monkeypatch):
    """Where the ramp squeezes the source >= SQUEEZE_MAX x the truth is NaN; the fault
    zone and the data are unchanged; the truth left is an extremum of the clean data,
    zone included; the withheld points were mostly no extremum at all."""
    from benchmarks.datasets.common import _grid, source_stretch

    rec = _capture(monkeypatch)
    full = _case_listric(monkeypatch=monkeypatch, squeeze_max=np.inf)
    fields = rec["fields"]
    cut = _case_listric(monkeypatch=monkeypatch, squeeze_max=2.0)
    np.testing.assert_array_equal(full.data, cut.data)
    np.testing.assert_array_equal(full.fault_zone, cut.fault_zone)
    i, j = _grid(full.horizons.shape[1:])
    fin = np.isfinite(full.horizons)
    sq = np.abs(source_stretch(fields, i, j, np.where(fin, full.horizons, 0.0)))
    withheld = fin & ~np.isfinite(cut.horizons)
    np.testing.assert_array_equal(withheld, fin & (sq >= 2.0))
    assert 50 <= withheld.sum() <= 0.5 * fin.sum()  # ~17 of 40 traces squeezed
    assert full.fault_zone[withheld].mean() >= 0.99  # (a point on the zone's edge)
    assert cut.info["squeezed_withheld"] == int(withheld.sum())
    np.testing.assert_array_equal(np.isfinite(cut.withheld), withheld)
    np.testing.assert_array_equal(cut.extent(), full.horizons)
    np.testing.assert_array_equal(cut.horizons[~withheld], full.horizons[~withheld])
    clean = cut.clean.astype(float)
    kept = fin & ~withheld
    zone_kept = kept & cut.fault_zone
    ext = np.zeros(fin.shape, bool)
    for k in range(cut.horizons.shape[0]):
        got = snap_to_extremum(clean, np.where(fin[k], full.horizons[k], np.nan),
                               cut.polarity[k], radius=1.5)
        ext[k] = np.abs(got - full.horizons[k]) <= 0.5
    assert zone_kept.sum() >= 50
    assert ext[kept].mean() >= 0.98 and ext[zone_kept].mean() >= 0.85
    assert ext[withheld].mean() <= 0.7
