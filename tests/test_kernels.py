"""Numba kernels against the plain-NumPy reference, and gradients against finite differences."""

import numpy as np
import pytest

from horizon import reference as R
from horizon.kernels import codes as K
from horizon.kernels import curve as KC
from horizon.kernels.bspline import interp
from horizon.kernels.objective import curve_eval, prime_window0, track_eval
from horizon.kernels.optimize import scan_slope
from horizon.kernels.state import curve_work, make_knobs, track_work

EVENTS = {"none": K.EVENT_NONE, "peak": K.EVENT_PEAK, "trough": K.EVENT_TROUGH, "zc": K.EVENT_ZC}


def _knobs(cfg, ncoef, **kw):
    return make_knobs(W=cfg["W"], omega=cfg["omega"], demean=cfg["demean"],
                      anchor_w=cfg["anchor_w"], anchor_rate=0.0,
                      event_code=EVENTS[cfg["event"]], event_w=cfg["event_w"], amp=cfg["amp"],
                      dt=cfg["dt"], ncoef=ncoef, lam_reg=cfg["lam_reg"],
                      lam_cont=cfg.get("lam_cont", 0.0), cont_abs=cfg.get("cont_abs", False),
                      **kw)


def _kernel(data, coef, cfg, want_grad=True):
    """The kernel's objective of one segment, and its work buffers (``w.grad``)."""
    coef = np.asarray(coef, float)
    k = _knobs(cfg, coef.size)
    w = curve_work(k, cfg["ref"])
    # V[0] holds the window at the segment start (the march primes it once per segment)
    prime_window0(data, k, w, cfg["t0"], cfg["y0"])
    seg = (cfg["t0"], cfg["direction"], cfg["nlen"], cfg["y0"], cfg["jump"], cfg["has_prev"],
           cfg["prev_d1"], cfg["prev_d2"])
    return curve_eval(data, k, w, seg, coef, want_grad), w


def _reference(data, coef, cfg):
    return R.segment_objective(
        data, cfg["t0"], cfg["direction"], cfg["nlen"], cfg["dt"], cfg["y0"], cfg["jump"], coef,
        W=cfg["W"], omega=cfg["omega"], demean=cfg["demean"], ref=cfg["ref"],
        anchor_w=cfg["anchor_w"], event=cfg["event"], event_w=cfg["event_w"], amp=cfg["amp"],
        lam_reg=cfg["lam_reg"], lam_cont=cfg["lam_cont"], cont_abs=cfg["cont_abs"],
        has_prev=cfg["has_prev"], prev_d1=cfg["prev_d1"], prev_d2=cfg["prev_d2"])


def _config(rng, omega, **kw):
    W = kw.pop("W", 4)
    cfg = {"t0": 10, "direction": 1, "nlen": 4, "dt": 4, "y0": 20.0 + rng.uniform(0.05, 0.95), "jump": 0.0,
               "W": W, "omega": omega, "demean": False, "ref": rng.standard_normal(2 * W + 1),
               "anchor_w": 0.0, "event": "none", "event_w": 0.0, "amp": 1.3, "lam_reg": 0.0, "lam_cont": 0.0,
               "cont_abs": False, "has_prev": False, "prev_d1": 0.1, "prev_d2": -0.05}
    cfg.update(kw)
    return cfg


TERMS = [
    {},
    {"anchor_w": 0.7},
    {"event": "peak", "event_w": 0.5},
    {"event": "trough", "event_w": 0.5},
    {"event": "zc", "event_w": 0.5},
    {"lam_reg": 0.3},
    {"lam_cont": 0.4, "has_prev": True},
    {"lam_cont": 0.4, "has_prev": True, "cont_abs": True},
    {"demean": True, "anchor_w": 0.5},
    {"direction": -1, "t0": 30, "jump": 2.0},
    {"nlen": 2},
]


@pytest.mark.parametrize("omega", [0, 1, 2, 3])
@pytest.mark.parametrize("terms", TERMS, ids=lambda d: ",".join(d) or "corr")
def test_kernel_value_equals_reference(omega, terms):
    rng = np.random.default_rng(omega)
    data = rng.standard_normal((40, 50))
    cfg = _config(rng, omega, **terms)
    for _ in range(3):
        coef = rng.normal(0, 1.5, 3)
        assert _kernel(data, coef, cfg)[0] == pytest.approx(_reference(data, coef, cfg),
                                                           rel=1e-10, abs=1e-12)


