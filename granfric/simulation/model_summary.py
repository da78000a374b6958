"""A small summary of a model run: period, v_max, stick fraction, spring-force amplitude.

The period is the mean interval between successive slip (release) events
after the transient when the run has at least two; otherwise the mean
interval between successive upward crossings of v through its mean over the
samples after the transient (linearly interpolated between samples: ask for
a fine ``n_out`` when the period matters to many digits); None with fewer
than two of either.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from granfric.simulation.model_run import ModelRun

__all__ = ["RunSummary", "run_summary", "stuck_time"]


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


def stuck_time(run: ModelRun, t0: float, t1: float) -> float:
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


def run_summary(run: ModelRun, transient: float = 0.0) -> RunSummary:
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
