"""Many parameter points at once on the compiled engine, and their per-point summaries.

Each point of any model (the paper's ``Params`` too) is the run
:func:`granfric.simulate` makes on the engine (constant drive, the hybrid
driver :func:`~granfric.simulation.engine.hybrid.run_hybrid`) with the fixed-step
RK4 (``method="rk4"``) or a compiled adaptive method at a tolerance (``"dp8"``,
``"rodas4"``, ``"radau5"``), all points in one compiled parallel call per model
file and inertia (:func:`granfric.simulation.engine.driver.run_batch`, a
dynamic schedule, the costliest points first).  No trajectory is stored: the
engine folds each point into its summary row (columns ``S_*`` of
:mod:`granfric.simulation.engine.batch`) over the window of
:func:`granfric.summarize` (same transient), and every point is classified here
by the one rule, :func:`granfric.simulation.regime.decide`, on those
measurements: at rest in the late half, the v amplitude of each half of the
continuous solution (the samples, the located extrema and the states at the
window's start and middle), the extremes.

The RK4 step of a point is ``dt`` or the engine's rule (:func:`~granfric.simulation.engine_run.rk4_step`,
:func:`default_rk4_step`), as :func:`granfric.simulate` takes it; the adaptive methods take ``atol`` of
:func:`~granfric.simulation.engine_run.default_atol`, as :func:`granfric.simulate` on the engine.  A
point whose state leaves the model's range goes on (a single run with ``on_range="warn"``): the
quasi-static wet corner k = 1-30 N/m, where z reaches z_m and the fixed RK4 step passes the
singularity of the force balance, stays stick-slip, as in the paper's diagrams
(``tests/scenes/test_phase.py``); a range stop would leave 13 of its 28 points failed.

A point whose fixed RK4 step fails (the run chatters, or its state becomes non-finite) is run
again by the adaptive ``fallback`` method (default ``"dp8"`` at ``rtol``), and says so in its
``method`` and ``reason``, with a warning that counts them: in the quasi-static wet diagram of
``tests/scenes/test_phase.py`` the point k = 10 N/m, V = 1e-5 m/s has slips in which z comes within
1.4e-9 m of z_m (``dF/dv = nu (z_m - z)/R`` nearly 0, v up to 2.4e-2 m/s in 0.02 s), which RK4 at its
default step of 0.8 s (and at 0.02 s) does not follow; dp8 finds its stick-slip (the slips at
261.21, 376.26, 491.36 s).
"""
from __future__ import annotations

import math
import warnings
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from granfric.model.params import ParameterError
from granfric.model.spec import ModelParams
from granfric.simulation.codes import REGIME_NAMES, ST_CHATTER, ST_NONFINITE, ST_OK, STATUS_NAMES
from granfric.simulation.engine import batch as B
from granfric.simulation.engine import driver
from granfric.simulation.engine import hybrid as H
from granfric.simulation.engine_run import (
    RunSetup,
    prepare_run,
    rest_state,
    rk4_step,
    state_bounds,
    steady_rate,
    stopped_at_rest,
)
from granfric.simulation.regime import Window, decide, noise_floor, velocity_noise
from granfric.simulation.result import ItemAccess
from granfric.simulation.state import fixed_point_state

__all__ = ["BATCH_METHODS", "BATCH_STARTS", "BatchFallbackWarning", "BatchSummary", "default_rk4_step",
           "fixed_point_start", "simulate_batch"]

#: accepted values of ``start=``
BATCH_STARTS = ("rest", "fixed_point")
#: accepted values of ``method=``: the engine's fixed-step RK4 and its adaptive steppers
BATCH_METHODS = ("rk4", "dp8", "rodas4", "radau5")
#: with a progress bar, the points are split into about this many chunks
PROGRESS_CHUNKS = 50
#: the stops of a fixed RK4 step after which a point is run again by the adaptive ``fallback``
RK4_FALLBACK_STOPS = (ST_CHATTER, ST_NONFINITE)
#: ``n_slips`` where the run reports none (failed point)
_NO_COUNT = -1
#: a stick fraction within this of 1 (summed step lengths) is at rest through the whole window
_ALL_WINDOW = 1e-9
#: the names of the engine's own stop codes, beside :data:`granfric.simulation.codes.STATUS_NAMES`
_STATUS = {**STATUS_NAMES, H.ST_CANNOT_STICK: "v reached 0 (the model cannot stick)",
           H.ST_RANGE: "state outside the model's range"}


