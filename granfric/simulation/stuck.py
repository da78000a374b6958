"""The stuck and held phases of the adaptive driver.

Stuck: v = 0, ``ds/dt = V``, ``dq/dt = G(0, q, s)``, until the release, the
first time ``g = k s - F(0, q) > 0`` (Eq. 2 at v = 0).  Held (fig:frelax
caption): the same with V = 0 and no release.

the paper's kernels (``problem.kernels``)
    in closed form: ``dz/dt = -(z - A k s)/eta`` (Eq. 3 at v = 0, Eq. 7 iff
    A != 0) solved exactly by the kernels' ``stuck_state``, the release located
    by ``release_time``.
any model (``problem.compiled``)
    by the run's scipy solver on the field at rest
    (:class:`~granfric.simulation.sliding.RestField`), the release ``g = 0``
    its event, located on the dense output like a stick, and the extrema of
    every column located as in a sliding phase.  So also where that field is
    affine (``lzh``): this route is the independent second integrator of the
    compiled engine, which takes its affine rest phases by their exact flow
    (:mod:`granfric.simulation.engine.affine`); an error of that flow cannot
    hide in both.
"""
from __future__ import annotations

import math

import numpy as np

from granfric.simulation.codes import HOLD, SLIDE, ST_OK
from granfric.simulation.contract import Problem, Transition
from granfric.simulation.recorder import Recorder
from granfric.simulation.runstate import RunState
from granfric.simulation.sliding import RestField, SolverSetup, advance

__all__ = ["STUCK_SAMPLES", "rest"]

#: without requested output times, a phase at rest is sampled every ``t_end / STUCK_SAMPLES``
STUCK_SAMPLES = 2000
#: ``release_time`` returns this when there is no release before the bound
_NO_RELEASE = -1.0


def _release(problem: Problem, run: RunState, rec: Recorder) -> None:
    """The slider slips at ``run.t``: record the transition with its residual ``k s - F(0, q)``."""
    K, par, y = problem.kernels, problem.par, run.y
    run.phase = SLIDE
    if problem.compiled is not None:
        g = float(problem.compiled.release(y, par))
    else:
        if problem.quasistatic:
            y[1] = max(float(K.v_qs(par, y[0], y[2])), 0.0)
        g = float(K.g_static(par, y[0], y[2]))
    run.transitions.append(Transition(run.t, "slip", g))
    rec.point(run.t, y.copy(), False)


def _sample(rec: Recorder, t0: float, t1: float, state_at, spacing: float) -> None:
    """Every-step output of a phase at rest on ``(t0, t1)``: interior samples at most ``spacing`` (s) apart."""
    n = int(math.ceil((t1 - t0) / spacing))
    for j in range(1, n):
        tq = t0 + (t1 - t0) * j / n
        rec.point(tq, state_at(tq), True)


def rest(problem: Problem, setup: SolverSetup, run: RunState, rec: Recorder, V: float, t_bound: float) -> None:
    """Advance a stuck or held phase from ``run.t`` to the release or to ``t_bound``.

    Parameters
    ----------
    problem : Problem
    setup : SolverSetup
        The run's solver (any model's phases at rest).
    run : RunState
        In the ``STUCK`` or ``HOLD`` phase; updated.
    rec : Recorder
    V : float
        Drive velocity (m/s; 0 while held).
    t_bound : float
        Next drive boundary (s).
    """
    if problem.compiled is not None:
        event = advance(problem, setup, RestField(problem, V, run, held=run.phase == HOLD), run, rec, t_bound)
        if event is not None and run.status == ST_OK:
            run.t, run.y = event[0], event[1]
            _release(problem, run, rec)
        return
    _rest_closed_form(problem, run, rec, V, t_bound)


def _rest_closed_form(problem: Problem, run: RunState, rec: Recorder, V: float, t_bound: float) -> None:
    """:func:`rest` on the paper's kernels: the closed-form phase at rest (module docstring)."""
    K, par, coupled = problem.kernels, problem.par, problem.coupled
    s0, z0, t0 = run.y[0], run.y[2], run.t
    T = t_bound - t0
    tr = _NO_RELEASE if run.phase == HOLD else float(K.release_time(par, coupled, V, s0, z0, T))
    released = tr >= 0
    t1 = t0 + (tr if released else T)

    def state_at(tq, s0=s0, z0=z0, t0=t0):
        """``(s, 0, z)`` at time ``tq`` of the phase, in closed form."""
        sq, zq = K.stuck_state(par, coupled, V, s0, z0, float(tq) - t0)
        return np.array([sq, 0.0, zq])

    rec.upto(t1, state_at, stuck=True, include_end=not released)
    if rec.every_step:
        _sample(rec, t0, t1, state_at, problem.t_end / STUCK_SAMPLES)
    run.y, run.t = state_at(t1), t1
    if released:
        _release(problem, run, rec)
    elif not (run.t >= t_bound and t_bound < problem.t_end and not run.held):
        # the end of the phase, unless it is an inner drive boundary (the run goes on from there)
        rec.point(run.t, run.y.copy(), True)
