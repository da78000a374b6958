"""Presentation MathML of sympy expressions, for HTML pages (MathML Core, no script).

:func:`mathml` prints an expression (or ``lhs = rhs``) with sympy's
presentation printer (:mod:`sympy.printing.mathml`) and wraps it in a
``<math>`` element.  Two adjustments make the output render in browsers that
implement MathML Core (Chromium, Firefox):

- symbols whose name ends in ``~`` (the dimensionless variables of Sec. II,
  :data:`granfric.model.equations.TILDE`) are drawn with a tilde accent;
- the differential ``&dd;`` (U+2146, missing from common fonts) is an upright
  ``d`` (with ``d t^n`` in the denominator of an n-th derivative), and the
  other named character references (``&InvisibleTimes;``) become numeric
  ones, so the markup does not depend on the HTML entity table.
"""
from __future__ import annotations

import html
import re
from functools import cache

__all__ = ["mathml"]

_ENTITY = re.compile(r"&([A-Za-z][A-Za-z0-9]*);")


def _numeric_entities(markup: str) -> str:
    """Replace every named character reference by its numeric form (``&lt;`` and friends kept)."""
    def repl(m: re.Match) -> str:
        name = m.group(1)
        if name in ("lt", "gt", "amp", "quot", "apos"):
            return m.group(0)
        char = html.unescape(m.group(0))
        if char == m.group(0):
            raise ValueError(f"unknown character reference {m.group(0)!r} in MathML output")
        return "".join(f"&#{ord(c)};" for c in char)
    return _ENTITY.sub(repl, markup)


@cache
def _printer_class():
    """A presentation printer that draws ``name~`` symbols as ``name`` with a tilde accent."""
    import sympy as sp
    from sympy.printing.mathml import MathMLPresentationPrinter

    class _Printer(MathMLPresentationPrinter):
        def _print_Symbol(self, sym, style="plain"):
            if not sym.name.endswith("~"):
                return super()._print_Symbol(sym, style)
            over = self.dom.createElement("mover")
            over.setAttribute("accent", "true")
            over.appendChild(super()._print_Symbol(sp.Symbol(sym.name[:-1]), style))
            tilde = self.dom.createElement("mo")
            tilde.appendChild(self.dom.createTextNode("~"))
            over.appendChild(tilde)
            return over

    return _Printer


_D = '<mi mathvariant="normal">d</mi>'
#: sympy prints the denominator of d^n x/dt^n as d^n t
_DENOMINATOR = re.compile(re.escape(f"<msup>{_D}<mn>") + r"(\d+)</mn></msup><mi>([^<]+)</mi>")


def _inner(expr) -> str:
    # the differential d of sympy's derivatives: an upright d (U+2146 has no glyph in common fonts)
    out = _printer_class()().doprint(expr).replace("<mo>&dd;</mo>", _D)
    return _DENOMINATOR.sub(lambda m: f"{_D}<msup><mi>{m.group(2)}</mi><mn>{m.group(1)}</mn></msup>", out)


def mathml(expr, lhs=None, *, display: bool = True, label: str | None = None) -> str:
    """``<math>`` markup of ``expr`` (or of ``lhs = expr``), presentation MathML.

    Parameters
    ----------
    expr : sympy expression, sympy.Eq, or str
        What to print; a string is printed as an identifier (for a left-hand
        side such as ``"k*"``).
    lhs : sympy expression or str, optional
        Printed before ``=``.
    display : bool
        Block (``display="block"``) or inline math.
    label : str, optional
        An equation label such as ``"(9)"``, printed after the expression.

    Returns
    -------
    str
        One ``<math>`` element, with numeric character references only.
    """
    parts = []
    if lhs is not None:
        parts += [_side(lhs), "<mo>=</mo>"]
    parts.append(_side(expr))
    if label:
        parts += ["<mspace width=\"2em\"></mspace>", f"<mtext>{html.escape(label)}</mtext>"]
    mode = "block" if display else "inline"
    return _numeric_entities(f'<math xmlns="http://www.w3.org/1998/Math/MathML" display="{mode}">'
                             f"<mrow>{''.join(parts)}</mrow></math>")


def _side(x) -> str:
    if isinstance(x, str):
        return f"<mi>{html.escape(x)}</mi>"
    return _inner(x)
