r"""The Hopf normal form along the critical stiffness k*(V) of any :class:`~granfric.model.spec.Model`.

Everything comes from the model's sympy derivations (:mod:`granfric.model.linear`):
steady sliding, the roots in k of the Hopf condition, and the exact multilinear
forms of the field, printed once into the model's generated modules
(:func:`granfric.analysis.generated.model_module`: numpy functions and arb
functions, cached on disk), so that a warm process does no symbolic work.

Double route (vectorised).  The symbolic k* roots, the steady state and the
derivative tensors are evaluated on the whole array of drive velocities;
:func:`~granfric.analysis.lyapunov.lyapunov_core` gives l1 and its error
estimate at every point.  Of the real positive roots the largest
one with a simple pair ``+- i omega`` on the axis is the critical stiffness.
Models whose steady sliding or k* sympy cannot solve fall back to the numeric
point-by-point route (:func:`steady_values`, :func:`critical_stiffness`).

Ball route.  Where the estimate cannot decide the sign of l1 (or everywhere,
``certify='all'``) l1 is enclosed with
:func:`~granfric.analysis.enclosure.ball_lyapunov`: the k* root, the steady
state and the derivatives are evaluated in arb balls
(:func:`~granfric.analysis.balls.ball_function`) at the binary parameter
values, so the enclosure holds for the exact point on the curve at that V (an
interval of V for the l2 of a Bautin point).  Without a closed form the
enclosure is that of :func:`~granfric.analysis.normal_form.first_lyapunov_coefficient`
at the binary values of k* and of the steady state.

Degenerate by derivation.  For a planar field (the quasi-static reduction of a
one-state law) :func:`planar_l1_vanishes` decides symbolically whether l1 is
identically zero along the whole curve: Kuznetsov's formula with the frequency
as a symbol, its real part taken exactly and reduced modulo
``omega^2 = det J``.  Only then is a point labelled ``degenerate``.
"""
from __future__ import annotations

import hashlib
import math
import types
from collections.abc import Callable
from dataclasses import dataclass, field
from functools import cache, partial
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from granfric.analysis import generated
from granfric.analysis.enclosure import EnclosureError, ball_lyapunov, criticality_from_enclosure
from granfric.analysis.lyapunov import NumericForms, criticality_label, lyapunov_core
from granfric.model.cache import cached
from granfric.model.errors import ModelError
from granfric.model.params import ParameterError
from granfric.model.values import ModelParams

if TYPE_CHECKING:  # annotations only: the symbolic side is imported where a module is generated
    import sympy as sp

    from granfric.model.spec import Model

__all__ = ["CERTIFY_MODES", "K_STAR_ROUTES", "TRANSVERSAL_RTOL", "BautinPoint", "HopfCurve", "bautin_points",
           "critical_stiffness", "criticality_segments", "crossing_speed", "hopf_curve", "hopf_frequency",
           "jacobian_at", "jacobian_k_derivative", "k_star_route", "model_info", "planar_l1_vanishes", "reported_l1",
           "steady_friction_at", "steady_values"]

#: relative size of a negative or imaginary part below which a k* root counts as real and positive
ROOT_TOL = 1e-9
#: part of the on-disk cache key of the symbolic proofs of this module: its own source
_SOURCE_DIGEST = hashlib.sha256(Path(__file__).read_bytes()).hexdigest()[:12]
#: points of the stiffness grid on which a numeric k* is bracketed
K_GRID = 161
#: the routes to k*: roots of the derived Hopf condition, or sign changes of numpy eigenvalues
K_STAR_ROUTES = ("symbolic", "numeric")
#: relative tolerance on the real part of the critical pair along the curve
PAIR_TOL = 1e-7
#: smallest ``|Re dlambda/dk| / |dlambda/dk|`` of the critical pair that counts as a transversal crossing
#: (a Hopf point); below it the pair stays on the axis as k varies (round-off is near 1e-16)
TRANSVERSAL_RTOL = 1e-9
#: where l1 is enclosed in balls: where the double estimate cannot decide, everywhere, nowhere
CERTIFY_MODES = ("auto", "all", "none")
#: this module's source decides what its module of the planar proof holds: it joins its key
_SOURCES = ("granfric.analysis.hopf",)


# ---------------------------------------------------------------------------
# the generated modules of a model: printed once, imported by every later process
# ---------------------------------------------------------------------------
def _point(p, part: str = "steady") -> types.ModuleType:
    """A numpy module of the model of ``p`` (values or the model itself): :func:`generated.point_source`."""
    return generated.model_module(p, part, partial(generated.point_source, part=part))


def _linear(p, inertia: bool) -> types.ModuleType:
    return _point(p, f"linear{int(bool(inertia))}")


def _balls(p, inertia: bool, order: int) -> types.ModuleType:
    """The arb module of the model of ``p`` for one variant and derivative order: :func:`generated.ball_source`."""
    return generated.model_module(p, f"balls{int(bool(inertia))}-{order}",
                                  partial(generated.ball_source, inertia=bool(inertia), order=order))


# ---------------------------------------------------------------------------
# steady sliding, Jacobian and k* at one parameter point
# ---------------------------------------------------------------------------
#: residual of the steady-sliding equations, relative to the size of their terms, accepted as converged
STEADY_RTOL = 1e-12


def _converged(f, jac, x: np.ndarray, vals: list) -> bool:
    """True when ``|f(x)| <= STEADY_RTOL |J| |x|`` componentwise: Newton stopped at round-off, not short of it."""
    with np.errstate(all="ignore"):
        resid = np.abs(np.asarray(f(x, vals), dtype=float))
        scale = np.abs(np.asarray(jac(x, vals), dtype=float)) @ np.abs(x)
    return bool(np.all(np.isfinite(resid)) and np.all(resid <= STEADY_RTOL * scale))


