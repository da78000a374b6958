r"""Simulated (V, k) phase diagram of any :class:`~granfric.model.spec.Model`, against its analytic k*(V).

Every point of a log grid of drive velocity ``V`` and stiffness ``k`` is
integrated as :func:`granfric.simulation.model_run.simulate_model` integrates it on the engine (all
points in one compiled parallel batch, :func:`batch_regimes`, or one run each,
:func:`point_regime`: the same runs and regimes) from steady
sliding with the spring stretch scaled by ``1 + PERTURBATION`` (``1e-3``) and named by the one regime rule of granfric,
:func:`granfric.simulation.regime.decide`, on the second half of the run.  The
:class:`~granfric.simulation.regime.Window` is filled from the
:class:`~granfric.simulation.result.SimResult` (see :func:`model_window`).

A run in which the slider velocity reaches 0 in a law that cannot stick
(:class:`~granfric.simulation.engine_run.CannotStickError`, e.g. rate-and-state
friction, ``F(0, q) = -inf``) is labelled ``"v reached 0"``: the steady state
was left for good, so the point counts as unstable; any other integration
failure is ``"failed"``.

Default duration of a point (:func:`default_t_end`): ``PERIODS`` slowest
linear time scales ``T`` (``2 pi / omega`` of the least damped oscillatory
eigenvalue pair at steady sliding, else ``1/|lambda|`` of the slowest real
one); at an unstable steady state at least ``GROWTH_TIMES`` times the time
``log(1/perturbation)/sigma`` the perturbation needs to grow to order one, at
most ``MAX_FACTOR * PERIODS`` time scales.

Agreement with the linear analysis: the analytic critical stiffness
``k*(V)`` (:func:`granfric.analysis.hopf.critical_stiffness`, with
inertia) separates the stable side ``k > k*`` from the unstable side
``k < k*``.  ``steady`` is on the stable side; ``oscillating``,
``stick-slip`` and ``"v reached 0"`` are sustained or growing motion, the
unstable side; ``undecided`` and ``failed`` are on neither and are counted
apart.  :class:`ModelPhaseDiagram` reports the fraction of grid points on the
wrong side and the largest relative distance ``|k/k* - 1|`` among them.
"""
from __future__ import annotations

import math
import sys
import time
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from granfric._io import to_jsonable
from granfric.analysis.hopf import critical_stiffness, jacobian_at, steady_values
from granfric.model.params import ParameterError
from granfric.model.spec import Model, ModelParams
from granfric.simulation.codes import VTOL_REL
from granfric.simulation.drive import Drive
from granfric.simulation.engine import batch as B
from granfric.simulation.engine import driver
from granfric.simulation.engine.field_code import compiled_field
from granfric.simulation.engine_run import (
    STIFF_RATIO,
    CannotStickError,
    RunSetup,
    check_run,
    check_run_args,
    prepare_run,
    resolve_method,
)
from granfric.simulation.model_run import simulate_model
from granfric.simulation.regime import Verdict, Window, decide, noise_floor, roundoff_velocity
from granfric.simulation.result import IntegrationError, SimResult
from granfric.simulation.summary import RunSummary, run_summary, stuck_time

__all__ = [
    "CANNOT_STICK",
    "GROWTH_TIMES",
    "MAX_FACTOR",
    "PERIODS",
    "PERTURBATION",
    "ROUTES",
    "STIFF_RATIO",
    "ModelPhaseDiagram",
    "batch_regimes",
    "default_t_end",
    "model_phase_diagram",
    "model_window",
    "point_regime",
    "resolve_method",
    "run_verdict",
]

