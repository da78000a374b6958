"""Loading scenes: from a built-in name, a file or TOML text, and with overrides re-validated."""
from __future__ import annotations

import tomllib
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from granfric.model.params import ParameterError
from granfric.scenes.builtin import SceneError, resolve_scene
from granfric.scenes.parse import build_scene
from granfric.scenes.schema import Scene

__all__ = ["load_scene", "scene_from_text", "with_overrides"]


def load_scene(path_or_name: str | Path) -> Scene:
    """Load and validate a scene.

    Parameters
    ----------
    path_or_name : str or Path
        A built-in scene name (``"f2"``, also ``"fig:f2"``) or the path of a
        TOML file.

    Returns
    -------
    Scene

    Raises
    ------
    SceneError
        TOML syntax error (with line and column), unknown table or key (named,
        with the valid keys), missing or wrongly typed value, non-positive
        duration.
    ParameterError
        A parameter value outside its physical range.
    """
    path, source = resolve_scene(path_or_name)
    text = path.read_text(encoding="utf-8")
    return scene_from_text(text, source=source, default_name=path.stem)


def scene_from_text(text: str, *, source: str = "<string>", default_name: str = "scene") -> Scene:
    """Parse and validate a scene from TOML text (see :func:`load_scene`).

    Parameters
    ----------
    text : str
        The TOML text.
    source : str
        Label of the text in error messages (a path, ``builtin:NAME``).
    default_name : str
        The scene's name when ``[scene] name`` is not given.
    """
    try:
        raw = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise SceneError(f"{source}: TOML syntax error: {exc}") from None
    return build_scene(raw, source=source, default_name=default_name, text=text)


def with_overrides(scene: Scene, overrides: Mapping[str, Any] | None) -> Scene:
    """A copy of ``scene`` with overrides applied and re-validated.

    Parameters
    ----------
    scene : Scene
    overrides : mapping or None
        Keys are parameter names of the scene's model (``"k"``, ``"V"``, ...; SI) or
        ``"table.key"`` for any other scene value (``"run.t_end"``,
        ``"initial.dz"``).  Overriding ``V`` also sets a constant drive's
        velocity.

    Raises
    ------
    ParameterError
        An unknown parameter name (the valid ones are listed).
    SceneError
        ``V`` in a scene with ``[drive] steps``, or an override that fails
        validation.
    """
    if not overrides:
        return scene
    raw = {t: dict(body) for t, body in scene.raw.items()}
    names = tuple(scene.params.as_dict())
    for key, val in overrides.items():
        if "." in key:
            table, _, sub = key.partition(".")
            raw.setdefault(table, {})[sub] = val
            continue
        if key not in names:
            raise ParameterError(f"unknown parameter {key!r}; valid parameters: {', '.join(names)}"
                                 " (or table.key for a scene value, e.g. run.t_end)")
        if key == "V" and "steps" in raw.get("drive", {}):
            raise SceneError(f"{scene.source}: V cannot be overridden in a scene with [drive] steps")
        if key == "V" and "V" in raw.get("drive", {}):
            raw["drive"].pop("V")
        raw.setdefault("params", {})[key] = val
    return build_scene(raw, source=scene.source, default_name=scene.name, text=scene.text)
