"""The set's check of each horizon's global step (horizon.multi_global): a move that
breaks the isochrons to the other horizons is put back, a move that mends them is kept,
and the points put back are held after the joint step."""

from types import SimpleNamespace

import numpy as np
import pytest

import horizon.globalsurf as GS
import horizon.multi_global as MG
from horizon._names import FLAG_NEIGHBOUR


def _set(P=10.0):
    """Three parallel, gently dipping horizons (40 x 50 traces), 30 samples apart."""
    ii, jj = np.meshgrid(np.arange(40), np.arange(50), indexing="ij")
    base = 50.0 + 0.1 * ii + 0.05 * jj
    return np.stack([base, base + 30.0, base + 60.0]), ii, jj


def test_a_move_that_breaks_the_isochrons_is_undone():
    Z, ii, jj = _set()
    part = (ii >= 10) & (ii < 25) & (jj >= 20) & (jj < 40)
    pre = Z[1].copy()  # the march had it right
    post = Z[1].copy()
    post[part] += 10.0  # the global step moved the part a period down
    m, parts = MG.undo_global_moves(pre, post, 10.0, [Z[0], Z[2]])
    assert parts == 1 and np.array_equal(m, part)


def test_a_move_that_mends_the_isochrons_is_kept():
    Z, ii, jj = _set()
    part = (ii >= 10) & (ii < 25) & (jj >= 20) & (jj < 40)
    pre = Z[1].copy()
    pre[part] -= 10.0  # the march skipped a cycle; the global step put it back
    m, parts = MG.undo_global_moves(pre, Z[1], 10.0, [Z[0], Z[2]])
    assert parts == 0 and not m.any()
    # a part smaller than min_points is left alone, and without others nothing moves
    post = Z[1].copy()
    small = (ii >= 10) & (ii < 14) & (jj >= 20) & (jj < 25)
    post[small] += 10.0
    assert not MG.undo_global_moves(Z[1], post, 10.0, [Z[0], Z[2]], min_points=30)[0].any()
    assert MG.undo_global_moves(Z[1], post, 10.0, [Z[0], Z[2]], min_points=10)[1] == 1
    assert not MG.undo_global_moves(Z[1], post, 10.0, [], min_points=10)[0].any()


def _surf(z):
    return SimpleNamespace(sample_index=z, period=10.0, flags=np.zeros(z.shape, np.uint8),
                           confidence=np.full(z.shape, 0.8))


def test_check_set_puts_back_flags_and_holds(monkeypatch):
    from dataclasses import replace as dc_replace

    Z, ii, jj = _set()
    part = (ii >= 10) & (ii < 25) & (jj >= 20) & (jj < 40)
    post = Z.copy()
    post[1][part] += 10.0
    single = [_surf(post[k]) for k in range(3)]
    # SimpleNamespace has no dataclass replace: stand in for it
    monkeypatch.setattr("dataclasses.replace", lambda s, **kw: SimpleNamespace(
        **{**vars(s), **kw}))
    out, info = MG.check_set(single, [Z[0], Z[1], Z[2]])
    monkeypatch.setattr("dataclasses.replace", dc_replace)
    assert info["global_undone"] == [0, int(part.sum()), 0]
    assert np.array_equal(out[1].sample_index, Z[1])
    assert (out[1].flags[part] & FLAG_NEIGHBOUR).all() and not out[1].flags[~part].any()
    assert np.allclose(out[1].confidence[part], 0.4) and out[0] is single[0]
    # the joint step moved the part again: held where the check put it, order enforced
    J = post.copy()
    C = np.full(J.shape, 0.8)
    F = np.zeros(J.shape, np.uint16)
    J[2][0, 0] = J[1][0, 0] - 5.0  # a crossing elsewhere, removed by the order
    info = {"removed_for_order": [0, 0, 0]}
    MG.hold_undone(J, C, F, single, out, 1.0, info)
    assert np.array_equal(J[1][part], Z[1][part])
    assert (F[1][part] & FLAG_NEIGHBOUR).all()
    assert sum(info["removed_for_order"]) == 1 and np.isnan(J[:, 0, 0]).sum() == 1


