"""Located extrema of the adaptive driver: on the dense output of a step.

Step ``[t_old, t_new]`` of a phase a solver integrates (sliding; at rest in a
field that is not affine): the rates of the state columns at the two ends are
known (the field at the end states).
A rate that changes sign from negative to non-negative is a minimum, from
positive to non-positive a maximum; its time is the root of that rate along
the step's dense output (``brentq``: one field evaluation per iteration, the
known end rates are not evaluated again), and the entry carries the full
state of the dense output there (the explicit Runge-Kutta methods replace
it by :func:`rk_state`, see below).  A step that holds two extrema of one
variable (end rates of the same sign) is not resolved; so it is with any
event located from the signs at the step ends (``solve_ivp`` events too).

State at a located extremum, explicit Runge-Kutta methods (RK45, DOP853):
their dense output is an interpolant of lower order than the step (RK45: 4th
against 5th, DOP853: 7th against 8th), and at the default tolerances it is off
by up to tens of tolerances where the step ends are within about one.  Once
the time ``t*`` is located, :func:`rk_state` takes one step of the same method
from the step start with ``h = t* - t_old`` (the public Butcher tableau of the
solver class, :func:`rk_tableau`): a step shorter than the accepted one has a
smaller local error, so the state at ``t*`` is as accurate as the step ends, at
``n_stages - 1`` field evaluations (the first stage is the known start rate).
The implicit methods (Radau, BDF) keep the dense-output state: one step of
theirs would need a Newton solve with the Jacobian (and BDF's step depends on
its history of earlier steps), which is what the dense output avoids.

Rows are ``(t, y, var, kind)`` tuples for :meth:`~granfric.simulation.contract.Extrema.from_rows`.
"""
from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

from granfric.simulation.codes import EXT_MAX, EXT_MIN

__all__ = ["EXT_MAXITER", "EXT_XTOL_REL", "Row", "Tableau", "locate_rate_root", "rk_state", "rk_tableau",
           "sign_changes", "step_extrema"]

#: extremum times are located to ``EXT_XTOL_REL * max(|t|, t_new - t_old)`` (s)
EXT_XTOL_REL = 1e-14
#: relative tolerance of the extremum location: the smallest brentq accepts
_EXT_RTOL = 4 * np.finfo(float).eps
#: iteration cap of the extremum location
EXT_MAXITER = 100

Row = tuple[float, np.ndarray, int, int]
#: Butcher tableau ``(A, B, C)`` of an explicit Runge-Kutta method (A strictly lower triangular)
Tableau = tuple[np.ndarray, np.ndarray, np.ndarray]


def rk_tableau(solver_cls: Any) -> Tableau | None:
    """The Butcher tableau ``(A, B, C)`` of an explicit Runge-Kutta solver class, None for any other.

    Parameters
    ----------
    solver_cls : type or object
        A scipy ``OdeSolver`` class or instance; explicit Runge-Kutta ones
        (RK45, DOP853) have the class attributes ``A``, ``B``, ``C`` and
        ``n_stages`` (``B`` the weights of the propagated solution).

    Returns
    -------
    tuple of ndarray or None
        ``A[:n, :n]``, ``B[:n]``, ``C[:n]`` with ``n = n_stages``; None if the
        class has no tableau (Radau, BDF).
    """
    if not all(hasattr(solver_cls, a) for a in ("A", "B", "C", "n_stages")):
        return None
    n = int(solver_cls.n_stages)
    A, B, C = (np.asarray(x, dtype=float) for x in (solver_cls.A, solver_cls.B, solver_cls.C))
    return A[:n, :n], B[:n], C[:n]


def rk_state(fun: Callable[[float, np.ndarray], np.ndarray], tab: Tableau, t: float, y: np.ndarray,
             f: np.ndarray, h: float) -> np.ndarray:
    """The state after one explicit Runge-Kutta step of length ``h`` from ``(t, y)``.

    Stages ``K_i = fun(t + C_i h, y + h sum_{j<i} A_ij K_j)`` with ``K_1 = f``
    given, and ``y + h sum_i B_i K_i`` (``n_stages - 1`` calls of ``fun``).

    Parameters
    ----------
    fun : callable
        The field ``fun(t, y)`` (counts its evaluations).
    tab : tuple of ndarray
        :func:`rk_tableau` of the method.
    t : float
        Step start (s).
    y, f : ndarray
        State and field at ``t``.
    h : float
        Step length (s).

    Returns
    -------
    ndarray
        The state at ``t + h``.
    """
    A, B, C = tab
    y = np.asarray(y, dtype=float)
    K = np.empty((B.size, y.size))
    K[0] = f
    for i in range(1, B.size):
        K[i] = fun(t + C[i] * h, y + h * (A[i, :i] @ K[:i]))
    return y + h * (B @ K)


def sign_changes(r_old: np.ndarray, r_new: np.ndarray) -> list[tuple[int, int]]:
    """``(var, kind)`` of the rates that change sign over a step (kind ``EXT_MIN`` or ``EXT_MAX``).

    Parameters
    ----------
    r_old, r_new : ndarray
        Rates of the state columns at the start and at the end of the step.
    """
    out = []
    for i, (a, b) in enumerate(zip(r_old.tolist(), r_new.tolist())):
        if a < 0.0 <= b:
            out.append((i, EXT_MIN))
        elif a > 0.0 >= b:
            out.append((i, EXT_MAX))
    return out


def locate_rate_root(rate: Callable[[float], float], t_old: float, t_new: float, r_old: float,
                     r_new: float) -> float:
    """The root of ``rate`` in ``[t_old, t_new]``, given its values of opposite sign at the ends.

    The end values are used as given (they are not evaluated again), so a dense
    output that differs from the step's end state by round-off cannot undo the bracket.
    """
    from scipy.optimize import brentq

    if r_new == 0.0:
        return t_new

    def f(tt: float) -> float:
        """``rate`` with the known end values."""
        if tt == t_old:
            return r_old
        if tt == t_new:
            return r_new
        return rate(tt)

    xtol = EXT_XTOL_REL * max(abs(t_new), t_new - t_old)
    return float(brentq(f, t_old, t_new, xtol=xtol, rtol=_EXT_RTOL, maxiter=EXT_MAXITER))


def step_extrema(changes: list[tuple[int, int]], rate_at: Callable[[float], np.ndarray],
                 state_at: Callable[[float], np.ndarray], t_old: float, t_new: float, r_old: np.ndarray,
                 r_new: np.ndarray) -> list[Row]:
    """The extrema of one sliding step, located on its dense output.

    Parameters
    ----------
    changes : list of (var, kind)
        :func:`sign_changes` of the step.
    rate_at, state_at : callable
        Rates and full state ``(s, v, q...)`` at a time of the step (the dense output).
    t_old, t_new : float
        The step (s).
    r_old, r_new : ndarray
        Rates at its ends.

    Returns
    -------
    list of (t, y, var, kind)
    """
    def column_rate(i: int) -> Callable[[float], float]:
        """The rate of column ``i`` along the step."""
        return lambda tt: float(rate_at(tt)[i])

    rows = []
    for var, kind in changes:
        tm = locate_rate_root(column_rate(var), t_old, t_new, float(r_old[var]), float(r_new[var]))
        rows.append((tm, state_at(tm), var, kind))
    return rows
