"""horizon.log.Recorder: recordings read back with rerun's RrdReader."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest
import rerun as rr
from rerun.chunk import RrdReader

import horizon
from horizon import synthetic
from horizon.log import Recorder, colormap


@pytest.fixture(autouse=True)
def strict():
    rr.set_strict_mode(True)
    yield
    rr.set_strict_mode(False)


def entities(path) -> dict[str, str]:
    """{entity path: summary line} of a recording."""
    out = {}
    for line in RrdReader(path).stream().collect().summary().splitlines():
        out[line.split()[0]] = line
    return out


def column(path, entity, name) -> list:
    """All rows of one component column of one entity (chunks concatenated)."""
    rows = []
    for ch in RrdReader(path).stream().to_chunks():
        if ch.entity_path != entity:
            continue
        b = ch.to_record_batch()
        if name in b.schema.names:
            rows.extend(b.column(name).to_pylist())
    return rows


@pytest.fixture(scope="module")
def section():
    sec = synthetic.seismic_section(90, 160, n_reflectors=4, noise=0.05, fault_throw=5.0, seed=4)
    return sec, sec.to_dataarray()


@pytest.fixture(scope="module")
def curve(section):
    sec, da = section
    twt = float(sec.horizons[2, 30] * sec.dt_ms)
    p = horizon.TraceParams.seismic(event="peak" if sec.polarity[2] > 0 else "trough",
                                    record=True, record_every=5)
    return horizon.trace_curve(da, {"xline": 1030, "twt": twt}, params=p)


def test_import_horizon_does_not_import_rerun():
    code = ("import sys, numpy as np, horizon, horizon.log\n"
            "from horizon import synthetic\n"
            "s = synthetic.seismic_section(40, 120, n_reflectors=3, seed=0)\n"
            "horizon.trace_curve(s.data, (10, float(s.horizons[1, 10])), axis=0)\n"
            "assert 'rerun' not in sys.modules, 'rerun imported'\n"
            "print('ok')\n")
    # generous timeout: a cold numba cache compiles the kernels in the child
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         timeout=900, check=False)
    assert res.returncode == 0, res.stderr
    assert "ok" in res.stdout


def test_needs_a_destination():
    with pytest.raises(ValueError, match="destination"):
        Recorder(None)


def test_curve_recording(tmp_path, section, curve):
    _sec, da = section
    path = tmp_path / "c.rrd"
    with Recorder(path, recording_id="test-curve") as rec:
        root = rec.log_curve(da, curve)
    assert root == "curve"
    ents = entities(path)
    for e in ("/curve/section_px/image", "/curve/section_px/seed", "/curve/section_px/curve",
              "/curve/section_px/points", "/curve/section_px/candidate",
              "/curve/optim/loss", "/curve/coords/curve", "/curve/profile/twt",
              "/curve/profile/similarity", "/curve/log", "/curve/summary"):
        assert e in ents, e
    assert "iteration" in ents["/curve/optim/loss"]
    assert "iteration" in ents["/curve/section_px/candidate"]
    assert "xline" in ents["/curve/profile/twt"]

    # the section is shown with twt down the rows: x = xline index, y = twt sample
    pts = np.asarray(column(path, "/curve/section_px/points", "Points2D:positions")[0])
    np.testing.assert_allclose(pts[:, 0], curve.along, atol=1e-5)
    np.testing.assert_allclose(pts[:, 1], curve.across, atol=1e-4)
    fmt = column(path, "/curve/section_px/image", "Image:format")[0][0]
    assert (fmt["width"], fmt["height"]) == (da.sizes["xline"], da.sizes["twt"])
    # colours follow the similarity
    cols = column(path, "/curve/section_px/points", "Points2D:colors")[0]
    rgba = colormap(curve.similarity, 0.0, 1.0)
    packed = [(int(r) << 24) | (int(g) << 16) | (int(b) << 8) | 255 for r, g, b in rgba]
    assert cols == packed
    # data coordinates: (xline, twt in ms)
    strips = column(path, "/curve/coords/curve", "LineStrips2D:strips")[0]
    xy = np.concatenate([np.asarray(s) for s in strips])
    np.testing.assert_allclose(xy[:, 0], curve.along_coords, atol=1e-4)
    np.testing.assert_allclose(xy[:, 1], curve.across_coords, rtol=1e-6)
    # the objective: every finite value of the history, on one iteration timeline
    loss = np.asarray(column(path, "/curve/optim/loss", "Scalars:scalars")).ravel()
    h = curve.history["loss"]
    np.testing.assert_allclose(loss, h[np.isfinite(h)])
    it = column(path, "/curve/optim/loss", "iteration")
    assert it == sorted(it) and len(set(it)) == len(it)
    # stop reasons in the text log
    texts = [t[0] for t in column(path, "/curve/log", "TextLog:text")]
    assert f"stop forward: {curve.stop_reason['forward']}" in texts
    assert f"stop backward: {curve.stop_reason['backward']}" in texts
    # a default layout is stored
    assert RrdReader(path).blueprints()


def test_candidates_match_history(tmp_path, section, curve):
    _sec, da = section
    path = tmp_path / "c.rrd"
    with Recorder(path) as rec:
        rec.log_curve(da, curve)
    strips = column(path, "/curve/section_px/candidate", "LineStrips2D:strips")
    coef = curve.history["coef"]
    n_finite = int(np.isfinite(coef).all(axis=-1).sum())
    assert len(strips) == n_finite
    # the first candidate of segment 0 is its polynomial at the knot
    first = np.asarray(strips[0][0])
    c = coef[0, 0]
    assert first[0, 0] == pytest.approx(curve.knots[0])
    assert first[0, 1] == pytest.approx(c[0], abs=1e-4)


def test_flagged_points(tmp_path, section, curve):
    _sec, da = section
    # the section has a fault at trace 62: the tracer inserts a jump there and flags it
    assert np.any(curve.flags), "the fault should have produced a flagged point"
    path = tmp_path / "c.rrd"
    with Recorder(path) as rec:
        rec.log_curve(da, curve)
    pos = np.asarray(column(path, "/curve/section_px/flagged", "Points2D:positions")[0])
    fl = np.nonzero(curve.flags)[0]
    np.testing.assert_allclose(pos[:, 0], curve.along[fl], atol=1e-5)


def test_plain_array_lane_positions(tmp_path):
    lane = synthetic.lane_image(120, 160, dashed=False, rng=2)
    c = horizon.trace_curve(lane.image, lane.seed, axis=0)  # no history
    path = tmp_path / "lane.rrd"
    with Recorder(path) as rec:
        rec.log_curve(lane.image, c)
        rec.log_curve(lane.image, c)  # a second one gets its own root
    ents = entities(path)
    assert "/curve_2/section_px/points" in ents
    assert "/curve/optim/loss" not in ents  # params.record=False: no optimisation
    assert "/curve/section_px/candidate" not in ents
    assert "row_index" in ents["/curve/profile/column"]
    pts = np.asarray(column(path, "/curve/section_px/points", "Points2D:positions")[0])
    # rows are the tracing axis: x = column = across, y = row = along
    np.testing.assert_allclose(pts[:, 0], c.across, atol=1e-4)
    np.testing.assert_allclose(pts[:, 1], c.along, atol=1e-5)
    fmt = column(path, "/curve/section_px/image", "Image:format")[0][0]
    assert (fmt["height"], fmt["width"]) == lane.image.shape


def test_recorder_argument_of_trace_curve(tmp_path):
    sec = synthetic.seismic_section(40, 120, n_reflectors=3, seed=0)
    path = tmp_path / "r.rrd"
    with Recorder(path) as rec:
        c = horizon.trace_curve(sec.data, (10, float(sec.horizons[1, 10])), axis=0,
                                recorder=rec)
    pts = np.asarray(column(path, "/curve/section_px/points", "Points2D:positions")[0])
    # plain (trace, sample) array, axis 0: x = column = sample (across), y = trace
    np.testing.assert_allclose(pts[:, 1], c.along, atol=1e-5)
    np.testing.assert_allclose(pts[:, 0], c.across, atol=1e-4)


def test_track_recording(tmp_path):
    ps = synthetic.particle_stack(20, 32, noise=0.05, rng=1)
    path = tmp_path / "t.rrd"
    with Recorder(path) as rec:
        tr = horizon.trace_track(ps.stack, ps.seed,
                                 params=horizon.TraceParams.for_tracks(record=True),
                                 recorder=rec)
    ents = entities(path)
    for e in ("/track/frames_px/image", "/track/frames_px/position",
              "/track/frames_px/trajectory", "/track/xyt/trajectory", "/track/optim/loss"):
        assert e in ents, e
    assert "rows=20" in ents["/track/frames_px/image"]
    assert "frame" in ents["/track/frames_px/position"]
    frames = column(path, "/track/frames_px/position", "frame")
    pos = column(path, "/track/frames_px/position", "Points2D:positions")
    got = {f: p[0] for f, p in zip(frames, pos)}
    for i, t in enumerate(tr.t):
        np.testing.assert_allclose(got[int(t)], [tr.x[i], tr.y[i]], atol=1e-4)
    # the trajectory so far grows frame by frame
    lens = [len(s[0]) for s in column(path, "/track/frames_px/trajectory",
                                      "LineStrips2D:strips")]
    assert lens == sorted(lens) and lens[-1] == len(tr)


class _FakeSurface:
    """Duck-typed surface: only ``to_dataset()`` (as horizon.surface.Surface)."""

    def __init__(self, vol, da):
        self.vol, self.da = vol, da

    def to_dataset(self):
        import xarray as xr

        z = self.vol.horizons[1] * self.vol.dt_ms
        z = z.copy()
        z[0, :3] = np.nan
        fl = np.zeros(z.shape, np.uint8)
        fl[5, 2] = 2
        fl[6, 2] = 8  # filled: not flagged
        ds = xr.Dataset(
            {"twt": (("iline", "xline"), z),
             "sample_index": (("iline", "xline"), self.vol.horizons[1].copy()),
             "confidence": (("iline", "xline"), np.full(z.shape, 0.8)),
             "flags": (("iline", "xline"), fl)},
            coords={"iline": self.da.iline.values, "xline": self.da.xline.values},
        )
        ds.attrs["seed_index"] = json.dumps([4, 6, float(self.vol.horizons[1, 4, 6])])
        return ds


def test_surface_recording(tmp_path):
    vol = synthetic.seismic_volume(12, 15, 120, n_reflectors=3, seed=2)
    da = vol.to_dataarray()
    path = tmp_path / "s.rrd"
    with Recorder(path) as rec:
        rec.log_surface(da, _FakeSurface(vol, da))
    ents = entities(path)
    for e in ("/surface/3d/horizon", "/surface/3d/flagged", "/surface/3d/backbone",
              "/surface/3d/seed", "/surface/3d/inline", "/surface/3d/xline",
              "/surface/inline_px/image", "/surface/xline_px/image", "/surface/log"):
        assert e in ents, e
    v = np.asarray(column(path, "/surface/3d/horizon", "Mesh3D:vertex_positions")[0])
    z = vol.horizons[1] * vol.dt_ms
    assert v.shape == (z.size - 3, 3)
    # vertices in the volume's coordinates (iline, xline, twt ms)
    row = v[0]
    i = int(row[0]) - 100
    j = int(row[1]) - 300
    assert row[2] == pytest.approx(z[i, j], rel=1e-6)
    assert v[:, 0].min() == 100 and v[:, 1].min() == 300
    tris = np.asarray(column(path, "/surface/3d/horizon", "Mesh3D:triangle_indices")[0])
    assert tris.max() < len(v)
    fl = np.asarray(column(path, "/surface/3d/flagged", "Points3D:positions")[0])
    np.testing.assert_allclose(fl, [[105, 302, z[5, 2]]], rtol=1e-6)
    seed = np.asarray(column(path, "/surface/3d/seed", "Points3D:positions")[0])
    np.testing.assert_allclose(seed, [[104, 306, z[4, 6]]], rtol=1e-6)
    fmt = column(path, "/surface/inline_px/image", "Image:format")[0][0]
    assert (fmt["width"], fmt["height"]) == (15, 120)


def test_surface_from_the_tracer(tmp_path):
    from horizon import surface

    vol = synthetic.seismic_volume(16, 16, 120, n_reflectors=3, noise=0.05, seed=2)
    da = vol.to_dataarray()
    seed = {"iline": 108.0, "xline": 308.0, "twt": float(vol.horizons[1, 8, 8] * vol.dt_ms)}
    ev = "peak" if vol.polarity[1] > 0 else "trough"
    path = tmp_path / "s.rrd"
    with Recorder(path) as rec:
        surf = surface.trace_surface(da, seed, event=ev, recorder=rec)
    ents = entities(path)
    assert "/surface/3d/horizon" in ents
    ds = surf.to_dataset()
    v = np.asarray(column(path, "/surface/3d/horizon", "Mesh3D:vertex_positions")[0])
    assert len(v) == int(np.isfinite(ds["twt"].values).sum())


def test_closed_recorder_refuses(tmp_path, section, curve):
    _sec, da = section
    rec = Recorder(tmp_path / "x.rrd")
    rec.close()
    rec.close()  # idempotent
    with pytest.raises(RuntimeError, match="closed"):
        rec.log_curve(da, curve)
