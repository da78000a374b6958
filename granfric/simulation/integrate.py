"""Direct integration of the model with a real stick phase.

One entry point, :func:`simulate`.  State ``y = (s, v, z)`` in SI, with
``s = X(t) - x`` the spring stretch (``X`` the drive position, ``X(0) = 0``),
``v`` the slider velocity and ``z`` the dilatancy.

Phases (hybrid system)
----------------------
sliding
    Eqs. (1)-(3) of the paper, with the ``A k s / eta`` term of Eq. (7) if and
    only if ``params.A != 0``.  With ``inertia=False`` (or ``m = 0``) the
    reduced 2-D system in (s, z) is integrated and v is taken from the force
    balance ``k s = F(z, v)`` (Eq. 2).
stuck (``stick=True`` only)
    entered when v reaches 0 from above with ``dv/dt <= 0`` (quasi-static:
    when the force-balance velocity reaches 0 with ``d(k s - F(z,0))/dt <= 0``);
    then v = 0, ``ds/dt = V``, ``dz/dt = -(z - A k s)/eta``, solved in closed
    form (it is linear), and the slider is released at the first time
    ``k s > F(z, 0)`` (root located exactly, see :mod:`granfric.simulation.kernels`).
held (``Drive(hold_from=...)``)
    the drive stops and the plate is held: ``k s`` and ``x`` stay constant,
    v = 0, and z relaxes as ``dz/dt = -(z - A k s)/eta`` (fig:frelax caption).

With ``stick=False`` there is no event handling at all: the sliding
equations are integrated as they are, and v may become negative (Eq. 2 is then
used outside its stated range ``v > 0``; this is a mathematical continuation,
useful for stability checks near the fixed point, not physics).

Methods
-------
Every method follows one contract (:mod:`granfric.simulation.contract`) and is
listed in :data:`granfric.simulation.methods.METHODS`:

``"rk4"``
    fixed-step classical RK4 (the paper's method), compiled with numba; stick
    events are located inside a step (:mod:`granfric.simulation.rk4`).
``"dp8"``, ``"rodas4"``
    adaptive, compiled with the model's kernels (:mod:`granfric.simulation.compiled`):
    explicit Dormand-Prince 8(5,3), and linearly implicit RODAS4 with the
    generated Jacobian for stiff runs; events and extrema located on the
    method's own sub-steps, the stuck phase in closed form.
``"rk45"``, ``"dop853"``
    adaptive explicit (scipy ``OdeSolver``), events located on the dense output
    with ``brentq`` (:mod:`granfric.simulation.scipy_driver`); the independent reference.
``"radau"``, ``"bdf"``
    implicit stiff (scipy), Jacobian of the symbolic model at the current drive velocity.
``"auto"``
    rule between the compiled methods, by the stiffness of the run and the
    expected cost.  Eigenvalues ``lambda_i`` of the Jacobian of the sliding
    system at the fixed point (for every drive velocity used) and at the
    compacted state (z = 0, v = V, where the velocity damping
    ``nu (z_m - z)/(R m)`` is largest): ``lambda_fast = max |lambda_i|``,
    ``lambda_slow = max(min |lambda_i| at the fixed point, 1/t_end)``, the
    stiffness ratio ``S = lambda_fast / lambda_slow``
    (:func:`~granfric.simulation.stiffness.stiffness`).

    1. ``S > STIFF_RATIO`` (1e4) -> ``"rodas4"``: an explicit method needs
       about ``lambda_fast t / 3`` steps for stability alone, against some
       hundred steps per slow time scale for accuracy (the wet preset has
       S ~ 3e6; dry ~ 1e3).
    2. Otherwise, steady sliding linearly stable at every drive velocity
       (:func:`~granfric.simulation.regime.fixed_point_rate` < 0) ->
       ``"rodas4"``: the run settles on the fixed point, where an explicit
       step is held at its stability bound while the implicit one grows
       (dry, k = 2000 N/m, 50 s at rtol 1e-10: 30311 steps of dp8 against
       3478 of rodas4, about 10x the cost).
    3. Otherwise ``"dp8"`` (a moving solution: stick-slip or oscillation,
       where dp8 takes about a quarter of rodas4's steps, a third of its cost
       on f2).

    The choice, S, the fixed point's growth rate and the rule are recorded in ``stats``.

Invariants (tested): with ``stick=True``, v >= 0 while sliding; with A = 0,
0 <= z <= z_m.
"""
from __future__ import annotations

