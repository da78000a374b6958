"""One Dormand-Prince 8(5,3) step of any field (the coefficients and their source: :mod:`granfric.simulation.tableaus`).

:func:`dp8_kernel` has the stepper signature of :mod:`granfric.simulation.engine.signatures`
(:data:`dp8_step` is its array form):
twelve stages, the field at the new state returned as ``f1`` (the next step's
first stage, FSAL), and Hairer's combined error norm of orders 5 and 3,
``|e5|^2 / sqrt(|e5|^2 + 0.01 |e3|^2)`` (an estimate of order 7), each
component scaled by ``atol_i + rtol max(|y0_i|, |y1_i|)``.
"""
from __future__ import annotations

import math

from numba import carray, njit

from granfric.simulation.engine.pointers import row_ptr, vec_ptr
from granfric.simulation.engine.signatures import C_FIELD, STEP_SIG, ArrayStepper, on_first_use
from granfric.simulation.tableaus import DOP853_A, DOP853_B, DOP853_E3, DOP853_E5, DOP853_ERROR_ORDER, DOP853_STAGES

__all__ = ["ERROR_ORDER", "dp8_kernel", "dp8_step"]

#: order of the error estimate (the step-size controller's exponent is -1/(ERROR_ORDER + 1))
ERROR_ORDER = DOP853_ERROR_ORDER
_S = DOP853_STAGES
#: rows of the scratch array: the 13 stage rates, then the stage argument
_ARG = _S + 1


@on_first_use(STEP_SIG)
@njit(cache=True, error_model="numpy")
def dp8_kernel(field, jacobian, n, nb, y0p, f0p, par, V, h, rtol, atolp, y1p, f1p, workp, ldw, counts):
    """One DOP853 step of length ``h`` from ``y0`` (field value ``f0``); the error norm (1 at the tolerance)."""
    y0, f0, atol, y1, f1 = carray(y0p, n), carray(f0p, n), carray(atolp, n), carray(y1p, n), carray(f1p, n)
    K = carray(workp, (_ARG + 1, ldw))
    arg = K[_ARG]
    for j in range(n):
        K[0, j] = f0[j]
    for i in range(1, _S):
        for j in range(n):
            acc = 0.0
            for m in range(i):
                acc += DOP853_A[i, m] * K[m, j]
            arg[j] = y0[j] + h * acc
        field(vec_ptr(arg), par, V, row_ptr(K, i))
    for j in range(n):
        acc = 0.0
        for m in range(_S):
            acc += DOP853_B[m] * K[m, j]
        y1[j] = y0[j] + h * acc
    field(y1p, par, V, f1p)
    for j in range(n):
        K[_S, j] = f1[j]
    counts[C_FIELD] += _S
    e5 = 0.0
    e3 = 0.0
    for j in range(n):
        a5 = 0.0
        a3 = 0.0
        for m in range(_S + 1):
            a5 += DOP853_E5[m] * K[m, j]
            a3 += DOP853_E3[m] * K[m, j]
        sc = atol[j] + rtol * max(abs(y0[j]), abs(y1[j]))
        e5 += (a5 / sc) ** 2
        e3 += (a3 / sc) ** 2
    if e5 == 0.0 and e3 == 0.0:
        return 0.0
    return abs(h) * e5 / math.sqrt((e5 + 0.01 * e3) * n)


#: the array form of :func:`dp8_kernel`, called from Python
dp8_step = ArrayStepper(dp8_kernel)
