"""A spring-slider friction model as data: any friction law, any number of state variables.

The spring-slider part is universal.  With the spring stretch ``s = V t - x``,

.. math::

    \\dot s = V - v, \\qquad m \\dot v = k s - F(v, q), \\qquad \\dot q_i = G_i(v, q, s),

and a model supplies the friction ``F`` (N), the evolution ``G_i`` of each of
its internal state variables ``q_i``, its parameters (unit, default value,
allowed range) and named presets.  ``m`` (kg), ``k`` (N/m) and ``V`` (m/s) are
the slider's own and belong to every model.  A :class:`Model` is written as a
TOML file (:mod:`granfric.model.catalog` loads one, the built-ins live in
``granfric/model/models/``) or built in Python.  Its parameter values are a
:class:`ModelParams`.
"""
from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from functools import cached_property

import sympy as sp

from granfric.model.errors import ParameterError
from granfric.model.expr import ExpressionError, parse
from granfric.model.spec_check import RESERVED, SLIDER, ModelError, check_model
from granfric.model.values import ModelParams

__all__ = ["RESERVED", "SLIDER", "Model", "ModelError", "ModelParams", "Parameter"]

#: lower bound of each slider parameter and whether it is allowed
_SLIDER_BOUNDS = {"m": (0.0, True), "k": (0.0, False), "V": (0.0, False)}


@dataclass(frozen=True)
class Parameter:
    """One parameter of a model.

    Attributes
    ----------
    name, unit : str
        Identifier and SI unit (``"1"`` for a pure number).
    value : float
        Default value.
    low, high : float or None
        Bounds of the allowed range (None: unbounded on that side).
    low_open, high_open : bool
        True when the bound itself is excluded.
    description : str
        One line.
    """

    name: str
    unit: str
    value: float
    low: float | None = None
    high: float | None = None
    low_open: bool = False
    high_open: bool = False
    description: str = ""

    def range_text(self) -> str:
        """The allowed range as text, e.g. ``"> 0"``, ``">= 0 and <= 1"``, ``"any real"``."""
        parts = []
        if self.low is not None:
            parts.append(f"{'>' if self.low_open else '>='} {self.low:g}")
        if self.high is not None:
            parts.append(f"{'<' if self.high_open else '<='} {self.high:g}")
        return " and ".join(parts) or "any real"

    def check(self, value: object, where: str = "") -> float:
        """``value`` as a float, or a :class:`ParameterError` naming the parameter and its range."""
        try:
            val = float(value)  # type: ignore[arg-type]
        except (TypeError, ValueError):
            raise ParameterError(f"{where}parameter {self.name!r} must be a real number in {self.unit}, "
                                 f"got {value!r}") from None
        ok = math.isfinite(val)
        if ok and self.low is not None:
            ok = val > self.low if self.low_open else val >= self.low
        if ok and self.high is not None:
            ok = val < self.high if self.high_open else val <= self.high
        if not ok:
            raise ParameterError(f"{where}parameter {self.name!r} = {val!r} {self.unit} is outside its range: "
                                 f"need {self.name} {self.range_text()}")
        return val

    @property
    def symbol(self) -> sp.Symbol:
        """The sympy symbol: positive when the range excludes negative values, else real."""
        nonneg = self.low is not None and self.low >= 0
        return sp.Symbol(self.name, positive=True) if nonneg else sp.Symbol(self.name, real=True)


def slider_parameters(values: Mapping[str, float] | None = None) -> tuple[Parameter, ...]:
    """``m``, ``k``, ``V`` as :class:`Parameter` (default values from ``values``, else NaN)."""
    values = values or {}
    out = []
    for name, (unit, desc) in SLIDER.items():
        lo, inclusive = _SLIDER_BOUNDS[name]
        out.append(Parameter(name, unit, float(values.get(name, math.nan)), lo, None, not inclusive,
                             description=desc))
    return tuple(out)


