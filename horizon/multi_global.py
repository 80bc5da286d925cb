"""The set checks each horizon's global surface step (:func:`horizon.trace_surfaces`,
:data:`GLOBAL_CHECK`, off by default).

Each horizon's :func:`horizon.globalsurf.global_step` moves whole patches of it by the
lag its own tall windows agree on across their borders. Past a fault that lag can be
the wrong one, and then the step moves a part of the horizon that its march had right
(``benchmarks/results/setfar.md``: on dev set gen2 6.0 a 3,165-point part of the
deepest horizon went from 0.51 right to 0.06). The other horizons of the set are
evidence the single horizon does not have: where a part was moved, its isochron to
each other horizon should continue across the part's border. A part whose move makes
that isochron step by more (by at least :data:`GLOBAL_CHECK_MARGIN` of the period)
than it stepped before is put back where the march had it (:func:`undo_global_moves`).

The surface before the global step is kept by :func:`horizon.trace_surface` in
``info["global_step"]["before"]`` when the caller asks
(``_shared["keep_global_before"]``, set by :func:`horizon.trace_surfaces` while this
check is on; :func:`pre_global`). No wrapper around the global step: the check is
safe with several sets traced in threads.

Two rules (:data:`GLOBAL_CHECK_RULE`): ``"weighted"`` (branch setfar: the ring-weighted
mean step over the other horizons grew by the margin) and ``"every"`` (the step grew
by the margin against *every* other horizon with evidence, and there are at least
:data:`GLOBAL_CHECK_MIN_OTHERS` of them: one wrong neighbour cannot make a right move
look wrong).
"""

from __future__ import annotations

import numpy as np

from ._names import FLAG_DTYPE, FLAG_NEIGHBOUR

__all__ = ["GLOBAL_CHECK", "pre_global", "undo_global_moves"]

#: Check every horizon's global-step moves against the set's other horizons
#: (:func:`undo_global_moves`) before the joint step. Off: the "weighted" rule won on
#: dev seeds 5-7 and lost held out (``benchmarks/results/setfar.md``) and on fresh dev
#: seeds 8-11 (net -440); the "every" rule is neutral on seeds 8-11 (+4) and loses held
#: out seed 0 (-79; ``benchmarks/results/setreseed.md``)
GLOBAL_CHECK = False
#: Flag the points put back :data:`horizon._names.FLAG_NEIGHBOUR` and halve their
#: confidence before the joint step (False: they keep the march's flags and
#: confidence, so the joint step trusts them as the march did)
GLOBAL_CHECK_MARK = True
#: Hold the points put back where they are after the joint step (:func:`hold_undone`;
#: the order is enforced again). Measured on dev (gen2 / realtexture seeds 5-7,
#: faulted, the joint step replayed, ``benchmarks/multi_global_dev.py``): without it
#: the joint step's vote and pair re-picks pull most of them back (the neighbours'
#: own wrong parts predict them wrong), net +260 points against the joint step alone;
#: held, +946
GLOBAL_CHECK_HOLD = True
#: The rings (traces) inside and outside a moved part over which the isochron is taken
GLOBAL_CHECK_RING = 3
#: Moved parts of fewer points are left as the global step made them
GLOBAL_CHECK_MIN_POINTS = 30
#: A part is put back when its move makes the isochron step across its border by at
#: least this fraction of the period more than it stepped before
GLOBAL_CHECK_MARGIN = 0.5
#: ``"every"``: the step must grow by the margin against every other horizon with
#: evidence on both rings, and at least :data:`GLOBAL_CHECK_MIN_OTHERS` have it;
#: ``"weighted"``: the ring-weighted mean over the others (branch setfar's rule)
GLOBAL_CHECK_RULE = "every"
GLOBAL_CHECK_MIN_OTHERS = 2


