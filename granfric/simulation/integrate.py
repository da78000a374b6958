"""Direct integration of a spring-slider model with a real stick phase: :func:`simulate`, for every model.

State ``y = (s, v, q...)`` in SI, with ``s = X(t) - x`` the spring stretch
(``X`` the drive position, ``X(0) = 0``), ``v`` the slider velocity and ``q``
the model's state variables (the paper's model ``lzh``: the dilatancy ``z``).

Routes (:func:`simulate`, one dispatch on the model file)
--------------------------------------------------------
every model file, the engine's methods (the paper's model files ``lzh`` and ``lzh-coupled`` with inertia too)
    the compiled engine and its one hybrid driver (:func:`~granfric.simulation.engine_run.run_engine`:
    the phases, the range check), with the methods of :data:`~granfric.simulation.methods.ENGINE_METHODS`
    (``"rk4"`` with its step from the compiled Jacobian, :func:`~granfric.simulation.engine_run.rk4_step`),
    with or without events; with ``inertia=False`` (or ``m = 0``) the quasi-static system, on the model's
    reduction :func:`granfric.model.quasistatic.quasistatic` (its v from the derivative of the force balance),
    with its events.  The paper's model against its generated kernels, the whole :func:`simulate` call
    timed, CPU time, best of 7, interleaved, on a shared machine (``benchmarks/bench_model_run.py`` times
    the engine's functions alone): f2 (dry, 20 s from rest) at rtol 1e-10 dp8 1.01, rodas4 0.78, auto
    (dp8) 0.96; at 1e-6 dp8 1.17, rodas4 1.19; f8 (wet, V = 0.2 um/s, k = 110 N/m, 8000 s) rodas4 0.99
    at 1e-10, 1.59 at 1e-6; rk4 at its default step 1.16 (f2, 361,700 steps).  ``"auto"`` picks radau5
    for f8 at rtol <= RADAU_RTOL, 2.6 of the kernels' rodas4 at 1e-10 (11641 steps against 13579, each
    2.3 times the cost: about 11 field evaluations, a Jacobian and two factorisations).
the paper's model files without inertia, the methods of :data:`ON_PAPER_KERNELS`
    the quasi-static runs (``inertia=False`` or ``m = 0``) run on the kernels generated from
    :data:`granfric.model.equations.LZH2000` (:func:`_run_kernels`), whose reduced system in ``(s, z)``
    takes v from the force balance in closed form at every evaluation.  The engine's quasi-static
    reduction keeps v as a state, so the balance holds to the integrator's accuracy only (dry, 4 s, dp8,
    rodas4 and radau5 at rtol 1e-6, 1e-8 and 1e-10: ``|v - v_qs|`` up to 30-90 rtol of ``max(v_qs, V)``),
    and its fixed-step RK4 at dt = 1e-3 s leaves the range of z at t = 1.62 s, where the kernels' RK4
    of the reduced system stays stable.
every model file, scipy's methods (``"rk45"``, ``"dop853"``, ``"radau"``, ``"bdf"``)
    scipy's solvers on the model's compiled functions in ``(s, v, q...)``
    (:func:`_run_scipy`, :mod:`granfric.simulation.scipy_driver`; without inertia
    those of the reduction :func:`granfric.model.quasistatic.quasistatic`): the
    independent second integrator of every model, with or without events (not
    quasi-static without), a hold as on the engine.  The phases at rest: the
    exact flow where the field at rest is affine (the paper's model), scipy's
    solver on it otherwise (:mod:`granfric.simulation.stuck`,
    ``stats["rest_phase"]``).

The paper's kernels (quasi-static runs), phase by phase:

sliding
    Eqs. (1)-(3), with the ``A k s / eta`` term of Eq. (7) iff ``A != 0``.
    With ``inertia=False`` (or ``m = 0``) the reduced 2-D system in (s, z)
    with v from the force balance ``k s = F(z, v)`` (Eq. 2).
stuck (``stick=True`` only)
    v = 0, ``ds/dt = V``, ``dz/dt = -(z - A k s)/eta`` in closed form, until
    ``k s > F(z, 0)`` (:mod:`granfric.simulation.kernels`).
held (``Drive(hold_from=...)``)
    the drive stops: ``k s`` and ``x`` stay constant, v = 0, z relaxes.

With ``stick=False`` there are no events: the sliding equations are
integrated as they are and v may become negative (a mathematical
continuation, useful near the fixed point, not physics).  On the engine a
hold then stops the drive with the slider sliding on (the sliding field with
V = 0), and a model whose friction is not finite at v <= 0 (rate-and-state,
``log(v)``) stops with an :class:`IntegrationError` naming the time where its
field stops being finite.

Method choice (``method="auto"``): one rule (the stiffness ratio
``S = lambda_fast / lambda_slow`` above :data:`STIFF_RATIO` -> a stiff stepper;
else steady sliding linearly stable at every drive velocity -> a stiff
stepper; else ``"dp8"``), evaluated on the Jacobians of the route that runs:

- a quasi-static run of the paper's model (:func:`_kernel_choice`): the Jacobians of the reduced system
  of the paper's kernels at the fixed point and at the compacted state (z = 0, v = V, where the velocity
  damping is largest), and the stiff stepper ``"rodas4"`` (the kernels have no radau5);
- every other run (:func:`~granfric.simulation.engine_run.auto_choice`): the compiled Jacobian at steady
  sliding, the stiff stepper ``"radau5"`` at ``rtol <= RADAU_RTOL``, else ``"rodas4"``.

Invariants (tested): with ``stick=True``, v >= 0 while sliding; with A = 0, 0 <= z <= z_m.
"""
from __future__ import annotations

