"""The symbolic model: the single source of truth.

The dimensional equations of Lacombe, Zapperi & Herrmann (2000) are written
here once, as sympy expressions:

.. math::

    m \\ddot x = k (V t - x) - F(z, \\dot x)                          \\quad (1)

    F(z, \\dot x) = F_d - \\beta (z - z_m)/R - \\nu \\dot x (z - z_m)/R  \\quad (2)

    \\dot z = -(z - A F_{ext})/\\eta - \\dot x (z - z_m)/R,
    \\quad F_{ext} = k (V t - x)                                       \\quad (3, 7)

Everything else (the autonomous first-order field, the quasi-static reduction,
the dimensionless form of Eqs. 4-6, and all of :mod:`granfric.model.derivation`) is
derived from these expressions.

The autonomous state is ``(s, v, z)`` with ``s = V t - x`` the spring stretch
(m), ``v = dx/dt`` (m/s) and ``z`` the dilatancy (m).  In the quasi-static
limit (no inertia) the velocity is fixed by force balance ``k s = F(z, v)`` and
the state is ``(s, z)``.

The model files ``lzh`` and ``lzh-coupled`` (:mod:`granfric.model.catalog`) hold
the same friction and dilatancy law as data, and every run goes through them;
the tests compare them with these expressions.  :func:`numeric_rhs` and
:func:`numeric_jacobian` lambdify :func:`field`, an independent route to the
paper's sliding field.
"""
from __future__ import annotations

from functools import cache

import numpy as np
import sympy as sp

from granfric.model.params import PARAM_INFO, Params

__all__ = [
    "PARAM_SYMBOLS",
    "STATE",
    "SYMBOLS",
    "TILDE",
    "dilatancy_rate",
    "dimensional_equations",
    "dimensionless_field",
    "field",
    "friction",
    "numeric_jacobian",
    "numeric_rhs",
    "quasistatic_velocity",
    "state_symbols",
    "t",
]

#: time (s)
t = sp.Symbol("t", real=True)

#: parameter symbols, in the canonical order of :data:`granfric.PARAM_INFO`
SYMBOLS: dict[str, sp.Symbol] = {
    "nu": sp.Symbol("nu", positive=True),
    "eta": sp.Symbol("eta", positive=True),
    "m": sp.Symbol("m", positive=True),
    "R": sp.Symbol("R", positive=True),
    "z_m": sp.Symbol("z_m", positive=True),
    "beta": sp.Symbol("beta", positive=True),
    "k": sp.Symbol("k", positive=True),
    "V": sp.Symbol("V", positive=True),
    "F_d": sp.Symbol("F_d", positive=True),
    "A": sp.Symbol("A", positive=True),
}
assert list(SYMBOLS) == list(PARAM_INFO)
#: parameter symbols as a tuple, canonical order (the argument order of every lambdified function)
PARAM_SYMBOLS: tuple[sp.Symbol, ...] = tuple(SYMBOLS.values())

s, v, z = sp.symbols("s v z", real=True)
#: autonomous state symbols (spring stretch, slider velocity, dilatancy)
STATE: tuple[sp.Symbol, sp.Symbol, sp.Symbol] = (s, v, z)

nu, eta, m, R, z_m, beta, k, V, F_d, A = PARAM_SYMBOLS

#: dimensionless (tilde) symbols of Sec. II
TILDE: dict[str, sp.Symbol] = {
    name: sp.Symbol(f"{name}~", positive=True) for name in ("t", "eta", "m", "V", "F_d", "beta", "z_m", "A")
}
TILDE_STATE = sp.symbols("l~ v~ z~", real=True)


def friction(zz: sp.Expr, vv: sp.Expr) -> sp.Expr:
    """Friction force of Eq. (2) (valid for ``v > 0``), in N."""
    return F_d - beta * (zz - z_m) / R - nu * vv * (zz - z_m) / R


def dilatancy_rate(zz: sp.Expr, vv: sp.Expr, f_ext: sp.Expr) -> sp.Expr:
    """dz/dt of Eq. (7), ``-(z - A F_ext)/eta - v (z - z_m)/R`` (Eq. 3 at ``A = 0``), in m/s."""
    return -(zz - A * f_ext) / eta - vv * (zz - z_m) / R