#: starting values of the numeric steady-state search (every unknown the same)
STEADY_GUESSES = (1.0, 1e-3, 1e3, 1e-6, 1e6)
#: two roots of the search closer than this (relative) are the same steady state
SAME_ROOT_RTOL = 1e-8


def _numeric_steady(p: ModelParams) -> np.ndarray:
    """Steady sliding by Newton from each of :data:`STEADY_GUESSES` (for laws sympy cannot solve).

    A root counts only when its residual is at round-off (:func:`_converged`, whatever the solver
    reports) and it lies in the model's declared ranges; the distinct roots must be exactly one.

    Raises
    ------
    ModelError
        No root, or more than one (each named).
    """
    from scipy.optimize import root

    g = _point(p)
    f, jac = g.steady_equations, g.steady_jacobian
    vals = list(p.values())
    lo, hi = (np.asarray(b, dtype=float) for b in g.ranges(vals))
    roots: list[np.ndarray] = []
    with np.errstate(all="ignore"):
        for guess in STEADY_GUESSES:
            x = root(f, np.full(1 + len(g.STATE), guess), args=(vals,), jac=jac, method="hybr",
                     options={"xtol": 1e-14}).x
            if not (np.all(np.isfinite(x)) and _converged(f, jac, x, vals) and np.all((lo <= x) & (x <= hi))):
                continue
            if not any(np.all(np.abs(x - r) <= SAME_ROOT_RTOL * np.abs(r)) for r in roots):
                roots.append(x)
    names = ("s", *g.STATE)
    if len(roots) > 1:
        found = "; ".join(", ".join(f"{n} = {v:.10g}" for n, v in zip(names, r)) for r in roots)
        raise ModelError(f"model {g.NAME!r}: {len(roots)} steady states found numerically at v = V, not one: "
                         f"{found} (the stability analysis needs a unique steady state)")
    if not roots:
        raise ModelError(f"model {g.NAME!r}: no steady sliding found numerically at {dict(p)}")
    return np.array([roots[0][0], p["V"], *roots[0][1:]])


def _real(x) -> np.ndarray:
    """``x`` as a float array; complex parts become NaN (a steady state or friction that is not real)."""
    z = np.asarray(x, dtype=complex)
    return np.where(z.imag == 0, z.real, np.nan)


def _check_finite(p: ModelParams, y: np.ndarray) -> np.ndarray:
    """``y``, or a :class:`ModelError` when steady sliding or the friction there is not finite and real."""
    g = _point(p)
    names = ("s", "v", *g.STATE)
    with np.errstate(all="ignore"):
        F = float(_real(g.friction(tuple(np.nan_to_num(y)), tuple(p.values()))))
    if not (np.all(np.isfinite(y)) and np.isfinite(F)):
        state = ", ".join(f"{n} = {x:.6g}" for n, x in zip(names, y))
        raise ModelError(f"model {g.NAME!r}: the friction is not finite at steady sliding "
                         f"(F = {F:.6g} at {state}) for the values {dict(p)}")
    return y


def _steady_values(p: ModelParams) -> tuple[np.ndarray, str]:
    """Steady sliding ``(s, v, q...)`` at ``p`` and how it was found: ``"symbolic"`` or ``"numeric"``.

    Raises
    ------
    ModelError
        When there is no steady sliding, or the friction is not finite there.
    """
    g = _point(p)
    if g.STEADY_ERROR is not None:
        raise ModelError(g.STEADY_ERROR)
    if not hasattr(g, "steady"):
        return _check_finite(p, _numeric_steady(p)), "numeric"
    with np.errstate(all="ignore"):
        y = _real(g.steady(*p.values()))
    return _check_finite(p, y), "symbolic"


def _jacobian_at(p: ModelParams, inertia: bool = True) -> np.ndarray:
    """The Jacobian of the field at steady sliding: ``(s, v, q...)`` with inertia, ``(s, q...)`` without."""
    y, _route = _steady_values(p)
    return np.array(_linear(p, inertia).jacobian(*p.values(), *y), dtype=float)


def _k_roots_fn(p, inertia: bool):
    """The generated roots in k of the Hopf condition, or None where sympy gave none."""
    return getattr(_linear(p, inertia), "k_roots", None)


def _pair_abscissa(p: ModelParams, k: float, inertia: bool) -> float:
    """The largest real part among the non-real eigenvalues of the Jacobian at stiffness k (NaN when all are
    real): its sign changes in k bracket the Hopf points."""
    with np.errstate(all="ignore"):
        lam = np.linalg.eigvals(_jacobian_at(p.replace(k=k), inertia))
    pairs = lam[lam.imag != 0]
    return float(pairs.real.max()) if pairs.size and np.all(np.isfinite(lam)) else math.nan


def _numeric_k_roots(p: ModelParams, inertia: bool) -> list[float]:
    """Roots in k of the Hopf condition from the numpy eigenvalues of the numeric Jacobian.

    The real part of the rightmost complex pair is evaluated on a log grid of
    :data:`K_GRID` stiffnesses from 1e-8 to 1e8 times ``p.k``; each sign change is
    refined by Brent's method to round-off.  For any state dimension, as
    :func:`_pair_crosses` then checks each root.
    """
    from scipy.optimize import brentq

    grid = p["k"] * np.logspace(-8, 8, K_GRID)
    vals = [_pair_abscissa(p, k, inertia) for k in grid]
    out = []
    for (k0, f0), (k1, f1) in zip(zip(grid, vals), zip(grid[1:], vals[1:])):
        if np.isfinite(f0) and np.isfinite(f1) and f0 * f1 < 0:
            out.append(brentq(lambda k: _pair_abscissa(p, k, inertia), k0, k1, xtol=1e-300,
                              rtol=4 * np.finfo(float).eps))
    return out