@dataclass(frozen=True, eq=False)
class Model:
    """A spring-slider friction model (see the module docstring for the equations).

    Parameters
    ----------
    name : str
        Identifier, e.g. ``"rate-state-ageing"``.
    state : tuple of str
        The internal state variables ``q``, e.g. ``("theta",)``.
    parameters : tuple of Parameter
        The model's own parameters (not ``m``, ``k``, ``V``).
    friction : sympy.Expr or str
        ``F(v, q)`` in N, in :attr:`symbols`; must not contain ``s``.  Text is parsed
        by :func:`granfric.model.expr.parse` (never evaluated).
    evolution : tuple of sympy.Expr or str
        ``G_i(v, q, s)``, one per state variable, in the order of ``state``.
    presets : mapping of str to mapping of str to float
        Named parameter sets: values for ``m``, ``k``, ``V`` and any of the
        model's parameters (the others take their default).
    summary, reference : str
        One line each; ``reference`` cites the source of the law.
    ranges : mapping of str to (sympy.Expr, sympy.Expr)
        Physical range of a state variable, bounds in the parameter symbols.
    time_scales : tuple of sympy.Expr
        Slow time scales of the law (s) in the parameter symbols, beyond the linear ones at
        steady sliding (``lzh``: ``eta``, ``nu/k``); the run length of a phase-diagram point
        counts them (:func:`granfric.scenes.phase_plan.point_plan`).
    source : str
        The TOML text the model was read from ('' for a model built in Python).
    """

    name: str
    state: tuple[str, ...]
    parameters: tuple[Parameter, ...]
    friction: sp.Expr
    evolution: tuple[sp.Expr, ...]
    presets: Mapping[str, Mapping[str, float]] = field(default_factory=dict)
    summary: str = ""
    reference: str = ""
    ranges: Mapping[str, tuple[sp.Expr, sp.Expr]] = field(default_factory=dict)
    time_scales: tuple[sp.Expr, ...] = ()
    source: str = ""

    def __post_init__(self) -> None:
        object.__setattr__(self, "state", tuple(self.state))
        object.__setattr__(self, "parameters", tuple(self.parameters))
        if isinstance(self.evolution, str | sp.Expr):
            object.__setattr__(self, "evolution", (self.evolution,))
        # expressions may be given as text: parsed (never evaluated) over the model's own symbols
        def read(what: str, e: object) -> object:
            if not isinstance(e, str):
                return e
            try:
                return parse(e, self.symbols)
            except ExpressionError as exc:
                raise ModelError(f"model {self.name!r}: equation {what!r}: {exc}") from None

        object.__setattr__(self, "friction", read("friction", self.friction))
        object.__setattr__(self, "evolution", tuple(read(q, g) for q, g in zip(self.state, self.evolution)))
        check_model(self)

    # -- symbols -------------------------------------------------------------
    @cached_property
    def symbols(self) -> dict[str, sp.Symbol]:
        """Every name an expression of this model may use -> its sympy symbol."""
        out: dict[str, sp.Symbol] = {p.name: p.symbol for p in self.all_parameters}
        out.update({n: sp.Symbol(n, real=True) for n in ("s", "v", *self.state)})
        return out

    @property
    def all_parameters(self) -> tuple[Parameter, ...]:
        """The model's parameters followed by ``m``, ``k``, ``V`` (the argument order of generated code)."""
        return self.parameters + slider_parameters()

    @property
    def parameter_names(self) -> tuple[str, ...]:
        return tuple(p.name for p in self.all_parameters)

    @property
    def parameter_symbols(self) -> tuple[sp.Symbol, ...]:
        return tuple(self.symbols[n] for n in self.parameter_names)

    def state_symbols(self, inertia: bool = True) -> tuple[sp.Symbol, ...]:
        """``(s, v, q...)`` with inertia, ``(s, q...)`` without."""
        names = ("s", "v", *self.state) if inertia else ("s", *self.state)
        return tuple(self.symbols[n] for n in names)

    # -- the field -------------------------------------------------------------
    def field(self, inertia: bool = True) -> tuple[sp.Expr, ...]:
        """``(ds/dt, dv/dt, dq/dt...)``; without inertia ``(ds/dt, dq/dt...)`` with v from force balance.

        Raises
        ------
        ModelError
            Without inertia, when ``k s = F(v, q)`` has no unique explicit solution for v.
        """
        S = self.symbols
        s, v, k, m, V = (S[n] for n in ("s", "v", "k", "m", "V"))
        if inertia:
            return (V - v, (k * s - self.friction) / m, *self.evolution)
        vq = self.quasistatic_velocity()
        if vq is None:
            raise ModelError(f"model {self.name!r}: k s = F(v, q) has no unique explicit solution for v")
        return self._quasistatic_field

    @cached_property
    def _quasistatic_field(self) -> tuple[sp.Expr, ...]:
        v, vq = self.symbols["v"], self.quasistatic_velocity()
        return (self.symbols["V"] - vq, *(g.subs(v, vq) for g in self.evolution))

    def quasistatic_velocity(self) -> sp.Expr | None:
        """The v solving ``k s = F(v, q)`` (the ``m = 0`` reduction), or None when sympy finds no unique one.

        Solved once per model (the model is immutable).
        """
        return self._quasistatic_velocity

    @cached_property
    def _quasistatic_velocity(self) -> sp.Expr | None:
        S = self.symbols
        try:
            sol = sp.solve(sp.Eq(S["k"] * S["s"], self.friction), S["v"])
        except NotImplementedError:
            return None
        return sp.simplify(sol[0]) if len(sol) == 1 else None

    def static_friction(self) -> sp.Expr:
        """``F(0, q)``: the friction a stuck slider must overcome (N)."""
        return self.friction.subs(self.symbols["v"], 0)

    @cached_property
    def can_stick(self) -> bool:
        """True when ``F(0, q)`` is finite, so the slider can stop and stay (a stick phase)."""
        F0 = self.static_friction()
        return not F0.has(sp.zoo, sp.oo, -sp.oo, sp.nan)

    # -- values ----------------------------------------------------------------
    def values(self, preset: str | None = None, **overrides: float) -> ModelParams:
        """Parameter values: the defaults, then ``preset``, then ``overrides`` (validated)."""
        base = {p.name: p.value for p in self.parameters}
        if preset is not None:
            if preset not in self.presets:
                known = ", ".join(self.presets) or "none"
                raise ParameterError(f"model {self.name!r} has no preset {preset!r}; its presets: {known}")
            base.update(self.presets[preset])
        base.update(overrides)
        return ModelParams(self, base)
