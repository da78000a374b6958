"""Many parameter points of one model in one compiled call, in parallel over the points: a summary per point.

:func:`run_batch` runs, for every point ``i`` (``numba.prange``), the hybrid
driver :func:`~granfric.simulation.engine.hybrid.run_hybrid` with the point's
packed parameters, start state and phase, duration, tolerances, drive and
state bounds, exactly as one run of
:func:`granfric.simulation.engine.driver.run` would (the same steps, events, located
extrema and samples).  No trajectory is kept: every sample (every accepted step and
every event) is folded into the driver's accumulator (``A_*`` of
:mod:`~granfric.simulation.engine.hybrid`), the events go to a buffer of the
point's own, and both are reduced to one row of the summary matrix (columns
``S_*``) over the point's window ``[t_from, t_last]``, split at ``t_mid``:

samples only
    ``S_VMIN_E``, ``S_VMAX_E``, ``S_N_E``: min, max of v and the number of
    samples in ``[t_from, t_mid]``; ``S_VMIN_L``, ``S_VMAX_L``, ``S_N_L`` the
    same for ``t >= t_mid``;
samples and located extrema after ``t_from``
    ``S_VMIN``, ``S_VMAX``, ``S_SMIN``, ``S_SMAX``: the ranges of v and s;
events
    ``S_REST_LATE``: 1 when a stick, slip or hold event lies at or after
    ``t_mid`` or a late sample is at rest; ``S_STUCK_TIME``: time at rest in
    the window (from the stick and slip events, as
    :func:`granfric.simulation.model_summary.stuck_time`); ``S_N_STICK``,
    ``S_N_SLIP``, ``S_N_SECTION``: stick, slip events and upward section
    crossings after ``t_from``;
period
    ``S_PERIOD``, ``S_PERIOD_SPREAD``, ``S_PERIOD_LAST``, ``S_N_PERIODS``:
    mean, largest minus smallest and last interval between successive marks
    after ``t_from``, and their number; the marks are the slip events when
    there are two or more (``S_PERIOD_FROM`` = :data:`P_SLIP`), else the
    section crossings (:data:`P_SECTION`, with a section), else the located
    maxima of v (:data:`P_V_MAX`); NaN and :data:`P_NONE` with fewer than two;
the run
    ``S_T_LAST``: time of the last sample; ``S_N_SAMPLES``;
the continuous solution (as the window of :func:`granfric.simulate_batch`)
    ``S_XVMIN_E``, ``S_XVMAX_E``, ``S_XVMIN_L``, ``S_XVMAX_L``: the v range of
    each half over the samples, the states at the located extrema (of every
    column) and the states at ``t_from`` and ``t_mid`` (a sub-step of the
    phase's stepper from the start of the piece holding them, as a sample of a
    grid); ``S_XSMIN``, ``S_XSMAX``: the range of s over the same states after
    ``t_from``; ``S_QMIN``, ``S_QMAX``: that of the first state variable
    (column 2; ``inf``, ``-inf`` where the model has none); ``S_PERIOD_SLIP``:
    the mean interval between the slips after ``t_from`` (between the sticks
    with fewer than two slips), ``S_PERIOD_SEC``: between the section crossings,
    ``S_PERIOD_VMAX``: between the located maxima of v, each NaN with fewer
    than two.

A section ``v = sec_v`` (``sec_on``) only counts its upward crossings after
``sec_t0``: a batch run never ends at one.  A point whose event buffer fills
stops with status ``ST_EVBUF`` (the Python side runs it again with a larger
buffer); a point that fails (``ST_MAXSTEPS``, ...) stops with its status and
does not touch the others.

The threads should take the points one at a time (the caller sets
``numba.set_parallel_chunksize(POINTS_PER_CHUNK)`` around the call, as
:func:`granfric.simulation.engine.driver.run_batch` does; set inside, it would
keep the function from numba's disk cache): a point's cost is not known before
its run.  The threads run the points at the same time and never wait for each
other: measured (numba 0.68, the ``omp`` threading layer, 2 cores, 8 identical
points of ``benchmarks/bench_engine_batch.py``'s model, 40 s), each point's
thread CPU time (``CLOCK_THREAD_CPUTIME_ID``) is 18.5-19 ms on 1 thread and on
2 (in one of three runs two points took 32 and 35 ms on 2 threads), each
thread takes half of the points, and the call's CPU time is the same on 1 and
2 threads (0.159 s, 0.153 s): no lock, no serialised point.  The wall time
halves only on cores of their own: at load average 1.2 the call took 0.152 s
on 1 thread and 0.080 s on 2 (a prange loop of plain arithmetic 1.95x in the
same run); at load 1.9 each point's wall time doubled on 2 threads (19 to 37
ms) at the same CPU time, as did the plain loop's (40 to 40-100 ms): the other
processes' share of the cores.  The benchmark prints the speed-up on free
cores from the CPU time per thread (those measurements were taken with the
steppers called per step; the point's steps are several times cheaper now,
the threads share them as before).  A point's time is that of its steps: the
fixed RK4 steps of a point go to the model's own loops (the sliding steps to
``slide_run``, :func:`~granfric.simulation.engine.hybrid._fused_slide_steps`;
those at rest of a model whose field at rest is affine to ``rest_run``,
:func:`~granfric.simulation.engine.hybrid._fused_rest_steps`), the steppers'
steps to the bit, without a call per step.  Measured (one thread, CPU time,
best of 7, the engine and the paper's RK4 batch in turn, 8 points of
``dry_fit`` from rest, at load average 3.5): in a stick-slip point (V = 100
um/s, k = 100 N/m, 40 s, 92 % of the steps stuck) a step takes 11.1 ns, the
paper's 27.9 ns; in a sliding point (V = 400 um/s, k = 400 N/m, 20 s, 2 %
stuck) 32.1 ns, the paper's 47.7 ns (with the steppers called per step, at
load 1: 39.1 ns and 17.3 ns, 83 ns and 43 ns).  The benchmark's 20 x 20 grid:
CPU time paper / engine 2.55 (0.53 with the steppers called per step).
Compiled once for every model (the
model's functions and the steppers are first-class arguments, as in the
hybrid driver), and cached on disk.  A summary reads the located extrema of v and s (codes ``X_V_*``,
``X_S_*``) and passes over those of the state variables.

The compiled batch contains the driver's code (numba links it in), but numba's disk cache of it is keyed by
this file only: a change of :mod:`~granfric.simulation.engine.hybrid` must come with a change of this file,
or the cache serves the batch with the old driver (last: the accumulator's range of the first state variable and
its states at the window's bounds, sub-steps of the phase's stepper, :func:`~granfric.simulation.engine.hybrid._edges`).
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit, prange, types

from granfric.simulation.codes import EV_HOLD, EV_SLIP, EV_STICK, HOLD, STUCK
from granfric.simulation.engine import hybrid as H
from granfric.simulation.engine.affine import REST_RUN
from granfric.simulation.engine.rk4 import SLIDE_RUN
from granfric.simulation.engine.signatures import (
    FIELD,
    IVEC,
    JACOBIAN,
    JUMP,
    MAT,
    N_COUNTS,
    SCALAR,
    STEP,
    VEC,
    on_first_use,
)

__all__ = [
    "N_SUMMARY", "POINTS_PER_CHUNK", "P_NONE", "P_SECTION", "P_SLIP", "P_V_MAX", "SECTION_COUNT_ONLY", "S_N_E",
    "S_N_L", "S_N_PERIODS",
    "S_N_SAMPLES", "S_N_SECTION", "S_N_SLIP", "S_N_STICK", "S_PERIOD", "S_PERIOD_FROM", "S_PERIOD_LAST",
    "S_PERIOD_SEC", "S_PERIOD_SLIP", "S_PERIOD_SPREAD", "S_PERIOD_VMAX", "S_QMAX", "S_QMIN", "S_REST_LATE",
    "S_SMAX", "S_SMIN", "S_STUCK_TIME", "S_T_FROM", "S_T_LAST", "S_T_MID", "S_VMAX", "S_VMAX_E", "S_VMAX_L",
    "S_VMIN", "S_VMIN_E", "S_VMIN_L", "S_XSMAX", "S_XSMIN", "S_XVMAX_E", "S_XVMAX_L", "S_XVMIN_E", "S_XVMIN_L",
    "run_batch",
]

#: columns of the summary matrix (module docstring)
S_T_FROM, S_T_MID, S_VMIN_E, S_VMAX_E, S_N_E, S_VMIN_L, S_VMAX_L, S_N_L = 0, 1, 2, 3, 4, 5, 6, 7
S_VMIN, S_VMAX, S_SMIN, S_SMAX, S_REST_LATE, S_STUCK_TIME, S_N_STICK, S_N_SLIP = 8, 9, 10, 11, 12, 13, 14, 15
S_N_SECTION, S_PERIOD, S_PERIOD_SPREAD, S_PERIOD_LAST, S_N_PERIODS, S_PERIOD_FROM = 16, 17, 18, 19, 20, 21
S_T_LAST, S_N_SAMPLES = 22, 23
S_XVMIN_E, S_XVMAX_E, S_XVMIN_L, S_XVMAX_L, S_XSMIN, S_XSMAX, S_QMIN, S_QMAX = 24, 25, 26, 27, 28, 29, 30, 31
S_PERIOD_SLIP, S_PERIOD_SEC, S_PERIOD_VMAX = 32, 33, 34
N_SUMMARY = 35
#: what the period's marks are (``S_PERIOD_FROM``)
P_NONE, P_SLIP, P_SECTION, P_V_MAX = 0, 1, 2, 3
#: points a thread takes at a time: the points' costs differ by orders of magnitude (steady sliding against
#: stick-slip), so the threads take them one by one instead of in equal contiguous blocks (numba's default)
POINTS_PER_CHUNK = 1
#: the section count of run_hybrid that a batch run never reaches: crossings are counted, the run goes on
SECTION_COUNT_ONLY = 1 << 62


@njit(cache=True, error_model="numpy")
def _new_acc(n, t_from, t_mid):
    """An accumulator for a state of size ``n`` with the window ``[t_from, t_mid, ...]``: empty ranges, no counts."""
    acc = np.zeros(H.N_ACC + n)
    acc[H.A_T_FROM], acc[H.A_T_MID] = t_from, t_mid
    for j in (H.A_VMIN_E, H.A_VMIN_L, H.A_VMIN, H.A_SMIN, H.A_QMIN, H.A_XVMIN_E, H.A_XVMIN_L, H.A_XSMIN):
        acc[j] = np.inf
    for j in (H.A_VMAX_E, H.A_VMAX_L, H.A_VMAX, H.A_SMAX, H.A_QMAX, H.A_XVMAX_E, H.A_XVMAX_L, H.A_XSMAX):
        acc[j] = -np.inf
    return acc


@njit(cache=True, error_model="numpy")
def _stuck_time(ev_t, ev_k, ne, stuck0, t0, t1):
    """Time at rest inside ``[t0, t1]`` from the stick and slip events (as ``model_summary.stuck_time``)."""
    total = 0.0
    since = t0 if stuck0 else math.nan
    for e in range(ne):
        kind = ev_k[e]
        if kind == EV_STICK:
            since = ev_t[e]
        elif EV_SLIP <= kind <= EV_HOLD and not math.isnan(since):
            total += max(0.0, min(ev_t[e], t1) - max(since, t0))
            since = math.nan
    if not math.isnan(since):
        total += max(0.0, t1 - max(since, t0))
    return total


@njit(cache=True, error_model="numpy")
def _period(ev_t, ev_k, ev_r, ne, t_from, kind, code, row):
    """Mean, spread and last interval of the marks of event ``kind`` (extremum code ``code``, or -1) after
    ``t_from`` into ``row``; False with fewer than two marks."""
    prev, first, n_marks = math.nan, math.nan, 0
    dmin, dmax, dlast = np.inf, -np.inf, math.nan
    for e in range(ne):
        if ev_k[e] != kind or ev_t[e] < t_from or (code >= 0 and int(ev_r[e]) != code):
            continue
        if n_marks == 0:
            first = ev_t[e]
        else:
            dlast = ev_t[e] - prev
            dmin, dmax = min(dmin, dlast), max(dmax, dlast)
        prev = ev_t[e]
        n_marks += 1
    if n_marks < 2:
        return False
    row[S_PERIOD] = (prev - first) / (n_marks - 1)
    row[S_PERIOD_SPREAD] = dmax - dmin
    row[S_PERIOD_LAST] = dlast
    row[S_N_PERIODS] = n_marks - 1
    return True


@njit(cache=True, error_model="numpy")
def _mean_interval(ev_t, ev_k, ev_r, ne, t_from, kind, code):
    """Mean interval between successive events of ``kind`` (extremum code ``code``, or -1) after ``t_from``; NaN
    with fewer than two."""
    first, last, n_marks = math.nan, math.nan, 0
    for e in range(ne):
        if ev_k[e] == kind and ev_t[e] >= t_from and (code < 0 or int(ev_r[e]) == code):
            if n_marks == 0:
                first = ev_t[e]
            last = ev_t[e]
            n_marks += 1
    return (last - first) / (n_marks - 1) if n_marks >= 2 else math.nan


@njit(cache=True, error_model="numpy")
def _continuous(acc, ev_t, ev_k, ev_y, ev_r, ne, row):
    """The columns of the continuous solution over the window (module docstring): the v range of each half and
    the ranges of s and of the first state variable (``S_XV*``, ``S_XS*``, ``S_Q*``) from the samples, the states at
    the window's bounds and at the located extrema; the periods ``S_PERIOD_SLIP``, ``S_PERIOD_SEC``,
    ``S_PERIOD_VMAX``."""
    t_from, t_mid = acc[H.A_T_FROM], acc[H.A_T_MID]
    ve0, ve1 = min(acc[H.A_VMIN_E], acc[H.A_XVMIN_E]), max(acc[H.A_VMAX_E], acc[H.A_XVMAX_E])
    vl0, vl1 = min(acc[H.A_VMIN_L], acc[H.A_XVMIN_L]), max(acc[H.A_VMAX_L], acc[H.A_XVMAX_L])
    s0, s1 = min(row[S_SMIN], acc[H.A_XSMIN]), max(row[S_SMAX], acc[H.A_XSMAX])
    q0, q1 = acc[H.A_QMIN], acc[H.A_QMAX]
    for e in range(ne):
        te = ev_t[e]
        if ev_k[e] != H.EV_EXTREMUM or te < t_from:
            continue
        x = ev_y[e, 1]
        if te <= t_mid:
            ve0, ve1 = min(ve0, x), max(ve1, x)
        if te >= t_mid:
            vl0, vl1 = min(vl0, x), max(vl1, x)
        s0, s1 = min(s0, ev_y[e, 0]), max(s1, ev_y[e, 0])
        if ev_y.shape[1] > 2:
            q0, q1 = min(q0, ev_y[e, 2]), max(q1, ev_y[e, 2])
    row[S_XVMIN_E], row[S_XVMAX_E], row[S_XVMIN_L], row[S_XVMAX_L] = ve0, ve1, vl0, vl1
    row[S_XSMIN], row[S_XSMAX], row[S_QMIN], row[S_QMAX] = s0, s1, q0, q1
    row[S_PERIOD_SLIP] = _mean_interval(ev_t, ev_k, ev_r, ne, t_from, EV_SLIP, -1)
    if math.isnan(row[S_PERIOD_SLIP]):
        row[S_PERIOD_SLIP] = _mean_interval(ev_t, ev_k, ev_r, ne, t_from, EV_STICK, -1)
    row[S_PERIOD_SEC] = _mean_interval(ev_t, ev_k, ev_r, ne, t_from, H.EV_SECTION, -1)
    row[S_PERIOD_VMAX] = _mean_interval(ev_t, ev_k, ev_r, ne, t_from, H.EV_EXTREMUM, H.X_V_MAX)


@njit(cache=True, error_model="numpy")
def _summarise(acc, ev_t, ev_k, ev_y, ev_r, ne, stuck0, can_stick, row):
    """The summary row (columns ``S_*``) of one run from its accumulator and its ``ne`` events."""
    t_from, t_mid, t_last = acc[H.A_T_FROM], acc[H.A_T_MID], acc[H.A_T_LAST]
    row[S_T_FROM], row[S_T_MID], row[S_T_LAST], row[S_N_SAMPLES] = t_from, t_mid, t_last, acc[H.A_N]
    row[S_VMIN_E], row[S_VMAX_E], row[S_N_E] = acc[H.A_VMIN_E], acc[H.A_VMAX_E], acc[H.A_N_E]
    row[S_VMIN_L], row[S_VMAX_L], row[S_N_L] = acc[H.A_VMIN_L], acc[H.A_VMAX_L], acc[H.A_N_L]
    row[S_VMIN], row[S_VMAX], row[S_SMIN], row[S_SMAX] = acc[H.A_VMIN], acc[H.A_VMAX], acc[H.A_SMIN], acc[H.A_SMAX]
    rest_late = acc[H.A_STUCK_L] > 0 or (can_stick and acc[H.A_HOLD_L] > 0)
    n_stick = n_slip = n_sec = 0
    for e in range(ne):
        kind, te = ev_k[e], ev_t[e]
        if kind <= EV_HOLD and te >= t_mid:
            rest_late = True
        if te < t_from:
            continue
        if kind == EV_STICK:
            n_stick += 1
        elif kind == EV_SLIP:
            n_slip += 1
        elif kind == H.EV_SECTION:
            n_sec += 1
        elif kind == H.EV_EXTREMUM:
            code = int(ev_r[e])
            if code == H.X_V_MAX or code == H.X_V_MIN:
                row[S_VMIN], row[S_VMAX] = min(row[S_VMIN], ev_y[e, 1]), max(row[S_VMAX], ev_y[e, 1])
            elif code == H.X_S_MAX or code == H.X_S_MIN:
                row[S_SMIN], row[S_SMAX] = min(row[S_SMIN], ev_y[e, 0]), max(row[S_SMAX], ev_y[e, 0])
    row[S_REST_LATE] = 1.0 if rest_late else 0.0
    row[S_N_STICK], row[S_N_SLIP], row[S_N_SECTION] = n_stick, n_slip, n_sec
    row[S_STUCK_TIME] = _stuck_time(ev_t, ev_k, ne, stuck0, t_from, t_last)
    row[S_PERIOD] = row[S_PERIOD_SPREAD] = row[S_PERIOD_LAST] = math.nan
    row[S_N_PERIODS], row[S_PERIOD_FROM] = 0.0, P_NONE
    if _period(ev_t, ev_k, ev_r, ne, t_from, EV_SLIP, -1, row):
        row[S_PERIOD_FROM] = P_SLIP
    elif _period(ev_t, ev_k, ev_r, ne, t_from, H.EV_SECTION, -1, row):
        row[S_PERIOD_FROM] = P_SECTION
    elif _period(ev_t, ev_k, ev_r, ne, t_from, H.EV_EXTREMUM, H.X_V_MAX, row):
        row[S_PERIOD_FROM] = P_V_MAX
    _continuous(acc, ev_t, ev_k, ev_y, ev_r, ne, row)


_SIG = types.void(STEP, STEP, types.int64, FIELD, JACOBIAN, FIELD, JACOBIAN, SCALAR, JUMP, REST_RUN, SLIDE_RUN,
                  types.int64, MAT, MAT,
                  IVEC, VEC, VEC, VEC, types.float64, MAT, types.float64, VEC, VEC, MAT, VEC, VEC, types.int64, MAT,
                  MAT,
                  VEC, types.boolean, VEC, types.int64, MAT, MAT, types.int64[:, ::1], types.int64[:, ::1], VEC)


@on_first_use(_SIG, H.run_hybrid)
@njit(cache=True, error_model="numpy", parallel=True)
def run_batch(step, rest_step, order, slide, slide_jac, rest, rest_jac, release, jump, rest_run, slide_run, mode,
              pars, y0s, phase0s, t_ends, t_froms, t_mids, rtol, atols, h_max, dts, seg_t, seg_Vs, hold_froms, vtols,
              max_steps, los, his, sec_vs, sec_on, sec_t0s, ev_cap, summary, y_last, infos, counts, t_last):
    """Run every point ``i`` (row ``i`` of each per-point argument) by the hybrid driver; its summary row out.

    Parameters
    ----------
    step, rest_step, order, slide, slide_jac, rest, rest_jac, release, jump, rest_run, slide_run
        As for :func:`~granfric.simulation.engine.hybrid.run_hybrid`, shared by all points.
    mode : int
        The driver's ``stick_mode`` (``CAN_STICK``, ``CANNOT_STICK``, ``NO_EVENTS``, plus ``PROJECT_V`` for a
        quasi-static reduction kept on its force balance), shared by all points.
    pars, y0s, phase0s, t_ends : ndarray
        Per point: packed parameters ``(P, n_par)``, start states ``(P, n)``, start phases, durations (s).
    t_froms, t_mids : ndarray
        Per point: the summary window's start and split (s), ``t_from <= t_mid``.
    rtol, atols, h_max : float, ndarray (P, n), float
        Tolerances (atol per point and component) and the largest step (s).
    dts : ndarray
        Per point: the fixed step (s) of a method without error control, 0 for the step-size control.
    seg_t, seg_Vs, hold_froms : ndarray
        Drive segments: start times (shared, first 0) and velocities per point ``(P, n_seg)``; hold times.
    vtols, max_steps, los, his : ndarray, int, ndarray (P, n), ndarray (P, n)
        Per point: the velocity tolerance of a stick at a step's end, the step budget, the state bounds.
    sec_vs, sec_on, sec_t0s : ndarray, bool, ndarray
        Section levels (m/s) and start times (s) per point; crossings counted when ``sec_on``.
    ev_cap : int
        Capacity of each point's event buffer.
    summary, y_last, infos, counts, t_last : ndarray
        Out, per point: the summary ``(P, N_SUMMARY)`` (columns ``S_*``), the last sample's state ``(P, n)``,
        the driver's ``info`` ``(P, N_INFO)`` and evaluation counts ``(P, N_COUNTS)``, the time reached.
    """
    n_points, n = y0s.shape
    sec_n = SECTION_COUNT_ONLY if sec_on else 0
    can_stick = mode % H.PROJECT_V == H.CAN_STICK
    for i in prange(n_points):
        ev_t, ev_k, ev_y, ev_r = np.empty(ev_cap), np.empty(ev_cap, dtype=np.int64), np.empty((ev_cap, n)), \
            np.empty(ev_cap)
        acc = _new_acc(n, t_froms[i], t_mids[i])
        info = np.zeros(H.N_INFO, dtype=np.int64)
        cnt = np.zeros(N_COUNTS, dtype=np.int64)
        t_last[i] = H.run_hybrid(step, rest_step, order, slide, slide_jac, rest, rest_jac, release, jump, rest_run,
                                 slide_run, mode, pars[i].copy(), y0s[i].copy(), phase0s[i], t_ends[i], rtol,
                                 atols[i].copy(), h_max, dts[i], seg_t, seg_Vs[i].copy(), hold_froms[i], np.empty(0),
                                 vtols[i], max_steps, los[i].copy(), his[i].copy(), sec_vs[i], sec_n, sec_t0s[i],
                                 np.empty(0), np.empty((0, n)), np.empty(0, dtype=np.int64), ev_t, ev_k, ev_y, ev_r,
                                 cnt, info, acc)
        stuck0 = phase0s[i] == STUCK or (phase0s[i] == HOLD and can_stick)
        _summarise(acc, ev_t, ev_k, ev_y, ev_r, info[H.I_EVENTS], stuck0, can_stick, summary[i])
        y_last[i, :] = acc[H.N_ACC:]
        infos[i, :] = info
        counts[i, :] = cnt
