r"""Pseudo-arclength continuation of cycles in any parameter, with its special points.

The cycles are a :class:`CycleProblem` of the generic continuer
(:func:`granfric.cycles.continuer.continue_branch`: tangent, corrector, step control, events).
The unknowns are :math:`w = (s_0/S_s,\ z_0/S_z,\ T/S_T,\ P/S_P)` (the section point, the
period and the parameter, each over its scale at the start), the equations the periodicity
condition of :mod:`granfric.cycles.shooting` (over ``(S_s, V, S_z)``).  Its 3 x 4 Jacobian has
the shooting Jacobian in ``(s_0, z_0, T)`` (variational equations with saltations) and a forward
difference in ``P``.

Special points are sign changes of the problem's test functions between consecutive points,
located by the continuer (Illinois in the arclength):

fold
    the parameter component of the tangent (a real multiplier crosses +1: the branch turns),
    counted only where it changes sign by more than its error (:meth:`CycleProblem.test_errors`:
    the shooting's tolerance through the differenced parameter column and the monodromy, over
    the smallest singular value of the 3 x 4 Jacobian), never at a point the shooting cannot
    resolve from its Hopf point (below), and once per place;
grazing
    :attr:`Cycle.grazing_distance` (``v_min/V`` while the slider never stops, ``-stuck/T`` once
    it sticks): the smooth cycle touches v = 0 and becomes stick-slip, a discontinuity-induced
    bifurcation at which the multipliers jump (one becomes 0);
period doubling
    ``mu + 1`` for the most negative real multiplier;
hopf
    the start of a branch from a Hopf point, and its end where the amplitude vanishes: the problem
    refuses a smooth cycle whose velocity range is below :data:`HOPF_END_FRACTION` of the first
    point's, and the Hopf point is the crossing of the critical pair next to it.  Before that, a
    smooth cycle whose largest multiplier is within the shooting's accuracy
    (:attr:`Cycle.multiplier_tol`) of 1 while the fixed point's critical pair is too
    (``|exp(Re(lambda) T) - 1|`` within it) is the branch's last shooting point: the
    periodicity condition no longer resolves the parameter there (its error grows like
    ``1 / |1 - mu|``), and the branch ends at the Hopf point on the normal form's
    ``P - P_H = c A^2`` (:func:`~granfric.cycles.hopf_start.hopf_branch`), stated with the Hopf
    point.

A branch ends when it leaves ``[lo, hi]`` (its points all lie inside), at ``max_points``, at the
first special point of type ``stop_at``, at a Hopf point, or when the step falls below
:data:`DS_MIN`.
"""
from __future__ import annotations

import math
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass, field, replace

import numpy as np

from granfric.cycles.continuer import ContinuationError, Event, Point, Result, Settings, continue_branch, tangent
from granfric.cycles.hopf_start import FIRST_AMPLITUDE, critical_real_part, hopf_branch, hopf_points, hopf_start
from granfric.cycles.shooting import (
    NOISE_STEP,
    SHOOT_RTOL,
    Cycle,
    CycleError,
    find_cycle,
    flow_end,
    measure_cycle,
    periodicity,
    section_state,
    shooting_method,
)
from granfric.model.params import PARAM_INFO, ParameterError, Params
from granfric.simulation.sensitivity import FlowSensitivity
from granfric.simulation.stiffness import state_scales

__all__ = ["SPECIAL_TYPES", "Branch", "CycleContinuation", "CycleProblem", "SpecialPoint", "continue_cycles"]

SPECIAL_TYPES = ("hopf", "grazing", "fold", "period_doubling")
#: relative forward-difference step of the parameter column
FD_REL_STEP = 1e-6
#: step control in the scaled unknowns
DS_MAX = 0.05
DS_MIN = 1e-7
#: the continuer's settings: Newton to a scaled step of 1e-9 (or the flow's noise floor) in at most 8
#: iterations; special points to 1e-9 in the arclength
SETTINGS = Settings(ds=0.01, ds_min=DS_MIN, ds_max=DS_MAX, newton_tol=1e-9, noise_tol=NOISE_STEP, newton_maxiter=8,
                    min_tangent_cos=0.9, locate_tol=1e-9, locate_maxiter=40)
