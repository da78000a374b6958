"""Fitting friction laws to laboratory data: velocity-step runs, their load-point history, least squares.

- :mod:`granfric.fit.labdata`: reading a run (:func:`load_velocity_step`; the bundled ``sepiolite`` and
  ``basalt`` runs in ``data/``, with their licence and citation);
- :mod:`granfric.fit.steps`: the velocity steps from the load-point displacement (:func:`find_steps`);
- :mod:`granfric.fit.forward`: the forward model of the experiment in lab units (:class:`Experiment`);
- :mod:`granfric.fit.lsq`: the weighted least-squares fit and its errors (:func:`fit`, :class:`FitResult`);
- :mod:`granfric.fit.plot`: the figure of a fit.

``granfric.fit(...)`` is the function :func:`granfric.fit.lsq.fit`.  Importing a module of this subpackage
binds the name ``granfric.fit`` to the subpackage, so the subpackage is callable too, with the same
arguments.
"""
from __future__ import annotations

import sys
import types

__all__: list[str] = []


class _CallableModule(types.ModuleType):
    """The subpackage, callable as :func:`granfric.fit.lsq.fit` (``granfric.fit(...)``)."""

    def __call__(self, *args, **kwargs):
        from granfric.fit.lsq import fit

        return fit(*args, **kwargs)


sys.modules[__name__].__class__ = _CallableModule
