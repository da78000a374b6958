"""The exact flow of an affine field, for the engine's stuck and held phases.

:func:`affine_rest_kernel` has the stepper signature of :mod:`granfric.simulation.engine.signatures`
(:data:`affine_step` is its array form).
For a field ``f(y) = A y + b`` with a constant Jacobian ``A`` the flow over a
step ``h`` is

.. math::

    y(h) = y_0 + h\\,\\varphi_1(hA)\\, f(y_0), \\qquad \\varphi_1(z) = \\frac{e^z - 1}{z},

and ``h phi1(hA) f(y0)`` is the top of the last column of the exponential of
the augmented ``(n + 1) x (n + 1)`` matrix ``B = [[hA, h f(y0)], [0, 0]]``
(the top ``c(t)`` of the last column of ``e^(tB/h)`` solves
``c' = A c + f(y0)``, ``c(0) = 0``, so ``c(h) = int_0^h e^((h - t)A) dt f(y0)``).

The state's components have their own units (the spring stretch and a
dilatancy differ by orders of magnitude), so ``B`` is first balanced: ``B~ = D^-1 B D`` with
``D`` diagonal, of powers of two (the similarity is exact in floating point),
that brings each row's and column's off-diagonal 1-norms together (Parlett &
Reinsch, "Balancing a matrix for calculation of eigenvalues and
eigenvectors", Numer. Math. 13, 293 (1969), the scaling step of LAPACK's
``dgebal`` without its permutations); ``e^B = D e^B~ D^-1``, and the last row
of ``B`` being 0 its scale stays 1.  The exponential of ``B~`` is computed by
scaling and squaring with the diagonal Padé approximant of degree 13 (Higham,
"The scaling and squaring method for the matrix exponential revisited", SIAM
J. Matrix Anal. Appl. 26, 1179 (2005), Algorithm 2.3): the matrix is divided
by ``2**s``, the least power of two that brings its 1-norm to at most
:data:`THETA_13`, ``r13 = (V - U)^-1 (V + U)`` with the even part ``V`` and
the odd part ``U`` of the numerator (coefficients :data:`PADE_13`, evaluated
in the paper's scheme with the powers ``B^2``, ``B^4``, ``B^6``), solved by
LU with partial pivoting, and squared ``s`` times.  The result is the flow
to rounding errors (Higham's bound on the approximant's backward error at
``THETA_13`` is the unit roundoff), so the step returns the error norm 0 and
the driver accepts every step (growing it by its largest factor).

The Jacobian is evaluated at ``y0``: the step is exact only where it does not
depend on the state (:attr:`~granfric.simulation.engine.field_code.CompiledField.rest_affine`).

Repeated steps: the increment is linear in ``f(y0)``, ``h phi1(hA) f(y0)``,
and the flow matrix ``h phi1(hA)`` depends on ``h`` and ``A`` only.  A step
of the same ``h`` and Jacobian as the step before it (a fixed-step run's
stuck phase: every step) computes that matrix once, column by column, each
column the exponential above with the unit vector for ``f(y0)``, and keeps it
in the scratch array keyed by ``h`` and ``A`` (compared exactly); every later
step of that key is ``y1 = y0 + h phi1(hA) f(y0)``, a matrix-vector product.
A step of a new key (the growing steps of an adaptive run) is the single
exponential of ``B``, as before, and costs no more.  The scratch array must
then be the stepper's own between its calls (the hybrid driver gives the
stepper at rest a scratch array of its own); a new one (zeros) has no cache.
The stepper also keeps the drive velocity of the cached matrix: for a field
whose Jacobian is a function of the parameters and ``V`` alone (the only
fields it takes), a step of the cached ``h`` and ``V`` needs no Jacobian
evaluation.

A fixed-step phase at rest can go on from the cached matrix without the stepper: :func:`cached_flow_row`
finds it (for the step and drive velocity asked), and a model's generated ``rest_run_ptr``
(:data:`REST_RUN_SIG`, :mod:`~granfric.simulation.engine.field_code`) takes the steps
``y1 = y0 + Phi f(y0)`` of that matrix in one loop, its field and release function written in: the
same arithmetic as this stepper's cached steps, to the bit.

The scratch array needs :func:`work_shape` ``(11 n + 11, max(n + 1, 4))``: seven
``(n + 1) x (n + 1)`` matrices one below the other (the balanced and scaled
``B``, ``B^2``, ``B^4``, ``B^6``, two temporaries and ``U``), then the pivots,
a column of the linear solve and the diagonal of ``D``; then the cache
(:func:`cache_rows`).
"""
from __future__ import annotations

