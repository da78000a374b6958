"""Planning a phase diagram before its first step: the grid, each point's duration and RK4 step,
the perturbation applied, and the step budget of the batch kernel (see :mod:`granfric.scenes.phase`)."""
from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from functools import cache

import numpy as np
import sympy as sp

from granfric.analysis.hopf import jacobian_at, steady_values
from granfric.model.params import ParameterError
from granfric.model.spec import Model, ModelParams
from granfric.simulation.engine_run import state_bounds
from granfric.simulation.methods import METHODS
from granfric.simulation.regime import DECAY_TOL

__all__ = [
    "DEFAULT_PERIODS",
    "STEP_BUDGET",
    "PhasePlan",
    "PointsPlan",
    "check_step_budget",
    "default_dz",
    "linear_time_scale",
    "perturbed_dz",
    "plan_diagram",
    "plan_points",
    "point_plan",
    "state_scale",
]

DEFAULT_PERIODS = 40.0
#: largest number of RK4 steps a batch phase diagram may take (~5 min on 2 cores)
STEP_BUDGET = 2e9
#: most perturbations a diagram takes (two: the perturbation-dependence test)
MAX_DZ = 2
#: fewest points per grid axis given as a range
MIN_AXIS_POINTS = 2
#: point_plan: run long enough for the amplitude to change by this many DECAY_TOL over a quarter ...
RATE_DECAY_TOLS = 12.0
#: point_plan, unstable fixed point: run this many times the growth time of the perturbation ...
GROWTH_WINDOWS = 2.5
#: ... but at most this many times ``periods`` slowest time scales
MAX_PERIODS_FACTOR = 10.0
#: point_plan: RK4 step at most this fraction of 1/omega (extrema jitter (omega dt)^2/8 << DECAY_TOL)
OMEGA_DT = 0.05
#: point_plan: at least this many RK4 steps per point
MIN_STEPS = 4000
#: default perturbation of the first state variable, a fraction of its size (the paper's 0.002 um of z_m = 8 um)
DZ_FRACTION = 2.5e-4
#: z0 stays below z_m by this relative margin (the quasi-static model needs z0 < z_m)
Z_MAX_MARGIN = 1e-9
#: RK4 steps of a batch point in units of t_end/dt (one run per perturbation)
BATCH_STEPS_PER_LENGTH = 1.0


def _declared_scales(p: ModelParams) -> list[float]:
    """The model's declared slow time scales at ``p`` (s; ``lzh``: ``eta``, ``nu/k``)."""
    fn = _scale_function(p.model)
    return [float(x) for x in fn(*(float(p[n]) for n in p.model.parameter_names))] if fn is not None else []


@cache
def _scale_function(model: Model):
    """``f(*parameter values) -> [time scales]``, lambdified once per model (None without declared ones)."""
    if not model.time_scales:
        return None
    return sp.lambdify(model.parameter_symbols, list(model.time_scales), modules="math")


def linear_time_scale(ev: np.ndarray, declared: Sequence[float] = ()) -> float:
    """``T_base = max(declared, 2 pi/omega)`` (s), ``omega`` the largest ``|Im lambda|``; where both are
    absent (no declared scale, no oscillatory pair), ``1/|lambda|`` of the slowest nonzero eigenvalue."""
    omega = float(np.abs(ev.imag).max()) if ev.size else 0.0
    t_base = max([*declared, 2 * math.pi / omega if omega > 0 else 0.0])
    if t_base > 0:
        return t_base
    rates = np.abs(ev[ev != 0])
    return 1.0 / float(rates.min()) if rates.size else 1.0


def state_scale(p: ModelParams) -> float:
    """The size of the first state variable (the paper's z): the width of its range where finite
    (``lzh``: ``z_m``), else ``|q|`` of steady sliding; 1 in its unit where that is 0."""
    model = p.model
    lo, hi = state_bounds(model, p).get(model.state[0], (-math.inf, math.inf))
    if math.isfinite(lo) and math.isfinite(hi) and hi > lo:
        return hi - lo
    q = abs(float(steady_values(p)[0][2]))
    return q if q > 0 and math.isfinite(q) else 1.0


