"""The variational equations of a model, generated: the augmented field, its Jacobian and the jump at events.

For a model with the state ``y = (s, v, q...)`` (n entries) and a list ``P``
of ``np`` of its parameters, the augmented state is

.. math::

    Y = (y, \\Phi, S), \\qquad \\Phi_{ij} = \\frac{\\partial y_i(t)}{\\partial y_j(0)}, \\qquad
    S_{ij} = \\frac{\\partial y_i(t)}{\\partial p_j},

``Phi`` (n x n) and ``S`` (n x np) stored row-major after ``y``:
``Y[n + i n + j] = Phi[i, j]``, ``Y[n + n^2 + i np + j] = S[i, j]``.  In
each phase, with the phase's field ``f`` (sliding, or at rest) and its
Jacobian ``J = df/dy``,

.. math::

    \\dot y = f(y), \\qquad \\dot\\Phi = J(y)\\,\\Phi, \\qquad
    \\dot S = J(y)\\, S + \\frac{\\partial f}{\\partial p}(y).

:func:`variational_source` writes, with sympy, the module of numba functions
(signatures of :mod:`granfric.simulation.engine.signatures`, so the hybrid
driver takes them as it takes a model's own): ``slide`` and ``rest`` (the
augmented fields), ``slide_jac`` and ``rest_jac`` (their Jacobians ``dF/dY``,
block lower triangular: the ``Phi`` and ``S`` rows hold ``J`` on the diagonal
blocks and the second derivatives ``(dJ/dy) Phi``, ``(dJ/dy) S + d^2f/dp dy``
in the first column block; written out in full, each zero an assignment, so a
stepper's matrix is set entirely) and ``jump``.  Every function reads the
state from the first n entries of ``Y`` as the model's own functions do, so
the model's release function and the driver's event logic apply unchanged.
Where the model's field at rest is affine in ``y`` (``J`` constant), the
augmented field at rest is affine in ``Y`` (``df/dp`` is then affine in
``y``): decided by sympy (:func:`augmented_rest_is_affine`), and the stuck
and held phases then take the exact flow of :mod:`~granfric.simulation.engine.affine`.

The drive velocity ``V`` is the run-time argument of the functions: as a
parameter of ``P`` its derivative is that of a drive at the constant velocity
``V`` (the caller refuses ``"V"`` for any other drive).

Jumps (``jump(kind, Y, par, V)``, called by the driver after its own reset of ``v``)
    An event at ``h(y, p) = 0`` where the field switches from ``f-`` to ``f+``
    moves by ``dt* = -(dh/dy . dy + dh/dp dp)/(dh/dy . f-)``; over ``dt*`` the
    perturbed run follows the other field, so just after the event

    .. math::

        \\Phi^+ = M \\Phi^-, \\qquad S^+ = M S^- + \\frac{(f_+ - f_-)\\, \\partial h/\\partial p}
        {\\partial h/\\partial y \\cdot f_-}, \\qquad
        M = I + \\frac{(f_+ - f_-)\\, \\partial h/\\partial y^T}{\\partial h/\\partial y \\cdot f_-}.

    stick (``EV_STICK``)
        ``h = v``, ``f-`` the sliding field at ``v = 0``, ``f+`` the field
        at rest: they differ only in ``dv/dt``, so ``M`` zeroes the ``v`` row
        (the slider is held at ``v = 0``); the row is then set to 0 exactly.
    release (``EV_SLIP``)
        ``h = g = k s - F(0, q)``, ``f-`` the field at rest, ``f+`` the
        sliding field; they differ by ``(0, g/m, 0...)``, 0 at the event, so
        the jump is the identity to the location's accuracy (applied anyway).
    hold (``EV_HOLD``, a model that can stick)
        a time event: at a fixed time the state and its derivatives are
        continuous, and only the reset ``v = 0`` of the held slider acts: the
        ``v`` rows of ``Phi`` and ``S`` are set to 0.  A velocity step is a
        time event too, with no reset: nothing jumps.
    A grazing contact (``v`` touches 0 and the slider slides on) has no
    jump: there ``dh/dy . f- = 0`` and the flow is not differentiable.

The module's file is named after a fingerprint of its text (and numba's
version) under :func:`~granfric.simulation.engine.field_code.kernel_dir`, as
the model's own functions are.
"""
from __future__ import annotations

