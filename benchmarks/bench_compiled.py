"""Benchmark of single-trajectory integration: granfric's methods against a plain scipy script.

Run:  python benchmarks/bench_compiled.py [--cases f2 f8] [--methods auto dop853 radau]
      [--repeat 3] [--rtol 1e-10] [--budget 60] [--json FILE]

The cases (inertia on, m = 0.01 kg from the presets):

* f2: ``preset("dry")`` with V = 110e-6 m/s, k = 135 N/m, t_end = 20 s
  (non-stiff); the plain script uses DOP853.
* f8: ``preset("wet")`` with V = 0.2e-6 m/s, k = 110 N/m, t_end = 8000 s
  (stiff); the plain script uses LSODA.

The plain script is ``plain_solve_ivp_run`` of ``bench_integrate.py`` (one
``scipy.integrate.solve_ivp`` call per phase, stick and release as terminal
events) with its hand-written scalar right-hand side ``_plain_rhs``, reused
as is: its ``solve_ivp`` call is wrapped here to set the scipy method and to
count steps and field evaluations.  Each run is warm (one untimed run first)
and the best wall time of ``--repeat`` is printed, at ``rtol = --rtol``;
for each granfric method of ``--methods`` (the default adds ``dp8`` and
``rodas4`` when :data:`granfric.simulation.methods.METHODS` has them) the
wall time, steps, field evaluations and the ratio plain / granfric (> 1:
granfric is faster).  A run whose projected wall time (from a short probe of
``--probe-steps`` steps, after a short warm-up run, the rate taken after the
first slip) exceeds ``--budget`` seconds is skipped with a note (DOP853 on
the stiff f8 takes far longer than minutes); the reference runs are not
budgeted.

Accuracy: the stick-slip period (mean time between consecutive "slip"
transitions over the second half of the run) of each run, and its relative
difference from a tight reference: the runs of at least two different
methods at rtol = 1e-12 (f2: dop853 and radau, plus dp8; f8: radau and bdf,
plus rodas4; whichever exist), printed with their own relative
disagreement; the reference period is their mean.  The load average is
printed, since the machine may be shared.  Numbers are printed (and written
to ``--json``), never asserted.
"""
from __future__ import annotations

import argparse
import dataclasses
import json
import os
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
import bench_integrate
from bench_integrate import _plain_rhs, plain_solve_ivp_run

from granfric import preset, simulate
from granfric.simulation.methods import METHODS

#: name -> (preset, V m/s, k N/m, t_end s, scipy method of the plain script, reference methods)
CASES = {
    "f2": ("dry", 110e-6, 135.0, 20.0, "DOP853", ("dop853", "radau", "dp8")),
    "f8": ("wet", 0.2e-6, 110.0, 8000.0, "LSODA", ("radau", "bdf", "rodas4")),
}
DEFAULT_METHODS = ("auto", "dop853", "radau")
OPTIONAL_METHODS = ("dp8", "rodas4")
REF_RTOL = 1e-12


def slip_period(transitions, t_end: float) -> float | None:
    """Mean time between consecutive "slip" transitions with t >= t_end / 2 (None if fewer than two)."""
    ts = np.array([t for t, kind in transitions if kind == "slip" and t >= 0.5 * t_end])
    return float(np.diff(ts).mean()) if ts.size >= 2 else None


def _rel(a, b):
    return None if a is None or b is None else abs(a - b) / abs(b)


