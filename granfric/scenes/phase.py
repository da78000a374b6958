"""Simulated dynamical phase diagrams in the (V, k) plane (paper Sec. IV, Figs. 11, 12).

Each point of a log-spaced grid of drive velocity ``V`` and spring stiffness
``k`` is integrated with the hybrid stick-slip integrator from a stated
initial condition and classified by the one rule of granfric,
:func:`granfric.simulation.regime.decide`, on the second half of the run
(the window of :func:`granfric.summarize` with ``transient = 0.5``):
``stick-slip`` (at rest in the last quarter), ``steady`` (only at a linearly
stable fixed point that the run approaches), ``oscillating`` (a sustained
oscillation without sticking, the inertial oscillations of ``fig:f5``, or
one decaying onto a cycle around an unstable fixed point), ``undecided``
(the attractor is not reached: the amplitude still grows, or decays more
slowly than the fixed point's linear rate), ``failed``.

Initial condition (stated, the paper's Sec. IV D): the steady-sliding fixed
point of Eq. (8) with ``z0 = z_c + dz`` (``dz < 0``: compacted), clipped to
``[0, z_m]``; default ``dz = -0.002 um``, the smallest perturbation of the
paper.  With two perturbations (``dz=(-0.002e-6, -0.4e-6)``, the test of the
``fig:f7`` caption) every point is run twice and points where the two starts
end on different attractors (two different decided regimes) are reported as
``bistable`` in :attr:`PhaseDiagram.combined` (the hysteretic zone of a
subcritical Hopf bifurcation); a point where a start is undecided is
``undecided``, not bistable.

Duration and transient: each point is integrated for ``periods`` (default
40) times its slowest linear time scale ``max(eta, nu/k, 2 pi/omega)``, with
``omega`` the imaginary part of the complex eigenvalue pair of the Jacobian at
the fixed point (when there is one), longer where the least damped mode is
so weakly damped that a quarter window would not show its trend (the
inertial branch; see :func:`point_plan`); the first half is the transient,
the second half is split in two quarters for the trend.  Near the analytic
boundary the linear growth rate vanishes, so a point within a few per cent of
``k*`` cannot be classified in finite time.

Integration: by default the numba batch kernel :func:`granfric.simulate_batch`
(hybrid RK4, all points in parallel, classified by the same rule).  ``method`` other than
``"rk4"`` loops over :func:`granfric.simulate` (e.g. ``"radau"`` for stiff
inertial points).  ``inertia=False`` integrates the quasi-static 2-D system
(the analytic curves are still drawn from the full parameters).  A batch
diagram whose estimated step count exceeds ``STEP_BUDGET`` RK4 steps is
refused before it starts, with a pointer to the quasi-static model when
inertia is negligible on the whole grid.

The analytic critical stiffness ``k*(V)`` (Eq. 9, inertial) and
``k*_qs(V)`` (Eq. 10) are drawn over the simulated points by
:meth:`PhaseDiagram.plot`.
"""
from __future__ import annotations

import math
import sys
import time
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from granfric._io import to_jsonable
from granfric.analysis import numeric
from granfric.model.params import Params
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
from granfric.scenes.schema import DEFAULT_PHASE_DZ, DEFAULT_RTOL
from granfric.simulation.regime import REGIMES

__all__ = ["DEFAULT_PERIODS", "REGIMES", "STEP_BUDGET", "PhaseDiagram", "analytic_boundary", "combine_regimes",
           "perturbed_dz", "phase_diagram", "point_plan", "run_points"]

#: default perturbations of z at the fixed point (m): the paper's 0.002 um and 0.4 um
DZ_SMALL = DEFAULT_PHASE_DZ[0]
DZ_LARGE = -0.4e-6
#: the fraction of each run discarded as transient: the window is its second half
TRANSIENT = 0.5
#: regimes that name an attractor (two different ones from two starts: bistable)
DECIDED = ("steady", "oscillating", "stick-slip")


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


def analytic_boundary(params: Params, V) -> dict[str, np.ndarray]:
    """Analytic critical stiffness on velocities ``V``: ``k_star`` (Eq. 9, NaN where
    there is no Hopf point or m = 0) and ``k_star_quasistatic`` (Eq. 10)."""
    V = np.asarray(V, dtype=float)
    out = {"V": V, "k_star_quasistatic": np.asarray(numeric.k_star_quasistatic(params, V=V), float)}
    if params.m > 0:
        out["k_star"] = np.asarray(numeric.k_star(params, V=V), float)
    else:
        out["k_star"] = np.full_like(V, np.nan)
    return out


