"""The ``horizon`` command: in-process (``main([...])``) and as ``python -m horizon``."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest
import xarray as xr

from horizon import synthetic
from horizon.cli import main, parse_seed

IL0, XL0, DT = 100, 300, 4.0


def one_error_line(err: str) -> str:
    lines = [ln for ln in err.strip().splitlines() if ln.strip()]
    assert len(lines) == 1, err
    assert lines[0].startswith("horizon: error: "), err
    return lines[0]


@pytest.fixture(scope="module")
def vol():
    return synthetic.seismic_volume(10, 24, 120, n_reflectors=3, noise=0.05, seed=5)


@pytest.fixture(scope="module")
def files(tmp_path_factory, vol):
    """A tiny 3-D SEG-Y, a GeoTIFF raster, a .npy stack and some broken files."""
    import rasterio
    import segyio
    from rasterio.transform import Affine

    d = tmp_path_factory.mktemp("cli")
    ni, nx, ns = vol.data.shape
    spec = segyio.spec()
    spec.ilines = list(range(IL0, IL0 + ni))
    spec.xlines = list(range(XL0, XL0 + nx))
    spec.samples = list(np.arange(ns) * DT)
    spec.format = 5
    spec.sorting = 2
    cx, cy = vol.cdp_xy()
    sgy = d / "cube.sgy"
    with segyio.create(str(sgy), spec) as f:
        k = 0
        for i in range(ni):
            for j in range(nx):
                f.header[k] = {segyio.su.iline: IL0 + i, segyio.su.xline: XL0 + j,
                               segyio.su.cdpx: round(cx[i, j] * 100),
                               segyio.su.cdpy: round(cy[i, j] * 100),
                               segyio.su.scalco: -100, segyio.su.dt: int(DT * 1000),
                               segyio.su.ns: ns}
                f.trace[k] = vol.data[i, j].astype(np.float32)
                k += 1
        f.bin.update(hdt=int(DT * 1000), hns=ns)

    lane = synthetic.lane_image(96, 128, dashed=False, rng=2)
    tif = d / "lane.tif"
    with rasterio.open(tif, "w", driver="GTiff", height=96, width=128, count=1,
                       dtype="float32", crs="EPSG:32631",
                       transform=Affine(10.0, 0.0, 500000.0, 0.0, -10.0, 5700000.0)) as dst:
        dst.write(lane.image.astype(np.float32), 1)

    ps = synthetic.particle_stack(15, 32, noise=0.05, rng=1)
    npy = d / "stack.npy"
    np.save(npy, ps.stack)

    rnd = d / "random.sgy"
    rnd.write_bytes(np.random.default_rng(0).integers(0, 255, 8000, dtype=np.uint8)
                    .tobytes())
    toml = d / "p.toml"
    toml.write_text("[params]\nhalf_window = 6\nlambda_reg = 0.05\n")
    bad_toml = d / "bad.toml"
    bad_toml.write_text("[params]\nhalf_window = \n")
    return {"dir": d, "sgy": sgy, "tif": tif, "npy": npy, "random": rnd, "toml": toml, "bad_toml": bad_toml,
                "lane": lane, "ps": ps}


def twt_of(vol, r, i, j):
    return float(vol.horizons[r, i, j] * DT)


# --------------------------------------------------------------------------- basics
def test_help_has_examples(capsys):
    assert main(["--help"]) == 0
    out = capsys.readouterr().out
    assert "examples:" in out and "horizon demo" in out and "exit codes" in out


def test_no_command_is_usage_error(capsys):
    assert main([]) == 2


@pytest.mark.parametrize("argv", [
    ["trace"],
    ["frobnicate"],
    ["trace", "x.sgy", "--seed", "xline=1,twt=2", "--half-window", "many"],
    ["info"],
])
def test_usage_errors_exit_2(argv, capsys):
    assert main(argv) == 2
    one_error_line(capsys.readouterr().err)


def test_parse_seed():
    assert parse_seed("xline=1050, twt=1504.5") == {"xline": 1050.0, "twt": 1504.5}
    from horizon.cli import UsageError

    for bad in ("xline", "xline=abc", ",", "=3"):
        with pytest.raises(UsageError):
            parse_seed(bad)


# --------------------------------------------------------------------------- info
def test_info_segy(files, capsys):
    assert main(["info", str(files["sgy"])]) == 0
    out = capsys.readouterr().out
    assert "iline" in out and "xline" in out


def test_info_geotiff_json(files, capsys):
    assert main(["info", str(files["tif"]), "--json"]) == 0
    info = json.loads(capsys.readouterr().out)
    assert info["format"] == "geotiff"
    assert "32631" in json.dumps(info["crs"]) or "UTM" in json.dumps(info["crs"])


@pytest.mark.parametrize("name", ["missing.sgy", "random"])
def test_bad_files_exit_1(files, name, capsys):
    path = files[name] if name in files else files["dir"] / name
    assert main(["info", str(path)]) == 1
    line = one_error_line(capsys.readouterr().err)
    assert str(path.name) in line


def test_unknown_suffix_exit_1(files, capsys):
    assert main(["info", str(files["toml"])]) == 1
    one_error_line(capsys.readouterr().err)


def test_debug_shows_traceback(files, capsys):
    assert main(["--debug", "info", str(files["random"])]) == 1
    assert "Traceback" in capsys.readouterr().err


# --------------------------------------------------------------------------- trace
def test_trace_segy_inline(files, vol, tmp_path, capsys):
    from rerun.chunk import RrdReader

    out, pts, rrd = tmp_path / "pick.nc", tmp_path / "pick.txt", tmp_path / "pick.rrd"
    i = 4
    seed = f"xline={XL0 + 12},twt={twt_of(vol, 1, i, 12)}"
    ev = "peak" if vol.polarity[1] > 0 else "trough"
    code = main(["-q", "trace", str(files["sgy"]), "--inline", str(IL0 + i), "--seed", seed,
                 "--event", ev, "--out", str(out), "--export-points", str(pts),
                 "--rrd", str(rrd)])
    assert code == 0, capsys.readouterr().err
    assert capsys.readouterr().out == ""  # --quiet
    ds = xr.open_dataset(out)
    assert "twt" in ds and "xline" in ds.coords
    assert int(ds["iline"]) == IL0 + i
    err = np.abs(ds["twt"].values - vol.horizons[1, i, ds["along_index"].values] * DT)
    assert np.median(err) < DT
    ds.close()
    lines = [ln for ln in pts.read_text().splitlines() if not ln.startswith("#")]
    assert len(lines) > 10 and len(lines[0].split()) == 5
    summary = RrdReader(rrd).stream().collect().summary()
    assert "/curve/section_px/points" in summary and "/curve/optim/loss" in summary


def test_trace_params_file_and_set(files, vol, tmp_path):
    out = tmp_path / "p.nc"
    seed = f"xline={XL0 + 12},twt={twt_of(vol, 1, 4, 12)}"
    assert main(["-q", "trace", str(files["sgy"]), "--xline", str(XL0 + 12), "--seed",
                 f"iline={IL0 + 4},twt={twt_of(vol, 1, 4, 12)}", "--params",
                 str(files["toml"]), "--set", "max_jump=4", "--stop-threshold", "0.9",
                 "--out", str(out)]) == 0
    del seed
    ds = xr.open_dataset(out)
    p = json.loads(ds.attrs["params"])
    ds.close()
    assert p["half_window"] == 6 and p["lambda_reg"] == 0.05
    assert p["max_jump"] == 4 and p["stop_threshold"] == 0.9


@pytest.mark.parametrize("extra, code", [
    ([], 2),  # a 3-D volume needs --inline / --xline
    (["--inline", "999"], 2),  # not in the survey
    (["--inline", "104", "--set", "no_such=1"], 2),
    (["--inline", "104", "--set", "half_window=0"], 2),
    (["--inline", "104", "--params", "missing.toml"], 2),
])
def test_trace_bad_arguments(files, extra, code, capsys):
    argv = ["trace", str(files["sgy"]), "--seed", f"xline={XL0 + 3},twt=200"] + extra
    assert main(argv) == code
    one_error_line(capsys.readouterr().err)


def test_trace_bad_toml(files, capsys):
    assert main(["trace", str(files["sgy"]), "--inline", "104", "--seed",
                 f"xline={XL0 + 3},twt=200", "--params", str(files["bad_toml"])]) == 2
    assert "TOML" in one_error_line(capsys.readouterr().err)


def test_trace_seed_outside_is_usage_error(files, capsys):
    assert main(["trace", str(files["sgy"]), "--inline", "104", "--seed",
                 "xline=9999,twt=200"]) == 2
    assert "outside" in one_error_line(capsys.readouterr().err)


def test_trace_geotiff_map_coordinates(files, tmp_path, capsys):
    lane = files["lane"]
    r, c = lane.seed
    x = 500000.0 + 10.0 * (c + 0.5)
    y = 5700000.0 - 10.0 * (r + 0.5)
    out = tmp_path / "lane.zarr"
    code = main(["trace", str(files["tif"]), "--seed", f"x={x},y={y}", "--along", "y",
                 "--preset", "default", "--out", str(out)])
    assert code == 0, capsys.readouterr().err
    assert "traced" in capsys.readouterr().out
    ds = xr.open_zarr(out, consolidated=False)
    assert "x" in ds and "y" in ds.coords
    assert "spatial_ref" in ds.coords
    ds.close()


# --------------------------------------------------------------------------- surface
def test_surface_segy(files, vol, tmp_path, capsys):
    out, tif, pts = tmp_path / "h.zarr", tmp_path / "h.tif", tmp_path / "h.txt"
    ev = "peak" if vol.polarity[1] > 0 else "trough"
    seed = f"iline={IL0 + 5},xline={XL0 + 12},twt={twt_of(vol, 1, 5, 12)}"
    code = main(["surface", str(files["sgy"]), "--seed", seed, "--event", ev,
                 "--out", str(out), "--export-geotiff", str(tif), "--export-points", str(pts)])
    assert code == 0, capsys.readouterr().err
    ds = xr.open_zarr(out, consolidated=False)
    assert ds["twt"].dims == ("iline", "xline")
    err = np.abs(ds["twt"].values - vol.horizons[1] * DT)
    assert np.nanmedian(err) < DT
    ds.close()
    import rasterio

    with rasterio.open(tif) as src:
        assert (src.height, src.width) == vol.data.shape[:2]


# --------------------------------------------------------------------------- track
def test_track_npy(files, tmp_path, capsys):
    ps = files["ps"]
    out = tmp_path / "t.nc"
    t, y, x = ps.seed
    assert main(["track", str(files["npy"]), "--seed", f"t={t},y={y},x={x}", "--out",
                 str(out)]) == 0, capsys.readouterr().err
    ds = xr.open_dataset(out)
    d = np.hypot(ds["y_index"].values - ps.truth[ds["t_index"].values, 0],
                 ds["x_index"].values - ps.truth[ds["t_index"].values, 1])
    assert np.median(d) < 1.0
    ds.close()


def test_track_bad_seed(files, capsys):
    assert main(["track", str(files["npy"]), "--seed", "y=3,x=4"]) == 2
    one_error_line(capsys.readouterr().err)


def test_track_missing_stack(files, capsys):
    assert main(["track", str(files["dir"] / "nope.npy"), "--seed", "t=0,y=3,x=4"]) == 1
    one_error_line(capsys.readouterr().err)


# --------------------------------------------------------------------------- demo
def test_demo_small(tmp_path, capsys):
    from rerun.chunk import RrdReader

    out = tmp_path / "demo"
    assert main(["demo", "--small", "--out", str(out)]) == 0
    text = capsys.readouterr().out
    assert "P1" in text and "curve" in text and "track" in text
    for name in ("curve.nc", "lane.nc", "track.nc"):
        with xr.open_dataset(out / name) as ds:
            assert ds.sizes["point"] > 5
    summary = RrdReader(out / "demo.rrd").stream().collect().summary()
    assert "/curve/section_px/points" in summary and "/track/frames_px/image" in summary
    try:
        import horizon.surface  # noqa: F401
    except ImportError:
        assert "skipping the surface" in text
    else:
        with xr.open_zarr(out / "surface.zarr", consolidated=False) as ds:
            assert ds["twt"].dims == ("iline", "xline")
        assert "/surface/3d/horizon" in summary


# --------------------------------------------------------------------------- subprocess
def test_python_m_horizon(files, tmp_path):
    res = subprocess.run([sys.executable, "-m", "horizon", "--help"], capture_output=True,
                         text=True, timeout=120, check=False)
    assert res.returncode == 0 and "examples:" in res.stdout
    res = subprocess.run([sys.executable, "-m", "horizon", "info", str(files["random"])],
                         capture_output=True, text=True, timeout=120, check=False)
    assert res.returncode == 1
    one_error_line(res.stderr)
    assert "Traceback" not in res.stderr
    res = subprocess.run([sys.executable, "-m", "horizon", "trace", "--bogus"],
                         capture_output=True, text=True, timeout=120, check=False)
    assert res.returncode == 2
    one_error_line(res.stderr)
    res = subprocess.run([sys.executable, "-m", "horizon", "info", str(files["sgy"])],
                         capture_output=True, text=True, timeout=120, check=False)
    assert res.returncode == 0 and "xline" in res.stdout


def test_existing_output_needs_overwrite(files, vol, tmp_path, capsys):
    out = tmp_path / "x.nc"
    out.write_text("keep me")
    argv = ["trace", str(files["sgy"]), "--inline", str(IL0 + 4), "--seed",
            f"xline={XL0 + 12},twt={twt_of(vol, 1, 4, 12)}", "--out", str(out)]
    assert main(argv) == 1
    assert "--overwrite" in one_error_line(capsys.readouterr().err)
    assert out.read_text() == "keep me"
    assert main(argv + ["--overwrite", "-q"]) == 0
    with xr.open_dataset(out) as ds:
        assert ds.sizes["point"] > 5


def test_info_formats_map_coordinates(files, capsys):
    assert main(["info", str(files["sgy"])]) == 0
    out = capsys.readouterr().out
    assert "e+0" not in out


def test_pipeline_subcommand_is_wired(tmp_path, capsys):
    from horizon.cli import main

    assert main(["pipeline", "--help"]) == 0
    assert "config" in capsys.readouterr().out
    assert main(["pipeline", str(tmp_path / "missing.toml")]) == 2
    err = capsys.readouterr().err
    assert err.startswith("horizon: error:") and "missing.toml" in err
