"""Benchmark: the first answer of each main command on an empty cache, and again on the cache it left.

Run:  python benchmarks/bench_first_answer.py [--only NAME ...]

Each command runs as a new user would type it (the ``granfric`` console script
of this interpreter, a fresh process), twice:

- *cold*: ``GRANFRIC_CACHE_DIR`` (derivations, generated kernel modules and
  their numba caches) and ``NUMBA_CACHE_DIR`` (numba's cache of the package's
  own compiled functions, the engine's driver and steppers) both set to new,
  empty directories, one pair per command, so no command profits from
  another's compiled code;
- *warm*: the same command again with the same two directories.

Printed: wall seconds of each process, the ratio cold/warm, and the load
average (the machine is shared: read the times with it).  Nothing is asserted.
"""
from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

#: the commands of the first-answer targets, as typed after ``granfric``
COMMANDS = {
    "stability": ["stability", "dry"],
    "simulate": ["simulate", "f2", "--json"],
    "simulate --model": ["simulate", "lab", "--model", "rate-state-ageing", "--set", "k=450", "--t-end", "200",
                         "--json"],
    "hopf": ["hopf", "dry", "--v-min", "1e-6", "--v-max", "1e-2", "--n", "100", "--json"],
    "cycles": ["cycles", "dry", "--set", "k=800", "--param", "V", "--from", "9e-5", "--to", "1.03e-4", "--json"],
    "cycles --model": ["cycles", "lab", "--model", "rate-state-ageing", "--set", "V=3e-3", "--set", "k=949.05",
                       "--json"],
    "phase": ["phase", "dry", "--v-min", "1e-5", "--v-max", "1e-2", "--k-min", "10", "--k-max", "1e4", "--n", "8",
              "--json", "--no-progress"],
    "phase --model": ["phase", "lab", "--model", "rate-state-ageing", "--v-min", "1e-7", "--v-max", "1e-5",
                      "--k-min", "100", "--k-max", "2500", "--n", "8", "--json", "--no-progress"],
}


def _script() -> str:
    """The console script beside this interpreter (a venv's ``bin/granfric``)."""
    path = Path(sys.executable).with_name("granfric")
    if not path.exists():
        raise SystemExit(f"no granfric console script beside {sys.executable}: run from the project's venv")
    return str(path)


def _time(args: list[str], cache: Path, numba_cache: Path) -> float:
    """Wall seconds of one fresh ``granfric ARGS`` process with the two cache directories."""
    env = {**os.environ, "GRANFRIC_CACHE_DIR": str(cache), "NUMBA_CACHE_DIR": str(numba_cache)}
    t0 = time.perf_counter()
    cp = subprocess.run([_script(), *args], env=env, capture_output=True, text=True, check=False)
    wall = time.perf_counter() - t0
    if cp.returncode != 0:
        raise RuntimeError(f"granfric {' '.join(args)} failed ({cp.returncode}):\n{cp.stderr[-3000:]}")
    return wall


def main(argv: list[str] | None = None) -> None:
    """Run every command cold and warm and print the table."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--only", nargs="+", choices=sorted(COMMANDS), help="these commands only")
    args = ap.parse_args(argv)
    names = args.only or list(COMMANDS)
    print(f"load average {' '.join(f'{x:.2f}' for x in os.getloadavg())} (1, 5, 15 min); {os.cpu_count()} cores")
    rows = []
    with tempfile.TemporaryDirectory(prefix="granfric-first-answer-") as top:
        for name in names:
            cache, numba_cache = Path(top) / f"{len(rows)}-cache", Path(top) / f"{len(rows)}-numba"
            cold = _time(COMMANDS[name], cache, numba_cache)
            warm = _time(COMMANDS[name], cache, numba_cache)
            rows.append((name, cold, warm, os.getloadavg()[0]))
            print(f"{name}: cold {cold:.1f} s, warm {warm:.2f} s (load {rows[-1][3]:.2f})", flush=True)
    print()
    print(f"{'command':18s} {'cold (s)':>9s} {'warm (s)':>9s} {'cold/warm':>10s} {'load':>6s}  granfric ...")
    for name, cold, warm, load in rows:
        print(f"{name:18s} {cold:9.1f} {warm:9.2f} {cold / warm:10.1f} {load:6.2f}  {' '.join(COMMANDS[name])}")


if __name__ == "__main__":
    main()
