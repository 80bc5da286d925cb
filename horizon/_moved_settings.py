"""Module settings that moved with their code, still read and set through the old module.

A module split into rooms keeps each tuned setting (a module constant such as
``horizon.multi_joint.CHECK_MOVES``) in the room whose code reads it. Benchmarks'
variants (``module.NAME=value``), tests' monkeypatches and notes written before the
split set it on the old module: a plain re-export would take that assignment and keep
it, and the code would never see it. :func:`forward` makes the old module hand such a
read or a write to the setting's home, so an old recipe keeps its effect.

Apart: the one place of this trick, used by the modules that were split
(:mod:`horizon.multi_joint`, :mod:`horizon.tiles`).
"""

from __future__ import annotations

import sys
import types


class _Forwarding(types.ModuleType):
    """A module whose moved settings (``_SETTING_HOMES``: name -> home module) are read
    and set in their home."""

    def __setattr__(self, name: str, value) -> None:
        home = self.__dict__.get("_SETTING_HOMES", {}).get(name)
        if home is not None:
            setattr(home, name, value)
        else:
            super().__setattr__(name, value)

    def __delattr__(self, name: str) -> None:
        home = self.__dict__.get("_SETTING_HOMES", {}).get(name)
        if home is not None:
            delattr(home, name)
        else:
            super().__delattr__(name)


def forward(module_name: str, homes: dict) -> None:
    """Make module ``module_name`` read and set its moved settings in their homes.

    Parameters
    ----------
    module_name : str
        The old module (its ``__name__``); it must not bind the moved names itself.
    homes : dict of module to tuple of str
        Each home module and the names of the settings that now live there.
    """
    mod = sys.modules[module_name]
    table = {name: home for home, names in homes.items() for name in names}
    for name in table:
        if name in mod.__dict__:
            raise RuntimeError(f"{module_name}.{name} is bound there: a forwarded setting "
                               "must live in its home only")
    mod._SETTING_HOMES = table

    def __getattr__(name: str):
        home = table.get(name)
        if home is None:
            raise AttributeError(f"module {module_name!r} has no attribute {name!r}")
        return getattr(home, name)

    mod.__getattr__ = __getattr__
    mod.__class__ = _Forwarding
