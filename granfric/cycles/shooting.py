r"""Periodic orbits of the hybrid stick-slip flow by shooting on a Poincaré section.

A cycle is found as a zero of the periodicity condition

.. math:: R(s_0, z_0, T) = \varphi_T(x_0) - x_0 = 0, \qquad x_0 = (s_0, V, z_0),

on the section :math:`\Sigma = \{v = V,\ \dot v > 0\}` (the slider overtakes the drive).  It is
crossed once per period by the small smooth cycles around steady sliding and by a stick-slip
cycle in its slip, so one section serves both kinds and the branch between them.  The flow
:math:`\varphi_T` is the inertial hybrid system with its real stick phase, and its state
transition matrix :math:`\Phi = \partial\varphi_T/\partial x_0` comes from the variational
equations integrated along it with a saltation matrix at every stick and release
(:func:`granfric.flow_sensitivity`), so Newton's matrix

.. math:: \partial R/\partial(s_0, z_0, T) = [\Phi e_s - e_s,\ \Phi e_z - e_z,\ f(\varphi_T(x_0))]

is exact to the integration tolerance.  The Floquet multipliers of the cycle are those of the
monodromy matrix :math:`M = \Phi`: one is 1 (the flow direction), a stick-slip cycle has one 0
(the stick collapses v), and the others are the eigenvalues of the Poincaré map on
:math:`\Sigma`, :math:`DP = (I - f\,e_v^T / f_v)\,M` restricted to ``(s, z)``.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np

from granfric.model.equations import numeric_rhs
from granfric.model.errors import GranfricError
from granfric.model.params import ParameterError, Params
from granfric.simulation.sensitivity import FlowSensitivity, flow_sensitivity
from granfric.simulation.stiffness import state_scales

__all__ = ["SHOOTING_METHODS", "Cycle", "CycleError", "find_cycle", "flow_end", "guess_from_run", "measure_cycle",
           "periodicity", "shooting_method", "stiff_flow"]

#: relative tolerance of the shooting flow (and of its variational equation)
SHOOT_RTOL = 1e-10
#: Newton stops when the scaled step is below this (states in units of :func:`state_scales`, T in periods)
NEWTON_XTOL = 1e-9
#: or when a step below this no longer halves (the floor set by the flow's tolerance, on an ill-conditioned
#: Newton matrix near a Hopf point or a fold, where a multiplier is close to 1)
NOISE_STEP = 1e-6
#: and gives up after this many iterations
NEWTON_MAXITER = 14
#: the flows of the shooting (:func:`shooting_method`)
SHOOTING_METHODS = ("auto", "dp8", "rodas4")
#: ``rodas4``: tolerance of the differenced runs and the relative size of their perturbations
FD_RTOL = 1e-12
FD_REL_STEP = 1e-6


class CycleError(GranfricError, RuntimeError):
    """No periodic orbit was found from the given start (the message says why): a search that did not
    succeed, not a bad parameter (that is a :class:`~granfric.model.params.ParameterError`)."""


@dataclass(frozen=True)
class Cycle:
    """A periodic orbit of the hybrid flow, solved for on the section ``v = V``, ``dv/dt > 0``.

    Attributes
    ----------
    params : Params
        The parameters of the orbit (SI).
    x0 : ndarray (3,)
        The state ``(s, V, z)`` where the orbit crosses the section (m, m/s, m).
    period : float
        Period T (s).
    kind : str
        ``"smooth"`` (the slider never stops) or ``"stick-slip"``.
    events : list of (float, str)
        Stick and release events in ``(0, T)`` (time from ``x0``, s).
    event_states : list of ndarray
        The state at each event.
    spring_force_min, spring_force_max : float
        Extremes of the spring force ``k s`` over the orbit (N).
    amplitude : float
        ``spring_force_max - spring_force_min`` (N).
    v_min, v_max : float
        Extremes of the slider velocity (m/s); ``v_min = 0`` for a stick-slip orbit.
    stuck_time : float
        Time at rest per period (s).
    monodromy : ndarray (3, 3)
        ``d phi_T / d x0`` with the saltations of the events.
    multipliers : ndarray of complex (2,)
        The nontrivial Floquet multipliers (eigenvalues of the Poincaré map), by decreasing modulus.
    stable : bool or None
        True: every nontrivial multiplier inside the unit circle by more than ``multiplier_tol``;
        False: one outside by more; None: undecided, a multiplier within ``multiplier_tol`` of the
        circle (next to a Hopf point, a fold or a period doubling).
    multiplier_tol : float
        The accuracy of the multipliers: ``1e3 rtol`` for the variational flow, ``10 FD_RTOL /
        FD_REL_STEP`` for the differenced one.
    residual : float
        ``max_i |phi_T(x0)_i - x0_i| / scale_i`` with the scales ``(F_0/k, V, z_m)``.
    stats : dict
        ``newton_iterations``, ``flow_runs``, ``wall_time`` (s), ``rtol``.
    """

    params: Params
    x0: np.ndarray
    period: float
    kind: str
    events: list
    event_states: list
    spring_force_min: float
    spring_force_max: float
    amplitude: float
    v_min: float
    v_max: float
    stuck_time: float
    monodromy: np.ndarray
    multipliers: np.ndarray
    stable: bool | None
    multiplier_tol: float
    residual: float
    stats: dict = field(default_factory=dict)

    @property
    def grazing_distance(self) -> float:
        """Signed distance to grazing: ``v_min / V`` for a smooth orbit, ``-stuck_time / T`` for stick-slip."""
        if self.kind == "stick-slip":
            return -self.stuck_time / self.period
        return self.v_min / self.params.V

    def to_json(self) -> dict:
        """A JSON-ready summary (SI units; multipliers as ``[re, im]`` pairs)."""
        return dict(period=self.period, amplitude=self.amplitude, spring_force_min=self.spring_force_min,
                    spring_force_max=self.spring_force_max, v_min=self.v_min, v_max=self.v_max, kind=self.kind,
                    stable=self.stable, stuck_time=self.stuck_time, x0=[float(a) for a in self.x0],
                    multipliers=[[float(m.real), float(m.imag)] for m in self.multipliers],
                    residual=self.residual)


def section_state(params: Params, s0: float, z0: float) -> np.ndarray:
    """The point ``(s0, V, z0)`` of the section."""
    return np.array([float(s0), float(params.V), float(z0)])


def shooting_method(params: Params, T: float, method: str = "auto") -> str:
    """The flow of the shooting: ``dp8`` (variational equations) or ``rodas4`` (differences of stiff runs).

    ``auto`` takes ``rodas4`` when the stiffness ratio over a period exceeds
    :data:`~granfric.simulation.methods.STIFF_RATIO` (an explicit step would be held at its
    stability bound for the whole period), else ``dp8``.
    """
    if method not in SHOOTING_METHODS:
        raise ParameterError(f"method = {method!r}: choose one of {', '.join(SHOOTING_METHODS)}")
    if method != "auto":
        return method
    from granfric.simulation.methods import STIFF_RATIO
    from granfric.simulation.stiffness import stiffness

    return "rodas4" if stiffness(params, T).ratio > STIFF_RATIO else "dp8"


def _stiff_final(params: Params, y0: np.ndarray, T: float, rtol: float, record: bool = False):
    """The state at T of the compiled RODAS4 hybrid run from ``y0`` (and the run itself when ``record``)."""
    from granfric.simulation.integrate import simulate

    r = simulate(params, T, y0=y0, method="rodas4", rtol=rtol, atol=rtol * state_scales(params),
                 n_out=None if record else 2)
    return np.array([r.s[-1], r.v[-1], r.z[-1]]), r


def stiff_flow(params: Params, x0: np.ndarray, T: float, rtol: float = SHOOT_RTOL) -> FlowSensitivity:
    """The flow to T and its state transition matrix by central differences of compiled RODAS4 runs.

    For stiff sets, where the explicit variational flow of :func:`granfric.flow_sensitivity`
    is held at its stability bound.  Each column is ``(phi(x0 + h e_j) - phi(x0 - h e_j)) / 2h``
    with ``h = FD_REL_STEP`` times the state's scale ``(F_0/k, V, z_m)`` and the runs at
    :data:`FD_RTOL`, so the matrix carries a relative error of about ``FD_RTOL / FD_REL_STEP``;
    the events are those of the central run.
    """
    y, r = _stiff_final(params, x0, T, rtol, record=True)
    sc = state_scales(params)
    stm = np.empty((3, 3))
    for j in range(3):
        h = np.zeros(3)
        h[j] = FD_REL_STEP * sc[j]
        stm[:, j] = (_stiff_final(params, x0 + h, T, FD_RTOL)[0] - _stiff_final(params, x0 - h, T, FD_RTOL)[0]) \
            / (2 * h[j])
    events = [(float(t), k) for t, k in r.transitions if k in ("stick", "slip")]
    states = [np.array([r.s[i], r.v[i], r.z[i]]) for i in (int(np.argmin(np.abs(r.t - t))) for t, _k in events)]
    return FlowSensitivity(t_end=float(T), y=y, stm=stm, events=events, event_states=states,
                           stats=dict(n_steps=int(r.stats.get("n_steps") or 0), rtol=rtol, fd_rtol=FD_RTOL,
                                      fd_rel_step=FD_REL_STEP))


def flow_end(params: Params, x0: np.ndarray, T: float, rtol: float = SHOOT_RTOL, method: str = "dp8") -> np.ndarray:
    """The state at T of the shooting flow ``method`` from ``x0`` (``rodas4``: one run, no differences)."""
    if method == "dp8":
        return flow_sensitivity(params, x0, T, rtol=rtol).y
    return _stiff_final(params, x0, T, rtol)[0]


def periodicity(params: Params, s0: float, z0: float, T: float, rtol: float = SHOOT_RTOL, method: str = "dp8"
                ) -> tuple[np.ndarray, np.ndarray, FlowSensitivity]:
    """The residual ``R = phi_T(x0) - x0`` and its Jacobian in ``(s0, z0, T)``.

    Parameters
    ----------
    method : {"dp8", "rodas4"}
        ``dp8``: the state transition matrix from the variational equations with saltations
        (:func:`granfric.flow_sensitivity`); ``rodas4``: from differences of stiff runs
        (:func:`stiff_flow`).

    Returns
    -------
    R : ndarray (3,)
    J : ndarray (3, 3)
        Columns ``dR/ds0``, ``dR/dz0``, ``dR/dT``.
    flow : FlowSensitivity
        The run (state transition matrix, events, saltations).
    """
    x0 = section_state(params, s0, z0)
    fs = flow_sensitivity(params, x0, T, rtol=rtol) if method == "dp8" else stiff_flow(params, x0, T, rtol)
    f_end = numeric_rhs(params)(fs.y).reshape(3)
    J = np.column_stack([fs.stm[:, 0] - np.eye(3)[:, 0], fs.stm[:, 2] - np.eye(3)[:, 2], f_end])
    return fs.y - x0, J, fs


def poincare_multipliers(params: Params, x0: np.ndarray, monodromy: np.ndarray) -> np.ndarray:
    """Eigenvalues of the Poincaré map on ``v = V`` at the fixed point ``x0``, by decreasing modulus."""
    f = numeric_rhs(params)(x0).reshape(3)
    if not f[1] > 0:
        raise CycleError(f"the orbit does not cross v = V upwards at x0 (dv/dt = {f[1]:.3g} m/s^2)")
    DP = (np.eye(3) - np.outer(f, np.eye(3)[1]) / f[1]) @ monodromy
    mu = np.linalg.eigvals(DP[np.ix_([0, 2], [0, 2])])
    return mu[np.argsort(-np.abs(mu), kind="stable")]


def measure_cycle(params: Params, x0: np.ndarray, T: float, flow: FlowSensitivity, *, rtol: float = SHOOT_RTOL,
                  residual: float = math.nan, stats: dict | None = None, method: str = "dp8") -> Cycle:
    """The :class:`Cycle` through ``x0`` with period ``T``: extremes (one run of ``simulate``), kind, multipliers."""
    from granfric.simulation.integrate import simulate

    r = simulate(params, T, y0=x0, method=method, rtol=rtol, atol=rtol * state_scales(params))
    ext = r.extrema.y if r.extrema is not None and len(r.extrema) else np.empty((0, 3))
    s_all = np.concatenate([r.s, ext[:, 0]])
    v_all = np.concatenate([r.v, ext[:, 1]])
    sticks = [e for e in flow.events if e[1] == "stick"]
    stuck = 0.0
    for (t_a, kind_a), (t_b, _kind_b) in zip(flow.events, flow.events[1:] + [(T, "end")]):
        if kind_a == "stick":
            stuck += t_b - t_a
    mu = poincare_multipliers(params, x0, flow.stm)
    tol = 1e3 * rtol if method == "dp8" else 10 * FD_RTOL / FD_REL_STEP
    big = float(np.max(np.abs(mu)))
    stable = True if big < 1 - tol else (False if big > 1 + tol else None)
    fmin, fmax = params.k * float(s_all.min()), params.k * float(s_all.max())
    return Cycle(params=params, x0=np.array(x0, dtype=float), period=float(T),
                 kind="stick-slip" if sticks else "smooth", events=list(flow.events),
                 event_states=[np.array(y) for y in flow.event_states], spring_force_min=fmin,
                 spring_force_max=fmax, amplitude=fmax - fmin, v_min=0.0 if sticks else float(v_all.min()),
                 v_max=float(v_all.max()), stuck_time=float(stuck), monodromy=np.array(flow.stm),
                 multipliers=mu, stable=stable, multiplier_tol=tol,
                 residual=float(residual), stats=dict(stats or {}))


def _scaled_residual(params: Params, R: np.ndarray) -> float:
    return float(np.max(np.abs(R) / state_scales(params)))


def newton_cycle(params: Params, s0: float, z0: float, T: float, *, rtol: float = SHOOT_RTOL,
                 xtol: float = NEWTON_XTOL, maxiter: int = NEWTON_MAXITER, method: str = "auto") -> Cycle:
    """Newton's method on the periodicity condition at fixed parameters, from ``(s0, z0, T)``.

    ``method``: the flow of the shooting (:func:`shooting_method`).

    Raises
    ------
    CycleError
        No convergence within ``maxiter`` iterations, a period that collapses, or a flow that fails.
    """
    t0 = time.perf_counter()
    sc = state_scales(params)
    u = np.array([s0, z0, T], dtype=float)
    T_ref = float(T)
    method = shooting_method(params, T_ref, method)
    prev = math.inf
    for it in range(1, maxiter + 1):
        try:
            R, J, fs = periodicity(params, u[0], u[1], u[2], rtol, method)
        except (RuntimeError, ParameterError) as exc:
            raise CycleError(f"shooting from s0 = {u[0]:.6g} m, z0 = {u[1]:.6g} m, T = {u[2]:.6g} s failed: "
                             f"{exc}") from exc
        try:
            du = np.linalg.solve(J, -R)
        except np.linalg.LinAlgError as exc:
            raise CycleError("the periodicity Jacobian is singular (a fixed point or a fold of cycles?)") from exc
        step = float(np.max(np.abs(du) / np.array([sc[0], sc[2], T_ref])))
        u = u + du
        if not (u[2] > 0.05 * T_ref and 0.0 <= u[1] <= params.z_m):
            raise CycleError(f"Newton left the admissible range (T = {u[2]:.3g} s, z0 = {u[1]:.3g} m) "
                             f"from the guess T = {T_ref:.6g} s")
        if step < xtol or (step < NOISE_STEP and step > 0.5 * prev):
            R, J, fs = periodicity(params, u[0], u[1], u[2], rtol, method)
            stats = dict(newton_iterations=it, flow_runs=it + 1, wall_time=time.perf_counter() - t0, rtol=rtol,
                         last_step=step, method=method)
            return measure_cycle(params, section_state(params, u[0], u[1]), u[2], fs, rtol=rtol,
                                 residual=_scaled_residual(params, R), stats=stats, method=method)
        prev = step
    raise CycleError(f"Newton did not converge in {maxiter} iterations (last scaled step {step:.3g}) "
                     f"from the guess T = {T_ref:.6g} s")


def guess_from_run(params: Params, y0, t_settle: float, *, rtol: float = 1e-9) -> tuple[float, float, float]:
    """A start ``(s0, z0, T)`` from the last two upward crossings of ``v = V`` of a run from ``y0``.

    Raises
    ------
    CycleError
        Fewer than two crossings after the first quarter of the run (it settles, or is too short).
    """
    from granfric.simulation.integrate import simulate

    n_out = int(min(max(20000, 200 * t_settle), 400000))
    r = simulate(params, t_settle, y0=y0, method="auto", rtol=rtol, n_out=n_out)
    d = r.v - params.V
    up = np.nonzero((d[:-1] < 0) & (d[1:] >= 0) & (r.t[:-1] > 0.25 * t_settle))[0]
    if len(up) < 2:
        raise CycleError(f"the run of {t_settle:g} s from y0 = {np.asarray(y0).tolist()} crosses v = V upwards "
                         f"{len(up)} times after its first quarter: it does not settle on a cycle")

    def at(i):
        w = -d[i] / (d[i + 1] - d[i])
        return tuple(a[i] + w * (a[i + 1] - a[i]) for a in (r.t, r.s, r.z))
    ta, sa, za = at(up[-2])
    tb, _sb, _zb = at(up[-1])
    return sa, za, tb - ta


def _default_settle(params: Params) -> float:
    """Forty periods of the linear oscillation at the fixed point (or 40 s when it has none)."""
    from granfric.analysis.numeric import eigenvalues

    lam = eigenvalues(params)
    om = float(np.max(np.abs(np.imag(lam))))
    return 40.0 * 2 * math.pi / om if om > 0 else 40.0


def find_cycle(params: Params, guess=None, *, period: float | None = None, settle: float | None = None,
               rtol: float = SHOOT_RTOL, method: str = "auto") -> Cycle:
    """Solve for a periodic orbit of the hybrid stick-slip flow (see the module docstring).

    Parameters
    ----------
    params : Params
        Inertial parameters (SI, ``m > 0``).
    guess : Cycle, array_like (3,), or None
        A cycle (at these or nearby parameters: its section point and period start Newton); a
        state ``(s, v, z)`` (with ``period``: taken as on the section with that period;
        without: a run of ``settle`` s from it gives the start); None: a run from the fixed
        point with z shifted by -0.4 um (the perturbation of fig:f7) gives the start.
    period : float, optional
        Period guess (s) with a state ``guess``.
    settle : float, optional
        Length of the run that gives the start (s); default 40 linear periods at the fixed point.
    rtol : float
        Tolerance of the shooting flow and its variational equation.
    method : {"auto", "dp8", "rodas4"}
        The flow of the shooting (:func:`shooting_method`): the variational equations on
        compiled DOP853 (``dp8``), or central differences of compiled RODAS4 runs for stiff sets.

    Returns
    -------
    Cycle

    Raises
    ------
    ParameterError
        Quasi-static parameters.
    CycleError
        No cycle from this start (the message says why).
    """
    if params.quasistatic:
        raise ParameterError("m = 0: cycles are solved for in the inertial model (m > 0)")
    if isinstance(guess, Cycle):
        s0, z0, T = guess.x0[0], guess.x0[2], guess.period
    elif guess is not None and period is not None:
        g = np.asarray(guess, dtype=float)
        s0, z0, T = g[0], g[2], float(period)
    else:
        from granfric.simulation.state import fixed_point_state

        y = fixed_point_state(params, dz=-0.4e-6) if guess is None else np.asarray(guess, dtype=float)
        s0, z0, T = guess_from_run(params, y, _default_settle(params) if settle is None else settle)
    return newton_cycle(params, s0, z0, T, rtol=rtol, method=method)