def k_star_route(model, inertia: bool = True) -> str:
    """How :func:`_k_star_at` finds k* for ``model`` (a model or its values): ``"symbolic"`` (roots of the
    derived Hopf condition ``Delta_{n-1} = 0``) or ``"numeric"`` (sign changes of the rightmost complex pair's
    real part, numpy eigenvalues)."""
    return "symbolic" if _k_roots_fn(model, inertia) is not None else "numeric"


def _jacobian_k_derivative(p: ModelParams, inertia: bool = True) -> np.ndarray:
    """``dJ/dk`` at steady sliding: the explicit dependence on k and that through the steady state.

    The steady state's derivative comes from implicit differentiation of its
    equations ``f(s, q; k) = 0``: ``d(s, q)/dk = -f_x^{-1} f_k`` (``v = V`` does not move).
    """
    y, _route = _steady_values(p)
    g = _point(p)
    vals = list(p.values())
    u = np.delete(y, 1)
    with np.errstate(all="ignore"):
        du = -np.linalg.solve(np.array(g.steady_jacobian(u, vals), dtype=float),
                              np.array(g.steady_k_derivative(u, vals), dtype=float))
        mats = [np.array(m, dtype=float) for m in _linear(p, inertia).k_derivatives(*vals, *y)]
    dy = np.insert(du, 1, 0.0)
    return mats[0] + sum(d * m for d, m in zip(dy, mats[1:]))


def _crossing_speed(p: ModelParams, k: float, inertia: bool = True) -> complex:
    """``d lambda/dk`` of the critical eigenvalue (:func:`_critical_index`) at stiffness ``k``.

    First-order perturbation theory, ``w^H (dJ/dk) u / (w^H u)`` with the right
    eigenvector ``u`` and the left one ``w^H``, the matching row of the inverse of
    the eigenvector matrix, and the exact ``dJ/dk`` of
    :func:`_jacobian_k_derivative`: no finite difference, so a pair that stays on
    the imaginary axis for every k (e.g. a friction law with ``sigma = 0``) gives
    a real part at round-off.
    """
    pk = p.replace(k=k)
    lam, right = np.linalg.eig(_jacobian_at(pk, inertia))
    i = _critical_index(lam)
    wh, u = np.linalg.inv(right)[i], right[:, i]
    return complex(wh @ _jacobian_k_derivative(pk, inertia) @ u / (wh @ u))


def _critical_index(lam: np.ndarray) -> int:
    """Index in ``lam`` of the critical eigenvalue: of those with a positive imaginary part the one nearest the
    imaginary axis (at a Hopf point, ``+i omega`` of the pair on it, whatever the other pairs' frequencies), or
    of all eigenvalues the one nearest the axis when none is complex."""
    upper = np.flatnonzero(lam.imag > 0)
    pool = upper if upper.size else np.arange(lam.size)
    return int(pool[np.argmin(np.abs(lam[pool].real))])


def hopf_frequency(p: ModelParams, k: float, inertia: bool = True) -> float:
    """``omega`` (rad/s) of the critical pair of the Jacobian at steady sliding at stiffness ``k``
    (:func:`_critical_index`): at ``k = k*`` (:func:`critical_stiffness`) the pair ``+- i omega`` on the axis."""
    lam = np.linalg.eigvals(_jacobian_at(p.replace(k=float(k)), inertia))
    return float(abs(lam[_critical_index(lam)].imag))


def _transversal(p: ModelParams, k: float, inertia: bool) -> bool:
    with np.errstate(all="ignore"):
        d = _crossing_speed(p, k, inertia)
    return bool(np.isfinite(d) and abs(d.real) > TRANSVERSAL_RTOL * abs(d))


def _pair_crosses(p: ModelParams, k: float, inertia: bool) -> bool:
    """A simple pair ``+- i omega`` on the axis at k that crosses it transversally as k varies (a Hopf point)."""
    lam = np.linalg.eigvals(_jacobian_at(p.replace(k=k), inertia))
    pair = lam[_critical_index(lam)]
    on_axis = bool(abs(pair.imag) > 0 and abs(pair.real) <= 1e-6 * abs(pair))
    return on_axis and _transversal(p, k, inertia)


# ---------------------------------------------------------------------------
# the point functions of ``p`` (model ``p.model``)
# ---------------------------------------------------------------------------
def model_info(p) -> dict:
    """What a summary states about the model of ``p`` (values or the model): ``name``, ``state`` (list),
    ``units`` (parameter -> unit), ``can_stick`` and ``reference``, from its generated module."""
    g = _point(p)
    return dict(name=g.NAME, state=list(g.STATE), units=dict(g.UNITS), can_stick=g.CAN_STICK, reference=g.REFERENCE)


def steady_friction_at(p: ModelParams) -> tuple[float, float] | None:
    """``(F_c, dF_c/dV)`` of steady sliding at ``p`` (N, kg/s; Eqs. 11 and 12, corrected, for the paper's model)
    where steady sliding has a closed form, else None."""
    g = _point(p, "friction")
    if not hasattr(g, "F_c"):
        return None
    return float(g.F_c(*p.values())), float(g.dFc_dV(*p.values()))


def steady_values(p: ModelParams) -> tuple[np.ndarray, str]:
    """Steady sliding ``(s, v, q...)`` of ``p.model`` at ``p`` (Eq. 8 for the paper's model) and how it was
    found: ``"symbolic"`` or ``"numeric"``.

    Raises
    ------
    ModelError
        When there is no steady sliding, or the friction is not finite there.
    """
    return _steady_values(p)


def jacobian_at(p: ModelParams, inertia: bool = True) -> np.ndarray:
    """The Jacobian at steady sliding: ``(s, v, q...)`` with inertia, ``(s, q...)`` without."""
    return _jacobian_at(p, inertia)


def jacobian_k_derivative(p: ModelParams, inertia: bool = True) -> np.ndarray:
    """``dJ/dk`` at steady sliding, through the steady state included (see :func:`crossing_speed`)."""
    return _jacobian_k_derivative(p, inertia)


