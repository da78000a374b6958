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
(the pointer contracts of :mod:`granfric.simulation.engine.signatures`, so the
hybrid driver takes them as it takes a model's own, each with its array form,
as :mod:`~granfric.simulation.engine.field_code` writes them): ``slide`` and ``rest`` (the
augmented fields), ``slide_jac`` and ``rest_jac`` (their Jacobians ``dF/dY``,
block lower triangular: the ``Phi`` and ``S`` rows hold ``J`` on the diagonal
blocks, ``d(J Phi)_ij/dPhi_kj = J_ik``, and the second derivatives
``(dJ/dy) Phi``, ``(dJ/dy) S + d^2f/dp dy`` in the first column block) and
``jump``.  sympy writes only the scalars ``f``, ``J``, ``df/dp``,
``H_ikl = dJ_ik/dy_l`` and ``d^2f_i/dp_j dy_l`` (the nonzero ones, common
subexpressions eliminated); the products with ``Phi`` and ``S`` are loops over
their column index ``j``, one statement per row (field) or per nonzero entry
of ``J`` and per row and column of ``H`` (Jacobian), and a Jacobian first sets
its whole matrix to 0, so a stepper's matrix is set entirely.  The generated
code grows like ``n^2 (n + np)``, not like the ``(n + n^2 + n np)^2`` entries
of the matrix (441 for lzh in 3 parameters), and numba compiles it in a
fraction of the time.  Every function reads the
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
    matrix_entry,
    with_array_form,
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
    """The model's field and parameter list, and the sympy pieces of the augmented functions."""

    model: Model
    params: tuple[str, ...]

    @property
    def n(self) -> int:
        return 2 + len(self.model.state)

    @property
    def m(self) -> int:
        return len(self.params)

    def pieces(self, f: list[sp.Expr]) -> _Pieces:
        """The scalars the generated functions are written from (:class:`_Pieces`)."""
        ys = list(self.model.state_symbols(True))
        ps = [self.model.symbols[p] for p in self.params]
        J = sp.Matrix(f).jacobian(ys)
        fp = sp.Matrix(f).jacobian(ps) if ps else sp.zeros(self.n, 0)
        H = [[[sp.diff(J[i, k], y) for y in ys] for k in range(self.n)] for i in range(self.n)]
        G = [[[sp.diff(fp[i, j], y) for y in ys] for j in range(self.m)] for i in range(self.n)]
        return _Pieces(list(f), J, fp, H, G)


@dataclass(frozen=True)
class _Pieces:
    """Of a field ``f``: ``J = df/dy``, ``fp = df/dp``, ``H[i][k][l] = dJ_ik/dy_l``, ``G[i][j][l] = dfp_ij/dy_l``."""

    f: list[sp.Expr]
    J: sp.Matrix
    fp: sp.Matrix
    H: list[list[list[sp.Expr]]]
    G: list[list[list[sp.Expr]]]


def _nan_free(f: list[sp.Expr]) -> bool:
    return not any(sp.sympify(e).has(sp.nan) for e in f)


def _nonzero(entries: dict[str, sp.Expr]) -> dict[str, sp.Expr]:
    return {name: e for name, e in entries.items() if sp.sympify(e) != 0}


def _ij(name: str) -> tuple[int, int]:
    """The indices of a scalar's name: ``J_1_2`` -> (1, 2)."""
    _, i, j = name.split("_")
    return int(i), int(j)


def _ijl(name: str) -> tuple[int, int, int]:
    """The indices of a scalar's name: ``G_1_2_0`` -> (1, 2, 0)."""
    _, i, j, k = name.split("_")
    return int(i), int(j), int(k)


def _products(terms: list[tuple[str, int]]) -> str:
    """``a * y[o + j] + ...`` for the (scalar name, offset) pairs, ``0.0`` for none."""
    return " + ".join(f"{c} * y[{o} + j]" for c, o in terms) or "0.0"


def _loop(count: int, body: list[str]) -> list[str]:
    """``for j in range(count)`` over ``body`` (nothing for an empty body or count)."""
    return ([f"for j in range({count}):", *(f"    {ln}" for ln in body)]) if body and count else []


