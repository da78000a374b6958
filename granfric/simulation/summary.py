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
``"stick-slip"``
    at least one stick or slip transition in the window (the plate comes to
    rest repeatedly).
``"steady"``
    no transition, and the velocity amplitude ``max v - min v`` over the second
    half of the window is below ``AMP_TOL * V`` (1e-4 V), or below
    ``DECAY`` (0.8) times the amplitude over the first half (a decaying
    oscillation, i.e. converging to the fixed point).
``"oscillating"``
    no transition and a non-decaying velocity oscillation (inertial cycle, or
    a cycle of the sliding system without sticking).

Period: stick-slip, mean interval between successive slips in the window
(successive sticks if fewer than two slips); oscillating, mean interval between
successive upward crossings of v through the drive velocity V (over a closed
cycle the mean of v is exactly V, since s is periodic).  None when the window
holds fewer than two such events, and for the steady regime.
"""
from __future__ import annotations

import numpy as np

from granfric.simulation.codes import AMP_TOL, DECAY, REGIME_NAMES

__all__ = ["REGIME_NAMES", "SUMMARY_KEYS", "summarize"]

#: the keys of a summary (and of the summary columns of :func:`granfric.simulate_batch`)
SUMMARY_KEYS = ("regime", "period", "spring_force_min", "spring_force_max", "v_max",
                "n_slips", "stick_fraction", "z_min", "z_max")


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


def _time_at_rest(result, t_tr: float, t_end: float) -> float:
    """Exact time at rest (stuck or held) in ``[t_tr, t_end]`` (s), from the transitions."""
    at_rest = bool(result.stuck[0])
    t_prev = 0.0
    t_rest = 0.0
    for tt, kk in list(result.transitions) + [(t_end, None)]:
        if at_rest:
            t_rest += max(0.0, min(tt, t_end) - max(t_prev, t_tr))
        if kk is not None:
            at_rest = kk in ("stick", "hold")
        t_prev = tt
    return t_rest


def _stick_slip_periods(slips: list, sticks: list):
    """Intervals between successive slips (successive sticks if fewer than two slips), or None."""
    ev = slips if len(slips) >= 2 else sticks
    return np.diff(ev) if len(ev) >= 2 else None


def _sliding_regime(result, tw: np.ndarray, v: np.ndarray, t_mid: float):
    """``("steady", None)`` or ``("oscillating", periods)`` of a window without transitions.

    Steady: the v amplitude of the second half of the window is below
    ``AMP_TOL V`` or below ``DECAY`` times that of the first half.  Periods:
    intervals between upward crossings of v through the drive velocity
    (linearly interpolated between samples), None with fewer than two.
    """
    first = tw <= t_mid
    a1 = float(np.ptp(v[first])) if first.any() else 0.0
    a2 = float(np.ptp(v[~first])) if (~first).any() else 0.0
    Vd = _drive_V(result, tw)
    if a2 <= AMP_TOL * float(np.max(Vd)) or a2 < DECAY * a1:
        return "steady", None
    d = v - Vd
    up = np.nonzero((d[:-1] < 0) & (d[1:] >= 0))[0]
    tc = tw[up] - d[up] * (tw[up + 1] - tw[up]) / (d[up + 1] - d[up])
    return "oscillating", (np.diff(tc) if tc.size >= 2 else None)


def summarize(result, transient: float = 0.5, details: bool = False) -> dict:
    """Regime and cycle metrics of a :class:`granfric.SimResult`, after the transient.

    Parameters
    ----------
    result : SimResult
    transient : float in [0, 1)
        Fraction of the run discarded as transient (see the module docstring).
    details : bool
        Also return ``t_transient``, ``n_cycles`` and ``period_spread`` (max -
        min of the successive periods over their mean; small when the transient
        is over).

    Returns
    -------
    dict
        Keys :data:`SUMMARY_KEYS`: ``regime`` (str), ``period`` (s),
        ``spring_force_min``/``max`` (N), ``v_max`` (m/s), ``n_slips`` (int),
        ``stick_fraction`` (time at rest / window length), ``z_min``/``z_max`` (m);
        None where undefined.
    """
    if not (0.0 <= float(transient) < 1.0):
        raise ValueError(f"transient = {transient!r}: need 0 <= transient < 1 (fraction of the run)")
    t = result.t
    if t.size < 2:
        raise ValueError("summarize needs a result with at least two samples")
    t_end = float(t[-1])
    t_tr = float(transient) * t_end
    w = t >= t_tr
    f, v, z, tw = result.spring_force[w], result.v[w], result.z[w], t[w]
    trans = [(tt, kk) for tt, kk in result.transitions if tt >= t_tr]
    slips = [tt for tt, kk in trans if kk == "slip"]
    sticks = [tt for tt, kk in trans if kk == "stick"]
    win = t_end - t_tr
    if slips or sticks:
        regime, periods = "stick-slip", _stick_slip_periods(slips, sticks)
    else:
        regime, periods = _sliding_regime(result, tw, v, 0.5 * (t_tr + t_end))
    out = {
        "regime": regime, "period": None if periods is None else float(np.mean(periods)),
        "spring_force_min": float(f.min()), "spring_force_max": float(f.max()),
        "v_max": float(v.max()), "n_slips": len(slips),
        "stick_fraction": _time_at_rest(result, t_tr, t_end) / win if win > 0 else 0.0,
        "z_min": float(z.min()), "z_max": float(z.max()),
    }
    if details:
        out["t_transient"] = t_tr
        out["n_cycles"] = 0 if periods is None else int(periods.size)
        out["period_spread"] = (None if periods is None or periods.size < 2
                                else float(np.ptp(periods) / np.mean(periods)))
    return out
