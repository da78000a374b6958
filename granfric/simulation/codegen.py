"""Compiled kernels generated from a model's sympy expressions.

:func:`kernel_source` turns a :class:`~granfric.model.equations.Model` into
the Python source of a numba module: a *model section* generated here from
the model's friction ``F(z, v)`` and evolution ``G(s, v, z)``, followed by the
model-independent method of :mod:`granfric.simulation.kernel_template` (RK4,
event location, the phase machine, the batch driver).  :func:`load_kernels`
writes that source under the derivation cache directory, in a file named
after a fingerprint of the model's expressions and of the generating sources,
and imports it, so numba's on-disk cache (``cache=True``) serves every later
process.  Editing the model, this module or the template changes the
fingerprint, hence the file: the compiled kernels never lag behind the model.

The model section
-----------------
Packed coefficients
    Every parameter-only subexpression of the kernels' expressions is hoisted
    into a named coefficient (``k_over_m = k/m``, ``inv_eta = 1/eta``, ...),
    computed once by the generated ``pack(params)``; the generated functions
    unpack them into named locals, so the hot loop divides by no parameter.
    The drive velocity ``V`` is a run-time argument (it changes between drive
    segments), never a coefficient.
Sliding phase
    ``rhs``: the field of Eq. (1) with the model's ``F`` and ``G``,
    ``ds/dt = V - v``, ``dv/dt = (k s - F(z, v))/m``, ``dz/dt = G(s, v, z)``;
    quasi-static (``m = 0``): v from the force balance ``k s = F(z, v)`` (``v_qs``).
Stuck phase
    ``v = 0``, ``ds/dt = V``, ``dz/dt = G(s, 0, z)``.  When ``G(s, 0, z)`` is
    affine in ``(s, z)``, ``G = c z + a s + b``, the solution is closed form,
    ``z(tau) = P0 + P1 tau + (z0 - P0) exp(c tau)``, and when ``F(z, 0)`` is
    affine in ``z`` the release function ``g = k s - F(z, 0)`` along it is
    ``alpha + beta tau + gamma exp(c tau)``: it has at most one extremum, so
    the first release is bracketed exactly.  ``P0, P1`` and ``alpha, beta,
    gamma`` are solved for by sympy; a model whose stuck phase is not of this
    form is refused (:class:`KernelModelError`).
"""
from __future__ import annotations

import hashlib
import importlib.util
import re
import sys
import textwrap
from collections import Counter
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from types import ModuleType

import sympy as sp

from granfric.model import cache as _cache
from granfric.model.equations import PARAM_SYMBOLS, STATE, SYMBOLS, Model, default_model
from granfric.model.errors import ModelError
from granfric.model.params import PARAM_INFO
from granfric.simulation.engine.field_code import kernel_dir, print_numba, write_once

__all__ = ["COEFFICIENT_HEAD", "KernelModelError", "fingerprint", "kernel_source", "load_kernels", "model_section"]

_s, _v, _z = STATE
_V, _m, _k, _A = SYMBOLS["V"], SYMBOLS["m"], SYMBOLS["k"], SYMBOLS["A"]
#: symbols of the stuck-phase solution: start state, elapsed time, ``exp(c tau)``
S0, Z0, TAU, E = sp.symbols("s0 z0 tau e", real=True)
#: symbols of the rates ds/dt, dz/dt given to ``v_qs_rate``
DS, DZ = sp.symbols("ds dz", real=True)
#: run-time inputs of the kernels: never hoisted into a coefficient
RUNTIME = frozenset({_V, *STATE, S0, Z0, TAU, E, DS, DZ})
#: head of the packed vector: the parameters, the drive velocity last (index 9)
COEFFICIENT_HEAD: tuple[sp.Symbol, ...] = tuple(p for p in PARAM_SYMBOLS if p != _V) + (_V,)
#: local name of the packed drive velocity (``V`` is the run-time argument of the kernels)
PACKED_V = "V_params"
#: the model-independent numerical methods, concatenated in this order before the model section:
#: hybrid RK4 (and the phase machine's pieces), the adaptive methods, the Rosenbrock stepper.  Only
#: the first may carry ``from __future__`` (the others are pasted after it)
TEMPLATE_MODULES = ("granfric.simulation.kernel_template", "granfric.simulation.adaptive_template",
                    "granfric.simulation.rosenbrock_template")
#: modules whose source is part of the generated kernels' fingerprint
SOURCE_MODULES = ("granfric.simulation.codegen", *TEMPLATE_MODULES, "granfric.simulation.codes",
                  "granfric.simulation.tableaus")
#: arguments and results of the generated functions (a coefficient must not take one of these names)
LOCALS = frozenset({"par", "qs", "coupled", "V", "s", "v", "z", "s0", "z0", "tau", "e", "ds", "dv", "dz", "g", "dg",
                    "c", "f", "g_alpha", "g_beta", "g_gamma", "z_lin", "z_exp",
                    *(f"j{i}{j}" for i in range(3) for j in range(3))})
