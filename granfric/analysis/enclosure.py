r"""Rigorous enclosures of the first and second Lyapunov coefficients (ball arithmetic, python-flint).

The same projection formulas as :mod:`granfric.analysis.lyapunov` (Kuznetsov,
Elements of Applied Bifurcation Theory, 3rd ed., 2004, Eq. 3.20 for
:math:`l_1`; Sec. 8.3 and Kuznetsov, SIAM J. Numer. Anal. 36 (1999) 1104 for
:math:`l_2`; unit-norm ``q``, ``<p, q> = 1``, ``l = Re(c)/omega``) evaluated
in arb/acb ball arithmetic: every operation returns a ball that contains the
exact result for every value in its input balls.

What is enclosed
----------------
* The Jacobian ``A`` and the derivative tensors come in as balls (the exact
  sympy derivatives evaluated at the given binary values, see
  :mod:`granfric.analysis.balls`).
* The critical eigenpair: a Krawczyk step on ``F(x, lam) = A x - lam x`` with
  one component of ``x`` fixed to 1, around the double-precision eigenpair
  refined by Newton steps at the working precision.
  Success proves that every matrix in the ball ``A`` has exactly one eigenpair
  in the box and that the eigenvalue is algebraically simple (the bordered
  Jacobian is nonsingular), whatever the spread of the rest of the spectrum.
  The left eigenvector is enclosed the same way from ``A^T``.
* The linear solves for ``h20, h11, ...``: arb's verified solver
  (``acb_mat.solve``: preconditioned Gaussian elimination with a certified
  inverse bound), which raises rather than return an unbounded answer.

The result contains the value of the formula at the exact inputs; if a step
cannot be certified at the working precision the precision is doubled, and
:class:`EnclosureError` is raised after :data:`MAX_PREC` bits.

Why python-flint and not mpmath's ``iv``: arb tracks one radius per number
(balls) instead of two endpoints, its elementary functions and linear solver
are implemented in C with proven error bounds, and it runs 50-100 times faster
than ``mpmath.iv``, which has no verified linear solver or eigenpair of its own.
"""
from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
from flint import acb, acb_mat, arb, ctx

from granfric.model.errors import GranfricError

__all__ = [
    "DEFAULT_PREC",
    "MAX_PREC",
    "BallLyapunov",
    "EnclosureError",
    "SparseTensor",
    "ball_bounds",
    "ball_lyapunov",
    "criticality_from_enclosure",
    "enclose_eigenpair",
]

#: working precision (bits) of the first attempt
DEFAULT_PREC = 128
#: highest precision tried before giving up
MAX_PREC = 1024
#: relative inflation of the Krawczyk box (epsilon inflation)
_INFLATE = 0.1
#: Krawczyk iterations per precision
_KRAWCZYK_STEPS = 8


class EnclosureError(GranfricError, ArithmeticError):
    """A step of the ball computation could not be certified (singular, not simple, no critical pair)."""


# ---------------------------------------------------------------------------
# balls <-> floats
# ---------------------------------------------------------------------------
def _float_down(x: arb) -> float:
    f = float(x)
    return f if arb(f) <= x else math.nextafter(f, -math.inf)


def _float_up(x: arb) -> float:
    f = float(x)
    return f if arb(f) >= x else math.nextafter(f, math.inf)


def ball_bounds(x: arb) -> tuple[float, float]:
    """``[lo, hi]`` in doubles, rounded outwards, containing the ball ``x``."""
    if not x.is_finite():
        return (-math.inf, math.inf)
    return (_float_down(x.lower()), _float_up(x.upper()))


def criticality_from_enclosure(lo: float, hi: float) -> str:
    """'subcritical' if the enclosure of l1 is > 0, 'supercritical' if < 0, else 'undecided'."""
    if lo > 0:
        return "subcritical"
    if hi < 0:
        return "supercritical"
    return "undecided"


# ---------------------------------------------------------------------------
# sparse symmetric tensors
# ---------------------------------------------------------------------------
class SparseTensor:
    """A symmetric derivative tensor ``T[i, j1..jk]`` as its nonzero entries, for ball contraction.

    Parameters
    ----------
    n, order : int
        Dimension and number of slots ``k``.
    entries : mapping ``(i, (j1 <= .. <= jk)) -> ball``
        The derivatives at the symmetric multi-indices (exact zeros left out).
    """

    def __init__(self, n: int, order: int, entries: dict[tuple[int, tuple[int, ...]], arb | acb]):
        from itertools import permutations
        self.n, self.order = n, order
        full: list[tuple[int, tuple[int, ...], arb | acb]] = []
        for (i, mi), val in entries.items():
            for perm in sorted(set(permutations(mi))):
                full.append((i, perm, val))
        self._full = full

    def __call__(self, *vecs: Sequence[acb]) -> list[acb]:
        """``T(v1, ..., vk)`` as a list of n balls."""
        if len(vecs) != self.order:
            raise ValueError(f"a tensor of order {self.order} takes {self.order} vectors, got {len(vecs)}")
        out = [acb(0)] * self.n
        for i, idx, val in self._full:
            term = val
            for v_, j in zip(vecs, idx):
                term = term * v_[j]
            out[i] = out[i] + term
        return out


