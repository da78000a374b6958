"""Direct integration of a spring-slider model with a real stick phase: :func:`simulate`, for every model.

State ``y = (s, v, q...)`` in SI, with ``s = X(t) - x`` the spring stretch
(``X`` the drive position, ``X(0) = 0``), ``v`` the slider velocity and ``q``
the model's state variables (the paper's model ``lzh``: the dilatancy ``z``).

Routes (:func:`simulate`, one dispatch on the model file)
--------------------------------------------------------
every model file (the paper's ``lzh`` and ``lzh-coupled`` too), the engine's methods
    the compiled engine and its one hybrid driver (:func:`~granfric.simulation.engine_run.run_engine`:
    the phases, the range check), with the methods of :data:`~granfric.simulation.methods.ENGINE_METHODS`
    (``"rk4"`` with its step from the compiled Jacobian, :func:`~granfric.simulation.engine_run.rk4_step`),
    with or without events; with ``inertia=False`` (or ``m = 0``) the quasi-static system, on the model's
    reduction :func:`granfric.model.quasistatic.quasistatic` (its v from the derivative of the force balance),
    with its events, v kept on the force balance after each step where sympy solves it for v (lzh: the
    samples of dry, 4 s, dp8, rodas4 and radau5 at rtol 1e-6 to 1e-10, on it to 7e-15).
every model file, scipy's methods (``"rk45"``, ``"dop853"``, ``"radau"``, ``"bdf"``)
    scipy's solvers on the model's compiled functions in ``(s, v, q...)``
    (:func:`_run_scipy`, :mod:`granfric.simulation.scipy_driver`; without inertia
    those of the reduction :func:`granfric.model.quasistatic.quasistatic`): the
    independent second integrator of every model, with or without events (not
    quasi-static without), a hold as on the engine.  The phases at rest: the
    exact flow where the field at rest is affine (the paper's model), scipy's
    solver on it otherwise (:mod:`granfric.simulation.stuck`,
    ``stats["rest_phase"]``).

With ``stick=False`` there are no events: the sliding equations are
integrated as they are and v may become negative (a mathematical
continuation, useful near the fixed point, not physics).  On the engine a
hold then stops the drive with the slider sliding on (the sliding field with
V = 0), and a model whose friction is not finite at v <= 0 (rate-and-state,
``log(v)``) stops with an :class:`IntegrationError` naming the time where its
field stops being finite.

Method choice (``method="auto"``): one rule for every model,
:func:`~granfric.simulation.engine_run.auto_choice` (written in the module docstring of
:mod:`granfric.simulation.engine_run`: the stiffness ratio and the oscillations of the spectrum at steady
sliding pick ``"dp8"``, ``"rodas4"`` or ``"radau5"``).

Invariants (tested): with ``stick=True``, v >= 0 while sliding; with A = 0, 0 <= z <= z_m.
"""
from __future__ import annotations

import dataclasses
import math
import time

import numpy as np

from granfric.model.params import ParameterError
from granfric.model.spec import ModelParams
from granfric.simulation.batch import BatchSummary, default_rk4_step, simulate_batch
from granfric.simulation.between import known_states
from granfric.simulation.contract import Problem, RunSpec, Trajectory
from granfric.simulation.drive import Drive
from granfric.simulation.engine_run import PERTURBATION, range_warnings, run_engine, state_units
from granfric.simulation.methods import (
    ENGINE_METHODS,
    METHODS,
    SCIPY_METHODS,
    STIFF_RATIO,
    check_method,
    implementation,
)
from granfric.simulation.result import Event, IntegrationError, SimResult
from granfric.simulation.scipy_driver import model_problem
from granfric.simulation.state import fixed_point_state

__all__ = [
    "METHODS",
    "STIFF_RATIO",
    "BatchSummary",
    "Drive",
    "IntegrationError",
    "SimResult",
    "default_rk4_step",
    "fixed_point_state",
    "simulate",
    "simulate_batch",
]

#: accepted values of ``on_range``
ON_RANGE = ("raise", "warn")