#: tries of the first cycle from a Hopf point, halving its amplitude each time
FIRST_TRIES = 5
#: a located turning point with its largest multiplier within this of 1 is a smooth fold
FOLD_MU_TOL = 1e-3
#: a smooth cycle whose velocity range is below this fraction of the first cycle's ends the branch at a Hopf point
HOPF_END_FRACTION = 1e-3
#: the error of the shooting residual (scaled) in units of the flow's rtol: the global error of a period
RESIDUAL_ERR = 10.0


@dataclass(frozen=True)
class SpecialPoint:
    """A located special point of a branch (``type`` in :data:`SPECIAL_TYPES`)."""

    type: str
    name: str
    value: float
    period: float
    amplitude: float
    cycle: Cycle | None = None
    note: str = ""
    normal_form: dict | None = None

    def to_json(self) -> dict:
        """``type``, the parameter value under its name and as ``value``, ``period``, ``amplitude``."""
        d = dict(type=self.type, parameter=self.name, value=self.value, period=self.period,
                 amplitude=self.amplitude)
        if self.normal_form is not None:
            d["normal_form"] = dict(self.normal_form)
        d[self.name] = self.value
        if self.cycle is not None:
            d.update(kind=self.cycle.kind, v_max=self.cycle.v_max,
                     multipliers=[[float(m.real), float(m.imag)] for m in self.cycle.multipliers])
        if self.note:
            d["note"] = self.note
        return d


@dataclass(frozen=True)
class Branch:
    """Cycles along one branch, in continuation order, and why it ended."""

    name: str
    points: list
    values: np.ndarray
    start: str
    end: str

    def to_json(self) -> list[dict]:
        """One dict per point with the parameter under its name, ``k``, period, amplitude, kind, stability."""
        out = []
        for P, c in zip(self.values, self.points):
            d = {self.name: float(P), "k": c.params.k, "V": c.params.V, **c.to_json()}
            out.append(d)
        return out


@dataclass(frozen=True)
class CycleContinuation:
    """Branches of cycles in parameter ``name`` over ``[lo, hi]`` and their special points."""

    params: Params
    name: str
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
        """``{"parameter", "range", "branches": [{"start", "end", "points": [...]}], "special_points", "stats"}``."""
        return dict(parameter=self.name, unit=PARAM_INFO[self.name][0], range=[self.lo, self.hi],
                    branches=[dict(start=b.start, end=b.end, points=b.to_json()) for b in self.branches],
                    special_points=[sp.to_json() for sp in self.special_points],
                    wall_time=self.wall_time, stats=self.stats)


# ---------------------------------------------------------------------------
# the problem of the continuer
# ---------------------------------------------------------------------------
def _pd_test(c: Cycle) -> float:
    real = [m.real for m in c.multipliers if abs(m.imag) < 1e-9 * max(1.0, abs(m))]
    return min(real) + 1.0 if real else 1.0


