"""The analysis layer: numbers from the derived expressions.

Modules: :mod:`~granfric.analysis.numeric` (the derivations lambdified, broadcasting
over parameters), :mod:`~granfric.analysis.normal_form` (first and second Lyapunov
coefficients of any smooth field), :mod:`~granfric.analysis.hopf` (the model's Hopf
curve, criticality, Bautin points), :mod:`~granfric.analysis.stability` (the stability
summary of one parameter point).

Imports: :mod:`granfric.model` and below.
"""
