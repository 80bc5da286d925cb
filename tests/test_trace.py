"""trace_curve end to end: shapes of curves, stop reasons, continuity, seismic, bad input."""

import numpy as np
import pytest

import horizon
from horizon import TraceParams
from horizon.errors import DataError, HorizonWarning, ParameterError, SeedError


def ridge_image(fn, n_rows=80, n_cols=160, width=1.6, background=0.0):
    """Bright ridge along row = fn(col); image[row, col]."""
    cols = np.arange(n_cols)
    truth = fn(cols.astype(float))
    rows = np.arange(n_rows)[:, None]
    img = background + np.exp(-0.5 * ((rows - truth[None, :]) / width) ** 2)
    return img, truth


SHAPES = {
    "straight": lambda t: 30.0 + 0.25 * t,
    "polynomial": lambda t: 20.0 + 0.3 * t - 0.0015 * t**2,
    "sinusoidal": lambda t: 40.0 + 8.0 * np.sin(t / 15.0),
    "kink": lambda t: 40.0 + np.where(t < 80, 0.4 * (t - 80), -0.3 * (t - 80)),
}


@pytest.mark.parametrize("shape", list(SHAPES))
def test_traces_shapes_subpixel_both_directions(shape):
    img, truth = ridge_image(SHAPES[shape])
    seed = (truth[80] + 0.3, 80)
    c = horizon.trace_curve(img, seed, params=TraceParams(event="peak", event_weight=0.5))
    assert c.along[0] == 0 and c.along[-1] == 159  # both directions, to the ends
    assert c.stop_reason == {"forward": "end", "backward": "end"}
    err = np.abs(c.across - truth[c.along])
    bound = 0.35 if shape == "kink" else 0.1
    assert np.mean(err) < bound
    assert np.max(err) < (1.5 if shape == "kink" else 0.5)
    assert np.all(np.diff(c.along) == 1)


def test_continuity_at_knots_and_parametric_curve_matches_points():
    img, truth = ridge_image(SHAPES["sinusoidal"])
    c = horizon.trace_curve(img, (truth[80], 80), params=TraceParams(lambda_cont=0.5))
    assert not c.jumps.any()
    # every point lies on its segment's polynomial
    np.testing.assert_allclose(c.evaluate(c.along.astype(float)), c.across, atol=1e-9)
    # C0 continuity at every knot: neighbouring segments agree where they meet
    for k in range(c.knots.size):
        t = c.ends[k]
        left = np.polynomial.polynomial.polyval(t - c.knots[k], c.coefficients[k])
        assert left == pytest.approx(c.across[c.along == t][0], abs=1e-9)
    # tangent from the coefficients follows the true slope
    true_slope = (8.0 / 15.0) * np.cos(c.along / 15.0)
    assert np.mean(np.abs(c.tangent - true_slope)) < 0.05
    assert np.all(np.isfinite(c.curvature))


def test_axis0_equals_transposed_axis1():
    img, truth = ridge_image(SHAPES["polynomial"])
    a = horizon.trace_curve(img, (truth[80], 80), axis=1)
    b = horizon.trace_curve(img.T, (80, truth[80]), axis=0)
    np.testing.assert_array_equal(a.along, b.along)
    np.testing.assert_allclose(a.across, b.across)


def test_stop_reason_threshold_when_signal_ends():
    img, truth = ridge_image(SHAPES["straight"])
    rng = np.random.default_rng(0)
    img[:, 120:] = rng.standard_normal((img.shape[0], 40))
    c = horizon.trace_curve(img, (truth[60], 60), params=TraceParams(stop_threshold=0.3))
    assert c.stop_reason["forward"] == "threshold"
    assert 110 <= c.along[-1] <= 124
    assert c.stop_reason["backward"] == "end"


def test_stop_reason_edge():
    img, truth = ridge_image(lambda t: 10.0 + 0.5 * t, n_rows=60)
    c = horizon.trace_curve(img, (truth[40], 40))
    assert c.stop_reason["forward"] == "edge"
    assert np.all((c.across >= 0) & (c.across <= 59))


def test_stop_reason_invalid_nan_and_mask():
    img, truth = ridge_image(SHAPES["straight"])
    nan_img = img.copy()
    nan_img[:, 130] = np.nan
    c = horizon.trace_curve(nan_img, (truth[80], 80))
    assert c.stop_reason["forward"] == "invalid"
    assert c.along[-1] < 130 and np.all(np.isfinite(c.across))
    mask = np.zeros(img.shape, bool)
    mask[:, :30] = True
    c2 = horizon.trace_curve(img, (truth[80], 80), mask=mask)
    assert c2.stop_reason["backward"] == "invalid" and c2.along[0] >= 30