import hashlib
import importlib.util
import re
import sys
from dataclasses import dataclass
from types import ModuleType

import numba
import numpy as np
import sympy as sp
from numba import njit

from granfric.model.errors import GranfricError
from granfric.model.params import ParameterError
from granfric.model.spec import Model
from granfric.simulation.codes import EV_HOLD, EV_STICK
from granfric.simulation.engine.field_code import (
    _body,
    _function,
    _Names,
    _rest_field,
    _vector,
    compiled_field,
    kernel_dir,
    write_once,
)

__all__ = ["CompiledVariational", "VariationalError", "augmented_atol", "augmented_rest_is_affine",
           "compiled_variational", "saltation",
           "sensitivity_parameters", "variational_source"]


def sensitivity_parameters(model: Model, params) -> tuple[str, ...]:
    """``params`` checked: distinct names of ``model.parameter_names`` (a ParameterError otherwise)."""
    names = (params,) if isinstance(params, str) else tuple(params)
    bad = [p for p in names if p not in model.parameter_names]
    if bad or len(set(names)) != len(names):
        what = f"unknown {', '.join(map(repr, bad))}" if bad else "a name given twice"
        raise ParameterError(f"sensitivity parameters {names!r}: {what}; model {model.name!r} has "
                             f"{', '.join(model.parameter_names)}")
    return names


@dataclass(frozen=True)
class _Augmented:
    """The symbols of ``Phi`` and ``S`` (``w<k>``, read from ``Y[n + k]``) and the augmented expressions."""

    model: Model
    params: tuple[str, ...]

    @property
    def n(self) -> int:
        return 2 + len(self.model.state)

    def extra(self) -> list[sp.Symbol]:
        n, m = self.n, len(self.params)
        return [sp.Symbol(f"w{k}", real=True) for k in range(n * n + n * m)]

    def symbols(self) -> list[sp.Symbol]:
        return [*self.model.state_symbols(True), *self.extra()]

    def field(self, f: list[sp.Expr]) -> list[sp.Expr]:
        """``(f, J Phi, J S + df/dp)`` flattened row-major."""
        n, m = self.n, len(self.params)
        w = self.extra()
        fm = sp.Matrix(f)
        J = fm.jacobian(list(self.model.state_symbols(True)))
        Phi = sp.Matrix(n, n, w[:n * n])
        out = list(fm) + list(J * Phi)
        if m:
            S = sp.Matrix(n, m, w[n * n:])
            out += list(J * S + fm.jacobian([self.model.symbols[p] for p in self.params]))
        return out

    def jacobian(self, F: list[sp.Expr]) -> sp.Matrix:
        return sp.Matrix(F).jacobian(self.symbols())

    def unpack(self, exprs) -> list[str]:
        """Source lines reading the ``w<k>`` that ``exprs`` use from ``y``."""
        used = set().union(*(sp.sympify(e).free_symbols for e in exprs)) if len(exprs) else set()
        return [f"{w} = y[{self.n + k}]" for k, w in enumerate(self.extra()) if w in used]


def _nan_free(f: list[sp.Expr]) -> bool:
    return not any(sp.sympify(e).has(sp.nan) for e in f)


def _aug_vector(name: str, aug: _Augmented, names: _Names, F: list[sp.Expr], what: str) -> str:
    lines = aug.unpack(F) + _body(names, F, [f"out[{i}]" for i in range(len(F))])
    return _function(name, "FIELD_SIG", "y, par, V, out", f"{what} of model {aug.model.name!r} and its "
                     f"variational equations for {', '.join(aug.params) or 'no parameter'}: out = dY/dt, "
                     "Y = (y, Phi, S) row-major (generated by sympy).", lines)


def _aug_matrix(name: str, aug: _Augmented, names: _Names, F: list[sp.Expr], what: str) -> str:
    N = len(F)
    if _nan_free(F):
        JF = aug.jacobian(F)
        flat = [JF[i, j] for i in range(N) for j in range(N)]
    else:
        flat = [sp.nan] * (N * N)
    lines = aug.unpack(flat) + _body(names, flat, [f"out[{i}, {j}]" for i in range(N) for j in range(N)])
    return _function(name, "JACOBIAN_SIG", "y, par, V, out", f"Jacobian of the augmented {what} of model "
                     f"{aug.model.name!r}: out[i, j] = d(dY_i/dt)/dY_j (generated by sympy).", lines)


