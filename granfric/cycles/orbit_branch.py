r"""Branches of periodic orbits of any model file in one parameter, from a Hopf point (SI units).

The problem handed to the generic continuer (:mod:`granfric.cycles.continuer`) has the
unknowns :math:`w = (x/S_x,\ T/S_T,\ P/S_P)`: the section point :math:`x = (s, q\ldots)` on
:math:`\Sigma = \{v = V,\ \dot v > 0\}` (:mod:`granfric.cycles.orbit`), the return time ``T``
and the parameter ``P`` (any parameter of the model: its own, ``m``, ``k`` or ``V``), each over
its scale at the Hopf point: ``V / omega`` for ``s`` (the stretch swing of a velocity swing of V at
the Hopf frequency: the spring's steady stretch is far larger than its motion, and steps of it would
difference the map on the scale of the cycle itself), the state scales of steady sliding for ``q``
(:func:`granfric.simulation.model_run.default_atol`), the linear period and ``|P_H|``.
The equations are the periodicity of the return map and its return time (Eq. B1):

.. math::

    R(w) = \Big(\frac{\mathcal P(x; P) - x}{S_x},\ \frac{T(x; P) - T}{S_T}\Big) = 0,

with :math:`\mathcal P` and :math:`T(x; P)` from one run of the compiled engine to the located
crossing (:func:`granfric.cycles.orbit.return_map`).  The map is set up again for every value of
the parameter (:func:`granfric.cycles.orbit._setup`): continuing in ``V`` moves the section level
itself, the point ``x`` keeping its coordinates ``(s, q...)`` on the new section.  The Jacobian
has central differences of the map in each component of ``x`` and in ``P`` (steps
:data:`BRANCH_FD_STEP` of the scale, and of ``|P|``; the runs at :data:`BRANCH_RTOL`), and the column
``(0, ..., -1)`` in ``T``; the Floquet multipliers of a point are the eigenvalues of
``DP = R_x + I`` (scaling does not change them).

Start (Eq. B2).  The Hopf points ``P_H`` in the range are the sign changes of the real part
:math:`\alpha(P)` of the critical pair of steady sliding (:func:`critical_real_part`, Brent's
method).  The normal form there (:func:`granfric.analysis.lyapunov.lyapunov_core`: ``omega``, the
unit eigenvector ``q``, ``l1 = Re c1/omega``) gives the small cycles
:math:`y(t) = y^*(P) + 2\,\mathrm{Re}(w\,q)` of radius :math:`|w|^2 = -\alpha(P)/(\omega l_1)`;
the first one is taken at the velocity half-range ``amplitude V`` and corrected on the hyperplane
through it orthogonal to the secant from the Hopf point (the distance from the Hopf point is
kept, the parameter free: better conditioned than at a fixed parameter, where the radial
multiplier is ``1 - O(|w|^2)``).

Special points.  ``fold``: the parameter component of the tangent changes sign (a multiplier
crosses +1, the branch turns), located by Illinois in the arclength.  ``hopf``: the start, and
the end of a branch that shrinks back onto steady sliding: a point whose velocity swings by less
than :data:`~granfric.cycles.orbit.MIN_AMPLITUDE` of V about V is steady sliding (which lies on
the section), which the problem refuses; the branch ends there and its Hopf point is the nearest
sign change of :math:`\alpha`.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass, field, replace
from functools import cache

import numpy as np

from granfric.analysis.lyapunov import lyapunov_core
from granfric.analysis.model_stability import jacobian_at, steady_values
from granfric.analysis.normal_form import MultilinearForms
from granfric.cycles.continuer import ContinuationError, Settings, continue_branch
from granfric.cycles.orbit import (
    FD_REL_STEP,
    MIN_AMPLITUDE,
    NEWTON_XTOL,
    STABILITY_MARGIN,
    OrbitError,
    _Map,
    _setup,
    return_map,
)
from granfric.model.params import ParameterError
from granfric.model.spec import Model, ModelParams
from granfric.simulation.codes import SLIDE
from granfric.simulation.engine.hybrid import EV_EXTREMUM
from granfric.simulation.model_run import state_units

__all__ = ["BRANCH_FD_STEP", "BRANCH_RTOL", "FIRST_AMPLITUDE", "BranchPoint", "OrbitBranch", "OrbitProblem",
           "OrbitSpecialPoint", "continue_orbits", "critical_real_part", "model_hopf_points"]

#: default size of the first cycle from a Hopf point: its velocity half-range as a fraction of V
FIRST_AMPLITUDE = 0.02
#: tries of the first cycle, halving its amplitude each time
FIRST_TRIES = 4
#: a first cycle whose velocity half-range is below this fraction of the normal form's has collapsed
COLLAPSE_FRACTION = 0.2
#: points of the scan of the range for sign changes of the critical real part
HOPF_SCAN_POINTS = 65
#: relative step of the central difference of alpha(P) at a Hopf point
ALPHA_REL_STEP = 1e-6
#: the continuer's settings: the chord corrector (a Jacobian costs 2 n + 2 runs, a residual one),
#: converged at Newton's scaled tolerance; events to 1e-6 in the arclength, which puts the fold's
#: parameter within 1e-12 of it (the parameter is quadratic there)
SETTINGS = Settings(ds=0.01, ds_min=1e-6, ds_max=0.05, newton_tol=NEWTON_XTOL, newton_maxiter=25, chord=True,
                    fast_iterations=6, slow_iterations=12, locate_tol=1e-6, locate_maxiter=30)
#: tolerance of the branch's return-map runs, and the central-difference step of its Jacobian relative
#: to the scales
BRANCH_RTOL = 1e-12
BRANCH_FD_STEP = 1e-5
#: a located fold with its largest multiplier within this of +1 is a smooth fold
FOLD_MU_TOL = 1e-3


# ---------------------------------------------------------------------------
# Hopf points and the normal form's first cycle
# ---------------------------------------------------------------------------
def critical_real_part(model: Model, p: ModelParams, name: str, value: float) -> float:
    """``alpha``: the largest real part among the non-real eigenvalues at steady sliding (1/s), at ``name = value``.

    NaN when the spectrum has no complex pair.
    """
    lam = np.linalg.eigvals(jacobian_at(model, p.replace(**{name: float(value)}), True))
    pairs = lam[np.abs(lam.imag) > 1e-12 * np.abs(lam).max()]
    return float(pairs.real.max()) if pairs.size else math.nan


def model_hopf_points(model: Model, p: ModelParams, name: str, lo: float, hi: float,
                      n: int = HOPF_SCAN_POINTS) -> list[float]:
    """The values of ``name`` in ``[lo, hi]`` where ``alpha`` changes sign (a grid of ``n``, then Brent)."""
    from scipy.optimize import brentq

    P = np.geomspace(lo, hi, n) if lo > 0 and hi / lo > 10 else np.linspace(lo, hi, n)
    a = np.array([critical_real_part(model, p, name, x) for x in P])
    out = [float(x) for x, ai in zip(P, a) if ai == 0.0]
    f = lambda x: critical_real_part(model, p, name, x)
    for i in range(n - 1):
        if np.isfinite(a[i]) and np.isfinite(a[i + 1]) and a[i] * a[i + 1] < 0:
            out.append(float(brentq(f, P[i], P[i + 1], xtol=1e-300, rtol=4 * np.finfo(float).eps)))
    return sorted(out)


@cache
def _forms(model: Model) -> MultilinearForms:
    return MultilinearForms(model.field(True), model.state_symbols(True), order=3, params=model.parameter_symbols)


@dataclass(frozen=True)
class _HopfStart:
    value: float
    omega: float
    l1: float
    y_hopf: np.ndarray
    first_value: float
    y_first: np.ndarray
    amplitude_v: float


def _hopf_start(model: Model, p: ModelParams, name: str, P_H: float, amplitude: float) -> _HopfStart:
    """The normal form at ``P_H`` and its cycle of velocity half-range ``amplitude V`` (Eq. B2)."""
    at = p.replace(**{name: P_H})
    y_H, _route = steady_values(model, at)
    vals = _forms(model).evaluate_args(*y_H, *at.values())
    res = lyapunov_core(vals[1], vals[2:], tol=1e-6)
    om, l1, err = float(res["omega"]), float(res["l1"]), float(res["l1_err"])
    if int(res["status"]) != 0 or not (math.isfinite(l1) and abs(l1) > 3 * err):
        raise ParameterError(f"{name} = {P_H:.10g}: l1 = {l1:.3g} +- {err:.2g}, a degenerate Hopf point (or none): "
                             "the normal form gives no side for the branch")
    q = np.asarray(res["q"], dtype=complex)
    h = ALPHA_REL_STEP * abs(P_H)
    slope = (critical_real_part(model, p, name, P_H + h) - critical_real_part(model, p, name, P_H - h)) / (2 * h)
    r = amplitude * at["V"] / (2 * abs(q[1]))        # |w| for a velocity half-range amplitude V
    P1 = P_H - om * l1 * r * r / slope               # where alpha(P1) = -omega l1 |w|^2
    p1 = p.replace(**{name: P1})
    r1 = math.sqrt(max(-critical_real_part(model, p, name, P1) / (om * l1), 0.0))
    phase = np.exp(1j * np.angle(-1j / q[1]))        # w q has v-component -i |q_v| r1: on v = V, v rising
    y1 = steady_values(model, p1)[0] + 2 * r1 * np.real(q * phase)
    return _HopfStart(value=P_H, omega=om, l1=l1, y_hopf=y_H, first_value=P1, y_first=y1,
                      amplitude_v=2 * r1 * abs(q[1]))


# ---------------------------------------------------------------------------
# results
# ---------------------------------------------------------------------------
@dataclass(frozen=True)
class BranchPoint:
    """One periodic orbit of the branch (SI).

    Attributes
    ----------
    value : float
        The parameter.
    period : float
        Return time (s).
    y0 : ndarray
        Section state ``(s, V, q...)``.
    multipliers : ndarray of complex
        Nontrivial Floquet multipliers, largest modulus first.
    stable : bool or None
        All inside the unit circle; None within the differences' accuracy of it.
    amplitude_v : float
        Velocity half-range ``(v_max - v_min)/2`` over the period (m/s).
    amplitude_force : float
        Spring-force half-range ``k (s_max - s_min)/2`` (N).
    kind : str
        ``"stick-slip"`` when the slider sticks in the period, else ``"oscillation"``.
    """

    value: float
    period: float
    y0: np.ndarray
    multipliers: np.ndarray
    stable: bool | None
    amplitude_v: float
    amplitude_force: float
    kind: str

    def to_json(self, name: str, state_names: tuple[str, ...]) -> dict:
        return {name: self.value, "value": self.value, "period": self.period,
                "section_state": dict(zip(state_names, map(float, self.y0))),
                "multipliers": [[float(m.real), float(m.imag)] for m in self.multipliers],
                "stable": self.stable, "amplitude_v": self.amplitude_v, "amplitude_force": self.amplitude_force,
                "kind": self.kind}


@dataclass(frozen=True)
class OrbitSpecialPoint:
    """A special point of the branch: ``type`` ``"hopf"`` or ``"fold"`` (SI).

    ``value`` is the parameter, ``period`` the return time (s; ``2 pi / omega`` at a Hopf
    point), the amplitudes as in :class:`BranchPoint` (0 at a Hopf point), ``y0`` the section
    state ``(s, V, q...)`` of a fold's cycle (steady sliding at a Hopf point).
    """

    type: str
    value: float
    period: float
    amplitude_v: float
    amplitude_force: float
    multipliers: np.ndarray = field(default_factory=lambda: np.empty(0, dtype=complex))
    note: str = ""
    y0: np.ndarray = field(default_factory=lambda: np.empty(0))

    def to_json(self, name: str) -> dict:
        d = {"type": self.type, name: self.value, "value": self.value, "period": self.period,
             "amplitude_v": self.amplitude_v, "amplitude_force": self.amplitude_force,
             "multipliers": [[float(m.real), float(m.imag)] for m in self.multipliers],
             "section_state": [float(y) for y in self.y0]}
        if self.note:
            d["note"] = self.note
        return d


@dataclass(frozen=True, eq=False)
class OrbitBranch:
    """The branch of periodic orbits of a model file in parameter ``name`` over ``[lo, hi]``.

    Attributes
    ----------
    model : Model
    params : ModelParams
        The fixed values (``name`` among them at its given value, which the branch varies).
    name, unit : str
        The parameter and its unit.
    lo, hi : float
        The range.
    points : list of BranchPoint
        In continuation order from the Hopf point.
    special_points : list of OrbitSpecialPoint
    start, end : str
        ``"hopf"``; why the branch ended (``"bound"``, ``"max_points"``, ``"step"``, ``"fold"``
        with ``stop_at``, ``"hopf"``).
    stats : dict
        Points, engine runs, residuals and Jacobians, rejected steps, location steps, wall time (s).
    """

    model: Model
    params: ModelParams
    name: str
    unit: str
    lo: float
    hi: float
    points: list[BranchPoint]
    special_points: list[OrbitSpecialPoint]
    start: str
    end: str
    stats: dict

    def special(self, kind: str) -> list[OrbitSpecialPoint]:
        """The special points of one type."""
        return [sp for sp in self.special_points if sp.type == kind]

    def to_json(self) -> dict:
        """Branch points and special points with the units of every quantity."""
        names = ("s", "v", *self.model.state)
        units = {"value": self.unit, self.name: self.unit, "period": "s", "amplitude_v": "m/s",
                 "amplitude_force": "N", "multipliers": "1 (re, im)",
                 "section_state": dict(zip(names, state_units(self.model)))}
        return {"model": self.model.name, "parameter": self.name, "unit": self.unit, "range": [self.lo, self.hi],
                "params": dict(self.params), "start": self.start, "end": self.end,
                "points": [pt.to_json(self.name, names) for pt in self.points],
                "special_points": [sp.to_json(self.name) for sp in self.special_points],
                "stats": self.stats, "units": units}


# ---------------------------------------------------------------------------
# the problem
# ---------------------------------------------------------------------------
class OrbitProblem:
    """Eq. B1 for :func:`granfric.cycles.continuer.continue_branch` (module docstring)."""

    test_names: tuple[str, ...] = ("fold",)

    def __init__(self, model: Model, p: ModelParams, name: str, scales: np.ndarray, method: str, rtol: float,
                 fd_step: float = FD_REL_STEP):
        self.model, self.p, self.name = model, p, name
        self.scales = np.asarray(scales, dtype=float)
        self.nx = self.scales.size - 2
        self.parameter_index = self.nx + 1
        self.method, self.rtol, self.fd_step = method, rtol, fd_step
        self.runs = 0
        self._maps: dict[float, _Map] = {}
        self._last: tuple[bytes, np.ndarray, object] | None = None

    def parameter(self, w: np.ndarray) -> float:
        return float(w[-1] * self.scales[-1])

    def values(self, w: np.ndarray) -> ModelParams:
        return self.p.replace(**{self.name: self.parameter(w)})

    def _map(self, P: float) -> _Map:
        if P not in self._maps:
            if len(self._maps) > 16:
                self._maps.clear()
            self._maps[P] = _setup(self.model, self.p.replace(**{self.name: P}), self.method, self.rtol)
        return self._maps[P]

    def _return(self, x: np.ndarray, T: float, P: float):
        self.runs += 1
        return return_map(self._map(P), x, T)

    def _split(self, w: np.ndarray) -> tuple[np.ndarray, float, float]:
        u = w * self.scales
        return u[:self.nx], float(u[self.nx]), float(u[-1])

    def residual(self, w: np.ndarray) -> np.ndarray:
        x, T, P = self._split(w)
        if not T > 0:
            raise OrbitError(f"return time T = {T:.6g} s: the corrector left T > 0")
        Px, Tx, run = self._return(x, T, P)
        R = np.append((Px - x) / self.scales[:self.nx], (Tx - T) / self.scales[self.nx])
        self._last = (w.tobytes(), R, run)
        return R

    def jacobian(self, w: np.ndarray) -> np.ndarray:
        x, T, P = self._split(w)
        sx, sT = self.scales[:self.nx], self.scales[self.nx]
        J = np.zeros((self.nx + 1, self.nx + 2))

        def image(x_, P_):
            Px, Tx, _run = self._return(x_, T, P_)
            return np.append(Px / sx, Tx / sT)

        for i in range(self.nx):
            d = np.zeros(self.nx)
            d[i] = self.fd_step * sx[i]
            J[:, i] = (image(x + d, P) - image(x - d, P)) / (2 * self.fd_step)
            J[i, i] -= 1.0
        J[self.nx, self.nx] = -1.0
        h = self.fd_step * abs(P)
        J[:, -1] = (image(x, P + h) - image(x, P - h)) / (2 * h / self.scales[-1])
        return J

    def _run_at(self, w: np.ndarray):
        if self._last is None or self._last[0] != w.tobytes():
            self.residual(w)
        assert self._last is not None
        return self._last[2]

    def measure(self, w: np.ndarray, tangent: np.ndarray, jacobian: np.ndarray) -> BranchPoint:
        x, _T, P = self._split(w)
        run = self._run_at(w)
        pv = self.values(w)
        ext = run.ev_kind == EV_EXTREMUM
        v = np.concatenate([run.y[:, 1], run.ev_y[ext, 1]])
        s = np.concatenate([run.y[:, 0], run.ev_y[ext, 0]])
        mult = np.linalg.eigvals(jacobian[:, :self.nx][:self.nx] + np.eye(self.nx))
        mult = mult[np.argsort(-np.abs(mult))]
        mod = np.abs(mult)
        accuracy = STABILITY_MARGIN * self.rtol / self.fd_step
        stable = None if np.any(np.abs(mod - 1.0) <= accuracy) else bool(np.all(mod < 1.0))
        return BranchPoint(value=P, period=float(run.t[-1]), y0=np.concatenate([x[:1], [pv["V"]], x[1:]]),
                           multipliers=mult, stable=stable, amplitude_v=0.5 * float(v.max() - v.min()),
                           amplitude_force=0.5 * pv["k"] * float(s.max() - s.min()),
                           kind="stick-slip" if np.any(run.phase != SLIDE) else "oscillation")

    def tests(self, w: np.ndarray, tangent: np.ndarray, data: BranchPoint) -> list[float]:
        return [float(tangent[self.parameter_index])]

    def end(self, w: np.ndarray, data: BranchPoint) -> str | None:
        V = data.y0[1]
        return "hopf" if 2 * data.amplitude_v < MIN_AMPLITUDE * V else None


# ---------------------------------------------------------------------------
# the branch
# ---------------------------------------------------------------------------
def _check(model: Model, p: ModelParams, name: str, lo: float, hi: float, amplitude: float,
           max_points: int) -> str:
    units = {q.name: q.unit for q in model.all_parameters}
    if name not in units:
        raise ParameterError(f"unknown parameter {name!r} of model {model.name!r}: choose one of "
                             f"{', '.join(units)}")
    if not (math.isfinite(lo) and math.isfinite(hi) and lo < hi):
        raise ParameterError(f"empty range [{lo!r}, {hi!r}] for {name}: need from < to, both finite")
    if not 0 < amplitude < 1:
        raise ParameterError(f"amplitude = {amplitude!r}: the first cycle's velocity half-range must be in (0, 1) V")
    if max_points < 2:
        raise ParameterError(f"max_points = {max_points}: need >= 2")
    if not p["m"] > 0:
        raise ParameterError(f"m = {p['m']!r} kg: cycles are continued in the inertial model, need m > 0")
    return units[name]


def _first(model: Model, p: ModelParams, name: str, P_H: float, amplitude: float, method: str, rtol: float,
           fd_step: float, bounds: tuple[float, float], max_points: int, stop_at: tuple[str, ...]):
    """The normal form's first cycle, halved up to FIRST_TRIES times, and the branch from it."""
    last = ""
    for i in range(FIRST_TRIES):
        hs = _hopf_start(model, p, name, P_H, amplitude / 2**i)
        at = p.replace(**{name: P_H})
        mp = _setup(model, at, method, rtol)
        T_H = 2 * math.pi / hs.omega
        scales = np.concatenate([[at["V"] / hs.omega], mp.scale[2:], [T_H, abs(P_H)]])
        prob = OrbitProblem(model, p, name, scales, mp.method, rtol, fd_step)
        w_H = np.concatenate([np.delete(hs.y_hopf, 1), [T_H, P_H]]) / scales
        w_1 = np.concatenate([np.delete(hs.y_first, 1), [T_H, hs.first_value]]) / scales
        sigma = float(np.linalg.norm(w_1 - w_H))
        ds = min(max(sigma, SETTINGS.ds_min), SETTINGS.ds_max)
        settings = replace(SETTINGS, ds=ds, max_points=max_points)
        try:
            res = continue_branch(prob, w_1, w_1 - w_H, bounds=bounds, settings=settings, stop_at=stop_at)
        except ContinuationError as exc:
            last = str(exc)
            continue
        if res.points[0].data.amplitude_v >= COLLAPSE_FRACTION * hs.amplitude_v:
            return hs, prob, res
        last = "the first cycle collapsed onto steady sliding"
    raise OrbitError(f"model {model.name!r}: no first cycle from the Hopf point at {name} = {P_H:.10g} "
                     f"(last try at {name} = {hs.first_value:.12g}, velocity half-range {hs.amplitude_v:.3g} m/s): "
                     f"{last}")


