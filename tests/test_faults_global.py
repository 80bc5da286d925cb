"""The section-wide global step of the fault crossing (horizon.faults_global.GLOBAL): where the
marched path and the solve of horizon.sectionsolve part, the best placed candidate is
followed, the jump is reported with its candidates and flagged."""

import numpy as np
import pytest
from test_faults import faulted

import horizon
import horizon.faults_dtw as FD
import horizon.faults_global as G
from horizon import TraceParams
from horizon.result import FLAG_JUMP


def _trace(data, truth, r, t_seed):
    c = horizon.trace_curve(data.T, (truth[r, t_seed], t_seed),
                            params=TraceParams.seismic())
    est = np.full(truth.shape[1], np.nan)
    est[c.along] = c.across
    return c, np.abs(est - truth[r])


@pytest.mark.parametrize("throw,seed,r", [(-30, 0, 3)])
def test_global_step_crosses_where_the_march_did_not(throw, seed, r, monkeypatch):
    # a fault of 30 samples over a 3-trace zone at trace 45, noise 0.1; seeded on the
    # thrown block, the march goes back across it (and stays on the wrong reflector);
    # without the warping view the consensus does not put it back, the global step does
    monkeypatch.setattr(FD, "USE", "off")
    data, truth, _pol = faulted(throw, 3, seed=seed, noise=0.1)
    c, err = _trace(data, truth, r, 90)
    outside = np.abs(np.arange(truth.shape[1]) - 46) > 4
    assert np.mean(err[outside] <= 1.0) >= 0.95
    g = [j for j in c.fault_jumps if j.info.get("source") == "global" and j.retraced]
    assert g, "the global step followed no candidate"
    j = g[0]
    # reported: where (near the fault), the throw (within 1.5 samples), how sure, the
    # candidates (the followed one first, the march's second), flagged at the far end
    assert 38 <= j.position <= 52
    assert abs(abs(j.throw) - abs(throw)) <= 1.5
    assert len(j.candidates) >= 2 and j.candidates[0] != j.candidates[1]
    assert j.margin >= G.GLOBAL_MARGIN
    far = int(np.flatnonzero(c.along == j.zone[1])[0])
    assert c.flags[far] & FLAG_JUMP


def test_global_step_leaves_an_unfaulted_path_alone():
    data, truth, _pol = faulted(0, 1, seed=0, noise=0.2)
    for r in (1, 3):
        c, err = _trace(data, truth, r, 60)
        assert np.mean(err <= 1.0) >= 0.98
        assert not [j for j in c.fault_jumps if j.info.get("source") == "global"
                    and j.retraced]


def test_global_step_off_is_the_old_behaviour(monkeypatch):
    # off: no global jump, and the march's wrong crossing of the case above stands
    # (the warping view off too: it puts this crossing back in the consensus already)
    monkeypatch.setattr(FD, "USE", "off")
    data, truth, _pol = faulted(-30, 3, seed=0, noise=0.1)
    _, err_on = _trace(data, truth, 3, 90)
    monkeypatch.setattr(G, "GLOBAL", "off")
    c, err_off = _trace(data, truth, 3, 90)
    assert not [j for j in c.fault_jumps if j.info.get("source") == "global"]
    assert np.mean(err_off <= 1.0) < np.mean(err_on <= 1.0) - 0.2


def test_place_scores_of_all_placements_at_once():
    # the placements' pairs scored in one kernel call, a repeated placement not scored
    # again: the same numbers as one placement at a time, and the match is best at the
    # placement on the reflector (the far traces are the near ones shifted by 5)
    rng = np.random.default_rng(3)
    base = np.cumsum(rng.standard_normal(200))
    z = np.arange(200.0)
    data = np.array([np.interp(z - (5.0 if t >= 6 else 0.0), z, base) for t in range(12)])
    data /= np.abs(data).max()
    valid = np.ones(data.shape, np.uint8)
    near_t, near_y = np.array([3, 4, 5]), np.array([100.0, 100.0, 100.0])
    far_t = np.arange(6, 11)
    right = np.full(far_t.size, 105.0)
    off = right + 9.0
    gap = right.copy()
    gap[1] = np.nan
    ys = [off, right, off.copy(), gap, np.full(far_t.size, np.nan)]
    halves = np.array([20, 30], np.int64)
    got = G._place_scores(data, valid, near_t, near_y, far_t, ys, halves)
    one = [G._place_scores(data, valid, near_t, near_y, far_t, [y], halves)[0] for y in ys]
    assert np.array_equal(got, np.array(one), equal_nan=True)
    assert got[1] > got[0] and got[2] == got[0] and np.isnan(got[4])
    assert got[1] > 0.99