# ---------------------------------------------------------------------------
# verified eigenpair
# ---------------------------------------------------------------------------
def _col(v: Sequence) -> acb_mat:
    return acb_mat([[x] for x in v])


def _bordered(A: acb_mat, lam: acb, x: Sequence[acb], s: int) -> acb_mat:
    """Jacobian of ``(x, lam) -> A x - lam x`` with ``x_s`` fixed: column s is ``-x``."""
    n = A.nrows()
    J = acb_mat(n, n)
    for i in range(n):
        for j in range(n):
            J[i, j] = -x[i] if j == s else A[i, j] - (lam if i == j else 0)
    return J


def _residual(A: acb_mat, lam: acb, x: Sequence[acb]) -> list[acb]:
    n = A.nrows()
    return [sum((A[i, j] * x[j] for j in range(n)), acb(0)) - lam * x[i] for i in range(n)]


def _refine(A: acb_mat, lam: acb, x: list[acb], s: int) -> tuple[acb, list[acb]]:
    """Newton steps on the midpoints at the working precision (an approximation only, certified later)."""
    n = A.nrows()
    Am = A.mid()
    for _ in range(max(2, int(math.log2(max(ctx.prec, 53) / 26)) + 2)):
        r = _residual(Am, lam, x)
        d = _bordered(Am, lam, x, s).solve(_col(r), algorithm="approx")
        x = [(x[i] - (d[i, 0] if i != s else 0)).mid() for i in range(n)]
        lam = (lam - d[s, 0]).mid()
    return lam, x


def _krawczyk(A: acb_mat, lam0: complex, x0: np.ndarray) -> tuple[acb, list[acb]] | None:
    """Enclose the eigenpair of every matrix in ``A`` near ``(lam0, x0)``; None if not certified."""
    n = A.nrows()
    s = int(np.argmax(np.abs(x0)))
    xt = [acb(complex(c)) for c in x0 / x0[s]]
    xt[s] = acb(1)
    try:
        lt, xt = _refine(A, acb(complex(lam0)), xt, s)
    except ZeroDivisionError:
        return None
    eye = acb_mat([[acb(1) if i == j else acb(0) for j in range(n)] for i in range(n)])
    # approximate inverse of the bordered Jacobian at the working precision
    try:
        R = _bordered(A.mid(), lt, xt, s).solve(eye, algorithm="approx").mid()
    except ZeroDivisionError:
        return None
    if not all(R[i, j].is_finite() for i in range(n) for j in range(n)):
        return None
    Rr = R * _col(_residual(A, lt, xt))
    y = [-Rr[i, 0] for i in range(n)]
    tiny = arb((1, -ctx.prec)) * max(1.0, abs(complex(lam0)))
    for _ in range(_KRAWCZYK_STEPS):
        Y = [_inflate(y_, tiny) for y_ in y]
        lam_b = lt + Y[s]
        x_b = [xt[i] + (Y[i] if i != s else 0) for i in range(n)]
        K = (eye - R * _bordered(A, lam_b, x_b, s)) * _col(Y)
        Knew = [-Rr[i, 0] + K[i, 0] for i in range(n)]
        if all(_strictly_inside(Kn, Yi) for Kn, Yi in zip(Knew, Y)):
            lam = lt + Knew[s]
            x = [xt[i] + (Knew[i] if i != s else 0) for i in range(n)]
            x[s] = acb(1)
            return lam, x
        y = Knew
    return None


def _inflate(y: acb, tiny: arb) -> acb:
    """Epsilon inflation: the box centred at 0 of half-width ``1.1 |y| + tiny`` (real and imaginary part).

    Centred at 0 so that the box of corrections contains the segment from the
    approximation to every point of it: the Jacobian evaluated over the box then
    contains every slope of the (quadratic) eigen-equations (Rump 1983).
    """
    d = abs(y).upper() * (1 + _INFLATE) + tiny
    return acb(arb(0, d), arb(0, d))


def _strictly_inside(a: acb, b: acb) -> bool:
    return bool(b.real.contains_interior(a.real) and b.imag.contains_interior(a.imag))


