r"""Periodic orbits of any model file, by Newton on the return map of the section ``v = V``, ``dv/dt > 0``.

For the parameters ``p`` of a model file (the paper's :class:`~granfric.model.params.Params`
are those of the file ``lzh``) the state is ``y = (s, v, q...)``.  On the section
:math:`\Sigma = \{v = V,\ \dot v > 0\}` (the slider overtakes the drive: crossed once per
period by the smooth cycles around steady sliding and, in its slip, by a stick-slip cycle) a
point is ``x = (s, q...)``, and the return map :math:`\mathcal P(x)` is the state at the next
crossing, reached after the return time :math:`T(x)`.  Both come from one run of the compiled
engine (:mod:`granfric.simulation.engine`) that stops at the located crossing, with the model's
real stick phase where it can stick.  A cycle is a zero of (Eq. C1)

.. math:: \mathcal P(x) - x = 0,

solved by Newton's method with the Jacobian :math:`D\mathcal P` from the engine's variational
equations (:func:`~granfric.simulation.engine.sensitivity.model_sensitivity`, the jumps at stick
and release included) over the return time: with :math:`\Phi = \partial y(T)/\partial y(0)`,
:math:`S = \partial y(T)/\partial p` and the field :math:`f = f(y(T))`, the crossing moves by
:math:`dT = (dV - e_v^T dy(T)) / f_v`, so (Eq. C2)

.. math::

    D_{y_0}\mathcal P = \Big(I - \frac{f e_v^T}{f_v}\Big)\Phi,\quad
    D_p\mathcal P = \Big(I - \frac{f e_v^T}{f_v}\Big)\big(S + [p = V]\,\Phi e_v\big) + [p = V]\frac{f}{f_v},
    \quad D T = \frac{[p = V] - e_v^T(\ldots)}{f_v}

(``p = V`` moves the start ``(s, V, q...)`` and the section level with the drive), restricted to
the rows and columns of ``(s, q...)``.  The Floquet multipliers of the cycle are the eigenvalues
of :math:`D\mathcal P` at the solution (the trivial multiplier 1 of the flow direction is off the
section; a stick-slip cycle has one multiplier 0 from the collapse of ``v`` at the stick, which
the section map does not carry either).  A multiplier within :attr:`Cycle.multiplier_tol` of the
unit circle leaves ``stable`` undecided (None).
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np

from granfric.analysis.hopf import jacobian_at, steady_values
from granfric.model.errors import GranfricError
from granfric.model.params import ParameterError
from granfric.model.spec import Model, ModelParams
from granfric.simulation.codes import EV_SLIP, EV_STICK, SLIDE, ST_OK, VTOL_REL
from granfric.simulation.engine import driver
from granfric.simulation.engine.field_code import CompiledField, compiled_field
from granfric.simulation.engine.hybrid import EV_EXTREMUM, EV_SECTION
from granfric.simulation.engine.sensitivity import model_sensitivity
from granfric.simulation.engine_run import default_atol, resolve_method

__all__ = ["CYCLE_RTOL", "NEWTON_XTOL", "Cycle", "CycleError", "MapDerivatives", "SectionMap", "check_inertial",
           "find_cycle", "map_derivatives", "measure_cycle", "return_map", "section_map", "settle_guess"]

#: relative tolerance of the return map's runs and of their variational equations
CYCLE_RTOL = 1e-11
#: Newton stops when the correction is below this, in units of each variable's scale plus its size ...
NEWTON_XTOL = 1e-9
#: ... or gives up after this many iterations
NEWTON_MAXITER = 14
#: the multipliers' accuracy in units of rtol: the global error of the variational equations over a period
MULTIPLIER_ERR = 1e3
#: an orbit whose velocity swings by less than this fraction of V about V is steady sliding (which lies on
#: the section), not a cycle
MIN_AMPLITUDE = 1e-4
#: longest return time searched, in periods of the guess (a run that finds no crossing by then fails)
MAX_RETURN_FACTOR = 4.0
#: the return is the first crossing after this fraction of the guessed period: a start next to a point where
#: the orbit touches the section (a stick-slip cycle's v = V just after the release) may cross it again at once
RETURN_AFTER = 0.5
#: default settling time of the run that gives the first guess, in periods of the least damped linear mode
SETTLE_PERIODS = 200.0
#: relative perturbation of the stretch s of steady sliding that starts that run
PERTURBATION = 1e-3


class CycleError(GranfricError, RuntimeError):
    """No periodic orbit was found from the given start (the message says why): a search that did not
    succeed, not a bad parameter (that is a :class:`~granfric.model.params.ParameterError`)."""


@dataclass(frozen=True, eq=False)
class Cycle:
    """A periodic orbit on the section ``v = V``, ``dv/dt > 0`` (SI units).

    Attributes
    ----------
    params : ModelParams
        The values of the orbit (``params.model`` its model).
    y0 : ndarray
        The state ``(s, V, q...)`` where the orbit crosses the section.
    period : float
        The return time T (s).
    kind : str
        ``"smooth"`` (the slider never stops) or ``"stick-slip"``.
    events : list of (float, str)
        Stick and release events in ``(0, T)`` (time from ``y0``, s).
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
    jacobian : ndarray (n - 1, n - 1)
        :math:`D\\mathcal P`, the return map's Jacobian in ``(s, q...)`` (Eq. C2).
    multipliers : ndarray of complex
        Its eigenvalues, the nontrivial Floquet multipliers, by decreasing modulus.
    stable : bool or None
        True: every multiplier inside the unit circle by more than ``multiplier_tol``; False: one
        outside by more; None: undecided (next to a Hopf point, a fold or a period doubling).
    multiplier_tol : float
        The accuracy of the multipliers, :data:`MULTIPLIER_ERR` ``rtol``.
    residual : float
        ``max_i |P(x)_i - x_i| / scale_i``.
    t, y : ndarray
        One period sampled at every step, from the section to the section.
    stats : dict
        ``newton_iterations``, ``method``, ``rtol``, ``wall_time`` (s).
    """

    params: ModelParams
    y0: np.ndarray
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
    jacobian: np.ndarray
    multipliers: np.ndarray
    stable: bool | None
    multiplier_tol: float
    residual: float
    t: np.ndarray
    y: np.ndarray
    stats: dict = field(default_factory=dict)

    @property
    def model(self) -> Model:
        """The model file of the orbit."""
        return self.params.model

    @property
    def amplitude_v(self) -> float:
        """The velocity half-range ``(v_max - v_min) / 2`` (m/s)."""
        return 0.5 * (self.v_max - self.v_min)

    @property
    def grazing_distance(self) -> float:
        """Signed distance to grazing: ``v_min / V`` for a smooth orbit, ``-stuck_time / T`` for stick-slip."""
        if self.kind == "stick-slip":
            return -self.stuck_time / self.period
        return self.v_min / self.params["V"]

    def to_json(self) -> dict:
        """A JSON-ready summary (SI units; multipliers as ``[re, im]`` pairs, the section state by name)."""
        names = ("s", "v", *self.model.state)
        return dict(period=self.period, amplitude=self.amplitude, spring_force_min=self.spring_force_min,
                    spring_force_max=self.spring_force_max, v_min=self.v_min, v_max=self.v_max, kind=self.kind,
                    stable=self.stable, stuck_time=self.stuck_time,
                    section_state=dict(zip(names, map(float, self.y0))),
                    multipliers=[[float(m.real), float(m.imag)] for m in self.multipliers],
                    residual=self.residual, **{k: v for k, v in self.stats.items() if k != "wall_time"})


# ---------------------------------------------------------------------------
# the return map and its derivatives
# ---------------------------------------------------------------------------
@dataclass(frozen=True, eq=False)
class SectionMap:
    """What :func:`return_map` needs besides the point: compiled field, packed values, tolerances."""

    params: ModelParams
    cf: CompiledField
    par: np.ndarray
    atol: np.ndarray
    scale: np.ndarray
    method: str
    rtol: float

    @property
    def section_scale(self) -> np.ndarray:
        """The scales of ``x = (s, q...)``: those of steady sliding (:func:`default_atol` over rtol)."""
        return np.delete(self.scale, 1)

    def point(self, x: np.ndarray) -> np.ndarray:
        """The state ``(s, V, q...)`` of the section point ``x = (s, q...)``."""
        return np.concatenate([x[:1], [self.params["V"]], x[1:]])


def check_inertial(p: ModelParams) -> None:
    """Refuse quasi-static values: the section ``v = V`` and the stick phase are those of the inertial flow."""
    if not p["m"] > 0:
        raise ParameterError(f"m = {p['m']!r} kg: cycles are solved for in the inertial model (m > 0)")


def section_map(p: ModelParams, method: str = "auto", rtol: float = CYCLE_RTOL) -> SectionMap:
    """The return map's setup at ``p`` (``m > 0``: cycles of the inertial flow)."""
    check_inertial(p)
    model = p.model
    y_ss, _route = steady_values(p)
    scale = default_atol(model, p, y_ss, 1.0)
    cf = compiled_field(model)
    name = resolve_method(model, p, method, rtol, periodic=True)
    return SectionMap(p, cf, cf.pack(p), rtol * scale, scale, name, rtol)


