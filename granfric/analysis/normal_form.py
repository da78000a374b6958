r"""Hopf normal form of a smooth vector field: first and second Lyapunov coefficients.

The engine takes any autonomous field :math:`\dot x = f(x)` given as sympy
expressions, derives the multilinear forms of its Taylor expansion at an
equilibrium :math:`x_0` *symbolically* (sympy differentiation, no finite
differences),

.. math::

    f(x_0 + \xi) = A\xi + \tfrac12 B(\xi,\xi) + \tfrac16 C(\xi,\xi,\xi)
                   + \tfrac1{24} D(\xi,\xi,\xi,\xi) + \tfrac1{120} E(\xi,\ldots,\xi) + \ldots,

evaluates these exact tensors at the point in floating point, and applies
Kuznetsov's coordinate-free (projection) formulas: Elements of Applied
Bifurcation Theory, 3rd ed. (2004), Sec. 3.5, Eq. (3.20) for :math:`l_1`,
and Sec. 8.3 / Kuznetsov, SIAM J. Numer. Anal. 36 (1999) 1104 for :math:`l_2`.

What is symbolic and what is numeric
------------------------------------
The derivative tensors A, B, C, D, E are exact symbolic derivatives of
``field``; they are evaluated at ``at`` numerically (complex128).  The eigen-
vectors and the linear solves are done numerically.  A fully symbolic
pipeline is not used in general because the eigenvectors of a 3x3 Jacobian
involve nested radicals in the parameters and the expressions for ``h20``,
``h11``, ... blow up; for planar fields :func:`planar_first_lyapunov_symbolic`
gives an exact sympy expression (used for the quasi-static model).

Normalisation (read this before comparing numbers between tools)
----------------------------------------------------------------
* ``q``: :math:`A q = i\omega q`, :math:`\omega > 0`, :math:`\langle q, q\rangle = \bar q^T q = 1`,
  phase fixed so that the largest-modulus component is real and positive
  (the coefficients do not depend on the phase).
* ``p``: :math:`A^T p = -i\omega p`, :math:`\langle p, q\rangle = \bar p^T q = 1`.
* ``c1`` = :math:`\tfrac12\langle p, C(q,q,\bar q) + B(\bar q, h_{20}) + 2B(q, h_{11})\rangle`,
  :math:`h_{20} = (2i\omega - A)^{-1} B(q,q)`, :math:`h_{11} = -A^{-1} B(q,\bar q)`;
  the restriction to the centre manifold is :math:`\dot w = i\omega w + c_1 w|w|^2 + O(|w|^4)`
  with :math:`x = x_0 + w q + \bar w\bar q + O(|w|^2)`.
* ``l1 = Re(c1) / omega`` (Kuznetsov's :math:`l_1(0)`, **divided by** :math:`\omega`);
  ``l2 = Re(c2) / omega`` likewise, with :math:`\dot w = i\omega w + c_1 w|w|^2 + c_2 w|w|^4`.

Consequences: l1 has units of 1/(state unit)^2 and scales as :math:`|s|^2` if
q is rescaled by s (l2 as :math:`|s|^4`), so its magnitude depends on the
Euclidean norm of the chosen state coordinates.  For a planar field
:math:`\dot x = -\omega y + \ldots, \dot y = \omega x + \ldots` whose polar form is
:math:`\dot r = a r^3 + \ldots`, this normalisation gives :math:`l_1 = 2a/\omega`
(the unit-norm q is :math:`\sqrt2` times the q for which :math:`w = (x + i y)/1`).
Small-cycle amplitude: with :math:`\mathrm{Re}\,\lambda = \alpha` near the Hopf
point, :math:`|w|^2 = -\alpha/(\omega l_1)` and the j-th state component
oscillates with amplitude :math:`2|q_j|\sqrt{-\alpha/(\omega l_1)}` (independent of
the normalisation).

Other tools: MatCont's ``nf_H.m`` normalises q and p the same way
(``q0 = q0/norm(q0); p0 = p0/(q0'*p0)``) but returns ``real(p0'*h21)/2`` =
:math:`\mathrm{Re}\,c_1 = \omega\, l_1` (not divided by omega): MatCont's number is
``omega * l1``.  DDE-BIFTOOL's ``L1 = real(c1)/omega`` is our ``l1`` when its
null vector has unit norm.  AUTO does not report a Lyapunov coefficient (the
criticality is read off the direction and stability of the bifurcating
periodic branch).  Because every tool may scale the eigenvector (and the
state variables) differently, **only the sign of l1 (and of l2 at a Bautin
point) is portable** between tools.
"""
from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from itertools import combinations_with_replacement

