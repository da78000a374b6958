"""One RODAS4 step of any field (the coefficients and their source: :mod:`granfric.simulation.tableaus`).

:func:`rodas4_kernel` has the stepper signature of :mod:`granfric.simulation.engine.signatures`
(:data:`rodas4_step` is its array form).
In the formulation of Hairer's ``rodas.f`` for an autonomous field with
``J = f'(y0)``, the six stages solve
``(I/(h gamma) - J) u_i = f(y0 + sum_{j<i} a_ij u_j) + (1/h) sum_{j<i} c_ij u_j``
with one LU factorisation (partial pivoting) of the step's matrix; the
solution is ``y1 = y0 + sum m_i u_i`` and, the method being stiffly
accurate, the error estimate is ``u_6``, its RMS norm scaled by
``atol_i + rtol max(|y0_i|, |y1_i|)``.

The scratch array holds the six stages (rows 0-5), the stage argument (6), the
right-hand side (7), the pivots (8), a vector of the block solve (9) and, from
row :data:`MATRIX_ROW` on, the ``n x n`` matrix (so it needs ``WORK_ROWS + n``
rows; ``WORK_ROWS + n + n_y`` for :func:`rodas4_block_step`, whose small matrix
follows).

Augmented systems (:func:`rodas4_block_step`, :func:`block_solve`)
    The augmented state ``Y = (y, Phi, S)`` of the variational equations
    (:mod:`granfric.simulation.engine.variational`; ``y`` of ``n_y`` entries,
    ``Phi`` ``n_y x n_y`` and ``S`` ``n_y x n_p`` row-major after it) has a block
    lower triangular ``dF/dY``: each column ``j`` of ``Phi`` (entries
    ``n_y + j + i n_y``) and of ``S`` (``n_y + n_y^2 + j + i n_p``) is coupled
    among itself by the model's own ``J`` (the ``y`` block of ``dF/dY``) and
    to ``y`` only (the first ``n_y`` columns of its rows).  So
    ``M = d I - dF/dY`` is solved by one LU of the ``n_y x n_y`` block
    ``d I - J``: ``x_y`` first, then each of the ``n_y + n_p`` columns after
    moving its coupling ``dF/dY[rows, :n_y] x_y`` to the right-hand side:
    ``n_y^3/3`` for the factorisation and ``(1 + n_y + n_p)`` small solves,
    instead of ``N^3/3`` (``N = n_y (1 + n_y + n_p)``).  The same holds for
    radau5's complex matrix, block by block (:func:`block_solve` with ``m = 2``).
    Measured (interleaved with the full LU, the same steps, results within
    6e-13): ``bench_sensitivity``'s ageing case (4 parameters, rtol 1e-10),
    sensitivity run / plain run radau5 14.7 -> 5.1, rodas4 5.5 -> 3.1; the
    fit's ``Experiment.friction_jacobian`` on the synthetic step (5
    parameters) radau5 77 -> 9.1, rodas4 15.7 -> 6.3 plain runs.

    The convention (:func:`block_atol`, :func:`block_structure`) is an
    ``atol`` of ``N + 1`` entries, the last ``n_y``; the driver reads it and
    passes ``n_y`` to every stepper as ``nb`` (0 without it), which the block
    steppers use and the others ignore.  Every stepper and the driver read
    ``atol[j]`` for ``j < N`` only, so the extra entry changes nothing else; a
    ``rodas4_block_kernel`` given an ``atol`` of ``N`` entries (or an impossible
    ``n_y``) factorises the full matrix, as :func:`rodas4_kernel` does.  The
    structure rides with the tolerances because both are per run and set by
    the one caller that knows it (:mod:`~granfric.simulation.engine.sensitivity`),
    which selects the block steppers by name (``driver.BLOCK_STEPPERS``).
"""
from __future__ import annotations

import math

import numpy as np
from numba import carray, njit

from granfric.simulation.engine.pointers import row_ptr, vec_ptr
from granfric.simulation.engine.signatures import (
    C_FIELD,
    C_JAC,
    C_LU,
    STEP_SIG,
    WORK_ROWS,
    ArrayStepper,
    block_structure,
)
from granfric.simulation.tableaus import ROS4_A, ROS4_C, ROS4_ERROR_ORDER, ROS4_GAMMA, ROS4_M, ROS4_STAGES

__all__ = ["ERROR_ORDER", "MATRIX_ROW", "block_atol", "block_solve", "block_structure", "lu_factor", "lu_solve",
           "rodas4_block_kernel", "rodas4_block_step", "rodas4_kernel", "rodas4_step"]

#: order of the embedded solution (the step-size controller's exponent is -1/(ERROR_ORDER + 1))
ERROR_ORDER = ROS4_ERROR_ORDER
#: first row of the matrix in the scratch array
MATRIX_ROW = WORK_ROWS
_S = ROS4_STAGES
_ARG, _RHS, _PIV, _BTMP = _S, _S + 1, _S + 2, _S + 3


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


def block_atol(atol: np.ndarray, n_y: int) -> np.ndarray:
    """``atol`` of an augmented state (``N`` entries) with its structure appended: ``N + 1`` entries, the last
    ``n_y`` (the convention of the module docstring)."""
    atol = np.asarray(atol, dtype=float).ravel()
    return np.concatenate([atol, [float(n_y)]])


