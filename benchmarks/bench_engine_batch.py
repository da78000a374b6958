"""Benchmark: :func:`granfric.simulate_batch` against the engine's RK4 batch it runs (``driver.run_batch``).

Run:  python benchmarks/bench_engine_batch.py [--n 20] [--t-end 20] [--repeat 3]

The ``dry_fit`` preset on an ``n x n`` grid in (V, k), log-spaced V in [20, 400] um/s and k in
[50, 400] N/m, each point from rest (compacted, unstretched) for ``--t-end`` s at the fixed step
:func:`~granfric.simulation.batch.default_rk4_step` of the base point: the ``lzh`` model file through
:func:`granfric.simulation.engine.driver.run_batch` alone (the compiled batch, with the section at V that
``simulate_batch`` counts) and through :func:`granfric.simulation.batch.simulate_batch`
(``start="rest"``: the per-point setup, the same compiled batch, the verdicts), called in turn, best of
``--repeat`` after a warm-up call of each (compilation is not counted).  Printed: both wall times, the
ratio ``simulate_batch`` time / batch time (the cost of the setup and the verdicts around the compiled
call), the same in CPU time (of all threads: less of the other processes' load on a shared machine),
and the largest relative difference of the mean periods of the points both call periodic.

The threads (``--threads``, default numba's) are measured as well: each call's CPU time per thread (Linux's
``/proc/self/task``), and from it the parallel speed-up the call would have on cores of its own, its CPU
time over that of its busiest thread (2 for two threads that share the points evenly and never wait for
each other).  On a machine whose cores other processes share the wall-time speed-up is smaller, for any
parallel loop; the load average is printed before and after.
"""
from __future__ import annotations

import argparse
import os
import time

import numba
import numpy as np

from granfric import preset
from granfric.model.catalog import load_model
from granfric.simulation.batch import default_rk4_step, simulate_batch
from granfric.simulation.codes import STUCK, VTOL_REL
from granfric.simulation.engine import driver
from granfric.simulation.engine.field_code import compiled_field


def _grid(n: int) -> tuple[np.ndarray, np.ndarray]:
    V, k = np.meshgrid(np.logspace(np.log10(20e-6), np.log10(400e-6), n), np.logspace(np.log10(50.0),
                                                                                        np.log10(400.0), n))
    return V.ravel(), k.ravel()


def _engine(cf, model, V, k, t_end, dt):
    pars = np.array([cf.pack(model.values("dry_fit", V=v, k=kk)) for v, kk in zip(V, k)])
    y0s = np.zeros((V.size, 3))
    t_from = 0.5 * t_end
    return lambda: driver.run_batch(cf, pars, y0s, STUCK, t_end, "rk4", 1e-8, 1e-12, np.array([0.0]), V, dt=dt,
                                    vtol=VTOL_REL * V, t_from=t_from, t_mid=0.5 * (t_from + t_end),
                                    section=(V, t_from))


def _batch(V, k, t_end, dt):
    base = preset("dry_fit")
    return lambda: simulate_batch(base, np.full(V.size, t_end), dt=np.full(V.size, dt), start="rest", V=V, k=k)


def _thread_cpu() -> dict[str, float]:
    """CPU time (s, user and system) of each thread of this process; empty where ``/proc`` is not there."""
    tasks = "/proc/self/task"
    if not os.path.isdir(tasks):
        return {}
    tick = os.sysconf("SC_CLK_TCK")
    cpu = {}
    for tid in os.listdir(tasks):
        try:
            with open(f"{tasks}/{tid}/stat") as fh:
                fields = fh.read().rsplit(")", 1)[1].split()
        except OSError:
            continue
        cpu[tid] = (int(fields[11]) + int(fields[12])) / tick
    return cpu


def _timed(call) -> tuple:
    """``call()``'s result, wall time, process CPU time and CPU time per thread (s)."""
    c0, t0, th0 = time.process_time(), time.perf_counter(), _thread_cpu()
    result = call()
    wall, cpu, th1 = time.perf_counter() - t0, time.process_time() - c0, _thread_cpu()
    return result, wall, cpu, {tid: th1[tid] - th0.get(tid, 0.0) for tid in th1}


def _split(per_thread: list[dict[str, float]]) -> str:
    """The CPU time of the calls over that of their busiest thread, and each thread's share (text)."""
    total: dict[str, float] = {}
    for d in per_thread:
        for tid, c in d.items():
            total[tid] = total.get(tid, 0.0) + c
    busy = sorted((c for c in total.values() if c > 0), reverse=True)
    if not busy:
        return "thread CPU not measured"
    return (f"parallel speed-up on free cores {sum(busy) / busy[0]:.2f} (thread CPU "
            + ", ".join(f"{c:.2f}" for c in busy) + " s)")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=20)
    ap.add_argument("--t-end", type=float, default=20.0)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--threads", type=int, default=0, help="numba threads (default: numba's own number)")
    args = ap.parse_args()
    if args.threads > 0:
        numba.set_num_threads(args.threads)
    print(f"load average {' '.join(f'{x:.2f}' for x in os.getloadavg())} (1, 5, 15 min); {os.cpu_count()} cores, "
          f"{numba.get_num_threads()} numba threads")
    model = load_model("lzh")
    cf = compiled_field(model)
    V, k = _grid(args.n)
    dt = default_rk4_step(preset("dry_fit"), args.t_end)
    fe, fp = _engine(cf, model, V, k, args.t_end, dt), _batch(V, k, args.t_end, dt)
    re, rp = fe(), fp()
    te = tp = ce = cp = np.inf
    the: list[dict[str, float]] = []
    thp: list[dict[str, float]] = []
    for _ in range(args.repeat):
        re, wall, cpu, threads = _timed(fe)
        te, ce = min(te, wall), min(ce, cpu)
        the.append(threads)
        rp, wall, cpu, threads = _timed(fp)
        tp, cp = min(tp, wall), min(cp, cpu)
        thp.append(threads)
    both = np.isfinite(re.column("period")) & np.isfinite(rp.period)
    diff = np.max(np.abs(re.column("period")[both] / rp.period[both] - 1)) if both.any() else np.nan
    print(f"dry_fit {args.n} x {args.n} (V, k), {args.t_end:g} s, rk4 dt = {dt:.3g} s, best of {args.repeat}: "
          f"engine batch {te:.3f} s, simulate_batch {tp:.3f} s, ratio simulate_batch / batch {tp / te:.2f} (CPU "
          f"time, all threads: batch {ce:.3f} s, simulate_batch {cp:.3f} s, ratio {cp / ce:.2f}); periods of "
          f"{int(both.sum())} points within {diff:.2e}")
    print(f"batch: {_split(the)}; simulate_batch: {_split(thp)}; load average at the end {os.getloadavg()[0]:.2f}")


if __name__ == "__main__":
    main()