def pre_global(s) -> np.ndarray | None:
    """A traced surface as it was before its global step
    (``s.info["global_step"]["before"]``, kept when the trace was asked to:
    :func:`horizon.surface.trace_surface` ``_shared["keep_global_before"]``); None
    without it."""
    gs = (s.info or {}).get("global_step")
    if not gs or "before" not in gs:
        return None
    return np.asarray(gs["before"], np.float64)


def drop_before(s) -> None:
    """Remove the kept surface from ``s.info["global_step"]`` (in place: it would go
    into every stored info as a nested list)."""
    gs = (s.info or {}).get("global_step")
    if gs and "before" in gs:
        s.info["global_step"] = {k: v for k, v in gs.items() if k != "before"}


def _isochron_steps(z, others, inner, outer) -> list:
    """The isochron step across a part's border, per other horizon: ``(weight,
    |median(z - zq) inside - median(za - zq) outside|)`` with ``z`` on the inside ring
    and ``others[q] = (zq, outside values of the horizon)``; the weight is the smaller
    count of usable ring points. None where a ring has fewer than 5."""
    out = []
    for zq, out_vals in others:
        iv = (z - zq)[inner]
        ov = out_vals - zq[outer]
        ok_i, ok_o = np.isfinite(iv), np.isfinite(ov)
        if ok_i.sum() < 5 or ok_o.sum() < 5:
            out.append(None)
            continue
        out.append((float(min(ok_i.sum(), ok_o.sum())),
                    abs(float(np.median(iv[ok_i])) - float(np.median(ov[ok_o])))))
    return out


def _grew(before: list, after: list, margin: float) -> bool:
    """Whether the move broke the isochrons, by :data:`GLOBAL_CHECK_RULE`: per other
    horizon ``(weight, step)`` before and after (:func:`_isochron_steps`)."""
    pairs = [(b, a) for b, a in zip(before, after) if b is not None and a is not None]
    if GLOBAL_CHECK_RULE == "every":
        return (len(pairs) >= GLOBAL_CHECK_MIN_OTHERS
                and all(a[1] - b[1] >= margin for b, a in pairs))
    wb = sum(b[0] for b in before if b is not None)
    wa = sum(a[0] for a in after if a is not None)
    if wb <= 0 or wa <= 0:
        return False
    sb = sum(b[0] * b[1] for b in before if b is not None) / wb
    sa = sum(a[0] * a[1] for a in after if a is not None) / wa
    return sa - sb >= margin


def undo_global_moves(pre: np.ndarray, Z: np.ndarray, period: float, others, *,
                      ring: int | None = None, min_points: int | None = None,
                      margin: float | None = None) -> tuple[np.ndarray, int]:
    """Where one horizon's global step broke its isochrons to the set, put it back.

    Parameters
    ----------
    pre, Z : ndarray of float, shape (n_il, n_xl)
        The horizon before and after its global step (samples, NaN untraced).
    period : float
        Its period (samples).
    others : sequence of ndarray (n_il, n_xl)
        The set's other horizons (after their own global steps).
    ring, min_points, margin : optional
        Default :data:`GLOBAL_CHECK_RING`, :data:`GLOBAL_CHECK_MIN_POINTS`,
        :data:`GLOBAL_CHECK_MARGIN`.

    Returns
    -------
    undone : ndarray of bool (n_il, n_xl)
        The points put back (``Z`` there becomes ``pre``).
    parts : int
        Number of parts put back.

    Notes
    -----
    The moved points (by more than one sample) are cut into 4-connected parts. Per part
    with at least ``min_points`` points, the isochron step across its border (median
    over a ``ring``-trace ring inside against one outside, :func:`_isochron_steps`) is
    measured with the part before and after the move; a part whose step grew by at
    least ``margin * period`` (by :data:`GLOBAL_CHECK_RULE`, :func:`_grew`) is undone.
    """
    from scipy.ndimage import binary_dilation, binary_erosion, label

    ring = GLOBAL_CHECK_RING if ring is None else int(ring)
    min_points = GLOBAL_CHECK_MIN_POINTS if min_points is None else int(min_points)
    margin = GLOBAL_CHECK_MARGIN if margin is None else float(margin)
    pre = np.asarray(pre, float)
    Z = np.asarray(Z, float)
    undone = np.zeros(Z.shape, bool)
    with np.errstate(invalid="ignore"):
        moved = np.isfinite(pre) & np.isfinite(Z) & (np.abs(Z - pre) > 1)
    lab, n = label(moved)
    parts = 0
    if not others:
        return undone, 0
    for c in range(1, n + 1):
        m = lab == c
        if m.sum() < min_points:
            continue
        inner = m & ~binary_erosion(m, iterations=ring)
        outer = binary_dilation(m, iterations=ring) & ~m
        ev = [(zq, Z[outer]) for zq in others]
        before = _isochron_steps(pre, ev, inner, outer)
        after = _isochron_steps(Z, ev, inner, outer)
        if _grew(before, after, margin * period):
            undone |= m
            parts += 1
    return undone, parts


