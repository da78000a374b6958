r"""Pseudo-arclength continuation of cycles in any parameter, with its special points.

The unknowns are :math:`w = (s_0/S_s,\ z_0/S_z,\ T/S_T,\ P/S_P)` (the section point, the
period and the parameter, each over its scale at the start), the equations the periodicity
condition of :mod:`granfric.cycles.shooting` (over ``(S_s, V, S_z)``) and the arclength
condition :math:`t\cdot(w - w_a) = \Delta\sigma` along the unit tangent ``t`` at the last point
``w_a``.  Newton's matrix has the shooting Jacobian in ``(s_0, z_0, T)`` (variational equations
with saltations) and a forward difference in ``P``.  The tangent is the null vector of the
3 x 4 Jacobian, oriented along the previous one.

Special points are detected between consecutive points by a sign change of a test function and
located by regula falsi (Illinois) in the arclength ``sigma`` from the point before:

fold
    the parameter component of the tangent (a real multiplier crosses +1: the branch turns);
grazing
    :attr:`Cycle.grazing_distance` (``v_min/V`` while the slider never stops, ``-stuck/T`` once
    it sticks): the smooth cycle touches v = 0 and becomes stick-slip, a discontinuity-induced
    bifurcation at which the multipliers jump (one becomes 0);
period doubling
    ``mu + 1`` for the most negative real multiplier;
hopf
    the branch's end where its amplitude vanishes: the start of a branch from a Hopf point.
"""
from __future__ import annotations

import math
import sys
import time
from dataclasses import dataclass, field, replace

import numpy as np

from granfric.cycles.hopf_start import FIRST_AMPLITUDE, hopf_points, hopf_start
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
from granfric.simulation.stiffness import state_scales

__all__ = ["SPECIAL_TYPES", "Branch", "CycleContinuation", "SpecialPoint", "continue_cycles"]

SPECIAL_TYPES = ("hopf", "grazing", "fold", "period_doubling")
#: relative forward-difference step of the parameter column
FD_REL_STEP = 1e-6
#: corrector: scaled Newton step at convergence, and its iteration budget
CORRECTOR_XTOL = 1e-9
CORRECTOR_MAXITER = 8
#: step control in the scaled unknowns
DS_MAX = 0.05
DS_MIN = 1e-7
#: smallest cosine between consecutive tangents of an accepted step
MIN_TANGENT_COS = 0.9
#: location of special points: relative width of the final bracket in sigma
LOCATE_RTOL = 1e-6
LOCATE_MAXITER = 40
#: tries of the first cycle from a Hopf point, halving its amplitude each time
FIRST_TRIES = 5
#: a located turning point with its largest multiplier within this of 1 is a smooth fold
FOLD_MU_TOL = 1e-3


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

    def to_json(self) -> dict:
        """``type``, the parameter value under its name and as ``value``, ``period``, ``amplitude``."""
        d = dict(type=self.type, parameter=self.name, value=self.value, period=self.period,
                 amplitude=self.amplitude)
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
# the extended system in scaled unknowns
# ---------------------------------------------------------------------------
@dataclass
class _System:
    """The periodicity condition in the scaled unknowns ``w``, for parameter ``name``."""

    params: Params
    name: str
    scales: np.ndarray          # S_s, S_z, S_T, S_P
    res_scales: np.ndarray      # S_s, V, S_z
    rtol: float
    method: str = "dp8"
    runs: int = 0

    def at(self, w: np.ndarray) -> Params:
        return self.params.replace(**{self.name: float(w[3] * self.scales[3])})

    def w_of(self, c: Cycle) -> np.ndarray:
        return np.array([c.x0[0], c.x0[2], c.period, getattr(c.params, self.name)]) / self.scales

    def residual(self, w: np.ndarray):
        """Scaled residual (3,), its 3 x 4 Jacobian in w, and the flow at ``w``."""
        p = self.at(w)
        s0, z0, T = w[:3] * self.scales[:3]
        R, J, fs = periodicity(p, s0, z0, T, self.rtol, self.method)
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
        return R / self.res_scales, Jw, fs


def _tangent(Jw: np.ndarray, t_prev: np.ndarray | None) -> np.ndarray:
    t = np.linalg.svd(Jw)[2][-1]
    if t_prev is not None and float(t @ t_prev) < 0:
        t = -t
    return t