def _run(mp: SectionMap, y: np.ndarray, t_end: float, count: int, t_after: float = 0.0) -> driver.HybridRun:
    """The engine from ``y`` (sliding) until the ``count``-th crossing of the section after ``t_after``."""
    V = mp.params["V"]
    return driver.run(mp.cf, mp.par, y, SLIDE, t_end, mp.method, mp.rtol, mp.atol, np.array([0.0]),
                      np.array([V]), np.inf, None, 50_000_000, VTOL_REL * V, section=(V, count, t_after))


def return_map(mp: SectionMap, x: np.ndarray, T_guess: float, returns: int = 1
               ) -> tuple[np.ndarray, float, driver.HybridRun]:
    """``(P(x), T(x), run)``: the next crossing of the section from ``x = (s, q...)`` on it.

    With ``returns = n``: the ``n``-th iterate of the map, its return time (``T_guess`` is that of the
    ``n`` returns) and the run through them; the first return is looked for after
    :data:`RETURN_AFTER` of ``T_guess / n``.
    """
    r = _run(mp, mp.point(x), MAX_RETURN_FACTOR * T_guess, returns, t_after=RETURN_AFTER * T_guess / returns)
    if r.status != ST_OK or np.count_nonzero(r.ev_kind == EV_SECTION) < returns:
        raise CycleError(f"model {mp.params.model.name!r}: no return to the section v = V within "
                         f"{MAX_RETURN_FACTOR:g} x {T_guess:.6g} s from s = {x[0]:.6g} m (status {r.status}): "
                         "the start is not near a cycle")
    return np.delete(r.y[-1], 1), float(r.t[-1]), r


