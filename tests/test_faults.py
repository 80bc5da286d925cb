"""Fault crossing by consensus (horizon.faults) on small faulted sections, split
evidence, and seeds on dead traces."""

import numpy as np
import pytest

import horizon
from horizon import TraceParams
from horizon.errors import SeedError
from horizon.faults import FLAG_SPLIT
from horizon.result import FLAG_JUMP
from horizon.synthetic import seismic_section


def faulted(throw, width, seed=0, noise=0.05, n_traces=110, x0=45):
    """A horizon.synthetic section displaced by a fault whose throw ramps in over
    ``width`` traces starting at ``x0`` (traces >= x0 + width thrown by ``throw``);
    -> (data (traces, samples), truth (reflectors, traces), polarity)."""
    sec = seismic_section(n_traces, 301, shape="dipping", dip=0.1, seed=seed, noise=0.0)
    z = np.arange(301, dtype=float)
    ramp = np.clip((np.arange(n_traces) - x0 + 1) / width, 0.0, 1.0)
    data = np.array([np.interp(z - throw * r, z, tr, left=0.0, right=0.0)
                     for tr, r in zip(sec.clean, ramp)])
    truth = sec.horizons + throw * ramp[None, :]
    rng = np.random.default_rng(seed + 5)
    data = data + noise * np.abs(sec.clean).max() * rng.standard_normal(data.shape)
    return data, truth, sec.polarity


def _trace(data, truth, r, t_seed, **kw):
    c = horizon.trace_curve(data.T, (truth[r, t_seed], t_seed),
                            params=TraceParams.seismic(**kw))
    est = np.full(truth.shape[1], np.nan)
    est[c.along] = c.across
    return c, np.abs(est - truth[r])




@pytest.mark.parametrize("throw", [5, 30, -5, -30])
@pytest.mark.parametrize("width", [1, 6])
def test_consensus_recovers_the_throw(throw, width):
    data, truth, _pol = faulted(throw, width)
    t_seed = 90  # the thrown block; the march goes back across the fault
    best = None
    for r in range(1, truth.shape[0] - 1):
        c, err = _trace(data, truth, r, t_seed)
        p1 = float(np.mean(err <= 1.0))
        if best is None or p1 > best[0]:
            best = (p1, r, c, err)
    p1, r, c, err = best
    # the points outside the zone are on the right reflector
    outside = (np.arange(truth.shape[1]) < 45 - 2) | (np.arange(truth.shape[1]) > 45 + width + 2)
    assert np.mean(err[outside] <= 1.0) >= 0.97
    # every reflector of the section crosses the fault; at least 4 of 6 cross right
    ok = 0
    for rr in range(truth.shape[0]):
        _, e = _trace(data, truth, rr, t_seed)
        ok += np.mean(e[outside] <= 1.0) >= 0.95
    assert ok >= 4
    if abs(throw) / width >= 2:
        # a crossing (not a gentle flexure the march follows) is reported with its
        # throw, or at least flagged
        ds = c.to_dataset()
        jt = ds["jump_throw"].values
        assert np.any(np.abs(np.abs(jt[jt != 0]) - abs(throw)) <= 1.0) or \
            np.any(c.flags[(c.along >= 40) & (c.along <= 55)] & FLAG_JUMP)


def test_consensus_fixes_what_the_march_alone_gets_wrong():
    data, truth, _pol = faulted(-30, 1)
    gain = 0
    for r in range(1, truth.shape[0] - 1):
        _, e_old = _trace(data, truth, r, 90, fault_consensus=False)
        _, e_new = _trace(data, truth, r, 90)
        gain += np.mean(e_new <= 1) - np.mean(e_old <= 1)
        assert np.mean(e_new <= 1) >= np.mean(e_old <= 1) - 0.02
    assert gain > 0.5  # the march alone loses at least one reflector across the fault


