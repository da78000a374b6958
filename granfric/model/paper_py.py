"""The paper's part of the Python export: numpy functions, one per closed form of its derivation and variant.

The generated module needs numpy only (no sympy, no granfric).  Every function here
(``paper_<quantity>_<variant>``) takes the ten parameters in the canonical order (SI units), broadcasts them
against each other and returns an array of their broadcast shape (a tuple of
such arrays for tuple-valued results, shape ``(n, n) + shape`` for the
Jacobian).  The code is printed by sympy's numpy printer after
common-subexpression elimination, as :func:`sympy.lambdify` does for
:mod:`granfric.analysis.numeric`.
"""
from __future__ import annotations

import textwrap
from pprint import pformat

import sympy as sp
from sympy.printing.numpy import NumPyPrinter

from granfric.model.equations import PARAM_SYMBOLS
from granfric.model.paper import ERRATA
from granfric.model.paper_quantities import ARGUMENTS, QUANTITIES, VARIANTS, Variant, reference, unit_of
from granfric.model.params import preset

__all__ = ["doc", "function_name", "functions", "head"]

_ARG_NAMES = ", ".join(name for name, _ in ARGUMENTS)
_ARG_UNITS = ", ".join(f"{name} [{unit}]" for name, unit in ARGUMENTS)

_HELPERS = '''

def _floats(*args):
    return tuple(numpy.asarray(a, dtype=float) for a in args)


def _broadcast(value, args):
    """``value`` as a float array of the broadcast shape of ``args`` (a numpy scalar for scalar arguments)."""
    shape = numpy.broadcast_shapes(*(a.shape for a in args))
    return numpy.broadcast_to(numpy.asarray(value, dtype=float), shape).copy()[()]


def _matrix(values, n, args):
    """The ``n x n`` matrix of the flat ``values``, shape ``(n, n) + broadcast shape``."""
    entries = [_broadcast(v, args) for v in values]
    return numpy.stack(entries).reshape((n, n) + numpy.shape(entries[0]))
'''


def function_name(name: str, variant: Variant) -> str:
    """Name of the exported function of the derived quantity ``name`` in ``variant``: ``paper_k_star_inertial``."""
    return f"paper_{name}_{variant.key}"


def _reference_text(name: str, variant: Variant) -> str:
    kind, number = reference(name, variant)
    if kind == "printed":
        return f"Eq. ({number}) of the paper" + (", corrected (see ERRATA)" if name == "dFc_dV" else "") + "."
    if kind == "at A = 0":
        return f"Equal to Eq. ({number}) of the paper at A = 0."
    return f"Not printed in the paper ({QUANTITIES[name].section})."


def _unit_text(unit) -> str:
    if isinstance(unit, str):
        return f"[{unit}]"
    return "[" + ", ".join(_unit_text(u)[1:-1] if isinstance(u, list) else u for u in unit) + "]"


def _returns(name: str, variant: Variant, value) -> list[str]:
    unit = unit_of(name, variant)
    if isinstance(value, sp.MatrixBase):
        n = value.rows
        rows = "; ".join(", ".join(r) for r in unit)
        return ["numpy.ndarray", f"    Shape ({n}, {n}) + the broadcast shape; entry [i, j] in [{rows}]."]
    if isinstance(value, tuple):
        return [f"tuple of {len(value)} numpy.ndarray", f"    In {_unit_text(unit)}, each of the broadcast shape."]
    return ["numpy.ndarray", f"    In {_unit_text(unit)}, with the broadcast shape of the parameters."]


def _docstring(name: str, variant: Variant, value) -> list[str]:
    q = QUANTITIES[name]
    flat = value if isinstance(value, tuple) else list(value) if isinstance(value, sp.MatrixBase) else [value]
    used = set().union(*(sp.sympify(v).free_symbols for v in flat))
    unused = [str(s) for s in PARAM_SYMBOLS if s not in used]
    title = variant.title[0].lower() + variant.title[1:]
    about = f"The parameters in SI units: {_ARG_UNITS}; they broadcast against each other."
    if unused:
        about += f" Not used here: {', '.join(unused)}."
    lines = [f'    """{q.description[0].upper() + q.description[1:]} of the {title}.', "",
             f"    {_reference_text(name, variant)}", "", "    Parameters", "    ----------",
             f"    {_ARG_NAMES} : array_like", *textwrap.wrap(about, 110, initial_indent=" " * 8,
                                                               subsequent_indent=" " * 8)]
    lines += ["", "    Returns", "    -------", *("    " + r for r in _returns(name, variant, value)), '    """']
    return lines


def _body(value) -> list[str]:
    """Assignments of the common subexpressions and the return statement."""
    printer = NumPyPrinter({"fully_qualified_modules": True, "allow_unknown_functions": False})
    if isinstance(value, sp.MatrixBase):
        flat, wrap = list(value), lambda e: f"_matrix([{e}], {value.rows}, args)"
    elif isinstance(value, tuple):
        flat, wrap = list(value), lambda e: f"tuple(_broadcast(v, args) for v in ({e},))"
    else:
        flat, wrap = [value], lambda e: f"_broadcast({e}, args)"
    subexprs, reduced = sp.cse([sp.sympify(v) for v in flat])
    lines = [f"    args = _floats({_ARG_NAMES})", f"    {_ARG_NAMES} = args"]
    lines += [f"    {sym} = {printer.doprint(e)}" for sym, e in subexprs]
    lines.append("    return " + wrap(", ".join(printer.doprint(e) for e in reduced)))
    return lines


def _function(name: str, variant: Variant, value) -> list[str]:
    return ["", "", f"def {function_name(name, variant)}({_ARG_NAMES}):", *_docstring(name, variant, value),
            *_body(value)]


def _example() -> list[str]:
    """A doctest on the dry parameter set, its value from sympy."""
    var = VARIANTS[0]
    p = preset("dry").as_dict()
    value = float(var.derivation()["k_star"].subs(dict(zip(PARAM_SYMBOLS, p.values()))))
    args = ", ".join(repr(float(v)) for v in p.values())
    return ["Example: the critical stiffness of Eq. (9) at the paper's dry parameter set::", "",
            f"    >>> round(float({function_name('k_star', var)}({args})), 6)", f"    {round(value, 6)!r}"]


def doc() -> list[str]:
    """The paper's paragraphs of the generated module's docstring: its functions' arguments, names, an example."""
    variants = [f"    _{v.key:<20s} {v.title}" for v in VARIANTS]
    return [
        "In the paper's notation (Lacombe, Zapperi & Herrmann 2000): the functions named paper_<quantity>_<variant>",
        "take the ten parameters of ARGUMENTS, in SI units, in this order:",
        "", f"    {_ARG_UNITS}", "",
        "as scalars or arrays that broadcast against each other; the result has their broadcast shape.",
        "The name of a function ends in its model variant:", "", *variants, "", *_example(),
    ]


def head() -> list[str]:
    """The paper's module-level constants: its argument order with units, its errata."""
    return [f"ARGUMENTS = {pformat(tuple(ARGUMENTS), width=110)}", f"ERRATA = {pformat(ERRATA, width=110)}"]


def functions() -> tuple[list[str], list[str]]:
    """``(names, source lines)`` of the helpers and of one function per derived quantity and variant."""
    names: list[str] = []
    lines: list[str] = [_HELPERS.rstrip("\n")]
    for var in VARIANTS:
        for name, value in var.derivation().items():
            value = tuple(value) if isinstance(value, list) else value
            names.append(function_name(name, var))
            lines += _function(name, var, value)
    return names, lines
