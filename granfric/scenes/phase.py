"""Simulated dynamical phase diagrams in the (V, k) plane (paper Sec. IV, Figs. 11, 12).

Each point of a log-spaced grid of drive velocity ``V`` and spring stiffness
``k`` is integrated with the hybrid stick-slip integrator from a stated
initial condition and classified as

``stick-slip``
    the slider is at rest (v = 0) somewhere in the last quarter of the run;
``steady``
    otherwise, if the spring-force amplitude ``max - min`` over the last
    quarter is below ``(1 - DECAY_TOL)`` times that over the third quarter
    (a decaying perturbation; ``DECAY_TOL = 1e-3`` absorbs the sampling jitter
    of a stationary cycle), or below a floor of the steady force scale
    (``1e-12`` for the fixed-step kernel, ``10 rtol`` for adaptive solvers);
``oscillating``
    otherwise: a growing or stationary oscillation without sticking (the
    inertial oscillations of ``fig:f5``).

This is deliberately a neutral trend rule (does the perturbation grow or
decay over the late window?), not the absolute-amplitude rule of
:func:`granfric.summarize` (which calls an oscillation steady when its
velocity amplitude is below ``1e-4 V`` or decays by 20 %): near the Hopf line
the growth rate is small and that rule would misclassify slowly growing or
slowly decaying small perturbations.

Initial condition (stated, the paper's Sec. IV D): the steady-sliding fixed
point of Eq. (8) with ``z0 = z_c + dz`` (``dz < 0``: compacted), clipped to
``[0, z_m]``; default ``dz = -0.002 um``, the smallest perturbation of the
paper.  With two perturbations (``dz=(-0.002e-6, -0.4e-6)``, the test of the
``fig:f7`` caption) every point is run twice and points whose final state
depends on the perturbation are reported as ``bistable`` in
:attr:`PhaseDiagram.combined` (the hysteretic zone of a subcritical Hopf
bifurcation).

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
(hybrid RK4, all points in parallel; each point is run twice, to 3/4 and to
the full length, to get the two quarter windows).  ``method`` other than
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
    EARLY_END,
    STEP_BUDGET,
    PhasePlan,
    check_run_options,
    check_step_budget,
    grid_axis,
    perturbations,
    perturbed_dz,
    plan_diagram,
    point_plan,
)
from granfric.scenes.regime import (
    DECAY_TOL,
    REGIMES,
    classify,
    classify_windows,
    noise_floor,
    steady_force_scale,
)
from granfric.scenes.schema import DEFAULT_PHASE_DZ, DEFAULT_RTOL

__all__ = ["DECAY_TOL", "DEFAULT_PERIODS", "REGIMES", "STEP_BUDGET", "PhaseDiagram", "analytic_boundary",
           "classify", "classify_windows", "noise_floor", "perturbed_dz", "phase_diagram", "point_plan"]

#: default perturbations of z at the fixed point (m): the paper's 0.002 um and 0.4 um
DZ_SMALL = DEFAULT_PHASE_DZ[0]
DZ_LARGE = -0.4e-6
#: fractions of each batch run discarded as transient: both runs keep the window from t_end/2 on
EARLY_TRANSIENT = 2.0 / 3.0
LATE_TRANSIENT = 0.75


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
        Classification per perturbation.
    amplitude : ndarray, same shape
        Spring-force amplitude ``(max - min)/2`` over the last quarter (N).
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

    @property
    def combined(self) -> np.ndarray:
        """Per point: the common regime, or ``"bistable"`` when it depends on dz."""
        r = self.regime
        out = r[0].astype(object).copy()
        for i in range(1, r.shape[0]):
            out[r[i] != r[0]] = "bistable"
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
    """Regimes and amplitudes of every (dz, k, V) point, and the steps taken."""

    regime: np.ndarray
    amplitude: np.ndarray
    n_steps: int = 0

    @classmethod
    def empty(cls, shape: tuple[int, int, int]) -> PointResults:
        return cls(regime=np.empty(shape, dtype=object), amplitude=np.full(shape, np.nan))


def _progress(total: int, progress: bool | None, desc: str):
    from tqdm.auto import tqdm
    if progress is None:
        progress = sys.stderr.isatty()
    return tqdm(total=total, disable=not progress, desc=desc, unit="run", file=sys.stderr)


def _bar_label(plan: PhasePlan) -> str:
    nd, nk, nv = plan.shape
    return f"phase {nk}x{nv}x{nd}"


def _run_batch(plan: PhasePlan, progress: bool | None, chunk: int | None) -> PointResults:
    """Every point with the batch kernel: per perturbation a run to 3/4 and one to the end."""
    from granfric.simulation import integrate
    nd, nk, nv = plan.shape
    out = PointResults.empty(plan.shape)
    KK, VV = np.meshgrid(plan.k, plan.V, indexing="ij")          # shape (nk, nv)
    scale = steady_force_scale(plan.base, VV)
    bar = _progress(2 * nd * nk * nv, progress, _bar_label(plan))
    try:
        for d_i in range(nd):
            common = dict(start="fixed_point", dz=plan.dz_eff[d_i], inertia=plan.inertia, stick=plan.stick,
                          k=KK, V=VV, chunk=chunk, dt=plan.dt)
            early = integrate.simulate_batch(plan.base, EARLY_END * plan.t_end, transient=EARLY_TRANSIENT,
                                             **common)
            bar.update(nk * nv)
            late = integrate.simulate_batch(plan.base, plan.t_end, transient=LATE_TRANSIENT, **common)
            bar.update(nk * nv)
            out.n_steps += int(early["n_steps"].sum() + late["n_steps"].sum())
            out.regime[d_i] = _batch_regimes(early, late, scale)
            out.amplitude[d_i] = 0.5 * (late["spring_force_max"] - late["spring_force_min"])
    finally:
        bar.close()
    return out


def _batch_regimes(early, late, scale: np.ndarray) -> np.ndarray:
    """The regime of every point of one perturbation from its two batch runs."""
    a1 = early["spring_force_max"] - early["spring_force_min"]
    a2 = late["spring_force_max"] - late["spring_force_min"]
    stuck = (late["regime"] == "stick-slip") | (np.nan_to_num(late["stick_fraction"]) > 0)
    regime = np.empty(scale.shape, dtype=object)
    for i, j in np.ndindex(*scale.shape):
        if late["status"][i, j] != "success" or early["status"][i, j] != "success":
            regime[i, j] = "failed"
        else:
            regime[i, j] = classify_windows(bool(stuck[i, j]), float(a1[i, j]), float(a2[i, j]),
                                            float(scale[i, j]))
    return regime


def _run_loop(plan: PhasePlan, method: str, rtol: float, progress: bool | None) -> PointResults:
    """Every point with :func:`granfric.simulate` and ``method``, classified by :func:`classify`."""
    from granfric.simulation import integrate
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
            out.regime[d_i, i, j] = classify(res, te, noise_floor(res.stats, rtol))
            late = res.t >= EARLY_END * te
            out.amplitude[d_i, i, j] = 0.5 * float(np.ptp(res.spring_force[late]))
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
        kernel.  Any other method of :func:`granfric.simulate` loops over the points.
    stick, rtol : bool, float
        As in :func:`granfric.simulate` (``rtol``: the adaptive methods of the loop path).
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
    if method in ("rk4", "auto"):
        check_step_budget(plan)
        points, used = _run_batch(plan, progress, chunk), "rk4 (simulate_batch)"
    else:
        points, used = _run_loop(plan, method, rtol, progress), method
    return PhaseDiagram(params=params, V=V_ax, k=k_ax, dz=dzs, regime=points.regime.astype(str),
                        amplitude=points.amplitude, t_end=plan.t_end, method=used,
                        wall_time=time.perf_counter() - t_start, inertia=inertia,
                        stats={"n_steps": points.n_steps})
