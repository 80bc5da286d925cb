"""Map and section pictures: what is marked is what the flags say (horizon._names)."""

import numpy as np
import pytest
import xarray as xr

from horizon import _names as N

pytest.importorskip("matplotlib")


def _result(flags):
    ni, nx = flags.shape
    z = 100.0 + np.arange(ni)[:, None] + 0.5 * np.arange(nx)[None, :]
    return xr.Dataset({"twt": (("iline", "xline"), z), "flags": (("iline", "xline"), flags)},
                      coords={"iline": 10 + np.arange(ni), "xline": 50 + 2 * np.arange(nx)})


def _marked(fig, label):
    for ax in fig.axes:
        for c in ax.collections:
            if c.get_label() == label:
                return {(float(x), float(y)) for x, y in c.get_offsets()}
    return set()


def test_map_marks_follow_the_flag_bits():
    from horizon.plot import plot_map

    f = np.zeros((6, 5), np.uint16)
    f[1, 1] = N.FLAG_NEIGHBOUR
    f[2, 3] = N.FLAG_FROM_GUIDE
    f[3, 0] = N.FLAG_GUIDE_DISAGREE
    f[4, 4] = N.FLAG_JUMP
    f[5, 2] = N.FLAG_SUSPECT
    f[0, 4] = N.FLAG_DISAGREE
    f[0, 0] = N.FLAG_FAULT_ZONE | N.FLAG_SPLIT | N.FLAG_FILLED | N.FLAG_BRIDGED  # unmarked
    fig = plot_map(_result(f))

    def at(i, j):
        return (50.0 + 2 * j, 10.0 + i)  # (xline, iline)

    assert _marked(fig, "re-picked (neighbour / guide)") == {at(1, 1), at(2, 3)}
    assert _marked(fig, "disagrees with the guide") == {at(3, 0)}
    assert _marked(fig, "fault jump") == {at(4, 4)}
    assert _marked(fig, "suspect / orders disagree") == {at(5, 2), at(0, 4)}
    every = set().union(*(_marked(fig, lab) for lab in (
        "re-picked (neighbour / guide)", "disagrees with the guide", "fault jump",
        "suspect / orders disagree")))
    assert at(0, 0) not in every
