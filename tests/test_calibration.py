"""The calibrated per-point confidence (horizon.calibration) of curves and surfaces."""

import numpy as np
import pytest

import horizon
from horizon import _names
from horizon import calibration as CAL
from horizon.synthetic import seismic_section, seismic_volume


def _model(nf, split):
    rng = np.random.default_rng(0)
    return {"split": split, "threshold": 0.5, "models": [
        {"mean": rng.normal(size=nf).tolist(), "scale": (1 + rng.random(nf)).tolist(),
         "weights": rng.normal(size=nf).tolist(), "bias": float(b)} for b in (0.3, -0.7)]}


def test_probability_is_the_logistic_of_the_regime_of_each_point():
    nf = 5
    m = _model(nf, split=2)
    x = np.random.default_rng(1).normal(size=(40, nf))
    x[:, 2] = np.arange(40) % 2  # the regime feature
    p = CAL.probability(x, m)
    for row, got in zip(x, p, strict=True):
        sub = m["models"][int(row[2])]
        s = sum((row[i] - sub["mean"][i]) / sub["scale"][i] * sub["weights"][i]
                for i in range(nf)) + sub["bias"]
        assert got == pytest.approx(1 / (1 + np.exp(-s)), rel=1e-12)
    # any leading shape
    np.testing.assert_allclose(CAL.probability(x.reshape(4, 10, nf), m).ravel(), p)


def test_the_fitted_tables_match_the_feature_lists():
    for model, names in ((CAL.CURVE_MODEL, CAL.CURVE_FEATURES),
                         (CAL.SURFACE_MODEL, CAL.SURFACE_FEATURES)):
        assert model is not None
        assert model["features"] == list(names)
        assert names[model["split"]] == "old_doubt"
        assert 0.0 < model["threshold"] < 1.0
        for m in model["models"]:
            assert len(m["weights"]) == len(m["mean"]) == len(m["scale"]) == len(names)


def test_curve_features_see_a_step_and_a_jump_only_beyond_them():
    n = 60
    along = np.arange(n)
    across = 100.0 + 0.2 * along
    across[45:] += 9.0  # a step the march crossed without a jump (forward of the seed)
    across[:10] -= 7.0  # and one backward of it
    flags = np.zeros(n, np.uint8)
    flags[30] = _names.FLAG_JUMP
    j = type("J", (), {"position": 29.5, "margin": 0.05})()
    f = CAL.curve_features(np.full(n, 0.7), np.full(n, 0.9), np.full(n, 0.9), along,
                           across, flags, 20, CAL.CurveDoubt(np.zeros(n, bool), [j], 5))
    ix = {k: i for i, k in enumerate(CAL.CURVE_FEATURES)}
    assert f.shape == (n, len(CAL.CURVE_FEATURES))
    st = f[:, ix["step_passed"]]
    assert st[10:45].max() < 0.5 and st[45:].min() >= 5 and st[:10].min() >= 5  # capped
    jp = f[:, ix["jumps_passed"]]
    assert not jp[:30].any() and (jp[30:] == 1).all()
    mp = f[:, ix["margin_passed"]]
    assert (mp[:30] == 2.0).all() and np.allclose(mp[30:], 0.05)
    # the flagged point is its own nearest flag
    assert f[30, ix["near_flag"]] == 1.0 and f[30, ix["flagged"]] == 1.0


def test_surface_features_cut_off_the_far_side_of_a_step():
    z = np.fromfunction(lambda i, j: 50 + 0.1 * i + 0.05 * j, (30, 20))
    z[20:] += 6.0  # a step between ilines 19 and 20
    f = CAL.surface_features(z, np.full(z.shape, 0.9), np.ones(z.shape),
                             np.full(z.shape, 0.8), np.zeros(z.shape, np.uint8),
                             np.zeros(z.shape, bool), (5, 10))
    cut = f[..., CAL.SURFACE_FEATURES.index("step_cut")]
    assert not cut[:18].any() and cut[21:].all()


