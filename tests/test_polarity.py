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


# --- surfaces: the same rule on the inline and crossline sections through the seed ---

def _noisy_volume_seed():
    """A horizon.synthetic volume at noise 0.5 and a seed on reflector 0 whose noisy
    sample has the other sign than the reflector -> (data, truth, polarity, seed)."""
    from horizon.synthetic import seismic_volume

    v = seismic_volume(32, 32, 120, n_reflectors=2, noise=0.5, seed=1)
    h = v.horizons[0]
    return v.data, h, int(v.polarity[0]), (9, 6, float(h[9, 6]))


def test_surface_wrong_sign_at_the_seed_follows_the_stacked_event():
    from horizon.tracing.seeds import volume_polarity

    data, truth, pol, (i, j, s) = _noisy_volume_seed()
    # the premise: the seed's one sample says the other polarity, the stack the right one
    assert np.sign(data[i, j, round(s)]) == -pol
    assert np.sign(volume_polarity(data[i - 3:i + 4, j - 3:j + 4], 3, 3, s)) == pol
    want = "peak" if pol > 0 else "trough"
    # the placed seed's decision (seed_stack > 0) and the tracer's own
    placed = horizon.trace_surface(data, (i, j, s), workers=1, seed_stack=2)
    assert placed.params.event == want
    srf = horizon.trace_surface(data, (i, j, s), workers=1)
    assert srf.params.event == want
    # the same surface as when told the polarity, and on the reflector
    told = horizon.trace_surface(data, (i, j, s), workers=1, event=want)
    np.testing.assert_array_equal(srf.sample_index, told.sample_index)
    ok = np.isfinite(truth)
    assert np.mean(np.abs(srf.sample_index - truth)[ok] <= 1.0) > 0.7
    # the polarity matters here: the seed sample's one follows another event
    other = horizon.trace_surface(data, (i, j, s), workers=1,
                                  event="trough" if pol > 0 else "peak")
    assert np.mean(np.abs(other.sample_index - truth)[ok] <= 1.0) < 0.1


def test_volume_polarity_is_the_pooled_average_on_a_flat_event():
    from horizon.tracing.seeds import volume_polarity

    rng = np.random.default_rng(3)
    blk = np.zeros((7, 7, 60))
    blk[:, :, 30] = 1.0 + 0.1 * rng.standard_normal((7, 7))
    blk[:, :, 29] = blk[:, :, 31] = -0.5  # flat: the dip is 0, the path stays on 30
    blk[:, :, :10] = 0.3 * rng.standard_normal((7, 7, 10))  # live traces elsewhere too
    got = volume_polarity(blk, 3, 3, 30.0)
    # the inline (i = 0..6 at j = 3) and the crossline (j = 0..6 at i = 3), seed in both
    want = (blk[:, 3, 30].sum() + blk[3, :, 30].sum()) / 14
    assert np.isclose(got, want, atol=1e-9)


def test_polarity_at_an_edge_or_without_neighbours_falls_back_to_the_seed_sample():
    from horizon.tracing.seeds import auto_event, volume_polarity

    blk = np.zeros((4, 4, 40))  # the seed at a corner of the volume: (0, 0)
    blk[0, 0, 20], blk[0, 0, 5] = -0.7, 0.2
    blk[1:, :, :] = np.nan  # no data on the other traces
    blk[0, 1:, :] = 0.0  # dead traces
    # the stack holds the seed trace alone: its own sample
    assert np.isclose(volume_polarity(blk, 0, 0, 20.0), -0.7)
    assert auto_event(-0.7, volume_polarity(blk, 0, 0, 20.0)) == "trough"
    # nothing usable (the seed trace dead too): the seed's own value decides
    assert volume_polarity(np.zeros((3, 3, 40)), 1, 1, 20.0) == 0.0
    assert auto_event(0.4, 0.0) == "peak" and auto_event(-0.4, 0.0) == "trough"
    # and a stack that disagrees with the seed's value wins
    assert auto_event(0.4, -0.1) == "trough"
