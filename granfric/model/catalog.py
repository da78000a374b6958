"""Model files: TOML in, :class:`~granfric.model.spec.Model` out; the built-in models.

A model file (``granfric models --show rate-state-ageing`` prints one to copy)::

    name = "rate-state-ageing"
    summary = "Rate-and-state friction, Dieterich ageing law"
    reference = "Ruina (1983); Rice and Ruina (1983)"
    state = ["theta"]

    [parameters]
    sigma = { unit = "N", value = 1.0, gt = 0.0 }
    ...

    [equations]
    friction = "sigma*(mu0 + a*log(v/V0) + b*log(V0*theta/Dc))"
    theta = "1 - v*theta/Dc"

    [presets.lab]
    m = 0.01
    k = 1000.0
    V = 1e-6

Parameter keys: ``unit`` (required), ``value`` (required), ``min``/``max``
(inclusive bounds), ``gt``/``lt`` (exclusive bounds), ``description``.  An
optional ``[ranges]`` table gives the physical range of a state variable as two
expressions, e.g. ``z = ["0", "z_m"]``.  An optional ``time_scales`` list names the
slow time scales of the law in its parameters (s), beyond the linear ones at steady
sliding, e.g. ``time_scales = ["eta", "nu/k"]`` for ``lzh``; a phase diagram runs each
point for a number of the slowest of them (:func:`granfric.scenes.phase_plan.point_plan`).  Expressions are parsed by
:func:`granfric.model.expr.parse`, never evaluated as Python.
"""
from __future__ import annotations

import tomllib
from functools import cache
from pathlib import Path

import sympy as sp

from granfric.model.expr import ExpressionError, parse
from granfric.model.spec import Model, ModelError, Parameter

__all__ = ["BUILTIN_DIR", "builtin_models", "load_model", "model_from_toml"]

#: the directory of the built-in model files
BUILTIN_DIR = Path(__file__).with_name("models")

_TOP_KEYS = {"name", "summary", "reference", "state", "parameters", "equations", "presets", "ranges", "time_scales"}
_PARAM_KEYS = {"unit", "value", "min", "max", "gt", "lt", "description"}


def _err(where: str, text: str) -> ModelError:
    return ModelError(f"{where}: {text}")


def _number(where: str, key: str, value: object) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise _err(where, f"{key} must be a number, got {value!r}")
    return float(value)


def _bound(where: str, spec: dict, inclusive: str, exclusive: str) -> tuple[float | None, bool]:
    if inclusive in spec and exclusive in spec:
        raise _err(where, f"give {inclusive!r} or {exclusive!r}, not both")
    for key, open_ in ((inclusive, False), (exclusive, True)):
        if key in spec:
            return _number(where, key, spec[key]), open_
    return None, False


def _parameter(where: str, name: str, spec: object) -> Parameter:
    where = f"{where}: parameters.{name}"
    if not isinstance(spec, dict):
        raise _err(where, "must be a table such as { unit = \"N\", value = 1.0, min = 0.0 }")
    unknown = sorted(set(spec) - _PARAM_KEYS)
    if unknown:
        raise _err(where, f"unknown key {unknown[0]!r}; allowed: {', '.join(sorted(_PARAM_KEYS))}")
    if "value" not in spec:
        raise _err(where, "has no value (add value = ...)")
    if "unit" not in spec or not isinstance(spec["unit"], str):
        raise _err(where, "needs a unit string (\"1\" for a pure number)")
    low, low_open = _bound(where, spec, "min", "gt")
    high, high_open = _bound(where, spec, "max", "lt")
    return Parameter(name, spec["unit"], _number(where, "value", spec["value"]), low, high, low_open, high_open,
                     str(spec.get("description", "")))


def _expression(where: str, key: str, text: object, symbols: dict) -> sp.Expr:
    try:
        return parse(text, symbols)  # type: ignore[arg-type]
    except ExpressionError as exc:
        raise _err(where, f"equations.{key}: {exc}") from None


def _equations(where: str, data: dict, state: list[str], symbols: dict) -> tuple[sp.Expr, tuple[sp.Expr, ...]]:
    eqs = data.get("equations")
    if not isinstance(eqs, dict) or "friction" not in eqs:
        raise _err(where, "[equations] needs friction = \"...\" (the friction force F(v, q) in N)")
    extra = sorted(set(eqs) - {"friction", *state})
    if extra:
        raise _err(where, f"equations.{extra[0]} is an equation for {extra[0]!r}, which is not declared in state")
    missing = [q for q in state if q not in eqs]
    if missing:
        raise _err(where, f"state variable {missing[0]!r} has no equation (add {missing[0]} = \"...\" "
                          f"to [equations])")
    friction = _expression(where, "friction", eqs["friction"], symbols)
    return friction, tuple(_expression(where, q, eqs[q], symbols) for q in state)


