"""One step of the 3-stage Radau IIA method of order 5 (stage order 3), any field of any dimension.

:func:`radau5_kernel` has the stepper signature of :mod:`granfric.simulation.engine.signatures`
(:data:`radau5_step` is its array form).
It follows Hairer & Wanner, *Solving Ordinary Differential Equations II*,
2nd ed., Sec. IV.8 (the code ``radau5.f``), each step on its own but for a
cache of the previous one in the scratch array ("Repeated steps"):

Collocation system
    The stage increments ``Z_i = Y_i - y0`` solve ``Z = h (A x I) F(Z)``
    (``A`` of :data:`RADAU_A`, Hairer & Wanner Sec. IV.5, Table 5.6), and, the method
    being stiffly accurate, ``y1 = y0 + Z_3``.
Simplified Newton iterations
    With ``J = f'(y0)`` (or the previous step's, "Repeated steps") and the transformation
    ``W = (T^-1 x I) Z`` that takes ``A^-1`` to
    ``diag(gamma, [[alpha, -beta], [beta, alpha]])`` (:data:`RADAU_T`,
    computed from ``A``), each iteration solves one real ``n x n`` system
    ``(gamma/h - J) dW_1 = r_1`` and the complex one
    ``((alpha + i beta)/h - J) (dW_2 + i dW_3) = r_2 + i r_3``, the latter as the
    real ``2n x 2n`` system ``[[alpha/h - J, -beta/h], [beta/h, alpha/h - J]]``
    for an augmented state (its blocks), and in complex arithmetic, ``n x n``,
    for a plain one (pivoting by ``|Re| + |Im|``, as LAPACK's ``zgetrf``: a
    quarter of the real form's operations; measured, 3 entries with the sizes
    known to the compiler, 83 ns a factorisation against 130 ns); both are
    factorised once per step (LU with partial pivoting; the back substitutions
    of a plain state multiply by the pivots' reciprocals).  The
    starting guess is the collocation polynomial of the cached step where there
    is one, else ``Z = 0``, whose first iteration needs no field evaluation
    (every stage is ``f0``).
Convergence test
    As scipy's ``Radau`` (which follows ``radau5.f``): with the norm of ``dW``
    scaled by ``atol_i + rtol |y0_i|`` and the rate ``theta`` of two successive
    norms, the iteration has converged once ``theta/(1 - theta) |dW| <
    kappa`` (:func:`newton_tolerance`), or once the update itself is below
    ``kappa`` (at the level of rounding errors the rate is noise and may
    exceed 1); it fails when ``theta >= 1``, when the
    predicted norm after the remaining iterations still exceeds ``kappa``, when
    a norm is not finite (a stage outside the field's domain), or after
    :data:`NEWTON_MAXITER` iterations.  At least two iterations are made (a
    rate is needed) unless the first update is 0.  A failed iteration returns
    :data:`FAILED_ERROR` as the error norm and ``y1 = y0``, so the driver
    rejects the step and shrinks it (by ``max(0.2, 0.9 FAILED_ERROR^(-1/4))``
    = 0.2); it is never accepted.  (The driver's event and sample sub-steps
    ignore the error norm; they are no longer than an accepted step from the
    same state, whose iteration converged.)
Error estimate
    Hairer's embedded estimate (Sec. IV.8; ``radau5.f``'s ``ESTRAD``),
    ``err = (gamma/h - J)^-1 [f0 + (1/h) sum_i d_i Z_i]`` with ``d`` of
    :data:`RADAU_D` (``= (I - h gamma0 J)^-1 [h gamma0 f0 + sum_i e_i Z_i]``,
    ``gamma0 = 1/gamma``, ``e = gamma0 d``), of order 3: the step-size
    controller's exponent is ``-1/4`` (:data:`ERROR_ORDER` = 3).  When its
    norm exceeds 1 the filtered estimate
    ``(gamma/h - J)^-1 [f(y0 + err) + (1/h) sum_i d_i Z_i]`` is used instead
    (one more field evaluation).  ``radau5.f`` filters only at the first step
    and after a rejection; a stateless step cannot know either, so it filters
    at every step whose first estimate exceeds 1, which is the estimate
    ``radau5.f`` would use on the retry.  The norm is the RMS, each component
    scaled by ``atol_i + rtol max(|y0_i|, |y1_i|)``.

The tolerances are used as given (as scipy's ``Radau`` does); ``radau5.f``
maps them to ``0.1 rtol^(2/3)`` before use, which this step does not.

Repeated steps
    As ``radau5.f`` does, a step keeps its Jacobian, its factorisations and its
    collocation polynomial for the next: the scratch array must then be the
    stepper's own between its calls (the hybrid driver's is, per phase; a new
    one, zeros, has no cache).  It serves plain states only: a step of an augmented state
    (:func:`radau5_block_kernel`) evaluates ``J`` at ``y0`` and starts from
    ``Z = 0`` every time, as a step without a cache.  (Measured with the cache, on
    ``tests/fitting/test_profile.py``'s profile of ``Dc`` on a too short record:
    its sensitivity runs at ``b = 1e4``, ``Dc = 5.6e7`` um take ``max_steps`` = 1e7
    steps by ``t = 50.4-50.6`` s, also with the Jacobian evaluated at every step
    and with ``Z = 0`` after an accepted step; without the cache they end in 0.6 s.)
    The cache holds the *anchor*, the state (and field value) of the last step of the main sequence, its end ``y1`` (and
    ``f1``), the drive velocity ``V``, whether ``J`` is the Jacobian at the
    anchor, the last Newton rate ``theta`` of that step, its error norm, its
    step and stage increments.  A step of another ``V`` or from another state
    evaluates ``J`` at ``y0`` and becomes the anchor.  A step from the end of
    the anchor's step (the next step after an accepted one) keeps ``J`` when
    that step's ``theta <= THET = 0.001`` (``radau5.f``'s rule; the iteration
    converges with the older ``J``, or fails and the step is rejected) and
    becomes the anchor.  A step from the anchor again after a rejection (its
    error above 1) keeps ``J`` if it is the Jacobian at the anchor, else
    evaluates it (``radau5.f``'s ``CALJAC``).  A step from the anchor of an
    accepted step is one of the driver's event or sample sub-steps: it takes
    the anchor's ``J`` and leaves the cache as it is, so the main sequence goes
    on from it.  States are compared entry by entry, exactly, and with their
    field values (a cache of another field or parameters does not match).  The
    factorisations are kept when ``J`` is and ``h`` equals theirs exactly (the
    step size control of the driver, not the step, decides ``h``).  The Newton
    start: for a retry from the anchor, the rejected step's collocation polynomial
    ``u`` (``u(0) = 0``, ``u(c_i h_a) = Z_i``) at ``c_i h``; from its end
    ``u(h_a + c_i h) - u(h_a)`` (``radau5.f``'s extrapolation); for a sub-step
    from the anchor of an accepted step, and where the field is not finite at
    the predicted start, ``Z = 0``.  A sub-step is not started from its accepted
    step's polynomial: inside that step ``u`` is the sub-step's solution to
    within rounding, so the first Newton updates are rounding noise, their ratio
    ``theta`` is near 1 and the convergence test fails them whenever that noise
    exceeds ``kappa`` (an augmented state at ``rtol = 1e-10``, its sensitivities'
    scales ``atol_i + rtol |y0_i|`` small: measured on the fitting's velocity step,
    ``tests/fitting/test_jacobian.py``, theta 0.7-5 at every length from the
    step's own down to 1/4096 of a sample's sub-step, where ``Z = 0`` converges,
    theta 1e-10..2e-4; the driver's halving of the sub-step then fails in every
    piece and the sample keeps the step's start).

The scratch array needs :func:`work_shape` ``(32 + 4n, 3n)``, within the
driver's allocation (its first rows hold the stage vectors and the cache, and
from :data:`MATRIX_ROW` on the Jacobian, the real matrix and the complex one:
``2n x 2n`` in its real form, or of a plain state ``n x n``, its real and
imaginary parts side by side).  :func:`radau5_kernel_3` is the step of a state of 3 entries
(the driver's pick for it), its stage vectors on its stack and its loops at a
size the compiler knows, to the bit the same arithmetic.

:func:`radau5_block_kernel` is the same step for an augmented state whose
``atol`` carries its structure (:mod:`granfric.simulation.engine.rodas4`,
"Augmented systems"): both Newton matrices are block lower triangular, the
real one ``gamma/h - dF/dY`` as rodas4's and the complex one
``(alpha + i beta)/h - dF/dY`` with the diagonal blocks
``(alpha + i beta)/h - J`` and the real coupling to ``y``, so each is
factorised at the size of ``y`` (``n_y x n_y`` and ``2n_y x 2n_y``, in the
rows of the full ones) and solved by :func:`~granfric.simulation.engine.linalg.block_solve`.
"""
from __future__ import annotations

