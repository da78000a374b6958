"""Fitting friction laws to laboratory data: velocity-step runs, their load-point history, least squares.

- :mod:`granfric.fitting.labdata`: reading a run (:func:`load_velocity_step`; the bundled ``sepiolite`` and
  ``basalt`` runs in ``data/``, with their licence and citation);
- :mod:`granfric.fitting.steps`: the velocity steps from the load-point displacement (:func:`find_steps`);
- :mod:`granfric.fitting.forward`: the forward model of the experiment in lab units (:class:`Experiment`);
- :mod:`granfric.fitting.lsq`: the weighted least-squares fit and its errors (:func:`fit`, :class:`FitResult`);
- :mod:`granfric.fitting.profile`: profile likelihoods of the fitted parameters;
- :mod:`granfric.fitting.posterior`: the MCMC posterior (emcee) on the same forward model;
- :mod:`granfric.fitting.stability`: the stability of the machine at the fitted values (k against k_c);
- :mod:`granfric.fitting.modelfree`: a - b from each step's steady friction levels;
- :mod:`granfric.fitting.plot`: the figures of a fit, its profiles and its posterior.

``granfric.fit(...)`` is :func:`granfric.fitting.lsq.fit`.
"""