def crossing_speed(p: ModelParams, k: float, inertia: bool = True) -> complex:
    """``d lambda/dk`` of the critical pair at stiffness ``k``: first-order perturbation theory with the exact
    ``dJ/dk`` (no finite difference), so a pair that stays on the axis for every k has a real part at round-off."""
    return _crossing_speed(p, k, inertia)


def critical_stiffness(p: ModelParams, inertia: bool = True, route: str | None = None) -> float | None:
    """The critical stiffness k* (N/m; Eq. 9 with inertia, Eq. 10 without, for the paper's model) at the other
    values of ``p``: the largest real positive root of the Hopf condition where a pair crosses the imaginary axis
    transversally; None when there is none.  ``route`` as in :func:`k_star_route`."""
    return _k_star_at(p, inertia, route)


def _k_star_at(p: ModelParams, inertia: bool = True, route: str | None = None) -> float | None:
    """The critical stiffness k* (N/m) at the other values of ``p``: where a pair ``+- i omega`` crosses.

    The Hopf condition ``Delta_{n-1} = 0`` is solved for k symbolically
    (:func:`granfric.model.linear.linearize`); of its roots the real positive
    ones at which the spectrum has a pair on the imaginary axis are kept, and
    the largest is returned (steady sliding is stable for stiffer springs).
    A root where the pair does not cross the axis transversally
    (``Re dlambda/dk = 0``, :func:`_crossing_speed`) is no Hopf point and is
    dropped.  None when there is no such root.

    ``route`` is :func:`k_star_route` by default (the symbolic roots where they
    were derived); ``"numeric"`` takes the eigenvalue route of
    :func:`_numeric_k_roots` for any model.
    """
    if route not in (None, *K_STAR_ROUTES):
        raise ParameterError(f"route must be one of {', '.join(K_STAR_ROUTES)}, got {route!r}")
    fn = _k_roots_fn(p, inertia) if route != "numeric" else None
    if route == "symbolic" and fn is None:
        raise ModelError(f"model {_point(p).NAME!r}: no symbolic k* ({'inertial' if inertia else 'quasi-static'}): "
                         "steady sliding has no closed form or the state is too large; use route='numeric'")
    if fn is None:
        real = _numeric_k_roots(p, inertia)
    else:
        roots = np.atleast_1d(np.array(fn(*p.values()), dtype=complex))
        real = [r.real for r in roots if np.isfinite(r) and abs(r.imag) <= ROOT_TOL * abs(r) and r.real > 0]
    good = [k for k in real if _pair_crosses(p, k, inertia)]
    return max(good) if good else None


def _forms(p, inertia: bool) -> NumericForms:
    """The derivative tensors of the field to order :data:`generated.HOPF_ORDER` from the generated module."""
    return _numeric_forms(_point(p, f"forms{int(bool(inertia))}"))


@cache
def _numeric_forms(g: types.ModuleType) -> NumericForms:
    if g.QS_ERROR is not None:
        raise ModelError(g.QS_ERROR)
    return NumericForms(g.forms, g.FORMS_N, generated.HOPF_ORDER)


# ---------------------------------------------------------------------------
# l1 identically zero along the curve (planar fields)
# ---------------------------------------------------------------------------
def _simp(e: sp.Expr) -> sp.Expr:
    import sympy as sp
    e = sp.expand_log(sp.logcombine(e, force=True), force=True)
    return sp.factor(sp.cancel(sp.powsimp(sp.powdenest(e, force=True), force=True)))


def _planar_c1(A: sp.Matrix, B: Callable, C: Callable, w: sp.Symbol) -> sp.Expr:
    """``2 c1`` of Kuznetsov's formula for a planar field with unnormalised q, the frequency the symbol w."""
    import sympy as sp
    I = sp.I
    q = sp.Matrix([A[0, 1], I * w - A[0, 0]])
    pbar = sp.Matrix([[I * w - A[1, 1], A[0, 1]]])
    qb = q.subs(I, -I)
    h20 = (2 * I * w * sp.eye(2) - A).LUsolve(B(q, q))
    h11 = -A.LUsolve(B(q, qb))
    F21 = C(q, q, qb) + B(qb, h20) + 2 * B(q, h11)
    return (pbar * F21)[0] / (pbar * q)[0]


@cache
def planar_l1_vanishes(model: Model, inertia: bool = False) -> bool:
    """True when l1 = 0 identically along k = k*(V) of a planar field, by exact symbolic reduction.

    The derivatives of the field to order 3 are taken at the symbolic steady
    state and k*, each simplified; ``Re(c1)`` (all symbols real: conjugation
    is ``i -> -i``) has its numerator reduced modulo ``w^2 - det J`` and must
    cancel to 0.  The normalisation of q only scales c1 by a positive factor.
    False when the field is not planar, k* has no single closed form, or the
    reduction leaves anything (which is no proof that l1 != 0).  Logarithms
    and powers are expanded as for positive arguments (``force=True``): the
    physical range of velocities and state variables.  The answer is cached
    in memory and on disk (:func:`granfric.model.cache.cached`) under the
    model's digest and this module's source.
    """
    from granfric.model.linear import model_digest
    key = f"planar-l1-{model.name}-{model_digest(model)}-{_SOURCE_DIGEST}-{int(bool(inertia))}"
    return bool(cached(key, lambda: _planar_l1_vanishes(model, inertia)))


