"""Linear stability and the Hopf normal form of any :class:`~granfric.model.spec.Model`, numerically.

Everything is evaluated from the sympy derivations of :mod:`granfric.model.linear`:
steady sliding (closed form where sympy solved it, else a numeric root, and the
result says which), the Jacobian and its eigenvalues, the Hurwitz verdict,
the critical stiffness k* with inertia and quasi-static, the Hopf frequency,
and the first Lyapunov coefficient at k* from the exact multilinear forms of
the field (:class:`~granfric.analysis.normal_form.MultilinearForms`).  No line
of this module knows which model it is given.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from functools import cache

import numpy as np
import sympy as sp

from granfric.analysis.lyapunov import criticality_label, lyapunov_core
from granfric.analysis.normal_form import MultilinearForms
from granfric.model.linear import linearize, steady_state
from granfric.model.spec import Model, ModelError, ModelParams

__all__ = ["ModelStability", "model_hopf_curve", "model_k_star", "model_stability", "steady_values"]

#: relative size of a negative or imaginary part below which a k* root counts as real and positive
ROOT_TOL = 1e-9
#: points of the stiffness grid on which a numeric k* is bracketed
K_GRID = 161


@cache
def _steady_fn(model: Model):
    steady = steady_state(model)
    if steady is None:
        return None
    order = model.state_symbols(True)
    return sp.lambdify(model.parameter_symbols, [steady[x] for x in order], modules="numpy")


def _numeric_steady(model: Model, p: ModelParams) -> np.ndarray:
    """Steady sliding by Newton from a range of starting values (for laws sympy cannot solve)."""
    from scipy.optimize import root

    S = model.symbols
    unknowns = [S["s"], *(S[q] for q in model.state)]
    eqs = [S["k"] * S["s"] - model.friction, *model.evolution]
    subs = {**p.subs(), S["v"]: p["V"]}
    f = sp.lambdify([unknowns], [e.subs(subs) for e in eqs], modules="numpy")
    jac = sp.lambdify([unknowns], sp.Matrix([e.subs(subs) for e in eqs]).jacobian(unknowns).tolist(), "numpy")
    for guess in (1.0, 1e-3, 1e3, 1e-6, 1e6):
        sol = root(f, np.full(len(unknowns), guess), jac=jac, method="hybr", options={"xtol": 1e-14})
        if sol.success and np.all(np.isfinite(sol.x)):
            return np.array([sol.x[0], p["V"], *sol.x[1:]])
    raise ModelError(f"model {model.name!r}: no steady sliding found numerically at {dict(p)}")


def steady_values(model: Model, p: ModelParams) -> tuple[np.ndarray, str]:
    """Steady sliding ``(s, v, q...)`` at ``p`` and how it was found: ``"symbolic"`` or ``"numeric"``."""
    fn = _steady_fn(model)
    if fn is None:
        return _numeric_steady(model, p), "numeric"
    return np.array(fn(*p.values()), dtype=float), "symbolic"


@cache
def _jacobian_fn(model: Model, inertia: bool):
    lin = linearize(model, inertia)
    args = list(model.parameter_symbols) + list(model.state_symbols(True))
    return sp.lambdify(args, lin.jacobian.tolist(), modules="numpy")


def jacobian_at(model: Model, p: ModelParams, inertia: bool = True) -> np.ndarray:
    """The Jacobian of the field at steady sliding: ``(s, v, q...)`` with inertia, ``(s, q...)`` without."""
    y, _route = steady_values(model, p)
    return np.array(_jacobian_fn(model, inertia)(*p.values(), *y), dtype=float)


@cache
def _k_roots_fn(model: Model, inertia: bool):
    lin = linearize(model, inertia)
    if not lin.k_star:
        return None
    return sp.lambdify(model.parameter_symbols, lin.k_star, modules="numpy")


def _hopf_determinant(model: Model, p: ModelParams, k: float, inertia: bool) -> float:
    """``Delta_{n-1}`` of the numeric characteristic polynomial at stiffness k (its sign change is a Hopf point)."""
    from granfric.model.linear import hurwitz_determinants

    coeffs = np.poly(jacobian_at(model, p.replace(k=k), inertia)).real
    return float(sp.N(hurwitz_determinants([sp.Float(c) for c in coeffs])[-2]))


def _numeric_k_roots(model: Model, p: ModelParams, inertia: bool) -> list[float]:
    """Roots in k of the Hopf condition by sign changes on a grid 1e-8..1e8 times ``p.k``, then Brent's method."""
    from scipy.optimize import brentq

    grid = p["k"] * np.logspace(-8, 8, K_GRID)
    vals = [_hopf_determinant(model, p, k, inertia) for k in grid]
    out = []
    for (k0, f0), (k1, f1) in zip(zip(grid, vals), zip(grid[1:], vals[1:])):
        if np.isfinite(f0) and np.isfinite(f1) and f0 * f1 < 0:
            out.append(brentq(lambda k: _hopf_determinant(model, p, k, inertia), k0, k1, xtol=1e-300, rtol=1e-15))
    return out


