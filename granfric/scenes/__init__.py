"""The scenes layer: declarative experiments (TOML) and simulated phase diagrams.

Modules:

- :mod:`~granfric.scenes.builtin`: the built-in scenes (listing, names, text; no numerics);
- :mod:`~granfric.scenes.scene`: the public loading and running API, made of
  :mod:`~granfric.scenes.schema` (the scene's dataclasses), :mod:`~granfric.scenes.values`
  (checked values of a table), :mod:`~granfric.scenes.parse` (one parser per TOML table),
  :mod:`~granfric.scenes.load` (files, text, overrides), :mod:`~granfric.scenes.variant`
  (one integration per sweep value and perturbation), :mod:`~granfric.scenes.batch`
  (summary-only sweeps on the batch kernel), :mod:`~granfric.scenes.inertia` (the note
  that inertia is negligible), :mod:`~granfric.scenes.result` and :mod:`~granfric.scenes.run`;
- :mod:`~granfric.scenes.phase`: phase diagrams in the (V, k) plane, classified by the one
  rule of :mod:`granfric.simulation.regime`, with :mod:`~granfric.scenes.phase_plan`
  (grid, durations, step budget).

The built-in scenes, one per figure of the paper, are the ``*.toml`` files of
this directory (schema in its ``README.md``).

Imports: :mod:`granfric.simulation` and below.
"""
