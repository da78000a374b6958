"""The paper's sections of the LaTeX export: every closed form of its derivation, in the paper's notation.

Each result the paper prints carries the paper's equation number (``\\tag{9}``);
the others are named by their paragraph.  Long expressions are broken over
lines by :class:`granfric.model.texlayout.Layout`.  Only ``amsmath``,
``amssymb`` and ``geometry`` are used (all in Debian's ``texlive-latex-base``).
"""
from __future__ import annotations

from dataclasses import dataclass

import sympy as sp

from granfric.model.derivation import Derivation, derive
from granfric.model.equations import PARAM_SYMBOLS, dimensionless_field, field, state_symbols
from granfric.model.paper import EQ4_6, EQ11, EQ12_PRINTED, ERRATA
from granfric.model.paper_quantities import QUANTITIES, VARIANTS, Variant, paper_equation, reference, unit_of
from granfric.model.params import preset
from granfric.model.texlayout import Layout, tex, tex_width

__all__ = ["WIDTH", "fd_check_eq12", "sections"]

#: usable line width, in the units of :func:`granfric.model.texlayout.tex_width` (A4, 2 cm margins, 10 pt:
#: the page of :data:`granfric.model.export.PREAMBLE`)
WIDTH = 72.0
#: room kept free on a line for an equation tag such as ``(12)``
TAG_ROOM = 6.0

_TITLES = {
    "inertial": r"Inertial model, Eqs.~(1)--(3)",
    "quasistatic": r"Quasi-static model ($m = 0$)",
    "inertial_stress": r"Inertial model with stress-coupled dilatancy, Eq.~(7)",
    "quasistatic_stress": r"Quasi-static model ($m = 0$) with stress-coupled dilatancy, Eq.~(7)",
}

#: paragraph titles of the quantities shown one by one
_NAMES = {
    "k_star": "Critical stiffness",
    "omega_sq": "Hopf frequency",
    "crossing_speed": "Crossing speed",
    "third_eigenvalue": r"Third eigenvalue at $k = k^*$",
    "F_c": "Steady friction",
    "dFc_dV": "Slope of the steady friction",
}

_nu, _eta, _m, _R, _z_m, _beta, _k, _V, _F_d, _A = PARAM_SYMBOLS


@dataclass
class _Row:
    """One displayed result: ``lhs rel expr``, tagged with the paper's equation number or not."""

    lhs: str
    expr: object
    tag: str | None = None
    rel: str = "="


def _display(rows: list[_Row]) -> list[str]:
    """An ``align*`` of ``rows``, then ``where ...`` defining the sub-expressions it had to name."""
    layout = Layout(WIDTH - (TAG_ROOM if any(r.tag for r in rows) else 0.0))
    lines: list[str] = []
    for r in rows:
        got = layout.rows(r.lhs, r.expr, r.rel)
        if r.tag:
            got[-1] += f" \\tag{{{r.tag}}}"
        lines += got
    out = [r"\begin{align*}", " \\\\\n".join(lines), r"\end{align*}"]
    aux = layout.aux_rows()
    if aux:
        out += ["where", r"\begin{align*}", " \\\\\n".join(aux), r"\end{align*}"]
    return out


def _unit(unit: str) -> str:
    """``"m/(N s)"`` -> ``$\\mathrm{m/(N\\,s)}$``."""
    return "$\\mathrm{" + unit.replace(" ", "\\,") + "}$"


def _reference(name: str, var: Variant) -> str:
    """Where the result stands in the paper: its number, or what it generalises."""
    kind, number = reference(name, var)
    if kind == "printed":
        return f"Eq.~({number}) of the paper" + (", corrected (see the erratum)" if name == "dFc_dV" else "")
    if kind == "at A = 0":
        return f"equal to Eq.~({number}) at $A = 0$"
    return "not printed in the paper"


def _paragraph(title: str, text: str) -> str:
    return f"\\paragraph{{{title}.}} {text}".rstrip()


def _field_part(var: Variant) -> list[str]:
    X = state_symbols(var.inertia)
    state = ", ".join(tex(x) for x in X)
    source = "Eqs.~(1), (2) and (7)" if var.stress_coupled else "Eqs.~(1)--(3)"
    how = "" if var.inertia else r", with $v$ from the force balance $k s = F(z, v)$"
    rows = [_Row(f"\\dot{{{tex(x)}}}", e) for x, e in zip(X, field(var.inertia, var.stress_coupled))]
    return [_paragraph("Field", f"In the state $({state})$ with $s = Vt - x${how}, derived from {source}:"),
            *_display(rows)]