import math

import numpy as np
from numba import carray, njit, types

# linalg's functions are inlined into this module's kernels (numba's disk cache keys them by this file)
from granfric.simulation.engine.linalg import lu_factor, lu_solve
from granfric.simulation.engine.pointers import row_ptr
from granfric.simulation.engine.signatures import C_FIELD, C_JAC, C_LU, DPTR, STEP_SIG, ArrayStepper, on_first_use

__all__ = ["MATRICES", "N_RUN_STATS", "PADE_13", "REST_RUN", "REST_RUN_SIG", "RUN_PENDING", "RUN_SMAX",
           "RUN_SMIN", "RUN_T", "RUN_VMAX", "RUN_VMIN", "THETA_13", "affine_rest_kernel", "affine_step",
           "cache_rows", "cached_flow_row", "work_shape"]

#: ``rest_run(y, f, par, V, phi, ld, dt, t_stop, tb, k_max, check, lo, hi, y1, f1, stats) -> k``: fixed steps
#: ``dt`` of the flow matrix ``phi`` (rows of ``ld``) from ``(y, f)`` at time ``stats[RUN_T]``, each committed to
#: ``y``, ``f`` while it raises nothing (its end time before ``t_stop``, its state and field finite, inside
#: ``[lo, hi]``, and where ``check`` the release function not positive there), at most ``k_max`` of them and
#: none that would reach ``tb`` after it; returns the number committed ``k``, with ``stats``: the time reached,
#: 1 when it stopped at a step that raises something (left in ``y1``, ``f1``, not committed), else 0, and the
#: range of ``s`` and of ``v`` over the committed states (``RUN_*``).  ``k_max = 0``: 0 at once (a loop that
#: takes the steps says so; :func:`~granfric.simulation.engine.hybrid.no_rest_run` returns -1)
REST_RUN_SIG = types.int64(DPTR, DPTR, DPTR, types.float64, DPTR, types.int64, types.float64, types.float64,
                           types.float64, types.int64, types.boolean, DPTR, DPTR, DPTR, DPTR, DPTR)
REST_RUN = types.FunctionType(REST_RUN_SIG)
#: entries of ``rest_run``'s ``stats``
RUN_T, RUN_PENDING, RUN_SMIN, RUN_SMAX, RUN_VMIN, RUN_VMAX = range(6)
N_RUN_STATS = 6

#: the coefficients b_0 ... b_13 of the numerator p13(x) = sum_j b_j x^j of the [13/13] Padé approximant of
#: e^x (the denominator is p13(-x)), scaled to b_13 = 1: b_j = (26 - j)! / (j! (13 - j)!) (Higham 2005, Sec. 2
#: and the coefficients of its m = 13 evaluation; each an integer that is a double exactly)
PADE_13 = np.array([64764752532480000.0, 32382376266240000.0, 7771770303897600.0, 1187353796428800.0,
                    129060195264000.0, 10559470521600.0, 670442572800.0, 33522128640.0, 1323241920.0,
                    40840800.0, 960960.0, 16380.0, 182.0, 1.0])
#: the largest 1-norm at which r13 approximates the exponential to the unit roundoff in double precision
#: (Higham 2005, theta_13 of Algorithm 2.3)
THETA_13 = 5.371920351148152
#: (n + 1) x (n + 1) matrices in the scratch array, and the vectors after them
MATRICES = 7
VECTORS = 3
_B, _B2, _B4, _B6, _T, _P, _U = range(MATRICES)
_PIV, _COL, _D = range(VECTORS)
#: a balancing sweep that shrinks a row and column pair's norms by less than this factor does not rescale it
#: (Parlett & Reinsch; LAPACK dgebal), and the sweeps stop after BALANCE_SWEEPS
BALANCE_GAIN, BALANCE_SWEEPS = 0.95, 64


