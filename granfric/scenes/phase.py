"""Simulated dynamical phase diagrams in the (V, k) plane of any model (paper Sec. IV, Figs. 11, 12).

One rule for every model file (the paper's ``lzh`` and ``lzh-coupled`` among
them: ``granfric.preset("dry")`` or ``load_model(name).values(preset)``).
Each point of a log-spaced grid of drive velocity ``V`` and spring stiffness
``k`` is integrated on the engine by :func:`granfric.simulation.batch.simulate_batch`
from a stated initial condition and classified by the one rule of granfric,
:func:`granfric.simulation.regime.decide`, on the second half of the run
(the window of :func:`granfric.summarize` with ``transient = 0.5``):
``stick-slip`` (at rest in the last quarter), ``steady`` (only at a linearly
stable fixed point that the run approaches), ``oscillating`` (a sustained
oscillation without sticking, the inertial oscillations of ``fig:f5``, or
one decaying onto a cycle around an unstable fixed point), ``undecided``
(the attractor is not reached: the amplitude still grows, or decays more
slowly than the fixed point's linear rate), ``failed``; and, for a law that
cannot stick (``F(0, q)`` infinite, e.g. rate-and-state friction), ``"v
reached 0"`` (:data:`CANNOT_STICK`): the run stopped there, the steady state
was left for good.

Initial condition (the paper's Sec. IV D, for every model): steady sliding
(Eq. 8) with the first state variable ``q`` (the paper's ``z``) shifted by
``dz``, clipped into its range (``[0, z_m)`` for ``z``;
:func:`~granfric.scenes.phase_plan.perturbed_dz`).  The default ``dz`` is
``-DZ_FRACTION = -2.5e-4`` times the size of ``q``
(:func:`~granfric.scenes.phase_plan.default_dz`: the width of its range where
finite, ``z_m``, else ``|q|`` at steady sliding): ``-0.002 um`` for the dry
presets (``z_m = 8 um``), the smallest perturbation of the paper.  With two
perturbations (``dz=(-0.002e-6, -0.4e-6)``, the test of the ``fig:f7``
caption) every point is run twice and points where the two starts end on
different attractors (two different decided regimes) are reported as
``bistable`` in :attr:`PhaseDiagram.combined` (the hysteretic zone of a
subcritical Hopf bifurcation); a point where a start is undecided is
``undecided``, not bistable.

Duration and transient: each point is integrated for ``periods`` (default
40) times its slowest time scale ``T_base = max(T_model, 2 pi/omega)``, with
``T_model`` the slow time scales a model file declares (``time_scales``;
``lzh``: ``eta`` and ``nu/k``) and ``omega`` the largest imaginary part of the
eigenvalues of the Jacobian at steady sliding (``1/|lambda|`` of the slowest
eigenvalue where there is neither), longer where the least damped mode is so
weakly damped that a quarter window would not show its trend (the inertial
branch), or where an unstable fixed point needs time for the perturbation to
grow (see :func:`~granfric.scenes.phase_plan.point_plan`); the first half is
the transient, the second half is split in two quarters for the trend.  Near
the analytic boundary the linear growth rate vanishes, so a point within a few
per cent of ``k*`` cannot be classified in finite time.

Integration: ``method="rk4"`` (default) runs every point at its planned RK4
step, all points in parallel; ``"dp8"``, ``"rodas4"``, ``"radau5"`` the
engine's adaptive batch methods at ``rtol``; ``"auto"`` decides per point
(:func:`point_method`, so a scan's blocks and a diagram agree): the engine's rule,
:func:`~granfric.simulation.engine_run.auto_choice` with ``batch=True``.  Any other method of
:func:`granfric.simulate` loops over the points.  ``inertia=False``
integrates the quasi-static system.  A batch RK4 diagram whose estimated step
count exceeds ``STEP_BUDGET`` is refused before it starts.

Agreement with the linear analysis: the analytic critical stiffness from the
model's linearisation at steady sliding
(:func:`granfric.analysis.hopf.critical_stiffness`), ``k*(V)`` with inertia
(the paper's Eq. 9) and ``k*_qs(V)`` without (Eq. 10), is drawn over the
simulated points; ``k > k*`` is the stable side (of ``k*_qs`` for a
quasi-static diagram).  ``steady`` is on the stable side; ``oscillating``,
``stick-slip`` and ``"v reached 0"`` are sustained or growing motion, the
unstable side; ``undecided``, ``bistable`` and ``failed`` are on neither.
:class:`PhaseDiagram` reports the points on the wrong side, their fraction
and the largest relative distance ``|k/k* - 1|`` among them.
"""
from __future__ import annotations

