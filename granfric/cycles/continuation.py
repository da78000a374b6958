r"""Branches of cycles of any model file in one parameter, with their special points (SI units).

The cycles are a :class:`CycleProblem` of the generic continuer
(:func:`granfric.cycles.continuer.continue_branch`: tangent, corrector, step control, events).
The unknowns are :math:`w = (x/S_x,\ T/S_T,\ P/S_P)`: the section point :math:`x = (s, q\ldots)`
of :mod:`granfric.cycles.cycle`, the return time and the parameter ``P`` (any parameter of the
model: its own, ``m``, ``k`` or ``V``), each over its scale at the start: ``V T / 2 pi`` for ``s``
(the stretch swing of a velocity swing of V over the period), the state scales of steady sliding
for ``q``, the period and ``|P|``.  The equations are the periodicity of the return map and its
return time (Eq. B1):

.. math::

    R(w) = \Big(\frac{\mathcal P(x; P) - x}{S_x},\ \frac{T(x; P) - T}{S_T}\Big) = 0,

their Jacobian the return map's derivatives in ``x`` and ``P`` from the variational equations
(:func:`granfric.cycles.cycle.map_derivatives`, Eq. C2) and the column ``(0, ..., -1)`` in ``T``.
The map is set up again for every value of the parameter: continuing in ``V`` moves the section
level itself, the point ``x`` keeping its coordinates ``(s, q...)``.

Starts.  ``hopf``: from every Hopf point in the range, the normal form's first cycle
(:func:`granfric.cycles.hopf_start.hopf_start`) corrected on the hyperplane through it orthogonal
to the secant from the Hopf point (the distance from the Hopf point kept, the parameter free:
better conditioned than at a fixed parameter, where the radial multiplier is ``1 - O(|w|^2)``).
``cycle``: from a given cycle, or the one a run settles on at the range's lower end, toward larger
values.

Special points are sign changes of the problem's test functions between consecutive points,
located by the continuer (Illinois in the arclength):

fold
    the parameter component of the tangent (a real multiplier crosses +1: the branch turns),
    counted only where it changes sign by more than its error (:meth:`CycleProblem.test_errors`),
    and once per place; at a corner of the branch (a grazing that is also a turning point) the
    fold is the grazing point;
grazing
    the sign of :attr:`Cycle.grazing_distance` (``v_min/V`` while the slider never stops,
    ``-(stuck/T)^2`` once it sticks: the time stuck grows as the square root of the distance past
    grazing, a side regula falsi would creep along): the smooth cycle touches v = 0 and becomes
    stick-slip;
period doubling
    ``mu + 1`` for the most negative real multiplier;
hopf
    the start of a branch from a Hopf point, and its end where the amplitude vanishes: a smooth
    cycle whose velocity range is below :data:`HOPF_END_FRACTION` of the first point's is refused,
    and the Hopf point is the crossing of the critical pair next to it.  Before that, the
    periodicity condition stops resolving the parameter: next to the Hopf point the largest
    multiplier of a small cycle is ``1 - 2 T alpha' (P - P_H)`` (``alpha = Re(lambda)`` of the
    critical pair), so an error ``multiplier_tol`` of the multipliers puts the parameter off by
    ``multiplier_tol / |1 - mu|`` of its distance ``P - P_H``.  A smooth cycle whose largest
    multiplier and the critical multiplier ``exp(alpha T)`` of steady sliding are both within
    ``multiplier_tol / HOPF_RESOLUTION`` of 1 is refused, and the branch ends at the Hopf point
    on the normal form's ``P - P_H = c A^2`` (Eq. H2), stated with the Hopf point: every point
    kept has its distance from the Hopf point to :data:`HOPF_RESOLUTION` (measured, dry at
    V = 0.01 m/s, ``tests/cycles/test_continuation_near_hopf.py``: a cycle of |1 - mu| = 1.2e-7,
    ``multiplier_tol`` 1e-8, is 1.2 % off the normal form, one of 9e-9 44 %).
"""
from __future__ import annotations

import math
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass, field, replace

import numpy as np

