"""The phases of the adaptive driver that a scipy solver integrates: one solver from a time to a boundary or
an event.

Fields, from the model's compiled functions (``problem.compiled``,
:mod:`granfric.simulation.engine.field_code`; of the quasi-static reduction
:func:`~granfric.model.quasistatic.quasistatic` for a run without inertia):
the sliding field ``(V - v, (k s - F(v, q))/m, G(v, q, s)...)`` in
``(s, v, q...)`` and its generated Jacobian (:class:`SlidingField`); and the
field at rest ``(V, 0, G(0, q, s)...)`` (:class:`RestField`: the stuck phase of
a field at rest that is not affine, with the release as its event, and the held
one, V = 0, without).

After every accepted step the rates of the state columns at its two ends (the field
at the end state: RK45, DOP853 and Radau keep it as ``solver.f``, BDF does not
and it is evaluated once per step) tell which columns have an extremum
inside it; those are located on the step's dense output
(:mod:`~granfric.simulation.dense_extrema`) and recorded in ``run.extrema``;
with an explicit Runge-Kutta solver (RK45, DOP853) the recorded state is that of
one step of the method from the step start to the located time
(:func:`~granfric.simulation.dense_extrema.rk_state`, more accurate than the
dense output), Radau and BDF record the dense-output state.

Events: the field's event function (:meth:`SlidingField.event`) is the sliding
velocity (a stick, with ``problem.stick``), or ``-g = F(0, q) - k s`` at rest
(the release).  A step that ends with an event value ``<= 0``, or (sliding)
whose located minimum of v is at or below 0 although both its ends have
``v > 0`` (a grazing contact), holds one; it is the first zero of the step
before that minimum (or before the step end), located on one step of the
method from the step start for an explicit Runge-Kutta solver (as accurate as
the step's ends; where that step has no zero there, and for Radau and BDF, on
the dense output).  At a stick the tie rule of
:mod:`~granfric.simulation.events` decides; a model that cannot stick
(``F(0, q)`` not finite) stops with
:class:`~granfric.simulation.engine_run.CannotStickError` there.  Events are
decided on the dense output alone (the minimum of v that decides a grazing
contact included); so a recorded extremum whose refined v would be below 0
where the dense output decided no event keeps the dense-output state.
"""
from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, NamedTuple

import numpy as np

from granfric.simulation.codes import EXT_MIN, ST_MAXSTEPS, ST_OK, ST_SOLVER_FAILED, STUCK, VAR_V
from granfric.simulation.contract import Problem, Transition
from granfric.simulation.dense_extrema import Row, rk_state, rk_tableau, sign_changes, step_extrema
from granfric.simulation.engine_run import CannotStickError, _cannot_stick_text
from granfric.simulation.events import keeps_sliding, locate_stick
from granfric.simulation.recorder import Recorder
from granfric.simulation.result import IntegrationError, status_message
from granfric.simulation.runstate import RunState

__all__ = ["CREEP_RATIO", "RESTART_SHRINK", "RESTART_TRIES", "START_EVALS", "Event", "RestField", "SlidingField",
           "SolverSetup", "advance", "slide"]

#: field evaluations of a scipy explicit solver before its first step (f(t0) and the initial-step guess)
START_EVALS = 2
#: a model that cannot stick: a solver failure with v below this fraction of the drive velocity is the approach
#: to v = 0 (the engine's rule, engine_run)
CREEP_RATIO = 1e-3
#: a sliding phase restarted from ``v = 0`` (the tie rule slid on: ``k s - F(0, q) >= 0`` there) whose first step
#: ends with v below 0 from its start is retaken with a first step RESTART_SHRINK times as long, at most
#: RESTART_TRIES times, before the slider sticks there (:func:`slide`)
RESTART_SHRINK, RESTART_TRIES = 0.1, 8