def check_set(single, pre_list) -> tuple[list, dict]:
    """:func:`undo_global_moves` for every horizon of a set traced alone.

    Parameters
    ----------
    single : list of Surface
        The horizons traced alone, top first.
    pre_list : list of ndarray
        Each one's surface before its global step (:func:`pre_global`), or None.

    Returns
    -------
    surfaces : list of Surface
        With the undone parts put back (flagged :data:`FLAG_NEIGHBOUR`, confidence
        halved); the others unchanged.
    info : dict
        ``global_undone`` (points per horizon) and ``global_undone_parts``.
    """
    from dataclasses import replace

    H = len(single)
    info = {"global_undone": [0] * H, "global_undone_parts": [0] * H}
    if H < 2 or pre_list is None or len(pre_list) != H:
        return list(single), info
    Zs = [s.sample_index for s in single]
    out = []
    for k, s in enumerate(single):
        if pre_list[k] is None:  # no global step kept for this one
            out.append(s)
            continue
        others = [Zs[q] for q in range(H) if q != k]
        m, parts = undo_global_moves(pre_list[k], Zs[k], s.period, others)
        if not m.any():
            out.append(s)
            continue
        z = np.array(s.sample_index, float, copy=True)
        z[m] = pre_list[k][m]
        # the joint step's flags are FLAG_DTYPE wide (FLAG_NEIGHBOUR is past 8 bits)
        f = np.asarray(s.flags).astype(FLAG_DTYPE)
        c = np.array(s.confidence, float, copy=True)
        if GLOBAL_CHECK_MARK:
            f[m] |= FLAG_NEIGHBOUR
            c[m] *= 0.5
        out.append(replace(s, sample_index=z, flags=f, confidence=c))
        info["global_undone"][k] = int(m.sum())
        info["global_undone_parts"][k] = parts
    return out, info


def hold_undone(Z, C, F, single, start, min_separation: float, info: dict) -> None:
    """After the joint step: the points :func:`check_set` put back (where ``start``
    differs from ``single``) take those positions again (with
    :data:`GLOBAL_CHECK_HOLD`), flagged :data:`FLAG_NEIGHBOUR`, and the order is
    enforced again (``info["removed_for_order"]`` grows). ``Z``, ``C``, ``F``
    (n_h, n_il, n_xl) are edited in place."""
    from .multi_joint import _enforce_order

    if not GLOBAL_CHECK_HOLD:
        return
    held = 0
    for k, (s, t) in enumerate(zip(single, start)):
        a, b = np.asarray(s.sample_index, float), np.asarray(t.sample_index, float)
        m = np.isfinite(b) & ~(a == b)
        if not m.any():
            continue
        Z[k][m] = b[m]
        C[k][m] = np.asarray(t.confidence, float)[m]
        F[k][m] |= FLAG_NEIGHBOUR
        held += int(m.sum())
    if held:
        extra = _enforce_order(Z, C, F, min_separation)
        info["removed_for_order"] = [a + b for a, b in
                                     zip(info.get("removed_for_order", [0] * len(extra)),
                                         extra)]
