"""The model's physical range of the state: where a run leaves it, and the likely cause.

A model file may state the range ``lo <= q <= hi`` of an internal state
variable (``[ranges]``; the paper's ``lzh``: ``0 <= z <= z_m``, Sec. II).
:func:`range_exit` finds the first time a run is outside it by more than a
tolerance, from the samples *and* the located extrema of the run
(:func:`~granfric.simulation.between.known_states`: a brief excursion between
output times is seen), and :func:`range_cause` names the likely cause (the run's
message, :func:`granfric.simulation.engine_run.range_warnings`, says which
variable, which bound and when).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from granfric.simulation.result import state_units

__all__ = [
    "RANGE_TOL_MIN",
    "RANGE_TOL_RTOLS",
    "RangeExit",
    "RangeWarning",
    "range_cause",
    "range_exit",
    "range_tolerance",
]

#: the range check tolerates excursions of this fraction of the range width, at least ...
RANGE_TOL_MIN = 1e-9
#: ... or this many times the run's rtol (the adaptive methods' error control)
RANGE_TOL_RTOLS = 100.0


class RangeWarning(UserWarning):
    """A run left the model's physical range and went on (``on_range="warn"``)."""


@dataclass(frozen=True)
class RangeExit:
    """How a run left the range of z.

    Attributes
    ----------
    t : float
        Time the bound is first crossed (s), linearly interpolated between the
        last point inside and the first point outside the tolerated range.
    bound : str
        ``"lower"`` or ``"upper"``.
    bound_value : float
        The bound crossed (m).
    worst, t_worst : float
        The farthest excursion beyond that bound (m) and when (s).
    """

    t: float
    bound: str
    bound_value: float
    worst: float
    t_worst: float


def range_tolerance(lo: float, hi: float, rtol: float | None) -> float:
    """Excursion tolerated outside ``[lo, hi]`` (m): ``max(RANGE_TOL_MIN, RANGE_TOL_RTOLS rtol)`` of the width."""
    rel = RANGE_TOL_MIN if rtol is None else max(RANGE_TOL_MIN, RANGE_TOL_RTOLS * float(rtol))
    return rel * (hi - lo)


def range_exit(t: np.ndarray, z: np.ndarray, lo: float, hi: float, tol: float) -> RangeExit | None:
    """How a state variable (z of the paper's model) first leaves ``[lo - tol, hi + tol]``, or None if it
    never does (the crossing time interpolated between the last value inside and the first outside).

    Parameters
    ----------
    t, z : ndarray
        Times (s), in order, and the variable (in its unit; z in m) at every known state of the run: its
        samples and located extrema (:func:`granfric.simulation.between.known_states`).
    lo, hi, tol : float
        The range and the tolerance (the variable's unit).
    """
    tt, zz = np.asarray(t, float), np.asarray(z, float)
    bad = (zz < lo - tol) | (zz > hi + tol)
    if not bad.any():
        return None
    i = int(np.argmax(bad))
    below = zz[i] < lo
    bound = lo if below else hi
    t_cross = float(tt[i])
    if i > 0 and zz[i] != zz[i - 1]:
        t_cross = float(tt[i - 1] + (bound - zz[i - 1]) / (zz[i] - zz[i - 1]) * (tt[i] - tt[i - 1]))
    j = int(np.argmin(zz) if below else np.argmax(zz))
    return RangeExit(t=t_cross, bound="lower" if below else "upper", bound_value=bound,
                     worst=float(zz[j]), t_worst=float(tt[j]))


def _rest_rate(params, name: str, y: np.ndarray, s: float, bound: float) -> float:
    """``d name/dt`` of the model's field at rest (``v = 0``; its compiled ``rest`` function), with ``name`` at
    ``bound``, the spring stretch ``s`` and the other state variables of ``y``; NaN where it is not finite."""
    from granfric.simulation.engine.field_code import compiled_field
    model = params.model
    cf = compiled_field(model)
    i = 2 + model.state.index(name)
    z = np.array(y[:cf.n], dtype=float)
    z[0], z[1], z[i] = s, 0.0, bound
    out = np.empty(cf.n)
    with np.errstate(all="ignore"):
        cf.rest(z, cf.pack(params), float(params["V"]), out)
    return float(out[i]) if np.isfinite(out[i]) else float("nan")


def range_cause(params, s_range: tuple[float, float], ex: RangeExit, v_min: float, name: str = "z",
                y=None) -> str:
    """The likely cause of a state variable ``name`` leaving its range, for any model.

    A continuation to ``v < 0`` (``stick=False``) where the run went there; else, where the model's evolution
    law at rest (``v = 0``) drives ``name`` past the bound it crossed at the extreme spring stretch of the run
    (the largest ``s`` for an upper bound, the smallest for a lower one; the other state variables of ``y``, the
    state where it is farthest out): that drift (for ``lzh-coupled``, Eq. 7, the relaxation of z towards
    ``A k s``); else the model's evolution for these parameters.
    """
    if v_min < 0.0:
        return (f"the sliding equations are continued to v < 0 (v down to {v_min:.4g} m/s, stick=False), "
                "outside the range v > 0 of the friction law")
    if y is not None:
        upper = ex.bound == "upper"
        s = s_range[1] if upper else s_range[0]
        rate = _rest_rate(params, name, np.asarray(y, dtype=float), s, ex.bound_value)
        if (upper and rate > 0.0) or (not upper and rate < 0.0):
            u = state_units(params.model)[2 + params.model.state.index(name)]
            return (f"at rest (v = 0) the model's evolution law drives {name} past the bound: d{name}/dt = "
                    f"{rate:.4g} {u}/s at {name} = {ex.bound_value:.4g} {u} with the spring stretch s = {s:.4g} m "
                    "of the run")
    return f"the model's evolution of {name} leaves its stated range for these parameters and this initial state"
