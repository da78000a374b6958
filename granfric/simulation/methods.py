"""The integration methods of :func:`granfric.simulate`, by name (a light module: no numba, no scipy).

:data:`METHODS` lists the names accepted by ``method=``; :data:`METHOD_INFO`
says what each one is.  The command line reads both to build its ``--help``
without importing an integrator.
"""
from __future__ import annotations

__all__ = ["METHODS", "METHOD_INFO", "STIFF_RATIO"]

#: name -> one-line description
METHOD_INFO: dict[str, str] = {
    "auto": "dop853, or radau when the stiffness ratio exceeds STIFF_RATIO",
    "rk4": "classical RK4, fixed step, compiled (numba); stick events located inside the step",
    "rk45": "adaptive explicit Runge-Kutta 5(4) (scipy RK45)",
    "dop853": "adaptive explicit Runge-Kutta 8(5,3) (scipy DOP853)",
    "radau": "implicit Radau IIA of order 5 for stiff runs (scipy Radau, analytic Jacobian)",
    "bdf": "implicit backward differentiation formulas for stiff runs (scipy BDF, analytic Jacobian)",
}
#: accepted values of ``method=``
METHODS: tuple[str, ...] = tuple(METHOD_INFO)
#: stiffness ratio above which ``method="auto"`` picks the implicit Radau method
STIFF_RATIO = 1e4