#: width of the generated docstrings and argument lists
DOC_WIDTH = 92
#: decorator of the generated compiled functions
JIT = '@njit(cache=True, inline="always", error_model="numpy")'
#: type and meaning (units) of the kernels' arguments, for the generated docstrings
ARGUMENTS = {
    "par": ("ndarray or tuple", "coefficients of :func:`pack` (unpacked into named locals)"),
    "qs": ("bool", "quasi-static: v from the force balance k s = F(z, v)"),
    "coupled": ("bool", "stress-coupled: the terms in A (Eq. 7) are on"),
    "V": ("float", "drive velocity (m/s)"),
    "s": ("float", "spring stretch (m)"),
    "v": ("float", "slider velocity (m/s)"),
    "z": ("float", "internal state, the dilatancy (m)"),
    "s0": ("float", "spring stretch at tau = 0 (m)"),
    "z0": ("float", "internal state at tau = 0 (m)"),
    "tau": ("float", "time since the start of the stuck phase (s)"),
    "e": ("float", "exp(c tau), c = stuck_rate(par, coupled) (1)"),
    "ds": ("float", "rate ds/dt of the spring stretch (m/s)"),
    "dz": ("float", "rate dz/dt of the internal state (m/s)"),
}


class KernelModelError(ModelError):
    """A model cannot be compiled into kernels (its stuck phase is not of the closed form)."""


_print = print_numba


# --------------------------------------------------------------------------- coefficients
@dataclass
class CoefficientTable:
    """Named parameter-only coefficients of a model's kernels, in pack order.

    The head is :data:`COEFFICIENT_HEAD` (the parameters themselves); every
    other entry is a parameter-only expression hoisted out of a kernel.
    """

    names: list[str] = field(default_factory=lambda: [str(p) for p in COEFFICIENT_HEAD])
    exprs: list[sp.Expr] = field(default_factory=lambda: list(COEFFICIENT_HEAD))
    _by_expr: dict = field(default_factory=lambda: {p: p for p in COEFFICIENT_HEAD})
    _counts: dict = field(default_factory=dict)

    def symbol(self, expr: sp.Expr, hint: str) -> sp.Expr:
        """The named coefficient equal to ``expr`` (parameter-only), created if new.

        Numbers stay numbers; a negative expression is returned as ``-name``.
        """
        expr = sp.cancel(sp.sympify(expr))
        if expr.is_Number:
            return expr
        if expr.could_extract_minus_sign():
            return -self.symbol(-expr, hint)
        if expr in self._by_expr:
            return self._by_expr[expr]
        name = _monomial_name(expr)
        if name is None or name in self.names:
            self._counts[hint] = self._counts.get(hint, 0) + 1
            name = f"{hint}_{self._counts[hint]}"
        sym = sp.Symbol(name, real=True)
        self.names.append(name)
        self.exprs.append(sp.factor(expr))
        self._by_expr[expr] = sym
        return sym

    def local_names(self) -> list[str]:
        """Names of the unpacked locals (the packed drive velocity renamed :data:`PACKED_V`)."""
        return [PACKED_V if n == str(_V) else n for n in self.names]


def _factor_name(f: sp.Expr) -> str | None:
    """Name of a power of one parameter (``R``, ``R_sq``, ``R_pow3``), or None."""
    base, ex = f.as_base_exp()
    if not base.is_Symbol or not (ex.is_Integer and ex > 0):
        return None
    return str(base) if ex == 1 else (f"{base}_sq" if ex == 2 else f"{base}_pow{ex}")


def _monomial_name(expr: sp.Expr) -> str | None:
    """``k_over_m`` for k/m, ``inv_eta`` for 1/eta, ``A_k_over_eta``; None if not a monomial."""
    num, den = sp.fraction(expr)
    parts = []
    for group in (num, den):
        names = [] if group == 1 else [_factor_name(f) for f in sp.Mul.make_args(group)]
        known = [n for n in names if n is not None]
        if len(known) < len(names):
            return None
        parts.append("_".join(known))
    top, bottom = parts
    if not bottom:
        return top
    return f"{top}_over_{bottom}" if top else f"inv_{bottom}"


def _is_runtime(expr: sp.Expr) -> bool:
    """``expr`` depends on a run-time input (:data:`RUNTIME`)."""
    return bool(expr.free_symbols & RUNTIME)


