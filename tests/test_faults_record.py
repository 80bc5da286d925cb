"""The record hook of the fault consensus (horizon.faults.record): what it records on a
small faulted section, that nothing is recorded outside it, and that recording does not
change the traced curve."""

import numpy as np
import pytest
from test_faults import faulted

import horizon
from horizon import TraceParams, faults


def _trace(data, truth, r, t_seed):
    return horizon.trace_curve(data.T, (truth[r, t_seed], t_seed),
                               params=TraceParams.seismic())


@pytest.fixture(scope="module")
def section():
    # a fault at trace 45 throwing the traces past it by -30 samples; the seed (trace
    # 90) on the thrown block, so the backward run crosses the fault (+30 seen from it)
    data, truth, _pol = faulted(-30, 1)
    return data, truth, 2


def test_records_of_a_fault_crossing(section):
    data, truth, r = section
    with faults.record() as recs:
        c = _trace(data, truth, r, 90)
    kinds = [x["kind"] for x in recs]
    assert kinds[0] == "cross_faults" and kinds[-1] == "global_step"
    cf = recs[0]
    assert cf["t_seed"] == 90 and cf["start"] is None and cf["n_along"] == data.shape[0]
    # the march alone is wrong past the fault; the path after the consensus is right
    far = np.arange(5, 40)
    assert np.mean(np.abs(cf["before"][far] - truth[r, far]) <= 1) < 0.5
    assert np.all(np.abs(cf["after"][far] - truth[r, far]) <= 1)
    assert np.array_equal(recs[-1]["after"][c.along], c.across)
    # the candidates of each run are traces of that run
    for x in recs:
        if x["kind"] == "candidates":
            assert np.all((x["traces"] - 90) * x["direction"] >= 0)
            assert np.array_equal(x["traces"], 90 + x["direction"] * x["steps"])
    # the gate at the fault: a coherent near side and a credible throw of +30
    gates = [x for x in recs if x["kind"] == "gate" and x["credible"]]
    assert len(gates) == 1
    g = gates[0]
    assert g["direction"] == -1 and 44 <= g["trace"] <= 52 and g["throw"] == 30
    assert g["coherence"] >= faults.GATE_COHERENCE and g["views"] >= 2
    assert g["lags"].shape == g["far_steps"].shape == (g["views"],)
    assert np.argmax(g["score"]) - (g["score"].size - 1) // 2 == 30
    # the vote there: its best lag is the throw, and the crossing took it
    votes = [x for x in recs if x["kind"] == "vote" and x["step"] == g["step"]]
    assert len(votes) == 1 and votes[0]["vote"] is not None
    far_steps, _score, L1, L2, margin = votes[0]["vote"][:5]
    assert abs(L1 - 30) <= 1 and abs(L2 - L1) >= 2 and margin > 0
    assert votes[0]["per"].shape == (far_steps.size, 2 * votes[0]["max_lag"] + 1)
    verdict = [x for x in recs if x["kind"] == "verdict" and x["step"] == g["step"]]
    assert len(verdict) == 1 and not verdict[0]["march_ok"]
    cross = [x for x in recs if x["kind"] == "crossing" and x["jump"] is not None]
    assert len(cross) == 1
    x = cross[0]
    assert x["step"] == g["step"] and x["credible"] and x["retraced"] and not x["split"]
    assert abs(x["throw"] - 30) <= 1 and x["candidates"][0] == L1
    assert [j.position for j in c.fault_jumps] == [x["jump"].position]


def test_nothing_is_recorded_outside_and_outputs_are_the_same(section):
    data, truth, r = section
    assert faults._RECORDS is None
    c0 = _trace(data, truth, r, 90)
    with faults.record() as outer:
        with faults.record() as inner:
            c1 = _trace(data, truth, r, 90)
        assert faults._RECORDS is outer
        assert outer == []  # the innermost block gets the records
    n = len(inner)
    assert n > 0 and faults._RECORDS is None
    c2 = _trace(data, truth, r, 90)
    assert len(inner) == n and outer == []
    for c in (c1, c2):
        assert np.array_equal(c.along, c0.along)
        assert np.array_equal(c.across, c0.across)
        assert np.array_equal(c.flags, c0.flags)
        assert [(j.position, j.throw, j.split) for j in c.fault_jumps] == \
            [(j.position, j.throw, j.split) for j in c0.fault_jumps]
    # an error inside the block ends the recording too
    with pytest.raises(RuntimeError), faults.record():
        raise RuntimeError("inside")
    assert faults._RECORDS is None
