"""The simulation layer: direct integration of the hybrid stick-slip system.

Entry points: :func:`~granfric.simulation.integrate.simulate` (one trajectory, any method of
:data:`~granfric.simulation.methods.METHODS`) and :func:`~granfric.simulation.batch.simulate_batch`
(summaries of many parameter points in one compiled call).

Modules: ``engine`` (the compiled engine of every model: the generated functions, the steppers, the one
hybrid driver, the batch), ``engine_run`` (its route of ``simulate``), ``integrate`` (validation, the
routes, assembly), ``methods`` (the method table, light), ``contract`` (``Problem``, ``RunSpec``,
``Trajectory``, the ``HybridMethod`` contract of scipy's methods), ``scipy_driver`` with ``sliding``,
``stuck``, ``events``, ``recorder`` and ``runstate`` (scipy's solvers on any model), ``batch``, ``state``
(the fixed point), ``drive``, ``result`` (``SimResult``, ``IntegrationError``), ``codes`` (integer codes
and their messages), ``stiffness`` (stiffness ratio, RK4 step limits), ``tableaus`` (the coefficients of
the compiled steppers), ``summary`` (regime, period,
amplitudes), ``timescales``.

Imports: :mod:`granfric.analysis`, :mod:`granfric.model` and below.
"""
