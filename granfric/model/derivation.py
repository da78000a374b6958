"""Linear stability of the model, derived symbolically from :mod:`granfric.model.equations`.

Every result here is produced by sympy from the field of
:func:`granfric.model.equations.field`; none is typed in.  :func:`derive` returns a
:class:`Derivation`, a mapping ``name -> sympy expression``, cached on disk by
:mod:`granfric.model.cache` (invalidated when the model or this module changes).

Names in a derivation (dimensional, SI):

========================  ===========================================================
``fp_s, fp_v, fp_z``      fixed point (Eq. 8): spring stretch, velocity, dilatancy
``fp_l``                  the paper's ``l_c = s_c - F_d/k`` (Eq. 8)
``jacobian``              Jacobian of the field at the fixed point (sympy Matrix)
``charpoly``              monic characteristic polynomial coefficients, highest first
``routh_hurwitz``         tuple of expressions, all > 0 iff the fixed point is stable
``hopf_condition``        expression vanishing on the Hopf surface (``a2 a1 - a0``, or the trace)
``k_star``                critical stiffness solving the Hopf condition (Eq. 9, or Eq. 10)
``omega_sq``              squared Hopf angular frequency at ``k = k_star`` (rad^2/s^2)
``crossing_speed``        d Re(lambda)/dk at ``k = k_star`` (1/s per N/m)
``third_eigenvalue``      real eigenvalue at ``k = k_star`` (inertial case only)
``F_c``, ``dFc_dV``       steady friction (Eq. 11) and its slope (Eq. 12)
========================  ===========================================================
"""
from __future__ import annotations

from collections.abc import Iterator, Mapping

import sympy as sp

from granfric.model import cache as _cache
from granfric.model.equations import SYMBOLS, field, friction, quasistatic_velocity, state_symbols

__all__ = ["LAMBDA", "Derivation", "derive"]

#: eigenvalue symbol of the characteristic polynomial
LAMBDA = sp.Symbol("lambda")

_k, _V, _m = SYMBOLS["k"], SYMBOLS["V"], SYMBOLS["m"]


class Derivation(Mapping):
    """Read-only mapping of named sympy results for one model variant."""

    def __init__(self, inertia: bool, stress_coupled: bool, exprs: dict):
        self.inertia = inertia
        self.stress_coupled = stress_coupled
        self._exprs = dict(exprs)

    def __getitem__(self, key: str):
        try:
            return self._exprs[key]
        except KeyError:
            raise KeyError(f"no derived quantity {key!r}; available: {', '.join(self._exprs)}") from None

    def __iter__(self) -> Iterator[str]:
        return iter(self._exprs)

    def __len__(self) -> int:
        return len(self._exprs)

    def __repr__(self) -> str:
        return f"Derivation(inertia={self.inertia}, stress_coupled={self.stress_coupled}, keys={list(self)})"


def _simp(e):
    """Canonical rational simplification (much cheaper than ``sp.simplify``)."""
    return sp.factor(sp.cancel(sp.together(e)))


def _fixed_point(f, X) -> dict:
    sol = sp.solve(list(f), list(X), dict=True)
    # the physical branch: v = V (the others, if any, are spurious roots of the quasi-static reduction)
    sol = [d for d in sol if all(not _simp(val).has(sp.zoo, sp.nan) for val in d.values())]
    if len(sol) != 1:
        raise AssertionError(f"expected a unique fixed point, found {sol}")
    return {key: _simp(val) for key, val in sol[0].items()}


