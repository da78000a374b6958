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
"""
from __future__ import annotations

from typing import Any

import numpy as np

from granfric.model.errors import GranfricError
from granfric.simulation.between import state_at
from granfric.simulation.codes import REGIME_NAMES
from granfric.simulation.regime import Window, decide, fixed_point_rate, noise_floor, velocity_noise

__all__ = ["REGIME_NAMES", "SUMMARY_KEYS", "PartialRunError", "summarize", "window_of"]

#: the keys of a summary (and of the summary columns of :func:`granfric.simulate_batch`)
SUMMARY_KEYS = ("regime", "reason", "period", "spring_force_min", "spring_force_max", "v_max",
                "n_slips", "stick_fraction", "z_min", "z_max")


class PartialRunError(GranfricError, ValueError):
    """A summary was asked of a run that stopped before its ``t_end``."""


def _drive_V(result, t):
    """Drive velocity at the times ``t`` (m/s; 0 while held), from the run's recorded drive."""
    segs = result.stats.get("drive_segments")
    if not segs:
        return np.full_like(t, result.params.V)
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
    """Variable ``col`` (``"s"``, ``"v"``, ``"z"``) on ``[t0, t1]``: the samples, the located extrema and
    the state at the two ends (:func:`~granfric.simulation.between.state_at` where they are not sampled;
    kept in ``edges`` for the next call)."""
    t = result.t
    i = "svz".index(col)
    vals = np.asarray(getattr(result, col))[(t >= t0) & (t <= t1)]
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
    inertia = bool(st.get("inertia", result.params.m > 0))
    sigma = fixed_point_rate(result.params, V_end, inertia=inertia, model=getattr(result, "model", None))
    moved = _time_at_rest(result, t_tr, t_end, kinds=("stick",)) < t_end - t_tr
    return Window(rest_late=_rest_late(result, t_mid, t_end), moved=moved,
                  amp_early=_ptp(_values(result, "v", t_tr, t_mid, edges)),
                  amp_late=_ptp(_values(result, "v", t_mid, t_end, edges)),
                  V=V_scale if V_scale > 0 else float(result.params.V),
                  floor=noise_floor(st.get("method"), st.get("rtol")), sigma=sigma, half=0.5 * (t_end - t_tr),
                  v_noise=velocity_noise(result.params, V_end, model=getattr(result, "model", None)))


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
    s, v, z = (_values(result, c, t_tr, t_end, edges) for c in "svz")
    out: dict[str, Any] = {
        "regime": verdict.regime, "reason": verdict.reason,
        "period": None if periods is None else float(np.mean(periods)),
        "spring_force_min": float(result.params.k * s.min()), "spring_force_max": float(result.params.k * s.max()),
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