@pytest.mark.parametrize("omega", [2, 3])
@pytest.mark.parametrize("terms", TERMS, ids=lambda d: ",".join(d) or "corr")
def test_kernel_gradient_equals_finite_differences(omega, terms):
    rng = np.random.default_rng(10 + omega)
    data = rng.standard_normal((40, 50))
    cfg = _config(rng, omega, **terms)
    coef = rng.normal(0, 1.0, 3)
    analytic = _kernel(data, coef, cfg)[1].grad
    fd = R.segment_gradient_fd(lambda c: _reference(data, c, cfg), coef, h=1e-6)
    np.testing.assert_allclose(analytic, fd, rtol=1e-5, atol=1e-7)


def test_linear_spline_gradient_matches_fd_away_from_knots():
    rng = np.random.default_rng(3)
    data = rng.standard_normal((40, 50))
    cfg = _config(rng, 1, y0=20.3)
    coef = np.array([0.2, 0.1])  # all positions stay off integer knots
    grad = _kernel(data, coef, cfg)[1].grad
    fd = R.segment_gradient_fd(lambda c: _reference(data, c, cfg), coef, h=1e-7)
    np.testing.assert_allclose(grad, fd, rtol=1e-5, atol=1e-7)


def test_omega0_has_zero_gradient():
    rng = np.random.default_rng(4)
    data = rng.standard_normal((40, 50))
    cfg = _config(rng, 0)
    assert np.all(_kernel(data, np.array([0.3, 0.2]), cfg)[1].grad == 0.0)


def test_all_zero_windows_do_not_divide_by_zero():
    data = np.zeros((40, 50))
    rng = np.random.default_rng(5)
    cfg = _config(rng, 3, anchor_w=1.0)
    loss, w = _kernel(data, np.array([0.3, 0.2]), cfg)
    assert np.isfinite(loss) and np.all(np.isfinite(w.grad))


@pytest.mark.parametrize("omega", [0, 1, 2, 3])
def test_bspline_weights_equal_reference(omega):
    rng = np.random.default_rng(6)
    row = rng.standard_normal(30)
    xs = rng.uniform(-3, 33, 200)
    got = np.array([interp(row, x, omega) for x in xs])
    v, d = R.interp_row(row, xs, omega)
    np.testing.assert_allclose(got[:, 0], v, atol=1e-12)
    np.testing.assert_allclose(got[:, 1], d, atol=1e-12)


def test_bspline_derivative_is_derivative():
    u = np.linspace(-2.2, 2.2, 101) + 1e-3
    for omega in (2, 3):
        fd = (R.bspline(u + 1e-6, omega) - R.bspline(u - 1e-6, omega)) / 2e-6
        np.testing.assert_allclose(R.bspline_derivative(u, omega), fd, atol=1e-6)
    # partition of unity
    for omega in range(4):
        x = 0.37
        assert sum(R.bspline(x - j, omega) for j in range(-3, 5)) == pytest.approx(1.0)


# -- tracks -------------------------------------------------------------------------
def _track_call(stack, cy, cx, cfg):
    k = _knobs(cfg, len(cy))
    w = track_work(k, cfg["ref"])
    seg = (cfg["t0"], cfg["direction"], cfg["nlen"], cfg["y0"], cfg["x0"])
    loss = track_eval(stack, k, w, seg, np.asarray(cy, float), np.asarray(cx, float))
    return loss, w.gry, w.grx


def _track_ref(stack, cy, cx, cfg):
    return R.patch_objective(stack, cfg["t0"], cfg["direction"], cfg["nlen"], cfg["dt"],
                             cfg["y0"], cfg["x0"], cy, cx, W=cfg["W"], omega=cfg["omega"],
                             demean=cfg["demean"], ref=cfg["ref"], anchor_w=cfg["anchor_w"],
                             event=cfg["event"], event_w=cfg["event_w"], amp=cfg["amp"],
                             lam_reg=cfg["lam_reg"])


