r"""Pseudo-arclength continuation of the zeros of any smooth map, with special points as events.

The continuer knows nothing of friction or cycles.  A :class:`Problem` gives the
residual :math:`R(w)` of ``m`` equations in ``m + 1`` scaled unknowns (one of them
the continuation parameter, at ``parameter_index``) and its ``m x (m + 1)``
Jacobian :math:`R_w`; the continuer traces the curve :math:`R(w) = 0` (the style of
AUTO and BifurcationKit):

predictor
    :math:`w^{(0)} = w_a + \Delta\sigma\, t_a` with the unit tangent :math:`t_a`, the null
    vector of :math:`R_w(w_a)` (the last right singular vector), oriented along the
    previous tangent (Eq. C1: :math:`R_w(w_a)\,t_a = 0`, :math:`|t_a| = 1`, :math:`t_a\cdot t_{a-1} > 0`);
corrector
    Newton's method on the bordered system
    :math:`R(w) = 0,\ t_a\cdot(w - w_a) = \Delta\sigma` (Eq. C2: Keller's arclength
    condition), regular at simple folds where :math:`R_w` restricted to the state loses rank;
step control
    the step grows by :data:`GROW` after a quick corrector (at most ``fast_iterations``
    iterations), shrinks by :data:`SHRINK` after a slow one (more than ``slow_iterations``),
    and is halved after a failure (no convergence, an exception of the problem, or a new
    tangent turned by more than ``arccos(min_tangent_cos)``), down to ``ds_min``;
events
    each named test function of the problem is evaluated at every converged point; a sign
    change between consecutive points is located by the Illinois variant of regula falsi in the
    arclength :math:`\sigma` along :math:`t_a` (Eq. C3: each trial ``sigma`` is corrected onto the
    curve by Eq. C2 before its test value is taken), to ``locate_tol`` in ``sigma``; a problem
    that states the errors of its test values (an optional ``test_errors(w, tangent, data)``)
    has a sign change counted only where the values differ by more than their two errors (an
    infinite error: the point cannot see that event);
ends
    the parameter leaving ``bounds`` (the point on the bound located as an event of
    :math:`P(w) - P_{bound}`), ``max_points``, the step falling below ``ds_min``, an event named in
    ``stop_at``, or the problem refusing a point (:meth:`Problem.end`, e.g. a cycle that has
    shrunk to a steady state): the branch ends with the problem's reason (the refused point is
    kept apart, :attr:`Result.refused`; e.g. where the problem hands the rest of the branch to an
    asymptotic form, a point it can no longer resolve).

The fold test of most problems is the parameter component of the tangent (:func:`fold_test`):
it changes sign where the branch turns in the parameter.
"""
from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from functools import partial
from typing import Any, Protocol

import numpy as np

from granfric.model.errors import GranfricError

__all__ = ["ContinuationError", "Event", "Point", "Problem", "Result", "Settings", "continue_branch", "correct",
           "fold_test", "tangent"]

#: step factors after a fast corrector (at most ``Settings.fast_iterations``) and a slow one (more than
#: ``Settings.slow_iterations``)
GROW, SHRINK = 1.5, 0.5


class ContinuationError(GranfricError, RuntimeError):
    """The first point could not be corrected onto the curve (the message says why)."""


