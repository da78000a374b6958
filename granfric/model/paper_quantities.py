"""What the exports contain: the model variants and, for every derived quantity, its name, unit and equation.

Shared by the LaTeX (:mod:`granfric.model.paper_tex`), Python
(:mod:`granfric.model.paper_py`) and JSON (:mod:`granfric.model.export`) writers.
Units are SI strings (``kg``, ``m``, ``s``, ``N``, ``rad``; a space multiplies,
``/`` divides, ``^`` raises), checked against the dimensions of the derived
expressions by ``tests/model/test_exports.py``.
"""
from __future__ import annotations

from dataclasses import dataclass
from functools import cache

import sympy as sp

from granfric.model.derivation import Derivation, derive
from granfric.model.equations import PARAM_SYMBOLS, SYMBOLS, state_symbols
from granfric.model.params import PARAM_INFO

__all__ = ["ARGUMENTS", "QUANTITIES", "VARIANTS", "Quantity", "Variant", "closed_forms", "paper_equation", "reference",
           "unit_of"]


@dataclass(frozen=True)
class Variant:
    """One model variant: its key (suffix of the exported names), switches and title."""

    key: str
    inertia: bool
    stress_coupled: bool
    title: str

    def derivation(self) -> Derivation:
        """The derived closed forms of this variant (:func:`granfric.model.derivation.derive`)."""
        return derive(self.inertia, self.stress_coupled)


VARIANTS = (
    Variant("inertial", True, False, "Inertial model, Eqs. (1)-(3)"),
    Variant("quasistatic", False, False, "Quasi-static model (m = 0)"),
    Variant("inertial_stress", True, True, "Inertial model with stress-coupled dilatancy, Eq. (7)"),
    Variant("quasistatic_stress", False, True, "Quasi-static model with stress-coupled dilatancy, Eq. (7)"),
)

#: argument names of every exported function, with their SI units, in the canonical order
ARGUMENTS: tuple[tuple[str, str], ...] = tuple((str(sym), PARAM_INFO[str(sym)][0]) for sym in PARAM_SYMBOLS)


@dataclass(frozen=True)
class Quantity:
    """A derived quantity: what it is, how the paper writes it, where the paper derives it."""

    name: str
    description: str
    symbol: str
    section: str
    unit: str = ""


class _Catalog(dict):
    """``{name: Quantity}``; a derived quantity missing here is an error saying what to add."""

    def __missing__(self, name: str):
        raise KeyError(f"derived quantity {name!r} has no entry in granfric.model.paper_quantities.QUANTITIES: "
                       "add its description, LaTeX symbol, section and unit there")


QUANTITIES: dict[str, Quantity] = _Catalog({q.name: q for q in (
    Quantity("fp_s", "fixed-point spring stretch s_c = l_c + F_d/k", "s_c", "Sec. IV A", "m"),
    Quantity("fp_l", "fixed-point elongation l_c", "l_c", "Sec. IV A", "m"),
    Quantity("fp_v", "fixed-point velocity v_c", "v_c", "Sec. IV A", "m/s"),
    Quantity("fp_z", "fixed-point dilatancy z_c", "z_c", "Sec. IV A", "m"),
    Quantity("jacobian", "Jacobian of the field at the fixed point", "J", "Sec. IV A"),
    Quantity("charpoly", "coefficients of the monic characteristic polynomial (highest power first)",
             "p(\\lambda)", "Sec. IV A"),
    Quantity("routh_hurwitz", "Routh-Hurwitz conditions (the fixed point is stable iff all are > 0)",
             "\\mathrm{RH}", "Sec. IV A"),
    Quantity("hopf_condition", "Hopf condition H (zero on the bifurcation surface)", "H", "Sec. IV A"),
    Quantity("k_star", "critical stiffness k*", "k^*", "Sec. IV A, IV B", "N/m"),
    Quantity("third_eigenvalue", "real eigenvalue at k = k*", "\\lambda_3", "Sec. IV A", "1/s"),
    Quantity("omega_sq", "squared Hopf angular frequency at k = k*", "\\omega^2", "Sec. IV A", "rad^2/s^2"),
    Quantity("crossing_speed", "crossing speed d Re(lambda)/dk at k = k*",
             "\\left.\\frac{\\partial\\,\\mathrm{Re}\\,\\lambda}{\\partial k}\\right|_{k = k^*}", "Sec. IV A",
             "m/(N s)"),
    Quantity("F_c", "steady friction F_c(V)", "F_c", "Sec. IV C", "N"),
    Quantity("dFc_dV", "slope dF_c/dV of the steady friction", "\\frac{dF_c}{dV}", "Sec. IV C", "kg/s"),
)})