# ---------------------------------------------------------------------------
# the result
# ---------------------------------------------------------------------------
@dataclass
class PhaseDiagram:
    """A simulated phase diagram.

    Attributes
    ----------
    params : Params
        Base parameters (V and k are replaced by the grid values); the
        analytic curves are drawn from them.
    V, k : ndarray
        Grid axes (m/s, N/m), log-spaced.
    dz : tuple of float
        Requested perturbation(s) of z at the fixed point (m).
    regime : ndarray of str, shape (len(dz), len(k), len(V))
        Classification per perturbation (:func:`granfric.simulation.regime.decide`).
    amplitude : ndarray, same shape
        Spring-force amplitude ``(max - min)/2`` over the window, the second half of the run (N).
    t_end : ndarray, shape (len(k), len(V))
        Integration length of each point (s).
    inertia : bool
        False when the quasi-static 2-D system was integrated.
    """

    params: Params
    V: np.ndarray
    k: np.ndarray
    dz: tuple
    regime: np.ndarray
    amplitude: np.ndarray
    t_end: np.ndarray
    method: str
    wall_time: float
    inertia: bool = True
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

    def analytic(self, n: int = 400) -> dict[str, np.ndarray]:
        """k*(V) and k*_qs(V) on a fine log grid spanning the diagram."""
        V = np.logspace(math.log10(self.V[0]), math.log10(self.V[-1]), n)
        return analytic_boundary(self.params, V)

    def to_json(self) -> dict:
        kb = analytic_boundary(self.params, self.V)
        return to_jsonable({
            "params": self.params.as_dict(), "inertia": self.inertia,
            "V": self.V, "k": self.k, "dz": list(self.dz), "initial": self.initial,
            "regime": self.regime.tolist(), "combined": self.combined.tolist(),
            "reason": None if self.reason is None else self.reason.tolist(),
            "amplitude": self.amplitude, "t_end": self.t_end,
            "k_star": kb["k_star"], "k_star_quasistatic": kb["k_star_quasistatic"],
            "method": self.method, "n_points": self.n_points, "n_runs": int(self.regime.size),
            "wall_time": self.wall_time, "stats": self.stats,
        })

    def plot(self, ax=None, title: str | None = None):
        """Draw the classified points and the analytic k*(V) curves (log-log)."""
        if ax is None:
            import matplotlib
            matplotlib.use("Agg")
            import matplotlib.pyplot as plt
            _fig, ax = plt.subplots(figsize=(8.0, 4.8))
        styles = {
            "steady": dict(marker="o", mfc="white", mec="tab:blue", label="steady sliding"),
            "oscillating": dict(marker="s", mfc="tab:green", mec="tab:green",
                                label="oscillations (no sticking)"),
            "stick-slip": dict(marker="o", mfc="tab:red", mec="tab:red", label="stick-slip"),
            "bistable": dict(marker="D", mfc="tab:orange", mec="tab:orange",
                             label="depends on perturbation"),
            "undecided": dict(marker="$?$", mfc="tab:gray", mec="tab:gray", label="undecided (run longer)"),
            "failed": dict(marker="x", mfc="k", mec="k", label="integration failed"),
        }
        comb = self.combined
        VV, KK = np.meshgrid(self.V, self.k)
        for name, st in styles.items():
            sel = comb == name
            if sel.any():
                ax.plot(VV[sel], KK[sel], ls="none", ms=5, **st)
        an = self.analytic()
        if np.isfinite(an["k_star"]).any():
            ax.plot(an["V"], an["k_star"], "k-", lw=1.5, label=r"$k^*(V)$, Eq. (9)")
        ax.plot(an["V"], an["k_star_quasistatic"], "k--", lw=1.0, label=r"$k^*_{qs}(V)$, Eq. (10)")
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlim(self.V[0] / 1.3, self.V[-1] * 1.3)
        ax.set_ylim(self.k[0] / 1.3, self.k[-1] * 1.3)
        ax.set_xlabel("drive velocity V (m/s)")
        ax.set_ylabel("spring stiffness k (N/m)")
        if title:
            ax.set_title(title, fontsize=9)
        ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.02, 1.0), borderaxespad=0.0)
        ax.figure.tight_layout()
        return ax