def _fixed_point_part(var: Variant, d: Derivation) -> list[str]:
    rows = [_Row(QUANTITIES[n].symbol, d[n], paper_equation(n, var)) for n in ("fp_l", "fp_v", "fp_z", "fp_s")]
    ref = _reference("fp_l", var)
    text = (f"Lengths in $\\mathrm{{m}}$, velocity in $\\mathrm{{m/s}}$; $l_c$, $v_c$, $z_c$: {ref}; "
            "the spring stretch $s_c = l_c + F_d/k$ is not printed in the paper.")
    return [_paragraph("Fixed point", text), *_display(rows)]


def _jacobian_part(var: Variant, d: Derivation) -> list[str]:
    J = d["jacobian"]
    X = [tex(x) for x in state_symbols(var.inertia)]
    text = (f"Rows and columns in the order $({', '.join(X)})$; entry $J_{{ij}} = \\partial \\dot x_i/\\partial x_j$ "
            "in SI units (that of $\\dot x_i$ per unit of $x_j$). Not printed in the paper.")
    cells = [[tex(J[i, j]) for j in range(J.cols)] for i in range(J.rows)]
    columns = [max(tex_width(cells[i][j]) for i in range(J.rows)) for j in range(J.cols)]
    if sum(columns) + 2.0 * J.cols + 4.0 <= WIDTH:
        body = " \\\\[2.5ex] ".join(" & ".join(f"\\displaystyle {c}" for c in row) for row in cells)
        return [_paragraph("Jacobian at the fixed point", text), r"\begin{equation*}",
                r"\setlength{\arraycolsep}{10pt}",
                f"J = \\begin{{pmatrix}} {body} \\end{{pmatrix}}", r"\end{equation*}"]
    rows = [_Row(f"J_{{{i + 1}{j + 1}}}", J[i, j]) for i in range(J.rows) for j in range(J.cols)]
    return [_paragraph("Jacobian at the fixed point", text), *_display(rows)]


def _coefficient_names(d: Derivation) -> dict:
    """``{expression: LaTeX name}`` for the characteristic coefficients ``a_j`` and the Hopf condition ``H``."""
    coeffs = d["charpoly"]
    n = len(coeffs) - 1
    names = {c: f"a_{n - i}" for i, c in enumerate(coeffs) if i > 0}
    names.setdefault(d["hopf_condition"], "H")
    return names


def _charpoly_part(var: Variant, d: Derivation) -> list[str]:
    coeffs = d["charpoly"]
    n = len(coeffs) - 1
    assert coeffs[0] == 1, "the exported characteristic polynomial is monic"
    lam = [r"\lambda" + (f"^{n - i}" if n - i > 1 else "") for i in range(n)]
    poly = " + ".join(f"a_{n - i} {lam[i]}" if i else lam[0] for i in range(n)) + " + a_0"
    text = (f"The eigenvalues $\\lambda$ of $J$ solve $\\det(\\lambda I - J) = {poly} = 0$; "
            f"coefficient of $\\lambda^j$ in $\\mathrm{{1/s}}^{{{n}-j}}$. Not printed in the paper.")
    rows = [_Row(f"a_{n - i}", c) for i, c in enumerate(coeffs) if i > 0]
    return [_paragraph("Characteristic polynomial", text), *_display(rows)]


def _hopf_condition_part(var: Variant, d: Derivation) -> list[str]:
    coeffs = d["charpoly"]
    H = d["hopf_condition"]
    if var.inertia:
        _one, a2, a1, a0 = coeffs
        relation = "a_2 a_1 - a_0" if sp.cancel(H - (a2 * a1 - a0)) == 0 else None
    else:
        relation = "a_1 = -\\operatorname{tr} J" if coeffs[1] == H else None
    unit = unit_of("hopf_condition", var)
    text = (f"The pair of eigenvalues $\\pm i\\omega$ exists where $H = {relation or 'H'}$ vanishes, "
            f"unit {_unit(str(unit))}; the paper solves $H = 0$ for $k$ without printing $H$.")
    if not var.inertia and relation:
        return [_paragraph("Hopf condition", text)]
    return [_paragraph("Hopf condition", text), *_display([_Row("H", H)])]


def _routh_hurwitz_part(var: Variant, d: Derivation) -> list[str]:
    names = _coefficient_names(d)
    conds = d["routh_hurwitz"]
    shown = [names.get(c, f"c_{i + 1}") for i, c in enumerate(conds)]
    text = ("The fixed point is linearly stable if and only if "
            + ", ".join(f"${s} > 0$" for s in shown) + " (Routh--Hurwitz).")
    rows = [_Row(f"c_{i + 1}", c) for i, c in enumerate(conds) if c not in names]
    return [_paragraph("Stability", text), *(_display(rows) if rows else [])]