class SlidingField:
    """The sliding field of any model in ``(s, v, q...)``, from its compiled functions (``problem.compiled``), at
    one drive velocity.

    Parameters
    ----------
    problem : Problem
    V : float
        Drive velocity of the phase (m/s).
    run : RunState
        Counts the field evaluations (``run.n_rhs``).

    Attributes
    ----------
    stuck : bool
        The phase is at rest (its samples are recorded as stuck).
    events : bool
        The phase ends at the first zero of :meth:`event` (a stick, or a release).
    """

    stuck = False

    def __init__(self, problem: Problem, V: float, run: RunState) -> None:
        self.cf, self.par, self.V, self.run = problem.compiled, problem.par, V, run
        self.model, self.events = problem.model, problem.stick
        self._field, self._jacobian = self.cf.slide, self.cf.slide_jac

    def fun(self, t: float, y: np.ndarray) -> np.ndarray:
        """``d(s, v, q...)/dt`` (counts the evaluation)."""
        self.run.n_rhs += 1
        out = np.empty(self.cf.n)
        self._field(np.ascontiguousarray(y, dtype=float), self.par, self.V, out)
        return out

    def jac(self, t: float, y: np.ndarray) -> np.ndarray:
        """The generated Jacobian of :meth:`fun` at ``y`` (drive velocity ``self.V``)."""
        J = np.empty((self.cf.n, self.cf.n))
        self._jacobian(np.ascontiguousarray(y, dtype=float), self.par, self.V, J)
        return J

    def full(self, y: np.ndarray) -> np.ndarray:
        """The state ``(s, v, q...)`` of the solver variables (a copy)."""
        return np.asarray(y, dtype=float).copy()

    def reduce(self, y: np.ndarray) -> np.ndarray:
        """The solver variables of the state (a copy)."""
        return np.asarray(y, dtype=float).copy()

    def velocity(self, y: np.ndarray) -> float:
        """Slider velocity (m/s)."""
        return float(y[1])

    def event(self, y: np.ndarray) -> float:
        """The event function (sliding: the velocity; an event where it is ``<= 0``)."""
        return self.velocity(y)

    def rates(self, y: np.ndarray, f: np.ndarray) -> np.ndarray:
        """The rates of the state columns where the field is ``f``: ``f`` itself (a copy)."""
        return np.asarray(f, dtype=float).copy()


class RestField(SlidingField):
    """The field at rest of any model, ``(V, 0, G(0, q, s)...)``; its event is the release ``g = k s - F(0, q)``
    reaching 0 from below (none while ``held``: the drive stopped, ``V = 0``)."""

    stuck = True

    def __init__(self, problem: Problem, V: float, run: RunState, held: bool) -> None:
        super().__init__(problem, V, run)
        self.events = not held
        self._field, self._jacobian = self.cf.rest, self.cf.rest_jac

    def full(self, y: np.ndarray) -> np.ndarray:
        """``(s, 0, q...)`` (a copy)."""
        out = np.asarray(y, dtype=float).copy()
        out[VAR_V] = 0.0
        return out

    def velocity(self, y: np.ndarray) -> float:
        """0: the slider is at rest."""
        return 0.0

    def event(self, y: np.ndarray) -> float:
        """``-g = F(0, q) - k s`` (N): the release is where it reaches 0."""
        return -float(self.cf.release(np.ascontiguousarray(y, dtype=float), self.par))


@dataclass(frozen=True)
class SolverSetup:
    """How the sliding phases of one run build their scipy solver and count its attempts.

    Attributes
    ----------
    name : str
        Method name (for messages).
    cls : type
        The scipy ``OdeSolver`` class.
    rtol : float
    atol : ndarray
        Absolute tolerance per solver variable.
    implicit : bool
        Give the solver the Jacobian (and do not estimate rejected steps).
    evals_per_attempt, evals_per_dense : int
        Explicit solvers: field evaluations per step attempt and per dense output.
    keeps_rate : bool
        The solver keeps the field at its current state as ``solver.f`` (RK45,
        DOP853, Radau); otherwise it is evaluated once per step (BDF).
    max_step : float
        Largest step (s).
    """

    name: str
    cls: Any
    rtol: float
    atol: np.ndarray
    implicit: bool
    evals_per_attempt: int = 0
    evals_per_dense: int = 0
    keeps_rate: bool = True
    max_step: float = math.inf

    def new(self, fld: SlidingField, t0: float, y0: np.ndarray, t_bound: float, first_step: float | None = None):
        """A solver of ``fld`` from ``(t0, y0)`` to ``t_bound`` (its first step ``first_step``, or its own choice)."""
        extra: dict[str, Any] = {"jac": fld.jac} if self.implicit else {}
        if first_step is not None:
            extra["first_step"] = first_step
        return self.cls(fld.fun, t0, y0, t_bound, rtol=self.rtol, atol=self.atol, max_step=self.max_step, **extra)

    def rates(self, fld: SlidingField, solver) -> np.ndarray:
        """``d(s, v, z)/dt`` at the solver's current state (``solver.f``, or one counted field evaluation)."""
        f = solver.f if self.keeps_rate else fld.fun(solver.t, solver.y)
        return fld.rates(solver.y, f)

    def attempts(self, nfev: int, n_dense: int) -> float:
        """Step attempts (accepted + rejected) of an explicit solver from its evaluations; 0 if implicit."""
        if self.implicit:
            return 0.0
        return (nfev - START_EVALS - self.evals_per_dense * n_dense) / float(self.evals_per_attempt)


