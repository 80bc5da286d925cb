"""Seeds of trace_surfaces placed on the event their sample names (seed_on_event)."""

import numpy as np
import pytest

import horizon
import horizon.multi as M
from horizon.errors import ParameterError


def _ricker(t, f=0.09):
    a = (np.pi * f * t) ** 2
    return (1 - 2 * a) * np.exp(-a)


def _doublet_volume(ni=20, nx=18, ns=120, a=50.0, b=53.5, amp_a=0.6, amp_b=1.0,
                    dip=0.05):
    """Two troughs per trace (a weaker one at ``a``, a stronger one at ``b``), gently
    dipping along the inline, and a peak far below as a second horizon."""
    t = np.arange(ns, dtype=float)
    vol = np.zeros((ni, nx, ns))
    for i in range(ni):
        for j in range(nx):
            d = dip * i
            vol[i, j] = (-amp_a * _ricker(t - a - d, 0.2) - amp_b * _ricker(t - b - d, 0.2)
                         + _ricker(t - 90.0 - d, 0.12))
    return vol


def test_seed_snaps_to_the_nearest_trough_never_a_farther_stronger_one():
    vol = _doublet_volume()
    i0, j0 = 8, 9
    s_user = 51.6  # nearer the weak trough (50.4 here) than the strong one (53.9)
    a_here = 50.0 + 0.05 * i0
    p = horizon.TraceParams.seismic(event="trough")
    mv = M.seed_on_event(vol, i0, j0, s_user, p)
    assert mv is not None and mv[:2] == (i0, j0)
    assert abs(mv[2] - a_here) < 0.2
    seeds = [(i0, j0, s_user), (i0, j0, 90.0 + 0.05 * i0)]
    ev = ["trough", "peak"]
    res = horizon.trace_surfaces(vol, seeds, event=ev, workers=1)
    want = 50.0 + 0.05 * np.arange(vol.shape[0])[:, None] + np.zeros(vol.shape[:2])
    assert np.mean(np.abs(res.sample_index[0] - want) < 0.3) > 0.95
    assert res.info["seeds_moved"][0] is not None and res.info["seeds_moved"][1] is None
    # the one-trace snap (seed_stack=0) takes the stronger trough 3.5 samples down:
    # the case the stack is for
    res0 = horizon.trace_surfaces(vol, seeds, event=ev, workers=1, seed_stack=0)
    assert np.mean(np.abs(res0.sample_index[0] - want - 3.5) < 0.3) > 0.95
    assert res0.info["seeds_moved"] == [None, None]


def test_seed_moves_off_a_trace_whose_noise_shifted_the_event():
    vol = _doublet_volume(amp_a=0.0)  # one trough at 53.5 (+ dip)
    i0, j0 = 8, 9
    true = 53.5 + 0.05 * i0
    t = np.arange(vol.shape[2], dtype=float)
    # the seed trace alone: its trough moved 2 samples up (as noise can do)
    vol[i0, j0] = -_ricker(t - (true - 2.0), 0.2) + _ricker(t - 90.0 - 0.05 * i0, 0.12)
    p = horizon.TraceParams.seismic(event="trough")
    mv = M.seed_on_event(vol, i0, j0, true, p)
    assert mv is not None and mv[:2] != (i0, j0)
    assert max(abs(mv[0] - i0), abs(mv[1] - j0)) == 1
    assert abs(mv[2] - (53.5 + 0.05 * mv[0])) < 0.3
    res = horizon.trace_surfaces(vol, [(i0, j0, true)], event="trough", workers=1)
    want = 53.5 + 0.05 * np.arange(vol.shape[0])[:, None] + np.zeros(vol.shape[:2])
    ok = np.abs(res.sample_index[0] - want) < 0.5
    ok[i0, j0] = True  # the damaged trace itself
    assert ok.mean() > 0.95


def test_seed_kept_where_its_trace_agrees_and_results_unchanged():
    v = horizon.synthetic.seismic_volume(24, 22, 160, n_reflectors=2, noise=0.05,
                                         amplitude_fold=3, seed=3)
    seeds = [(10, 11, float(v.horizons[r, 10, 11])) for r in range(2)]
    a = horizon.trace_surfaces(v.data, seeds, workers=1)
    b = horizon.trace_surfaces(v.data, seeds, workers=1, seed_stack=0)
    assert a.info["seeds_moved"] == [None, None]
    np.testing.assert_array_equal(a.sample_index, b.sample_index)


@pytest.mark.parametrize("bad", [-1, 1.5, True, "2"])
def test_seed_stack_bad_value(bad):
    vol = _doublet_volume()
    with pytest.raises(ParameterError, match="seed_stack"):
        horizon.trace_surfaces(vol, [(8, 9, 53.9)], event="trough", seed_stack=bad)