from granfric.cycles.continuer import ContinuationError, Event, Point, Result, Settings, continue_branch, tangent
from granfric.cycles.cycle import (
    CYCLE_RTOL,
    NEWTON_XTOL,
    Cycle,
    CycleError,
    MapDerivatives,
    SectionMap,
    find_cycle,
    map_derivatives,
    measure_cycle,
    return_map,
    section_map,
)
from granfric.cycles.hopf_start import FIRST_AMPLITUDE, critical_real_part, hopf_points, hopf_start
from granfric.model.params import ParameterError
from granfric.model.spec import ModelParams
from granfric.simulation.engine import driver
from granfric.simulation.engine_run import state_units

__all__ = ["SETTINGS", "SPECIAL_TYPES", "Branch", "CycleContinuation", "CycleProblem", "SpecialPoint",
           "continue_cycles", "parameter_unit"]

SPECIAL_TYPES = ("hopf", "grazing", "fold", "period_doubling")
#: step control in the scaled unknowns
DS_MAX = 0.05
DS_MIN = 1e-7
#: the continuer's settings: Newton to a scaled step of NEWTON_XTOL in at most 8 iterations; special
#: points to 1e-9 in the arclength
SETTINGS = Settings(ds=0.01, ds_min=DS_MIN, ds_max=DS_MAX, newton_tol=NEWTON_XTOL, newton_maxiter=8,
                    min_tangent_cos=0.9, locate_tol=1e-9, locate_maxiter=40)
#: tries of the first cycle from a Hopf point, halving its amplitude each time
FIRST_TRIES = 5
#: a located turning point with its largest multiplier within this of 1 is a smooth fold
FOLD_MU_TOL = 1e-3
#: a smooth cycle whose velocity range is below this fraction of the first cycle's ends the branch at a Hopf point
HOPF_END_FRACTION = 1e-3
#: a smooth cycle is kept only when its parameter's distance from the Hopf point is resolved to this fraction
#: (its multipliers at least ``multiplier_tol / HOPF_RESOLUTION`` from 1; module docstring)
HOPF_RESOLUTION = 1e-3
#: the continuer's end of a branch at the first cycle the periodicity condition cannot resolve
UNRESOLVED = "unresolved"


def parameter_unit(p: ModelParams, name: str) -> str:
    """The unit of parameter ``name`` of ``p``'s model (a ParameterError naming the choices otherwise)."""
    units = {q.name: q.unit for q in p.model.all_parameters}
    if name not in units:
        raise ParameterError(f"unknown parameter {name!r} of model {p.model.name!r}: choose one of "
                             f"{', '.join(units)}")
    return units[name]


@dataclass(frozen=True)
class SpecialPoint:
    """A located special point of a branch (``type`` in :data:`SPECIAL_TYPES`; SI units)."""

    type: str
    name: str
    value: float
    period: float
    amplitude: float
    cycle: Cycle | None = None
    note: str = ""
    normal_form: dict | None = None

    def to_json(self) -> dict:
        """``type``, the parameter value under its name and as ``value``, ``period``, ``amplitude``, the cycle."""
        d = dict(type=self.type, parameter=self.name, value=self.value, period=self.period,
                 amplitude=self.amplitude)
        if self.normal_form is not None:
            d["normal_form"] = dict(self.normal_form)
        d[self.name] = self.value
        if self.cycle is not None:
            c = self.cycle.to_json()
            d.update(kind=c["kind"], v_max=c["v_max"], amplitude_v=self.cycle.amplitude_v,
                     multipliers=c["multipliers"], section_state=c["section_state"])
        if self.note:
            d["note"] = self.note
        return d


@dataclass(frozen=True)
class Branch:
    """Cycles along one branch, in continuation order, their parameter values, and why it ended."""

    name: str
    points: list
    values: np.ndarray
    start: str
    end: str

    def to_json(self) -> list[dict]:
        """One dict per point: the parameter under its name, ``k``, ``V``, then the cycle's summary."""
        return [{self.name: float(P), "k": c.params["k"], "V": c.params["V"], **c.to_json()}
                for P, c in zip(self.values, self.points)]


