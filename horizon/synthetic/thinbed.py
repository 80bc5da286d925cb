"""Thin-bed packages of the layered generator: a weak event between two strong ones that
splits or pinches out laterally (the truth of ``layered(..., thin_beds=True)``).

A package is four interfaces inserted into the earth model's column (the layers below it
are pushed down by its thickness, so the column stays in order):

* ``A`` and ``B`` -- strong contrasts of one sign, 0.75 to 1.1 periods above and below
  the weak one (their events are resolved from it where the package is simple);
* ``W`` -- the weak contrast (0.45 to 0.7 of the strong ones, same sign): its event is
  the truth horizon;
* one more interface that changes laterally, one of two modes drawn per package:

  - ``"split"`` -- the weak contrast splits in two along a drawn direction: a share
    (0.35 to 0.55) of it climbs from ``W`` to ``A`` over 15-40 % of the extent and merges
    into ``A``'s event, the rest stays at ``W`` (a thin bed that opens inside the weak
    layer). The continuous upper branch leads into the strong event above, one
    cycle off; the truth stays on the lower branch.
  - ``"pinch"`` -- the weak layer is a lens: the base of the weak bed (an opposite
    contrast, 0.5 to 0.8 of it) lies 0 to 0.5 periods below ``W``, 0 in a band across the volume where
    the two cancel (a pinch-out between two strong events) and the truth is NaN; the
    event comes back beyond the band.

The truth is the extremum nearest ``W`` (as for every truth event of the layered mode),
NaN where it jumps between neighbours (``layered._connected``) and where its clean
amplitude is below :data:`MIN_AMPLITUDE` of the strong event's above it.
"""
from __future__ import annotations

import numpy as np

from horizon.errors import ParameterError

#: gap between a strong interface and the weak one, periods
GAP = (0.9, 1.25)
#: weak contrast over the mean strong contrast
WEAK = (0.45, 0.7)
#: strong contrasts (reflection coefficients)
STRONG = (0.09, 0.16)
#: older interfaces this close (periods) to the package are damped to this share
DAMP_NEAR, DAMP = 1.0, 0.3
MODES = ("split", "pinch")
#: ``kind="cycle"``: the strong events' gaps (periods), the weak contrast (over the mean
#: strong one), the climbing share, and the ramp's length (shares of the extent)
CYCLE_GAP, CYCLE_WEAK, CYCLE_SHARE, CYCLE_LENGTH = (0.9, 1.1), (0.9, 1.1), (0.55, 0.65), \
    (0.5, 0.8)
#: ``kind="cycle"``: the truth's amplitude floor (a user who picked the weak event on the
#: seed's side follows it where the split leaves it dim, as an interpreter would)
CYCLE_MIN_AMPLITUDE = 0.08
#: The truth is kept only where the weak event's clean amplitude is at least this share
#: of the median amplitude of the strong event above it (a user picks what is visible)
MIN_AMPLITUDE = 0.3


def _ramp_field(lateral, rng, band=False, length=(0.15, 0.4)):
    """A smooth 0..1 ramp along a drawn direction over ``length`` (shares) of the extent;
    ``band``: 0 in a band (|u - u0| small) rising to 1 on both sides."""
    grids = np.meshgrid(*[np.arange(m, dtype=np.float64) for m in lateral], indexing="ij")
    az = rng.uniform(0, 2 * np.pi)
    direc = (np.cos(az), np.sin(az))[: len(lateral)]
    u = np.sum([g * c for g, c in zip(grids, direc)], axis=0)
    u0 = float(np.quantile(u, rng.uniform(0.35, 0.65)))
    L = max(lateral) * rng.uniform(*length)
    if band:
        w = max(lateral) * rng.uniform(0.04, 0.1)  # half-width of the pinched band
        r = np.clip((np.abs(u - u0) - w) / L, 0.0, 1.0)
    else:
        r = np.clip((u - u0) / L, 0.0, 1.0)
    return r * r * (3.0 - 2.0 * r)


