"""LaTeX of sympy expressions as the paper writes them, broken over lines to fit a page.

:func:`tex` prints with the paper's symbols (``\\tilde\\beta``, ``\\tilde{z_m}``,
``\\tilde l`` for the dimensionless symbols of Sec. II).  :class:`Layout` turns
one result into the rows of an ``align*`` environment no wider than a given
width: a sum too long for a line is split between its terms, and a product
too long for a line gets its longest factors named (``P_1``, ``P_2``, ...), each
defined below it and itself split over lines.  Widths are estimated from the
LaTeX text by :func:`tex_width`, in units of an average italic letter.
"""
from __future__ import annotations

import re
from functools import lru_cache

import sympy as sp

from granfric.model.equations import TILDE, TILDE_STATE

__all__ = ["SYMBOL_NAMES", "Layout", "tex", "tex_width"]


def _tilde(sym: sp.Symbol) -> str:
    base = sp.Symbol(sym.name.rstrip("~"))
    return f"\\tilde{{{sp.latex(base)}}}"


#: LaTeX of the dimensionless symbols (``beta~`` -> ``\tilde{\beta}``, ``z_m~`` -> ``\tilde{z_{m}}``)
SYMBOL_NAMES: dict[sp.Symbol, str] = {sym: _tilde(sym) for sym in (*TILDE.values(), *TILDE_STATE)}


def tex(expr, **settings) -> str:
    """LaTeX of ``expr`` with the paper's symbols (``settings`` go to :func:`sympy.latex`)."""
    if settings:
        return sp.latex(expr, symbol_names=SYMBOL_NAMES, **settings)
    return _tex(sp.sympify(expr))


@lru_cache(maxsize=4096)
def _tex(expr) -> str:
    return sp.latex(expr, symbol_names=SYMBOL_NAMES)


_COMMAND = re.compile(r"\\([A-Za-z]+|.)")
#: commands whose argument is printed at its own width
_WRAPPERS = {"tilde", "dot", "ddot", "hat", "bar", "mathrm", "operatorname", "mathit", "text", "sqrt", "overline"}
_SPACES = {",": 0.3, ";": 0.5, ":": 0.4, "!": -0.3, "quad": 3.0, "qquad": 6.0}
_BINARY = {"cdot": 2.2, "times": 2.2, "pm": 2.2, "leq": 2.6, "geq": 2.6, "neq": 2.6, "approx": 2.6}


def _group(s: str, i: int) -> tuple[str, int]:
    """The brace group starting at ``s[i] == '{'``: its content and the index after it."""
    depth = 0
    j = i
    while j < len(s):
        if s[j] == "\\":
            j += 2
            continue
        depth += {"{": 1, "}": -1}.get(s[j], 0)
        if depth == 0:
            return s[i + 1:j], j + 1
        j += 1
    raise ValueError(f"unbalanced braces in {s!r}")


def _argument(s: str, i: int) -> tuple[str, int]:
    """One TeX argument at ``s[i]`` (a group, a command or a character) and the index after it."""
    while i < len(s) and s[i] == " ":
        i += 1
    if i >= len(s):
        return "", i
    if s[i] == "{":
        return _group(s, i)
    m = _COMMAND.match(s, i)
    if m:
        return m.group(0), m.end()
    return s[i], i + 1


def _command_width(name: str, s: str, i: int) -> tuple[float, int]:
    """Width of the command ``\\name`` whose arguments start at ``s[i]``, and the index after them."""
    if name == "frac":
        num, i = _argument(s, i)
        den, i = _argument(s, i)
        return max(tex_width(num), tex_width(den)) + 0.4, i
    if name in ("left", "right"):
        delim, i = _argument(s, i)
        return (0.0 if delim == "." else 0.8), i
    if name in _WRAPPERS:
        arg, i = _argument(s, i)
        return tex_width(arg) + (1.0 if name == "sqrt" else 0.0), i
    if name in _SPACES:
        return _SPACES[name], i
    return _BINARY.get(name, 1.0), i


