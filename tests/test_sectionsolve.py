"""The section-wide horizon solve (horizon.sectionsolve) against its NumPy twin, its
least squares against a dense solve, and what it recovers on small faulted sections."""

import numpy as np
import pytest

from horizon import _kernels_sectionsolve as KS
from horizon import sectionsolve as SS
from horizon.reference.sectionsolve import pair_scores_ref
from horizon.synthetic import seismic_section


def faulted(throw, x0=60, n_traces=130, seed=0, noise=0.05):
    """A horizon.synthetic section thrown by ``throw`` samples from trace ``x0`` on (a
    vertical, sharp fault); -> (data (traces, samples), truth (reflectors, traces))."""
    sec = seismic_section(n_traces, 301, shape="dipping", dip=0.1, seed=seed, noise=0.0)
    z = np.arange(301, dtype=float)
    step = (np.arange(n_traces) >= x0).astype(float)
    data = np.array([np.interp(z - throw * s, z, tr, left=0.0, right=0.0)
                     for tr, s in zip(sec.clean, step)])
    rng = np.random.default_rng(seed + 3)
    data = data + noise * np.abs(sec.clean).max() * rng.standard_normal(data.shape)
    data /= np.abs(data).max()
    return data, sec.horizons + throw * step[None, :]


@pytest.mark.parametrize("step", [1, 2])
def test_pair_scores_matches_reference(step):
    rng = np.random.default_rng(1)
    data = rng.standard_normal((12, 90))
    valid = np.ones(data.shape, np.uint8)
    valid[3, 40:44] = 0
    ta = np.array([0, 3, 5, 11], np.int64)
    tb = np.array([2, 7, 5, 1], np.int64)
    ya = np.array([30.0, 45.3, 12.0, 60.7])
    yb = np.array([33.5, 44.0, 98.0, 58.2])
    halves = np.array([6, 10], np.int64)
    out = np.empty((4, 2 * 5 + 1))
    KS.pair_scores(data, valid, ta, ya, tb, yb, halves, 5, step, out)
    ref = pair_scores_ref(data, valid, ta, ya, tb, yb, halves, 5, step)
    assert np.array_equal(np.isnan(out), np.isnan(ref))
    assert np.allclose(out[np.isfinite(ref)], ref[np.isfinite(ref)], atol=1e-10)
    # a window off the trace leaves NaN, not a number
    assert np.isnan(out[2]).any()



@pytest.mark.parametrize("step", [1, 2, 3])
def test_pair_scores_repeated_trace_a_matches_reference(step):
    # consecutive pairs from the same trace a and position reuse its window: a pair
    # whose trace-b window has a gap inside (the one-lag path, which must see trace a's
    # invalid samples as such) between two that do not, and trace a with a gap inside
    rng = np.random.default_rng(7)
    data = rng.standard_normal((8, 120))
    valid = np.ones(data.shape, np.uint8)
    valid[2, 50:53] = 0  # inside trace b's window of the second pair
    valid[6, 58:60] = 0  # inside trace a's window of the last pairs
    ta = np.array([4, 4, 4, 4, 1, 6, 6], np.int64)
    ya = np.array([60.2, 60.2, 60.2, 60.2, 40.0, 55.5, 55.5])
    tb = np.array([3, 2, 5, 0, 7, 1, 3], np.int64)
    yb = np.array([62.0, 55.4, 58.9, 100.5, 42.0, 57.0, 53.1])
    halves = np.array([8, 12], np.int64)
    out = np.empty((ta.size, 2 * 7 + 1))
    KS.pair_scores(data, valid, ta, ya, tb, yb, halves, 7, step, out)
    ref = pair_scores_ref(data, valid, ta, ya, tb, yb, halves, 7, step)
    assert np.isfinite(ref[[0, 1, 2, 4, 5, 6]]).any(axis=1).all()
    assert np.array_equal(np.isnan(out), np.isnan(ref))
    fin = np.isfinite(ref)
    assert np.allclose(out[fin], ref[fin], atol=1e-10)
    # one call per pair: the same numbers, bit for bit
    for i in range(ta.size):
        one = np.empty((1, out.shape[1]))
        KS.pair_scores(data, valid, ta[i: i + 1], ya[i: i + 1], tb[i: i + 1],
                       yb[i: i + 1], halves, 7, step, one)
        assert np.array_equal(one[0], out[i], equal_nan=True)


