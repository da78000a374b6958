"""The scenes layer: declarative experiments (TOML) and simulated phase diagrams.

Modules: :mod:`~granfric.scenes.scene` (schema, loading, running) and
:mod:`~granfric.scenes.phase` (phase diagrams in the (V, k) plane).  The built-in
scenes, one per figure of the paper, are the ``*.toml`` files of this directory
(schema in its ``README.md``).

Imports: :mod:`granfric.simulation` and below.
"""