class CycleProblem:
    """The periodicity condition in the scaled unknowns ``w`` for parameter ``name`` (module docstring).

    The first point the continuer hands to :meth:`end` is refused when its velocity range is
    below ``min_first`` (it has collapsed onto steady sliding); its range is the reference of the
    Hopf end.
    """

    parameter_index: int = 3
    test_names: tuple[str, ...] = ("fold", "grazing", "period_doubling")

    def __init__(self, params: Params, name: str, scales: np.ndarray, res_scales: np.ndarray, rtol: float,
                 method: str, min_first: float = 0.0):
        self.params, self.name, self.rtol, self.method = params, name, rtol, method
        self.scales, self.res_scales = np.asarray(scales, dtype=float), np.asarray(res_scales, dtype=float)
        self.min_first, self.swing_ref = min_first, math.nan
        self.runs = 0
        self._last: tuple[bytes, np.ndarray, np.ndarray, FlowSensitivity] | None = None

    def parameter(self, w: np.ndarray) -> float:
        return float(w[3] * self.scales[3])

    def at(self, w: np.ndarray) -> Params:
        return self.params.replace(**{self.name: self.parameter(w)})

    def w_of(self, c: Cycle) -> np.ndarray:
        return np.array([c.x0[0], c.x0[2], c.period, getattr(c.params, self.name)]) / self.scales

    def _evaluate(self, w: np.ndarray) -> tuple[np.ndarray, np.ndarray, FlowSensitivity]:
        """Scaled residual (3,), its 3 x 4 Jacobian and the flow at ``w`` (those of the last ``w`` are kept)."""
        if self._last is None or self._last[0] != w.tobytes():
            s0, z0, T = w[:3] * self.scales[:3]
            if not T > 0:
                raise CycleError(f"period T = {T:.6g} s: the corrector left T > 0")
            R, J, fs = periodicity(self.at(w), s0, z0, T, self.rtol, self.method)
            h = FD_REL_STEP * abs(w[3])
            w_h = w.copy()
            w_h[3] += h
            p_h = self.at(w_h)
            x0_h = section_state(p_h, s0, z0)
            R_h = flow_end(p_h, x0_h, T, self.rtol, self.method) - x0_h  # the parameter column needs no matrix
            self.runs += 2
            Jw = np.empty((3, 4))
            Jw[:, :3] = J * self.scales[:3] / self.res_scales[:, None]
            Jw[:, 3] = (R_h - R) / h / self.res_scales
            self._last = (w.tobytes(), R / self.res_scales, Jw, fs)
        return self._last[1], self._last[2], self._last[3]

    def residual(self, w: np.ndarray) -> np.ndarray:
        return self._evaluate(w)[0]

    def jacobian(self, w: np.ndarray) -> np.ndarray:
        return self._evaluate(w)[1]

    def measure(self, w: np.ndarray, tangent: np.ndarray, jacobian: np.ndarray) -> Cycle:
        R, _J, fs = self._evaluate(w)
        p = self.at(w)
        s0, z0, T = w[:3] * self.scales[:3]
        return measure_cycle(p, section_state(p, s0, z0), T, fs, rtol=self.rtol, residual=float(np.max(np.abs(R))),
                             stats=dict(method=self.method), method=self.method)

    def tests(self, w: np.ndarray, tangent: np.ndarray, data: Cycle) -> list[float]:
        return [float(tangent[3]), data.grazing_distance, _pd_test(data)]

    def unresolved(self, w: np.ndarray, data: Cycle) -> bool:
        """A smooth cycle the shooting cannot tell from its Hopf point: its largest multiplier and the
        fixed point's critical multiplier ``exp(Re(lambda) T)`` both within ``multiplier_tol`` of 1."""
        if data.kind != "smooth" or abs(abs(data.multipliers[0]) - 1) > data.multiplier_tol:
            return False
        alpha = critical_real_part(self.params, self.name, self.parameter(w))
        return bool(math.isfinite(alpha) and abs(math.expm1(alpha * data.period)) <= data.multiplier_tol)

    def test_errors(self, w: np.ndarray, tangent: np.ndarray, data: Cycle) -> list[float]:
        """Errors of the test values: the fold test's first-order error, the others exact.

        The tangent is the null vector of ``Jw``; an error ``dJ`` of the matrix turns it by
        ``|dJ t| / sigma_3`` (``sigma_3`` the smallest singular value of ``Jw``).  The parameter
        column is a forward difference of two residuals, each in error by :data:`RESIDUAL_ERR`
        ``rtol``, over ``FD_REL_STEP |w_P|``; the state columns carry the monodromy's error
        ``multiplier_tol``.  A point the shooting cannot resolve from its Hopf point sees no fold.
        """
        if self.unresolved(w, data):
            return [math.inf, 0.0, 0.0]
        Jw = self.jacobian(w)
        sigma = float(np.linalg.svd(Jw, compute_uv=False)[-1])
        d_col = 2 * RESIDUAL_ERR * self.rtol / (FD_REL_STEP * abs(w[3]))
        d_t = (d_col * abs(tangent[3]) + data.multiplier_tol * float(np.linalg.norm(tangent[:3]))) / sigma
        return [d_t if sigma > 0 else math.inf, 0.0, 0.0]

    def final(self, w: np.ndarray, data: Cycle) -> str | None:
        """``"hopf"`` at the first point the shooting cannot resolve from its Hopf point (:meth:`unresolved`)."""
        return "hopf" if self.unresolved(w, data) else None

    def end(self, w: np.ndarray, data: Cycle) -> str | None:
        swing = data.v_max - data.v_min
        if math.isnan(self.swing_ref):
            if swing < self.min_first:
                return "the first cycle collapsed onto steady sliding"
            self.swing_ref = abs(swing)
        elif data.kind == "smooth" and abs(swing) < HOPF_END_FRACTION * self.swing_ref:
            return "hopf"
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