def dimensional_equations(stress_coupled: bool = False) -> tuple[sp.Eq, sp.Eq]:
    """Eqs. (1)-(3) (or (1), (2), (7)) as sympy equations in ``x(t)``, ``z(t)``.

    Returns
    -------
    (eq_motion, eq_dilatancy) : tuple of sympy.Eq
        ``m x'' = k (V t - x) - F(z, x')`` and ``z' = -(z - A F_ext)/eta - x' (z - z_m)/R``;
        the ``A F_ext`` term is present only when ``stress_coupled``.
    """
    x_f, z_f = sp.Function("x")(t), sp.Function("z")(t)
    xd = x_f.diff(t)
    f_ext = k * (V * t - x_f)
    eq1 = sp.Eq(m * x_f.diff(t, 2), f_ext - friction(z_f, xd))
    rate = dilatancy_rate(z_f, xd, f_ext)
    eq3 = sp.Eq(z_f.diff(t), rate if stress_coupled else rate.subs(A, 0))
    return eq1, eq3


@cache
def _inertial_field(stress_coupled: bool) -> tuple[sp.Expr, sp.Expr, sp.Expr]:
    """First-order autonomous field (ds/dt, dv/dt, dz/dt) derived from Eqs. (1)-(3)."""
    eq1, eq3 = dimensional_equations(stress_coupled)
    x_f = sp.Function("x")(t)
    z_f = sp.Function("z")(t)
    xdd = sp.solve(eq1, x_f.diff(t, 2))[0]
    zd = eq3.rhs
    # substitute x = V t - s, x' = v, z(t) = z: the explicit t must cancel
    repl = {x_f.diff(t, 2): sp.Symbol("_xdd"), x_f.diff(t): v}
    sub = lambda e: sp.expand(e.subs(repl).subs(x_f, V * t - s).subs(z_f, z))
    dv = sub(xdd)
    dz = sub(zd)
    ds = V - v  # d(V t - x)/dt
    for e in (dv, dz):
        if e.has(t):  # pragma: no cover - structural guarantee of Eqs. 1-3
            raise AssertionError("the model is not autonomous in (s, v, z)")
    return (ds, sp.simplify(dv), sp.simplify(dz))


def quasistatic_velocity() -> sp.Expr:
    """Slider velocity from force balance ``k s = F(z, v)`` (the ``m -> 0`` limit of Eq. 1)."""
    sol = sp.solve(sp.Eq(k * s, friction(z, v)), v)
    assert len(sol) == 1
    return sp.simplify(sol[0])


@cache
def _quasistatic_field(stress_coupled: bool) -> tuple[sp.Expr, sp.Expr]:
    ds, _dv, dz = _inertial_field(stress_coupled)
    vq = quasistatic_velocity()
    return (sp.simplify(ds.subs(v, vq)), sp.simplify(dz.subs(v, vq)))


def field(inertia: bool = True, stress_coupled: bool = False) -> tuple[sp.Expr, ...]:
    """The autonomous vector field, derived from Eqs. (1)-(3)/(7).

    Parameters
    ----------
    inertia : bool
        True: state ``(s, v, z)``, field ``(ds/dt, dv/dt, dz/dt)``.
        False: the quasi-static limit, state ``(s, z)`` with ``v`` from force balance.
    stress_coupled : bool
        Include the ``A F_ext`` term of Eq. (7).
    """
    return _inertial_field(bool(stress_coupled)) if inertia else _quasistatic_field(bool(stress_coupled))


def state_symbols(inertia: bool = True) -> tuple[sp.Symbol, ...]:
    """State symbols matching :func:`field`: ``(s, v, z)`` or ``(s, z)``."""
    return STATE if inertia else (s, z)