def test_curve_doubt_flags_are_the_points_below_the_threshold():
    sec = seismic_section(160, 240, noise=0.3, fault_throw=17.0, fault_trace=100,
                          n_reflectors=4, seed=11)
    da = sec.to_dataarray()
    ok_all, conf_all, un_all = [], [], []
    for r in range(sec.horizons.shape[0]):
        j = 40
        c = horizon.trace_curve(da, {"xline": int(da.xline[j]),
                                     "twt": float(4.0 * sec.horizons[r, j])})
        conf = c.confidence
        assert np.all((conf >= 0) & (conf <= 1))
        other = (c.flags & ~np.uint8(_names.FLAG_DOUBT)) != 0
        doubt = (c.flags & _names.FLAG_DOUBT) != 0
        if not c.info["polarity_doubt"]:
            seed = c.along == j
            expect = (conf < CAL.CURVE_MODEL["threshold"]) & ~other
            np.testing.assert_array_equal(doubt[~seed], expect[~seed])
        ok_all.append(np.abs(c.across - sec.horizons[r, c.along]) <= 1)
        conf_all.append(conf)
        un_all.append(c.flags == 0)
    ok, conf, un = map(np.concatenate, (ok_all, conf_all, un_all))
    # right more often where the confidence is higher; unflagged points right
    assert ok[conf >= 0.9].mean() > ok[conf < 0.9].mean()
    assert ok[un].mean() >= 0.98


def test_surface_confidence_is_a_probability_and_doubt_marks_the_low_ones():
    v = seismic_volume(24, 24, 120, noise=0.2, n_reflectors=3, fault_throw=12.0,
                       fault_iline=15, seed=3)
    s = horizon.trace_surface(v.to_dataarray(), (5, 12, float(v.horizons[1, 5, 12])),
                              workers=1)
    traced = np.isfinite(s.sample_index)
    c = s.confidence[traced]
    assert np.all((c >= 0) & (c <= 1))
    doubt = ((s.flags & _names.FLAG_DOUBT) != 0)[traced]
    other = ((s.flags & ~np.uint16(_names.FLAG_DOUBT)) != 0)[traced]
    low = (c < CAL.SURFACE_MODEL["threshold"]) & ~other
    seed = np.zeros(s.sample_index.shape, bool)
    seed[5, 12] = True
    low &= ~seed[traced]
    # every unflagged-otherwise point below the threshold is doubtful; with keep_old,
    # the old rule's points stay doubtful too, else nothing else is
    assert np.all(doubt[low])
    if not CAL.SURFACE_MODEL.get("keep_old"):
        np.testing.assert_array_equal(doubt, low)
    # the confidence says what the flags say: the doubtful points are less sure
    if doubt.any() and (~doubt & ~other).any():
        assert c[doubt].mean() < c[~doubt & ~other].mean()


def _jump(position, margin, direction=1, **info):
    from horizon.faults import Jump

    return Jump(position=position, zone=(int(position), int(position) + 1), throw=8.0,
                margin=margin, split=False, candidates=(8.0, -3.0), retraced=False,
                direction=direction, info=info)


def test_crossing_features_are_those_of_the_last_crossing_before_each_point():
    along = np.arange(100)
    t_seed = 50
    jumps = [_jump(70.5, 0.4, warp_throw=8.0, warp_margin=0.3, ncc_throw=8.0,
                   credible=True),
             _jump(85.5, 2.5, warp_throw=5.0, warp_margin=0.6, ncc_throw=8.0,
                   credible=True),
             _jump(20.5, 0.1, direction=-1, credible=False)]
    glob = _jump(30.5, 0.2, direction=-1, source="global")
    glob.candidates = (4.0, 1.0, -6.0)
    jumps.append(glob)
    f = dict(zip(CAL.CURVE_FEATURES[15:23], CAL.crossing_features(along, t_seed, jumps),
                 strict=True))
    near, marg = f["cross_near"], f["cross_margin"]
    # between the seed and the first crossings either side: no crossing
    mid = (along > 30) & (along < 71)
    assert (near[mid] == 0).all() and (marg[mid] == 2.0).all()
    assert (f["warp_agree"][mid] == 1).all() and (f["cross_candidates"][mid] == 0).all()
    # past the first forward crossing: its margin, its agreeing warping view
    a = (along >= 71) & (along <= 85)
    assert np.allclose(marg[a], 0.4) and np.allclose(f["warp_margin"][a], 0.3)
    assert (f["warp_agree"][a] == 1).all() and (f["warp_seen"][a] == 1).all()
    np.testing.assert_allclose(near[a], np.exp(-(along[a] - 70.5) / 10.0))
    assert (f["cross_credible"][a] == 1).all() and (f["cross_global"][a] == 0).all()
    # past the second: the nearer one, margin capped at 2, the views disagree by 3
    b = along >= 86
    assert np.allclose(marg[b], 2.0) and np.allclose(f["warp_margin"][b], 0.6)
    assert (f["warp_agree"][b] == 0).all()
    np.testing.assert_allclose(near[b], np.exp(-(along[b] - 85.5) / 10.0))
    # backward: the global step's crossing (3 candidates) first, then the gate's
    # non-credible one, which had no warping view
    g = (along <= 30) & (along >= 21)
    assert np.allclose(marg[g], 0.2) and (f["cross_global"][g] == 1).all()
    assert (f["cross_candidates"][g] == 3).all() and (f["cross_credible"][g] == 1).all()
    h = along <= 20
    assert np.allclose(marg[h], 0.1) and (f["cross_credible"][h] == 0).all()
    assert (f["warp_seen"][h] == 0).all() and (f["warp_agree"][h] == 0.5).all()
    assert (f["warp_margin"][h] == 0).all() and (f["cross_candidates"][h] == 2).all()


