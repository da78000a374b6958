"""Summary metrics of a simulated run: regime, period, force and velocity ranges.

Transient detection
-------------------
Everything is measured on the window ``[t_tr, t_end]`` with
``t_tr = transient * t_end`` (default ``transient = 0.5``: the first half of
the run is discarded).  The same window rule is applied on the fly by the
batch kernel (:func:`granfric.simulate_batch`), so both classify alike.  The
window must contain at least two cycles for a period to be defined; as a check
on the transient, the :class:`Summary` also holds the relative spread of the
successive cycle periods in the window (``period_spread``).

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
cycle the mean of v is exactly V, since s is periodic; linear between samples:
ask for a fine ``n_out`` when such a period matters to many digits).  None when
the window holds fewer than two such events, and for the steady and undecided
regimes.  ``period_from`` says which events were used.

A run that stopped before its ``t_end`` (``SimResult.complete`` False) is
refused unless ``partial=True``.

Every model
-----------
:func:`summarize` decides the regime of a run of any model (the paper's too):
the fixed point's rate and round-off velocity from the model's Jacobian at
steady sliding, the values of its first state variable as ``z_min``/``z_max``.
It returns one :class:`Summary` (a frozen dataclass; :meth:`Summary.as_dict`
for JSON).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, fields
from typing import Any

import numpy as np

from granfric.model.errors import GranfricError
from granfric.simulation.between import state_at
from granfric.simulation.codes import REGIME_NAMES
from granfric.simulation.regime import (
    Window,
    decide,
    noise_floor,
    velocity_noise,
)

__all__ = ["BATCH_KEYS", "REGIME_NAMES", "SUMMARY_KEYS", "TRANSIENT", "PartialRunError", "Summary", "summarize",
           "window_of"]

#: fraction of a run discarded as transient unless told otherwise (the batch kernel's default too)
TRANSIENT = 0.5
#: the summary columns of :func:`granfric.simulate_batch`: the fields of :class:`Summary` the batch kernel measures
BATCH_KEYS = ("regime", "reason", "period", "spring_force_min", "spring_force_max", "v_max",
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


def _fixed_point_rate(p, V: float, inertia: bool) -> float | None:
    """The largest ``Re lambda`` at steady sliding at drive velocity ``V`` (1/s; ``-inf`` held, None where it
    cannot be evaluated), from the model's compiled Jacobian, as the batch kernel takes it
    (:func:`~granfric.simulation.engine_run.steady_rate`): the same eigenvalues as the symbolic Jacobian of
    :func:`granfric.simulation.regime.fixed_point_rate` (measured: within 1.5e-14 relative on the presets of
    lzh, lzh-coupled, rate-state-ageing and rate-state-two, with and without inertia), without deriving the
    model's characteristic polynomial and k* (minutes of sympy for a law with two state variables)."""
    from granfric.model.params import ParameterError
    from granfric.simulation.engine_run import steady_rate

    if V == 0.0:
        return -math.inf
    try:
        rate = steady_rate(p.model, p, V, inertia)
    except (ValueError, ArithmeticError, np.linalg.LinAlgError, ParameterError):
        return None
    return None if rate is None or not math.isfinite(rate) else float(rate)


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
    sigma = _fixed_point_rate(result.params, V_end, inertia)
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