def _derive_uncached(inertia: bool, stress_coupled: bool) -> dict:
    f = sp.Matrix(field(inertia, stress_coupled))
    X = state_symbols(inertia)
    s, z = X[0], X[-1]
    fp = _fixed_point(f, X)
    out: dict = {}
    out["fp_s"] = fp[s]
    out["fp_z"] = fp[z]
    out["fp_v"] = fp[X[1]] if inertia else _simp(quasistatic_velocity().subs({s: fp[s], z: fp[z]}))
    out["fp_l"] = _simp(fp[s] - SYMBOLS["F_d"] / _k)
    J = f.jacobian(X).subs(fp).applyfunc(_simp)
    out["jacobian"] = J
    poly = sp.Poly(sp.cancel((LAMBDA * sp.eye(len(X)) - J).det()), LAMBDA)
    lead = poly.LC()
    coeffs = tuple(_simp(c / lead) for c in poly.all_coeffs())
    out["charpoly"] = coeffs
    if inertia:
        _one, a2, a1, a0 = coeffs
        H = _simp(a2 * a1 - a0)
        out["routh_hurwitz"] = (a2, a0, H)
    else:
        _one, a1, a0 = coeffs
        H = a1  # minus the trace
        out["routh_hurwitz"] = (a1, a0)
    out["hopf_condition"] = H
    roots = [r for r in sp.solve(sp.numer(sp.together(H)), _k) if not r.is_nonpositive]
    if len(roots) != 1:
        raise AssertionError(f"Hopf condition has {len(roots)} candidate k*: {roots}")
    kstar = _simp(roots[0])
    out["k_star"] = kstar
    if inertia:
        omega_sq = _simp(a1.subs(_k, kstar))
        out["third_eigenvalue"] = _simp(-a2.subs(_k, kstar))
    else:
        omega_sq = _simp(a0.subs(_k, kstar))
    out["omega_sq"] = omega_sq
    # crossing speed d Re(lambda)/dk at lambda = i omega, by implicit differentiation of
    # p(lambda, k) = 0: Re(-p_k / p_lambda) = -(Nr Dr + Ni Di) / (Dr^2 + Di^2)
    p = sum(c * LAMBDA**i for i, c in enumerate(reversed(coeffs)))
    w = sp.Symbol("omega", positive=True)
    N = sp.expand(sp.diff(p, _k).subs(LAMBDA, sp.I * w))
    D = sp.expand(sp.diff(p, LAMBDA).subs(LAMBDA, sp.I * w))
    Nr, Ni = N.as_real_imag()
    Dr, Di = D.as_real_imag()
    # Ni and Di are odd in omega: write them omega * (even part) so only omega^2 remains
    at = lambda e: _simp(sp.expand(e).subs(w**2, omega_sq).subs(_k, kstar))
    nr, ni, dr, di = at(Nr), at(sp.expand(Ni / w)), at(Dr), at(sp.expand(Di / w))
    re = -(nr * dr + omega_sq * ni * di) / (dr**2 + omega_sq * di**2)
    assert not re.has(w), "crossing speed must depend on omega^2 only"
    out["crossing_speed"] = _simp(re)
    Fc = _simp(friction(fp[z], _V))
    out["F_c"] = Fc
    out["dFc_dV"] = _simp(sp.diff(Fc, _V))
    return out


def derive(inertia: bool = True, stress_coupled: bool = False, *, use_cache: bool = True) -> Derivation:
    """Derive fixed point, Jacobian, characteristic polynomial, Hopf data and friction.

    Parameters
    ----------
    inertia : bool
        Inertial model (Eq. 9) or quasi-static limit (Eq. 10).
    stress_coupled : bool
        Include the ``A F_ext`` term of Eq. (7).
    use_cache : bool
        Reuse the on-disk cache (see :mod:`granfric.model.cache`).

    Returns
    -------
    Derivation
        Mapping of named sympy expressions (see the module docstring).
    """
    key = f"stability-inertia{int(bool(inertia))}-A{int(bool(stress_coupled))}"
    if use_cache:
        return Derivation(inertia, stress_coupled,
                          _cache.cached(key, lambda: _derive_uncached(bool(inertia), bool(stress_coupled))))
    return Derivation(inertia, stress_coupled, _derive_uncached(bool(inertia), bool(stress_coupled)))
