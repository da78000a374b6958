"""The simulation layer: direct integration of the hybrid stick-slip system.

Entry points: :func:`~granfric.simulation.integrate.simulate` (one trajectory, any method of
:data:`~granfric.simulation.methods.METHODS`) and :func:`~granfric.simulation.batch.simulate_batch`
(summaries of many parameter points with the compiled RK4 kernel).

Modules: ``integrate`` (validation, initial state, method choice, assembly), ``methods`` (the method
table, light), ``contract`` (``Problem``, ``RunSpec``, ``Trajectory``, the ``HybridMethod`` contract),
``rk4`` (the fixed-step driver), ``scipy_driver`` with ``sliding``, ``stuck``, ``events``,
``recorder`` and ``runstate`` (the adaptive and implicit scipy methods), ``kernels``, ``codegen`` and
``kernel_template`` (the numba kernels generated from a :class:`~granfric.model.equations.Model`),
``batch``, ``state`` (the fixed point), ``drive``, ``result`` (``SimResult``, ``IntegrationError``),
``codes`` (integer codes and their messages), ``stiffness`` (stiffness ratio, RK4 step limits),
``diagnose`` (likely causes of a failure), ``summary`` (regime, period, amplitudes), ``timescales``.

Imports: :mod:`granfric.analysis`, :mod:`granfric.model` and below.
"""