@dataclass(frozen=True, eq=False)
class CycleContinuation:
    """Branches of cycles in parameter ``name`` over ``[lo, hi]`` and their special points."""

    params: ModelParams
    name: str
    unit: str
    lo: float
    hi: float
    branches: list
    special_points: list
    wall_time: float
    stats: dict = field(default_factory=dict)

    def special(self, kind: str) -> list:
        """The special points of one type."""
        return [sp for sp in self.special_points if sp.type == kind]

    def to_json(self) -> dict:
        """The model, parameter, range, branches (``start``, ``end``, ``points``), special points, units."""
        model = self.params.model
        names = ("s", "v", *model.state)
        units = {"value": self.unit, self.name: self.unit, "period": "s", "amplitude": "N (max - min)",
                 "v_min": "m/s", "v_max": "m/s", "stuck_time": "s", "multipliers": "1 (re, im)",
                 "section_state": dict(zip(names, state_units(model)))}
        return dict(model=model.name, parameter=self.name, unit=self.unit, range=[self.lo, self.hi],
                    params=dict(self.params),
                    branches=[dict(start=b.start, end=b.end, points=b.to_json()) for b in self.branches],
                    special_points=[sp.to_json() for sp in self.special_points],
                    wall_time=self.wall_time, stats=self.stats, units=units)


# ---------------------------------------------------------------------------
# the problem of the continuer
# ---------------------------------------------------------------------------
def _pd_test(c: Cycle) -> float:
    real = [m.real for m in c.multipliers if abs(m.imag) < 1e-9 * max(1.0, abs(m))]
    return min(real) + 1.0 if real else 1.0


def _grazing_test(c: Cycle) -> float:
    """:attr:`Cycle.grazing_distance` with its stick-slip side squared: ``v_min/V``, ``-(stuck/T)^2``.

    The same sign, hence the same zero, without the square-root side (the time stuck grows as the
    square root of the distance past grazing), on which regula falsi creeps toward the zero from the
    smooth side.
    """
    d = c.grazing_distance
    return d if d >= 0 else -d * d


@dataclass(frozen=True, eq=False)
class _Local:
    x: np.ndarray
    Px: np.ndarray
    T: float
    mp: SectionMap
    run: driver.HybridRun
    derivatives: MapDerivatives | None = None


