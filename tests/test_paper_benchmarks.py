"""Fast checks of the paper-reproduction benchmarks (benchmarks/paper_table{1,2}.py)."""

from __future__ import annotations

import os
import sys

import numpy as np
import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
if ROOT not in sys.path:
    sys.path.insert(0, ROOT)

from benchmarks import paper_common as pc
from benchmarks import paper_table1, paper_table2


def _rows(text):
    return [ln for ln in text.splitlines() if ln.startswith("| ") and "---" not in ln]


# --------------------------------------------------------------------------- end to end


def test_table1_small_run_has_all_rows(tmp_path):
    text = paper_table1.main(["--n", "1", "--processes", "1", "--no-figure",
                              "--out", str(tmp_path)])
    saved = (tmp_path / "paper_table1.md").read_text()
    assert saved == text
    measured = saved.split("## Measured")[1].split("## Targets")[0]
    labels = [r.split("|")[1].strip() for r in _rows(measured)]
    for m in pc.TRACK_METHODS:
        assert m.label in labels, m.label
    if not pc.bm3d_available():
        bm3d_row = next(r for r in _rows(measured) if r.startswith("| BM3D"))
        assert "n/a" in bm3d_row and "not installed" in measured
    # horizon's rows carry numbers at every noise level
    hrow = next(r for r in _rows(measured) if r.startswith("| horizon (defaults)"))
    cells = [c.strip().strip("*") for c in hrow.split("|")[2:-1]]
    assert len(cells) == 4 * len(pc.NOISE_LEVELS) + 1
    assert all(c not in ("n/a", "–") for c in cells)
    assert "The paper's Table 1" in saved and "0.719" in saved  # the paper's own numbers
    assert "not reproduced" in saved.lower()


def test_table2_small_run_has_all_rows(tmp_path):
    text = paper_table2.main(["--n", "1", "--processes", "1", "--no-figure",
                              "--out", str(tmp_path)])
    measured = text.split("## Measured")[1].split("## Targets")[0]
    labels = [r.split("|")[1].strip() for r in _rows(measured)]
    for m in pc.CURVE_METHODS:
        assert m.label in labels, m.label
    assert "FCED" in labels
    assert "The paper's Table 2" in text and "1.635" in text
    assert (tmp_path / "paper_table2.md").exists()


# --------------------------------------------------------------------------- metrics


def test_known_offset_gives_known_track_metrics():
    s = pc.make_particle(0.1, 0)
    est = s.truth + np.array([0.3, 0.4])  # 0.5 px away everywhere, same velocity
    m = pc.score("track", s, est)
    assert m.L == 1.0
    assert m.D == pytest.approx(0.5, abs=1e-12)
    assert m.V == pytest.approx(0.0, abs=1e-12)
    assert m.P1 == 1.0
    half = est.copy()
    half[25:] = np.nan  # only the first half traced
    m2 = pc.score("track", s, half)
    assert m2.L == pytest.approx(0.5)
    assert m2.D == pytest.approx(0.5, abs=1e-12)
    assert m2.P1 == pytest.approx(0.5)


def test_known_offset_gives_known_curve_metrics():
    s = pc.make_lane("bright", 0)
    est = np.full(s.image.shape[0], np.nan)
    est[s.along] = s.across + 2.0
    m = pc.score("curve", s, est)
    assert m.L == 1.0
    assert m.D == pytest.approx(2.0, abs=1e-12)
    assert m.V == pytest.approx(0.0, abs=1e-12)
    assert m.P1 == 0.0
    # a linear drift 0.01 px/row: V = 0.01 exactly
    est2 = np.full(s.image.shape[0], np.nan)
    est2[s.along] = s.across + 0.01 * np.arange(s.along.size)
    assert pc.score("curve", s, est2).V == pytest.approx(0.01, abs=1e-12)


def test_aggregate_is_mean_of_per_sample_metrics():
    s = pc.make_particle(0.0, 0)
    r = []
    for i, off in enumerate((0.5, 1.5)):
        m = pc.score("track", s, s.truth + np.array([off, 0.0]))
        r.append(pc.SampleResult(0.3, i, {"horizon": m}, {"horizon": 0.1}))
    row = pc.aggregate(r)[0.3]["horizon"]
    assert row.n == 2 and row.n_errors == 0
    assert row.metrics.D == pytest.approx(1.0)
    assert row.metrics.P1 == pytest.approx(0.5)


def test_markdown_table_bold_and_given_ends():
    s = pc.make_particle(0.0, 0)
    good = pc.score("track", s, s.truth + 0.1)
    bad = pc.score("track", s, s.truth + 1.0)
    agg = {0.0: {"a": pc.Row(good, 0.1, 1, 0), "b": pc.Row(bad, 0.1, 1, 0)}}
    t = pc.markdown_table(agg, [0.0], lambda c: f"σ={c:g}", [("a", "A", False), ("b", "B", True)],
                          skipped={"C": "absent"})
    rows = {r.split("|")[1].strip(): r for r in _rows(t)}
    assert "**0.141**" in rows["A"]  # D = 0.1 * sqrt(2), the best
    assert rows["B"].split("|")[2].strip() == "–"  # L of a method given both end points
    assert "n/a" in rows["C"]


def test_failing_method_is_scored_as_not_traced(monkeypatch):
    def boom(s):
        raise RuntimeError("nope")

    methods = tuple(pc.Method(m.key, m.label, boom if m.key == "fmm_1" else m.func, m.given_ends)
                    for m in pc.TRACK_METHODS)
    monkeypatch.setattr(pc, "TRACK_METHODS", methods)
    r = pc.run_sample("track", 0.0, 0, ["fmm_1"])
    assert r.metrics["fmm_1"].L == 0.0
    assert "nope" in r.errors["fmm_1"]


# --------------------------------------------------------------------------- accuracy


def test_horizon_tracks_a_clean_particle_within_0p3_px():
    res = [pc.run_sample("track", 0.0, i, ["horizon"]) for i in range(4)]
    D = [r.metrics["horizon"].D for r in res]
    L = [r.metrics["horizon"].L for r in res]
    assert np.mean(D) < 0.3, D
    assert min(L) == 1.0


def test_paper_track_params_are_documented_choice():
    p = pc.paper_track_params()
    assert (p.segment_length, p.degree) == (1, 1)
    assert p.similarity == "cosine" and p.optimizer == "rmsprop" and p.anchor_weight == 0.0


def test_small_png(tmp_path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(8, 6))
    ax.imshow(np.random.default_rng(0).random((200, 300)), cmap="gray")
    size = pc.save_figure_small(fig, str(tmp_path / "f.png"), dpi=150, max_bytes=200_000)
    plt.close(fig)
    assert size <= 200_000 and (tmp_path / "f.png").stat().st_size == size


def test_presmoothed_variant_runs_and_keeps_truth():
    s = pc.make_particle(0.3, 0)
    sm = pc.presmoothed(s, 1.0)
    assert sm.stack.shape == s.stack.shape and np.array_equal(sm.truth, s.truth)
    assert sm.stack.std() < s.stack.std()
    r = pc.run_sample("track", 0.0, 0, [], variants={"sm": {"_presmooth": 1.0}})
    assert r.metrics["sm"].L == 1.0 and r.metrics["sm"].D < 0.3
