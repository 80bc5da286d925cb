"""The seed-snap benchmark's placements (benchmarks/seed_snap_dev.py) and the F3
diagnosis's peak finder (benchmarks/f3_mechanism.py) do what they say."""

from __future__ import annotations

import json
import os
import sys

import numpy as np
import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
if ROOT not in sys.path:
    sys.path.insert(0, ROOT)

from benchmarks import f3_mechanism as FM
from benchmarks import seed_snap_dev as SS


def _row(n=100):
    """A weak peak at sample 50 and a strong one at 54 (Gaussians, 1.2 samples)."""
    t = np.arange(n, dtype=float)
    return 0.6 * np.exp(-((t - 50) ** 2) / 2.88) + np.exp(-((t - 54) ** 2) / 2.88)


def test_nearest_extremum_takes_the_nearer_lobe_not_the_higher():
    row = _row()
    assert SS.nearest_extremum(row, 51.5, 1.0) == pytest.approx(50.0, abs=0.1)
    assert SS.nearest_extremum(row, 53.0, 1.0) == pytest.approx(54.0, abs=0.1)
    # troughs: the minimum between the lobes
    mid = SS.nearest_extremum(row, 52.0, -1.0)
    assert 51.0 < mid < 53.0 and row[round(mid)] < row[50]
    # none within reach: the sample as given
    assert SS.nearest_extremum(np.arange(100.0), 40.3, 1.0) == 40.3


def test_seed_snap_context_changes_only_the_seed_and_restores():
    import xarray as xr

    import horizon
    import horizon.surface as S
    import horizon.trace as T

    # (xline, twt) as the benchmark passes it: 40 identical traces, 4 ms
    sec = xr.DataArray(np.tile(_row(), (40, 1)), dims=("xline", "twt"),
                       coords={"xline": np.arange(1000, 1040), "twt": np.arange(100) * 4.0})
    p = horizon.TraceParams.seismic(event="peak")
    seed = {"xline": 1020, "twt": 51.5 * 4.0}
    orig = (T._seed_reference, T._snap_event, S._snap_event)

    def seed_y(c):
        return json.loads(c.to_dataset().attrs["seed_index"])[1]

    y_high = seed_y(horizon.trace_curve(sec, seed, params=p))
    with SS.seed_snap("nearest"):
        y_near = seed_y(horizon.trace_curve(sec, seed, params=p))
    # the tracer's own snap takes the highest value within +-2 (the strong lobe's
    # flank at the reach), the nearest placement the weak lobe's peak
    assert y_high == pytest.approx(53.5, abs=0.05)
    assert y_near == pytest.approx(50.0, abs=0.1)
    assert (T._seed_reference, T._snap_event, S._snap_event) == orig


def test_f3_peaks_are_the_spline_maxima():
    t = np.arange(60, dtype=float)
    row = np.cos(2 * np.pi * (t - 20.3) / 8.0)
    pk = FM.peaks(row, 15.0, 33.0)
    assert [round(p, 1) for p, _ in pk] == [20.3, 28.3]
    assert FM.nearest(pk, 25.0) == pytest.approx(28.3, abs=0.05)
    assert np.isnan(FM.nearest([], 3.0))


def test_edge_snap_moves_only_a_seed_on_the_reach_edge():
    import horizon
    from horizon.tracing.march import _snap_event

    row = _row()
    p = horizon.TraceParams.seismic(event="peak")
    # the strong lobe's flank is highest at the edge of +-2 from 51.5: the weak peak
    # inside the reach is taken instead
    assert _snap_event(row, 51.5, p) == pytest.approx(53.5, abs=0.01)
    assert SS.edge_snap(row, 51.5, p, _snap_event) == pytest.approx(50.0, abs=0.1)
    # an interior highest value is left as the tracer's snap has it
    s = _snap_event(row, 49.5, p)
    assert abs(s - 49.5) < 1.5 and SS.edge_snap(row, 49.5, p, _snap_event) == s
    # a flank with no extremum inside: the edge stays
    ramp = np.arange(100.0)
    assert SS.edge_snap(ramp, 40.0, p, _snap_event) == _snap_event(ramp, 40.0, p)
