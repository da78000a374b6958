"""Benchmark: any model file through the compiled engine, against scipy on the same field and the paper's kernels.

Run:  python benchmarks/bench_model_run.py [--repeat 3] [--t-end 2000] [--rtol 1e-8] [--skip-reference]

Two cases, each timed as a ratio within this one run (best of ``--repeat``
after a warm-up call, so compilation and sympy work are not counted):

``ageing``
    ``rate-state-ageing``, preset ``lab`` at k = 450 N/m (k* = 500 N/m: steady
    sliding is unstable and the run grows into a limit cycle), from steady
    sliding with the spring stretch scaled by 1.001, ``--t-end`` s.  Each
    implicit stepper of the engine (:func:`granfric.simulate`;
    auto's choice marked) against one ``solve_ivp`` call of scipy ``Radau``
    on the field and Jacobian lambdified from the same sympy model.
    Accuracy, against scipy Radau at rtol 1e-12 with its own event
    (``--skip-reference`` leaves it out): every upward crossing of v = V,
    located on both sides (the engine's section event): its time, the last
    period (the oscillation still grows: the period lengthens), and the
    spring stretch there, where the spring force is largest (``ds/dt = V - v = 0``).
``f2``, ``f8``
    the ``lzh`` model file through the engine against the paper's generated
    kernels (:func:`_paper_kernels`) with the same method (f2: ``dp8`` at rtol
    1e-6 and 1e-10, ``rodas4`` at 1e-10, the 20 s scene; f8: ``rodas4`` at
    1e-10, 8000 s of the wet parameters), both started at rest and compacted,
    called in turn; and the slip times' largest difference; f2 also with the
    fixed-step ``rk4`` of both (dt 1e-4 s, every step a sample).  Ratios of CPU
    times.  The engine's side is the whole call (setup, range check, result);
    the kernels' side their run alone, without the range check and the result
    that :func:`granfric.simulate` once built around it (a ratio above the
    ratio of the two calls).
"""
from __future__ import annotations

import argparse
import time

import numpy as np
import sympy as sp
from scipy.integrate import solve_ivp

from granfric import preset, simulate
from granfric.analysis.hopf import steady_values
from granfric.model.catalog import load_model
from granfric.simulation.engine_run import default_atol
from granfric.simulation.model_run import simulate_model


def _best(fn, repeat: int):
    """``(best wall time, last result)`` of ``repeat`` calls of ``fn`` after one warm-up call."""
    out = fn()
    best = np.inf
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t0)
    return best, out


def _scipy_radau(model, p, y0, t_end, rtol, atol, event=None):
    """scipy Radau on the sliding field and Jacobian lambdified from ``model`` (the law cannot stick); ``event``:
    an upward crossing to locate (not terminal)."""
    ys, subs = model.state_symbols(True), p.subs()
    field = sp.Matrix([sp.sympify(f).subs(subs) for f in model.field(True)])
    f = sp.lambdify([ys], list(field), cse=True)
    J = sp.lambdify([ys], field.jacobian(list(ys)).tolist(), cse=True)
    if event is not None:
        event.direction = 1.0
    return solve_ivp(lambda t, y: f(y), (0.0, t_end), y0, method="Radau", rtol=rtol, atol=atol,
                     jac=lambda t, y: np.array(J(y), dtype=float), dense_output=event is None, events=event)


def _located_crossings(model, p, y0, t_end, method, rtol, atol):
    """Times and states of every upward crossing of v = V, located by the engine's section event."""
    from granfric.simulation.codes import SLIDE, VTOL_REL
    from granfric.simulation.engine import driver
    from granfric.simulation.engine.field_code import compiled_field
    from granfric.simulation.engine.hybrid import EV_SECTION

    cf = compiled_field(model)
    V = p["V"]
    r = driver.run(cf, cf.pack(p), np.asarray(y0, dtype=float), SLIDE, t_end, method, rtol, atol, np.array([0.0]),
                   np.array([V]), np.inf, None, 50_000_000, VTOL_REL * V, section=(V, 2**62, 0.0))
    keep = r.ev_kind == EV_SECTION
    return r.ev_t[keep], r.ev_y[keep]


def _reference_crossings(model, p, y0, t_end):
    """The same crossings from scipy Radau at rtol 1e-12 with its own event."""
    sol = _scipy_radau(model, p, y0, t_end, 1e-12, default_atol(model, p, steady_values(p)[0], 1e-12),
                       event=lambda t, y: y[1] - p["V"])
    keep = sol.t_events[0] > 0.0          # the start lies on the section; the engine does not count it
    return sol.t_events[0][keep], sol.y_events[0][keep]