def default_dz(p: ModelParams) -> float:
    """``-DZ_FRACTION`` times :func:`state_scale` (``lzh`` dry: ``-0.002 um`` of ``z_m = 8 um``)."""
    return -DZ_FRACTION * state_scale(p)


def point_plan(p: ModelParams, inertia: bool | None = None, periods: float = DEFAULT_PERIODS,
               t_end: float | None = None, dz: float | None = None) -> tuple[float, float]:
    """Duration and RK4 step ``(t_end, dt)`` for one point of a diagram (s).

    From the eigenvalues ``lambda`` of the Jacobian at steady sliding: ``T_base``
    of :func:`linear_time_scale` (with the model's declared time scales, ``lzh``:
    ``max(eta, nu/k, 2 pi/omega)``) and ``T_rate = 1/|Re lambda_dom|`` (the least
    damped or fastest growing mode).
    ``t_end = max(periods T_base, min(12 DECAY_TOL T_rate, 10 periods T_base))``:
    long enough for the amplitude to change by more than ``3 DECAY_TOL`` over a
    quarter window (the weakly damped inertial branch needs this), bounded so
    that points at the Hopf line itself do not run forever.  At an unstable
    fixed point started ``dz`` away, the perturbation needs
    ``T_grow = ln(Q/|dz|) T_rate`` (``Q``: :func:`state_scale`) to grow to the
    size of the attractor: ``t_end`` is at least ``2.5 T_grow`` (the window, the
    second half, starts after it), within the same bound.
    ``dt = min(dt_0, 0.05/omega, t_end/4000)``, ``dt_0`` the default RK4 step of
    :func:`~granfric.simulation.batch.simulate_batch`: the sampling jitter of a
    cycle's extrema, ``(omega dt)^2/8``, stays far below ``DECAY_TOL``.
    """
    from granfric.simulation.batch import default_rk4_step
    inertia = p["m"] > 0 if inertia is None else inertia
    ev = np.linalg.eigvals(jacobian_at(p, inertia))
    omega = float(np.abs(ev.imag).max())
    t_base = linear_time_scale(ev, _declared_scales(p))
    if t_end is None:
        re_dom = float(ev.real[np.argmax(ev.real)])
        t_rate = 1.0 / abs(re_dom) if re_dom != 0 else math.inf
        wanted = RATE_DECAY_TOLS * DECAY_TOL * t_rate
        if re_dom > 0 and dz:
            wanted = max(wanted, GROWTH_WINDOWS * math.log(state_scale(p) / abs(dz)) * t_rate)
        t_end = max(periods * t_base, min(wanted, MAX_PERIODS_FACTOR * periods * t_base))
    dt = default_rk4_step(p, t_end, inertia=inertia)
    if omega > 0:
        dt = min(dt, OMEGA_DT / omega)
    dt = min(dt, t_end / MIN_STEPS)
    return float(t_end), float(dt)


def perturbed_dz(p: ModelParams, dz: float) -> float:
    """The perturbation actually applied: ``q0 = clip(q_c + dz, lo, hi)`` within the range ``[lo, hi]`` of
    the first state variable (``hi`` less a relative ``Z_MAX_MARGIN``: the paper's quasi-static model needs
    ``z0 < z_m``), returned as ``q0 - q_c``."""
    qc = float(steady_values(p)[0][2])
    lo, hi = state_bounds(p.model, p).get(p.model.state[0], (-math.inf, math.inf))
    q0 = min(max(qc + dz, lo), hi - Z_MAX_MARGIN * abs(hi) if math.isfinite(hi) else math.inf)
    return q0 - qc