def _presets(where: str, data: dict) -> dict[str, dict[str, float]]:
    raw = data.get("presets", {})
    if not isinstance(raw, dict):
        raise _err(where, "presets must be tables [presets.NAME]")
    out = {}
    for pname, values in raw.items():
        if not isinstance(values, dict):
            raise _err(where, f"presets.{pname} must be a table of parameter values")
        out[pname] = {key: _number(f"{where}: presets.{pname}", key, val) for key, val in values.items()}
    return out


def _ranges(where: str, data: dict, symbols: dict) -> dict[str, tuple[sp.Expr, sp.Expr]]:
    out = {}
    for var, pair in data.get("ranges", {}).items():
        if not (isinstance(pair, list) and len(pair) == 2):
            raise _err(where, f"ranges.{var} must be two expressions [\"low\", \"high\"]")
        out[var] = (_expression(where, f"ranges.{var}", str(pair[0]), symbols),
                    _expression(where, f"ranges.{var}", str(pair[1]), symbols))
    return out


def _time_scales(where: str, data: dict, symbols: dict) -> tuple[sp.Expr, ...]:
    raw = data.get("time_scales", [])
    if not (isinstance(raw, list) and all(isinstance(e, str) for e in raw)):
        raise _err(where, "time_scales must be a list of expressions [\"eta\", \"nu/k\", ...] (s)")
    return tuple(_expression(where, "time_scales", e, symbols) for e in raw)


def _header(where: str, data: dict) -> tuple[str, list[str]]:
    unknown = sorted(set(data) - _TOP_KEYS)
    if unknown:
        raise _err(where, f"unknown key {unknown[0]!r}; allowed: {', '.join(sorted(_TOP_KEYS))}")
    name, state = data.get("name"), data.get("state")
    if not isinstance(name, str) or not name:
        raise _err(where, "needs name = \"...\"")
    if not (isinstance(state, list) and state and all(isinstance(q, str) for q in state)):
        raise _err(where, "needs state = [\"q1\", ...], the model's internal state variables")
    return name, state


def model_from_toml(text: str, where: str = "<model>") -> Model:
    """Build a :class:`Model` from the text of a model file (see the module docstring).

    Raises
    ------
    ModelError
        One line naming the key or expression at fault, prefixed by ``where``.
    """
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise _err(where, f"not valid TOML: {exc}") from None
    name, state = _header(where, data)
    raw_params = data.get("parameters", {})
    if not isinstance(raw_params, dict):
        raise _err(where, "[parameters] must be a table")
    params = tuple(_parameter(where, pname, spec) for pname, spec in raw_params.items())
    # the symbols come from a skeleton model so that the expressions use the model's own symbols
    skeleton = _skeleton(where, name, tuple(state), params)
    symbols = skeleton.symbols
    friction, evolution = _equations(where, data, state, symbols)
    try:
        return Model(name=name, state=tuple(state), parameters=params, friction=friction, evolution=evolution,
                     presets=_presets(where, data), summary=str(data.get("summary", "")),
                     reference=str(data.get("reference", "")), ranges=_ranges(where, data, symbols),
                     time_scales=_time_scales(where, data, symbols), source=text)
    except ModelError as exc:
        raise _err(where, str(exc)) from None


def _skeleton(where: str, name: str, state: tuple[str, ...], params: tuple[Parameter, ...]) -> Model:
    v = sp.Symbol("v", real=True)
    try:
        return Model(name=name, state=state, parameters=params, friction=v, evolution=(sp.Integer(0),) * len(state))
    except ModelError as exc:
        raise _err(where, str(exc)) from None


def builtin_models() -> dict[str, Path]:
    """Name -> file of every built-in model."""
    return {p.stem: p for p in sorted(BUILTIN_DIR.glob("*.toml"), key=lambda p: p.stem)}


@cache
def _load_file(path: str, mtime: float) -> Model:
    return model_from_toml(Path(path).read_text(), where=Path(path).name)


def load_model(name_or_path: str | Path) -> Model:
    """The built-in model of that name, or the model file at that path.

    Raises
    ------
    ModelError
        For an unknown name (the built-ins are listed), a missing file, or a bad file.
    """
    text = str(name_or_path)
    builtins = builtin_models()
    if text in builtins:
        path = builtins[text]
    else:
        path = Path(text)
        if not path.is_file():
            raise ModelError(f"no built-in model or file {text!r}; built-in models: {', '.join(builtins)}")
    return _load_file(str(path.resolve()), path.stat().st_mtime)
