"""One RODAS4 step of any field (the coefficients and their source: :mod:`granfric.simulation.tableaus`).

:func:`rodas4_step` has the stepper signature of :mod:`granfric.simulation.engine.signatures`.
In the formulation of Hairer's ``rodas.f`` for an autonomous field with
``J = f'(y0)``, the six stages solve
``(I/(h gamma) - J) u_i = f(y0 + sum_{j<i} a_ij u_j) + (1/h) sum_{j<i} c_ij u_j``
with one LU factorisation (partial pivoting) of the step's matrix; the
solution is ``y1 = y0 + sum m_i u_i`` and, the method being stiffly
accurate, the error estimate is ``u_6``, its RMS norm scaled by
``atol_i + rtol max(|y0_i|, |y1_i|)``.

The scratch array holds the six stages (rows 0-5), the stage argument (6), the
right-hand side (7), the pivots (8) and, from row :data:`MATRIX_ROW` on, the
``n x n`` matrix (so it needs ``WORK_ROWS + n`` rows).
"""
from __future__ import annotations

import math

from numba import njit

from granfric.simulation.engine.signatures import C_FIELD, C_JAC, C_LU, STEP_SIG, WORK_ROWS
from granfric.simulation.tableaus import ROS4_A, ROS4_C, ROS4_ERROR_ORDER, ROS4_GAMMA, ROS4_M, ROS4_STAGES

__all__ = ["ERROR_ORDER", "MATRIX_ROW", "lu_factor", "lu_solve", "rodas4_step"]

#: order of the embedded solution (the step-size controller's exponent is -1/(ERROR_ORDER + 1))
ERROR_ORDER = ROS4_ERROR_ORDER
#: first row of the matrix in the scratch array
MATRIX_ROW = WORK_ROWS
_S = ROS4_STAGES
_ARG, _RHS, _PIV = _S, _S + 1, _S + 2


@njit(cache=True, error_model="numpy", inline="always")
def lu_factor(a, piv, n):
    """LU factorisation in place of the leading ``n x n`` block of ``a``, partial pivoting (pivots in ``piv``)."""
    for k in range(n):
        p = k
        big = abs(a[k, k])
        for i in range(k + 1, n):
            if abs(a[i, k]) > big:
                big = abs(a[i, k])
                p = i
        piv[k] = p
        if p != k:
            for j in range(n):
                a[k, j], a[p, j] = a[p, j], a[k, j]
        d = a[k, k]
        if d == 0.0:
            continue
        for i in range(k + 1, n):
            a[i, k] /= d
            f = a[i, k]
            if f != 0.0:
                for j in range(k + 1, n):
                    a[i, j] -= f * a[k, j]


@njit(cache=True, error_model="numpy", inline="always")
def lu_solve(a, piv, b, n):
    """Solve ``A x = b`` in place in ``b`` with the factors of :func:`lu_factor`."""
    for k in range(n):
        p = int(piv[k])
        if p != k:
            b[k], b[p] = b[p], b[k]
    for i in range(n):
        acc = b[i]
        for j in range(i):
            acc -= a[i, j] * b[j]
        b[i] = acc
    for i in range(n - 1, -1, -1):
        acc = b[i]
        for j in range(i + 1, n):
            acc -= a[i, j] * b[j]
        b[i] = acc / a[i, i]


@njit(STEP_SIG, cache=True, error_model="numpy")
def rodas4_step(field, jacobian, y0, f0, par, V, h, rtol, atol, y1, f1, work, counts):
    """One RODAS4 step of length ``h`` from ``y0`` (field value ``f0``); the error norm (1 at the tolerance)."""
    n = y0.size
    U = work
    arg, rhs, piv = work[_ARG], work[_RHS], work[_PIV]
    A = work[MATRIX_ROW:MATRIX_ROW + n]
    jacobian(y0, par, V, A)
    d = 1.0 / (h * ROS4_GAMMA)
    for i in range(n):
        for j in range(n):
            A[i, j] = -A[i, j]
        A[i, i] += d
    lu_factor(A, piv, n)
    ih = 1.0 / h
    for i in range(_S):
        if i == 0:
            for j in range(n):
                rhs[j] = f0[j]
        else:
            for j in range(n):
                acc = 0.0
                for m in range(i):
                    acc += ROS4_A[i, m] * U[m, j]
                arg[j] = y0[j] + acc
            field(arg, par, V, rhs)
            for j in range(n):
                acc = 0.0
                for m in range(i):
                    acc += ROS4_C[i, m] * U[m, j]
                rhs[j] += ih * acc
        lu_solve(A, piv, rhs, n)
        for j in range(n):
            U[i, j] = rhs[j]
    err = 0.0
    for j in range(n):
        acc = 0.0
        for m in range(_S):
            acc += ROS4_M[m] * U[m, j]
        y1[j] = y0[j] + acc
        sc = atol[j] + rtol * max(abs(y0[j]), abs(y1[j]))
        err += (U[_S - 1, j] / sc) ** 2
    field(y1, par, V, f1)
    counts[C_FIELD] += _S
    counts[C_JAC] += 1
    counts[C_LU] += 1
    return math.sqrt(err / n)
