"""A model-free check of ``a - b``: the steady friction levels before and after each velocity step.

At steady sliding a rate-and-state law has ``mu_ss(V) = mu0 + (a - b) ln(V / V0)``, so for each step
``a - b = (mu_ss2 - mu_ss1) / ln(V2 / V1)`` whatever the law's evolution.  Each level is the mean of the
last :data:`TAIL` of its segment; its standard error is from the scatter of :data:`BLOCKS` block means
(batch means, which keep the correlation of neighbouring samples and a slow drift from shrinking it).  The
estimate assumes the friction is steady at the end of each segment.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from granfric.fitting.labdata import DataError
from granfric.fitting.lsq import FitResult
from granfric.fitting.steps import Segments

__all__ = ["BLOCKS", "TAIL", "StepLevels", "compare_a_minus_b", "steady_levels"]

#: fraction of each segment (by time) whose mean is its steady level
TAIL = 0.3
#: block means per level
BLOCKS = 10


@dataclass(frozen=True)
class StepLevels:
    """The two steady levels of one step and the ``a - b`` they give (friction units).

    Attributes
    ----------
    t : float
        Step time (s).
    V1, V2 : float
        Load-point velocities before and after (um/s).
    mu1, mu1_err, mu2, mu2_err : float
        The steady levels and their standard errors.
    a_minus_b, a_minus_b_err : float
    """

    t: float
    V1: float
    V2: float
    mu1: float
    mu1_err: float
    mu2: float
    mu2_err: float
    a_minus_b: float
    a_minus_b_err: float

    def as_dict(self) -> dict:
        return {"t": {"value": self.t, "unit": "s"}, "V1": {"value": self.V1, "unit": "um/s"},
                "V2": {"value": self.V2, "unit": "um/s"},
                "mu_ss1": {"value": self.mu1, "error": self.mu1_err, "unit": "1"},
                "mu_ss2": {"value": self.mu2, "error": self.mu2_err, "unit": "1"},
                "a_minus_b": {"value": self.a_minus_b, "error": self.a_minus_b_err, "unit": "1"}}


def _level(t: np.ndarray, mu: np.ndarray, t0: float, t1: float) -> tuple[float, float]:
    """Mean of ``mu`` over the last :data:`TAIL` of ``[t0, t1]`` and its batch-means standard error."""
    keep = (t >= t1 - TAIL * (t1 - t0)) & (t <= t1)
    y = mu[keep]
    if y.size < 2 * BLOCKS:
        raise DataError(f"segment [{t0:.6g}, {t1:.6g}] s: {y.size} samples in its last {TAIL:g}; "
                        f"need >= {2 * BLOCKS} for a steady level")
    means = np.array([b.mean() for b in np.array_split(y, BLOCKS)])
    return float(y.mean()), float(means.std(ddof=1) / math.sqrt(BLOCKS))


def steady_levels(t, mu, segments: Segments) -> list[StepLevels]:
    """The steady levels around each step of ``segments`` and ``a - b`` from each pair.

    Raises
    ------
    DataError
        A segment with too few samples in its last :data:`TAIL`.
    """
    t, mu = np.asarray(t, dtype=float), np.asarray(mu, dtype=float)
    ends = (*segments.t[1:], float(t[-1]))
    levels = [_level(t, mu, t0, t1) for t0, t1 in zip(segments.t, ends)]
    out = []
    for i in range(1, len(levels)):
        (m1, e1), (m2, e2) = levels[i - 1], levels[i]
        ln = math.log(segments.V[i] / segments.V[i - 1])
        out.append(StepLevels(segments.t[i], segments.V[i - 1], segments.V[i], m1, e1, m2, e2,
                              (m2 - m1) / ln, math.hypot(e1, e2) / abs(ln)))
    return out


def compare_a_minus_b(result: FitResult) -> dict:
    """The fitted ``a - b`` (error from the covariance) against each step's model-free estimate.

    The JSON content: ``fitted`` (None for a law without ``a``, ``b``), ``steps``, and for each step the
    difference in combined standard errors.
    """
    steps = steady_levels(result.t, result.observed, result.segments)
    fitted: dict | None = None
    amb = err = None
    if {"a", "b"} <= set(result.values):
        amb = float(result.values["a"] - result.values["b"])
        g = np.array([1.0 if n == "a" else -1.0 if n == "b" else 0.0 for n in result.free])
        var = float(g @ result.covariance @ g)
        err = math.sqrt(var) if np.isfinite(var) and var >= 0 else None
        fitted = {"value": amb, "error": err, "unit": "1"}
    rows = []
    for s in steps:
        row = s.as_dict()
        if amb is not None and err is not None:
            row["difference_in_errors"] = (s.a_minus_b - amb) / math.hypot(s.a_minus_b_err, err)
        rows.append(row)
    return {"fitted": fitted, "steps": rows, "tail": TAIL, "blocks": BLOCKS}
