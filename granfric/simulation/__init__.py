"""The simulation layer: direct integration of the hybrid stick-slip system.

Modules: :mod:`~granfric.simulation.integrate` (:func:`simulate`, the one entry
point, and :func:`simulate_batch`), :mod:`~granfric.simulation.kernels` (the
compiled RK4 kernels), :mod:`~granfric.simulation.summary` (regime, period,
amplitudes of a run).

Imports: :mod:`granfric.analysis`, :mod:`granfric.model` and below.
"""