import dataclasses
import math
import time

import numpy as np

from granfric.model.params import ParameterError, Params
from granfric.model.spec import ModelParams
from granfric.simulation.batch import BatchSummary, simulate_batch
from granfric.simulation.between import known_states
from granfric.simulation.codes import HOLD, SLIDE, STUCK
from granfric.simulation.contract import Problem, RunSpec, Trajectory
from granfric.simulation.drive import Drive
from granfric.simulation.engine_run import PERTURBATION, range_warnings, run_engine, state_units
from granfric.simulation.kernels import kernels_for
from granfric.simulation.methods import (
    AUTO,
    ENGINE_METHODS,
    METHODS,
    SCIPY_METHODS,
    STIFF_RATIO,
    check_method,
    implementation,
)
from granfric.simulation.regime import fixed_point_rate
from granfric.simulation.result import Event, IntegrationError, SimResult
from granfric.simulation.scipy_driver import model_problem
from granfric.simulation.state import fixed_point_state
from granfric.simulation.stiffness import check_rk4_step, default_dt, stiffness

__all__ = [
    "METHODS",
    "STIFF_RATIO",
    "BatchSummary",
    "Drive",
    "IntegrationError",
    "SimResult",
    "check_rk4_step",
    "default_dt",
    "fixed_point_state",
    "simulate",
    "simulate_batch",
    "stiffness",
]

#: the model files of the paper's model (Params): the only ones the paper's kernels integrate
PAPER_MODELS = ("lzh", "lzh-coupled")
#: the methods with which the paper's model files run on the paper's kernels
ON_PAPER_KERNELS = (AUTO, "rk4", "dp8", "rodas4")
#: the parameters of Params
PAPER_NAMES = ("nu", "eta", "m", "R", "z_m", "beta", "k", "V", "F_d", "A")
#: accepted values of ``on_range``
ON_RANGE = ("raise", "warn")

#: ``method="auto"`` picks this method when the stiffness ratio exceeds STIFF_RATIO, else AUTO_EXPLICIT
AUTO_IMPLICIT, AUTO_EXPLICIT = "rodas4", "dp8"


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


# --------------------------------------------------------------------------- initial state
def _read_y0(params: Params, y0, inertia: bool, stick: bool, perturbation: float) -> np.ndarray:
    """``y0`` as a new ``(s, v, z)`` array (``(s, z)`` accepted when quasi-static), checked against the model."""
    named = isinstance(y0, str)
    if named and y0 not in ("rest", "steady"):
        raise ParameterError(f"y0 = {y0!r}: a state, 'rest' or 'steady'")
    if y0 is None or (named and y0 == "rest"):
        y = np.zeros(3)
    elif named:
        y = np.array(fixed_point_state(params), dtype=float)
        y[0] *= 1.0 + perturbation
    else:
        y = np.array(y0, dtype=float).ravel()
        if y.size == 2 and not inertia:
            y = np.array([y[0], 0.0, y[1]])
        if y.size != 3:
            raise ParameterError(f"y0 must be (s, v, z) in SI, got {y0!r}")
        if not np.all(np.isfinite(y)):
            raise ParameterError(f"y0 = {tuple(y)} must be finite")
    p = params
    if p.A == 0.0 and not (0.0 <= y[2] <= p.z_m):
        raise ParameterError(f"y0 z = {y[2]!r} m outside the physical range [0, z_m = {p.z_m!r}] m")
    if not inertia and y[2] >= p.z_m:
        raise ParameterError(f"y0 z = {y[2]!r} m: the quasi-static model needs z < z_m = {p.z_m!r} m")
    if stick and inertia and y[1] < 0:
        raise ParameterError(f"y0 v = {y[1]!r} m/s: with stick=True the velocity must be >= 0")
    return y


