"""Periodic orbits of the hybrid stick-slip flow as computed objects.

- :mod:`granfric.cycles.shooting`: :func:`find_cycle`, shooting on the section ``v = V`` with
  Newton's matrix from the variational equations and saltation matrices; :class:`Cycle`;
- :mod:`granfric.cycles.continuation`: pseudo-arclength continuation of cycles in any parameter
  from a Hopf point or a cycle, with Hopf, grazing, fold and period-doubling points located (the
  paper's cycles as a problem of the continuer);
- :mod:`granfric.cycles.continuer`: a generic pseudo-arclength continuer (a problem gives residual,
  Jacobian and named test functions; special points are events located on the arclength);
- :mod:`granfric.cycles.orbit_branch`: :func:`continue_orbits`, the branch of periodic orbits of any
  model file in one parameter from its Hopf point, on the continuer and the engine's return map.
"""