#: the label of a point whose law cannot stick and whose slider velocity reached 0
CANNOT_STICK = "v reached 0"
#: relative perturbation of the spring stretch of steady sliding at t = 0
PERTURBATION = 1e-3
#: default duration: this many slowest linear time scales ...
PERIODS = 8.0
#: ... and, at an unstable steady state, at least this many growth times of the perturbation ...
GROWTH_TIMES = 2.5
#: ... but at most MAX_FACTOR * PERIODS time scales
MAX_FACTOR = 4.0
#: regimes on the stable / the unstable side of k*(V)
STABLE_SIDE = ("steady",)
UNSTABLE_SIDE = ("oscillating", "stick-slip", CANNOT_STICK)
#: how model_phase_diagram runs its points: all in one compiled batch, or one point_regime each
ROUTES = ("batch", "points")
#: the step budget of a point (simulate_model's default)
MAX_STEPS = 10_000_000


@dataclass(frozen=True, eq=False)
class ModelPhaseDiagram:
    """A simulated phase diagram of a model and its disagreement with k*(V).

    Attributes
    ----------
    model : str
    params : dict of str to float
        The base values (``V`` and ``k`` are replaced on the grid).
    V, k : ndarray
        The grid axes (m/s, N/m).
    regime : ndarray of str, shape (len(k), len(V))
        :func:`~granfric.simulation.regime.decide`'s regime, or ``"v reached 0"``.
    reason : ndarray of str, shape (len(k), len(V))
    t_end, sigma : ndarray, shape (len(k), len(V))
        Duration of each run (s); largest real part of the eigenvalues at steady sliding (1/s).
    k_star : ndarray, shape (len(V),)
        Analytic critical stiffness with inertia (N/m; NaN where there is none).
    wrong_side : ndarray of bool, shape (len(k), len(V))
        A decided regime on the other side of ``k*(V)`` than the point (False where there is no k*).
    disagreement : float
        Fraction of the grid points with ``wrong_side``.
    worst_distance : float
        Largest ``|k/k* - 1|`` among them (0 when there is none).
    n_undecided : int
        Points that are ``undecided`` or ``failed`` (on neither side).
    method, rtol, wall_time, n_steps : str, float, float, int
        Solver (``"auto"`` resolved per point: ``"Radau/DOP853"`` when mixed), tolerance,
        seconds, accepted steps over all points.
    """

    model: str
    params: dict
    V: np.ndarray
    k: np.ndarray
    regime: np.ndarray
    reason: np.ndarray
    t_end: np.ndarray
    sigma: np.ndarray
    k_star: np.ndarray
    wrong_side: np.ndarray
    disagreement: float
    worst_distance: float
    n_undecided: int
    method: str
    rtol: float
    wall_time: float
    n_steps: int

    def to_json(self) -> dict:
        """JSON-safe dict of every attribute (NaN as null)."""
        return to_jsonable({name: getattr(self, name) for name in self.__dataclass_fields__})


def _time_scale(lam: np.ndarray) -> float:
    """``2 pi / omega`` of the least damped oscillatory pair, else ``1/|lambda|`` of the slowest real eigenvalue."""
    osc = lam[np.abs(lam.imag) > 0]
    if osc.size:
        return 2.0 * math.pi / float(abs(osc[np.argmax(osc.real)].imag))
    rates = np.abs(lam[lam != 0])
    return 1.0 / float(rates.min()) if rates.size else math.inf


def default_t_end(lam: np.ndarray, perturbation: float = PERTURBATION) -> float:
    """Duration of a point from the eigenvalues ``lam`` at steady sliding (module docstring), s."""
    base = PERIODS * _time_scale(lam)
    sigma = float(np.max(lam.real))
    if sigma <= 0:
        return base
    wanted = GROWTH_TIMES * math.log(1.0 / abs(perturbation)) / sigma
    return max(base, min(wanted, MAX_FACTOR * base))




def _velocity_noise(y_ss: np.ndarray, jac: np.ndarray, p: ModelParams) -> float:
    """:data:`ROUNDOFF_FACTOR` ``eps |F| / |dF/dv|`` at steady sliding, from ``F = k s`` and ``dF/dv = -m J_vv``."""
    return roundoff_velocity(p["k"] * y_ss[0], p["m"] * jac[1, 1])


