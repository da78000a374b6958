"""The quasi-static points of the paper's model on the paper's generated batch kernels.

:func:`granfric.simulate_batch` runs every point on the compiled engine but
these: the paper's model without inertia (m = 0, ``inertia=False``).  On the
engine (its reduced field at the force balance's velocity, v set back on the
balance after each step) the wet preset's quasi-static diagram of
``tests/scenes/test_phase.py`` (V = 1e-8-1e-5 m/s, k = 1-1000 N/m, 28 points,
rk4 at the default step) differs at one point: k = 10 N/m, V = 1e-5 m/s, where
the default step of 0.8 s crosses a slip in which z comes within 6e-8 m of z_m
(``dF/dv = nu (z_m - z)/R`` nearly 0) and the run chatters (the kernels' RK4
steps over it and says stick-slip; dp8 on the engine, stick-slip, the slips at
457.75, 532.29, 562.10 s).  The RK4 batch
kernel, or an adaptive one (``"dp8"``, ``"rodas4"``), measures each point on
the fly on the window of :func:`granfric.summarize` as the engine batch does
(the same measurements, :class:`~granfric.simulation.batch.BatchSummary`), and
:func:`~granfric.simulation.regime.decide` names its regime.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numba
import numpy as np

from granfric.model.params import ParameterError, Params
from granfric.simulation.codes import REG_FAILED, REGIME_NAMES, SLIDE, ST_OK, STATUS_NAMES, STUCK, VTOL_REL
from granfric.simulation.kernels import kernels_for
from granfric.simulation.regime import Window, decide, fixed_point_rate, noise_floor, velocity_noise
from granfric.simulation.state import fixed_point_state
from granfric.simulation.stiffness import check_rk4_step, default_dt, state_scales

if TYPE_CHECKING:  # annotations only: batch imports this module when a batch has quasi-static points
    from granfric.simulation.batch import _Grid

__all__ = ["kernel_batch"]

#: the compiled adaptive methods of a batch, with the name of their stepper code in the kernels
ADAPTIVE_STEPPERS = {"dp8": "M_DP8", "rodas4": "M_ROS4"}
#: accepted values of ``method=``
BATCH_METHODS = ("rk4", *ADAPTIVE_STEPPERS)
#: with a progress bar, the points are split into about this many chunks
PROGRESS_CHUNKS = 50
#: ``n_slips`` where the kernel reports none (failed point)
_NO_COUNT = -1
#: a stick fraction within this of 1 (summed step lengths) is at rest through the whole window
_ALL_WINDOW = 1e-9


@dataclass(frozen=True, eq=False)
class _Points:
    """The kernel inputs of every point: packed parameters, flags, steps and initial states."""

    pars: np.ndarray
    qs: np.ndarray
    coupled: np.ndarray
    dt: np.ndarray
    y0: np.ndarray
    phase: np.ndarray
    V: np.ndarray
    params: list
    inertia: list


def _step(p: Params, i: int, grid: _Grid, inertia: bool, check_stability: bool, model) -> float:
    """The RK4 step of point ``i``: given (checked) or :func:`default_dt`."""
    if grid.dt is None:
        return default_dt(p, grid.t_end[i], inertia=inertia, model=model)
    if check_stability:
        check_rk4_step(p, grid.dt[i], inertia=inertia, where=f" at point {i}", model=model)
    return grid.dt[i]


def _start(K, p: Params, par: np.ndarray, i: int, dz: float, start: str, stick: bool, qs: bool, model):
    """Initial state and phase of point ``i``: at rest (0, 0, 0), or the fixed point shifted by ``dz``."""
    if start != "fixed_point":
        return np.zeros(3), (STUCK if stick else SLIDE)
    y = fixed_point_state(p, dz, model=model)
    if p.A == 0.0 and not (0.0 <= y[2] <= p.z_m):
        raise ParameterError(f"point {i}: z_c + dz = {y[2]!r} m outside [0, z_m]")
    if qs:
        y[1] = float(K.v_qs(par, y[0], y[2]))
    return y, SLIDE


def _points(K, base: Params, grid: _Grid, *, start: str, stick: bool, inertia, check_stability: bool,
            model, adaptive: bool = False) -> _Points:
    """Set up every point (parameters, step, initial state); errors name the point."""
    pars, qs, coupled, dts, y0s, phases, Vs, ps = [], [], [], [], [], [], [], []
    for i in range(grid.n):
        p = grid.params(base, i)
        assert isinstance(p, Params)          # the values of a Params replaced: a Params
        inert = (p.m > 0) if inertia is None else bool(inertia)
        if inert and p.m == 0:
            raise ParameterError(f"inertia=True needs m > 0 (point {i} has m = 0)")
        pars.append(K.pack(p))
        dts.append(np.nan if adaptive else _step(p, i, grid, inert, check_stability, model))
        y0, phase = _start(K, p, pars[-1], i, grid.dz[i], start, stick, not inert, model)
        qs.append(not inert)
        coupled.append(p.A != 0.0)
        y0s.append(y0)
        phases.append(phase)
        Vs.append(p.V)
        ps.append(p)
    return _Points(pars=np.array(pars, dtype=np.float64), qs=np.array(qs, dtype=np.bool_),
                   coupled=np.array(coupled, dtype=np.bool_), dt=np.array(dts, dtype=float),
                   y0=np.array(y0s, dtype=float), phase=np.array(phases, dtype=np.int64), V=np.array(Vs, dtype=float),
                   params=ps, inertia=[not q for q in qs])


def _atols(pts: _Points, rtol: float) -> np.ndarray:
    """Absolute tolerances per point and component: ``rtol (F_0/k, V, z_m)``, as :func:`granfric.simulate`'s default."""
    return np.array([rtol * state_scales(p) for p in pts.params])


