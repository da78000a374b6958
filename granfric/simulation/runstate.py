"""The mutable state of an adaptive driver run, shared by its sliding, stuck and boundary parts."""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from granfric.simulation.codes import EXT_BOUNDARY, ST_OK

__all__ = ["BOUNDARY_VAR", "RunState"]

#: the ``var`` of a phase-boundary row of :class:`~granfric.simulation.contract.Extrema`
BOUNDARY_VAR = -1


@dataclass
class RunState:
    """Where a hybrid run is, and what it has counted so far.

    Attributes
    ----------
    t : float
        Current time (s).
    y : ndarray
        Current ``(s, v, q...)``.
    phase : int
        ``SLIDE``, ``STUCK`` or ``HOLD``.
    iseg : int
        Index of the current drive segment.
    held : bool
        The held phase has started.
    transitions : list of Transition
    n_steps : int
        Accepted solver steps.
    n_dense : int
        Dense-output evaluations (DOP853 pays 3 field evaluations for each).
    n_rhs : int
        Field evaluations.
    n_attempts : float
        Estimated step attempts of the explicit solvers (accepted + rejected).
    extrema : list of (t, y, var, kind)
        Rows of :meth:`~granfric.simulation.contract.Extrema.from_rows`: located
        extrema and phase-boundary states (contract item 6).
    status : int
        Status code; the run goes on while it is ``ST_OK``.
    message : str
        Status sentence for a status other than ``ST_OK``.
    """

    t: float
    y: np.ndarray
    phase: int
    iseg: int = 0
    held: bool = False
    transitions: list = field(default_factory=list)
    n_steps: int = 0
    n_dense: int = 0
    n_rhs: int = 0
    n_attempts: float = 0.0
    extrema: list = field(default_factory=list)
    status: int = ST_OK
    message: str = "success"

    def boundary(self) -> None:
        """Record the current state as a phase-boundary row of :attr:`extrema`."""
        self.extrema.append((float(self.t), np.array(self.y, dtype=float), BOUNDARY_VAR, EXT_BOUNDARY))

    def stop(self, status: int, message: str) -> None:
        """End the run with ``status`` (a code other than ``ST_OK``) and its sentence."""
        self.status = status
        self.message = message
