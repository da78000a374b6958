"""The report layer: the paper's figures, work-precision diagrams and the report.

Modules: :mod:`~granfric.report.figures` (each figure from its built-in scene),
:mod:`~granfric.report.plots` (analysis plots rendered to bytes),
:mod:`~granfric.report.work_precision` (error against work for every method),
:mod:`~granfric.report.build` (the main job, ``granfric report``), which writes
``index.html`` from :mod:`~granfric.report.chapters` and
:mod:`~granfric.report.run_chapters` (the sections of the page),
:mod:`~granfric.report.html` (the self-contained page) and
:mod:`~granfric.report.mathml` (equations as presentation MathML).

Imports: :mod:`granfric.scenes` and below.
"""
