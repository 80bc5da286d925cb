"""Recordings of several horizons open with the interpreter's layout (rerun blueprint)."""

import numpy as np
import pytest

import horizon
from horizon import synthetic

rr = pytest.importorskip("rerun")


def _blueprint_view_names(path):
    from rerun.chunk import RrdReader

    r = RrdReader(path)
    names = []
    for bp in r.blueprints():
        for ch in r.stream(store=bp).to_chunks():
            rb = ch.to_record_batch()
            for c in rb.schema.names:
                if c.endswith("display_name"):
                    names += [x[0] for x in rb.column(c).to_pylist() if x]
    return set(names)


def _column(path, entity, comp):
    from rerun.chunk import RrdReader

    out = []
    for ch in RrdReader(path).stream().to_chunks():
        rb = ch.to_record_batch()
        if ch.entity_path == entity and comp in rb.schema.names:
            out += rb.column(comp).to_pylist()
    return out


def test_recording_of_several_horizons_has_map_profiles_and_layout(tmp_path):
    from horizon.log import Recorder

    rr.set_strict_mode(True)
    v = synthetic.seismic_volume(16, 14, 120, n_reflectors=2, noise=0.05, seed=2,
                                 amplitude_fold=3)
    da = v.to_dataarray()
    path = tmp_path / "s.rrd"
    with Recorder(path) as rec:
        res = horizon.trace_surfaces(da, [(8, 7, float(v.horizons[r, 8, 7])) for r in range(2)],
                                     recorder=rec, workers=1)
    names = _blueprint_view_names(path)
    for h in ("h1", "h2"):
        for view in ("3-D", "map (twt)", "inline with the pick", "crossline with the pick",
                     "along the inline", "along the crossline", "log"):
            assert f"surface_{h}: {view}" in names, (h, view, sorted(names))
    fmt = _column(path, "/surface_h1/map_px/image", "Image:format")[0][0]
    assert (fmt["width"], fmt["height"]) == (14, 16)
    sim = np.asarray(_column(path, "/surface_h2/along_inline/similarity",
                             "Scalars:scalars"), dtype=float).ravel()
    expect = res.surfaces[1].similarity[8]
    np.testing.assert_allclose(sim, expect[np.isfinite(expect)], rtol=1e-6)
    jumps = _column(path, "/surface_h1/along_xline/flag_jump", "Scalars:scalars")
    assert len(jumps) == 16
