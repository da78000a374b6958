"""Summary metrics of a simulated run: regime, period, force and velocity ranges.

Transient detection
-------------------
Everything is measured on the window ``[t_tr, t_end]`` with
``t_tr = transient * t_end`` (default ``transient = 0.5``: the first half of
the run is discarded).  The same window rule is applied on the fly by the
batch kernel (:func:`granfric.simulate_batch`), so both classify alike.  The
window must contain at least two cycles for a period to be defined; as a check
on the transient, :func:`summarize` with ``details=True`` also returns the
relative spread of successive cycle periods in the window.

Regimes
-------
One rule, :func:`granfric.simulation.regime.decide` (its module docstring
states it): ``stick-slip`` when the slider is at rest in the late half of the
window; ``steady`` only when the fixed point is linearly stable and the run
approaches it; ``oscillating`` for a sustained oscillation (or one that
decays onto a cycle around an unstable fixed point); ``undecided``, with the
reason, when the window does not show the attractor (a growing amplitude, a
decay slower than the fixed point's linear rate).  The summary's ``reason``
says which clause applied.

Extreme values
--------------
``spring_force_min``/``max``, ``v_max``, ``z_min``/``max`` and the
amplitudes of the rule come from the samples, the run's located extrema
(:attr:`granfric.SimResult.extrema`: every smooth extremum of s, v and z on
the method's continuous solution and the state at every phase boundary) and
the state at the window's ends (:mod:`granfric.simulation.between`: closed
form at rest, cubic Hermite on the field while sliding), so they do not
depend on ``n_out`` or ``t_eval``.

Period: stick-slip, mean interval between successive slips in the window
(successive sticks if fewer than two slips); oscillating, mean interval between
successive upward crossings of v through the drive velocity V (over a closed
cycle the mean of v is exactly V, since s is periodic).  None when the window
holds fewer than two such events, and for the steady regime.

A run that stopped before its ``t_end`` (``SimResult.complete`` False) is
refused unless ``partial=True``.

Every model
-----------
:func:`summarize` decides the regime of a run of any model (the paper's too):
the fixed point's rate and round-off velocity from the model's Jacobian at
steady sliding, the values of its first state variable as ``z_min``/``z_max``.
:func:`run_summary` measures a run of any model after a transient time (s): the period is the mean interval between
successive slip (release) events when the run has at least two, otherwise the
mean interval between successive upward crossings of v through its mean over
the samples (linearly interpolated between samples: ask for a fine ``n_out``
when the period matters to many digits); None with fewer than two of either.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from granfric.model.errors import GranfricError
from granfric.simulation.between import state_at
from granfric.simulation.codes import REGIME_NAMES
from granfric.simulation.regime import (
    Window,
    decide,
    fixed_point_rate,
    noise_floor,
    velocity_noise,
)
from granfric.simulation.result import SimResult

__all__ = ["REGIME_NAMES", "SUMMARY_KEYS", "PartialRunError", "RunSummary", "run_summary", "stuck_time",
           "summarize", "window_of"]

#: the keys of a summary (and of the summary columns of :func:`granfric.simulate_batch`)
SUMMARY_KEYS = ("regime", "reason", "period", "spring_force_min", "spring_force_max", "v_max",
                "n_slips", "stick_fraction", "z_min", "z_max")


class PartialRunError(GranfricError, ValueError):
    """A summary was asked of a run that stopped before its ``t_end``."""


def _drive_V(result, t):
    """Drive velocity at the times ``t`` (m/s; 0 while held), from the run's recorded drive."""
    segs = result.stats.get("drive_segments")
    if not segs:
        return np.full_like(t, result.params["V"])
    ts = np.array([a for a, _ in segs])
    vs = np.array([b for _, b in segs])
    V = vs[np.clip(np.searchsorted(ts, t, side="right") - 1, 0, len(vs) - 1)]
    hold = result.stats.get("hold_from")
    if hold is not None:
        V = np.where(t >= hold, 0.0, V)
    return V