def model_window(run: SimResult, sigma: float, v_noise: float = 0.0, transient: float = 0.5) -> Window:
    """The :class:`~granfric.simulation.regime.Window` of ``run`` after ``transient * t_end``.

    ``amp_early``/``amp_late`` are ``max v - min v`` over the samples of each
    half (every accepted step and every event: a model run has no located
    extrema between steps); ``rest_late``: a stick or slip event in the late
    half, or a sample at rest in it; ``moved``: not at rest through the whole
    window; ``V``: the drive velocity; ``floor``: :func:`~granfric.simulation.regime.noise_floor`
    of the run's solver and rtol; ``sigma``: given (max Re of the eigenvalues
    at steady sliding, with inertia); ``v_noise``: given (:func:`_velocity_noise`).
    """
    t, v = run.t, run.column("v")
    t_end = float(t[-1])
    t_tr = transient * t_end
    t_mid = 0.5 * (t_tr + t_end)
    early, late = (t >= t_tr) & (t <= t_mid), t >= t_mid
    rest_late = any(e.t >= t_mid for e in run.events) or bool(np.any(run.stuck[late]))
    return Window(rest_late=rest_late, moved=stuck_time(run, t_tr, t_end) < t_end - t_tr,
                  amp_early=float(np.ptp(v[early])) if early.any() else 0.0,
                  amp_late=float(np.ptp(v[late])) if late.any() else 0.0,
                  V=float(run.params["V"]), floor=noise_floor(run.method.lower(), run.rtol),
                  sigma=sigma, half=0.5 * (t_end - t_tr), v_noise=v_noise)


def run_verdict(run: SimResult, transient: float = 0.5) -> Verdict:
    """:func:`~granfric.simulation.regime.decide` on the window of ``run`` after ``transient * t_end``."""
    y_ss, _route = steady_values(run.params)
    jac = jacobian_at(run.params, True)
    sigma = float(np.max(np.linalg.eigvals(jac).real))
    return decide(model_window(run, sigma, _velocity_noise(y_ss, jac, run.params), transient))


@dataclass(frozen=True)
class _Point:
    """One point of a phase diagram: its verdict, run length (s), max Re of the eigenvalues at steady
    sliding (1/s), the solver, the accepted steps, and the run's summary over the window the verdict
    was taken on (the second half; None when the run stopped: ``"v reached 0"`` or ``"failed"``)."""

    verdict: Verdict
    t_end: float
    sigma: float
    method: str
    n_steps: int
    summary: RunSummary | None = None


def _setup(model: Model, p: ModelParams, t_end: float | None, method: str,
           rtol: float) -> tuple[np.ndarray, np.ndarray, float, float, str]:
    """``(y_ss, jac, sigma, t_end, solver)`` of a point: steady sliding, its Jacobian, the largest real part of
    its eigenvalues (1/s), the run's duration (``t_end`` or :func:`default_t_end`) and the resolved method."""
    y_ss, _route = steady_values(p)
    jac = jacobian_at(p, True)
    lam = np.linalg.eigvals(jac)
    dur = default_t_end(lam) if t_end is None else float(t_end)
    return y_ss, jac, float(np.max(lam.real)), dur, resolve_method(model, p, method, rtol)