def hoist(expr: sp.Expr, table: CoefficientTable, hint: str) -> sp.Expr:
    """``expr`` with every maximal parameter-only subexpression replaced by a named coefficient.

    The model's factorisation is kept (``beta*(z - z_m)/(R*m)`` becomes
    ``beta_over_R_m*(z - z_m)``); a parameter factor of a product with one sum
    is distributed over the sum, and the terms of a sum with the same run-time
    part share one coefficient.
    """
    if not _is_runtime(expr):
        return table.symbol(expr, hint)
    if expr.is_Symbol:
        return expr
    if expr.is_Add:
        groups: dict = {}
        for term in expr.args:
            c, dep = term.as_independent(*RUNTIME, as_Add=False)
            groups[dep] = groups.get(dep, 0) + c
        return _hoist_sum([(c, dep) for dep, c in groups.items()], table, hint)
    if expr.is_Mul:
        c, dep = expr.as_independent(*RUNTIME, as_Add=False)
        factors = list(sp.Mul.make_args(dep))
        sums = [f for f in factors if f.is_Add]
        if c != 1 and len(sums) == 1:
            factors.remove(sums[0])
            spread = sp.Add(*(c * t for t in sums[0].args))
            return hoist(spread, table, hint) * _hoist_factors(sp.Mul(*factors), table, hint)
        return table.symbol(c, hint) * _hoist_factors(dep, table, hint)
    if expr.is_Pow:
        base, ex = expr.args
        return sp.Pow(hoist(base, table, hint), ex if ex.is_Number else hoist(ex, table, hint))
    return expr.func(*(hoist(a, table, hint) for a in expr.args))


def _hoist_sum(terms: list, table: CoefficientTable, hint: str) -> sp.Expr:
    """``sum(c * dep)`` over ``terms``, a sum factor shared by several ``dep`` taken out (Horner-like).

    ``a (z - z_m) + b v (z - z_m)`` becomes ``(a + b v) (z - z_m)``: one product
    fewer, and the difference ``z - z_m`` is formed once, as the model writes it.
    """
    counts = Counter(f for _, dep in terms for f in set(sp.Mul.make_args(dep)) if f.is_Add)
    shared = [f for f, n in counts.items() if n > 1]
    if not shared:
        return sp.Add(*(table.symbol(c, hint) * _hoist_factors(dep, table, hint) for c, dep in terms))
    f = max(shared, key=lambda x: (counts[x], sp.default_sort_key(x)))
    inner = [(c, dep / f) for c, dep in terms if f in sp.Mul.make_args(dep)]
    rest = [(c, dep) for c, dep in terms if f not in sp.Mul.make_args(dep)]
    return _hoist_sum(rest, table, hint) + hoist(f, table, hint) * _hoist_sum(inner, table, hint)


def _hoist_factors(dep: sp.Expr, table: CoefficientTable, hint: str) -> sp.Expr:
    """The product ``dep`` with each factor hoisted."""
    return sp.Mul(*(hoist(f, table, hint) for f in sp.Mul.make_args(dep)))


def _assignments(targets: Sequence[str], exprs: Sequence[sp.Expr], table: CoefficientTable) -> list[str]:
    """``target = expr`` lines, coefficients hoisted, common subexpressions shared (``w0``, ...).

    A coefficient that is not a monomial is named after its target, ``c_<target>_<n>``.
    """
    hoisted = [hoist(sp.sympify(e), table, f"c_{t}") for t, e in zip(targets, exprs)]
    reps, reduced = sp.cse(hoisted, symbols=sp.numbered_symbols("w"), optimizations=None)
    lines = [f"{w} = {_print(r)}" for w, r in reps]
    return lines + [f"{t} = {_print(r)}" for t, r in zip(targets, reduced)]


# --------------------------------------------------------------------------- the model's pieces
@dataclass(frozen=True)
class StuckPhase:
    """Closed form of the stuck phase for one coupling variant (see the module docstring).

    ``rate`` is ``c``; ``s``, ``z`` are ``s(tau)``, ``z(tau)`` in ``s0, z0, V, tau``
    and ``e = exp(c tau)``; ``alpha, beta, gamma`` the coefficients of ``g(tau)``.
    """

    rate: sp.Expr
    s: sp.Expr
    z: sp.Expr
    alpha: sp.Expr
    beta: sp.Expr
    gamma: sp.Expr


def _refuse(model: Model, what: str) -> KernelModelError:
    """The error for a model whose stuck phase is not of the closed form: what is wrong, what is needed."""
    return KernelModelError(
        f"model {model.name!r}: {what}. The compiled kernels need the stuck phase in closed form: "
        "G(s, 0, z) affine in (s, z) with a non-zero z-coefficient c independent of V, and F(z, 0) "
        "affine in z, so that g = k s - F(z, 0) = alpha + beta tau + gamma exp(c tau)")


def _affine(expr: sp.Expr, gens: Sequence[sp.Symbol]) -> dict | None:
    """Coefficients ``{gen: a, 1: b}`` of an affine ``expr`` in ``gens``, or None."""
    try:
        poly = sp.Poly(sp.expand(expr), *gens)
    except sp.PolynomialError:
        return None
    if poly.total_degree() > 1:
        return None
    out = {g: poly.coeff_monomial(g) for g in gens}
    out[1] = poly.coeff_monomial(1)
    return out


