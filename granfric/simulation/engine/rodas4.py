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
right-hand side (7), the pivots (8), a vector of the block solve (9), the
pivots' reciprocals (10) and, from row :data:`MATRIX_ROW` on, the Jacobian,
factorised in place as the ``n x n`` step matrix (so it needs ``WORK_ROWS + n``
rows; ``WORK_ROWS + n + n_y`` for :func:`rodas4_block_step`, whose small matrix
follows).  The back substitutions multiply by the pivots' reciprocals
(:func:`~granfric.simulation.engine.linalg.lu_solve_scaled`).

A plain state of one of the :data:`FIXED_SIZES` keeps its stages, its step
matrix and its factors on the stack of its own kernel (:func:`rodas4_kernel_3`,
:func:`rodas4_kernel_4`, which the driver picks by the state's size) instead, at sizes
the compiler knows: the loops are unrolled and the values stay in registers
(memory that the calls of the field through its address may write is only
the stage argument and the field's value).  The arithmetic is the same, to the
bit, in either place.  Measured on the lzh model (preset dry, a sliding state,
the step called in a compiled loop, CPU time): 222 ns a step against 305 ns
in the scratch array and 410 ns with the former division by the pivots; the
paper's kernels' step of the same model, its field written in, 183 ns;
``rate-state-two`` (4 entries) 633 ns against 841 ns in the scratch array.

Compile times: each kernel is compiled when a run first asks for it (its
size), so a run of a 3-state model pays for one: the first ``rodas4`` run of
``rate-state-ageing`` on empty caches took 10.0 s after the import, and
compiling all four kernels (what runs of every size and the sensitivities need) 38.9 s.

Augmented systems (:func:`rodas4_block_step`): the block solve and its convention are those of
:mod:`granfric.simulation.engine.linalg`.
"""
from __future__ import annotations

import math

from numba import carray, njit, types
from numba.core import cgutils
from numba.extending import intrinsic

from granfric.simulation.engine.linalg import block_solve, inverse_diagonal, lu_factor, lu_solve_scaled
from granfric.simulation.engine.pointers import row_ptr, vec_ptr
from granfric.simulation.engine.signatures import (
    C_FIELD,
    C_JAC,
    C_LU,
    STEP_SIG,
    WORK_ROWS,
    ArrayStepper,
    on_first_use,
)
from granfric.simulation.tableaus import ROS4_A, ROS4_C, ROS4_ERROR_ORDER, ROS4_GAMMA, ROS4_M, ROS4_STAGES

__all__ = ["ERROR_ORDER", "FIXED_SIZES", "MATRIX_ROW", "rodas4_block_kernel", "rodas4_block_step", "rodas4_kernel",
           "rodas4_kernel_3", "rodas4_kernel_4", "rodas4_step"]

#: order of the embedded solution (the step-size controller's exponent is -1/(ERROR_ORDER + 1))
ERROR_ORDER = ROS4_ERROR_ORDER
#: first row of the matrix in the scratch array
MATRIX_ROW = WORK_ROWS
#: the state sizes whose step keeps its stages and matrix on the stack (module docstring)
FIXED_SIZES = (3, 4)
_S = ROS4_STAGES
_ARG, _RHS, _PIV, _BTMP, _RECIP = _S, _S + 1, _S + 2, _S + 3, _S + 4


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
def _rodas4(field, jacobian, n, nb, y0p, f0p, par, V, h, rtol, atolp, y1p, f1p, workp, ldw, counts, U, A, piv, rd):
    """One step (the arguments of :func:`rodas4_kernel`), the stages in ``U`` (``6 x n``), the step's matrix, its
    pivots and their reciprocals in ``A``, ``piv``, ``rd``; ``nb > 0``: the block form (module docstring)."""
    y0, f0, atol, y1 = carray(y0p, n), carray(f0p, n), carray(atolp, n), carray(y1p, n)
    work = carray(workp, (MATRIX_ROW + n + nb, ldw))
    arg, rhs, tmp = work[_ARG], work[_RHS], work[_BTMP]
    Jf = work[MATRIX_ROW:MATRIX_ROW + n]
    jacobian(y0p, par, V, row_ptr(work, MATRIX_ROW), ldw)
    k = n if nb == 0 else nb
    d = 1.0 / (h * ROS4_GAMMA)
    for i in range(k):
        for j in range(k):
            A[i, j] = -Jf[i, j]
        A[i, i] += d
    lu_factor(A, piv, k)
    if nb == 0:
        inverse_diagonal(A, rd, n)
    ih = 1.0 / h
    for i in range(_S):
        u = U[i]
        if i == 0:
            for j in range(n):
                u[j] = f0[j]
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
                u[j] = rhs[j] + ih * acc
        if nb == 0:
            lu_solve_scaled(A, piv, rd, u, n)
        else:
            block_solve(A, piv, Jf, u, tmp, n, nb, 1)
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


@njit(cache=True, error_model="numpy", inline="always")
def _in_work(field, jacobian, n, nb, y0, f0, par, V, h, rtol, atol, y1, f1, workp, ldw, counts):
    """:func:`_rodas4` with the stages and the matrix in the scratch array (the layout of the module docstring)."""
    work = carray(workp, (MATRIX_ROW + n + nb, ldw))
    A = work[MATRIX_ROW:MATRIX_ROW + n] if nb == 0 else work[MATRIX_ROW + n:MATRIX_ROW + n + nb]
    return _rodas4(field, jacobian, n, nb, y0, f0, par, V, h, rtol, atol, y1, f1, workp, ldw, counts, work[:_S], A,
                   work[_PIV], work[_RECIP])


@njit(cache=True, error_model="numpy", inline="always")
def _on_stack(field, jacobian, n, y0, f0, par, V, h, rtol, atol, y1, f1, workp, ldw, counts):
    """:func:`_rodas4` of a plain state of ``n`` entries (a literal) with the stages and the matrix on the stack."""
    U, A = carray(_stack(_S, n), (_S, n)), carray(_stack(n, n), (n, n))
    piv, rd = carray(_stack(1, n), n), carray(_stack(1, n), n)
    return _rodas4(field, jacobian, n, 0, y0, f0, par, V, h, rtol, atol, y1, f1, workp, ldw, counts, U, A, piv, rd)


@on_first_use(STEP_SIG)
@njit(cache=True, error_model="numpy")
def rodas4_kernel(field, jacobian, n, nb, y0, f0, par, V, h, rtol, atol, y1, f1, work, ldw, counts):
    """One RODAS4 step of length ``h`` from ``y0`` (field value ``f0``); the error norm (1 at the tolerance)."""
    return _in_work(field, jacobian, n, 0, y0, f0, par, V, h, rtol, atol, y1, f1, work, ldw, counts)


@on_first_use(STEP_SIG)
@njit(cache=True, error_model="numpy")
def rodas4_kernel_3(field, jacobian, n, nb, y0, f0, par, V, h, rtol, atol, y1, f1, work, ldw, counts):
    """:func:`rodas4_kernel` of a state of 3 entries, on the stack (module docstring)."""
    return _on_stack(field, jacobian, 3, y0, f0, par, V, h, rtol, atol, y1, f1, work, ldw, counts)


@on_first_use(STEP_SIG)
@njit(cache=True, error_model="numpy")
def rodas4_kernel_4(field, jacobian, n, nb, y0, f0, par, V, h, rtol, atol, y1, f1, work, ldw, counts):
    """:func:`rodas4_kernel` of a state of 4 entries, on the stack (module docstring)."""
    return _on_stack(field, jacobian, 4, y0, f0, par, V, h, rtol, atol, y1, f1, work, ldw, counts)


@on_first_use(STEP_SIG)
@njit(cache=True, error_model="numpy")
def rodas4_block_kernel(field, jacobian, n, nb, y0, f0, par, V, h, rtol, atol, y1, f1, work, ldw, counts):
    """:func:`rodas4_kernel` of an augmented state whose ``atol`` carries its structure ``nb`` (module docstring):
    one ``nb x nb`` factorisation and ``1 + nb + n_p`` small solves per stage instead of the ``n x n`` LU."""
    return _in_work(field, jacobian, n, nb, y0, f0, par, V, h, rtol, atol, y1, f1, work, ldw, counts)


#: the array forms of the RODAS4 kernels, called from Python: each kernel is compiled (for ``STEP_SIG``) when a
#: run first asks for it, the sizes of :data:`FIXED_SIZES` on the stack (module docstring, compile times)
rodas4_step = ArrayStepper(rodas4_kernel, sized=dict(zip(FIXED_SIZES, (rodas4_kernel_3, rodas4_kernel_4))))
rodas4_block_step = ArrayStepper(rodas4_block_kernel)