def _fill(shape: str, value: str) -> list[str]:
    if "," not in shape:
        return [f"for a in range({shape}):", f"    out[a] = {value}"]
    rows, cols = shape.split(",")
    return [f"for a in range({rows}):", f"    for b in range({cols}):", f"        {matrix_entry('a', 'b')} = {value}"]


def _aug_vector(name: str, aug: _Augmented, names: _Names, pc: _Pieces | None, what: str) -> str:
    """``out = (f, J Phi, J S + fp)``: ``f``, ``J`` and ``fp`` as scalars, the products as loops over the column
    index ``j`` of ``Phi`` and ``S``, one statement per row (all NaN for ``pc`` None)."""
    n, m = aug.n, aug.m
    N = n * (1 + n + m)
    if pc is None:
        lines = _fill(str(N), "math.nan")
    else:
        Js = _nonzero({f"J_{i}_{k}": pc.J[i, k] for i in range(n) for k in range(n)})
        Ps = _nonzero({f"P_{i}_{j}": pc.fp[i, j] for i in range(n) for j in range(m)})
        lines = _body(names, [*pc.f, *Js.values(), *Ps.values()],
                      [*(f"out[{i}]" for i in range(n)), *Js, *Ps])
        rows = [[(f"J_{i}_{k}", k) for k in range(n) if f"J_{i}_{k}" in Js] for i in range(n)]
        lines += _loop(n, [f"out[{n + i * n} + j] = {_products([(c, n + k * n) for c, k in r])}"
                           for i, r in enumerate(rows)])
        lines += _loop(m, [f"out[{n + n * n + i * m} + j] = {_products([(c, n + n * n + k * m) for c, k in r])}"
                           for i, r in enumerate(rows)])
        lines += [f"out[{n + n * n + i * m + j}] += {c}" for c in Ps for i, j in [_ij(c)]]
    return with_array_form(name, "FIELD", _function(
        f"{name}_ptr", "FIELD_SIG", "y, par, V, out", f"{what} of model {aug.model.name!r} and its "
        f"variational equations for {', '.join(aug.params) or 'no parameter'}: out = dY/dt, "
        "Y = (y, Phi, S) row-major: f, then J Phi and J S + df/dp in loops over the column of "
        "Phi and S (J = df/dy and df/dp generated by sympy).", lines))