TRACK_TERMS = [{}, {"anchor_w": 0.6}, {"event": "peak", "event_w": 0.4}, {"lam_reg": 0.2},
               {"demean": True, "anchor_w": 0.3}, {"direction": -1, "t0": 8}]


@pytest.mark.parametrize("omega", [1, 2, 3])
@pytest.mark.parametrize("terms", TRACK_TERMS, ids=lambda d: ",".join(d) or "corr")
def test_track_kernel_equals_reference_and_fd(omega, terms):
    rng = np.random.default_rng(20 + omega)
    stack = rng.standard_normal((12, 24, 26))
    W = 2
    cfg = {"t0": 2, "direction": 1, "nlen": 2, "dt": 2, "y0": 11.4, "x0": 12.7, "W": W, "omega": omega,
               "demean": False, "ref": rng.standard_normal((2 * W + 1) ** 2), "anchor_w": 0.0,
               "event": "none", "event_w": 0.0, "amp": 1.1, "lam_reg": 0.0}
    cfg.update(terms)
    cy, cx = rng.normal(0, 0.8, 2), rng.normal(0, 0.8, 2)
    loss, gy, gx = _track_call(stack, cy, cx, cfg)
    assert loss == pytest.approx(_track_ref(stack, cy, cx, cfg), rel=1e-10)
    if omega >= 2:
        both = np.concatenate([cy, cx])
        fd = R.segment_gradient_fd(lambda c: _track_ref(stack, c[:2], c[2:], cfg), both, 1e-6)
        np.testing.assert_allclose(np.concatenate([gy, gx]), fd, rtol=1e-5, atol=1e-7)


@pytest.mark.parametrize("terms", TERMS, ids=lambda d: ",".join(d) or "corr")
def test_loss_only_evaluation_equals_loss_with_gradient(terms):
    """The loss-only path (scans) sums the same terms as the loss-and-gradient path."""
    rng = np.random.default_rng(11)
    data = rng.standard_normal((40, 48))
    cfg = _config(rng, 3, **terms)
    coef = np.array([0.6, -0.3])
    full, w = _kernel(data, coef, cfg)
    only, w2 = _kernel(data, coef, cfg, want_grad=False)
    assert only == pytest.approx(full, rel=1e-13, abs=1e-15)
    np.testing.assert_allclose(w2.snb, w.snb, rtol=1e-13)


@pytest.mark.parametrize("scan_range,scan_step", [(1.0, 0.25), (0.75, 0.25), (2.0, 0.5)])
def test_coarse_to_fine_scan_finds_the_best_grid_node(scan_range, scan_step):
    """On a smooth (clean, dipping) section the coarse-to-fine scan returns the grid
    node a full scan of every node would return."""
    rng = np.random.default_rng(3)
    tt, jj = np.mgrid[0:40, 0:60]
    wav = lambda x: (1 - 2 * (np.pi * x / 6) ** 2) * np.exp(-(np.pi * x / 6) ** 2)
    W, dt = 6, 4
    for trial_no in range(12):
        dip = rng.uniform(-0.6, 0.6)
        data = wav(jj - 30.0 - dip * tt)
        y0 = 30.0 + dip * 10 + rng.uniform(-0.3, 0.3)
        centre = rng.uniform(-1.0, 1.0)
        cfg = {"W": W, "omega": 3, "demean": False, "anchor_w": 0.0, "event": "none",
               "event_w": 0.0, "amp": 1.0, "dt": dt, "lam_reg": 0.0}
        k = _knobs(cfg, 2, scan_range=scan_range, scan_step=scan_step)
        w = curve_work(k, np.zeros(2 * W + 1))
        # V[0] must hold the window at the segment start (the march primes it)
        prime_window0(data, k, w, 10, y0)
        seg = (10, 1, dt, y0, 0.0, False, 0.0, 0.0)
        got = scan_slope(data, k, w, seg, centre)
        kmax = int(np.ceil(scan_range / scan_step))
        losses = [curve_eval(data, k, w, seg, np.array([centre + i * scan_step * dt, 0.0]),
                             False) for i in range(-kmax, kmax + 1)]
        best = centre + (int(np.argmin(losses)) - kmax) * scan_step * dt
        assert got == pytest.approx(best), trial_no