def tex_width(s: str) -> float:
    """Estimated width of the math-mode LaTeX ``s``, in average italic letters (about 5 pt at 10 pt)."""
    w, i = 0.0, 0
    while i < len(s):
        c = s[i]
        if c == "\\":
            m = _COMMAND.match(s, i)
            assert m is not None
            dw, i = _command_width(m.group(1), s, m.end())
            w += dw
            continue
        if c in "^_":
            arg, i = _argument(s, i + 1)
            w += 0.7 * tex_width(arg)
            continue
        if c == "{":
            arg, i = _group(s, i)
            w += tex_width(arg)
            continue
        w += {"+": 2.2, "-": 2.2, "=": 2.6, "<": 2.6, ">": 2.6, "(": 0.7, ")": 0.7, "[": 0.7, "]": 0.7,
              ",": 0.5, " ": 0.0, "&": 0.0, "}": 0.0}.get(c, 1.0)
        i += 1
    return w


def _signed(term: sp.Expr) -> tuple[str, sp.Expr]:
    """``("-", -term)`` when ``term`` prints with a leading minus, else ``("+", term)``."""
    return ("-", -term) if term.could_extract_minus_sign() else ("+", term)


class Layout:
    """Rows of an ``align*`` environment for one result, no wider than ``width``.

    Parameters
    ----------
    width : float
        Available width in the units of :func:`tex_width`.
    prefix : str
        Name of the auxiliary sub-expressions (``P`` gives ``P_1, P_2, ...``).
    """

    #: width of the continuation indent ``&\\quad``
    INDENT = 4.0

    def __init__(self, width: float, prefix: str = "P"):
        self.width = width
        self.prefix = prefix
        self.aux: dict[sp.Expr, sp.Symbol] = {}

    def fits(self, expr, width: float) -> bool:
        return tex_width(tex(expr)) <= width

    def rows(self, lhs: str, expr, rel: str = "=") -> list[str]:
        """Rows ``lhs &= ...`` (and ``&\\quad + ...``) showing ``expr``; long factors are named in :attr:`aux`."""
        avail = self.width - tex_width(lhs) - 2.6
        if self.fits(expr, avail):
            return [f"{lhs} &{rel} {tex(expr)}"]
        if isinstance(expr, sp.Add):
            return self._sum_rows(lhs, rel, expr, avail)
        short = self.shorten(expr, avail)
        if isinstance(short, sp.Add):
            return self._sum_rows(lhs, rel, short, avail)
        return [f"{lhs} &{rel} {tex(short)}"]

    def shorten(self, expr, width: float):
        """``expr`` with its widest sum factors replaced by named symbols until it fits ``width``."""
        factors = list(sp.Mul.make_args(expr))
        sums = [i for i, f in enumerate(factors) if isinstance(f.as_base_exp()[0], sp.Add)]
        sums.sort(key=lambda i: -tex_width(tex(factors[i])))
        for i in sums:
            if self.fits(sp.Mul(*factors), width):
                break
            base, exp = factors[i].as_base_exp()
            factors[i] = self.name(base) ** exp
        return sp.Mul(*factors)

    def name(self, expr) -> sp.Symbol:
        """The auxiliary symbol standing for ``expr`` (a new one the first time)."""
        if expr not in self.aux:
            self.aux[expr] = sp.Symbol(f"{self.prefix}_{len(self.aux) + 1}")
        return self.aux[expr]

    def _sum_rows(self, lhs: str, rel: str, expr: sp.Add, avail: float) -> list[str]:
        """Rows of the sum ``expr`` split between its terms: ``avail`` on the first row, less the indent after."""
        line_width = avail - self.INDENT
        rows: list[list[str]] = [[]]
        used = 0.0
        for k, term in enumerate(expr.as_ordered_terms()):
            sign, body = _signed(term)
            if not self.fits(body, line_width - 2.2):
                body = self.shorten(body, line_width - 2.2)
            piece = f"\\left({tex(body)}\\right)" if isinstance(body, sp.Add) else tex(body)
            text = piece if (k == 0 and sign == "+") else f"{sign} {piece}"
            w = tex_width(text)
            if rows[-1] and used + w > (avail if len(rows) == 1 else line_width):
                rows.append([])
                used = 0.0
            rows[-1].append(text)
            used += w
        return [f"{lhs} &{rel} {' '.join(rows[0])}"] + [f"&\\quad {{}}{' '.join(r)}" for r in rows[1:]]

    def aux_rows(self) -> list[str]:
        """Rows defining every auxiliary symbol, in order (defining one may name further ones)."""
        out: list[str] = []
        done = 0
        while done < len(self.aux):
            expr, sym = list(self.aux.items())[done]
            out += self.rows(tex(sym), expr)
            done += 1
        return out