# ---------------------------------------------------------------------------
# integrating every point: the batch kernel or a loop over simulate
# ---------------------------------------------------------------------------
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
    return f"phase {nk}x{nv}x{nd}"


@dataclass(frozen=True, eq=False)
class PointRuns:
    """The batch summaries of planned points, shape ``(len(dz), *plan.shape)``.

    Attributes
    ----------
    regime : ndarray of int8
        Codes of :data:`granfric.simulation.codes.REGIME_NAMES`.
    reason : ndarray of str
        The rule's sentence (:func:`granfric.simulation.regime.decide`).
    period, amplitude, v_max, stick_fraction : ndarray of float
        As :class:`granfric.simulation.batch.BatchSummary`; ``amplitude`` is the
        spring-force ``(max - min)/2`` over the window (N).
    n_steps : ndarray of int64
    """

    regime: np.ndarray
    reason: np.ndarray
    period: np.ndarray
    amplitude: np.ndarray
    v_max: np.ndarray
    stick_fraction: np.ndarray
    n_steps: np.ndarray


def run_points(plan: PointsPlan, *, method: str = "rk4", rtol: float = DEFAULT_RTOL, stick: bool = True,
               chunk: int | None = None, on_run=None) -> PointRuns:
    """Every point of ``plan`` by a batch kernel, one :func:`~granfric.simulation.batch.simulate_batch`
    call per perturbation (the core of a phase diagram and of a block of a scan).

    ``chunk``: points per parallel call; ``on_run(n_points)`` after each perturbation.
    """
    from granfric.simulation.batch import simulate_batch
    from granfric.simulation.codes import REGIME_NAMES
    codes = {name: code for code, name in REGIME_NAMES.items()}
    full = (plan.dz_eff.shape[0], *plan.shape)
    out = {name: np.full(full, np.nan) for name in ("period", "amplitude", "v_max", "stick_fraction")}
    regime, reason = np.empty(full, dtype=np.int8), np.empty(full, dtype=object)
    n_steps = np.zeros(full, dtype=np.int64)
    adaptive = method != "rk4"
    for d in range(full[0]):
        b = simulate_batch(plan.base, plan.t_end, transient=TRANSIENT, start="fixed_point", dz=plan.dz_eff[d],
                           inertia=plan.inertia, stick=stick, chunk=chunk, dt=None if adaptive else plan.dt,
                           max_steps=plan.max_steps(method), method=method, rtol=rtol, **plan.values)
        regime[d] = np.vectorize(codes.__getitem__, otypes=[np.int8])(b.regime)
        reason[d] = b.reason
        out["period"][d], out["v_max"][d], out["stick_fraction"][d] = b.period, b.v_max, b.stick_fraction
        out["amplitude"][d] = 0.5 * (b.spring_force_max - b.spring_force_min)
        n_steps[d] = b.n_steps
        if on_run is not None:
            on_run(int(np.prod(plan.shape)))
    return PointRuns(regime=regime, reason=reason.astype(str), n_steps=n_steps, **out)


def _run_batch(plan: PhasePlan, progress: bool | None, chunk: int | None, method: str = "rk4",
               rtol: float = DEFAULT_RTOL) -> PointResults:
    """Every point with a batch kernel (RK4, or ``dp8``/``rodas4`` at ``rtol``), one run per perturbation,
    by :func:`run_points` (the whole grid as one block of a scan)."""
    from granfric.simulation.codes import REGIME_NAMES
    KK, VV = np.meshgrid(plan.k, plan.V, indexing="ij")          # shape (nk, nv)
    points = PointsPlan(base=plan.base, values={"k": KK, "V": VV}, t_end=plan.t_end, dt=plan.dt,
                        dz_eff=plan.dz_eff, inertia=plan.inertia)
    bar = _progress(int(np.prod(plan.shape)), progress, _bar_label(plan))
    try:
        res = run_points(points, method=method, rtol=rtol, stick=plan.stick, chunk=chunk, on_run=bar.update)
    finally:
        bar.close()
    regime = np.vectorize(REGIME_NAMES.__getitem__, otypes=[object])(res.regime)
    return PointResults(regime=regime, reason=res.reason.astype(object), amplitude=res.amplitude,
                        n_steps=int(res.n_steps.sum()))


