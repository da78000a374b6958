"""Run code in a fresh interpreter and see which heavy libraries it loaded (import hygiene tests)."""
from __future__ import annotations

import subprocess
import sys

#: the libraries a light code path must not load
HEAVY = ("numpy", "sympy", "scipy", "numba", "matplotlib")
_MARK = "LOADED="


def loaded_after(code: str, *argv: str, heavy: tuple[str, ...] = HEAVY) -> tuple[list[str], str]:
    """The libraries of ``heavy`` in ``sys.modules`` after ``code`` ran in a new process, and what it printed.

    ``argv`` becomes ``sys.argv[1:]`` of that process.  A failing ``code`` fails the test
    (``CalledProcessError`` with its stderr).
    """
    probe = f"\nimport sys as _s\nprint({_MARK!r} + ','.join(m for m in {heavy!r} if m in _s.modules))\n"
    out = subprocess.run([sys.executable, "-c", code + probe, *argv], capture_output=True, text=True,
                         check=True).stdout
    printed, _, last = out.rstrip("\n").rpartition(_MARK)
    return [m for m in last.split(",") if m], printed