class BatchFallbackWarning(UserWarning):
    """Points of an RK4 batch failed and were run again by the adaptive ``fallback`` method."""


@dataclass(frozen=True, eq=False)
class BatchSummary(ItemAccess):
    """Per-point summaries of :func:`simulate_batch`, arrays shaped like the broadcast inputs.

    Item access gives the same arrays as the attributes (``out["regime"] is
    out.regime``), and the broadcast parameter overrides under their own names
    (``out["k"]``); ``keys()`` lists the summaries, ``status``, ``n_steps``,
    ``dt``, the overrides and ``t_end``.

    Attributes
    ----------
    regime : ndarray of str
        "steady", "stick-slip", "oscillating", "undecided" or "failed"
        (:func:`granfric.simulation.regime.decide`).
    reason : ndarray of str
        The sentence of the rule that decided the regime (or why the point failed).
    period, spring_force_min, spring_force_max, v_max : ndarray of float
        As in :func:`granfric.summarize` (s, N, N, m/s); NaN where undefined or failed.
        The extremes count the located extrema of the continuous solution.  The period is
        that of the slips for stick-slip (of the sticks with fewer than two slips), of the
        located maxima of v for an oscillation.
    n_slips : ndarray of int
        -1 where failed.
    stick_fraction : ndarray of float
        Time at rest in the window over its length (from the located sticks and slips).
    z_min, z_max : ndarray of float
        The range of the model's first state variable (the paper's z) over the window; NaN
        where the model has none or the point failed.
    amp_early, amp_late : ndarray of float
        ``max v - min v`` over the early and the late half of the window (m/s),
        counting the located extrema and the states at the window's start and
        middle; NaN where failed.
    rest_late : ndarray of bool
        At rest, or a stick or slip, in the late half of the window.
    status : ndarray of str
        "success" or the failure (:data:`granfric.simulation.codes.STATUS_NAMES`, and the
        engine's stops: v reached 0 in a model that cannot stick, a state outside the range).
    n_steps : ndarray of int
        Steps per point (accepted steps of the adaptive methods).
    dt : ndarray of float
        RK4 step per point (s); NaN for the adaptive methods.
    method : ndarray of str
        The method of each point's run: ``method=``, or the ``fallback`` where RK4 failed.
    inputs : dict of ndarray
        The broadcast parameter overrides.
    t_end : ndarray of float
        Duration per point (s).
    """

    regime: np.ndarray
    reason: np.ndarray
    period: np.ndarray
    spring_force_min: np.ndarray
    spring_force_max: np.ndarray
    v_max: np.ndarray
    n_slips: np.ndarray
    stick_fraction: np.ndarray
    z_min: np.ndarray
    z_max: np.ndarray
    amp_early: np.ndarray
    amp_late: np.ndarray
    rest_late: np.ndarray
    status: np.ndarray
    n_steps: np.ndarray
    dt: np.ndarray
    method: np.ndarray
    inputs: dict = field(default_factory=dict)
    t_end: np.ndarray | None = None

    def _field_names(self) -> list[str]:
        """The summary arrays, ``status``, ``n_steps``, ``dt`` and ``method`` (``inputs`` and ``t_end`` come
        after)."""
        return [f for f in self.__dataclass_fields__ if f not in ("inputs", "t_end")]

    def _extra_items(self) -> dict:
        """The overrides under their own names, then ``t_end``."""
        return {**self.inputs, "t_end": self.t_end}


@dataclass(frozen=True, eq=False)
class _Grid:
    """The broadcast inputs of a batch, flattened (n points)."""

    shape: tuple
    names: list
    values: dict
    t_end: np.ndarray
    dz: np.ndarray
    dt: np.ndarray | None

    @property
    def n(self) -> int:
        """Number of points."""
        return self.t_end.size

    def params(self, base: ModelParams, i: int) -> ModelParams:
        """The parameters of point ``i``."""
        return base.replace(**{nm: float(self.values[nm][i]) for nm in self.names}) if self.names else base


