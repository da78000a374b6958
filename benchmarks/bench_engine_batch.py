"""Benchmark: the engine's RK4 batch (``driver.run_batch``, method ``rk4``) against the paper's RK4 batch.

Run:  python benchmarks/bench_engine_batch.py [--n 20] [--t-end 20] [--repeat 3]

The ``dry_fit`` preset on an ``n x n`` grid in (V, k), log-spaced V in [20, 400] um/s and k in
[50, 400] N/m, each point from rest (compacted, unstretched) for ``--t-end`` s at the fixed step
``default_dt`` of the base point: the ``lzh`` model file through
:func:`granfric.simulation.engine.driver.run_batch` and the paper's kernels through
:func:`granfric.simulation.batch.simulate_batch` (``start="rest"``), called in turn, best of
``--repeat`` after a warm-up call of each (compilation is not counted).  Printed: both wall times, the
speed ratio paper time / engine time (the engine's share of the paper's speed; the target is >= 0.95), the
same in CPU time (of all threads: less of the other processes' load on a shared machine),
and the largest relative difference of the mean periods of the points both call periodic.
"""
from __future__ import annotations

import argparse
import time

import numpy as np

from granfric import preset
from granfric.model.catalog import load_model
from granfric.simulation.batch import simulate_batch
from granfric.simulation.codes import STUCK, VTOL_REL
from granfric.simulation.engine import driver
from granfric.simulation.engine.field_code import compiled_field
from granfric.simulation.stiffness import default_dt


def _grid(n: int) -> tuple[np.ndarray, np.ndarray]:
    V, k = np.meshgrid(np.logspace(np.log10(20e-6), np.log10(400e-6), n), np.logspace(np.log10(50.0),
                                                                                        np.log10(400.0), n))
    return V.ravel(), k.ravel()


def _engine(cf, model, V, k, t_end, dt):
    pars = np.array([cf.pack(model.values("dry_fit", V=v, k=kk)) for v, kk in zip(V, k)])
    y0s = np.zeros((V.size, 3))
    return lambda: driver.run_batch(cf, pars, y0s, STUCK, t_end, "rk4", 1e-8, 1e-12, np.array([0.0]), V, dt=dt,
                                    vtol=VTOL_REL * V, t_from=0.5 * t_end)


def _paper(V, k, t_end, dt):
    base = preset("dry_fit")
    return lambda: simulate_batch(base, np.full(V.size, t_end), dt=np.full(V.size, dt), start="rest", V=V, k=k)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=20)
    ap.add_argument("--t-end", type=float, default=20.0)
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    model = load_model("lzh")
    cf = compiled_field(model)
    V, k = _grid(args.n)
    dt = default_dt(preset("dry_fit"), args.t_end)
    fe, fp = _engine(cf, model, V, k, args.t_end, dt), _paper(V, k, args.t_end, dt)
    re, rp = fe(), fp()
    te = tp = ce = cp = np.inf
    for _ in range(args.repeat):
        t0, c0 = time.perf_counter(), time.process_time()
        re = fe()
        t1, c1 = time.perf_counter(), time.process_time()
        rp = fp()
        t2, c2 = time.perf_counter(), time.process_time()
        te, tp, ce, cp = min(te, t1 - t0), min(tp, t2 - t1), min(ce, c1 - c0), min(cp, c2 - c1)
    both = np.isfinite(re.column("period")) & np.isfinite(rp.period)
    diff = np.max(np.abs(re.column("period")[both] / rp.period[both] - 1)) if both.any() else np.nan
    print(f"dry_fit {args.n} x {args.n} (V, k), {args.t_end:g} s, rk4 dt = {dt:.3g} s, best of {args.repeat}: "
          f"engine {te:.3f} s, paper {tp:.3f} s, speed ratio paper / engine {tp / te:.2f} (CPU time, all threads: "
          f"engine {ce:.3f} s, paper {cp:.3f} s, ratio {cp / ce:.2f}); periods of "
          f"{int(both.sum())} points within {diff:.2e}")


if __name__ == "__main__":
    main()