def plant(depth, coef, period, n_packages, n_samples, margin, rng, smooth_field,
          kind=True):
    """Insert ``n_packages`` thin-bed packages into an earth model.

    Parameters
    ----------
    depth, coef : numpy.ndarray
        ``(n_interfaces, *lateral)`` the earth model (depths non-decreasing along axis 0,
        samples; reflection coefficients).
    period : float
        Dominant period of the wavelet, samples.
    n_packages : int
        Packages to plant (>= 1), spread evenly in depth inside the margins.
    n_samples, margin : int
        Output trace length and the truth's margin, samples (undeformed coordinates).
    rng : numpy.random.Generator
    smooth_field : callable
        ``smooth_field(lateral, rng, n_modes)`` -> a smooth field of std about 1
        (``layered._smooth_field``).
    kind : True, "slow" or "cycle"
        True: each package's mode drawn (:data:`MODES`); ``"slow"``: every package a
        slow split whose climbing branch carries the larger share (0.55-0.7 of the weak
        contrast) over 30-60 % of the extent -- the march can follow it into the strong
        event above by steps too small to cut; ``"cycle"`` (mode ``"cycle"``): every
        package a long split whose climbing branch (0.5-0.6 of a stronger weak contrast,
        :data:`CYCLE_WEAK`) rides into the strong event above over 50-80 % of the
        extent, the strong events 0.9-1.1 periods from the weak one
        (:data:`CYCLE_GAP`): a march that takes the climbing branch ends one full cycle
        off, by steps too small to cut, while the lower branch stays visible (the truth,
        down to :data:`CYCLE_MIN_AMPLITUDE`).

    Returns
    -------
    depth, coef : numpy.ndarray
        ``(n_interfaces + 4 n_packages, *lateral)``, still in order along axis 0.
    weak : numpy.ndarray
        ``(n_packages,)`` int, the row of each package's weak interface (its truth).
    modes : tuple of str
        Each package's mode (``"split"``, ``"pinch"`` or ``"cycle"``).
    """
    lateral = depth.shape[1:]
    P = float(period)
    thick = 2 * GAP[1] * P
    lo, hi = margin + 1.5 * P, n_samples - 1 - margin - 1.5 * P - thick
    need = n_packages * (thick + 2.5 * P)
    if n_packages < 1 or hi - lo < need - 2.5 * P:
        raise ParameterError(
            f"{n_packages} thin-bed package(s) of ~{thick:.0f} samples do not fit "
            f"{n_samples} samples with a {margin}-sample margin (period {P:.1f}); ask for "
            "fewer horizons or more samples")
    step = (hi - lo) / max(n_packages, 1)
    weak, modes = [], []
    for p in range(n_packages):
        # the package's top at a drawn depth in its own slot (shallow to deep)
        z_top = lo + step * p + rng.uniform(0.0, max(step - thick - 2.5 * P, 0.0))
        med = np.median(depth.reshape(depth.shape[0], -1), axis=1)
        m = int(np.searchsorted(med, z_top))
        m = min(max(m, 1), depth.shape[0] - 1)
        g0 = 0.6 * P
        gaps, wide = (CYCLE_GAP, 0.03) if kind == "cycle" else (GAP, 0.08)
        gA = rng.uniform(*gaps) * P * np.exp(wide * smooth_field(lateral, rng, 2))
        gB = rng.uniform(*gaps) * P * np.exp(wide * smooth_field(lateral, rng, 2))
        a = depth[m - 1] + g0
        w = a + gA
        b = w + gB
        sign = float(rng.choice([-1.0, 1.0]))
        ca, cb = rng.uniform(*STRONG), rng.uniform(*STRONG)
        cw = rng.uniform(*(CYCLE_WEAK if kind == "cycle" else WEAK)) * 0.5 * (ca + cb)

        mode, rows, cfs = _package_rows(kind, (a, w, b), gA, (ca, cw, cb), P, lateral, rng,
                                        smooth_field)
        wi = m + (1 if mode == "pinch" else 2)
        depth, coef = _insert(depth, coef, m, rows, sign * np.stack(cfs),
                              (b - depth[m - 1]) + g0, a - DAMP_NEAR * P, b + DAMP_NEAR * P)
        # earlier packages' rows are above row m: their indices stand
        weak.append(wi)
        modes.append(mode)
    return depth, coef, np.array(weak, dtype=np.int64), tuple(modes)


def _package_rows(kind, depths, gA, contrasts, P, lateral, rng, smooth_field):
    """One package's four interfaces: ``(mode, rows, coefficients)``, each a list of 4
    ``lateral``-shaped arrays (depths in samples, unsigned coefficients), strong A on top,
    the weak event's one or two rows, strong B below; ``depths`` = ``(a, w, b)`` the three
    events' depths, ``gA`` the A-to-weak gap, ``contrasts`` = ``(ca, cw, cb)``."""
    a, w, b = depths
    ca, cw, cb = contrasts

    def amp(rng=rng):
        return np.exp(0.2 * smooth_field(lateral, rng, 2))

    mode = ("split" if kind == "slow" else "cycle" if kind == "cycle" else
            MODES[int(rng.integers(0, 2))])
    if mode == "cycle":
        t = _ramp_field(lateral, rng, length=CYCLE_LENGTH)
        q = rng.uniform(*CYCLE_SHARE)  # the share that climbs
        x = w - t * gA  # all the way into A's interface: one full cycle
        rows = [a, x, w, b]
        cw_a = cw * amp()
        cfs = [ca * amp(), q * cw_a, (1 - q) * cw_a, cb * amp()]
    elif mode == "split":
        slow = kind == "slow"
        t = _ramp_field(lateral, rng, length=(0.3, 0.6) if slow else (0.15, 0.4))
        q = rng.uniform(*((0.55, 0.7) if slow else (0.35, 0.55)))  # the share that climbs
        x = w - t * gA * rng.uniform(0.9, 1.0)
        rows = [a, x, w, b]
        cw_a = cw * amp()
        cfs = [ca * amp(), q * cw_a, (1 - q) * cw_a, cb * amp()]
    else:
        t = _ramp_field(lateral, rng, band=True)
        x = w + t * 0.5 * P
        rows = [a, w, x, b]
        cw_a = cw * amp()
        cfs = [ca * amp(), cw_a, -cw_a * rng.uniform(0.5, 0.8), cb * amp()]
    return mode, rows, cfs


def _insert(depth, coef, m, rows, cfs, total, top, bottom):
    """The earth model with a package's ``rows`` / ``cfs`` (4 rows) inserted before row
    ``m``: the interfaces below pushed down by ``total`` (``lateral``-shaped, samples),
    and the older ones within ``top`` .. ``bottom`` of it damped by ``DAMP`` (the package
    dominates there)."""
    rest = depth[m:] + total[None]
    old_c = coef.copy()
    near = depth[:m] > top[None]
    old_c[:m][near] *= DAMP
    below = rest < bottom[None]
    tail = old_c[m:].copy()
    tail[below] *= DAMP
    return (np.concatenate([depth[:m], np.stack(rows), rest], axis=0),
            np.concatenate([old_c[:m], cfs, tail], axis=0))
