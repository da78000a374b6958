"""User-written expressions parsed into sympy from a restricted namespace.

A model file states its friction law and its evolution laws as text.  That text
is never evaluated as Python: :func:`parse` reads it with :func:`ast.parse`
(parsing only) and builds the sympy expression node by node from a whitelist:

- numbers (decimal literals become exact rationals: ``0.5`` is ``1/2``);
- the names in ``symbols`` (the model's own parameters and state, and the
  spring-slider symbols ``s``, ``v``, ``k``, ``m``, ``V``);
- ``+ - * / **`` and unary ``+ -``;
- calls of the functions in :data:`FUNCTIONS` with positional arguments.

Anything else (attributes, subscripts, keywords, comparisons, lambdas, strings,
``^``) is an :class:`ExpressionError` naming what was found and where.

The input is bounded before any symbolic work, so that no text makes the
parser or the derivations after it run without end:

- at most :data:`MAX_CHARS` characters, :data:`MAX_NODES` terms and
  :data:`MAX_DEPTH` levels of nested operations;
- every literal and every constant subexpression (``10**10**10``,
  ``exp(10**10)``, ``1e-400``, ``log(0)``) is evaluated in floating point as it
  is built and must be a finite real number within the range of a double
  (magnitude at most :data:`FLOAT_MAX`, and not a nonzero value that underflows
  to 0); this is checked before sympy computes the value exactly, so a huge
  integer power is never formed;
- a constant exponent is at most :data:`MAX_EXPONENT` in magnitude when its
  base holds a symbol (``theta**1000`` would hand sympy a polynomial of degree
  1000 to solve) and at most :data:`MAX_CONSTANT_EXPONENT` when the base is a
  constant.

:func:`check_bounded` applies the same bounds to a sympy expression built in
Python.
"""
from __future__ import annotations

import ast
import math
import sys
from collections.abc import Callable, Mapping
from fractions import Fraction

import sympy as sp

from granfric.model.errors import GranfricError

__all__ = ["FLOAT_MAX", "FUNCTIONS", "MAX_CHARS", "MAX_CONSTANT_EXPONENT", "MAX_DEPTH", "MAX_EXPONENT",
           "MAX_NODES", "ExpressionError", "check_bounded", "parse"]

#: longest expression text (characters)
MAX_CHARS = 2000
#: most terms (numbers, names, operations, calls) in one expression
MAX_NODES = 400
#: deepest nesting of operations and calls in one expression
MAX_DEPTH = 24
#: largest magnitude of a constant exponent whose base holds a symbol
MAX_EXPONENT = 12
#: largest magnitude of an exponent of a constant base
MAX_CONSTANT_EXPONENT = 1024
#: largest magnitude of a literal or constant subexpression (that of a double)
FLOAT_MAX = sys.float_info.max
#: smallest magnitude of a nonzero literal or constant subexpression (the smallest normal double)
FLOAT_MIN = sys.float_info.min

#: name -> (sympy function, number of arguments)
FUNCTIONS: dict[str, tuple[Callable[..., sp.Expr], int]] = {
    "log": (sp.log, 1),
    "exp": (sp.exp, 1),
    "sqrt": (sp.sqrt, 1),
    "asinh": (sp.asinh, 1),
    "tanh": (sp.tanh, 1),
}
#: the float companions of :data:`FUNCTIONS`, for constant arguments
_FLOAT_FUNCTIONS: dict[str, Callable[[float], float]] = {
    "log": math.log, "exp": math.exp, "sqrt": math.sqrt, "asinh": math.asinh, "tanh": math.tanh,
}

_BINARY: dict[type, Callable[[sp.Expr, sp.Expr], sp.Expr]] = {
    ast.Add: lambda a, b: a + b,
    ast.Sub: lambda a, b: a - b,
    ast.Mult: lambda a, b: a * b,
    ast.Div: lambda a, b: a / b,
    ast.Pow: lambda a, b: a**b,
}
#: the float companions of :data:`_BINARY`, for constant operands
_FLOAT_BINARY: dict[type, Callable[[float, float], float]] = {
    ast.Add: lambda a, b: a + b,
    ast.Sub: lambda a, b: a - b,
    ast.Mult: lambda a, b: a * b,
    ast.Div: lambda a, b: a / b,
    ast.Pow: lambda a, b: a**b,
}
_RANGE = f"a finite real number of magnitude between {FLOAT_MIN:.3g} and {FLOAT_MAX:.3g}, or 0"


class ExpressionError(GranfricError, ValueError):
    """An expression is not valid model text; the message names what and where."""


