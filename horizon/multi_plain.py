"""Plain (unfaulted) sets: how far the joint step's stack vote carries an isochron.

The stack vote (:func:`horizon.multi_vote.stack_vote`) predicts horizon ``m`` from
horizon ``k`` as ``Z[k] + I_km``, ``I_km`` the local median isochron of their trusted
pairs; where a box has no trusted pair it takes the *nearest* trusted pair's isochron,
however far away. A horizon that is trusted almost nowhere (confidence < 0.4: a weak
event) then gets its isochron from a few traces by its seed, carried 30-45 traces to
where the layers have thickened by about a period, and the confident neighbour's
prediction out-votes its own (right) pick there: the vote moves it a cycle. (Dev, gen2
plain seed 12 set 1, bottom horizon 84 samples below its neighbour, thickness +-11
samples: 0.4 % trusted, P1 alone 0.893, joint 0.768, joint without the vote 0.865.)

:data:`VOTE_FILL_REACH` bounds that carry: beyond it the pair predicts nothing.
"""

from __future__ import annotations

import numpy as np

#: The stack vote's isochron of a pair of horizons is carried from the nearest trusted
#: pair at most this many traces (Euclidean, in traces); farther the pair predicts
#: nothing there. None: no bound (the behaviour before; the default).
VOTE_FILL_REACH: float | None = None


def fill_within(a: np.ndarray, reach: float | None = None) -> np.ndarray:
    """NaNs of ``a`` replaced by the value of the nearest finite point, if that point
    is at most ``reach`` traces away (default :data:`VOTE_FILL_REACH`; None: any
    distance, as :func:`horizon.multi_vote._fill_nearest`).

    Parameters
    ----------
    a : ndarray of float, shape (n_il, n_xl)
        An isochron (samples), NaN where no trusted pair is.
    reach : float, optional
        Largest distance (traces) a value is carried.

    Returns
    -------
    ndarray of float, shape (n_il, n_xl)
        A new array (``a`` itself when nothing is to fill).
    """
    reach = VOTE_FILL_REACH if reach is None else reach
    miss = np.isnan(a)
    if not miss.any() or miss.all():
        return a
    from scipy.ndimage import distance_transform_edt

    dist, (ni_, nj_) = distance_transform_edt(miss, return_indices=True)
    out = a[ni_, nj_]
    if reach is not None:
        out = np.where(dist <= float(reach), out, np.nan)
    return out