@cache
def dimensionless_field(stress_coupled: bool = False) -> tuple[sp.Expr, sp.Expr, sp.Expr]:
    """Eqs. (4)-(6), derived from the dimensional field by the paper's substitutions.

    Substitutions (Sec. II): ``t = t~ nu/k``, ``x = R x~``, ``z = R z~``, ``v = v~ R k/nu``,
    ``m = m~ nu^2/k``, ``V = V~ R k/nu``, ``eta = eta~ nu/k``, ``beta = beta~ R k``,
    ``F_d = F_d~ R k``, ``z_m = z_m~ R`` and ``A = A~ / k``; the state variable
    ``l~ = V~ t~ - x~ - F_d~`` means ``s = R (l~ + F_d~)``.

    Returns
    -------
    (dl~/dt~, m~ dv~/dt~, dz~/dt~) : tuple of sympy expressions in ``l~, v~, z~``
        Note the second component is multiplied by ``m~``, as printed in Eq. (5).
    """
    T = TILDE
    lt, vt, zt = TILDE_STATE
    time_scale = nu / k          # dt = time_scale * dt~
    param_sub = {
        m: T["m"] * nu**2 / k, V: T["V"] * R * k / nu, eta: T["eta"] * nu / k,
        beta: T["beta"] * R * k, F_d: T["F_d"] * R * k, z_m: T["z_m"] * R, A: T["A"] / k,
    }
    state_sub = {s: R * (lt + T["F_d"]), v: vt * R * k / nu, z: R * zt}
    ds, dv, dz = _inertial_field(bool(stress_coupled))

    def conv(expr: sp.Expr, scale: sp.Expr) -> sp.Expr:
        e = expr.subs(state_sub, simultaneous=True).subs(param_sub, simultaneous=True)
        return sp.simplify(e * time_scale / scale)

    dl_t = conv(ds, R)
    dv_t = sp.simplify(T["m"] * conv(dv, R * k / nu))
    dz_t = conv(dz, R)
    for e in (dl_t, dv_t, dz_t):
        leftover = e.free_symbols & {nu, k, R}
        if leftover:  # pragma: no cover - the scaling of Sec. II removes nu, k, R
            raise AssertionError(f"dimensionless form still contains {leftover}")
    return dl_t, dv_t, dz_t


@cache
def _rhs_lambdas(inertia: bool, stress_coupled: bool):
    f = field(inertia, stress_coupled)
    return sp.lambdify((state_symbols(inertia), PARAM_SYMBOLS), f, modules="numpy", cse=True)


def numeric_rhs(params: Params, inertia: bool | None = None):
    """Numpy right-hand side of the sliding phase, lambdified from :func:`field`.

    Parameters
    ----------
    params : Params
        Parameters (SI).  The ``A F_ext`` term is included iff ``params.A != 0``.
    inertia : bool, optional
        Default ``params.m > 0``.

    Returns
    -------
    f : callable
        ``f(y) -> dy/dt`` with ``y = (s, v, z)`` (inertia) or ``(s, z)``; ``y`` may
        be an array of shape ``(n_state, ...)``.
    """
    if inertia is None:
        inertia = not params.quasistatic
    if inertia and params.quasistatic:
        raise ValueError("inertia=True needs m > 0; use inertia=False for the quasi-static model")
    fn = _rhs_lambdas(bool(inertia), params.stress_coupled)
    pvals = tuple(params.as_dict().values())

    def rhs(y):
        y = np.asarray(y, dtype=float)
        out = fn(tuple(y), pvals)
        return np.array(np.broadcast_arrays(*out))

    return rhs


@cache
def _jacobian_lambda(inertia: bool, stress_coupled: bool):
    X = state_symbols(inertia)
    J = sp.Matrix(field(inertia, stress_coupled)).jacobian(X)
    return sp.lambdify((X, PARAM_SYMBOLS), J.tolist(), modules="numpy", cse=True)


def numeric_jacobian(params: Params, y, inertia: bool) -> np.ndarray:
    """Jacobian of the sliding field at the state ``y``, lambdified from :func:`field`.

    Parameters
    ----------
    params : Params
        Parameters (SI); the ``A F_ext`` term is included iff ``params.A != 0``.
    y : sequence of float
        ``(s, v, z)``.  For ``inertia=False`` the quasi-static Jacobian in ``(s, z)``
        is returned and ``v`` is ignored (it follows from force balance).
    inertia : bool
        3x3 inertial Jacobian, or 2x2 quasi-static one.
    """
    s_, v_, z_ = (float(c) for c in y)
    state = (s_, v_, z_) if inertia else (s_, z_)
    fn = _jacobian_lambda(bool(inertia), params.stress_coupled)
    return np.array(fn(state, tuple(params.as_dict().values())), dtype=float)