def enclose_eigenpair(A: acb_mat, lam0: complex, x0: np.ndarray) -> tuple[acb, list[acb]]:
    """Verified simple eigenpair ``A x = lam x`` (one component of x fixed to 1) near ``(lam0, x0)``.

    Raises
    ------
    EnclosureError
        When the Krawczyk test fails at the current precision (the eigenvalue may
        not be simple, or the approximation is too poor).
    """
    out = _krawczyk(A, lam0, np.asarray(x0, dtype=complex))
    if out is None:
        raise EnclosureError(f"the eigenpair near {lam0:.6g} could not be certified simple at {ctx.prec} bits")
    return out


# ---------------------------------------------------------------------------
# the Lyapunov coefficients in balls
# ---------------------------------------------------------------------------
@dataclass(frozen=True)
class BallLyapunov:
    """Ball enclosures at a Hopf point (module docstring for the normalisation).

    Attributes
    ----------
    l1, omega : arb
        First Lyapunov coefficient ``Re(c1)/omega`` and the frequency.
    lam : acb
        The critical eigenvalue (its real part encloses the distance to the axis).
    l2 : arb or None
        Second Lyapunov coefficient ``Re(c2)/omega`` when asked for.
    prec : int
        Working precision (bits) of the successful attempt.
    """

    l1: arb
    omega: arb
    lam: acb
    l2: arb | None
    prec: int

    def bounds(self, name: str = "l1") -> tuple[float, float]:
        """Outward-rounded ``[lo, hi]`` of ``l1``, ``l2`` or ``omega``."""
        val = getattr(self, name)
        if val is None:
            raise ValueError(f"{name} was not computed")
        return ball_bounds(val)


def _mat(rows) -> acb_mat:
    return acb_mat([[acb(x) if not isinstance(x, acb) else x for x in row] for row in rows])


def _solve(M: acb_mat, b: Sequence[acb]) -> list[acb]:
    try:
        X = M.solve(_col(b))
    except ZeroDivisionError:
        raise EnclosureError(f"a normal-form solve is singular at {ctx.prec} bits") from None
    return [X[i, 0] for i in range(M.nrows())]


def _shift(A: acb_mat, z: acb) -> acb_mat:
    """``z I - A``."""
    n = A.nrows()
    return acb_mat([[(z if i == j else 0) - A[i, j] for j in range(n)] for i in range(n)])


def _critical_pair(A: acb_mat, lam0: complex | None):
    """Double eigen-decomposition of mid(A): the eigenvalue nearest the positive imaginary axis."""
    n = A.nrows()
    Am = np.array([[complex(A[i, j].mid()) for j in range(n)] for i in range(n)])
    lam, Vec = np.linalg.eig(Am)
    if lam0 is None:
        cand = [i for i in range(n) if lam[i].imag > 0]
        if not cand:
            raise EnclosureError(f"no eigenvalue with positive imaginary part; eigenvalues {lam.tolist()}")
        j = min(cand, key=lambda i: abs(lam[i].real) / abs(lam[i]))
    else:
        j = int(np.argmin(np.abs(lam - lam0)))
    lw, W = np.linalg.eig(Am.T)
    jw = int(np.argmin(np.abs(lw - lam[j])))
    return lam[j], Vec[:, j], W[:, jw]


def _first(A: acb_mat, tensors, lam: acb, q: list[acb], pbar: list[acb]) -> dict:
    n = A.nrows()
    omega = lam.imag
    iw = acb(0, omega)
    B, C = tensors[0], tensors[1]
    qb = [c.conjugate() for c in q]
    h20 = _solve(_shift(A, 2 * iw), B(q, q))
    h11 = [-c for c in _solve(A, B(q, qb))]
    F21 = [a + b + 2 * c for a, b, c in zip(C(q, q, qb), B(qb, h20), B(q, h11))]
    c1 = sum((pbar[i] * F21[i] for i in range(n)), acb(0)) / 2
    return dict(omega=omega, iw=iw, qb=qb, h20=h20, h11=h11, F21=F21, c1=c1, l1=c1.real / omega)