@njit(cache=True, error_model="numpy", inline="always")
def block_solve(A, piv, Jf, b, tmp, N, nb, m):
    """Solve ``M x = b`` in place in ``b`` (``m N`` entries), ``M`` the matrix whose factors ``A``, ``piv`` hold.

    ``nb = 0``: ``A`` holds the LU of the whole ``m N x m N`` matrix (:func:`lu_factor`).  ``nb > 0``: ``M`` is
    block lower triangular (module docstring) with ``dF/dY = Jf`` (``N x N``, its first ``nb`` columns the
    coupling to ``y``), and ``A`` holds the LU of its diagonal block, ``nb x nb`` (``m = 1``) or, for the real
    form ``[[a - J, -b], [b, a - J]]`` of a complex matrix acting on ``(u, v)`` (``b`` = ``u`` then ``v``, ``N``
    entries each), ``2 nb x 2 nb`` (``m = 2``); ``tmp`` is scratch of ``m nb`` entries.
    """
    if nb == 0:
        lu_solve(A, piv, b, m * N)
        return
    k = m * nb
    npar = N // nb - 1 - nb
    for r in range(m):
        for i in range(nb):
            tmp[r * nb + i] = b[r * N + i]
    lu_solve(A, piv, tmp, k)
    for r in range(m):
        for i in range(nb):
            b[r * N + i] = tmp[r * nb + i]
    for c in range(nb + npar):
        if c < nb:
            base, stride = nb + c, nb
        else:
            base, stride = nb + nb * nb + c - nb, npar
        for r in range(m):
            o = r * N
            for i in range(nb):
                row = base + i * stride
                acc = b[o + row]
                for q in range(nb):
                    acc += Jf[row, q] * b[o + q]
                tmp[r * nb + i] = acc
        lu_solve(A, piv, tmp, k)
        for r in range(m):
            for i in range(nb):
                b[r * N + base + i * stride] = tmp[r * nb + i]


@njit(cache=True, error_model="numpy", inline="always")
def _rodas4(field, jacobian, n, y0p, f0p, par, V, h, rtol, atolp, y1p, f1p, workp, ldw, counts, nb):
    """:func:`rodas4_kernel` (``nb = 0``, the full matrix) and :func:`rodas4_block_kernel` (``nb = n_y``)."""
    y0, f0, atol, y1 = carray(y0p, n), carray(f0p, n), carray(atolp, n), carray(y1p, n)
    work = carray(workp, (MATRIX_ROW + n + nb, ldw))
    U = work
    arg, rhs, piv, tmp = work[_ARG], work[_RHS], work[_PIV], work[_BTMP]
    Jf = work[MATRIX_ROW:MATRIX_ROW + n]
    jacobian(y0p, par, V, row_ptr(work, MATRIX_ROW), ldw)
    if nb == 0:
        k = n
        A = Jf
    else:
        k = nb
        A = work[MATRIX_ROW + n:MATRIX_ROW + n + nb]
    d = 1.0 / (h * ROS4_GAMMA)
    for i in range(k):
        for j in range(k):
            A[i, j] = -Jf[i, j]
        A[i, i] += d
    lu_factor(A, piv, k)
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
            field(vec_ptr(arg), par, V, vec_ptr(rhs))
            for j in range(n):
                acc = 0.0
                for m in range(i):
                    acc += ROS4_C[i, m] * U[m, j]
                rhs[j] += ih * acc
        block_solve(A, piv, Jf, rhs, tmp, n, nb, 1)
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
    field(y1p, par, V, f1p)
    counts[C_FIELD] += _S
    counts[C_JAC] += 1
    counts[C_LU] += 1
    return math.sqrt(err / n)


@njit(STEP_SIG, cache=True, error_model="numpy")
def rodas4_kernel(field, jacobian, n, nb, y0, f0, par, V, h, rtol, atol, y1, f1, work, ldw, counts):
    """One RODAS4 step of length ``h`` from ``y0`` (field value ``f0``); the error norm (1 at the tolerance)."""
    return _rodas4(field, jacobian, n, y0, f0, par, V, h, rtol, atol, y1, f1, work, ldw, counts, 0)


@njit(STEP_SIG, cache=True, error_model="numpy")
def rodas4_block_kernel(field, jacobian, n, nb, y0, f0, par, V, h, rtol, atol, y1, f1, work, ldw, counts):
    """:func:`rodas4_kernel` of an augmented state whose ``atol`` carries its structure ``nb`` (module docstring):
    one ``nb x nb`` factorisation and ``1 + nb + n_p`` small solves per stage instead of the ``n x n`` LU."""
    return _rodas4(field, jacobian, n, y0, f0, par, V, h, rtol, atol, y1, f1, work, ldw, counts, nb)


#: the array forms of :func:`rodas4_kernel` and :func:`rodas4_block_kernel`, called from Python
rodas4_step = ArrayStepper(rodas4_kernel)
rodas4_block_step = ArrayStepper(rodas4_block_kernel)