import math
import sys
import time
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from granfric._io import to_jsonable
from granfric.model.params import ParameterError
from granfric.model.spec import ModelParams
from granfric.scenes.phase_plan import (
    DEFAULT_PERIODS,
    STEP_BUDGET,
    PhasePlan,
    PointsPlan,
    check_run_options,
    check_step_budget,
    grid_axis,
    perturbations,
    perturbed_dz,
    plan_diagram,
    point_plan,
)
from granfric.scenes.schema import DEFAULT_RTOL
from granfric.simulation.codes import REGIME_NAMES
from granfric.simulation.regime import REGIMES

__all__ = ["CANNOT_STICK", "DEFAULT_PERIODS", "PHASE_REGIMES", "REGIMES", "REGIME_CODES", "STEP_BUDGET",
           "PhaseDiagram", "analytic_boundary", "combine_regimes", "disagreement", "perturbed_dz", "phase_diagram",
           "plan_methods", "point_method", "point_plan", "run_points"]

#: the perturbation of the paper's Sec. IV D with the dry presets' default (m): 0.4 um
DZ_LARGE = -0.4e-6
#: the fraction of each run discarded as transient: the window is its second half
TRANSIENT = 0.5
#: the regime of a point whose law cannot stick and whose slider velocity reached 0
CANNOT_STICK = "v reached 0"
#: every regime of a point: those of :func:`granfric.simulation.regime.decide` and :data:`CANNOT_STICK`
PHASE_REGIMES = (*REGIMES, CANNOT_STICK)
#: regime name -> integer code (:data:`granfric.simulation.codes.REGIME_NAMES`, then :data:`CANNOT_STICK`)
REGIME_CODES = {**{name: code for code, name in REGIME_NAMES.items()}, CANNOT_STICK: max(REGIME_NAMES) + 1}
#: regimes that name an attractor (two different ones from two starts: bistable)
DECIDED = ("steady", "oscillating", "stick-slip", CANNOT_STICK)
#: regimes on the stable / the unstable side of k*(V)
STABLE_SIDE = ("steady",)
UNSTABLE_SIDE = ("oscillating", "stick-slip", CANNOT_STICK)
#: BatchSummary.status of a run stopped where a law that cannot stick reached v = 0
CANNOT_STICK_STATUS = "v reached 0 (the model cannot stick)"


def combine_regimes(regimes: Sequence[str]) -> str:
    """The regime of a point from the regimes of its starts.

    ``failed`` if a start failed; ``undecided`` if a start is undecided (the
    attractors cannot be compared); ``bistable`` if two starts end on
    different attractors (different decided regimes); else the common regime.
    """
    if "failed" in regimes:
        return "failed"
    if any(r not in DECIDED for r in regimes):
        return "undecided"
    return regimes[0] if len(set(regimes)) == 1 else "bistable"


def _k_star(p: ModelParams, inertia: bool) -> float:
    """:func:`~granfric.analysis.hopf.critical_stiffness` at ``p`` (NaN where there is none)."""
    from granfric.analysis.hopf import critical_stiffness
    ks = critical_stiffness(p, inertia)
    return math.nan if ks is None else float(ks)


def analytic_boundary(params: ModelParams, V) -> dict[str, np.ndarray]:
    """Analytic critical stiffness on velocities ``V`` from the linear analysis at steady sliding:
    ``k_star`` with inertia (the paper's Eq. 9; NaN where there is no Hopf point or m = 0) and
    ``k_star_quasistatic`` without (Eq. 10)."""
    V = np.asarray(V, dtype=float)
    qs = params.replace(m=0.0)
    out = {"V": V, "k_star_quasistatic": np.array([_k_star(qs.replace(V=float(v)), False) for v in V])}
    if params["m"] > 0:
        out["k_star"] = np.array([_k_star(params.replace(V=float(v)), True) for v in V])
    else:
        out["k_star"] = np.full_like(V, np.nan)
    return out


