#!/usr/bin/env python3
"""Warm wall time of the README's ``granfric cycles`` branches, this tree against another checkout.

Each command runs as a fresh process ``--repeat`` times in a row (default 2) and the last run is
reported: the first of a row loads what the one before it left (kernels and numba caches in
``GRANFRIC_CACHE_DIR``).  With ``--before DIR`` (a checkout of another revision, e.g.
``git archive main | tar -x -C /tmp/base``) each command runs on both trees in turn in the same
session, and the ratio before/after of the wall times is printed with the engine runs of each and
the relative difference of every special point's parameter value.

Commands:

- ``granfric cycles dry --set k=800 --param V --from 9e-5 --to 1.03e-4 --json``
- ``granfric cycles lab --model rate-state-ageing --set k=566.3 --param V --from 1.1505e-3 --to 1.1525e-3 --json``

Run:

    python benchmarks/bench_cycles_cli.py
    python benchmarks/bench_cycles_cli.py --before /tmp/base --repeat 2
"""
from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
CASES = {
    "dry k=800": ["cycles", "dry", "--set", "k=800", "--param", "V", "--from", "9e-5", "--to", "1.03e-4", "--json"],
    "ageing k=566.3": ["cycles", "lab", "--model", "rate-state-ageing", "--set", "k=566.3", "--param", "V",
                       "--from", "1.1505e-3", "--to", "1.1525e-3", "--json"],
}


def run(tree: Path, args: list[str], repeat: int) -> tuple[float, dict]:
    """Wall time (s) of the last of ``repeat`` fresh processes of ``granfric <args>`` on ``tree``, and its JSON."""
    env = dict(os.environ, PYTHONPATH=str(tree))
    wall, out = 0.0, ""
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = subprocess.run([sys.executable, "-m", "granfric.cli", *args], env=env, cwd=tree, check=True,
                             capture_output=True, text=True).stdout
        wall = time.perf_counter() - t0
    return wall, json.loads(out)


def specials(d: dict) -> dict[str, float]:
    """``{type: value}`` of the special points (the first of each type)."""
    out: dict[str, float] = {}
    for sp in d["special_points"]:
        out.setdefault(sp["type"], sp["value"])
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--before", type=Path, default=None, help="a checkout of the revision to compare against")
    ap.add_argument("--repeat", type=int, default=2, help="runs in a row per command; the last is reported")
    args = ap.parse_args(argv)
    print(f"load average {os.getloadavg()[0]:.2f}; GRANFRIC_CACHE_DIR={os.environ.get('GRANFRIC_CACHE_DIR')}")
    for label, cmd in CASES.items():
        after_t, after = run(ROOT, cmd, args.repeat)
        line = f"{label}: this tree {after_t:.2f} s wall, {after['stats']['engine_runs']} engine runs"
        if args.before is not None:
            before_t, before = run(args.before.resolve(), cmd, args.repeat)
            after_t, after = run(ROOT, cmd, args.repeat)
            cb, ca = before["wall_time"], after["wall_time"]
            line = (f"{label}: before {before_t:.2f} s ({before['stats']['engine_runs']} engine runs, continuation "
                    f"{cb:.2f} s), after {after_t:.2f} s ({after['stats']['engine_runs']} engine runs, continuation "
                    f"{ca:.2f} s): ratio before/after {before_t / after_t:.2f} wall, {cb / ca:.2f} continuation")
            sb, sa = specials(before), specials(after)
            line += "".join(f"\n  {k}: {sa[k]:.13e} (relative change {sa[k] / sb[k] - 1:+.1e})"
                            for k in sa if k in sb)
        else:
            line += "".join(f"\n  {k}: {v:.13e}" for k, v in specials(after).items())
        print(line)
    print(f"load average {os.getloadavg()[0]:.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
