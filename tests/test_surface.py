"""Tests of horizon.trace_surface / horizon.Surface on small synthetic volumes."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

import horizon
from horizon.errors import DataError, ParameterError, SeedError
from horizon.surface import FLAG_DISAGREE, FLAG_JUMP, FLAG_SUSPECT
from horizon.synthetic import seismic_volume

N, NS = 30, 120


def _vol(**kw):
    base = {"n_reflectors": 3, "seed": 1}
    base.update(kw)
    return seismic_volume(N, N, NS, **base)


def _seed(v, r=1, i=15, j=15):
    return (i, j, float(v.horizons[r, i, j])), ("peak" if v.polarity[r] > 0 else "trough")


@pytest.fixture(scope="module")
def clean():
    return _vol(shape="folded")


@pytest.fixture(scope="module")
def clean_surface(clean):
    seed, ev = _seed(clean)
    return horizon.trace_surface(clean.data, seed, event=ev)


def _errors(surface, v, r=1):
    err = surface.sample_index - v.horizons[r]
    return err[np.isfinite(err)]


# ----------------------------------------------------------------------------- accuracy
def test_clean_folded_accurate(clean, clean_surface):
    s = clean_surface
    assert s.coverage >= 0.98
    err = _errors(s, clean)
    assert np.abs(err).mean() < 0.3
    assert np.abs(err).max() < 1.0
    assert 0.7 * clean.period_samples < s.period < 1.3 * clean.period_samples
    assert s.info["disagreeing_points"] == 0
    assert np.all((s.confidence >= 0) & (s.confidence <= 1))
    assert s.confidence[np.isfinite(s.sample_index)].mean() > 0.5


@pytest.mark.parametrize("shape,noise", [("dipping", 0.2), ("folded", 0.2)])
def test_noisy_within_bounds(shape, noise):
    v = _vol(shape=shape, noise=noise, dip=0.2)
    seed, ev = _seed(v)
    s = horizon.trace_surface(v.data, seed, event=ev)
    err = _errors(s, v)
    assert s.coverage >= 0.98
    assert (np.abs(err) <= 1).mean() >= 0.95
    assert (np.abs(err) > 0.5 * v.period_samples).mean() <= 0.01


def test_amplitude_and_dips(clean, clean_surface):
    s = clean_surface
    ok = np.isfinite(s.sample_index)
    # the reflector is a trough (or peak): the amplitude at the horizon has that sign
    sign = np.sign(clean.polarity[1])
    assert np.all(np.sign(s.amplitude[ok]) == sign)
    true_dip = np.gradient(clean.horizons[1], axis=1)
    assert np.nanmean(np.abs(s.dip_xline - true_dip)) < 0.1


def test_events_zero_crossing_and_none(clean):
    # a zero crossing lies between a peak and the following trough: trace both kinds
    seed, _ev = _seed(clean)
    for event in ("zc+", "zc-", "none"):
        s = horizon.trace_surface(clean.data, seed, event=event)
        assert s.coverage >= 0.95, event
        z = s.sample_index
        ok = np.isfinite(z)
        if event != "none":
            # amplitude is ~0 at a zero crossing
            assert np.abs(s.amplitude[ok]).mean() < 0.1 * np.abs(clean.data).max()
        # a consistent surface: it follows the reflector's shape
        d = z[ok] - clean.horizons[1][ok]
        assert np.std(d) < 0.5, event


def test_fault_is_flagged():
    v = _vol(shape="flat", fault_throw=6.0, fault_iline=20)
    seed, ev = _seed(v, i=10, j=15)
    s = horizon.trace_surface(v.data, seed, event=ev)
    flagged = (s.flags & (FLAG_JUMP | FLAG_SUSPECT | FLAG_DISAGREE)) != 0
    rows = np.flatnonzero(flagged.any(axis=1))
    assert rows.size and np.all(np.abs(rows - 20) <= 1)
    # most crossline sections flag the fault at the fault line
    assert flagged[19:21].any(axis=0).mean() > 0.8
    assert s.coverage >= 0.98


def test_serial_equals_parallel(clean):
    v = _vol(shape="dipping", noise=0.3, dip=0.2)
    seed, ev = _seed(v)
    a = horizon.trace_surface(v.data, seed, event=ev, workers=1)
    b = horizon.trace_surface(v.data, seed, event=ev, workers=4)
    for name in ("sample_index", "similarity", "confidence", "flags", "amplitude"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name), err_msg=name)


def test_scan_by_noise_follows_the_noise_at_the_seed_and_given_scans_are_kept():
    # scan="by_noise": a surface on quiet data scans only where needed ("auto"), on
    # noisy data every segment ("always"); the result's params say which, info the
    # noise ratio that chose. The preset keeps "always" (a held-out clean faulted volume
    # lost with "auto"), and every scan given is used as given
    from horizon.surface import SCAN_NOISY_RATIO

    assert horizon.TraceParams.seismic().scan == "always"
    quiet = _vol(shape="dipping", noise=0.1, dip=0.2)
    # the recipe of tests/test_polarity.py, where "auto" lost P1 (0.84 -> 0.59)
    noisy = seismic_volume(32, 32, 120, n_reflectors=2, noise=0.5, seed=1)
    cases = ((quiet, _seed(quiet), "auto"),
             (noisy, ((9, 6, float(noisy.horizons[0, 9, 6])), "auto"), "always"))
    for v, (seed, ev), want in cases:
        by_noise = horizon.trace_surface(v.data, seed, workers=1, params=horizon.TraceParams
                                         .seismic(event=ev, scan="by_noise"))
        ratio = by_noise.info["scan_noise_ratio"]
        assert by_noise.params.scan == want
        assert (ratio > SCAN_NOISY_RATIO) == (want == "always")
        explicit = horizon.trace_surface(v.data, seed, workers=1, params=horizon.TraceParams
                                         .seismic(event=ev, scan=want))
        assert explicit.params.scan == want and explicit.info["scan_noise_ratio"] is None
        for name in ("sample_index", "similarity", "confidence", "flags"):
            np.testing.assert_array_equal(getattr(by_noise, name), getattr(explicit, name),
                                          err_msg=name)
    by_default = horizon.trace_surface(quiet.data, _seed(quiet)[0], event=_seed(quiet)[1],
                                       workers=1)
    assert by_default.params.scan == "always" and by_default.info["scan_noise_ratio"] is None
    # the quiet "auto" surface follows the reflector
    s = horizon.trace_surface(quiet.data, _seed(quiet)[0], workers=1, params=horizon
                              .TraceParams.seismic(event=_seed(quiet)[1], scan="by_noise"))
    assert s.coverage >= 0.98 and np.abs(_errors(s, quiet)).mean() < 0.3
    # a curve scans every segment
    sec = quiet.data[15].T  # (samples, traces): along the crosslines
    y = float(quiet.horizons[1, 15, 10])
    c = horizon.trace_curve(sec, (y, 10), params=horizon.TraceParams.seismic(scan="by_noise"))
    a = horizon.trace_curve(sec, (y, 10), params=horizon.TraceParams.seismic())
    np.testing.assert_array_equal(c.across, a.across)


def test_single_order(clean):
    seed, ev = _seed(clean)
    for order in ("iline", "xline"):
        s = horizon.trace_surface(clean.data, seed, event=ev, order=order)
        assert s.coverage >= 0.98
        assert np.abs(_errors(s, clean)).mean() < 0.3


# ----------------------------------------------------------------------------- stops
def test_roi_box_and_polygon(clean):
    seed, ev = _seed(clean)
    s = horizon.trace_surface(clean.data, seed, event=ev, roi=(5, 20, 8, 25))
    ok = np.isfinite(s.sample_index)
    inside = np.zeros_like(ok)
    inside[5:21, 8:26] = True
    assert ok[inside].mean() > 0.98
    assert not ok[~inside].any()
    tri = [(0, 0), (29, 0), (29, 29)]  # i >= j
    s = horizon.trace_surface(clean.data, seed, event=ev, roi=tri)
    ok = np.isfinite(s.sample_index)
    ii, jj = np.indices(ok.shape)
    assert not ok[ii < jj].any()
    assert ok[ii >= jj].mean() > 0.95
    with pytest.raises(SeedError, match="region of interest"):
        horizon.trace_surface(clean.data, seed, event=ev, roi=(0, 5, 0, 5))


def test_dead_traces_and_nan_stop(clean):
    seed, ev = _seed(clean)
    data = clean.data.copy()
    data[:, 22] = 0.0  # a dead crossline
    data[3, 3, 40:60] = np.nan
    s = horizon.trace_surface(data, seed, event=ev)
    assert not np.isfinite(s.sample_index[:, 22]).any()
    assert not np.isfinite(s.sample_index[3, 3])
    # the far side of a dead crossline cannot be reached from the seed
    assert not np.isfinite(s.sample_index[:, 23:]).any()
    assert np.isfinite(s.sample_index[:, :22]).mean() > 0.98


def test_mask_traces(clean):
    seed, ev = _seed(clean)
    m = np.zeros((N, N), bool)
    m[:, :5] = True
    s = horizon.trace_surface(clean.data, seed, event=ev, mask=m)
    assert not np.isfinite(s.sample_index[:, :5]).any()


# ----------------------------------------------------------------------------- errors
def test_seed_errors(clean):
    data = clean.data.copy()
    with pytest.raises(SeedError, match="outside"):
        horizon.trace_surface(data, (40, 3, 50.0))
    with pytest.raises(SeedError, match="outside"):
        horizon.trace_surface(data, (3, 3, 500.0))
    data[3, 4] = 0.0
    with pytest.raises(SeedError, match="dead trace"):
        horizon.trace_surface(data, (3, 4, 50.0))
    data[5, 5] = 7.0
    with pytest.raises(SeedError, match="dead trace"):
        horizon.trace_surface(data, (5, 5, 50.0))
    data[6, 6, 45:55] = np.nan
    with pytest.raises(SeedError, match="NaN"):
        horizon.trace_surface(data, (6, 6, 50.0))
    with pytest.raises(SeedError):
        horizon.trace_surface(data, (1, 2))
    da = clean.to_dataarray()
    with pytest.raises(SeedError, match="outside"):
        horizon.trace_surface(da, {"iline": 50, "xline": 310, "twt": 200.0})
    with pytest.raises(SeedError, match="missing"):
        horizon.trace_surface(da, {"iline": 110, "twt": 200.0})


def test_data_errors(clean):
    with pytest.raises(DataError):
        horizon.trace_surface(clean.data[0], (1, 50.0))
    with pytest.raises(DataError):
        horizon.trace_surface(clean.to_dataarray().isel(iline=0), {"xline": 310, "twt": 200})
    with pytest.raises(ParameterError):
        horizon.trace_surface(clean.data, (15, 15, 50.0), order="sideways")
    with pytest.raises(ParameterError):
        horizon.trace_surface(clean.data, (15, 15, 50.0), workers=0)


# ----------------------------------------------------------------------------- xarray
@pytest.fixture(scope="module")
def da_surface(clean):
    da = clean.to_dataarray()
    i, j = 12, 17
    seed = {"iline": 100 + i, "xline": 300 + j, "twt": float(clean.horizons[1, i, j] * 4.0)}
    ev = "peak" if clean.polarity[1] > 0 else "trough"
    return horizon.trace_surface(da, seed, event=ev)


def test_dataarray_coordinates(clean, da_surface):
    ds = da_surface.to_dataset()
    assert ds.sizes == {"iline": N, "xline": N}
    np.testing.assert_array_equal(ds["iline"].values, 100 + np.arange(N))
    np.testing.assert_array_equal(ds["xline"].values, 300 + np.arange(N))
    assert "cdp_x" in ds.coords and "cdp_y" in ds.coords
    assert ds["twt"].attrs["units"] == "ms"
    np.testing.assert_allclose(ds["twt"].values, 4.0 * ds["sample_index"].values)
    err = ds["sample_index"].values - clean.horizons[1]
    assert np.nanmean(np.abs(err)) < 0.3
    for name in ("amplitude", "similarity", "confidence", "dip_iline", "dip_xline", "flags"):
        assert name in ds.data_vars
    assert ds["flags"].dtype == np.uint16
    assert ds.attrs["event"] in ("peak", "trough")
    assert "period" in ds.attrs and "params" in ds.attrs and "seed" in ds.attrs
    assert ds["dip_xline"].attrs["units"] == "ms/trace"
    # transposed dims are accepted
    s2 = horizon.trace_surface(clean.to_dataarray().transpose("twt", "xline", "iline"),
                               {"iline": 112, "xline": 317,
                                "twt": float(clean.horizons[1, 12, 17] * 4.0)},
                               event=ds.attrs["event"])
    np.testing.assert_array_equal(s2.sample_index, da_surface.sample_index)


def test_io_round_trip_and_exports(da_surface, tmp_path):
    from horizon import io

    ds = da_surface.to_dataset()
    p = io.write(ds, tmp_path / "h.nc")
    back = io.read(p).load()
    for name in ds.data_vars:
        np.testing.assert_array_equal(back[name].values, ds[name].values, err_msg=name)
    np.testing.assert_array_equal(back["cdp_x"].values, ds["cdp_x"].values)
    assert back.attrs["event"] == ds.attrs["event"]
    pts = io.export_points(ds, tmp_path / "h.txt")
    rows = [ln for ln in pts.read_text().splitlines() if not ln.startswith("#")]
    assert len(rows) == int(np.isfinite(ds["twt"].values).sum())
    first = rows[0].split()
    assert len(first) == 5 and int(first[0]) == 100 and int(first[1]) == 300
    tif = io.export_geotiff(ds, tmp_path / "h.tif")
    g = io.open_geotiff(tif)
    np.testing.assert_allclose(np.asarray(g.values, dtype=float).squeeze(),
                               ds["twt"].values.astype(np.float32), equal_nan=True)


def test_second_pass_fills_holes_around_dead_traces(clean):
    from horizon.surface import FLAG_FILLED

    seed, ev = _seed(clean)
    data = clean.data.copy()
    data[:26, 20] = 0.0  # a dead wall with a gap at the far end of the inlines
    s = horizon.trace_surface(data, seed, event=ev)
    region = np.zeros((N, N), bool)
    region[:26, 21:] = True  # reachable only around the end of the wall
    ok = np.isfinite(s.sample_index)
    assert ok[region].mean() > 0.95
    assert np.all(s.flags[region & ok] & FLAG_FILLED)
    assert np.abs(_errors(s, clean)).mean() < 0.3
    s0 = horizon.trace_surface(data, seed, event=ev, fill_rounds=0)
    assert not np.isfinite(s0.sample_index[region]).any()


def test_recorder_receives_the_surface(clean, tmp_path):
    from horizon.log import Recorder

    seed, ev = _seed(clean)
    rec = Recorder(tmp_path / "s.rrd")
    s = horizon.trace_surface(clean.data, seed, event=ev, recorder=rec)
    if hasattr(rec, "close"):
        rec.close()
    assert (tmp_path / "s.rrd").stat().st_size > 0
    assert s.backbone[15].all() and s.backbone[:, 15].all()
    assert s.to_dataset()["backbone"].sum() == 2 * N - 1


def test_event_auto_picks_polarity(clean):
    seed, ev = _seed(clean)
    s = horizon.trace_surface(clean.data, seed, event="auto")
    assert s.event == ev


def test_roi_in_coordinates(clean):
    da = clean.to_dataarray()
    seed = {"iline": 112, "xline": 317, "twt": float(clean.horizons[1, 12, 17] * 4.0)}
    ev = "peak" if clean.polarity[1] > 0 else "trough"
    s = horizon.trace_surface(da, seed, event=ev, roi={"iline": (105, 120), "xline": (310, 325)})
    ds = s.to_dataset()
    ok = np.isfinite(ds["twt"])
    inside = ((ds["iline"] >= 105) & (ds["iline"] <= 120) & (ds["xline"] >= 310)
              & (ds["xline"] <= 325))
    assert not bool((ok & ~inside).any())
    assert float(ok.where(inside).mean()) > 0.98
    poly = [(100, 300), (100, 329), (129, 329)]  # iline - 100 <= xline - 300
    s = horizon.trace_surface(da, seed, event=ev, roi=poly)
    ii, jj = np.indices((N, N))
    assert not np.isfinite(s.sample_index[ii > jj]).any()
    assert np.isfinite(s.sample_index[ii <= jj]).mean() > 0.95
    with pytest.raises(SeedError, match="region of interest"):
        horizon.trace_surface(da, {"iline": 125, "xline": 305, "twt": seed["twt"]},
                              event=ev, roi=poly)


def test_progress_callback_counts_sections():
    from horizon.synthetic import seismic_volume

    v = seismic_volume(20, 24, 100, shape="dipping", n_reflectors=3, seed=2)
    r = 1
    calls = []
    s = horizon.trace_surface(v.data, (10, 12, float(v.horizons[r, 10, 12])),
                              progress=lambda done, total: calls.append((done, total)),
                              workers=2)
    assert calls and calls[-1][0] == sum(s.info["ribs"].values())
    assert all(b[0] > a[0] for a, b in itertools.pairwise(calls))
    assert calls[-1][0] <= calls[-1][1] == 20 + 24