def _initial_phase(K, par: np.ndarray, y: np.ndarray, inertia: bool, stick: bool, hold: float) -> int:
    """Phase at t = 0, setting ``y[1]`` (force-balance v when quasi-static, 0 when at rest).

    Held if the hold starts at 0; stuck (``stick`` only) if at rest with
    ``k s <= F(z, 0)`` (quasi-static: if the force-balance v is <= 0); else sliding.
    """
    if not inertia:
        y[1] = float(K.v_qs(par, y[0], y[2]))
    if hold <= 0.0:
        y[1] = 0.0
        return HOLD
    if stick:
        g0 = float(K.g_static(par, y[0], y[2]))
        if (inertia and y[1] == 0.0 and g0 <= 0.0) or (not inertia and y[1] <= 0.0):
            y[1] = 0.0
            return STUCK
    return SLIDE


def _problem(params: Params, t_end: float, y0, drive: Drive, inertia: bool, stick: bool, t_eval,
             max_steps: int, perturbation: float = PERTURBATION) -> Problem:
    """The :class:`Problem` of a run on the paper's kernels: drive table and initial state."""
    model = None
    K = kernels_for(model)
    seg_t, seg_V = drive.table(params.V)
    hold = math.inf if drive.hold_from is None else drive.hold_from
    y = _read_y0(params, y0, inertia, stick, perturbation)
    par = K.pack(params)
    phase = _initial_phase(K, par, y, inertia, stick, hold)
    return Problem(params=params, kernels=K, model=model, par=par, inertia=inertia, stick=stick, y0=y,
                   phase0=phase, t_end=t_end, seg_t=seg_t, seg_V=seg_V, hold=hold, t_eval=t_eval,
                   max_steps=int(max_steps))




# --------------------------------------------------------------------------- the paper's kernels
def _kernel_choice(problem: Problem, method: str) -> tuple[str, dict]:
    """``method``, or for ``"auto"`` on the paper's kernels (every run of the paper's model): rodas4 when
    the stiffness ratio of :func:`~granfric.simulation.stiffness.stiffness` exceeds STIFF_RATIO or steady
    sliding is linearly stable at every drive velocity, else dp8; with the record of the choice."""
    if method != AUTO:
        return method, {}
    sr = stiffness(problem.params, problem.t_end, inertia=problem.inertia, velocities=problem.velocities)
    ratio = (f"stiffness ratio lambda_fast/lambda_slow = {sr.lambda_fast:.3g}/{sr.lambda_slow:.3g}"
             f" = {sr.ratio:.3g}")
    if sr.ratio > STIFF_RATIO:
        return "rodas4", {"stiffness_ratio": sr.ratio, "auto_reason": f"{ratio} > {STIFF_RATIO:g} -> rodas4"}
    rates = [fixed_point_rate(problem.params, V=V, inertia=problem.inertia) for V in problem.velocities]
    sigma = None if any(r is None for r in rates) else max(r for r in rates if r is not None)
    settles = sigma is not None and sigma < 0.0
    chosen = "rodas4" if settles else "dp8"
    why = (f"steady sliding linearly stable (growth rate {sigma:.3g} 1/s < 0): the run settles"
           if settles else "steady sliding not linearly stable: the solution keeps moving")
    return chosen, {"stiffness_ratio": sr.ratio, "fixed_point_rate": sigma,
                    "auto_reason": f"{ratio} <= {STIFF_RATIO:g}; {why} -> {chosen}"}


def _kernel_result(problem: Problem, drive: Drive, method: str, choice: dict, traj: Trajectory,
                   t_wall: float) -> SimResult:
    """The :class:`SimResult` of a :class:`~granfric.simulation.contract.HybridMethod`'s run (the paper's kernels,
    scipy's solvers), with its statistics and event residuals."""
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


def _run_kernels(params: ModelParams, t_end: float, *, y0, perturbation: float, drive: Drive, inertia: bool,
                 stick: bool, method: str, spec: RunSpec, t_eval, max_steps: int, partial: bool, on_range: str,
                 t_wall: float) -> SimResult:
    """One run of :func:`simulate` of the paper's model (``lzh``, ``lzh-coupled``) on the paper's kernels."""
    if not isinstance(params, Params):
        params = Params(**{name: params[name] for name in PAPER_NAMES if name in params})
    problem = _problem(params, t_end, y0, drive, inertia, stick, t_eval, max_steps, perturbation)
    name, choice = _kernel_choice(problem, method)
    traj = implementation(name).run(problem, spec)
    return _checked_result(problem, drive, name, choice, traj, None if name == "rk4" else spec.rtol, partial,
                           on_range, t_wall)


