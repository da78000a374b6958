"""The model layer: parameters, the symbolic equations and everything derived from them.

Modules: :mod:`~granfric.model.params` (SI parameters and the paper's presets),
:mod:`~granfric.model.equations` (Eqs. 1-3 and 7 in sympy, the single source of truth),
:mod:`~granfric.model.derivation` (fixed point, Jacobian, Routh-Hurwitz, k*, omega, F_c),
:mod:`~granfric.model.cache` (on-disk cache of derivations),
:mod:`~granfric.model.paper` (the printed equations, for comparison only),
:mod:`~granfric.model.verify` (printed versus derived), :mod:`~granfric.model.export`
(closed forms as LaTeX, PDF, Python and JSON; with :mod:`~granfric.model.export_catalog`, the
description, unit and equation number of every exported quantity, :mod:`~granfric.model.export_tex`
and :mod:`~granfric.model.texlayout`, the LaTeX document in the paper's notation, and
:mod:`~granfric.model.export_py`, the numpy-only Python module).

Imports: the standard library, numpy and sympy, and ``granfric._io``.
"""
