"""The trend rule that classifies one point of a phase diagram (see :mod:`granfric.scenes.phase`).

``stick-slip`` when the slider is at rest somewhere in the last quarter of the
run; else ``steady`` when the spring-force amplitude over the last quarter is
below ``(1 - DECAY_TOL)`` times that over the third quarter, or below a noise
floor of the steady force scale; else ``oscillating``; ``failed`` for a
non-finite amplitude.
"""
from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

from granfric.model.params import Params
from granfric.scenes.schema import DEFAULT_RTOL

if TYPE_CHECKING:
    from granfric.simulation.integrate import SimResult

__all__ = ["DECAY_TOL", "REGIMES", "classify", "classify_windows", "noise_floor", "steady_force_scale"]

REGIMES = ("steady", "oscillating", "stick-slip")
#: relative amplitude decrease over a quarter window that counts as decaying
DECAY_TOL = 1e-3
#: relative amplitude counted as at rest for the fixed-step RK4 kernel
RK4_FLOOR = 1e-12
#: adaptive solvers: amplitudes below this many times rtol are their error-control noise
ADAPTIVE_FLOOR_RTOLS = 10.0
#: the trend windows: the third quarter [Q2, Q3] and the last quarter [Q3, 1] of the run (fractions of t_end)
Q2, Q3 = 0.5, 0.75
#: fewest samples per quarter window of a trajectory to classify it
MIN_WINDOW_SAMPLES = 2


def classify_windows(stuck_late: bool, amp_early: float, amp_late: float, force_scale: float,
                     floor: float = RK4_FLOOR) -> str:
    """The trend rule of the module docstring from two quarter-window measurements.

    Parameters
    ----------
    stuck_late : bool
        The slider is at rest somewhere in the last quarter.
    amp_early, amp_late : float
        Spring-force ``max - min`` over the third and the last quarter (N).
    force_scale : float
        Steady force scale (N), for the absolute floor.
    floor : float
        Amplitudes below ``floor * force_scale`` count as at rest (1e-12 for the
        fixed-step kernel; ``10 rtol`` for adaptive solvers, whose error
        control leaves noise of that size).
    """
    if stuck_late:
        return "stick-slip"
    if not (math.isfinite(amp_early) and math.isfinite(amp_late)):
        return "failed"
    if amp_late <= floor * force_scale or amp_late < (1.0 - DECAY_TOL) * amp_early:
        return "steady"
    return "oscillating"


def noise_floor(stats: dict | None, rtol: float = DEFAULT_RTOL) -> float:
    """The relative amplitude counted as at rest for a run with these statistics.

    Parameters
    ----------
    stats : dict or None
        The run's statistics (:attr:`granfric.SimResult.stats`).
    rtol : float
        The tolerance the run was asked for, used when ``stats`` records no ``rtol``.

    Returns
    -------
    float
        ``1e-12`` for the fixed-step RK4 (``stats["method"] == "rk4"``), else
        ``10 rtol`` with the ``rtol`` recorded in ``stats``, at least ``1e-12``.
    """
    st = stats or {}
    if st.get("method") == "rk4":
        return RK4_FLOOR
    return max(RK4_FLOOR, ADAPTIVE_FLOOR_RTOLS * float(st.get("rtol", rtol)))


def steady_force_scale(p: Params, V=None):
    """The steady force scale ``|F_d| + beta z_m/R + nu V`` (N), of the floor; ``V`` default ``p.V``."""
    return abs(p.F_d) + p.beta * p.z_m / p.R + p.nu * (p.V if V is None else V)


def classify(result: SimResult, t_end: float | None = None, floor: float | None = None) -> str:
    """Regime of a :class:`granfric.SimResult` by the trend rule (module docstring).

    ``floor`` (relative amplitude counted as at rest) defaults to
    :func:`noise_floor` of the result's statistics: 1e-12 for RK4 results,
    ``10 rtol`` (the recorded ``rtol``) for adaptive ones.
    """
    t = np.asarray(result.t, float)
    F = np.asarray(result.spring_force, float)
    stuck = np.asarray(result.stuck, bool)
    t_end = float(t[-1]) if t_end is None else float(t_end)
    q2, q3 = Q2 * t_end, Q3 * t_end
    w1 = (t >= q2) & (t <= q3)
    w2 = t >= q3
    if w1.sum() < MIN_WINDOW_SAMPLES or w2.sum() < MIN_WINDOW_SAMPLES:
        raise ValueError("trajectory too coarsely sampled to classify "
                         f"(need >= {MIN_WINDOW_SAMPLES} samples per quarter)")
    # stuck[i] describes the interval starting at t[i]: include the sample before q3
    i3 = max(int(np.searchsorted(t, q3)) - 1, 0)
    stuck_late = bool(stuck[i3:].any())
    if floor is None:
        floor = noise_floor(result.stats)
    return classify_windows(stuck_late, float(np.ptp(F[w1])), float(np.ptp(F[w2])),
                            float(steady_force_scale(result.params)), floor)
