"""Benchmark of ``method="auto"`` on a long non-stiff run: what it picks, and what that costs.

Run:  python benchmarks/bench_auto.py [--t-end 2000] [--preset dry]

The case: ``simulate(preset("dry"), 2000.0)``, about 1050 stick-slip cycles,
stiffness ratio ~1e3 (non-stiff), so ``auto`` picks the explicit adaptive
DOP853 (scipy, a Python call per field evaluation).  The compiled fixed-step
RK4 at its default step takes about 3.6e7 steps (``max_steps`` raised to
1e8).  Printed: the method ``auto`` chose and its reason, wall time and steps
of each, the ratio of wall times measured in the same process, and the
agreement of the two (number of slips, mean stick-slip period over the second
half, relative difference).  A ratio above 1 is the cost that a choice by
stiffness alone leaves on the table; a compiled adaptive method changes the
options.
"""
from __future__ import annotations

import argparse
import os
import time

from granfric import preset, simulate, summarize

#: step budget of the fixed-step run (the default 1e7 stops a 2000 s dry run at ~553 s)
RK4_MAX_STEPS = 10**8


def _timed(params, t_end: float, method: str, **kw):
    """``(result, wall seconds)`` of one run."""
    t0 = time.perf_counter()
    r = simulate(params, t_end, method=method, **kw)
    return r, time.perf_counter() - t0


def main(argv=None) -> None:
    """Run the comparison and print it."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--t-end", type=float, default=2000.0, help="simulated time (s)")
    ap.add_argument("--preset", default="dry", help="parameter preset")
    args = ap.parse_args(argv)
    p = preset(args.preset)
    simulate(p, 1.0, method="rk4")                           # compile / load the kernels first
    print(f"load average {os.getloadavg()[0]:.2f}; {args.preset}, t_end = {args.t_end:g} s")
    auto, w_auto = _timed(p, args.t_end, "auto")
    rk4, w_rk4 = _timed(p, args.t_end, "rk4", max_steps=RK4_MAX_STEPS)
    print(f"auto -> {auto.stats['method']}: {auto.stats.get('auto_reason', '')}")
    for name, r, w in (("auto", auto, w_auto), ("rk4", rk4, w_rk4)):
        s = summarize(r)
        print(f"  {name:5s} ({r.stats['method']:6s}) {w:8.2f} s  {r.stats['n_steps']:>10d} steps  "
              f"{s['n_slips']:5d} slips in the window  period {s['period']!r} s")
    pa, pr = summarize(auto)["period"], summarize(rk4)["period"]
    if pa and pr:
        print(f"  period difference auto - rk4: {abs(pa - pr) / pr:.2e} relative")
    print(f"wall-time ratio auto / rk4 = {w_auto / w_rk4:.2f}")


if __name__ == "__main__":
    main()
