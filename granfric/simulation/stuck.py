"""The stuck and held phases of the adaptive driver, in closed form.

Stuck: v = 0, ``ds/dt = V``, ``dz/dt = -(z - A k s)/eta`` (Eq. 3 at v = 0, Eq. 7
iff A != 0), solved exactly by the kernels' ``stuck_state``; the release is
the first time ``k s > F(z, 0)`` (Eq. 2 at v = 0), located by ``release_time``.
Held (fig:frelax caption): the same with V = 0 and no release.
"""
from __future__ import annotations

import math

import numpy as np

from granfric.simulation.codes import HOLD, SLIDE
from granfric.simulation.contract import Problem, Transition
from granfric.simulation.recorder import Recorder
from granfric.simulation.runstate import RunState

__all__ = ["STUCK_SAMPLES", "rest"]

#: without requested output times, a phase at rest is sampled every ``t_end / STUCK_SAMPLES``
STUCK_SAMPLES = 2000
#: ``release_time`` returns this when there is no release before the bound
_NO_RELEASE = -1.0


def _release(problem: Problem, run: RunState, rec: Recorder) -> None:
    """The slider slips at ``run.t``: record the transition with its residual ``k s - F(z, 0)``."""
    K, par, y = problem.kernels, problem.par, run.y
    run.phase = SLIDE
    if problem.quasistatic:
        y[1] = max(float(K.v_qs(par, y[0], y[2])), 0.0)
    run.transitions.append(Transition(run.t, "slip", float(K.g_static(par, y[0], y[2]))))
    rec.point(run.t, y.copy(), False)


def _sample(rec: Recorder, t0: float, t1: float, state_at, spacing: float) -> None:
    """Every-step output of a phase at rest on ``(t0, t1)``: interior samples at most ``spacing`` (s) apart."""
    n = int(math.ceil((t1 - t0) / spacing))
    for j in range(1, n):
        tq = t0 + (t1 - t0) * j / n
        rec.point(tq, state_at(tq), True)


def rest(problem: Problem, run: RunState, rec: Recorder, V: float, t_bound: float) -> None:
    """Advance a stuck or held phase from ``run.t`` to the release or to ``t_bound``.

    Parameters
    ----------
    problem : Problem
    run : RunState
        In the ``STUCK`` or ``HOLD`` phase; updated.
    rec : Recorder
    V : float
        Drive velocity (m/s; 0 while held).
    t_bound : float
        Next drive boundary (s).
    """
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