def test_stop_reason_max_length_and_direction():
    img, truth = ridge_image(SHAPES["straight"])
    c = horizon.trace_curve(img, (truth[80], 80), params=TraceParams(max_length=25))
    assert c.stop_reason == {"forward": "max_length", "backward": "max_length"}
    assert c.along[0] == 55 and c.along[-1] == 105
    f = horizon.trace_curve(img, (truth[80], 80), params=TraceParams(direction="forward"))
    assert f.along[0] == 80 and f.stop_reason["backward"] == "not traced"


def test_pearson_auto_on_bright_background():
    img, truth = ridge_image(SHAPES["sinusoidal"], background=5.0)
    c = horizon.trace_curve(img, (truth[80], 80))
    assert c.info["similarity"] == "pearson"
    assert np.mean(np.abs(c.across - truth[c.along])) < 0.2
    z, _ = ridge_image(SHAPES["sinusoidal"])
    z = z - z.mean()
    assert horizon.trace_curve(z, (truth[80], 80)).info["similarity"] == "cosine"


def test_seismic_section_with_fault_is_traced_and_jump_flagged():
    from horizon.synthetic import seismic_section

    s = seismic_section(n_traces=161, n_samples=240, shape="dipping", fault_throw=10,
                        noise=0.1, seed=4)
    h = 2
    c = horizon.trace_curve(s.data, (80, s.horizons[h, 80] + 0.4), axis=0,
                            params=TraceParams.seismic())
    err = np.abs(c.across - s.horizons[h, c.along])
    assert len(c) == 161
    assert np.mean(err <= 1.0) > 0.9
    jumps = c.along[(c.flags & horizon.FLAG_JUMP) > 0]
    assert jumps.size >= 1 and np.min(np.abs(jumps - s.fault_trace)) <= 2


def test_paper_preset_drifts_more_than_defaults_in_noise():
    from horizon.synthetic import seismic_section

    s = seismic_section(n_traces=201, n_samples=260, shape="folded", noise=0.2, seed=2)
    p1 = {}
    for name, p in (("paper", TraceParams.paper()), ("default", TraceParams.seismic())):
        hits = []
        for h in range(s.horizons.shape[0]):
            c = horizon.trace_curve(s.data, (100, s.horizons[h, 100]), axis=0, params=p)
            hits.append(np.sum(np.abs(c.across - s.horizons[h, c.along]) <= 1) / 201)
        p1[name] = np.mean(hits)
    assert p1["default"] > 0.95
    assert p1["default"] > p1["paper"] + 0.2


def test_dataarray_seed_in_coordinates_and_dataset():
    from horizon.synthetic import seismic_section

    s = seismic_section(n_traces=101, n_samples=200, shape="folded", seed=1)
    da = s.to_dataarray().assign_coords(
        cdp_x=("xline", 1000.0 + 25 * np.arange(101)), iline=7)
    twt_seed = float(np.interp(s.horizons[1, 50], np.arange(200), da.twt.values))
    c = horizon.trace_curve(da, {"xline": int(da.xline[50]), "twt": twt_seed})
    assert c.along[50 - c.along[0]] == 50
    ds = c.to_dataset()
    assert "twt" in ds and "xline" in ds.coords and "cdp_x" in ds.coords
    assert int(ds["iline"]) == 7
    np.testing.assert_allclose(ds["cdp_x"].values, 1000.0 + 25 * c.along)
    true_twt = np.interp(s.horizons[1, c.along], np.arange(200), da.twt.values)
    assert np.mean(np.abs(ds["twt"].values - true_twt)) < 0.5 * s.dt_ms
    assert "params" in ds.attrs and "stop_reason" in ds.attrs


# -- bad input ----------------------------------------------------------------------
def test_bad_dimensions_and_empty():
    with pytest.raises(DataError, match="2-D"):
        horizon.trace_curve(np.zeros((3, 4, 5)), (1, 1))
    with pytest.raises(DataError, match="too small"):
        horizon.trace_curve(np.zeros((0, 5)), (0, 0))
    with pytest.raises(DataError, match="numeric"):
        horizon.trace_curve(np.array([["a", "b"], ["c", "d"]]), (0, 0))


def test_seed_errors():
    img, _truth = ridge_image(SHAPES["straight"])
    with pytest.raises(SeedError, match="outside"):
        horizon.trace_curve(img, (500, 10))
    with pytest.raises(SeedError, match="1 values; expected 2"):
        horizon.trace_curve(img, (5,))
    with pytest.raises(SeedError, match="not finite"):
        horizon.trace_curve(img, (np.nan, 3))
    nan_img = img.copy()
    nan_img[30:40, 70:90] = np.nan
    with pytest.raises(SeedError, match="NaN"):
        horizon.trace_curve(nan_img, (35, 80))
    assert issubclass(SeedError, ValueError)


