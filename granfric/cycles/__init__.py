"""Periodic orbits of the hybrid stick-slip flow as computed objects.

- :mod:`granfric.cycles.shooting`: :func:`find_cycle`, shooting on the section ``v = V`` with
  Newton's matrix from the variational equations and saltation matrices; :class:`Cycle`;
- :mod:`granfric.cycles.continuation`: pseudo-arclength continuation of cycles in any parameter
  from a Hopf point or a cycle, with Hopf, grazing, fold and period-doubling points located.
"""
