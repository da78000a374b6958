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
"""
from __future__ import annotations

import ast
from collections.abc import Callable, Mapping
from fractions import Fraction

import sympy as sp

__all__ = ["FUNCTIONS", "ExpressionError", "parse"]

#: name -> (sympy function, number of arguments)
FUNCTIONS: dict[str, tuple[Callable[..., sp.Expr], int]] = {
    "log": (sp.log, 1),
    "exp": (sp.exp, 1),
    "sqrt": (sp.sqrt, 1),
    "asinh": (sp.asinh, 1),
    "tanh": (sp.tanh, 1),
}

_BINARY: dict[type, Callable[[sp.Expr, sp.Expr], sp.Expr]] = {
    ast.Add: lambda a, b: a + b,
    ast.Sub: lambda a, b: a - b,
    ast.Mult: lambda a, b: a * b,
    ast.Div: lambda a, b: a / b,
    ast.Pow: lambda a, b: a**b,
}


class ExpressionError(ValueError):
    """An expression is not valid model text; the message names what and where."""


def _where(node: ast.AST) -> str:
    return f"at column {getattr(node, 'col_offset', 0) + 1}"


def _number(node: ast.Constant) -> sp.Expr:
    value = node.value
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise ExpressionError(f"{value!r} {_where(node)} is not a number")
    if isinstance(value, int):
        return sp.Integer(value)
    frac = Fraction(repr(value))   # the decimal text as written, exactly
    return sp.Rational(frac.numerator, frac.denominator)


def _call(node: ast.Call, build: Callable[[ast.AST], sp.Expr]) -> sp.Expr:
    if not isinstance(node.func, ast.Name):
        raise ExpressionError(f"only plain function names may be called ({_where(node)})")
    name = node.func.id
    if name not in FUNCTIONS:
        raise ExpressionError(f"unknown function {name!r} {_where(node)}; allowed: {', '.join(FUNCTIONS)}")
    fn, nargs = FUNCTIONS[name]
    if node.keywords or len(node.args) != nargs:
        raise ExpressionError(f"{name}() takes {nargs} positional argument(s) ({_where(node)})")
    return fn(*(build(a) for a in node.args))


def _builder(symbols: Mapping[str, sp.Symbol]) -> Callable[[ast.AST], sp.Expr]:
    def build(node: ast.AST) -> sp.Expr:
        if isinstance(node, ast.Constant):
            return _number(node)
        if isinstance(node, ast.Name):
            if node.id in symbols:
                return symbols[node.id]
            what = "function" if node.id in FUNCTIONS else "symbol"
            raise ExpressionError(f"unknown {what} {node.id!r} {_where(node)}; known symbols: "
                                  f"{', '.join(symbols)}")
        if isinstance(node, ast.BinOp):
            if isinstance(node.op, ast.BitXor):
                raise ExpressionError(f"'^' {_where(node)} is not a power: write '**'")
            op = _BINARY.get(type(node.op))
            if op is None:
                raise ExpressionError(f"operator {type(node.op).__name__} {_where(node)} is not allowed")
            return op(build(node.left), build(node.right))
        if isinstance(node, ast.UnaryOp) and isinstance(node.op, ast.UAdd | ast.USub):
            operand = build(node.operand)
            return -operand if isinstance(node.op, ast.USub) else operand
        if isinstance(node, ast.Call):
            return _call(node, build)
        raise ExpressionError(f"{type(node).__name__} {_where(node)} is not allowed in a model expression")

    return build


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
        For a syntax error (with its column), an unknown symbol or function, or a
        construct outside the whitelist of the module docstring.
    """
    if not isinstance(text, str):
        raise ExpressionError(f"an expression must be a string, got {type(text).__name__}")
    try:
        tree = ast.parse(text.strip(), mode="eval")
    except SyntaxError as exc:
        raise ExpressionError(f"syntax error at column {exc.offset}: {exc.msg}") from None
    return sp.sympify(_builder(symbols)(tree.body))