class Problem(Protocol):
    """What the continuer needs of a problem: residual, Jacobian, test functions, admissibility.

    ``w`` is the vector of the ``m + 1`` scaled unknowns; ``w[parameter_index]`` is the
    continuation parameter, and :meth:`parameter` its value in the problem's own units.
    """

    parameter_index: int
    test_names: tuple[str, ...]

    def residual(self, w: np.ndarray) -> np.ndarray:
        """``R(w)``, shape ``(m,)``; may raise any exception (the step is then retaken shorter)."""
        ...

    def jacobian(self, w: np.ndarray) -> np.ndarray:
        """``R_w(w)``, shape ``(m, m + 1)``."""
        ...

    def parameter(self, w: np.ndarray) -> float:
        """The parameter's value at ``w`` in its own units (the ``bounds`` are in them)."""
        ...

    def measure(self, w: np.ndarray, tangent: np.ndarray, jacobian: np.ndarray) -> Any:
        """Data of a converged point (anything; kept on the :class:`Point`); may raise to refuse the step."""
        ...

    def tests(self, w: np.ndarray, tangent: np.ndarray, data: Any) -> Sequence[float]:
        """The test functions at a converged point, one per name of ``test_names``."""
        ...

    def end(self, w: np.ndarray, data: Any) -> str | None:
        """None for an admissible point; else the reason the branch ends there (the point is not kept)."""
        ...


@dataclass(frozen=True)
class Settings:
    """Step control, corrector and event location, in the problem's scaled unknowns.

    Attributes
    ----------
    ds, ds_min, ds_max : float
        First, smallest and largest arclength step.
    max_points : int
        Points of the branch at most (the first included).
    newton_tol : float
        The corrector has converged when ``max |dw| < newton_tol`` ...
    noise_tol : float
        ... or when a correction below ``noise_tol`` no longer halves (the problem's round-off floor).
    newton_maxiter : int
        Corrector iterations at most.
    min_tangent_cos : float
        Smallest cosine between consecutive tangents of an accepted step.
    locate_tol : float
        Width in ``sigma`` of the final bracket of an event.
    locate_maxiter : int
        Illinois iterations at most.
    chord : bool
        Correct with the Jacobian of the point the step starts from while it contracts (the chord
        method, :func:`correct`): for problems whose Jacobian costs many residuals.
    fast_iterations, slow_iterations : int
        The step grows after a corrector of at most ``fast_iterations`` and shrinks after one of
        more than ``slow_iterations`` (the chord method converges linearly: give it more).
    """

    ds: float = 0.01
    ds_min: float = 1e-7
    ds_max: float = 0.05
    max_points: int = 200
    newton_tol: float = 1e-10
    noise_tol: float = 0.0
    newton_maxiter: int = 10
    min_tangent_cos: float = 0.9
    locate_tol: float = 1e-10
    locate_maxiter: int = 60
    chord: bool = False
    fast_iterations: int = 3
    slow_iterations: int = 5

    def __post_init__(self) -> None:
        if not (0 < self.ds_min <= self.ds <= self.ds_max and math.isfinite(self.ds_max)):
            raise ValueError(f"need 0 < ds_min <= ds <= ds_max < inf, got {self.ds_min!r}, {self.ds!r}, "
                             f"{self.ds_max!r}")
        if self.max_points < 1:
            raise ValueError(f"max_points must be >= 1, got {self.max_points}")
        if not (self.newton_tol > 0 and self.locate_tol > 0 and -1 < self.min_tangent_cos < 1):
            raise ValueError("need newton_tol > 0, locate_tol > 0 and -1 < min_tangent_cos < 1")


@dataclass(frozen=True, eq=False)
class Point:
    """A converged point of the branch.

    Attributes
    ----------
    w : ndarray
        The scaled unknowns.
    tangent : ndarray
        Unit tangent (Eq. C1), oriented along the continuation.
    jacobian : ndarray
        ``R_w`` at ``w``.
    tests : ndarray
        The problem's test functions at ``w``.
    data : Any
        What :meth:`Problem.measure` returned.
    iterations : int
        Corrector iterations.
    residual : float
        ``max |R(w)|`` at the last evaluation of the corrector.
    test_errors : ndarray or None
        The errors of the test values the problem states (None: exact).
    """

    w: np.ndarray
    tangent: np.ndarray
    jacobian: np.ndarray
    tests: np.ndarray
    data: Any
    iterations: int
    residual: float
    test_errors: np.ndarray | None = None