def stuck_phase(model: Model, stress_coupled: bool) -> StuckPhase:
    """Solve the stuck phase of ``model`` in closed form (sympy), or raise :class:`KernelModelError`."""
    G = model.stuck_evolution(stress_coupled)
    ds = model.field(True, stress_coupled)[0].subs(_v, 0)
    aff = _affine(G, (_s, _z))
    if aff is None:
        raise _refuse(model, f"G(s, 0, z) = {G} is not affine in (s, z)")
    c = sp.simplify(aff[_z])
    if c == 0 or c.has(_V):
        raise _refuse(model, f"the z-coefficient of G(s, 0, z) is {c}")
    fs = _affine(model.static_friction(), (_z,))
    if fs is None:
        raise _refuse(model, f"F(z, 0) = {model.static_friction()} is not affine in z")
    P0, P1 = _particular(model, G, c, S0 + ds * TAU)
    s_t = S0 + ds * TAU
    z_e = P0 + P1 * TAU + (Z0 - P0) * E
    # g = k s - F(z, 0) along the solution, term by term
    alpha, beta, gamma = _k * S0 - fs[1] - fs[_z] * P0, _k * ds - fs[_z] * P1, -fs[_z] * (Z0 - P0)
    g = sp.expand(_k * s_t - fs[1] - fs[_z] * z_e)
    if sp.expand(g - (alpha + beta * TAU + gamma * E)) != 0 or not all(
            not (x.has(TAU) or x.has(E)) for x in (alpha, beta, gamma)):
        raise _refuse(model, f"g(tau) = {g} is not alpha + beta tau + gamma exp(c tau)")
    return StuckPhase(rate=c, s=s_t, z=z_e, alpha=alpha, beta=beta, gamma=gamma)


def _particular(model: Model, G: sp.Expr, c: sp.Expr, s_t: sp.Expr) -> tuple[sp.Expr, sp.Expr]:
    """``P0, P1`` such that ``z = P0 + P1 tau + (z0 - P0) exp(c tau)`` solves ``dz/dt = G(s(tau), 0, z)``."""
    P0, P1 = sp.symbols("P0 P1")
    z_t = P0 + P1 * TAU + (Z0 - P0) * sp.exp(c * TAU)
    residual = sp.expand(sp.diff(z_t, TAU) - G.subs({_s: s_t, _z: z_t}))
    try:
        eqs = sp.Poly(residual, TAU).all_coeffs()
    except sp.PolynomialError:
        eqs = None
    sol = sp.solve(eqs, [P0, P1], dict=True) if eqs else []
    if len(sol) != 1 or set(sol[0]) != {P0, P1}:
        raise _refuse(model, "the stuck phase has no solution P0 + P1 tau + C exp(c tau)")
    z_sol = z_t.subs(sol[0])
    ok = sp.simplify(sp.diff(z_sol, TAU) - G.subs({_s: s_t, _z: z_sol})) == 0 and z_sol.subs(TAU, 0) == Z0
    if not ok:  # pragma: no cover - the ansatz is exact once its coefficients vanish
        raise AssertionError(f"model {model.name!r}: stuck-phase solution {z_sol} fails its ODE")
    return sp.factor(sol[0][P0]), sp.factor(sol[0][P1])


# --------------------------------------------------------------------------- generated functions
@dataclass
class _Function:
    """One generated compiled function: signature, docstring, body (coefficients unpacked first)."""

    name: str
    args: tuple[str, ...]
    doc: str
    body: list[str]

    def render(self, table: CoefficientTable) -> str:
        """Decorated source, the coefficients of ``table`` unpacked first."""
        unpack = textwrap.fill(", ".join(table.local_names()), width=DOC_WIDTH, subsequent_indent="        ")
        lines = [JIT, f"def {self.name}({', '.join(self.args)}):", textwrap.indent(f'"""{self.doc}\n"""', "    "),
                 f"    ({unpack}) = par" if "par" in self.args else ""]
        lines += ["    " + b for b in self.body]
        return "\n".join(line for line in lines if line) + "\n"


def _doc(summary: str, about: str, args: Sequence[str], returns: str, formulas: Sequence[str]) -> str:
    """Numpydoc text: summary, description, parameters (type, meaning, units), returns, the expressions."""
    params = "\n".join(f"{a} : {ARGUMENTS[a][0]}\n    {ARGUMENTS[a][1][0].upper()}{ARGUMENTS[a][1][1:]}."
                       for a in args)
    about = textwrap.fill(about, width=DOC_WIDTH)
    notes = "\n".join(textwrap.fill(f, width=DOC_WIDTH, subsequent_indent="    ") for f in formulas)
    return (f"{summary}\n\n{about}\n\nParameters\n----------\n{params}\n\nReturns\n-------\n{returns}\n\n"
            f"Notes\n-----\n{notes}")


def _variants(blocks: dict[bool, list[str]], flag: str) -> list[str]:
    """``if flag: ... else: ...`` over two blocks, or one block if they are equal."""
    if blocks[True] == blocks[False]:
        return blocks[True]
    return ([f"if {flag}:"] + ["    " + b for b in blocks[True]] + ["else:"]
            + ["    " + b for b in blocks[False]])


def _tag(coupled: bool) -> str:
    """Label of a coupling variant in the generated docstrings."""
    return "A on" if coupled else "A = 0"