def _planar_l1_vanishes(model: Model, inertia: bool) -> bool:
    import sympy as sp

    from granfric.model.linear import linearize
    X = model.state_symbols(inertia)
    lin = linearize(model, inertia)
    if len(X) != 2 or lin.steady is None or len(lin.k_star) != 1:
        return False
    f = model.field(inertia)
    at = {**{x: lin.steady[x] for x in X}}
    kst = lin.k_star[0]
    d = lambda e, *xs: _simp(sp.diff(e, *xs).subs(at).subs(model.symbols["k"], kst))
    A = sp.Matrix(2, 2, lambda i, j: d(f[i], X[j]))
    T2: dict[tuple, sp.Expr] = {(i, j, l): d(f[i], X[j], X[l]) for i in range(2) for j in range(2) for l in range(j, 2)}
    T3: dict[tuple, sp.Expr] = {(i, *mi): d(f[i], *(X[j] for j in mi)) for i in range(2)
          for mi in ((0, 0, 0), (0, 0, 1), (0, 1, 1), (1, 1, 1))}
    B = lambda u, v: sp.Matrix([sum(T2[(i, *sorted((j, l)))] * u[j] * v[l] for j in range(2) for l in range(2))
                                for i in range(2)])
    C = lambda u, v, z: sp.Matrix([sum(T3[(i, *sorted((j, l, r)))] * u[j] * v[l] * z[r] for j in range(2)
                                       for l in range(2) for r in range(2)) for i in range(2)])
    w = sp.Symbol("w", positive=True)
    c1 = _planar_c1(A, B, C, w)
    num = sp.expand(sp.numer(sp.together(c1 + c1.subs(sp.I, -sp.I))))
    W2 = sp.expand(-A[0, 0] ** 2 - A[0, 1] * A[1, 0])
    rem = sp.rem(sp.Poly(num, w), sp.Poly(w**2 - W2, w)).as_expr()
    return bool(sp.simplify(sp.factor(sp.cancel(rem))) == 0)


def _planar_text(model: Model) -> str:
    return generated.module_text(f"Whether l1 vanishes identically on the quasi-static Hopf curve of {model.name!r}.",
                                 {"L1_VANISHES": bool(planar_l1_vanishes(model, False))}, [])


def _degenerate_reason(p, inertia: bool) -> str | None:
    if inertia or not generated.model_module(p, "planar0", _planar_text, _SOURCES).L1_VANISHES:
        return None
    return (f"quasi-static {_point(p).NAME} at k = k*(V): Kuznetsov's l1 reduces symbolically to 0 for every "
            "parameter value (the Hopf point is degenerate: l1 does not decide its criticality)")


# ---------------------------------------------------------------------------
# the curve
# ---------------------------------------------------------------------------
def criticality_segments(V, labels) -> list[tuple[float, float, str]]:
    """Maximal runs of equal labels along ``V``: ``[(V_first, V_last, label), ...]``."""
    out: list[tuple[float, float, str]] = []
    for Vi, c in zip(V, labels):
        if out and out[-1][2] == c:
            out[-1] = (out[-1][0], float(Vi), str(c))
        else:
            out.append((float(Vi), float(Vi), str(c)))
    return out


def reported_l1(l1: float, l1_err: float, lo: float, hi: float, certified: bool) -> dict:
    """The l1 a result states: the double with its error estimate, unless a rigorous enclosure ``[lo, hi]``
    excludes it; then the enclosure's midpoint and its distance to the farther end (the half-width, or one
    rounding more), so that the value never contradicts the label taken from the enclosure.  ``l1_route`` says which.
    """
    if certified and not lo <= l1 <= hi:
        mid = 0.5 * (lo + hi)    # rounded: its distance to the farther end bounds its error (exact in doubles)
        return dict(l1=mid, l1_err=max(mid - lo, hi - mid), l1_route="enclosure midpoint (the double lay "
                    "outside the rigorous enclosure)")
    return dict(l1=float(l1), l1_err=float(l1_err), l1_route="double")



@dataclass(frozen=True)
class BautinPoint:
    """A generalised-Hopf point on the curve: l1(V) = 0 (SI).

    Normal form ``r' = r (beta1 + omega l1 r^2 + omega l2 r^4)``: with ``l2 < 0``
    the fold of cycles emanates into the subcritical side (l1 > 0), where an
    unstable small cycle and a stable larger one coexist with the stable
    equilibrium (local hysteresis); with ``l2 > 0`` it emanates into the
    supercritical side, where the stable small cycle is surrounded by an
    unstable one.

    Attributes
    ----------
    V, k_star, omega : float
        Midpoint of ``V_interval``, k* and the Hopf frequency there.
    l2, l2_err : float
        Midpoint and radius of ``l2_enclosure``.
    V_interval : (float, float) or None
        Certified: the enclosures of l1 at its two ends exclude 0 with opposite
        signs, so l1 = 0 in between (l1 is continuous along the curve).
    l2_enclosure : (float, float) or None
        Rigorous enclosure of l2 for every V in ``V_interval``.
    """

    V: float
    k_star: float
    omega: float
    l2: float
    l2_err: float = 0.0
    V_interval: tuple[float, float] | None = None
    l2_enclosure: tuple[float, float] | None = None

    @property
    def rel_width(self) -> float | None:
        """``(V_hi - V_lo) / V_lo`` of the certified interval."""
        if self.V_interval is None:
            return None
        return (self.V_interval[1] - self.V_interval[0]) / self.V_interval[0]

    def as_dict(self) -> dict:
        return dict(V=self.V, k_star=self.k_star, omega=self.omega, l2=self.l2,
                    V_interval=list(self.V_interval) if self.V_interval else None,
                    rel_width=self.rel_width,
                    l2_enclosure=list(self.l2_enclosure) if self.l2_enclosure else None)



