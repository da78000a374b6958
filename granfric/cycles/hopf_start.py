r"""Hopf points of steady sliding along any parameter of a model file, and the first cycle born there.

At a Hopf point ``P_H`` the critical pair ``alpha(P) +- i omega`` of steady sliding crosses the
imaginary axis (:func:`hopf_points`: sign changes on a grid, then Brent's method).  The normal form
there (:func:`granfric.analysis.lyapunov.lyapunov_core`: ``omega``, the unit eigenvector ``q``,
``l1 = Re c1 / omega``) gives the small cycles :math:`y(t) = y^*(P) + 2\,\mathrm{Re}(w\,q)` of
radius (Eq. H1)

.. math:: |w|^2 = -\alpha(P) / (\omega\, l_1),

which exist where ``alpha l1 < 0``: on the side where steady sliding is stable when ``l1 > 0``
(subcritical, the cycles unstable) and on the unstable side when ``l1 < 0``.  Their spring-force
swing is ``A = 4 k |q_s| |w|``, so the branch is ``P - P_H = c A^2`` to leading order (Eq. H2) with
``c = -omega l1 / (alpha' (4 k |q_s|)^2)``, ``alpha' = d alpha / dP``.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cache

import numpy as np

from granfric.analysis.hopf import jacobian_at, steady_values
from granfric.analysis.lyapunov import lyapunov_core
from granfric.analysis.normal_form import MultilinearForms
from granfric.model.params import ParameterError
from granfric.model.spec import Model, ModelParams

__all__ = ["HopfStart", "critical_real_part", "hopf_points", "hopf_start"]

#: points of the scan of the range for sign changes of the critical real part
HOPF_SCAN_POINTS = 65
#: relative step of the central difference of alpha(P) at a Hopf point
ALPHA_REL_STEP = 1e-6
#: default size of the first cycle: its velocity half-range as a fraction of V
FIRST_AMPLITUDE = 0.02


def critical_real_part(p: ModelParams, name: str, value: float) -> float:
    """``alpha``: the largest real part among the non-real eigenvalues at steady sliding (1/s), at ``name = value``.

    NaN when the spectrum has no complex pair.
    """
    q = p.replace(**{name: float(value)})
    lam = np.linalg.eigvals(jacobian_at(q))
    pairs = lam[np.abs(lam.imag) > 1e-12 * np.abs(lam).max()]
    return float(pairs.real.max()) if pairs.size else math.nan


def hopf_points(p: ModelParams, name: str, lo: float, hi: float, n: int = HOPF_SCAN_POINTS) -> list[float]:
    """The values of ``name`` in ``[lo, hi]`` where ``alpha`` changes sign (a grid of ``n``, then Brent)."""
    from scipy.optimize import brentq

    P = np.geomspace(lo, hi, n) if lo > 0 and hi / lo > 10 else np.linspace(lo, hi, n)
    a = np.array([critical_real_part(p, name, x) for x in P])
    out = [float(x) for x, ai in zip(P, a) if ai == 0.0]
    f = lambda x: critical_real_part(p, name, x)
    for i in range(n - 1):
        if np.isfinite(a[i]) and np.isfinite(a[i + 1]) and a[i] * a[i + 1] < 0:
            out.append(float(brentq(f, P[i], P[i + 1], xtol=1e-300, rtol=4 * np.finfo(float).eps)))
    return sorted(out)


@cache
def _forms(model: Model) -> MultilinearForms:
    return MultilinearForms(model.field(True), model.state_symbols(True), order=3, params=model.parameter_symbols)


@dataclass(frozen=True)
class HopfStart:
    """The normal form at a Hopf point and the first cycle of its branch (SI units).

    Attributes
    ----------
    name : str
        The parameter.
    value : float
        ``P_H``.
    omega, l1 : float
        Frequency (rad/s) and first Lyapunov coefficient there.
    slope : float
        ``alpha' = d Re(lambda) / dP`` (1/s per unit of P).
    coefficient : float
        ``c`` of Eq. H2 (units of P per N^2).
    y_hopf : ndarray
        Steady sliding at ``P_H``.
    side : int
        +1 if the cycles exist for ``P > P_H``, -1 below.
    first_value : float
        The parameter of the first cycle.
    y_first : ndarray
        The normal form's cycle there, on the section ``v = V`` with ``dv/dt > 0``.
    amplitude_v : float
        Its velocity half-range ``2 |w| |q_v|`` (m/s).
    """

    name: str
    value: float
    omega: float
    l1: float
    slope: float
    coefficient: float
    y_hopf: np.ndarray
    side: int
    first_value: float
    y_first: np.ndarray
    amplitude_v: float

    def offset(self, amplitude: float) -> float:
        """``P - P_H`` of the normal form's cycle of spring-force swing ``amplitude`` (N), Eq. H2."""
        return self.coefficient * amplitude * amplitude


def hopf_start(p: ModelParams, name: str, P_H: float, amplitude: float = FIRST_AMPLITUDE) -> HopfStart:
    """The normal form at ``P_H`` and its cycle of velocity half-range ``amplitude V`` (Eq. H1).

    Raises
    ------
    ParameterError
        ``P_H`` is not a Hopf point, or ``l1 = 0`` there (a degenerate point).
    """
    model = p.model
    at = p.replace(**{name: float(P_H)})
    y_H, _route = steady_values(at)
    vals = _forms(model).evaluate_args(*y_H, *at.values())
    res = lyapunov_core(vals[1], vals[2:], tol=1e-6)
    om, l1, err = float(res["omega"]), float(res["l1"]), float(res["l1_err"])
    if int(res["status"]) != 0 or not (math.isfinite(l1) and abs(l1) > 3 * err):
        raise ParameterError(f"{name} = {P_H:.10g}: l1 = {l1:.3g} +- {err:.2g}, a degenerate Hopf point (or none): "
                             "the normal form gives no side for the branch")
    q = np.asarray(res["q"], dtype=complex)
    h = ALPHA_REL_STEP * abs(P_H)
    slope = (critical_real_part(p, name, P_H + h) - critical_real_part(p, name, P_H - h)) / (2 * h)
    r = amplitude * at["V"] / (2 * abs(q[1]))        # |w| for a velocity half-range amplitude V
    P1 = P_H - om * l1 * r * r / slope               # where alpha(P1) = -omega l1 |w|^2
    p1 = p.replace(**{name: P1})
    r1 = math.sqrt(max(-critical_real_part(p, name, P1) / (om * l1), 0.0))
    phase = np.exp(1j * np.angle(-1j / q[1]))        # w q has v-component -i |q_v| r1: on v = V, v rising
    y1 = steady_values(p1)[0] + 2 * r1 * np.real(q * phase)
    coefficient = -om * l1 / (slope * (4 * at["k"] * abs(q[0])) ** 2)
    return HopfStart(name=name, value=float(P_H), omega=om, l1=l1, slope=float(slope), coefficient=float(coefficient),
                     y_hopf=np.asarray(y_H, dtype=float), side=1 if P1 > P_H else -1, first_value=float(P1),
                     y_first=y1, amplitude_v=2 * r1 * abs(q[1]))