import numpy as np
import sympy as sp

__all__ = [
    "ROUNDOFF",
    "HopfNormalForm",
    "MultilinearForms",
    "criticality_label",
    "first_lyapunov_coefficient",
    "lyapunov_core",
    "planar_first_lyapunov_symbolic",
    "second_lyapunov_coefficient",
]


# ---------------------------------------------------------------------------
# result object
# ---------------------------------------------------------------------------
@dataclass(frozen=True)
class HopfNormalForm:
    """Normal-form data at a Hopf point (see the module docstring for the scaling).

    Attributes
    ----------
    l1 : float
        First Lyapunov coefficient, ``Re(c1)/omega``; < 0 supercritical, > 0 subcritical.
    omega : float
        Angular frequency (rad/s) of the critical pair ``+- i omega``.
    c1 : complex
        Cubic normal-form coefficient of ``w' = i omega w + c1 w|w|^2 + ...``.
    l1_err : float
        Round-off scale of l1: ``ROUNDOFF`` (1000 machine epsilons) times the sum of the
        moduli of the three contributions to c1, over omega.  ``|l1| <= l1_err``
        is reported as ``criticality == 'degenerate'``.
    q, p : ndarray (complex)
        Eigenvector (unit norm) and adjoint eigenvector (``conj(p) @ q = 1``).
    eigenvalues : ndarray (complex)
        Full spectrum of the Jacobian at the point.
    genuine : bool
        True when the rest of the spectrum is hyperbolic, so the centre manifold
        is two-dimensional and the point is a codimension-one Hopf point (given
        transversality).  False when another eigenvalue has zero real part.
    l2, c2 : float or None, complex or None
        Second Lyapunov coefficient ``Re(c2)/omega`` (only from
        :func:`second_lyapunov_coefficient`; an invariant only where l1 = 0).
    l2_err : float or None
        Round-off scale of l2 (as ``l1_err``, over the 15 terms of G32).
    """

    l1: float
    omega: float
    c1: complex
    l1_err: float
    q: np.ndarray
    p: np.ndarray
    eigenvalues: np.ndarray
    genuine: bool
    l2: float | None = None
    c2: complex | None = None
    l2_err: float | None = None

    @property
    def criticality(self) -> str:
        """'subcritical' (l1 > 0), 'supercritical' (l1 < 0) or 'degenerate' (l1 == 0)."""
        return criticality_label(self.l1, self.l1_err)


#: relative round-off allowance: |l1| <= ROUNDOFF * (sum of |contributions|) counts as l1 = 0
ROUNDOFF = 1e3 * np.finfo(float).eps


def criticality_label(l1: float, l1_err: float = 0.0) -> str:
    """'subcritical' (l1 > err), 'supercritical' (l1 < -err), else 'degenerate'."""
    if l1 > l1_err:
        return "subcritical"
    if l1 < -l1_err:
        return "supercritical"
    return "degenerate"


