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


def test_geojson_line_with_crs_and_per_vertex_lists(curve, tmp_path):
    out = export_vector(curve.to_dataset(), tmp_path / "c.geojson")
    info = pyogrio.read_info(out)
    assert info["crs"] == "EPSG:32618" and info["geometry_type"] == "LineString"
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
