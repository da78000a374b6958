"""The values of a model's parameters (:class:`ModelParams`), without sympy: the command line reads them at start-up.

:class:`granfric.model.spec.Model` (its symbols, fields and derivations) needs
sympy; a set of values needs only the model's list of parameters, so this
module imports neither sympy nor :mod:`granfric.model.spec`.
"""
from __future__ import annotations

import math
from collections.abc import Iterator, Mapping
from dataclasses import FrozenInstanceError
from typing import TYPE_CHECKING

from granfric.model.errors import ParameterError

if TYPE_CHECKING:  # annotations only: spec imports this module, and sympy
    import sympy as sp

    from granfric.model.spec import Model

__all__ = ["ModelParams"]


class ModelParams(Mapping[str, float]):
    """The values of every parameter of a :class:`Model` (its own, then ``m``, ``k``, ``V``), validated.

    A read-only mapping; ``p.k`` reads a value as an attribute, ``p.replace(k=...)``
    returns a copy with some values changed.
    """

    model: Model
    _values: dict[str, float]

    def __init__(self, model: Model, values: Mapping[str, float]):
        unknown = sorted(set(values) - set(model.parameter_names))
        if unknown:
            raise ParameterError(f"unknown parameter {unknown[0]!r} of model {model.name!r}; "
                                 f"its parameters: {', '.join(model.parameter_names)}")
        checked = {}
        for p in model.all_parameters:
            if p.name not in values or (isinstance(values[p.name], float) and math.isnan(values[p.name])):
                raise ParameterError(f"parameter {p.name!r} ({p.unit}) of model {model.name!r} has no value: "
                                     f"give it (--set {p.name}=...) or use a preset")
            checked[p.name] = p.check(values[p.name])
        object.__setattr__(self, "model", model)
        object.__setattr__(self, "_values", checked)

    def __setattr__(self, name: str, value: object) -> None:
        raise FrozenInstanceError(f"cannot assign to field {name!r}: parameter values are read-only "
                                  f"(use replace({name}=...))")

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, ModelParams):
            return NotImplemented
        same = self.model is other.model or (self.model.name == other.model.name
                                             and self.model.source == other.model.source != "")
        return same and self._values == other._values

    def __hash__(self) -> int:
        return hash((self.model.name, tuple(self._values.items())))

    def __getitem__(self, name: str) -> float:
        return self._values[name]

    def __iter__(self) -> Iterator[str]:
        return iter(self._values)

    def __len__(self) -> int:
        return len(self._values)

    def __getattr__(self, name: str) -> float:
        try:
            return self.__dict__["_values"][name]
        except KeyError:
            raise AttributeError(name) from None

    def __repr__(self) -> str:
        inner = ", ".join(f"{n}={v!r}" for n, v in self._values.items())
        return f"ModelParams({self.model.name!r}, {inner})"

    def replace(self, **changes: float) -> ModelParams:
        """A copy with some values changed (validated)."""
        return ModelParams(self.model, {**self._values, **changes})

    def as_dict(self) -> dict[str, float]:
        """``{name: value}`` of the model's parameters, in the order of :attr:`Model.parameter_names`."""
        return dict(self._values)

    def subs(self) -> dict[sp.Symbol, float]:
        """``{symbol: value}`` for sympy substitution."""
        return {self.model.symbols[n]: val for n, val in self._values.items()}

    @property
    def quasistatic(self) -> bool:
        return self._values["m"] == 0.0

    @property
    def model_name(self) -> str:
        """The name of :attr:`model`."""
        return self.model.name

    @property
    def model_text(self) -> str:
        """The text of the model file of :attr:`model` ('' for a model built in Python); a subclass whose values
        know their built-in model file reads it without loading the model (without sympy)."""
        return self.model.source
