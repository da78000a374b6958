"""Hopf points along any parameter, and the first cycle of the branch born there (normal form).

At a Hopf point ``P_H`` the critical pair ``alpha(P) +- i omega`` of the fixed point (Eq. 8)
crosses the imaginary axis.  The normal form (:func:`granfric.analysis.hopf.hopf_eigenvector`)
gives the cycles near it, ``x(t) = x*(P) + 2 Re(w q)``, of radius ``|w| = sqrt(-alpha(P) /
(omega l1))``: they exist where ``alpha l1 < 0``, on the side where the fixed point is stable
when ``l1 > 0`` (subcritical, the cycles unstable) and on the unstable side when ``l1 < 0``.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from granfric.analysis.hopf import hopf_eigenvector
from granfric.analysis.numeric import eigenvalues
from granfric.model.params import ParameterError, Params
from granfric.simulation.state import fixed_point_state

__all__ = ["HopfBranch", "HopfStart", "critical_real_part", "hopf_branch", "hopf_points", "hopf_start"]

#: points of the scan for sign changes of the critical real part
HOPF_SCAN_POINTS = 97
#: default size of the first cycle: its velocity half-range as a fraction of V
FIRST_AMPLITUDE = 0.05


def critical_real_part(params: Params, name: str, value: float) -> float:
    """Real part of the complex eigenvalue pair at the fixed point (NaN without a pair), at ``name = value``."""
    lam = eigenvalues(params.replace(**{name: float(value)}))
    cplx = lam[np.abs(lam.imag) > 1e-12 * np.abs(lam).max()]
    return float(cplx.real.max()) if len(cplx) else math.nan


def _axis(lo: float, hi: float, n: int) -> np.ndarray:
    if lo > 0 and hi / lo > 10:
        return np.geomspace(lo, hi, n)
    return np.linspace(lo, hi, n)


def hopf_points(params: Params, name: str, lo: float, hi: float, n: int = HOPF_SCAN_POINTS) -> list[float]:
    """The values of parameter ``name`` in ``[lo, hi]`` where the critical pair crosses the imaginary axis."""
    from scipy.optimize import brentq

    P = _axis(min(lo, hi), max(lo, hi), n)
    a = np.array([critical_real_part(params, name, x) for x in P])
    out = [float(x) for x, ai in zip(P, a) if ai == 0.0]
    for i in range(n - 1):
        if np.isfinite(a[i]) and np.isfinite(a[i + 1]) and a[i] * a[i + 1] < 0:
            out.append(brentq(lambda x: critical_real_part(params, name, x), P[i], P[i + 1],
                              xtol=1e-15 * abs(P[i]), rtol=4 * np.finfo(float).eps))
    return sorted(out)


@dataclass(frozen=True)
class HopfStart:
    """The Hopf point and the first cycle guess of its branch.

    Attributes
    ----------
    name : str
        The parameter.
    value : float
        Its value at the Hopf point, ``P_H``.
    omega, l1 : float
        Frequency (rad/s) and first Lyapunov coefficient there.
    fixed_point : ndarray (3,)
        The fixed point at ``P_H`` (on the section: its v is V).
    side : int
        +1 if the cycles exist for ``P > P_H``, -1 below.
    first_value : float
        The parameter of the first cycle guess.
    guess : tuple (s0, z0, T)
        The normal form's cycle at ``first_value`` on the section ``v = V``, ``dv/dt > 0``.
    amplitude_v : float
        Its predicted velocity half-range ``2 |w| |q_v|`` (m/s).
    """

    name: str
    value: float
    omega: float
    l1: float
    fixed_point: np.ndarray
    side: int
    first_value: float
    guess: tuple
    amplitude_v: float


def _alpha_slope(params: Params, name: str, P_H: float) -> float:
    h = 1e-6 * abs(P_H)
    return (critical_real_part(params, name, P_H + h) - critical_real_part(params, name, P_H - h)) / (2 * h)


@dataclass(frozen=True)
class HopfBranch:
    """The normal form's branch of cycles at a Hopf point: ``P - P_H = coefficient * A**2`` to leading order.

    ``A`` is the cycle's spring-force swing ``k (s_max - s_min) = 4 k |q_s| |w|`` (N), the radius from
    ``|w|^2 = -alpha / (omega l1)`` with ``alpha = slope (P - P_H)``; the next term is of relative
    order ``A**2``.

    Attributes
    ----------
    name : str
    value : float
        ``P_H``.
    omega, l1 : float
    slope : float
        ``d Re(lambda) / dP`` of the critical pair (1/s per unit of P).
    coefficient : float
        ``-omega l1 / (slope (4 k |q_s|)**2)`` (units of P per N^2).
    """

    name: str
    value: float
    omega: float
    l1: float
    slope: float
    coefficient: float

    def offset(self, amplitude: float) -> float:
        """``P - P_H`` of the normal form's cycle of force swing ``amplitude`` (N)."""
        return self.coefficient * amplitude * amplitude


def hopf_branch(params: Params, name: str, P_H: float) -> HopfBranch:
    """The normal form's ``P(A)`` at the Hopf point ``P_H`` (:class:`HopfBranch`)."""
    at = params.replace(**{name: float(P_H)})
    nf = hopf_eigenvector(at)
    slope = _alpha_slope(params, name, P_H)
    coef = -nf["omega"] * nf["l1"] / (slope * (4 * at.k * abs(nf["q"][0])) ** 2)
    return HopfBranch(name=name, value=float(P_H), omega=float(nf["omega"]), l1=float(nf["l1"]), slope=float(slope),
                      coefficient=float(coef))


def hopf_start(params: Params, name: str, P_H: float, amplitude: float = FIRST_AMPLITUDE) -> HopfStart:
    """The normal-form cycle at the parameter where its velocity half-range is ``amplitude`` V.

    Raises
    ------
    ParameterError
        ``P_H`` is not a Hopf point, or ``l1 = 0`` there (a degenerate point).
    """
    at = params.replace(**{name: float(P_H)})
    nf = hopf_eigenvector(at)
    q, om, l1 = nf["q"], nf["omega"], nf["l1"]
    if not (math.isfinite(l1) and abs(l1) > 3 * nf["l1_err"]):
        raise ParameterError(f"l1 = {l1:.3g} +- {nf['l1_err']:.2g} at {name} = {P_H:.9g}: a degenerate Hopf point, "
                             "the normal form does not give the side of the branch")
    r = amplitude * at.V / (2 * abs(q[1]))        # radius |w| for a velocity half-range amplitude * V
    alpha = -om * l1 * r * r                        # Re(lambda) where that cycle exists
    dP = alpha / _alpha_slope(params, name, P_H)
    P1 = P_H + dP
    p1 = params.replace(**{name: P1})
    r1 = math.sqrt(max(-critical_real_part(params, name, P1) / (om * l1), 0.0))
    th = np.angle(-1j / q[1])                       # w q has v-component -i |q_v| r: on v = V with v rising
    x = fixed_point_state(p1) + 2 * r1 * np.real(q * np.exp(1j * th))
    return HopfStart(name=name, value=float(P_H), omega=om, l1=l1, fixed_point=nf["fixed_point"],
                     side=1 if dP > 0 else -1, first_value=float(P1),
                     guess=(float(x[0]), float(x[2]), 2 * math.pi / om),
                     amplitude_v=2 * r1 * abs(q[1]))
