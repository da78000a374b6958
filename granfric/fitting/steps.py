"""The velocity steps of a run, found from the load-point displacement against time.

The load point moves at a piecewise-constant velocity, so its displacement is
a continuous piecewise-linear function of time.  :func:`find_steps` fits one by
least squares (hinge basis ``1, t, max(t - t_j, 0)``) and adds breaks greedily:
each new break time is the least-squares optimum over a grid of candidate
times, refined by a bounded scalar search between the grid's neighbours, and
then every break is moved to its optimum between its neighbours.  A
break is kept only when it lowers the sum of squares by more than a factor
:data:`MIN_GAIN` and the velocities on its two sides differ by more than
``min_change`` (relative).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.optimize import minimize_scalar

from granfric.fitting.labdata import DataError

__all__ = ["MIN_GAIN", "Segments", "StepError", "find_steps"]

#: a new break must divide the sum of squares by more than this
MIN_GAIN = 1.5
#: candidate break times per search
N_GRID = 400
#: the grid search reads at most this many samples (every n-th); the refinement reads them all
N_COARSE = 2000
#: samples kept on each side of a break
MIN_SAMPLES = 5


class StepError(DataError):
    """No velocity step in the data, or a step that cannot be used."""


@dataclass(frozen=True)
class Segments:
    """The load-point history: segments of constant velocity.

    Attributes
    ----------
    t : tuple of float
        Start time of each segment (s, the first is 0); the step times are ``t[1:]``.
    V : tuple of float
        Load-point velocity of each segment (um/s).
    rms : float
        Root mean square of the displacement about the piecewise-linear fit (um).
    """

    t: tuple[float, ...]
    V: tuple[float, ...]
    rms: float

    @property
    def step_times(self) -> tuple[float, ...]:
        return self.t[1:]

    def position(self, t: np.ndarray) -> np.ndarray:
        """Load-point displacement of the fit since t = 0 (um)."""
        t = np.asarray(t, dtype=float)
        ends = (*self.t[1:], np.inf)
        return sum((v * np.clip(t - t0, 0.0, t1 - t0) for t0, t1, v in zip(self.t, ends, self.V)),
                   np.zeros_like(t))


def _design(t: np.ndarray, breaks: list[float]) -> np.ndarray:
    return np.column_stack([np.ones_like(t), t, *(np.maximum(t - b, 0.0) for b in breaks)])


def _sse(t: np.ndarray, x: np.ndarray, breaks: list[float]) -> tuple[float, np.ndarray]:
    """Sum of squares of the continuous piecewise-linear fit with ``breaks``, and its coefficients."""
    A = _design(t, sorted(breaks))
    coef, *_ = np.linalg.lstsq(A, x, rcond=None)
    r = x - A @ coef
    return float(r @ r), coef


def _best_break(t: np.ndarray, x: np.ndarray, breaks: list[float], lo: float | None = None,
                hi: float | None = None) -> tuple[float, float]:
    """``(time, sse)`` of the best additional break in ``[lo, hi]`` (default: the whole run but
    :data:`MIN_SAMPLES` at each end): a grid on every n-th sample, then a bounded search between the best
    grid point's neighbours on all samples."""
    lo = t[MIN_SAMPLES] if lo is None else lo
    hi = t[-1 - MIN_SAMPLES] if hi is None else hi
    grid = np.linspace(lo, hi, N_GRID)
    every = -(-t.size // N_COARSE)
    sse = np.array([_sse(t[::every], x[::every], [*breaks, b])[0] for b in grid])
    i = int(np.argmin(sse))
    a, c = grid[max(i - 1, 0)], grid[min(i + 1, grid.size - 1)]
    res = minimize_scalar(lambda b: _sse(t, x, [*breaks, b])[0], bounds=(a, c), method="bounded",
                          options={"xatol": 1e-6 * (t[-1] - t[0])})
    at_grid = _sse(t, x, [*breaks, grid[i]])[0]
    if res.fun < at_grid:
        return float(res.x), float(res.fun)
    return float(grid[i]), at_grid


def _refine(t: np.ndarray, x: np.ndarray, breaks: list[float], sweeps: int = 20) -> tuple[list[float], float]:
    """Each break moved to its best time between its neighbours, the others held, in rounds until a round
    lowers the sum of squares by less than 1e-9 of it (at most ``sweeps`` rounds)."""
    breaks = sorted(breaks)
    sse = _sse(t, x, breaks)[0]
    for _ in range(sweeps if len(breaks) > 1 else 0):
        before = sse
        for i in range(len(breaks)):
            others = breaks[:i] + breaks[i + 1:]
            lo = breaks[i - 1] if i > 0 else t[MIN_SAMPLES]
            hi = breaks[i + 1] if i + 1 < len(breaks) else t[-1 - MIN_SAMPLES]
            b, new = _best_break(t, x, others, lo, hi)
            if new < sse:
                breaks[i], sse = b, new
        if before - sse <= 1e-9 * before:
            break
    return breaks, sse


def _velocities(coef: np.ndarray) -> np.ndarray:
    return np.cumsum(coef[1:])


def find_steps(t, x, *, max_steps: int = 4, min_change: float = 0.1) -> Segments:
    """Segments of constant load-point velocity fitted to the displacement ``x`` (um) against ``t`` (s).

    Parameters
    ----------
    t, x : array_like
        Sample times (s, increasing) and load-point displacement (um).
    max_steps : int
        Most velocity steps to look for.
    min_change : float
        Smallest relative velocity change ``|V2 - V1| / max(|V1|, |V2|)`` accepted as a step.

    Raises
    ------
    StepError
        No step, or a segment whose velocity is not > 0.
    """
    t = np.asarray(t, dtype=float)
    x = np.asarray(x, dtype=float)
    t0 = t[0]
    tt = t - t0
    breaks: list[float] = []
    sse, coef = _sse(tt, x, breaks)
    while len(breaks) < max_steps and tt.size > 2 * MIN_SAMPLES + 2:
        b, _ = _best_break(tt, x, breaks)
        trial, sse_new = _refine(tt, x, [*breaks, b])
        _, coef_new = _sse(tt, x, trial)
        V = _velocities(coef_new)
        change = np.abs(np.diff(V)) / np.maximum(np.abs(V[:-1]), np.abs(V[1:]))
        if not (sse_new * MIN_GAIN < sse and change.min() > min_change):
            break
        breaks = trial
        sse, coef = sse_new, coef_new
    if not breaks:
        raise StepError(f"no velocity step found in the load-point displacement (no break lowers its sum of "
                        f"squares {MIN_GAIN:g}x with a velocity change > {min_change:g})")
    V = _velocities(coef)
    if np.any(V <= 0):
        i = int(np.flatnonzero(V <= 0)[0])
        raise StepError(f"segment {i} has load-point velocity {V[i]:.4g} um/s: need > 0 (a hold is not a step)")
    return Segments(t=(0.0, *(float(b) for b in breaks)), V=tuple(float(v) for v in V),
                    rms=float(np.sqrt(sse / tt.size)))