def _correct(sys_: _System, w_a: np.ndarray, t_a: np.ndarray, sigma: float):
    """Newton on ``R(w) = 0``, ``t_a . (w - w_a) = sigma`` from ``w_a + sigma t_a``; None if it fails."""
    w = w_a + sigma * t_a
    prev = math.inf
    for it in range(1, CORRECTOR_MAXITER + 1):
        try:
            R, Jw, fs = sys_.residual(w)
        except (RuntimeError, ParameterError):
            return None
        G = np.append(R, t_a @ (w - w_a) - sigma)
        try:
            dw = np.linalg.solve(np.vstack([Jw, t_a]), -G)
        except np.linalg.LinAlgError:
            return None
        w = w + dw
        if not (w[2] > 0 and np.all(np.isfinite(w))):
            return None
        step = float(np.max(np.abs(dw)))
        if step < CORRECTOR_XTOL or (step < NOISE_STEP and step > 0.5 * prev):
            try:
                R, Jw, fs = sys_.residual(w)
            except (RuntimeError, ParameterError):
                return None
            return w, Jw, fs, it, float(np.max(np.abs(R)))
        prev = step
    return None


@dataclass
class _Point:
    w: np.ndarray
    t: np.ndarray
    cycle: Cycle


def _point(sys_: _System, w, Jw, fs, t_prev, residual, iters) -> _Point | None:
    p = sys_.at(w)
    s0, z0, T = w[:3] * sys_.scales[:3]
    try:
        c = measure_cycle(p, section_state(p, s0, z0), T, fs, rtol=sys_.rtol, residual=residual,
                          stats=dict(newton_iterations=iters, method=sys_.method), method=sys_.method)
    except (CycleError, RuntimeError):
        return None
    return _Point(w=w, t=_tangent(Jw, t_prev), cycle=c)


# ---------------------------------------------------------------------------
# test functions and their location
# ---------------------------------------------------------------------------
def _pd_test(c: Cycle) -> float:
    real = [m.real for m in c.multipliers if abs(m.imag) < 1e-9 * max(1.0, abs(m))]
    return min(real) + 1.0 if real else 1.0


TESTS = {
    "fold": lambda pt: float(pt.t[3]),
    "grazing": lambda pt: pt.cycle.grazing_distance,
    "period_doubling": lambda pt: _pd_test(pt.cycle),
}


def _locate(sys_: _System, a: _Point, b: _Point, kind: str) -> tuple[_Point, list[_Point]]:
    """Illinois regula falsi on the test function in the arclength from ``a`` along ``a.t``.

    Returns the last point and every point evaluated (``a`` and ``b`` included).
    """
    fn = TESTS[kind]
    lo, hi = 0.0, float(a.t @ (b.w - a.w))
    f_lo, f_hi = fn(a), fn(b)
    best, side, seen = b, 0, [a, b]
    for _ in range(LOCATE_MAXITER):
        if abs(hi - lo) <= LOCATE_RTOL * abs(hi) + 1e-14:
            break
        sig = hi - f_hi * (hi - lo) / (f_hi - f_lo) if f_hi != f_lo else 0.5 * (lo + hi)
        if not (min(lo, hi) < sig < max(lo, hi)):
            sig = 0.5 * (lo + hi)
        got = _correct(sys_, a.w, a.t, sig)
        pt = _point(sys_, got[0], got[1], got[2], a.t, got[4], got[3]) if got else None
        if pt is None:
            break
        f = fn(pt)
        best = pt
        seen.append(pt)
        if f * f_hi < 0:
            lo, f_lo = hi, f_hi
            if side == -1:
                f_lo *= 0.5
            side = -1
        else:
            if side == 1:
                f_lo *= 0.5
            side = 1
        hi, f_hi = sig, f
        if f == 0:
            break
    return best, seen


def _special(sys_: _System, pt: _Point, kind: str, note: str = "") -> SpecialPoint:
    c = pt.cycle
    return SpecialPoint(type=kind, name=sys_.name, value=float(pt.w[3] * sys_.scales[3]), period=c.period,
                        amplitude=c.amplitude, cycle=c, note=note)


def _fold(sys_: _System, a: _Point, seen: list[_Point]) -> SpecialPoint:
    """The turning point: the extreme parameter among the points of the location.

    At a smooth fold that is where the tangent's parameter component vanishes; where the branch
    turns at a corner (a grazing that is also a fold) the test function jumps there, and the
    extreme parameter is still the turning point.
    """
    P = np.array([pt.w[3] for pt in seen])
    turn = seen[int(np.argmax(P) if a.t[3] > 0 else np.argmin(P))]
    mu = abs(turn.cycle.multipliers[0])
    if abs(mu - 1) <= FOLD_MU_TOL:
        note = f"largest multiplier {mu:.7f} at the turning point ({turn.cycle.kind} cycle)"
    else:
        note = (f"non-smooth: the branch turns at a corner; largest multiplier {mu:.6g} nearest the corner "
                f"({turn.cycle.kind} cycle), not 1")
    return _special(sys_, turn, "fold", note)