def _check_options(params, overrides: dict, start: str, transient: float, method: str, rtol: float) -> None:
    """Raise :class:`ParameterError` for bad params, an unknown parameter, start or method, a transient outside
    [0, 1), a bad rtol."""
    if not isinstance(params, ModelParams):
        raise ParameterError(f"params must be the ModelParams of a model (granfric.preset, Model.values), "
                             f"got {type(params).__name__}")
    valid = params.model.parameter_names
    unknown = sorted(set(overrides) - set(valid))
    if unknown:
        raise ParameterError(f"unknown parameter {unknown[0]!r} of model {params.model.name!r}; valid parameters: "
                             f"{', '.join(valid)}")
    if start not in BATCH_STARTS:
        raise ParameterError(f"start = {start!r}; valid values: {', '.join(BATCH_STARTS)}")
    if not (0.0 <= float(transient) < 1.0):
        raise ParameterError(f"transient = {transient!r}: need 0 <= transient < 1")
    if method not in BATCH_METHODS:
        raise ParameterError(f"method = {method!r}; a batch runs one of {', '.join(BATCH_METHODS)}")
    if not (isinstance(rtol, (int, float)) and 1e-15 <= rtol < 1):
        raise ParameterError(f"rtol = {rtol!r}: need 1e-15 <= rtol < 1")


def _grid(t_end, dz, dt, overrides: dict) -> _Grid:
    """Broadcast the overrides, durations, perturbations and steps together and flatten them."""
    names = list(overrides)
    arrs = [np.asarray(overrides[n], dtype=float) for n in names]
    te_a, dz_a = np.asarray(t_end, dtype=float), np.asarray(dz, dtype=float)
    dt_a = None if dt is None else np.asarray(dt, dtype=float)
    shape = np.broadcast_shapes(*(a.shape for a in arrs), te_a.shape, dz_a.shape, () if dt_a is None else dt_a.shape)
    values = {nm: np.broadcast_to(a, shape).ravel() for nm, a in zip(names, arrs)}
    te_f = np.broadcast_to(te_a, shape).ravel()
    if not np.all(np.isfinite(te_f) & (te_f > 0)):
        raise ParameterError("t_end must be finite and > 0 at every point")
    dt_f = None if dt_a is None else np.broadcast_to(dt_a, shape).ravel()
    if dt_f is not None and not np.all(np.isfinite(dt_f) & (dt_f > 0)):
        raise ParameterError("dt must be finite and > 0 at every point")
    if te_f.size == 0:
        raise ParameterError(f"the broadcast inputs have shape {shape}: need at least one point")
    return _Grid(shape=shape, names=names, values=values, t_end=te_f, dz=np.broadcast_to(dz_a, shape).ravel(), dt=dt_f)


def _sub_grid(grid: _Grid, idx: np.ndarray) -> _Grid:
    """The points ``idx`` of ``grid`` as a grid of their own (flat)."""
    return _Grid(shape=(idx.size,), names=grid.names, values={nm: v[idx] for nm, v in grid.values.items()},
                 t_end=grid.t_end[idx], dz=grid.dz[idx], dt=None if grid.dt is None else grid.dt[idx])


def _merged(grid: _Grid, parts: list[tuple[np.ndarray, BatchSummary]]) -> BatchSummary:
    """The summaries of the parts (their points' flat indices, their summary) as one of the grid's shape; a
    point in several parts takes the values of the last."""
    fields = {}
    for name in BatchSummary.__dataclass_fields__:
        if name in ("inputs", "t_end"):
            continue
        arrs = [(idx, np.ravel(getattr(b, name))) for idx, b in parts]
        out = np.empty(grid.n, dtype=np.result_type(*(a.dtype for _, a in arrs)))
        for idx, a in arrs:
            out[idx] = a
        fields[name] = out.reshape(grid.shape)
    return BatchSummary(**fields, inputs={nm: grid.values[nm].reshape(grid.shape) for nm in grid.names},
                        t_end=grid.t_end.reshape(grid.shape))


def _start_state(p: ModelParams, i: int, dz: float, start: str) -> np.ndarray:
    """Initial state of point ``i``: at rest (:func:`rest_state`), or steady sliding with its first state
    variable shifted by ``dz`` (:func:`fixed_point_state`), checked against the ranges."""
    model = p.model
    if start != "fixed_point":
        return rest_state(model, p)
    try:
        y = fixed_point_state(p, dz)
    except ParameterError as exc:
        raise ParameterError(f"point {i}: {exc}") from None
    for name, (lo, hi) in state_bounds(model, p).items():
        x = y[2 + model.state.index(name)]
        if not lo <= x <= hi:
            raise ParameterError(f"point {i}: {name} + dz = {x!r} outside [{lo:g}, {hi:g}] of model {model.name!r}")
    return y