def _pair_crosses(model: Model, p: ModelParams, k: float, inertia: bool) -> bool:
    lam = np.linalg.eigvals(jacobian_at(model, p.replace(k=k), inertia))
    pair = lam[np.argmax(np.abs(lam.imag))]
    return bool(abs(pair.imag) > 0 and abs(pair.real) <= 1e-6 * abs(pair))


def model_k_star(model: Model, p: ModelParams, inertia: bool = True) -> float | None:
    """The critical stiffness k* (N/m) at the other values of ``p``: where a pair ``+- i omega`` crosses.

    The Hopf condition ``Delta_{n-1} = 0`` is solved for k symbolically
    (:func:`granfric.model.linear.linearize`); of its roots the real positive
    ones at which the spectrum has a pair on the imaginary axis are kept, and
    the largest is returned (steady sliding is stable for stiffer springs).
    None when there is no such root.
    """
    fn = _k_roots_fn(model, inertia)
    if fn is None:
        real = _numeric_k_roots(model, p, inertia)
    else:
        roots = np.atleast_1d(np.array(fn(*p.values()), dtype=complex))
        real = [r.real for r in roots if np.isfinite(r) and abs(r.imag) <= ROOT_TOL * abs(r) and r.real > 0]
    good = [k for k in real if _pair_crosses(model, p, k, inertia)]
    return max(good) if good else None


@cache
def _forms(model: Model, inertia: bool) -> MultilinearForms:
    return MultilinearForms(model.field(inertia), model.state_symbols(inertia), order=3,
                            params=model.parameter_symbols)


def _l1_at(model: Model, p: ModelParams, inertia: bool) -> tuple[float, float, float]:
    """``(l1, l1_err, omega)`` at the point ``p`` (a Hopf point), from the exact multilinear forms."""
    forms = _forms(model, inertia)
    y, _route = steady_values(model, p)
    state = y if inertia else np.delete(y, 1)
    vals = forms.evaluate_args(*state, *p.values())
    res = lyapunov_core(vals[1], vals[2:], second=False)
    if int(res["status"]) != 0:
        why = "no purely imaginary pair" if int(res["status"]) == 1 else "the imaginary pair is not simple"
        raise ValueError(f"not a Hopf point: {why}; eigenvalues {np.round(res['eigenvalues'], 12).tolist()}")
    return float(res["l1"]), float(res["l1_err"]), float(res["omega"])