def disagreement(regime: np.ndarray, k: np.ndarray, k_star: np.ndarray) -> tuple[np.ndarray, float, float]:
    """``(wrong_side, fraction, worst |k/k* - 1|)`` of ``regime`` (shape ``(len(k), len(k_star))``) against k*(V):
    a stable-side regime below k* or an unstable-side one above it; no k* at a V: no side, not counted."""
    kk, ks = np.meshgrid(k, k_star, indexing="ij")
    known = np.isfinite(ks)
    with np.errstate(invalid="ignore"):
        unstable = kk < ks
    wrong = known & ((unstable & np.isin(regime, STABLE_SIDE)) | (~unstable & np.isin(regime, UNSTABLE_SIDE)))
    dist = np.abs(kk / np.where(known, ks, 1.0) - 1.0)
    worst = float(dist[wrong].max()) if wrong.any() else 0.0
    return wrong, float(wrong.mean()), worst


# ---------------------------------------------------------------------------
# the result
# ---------------------------------------------------------------------------
@dataclass
class PhaseDiagram:
    """A simulated phase diagram of any model and its agreement with the analytic k*(V).

    Attributes
    ----------
    params : ModelParams
        Base values (V and k are replaced by the grid values); the analytic curves come from them.
    V, k : ndarray
        Grid axes (m/s, N/m), log-spaced.
    dz : tuple of float or None
        Requested perturbation(s) of the first state variable (None: the default of each point).
    regime : ndarray of str, shape (len(dz), len(k), len(V))
        Classification per perturbation (:data:`PHASE_REGIMES`).
    amplitude : ndarray, same shape
        Spring-force amplitude ``(max - min)/2`` over the window, the second half of the run (N).
    t_end, sigma : ndarray, shape (len(k), len(V))
        Integration length of each point (s); largest real part of the eigenvalues at steady sliding (1/s).
    k_star, k_star_quasistatic : ndarray, shape (len(V),)
        Analytic critical stiffness with and without inertia (N/m; NaN where there is none),
        :func:`analytic_boundary`.
    method, rtol, wall_time : str, float, float
    inertia : bool
        False when the quasi-static system was integrated.
    stats : dict
        ``n_steps``: steps over all runs.
    reason : ndarray of str, shape of ``regime``
    """

    params: ModelParams
    V: np.ndarray
    k: np.ndarray
    dz: tuple
    regime: np.ndarray
    amplitude: np.ndarray
    t_end: np.ndarray
    method: str
    wall_time: float
    k_star: np.ndarray
    k_star_quasistatic: np.ndarray
    sigma: np.ndarray
    inertia: bool = True
    rtol: float = DEFAULT_RTOL
    initial: str = "fixed_point"
    stats: dict = field(default_factory=dict)
    reason: np.ndarray | None = None

    @property
    def combined(self) -> np.ndarray:
        """Per point: :func:`combine_regimes` of its starts (``"bistable"``: different attractors)."""
        r = self.regime
        out = np.empty(r.shape[1:], dtype=object)
        for idx in np.ndindex(*r.shape[1:]):
            out[idx] = combine_regimes([str(r[(d, *idx)]) for d in range(r.shape[0])])
        return out.astype(str)

    @property
    def n_points(self) -> int:
        return int(self.regime[0].size)

    @property
    def boundary(self) -> np.ndarray:
        """The k*(V) the regimes are judged against: with inertia, or ``k_star_quasistatic`` without."""
        return self.k_star if self.inertia else self.k_star_quasistatic

    def sides(self) -> tuple[np.ndarray, float, float]:
        """:func:`disagreement` of :attr:`combined` with :attr:`boundary`: ``(wrong_side, fraction, worst)``."""
        return disagreement(self.combined, self.k, self.boundary)

    @property
    def wrong_side(self) -> np.ndarray:
        """Per point: a decided regime on the other side of k*(V) than the point."""
        return self.sides()[0]

    @property
    def n_undecided(self) -> int:
        """Points on neither side: ``undecided``, ``bistable`` or ``failed``."""
        return int(np.isin(self.combined, ("undecided", "bistable", "failed")).sum())

    def analytic(self, n: int = 400) -> dict[str, np.ndarray]:
        """k*(V) and k*_qs(V) on a fine log grid spanning the diagram."""
        V = np.logspace(math.log10(self.V[0]), math.log10(self.V[-1]), n)
        return analytic_boundary(self.params, V)

    def to_json(self) -> dict:
        """JSON-safe dict (NaN as null): the grid, regimes, reasons, k*(V), ``disagreement``
        (``fraction``, ``worst_distance``, ``wrong_side``, ``n_undecided``), method and cost."""
        wrong, fraction, worst = self.sides()
        return to_jsonable({
            "model": self.params.model.name, "params": dict(self.params), "inertia": self.inertia,
            "V": self.V, "k": self.k, "dz": list(self.dz), "initial": self.initial,
            "regime": self.regime.tolist(), "combined": self.combined.tolist(),
            "reason": None if self.reason is None else self.reason.tolist(),
            "amplitude": self.amplitude, "t_end": self.t_end, "sigma": self.sigma,
            "k_star": self.k_star, "k_star_quasistatic": self.k_star_quasistatic,
            "disagreement": {"fraction": fraction, "worst_distance": worst, "wrong_side": wrong,
                             "n_undecided": self.n_undecided},
            "method": self.method, "rtol": self.rtol, "n_points": self.n_points, "n_runs": int(self.regime.size),
            "n_steps": self.stats.get("n_steps"), "wall_time": self.wall_time, "stats": self.stats,
        })

    def plot(self, ax=None, title: str | None = None):
        """Draw the classified points and the analytic k*(V) curves (log-log)."""
        if ax is None:
            import matplotlib
            matplotlib.use("Agg")
            import matplotlib.pyplot as plt
            _fig, ax = plt.subplots(figsize=(8.0, 4.8))
        comb = self.combined
        VV, KK = np.meshgrid(self.V, self.k)
        for name, st in _STYLES.items():
            sel = comb == name
            if sel.any():
                ax.plot(VV[sel], KK[sel], ls="none", ms=5, **st)
        an = self.analytic()
        if np.isfinite(an["k_star"]).any():
            ax.plot(an["V"], an["k_star"], "k-", lw=1.5, label=r"$k^*(V)$, with inertia (lzh: Eq. (9))")
        if np.isfinite(an["k_star_quasistatic"]).any():
            ax.plot(an["V"], an["k_star_quasistatic"], "k--", lw=1.0, label=r"$k^*_{qs}(V)$, m = 0 (lzh: Eq. (10))")
        ax.set(xscale="log", yscale="log", xlim=(self.V[0] / 1.3, self.V[-1] * 1.3),
               ylim=(self.k[0] / 1.3, self.k[-1] * 1.3), xlabel="drive velocity V (m/s)",
               ylabel="spring stiffness k (N/m)")
        if title:
            ax.set_title(title, fontsize=9)
        ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.02, 1.0), borderaxespad=0.0)
        ax.figure.tight_layout()
        return ax