class CycleProblem:
    """Eq. B1 in the scaled unknowns ``w`` for parameter ``name`` (module docstring).

    The first point the continuer hands to :meth:`end` is refused when its velocity range is
    below ``min_first`` (it has collapsed onto steady sliding); its range is the reference of the
    Hopf end.  With ``returns = n`` the map is the ``n``-th iterate of the return map and ``T`` the
    time of the ``n`` returns (the orbits of period ``n`` of the map: the doubled branch of
    :mod:`granfric.cycles.period_doubling` has ``n = 2``).
    """

    test_names: tuple[str, ...] = ("fold", "grazing", "period_doubling")

    def __init__(self, p: ModelParams, name: str, scales: np.ndarray, method: str, rtol: float,
                 min_first: float = 0.0, returns: int = 1):
        self.p, self.name, self.method, self.rtol, self.returns = p, name, method, rtol, returns
        self.scales = np.asarray(scales, dtype=float)
        self.nx = self.scales.size - 2
        self.parameter_index = self.nx + 1
        self.min_first, self.swing_ref, self.swing_last = min_first, math.nan, math.inf
        self.runs = 0
        self._maps: dict[float, SectionMap] = {}
        self._cache: dict[bytes, _Local] = {}

    def parameter(self, w: np.ndarray) -> float:
        return float(w[-1] * self.scales[-1])

    def _map(self, P: float) -> SectionMap:
        if P not in self._maps:
            if len(self._maps) > 16:
                self._maps.clear()
            self._maps[P] = section_map(self.p.replace(**{self.name: P}), self.method, self.rtol)
        return self._maps[P]

    def local(self, w: np.ndarray, derivatives: bool = False) -> _Local:
        """The return map at ``w`` (and its derivatives in ``x`` and the parameter), kept for that ``w``."""
        key = w.tobytes()
        loc = self._cache.get(key)
        if loc is None:
            u = w * self.scales
            x, T, P = u[:self.nx], float(u[self.nx]), float(u[-1])
            if not T > 0:
                raise CycleError(f"return time T = {T:.6g} s: the corrector left T > 0")
            mp = self._map(P)
            Px, Tx, run = return_map(mp, x, T, self.returns)
            self.runs += 1
            if len(self._cache) > 64:
                self._cache.clear()
            loc = self._cache[key] = _Local(x, Px, Tx, mp, run)
        if derivatives and loc.derivatives is None:
            self.runs += 1
            loc = self._cache[key] = replace(loc, derivatives=map_derivatives(loc.mp, loc.x, loc.T, (self.name,)))
        return loc

    def residual(self, w: np.ndarray) -> np.ndarray:
        loc = self.local(w)
        T = float(w[self.nx] * self.scales[self.nx])
        return np.append((loc.Px - loc.x) / self.scales[:self.nx], (loc.T - T) / self.scales[self.nx])

    def jacobian(self, w: np.ndarray) -> np.ndarray:
        D = self.local(w, derivatives=True).derivatives
        assert D is not None
        nx, sx, sT, sP = self.nx, self.scales[:self.nx], self.scales[self.nx], self.scales[-1]
        J = np.zeros((nx + 1, nx + 2))
        J[:nx, :nx] = (D.DP - np.eye(nx)) * sx[None, :] / sx[:, None]
        J[nx, :nx] = D.dT_dx * sx / sT
        J[nx, nx] = -1.0
        J[:nx, -1] = D.dP_dp[:, 0] * sP / sx
        J[nx, -1] = D.dT_dp[0] * sP / sT
        return J

    def measure(self, w: np.ndarray, tangent: np.ndarray, jacobian: np.ndarray) -> Cycle:
        loc = self.local(w, derivatives=True)
        assert loc.derivatives is not None
        R = self.residual(w)
        return measure_cycle(loc.mp, loc.x, loc.T, loc.run, loc.derivatives.DP, residual=float(np.max(np.abs(R))),
                             stats=dict(returns=self.returns) if self.returns > 1 else None)

    def tests(self, w: np.ndarray, tangent: np.ndarray, data: Cycle) -> list[float]:
        return [float(tangent[self.parameter_index]), _grazing_test(data), _pd_test(data)]

    def unresolved(self, w: np.ndarray, data: Cycle, resolution: float = 1.0) -> bool:
        """A smooth cycle whose distance from its Hopf point the periodicity condition resolves to worse than
        ``resolution`` (relative): its largest multiplier and steady sliding's critical multiplier
        ``exp(Re(lambda) T)`` both within ``multiplier_tol / resolution`` of 1 (module docstring)."""
        tol = data.multiplier_tol / resolution
        if data.kind != "smooth" or abs(abs(data.multipliers[0]) - 1) > tol:
            return False
        alpha = critical_real_part(self.p, self.name, self.parameter(w))
        return bool(math.isfinite(alpha) and abs(math.expm1(alpha * data.period)) <= tol)

    def test_errors(self, w: np.ndarray, tangent: np.ndarray, data: Cycle) -> list[float]:
        """Errors of the test values: the fold test's first-order error, the others exact.

        The tangent is the null vector of ``R_w``; an error ``dJ`` of the matrix turns it by
        ``|dJ t| / sigma`` (``sigma`` the smallest singular value of ``R_w``), each column in error
        by the variational equations' ``multiplier_tol``.  A point the periodicity condition cannot
        resolve from its Hopf point at all (its multipliers within ``multiplier_tol`` of 1) sees no fold.
        """
        if self.unresolved(w, data):
            return [math.inf, 0.0, 0.0]
        sigma = float(np.linalg.svd(self.jacobian(w), compute_uv=False)[-1])
        return [data.multiplier_tol * float(np.linalg.norm(tangent)) / sigma if sigma > 0 else math.inf, 0.0, 0.0]

    def end(self, w: np.ndarray, data: Cycle) -> str | None:
        """Refuse a cycle that has collapsed (the first, onto steady sliding; a later one, onto the Hopf point:
        ``"hopf"``) or that, shrinking toward its Hopf point, the periodicity condition cannot resolve from it
        (:data:`UNRESOLVED`; a branch leaving a Hopf point keeps its first cycles, which the normal form
        started)."""
        swing = abs(data.v_max - data.v_min)
        if math.isnan(self.swing_ref):
            if swing < self.min_first:
                return "the first cycle collapsed onto steady sliding"
            self.swing_ref = swing
        elif data.kind == "smooth" and swing < HOPF_END_FRACTION * self.swing_ref:
            return "hopf"
        elif swing < self.swing_last and self.unresolved(w, data, HOPF_RESOLUTION):
            return UNRESOLVED
        self.swing_last = swing
        return None