def _rhs(model: Model, table: CoefficientTable) -> _Function:
    """``rhs``: the sliding field in its four variants (inertial or quasi-static, A = 0 or not)."""
    fields = {c: model.field(True, c) for c in (False, True)}
    inertial = {c: _assignments(("ds", "dv", "dz"), fields[c], table) for c in (False, True)}
    reduced = {c: _assignments(("ds", "dz"), (fields[c][0], fields[c][2]), table) for c in (False, True)}
    body = (["if qs:", "    v = v_qs(par, s, z)", "    dv = 0.0"] + ["    " + b for b in _variants(reduced, "coupled")]
            + ["else:"] + ["    " + b for b in _variants(inertial, "coupled")] + ["return ds, dv, dz"])
    formulas = [f"{_tag(c)}: ds/dt = {f[0]}, dv/dt = {f[1]}, dz/dt = {f[2]}" for c, f in fields.items()]
    args = ("par", "qs", "coupled", "V", "s", "v", "z")
    doc = _doc("Sliding-phase field (ds/dt, dv/dt, dz/dt).",
               f"Model {model.name!r}: Eq. (1) with its friction F and evolution G, ds/dt = V - v, "
               "m dv/dt = k s - F(z, v), dz/dt = G(s, v, z). Quasi-static: v is replaced by :func:`v_qs`.",
               args, "(ds/dt, dv/dt, dz/dt) : tuple of float\n    m/s, m/s^2, m/s (dv/dt = 0 when quasi-static).",
               formulas + [f"F(z, v) = {model.friction}", f"G(s, v, z) = {model.evolution}"])
    return _Function("rhs", args, doc, body)


def _jac(model: Model, table: CoefficientTable) -> _Function:
    """``jac``: the Jacobian of :func:`_rhs`'s field, differentiated by sympy, in its four variants.

    Inertial: ``d(ds/dt, dv/dt, dz/dt)/d(s, v, z)`` of ``model.field(True, coupled)``.  Quasi-static: the
    Jacobian of the reduced field ``(ds/dt, dz/dt)`` in ``(s, z)`` with ``v = v_qs(s, z)``, by the chain rule
    through the force balance ``k s = F(z, v)`` (``dv/ds = k/F_v``, ``dv/dz = -F_z/F_v`` at ``v = v_qs``), in
    the entries (0, 0), (0, 2), (2, 0), (2, 2); the v row and column are 0.
    """
    names = [[f"j{i}{j}" for j in range(3)] for i in range(3)]
    fields = {c: model.field(True, c) for c in (False, True)}
    F = model.friction
    dv_ds, dv_dz = _k / sp.diff(F, _v), -sp.diff(F, _z) / sp.diff(F, _v)
    inertial, reduced, formulas = {}, {}, []
    for c, fld in fields.items():
        full = [[sp.diff(fld[i], x) for x in STATE] for i in range(3)]
        zero = sp.Integer(0)
        reduced_rows = {i: (sp.simplify(full[i][0] + full[i][1] * dv_ds), zero,
                            sp.simplify(full[i][2] + full[i][1] * dv_dz)) for i in (0, 2)}
        chain = [reduced_rows[0], (zero, zero, zero), reduced_rows[2]]
        inertial[c], reduced[c] = _matrix_assignments(names, full, table), _matrix_assignments(names, chain, table)
        formulas.append(f"{_tag(c)}: J = {sp.Matrix(full).tolist()}")
        formulas.append(f"{_tag(c)}, quasi-static: J = {sp.Matrix(chain).tolist()} (v = v_qs)")
    body = (["if qs:", "    v = v_qs(par, s, z)"] + ["    " + b for b in _variants(reduced, "coupled")]
            + ["else:"] + ["    " + b for b in _variants(inertial, "coupled")]
            + [f"return {', '.join(n for row in names for n in row)}"])
    args = ("par", "qs", "coupled", "V", "s", "v", "z")
    doc = _doc("Jacobian of the sliding-phase field :func:`rhs`, row-major.",
               f"Model {model.name!r}: d(ds/dt, dv/dt, dz/dt)/d(s, v, z) of Eq. (1) with its friction F and "
               "evolution G, differentiated by sympy. Quasi-static: v = v_qs(s, z) is computed first (the v "
               "argument is ignored) and the entries (0, 0), (0, 2), (2, 0), (2, 2) are the Jacobian of the "
               "reduced field (ds/dt, dz/dt) in (s, z), by the chain rule through the force balance "
               "k s = F(z, v): dv/ds = k/F_v, dv/dz = -F_z/F_v; the v row and column are 0.",
               args, "(J_ss, J_sv, J_sz, J_vs, J_vv, J_vz, J_zs, J_zv, J_zz) : tuple of float\n"
               "    The 3 x 3 matrix row by row, J_ab = d(da/dt)/db (units of da/dt over units of b).",
               formulas + [f"F(z, v) = {F}", f"G(s, v, z) = {model.evolution}",
                           f"dv/ds = {dv_ds}, dv/dz = {dv_dz}"])
    return _Function("jac", args, doc, body)