@dataclass(frozen=True, eq=False)
class _Point:
    """One point ready to run: its parameters, checked setup, RK4 step (NaN for an adaptive method)."""

    p: ModelParams
    setup: RunSetup
    dt: float


def _step(s: RunSetup, i: int, t_end: float, dt: float | None, check_stability: bool) -> float:
    """The RK4 step of point ``i``: ``dt`` (checked) or the default, :func:`rk4_step` (module docstring)."""
    try:
        return rk4_step(s, t_end, dt, check_stability)
    except ParameterError as exc:
        raise ParameterError(f"point {i}: {exc}") from None


def fixed_point_start(p: ModelParams, dz: float = 0.0) -> np.ndarray:
    """The state ``start="fixed_point"`` starts from: steady sliding with the first state variable shifted by
    ``dz``, checked against the model's ranges (:class:`ParameterError` outside them)."""
    return _start_state(p, 0, float(dz), "fixed_point")


def default_rk4_step(p: ModelParams, t_end: float, *, inertia: bool | None = None) -> float:
    """The RK4 step (s) :func:`simulate_batch` takes by default at point ``p`` started at steady sliding."""
    s = _prepare(p, _start_state(p, 0, 0.0, "fixed_point"), _inertia(p, inertia), "rk4", 1e-8, True)
    return _step(s, 0, float(t_end), None, True)


def _inertia(p: ModelParams, inertia: bool | None) -> bool:
    """Whether point ``p`` runs with inertia: ``inertia``, or where None ``m > 0``."""
    return (p["m"] > 0) if inertia is None else bool(inertia)


def _prepare(p: ModelParams, y0: np.ndarray, inertia: bool, method: str, rtol: float, stick: bool) -> RunSetup:
    """The checked setup of one point's run from ``y0`` (constant drive), as :func:`granfric.simulate` makes it."""
    return prepare_run(p.model, p, y0=y0, perturbation=0.0, method=method, rtol=rtol, atol=None, drive=None,
                       inertia=inertia, stick=stick)


def _points(base: ModelParams, grid: _Grid, *, start: str, stick: bool, inertia, check_stability: bool,
            method: str, rtol: float) -> list[_Point]:
    """Set up every point (parameters, start, step) as :func:`granfric.simulate` does; errors name the point."""
    out = []
    for i in range(grid.n):
        p = grid.params(base, i)
        inert = _inertia(p, inertia)
        if inert and p["m"] == 0:
            raise ParameterError(f"inertia=True needs m > 0 (point {i} has m = 0)")
        if not inert and not stick:
            raise ParameterError(f"stick=False without inertia (point {i}, m = {p['m']!r} kg): the quasi-static "
                                 "system runs with its events (stick=True); the continuation without events is of "
                                 "the system with inertia")
        s = _prepare(p, _start_state(p, i, float(grid.dz[i]), start), inert, method, rtol, stick)
        t_end = float(grid.t_end[i])
        dt = _step(s, i, t_end, None if grid.dt is None else float(grid.dt[i]), check_stability) \
            if method == "rk4" else math.nan
        out.append(_Point(p=p, setup=s, dt=dt))
    return out


def _groups(pts: list[_Point]) -> list[np.ndarray]:
    """The indices of the points that share compiled functions (one model file and inertia each)."""
    keys: dict[int, list[int]] = {}
    for i, pt in enumerate(pts):
        keys.setdefault(id(pt.setup.cf), []).append(i)
    return [np.array(ix) for ix in keys.values()]