def point_regime(model: Model, p: ModelParams, *, t_end: float | None = None, method: str = "auto",
                 rtol: float = 1e-8) -> _Point:
    """Integrate one point, name its regime and summarise its run (module docstring).

    The summary (:func:`~granfric.simulation.summary.run_summary`: period, spring-force
    amplitude, v_max, stick fraction) is over the window the regime is decided on.
    """
    y_ss, jac, sigma, dur, solver = _setup(model, p, t_end, method, rtol)
    try:
        run = simulate_model(model, p, dur, perturbation=PERTURBATION, method=solver, rtol=rtol)
    except CannotStickError as exc:
        return _Point(Verdict(CANNOT_STICK, str(exc)), dur, sigma, solver, 0)
    except IntegrationError as exc:
        return _Point(Verdict("failed", str(exc)), dur, sigma, solver, 0)
    transient = 0.5                              # the window: the second half of the run
    win = model_window(run, sigma, _velocity_noise(y_ss, jac, p), transient)
    summary = run_summary(run, transient * float(run.t[-1]))
    return _Point(decide(win), dur, sigma, run.method, run.n_steps, summary)


@dataclass(frozen=True)
class _Prepared:
    """One point of a batch, ready to run: what :func:`point_regime` computes before its run, and the run's
    checked setup as :func:`~granfric.simulation.model_run.simulate_model` makes it (``failed``: the verdict
    of a start state outside the model's ranges, then no setup and no run)."""

    p: ModelParams
    y_ss: np.ndarray
    jac: np.ndarray
    sigma: float
    t_end: float
    method: str
    setup: RunSetup | None
    failed: Verdict | None


def _prepare(model: Model, p: ModelParams, t_end: float | None, method: str, rtol: float) -> _Prepared:
    """The point's eigenvalues, duration, solver and start (as :func:`point_regime` and ``simulate_model``)."""
    y_ss, jac, sigma, dur, solver = _setup(model, p, t_end, method, rtol)
    dur = check_run_args(dur, rtol, None, math.inf, MAX_STEPS)
    try:
        setup = prepare_run(model, p, y0=None, perturbation=PERTURBATION, method=solver, rtol=rtol, atol=None,
                            drive=None)
    except IntegrationError as exc:
        return _Prepared(p, y_ss, jac, sigma, dur, solver, None, Verdict("failed", str(exc)))
    return _Prepared(p, y_ss, jac, sigma, dur, solver, setup, None)


def _batch_window(row: np.ndarray, pr: _Prepared, rtol: float) -> Window:
    """The :class:`~granfric.simulation.regime.Window` of :func:`model_window` from a batch summary row."""
    t_end = float(row[B.S_T_LAST])
    t_tr = 0.5 * t_end
    amp = [float(row[hi] - row[lo]) if row[cnt] > 0 else 0.0
           for lo, hi, cnt in ((B.S_VMIN_E, B.S_VMAX_E, B.S_N_E), (B.S_VMIN_L, B.S_VMAX_L, B.S_N_L))]
    return Window(rest_late=bool(row[B.S_REST_LATE]), moved=float(row[B.S_STUCK_TIME]) < t_end - t_tr,
                  amp_early=amp[0], amp_late=amp[1], V=float(pr.p["V"]), floor=noise_floor(pr.method.lower(), rtol),
                  sigma=pr.sigma, half=0.5 * (t_end - t_tr), v_noise=_velocity_noise(pr.y_ss, pr.jac, pr.p))


def _batch_verdict(model: Model, pr: _Prepared, br: driver.BatchRun, i: int, rtol: float) -> _Point:
    """The point ``i`` of the batch ``br``: its verdict as :func:`point_regime` names it."""
    assert pr.setup is not None
    n = pr.setup.y0.size
    last = driver.HybridRun(t=np.array([br.t_last[i]]), y=br.y_last[i][None, :], phase=np.zeros(1, dtype=np.int64),
                            ev_t=np.empty(0), ev_kind=np.empty(0, dtype=np.int64), ev_y=np.empty((0, n)),
                            ev_residual=np.empty(0), status=int(br.status[i]), t_last=float(br.t_last[i]),
                            n_steps=int(br.n_steps[i]), n_rejected=0, n_substeps=0, n_field=0, n_jac=0, n_lu=0)
    try:
        check_run(pr.setup, last, MAX_STEPS)
    except CannotStickError as exc:
        return _Point(Verdict(CANNOT_STICK, str(exc)), pr.t_end, pr.sigma, pr.method, 0)
    except IntegrationError as exc:
        return _Point(Verdict("failed", str(exc)), pr.t_end, pr.sigma, pr.method, 0)
    verdict = decide(_batch_window(br.summary[i], pr, rtol))
    return _Point(verdict, pr.t_end, pr.sigma, pr.method, int(br.n_steps[i]))