@dataclass(frozen=True)
class MapDerivatives:
    """The return map's first derivatives at a point (Eq. C2), in ``(s, q...)``, unscaled.

    ``DP`` (nx, nx), ``dT_dx`` (nx,), ``dP_dp`` (nx, np), ``dT_dp`` (np,) for the parameters ``names``.
    """

    DP: np.ndarray
    dT_dx: np.ndarray
    dP_dp: np.ndarray
    dT_dp: np.ndarray
    names: tuple[str, ...]


def map_derivatives(mp: SectionMap, x: np.ndarray, T: float, names: tuple[str, ...] = ()) -> MapDerivatives:
    """Eq. C2 at ``x`` with return time ``T``, from one run of the variational equations over ``T``."""
    p = mp.params
    sens = model_sensitivity(p.model, p, T, params=names, y0=mp.point(x), method=mp.method, rtol=mp.rtol,
                             t_eval=np.array([T]))
    Phi, S, y1 = sens.Phi[-1], sens.S[-1], sens.y[-1]
    f = np.empty(y1.size)
    mp.cf.slide(np.ascontiguousarray(y1), mp.par, float(p["V"]), f)
    n = y1.size
    keep = np.delete(np.arange(n), 1)
    proj = np.eye(n) - np.outer(f, np.eye(n)[1]) / f[1]
    dyp, dTp = np.empty((n, len(names))), np.empty(len(names))
    for j, name in enumerate(names):
        is_V = 1.0 if name == "V" else 0.0
        col = S[:, j] + is_V * Phi[:, 1]
        dyp[:, j] = proj @ col + is_V * f / f[1]
        dTp[j] = (is_V - col[1]) / f[1]
    return MapDerivatives(DP=(proj @ Phi)[np.ix_(keep, keep)], dT_dx=(-Phi[1] / f[1])[keep], dP_dp=dyp[keep],
                          dT_dp=dTp, names=tuple(names))


