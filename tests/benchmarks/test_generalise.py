"""The issue-11 harness scores what it should (no real data needed)."""

from __future__ import annotations

import json

import numpy as np
import xarray as xr

from benchmarks import generalise as G
from benchmarks.datasets.common import Case, FaultJump


def _case(truth, jumps=()):
    n = truth.shape[-1]
    return Case(data=np.zeros((n, 10), np.float32), clean=np.zeros((n, 10), np.float32),
                horizons=truth[None], polarity=np.array([1]), faults=[], jumps=list(jumps),
                fault_zone=np.zeros((1, n), bool))


def test_score_counts_untraced_as_wrong():
    truth = np.array([10.0, 10.5, 11.0, np.nan, 12.0])
    pick = np.array([10.2, 12.0, np.nan, 5.0, 12.9])
    s = G._score(truth, pick)
    assert (s["n"], s["right"], s["traced"]) == (4, 2, 3)
    assert abs(s["abs_err_sum"] - 2.6) < 1e-9


def test_score_jumps_flag_throw_and_reported():
    truth = np.r_[np.full(10, 20.0), np.full(10, 32.0)]
    jp = FaultJump(0, 0, 0, np.array([[9]]), np.array([[10]]), np.array([12.0]))
    case = _case(truth, [jp])
    good = truth.copy()
    flags = np.zeros(20, np.uint8)
    flags[10] = 1
    ds = xr.Dataset({"along_index": ("point", np.arange(20)),
                     "jump_throw": ("point", np.where(np.arange(20) == 10, 11.6, np.nan))})
    r = G._score_jumps(case, 0, good, flags, ds)
    assert {k: r[k] for k in ("n", "flagged", "throw_ok", "reported")} == {
        "n": 1, "flagged": 1, "throw_ok": 1, "reported": [1, 1]}
    assert r["detail"] == [{"throw": 12.0, "kind": "?", "vertical": True, "width": 1.0,
                            "flagged": True, "ok": True}]
    # one cycle off on the far side, unflagged, no throw exposed
    bad = good + np.r_[np.zeros(10), np.full(10, 8.0)]
    r = G._score_jumps(case, 0, bad, np.zeros(20, np.uint8), xr.Dataset())
    assert {k: r[k] for k in ("n", "flagged", "throw_ok", "reported")} == {
        "n": 1, "flagged": 0, "throw_ok": 0, "reported": None}
    # jumps reported as JSON records in the attrs
    ds = xr.Dataset(attrs={"jumps": json.dumps([{"along_index": 10, "throw": 12.4}])})
    assert G._score_jumps(case, 0, good, flags, ds)["reported"] == [1, 1]
    ds = xr.Dataset(attrs={"jumps": json.dumps([{"along_index": 3, "throw": 12.0}])})
    assert G._score_jumps(case, 0, good, flags, ds)["reported"] == [0, 1]


def test_calibration_buckets():
    conf = np.linspace(0, 1, 100)
    right = conf > 0.3
    flag = conf < 0.2
    cal = G._calibration({"s": [np.stack([conf, flag, right]).T]})["s"]
    assert len(cal["deciles"]) == 10
    assert cal["deciles"][0][3] == 0.0 and cal["deciles"][-1][3] == 1.0
    assert cal["flagged"][0] == 20 and cal["flagged"][1] == 0.0
    assert cal["unflagged"][0] == 80 and abs(cal["unflagged"][1] - 70 / 80) < 1e-12


def test_harness_end_to_end_on_gen2(tmp_path, capsys):
    out = tmp_path / "r.json"
    rc = G.main(["--quick", "--sources", "gen2", "--cases", "sec02", "--no-f3",
                 "--n-sections", "1", "--json", str(out)])
    assert rc == 0
    # a second run, from a data cache filled by a third, compared with the first: same
    # seed, same numbers
    cache = tmp_path / "cache"
    for _ in range(2):
        rc = G.main(["--quick", "--sources", "gen2", "--cases", "sec02", "--no-f3",
                     "--n-sections", "1", "--cache", str(cache), "--compare", str(out)])
    assert len(list(cache.glob("gen2-sec02-*.pkl"))) == 1
    assert rc == 0
    res = json.loads(out.read_text())
    a = res["cases"]["sec02"]["gen2"]
    assert a["runs"] == 1 and a["h"]["n"] > 100
    assert 0.0 <= a["h"]["right"] <= a["h"]["n"]
    text = capsys.readouterr().out
    assert "| sections, σ = 0.2 | ≥ 0.97 |" in text
    p1 = a["h"]["right"] / a["h"]["n"]
    assert f"| sections, σ = 0.2 | ≥ 0.97 | {p1:.3f} → {p1:.3f} |" in text