#: the cache after them: a head row (validity, cached step, pending step), then n rows each of the Jacobian at
#: the step, the cached Jacobian, the pending one and the flow matrix; a valid cache has CACHE_VALID in the head
_HEAD, _JAC, _KEY, _PENDING, _PHI = range(5)
_VALID, _H_CACHED, _H_PENDING, _V_CACHED = range(4)
CACHE_VALID = 1.0 + 2.0 ** -20


def work_shape(n: int) -> tuple[int, int]:
    """The shape of the scratch array :func:`affine_step` needs for a state of dimension ``n``:
    ``(11 n + 11, max(n + 1, 4))`` (the cache's head row holds 4 numbers)."""
    return (cache_rows(n)[_PHI] + n, max(n + 1, 4))


@njit(cache=True, error_model="numpy", inline="always")
def cache_rows(n):
    """The first rows of the cache's parts in the scratch array (head, Jacobian, key, pending, flow matrix)."""
    head = MATRICES * (n + 1) + VECTORS
    return head, head + 1, head + 1 + n, head + 1 + 2 * n, head + 1 + 3 * n


@njit(cache=True, error_model="numpy")
def _balance(a, d, m):
    """Balance the leading ``m x m`` block of ``a`` in place, ``a <- D^-1 a D``, ``D = diag(d)`` of powers of two
    (Parlett & Reinsch, the module docstring); a row or column that is 0 off the diagonal keeps its scale 1."""
    for i in range(m):
        d[i] = 1.0
    for _ in range(BALANCE_SWEEPS):
        done = True
        for i in range(m):
            c = 0.0
            r = 0.0
            for j in range(m):
                if j != i:
                    c += abs(a[j, i])
                    r += abs(a[i, j])
            if c == 0.0 or r == 0.0:
                continue
            total = c + r
            f = 1.0
            while c < 0.5 * r:
                f *= 2.0
                c *= 4.0
            while c > 2.0 * r:
                f *= 0.5
                c *= 0.25
            if (c + r) / f < BALANCE_GAIN * total:
                done = False
                d[i] *= f
                for j in range(m):
                    a[i, j] /= f
                    a[j, i] *= f
        if done:
            return


@njit(cache=True, error_model="numpy")
def _matmul(a, b, c, m):
    """``c = a b`` for the leading ``m x m`` blocks (``c`` distinct from ``a`` and ``b``)."""
    for i in range(m):
        for j in range(m):
            c[i, j] = 0.0
        for k in range(m):
            aik = a[i, k]
            if aik != 0.0:
                for j in range(m):
                    c[i, j] += aik * b[k, j]


@njit(cache=True, error_model="numpy")
def _combine(out, x6, x4, x2, c6, c4, c2, c0, m):
    """``out += c6 x6 + c4 x4 + c2 x2 + c0 I`` for the leading ``m x m`` blocks."""
    for i in range(m):
        for j in range(m):
            out[i, j] += c6 * x6[i, j] + c4 * x4[i, j] + c2 * x2[i, j]
        out[i, i] += c0


@njit(cache=True, error_model="numpy")
def _polynomial(B6, B4, B2, c, top, out, tmp, m):
    """``out = B6 (c[top] B6 + c[top-2] B4 + c[top-4] B2) + c[top-6] B6 + c[top-8] B4 + c[top-10] B2 + c[top-12] I``."""
    for i in range(m):
        for j in range(m):
            tmp[i, j] = c[top] * B6[i, j] + c[top - 2] * B4[i, j] + c[top - 4] * B2[i, j]
    _matmul(B6, tmp, out, m)
    _combine(out, B6, B4, B2, c[top - 6], c[top - 8], c[top - 10], c[top - 12], m)