# ---------------------------------------------------------------------------
# symbolic multilinear forms
# ---------------------------------------------------------------------------
class MultilinearForms:
    """Exact derivative tensors of a field, lambdified once (vectorised).

    Parameters
    ----------
    field : sequence of sympy.Expr
        Right-hand side, one expression per state symbol.
    state : sequence of sympy.Symbol
        State symbols (same order as ``field``).
    order : int
        Highest derivative order (3 for l1, 5 for l2).
    params : sequence of sympy.Symbol, optional
        Remaining arguments; default: all other free symbols sorted by name.

    Notes
    -----
    Only the symmetric multi-indices ``j1 <= j2 <= ...`` are differentiated
    (each from its parent, cached); the full tensors are assembled by index
    gathering.  ``evaluate`` accepts arrays (broadcast together) and returns
    tensors with the batch shape leading: ``f (..., n)``, ``A (..., n, n)``,
    ``T2 (..., n, n, n)``, ... .
    """

    def __init__(self, field: Sequence[sp.Expr], state: Sequence[sp.Symbol], order: int = 3,
                 params: Sequence[sp.Symbol] | None = None):
        field = [sp.sympify(e) for e in field]
        state = tuple(state)
        n = len(state)
        if len(field) != n:
            raise ValueError(f"field has {len(field)} components but state has {n} symbols")
        if order < 1:
            raise ValueError(f"order must be >= 1, got {order}")
        free = set().union(*(e.free_symbols for e in field)) - set(state)
        if params is None:
            params = sorted(free, key=lambda s_: s_.name)
        else:
            params = tuple(params)
            missing = free - set(params)
            if missing:
                raise ValueError(f"field depends on symbols not in params: {sorted(map(str, missing))}")
        self.field, self.state, self.params, self.order, self.n = field, state, tuple(params), order, n
        cache: dict[tuple[int, tuple[int, ...]], sp.Expr] = {}
        exprs: list[sp.Expr] = []
        self._layout: list[tuple[int, list[tuple[int, ...]]]] = []  # (order, multi-indices)
        for i, e in enumerate(field):
            cache[(i, ())] = e
        for k in range(0, order + 1):
            idx = list(combinations_with_replacement(range(n), k))
            self._layout.append((k, idx))
            for i in range(n):
                for mi in idx:
                    if (i, mi) not in cache:
                        cache[(i, mi)] = sp.diff(cache[(i, mi[:-1])], state[mi[-1]])
                    exprs.append(cache[(i, mi)])
        self._n_exprs = len(exprs)
        self._fn = sp.lambdify(list(state) + list(self.params), exprs, modules="numpy", cse=True)
        # gather maps: full tensor index -> position in the flat list, per order
        self._gather = []
        pos = 0
        for k, idx in self._layout:
            where = {mi: j for j, mi in enumerate(idx)}
            shape = (n,) + (n,) * k
            g = np.empty(shape, dtype=np.intp)
            for full in np.ndindex(*shape):
                i, mi = full[0], tuple(sorted(full[1:]))
                g[full] = pos + i * len(idx) + where[mi]
            self._gather.append(g)
            pos += n * len(idx)

    @property
    def symbols(self) -> tuple[sp.Symbol, ...]:
        """Argument order of :meth:`evaluate_args`: state then params."""
        return self.state + self.params

    def evaluate(self, at: Mapping[sp.Symbol, object]) -> list[np.ndarray]:
        """Tensors ``[f, A, T2, ..., T_order]`` at the point(s) ``at`` (symbol -> number/array)."""
        missing = [str(s_) for s_ in self.symbols if s_ not in at]
        if missing:
            raise ValueError(f"`at` gives no value for symbol(s) {', '.join(missing)}")
        return self.evaluate_args(*[at[s_] for s_ in self.symbols])

    def evaluate_args(self, *args) -> list[np.ndarray]:
        """As :meth:`evaluate`, positional in the order of :attr:`symbols`."""
        args = [np.asarray(a, dtype=float) for a in args]
        shape = np.broadcast_shapes(*(a.shape for a in args)) if args else ()
        vals = self._fn(*args)
        flat = np.empty(shape + (self._n_exprs,), dtype=float)
        for j, v_ in enumerate(vals):
            flat[..., j] = v_
        return [flat[..., g] for g in self._gather]


# ---------------------------------------------------------------------------
# numeric core (batched over leading axes)
# ---------------------------------------------------------------------------
def _contract(T: np.ndarray, *vecs: np.ndarray) -> np.ndarray:
    """Multilinear form ``T(v1, ..., vk)``; batch axes leading, T symmetric in its slots."""
    out = T
    for vv in vecs:  # contract the last index each time
        out = (out * vv.reshape(vv.shape[:-1] + (1,) * (out.ndim - vv.ndim) + vv.shape[-1:])).sum(-1)
    return out


def _solve(M: np.ndarray, b: np.ndarray) -> np.ndarray:
    return np.linalg.solve(M, b[..., None])[..., 0]


def _inner(p: np.ndarray, v: np.ndarray) -> np.ndarray:
    """<p, v> = conj(p) . v"""
    return (np.conj(p) * v).sum(-1)