# ---------------------------------------------------------------------------
# the continuer's branch as cycles and special points
# ---------------------------------------------------------------------------
def _special(prob: CycleProblem, pt: Point, kind: str, note: str = "") -> SpecialPoint:
    c = pt.data
    return SpecialPoint(type=kind, name=prob.name, value=prob.parameter(pt.w), period=c.period,
                        amplitude=c.amplitude, cycle=c, note=note)


def _fold(prob: CycleProblem, pt: Point) -> SpecialPoint:
    """The turning point: a smooth fold if its largest multiplier is 1, else a corner of the branch.

    Where the branch turns at a corner (a grazing that is also a fold) the test function jumps
    there, and the point located is the one nearest the jump.
    """
    c = pt.data
    mu = abs(c.multipliers[0])
    if abs(mu - 1) <= FOLD_MU_TOL:
        note = f"largest multiplier {mu:.7f} at the turning point ({c.kind} cycle)"
    else:
        note = (f"non-smooth: the branch turns at a corner; largest multiplier {mu:.6g} nearest the corner "
                f"({c.kind} cycle), not 1")
    return _special(prob, pt, "fold", note)


def _same_place(a: SpecialPoint, b: SpecialPoint, rtol: float) -> bool:
    """Two points of the same parameter and amplitude to the cycles' accuracy (``1e3 rtol`` relative)."""
    tol = 1e3 * rtol
    return abs(a.value - b.value) <= tol * max(abs(a.value), abs(b.value)) and \
        abs(a.amplitude - b.amplitude) <= tol * max(abs(a.amplitude), abs(b.amplitude))


def _specials(prob: CycleProblem, events: list[Event]) -> list[SpecialPoint]:
    """The located special points; a fold at a corner of the branch is the grazing point of its step."""
    found = {(e.index, e.name): _fold(prob, e.point) if e.name == "fold" else _special(prob, e.point, e.name)
             for e in events if e.name != "bound"}
    out: list[SpecialPoint] = []
    for (index, kind), sp in found.items():
        graze = found.get((index, "grazing"))
        if kind == "fold" and graze is not None and sp.note.startswith("non-smooth"):
            sp = replace(graze, type="fold", note="non-smooth: the branch turns at its grazing point (the largest "
                         f"multiplier jumps there; {sp.note.split('; ')[-1]})")
        if not (kind == "fold" and any(_same_place(sp, o, prob.rtol) for o in out if o.type == "fold")):
            out.append(sp)
    return out


def _end_hopf(prob: CycleProblem, a: Point, b: Point) -> SpecialPoint:
    """The Hopf point where the branch's amplitude vanishes: the crossing of the critical pair next to ``b``.

    It is looked for about the parameter where the squared velocity range, linear in the parameter
    next to a Hopf point (Eq. H1), extrapolates from ``a`` and ``b`` to 0.
    """
    Pa, Pb = prob.parameter(a.w), prob.parameter(b.w)
    Aa, Ab = ((pt.data.v_max - pt.data.v_min) ** 2 for pt in (a, b))
    P0 = Pb - Ab * (Pb - Pa) / (Ab - Aa) if Ab != Aa else Pb
    d = 2 * (abs(P0 - Pb) + abs(Pb - Pa)) + 1e-9 * abs(Pb)
    found = hopf_points(prob.p, prob.name, P0 - d, P0 + d, n=9)
    P_H = min(found, key=lambda x: abs(x - Pb)) if found else Pb
    return SpecialPoint(type="hopf", name=prob.name, value=float(P_H), period=b.data.period, amplitude=0.0,
                        note="the amplitude vanishes: the branch ends at a Hopf point"
                        + ("" if found else " (no sign change of alpha found near)"))