@njit(cache=True, error_model="numpy")
def _expm_in_place(work, m):
    """The exponential of the ``m x m`` matrix in the first block of ``work``, by scaling and squaring (module
    docstring); returns the block of ``work`` that holds it (the first or the second)."""
    B = work[_B * m:(_B + 1) * m]
    B2 = work[_B2 * m:(_B2 + 1) * m]
    B4 = work[_B4 * m:(_B4 + 1) * m]
    B6 = work[_B6 * m:(_B6 + 1) * m]
    T = work[_T * m:(_T + 1) * m]
    P = work[_P * m:(_P + 1) * m]
    U = work[_U * m:(_U + 1) * m]
    piv = work[MATRICES * m + _PIV]
    col = work[MATRICES * m + _COL]
    norm = 0.0
    for j in range(m):
        acc = 0.0
        for i in range(m):
            acc += abs(B[i, j])
        norm = max(norm, acc)
    s = 0
    if norm > THETA_13:
        s = int(math.ceil(math.log2(norm / THETA_13)))
        scale = 2.0 ** (-s)
        for i in range(m):
            for j in range(m):
                B[i, j] *= scale
    _matmul(B, B, B2, m)
    _matmul(B2, B2, B4, m)
    _matmul(B4, B2, B6, m)
    c = PADE_13
    # the degrees are int64 values, not literals: numba compiles a call of a literal argument once per value
    _polynomial(B6, B4, B2, c, np.int64(13), P, T, m)     # the odd part divided by B
    _matmul(B, P, U, m)
    _polynomial(B6, B4, B2, c, np.int64(12), P, T, m)     # the even part V
    for i in range(m):
        for j in range(m):
            T[i, j] = P[i, j] - U[i, j]             # the denominator V - U
            B[i, j] = P[i, j] + U[i, j]             # the numerator V + U
    lu_factor(T, piv, m)
    for j in range(m):
        for i in range(m):
            col[i] = B[i, j]
        lu_solve(T, piv, col, m)
        for i in range(m):
            B[i, j] = col[i]
    X, Y = B, B2
    for _ in range(s):
        _matmul(X, X, Y, m)
        X, Y = Y, X
    return X


@njit(cache=True, error_model="numpy")
def _flow_increment(work, A, c, h, n, out):
    """``out = h phi1(hA) c``: the top of the last column of ``e^B``, ``B = [[hA, h c], [0, 0]]`` balanced (module
    docstring), built in the first block of ``work``; False when ``B`` is not finite."""
    m = n + 1
    B = work[:m]
    for i in range(n):
        for j in range(n):
            B[i, j] = A[i, j] * h
        B[i, n] = h * c[i]
    for j in range(m):
        B[n, j] = 0.0
    for i in range(n):
        for j in range(m):
            if not math.isfinite(B[i, j]):
                return False
    d = work[MATRICES * m + _D]
    _balance(B, d, m)
    X = _expm_in_place(work, m)
    for i in range(n):
        out[i] = d[i] * X[i, n]
    return True


@njit(cache=True, error_model="numpy", inline="always")
def _same_key(work, row, h_key, h, n):
    """Whether the stored step ``h_key`` is ``h`` and the matrix at ``work[row:row + n]`` the Jacobian's."""
    if h_key != h:
        return False
    a = cache_rows(n)[_JAC]
    for i in range(n):
        for j in range(n):
            if work[row + i, j] != work[a + i, j]:
                return False
    return True


@njit(cache=True, error_model="numpy")
def _build_flow_matrix(work, h, n):
    """The flow matrix ``h phi1(hA)`` column by column (:func:`_flow_increment` of each unit vector), into the
    cache, keyed by ``h`` and the Jacobian (module docstring); False when it is not finite."""
    r = cache_rows(n)
    A, Phi = work[r[_JAC]:r[_JAC] + n], work[r[_PHI]:r[_PHI] + n]
    e, col = np.zeros(n), np.empty(n)
    for j in range(n):
        e[j] = 1.0
        if not _flow_increment(work, A, e, h, n, col):
            return False
        e[j] = 0.0
        for i in range(n):
            Phi[i, j] = col[i]
    for i in range(n):
        for j in range(n):
            work[r[_KEY] + i, j] = A[i, j]
    work[r[_HEAD], _H_CACHED] = h
    work[r[_HEAD], _VALID] = CACHE_VALID
    return True