def _same_place(a: SpecialPoint, b: SpecialPoint, rtol: float) -> bool:
    """Two points of the same parameter and amplitude to the shooting's accuracy (``1e3 rtol`` relative)."""
    tol = 1e3 * rtol
    return abs(a.value - b.value) <= tol * max(abs(a.value), abs(b.value)) and \
        abs(a.amplitude - b.amplitude) <= tol * max(abs(a.amplitude), abs(b.amplitude))


def _end_hopf(prob: CycleProblem, a: Point, b: Point) -> SpecialPoint:
    """The Hopf point where the branch's amplitude vanishes: the crossing of the critical pair next to ``b``.

    It is looked for about the parameter where the squared velocity range, linear in the parameter
    next to a Hopf point (the normal form's r^2 = -alpha / (omega l1)), extrapolates from ``a`` and ``b`` to 0.
    """
    Pa, Pb = prob.parameter(a.w), prob.parameter(b.w)
    Aa, Ab = ((pt.data.v_max - pt.data.v_min) ** 2 for pt in (a, b))
    P0 = Pb - Ab * (Pb - Pa) / (Ab - Aa) if Ab != Aa else Pb
    d = 2 * (abs(P0 - Pb) + abs(Pb - Pa))
    found = hopf_points(prob.params, prob.name, P0 - d, P0 + d, n=9)
    P_H = min(found, key=lambda x: abs(x - Pb)) if found else Pb
    return SpecialPoint(type="hopf", name=prob.name, value=float(P_H), period=b.data.period, amplitude=0.0,
                        note="the amplitude vanishes: the branch ends at a Hopf point")


def _end_on_normal_form(prob: CycleProblem, a: Point, b: Point) -> SpecialPoint:
    """The Hopf point after the last resolved shooting point ``b``, joined to it by the normal form's branch.

    The note states the normal form's ``P - P_H`` at ``b``'s amplitude against the shooting's, and the
    shooting's resolution there: ``multiplier_tol / |2 T dRe(lambda)/dP|`` (the radial multiplier of a
    small cycle is ``exp(-2 alpha T)``).
    """
    hopf = _end_hopf(prob, a, b)
    c = b.data
    try:
        nf = hopf_branch(prob.params, prob.name, hopf.value)
    except ParameterError as exc:
        return replace(hopf, note=f"{hopf.note}; the last shooting point's multipliers are 1 within their "
                                  f"accuracy, and the normal form is unavailable there: {exc}")
    shot, pred = prob.parameter(b.w) - hopf.value, nf.offset(c.amplitude)
    resolution = c.multiplier_tol / abs(2 * c.period * nf.slope)
    note = (f"the branch ends on the normal form: below the last shooting point (amplitude {c.amplitude:.4g} N, "
            f"|1 - mu| = {abs(abs(c.multipliers[0]) - 1):.2g}, within the shooting's accuracy "
            f"{c.multiplier_tol:.2g}) the cycles are {prob.name} - {prob.name}_H = {nf.coefficient:.6g} A^2 "
            f"(l1 = {nf.l1:.6g}, dRe(lambda)/d{prob.name} = {nf.slope:.4g}); at the last point shooting gives "
            f"{shot:+.4g}, the normal form {pred:+.4g} (the shooting's resolution there {resolution:.2g})")
    return replace(hopf, note=note, normal_form=dict(coefficient=nf.coefficient, l1=nf.l1, omega=nf.omega,
                                                     slope=nf.slope, last_amplitude=c.amplitude,
                                                     last_offset=shot, normal_form_offset=pred,
                                                     resolution=resolution))


