"""Benchmark: the simulated (V, k) phase diagram of a model file through the engine, per method and route.

Run:  python benchmarks/bench_model_phase.py [--model rate-state-ageing] [--preset lab] [--n 8]

The README's 8 x 8 diagram (V in [1e-7, 1e-5] m/s, k in [100, 2500] N/m, log grids) by
:func:`granfric.scenes.model_phase.model_phase_diagram` at rtol 1e-8, once per implicit stepper and with
``auto``, each by the per-point loop (``route="points"``, the baseline) and by the compiled batch over the
points (``route="batch"``), after a warm-up point of each (compilation and sympy work not counted; the
symbolic work per point is cached by then, so both routes time the same preparation).  Printed: wall time,
steps, the regimes and the points on the wrong side of the analytic k*(V), and the ratio points / batch
with whether the two routes named every point alike.
"""
from __future__ import annotations

import argparse
import time

import numpy as np

from granfric.model.catalog import load_model
from granfric.scenes.model_phase import ROUTES, model_phase_diagram


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--model", default="rate-state-ageing")
    ap.add_argument("--preset", default="lab")
    ap.add_argument("--n", type=int, default=8)
    ap.add_argument("--repeat", type=int, default=3, help="timed runs per method and route (the best counts)")
    args = ap.parse_args()
    model = load_model(args.model)
    p = model.values(args.preset)
    V, k = np.geomspace(1e-7, 1e-5, args.n), np.geomspace(100.0, 2500.0, args.n)
    for method in ("auto", "rodas4", "radau5"):
        best, diagrams = {}, {}
        for route in ROUTES:
            model_phase_diagram(model, p, V[:1], k[:1], method=method, progress=False, route=route)
        for route in ROUTES:
            times = []
            for _ in range(args.repeat):
                t0 = time.perf_counter()
                diagrams[route] = pd = model_phase_diagram(model, p, V, k, method=method, progress=False, route=route)
                times.append(time.perf_counter() - t0)
            best[route] = min(times)
            names, counts = np.unique(pd.regime, return_counts=True)
            print(f"{args.model} {args.n}x{args.n}, {method:6s} {route:6s} ({pd.method}): {best[route]:7.3f} s, "
                  f"{pd.n_steps} steps, wrong side {int(pd.wrong_side.sum())}, "
                  + ", ".join(f"{n} {c}" for n, c in zip(names, counts)))
        same = bool(np.array_equal(diagrams["points"].regime, diagrams["batch"].regime))
        print(f"  {method}: points / batch = {best['points'] / best['batch']:.2f}, same regimes: {same}")


if __name__ == "__main__":
    main()
