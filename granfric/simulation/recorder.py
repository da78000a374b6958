"""The output of a driver run: every step and transition point, or exactly the requested times.

Two modes, fixed by ``t_eval``:

every step (``t_eval`` None)
    :meth:`Recorder.point` stores the end of every accepted step, every
    transition point and samples of the stuck phases; :meth:`Recorder.upto` does nothing.
requested times (``t_eval`` given)
    :meth:`Recorder.upto` stores the requested times up to a time from a
    state function (a dense output, or the paper's closed-form stuck solution);
    :meth:`Recorder.point` does nothing.
"""
from __future__ import annotations

from collections.abc import Callable

import numpy as np

__all__ = ["Recorder"]


class Recorder:
    """Collects ``(t, (s, v, q...), stuck)`` samples in time order.

    Parameters
    ----------
    t_eval : ndarray or None
        Requested output times (sorted, >= 0), or None for every step.
    y0 : ndarray
        Initial state ``(s, v, q...)``; its size is the width of every sample.
    stuck0 : bool
        At rest at t = 0.
    """

    def __init__(self, t_eval: np.ndarray | None, y0: np.ndarray, stuck0: bool) -> None:
        self.t_eval = t_eval
        self.width = int(np.asarray(y0).size)
        self._next = 0
        self._t: list[float] = []
        self._y: list[np.ndarray] = []
        self._stuck: list[bool] = []
        if t_eval is None:
            self._append(0.0, y0.copy(), stuck0)
        while self.pending(0.0):
            self._append(0.0, y0.copy(), stuck0)
            self._next += 1

    @property
    def every_step(self) -> bool:
        """True when every step is stored (no requested times)."""
        return self.t_eval is None

    def _append(self, t: float, y: np.ndarray, stuck: bool) -> None:
        """Store one sample."""
        self._t.append(t)
        self._y.append(y)
        self._stuck.append(stuck)

    def point(self, t: float, y: np.ndarray, stuck: bool) -> None:
        """Store a step or transition point (every-step mode only); ``y`` is kept, not copied."""
        if self.t_eval is None:
            self._append(t, y, stuck)

    def pending(self, t1: float) -> bool:
        """A requested time ``<= t1`` is still to be stored."""
        return self.t_eval is not None and self._next < self.t_eval.size and self.t_eval[self._next] <= t1

    def upto(self, t1: float, state_at: Callable[[float], np.ndarray], stuck: bool,
             include_end: bool = True) -> None:
        """Store the requested times before ``t1`` (and at ``t1`` if ``include_end``) from ``state_at(t)``."""
        te = self.t_eval
        if te is None:
            return
        while self._next < te.size and (te[self._next] < t1 or (include_end and te[self._next] <= t1)):
            self._append(float(te[self._next]), state_at(te[self._next]), stuck)
            self._next += 1

    def finish(self, y: np.ndarray, stuck: bool) -> None:
        """Store the requested times left (they are at the end time) with the final state ``y``."""
        te = self.t_eval
        if te is None:
            return
        while self._next < te.size:
            self._append(float(te[self._next]), y.copy(), stuck)
            self._next += 1

    def arrays(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(t, y, stuck)`` as arrays of shapes ``(n,)``, ``(n, width)``, ``(n,)``."""
        return np.array(self._t), np.array(self._y).reshape(-1, self.width), np.array(self._stuck, dtype=bool)