def _detect(sys_: _System, a: _Point, b: _Point) -> list[SpecialPoint]:
    """The special points between ``a`` and ``b``; a fold at a corner of the branch is its grazing point."""
    found: dict[str, SpecialPoint] = {}
    for kind, fn in TESTS.items():
        fa, fb = fn(a), fn(b)
        if fa * fb < 0:
            best, seen = _locate(sys_, a, b, kind)
            found[kind] = _fold(sys_, a, seen) if kind == "fold" else _special(sys_, best, kind)
    fold, graze = found.get("fold"), found.get("grazing")
    if fold is not None and graze is not None and fold.note.startswith("non-smooth"):
        found["fold"] = replace(graze, type="fold", note="non-smooth: the branch turns at its grazing point "
                                f"(the largest multiplier jumps there; {fold.note.split('; ')[-1]})")
    return list(found.values())


# ---------------------------------------------------------------------------
# one branch
# ---------------------------------------------------------------------------
def _progress(total: int, progress: bool | None, desc: str):
    from tqdm import tqdm

    show = sys.stderr.isatty() if progress is None else bool(progress)
    return tqdm(total=total, desc=desc, unit="pt", disable=not show, file=sys.stderr, leave=False)


def _step(sys_: _System, a: _Point, ds: float) -> tuple[_Point | None, float]:
    """One accepted step from ``a`` (the step size halved until it is), and the next step size."""
    while ds >= DS_MIN:
        got = _correct(sys_, a.w, a.t, ds)
        if got is not None:
            b = _point(sys_, got[0], got[1], got[2], a.t, got[4], got[3])
            if b is not None and float(b.t @ a.t) >= MIN_TANGENT_COS:
                grow = 1.5 if got[3] <= 3 else (1.0 if got[3] <= 5 else 0.5)
                return b, min(ds * grow, DS_MAX)
        ds *= 0.5
    return None, ds


def _branch(sys_: _System, first: _Point, ds: float, lo: float, hi: float, max_points: int, bar,
            start: str, stop_at: str | None = None) -> tuple[Branch, list[SpecialPoint]]:
    pts, specials, end = [first], [], "max_points"
    a = first
    a_ref = abs(first.cycle.v_max - first.cycle.v_min)
    while len(pts) < max_points:
        b, ds = _step(sys_, a, ds)
        if b is None:
            end = f"step below {DS_MIN:g} at {sys_.name} = {a.w[3] * sys_.scales[3]:.9g}"
            break
        found = _detect(sys_, a, b)
        specials += found
        P = b.w[3] * sys_.scales[3]
        pts.append(b)
        if stop_at is not None and any(sp.type == stop_at for sp in found):
            end = stop_at
            break
        bar.update(1)
        bar.set_postfix_str(f"{sys_.name}={P:.6g}")
        if not lo <= P <= hi:
            pts.pop()
            end = "left the range"
            break
        if b.cycle.kind == "smooth" and abs(b.cycle.v_max - b.cycle.v_min) < 1e-3 * a_ref:
            specials.append(_end_hopf(sys_, a, b))
            end = "hopf"
            break
        a = b
    values = np.array([pt.w[3] * sys_.scales[3] for pt in pts])
    return Branch(name=sys_.name, points=[pt.cycle for pt in pts], values=values, start=start, end=end), specials


def _end_hopf(sys_: _System, a: _Point, b: _Point) -> SpecialPoint:
    """The Hopf point where the branch's amplitude vanishes: the crossing of the critical pair near ``b``."""
    Pa, Pb = a.w[3] * sys_.scales[3], b.w[3] * sys_.scales[3]
    d = 2 * abs(Pb - Pa)
    found = hopf_points(sys_.params, sys_.name, Pb - d, Pb + d, n=9)
    P_H = min(found, key=lambda x: abs(x - Pb)) if found else Pb
    return SpecialPoint(type="hopf", name=sys_.name, value=float(P_H), period=b.cycle.period, amplitude=0.0,
                        note="the amplitude vanishes: the branch ends at a Hopf point")


def _system(params: Params, name: str, c: Cycle, rtol: float) -> _System:
    sc = state_scales(c.params)
    P = getattr(c.params, name)
    scales = np.array([sc[0], sc[2], c.period, abs(P)])
    return _System(params=params, name=name, scales=scales, res_scales=sc.copy(), rtol=rtol,
                   method=c.stats.get("method", "dp8"))