def _where(node: ast.AST) -> str:
    return f"at column {getattr(node, 'col_offset', 0) + 1}"


def _snippet(text: str, node: ast.AST) -> str:
    seg = ast.get_source_segment(text, node) or ""
    return seg if len(seg) <= 40 else seg[:37] + "..."


class _Built:
    """A sympy expression under construction and, when it is a constant, its float value."""

    __slots__ = ("expr", "value")

    def __init__(self, expr: sp.Expr, value: float | None):
        self.expr, self.value = expr, value


def _number(node: ast.Constant, text: str) -> _Built:
    value = node.value
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise ExpressionError(f"{value!r} {_where(node)} is not a number")
    literal = _snippet(text, node) or repr(value)
    mantissa = literal.lower().split("e")[0]
    if isinstance(value, int):
        if abs(value) > FLOAT_MAX:
            raise ExpressionError(f"the number {literal} {_where(node)} is outside the float range: need {_RANGE}")
        return _Built(sp.Integer(value), float(value))
    if not math.isfinite(value) or (value == 0 and any(c in "123456789" for c in mantissa)):
        raise ExpressionError(f"the number {literal} {_where(node)} is outside the float range: need {_RANGE}")
    frac = Fraction(repr(value))   # the decimal text as written, exactly
    return _Built(sp.Rational(frac.numerator, frac.denominator), value)


def _constant(what: str, node: ast.AST, compute: Callable[[], float], exact_nonzero: bool) -> float:
    """The float value of a constant subexpression, or an :class:`ExpressionError` when it is not a finite
    real number in the float range (``exact_nonzero``: the exact value is known not to be 0)."""
    try:
        val = compute()
    except (OverflowError, ZeroDivisionError, ValueError, TypeError):
        val = math.nan
    if isinstance(val, complex) or not math.isfinite(val) or (val == 0 and exact_nonzero):
        raise ExpressionError(f"the constant subexpression {what} {_where(node)} is not in the float range: "
                              f"need {_RANGE}")
    return float(val)


def _check_exponent(where: str, base_const: bool, exponent: float | None) -> None:
    if exponent is None:
        return
    bound = MAX_CONSTANT_EXPONENT if base_const else MAX_EXPONENT
    if abs(exponent) > bound:
        what = "a constant base" if base_const else "a base that holds a symbol"
        raise ExpressionError(f"exponent {exponent:.6g}{where} is too large for {what}: "
                              f"need |exponent| <= {bound}")


def _builder(symbols: Mapping[str, sp.Symbol], text: str) -> Callable[[ast.AST], _Built]:
    def binop(node: ast.BinOp) -> _Built:
        if isinstance(node.op, ast.BitXor):
            raise ExpressionError(f"'^' {_where(node)} is not a power: write '**'")
        op = _BINARY.get(type(node.op))
        if op is None:
            raise ExpressionError(f"operator {type(node.op).__name__} {_where(node)} is not allowed")
        left, right = build(node.left), build(node.right)
        a, b = left.value, right.value
        val = None
        if a is not None and b is not None:      # a constant: its float value first (the exact one may be huge)
            fop = _FLOAT_BINARY[type(node.op)]
            nonzero = a != 0 and (isinstance(node.op, ast.Pow) or (b != 0 and isinstance(node.op, ast.Mult | ast.Div)))
            val = _constant(_snippet(text, node), node, lambda: fop(a, b), nonzero)
        if isinstance(node.op, ast.Pow):
            _check_exponent(f" {_where(node)}", a is not None, b)
        return _Built(op(left.expr, right.expr), val)

    def call(node: ast.Call) -> _Built:
        if not isinstance(node.func, ast.Name):
            raise ExpressionError(f"only plain function names may be called ({_where(node)})")
        name = node.func.id
        if name not in FUNCTIONS:
            raise ExpressionError(f"unknown function {name!r} {_where(node)}; allowed: {', '.join(FUNCTIONS)}")
        fn, nargs = FUNCTIONS[name]
        if node.keywords or len(node.args) != nargs:
            raise ExpressionError(f"{name}() takes {nargs} positional argument(s) ({_where(node)})")
        args = [build(a) for a in node.args]
        x = args[0].value
        val = None
        if x is not None:
            val = _constant(_snippet(text, node), node, lambda: _FLOAT_FUNCTIONS[name](x), name == "exp")
        return _Built(fn(*(a.expr for a in args)), val)

    def build(node: ast.AST) -> _Built:
        if isinstance(node, ast.Constant):
            return _number(node, text)
        if isinstance(node, ast.Name):
            if node.id in symbols:
                return _Built(symbols[node.id], None)
            what = "function" if node.id in FUNCTIONS else "symbol"
            raise ExpressionError(f"unknown {what} {node.id!r} {_where(node)}; known symbols: "
                                  f"{', '.join(symbols)}")
        if isinstance(node, ast.BinOp):
            return binop(node)
        if isinstance(node, ast.UnaryOp) and isinstance(node.op, ast.UAdd | ast.USub):
            operand = build(node.operand)
            if isinstance(node.op, ast.UAdd):
                return operand
            return _Built(-operand.expr, None if operand.value is None else -operand.value)
        if isinstance(node, ast.Call):
            return call(node)
        raise ExpressionError(f"{type(node).__name__} {_where(node)} is not allowed in a model expression")

    return build