import math

import numpy as np
from numba import carray, njit, types
from numba.core import cgutils
from numba.extending import intrinsic

# linalg's functions are inlined into this module's kernels (numba's disk cache keys them by this file)
from granfric.simulation.engine.linalg import block_solve, inverse_diagonal, lu_factor, lu_solve_scaled
from granfric.simulation.engine.pointers import offset_ptr, row_ptr, vec_ptr
from granfric.simulation.engine.signatures import C_FIELD, C_JAC, C_LU, STEP_SIG, WORK_ROWS, ArrayStepper, on_first_use

__all__ = ["ERROR_ORDER", "FAILED_ERROR", "MATRIX_ROW", "NEWTON_MAXITER", "ORDER", "RADAU_A", "RADAU_C",
           "RADAU_D", "RADAU_T", "RADAU_TI", "newton_tolerance", "radau5_block_kernel", "radau5_block_step",
           "radau5_kernel", "radau5_kernel_3", "radau5_step", "work_shape"]

#: order of the solution
ORDER = 5
#: order of the error estimate (the step-size controller's exponent is -1/(ERROR_ORDER + 1) = -1/4)
ERROR_ORDER = 3
#: largest number of simplified Newton iterations of one step.  radau5.f allows 7 (scipy's Radau 6), starting
#: from the extrapolated collocation polynomial of the previous step; from Z = 0 the first update is the whole
#: step (some 1e6-1e10 tolerances on the stiff ageing run), and 12 iterations cut the rejected steps there
#: from 4187 (with 7) to 259 in 2000 s at rtol 1e-8
NEWTON_MAXITER = 12
#: the error norm returned when the Newton iteration fails (the driver rejects and shrinks the step by 0.2)
FAILED_ERROR = 1e3