@dataclass(frozen=True, eq=False)
class Event:
    """A located special point: a test function's zero between ``points[index]`` and ``points[index + 1]``.

    Attributes
    ----------
    name : str
        The test function's name (or ``"bound"``).
    point : Point
        The located point.
    index : int
        Index of the branch point before it.
    value : float
        The test function there (near 0 to ``locate_tol``).
    bracket : float
        Width in ``sigma`` of the final bracket.
    """

    name: str
    point: Point
    index: int
    value: float
    bracket: float


@dataclass(frozen=True, eq=False)
class Result:
    """A branch: its points in continuation order, the located events, why it ended, counts, and the
    point the problem refused when that ended the branch (not among ``points``)."""

    points: list[Point]
    events: list[Event]
    end: str
    stats: dict = field(default_factory=dict)
    refused: Point | None = None


def tangent(jac: np.ndarray, previous: np.ndarray | None) -> np.ndarray:
    """The unit null vector of ``jac`` (``m x (m + 1)``), oriented along ``previous`` (Eq. C1)."""
    t = np.linalg.svd(jac)[2][-1]
    if previous is not None and float(t @ previous) < 0:
        t = -t
    return t


def fold_test(parameter_index: int) -> Callable[[np.ndarray], float]:
    """The fold test function: the parameter component of the tangent."""
    return lambda t: float(t[parameter_index])


@dataclass
class _Counts:
    residuals: int = 0
    jacobians: int = 0
    rejected: int = 0
    corrector_failures: int = 0
    locate_steps: int = 0


_FAILURES = (ArithmeticError, ValueError, RuntimeError, np.linalg.LinAlgError)


def correct(problem: Problem, w_a: np.ndarray, t_a: np.ndarray, sigma: float, settings: Settings,
            counts: _Counts | None = None, chord: np.ndarray | None = None, start: np.ndarray | None = None
            ) -> tuple[np.ndarray, np.ndarray, int, float] | None:
    """Newton on Eq. C2 from ``w_a + sigma t_a`` (or from ``start``): ``(w, R_w(w), iterations, max|R|)``, or
    None on failure.

    With ``chord`` (a Jacobian near ``w_a``, e.g. the one at ``w_a``) the iterations keep that
    matrix (the chord method) while each correction at least halves the previous one, and take a
    fresh Jacobian at every iterate once one does not.  The Jacobian returned is evaluated at the
    converged ``w`` (for its tangent).  ``start`` changes where Newton starts, not the point it
    converges to (the hyperplane of Eq. C2 is that of ``sigma``).
    """
    counts = counts if counts is not None else _Counts()
    w = w_a + sigma * t_a if start is None else np.array(start, dtype=float)
    prev = math.inf
    J = chord
    for it in range(1, settings.newton_maxiter + 1):
        try:
            R = np.asarray(problem.residual(w), dtype=float)
            counts.residuals += 1
            if J is None:
                J = np.asarray(problem.jacobian(w), dtype=float)
                counts.jacobians += 1
            dw = np.linalg.solve(np.vstack([J, t_a]), -np.append(R, t_a @ (w - w_a) - sigma))
        except _FAILURES:
            return None
        w = w + dw
        if not np.all(np.isfinite(w)):
            return None
        step = float(np.max(np.abs(dw)))
        if step < settings.newton_tol or (step < settings.noise_tol and step > 0.5 * prev):
            try:
                R = np.asarray(problem.residual(w), dtype=float)
                J = np.asarray(problem.jacobian(w), dtype=float)
            except _FAILURES:
                return None
            counts.residuals += 1
            counts.jacobians += 1
            return w, J, it, float(np.max(np.abs(R))) if R.size else 0.0
        if chord is None or step > 0.5 * prev:
            J = None                    # Newton proper from here on
            chord = None
        prev = step
    return None