import dataclasses
import math
import time
import warnings

import numpy as np

from granfric.model.params import ParameterError, Params
from granfric.simulation.batch import BatchSummary, simulate_batch
from granfric.simulation.between import known_states
from granfric.simulation.codes import HOLD, SLIDE, ST_OK, STUCK
from granfric.simulation.contract import Problem, RunSpec, Trajectory
from granfric.simulation.domain import RangeWarning, range_exit, range_message, range_tolerance, z_bounds
from granfric.simulation.drive import Drive
from granfric.simulation.kernels import kernels_for
from granfric.simulation.methods import AUTO, METHODS, STIFF_RATIO, check_method, implementation
from granfric.simulation.regime import fixed_point_rate
from granfric.simulation.result import IntegrationError, SimResult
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

#: ``method="auto"`` picks this method when the stiffness ratio exceeds STIFF_RATIO, else AUTO_EXPLICIT
AUTO_IMPLICIT, AUTO_EXPLICIT = "rodas4", "dp8"


# --------------------------------------------------------------------------- validation
def _check_run(params, t_end, method, rtol, max_steps, dt, on_range) -> tuple[float, float | None]:
    """Check the scalar arguments of :func:`simulate` (in this order); return ``t_end`` and ``dt`` as floats."""
    if not isinstance(params, Params):
        raise ParameterError(f"params must be a granfric Params, got {type(params).__name__}")
    try:
        t_end = float(t_end)
    except (TypeError, ValueError):
        raise ParameterError(f"t_end must be a number of seconds, got {t_end!r}") from None
    if not (math.isfinite(t_end) and t_end > 0):
        raise ParameterError(f"t_end = {t_end!r} s: the duration must be finite and > 0")
    check_method(method)
    if on_range is not None and on_range not in ON_RANGE:
        raise ParameterError(f"on_range = {on_range!r}; valid values: {', '.join(ON_RANGE)}")
    if not (isinstance(rtol, (int, float)) and 0 < rtol < 1):
        raise ParameterError(f"rtol = {rtol!r}: need 0 < rtol < 1")
    if not (isinstance(max_steps, (int, np.integer)) and max_steps > 0):
        raise ParameterError(f"max_steps = {max_steps!r}: need a positive integer")
    if dt is not None:
        dt = float(dt)
        if not (math.isfinite(dt) and dt > 0):
            raise ParameterError(f"dt = {dt!r} s: need a finite step > 0")
    return t_end, dt


def _check_drive(params: Params, drive, inertia) -> tuple[Drive, bool]:
    """The drive (default: constant ``params.V``) and the inertia flag (default ``m > 0``), checked."""
    if drive is None:
        drive = Drive()
    elif not isinstance(drive, Drive):
        raise ParameterError(f"drive must be a granfric Drive or None, got {type(drive).__name__}")
    inertia = params.m > 0 if inertia is None else bool(inertia)
    if inertia and params.m == 0:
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
def _read_y0(params: Params, y0, inertia: bool, stick: bool) -> np.ndarray:
    """``y0`` as a new ``(s, v, z)`` array (``(s, z)`` accepted when quasi-static), checked against the model."""
    if y0 is None:
        y = np.zeros(3)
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
             max_steps: int, model) -> Problem:
    """The :class:`Problem` of a run: kernels of ``model``, drive table and initial state."""
    K = kernels_for(model)
    seg_t, seg_V = drive.table(params.V)
    hold = math.inf if drive.hold_from is None else drive.hold_from
    y = _read_y0(params, y0, inertia, stick)
    par = K.pack(params)
    phase = _initial_phase(K, par, y, inertia, stick, hold)
    return Problem(params=params, kernels=K, model=model, par=par, inertia=inertia, stick=stick, y0=y,
                   phase0=phase, t_end=t_end, seg_t=seg_t, seg_V=seg_V, hold=hold, t_eval=t_eval,
                   max_steps=int(max_steps))


