"""The stuck and held phases of the adaptive driver.

Stuck: v = 0, ``ds/dt = V``, ``dq/dt = G(0, q, s)``, until the release, the
first time ``g = k s - F(0, q) > 0`` (Eq. 2 at v = 0).  Held (fig:frelax
caption): the same with V = 0 and no release.  On the model's compiled
functions (``problem.compiled``), one of three ways (:func:`rest_route`,
recorded as ``stats["rest_phase"]``):

``"exact flow"``: a model whose field at rest is affine (``problem.compiled.rest_affine``; ``lzh``)
    the exact flow of that field (:class:`~granfric.simulation.exact_rest.ExactRest`:
    the state at any time from the phase's start, the release and the
    extrema bracketed on its own samples and located on the flow), sampled
    every ``t_end / STUCK_SAMPLES`` at most without requested output times.
    The flow is the one part this route shares with the compiled engine; its
    sliding phases stay scipy's, the independent second integrator.
``"solver"``: any other model that can stick
    by the run's scipy solver on the field at rest
    (:class:`~granfric.simulation.sliding.RestField`), the release ``g = 0``
    its event, located on the dense output like a stick, and the extrema of
    every column located as in a sliding phase.
``"none"``: a model that cannot stick
    has no phase at rest.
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

__all__ = ["REST_EXACT_FLOW", "REST_NONE", "REST_SOLVER", "STUCK_SAMPLES", "rest", "rest_route"]

#: without requested output times, a phase at rest is sampled every ``t_end / STUCK_SAMPLES``
STUCK_SAMPLES = 2000
#: the values of :func:`rest_route` (module docstring)
REST_EXACT_FLOW, REST_SOLVER, REST_NONE = "exact flow", "solver", "none"


def rest_route(problem: Problem) -> str:
    """How the phases at rest of ``problem`` are integrated: one of the ``REST_*`` names (module docstring)."""
    if not problem.can_stick:
        return REST_NONE
    return REST_EXACT_FLOW if problem.compiled.rest_affine else REST_SOLVER


def _release(problem: Problem, run: RunState, rec: Recorder) -> None:
    """The slider slips at ``run.t``: record the transition with its residual ``k s - F(0, q)``."""
    run.phase = SLIDE
    g = float(problem.compiled.release(run.y, problem.par))
    run.transitions.append(Transition(run.t, "slip", g))
    rec.point(run.t, run.y.copy(), False)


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
            run.t, run.y = event.t, event.y
            _release(problem, run, rec)
    elif route == REST_EXACT_FLOW:
        _rest_exact(problem, run, rec, V, t_bound)


def _rest_exact(problem: Problem, run: RunState, rec: Recorder, V: float, t_bound: float) -> None:
    """:func:`rest` by the exact flow of an affine field at rest, its extrema into ``run`` (module docstring)."""
    flow = ExactRest(problem.compiled, problem.par, V, run.t, run.y, run)
    t1, y1, released, rows = flow.advance(t_bound, release=run.phase != HOLD)
    run.extrema.extend(rows)
    _close(problem, run, rec, flow.state, flow.uniform, t1, y1, released, t_bound)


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