@dataclass(frozen=True)
class PhasePlan:
    """Everything a diagram integrates, fixed before the first step.

    Attributes
    ----------
    base : ModelParams
        The values of any model integrated (``m = 0`` without inertia); V and k come from the grid.
    V, k : ndarray
        Grid axes (m/s, N/m).
    dz : tuple of float or None
        Requested perturbations of the first state variable (None: :func:`default_dz`).
    inertia, stick : bool
    t_end, dt : ndarray, shape (len(k), len(V))
        Duration and RK4 step of each point (s), :func:`point_plan`.
    dz_eff : ndarray, shape (len(dz), len(k), len(V))
        Perturbation applied at each point (m), :func:`perturbed_dz`.
    """

    base: ModelParams
    V: np.ndarray
    k: np.ndarray
    dz: tuple[float | None, ...]
    inertia: bool
    stick: bool
    t_end: np.ndarray
    dt: np.ndarray
    dz_eff: np.ndarray

    @property
    def shape(self) -> tuple[int, int, int]:
        """``(len(dz), len(k), len(V))``: the shape of the regimes."""
        return (len(self.dz), self.k.size, self.V.size)

    def point(self, i: int, j: int) -> ModelParams:
        """The parameters of grid point ``(k[i], V[j])``."""
        return self.base.replace(V=float(self.V[j]), k=float(self.k[i]))

    def rk4_steps(self) -> float:
        """Estimated RK4 steps of the batch path (one run per point and perturbation)."""
        return float(np.sum(BATCH_STEPS_PER_LENGTH * self.t_end / self.dt)) * len(self.dz)


def _grid(rng, name) -> np.ndarray:
    a, b, n = rng
    if not (a > 0 and b > a and math.isfinite(b)):
        raise ParameterError(f"{name} range needs 0 < min < max (finite), got {a!r}, {b!r}")
    n = int(n)
    if n < MIN_AXIS_POINTS:
        raise ParameterError(f"{name} grid needs n >= {MIN_AXIS_POINTS} points, got {n}")
    return np.logspace(math.log10(a), math.log10(b), n)


def grid_axis(values: Sequence[float] | None, rng: tuple | None, name: str, rng_name: str) -> np.ndarray:
    """One grid axis: the given values, or log-spaced from ``rng = (min, max, n)``; finite and > 0."""
    if values is None:
        if rng is None:
            raise ParameterError(f"phase_diagram needs {name} or {rng_name} = (min, max, n)")
        arr = _grid(rng, name)
    else:
        arr = np.atleast_1d(np.asarray(values, dtype=float))
    if arr.ndim != 1 or arr.size < 1:
        raise ParameterError("phase_diagram: V and k must be non-empty 1-D sequences")
    if not (np.all(np.isfinite(arr)) and np.all(arr > 0)):
        raise ParameterError(f"phase_diagram: every {name} must be finite and > 0 ({name} in SI)")
    return arr


def perturbations(dz: float | Sequence[float] | None) -> tuple[float | None, ...]:
    """``dz`` as a tuple of one or two finite perturbations (the first state variable's unit); None:
    ``(None,)``, the default of each point (:func:`default_dz`)."""
    if dz is None:
        return (None,)
    dzs = tuple(float(d) for d in np.atleast_1d(np.asarray(dz, dtype=float)))
    if not 1 <= len(dzs) <= MAX_DZ or not all(math.isfinite(d) for d in dzs):
        raise ParameterError(f"phase_diagram: dz takes one or two finite perturbations (m), got {dz!r}")
    return dzs


def check_run_options(params: ModelParams, periods: float, t_end: float | None, method: str,
                       inertia: bool) -> None:
    """``periods``, ``t_end``, ``method`` and ``inertia`` are valid (ParameterError naming the bad one)."""
    if not (math.isfinite(periods) and periods > 0):
        raise ParameterError(f"phase_diagram: periods must be > 0, got {periods!r}")
    if t_end is not None and not (math.isfinite(t_end) and t_end > 0):
        raise ParameterError(f"phase_diagram: t_end must be a duration > 0 s, got {t_end!r}")
    if method not in METHODS:
        raise ParameterError(f"unknown method {method!r}; valid methods: {', '.join(METHODS)}")
    if inertia and params["m"] == 0:
        raise ParameterError("phase_diagram: inertia=True needs m > 0")