def _call(pts: list[_Point], idx: np.ndarray, grid: _Grid, transient: float, method: str, rtol: float,
          max_steps: int, stick: bool) -> np.ndarray:
    """The summary rows of the points ``idx`` (one compiled field) in one engine batch, costliest first, then
    the status (a law that cannot stick stopped near v = 0: ``ST_CANNOT_STICK``, as a single run names it,
    :func:`~granfric.simulation.engine_run.stopped_at_rest`), steps and time reached; no bounds on the state
    (module docstring)."""
    t_end = grid.t_end[idx]
    dts = np.array([pts[i].dt for i in idx])
    order = np.argsort(-(t_end / dts if method == "rk4" else t_end), kind="stable")
    idx, t_end, dts = idx[order], t_end[order], dts[order]
    ss = [pts[i].setup for i in idx]
    V = np.array([float(s.seg_V[0]) for s in ss])
    t_from = float(transient) * t_end
    br = driver.run_batch(
        ss[0].cf, np.array([s.par for s in ss]), np.array([s.y0 for s in ss]), np.array([s.phase0 for s in ss]),
        t_end, method, float(rtol), np.array([s.atol for s in ss]), ss[0].seg_t, V, t_from=t_from,
        t_mid=0.5 * (t_from + t_end), vtol=np.array([s.vtol for s in ss]), max_steps=int(max_steps),
        dt=dts if method == "rk4" else None, stick=stick)
    status = np.array([H.ST_CANNOT_STICK if stick and stopped_at_rest(ss[0].model, int(c), float(y[1]), v) else c
                       for c, y, v in zip(br.status, br.y_last, V)])
    rows = np.column_stack([br.summary, status, br.n_steps, br.t_last])
    out = np.empty_like(rows)
    out[order] = rows
    return out