def test_the_kept_shift_gives_the_surface_before_the_global_step(monkeypatch):
    """trace_surface(_shared={"keep_global_before": True}) keeps the surface the global
    step was given, exactly (recorded here around the step); without the request
    nothing is kept, and the surface is the same."""
    import horizon.surface as S
    from horizon.synthetic import seismic_volume

    v = seismic_volume(30, 26, 160, n_reflectors=3, noise=0.05, seed=4,
                       reflectivity="layered", fault_throw=9.0, fault_iline=14)
    H = np.asarray(v.horizons, float)
    seed = (6, 6, float(H[1, 6, 6]))
    ev = "peak" if v.polarity[1] > 0 else "trough"
    seen = []
    inner = GS.global_step

    def recorded(z, *a, **kw):
        seen.append(np.array(z, copy=True))
        return inner(z, *a, **kw)

    monkeypatch.setattr(GS, "global_step", recorded)
    data = np.asarray(v.data)
    kept = S.trace_surface(data, seed, event=ev, workers=1,
                                 _shared={"keep_global_before": True})
    plain = S.trace_surface(data, seed, event=ev, workers=1)
    assert len(seen) == 2 and "before" not in plain.info["global_step"]
    np.testing.assert_array_equal(kept.sample_index, plain.sample_index)
    np.testing.assert_array_equal(MG.pre_global(kept), seen[0])
    assert not np.array_equal(seen[0], kept.sample_index, equal_nan=True)  # it moved
    assert MG.pre_global(plain) is None
    # through a roi (the cropped path) it is padded to the whole grid
    roi = S.trace_surface(data, seed, event=ev, workers=1, roi=(0, 29, 0, 19),
                          _shared={"keep_global_before": True})
    before = MG.pre_global(roi)
    assert before.shape == kept.sample_index.shape and np.isnan(before[:, 20:]).all()
    MG.drop_before(kept)
    assert "before" not in kept.info["global_step"]


def test_the_every_rule_needs_two_others_that_all_break():
    """A part moved a period: with the "every" rule it is undone only when its isochron
    to each of at least two other horizons steps; one other, or one of two that moved
    with it (a wrong neighbour), leaves it as the step made it. The weighted rule
    undoes the one-other case."""
    Z, ii, jj = _set()
    part = (ii >= 10) & (ii < 25) & (jj >= 20) & (jj < 40)
    post = Z[1].copy()
    post[part] += 10.0
    assert MG.GLOBAL_CHECK_RULE == "every"
    assert MG.undo_global_moves(Z[1], post, 10.0, [Z[0], Z[2]])[1] == 1
    assert MG.undo_global_moves(Z[1], post, 10.0, [Z[0]])[1] == 0
    z0 = Z[0].copy()
    z0[part] += 10.0  # the top horizon took the same move
    assert MG.undo_global_moves(Z[1], post, 10.0, [z0, Z[2]])[1] == 0
    old = MG.GLOBAL_CHECK_RULE
    try:
        MG.GLOBAL_CHECK_RULE = "weighted"
        assert MG.undo_global_moves(Z[1], post, 10.0, [Z[0]])[1] == 1
    finally:
        MG.GLOBAL_CHECK_RULE = old


@pytest.mark.parametrize("on", [False, True])
def test_trace_surfaces_with_the_check(on, monkeypatch):
    """Through trace_surfaces: on, the record has the check's counts and every
    horizon's global step was seen; the result has no crossing either way."""
    import horizon
    from horizon.synthetic import seismic_volume

    v = seismic_volume(24, 24, 200, n_reflectors=3, noise=0.05, seed=2,
                       reflectivity="layered", dip=0.0)
    H = np.asarray(v.horizons, float)
    seeds = [(12, 12, float(H[k, 12, 12])) for k in (0, 1)]
    monkeypatch.setattr(MG, "GLOBAL_CHECK", on)
    res = horizon.trace_surfaces(np.asarray(v.data), seeds, workers=1)
    assert res.crossings() == 0
    assert ("global_undone" in res.info) == on
    for s in res.independent + res.surfaces:  # no surface map left in any info
        assert "before" not in (s.info.get("global_step") or {})
