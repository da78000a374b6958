"""Benchmark: any model file through the compiled engine, against scipy on the same field and the paper's kernels.

Run:  python benchmarks/bench_model_run.py [--repeat 3] [--t-end 2000] [--rtol 1e-8] [--skip-reference]

Two cases, each timed as a ratio within this one run (best of ``--repeat``
after a warm-up call, so compilation and sympy work are not counted):

``ageing``
    ``rate-state-ageing``, preset ``lab`` at k = 450 N/m (k* = 500 N/m: steady
    sliding is unstable and the run grows into a limit cycle), from steady
    sliding with the spring stretch scaled by 1.001, ``--t-end`` s.  The
    engine (:func:`granfric.simulation.model_run.simulate_model`,
    ``method="auto"`` and ``method="radau5"``) against one ``solve_ivp`` call
    of scipy ``Radau`` on the field and Jacobian lambdified from the same
    sympy model.  Accuracy: the period, the extremes of the spring force and
    the smallest v over the last quarter of the run, against scipy Radau at
    rtol 1e-12 (``--skip-reference`` leaves it out), each difference in units
    of ``atol + rtol |x|``.  The largest v (a slip of some 10 ms) is not
    compared: neither side locates it (both are step or grid samples).  The
    crossings of v = V are interpolated linearly between the engine's steps,
    so the period's difference grows with the step (radau5's are the longer);
    ``tests/simulation/test_radau5.py`` locates them on the method's sub-steps.
``f2``
    the ``lzh`` model file through the engine against the paper's generated
    kernels (``granfric.simulate``), both DOP853 (``dp8``) at rtol 1e-10, the
    20 s f2 scene started at rest; and the slip times' largest difference.
"""
from __future__ import annotations

import argparse
import time

import numpy as np
import sympy as sp
from scipy.integrate import solve_ivp

from granfric import preset, simulate
from granfric.analysis.model_stability import steady_values
from granfric.model.catalog import load_model
from granfric.simulation.model_run import default_atol, simulate_model


def _best(fn, repeat: int):
    """``(best wall time, last result)`` of ``repeat`` calls of ``fn`` after one warm-up call."""
    out = fn()
    best = np.inf
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t0)
    return best, out


def _scipy_radau(model, p, y0, t_end, rtol, atol):
    """scipy Radau on the sliding field and Jacobian lambdified from ``model`` (no events: the law cannot stick)."""
    ys, subs = model.state_symbols(True), p.subs()
    field = sp.Matrix([sp.sympify(f).subs(subs) for f in model.field(True)])
    f = sp.lambdify([ys], list(field), cse=True)
    J = sp.lambdify([ys], field.jacobian(list(ys)).tolist(), cse=True)
    return solve_ivp(lambda t, y: f(y), (0.0, t_end), y0, method="Radau", rtol=rtol, atol=atol,
                     jac=lambda t, y: np.array(J(y), dtype=float), dense_output=True)


def _cycle(t, v, s, k, V, t_from):
    """Period (mean of the last upward crossings of v = V) and the extremes of v and k s after ``t_from``."""
    keep = t >= t_from
    t, v, s = t[keep], v[keep], s[keep]
    up = np.flatnonzero((v[:-1] < V) & (v[1:] >= V))
    tc = t[up] + (V - v[up]) * (t[up + 1] - t[up]) / (v[up + 1] - v[up])
    return float(np.mean(np.diff(tc[-4:]))), float(v.min()), float(k * s.max()), float(k * s.min())


def ageing(args) -> None:
    model = load_model("rate-state-ageing")
    p = model.values("lab", k=450.0)
    y_ss, _ = steady_values(model, p)
    y0 = np.array(y_ss, dtype=float)
    y0[0] *= 1.001
    atol = default_atol(model, p, y_ss, args.rtol)

    def engine():
        return simulate_model(model, p, args.t_end, y0=y0, rtol=args.rtol)

    def engine_radau5():
        return simulate_model(model, p, args.t_end, y0=y0, rtol=args.rtol, method="radau5")

    def radau():
        return _scipy_radau(model, p, y0, args.t_end, args.rtol, atol)

    t_eng, run = _best(engine, args.repeat)
    t_r5, run_r5 = _best(engine_radau5, args.repeat)
    t_sci, sol = _best(radau, max(1, args.repeat // 3))
    print(f"ageing (lab, k = 450 N/m, {args.t_end:g} s, rtol {args.rtol:g}), best of {args.repeat}")
    print(f"  engine ({run.method}): {t_eng:8.4f} s  {run.n_steps:7d} steps")
    print(f"  engine (radau5): {t_r5:8.4f} s  {run_r5.n_steps:7d} steps")
    print(f"  scipy Radau (lambdified field and Jacobian): {t_sci:8.3f} s  {sol.t.size - 1:7d} steps")
    print(f"  ratio scipy / engine: {t_sci / t_eng:.1f}")
    if args.skip_reference:
        return
    ref = _scipy_radau(model, p, y0, args.t_end, 1e-12, default_atol(model, p, y_ss, 1e-12))
    t_from = 0.75 * args.t_end
    tt = np.linspace(t_from, args.t_end, 400_001)
    yr = ref.sol(tt)
    want = _cycle(tt, yr[1], yr[0], p["k"], p["V"], t_from)
    atol_v, atol_s = atol[1], atol[0]
    scales = (args.rtol * want[0], atol_v + args.rtol * want[1], p["k"] * atol_s + args.rtol * want[2],
              p["k"] * atol_s + args.rtol * want[3])
    for label, r in ((run.method, run), ("radau5", run_r5)):
        got = _cycle(r.t, r.column("v"), r.column("s"), p["k"], p["V"], t_from)
        print(f"  {label} against scipy Radau at rtol 1e-12 (last quarter of the run; the reference on a "
              "400001-point grid):")
        for name, a, b, sc in zip(("period", "v_min", "F_max", "F_min"), got, want, scales):
            print(f"    {name:7s} {a:.12g}  ref {b:.12g}  difference / (atol + rtol |x|) = {abs(a - b) / sc:.3g}")


def f2(args) -> None:
    lzh = load_model("lzh")
    p = lzh.values("dry")

    def engine():
        return simulate_model(lzh, p, 20.0, y0=(0.0, 0.0, 0.0), rtol=1e-10, method="dp8")

    def kernels():
        return simulate(preset("dry"), 20.0, method="dp8", rtol=1e-10)

    t_eng, run = _best(engine, args.repeat)
    t_ker, res = _best(kernels, args.repeat)
    print(f"f2 (dry, at rest, 20 s), dp8, rtol 1e-10, best of {args.repeat}")
    print(f"  engine (lzh model file): {t_eng * 1e3:8.2f} ms  {run.n_steps:6d} steps")
    print(f"  paper kernels:           {t_ker * 1e3:8.2f} ms  {res.stats['n_steps']:6d} steps")
    print(f"  ratio engine / paper kernels: {t_eng / t_ker:.2f}")
    slips = run.event_times("slip")
    ref = np.array([t for t, kind in res.transitions if kind == "slip"])
    if slips.size == ref.size:
        print(f"  slip times: {slips.size}, largest relative difference {np.max(np.abs(slips / ref - 1)):.2e}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--t-end", type=float, default=2000.0)
    ap.add_argument("--rtol", type=float, default=1e-8)
    ap.add_argument("--skip-reference", action="store_true")
    args = ap.parse_args()
    ageing(args)
    f2(args)


if __name__ == "__main__":
    main()
