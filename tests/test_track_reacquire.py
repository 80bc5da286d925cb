"""Motion gate and re-acquisition of X-Y-T tracks (TraceParams.motion_gate / reacquire)."""

import numpy as np
import pytest

import horizon
from horizon import FLAG_JUMP, FLAG_SUSPECT
from horizon import reference as R
from horizon.kernels import track as KT
from horizon.kernels.state import make_knobs, track_work
from horizon.params import TraceParams

EVENTS = {"none": 0, "peak": 1, "trough": 2, "zc+": 3, "zc-": 4}


def _kw(kw):
    """Knobs and work buffers (holding the reference ``kw["ref"]``) of a score."""
    k = make_knobs(W=kw["W"], omega=kw["omega"], demean=kw["demean"],
                   anchor_w=kw["anchor_w"], anchor_rate=0.0, event_code=EVENTS[kw["event"]],
                   event_w=kw["event_w"], amp=kw["amp"], dt=1, ncoef=1)
    return k, track_work(k, np.asarray(kw["ref"], float))


SCORE_TERMS = [{}, {"anchor_w": 0.7}, {"event": "peak", "event_w": 0.5},
               {"event": "trough", "event_w": 0.3}, {"event": "zc+", "event_w": 0.4},
               {"demean": True, "anchor_w": 0.2, "event": "peak", "event_w": 0.5}]


@pytest.mark.parametrize("omega", [1, 2, 3])
@pytest.mark.parametrize("terms", SCORE_TERMS, ids=lambda d: ",".join(d) or "anchor")
def test_anchor_score_kernel_equals_reference(omega, terms):
    rng = np.random.default_rng(7 + omega)
    frame = rng.standard_normal((20, 22))
    W = 2
    kw = {"W": W, "omega": omega, "demean": False,
          "ref": rng.standard_normal((2 * W + 1) ** 2), "anchor_w": 1.0, "event": "none",
          "event_w": 0.0, "amp": 1.3}
    kw.update(terms)
    for y, x in [(9.3, 10.8), (0.2, 21.0), (15.0, 3.45)]:
        sc, cs = KT.anchor_score(frame, *_kw(kw), y, x)
        rsc, rcs = R.anchor_score(frame, y, x, **kw)
        assert sc == pytest.approx(rsc, rel=1e-11, abs=1e-12)
        assert cs == pytest.approx(rcs, rel=1e-11, abs=1e-12)


@pytest.mark.parametrize("step", [1.0, 0.5])
def test_reacquire_search_kernel_equals_reference(step):
    rng = np.random.default_rng(3)
    T, H, Wd, W = 3, 18, 21, 2
    stack = rng.standard_normal((T, H, Wd))
    valid = np.ones((T, H, Wd), bool)
    valid[1, 2:6, 12:15] = False
    kw = {"W": W, "omega": 3, "demean": False, "ref": rng.standard_normal((2 * W + 1) ** 2),
          "anchor_w": 1.0, "event": "peak", "event_w": 0.5, "amp": 1.0}
    for y, x, radius in [(8.2, 10.6, 4.0), (1.5, 19.7, 6.5), (4.0, 13.0, 3.0)]:
        got = KT.reacquire_search(stack[1], valid.astype(np.uint8), 1, y, x, radius, step,
                                  *_kw(kw))
        want = R.reacquire_search(stack[1], valid[1], y, x, radius, step, **kw)
        np.testing.assert_allclose(got, want, rtol=1e-11, atol=1e-12)
        # the chosen window is inside the frame, on valid data, within the radius
        if got[3] > -2:
            assert W <= got[1] <= H - 1 - W and W <= got[2] <= Wd - 1 - W
            assert np.hypot(got[1] - y, got[2] - x) <= radius + 1e-9
    # nothing qualifies: everything masked
    none = KT.reacquire_search(stack[1], np.zeros((T, H, Wd), np.uint8), 1, 8.0, 8.0, 3.0, 1.0,
                               *_kw(kw))
    assert none[3] == -2.0


def _blob_stack(path, amps, distractors=(), size=40, sigma=1.5, noise=0.0, seed=0):
    """Frames with a Gaussian blob at ``path[t]`` of peak ``amps[t]``, plus distractor
    blobs ``(t, y, x, amp)``, plus white noise."""
    yy, xx = np.mgrid[0:size, 0:size].astype(float)
    T = len(path)
    st = np.zeros((T, size, size))
    for t in range(T):
        y, x = path[t]
        st[t] += amps[t] * np.exp(-((yy - y) ** 2 + (xx - x) ** 2) / (2 * sigma**2))
    for t, y, x, a in distractors:
        st[t] += a * np.exp(-((yy - y) ** 2 + (xx - x) ** 2) / (2 * sigma**2))
    return st + noise * np.random.default_rng(seed).standard_normal(st.shape)