def _spectral_problem(A: np.ndarray, tol: float):
    """Pick the critical pair; return omega, q, p, eigenvalues, status codes, genuine flags."""
    lam, Vec = np.linalg.eig(A.astype(complex))
    A.shape[-1]
    scale = np.max(np.abs(lam), axis=-1)
    scale = np.where(scale > 0, scale, 1.0)
    score = np.where(lam.imag > ROUNDOFF * scale[..., None], np.abs(lam.real) / np.abs(lam), np.inf)
    j = np.argmin(score, axis=-1)
    lam0 = np.take_along_axis(lam, j[..., None], -1)[..., 0]
    omega = lam0.imag
    q = np.take_along_axis(Vec, j[..., None, None], -1)[..., 0]
    q = q / np.linalg.norm(q, axis=-1, keepdims=True)
    big = np.argmax(np.abs(q), axis=-1)
    ph = np.take_along_axis(q, big[..., None], -1)
    q = q * (np.abs(ph) / ph)
    # adjoint vector: a row of inv(Vec) is a left eigenvector
    W = np.linalg.inv(Vec)
    pbar = np.take_along_axis(W, j[..., None, None], -2)[..., 0, :]
    pbar = pbar / (pbar * q).sum(-1, keepdims=True)
    p = np.conj(pbar)
    # status: 0 ok, 1 no imaginary pair, 2 pair not simple
    # "purely imaginary": |Re| <= tol |lambda0| + round-off of the whole spectrum
    floor = ROUNDOFF * scale
    status = np.zeros(lam0.shape, dtype=int)
    crit = np.isfinite(score.min(-1)) & (np.abs(lam0.real) <= tol * np.abs(lam0) + floor)
    status[~crit] = 1
    sep = 1e-6 * np.abs(lam0)[..., None] + floor[..., None]
    near = np.abs(lam - lam0[..., None]) <= sep
    status[crit & (near.sum(-1) > 1)] = 2
    others = np.ones(lam.shape, dtype=bool)
    np.put_along_axis(others, j[..., None], False, -1)
    conjpair = others & (np.abs(lam - np.conj(lam0)[..., None]) <= sep)
    first_conj = conjpair & (np.cumsum(conjpair, -1) == 1)
    rest = others & ~first_conj
    zero_re = np.abs(lam.real) <= tol * np.abs(lam) + floor[..., None]
    genuine = ~np.any(rest & zero_re, axis=-1)
    return lam, omega, q, p, status, genuine


