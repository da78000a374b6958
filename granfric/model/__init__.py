"""The model layer: parameters, the symbolic equations and everything derived from them.

Modules: :mod:`~granfric.model.params` (SI parameters and the paper's presets),
:mod:`~granfric.model.equations` (Eqs. 1-3 and 7 in sympy, the single source of truth),
:mod:`~granfric.model.derivation` (fixed point, Jacobian, Routh-Hurwitz, k*, omega, F_c),
:mod:`~granfric.model.cache` (on-disk cache of derivations),
:mod:`~granfric.model.paper` (the printed equations, for comparison only),
:mod:`~granfric.model.verify` (printed versus derived), :mod:`~granfric.model.export`
(the closed forms of any model as LaTeX, PDF, Python and JSON) and the paper's addition to it,
:mod:`~granfric.model.paper_export` (with :mod:`~granfric.model.paper_quantities`, the
description, unit and equation number of every quantity of the paper's derivation,
:mod:`~granfric.model.paper_tex` and :mod:`~granfric.model.texlayout`, its LaTeX sections in the
paper's notation, and :mod:`~granfric.model.paper_py`, its numpy functions).

Imports: the standard library, numpy and sympy, and ``granfric._io``.
"""
