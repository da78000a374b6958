"""Steady sliding and its linear stability for any :class:`~granfric.model.spec.Model`, derived in sympy.

For the state ``X = (s, v, q...)`` (with inertia) or ``(s, q...)`` (quasi-static),
everything here is derived from the model's field:

- steady sliding: ``v = V``, ``G_i(V, q, s) = 0``, ``k s = F(V, q)``, solved by
  sympy where it can (:attr:`Linearization.symbolic_steady` says whether it did);
- the Jacobian ``J`` at steady sliding, the characteristic polynomial
  ``det(lambda I - J) = lambda^n + a_1 lambda^{n-1} + ... + a_n`` and the
  Hurwitz determinants ``Delta_1 ... Delta_n`` (steady sliding is stable iff
  all are positive);
- the Hopf condition ``Delta_{n-1} = 0`` (a pair ``+- i omega`` with the rest
  of the spectrum off the axis), solved for ``k`` where sympy can: the critical
  stiffness ``k*``; and ``omega^2`` at it.

The characteristic polynomial and the Hurwitz determinants are formed
symbolically only for states of at most :data:`SYMBOLIC_MAX_DIM` dimensions
(seconds); beyond, their size grows factorially with the dimension, and the
critical stiffness is found numerically from the eigenvalues of the Jacobian
(:func:`granfric.analysis.hopf.critical_stiffness`).

The quasi-static reduction uses the implicit function theorem where sympy
cannot solve ``k s = F(v, q)`` for v: ``dv/dX = (k e_s - dF/dX)/(dF/dv)``, so
its Jacobian needs no explicit v.
"""
from __future__ import annotations

import hashlib
from dataclasses import dataclass
from functools import cache
from pathlib import Path

import sympy as sp

from granfric.model.cache import cached
from granfric.model.spec import Model, ModelError

__all__ = ["SYMBOLIC_MAX_DIM", "Linearization", "hurwitz_determinants", "linearize", "model_digest", "raw_jacobian",
           "steady_friction", "steady_friction_slope", "steady_state"]

LAMBDA = sp.Symbol("lambda")
#: largest state dimension whose characteristic polynomial and Hurwitz determinants are derived symbolically
#: (rate-state-two with inertia, 4, takes about 4 s; each further dimension multiplies the cofactor expansion)
SYMBOLIC_MAX_DIM = 4


def _simp(e: sp.Expr) -> sp.Expr:
    """Canonical rational simplification (much cheaper than ``sp.simplify``)."""
    return sp.factor(sp.cancel(sp.together(e)))


#: values that are no finite number
_INFINITE = (sp.zoo, sp.oo, -sp.oo, sp.nan)


def _text(sol: dict) -> str:
    return ", ".join(f"{u} = {sp.sstr(val)}" for u, val in sol.items())


def _signed(model: Model) -> dict[sp.Symbol, sp.Symbol]:
    """Each parameter with a lower bound >= 0 replaced by a positive (``> 0``) or nonnegative symbol."""
    out = {}
    for par in model.all_parameters:
        if par.low is not None and par.low >= 0:
            strict = par.low > 0 or par.low_open
            out[model.symbols[par.name]] = sp.Symbol(par.name, positive=True) if strict else \
                sp.Symbol(par.name, nonnegative=True)
    return out


def _outside_ranges(model: Model, sol: dict) -> bool:
    """True when a value of ``sol`` lies provably outside the range the model declares for its variable, for
    every parameter value allowed (sympy's sign assumptions decide; an undecided sign keeps the solution)."""
    signed = _signed(model)
    for name, (lo, hi) in model.ranges.items():
        val = sol.get(model.symbols[name])
        if val is None:
            continue
        below, above = sp.sympify(val - lo).subs(signed), sp.sympify(val - hi).subs(signed)
        if below.is_negative or above.is_positive:
            return True
    return False


def _select(model: Model, solutions: list[dict], unknowns: list[sp.Symbol]) -> dict | None:
    """The one finite steady state among sympy's ``solutions``, or None when sympy gave no complete one.

    Raises
    ------
    ModelError
        When every complete solution makes an unknown or the friction infinite (no
        finite steady state), or when more than one is finite (not unique) after those
        provably outside the declared ranges of the state are dropped.
    """
    S = model.symbols
    full = [sol for sol in solutions if all(u in sol for u in unknowns)]
    if not full:
        return None
    friction = model.friction.subs(S["v"], S["V"])
    finite = [sol for sol in full if not any(_simp(val).has(*_INFINITE) for val in sol.values())
              and not _simp(friction.subs(sol)).has(*_INFINITE)]
    if not finite:
        raise ModelError(f"model {model.name!r} has no finite steady state: the evolution laws vanish at v = V only "
                         f"where a state variable or the friction is infinite ({'; '.join(map(_text, full))})")
    if len(finite) > 1:
        finite = [sol for sol in finite if not _outside_ranges(model, sol)]
    if len(finite) > 1:
        raise ModelError(f"model {model.name!r} has {len(finite)} steady states at v = V, not one: "
                         f"{'; '.join(map(_text, finite))} (the stability analysis needs a unique steady state)")
    return finite[0]


