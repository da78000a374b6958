"""States of the sliding system: the fixed point (Eq. 8), perturbed as the paper's captions do."""
from __future__ import annotations

import hashlib
import math
from functools import cache

import numpy as np
import sympy as sp

from granfric.analysis.numeric import lambdified
from granfric.model import cache as _cache
from granfric.model.equations import LZH2000, PARAM_SYMBOLS, STATE, Model, default_model
from granfric.model.params import ParameterError, Params

__all__ = ["fixed_point_state"]

_s, _v, _z = STATE


def fixed_point_state(params: Params, dz: float = 0.0, model: Model | None = None) -> np.ndarray:
    """Fixed point ``(s_c, v_c, z_c)`` of the sliding system, z shifted by ``dz``.

    ``v_c`` and ``z_c`` are the model's fixed point: for LZH2000 the closed
    form of Eq. (8) (Eq. 7 with A != 0) from :func:`granfric.model.derivation.derive`;
    for another model the solution of its field = 0, solved by sympy once and
    cached (the branch with ``z_c >= 0``).  ``s_c`` is the force balance at
    that point, ``k s_c = F(z_c, v_c)`` (Eq. 11: the spring carries the steady
    friction), evaluated from the model's friction, so that ``dv/dt`` vanishes
    at the returned state to the round-off of one evaluation.

    Parameters
    ----------
    params : Params
    dz : float
        Perturbation added to z (m); the fig:f5 and fig:f7 captions use
        ``z_0 = z_c - epsilon``, i.e. ``dz = -epsilon``.
    model : Model, optional
        Default :data:`granfric.model.equations.LZH2000`.

    Returns
    -------
    ndarray
        ``(s_c, v_c, z_c + dz)`` in m, m/s, m.
    """
    dz = float(dz)
    if not math.isfinite(dz):
        raise ParameterError(f"dz must be finite, got {dz!r} m")
    model = default_model(model)
    vals = tuple(params.as_dict().values())
    if model is LZH2000:
        inertia, coupled = not params.quasistatic, params.stress_coupled
        vc = float(lambdified("fp_v", inertia, coupled)(*vals))
        zc = float(lambdified("fp_z", inertia, coupled)(*vals))
    else:
        vc, zc = _solved_fixed_point(model, params)
    sc = float(_friction(model)((0.0, vc, zc), vals)) / params.k
    return np.array([sc, vc, zc + dz])


@cache
def _friction(model: Model):
    """``F(z, v)`` of ``model`` as a numpy function of ``((s, v, z), params)``."""
    return sp.lambdify((STATE, PARAM_SYMBOLS), model.friction, modules="numpy")


def _model_key(model: Model) -> str:
    """SHA-256 (16 hex digits) of the model's name and expressions: its key in the derivation cache."""
    text = "\0".join((model.name, sp.srepr(model.friction), sp.srepr(model.evolution)))
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def _solve_fixed_points(model: Model, coupled: bool) -> list[tuple[sp.Expr, sp.Expr]]:
    """Every solution ``(v_c, z_c)`` of the model's field = 0 (sympy)."""
    sols = sp.solve(list(model.field(True, coupled)), list(STATE), dict=True)
    return [(sol.get(_v, _v), sol.get(_z, _z)) for sol in sols]


@cache
def _fixed_point_functions(model: Model, coupled: bool):
    """The candidate fixed points of ``model`` as numpy functions of the parameters, solved once and cached."""
    key = f"fixed-point-{_model_key(model)}-A{int(coupled)}"
    cands = _cache.cached(key, lambda: _solve_fixed_points(model, coupled))
    if not cands or any(e.has(_s, _v, _z) for pair in cands for e in pair):
        raise ParameterError(f"model {model.name!r}: its field = 0 has no isolated fixed point {cands}")
    return [sp.lambdify(PARAM_SYMBOLS, list(pair), modules="numpy") for pair in cands]


def _solved_fixed_point(model: Model, params: Params) -> tuple[float, float]:
    """``(v_c, z_c)``: the one real, finite candidate with ``z_c >= 0`` at ``params``."""
    vals = tuple(params.as_dict().values())
    found = []
    for fn in _fixed_point_functions(model, params.stress_coupled):
        with np.errstate(all="ignore"):  # a complex branch evaluates to nan or to a complex number
            vc, zc = (complex(x) for x in fn(*vals))
        real = vc.imag == 0.0 and zc.imag == 0.0 and math.isfinite(vc.real) and math.isfinite(zc.real)
        if real and zc.real >= 0.0:
            found.append((vc.real, zc.real))
    if len(found) != 1:
        raise ParameterError(f"model {model.name!r}: {len(found)} fixed points with z >= 0 at {params}: {found}; "
                             "need exactly one")
    return found[0]