def _second(A: acb_mat, tensors, q, pbar, f: dict) -> arb:
    """c2 = <p, G32>/12 over the 15 terms of G32 (Kuznetsov 1999), as in :mod:`lyapunov`."""
    n = A.nrows()
    B, C, D, E = tensors[:4]
    iw, qb, c1, h20, h11 = f["iw"], f["qb"], f["c1"], f["h20"], f["h11"]
    add = lambda *vs: [sum(c, acb(0)) for c in zip(*vs)]
    mul = lambda a, v: [a * c for c in v]
    conj = lambda v: [c.conjugate() for c in v]
    h30 = _solve(_shift(A, 3 * iw), add(C(q, q, q), mul(3, B(q, h20))))
    # bordered solve (i w - A) h21 = F21 - 2 c1 q, <p, h21> = 0
    M = acb_mat(n + 1, n + 1)
    S = _shift(A, iw)
    for i in range(n):
        for j in range(n):
            M[i, j] = S[i, j]
        M[i, n] = q[i]
        M[n, i] = pbar[i]
    h21 = _solve(M, add(f["F21"], mul(-2 * c1, q)) + [acb(0)])[:n]
    h20b, h21b = conj(h20), conj(h21)
    h31 = _solve(_shift(A, 2 * iw), add(
        D(q, q, q, qb), mul(3, C(q, q, h11)), mul(3, C(q, qb, h20)), mul(3, B(h20, h11)),
        B(qb, h30), mul(3, B(q, h21)), mul(-6 * c1, h20)))
    h22 = [-c for c in _solve(A, add(
        D(q, q, qb, qb), mul(4, C(q, qb, h11)), C(qb, qb, h20), C(q, q, h20b), mul(2, B(h11, h11)),
        mul(2, B(q, h21b)), mul(2, B(qb, h21)), B(h20b, h20), mul(-4 * (c1 + c1.conjugate()), h11)))]
    G32 = add(E(q, q, q, qb, qb), D(q, q, q, h20b), mul(3, D(q, qb, qb, h20)), mul(6, D(q, q, qb, h11)),
              C(qb, qb, h30), mul(3, C(q, q, h21b)), mul(6, C(q, qb, h21)), mul(3, C(q, h20b, h20)),
              mul(6, C(q, h11, h11)), mul(6, C(qb, h20, h11)), mul(2, B(qb, h31)), mul(3, B(q, h22)),
              B(h20b, h30), mul(3, B(h21b, h20)), mul(6, B(h11, h21)))
    c2 = sum((pbar[i] * G32[i] for i in range(n)), acb(0)) / 12
    return c2.real / f["omega"]


def _attempt(A: acb_mat, tensors, second: bool, lam0: complex | None) -> BallLyapunov:
    n = A.nrows()
    lam_a, x_a, w_a = _critical_pair(A, lam0)
    lam, x = enclose_eigenpair(A, lam_a, x_a)
    _lw, w = enclose_eigenpair(A.transpose(), lam_a, w_a)
    if not lam.imag > 0:
        raise EnclosureError(f"the critical eigenvalue {lam} is not certified off the real axis")
    nq = sum((c.real * c.real + c.imag * c.imag for c in x), arb(0)).sqrt()
    q = [c / nq for c in x]
    wq = sum((w[i] * q[i] for i in range(n)), acb(0))
    pbar = [c / wq for c in w]
    f = _first(A, tensors, lam, q, pbar)
    l2 = _second(A, tensors, q, pbar, f) if second else None
    return BallLyapunov(l1=f["l1"], omega=f["omega"], lam=lam, l2=l2, prec=ctx.prec)


def ball_lyapunov(build: Callable[[], tuple[Sequence[Sequence], Sequence[SparseTensor]]], *, second: bool = False,
                  lam0: complex | None = None, prec: int = DEFAULT_PREC, max_prec: int = MAX_PREC,
                  decide: bool = True) -> BallLyapunov:
    """Enclosures of l1 (and l2) at a Hopf point, raising the precision until certified.

    Parameters
    ----------
    build : callable
        ``build() -> (A, tensors)`` evaluated at the current ``flint.ctx.prec``:
        the Jacobian as rows of balls and ``[B, C]`` (``[B, C, D, E]`` for l2)
        as :class:`SparseTensor`.
    second : bool
        Also enclose l2.
    lam0 : complex, optional
        Approximate critical eigenvalue; default: the eigenvalue of mid(A) with
        positive imaginary part nearest the imaginary axis (relative to its modulus).
    prec, max_prec : int
        First and last working precision (bits); the precision doubles in between.
    decide : bool
        Also raise the precision while the enclosure of l1 contains 0 (stops at
        ``max_prec``; an l1 that is exactly 0 stays undecided).

    Raises
    ------
    EnclosureError
        When no step can be certified even at ``max_prec`` bits.
    """
    last: Exception | None = None
    best: BallLyapunov | None = None
    p = prec
    while p <= max_prec:
        with ctx.workprec(p):
            try:
                A, tensors = build()
                best = _attempt(_mat(A), tensors, second, lam0)
            except EnclosureError as exc:
                last = exc
        if best is not None and not (decide and best.l1.contains(0)):
            return best
        p *= 2
    if best is not None:
        return best
    raise EnclosureError(f"no certified enclosure up to {max_prec} bits: {last}")