#: marker of each combined regime in :meth:`PhaseDiagram.plot`
_STYLES = {
    "steady": dict(marker="o", mfc="white", mec="tab:blue", label="steady sliding"),
    "oscillating": dict(marker="s", mfc="tab:green", mec="tab:green", label="oscillations (no sticking)"),
    "stick-slip": dict(marker="o", mfc="tab:red", mec="tab:red", label="stick-slip"),
    CANNOT_STICK: dict(marker="v", mfc="tab:purple", mec="tab:purple", label="v reached 0 (cannot stick)"),
    "bistable": dict(marker="D", mfc="tab:orange", mec="tab:orange", label="depends on perturbation"),
    "undecided": dict(marker="$?$", mfc="tab:gray", mec="tab:gray", label="undecided (run longer)"),
    "failed": dict(marker="x", mfc="k", mec="k", label="integration failed"),
}


# ---------------------------------------------------------------------------
# integrating every point: the engine batch or a loop over simulate
# ---------------------------------------------------------------------------
@dataclass(frozen=True, eq=False)
class PointRuns:
    """The batch summaries of planned points, shape ``(len(dz), *plan.shape)``.

    Attributes
    ----------
    regime : ndarray of int8
        :data:`REGIME_CODES`.
    reason : ndarray of str
        The rule's sentence (:func:`granfric.simulation.regime.decide`), or why the run stopped.
    period, amplitude, v_max, stick_fraction : ndarray of float
        As :class:`granfric.simulation.batch.BatchSummary`; ``amplitude`` is the
        spring-force ``(max - min)/2`` over the window (N); the period of the
        attractor only (NaN at a steady point).
    n_steps : ndarray of int64
    """

    regime: np.ndarray
    reason: np.ndarray
    period: np.ndarray
    amplitude: np.ndarray
    v_max: np.ndarray
    stick_fraction: np.ndarray
    n_steps: np.ndarray