# ---------------------------------------------------------------------------
# the cycle
# ---------------------------------------------------------------------------
def _events(run: driver.HybridRun) -> tuple[list, list]:
    sel = np.flatnonzero((run.ev_kind == EV_STICK) | (run.ev_kind == EV_SLIP))
    names = {EV_STICK: "stick", EV_SLIP: "slip"}
    return ([(float(run.ev_t[i]), names[int(run.ev_kind[i])]) for i in sel],
            [np.array(run.ev_y[i], dtype=float) for i in sel])


def measure_cycle(mp: SectionMap, x: np.ndarray, T: float, run: driver.HybridRun, DP: np.ndarray, *,
                  residual: float, stats: dict | None = None) -> Cycle:
    """The :class:`Cycle` of the section point ``x``: extremes and events of its run, multipliers of ``DP``."""
    p = mp.params
    ext = run.ev_kind == EV_EXTREMUM
    v = np.concatenate([run.y[:, 1], run.ev_y[ext, 1]])
    s = np.concatenate([run.y[:, 0], run.ev_y[ext, 0]])
    events, states = _events(run)
    stuck, t_stick = 0.0, None
    for t_ev, kind in events:
        if kind == "stick":
            t_stick = t_ev
        elif t_stick is not None:
            stuck, t_stick = stuck + t_ev - t_stick, None
    sticks = any(kind == "stick" for _t, kind in events) or bool(np.any(run.phase != SLIDE))
    mult = np.linalg.eigvals(DP)
    mult = mult[np.argsort(-np.abs(mult), kind="stable")]
    tol = MULTIPLIER_ERR * mp.rtol
    big = float(np.max(np.abs(mult)))
    stable = True if big < 1 - tol else (False if big > 1 + tol else None)
    fmin, fmax = p["k"] * float(s.min()), p["k"] * float(s.max())
    return Cycle(params=p, y0=mp.point(x), period=float(T), kind="stick-slip" if sticks else "smooth",
                 events=events, event_states=states, spring_force_min=fmin, spring_force_max=fmax,
                 amplitude=fmax - fmin, v_min=0.0 if sticks else float(v.min()), v_max=float(v.max()),
                 stuck_time=float(stuck), jacobian=np.array(DP), multipliers=mult, stable=stable,
                 multiplier_tol=tol, residual=float(residual), t=run.t, y=run.y,
                 stats=dict(stats or {}, method=mp.method, rtol=mp.rtol))


def _least_damped_period(p: ModelParams) -> float:
    lam = np.linalg.eigvals(jacobian_at(p))
    osc = lam[np.abs(lam.imag) > 0]
    if osc.size == 0:
        raise CycleError(f"model {p.model.name!r}: steady sliding has no oscillatory mode at these values; "
                         "give the settling time (settle=...) or a guess")
    return 2 * math.pi / float(np.abs(osc[np.argmax(osc.real)].imag))


def settle_guess(p: ModelParams, settle: float | None = None, y_start=None, *, method: str = "auto"
                 ) -> tuple[np.ndarray, float]:
    """``(x, T)``: the last section point and return time of a run of ``settle`` s.

    The run starts from ``y_start`` (sliding), or from steady sliding with its stretch perturbed by
    :data:`PERTURBATION`; ``settle`` defaults to :data:`SETTLE_PERIODS` periods of the least damped
    linear mode.
    """
    settle = SETTLE_PERIODS * _least_damped_period(p) if settle is None else float(settle)
    if not (math.isfinite(settle) and settle > 0):
        raise ParameterError(f"settle = {settle!r}: the settling time must be finite and > 0 (s)")
    mp = section_map(p, method, 1e-9)
    if y_start is None:
        y = np.array(steady_values(p)[0], dtype=float)
        y[0] *= 1.0 + PERTURBATION
    else:
        y = np.array(y_start, dtype=float)
    r = _run(mp, y, 10.0 * settle, 2, t_after=settle)
    sec = np.flatnonzero(r.ev_kind == EV_SECTION)
    last = r.t >= (r.ev_t[sec[-2]] if sec.size >= 2 else np.inf)
    swing = float(np.max(np.abs(r.y[last, 1] - p["V"]))) / p["V"] if np.any(last) else 0.0
    if r.status != ST_OK or sec.size < 2 or swing < MIN_AMPLITUDE:
        raise CycleError(f"model {p.model.name!r}: the run does not cross v = V twice after {settle:.6g} s with a "
                         f"velocity swing above {MIN_AMPLITUDE:g} V: it settles (steady sliding is stable) or "
                         "stops; give a guess or a longer settling time")
    return np.delete(r.ev_y[sec[-1]], 1), float(r.ev_t[sec[-1]] - r.ev_t[sec[-2]])


