"""Structural checks of a :class:`~granfric.model.spec.Model`, each failing with one line naming the culprit."""
from __future__ import annotations

from typing import Any

import sympy as sp

from granfric.model.errors import ModelError, ParameterError
from granfric.model.expr import FUNCTIONS, ExpressionError, check_bounded

Model = Any   # granfric.model.spec.Model, which imports this module
__all__ = ["RESERVED", "SLIDER", "ModelError", "check_model"]

#: the slider's own parameters, common to every model: name -> (unit, description)
SLIDER: dict[str, tuple[str, str]] = {
    "m": ("kg", "slider mass (0 = quasi-static)"),
    "k": ("N/m", "spring stiffness"),
    "V": ("m/s", "drive velocity"),
}
#: names a model may not declare: the universal state and the slider's parameters, and time
RESERVED = ("s", "v", "t", *SLIDER)


def _fail(model: Model, text: str):
    raise ModelError(f"model {model.name!r}: {text}")


def _check_names(model: Model) -> None:
    seen: set[str] = set()
    for kind, names in (("state variable", model.state), ("parameter", [p.name for p in model.parameters])):
        for name in names:
            if not name.isidentifier():
                _fail(model, f"{kind} name {name!r} is not an identifier")
            if name in RESERVED:
                _fail(model, f"{kind} {name!r} clashes with the spring-slider symbol {name!r} "
                             f"(reserved: {', '.join(RESERVED)})")
            if name in FUNCTIONS:
                _fail(model, f"{kind} {name!r} clashes with the function {name}()")
            if name in seen:
                _fail(model, f"{name!r} is declared twice")
            seen.add(name)
    if not model.state:
        _fail(model, "state lists no internal state variable")


def _check_expressions(model: Model) -> None:
    S = model.symbols
    if len(model.evolution) != len(model.state):
        _fail(model, f"{len(model.state)} state variables but {len(model.evolution)} evolution laws")
    allowed = set(S.values())
    named = [("friction", model.friction), *zip(model.state, model.evolution)]
    for what, expr in named:
        if not isinstance(expr, sp.Expr):
            _fail(model, f"equation {what!r} is not a sympy expression")
        extra = expr.free_symbols - allowed
        if extra:
            _fail(model, f"equation {what!r} uses unknown symbols {', '.join(sorted(map(str, extra)))}")
        try:
            check_bounded(expr)
        except ExpressionError as exc:
            _fail(model, f"equation {what!r}: {exc}")
    if S["s"] in model.friction.free_symbols:
        _fail(model, "the friction F(v, q) must not depend on the spring stretch s")
    if S["v"] not in model.friction.free_symbols:
        _fail(model, "the friction must depend on the slider velocity v (else the slider has no dynamics in v)")


def _check_values(model: Model) -> None:
    for p in model.parameters:
        try:
            p.check(p.value)
        except ParameterError as exc:
            _fail(model, f"default value: {exc}")
    by_name = {p.name: p for p in model.all_parameters}
    for pname, values in model.presets.items():
        for name, value in values.items():
            if name not in by_name:
                _fail(model, f"preset {pname!r} sets unknown parameter {name!r}")
            try:
                by_name[name].check(value)
            except ParameterError as exc:
                _fail(model, f"preset {pname!r}: {exc}")
    for var, bounds in model.ranges.items():
        if var not in model.state:
            _fail(model, f"range given for {var!r}, which is not a state variable")
        if len(bounds) != 2:
            _fail(model, f"range of {var!r} needs two bounds [low, high]")


def check_model(model: Model) -> None:
    """Raise :class:`~granfric.model.spec.ModelError` at the first structural defect of ``model``."""
    _check_names(model)
    _check_expressions(model)
    _check_values(model)
