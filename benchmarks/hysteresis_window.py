#!/usr/bin/env python3
"""Hysteresis window of the subcritical Hopf point at k = 800 N/m (dry preset, fig:f7 caption).

At k = 800 N/m the dry set has its inertial Hopf point at the velocity V_H
where k*(V_H) = k (Eq. 9); there l1 > 0 (subcritical, granfric.analysis.hopf), the
fixed point is stable for V > V_H and unstable below.  A developed
stick-slip state, followed along its branch with slowly increasing V,
persists beyond V_H up to V_upper; the hysteresis window is [V_H, V_upper].

Protocol (granfric.simulate, method='rk4', real stick phase):

1. developed stick-slip at V = 0.9 V_H, reached from the fixed point with z
   shifted by -0.4 um (the fig:f7 perturbation), followed through 0.95, 0.98,
   0.99, 0.995 V_H to (1 - --start-offset) V_H, --settle s at each;
2. continuation: V is raised in relative steps --step, each run of length T
   starting from the end state of the previous one, while the slider still
   sticks within the last --window seconds of the run;
3. bisection between the last persisting V and the first one that fails, each
   trial a run of length T from the end state of the last persisting step
   (a state on the developed cycle at a slightly lower V), to relative
   tolerance --rtol in V.

Near V_upper the cycle is lost through a slow passage (a ghost of the fold of
cycles: just above V_upper the stick-slip state survives for a time ~ 1/sqrt(V -
V_upper), measured 43 s at 1e-6, 12 s at 1e-5 and 2.2 s at 1e-4 relative), so a
finite T over-estimates V_upper by ~1/T^2; the run is repeated for every T in
--lengths to show the sensitivity, and the last two are extrapolated to T -> inf.  For comparison with the earlier
measurement (tests/analysis/test_hopf_model.py, 1.00406 V_H with 80 s runs) the
"jump" protocol starts every trial from the stick-slip state at 0.9 V_H.

Run:

    python benchmarks/hysteresis_window.py                 # T = 80 s and 240 s
    python benchmarks/hysteresis_window.py --lengths 80,240,720 --dt-check
"""
from __future__ import annotations

import argparse
import sys
import time

import numpy as np
from scipy.optimize import brentq

from granfric import eigenvalues, simulate
from granfric.analysis.compiled import _k_star, hopf_summary
from granfric.model.params import preset
from granfric.simulation.integrate import default_rk4_step, fixed_point_state


def hopf_velocity(p) -> float:
    """V_H with k*(V_H) = p.k (Eq. 9), bracketed on [1e-7, 1e-2] m/s."""
    return brentq(lambda V: _k_star(p, np.array([V]))[0] - p.k, 1e-7, 1e-2, rtol=1e-13, xtol=1e-20)


def run(p, V, T, y0, dt, window):
    """One rk4 run at drive velocity V; returns (sticks in the last `window` s, end state, v half-range)."""
    r = simulate(p.replace(V=V), T, y0=y0, method="rk4", dt=dt, n_out=max(4001, int(20 * T)),
                 max_steps=int(2 * T / dt) + 1000)
    if r.status != "success":
        raise RuntimeError(f"simulate at V = {V!r} m/s, T = {T:g} s did not finish: {r.status}")
    sticks = any(t > T - window and kind == "stick" for t, kind in r.transitions)
    late = r.t > T - window
    return sticks, np.array([r.s[-1], r.v[-1], r.z[-1]]), 0.5 * float(np.ptp(r.v[late]))


