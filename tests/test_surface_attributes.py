"""Attributes along horizons against plain-NumPy (loop) references."""

import math

import numpy as np
import pytest
import xarray as xr

import horizon
from horizon.errors import DataError
from horizon.surface_attributes import dip_azimuth, isochrons, rms_along, similarity_along


def _keys(u, a=-0.5):
    d = abs(u)
    if d <= 1:
        return (a + 2) * d ** 3 - (a + 3) * d ** 2 + 1
    if d < 2:
        return a * d ** 3 - 5 * a * d ** 2 + 8 * a * d - 4 * a
    return 0.0


def _interp_ref(tr, x):
    if not (0 <= x <= len(tr) - 1):
        return np.nan
    k = math.floor(x)
    return sum(_keys(x - (k + o)) * tr[min(max(k + o, 0), len(tr) - 1)] for o in (-1, 0, 1, 2))


def _case(seed=0):
    rng = np.random.default_rng(seed)
    vol = rng.standard_normal((6, 5, 40))
    z = 15 + 5 * rng.random((6, 5))
    z[1, 2] = np.nan
    return vol, z


def test_rms_against_loops():
    vol, z = _case()
    got = rms_along(vol, z, 2)
    for i in range(6):
        for j in range(5):
            if np.isnan(z[i, j]):
                assert np.isnan(got[i, j])
                continue
            ref = math.sqrt(np.mean([_interp_ref(vol[i, j], z[i, j] + k) ** 2
                                     for k in range(-2, 3)]))
            assert got[i, j] == pytest.approx(ref, rel=1e-12)


def test_similarity_against_loops():
    vol, z = _case(1)
    got = similarity_along(vol, z, 3)

    def win(i, j):
        return np.array([_interp_ref(vol[i, j], z[i, j] + k) for k in range(-3, 4)])

    for i in range(6):
        for j in range(5):
            if np.isnan(z[i, j]):
                assert np.isnan(got[i, j])
                continue
            cs = []
            for di, dj in ((1, 0), (-1, 0), (0, 1), (0, -1)):
                a, b = i + di, j + dj
                if 0 <= a < 6 and 0 <= b < 5 and np.isfinite(z[a, b]):
                    w0, w1 = win(i, j), win(a, b)
                    cs.append(w0 @ w1 / np.linalg.norm(w0) / np.linalg.norm(w1))
            assert got[i, j] == pytest.approx(np.mean(cs), rel=1e-10)


def test_similarity_is_one_on_a_continuous_event():
    # the same trace shifted by the horizon: every window is identical
    t = np.arange(60, dtype=float)
    z = 20 + 0.3 * np.arange(5)[:, None] + 0.2 * np.arange(4)[None, :]
    vol = np.sin(2 * np.pi * (t[None, None, :] - z[:, :, None]) / 9.0)
    sim = similarity_along(vol, z, 4)
    assert np.all(sim > 0.999)


def test_dip_azimuth_on_a_plane_in_map_coordinates():
    # t = 0.01 * (x - x0): dipping towards map east, 0.01 ms per metre
    ni, nx = 7, 6
    i, j = np.meshgrid(np.arange(ni), np.arange(nx), indexing="ij")
    th = math.radians(30.0)
    x = 1000 + 25 * (i * math.cos(th) - j * math.sin(th))
    y = 5000 + 25 * (i * math.sin(th) + j * math.cos(th))
    t = 0.01 * (x - 1000) + 500.0
    dip, az, units = dip_azimuth(t, x, y)
    assert units == "per map unit"
    np.testing.assert_allclose(dip, 0.01, rtol=1e-9)
    np.testing.assert_allclose(az, 90.0, atol=1e-6)
    # the same plane dipping to the south-west (towards decreasing x and y)
    t2 = -0.02 * (x + y)
    _, az2, _ = dip_azimuth(t2, x, y)
    np.testing.assert_allclose(az2, 225.0, atol=1e-6)


def test_attributes_dataset_and_isochrons():
    vol = horizon.synthetic.seismic_volume(14, 12, 120, n_reflectors=3, amplitude_fold=3,
                                           seed=2)
    da = vol.to_dataarray()
    dsets = []
    for r in range(3):
        z = vol.horizons[r]
        dsets.append(xr.Dataset({"twt": (("iline", "xline"), z * vol.dt_ms),
                                 "sample_index": (("iline", "xline"), z)},
                                coords={k: da.coords[k] for k in
                                        ("iline", "xline", "cdp_x", "cdp_y")}))
    ds = xr.concat(dsets, dim=xr.DataArray(["a", "b", "c"], dims="horizon"))
    att = horizon.attributes(ds, da, window=20.0)
    assert att["amplitude"].dims == ("horizon", "iline", "xline")
    assert att["rms_amplitude"].attrs["window_samples"] == 5
    # amplitude at the true reflector has the reflector's polarity
    for r in range(3):
        amp = att["amplitude"].values[r]
        assert np.all(np.sign(amp) == vol.polarity[r])
    np.testing.assert_allclose(att["rms_amplitude"].values[1],
                               rms_along(da.values, vol.horizons[1], 2))
    assert att["similarity"].values.min() > 0.9  # noise-free, true picks
    iso = att["isochron"]
    assert iso.dims == ("interval", "iline", "xline")
    assert list(iso.interval.values) == ["a-b", "b-c"]
    np.testing.assert_allclose(iso.values, (vol.horizons[1:] - vol.horizons[:-1]) * vol.dt_ms)
    np.testing.assert_allclose(isochrons(ds).values, iso.values)
    with pytest.raises(DataError, match="at least two horizons"):
        isochrons(dsets[0])