def _end_on_normal_form(prob: CycleProblem, a: Point, b: Point) -> SpecialPoint:
    """The Hopf point after the last resolved point ``b``, joined to it by the normal form's branch (Eq. H2).

    The note states the normal form's ``P - P_H`` at ``b``'s amplitude against the continuation's, and
    the resolution there: ``multiplier_tol / |2 T alpha'|`` (the radial multiplier of a small cycle
    is ``exp(-2 alpha T)``).
    """
    hopf = _end_hopf(prob, a, b)
    c = b.data
    try:
        nf = hopf_start(prob.p, prob.name, hopf.value)
    except ParameterError as exc:
        return replace(hopf, note=f"{hopf.note}; past the last point the periodicity condition no longer resolves "
                                  f"the parameter, and the normal form is unavailable there: {exc}")
    shot, pred = prob.parameter(b.w) - hopf.value, nf.offset(c.amplitude)
    resolution = c.multiplier_tol / abs(2 * c.period * nf.slope)
    below = ("below the last point" if c.kind == "smooth" else
             "the last point is stick-slip: the branch grazes between it and the Hopf point, and below the grazing")
    compare = (f"; at the last point the continuation gives {shot:+.4g}, the normal form {pred:+.4g} (the "
               f"resolution there {resolution:.2g})" if c.kind == "smooth" else
               f"; the last point lies at {shot:+.4g} (the resolution of a smooth cycle there {resolution:.2g})")
    note = (f"the branch ends on the normal form: {below} (last amplitude {c.amplitude:.4g} N, "
            f"|1 - mu| = {abs(abs(c.multipliers[0]) - 1):.2g}; the next cycle's multipliers lay within "
            f"{c.multiplier_tol / HOPF_RESOLUTION:.2g} of 1, the multipliers' accuracy {c.multiplier_tol:.2g} over "
            f"{HOPF_RESOLUTION:g}) the cycles are {prob.name} - {prob.name}_H = {nf.coefficient:.6g} A^2 "
            f"(l1 = {nf.l1:.6g}, dRe(lambda)/d{prob.name} = {nf.slope:.4g}){compare}")
    return replace(hopf, note=note, normal_form=dict(coefficient=nf.coefficient, l1=nf.l1, omega=nf.omega,
                                                     slope=nf.slope, last_amplitude=c.amplitude,
                                                     last_offset=shot, normal_form_offset=pred,
                                                     resolution=resolution))


def _branch(prob: CycleProblem, res: Result, start: str) -> tuple[Branch, list[SpecialPoint]]:
    """The branch and its special points."""
    pts = res.points
    for pt in pts:
        pt.data.stats["newton_iterations"] = pt.iterations
    specials = _specials(prob, res.events)
    end = res.end
    if end == "hopf" and res.refused is not None:
        specials.append(_end_hopf(prob, pts[-1], res.refused))
    elif end == UNRESOLVED:
        end = "hopf"
        specials.append(_end_on_normal_form(prob, pts[-2] if len(pts) >= 2 else pts[-1], pts[-1]))
    values = np.array([prob.parameter(pt.w) for pt in pts])
    return Branch(name=prob.name, points=[pt.data for pt in pts], values=values, start=start, end=end), specials


# ---------------------------------------------------------------------------
# the starts
# ---------------------------------------------------------------------------
def _progress(total: int, progress: bool | None, desc: str):
    from tqdm import tqdm

    show = sys.stderr.isatty() if progress is None else bool(progress)
    return tqdm(total=total, desc=desc, unit="pt", disable=not show, file=sys.stderr, leave=False)


Run = Callable[[CycleProblem, np.ndarray, np.ndarray, float], Result]


def _scales(mp: SectionMap, T: float, P: float) -> np.ndarray:
    """``(S_x, S_T, S_P)``: ``V T / 2 pi`` for s, steady sliding's for q, the period, ``|P|``."""
    return np.concatenate([[mp.params["V"] * T / (2 * math.pi)], mp.scale[2:], [T, abs(P)]])


