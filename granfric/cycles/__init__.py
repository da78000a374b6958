"""Periodic orbits of any model file (the paper's model among them) as computed objects, on the engine.

- :mod:`granfric.cycles.cycle`: :func:`find_cycle`, Newton on the return map of the section
  ``v = V`` with its Jacobian from the variational equations; :class:`Cycle`, :class:`CycleError`;
- :mod:`granfric.cycles.hopf_start`: Hopf points along any parameter and the normal form's first cycle;
- :mod:`granfric.cycles.continuation`: :func:`continue_cycles`, the branches of cycles in one
  parameter with their Hopf, grazing, fold and period-doubling points;
- :mod:`granfric.cycles.period_doubling`: :func:`switch_at_period_doubling`, the branch of period-2
  orbits from a period-doubling point (and of 2n returns from one of a branch of n);
- :mod:`granfric.cycles.fold_curve`: :func:`fold_curve`, the fold of cycles in two parameters;
- :mod:`granfric.cycles.continuer`: a generic pseudo-arclength continuer (a problem gives residual,
  Jacobian and named test functions; special points are events located on the arclength);
- :mod:`granfric.cycles.exponents`: Lyapunov exponents of an attractor.
"""