def test_event_prominence_equals_reference():
    rng = np.random.default_rng(5)
    V = rng.standard_normal((4, 11))
    for s in range(4):
        for sign in (1.0, -1.0):
            assert KC.event_prominence(V, s, 5, sign) == pytest.approx(
                R.event_prominence(V[s], sign), abs=1e-12)


@pytest.mark.parametrize("run", [1, 3, 6])
def test_first_faded_and_first_back_equal_reference(run):
    rng = np.random.default_rng(run)
    for _ in range(50):
        nlen = int(rng.integers(1, 20))
        prom = rng.standard_normal(nlen + 1) + 0.5
        thr = float(rng.uniform(-0.5, 1.5))
        assert KC.first_faded(prom, nlen, thr, run) == R.first_faded(prom, nlen, thr, run)
        assert KC.first_back(prom, nlen, thr, run) == R.first_back(prom, nlen, thr, run)


@pytest.mark.parametrize("quad_min", [3, 10, 48])
def test_recent_fit_equals_polyfit_reference(quad_min):
    rng = np.random.default_rng(quad_min)
    n_pts = 40
    k = np.arange(n_pts + 1, dtype=float)
    pos = 3.0 + 0.4 * k - 0.01 * k**2 + 0.05 * rng.standard_normal(k.size)
    flags = np.zeros(k.size, np.uint8)
    flags[30:34] = K.FLAG_BRIDGED | K.FLAG_SUSPECT  # bridged points are left out
    pos[5] = np.nan
    for nfit in (1, 2, 5, 24, 100):
        got = KC.recent_fit(pos, flags, n_pts, nfit, quad_min)
        want = R.recent_fit(pos, flags, n_pts, nfit, quad_min)
        assert got == pytest.approx(want, rel=1e-7, abs=1e-9)
    # a clean quadratic is recovered exactly: slope and curvature at the last point
    clean = 3.0 + 0.4 * k - 0.01 * k**2
    b1, b2 = KC.recent_fit(clean, np.zeros(k.size, np.uint8), n_pts, 48, 3)
    assert b1 == pytest.approx(0.4 - 0.02 * n_pts, abs=1e-9)
    assert b2 == pytest.approx(-0.01, abs=1e-10)


def _snap_ref(row, y, omega, code, want):
    """NumPy oracle of KC.snap_event: the best of the 1/40-sample grid within 2 samples
    of ``y`` (on the row), nearest first on ties."""
    x = y - 2.0 + 0.025 * np.arange(161)
    x = x[(x >= 0.0) & (x <= row.size - 1)]
    from horizon.reference.bspline import interp_row

    v, d = interp_row(row, x, omega)
    if code == K.EVENT_PEAK:
        sc = v
    elif code == K.EVENT_TROUGH:
        sc = -v
    else:
        sc = -np.abs(v) - np.where(np.sign(d) != want, 10.0, 0.0)
    sc = sc - 1e-6 * np.abs(x - y)
    return float(x[np.argmax(sc)])


@pytest.mark.parametrize("code,want", [(K.EVENT_PEAK, 1.0), (K.EVENT_TROUGH, 1.0),
                                       (K.EVENT_ZC, -1.0), (K.EVENT_ZC, 1.0)])
def test_snap_events_equal_snap_event_and_reference(code, want):
    # many points at once: the value of one call each, bit for bit, and the oracle's
    rng = np.random.default_rng(3)
    data = np.ascontiguousarray(np.cumsum(rng.standard_normal((6, 80)), axis=1))
    ts = rng.integers(0, 6, 40).astype(np.int64)
    ys = rng.uniform(-1.0, 80.0, 40)  # some near and past the ends
    out = np.empty(40)
    KC.snap_events(data, ts, ys, 3, code, want, out)
    one = np.array([KC.snap_event(data[t], y, 3, code, want) for t, y in zip(ts, ys)])
    assert np.array_equal(out, one)
    ref = np.array([_snap_ref(data[t], y, 3, code, want) for t, y in zip(ts, ys)])
    assert np.allclose(out, ref, atol=1e-9)