def _release_gradient(aug: _Augmented, names: _Names) -> str:
    """``release_grad(y, par, w, hp)``: ``w = dg/dy``, ``hp = dg/dp`` of ``g = k s - F(0, q)``."""
    model = aug.model
    S = model.symbols
    if model.can_stick:
        g = S["k"] * S["s"] - model.static_friction()
        exprs = [sp.diff(g, y) for y in model.state_symbols(True)] + [sp.diff(g, S[p]) for p in aug.params]
    else:
        exprs = [sp.nan] * (aug.n + len(aug.params))
    targets = [f"w[{i}]" for i in range(aug.n)] + [f"hp[{j}]" for j in range(len(aug.params))]
    body = "\n".join(f"    {ln}" for ln in _body(names, exprs, targets)) or "    pass"
    return ('@njit(cache=True, error_model="numpy")\n'
            "def release_grad(y, par, w, hp):\n"
            f'    """w = dg/dy, hp = dg/dp of the release function g = k s - F(0, q) of model {model.name!r}."""\n'
            f"{body}\n")


def _jump_source(aug: _Augmented) -> str:
    n, m = aug.n, len(aug.params)
    return f'''@njit(JUMP_SIG, cache=True, error_model="numpy")
def jump(kind, y, par, V):
    """The jump of Phi and S at the event kind of model {aug.model.name!r} (the saltation of the module
    granfric.simulation.engine.variational)."""
    fm = np.zeros({n})
    fp = np.zeros({n})
    w = np.zeros({n})
    hp = np.zeros({m})
    if kind == EV_STICK:
        state_slide(y, par, V, fm)
        state_rest(y, par, V, fp)
        w[1] = 1.0
    elif kind == EV_SLIP:
        state_rest(y, par, V, fm)
        state_slide(y, par, V, fp)
        release_grad(y, par, w, hp)
    saltation(kind, y, {n}, {m}, fm, fp, w, hp)
'''


def variational_source(model: Model, params: tuple[str, ...]) -> str:
    """The Python source of the augmented functions of ``model`` for the parameters ``params`` (module docstring)."""
    aug = _Augmented(model, tuple(params))
    names = _Names(model)
    slide, rest = list(model.field(True)), _rest_field(model)
    F_slide = aug.field(slide)
    F_rest = aug.field(rest) if _nan_free(rest) else [sp.nan] * len(F_slide)
    parts = [
        f'"""Variational equations of the model {model.name!r} for {tuple(params)!r} (generated by granfric)."""',
        "import math\n\nimport numpy as np\nfrom numba import njit\n",
        "from granfric.simulation.codes import EV_SLIP, EV_STICK",
        "from granfric.simulation.engine.signatures import FIELD_SIG, JACOBIAN_SIG, JUMP_SIG",
        "from granfric.simulation.engine.variational import saltation\n",
        f"PARAMETERS = {tuple(model.parameter_names)!r}",
        f"SENSITIVITY_PARAMETERS = {tuple(params)!r}",
        f"STATE = {('s', 'v', *model.state)!r}\n\n",
        _aug_vector("slide", aug, names, F_slide, "The sliding field"),
        _aug_matrix("slide_jac", aug, names, F_slide, "sliding field"),
        _aug_vector("rest", aug, names, F_rest, "The field at rest"),
        _aug_matrix("rest_jac", aug, names, F_rest, "field at rest"),
        _vector("state_slide", names, slide, "The sliding field"),
        _vector("state_rest", names, rest, "The field of the slider at rest"),
        _release_gradient(aug, names),
        _jump_source(aug),
    ]
    return "\n\n".join(parts)


def augmented_rest_is_affine(model: Model, params: tuple[str, ...]) -> bool:
    """True when the augmented field at rest is affine in ``Y = (y, Phi, S)``: every entry of its Jacobian
    free of ``Y`` (False for a model that cannot stick)."""
    if not model.can_stick:
        return False
    aug = _Augmented(model, tuple(params))
    JF = aug.jacobian(aug.field(_rest_field(model)))
    ys = aug.symbols()
    return not any(entry.has(*ys) for entry in JF)


