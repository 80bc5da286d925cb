"""The set-level throw consistency of several horizons (horizon.multi_throws): a horizon
whose throw across a fault disagrees with the set's is moved back, a consistent set is
left alone, and two horizons that disagree are told apart by their data."""

import numpy as np
import pytest

import horizon.multi_joint as MJ
import horizon.multi_throws as MT
from horizon.synthetic import Fault, seismic_volume


@pytest.fixture(scope="module")
def faulted():
    """Three horizons, one near-vertical fault with a throw of 12 samples across the
    xlines (at xline ~20): the seed side is xline < 20."""
    v = seismic_volume(24, 40, 200, n_reflectors=3, noise=0.05, seed=3,
                       reflectivity="layered", amplitude_fold=0.0, dip=0.0,
                       faults=[Fault(12.0, kind="normal", dip=0.0, azimuth=90.0,
                                     position=(12.0, 20.0))])
    H = np.asarray(v.horizons, float)
    assert np.isfinite(H).all()
    vol = np.asarray(v.data, np.float64)
    return vol, H, float(v.period_samples)


def _run(vol, Z, P, **kw):
    H = Z.shape[0]
    Z = Z.copy()
    C = np.full(Z.shape, 0.9)
    F = np.zeros(Z.shape, np.uint16)
    # reference waveforms from the (right) seed side of every horizon
    use = np.zeros(Z.shape, bool)
    use[:, :, :16] = True
    refs = MJ._LazyRefs(vol, Z.copy(), use, [8] * H)
    seeds = [(12, 2)] * H
    info = MT.set_throws(vol, Z, C, F, [P] * H, refs, seeds, **kw)
    return Z, C, F, info


def _far(H):
    """The traces past the fault on every horizon (its trace plus a margin)."""
    step = np.abs(np.diff(H, axis=2)).max(axis=(0, 1))
    x = int(np.argmax(step)) + 1
    far = np.zeros(H.shape[1:], bool)
    far[:, x:] = True
    return far, x


def test_the_fault_is_where_the_truths_step(faulted):
    _vol, H, P = faulted
    _far_mask, x = _far(H)
    assert 17 <= x <= 23
    # every horizon takes the same throw (the premise of the stage)
    throws = H[:, :, x + 2] - H[:, :, x - 3]
    assert np.ptp(np.median(throws, axis=1)) < 0.5 * P
    lab, nearest, n = MT.set_blocks(H, [P] * 3, 0.5, 30)
    assert n == 2 and lab[0, 0] != lab[0, -1] and (lab >= 0).all()
    assert np.array_equal(nearest, lab)


def test_a_horizon_one_cycle_off_past_the_fault_is_moved_back(faulted):
    vol, H, P = faulted
    far, _x = _far(H)
    Z = H.copy()
    Z[1][far] += round(P)  # the middle horizon took the throw less a cycle
    out, C, F, info = _run(vol, Z, P)
    err = np.abs(out[1] - H[1])
    assert info["throw_blocks"][1] == 1 and info["throw_moved"][1] >= far.sum() * 0.9
    assert np.mean(err[far] <= 1) >= 0.95
    assert np.array_equal(out[[0, 2]], H[[0, 2]])  # the others stay
    assert np.array_equal(out[1][~far], H[1][~far])  # the seed side stays
    assert (F[1][far] & MT.FLAG_NEIGHBOUR).any() and C[1][far].max() <= 0.45
    assert (np.diff(out, axis=0) > 0).all()  # order kept


def test_a_consistent_set_is_unchanged(faulted):
    vol, H, P = faulted
    out, C, F, info = _run(vol, H, P)
    assert np.array_equal(out, H)
    assert not F.any() and (C == 0.9).all()
    assert sum(info["throw_moved"]) == 0 and sum(info["throw_refused"]) == 0


def test_two_horizons_the_data_decide(faulted):
    """With only one other horizon the consensus is split: the data choose which of
    the two to move (``pair_gain``), or nothing moves (None) and the block can be
    flagged split."""
    vol, H, P = faulted
    far, _x = _far(H)
    Z = H[:2].copy()
    Z[0][far] -= round(P)
    out, _C, _F, info = _run(vol, Z, P)
    assert np.mean(np.abs(out[0] - H[0])[far] <= 1) >= 0.95
    assert np.array_equal(out[1], H[1])
    out, _C, F, info = _run(vol, Z, P, pair_gain=None, flag_split=True)
    assert np.array_equal(out, Z)
    assert info["throw_split"][0] > 0 and (F[0][far] & MT.FLAG_SPLIT).all()


def test_narrow_blocks_take_no_part():
    """A sliver between the traces of a fault on two horizons (a dipping plane) is no
    block with ``min_width``; its points go with the nearest block."""
    Z = np.zeros((2, 20, 30))
    Z[0][:, 14:] += 10.0  # the upper horizon steps at xline 14
    Z[1][:, 17:] += 10.0  # the lower one at 17
    Z[1] += 40.0
    lab, _near, _n = MT.set_blocks(Z, [6.0, 6.0], 0.5, 30)
    assert len(np.unique(lab)) == 3
    lab, near, _n = MT.set_blocks(Z, [6.0, 6.0], 0.5, 30, min_width=3.0)
    assert (lab[:, 14:17] == -1).all() and len(np.unique(lab[lab >= 0])) == 2
    assert (near >= 0).all() and (near[:, :14] == lab[0, 0]).all()


