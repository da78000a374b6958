"""Numeric checkers: the derived expressions of :mod:`granfric.model.derivation` as numpy functions.

Every function here evaluates a sympy expression produced by
:func:`granfric.model.derivation.derive`, printed once by
``sympy.lambdify(..., cse=True)`` into a cached module of plain numpy functions
(:mod:`granfric.analysis.generated`); no formula is typed in, and a process
that finds the module in the cache does not import sympy.  All functions take
a :class:`~granfric.Params` and optional keyword overrides, each a scalar or a
numpy array (SI units); the result broadcasts over the overrides, e.g.::

    k_star(preset("dry"), V=np.logspace(-8, 0, 10**6))

The model variant follows the parameters: the quasi-static formulas are used
for ``m = 0`` and the stress-coupled ones (Eq. 7) for ``A != 0``.
"""
from __future__ import annotations

from collections.abc import Callable

import numpy as np

from granfric.analysis import generated
from granfric.model.params import PARAM_INFO, ParameterError, Params

__all__ = [
    "crossing_speed",
    "eigenvalues",
    "fixed_point",
    "has_hopf",
    "hopf_omega",
    "is_stable",
    "jacobian",
    "k_star",
    "k_star_quasistatic",
    "lambdified",
    "steady_friction",
    "steady_friction_slope",
]

#: relative size of omega^2 below which a Hopf point is declared degenerate (beta/R = nu/eta)
DEGENERACY_RTOL = 1e-12


def lambdified(name: str, inertia: bool = True, stress_coupled: bool = False) -> Callable:
    """The derived quantity ``name`` (see :mod:`granfric.model.derivation`) as a numpy function.

    Returns
    -------
    f : callable
        ``f(nu, eta, m, R, z_m, beta, k, V, F_d, A)`` (SI), numpy-broadcasting:
        ``sympy.lambdify(..., cse=True)`` of the expression, from the generated
        module of :mod:`granfric.analysis.generated` (its docstring gives the units,
        the paper's equation and the expression).  Tuple-valued quantities return
        tuples; the Jacobian returns a nested list.

    Raises
    ------
    KeyError
        For a name the derivation does not have (the message lists the available ones).
    """
    mod = generated.module("checkers", inertia, stress_coupled)
    if name not in mod.NAMES:
        raise KeyError(f"no derived quantity {name!r}; available: {', '.join(mod.NAMES)}")
    return getattr(mod, name)


def _values(params: Params, overrides: dict) -> tuple:
    """Parameter values (scalars or arrays) in canonical order, overrides validated."""
    vals: dict[str, float | np.ndarray] = dict(params.as_dict())
    for name, raw in overrides.items():
        if name not in PARAM_INFO:
            raise ParameterError(f"unknown parameter {name!r}; valid parameters: {', '.join(PARAM_INFO)}")
        arr = np.asarray(raw, dtype=float)
        unit, lo, inclusive, _ = PARAM_INFO[name]
        if not np.all(np.isfinite(arr)):
            raise ParameterError(f"parameter {name!r} must be finite ({unit})")
        bad = arr < lo if inclusive else arr <= lo
        if np.any(bad):
            rel = ">=" if inclusive else ">"
            raise ParameterError(
                f"parameter {name!r} has non-physical value {arr[bad].flat[0]!r} {unit}: need {name} {rel} {lo:g}")
        vals[name] = arr
    return tuple(vals.values())


def _variant(params: Params, overrides: dict, inertia: bool | None = None) -> tuple[bool, bool]:
    m = np.asarray(overrides.get("m", params.m))
    A = np.asarray(overrides.get("A", params.A))
    if inertia is None:
        if np.any(m == 0) and np.any(m != 0):
            raise ParameterError("parameter 'm' mixes 0 (quasi-static) and m > 0 in one call; split the call")
        inertia = bool(np.all(m > 0))
    return inertia, bool(np.any(A != 0))


def _eval(name: str, params: Params, overrides: dict, inertia: bool | None = None):
    inertia, sc = _variant(params, overrides, inertia)
    if inertia and np.any(np.asarray(overrides.get("m", params.m)) == 0):
        raise ParameterError("inertial formula needs m > 0")
    with np.errstate(divide="ignore", invalid="ignore"):
        return lambdified(name, inertia, sc)(*_values(params, overrides))


def fixed_point(params: Params, **overrides) -> dict[str, np.ndarray]:
    """Fixed point of Eq. (8): spring stretch ``s`` (m), ``l = s - F_d/k`` (m), ``v`` (m/s), ``z`` (m)."""
    out = {key: np.asarray(_eval(f"fp_{key}", params, overrides)) for key in ("s", "l", "v", "z")}
    shape = np.broadcast_shapes(*(np.shape(a) for a in out.values()))
    return {key: np.broadcast_to(val, shape).astype(float) for key, val in out.items()}


