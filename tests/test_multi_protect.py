"""The joint step of several horizons across faults: points joined to their seed by
steps the data allow are not moved, and the other moves are checked against them with
tall windows (horizon.multi_joint.data_connected, _check_moves, window_ncc)."""

import numpy as np
import pytest

import horizon.multi as M
import horizon.multi_joint as MJ
import horizon.multi_protect as MP
from horizon._kernels_faults import lag_ncc
from horizon.surface import Surface
from horizon.synthetic import Fault, seismic_volume


def _surface(z, conf, period, event, seed_ij):
    import horizon

    ni, nx = z.shape
    return Surface(sample_index=z.copy(), similarity=np.where(np.isfinite(z), 0.9, np.nan),
                   confidence=conf.copy(), flags=np.zeros((ni, nx), np.uint8),
                   amplitude=np.zeros((ni, nx)), dip_iline=np.zeros((ni, nx)),
                   dip_xline=np.zeros((ni, nx)), period=period,
                   seed_index=(seed_ij[0], seed_ij[1], float(z[seed_ij])),
                   params=horizon.TraceParams.seismic(event=event, half_window=8),
                   event=event, _geom={})


def _faulted(seed, kind, throw):
    """Flat layered volume, one fault dipping towards larger xline (0.4-0.5 traces per
    sample): between the fault's trace at the upper horizon and at the lower one, the
    isochron between two right horizons is off by the throw."""
    dip = 0.5 if kind == "reverse" else 0.4
    return seismic_volume(24, 40, 160, n_reflectors=2, noise=0.1, seed=seed,
                          reflectivity="layered", amplitude_fold=0.0, dip=0.0,
                          faults=[Fault(throw, kind=kind, dip=dip, azimuth=90.0,
                                        position=(12.0, 20.0))])


@pytest.mark.parametrize("seed, kind, throw", [(1, "normal", 14.0), (0, "reverse", 12.0)])
def test_right_horizons_are_not_moved_across_a_dipping_fault(seed, kind, throw):
    """Both horizons right; the lower one unsure near the fault. Without the protection
    (the joint step of before) the upper one's isochron, extrapolated into the wedge
    between the fault's two traces, moves right points of the lower one by the throw;
    with it they stay."""
    v = _faulted(seed, kind, throw)
    H = v.horizons.astype(float)
    ev = ["peak" if p > 0 else "trough" for p in v.polarity]
    P = float(v.period_samples)
    surfs = []
    for r in range(2):
        c = np.full(H[r].shape, 0.9)
        if r == 1:
            c[:, 14:30] = 0.2  # unsure near the fault
        surfs.append(_surface(np.where(np.isfinite(H[r]), H[r], np.nan), c, P, ev[r],
                              (12, 2)))
    vol = np.asarray(v.data, np.float64)
    allowed = np.ones(H.shape[1:], bool)
    fin = np.isfinite(H[1])

    def run(protect):
        return M.joint_step(vol, surfs, ev, allowed=allowed, min_separation=1.0,
                            agree_fraction=0.5, protect=protect)

    Z0, _, _, _ = run(False)
    wrong_before = np.abs(Z0[1] - H[1])[fin] > 1.0
    assert wrong_before.mean() > 0.04  # the fixture shows the harm
    Z, _, F, info = run(True)
    assert np.mean(np.abs(Z[1] - H[1])[fin] <= 1.0) >= 0.99
    assert not ((F[0] & MJ.FLAG_SPLIT) != 0).any()
    assert np.all(np.diff(Z, axis=0)[np.isfinite(np.diff(Z, axis=0))] >= 1.0)
    assert sum(info["protected_restored"]) + sum(info["moves_refused"]) > 0
    # the certain upper horizon stays on its event (re-picks snap by < half a sample)
    f0 = np.isfinite(H[0])
    assert np.abs(Z[0][f0] - H[0][f0]).max() < 0.5


@pytest.fixture(scope="module")
def layered():
    return seismic_volume(20, 24, 160, n_reflectors=2, noise=0.05, seed=3,
                          reflectivity="layered", amplitude_fold=3.0)


def test_data_connected_leaves_out_a_cycle_skip(layered):
    v = layered
    z = v.horizons[1].astype(float).copy()
    P = float(v.period_samples)
    skip = np.zeros(z.shape, bool)
    skip[4:10, 12:20] = True
    z[skip] += P  # one period off: a step of a period around the patch
    m = MJ.data_connected(np.asarray(v.data, float), z, np.ones(z.shape, bool), (15, 5),
                          0.5 * P)
    assert not m[skip].any()
    # away from the patch (the cuts spread a few traces along its border) all joined
    from scipy.ndimage import binary_dilation

    far = ~binary_dilation(skip, iterations=4)
    assert m[far].mean() > 0.98
    # a surface that is right everywhere is connected everywhere it is traced
    m2 = MJ.data_connected(np.asarray(v.data, float), v.horizons[1].astype(float),
                           np.ones(z.shape, bool), (15, 5), 0.5 * P)
    assert m2.all()