def _run_of(pos):
    """A run record of a straight path (what _gate and _windows read of one)."""
    n = pos.size - 1
    return {"pos": np.asarray(pos, float), "flags": np.zeros(n + 1, np.int64),
            "n_pts": n, "direction": 1}


def test_gate_calls_a_throw_credible_and_noise_not():
    # the entry gate of the consensus: a 12-sample throw on a coherent section is a
    # credible fault with its throw; the same break on incoherent noise is not
    import horizon.faults as F

    data, truth, _pol = faulted(12, 1, seed=0, noise=0.05)
    valid = np.ones(data.shape, np.uint8)
    run = _run_of(truth[3, 10:])  # traced from trace 10 on, forward
    ka = 45 - 10 - 1  # the last step before the fault
    halves = np.asarray(F.HALVES, np.int64)
    g = F._gate(F._Cross(data, valid, 10, float(truth[3, 10]), halves, 45, None, None,
                         None), run, 1, ka)
    assert g.credible and abs(g.throw - 12) <= 1 and g.coherence > 0.8
    noise = np.random.default_rng(1).standard_normal(data.shape)
    g = F._gate(F._Cross(noise, valid, 10, float(truth[3, 10]), halves, 45, None, None,
                         None), run, 1, ka)
    assert not g.credible and g.coherence < F.GATE_COHERENCE


def test_windows_only_around_credible_faults():
    # the global step solves from GLOBAL_NEAR before a credible zone (or from the seed
    # when that is near) to GLOBAL_FAR past it; a jump that is not credible opens none
    from horizon.faults import Jump

    runs = {"forward": _run_of(np.zeros(600))}

    def jump(a, b, credible):
        return Jump(position=0.5 * (a + b), zone=(a, b), throw=5.0, margin=0.2,
                    split=False, candidates=(5.0, 0.0), retraced=True, direction=1,
                    info={"credible": credible})

    far = jump(400, 404, True)
    assert G._windows(runs, 0, [far, jump(200, 203, False)]) == [
        ("forward", 400 - G.GLOBAL_NEAR, 404 + G.GLOBAL_FAR)]
    near = jump(60, 62, True)
    assert G._windows(runs, 0, [near])[0][1] == 0  # from the seed
    assert G._windows(runs, 0, [jump(200, 203, False)]) == []
    # overlapping windows are merged
    w = G._windows(runs, 0, [far, jump(450, 452, True)])
    assert w == [("forward", 400 - G.GLOBAL_NEAR, 452 + G.GLOBAL_FAR)]


def test_no_solve_without_a_credible_fault(monkeypatch):
    # an unfaulted noisy section: whatever the march flags, the section solve is not run
    import horizon.sectionsolve as SS

    calls = []
    real = SS.solve_section
    monkeypatch.setattr(SS, "solve_section",
                        lambda *a, **k: calls.append(a[5:7]) or real(*a, **k))
    data, truth, _pol = faulted(0, 1, seed=2, noise=0.6)
    _trace(data, truth, 3, 60)
    assert calls == []
    # a faulted one: solved, on a window around the fault only
    data, truth, _pol = faulted(-30, 3, seed=0, noise=0.1, n_traces=400, x0=300)
    _trace(data, truth, 3, 100)
    assert calls and all(hi - lo < 300 for lo, hi in calls)


def _consensus_inputs(monkeypatch, data, truth, r, t_seed):
    """The arguments of the first consensus call of a trace, its runs copied before the
    consensus spliced them."""
    import copy

    import horizon.faults as F

    got = []
    real = F.cross_faults

    def spy(data, valid, runs, *a, **k):
        if not got:
            got.append((data, valid, copy.deepcopy(runs), a, k))
        return real(data, valid, runs, *a, **k)
    monkeypatch.setattr(F, "cross_faults", spy)
    _trace(data, truth, r, t_seed)
    monkeypatch.setattr(F, "cross_faults", real)
    return got[0]


