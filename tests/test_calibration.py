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
                           across, flags, 20, np.zeros(n, bool), [j], 5, False)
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
