"""Typed values of one TOML table, checked with errors that name the table, the key and the bad value."""
from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any, TypeVar

from granfric.scenes.builtin import SceneError
from granfric.scenes.schema import TABLES

__all__ = ["Table", "check_tables"]

_Num = TypeVar("_Num", int, float)


def check_tables(raw: Mapping[str, Any], source: str,
                 tables: Mapping[str, Sequence[str]] = TABLES) -> None:
    """Every table and key of ``raw`` is in the schema ``tables`` (default
    :data:`~granfric.scenes.schema.TABLES`; a model file's: :func:`granfric.scenes.parse.table_keys`).

    Raises
    ------
    SceneError
        Naming the unknown table or key and listing the valid ones, or a
        table that is not a TOML table.
    """
    for table, body in raw.items():
        if table not in tables:
            raise SceneError(f"{source}: unknown table [{table}]; valid tables: "
                             + ", ".join(f"[{t}]" for t in tables))
        if not isinstance(body, dict):
            raise SceneError(f"{source}: [{table}] must be a table, got a {type(body).__name__}")
        for key in body:
            if key not in tables[table]:
                raise SceneError(f"{source}: unknown key {key!r} in [{table}]; valid keys: "
                                 + ", ".join(tables[table]))


@dataclass(frozen=True)
class Table:
    """One table of a scene file, with checked readers of its values.

    Parameters
    ----------
    source : str
        The scene's source label (file path or ``builtin:NAME``), the prefix of every error.
    name : str
        The table's name (``"run"`` for ``[run]``).
    body : mapping
        The table as parsed by :mod:`tomllib` (empty when the file has no such table).

    Notes
    -----
    Every reader takes a ``label`` (the key, or a part of it such as
    ``"steps time"``) and the value, and raises :class:`SceneError` naming
    ``[table] label`` and the value.
    """

    source: str
    name: str
    body: Mapping[str, Any] = field(default_factory=dict)

    def __contains__(self, key: str) -> bool:
        return key in self.body

    def get(self, key: str, default: Any = None) -> Any:
        """The raw value of ``key``, or ``default``."""
        return self.body.get(key, default)

    def error(self, msg: str) -> SceneError:
        """A :class:`SceneError` prefixed with the scene's source."""
        return SceneError(f"{self.source}: {msg}")

    def number(self, label: str, val: Any, *, positive: bool = False, nonneg: bool = False) -> float:
        """A finite number, optionally ``> 0`` or ``>= 0``."""
        self._check_number(label, val)
        return self._check_sign(label, float(val), positive, nonneg)

    def integer(self, label: str, val: Any, *, positive: bool = False) -> int:
        """An integer (a float with an integral value is accepted), optionally ``> 0``."""
        self._check_number(label, val)
        if not isinstance(val, int) and not float(val).is_integer():
            raise self.error(f"[{self.name}] {label} must be an integer, got {val!r}")
        return self._check_sign(label, int(val), positive, False)

    def optional_number(self, key: str, *, positive: bool = False) -> float | None:
        """:meth:`number` of ``key`` when the table has it, else None."""
        return self.number(key, self.body[key], positive=positive) if key in self.body else None

    def optional_integer(self, key: str, *, positive: bool = False) -> int | None:
        """:meth:`integer` of ``key`` when the table has it, else None."""
        return self.integer(key, self.body[key], positive=positive) if key in self.body else None

    def _check_number(self, label: str, val: Any) -> None:
        if isinstance(val, bool) or not isinstance(val, (int, float)):
            raise self.error(f"[{self.name}] {label} must be a number, got {val!r}")

    def _check_sign(self, label: str, val: _Num, positive: bool, nonneg: bool) -> _Num:
        where = f"[{self.name}] {label}"
        if not math.isfinite(val):
            raise self.error(f"{where} must be finite, got {val!r}")
        if positive and not val > 0:
            raise self.error(f"{where} must be > 0, got {val!r}")
        if nonneg and not val >= 0:
            raise self.error(f"{where} must be >= 0, got {val!r}")
        return val

    def boolean(self, label: str, val: Any) -> bool:
        """``true`` or ``false``."""
        if not isinstance(val, bool):
            raise self.error(f"[{self.name}] {label} must be true or false, got {val!r}")
        return val

    def string(self, label: str, val: Any, choices: Sequence[str] | None = None) -> str:
        """A string, one of ``choices`` when given."""
        if not isinstance(val, str):
            raise self.error(f"[{self.name}] {label} must be a string, got {val!r}")
        if choices is not None and val not in choices:
            raise self.error(f"[{self.name}] {label} = {val!r} is not valid; valid values: {', '.join(choices)}")
        return val

    def number_list(self, label: str, val: Any) -> tuple[float, ...]:
        """A number or a non-empty list of numbers, as a tuple (each checked by :meth:`number`)."""
        items = val if isinstance(val, list) else [val]
        if not items:
            raise self.error(f"[{self.name}] {label} must not be empty")
        return tuple(self.number(label, x) for x in items)

    def string_list(self, label: str, val: Any, choices: Sequence[str]) -> tuple[str, ...]:
        """A list of strings, each one of ``choices``."""
        if not isinstance(val, list):
            raise self.error(f"[{self.name}] {label} must be a list of strings, got {val!r}")
        return tuple(self.string(label, x, choices) for x in val)