_S6 = math.sqrt(6.0)
#: nodes c_i (Hairer & Wanner, Solving ODEs II, Table IV.5.6)
RADAU_C = np.array([(4.0 - _S6) / 10.0, (4.0 + _S6) / 10.0, 1.0])
#: stage matrix a_ij (Hairer & Wanner, Solving ODEs II, Table IV.5.6); its last row is the weights b_j
RADAU_A = np.array([
    [(88.0 - 7.0 * _S6) / 360.0, (296.0 - 169.0 * _S6) / 1800.0, (-2.0 + 3.0 * _S6) / 225.0],
    [(296.0 + 169.0 * _S6) / 1800.0, (88.0 + 7.0 * _S6) / 360.0, (-2.0 - 3.0 * _S6) / 225.0],
    [(16.0 - _S6) / 36.0, (16.0 + _S6) / 36.0, 1.0 / 9.0],
])
#: weights of the error estimate on the stage increments, in units of 1/h (radau5.f: DD1, DD2, DD3)
RADAU_D = np.array([-(13.0 + 7.0 * _S6) / 3.0, (-13.0 + 7.0 * _S6) / 3.0, -1.0 / 3.0])


def _transformation(a: np.ndarray) -> tuple[np.ndarray, np.ndarray, float, float, float]:
    """``T``, ``T^-1``, ``gamma``, ``alpha``, ``beta``: ``T^-1 A^-1 T = diag(gamma, [[alpha, -beta], [beta, alpha]])``.

    ``gamma`` is the real eigenvalue of ``A^-1``, ``alpha + i beta`` (``beta > 0``) the complex
    one with eigenvector ``t_2 - i t_3``; the columns of ``T`` are ``t_1, t_2, t_3``.
    """
    ainv = np.linalg.inv(a)
    lam, vec = np.linalg.eig(ainv)
    real = int(np.argmin(np.abs(lam.imag)))
    cplx = int(np.argmax(lam.imag))
    t1 = vec[:, real].real / np.max(np.abs(vec[:, real].real))
    v = vec[:, cplx] / vec[2, cplx]
    t = np.column_stack([t1, v.real, -v.imag])
    return t, np.linalg.inv(t), float(lam[real].real), float(lam[cplx].real), float(lam[cplx].imag)


#: the transformation of the Newton systems and the eigenvalues of A^-1 (computed from RADAU_A)
RADAU_T, RADAU_TI, GAMMA, ALPHA, BETA = _transformation(RADAU_A)
_T = RADAU_T
_TI = RADAU_TI
_D = RADAU_D
_C = RADAU_C
#: the Lagrange basis of the collocation polynomial on the nodes 0, c_1, c_2, c_3 (vanishing at 0):
#: l_i(s) = _L[i] s prod_{j != i} (s - c_j)
_L = np.array([1.0 / (c * np.prod([c - d for d in RADAU_C if d != c])) for c in RADAU_C])

