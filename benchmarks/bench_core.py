#!/usr/bin/env python3
"""Cost of the symbolic core: cold derivation, cached derivation, k*(V) on 10^6 points.

Times are wall-clock on a shared machine: read them as orders of magnitude and
as ratios within this one run (cold / cached; vectorised / per-point loop).

Usage: python benchmarks/bench_core.py
"""
import os
import subprocess
import sys
import tempfile
import time

import numpy as np

CHILD = r"""
import time, sys
t0 = time.perf_counter()
from granfric.model.derivation import derive
for inertia in (True, False):
    for sc in (False, True):
        derive(inertia, sc)
print(time.perf_counter() - t0)
"""


def child_time(cache_dir):
    env = dict(os.environ, GRANFRIC_CACHE_DIR=cache_dir)
    out = subprocess.run([sys.executable, "-c", CHILD], env=env, capture_output=True, text=True, check=True)
    return float(out.stdout.strip().splitlines()[-1])


def main():
    with tempfile.TemporaryDirectory() as d:
        cold = child_time(d)
        warm = min(child_time(d) for _ in range(3))
    print(f"derive all 4 model variants, cold (empty cache): {cold:8.2f} s")
    print(f"derive all 4 model variants, cached (new process): {warm:8.3f} s   ratio cold/cached = {cold / warm:.0f}x")

    import granfric as g
    p = g.preset("dry")
    V = np.logspace(-8, 0, 10**6)
    g.k_star(p, V=V[:10])  # lambdify once
    t0 = time.perf_counter()
    ks = g.k_star(p, V=V)
    vec = time.perf_counter() - t0
    f = g.lambdified("k_star")
    args = list(p.as_dict().values())
    n_loop = 20_000
    t0 = time.perf_counter()
    for vv in V[:n_loop]:
        args[7] = vv
        f(*args)
    loop = (time.perf_counter() - t0) / n_loop * V.size
    assert np.all(np.isfinite(ks))
    print(f"k*(V) on 10^6 velocities, one vectorised call (with Hopf checks): {vec:8.3f} s")
    print(f"  per-point scalar loop, extrapolated from {n_loop} points:        {loop:8.3f} s"
          f"   speed-up {loop / vec:.0f}x")


if __name__ == "__main__":
    main()
