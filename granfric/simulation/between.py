"""The state of a finished run at a time between its recorded points (the edges of a summary window).

The known states of a run are its samples and the rows of its located extrema
(:attr:`granfric.SimResult.extrema`, which hold every phase boundary), so no
transition falls between two consecutive known states and the phase there is
one.  The functions are the model's compiled ones
(:func:`~granfric.simulation.engine.field_code.compiled_field`; of its
quasi-static reduction :func:`~granfric.model.quasistatic.quasistatic` for a
run without inertia).  At rest (stuck or held), where the field at rest is
affine: its exact flow from the earlier known state
(:class:`~granfric.simulation.exact_rest.ExactRest`).  Otherwise (sliding, or
at rest in a field that is not affine): the cubic Hermite interpolant of the
two known states with the field's derivatives there (error of the fourth order
in their spacing; the located extrema keep that spacing below the steps' in
the regions that matter for a range), each column clipped to the range of its
two known values.  Every extremum of a column is a known state, so a column is
monotone between two consecutive ones and the clip removes only the
interpolant's own excursions: over a long step of an implicit method, the
derivative of a stiff column at a known state is its round-off times the fast
rate, and the cubic turns that into an excursion of the order of the step
times it (rate-state-ageing, k = 2000 N/m, V = 1e-7 m/s, radau5: a step of
9586 s, dv/dt = -6.7e-11 m/s^2 at its start, v off by 8.8e-8 m/s = 0.88 V
where both known states are within 1.6e-19 m/s of V).
"""
from __future__ import annotations

import numpy as np

from granfric.model.quasistatic import quasistatic
from granfric.simulation.engine.field_code import compiled_field
from granfric.simulation.exact_rest import ExactRest
from granfric.simulation.result import merge_known_states

__all__ = ["at_rest", "known_states", "state_at"]


def at_rest(result, t: float) -> bool:
    """The slider is at rest (stuck or held) just after time ``t``, from the transitions."""
    rest = bool(result.stuck[0])
    for tt, kind in result.transitions:
        if tt > t:
            break
        rest = kind in ("stick", "hold")
    return rest


def known_states(result) -> tuple[np.ndarray, np.ndarray]:
    """Times ``(n,)`` and states ``(n, width)`` of the samples and the extremum rows of ``result``, in time order
    (a sample before an extremum at the same time: :func:`granfric.simulation.result.merge_known_states`)."""
    ext = getattr(result, "extrema", None)
    if ext is None:
        return result.t, result.y
    return merge_known_states(result.t, result.y, ext.t, ext.y)


def _hermite(t0: float, y0: np.ndarray, f0, t1: float, y1: np.ndarray, f1, t: float) -> np.ndarray:
    """The cubic Hermite interpolant of ``(y0, f0)`` at ``t0`` and ``(y1, f1)`` at ``t1``, at ``t``."""
    h = t1 - t0
    x = (t - t0) / h
    h00, h10, h01, h11 = 2 * x**3 - 3 * x**2 + 1, x**3 - 2 * x**2 + x, -2 * x**3 + 3 * x**2, x**3 - x**2
    return h00 * y0 + h10 * h * np.asarray(f0) + h01 * y1 + h11 * h * np.asarray(f1)


def state_at(result, t: float, V: float) -> np.ndarray:
    """``(s, v, q...)`` of ``result`` at time ``t`` (s), inside the run; ``V`` the drive velocity at ``t``.

    Parameters
    ----------
    result : SimResult
    t : float
        A time in ``[result.t[0], result.t[-1]]`` (s).
    V : float
        Drive velocity there (m/s; 0 while held).
    """
    tk, yk = known_states(result)
    i = int(np.searchsorted(tk, t, side="right")) - 1
    i = min(max(i, 0), tk.size - 2)
    if tk[i] == t or tk[i + 1] == tk[i]:
        return yk[i].copy()
    p = result.params
    inertia = bool((result.stats or {}).get("inertia", p["m"] > 0))
    cf = compiled_field(p.model if inertia else quasistatic(p.model))
    par = cf.pack(p)
    rest = at_rest(result, t)
    if rest and cf.rest_affine:
        return ExactRest(cf, par, V, tk[i], yk[i]).state(t)
    field = cf.rest if rest else cf.slide
    f0, f1 = np.empty(cf.n), np.empty(cf.n)
    field(np.ascontiguousarray(yk[i]), par, V, f0)
    field(np.ascontiguousarray(yk[i + 1]), par, V, f1)
    y = _hermite(tk[i], yk[i], f0, tk[i + 1], yk[i + 1], f1, t)
    return np.clip(y, np.minimum(yk[i], yk[i + 1]), np.maximum(yk[i], yk[i + 1]))