def _branch(prob: CycleProblem, res: Result, start: str) -> tuple[Branch, list[SpecialPoint]]:
    """The branch (inside the range: the continuer's point located on the bound is left out) and its special points."""
    pts = res.points[:-1] if res.end == "bound" else res.points
    for pt in pts:
        pt.data.stats["newton_iterations"] = pt.iterations
    specials = _specials(prob, res.events)
    if res.end == "hopf" and res.refused is not None:
        specials.append(_end_hopf(prob, pts[-1], res.refused))
    elif res.end == "hopf" and len(pts) >= 2:
        specials.append(_end_on_normal_form(prob, pts[-2], pts[-1]))
    end = {"bound": "left the range",
           "step": f"step below {DS_MIN:g} at {prob.name} = {prob.parameter(pts[-1].w):.9g}"}.get(res.end, res.end)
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


def _from_hopf(params: Params, name: str, P_H: float, amplitude: float, rtol: float, run: Run
               ) -> tuple[CycleProblem, Result, SpecialPoint]:
    """The branch from the Hopf point ``P_H``; the first cycle halved up to :data:`FIRST_TRIES` times.

    The first cycle is the normal form's prediction corrected on the hyperplane through it orthogonal
    to the secant from the Hopf point: the parameter is free and the distance from the Hopf point
    fixed, which keeps Newton's matrix far better conditioned than at a fixed parameter, where the
    radial multiplier is ``1 - O(r^2)``.
    """
    last = ""
    for i in range(FIRST_TRIES):
        hs = hopf_start(params, name, P_H, amplitude / 2**i)
        p1 = params.replace(**{name: hs.first_value})
        T_H = 2 * math.pi / hs.omega
        sc = state_scales(p1)
        prob = CycleProblem(params, name, np.array([sc[0], sc[2], T_H, abs(P_H)]), sc, rtol,
                            shooting_method(p1, T_H), min_first=0.2 * hs.amplitude_v)
        w_H = np.array([hs.fixed_point[0], hs.fixed_point[2], T_H, P_H]) / prob.scales
        w_p = np.array([hs.guess[0], hs.guess[1], T_H, hs.first_value]) / prob.scales
        try:
            res = run(prob, w_p, w_p - w_H, min(max(float(np.linalg.norm(w_p - w_H)), DS_MIN), DS_MAX))
        except ContinuationError as exc:
            last = str(exc)
            continue
        hopf = SpecialPoint(type="hopf", name=name, value=float(P_H), period=T_H, amplitude=0.0,
                            note=f"l1 = {hs.l1:.6g}: {'subcritical' if hs.l1 > 0 else 'supercritical'}, "
                                 f"cycles for {name} {'>' if hs.side > 0 else '<'} {P_H:.9g}")
        return prob, res, hopf
    raise CycleError(f"no first cycle from the Hopf point at {name} = {P_H:.9g} (last try {name} = "
                     f"{hs.first_value:.12g}, relative offset {hs.first_value / P_H - 1:.2e}, velocity "
                     f"half-range {hs.amplitude_v:.3g} m/s): {last}; start from a simulated cycle instead "
                     "(start='cycle')")


def _from_cycle(params: Params, name: str, c: Cycle, rtol: float, run: Run) -> tuple[CycleProblem, Result]:
    """The branch from the cycle ``c``, toward larger values of the parameter."""
    sc = state_scales(c.params)
    prob = CycleProblem(params, name, np.array([sc[0], sc[2], c.period, abs(getattr(c.params, name))]), sc, rtol,
                        c.stats.get("method", "dp8"))
    w = prob.w_of(c)
    t = tangent(prob.jacobian(w), None)
    return prob, run(prob, w, t if t[3] > 0 else -t, SETTINGS.ds)


def _check(params: Params, name: str, lo: float, hi: float, start: str, stop_at: str | None) -> None:
    if name not in PARAM_INFO:
        raise ParameterError(f"unknown parameter {name!r}: choose one of {', '.join(PARAM_INFO)}")
    if not (math.isfinite(lo) and math.isfinite(hi) and lo < hi):
        raise ParameterError(f"empty range [{lo!r}, {hi!r}] for {name}: need from < to, both finite")
    if stop_at is not None and stop_at not in SPECIAL_TYPES:
        raise ParameterError(f"stop_at = {stop_at!r}: choose one of {', '.join(SPECIAL_TYPES)}")
    if start not in ("auto", "hopf", "cycle"):
        raise ParameterError(f"start = {start!r}: choose 'auto', 'hopf' or 'cycle'")
    if params.quasistatic:
        raise ParameterError("m = 0: cycles are continued in the inertial model (m > 0)")