def _time_at_rest(result, t_tr: float, t_end: float, kinds=("stick", "hold")) -> float:
    """Exact time at rest in ``[t_tr, t_end]`` (s), from the transitions; ``kinds`` start a rest."""
    at_rest = bool(result.stuck[0])
    t_prev = 0.0
    t_rest = 0.0
    for tt, kk in list(result.transitions) + [(t_end, None)]:
        if at_rest:
            t_rest += max(0.0, min(tt, t_end) - max(t_prev, t_tr))
        if kk is not None:
            at_rest = kk in kinds
        t_prev = tt
    return t_rest


def _stick_slip_periods(slips: list, sticks: list):
    """Intervals between successive slips (successive sticks if fewer than two slips), or None."""
    ev = slips if len(slips) >= 2 else sticks
    return np.diff(ev) if len(ev) >= 2 else None


def _edge(result, te: float, edges: dict) -> np.ndarray | None:
    """The state at ``te`` when it is inside the run and not a sample (made once per ``edges`` dict), else None."""
    t = result.t
    if not (t[0] <= te <= t[-1]) or np.any(t == te):
        return None
    if te not in edges:
        edges[te] = state_at(result, te, float(_drive_V(result, np.array([te]))[0]))
    return edges[te]


def _values(result, col: str, t0: float, t1: float, edges: dict) -> np.ndarray:
    """Variable ``col`` (``"s"``, ``"v"``, or ``"q"``: the model's first state variable, the paper's z) on
    ``[t0, t1]``: the samples, the located extrema and the state at the two ends
    (:func:`~granfric.simulation.between.state_at` where they are not sampled; kept in ``edges`` for the next
    call)."""
    t = result.t
    i = ("s", "v", "q").index(col)
    vals = np.asarray(result.column(result.names[i]))[(t >= t0) & (t <= t1)]
    ext = getattr(result, "extrema", None)
    if ext is not None and len(ext):
        vals = np.concatenate([vals, ext.within(t0, t1)[:, i]])
    ends = [y[i] for y in (_edge(result, te, edges) for te in (t0, t1)) if y is not None]
    return np.concatenate([vals, ends]) if ends else vals


def _ptp(vals: np.ndarray) -> float:
    """``max - min`` (0 for no values)."""
    return float(np.ptp(vals)) if vals.size else 0.0


def _oscillation_periods(result, tw: np.ndarray, v: np.ndarray):
    """Intervals between upward crossings of v through the drive velocity (linear between samples), or None."""
    d = v - _drive_V(result, tw)
    up = np.nonzero((d[:-1] < 0) & (d[1:] >= 0))[0]
    tc = tw[up] - d[up] * (tw[up + 1] - tw[up]) / (d[up + 1] - d[up])
    return np.diff(tc) if tc.size >= 2 else None


def _rest_late(result, t_mid: float, t_end: float) -> bool:
    """At rest (stuck, not held) somewhere in ``[t_mid, t_end]``, or a stick or slip in it."""
    if any(tt >= t_mid and kk in ("stick", "slip") for tt, kk in result.transitions):
        return True
    return _time_at_rest(result, t_mid, t_end, kinds=("stick",)) > 0.0


def window_of(result, t_tr: float, edges: dict | None = None) -> Window:
    """The measurements of :func:`granfric.simulation.regime.decide` on the window ``[t_tr, t_end]``.

    Parameters
    ----------
    result : SimResult
    t_tr : float
        Start of the window (s).
    edges : dict, optional
        States at window edges already made (time -> state), filled here.
    """
    edges = {} if edges is None else edges
    t_end = float(result.t[-1])
    t_mid = 0.5 * (t_tr + t_end)
    st = result.stats or {}
    tw = result.t[result.t >= t_tr]
    V_scale = float(np.max(_drive_V(result, tw))) if tw.size else 0.0
    V_end = float(_drive_V(result, np.array([t_end]))[0])
    inertia = bool(st.get("inertia", result.params["m"] > 0))
    sigma = fixed_point_rate(result.params, V_end, inertia=inertia)
    moved = _time_at_rest(result, t_tr, t_end, kinds=("stick",)) < t_end - t_tr
    return Window(rest_late=_rest_late(result, t_mid, t_end), moved=moved,
                  amp_early=_ptp(_values(result, "v", t_tr, t_mid, edges)),
                  amp_late=_ptp(_values(result, "v", t_mid, t_end, edges)),
                  V=V_scale if V_scale > 0 else float(result.params["V"]),
                  floor=noise_floor(st.get("method"), st.get("rtol")), sigma=sigma, half=0.5 * (t_end - t_tr),
                  v_noise=velocity_noise(result.params, V_end))


