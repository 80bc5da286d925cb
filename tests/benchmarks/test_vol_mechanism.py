"""The volume-failure breakdown of benchmarks/vol_mechanism.py counts each wrong point
where it comes from (seed patch, moved off, left wrong, moved and still wrong, too
small, untraced)."""

from __future__ import annotations

import os
import sys

import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
if ROOT not in sys.path:
    sys.path.insert(0, ROOT)

from benchmarks import vol_mechanism as VM
from horizon.globalsurf import TraceGatherer


def _volume(ni=12, nx=20, ns=100, period=8.0):
    """Flat reflectors (Ricker wavelets of the given period) every 13 samples around
    sample 40, the same on every trace."""
    t = np.arange(ns, dtype=float)
    tr = np.zeros(ns)
    for k, amp in zip(range(-3, 4), (0.6, -0.8, 0.7, 1.0, -0.5, 0.9, -0.7)):
        a = (np.pi * (t - 40 - 13 * k) / period) ** 2
        tr += amp * (1 - 2 * a) * np.exp(-a)
    return np.broadcast_to(tr, (ni, nx, ns)).astype(np.float32).copy()


def test_categorise_counts_each_kind_of_wrong_point():
    ni, nx, per = 12, 20, 8.0
    vol = _volume(ni, nx, period=per)
    gather = TraceGatherer(vol, None, np.ones((ni, nx), bool))
    truth = np.full((ni, nx), 40.0)
    march = truth.copy()
    # A (columns 0-9, the seed's): rows 8-11 drift by 0.6 a row, steps the data allow,
    # so they stay in the seed's patch; rows 9-11 end more than a sample off
    march[8:, :10] = 40 + 0.6 * (np.arange(8, ni) - 7)[:, None]
    # B (columns 10-14): a cycle off; C (15-19): right, cut from A by B; one spike in C
    march[:, 10:15] = 40 + per
    march[5, 17] = 60.0
    final = march.copy()
    final[4:, 10:15] = 40.0  # B corrected below row 4
    final[2:4, 10:15] = 40 + 2 * per  # moved a cycle further
    final[:11, 15:] = 32.0  # C moved off
    final[5, 17] = 60.0  # the spike stays
    final[11, 15:] = np.nan  # untraced in the end
    c = VM.categorise(truth, march, final, gather, per, (2, 2), 0.5 * per)
    assert c["n"] == ni * nx
    assert c["right"] == 9 * 10 + 8 * 5
    assert c["seed_patch"] == 3 * 10
    assert c["left_wrong"] == 2 * 5
    assert c["moved_still"] == 2 * 5
    assert c["moved_wrong"] == 11 * 5 - 1
    assert c["untraced"] == 5
    assert c["small"] == 1
    assert c["other"] == 0
    wrong = sum(c[k] for k in (*VM.KINDS, "other"))
    assert wrong == c["n"] - c["right"]