def plain_run(p, t_end: float, method: str, rtol: float):
    """``plain_solve_ivp_run(p, t_end, _plain_rhs, rtol)`` with scipy ``method``: ``(result, counts)``.

    ``bench_integrate.plain_solve_ivp_run`` calls DOP853; its module-level
    ``solve_ivp`` is replaced for the duration of the call by one that sets
    ``method`` and adds up the steps and field evaluations of each phase.
    """
    real = bench_integrate.solve_ivp
    counts = {"n_steps": 0, "n_rhs_evals": 0, "n_phases": 0}

    def solve_ivp(*args, **kw):
        kw["method"] = method
        sol = real(*args, **kw)
        counts["n_steps"] += sol.t.size - 1
        counts["n_rhs_evals"] += int(sol.nfev)
        counts["n_phases"] += 1
        return sol

    bench_integrate.solve_ivp = solve_ivp
    try:
        with np.errstate(over="ignore", invalid="ignore"):   # rejected trial stages may overflow
            r = plain_solve_ivp_run(p, t_end, _plain_rhs, rtol)
    finally:
        bench_integrate.solve_ivp = real
    r.stats["method"] = method
    return r, counts


def _best(fn, repeat: int):
    """Warm run (untimed), then ``repeat`` timed ones: ``(last result, best wall, all walls)``."""
    out = fn()
    walls = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        walls.append(time.perf_counter() - t0)
    return out, min(walls), walls


def _projected(p, t_end: float, method: str, rtol: float, probe_steps: int) -> float:
    """Wall time of the whole run extrapolated from one of at most ``probe_steps`` steps.

    The first stuck phase (until the first slip) is cheap, so the rate is
    taken from the time after it: a pessimistic estimate when later stick
    phases are cheap too, which is all a budget check needs.
    """
    simulate(p, 1e-3 * t_end, method=method, rtol=rtol)     # compile / load first
    t0 = time.perf_counter()
    r = simulate(p, t_end, method=method, rtol=rtol, max_steps=probe_steps, partial=True)
    w = time.perf_counter() - t0
    t_reached = float(r.t[-1])
    if t_reached >= t_end:
        return w
    t_slip = next((t for t, kind in r.transitions if kind == "slip"), 0.0)
    return w * (t_end - t_slip) / max(t_reached - t_slip, 1e-300)


