"""Time scales of a run, and how far below the others the inertial one lies.

Used to tell when inertia can be dropped (the quasi-static model, ``m = 0``,
gives the same answer faster) by the scenes and the phase diagrams.
"""
from __future__ import annotations

import math

from granfric.model.params import Params

__all__ = ["inertia_ratio", "time_scales"]


def time_scales(params: Params, drive=None) -> dict[str, float]:
    """Time scales of a run, s: inertial (``sqrt(m/k)``, ``m/nu``) and the others.

    The others are the recompaction time ``eta`` (Eq. 3), the spring-dashpot
    time ``nu/k`` (Eq. 2), the time ``R/V`` to slide one dilatancy length at
    the slowest drive velocity, and the intervals of a stepped drive.
    """
    p = params
    out = {
        "sqrt(m/k)": math.sqrt(p.m / p.k),
        "m/nu": p.m / p.nu,
        "eta": p.eta,
        "nu/k": p.nu / p.k,
    }
    vs = [p.V]
    if drive is not None:
        vs += [v for _, v in drive.segments]
        ts = [t for t, _ in drive.segments] + ([drive.hold_from] if drive.hold_from else [])
        ts = sorted(set(ts))
        gaps = [b - a for a, b in zip(ts, ts[1:])]
        if gaps:
            out["drive steps"] = min(gaps)
    out["R/V"] = p.R / max(vs)
    return out


def inertia_ratio(params: Params, drive=None) -> tuple[float, str, str]:
    """``(ratio, inertial scale name, slowest competing... fastest other scale name)``.

    ``ratio`` = (shortest non-inertial time scale) / (longest inertial one);
    large means inertia acts on time scales nothing else in the run resolves.
    """
    ts = time_scales(params, drive)
    inert = {k: ts[k] for k in ("sqrt(m/k)", "m/nu")}
    other = {k: v for k, v in ts.items() if k not in inert}
    ki = max(inert, key=inert.get)
    ko = min(other, key=other.get)
    if inert[ki] == 0:
        return math.inf, ki, ko
    return other[ko] / inert[ki], ki, ko
