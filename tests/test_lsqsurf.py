"""The point-level least-squares surface solve (horizon.lsqsurf): kernels against plain
NumPy, the weighted solve at a stationary point, and whole surfaces put on the wrong
cycle that the solve moves back."""

import numpy as np
import pytest

from horizon import _kernels_lsqsurf as KL
from horizon import globalsurf as GS
from horizon import lsqsurf as LS
from horizon import reference as R


def _trace(rng, ns):
    return np.convolve(rng.standard_normal(ns), np.hanning(7), mode="same")


def test_pair_lags_match_reference():
    rng = np.random.default_rng(0)
    traces = np.stack([_trace(rng, 120) for _ in range(6)])
    traces[3] = np.roll(traces[0], 5)  # pair (0, 3): the event 5 samples lower on 3
    valid = np.ones(traces.shape, np.uint8)
    valid[2, 40:44] = 0
    ta = np.array([0, 1, 2, 0, 4], np.int64)
    tb = np.array([3, 5, 1, 2, 4], np.int64)
    ya = np.array([60.0, 44.3, 38.5, 110.0, 50.0])
    yb = np.array([60.0, 45.0, 39.0, 10.0, 50.0])
    halves = np.array([6, 11], np.int64)
    out = np.empty((5, 4))
    KL.pair_lags(traces, valid, ta, ya, tb, yb, halves, 9, 3.5, out)
    ref = R.pair_lags_ref(traces, valid, ta, ya, tb, yb, halves, 9, 3.5)
    np.testing.assert_allclose(out, ref, atol=1e-10, equal_nan=True)
    assert abs(out[0, 0] - 5.0) < 0.05 and out[0, 1] > 0.999
    assert abs(out[4, 0]) < 0.5 and out[4, 3] == pytest.approx(1.0)  # a trace with itself


@pytest.mark.parametrize("refine", [0, 1])
def test_edge_slopes_match_reference(refine):
    rng = np.random.default_rng(1)
    block = rng.standard_normal((4, 3, 70))
    vblock = np.ones(block.shape, np.uint8)
    vblock[1, 2, 30:33] = 0
    z = rng.uniform(20, 50, (4, 3))
    z[2, 0] = np.nan
    down = np.empty((3, 3, 2))
    right = np.empty((4, 2, 2))
    KL.edge_slopes(block, vblock, z, 6, 4, refine, down, right)
    rd, rr = R.edge_slopes_ref(block, vblock, z, 6, 4, refine)
    np.testing.assert_allclose(down, rd, atol=1e-10, equal_nan=True)
    np.testing.assert_allclose(right, rr, atol=1e-10, equal_nan=True)
    # the same with every sample valid (the (0, 0, 0) shortcut)
    KL.edge_slopes(block, np.zeros((0, 0, 0), np.uint8), z, 6, 4, refine, down, right)
    rd, rr = R.edge_slopes_ref(block, np.ones(block.shape, np.uint8), z, 6, 4, refine)
    np.testing.assert_allclose(down, rd, atol=1e-10, equal_nan=True)


def test_slopes_of_a_dipping_plane_wave_are_sub_sample_right():
    rng = np.random.default_rng(2)
    ns = 160
    base = np.convolve(rng.standard_normal(400), np.hanning(9), mode="same")
    grid = np.arange(400) - 120.0
    p, q = 0.6, -0.35
    vol = np.stack([[np.interp(np.arange(ns) - p * i - q * j, grid, base) for j in range(5)]
                    for i in range(5)])
    z = 80 + p * np.arange(5)[:, None] + q * np.arange(5)[None, :]
    gather = GS.TraceGatherer(vol, None, np.ones((5, 5), bool))
    for refine, atol in ((1, 0.08), (0, 0.2)):
        LS.SLOPE_REFINE, saved = refine, LS.SLOPE_REFINE
        try:
            down, right = LS.edge_slope_field(z, gather, 10, 4, rows=2)
        finally:
            LS.SLOPE_REFINE = saved
        np.testing.assert_allclose(down[..., 0], p, atol=atol)
        np.testing.assert_allclose(right[..., 0], q, atol=atol)
        assert (down[..., 1] > 0.95).all()


def _objective(x, a, b, t, w, x0, eps):
    return float(np.sum(w * (x[b] - x[a] - t) ** 2) + eps * np.sum((x - x0) ** 2))


@pytest.mark.parametrize("direct", [True, False])
def test_solve_weighted_is_a_stationary_point_with_the_seed_fixed(direct, monkeypatch):
    if not direct:
        monkeypatch.setattr(LS, "DIRECT_MAX", 0)  # the conjugate-gradient path
    rng = np.random.default_rng(4)
    n = 30
    a = np.concatenate([np.arange(n), rng.integers(0, n, 90)])  # every point joined
    b = (a + rng.integers(1, n, a.size)) % n
    t = rng.normal(0, 3, a.size)
    w = rng.uniform(0.2, 2.0, a.size)
    x0 = rng.normal(50, 5, n)
    assert 7 in a or 7 in b
    x = LS.solve_weighted(n, a, b, t, w, x0, 7, eps=1e-3)
    assert x[7] == x0[7]
    h = 1e-5
    for k in range(n):
        if k == 7:
            continue
        e = np.zeros(n)
        e[k] = h
        g = (_objective(x + e, a, b, t, w, x0, 1e-3)
             - _objective(x - e, a, b, t, w, x0, 1e-3)) / (2 * h)
        assert abs(g) < 1e-4
    # consistent equations are met exactly
    truth = rng.normal(0, 10, n)
    truth[7] = x0[7]
    x = LS.solve_weighted(n, a, b, truth[b] - truth[a], w, x0, 7, eps=1e-12)
    np.testing.assert_allclose(x, truth, atol=1e-5)


