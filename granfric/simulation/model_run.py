"""Direct integration of any :class:`~granfric.model.spec.Model`, with a stick phase where the model can stick.

:func:`simulate_model` integrates ``y = (s, v, q...)`` (spring stretch, slider
velocity, the model's state variables) from t = 0 to ``t_end`` with a scipy
``OdeSolver`` on the field generated from ``model.field(True)``
(:mod:`granfric.simulation.model_field`), phase by phase:

sliding
    ``ds/dt = V - v``, ``m dv/dt = k s - F(v, q)``, ``dq/dt = G(v, q, s)``,
    until v reaches 0 (a step ending with ``v <= 0``; the time is located on
    the step's dense output with ``brentq``).
at v = 0, a model that can stick (``F(0, q)`` finite)
    tie rule: the slider sticks iff ``g = k s - F(0, q) < 0`` (the acceleration
    ``g/m`` at v = 0 is negative), or when the event is the start of a sliding
    phase (it would slide back into it); else it slides on.
stuck
    ``ds/dt = V``, ``v = 0``, ``dq/dt = G(0, q, s)``, integrated with the same
    solver, until the release ``g = 0`` (increasing; located the same way):
    the spring beats static friction, and the slider slides again.
at v = 0, a model that cannot stick (``F(0, q)`` not finite)
    :class:`CannotStickError`, naming the time.

Initial state: by default steady sliding (:func:`~granfric.analysis.model_stability.steady_values`)
with the spring stretch scaled by ``1 + perturbation`` (``1e-3``): the
spring pulls slightly harder than steady friction and the run shows how a
small disturbance of steady sliding evolves.

Range check: a state variable leaving its ``model.ranges`` by more than
``max(RANGE_TOL_MIN, RANGE_TOL_RTOLS rtol)`` of the range's width
(:mod:`granfric.simulation.domain`) at the end of a step raises
:class:`IntegrationError` naming the variable, the bound and the time.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from scipy import integrate as si
from scipy.optimize import brentq

from granfric.analysis.model_stability import steady_values
from granfric.model.params import ParameterError
from granfric.model.spec import Model, ModelParams
from granfric.simulation.domain import RANGE_TOL_MIN, RANGE_TOL_RTOLS
from granfric.simulation.model_field import ModelField, model_field, state_bounds, state_units
from granfric.simulation.result import IntegrationError

__all__ = ["CannotStickError", "ModelEvent", "ModelRun", "default_atol", "simulate_model"]

#: scipy solvers by lower-case name
SOLVERS = {"rk45": "RK45", "dop853": "DOP853", "radau": "Radau", "bdf": "BDF", "rk23": "RK23", "lsoda": "LSODA"}
#: solvers given the Jacobian
_IMPLICIT = {"Radau", "BDF", "LSODA"}
#: default relative perturbation of the spring stretch of steady sliding at t = 0
PERTURBATION = 1e-3
#: events located to this many machine epsilons relative to the time
_EVENT_XTOL_EPS = 4.0
#: consecutive phases of zero length after which the run is stopped (the tie rule chatters)
MAX_ZERO_PHASES = 4


class CannotStickError(IntegrationError):
    """The slider velocity reached 0 in a model whose static friction ``F(0, q)`` is not finite."""


@dataclass(frozen=True)
class ModelEvent:
    """A transition of the hybrid run.

    Attributes
    ----------
    t : float
        Time (s).
    kind : str
        ``"stick"`` (v reached 0 and the slider stops) or ``"slip"`` (release).
    residual : float
        Stick: the velocity at the located time before it is set to 0 (m/s).
        Slip: ``k s - F(0, q)`` at the located time (N).
    y : ndarray
        The state ``(s, v, q...)`` from which the next phase starts.
    """

    t: float
    kind: str
    residual: float
    y: np.ndarray


@dataclass(frozen=True, eq=False)
class ModelRun:
    """A run of :func:`simulate_model` (SI units).

    Attributes
    ----------
    t : ndarray
        Sample times (s): every accepted step and every event, or the ``n_out`` requested times.
    y : ndarray, shape (len(t), 2 + len(model.state))
        The state at ``t``, columns ``names``.
    names, units : tuple of str
        ``("s", "v", *model.state)`` and their units (``"?"``: the model file states none).
    stuck : ndarray of bool
        True where the slider is at rest at that sample.
    events : tuple of ModelEvent
    can_stick : bool
        ``model.can_stick``.
    n_steps, n_rhs, n_jac : int
        Accepted solver steps, field evaluations (sliding and stuck), Jacobian evaluations.
    method : str
        The scipy solver.
    rtol : float
    atol : ndarray
        Per column.
    model : Model
    params : ModelParams
    """

    t: np.ndarray
    y: np.ndarray
    names: tuple[str, ...]
    units: tuple[str, ...]
    stuck: np.ndarray
    events: tuple[ModelEvent, ...]
    can_stick: bool
    n_steps: int
    n_rhs: int
    n_jac: int
    method: str
    rtol: float
    atol: np.ndarray
    model: Model
    params: ModelParams

    def column(self, name: str) -> np.ndarray:
        """The samples of the variable ``name`` (``"s"``, ``"v"`` or a state variable)."""
        if name not in self.names:
            raise KeyError(f"no variable {name!r}; the run has {', '.join(self.names)}")
        return self.y[:, self.names.index(name)]

    def event_times(self, kind: str) -> np.ndarray:
        """Times (s) of the events of ``kind`` (``"stick"`` or ``"slip"``)."""
        return np.array([e.t for e in self.events if e.kind == kind])


# --------------------------------------------------------------------------- setup
def _solver_class(method: str):
    name = SOLVERS.get(str(method).lower())
    if name is None:
        raise ParameterError(f"method = {method!r}; valid methods: {', '.join(SOLVERS.values())}")
    return getattr(si, name)


def default_atol(model: Model, p: ModelParams, y_ss: np.ndarray, rtol: float) -> np.ndarray:
    """``rtol`` times a scale per column: ``|s|`` and ``|q|`` of steady sliding, ``V`` for v.

    A state variable with a finite range uses the range's width instead
    (lzh: ``z_m``); a zero scale falls back to 1 in the variable's unit.
    """
    scale = np.abs(np.asarray(y_ss, dtype=float)).copy()
    scale[1] = p["V"]
    for name, (lo, hi) in state_bounds(model, p).items():
        if math.isfinite(lo) and math.isfinite(hi) and hi > lo:
            scale[2 + model.state.index(name)] = hi - lo
    scale[~(np.isfinite(scale) & (scale > 0))] = 1.0
    return rtol * scale


def _check_args(t_end, rtol, n_out, max_step) -> float:
    t_end = float(t_end)
    if not (math.isfinite(t_end) and t_end > 0):
        raise ParameterError(f"t_end = {t_end!r} s: the duration must be finite and > 0")
    if not (isinstance(rtol, (int, float)) and 0 < rtol < 1):
        raise ParameterError(f"rtol = {rtol!r}: need 0 < rtol < 1")
    if n_out is not None and not (isinstance(n_out, (int, np.integer)) and n_out >= 2):
        raise ParameterError(f"n_out = {n_out!r}: need an integer >= 2")
    if not (float(max_step) > 0):
        raise ParameterError(f"max_step = {max_step!r} s: need > 0")
    return t_end


def _initial_state(model: Model, p: ModelParams, y0, perturbation: float) -> tuple[np.ndarray, np.ndarray]:
    """``(y0, y_ss)``: the checked initial state (default: steady sliding, s scaled) and steady sliding."""
    y_ss, _route = steady_values(model, p)
    n = 2 + len(model.state)
    if y0 is None:
        y = np.array(y_ss, dtype=float)
        y[0] *= 1.0 + float(perturbation)
        return y, y_ss
    y = np.array(y0, dtype=float).ravel()
    names = ("s", "v", *model.state)
    if y.size != n or not np.all(np.isfinite(y)):
        raise ParameterError(f"y0 must be {n} finite values ({', '.join(names)}), got {y0!r}")
    if y[1] < 0 or (y[1] == 0 and not model.can_stick):
        need = ">= 0" if model.can_stick else "> 0 (the model cannot stick)"
        raise ParameterError(f"y0 v = {y[1]!r} m/s: need v {need}")
    return y, y_ss


# --------------------------------------------------------------------------- bookkeeping
@dataclass
class _Run:
    """The mutable state of a run: samples, events, counts, range bounds."""

    fld: ModelField
    cls: type
    rtol: float
    atol: np.ndarray
    max_step: float
    grid: np.ndarray | None
    bounds: list[tuple[int, str, float, float, float]]
    units: tuple[str, ...]
    t: list = field(default_factory=list)
    y: list = field(default_factory=list)
    stuck: list = field(default_factory=list)
    events: list = field(default_factory=list)
    n_steps: int = 0
    i_grid: int = 0

    def sample(self, t: float, y: np.ndarray, stuck: bool) -> None:
        self.t.append(t)
        self.y.append(np.array(y, dtype=float))
        self.stuck.append(stuck)

    def record(self, t_old: float, t_new: float, y_new: np.ndarray, dense, stuck: bool, end: bool) -> None:
        """Samples of the interval ``(t_old, t_new]``: its end (every-step output) or the grid points in it."""
        if self.grid is None:
            if end:                    # an event's own sample is taken by the transition
                self.sample(t_new, y_new, stuck)
            return
        g = self.grid
        while self.i_grid < g.size and g[self.i_grid] <= t_new and (g[self.i_grid] < t_new or end or
                                                                    self.i_grid == g.size - 1):
            tq = g[self.i_grid]
            self.sample(tq, y_new if tq == t_new else dense()(tq), stuck)
            self.i_grid += 1


def _range_bounds(model: Model, p: ModelParams, rtol: float) -> list[tuple[int, str, float, float, float]]:
    """``(column, name, lo, hi, tol)`` of each state variable with a stated range."""
    out = []
    for name, (lo, hi) in state_bounds(model, p).items():
        width = hi - lo if math.isfinite(hi - lo) else max(abs(b) for b in (lo, hi) if math.isfinite(b))
        tol = max(RANGE_TOL_MIN, RANGE_TOL_RTOLS * rtol) * (width or 1.0)
        out.append((2 + model.state.index(name), name, lo, hi, tol))
    return out


def _check_range(run: _Run, t_old: float, y_old: np.ndarray, t_new: float, y_new: np.ndarray) -> None:
    """:class:`IntegrationError` if a state variable at the step end is outside its range by more than tol."""
    for col, name, lo, hi, tol in run.bounds:
        val = y_new[col]
        if lo - tol <= val <= hi + tol:
            continue
        below = val < lo
        bound = lo if below else hi
        prev = y_old[col]
        tc = t_new if val == prev else t_old + (bound - prev) / (val - prev) * (t_new - t_old)
        unit = run.units[col]
        raise IntegrationError(
            f"{name} left the model's physical range: it crosses the {'lower' if below else 'upper'} bound "
            f"{bound:.6g} {unit} at t = {tc:.6g} s and reaches {val:.6g} {unit} at t = {t_new:.6g} s; "
            f"likely cause: the model's evolution of {name} leaves its stated range for these parameters "
            "and this initial state")


# --------------------------------------------------------------------------- one phase
def _locate(event, sol, t_old: float, t_new: float) -> float:
    """The root of ``event(t, sol(t))`` in ``[t_old, t_new]`` (``brentq``, to a few ulps of t)."""
    eps = float(np.finfo(float).eps)
    return brentq(lambda tt: event(tt, sol(tt)), t_old, t_new, xtol=_EVENT_XTOL_EPS * eps * max(abs(t_new), 1e-300),
                  rtol=_EVENT_XTOL_EPS * eps, maxiter=200)


def _solver(run: _Run, fun, t0: float, y0: np.ndarray, t_end: float):
    extra = {"jac": run.fld.jac} if run.cls.__name__ in _IMPLICIT else {}
    return run.cls(fun, t0, y0, t_end, rtol=run.rtol, atol=run.atol, max_step=run.max_step, **extra)


def _failure(run: _Run, t: float, y: np.ndarray, detail: str) -> IntegrationError:
    """The error of a solver that cannot go on at ``(t, y)``; says so when a model that cannot stick neared v = 0."""
    fld = run.fld
    state = ", ".join(f"{n} = {val:.6g} {u}" for n, val, u in zip(("s", "v", *fld.model.state), y, run.units))
    if not fld.model.can_stick and np.isfinite(y[1]) and y[1] < 1e-3 * fld.params["V"]:
        what = f"v fell to {y[1]:.6g} m/s, where the solver stopped ({detail})"
        return CannotStickError(_cannot_stick_text(fld.model, t, what))
    return IntegrationError(f"the solver stopped at t = {t:.6g} s ({state}): {detail}")


def _cannot_stick_text(model: Model, t: float, what: str) -> str:
    F0 = model.static_friction()
    return (f"t = {t:.6g} s: {what}; model {model.name!r} cannot stick: its static friction "
            f"F(0, {', '.join(model.state)}) = {F0} is not finite")


def _phase(run: _Run, stuck: bool, t0: float, y0: np.ndarray, t_end: float) -> tuple[float, np.ndarray, bool]:
    """Advance one sliding or stuck phase from ``(t0, y0)``; ``(t, y, hit)`` with ``hit`` True at an event.

    The event is ``v`` reaching 0 while sliding (a step ending with ``v <= 0``)
    and ``k s - F(0, q)`` reaching 0 while stuck (a step ending with it ``>= 0``).
    """
    fld = run.fld
    fun, event, sign = (fld.stuck_rhs, fld.release_event, -1.0) if stuck else (fld.rhs, fld.velocity_event, 1.0)
    solver = _solver(run, fun, t0, y0, t_end)
    g_old = sign * event(t0, y0)
    while solver.status == "running":
        t_old, y_old = solver.t, solver.y.copy()
        with np.errstate(invalid="ignore", over="ignore", divide="ignore"):
            message = solver.step()     # rejected trial stages may overflow; accepted states are checked
        if solver.status == "failed" or not np.all(np.isfinite(solver.y)):
            raise _failure(run, t_old, y_old, message or "the state became non-finite")
        run.n_steps += 1
        cache: list = []

        def dense(cache=cache, solver=solver):
            if not cache:
                cache.append(solver.dense_output())
            return cache[0]

        g_new = sign * event(solver.t, solver.y)
        if g_new <= 0.0:
            te = t_old if g_old <= 0.0 else _locate(event, dense(), t_old, solver.t)
            ye = y_old if te == t_old else dense()(te)
            run.record(t_old, te, ye, dense, stuck, end=False)
            return te, ye, True
        _check_range(run, t_old, y_old, solver.t, solver.y)
        run.record(t_old, solver.t, solver.y, dense, stuck, end=True)
        g_old = g_new
    return solver.t, solver.y.copy(), False


# --------------------------------------------------------------------------- the hybrid loop
def _at_rest_start(fld: ModelField, y: np.ndarray) -> bool:
    """A run starting at ``v = 0`` is stuck iff the spring does not beat static friction."""
    return fld.model.can_stick and y[1] == 0.0 and fld.excess(y) <= 0.0


def _transition(run: _Run, stuck: bool, t: float, y: np.ndarray, t_start: float) -> bool:
    """Apply the event ending a phase at ``(t, y)``; return whether the next phase is stuck."""
    fld = run.fld
    if stuck:
        run.events.append(ModelEvent(t, "slip", fld.excess(y), y.copy()))
        if run.grid is None:
            run.sample(t, y, False)
        return False
    if not fld.model.can_stick:
        raise CannotStickError(_cannot_stick_text(fld.model, t, "the slider velocity reached 0"))
    residual = float(y[1])
    y[1] = 0.0
    if fld.excess(y) >= 0.0 and t > t_start:
        return False                   # the spring beats static friction: slides on
    run.events.append(ModelEvent(t, "stick", residual, y.copy()))
    if run.grid is None:
        run.sample(t, y, True)
    return True


def _loop(run: _Run, y: np.ndarray, t_end: float) -> None:
    t, stuck = 0.0, _at_rest_start(run.fld, y)
    run.sample(0.0, y, stuck)
    if run.grid is not None:
        run.i_grid = 1
    zero_phases = 0
    while t < t_end:
        t_start = t
        t, y, hit = _phase(run, stuck, t, y, t_end)
        if not hit:
            break
        zero_phases = zero_phases + 1 if t == t_start else 0
        if zero_phases > MAX_ZERO_PHASES:
            raise IntegrationError(f"t = {t:.6g} s: the slider chatters between stick and slip "
                                   f"({MAX_ZERO_PHASES} phases of zero length in a row)")
        y = np.array(y, dtype=float)
        stuck = _transition(run, stuck, t, y, t_start)


def simulate_model(model: Model, p: ModelParams, t_end: float, *, y0=None, perturbation: float = PERTURBATION,
                   method: str = "DOP853", rtol: float = 1e-10, atol=None, n_out: int | None = None,
                   max_step: float = math.inf) -> ModelRun:
    """Integrate ``model`` at the values ``p`` from t = 0 to ``t_end`` (see the module docstring).

    Parameters
    ----------
    model : Model
    p : ModelParams
        ``model.values(...)``; needs ``m > 0`` (the run has inertia).
    t_end : float
        Duration (s).
    y0 : array_like, optional
        ``(s, v, q...)`` in SI; default steady sliding with ``s`` scaled by ``1 + perturbation``.
    perturbation : float
        Relative perturbation of the spring stretch of the default initial state.
    method : str
        A scipy solver: ``DOP853`` (default), ``RK45``, ``RK23``, ``Radau``, ``BDF``, ``LSODA`` (any case).
    rtol : float
    atol : float or array_like, optional
        Per column; default :func:`default_atol`.
    n_out : int, optional
        ``n_out`` equally spaced samples on ``[0, t_end]`` (from the dense output);
        default every accepted step plus every event.
    max_step : float
        Largest step of the solver (s).

    Returns
    -------
    ModelRun

    Raises
    ------
    ParameterError
        A bad argument (named).
    CannotStickError
        v reached 0 in a model that cannot stick (names the time).
    IntegrationError
        A state variable left its range, the solver failed, or the tie rule chatters (names the time).
    """
    if p.model.name != model.name:
        raise ParameterError(f"p holds values of model {p.model.name!r}, not of {model.name!r}")
    if p["m"] <= 0:
        raise ParameterError(f"m = {p['m']!r} kg: the run integrates the slider's inertia, need m > 0")
    t_end = _check_args(t_end, rtol, n_out, max_step)
    cls = _solver_class(method)
    y, y_ss = _initial_state(model, p, y0, perturbation)
    n = y.size
    tol = default_atol(model, p, y_ss, rtol) if atol is None else np.broadcast_to(
        np.asarray(atol, dtype=float), (n,)).copy()
    if not np.all(np.isfinite(tol) & (tol > 0)):
        raise ParameterError(f"atol = {atol!r}: need finite values > 0 (scalar or one per column)")
    fld = model_field(model, p)
    units = state_units(model)
    grid = None if n_out is None else np.linspace(0.0, t_end, int(n_out))
    run = _Run(fld, cls, float(rtol), tol, float(max_step), grid, _range_bounds(model, p, rtol), units)
    _check_range(run, 0.0, y, 0.0, y)
    _loop(run, y, t_end)
    return ModelRun(t=np.array(run.t), y=np.array(run.y).reshape(-1, n), names=("s", "v", *model.state),
                    units=units, stuck=np.array(run.stuck, dtype=bool), events=tuple(run.events),
                    can_stick=model.can_stick, n_steps=run.n_steps, n_rhs=fld.n_rhs, n_jac=fld.n_jac,
                    method=cls.__name__, rtol=float(rtol), atol=tol, model=model, params=p)
