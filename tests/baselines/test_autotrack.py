import numpy as np
import pytest

from benchmarks.baselines import autotrack as at
from benchmarks.baselines import autotrack_section, autotrack_volume
from horizon.errors import ParameterError, SeedError

# ------------------------------------------------------------ plain-NumPy oracle


def np_window(trace, center, hw):
    x = center + np.arange(-hw, hw + 1)
    if x[0] < 0 or x[-1] > len(trace) - 1:
        return None
    v = np.interp(x, np.arange(len(trace)), trace)
    return None if np.isnan(v).any() else v


def np_ncc(a, b):
    a = a - a.mean()
    b = b - b.mean()
    den = np.sqrt((a @ a) * (b @ b))
    return 0.0 if den == 0 else float(a @ b / den)


def test_ncc_kernel_matches_numpy():
    rng = np.random.default_rng(3)
    for _ in range(20):
        a, b = rng.standard_normal((2, 17))
        assert at._ncc(a, b) == pytest.approx(np_ncc(a, b), abs=1e-12)
    assert at._ncc(np.ones(5), rng.standard_normal(5)) == 0.0
    tr_a, tr_b = rng.standard_normal((2, 60))
    for pa, pb in [(20.0, 21.0), (20.3, 18.7), (30.5, 30.5)]:
        want = np_ncc(np_window(tr_a, pa, 6), np_window(tr_b, pb, 6))
        assert at._ncc_at(tr_a, pa, tr_b, pb, 6) == pytest.approx(want, abs=1e-12)
    assert np.isnan(at._ncc_at(tr_a, 3.0, tr_b, 3.0, 6))  # window leaves the trace
    tr_b[25] = np.nan
    assert np.isnan(at._ncc_at(tr_a, 22.0, tr_b, 22.0, 6))


def test_track_step_matches_numpy_search(dipping_section):
    sec, _true = dipping_section
    hw, search = 8, 4
    pa = 60.2
    cands = [np_ncc(np_window(sec[10], pa, hw), np_window(sec[11], pa + d, hw))
             for d in range(-search, search + 1)]
    wa, wb = np.empty(2 * hw + 1), np.empty(2 * hw + 1)
    _pick, c = at._track_step(sec[10], pa, sec[11], search, hw, 0, 2, 0.0, wa, wb)
    assert c == pytest.approx(max(cands), abs=1e-12)


def test_snap_events():
    s = np.arange(100.0)
    a = (np.pi * 0.06 * (s - 50.3)) ** 2
    tr = (1.0 - 2.0 * a) * np.exp(-a)  # Ricker, 0.06 cycles / sample
    assert at._snap(tr, 51.0, 2, at.EVENTS["peak"]) == pytest.approx(50.3, abs=0.02)
    z = 1 / (np.sqrt(2) * np.pi * 0.06)  # zero crossings of the Ricker
    assert at._snap(tr, 50.3 + z, 2, at.EVENTS["zc+"]) == pytest.approx(50.3 + z, abs=0.05)
    assert at._snap(tr, 50.3 - z, 2, at.EVENTS["zc-"]) == pytest.approx(50.3 - z, abs=0.05)
    assert np.isnan(at._snap(tr, 20.0, 2, at.EVENTS["peak"]))
    assert at._snap(tr, 20.7, 2, at.EVENTS["none"]) == 20.7


@pytest.mark.parametrize("event", ["peak", "zc+", "zc-"])
def test_section_follows_dipping_reflector(dipping_section, event):
    sec, true = dipping_section
    z = 1 / (np.sqrt(2) * np.pi * 0.06)  # Ricker zero crossings at +-z
    off = {"peak": 0.0, "zc+": z, "zc-": -z}[event]
    picks = autotrack_section(sec, (30, true[30] + off + 0.6), event=event)
    assert picks.shape == (sec.shape[0],) and picks.dtype == np.float64
    assert not np.isnan(picks).any()
    assert np.max(np.abs(picks - true - off)) < 0.2


def test_section_trough(dipping_section):
    sec, true = dipping_section
    picks = autotrack_section(-sec, (30, true[30]), event="trough")
    assert np.max(np.abs(picks - true)) < 0.2


def test_section_stops_at_noise_and_nan(dipping_section):
    sec, true = dipping_section
    sec = sec.copy()
    rng = np.random.default_rng(0)
    sec[60:] = rng.standard_normal(sec[60:].shape)  # incoherent region
    sec[10, :] = np.nan  # dead trace
    picks = autotrack_section(sec, (30, true[30]))
    tracked = ~np.isnan(picks)
    assert tracked[11:60].all()
    assert not tracked[:11].any()
    assert not tracked[62:].any()
    assert np.max(np.abs(picks[tracked] - true[tracked])) < 0.2


def test_section_max_step(dipping_section):
    sec, true = dipping_section
    picks = autotrack_section(sec, (30, true[30]), max_step=0.2)  # dip is 0.37 / trace
    assert np.count_nonzero(~np.isnan(picks)) == 1


def test_section_validation(dipping_section):
    sec, _true = dipping_section
    with pytest.raises(SeedError):
        autotrack_section(sec, (200, 50.0))
    with pytest.raises(SeedError):
        autotrack_section(sec, (5, 500.0))
    with pytest.raises(SeedError):
        autotrack_section(sec, (5, 3.0))  # window leaves the trace
    with pytest.raises(ParameterError):
        autotrack_section(sec, (5, 50.0), event="max")
    with pytest.raises(ParameterError):
        autotrack_section(sec, (5, 50.0), threshold=2.0)
    with pytest.raises(ParameterError):
        autotrack_section(sec, (5, 50.0), half_window=0)


def test_volume_recovers_plane(dipping_volume):
    vol, true = dipping_volume
    surf, corr = autotrack_volume(vol, (20, 15, true[20, 15] + 0.8))
    assert surf.shape == corr.shape == true.shape and surf.dtype == np.float64
    ok = ~np.isnan(surf)
    assert ok.mean() >= 0.99
    assert np.max(np.abs(surf[ok] - true[ok])) < 0.2
    assert np.all(corr[ok] >= 0.6) and corr[20, 15] == 1.0
    surf2, _corr2 = autotrack_volume(np.ascontiguousarray(vol, dtype=np.float64),
                                    (20, 15, true[20, 15] + 0.8))
    np.testing.assert_allclose(surf2, surf, atol=1e-4, equal_nan=True)
    surf3, corr3 = autotrack_volume(vol, (20, 15, true[20, 15] + 0.8))
    np.testing.assert_array_equal(surf3, surf)  # deterministic
    np.testing.assert_array_equal(corr3, corr)


def test_volume_stops_at_barrier(dipping_volume):
    vol, true = dipping_volume
    vol = vol.copy()
    vol[25, :, :] = np.nan  # dead inline splits the volume
    surf, _ = autotrack_volume(vol, (10, 15, true[10, 15]))
    assert not np.isnan(surf[:25]).any()
    assert np.isnan(surf[25:]).all()


def test_volume_validation(dipping_volume):
    vol, _true = dipping_volume
    with pytest.raises(SeedError):
        autotrack_volume(vol, (99, 0, 50.0))
    with pytest.raises(SeedError):
        autotrack_volume(vol, (0, 0))
