#!/usr/bin/env python3
"""How fast the command line answers: wall time of fresh processes as ratios to ``python -c "import argparse"``.

Each command runs as a new process, best of ``--repeat`` runs (the machine is
shared: read the ratios within this one run, not the seconds).  The derivation
cache is a fresh temporary directory (``--cache-dir`` to use another), warmed by
one untimed run of each command, so ``stability`` is timed from a warm cache:
derivations and generated numeric modules on disk, no sympy import.

Targets: ``granfric --help`` and ``granfric scenes`` at most 5x the baseline,
``granfric stability dry --json`` under 0.6 s wall from a warm cache.

Usage: python benchmarks/bench_cli.py [--repeat 7] [--cache-dir DIR]
"""
from __future__ import annotations

import argparse
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

#: (label, command after the interpreter, target: ("ratio", x) or ("seconds", s) or None)
CASES = [
    ('python -c "import argparse" (baseline)', ["-c", "import argparse"], None),
    ('python -c "import numpy"', ["-c", "import numpy"], None),
    ('python -c "import numpy, sympy" (floor of any sympy route)', ["-c", "import numpy, sympy"], None),
    ("granfric --help", ["granfric", "--help"], ("ratio", 5.0)),
    ("granfric scenes", ["granfric", "scenes"], ("ratio", 5.0)),
    ("granfric stability --help", ["granfric", "stability", "--help"], ("ratio", 5.0)),
    ("granfric stability dry --json (warm cache)", ["granfric", "stability", "dry", "--json"], ("seconds", 0.6)),
    ("granfric stability wet --set m=0 (warm cache)", ["granfric", "stability", "wet", "--set", "m=0"], None),
]


def _argv(cmd: list[str]) -> list[str]:
    """The console script next to the interpreter when there is one, else ``python -m granfric``."""
    if cmd[0] != "granfric":
        return [sys.executable, *cmd]
    script = Path(sys.executable).with_name("granfric")
    return [str(script), *cmd[1:]] if script.exists() else [sys.executable, "-m", "granfric", *cmd[1:]]


def _run(argv: list[str], env: dict) -> float:
    t0 = time.perf_counter()
    subprocess.run(argv, env=env, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    return time.perf_counter() - t0


def _verdict(target, best: float, base: float) -> str:
    if target is None:
        return ""
    kind, limit = target
    value = best / base if kind == "ratio" else best
    unit = "x" if kind == "ratio" else " s"
    return f"{'ok' if value <= limit else 'MISSED'} (target <= {limit:g}{unit})"


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=7, help="runs per command; the best is kept (default 7)")
    ap.add_argument("--cache-dir", help="derivation cache to use (default: a fresh temporary directory)")
    a = ap.parse_args()
    tmp = None if a.cache_dir else tempfile.mkdtemp(prefix="granfric-bench-cli-")
    env = dict(os.environ, GRANFRIC_CACHE_DIR=a.cache_dir or tmp)
    try:
        cold = _run(_argv(CASES[6][1]), env)  # fills the cache: derivations and generated modules
        rows = []
        for label, cmd, target in CASES:
            argv = _argv(cmd)
            _run(argv, env)
            rows.append((label, min(_run(argv, env) for _ in range(a.repeat)), target))
    finally:
        if tmp:
            shutil.rmtree(tmp, ignore_errors=True)
    base = rows[0][1]
    width = max(len(r[0]) for r in rows)
    print(f"{'command':<{width}}  {'best (s)':>8}  {'ratio':>6}")
    for label, best, target in rows:
        print(f"{label:<{width}}  {best:8.3f}  {best / base:5.1f}x  {_verdict(target, best, base)}")
    print(f"first run of granfric stability dry --json on {'the given' if a.cache_dir else 'an empty'} cache: "
          f"{cold:.2f} s (derivation and module generation, once per model fingerprint)")
    print(f"best of {a.repeat} runs each; PYTHONDONTWRITEBYTECODE={os.environ.get('PYTHONDONTWRITEBYTECODE', '')!r}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