def continuation_edge(p, VH, T, y_start, dt, window, step, rtol, max_steps=400, verbose=False):
    """Largest V (on the rising-V branch) at which a T-long run still sticks at its end."""
    V_lo, y_lo = None, y_start
    i = 0
    while True:
        V = VH * (1 + i * step)
        sticks, y_end, amp = run(p, V, T, y_lo, dt, window)
        if verbose:
            print(f"    march V/V_H = {V / VH:.6f}: sticks={sticks}, v half-range {amp:.3e} m/s")
        if not sticks:
            break
        V_lo, y_lo = V, y_end
        i += 1
        if i > max_steps:
            raise RuntimeError(f"stick-slip still persists at V = {V / VH:.4f} V_H; raise --step")
    if V_lo is None:
        raise RuntimeError("the developed stick-slip state does not persist even at V = V_H")
    V_hi = V
    n_trials = 0
    while (V_hi - V_lo) > rtol * V_lo:
        mid = 0.5 * (V_lo + V_hi)
        n_trials += 1
        if run(p, mid, T, y_lo, dt, window)[0]:
            V_lo = mid
        else:
            V_hi = mid
    return V_lo, V_hi, i, n_trials


def jump_edge(p, VH, T, y_ref, dt, window, lo, hi, rtol):
    """Bisection with every trial started from the same state y_ref (the 0.9 V_H cycle)."""
    if not run(p, VH * lo, T, y_ref, dt, window)[0] or run(p, VH * hi, T, y_ref, dt, window)[0]:
        return None
    V_lo, V_hi = VH * lo, VH * hi
    while (V_hi - V_lo) > rtol * V_lo:
        mid = 0.5 * (V_lo + V_hi)
        if run(p, mid, T, y_ref, dt, window)[0]:
            V_lo = mid
        else:
            V_hi = mid
    return V_lo, V_hi


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter,
                                 epilog="Protocol and caveats: see the module docstring.")
    ap.add_argument("--preset", default="dry", help="parameter preset (default dry)")
    ap.add_argument("--k", type=float, default=800.0, help="spring stiffness, N/m (default 800, fig:f7)")
    ap.add_argument("--lengths", default="80,240",
                    help="comma-separated run lengths T in s (default 80,240)")
    ap.add_argument("--window", type=float, default=10.0,
                    help="a run 'sticks' if a stick event occurs in its last WINDOW s (default 10)")
    ap.add_argument("--step", type=float, default=5e-4,
                    help="relative V step of the continuation (default 5e-4)")
    ap.add_argument("--rtol", type=float, default=1e-10,
                    help="relative bisection tolerance in V (default 1e-10)")
    ap.add_argument("--start-offset", type=float, default=1e-3,
                    help="continuation starts at (1 - OFFSET) V_H (default 1e-3)")
    ap.add_argument("--settle", type=float, default=80.0,
                    help="duration (s) of the runs that develop the stick-slip states (default 80)")
    ap.add_argument("--dt-check", action="store_true",
                    help="repeat the continuation for the longest T with half the rk4 step")
    ap.add_argument("--no-jump", action="store_true", help="skip the jump-from-0.9 V_H comparison")
    ap.add_argument("-v", "--verbose", action="store_true", help="print every continuation step")
    args = ap.parse_args(argv)
    try:
        lengths = [float(x) for x in args.lengths.split(",") if x.strip()]
    except ValueError:
        ap.error(f"--lengths must be comma-separated numbers, got {args.lengths!r}")
    if not lengths or min(lengths) <= args.window:
        ap.error("every run length must exceed --window")
    if not (0 < args.step < 0.1 and 0 < args.rtol < args.step and 0 < args.start_offset < 0.1):
        ap.error("need 0 < rtol < step < 0.1 and 0 < start-offset < 0.1")

    t_wall = time.perf_counter()
    p = preset(args.preset, k=args.k)
    VH = hopf_velocity(p)
    hs = hopf_summary(p.replace(V=VH))
    print(f"preset {args.preset}, k = {p.k:g} N/m: V_H = {VH:.9e} m/s (k*(V_H) = {hs['k_star']:.9g} N/m), "
          f"omega = {hs['omega']:.6g} rad/s, l1 = {hs['l1']:.6g} ({hs['criticality']})")
    if hs["criticality"] != "subcritical":
        print("the Hopf point is not subcritical: no hysteresis window expected", file=sys.stderr)
    for f in (0.999, 1.001):
        lam = eigenvalues(p.replace(V=f * VH))
        print(f"  max Re(lambda) at {f} V_H: {max(np.real(lam)):+.4e} 1/s")

    dt = default_rk4_step(p.replace(V=VH), max(lengths))
    print(f"rk4 step dt = {dt:.4e} s (default_rk4_step), stick window = last {args.window:g} s of each run")

    # develop stick-slip at 0.9 V_H from the fig:f7 perturbation, then follow it up to (1 - offset) V_H
    ladder = [0.9, 0.95, 0.98, 0.99, 0.995, 1 - args.start_offset]
    y = fixed_point_state(p.replace(V=ladder[0] * VH), dz=-0.4e-6)
    for f in ladder:
        st0, y, a0 = run(p, f * VH, args.settle, y, dt, args.window)
        if not st0:
            print(f"no stick-slip at {f:.4f} V_H after {args.settle:g} s (followed from 0.9 V_H, "
                  f"started at dz = -0.4 um)", file=sys.stderr)
            return 1
    y_start = y
    print(f"developed stick-slip followed from 0.9 V_H to {ladder[-1]:.4f} V_H: v half-range {a0:.4e} m/s")

    results = []
    for T in lengths:
        t0 = time.perf_counter()
        lo, hi, nsteps, ntr = continuation_edge(p, VH, T, y_start, dt, args.window, args.step, args.rtol,
                                                verbose=args.verbose)
        el = time.perf_counter() - t0
        results.append((T, lo, hi))
        print(f"T = {T:g} s (continuation, {nsteps} steps of {args.step:g} V_H, {ntr} bisection trials, {el:.1f} s):"
              f" V_upper in [{lo:.11e}, {hi:.11e}] m/s = [{lo / VH:.10f}, {hi / VH:.10f}] V_H")
    if args.dt_check:
        T = max(lengths)
        lo, hi, _, _ = continuation_edge(p, VH, T, y_start, dt / 2, args.window, args.step, args.rtol)
        print(f"T = {T:g} s with dt/2 = {dt / 2:.4e} s: V_upper in [{lo / VH:.10f}, {hi / VH:.10f}] V_H")
    if not args.no_jump:
        st_ref, y_ref, _ = run(p, 0.9 * VH, 40.0, fixed_point_state(p.replace(V=0.9 * VH), dz=-0.4e-6), dt,
                               args.window)
        for T in lengths:
            j = jump_edge(p, VH, T, y_ref, dt, args.window, 1.0, 1.05, args.rtol) if st_ref else None
            txt = "bracket [V_H, 1.05 V_H] failed" if j is None else f"[{j[0] / VH:.10f}, {j[1] / VH:.10f}] V_H"
            print(f"T = {T:g} s (jump from the 0.9 V_H cycle, for comparison): V_upper in {txt}")

    print("\nhysteresis window (continuation protocol):")
    for T, lo, hi in results:
        Vu = 0.5 * (lo + hi)
        print(f"  T = {T:6g} s: [V_H, V_upper] = [{VH:.9e}, {Vu:.9e}] m/s, width {Vu - VH:.5e} m/s "
              f"= {(Vu - VH) / VH:.6e} V_H")
    if len(results) >= 2:
        # slow passage past the fold of cycles: lifetime ~ 1/sqrt(V - V_fold), so V_upper(T) - V_fold ~ 1/T^2
        (T1, a1, b1), (T2, a2, b2) = sorted(results)[-2:]
        V1, V2 = 0.5 * (a1 + b1), 0.5 * (a2 + b2)
        Vf = (T2**2 * V2 - T1**2 * V1) / (T2**2 - T1**2)
        print(f"  T -> inf (extrapolated in 1/T^2 from T = {T1:g}, {T2:g} s): V_upper = {Vf:.9e} m/s, "
              f"width {Vf - VH:.5e} m/s = {(Vf - VH) / VH:.6e} V_H")
    print(f"wall time {time.perf_counter() - t_wall:.1f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
