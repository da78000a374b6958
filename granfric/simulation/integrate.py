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
``"rk4"``
    fixed-step classical RK4 (the paper's method), compiled with numba; stick
    events are located inside a step (:func:`granfric.simulation.kernels.stick_time`).
``"rk45"``, ``"dop853"``
    adaptive explicit (scipy ``OdeSolver``), events located on the dense output
    with ``brentq``.
``"radau"``, ``"bdf"``
    implicit stiff (scipy), analytic Jacobian.
``"auto"``
    rule: eigenvalues ``lambda_i`` of the Jacobian of the sliding system at the
    fixed point (for every drive velocity used) and at the compacted state
    (z = 0, v = V, where the velocity damping ``nu (z_m - z)/(R m)`` is
    largest).  ``lambda_fast = max |lambda_i|``, ``lambda_slow = max(min |lambda_i|
    at the fixed point, 1/t_end)`` and the stiffness ratio
    ``S = lambda_fast / lambda_slow``.  ``S > STIFF_RATIO`` (1e4) -> ``"radau"``,
    else ``"dop853"``.  Rationale: an explicit method needs about
    ``lambda_fast t / 3`` steps for stability alone, against some hundred steps
    per slow time scale for accuracy at rtol ~ 1e-8; above a ratio ~1e3 the
    stability bound dominates; 1e4 leaves a factor 10 of margin (the dry preset has S ~ 1e3, wet ~ 3e6).
    The choice, S and the rule are recorded in
    ``stats``.

Invariants (tested): with ``stick=True``, v >= 0 while sliding; with A = 0,
0 <= z <= z_m.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np

from granfric.model.equations import numeric_jacobian
from granfric.model.params import ParameterError, Params
from granfric.simulation import kernels as K
from granfric.simulation.drive import Drive
from granfric.simulation.methods import METHODS, STIFF_RATIO
from granfric.simulation.state import fixed_point_state

__all__ = [
    "METHODS",
    "STIFF_RATIO",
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

_MAX_OUT_RK4 = 2_000_000   # rk4 without t_eval/n_out stores at most this many grid points
_STUCK_SAMPLES = 2000      # adaptive methods: stuck phases are sampled every t_end/_STUCK_SAMPLES


class IntegrationError(ValueError):
    """The integration cannot go on: the message names the time, the state and a likely cause."""


# --------------------------------------------------------------------------- result
@dataclass(frozen=True, eq=False)
class SimResult:
    """Trajectory and diagnostics of :func:`simulate` (SI units).

    Attributes
    ----------
    t, s, x, spring_force, v, z : ndarray
        Time (s), spring stretch s = X(t) - x (m), slider position x (m, with
        the drive at X(0) = 0), spring force ``k s`` (N), slider velocity (m/s),
        dilatancy z (m).  Transition points are included (both for stick and
        slip) unless explicit output times were requested.
    stuck : ndarray of bool
        True where the slider is at rest (stuck or held) on the interval that
        starts at that sample.
    transitions : list of (t, kind)
        kind is ``"stick"``, ``"slip"`` or ``"hold"`` (start of the held phase).
    stats : dict
        n_steps, n_rhs_evals, n_rejected (None for implicit methods: scipy does
        not report it), n_events, method, wall_time, plus the method choice
        (``auto_reason``, ``stiffness_ratio``), ``dt`` (rk4), event residuals
        (``event_residual_v_max`` in m/s, ``event_residual_g_max`` in N).
    status : str
        ``"success"`` or a message (e.g. max_steps reached); a non-finite state
        raises :class:`IntegrationError` instead.
    params : Params
    """

    t: np.ndarray
    s: np.ndarray
    x: np.ndarray
    spring_force: np.ndarray
    v: np.ndarray
    z: np.ndarray
    stuck: np.ndarray
    transitions: list
    stats: dict
    status: str
    params: Params


# --------------------------------------------------------------------------- helpers
def _jacobian(p: Params, y, inertia: bool) -> np.ndarray:
    """Jacobian of the sliding field (3x3 inertial, 2x2 quasi-static in (s, z)), from the symbolic model."""
    return numeric_jacobian(p, y, inertia)


def stiffness(params: Params, t_end: float, *, inertia: bool | None = None,
              velocities=None) -> dict:
    """Stiffness estimate used by ``method="auto"`` and for the default RK4 step.

    Returns a dict with ``lambda_fast`` (1/s, max |eigenvalue| of the sliding
    Jacobian at the fixed point and at the compacted state z = 0, v = V, over
    the drive velocities), ``lambda_slow`` (max(min |eigenvalue| at the fixed
    points, 1/t_end)) and ``ratio = lambda_fast / lambda_slow``.
    """
    inertia = params.m > 0 if inertia is None else bool(inertia)
    vels = [params.V] if velocities is None else list(velocities)
    lf, ls = 0.0, math.inf
    allev = []
    for V in vels:
        p = params.replace(V=float(V))
        yc = fixed_point_state(p)
        evc = np.linalg.eigvals(_jacobian(p, yc, inertia))
        ev = np.abs(evc)
        lf = max(lf, float(ev.max()))
        ls = min(ls, float(ev.min()))
        yr = np.array([(p.F_d + p.beta * p.z_m / p.R) / p.k, V, 0.0])
        evr = np.linalg.eigvals(_jacobian(p, yr, inertia))
        lf = max(lf, float(np.abs(evr).max()))
        allev += list(evc) + list(evr)
    ls = max(ls, 1.0 / float(t_end))
    return {"lambda_fast": lf, "lambda_slow": ls, "ratio": lf / ls, "eigenvalues": np.array(allev)}


def _rk4_amplification(z):
    """Stability function of classical RK4, R(z) = 1 + z + z^2/2 + z^3/6 + z^4/24."""
    return 1.0 + z * (1.0 + z / 2.0 * (1.0 + z / 3.0 * (1.0 + z / 4.0)))


def check_rk4_step(params: Params, dt: float, *, inertia: bool | None = None, velocities=None,
                   where: str = "") -> None:
    """Raise :class:`IntegrationError` if RK4 with step dt amplifies a decaying mode.

    The eigenvalues ``lambda`` of the sliding Jacobian at the fixed point and at
    the compacted state (those of :func:`stiffness`) with ``Re lambda < 0`` must
    satisfy ``|R(dt lambda)| <= 1`` (R the RK4 stability function; on the
    negative real axis this is ``dt <= 2.785/|lambda|``).  Otherwise the fixed
    step turns a decaying mode into a growing one: the run diverges, or, with
    stick events, chatters between spurious sticks and slips (no NaN to
    notice), so it is refused up front.
    """
    st = stiffness(params, 1.0, inertia=inertia, velocities=velocities)
    ev = st["eigenvalues"]
    dec = ev[ev.real < 0]
    if dec.size == 0:
        return
    amp = np.abs(_rk4_amplification(dt * dec))
    i = int(np.argmax(amp))
    if amp[i] > 1.0:
        lam = dec[i]
        lf = st["lambda_fast"]
        raise IntegrationError(
            f"RK4 step dt={dt:.3g} s{where} is outside the RK4 stability region: the decaying mode "
            f"lambda = {lam.real:.4g}{lam.imag:+.4g}j 1/s of the sliding Jacobian is amplified by "
            f"|R(dt lambda)| = {amp[i]:.3g} per step; likely cause: stiff parameters (fastest rate "
            f"lambda_fast = {lf:.3g} 1/s), the RK4 stability limit is ~2.785/lambda_fast = {2.785 / lf:.3g} s; "
            f"use a smaller dt (default {0.5 / lf:.3g} s) or method='radau'")


def default_dt(params: Params, t_end: float, *, inertia: bool | None = None, velocities=None) -> float:
    """Default RK4 step: ``min(0.5 / lambda_fast, t_end / 1000)``.

    ``0.5/lambda_fast`` is well inside RK4's stability interval (2.78/|lambda|
    on the negative real axis) and resolves the fastest mode with ~1e-4 local
    relative error per step.
    """
    st = stiffness(params, t_end, inertia=inertia, velocities=velocities)
    return min(0.5 / st["lambda_fast"], float(t_end) / 1000.0)


def _likely_cause(p: Params, inertia: bool, y, method: str, dt: float | None, stick: bool = True) -> str:
    _s, v, z = (float(q) for q in y)
    if not stick and v < 0:
        return ("stick=False: the sliding equations are continued to v < 0 (outside the range v > 0 of "
                "Eq. 2), where the continuation diverges; use stick=True")
    if not inertia and (not math.isfinite(z) or z >= p.z_m * (1 - 1e-9)):
        return "z reached z_m, where the quasi-static velocity R (k s - F(z,0))/(nu (z_m - z)) diverges"
    if method == "rk4" and dt is not None:
        lf = stiffness(p, 1.0, inertia=inertia)["lambda_fast"]
        if dt * lf > 2.5:
            return (f"RK4 step dt={dt:.3g} s exceeds the stability limit ~2.78/lambda_fast = {2.78 / lf:.3g} s;"
                    " use a smaller dt or method='radau'")
    if p.A != 0.0:
        return "the stress coupling A k s drives z out of [0, z_m] and the state diverges; check A and k"
    return "the parameters drive the state out of the physical range (check k, m and the initial state)"


def _raise_nonfinite(p, inertia, t, y, method, dt, stick=True):
    y = tuple(float(q) for q in y)
    raise IntegrationError(
        f"state became non-finite after t={t:.6g} s, last finite (s, v, z) = ({y[0]:.6g} m, {y[1]:.6g} m/s, "
        f"{y[2]:.6g} m) with method {method!r}: likely cause: "
        f"{_likely_cause(p, inertia, y, method, dt, stick)}")


# --------------------------------------------------------------------------- entry point
def simulate(params: Params, t_end: float, *, y0=None, drive: Drive | None = None,
             inertia: bool | None = None, stick: bool = True, method: str = "auto",
             dt: float | None = None, rtol: float = 1e-8, atol=None,
             max_steps: int = 10_000_000, n_out: int | None = None, t_eval=None,
             check_stability: bool = True) -> SimResult:
    """Integrate the hybrid stick-slip model from t = 0 to ``t_end``.

    Parameters
    ----------
    params : Params
        Model parameters (SI).  The A term of Eq. (7) is in the field iff
        ``params.A != 0``.
    t_end : float
        Duration (s), finite and > 0.
    y0 : array_like (s, v, z), optional
        Initial state (SI).  Default: at rest, compacted, unstretched
        ``(0, 0, 0)``.  Quasi-static runs take v from the force balance (the
        given v is ignored; ``(s, z)`` is also accepted).  See
        :func:`fixed_point_state`.
    drive : Drive, optional
        Drive protocol; default constant ``params.V``.
    inertia : bool, optional
        None: ``params.m > 0``.  False: quasi-static 2-D system (Eq. 2 with m = 0).
        True with m = 0 is an error.
    stick : bool
        Hybrid stick phase on (default).  False: no events, v may go negative.
    method : {"auto", "rk4", "rk45", "dop853", "radau", "bdf"}
        See the module docstring (the auto rule).
    dt : float, optional
        RK4 step (s); default :func:`default_dt`.  Ignored by other methods.
    rtol, atol : float
        Tolerances of the adaptive methods.  ``atol`` default:
        ``rtol * (F_0/k, V, z_m)`` per component (F_0 = F_d + beta z_m/R).
    max_steps : int
        Step budget; when exhausted the partial result is returned with a status message.
    n_out : int, optional
        Return ``n_out`` equally spaced samples on [0, t_end] (including both ends).
    t_eval : array_like, optional
        Explicit sorted output times in [0, t_end] (overrides n_out).  Without
        either: every step (rk4: at most 2e6 evenly strided steps) plus every
        transition.
    check_stability : bool
        rk4 with a given ``dt``: refuse a step outside the RK4 stability region
        of a decaying mode (:func:`check_rk4_step`).  The default step is
        always inside it.

    Returns
    -------
    SimResult

    Raises
    ------
    ParameterError
        Bad arguments (names the argument and the allowed range).
    IntegrationError
        The state became non-finite (time, last finite state and likely cause in
        the message), or the rk4 step is unstable (step and cause in the message).
    """
    t_wall = time.perf_counter()
    if not isinstance(params, Params):
        raise ParameterError(f"params must be a granfric Params, got {type(params).__name__}")
    try:
        t_end = float(t_end)
    except (TypeError, ValueError):
        raise ParameterError(f"t_end must be a number of seconds, got {t_end!r}") from None
    if not (math.isfinite(t_end) and t_end > 0):
        raise ParameterError(f"t_end = {t_end!r} s: the duration must be finite and > 0")
    if method not in METHODS:
        raise ParameterError(f"unknown method {method!r}; valid methods: {', '.join(METHODS)}")
    if not (isinstance(rtol, (int, float)) and 0 < rtol < 1):
        raise ParameterError(f"rtol = {rtol!r}: need 0 < rtol < 1")
    if not (isinstance(max_steps, (int, np.integer)) and max_steps > 0):
        raise ParameterError(f"max_steps = {max_steps!r}: need a positive integer")
    if dt is not None:
        dt = float(dt)
        if not (math.isfinite(dt) and dt > 0):
            raise ParameterError(f"dt = {dt!r} s: need a finite step > 0")
    if drive is None:
        drive = Drive()
    elif not isinstance(drive, Drive):
        raise ParameterError(f"drive must be a granfric Drive or None, got {type(drive).__name__}")
    if inertia is None:
        inertia = params.m > 0
    inertia = bool(inertia)
    if inertia and params.m == 0:
        raise ParameterError("inertia=True needs a slider mass m > 0 (m = 0 is the quasi-static model)")
    stick = bool(stick)
    p = params
    coupled = p.A != 0.0
    seg_t, seg_V = drive.table(p.V)
    hold = math.inf if drive.hold_from is None else drive.hold_from

    # output times
    if t_eval is not None:
        t_eval = np.asarray(t_eval, dtype=float).ravel()
        if t_eval.size == 0 or not np.all(np.isfinite(t_eval)) or np.any(np.diff(t_eval) <= 0) \
                or t_eval[0] < 0 or t_eval[-1] > t_end:
            raise ParameterError("t_eval must be a non-empty, strictly increasing array of times in [0, t_end]")
    elif n_out is not None:
        if not (isinstance(n_out, (int, np.integer)) and n_out >= 2):
            raise ParameterError(f"n_out = {n_out!r}: need an integer >= 2")
        t_eval = np.linspace(0.0, t_end, int(n_out))

    # initial state
    if y0 is None:
        y = np.zeros(3)
    else:
        y = np.asarray(y0, dtype=float).ravel()
        if y.size == 2 and not inertia:
            y = np.array([y[0], 0.0, y[1]])
        if y.size != 3:
            raise ParameterError(f"y0 must be (s, v, z) in SI, got {y0!r}")
        if not np.all(np.isfinite(y)):
            raise ParameterError(f"y0 = {tuple(y)} must be finite")
    if not coupled and not (0.0 <= y[2] <= p.z_m):
        raise ParameterError(f"y0 z = {y[2]!r} m outside the physical range [0, z_m = {p.z_m!r}] m")
    if not inertia and y[2] >= p.z_m:
        raise ParameterError(f"y0 z = {y[2]!r} m: the quasi-static model needs z < z_m = {p.z_m!r} m")
    if stick and inertia and y[1] < 0:
        raise ParameterError(f"y0 v = {y[1]!r} m/s: with stick=True the velocity must be >= 0")
    par = K.pack(p)
    if not inertia:
        y[1] = float(K.v_qs(par, y[0], y[2]))
    phase = K.SLIDE
    if hold <= 0.0:
        phase = K.HOLD
        y[1] = 0.0
    elif stick:
        g0 = float(K.g_static(par, y[0], y[2]))
        if (inertia and y[1] == 0.0 and g0 <= 0.0) or (not inertia and y[1] <= 0.0):
            phase = K.STUCK
            y[1] = 0.0

    # method choice
    vels = list(seg_V)
    stats: dict = {"method": method, "inertia": inertia, "stick": stick, "stress_coupled": coupled,
                   "drive_segments": tuple(zip(seg_t.tolist(), seg_V.tolist())),
                   "hold_from": drive.hold_from}
    if method == "auto":
        sr = stiffness(p, t_end, inertia=inertia, velocities=vels)
        method = "radau" if sr["ratio"] > STIFF_RATIO else "dop853"
        stats["stiffness_ratio"] = sr["ratio"]
        stats["auto_reason"] = (
            f"stiffness ratio lambda_fast/lambda_slow = {sr['lambda_fast']:.3g}/{sr['lambda_slow']:.3g}"
            f" = {sr['ratio']:.3g} {'>' if method == 'radau' else '<='} {STIFF_RATIO:g}"
            f" -> {method}")
        stats["method"] = method

    if method == "rk4":
        if dt is None:
            dt = default_dt(p, t_end, inertia=inertia, velocities=vels)
        elif check_stability:
            check_rk4_step(p, dt, inertia=inertia, velocities=vels)
        out = _run_rk4(p, par, inertia, stick, coupled, y, phase, t_end, dt, seg_t, seg_V, hold,
                       t_eval, max_steps)
        stats["dt"] = dt
    else:
        out = _run_scipy(p, par, inertia, stick, coupled, y, phase, t_end, seg_t, seg_V, hold,
                         t_eval, max_steps, method, rtol, atol)
    tt, Y, stk, trans, st2, status = out
    stats.update(st2)
    stats["n_events"] = len(trans)
    X = drive.position(tt, p.V)
    s = Y[:, 0]
    res = [r for (_, kind, r) in trans if kind == "stick"]
    rel = [r for (_, kind, r) in trans if kind == "slip"]
    stats["event_residual_v_max"] = float(np.max(np.abs(res))) if res else 0.0
    stats["event_residual_g_max"] = float(np.max(np.abs(rel))) if rel else 0.0
    stats["wall_time"] = time.perf_counter() - t_wall
    return SimResult(t=tt, s=s.copy(), x=X - s, spring_force=p.k * s, v=Y[:, 1].copy(),
                     z=Y[:, 2].copy(), stuck=stk, transitions=[(t, kind) for (t, kind, _) in trans],
                     stats=stats, status=status, params=p)


_KIND = {K.EV_STICK: "stick", K.EV_SLIP: "slip", K.EV_HOLD: "hold"}


def _vtol(p: Params) -> float:
    return 1e-13 * p.V


def _run_rk4(p, par, inertia, stick, coupled, y, phase, t_end, dt, seg_t, seg_V, hold,
             t_eval, max_steps):
    n_est = int(math.ceil(t_end / dt)) + len(seg_t) + 2
    if t_eval is not None:
        te = t_eval
        cap_out = te.size + 1
        stride = 1
        n_est += te.size
    else:
        te = np.empty(0)
        stride = max(1, int(math.ceil(n_est / _MAX_OUT_RK4)))
        cap_out = n_est // stride + 3
    if n_est > max_steps * 2 + 10:
        n_est = max_steps * 2 + 10
    cap_ev = 4096
    vtol = 1e-13 * float(np.max(seg_V))
    while True:
        r = K.run_traj(par, not inertia, stick, coupled, y.copy(), phase, t_end, dt, seg_t, seg_V,
                       hold, te, stride, cap_out, cap_ev, max_steps, vtol)
        (out_t, out_y, out_ph, n_out, ev_t, ev_k, ev_y, ev_r, n_ev, kst, status, t_last, st) = r
        if status == K.ERR_EVBUF:
            cap_ev *= 8
            continue
        break
    if status == K.ERR_NONFINITE:
        _raise_nonfinite(p, inertia, t_last, st, "rk4", dt, stick)
    stats = {"n_steps": int(kst[0]), "n_rhs_evals": int(kst[1]), "n_rejected": 0}
    msg = "success"
    if status == K.ERR_MAXSTEPS:
        msg = f"max_steps = {max_steps} reached at t = {t_last:.6g} s (partial result)"
    elif status == K.ERR_CHATTER:
        msg = f"more than {K._EVLOC} transitions inside one step at t = {t_last:.6g} s (chattering); partial result"
    tg = out_t[:n_out]
    Yg = out_y[:n_out]
    sg = out_ph[:n_out] != K.SLIDE
    trans = [(float(ev_t[i]), _KIND[int(ev_k[i])], float(ev_r[i])) for i in range(n_ev)]
    if t_eval is None and n_ev:
        te_ = ev_t[:n_ev]
        tt = np.concatenate([te_, tg])
        YY = np.concatenate([ev_y[:n_ev], Yg])
        ss = np.concatenate([ev_k[:n_ev] != K.EV_SLIP, sg])
        order = np.argsort(tt, kind="stable")
        tg, Yg, sg = tt[order], YY[order], ss[order]
    return tg, Yg, sg, trans, stats, msg


class _Counter:
    def __init__(self, f):
        self.f = f
        self.n = 0

    def __call__(self, t, y):
        self.n += 1
        return self.f(t, y)


def _run_scipy(p, par, inertia, stick, coupled, y, phase, t_end, seg_t, seg_V, hold,
               t_eval, max_steps, method, rtol, atol):
    from scipy import integrate as si
    from scipy.optimize import brentq

    cls = {"rk45": si.RK45, "dop853": si.DOP853, "radau": si.Radau, "bdf": si.BDF}[method]
    implicit = method in ("radau", "bdf")
    qs = not inertia
    F0 = p.F_d + p.beta * p.z_m / p.R
    if atol is None:
        scale = np.array([F0 / p.k, float(np.max(seg_V)), p.z_m])
        atol_v = rtol * scale
    else:
        atol_v = np.broadcast_to(np.asarray(atol, dtype=float), (3,)).copy()
        if not np.all(np.isfinite(atol_v)) or np.any(atol_v <= 0):
            raise ParameterError(f"atol = {atol!r}: need finite values > 0 (scalar or per (s, v, z))")
    if qs:
        atol_v = atol_v[[0, 2]]

    Vbox = [float(seg_V[0])]
    if qs:
        def f(t, yy):
            a, _, c = K.rhs(par, True, coupled, Vbox[0], yy[0], 0.0, yy[1])
            return np.array([a, c])

        def jac(t, yy):
            return _jacobian(p, (yy[0], 0.0, yy[1]), False)

        def full(yy):
            return np.array([yy[0], float(K.v_qs(par, yy[0], yy[1])), yy[1]])

        def red(Y3):
            return np.array([Y3[0], Y3[2]])

        def vel(yy):
            return float(K.v_qs(par, yy[0], yy[1]))
    else:
        def f(t, yy):
            return np.array(K.rhs(par, False, coupled, Vbox[0], yy[0], yy[1], yy[2]))

        def jac(t, yy):
            return _jacobian(p, yy, True)

        def full(yy):
            return np.asarray(yy, dtype=float).copy()

        def red(Y3):
            return np.asarray(Y3, dtype=float).copy()

        def vel(yy):
            return float(yy[1])

    fc = _Counter(f)
    n_steps = 0
    n_att_expl = 0
    n_dense = 0
    nfev_solver = 0
    ts, Ys, Ss = [0.0], [y.copy()], [phase != K.SLIDE]
    trans = []
    ie = 0
    if t_eval is not None:
        ts, Ys, Ss = [], [], []
        while ie < t_eval.size and t_eval[ie] <= 0.0:
            ts.append(0.0)
            Ys.append(y.copy())
            Ss.append(phase != K.SLIDE)
            ie += 1
    status = "success"
    t = 0.0
    bounds = sorted({float(b) for b in list(seg_t[1:]) + [hold, t_end] if 0.0 < b <= t_end})
    iseg = 0
    held = phase == K.HOLD
    dt_stuck = t_end / _STUCK_SAMPLES
    state = y.copy()

    def emit_eval_upto(t1, fun_state, include_end=True):
        nonlocal ie
        if t_eval is None:
            return
        while ie < t_eval.size and (t_eval[ie] < t1 or (include_end and t_eval[ie] <= t1)):
            ts.append(float(t_eval[ie]))
            Ys.append(fun_state(t_eval[ie]))
            Ss.append(phase != K.SLIDE)
            ie += 1

    while t < t_end and status == "success":
        tb = next(b for b in bounds if b > t)
        if held:
            tb = t_end
        V = float(seg_V[iseg]) if not held else 0.0
        Vbox[0] = V
        if phase == K.SLIDE:
            solver = cls(fc, t, red(state), tb, rtol=rtol, atol=atol_v,
                         **({"jac": jac} if implicit else {}))
            e_old = vel(red(state))
            event = None
            n_dense_0 = n_dense
            while solver.status == "running":
                t_old = solver.t
                y_old = solver.y.copy()
                with np.errstate(invalid="ignore", over="ignore", divide="ignore"):
                    msg = solver.step()  # rejected trial stages may overflow; accepted states are checked
                if solver.status == "failed":
                    status = f"{method} failed at t = {solver.t:.6g} s: {msg}"
                    break
                n_steps += 1
                y_new = solver.y
                if not np.all(np.isfinite(y_new)):
                    _raise_nonfinite(p, inertia, t_old if np.all(np.isfinite(y_old)) else solver.t,
                                     full(y_old) if np.all(np.isfinite(y_old)) else y_new, method, None, stick)
                e_new = vel(y_new)
                if not math.isfinite(e_new):
                    _raise_nonfinite(p, inertia, solver.t, full(y_new), method, None, stick)
                sol = None
                if stick and e_new <= 0.0:
                    sol = solver.dense_output()
                    n_dense += 1
                    if e_old <= 0.0:
                        te_ = t_old
                    else:
                        def ef(tt_, sol=sol):
                            return vel(sol(tt_))
                        te_ = brentq(ef, t_old, solver.t, xtol=1e-15 * max(abs(solver.t), 1e-300),
                                     rtol=4 * np.finfo(float).eps, maxiter=200)
                    ye = full(sol(te_) if te_ > t_old else y_old)
                    event = (te_, ye)
                if t_eval is not None:
                    t1 = event[0] if event is not None else solver.t
                    if ie < t_eval.size and t_eval[ie] <= t1:
                        if sol is None:
                            sol = solver.dense_output()
                            n_dense += 1
                        emit_eval_upto(t1, lambda tq, sol=sol: full(sol(tq)))
                if event is not None:
                    break
                if t_eval is None:
                    ts.append(float(solver.t))
                    Ys.append(full(y_new))
                    Ss.append(False)
                e_old = e_new
                if n_steps >= max_steps and solver.status == "running":
                    status = f"max_steps = {max_steps} reached at t = {solver.t:.6g} s (partial result)"
                    break
            nfev_solver += solver.nfev
            if method == "rk45":
                n_att_expl += (solver.nfev - 2) / 6.0
            elif method == "dop853":
                n_att_expl += (solver.nfev - 2 - 3 * (n_dense - n_dense_0)) / 12.0
            if status != "success":
                state = full(solver.y)
                t = solver.t
                break
            if event is None:
                t = solver.t
                state = full(solver.y)
            else:
                te_, ye = event
                resid = ye[1]
                ye[1] = 0.0
                g = float(K.g_static(par, ye[0], ye[2]))
                if qs:
                    stay = float(K.stuck_dg(par, coupled, V, ye[0], ye[2])) > 0.0 and g >= 0.0
                else:
                    stay = g >= 0.0
                if stay and te_ == t_old and e_old <= 0.0:
                    stay = False
                t = te_
                state = ye
                if stay:
                    if qs:
                        state[1] = max(float(K.v_qs(par, ye[0], ye[2])), 0.0)
                else:
                    phase = K.STUCK
                    trans.append((t, "stick", float(resid)))
                    if t_eval is None:
                        ts.append(t)
                        Ys.append(state.copy())
                        Ss.append(True)
        elif phase == K.STUCK or phase == K.HOLD:
            s0, z0 = state[0], state[2]
            T = tb - t
            tr = -1.0 if phase == K.HOLD else float(K.release_time(par, coupled, V, s0, z0, T))
            t1 = t + (tr if tr >= 0 else T)
            t0 = t

            def stuck_at(tq, s0=s0, z0=z0, t0=t0, V=V):
                sq, zq = K.stuck_state(par, coupled, V, s0, z0, float(tq) - t0)
                return np.array([sq, 0.0, zq])
            emit_eval_upto(t1, stuck_at, include_end=tr < 0)
            if t_eval is None:
                nsamp = int(math.ceil((t1 - t0) / dt_stuck))
                for j in range(1, nsamp):
                    tq = t0 + (t1 - t0) * j / nsamp
                    ts.append(tq)
                    Ys.append(stuck_at(tq))
                    Ss.append(True)
            state = stuck_at(t1)
            t = t1
            if tr >= 0:
                phase = K.SLIDE
                if qs:
                    state[1] = max(float(K.v_qs(par, state[0], state[2])), 0.0)
                trans.append((t, "slip", float(K.g_static(par, state[0], state[2]))))
                if t_eval is None:
                    ts.append(t)
                    Ys.append(state.copy())
                    Ss.append(False)
            elif t_eval is None and not (t >= tb and tb in bounds and tb < t_end and not held):
                ts.append(t)
                Ys.append(state.copy())
                Ss.append(True)
        # boundary switches
        if t >= tb and not held:
            if iseg + 1 < len(seg_t) and t >= seg_t[iseg + 1]:
                iseg += 1
            if t >= hold:
                held = True
                phase = K.HOLD
                state[1] = 0.0
                trans.append((t, "hold", 0.0))
                if t_eval is None:
                    ts.append(t)
                    Ys.append(state.copy())
                    Ss.append(True)
    if t_eval is not None and status == "success":
        # remaining requested times at t_end
        while ie < t_eval.size:
            ts.append(float(t_eval[ie]))
            Ys.append(state.copy())
            Ss.append(phase != K.SLIDE)
            ie += 1
    n_rej = None
    if not implicit:
        n_rej = max(0, int(round(n_att_expl)) - n_steps)
    stats = {"n_steps": n_steps, "n_rhs_evals": fc.n, "n_rejected": n_rej}
    if implicit:
        stats["n_rejected_note"] = "scipy's implicit solvers do not report rejected steps"
    return np.array(ts), np.array(Ys).reshape(-1, 3), np.array(Ss, dtype=bool), trans, stats, status



# --------------------------------------------------------------------------- batch
_FIELDS = ("nu", "eta", "m", "R", "z_m", "beta", "k", "V", "F_d", "A")


def simulate_batch(params: Params, t_end, *, dt=None, start: str = "rest", dz=0.0,
                   inertia: bool | None = None, stick: bool = True, transient: float = 0.5,
                   max_steps: int = 100_000_000, progress: bool = False, chunk: int | None = None,
                   check_stability: bool = True, **overrides) -> dict:
    """Summaries of many parameter points, integrated at once (numba RK4, parallel).

    Each point is integrated with the fixed-step hybrid RK4 of :func:`simulate`
    (``method="rk4"``, constant drive) and classified on the fly with the rule
    of :func:`granfric.summarize` (same transient window); no trajectory is stored.

    Parameters
    ----------
    params : Params
        Base parameters.
    t_end : float or array_like
        Duration per point (s), broadcast with the overrides.
    dt : float or array_like, optional
        RK4 step per point; default :func:`default_dt` of each point.
    start : {"rest", "fixed_point"}
        Initial state: at rest, compacted and unstretched (0, 0, 0), or the
        fixed point with z shifted by ``dz`` (fig:f5/fig:f7 captions use dz = -epsilon).
    dz : float or array_like
        Perturbation of z for ``start="fixed_point"`` (m), broadcast.
    inertia : bool, optional
        None: per point ``m > 0``.  False: quasi-static everywhere.
    stick, transient, max_steps
        As in :func:`simulate` / :func:`summarize`; max_steps is per point.
    progress : bool
        Show a tqdm progress bar over chunks of points.
    chunk : int, optional
        Points per parallel call (default: all at once, or ~50 chunks with progress).
    check_stability : bool
        With a given ``dt``: refuse a step outside the RK4 stability region
        (:func:`check_rk4_step`, raises :class:`IntegrationError` naming the point).
    **overrides : array_like
        Parameter arrays (any field of :class:`Params`), broadcast together,
        e.g. ``simulate_batch(p, 20.0, k=K, V=VV)`` with ``K, VV = np.meshgrid(...)``.

    Returns
    -------
    dict of ndarray, shaped like the broadcast inputs
        ``regime`` (str: "steady", "stick-slip", "oscillating" or "failed"),
        ``period``, ``spring_force_min``, ``spring_force_max``, ``v_max``,
        ``n_slips``, ``stick_fraction``, ``z_min``, ``z_max`` (NaN where
        undefined or failed), ``status`` (str, "success" or the failure),
        ``n_steps``, ``dt``, and the broadcast inputs under their own names.
    """
    unknown = sorted(set(overrides) - set(_FIELDS))
    if unknown:
        raise ParameterError(f"unknown parameter {unknown[0]!r}; valid parameters: {', '.join(_FIELDS)}")
    if start not in ("rest", "fixed_point"):
        raise ParameterError(f"start = {start!r}; valid values: rest, fixed_point")
    if not (0.0 <= float(transient) < 1.0):
        raise ParameterError(f"transient = {transient!r}: need 0 <= transient < 1")
    names = list(overrides)
    arrs = [np.asarray(overrides[n], dtype=float) for n in names]
    te_a = np.asarray(t_end, dtype=float)
    dz_a = np.asarray(dz, dtype=float)
    dt_a = None if dt is None else np.asarray(dt, dtype=float)
    shape = np.broadcast_shapes(*(a.shape for a in arrs), te_a.shape, dz_a.shape,
                                () if dt_a is None else dt_a.shape)
    n = int(np.prod(shape)) if shape else 1
    flat = {nm: np.broadcast_to(a, shape).ravel() for nm, a in zip(names, arrs)}
    te_f = np.broadcast_to(te_a, shape).ravel()
    dz_f = np.broadcast_to(dz_a, shape).ravel()
    if not np.all(np.isfinite(te_f) & (te_f > 0)):
        raise ParameterError("t_end must be finite and > 0 at every point")
    dt_f = None if dt_a is None else np.broadcast_to(dt_a, shape).ravel()
    if dt_f is not None and not np.all(np.isfinite(dt_f) & (dt_f > 0)):
        raise ParameterError("dt must be finite and > 0 at every point")
    pars = np.empty((n, 21))
    y0s = np.zeros((n, 3))
    phases = np.zeros(n, dtype=np.int64)
    qs = np.zeros(n, dtype=np.bool_)
    cpl = np.zeros(n, dtype=np.bool_)
    dts = np.empty(n)
    for i in range(n):
        p = params.replace(**{nm: float(flat[nm][i]) for nm in names}) if names else params
        inert = (p.m > 0) if inertia is None else bool(inertia)
        if inert and p.m == 0:
            raise ParameterError(f"inertia=True needs m > 0 (point {i} has m = 0)")
        pars[i] = K.pack(p)
        qs[i] = not inert
        cpl[i] = p.A != 0.0
        if dt_f is None:
            dts[i] = default_dt(p, te_f[i], inertia=inert)
        else:
            dts[i] = dt_f[i]
            if check_stability:
                check_rk4_step(p, dts[i], inertia=inert, where=f" at point {i}")
        if start == "fixed_point":
            y = fixed_point_state(p, dz_f[i])
            if p.A == 0.0 and not (0.0 <= y[2] <= p.z_m):
                raise ParameterError(f"point {i}: z_c + dz = {y[2]!r} m outside [0, z_m]")
            if qs[i]:
                y[1] = float(K.v_qs(pars[i], y[0], y[2]))
            y0s[i] = y
            phases[i] = K.SLIDE
        else:
            phases[i] = K.STUCK if stick else K.SLIDE
    t_trs = float(transient) * te_f
    vtols = 1e-13 * pars[:, 9]
    if chunk is None:
        chunk = n if not progress else max(1, -(-n // 50))
    res = np.empty((n, 12))
    starts = range(0, n, chunk)
    if progress:
        from tqdm import tqdm
        starts = tqdm(starts, total=len(starts), unit="chunk", desc="simulate_batch")
    import numba
    prev_chunk = numba.set_parallel_chunksize(1)   # dynamic schedule: points differ in cost
    try:
        for a in starts:
            b = min(n, a + chunk)
            # costliest points first (longest-processing-time order) for the dynamic schedule
            order = np.argsort(-(te_f[a:b] / dts[a:b]), kind="stable").astype(np.int64)
            res[a:b] = K.run_batch(pars[a:b], qs[a:b], bool(stick), cpl[a:b], y0s[a:b], phases[a:b],
                                   te_f[a:b], dts[a:b], t_trs[a:b], vtols[a:b], int(max_steps), order)
    finally:
        numba.set_parallel_chunksize(prev_chunk)
    from granfric.simulation.summary import REGIME_NAMES
    status_names = {K.OK: "success", K.ERR_NONFINITE: "non-finite state",
                    K.ERR_MAXSTEPS: "max_steps reached", K.ERR_CHATTER: "chattering"}
    out = {
        "regime": np.array([REGIME_NAMES[int(c)] for c in res[:, 0]]).reshape(shape),
        "period": res[:, 1].reshape(shape),
        "spring_force_min": res[:, 2].reshape(shape),
        "spring_force_max": res[:, 3].reshape(shape),
        "v_max": res[:, 4].reshape(shape),
        "n_slips": np.where(np.isfinite(res[:, 5]), res[:, 5], -1).astype(int).reshape(shape),
        "stick_fraction": res[:, 6].reshape(shape),
        "z_min": res[:, 7].reshape(shape),
        "z_max": res[:, 8].reshape(shape),
        "status": np.array([status_names[int(c)] for c in res[:, 9]]).reshape(shape),
        "n_steps": res[:, 10].astype(np.int64).reshape(shape),
        "dt": dts.reshape(shape),
    }
    for nm in names:
        out[nm] = flat[nm].reshape(shape)
    out["t_end"] = te_f.reshape(shape)
    return out
