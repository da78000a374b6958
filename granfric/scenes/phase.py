"""Simulated dynamical phase diagrams in the (V, k) plane (paper Sec. IV, Figs. 11, 12).

Each point of a log-spaced grid of drive velocity ``V`` and spring stiffness
``k`` is integrated with the hybrid stick-slip integrator from a stated
initial condition and classified as

``stick-slip``
    the slider is at rest (v = 0) somewhere in the last quarter of the run;
``steady``
    otherwise, if the spring-force amplitude ``max - min`` over the last
    quarter is below ``(1 - DECAY_TOL)`` times that over the third quarter
    (a decaying perturbation; ``DECAY_TOL = 1e-3
#: largest number of RK4 steps a batch phase diagram may take (~5 min on 2 cores)
STEP_BUDGET = 2e9`` absorbs the sampling jitter
    of a stationary cycle), or below ``1e-12`` of the steady force scale;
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
(the analytic curves are still drawn from the full parameters).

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
from typing import Any

import numpy as np

from granfric._io import to_jsonable
from granfric.analysis import numeric as _numeric
from granfric.model.params import ParameterError, Params
from granfric.simulation.timescales import inertia_ratio

__all__ = ["REGIMES", "PhaseDiagram", "classify", "classify_windows", "phase_diagram"]

REGIMES = ("steady", "oscillating", "stick-slip")
#: default perturbations of z at the fixed point (m): the paper's 0.002 um and 0.4 um
DZ_SMALL = -0.002e-6
DZ_LARGE = -0.4e-6
DEFAULT_PERIODS = 40.0
#: relative amplitude decrease over a quarter window that counts as decaying
DECAY_TOL = 1e-3
#: largest number of RK4 steps a batch phase diagram may take (~5 min on 2 cores)
STEP_BUDGET = 2e9


def analytic_boundary(params: Params, V) -> dict[str, np.ndarray]:
    """Analytic critical stiffness on velocities ``V``: ``k_star`` (Eq. 9, NaN where
    there is no Hopf point or m = 0) and ``k_star_quasistatic`` (Eq. 10)."""
    num = _numeric
    V = np.asarray(V, dtype=float)
    out = {"V": V, "k_star_quasistatic": np.asarray(num.k_star_quasistatic(params, V=V), float)}
    if params.m > 0:
        out["k_star"] = np.asarray(num.k_star(params, V=V), float)
    else:
        out["k_star"] = np.full_like(V, np.nan)
    return out


# ---------------------------------------------------------------------------
# one point: duration, initial state, classification
# ---------------------------------------------------------------------------
def point_plan(p: Params, inertia: bool | None = None, periods: float = DEFAULT_PERIODS,
               t_end: float | None = None) -> tuple[float, float]:
    """Duration and RK4 step ``(t_end, dt)`` for one point of a diagram (s).

    From the eigenvalues ``lambda`` of the Jacobian at the fixed point:
    ``T_base = max(eta, nu/k, 2 pi/omega)`` (omega = largest |Im lambda|) and
    ``T_rate = 1/|Re lambda_dom|`` (the least damped or fastest growing mode).
    ``t_end = max(periods T_base, min(12 DECAY_TOL T_rate, 10 periods T_base))``:
    long enough for the amplitude to change by more than ``3 DECAY_TOL`` over a
    quarter window (the weakly damped inertial branch needs this), bounded so
    that points at the Hopf line itself do not run forever.
    ``dt = min(default_dt, 0.05/omega, t_end/4000)``: the sampling jitter of a
    cycle's extrema, ``(omega dt)^2/8``, stays far below ``DECAY_TOL``.
    """
    from granfric.simulation.integrate import _jacobian, default_dt, fixed_point_state
    inertia = p.m > 0 if inertia is None else inertia
    ev = np.linalg.eigvals(_jacobian(p, fixed_point_state(p), inertia))
    omega = float(np.abs(ev.imag).max())
    t_base = max(p.eta, p.nu / p.k, 2 * math.pi / omega if omega > 0 else 0.0)
    if t_end is None:
        re = abs(float(ev.real[np.argmax(ev.real)]))
        t_rate = 1.0 / re if re > 0 else math.inf
        t_end = max(periods * t_base, min(12 * DECAY_TOL * t_rate, 10 * periods * t_base))
    dt = default_dt(p, t_end, inertia=inertia)
    if omega > 0:
        dt = min(dt, 0.05 / omega)
    dt = min(dt, t_end / 4000.0)
    return float(t_end), float(dt)


def slowest_time(p: Params, inertia: bool | None = None) -> float:
    """``T_base = max(eta, nu/k, 2 pi/omega)`` at the point (s), see :func:`point_plan`."""
    from granfric.simulation.integrate import _jacobian, fixed_point_state
    inertia = p.m > 0 if inertia is None else inertia
    ev = np.linalg.eigvals(_jacobian(p, fixed_point_state(p), inertia))
    omega = float(np.abs(ev.imag).max())
    return max(p.eta, p.nu / p.k, 2 * math.pi / omega if omega > 0 else 0.0)


def perturbed_dz(p: Params, dz: float) -> float:
    """The perturbation actually applied: ``z0 = clip(z_c + dz, 0, z_m)``, returned as
    ``z0 - z_c`` (the quasi-static model needs ``z0 < z_m``)."""
    zc = float(_numeric.fixed_point(p)["z"])
    z0 = min(max(zc + dz, 0.0), p.z_m * (1 - 1e-9))
    return z0 - zc


def perturbed_fixed_point(p: Params, dz: float) -> tuple[float, float, float]:
    """Fixed point (Eq. 8) with ``z0 = clip(z_c + dz, 0, z_m)``."""
    fp = _numeric.fixed_point(p)
    return float(fp["s"]), float(fp["v"]), float(fp["z"]) + perturbed_dz(p, dz)


def classify_windows(stuck_late: bool, amp_early: float, amp_late: float, force_scale: float,
                     floor: float = 1e-12) -> str:
    """The trend rule of the module docstring from two quarter-window measurements.

    Parameters
    ----------
    stuck_late : bool
        The slider is at rest somewhere in the last quarter.
    amp_early, amp_late : float
        Spring-force ``max - min`` over the third and the last quarter (N).
    force_scale : float
        Steady force scale (N), for the absolute floor.
    floor : float
        Amplitudes below ``floor * force_scale`` count as at rest (1e-12 for the
        fixed-step kernel; ``10 rtol`` for adaptive solvers, whose error
        control leaves noise of that size).
    """
    if stuck_late:
        return "stick-slip"
    if not (math.isfinite(amp_early) and math.isfinite(amp_late)):
        return "failed"
    if amp_late <= floor * force_scale or amp_late < (1.0 - DECAY_TOL) * amp_early:
        return "steady"
    return "oscillating"


def classify(result, t_end: float | None = None, floor: float | None = None) -> str:
    """Regime of a :class:`granfric.SimResult` by the trend rule (module docstring).

    ``floor`` (relative amplitude counted as at rest) defaults to 1e-12 for
    RK4 results and to ``10 rtol`` for adaptive ones.
    """
    t = np.asarray(result.t, float)
    F = np.asarray(result.spring_force, float)
    stuck = np.asarray(result.stuck, bool)
    t_end = float(t[-1]) if t_end is None else float(t_end)
    q2, q3 = 0.5 * t_end, 0.75 * t_end
    w1 = (t >= q2) & (t <= q3)
    w2 = t >= q3
    if w1.sum() < 2 or w2.sum() < 2:
        raise ValueError("trajectory too coarsely sampled to classify (need >= 2 samples per quarter)")
    # stuck[i] describes the interval starting at t[i]: include the sample before q3
    i3 = max(int(np.searchsorted(t, q3)) - 1, 0)
    stuck_late = bool(stuck[i3:].any())
    p = result.params
    scale = abs(p.F_d) + p.beta * p.z_m / p.R + p.nu * p.V
    if floor is None:
        st = result.stats or {}
        floor = 1e-12 if st.get("method") == "rk4" else max(1e-12, 10 * float(st.get("rtol", 1e-8)))
    return classify_windows(stuck_late, float(np.ptp(F[w1])), float(np.ptp(F[w2])), scale, floor)


# ---------------------------------------------------------------------------
# the diagram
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


def _grid(rng, name) -> np.ndarray:
    a, b, n = rng
    if not (a > 0 and b > a and math.isfinite(b)):
        raise ParameterError(f"{name} range needs 0 < min < max (finite), got {a!r}, {b!r}")
    n = int(n)
    if n < 2:
        raise ParameterError(f"{name} grid needs n >= 2 points, got {n}")
    return np.logspace(math.log10(a), math.log10(b), n)


def _progress(total: int, progress: bool | None, desc: str):
    from tqdm.auto import tqdm
    if progress is None:
        progress = sys.stderr.isatty()
    return tqdm(total=total, disable=not progress, desc=desc, unit="run", file=sys.stderr)


def phase_diagram(params: Params, V: Sequence[float] | None = None, k: Sequence[float] | None = None,
                  *, v_range: tuple | None = None, k_range: tuple | None = None,
                  dz: float | Sequence[float] = DZ_SMALL, periods: float | None = None,
                  t_end: float | None = None, inertia: bool | None = None, method: str = "rk4",
                  stick: bool = True, rtol: float = 1e-8, progress: bool | None = None,
                  chunk: int | None = None) -> PhaseDiagram:
    """Simulated phase diagram on a log-spaced (V, k) grid.

    Parameters
    ----------
    params : Params
        Base parameters; ``V`` and ``k`` are replaced by the grid values.
    V, k : sequence of float, optional
        Grid axes (m/s, N/m); or give ``v_range`` / ``k_range`` as
        ``(min, max, n)`` for log-spaced axes.
    dz : float or sequence of (one or two) floats
        Perturbation(s) of z at the fixed point (m), ``z0 = z_c + dz``
        (clipped to ``[0, z_m)``).  Two values run the perturbation-dependence
        test of the ``fig:f7`` caption.
    periods : float, optional
        Run length in units of the slowest time scale of each point
        (default 40, see the module docstring); ``t_end`` fixes it instead (s).
    inertia : bool, optional
        None: ``params.m > 0``.  False: integrate the quasi-static 2-D system.
    method : str
        ``"rk4"`` (default; ``"auto"`` means the same here): the parallel numba
        batch kernel.  Any other method of :func:`granfric.simulate` loops over
        the points with that method.
    progress : bool, optional
        tqdm progress bar on stderr; default: only when stderr is a terminal.
    chunk : int, optional
        Points per parallel batch call (progress granularity).

    Returns
    -------
    PhaseDiagram
    """
    from granfric.simulation.methods import METHODS
    t_start = time.perf_counter()
    if V is None:
        if v_range is None:
            raise ParameterError("phase_diagram needs V or v_range = (min, max, n)")
        V = _grid(v_range, "V")
    if k is None:
        if k_range is None:
            raise ParameterError("phase_diagram needs k or k_range = (min, max, n)")
        k = _grid(k_range, "k")
    V = np.atleast_1d(np.asarray(V, dtype=float))
    k = np.atleast_1d(np.asarray(k, dtype=float))
    if V.ndim != 1 or k.ndim != 1 or V.size < 1 or k.size < 1:
        raise ParameterError("phase_diagram: V and k must be non-empty 1-D sequences")
    for name, arr in (("V", V), ("k", k)):
        if not (np.all(np.isfinite(arr)) and np.all(arr > 0)):
            raise ParameterError(f"phase_diagram: every {name} must be finite and > 0 ({name} in SI)")
    dzs = (float(dz),) if np.isscalar(dz) else tuple(float(d) for d in dz)
    if not 1 <= len(dzs) <= 2 or not all(math.isfinite(d) for d in dzs):
        raise ParameterError(f"phase_diagram: dz takes one or two finite perturbations (m), got {dz!r}")
    periods = DEFAULT_PERIODS if periods is None else float(periods)
    if not (math.isfinite(periods) and periods > 0):
        raise ParameterError(f"phase_diagram: periods must be > 0, got {periods!r}")
    if t_end is not None and not (math.isfinite(t_end) and t_end > 0):
        raise ParameterError(f"phase_diagram: t_end must be a duration > 0 s, got {t_end!r}")
    if method not in METHODS:
        raise ParameterError(f"unknown method {method!r}; valid methods: {', '.join(METHODS)}")
    inertia = params.m > 0 if inertia is None else bool(inertia)
    if inertia and params.m == 0:
        raise ParameterError("phase_diagram: inertia=True needs m > 0")
    base = params if inertia else params.replace(m=0.0)

    nk, nv, nd = k.size, V.size, len(dzs)
    KK, VV = np.meshgrid(k, V, indexing="ij")          # shape (nk, nv)
    tends = np.empty((nk, nv))
    dts = np.empty((nk, nv))
    dz_eff = np.empty((nd, nk, nv))
    for i in range(nk):
        for j in range(nv):
            p = base.replace(V=float(V[j]), k=float(k[i]))
            tends[i, j], dts[i, j] = point_plan(p, inertia, periods, t_end)
            for d_i, d in enumerate(dzs):
                dz_eff[d_i, i, j] = perturbed_dz(p, d)
    if method in ("rk4", "auto"):
        est = float(np.sum(1.75 * tends / dts)) * nd
        if est > STEP_BUDGET:
            ratio = min(inertia_ratio(base.replace(V=float(vv), k=float(kk)))[0]
                        for vv in V for kk in k) if inertia else 0.0
            hint = (f"; the inertial time scale is >= {ratio:.2g} times shorter than every other, so "
                    "the quasi-static model (inertia=False, --set m=0) gives the same diagram"
                    if ratio > 100 else "")
            raise ParameterError(
                f"phase diagram would need ~{est:.2g} RK4 steps (budget {STEP_BUDGET:.0e}): use a smaller "
                f"grid, fewer periods, or method='radau'{hint}")
    regime = np.empty((nd, nk, nv), dtype=object)
    amp = np.full((nd, nk, nv), np.nan)
    stats: dict[str, Any] = {"n_steps": 0}
    scale = np.abs(base.F_d) + base.beta * base.z_m / base.R + base.nu * VV

    if method in ("rk4", "auto"):
        used = "rk4 (simulate_batch)"
        from granfric.simulation.integrate import simulate_batch
        n_runs = 2 * nd
        bar = _progress(n_runs * nk * nv, progress, f"phase {nk}x{nv}x{nd}")
        try:
            for d_i in range(nd):
                common = dict(start="fixed_point", dz=dz_eff[d_i], inertia=inertia, stick=stick,
                              k=KK, V=VV, chunk=chunk, dt=dts)
                early = simulate_batch(base, 0.75 * tends, transient=2.0 / 3.0, **common)
                bar.update(nk * nv)
                late = simulate_batch(base, tends, transient=0.75, **common)
                bar.update(nk * nv)
                stats["n_steps"] += int(early["n_steps"].sum() + late["n_steps"].sum())
                a1 = early["spring_force_max"] - early["spring_force_min"]
                a2 = late["spring_force_max"] - late["spring_force_min"]
                stuck = (late["regime"] == "stick-slip") | (np.nan_to_num(late["stick_fraction"]) > 0)
                for i in range(nk):
                    for j in range(nv):
                        if late["status"][i, j] != "success" or early["status"][i, j] != "success":
                            regime[d_i, i, j] = "failed"
                            continue
                        regime[d_i, i, j] = classify_windows(bool(stuck[i, j]), float(a1[i, j]),
                                                             float(a2[i, j]), float(scale[i, j]))
                amp[d_i] = 0.5 * a2
        finally:
            bar.close()
    else:
        used = method
        from granfric.simulation.integrate import simulate
        bar = _progress(nd * nk * nv, progress, f"phase {nk}x{nv}x{nd}")
        try:
            for d_i in range(nd):
                for i in range(nk):
                    for j in range(nv):
                        p = base.replace(V=float(V[j]), k=float(k[i]))
                        te = tends[i, j]
                        fp = _numeric.fixed_point(p)
                        y0 = (float(fp["s"]), float(fp["v"]), float(fp["z"]) + dz_eff[d_i, i, j])
                        res = simulate(p, te, y0=y0, inertia=inertia, stick=stick, method=method,
                                       rtol=rtol)
                        stats["n_steps"] += int((res.stats or {}).get("n_steps") or 0)
                        regime[d_i, i, j] = classify(res, te, None if method == "rk4" else 10 * rtol)
                        late = res.t >= 0.75 * te
                        amp[d_i, i, j] = 0.5 * float(np.ptp(res.spring_force[late]))
                        bar.update(1)
        finally:
            bar.close()
    return PhaseDiagram(params=params, V=V, k=k, dz=dzs, regime=regime.astype(str), amplitude=amp,
                        t_end=tends, method=used, wall_time=time.perf_counter() - t_start,
                        inertia=inertia, stats=stats)