def _matrix_assignments(names: Sequence[Sequence[str]], exprs: Sequence[Sequence[sp.Expr]],
                        table: CoefficientTable) -> list[str]:
    """:func:`_assignments` of the entries of a matrix, the constant entries as float literals (``0.0``)."""
    flat = [(n, sp.sympify(e)) for row_n, row_e in zip(names, exprs) for n, e in zip(row_n, row_e)]
    lines = _assignments([n for n, e in flat if not e.is_Number], [e for _, e in flat if not e.is_Number], table)
    return lines + [f"{n} = {float(e)!r}" for n, e in flat if e.is_Number]


def _v_qs(model: Model, table: CoefficientTable) -> _Function:
    """``v_qs``: the quasi-static velocity of :meth:`Model.quasistatic_velocity`."""
    vq = model.quasistatic_velocity()
    doc = _doc("Quasi-static slider velocity.",
               f"Model {model.name!r}: the v solving the force balance k s = F(z, v) (Eq. 1 at m = 0).",
               ("par", "s", "z"), "v : float\n    m/s", [f"v = {vq}"])
    return _Function("v_qs", ("par", "s", "z"), doc, [*_assignments(("v",), (vq,), table), "return v"])


def _v_qs_rate(model: Model, table: CoefficientTable) -> _Function:
    """``v_qs_rate``: dv/dt of the quasi-static velocity along a motion of (s, z), differentiated by sympy."""
    vq = model.quasistatic_velocity()
    rate = sp.diff(vq, _s) * DS + sp.diff(vq, _z) * DZ
    args = ("par", "s", "z", "ds", "dz")
    doc = _doc("Rate dv/dt of the quasi-static velocity when (s, z) move at (ds/dt, dz/dt).",
               f"Model {model.name!r}: the chain rule on the force-balance velocity v_qs(s, z); it locates the "
               "extrema of v in quasi-static runs.", args, "dv/dt : float\n    m/s^2",
               [f"dv/dt = {rate}"])
    return _Function("v_qs_rate", args, doc, [*_assignments(("dv",), (rate,), table), "return dv"])


def _g_static(model: Model, table: CoefficientTable) -> _Function:
    """``g_static``: the release function ``k s - F(z, 0)``."""
    g = _k * _s - model.static_friction()
    doc = _doc("Release function g = k s - F(z, 0).",
               f"Model {model.name!r}: spring force minus static friction; a stuck slider slides again when g > 0.",
               ("par", "s", "z"), "g : float\n    N", [f"g = {g}"])
    return _Function("g_static", ("par", "s", "z"), doc, [*_assignments(("g",), (g,), table), "return g"])


def _stuck_dg(model: Model, table: CoefficientTable) -> _Function:
    """``stuck_dg``: dg/dt = V dg/ds + G(s, 0, z) dg/dz, differentiated by sympy."""
    g = _k * _s - model.static_friction()
    blocks, formulas = {}, []
    for c in (False, True):
        rate = sp.diff(g, _s) * _V + sp.diff(g, _z) * model.stuck_evolution(c)
        blocks[c] = _assignments(("dg",), (rate,), table)
        formulas.append(f"{_tag(c)}: dg/dt = {rate}")
    args = ("par", "coupled", "V", "s", "z")
    doc = _doc("Rate dg/dt of the release function in the stuck phase.",
               f"Model {model.name!r}: g = k s - F(z, 0) along v = 0, ds/dt = V, dz/dt = G(s, 0, z).",
               args, "dg/dt : float\n    N/s", formulas)
    return _Function("stuck_dg", args, doc, [*_variants(blocks, "coupled"), "return dg"])


