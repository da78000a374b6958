"""The report layer: the paper's figures, work-precision diagrams and the report.

Modules: :mod:`~granfric.report.figures` (each figure from its built-in scene),
:mod:`~granfric.report.plots` (analysis plots rendered to bytes),
:mod:`~granfric.report.work_precision` (error against work for every method),
:mod:`~granfric.report.build` (the main job, ``granfric report``).

Imports: :mod:`granfric.scenes` and below.
"""
