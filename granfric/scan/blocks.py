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

A block of a model file (``spec.model``) is planned and integrated by the same
rule (:func:`granfric.scenes.phase.run_points`: from steady sliding with the
first state variable shifted by its default perturbation,
:func:`granfric.scenes.phase_plan.default_dz`, ``method="auto"`` deciding per
point) and summarised with
k* with inertia (:func:`granfric.analysis.hopf.critical_stiffness`) and
l1 with its criticality on the model's Hopf curve at the point's V
(:func:`granfric.analysis.hopf.hopf_curve`, ``k`` ignored, no
ball enclosure).  A law that cannot stick whose velocity reaches 0 gets its
own regime code, :data:`CANNOT_STICK_CODE` (``"v reached 0"``).  The period
is that of the attractor, as in the paper's store: NaN at a steady point (whose
decaying oscillation has no period of its own) and where the window holds fewer
than two cycles.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from granfric.model.params import ParameterError, Params
from granfric.model.spec import Model, ModelParams
from granfric.scan.grid import ScanSpec, model_identity
from granfric.scenes.phase import CANNOT_STICK, run_points
from granfric.scenes.phase_plan import PointsPlan, plan_points
from granfric.simulation.codes import REGIME_NAMES

__all__ = ["CANNOT_STICK_CODE", "CRITICALITY_CODES", "MODEL_REGIME_CODES", "NOT_COMPUTED", "REGIME_CODES",
           "BlockResult", "analytic_block", "plan_block", "regime_codes", "run_block"]

#: regime name -> integer code of the store (:data:`granfric.simulation.codes.REGIME_NAMES`)
REGIME_CODES = {name: code for code, name in REGIME_NAMES.items()}
#: code of ``"v reached 0"``: a law that cannot stick (``F(0, q)`` infinite) whose slider velocity reached 0
CANNOT_STICK_CODE = max(REGIME_CODES.values()) + 1
#: the regime codes of a model file's store: the kernels' and ``"v reached 0"``
MODEL_REGIME_CODES = {**REGIME_CODES, CANNOT_STICK: CANNOT_STICK_CODE}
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


def regime_codes(spec: ScanSpec) -> dict[str, int]:
    """The regime legend of ``spec``'s store: :data:`REGIME_CODES`, or :data:`MODEL_REGIME_CODES` for a model."""
    return REGIME_CODES if spec.model is None else MODEL_REGIME_CODES


def _point_params(spec: ScanSpec) -> Params:
    assert isinstance(spec.params, Params)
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
    assert isinstance(plan.base, Params)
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
    """Block ``index`` of ``spec`` (the engine's task): for the paper's model planned, integrated by
    :func:`granfric.scenes.phase.run_points` (the core of the phase diagrams) and summarised with the analytic
    quantities; for a model file point by point (:func:`model_block`)."""
    if spec.model is not None:
        return model_block(spec, index)
    plan = plan_block(spec, index)
    runs = run_points(plan, method=str(spec.method), rtol=spec.rtol, stick=spec.stick)
    k_star, l1, crit = analytic_block(plan)
    return BlockResult(t_end=plan.t_end.copy(), k_star=k_star, l1=l1, criticality=crit,
                       **{f: getattr(runs, f) for f in ("regime", "reason", "period", "amplitude", "v_max",
                                                        "stick_fraction", "n_steps")})


#: models met by this process, by :func:`~granfric.scan.grid.model_identity`: the compiled functions and derivations
#: are cached per model object, so every block of a model (unpickled anew by each Dask task) reuses the first one's
_RESIDENT: dict[tuple[str, str], Model] = {}


def _resident(model: Model) -> Model:
    ident = model_identity(model)
    return _RESIDENT.setdefault((ident["name"], ident["digest"]), model)