def _check_summarizable(result, transient: float, partial: bool) -> None:
    """Refuse a transient outside [0, 1), fewer than two samples, or a partial run unless ``partial``."""
    if not (0.0 <= float(transient) < 1.0):
        raise ValueError(f"transient = {transient!r}: need 0 <= transient < 1 (fraction of the run)")
    if result.t.size < 2:
        raise ValueError("summarize needs a result with at least two samples")
    if not getattr(result, "complete", True) and not partial:
        raise PartialRunError(f"the run is partial ({result.status}): its window would end at "
                              f"t = {float(result.t[-1]):.6g} s; summarize(..., partial=True) summarises what was run")


def summarize(result, transient: float = 0.5, details: bool = False, partial: bool = False) -> dict:
    """Regime and cycle metrics of a :class:`granfric.SimResult`, after the transient.

    Parameters
    ----------
    result : SimResult
    transient : float in [0, 1)
        Fraction of the run discarded as transient (see the module docstring).
    details : bool
        Also return ``t_transient``, ``n_cycles``, ``period_spread`` (max -
        min of the successive periods over their mean; small when the transient
        is over) and the rule's measurements ``amp_early``, ``amp_late`` (m/s)
        and ``sigma`` (1/s).
    partial : bool
        Summarise a run that stopped before its ``t_end`` (window on what was run).

    Returns
    -------
    dict
        Keys :data:`SUMMARY_KEYS`: ``regime`` (str), ``reason`` (str),
        ``period`` (s), ``spring_force_min``/``max`` (N), ``v_max`` (m/s),
        ``n_slips`` (int), ``stick_fraction`` (time at rest / window length),
        ``z_min``/``z_max`` (m); None where undefined; plus ``warnings`` (the
        run's, e.g. a state outside the model's range) when there are any.

    Raises
    ------
    PartialRunError
        The run is partial and ``partial`` is False.
    ValueError
        ``transient`` outside [0, 1), or fewer than two samples.
    """
    _check_summarizable(result, transient, partial)
    t = result.t
    t_end = float(t[-1])
    t_tr = float(transient) * t_end
    tw, vw = t[t >= t_tr], result.v[t >= t_tr]
    trans = [(tt, kk) for tt, kk in result.transitions if tt >= t_tr]
    slips = [tt for tt, kk in trans if kk == "slip"]
    sticks = [tt for tt, kk in trans if kk == "stick"]
    edges: dict = {}
    win = window_of(result, t_tr, edges)
    verdict = decide(win)
    if verdict.regime == "stick-slip":
        periods = _stick_slip_periods(slips, sticks)
    elif verdict.regime == "oscillating":
        periods = _oscillation_periods(result, tw, vw)
    else:
        periods = None
    s, v, z = (_values(result, c, t_tr, t_end, edges) for c in ("s", "v", "q"))
    out: dict[str, Any] = {
        "regime": verdict.regime, "reason": verdict.reason,
        "period": None if periods is None else float(np.mean(periods)),
        "spring_force_min": float(result.params["k"] * s.min()),
        "spring_force_max": float(result.params["k"] * s.max()),
        "v_max": float(v.max()), "n_slips": len(slips),
        "stick_fraction": _time_at_rest(result, t_tr, t_end) / (t_end - t_tr) if t_end > t_tr else 0.0,
        "z_min": float(z.min()), "z_max": float(z.max()),
    }
    if getattr(result, "warnings", ()):
        out["warnings"] = list(result.warnings)
    if details:
        out.update(t_transient=t_tr, n_cycles=0 if periods is None else int(periods.size),
                   period_spread=(None if periods is None or periods.size < 2
                                  else float(np.ptp(periods) / np.mean(periods))),
                   amp_early=win.amp_early, amp_late=win.amp_late, sigma=win.sigma)
    return out


