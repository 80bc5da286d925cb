"""Hand-made cases for horizon.metrics (Eqs. 21-23 and P1)."""

import math

import numpy as np
import pytest

from horizon.errors import DataError
from horizon.metrics import CurveMetrics, curve_metrics, summarize, track_metrics

T = np.arange(100)
Y = 20.0 + 0.3 * T + 5.0 * np.sin(T / 15.0)


def test_constant_offset():
    m = curve_metrics(T, Y, T, Y + 0.5)
    assert isinstance(m, CurveMetrics)
    assert m.L == 1.0 and m.n_true == 100 and m.n_matched == 100
    assert m.D == pytest.approx(0.5)
    assert m.V == pytest.approx(0.0, abs=1e-12)
    assert m.P1 == 1.0
    assert curve_metrics(T, Y, T, Y - 0.5, tol=0.4).P1 == 0.0
    assert curve_metrics(T, Y, T, Y - 0.5, tol=0.4).D == pytest.approx(0.5)


def test_exact_is_perfect():
    m = curve_metrics(T, Y, T, Y)
    assert (m.L, m.D, m.P1) == (1.0, 0.0, 1.0)
    assert m.V == pytest.approx(0.0, abs=1e-12)


def test_half_covered():
    m = curve_metrics(T, Y, T[:50], Y[:50])
    assert m.L == 0.5 and m.n_matched == 50
    assert m.D == pytest.approx(0.0)
    assert m.P1 == 0.5


def test_estimate_beyond_truth_and_unordered():
    te = np.arange(-20, 130)[::-1]
    ye = 20.0 + 0.3 * te + 5.0 * np.sin(te / 15.0) + 0.25
    m = curve_metrics(T, Y, te, ye)
    assert m.L == 1.0 and m.n_true == 100
    assert m.D == pytest.approx(0.25)
    # one-sided differences at the truth's ends vs central ones on the longer estimate
    # differ by O(h^2 y''') on this curved truth: small but not zero
    assert m.V == pytest.approx(0.0, abs=1e-3)
    lin = curve_metrics(T, 0.3 * T, te, 0.3 * te + 0.25)
    assert lin.V == pytest.approx(0.0, abs=1e-12)


def test_slope_difference():
    y_true = 0.3 * T
    m = curve_metrics(T, y_true, T, 0.5 * T + 1.0)
    assert m.V == pytest.approx(0.2)
    assert m.D == pytest.approx(np.mean(np.abs(0.2 * T + 1.0)))


def test_nan_handling():
    ye = Y.copy()
    ye[10:30] = np.nan  # 20 positions not traced
    m = curve_metrics(T, Y, T, ye + 0.1)
    assert m.L == pytest.approx(0.8)
    assert m.n_matched == 80
    assert m.D == pytest.approx(0.1)
    assert m.P1 == pytest.approx(0.8)
    # slopes are per contiguous run, so a gap does not create a fake slope error (only
    # the one-sided stencils at the gap's edges differ slightly on this curved truth)
    assert m.V == pytest.approx(0.0, abs=1e-3)
    assert all(math.isfinite(v) for v in (m.L, m.D, m.V, m.P1))


def test_gap_does_not_bridge():
    # a gap followed by a jump of the estimate: without per-run gradients the slope
    # across the gap would be huge; with runs it is exactly the within-run slope.
    yt = 0.3 * T
    ye = yt.copy()
    ye[50:] += 3.0
    ye[49] = np.nan
    m = curve_metrics(T, yt, T, ye)
    assert m.V == pytest.approx(0.0, abs=1e-12)


def test_isolated_points_have_no_slope():
    ye = np.full_like(Y, np.nan)
    ye[::2] = Y[::2] + 0.2  # isolated samples only
    m = curve_metrics(T, Y, T, ye)
    assert m.L == 0.5
    assert m.D == pytest.approx(0.2)
    assert math.isnan(m.V)


def test_empty_intersection():
    m = curve_metrics(T, Y, np.arange(200, 210), np.zeros(10))
    assert m.L == 0.0 and m.P1 == 0.0 and m.n_matched == 0
    assert math.isnan(m.D) and math.isnan(m.V)
    m = curve_metrics(T, Y, [], [])
    assert m.L == 0.0 and math.isnan(m.D)
    m = curve_metrics(T, Y, T, np.full(100, np.nan))
    assert m.L == 0.0 and math.isnan(m.V)


def test_truth_nan_dropped():
    yt = Y.copy()
    yt[:10] = np.nan
    m = curve_metrics(T, yt, T, Y)
    assert m.n_true == 90 and m.L == 1.0


def test_bad_inputs():
    with pytest.raises(DataError):
        curve_metrics(T + 0.5, Y, T, Y)
    with pytest.raises(DataError):
        curve_metrics(T, Y, np.r_[T, 5], np.r_[Y, 1.0])
    with pytest.raises(DataError):
        curve_metrics(T, Y[:-1], T, Y)
    with pytest.raises(ValueError):  # DataError is a ValueError
        curve_metrics(T, np.full(100, np.nan), T, Y)


def test_as_dict():
    d = curve_metrics(T, Y, T, Y + 0.5).as_dict()
    assert set(d) == {"L", "D", "V", "P1", "n_true", "n_matched"}


def test_track_offset_vector():
    yx = np.column_stack([10 + np.cos(T / 7.0), 12 + np.sin(T / 5.0)])
    off = np.array([3.0, 4.0])
    m = track_metrics(np.column_stack([T, yx]), T, yx + off, tol=1.0)
    assert m.D == pytest.approx(5.0)
    assert m.V == pytest.approx(0.0, abs=1e-12)
    assert m.P1 == 0.0 and m.L == 1.0
    # tuple form for the truth, (M, 3) form for the estimate
    m2 = track_metrics((T, yx), np.column_stack([T, yx + off]), tol=5.5)
    assert m2.D == pytest.approx(5.0) and m2.P1 == 1.0


def test_track_velocity_and_nan():
    yx = np.column_stack([0.5 * T, -0.25 * T])
    est = np.column_stack([0.5 * T + 0.3 * T, -0.25 * T + 0.4 * T])  # velocity error (0.3, 0.4)
    m = track_metrics((T, yx), T, est)
    assert m.V == pytest.approx(0.5)
    est2 = yx.copy()
    est2[60:, 1] = np.nan  # a row with any NaN is untraced
    m2 = track_metrics((T, yx), T, est2)
    assert m2.L == pytest.approx(0.6) and m2.D == pytest.approx(0.0)
    assert m2.P1 == pytest.approx(0.6)


def test_summarize():
    a = curve_metrics(T, Y, T, Y + 0.5)
    b = curve_metrics(T, Y, T[:50], Y[:50] + 1.5)
    c = curve_metrics(T, Y, [], [])
    s = summarize([a, b, c])
    assert s.L == pytest.approx((1.0 + 0.5 + 0.0) / 3)
    assert s.D == pytest.approx((0.5 + 1.5) / 2)  # NaN of c ignored
    assert s.P1 == pytest.approx((1.0 + 0.0 + 0.0) / 3)
    assert s.n_true == 300 and s.n_matched == 150
    assert math.isnan(summarize([c]).D)
    with pytest.raises(DataError):
        summarize([])