def test_points_past_a_break_left_to_the_march_count_it():
    n, t_seed = 80, 40
    along = np.arange(n)
    f = CAL.curve_features(np.full(n, 0.7), np.full(n, 0.9), np.full(n, 0.9), along,
                           100.0 + 0.1 * along, np.zeros(n, np.uint8), t_seed,
                           CAL.CurveDoubt(np.zeros(n, bool), [], 5, breaks=[55, 60, 12]))
    ix = {k: i for i, k in enumerate(CAL.CURVE_FEATURES)}
    cnt, near = f[:, ix["breaks_left"]], f[:, ix["break_near"]]
    # forward: the break at trace 55 lies between 54 and 55
    assert (cnt[13:55] == 0).all() and (near[13:55] == 0).all()
    assert (cnt[55:60] == 1).all() and (cnt[60:] == 2).all()
    assert near[55] == pytest.approx(np.exp(-0.05)) and near[60] == near[55]
    assert near[59] == pytest.approx(np.exp(-0.45))
    # backward: the break at 12 lies between 12 and 13
    assert (cnt[:13] == 1).all() and near[12] == pytest.approx(np.exp(-0.05))
    # no breaks: nothing
    g = CAL.curve_features(np.full(n, 0.7), np.full(n, 0.9), np.full(n, 0.9), along,
                           100.0 + 0.1 * along, np.zeros(n, np.uint8), t_seed,
                           CAL.CurveDoubt(np.zeros(n, bool), [], 5))
    assert not g[:, ix["breaks_left"]].any() and not g[:, ix["break_near"]].any()


def test_a_traced_fault_crossing_carries_its_views_into_the_features():
    sec = seismic_section(200, 240, noise=0.1, fault_throw=17.0, fault_trace=110,
                          n_reflectors=4, seed=11)
    da = sec.to_dataarray()
    j0 = 40
    c = horizon.trace_curve(da, {"xline": int(da.xline[j0]),
                                 "twt": float(4.0 * sec.horizons[1, j0])})
    jumps = [j for j in c.fault_jumps
             if j.position > j0 and j.info.get("warp_margin") is not None]
    assert jumps, "the warping view ran at the fault"
    with_view = jumps[0]
    # the tracer reports both views' throws
    assert isinstance(with_view.info["ncc_throw"], float)
    f = CAL.curve_features(c.confidence, c.similarity, c.anchor_similarity, c.along,
                           c.across, c.flags, j0,
                           CAL.CurveDoubt(np.zeros(c.along.size, bool), c.fault_jumps, 5))
    ix = {k: i for i, k in enumerate(CAL.CURVE_FEATURES)}
    # the first points past the crossing get its margin and its warping view
    pos = with_view.position
    nearest = [q.position for q in c.fault_jumps if q.position > j0]
    past = (c.along > pos) & (c.along < min([q for q in nearest if q > pos],
                                            default=np.inf))
    assert past.any()
    np.testing.assert_allclose(f[past, ix["cross_margin"]],
                               np.clip(with_view.margin, 0, 2))
    np.testing.assert_allclose(f[past, ix["warp_margin"]],
                               min(with_view.info["warp_margin"], 1.0))
    agree = abs(with_view.info["warp_throw"] - with_view.info["ncc_throw"]) <= 1
    assert (f[past, ix["warp_agree"]] == float(agree)).all()
    k = int(np.argmin(np.where(past, c.along, np.inf)))
    assert f[k, ix["cross_near"]] == pytest.approx(np.exp(-(c.along[k] - pos) / 10))
    # before it (between the seed and the crossing): no crossing
    before = (c.along >= j0) & (c.along < pos)
    assert (f[before, ix["cross_near"]] == 0).all()