@dataclass(frozen=True)
class Summary:
    """Regime and cycle metrics of a run over its window ``[transient, t_end]`` (SI units).

    Each value is measured the more accurate of the two ways the package had: the extremes count the
    located extrema of the continuous solution and the states at the window's ends, not the samples
    only; the stick fraction is exact from the transitions; the period is regime-aware (see the module
    docstring).

    Attributes
    ----------
    regime : str
        ``"steady"``, ``"stick-slip"``, ``"oscillating"`` or ``"undecided"``
        (:func:`granfric.simulation.regime.decide`).
    reason : str
        The sentence of the rule that decided the regime.
    period : float or None
        Mean period (s); None for the steady regime or fewer than two events.
    spring_force_min, spring_force_max : float
        Extremes of the spring force ``k s`` over the window (N).
    v_max : float
        Largest slider velocity over the window (m/s).
    n_slips : int
        Slips (releases from rest) in the window.
    stick_fraction : float
        Time at rest (stuck or held) over the window's length (1).
    z_min, z_max : float
        Range of the model's first state variable over the window (its unit; the paper's z, m).
    period_from : str or None
        What the period was measured from: ``"slip"`` (successive slips), ``"stick"`` (successive
        sticks, with fewer than two slips) or ``"v_crossings"`` (upward crossings of v through the
        drive velocity); None without a period or where not measured (a row of the batch kernel).
    n_periods : int or None
        Intervals averaged into ``period`` (0 without one); None where not measured.
    period_spread : float or None
        ``(max - min) / mean`` of those intervals (1; small when the transient is over); None
        with fewer than two intervals or where not measured.
    transient : float or None
        Start of the window (s); None where not known.
    warnings : tuple of str
        The run's warnings (e.g. a state outside the model's range).
    """

    regime: str
    reason: str
    period: float | None
    spring_force_min: float
    spring_force_max: float
    v_max: float
    n_slips: int
    stick_fraction: float
    z_min: float
    z_max: float
    period_from: str | None = None
    n_periods: int | None = None
    period_spread: float | None = None
    transient: float | None = None
    warnings: tuple[str, ...] = ()

    @property
    def force_amplitude(self) -> float:
        """Half the range of the spring force over the window (N)."""
        return 0.5 * (self.spring_force_max - self.spring_force_min)

    def as_dict(self) -> dict[str, Any]:
        """The summary as a dict (JSON output): the keys :data:`SUMMARY_KEYS`, plus ``warnings`` when there
        are any."""
        out: dict[str, Any] = {key: getattr(self, key) for key in SUMMARY_KEYS}
        if self.warnings:
            out["warnings"] = list(self.warnings)
        return out


#: the keys of :meth:`Summary.as_dict` (every field but ``warnings``)
SUMMARY_KEYS = tuple(f.name for f in fields(Summary) if f.name != "warnings")


def _periods(result, regime: str, t_tr: float) -> tuple[np.ndarray | None, str | None]:
    """The intervals that make the period and what they were measured from (module docstring)."""
    t = result.t
    trans = [(tt, kk) for tt, kk in result.transitions if tt >= t_tr]
    if regime == "stick-slip":
        slips = [tt for tt, kk in trans if kk == "slip"]
        sticks = [tt for tt, kk in trans if kk == "stick"]
        ev, source = (slips, "slip") if len(slips) >= 2 else (sticks, "stick")
        return (np.diff(ev), source) if len(ev) >= 2 else (None, None)
    if regime == "oscillating":
        keep = t >= t_tr
        periods = _oscillation_periods(result, t[keep], result.v[keep])
        return (periods, "v_crossings") if periods is not None else (None, None)
    return None, None


def summarize(result, transient: float = TRANSIENT, partial: bool = False) -> Summary:
    """Regime and cycle metrics of a :class:`granfric.SimResult` of any model, after the transient.

    Parameters
    ----------
    result : SimResult
    transient : float in [0, 1)
        Fraction of the run discarded as transient (see the module docstring).
    partial : bool
        Summarise a run that stopped before its ``t_end`` (window on what was run).

    Returns
    -------
    Summary

    Raises
    ------
    PartialRunError
        The run is partial and ``partial`` is False.
    ValueError
        ``transient`` outside [0, 1), or fewer than two samples.
    """
    _check_summarizable(result, transient, partial)
    t_end = float(result.t[-1])
    t_tr = float(transient) * t_end
    edges: dict = {}
    verdict = decide(window_of(result, t_tr, edges))
    periods, source = _periods(result, verdict.regime, t_tr)
    s, v, z = (_values(result, c, t_tr, t_end, edges) for c in ("s", "v", "q"))
    k = result.params["k"]
    return Summary(
        regime=verdict.regime, reason=verdict.reason,
        period=None if periods is None else float(np.mean(periods)),
        spring_force_min=float(k * s.min()), spring_force_max=float(k * s.max()),
        v_max=float(v.max()),
        n_slips=sum(1 for tt, kk in result.transitions if tt >= t_tr and kk == "slip"),
        stick_fraction=_time_at_rest(result, t_tr, t_end) / (t_end - t_tr) if t_end > t_tr else 0.0,
        z_min=float(z.min()), z_max=float(z.max()),
        period_from=source, n_periods=0 if periods is None else int(periods.size),
        period_spread=(None if periods is None or periods.size < 2
                       else float(np.ptp(periods) / np.mean(periods))),
        transient=t_tr, warnings=tuple(getattr(result, "warnings", ()) or ()),
    )