def lyapunov_core(A: np.ndarray, tensors: Sequence[np.ndarray], second: bool = False, tol: float = 1e-8):
    """Batched l1 (and l2) from the Jacobian and the derivative tensors.

    Parameters
    ----------
    A : ndarray (..., n, n)
        Jacobian at the equilibrium.
    tensors : [T2, T3] or [T2, T3, T4, T5]
        Symmetric derivative tensors ``T_k[..., i, j1..jk] = d^k f_i / dx_j1..dx_jk``.
    second : bool
        Also compute c2, l2 (needs T4, T5).
    tol : float
        Relative tolerance (to the spectral radius) for "purely imaginary".

    Returns
    -------
    dict of arrays: l1, omega, c1, q, p, eigenvalues, status, genuine (and l2, c2).
    ``status``: 0 ok, 1 no purely imaginary pair, 2 pair not simple.
    """
    A = np.asarray(A, dtype=float)
    n = A.shape[-1]
    lam, omega, q, p, status, genuine = _spectral_problem(A, tol)
    I = np.eye(n)
    iw = (1j * omega)[..., None, None]
    Ac = A.astype(complex)
    T2, T3 = tensors[0], tensors[1]
    B = lambda u, v: _contract(T2, u, v)
    C = lambda u, v, w: _contract(T3, u, v, w)
    qb = np.conj(q)
    bad = status != 0
    # keep the linear algebra well posed at bad points (results masked out by status)
    Ac_safe = np.where(bad[..., None, None], I + 0j, Ac)
    with np.errstate(all="ignore"):
        h20 = _solve(2 * iw * I - Ac_safe, B(q, q))
        h11 = -_solve(Ac_safe, B(q, qb))
        t1, t2, t3 = C(q, q, qb), B(qb, h20), 2 * B(q, h11)
        F21 = t1 + t2 + t3
        c1 = 0.5 * _inner(p, F21)
        om_safe = np.where(bad, 1.0, omega)
        l1 = c1.real / om_safe
        # round-off scale of l1: the size of the individual contributions
        l1_err = ROUNDOFF * 0.5 * (np.abs(_inner(p, t1)) + np.abs(_inner(p, t2)) + np.abs(_inner(p, t3))) / om_safe
    out = dict(l1=l1, l1_err=l1_err, omega=omega, c1=c1, q=q, p=p, eigenvalues=lam, status=status,
               genuine=genuine)
    if not second:
        return out
    T4, T5 = tensors[2], tensors[3]
    D = lambda a, b, c, d: _contract(T4, a, b, c, d)
    E = lambda a, b, c, d, e: _contract(T5, a, b, c, d, e)
    with np.errstate(all="ignore"):
        h30 = _solve(3 * iw * I - Ac_safe, C(q, q, q) + 3 * B(q, h20))
        # bordered solve: (i w - A) h21 = F21 - 2 c1 q, <p, h21> = 0
        M = np.zeros(A.shape[:-2] + (n + 1, n + 1), dtype=complex)
        M[..., :n, :n] = iw * I - Ac_safe
        M[..., :n, n] = q
        M[..., n, :n] = np.conj(p)
        rhs = np.zeros(A.shape[:-2] + (n + 1,), dtype=complex)
        rhs[..., :n] = F21 - 2 * c1[..., None] * q
        M = np.where(bad[..., None, None], np.eye(n + 1), M)
        h21 = _solve(M, rhs)[..., :n]
        h20b, h21b = np.conj(h20), np.conj(h21)
        h31 = _solve(2 * iw * I - Ac_safe,
                     D(q, q, q, qb) + 3 * C(q, q, h11) + 3 * C(q, qb, h20) + 3 * B(h20, h11)
                     + B(qb, h30) + 3 * B(q, h21) - 6 * c1[..., None] * h20)
        h22 = -_solve(Ac_safe,
                      D(q, q, qb, qb) + 4 * C(q, qb, h11) + C(qb, qb, h20) + C(q, q, h20b)
                      + 2 * B(h11, h11) + 2 * B(q, h21b) + 2 * B(qb, h21) + B(h20b, h20)
                      - 4 * (c1 + np.conj(c1))[..., None] * h11)
        terms = [E(q, q, q, qb, qb), D(q, q, q, h20b), 3 * D(q, qb, qb, h20), 6 * D(q, q, qb, h11),
                 C(qb, qb, h30), 3 * C(q, q, h21b), 6 * C(q, qb, h21), 3 * C(q, h20b, h20),
                 6 * C(q, h11, h11), 6 * C(qb, h20, h11), 2 * B(qb, h31), 3 * B(q, h22),
                 B(h20b, h30), 3 * B(h21b, h20), 6 * B(h11, h21)]
        proj = [_inner(p, t_) for t_ in terms]
        c2 = sum(proj) / 12.0
        l2_err = ROUNDOFF * sum(np.abs(pr) for pr in proj) / 12.0 / om_safe
        out.update(c2=c2, l2=c2.real / om_safe, l2_err=l2_err)
    return out


# ---------------------------------------------------------------------------
# public scalar API
# ---------------------------------------------------------------------------
def _at_dict(at: Mapping) -> dict:
    out = {}
    for key, val in at.items():
        sym = sp.Symbol(key) if isinstance(key, str) else key
        out[sym] = val
    return out


def _abs_scale(e: sp.Expr, at: Mapping) -> float:
    """Size of ``e`` at ``at`` with every sum replaced by the sum of moduli (round-off scale)."""
    if e.is_Add:
        return sum(_abs_scale(a_, at) for a_ in e.args)
    if e.is_Mul:
        return float(np.prod([_abs_scale(a_, at) for a_ in e.args]))
    if e.is_Pow and e.exp.is_Integer and e.exp > 0:
        return _abs_scale(e.base, at) ** int(e.exp)
    return abs(complex(e.xreplace(at)))