def _regimes(b) -> np.ndarray:
    """The regime names of a :class:`~granfric.simulation.batch.BatchSummary`, :data:`CANNOT_STICK` where the run
    stopped because a law that cannot stick reached v = 0."""
    return np.where(b.status == CANNOT_STICK_STATUS, CANNOT_STICK, b.regime)


def point_method(p: ModelParams, t_end: float, inertia: bool | None, rtol: float) -> str:
    """The batch method of ``method="auto"`` at one point run for ``t_end``: the engine's rule,
    :func:`~granfric.simulation.engine_run.auto_choice` with ``batch=True`` (its module docstring); ``inertia``
    None: with inertia where ``m > 0``."""
    from granfric.simulation.engine_run import auto_choice
    inert = p["m"] > 0 if inertia is None else bool(inertia)
    return auto_choice(p.model, p, rtol, t_end=t_end, inertia=inert, batch=True)[0]


def plan_methods(plan: PointsPlan, method: str, rtol: float) -> np.ndarray:
    """The batch method of every point of ``plan``: ``method``, or :func:`point_method` for ``"auto"``."""
    if method != "auto":
        return np.full(plan.shape, method, dtype=object)
    out = np.empty(plan.shape, dtype=object)
    for idx in np.ndindex(*plan.shape):
        p = plan.base.replace(**{n: float(v[idx]) for n, v in plan.values.items()})
        out[idx] = point_method(p, float(plan.t_end[idx]), plan.inertia, rtol)
    return out


def run_points(plan: PointsPlan, *, method: str = "rk4", rtol: float = DEFAULT_RTOL, stick: bool = True,
               chunk: int | None = None, on_run=None) -> PointRuns:
    """Every point of ``plan`` on the engine, one :func:`~granfric.simulation.batch.simulate_batch`
    call per perturbation and method (the core of a phase diagram and of a block of a scan).

    ``method``: a batch method, or ``"auto"`` (:func:`point_method` per point); ``chunk``: points per
    parallel call; ``on_run(n_points)`` after each perturbation.
    """
    methods = plan_methods(plan, method, rtol)
    full = (plan.dz_eff.shape[0], *plan.shape)
    out = {name: np.full(full, np.nan) for name in ("period", "amplitude", "v_max", "stick_fraction")}
    out["regime"], out["reason"] = np.empty(full, dtype=np.int8), np.empty(full, dtype=object)
    out["n_steps"] = np.zeros(full, dtype=np.int64)
    for d in range(full[0]):
        for used in sorted(set(methods.ravel())):
            sel = methods == used
            _fill(out, d, sel, _batch(plan, d, sel, used, rtol, stick, chunk))
        if on_run is not None:
            on_run(int(np.prod(plan.shape)))
    out["reason"] = out["reason"].astype(str)
    return PointRuns(**out)


def _batch(plan: PointsPlan, d: int, sel: np.ndarray, method: str, rtol: float, stick: bool, chunk: int | None):
    """The :class:`~granfric.simulation.batch.BatchSummary` of the points ``sel`` of perturbation ``d`` (flat)."""
    from granfric.simulation.batch import simulate_batch
    return simulate_batch(plan.base, plan.t_end[sel], transient=TRANSIENT, start="fixed_point", dz=plan.dz_eff[d][sel],
                          inertia=plan.inertia, stick=stick, chunk=chunk,
                          dt=plan.dt[sel] if method == "rk4" else None, max_steps=plan.max_steps(method),
                          method=method, rtol=rtol, **{n: v[sel] for n, v in plan.values.items()})


def _fill(out: dict, d: int, sel: np.ndarray, b) -> None:
    """Write the summary ``b`` of the points ``sel`` of perturbation ``d`` into the arrays ``out``."""
    names = _regimes(b)
    out["regime"][d][sel] = np.vectorize(REGIME_CODES.__getitem__, otypes=[np.int8])(names)
    out["reason"][d][sel] = b.reason
    out["period"][d][sel], out["v_max"][d][sel] = b.period, b.v_max
    out["stick_fraction"][d][sel] = b.stick_fraction
    out["amplitude"][d][sel] = 0.5 * (b.spring_force_max - b.spring_force_min)
    out["n_steps"][d][sel] = b.n_steps