def test_consensus_decides_no_break_past_stop(monkeypatch):
    # the fault of the first test: the consensus decides a jump there; asked to stop
    # before it, it decides nothing and leaves the run as marched; asked to stop past
    # the run's end, it decides what it decides without a stop
    import copy

    import horizon.faults as F

    monkeypatch.setattr(FD, "USE", "off")  # the case of the first test, as there
    data, truth, _pol = faulted(-30, 3, seed=0, noise=0.1)
    d, v, runs0, a, _k = _consensus_inputs(monkeypatch, data, truth, 3, 90)
    free = copy.deepcopy(runs0)
    j_free = F.cross_faults(d, v, free, *a)
    assert j_free, "the consensus decided nothing at the fault"
    for name in runs0:
        dn = runs0[name]["direction"]
        mine = [j for j in j_free if j.direction == dn]
        if not mine:
            continue
        k_first = min(abs(j.zone[0] - 90) for j in mine)
        runs = copy.deepcopy(runs0)
        stop = {n: (k_first - max(F.GAPS) - 2 if n == name else 10 ** 6) for n in runs}
        got = F.cross_faults(d, v, runs, *a, stop=stop)
        # that run: nothing decided, the march stands; the other as without a stop
        assert not [j for j in got if j.direction == dn]
        assert np.array_equal(runs[name]["pos"], runs0[name]["pos"], equal_nan=True)
        assert [(j.zone, j.throw) for j in got] == [(j.zone, j.throw) for j in j_free
                                                    if j.direction != dn]
    runs = copy.deepcopy(runs0)
    got = F.cross_faults(d, v, runs, *a, stop={n: 10 ** 6 for n in runs})
    assert [(j.zone, j.throw) for j in got] == [(j.zone, j.throw) for j in j_free]
    for name in runs:
        assert np.array_equal(runs[name]["pos"], free[name]["pos"], equal_nan=True)


def test_recheck_of_a_retraced_far_side_stops_at_the_window_end(monkeypatch):
    # where the global step traces a far side again, the consensus checks it again up
    # to the end of the window solved ("window"), or to the end of the run ("run")
    import horizon.faults as F

    monkeypatch.setattr(FD, "USE", "off")  # as in the first test: the step retraces
    data, truth, _pol = faulted(-30, 3, seed=0, noise=0.1)
    calls = []
    real = F.cross_faults
    wins = []
    real_w = G._windows
    monkeypatch.setattr(G, "_windows", lambda *a: wins.extend(real_w(*a)) or real_w(*a))

    def spy(*a, **k):
        if k.get("start") is not None:
            calls.append((k["start"], k.get("stop")))
        return real(*a, **k)
    monkeypatch.setattr(F, "cross_faults", spy)
    assert G.RECHECK == "window"
    _trace(data, truth, 3, 90)
    assert calls, "the global step traced no far side again"
    ends = {(name, hi) for name, _lo, hi in wins}
    for start, stop in calls:
        (name, k0), = start.items()
        assert stop is not None and (name, stop[name]) in ends and k0 <= stop[name]
    calls.clear()
    monkeypatch.setattr(G, "RECHECK", "run")
    _trace(data, truth, 3, 90)
    assert calls and all(stop is None for _s, stop in calls)


def test_global_margin_above_the_lead_keeps_the_path_flagged(monkeypatch):
    # GLOBAL_MARGIN is read at each parting (benchmarks/secreal.md tries 0.1): above the
    # followed candidate's lead, the same crossing is not followed; the path stands and
    # the evidence is flagged split
    from horizon.faults import FLAG_SPLIT

    monkeypatch.setattr(FD, "USE", "off")
    data, truth, _pol = faulted(-30, 3, seed=0, noise=0.1)
    c, err_on = _trace(data, truth, 3, 90)
    g = [j for j in c.fault_jumps if j.info.get("source") == "global" and j.retraced]
    assert g
    monkeypatch.setattr(G, "GLOBAL_MARGIN", g[0].margin + 0.01)
    monkeypatch.setattr(G, "GLOBAL_SURE", g[0].margin + 0.02)
    c2, err_hi = _trace(data, truth, 3, 90)
    assert not [j for j in c2.fault_jumps if j.info.get("source") == "global"
                and j.retraced and abs(j.margin - g[0].margin) < 1e-9]
    assert np.mean(err_hi <= 1.0) < np.mean(err_on <= 1.0) - 0.2
    assert np.any(c2.flags & FLAG_SPLIT)