def _compute(field, state, at, second: bool, tol: float, eq_tol: float) -> HopfNormalForm:
    at = _at_dict(at)
    state = tuple(state)
    forms = MultilinearForms(field, state, order=5 if second else 3)
    # allow string keys matching symbol names with assumptions
    by_name = {s_.name: s_ for s_ in forms.symbols}
    at = {by_name.get(getattr(k_, "name", k_), k_): v_ for k_, v_ in at.items()}
    vals = forms.evaluate(at)
    f0, A = vals[0], vals[1]
    for name, arr in (("field", f0), ("Jacobian", A)):
        if not np.all(np.isfinite(arr)):
            raise ValueError(f"the {name} is not finite at the given point: {arr.tolist()}")
    resid = np.abs(f0)
    ref = np.array([_abs_scale(sp.sympify(e_), at) for e_ in field])
    if np.any(resid > eq_tol * ref) or (np.any(resid > 0) and not np.any(ref > 0)):
        raise ValueError(
            f"the point is not an equilibrium: f(x0) = {f0.tolist()}, larger than {eq_tol:g} times the "
            f"size of its terms {ref.tolist()}")
    res = lyapunov_core(A, vals[2:], second=second, tol=tol)
    lam = res["eigenvalues"]
    eig_txt = ", ".join(f"{complex(e_):.6g}" for e_ in lam)
    if res["status"] == 1:
        raise ValueError(f"not a Hopf point: the Jacobian has no purely imaginary pair "
                         f"(relative tol {tol:g}); eigenvalues: {eig_txt}")
    if res["status"] == 2:
        raise ValueError(f"not a Hopf point: the purely imaginary pair is not simple; eigenvalues: {eig_txt}")
    omega = float(res["omega"])
    others = [e_ for e_ in lam if abs(e_ - 1j * omega) > 1e-6 * abs(omega) and abs(e_ + 1j * omega) > 1e-6 * abs(omega)]
    scale = max(abs(lam))
    resonant = [m_ for m_ in ((0, 2, 3) if second else (0, 2))
                if any(abs(e_ - 1j * m_ * omega) <= tol * m_ * omega + ROUNDOFF * scale for e_ in others)]
    if resonant:
        raise ValueError(f"resonant Hopf point (eigenvalue at {resonant[0]}*i*omega): the normal-form "
                         f"solve is singular; eigenvalues: {eig_txt}")
    q, p, lam = np.array(res["q"]), np.array(res["p"]), np.array(lam)
    for arr in (q, p, lam):
        arr.setflags(write=False)
    return HopfNormalForm(
        l1=float(res["l1"]), omega=omega, c1=complex(res["c1"]), l1_err=float(res["l1_err"]), q=q, p=p, eigenvalues=lam,
        genuine=bool(res["genuine"]),
        l2=float(res["l2"]) if second else None, c2=complex(res["c2"]) if second else None,
        l2_err=float(res["l2_err"]) if second else None,
    )


def first_lyapunov_coefficient(field: Sequence[sp.Expr], state: Sequence[sp.Symbol], at: Mapping,
                               *, tol: float = 1e-8, eq_tol: float = 1e-8) -> HopfNormalForm:
    """First Lyapunov coefficient at a Hopf point (Kuznetsov 2004, Eq. 3.20).

    Parameters
    ----------
    field : sequence of sympy.Expr
        Right-hand side ``dx/dt``, one expression per state symbol.
    state : sequence of sympy.Symbol
        The state symbols.
    at : mapping
        Value of every symbol (state and parameters), keyed by Symbol or name;
        the state values must be an equilibrium with a purely imaginary pair.
    tol : float
        Relative tolerance (to the spectral radius) on the real part of the pair.
    eq_tol : float
        Relative tolerance on ``|f(x0)|`` for the equilibrium check.

    Returns
    -------
    HopfNormalForm
        ``l1 = Re(c1)/omega`` with unit-norm q (module docstring); ``l2 = None``.

    Raises
    ------
    ValueError
        If the point is not an equilibrium, or the Jacobian has no simple purely
        imaginary pair (the eigenvalues are in the message), or 0 / 2 i omega is
        another eigenvalue.
    """
    return _compute(field, state, at, second=False, tol=tol, eq_tol=eq_tol)