# --------------------------------------------------------------------------- method choice
def _choose_method(problem: Problem, method: str) -> tuple[str, dict]:
    """The method to run and, for ``"auto"``, the stiffness ratio, the fixed point's growth rate and the reason."""
    if method != AUTO:
        return method, {}
    sr = stiffness(problem.params, problem.t_end, inertia=problem.inertia, velocities=problem.velocities,
                   model=problem.model)
    ratio = (f"stiffness ratio lambda_fast/lambda_slow = {sr.lambda_fast:.3g}/{sr.lambda_slow:.3g}"
             f" = {sr.ratio:.3g}")
    if sr.ratio > STIFF_RATIO:
        return AUTO_IMPLICIT, {"stiffness_ratio": sr.ratio,
                               "auto_reason": f"{ratio} > {STIFF_RATIO:g} -> {AUTO_IMPLICIT}"}
    rates = [fixed_point_rate(problem.params, V=V, inertia=problem.inertia, model=problem.model)
             for V in problem.velocities]
    sigma = None if any(r is None for r in rates) else max(r for r in rates if r is not None)
    settles = sigma is not None and sigma < 0.0
    chosen = AUTO_IMPLICIT if settles else AUTO_EXPLICIT
    why = (f"steady sliding linearly stable (growth rate {sigma:.3g} 1/s < 0): the run settles"
           if settles else "steady sliding not linearly stable: the solution keeps moving")
    return chosen, {"stiffness_ratio": sr.ratio, "fixed_point_rate": sigma,
                    "auto_reason": f"{ratio} <= {STIFF_RATIO:g}; {why} -> {chosen}"}


# --------------------------------------------------------------------------- assembly
def _assemble(problem: Problem, drive: Drive, method: str, choice: dict, traj: Trajectory,
              t_wall: float) -> SimResult:
    """The :class:`SimResult` of a run: drive position, spring force, statistics with event residuals."""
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
    s = traj.y[:, 0]
    return SimResult(t=traj.t, s=s.copy(), x=drive.position(traj.t, p.V) - s, spring_force=p.k * s,
                     v=traj.y[:, 1].copy(), z=traj.y[:, 2].copy(), stuck=traj.stuck,
                     transitions=[(tr.t, tr.kind) for tr in traj.transitions], stats=stats,
                     status=traj.message, params=p, status_code=traj.status, extrema=traj.extrema,
                     model=problem.model)


# --------------------------------------------------------------------------- checks of the outcome
#: accepted values of ``on_range``
ON_RANGE = ("raise", "warn")


def _check_complete(res: SimResult, t_end: float, partial: bool) -> None:
    """Raise :class:`IntegrationError` for a run that stopped before ``t_end``, unless ``partial``."""
    if res.status_code != ST_OK and not partial:
        raise IntegrationError(f"{res.stats['method']}: {res.status}; t_end = {t_end:.6g} s not reached "
                               "(pass partial=True to get the partial result)")


def _check_range(res: SimResult, rtol: float | None, on_range: str) -> SimResult:
    """The run, checked against the model's range of z: raise, or warn and note it in ``warnings``."""
    bounds = z_bounds(res.params, res.model)
    if bounds is None:
        return res
    tk, ys = known_states(res)                                  # samples and located extrema
    ex = range_exit(tk, ys[:, 2], *bounds, range_tolerance(*bounds, rtol))
    if ex is None:
        return res
    s_range = (float(np.min(ys[:, 0])), float(np.max(ys[:, 0])))
    msg = range_message(res.params, ex, s_range, res.model, float(np.min(ys[:, 1])))
    if on_range == "raise":
        raise IntegrationError(f"{msg} (pass on_range='warn' to continue outside it)")
    warnings.warn(msg, RangeWarning, stacklevel=3)
    return dataclasses.replace(res, warnings=(*res.warnings, msg))