class _Dense:
    """The dense output of the solver's last step, made at most once (and counted)."""

    def __init__(self, solver, run: RunState) -> None:
        """For the step ``solver`` has just taken; ``run.n_dense`` counts the outputs made."""
        self.solver, self.run, self.sol = solver, run, None

    def __call__(self):
        """The step's dense output (scipy ``DenseOutput``)."""
        if self.sol is None:
            self.sol = self.solver.dense_output()
            self.run.n_dense += 1
        return self.sol


def _dense_state(fld: SlidingField, sol) -> Callable[[float], np.ndarray]:
    """The full state at a time inside the step, from its dense output ``sol``."""
    return lambda tq: fld.full(sol(tq))


def _nonfinite(problem: Problem, t: float, y: np.ndarray, name: str) -> IntegrationError:
    """The error of a state that became non-finite after ``t``, ``y`` the last finite full state."""
    state = ", ".join(f"{n} = {float(x):.6g}" for n, x in zip(("s", "v", *problem.model.state), y))
    return IntegrationError(f"state became non-finite after t={t:.6g} s, last finite {state} (SI) with method "
                            f"{name!r}: the field of model {problem.model.name!r} is not finite there")


def _checked_event(problem: Problem, fld: SlidingField, solver, t_old: float, y_old: np.ndarray,
                   name: str) -> float:
    """The event function at the end of the accepted step; :class:`IntegrationError` if the state is not finite."""
    y_new = solver.y
    if not np.all(np.isfinite(y_new)):
        ok = bool(np.all(np.isfinite(y_old)))
        raise _nonfinite(problem, t_old if ok else solver.t, fld.full(y_old if ok else y_new), name)
    v = fld.event(y_new)
    if not math.isfinite(v):
        raise _nonfinite(problem, solver.t, fld.full(y_new), name)
    return v


def _dense_rates(fld: SlidingField, sol) -> Callable[[float], np.ndarray]:
    """The rates of the state columns at a time inside the step: the field at its dense output ``sol`` (one
    evaluation)."""
    def rates(tq: float) -> np.ndarray:
        """The rates at ``tq``."""
        y = sol(tq)
        return fld.rates(y, fld.fun(tq, y))
    return rates


class Event(NamedTuple):
    """An event located inside an accepted step: its time (s), the full state there, whether it is the start of a
    step that began with ``v <= 0`` (``at_step_start``), and the length of that step (s)."""

    t: float
    y: np.ndarray
    at_step_start: bool
    h: float


class _Step(NamedTuple):
    """One accepted step: its start (state, field if the solver keeps it), the event function (``v_*``: the
    velocity while sliding) and the rates at both ends."""

    t_old: float
    y_old: np.ndarray
    f_old: np.ndarray | None
    v_old: float
    v_new: float
    r_old: np.ndarray
    r_new: np.ndarray


def _step_extrema(fld: SlidingField, solver, dense: _Dense, st: _Step) -> list[Row]:
    """The extrema of the state columns inside the step, located on its dense output (only made if there are any)."""
    changes = sign_changes(st.r_old, st.r_new)
    if not changes:
        return []
    sol = dense()
    return step_extrema(changes, _dense_rates(fld, sol), _dense_state(fld, sol), st.t_old, float(solver.t),
                        st.r_old, st.r_new)


def _rk_rows(problem: Problem, fld: SlidingField, solver, st: _Step, rows: list[Row]) -> list[Row]:
    """The rows with the state of one step of the solver's explicit Runge-Kutta method from the step start.

    For each row at ``t`` the state is :func:`~granfric.simulation.dense_extrema.rk_state`
    with ``h = t - t_old`` (``n_stages - 1`` counted field evaluations; the step
    ends themselves are known).  Rows are returned as they are for a solver
    without a Butcher tableau: Radau and BDF are implicit, one step of theirs
    would need a Newton solve (and BDF's depends on its earlier steps).  With
    ``problem.stick`` a refined state with ``v < 0`` keeps the dense-output one,
    on which the stick events are decided (module docstring).
    """
    tab = rk_tableau(solver)
    if tab is None or st.f_old is None or not rows:
        return rows
    t_new, out = float(solver.t), []
    for t, y, var, kind in rows:
        h = t - st.t_old
        if h <= 0.0 or t >= t_new:
            y_rk = fld.full(st.y_old if h <= 0.0 else solver.y)
        else:
            y_rk = fld.full(rk_state(fld.fun, tab, st.t_old, st.y_old, st.f_old, h))
        keep_dense = problem.stick and y_rk[VAR_V] < 0.0 <= y[VAR_V]
        out.append((t, y if keep_dense else y_rk, var, kind))
    return out