def paper_equation(name: str, variant: Variant) -> str | None:
    """The paper's equation number of ``name`` in ``variant`` (``"9"``), or None where the paper prints none.

    The paper prints its closed forms for Eqs. (1)-(3) only: Eq. (8) the fixed
    point, Eqs. (9)/(10) the critical stiffness with/without inertia, Eq. (11)
    the steady friction and Eq. (12) its slope (with an erratum, corrected here).
    """
    if variant.stress_coupled:
        return None
    if name in ("fp_l", "fp_v", "fp_z"):
        return "8"
    if name == "k_star":
        return "9" if variant.inertia else "10"
    return {"F_c": "11", "dFc_dV": "12"}.get(name)


def _items(value) -> list:
    if isinstance(value, sp.MatrixBase):
        return list(value)
    return list(value) if isinstance(value, (tuple, list)) else [value]


@cache
def _reduces_at_a0(name: str, inertia: bool) -> bool:
    """True when the stress-coupled result ``name`` equals the plain one at ``A = 0`` identically."""
    plain, coupled = derive(inertia, False)[name], derive(inertia, True)[name]
    return all(sp.cancel(a.subs(SYMBOLS["A"], 0) - b) == 0 for a, b in zip(_items(coupled), _items(plain)))


def reference(name: str, variant: Variant) -> tuple[str, str | None]:
    """Where ``name`` of ``variant`` stands in the paper: ``(kind, equation number)``.

    ``kind`` is ``"printed"`` (the paper prints it as that equation), ``"at A = 0"``
    (a stress-coupled result equal to that equation at ``A = 0``, checked
    symbolically here) or ``"derived"`` (not printed in the paper; number None).
    """
    number = paper_equation(name, variant)
    if number:
        return "printed", number
    plain = paper_equation(name, Variant("", variant.inertia, False, ""))
    if variant.stress_coupled and plain and _reduces_at_a0(name, variant.inertia):
        return "at A = 0", plain
    return "derived", None


def _unit(kg: int, m: int, s: int) -> str:
    """SI unit string of ``kg^kg m^m s^s``: ``"1/s^2"``, ``"kg/s"``, ``"1"``."""
    power = lambda name, e: name if e == 1 else f"{name}^{e}"
    num = " ".join(power(n, e) for n, e in (("kg", kg), ("m", m), ("s", s)) if e > 0)
    den = " ".join(power(n, -e) for n, e in (("kg", kg), ("m", m), ("s", s)) if e < 0)
    if not den:
        return num or "1"
    return f"{num or '1'}/{den}" if " " not in den else f"{num or '1'}/({den})"


def unit_of(name: str, variant: Variant) -> str | list:
    """SI unit of the derived quantity ``name``: a string, or a (nested) list for tuples and the Jacobian.

    The Jacobian entry ``(i, j)`` has the unit of ``x_i`` per second per unit of
    ``x_j`` for the state ``x = (s, v, z)`` (m, m/s, m) or ``(s, z)``; the monic
    characteristic polynomial coefficient of ``lambda^j`` has ``1/s^(n-j)``.
    """
    q = QUANTITIES[name]
    if q.unit:
        return q.unit
    n = len(state_symbols(variant.inertia))
    if name == "jacobian":
        velocity = [0, 1, -1]  # exponents (kg, m, s) of the state entries' units: m, m/s, m
        length = [0, 1, 0]
        units = [length, velocity, length] if variant.inertia else [length, length]
        return [[_unit(0, a[1] - b[1], a[2] - b[2] - 1) for b in units] for a in units]
    coeffs = [_unit(0, 0, -j) for j in range(n + 1)]  # 1, a_{n-1} [1/s], ..., a_0 [1/s^n]
    if name == "charpoly":
        return coeffs
    if name == "routh_hurwitz":  # (a_2, a_0, a_2 a_1 - a_0) or (a_1, a_0)
        return [coeffs[1], coeffs[3], coeffs[3]] if variant.inertia else [coeffs[1], coeffs[2]]
    if name == "hopf_condition":  # a_2 a_1 - a_0, or minus the trace a_1
        return coeffs[3] if variant.inertia else coeffs[1]
    raise KeyError(f"no unit for derived quantity {name!r}")


def closed_forms() -> dict[str, dict[str, object]]:
    """``{variant key: {name: sympy expression}}`` for every variant of :data:`VARIANTS`."""
    return {var.key: dict(var.derivation()) for var in VARIANTS}
