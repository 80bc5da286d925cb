"""write / read: NetCDF and Zarr round trips, atomicity, input protection, attrs."""

from __future__ import annotations

import json

import numpy as np
import pytest
import xarray as xr

import horizon.io as hio
from horizon.errors import HorizonIOError
from horizon.io import store


def _dataset(fx):
    da = hio.open_segy(fx["irregular"])
    ds = da.to_dataset(promote_attrs=True)
    ds["twt_pick"] = (("iline", "xline"), np.where(np.isnan(da.cdp_x), np.nan, 200.0))
    ds.attrs.update(hio.provenance(source=str(fx["irregular"]), params={"W": 5, "a": [1, 2]},
                                   converged=True, note=None, pair=(1, 2)))
    ds["twt_pick"].attrs.update(units="ms", flagged=False)
    return ds


@pytest.mark.parametrize("suffix", [".nc", ".zarr"])
def test_round_trip_identical(fx, tmp_path, suffix):
    ds = _dataset(fx)
    p = hio.write(ds, tmp_path / f"out{suffix}")
    back = hio.read(p)
    expected = ds.load()
    xr.testing.assert_identical(back, expected)
    assert back.attrs["converged"] is True and back.attrs["note"] is None
    assert back.attrs["params"] == {"W": 5, "a": [1, 2]}
    assert back["twt_pick"].attrs["flagged"] is False
    assert "horizon_json_attrs" not in back.attrs
    assert ds.attrs["converged"] is True  # the input was not modified
    back.close()


def test_raster_round_trip_keeps_spatial_ref(fx, tmp_path):
    da = hio.open_geotiff(fx["raster_crs"])
    for suffix in (".nc", ".zarr"):
        back = hio.read(hio.write(da, tmp_path / f"r{suffix}"))
        assert "spatial_ref" in back.coords
        xr.testing.assert_identical(back["data"], da)


def test_dataarray_written_as_dataset(fx, tmp_path):
    da = hio.open_segy(fx["line2d"])
    back = hio.read(hio.write(da, tmp_path / "l.nc"))
    assert list(back.data_vars) == ["data"]
    xr.testing.assert_identical(back["data"], da.load())


def test_encoded_attrs_are_netcdf_safe(fx):
    enc = store.encode_attrs({"a": True, "b": None, "c": {"x": 1}, "d": [1, "s"], "e": 3,
                              "f": "text"})
    assert enc["a"] == "true" and enc["b"] == "null" and enc["e"] == 3 and enc["f"] == "text"
    assert json.loads(enc["horizon_json_attrs"]) == ["a", "b", "c", "d"]
    assert store.decode_attrs(enc) == {"a": True, "b": None, "c": {"x": 1}, "d": [1, "s"],
                                       "e": 3, "f": "text"}


def test_refuses_existing_without_overwrite(fx, tmp_path):
    ds = _dataset(fx)
    p = hio.write(ds, tmp_path / "o.nc")
    with pytest.raises(HorizonIOError, match="overwrite=True"):
        hio.write(ds, p)
    hio.write(ds.isel(iline=slice(0, 2)), p, overwrite=True)
    assert hio.read(p).sizes["iline"] == 2


def test_zarr_overwrite_replaces_directory(fx, tmp_path):
    ds = _dataset(fx)
    p = hio.write(ds, tmp_path / "o.zarr")
    hio.write(ds.isel(iline=slice(0, 2)), p, overwrite=True)
    assert hio.read(p).sizes["iline"] == 2
    assert sorted(x.name for x in tmp_path.iterdir()) == ["o.zarr"]


@pytest.mark.parametrize("name", ["irregular", "raster_crs"])
def test_refuses_to_overwrite_an_input(fx, tmp_path, name):
    src = tmp_path / fx[name].name
    src.write_bytes(fx[name].read_bytes())
    da = hio.open(src)
    with pytest.raises(HorizonIOError) as info:
        hio.write(da, src.with_name(src.name), overwrite=True)
    msg = str(info.value)
    assert msg.count(src.name) >= 2 and "input" in msg
    assert src.read_bytes() == fx[name].read_bytes()


def test_refuses_to_overwrite_the_store_it_reads(fx, tmp_path):
    p = hio.write(_dataset(fx), tmp_path / "o.nc")
    back = hio.read(p)
    with pytest.raises(HorizonIOError, match="input"):
        hio.write(back, p, overwrite=True)


def _failing(kind):
    def boom(ds, tmp):
        if kind == "netcdf":
            tmp.write_bytes(b"\x89HDF partial")
        else:
            (tmp / "data").mkdir(parents=True)
            (tmp / "zarr.json").write_text("{")
        raise RuntimeError("disk full (simulated)")
    return boom


@pytest.mark.parametrize(("suffix", "kind", "fn"), [(".nc", "netcdf", "_to_netcdf"),
                                                    (".zarr", "zarr", "_to_zarr")])
def test_failed_write_leaves_nothing(fx, tmp_path, monkeypatch, suffix, kind, fn):
    ds = _dataset(fx)
    monkeypatch.setattr(store, fn, _failing(kind))
    target = tmp_path / f"new{suffix}"
    with pytest.raises(HorizonIOError, match="disk full") as info:
        hio.write(ds, target)
    assert "new" + suffix in str(info.value)
    assert list(tmp_path.iterdir()) == []
    # and a failed overwrite keeps the old store intact
    monkeypatch.undo()
    hio.write(ds, target)
    before = hio.read(target).load()
    monkeypatch.setattr(store, fn, _failing(kind))
    with pytest.raises(HorizonIOError):
        hio.write(ds.isel(iline=slice(0, 1)), target, overwrite=True)
    xr.testing.assert_identical(hio.read(target).load(), before)
    assert sorted(x.name for x in tmp_path.iterdir()) == [target.name]


def test_bad_targets(fx, tmp_path):
    ds = _dataset(fx)
    with pytest.raises(HorizonIOError, match=r"\.nc"):
        hio.write(ds, tmp_path / "o.csv")
    with pytest.raises(HorizonIOError, match="does not exist"):
        hio.write(ds, tmp_path / "missing_dir" / "o.nc")


def test_provenance():
    p = hio.provenance(source="a.sgy", seed={"iline": 3})
    assert p["software"] == "horizon" and p["horizon_version"]
    assert p["source"] == "a.sgy" and p["seed"] == {"iline": 3}
    assert "T" in p["created"]
