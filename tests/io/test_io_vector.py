"""GIS outputs of raster curves: GeoPackage, GeoJSON, point CSV, read back by GDAL."""

from __future__ import annotations

import json

import numpy as np
import pytest

pyogrio = pytest.importorskip("pyogrio")

from horizon import trace_curve
from horizon.errors import HorizonIOError
from horizon.io import export_points, export_vector, open_geotiff
from tests.raster_fixtures import ring, write_tif


@pytest.fixture(scope="module")
def curve(tmp_path_factory):
    img, (cr, cc), rad = ring()
    path = write_tif(tmp_path_factory.mktemp("r") / "ring.tif", np.stack([img, 1 - img]))
    return trace_curve(open_geotiff(path, band=[1, 2]), {"row": cr, "col": cc + rad})


def test_geopackage_line_and_vertices_in_the_raster_crs(curve, tmp_path):
    out = export_vector(curve, tmp_path / "c.gpkg")
    layers = {name: kind for name, kind in pyogrio.list_layers(out)}
    assert layers == {"curve": "LineString", "curve_vertices": "Point"}
    info = pyogrio.read_info(out, layer="curve")
    assert info["crs"] == "EPSG:32618" and info["features"] == 1
    assert json.loads(info["layer_metadata"]["params"])["half_window"] == \
        curve.params.half_window
    meta, _, geom, fields = pyogrio.raw.read(out, layer="curve")
    import shapely

    line = shapely.from_wkb(geom[0])
    np.testing.assert_allclose(np.asarray(line.coords), np.column_stack([curve.x, curve.y]))
    names = list(meta["fields"])
    assert fields[names.index("stop_forward")][0] == curve.stop_reason["forward"]
    vinfo = pyogrio.read_info(out, layer="curve_vertices")
    assert vinfo["features"] == len(curve)
    vmeta, _, _, vfields = pyogrio.raw.read(out, layer="curve_vertices")
    vn = list(vmeta["fields"])
    np.testing.assert_allclose(vfields[vn.index("similarity")], curve.similarity)
    np.testing.assert_array_equal(vfields[vn.index("flags")], curve.flags)


def _coords(path):
    import shapely

    _, _, geom, _ = pyogrio.raw.read(path, layer="curve")
    return np.asarray(shapely.from_wkb(geom[0]).coords)


def test_geojson_is_rfc7946_wgs84_lon_lat_by_default(curve, tmp_path):
    from pyproj import Transformer

    out = export_vector(curve.to_dataset(), tmp_path / "c.geojson")
    doc = json.loads(out.read_text())
    assert "crs" not in doc  # RFC 7946: WGS 84 only, no crs member
    info = pyogrio.read_info(out)
    assert info["crs"] in ("EPSG:4326", "OGC:CRS84") and info["geometry_type"] == "LineString"
    lonlat = _coords(out)
    lon, lat = Transformer.from_crs("EPSG:32618", "EPSG:4326", always_xy=True).transform(
        curve.x, curve.y)
    np.testing.assert_allclose(lonlat[:, 0], lon, atol=2e-8)
    np.testing.assert_allclose(lonlat[:, 1], lat, atol=2e-8)
    # back in the raster's CRS, GDAL's positions are those traced (to the centimetre)
    bx, by = Transformer.from_crs("EPSG:4326", "EPSG:32618", always_xy=True).transform(
        lonlat[:, 0], lonlat[:, 1])
    np.testing.assert_allclose(bx, curve.x, atol=0.01)
    np.testing.assert_allclose(by, curve.y, atol=0.01)
    props = doc["features"][0]["properties"]
    assert props["source_crs"] == "EPSG:32618" and "RFC 7946" in props["coordinates"]


def test_geojson_keeps_the_raster_crs_when_asked(curve, tmp_path):
    out = export_vector(curve, tmp_path / "c.geojson", geojson_crs="raster")
    info = pyogrio.read_info(out)
    assert info["crs"] == "EPSG:32618"
    np.testing.assert_allclose(_coords(out), np.column_stack([curve.x, curve.y]))
    with pytest.raises(HorizonIOError, match="geojson_crs"):
        export_vector(curve, tmp_path / "d.geojson", geojson_crs="utm")