#: first row of the matrices in the scratch array: J (n rows), the real matrix (n), the complex one (2n)
MATRIX_ROW = WORK_ROWS
#: rows of the step's own scratch (the scratch array's first rows, or the stack of a sized kernel): stage
#: increments Z, transformed W, stage rates F, right-hand side and dW (each 3n, flattened stage-major), the stage
#: argument, the error vector, a rate, the reciprocals of the Newton norm's scale
_Z, _W, _F, _R, _ARG, _ERR, _TMP, _SC = range(8)
_STEP_ROWS = 8
#: rows of the scratch array after them: the scratch vector of the block solves, the two pivot vectors and the
#: reciprocals of the two factorisations' pivots
_BTMP, _PIV1, _PIV2, _RD1, _RD2 = 8, 9, 10, 11, 12
#: rows of the cache (module docstring, "Repeated steps"): a head of three rows (numbers ``_H_*``), the anchor
#: state and its field value, the end state and its field value, the stage increments of the anchor's step
_HEAD, _YA, _FA, _YB, _FB, _ZP = 13, 16, 17, 18, 19, 20
#: the head's numbers: validity, drive velocity of the cache, whether J is the Jacobian at the anchor, the step of
#: the factorisations (0: none), the last Newton rate of the anchor's step, its error norm, its step (0: no
#: polynomial)
_H_VALID, _H_V, _H_FRESH, _H_LU, _H_THETA, _H_ERR, _H_STEP = range(7)
#: a valid cache has CACHE_VALID in its head (a new scratch array, zeros, has none)
CACHE_VALID = 1.0 + 2.0 ** -20
#: a step whose last Newton rate is at most THET leaves its Jacobian to the next step (radau5.f's THET)
THET = 1e-3


#: rows of the scratch array: WORK_BASE_ROWS + WORK_ROWS_PER_DIM n
WORK_BASE_ROWS, WORK_ROWS_PER_DIM = 32, 4


def work_shape(n: int) -> tuple[int, int]:
    """The shape of the scratch array :func:`radau5_step` needs for a state of dimension ``n``: ``(32 + 4n, 3n)``."""
    return (WORK_BASE_ROWS + WORK_ROWS_PER_DIM * n, 3 * n)


@njit(cache=True, error_model="numpy")
def newton_tolerance(rtol):
    """``kappa``: the Newton iteration has converged below it (radau5.f's FNEWT with its tolerance ``rtol``)."""
    eps = np.finfo(np.float64).eps
    return max(10.0 * eps / rtol, min(0.03, math.sqrt(rtol)))


@njit(cache=True, error_model="numpy", inline="always")
def _stage_rates(field, y0, Z, F, arg, par, V, n):
    """``F_i = f(y0 + Z_i)`` for the three stages (flattened stage-major)."""
    for i in range(3):
        for j in range(n):
            arg[j] = y0[j] + Z[i * n + j]
        field(vec_ptr(arg), par, V, offset_ptr(vec_ptr(F), i * n))


@njit(cache=True, error_model="numpy", inline="always")
def _norm(e, y0, y1, rtol, atol, n):
    """RMS of ``e`` scaled by ``atol_i + rtol max(|y0_i|, |y1_i|)``."""
    acc = 0.0
    for j in range(n):
        acc += (e[j] / (atol[j] + rtol * max(abs(y0[j]), abs(y1[j])))) ** 2
    return math.sqrt(acc / n)


@njit(cache=True, error_model="numpy", inline="always")
def _update(W, Z, dW, n):
    """``W += dW`` and ``Z = (T x I) W``."""
    for k in range(3 * n):
        W[k] += dW[k]
    for j in range(n):
        w1, w2, w3 = W[j], W[n + j], W[2 * n + j]
        Z[j] = _T[0, 0] * w1 + _T[0, 1] * w2 + _T[0, 2] * w3
        Z[n + j] = _T[1, 0] * w1 + _T[1, 1] * w2 + _T[1, 2] * w3
        Z[2 * n + j] = _T[2, 0] * w1 + _T[2, 1] * w2 + _T[2, 2] * w3


@njit(cache=True, error_model="numpy", inline="always")
def _same(a, b, c, d, n):
    """Whether ``a == b`` and ``c == d`` entry by entry (the first ``n``)."""
    for j in range(n):  # noqa: SIM110 (numba compiles loops, not generator expressions)
        if a[j] != b[j] or c[j] != d[j]:
            return False
    return True


@njit(cache=True, error_model="numpy", inline="always")
def _classify(head, y0, f0, V, work, n):
    """Where the step stands in the cache: ``(at_anchor, at_end)``, its state the anchor's or the end's (and the
    cache of this ``V``)."""
    if head[_H_VALID] != CACHE_VALID or head[_H_V] != V:
        return False, False
    if _same(y0, work[_YA], f0, work[_FA], n):
        return True, False
    return False, head[_H_ERR] <= 1.0 and _same(y0, work[_YB], f0, work[_FB], n)