def _call(K, pts: _Points, grid: _Grid, a: int, b: int, stick: bool, t_trs, vtols, max_steps: int, method: str,
          rtol: float, atols) -> np.ndarray:
    """One chunk ``[a, b)`` through the RK4 batch kernel or the adaptive one, costliest points first."""
    if method == "rk4":
        order = np.argsort(-(grid.t_end[a:b] / pts.dt[a:b]), kind="stable").astype(np.int64)
        return K.run_batch(pts.pars[a:b], pts.qs[a:b], bool(stick), pts.coupled[a:b], pts.y0[a:b], pts.phase[a:b],
                           grid.t_end[a:b], pts.dt[a:b], t_trs[a:b], vtols[a:b], int(max_steps), order)
    order = np.argsort(-grid.t_end[a:b], kind="stable").astype(np.int64)
    return K.run_batch_adaptive(int(getattr(K, ADAPTIVE_STEPPERS[method])), pts.pars[a:b], pts.qs[a:b], bool(stick),
                                pts.coupled[a:b], pts.y0[a:b], pts.phase[a:b], grid.t_end[a:b],
                                np.full(b - a, float(rtol)), atols[a:b], t_trs[a:b], vtols[a:b], int(max_steps), order)


def _run(K, pts: _Points, grid: _Grid, *, stick: bool, transient: float, max_steps: int, progress: bool,
         chunk: int | None, method: str = "rk4", rtol: float = 1e-8) -> np.ndarray:
    """The kernel's result rows, chunk by chunk (dynamic schedule, costliest points first)."""
    n = grid.n
    t_trs = float(transient) * grid.t_end
    vtols = VTOL_REL * pts.V
    if chunk is None:
        chunk = n if not progress else max(1, -(-n // PROGRESS_CHUNKS))
    res = np.empty((n, K.N_SUMMARY))
    starts = range(0, n, chunk)
    if progress:
        from tqdm import tqdm
        starts = tqdm(starts, total=len(starts), unit="chunk", desc="simulate_batch")
    atols = None if method == "rk4" else _atols(pts, rtol)
    prev_chunk = numba.set_parallel_chunksize(1)   # dynamic schedule: points differ in cost
    try:
        for a in starts:
            b = min(n, a + chunk)
            res[a:b] = _call(K, pts, grid, a, b, stick, t_trs, vtols, max_steps, method, rtol, atols)
    finally:
        numba.set_parallel_chunksize(prev_chunk)
    return res


def _verdicts(K, res: np.ndarray, pts: _Points, grid: _Grid, transient: float, model, floor: float
              ) -> tuple[list, list]:
    """Regime and reason of every point: :func:`~granfric.simulation.regime.decide` on its window measurements.

    The fixed point's rate ``sigma`` is computed only for the points that need it (not failed,
    not at rest in the late half after moving in the window).
    """
    regimes, reasons = [], []
    for i in range(grid.n):
        row = res[i]
        status = int(row[K.R_STATUS])
        if status != ST_OK:
            regimes.append(REGIME_NAMES[REG_FAILED])
            reasons.append(f"the integration stopped: {STATUS_NAMES[status]} at t = {row[K.R_T]:.6g} s")
            continue
        rest = bool(row[K.R_REST])
        p = pts.params[i]
        moved = not (row[K.R_NSLIPS] == 0 and row[K.R_STICKFRAC] >= 1.0 - _ALL_WINDOW)
        sigma = None if rest and moved else fixed_point_rate(p, inertia=pts.inertia[i], model=model)
        noise = 0.0 if rest else velocity_noise(p, model=model)
        half = 0.5 * (1.0 - float(transient)) * float(grid.t_end[i])
        verdict = decide(Window(rest_late=rest, amp_early=float(row[K.R_AMP_EARLY]),
                                amp_late=float(row[K.R_AMP_LATE]), V=float(p.V), floor=floor,
                                sigma=sigma, half=half, v_noise=noise, moved=moved))
        assert verdict.regime in REGIME_NAMES.values(), verdict.regime
        regimes.append(verdict.regime)
        reasons.append(verdict.reason)
    return regimes, reasons


def _period(K, res: np.ndarray, regimes: list) -> np.ndarray:
    """The period of each point: of its slips (stick-slip) or of its v crossings (oscillating); NaN else."""
    out = np.full(res.shape[0], np.nan)
    for i, regime in enumerate(regimes):
        if regime == "stick-slip":
            out[i] = res[i, K.R_PERIOD_SLIP]
        elif regime == "oscillating":
            out[i] = res[i, K.R_PERIOD_UP]
    return out


def _summary(K, res: np.ndarray, pts: _Points, grid: _Grid, transient: float, model, floor: float) -> dict:
    """The result rows as named arrays of the grid's shape, each point decided by the one rule."""
    shape = grid.shape
    regimes, reasons = _verdicts(K, res, pts, grid, transient, model, floor)
    col = {name: res[:, c].reshape(shape) for name, c in (
        ("spring_force_min", K.R_FMIN), ("spring_force_max", K.R_FMAX), ("v_max", K.R_VMAX),
        ("stick_fraction", K.R_STICKFRAC), ("z_min", K.R_ZMIN), ("z_max", K.R_ZMAX),
        ("amp_early", K.R_AMP_EARLY), ("amp_late", K.R_AMP_LATE))}
    slips = res[:, K.R_NSLIPS]
    return dict(
        regime=np.array(regimes).reshape(shape), reason=np.array(reasons).reshape(shape),
        period=_period(K, res, regimes).reshape(shape),
        n_slips=np.where(np.isfinite(slips), slips, _NO_COUNT).astype(int).reshape(shape),
        rest_late=(res[:, K.R_REST] == 1.0).reshape(shape),
        status=np.array([STATUS_NAMES[int(c)] for c in res[:, K.R_STATUS]]).reshape(shape),
        n_steps=res[:, K.R_NSTEPS].astype(np.int64).reshape(shape),
        dt=pts.dt.reshape(shape),
        inputs={nm: grid.values[nm].reshape(shape) for nm in grid.names},
        t_end=grid.t_end.reshape(shape),
        **col)


def kernel_batch(params: Params, grid: _Grid, *, start: str = "rest", inertia: bool | None = None,
                 stick: bool = True, transient: float = 0.5, max_steps: int = 100_000_000, progress: bool = False,
                 chunk: int | None = None, check_stability: bool = True, model=None, method: str = "rk4",
                 rtol: float = 1e-8) -> dict:
    """The fields of :func:`granfric.simulate_batch`'s summary of the paper's model on its kernels (module
    docstring; a dict: :class:`~granfric.simulation.batch.BatchSummary` takes them) for the points of ``grid``
    (simulate_batch's flattened inputs, checked there), the other arguments as there; ``model`` the equations of
    :func:`~granfric.simulation.kernels.kernels_for` (default :data:`granfric.model.equations.LZH2000`),
    ``method`` one of ``"rk4"``, ``"dp8"``, ``"rodas4"``."""
    if method not in BATCH_METHODS:
        raise ParameterError(f"method = {method!r}; a batch runs one of {', '.join(BATCH_METHODS)}")
    K = kernels_for(model)
    pts = _points(K, params, grid, start=start, stick=stick, inertia=inertia, check_stability=check_stability,
                  model=model, adaptive=method != "rk4")
    res = _run(K, pts, grid, stick=stick, transient=transient, max_steps=max_steps, progress=progress, chunk=chunk,
               method=method, rtol=rtol)
    return _summary(K, res, pts, grid, transient, model, noise_floor(method, None if method == "rk4" else rtol))
