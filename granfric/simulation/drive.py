"""The drive protocol: piecewise-constant drive velocity, optional hold (fig:frelax)."""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from granfric.model.params import ParameterError

__all__ = ["Drive"]


@dataclass(frozen=True)
class Drive:
    """Drive protocol: piecewise-constant drive velocity, optional hold.

    Parameters
    ----------
    segments : tuple of (t_i, V_i)
        Drive velocity ``V_i`` (m/s, finite, > 0) applies from ``t_i`` to
        ``t_{i+1}`` (the last one until the end or the hold).  ``t_0`` must be 0
        and the times strictly increasing (s).  Empty (the default,
        ``Drive()``): constant at ``params.V`` of the run, whatever its value
        (a sweep or an override of ``V`` changes the drive with it).
    hold_from : float or None
        From this time (s, finite, >= 0) on the drive stops and the plate is
        held at rest with the applied stress ``k s`` kept constant (experiment
        of the fig:frelax caption): only z evolves, by ``-(z - A k s)/eta``.

    Raises
    ------
    ParameterError
        On construction, for unsorted/negative/non-finite times or a
        non-positive or non-finite velocity.
    """

    segments: tuple = ()
    hold_from: float | None = None

    def __post_init__(self) -> None:
        try:
            segs = tuple((float(t), float(v)) for t, v in self.segments)
        except (TypeError, ValueError):
            raise ParameterError(
                f"Drive.segments must be a sequence of (t, V) pairs of numbers, got {self.segments!r}"
            ) from None
        for i, (t, v) in enumerate(segs):
            if not math.isfinite(t) or not math.isfinite(v):
                raise ParameterError(f"Drive.segments[{i}] = {(t, v)!r} must be finite (s, m/s)")
            if v <= 0.0:
                raise ParameterError(f"Drive.segments[{i}] velocity {v!r} m/s is not physical: need V > 0")
            if i == 0 and t != 0.0:
                raise ParameterError(f"Drive.segments must start at t = 0, got t_0 = {t!r} s")
            if i > 0 and not t > segs[i - 1][0]:
                raise ParameterError(
                    f"Drive.segments times must be strictly increasing: t_{i} = {t!r} s "
                    f"after t_{i - 1} = {segs[i - 1][0]!r} s")
        object.__setattr__(self, "segments", segs)
        if self.hold_from is not None:
            try:
                h = float(self.hold_from)
            except (TypeError, ValueError):
                raise ParameterError(f"Drive.hold_from must be a number (s), got {self.hold_from!r}") from None
            if not math.isfinite(h) or h < 0.0:
                raise ParameterError(f"Drive.hold_from = {h!r} s: need a finite time >= 0")
            object.__setattr__(self, "hold_from", h)

    @property
    def constant(self) -> bool:
        """True when the drive velocity never changes: at most one segment and no hold."""
        return len(self.segments) <= 1 and self.hold_from is None

    def table(self, V_default: float) -> tuple[np.ndarray, np.ndarray]:
        """Segment start times and velocities (``params.V`` if no segments)."""
        if not self.segments:
            return np.array([0.0]), np.array([float(V_default)])
        ts, vs = zip(*self.segments)
        return np.array(ts, dtype=float), np.array(vs, dtype=float)

    def position(self, t, V_default: float) -> np.ndarray:
        """Drive position X(t) = integral of the drive velocity (m), X(0) = 0."""
        ts, vs = self.table(V_default)
        t = np.asarray(t, dtype=float)
        te = np.minimum(t, self.hold_from) if self.hold_from is not None else t
        X = np.zeros_like(te)
        for i in range(len(ts)):
            t1 = ts[i + 1] if i + 1 < len(ts) else np.inf
            X += vs[i] * np.clip(te - ts[i], 0.0, t1 - ts[i])
        return X