_SKIP = (ast.expr_context, ast.operator, ast.unaryop)


def _check_size(body: ast.AST) -> None:
    """The bounds on the number of terms and the nesting depth (iterative: no recursion limit)."""
    nodes, deepest, stack = 0, 0, [(body, 1)]
    while stack:
        node, depth = stack.pop()
        nodes += 1
        deepest = max(deepest, depth)
        stack.extend((c, depth + 1) for c in ast.iter_child_nodes(node) if not isinstance(c, _SKIP))
    if nodes > MAX_NODES:
        raise ExpressionError(f"the expression has {nodes} terms (numbers, names, operations, calls): "
                              f"need at most {MAX_NODES}")
    if deepest > MAX_DEPTH:
        raise ExpressionError(f"the expression nests {deepest} levels of operations: need at most {MAX_DEPTH}")


def parse(text: str, symbols: Mapping[str, sp.Symbol]) -> sp.Expr:
    """Parse ``text`` into a sympy expression over ``symbols`` (never evaluated as Python).

    Parameters
    ----------
    text : str
        One expression, e.g. ``"sigma*(mu0 + a*log(v/V0))"``.
    symbols : mapping of str to sympy.Symbol
        The names the expression may use.

    Raises
    ------
    ExpressionError
        For a syntax error (with its column), an unknown symbol or function, a
        construct outside the whitelist, or an input beyond the bounds of the
        module docstring (length, terms, nesting, a number or constant outside
        the float range, an exponent too large).
    """
    if not isinstance(text, str):
        raise ExpressionError(f"an expression must be a string, got {type(text).__name__}")
    text = text.strip()
    if len(text) > MAX_CHARS:
        raise ExpressionError(f"the expression has {len(text)} characters: need at most {MAX_CHARS}")
    try:
        tree = ast.parse(text, mode="eval")
    except SyntaxError as exc:
        raise ExpressionError(f"syntax error at column {exc.offset}: {exc.msg}") from None
    except (RecursionError, MemoryError):
        raise ExpressionError(f"the expression nests too deeply: need at most {MAX_DEPTH} levels") from None
    _check_size(tree.body)
    expr = sp.sympify(_builder(symbols, text)(tree.body).expr)
    check_bounded(expr)
    return expr


def _constant_value(e: sp.Expr) -> complex | None:
    """The value of a constant sympy expression as a complex double, or None when it has none."""
    try:
        val = complex(e.evalf(17))
    except (TypeError, ValueError, OverflowError):
        return None
    return val


def check_bounded(expr: sp.Expr) -> None:
    """Raise :class:`ExpressionError` when ``expr`` breaks a bound of the module docstring.

    Checks every power with a numeric exponent (:data:`MAX_EXPONENT` for a base
    that holds a symbol, :data:`MAX_CONSTANT_EXPONENT` else) and every constant
    subexpression (a finite real double, nonzero ones at least
    :data:`FLOAT_MIN` in magnitude); for an expression built in Python, whose
    numbers :func:`parse` has not seen.
    """
    if sp.count_ops(expr) > MAX_NODES:
        raise ExpressionError(f"the expression has more than {MAX_NODES} operations")
    for pw in expr.atoms(sp.Pow):
        e = pw.exp
        if e.is_Number:
            _check_exponent(f" in {pw}"[:48], not pw.base.free_symbols, float(e))
    for sub in sp.preorder_traversal(expr):
        if sub.free_symbols or not isinstance(sub, sp.Expr):
            continue
        val = _constant_value(sub)
        ok = val is not None and val.imag == 0 and math.isfinite(val.real) and abs(val.real) <= FLOAT_MAX
        if ok and val is not None and val.real != 0 and abs(val.real) < FLOAT_MIN:
            ok = False
        if not ok:
            text = str(sub)
            raise ExpressionError(f"the constant {text if len(text) <= 40 else text[:37] + '...'} is not in the "
                                  f"float range: need {_RANGE}")
