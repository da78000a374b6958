"""The base of granfric's errors, and the error a bad model raises (no heavy imports: the command line
catches them at start-up).

Every error granfric raises on purpose derives from :class:`GranfricError` and
carries a one-line message meant for the user (it names the bad value and what
is allowed).  Each also derives from the builtin exception that says what kind
of failure it is: ``ValueError`` for bad input (:class:`ModelError`,
:class:`granfric.ParameterError`, :class:`granfric.SceneError`, ...),
``RuntimeError`` for a computation that could not finish (a cycle not found,
an export that failed), ``ArithmeticError`` for an enclosure that cannot be
certified.
"""
from __future__ import annotations

__all__ = ["GranfricError", "ModelError", "ParameterError"]


class GranfricError(Exception):
    """Base of every error granfric raises on purpose; the message is one line for the user."""


class ModelError(GranfricError, ValueError):
    """A model (file or object) is not valid; the message names the key or expression."""


class ParameterError(GranfricError, ValueError):
    """A parameter is unknown, non-finite or outside its allowed range."""