def test_window_ncc_against_the_lag_kernel_and_a_loop(layered):
    vol = np.asarray(layered.data, np.float64)
    rng = np.random.default_rng(0)
    n = 40
    ia, ja = rng.integers(0, 20, n), rng.integers(0, 24, n)
    ib, jb = rng.integers(0, 20, n), rng.integers(0, 24, n)
    za, zb = rng.uniform(25, 135, n), rng.uniform(25, 135, n)
    za[3] = 5.0  # window leaves the trace: NaN
    zb[4] = np.nan
    half = 20
    got = MJ.window_ncc(vol, ia, ja, za, ib, jb, zb, half)
    assert np.isnan(got[3]) and np.isnan(got[4])
    for k in range(n):
        if k in (3, 4):
            continue
        # the kernel of the fault consensus at lag 0
        data = np.stack([vol[ia[k], ja[k]], vol[ib[k], jb[k]]])
        valid = np.ones(data.shape, np.uint8)
        out = np.full(1, np.nan)
        lag_ncc(data, valid, 0, float(za[k]), 1, float(zb[k]), half, 0, out)
        assert got[k] == pytest.approx(out[0], abs=1e-9)
        # and a plain loop
        t = np.arange(vol.shape[2])
        a = np.array([np.interp(za[k] + d, t, vol[ia[k], ja[k]]) for d in range(-half,
                                                                                half + 1)])
        b = np.array([np.interp(zb[k] + d, t, vol[ib[k], jb[k]]) for d in range(-half,
                                                                                half + 1)])
        assert got[k] == pytest.approx(np.corrcoef(a, b)[0, 1], abs=1e-9)


def test_check_moves_refuses_a_cycle_and_accepts_the_way_back(layered):
    v = layered
    vol = np.asarray(v.data, np.float64)
    H = v.horizons[0].astype(float)
    P = float(v.period_samples)
    anchor = np.ones(H.shape, bool)
    ii = np.array([5, 10, 15])
    jj = np.array([6, 12, 18])
    anchor[ii, jj] = False
    # right points moved a period away: refused
    z_new = H.copy()
    z_new[ii, jj] += P
    assert not MJ._check_moves(vol, z_new, H, anchor, ii, jj).any()
    # wrong points (a period off) moved back onto the event: accepted
    z_old = H.copy()
    z_old[ii, jj] -= P
    assert MJ._check_moves(vol, H, z_old, anchor, ii, jj).all()
    # no witness within reach: the move stands
    assert MJ._check_moves(vol, z_new, H, np.zeros(H.shape, bool), ii, jj).all()


def test_restore_puts_protected_points_back_and_flags_refused_moves(layered):
    """Protected points return to their traced values; a move of another point that
    the tall windows refuse is undone and flagged split, one they accept stays."""
    v = layered
    vol = np.asarray(v.data, np.float64)
    H = v.horizons.astype(float)
    P = float(v.period_samples)
    Z = H.copy()
    Z[1, 6, 6] -= P  # traced a period off (not protected)
    hz = MJ.Horizons(vol, Z, np.full(Z.shape, 0.5), np.zeros(Z.shape, np.uint16),
                     [P, P], [None, None])
    mask = np.ones(Z.shape, bool)
    mask[1, 6, 6] = mask[1, 12, 12] = False
    keep = MJ._Protected(hz, list(mask))
    hz.Z[0, 3, 3] += P  # a protected point moved by the joint step
    hz.Z[1, 6, 6] = H[1, 6, 6]  # moved back onto its event: the data accept
    hz.Z[1, 12, 12] += P  # a right point moved a period away: refused
    restored, refused = keep.restore(hz, vol)
    assert restored == [1, 0] and refused == [0, 1]
    assert hz.Z[0, 3, 3] == H[0, 3, 3]
    assert hz.Z[1, 6, 6] == H[1, 6, 6]
    assert hz.Z[1, 12, 12] == H[1, 12, 12]
    split = (hz.F & MJ.FLAG_SPLIT) != 0
    assert split[1, 12, 12] and split.sum() == 1


def test_restore_checks_moves_against_the_horizons_own_unmoved_points(layered,
                                                                      monkeypatch):
    """With no protected point nearby, a move is checked against the horizon's own
    points the joint step left where they were (CHECK_UNMOVED): right points moved a
    period away are put back (flagged split), a wrong point moved back onto its event
    stays; without that check both moves stand."""
    v = layered
    vol = np.asarray(v.data, np.float64)
    H = v.horizons.astype(float)
    P = float(v.period_samples)

    def run(unmoved):
        monkeypatch.setattr(MP, "CHECK_UNMOVED", unmoved)
        monkeypatch.setattr(MP, "CHECK_PROTECTED", False)
        Z = H.copy()
        Z[1, 6, 6] -= P  # traced a period off
        hz = MJ.Horizons(vol, Z, np.full(Z.shape, 0.5), np.zeros(Z.shape, np.uint16),
                         [P, P], [None, None])
        keep = MJ._Protected(hz, list(np.zeros(Z.shape, bool)))  # nothing protected
        hz.Z[1, 6, 6] = H[1, 6, 6]  # moved back onto its event
        hz.Z[1, 12, 10:13] += P  # three right points moved a period away
        hz.Z[0, 15, 5] -= P  # and one of the upper horizon
        restored, refused = keep.restore(hz, vol)
        return hz, restored, refused

    hz, restored, refused = run(0)
    assert restored == [0, 0] and refused == [0, 0]
    assert hz.Z[1, 12, 11] == H[1, 12, 11] + P
    hz, restored, refused = run(1)
    assert restored == [0, 0] and refused == [1, 3]
    assert hz.Z[1, 6, 6] == H[1, 6, 6]
    assert np.array_equal(hz.Z[1, 12, 10:13], H[1, 12, 10:13])
    assert hz.Z[0, 15, 5] == H[0, 15, 5]
    split = (hz.F & MJ.FLAG_SPLIT) != 0
    assert split.sum() == 4 and split[1, 12, 10:13].all() and not split[1, 6, 6]