def continue_cycles(params: Params, name: str, lo: float, hi: float, *, start: str = "auto",
                    guess: Cycle | None = None, amplitude: float = FIRST_AMPLITUDE, max_points: int = 400,
                    rtol: float = SHOOT_RTOL, progress: bool | None = None,
                    stop_at: str | None = None) -> CycleContinuation:
    """Continue the cycles in parameter ``name`` over ``[lo, hi]``, locating Hopf, grazing, fold and PD points.

    Parameters
    ----------
    params : Params
        Inertial parameters (SI); ``name`` is varied, the others fixed.
    name : str
        Any parameter of :data:`~granfric.model.params.PARAM_INFO` (``V``, ``k``, ``m``, ...).
    lo, hi : float
        The range of the parameter; a branch ends when it leaves it.
    start : {"auto", "hopf", "cycle"}
        ``hopf``: a branch from every Hopf point in the range, first cycle from the normal form
        (velocity half-range ``amplitude`` V, on the side of the branch); ``cycle``: one branch
        from ``guess`` or, without it, from the cycle a run settles on at ``lo``, continued
        toward ``hi``; ``auto``: ``hopf`` when the range has a Hopf point, else ``cycle``.
    amplitude : float
        Size of the first cycle from a Hopf point.
    max_points : int
        Points per branch at most.
    rtol : float
        Tolerance of the shooting flow.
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
        An unknown parameter, an empty range, or a start where no Hopf point (``start="hopf"``)
        or no cycle can be found (the message says which).
    """
    t0 = time.perf_counter()
    _check(params, name, lo, hi, start, stop_at)
    hopfs = hopf_points(params, name, lo, hi) if start in ("auto", "hopf") and guess is None else []
    if start == "hopf" and not hopfs:
        raise ParameterError(f"no Hopf point for {name} in [{lo:g}, {hi:g}]: the critical pair does not cross "
                             "the imaginary axis there (use start='cycle')")
    branches, specials, runs = [], [], 0
    stop = () if stop_at is None else (stop_at,)
    with _progress(max_points * max(1, len(hopfs)), progress, f"cycles in {name}") as bar:
        def tick(pt: Point) -> None:
            bar.update(1)
            bar.set_postfix_str(f"{name}={getattr(pt.data.params, name):.6g}")

        def run(prob: CycleProblem, w0: np.ndarray, direction: np.ndarray, ds: float) -> Result:
            return continue_branch(prob, w0, direction, bounds=(lo, hi), stop_at=stop, progress=tick,
                                   settings=replace(SETTINGS, ds=ds, max_points=max_points))

        if hopfs:
            for P_H in hopfs:
                prob, res, hopf = _from_hopf(params, name, P_H, amplitude, rtol, run)
                br, sp = _branch(prob, res, "hopf")
                branches.append(br)
                specials += [hopf, *sp]
                runs += prob.runs
        else:
            c = guess if guess is not None else _cycle_at(params, name, lo)
            prob, res = _from_cycle(params, name, c, rtol, run)
            br, sp = _branch(prob, res, "cycle")
            branches.append(br)
            specials += sp
            runs += prob.runs
    stats = dict(flow_runs=runs, points=sum(len(b.points) for b in branches), rtol=rtol)
    return CycleContinuation(params=params, name=name, lo=float(lo), hi=float(hi), branches=branches,
                             special_points=specials, wall_time=time.perf_counter() - t0, stats=stats)


def _cycle_at(params: Params, name: str, value: float) -> Cycle:
    try:
        return find_cycle(params.replace(**{name: float(value)}))
    except CycleError as exc:
        raise ParameterError(f"no cycle to start from at {name} = {value:g} (and no Hopf point in the range): "
                             f"{exc}") from exc