def test_constant_and_nonfinite_images():
    with pytest.raises(DataError, match="constant"):
        horizon.trace_curve(np.full((20, 30), 3.0), (10, 10))
    with pytest.raises(DataError, match="no valid"):
        horizon.trace_curve(np.full((20, 30), np.nan), (10, 10))
    img = np.zeros((20, 30))
    img[10, 5] = np.inf
    img[3, 3] = 1.0
    c = horizon.trace_curve(img, (10, 15))
    assert np.all(np.isfinite(c.across))  # the inf sample is treated as invalid


def test_all_zero_windows_never_give_nan_positions():
    img = np.zeros((40, 60))
    img[5, :] = 1.0  # signal far from the seed: the seed's windows are all zero
    c = horizon.trace_curve(img, (30, 30))
    assert np.all(np.isfinite(c.across)) and np.all(np.isfinite(c.similarity))


def test_omega0_warns():
    img, truth = ridge_image(SHAPES["straight"])
    with pytest.warns(HorizonWarning, match="no gradient|zero gradient"):
        horizon.trace_curve(img, (truth[80], 80), params=TraceParams(spline_degree=0))


def test_bad_params_type_and_axis():
    img, truth = ridge_image(SHAPES["straight"])
    with pytest.raises(ParameterError):
        horizon.trace_curve(img, (truth[80], 80), params={"half_window": 3})
    with pytest.raises(ParameterError, match="axis"):
        horizon.trace_curve(img, (truth[80], 80), axis=2)


def test_record_keeps_history():
    img, truth = ridge_image(SHAPES["straight"])
    p = TraceParams(record=True, optimizer="adam", iterations=20, record_every=5)
    c = horizon.trace_curve(img, (truth[80], 80), params=p)
    assert c.history["loss"].shape == (c.knots.size, 20)
    assert c.history["coef"].shape == (c.knots.size, 4, 3)
    first = c.history["loss"][:, 0]
    best = np.nanmin(c.history["loss"], axis=1)
    assert np.all(best <= first + 1e-12)


def test_bridge_gaps_carries_the_curve_across_a_gap_and_flags_it():
    img, truth = ridge_image(SHAPES["straight"], n_cols=200)
    rng = np.random.default_rng(3)
    img = img + 0.02 * rng.standard_normal(img.shape)
    img[:, 120:128] = 0.02 * rng.standard_normal((img.shape[0], 8))  # the line fades out
    p = TraceParams(bridge_gaps=True, patience=5, direction="forward")
    c = horizon.trace_curve(img, (truth[60], 60), params=p)
    assert c.along[-1] >= 185  # crossed the gap and went on to the far side
    after = c.along > 135
    assert np.mean(np.abs(c.across[after] - truth[c.along[after]])) < 0.3
    bridged = c.along[(c.flags & horizon.result.FLAG_BRIDGED) > 0]
    assert bridged.size > 0 and bridged.min() >= 112 and bridged.max() <= 136
    plain = horizon.trace_curve(img, (truth[60], 60), params=p.replace(bridge_gaps=False))
    assert not np.any(plain.flags & horizon.result.FLAG_BRIDGED)


def test_readme_example_runs(tmp_path):
    """Every fenced ``python`` block of the README, in order, in one script (as a reader
    runs them in one session), in a fresh copy of ``pipelines/`` whose example data the
    README's own ``python pipelines/make_example_data.py`` writes."""
    import re
    import shutil
    import subprocess
    import sys
    from pathlib import Path

    root = Path(__file__).resolve().parents[1]
    text = (root / "README.md").read_text()
    blocks = re.findall(r"^```python\n(.*?)^```", text, re.DOTALL | re.MULTILINE)
    assert len(blocks) >= 3, "the README's python examples were not found"
    shutil.copytree(root / "pipelines", tmp_path / "pipelines",
                    ignore=shutil.ignore_patterns("data", "out", "seeds.csv", "__pycache__"))
    env = {**__import__("os").environ, "PYTHONPATH": str(root), "NUMBA_NUM_THREADS": "1"}
    subprocess.run([sys.executable, "pipelines/make_example_data.py"], cwd=tmp_path,
                   env=env, capture_output=True, check=True, timeout=600)
    check = (
        "\nassert len(curve) > 100\n"
        "assert surf.to_dataset().sizes['iline'] == 60\n"
        "assert len(track) == ps.stack.shape[0]\n"
        "assert len(river.x) > 20 and set(river.stop_reason) == {'forward', 'backward'}\n"
        "assert res.to_dataset().sizes['horizon'] == 3\n"
    )
    script = tmp_path / "readme_example.py"
    script.write_text("\n".join(blocks) + check)
    run = subprocess.run([sys.executable, str(script)], cwd=tmp_path, env=env,
                         capture_output=True, text=True, timeout=1200, check=False)
    assert run.returncode == 0, run.stderr[-2000:]
    for name in ("horizon.nc", "river.gpkg", "river.geojson", "top.gri", "map.png"):
        assert (tmp_path / name).stat().st_size > 0, name


