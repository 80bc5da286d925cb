import json

import pytest

from horizon import TraceParams
from horizon.errors import ParameterError


def test_defaults_valid_and_json_roundtrip():
    p = TraceParams()
    q = TraceParams.from_dict(json.loads(p.to_json()))
    assert p == q


@pytest.mark.parametrize(
    "name,value",
    [("half_window", 0), ("half_window", 2.5), ("segment_length", 0), ("degree", 9),
     ("spline_degree", 4), ("lambda_reg", 1.5), ("lambda_cont", -0.1), ("optimizer", "sgd"),
     ("learning_rate", 0.0), ("iterations", 0), ("stop_threshold", 3.0), ("event", "max"),
     ("similarity", "dot"), ("max_length", 0), ("prefilter", "yes"), ("tolerance", float("nan"))],
)
def test_bad_values_name_parameter_value_and_range(name, value):
    with pytest.raises(ParameterError) as e:
        TraceParams(**{name: value})
    msg = str(e.value)
    assert name in msg and repr(value) in msg and "expected" in msg
    assert isinstance(e.value, ValueError)


def test_replace_and_unknown_keys():
    p = TraceParams().replace(half_window=5)
    assert p.half_window == 5
    with pytest.raises(ParameterError, match="unknown"):
        TraceParams().replace(window=5)


def test_presets():
    paper = TraceParams.paper()
    assert paper.anchor_weight == 0 and paper.optimizer == "rmsprop" and paper.scan == "never"
    assert paper.schedule == "constant" and paper.similarity == "cosine"
    assert TraceParams.seismic().max_jump > 0
    assert TraceParams.for_tracks().segment_length == 1


def test_fade_reacquire_and_smoothing_along_are_validated():
    from horizon.errors import ParameterError

    assert TraceParams().fade_ratio == 0.0 and TraceParams().reacquire == 0
    assert TraceParams().smoothing_along is None
    assert TraceParams(smoothing_along="auto").smoothing_along == "auto"
    assert TraceParams(smoothing_along=2.5).smoothing_along == 2.5
    for bad in ({"fade_ratio": -0.1}, {"fade_ratio": 1.5}, {"reacquire": -1},
                {"reacquire": 1001}, {"smoothing_along": -1.0}, {"smoothing_along": "x"}):
        with pytest.raises(ParameterError):
            TraceParams(**bad)
    p = TraceParams.lines()
    assert p.fade_ratio > 0 and p.reacquire > 0 and p.smoothing_along == "auto"
