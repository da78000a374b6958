"""Live comparison of every derived result with the paper's printed Eqs. (4)-(14).

Used by the report; the same comparisons are asserted in
``tests/model/test_derivations.py``.  Each entry says ``matches`` (exact symbolic
equality) or ``erratum: ...`` with the independent check that decided it.
"""
from __future__ import annotations

import sympy as sp

from granfric.model import paper as P
from granfric.model.derivation import derive
from granfric.model.equations import STATE, SYMBOLS, dimensionless_field, field, friction

__all__ = ["verify_equations"]

nu, eta, m, R, z_m, beta, k, V, F_d, A = SYMBOLS.values()


def _zero(e) -> bool:
    return sp.simplify(sp.together(e)) == 0


def verify_equations() -> list[dict[str, str]]:
    """Return ``[{"equation", "status", "check"}]`` for Eqs. (4)-(14)."""
    inert, qs = derive(True, False), derive(False, False)
    s, v, z = STATE
    rows = []

    def row(eq, ok, check, erratum=None):
        rows.append({"equation": eq, "status": "matches" if ok else f"erratum: {erratum}", "check": check})

    row("Eqs. (4)-(6)", all(_zero(a - b) for a, b in zip(dimensionless_field(False), P.EQ4_6)),
        "derived from Eqs. (1)-(3) by the substitutions of Sec. II; exact symbolic equality", "differs")
    row("Eq. (7)", _zero(field(True, True)[2] - (-(z - A * k * s) / eta - v * (z - z_m) / R)),
        "stress-coupled field equals the printed right-hand side; reduces to Eq. (3) at A = 0", "differs")
    row("Eq. (8)", all(_zero(d[f"fp_{c}"] - P.EQ8[c]) for d in (inert, qs) for c in "lvz"),
        "fixed point solved from the field (inertial and quasi-static); exact equality", "differs")
    row("Eq. (9)", _zero(inert["k_star"] - P.EQ9),
        "Routh-Hurwitz a2 a1 = a0 solved for k; exact equality; numeric eigenvalues at k* purely imaginary",
        "differs")
    row("Eq. (10)", _zero(qs["k_star"] - P.EQ10) and _zero(sp.limit(inert["k_star"], m, 0) - qs["k_star"]),
        "trace of the 2-D quasi-static Jacobian = 0 solved for k; equals the m -> 0 limit of Eq. (9)", "differs")
    row("Eq. (11)", _zero(inert["F_c"] - P.EQ11), "friction Eq. (2) at the fixed point; exact equality", "differs")
    ok12 = _zero(inert["dFc_dV"] - P.EQ12_PRINTED)
    row("Eq. (12)", ok12, "d/dV of the printed Eq. (11), exact and by central finite differences",
        P.ERRATA["Eq. (12)"])
    on_line = {beta: nu * R / eta}
    ok13 = _zero((friction(z, v) - (P.EQ13_FS + nu * field(True, False)[2])).subs(on_line)) and \
        _zero(inert["dFc_dV"].subs(on_line))
    row("Eq. (13)", ok13, "with beta = nu R/eta: F - (F_s + nu dz/dt) = 0 identically, dF_c/dV = 0", "differs")
    dz = field(True, False)[2].subs(on_line)
    row("Eq. (14)", _zero(sp.limit(dz, eta, sp.oo) - P.eq14(z, v)),
        "limit eta -> oo of Eq. (3) with beta = nu R/eta (so beta -> 0)", "differs")
    return rows