def _run_loop(plan: PhasePlan, method: str, rtol: float, progress: bool | None) -> PointResults:
    """Every point with :func:`granfric.simulate` and ``method``, classified by :func:`granfric.summarize`."""
    from granfric.simulation import integrate
    from granfric.simulation.summary import summarize
    out = PointResults.empty(plan.shape)
    bar = _progress(int(np.prod(plan.shape)), progress, _bar_label(plan))
    try:
        for d_i, i, j in np.ndindex(*plan.shape):
            p = plan.point(i, j)
            te = float(plan.t_end[i, j])
            fp = numeric.fixed_point(p)
            y0 = (float(fp["s"]), float(fp["v"]), float(fp["z"]) + plan.dz_eff[d_i, i, j])
            res = integrate.simulate(p, te, y0=y0, inertia=plan.inertia, stick=plan.stick, method=method,
                                     rtol=rtol)
            out.n_steps += int((res.stats or {}).get("n_steps") or 0)
            sm = summarize(res, transient=TRANSIENT)
            out.regime[d_i, i, j], out.reason[d_i, i, j] = sm["regime"], sm["reason"]
            out.amplitude[d_i, i, j] = 0.5 * (sm["spring_force_max"] - sm["spring_force_min"])
            bar.update(1)
    finally:
        bar.close()
    return out


# ---------------------------------------------------------------------------
# the diagram
# ---------------------------------------------------------------------------
def phase_diagram(params: Params, V: Sequence[float] | None = None, k: Sequence[float] | None = None,
                  *, v_range: tuple | None = None, k_range: tuple | None = None,
                  dz: float | Sequence[float] = DZ_SMALL, periods: float | None = None,
                  t_end: float | None = None, inertia: bool | None = None, method: str = "rk4",
                  stick: bool = True, rtol: float = DEFAULT_RTOL, progress: bool | None = None,
                  chunk: int | None = None) -> PhaseDiagram:
    """Simulated phase diagram on a log-spaced (V, k) grid (see the module docstring).

    Parameters
    ----------
    params : Params
        Base parameters; ``V`` and ``k`` are replaced by the grid values.
    V, k : sequence of float, optional
        Grid axes (m/s, N/m); or ``v_range`` / ``k_range = (min, max, n)``, log-spaced.
    dz : float or sequence of (one or two) floats
        Perturbation(s) of z at the fixed point (m), ``z0 = z_c + dz`` clipped to
        ``[0, z_m)``; two values run the perturbation-dependence test of ``fig:f7``.
    periods : float, optional
        Run length in slowest time scales of each point (default 40); ``t_end`` (s) fixes it instead.
    inertia : bool, optional
        None: ``params.m > 0``.  False: integrate the quasi-static 2-D system.
    method : str
        ``"rk4"`` (default; ``"auto"`` means the same here): the parallel numba batch
        kernel at each point's RK4 step.  ``"dp8"``, ``"rodas4"``: the parallel adaptive
        batch kernel at ``rtol`` (no RK4 step budget: the stiff wet set with inertia runs).
        Any other method of :func:`granfric.simulate` loops over the points.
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
        or a batch diagram above :data:`STEP_BUDGET` RK4 steps.
    """
    t_start = time.perf_counter()
    V_ax = grid_axis(V, v_range, "V", "v_range")
    k_ax = grid_axis(k, k_range, "k", "k_range")
    dzs = perturbations(dz)
    periods = DEFAULT_PERIODS if periods is None else float(periods)
    inertia = params.m > 0 if inertia is None else bool(inertia)
    check_run_options(params, periods, t_end, method, inertia)
    plan = plan_diagram(params, V_ax, k_ax, dzs, periods=periods, t_end=t_end, inertia=inertia, stick=stick)
    from granfric.simulation.batch import BATCH_METHODS
    if method in ("rk4", "auto"):
        check_step_budget(plan)
        points, used = _run_batch(plan, progress, chunk), "rk4 (simulate_batch)"
    elif method in BATCH_METHODS:
        points, used = _run_batch(plan, progress, chunk, method, rtol), f"{method} (simulate_batch, rtol {rtol:g})"
    else:
        points, used = _run_loop(plan, method, rtol, progress), method
    return PhaseDiagram(params=params, V=V_ax, k=k_ax, dz=dzs, regime=points.regime.astype(str),
                        amplitude=points.amplitude, t_end=plan.t_end, method=used,
                        wall_time=time.perf_counter() - t_start, inertia=inertia,
                        stats={"n_steps": points.n_steps}, reason=points.reason.astype(str))