@njit(cache=True, error_model="numpy", inline="always")
def cached_flow_row(wp, ldw, n, h, V):
    """The first row of the cached flow matrix in the scratch array at ``wp`` (rows of ``ldw``) when the
    cache holds the matrix of step ``h`` and drive velocity ``V`` (the one :func:`affine_rest_kernel` would
    take), else -1."""
    r = cache_rows(n)
    head = r[_HEAD] * ldw
    if wp[head + _VALID] == CACHE_VALID and wp[head + _H_CACHED] == h and wp[head + _V_CACHED] == V:
        return r[_PHI]
    return -1


@njit(cache=True, error_model="numpy", inline="always")
def _cached_flow(work, r, f0, y0, y1, n):
    """``y1 = y0 + Phi f0`` with the cached flow matrix ``Phi``."""
    Phi = work[r[_PHI]:r[_PHI] + n]
    for i in range(n):
        acc = 0.0
        for j in range(n):
            acc += Phi[i, j] * f0[j]
        y1[i] = y0[i] + acc


@on_first_use(STEP_SIG)
@njit(cache=True, error_model="numpy")
def affine_rest_kernel(field, jacobian, n, nb, y0p, f0p, par, V, h, rtol, atol, y1p, f1p, workp, ldw, counts):
    """The exact flow over ``h`` from ``y0`` (field value ``f0``) of a field whose Jacobian is constant and a
    function of ``par`` and ``V`` alone (the field at rest of a model whose field at rest is affine, ``par`` the
    same for the scratch array's whole life: the hybrid driver's stepper at rest, whose scratch array is the
    run's own); the error norm 0.

    A step of the cached step ``h`` and drive velocity ``V`` takes the cached flow matrix without evaluating
    the Jacobian (the flow matrix depends on ``h`` and the Jacobian alone, and the Jacobian on ``V``); another
    step evaluates the Jacobian, reuses the flow matrix where the step and the Jacobian repeat, and keys the
    cache by ``V`` (module docstring, "Repeated steps").  The scratch array needs :func:`work_shape`.
    """
    y0, f0, y1, f1 = carray(y0p, n), carray(f0p, n), carray(y1p, n), carray(f1p, n)
    m = n + 1
    r = cache_rows(n)
    work = carray(workp, (r[_PHI] + n, ldw))
    head = work[r[_HEAD]]
    if head[_VALID] == CACHE_VALID and head[_H_CACHED] == h and head[_V_CACHED] == V:
        _cached_flow(work, r, f0, y0, y1, n)
        field(y1p, par, V, f1p)
        counts[C_FIELD] += 1
        return 0.0
    jacobian(y0p, par, V, row_ptr(work, r[_JAC]), ldw)
    counts[C_JAC] += 1
    cached = head[_VALID] == CACHE_VALID and _same_key(work, r[_KEY], head[_H_CACHED], h, n)
    if not cached and _same_key(work, r[_PENDING], head[_H_PENDING], h, n):
        counts[C_LU] += n
        cached = _build_flow_matrix(work, h, n)
    if cached:
        head[_V_CACHED] = V
        _cached_flow(work, r, f0, y0, y1, n)
    else:
        counts[C_LU] += 1
        dy = work[MATRICES * m + _COL]
        if not _flow_increment(work, work[r[_JAC]:r[_JAC] + n], f0, h, n, dy):
            for k in range(n):
                y1[k] = np.nan
                f1[k] = np.nan
            return np.nan
        for i in range(n):
            y1[i] = y0[i] + dy[i]
        for i in range(n):
            for j in range(n):
                work[r[_PENDING] + i, j] = work[r[_JAC] + i, j]
        head[_H_PENDING] = h
    field(y1p, par, V, f1p)
    counts[C_FIELD] += 1
    return 0.0


#: the array form of :func:`affine_rest_kernel`, called from Python
affine_step = ArrayStepper(affine_rest_kernel)
