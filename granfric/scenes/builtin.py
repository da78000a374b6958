"""The built-in scenes: where they are, their names, their text (a light module: no numerics).

``granfric scenes`` lists them without importing an integrator.
"""
from __future__ import annotations

import tomllib
from pathlib import Path

from granfric.model.errors import GranfricError

__all__ = ["SCENE_DIR", "SceneError", "builtin_scenes", "resolve_scene", "scene_text"]

#: directory of the built-in scenes
SCENE_DIR = Path(__file__).parent


class SceneError(GranfricError, ValueError):
    """A scene file is malformed: bad TOML, unknown key, missing or bad value."""


def builtin_scenes() -> list[tuple[str, str, str | None]]:
    """The built-in scenes as ``(name, description, figure label)``, sorted by figure.

    Reads the ``[scene]`` tables only (fast); :func:`load_scene` validates.
    """
    out = []
    for path in SCENE_DIR.glob("*.toml"):
        head = tomllib.loads(path.read_text(encoding="utf-8")).get("scene", {})
        out.append((head.get("name", path.stem), head.get("description", ""), head.get("figure")))

    return sorted(out, key=lambda item: _natural(item[0]))


def _natural(name: str):
    """Sort key: f1, f2, ..., f12, then names without a number."""
    digits = "".join(ch for ch in name if ch.isdigit())
    return (int(digits) if digits else 1000, name)


def resolve_scene(path_or_name: str | Path) -> tuple[Path, str]:
    """The file of a scene and its source label (``builtin:NAME`` or the path).

    Raises
    ------
    SceneError
        For a missing file, or an unknown built-in name (the built-in names are listed).
    """
    p = Path(path_or_name)
    if isinstance(path_or_name, Path) or p.suffix == ".toml" or p.exists() or "/" in str(path_or_name):
        if not p.is_file():
            raise SceneError(f"scene file {str(p)!r} does not exist")
        return p, str(p)
    name = str(path_or_name)
    if name.startswith("fig:"):
        name = name[4:]
    cand = SCENE_DIR / f"{name}.toml"
    if not cand.is_file():
        names = sorted((q.stem for q in SCENE_DIR.glob("*.toml")), key=_natural)
        raise SceneError(
            f"unknown scene {str(path_or_name)!r}; built-in scenes: {', '.join(names)} "
            "(or give the path of a .toml file)"
        )
    return cand, f"builtin:{name}"


def scene_text(path_or_name: str | Path) -> str:
    """The TOML text of a scene (built-in name or path), e.g. to copy and edit."""
    path, _ = resolve_scene(path_or_name)
    return path.read_text(encoding="utf-8")