@dataclass(frozen=True)
class RunSummary:
    """Summary of a run after its transient (SI units).

    Attributes
    ----------
    period : float or None
        Mean period (s).
    period_spread : float or None
        Largest minus smallest interval that went into ``period`` (s).
    period_from : str or None
        ``"slip"`` (release events) or ``"v_crossings"`` (upward crossings of the mean velocity).
    n_periods : int
        Intervals averaged.
    v_max : float
        Largest velocity (m/s): the located maxima of v and the samples.
    stick_fraction : float
        Fraction of the time after the transient the slider spends at rest (from the events).
    force_amplitude : float
        Half the range of the spring force ``k s`` over the located extrema of s and the samples (N).
    transient : float
        Start of the summarised window (s).
    """

    period: float | None
    period_spread: float | None
    period_from: str | None
    n_periods: int
    v_max: float
    stick_fraction: float
    force_amplitude: float
    transient: float


def upward_crossings(t: np.ndarray, x: np.ndarray, level: float) -> np.ndarray:
    """Times where the samples ``x(t)`` cross ``level`` upwards, linearly interpolated (s)."""
    below, above = x[:-1] < level, x[1:] >= level
    i = np.flatnonzero(below & above)
    return t[i] + (level - x[i]) / (x[i + 1] - x[i]) * (t[i + 1] - t[i])


def stuck_time(run: SimResult, t0: float, t1: float) -> float:
    """Time spent at rest inside ``[t0, t1]``, from the stick and slip events."""
    total, since = 0.0, (t0 if run.stuck[0] else None)
    for ev in run.events:
        if ev.kind == "stick":
            since = ev.t
        elif since is not None:
            total += max(0.0, min(ev.t, t1) - max(since, t0))
            since = None
    if since is not None:
        total += max(0.0, t1 - max(since, t0))
    return total


def run_summary(run: SimResult, transient: float = 0.0) -> RunSummary:
    """Period, v_max, stick fraction and spring-force amplitude of ``run`` after ``transient`` (s)."""
    t_end = float(run.t[-1])
    if not 0.0 <= transient < t_end:
        raise ValueError(f"transient = {transient!r} s: need 0 <= transient < t_end = {t_end!r} s")
    keep = run.t >= transient
    t, v, s = run.t[keep], run.column("v")[keep], run.column("s")[keep]
    v_peaks = run.extrema.of("v max", transient)
    s_turns = np.concatenate([run.extrema.of("s max", transient), run.extrema.of("s min", transient)])
    v_all = np.concatenate([v, v_peaks[:, 1]]) if v_peaks.size else v
    s_all = np.concatenate([s, s_turns[:, 0]]) if s_turns.size else s
    marks, source = run.event_times("slip"), "slip"
    marks = marks[marks >= transient]
    if marks.size < 2:
        marks, source = upward_crossings(t, v, float(np.mean(v))), "v_crossings"
    period = spread = None
    if marks.size >= 2:
        d = np.diff(marks)
        period, spread = float(np.mean(d)), float(np.max(d) - np.min(d))
    return RunSummary(period=period, period_spread=spread, period_from=source if period is not None else None,
                      n_periods=max(0, marks.size - 1), v_max=float(np.max(v_all)),
                      stick_fraction=stuck_time(run, transient, t_end) / (t_end - transient),
                      force_amplitude=0.5 * run.params["k"] * float(np.max(s_all) - np.min(s_all)),
                      transient=transient)