@njit(cache=True, error_model="numpy", inline="always")
def _factorise(Jm, E1, E2, piv1, piv2, rd1, rd2, h, k, nb):
    """The real matrix ``gamma/h - J`` in ``E1``, the complex one in ``E2`` (leading ``k``, ``2k``), factorised,
    the reciprocals of their pivots in ``rd1``, ``rd2``; the complex one of a plain state (``nb = 0``) in complex
    arithmetic (:func:`_complex_factor`)."""
    g, al, be = GAMMA / h, ALPHA / h, BETA / h
    if nb == 0:
        for i in range(k):
            for j in range(k):
                E1[i, j] = -Jm[i, j]
            E1[i, i] += g
        lu_factor(E1, piv1, k)
        inverse_diagonal(E1, rd1, k)
        _complex_factor(Jm, E2, piv2, rd2, al, be, k)
        return
    for i in range(k):
        for j in range(k):
            E1[i, j] = -Jm[i, j]
            E2[i, j] = -Jm[i, j]
            E2[k + i, k + j] = -Jm[i, j]
            E2[i, k + j] = 0.0
            E2[k + i, j] = 0.0
        E1[i, i] += g
        E2[i, i] += al
        E2[k + i, k + i] += al
        E2[i, k + i] = -be
        E2[k + i, i] = be
    lu_factor(E1, piv1, k)
    lu_factor(E2, piv2, 2 * k)
    inverse_diagonal(E1, rd1, k)
    inverse_diagonal(E2, rd2, 2 * k)


@njit(cache=True, error_model="numpy", inline="always")
def _complex_factor(Jm, E, piv, rd, al, be, n):
    """``(al + i be) I - J`` factorised in complex arithmetic (partial pivoting by ``|Re| + |Im|``, as LAPACK's
    ``zgetrf``): real parts in ``E[:, :n]``, imaginary parts in ``E[:, n:2n]``, the pivots' reciprocals in
    ``rd`` (real parts, then imaginary)."""
    for i in range(n):
        for j in range(n):
            E[i, j] = -Jm[i, j]
            E[i, n + j] = 0.0
        E[i, i] += al
        E[i, n + i] = be
    for c in range(n):
        p = c
        big = abs(E[c, c]) + abs(E[c, n + c])
        for i in range(c + 1, n):
            m = abs(E[i, c]) + abs(E[i, n + c])
            if m > big:
                big = m
                p = i
        piv[c] = p
        if p != c:
            for j in range(2 * n):
                E[c, j], E[p, j] = E[p, j], E[c, j]
        dr, di = E[c, c], E[c, n + c]
        d2 = dr * dr + di * di
        qr, qi = dr / d2, -di / d2
        rd[c], rd[n + c] = qr, qi
        for i in range(c + 1, n):
            xr = E[i, c] * qr - E[i, n + c] * qi
            xi = E[i, c] * qi + E[i, n + c] * qr
            E[i, c], E[i, n + c] = xr, xi
            for j in range(c + 1, n):
                E[i, j] -= xr * E[c, j] - xi * E[c, n + j]
                E[i, n + j] -= xr * E[c, n + j] + xi * E[c, j]


@njit(cache=True, error_model="numpy", inline="always")
def _complex_solve(E, piv, rd, b, n):
    """Solve with the factors of :func:`_complex_factor` in place in ``b`` (real parts ``b[:n]``, imaginary parts
    ``b[n:2n]``)."""
    for k in range(n):
        p = int(piv[k])
        if p != k:
            b[k], b[p] = b[p], b[k]
            b[n + k], b[n + p] = b[n + p], b[n + k]
    for i in range(n):
        ur, ui = b[i], b[n + i]
        for j in range(i):
            ur -= E[i, j] * b[j] - E[i, n + j] * b[n + j]
            ui -= E[i, j] * b[n + j] + E[i, n + j] * b[j]
        b[i], b[n + i] = ur, ui
    for i in range(n - 1, -1, -1):
        ur, ui = b[i], b[n + i]
        for j in range(i + 1, n):
            ur -= E[i, j] * b[j] - E[i, n + j] * b[n + j]
            ui -= E[i, j] * b[n + j] + E[i, n + j] * b[j]
        b[i] = ur * rd[i] - ui * rd[n + i]
        b[n + i] = ur * rd[n + i] + ui * rd[i]


@njit(cache=True, error_model="numpy", inline="always")
def _solve(E, piv, rd, Jm, b, btmp, n, nb, m):
    """Solve with the real (``m = 1``) or the complex (``m = 2``) matrix in place in ``b``: for a plain state
    (``nb = 0``) by the reciprocals of the pivots (the complex one in complex arithmetic), else block by block
    (the complex one in its real form)."""
    if nb > 0:
        block_solve(E, piv, Jm, b, btmp, n, nb, m)
    elif m == 1:
        lu_solve_scaled(E, piv, rd, b, n)
    else:
        _complex_solve(E, piv, rd, b, n)