def batch_regimes(model: Model, points: Sequence[ModelParams], *, t_end: float | None = None, method: str = "auto",
                  rtol: float = 1e-8) -> list[_Point]:
    """:func:`point_regime` of every point, the runs in one compiled batch per solver.

    Each point's run is the one :func:`point_regime` makes (the same steps), its samples folded
    into a summary (:func:`granfric.simulation.engine.driver.run_batch`) instead of kept, so the
    verdicts are the same; the points carry no :class:`~granfric.simulation.summary.RunSummary`
    (``summary`` None).  A point stopped by a range check names the time of its last step (the
    per-point run interpolates the crossing between its last two samples).
    """
    prepared = [_prepare(model, p, t_end, method, rtol) for p in points]
    cf = compiled_field(model)
    out: list[_Point | None] = [None] * len(prepared)
    for i, pr in enumerate(prepared):
        if pr.failed is not None:
            out[i] = _Point(pr.failed, pr.t_end, pr.sigma, pr.method, 0)
    for solver in sorted({pr.method for pr in prepared if pr.failed is None}):
        idx = [i for i, pr in enumerate(prepared) if pr.failed is None and pr.method == solver]
        pts = [prepared[i] for i in idx]
        setups = [pr.setup for pr in pts if pr.setup is not None]
        dur = np.array([pr.t_end for pr in pts])
        V = np.array([float(pr.p["V"]) for pr in pts])
        t_tr = 0.5 * dur                                   # the window of model_window: the second half
        br = driver.run_batch(cf, np.array([s.par for s in setups]), np.array([s.y0 for s in setups]),
                              np.array([s.phase0 for s in setups]), dur, solver, float(rtol),
                              np.array([s.atol for s in setups]), Drive().table(1.0)[0], V, t_from=t_tr,
                              t_mid=0.5 * (t_tr + dur), vtol=VTOL_REL * np.abs(V), max_steps=MAX_STEPS,
                              lo=np.array([s.lo for s in setups]), hi=np.array([s.hi for s in setups]))
        for j, i in enumerate(idx):
            out[i] = _batch_verdict(model, pts[j], br, j, rtol)
    return [pt for pt in out if pt is not None]


def _axis(values: Sequence[float] | np.ndarray, name: str) -> np.ndarray:
    arr = np.asarray(values, dtype=float).ravel()
    if arr.size < 1 or not np.all(np.isfinite(arr) & (arr > 0)):
        raise ParameterError(f"{name} must be one or more finite values > 0, got {values!r}")
    return np.sort(arr)


def _progress(total: int, progress: bool | None, desc: str):
    from tqdm.auto import tqdm
    if progress is None:
        progress = sys.stderr.isatty()
    return tqdm(total=total, disable=not progress, desc=desc, unit="run", file=sys.stderr)


def _disagreement(regime: np.ndarray, k: np.ndarray, k_star: np.ndarray) -> tuple[np.ndarray, float, float]:
    """``(wrong_side, fraction, worst |k/k* - 1|)`` of the regimes against k*(V)."""
    kk, ks = np.meshgrid(k, k_star, indexing="ij")
    known = np.isfinite(ks)          # no k* at that V: no side is predicted, the point is not counted
    with np.errstate(invalid="ignore"):
        unstable = kk < ks
    stable_regime = np.isin(regime, STABLE_SIDE)
    unstable_regime = np.isin(regime, UNSTABLE_SIDE)
    wrong = known & ((unstable & stable_regime) | (~unstable & unstable_regime))
    dist = np.abs(kk / np.where(known, ks, 1.0) - 1.0)
    worst = float(dist[wrong].max()) if wrong.any() else 0.0
    return wrong, float(wrong.mean()), worst


