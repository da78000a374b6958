"""Benchmark of ``method="auto"``: what it picks, and what that costs against the alternatives.

Run:  python benchmarks/bench_auto.py [--case stick-slip|settling] [--t-end T] [--no-with-scipy]

Two cases, both of the dry preset, one process, rtol 1e-8 (the default) for
every adaptive method:

``--case stick-slip`` (default)
    ``simulate(preset("dry"), 2000.0)``: about 1050 stick-slip cycles,
    stiffness ratio ~1e3 (non-stiff), steady sliding unstable, so ``auto``
    picks the compiled explicit ``dp8``.  Compared with ``dp8`` itself, the
    compiled fixed-step ``rk4`` at its default step (about 3.6e7 steps,
    ``max_steps`` raised to 1e8) and, with ``--with-scipy`` (default on), the
    scipy ``dop853`` (a Python call per field evaluation; one run, 30-100 s).
    Agreement: the mean stick-slip period over the second half
    (``summarize(r).period``), relative to the scipy ``dop853`` when it ran,
    else to ``dp8``.
``--case settling``
    dry with k = 2000 N/m, 200 s: steady sliding is linearly stable there, the
    run settles on the fixed point and ``auto`` picks ``rodas4``.  Compared with
    ``dp8``, ``rodas4`` and ``rk4`` (scipy ``dop853`` too with ``--with-scipy``).
    Agreement: the regime of each and the final spring force relative to ``rodas4``.

Printed: the load average, the method ``auto`` chose and its reason, the
wall time of each method (kernels compiled by a warm-up call first; best of 2
runs, the scipy run once), its steps, and the ratio of each wall time to
``auto``'s, all measured in the same process.  Numbers are printed, not asserted.
"""
from __future__ import annotations

import argparse
import os
import time

from granfric import preset, simulate, summarize

#: step budget of the fixed-step run (the default 1e7 stops a 2000 s dry run at ~553 s)
RK4_MAX_STEPS = 10**8
#: the cases: (preset, parameter changes, default t_end, compiled methods besides auto)
CASES = {
    "stick-slip": ("dry", {}, 2000.0, ("dp8", "rk4")),
    "settling": ("dry", {"k": 2000.0}, 200.0, ("dp8", "rodas4", "rk4")),
}


def _timed(params, t_end: float, method: str, repeat: int = 2):
    """``(result, best wall seconds over repeat runs)``."""
    kw = {"max_steps": RK4_MAX_STEPS} if method == "rk4" else {}
    best, r = float("inf"), None
    for _ in range(repeat):
        t0 = time.perf_counter()
        r = simulate(params, t_end, method=method, **kw)
        best = min(best, time.perf_counter() - t0)
    return r, best


def main(argv=None) -> None:
    """Run the comparison of one case and print it."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--case", choices=sorted(CASES), default="stick-slip")
    ap.add_argument("--t-end", type=float, default=None, help="simulated time (s); default per case")
    ap.add_argument("--with-scipy", action=argparse.BooleanOptionalAction, default=None,
                    help="also run scipy dop853 once (default: on for stick-slip, off for settling)")
    args = ap.parse_args(argv)
    name, changes, t_default, methods = CASES[args.case]
    t_end = t_default if args.t_end is None else args.t_end
    with_scipy = (args.case == "stick-slip") if args.with_scipy is None else args.with_scipy
    p = preset(name).replace(**changes) if changes else preset(name)
    for m in ("rk4", "dp8", "rodas4"):
        simulate(p, 1.0, method=m)                              # compile / load the kernels first
    print(f"load average {' '.join(f'{x:.2f}' for x in os.getloadavg())} (1, 5, 15 min); case {args.case}: "
          f"{name}{''.join(f', {k} = {v:g}' for k, v in changes.items())}, t_end = {t_end:g} s")
    runs = [("auto", *_timed(p, t_end, "auto"))]
    print(f"auto -> {runs[0][1].stats['method']}: {runs[0][1].stats.get('auto_reason', '')}", flush=True)
    for m in methods:
        runs.append((m, *_timed(p, t_end, m)))
    if with_scipy:
        runs.append(("dop853", *_timed(p, t_end, "dop853", repeat=1)))
    sums = {n: summarize(r).as_dict() for n, r, _w in runs}
    w_auto = runs[0][2]
    if args.case == "stick-slip":
        ref = "dop853" if with_scipy else "dp8"
        p_ref = sums[ref]["period"]
        print(f"{'run':7s} {'method':7s} {'wall (s)':>9s} {'/ auto':>7s} {'steps':>10s} {'slips':>6s} "
              f"{'period (s)':>18s} {'vs ' + ref:>10s}")
        for n, r, w in runs:
            s = sums[n]
            per = s["period"]
            rel = f"{abs(per - p_ref) / p_ref:.2e}" if per and p_ref else "-"
            print(f"{n:7s} {r.stats['method']:7s} {w:9.4f} {w / w_auto:7.2f} {r.stats['n_steps']:>10d} "
                  f"{s['n_slips']:6d} {per!r:>18s} {rel:>10s}")
    else:
        f_ref = float(runs[[n for n, _r, _w in runs].index("rodas4")][1].spring_force[-1])
        print(f"{'run':7s} {'method':7s} {'wall (s)':>9s} {'/ auto':>7s} {'steps':>10s} {'regime':>11s} "
              f"{'final F (N)':>22s} {'vs rodas4':>10s}")
        for n, r, w in runs:
            f_end = float(r.spring_force[-1])
            print(f"{n:7s} {r.stats['method']:7s} {w:9.4f} {w / w_auto:7.2f} {r.stats['n_steps']:>10d} "
                  f"{sums[n]['regime']:>11s} {f_end!r:>22s} {abs(f_end - f_ref) / abs(f_ref):10.2e}")
    print("wall-time ratios: " + ", ".join(f"{n} / auto = {w / w_auto:.2f}" for n, _r, w in runs[1:]))
    print(f"load average at the end {os.getloadavg()[0]:.2f}")


if __name__ == "__main__":
    main()