def _single_part(name: str, var: Variant, d: Derivation) -> list[str]:
    q = QUANTITIES[name]
    title = _NAMES.get(name) or q.description.capitalize()
    text = f"Unit {_unit(str(unit_of(name, var)))}; {_reference(name, var)}."
    return [_paragraph(title, text), *_display([_Row(q.symbol, d[name], paper_equation(name, var))])]


_PARTS = {"fp_l": _fixed_point_part, "jacobian": _jacobian_part, "charpoly": _charpoly_part,
          "hopf_condition": _hopf_condition_part, "routh_hurwitz": _routh_hurwitz_part}
_GROUPED = {"fp_s", "fp_v", "fp_z"}  # shown with fp_l
_ORDER = ("fp_l", "jacobian", "charpoly", "hopf_condition", "routh_hurwitz", "k_star", "omega_sq",
          "crossing_speed", "third_eigenvalue", "F_c", "dFc_dV")


def _variant_section(var: Variant) -> list[str]:
    d = var.derivation()
    out = [f"\\section*{{{_TITLES[var.key]}}}", *_field_part(var)]
    names = [n for n in _ORDER if n in d] + [n for n in d if n not in _ORDER and n not in _GROUPED]
    for name in names:
        part = _PARTS.get(name)
        out += part(var, d) if part else _single_part(name, var, d)
    return out


def _dimensionless_section() -> list[str]:
    lhs = (r"\dot{\tilde{l}}", r"\tilde{m}\,\dot{\tilde{v}}", r"\dot{\tilde{z}}")
    derived = dimensionless_field(False)
    same = all(sp.cancel(a - b) == 0 for a, b in zip(derived, EQ4_6))
    out = [r"\section*{Dimensionless form, Eqs.~(4)--(6)}",
           r"Derived from Eqs.~(1)--(3) by the substitutions of Sec.~II of the paper, with "
           r"$\tilde{l} = \tilde{V}\tilde{t} - \tilde{x} - \tilde{F_d}$ and the dot a derivative in $\tilde{t}$:",
           *_display([_Row(a, e, str(n)) for n, a, e in zip((4, 5, 6), lhs, derived)])]
    if same:
        out.append("Each equals the printed equation identically (the difference simplifies to zero); "
                   f"the paper prints Eq.~(5) as ${lhs[1]} = {tex(EQ4_6[1])}$.")
    coupled = dimensionless_field(True)
    changed = [i for i, (a, b) in enumerate(zip(coupled, derived)) if sp.cancel(a - b) != 0]
    out.append(r"With the stress coupling of Eq.~(7), $\tilde{A} = A k$, "
               + ", ".join(f"Eq.~({4 + i})" for i in changed) + " becomes (not printed in the paper)")
    out += _display([_Row(lhs[i], coupled[i]) for i in changed])
    return out


def _num(x: float, digits: int = 6) -> str:
    """``x`` to ``digits`` significant digits in math-mode LaTeX: ``-31.9114``, ``8 \\times 10^{-6}``."""
    if x != 0 and not 1e-3 <= abs(x) < 1e4:
        mant, exp = f"{x:.{digits - 1}e}".split("e")
        mant = mant.rstrip("0").rstrip(".") if "." in mant else mant
        power = f"10^{{{int(exp)}}}"
        return power if mant == "1" else f"-{power}" if mant == "-1" else f"{mant} \\times {power}"
    return f"{x:.{digits}g}"


def fd_check_eq12(name: str = "dry", step_divisor: int = 10**4) -> dict[str, float]:
    """Central finite difference of the printed Eq. (11) in ``V`` at the preset ``name``, in exact arithmetic.

    The step is ``h = V / step_divisor``.

    Returns the finite difference, the derived slope and the printed Eq. (12) (kg/s),
    the relative difference of the finite difference from the derived slope, and
    the ratio printed/derived.  The preset's values are taken as exact binary
    rationals, so the result does not depend on floating-point rounding.
    """
    vals = {sym: sp.Rational(val) for sym, val in zip(PARAM_SYMBOLS, preset(name).as_dict().values())}
    V0 = vals[_V]
    h = V0 / step_divisor
    F = EQ11.subs({sym: val for sym, val in vals.items() if sym is not _V})
    fd = (F.subs(_V, V0 + h) - F.subs(_V, V0 - h)) / (2 * h)
    derived = derive(True, False)["dFc_dV"].subs(vals)
    printed = EQ12_PRINTED.subs(vals)
    return {"finite_difference": float(fd), "derived": float(derived), "printed": float(printed),
            "relative_difference": float(abs(fd / derived - 1)), "ratio": float(printed / derived),
            "V": float(V0), "h": float(h)}