def _start(p: ModelParams, guess, period, settle, method) -> tuple[np.ndarray, float]:
    if isinstance(guess, Cycle):
        return np.delete(guess.y0, 1), guess.period
    if guess is not None and period is not None:
        return np.delete(np.asarray(guess, dtype=float), 1), float(period)
    return settle_guess(p, settle, guess, method=method)


def find_cycle(p: ModelParams, guess=None, *, period: float | None = None, settle: float | None = None,
               method: str = "auto", rtol: float = CYCLE_RTOL) -> Cycle:
    """The periodic orbit at ``p`` through the section ``v = V`` (module docstring, Eq. C1).

    Parameters
    ----------
    p : ModelParams
        The values of a model file (the paper's ``Params`` among them), ``m > 0``.
    guess : Cycle, array_like, or None
        A cycle (at these or nearby values: its section point and period start Newton); a state
        ``(s, v, q...)`` (with ``period``: taken as on the section with that period; without: a
        run of ``settle`` s from it gives the start); None: a run from perturbed steady sliding
        (:func:`settle_guess`).
    period : float, optional
        Period guess (s) with a state ``guess``.
    settle : float, optional
        Length of the run that gives the start (s); default :data:`SETTLE_PERIODS` linear periods.
    method : str
        The engine's stepper (``auto``: explicit or stiff by the spectrum at steady sliding).
    rtol : float
        Tolerance of the return map's runs and of their variational equations.

    Returns
    -------
    Cycle

    Raises
    ------
    ParameterError
        ``m <= 0``, a bad settling time.
    CycleError
        No return to the section, Newton does not converge, or it converges to steady sliding
        (which lies on the section; the message says which).
    """
    t0 = time.perf_counter()
    check_inertial(p)
    x, T = _start(p, guess, period, settle, method)
    mp = section_map(p, method, rtol)
    base = mp.section_scale
    step, iterations = math.inf, 0
    while iterations < NEWTON_MAXITER:
        iterations += 1
        Px, T, run = return_map(mp, x, T)
        D = map_derivatives(mp, x, T)
        try:
            dx = np.linalg.solve(D.DP - np.eye(x.size), -(Px - x))
        except np.linalg.LinAlgError as exc:
            raise CycleError("the return map's Jacobian has a multiplier 1 (a fold of cycles?)") from exc
        x = x + dx
        step = float(np.max(np.abs(dx) / (base + np.abs(x))))
        if step < NEWTON_XTOL:
            break
    if not step < NEWTON_XTOL:
        raise CycleError(f"model {p.model.name!r}: Newton on the return map did not converge in {NEWTON_MAXITER} "
                         f"iterations (last correction {step:.3g} scales)")
    Px, T, run = return_map(mp, x, T)
    swing = float(np.max(np.abs(run.y[:, 1] - p["V"]))) / p["V"]
    if swing < MIN_AMPLITUDE:
        raise CycleError(f"model {p.model.name!r}: Newton converged to steady sliding, not a cycle (the orbit's "
                         f"velocity swings by {swing:.2g} of V); start nearer a cycle")
    D = map_derivatives(mp, x, T)
    stats = dict(newton_iterations=iterations, wall_time=time.perf_counter() - t0)
    return measure_cycle(mp, x, T, run, D.DP, residual=float(np.max(np.abs(Px - x) / (base + np.abs(x)))),
                         stats=stats)