@dataclass(frozen=True)
class HopfCurve:
    """The Hopf curve k*(V) of a model with the first Lyapunov coefficient on it (SI).

    Attributes
    ----------
    model : str
    inertia : bool
        State ``(s, v, q...)`` with inertia, ``(s, q...)`` in the quasi-static reduction.
    V, k_star, omega, l1, l1_err : ndarray
        Points that have a Hopf point (a real positive k* with a simple pair on the axis);
        ``l1`` as in :mod:`granfric.analysis.normal_form`, ``l1_err`` its error estimate.
    l1_lo, l1_hi : ndarray
        Rigorous enclosure of l1 where ``certified`` (``[0, 0]`` where degenerate), NaN elsewhere.
    certified : ndarray of bool
        Points whose label comes from a ball enclosure (or from the derivation).
    criticality : ndarray of str
        'subcritical' / 'supercritical' where the enclosure (else the estimate) decides the sign,
        'undecided' where it does not, 'degenerate' only with ``degenerate_reason``.
    root : ndarray of int
        Index of the chosen root in ``linearize(model, inertia).k_star`` (-1: numeric k*).
    excluded_V : ndarray
        Requested velocities with no Hopf point.
    degenerate_reason : str or None
        Why l1 = 0 exactly along the whole curve, when it does by derivation.
    """

    model: str
    inertia: bool
    V: np.ndarray
    k_star: np.ndarray
    omega: np.ndarray
    l1: np.ndarray
    l1_err: np.ndarray
    l1_lo: np.ndarray
    l1_hi: np.ndarray
    certified: np.ndarray
    criticality: np.ndarray
    root: np.ndarray
    excluded_V: np.ndarray = field(default_factory=lambda: np.empty(0))
    degenerate_reason: str | None = None

    def segments(self) -> list[tuple[float, float, str]]:
        """Maximal runs of equal criticality: ``[(V_first, V_last, label), ...]``."""
        return criticality_segments(self.V, self.criticality)

    def points(self) -> list[dict]:
        """JSON-ready list of ``{V, k_star, omega, l1, l1_err, l1_route, l1_enclosure, certified, criticality}``.

        ``l1_enclosure`` is ``[lo, hi]`` where certified, else None; ``l1`` is :func:`reported_l1`'s.
        """
        cert = self.certified if len(self.certified) == len(self.V) else np.zeros(len(self.V), dtype=bool)
        out = []
        for i in range(len(self.V)):
            enc = [float(self.l1_lo[i]), float(self.l1_hi[i])] if cert[i] else None
            l1 = reported_l1(float(self.l1[i]), float(self.l1_err[i]), float(self.l1_lo[i]) if cert[i] else 0.0,
                             float(self.l1_hi[i]) if cert[i] else 0.0, bool(cert[i]))
            out.append(dict(V=float(self.V[i]), k_star=float(self.k_star[i]), omega=float(self.omega[i]), **l1,
                            l1_enclosure=enc, certified=bool(cert[i]), criticality=str(self.criticality[i])))
        return out


def _param_arrays(p: ModelParams, **over) -> list[np.ndarray]:
    d = {**p.as_dict(), **over}
    return [np.asarray(d[n], dtype=float) for n in _point(p).PARAMETERS]


def _core_at(p: ModelParams, V: np.ndarray, k: np.ndarray, inertia: bool) -> dict:
    """:func:`lyapunov_core` at the steady states of ``(k, V)`` (arrays), closed-form steady sliding."""
    with np.errstate(all="ignore"):
        pa = _param_arrays(p, V=V, k=np.where(np.isfinite(k) & (k > 0), k, 1.0))
        y = [np.broadcast_to(np.asarray(c, dtype=float), V.shape) for c in _point(p).steady(*pa)]
        state = y if inertia else [y[0], *y[2:]]
        vals = _forms(p, inertia).evaluate_args(*state, *pa)
    finite = np.all(np.isfinite(vals[1]), axis=(-2, -1))
    A = np.where(finite[:, None, None], vals[1], np.eye(vals[1].shape[-1]))
    tensors = [np.where(finite.reshape((-1,) + (1,) * (t.ndim - 1)), t, 0.0) for t in vals[2:]]
    res = lyapunov_core(A, tensors, tol=PAIR_TOL)
    res["status"] = np.where(finite, res["status"], 1)
    return res


def _symbolic_curve(p: ModelParams, V: np.ndarray, inertia: bool):
    """k*, the chosen root and the core result on the whole V array from the lambdified k* roots."""
    roots = _k_roots_fn(p, inertia)(*_param_arrays(p, V=V))
    best_k = np.full(V.shape, np.nan)
    best = {"root": np.full(V.shape, -1)}
    keys = ("l1", "l1_err", "omega")
    best.update({key: np.full(V.shape, np.nan) for key in keys})
    for j, r in enumerate(roots):
        r = np.broadcast_to(np.asarray(r, dtype=complex), V.shape)
        real = np.isfinite(r) & (np.abs(r.imag) <= ROOT_TOL * np.abs(r)) & (r.real > 0)
        kr = np.where(real, r.real, np.nan)
        res = _core_at(p, V, kr, inertia)
        take = real & (res["status"] == 0) & ~(kr <= best_k)
        take &= np.array([bool(t) and _transversal(p.replace(V=float(vi)), float(kk), inertia)
                          for t, vi, kk in zip(take, V, kr)], dtype=bool)
        best_k = np.where(take, kr, best_k)
        best["root"] = np.where(take, j, best["root"])
        for key in keys:
            best[key] = np.where(take, res[key], best[key])
    return best_k, best


def _numeric_curve(p: ModelParams, V: np.ndarray, inertia: bool):
    """As :func:`_symbolic_curve`, point by point (numeric steady sliding or k*)."""
    ks = np.full(V.shape, np.nan)
    out = {"root": np.full(V.shape, -1), **{key: np.full(V.shape, np.nan) for key in ("l1", "l1_err", "omega")}}
    for i, vi in enumerate(V):
        pv = p.replace(V=float(vi))
        kc = _k_star_at(pv, inertia)
        if kc is None:
            continue
        y, _route = _steady_values(pv.replace(k=kc))
        state = y if inertia else np.delete(y, 1)
        vals = _forms(pv, inertia).evaluate_args(*state, *pv.replace(k=kc).values())
        res = lyapunov_core(vals[1], vals[2:], tol=PAIR_TOL)
        if int(res["status"]) == 0:
            ks[i] = kc
            for key in ("l1", "l1_err", "omega"):
                out[key][i] = float(res[key])
    return ks, out


