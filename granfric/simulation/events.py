"""Event helpers of the adaptive driver: locate an event on the dense output, apply the tie rule.

Stick: the event function is the sliding velocity; a step whose end has
``v <= 0``, or whose located minimum of v is at or below 0 while both its ends
have ``v > 0`` (a grazing contact), brackets the event between its start and
that end or minimum; it is located with ``brentq`` (:func:`locate_stick`) on
one step of an explicit Runge-Kutta method from the step start, on the dense
output of any other solver (:mod:`~granfric.simulation.sliding`).
Tie rule (as in the engine): at v = 0 the slider keeps sliding iff the
model's release function ``g = k s - F(0, q) >= 0`` (quasi-static: the
reduction's :func:`~granfric.model.quasistatic.release_function`, where g
rises), except when the step started at ``v <= 0`` and the event is its start
(it would slide back into the same event: it sticks instead, so there is no
chattering).  The release from a phase at rest integrated by the solver is the
zero of ``-g`` on the dense output, located as a stick is
(:mod:`~granfric.simulation.stuck` has the other ways).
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


def keeps_sliding(problem: Problem, y: np.ndarray, at_step_start: bool) -> bool:
    """The tie rule at a located ``v = 0``: True to go on sliding, False to stick.

    Parameters
    ----------
    problem : Problem
    y : ndarray
        ``(s, 0, q...)`` at the event.
    at_step_start : bool
        The event is the start of a step that began with ``v <= 0``.
    """
    if at_step_start:
        return False
    return float(problem.compiled.release(np.ascontiguousarray(y, dtype=float), problem.par)) >= 0.0