@njit(cache=True, error_model="numpy", inline="always")
def _predict(Z, W, Zp, s0, q, n):
    """``Z_i = u(s0 + c_i q) - u(s0)`` and ``W = (T^-1 x I) Z``, ``u`` the collocation polynomial of the stage
    increments ``Zp`` (``u(0) = 0``, ``u(c_i) = Zp_i``, time in units of its step), ``s0`` 0 or 1."""
    for i in range(3):
        s = s0 + _C[i] * q
        l0 = _L[0] * s * (s - _C[1]) * (s - 1.0)
        l1 = _L[1] * s * (s - _C[0]) * (s - 1.0)
        l2 = _L[2] * s * (s - _C[0]) * (s - _C[1])
        for j in range(n):
            Z[i * n + j] = l0 * Zp[j] + l1 * Zp[n + j] + (l2 - s0) * Zp[2 * n + j]
    for j in range(n):
        z1, z2, z3 = Z[j], Z[n + j], Z[2 * n + j]
        W[j] = _TI[0, 0] * z1 + _TI[0, 1] * z2 + _TI[0, 2] * z3
        W[n + j] = _TI[1, 0] * z1 + _TI[1, 1] * z2 + _TI[1, 2] * z3
        W[2 * n + j] = _TI[2, 0] * z1 + _TI[2, 1] * z2 + _TI[2, 2] * z3


@njit(cache=True, error_model="numpy", inline="always")
def _start(field, y0, f0, par, V, h, head, S, work, retry, at_end, n):
    """The Newton iteration's start in ``Z``, ``W`` and ``F`` (module docstring): the cached polynomial for a
    ``retry`` from the anchor or a step from its end, else ``Z = 0``; the field evaluations it took."""
    Z, W, F = S[_Z], S[_W], S[_F]
    hp = head[_H_STEP]
    if hp > 0.0 and (retry or at_end):
        _predict(Z, W, work[_ZP], 0.0 if retry else 1.0, h / hp, n)
        _stage_rates(field, y0, Z, F, S[_ARG], par, V, n)
        ok = True
        for k in range(3 * n):
            ok = ok and math.isfinite(F[k])
        if ok:
            return 3
    else:
        ok = True
    for k in range(3 * n):
        Z[k] = 0.0
        W[k] = 0.0
    for i in range(3):
        for j in range(n):
            F[i * n + j] = f0[j]
    return 0 if ok else 3


@njit(cache=True, error_model="numpy", inline="always")
def _newton(field, y0, par, V, h, rtol, atol, S, work, Jm, E1, E2, n, nb):
    """Simplified Newton iterations from the start in ``Z``, ``W``, ``F``: ``(converged, rate, field evaluations)``,
    the rate the last iteration observed (0 if none)."""
    n3 = 3 * n
    Z, W, F, R, arg, sc = S[_Z], S[_W], S[_F], S[_R], S[_ARG], S[_SC]
    piv1, piv2, rd1, rd2, btmp = work[_PIV1], work[_PIV2], work[_RD1], work[_RD2], work[_BTMP]
    g, al, be = GAMMA / h, ALPHA / h, BETA / h
    kappa = newton_tolerance(rtol)
    for j in range(n):
        sc[j] = 1.0 / (atol[j] + rtol * abs(y0[j]))
    norm_old = 0.0
    rate = 0.0
    nfield = 0
    for it in range(NEWTON_MAXITER):
        if it > 0:
            _stage_rates(field, y0, Z, F, arg, par, V, n)
            nfield += 3
        # r = (T^-1 x I) F - (Lambda/h) W
        for j in range(n):
            g1 = _TI[0, 0] * F[j] + _TI[0, 1] * F[n + j] + _TI[0, 2] * F[2 * n + j]
            g2 = _TI[1, 0] * F[j] + _TI[1, 1] * F[n + j] + _TI[1, 2] * F[2 * n + j]
            g3 = _TI[2, 0] * F[j] + _TI[2, 1] * F[n + j] + _TI[2, 2] * F[2 * n + j]
            w1, w2, w3 = W[j], W[n + j], W[2 * n + j]
            R[j] = g1 - g * w1
            R[n + j] = g2 - al * w2 + be * w3
            R[2 * n + j] = g3 - be * w2 - al * w3
        _solve(E1, piv1, rd1, Jm, R[0:n], btmp, n, nb, 1)
        _solve(E2, piv2, rd2, Jm, R[n:n3], btmp, n, nb, 2)
        acc = 0.0
        for i in range(3):
            for j in range(n):
                acc += (R[i * n + j] * sc[j]) ** 2
        norm = math.sqrt(acc / n3)
        if not math.isfinite(norm):
            break
        rate = norm / norm_old if it > 0 else 0.0
        # converged (tested first: then the test of failure, which takes a power, would pass); at the level of
        # rounding errors the rate is noise (it may exceed 1): the update itself is below kappa
        if norm == 0.0 or (it > 0 and (norm < kappa or (rate < 1.0 and rate / (1.0 - rate) * norm < kappa))):
            _update(W, Z, R, n)
            return True, rate, nfield
        if it > 0 and (rate >= 1.0 or rate ** (NEWTON_MAXITER - it) / (1.0 - rate) * norm > kappa):
            break
        _update(W, Z, R, n)
        norm_old = norm
    return False, rate, nfield