def _first_from_hopf(params: Params, name: str, P_H: float, amplitude: float, rtol: float):
    """The first cycle: the corrector from the Hopf point along the secant to the normal form's prediction.

    The parameter is free and the distance from the Hopf point fixed, which keeps Newton's matrix
    far better conditioned than at a fixed parameter, where the radial multiplier is ``1 - O(r^2)``.
    """
    hs = hopf_start(params, name, P_H, amplitude)
    p1 = params.replace(**{name: hs.first_value})
    T_H = 2 * math.pi / hs.omega
    sc = state_scales(p1)
    sys_ = _System(params=params, name=name, scales=np.array([sc[0], sc[2], T_H, abs(P_H)]), res_scales=sc,
                   rtol=rtol, method=shooting_method(p1, T_H))
    w_H = np.array([hs.fixed_point[0], hs.fixed_point[2], T_H, P_H]) / sys_.scales
    w_p = np.array([hs.guess[0], hs.guess[1], T_H, hs.first_value]) / sys_.scales
    sigma = float(np.linalg.norm(w_p - w_H))
    secant = (w_p - w_H) / sigma
    got = _correct(sys_, w_H, secant, sigma)
    first = _point(sys_, got[0], got[1], got[2], secant, got[4], got[3]) if got else None
    if first is not None and first.cycle.v_max - first.cycle.v_min < 0.2 * hs.amplitude_v:
        first = None  # collapsed onto steady sliding
    return hs, sys_, first, sigma


def _from_hopf(params: Params, name: str, P_H: float, amplitude: float, rtol: float):
    for i in range(FIRST_TRIES):
        hs, sys_, first, sigma = _first_from_hopf(params, name, P_H, amplitude / 2**i, rtol)
        if first is not None:
            break
    else:
        raise CycleError(f"no first cycle from the Hopf point at {name} = {P_H:.9g} (last try {name} = "
                         f"{hs.first_value:.12g}, relative offset {hs.first_value / P_H - 1:.2e}, velocity "
                         f"half-range {hs.amplitude_v:.3g} m/s): the corrector did not converge; start from a "
                         "simulated cycle instead (start='cycle')")
    hopf = SpecialPoint(type="hopf", name=name, value=float(P_H), period=2 * math.pi / hs.omega, amplitude=0.0,
                        note=f"l1 = {hs.l1:.6g}: {'subcritical' if hs.l1 > 0 else 'supercritical'}, "
                             f"cycles for {name} {'>' if hs.side > 0 else '<'} {P_H:.9g}")
    return sys_, first, sigma, hopf


def _from_cycle(params: Params, name: str, c: Cycle, toward: float, rtol: float):
    sys_ = _system(params, name, c, rtol)
    w = sys_.w_of(c)
    _R, Jw, _fs = sys_.residual(w)
    t = _tangent(Jw, None)
    if (t[3] > 0) != (toward > 0):
        t = -t
    return sys_, _Point(w=w, t=t, cycle=c)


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
    with _progress(max_points * max(1, len(hopfs)), progress, f"cycles in {name}") as bar:
        if hopfs:
            for P_H in hopfs:
                sys_, first, ds, hopf = _from_hopf(params, name, P_H, amplitude, rtol)
                br, sp = _branch(sys_, first, min(ds, DS_MAX), lo, hi, max_points, bar, "hopf", stop_at)
                branches.append(br)
                specials += [hopf, *sp]
                runs += sys_.runs
        else:
            c = guess if guess is not None else _cycle_at(params, name, lo)
            sys_, first = _from_cycle(params, name, c, hi - lo, rtol)
            br, sp = _branch(sys_, first, 0.01, lo, hi, max_points, bar, "cycle", stop_at)
            branches.append(br)
            specials += sp
            runs += sys_.runs
    stats = dict(flow_runs=runs, points=sum(len(b.points) for b in branches), rtol=rtol)
    return CycleContinuation(params=params, name=name, lo=float(lo), hi=float(hi), branches=branches,
                             special_points=specials, wall_time=time.perf_counter() - t0, stats=stats)


def _cycle_at(params: Params, name: str, value: float) -> Cycle:
    try:
        return find_cycle(params.replace(**{name: float(value)}))
    except CycleError as exc:
        raise ParameterError(f"no cycle to start from at {name} = {value:g} (and no Hopf point in the range): "
                             f"{exc}") from exc
