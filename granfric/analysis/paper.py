r"""What only the paper has in the Hopf analysis: the quasi-static centre of its model (Sec. IV B).

Quasi-static model (m = 0, state ``(s, z)``).  With :math:`u = z_m - z` the
model is the Liénard equation

.. math::

    \ddot u + \Big(\gamma + \frac{kR}{\nu u}\Big)\dot u
      + \frac{k}{\nu}\Big(V + \frac R\eta\Big)\Big(1 - \frac{u_c}{u}\Big) = 0,
    \qquad \gamma = \frac1\eta - \frac{\beta}{R\nu},\quad u_c = \frac{z_m R}{R + \eta V}.

At :math:`k = k^*_{qs}` (Eq. 10), :math:`F(u) = \int f = c\,H(u)` with
:math:`H = \int h`, :math:`c = \gamma\nu\eta/(k(R + \eta V))`, and the system has the
exact first integral (:func:`quasistatic_first_integral`)

.. math::

    G = (1 + c\,\dot u)\,\exp\!\big(-c\,\dot u - c^2 H(u)\big),\qquad
    H(u) = \frac{k}{\nu}\Big(V + \frac R\eta\Big)\big(u - u_c\ln u\big),

whose level sets around the fixed point are closed: the critical quasi-static
system is a **nonlinear centre**, so every Lyapunov coefficient vanishes (the
paper's "reduces to zero", Sec. IV B, is exact to all orders) and the Hopf
bifurcation of the quasi-static model is degenerate (vertical): the periodic
orbits all exist at the single value k = k*.  The generic route finds the same
by derivation (:func:`granfric.analysis.hopf.planar_l1_vanishes`).
"""
from __future__ import annotations

from dataclasses import replace
from functools import cache
from typing import TYPE_CHECKING

from granfric.analysis.compiled import PAIR_TOL, QS_DEGENERATE, _at_point, _quasistatic_numeric, quasistatic_k_star
from granfric.model.params import ParameterError, Params

if TYPE_CHECKING:
    import sympy as sp

__all__ = ["quasistatic_first_integral", "quasistatic_k_star_symbolic", "quasistatic_l1"]


def quasistatic_k_star_symbolic() -> sp.Expr:
    """k*_qs from the trace condition of the quasi-static Jacobian (Eq. 10), see :func:`granfric.derive`."""
    return _quasistatic()["kstar"]


@cache
def _quasistatic() -> dict:
    """:func:`_quasistatic_numeric` with the symbolic field, fixed point, k*_qs and det J."""
    from granfric.model.derivation import derive
    from granfric.model.equations import field, state_symbols
    st = state_symbols(False)
    d = derive(False, False)  # fixed point, k* from the trace condition (Eq. 10), charpoly
    det = d["charpoly"][-1]  # lambda^2 + a1 lambda + a0 with a0 = det J
    return dict(field=field(False), state=st, fixed_point=dict(zip(st, (d["fp_s"], d["fp_z"]))),
                kstar=d["k_star"], det=det, **_quasistatic_numeric())


def quasistatic_first_integral() -> sp.Expr:
    """Exact first integral G(s, z) of the quasi-static model at k = k*_qs (A = 0).

    ``G = (1 + c u') exp(-c u' - c^2 H(u))`` with ``u = z_m - z``,
    ``u' = -dz/dt`` (a function of s and z through force balance),
    ``c = gamma nu eta / (k (R + eta V))``, ``gamma = 1/eta - beta/(R nu)``,
    ``H(u) = (k/nu) (V + R/eta) (u - u_c ln u)``, ``u_c = z_m R/(R + eta V)``.
    ``dG/dt = 0`` identically when ``k = k*_qs`` (verified symbolically in the
    tests); G has a non-degenerate extremum at the fixed point, so the
    equilibrium is a nonlinear centre.
    """
    import sympy as sp

    from granfric.model.equations import SYMBOLS, field, state_symbols
    S = SYMBOLS
    nu, eta, R, z_m, beta, k, V = (S[n_] for n_ in ("nu", "eta", "R", "z_m", "beta", "k", "V"))
    f = field(False)
    _s, z = state_symbols(False)
    u = z_m - z
    up = -f[1]
    gam = 1 / eta - beta / (R * nu)
    c = gam * nu * eta / (k * (eta * V + R))
    uc = z_m * R / (R + eta * V)
    H = (k / nu) * (V + R / eta) * (u - uc * sp.log(u))
    return (1 + c * up) * sp.exp(-c * up - c**2 * H)


def quasistatic_l1(params: Params, second: bool = False):
    """Numerical l1 (and l2) of the quasi-static model at (k*_qs, params.V) with the generic engine.

    Returns the :class:`granfric.analysis.normal_form.HopfNormalForm` with
    ``degenerate_reason`` set (l1 = 0 by derivation at the exact k*_qs); the
    computed |l1| at the binary point is within its error estimate ``l1_err``.
    """
    from granfric.analysis.normal_form import first_lyapunov_coefficient, second_lyapunov_coefficient
    kq = quasistatic_k_star(params)
    if not kq > 0:
        raise ParameterError(f"no quasi-static Hopf point: k*_qs = {kq:g} N/m <= 0 (need beta/R > nu/eta)")
    at = _at_point(_quasistatic(), params.replace(k=kq, m=0.0))
    fn = second_lyapunov_coefficient if second else first_lyapunov_coefficient
    nf = fn(_quasistatic()["field"], _quasistatic()["state"], at, tol=PAIR_TOL)
    return replace(nf, degenerate_reason=QS_DEGENERATE)
