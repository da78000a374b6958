"""One step of the classical Runge-Kutta method of order 4 (the paper's method), for a fixed step size.

:func:`rk4_kernel` has the stepper signature of :mod:`granfric.simulation.engine.signatures`
(:data:`rk4_step` is its array form): with ``k1 = f0``,
``k2 = f(y0 + h/2 k1)``, ``k3 = f(y0 + h/2 k2)``, ``k4 = f(y0 + h k3)``,
``y1 = y0 + h/6 (k1 + 2 k2 + 2 k3 + k4)``, and ``f1 = f(y1)``, the next step's ``k1``.  The method has no
error estimate: the step returns the error norm 0, and the driver takes it
with the fixed step ``dt`` (:data:`~granfric.simulation.engine.driver.STEPPERS`
marks it ``fixed_step``; :mod:`~granfric.simulation.engine.hybrid`), its events
and samples located on its own sub-steps as for the other steppers.

The scratch array holds ``k1 ... k4`` (rows 0-3) and the stage argument (row 4).
"""
from __future__ import annotations

from numba import carray, njit, types

from granfric.simulation.engine.pointers import row_ptr, vec_ptr
from granfric.simulation.engine.signatures import C_FIELD, DPTR, STEP_SIG, ArrayStepper, on_first_use

__all__ = ["ORDER", "SLIDE_RUN", "SLIDE_RUN_SIG", "rk4_kernel", "rk4_step"]

#: ``slide_run(y, f, par, V, dt, t_stop, tb, k_max, level, lo, hi, y1, f1, stats) -> k``: a model's fixed RK4
#: steps ``dt`` of its sliding field (``slide_run_ptr`` of :mod:`~granfric.simulation.engine.field_code`, the
#: arithmetic of its ``rk4_slide_ptr``), each committed while it raises nothing: as ``rest_run`` of
#: :data:`~granfric.simulation.engine.affine.REST_RUN_SIG` (the same ``stats``, ``t_stop``, ``tb``, ``k_max``,
#: bounds), and v stays >= 0, no extremum of v, s or a state variable lies in it (no rate turns, v does not
#: cross ``V``) and v does not cross ``level`` upward
SLIDE_RUN_SIG = types.int64(DPTR, DPTR, DPTR, types.float64, types.float64, types.float64, types.float64,
                            types.int64, types.float64, DPTR, DPTR, DPTR, DPTR, DPTR)
SLIDE_RUN = types.FunctionType(SLIDE_RUN_SIG)

#: order of the method
ORDER = 4
_ARG = 4


@on_first_use(STEP_SIG)
@njit(cache=True, error_model="numpy")
def rk4_kernel(field, jacobian, n, nb, y0p, f0p, par, V, h, rtol, atol, y1p, f1p, workp, ldw, counts):
    """One RK4 step of length ``h`` from ``y0`` (field value ``f0``); the error norm 0 (no estimate)."""
    y0, f0, y1 = carray(y0p, n), carray(f0p, n), carray(y1p, n)
    K = carray(workp, (_ARG + 1, ldw))
    arg = K[_ARG]
    hh = 0.5 * h
    for j in range(n):
        arg[j] = y0[j] + hh * f0[j]
    field(vec_ptr(arg), par, V, row_ptr(K, 1))
    for j in range(n):
        arg[j] = y0[j] + hh * K[1, j]
    field(vec_ptr(arg), par, V, row_ptr(K, 2))
    for j in range(n):
        arg[j] = y0[j] + h * K[2, j]
    field(vec_ptr(arg), par, V, row_ptr(K, 3))
    h6 = h / 6.0
    for j in range(n):
        y1[j] = y0[j] + h6 * (f0[j] + 2.0 * K[1, j] + 2.0 * K[2, j] + K[3, j])
    field(y1p, par, V, f1p)
    counts[C_FIELD] += 4
    return 0.0


#: the array form of :func:`rk4_kernel`, called from Python
rk4_step = ArrayStepper(rk4_kernel)