def _event_end(fld: SlidingField, solver, st: _Step, rows: list[Row]) -> float | None:
    """The end of the bracket of the step's event, or None when it has none.

    The located minimum of v when it is at or below 0 (a grazing contact, or a
    dip before the step end), else the step end when the event function is ``<= 0`` there.
    """
    if not fld.events:
        return None
    for t, y, var, kind in rows:
        if var == VAR_V and kind == EXT_MIN and y[VAR_V] <= 0.0:
            return t
    return float(solver.t) if st.v_new <= 0.0 else None


def _rk_event(fld: SlidingField, solver, st: _Step, t_hi: float) -> tuple[float, np.ndarray] | None:
    """``(t_e, y_e)``: the zero of the event function in ``[t_old, t_hi]`` on one step of the solver's explicit
    Runge-Kutta method from the step start (:func:`~granfric.simulation.dense_extrema.rk_state`); None for a
    solver without a Butcher tableau, or where that step has no zero before ``t_hi``."""
    tab, f_old = rk_tableau(solver), st.f_old
    if tab is None or f_old is None:
        return None

    def state(tt: float) -> np.ndarray:
        """The solver variables at ``tt``: one step of the method from the step start."""
        return rk_state(fld.fun, tab, st.t_old, st.y_old, f_old, tt - st.t_old)

    if fld.event(state(t_hi)) > 0.0:
        return None
    te = locate_stick(lambda tt: fld.event(state(tt)), st.t_old, t_hi, st.v_old)
    return te, fld.full(state(te))


def _stick_event(fld: SlidingField, solver, dense: _Dense, st: _Step, t_hi: float) -> Event:
    """The first zero of the event function in ``[t_old, t_hi]`` (``<= 0`` at
    ``t_hi`` on the dense output), located on one step of the method from the step start where the solver is an
    explicit Runge-Kutta method (:func:`_rk_event`: its state at the event is as accurate as the step's ends, the
    dense output's is not), else on the dense output."""
    sol, h = dense(), float(solver.t) - st.t_old
    te = locate_stick(lambda tt: fld.event(sol(tt)), st.t_old, t_hi, st.v_old)
    if te == st.t_old and st.v_old <= 0.0:
        return Event(te, fld.full(st.y_old), True, h)
    refined = _rk_event(fld, solver, st, t_hi)
    if refined is not None:
        return Event(refined[0], refined[1], False, h)
    return Event(te, fld.full(sol(te)), False, h)


def _finish_step(problem: Problem, fld: SlidingField, solver, run: RunState, rec: Recorder, st: _Step):
    """Extrema, event (returned, or None) and output of the step just accepted."""
    dense = _Dense(solver, run)
    rows = _step_extrema(fld, solver, dense, st)
    t_hi = _event_end(fld, solver, st, rows)
    event = None if t_hi is None else _stick_event(fld, solver, dense, st, t_hi)
    t1 = float(solver.t) if event is None else event[0]
    run.extrema.extend(_rk_rows(problem, fld, solver, st, [r for r in rows if event is None or r[0] < t1]))
    if rec.pending(t1):
        rec.upto(t1, _dense_state(fld, dense()), stuck=fld.stuck)
    if event is None:
        rec.point(float(solver.t), fld.full(solver.y), fld.stuck)
    return event


def _check_cannot_stick(problem: Problem, fld: SlidingField, solver, msg: str | None) -> None:
    """:class:`CannotStickError` where the solver failed on a model that cannot stick with v below
    :data:`CREEP_RATIO` of the largest drive velocity: the approach to ``v = 0``, where ``F(v, q)`` diverges."""
    if problem.can_stick or fld.stuck:
        return
    v = float(solver.y[VAR_V])
    if math.isfinite(v) and v < CREEP_RATIO * float(np.max(np.abs(problem.seg_V))):
        raise CannotStickError(_cannot_stick_text(problem.model, float(solver.t), f"v fell to {v:.6g} m/s, where "
                                                  f"the solver failed ({msg})"))