def run_case(name: str, a) -> dict:
    """Measure one case and print its table; the numbers as a dict."""
    pname, V, k, t_end, plain_method, ref_candidates = CASES[name]
    p = dataclasses.replace(preset(pname), V=V, k=k)
    out = {"case": name, "preset": pname, "V": V, "k": k, "m": p.m, "t_end": t_end, "rtol": a.rtol,
           "repeat": a.repeat, "load_before": os.getloadavg()[0]}
    print(f"\n== {name}: preset {pname!r}, V = {V:g} m/s, k = {k:g} N/m, m = {p.m:g} kg, t_end = {t_end:g} s, "
          f"rtol = {a.rtol:g}, best of {a.repeat} (warm)")
    print(f"   load average {out['load_before']:.2f}")

    # tight reference
    refs = {}
    for m in ref_candidates:
        if m not in METHODS:
            continue
        simulate(p, 1e-3 * t_end, method=m, rtol=REF_RTOL)     # compile / load first
        t0 = time.perf_counter()
        r = simulate(p, t_end, method=m, rtol=REF_RTOL)
        w = time.perf_counter() - t0
        refs[m] = {"period": slip_period(r.transitions, t_end), "wall_time": w, "n_steps": r.stats["n_steps"]}
    periods = [v["period"] for v in refs.values() if v["period"] is not None]
    ref = float(np.mean(periods)) if periods else None
    disagree = (max(periods) - min(periods)) / ref if len(periods) >= 2 else None
    for m, v in refs.items():
        print(f"   reference {m:7s} rtol {REF_RTOL:g}: period {v['period']!r} s  ({v['wall_time']:.2f} s, "
              f"{v['n_steps']} steps)")
    if len(periods) < 2:
        print("   (fewer than two reference methods ran: no disagreement estimate)")
    print(f"   reference period (mean) {ref!r} s; relative disagreement of the references "
          f"{disagree if disagree is None else f'{disagree:.2e}'}")
    out.update(reference={"rtol": REF_RTOL, "runs": refs, "period": ref, "disagreement": disagree})

    # plain scipy script
    (rp, counts), wall_p, walls_p = _best(lambda: plain_run(p, t_end, plain_method, a.rtol), a.repeat)
    per_p = slip_period(rp.transitions, t_end)
    out["plain"] = {"scipy_method": plain_method, "wall_time": wall_p, "walls": walls_p, **counts,
                    "period": per_p, "period_rel_diff": _rel(per_p, ref), "n_transitions": len(rp.transitions)}
    hdr = (f"   {'run':24s} {'wall (s)':>9s} {'steps':>8s} {'f evals':>9s} {'plain/gf':>9s} "
           f"{'period (s)':>20s} {'rel. diff':>9s}")
    print(hdr)

    def row(label, wall, steps, nfev, ratio, per):
        rd = _rel(per, ref)
        print(f"   {label:24s} {wall:9.3f} {steps:8d} {nfev:9d} {ratio:>9s} {per!r:>20s} "
              f"{'-' if rd is None else f'{rd:.2e}':>9s}")

    row(f"plain solve_ivp {plain_method}", wall_p, counts["n_steps"], counts["n_rhs_evals"], "1", per_p)

    out["granfric"] = {}
    for m in a.methods:
        if m not in METHODS:
            print(f"   {m}: not in granfric.simulation.methods.METHODS, skipped")
            continue
        proj = _projected(p, t_end, m, a.rtol, a.probe_steps)
        if proj > a.budget:
            print(f"   {m}: skipped (projected {proj:.0f} s per run > budget {a.budget:g} s)")
            out["granfric"][m] = {"skipped": f"projected {proj:.1f} s > budget {a.budget:g} s"}
            continue
        r, wall, walls = _best(lambda m=m: simulate(p, t_end, method=m, rtol=a.rtol), a.repeat)
        per = slip_period(r.transitions, t_end)
        st = r.stats
        out["granfric"][m] = {"method_used": st["method"], "wall_time": wall, "walls": walls,
                              "n_steps": int(st["n_steps"]), "n_rhs_evals": int(st["n_rhs_evals"]),
                              "ratio_plain_over": wall_p / wall, "period": per,
                              "period_rel_diff": _rel(per, ref), "n_transitions": len(r.transitions)}
        label = m if st["method"] == m else f"{m} -> {st['method']}"
        row(label, wall, int(st["n_steps"]), int(st["n_rhs_evals"]), f"{wall_p / wall:.2f}", per)
    out["load_after"] = os.getloadavg()[0]
    print(f"   load average after {out['load_after']:.2f}")
    return out


def main(argv=None) -> None:
    """Run the cases and print them."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cases", nargs="+", default=list(CASES), choices=list(CASES))
    ap.add_argument("--methods", nargs="+", default=None,
                    help=f"granfric methods (default: {' '.join(DEFAULT_METHODS)} + {' '.join(OPTIONAL_METHODS)} "
                         "when present)")
    ap.add_argument("--repeat", type=int, default=3, help="timed repetitions (best is reported)")
    ap.add_argument("--rtol", type=float, default=1e-10)
    ap.add_argument("--budget", type=float, default=60.0, help="skip runs projected longer than this (s)")
    ap.add_argument("--probe-steps", type=int, default=2000, help="steps of the run that projects the wall time")
    ap.add_argument("--json", default=None, help="also write the numbers to this JSON file")
    a = ap.parse_args(argv)
    if a.methods is None:
        a.methods = list(DEFAULT_METHODS)
        for m in OPTIONAL_METHODS:
            if m in METHODS:
                a.methods.append(m)
            else:
                print(f"note: {m!r} is not in granfric.simulation.methods.METHODS yet, skipped")
    print(f"cores {os.cpu_count()}; methods available: {', '.join(METHODS)}")
    results = [run_case(c, a) for c in a.cases]
    if a.json:
        Path(a.json).write_text(json.dumps({"cases": results}, indent=2))
        print(f"\nwrote {a.json}")


if __name__ == "__main__":
    main()