def _point(problem: Problem, got, t_prev: np.ndarray) -> Point | None:
    w, J, iters, res = got
    t = tangent(J, t_prev)
    try:
        data = problem.measure(w, t, J)
        tests = np.asarray(problem.tests(w, t, data), dtype=float)
        stated = getattr(problem, "test_errors", None)
        errors = None if stated is None else np.asarray(stated(w, t, data), dtype=float)
    except _FAILURES:
        return None
    return Point(w=w, tangent=t, jacobian=J, tests=tests, data=data, iterations=iters, residual=res,
                 test_errors=errors)


def _locate(problem: Problem, a: Point, b: Point, fn: Callable[[Point], float], settings: Settings,
            counts: _Counts) -> tuple[Point, float, float]:
    """Illinois regula falsi for ``fn = 0`` in ``sigma`` along ``a.tangent`` (Eq. C3): point, value, bracket.

    Each trial is corrected from the nearer end of the bracket moved along ``a.tangent`` to the
    trial's ``sigma`` (the same hyperplane as from ``a``, and a start next to the curve).
    """
    x0, x1 = 0.0, float(a.tangent @ (b.w - a.w))
    p0, p1 = a, b
    f0, f1 = fn(a), fn(b)
    best, f_best = (a, f0) if abs(f0) < abs(f1) else (b, f1)
    for _ in range(settings.locate_maxiter):
        if abs(x1 - x0) <= settings.locate_tol or f1 == 0:
            break
        x2 = x1 - f1 * (x1 - x0) / (f1 - f0) if f1 != f0 else 0.5 * (x0 + x1)
        if not min(x0, x1) < x2 < max(x0, x1):
            x2 = 0.5 * (x0 + x1)
        near, x_near = (p0, x0) if abs(x2 - x0) < abs(x2 - x1) else (p1, x1)
        got = correct(problem, a.w, a.tangent, x2, settings, counts, a.jacobian if settings.chord else None,
                      start=near.w + (x2 - x_near) * a.tangent)
        counts.locate_steps += 1
        pt = _point(problem, got, a.tangent) if got is not None else None
        if pt is None:
            break
        f2 = fn(pt)
        if abs(f2) <= abs(f_best):
            best, f_best = pt, f2
        if f2 * f1 < 0:
            x0, f0, p0 = x1, f1, p1
        else:
            f0 *= 0.5               # Illinois: the end kept has its value halved
        x1, f1, p1 = x2, f2, pt
    return best, f_best, abs(x1 - x0)


def _first(problem: Problem, w0: np.ndarray, direction: np.ndarray, settings: Settings, counts: _Counts) -> Point:
    d = np.asarray(direction, dtype=float)
    d = d / np.linalg.norm(d)
    got = correct(problem, np.asarray(w0, dtype=float), d, 0.0, settings, counts)
    pt = _point(problem, got, d) if got is not None else None
    if pt is None:
        raise ContinuationError("the first point did not converge onto the curve from the given start "
                                "(Newton on the hyperplane through it orthogonal to the direction)")
    reason = problem.end(pt.w, pt.data)
    if reason is not None:
        raise ContinuationError(f"the first point is refused by the problem: {reason}")
    return pt


def _step(problem: Problem, a: Point, ds: float, settings: Settings, counts: _Counts
          ) -> tuple[Point | None, float, str | None]:
    """One accepted step from ``a`` (halving ``ds`` until one is) and the next ``ds``; or the point the problem
    refused twice, with its reason."""
    refused = False
    while ds >= settings.ds_min:
        got = correct(problem, a.w, a.tangent, ds, settings, counts, a.jacobian if settings.chord else None)
        b = _point(problem, got, a.tangent) if got is not None else None
        if b is None or float(b.tangent @ a.tangent) < settings.min_tangent_cos:
            counts.corrector_failures += b is None
            counts.rejected += 1
            ds *= 0.5
            continue
        reason = problem.end(b.w, b.data)
        if reason is not None:
            if refused:                 # refused twice in a row, the second time at a quarter of the step
                return b, ds, reason
            refused = True
            counts.rejected += 1
            ds *= 0.25
            continue
        iters = got[2] if got is not None else 0
        grow = GROW if iters <= settings.fast_iterations else (1.0 if iters <= settings.slow_iterations else SHRINK)
        return b, min(ds * grow, settings.ds_max), None
    return None, ds, None