def test_split_evidence_is_flagged_with_both_candidates():
    """Identical reflectors every 20 samples and a fault throwing them by 10: +10 and
    -10 explain the far side equally well; the tracer must say so."""
    n_tr, n_s = 90, 240
    z = np.arange(n_s, dtype=float)
    period = 20.0

    def trace(shift):
        u = (z - 30 - shift) % period - period / 2
        return (1 - 2 * (u / 3) ** 2) * np.exp(-((u / 3) ** 2))

    data = np.array([trace(10.0 if t >= 45 else 0.0) for t in range(n_tr)])
    data += 0.05 * np.random.default_rng(0).standard_normal(data.shape)
    c = horizon.trace_curve(data.T, (130.0, 70), params=TraceParams.seismic(event="peak"))
    assert c.fault_jumps, "the fault must be looked at"
    j = c.fault_jumps[0]
    assert j.split
    # both candidates put the far side on a reflector (10 samples off, modulo the period)
    assert all(abs(v) % period == 10.0 for v in j.candidates)
    assert j.candidates[0] != j.candidates[1]
    far = c.along < 45
    assert np.all(c.flags[far & (c.along < 40)] & FLAG_SPLIT)
    attrs = c.to_dataset().attrs["fault_jumps"]
    assert '"split": true' in attrs


def test_paper_and_old_behaviour_have_no_consensus():
    assert not TraceParams.paper().fault_consensus
    assert not TraceParams().fault_consensus
    assert TraceParams.seismic().fault_consensus
    assert TraceParams.seismic().dip_smoothing == "auto"


def test_seed_on_dead_trace_is_refused_naming_the_nearest_live_trace():
    rng = np.random.default_rng(0)
    img = rng.standard_normal((100, 60))
    img[:, 28:31] = 0.0  # three dead traces (columns: the tracing axis is 1)
    with pytest.raises(SeedError, match="dead trace.*column 30.*nearest live trace is column 31"):
        horizon.trace_curve(img, (50, 30), params=TraceParams.seismic())
    import xarray as xr

    da = xr.DataArray(img, dims=("twt", "xline"),
                      coords={"twt": np.arange(100) * 4.0, "xline": 1000 + np.arange(60)})
    with pytest.raises(SeedError, match="xline 1028.*nearest live trace is xline 1027"):
        horizon.trace_curve(da, {"xline": 1028, "twt": 200.0})
    # a live trace next to them traces
    c = horizon.trace_curve(da, {"xline": 1031, "twt": 200.0})
    assert len(c) > 0


def test_surface_seed_on_dead_trace_names_the_nearest_live_trace():
    vol = np.random.default_rng(0).standard_normal((6, 7, 40))
    vol[2, 3] = 0.0
    with pytest.raises(SeedError, match="nearest live trace is iline=[123], xline=[234]"):
        horizon.trace_surface(vol, (2, 3, 20.0))


def test_doubt_spreads_outward_from_the_seed_past_a_jump_or_a_weak_stretch():
    from horizon.faults import doubt_flags

    along = np.arange(20)
    conf = np.full(20, 0.8)
    conf[15] = 0.1  # a weak point forward of the seed (10)
    flags = np.zeros(20, np.uint8)
    flags[4] = FLAG_JUMP  # a jump backward of it
    d = doubt_flags(conf, along, flags, 10, 1)
    assert d[15:].all() and not d[5:15].any() and d[:5].all()
    # the level is relative to the curve's own median: a uniformly weak curve is fine
    assert not doubt_flags(np.full(20, 0.1), along, np.zeros(20, np.uint8), 10, 1).any()


def test_confidence_and_doubt_flags_separate_right_from_wrong_points():
    oks, confs, unflagged = [], [], []
    for seed, throw in ((0, 19), (1, -30), (2, 5)):
        data, truth, _ = faulted(throw, 6, seed=seed, noise=0.4, n_traces=120, x0=70)
        for r in range(1, truth.shape[0] - 1):
            c = horizon.trace_curve(data.T, (truth[r, 30], 30), params=TraceParams.seismic())
            oks.append(np.abs(c.across - truth[r, c.along]) <= 1)
            confs.append(c.confidence)
            unflagged.append(c.flags == 0)
    ok, conf, un = map(np.concatenate, (oks, confs, unflagged))
    conf = np.nan_to_num(conf, nan=0.0)
    assert ok.mean() < 0.98  # the case has wrong points to find
    # right more often the higher the confidence (terciles), and unflagged points right
    edges = np.quantile(conf, [1 / 3, 2 / 3])
    share = [ok[conf <= edges[0]].mean(), ok[(conf > edges[0]) & (conf <= edges[1])].mean(),
             ok[conf > edges[1]].mean()]
    assert share[0] < share[1] <= share[2] + 0.01
    assert ok[un].mean() >= 0.98 > ok[~un].mean()


