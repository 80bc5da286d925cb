"""MDIO / Zarr seismic stores as inputs, and ``horizon convert``."""

from __future__ import annotations

import numpy as np
import pytest
import xarray as xr

from horizon import io as hio
from horizon import synthetic
from horizon.cli import main
from horizon.errors import HorizonIOError
from horizon.surface import trace_surface

IL0, XL0, DT = 100, 300, 4.0


@pytest.fixture(scope="module")
def vol():
    return synthetic.seismic_volume(12, 20, 120, n_reflectors=3, noise=0.05, seed=7)


@pytest.fixture(scope="module")
def sgy(tmp_path_factory, vol):
    import segyio

    d = tmp_path_factory.mktemp("mdio")
    ni, nx, ns = vol.data.shape
    spec = segyio.spec()
    spec.ilines = list(range(IL0, IL0 + ni))
    spec.xlines = list(range(XL0, XL0 + nx))
    spec.samples = list(np.arange(ns) * DT)
    spec.format = 5
    spec.sorting = 2
    cx, cy = vol.cdp_xy()
    path = d / "cube.sgy"
    with segyio.create(str(path), spec) as f:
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
    return path


def _mdio_like(da: xr.DataArray, path):
    """A store in MDIO's v1 post-stack layout, written with xarray."""
    ds = da.rename({"iline": "inline", "xline": "crossline", "twt": "time"}).chunk(
        {"inline": 8, "crossline": 8, "time": 64}).to_dataset(name="amplitude")
    ds["trace_mask"] = xr.ones_like(ds["cdp_x"], dtype=bool)
    ds["headers"] = (("inline", "crossline"), np.zeros(da.shape[:2], np.int32))
    ds.attrs = {"name": "PostStack3DTime", "apiVersion": "1.1.3"}
    ds.to_zarr(path, consolidated=False)
    return path


@pytest.mark.parametrize("suffix", [".zarr", ".mdio"])
def test_convert_and_open(sgy, tmp_path, suffix, capsys):
    out = tmp_path / f"cube{suffix}"
    assert main(["convert", str(sgy), str(out)]) == 0, capsys.readouterr().err
    ref = hio.open_segy(sgy)
    da = hio.open(out)
    assert da.dims == ("iline", "xline", "twt")
    assert da.chunks is not None  # lazy and chunked
    assert set(da.coords) >= {"iline", "xline", "twt", "cdp_x", "cdp_y"}
    np.testing.assert_array_equal(da.values, ref.values)
    np.testing.assert_array_equal(da["cdp_x"].values, ref["cdp_x"].values)
    np.testing.assert_array_equal(da["twt"].values, ref["twt"].values)
    np.testing.assert_array_equal(da["iline"].values, ref["iline"].values)
    # the input is never replaced; an existing output only with --overwrite
    before = sgy.read_bytes()
    assert main(["convert", str(sgy), str(out)]) == 1
    assert "already exists" in capsys.readouterr().err
    assert main(["convert", str(sgy), str(out), "--overwrite"]) == 0
    assert sgy.read_bytes() == before
    assert main(["info", str(out)]) == 0
    assert "iline" in capsys.readouterr().out


def test_surface_from_stores_equals_in_memory(sgy, vol, tmp_path):
    ref_da = hio.open_segy(sgy).load()
    seed = {"iline": IL0 + 6, "xline": XL0 + 10,
            "twt": float(vol.horizons[1, 6, 10] * DT)}
    ev = "peak" if vol.polarity[1] > 0 else "trough"
    ref = trace_surface(ref_da, seed, event=ev, workers=1)
    # the lazily indexed SEG-Y itself (read in bricks) gives the same surface
    lazy_sgy = hio.open_segy(sgy)
    from horizon.bricks import is_lazy

    assert is_lazy(lazy_sgy)
    same = trace_surface(lazy_sgy, seed, event=ev, workers=1)
    for k in ("sample_index", "similarity", "flags", "amplitude", "dip_iline"):
        assert np.array_equal(getattr(ref, k), getattr(same, k), equal_nan=True), k
    store = _mdio_like(hio.open_segy(sgy), tmp_path / "survey.mdio")
    da = hio.open(store)
    assert da.dims == ("iline", "xline", "twt") and da.chunks is not None
    got = trace_surface(da, seed, event=ev, workers=1)
    for k in ("sample_index", "similarity", "flags", "amplitude", "dip_iline"):
        assert np.array_equal(getattr(ref, k), getattr(got, k), equal_nan=True), k
    assert got.coverage > 0.9
    # the CLI reads it lazily too
    out = tmp_path / "h.nc"
    seed_txt = ",".join(f"{k}={v}" for k, v in seed.items())
    assert main(["surface", str(store), "--seed", seed_txt, "--event", ev, "--out",
                 str(out), "-q"]) == 0
    with xr.open_dataset(out) as ds:
        np.testing.assert_array_equal(ds["sample_index"].values, ref.sample_index)


def test_store_without_seismic_dims(tmp_path, capsys):
    bad = tmp_path / "bad.mdio"
    xr.Dataset({"amplitude": (("x", "y"), np.zeros((3, 4)))}).to_zarr(bad,
                                                                      consolidated=False)
    with pytest.raises(HorizonIOError) as ei:
        hio.open(bad)
    msg = str(ei.value)
    assert "\n" not in msg
    assert "bad.mdio" in msg and "amplitude('x', 'y')" in msg and "inline, crossline" in msg
    assert main(["surface", str(bad), "--seed", "iline=1,xline=1,twt=1"]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "bad.mdio" in err[0]
    # a plain Zarr store without a seismic variable stays a horizon store (Dataset)
    plain = tmp_path / "plain.zarr"
    hio.write(xr.Dataset({"a": (("x",), np.arange(3.0))}), plain)
    assert isinstance(hio.open(plain), xr.Dataset)


def test_convert_failure_leaves_nothing(sgy, tmp_path, monkeypatch):
    out = tmp_path / "x.zarr"

    def boom(self, *a, **k):
        raise RuntimeError("disk full")

    monkeypatch.setattr(xr.Dataset, "to_zarr", boom)
    with pytest.raises(HorizonIOError, match="nothing was written"):
        hio.convert(sgy, out)
    assert list(tmp_path.iterdir()) == []
    with pytest.raises(HorizonIOError, match="expected .mdio or .zarr"):
        hio.convert(sgy, tmp_path / "x.sgy")


def test_convert_with_mdio_ingestion(sgy, tmp_path):
    pytest.importorskip("mdio")  # the [mdio] extra: MDIO's own SEG-Y ingestion
    out = hio.convert(sgy, tmp_path / "cube.mdio")
    da = hio.open(out)
    ref = hio.open_segy(sgy)
    assert da.dims == ("iline", "xline", "twt")
    np.testing.assert_array_equal(da.values, ref.values)
    np.testing.assert_array_equal(da["iline"].values, ref["iline"].values)
