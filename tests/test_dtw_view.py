"""The warping view of the fault consensus: kernel against its NumPy twin, a shift that
varies with depth, the vote of many pairs, and a faulted section."""

import numpy as np
import pytest

from horizon import _kernels_dtw as KD
from horizon import faults_dtw as FD
from horizon.reference.dtw import dtw_through_ref, pair_warp_scores_ref


@pytest.mark.parametrize("k", [1, 2, 3])
def test_pair_warp_scores_match_reference(k):
    rng = np.random.default_rng(10 + k)
    d = rng.standard_normal((14, 90))
    v = np.ones(d.shape, np.uint8)
    v[5, 30:36] = 0  # a gap in one far trace
    near_t, near_y = np.array([0, 2, 3]), np.array([44.0, 41.3, 46.0])
    far_t, far_y = np.array([5, 9, 13]), np.array([40.5, 47.0, 8.0])  # the last near the top
    halves, L = np.array([6, 11]), 7
    out = np.empty((3, 3, 2 * L + 1))
    KD.pair_warp_scores(d, v, near_t, near_y, far_t, far_y, halves, L, k, out)
    ref = pair_warp_scores_ref(d, v, near_t, near_y, far_t, far_y, halves, L, k)
    np.testing.assert_array_equal(np.isnan(out), np.isnan(ref))
    np.testing.assert_allclose(out, ref, atol=1e-10, equal_nan=True)
    assert np.isfinite(out).any()


def _wavelet_trace(rng, n):
    return np.convolve(rng.standard_normal(n), np.hanning(5), "same")


def test_warping_recovers_a_shift_that_varies_with_depth():
    # far trace = near trace shifted by 14 samples at the top, ramping to 6 at the bottom
    # (slope 1/10 < strain 1/2): the event in the middle lands 9 below; a rigid lag cannot
    # fit the whole window, the warping follows it
    rng = np.random.default_rng(3)
    n = 260
    src = _wavelet_trace(rng, n)
    y0, half, L = 130.0, 40, 20
    z = np.arange(n, dtype=float)
    shift = 10.0 - (z - y0) / 10.0  # 14 at z = 90, 10 at 130, 6 at 170
    far = np.interp(z - shift, z, src)
    data = np.vstack([src, far])
    valid = np.ones(data.shape, np.uint8)
    out = np.empty((1, 1, 2 * L + 1))
    KD.pair_warp_scores(data, valid, np.array([0]), np.array([y0]), np.array([1]),
                        np.array([y0]), np.array([half]), L, 2, out)
    lags, marg = FD.pair_shifts(out, L)
    # the event (source sample y0) shows on the far trace where z - shift(z) = y0
    want = np.interp(y0, z - shift, z) - y0  # 9.09
    assert abs(lags[0, 0] - want) <= 0.5
    assert marg[0, 0] > 0.05
    # the plain-NumPy twin agrees on the score curve
    wa = data[0, int(y0) - half: int(y0) + half + 1]
    wb = data[1, int(y0) - half - L: int(y0) + half + L + 1]
    np.testing.assert_allclose(out[0, 0], dtw_through_ref(wa, wb, half, 2, L), atol=1e-10)


def test_vote_of_many_pairs_outweighs_wrong_ones():
    # 6 pairs say 12 with clear margins, 3 say -7 (one cycle off) with small ones
    lags = np.array([[12, 12, 12, -7, 13, 12, -7, 11, -7]], float)
    marg = np.array([[0.3, 0.2, 0.3, 0.05, 0.2, 0.1, 0.05, 0.2, 0.05]])
    _score, L1, L2, m = FD.vote(lags, marg, np.ones((1, 9)), 20)
    assert abs(L1 - 12) <= 1
    assert abs(L2 - (-7)) <= 1
    assert 0.5 < m <= 1.0
    # the same split evenly: no margin
    lags = np.array([[12, 12, -7, -7]], float)
    marg = np.full((1, 4), 0.2)
    _s, _L1, _L2, m = FD.vote(lags, marg, np.ones((1, 4)), 20)
    assert m == pytest.approx(0.0)


def _rd15_section():
    """A layered horizon.synthetic section with a damaged reverse fault (throw 15,
    plane dipping -0.8 traces per sample, zone 6 traces, wavelet changing by 25 % along
    the line): the recipe RD15 of benchmarks/realistic_dev.py, realisation 0 of seed 0,
    drawn here the same way."""
    import zlib

    from horizon.synthetic import Fault, seismic_section

    rng = np.random.default_rng([0, zlib.crc32(b"RD15/0")])
    rng.permutation(1)
    pos = float(rng.uniform(0.3 * 240, 0.7 * 240))
    fault = Fault(15.0, kind="reverse", dip=-0.8, width=6.0, position=pos, growth=0.0,
                  damage=0.7)
    shape = str(rng.choice(("dipping", "folded", "sinusoidal")))
    return seismic_section(240, 301, shape=shape, n_reflectors=4, noise=0.2, seed=rng,
                           reflectivity="layered", faults=[fault], frequency_change=0.25)


def test_section_across_a_dipping_damaged_fault():
    # the tall-window NCC consensus alone follows the wrong reflector past this fault
    # (P1 0.42 without the warping view); with it the tracer crosses right
    import horizon

    sec = _rd15_section()
    truth = sec.horizons[3]
    j = 166
    assert FD.USE != "off"
    c = horizon.trace_curve(sec.to_dataarray(), {"xline": 1000 + j, "twt": 4.0 * truth[j]})
    ds = c.to_dataset()
    est = np.full(truth.size, np.nan)
    est[ds["along_index"].values.astype(int)] = ds["across_index"].values
    ok = np.isfinite(truth)
    p1 = float(np.mean(np.abs(est[ok] - truth[ok]) <= 1.0))
    assert p1 >= 0.85, p1


def test_consensus_crosses_with_the_warping_view():
    # the case of tests/test_faults_global.py: a fault of 30 samples over a 3-trace zone,
    # seeded on the thrown block; the march goes back across it on the wrong reflector,
    # and with the warping view the consensus itself retraces the far side right
    from test_faults import faulted

    import horizon
    from horizon import TraceParams

    data, truth, _pol = faulted(-30, 3, seed=0, noise=0.1)
    c = horizon.trace_curve(data.T, (truth[3, 90], 90), params=TraceParams.seismic())
    est = np.full(truth.shape[1], np.nan)
    est[c.along] = c.across
    outside = np.abs(np.arange(truth.shape[1]) - 46) > 4
    assert np.mean(np.abs(est - truth[3])[outside] <= 1.0) >= 0.95
    j = [j for j in c.fault_jumps if "warp_throw" in j.info and j.retraced]
    assert j, "the consensus did not retrace with the warping view"
    assert abs(abs(j[0].info["warp_throw"]) - 30) <= 2
    assert abs(abs(j[0].throw) - 30) <= 1.5