def test_pair_scores_edge_gaps_match_reference():
    # windows whose gaps are only at their ends take the all-lags path: the same values
    rng = np.random.default_rng(4)
    data = np.cumsum(rng.standard_normal((6, 200)), axis=1)
    valid = np.ones(data.shape, np.uint8)
    ta = np.array([0, 1, 4, 2, 3], np.int64)
    tb = np.array([3, 5, 2, 1, 0], np.int64)
    ya = np.array([100.0, 90.4, 120.0, 20.3, 185.0])
    yb = np.array([97.2, 101.0, 110.6, 25.0, 170.2])
    halves = np.array([8, 15, 30], np.int64)
    out = np.empty((5, 2 * 12 + 1))
    KS.pair_scores(data, valid, ta, ya, tb, yb, halves, 12, 1, out)
    ref = pair_scores_ref(data, valid, ta, ya, tb, yb, halves, 12, 1)
    assert np.isfinite(ref[:3]).all()
    # the last two pairs' windows run off the trace (gaps at the ends only)
    assert np.array_equal(np.isnan(out), np.isnan(ref))
    fin = np.isfinite(ref)
    assert np.allclose(out[fin], ref[fin], atol=1e-9)


def test_pair_best_lags():
    s = np.array([[0.1, 0.9, 0.2, 0.3, 0.8, 0.1, 0.0],
                  [np.nan] * 7])
    lag, s1, s2 = SS.pair_best(s, 3)
    assert lag[0] == -2 and s1[0] == 0.9 and s2[0] == 0.8
    assert np.isnan(s1[1])


def test_irls_is_least_squares_without_outliers(monkeypatch):
    # with a Huber threshold above every residual, IRLS is weighted least squares: the
    # banded normal equations against a dense solve of the same system
    monkeypatch.setattr(SS, "HUBER", 1e9)
    rng = np.random.default_rng(2)
    n = 15
    ia = np.r_[np.arange(n - 1), np.arange(n - 3), np.full(4, -1)]
    ib = np.r_[np.arange(1, n), np.arange(3, n), np.array([2, 5, 9, 14])]
    rhs = rng.normal(0, 2, ia.size)
    w = rng.uniform(0.2, 1.0, ia.size)
    z, _r = SS._irls(ia, ib, rhs, w, n, 4, 7.0, 3)
    A = np.zeros((ia.size, n))
    A[np.arange(ia.size), ib] = 1.0
    two = ia >= 0
    A[np.flatnonzero(two), ia[two]] = -1.0
    keep = np.arange(n) != 4
    b = rhs - A[:, 4] * 7.0
    sw = np.sqrt(w)
    zf, *_ = np.linalg.lstsq(A[:, keep] * sw[:, None], b * sw, rcond=None)
    assert z[4] == pytest.approx(7.0, abs=1e-4)
    assert np.allclose(z[keep], zf, atol=1e-3)


@pytest.mark.parametrize("throw", [12, -20, 31])
def test_solve_crosses_a_fault_from_a_wrong_path(throw):
    data, truth = faulted(throw)
    valid = np.ones(data.shape, np.uint8)
    r = 3
    t_seed = 20
    h = truth[r]
    # the march's typical failure: past the fault it stays at the footwall's level
    z0 = np.where(np.arange(h.size) >= 60, h - throw, h)
    sol = SS.solve_section(data, valid, t_seed, float(h[t_seed]), z0, 0, h.size - 1, 40)
    err = np.abs(sol.z - h)
    far = np.arange(h.size) >= 66
    assert np.mean(err[far] <= 1.0) >= 0.9
    assert np.mean(err[np.arange(h.size) < 55] <= 1.0) >= 0.95
    # the votes of the pairs and the seed prefer the right far side to the wrong one
    t = np.arange(66, 90)
    assert sol.votes(t, h[t]) > sol.votes(t, h[t] - throw) + 0.3


def test_solve_keeps_a_right_path_on_an_unfaulted_section():
    data, truth = faulted(0)
    valid = np.ones(data.shape, np.uint8)
    h = truth[2]
    sol = SS.solve_section(data, valid, 64, float(h[64]), h.copy(), 0, h.size - 1, 40)
    assert np.mean(np.abs(sol.z - h) <= 1.0) >= 0.97
    assert sol.z[64 - sol.lo] == pytest.approx(h[64], abs=1e-3)
