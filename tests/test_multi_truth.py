"""The multi-horizon benchmark's truths: an event switch is found, and the tracked
truth follows one event (benchmarks/multi_horizon.py)."""

from __future__ import annotations

import os
import sys

import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
if ROOT not in sys.path:
    sys.path.insert(0, ROOT)

from benchmarks import multi_horizon as MH


def _ricker(t, f):
    a = (np.pi * f * t) ** 2
    return (1 - 2 * a) * np.exp(-a)


def _section(n=200, ns=120, seed=0):
    """A base peak, a trough A whose isochron to it drifts 12 -> 15 samples, and a
    trough B at a fixed 20 samples; weak noise."""
    rng = np.random.default_rng(seed)
    x = np.arange(n)
    h0 = 40.0 + 5.0 * np.sin(x / 40.0)
    a = h0 + 12.0 + 3.0 * x / (n - 1)
    b = h0 + 20.0
    t = np.arange(ns, dtype=float)
    sec = np.stack([_ricker(t - h0[k], 0.2) - 0.8 * _ricker(t - a[k], 0.2)
                    - 0.8 * _ricker(t - b[k], 0.2) for k in range(n)])
    sec += rng.normal(0, 0.01, sec.shape)
    return sec, h0, a, b


def test_switch_found_and_tracked_truth_follows_one_event():
    sec, h0, a, b = _section()
    old = np.where(np.arange(a.size) < 100, a, b)  # A, then B after a gap: a switch
    old[100:110] = np.nan
    sw = MH.section_switches(sec, old, period=5.0)
    assert sw["gap_switches"] == 1 and sw["switches"] == 0
    assert sw["where"][0][:2] == (99, 110)
    new = MH.tracked_truth(sec, h0, old, -1)
    fin = np.isfinite(new)
    assert fin.mean() > 0.95
    assert np.all(np.abs(new[fin] - a[fin]) < 0.3)  # A throughout, never B
    sw2 = MH.section_switches(sec, new, period=5.0)
    assert sw2["switches"] == 0 and sw2["gap_switches"] == 0


def test_pair_switches_on_a_volume():
    sec, _h0, a, b = _section(n=40)
    clean = np.repeat(sec[None], 6, axis=0)  # (6, 40, ns): iline copies
    h = np.stack([np.repeat(a[None], 6, 0), np.repeat(a[None], 6, 0)])
    h[1][:, 20:] = np.repeat(b[None, 20:], 6, 0)  # truth 2 switches from A to B
    out = MH.pair_switches(clean, h, np.array([-1, -1]), None, [5.0, 5.0])
    assert out[0]["switch_share"] == 0.0
    # one switching xline step per iline, of 6 * 39 + 5 * 40 pairs
    assert abs(out[1]["switch_share"] - 6 / (6 * 39 + 5 * 40)) < 1e-9
    assert out[0]["wrong_sign"] == 0.0
