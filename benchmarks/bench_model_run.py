"""Benchmark: a model file through the compiled engine, against scipy on the same field.

Run:  python benchmarks/bench_model_run.py [--repeat 3] [--t-end 2000] [--rtol 1e-8] [--skip-reference]

One case, timed as a ratio within this one run (best of ``--repeat``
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
"""
from __future__ import annotations

import argparse
import time

import numpy as np
import sympy as sp
from scipy.integrate import solve_ivp

from granfric import simulate
from granfric.analysis.hopf import steady_values
from granfric.model.catalog import load_model
from granfric.simulation.engine_run import default_atol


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


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--t-end", type=float, default=2000.0)
    ap.add_argument("--rtol", type=float, default=1e-8)
    ap.add_argument("--skip-reference", action="store_true")
    args = ap.parse_args()
    ageing(args)


if __name__ == "__main__":
    main()