def test_the_joint_step_runs_the_stage(faulted):
    """Through joint_step (trace_surfaces' settings): the middle horizon missed the
    throw (flat across the fault: one patch of its own, so the joint patch offsets
    cannot move it) and comes back with the stage, not without it; no crossings."""
    from test_multi_protect import _surface

    vol, H, P = faulted
    far, _x = _far(H)
    Z = H.copy()
    Z[1][far] -= 12.0
    ev = ["peak"] * 3
    surfs = [_surface(Z[r], np.full(Z[r].shape, 0.9), P, ev[r], (12, 2)) for r in range(3)]
    allowed = np.ones(H.shape[1:], bool)
    res = {}
    for on in (False, True):
        out, _C, _F, info = MJ.joint_step(vol, surfs, ev, allowed=allowed,
                                          min_separation=1.0, agree_fraction=0.5,
                                          throws=on)
        res[on] = out
        assert (np.diff(out, axis=0)[np.isfinite(np.diff(out, axis=0))] > 0).all()
        assert ("throw_blocks" in info) == on
    assert info["throw_blocks"][1] >= 1 and sum(info["throw_blocks"]) == info[
        "throw_blocks"][1]
    assert np.mean(np.abs(res[True][1] - H[1])[far] <= 1) >= 0.95
    assert np.mean(np.abs(res[False][1] - H[1])[far] <= 1) < 0.9


def _smear(z, x, w):
    """``z`` (il, xl) with its step at xline ``x`` spread linearly over ``w`` xlines."""
    out = z.copy()
    a, b = x - w // 2, x + w - w // 2
    lo, hi = z[:, a - 1], z[:, b]
    for c in range(a, b):
        t = (c - a + 1) / (w + 1)
        out[:, c] = lo + t * (hi - lo)
    return out


def test_isochron_ramps_cut_a_smeared_throw_only():
    """A throw smeared over 12 traces on one horizon, none on the other: the steps
    inside the ramp are cut with a half span that spans it, none elsewhere, and a
    constant isochron (both horizons ramp alike) cuts nothing."""
    Z = np.zeros((2, 10, 40))
    Z[1] += 30.0
    Z[0][:, 20:] += 12.0
    Z[0] = _smear(Z[0], 20, 12)
    kd, kr = MT.isochron_ramps(Z, [10.0, 10.0], (4,), 0.5)
    assert kd.all()
    cut = ~kr[0]
    assert cut.any() and (~kr[:, :8]).sum() == 0 and (~kr[:, 33:]).sum() == 0
    assert np.array_equal(~kr, np.repeat(cut[None], 10, axis=0))
    Z[1] = Z[0] + 30.0
    kd, kr = MT.isochron_ramps(Z, [10.0, 10.0], (4, 8), 0.5)
    assert kd.all() and kr.all()


def _ricker_volume(H, period, noise=0.05, seed=0):
    """Traces of Ricker wavelets (``period`` samples) at the horizons ``H`` (n_h, il,
    xl), plus white noise: a volume whose events sit exactly at ``H``."""
    rng = np.random.default_rng(seed)
    t = np.arange(160, dtype=float)
    vol = rng.normal(0, noise, H.shape[1:] + (t.size,))
    a = (np.pi / period) ** 2
    for r, amp in enumerate((1.0, -0.8, 0.9)[: H.shape[0]]):
        d2 = (t[None, None, :] - H[r][..., None]) ** 2
        vol += amp * (1 - 2 * a * d2) * np.exp(-a * d2)
    return vol


def test_ramp_cuts_let_the_set_move_a_horizon_that_ramped_flat():
    """Every horizon crosses a fault (throw 12 samples) over a 12-trace ramp, so none
    steps by half a period between neighbouring traces; the middle one ramped with the
    regional dip and missed the throw. The steps alone make one set block and nothing
    moves; with the ramp cuts the far side is a block and the middle horizon is moved
    back by the others' consensus."""
    P = 10.0
    ii, jj = np.meshgrid(np.arange(24), np.arange(48), indexing="ij")
    H = np.stack([40.0 + 0.1 * ii + 0.05 * jj + off for off in (0.0, 30.0, 60.0)])
    far = jj >= 24
    H[:, far] += 12.0
    Z = np.stack([_smear(H[r], 24, 12) for r in range(3)])
    vol = _ricker_volume(Z, P)
    wrong = H[1].copy()
    wrong[far] -= 12.0
    Z[1] = _smear(wrong, 24, 12)
    assert np.abs(np.diff(Z, axis=2)).max() < 0.5 * P
    out, _C, _F, info = _run(vol, Z, P)
    assert sum(info["throw_blocks"]) == 0 and np.array_equal(out, Z)
    kd, kr = MT.isochron_ramps(H[[0, 2]], [P, P], (4, 8), 0.5)  # parallel: no cut
    assert kd.all() and kr.all()
    clear = far & (jj >= 32)
    out, _C, F, info = _run(vol, Z, P, ramp_halves=(4, 8))
    assert info["throw_blocks"][1] == 1 and sum(info["throw_blocks"]) == 1
    assert np.mean(np.abs(out[1] - H[1])[clear] <= 1) >= 0.95
    assert np.array_equal(out[[0, 2]], Z[[0, 2]])
    assert np.array_equal(out[1][~far], Z[1][~far])
    assert (np.diff(out, axis=0) > 0).all()
