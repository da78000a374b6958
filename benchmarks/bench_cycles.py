#!/usr/bin/env python3
"""The bistable window at k = 800 N/m by continuation of cycles against the brute-force benchmark.

Both in one run, on the same machine:

- ``granfric.continue_cycles``: shooting on v = V (compiled DOP853 on the variational
  equations with saltations) and pseudo-arclength continuation in V from the Hopf point through
  the grazing and the fold of cycles, over [0.9, 1.02] V_H; best of ``--repeat`` (warm kernels);
- ``benchmarks/hysteresis_window.py`` (continuation of long RK4 runs plus bisection of the last
  one that still sticks), with the run lengths of ``--lengths`` and no jump comparison.

Printed: V_H, the grazing point, V_F and the window from the continuation; the benchmark's
V_upper for each run length; the wall times and their ratio.

Run:

    python benchmarks/bench_cycles.py                 # brute force with T = 80 s
    python benchmarks/bench_cycles.py --lengths 80,240
"""
from __future__ import annotations

import argparse
import contextlib
import io
import os
import re
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

import hysteresis_window

from granfric import continue_cycles, preset


def continuation(k: float, repeat: int):
    p = preset("dry", k=k)
    best, res = float("inf"), None
    for _ in range(repeat):
        t0 = time.perf_counter()
        res = continue_cycles(p, "V", 0.909e-4, 1.031e-4, progress=False)
        best = min(best, time.perf_counter() - t0)
    return res, best


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--k", type=float, default=800.0, help="spring stiffness, N/m (default 800)")
    ap.add_argument("--lengths", default="80", help="run lengths of the brute-force benchmark, s (default 80)")
    ap.add_argument("--repeat", type=int, default=3, help="continuation: best of N (default 3)")
    args = ap.parse_args(argv)
    print(f"load average {os.getloadavg()[0]:.2f}")
    continuation(args.k, 1)  # load the kernels
    res, t_cont = continuation(args.k, args.repeat)
    sp = {s.type: s for s in res.special_points}
    VH, VG, VF = sp["hopf"].value, sp["grazing"].value, sp["fold"].value
    print(f"continuation: {res.stats['points']} cycles, {res.stats['engine_runs']} engine runs, {t_cont:.2f} s "
          f"(best of {args.repeat})")
    print(f"  V_H = {VH:.12e} m/s, grazing V_G = {VG:.12e} m/s, fold V_F = {VF:.12e} m/s")
    print(f"  window V_F - V_H = {VF - VH:.6e} m/s = {(VF - VH) / VH:.6e} V_H; V_F - V_G = {VF - VG:.3e} m/s")
    out = io.StringIO()
    t0 = time.perf_counter()
    with contextlib.redirect_stdout(out):
        rc = hysteresis_window.main(["--k", str(args.k), "--lengths", args.lengths, "--no-jump"])
    t_brute = time.perf_counter() - t0
    if rc != 0:
        print(out.getvalue())
        return rc
    for line in out.getvalue().splitlines():
        m = re.search(r"T = +([0-9.]+) s: \[V_H, V_upper\] = \[([0-9.e+-]+), ([0-9.e+-]+)\]", line)
        if m:
            Vu = float(m.group(3))
            print(f"brute force T = {m.group(1)} s: V_upper = {Vu:.9e} m/s, {(Vu - VF) / VF:+.2e} from V_F")
    print(f"brute force (lengths {args.lengths} s): {t_brute:.1f} s; continuation {t_cont:.2f} s: "
          f"{t_brute / t_cont:.0f}x faster; load average {os.getloadavg()[0]:.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
