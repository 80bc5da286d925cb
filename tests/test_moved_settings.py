"""Settings that moved with their code when a module was split (horizon._moved_settings):
read and set through the old module, they are read and set in their home."""

import sys
import types

import pytest

import horizon.multi_joint as MJ
import horizon.multi_offsets as MO
import horizon.multi_protect as MP
import horizon.multi_vote as MV
import horizon.tiles as T
import horizon.tiles_cluster as TC
import horizon.tiles_tasks as TT
from horizon._moved_settings import forward


@pytest.mark.parametrize("old, home, name", [
    (MJ, MP, "CHECK_MOVES"), (MJ, MP, "CHECK_UNMOVED"), (MJ, MV, "VOTE_MIN_SUPPORT"),
    (MJ, MO, "OFFSET_BORDER_WEIGHT"), (T, TC, "TILES_PER_WORKER"), (T, TT, "KEEP_KIND")])
def test_a_moved_setting_set_on_the_old_module_reaches_its_home(monkeypatch, old, home,
                                                                  name):
    before = getattr(home, name)
    assert getattr(old, name) == before
    monkeypatch.setattr(old, name, "changed")
    assert getattr(home, name) == "changed"  # the code reading it sees the change
    assert getattr(old, name) == "changed"
    assert name not in vars(old)  # one value, in its home
    setattr(home, name, "set at home")
    assert getattr(old, name) == "set at home"  # never a stale copy
    monkeypatch.undo()
    assert getattr(home, name) == before and getattr(old, name) == before


def test_other_names_are_the_old_modules_own():
    with pytest.raises(AttributeError, match="no attribute 'NOT_A_SETTING'"):
        MJ.NOT_A_SETTING  # noqa: B018
    assert MJ.SET_THROWS is vars(MJ)["SET_THROWS"]  # the driver's own settings stay


def test_a_setting_bound_in_the_old_module_is_refused(monkeypatch):
    home = types.ModuleType("home_of_x")
    home.X = 1
    old = types.ModuleType("old_with_x")
    old.X = 2
    monkeypatch.setitem(sys.modules, "old_with_x", old)
    with pytest.raises(RuntimeError, match="old_with_x.X is bound there"):
        forward("old_with_x", {home: ("X",)})
