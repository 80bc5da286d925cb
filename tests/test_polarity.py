"""``event="auto"`` decides the polarity from the event stacked along the reflector, not
from the seed's one (noisy) sample."""

import numpy as np

import horizon
from horizon import TraceParams
from horizon.synthetic import seismic_section
from horizon.trace import _stacked_polarity


def _noisy_seed(seed=1, r=0, t=66):
    """A horizon.synthetic layered section at noise 0.5 (no dip smoothing there: the
    noise test of the seed stays below its threshold) and a seed on reflector ``r`` at
    trace ``t`` whose noisy sample has the other sign than the reflector, which is
    clear on the neighbouring traces -> (data, truth row, polarity, t)."""
    sec = seismic_section(160, 251, n_reflectors=4, noise=0.5, seed=seed,
                          reflectivity="layered")
    return sec.data, sec.horizons[r], int(sec.polarity[r]), t


def test_wrong_sign_at_the_seed_follows_the_event_along_the_reflector():
    data, truth, pol, t = _noisy_seed()
    y = float(truth[t])
    # the premise: the seed's (noisy) sample alone says the other polarity
    assert np.sign(np.interp(y, np.arange(data.shape[1]), data[t])) == -pol
    want = "peak" if pol > 0 else "trough"
    c = horizon.trace_curve(data.T, (y, t), params=TraceParams.seismic())
    assert c.params.event == want
    # the seed sample disagreed with the stack: the evidence was split, and said so
    assert c.info["polarity_doubt"]
    est = np.full(truth.shape, np.nan)
    est[c.along] = c.across
    told = horizon.trace_curve(data.T, (y, t), params=TraceParams.seismic(event=want))
    est_told = np.full(truth.shape, np.nan)
    est_told[told.along] = told.across
    # the same path as when told the polarity
    np.testing.assert_allclose(est, est_told, atol=1e-9)
    assert np.mean(np.abs(est - truth) <= 1.0) > 0.5
    # and the polarity matters here: the seed sample's one is followed off the reflector
    other = horizon.trace_curve(data.T, (y, t), params=TraceParams.seismic(
        event="trough" if pol > 0 else "peak"))
    est_other = np.full(truth.shape, np.nan)
    est_other[other.along] = other.across
    assert np.mean(np.abs(est_other - truth) <= 1.0) < 0.2


def test_explicit_event_is_kept():
    data, truth, pol, t = _noisy_seed()
    other = "trough" if pol > 0 else "peak"
    c = horizon.trace_curve(data.T, (float(truth[t]), t),
                            params=TraceParams.seismic(event=other))
    assert c.params.event == other


def test_stacked_polarity_matches_a_plain_average_on_a_flat_and_a_dipping_event():
    z = np.arange(80, dtype=float)
    for dip in (0.0, 0.5):
        wav = np.exp(-(np.arange(-6, 7) / 3.0) ** 2)
        data = np.array([np.interp(z - dip * (t - 20), 40 + np.arange(-6, 7), wav,
                                   left=0.0, right=0.0) for t in range(41)])
        valid = np.ones(data.shape, bool)
        got = _stacked_polarity(data, valid, 20, 40.0, half=3, reach=2)
        # every trace along the dip holds the same samples of ``wav`` around the path
        want = wav[6 - 2:6 + 3]
        assert np.isclose(got, want[np.argmax(np.abs(want))], atol=0.05)
        # the stack is an average: one trace's sign flipped does not change the answer
        data[20] = -data[20]
        assert np.sign(_stacked_polarity(data, valid, 20, 40.0, half=3, reach=2)) > 0
