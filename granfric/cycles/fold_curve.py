"""The fold of cycles in the (V, k) plane: the edge of the bistable zone beside k*(V).

On the subcritical part of the Hopf curve ``k = k*(V)`` (Eq. 9, ``l1 > 0``) an unstable cycle is
born at ``V_H`` on the side where steady sliding is stable and grows until the branch turns at
the fold of cycles ``V_F``, where it meets the stable stick-slip cycle: for ``V_H < V < V_F`` at
that ``k`` steady sliding and stick-slip are both stable (the fig:f7 caption's dependence on the
perturbation).  Each point of the curve is a one-parameter continuation in V at fixed ``k`` from
the Hopf point ``V_H(k)``, ended at its first fold (:func:`~granfric.cycles.continuation.
continue_cycles`).
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np

from granfric.analysis.hopf import hopf_summary
from granfric.analysis.numeric import k_star
from granfric.cycles.continuation import continue_cycles
from granfric.model.params import ParameterError, Params

__all__ = ["FoldCurve", "fold_curve"]

#: the continuation at each k looks for the fold in V_H < V < FOLD_SEARCH V_H
FOLD_SEARCH = 1.5


@dataclass(frozen=True)
class FoldCurve:
    """Fold-of-cycles points ``(V_F, k)`` with their Hopf points ``V_H`` (SI units).

    Attributes
    ----------
    k, V_hopf, V_fold : ndarray
        Spring stiffness (N/m), the Hopf velocity ``k*(V_H) = k`` and the fold velocity (m/s);
        NaN where no fold was found (``notes`` says why).
    period, amplitude : ndarray
        Period (s) and spring-force amplitude (N) of the cycle at the fold.
    notes : list of str
    wall_time : float
    """

    k: np.ndarray
    V_hopf: np.ndarray
    V_fold: np.ndarray
    period: np.ndarray
    amplitude: np.ndarray
    notes: list = field(default_factory=list)
    wall_time: float = 0.0

    @property
    def width(self) -> np.ndarray:
        """Relative width of the bistable window ``V_F / V_H - 1``."""
        return self.V_fold / self.V_hopf - 1

    def to_json(self) -> dict:
        """``{"points": [{"k", "V_hopf", "V_fold", "width", "period", "amplitude"}], "notes", "wall_time"}``."""
        def num(x):
            return float(x) if math.isfinite(x) else None
        pts = [dict(k=num(k), V_hopf=num(vh), V_fold=num(vf), width=num(w), period=num(T), amplitude=num(a))
               for k, vh, vf, w, T, a in zip(self.k, self.V_hopf, self.V_fold, self.width, self.period,
                                              self.amplitude)]
        return dict(points=pts, notes=list(self.notes), wall_time=self.wall_time)


def _fold_at(params: Params, V_H: float, k: float, progress) -> tuple[float, float, float, str]:
    p = params.replace(k=float(k))
    res = continue_cycles(p, "V", V_H * (1 - 1e-3), V_H * FOLD_SEARCH, start="hopf", stop_at="fold",
                          progress=progress)
    folds = res.special("fold")
    if not folds:
        return math.nan, math.nan, math.nan, f"k = {k:.6g} N/m: no fold below {FOLD_SEARCH} V_H ({res.branches[0].end})"
    f = folds[0]
    return f.value, f.period, f.amplitude, ""


def fold_curve(params: Params, V, *, progress: bool | None = None) -> FoldCurve:
    """The fold of cycles at the stiffnesses ``k = k*(V)`` of the subcritical Hopf points at ``V``.

    Parameters
    ----------
    params : Params
        Inertial parameters (SI); ``k`` and ``V`` are set per point.
    V : array_like
        Hopf velocities (m/s): each gives ``k = k*(V)`` (Eq. 9); supercritical or degenerate points
        are skipped with a note.
    progress : bool, optional
        tqdm bars of the continuations.

    Returns
    -------
    FoldCurve
    """
    t0 = time.perf_counter()
    V = np.atleast_1d(np.asarray(V, dtype=float))
    if V.size == 0 or not np.all(np.isfinite(V) & (V > 0)):
        raise ParameterError(f"V = {V.tolist()}: need finite drive velocities > 0 (m/s)")
    if params.quasistatic:
        raise ParameterError("m = 0: the fold of cycles is computed in the inertial model (m > 0)")
    ks = np.asarray(k_star(params, V=V), dtype=float)
    out = {n: np.full(V.shape, math.nan) for n in ("V_fold", "period", "amplitude")}
    notes = []
    for i, (Vh, k) in enumerate(zip(V, ks)):
        crit = hopf_summary(params.replace(V=float(Vh), k=float(k)), enclose=False)["criticality"]
        if not (k > 0) or crit != "subcritical":
            notes.append(f"V = {Vh:.6g} m/s: the Hopf point is {crit if k > 0 else 'absent'}, no fold of cycles")
            continue
        out["V_fold"][i], out["period"][i], out["amplitude"][i], note = _fold_at(params, Vh, k, progress)
        if note:
            notes.append(note)
    return FoldCurve(k=ks, V_hopf=V.copy(), notes=notes, wall_time=time.perf_counter() - t0, **out)
