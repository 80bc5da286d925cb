"""One names module: one meaning per flag bit, CF attributes and one provenance on every
result dataset."""

import numpy as np

import horizon
from horizon import _names
from horizon.synthetic import particle_stack, seismic_section, seismic_volume


def test_flags_have_one_bit_each_and_are_exported():
    masks = _names.FLAG_MASKS
    assert all(m > 0 and m & (m - 1) == 0 for m in masks)  # powers of two
    assert len(set(masks)) == len(masks) and sum(masks) < 2 ** 16  # distinct, fit the uint16 flags
    assert len(_names.FLAG_MEANINGS.split()) == len(masks)
    for name, bit in zip(_names.FLAG_MEANINGS.split(), masks, strict=True):
        assert getattr(horizon, f"FLAG_{name.upper()}") == bit
    # the surface's disagreement bit is not the curves' bridged bit any more
    assert horizon.FLAG_DISAGREE != horizon.FLAG_BRIDGED


def _check_cf(ds, function):
    assert ds.attrs["Conventions"] == "CF-1.10"
    assert ds.attrs["software"] == "horizon" and ds.attrs["horizon_version"]
    assert ds.attrs["function"] == function and "created" in ds.attrs
    fl = ds["flags"].attrs
    np.testing.assert_array_equal(fl["flag_masks"], np.array(_names.FLAG_MASKS))
    assert fl["flag_meanings"] == _names.FLAG_MEANINGS
    assert fl["flag_meanings"].split()[:5] == ["jump", "suspect", "bridged", "filled", "disagree"]
    for name in list(ds.data_vars) + list(ds.coords):
        if name != "spatial_ref":
            assert ds[name].attrs.get("units"), name


def test_curve_track_surface_datasets_carry_cf_attributes():
    import xarray as xr

    sec = seismic_section(80, 160, n_reflectors=3, seed=2)
    da = xr.DataArray(sec.data, dims=("xline", "twt"),
                      coords={"xline": np.arange(80) + 100, "twt": np.arange(160) * 4.0})
    c = horizon.trace_curve(da, {"xline": 140, "twt": 4.0 * sec.horizons[1, 40]},
                            axis="xline", params=horizon.TraceParams.seismic())
    ds = c.to_dataset()
    _check_cf(ds, "horizon.trace_curve")
    assert ds["twt"].attrs["units"] == "ms"  # the curve's twt in ms
    st = particle_stack(10, 32, rng=1)
    _check_cf(horizon.trace_track(st.stack, st.seed).to_dataset(), "horizon.trace_track")
    v = seismic_volume(10, 12, 120, n_reflectors=3, seed=3)
    s = horizon.trace_surface(v.data, (5, 6, float(v.horizons[1, 5, 6])), workers=1)
    _check_cf(s.to_dataset(), "horizon.trace_surface")


def test_provenance_is_built_once():
    from horizon._provenance import provenance
    from horizon.io import provenance as io_provenance

    assert io_provenance is provenance


def test_readme_and_trace_help_name_every_stop_reason_flag_and_untraced_code(capsys):
    """The README's "What the numbers mean" and `horizon trace --help` list every stop
    reason the tracers can give (sections and free raster curves), every flag bit and
    every untraced_reason code: a new one in _names must be documented."""
    import re
    from pathlib import Path

    from horizon import cli
    from horizon.kernels.codes import STOP_NAMES

    readme = (Path(__file__).resolve().parents[1] / "README.md").read_text()
    text = readme[readme.index("### What the numbers mean"):]
    # the section tracer's codes all have a meaning
    assert set(STOP_NAMES) - {"running"} <= set(_names.STOP_MEANINGS)
    for reason in [*_names.STOP_MEANINGS, *_names.FREE_STOP_MEANINGS]:
        assert f"`{reason}`" in text, reason
    assert cli.main(["trace", "--help"]) == 0
    # argparse wraps the help at the terminal's width, hyphens too: compare without spaces
    helptext = "".join(capsys.readouterr().out.split())
    for meaning in [*_names.STOP_MEANINGS.values(), *_names.FREE_STOP_MEANINGS.values()]:
        assert "".join(meaning.split()) in helptext, meaning
    flags = text[text.index("**flags**"):text.index("`horizon calibration`")]
    for bit in _names.FLAG_MASKS:
        assert re.search(rf"\b{bit}\s+[a-z]", flags), bit
    reasons = text[text.index("**untraced_reason**"):]
    for code, word in zip(_names.REASON_VALUES, _names.REASON_MEANINGS.split(), strict=True):
        assert re.search(rf"\b{code}\s+{word.split('_')[0]}", reasons), code
