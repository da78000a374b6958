"""The error a bad model raises (no heavy imports: the command line catches it at start-up)."""
from __future__ import annotations

__all__ = ["ModelError"]


class ModelError(ValueError):
    """A model (file or object) is not valid; the message names the key or expression."""