def model_phase_diagram(model: Model, p: ModelParams, V: Sequence[float] | np.ndarray,
                        k: Sequence[float] | np.ndarray, *,
                        t_end: float | None = None, method: str = "auto", rtol: float = 1e-8,
                        progress: bool | None = None, route: str = "batch") -> ModelPhaseDiagram:
    """Simulate every (V, k) point of ``model`` at the other values of ``p`` (module docstring).

    Parameters
    ----------
    model : Model
    p : ModelParams
        Base values (``m > 0``); ``V`` and ``k`` are replaced on the grid.
    V, k : sequence of float
        Grid axes (m/s, N/m), each > 0 (sorted here).
    t_end : float, optional
        Duration of every run (s); default :func:`default_t_end` per point.
    method : str
        A method of :func:`~granfric.simulation.model_run.simulate_model`, or ``"auto"``
        (:func:`~granfric.simulation.engine_run.resolve_method` at ``rtol``).
    rtol : float
    progress : bool, optional
        tqdm bar over the points; default on when stderr is a terminal.
    route : {"batch", "points"}
        ``"batch"``: every point in one compiled parallel call per solver (:func:`batch_regimes`);
        ``"points"``: one :func:`point_regime` per point.  Both make the same runs and verdicts.

    Returns
    -------
    ModelPhaseDiagram
    """
    Vs, ks = _axis(V, "V"), _axis(k, "k")
    if t_end is not None and not (math.isfinite(t_end) and t_end > 0):
        raise ParameterError(f"t_end = {t_end!r} s: need a finite duration > 0")
    if route not in ROUTES:
        raise ParameterError(f"route = {route!r}; need one of {', '.join(ROUTES)}")
    start = time.perf_counter()
    shape = (ks.size, Vs.size)
    regime, reason = np.empty(shape, dtype=object), np.empty(shape, dtype=object)
    tends, sigmas = np.empty(shape), np.empty(shape)
    methods, steps = set(), 0
    grid = [(i, j, p.replace(V=float(vv), k=float(kk))) for i, kk in enumerate(ks) for j, vv in enumerate(Vs)]
    with _progress(len(grid), progress, f"{model.name} phase diagram") as bar:
        if route == "batch":
            pts = batch_regimes(model, [q for _i, _j, q in grid], t_end=t_end, method=method, rtol=rtol)
            bar.update(len(grid))
        else:
            pts = []
            for _i, _j, q in grid:
                pts.append(point_regime(model, q, t_end=t_end, method=method, rtol=rtol))
                bar.update(1)
    for (i, j, _q), pt in zip(grid, pts):
        regime[i, j], reason[i, j] = pt.verdict.regime, pt.verdict.reason
        tends[i, j], sigmas[i, j] = pt.t_end, pt.sigma
        methods.add(pt.method)
        steps += pt.n_steps
    kstar = np.array([np.nan if (x := critical_stiffness(p.replace(V=float(vv)), True)) is None else x
                      for vv in Vs])
    regime, reason = regime.astype(str), reason.astype(str)
    wrong, frac, worst = _disagreement(regime, ks, kstar)
    return ModelPhaseDiagram(model=model.name, params=dict(p), V=Vs, k=ks, regime=regime, reason=reason,
                             t_end=tends, sigma=sigmas, k_star=kstar, wrong_side=wrong, disagreement=frac,
                             worst_distance=worst, n_undecided=int(np.isin(regime, ("undecided", "failed")).sum()),
                             method="/".join(sorted(methods)), rtol=float(rtol),
                             wall_time=time.perf_counter() - start, n_steps=steps)
