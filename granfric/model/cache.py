"""On-disk cache of symbolic derivations.

A derivation is stored as a pickle under ``$GRANFRIC_CACHE_DIR`` (default
``~/.cache/granfric``), in a file named after the derivation and a
*fingerprint*: the SHA-256 of the source of the modules that define the model
and its derivations (:data:`FINGERPRINT_MODULES`) and of the sympy version.
Editing the model therefore invalidates every cached result; stale files are
simply never read again.  Set ``GRANFRIC_CACHE_DIR=off`` to disable the cache.
"""
from __future__ import annotations

import hashlib
import importlib.util
import os
import pickle
import tempfile
from collections.abc import Callable
from importlib.metadata import version
from pathlib import Path

__all__ = ["FINGERPRINT_MODULES", "cache_dir", "cached", "clear_memory", "fingerprint"]

#: modules whose source determines the derived expressions
FINGERPRINT_MODULES = ("granfric.model.equations", "granfric.model.derivation", "granfric.model.cache",
                       "granfric.model.params")

_memory: dict[str, object] = {}


def cache_dir() -> Path | None:
    """Directory of the on-disk cache, or None when disabled."""
    env = os.environ.get("GRANFRIC_CACHE_DIR")
    if env and env.lower() == "off":
        return None
    return Path(env) if env else Path.home() / ".cache" / "granfric"


def fingerprint(extra: str = "") -> str:
    """SHA-256 (16 hex digits) of the model sources, the sympy version and ``extra``."""
    h = hashlib.sha256()
    for name in FINGERPRINT_MODULES:
        spec = importlib.util.find_spec(name)
        assert spec is not None and spec.origin
        h.update(Path(spec.origin).read_bytes())
    h.update(version("sympy").encode())
    h.update(extra.encode())
    return h.hexdigest()[:16]


def clear_memory() -> None:
    """Forget the in-process copies (the disk cache is untouched)."""
    _memory.clear()


def cached(name: str, compute: Callable[[], object]):
    """Return ``compute()``, memoised in memory and on disk under ``name`` + fingerprint."""
    key = f"{name}-{fingerprint()}"
    if key in _memory:
        return _memory[key]
    d = cache_dir()
    path = d / f"{key}.pkl" if d else None
    if path is not None and path.exists():
        try:
            with path.open("rb") as fh:
                value = pickle.load(fh)
            _memory[key] = value
            return value
        except Exception:  # corrupt or incompatible file: recompute and overwrite
            pass
    value = compute()
    _memory[key] = value
    if path is not None:
        try:
            path.parent.mkdir(parents=True, exist_ok=True)
            fd, tmp = tempfile.mkstemp(dir=path.parent, suffix=".tmp")
            with os.fdopen(fd, "wb") as fh:
                pickle.dump(value, fh)
            os.replace(tmp, path)
        except OSError:  # read-only home etc.: the cache is an optimisation only
            pass
    return value