@njit(cache=True, error_model="numpy", inline="always")
def _estimate(field, y0, f0, y1, par, V, h, rtol, atol, S, work, Jm, E1, n, nb):
    """Hairer's embedded error estimate (module docstring): ``(error norm, field evaluations)``."""
    Z, arg, e, tmp = S[_Z], S[_ARG], S[_ERR], S[_TMP]
    piv1, rd1, btmp = work[_PIV1], work[_RD1], work[_BTMP]
    ih = 1.0 / h
    for j in range(n):
        tmp[j] = ih * (_D[0] * Z[j] + _D[1] * Z[n + j] + _D[2] * Z[2 * n + j])
        e[j] = f0[j] + tmp[j]
    _solve(E1, piv1, rd1, Jm, e, btmp, n, nb, 1)
    err = _norm(e, y0, y1, rtol, atol, n)
    if err <= 1.0:
        return err, 0
    for j in range(n):
        arg[j] = y0[j] + e[j]
    field(vec_ptr(arg), par, V, vec_ptr(e))
    for j in range(n):
        e[j] += tmp[j]
    _solve(E1, piv1, rd1, Jm, e, btmp, n, nb, 1)
    return _norm(e, y0, y1, rtol, atol, n), 1


@njit(cache=True, error_model="numpy", inline="always")
def _remember(head, work, Z, y0, f0, y1, f1, V, h, fresh, converged, rate, err, n):
    """The cache after a step of the main sequence (not a sub-step from the anchor): its state the anchor, its
    end, rate, error and stage increments (none when it failed)."""
    YA, FA, YB, FB, ZP = work[_YA], work[_FA], work[_YB], work[_FB], work[_ZP]
    for j in range(n):
        YA[j] = y0[j]
        FA[j] = f0[j]
        YB[j] = y1[j]
        FB[j] = f1[j]
    for k in range(3 * n):
        ZP[k] = Z[k]
    head[_H_VALID] = CACHE_VALID
    head[_H_V] = V
    head[_H_FRESH] = 1.0 if fresh else 0.0
    head[_H_THETA] = rate if converged else np.inf
    head[_H_ERR] = err
    head[_H_STEP] = h if converged else 0.0


@njit(cache=True, error_model="numpy", inline="always")
def _radau5(field, jacobian, n, y0p, f0p, par, V, h, rtol, atolp, y1p, f1p, workp, ldw, counts, nb, S):
    """:func:`radau5_kernel` (``nb = 0``, the full matrices) and :func:`radau5_block_kernel` (``nb = n_y``), the
    step's own scratch in ``S`` (:data:`_STEP_ROWS` rows of ``3n``)."""
    y0, f0, atol, y1, f1 = carray(y0p, n), carray(f0p, n), carray(atolp, n), carray(y1p, n), carray(f1p, n)
    work = carray(workp, (WORK_BASE_ROWS + WORK_ROWS_PER_DIM * n, ldw))
    head = carray(offset_ptr(workp, _HEAD * ldw), 3 * ldw)
    k = n if nb == 0 else nb
    Jm = work[MATRIX_ROW:MATRIX_ROW + n]
    E1 = work[MATRIX_ROW + n:MATRIX_ROW + n + k]
    E2 = work[MATRIX_ROW + 2 * n:MATRIX_ROW + 2 * n + 2 * k]
    at_anchor, at_end = _classify(head, y0, f0, V, work, n) if nb == 0 else (False, False)
    # a sub-step from the anchor of an accepted step keeps the cache; a retry reuses J if it is the anchor's own
    sub = at_anchor and head[_H_ERR] <= 1.0
    fresh = head[_H_FRESH] == 1.0
    if at_anchor:
        reuse = sub or fresh
    else:
        reuse = at_end and head[_H_THETA] <= THET
        fresh = False
    if not reuse:
        jacobian(y0p, par, V, row_ptr(work, MATRIX_ROW), ldw)
        counts[C_JAC] += 1
        fresh = True
        head[_H_LU] = 0.0
    if head[_H_LU] != h:
        _factorise(Jm, E1, E2, work[_PIV1], work[_PIV2], work[_RD1], work[_RD2], h, k, nb)
        counts[C_LU] += 2
        head[_H_LU] = h
    nfield = _start(field, y0, f0, par, V, h, head, S, work, at_anchor and not sub, at_end, n)
    converged, rate, nf = _newton(field, y0, par, V, h, rtol, atol, S, work, Jm, E1, E2, n, nb)
    nfield += nf
    err = FAILED_ERROR
    if converged:
        Z = S[_Z]
        for j in range(n):
            y1[j] = y0[j] + Z[2 * n + j]
        field(y1p, par, V, f1p)
        err, ne = _estimate(field, y0, f0, y1, par, V, h, rtol, atol, S, work, Jm, E1, n, nb)
        nfield += 1 + ne
    else:
        for j in range(n):
            y1[j] = y0[j]
            f1[j] = f0[j]
    counts[C_FIELD] += nfield
    if not sub:
        _remember(head, work, S[_Z], y0, f0, y1, f1, V, h, fresh, converged, rate, err, n)
    return err