def _aug_matrix(name: str, aug: _Augmented, names: _Names, pc: _Pieces | None, what: str) -> str:
    """``out = dF/dY``: zeros, ``J`` in the ``y`` rows and (in loops over the column index ``j`` of ``Phi`` and
    ``S``) at ``out[Phi_ij, Phi_kj]`` and ``out[S_ij, S_kj]``, then the first column block
    ``sum_k H_ikl Phi_kj`` and ``sum_k H_ikl S_kj + G_ijl`` (all NaN for ``pc`` None)."""
    n, m = aug.n, aug.m
    N = n * (1 + n + m)
    if pc is None:
        lines = _fill(f"{N},{N}", "math.nan")
    else:
        Js = _nonzero({f"J_{i}_{k}": pc.J[i, k] for i in range(n) for k in range(n)})
        Hs = _nonzero({f"H_{i}_{k}_{l}": pc.H[i][k][l] for i in range(n) for k in range(n) for l in range(n)})
        Gs = _nonzero({f"G_{i}_{j}_{l}": pc.G[i][j][l] for i in range(n) for j in range(m) for l in range(n)})
        lines = _body(names, [*Js.values(), *Hs.values(), *Gs.values()], [*Js, *Hs, *Gs])
        lines += _fill(f"{N},{N}", "0.0")
        ik = [(c, *_ij(c)) for c in Js]
        lines += [f"{matrix_entry(i, k)} = {c}" for c, i, k in ik]
        lines += _loop(n, [f"{matrix_entry(f'{n + i * n} + j', f'{n + k * n} + j')} = {c}" for c, i, k in ik])
        lines += _loop(m, [f"{matrix_entry(f'{n + n * n + i * m} + j', f'{n + n * n + k * m} + j')} = {c}"
                           for c, i, k in ik])
        il = [(i, l, [(f"H_{i}_{k}_{l}", k) for k in range(n) if f"H_{i}_{k}_{l}" in Hs])
              for i in range(n) for l in range(n)]
        il = [(i, l, t) for i, l, t in il if t]
        lines += _loop(n, [f"{matrix_entry(f'{n + i * n} + j', l)} = {_products([(c, n + k * n) for c, k in t])}"
                           for i, l, t in il])
        lines += _loop(m, [f"{matrix_entry(f'{n + n * n + i * m} + j', l)} = "
                           f"{_products([(c, n + n * n + k * m) for c, k in t])}" for i, l, t in il])
        lines += [f"{matrix_entry(n + n * n + i * m + j, l)} += {c}" for c in Gs for i, j, l in [_ijl(c)]]
    return with_array_form(name, "JACOBIAN", _function(
        f"{name}_ptr", "JACOBIAN_SIG", "y, par, V, out, ld", f"Jacobian of the augmented {what} of model "
        f"{aug.model.name!r}: out[i * ld + j] = d(dY_i/dt)/dY_j, set entirely: zeros, then J = df/dy in "
        "the y rows and at (Phi_ij, Phi_kj) and (S_ij, S_kj) J_ik (loops over the column j), "
        "the second derivatives (dJ/dy) Phi and (dJ/dy) S + d2f/dp dy in the columns of y (loops "
        "over j; J and the second derivatives generated by sympy).", lines))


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
    return with_array_form("jump", "JUMP", f'''@on_first_use(JUMP_SIG)
@njit(cache=True, error_model="numpy")
def jump_ptr(kind, y, par, V):
    """The jump of Phi and S at the event kind of model {aug.model.name!r} (the saltation of the module
    granfric.simulation.engine.variational)."""
    fm = np.zeros({n})
    fp = np.zeros({n})
    w = np.zeros({n})
    hp = np.zeros({m})
    if kind == EV_STICK:
        state_slide_ptr(y, par, V, vec_ptr(fm))
        state_rest_ptr(y, par, V, vec_ptr(fp))
        w[1] = 1.0
    elif kind == EV_SLIP:
        state_rest_ptr(y, par, V, vec_ptr(fm))
        state_slide_ptr(y, par, V, vec_ptr(fp))
        release_grad(y, par, w, hp)
    saltation(kind, y, {n}, {m}, fm, fp, w, hp)
''', first_use=True)


def variational_source(model: Model, params: tuple[str, ...]) -> str:
    """The Python source of the augmented functions of ``model`` for the parameters ``params`` (module docstring)."""
    aug = _Augmented(model, tuple(params))
    names = _Names(model)
    slide, rest = list(model.field(True)), _rest_field(model)
    pc_slide = aug.pieces(slide)
    pc_rest = aug.pieces(rest) if _nan_free(rest) else None
    parts = [
        f'"""Variational equations of the model {model.name!r} for {tuple(params)!r} (generated by granfric)."""',
        "import math\n\nimport numpy as np\nfrom numba import njit\n\nfrom granfric.simulation.codes import EV_SLIP, "
        "EV_STICK\nfrom granfric.simulation.engine.pointers import row_ptr, vec_ptr\n"
        "from granfric.simulation.engine.signatures import FIELD_ARRAY_SIG, FIELD_SIG, JACOBIAN_ARRAY_SIG, "
        "JACOBIAN_SIG, JUMP_ARRAY_SIG, JUMP_SIG, on_first_use\n"
        "from granfric.simulation.engine.variational import saltation\n",
        f"PARAMETERS = {tuple(model.parameter_names)!r}",
        f"SENSITIVITY_PARAMETERS = {tuple(params)!r}",
        f"STATE = {('s', 'v', *model.state)!r}\n\n",
        _aug_vector("slide", aug, names, pc_slide, "The sliding field"),
        _aug_matrix("slide_jac", aug, names, pc_slide, "sliding field"),
        _aug_vector("rest", aug, names, pc_rest, "The field at rest"),
        _aug_matrix("rest_jac", aug, names, pc_rest, "field at rest"),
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
    pc = aug.pieces(_rest_field(model))
    ys = model.state_symbols(True)
    # the entries are J, sum_k H_ikl Phi_kj, sum_k H_ikl S_kj + G_ijl and 0: free of Y where J and G are free of y
    return not any(sp.sympify(e).has(*ys) for e in [*pc.J, *(g for gi in pc.G for gj in gi for g in gj)])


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
