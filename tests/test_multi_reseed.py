"""The reseed of far patches (horizon.multi_reseed): the arbiter takes the second trace
where its tall windows match the references better at every height and the isochrons
do not object, and trace_surfaces runs it only when asked."""

import numpy as np
import pytest

import horizon.multi_reseed as RS


def _volume(ni=30, nx=30, ns=200, seed=0):
    """One random band-limited reflectivity trace repeated everywhere (flat layers)."""
    rng = np.random.default_rng(seed)
    r = rng.standard_normal(ns + 20)
    k = np.exp(-0.5 * (np.arange(-6, 7) / 2.0) ** 2) * np.cos(np.arange(-6, 7) * 0.9)
    tr = np.convolve(r, k, mode="same")[10:10 + ns]
    return np.broadcast_to(tr, (ni, nx, ns)).copy(), tr


def test_iso_step_measures_the_isochron_jump_across_a_part_edge():
    z = np.full((20, 20), 50.0)
    zq = np.full((20, 20), 80.0)
    part = np.zeros((20, 20), bool)
    part[5:15, 5:15] = True
    assert RS.iso_step(z, zq, part) == 0.0
    z2 = z.copy()
    z2[part] += 7.0
    assert RS.iso_step(z2, zq, part) == pytest.approx(7.0)
    assert np.isnan(RS.iso_step(z2, np.full((20, 20), np.nan), part))


def test_judge_part_takes_the_trace_the_windows_favour():
    vol, tr = _volume()
    right = float(60 + np.argmax(tr[60:70]))  # a peak
    wrong = right + 23.0  # another event
    z_right = np.full(vol.shape[:2], right)
    part = np.zeros(vol.shape[:2], bool)
    part[10:25, 12:28] = True
    zc = np.where(part, wrong, right)  # the first trace went wrong on the part
    refs = [(3, 3, right), (5, 2, right)]
    rec = RS.judge_part(vol, zc, z_right, part, refs, [], 4, 8.0)
    assert rec["take"] and all(b - a >= RS.MARGIN for a, b in rec["scores"])
    # the other way round (the second trace is the wrong one): refused
    assert not RS.judge_part(vol, z_right, zc, part, refs, [], 4, 8.0)["take"]
    # an other horizon that keeps the first trace's isochron continuous (it took the
    # same path) outvotes none: one against, none for -> refused
    other_same_path = np.where(part, wrong + 30.0, right + 30.0)
    rec = RS.judge_part(vol, zc, z_right, part, refs, [other_same_path], 4, 8.0)
    assert not rec["take"] and rec["iso"][0][1] > rec["iso"][0][0]
    # a right other horizon supports the second trace
    rec = RS.judge_part(vol, zc, z_right, part, refs, [z_right + 30.0], 4, 8.0)
    assert rec["take"]


def test_far_patches_are_the_large_ones_touching_the_seed_patch():
    from types import SimpleNamespace

    z = np.full((30, 30), 50.0)
    z[:, 20:] += 12.0  # a step: a far patch of 300 points
    z[0:3, 0:3] += 30.0  # a small one (9 points)
    s = SimpleNamespace(sample_index=z, seed_index=(15, 5, 50.0))
    seed_p, far = RS._far_patches(s, 4.0)
    assert seed_p[15, 5] and not seed_p[:, 20:].any()
    assert len(far) == 1 and far[0][0].sum() == 300
    border = far[0][1]
    assert border.any() and (np.nonzero(border)[1] < 20 + RS.BORDER).all()


@pytest.mark.parametrize("on", [False, True])
def test_trace_surfaces_with_the_reseed(on, monkeypatch):
    import horizon
    from horizon.synthetic import seismic_volume

    v = seismic_volume(24, 24, 200, n_reflectors=3, noise=0.05, seed=2,
                       reflectivity="layered", dip=0.0, fault_throw=9.0, fault_iline=12)
    H = np.asarray(v.horizons, float)
    seeds = [(6, 12, float(H[k, 6, 12])) for k in (0, 1)]
    monkeypatch.setattr(RS, "RESEED", on)
    monkeypatch.setattr(RS, "MIN_PATCH", 20)
    res = horizon.trace_surfaces(np.asarray(v.data), seeds, workers=1)
    assert res.crossings() == 0
    assert ("reseed" in res.info) == on
    if on:
        assert len(res.info["reseed"]) == 2
        assert all(set(r) == {"reseeds", "parts", "taken", "points"}
                   for r in res.info["reseed"])


def test_trace_surfaces_with_the_check_and_the_reseed(monkeypatch):
    """Both set stages on (multi._before_joint: the check, then the reseed from what
    it left): no crossing, both records, no kept map in any info."""
    import horizon
    import horizon.multi_global as MG
    from horizon.synthetic import seismic_volume

    v = seismic_volume(24, 24, 200, n_reflectors=3, noise=0.05, seed=2,
                       reflectivity="layered", dip=0.0, fault_throw=9.0, fault_iline=12)
    H = np.asarray(v.horizons, float)
    seeds = [(6, 12, float(H[k, 6, 12])) for k in (0, 1, 2)]
    monkeypatch.setattr(RS, "RESEED", True)
    monkeypatch.setattr(RS, "MIN_PATCH", 20)
    monkeypatch.setattr(MG, "GLOBAL_CHECK", True)
    res = horizon.trace_surfaces(np.asarray(v.data), seeds, workers=1)
    assert res.crossings() == 0
    assert len(res.info["reseed"]) == 3 and len(res.info["global_undone"]) == 3
    for s in res.independent + res.surfaces:
        assert "before" not in (s.info.get("global_step") or {})
