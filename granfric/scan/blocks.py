"""One block of a scan, integrated: a pure function of the scan's spec and the block's index.

A block's points are planned as the points of a phase diagram
(:func:`granfric.scenes.phase_plan.plan_points`: run length from the slowest
time scale, the RK4 step, the start at steady sliding with the first state
variable shifted by ``dz``, by default :func:`granfric.scenes.phase_plan.default_dz`
of each point), integrated by :func:`granfric.scenes.phase.run_points` (one
:func:`granfric.simulation.batch.simulate_batch` call per perturbation and
method; ``method="auto"`` decides per point), and summarised with the
analytic k* (:func:`granfric.analysis.hopf.critical_stiffness`, with inertia
or, for a quasi-static point, without: Eq. 9 and Eq. 10 for the paper's
model), the first Lyapunov coefficient l1 on the Hopf curve at the point's V
and the other parameters (:func:`granfric.analysis.hopf.hopf_curve`, ``k``
ignored, no ball enclosure) and its criticality.  The same code serves every
model file, the paper's too.  A law that cannot stick whose velocity reaches 0
gets its own regime code (``"v reached 0"``, :data:`REGIME_CODES`).  The period
is that of the attractor: NaN at a steady point (whose decaying oscillation has
no period of its own) and where the window holds fewer than two cycles.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from granfric.model.errors import ParameterError
from granfric.model.spec import Model
from granfric.model.values import ModelParams
from granfric.scan.grid import ScanSpec, model_identity
from granfric.scenes.phase import REGIME_CODES, run_points
from granfric.scenes.phase_plan import PointsPlan, plan_points

__all__ = ["CRITICALITY_CODES", "NOT_COMPUTED", "REGIME_CODES", "BlockResult", "analytic_block", "plan_block",
           "run_block"]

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
        :data:`REGIME_CODES` of :func:`granfric.simulation.regime.decide` (and ``"v reached 0"``).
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


#: models met by this process, by :func:`~granfric.scan.grid.model_identity`: the compiled functions and derivations
#: are cached per model object, so every block of a model (unpickled anew by each Dask task) reuses the first one's
_RESIDENT: dict[tuple[str, str], Model] = {}


def _resident(model: Model) -> Model:
    ident = model_identity(model)
    return _RESIDENT.setdefault((ident["name"], ident["digest"]), model)


def _base(spec: ScanSpec) -> ModelParams:
    """The block's base values, bound to the process's resident model (``m = 0`` without inertia)."""
    base = ModelParams(_resident(spec.model), dict(spec.params))
    return base.replace(m=0.0) if spec.inertia is False else base


def plan_block(spec: ScanSpec, index: int) -> PointsPlan:
    """The planned points of block ``index`` of ``spec`` (:func:`granfric.scenes.phase_plan.plan_points`)."""
    sl = spec.block_slices(index)
    mesh = np.meshgrid(*(np.asarray(a.values, dtype=float)[s] for a, s in zip(spec.axes, sl)), indexing="ij")
    values = dict(zip(spec.names, mesh))
    base = _base(spec)
    shape = mesh[0].shape
    points = [base.replace(**{n: float(v.flat[i]) for n, v in values.items()}) for i in range(mesh[0].size)]
    t_end, dt, dz_eff = plan_points(points, spec.dz, periods=spec.periods, t_end=spec.t_end, inertia=spec.inertia)
    return PointsPlan(base=base, values=values, t_end=t_end.reshape(shape), dt=dt.reshape(shape),
                      dz_eff=dz_eff.reshape((len(spec.dz), *shape)), inertia=spec.inertia)


def _points(plan: PointsPlan) -> list[ModelParams]:
    """The values of every point of ``plan`` (C order)."""
    return [plan.base.replace(**{n: float(v[idx]) for n, v in plan.values.items()})
            for idx in np.ndindex(*plan.shape)]


def analytic_block(plan: PointsPlan) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(k_star, l1, criticality)`` at every point of ``plan`` (see the module docstring): k* once per set of
    values other than ``k`` (with inertia where the point has it), l1 and its criticality on one Hopf curve per
    set of values other than ``V`` and ``k``."""
    from granfric.analysis.hopf import critical_stiffness
    shape = plan.shape
    points = _points(plan)
    k_star, l1 = np.full(shape, np.nan), np.full(shape, np.nan)
    crit = np.full(shape, CRITICALITY_CODES["none"], dtype=np.int8)
    known: dict[tuple, float] = {}
    curves: dict[tuple, list[int]] = {}
    for i, p in enumerate(points):
        inertia = _inertial(plan, p)
        key = (inertia, *(v for n, v in p.items() if n != "k"))
        if key not in known:
            ks = critical_stiffness(p, inertia)
            known[key] = np.nan if ks is None else ks
        k_star.flat[i] = known[key]
        curves.setdefault((inertia, *(v for n, v in p.items() if n not in ("V", "k"))), []).append(i)
    for key, idx in curves.items():
        V = np.array([points[i]["V"] for i in idx])
        l1.flat[idx], crit.flat[idx] = _hopf_along(points[idx[0]], V, bool(key[0]))
    return k_star, l1, crit


def _inertial(plan: PointsPlan, p: ModelParams) -> bool:
    """Whether the point ``p`` of ``plan`` is integrated with inertia (``plan.inertia`` None: ``m > 0``)."""
    return p["m"] > 0 if plan.inertia is None else bool(plan.inertia)


def _hopf_along(p: ModelParams, V: np.ndarray, inertia: bool) -> tuple[np.ndarray, np.ndarray]:
    """l1 and criticality codes on the Hopf curve of ``p.model`` at velocities ``V`` (the other values of ``p``)."""
    from granfric.analysis.hopf import hopf_curve
    uniq, inverse = np.unique(V, return_inverse=True)
    u_l1 = np.full(uniq.shape, np.nan)
    u_crit = np.full(uniq.shape, CRITICALITY_CODES["none"], dtype=np.int8)
    try:
        curve = hopf_curve(p, uniq, inertia, certify="none")
    except ParameterError:                       # no Hopf point at any of these V
        return u_l1[inverse], u_crit[inverse]
    pos = np.searchsorted(uniq, curve.V)
    u_l1[pos] = curve.l1
    u_crit[pos] = [CRITICALITY_CODES[str(c)] for c in curve.criticality]
    return u_l1[inverse], u_crit[inverse]


def run_block(spec: ScanSpec, index: int) -> BlockResult:
    """Block ``index`` of ``spec`` (the engine's task): planned, integrated by
    :func:`granfric.scenes.phase.run_points` (the core of the phase diagrams) and summarised with the analytic
    quantities."""
    plan = plan_block(spec, index)
    runs = run_points(plan, method=str(spec.method), rtol=spec.rtol, stick=spec.stick)
    k_star, l1, crit = analytic_block(plan)
    return BlockResult(t_end=plan.t_end.copy(), k_star=k_star, l1=l1, criticality=crit,
                       **{f: getattr(runs, f) for f in ("regime", "reason", "period", "amplitude", "v_max",
                                                        "stick_fraction", "n_steps")})
