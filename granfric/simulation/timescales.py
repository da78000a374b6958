"""Time scales of a run, and how far below the others the inertial one lies.

Used to tell when inertia can be dropped (the quasi-static model, ``m = 0``,
gives the same answer faster) by the scenes and the phase diagrams.
"""
from __future__ import annotations

import math
from typing import TYPE_CHECKING

from granfric.model.params import Params

if TYPE_CHECKING:
    from granfric.simulation.drive import Drive

__all__ = ["NEGLIGIBLE_RATIO", "inertia_ratio", "time_scales"]

#: inertia counts as negligible when its time scale is this many times shorter than every other
NEGLIGIBLE_RATIO = 100.0

#: names of the inertial time scales in :func:`time_scales`
INERTIAL_SCALES = ("sqrt(m/k)", "m/nu")


def time_scales(params: Params, drive: Drive | None = None) -> dict[str, float]:
    """Time scales of a run, s: inertial (``sqrt(m/k)``, ``m/nu``) and the others.

    Parameters
    ----------
    params : Params
        The parameters of the run (``params.V`` is its drive velocity unless
        the drive has segments).
    drive : Drive, optional
        The drive protocol (its ``segments`` and ``hold_from``); default
        constant ``params.V``.

    Returns
    -------
    dict of str to float
        ``sqrt(m/k)``, ``m/nu``, the recompaction time ``eta`` (Eq. 3), the
        spring-dashpot time ``nu/k`` (Eq. 2), the time ``R/V`` to slide one
        dilatancy length at the fastest drive velocity and, for a stepped or
        held drive, ``drive steps``: the shortest interval between the start,
        the steps and the hold.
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
        times = {0.0} | {t for t, _ in drive.segments} | ({drive.hold_from} if drive.hold_from else set())
        ts = sorted(times)
        gaps = [b - a for a, b in zip(ts, ts[1:])]
        if gaps:
            out["drive steps"] = min(gaps)
    out["R/V"] = p.R / max(vs)
    return out


def inertia_ratio(params: Params, drive: Drive | None = None) -> tuple[float, str, str]:
    """How far the inertial time scale lies below every other one.

    Parameters
    ----------
    params : Params
    drive : Drive, optional
        As in :func:`time_scales`.

    Returns
    -------
    ratio : float
        (shortest non-inertial time scale) / (longest inertial one); large
        means inertia acts on time scales nothing else in the run resolves
        (``inf`` for ``m = 0``).
    inertial : str
        Name of the longest inertial time scale.
    other : str
        Name of the shortest non-inertial time scale.
    """
    ts = time_scales(params, drive)
    inert = {k: ts[k] for k in INERTIAL_SCALES}
    other = {k: v for k, v in ts.items() if k not in inert}
    ki = max(inert, key=inert.__getitem__)
    ko = min(other, key=other.__getitem__)
    if inert[ki] == 0:
        return math.inf, ki, ko
    return other[ko] / inert[ki], ki, ko