# --------------------------------------------------------------------------- entry point
def simulate(params: Params, t_end: float, *, y0=None, drive: Drive | None = None, inertia: bool | None = None,
             stick: bool = True, method: str = "auto", dt: float | None = None, rtol: float = 1e-8, atol=None,
             max_steps: int = 10_000_000, n_out: int | None = None, t_eval=None, check_stability: bool = True,
             model=None, partial: bool = False, on_range: str | None = None) -> SimResult:
    """Integrate the hybrid stick-slip model from t = 0 to ``t_end``.

    Parameters
    ----------
    params : Params
        Model parameters (SI); the A term of Eq. (7) is in the field iff ``params.A != 0``.
    t_end : float
        Duration (s), finite and > 0.
    y0 : array_like (s, v, z), optional
        Initial state (SI); default at rest ``(0, 0, 0)`` (see :func:`fixed_point_state`).
        Quasi-static runs take v from the force balance (``(s, z)`` is also accepted).
    drive : Drive, optional
        Drive protocol; default constant ``params.V``.
    inertia : bool, optional
        None: ``params.m > 0``.  False: quasi-static 2-D system (Eq. 2 with m = 0); True with m = 0 is an error.
    stick : bool
        Hybrid stick phase on (default).  False: no events, v may go negative.
    method : {"auto", "rk4", "rk45", "dop853", "radau", "bdf"}
        See :data:`METHODS` and the auto rule in the module docstring.
    dt : float, optional
        RK4 step (s); default :func:`default_dt`.  Ignored by other methods.
    rtol, atol : float
        Adaptive methods' tolerances, recorded in ``stats``; atol default ``rtol (F_0/k, V, z_m)``.
    max_steps : int
        Step budget; when exhausted the run stops (see ``partial``).
    n_out : int, optional
        ``n_out`` equally spaced samples on [0, t_end] (both ends included).
    t_eval : array_like, optional
        Sorted output times in [0, t_end] (overrides n_out).  Without either: every
        step (rk4: at most 2e6, evenly strided) plus every transition.
    check_stability : bool
        rk4 with a given ``dt``: refuse a step outside the RK4 stability region (:func:`check_rk4_step`).
    model : Model, optional
        Its kernels (``kernels_for(model)``) and Jacobian are used; default ``LZH2000``.
    partial : bool
        Return the partial result of a run that stopped before ``t_end``
        (``max_steps``, chattering, a solver failure; its ``status`` says why)
        instead of raising :class:`IntegrationError`.
    on_range : {"raise", "warn"}, optional
        A state outside the model's physical range (``model.z_range``; LZH2000:
        ``0 <= z <= z_m``) raises :class:`IntegrationError` naming the variable,
        the bound, the time and the likely cause; ``"warn"`` issues a
        :class:`~granfric.simulation.domain.RangeWarning` instead and records it
        in ``SimResult.warnings`` (and so in the summaries).  Default:
        ``"raise"`` with ``stick=True``, ``"warn"`` with ``stick=False`` (that
        continuation leaves the physical range by design).

    Returns
    -------
    SimResult

    Raises
    ------
    ParameterError
        Bad arguments (names the argument and the allowed range).
    IntegrationError
        Non-finite state (time, last finite state, likely cause), an unstable
        rk4 step, a run that stopped before ``t_end`` (unless ``partial``), a
        state outside the model's range (unless ``on_range="warn"``).
    """
    t_wall = time.perf_counter()
    t_end, dt = _check_run(params, t_end, method, rtol, max_steps, dt, on_range)
    drive, inertia = _check_drive(params, drive, inertia)
    t_eval = _output_times(t_eval, n_out, t_end)
    problem = _problem(params, t_end, y0, drive, inertia, bool(stick), t_eval, max_steps, model)
    name, choice = _choose_method(problem, method)
    spec = RunSpec(dt=dt, rtol=rtol, atol=atol, check_stability=bool(check_stability))
    traj = implementation(name).run(problem, spec)
    res = _assemble(problem, drive, name, choice, traj, t_wall)
    _check_complete(res, t_end, bool(partial))
    return _check_range(res, None if name == "rk4" else rtol, on_range or ("raise" if stick else "warn"))
