"""The method contract: what :func:`granfric.simulate` gives a driver, and what a driver returns.

A method (an entry of :data:`granfric.simulation.methods.METHODS`) is a
:class:`HybridMethod`.  :func:`~granfric.simulation.integrate.simulate`
validates the arguments, builds one :class:`Problem` (parameters, the model's
compiled functions, initial state and phase, drive table, output request) and one
:class:`RunSpec` (step or tolerances), calls ``method.run(problem, spec)`` and
assembles the :class:`~granfric.simulation.result.SimResult` from the
:class:`Trajectory` it gets back.

Contract of ``run(problem, spec) -> Trajectory``
------------------------------------------------
1. Integrate the hybrid system from ``t = 0``, state ``problem.y0`` in phase
   ``problem.phase0``, to ``problem.t_end``: sliding (Eqs. 1-3, Eq. 7 iff
   ``problem.coupled``; the quasi-static reduction of :mod:`granfric.model.quasistatic` when
   ``problem.inertia`` is False), stuck (v = 0) and held (``t >= problem.hold``,
   drive stopped), with the drive velocity ``seg_V[i]`` on ``[seg_t[i], seg_t[i+1])``.
   A model that cannot stick (``problem.can_stick`` False) has no phase at rest:
   it slides on while held, with the drive velocity 0.
2. With ``problem.stick``: a stick event where v reaches 0 from above with a
   non-positive acceleration (the tie rule of :mod:`granfric.simulation.events`),
   a slip event at the first time ``k s > F(0, q)`` while stuck; without it, no events.
3. The model's functions only through ``problem.compiled`` (from
   :func:`~granfric.simulation.engine.field_code.compiled_field`), codes only
   from :mod:`granfric.simulation.codes`.
4. Output: every step plus every transition point, or exactly the times
   ``problem.t_eval`` when given (all of them on success).  ``t`` starts at 0
   and never decreases; ``stuck[i]`` says the slider is at rest on the interval
   starting at ``t[i]`` (then ``y[i, 1] == 0``).
5. Stop at ``problem.max_steps`` steps (status ``ST_MAXSTEPS``, partial result);
   raise :class:`~granfric.simulation.result.IntegrationError` on a non-finite
   state, never return NaN.
6. Extrema (:class:`Extrema`): every smooth minimum and maximum of each state
   column inside a phase, located on the method's continuous solution (the dense
   output of an adaptive step, the cubic Hermite interpolant of an RK4 step)
   to the method's accuracy, and the state at every phase boundary (start,
   transition, drive change, end), whatever the output times are.  With
   ``problem.stick``, a minimum of v at or below 0 inside a sliding step is a
   stick event (a grazing contact), located as the first ``v = 0`` before it.
7. ``stats`` holds at least ``n_steps``, ``n_rhs_evals`` and ``n_rejected``
   (None where the solver does not count rejections), plus what the method
   resolved (``rtol``/``atol``).
"""
from __future__ import annotations

import math
from abc import ABC, abstractmethod
from dataclasses import dataclass, field
from typing import Any, NamedTuple

import numpy as np

from granfric.simulation.codes import EXT_MAX, EXT_MIN

__all__ = ["Extrema", "HybridMethod", "Problem", "RunSpec", "Trajectory", "Transition"]


@dataclass(frozen=True, eq=False)
class Problem:
    """The hybrid initial-value problem handed to a method.

    Attributes
    ----------
    params : ModelParams
        Model parameters (SI).
    model : Model
        The model the functions were made from.
    par : ndarray
        The packed parameters of ``compiled``; passed to it, never indexed here.
    inertia, stick : bool
        Inertial system (else quasi-static: the reduction of :mod:`granfric.model.quasistatic` in
        ``(s, v, q...)``); stick phase on.
    y0 : ndarray, shape (2 + len(model.state),)
        Initial ``(s, v, q...)``, consistent with ``phase0`` (v = 0 when at rest,
        the force-balance v when quasi-static).
    phase0 : int
        ``SLIDE``, ``STUCK`` or ``HOLD`` (codes of :mod:`granfric.simulation.codes`).
    t_end : float
        End time (s).
    seg_t, seg_V : ndarray
        Drive table: start times (s, ``seg_t[0] = 0``) and velocities (m/s).
    hold : float
        Start of the held phase (s); ``inf`` without one.
    t_eval : ndarray or None
        Output times, sorted, in ``[0, t_end]``; None: every step.
    max_steps : int
        Step budget.
    compiled : CompiledField
        The model's compiled functions (:mod:`granfric.simulation.engine.field_code`: the array
        forms ``slide``, ``slide_jac``, ``rest``, ``rest_jac``, ``release``).
    """

    params: Any
    model: Any
    par: np.ndarray
    inertia: bool
    stick: bool
    y0: np.ndarray
    phase0: int
    t_end: float
    seg_t: np.ndarray
    seg_V: np.ndarray
    hold: float
    t_eval: np.ndarray | None
    max_steps: int
    compiled: Any

    @property
    def coupled(self) -> bool:
        """The stress coupling ``A k s / eta`` of Eq. (7) is in the field (a parameter ``A != 0``)."""
        return float(self.params.get("A", 0.0)) != 0.0

    @property
    def can_stick(self) -> bool:
        """The model's static friction ``F(0, q)`` is finite: the slider can be at rest."""
        return bool(self.compiled.model.can_stick)

    @property
    def width(self) -> int:
        """Columns of the state ``(s, v, q...)``."""
        return int(self.y0.size)

    @property
    def velocities(self) -> list[float]:
        """The drive velocities of the run (m/s)."""
        return [float(V) for V in self.seg_V]


