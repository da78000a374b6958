"""The stuck and held phases of the adaptive driver.

Stuck: v = 0, ``ds/dt = V``, ``dq/dt = G(0, q, s)``, until the release, the
first time ``g = k s - F(0, q) > 0`` (Eq. 2 at v = 0).  Held (fig:frelax
caption): the same with V = 0 and no release.  Three ways (:func:`rest_route`,
recorded as ``stats["rest_phase"]``):

``"closed form"``: the paper's kernels (``problem.kernels``)
    ``dz/dt = -(z - A k s)/eta`` (Eq. 3 at v = 0, Eq. 7 iff A != 0) solved
    exactly by the kernels' ``stuck_state``, the release located by
    ``release_time``.
``"exact flow"``: any model whose field at rest is affine (``problem.compiled.rest_affine``; ``lzh``)
    the exact flow of that field (:class:`~granfric.simulation.exact_rest.ExactRest`:
    the state at any time from the phase's start, the release and the
    extrema bracketed on its own samples and located on the flow).  The
    flow is the one part this route shares with the compiled engine; its
    sliding phases stay scipy's, the independent second integrator.
``"solver"``: any other model that can stick
    by the run's scipy solver on the field at rest
    (:class:`~granfric.simulation.sliding.RestField`), the release ``g = 0``
    its event, located on the dense output like a stick, and the extrema of
    every column located as in a sliding phase.
``"none"``: a model that cannot stick
    has no phase at rest.

Without requested output times a phase at rest taken in closed form or by
the exact flow is sampled every ``t_end / STUCK_SAMPLES`` at most.
"""
from __future__ import annotations

import math

import numpy as np

from granfric.simulation.codes import HOLD, SLIDE, ST_OK
from granfric.simulation.contract import Problem, Transition
from granfric.simulation.exact_rest import ExactRest
from granfric.simulation.recorder import Recorder
from granfric.simulation.runstate import RunState
from granfric.simulation.sliding import RestField, SolverSetup, advance

__all__ = ["REST_CLOSED_FORM", "REST_EXACT_FLOW", "REST_NONE", "REST_SOLVER", "STUCK_SAMPLES", "rest",
           "rest_route"]

#: without requested output times, a phase at rest is sampled every ``t_end / STUCK_SAMPLES``
STUCK_SAMPLES = 2000
#: ``release_time`` returns this when there is no release before the bound
_NO_RELEASE = -1.0
#: the values of :func:`rest_route` (module docstring)
REST_CLOSED_FORM, REST_EXACT_FLOW, REST_SOLVER, REST_NONE = "closed form", "exact flow", "solver", "none"


def rest_route(problem: Problem) -> str:
    """How the phases at rest of ``problem`` are integrated: one of the ``REST_*`` names (module docstring)."""
    if problem.compiled is None:
        return REST_CLOSED_FORM
    if not problem.can_stick:
        return REST_NONE
    return REST_EXACT_FLOW if problem.compiled.rest_affine else REST_SOLVER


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


def _sample(rec: Recorder, t0: float, t1: float, states, spacing: float) -> None:
    """Every-step output of a phase at rest on ``(t0, t1)``: interior samples at most ``spacing`` (s) apart, equally
    spaced; ``states(h, count)`` gives the states at ``t0 + h, ..., t0 + count h``."""
    n = int(math.ceil((t1 - t0) / spacing))
    if n < 2:
        return
    h = (t1 - t0) / n
    for j, y in enumerate(states(h, n - 1), start=1):
        rec.point(t0 + j * h, np.asarray(y), True)


def rest(problem: Problem, setup: SolverSetup, run: RunState, rec: Recorder, V: float, t_bound: float) -> None:
    """Advance a stuck or held phase from ``run.t`` to the release or to ``t_bound`` (the way of :func:`rest_route`).

    Parameters
    ----------
    problem : Problem
    setup : SolverSetup
        The run's solver (the phases at rest of a model whose field at rest is not affine).
    run : RunState
        In the ``STUCK`` or ``HOLD`` phase; updated (on the compiled functions with the extrema of the phase).
    rec : Recorder
    V : float
        Drive velocity (m/s; 0 while held).
    t_bound : float
        Next drive boundary (s).
    """
    route = rest_route(problem)
    if route == REST_SOLVER:
        event = advance(problem, setup, RestField(problem, V, run, held=run.phase == HOLD), run, rec, t_bound)
        if event is not None and run.status == ST_OK:
            run.t, run.y = event[0], event[1]
            _release(problem, run, rec)
    elif route == REST_EXACT_FLOW:
        _rest_exact(problem, run, rec, V, t_bound)
    else:
        _rest_closed_form(problem, run, rec, V, t_bound)


def _rest_exact(problem: Problem, run: RunState, rec: Recorder, V: float, t_bound: float) -> None:
    """:func:`rest` by the exact flow of an affine field at rest, its extrema into ``run`` (module docstring)."""
    flow = ExactRest(problem.compiled, problem.par, V, run.t, run.y, run)
    t1, y1, released, rows = flow.advance(t_bound, release=run.phase != HOLD)
    run.extrema.extend(rows)
    _close(problem, run, rec, flow.state, flow.uniform, t1, y1, released, t_bound)


def _rest_closed_form(problem: Problem, run: RunState, rec: Recorder, V: float, t_bound: float) -> None:
    """:func:`rest` on the paper's kernels: the closed-form phase at rest (module docstring)."""
    K, par, coupled = problem.kernels, problem.par, problem.coupled
    s0, z0, t0 = run.y[0], run.y[2], run.t
    T = t_bound - t0
    tr = _NO_RELEASE if run.phase == HOLD else float(K.release_time(par, coupled, V, s0, z0, T))
    released = tr >= 0

    def state_at(tq, s0=s0, z0=z0, t0=t0):
        """``(s, 0, z)`` at time ``tq`` of the phase, in closed form."""
        sq, zq = K.stuck_state(par, coupled, V, s0, z0, float(tq) - t0)
        return np.array([sq, 0.0, zq])

    def states(h, count, t0=t0):
        """The states at ``t0 + h, ..., t0 + count h``."""
        return [state_at(t0 + j * h) for j in range(1, count + 1)]

    t1 = t0 + (tr if released else T)
    _close(problem, run, rec, state_at, states, t1, state_at(t1), released, t_bound)


def _close(problem: Problem, run: RunState, rec: Recorder, state_at, states, t1: float, y1: np.ndarray,
           released: bool, t_bound: float) -> None:
    """The output and the end of a phase at rest from ``run.t`` to ``t1`` (state ``y1``), ``state_at(t)`` its state
    and ``states`` as :func:`_sample` takes it: the requested times, or samples every ``t_end / STUCK_SAMPLES``;
    then the release, or the end point."""
    t0 = run.t
    rec.upto(t1, state_at, stuck=True, include_end=not released)
    if rec.every_step:
        _sample(rec, t0, t1, states, problem.t_end / STUCK_SAMPLES)
    run.y, run.t = np.array(y1, dtype=float), t1
    if released:
        _release(problem, run, rec)
    elif not (run.t >= t_bound and t_bound < problem.t_end and not run.held):
        # the end of the phase, unless it is an inner drive boundary (the run goes on from there)
        rec.point(run.t, run.y.copy(), True)
