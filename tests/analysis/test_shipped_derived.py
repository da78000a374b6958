"""The generated modules shipped with the package (``granfric/analysis/derived``) are current and are what the
generator derives from the sympy model now.

A first command on an empty cache copies a shipped module instead of deriving it
(:func:`granfric.analysis.generated.shipped_text`); these tests fail after an edit of a model file or of the
generator until ``make derived`` has written the modules again.
"""
from __future__ import annotations

import subprocess
import sys
from pathlib import Path

from granfric import preset
from granfric.analysis import generated
from granfric.analysis.stability import stability_report

ROOT = Path(__file__).resolve().parents[2]


def test_every_shipped_module_is_used_and_every_module_the_first_commands_need_is_shipped():
    run = subprocess.run([sys.executable, str(ROOT / "tools" / "ship_derived.py"), "--check"],
                         capture_output=True, text=True, timeout=600)
    assert run.returncode == 0, run.stdout[-3000:] + run.stderr[-2000:]
    assert ", 0 problems" in run.stdout


def test_the_shipped_modules_of_the_paper_model_are_a_fresh_derivation(tmp_path, monkeypatch):
    monkeypatch.setenv("GRANFRIC_CACHE_DIR", str(tmp_path))
    monkeypatch.setattr(generated, "SHIPPED", tmp_path / "nothing-shipped")
    generated.clear_memory()
    try:
        stability_report(preset("dry"))
    finally:
        generated.clear_memory()
    made = sorted((tmp_path / generated.SUBDIR).glob("*.py"))
    assert len(made) >= 5, made
    for path in made:
        shipped = ROOT / "granfric" / "analysis" / "derived" / f"{path.stem}.pygen"
        assert shipped.is_file(), f"{path.name} is not shipped: run make derived"
        assert path.read_text(encoding="utf-8") == shipped.read_text(encoding="utf-8"), path.name
