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


# --- surfaces: a polarity the stack chose against the seed sample is flagged ---------

def _spiked_volume():
    """A clean horizon.synthetic volume (noise 0.05) and a seed on reflector 0 whose one
    sample a noise spike flips to the other sign (and doubles), while its neighbours
    keep the reflector's polarity clear -> (clean, spiked, polarity, seed)."""
    from horizon.synthetic import seismic_volume

    v = seismic_volume(32, 32, 120, n_reflectors=2, noise=0.05, seed=1)
    i, j = 9, 6
    s = float(v.horizons[0, i, j])
    spiked = v.data.copy()
    spiked[i, j, round(s)] *= -2.0
    return v.data, spiked, int(v.polarity[0]), (i, j, s)


def _doubt_added(auto_flags, told_flags, z):
    """The flags of the "auto" run are the told run's, plus the doubt flag on every
    traced point that had none."""
    want = np.where(np.isfinite(z) & (told_flags == 0), told_flags | 128, told_flags)
    np.testing.assert_array_equal(auto_flags, want)


def test_surface_polarity_overruled_by_a_spike_is_flagged_with_its_reason():
    clean, data, pol, (i, j, s) = _spiked_volume()
    # the premise: the spike flips the seed's sample, the stack keeps the reflector's sign
    assert np.sign(data[i, j, round(s)]) == -pol and np.sign(clean[i, j, round(s)]) == pol
    want = "peak" if pol > 0 else "trough"
    for kw in ({}, {"seed_stack": 2}):  # the tracer's own choice, and the placed seed's
        told = horizon.trace_surface(data, (i, j, s), workers=1, event=want, **kw)
        assert told.info["polarity"] is None and not told.info["polarity_doubt"]
        srf = horizon.trace_surface(data, (i, j, s), workers=1, **kw)
        assert srf.event == want
        rec = srf.info["polarity"]
        assert srf.info["polarity_doubt"] and rec["doubt"] and rec["overruled"]
        # what the seed sample said, what the stack said and how strong it is
        assert np.sign(rec["seed_value"]) == -pol and np.sign(rec["stack_value"]) == pol
        assert rec["strength"] > 2 and not rec["weak"]
        assert want in rec["reason"] and "stack" in rec["reason"]
        np.testing.assert_array_equal(srf.sample_index, told.sample_index)
        # every traced point is flagged: no point of this surface is unflagged
        _doubt_added(srf.flags, told.flags, srf.sample_index)
        assert rec["flagged_points"] == int(((told.flags == 0)
                                             & np.isfinite(told.sample_index)).sum()) > 0
        assert not np.any((srf.flags == 0) & np.isfinite(srf.sample_index))
        # and it is kept in the dataset's attrs
        import json

        assert json.loads(srf.to_dataset().attrs["info"])["polarity"]["overruled"]


def test_surface_clean_polarity_is_not_flagged():
    clean, _data, pol, (i, j, s) = _spiked_volume()
    want = "peak" if pol > 0 else "trough"
    srf = horizon.trace_surface(clean, (i, j, s), workers=1)
    told = horizon.trace_surface(clean, (i, j, s), workers=1, event=want)
    rec = srf.info["polarity"]
    assert srf.event == want and not srf.info["polarity_doubt"]
    assert not rec["doubt"] and not rec["overruled"] and not rec["weak"]
    assert rec["strength"] > 2 and rec["reason"] is None and rec["flagged_points"] == 0
    np.testing.assert_array_equal(srf.flags, told.flags)
    assert np.any((srf.flags == 0) & np.isfinite(srf.sample_index))


def test_surfaces_flag_a_horizon_whose_polarity_was_overruled():
    import json

    from horizon.synthetic import seismic_volume

    _clean, data, pol, (i, j, s) = _spiked_volume()

    s2 = float(seismic_volume(32, 32, 120, n_reflectors=2, noise=0.05,
                              seed=1).horizons[1, i, j])
    res = horizon.trace_surfaces(data, [(i, j, s), (i, j, s2)], workers=1)
    first, second = res.surfaces
    # the one rule chose the event (not the spiked sample) and the surface is on it
    assert first.event == ("peak" if pol > 0 else "trough")
    truth = seismic_volume(32, 32, 120, n_reflectors=2, noise=0.05, seed=1).horizons[0]
    assert np.mean(np.abs(first.sample_index - truth) <= 1.0) > 0.95
    assert first.info["polarity_doubt"] and first.info["polarity"]["overruled"]
    assert not second.info["polarity_doubt"]
    assert not np.any((first.flags == 0) & np.isfinite(first.sample_index))
    recs = json.loads(res.to_dataset().attrs["polarity"])
    assert recs[0]["overruled"] and not recs[1]["doubt"]


def test_volume_polarity_doubt_calls_a_weak_stack_weak():
    from horizon.tracing.seeds import volume_polarity, volume_polarity_doubt

    rng = np.random.default_rng(5)
    z = np.arange(100, dtype=float)
    ev = np.exp(-((z - 50) / 2.0) ** 2)  # a flat peak at sample 50 on every trace
    for noise, weak in ((0.05, False), (3.0, True)):
        blk = ev[None, None, :] + noise * rng.standard_normal((25, 25, 100))
        v0 = float(blk[12, 12, 50])
        vs = volume_polarity(blk[9:16, 9:16], 3, 3, 50.0)
        rec = volume_polarity_doubt(blk, 12, 12, 50.0, v0, vs,
                                    "peak" if vs >= 0 else "trough", 5)
        assert rec["weak"] is weak and rec["doubt"] is (weak or rec["overruled"])
        # the strength is the smoothed value in deviations of the noise left
        assert np.isclose(rec["strength"], rec["smoothed_value"] / rec["noise"]
                          * (1 if rec["event"] == "peak" else -1))
        if not weak:
            assert rec["strength"] > 10 and abs(rec["smoothed_value"] - 1.0) < 0.1
        else:
            assert rec["strength"] < 2