@dataclass(frozen=True)
class RunSpec:
    """The method options of one run.

    Attributes
    ----------
    rtol : float
        Relative tolerance, ``0 < rtol < 1``.
    atol : float, array_like or None
        Absolute tolerance, scalar or per column of ``(s, v, q...)``; None: ``rtol``
        times the scales of the columns (:func:`granfric.simulation.scipy_driver.default_atol`).
    max_step : float
        Largest step (s).
    """

    rtol: float = 1e-8
    atol: Any = None
    max_step: float = math.inf


class Transition(NamedTuple):
    """One event of a run: time (s), kind (``"stick"``, ``"slip"``, ``"hold"``) and residual.

    The residual is the velocity left at a located stick (m/s) or
    ``k s - F(0, q)`` at a located slip (N); 0 for a hold.
    """

    t: float
    kind: str
    residual: float


@dataclass(frozen=True, eq=False)
class Extrema:
    """Located extrema and phase-boundary states of a run (contract item 6), in time order.

    Attributes
    ----------
    t : ndarray, shape (n,)
        Times (s), non-decreasing.
    y : ndarray, shape (n, 2 + len(model.state))
        The full state ``(s, v, q...)`` at these times (SI).
    var : ndarray of int, shape (n,)
        The column that is extremal (``VAR_S``, ``VAR_V``, ``VAR_Z`` of
        :mod:`granfric.simulation.codes`, ``2 + j`` for the state variable ``q_j``);
        ``-1`` for a phase boundary.
    kind : ndarray of int, shape (n,)
        ``EXT_MIN``, ``EXT_MAX`` or ``EXT_BOUNDARY``.
    """

    t: np.ndarray
    y: np.ndarray
    var: np.ndarray
    kind: np.ndarray

    @classmethod
    def empty(cls, width: int = 3) -> Extrema:
        """No entries (states of ``width`` columns)."""
        return cls(t=np.empty(0), y=np.empty((0, width)), var=np.empty(0, dtype=np.int64),
                   kind=np.empty(0, dtype=np.int64))

    @classmethod
    def from_rows(cls, rows: list, width: int = 3) -> Extrema:
        """From ``(t, y, var, kind)`` tuples (sorted by time here, stably); states of ``width`` columns."""
        if not rows:
            return cls.empty(width)
        t = np.array([r[0] for r in rows], dtype=float)
        order = np.argsort(t, kind="stable")
        y = np.array([np.asarray(r[1], dtype=float) for r in rows]).reshape(len(rows), -1)
        var = np.array([r[2] for r in rows], dtype=np.int64)
        kind = np.array([r[3] for r in rows], dtype=np.int64)
        return cls(t=t[order], y=y[order], var=var[order], kind=kind[order])

    def __len__(self) -> int:
        """Number of entries."""
        return int(self.t.size)

    def within(self, t0: float, t1: float) -> np.ndarray:
        """The states ``y`` of the entries with ``t0 <= t <= t1``, shape ``(m, width)``."""
        return self.y[(self.t >= t0) & (self.t <= t1)]

    def of(self, name: str, t_from: float = -np.inf) -> np.ndarray:
        """The states of the located extrema ``name`` (``"v max"``, ``"s min"``, ...; column, then ``min`` or
        ``max``) at or after ``t_from``."""
        col, which = name.split()
        keep = (self.var == "svz".index(col)) & (self.kind == (EXT_MAX if which == "max" else EXT_MIN)) \
            & (self.t >= t_from)
        return self.y[keep]


@dataclass(frozen=True, eq=False)
class Trajectory:
    """What a method returns (see the contract in the module docstring).

    Attributes
    ----------
    t : ndarray, shape (n,)
        Output times (s).
    y : ndarray, shape (n, 2 + len(model.state))
        ``(s, v, q...)`` at these times.
    stuck : ndarray of bool, shape (n,)
        At rest on the interval starting at ``t[i]``.
    transitions : list of Transition
        In time order.
    stats : dict
        Solver statistics.
    status : int
        Status code (``ST_OK``, ``ST_MAXSTEPS``, ``ST_CHATTER``, ``ST_SOLVER_FAILED``).
    message : str
        The status sentence (:func:`granfric.simulation.result.status_message`).
    extrema : Extrema
        Located extrema and phase-boundary states (contract item 6).
    """

    t: np.ndarray
    y: np.ndarray
    stuck: np.ndarray
    transitions: list
    stats: dict
    status: int
    message: str
    extrema: Extrema = field(default_factory=Extrema.empty)


class HybridMethod(ABC):
    """A method of :func:`granfric.simulate`: integrates a :class:`Problem` by the contract above.

    Attributes
    ----------
    name : str
        The key of the method in :data:`granfric.simulation.methods.METHODS`.
    adaptive : bool
        The step follows tolerances ``rtol``/``atol`` (else a fixed step ``dt``).
    """

    name: str
    adaptive = True

    @abstractmethod
    def run(self, problem: Problem, spec: RunSpec) -> Trajectory:
        """Integrate ``problem`` with the options ``spec`` (module docstring: the contract).

        Parameters
        ----------
        problem : Problem
        spec : RunSpec

        Returns
        -------
        Trajectory

        Raises
        ------
        IntegrationError
            Non-finite state, or a step that the method refuses as unstable.
        ParameterError
            An option outside its allowed range (e.g. ``atol <= 0``).
        """
