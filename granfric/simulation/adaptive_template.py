"""The compiled adaptive methods of the kernels, for any model (pasted after :mod:`kernel_template`).

This source is part of every generated kernel module (see
:data:`granfric.simulation.codegen.TEMPLATE_MODULES`); it uses the model
section's names and the RK4 template's phase pieces.
"""