def _compare(label, got, want, rtol, atol):
    """The last period and every crossing's time and spring stretch against the reference, in tolerances."""
    (tg, yg), (tw, yw) = got, want
    if tg.size != tw.size:
        print(f"    {label:7s} {tg.size} crossings against the reference's {tw.size}")
        return
    Tg, Tw = tg[-1] - tg[-2], tw[-1] - tw[-2]
    dt = np.max(np.abs(tg - tw) / (rtol * tw))
    ds = np.max(np.abs(yg[:, 0] - yw[:, 0]) / (atol[0] + rtol * np.abs(yw[:, 0])))
    dT = abs(Tg - Tw) / (rtol * Tw)
    print(f"    {label:7s} {tg.size} crossings; last period {Tg:.12g} s (ref {Tw:.12g}, {dT:.3g} rtol); "
          f"times within {dt:.3g} rtol t; s there (F_max / k) within {ds:.3g} (atol_s + rtol s)")


def ageing(args) -> None:
    from granfric.simulation.engine.driver import STEPPERS

    model = load_model("rate-state-ageing")
    p = model.values("lab", k=450.0)
    y_ss, _ = steady_values(p)
    y0 = np.array(y_ss, dtype=float)
    y0[0] *= 1.001
    atol = default_atol(model, p, y_ss, args.rtol)
    print(f"ageing (lab, k = 450 N/m, {args.t_end:g} s, rtol {args.rtol:g}), best of {args.repeat}")
    t_sci, sol = _best(lambda: _scipy_radau(model, p, y0, args.t_end, args.rtol, atol), max(1, args.repeat // 3))
    print(f"  scipy Radau (lambdified field and Jacobian): {t_sci:8.3f} s  {sol.t.size - 1:7d} steps")
    auto = simulate(p, 1.0, y0=y0, rtol=args.rtol).method
    stiff = [m for m in STEPPERS if STEPPERS[m].implicit]
    for m in stiff:
        t_m, run = _best(lambda m=m: simulate(p, args.t_end, y0=y0, rtol=args.rtol, method=m),
                         args.repeat)
        tag = "  (auto's choice)" if m == auto else ""
        print(f"  engine {m:7s} {t_m:8.4f} s  {run.n_steps:7d} steps  ratio scipy / engine {t_sci / t_m:6.1f}{tag}")
    if args.skip_reference:
        return
    want = _reference_crossings(model, p, y0, args.t_end)
    print("  against scipy Radau at rtol 1e-12, upward crossings of v = V located on both sides:")
    for m in stiff:
        _compare(m, _located_crossings(model, p, y0, args.t_end, m, args.rtol, atol), want, args.rtol, atol)


def _interleaved(fa, fb, repeat: int):
    """Best CPU times of ``fa`` and ``fb`` called in turn ``repeat`` times after one warm-up call each (a
    shared machine's load then weighs on both alike; both run on one thread, and CPU time counts less of the
    other processes' load than wall time), and their last results."""
    ra, rb = fa(), fb()
    ta = tb = np.inf
    for _ in range(repeat):
        t0 = time.process_time()
        ra = fa()
        t1 = time.process_time()
        rb = fb()
        t2 = time.process_time()
        ta, tb = min(ta, t1 - t0), min(tb, t2 - t1)
    return (ta, ra), (tb, rb)


def _paper_kernels(params, t_end: float, method: str, rtol: float = 1e-8, dt: float | None = None):
    """The trajectory of ``params`` (a preset of the paper's model) on the paper's generated kernels
    (:mod:`granfric.simulation.kernels`, ``dp8``, ``rodas4``, ``rk4``) from rest, compacted, with inertia: the
    kernels' run alone (no range check, no result object: a lower bound of the call that used to wrap it)."""
    import math

    from granfric.simulation.codes import STUCK
    from granfric.simulation.contract import Problem, RunSpec
    from granfric.simulation.drive import Drive
    from granfric.simulation.kernels import kernels_for
    from granfric.simulation.methods import implementation

    K = kernels_for(None)
    seg_t, seg_V = Drive().table(params.V)
    problem = Problem(params=params, kernels=K, model=None, par=K.pack(params), inertia=True, stick=True,
                      y0=np.zeros(3), phase0=STUCK, t_end=float(t_end), seg_t=seg_t, seg_V=seg_V, hold=math.inf,
                      t_eval=None, max_steps=10_000_000)
    return implementation(method).run(problem, RunSpec(dt=dt, rtol=rtol))


#: the lzh cases against the paper's kernels: name -> (preset, V m/s, k N/m, t_end s)
LZH_CASES = {"f2": ("dry", 110e-6, 135.0, 20.0), "f8": ("wet", 0.2e-6, 110.0, 8000.0)}


def _lzh_case(lzh, name: str, V: float, k: float, t_end: float, method: str, repeat: int,
              rtol: float = 1e-10) -> str:
    """One line: the engine on the lzh file against the paper's kernels, same method, at rest, ``rtol`` (the
    engine's side through :func:`~granfric.simulation.model_run.simulate_model`: :func:`granfric.simulate` sends
    the lzh file's rodas4 runs to the kernels)."""
    p = lzh.values(name, V=V, k=k)
    (t_eng, run), (t_ker, res) = _interleaved(
        lambda: simulate_model(lzh, p, t_end, y0=(0.0, 0.0, 0.0), rtol=rtol, method=method),
        lambda: _paper_kernels(preset(name, V=V, k=k), t_end, method, rtol), repeat)
    slips = run.event_times("slip")
    ref = np.array([tr.t for tr in res.transitions if tr.kind == "slip"])
    diff = (f"slip times: {slips.size}, largest relative difference {np.max(np.abs(slips / ref - 1)):.2e}"
            if slips.size == ref.size else f"slips: {slips.size} against {ref.size}")
    return (f"  {method:6s} rtol {rtol:<5g} engine (lzh model file) {t_eng * 1e3:8.2f} ms {run.n_steps:7d} steps; "
            f"paper kernels {t_ker * 1e3:8.2f} ms {res.stats['n_steps']:7d} steps; "
            f"ratio engine / paper {t_eng / t_ker:.2f}; {diff}")


#: the fixed step (s) of the RK4 case (f2's 20 s in 200,000 steps)
RK4_DT = 1e-4


def _rk4_case(lzh, name: str, V: float, k: float, t_end: float, repeat: int) -> str:
    """One line: the engine's fixed-step RK4 (:func:`granfric.simulation.engine.driver.run`, every step a
    sample) on the lzh file against the paper's RK4 kernel, dt :data:`RK4_DT`, from rest."""
    from granfric.simulation.codes import STUCK, VTOL_REL
    from granfric.simulation.engine import driver
    from granfric.simulation.engine.field_code import compiled_field

    cf = compiled_field(lzh)
    par = cf.pack(lzh.values(name, V=V, k=k))
    (t_eng, run), (t_ker, res) = _interleaved(
        lambda: driver.run(cf, par, np.zeros(3), STUCK, t_end, "rk4", 1e-10, np.full(3, 1e-12), np.array([0.0]),
                           np.array([V]), np.inf, None, 50_000_000, VTOL_REL * V, dt=RK4_DT),
        lambda: _paper_kernels(preset(name, V=V, k=k), t_end, "rk4", dt=RK4_DT), repeat)
    return (f"  rk4    engine (lzh model file)    {t_eng * 1e3:8.2f} ms {run.n_steps:7d} steps; "
            f"paper kernels {t_ker * 1e3:8.2f} ms {res.stats['n_steps']:7d} steps; "
            f"ratio engine / paper {t_eng / t_ker:.2f} (dt {RK4_DT:g} s)")


def lzh_cases(args) -> None:
    lzh = load_model("lzh")
    for case, (name, V, k, t_end) in LZH_CASES.items():
        print(f"{case} ({name}, V = {V:g} m/s, k = {k:g} N/m, at rest, {t_end:g} s), "
              f"best of {args.repeat}, interleaved, CPU time")
        runs = (("dp8", 1e-6), ("dp8", 1e-10), ("rodas4", 1e-10)) if case == "f2" else (("rodas4", 1e-10),)
        for method, rtol in runs:
            print(_lzh_case(lzh, name, V, k, t_end, method, args.repeat, rtol))
        if case == "f2":
            print(_rk4_case(lzh, name, V, k, t_end, args.repeat))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--t-end", type=float, default=2000.0)
    ap.add_argument("--rtol", type=float, default=1e-8)
    ap.add_argument("--skip-reference", action="store_true")
    args = ap.parse_args()
    ageing(args)
    lzh_cases(args)


if __name__ == "__main__":
    main()