# --------------------------------------------------------------------------- validation
def _check_run(params, t_end, method, rtol, max_steps, dt, on_range) -> tuple[float, float | None]:
    """Check the scalar arguments of :func:`simulate` (in this order); return ``t_end`` and ``dt`` as floats."""
    if not isinstance(params, ModelParams):
        raise ParameterError(f"params must be the ModelParams of a model (granfric.preset, Model.values), "
                             f"got {type(params).__name__}")
    try:
        t_end = float(t_end)
    except (TypeError, ValueError):
        raise ParameterError(f"t_end must be a number of seconds, got {t_end!r}") from None
    if not (math.isfinite(t_end) and t_end > 0):
        raise ParameterError(f"t_end = {t_end!r} s: the duration must be finite and > 0")
    check_method(method)
    if on_range is not None and on_range not in ON_RANGE:
        raise ParameterError(f"on_range = {on_range!r}; valid values: {', '.join(ON_RANGE)}")
    if not (isinstance(rtol, (int, float)) and 1e-15 <= rtol < 1):
        raise ParameterError(f"rtol = {rtol!r}: need 1e-15 <= rtol < 1")
    if not (isinstance(max_steps, (int, np.integer)) and max_steps > 0):
        raise ParameterError(f"max_steps = {max_steps!r}: need a positive integer")
    if dt is not None:
        dt = float(dt)
        if not (math.isfinite(dt) and dt > 0):
            raise ParameterError(f"dt = {dt!r} s: need a finite step > 0")
    return t_end, dt


def _check_drive(params: ModelParams, drive, inertia) -> tuple[Drive, bool]:
    """The drive (default: constant ``params.V``) and the inertia flag (default ``m > 0``), checked."""
    if drive is None:
        drive = Drive()
    elif not isinstance(drive, Drive):
        raise ParameterError(f"drive must be a granfric Drive or None, got {type(drive).__name__}")
    inertia = params["m"] > 0 if inertia is None else bool(inertia)
    if inertia and params["m"] == 0:
        raise ParameterError("inertia=True needs a slider mass m > 0 (m = 0 is the quasi-static model)")
    return drive, inertia


def _output_times(t_eval, n_out, t_end: float) -> np.ndarray | None:
    """Requested output times: ``t_eval`` checked, or ``n_out`` equally spaced ones, or None (every step)."""
    if t_eval is not None:
        t_eval = np.asarray(t_eval, dtype=float).ravel()
        if t_eval.size == 0 or not np.all(np.isfinite(t_eval)) or np.any(np.diff(t_eval) <= 0) \
                or t_eval[0] < 0 or t_eval[-1] > t_end:
            raise ParameterError("t_eval must be a non-empty, strictly increasing array of times in [0, t_end]")
        return t_eval
    if n_out is not None:
        if not (isinstance(n_out, (int, np.integer)) and n_out >= 2):
            raise ParameterError(f"n_out = {n_out!r}: need an integer >= 2")
        return np.linspace(0.0, t_end, int(n_out))
    return None


def _hybrid_result(problem: Problem, drive: Drive, method: str, choice: dict, traj: Trajectory,
                   t_wall: float) -> SimResult:
    """The :class:`SimResult` of a :class:`~granfric.simulation.contract.HybridMethod`'s run (scipy's solvers),
    with its statistics and event residuals."""
    p = problem.params
    stats: dict = {"method": method, "inertia": problem.inertia, "stick": problem.stick,
                   "stress_coupled": problem.coupled,
                   "drive_segments": tuple(zip(problem.seg_t.tolist(), problem.seg_V.tolist())),
                   "hold_from": drive.hold_from, **choice, **traj.stats}
    stats["n_events"] = len(traj.transitions)
    res = [tr.residual for tr in traj.transitions if tr.kind == "stick"]
    rel = [tr.residual for tr in traj.transitions if tr.kind == "slip"]
    stats["event_residual_v_max"] = float(np.max(np.abs(res))) if res else 0.0
    stats["event_residual_g_max"] = float(np.max(np.abs(rel))) if rel else 0.0
    stats["wall_time"] = time.perf_counter() - t_wall
    events = tuple(Event(float(tr.t), tr.kind, float(tr.residual)) for tr in traj.transitions)
    return SimResult(t=traj.t, y=traj.y, names=("s", "v", *p.model.state), units=state_units(p.model),
                     stuck=traj.stuck, events=events, stats=stats, status=traj.message, params=p,
                     status_code=traj.status, extrema=traj.extrema, drive=drive)


