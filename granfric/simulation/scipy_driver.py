"""The adaptive methods (scipy ``OdeSolver``): one loop over the phases of the hybrid system, for any model.

The model's functions are the compiled engine's per-model module
(:func:`~granfric.simulation.engine.field_code.compiled_field`;
``problem.compiled``, built by :func:`model_problem`) with the state
``(s, v, q...)``, for every model (the paper's ``lzh`` and ``lzh-coupled``
among them).  This is the independent second integrator of every model:
scipy's steppers, dense output and event location against the engine's
compiled steppers.

Each pass of :meth:`ScipyMethod.run`'s loop advances one phase to the next
drive boundary (segment change, hold, end) or to an event: the sliding phase
with a fresh scipy solver and its stick events
(:mod:`~granfric.simulation.sliding`, :mod:`~granfric.simulation.events`), the
stuck and held phases by the exact flow of the field at rest where it is affine
(``lzh``), by the scipy solver on it for any other model
(:mod:`~granfric.simulation.stuck`; ``stats["rest_phase"]`` says which); then
the drive switches at the boundary.  A model that cannot stick, and any run
without events, slides on through the hold, with the drive velocity 0.  Output
goes through a :class:`~granfric.simulation.recorder.Recorder`.

Extrema (contract item 6): the phases a solver integrates locate theirs on the
dense output of each step, for every state column
(:mod:`~granfric.simulation.dense_extrema`), the phases taken by the exact flow
on that flow (:mod:`~granfric.simulation.exact_rest`); the state is recorded as
a boundary row at t = 0, at every transition (stick, slip, hold), at every
change of drive segment and where the run ends or stops.

Rejected steps: scipy counts only field evaluations, so for the explicit
methods the attempts are estimated as ``(nfev - 2 - e_d n_dense) / e_s``
(``e_s`` evaluations per attempt, ``e_d`` per dense output) and
``n_rejected = attempts - n_steps``; the implicit methods report None.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy import integrate as si

from granfric.analysis.hopf import steady_values
from granfric.model.params import ParameterError
from granfric.model.spec import ModelParams
from granfric.simulation import engine_run
from granfric.simulation.codes import HOLD, MAX_ZERO_PHASES, SLIDE, ST_CHATTER, ST_OK
from granfric.simulation.contract import Extrema, HybridMethod, Problem, RunSpec, Trajectory, Transition
from granfric.simulation.drive import Drive
from granfric.simulation.recorder import Recorder
from granfric.simulation.runstate import RunState
from granfric.simulation.sliding import SolverSetup, slide
from granfric.simulation.stuck import rest, rest_route

__all__ = ["BDF", "DOP853", "RADAU", "RK45", "ScipyMethod", "default_atol", "model_problem", "resolve_atol"]


def default_atol(problem: Problem, rtol: float) -> np.ndarray:
    """``rtol`` times a scale per column: the engine's (:func:`~granfric.simulation.engine_run.default_atol`:
    steady sliding's ``|s|`` or the release stretch, ``|q|``, V, a range's width)."""
    p = problem.params
    return engine_run.default_atol(problem.model, p, steady_values(p)[0], rtol)


def resolve_atol(problem: Problem, rtol: float, atol) -> np.ndarray:
    """The absolute tolerance per column of ``(s, v, q...)``: ``atol`` broadcast, or :func:`default_atol` when None.

    Raises
    ------
    ParameterError
        ``atol`` not finite and > 0, or not one value or one per column.
    """
    if atol is None:
        return default_atol(problem, rtol)
    try:
        a = np.broadcast_to(np.asarray(atol, dtype=float), (problem.width,)).copy()
    except ValueError:
        raise ParameterError(f"atol = {atol!r}: need a scalar or {problem.width} values, one per column") from None
    if not np.all(np.isfinite(a)) or np.any(a <= 0):
        raise ParameterError(f"atol = {atol!r}: need finite values > 0 (scalar or one per column)")
    return a


def model_problem(p: ModelParams, t_end: float, *, y0, perturbation: float, drive: Drive, stick: bool, t_eval,
                  max_steps: int, rtol: float, inertia: bool = True) -> Problem:
    """The :class:`Problem` of a run of any model on its compiled functions.

    The initial state, phase, drive table, functions and checks are the engine's
    (:func:`~granfric.simulation.engine_run.prepare_run`: ``y0`` ``"rest"``,
    ``"steady"``, a state or None as for :func:`granfric.simulate`; without
    inertia the functions of the quasi-static reduction
    :func:`~granfric.model.quasistatic.quasistatic`, the state ``(s, v, q...)``
    with v on the force balance); a model that cannot stick, and any run
    without events (``stick=False``), starts a hold at t = 0 sliding.

    Raises
    ------
    ParameterError
        ``m <= 0`` with inertia, a bad ``y0`` or one outside the model's ranges.
    """
    model = p.model
    # prepare_run's setup without its stepper (dp8, a name it takes as it is): the scipy solver replaces it
    s = engine_run.prepare_run(model, p, y0=engine_run._start(model, p, y0, rtol, inertia),
                               perturbation=perturbation, method="dp8", rtol=rtol, atol=None, drive=drive,
                               inertia=inertia, stick=stick)
    phase0 = SLIDE if s.phase0 == HOLD and not (model.can_stick and stick) else s.phase0
    return Problem(params=p, model=model, par=s.par, inertia=bool(inertia), stick=bool(stick), y0=s.y0,
                   phase0=phase0, t_end=float(t_end), seg_t=s.seg_t, seg_V=s.seg_V, hold=s.hold_from,
                   t_eval=t_eval, max_steps=int(max_steps), compiled=s.cf)


def _boundaries(problem: Problem) -> list[float]:
    """Drive boundaries in ``(0, t_end]``: segment starts, the hold, the end (sorted)."""
    cands = list(problem.seg_t[1:]) + [problem.hold, problem.t_end]
    return sorted({float(b) for b in cands if 0.0 < b <= problem.t_end})


def _switch(problem: Problem, run: RunState, rec: Recorder, t_bound: float) -> None:
    """At a drive boundary: go to the next segment, or start the held phase (a transition); a boundary row."""
    if run.t < t_bound or run.held:
        return
    changed = run.iseg + 1 < len(problem.seg_t) and run.t >= problem.seg_t[run.iseg + 1]
    if changed:
        run.iseg += 1
    if run.t >= problem.hold:
        changed = run.held = True
        if problem.can_stick and problem.stick:
            run.phase = HOLD
            run.y[1] = 0.0
        run.transitions.append(Transition(run.t, "hold", 0.0))
        rec.point(run.t, run.y.copy(), run.phase != SLIDE)
    if changed:
        run.boundary()


def _phase(problem: Problem, setup: SolverSetup, run: RunState, rec: Recorder, V: float, t_bound: float) -> None:
    """Advance the current phase to ``t_bound`` or its first transition (then a boundary row)."""
    n_tr = len(run.transitions)
    if run.phase == SLIDE:
        slide(problem, setup, run, rec, V, t_bound)
    else:
        rest(problem, setup, run, rec, V, t_bound)
    if len(run.transitions) > n_tr:
        run.boundary()


@dataclass(frozen=True)
class ScipyMethod(HybridMethod):
    """A scipy ``OdeSolver`` in the hybrid loop (contract: :mod:`granfric.simulation.contract`).

    Attributes
    ----------
    name : str
        Key in :data:`granfric.simulation.methods.METHODS`.
    solver : str
        Class name in :mod:`scipy.integrate`.
    implicit : bool
        Give the solver the model's generated Jacobian; rejected steps are not estimated.
    evals_per_attempt, evals_per_dense : int
        Explicit solvers: field evaluations per step attempt and per dense output.
    keeps_rate : bool
        The solver keeps the field at its current state as ``solver.f``
        (otherwise the driver evaluates it once per step, for the extrema).
    """

    name: str
    solver: str
    implicit: bool
    evals_per_attempt: int = 0
    evals_per_dense: int = 0
    keeps_rate: bool = True

    def _setup(self, problem: Problem, spec: RunSpec, atol: np.ndarray) -> SolverSetup:
        """The solver factory of the phases it integrates (atol in the solver's variables)."""
        return SolverSetup(self.name, getattr(si, self.solver), spec.rtol,
                           atol, self.implicit, self.evals_per_attempt,
                           self.evals_per_dense, self.keeps_rate, spec.max_step)

    def _stats(self, problem: Problem, run: RunState, rtol: float, atol: np.ndarray) -> dict:
        """Steps, field evaluations, rejected steps (estimated; None if implicit), the tolerances and how the
        phases at rest were integrated (``"rest_phase"``: :func:`~granfric.simulation.stuck.rest_route`)."""
        n_rej = None if self.implicit else max(0, int(round(run.n_attempts)) - run.n_steps)
        stats: dict[str, Any] = {"n_steps": run.n_steps, "n_rhs_evals": run.n_rhs, "n_rejected": n_rej}
        if self.implicit:
            stats["n_rejected_note"] = "scipy's implicit solvers do not report rejected steps"
        stats["rtol"] = float(rtol)
        stats["atol"] = tuple(float(a) for a in atol)
        stats["rest_phase"] = rest_route(problem)
        return stats

    def run(self, problem: Problem, spec: RunSpec) -> Trajectory:
        """Integrate ``problem`` phase by phase with the scipy solver ``self.solver``.
        """
        atol = resolve_atol(problem, spec.rtol, spec.atol)
        setup = self._setup(problem, spec, atol)
        run = RunState(t=0.0, y=problem.y0.copy(), phase=problem.phase0, held=problem.hold <= 0.0)
        rec = Recorder(problem.t_eval, problem.y0, problem.phase0 != SLIDE)
        bounds = _boundaries(problem)
        run.boundary()
        zero_phases = 0
        while run.t < problem.t_end and run.status == ST_OK:
            t_bound = problem.t_end if run.held else next(b for b in bounds if b > run.t)
            V = 0.0 if run.held else float(problem.seg_V[run.iseg])
            t_start, n_tr = run.t, len(run.transitions)
            _phase(problem, setup, run, rec, V, t_bound)
            zero_phases = zero_phases + 1 if run.t == t_start and len(run.transitions) > n_tr else 0
            if zero_phases > MAX_ZERO_PHASES:
                run.stop(ST_CHATTER, f"the slider chatters between stick and slip at t = {run.t:.6g} s "
                                     f"({zero_phases} phases of zero length in a row); partial result")
            if run.status == ST_OK:
                _switch(problem, run, rec, t_bound)
        if run.status == ST_OK:
            rec.finish(run.y, run.phase != SLIDE)
        run.boundary()
        t, y, stuck = rec.arrays()
        return Trajectory(t=t, y=y, stuck=stuck, transitions=run.transitions,
                          stats=self._stats(problem, run, spec.rtol, atol), status=run.status, message=run.message,
                          extrema=Extrema.from_rows(run.extrema, problem.width))


#: the registered instances (:data:`granfric.simulation.methods.METHODS`)
RK45 = ScipyMethod("rk45", "RK45", implicit=False, evals_per_attempt=6)
DOP853 = ScipyMethod("dop853", "DOP853", implicit=False, evals_per_attempt=12, evals_per_dense=3)
RADAU = ScipyMethod("radau", "Radau", implicit=True)
BDF = ScipyMethod("bdf", "BDF", implicit=True, keeps_rate=False)
