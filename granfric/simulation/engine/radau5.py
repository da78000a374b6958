"""One step of the 3-stage Radau IIA method of order 5 (stage order 3), any field of any dimension.

:func:`radau5_kernel` has the stepper signature of :mod:`granfric.simulation.engine.signatures`
(:data:`radau5_step` is its array form).
It follows Hairer & Wanner, *Solving Ordinary Differential Equations II*,
2nd ed., Sec. IV.8 (the code ``radau5.f``), with a stateless step:

Collocation system
    The stage increments ``Z_i = Y_i - y0`` solve ``Z = h (A x I) F(Z)``
    (``A`` of :data:`RADAU_A`, Hairer & Wanner Sec. IV.5, Table 5.6), and, the method
    being stiffly accurate, ``y1 = y0 + Z_3``.
Simplified Newton iterations
    With ``J = f'(y0)`` (one Jacobian per step) and the transformation
    ``W = (T^-1 x I) Z`` that takes ``A^-1`` to
    ``diag(gamma, [[alpha, -beta], [beta, alpha]])`` (:data:`RADAU_T`,
    computed from ``A``), each iteration solves one real ``n x n`` system
    ``(gamma/h - J) dW_1 = r_1`` and the complex one
    ``((alpha + i beta)/h - J) (dW_2 + i dW_3) = r_2 + i r_3``, the latter as the
    real ``2n x 2n`` system ``[[alpha/h - J, -beta/h], [beta/h, alpha/h - J]]``;
    both are factorised once per step (LU with partial pivoting).  The
    starting guess is ``Z = 0`` (no extrapolation from the previous step), so
    the first iteration needs no field evaluation (every stage is ``f0``).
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

The scratch array needs :func:`work_shape` ``(32 + 4n, 3n)``, within the
driver's allocation (its first rows hold the stage vectors, and from
:data:`MATRIX_ROW` on the Jacobian, the real matrix and the ``2n x 2n``
complex one).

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
from numba import carray, njit

# linalg's functions are inlined into this module's kernels (numba's disk cache keys them by this file)
from granfric.simulation.engine.linalg import block_solve, lu_factor
from granfric.simulation.engine.pointers import offset_ptr, row_ptr, vec_ptr
from granfric.simulation.engine.signatures import C_FIELD, C_JAC, C_LU, STEP_SIG, WORK_ROWS, ArrayStepper, on_first_use

__all__ = ["ERROR_ORDER", "FAILED_ERROR", "MATRIX_ROW", "NEWTON_MAXITER", "ORDER", "RADAU_A", "RADAU_C",
           "RADAU_D", "RADAU_T", "RADAU_TI", "newton_tolerance", "radau5_block_kernel", "radau5_block_step",
           "radau5_kernel", "radau5_step", "work_shape"]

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

#: first row of the matrices in the scratch array: J (n rows), the real matrix (n), the complex one (2n)
MATRIX_ROW = WORK_ROWS
#: rows of the scratch array: stage increments Z, transformed W, stage rates F, right-hand side and dW
#: (each 3n, flattened stage-major), the stage argument, the two pivot vectors, the error vector, a rate, the
#: scratch vector of the block solves
_Z, _W, _F, _R, _ARG, _PIV1, _PIV2, _ERR, _TMP, _BTMP = 0, 1, 2, 3, 4, 5, 6, 7, 8, 9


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
def _radau5(field, jacobian, n, y0p, f0p, par, V, h, rtol, atolp, y1p, f1p, workp, ldw, counts, nb):
    """:func:`radau5_kernel` (``nb = 0``, the full matrices) and :func:`radau5_block_kernel` (``nb = n_y``)."""
    y0, f0, atol, y1, f1 = carray(y0p, n), carray(f0p, n), carray(atolp, n), carray(y1p, n), carray(f1p, n)
    work = carray(workp, (WORK_BASE_ROWS + WORK_ROWS_PER_DIM * n, ldw))
    n3 = 3 * n
    Z, W, F, R = work[_Z], work[_W], work[_F], work[_R]
    arg, piv1, piv2, e, tmp, btmp = work[_ARG], work[_PIV1], work[_PIV2], work[_ERR], work[_TMP], work[_BTMP]
    k = n if nb == 0 else nb
    Jm = work[MATRIX_ROW:MATRIX_ROW + n]
    E1 = work[MATRIX_ROW + n:MATRIX_ROW + n + k]
    E2 = work[MATRIX_ROW + 2 * n:MATRIX_ROW + 2 * n + 2 * k]
    jacobian(y0p, par, V, row_ptr(work, MATRIX_ROW), ldw)
    counts[C_JAC] += 1
    g, al, be = GAMMA / h, ALPHA / h, BETA / h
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
    counts[C_LU] += 2
    kappa = newton_tolerance(rtol)
    for k in range(n3):
        Z[k] = 0.0
        W[k] = 0.0
    for i in range(3):
        for j in range(n):
            F[i * n + j] = f0[j]
    converged = False
    norm_old = 0.0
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
        block_solve(E1, piv1, Jm, R[0:n], btmp, n, nb, 1)
        block_solve(E2, piv2, Jm, R[n:n3], btmp, n, nb, 2)
        acc = 0.0
        for i in range(3):
            for j in range(n):
                acc += (R[i * n + j] / (atol[j] + rtol * abs(y0[j]))) ** 2
        norm = math.sqrt(acc / n3)
        if not math.isfinite(norm):
            break
        rate = norm / norm_old if it > 0 else 0.0
        if it > 0 and norm < kappa:
            # at the level of rounding errors the rate is noise (it may exceed 1): the update itself is below kappa
            _update(W, Z, R, n)
            converged = True
            break
        if it > 0 and (rate >= 1.0 or rate ** (NEWTON_MAXITER - it) / (1.0 - rate) * norm > kappa):
            break
        _update(W, Z, R, n)
        if norm == 0.0 or (it > 0 and rate / (1.0 - rate) * norm < kappa):
            converged = True
            break
        norm_old = norm
    if not converged:
        counts[C_FIELD] += nfield
        for j in range(n):
            y1[j] = y0[j]
            f1[j] = f0[j]
        return FAILED_ERROR
    for j in range(n):
        y1[j] = y0[j] + Z[2 * n + j]
    field(y1p, par, V, f1p)
    nfield += 1
    # Hairer's estimate: (gamma/h - J)^-1 [f0 + (1/h) sum d_i Z_i]
    ih = 1.0 / h
    for j in range(n):
        tmp[j] = ih * (_D[0] * Z[j] + _D[1] * Z[n + j] + _D[2] * Z[2 * n + j])
        e[j] = f0[j] + tmp[j]
    block_solve(E1, piv1, Jm, e, btmp, n, nb, 1)
    err = _norm(e, y0, y1, rtol, atol, n)
    if err > 1.0:
        for j in range(n):
            arg[j] = y0[j] + e[j]
        field(vec_ptr(arg), par, V, vec_ptr(e))
        nfield += 1
        for j in range(n):
            e[j] += tmp[j]
        block_solve(E1, piv1, Jm, e, btmp, n, nb, 1)
        err = _norm(e, y0, y1, rtol, atol, n)
    counts[C_FIELD] += nfield
    return err


@on_first_use(STEP_SIG)
@njit(cache=True, error_model="numpy")
def radau5_kernel(field, jacobian, n, nb, y0, f0, par, V, h, rtol, atol, y1, f1, work, ldw, counts):
    """One Radau IIA step of length ``h`` from ``y0`` (field value ``f0``); the error norm (1 at the tolerance).

    See the module docstring: simplified Newton iterations from ``Z = 0`` with
    the Jacobian at ``y0``; :data:`FAILED_ERROR` (and ``y1 = y0``, ``f1 = f0``)
    when they do not converge; otherwise Hairer's embedded estimate of order 3.
    """
    return _radau5(field, jacobian, n, y0, f0, par, V, h, rtol, atol, y1, f1, work, ldw, counts, 0)


@on_first_use(STEP_SIG)
@njit(cache=True, error_model="numpy")
def radau5_block_kernel(field, jacobian, n, nb, y0, f0, par, V, h, rtol, atol, y1, f1, work, ldw, counts):
    """:func:`radau5_kernel` of an augmented state whose ``atol`` carries its structure ``nb`` (module
    docstring): the Newton matrices factorised at the size of ``y`` and solved column block by column block."""
    return _radau5(field, jacobian, n, y0, f0, par, V, h, rtol, atol, y1, f1, work, ldw, counts, nb)


#: the array forms of :func:`radau5_kernel` and :func:`radau5_block_kernel`, called from Python
radau5_step = ArrayStepper(radau5_kernel)
radau5_block_step = ArrayStepper(radau5_block_kernel)