def _from_hopf(p: ModelParams, name: str, P_H: float, amplitude: float, method: str, rtol: float, run: Run
               ) -> tuple[CycleProblem, Result, SpecialPoint]:
    """The branch from the Hopf point ``P_H``; the first cycle halved up to :data:`FIRST_TRIES` times."""
    last = ""
    for i in range(FIRST_TRIES):
        hs = hopf_start(p, name, P_H, amplitude / 2**i)
        T_H = 2 * math.pi / hs.omega
        mp = section_map(p.replace(**{name: hs.first_value}), method, rtol)
        prob = CycleProblem(p, name, _scales(mp, T_H, P_H), mp.method, rtol, min_first=0.2 * hs.amplitude_v)
        w_H = np.concatenate([np.delete(hs.y_hopf, 1), [T_H, P_H]]) / prob.scales
        w_1 = np.concatenate([np.delete(hs.y_first, 1), [T_H, hs.first_value]]) / prob.scales
        try:
            res = run(prob, w_1, w_1 - w_H, min(max(float(np.linalg.norm(w_1 - w_H)), DS_MIN), DS_MAX))
        except ContinuationError as exc:
            last = str(exc)
            continue
        side = ">" if hs.side > 0 else "<"
        hopf = SpecialPoint(type="hopf", name=name, value=float(P_H), period=T_H, amplitude=0.0,
                            note=f"l1 = {hs.l1:.6g}: {'subcritical' if hs.l1 > 0 else 'supercritical'}, "
                                 f"cycles for {name} {side} {P_H:.10g}")
        return prob, res, hopf
    raise CycleError(f"no first cycle from the Hopf point at {name} = {P_H:.10g} (last try {name} = "
                     f"{hs.first_value:.12g}, relative offset {hs.first_value / P_H - 1:.2e}, velocity "
                     f"half-range {hs.amplitude_v:.3g} m/s): {last}; start from a simulated cycle instead "
                     "(start='cycle')")


def _from_cycle(p: ModelParams, name: str, c: Cycle, rtol: float, run: Run) -> tuple[CycleProblem, Result]:
    """The branch from the cycle ``c``, toward larger values of the parameter."""
    P = c.params[name]
    mp = section_map(c.params, c.stats.get("method", "auto"), rtol)
    prob = CycleProblem(p, name, _scales(mp, c.period, P), mp.method, rtol)
    w = np.concatenate([np.delete(c.y0, 1), [c.period, P]]) / prob.scales
    t = tangent(prob.jacobian(w), None)
    return prob, run(prob, w, t if t[-1] > 0 else -t, SETTINGS.ds)


def _cycle_at(p: ModelParams, name: str, value: float, method: str, rtol: float) -> Cycle:
    try:
        return find_cycle(p.replace(**{name: float(value)}), method=method, rtol=rtol)
    except CycleError as exc:
        raise ParameterError(f"no cycle to start from at {name} = {value:g} (and no Hopf point in the range): "
                             f"{exc}") from exc


def _check(p: ModelParams, name: str, lo: float, hi: float, start: str, stop_at: str | None, amplitude: float,
           max_points: int) -> str:
    unit = parameter_unit(p, name)
    if not (math.isfinite(lo) and math.isfinite(hi) and lo < hi):
        raise ParameterError(f"empty range [{lo!r}, {hi!r}] for {name}: need from < to, both finite")
    if stop_at is not None and stop_at not in SPECIAL_TYPES:
        raise ParameterError(f"stop_at = {stop_at!r}: choose one of {', '.join(SPECIAL_TYPES)}")
    if start not in ("auto", "hopf", "cycle"):
        raise ParameterError(f"start = {start!r}: choose 'auto', 'hopf' or 'cycle'")
    if not 0 < amplitude < 1:
        raise ParameterError(f"amplitude = {amplitude!r}: the first cycle's velocity half-range must be in (0, 1) V")
    if max_points < 2:
        raise ParameterError(f"max_points = {max_points}: need >= 2")
    if not p["m"] > 0:
        raise ParameterError(f"m = {p['m']!r} kg: cycles are continued in the inertial model (m > 0)")
    return unit