def test_band_smoothing_traces_what_the_whole_section_smoothing_traces():
    sec = seismic_section(150, 251, seed=3, noise=0.5)
    for r in (1, 3):
        a = horizon.trace_curve(sec.data.T, (sec.horizons[r, 75], 75),
                                params=TraceParams.seismic(dip_smoothing=6))
        b = horizon.trace_curve(sec.data.T, (sec.horizons[r, 75], 75),
                                params=TraceParams.seismic(dip_smoothing=6), _dip_band=False)
        assert a.info["dip_smoothing"] == 6
        np.testing.assert_array_equal(a.along, b.along)
        assert np.abs(a.across - b.across).max() < 0.05


def test_unsure_polarity_at_the_seed_flags_the_whole_curve():
    from horizon.faults import FLAG_DOUBT

    sec = seismic_section(120, 251, seed=4, noise=0.5)
    r, t = 2, 60
    y = round(float(sec.horizons[r, t]))
    row = sec.clean[t]
    # a zero crossing of the clean trace next to the event: no polarity to find there
    k = y + int(np.flatnonzero(np.sign(row[y:y + 10]) != np.sign(row[y]))[0])
    y0 = k - 1 + row[k - 1] / (row[k - 1] - row[k])
    on_peak = horizon.trace_curve(sec.data.T, (sec.horizons[r, t], t),
                                  params=TraceParams.seismic())
    at_zero = horizon.trace_curve(sec.data.T, (y0, t), params=TraceParams.seismic())
    assert on_peak.info["dip_smoothing"] > 0 and not on_peak.info["polarity_doubt"]
    assert at_zero.info["polarity_doubt"]
    assert np.all(at_zero.flags != 0) and np.any((at_zero.flags & FLAG_DOUBT) != 0)


def faulted_dipping(throw, slope, seed=0, noise=0.1, n_traces=130, x0=65):
    """A horizon.synthetic section cut by a plane dipping ``slope`` traces per sample
    (through trace ``x0`` at sample 150); the block right of the plane moves down by
    ``throw``. -> (data, truth (NaN where the horizon is cut out), polarity)."""
    sec = seismic_section(n_traces, 301, shape="dipping", dip=0.1, seed=seed, noise=0.0)
    z = np.arange(301, dtype=float)

    def d(x, zz):
        return throw * (x >= x0 + slope * (zz - 150.0))

    data = np.array([np.interp(z - d(x, z), z, sec.clean[x], left=0.0, right=0.0)
                     for x in range(n_traces)])
    truth = np.full(sec.horizons.shape, np.nan)
    for r in range(truth.shape[0]):
        for x in range(n_traces):
            h = sec.horizons[r, x]
            for hz in (h, h + throw):  # the output depth whose source is the horizon
                if abs(hz - d(x, np.array([hz]))[0] - h) < 1e-9:
                    truth[r, x] = hz
    rng = np.random.default_rng(seed + 5)
    data = data + noise * np.abs(sec.clean).max() * rng.standard_normal(data.shape)
    return data, truth, sec.polarity


@pytest.mark.parametrize("throw,slope,r", [(8, -0.5, 2), (-12, -0.3, 1)])
def test_dipping_plane_is_crossed_and_its_throw_reported_where_it_is(throw, slope, r):
    data, truth, _pol = faulted_dipping(throw, slope)
    cut = np.flatnonzero(np.isnan(truth[r]))
    t_seed = 20
    c, err = _trace(data, truth, r, t_seed)
    fin = np.isfinite(truth[r])
    assert np.mean(err[fin] <= 1.0) >= 0.95
    # the crossing: a jump flagged at the far edge of where the horizon is cut out (or
    # of the plane for a horizon cut nowhere), the throw right within 1 sample
    side = np.flatnonzero(fin & (np.arange(truth.shape[1]) > (cut.max() if cut.size else 0)))
    hw = side[0] if cut.size else None
    js = [j for j in c.fault_jumps if abs(abs(j.throw) - abs(throw)) <= 1.0]
    assert js, [(j.zone, j.throw) for j in c.fault_jumps]
    if hw is not None:
        assert any(abs(j.zone[1] - hw) <= 1 for j in js), [(j.zone, j.throw) for j in js]
        near_hw = (c.along >= hw - 1) & (c.along <= hw + 1)
        assert np.any(c.flags[near_hw] & FLAG_JUMP)