@njit(cache=True, error_model="numpy")
def saltation(kind, y, n, m, fm, fp, w, hp):
    """Apply the jump of the event ``kind`` to ``Phi`` and ``S`` stored in ``y`` (module docstring).

    ``fm``, ``fp``: the fields before and after; ``w = dh/dy``, ``hp = dh/dp``.  Every column ``c`` of
    ``Phi`` and ``S`` gets ``(f+ - f-) (w . X_c + hp_c) / (w . f-)`` (``hp_c`` for ``S`` only); at a
    stick and a hold the ``v`` rows are then set to 0.  ``w . f- = 0`` (a grazing event) adds nothing.
    """
    den = 0.0
    for i in range(n):
        den += w[i] * fm[i]
    if kind != EV_HOLD and den != 0.0:
        for c in range(n + m):
            a = 0.0
            for i in range(n):
                a += w[i] * (y[n + i * n + c] if c < n else y[n + n * n + i * m + c - n])
            if c >= n:
                a += hp[c - n]
            a /= den
            for i in range(n):
                if c < n:
                    y[n + i * n + c] += (fp[i] - fm[i]) * a
                else:
                    y[n + n * n + i * m + c - n] += (fp[i] - fm[i]) * a
    if kind in (EV_STICK, EV_HOLD):
        for j in range(n):
            y[n + n + j] = 0.0
        for j in range(m):
            y[n + n * n + m + j] = 0.0


@dataclass(frozen=True, eq=False)
class CompiledVariational:
    """The augmented functions of one model and parameter list, with the attributes the driver reads.

    Attributes
    ----------
    model : Model
    params : tuple of str
        The sensitivity parameters ``P``.
    module : module
        The generated module (``slide``, ``slide_jac``, ``rest``, ``rest_jac``, ``jump``).
    release : function
        The model's own release function (it reads the first n entries).
    rest_affine : bool
        :func:`augmented_rest_is_affine`.
    """

    model: Model
    params: tuple[str, ...]
    module: ModuleType
    release: object
    rest_affine: bool

    @property
    def n(self) -> int:
        """Dimension of the model's state."""
        return 2 + len(self.model.state)

    @property
    def size(self) -> int:
        """Dimension of the augmented state, ``n + n^2 + n np``."""
        return self.n * (1 + self.n + len(self.params))

    def __getattr__(self, name: str):
        return getattr(self.__dict__["module"], name)


class VariationalError(GranfricError):
    """The generated variational module could not be loaded."""


_LOADED: dict[str, ModuleType] = {}
_BY_KEY: dict[tuple[Model, tuple[str, ...]], CompiledVariational] = {}


def _load(name: str, src: str) -> ModuleType:
    path = kernel_dir() / f"{name}.py"
    write_once(path, src)
    spec = importlib.util.spec_from_file_location(name, path)
    if spec is None or spec.loader is None:
        raise VariationalError(f"cannot load the generated module {path}")
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module
    spec.loader.exec_module(module)
    return module


def compiled_variational(model: Model, params) -> CompiledVariational:
    """The augmented functions of ``model`` for ``params``, generated, written and imported once per process."""
    params = sensitivity_parameters(model, params)
    key = (model, params)
    if key in _BY_KEY:
        return _BY_KEY[key]
    src = variational_source(model, params)
    fp = hashlib.sha256(f"{src}\n{numba.__version__}".encode()).hexdigest()[:16]
    if fp not in _LOADED:
        _LOADED[fp] = _load(f"granfric_variational_{re.sub(r'[^0-9A-Za-z_]', '_', model.name)}_{fp}", src)
    cv = CompiledVariational(model, params, _LOADED[fp], compiled_field(model).release,
                             augmented_rest_is_affine(model, params))
    return _BY_KEY.setdefault(key, cv)


def augmented_atol(atol: np.ndarray, rtol: float, values: np.ndarray) -> np.ndarray:
    """The absolute tolerances of ``Y``: ``atol`` for ``y``, ``rtol atol_i/atol_j`` for ``Phi_ij`` (the ratio of
    the scales of ``y_i`` and ``y_j``), ``atol_i/|p_j|`` for ``S_ij`` (1 in place of a zero ``p_j``)."""
    scale_p = np.where(np.abs(values) > 0, np.abs(values), 1.0)
    phi = rtol * atol[:, None] / atol[None, :]
    sens = atol[:, None] / scale_p[None, :]
    return np.concatenate([atol, phi.ravel(), sens.ravel()])
