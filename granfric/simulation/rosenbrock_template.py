"""The Rosenbrock stepper of the compiled kernels, for any model (pasted after :mod:`adaptive_template`).

This source is part of every generated kernel module (see
:data:`granfric.simulation.codegen.TEMPLATE_MODULES`).
"""