@pytest.mark.parametrize("throw,slope,r", [(15, -0.5, 2), (-12, 0.4, 2)])
def test_plane_view_locates_a_dipping_plane_and_reads_its_throw(throw, slope, r):
    from horizon import faults, faults_plane

    data, truth, _pol = faulted_dipping(throw, slope, noise=0.05)
    dn = np.ascontiguousarray(data / data.std())
    valid = np.ones(dn.shape, np.uint8)
    # the near side: the true horizon on the 12 traces before the plane meets it
    fin = np.flatnonzero(np.isfinite(truth[r]))
    xp = fin[np.flatnonzero(np.diff(fin) > 1)[0]] if np.any(np.diff(fin) > 1) else None
    if xp is None:  # cut nowhere: where the offset appears
        xp = int(np.flatnonzero(np.abs(np.diff(truth[r])) > 2)[0])
    t_seed, ka = int(xp) - 14, 11
    run = {"pos": np.r_[truth[r, t_seed: t_seed + 12], np.full(200, np.nan)],
           "flags": np.zeros(212, np.uint8)}
    near = faults._near_side(run, t_seed, float(truth[r, t_seed]), 1, ka)
    pl = faults_plane._plane_view(dn, valid, near, t_seed, 1, ka, 40, 30)
    assert pl is not None
    # the plane where it crosses the horizon, with its dip (steps per sample), the
    # throw against the near trend on the right cycle
    y = near.y_a
    x_plane = 65 + slope * (y - 150.0) if throw > 0 else 65 + slope * (y - throw - 150.0)
    assert abs(t_seed + ka + pl.s0 - x_plane) <= 4, (pl.s0, x_plane)
    assert abs(pl.dip - slope) <= 0.15
    assert abs(pl.L1 - throw) <= 2 and pl.margin > 0.05
    # without a fault nothing lines up: the strength is far lower
    clean = np.ascontiguousarray(np.array(
        [np.interp(np.arange(dn.shape[1]), np.arange(dn.shape[1]), dn[min(x, 30)])
         for x in range(dn.shape[0])]))
    loc = faults_plane._locate_plane(clean, valid, near, t_seed, 1, ka, 40)
    assert loc is None or loc[2] < 0.5 * pl.strength


def test_scale_free_margin_counts_agreeing_far_traces_whatever_the_scale():
    from horizon.faults_plane import _rel_margin

    max_lag = 3
    far = np.array([1, 2, 3, 4])
    per = np.zeros((4, 2 * max_lag + 1))
    # lag +2 beats lag -1 on the three farthest traces, loses on the nearest one
    per[:, 2 + max_lag] = [0.1, 0.5, 0.6, 0.7]
    per[:, -1 + max_lag] = [0.3, 0.4, 0.4, 0.4]
    w = (far / 4.0) ** 2
    share = w[1:].sum() / w.sum()
    v = _rel_margin(per, far, 0, 4, 2.0, 2, -1, max_lag, "votes")
    assert v == pytest.approx(2 * share - 1)
    assert _rel_margin(per, far, 0, 4, 2.0, -1, 2, max_lag, "votes") == pytest.approx(-v)
    # scale-free: the same agreement at a tenth of the correlation lead
    small = per * 0.1
    assert _rel_margin(small, far, 0, 4, 2.0, 2, -1, max_lag, "votes") == pytest.approx(v)
    t = _rel_margin(per, far, 0, 4, 2.0, 2, -1, max_lag, "t")
    assert t > 0
    assert _rel_margin(small, far, 0, 4, 2.0, 2, -1, max_lag, "t") == pytest.approx(t)
    # no alternative candidate: sure
    assert _rel_margin(per, far, 0, 4, 2.0, 2, 2, max_lag, "votes") == np.inf