@dataclass
class PointResults:
    """Regimes, their reasons and amplitudes of every (dz, k, V) point, and the steps taken."""

    regime: np.ndarray
    reason: np.ndarray
    amplitude: np.ndarray
    n_steps: int = 0

    @classmethod
    def empty(cls, shape: tuple[int, int, int]) -> PointResults:
        return cls(regime=np.empty(shape, dtype=object), reason=np.empty(shape, dtype=object),
                   amplitude=np.full(shape, np.nan))


def _progress(total: int, progress: bool | None, desc: str):
    from tqdm.auto import tqdm
    if progress is None:
        progress = sys.stderr.isatty()
    return tqdm(total=total, disable=not progress, desc=desc, unit="run", file=sys.stderr)


def _bar_label(plan: PhasePlan) -> str:
    nd, nk, nv = plan.shape
    return f"phase {plan.base.model.name} {nk}x{nv}x{nd}"


def _run_batch(plan: PhasePlan, progress: bool | None, chunk: int | None, method: str,
               rtol: float) -> tuple[PointResults, str]:
    """Every point by :func:`run_points` with a batch method or ``"auto"`` (the whole grid as one block of a
    scan), and the methods used (``"/"``-joined)."""
    KK, VV = np.meshgrid(plan.k, plan.V, indexing="ij")          # shape (nk, nv)
    points = PointsPlan(base=plan.base, values={"k": KK, "V": VV}, t_end=plan.t_end, dt=plan.dt,
                        dz_eff=plan.dz_eff, inertia=plan.inertia)
    used = "/".join(sorted(set(plan_methods(points, method, rtol).ravel())))
    bar = _progress(int(np.prod(plan.shape)), progress, _bar_label(plan))
    try:
        res = run_points(points, method=method, rtol=rtol, stick=plan.stick, chunk=chunk, on_run=bar.update)
    finally:
        bar.close()
    names = {code: name for name, code in REGIME_CODES.items()}
    regime = np.vectorize(names.__getitem__, otypes=[object])(res.regime)
    return PointResults(regime=regime, reason=res.reason.astype(object), amplitude=res.amplitude,
                        n_steps=int(res.n_steps.sum())), used


def _run_loop(plan: PhasePlan, method: str, rtol: float, progress: bool | None) -> PointResults:
    """Every point with :func:`granfric.simulate` and ``method`` from the same start, classified by
    :func:`granfric.summarize`."""
    from granfric.simulation import integrate
    from granfric.simulation.batch import fixed_point_start
    from granfric.simulation.engine_run import CannotStickError
    from granfric.simulation.summary import summarize
    out = PointResults.empty(plan.shape)
    bar = _progress(int(np.prod(plan.shape)), progress, _bar_label(plan))
    try:
        for d_i, i, j in np.ndindex(*plan.shape):
            p = plan.point(i, j)
            y0 = fixed_point_start(p, float(plan.dz_eff[d_i, i, j]))
            try:
                res = integrate.simulate(p, float(plan.t_end[i, j]), y0=y0, inertia=plan.inertia, stick=plan.stick,
                                         method=method, rtol=rtol)
            except CannotStickError as exc:
                out.regime[d_i, i, j], out.reason[d_i, i, j] = CANNOT_STICK, str(exc)
                continue
            finally:
                bar.update(1)
            out.n_steps += int((res.stats or {}).get("n_steps") or 0)
            sm = summarize(res, transient=TRANSIENT)
            out.regime[d_i, i, j], out.reason[d_i, i, j] = sm.regime, sm.reason
            out.amplitude[d_i, i, j] = sm.force_amplitude
    finally:
        bar.close()
    return out


def _sigma(plan: PhasePlan) -> np.ndarray:
    """Largest real part of the eigenvalues at steady sliding of every grid point (1/s)."""
    from granfric.analysis.hopf import jacobian_at
    out = np.empty(plan.shape[1:])
    for i, j in np.ndindex(*out.shape):
        out[i, j] = float(np.max(np.linalg.eigvals(jacobian_at(plan.point(i, j), plan.inertia)).real))
    return out