def _dashed_line(seed=0, gap=(100, 124), n_rows=200, n_cols=120, noise=0.05):
    """A bright 4 px line ``x = 30 + 0.2 row + 0.0006 row**2`` with one long gap."""
    rng = np.random.default_rng(seed)
    rows = np.arange(n_rows)
    x = 30.0 + 0.2 * rows + 0.0006 * rows**2
    cols = np.arange(n_cols)[None, :]
    img = np.clip(2.5 - np.abs(cols - x[:, None]), 0, 1) * 0.5 + 0.3
    img[gap[0]:gap[1]] = 0.3
    return img + noise * rng.standard_normal(img.shape), x


def test_fade_ratio_coasts_across_a_dash_gap_and_flags_it():
    img, x = _dashed_line()
    p = TraceParams.lines(direction="forward")
    c = horizon.trace_curve(img, (10, x[10]), axis=0, params=p)
    assert c.along[-1] >= 190  # carried across the gap
    err = np.abs(c.across - x[c.along])
    assert np.mean(err) < 0.5
    assert np.max(err[(c.along >= 100) & (c.along < 124)]) < 1.5  # extrapolated, bend kept
    bridged = c.along[(c.flags & horizon.result.FLAG_BRIDGED) > 0]
    assert bridged.size > 0 and bridged.min() >= 95 and bridged.max() <= 126
    # without it, nothing is bridged
    plain = horizon.trace_curve(img, (10, x[10]), axis=0, params=p.replace(fade_ratio=0.0))
    assert not np.any(plain.flags & horizon.result.FLAG_BRIDGED)


def test_reacquire_jumps_back_to_a_line_beside_the_curve():
    # after a gap the line goes on 10 px to the side; without the slope scan and with a
    # stiff curve, coasting runs beside it and the trace stops; re-acquisition jumps to it
    rng = np.random.default_rng(1)
    rows = np.arange(200)
    x = np.where(rows < 80, 50.0, 60.0)
    cols = np.arange(110)[None, :]
    img = np.clip(2.5 - np.abs(cols - x[:, None]), 0, 1) * 0.5 + 0.3
    img[80:104] = 0.3
    img = img + 0.03 * rng.standard_normal(img.shape)
    p = TraceParams.lines(direction="forward", scan="never", lambda_cont=1.0)
    c = horizon.trace_curve(img, (5, 50.0), axis=0, params=p)
    assert c.along[-1] == 199 and c.jumps.any()
    far = c.along > 150
    assert np.mean(np.abs(c.across[far] - 60.0)) < 0.2
    assert np.any(c.flags & horizon.result.FLAG_JUMP)
    stuck = horizon.trace_curve(img, (5, 50.0), axis=0, params=p.replace(reacquire=0))
    assert stuck.along[-1] < 104


def test_fade_and_reacquire_need_a_peak_or_trough_event():
    img, truth = ridge_image(SHAPES["straight"], n_cols=200)
    a = horizon.trace_curve(img, (truth[60], 60))
    b = horizon.trace_curve(img, (truth[60], 60),
                            params=TraceParams(fade_ratio=0.5, reacquire=8))  # event "none"
    np.testing.assert_array_equal(a.across, b.across)


def test_smoothing_along_auto_only_in_low_contrast():
    from horizon.synthetic import lane_image

    bright = lane_image(lighting="bright", rng=0)
    dim = lane_image(lighting="dim", rng=0)
    p = TraceParams.lines()
    cb = horizon.trace_curve(bright.image, bright.seed, axis=0, params=p)
    cd = horizon.trace_curve(dim.image, dim.seed, axis=0, params=p)
    assert cb.info["smoothing"] == 1.0 and cb.info["smoothing_along"] == 1.0
    assert cd.info["smoothing"] == 1.0 and cd.info["smoothing_along"] == 3.0
    c0 = horizon.trace_curve(bright.image, bright.seed, axis=0,
                             params=p.replace(smoothing_along=0.0))
    assert c0.info["smoothing_along"] == 0.0
