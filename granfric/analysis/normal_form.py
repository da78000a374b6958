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

import numpy as np
import sympy as sp

from granfric.analysis.enclosure import EnclosureError, ball_lyapunov, criticality_from_enclosure
from granfric.analysis.lyapunov import ROUNDOFF, NumericForms, criticality_label, lyapunov_core, multi_indices

__all__ = [
    "ROUNDOFF",
    "HopfNormalForm",
    "MultilinearForms",
    "criticality_label",
    "first_lyapunov_coefficient",
    "lyapunov_core",
    "planar_first_lyapunov_symbolic",
    "second_lyapunov_coefficient",
    "symmetric_derivatives",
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
        Error estimate of the double l1 (:func:`granfric.analysis.lyapunov.lyapunov_core`):
        the round-off of its three contributions and its response to a perturbation
        of A, scaled up for stiff spectra.  An estimate, not a bound: the label
        comes from ``l1_enclosure`` when there is one.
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
        Error estimate of l2 (as ``l1_err``, over the 15 terms of G32).
    l1_enclosure, l2_enclosure : (float, float) or None
        Rigorous ``[lo, hi]`` (ball arithmetic, :mod:`granfric.analysis.enclosure`)
        containing the exact l1 (l2) of the formula at the given binary values;
        ``None`` when not computed, ``(-inf, inf)`` when the ball route could not
        certify a step.
    degenerate_reason : str or None
        Set only where l1 = 0 holds by derivation (the quasi-static centre); then
        ``criticality == 'degenerate'``.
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
    l1_enclosure: tuple[float, float] | None = None
    l2_enclosure: tuple[float, float] | None = None
    degenerate_reason: str | None = None

    @property
    def criticality(self) -> str:
        """'subcritical' / 'supercritical' when the enclosure of l1 excludes 0, else 'undecided'.

        'degenerate' only with a ``degenerate_reason`` (l1 = 0 by derivation).
        Without an enclosure the sign of l1 against its error estimate ``l1_err``.
        """
        if self.degenerate_reason is not None:
            return "degenerate"
        if self.l1_enclosure is not None:
            return criticality_from_enclosure(*self.l1_enclosure)
        return criticality_label(self.l1, self.l1_err)


# ---------------------------------------------------------------------------
# symbolic multilinear forms
# ---------------------------------------------------------------------------
class MultilinearForms(NumericForms):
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
        self.field, self.state, self.params = field, state, tuple(params)
        #: the derivatives at the symmetric multi-indices, flat, in the order of :func:`multi_indices`
        self.exprs = symmetric_derivatives(field, state, order)
        fn = sp.lambdify(list(state) + list(self.params), self.exprs, modules="numpy", cse=True)
        super().__init__(fn, n, order)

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



def symmetric_derivatives(field: Sequence[sp.Expr], state: tuple, order: int) -> list[sp.Expr]:
    """``d^k f_i / dx_j1 .. dx_jk`` for ``j1 <= .. <= jk``, each from its parent, in :func:`multi_indices` order."""
    cache: dict[tuple[int, tuple[int, ...]], sp.Expr] = {(i, ()): e for i, e in enumerate(field)}
    exprs: list[sp.Expr] = []
    for _k, idx in multi_indices(len(state), order):
        for i in range(len(field)):
            for mi in idx:
                if (i, mi) not in cache:
                    cache[(i, mi)] = sp.diff(cache[(i, mi[:-1])], state[mi[-1]])
                exprs.append(cache[(i, mi)])
    return exprs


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


def _ball_value(v):
    """An arb ball containing the value ``v`` exactly (float, int, or a sympy number/expression)."""
    from flint import arb

    from granfric.analysis.balls import ball_function
    if isinstance(v, bool | int | float | np.floating | np.integer):
        return arb(float(v)) if isinstance(v, float | np.floating) else arb(int(v))
    return ball_function([], sp.sympify(v))()


def _exact_field(field: Sequence[sp.Expr]) -> list[sp.Expr]:
    """The field with every float coefficient replaced by the rational of the same binary value.

    sympy rounds Float arithmetic to the floats' precision while it differentiates
    and collects terms; with rationals the derivatives are the exact ones of the
    field as given.
    """
    return [e.xreplace({f_: sp.Rational(f_) for f_ in e.atoms(sp.Float)}) for e in field]


def _enclosures(forms: MultilinearForms, at: dict, second: bool, lam0: complex):
    """``(l1_enclosure, l2_enclosure)`` by the ball route at the exact values of ``at``."""
    from granfric.analysis.balls import ball_function, nonzero_derivatives, tensors_from_flat
    exprs = forms.exprs
    if any(e_.atoms(sp.Float) for e_ in forms.field):
        exprs = symmetric_derivatives(_exact_field(forms.field), forms.state, forms.order)
    index, kept = nonzero_derivatives(exprs, forms.n, forms.order)
    fn = ball_function(forms.symbols, kept)
    values = [at[s_] for s_ in forms.symbols]

    def build():
        vals = fn(*[_ball_value(v_) for v_ in values])
        return tensors_from_flat(forms.n, forms.order, index, vals)

    try:
        res = ball_lyapunov(build, second=second, lam0=lam0)
    except EnclosureError:
        unknown = (-np.inf, np.inf)
        return unknown, (unknown if second else None)
    return res.bounds("l1"), (res.bounds("l2") if second else None)


def _compute(field, state, at, second: bool, tol: float, eq_tol: float, enclose: bool = True) -> HopfNormalForm:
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
    resonant = [m_ for m_ in ((0, 2, 3) if second else (0, 2))
                if any(abs(e_ - 1j * m_ * omega) <= tol * m_ * omega + ROUNDOFF * max(abs(e_), m_ * omega)
                       for e_ in others)]
    if resonant:
        raise ValueError(f"resonant Hopf point (eigenvalue at {resonant[0]}*i*omega): the normal-form "
                         f"solve is singular; eigenvalues: {eig_txt}")
    q, p, lam = np.array(res["q"]), np.array(res["p"]), np.array(lam)
    for arr in (q, p, lam):
        arr.setflags(write=False)
    lam0 = complex(lam[np.argmin(np.abs(lam - 1j * omega))])
    enc1, enc2 = _enclosures(forms, at, second, lam0) if enclose else (None, None)
    return HopfNormalForm(
        l1=float(res["l1"]), omega=omega, c1=complex(res["c1"]), l1_err=float(res["l1_err"]), q=q, p=p, eigenvalues=lam,
        genuine=bool(res["genuine"]),
        l2=float(res["l2"]) if second else None, c2=complex(res["c2"]) if second else None,
        l2_err=float(res["l2_err"]) if second else None, l1_enclosure=enc1, l2_enclosure=enc2,
    )


def first_lyapunov_coefficient(field: Sequence[sp.Expr], state: Sequence[sp.Symbol], at: Mapping,
                               *, tol: float = 1e-8, eq_tol: float = 1e-8, enclose: bool = True) -> HopfNormalForm:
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
    enclose : bool
        Also enclose l1 in ball arithmetic (``l1_enclosure``; the criticality
        then follows the enclosure); False gives the double route only.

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
    return _compute(field, state, at, second=False, tol=tol, eq_tol=eq_tol, enclose=enclose)


def second_lyapunov_coefficient(field: Sequence[sp.Expr], state: Sequence[sp.Symbol], at: Mapping,
                                *, tol: float = 1e-8, eq_tol: float = 1e-8, enclose: bool = True) -> HopfNormalForm:
    """First and second Lyapunov coefficients (Kuznetsov 2004, Sec. 8.3; Kuznetsov 1999).

    Same arguments as :func:`first_lyapunov_coefficient`.  ``l2 = Re(c2)/omega``
    with ``w' = i omega w + c1 w|w|^2 + c2 w|w|^4``; it is a coordinate-
    independent quantity (up to the |s|^4 eigenvector scaling) only where
    ``l1 = 0`` (a Bautin point), where its sign decides whether the cycle born
    there is stable (l2 < 0) or unstable.  The multilinear forms up to order 5
    are derived symbolically; ``enclose`` as there (also ``l2_enclosure``).
    """
    return _compute(field, state, at, second=True, tol=tol, eq_tol=eq_tol, enclose=enclose)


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