def _steps(problem: Problem, setup: SolverSetup, fld: SlidingField, solver, run: RunState, rec: Recorder):
    """Step ``solver`` to its bound, an event (returned) or a stop (``run.status``)."""
    v_old, r_old = fld.event(fld.reduce(run.y)), setup.rates(fld, solver)
    if v_old <= 0.0:
        # a restart from v = 0: the tie rule found a non-negative rate of v there, a negative one is round-off
        r_old[VAR_V] = max(float(r_old[VAR_V]), 0.0)
    while solver.status == "running":
        t_old, y_old = solver.t, solver.y.copy()
        f_old = np.array(solver.f, dtype=float) if setup.keeps_rate else None
        with np.errstate(invalid="ignore", over="ignore", divide="ignore"):
            msg = solver.step()  # rejected trial stages may overflow; accepted states are checked
        if solver.status == "failed":
            _check_cannot_stick(problem, fld, solver, msg)
            run.stop(ST_SOLVER_FAILED, status_message(ST_SOLVER_FAILED, t=solver.t, method=setup.name, detail=msg))
            return None
        run.n_steps += 1
        v_new = _checked_event(problem, fld, solver, t_old, y_old, setup.name)
        r_new = setup.rates(fld, solver)
        event = _finish_step(problem, fld, solver, run, rec, _Step(t_old, y_old, f_old, v_old, v_new, r_old, r_new))
        if event is not None:
            return event
        v_old, r_old = v_new, r_new
        if run.n_steps >= problem.max_steps and solver.status == "running":
            run.stop(ST_MAXSTEPS, status_message(ST_MAXSTEPS, t=solver.t, max_steps=problem.max_steps))
            return None
    return None


def _stick_or_slide(problem: Problem, run: RunState, rec: Recorder, V: float, event: Event) -> None:
    """Apply the tie rule at a located ``v = 0``: stick (a transition) or slide on from ``v = 0``."""
    te, ye, at_step_start, _ = event
    if not problem.can_stick:
        raise CannotStickError(_cannot_stick_text(problem.model, te, "the slider velocity reached 0"))
    residual = ye[1]
    ye[1] = 0.0
    run.t, run.y = te, ye
    if keeps_sliding(problem, ye, at_step_start):
        return
    run.phase = STUCK
    run.transitions.append(Transition(te, "stick", float(residual)))
    rec.point(te, ye.copy(), True)


def advance(problem: Problem, setup: SolverSetup, fld: SlidingField, run: RunState, rec: Recorder,
            t_bound: float, first_step: float | None = None) -> Event | None:
    """Integrate the phase of the field ``fld`` from ``run.t`` to ``t_bound`` or to its first event.

    Updates ``run`` (counts, status; time and state unless there is an event) and ``rec``.
    ``first_step`` (s) is the solver's first step (None: its own choice).

    Returns
    -------
    Event or None
    """
    solver = setup.new(fld, run.t, fld.reduce(run.y), t_bound, first_step)
    n_dense_0 = run.n_dense
    event = _steps(problem, setup, fld, solver, run, rec)
    run.n_attempts += setup.attempts(solver.nfev, run.n_dense - n_dense_0)
    if event is None or run.status != ST_OK:
        run.t, run.y = solver.t, fld.full(solver.y)
        return None
    return event


def slide(problem: Problem, setup: SolverSetup, run: RunState, rec: Recorder, V: float, t_bound: float) -> None:
    """Integrate the sliding phase from ``run.t`` to ``t_bound`` or to the first stick event.

    Updates ``run`` (time, state, phase, transitions, counts, status) and ``rec``.

    Parameters
    ----------
    problem : Problem
    setup : SolverSetup
    run : RunState
        In the sliding phase.
    rec : Recorder
    V : float
        Drive velocity of the phase (m/s).
    t_bound : float
        Next drive boundary (s).
    """
    fld = SlidingField(problem, V, run)
    event = advance(problem, setup, fld, run, rec, t_bound)
    for _ in range(RESTART_TRIES):
        if event is None or not _restart_too_long(problem, event):
            break
        event = advance(problem, setup, fld, run, rec, t_bound, RESTART_SHRINK * event.h)
    if event is not None:
        _stick_or_slide(problem, run, rec, V, event)


def _restart_too_long(problem: Problem, event: Event) -> bool:
    """The first step of a phase restarted from ``v = 0`` where the tie rule slid on (``k s - F(0, q) >= 0``)
    took v below 0 from its start: the step did not resolve the slip that the sign of ``k s - F(0, q)`` starts
    (it is retaken shorter, :data:`RESTART_SHRINK`)."""
    return event.at_step_start and problem.can_stick and keeps_sliding(problem, event.y, at_step_start=False)
