"""The integration methods of :func:`granfric.simulate`, by name (a light module: no numba, no scipy).

:data:`METHODS` is the table of the names accepted by ``method=``: each entry
is a :class:`MethodEntry` that names the module and the object implementing
it, imported only by :meth:`MethodEntry.load` (so the command line can list
the methods in its ``--help`` without importing an integrator).  An
implementation is a :class:`granfric.simulation.contract.HybridMethod`; the
contract is written in :mod:`granfric.simulation.contract`.  ``"auto"`` is a
rule, not an implementation: :func:`granfric.simulation.engine_run.auto_choice`, whose module docstring
is the rule's one description (its batch variant for phase diagrams and scans too).

:data:`ENGINE_METHODS` run every model on the compiled engine (with or without inertia and
events; :func:`granfric.simulation.integrate.simulate`), ``"rk4"`` with the step of
:func:`granfric.simulation.engine_run.rk4_step`; :data:`SCIPY_METHODS` run every model with scipy's solvers
on the model's compiled functions (:mod:`granfric.simulation.scipy_driver`).  Each entry records whether the
method follows a tolerance (``adaptive``) and whether it is for stiff runs (``stiff``).
"""
from __future__ import annotations

import importlib
from collections.abc import Iterator, Mapping
from dataclasses import dataclass

from granfric.model.params import ParameterError

__all__ = ["AUTO", "ENGINE_ADAPTIVE", "ENGINE_METHODS", "METHODS", "METHOD_INFO", "SCIPY_METHODS", "STIFF_RATIO",
           "MethodEntry", "check_method", "implementation"]

#: the name of the rule that chooses a method from the stiffness ratio
AUTO = "auto"
#: stiffness ratio above which ``method="auto"`` picks a stiff stepper
STIFF_RATIO = 1e4
#: the engine's adaptive steppers (``engine.driver.STEPPERS``) and the rule between them: the methods of a model
#: file's many runs (scenes, ``phase --model``, ``scan``) and of ``engine_run``
ENGINE_ADAPTIVE = (AUTO, "dp8", "rodas4", "radau5")
#: the methods of the compiled engine, which run every model (rk4: the engine's fixed-step stepper)
ENGINE_METHODS = (AUTO, "rk4", *ENGINE_ADAPTIVE[1:])
#: scipy's solvers, which run every model on its compiled functions
SCIPY_METHODS = ("rk45", "dop853", "radau", "bdf")


@dataclass(frozen=True)
class MethodEntry:
    """One method of the table: its description and where its implementation lives.

    Attributes
    ----------
    name : str
        Value of ``method=``.
    summary : str
        One line for listings and ``--help``.
    module, attr : str
        The implementation is ``module.attr``: scipy's methods, :class:`~granfric.simulation.contract.HybridMethod`
        objects; empty for the ``"auto"`` rule and the engine's steppers (its driver's table,
        :data:`granfric.simulation.engine.driver.STEPPERS`).
    adaptive : bool
        The method follows ``rtol``/``atol`` (``"rk4"`` takes a fixed step; ``"auto"`` picks an adaptive one).
    stiff : bool
        An implicit method for stiff runs.
    """

    name: str
    summary: str
    module: str = ""
    attr: str = ""
    adaptive: bool = True
    stiff: bool = False

    @property
    def concrete(self) -> bool:
        """True for a :class:`~granfric.simulation.contract.HybridMethod` (scipy's methods); False for the
        ``"auto"`` rule and the engine's steppers."""
        return bool(self.module)

    def load(self):
        """The implementation (a :class:`~granfric.simulation.contract.HybridMethod`), imported on first use."""
        if not self.concrete:
            raise ParameterError(f"method {self.name!r} is a rule, not an implementation: it picks one of "
                                 f"{', '.join(n for n, e in METHODS.items() if e.concrete)}"
                                 if self.name == AUTO else
                                 f"method {self.name!r} is a stepper of the compiled engine")
        return getattr(importlib.import_module(self.module), self.attr)


_SCIPY = "granfric.simulation.scipy_driver"
_ENTRIES = (
    MethodEntry(AUTO, "dp8, or radau5/rodas4 when the run is stiff or settles (the stiffness ratio, the spectrum "
                "at steady sliding; engine_run.auto_choice)"),
    MethodEntry("rk4", "classical RK4, fixed step, on the compiled engine; events located inside the step",
                adaptive=False),
    MethodEntry("dp8", "adaptive explicit Dormand-Prince 8(5,3) on the compiled engine; events and extrema located "
                "on its own sub-steps"),
    MethodEntry("rodas4", "linearly implicit Rosenbrock RODAS4 (order 4, L-stable) for stiff runs, on the compiled "
                "engine, with the generated Jacobian", stiff=True),
    MethodEntry("radau5", "implicit Radau IIA of order 5 for stiff runs at tight tolerances, on the compiled engine",
                stiff=True),
    MethodEntry("rk45", "adaptive explicit Runge-Kutta 5(4) (scipy RK45), any model: the independent second "
                "integrator", _SCIPY, "RK45"),
    MethodEntry("dop853", "adaptive explicit Runge-Kutta 8(5,3) (scipy DOP853), any model", _SCIPY, "DOP853"),
    MethodEntry("radau", "implicit Radau IIA of order 5 for stiff runs (scipy Radau, generated Jacobian), any model",
                _SCIPY, "RADAU", stiff=True),
    MethodEntry("bdf", "implicit backward differentiation formulas for stiff runs (scipy BDF, generated Jacobian), "
                "any model", _SCIPY, "BDF", stiff=True),
)


class _MethodTable(Mapping):
    """Read-only ``name -> MethodEntry`` mapping; iterating gives the names (``', '.join(METHODS)``)."""

    def __init__(self, entries: tuple[MethodEntry, ...]) -> None:
        """The table of ``entries``, in their order."""
        self._entries = {e.name: e for e in entries}

    def __getitem__(self, name: str) -> MethodEntry:
        """The entry of the method ``name``."""
        return self._entries[name]

    def __iter__(self) -> Iterator[str]:
        """The method names, ``"auto"`` first."""
        return iter(self._entries)

    def __len__(self) -> int:
        """Number of methods."""
        return len(self._entries)

    def __repr__(self) -> str:
        """``METHODS(auto, rk4, ...)``."""
        return f"METHODS({', '.join(self._entries)})"


#: accepted values of ``method=``, each with its implementation (loaded lazily)
METHODS: Mapping[str, MethodEntry] = _MethodTable(_ENTRIES)
#: name -> one-line description
METHOD_INFO: dict[str, str] = {e.name: e.summary for e in _ENTRIES}


def check_method(name) -> str:
    """``name`` if it is in :data:`METHODS`, else :class:`ParameterError` listing the valid names (one line)."""
    if not isinstance(name, str) or name not in METHODS:
        raise ParameterError(f"unknown method {name!r}; valid methods: {', '.join(METHODS)}")
    return name


def implementation(name: str):
    """The implementation of the method ``name`` (not ``"auto"``), imported on first use.

    Raises
    ------
    ParameterError
        Unknown name (the message lists the valid ones), or ``"auto"``.
    """
    return METHODS[check_method(name)].load()