def _checked_result(problem: Problem, drive: Drive, name: str, choice: dict, traj: Trajectory, rtol: float | None,
                    partial: bool, on_range: str, t_wall: float) -> SimResult:
    """The :class:`SimResult` of ``traj``: :class:`IntegrationError` if it stopped early (unless ``partial``),
    then the range check of its samples and extrema (``rtol`` None: a fixed step)."""
    res = _hybrid_result(problem, drive, name, choice, traj, t_wall)
    if not res.complete and not partial:
        raise IntegrationError(f"{name}: {res.status}; t_end = {problem.t_end:.6g} s not reached "
                               "(pass partial=True to get the partial result)")
    tk, yk = known_states(res)
    found = range_warnings(problem.params, rtol, tk, yk, on_range)
    return dataclasses.replace(res, warnings=found) if found else res


def _run_scipy(params: ModelParams, t_end: float, *, y0, perturbation: float, drive: Drive, inertia: bool,
               stick: bool, method: str, spec: RunSpec, t_eval, max_steps: int, partial: bool, on_range: str,
               t_wall: float) -> SimResult:
    """One run of :func:`simulate` of any model with a scipy method on the model's compiled functions."""
    problem = model_problem(params, t_end, y0=y0, perturbation=perturbation, drive=drive, stick=stick,
                            t_eval=t_eval, max_steps=max_steps, rtol=spec.rtol, inertia=inertia)
    traj = implementation(method).run(problem, spec)
    return _checked_result(problem, drive, method, {}, traj, spec.rtol, partial, on_range, t_wall)