def model_digest(model: Model) -> str:
    """SHA-256 (16 hex digits) of the model's equations, symbols, parameter bounds and state ranges (which
    select among several steady states) and of this module's source: the cache key."""
    h = hashlib.sha256(Path(__file__).read_bytes())
    for part in (model.friction, *model.evolution, *model.parameter_symbols, *model.state_symbols(True)):
        h.update(sp.srepr(part).encode())
    for par in model.all_parameters:
        h.update(repr((par.name, par.low, par.high, par.low_open, par.high_open)).encode())
    for name, (lo, hi) in sorted(model.ranges.items()):
        h.update(f"{name}:{sp.srepr(lo)}:{sp.srepr(hi)}".encode())
    return h.hexdigest()[:16]


@cache
def steady_state(model: Model) -> dict[sp.Symbol, sp.Expr] | None:
    """Steady sliding ``{s: ..., v: V, q_i: ...}`` in the parameter symbols, or None when sympy cannot solve for it.

    Cached in memory and on disk (:func:`granfric.model.cache.cached`) under :func:`model_digest`.

    Raises
    ------
    ModelError
        When sympy's solutions show that there is no finite steady state (every one
        makes a state variable or the friction infinite, e.g. ``dtheta/dt = theta``:
        theta = 0, where ``log(theta)`` diverges) or that it is not unique (each is named).
    """
    return cached(f"steady-{model.name}-{model_digest(model)}", lambda: _steady_state(model))


def _steady_state(model: Model) -> dict[sp.Symbol, sp.Expr] | None:
    S = model.symbols
    v, V, k = S["v"], S["V"], S["k"]
    qs = [S[q] for q in model.state]
    eqs = [g.subs(v, V) for g in model.evolution]
    try:
        sols = sp.solve(eqs, qs, dict=True) if eqs else [{}]
    except NotImplementedError:
        return None
    sol = _select(model, sols, qs)
    if sol is None:
        return None
    s_star = _simp(model.friction.subs(v, V).subs(sol) / k)
    # the evolution may depend on s (stress coupling): then solve the whole system
    if any(e.has(S["s"]) for e in sol.values()):
        try:
            full = sp.solve([*eqs, S["k"] * S["s"] - model.friction.subs(v, V)], [S["s"], *qs], dict=True)
        except NotImplementedError:
            return None
        sol = _select(model, full, [S["s"], *qs])
        if sol is None:
            return None
        s_star = sol.pop(S["s"])
    return {S["s"]: _simp(s_star), v: V, **{q: _simp(sol[q]) for q in qs}}


def _laplace(M: list[list[sp.Expr]]) -> sp.Expr:
    """Determinant by cofactor expansion along the first row, with no simplification on the way."""
    if len(M) == 1:
        return M[0][0]
    return sp.Add(*((-1) ** c * M[0][c] * _laplace([row[:c] + row[c + 1:] for row in M[1:]])
                    for c in range(len(M)) if M[0][c] != 0))


def hurwitz_determinants(coeffs: list[sp.Expr]) -> list[sp.Expr]:
    """``Delta_1 ... Delta_n`` of the monic polynomial with coefficients ``[1, a_1, ..., a_n]``."""
    n = len(coeffs) - 1
    a = lambda i: coeffs[i] if 0 <= i <= n else sp.Integer(0)
    H = [[a(2 * c - r + 1) for c in range(n)] for r in range(n)]
    dets = [_simp(_laplace([row[:j] for row in H[:j]])) for j in range(1, n)]
    return dets + [coeffs[n] * dets[-1] if dets else coeffs[n]]   # Delta_n = a_n Delta_{n-1}


