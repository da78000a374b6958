"""Event helpers of the adaptive driver: locate an event on the dense output, apply the tie rule.

Stick: the event function is the sliding velocity (the force-balance v when
quasi-static, Eq. 2 with m = 0); a step whose end has ``v <= 0``, or whose
located minimum of v is at or below 0 while both its ends have ``v > 0`` (a
grazing contact), brackets the event between its start and that end or
minimum; it is located on the step's dense output with ``brentq``.
Tie rule (as in the compiled kernels and the engine): at v = 0 the slider keeps
sliding iff ``g = k s - F(0, q) >= 0`` (quasi-static: and ``dg/dt > 0`` in the
stuck dynamics), except when the step started at ``v <= 0`` and the event is
its start (it would slide back into the same event: it sticks instead, so there
is no chattering).  The release from a stuck phase is located in closed form by
the paper's kernels' ``release_time``; for any other model it is the zero of
``-g`` on the dense output of the phase at rest, located as a stick is.
"""
from __future__ import annotations

from collections.abc import Callable

import numpy as np

from granfric.simulation.contract import Problem

__all__ = ["STICK_MAXITER", "STICK_XTOL_REL", "keeps_sliding", "locate_stick"]

#: stick times are located to ``STICK_XTOL_REL * |t|`` (s)
STICK_XTOL_REL = 1e-15
#: smallest time scale used in the absolute stick tolerance (s)
_TINY_TIME = 1e-300
#: relative tolerance of the stick location: the smallest brentq accepts
_STICK_RTOL = 4 * np.finfo(float).eps
#: iteration cap of the stick location
STICK_MAXITER = 200


def locate_stick(velocity: Callable[[float], float], t_old: float, t_new: float, v_old: float) -> float:
    """Time in ``[t_old, t_new]`` where the sliding velocity (or another event function) reaches 0.

    Parameters
    ----------
    velocity : callable
        ``velocity(t)``: the velocity on the step's dense output (m/s; at rest ``-g``, N),
        ``<= 0`` at ``t_new`` (the step end, or a minimum of v inside the step).
    t_old, t_new : float
        The bracket (s).
    v_old : float
        Velocity at ``t_old`` (used as given there, so that a dense output that
        differs from the step's start by round-off cannot undo the bracket);
        ``<= 0`` means the event is the step's start.
    """
    from scipy.optimize import brentq

    if v_old <= 0.0:
        return t_old

    def v(tt: float) -> float:
        """``velocity`` with the known start value."""
        return v_old if tt == t_old else velocity(tt)

    return brentq(v, t_old, t_new, xtol=STICK_XTOL_REL * max(abs(t_new), _TINY_TIME),
                  rtol=_STICK_RTOL, maxiter=STICK_MAXITER)


def keeps_sliding(problem: Problem, V: float, y: np.ndarray, at_step_start: bool) -> bool:
    """The tie rule at a located ``v = 0``: True to go on sliding, False to stick.

    Parameters
    ----------
    problem : Problem
    V : float
        Drive velocity (m/s).
    y : ndarray
        ``(s, 0, q...)`` at the event.
    at_step_start : bool
        The event is the start of a step that began with ``v <= 0``.
    """
    if at_step_start:
        return False
    if problem.compiled is not None:
        return float(problem.compiled.release(np.ascontiguousarray(y, dtype=float), problem.par)) >= 0.0
    K, par = problem.kernels, problem.par
    g = float(K.g_static(par, y[0], y[2]))
    if problem.quasistatic:
        return float(K.stuck_dg(par, problem.coupled, V, y[0], y[2])) > 0.0 and g >= 0.0
    return g >= 0.0
