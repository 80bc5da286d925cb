"""Seeds of the one-horizon tracers placed on their event by the neighbourhood
(horizon.tracing.seeds; trace_surface and trace_curve, seed_stack=)."""

import numpy as np
import pytest

import horizon
from horizon.errors import ParameterError
from horizon.tracing import seeds as SD


def _ricker(t, f):
    a = (np.pi * f * t) ** 2
    return (1 - 2 * a) * np.exp(-a)


def _doublet_traces(n, ns=120, a=50.0, b=53.5, amp_a=0.6, amp_b=1.0, dip=0.05):
    """``n`` traces with two troughs (a weaker one at ``a``, a stronger one at ``b``),
    dipping ``dip`` samples per trace, and a peak far below."""
    t = np.arange(ns, dtype=float)
    out = np.zeros((n, ns))
    for i in range(n):
        d = dip * i
        out[i] = (-amp_a * _ricker(t - a - d, 0.2) - amp_b * _ricker(t - b - d, 0.2)
                  + _ricker(t - 90.0 - d, 0.12))
    return out


def _volume(ni=20, nx=18, **kw):
    tr = _doublet_traces(ni, **kw)
    return np.repeat(tr[:, None, :], nx, axis=1)


def _noisy_seed_trace(tr, i0, true, ns):
    """The seed trace alone: its one trough moved 2 samples up (as noise can do)."""
    t = np.arange(ns, dtype=float)
    tr[i0] = -_ricker(t - (true - 2.0), 0.2) + _ricker(t - 90.0 - 0.05 * i0, 0.12)


# ---------------------------------------------------------------------------- volumes
def test_surface_seed_goes_to_the_trough_it_names_not_the_stronger_one():
    vol = _volume()
    i0, j0, s_user = 8, 9, 51.6  # nearer the weak trough (50.4 here) than the strong one
    want = 50.0 + 0.05 * np.arange(vol.shape[0])[:, None] + np.zeros(vol.shape[:2])
    new = horizon.trace_surface(vol, (i0, j0, s_user), event="trough", workers=1,
                                seed_stack=2)
    old = horizon.trace_surface(vol, (i0, j0, s_user), event="trough", workers=1,
                                seed_stack=0)
    # the one-trace snap takes the stronger trough 3.5 samples down
    assert np.mean(np.abs(old.sample_index - want - 3.5) < 0.3) > 0.95
    assert old.info["seed_moved"] is None
    assert np.mean(np.abs(new.sample_index - want) < 0.3) > 0.95
    di, dj, ds = new.info["seed_moved"]
    assert (di, dj) == (0, 0) and abs(ds + 3.5) < 0.3
    # recorded in the dataset too
    assert "seed_moved" in new.to_dataset().attrs["info"]


def test_surface_seed_moves_off_a_trace_whose_noise_shifted_the_event():
    vol = _volume(amp_a=0.0)  # one trough at 53.5 (+ dip)
    i0, j0 = 8, 9
    true = 53.5 + 0.05 * i0
    t = np.arange(vol.shape[2], dtype=float)
    vol[i0, j0] = -_ricker(t - (true - 2.0), 0.2) + _ricker(t - 90.0 - 0.05 * i0, 0.12)
    want = 53.5 + 0.05 * np.arange(vol.shape[0])[:, None] + np.zeros(vol.shape[:2])
    res = horizon.trace_surface(vol, (i0, j0, true), event="trough", workers=1,
                                seed_stack=2)
    di, dj, _ = res.info["seed_moved"]
    assert max(abs(di), abs(dj)) == 1
    ok = np.abs(res.sample_index - want) < 0.5
    ok[i0, j0] = True  # the damaged trace itself
    assert ok.mean() > 0.95
    old = horizon.trace_surface(vol, (i0, j0, true), event="trough", workers=1,
                                seed_stack=0)
    assert abs(old.sample_index[i0, j0] - (true - 2.0)) < 0.3


def test_surface_unchanged_where_the_seed_trace_agrees():
    v = horizon.synthetic.seismic_volume(24, 22, 160, n_reflectors=2, noise=0.05,
                                         amplitude_fold=3, seed=3)
    seed = (10, 11, float(v.horizons[1, 10, 11]))
    a = horizon.trace_surface(v.data, seed, workers=1, seed_stack=2)
    b = horizon.trace_surface(v.data, seed, workers=1)  # the default: off
    assert a.info["seed_moved"] is None
    np.testing.assert_array_equal(a.sample_index, b.sample_index)
    np.testing.assert_array_equal(a.flags, b.flags)