def test_a_curve_without_crs_is_written_without_one_and_without_warnings(tmp_path):
    # every warning is an error here: pyogrio's "'crs' was not provided" failed this
    img, (cr, cc), rad = ring()
    path = write_tif(tmp_path / "plain.tif", img, crs=None)
    c = trace_curve(open_geotiff(path), {"row": cr, "col": cc + rad})
    for name in ("p.gpkg", "p.geojson"):
        out = export_vector(c, tmp_path / name)
        info = pyogrio.read_info(out, layer="curve")
        # a GeoJSON has no way to say "no CRS": readers take it as WGS 84
        assert info["crs"] is None if name.endswith(".gpkg") else info["crs"] == "EPSG:4326"
        np.testing.assert_allclose(_coords(out), np.column_stack([c.x, c.y]))
    meta = pyogrio.read_info(tmp_path / "p.gpkg", layer="curve")["layer_metadata"]
    assert meta["units"] == "pixels" and "pixel units" in meta["source_crs"]
    props = json.loads((tmp_path / "p.geojson").read_text())["features"][0]["properties"]
    assert props["units"] == "pixels" and "column + 0.5" in props["source_crs"]


def test_describe_vector_gives_layers_crs_and_the_tracing_parameters(curve, tmp_path):
    from horizon import io

    out = export_vector(curve, tmp_path / "c.gpkg")
    d = io.describe(out)
    assert d["format"] == "GPKG" and d["crs"] == "EPSG:32618"
    assert d["layers"]["curve"]["geometry"] == "LineString"
    assert d["layers"]["curve"]["features"] == 1
    assert d["layers"]["curve_vertices"]["features"] == len(curve)
    assert d["curve"]["n_points"] == len(curve)
    assert d["curve"]["stop_forward"] == curve.stop_reason["forward"]
    assert json.loads(d["metadata"]["params"])["half_window"] == curve.params.half_window
    g = io.describe(export_vector(curve, tmp_path / "c.geojson"))
    assert g["format"] == "GeoJSON" and g["curve"]["n_points"] == len(curve)
    lo, hi = np.array(g["layers"]["curve"]["bounds"][:2]), g["layers"]["curve"]["bounds"][2:]
    assert -180 <= lo[0] <= hi[0] <= 180  # lon/lat
    with pytest.raises(HorizonIOError, match="vector file"):
        io.open(out)


def test_geojson_per_vertex_lists(curve, tmp_path):
    out = export_vector(curve.to_dataset(), tmp_path / "c.geojson")
    doc = json.loads(out.read_text())
    props = doc["features"][0]["properties"]
    sim = props["similarity"]  # GDAL writes the JSON list as a native array
    sim = json.loads(sim) if isinstance(sim, str) else sim
    np.testing.assert_allclose(sim, curve.similarity, atol=1e-4)
    assert props["n_points"] == len(curve)
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]


def test_vector_refuses_to_overwrite_and_unknown_suffixes(curve, tmp_path):
    out = export_vector(curve, tmp_path / "c.gpkg")
    before = out.read_bytes()
    with pytest.raises(HorizonIOError, match="already exists"):
        export_vector(curve, out)
    assert out.read_bytes() == before
    with pytest.raises(HorizonIOError, match="unknown vector format"):
        export_vector(curve, tmp_path / "c.shp")


def test_raster_points_csv_in_map_coordinates(curve, tmp_path):
    out = export_points(curve.to_dataset(), tmp_path / "p.csv")
    lines = out.read_text().splitlines()
    assert lines[0].split(",")[:4] == ["x", "y", "row", "col"]
    tab = np.loadtxt(out, delimiter=",", skiprows=1)
    assert tab.shape[0] == len(curve)
    np.testing.assert_allclose(tab[:, 0], curve.x, atol=1e-3)
    np.testing.assert_allclose(tab[:, 1], curve.y, atol=1e-3)
    # GDAL reads it as a CSV table with the same columns
    info = pyogrio.read_info(out)
    assert list(info["fields"][:2]) == ["x", "y"] and info["features"] == len(curve)
