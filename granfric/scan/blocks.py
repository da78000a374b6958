"""One block of a scan, integrated: a pure function of the scan's spec and the block's index.

A block's points are planned as the points of a phase diagram
(:func:`granfric.scenes.phase_plan.plan_points`: run length from the slowest
time scale, RK4 step, the start at the fixed point with z shifted by ``dz``),
integrated by one :func:`granfric.simulation.batch.simulate_batch` call per
perturbation, and summarised with the analytic k* (Eq. 9; Eq. 10 without
inertia), the first Lyapunov coefficient l1 on the Hopf curve at the point's
V and the other parameters (``k`` ignored, the double route of
:func:`granfric.analysis.hopf.hopf_curve`, no ball enclosure) and its
criticality.  The RK4 step budget of a block is ``STEPS_MARGIN`` times its
longest run in steps plus ``MIN_MAX_STEPS`` (the rule of the phase diagram,
applied per block).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from granfric.model.params import ParameterError, Params
from granfric.scan.grid import ScanSpec
from granfric.scenes.phase import run_points
from granfric.scenes.phase_plan import PointsPlan, plan_points
from granfric.simulation.codes import REGIME_NAMES

__all__ = ["CRITICALITY_CODES", "NOT_COMPUTED", "REGIME_CODES", "BlockResult", "analytic_block", "plan_block",
           "run_block"]

#: regime name -> integer code of the store (the kernels' codes)
REGIME_CODES = {name: code for code, name in REGIME_NAMES.items()}
#: criticality name -> integer code ("none": no Hopf point at this point's V)
CRITICALITY_CODES = {"supercritical": 0, "subcritical": 1, "undecided": 2, "degenerate": 3, "none": -1}
#: code of a point whose block is not computed yet (regime and criticality)
NOT_COMPUTED = -2
@dataclass(frozen=True, eq=False)
class BlockResult:
    """The summaries of a block's points.

    Run summaries have shape ``(len(dz), *shape)``; the others ``shape``.

    Attributes
    ----------
    regime : ndarray of int8
        :data:`REGIME_CODES` of :func:`granfric.simulation.regime.decide`.
    reason : ndarray of str
        The rule's sentence.
    period, amplitude, v_max, stick_fraction : ndarray of float
        As :class:`granfric.scenes.phase.PointRuns` (s, N, m/s, 1).
    n_steps : ndarray of int64
        Steps taken per point.
    t_end : ndarray of float
        Run length per point (s).
    k_star, l1 : ndarray of float
        Analytic critical stiffness (N/m) and first Lyapunov coefficient; NaN without a Hopf point.
    criticality : ndarray of int8
        :data:`CRITICALITY_CODES`.
    """

    regime: np.ndarray
    reason: np.ndarray
    period: np.ndarray
    amplitude: np.ndarray
    v_max: np.ndarray
    stick_fraction: np.ndarray
    n_steps: np.ndarray
    t_end: np.ndarray
    k_star: np.ndarray
    l1: np.ndarray
    criticality: np.ndarray


def _point_params(spec: ScanSpec) -> Params:
    return spec.params.replace(m=0.0) if spec.inertia is False else spec.params


def plan_block(spec: ScanSpec, index: int) -> PointsPlan:
    """The planned points of block ``index`` of ``spec`` (:func:`granfric.scenes.phase_plan.plan_points`)."""
    sl = spec.block_slices(index)
    coords = [np.asarray(a.values, dtype=float)[s] for a, s in zip(spec.axes, sl)]
    mesh = np.meshgrid(*coords, indexing="ij")
    values = dict(zip(spec.names, mesh))
    base = _point_params(spec)
    shape = mesh[0].shape
    points = [base.replace(**{n: float(v.flat[i]) for n, v in values.items()}) for i in range(mesh[0].size)]
    t_end, dt, dz_eff = plan_points(points, spec.dz, periods=spec.periods, t_end=spec.t_end, inertia=spec.inertia)
    return PointsPlan(base=base, values=values, t_end=t_end.reshape(shape), dt=dt.reshape(shape),
                     dz_eff=dz_eff.reshape((len(spec.dz), *shape)), inertia=spec.inertia)


def analytic_block(plan: PointsPlan) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(k_star, l1, criticality)`` at every point of ``plan`` (see the module docstring)."""
    from granfric.analysis import numeric
    shape = plan.shape
    k_star = np.broadcast_to(np.asarray(numeric.k_star(plan.base, **plan.values), dtype=float), shape).copy()
    l1 = np.full(shape, np.nan)
    crit = np.full(shape, CRITICALITY_CODES["none"], dtype=np.int8)
    others = [n for n in plan.values if n not in ("V", "k")]
    V = plan.values["V"] if "V" in plan.values else np.full(shape, plan.base.V)
    keys = np.stack([plan.values[n].ravel() for n in others], axis=1) if others else np.zeros((V.size, 0))
    groups: dict[tuple, list[int]] = {}
    for i, key in enumerate(map(tuple, keys)):
        groups.setdefault(key, []).append(i)
    for key, idx in groups.items():
        p = plan.base.replace(**dict(zip(others, (float(x) for x in key))))
        g_l1, g_crit = _hopf_along(p, V.ravel()[idx])
        l1.flat[idx], crit.flat[idx] = g_l1, g_crit
    return k_star, l1, crit


def _hopf_along(p: Params, V: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """l1 and criticality codes on the Hopf curve at velocities ``V`` for the other parameters of ``p``."""
    from granfric.analysis.hopf import hopf_curve
    if p.quasistatic:
        return np.zeros(V.shape), np.full(V.shape, CRITICALITY_CODES["degenerate"], dtype=np.int8)
    l1 = np.full(V.shape, np.nan)
    crit = np.full(V.shape, CRITICALITY_CODES["none"], dtype=np.int8)
    uniq, inverse = np.unique(V, return_inverse=True)
    try:
        curve = hopf_curve(p, uniq, certify="none")
    except ParameterError:                       # no Hopf point at any of these V
        return l1, crit
    pos = np.searchsorted(uniq, curve.V)
    u_l1, u_crit = np.full(uniq.shape, np.nan), np.full(uniq.shape, CRITICALITY_CODES["none"], dtype=np.int8)
    u_l1[pos] = curve.l1
    u_crit[pos] = [CRITICALITY_CODES[str(c)] for c in curve.criticality]
    return u_l1[inverse], u_crit[inverse]


def run_block(spec: ScanSpec, index: int) -> BlockResult:
    """Block ``index`` of ``spec``: planned, integrated by :func:`granfric.scenes.phase.run_points`
    (the core of the phase diagrams) and summarised with the analytic quantities (the engine's task)."""
    plan = plan_block(spec, index)
    runs = run_points(plan, method=spec.method, rtol=spec.rtol, stick=spec.stick)
    k_star, l1, crit = analytic_block(plan)
    return BlockResult(t_end=plan.t_end.copy(), k_star=k_star, l1=l1, criticality=crit,
                       **{f: getattr(runs, f) for f in ("regime", "reason", "period", "amplitude", "v_max",
                                                        "stick_fraction", "n_steps")})