def _closed_form(p, inertia: bool) -> bool:
    return hasattr(_point(p), "steady") and _k_roots_fn(p, inertia) is not None


def _base(p: ModelParams, inertia: bool) -> ModelParams:
    if not inertia:
        qs_error = _point(p, "forms0").QS_ERROR
        if qs_error is not None:      # no explicit quasi-static velocity
            raise ModelError(qs_error)
        return p.replace(m=0.0)
    if p["m"] <= 0:
        raise ParameterError("the inertial Hopf curve needs m > 0; use inertia=False for the quasi-static one")
    return p


# ---------------------------------------------------------------------------
# ball route
# ---------------------------------------------------------------------------
def _ball_tensors(b: types.ModuleType, order: int, vals: list):
    """A and the tensors of the ball module ``b`` at the ball arguments ``vals`` (state, then parameters)."""
    from granfric.analysis.balls import tensors_from_flat
    return tensors_from_flat(b.FORMS_N, order, b.FORMS_INDEX, b.forms(*vals))


def _builder(p: ModelParams, V: float | tuple[float, float], root: int, inertia: bool, order: int):
    """``build()`` for :func:`ball_lyapunov`: A and the tensors at (k*(V), V), V a float or an interval."""
    from flint import arb

    b = _balls(p, inertia, order)
    if not hasattr(b, "k_roots"):
        raise ModelError(f"model {_point(p).NAME!r}: no closed-form steady sliding for the ball route")
    names = _point(p).PARAMETERS
    iV, ik = names.index("V"), names.index("k")

    def build():
        pa = [arb(x) for x in p.values()]
        pa[iV] = arb(V[0]).union(arb(V[1])) if isinstance(V, tuple) else arb(V)
        pa[ik] = arb(1)
        pa[ik] = b.k_roots(*pa)[root]
        return _ball_tensors(b, order, [*b.steady(*pa), *pa])

    return build


def _numeric_builder(p: ModelParams, y: np.ndarray, inertia: bool, order: int):
    """``build()`` for :func:`ball_lyapunov` at the binary values of the numeric k* and steady state."""
    from flint import arb

    vals = [arb(float(x)) for x in (*(y if inertia else np.delete(y, 1)), *p.values())]
    b = _balls(p, inertia, order)
    return lambda: _ball_tensors(b, order, vals)


def _enclose(p: ModelParams, V, root: int, inertia: bool, *, second: bool = False,
             omega: float | None = None) -> tuple[tuple[float, float], tuple[float, float] | None]:
    """``(l1_enclosure, l2_enclosure)`` at (k*(V), V); ``(-inf, inf)`` where a step cannot be certified."""
    unknown = (-np.inf, np.inf)
    lam0 = 1j * omega if omega is not None and np.isfinite(omega) else None
    order = 5 if second else 3
    try:
        if root >= 0:
            res = ball_lyapunov(_builder(p, V, root, inertia, order), second=second, lam0=lam0, decide=not second)
            return res.bounds("l1"), (res.bounds("l2") if second else None)
        Vm = float(np.mean(V))
        kc = _k_star_at(p.replace(V=Vm), inertia)
        if kc is None:
            return unknown, (unknown if second else None)
        pk = p.replace(V=Vm, k=kc)
        y, _route = _steady_values(pk)
        res = ball_lyapunov(_numeric_builder(pk, y, inertia, order), second=second,
                            lam0=lam0 if lam0 is not None else 0j)
        return res.bounds("l1"), (res.bounds("l2") if second else None)
    except (EnclosureError, ZeroDivisionError, ValueError):
        return unknown, (unknown if second else None)


# ---------------------------------------------------------------------------
# public curve
# ---------------------------------------------------------------------------
def _scan(p: ModelParams, V: np.ndarray, inertia: bool):
    if _closed_form(p, inertia):
        return _symbolic_curve(p, V, inertia)
    return _numeric_curve(p, V, inertia)


def hopf_curve(p: ModelParams, V, inertia: bool = True, certify: str = "auto") -> HopfCurve:
    """k*(V), omega and the first Lyapunov coefficient along the Hopf curve of the model ``p.model``.

    Parameters
    ----------
    p : ModelParams
        Values of every parameter; ``p.k`` and ``p.V`` are ignored (k = k*(V)),
        and ``p.m`` too without inertia.
    V : array_like
        Drive velocities (m/s), > 0.
    inertia : bool
        The inertial field (needs ``m > 0``) or the quasi-static reduction
        (needs an explicit v from ``k s = F``).
    certify : {'auto', 'all', 'none'}
        Enclose l1 in balls where the double estimate cannot decide its sign,
        everywhere, or nowhere.

    Returns
    -------
    HopfCurve
        Only the velocities with a Hopf point; the others in ``excluded_V``.

    Raises
    ------
    ParameterError
        For a bad ``certify`` or ``V``, ``m <= 0`` with inertia, or no Hopf point at any V.
    ModelError
        Without inertia, when the model has no explicit quasi-static velocity.
    """
    name = _point(p).NAME
    if certify not in CERTIFY_MODES:
        raise ParameterError(f"certify must be one of {', '.join(CERTIFY_MODES)}, got {certify!r}")
    V = np.atleast_1d(np.asarray(V, dtype=float))
    if V.ndim != 1 or not np.all(np.isfinite(V)) or np.any(V <= 0):
        raise ParameterError("V must be a 1-D array of finite velocities > 0 m/s")
    base = _base(p, inertia)
    ks, res = _scan(base, V, inertia)
    ok = np.isfinite(ks)
    if not np.any(ok):
        raise ParameterError(f"model {name!r}: no Hopf point for V in [{V.min():g}, {V.max():g}] m/s")
    reason = _degenerate_reason(p, inertia) if _closed_form(p, inertia) else None
    l1, err, om, root = res["l1"][ok], res["l1_err"][ok], res["omega"][ok], res["root"][ok]
    lo, hi = np.full(l1.shape, np.nan), np.full(l1.shape, np.nan)
    if reason is not None:     # l1 = 0 by derivation: the double route's value is its rounding, not l1
        crit = np.full(l1.shape, "degenerate", dtype=object)
        l1, err = np.zeros_like(l1), np.zeros_like(err)
        lo[:], hi[:] = 0.0, 0.0
        cert = np.ones(l1.shape, dtype=bool)
    else:
        crit = np.array([criticality_label(a, b) for a, b in zip(l1, err)], dtype=object)
        cert = np.zeros(l1.shape, dtype=bool)
        todo = {"auto": crit == "undecided", "all": ~cert, "none": cert}[certify]
        for i in np.nonzero(todo)[0]:
            (lo[i], hi[i]), _ = _enclose(base, float(V[ok][i]), int(root[i]), inertia, omega=om[i])
            cert[i] = True
            crit[i] = criticality_from_enclosure(lo[i], hi[i])
    arrs = dict(V=V[ok], k_star=ks[ok], omega=om, l1=l1, l1_err=err, l1_lo=lo, l1_hi=hi, certified=cert,
                criticality=crit.astype(str), root=root, excluded_V=V[~ok])
    for a in arrs.values():
        a.setflags(write=False)
    return HopfCurve(name, inertia, **arrs, degenerate_reason=reason)