# ---------------------------------------------------------------------------
# the diagram
# ---------------------------------------------------------------------------
def phase_diagram(params: ModelParams, V: Sequence[float] | None = None, k: Sequence[float] | None = None,
                  *, v_range: tuple | None = None, k_range: tuple | None = None,
                  dz: float | Sequence[float] | None = None, periods: float | None = None,
                  t_end: float | None = None, inertia: bool | None = None, method: str = "rk4",
                  stick: bool = True, rtol: float = DEFAULT_RTOL, progress: bool | None = None,
                  chunk: int | None = None) -> PhaseDiagram:
    """Simulated phase diagram of any model on a log-spaced (V, k) grid (see the module docstring).

    Parameters
    ----------
    params : ModelParams
        Base values of any model (``granfric.preset("dry")``, ``load_model(name).values(preset)``);
        ``V`` and ``k`` are replaced by the grid values.
    V, k : sequence of float, optional
        Grid axes (m/s, N/m); or ``v_range`` / ``k_range = (min, max, n)``, log-spaced.
    dz : float or sequence of (one or two) floats, optional
        Perturbation(s) of the first state variable at steady sliding (its unit; the paper's z in m),
        clipped into its range; two values run the perturbation-dependence test of ``fig:f7``.
        Default: :func:`~granfric.scenes.phase_plan.default_dz` of each point.
    periods : float, optional
        Run length in slowest time scales of each point (default 40); ``t_end`` (s) fixes it instead.
    inertia : bool, optional
        None: ``m > 0``.  False: integrate the quasi-static system.
    method : str
        ``"rk4"`` (default), ``"dp8"``, ``"rodas4"``, ``"radau5"``: the engine's batch
        methods (the adaptive ones at ``rtol``); ``"auto"``: :func:`point_method` per point
        (``rk4``, or ``radau5``/``rodas4`` where the spectrum is stiff).  Any other method of
        :func:`granfric.simulate` loops over the points.
    stick, rtol : bool, float
        As in :func:`granfric.simulate` (``rtol``: the adaptive methods).
    progress : bool, optional
        tqdm progress bar on stderr; default: only when stderr is a terminal.
    chunk : int, optional
        Points per parallel batch call (progress granularity).

    Returns
    -------
    PhaseDiagram

    Raises
    ------
    ParameterError
        A bad grid, perturbation, duration or method, ``inertia=True`` with ``m = 0``,
        or a ``method="rk4"`` diagram above :data:`STEP_BUDGET` steps.
    """
    from granfric.simulation.batch import BATCH_METHODS
    if not isinstance(params, ModelParams):
        raise ParameterError(f"phase_diagram needs the values of a model (granfric.preset, Model.values), "
                             f"got {type(params).__name__}")
    t_start = time.perf_counter()
    V_ax = grid_axis(V, v_range, "V", "v_range")
    k_ax = grid_axis(k, k_range, "k", "k_range")
    dzs = perturbations(dz)
    periods = DEFAULT_PERIODS if periods is None else float(periods)
    inertia = params["m"] > 0 if inertia is None else bool(inertia)
    check_run_options(params, periods, t_end, method, inertia)
    plan = plan_diagram(params, V_ax, k_ax, dzs, periods=periods, t_end=t_end, inertia=inertia, stick=stick)
    if method in ("auto", *BATCH_METHODS):
        if method == "rk4":
            check_step_budget(plan)
        points, used = _run_batch(plan, progress, chunk, method, rtol)
        label = f"{used} (simulate_batch)" if used == "rk4" else f"{used} (simulate_batch, rtol {rtol:g})"
    else:
        points, label = _run_loop(plan, method, rtol, progress), method
    kb = analytic_boundary(params, V_ax)
    return PhaseDiagram(params=params, V=V_ax, k=k_ax, dz=dzs, regime=points.regime.astype(str),
                        amplitude=points.amplitude, t_end=plan.t_end, method=label,
                        wall_time=time.perf_counter() - t_start, k_star=kb["k_star"],
                        k_star_quasistatic=kb["k_star_quasistatic"], sigma=_sigma(plan), inertia=inertia,
                        rtol=float(rtol), stats={"n_steps": points.n_steps}, reason=points.reason.astype(str))