@intrinsic
def _stack(typingctx, rows, cols):
    """A pointer to ``rows x cols`` doubles on the stack of the compiled function (both integer literals)."""
    if not (isinstance(rows, types.IntegerLiteral) and isinstance(cols, types.IntegerLiteral)):
        return None
    size = rows.literal_value * cols.literal_value

    def codegen(context, builder, signature, args):
        return cgutils.alloca_once(builder, context.get_value_type(types.float64), size=size)

    return types.CPointer(types.float64)(rows, cols), codegen


@njit(cache=True, error_model="numpy", inline="always")
def _in_work(field, jacobian, n, y0, f0, par, V, h, rtol, atol, y1, f1, work, ldw, counts, nb):
    """:func:`_radau5` with the step's own scratch in the scratch array's first rows."""
    S = carray(work, (_STEP_ROWS, ldw))
    return _radau5(field, jacobian, n, y0, f0, par, V, h, rtol, atol, y1, f1, work, ldw, counts, nb, S)


@njit(cache=True, error_model="numpy", inline="always")
def _on_stack(field, jacobian, n, n3, y0, f0, par, V, h, rtol, atol, y1, f1, work, ldw, counts):
    """:func:`_radau5` of a plain state of ``n`` entries (a literal, ``n3 = 3n`` another) with the step's own
    scratch on the stack."""
    S = carray(_stack(_STEP_ROWS, n3), (_STEP_ROWS, n3))
    return _radau5(field, jacobian, n, y0, f0, par, V, h, rtol, atol, y1, f1, work, ldw, counts, 0, S)


@on_first_use(STEP_SIG)
@njit(cache=True, error_model="numpy")
def radau5_kernel(field, jacobian, n, nb, y0, f0, par, V, h, rtol, atol, y1, f1, work, ldw, counts):
    """One Radau IIA step of length ``h`` from ``y0`` (field value ``f0``); the error norm (1 at the tolerance).

    See the module docstring: simplified Newton iterations from the previous step's collocation polynomial
    (or ``Z = 0``) with the Jacobian the cache allows; :data:`FAILED_ERROR` (and ``y1 = y0``, ``f1 = f0``)
    when they do not converge; otherwise Hairer's embedded estimate of order 3.
    """
    return _in_work(field, jacobian, n, y0, f0, par, V, h, rtol, atol, y1, f1, work, ldw, counts, 0)


@on_first_use(STEP_SIG)
@njit(cache=True, error_model="numpy")
def radau5_kernel_3(field, jacobian, n, nb, y0, f0, par, V, h, rtol, atol, y1, f1, work, ldw, counts):
    """:func:`radau5_kernel` of a state of 3 entries, its own scratch on the stack (module docstring)."""
    return _on_stack(field, jacobian, 3, 9, y0, f0, par, V, h, rtol, atol, y1, f1, work, ldw, counts)


@on_first_use(STEP_SIG)
@njit(cache=True, error_model="numpy")
def radau5_block_kernel(field, jacobian, n, nb, y0, f0, par, V, h, rtol, atol, y1, f1, work, ldw, counts):
    """:func:`radau5_kernel` of an augmented state whose ``atol`` carries its structure ``nb`` (module
    docstring): the Newton matrices factorised at the size of ``y`` and solved column block by column block."""
    return _in_work(field, jacobian, n, y0, f0, par, V, h, rtol, atol, y1, f1, work, ldw, counts, nb)


#: the array forms of :func:`radau5_kernel` (and :func:`radau5_kernel_3`, the driver's pick for 3 entries) and
#: :func:`radau5_block_kernel`, called from Python
radau5_step = ArrayStepper(radau5_kernel, sized={3: radau5_kernel_3})
radau5_block_step = ArrayStepper(radau5_block_kernel)