def _where_hopf(value, params: Params, overrides: dict, inertia: bool | None = None, kst=None):
    ok = _hopf_mask(params, overrides, inertia, kst)
    value = np.asarray(value, dtype=float)
    return np.where(ok, value, np.nan)


def has_hopf(params: Params, *, inertia: bool | None = None, **overrides) -> np.ndarray:
    """True where a genuine Hopf point exists on the line ``k = k*``.

    Genuine: ``k* > 0``, ``omega^2 > 0`` (a purely imaginary pair, with ``omega^2``
    above round-off: see :data:`DEGENERACY_RTOL`), the third
    eigenvalue negative (inertial case) and a non-zero crossing speed.  For
    ``A = 0`` this is equivalent to ``beta/R > nu/eta`` (Sec. IV C).
    """
    return _hopf_mask(params, overrides, inertia)


def _hopf_mask(params: Params, overrides: dict, inertia: bool | None, kst=None) -> np.ndarray:
    """:func:`has_hopf`, reusing an already evaluated k* when given."""
    inertia, _sc = _variant(params, overrides, inertia)
    if kst is None:
        kst = _eval("k_star", params, overrides, inertia)
    w2 = _eval("omega_sq", params, overrides, inertia)
    cs = _eval("crossing_speed", params, overrides, inertia)
    nu, eta, _m, R, _zm, beta, _k, V, _fd, _a = _values(params, overrides)
    # omega^2 = (beta/R - nu/eta)(1/eta + V/R)/nu for A = 0: a cancellation.  Within round-off of
    # the degenerate line beta/R = nu/eta (Eq. 13) the sign of omega^2 is noise, not a Hopf point.
    w2_scale = (beta / (R * nu) + 1 / eta) * (1 / eta + V / R)
    ok = (np.asarray(kst) > 0) & (np.asarray(w2) > DEGENERACY_RTOL * w2_scale) & (np.asarray(cs) != 0) \
        & np.isfinite(cs)
    if inertia:
        ok &= np.asarray(_eval("third_eigenvalue", params, overrides, inertia)) < 0
    return ok


def k_star(params: Params, **overrides) -> np.ndarray:
    """Critical stiffness k* (N/m): inertial Eq. (9) for ``m > 0``, Eq. (10) for ``m = 0``.

    NaN where no genuine Hopf point exists (see :func:`has_hopf`).  The fixed
    point is stable for ``k > k*`` and unstable below.
    """
    kst = _eval("k_star", params, overrides)
    return _where_hopf(kst, params, overrides, kst=kst)


def k_star_quasistatic(params: Params, **overrides) -> np.ndarray:
    """Quasi-static critical stiffness, Eq. (10) (N/m), derived from the 2-D reduced system."""
    val = _eval("k_star", params, overrides, inertia=False)
    return _where_hopf(val, params, overrides, inertia=False, kst=val)


def hopf_omega(params: Params, *, inertia: bool | None = None, **overrides) -> np.ndarray:
    """Hopf angular frequency at ``k = k*`` (rad/s); NaN where there is no Hopf point."""
    w2 = np.asarray(_eval("omega_sq", params, overrides, inertia), dtype=float)
    return _where_hopf(np.sqrt(np.where(w2 > 0, w2, np.nan)), params, overrides, inertia)


def crossing_speed(params: Params, *, inertia: bool | None = None, **overrides) -> np.ndarray:
    """Transversality coefficient d Re(lambda)/dk at k* (1/s per N/m)."""
    return _where_hopf(_eval("crossing_speed", params, overrides, inertia), params, overrides, inertia)


def steady_friction(params: Params, **overrides) -> np.ndarray:
    """Steady-sliding friction F_c(V) of Eq. (11), N."""
    return np.asarray(_eval("F_c", params, overrides), dtype=float)


def steady_friction_slope(params: Params, **overrides) -> np.ndarray:
    """dF_c/dV, kg/s (derived; see the erratum on Eq. (12) in the README)."""
    return np.asarray(_eval("dFc_dV", params, overrides), dtype=float)


def jacobian(params: Params) -> np.ndarray:
    """Jacobian of the sliding field at the fixed point (3x3 or 2x2, SI)."""
    return np.array(_eval("jacobian", params, {}), dtype=float)


def eigenvalues(params: Params) -> np.ndarray:
    """Eigenvalues of :func:`jacobian` (1/s), sorted by decreasing real part."""
    ev = np.linalg.eigvals(jacobian(params))
    return ev[np.argsort(-ev.real, kind="stable")]


def is_stable(params: Params) -> bool:
    """Routh-Hurwitz: True iff every condition of the derived criterion is > 0."""
    conds = _eval("routh_hurwitz", params, {})
    return bool(all(float(c) > 0 for c in conds))