def test_coarse_pairs_are_on_the_seed_grid_and_near_the_active_points():
    traced = np.ones((9, 9), bool)
    traced[4, 6] = False
    pa, pb, st = LS.coarse_pairs(traced, (1, 2), (1, 4))
    d = pb - pa
    assert set(map(tuple, d[st == 4])) == {(4, 0), (0, 4)}
    assert (pa[st == 4] % 4 == [1, 2]).all()
    assert not any((p == [4, 6]).all() for p in np.concatenate([pa, pb]))
    assert (st == 1).sum() == 2 * 8 * 9 - 4  # every step but the four of the hole
    active = np.zeros((9, 9), bool)
    active[0, 0] = True
    pa, pb, st = LS.coarse_pairs(traced, (1, 2), (1,), active)
    assert pa.shape[0] == 2 and (pa == 0).all()


def _layered(ni=40, nx=36, ns=160, throw=0, fault=None, seed=0, noise=0.05):
    """Dipping layers (one reflectivity trace, 0.3 samples / inline), shifted down by
    ``throw`` from inline ``fault`` on; the horizon on a peak near sample 60."""
    rng = np.random.default_rng(seed)
    base = np.convolve(rng.standard_normal(ns + 120), np.hanning(7), mode="same")
    k = 60 + 60
    k = k - 3 + int(np.argmax(base[k - 3:k + 4]))
    grid = np.arange(ns + 120) - 60.0
    vol = np.empty((ni, nx, ns))
    truth = np.empty((ni, nx))
    for i in range(ni):
        sh = 0.3 * i + (throw if fault is not None and i >= fault else 0)
        vol[i] = np.interp(np.arange(ns) - sh, grid, base)[None, :]
        truth[i] = k - 60 + sh
    vol += noise * rng.standard_normal(vol.shape)
    return vol, truth


def test_lsq_solve_moves_a_region_the_march_put_a_cycle_off():
    vol, truth = _layered()
    period = 7.0
    z = truth.copy()
    z[20:, 10:] += 7.0  # a cycle skip: a block one cycle lower
    flags = np.zeros(z.shape, np.uint16)
    conf = np.ones(z.shape)
    gather = GS.TraceGatherer(vol, None, np.ones(z.shape, bool))
    info = LS.lsq_solve(z, conf, flags, gather, period, (5, 5), 6, 3.5)
    assert info["moved_points"] > 0 and info["active_points"] > 0
    assert np.mean(np.abs(z - truth) <= 1.0) > 0.97
    assert (info["shift"][:20] == 0).all()
    # a right surface is left as it is (no step the data do not allow: nothing to solve)
    z2 = truth.copy()
    info2 = LS.lsq_solve(z2, conf, flags, gather, period, (5, 5), 6, 3.5)
    assert info2["moved_points"] == 0 and np.array_equal(z2, truth)


def test_lsq_solve_carries_the_surface_across_a_fault_and_reads_bricks_alike():
    from horizon.bricks import BrickLoader

    vol, truth = _layered(throw=11, fault=22)
    z = truth.copy()
    z[22:] -= 11  # the march went on flat across the fault
    allowed = np.ones(z.shape, bool)
    results = []
    for gather in (GS.TraceGatherer(vol, None, allowed),
                   GS.TraceGatherer(None, None, allowed,
                                    BrickLoader(vol.astype(np.float32), allowed, True, None))):
        zz = z.copy()
        LS.lsq_solve(zz, np.ones(z.shape), np.zeros(z.shape, np.uint16), gather, 7.0, (5, 5),
                     6, 3.5)
        results.append(zz)
    assert np.mean(np.abs(results[0] - truth) <= 1.0) > 0.97
    np.testing.assert_allclose(results[0], results[1], atol=1e-4)


@pytest.mark.parametrize("mode", ["after", "replace", "off"])
def test_global_step_runs_the_point_solve_as_told(mode, monkeypatch):
    monkeypatch.setattr(GS, "POINT_SOLVE", mode)
    vol, truth = _layered(throw=11, fault=22)
    z = truth.copy()
    z[22:] -= 11
    flags = np.zeros(z.shape, np.uint16)
    info = GS.global_step(z, np.ones(z.shape), flags, GS.TraceGatherer(
        vol, None, np.ones(z.shape, bool)), 7.0, (5, 5), 6, 3.5)
    assert ("point_solve" in info) == (mode != "off")
    if mode == "replace":
        assert info["passes"] == 0 and info["point_solve"]["moved_points"] > 0
    assert np.mean(np.abs(z - truth) <= 1.0) > 0.97
    moved = info["shift"] != 0
    assert moved.any() and not moved[:22].any()
    np.testing.assert_allclose(info["shift"][moved], 11.0, atol=1.0)  # the throw