def second_lyapunov_coefficient(field: Sequence[sp.Expr], state: Sequence[sp.Symbol], at: Mapping,
                                *, tol: float = 1e-8, eq_tol: float = 1e-8) -> HopfNormalForm:
    """First and second Lyapunov coefficients (Kuznetsov 2004, Sec. 8.3; Kuznetsov 1999).

    Same arguments as :func:`first_lyapunov_coefficient`.  ``l2 = Re(c2)/omega``
    with ``w' = i omega w + c1 w|w|^2 + c2 w|w|^4``; it is a coordinate-
    independent quantity (up to the |s|^4 eigenvector scaling) only where
    ``l1 = 0`` (a Bautin point), where its sign decides whether the cycle born
    there is stable (l2 < 0) or unstable.  The multilinear forms up to order 5
    are derived symbolically.
    """
    return _compute(field, state, at, second=True, tol=tol, eq_tol=eq_tol)


def planar_first_lyapunov_symbolic(field: Sequence[sp.Expr], state: Sequence[sp.Symbol],
                                   x0: Mapping, omega: sp.Expr) -> sp.Expr:
    """Exact l1 of a planar field at a Hopf point, as a sympy expression.

    Uses the same normalisation as :func:`first_lyapunov_coefficient`
    (unit-norm q, ``l1 = Re(c1)/omega``) but with exact arithmetic: with
    ``A = [[a, b], [c, -a]]`` at the point (trace zero), ``omega^2 = -a^2 - b c``,
    ``q = (b, i omega - a)`` (then scaled to unit norm), and the projection
    formula evaluated symbolically.

    Parameters
    ----------
    field, state : planar field and its two state symbols
    x0 : mapping state symbol -> expression of the equilibrium
    omega : sympy expression of the (positive) frequency at the point

    Returns
    -------
    sympy.Expr
        l1, not simplified (call ``sympy.simplify`` / ``sympy.cancel`` on it).
    """
    field = [sp.sympify(e) for e in field]
    if len(field) != 2 or len(state) != 2:
        raise ValueError("planar_first_lyapunov_symbolic needs a 2-component field")
    x, y = state
    sub = dict(x0)
    J = sp.Matrix(field).jacobian([x, y]).subs(sub)
    a, b = J[0, 0], J[0, 1]
    I = sp.I
    q = sp.Matrix([b, I * omega - a])
    # left eigenvector of A for i omega: pbar^T A = i omega pbar^T  ->  pbar = (i omega + a... )
    pbar = sp.Matrix([[I * omega - J[1, 1], J[0, 1]]])  # row: solves pbar (A - i w) = 0 for 2x2
    # check pbar (A - i w I) = (  (iw - d) (a - iw) + b c ,  (iw - d) b + b (d - iw) ) -> first entry = 0 on Hopf
    nq2 = sp.expand(q[0] * sp.conjugate(q[0]) + q[1] * sp.conjugate(q[1]))
    def Bf(u, v):
        out = []
        for f_ in field:
            H = sp.hessian(f_, (x, y)).subs(sub)
            out.append((sp.Matrix(u).T * H * sp.Matrix(v))[0])
        return sp.Matrix(out)
    def Cf(u, v, w):
        out = []
        for f_ in field:
            tot = 0
            for i, xi in enumerate((x, y)):
                for j, xj in enumerate((x, y)):
                    for k_, xk in enumerate((x, y)):
                        tot += sp.diff(f_, xi, xj, xk).subs(sub) * u[i] * v[j] * w[k_]
            out.append(tot)
        return sp.Matrix(out)
    qb = q.conjugate()
    Am = J
    h20 = (2 * I * omega * sp.eye(2) - Am).LUsolve(Bf(q, q))
    h11 = -Am.LUsolve(Bf(q, qb))
    F21 = Cf(q, q, qb) + Bf(qb, h20) + 2 * Bf(q, h11)
    c1_unnorm = (pbar * F21)[0] / (pbar * q)[0] / 2  # for q of squared norm nq2
    # rescale to unit-norm q: c1 scales as |q|^{-2}... c1(unit q) = c1(q) / |q|^2
    return sp.re(c1_unnorm) / nq2 / omega