# --------------------------------------------------------------------------- entry point
def simulate(params: ModelParams, t_end: float, *, y0=None, perturbation: float = PERTURBATION,
             drive: Drive | None = None, inertia: bool | None = None, stick: bool = True, method: str = "auto",
             dt: float | None = None, rtol: float = 1e-8, atol=None, max_step: float = math.inf,
             max_steps: int = 10_000_000, n_out: int | None = None, t_eval=None, check_stability: bool = True,
             partial: bool = False, on_range: str | None = None) -> SimResult:
    """Integrate the hybrid stick-slip system of ``params.model`` from t = 0 to ``t_end``.

    Parameters
    ----------
    params : ModelParams
        The values of a model (SI): ``granfric.preset("dry")`` (the paper's model ``lzh``, or
        ``lzh-coupled`` when ``A != 0``), ``load_model(name).values(...)``.
    t_end : float
        Duration (s), finite and > 0.
    y0 : array_like ``(s, v, q...)``, "rest" or "steady", optional
        Initial state (SI).  "rest": ``s = v = 0``, each state variable at the lower bound of its range
        (the paper's ``(0, 0, 0)``); "steady": steady sliding with ``s`` scaled by ``1 + perturbation``.
        Default "rest" for a model that can stick, else "steady".  Quasi-static runs take v from the force
        balance (``(s, z)`` is also accepted).
    perturbation : float
        Relative perturbation of the spring stretch of ``y0="steady"``.
    drive : Drive, optional
        Drive protocol (velocity steps, a hold); default constant ``params["V"]``.
    inertia : bool, optional
        None: ``m > 0``.  False: the quasi-static system (m = 0, v from the force balance ``k s = F(v, q)``;
        Eq. 2 with m = 0 for the paper's model), for every model.
    stick : bool
        Hybrid stick phase on (default).  False: no events, v may go negative (with inertia; module docstring).
    method : {"auto", "dp8", "rodas4", "radau5", "rk4", "rk45", "dop853", "radau", "bdf"}
        See :data:`METHODS` and the routes and the auto rule in the module docstring: the engine's
        (``"rk4"`` among them) and scipy's (``"rk45"``, ``"dop853"``, ``"radau"``, ``"bdf"``: scipy's solvers on
        the model's compiled functions), for every model.
    dt : float, optional
        RK4 step (s); default the rule of :func:`~granfric.simulation.stiffness.rk4_default_step` on the
        compiled Jacobian's eigenvalues at steady sliding, at ``y0`` and at rest sliding at V
        (:func:`~granfric.simulation.engine_run.rk4_step`; from steady sliding :func:`default_rk4_step`).
        Ignored by other methods.
    rtol, atol : float
        Adaptive methods' tolerances, recorded in ``stats``; atol (scalar or per column) default
        ``rtol`` times the scales of the columns
        (:func:`~granfric.simulation.engine_run.default_atol`; lzh: ``(max(|s_c|, F_0/k), V, z_m)``).
    max_step : float
        Largest step (s) of the engine's steppers and of scipy's solvers.
    max_steps : int
        Step budget; when exhausted the run stops (see ``partial``).
    n_out : int, optional
        ``n_out`` equally spaced samples on [0, t_end] (both ends included).
    t_eval : array_like, optional
        Sorted output times in [0, t_end] (overrides n_out).  Without either: every
        step plus every transition; an rk4 run of more than
        :data:`~granfric.simulation.engine_run.RK4_MAX_SAMPLES` steps is sampled at that many equally spaced
        times instead (its transitions, with their states, are in ``events``).
    check_stability : bool
        rk4 with a given ``dt``: refuse a step outside the RK4 stability region of that spectrum
        (:func:`~granfric.simulation.engine_run.rk4_step`: a :class:`ParameterError` naming ``dt`` and its
        bound).
    partial : bool
        Return the partial result of a run that stopped before ``t_end`` (``max_steps``, chattering, a
        scipy solver failure; its ``status`` says why) instead of raising :class:`IntegrationError`.
    on_range : {"raise", "warn"}, optional
        A state outside the model's physical range (``model.ranges``; lzh: ``0 <= z <= z_m``) raises
        :class:`IntegrationError` naming the variable, the bound, the time and the likely cause;
        ``"warn"`` issues a :class:`~granfric.simulation.domain.RangeWarning` instead and records it in
        ``SimResult.warnings``.  Default ``"raise"`` with ``stick=True``, ``"warn"`` with ``stick=False``.

    Returns
    -------
    SimResult

    Raises
    ------
    ParameterError
        Bad arguments (names the argument and the allowed range), an rk4 step outside the stability region.
    IntegrationError
        Non-finite state or a collapsed step (time, state, likely cause), a run that
        stopped before ``t_end`` (unless ``partial``), a state outside the model's range (unless
        ``on_range="warn"``); :class:`~granfric.simulation.engine_run.CannotStickError` where v reaches 0
        in a model that cannot stick.
    """
    t_wall = time.perf_counter()
    t_end, dt = _check_run(params, t_end, method, rtol, max_steps, dt, on_range)
    drive, inertia = _check_drive(params, drive, inertia)
    t_eval = _output_times(t_eval, n_out, t_end)
    on_range = on_range or ("raise" if stick else "warn")
    if method not in ENGINE_METHODS and method not in SCIPY_METHODS:
        raise ParameterError(f"method {method!r}: model {params.model.name!r} runs on the compiled engine, with the "
                             f"methods {', '.join(ENGINE_METHODS)}, or with scipy's {', '.join(SCIPY_METHODS)}")
    if not stick and not inertia:
        raise ParameterError(f"stick=False with inertia=False (m = {params['m']!r} kg): the quasi-static system of "
                             f"model {params.model.name!r} runs with its events (stick=True); the continuation "
                             "without events is of the system with inertia")
    if method in SCIPY_METHODS:
        spec = RunSpec(rtol=float(rtol), atol=atol, max_step=float(max_step))
        return _run_scipy(params, t_end, y0=y0, perturbation=float(perturbation), drive=drive, inertia=inertia,
                          stick=bool(stick), method=method, spec=spec, t_eval=t_eval, max_steps=int(max_steps),
                          partial=bool(partial), on_range=on_range, t_wall=t_wall)
    return run_engine(params, t_end, y0=y0, perturbation=float(perturbation), drive=drive, method=method,
                      rtol=float(rtol), atol=atol, grid=t_eval, max_step=max_step, max_steps=int(max_steps),
                      partial=bool(partial), on_range=on_range, t_wall=t_wall, inertia=inertia, stick=bool(stick),
                      dt=dt, check_stability=bool(check_stability))
