r"""Sympy expressions evaluated in arb ball arithmetic, at run time or from a cached generated module.

:func:`ball_function` prints expressions with sympy's mpmath printer (exact
rationals ``mpf(p)/mpf(q)``, binary floats as exact mantissa/exponent tuples)
and executes the text with ``mpmath`` bound to :data:`ARB`, a namespace of
python-flint constructors and functions: every number and operation becomes an
arb ball, so the result contains the exact value of the expression at the given
(binary) arguments.

:func:`ball_source` gives the same text for a generated module
(:mod:`granfric.analysis.hopf_balls` caches one for the inertial model).
"""
from __future__ import annotations

import inspect
from collections.abc import Callable, Sequence

from flint import arb

from granfric.analysis.enclosure import SparseTensor
from granfric.analysis.lyapunov import multi_indices

__all__ = ["ARB", "ball_function", "ball_source", "forms_index", "nonzero_derivatives", "tensors_from_flat"]


def _ball(x) -> arb:
    return x if isinstance(x, arb) else arb(x)


class _ArbNamespace:
    """What the printed text calls ``mpmath``: exact constructors and ball functions of python-flint."""

    @staticmethod
    def mpf(x) -> arb:
        """An exact ball from an int, a decimal string, or mpmath's ``(sign, man, exp, bc)`` tuple."""
        if isinstance(x, tuple):
            sign, man, exp, _bc = x
            return arb((-man if sign else man, exp))
        return _ball(x)

    @property
    def pi(self) -> arb:
        return arb.pi()

    @property
    def e(self) -> arb:
        return arb(1).exp()

    sqrt = staticmethod(lambda x: _ball(x).sqrt())
    exp = staticmethod(lambda x: _ball(x).exp())
    log = staticmethod(lambda x: _ball(x).log())
    sin = staticmethod(lambda x: _ball(x).sin())
    cos = staticmethod(lambda x: _ball(x).cos())
    tan = staticmethod(lambda x: _ball(x).tan())
    sinh = staticmethod(lambda x: _ball(x).sinh())
    cosh = staticmethod(lambda x: _ball(x).cosh())
    tanh = staticmethod(lambda x: _ball(x).tanh())
    atan = staticmethod(lambda x: _ball(x).atan())
    fabs = staticmethod(lambda x: abs(_ball(x)))

    @staticmethod
    def ipow(x, n: int):
        """``x**n`` for an integer n by multiplications (arb's ``**`` is NaN on a ball centred at 0)."""
        x = _ball(x)
        if n < 0:
            return 1 / _ArbNamespace.ipow(x, -n)
        out, base = arb(1), x
        while n:
            if n & 1:
                out = out * base
            base, n = base * base, n >> 1
        return out


#: the namespace bound to the name ``mpmath`` in printed ball code
ARB = _ArbNamespace()


def _printer():
    from sympy.printing.pycode import MpmathPrinter

    class BallPrinter(MpmathPrinter):
        """mpmath's printer with integer powers as ``mpmath.ipow(x, n)``."""

        def _print_Pow(self, expr, rational=False):
            if expr.exp.is_Integer and expr.exp not in (-1, 1):
                return f"mpmath.ipow({self._print(expr.base)}, {int(expr.exp)})"
            return super()._print_Pow(expr, rational=rational)

    return BallPrinter({"fully_qualified_modules": True, "inline": True, "allow_unknown_functions": False,
                        "user_functions": {}})


def ball_source(name: str, args: Sequence, exprs, cse: bool = True) -> str:
    """``def name(args):`` returning ``exprs`` in ball arithmetic (the text ``sympy.lambdify`` prints)."""
    import sympy as sp
    fn = sp.lambdify(list(args), exprs, modules="mpmath", cse=cse, printer=_printer())
    text = inspect.getsource(fn)
    if not text.startswith("def _lambdifygenerated("):  # pragma: no cover - sympy's printed form
        raise RuntimeError(f"unexpected lambdify source for {name}: {text[:60]!r}")
    return text.replace("_lambdifygenerated", name, 1)


def ball_function(args: Sequence, exprs, cse: bool = True) -> Callable:
    """``f(*args)`` evaluating the sympy ``exprs`` in arb balls at the working precision ``flint.ctx.prec``."""
    ns: dict = {"mpmath": ARB}
    exec(compile(ball_source("f", args, exprs, cse), "<ball_function>", "exec"), ns)
    return ns["f"]


# ---------------------------------------------------------------------------
# derivative tensors
# ---------------------------------------------------------------------------
def forms_index(exprs_nonzero: Sequence[tuple[int, int, tuple[int, ...]]]) -> list:
    """The layout list ``[(k, i, (j1..jk)), ...]`` as a JSON-safe list (for generated modules)."""
    return [[k, i, list(mi)] for k, i, mi in exprs_nonzero]


def nonzero_derivatives(exprs: Sequence, n: int, order: int):
    """``(index, exprs)``: the derivatives ``d^k f_i/dx_j1..dx_jk``, k = 1..order, that are not identically 0.

    ``exprs`` is the flat list of :func:`granfric.analysis.normal_form.symmetric_derivatives`.
    """
    index, kept, pos = [], [], 0
    for k, idx in multi_indices(n, order):
        for i in range(n):
            for mi in idx:
                e = exprs[pos]
                pos += 1
                if k >= 1 and e != 0:
                    index.append((k, i, tuple(mi)))
                    kept.append(e)
    return index, kept


def tensors_from_flat(n: int, order: int, index: Sequence, values: Sequence[arb]
                      ) -> tuple[list[list[arb]], list[SparseTensor]]:
    """The Jacobian rows and the tensors ``[B, C, ...]`` (orders 2..order) from nonzero derivative balls."""
    A = [[arb(0)] * n for _ in range(n)]
    entries: dict[int, dict] = {k: {} for k in range(2, order + 1)}
    for (k, i, mi), val in zip(index, values):
        mi = tuple(mi)
        if k == 1:
            A[i][mi[0]] = _ball(val)
        elif k <= order:
            entries[k][(i, mi)] = _ball(val)
    return A, [SparseTensor(n, k, entries[k]) for k in range(2, order + 1)]
