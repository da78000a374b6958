"""Benchmark: the simulated (V, k) phase diagram of a model file through the engine, per method.

Run:  python benchmarks/bench_model_phase.py [--model rate-state-ageing] [--preset lab] [--n 8]

The README's 8 x 8 diagram (V in [1e-7, 1e-5] m/s, k in [100, 2500] N/m, log grids) by
:func:`granfric.scenes.model_phase.model_phase_diagram` at rtol 1e-8, once per implicit stepper and with
``auto``, after a warm-up point (compilation and sympy work not counted).  Printed: wall time, steps,
the regimes and the points on the wrong side of the analytic k*(V).
"""
from __future__ import annotations

import argparse
import time

import numpy as np

from granfric.model.catalog import load_model
from granfric.scenes.model_phase import model_phase_diagram


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--model", default="rate-state-ageing")
    ap.add_argument("--preset", default="lab")
    ap.add_argument("--n", type=int, default=8)
    args = ap.parse_args()
    model = load_model(args.model)
    p = model.values(args.preset)
    V, k = np.geomspace(1e-7, 1e-5, args.n), np.geomspace(100.0, 2500.0, args.n)
    for method in ("auto", "rodas4", "radau5"):
        model_phase_diagram(model, p, V[:1], k[:1], method=method, progress=False)
        t0 = time.perf_counter()
        pd = model_phase_diagram(model, p, V, k, method=method, progress=False)
        names, counts = np.unique(pd.regime, return_counts=True)
        print(f"{args.model} {args.n}x{args.n}, {method:6s} ({pd.method}): {time.perf_counter() - t0:7.2f} s, "
              f"{pd.n_steps} steps, wrong side {int(pd.wrong_side.sum())}, "
              + ", ".join(f"{n} {c}" for n, c in zip(names, counts)))


if __name__ == "__main__":
    main()
