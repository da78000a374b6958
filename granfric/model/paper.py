"""The paper's printed equations, transcribed verbatim as sympy expressions, and its natural scales.

The transcriptions are *not* used to compute anything: they are the independent
route against which the derived results of :mod:`granfric.model.derivation` are
tested (and, where they disagree, the erratum is documented; see :data:`ERRATA`).
Transcribed from Lacombe, Zapperi & Herrmann (2000), Eqs. (4)-(14).

The paper's scales of the state, in numbers (:func:`compacted_threshold`,
:func:`state_scales`), are the floors of the final-state errors of the
work-precision report (:mod:`granfric.report.work_precision`).
"""
from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from granfric.model.equations import SYMBOLS, TILDE, TILDE_STATE

if TYPE_CHECKING:
    from granfric.model.params import Params

nu, eta, m, R, z_m, beta, k, V, F_d, A = SYMBOLS.values()
_lt, _vt, _zt = TILDE_STATE
_T = TILDE

#: Eqs. (4)-(6): (dl~/dt~, m~ dv~/dt~, dz~/dt~)
EQ4_6 = (
    _T["V"] - _vt,
    _lt + (_zt - _T["z_m"]) * (_vt + _T["beta"]),
    -_zt / _T["eta"] - (_zt - _T["z_m"]) * _vt,
)

#: Eq. (8): fixed point (l_c, v_c, z_c), dimensional
EQ8 = {
    "l": z_m * (V * nu + beta) / (R * k + eta * V * k),
    "v": V,
    "z": z_m * eta * V / (R + eta * V),
}

#: Eq. (9): inertial critical stiffness
EQ9 = -(z_m * nu**2 * eta * R**2 - z_m * nu * eta**2 * R * beta + m * R**3 * nu - m * R**2 * eta * beta
        + 2 * m * R**2 * eta * V * nu - 2 * m * R * eta**2 * V * beta + m * R * eta**2 * V**2 * nu
        - V**2 * m * eta**3 * beta) / (nu * eta**2 * R**2 * (R + eta * V))

#: Eq. (10): quasi-static critical stiffness
EQ10 = (beta / R - nu / eta) * (z_m / (R + eta * V))

#: Eq. (11): steady friction
EQ11 = F_d + z_m * (beta + nu * V) / (R + eta * V)

#: Eq. (12) as printed: slope of the steady friction
EQ12_PRINTED = -(R * eta / (R + eta * V)) * (beta / R - nu / eta)

#: Eq. (13): with beta/R = nu/eta, F = F_s + nu dz/dt with F_s = F_d + nu z_m/eta
EQ13_FS = F_d + nu * z_m / eta

#: Eq. (14): dz/dt = -xdot (z - z_m)/R (the model of the paper's Ref. 4)
def eq14(zz, vv):
    return -vv * (zz - z_m) / R


#: documented disagreements between printed and derived forms
ERRATA = {
    "Eq. (12)": (
        "printed dF_c/dV = -(R eta/(R + eta V)) (beta/R - nu/eta) lacks the factor z_m/(R + eta V); "
        "the derivative of the printed Eq. (11) is dF_c/dV = -z_m R eta/(R + eta V)^2 (beta/R - nu/eta). "
        "The sign, and hence the paper's three cases, are unaffected. Checked by finite differences of Eq. (11)."
    ),
}


def compacted_threshold(params: Params) -> float:
    """``F_0 = F_d + beta z_m / R`` (N): the static friction of the compacted layer (Sec. II)."""
    p = params
    return p.F_d + p.beta * p.z_m / p.R


def state_scales(params: Params, V: float | None = None) -> np.ndarray:
    """The natural sizes of ``(s, v, z)``: ``(F_0/k, V, z_m)`` (m, m/s, m), ``V`` default ``params.V``.

    The scales of the final-state errors of the work-precision report (:mod:`granfric.report.work_precision`).
    """
    p = params
    return np.array([compacted_threshold(p) / p.k, p.V if V is None else float(V), p.z_m])