def _erratum_eq12() -> list[str]:
    derived = derive(True, False)["dFc_dV"]
    group = _beta / _R - _nu / _eta  # the combination whose sign decides the three cases of Sec. IV C
    paren = f"\\left({tex(group, order='rev-lex')}\\right)"
    printed_pref = sp.factor(sp.cancel(EQ12_PRINTED / group))
    derived_pref = sp.factor(sp.cancel(derived / group))
    missing = sp.factor(sp.cancel(derived / EQ12_PRINTED))
    exact = sp.cancel(derived - sp.diff(EQ11, _V)) == 0
    c = fd_check_eq12("dry")
    p = preset("dry").as_dict()
    values = [(sym, p[str(sym)]) for sym in PARAM_SYMBOLS if sym in derived.free_symbols]
    return [
        r"\subsection*{Eq.~(12): the slope of the steady friction}",
        "The paper prints the slope of the steady friction as",
        r"\begin{equation*}", f"\\frac{{dF_c}}{{dV}} = {tex(printed_pref)} {paren} \\tag*{{(12), printed}}",
        r"\end{equation*}",
        f"which lacks the factor ${tex(missing)}$. The derivative of Eq.~(11), "
        f"$F_c = {tex(EQ11)}$, is" + (" identically" if exact else ""),
        r"\begin{equation*}", f"\\frac{{dF_c}}{{dV}} = {tex(derived_pref)} {paren} \\tag*{{(12), derived}}",
        r"\end{equation*}",
        r"Both forms have the unit $\mathrm{kg/s}$, so a dimensional check cannot decide between them. "
        r"Central finite differences of the printed Eq.~(11) do: at the dry parameter set ("
        + ", ".join(f"${tex(sym)} = {_num(val, 4)}$" for sym, val in values) + ", SI units) with the step "
        f"$h = {_num(c['h'], 3)}$ (${_num(c['h'] / c['V'], 3)}\\,V$), in exact rational arithmetic,",
        r"\begin{align*}",
        f"\\frac{{F_c(V + h) - F_c(V - h)}}{{2h}} &= {_num(c['finite_difference'])}\\ \\mathrm{{kg/s}}, \\\\",
        f"\\text{{derived Eq.~(12)}} &= {_num(c['derived'])}\\ \\mathrm{{kg/s}} "
        f"\\quad (\\text{{relative difference }} {_num(c['relative_difference'], 2)}), \\\\",
        f"\\text{{printed Eq.~(12)}} &= {_num(c['printed'])}\\ \\mathrm{{kg/s}} "
        f"\\quad (\\text{{ratio to the derived form }} {c['ratio']:.4g}).",
        r"\end{align*}",
        r"The finite difference follows the derived form. The sign is the same in both, so the paper's three cases "
        r"(Sec.~IV C) are unaffected. The exports below use the derived form.",
    ]


_SPECIAL = {"\\": r"\textbackslash{}", "_": r"\_", "^": r"\^{}", "&": r"\&", "%": r"\%", "#": r"\#",
            "$": r"\$", "~": r"\~{}", "{": r"\{", "}": r"\}"}


def _text(s: str) -> str:
    """Plain text made safe for LaTeX."""
    return "".join(_SPECIAL.get(c, c) for c in s)


def _errata_section() -> list[str]:
    out = [r"\section*{Errata}"]
    for eq, text in ERRATA.items():
        out += _erratum_eq12() if eq == "Eq. (12)" else [f"\\subsection*{{{_text(eq)}}}", _text(text)]
    return out


def sections() -> list[str]:
    """The paper's sections of the LaTeX export of its model files (see the module docstring)."""
    intro = (r"The closed forms of the symbolic model of Lacombe, Zapperi \& Herrmann, \emph{Dilatancy and "
             r"friction in sheared granular media} (2000), derived by sympy from its Eqs.~(1)--(3) and (7) "
             r"(granfric.model.derivation), none typed in. SI units throughout. The state is $(s, v, z)$ with the "
             r"spring stretch $s = Vt - x$ and the paper's $l = s - F_d/k$. Results the paper prints carry its "
             r"equation number; the others are named. Long expressions name their factors $P_1, P_2, \ldots$, "
             r"defined below them.")
    lines = [r"\section*{In the paper's notation}", intro, *_dimensionless_section(), *_errata_section()]
    for var in VARIANTS:
        lines += _variant_section(var)
    return lines
