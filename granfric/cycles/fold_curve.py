r"""The curve of folds (limit points) of periodic orbits of any model file in two parameters (SI units).

A fold of cycles (a limit point of cycles, LPC: a Floquet multiplier +1 where a one-parameter
branch turns) is codimension one: with two parameters ``(p1, p2)`` the folds form a curve.  It is
continued here by a minimally extended system (Govaerts 2000, ch. 3 and 6; the LPC of MatCont;
AUTO's fold of periodic solutions, Doedel's AUTO-07p manual, ch. 10) on the generic continuer
(:mod:`granfric.cycles.continuer`), which knows nothing of friction.

Unknowns: :math:`w = (x/S_x,\ T/S_T,\ p_1/S_1,\ p_2/S_2)`, the section point
:math:`x = (s, q\ldots)` on :math:`\Sigma = \{v = V,\ \dot v > 0\}` and the return time ``T``
of :func:`granfric.cycles.cycle.find_cycle` and
:func:`granfric.cycles.continuation.continue_cycles` (the same scales: ``V / omega`` for ``s``, the
state scales of steady sliding for ``q``, the period and ``|p|`` at the start).  Equations
(Eq. F1, ``nx + 2`` of them in ``nx + 3`` unknowns):

.. math::

    G(x, T, p) = \Big(\frac{\mathcal P(x; p) - x}{S_x},\ \frac{T(x; p) - T}{S_T}\Big) = 0,
    \qquad g(x, p) = 0,

where ``g`` is the bordered test function of :math:`A = S_x^{-1}(D\mathcal P - I)S_x` (Eq. F2,
Govaerts 2000, Prop. 3.2.1; Kuznetsov 2004, sec. 10.2):

.. math::

    \begin{pmatrix} A & b \\ c^T & 0 \end{pmatrix} \begin{pmatrix} \phi \\ g \end{pmatrix}
    = \begin{pmatrix} 0 \\ 1 \end{pmatrix},\qquad
    \begin{pmatrix} A^T & c \\ b^T & 0 \end{pmatrix} \begin{pmatrix} \psi \\ g \end{pmatrix}
    = \begin{pmatrix} 0 \\ 1 \end{pmatrix}.

``g = 0`` exactly where ``A`` is singular (a multiplier +1 of the section map, the multiplier
of the flow direction being off the section), whatever the borders ``b, c`` as long as the bordered
matrix is regular; they are the left and right singular vectors of ``A``'s smallest singular value,
taken at the start and again at every converged point (a fixed border can fall into the range of
``A`` as its null vectors turn along the curve, making the bordered matrix singular).  ``g`` is
regular at a simple fold, with :math:`g_z = -\psi^T A_z \phi` (Eq. F3).

Derivatives.  The first derivatives of the return map are those of
:func:`granfric.cycles.cycle.map_derivatives` (Eq. C2: the engine's variational equations, jumps at
stick and release included), not differences of runs; ``A`` and the parameter columns are them
scaled, and the second derivatives in Eq. F3 are central differences
of that first-derivative matrix :math:`A` in each component of ``x`` and in ``p1, p2`` (steps
``fd_step`` of the scaled unknowns); :math:`A` does not depend on ``T``.

Special points.  ``fold``: the start (the one-parameter fold it was taken from).  ``bautin``:
where the fold curve ends on the Hopf curve, the cycle shrinking to steady sliding (Kuznetsov 2004,
sec. 8.3: the curve is tangent to the Hopf curve there, ``p2 - p2_H(p1) ~ (p1 - p1_B)^2``).  The
return map loses its conditioning as the cycle shrinks, so the branch ends once the velocity
half-range falls below ``bautin_amplitude`` V, and the point is extrapolated to zero amplitude from
the last points (``p1``, ``p2`` are linear in the squared amplitude there).
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass, field, replace

import numpy as np

from granfric.cycles.continuation import CycleContinuation, parameter_unit
from granfric.cycles.continuer import Settings, continue_branch, tangent
from granfric.cycles.cycle import (
    NEWTON_XTOL,
    CycleError,
    SectionMap,
    map_derivatives,
    return_map,
    section_map,
)
from granfric.model.params import ParameterError
from granfric.model.spec import Model, ModelParams
from granfric.simulation.codes import SLIDE
from granfric.simulation.engine import driver
from granfric.simulation.engine.hybrid import EV_EXTREMUM
from granfric.simulation.engine_run import state_units

__all__ = ["BAUTIN_AMPLITUDE", "FOLD_FD_STEP", "FoldCurve", "FoldPoint", "FoldProblem", "FoldSpecialPoint",
           "fold_curve"]

#: the branch ends at a Bautin point once the velocity half-range is below this fraction of V (the extended
#: system loses its conditioning as the cycle shrinks: on the ageing law's curve the steps stall near 0.05 V)
BAUTIN_AMPLITUDE = 0.1
#: the Bautin point is extrapolated from the points within this factor of the last one's amplitude
BAUTIN_FIT_RANGE = 3.0
#: central-difference step of the second derivatives in the scaled unknowns: near a Bautin point the fold lies
#: within a relative ~(p1 - p1_B)^2 of the Hopf curve, and the derivatives of A in p change on that scale
#: (measured at d = 0.0045 from the ageing law's: truncation 7.5e-3 at 1e-5, 3e-6 at 2e-7, round-off ~1e-7)
FOLD_FD_STEP = 2e-7
#: tolerance of the return map's runs and their variational equations (the second derivatives are differences
#: of the first over FOLD_FD_STEP)
FOLD_RTOL = 1e-12
#: the continuer's settings (the chord corrector: a Jacobian costs 2 (nx + 2) + 1 sensitivity runs)
SETTINGS = Settings(ds=0.005, ds_min=1e-7, ds_max=0.02, newton_tol=NEWTON_XTOL, newton_maxiter=25, chord=True,
                    fast_iterations=6, slow_iterations=12, locate_tol=1e-6, locate_maxiter=30)


# ---------------------------------------------------------------------------
# results
# ---------------------------------------------------------------------------
@dataclass(frozen=True)
class FoldPoint:
    """A fold of cycles on the curve (SI): the parameters, the cycle there and its multipliers.

    ``y0`` is the section state ``(s, V, q...)``, ``multipliers`` the nontrivial Floquet multipliers
    (one of them +1), the amplitudes the velocity and spring-force half-ranges, ``g`` Eq. F2's test
    function (0 to the corrector's tolerance).
    """

    p1: float
    p2: float
    period: float
    y0: np.ndarray
    multipliers: np.ndarray
    amplitude_v: float
    amplitude_force: float
    kind: str
    g: float

    def to_json(self, names: tuple[str, str], state_names: tuple[str, ...]) -> dict:
        return {names[0]: self.p1, names[1]: self.p2, "period": self.period,
                "section_state": dict(zip(state_names, map(float, self.y0))),
                "multipliers": [[float(m.real), float(m.imag)] for m in self.multipliers],
                "amplitude_v": self.amplitude_v, "amplitude_force": self.amplitude_force, "kind": self.kind,
                "g": self.g}


@dataclass(frozen=True)
class FoldSpecialPoint:
    """A special point of the fold curve: ``type`` ``"fold"`` (the start) or ``"bautin"`` (its end on the Hopf
    curve, extrapolated to zero amplitude), with the parameters, period (s) and velocity half-range (m/s)."""

    type: str
    p1: float
    p2: float
    period: float
    amplitude_v: float
    note: str = ""

    def to_json(self, names: tuple[str, str]) -> dict:
        return {"type": self.type, names[0]: self.p1, names[1]: self.p2, "period": self.period,
                "amplitude_v": self.amplitude_v, "note": self.note}


@dataclass(frozen=True, eq=False)
class FoldCurve:
    """The curve of folds of cycles of a model file in ``names = (p1, p2)``, ``p1`` in ``[lo, hi]``.

    ``points`` in continuation order from the start; ``end`` why the branch ended (``"bound"``,
    ``"max_points"``, ``"step"``, ``"bautin"``); ``stats`` the continuer's counts, the engine's
    runs and the wall time (s).
    """

    model: Model
    params: ModelParams
    names: tuple[str, str]
    units: tuple[str, str]
    lo: float
    hi: float
    points: list[FoldPoint]
    special_points: list[FoldSpecialPoint]
    end: str
    stats: dict = field(default_factory=dict)

    def special(self, kind: str) -> list[FoldSpecialPoint]:
        """The special points of one type."""
        return [sp_ for sp_ in self.special_points if sp_.type == kind]

    def to_json(self) -> dict:
        """Points and special points with the units of every quantity."""
        state_names = ("s", "v", *self.model.state)
        units = {self.names[0]: self.units[0], self.names[1]: self.units[1], "period": "s",
                 "amplitude_v": "m/s", "amplitude_force": "N", "multipliers": "1 (re, im)",
                 "section_state": dict(zip(state_names, state_units(self.model)))}
        return {"model": self.model.name, "parameters": list(self.names), "range": [self.lo, self.hi],
                "params": dict(self.params), "end": self.end,
                "points": [pt.to_json(self.names, state_names) for pt in self.points],
                "special_points": [s.to_json(self.names) for s in self.special_points],
                "stats": self.stats, "units": units}


# ---------------------------------------------------------------------------
# the problem
# ---------------------------------------------------------------------------
@dataclass(frozen=True, eq=False)
class _Local:
    """The return map and its first derivatives at one point (Eq. C2), scaled."""

    Px: np.ndarray
    Tx: float
    run: driver.HybridRun
    A: np.ndarray          # S_x^-1 (DP - I) S_x
    dR_dp: np.ndarray      # (nx + 1, 2): d G / d(p / S_p)
    dT_dx: np.ndarray      # (nx,): d (T(x)/S_T) / d(x/S_x)


class FoldProblem:
    """Eq. F1 for :func:`granfric.cycles.continuer.continue_branch` (module docstring)."""

    test_names: tuple[str, ...] = ()

    def __init__(self, p: ModelParams, names: tuple[str, str], scales: np.ndarray, method: str,
                 rtol: float, fd_step: float, bautin_amplitude: float):
        self.p, self.names = p, names
        self.scales = np.asarray(scales, dtype=float)
        self.nx = self.scales.size - 3
        self.parameter_index = self.nx + 1
        self.method, self.rtol, self.fd_step, self.bautin_amplitude = method, rtol, fd_step, bautin_amplitude
        self.runs = self.sensitivity_runs = 0
        self.b = self.c = np.eye(self.nx)[0]
        self._maps: dict[tuple[float, float], SectionMap] = {}
        self._cache: dict[bytes, _Local] = {}

    def parameter(self, w: np.ndarray) -> float:
        return float(w[self.nx + 1] * self.scales[self.nx + 1])

    def _split(self, w: np.ndarray) -> tuple[np.ndarray, float, ModelParams]:
        u = w * self.scales
        return u[:self.nx], float(u[self.nx]), self.p.replace(**{self.names[0]: float(u[-2]),
                                                                 self.names[1]: float(u[-1])})

    def _map(self, pv: ModelParams) -> SectionMap:
        key = (pv[self.names[0]], pv[self.names[1]])
        if key not in self._maps:
            if len(self._maps) > 32:
                self._maps.clear()
            self._maps[key] = section_map(pv, self.method, self.rtol)
        return self._maps[key]

    def local(self, w: np.ndarray) -> _Local:
        """The return map at ``w`` and its first derivatives from one variational run (Eq. C2), scaled."""
        key = w.tobytes()
        if key in self._cache:
            return self._cache[key]
        x, T, pv = self._split(w)
        if not T > 0:
            raise CycleError(f"return time T = {T:.6g} s: the corrector left T > 0")
        mp = self._map(pv)
        Px, Tx, run = return_map(mp, x, T)
        D = map_derivatives(mp, x, Tx, self.names)
        self.runs += 1
        self.sensitivity_runs += 1
        nx = self.nx
        sx, sT, sp_ = self.scales[:nx], self.scales[nx], self.scales[nx + 1:]
        A = (D.DP - np.eye(nx)) * sx[None, :] / sx[:, None]
        dR_dp = np.vstack([D.dP_dp / sx[:, None], D.dT_dp[None, :] / sT]) * sp_[None, :]
        out = _Local(Px=Px, Tx=Tx, run=run, A=A, dR_dp=dR_dp, dT_dx=D.dT_dx * sx / sT)
        if len(self._cache) > 64:
            self._cache.clear()
        self._cache[key] = out
        return out

    def bordered(self, A: np.ndarray) -> tuple[float, np.ndarray, np.ndarray]:
        """``(g, phi, psi)`` of Eq. F2."""
        M = np.block([[A, self.b[:, None]], [self.c[None, :], np.zeros((1, 1))]])
        rhs = np.append(np.zeros(self.nx), 1.0)
        right, left = np.linalg.solve(M, rhs), np.linalg.solve(M.T, rhs)
        return float(right[-1]), right[:-1], left[:-1]

    def set_borders(self, A: np.ndarray) -> None:
        """``b, c``: the left and right singular vectors of ``A``'s smallest singular value."""
        U, _s, Vt = np.linalg.svd(A)
        self.b, self.c = U[:, -1].copy(), Vt[-1].copy()

    def residual(self, w: np.ndarray) -> np.ndarray:
        x, T, _pv = self._split(w)
        loc = self.local(w)
        R = np.append((loc.Px - x) / self.scales[:self.nx], (loc.Tx - T) / self.scales[self.nx])
        return np.append(R, self.bordered(loc.A)[0])

    def jacobian(self, w: np.ndarray) -> np.ndarray:
        nx, h = self.nx, self.fd_step
        loc = self.local(w)
        J = np.zeros((nx + 2, nx + 3))
        J[:nx, :nx] = loc.A
        J[nx, :nx] = loc.dT_dx
        J[nx, nx] = -1.0
        J[:nx + 1, nx + 1:] = loc.dR_dp
        _g, phi, psi = self.bordered(loc.A)
        for j in [*range(nx), nx + 1, nx + 2]:          # A does not depend on T
            d = np.zeros(w.size)
            d[j] = h
            dA = (self.local(w + d).A - self.local(w - d).A) / (2 * h)
            J[nx + 1, j] = -float(psi @ dA @ phi)       # Eq. F3
        return J

    def measure(self, w: np.ndarray, tangent: np.ndarray, jacobian: np.ndarray) -> FoldPoint:
        x, _T, pv = self._split(w)
        loc = self.local(w)
        g = self.bordered(loc.A)[0]
        self.set_borders(loc.A)     # the zero set of g does not depend on them: they follow the null vectors
        run = loc.run
        ext = run.ev_kind == EV_EXTREMUM
        v = np.concatenate([run.y[:, 1], run.ev_y[ext, 1]])
        s = np.concatenate([run.y[:, 0], run.ev_y[ext, 0]])
        mult = np.linalg.eigvals(loc.A + np.eye(self.nx))
        mult = mult[np.argsort(-np.abs(mult))]
        return FoldPoint(p1=pv[self.names[0]], p2=pv[self.names[1]], period=loc.Tx,
                         y0=np.concatenate([x[:1], [pv["V"]], x[1:]]), multipliers=mult,
                         amplitude_v=0.5 * float(v.max() - v.min()),
                         amplitude_force=0.5 * pv["k"] * float(s.max() - s.min()),
                         kind="stick-slip" if np.any(run.phase != SLIDE) else "oscillation",
                         g=g)

    def tests(self, w: np.ndarray, tangent: np.ndarray, data: FoldPoint) -> list[float]:
        return []

    def end(self, w: np.ndarray, data: FoldPoint) -> str | None:
        return "bautin" if data.amplitude_v < self.bautin_amplitude * data.y0[1] else None


# ---------------------------------------------------------------------------
# the curve
# ---------------------------------------------------------------------------
def _check(p: ModelParams, names: tuple[str, str], lo: float, hi: float, direction: int,
           max_points: int, bautin_amplitude: float) -> tuple[str, str]:
    model = p.model
    units = (parameter_unit(p, names[0]), parameter_unit(p, names[1]))
    if len(names) != 2 or names[0] == names[1]:
        raise ParameterError(f"params = {names!r}: need two distinct parameters of model {model.name!r}")
    if not (math.isfinite(lo) and math.isfinite(hi) and lo < hi):
        raise ParameterError(f"empty range [{lo!r}, {hi!r}] for {names[0]}: need lo < hi, both finite")
    if direction not in (-1, 1):
        raise ParameterError(f"direction = {direction!r}: need +1 or -1 (the sign of the first step in {names[0]})")
    if max_points < 2:
        raise ParameterError(f"max_points = {max_points}: need >= 2")
    if not 0 < bautin_amplitude < 1:
        raise ParameterError(f"bautin_amplitude = {bautin_amplitude!r}: need a fraction of V in (0, 1)")
    if not p["m"] > 0:
        raise ParameterError(f"m = {p['m']!r} kg: cycles are continued in the inertial model, need m > 0")
    return units


def _start(p: ModelParams, names: tuple[str, str], start) -> tuple[ModelParams, np.ndarray, float]:
    """``(values, y0, T)`` of the start: a continuation's first smooth fold, or ``(y0, T)`` at ``p``."""
    if isinstance(start, CycleContinuation):
        folds = [f for f in start.special("fold") if f.cycle is not None and not f.note.startswith("non-smooth")]
        if not folds:
            raise ParameterError(f"start: the branch in {start.name} has no smooth fold of cycles to start from")
        if start.name not in names:
            raise ParameterError(f"start: the branch is in {start.name!r}, not one of params {names!r}")
        c = folds[0].cycle
        return c.params, np.asarray(c.y0, dtype=float), float(c.period)
    y0, T = start
    return p, np.asarray(y0, dtype=float), float(T)


def _bautin(points: list[FoldPoint]) -> FoldSpecialPoint:
    """The end on the Hopf curve: ``p1``, ``p2``, the period extrapolated to zero amplitude (quadratic in a^2,
    over the points of the end within BAUTIN_FIT_RANGE times the last amplitude)."""
    a_last = points[-1].amplitude_v
    last = [pt for pt in points if pt.amplitude_v < BAUTIN_FIT_RANGE * a_last]
    a2 = np.array([pt.amplitude_v ** 2 for pt in last])
    deg = min(2, len(last) - 1)
    ext = [float(np.polyval(np.polyfit(a2, [getattr(pt, k) for pt in last], deg), 0.0)) if deg > 0
           else float(getattr(last[-1], k)) for k in ("p1", "p2", "period")]
    note = (f"the cycle shrinks to steady sliding: extrapolated to zero amplitude from {len(last)} points "
            f"(velocity half-range {a_last:.3g} m/s at the last)")
    return FoldSpecialPoint("bautin", ext[0], ext[1], ext[2], 0.0, note)


def fold_curve(p: ModelParams, *, params: tuple[str, str] = ("V", "k"),
               start: CycleContinuation | tuple[np.ndarray, float], lo: float, hi: float, direction: int = 1,
               max_points: int = 100, method: str = "auto", rtol: float = FOLD_RTOL,
               fd_step: float = FOLD_FD_STEP, bautin_amplitude: float = BAUTIN_AMPLITUDE,
               ds_max: float | None = None) -> FoldCurve:
    """The curve of folds of cycles of ``p.model`` in ``params = (p1, p2)`` from a fold (module docstring).

    Parameters
    ----------
    p : ModelParams
        The values of every parameter of a model file (the paper's ``Params`` among them, ``m > 0``);
        with ``start=(y0, T)``, the fold's own.
    params : (str, str)
        The two parameters varied; the continuer's parameter (its bounds, its direction) is ``p1``.
    start : CycleContinuation or (ndarray, float)
        A continuation of :func:`~granfric.cycles.continuation.continue_cycles` in ``p1`` or ``p2`` (its
        first smooth fold and its values), or the section state ``(s, V, q...)`` and period of a fold at ``p``.
    lo, hi : float
        The range of ``p1``; the curve ends on the bound it reaches.
    direction : {1, -1}
        The sign of the first step in ``p1``.
    max_points : int
        Points of the curve at most.
    method, rtol : str, float
        The engine's stepper and the tolerance of its return-map and sensitivity runs.
    fd_step : float
        Central-difference step of the second derivatives, in the scaled unknowns.
    bautin_amplitude : float
        The curve ends at a Bautin point once the velocity half-range is below this fraction of V.
    ds_max : float, optional
        Largest arclength step in the scaled unknowns (default that of :data:`SETTINGS`).

    Returns
    -------
    FoldCurve

    Raises
    ------
    ParameterError
        Unknown or equal parameters, an empty range, a bad direction, ``m <= 0``, a start without a fold.
    ContinuationError
        The start did not converge onto the fold curve.
    """
    t0 = time.perf_counter()
    names = (str(params[0]), str(params[1]))
    q, y0, T = _start(p, names, start)
    units = _check(q, names, lo, hi, direction, max_points, bautin_amplitude)
    mp = section_map(q, method, rtol)
    omega = 2 * math.pi / T
    scales = np.concatenate([[q["V"] / omega], mp.scale[2:], [T, abs(q[names[0]]), abs(q[names[1]])]])
    prob = FoldProblem(q, names, scales, mp.method, rtol, fd_step, bautin_amplitude)
    w0 = np.concatenate([np.delete(y0, 1), [T, q[names[0]], q[names[1]]]]) / scales
    prob.set_borders(prob.local(w0).A)
    t = tangent(prob.jacobian(w0), None)
    t = t if np.sign(t[prob.parameter_index]) == direction else -t
    settings = replace(SETTINGS, max_points=max_points, ds_max=SETTINGS.ds_max if ds_max is None else ds_max)
    res = continue_branch(prob, w0, t, bounds=(lo, hi), settings=settings)
    points = [pt.data for pt in res.points]
    f0 = points[0]
    specials = [FoldSpecialPoint("fold", f0.p1, f0.p2, f0.period, f0.amplitude_v,
                                 "the start: the one-parameter fold corrected onto the curve")]
    if res.end == "bautin":
        specials.append(_bautin(points + ([res.refused.data] if res.refused is not None else [])))
    stats = dict(res.stats, engine_runs=prob.runs, sensitivity_runs=prob.sensitivity_runs, method=prob.method,
                 rtol=rtol, wall_time=time.perf_counter() - t0)
    return FoldCurve(model=q.model, params=q, names=names, units=units, lo=float(lo), hi=float(hi), points=points,
                     special_points=specials, end=res.end, stats=stats)