# ---------------------------------------------------------------------------
# Bautin points
# ---------------------------------------------------------------------------
def _ball_sign(p: ModelParams, V: float, *, root: int, inertia: bool) -> int:
    (lo, hi), _ = _enclose(p, V, root, inertia)
    return 1 if lo > 0 else (-1 if hi < 0 else 0)


def _brackets(ok: np.ndarray, sign: np.ndarray) -> list[tuple[int, int]]:
    """Index pairs (a, b) of decided points of opposite sign with only undecided, valid points between."""
    out, last = [], None
    for i in range(len(ok)):
        if not ok[i]:
            last = None
            continue
        if sign[i] == 0:
            continue
        if last is not None and sign[last] == -sign[i]:
            out.append((last, i))
        last = i
    return out


def _bisect(sign: Callable[[float], int], a: float, b: float, rtol: float) -> tuple[float, float] | None:
    """Bisect [a, b] on certified signs to relative width <= rtol; None if the end signs do not differ."""
    sa, sb = sign(a), sign(b)
    if sa == 0 or sb == 0 or sa == sb:
        return None
    while b - a > rtol * a:
        m = float(np.sqrt(a) * np.sqrt(b)) if b / a > 2 else 0.5 * (a + b)
        if not a < m < b:
            break
        sm = sign(m)
        if sm == 0:                     # enclosed around 0: try the next binary velocity
            m = float(np.nextafter(m, b))
            sm = sign(m) if m < b else 0
            if sm == 0:
                break
        a, b = (m, b) if sm == sa else (a, m)
    return (a, b)


def bautin_points(p: ModelParams, v_min: float, v_max: float, n: int = 400, inertia: bool = True,
                  rtol: float = 0.0) -> list[BautinPoint]:
    """Zeros of l1 along the Hopf curve for V in [v_min, v_max], as certified intervals with l2 enclosed.

    A log-spaced scan of ``n`` points (double route and its estimate)
    brackets the sign changes between neighbours on the same k* root; the
    end signs are confirmed by ball enclosures and the bracket is bisected on
    enclosure signs to relative width ``rtol`` (0: to neighbouring doubles).  l2 is enclosed over the final
    interval (closed-form models) or at its midpoint.  A curve on which l1 = 0
    by derivation has no isolated Bautin point: the list is empty.
    """
    if not (0 < v_min < v_max) or not np.isfinite(v_max):
        raise ParameterError(f"need 0 < v_min < v_max (m/s), got v_min={v_min!r}, v_max={v_max!r}")
    if n < 3 or not rtol >= 0:
        raise ParameterError(f"need n >= 3 and rtol >= 0, got n={n}, rtol={rtol!r}")
    base = _base(p, inertia)
    if _closed_form(p, inertia) and _degenerate_reason(p, inertia) is not None:
        return []
    V = np.geomspace(v_min, v_max, n)
    ks, res = _scan(base, V, inertia)
    ok = np.isfinite(ks)
    sign = np.where(res["l1"] > res["l1_err"], 1, np.where(res["l1"] < -res["l1_err"], -1, 0))
    out = []
    for a, b in _brackets(ok, sign):
        root = int(res["root"][a])
        if root != int(res["root"][b]):
            continue
        iv = _bisect(partial(_ball_sign, base, root=root, inertia=inertia), float(V[a]), float(V[b]), rtol)
        if iv is not None:
            out.append(_bautin_at(base, iv, root, inertia))
    return out


def _bautin_at(p: ModelParams, iv: tuple[float, float], root: int, inertia: bool) -> BautinPoint:
    Vm = 0.5 * (iv[0] + iv[1])
    ks, res = _scan(p, np.array([Vm]), inertia)
    _l1, enc2 = _enclose(p, iv if root >= 0 else Vm, root, inertia, second=True, omega=float(res["omega"][0]))
    assert enc2 is not None
    lo, hi = enc2
    finite = np.isfinite(lo) and np.isfinite(hi)
    return BautinPoint(V=Vm, k_star=float(ks[0]), omega=float(res["omega"][0]),
                       l2=0.5 * (lo + hi) if finite else np.nan, l2_err=0.5 * (hi - lo) if finite else np.inf,
                       V_interval=iv, l2_enclosure=enc2)


#: the cycles layer's import of the paper's point functions (to be removed when it imports them from
#: :mod:`granfric.analysis.compiled`)
from granfric.analysis.compiled import hopf_eigenvector, hopf_summary  # noqa: E402, F401