def test_lazy_volume_reads_only_the_neighbourhood():
    import xarray as xr

    from horizon.bricks import LazyVolume

    vol = _volume()
    da = xr.DataArray(vol, dims=("iline", "xline", "twt"))
    lazy = LazyVolume(da)
    reads = []
    read = lazy.read

    def spy(il=slice(None), xl=slice(None)):
        out = read(il, xl)
        reads.append(out.shape[:2])
        return out

    lazy.read = spy
    p = horizon.TraceParams.seismic(event="trough")
    got = SD.seed_on_event(lazy, 8, 9, 51.6, p)
    assert got is not None and got == SD.seed_on_event(vol, 8, 9, 51.6, p)
    assert reads and all(a <= 5 and b <= 5 for a, b in reads)


# --------------------------------------------------------------------------- sections
def test_curve_seed_goes_to_the_trough_it_names_not_the_stronger_one():
    sec = _doublet_traces(60)  # (along, across): axis 0 is the tracing axis
    t0, y_user = 30, 51.6 + 0.05 * 30
    want = 50.0 + 0.05 * np.arange(60)
    p = horizon.TraceParams.seismic(event="trough")
    new = horizon.trace_curve(sec, (t0, y_user), axis=0, params=p, seed_stack=2)
    old = horizon.trace_curve(sec, (t0, y_user), axis=0, params=p, seed_stack=0)
    assert old.info["seed_moved"] is None
    a = old.along.astype(int)
    assert np.mean(np.abs(old.across - want[a] - 3.5) < 0.3) > 0.9
    a = new.along.astype(int)
    assert np.mean(np.abs(new.across - want[a]) < 0.3) > 0.9
    d_along, d_across = new.info["seed_moved"]
    assert d_along == 0 and abs(d_across + 3.5) < 0.3


def test_curve_seed_moves_to_a_neighbouring_trace_that_agrees():
    sec = _doublet_traces(60, amp_a=0.0)
    t0 = 30
    true = 53.5 + 0.05 * t0
    _noisy_seed_trace(sec, t0, true, sec.shape[1])
    p = horizon.TraceParams.seismic(event="trough")
    new = horizon.trace_curve(sec, (t0, true), axis=0, params=p, seed_stack=2)
    d_along, _ = new.info["seed_moved"]
    assert abs(d_along) == 1
    want = 53.5 + 0.05 * new.along
    ok = (np.abs(new.across - want) < 0.5) | (new.along == t0)
    assert ok.mean() > 0.95
    old = horizon.trace_curve(sec, (t0, true), axis=0, params=p, seed_stack=0)
    assert abs(old.across[old.along == t0][0] - (true - 2.0)) < 0.3


def test_curve_unchanged_where_the_seed_trace_agrees():
    s = horizon.synthetic.seismic_section(120, 200, noise=0.1, seed=1)
    da = s.to_dataarray()
    x0 = int(da.xline[60])
    seed = {"xline": x0, "twt": float(da.twt[round(float(s.horizons[1, 60]))])}
    a = horizon.trace_curve(da, seed, seed_stack=2)
    b = horizon.trace_curve(da, seed)  # the default: off
    assert a.info["seed_moved"] is None
    np.testing.assert_array_equal(a.across, b.across)
    np.testing.assert_array_equal(a.flags, b.flags)


# ------------------------------------------------------------------------ bad values
@pytest.mark.parametrize("bad", [-1, 1.5, True, "2", None])
def test_seed_stack_bad_value_is_one_line(bad):
    vol = _volume()
    with pytest.raises(ParameterError, match="seed_stack") as e:
        horizon.trace_surface(vol, (8, 9, 53.9), event="trough", seed_stack=bad)
    assert "\n" not in str(e.value)
    with pytest.raises(ParameterError, match="seed_stack") as e:
        horizon.trace_curve(vol[:, 0], (8, 53.9), axis=0, seed_stack=bad)
    assert "\n" not in str(e.value)
