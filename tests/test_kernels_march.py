"""The march's shared pieces (taps, levels, reference update, truncation, optimiser
steps) against plain NumPy."""

import numpy as np
import pytest

from horizon import reference as R
from horizon.kernels import codes as C
from horizon.kernels import levels as L
from horizon.kernels.bspline import taps
from horizon.kernels.curve import truncate_curve
from horizon.kernels.optimize import CURVE_MOMENTS, descent_step, lr_at


@pytest.mark.parametrize("omega", [0, 1, 2, 3])
def test_taps_are_the_bspline_weights(omega):
    for x in np.random.default_rng(omega).uniform(-2, 30, 100):
        j0, *wd = taps(x, omega)
        w, d = np.array(wd[:4]), np.array(wd[4:])
        js = j0 + np.arange(4)
        np.testing.assert_allclose(w, R.bspline(x - js, omega) * (np.arange(4) <= omega),
                                   atol=1e-14)
        if omega >= 2:
            np.testing.assert_allclose(d, R.bspline_derivative(x - js, omega)
                                       * (np.arange(4) <= omega), atol=1e-14)


def test_update_reference_equals_numpy():
    rng = np.random.default_rng(1)
    V = rng.standard_normal((5, 9))
    ref = rng.standard_normal(9)
    ref /= np.linalg.norm(ref)
    want = 0.9 * ref + 0.1 * V[3] / np.sqrt(V[3] @ V[3] + 1e-12)
    want /= np.sqrt(want @ want + 1e-12)
    got = ref.copy()
    L.update_reference(got, V, 3, 0.1)
    np.testing.assert_allclose(got, want, rtol=1e-13)


def test_levels_threshold_and_stop():
    level, dev = L.level_update(0.9, 0.05, 0.5)
    assert level == pytest.approx(0.86) and dev == pytest.approx(0.085)
    assert L.low_mark(0.9, 0.1, 0.25) == pytest.approx(0.5)  # 4 dev beats the drop
    snb, san = np.array([1.0, 0.8, 0.6]), np.array([1.0, 0.4, 0.2])
    assert L.mean_quality(snb, san, 2, 1.0, 0.5) == pytest.approx(np.mean([0.6, 0.4]))
    assert L.count_fails(2, 0.1, 0.8, False, False) == 3  # dissimilarity 0.9 > 0.8
    assert L.count_fails(2, 0.5, 0.8, False, False) == 0
    assert L.count_fails(2, 0.5, 0.8, True, False) == 3  # coasted: fails anyway
    assert L.count_fails(2, 0.1, 0.8, True, True) == 0  # a restart is excused
    assert L.next_stop(C.STOP_EDGE, 0, 3, 4) == C.STOP_EDGE
    assert L.next_stop(C.STOP_RUNNING, 3, 3, 4) == C.STOP_THRESHOLD
    assert L.next_stop(C.STOP_RUNNING, 0, 3, 0) == C.STOP_DIVERGED
    assert L.next_stop(C.STOP_RUNNING, 0, 3, 4) == C.STOP_RUNNING
    assert L.segment_room(9, 1, 10, 100, 0, 4) == (C.STOP_END, 0)
    assert L.segment_room(3, 1, 10, 5, 3, 4) == (C.STOP_RUNNING, 2)  # max_steps left
    assert L.segment_room(3, -1, 10, 50, 0, 4) == (C.STOP_RUNNING, 3)


def test_end_slope_is_the_polynomial_derivative():
    coef = np.array([0.7, -0.3, 0.2])
    dt, keep = 4, 3
    # y(s) = sum_n coef[n-1] (s / dt)**n
    p = np.polynomial.Polynomial(np.concatenate([[0.0], coef / dt ** np.arange(1, 4)]))
    d1, d2 = L.end_slope(coef, keep, dt)
    assert d1 == pytest.approx(p.deriv()(keep)) and d2 == pytest.approx(p.deriv(2)(keep))


def test_truncate_curve_stops_at_edges_and_invalid_samples():
    valid = np.ones((20, 30), np.uint8)
    valid[6, 14] = 0
    ys = np.array([10.0, 11.0, 12.0, 13.0, 14.0])
    assert truncate_curve(valid, ys, 0, 1, 4, 2) == (4, C.STOP_RUNNING)
    assert truncate_curve(valid, ys, 2, 1, 4, 2) == (3, C.STOP_INVALID)  # row 6 near 14
    assert truncate_curve(valid, ys + 16.5, 0, 1, 4, 2) == (2, C.STOP_EDGE)  # 29.5 > 29
    bad = ys.copy()
    bad[2] = np.nan
    assert truncate_curve(valid, bad, 0, 1, 4, 2) == (1, C.STOP_DIVERGED)


@pytest.mark.parametrize("optimizer", [C.OPT_ADAM, C.OPT_RMSPROP])
def test_descent_step_equals_numpy(optimizer):
    rng = np.random.default_rng(optimizer)
    coef = rng.standard_normal(3)
    m, v = np.zeros(3), np.zeros(3)
    mm, vv, want = m.copy(), v.copy(), coef.copy()
    for e in range(4):
        g = rng.standard_normal(3)
        rate = lr_at(0.2, C.SCHED_COSINE, 0.95, e, 4)
        assert rate == pytest.approx(0.2 * (0.55 + 0.45 * np.cos(np.pi * e / 4)))
        big = descent_step(optimizer, m, v, 0, coef, g, rate, e, CURVE_MOMENTS)
        if optimizer == C.OPT_ADAM:
            mm = 0.9 * mm + 0.1 * g
            vv = 0.999 * vv + 0.001 * g * g
            step = rate * (mm / (1 - 0.9 ** (e + 1))) / (np.sqrt(vv / (1 - 0.999 ** (e + 1)))
                                                        + 1e-8)
        else:
            vv = 0.99 * vv + 0.01 * g * g
            step = rate * g / (np.sqrt(vv) + 1e-8)
        want = want - step
        np.testing.assert_allclose(coef, want, rtol=1e-12)
        assert big == pytest.approx(np.abs(step).max(), rel=1e-12)
