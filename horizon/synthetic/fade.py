"""Lateral fades of the layered generator: a facies change dims an interface.

On real data (and on the independent generator of ``benchmarks/datasets``) one reflector
can fade laterally -- its reflection strength drops to near zero over a stretch while
its neighbours stay strong -- and the horizon (the geological surface) stays defined
through the fade. The layered earth of :mod:`horizon.synthetic.layered` varies each
contrast only by ``exp(0.25 * field)``, so it never shows this. :func:`fade_field`
draws, per faded interface, a lateral stretch over which its coefficient is scaled down
to ``level`` (0.05 to 0.2) with smooth cosine tapers; the truth events are found before
the fade (:func:`horizon.synthetic.layered.layered`), so they stay where the interface's
event is without it.
"""

from __future__ import annotations

import numpy as np

from horizon.errors import ParameterError

#: the faded stretch: its length (share of the longest lateral extent) and the share of
#: it spent in each taper; the floor of the fade (share of the coefficient left)
FADE_LENGTH = (0.12, 0.3)
FADE_TAPER = 0.3
FADE_LEVEL = (0.05, 0.2)


def fade_field(lateral, rng, length=FADE_LENGTH, level=FADE_LEVEL, taper=FADE_TAPER):
    """One fade: a ``lateral``-shaped factor, 1 outside a stretch, ``level`` inside.

    Parameters
    ----------
    lateral : tuple of int
        ``(n_traces,)`` or ``(n_ilines, n_xlines)``.
    rng : numpy.random.Generator
    length : (float, float)
        The stretch's full length is drawn in this range, as a share of ``max(lateral)``
        (traces).
    level : (float, float)
        The factor at the heart of the stretch is drawn in this range.
    taper : float
        Share of the stretch's length in each cosine taper between 1 and ``level``.

    Returns
    -------
    numpy.ndarray
        ``lateral``-shaped float64 factor in ``[level, 1]``. Volumes fade over a disc
        (radius half the length) around a drawn centre.
    """
    ext = max(lateral)
    L = float(rng.uniform(*length)) * ext
    lev = float(rng.uniform(*level))
    centre = [float(rng.uniform(0.0, m - 1)) for m in lateral]
    grids = np.meshgrid(*[np.arange(m, dtype=np.float64) for m in lateral], indexing="ij")
    r = np.sqrt(sum((g - c) ** 2 for g, c in zip(grids, centre)))
    half = L / 2.0
    tw = max(taper * L, 1.0)
    # 0 in the heart (r <= half - tw), 1 outside (r >= half), a cosine ramp between
    u = np.clip((r - (half - tw)) / tw, 0.0, 1.0)
    ramp = 0.5 - 0.5 * np.cos(np.pi * u)
    return lev + (1.0 - lev) * ramp


def check_fade(fade) -> None:
    """``ParameterError`` unless ``fade`` is a probability."""
    if not (np.isfinite(fade) and 0 <= fade <= 1):
        raise ParameterError(f"fade must be a probability in [0, 1], got {fade}")