def _run(pts: list[_Point], grid: _Grid, *, transient: float, method: str, rtol: float, max_steps: int,
         stick: bool, progress: bool, chunk: int | None) -> np.ndarray:
    """The summary rows of every point (``N_SUMMARY`` columns, then status, steps, time reached), chunk by chunk."""
    n = grid.n
    if chunk is None:
        chunk = n if not progress else max(1, -(-n // PROGRESS_CHUNKS))
    res = np.empty((n, B.N_SUMMARY + 3))
    pieces = [g[a:a + chunk] for g in _groups(pts) for a in range(0, g.size, chunk)]
    if progress:
        from tqdm import tqdm
        pieces = tqdm(pieces, total=len(pieces), unit="chunk", desc="simulate_batch")
    for idx in pieces:
        res[idx] = _call(pts, idx, grid, transient, method, rtol, max_steps, stick)
    return res


_R_STATUS, _R_STEPS, _R_T = B.N_SUMMARY, B.N_SUMMARY + 1, B.N_SUMMARY + 2


def _fixed_point(pt: _Point) -> tuple[float | None, float]:
    """``(sigma, v_noise)`` of the point: the largest real part of the eigenvalues of the compiled Jacobian of the
    sliding field at steady sliding (1/s; :func:`~granfric.simulation.engine_run.steady_rate`, without
    inertia of the quasi-static reduction) and the round-off velocity there, that of :func:`granfric.summarize`
    (:func:`~granfric.simulation.regime.velocity_noise`)."""
    s = pt.setup
    V = float(s.seg_V[0])
    sigma = steady_rate(s.model, s.p, V, s.inertia)
    return sigma, velocity_noise(s.p, V)


def _amplitudes(row: np.ndarray) -> tuple[float, float]:
    """``max v - min v`` of the early and the late half of the continuous solution (0 where a half is empty)."""
    return tuple(max(float(row[hi] - row[lo]), 0.0) if row[hi] >= row[lo] else 0.0
                 for lo, hi in ((B.S_XVMIN_E, B.S_XVMAX_E), (B.S_XVMIN_L, B.S_XVMAX_L)))  # type: ignore[return-value]


def _verdicts(res: np.ndarray, pts: list[_Point], grid: _Grid, transient: float, floor: float
              ) -> tuple[list, list]:
    """Regime and reason of every point: :func:`~granfric.simulation.regime.decide` on its window measurements.

    The fixed point's rate ``sigma`` is computed only for the points that need it (not failed,
    not at rest in the late half after moving in the window).
    """
    regimes, reasons = [], []
    for i in range(grid.n):
        row = res[i]
        status = int(row[_R_STATUS])
        if status != ST_OK:
            regimes.append("failed")
            reasons.append(f"the integration stopped: {_STATUS.get(status, status)} at t = {row[_R_T]:.6g} s")
            continue
        rest = bool(row[B.S_REST_LATE])
        window = (1.0 - float(transient)) * float(grid.t_end[i])
        moved = not (row[B.S_N_SLIP] == 0 and row[B.S_STUCK_TIME] >= (1.0 - _ALL_WINDOW) * window)
        sigma, noise = (None, 0.0) if rest and moved else _fixed_point(pts[i])
        early, late = _amplitudes(row)
        verdict = decide(Window(rest_late=rest, amp_early=early, amp_late=late, V=float(pts[i].p["V"]),
                                floor=floor, sigma=sigma, half=0.5 * window, v_noise=0.0 if rest else noise,
                                moved=moved))
        assert verdict.regime in REGIME_NAMES.values(), verdict.regime
        regimes.append(verdict.regime)
        reasons.append(verdict.reason)
    return regimes, reasons


def _summary(res: np.ndarray, pts: list[_Point], grid: _Grid, transient: float, method: str, rtol: float
             ) -> BatchSummary:
    """The summary rows as named arrays of the grid's shape, each point decided by the one rule."""
    shape = grid.shape
    floor = noise_floor(method, None if method == "rk4" else rtol)
    regimes, reasons = _verdicts(res, pts, grid, transient, floor)
    ok = res[:, _R_STATUS] == ST_OK
    k = np.array([pt.p["k"] for pt in pts])
    amps = np.array([_amplitudes(row) for row in res])
    window = (1.0 - float(transient)) * grid.t_end
    period = np.where(np.array(regimes) == "stick-slip", res[:, B.S_PERIOD_SLIP],
                      np.where(np.array(regimes) == "oscillating", res[:, B.S_PERIOD_VMAX], np.nan))
    col = {"spring_force_min": k * res[:, B.S_XSMIN], "spring_force_max": k * res[:, B.S_XSMAX],
           "v_max": np.maximum(res[:, B.S_XVMAX_E], res[:, B.S_XVMAX_L]),
           "stick_fraction": res[:, B.S_STUCK_TIME] / window,
           "z_min": np.where(np.isfinite(res[:, B.S_QMIN]), res[:, B.S_QMIN], np.nan),
           "z_max": np.where(np.isfinite(res[:, B.S_QMAX]), res[:, B.S_QMAX], np.nan),
           "amp_early": amps[:, 0], "amp_late": amps[:, 1]}
    col = {name: np.where(ok, x, np.nan).reshape(shape) for name, x in col.items()}
    return BatchSummary(
        regime=np.array(regimes).reshape(shape), reason=np.array(reasons).reshape(shape),
        period=np.where(ok, period, np.nan).reshape(shape),
        n_slips=np.where(ok, res[:, B.S_N_SLIP], _NO_COUNT).astype(int).reshape(shape),
        rest_late=(ok & (res[:, B.S_REST_LATE] == 1.0)).reshape(shape),
        status=np.array([_STATUS.get(int(c), str(int(c))) for c in res[:, _R_STATUS]]).reshape(shape),
        n_steps=res[:, _R_STEPS].astype(np.int64).reshape(shape),
        dt=np.array([pt.dt for pt in pts]).reshape(shape),
        method=np.full(shape, method),
        inputs={nm: grid.values[nm].reshape(shape) for nm in grid.names},
        t_end=grid.t_end.reshape(shape),
        **col)


def simulate_batch(params: ModelParams, t_end, *, dt=None, start: str = "rest", dz=0.0,
                   inertia: bool | None = None, stick: bool = True, transient: float = 0.5,
                   max_steps: int = 100_000_000, progress: bool = False, chunk: int | None = None,
                   check_stability: bool = True, method: str = "rk4", rtol: float = 1e-8,
                   fallback: str | None = "dp8", **overrides) -> BatchSummary:
    """Summaries of many parameter points, integrated at once on the compiled engine (numba, parallel).

    Each point is the run of :func:`granfric.simulate` with ``method`` on the engine (constant
    drive), measured on the fly on the window of :func:`granfric.summarize` and
    classified by the same rule (:func:`granfric.simulation.regime.decide`).

    Parameters
    ----------
    params : ModelParams
        Base parameters of any model (``granfric.preset("dry")``, ``load_model(name).values(...)``).
    t_end : float or array_like
        Duration per point (s), broadcast with the overrides.
    dt : float or array_like, optional
        RK4 step per point; default :func:`~granfric.simulation.engine_run.rk4_step`'s rule, as
        :func:`granfric.simulate` takes it (:func:`default_rk4_step`).
    start : {"rest", "fixed_point"}
        Initial state: at rest, the spring relaxed (:func:`~granfric.simulation.engine_run.rest_state`;
        the paper's model compacted and unstretched, (0, 0, 0)), or steady sliding (Eq. 8) with the
        first state variable (the paper's z) shifted by ``dz`` (fig:f5/fig:f7 captions use dz = -epsilon).
    dz : float or array_like
        Perturbation of the first state variable for ``start="fixed_point"``, broadcast.
    inertia : bool, optional
        None: per point ``m > 0``.  False: quasi-static everywhere.
    stick, transient, max_steps
        As in :func:`granfric.simulate` / :func:`granfric.summarize`; max_steps is per point.
    progress : bool
        Show a tqdm progress bar over chunks of points.
    chunk : int, optional
        Points per parallel call (default: all at once, or ~50 chunks with progress).
    check_stability : bool
        With a given ``dt``: refuse a step outside the RK4 stability region of the point's spectrum
        (:func:`~granfric.simulation.engine_run.rk4_step`: a :class:`ParameterError` naming the point).
    method : {"rk4", "dp8", "rodas4", "radau5"}
        The fixed-step RK4 (``dt``), or a compiled adaptive method at ``rtol`` (``atol`` of
        :func:`~granfric.simulation.engine_run.default_atol` per point, as :func:`granfric.simulate`).
    rtol : float
        Relative tolerance of the adaptive methods, ``1e-15 <= rtol < 1``.
    fallback : {"dp8", "rodas4", "radau5"} or None
        With ``method="rk4"``: the adaptive method, at ``rtol``, that runs again each point whose RK4 run
        chattered or became non-finite (:data:`RK4_FALLBACK_STOPS`; its ``method`` and ``reason`` say so, and a
        :class:`BatchFallbackWarning` counts them); None leaves those points failed.
    **overrides : array_like
        Parameter arrays (any parameter of the model), broadcast
        together, e.g. ``simulate_batch(p, 20.0, k=K, V=VV)`` with ``K, VV = np.meshgrid(...)``.

    Returns
    -------
    BatchSummary
        Arrays shaped like the broadcast inputs, also readable as ``out["regime"]``.

    Raises
    ------
    ParameterError
        Unknown parameter, start, method or fallback, transient outside [0, 1), rtol out of range, t_end or dt not
        finite and > 0, inertia=True with m = 0, a perturbed fixed point outside the model's range,
        stick=False with inertia=False.
    """
    _check_options(params, overrides, start, transient, method, rtol)
    if fallback is not None and fallback not in BATCH_METHODS[1:]:
        raise ParameterError(f"fallback = {fallback!r}; one of {', '.join(BATCH_METHODS[1:])} or None")
    grid = _grid(t_end, dz, dt, overrides)
    opts: dict[str, Any] = dict(start=start, stick=bool(stick), inertia=inertia, check_stability=check_stability,
                rtol=float(rtol), transient=transient, max_steps=max_steps, progress=progress, chunk=chunk)
    out = _batch(params, grid, method=method, **opts)
    if method != "rk4" or fallback is None:
        return out
    failed = np.flatnonzero(np.isin(out.status.ravel(), [_STATUS[c] for c in RK4_FALLBACK_STOPS]))
    if failed.size == 0:
        return out
    again = _batch(params, _sub_grid(grid, failed), method=fallback, **opts)
    why = [f"RK4 at dt = {dt_i:.3g} s stopped ({st}); run again by {fallback} at rtol {rtol:g}: {r}"
           for dt_i, st, r in zip(out.dt.ravel()[failed], out.status.ravel()[failed], again.reason)]
    again = replace(again, reason=np.array(why))
    warnings.warn(f"{failed.size} of {grid.n} points failed with RK4 (chattering or a non-finite state) and were "
                  f"run again by {fallback} at rtol {rtol:g} (their method and reason say so)", BatchFallbackWarning,
                  stacklevel=2)
    return _merged(grid, [(np.arange(grid.n), out), (failed, again)])


def _batch(params: ModelParams, grid: _Grid, *, method: str, start: str, stick: bool, inertia, check_stability: bool,
           rtol: float, transient: float, max_steps: int, progress: bool, chunk: int | None) -> BatchSummary:
    """The summary of every point of ``grid`` run by ``method`` (one compiled parallel call per model field)."""
    pts = _points(params, grid, start=start, stick=stick, inertia=inertia, check_stability=check_stability,
                  method=method, rtol=rtol)
    res = _run(pts, grid, transient=transient, method=method, rtol=rtol, max_steps=max_steps, stick=stick,
               progress=progress, chunk=chunk)
    return _summary(res, pts, grid, transient, method, rtol)