def test_near_coherence_many_reads_the_noise_level_over_many_pairs():
    # branch secnoise: the many-pair coherence is high on a clean section, near zero on
    # pure noise, and it leaves out fault-zone points (NaN when nothing is left)
    import horizon.faults as F

    data, truth, _pol = faulted(12, 1, seed=0, noise=0.05)
    valid = np.ones(data.shape, np.uint8)
    run = _run_of(truth[3, 10:])
    halves = np.asarray(F.HALVES, np.int64)
    cx = F._Cross(data, valid, 10, float(truth[3, 10]), halves, 45, None, None, None)
    assert F._near_coherence_many(cx, run, 1, 30) > 0.8
    noise = np.random.default_rng(1).standard_normal(data.shape)
    c = F._near_coherence_many(cx._replace(data=noise), run, 1, 30)
    assert abs(c) < 0.2
    zoned = dict(run, flags=np.full(run["flags"].size, F.FLAG_FAULT_ZONE, np.int64))
    assert np.isnan(F._near_coherence_many(cx, zoned, 1, 30))


@pytest.mark.parametrize("setting,asked", [(None, 0), (-1.0, 3), (0.9, 0)])
def test_noise_pairs_coherence_asks_the_put_back_at_an_incoherent_break(
        setting, asked, monkeypatch):
    # an incoherent near side (noise): off, the break is not asked; with the setting at
    # or below the many-pair coherence, the put-back consensus (lags -3..3) is asked;
    # either way the points past the break stay flagged split
    import horizon.faults as F
    from horizon.faults import FLAG_SPLIT

    monkeypatch.setattr(F, "NOISE_PAIRS_COHERENCE", setting)
    monkeypatch.setattr(F, "NOISE_PAIRS_NO_THROW", False)
    data, truth, _pol = faulted(12, 1, seed=0, noise=0.05)
    noise = np.random.default_rng(1).standard_normal(data.shape)
    valid = np.ones(data.shape, np.uint8)
    run = _run_of(truth[3, 10:])
    halves = np.asarray(F.HALVES, np.int64)
    p = TraceParams.seismic()
    cx = F._Cross(noise, valid, 10, float(truth[3, 10]), halves, 45, p, None, None)
    seen = []
    monkeypatch.setattr(F, "_decide", lambda cx, run, d, ka: seen.append(cx.max_lag))
    ka, kb = 34, 39
    assert F._gated_decide(cx, run, ka, kb) is None
    assert seen == ([asked] if asked else [])
    assert (run["flags"][kb:] & FLAG_SPLIT).all() and not (run["flags"][:kb] & FLAG_SPLIT).any()


def test_noise_put_back_needs_no_throw_in_the_far_views(monkeypatch):
    # with NOISE_PAIRS_NO_THROW, the put-back is asked only where the gate's far views
    # see no throw: at a clean 12-sample fault it is not, on the unfaulted line it is
    import horizon.faults as F

    monkeypatch.setattr(F, "NOISE_PAIRS_COHERENCE", -1.0)
    halves = np.asarray(F.HALVES, np.int64)
    ka = 45 - 10 - 1
    got = {}
    for throw in (0, 12):
        data, truth, _pol = faulted(throw, 1, seed=0, noise=0.05)
        valid = np.ones(data.shape, np.uint8)
        cx = F._Cross(data, valid, 10, float(truth[3, 10]), halves, 45, None, None, None)
        got[throw] = (cx, _run_of(truth[3, 10:]))
    assert F._noise_put_back(*got[0], 1, ka)
    assert not F._noise_put_back(*got[12], 1, ka)
    monkeypatch.setattr(F, "NOISE_PAIRS_NO_THROW", False)
    assert F._noise_put_back(*got[12], 1, ka)
    monkeypatch.setattr(F, "NOISE_PAIRS_COHERENCE", None)
    assert not F._noise_put_back(*got[0], 1, ka)
