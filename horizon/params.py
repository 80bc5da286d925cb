"""Tracing parameters: every knob of the tracer, validated, with units and defaults.

All lengths are in *index units* of the array being traced (samples, pixels, traces,
frames); the public tracing functions convert from physical units at the edge.
"""

from __future__ import annotations

import dataclasses
import json
import math
from dataclasses import dataclass
from typing import Any, Literal

from .errors import ParameterError

__all__ = ["TraceParams"]

Optimizer = Literal["rmsprop", "adam", "newton"]
Schedule = Literal["constant", "exponential", "cosine"]
Similarity = Literal["cosine", "pearson", "auto"]
Event = Literal["none", "auto", "peak", "trough", "zc+", "zc-"]
Continuity = Literal["squared", "abs"]

_OPTIMIZERS = ("rmsprop", "adam", "newton")
_SCHEDULES = ("constant", "exponential", "cosine")
_SIMILARITIES = ("cosine", "pearson", "auto")
_EVENTS = ("none", "auto", "peak", "trough", "zc+", "zc-")
_CONTINUITIES = ("squared", "abs")


@dataclass(frozen=True)
class TraceParams:
    """Every parameter of the soft-cosine tracer.

    The objective of one segment is (the paper's Eq. 9-15 plus this project's anchor and event terms)::

        L = L_corr + anchor_weight * L_anchor + event_weight * L_event
            + lambda_reg * L_reg + lambda_cont * L_cont

    where ``L_corr`` is the mean ``1 - cos`` between neighbouring windows (Eq. 10 of the
    paper), ``L_reg = sum_{n>=2} beta_n**2`` (Eq. 14), ``L_cont`` the jump of slope and
    curvature at the knot (Eq. 15), ``L_anchor`` the mean ``1 - cos`` between each window
    and a slowly updated reference window taken at the seed, and ``L_event`` an attraction
    to the amplitude extremum (or zero crossing) of the chosen polarity.

    Parameters
    ----------
    half_window : int
        W, the window half-width across the curve, in samples/pixels. The window has
        ``2W + 1`` samples (2-D curves) or ``(2W + 1)**2`` pixels (tracks). 1..64.
    segment_length : int
        Δt, the length of one polynomial segment along the tracing axis, in samples
        (traces, columns, frames). 1..256.
    degree : int
        N, the polynomial degree of each segment. 1..5.
    spline_degree : int
        Ω, the B-spline degree used to interpolate the samples (0 nearest, 1 linear,
        2 quadratic, 3 cubic). Ω = 0 has no gradient: only the coarse scan moves the
        curve, and a :class:`~horizon.errors.HorizonWarning` is issued.
    prefilter : bool
        If True, prefilter the samples so the B-spline *interpolates* them (as
        ``scipy.ndimage.spline_filter1d``); if False (the paper), the samples are used
        directly as spline coefficients, which smooths slightly.
    smoothing : float or "auto"
        Standard deviation, in samples, of a Gaussian smoothing applied to the data
        before tracing (NaN-aware); 0 for none. ``"auto"`` smooths by 1 sample where
        the contrast around the seed is below 4 times the estimated noise (measured on
        dim lane images: D from ~7 to ~2 px; it hurts on clean images). 0..10.
    smoothing_along : float, "auto" or None
        2-D curves only: standard deviation, in samples, of the smoothing along the
        tracing axis, when it should differ from ``smoothing`` (which then applies across
        only). A line that runs roughly along the tracing axis keeps its across profile
        sharp while the noise along it averages out. ``"auto"``: 3 samples where the
        contrast around the seed is below 4 times the estimated noise (the test of
        ``smoothing="auto"``), else as ``smoothing``. None (default): as ``smoothing``.
        0..10.
    dip_smoothing : int or "auto"
        2-D curves: half-length, in traces, of a structure-oriented smoothing before
        tracing (each sample averaged with its neighbours along the local dip from the
        structure tensor, triangular weights; :mod:`horizon.structure`); 0 for none.
        ``"auto"``: 6 traces where the noise is heavy (see
        :func:`horizon.structure.noise_ratio`), else none. 0..50.
    lambda_reg : float
        λ1, weight of the regularisation of the coefficients of degree ≥ 2 (Eq. 14).
        0..1.
    lambda_cont : float
        λ2, weight of the continuity penalty of slope and curvature at knots (Eq. 15).
        0..1. Used by 2-D curves; tracks (X-Y-T) do not implement it yet.
    continuity : {"squared", "abs"}
        Form of the continuity penalty: squared differences (smooth), or the paper's
        absolute values (smoothed by 1e-3 to keep the gradient defined).
    similarity : {"cosine", "pearson", "auto"}
        Plain cosine similarity (the paper), demeaned windows (Pearson correlation), or
        chosen from the data around the seed: Pearson when the local mean is large
        against the local spread (a bright background makes the plain cosine ~1
        everywhere).
    anchor_weight : float
        Weight of the anchoring term (similarity of every window to the reference
        window taken at the seed). 0 disables it (the paper). 0..10.
    anchor_rate : float
        Rate at which the reference window follows the traced windows, per point
        (exponential moving average). 0 keeps the seed window. 0..1.
    event : {"none", "auto", "peak", "trough", "zc+", "zc-"}
        Amplitude event the curve is attracted to with sub-sample precision: a positive
        peak, a trough, the one the seed sits on (``"auto"``: peak where the
        amplitude at the seed is positive, else trough; where that sign differs from
        the one of the average of the traces ``seed ± 3`` read along the local dip (on
        surfaces: on the inline and the crossline through the seed, pooled), the average
        decides, and on curves every point is flagged doubtful), a zero
        crossing from + to −
        (``"zc+"``) or − to + (``"zc-"``)
        in the increasing across direction, or none (follow the waveform only).
    event_weight : float
        Weight of the event attraction. 0 disables it. 0..10.
    optimizer : {"rmsprop", "adam", "newton"}
        Update rule: RMSprop (the paper's), Adam, or damped Newton (Hessian from
        differences of the analytic gradient, trust radius 2 samples, backtracking;
        ``iterations`` then counts Newton steps). X-Y-T tracks
        (:func:`horizon.trace_track`) have no Newton optimiser: there ``"newton"``
        runs RMSprop (what :meth:`for_tracks` was measured with).
    learning_rate : float
        Initial step size, in samples (the coefficients are scaled so that each one is
        the displacement it causes at the end of a segment). (0, 10].
    schedule : {"constant", "exponential", "cosine"}
        Learning-rate schedule over the iterations of a segment.
    decay : float
        For ``schedule="exponential"``: factor applied to the rate per iteration.
        (0, 1].
    iterations : int
        E, the maximum number of gradient iterations per segment. 1..10000.
    tolerance : float
        Convergence tolerance: iterations stop when no coefficient moves the curve by
        more than this many samples. ≥ 0.
    keep_best : bool
        Return the iterate with the lowest objective rather than the last one.
    warm_start : bool
        Start each segment from the previous segment's end slope (velocity) rather
        than from zero (Alg. 1 of the paper starts from zero).
    scan : {"auto", "always", "never", "by_noise"} or bool
        Coarse scan of the slope before the descent (a guard against the non-convex
        objective): on every segment (``"always"``, ``True``), never (``False``), or on
        the first segment and wherever the descent from the warm start leaves a segment
        much less similar than the running level (``"auto"``: about as accurate as
        ``"always"``, and cheaper). ``"by_noise"``: a surface, which marches thousands
        of sections from one seed, takes ``"auto"`` where the noise around the seed is
        low and ``"always"`` where it is heavy (:func:`horizon.surface.scan_by_noise`;
        the surface's ``params`` then say which); a curve or a track scans
        ``"always"``. Not the default: on a clean faulted volume ``"auto"`` can lose a
        fault block (``benchmarks/results/surfauto.md``).
    scan_range : float
        Largest slope change per segment explored by the scan, in samples per sample.
        > 0.
    scan_step : float
        Slope step of the scan, in samples per sample. > 0.
    max_jump : int
        Largest discontinuity (fault throw) the tracer may insert when the similarity
        drops suddenly, in samples. 0 disables jumps. 0..200.
    jump_drop : float
        Drop of similarity below its running level that makes a point suspect (flagged)
        and triggers the jump search. (0, 2].
    bridge_gaps : bool
        Where a segment stays much less similar than the running level (by more than
        ``jump_drop``) and no jump explains it, carry the curve on by extrapolating the
        previous segment instead of following the noise (dash gaps, shadows); such points
        are flagged suspect and bridged, and ``patience`` bridged segments in a row
        stop the trace (the bridged part is then dropped).
    motion_gate : float
        Tracks only: a step whose displacement from the predicted position exceeds
        this many times the running RMS of the previous steps is implausible (for a 2-D
        Gaussian random walk a step beyond 2 RMS has probability exp(-4) ~ 2 %); if a
        local optimum within one RMS of the prediction is about as similar as usual
        (not suspect by ``jump_drop``), the tracker takes it instead of jumping to a
        distant look-alike (noise blob, neighbour); otherwise the step is kept and
        counts as suspect for ``reacquire``. 0 disables the gate. 0..10.
    fade_ratio : float
        With a ``peak`` or ``trough`` event: where the event's prominence (centre value
        above the window mean, averaged over 3 points) falls below ``fade_ratio`` times
        its running level along the trace, the line has faded (dash gap, shadow band) and
        the data no longer say where it goes: the curve is carried on straight at the
        slope of the last well-matched stretch until the prominence is back. Coasted
        points are flagged suspect and bridged, and ``patience`` coasted segments in a
        row stop the trace (the coasted part is then dropped). 0 disables it. 0..1.
    reacquire : float
        Radius, in samples (pixels), of the re-acquisition searches; 0 disables them.
        0..1000.

        - Curves (with ``fade_ratio`` > 0; the search radius is rounded to whole
          samples): on every segment, search constant lateral offsets of up to this
          many samples of the optimised path for one whose mean event prominence is like
          the line's (≥ 0.5 times the running level) and well above the path's own (by
          0.4 times the level); the curve then jumps there (flagged as a jump). It
          brings back a curve that drifted off a faint line and runs beside it.
        - Tracks: where ``patience`` segments in a row are suspect (similarity below the
          running level by more than ``jump_drop``, or a step the motion gate found
          implausible), or a segment would leave the image or the valid data, the end
          frame of the segment is searched within this radius of the last point for the
          window best matching the reference window (anchor similarity plus the event
          attraction; windows wholly inside the image); if that match is better than the
          traced one and about as similar as the track usually is (within two deviations
          of the running level), the track jumps there and continues (the segment's
          points are flagged as a jump).
    fault_consensus : bool
        2-D curves: after the march, check the path with tall windows on trace pairs
        and re-decide every fault crossing by consensus (several trace pairs across the
        zone, several window heights, the seed trace; see :mod:`horizon.faults`),
        tracing the far side again where the march's crossing disagrees. Jumps are
        reported with their throw and margin (``Curve.fault_jumps``). False: the march
        alone (the behaviour before it).
    fault_max_throw : int
        Largest throw (samples) the consensus considers, either sign. 1..200.
    fault_span : int
        Traces past the last trusted trace that the consensus compares (the widest
        fault zone it can cross, and more traces to vote). 2..100. Default 40: a
        plane dipping 0.8 traces per sample with a throw of 40 samples cuts a horizon
        over 32 traces.
    fault_split_margin : float
        A consensus whose best score leads the best lag more than 2 samples away by
        less than this (mean correlation) is split: flagged, candidates kept. 0..2.
    fault_zone_match : float
        The zone ends at the first far trace whose correlation at the consensus throw
        reaches this fraction of the best far trace's. (0, 1].
    fault_check_gain : float
        The path check finds a break where a lag other than 0 beats lag 0 by more than
        this (mean correlation). 0..2.
    fault_max_jumps : int
        Largest number of consensus decisions per direction. 0..1000.
    surface_global : bool
        Surfaces, with ``fault_consensus``: after the march, make the surface
        consistent as a whole (:func:`horizon.globalsurf.global_step`): patches that
        one wrong crossing put on the wrong reflector are moved by the consensus of
        many trace pairs across their boundaries, solved by least squares with the
        seed fixed. False: the march alone (the behaviour before it).
    stop_threshold : float
        Tracing stops when a segment's mean dissimilarity ``1 − similarity`` exceeds
        this for ``patience`` consecutive segments. (0, 2].
    patience : int
        Number of consecutive segments above ``stop_threshold`` before stopping; the
        failing segments are not kept. 1..100.
    max_length : int or None
        Largest number of samples traced in each direction from the seed; None for no
        limit.
    direction : {"both", "forward", "backward"}
        Trace in both directions from the seed, or only towards increasing / decreasing
        index along the tracing axis.
    record : bool
        Keep the per-iteration objective and candidate curves (for rerun recordings).
    record_every : int
        Keep one candidate curve every this many iterations when ``record`` is True.
    """

    half_window: int = 8
    segment_length: int = 4
    degree: int = 2
    spline_degree: int = 3
    prefilter: bool = False
    smoothing: float | Literal["auto"] = 0.0
    smoothing_along: float | Literal["auto"] | None = None
    dip_smoothing: int | Literal["auto"] = 0
    lambda_reg: float = 0.1
    lambda_cont: float = 0.1
    continuity: Continuity = "squared"
    similarity: Similarity = "auto"
    anchor_weight: float = 1.0
    anchor_rate: float = 0.05
    event: Event = "none"
    event_weight: float = 0.0
    optimizer: Optimizer = "newton"
    learning_rate: float = 0.2
    schedule: Schedule = "cosine"
    decay: float = 0.95
    iterations: int = 6
    tolerance: float = 1e-2
    keep_best: bool = True
    warm_start: bool = True
    scan: Literal["auto", "always", "never", "by_noise"] | bool = "always"
    scan_range: float = 1.0
    scan_step: float = 0.25
    max_jump: int = 0
    jump_drop: float = 0.25
    bridge_gaps: bool = False
    motion_gate: float = 0.0
    fade_ratio: float = 0.0
    reacquire: float = 0.0
    fault_consensus: bool = False
    fault_max_throw: int = 45
    fault_span: int = 40
    fault_split_margin: float = 0.03
    fault_zone_match: float = 0.8
    fault_check_gain: float = 0.25
    fault_max_jumps: int = 12
    surface_global: bool = True
    stop_threshold: float = 0.8
    patience: int = 2
    max_length: int | None = None
    direction: Literal["both", "forward", "backward"] = "both"
    record: bool = False
    record_every: int = 5

    # -- construction -------------------------------------------------------------
    def __post_init__(self) -> None:
        _check_int(self, "half_window", 1, 64)
        _check_int(self, "segment_length", 1, 256)
        _check_int(self, "degree", 1, 5)
        _check_int(self, "spline_degree", 0, 3)
        _check_bool(self, "prefilter")
        if self.smoothing != "auto":
            _check_float(self, "smoothing", 0.0, 10.0)
        if self.smoothing_along not in (None, "auto"):
            _check_float(self, "smoothing_along", 0.0, 10.0)
        if self.dip_smoothing != "auto":
            _check_int(self, "dip_smoothing", 0, 50)
        _check_float(self, "lambda_reg", 0.0, 1.0)
        _check_float(self, "lambda_cont", 0.0, 1.0)
        _check_choice(self, "continuity", _CONTINUITIES)
        _check_choice(self, "similarity", _SIMILARITIES)
        _check_float(self, "anchor_weight", 0.0, 10.0)
        _check_float(self, "anchor_rate", 0.0, 1.0)
        _check_choice(self, "event", _EVENTS)
        _check_float(self, "event_weight", 0.0, 10.0)
        _check_choice(self, "optimizer", _OPTIMIZERS)
        _check_float(self, "learning_rate", 0.0, 10.0, low_open=True)
        _check_choice(self, "schedule", _SCHEDULES)
        _check_float(self, "decay", 0.0, 1.0, low_open=True)
        _check_int(self, "iterations", 1, 10000)
        _check_float(self, "tolerance", 0.0, math.inf)
        _check_bool(self, "keep_best")
        _check_bool(self, "warm_start")
        if self.scan is True or self.scan is False:
            object.__setattr__(self, "scan", "always" if self.scan else "never")
        _check_choice(self, "scan", ("auto", "always", "never", "by_noise"))
        _check_float(self, "scan_range", 0.0, 100.0, low_open=True)
        _check_float(self, "scan_step", 0.0, 100.0, low_open=True)
        _check_int(self, "max_jump", 0, 200)
        _check_float(self, "jump_drop", 0.0, 2.0, low_open=True)
        _check_bool(self, "bridge_gaps")
        _check_float(self, "motion_gate", 0.0, 10.0)
        _check_float(self, "fade_ratio", 0.0, 1.0)
        _check_float(self, "reacquire", 0.0, 1000.0)
        _check_bool(self, "fault_consensus")
        _check_int(self, "fault_max_throw", 1, 200)
        _check_int(self, "fault_span", 2, 100)
        _check_float(self, "fault_split_margin", 0.0, 2.0)
        _check_float(self, "fault_zone_match", 0.0, 1.0, low_open=True)
        _check_float(self, "fault_check_gain", 0.0, 2.0)
        _check_int(self, "fault_max_jumps", 0, 1000)
        _check_bool(self, "surface_global")
        _check_float(self, "stop_threshold", 0.0, 2.0, low_open=True)
        _check_int(self, "patience", 1, 100)
        if self.max_length is not None:
            _check_int(self, "max_length", 1, 10**9)
        _check_choice(self, "direction", ("both", "forward", "backward"))
        _check_bool(self, "record")
        _check_int(self, "record_every", 1, 10000)

    @classmethod
    def paper(cls, **overrides: Any) -> TraceParams:
        """The paper's exact method: plain cosine between neighbouring windows only.

        RMSprop at a constant rate from zero coefficients (Alg. 1), quadratic
        B-spline, no anchoring, no event attraction, no scan, no jumps, the last
        iterate kept. Use it to compare against the defaults.

        Parameters
        ----------
        **overrides
            Any :class:`TraceParams` field, replacing the preset's value (validated).

        Returns
        -------
        TraceParams
            The preset, with ``overrides`` applied.

        Examples
        --------
        >>> from horizon import TraceParams
        >>> TraceParams.paper(iterations=20).optimizer
        'rmsprop'
        """
        base = {
            "half_window": 5,
            "segment_length": 4,
            "degree": 2,
            "spline_degree": 2,
            "prefilter": False,
            "lambda_reg": 0.1,
            "lambda_cont": 0.1,
            "continuity": "abs",
            "similarity": "cosine",
            "anchor_weight": 0.0,
            "anchor_rate": 0.0,
            "event": "none",
            "event_weight": 0.0,
            "optimizer": "rmsprop",
            "learning_rate": 0.05,
            "schedule": "constant",
            "iterations": 50,
            "tolerance": 0.0,
            "keep_best": False,
            "warm_start": False,
            "scan": False,
            "max_jump": 0,
            "fault_consensus": False,
            "stop_threshold": 0.8,
            "patience": 1,
        }
        base.update(overrides)
        return cls(**base)

    @classmethod
    def seismic(cls, event: Event = "auto", **overrides: Any) -> TraceParams:
        """Defaults for seismic sections: attraction to the event and fault jumps.

        Jumps of up to 16 samples across faults, fault consensus, dip smoothing and a
        patient stop (threshold 0.9, patience 3). ``scan="by_noise"`` makes a surface's
        slope scan cheaper on quiet data (off by default: see ``scan``).

        Parameters
        ----------
        event : {"auto", "peak", "trough", "zero", "none"}, default ``"auto"``
            The event the curve is attracted to (``"none"``: no attraction).
        **overrides
            Any :class:`TraceParams` field, replacing the preset's value (validated).

        Returns
        -------
        TraceParams
            The preset, with ``overrides`` applied.
        """
        base: dict[str, Any] = {"event": event, "event_weight": 0.5 if event != "none" else 0.0,
                                    "max_jump": 16, "similarity": "cosine", "stop_threshold": 0.9,
                                    "patience": 3, "fault_consensus": True,
                                    "dip_smoothing": "auto"}
        # measured on benchmarks/accuracy_sections.py: attraction to the seed's event
        # plus fault jumps take P1 across a 10-sample fault from ~0.70 to ~0.95; the more
        # patient stop keeps coverage >= 0.95 at noise 0.5 of peak amplitude. The slope
        # scan stays "always": scan="by_noise" (a surface scans only where needed on
        # quiet data, about a third less CPU) held dev but lost P1 on a held-out clean
        # faulted volume (0.974 -> 0.597; benchmarks/results/surfauto.md)
        base.update(overrides)
        return cls(**base)

    @classmethod
    def lines(cls, event: Event = "peak", **overrides: Any) -> TraceParams:
        """Thin bright (``event="peak"``) or dark (``"trough"``) lines in rasters: lane
        markings, roads, rivers.

        Long segments and attraction to the line's peak; plain cosine (measured better
        than Pearson on textured backgrounds). Smoothing by 1 px across the line centres
        the peak of a flat-topped (wide) line, and by 3 px along it where the contrast
        is low. Where the line fades (dash gaps, shadow bands; ``fade_ratio``) the curve
        coasts on the extrapolation of its recent points, and a curve that drifted beside
        the line jumps back to it (``reacquire``, up to 12 px).

        Measured on ``benchmarks/paper_table2.py`` (synthetic dashed lanes, 240 x 320,
        50 images per lighting, seeds 0-49), against the previous preset (segments,
        peak attraction and ``smoothing="auto"`` only): bright D 0.765 -> 0.125 px,
        P1 0.931 -> 0.988, L 1.000 -> 0.990; dim (tunnel) D 5.404 -> 2.250 px,
        P1 0.669 -> 0.774, L 1.000 -> 1.000 (FMM given both true end points: bright
        D 0.357, dim D 2.880). On 40 other images (seeds 1000-1039): bright D 2.14 ->
        0.14 px, dim D 7.99 -> 1.95 px. The remaining dim error comes from a few images
        (~5 in 50) where the line bends inside a dark shadow band and the curve leaves
        it by more than ``reacquire``; the median image D is ~0.6 px. L < 1 in bright
        light: the rows between the last dash and the horizon are not kept (the line
        never comes back there).

        Parameters
        ----------
        event : {"auto", "peak", "trough", "zero", "none"}, default ``"peak"``
            The event the curve is attracted to (``"none"``: no attraction).
        **overrides
            Any :class:`TraceParams` field, replacing the preset's value (validated).

        Returns
        -------
        TraceParams
            The preset, with ``overrides`` applied.
        """
        base: dict[str, Any] = {
            "segment_length": 24, "half_window": 9, "similarity": "cosine", "event": event,
            "smoothing": 1.0, "smoothing_along": "auto", "event_weight": 1.0,
            "fade_ratio": 0.3, "reacquire": 12,
            "stop_threshold": 1.2, "patience": 3, "scan_range": 0.5,
        }
        base.update(overrides)
        return cls(**base)

    @classmethod
    def for_tracks(cls, **overrides: Any) -> TraceParams:
        """Defaults for X-Y-T particle tracks (one frame per segment, linear steps,
        Gaussian pre-smoothing of 1 px, attraction to the peak, motion gate and
        re-acquisition of a lost particle within 12 px).

        The CLI calls this preset ``tracks``.

        Parameters
        ----------
        **overrides
            Any :class:`TraceParams` field, replacing the preset's value (validated).

        Returns
        -------
        TraceParams
            The preset, with ``overrides`` applied.
        """
        base: dict[str, Any] = {
            "half_window": 4,
            "segment_length": 1,
            "degree": 1,
            "lambda_reg": 0.0,
            "lambda_cont": 0.0,
            "event": "peak",
            "event_weight": 0.5,
            "similarity": "cosine",
            "warm_start": False,
            "scan_range": 4.0,
            "scan_step": 1.0,
            # measured on benchmarks/paper_table1.py-like stacks: D 0.83 -> 0.62 px at
            # noise 0.55 and 0.13 -> 0.10 px at noise 0.1
            "smoothing": 1.0,
            "anchor_rate": 0.1,
            # measured on benchmarks/paper_table1.py stacks (noise 0.55, 200 tracks for
            # each of the base seeds 0, 1000, 2000, 3000): the gate keeps a dim particle
            # against a noise blob ~6 px away, re-acquisition recovers the rest; L 0.9975,
            # 0.9965, 0.9905, 0.9955 -> 1.0 each, D 0.642 -> 0.632 px (seed 0), 0.657 ->
            # 0.637 px (seed 3000, not used for tuning); no change at noise <= 0.3
            "motion_gate": 2.0,
            "reacquire": 12.0,
        }
        base.update(overrides)
        return cls(**base)

    def replace(self, **changes: Any) -> TraceParams:
        """Return a copy with some parameters changed (validated again).

        Parameters
        ----------
        **changes
            :class:`TraceParams` fields and their new values.

        Returns
        -------
        TraceParams
            A new, validated instance; ``self`` is unchanged.

        Raises
        ------
        ParameterError
            On an unknown field name or an invalid value.

        Examples
        --------
        >>> from horizon import TraceParams
        >>> TraceParams().replace(half_window=7).half_window
        7
        """
        unknown = set(changes) - {f.name for f in dataclasses.fields(self)}
        if unknown:
            raise ParameterError(
                f"unknown tracing parameter(s) {sorted(unknown)}; "
                f"known: {', '.join(f.name for f in dataclasses.fields(self))}"
            )
        return dataclasses.replace(self, **changes)

    def to_dict(self) -> dict[str, Any]:
        """All parameters as a plain dict (JSON-safe).

        Returns
        -------
        dict of str to scalar
            Field name to value (numbers in the units of each field, see the class).
        """
        return dataclasses.asdict(self)

    def to_json(self) -> str:
        """All parameters as a JSON string (stored in result attrs as provenance).

        Returns
        -------
        str
            ``json.dumps`` of :meth:`to_dict`, keys sorted.
        """
        return json.dumps(self.to_dict(), sort_keys=True)

    @classmethod
    def from_dict(cls, values: dict[str, Any]) -> TraceParams:
        """Build from a dict (e.g. a TOML table); unknown keys are an error.

        Parameters
        ----------
        values : mapping of str to scalar
            Field names and values; missing fields keep their defaults.

        Returns
        -------
        TraceParams
            A validated instance.

        Raises
        ------
        ParameterError
            On an unknown key or an invalid value.
        """
        return cls().replace(**dict(values))