@dataclass(frozen=True)
class ModelStability:
    """Steady sliding of a model at one parameter point, and its stability.

    Attributes
    ----------
    model : str
    params : dict of str to float
        Every parameter (the model's, then ``m``, ``k``, ``V``), SI.
    fixed_point : dict of str to float
        ``s`` (m), ``v`` (m/s) and each state variable by name.
    steady_route : str
        ``"symbolic"`` (sympy solved steady sliding) or ``"numeric"``.
    eigenvalues : list of complex
        Of the Jacobian at steady sliding (with inertia when ``m > 0``).
    stable : bool
        Every eigenvalue in the left half-plane.
    k_star, k_star_quasistatic : float or None
        Critical stiffness (N/m) with inertia and in the quasi-static reduction.
    omega, omega_quasistatic : float or None
        Hopf angular frequency (rad/s) at ``k = k*``.
    l1, l1_err, criticality : float, float, str or None
        First Lyapunov coefficient at ``(k*, V)`` (inertial when ``m > 0``), its
        round-off scale, and the label (``supercritical`` when ``l1 < 0``).
    """

    model: str
    params: dict
    fixed_point: dict
    steady_route: str
    eigenvalues: list
    stable: bool
    k_star: float | None
    k_star_quasistatic: float | None
    omega: float | None
    omega_quasistatic: float | None
    l1: float | None
    l1_err: float | None
    criticality: str | None
    notes: list = field(default_factory=list)

    def as_dict(self) -> dict:
        out = dict(self.__dict__)
        out["eigenvalues"] = [[float(np.real(e)), float(np.imag(e))] for e in self.eigenvalues]
        return out


def _hopf_at(model: Model, p: ModelParams, inertia: bool, notes: list) -> tuple:
    kc = model_k_star(model, p, inertia)
    if kc is None:
        return None, None, None, None
    try:
        l1, err, omega = _l1_at(model, p.replace(k=kc), inertia)
    except (ModelError, ValueError) as exc:
        notes.append(f"l1 at k* ({'inertial' if inertia else 'quasi-static'}): {exc}")
        lam = np.linalg.eigvals(jacobian_at(model, p.replace(k=kc), inertia))
        return kc, float(np.max(np.abs(lam.imag))), None, None
    return kc, omega, l1, err


def model_stability(model: Model, p: ModelParams) -> ModelStability:
    """Steady sliding, spectrum, k* (both ways), omega and l1 of ``model`` at ``p``."""
    inertia = p["m"] > 0
    y, route = steady_values(model, p)
    names = ["s", "v", *model.state]
    lam = np.linalg.eigvals(jacobian_at(model, p, inertia))
    notes: list[str] = []
    kc, omega, l1, err = _hopf_at(model, p, inertia, notes) if inertia else (None, None, None, None)
    try:
        kq, omega_q, l1_q, err_q = _hopf_at(model, p.replace(m=0.0), False, notes)
    except ModelError as exc:       # no explicit quasi-static velocity
        notes.append(str(exc))
        kq = omega_q = l1_q = err_q = None
    if not inertia:
        kc, omega, l1, err = kq, omega_q, l1_q, err_q
    label = criticality_label(l1, err) if l1 is not None else None
    return ModelStability(model.name, dict(p), dict(zip(names, map(float, y))), route, list(lam),
                          bool(np.all(lam.real < 0)), kc, kq, omega, omega_q, l1, err, label, notes)


def model_hopf_curve(model: Model, p: ModelParams, V: np.ndarray, inertia: bool = True) -> dict:
    """k*(V), omega and l1 along the Hopf curve, one entry per drive velocity (NaN where there is no k*)."""
    V = np.asarray(V, dtype=float)
    out = {"V": V, "k_star": np.full(V.shape, np.nan), "omega": np.full(V.shape, np.nan),
           "l1": np.full(V.shape, np.nan), "l1_err": np.full(V.shape, np.nan)}
    base = p if inertia else p.replace(m=0.0)
    for i, vi in enumerate(V):
        pv = base.replace(V=float(vi))
        kc = model_k_star(model, pv, inertia)
        if kc is None:
            continue
        l1, err, om = _l1_at(model, pv.replace(k=kc), inertia)
        out["k_star"][i], out["omega"][i], out["l1"][i], out["l1_err"][i] = kc, om, l1, err
    return out