def _checked_result(problem: Problem, drive: Drive, name: str, choice: dict, traj: Trajectory, rtol: float | None,
                    partial: bool, on_range: str, t_wall: float) -> SimResult:
    """The :class:`SimResult` of ``traj``: :class:`IntegrationError` if it stopped early (unless ``partial``),
    then the range check of its samples and extrema (``rtol`` None: a fixed step)."""
    res = _kernel_result(problem, drive, name, choice, traj, t_wall)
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
        Hybrid stick phase on (default).  False: no events, v may go negative (every model with inertia, the
        paper's also quasi-static; module docstring).
    method : {"auto", "dp8", "rodas4", "radau5", "rk4", "rk45", "dop853", "radau", "bdf"}
        See :data:`METHODS` and the routes and the auto rule in the module docstring: the paper's model
        runs those of :data:`ON_PAPER_KERNELS` on its kernels, every model the engine's (``"rk4"`` among them)
        and scipy's (``"rk45"``, ``"dop853"``, ``"radau"``, ``"bdf"``: scipy's solvers on the model's compiled
        functions) otherwise.
    dt : float, optional
        RK4 step (s); default :func:`default_dt` for the paper's model, for every other model the same rule
        on the compiled Jacobian's eigenvalues at steady sliding and at ``y0``
        (:func:`~granfric.simulation.engine_run.rk4_step`).  Ignored by other methods.
    rtol, atol : float
        Adaptive methods' tolerances, recorded in ``stats``; atol (scalar or per column) default
        ``rtol`` times the scales of the columns (the paper's kernels: ``(F_0/k, V, z_m)``; off them steady
        sliding's ``|s|``, ``V`` and the range's width ``z_m``).
    max_step : float
        Largest step (s) of the engine's steppers and of scipy's solvers off the paper's kernels (the paper's
        kernels refuse a finite one).
    max_steps : int
        Step budget; when exhausted the run stops (see ``partial``).
    n_out : int, optional
        ``n_out`` equally spaced samples on [0, t_end] (both ends included).
    t_eval : array_like, optional
        Sorted output times in [0, t_end] (overrides n_out).  Without either: every
        step (rk4: at most 2e6, evenly strided steps; on the engine evenly spaced times,
        :data:`~granfric.simulation.engine_run.RK4_MAX_SAMPLES`) plus every transition.
    check_stability : bool
        rk4 with a given ``dt``: refuse a step outside the RK4 stability region (:func:`check_rk4_step`;
        on the engine a :class:`ParameterError` naming ``dt`` and its bound).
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
        Bad arguments (names the argument and the allowed range).
    IntegrationError
        Non-finite state or a collapsed step (time, state, likely cause), an unstable rk4 step, a run that
        stopped before ``t_end`` (unless ``partial``), a state outside the model's range (unless
        ``on_range="warn"``); :class:`~granfric.simulation.engine_run.CannotStickError` where v reaches 0
        in a model that cannot stick.
    """
    t_wall = time.perf_counter()
    t_end, dt = _check_run(params, t_end, method, rtol, max_steps, dt, on_range)
    drive, inertia = _check_drive(params, drive, inertia)
    t_eval = _output_times(t_eval, n_out, t_end)
    on_range = on_range or ("raise" if stick else "warn")
    if _on_paper_kernels(params, method, inertia):
        if max_step != math.inf:
            raise ParameterError(f"max_step = {max_step!r} s: the paper's kernels, which run model "
                                 f"{params.model.name!r} with method {method!r}, take no bound on the step")
        spec = RunSpec(dt=dt, rtol=rtol, atol=atol, check_stability=bool(check_stability))
        return _run_kernels(params, t_end, y0=y0, perturbation=float(perturbation), drive=drive, inertia=inertia,
                            stick=bool(stick), method=method, spec=spec, t_eval=t_eval, max_steps=int(max_steps),
                            partial=bool(partial), on_range=on_range, t_wall=t_wall)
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


def _on_paper_kernels(params: ModelParams, method: str, inertia: bool) -> bool:
    """True where :func:`simulate` runs on the paper's generated kernels: the quasi-static runs (``inertia``
    False) of the paper's model files (:data:`PAPER_MODELS`) with a method of :data:`ON_PAPER_KERNELS`
    (module docstring: why those).
    """
    return not inertia and params.model.name in PAPER_MODELS and method in ON_PAPER_KERNELS