def _qs_jacobian(model: Model) -> sp.Matrix:
    """Jacobian of the quasi-static field in ``(s, q...)`` by implicit differentiation of ``k s = F(v, q)``."""
    S = model.symbols
    s, v, k, V = S["s"], S["v"], S["k"], S["V"]
    X = [s, *(S[q] for q in model.state)]
    g = [V - v, *model.evolution]                     # the field with v left free
    F = model.friction
    dv = [((k if x == s else 0) - sp.diff(F, x)) / sp.diff(F, v) for x in X]
    return sp.Matrix([[sp.diff(gi, x) + sp.diff(gi, v) * dv[j] for j, x in enumerate(X)] for gi in g])


@dataclass(frozen=True)
class Linearization:
    """The linear stability of steady sliding, as sympy expressions in the parameter symbols.

    Attributes
    ----------
    inertia : bool
        With inertia the state is ``(s, v, q...)``, else ``(s, q...)``.
    steady : dict or None
        Steady sliding (symbol -> expression); None when sympy could not solve for it
        (then the expressions below are in the state symbols, to be evaluated at a
        numerically found steady state).
    jacobian : sympy.Matrix
        At steady sliding.
    charpoly : list of sympy.Expr
        ``[1, a_1, ..., a_n]`` ([] when steady sliding has no closed form, or the state
        has more than :data:`SYMBOLIC_MAX_DIM` dimensions).
    hurwitz : list of sympy.Expr
        ``Delta_1 ... Delta_n`` ([] likewise).
    k_star : list of sympy.Expr
        The solutions for k of the Hopf condition ``Delta_{n-1} = 0`` ([] when sympy gave none).
    """

    inertia: bool
    steady: dict | None
    jacobian: sp.Matrix
    charpoly: list
    hurwitz: list
    k_star: list

    @property
    def symbolic_steady(self) -> bool:
        return self.steady is not None


def _solve_k(model: Model, condition: sp.Expr) -> list[sp.Expr]:
    k = model.symbols["k"]
    num = sp.numer(sp.together(condition))
    if not num.has(k):
        return []
    try:
        sols = sp.solve(num, k)
    except NotImplementedError:
        return []
    return [_simp(x) for x in sols if x != 0]


@cache
def linearize(model: Model, inertia: bool = True) -> Linearization:
    """Steady sliding, Jacobian, characteristic polynomial, Hurwitz determinants and k* of ``model``.

    Cached in memory and on disk under :func:`model_digest`.
    """
    key = f"linear-{model.name}-{int(bool(inertia))}-{model_digest(model)}"
    return cached(key, lambda: _linearize(model, bool(inertia)))


@cache
def raw_jacobian(model: Model, inertia: bool = True) -> sp.Matrix:
    """The Jacobian of the field before steady sliding is substituted, in the state and parameter symbols.

    With inertia in ``(s, v, q...)``; quasi-static in ``(s, q...)`` by implicit
    differentiation of ``k s = F(v, q)``, v left as a symbol (``V`` at steady sliding).
    """
    if inertia:
        return sp.Matrix(model.field(True)).jacobian(model.state_symbols(True))
    return _qs_jacobian(model)


def _linearize(model: Model, inertia: bool) -> Linearization:
    J = raw_jacobian(model, inertia)
    steady = steady_state(model)
    if steady is None:      # evaluated numerically at a numeric steady state; no closed-form charpoly
        return Linearization(inertia, None, J, [], [], [])
    J = J.subs(steady).applyfunc(_simp)
    n = J.shape[0]
    if n > SYMBOLIC_MAX_DIM:      # k* from the eigenvalues, numerically
        return Linearization(inertia, steady, J, [], [], [])
    poly = sp.Poly(sp.cancel((LAMBDA * sp.eye(n) - J).det()), LAMBDA)
    coeffs = [_simp(c / poly.LC()) for c in poly.all_coeffs()]
    hur = hurwitz_determinants(coeffs)
    kstar = _solve_k(model, hur[n - 2]) if n >= 2 else []
    return Linearization(inertia, steady, J, coeffs, hur, kstar)


@cache
def steady_friction(model: Model) -> sp.Expr | None:
    """``F_c(V) = F(V, q*(V))``, the friction in steady sliding (N), or None without a closed-form steady state."""
    steady = steady_state(model)
    if steady is None:
        return None
    S = model.symbols
    return _simp(S["k"] * steady[S["s"]])


@cache
def steady_friction_slope(model: Model) -> sp.Expr | None:
    """``dF_c/dV`` (kg/s), the slope of :func:`steady_friction`, or None without a closed-form steady state."""
    Fc = steady_friction(model)
    return None if Fc is None else sp.factor(sp.diff(Fc, model.symbols["V"]))