def _stuck_functions(model: Model, table: CoefficientTable) -> list[_Function]:
    """``stuck_rate``, ``stuck_state_e``, ``stuck_g_coeffs`` from :func:`stuck_phase`."""
    phases = {c: stuck_phase(model, c) for c in (False, True)}
    rate = {c: _assignments(("c",), (ph.rate,), table) for c, ph in phases.items()}
    state = {c: _assignments(("s", "z"), (ph.s, ph.z), table) for c, ph in phases.items()}
    coeffs = {c: _assignments(("g_alpha", "g_beta", "g_gamma"), (ph.alpha, ph.beta, ph.gamma), table)
              for c, ph in phases.items()}
    dz = {c: _assignments(("z_lin", "z_exp"), (sp.diff(ph.z, TAU), sp.diff(ph.z, E)), table)
          for c, ph in phases.items()}
    about = (f"Model {model.name!r}, stuck phase v = 0, ds/dt = V, dz/dt = G(s, 0, z) = c z + a s + b, "
             "solved in closed form by sympy: z(tau) = P0 + P1 tau + (z0 - P0) exp(c tau).")
    a_state, a_g = ("par", "coupled", "V", "s0", "z0", "tau", "e"), ("par", "coupled", "V", "s0", "z0")
    return [
        _Function("stuck_rate", ("par", "coupled"), _doc(
            "Relaxation rate c of the stuck phase: the z-coefficient of G(s, 0, z).", about, ("par", "coupled"),
            "c : float\n    1/s", [f"{_tag(c)}: c = {ph.rate}" for c, ph in phases.items()]),
            [*_variants(rate, "coupled"), "return c"]),
        _Function("stuck_state_e", a_state, _doc(
            "Exact state (s, z) of the stuck phase after a time tau, given e = exp(c tau).", about, a_state,
            "(s, z) : tuple of float\n    m, m", [f"{_tag(c)}: s = {ph.s}, z = {ph.z}" for c, ph in phases.items()]),
            [*_variants(state, "coupled"), "return s, z"]),
        _Function("stuck_g_coeffs", a_g, _doc(
            "Coefficients of g(tau) = k s - F(z, 0) = g_alpha + g_beta tau + g_gamma exp(c tau) in the stuck phase.",
            about + " F(z, 0) is affine in z, so g has this form and at most one extremum.", a_g,
            "(g_alpha, g_beta, g_gamma) : tuple of float\n    N, N/s, N",
            [f"{_tag(c)}: g_alpha = {ph.alpha}, g_beta = {ph.beta}, g_gamma = {ph.gamma}"
             for c, ph in phases.items()]),
            [*_variants(coeffs, "coupled"), "return g_alpha, g_beta, g_gamma"]),
        _Function("stuck_dz_coeffs", a_g, _doc(
            "Coefficients of dz/dtau = z_lin + c z_exp exp(c tau) in the stuck phase (z_lin = P1, z_exp = z0 - P0).",
            about + " dz/dtau changes sign at most once: z has at most one extremum in a stuck phase.", a_g,
            "(z_lin, z_exp) : tuple of float\n    m/s, m",
            [f"{_tag(c)}: z_lin = {sp.diff(ph.z, TAU)}, z_exp = {sp.diff(ph.z, E)}" for c, ph in phases.items()]),
            [*_variants(dz, "coupled"), "return z_lin, z_exp"]),
        _Function("stuck_z_monotone", ("coupled",), _doc(
            "True when z is monotone in every stuck phase of this variant: z_lin is identically 0.",
            about + " Then dz/dtau = c z_exp exp(c tau) keeps its sign and no extremum need be looked for.",
            ("coupled",), "monotone : bool",
            [f"{_tag(c)}: z_lin = {sp.diff(ph.z, TAU)}" for c, ph in phases.items()]),
            [*_variants({c: [f"return {sp.simplify(sp.diff(ph.z, TAU)) == 0}"] for c, ph in phases.items()},
                        "coupled")]),
    ]


def _packed_access(model: Model, table: CoefficientTable) -> list[_Function]:
    """``drive_velocity`` and ``spring_force``: the packed V and ``k s``."""
    vdoc = _doc("Drive velocity V of the packed parameters.",
                f"Model {model.name!r}: the V of the Params given to :func:`pack` (a batch point's constant drive).",
                ("par",), "V : float\n    m/s", ["V = V"])
    fdoc = _doc("Spring force k s (Eq. 1).", f"Model {model.name!r}: the force the spring exerts on the slider.",
                ("par", "s"), "F_spring : float\n    N", ["F_spring = k*s"])
    return [_Function("drive_velocity", ("par",), vdoc, [f"return {PACKED_V}"]),
            _Function("spring_force", ("par", "s"), fdoc, [*_assignments(("f",), (_k * _s,), table), "return f"])]


# --------------------------------------------------------------------------- pack and coef
def _pack_guards(model: Model, table: CoefficientTable) -> tuple[list[str], set[str]]:
    """Checks for parameters that may be 0 and divide a coefficient; names of m-divided coefficients."""
    lines, inertial = [], set()
    for name, expr in zip(table.names, table.exprs):
        den = sp.fraction(sp.together(expr))[1]
        if den.has(_m):
            inertial.add(name)
        for p in sorted(den.free_symbols - {_m}, key=str):
            unit, lo, inclusive, _ = PARAM_INFO[str(p)]
            if inclusive and lo == 0.0:
                msg = f"model {model.name!r}: coefficient {name} = {expr} divides by {p}; need {p} > 0 {unit}"
                lines.append(f"if {p} == 0.0:\n        raise ParameterError({msg!r})")
    return lines, inertial


