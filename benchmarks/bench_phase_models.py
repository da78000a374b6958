"""Benchmark: the simulated (V, k) phase diagram of a model file, per batch method.

Run:  python benchmarks/bench_phase_models.py [--model rate-state-ageing] [--preset lab] [--n 8]

The README's 8 x 8 diagram (V in [1e-7, 1e-5] m/s, k in [100, 2500] N/m, log grids) by
:func:`granfric.scenes.phase.phase_diagram` at rtol 1e-8 with ``auto`` and each implicit batch method, after a
warm-up point (compilation and sympy work not counted).  Printed: CPU and wall time (best of ``--repeat``),
steps, the regimes and the points on the wrong side of the analytic k*(V).
"""
from __future__ import annotations

import argparse
import time
import warnings

import numpy as np

from granfric.model.catalog import load_model
from granfric.scenes.phase import phase_diagram


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--model", default="rate-state-ageing")
    ap.add_argument("--preset", default="lab")
    ap.add_argument("--n", type=int, default=8)
    ap.add_argument("--repeat", type=int, default=3, help="timed runs per method (the best counts)")
    args = ap.parse_args()
    warnings.simplefilter("ignore")
    p = load_model(args.model).values(args.preset)
    V, k = np.geomspace(1e-7, 1e-5, args.n), np.geomspace(100.0, 2500.0, args.n)
    for method in ("auto", "rodas4", "radau5"):
        phase_diagram(p, V[:1], k[:1], method=method, progress=False)
        cpu, wall = [], []
        for _ in range(args.repeat):
            c, w = time.process_time(), time.perf_counter()
            pd = phase_diagram(p, V, k, method=method, progress=False)
            cpu.append(time.process_time() - c)
            wall.append(time.perf_counter() - w)
        names, counts = np.unique(pd.combined, return_counts=True)
        print(f"{args.model} {args.n}x{args.n}, {method:6s} ({pd.method}): {min(cpu):7.3f} CPU s, {min(wall):7.3f} s "
              f"wall, {pd.stats['n_steps']} steps, wrong side {int(pd.wrong_side.sum())}, "
              + ", ".join(f"{n} {c}" for n, c in zip(names, counts)))


if __name__ == "__main__":
    main()