def _wobble(T, seed, centre=20.0, step=0.8):
    rng = np.random.default_rng(seed)
    p = centre + np.cumsum(rng.normal(0, step, (T, 2)), axis=0)
    p[0] = centre
    return np.clip(p, 14, 26)


def test_motion_gate_keeps_a_dimmed_particle_against_a_distant_look_alike():
    T, k = 30, 18
    path = _wobble(T, 2)
    amps = np.ones(T)
    amps[k] = 0.6
    # a brighter look-alike appears ~6 px away (within reach of the scan) for one frame
    distractor = [(k, path[k - 1, 0] + 4.3, path[k - 1, 1] - 4.3, 1.0)]
    st = _blob_stack(path, amps, distractor, noise=0.03, seed=2)
    err = {}
    for gate in (0.0, TraceParams.for_tracks().motion_gate):
        p = TraceParams.for_tracks(motion_gate=gate, reacquire=0.0)
        tr = horizon.trace_track(st, (0, *path[0]), params=p)
        assert tr.t.tolist() == list(range(T))
        err[gate] = np.hypot(tr.y - path[:, 0], tr.x - path[:, 1])
    ungated, gated = err[0.0], err[gate]
    # without the gate the look-alike takes frame k (the scenario does test the gate) ...
    assert ungated[k] > 3.0
    # ... with it the track stays on the particle, and the other frames are unaffected
    assert gated[k] < 1.0
    assert gated.max() < 1.0
    np.testing.assert_allclose(gated[:k], ungated[:k], atol=1e-12)


def test_reacquisition_finds_a_particle_that_jumped_beyond_the_scan():
    T, k = 30, 15
    path = _wobble(T, 4, centre=14.0)
    path[k:] += np.array([9.0, 7.0])  # a 11.4 px jump (beyond the 4 px scan range)
    st = _blob_stack(path, np.ones(T), noise=0.05, seed=5)
    lost = horizon.trace_track(st, (0, *path[0]),
                               params=TraceParams.for_tracks(reacquire=0.0))
    n = min(len(lost.t), T)
    assert np.hypot(lost.y[k:n] - path[k:n, 0], lost.x[k:n] - path[k:n, 1]).min() > 3.0
    p = TraceParams.for_tracks(reacquire=14.0)
    tr = horizon.trace_track(st, (0, *path[0]), params=p)
    assert tr.t.tolist() == list(range(T))
    err = np.hypot(tr.y - path[:, 0], tr.x - path[:, 1])
    # ``patience`` suspect frames in a row (the jump frame is the first) start the search
    k_found = k + p.patience - 1
    assert err[:k].max() < 0.5 and err[k_found:].max() < 0.5
    assert tr.flags[k] & FLAG_SUSPECT
    assert tr.flags[k_found] & FLAG_JUMP
    assert not np.any(tr.flags[:k_found] & FLAG_JUMP)
    assert not np.any(tr.flags[k_found + 1:] & FLAG_JUMP)


def test_reacquisition_does_not_jump_onto_noise_when_the_particle_fades():
    # the particle fades out: what is left is noise, which matches the reference window
    # far worse than the track's running level, so no re-acquisition jump is made
    T, k = 24, 12
    path = _wobble(T, 6)
    amps = np.where(np.arange(T) < k, 1.0, 0.0)
    st = _blob_stack(path, amps, noise=0.05, seed=8)
    tr = horizon.trace_track(st, (0, *path[0]), params=TraceParams.for_tracks())
    err = np.hypot(tr.y[:k] - path[:k, 0], tr.x[:k] - path[:k, 1])
    assert err.max() < 0.5
    assert not np.any(tr.flags & FLAG_JUMP)


def test_for_tracks_enables_gate_and_reacquisition_and_paper_does_not():
    p = TraceParams.for_tracks()
    assert p.motion_gate > 0 and p.reacquire > 0
    q = TraceParams.paper()
    assert q.motion_gate == 0 and q.reacquire == 0
    assert TraceParams().motion_gate == 0 and TraceParams().reacquire == 0