def _pack_source(model: Model, table: CoefficientTable) -> str:
    """Source of ``pack(params)``: the parameters as named floats, then every coefficient, as an array."""
    guards, inertial = _pack_guards(model, table)
    head = [f"{p} = float(params.{p})" for p in COEFFICIENT_HEAD]
    derived = []
    for name, expr in zip(table.names[len(COEFFICIENT_HEAD):], table.exprs[len(COEFFICIENT_HEAD):]):
        rhs = _print(expr)
        derived.append(f"{name} = {rhs} if m > 0.0 else 0.0" if name in inertial else f"{name} = {rhs}")
    listing = "\n".join(f"{i:3d}  {n} = {e}" for i, (n, e) in enumerate(zip(table.names, table.exprs)))
    doc = (f"Packed coefficients of model {model.name!r}: the parameters, then the hoisted coefficients.\n\n"
           f"Parameters\n----------\nparams : Params\n    SI parameters.\n\nReturns\n-------\npar : ndarray\n"
           f"    float64, shape ({len(table.names)},), in the order below; coefficients divided by m are 0\n"
           f"    when m = 0 (quasi-static: unused).\n\nNotes\n-----\n{listing}")
    body = head + guards + derived
    values = textwrap.fill(", ".join(table.names), width=100, subsequent_indent="        ")
    return (f"def pack(params):\n{textwrap.indent(chr(34) * 3 + doc + chr(10) + chr(34) * 3, '    ')}\n"
            + "".join(f"    {b}\n" for b in body)
            + f"    return np.array((\n        {values}), dtype=np.float64)\n")


def _coef_source(table: CoefficientTable) -> str:
    """Source of ``coef(par)``: the packed vector as a tuple."""
    names = textwrap.fill(", ".join(table.names), width=100, subsequent_indent="        ")
    return (f"{JIT}\ndef coef(par):\n"
            '    """The packed vector of :func:`pack` as a tuple (a value kept in registers in the hot loop).\n\n'
            "    Parameters\n    ----------\n    par : ndarray or tuple\n        Coefficients of :func:`pack`.\n\n"
            "    Returns\n    -------\n    tuple of float\n"
            "        The same coefficients, in :data:`COEFFICIENTS` order.\n"
            f'    """\n    ({names}) = par\n    return ({names},)\n')


def model_section(model: Model) -> str:
    """Source of the generated functions of ``model`` (see the module docstring)."""
    if model.friction.has(_A):
        raise KernelModelError(f"model {model.name!r}: the friction F(z, v) must not depend on A "
                               "(the release function g_static has no coupling flag)")
    table = CoefficientTable()
    funcs = [_v_qs(model, table), _g_static(model, table), _rhs(model, table), _stuck_dg(model, table),
             *_stuck_functions(model, table), *_packed_access(model, table), _v_qs_rate(model, table),
             _jac(model, table)]
    clash = set(table.local_names()) & LOCALS
    if clash:  # pragma: no cover - the parameter and coefficient names are not kernel locals
        raise AssertionError(f"model {model.name!r}: coefficient names {sorted(clash)} are kernel locals")
    parts = [f"MODEL_NAME = {model.name!r}", f"COEFFICIENTS = {tuple(table.names)!r}",
             f"COEFFICIENT_EXPRESSIONS = {tuple(str(e) for e in table.exprs)!r}",
             _pack_source(model, table), _coef_source(table), *(f.render(table) for f in funcs)]
    return "\n\n".join(parts)


# --------------------------------------------------------------------------- module file and import
def _source_of(module: str) -> str:
    """Source text of ``module``, found without importing it."""
    spec = importlib.util.find_spec(module)
    assert spec is not None and spec.origin
    return Path(spec.origin).read_text(encoding="utf-8")


def fingerprint(model: Model) -> str:
    """SHA-256 (16 hex digits) of the model's expressions and of the sources that generate its kernels."""
    h = hashlib.sha256()
    for part in (_cache.fingerprint(), *(_source_of(m) for m in SOURCE_MODULES), model.name,
                 sp.srepr(model.friction), sp.srepr(model.evolution)):
        h.update(part.encode())
        h.update(b"\0")
    return h.hexdigest()[:16]


def kernel_source(model: Model, fp: str | None = None) -> str:
    """Full source of the kernel module of ``model``: the templates, then the generated model section."""
    fp = fingerprint(model) if fp is None else fp
    header = (f"\n\n# {'-' * 75}\n# Model section of {model.name!r}, generated by granfric.simulation.codegen from\n"
              f"# F(z, v) = {model.friction}\n# G(s, v, z) = {model.evolution}\n\nFINGERPRINT = {fp!r}\n\n")
    methods = "\n\n".join(_source_of(m) for m in TEMPLATE_MODULES)
    return methods + header + model_section(model)


#: kernel modules by fingerprint, and by model (a model is hashed by identity)
_loaded: dict[str, ModuleType] = {}
_by_model: dict[Model, ModuleType] = {}
def load_kernels(model: Model | None = None) -> ModuleType:
    """The compiled kernel module of ``model`` (default LZH2000), generated and imported once per process.

    Two models with the same expressions share one module.  The file is written
    once (its name is its content's fingerprint) and imported under that name.
    """
    model = default_model(model)
    if model in _by_model:
        return _by_model[model]
    fp = fingerprint(model)
    if fp in _loaded:
        return _by_model.setdefault(model, _loaded[fp])
    name = f"granfric_kernels_{re.sub(r'[^0-9A-Za-z_]', '_', model.name)}_{fp}"
    path = kernel_dir() / f"{name}.py"
    write_once(path, kernel_source(model, fp))
    spec = importlib.util.spec_from_file_location(name, path)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module
    spec.loader.exec_module(module)
    _loaded[fp] = _by_model[model] = module
    return module