def _test_value(j: int, p: Point) -> float:
    return float(p.tests[j])


def _past_bound(problem: Problem, bound: float, p: Point) -> float:
    return problem.parameter(p.w) - bound


def _sign_change(a: Point, b: Point, j: int) -> bool:
    """Test ``j`` changes sign from ``a`` to ``b`` by more than the errors the problem states for it."""
    if not a.tests[j] * b.tests[j] < 0:
        return False
    err = sum(float(p.test_errors[j]) for p in (a, b) if p.test_errors is not None)
    return bool(abs(a.tests[j] - b.tests[j]) > err)      # False for an infinite (or NaN) error


def _events(problem: Problem, a: Point, b: Point, index: int, settings: Settings, counts: _Counts) -> list[Event]:
    out = []
    for j, name in enumerate(problem.test_names):
        if _sign_change(a, b, j):
            pt, val, width = _locate(problem, a, b, partial(_test_value, j), settings, counts)
            out.append(Event(name=name, point=pt, index=index, value=val, bracket=width))
    return out


def continue_branch(problem: Problem, w0: np.ndarray, direction: np.ndarray, *,
                    bounds: tuple[float, float] = (-math.inf, math.inf), settings: Settings | None = None,
                    stop_at: Sequence[str] = (), progress: Callable[[Point], None] | None = None) -> Result:
    """Trace the curve ``R(w) = 0`` of ``problem`` from near ``w0`` in ``direction`` (module docstring).

    Parameters
    ----------
    problem : Problem
    w0 : ndarray
        A point near the curve; the first point is its correction on the hyperplane through it
        orthogonal to ``direction``.
    direction : ndarray
        The initial direction (the first tangent is oriented along it).
    bounds : (float, float)
        Range of :meth:`Problem.parameter`; the branch ends on the bound it reaches.
    settings : Settings, optional
    stop_at : sequence of str
        Test-function names whose first located event ends the branch.
    progress : callable, optional
        Called with each accepted point.

    Returns
    -------
    Result
        ``end`` is ``"bound"``, ``"max_points"``, ``"step"`` (below ``ds_min``), an event name of
        ``stop_at``, or the reason :meth:`Problem.end` gave.

    Raises
    ------
    ContinuationError
        When the first point does not converge or is refused.
    """
    settings = settings if settings is not None else Settings()
    lo, hi = bounds
    counts = _Counts()
    first = _first(problem, w0, direction, settings, counts)
    points, events, end = [first], [], "max_points"
    a, ds, refused = first, settings.ds, None
    while len(points) < settings.max_points:
        b, ds, reason = _step(problem, a, ds, settings, counts)
        if b is None or reason is not None:
            end, refused = (reason, b) if reason is not None else ("step", None)
            break
        P = problem.parameter(b.w)
        if not lo <= P <= hi:
            bound = hi if hi < P else lo
            pt, val, width = _locate(problem, a, b, partial(_past_bound, problem, bound), settings, counts)
            events += _events(problem, a, pt, len(points) - 1, settings, counts)
            events.append(Event(name="bound", point=pt, index=len(points) - 1, value=val, bracket=width))
            points.append(pt)
            end = "bound"
            break
        found = _events(problem, a, b, len(points) - 1, settings, counts)
        events += found
        points.append(b)
        if progress is not None:
            progress(b)
        if any(e.name in stop_at for e in found):
            end = next(e.name for e in found if e.name in stop_at)
            break
        a = b
    stats = dict(points=len(points), residuals=counts.residuals, jacobians=counts.jacobians,
                 rejected_steps=counts.rejected, corrector_failures=counts.corrector_failures,
                 locate_steps=counts.locate_steps)
    return Result(points=points, events=events, end=end, stats=stats, refused=refused)
