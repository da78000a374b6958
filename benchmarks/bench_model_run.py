"""Benchmark: the model-generic driver against the built-in integrator on the dry f2 run.

Run:  python benchmarks/bench_model_run.py [--t-end 10] [--rtol 1e-10] [--repeat 3]

Both integrate the f2 scene (``dry`` preset, started at rest, 10 s) with
DOP853 at the same rtol: :func:`granfric.simulation.model_run.simulate_model`
on the ``lzh`` model file (field and Jacobian lambdified from sympy) and
``granfric.simulate(..., method="dop853")`` (numba kernels generated from the
model).  After one warm-up call of each (lambdify, the numba cache), the best
of ``--repeat`` runs is timed; printed: wall time, steps, field evaluations,
the time per field evaluation, the ratio generic / built-in, and the relative
difference of the stick-slip periods.
"""
from __future__ import annotations

import argparse
import time

import numpy as np

from granfric import preset, simulate
from granfric.model.catalog import load_model
from granfric.simulation.model_run import simulate_model


def _best(fn, repeat: int):
    """``(best wall time, last result)`` of ``repeat`` calls of ``fn``."""
    best, out = np.inf, None
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t0)
    return best, out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--t-end", type=float, default=10.0)
    ap.add_argument("--rtol", type=float, default=1e-10)
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    lzh = load_model("lzh")
    p = lzh.values("dry")

    def generic():
        return simulate_model(lzh, p, args.t_end, y0=(0.0, 0.0, 0.0), rtol=args.rtol)

    def builtin():
        return simulate(preset("dry"), args.t_end, method="dop853", rtol=args.rtol)

    generic(), builtin()                                         # warm-up
    t_gen, run = _best(generic, args.repeat)
    t_bin, res = _best(builtin, args.repeat)
    n_bin, e_bin = res.stats["n_steps"], res.stats["n_rhs_evals"]
    print(f"f2 (dry, at rest, t_end = {args.t_end:g} s), DOP853, rtol = {args.rtol:g}, best of {args.repeat}")
    print(f"  generic  simulate_model: {t_gen:8.3f} s  {run.n_steps:7d} steps  {run.n_rhs:8d} rhs  "
          f"{1e6 * t_gen / run.n_rhs:6.2f} us/rhs")
    print(f"  built-in simulate:       {t_bin:8.3f} s  {n_bin:7d} steps  {e_bin:8d} rhs  "
          f"{1e6 * t_bin / e_bin:6.2f} us/rhs")
    print(f"  ratio generic / built-in: {t_gen / t_bin:.3f}")
    slips = run.event_times("slip")
    slips_ref = np.array([t for t, kind in res.transitions if kind == "slip"])
    if slips.size == slips_ref.size and slips.size >= 2:
        rel = np.max(np.abs(np.diff(slips) / np.diff(slips_ref) - 1))
        print(f"  periods: {np.mean(np.diff(slips_ref)):.12g} s, largest relative difference {rel:.2e}")


if __name__ == "__main__":
    main()