def test_bucket_table_counts_each_bucket():
    conf = np.array([0.1, 0.6, 0.6, 0.85, 0.97, 0.99, 1.0, 0.98])
    right = np.array([0, 1, 0, 1, 1, 1, 1, 0], bool)
    rows = CAL.bucket_table(conf, right)
    assert rows == [[0.0, 0.5, 1, 0.0], [0.5, 0.8, 2, 0.5], [0.8, 0.9, 1, 1.0],
                    [0.95, 0.98, 1, 1.0], [0.98, 1.0, 3, 0.6667]]
    assert "| 0.50–0.80 | 2 | 0.500 |" in CAL.format_table(rows).splitlines()
    with pytest.raises(horizon.errors.ParameterError, match="one value of each"):
        CAL.bucket_table(conf, right[:3])


def _load(path):
    """The written table module, loaded as horizon.calibration imports its own."""
    import importlib.util

    spec = importlib.util.spec_from_file_location("_written_table", path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_the_calibration_table_round_trips_through_the_written_file(tmp_path):
    from benchmarks import fit_calibration as FC

    rows = CAL.bucket_table(np.linspace(0, 1, 50), np.arange(50) % 3 > 0)
    curve = {"split": 6, "models": [{"mean": [0.1234567891], "scale": [1.0],
                                     "weights": [-0.5], "bias": 2.0}],
             "threshold": 0.98, "features": ["tall"], "table": rows}
    path = tmp_path / "_table.py"
    FC.write_table({"curve": curve, "surface": None}, path)
    ns = _load(path)
    assert ns.SURFACE_MODEL is None
    back = ns.CURVE_MODEL
    assert back["table"] == rows and back["threshold"] == 0.98
    assert back["models"][0]["mean"] == [0.123457]  # rounded to 6 digits
    # and again: the written text is a fixed point
    FC.write_table({"curve": back, "surface": None}, path)
    assert _load(path).CURVE_MODEL == back
    assert not list(tmp_path.glob("*.tmp"))


def test_the_cli_prints_the_stored_calibration_table(capsys, monkeypatch):
    from horizon.cli import main

    rows = [[0.0, 0.5, 10, 0.3], [0.98, 1.0, 90, 0.995]]
    monkeypatch.setattr(CAL, "CURVE_MODEL", {**CAL.CURVE_MODEL, "table": rows})
    monkeypatch.setattr(CAL, "SURFACE_MODEL", {**CAL.SURFACE_MODEL, "table": []})
    assert main(["calibration"]) == 0
    out = capsys.readouterr().out
    assert "| 0.98–1.00 | 90 | 0.995 |" in out and "(100)" in out
    assert "surface: no calibration table stored" in out
    assert CAL.calibration_table("curve") == rows
    with pytest.raises(horizon.errors.ParameterError, match="not one of"):
        CAL.calibration_table("volume")


def test_the_breaks_the_consensus_left_to_the_march_reach_the_features():
    from horizon import faults

    sec = seismic_section(200, 240, noise=0.4, fault_throw=17.0, fault_trace=110,
                          n_reflectors=4, seed=5)
    da = sec.to_dataarray()
    j0 = 40
    with faults.record() as recs:
        c = horizon.trace_curve(da, {"xline": int(da.xline[j0]),
                                     "twt": float(4.0 * sec.horizons[1, j0])})
    left = c.info["breaks_left"]
    assert left, "the consensus left a break to the march here"
    # each is a break the consensus was asked about and answered with no jump
    asked = {j0 + q["direction"] * q["kb"] for q in recs
             if q["kind"] == "crossing" and q["jump"] is None}
    assert set(left) <= asked
    ix = {k: i for i, k in enumerate(CAL.CURVE_FEATURES)}
    f = CAL.curve_features(c.confidence, c.similarity, c.anchor_similarity, c.along,
                           c.across, c.flags, j0,
                           CAL.CurveDoubt(np.zeros(c.along.size, bool), c.fault_jumps, 5,
                                          breaks=left))
    b = min(x for x in left if x > j0)
    cnt = f[:, ix["breaks_left"]]
    assert (cnt[(c.along >= j0) & (c.along < b)] == 0).all()
    assert (cnt[c.along >= b] >= 1).all()