def _fail(name: str, value: Any, allowed: str) -> None:
    raise ParameterError(f"TraceParams.{name}={value!r} is invalid: expected {allowed}")


def _check_int(p: TraceParams, name: str, lo: int, hi: int) -> None:
    v = getattr(p, name)
    if isinstance(v, bool) or not isinstance(v, int):
        try:
            import numpy as np

            if isinstance(v, np.integer):
                object.__setattr__(p, name, int(v))
                v = int(v)
            else:
                _fail(name, v, f"an integer in [{lo}, {hi}]")
        except ImportError:  # pragma: no cover
            _fail(name, v, f"an integer in [{lo}, {hi}]")
    if not lo <= v <= hi:
        _fail(name, v, f"an integer in [{lo}, {hi}]")


def _check_float(p: TraceParams, name: str, lo: float, hi: float, low_open: bool = False) -> None:
    v = getattr(p, name)
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        try:
            v = float(v)
        except (TypeError, ValueError):
            _fail(name, v, f"a number in {'(' if low_open else '['}{lo}, {hi}]")
    v = float(v)
    ok = math.isfinite(v) or (v == math.inf and hi == math.inf)
    ok = ok and (v > lo if low_open else v >= lo) and v <= hi
    if not ok:
        _fail(name, getattr(p, name), f"a number in {'(' if low_open else '['}{lo}, {hi}]")
    object.__setattr__(p, name, v)


def _check_bool(p: TraceParams, name: str) -> None:
    v = getattr(p, name)
    if not isinstance(v, bool):
        _fail(name, v, "True or False")


def _check_choice(p: TraceParams, name: str, choices: tuple[str, ...]) -> None:
    v = getattr(p, name)
    if v not in choices:
        _fail(name, v, "one of " + ", ".join(repr(c) for c in choices))
