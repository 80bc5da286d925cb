"""The interpreter's commands end to end: several seeds, --guide, export, attributes,
plot (tiny generated volumes)."""

from __future__ import annotations

import numpy as np
import pytest

from horizon import io, synthetic
from horizon.cli import main

DT = 4.0


def one_error_line(err: str) -> str:
    lines = [ln for ln in err.strip().splitlines() if ln.strip()]
    assert len(lines) == 1, err
    assert lines[0].startswith("horizon: error: "), err
    return lines[0]


@pytest.fixture(scope="module")
def case(tmp_path_factory):
    d = tmp_path_factory.mktemp("interp")
    v = synthetic.seismic_volume(22, 18, 160, n_reflectors=3, noise=0.05, amplitude_fold=3,
                                 seed=3)
    path = d / "vol.nc"
    io.write(v.to_dataarray().to_dataset(name="data"), path)
    seeds = [f"iline={100 + 8},xline={300 + 9},twt={v.horizons[r, 8, 9] * DT:.3f}"
             for r in range(3)]
    out = d / "set.nc"
    args = ["surface", str(path), "--workers", "1", "--out", str(out), "-q"]
    for s in seeds:
        args += ["--seed", s]
    for n in ("a", "b", "c"):
        args += ["--name", n]
    assert main(args) == 0
    return {"dir": d, "vol": v, "path": path, "set": out, "seeds": seeds}


def test_surface_several_seeds(case):
    ds = io.read(case["set"])
    assert ds["twt"].dims == ("horizon", "iline", "xline")
    assert list(ds.horizon.values) == ["a", "b", "c"]
    z = ds["sample_index"].values
    assert not np.any(np.diff(z, axis=0) <= 0)
    for r in range(3):
        assert np.mean(np.abs(z[r] - case["vol"].horizons[r]) <= 1) > 0.95


def test_surface_crossing_seeds_exit_2(case, tmp_path, capsys):
    s = case["seeds"]
    code = main(["surface", str(case["path"]), "--seed", s[1], "--seed", s[0],
                 "--out", str(tmp_path / "x.nc")])
    assert code == 2
    assert "would force horizons 1 and 2 to cross" in one_error_line(capsys.readouterr().err)
    assert not (tmp_path / "x.nc").exists()


def test_export_every_format(case, tmp_path, capsys):
    pytest.importorskip("xtgeo")
    d = tmp_path
    vol = io.read(case["path"])["data"]
    assert main(["export", str(case["set"]), "--format", "irap_binary", "-o",
                 str(d / "s.gri"), "-q"]) == 0
    ds = io.read(case["set"])
    for n in ("a", "b", "c"):
        back = io.open_surface(d / f"s_{n}.gri", vol)
        np.testing.assert_allclose(back.values, ds["twt"].sel(horizon=n).values, atol=0.01)
    assert main(["export", str(case["set"]), "--format", "points", "--horizon", "b", "-o",
                 str(d / "b.txt"), "-q"]) == 0
    back = io.open_surface(d / "b.txt", vol)
    np.testing.assert_allclose(back.values, ds["twt"].sel(horizon="b").values, atol=0.01)
    assert main(["export", str(case["set"]), "--format", "gpkg", "--horizon", "a", "-o",
                 str(d / "a.gpkg"), "-q"]) == 0
    import pyogrio

    info = pyogrio.read_info(d / "a.gpkg")
    assert info["features"] == 22 * 18 and info["geometry_type"] == "Point"
    # existing outputs are not replaced without --overwrite
    code = main(["export", str(case["set"]), "--format", "irap_binary", "-o",
                 str(d / "s.gri")])
    assert code == 1 and "already exists" in one_error_line(capsys.readouterr().err)


def test_attributes_command(case, tmp_path):
    out = tmp_path / "att.nc"
    assert main(["attributes", str(case["set"]), str(case["path"]), "--out", str(out),
                 "-q"]) == 0
    att = io.read(out)
    for v in ("amplitude", "rms_amplitude", "similarity", "dip", "azimuth"):
        assert att[v].dims == ("horizon", "iline", "xline")
    assert att["isochron"].dims == ("interval", "iline", "xline")


def test_guide_from_a_grid(case, tmp_path, capsys):
    pytest.importorskip("xtgeo")
    d = tmp_path
    assert main(["export", str(case["set"]), "--format", "irap_ascii", "--horizon", "b",
                 "-o", str(d / "b.fgr"), "-q"]) == 0
    out = d / "g.nc"
    assert main(["surface", str(case["path"]), "--guide", str(d / "b.fgr"), "--workers", "1",
                 "--out", str(out)]) == 0
    assert "guide:" in capsys.readouterr().out
    z = io.read(out)["sample_index"].values
    assert np.mean(np.abs(z - case["vol"].horizons[1]) <= 1) > 0.95


def test_plot_map_and_section(case, tmp_path):
    pytest.importorskip("matplotlib")
    from PIL import Image

    m = tmp_path / "map.png"
    assert main(["plot", str(case["set"]), "-o", str(m), "--size", "9x4", "--dpi", "50",
                 "-q"]) == 0
    with Image.open(m) as im:
        assert im.size == (450, 200)
    s = tmp_path / "sec.png"
    assert main(["plot", str(case["set"]), str(case["path"]), "--section", "iline=108", "-o",
                 str(s), "--size", "6x4", "--dpi", "40", "-q"]) == 0
    with Image.open(s) as im:
        img = np.asarray(im.convert("RGB"))
    assert img.shape == (160, 240, 3)
    # the picks are drawn in colour over a grey section
    rgb = img.astype(int)
    assert np.sum(np.ptp(rgb, axis=2) > 80) > 100


def test_plot_bad_section_exit_2(case, tmp_path, capsys):
    code = main(["plot", str(case["set"]), "--section", "iline=108", "-o",
                 str(tmp_path / "x.png")])
    assert code == 2
    assert "needs the VOLUME" in one_error_line(capsys.readouterr().err)


def test_surface_prints_and_keeps_a_polarity_doubt(tmp_path, capsys):
    import json

    v = synthetic.seismic_volume(22, 18, 160, n_reflectors=3, noise=0.05, seed=3)
    da = v.to_dataarray()
    i, j = 8, 9
    k = round(float(v.horizons[1, i, j]))
    # a noise spike flips the seed's one sample; the traces around keep the polarity
    da.values[i, j, k] *= -2.0
    path = tmp_path / "spiked.nc"
    io.write(da.to_dataset(name="data"), path)
    out = tmp_path / "h.nc"
    seed = f"iline={100 + i},xline={300 + j},twt={k * DT:.3f}"
    assert main(["surface", str(path), "--seed", seed, "--workers", "1",
                 "--out", str(out)]) == 0
    err = capsys.readouterr().err
    lines = [ln for ln in err.splitlines() if "polarity" in ln]
    assert len(lines) == 1 and lines[0].startswith("horizon: warning: polarity ")
    assert "flagged doubt (128)" in lines[0]
    rec = json.loads(io.read(out).attrs["info"])["polarity"]
    assert rec["overruled"] and rec["doubt"]
    # told the polarity: nothing to say
    ev = "peak" if v.polarity[1] > 0 else "trough"
    assert main(["surface", str(path), "--seed", seed, "--workers", "1", "--event", ev,
                 "--out", str(tmp_path / "t.nc")]) == 0
    assert "polarity" not in capsys.readouterr().err