def _block_points(spec: ScanSpec, index: int, model: Model) -> tuple[tuple[int, ...], list[ModelParams]]:
    """The shape of block ``index`` and its points' values (C order), bound to ``model``."""
    sl = spec.block_slices(index)
    mesh = np.meshgrid(*(np.asarray(a.values, dtype=float)[s] for a, s in zip(spec.axes, sl)), indexing="ij")
    base = ModelParams(model, spec.params.as_dict())
    points = [base.replace(**{n: float(v.flat[i]) for n, v in zip(spec.names, mesh)}) for i in range(mesh[0].size)]
    return mesh[0].shape, points


def model_block(spec: ScanSpec, index: int) -> BlockResult:
    """Block ``index`` of a model file's scan (module docstring): planned as a phase diagram's points
    (:func:`~granfric.scenes.phase_plan.plan_points`, the default perturbation of each point) and run by
    :func:`~granfric.scenes.phase.run_points`."""
    model = _resident(spec.model) if spec.model is not None else None
    if model is None:
        raise ParameterError("model_block needs a scan of a model file (spec.model)")
    shape, points = _block_points(spec, index, model)
    t_end, dt, dz_eff = plan_points(points, (None,), periods=spec.periods, t_end=spec.t_end, inertia=True)
    sl = spec.block_slices(index)
    mesh = np.meshgrid(*(np.asarray(a.values, dtype=float)[s] for a, s in zip(spec.axes, sl)), indexing="ij")
    plan = PointsPlan(base=ModelParams(model, spec.params.as_dict()), values=dict(zip(spec.names, mesh)),
                      t_end=t_end.reshape(shape), dt=dt.reshape(shape),
                      dz_eff=dz_eff.reshape((1, *shape)), inertia=True)
    runs = run_points(plan, method=str(spec.method), rtol=spec.rtol)
    k_star, l1, crit = _model_analytic(model, points, shape)
    return BlockResult(t_end=plan.t_end.copy(), k_star=k_star, l1=l1, criticality=crit,
                       **{f: getattr(runs, f)[0] for f in ("regime", "reason", "period", "amplitude", "v_max",
                                                           "stick_fraction", "n_steps")})


def _model_analytic(model: Model, points: list[ModelParams], shape: tuple[int, ...]
                    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(k_star, l1, criticality)`` of a model at ``points``: k* per point (``k`` ignored), l1 and its
    criticality on the Hopf curve, one curve per set of values other than ``V`` and ``k``."""
    from granfric.analysis.hopf import critical_stiffness
    k_star, l1 = np.full(shape, np.nan), np.full(shape, np.nan)
    crit = np.full(shape, CRITICALITY_CODES["none"], dtype=np.int8)
    groups: dict[tuple, list[int]] = {}
    for i, p in enumerate(points):
        ks = critical_stiffness(p, True)
        k_star.flat[i] = np.nan if ks is None else ks
        groups.setdefault(tuple(v for n, v in p.items() if n not in ("V", "k")), []).append(i)
    for idx in groups.values():
        V = np.array([points[i]["V"] for i in idx])
        g_l1, g_crit = _model_hopf_along(model, points[idx[0]], V)
        l1.flat[idx], crit.flat[idx] = g_l1, g_crit
    return k_star, l1, crit


def _model_hopf_along(model: Model, p: ModelParams, V: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """l1 and criticality codes on the model's Hopf curve (with inertia) at velocities ``V``."""
    from granfric.analysis.hopf import hopf_curve
    uniq, inverse = np.unique(V, return_inverse=True)
    u_l1 = np.full(uniq.shape, np.nan)
    u_crit = np.full(uniq.shape, CRITICALITY_CODES["none"], dtype=np.int8)
    try:
        curve = hopf_curve(p, uniq, True, certify="none")
    except ParameterError:                       # no Hopf point at any of these V
        return u_l1[inverse], u_crit[inverse]
    pos = np.searchsorted(uniq, curve.V)
    u_l1[pos] = curve.l1
    u_crit[pos] = [CRITICALITY_CODES[str(c)] for c in curve.criticality]
    return u_l1[inverse], u_crit[inverse]