def plan_points(points: Sequence[ModelParams], dz: tuple[float | None, ...], *, periods: float = DEFAULT_PERIODS,
                t_end: float | None = None, inertia: bool | None = True) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(t_end, dt, dz_eff)`` of each of ``points``: :func:`point_plan` and :func:`perturbed_dz`.

    ``t_end`` and ``dt`` have shape ``(len(points),)``, ``dz_eff`` ``(len(dz), len(points))``; a ``dz`` of
    None is :func:`default_dz` of each point;
    the run length follows the smallest applied perturbation of the point (the slowest to grow).
    ``inertia=None``: per point ``m > 0``.
    """
    n = len(points)
    tends, dts, dz_eff = np.empty(n), np.empty(n), np.empty((len(dz), n))
    for i, p in enumerate(points):
        for d_i, d in enumerate(dz):
            dz_eff[d_i, i] = perturbed_dz(p, default_dz(p) if d is None else d)
        smallest = float(np.min(np.abs(dz_eff[:, i])))
        tends[i], dts[i] = point_plan(p, inertia, periods, t_end, dz=smallest)
    return tends, dts, dz_eff


#: batch RK4 step budget per point: this many times the longest planned run in steps (events add sub-steps) ...
STEPS_MARGIN = 2.0
#: ... plus this many
MIN_MAX_STEPS = 10_000
#: step budget per point of the adaptive batch methods (accepted steps)
ADAPTIVE_MAX_STEPS = 10**8


@dataclass(frozen=True, eq=False)
class PointsPlan:
    """Planned points for one batch of runs (a phase diagram, or one block of a scan).

    Attributes
    ----------
    base : ModelParams
        Values of any model integrated (``m = 0`` without inertia); ``values`` replace some of them.
    values : dict of ndarray
        Per varied parameter, its value at every point (all of shape ``shape``).
    t_end, dt : ndarray, shape ``shape``
        Duration and RK4 step of each point (s), :func:`point_plan`.
    dz_eff : ndarray, shape ``(len(dz), *shape)``
        Applied perturbations of z (m), :func:`perturbed_dz`.
    inertia : bool or None
        None: per point ``m > 0``.
    """

    base: ModelParams
    values: dict
    t_end: np.ndarray
    dt: np.ndarray
    dz_eff: np.ndarray
    inertia: bool | None

    @property
    def shape(self) -> tuple[int, ...]:
        return self.t_end.shape

    def max_steps(self, method: str) -> int:
        """Step budget per point of the batch call: ``STEPS_MARGIN`` times the longest RK4 run plus
        ``MIN_MAX_STEPS``, or ``ADAPTIVE_MAX_STEPS`` for the adaptive methods."""
        if method != "rk4":
            return ADAPTIVE_MAX_STEPS
        return int(STEPS_MARGIN * float(np.max(self.t_end / self.dt))) + MIN_MAX_STEPS


def plan_diagram(params: ModelParams, V: np.ndarray, k: np.ndarray, dz: tuple[float | None, ...], *,
                 periods: float = DEFAULT_PERIODS, t_end: float | None = None, inertia: bool = True,
                 stick: bool = True) -> PhasePlan:
    """The :class:`PhasePlan` of a diagram: per point ``(t_end, dt)`` and the applied perturbations."""
    base = params if inertia else params.replace(m=0.0)
    nd, nk, nv = len(dz), k.size, V.size
    points = [base.replace(V=float(V[j]), k=float(k[i])) for i in range(nk) for j in range(nv)]
    tends, dts, dz_eff = plan_points(points, dz, periods=periods, t_end=t_end, inertia=inertia)
    return PhasePlan(base=base, V=V, k=k, dz=dz, inertia=inertia, stick=stick, t_end=tends.reshape(nk, nv),
                     dt=dts.reshape(nk, nv), dz_eff=dz_eff.reshape(nd, nk, nv))


def check_step_budget(plan: PhasePlan) -> None:
    """Refuse a batch diagram above :data:`STEP_BUDGET` RK4 steps.

    Raises
    ------
    ParameterError
        Naming the estimate and the budget, and the ways out: a smaller grid, an adaptive
        batch method, the quasi-static model where inertia is negligible.
    """
    est = plan.rk4_steps()
    if est <= STEP_BUDGET:
        return
    hint = "; where inertia is negligible, the quasi-static model (inertia=False, --quasistatic)" \
        if plan.inertia else ""
    raise ParameterError(
        f"phase diagram would need ~{est:.2g} RK4 steps (budget {STEP_BUDGET:.0e}): use a smaller "
        f"grid, fewer periods, or method='rodas4' or 'radau5' (the adaptive batch methods){hint}")