def continue_cycles(p: ModelParams, name: str, lo: float, hi: float, *, start: str = "auto",
                    guess: Cycle | None = None, amplitude: float = FIRST_AMPLITUDE, max_points: int = 400,
                    method: str = "auto", rtol: float = CYCLE_RTOL, progress: bool | None = None,
                    stop_at: str | None = None) -> CycleContinuation:
    """Continue the cycles in parameter ``name`` over ``[lo, hi]``, locating Hopf, grazing, fold and PD points.

    Parameters
    ----------
    p : ModelParams
        The values of a model file (the paper's ``Params`` among them), ``m > 0``; ``name`` is varied.
    name : str
        Any parameter of the model (its own, ``m``, ``k``, ``V``).
    lo, hi : float
        The range of the parameter (its unit); a branch ends on the bound it reaches.
    start : {"auto", "hopf", "cycle"}
        ``hopf``: a branch from every Hopf point in the range, first cycle from the normal form
        (velocity half-range ``amplitude`` V, on the side of the branch); ``cycle``: one branch
        from ``guess`` or, without it, from the cycle a run settles on at ``lo``, continued
        toward ``hi``; ``auto``: ``hopf`` when the range has a Hopf point, else ``cycle``.
    amplitude : float
        Size of the first cycle from a Hopf point.
    max_points : int
        Points per branch at most.
    method, rtol : str, float
        The engine's stepper and the tolerance of the return map's runs.
    progress : bool, optional
        tqdm bar on stderr; default only when stderr is a terminal.
    stop_at : str, optional
        End each branch at its first special point of this type (e.g. ``"fold"``).

    Returns
    -------
    CycleContinuation

    Raises
    ------
    ParameterError
        An unknown parameter, an empty range, ``m <= 0``, or a start where no Hopf point
        (``start="hopf"``) or no cycle can be found (the message says which).
    CycleError
        No first cycle could be corrected from a Hopf point.
    """
    t0 = time.perf_counter()
    unit = _check(p, name, lo, hi, start, stop_at, amplitude, max_points)
    hopfs = hopf_points(p, name, lo, hi) if start in ("auto", "hopf") and guess is None else []
    if start == "hopf" and not hopfs:
        raise ParameterError(f"no Hopf point of model {p.model.name!r} for {name} in [{lo:g}, {hi:g}] {unit}: the "
                             "critical pair of steady sliding does not cross the imaginary axis there "
                             "(use start='cycle')")
    branches, specials, runs = [], [], 0
    stop = () if stop_at is None else (stop_at,)
    with _progress(max_points * max(1, len(hopfs)), progress, f"cycles in {name}") as bar:
        def tick(pt: Point) -> None:
            bar.update(1)
            bar.set_postfix_str(f"{name}={pt.data.params[name]:.6g}")

        def run(prob: CycleProblem, w0: np.ndarray, direction: np.ndarray, ds: float) -> Result:
            return continue_branch(prob, w0, direction, bounds=(lo, hi), stop_at=stop, progress=tick,
                                   settings=replace(SETTINGS, ds=ds, max_points=max_points))

        for P_H in hopfs:
            prob, res, hopf = _from_hopf(p, name, P_H, amplitude, method, rtol, run)
            br, sp = _branch(prob, res, "hopf")
            branches.append(br)
            specials += [hopf, *sp]
            runs += prob.runs
        if not hopfs:
            c = guess if guess is not None else _cycle_at(p, name, lo, method, rtol)
            prob, res = _from_cycle(p, name, c, rtol, run)
            br, sp = _branch(prob, res, "cycle")
            branches.append(br)
            specials += sp
            runs += prob.runs
    stats = dict(engine_runs=runs, points=sum(len(b.points) for b in branches), rtol=rtol)
    return CycleContinuation(params=p, name=name, unit=unit, lo=float(lo), hi=float(hi), branches=branches,
                             special_points=specials, wall_time=time.perf_counter() - t0, stats=stats)