def _fold_special(pt) -> OrbitSpecialPoint:
    d: BranchPoint = pt.data
    mu = d.multipliers[int(np.argmin(np.abs(d.multipliers - 1.0)))]
    note = (f"multiplier {mu.real:.7f} nearest +1 at the turning point" if abs(mu - 1) <= FOLD_MU_TOL
            else f"non-smooth turning point: no multiplier within {FOLD_MU_TOL:g} of +1 (nearest {mu:.6g})")
    return OrbitSpecialPoint("fold", d.value, d.period, d.amplitude_v, d.amplitude_force, d.multipliers, note, d.y0)


def _end_hopf(model: Model, p: ModelParams, name: str, last: BranchPoint, prev: BranchPoint) -> OrbitSpecialPoint:
    d = 2 * abs(last.value - prev.value) + 1e-9 * abs(last.value)
    found = model_hopf_points(model, p, name, last.value - d, last.value + d, n=9)
    P_H = min(found, key=lambda x: abs(x - last.value)) if found else last.value
    note = "the amplitude vanishes: the branch ends at a Hopf point" + ("" if found else
                                                                          " (no sign change of alpha found near)")
    return OrbitSpecialPoint("hopf", float(P_H), last.period, 0.0, 0.0, note=note)


def continue_orbits(model: Model, p: ModelParams, name: str, lo: float, hi: float, *,
                    amplitude: float = FIRST_AMPLITUDE, max_points: int = 200, method: str = "auto",
                    rtol: float = BRANCH_RTOL, fd_step: float = BRANCH_FD_STEP,
                    stop_at: tuple[str, ...] = ()) -> OrbitBranch:
    """The branch of periodic orbits of ``model`` in parameter ``name`` from its Hopf point in ``[lo, hi]``.

    Parameters
    ----------
    model : Model
    p : ModelParams
        The values of every parameter (``m > 0``); ``name`` is varied.
    name : str
        Any parameter of the model (:attr:`Model.parameter_names`: its own, ``m``, ``k``, ``V``).
    lo, hi : float
        The range of ``name`` (its unit); the branch ends on the bound it reaches.
    amplitude : float
        The first cycle's velocity half-range as a fraction of V (module docstring, Eq. B2).
    max_points : int
        Points of the branch at most.
    method : str
        The engine's stepper (resolved once, at the Hopf point).
    rtol : float
        Tolerance of the return map's runs.
    stop_at : tuple of str
        End the branch at its first special point of these types (``"fold"``).

    Returns
    -------
    OrbitBranch
        From the lowest Hopf point of the range (the others are named in the Hopf point's note).

    Raises
    ------
    ParameterError
        An unknown parameter, an empty range, ``m <= 0``, no Hopf point in the range, or a degenerate one.
    OrbitError
        No first cycle could be corrected from the Hopf point.
    """
    t0 = time.perf_counter()
    unit = _check(model, p, name, lo, hi, amplitude, max_points)
    hopfs = model_hopf_points(model, p, name, lo, hi)
    if not hopfs:
        raise ParameterError(f"no Hopf point of model {model.name!r} for {name} in [{lo:g}, {hi:g}] {unit}: "
                             "the critical pair of steady sliding does not cross the imaginary axis there")
    P_H = hopfs[0]
    hs, prob, res = _first(model, p, name, P_H, amplitude, method, rtol, fd_step, (lo, hi), max_points, tuple(stop_at))
    side = ">" if hs.first_value > P_H else "<"
    note = (f"l1 = {hs.l1:.6g}: {'subcritical' if hs.l1 > 0 else 'supercritical'}, cycles for {name} {side} "
            f"{P_H:.10g} {unit}")
    if len(hopfs) > 1:
        note += f"; other Hopf points in the range: {', '.join(f'{h:.10g}' for h in hopfs[1:])}"
    specials = [OrbitSpecialPoint("hopf", P_H, 2 * math.pi / hs.omega, 0.0, 0.0, note=note, y0=hs.y_hopf)]
    specials += [_fold_special(e.point) for e in res.events if e.name == "fold"]
    points = [pt.data for pt in res.points]
    if res.end == "hopf":
        specials.append(_end_hopf(model, p, name, points[-1], points[-2] if len(points) > 1 else points[-1]))
    stats = dict(res.stats, engine_runs=prob.runs, method=prob.method, rtol=rtol,
                 wall_time=time.perf_counter() - t0)
    return OrbitBranch(model=model, params=p, name=name, unit=unit, lo=float(lo), hi=float(hi), points=points,
                       special_points=specials, start="hopf", end=res.end, stats=stats)
