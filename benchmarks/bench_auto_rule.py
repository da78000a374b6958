"""Benchmark of the ``method="auto"`` rule: what it picks, its error over rtol and its warm wall time.

Run:  python benchmarks/bench_auto_rule.py [--cases grazing settling f2 f8 ageing phase] [--repeat 5]
      [--json FILE]

Run it under two trees (``PYTHONPATH=<tree>``) to compare two versions of the rule; the references are
computed in each process, by scipy's methods through granfric (so they are the same in both):

grazing, settling
    the runs of ``tests/simulation/test_tolerance_honoured.py``: dry, V = 1e-2 m/s, from ``z_c - 1e-6`` m,
    k = 146.8824 N/m (steady sliding unstable, the oscillation grows) and k = 387.12 N/m (stable, lightly
    damped: 128 periods per decay time), 9.5 s; the state at 9.5 s against scipy DOP853 at rtol 1e-13, each
    component over its scale (``|s|`` there, V, z_m) and over rtol; rtol 1e-5, 1e-7, 1e-9.
f2
    ``benchmarks/bench_compiled.py``'s f2: dry, V = 110e-6 m/s, k = 135 N/m, from rest, 20 s; the stick and
    slip times against scipy DOP853 at rtol 1e-13, over ``rtol t_end``; rtol 1e-8, 1e-10.
f8
    its f8: wet, V = 0.2e-6 m/s, k = 110 N/m, from rest, 8000 s (stiff); the slip times against scipy Radau at
    rtol 1e-12, over ``rtol t_end``; rtol 1e-8, 1e-10.
ageing
    the README's rate-state-ageing run: lab, k = 450 N/m, 2000 s from steady sliding with s scaled by 1.001; the
    state at 200 times against scipy Radau at rtol 1e-12, each column over ``rtol`` times its largest value;
    rtol 1e-8, 1e-10.
phase
    ``phase_diagram(method="auto")`` wall time: the dry_fit preset 6 x 6 (V 1e-5 to 1e-2 m/s, k 10 to 1e4 N/m),
    the wet preset 4 x 4 with inertia (V 1e-7 to 1e-5 m/s, k 30 to 300 N/m), the rate-state-ageing 8 x 8 of
    ``bench_phase_models.py``; the methods the rule chose.

Each timed run is warm (one untimed run first), the best of ``--repeat``.  Numbers are printed, not asserted.
"""
from __future__ import annotations

import argparse
import json
import os
import time
import warnings

import numpy as np

from granfric import preset, simulate
from granfric.model.catalog import load_model
from granfric.scenes.phase import phase_diagram
from granfric.simulation.state import fixed_point_state

T_GRAZE = 9.5


def _best(fn, repeat):
    fn()
    best, out = np.inf, None
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t0)
    return out, best


def _graze(k, method, rtol):
    p = preset("dry").replace(V=1e-2, k=k)
    r = simulate(p, T_GRAZE, y0=fixed_point_state(p, -1e-6), method=method, rtol=rtol, t_eval=np.array([T_GRAZE]))
    return r, np.array([r.s[-1], r.v[-1], r.z[-1]]), p


def oscillation(name, k, repeat):
    _, y_ref, p = _graze(k, "dop853", 1e-13)
    scale = np.array([abs(y_ref[0]), p.V, p.z_m])
    out = []
    for rtol in (1e-5, 1e-7, 1e-9):
        (r, y, _), wall = _best(lambda rtol=rtol: _graze(k, "auto", rtol), repeat)
        out.append({"case": name, "rtol": rtol, "method": r.stats["method"], "steps": r.stats["n_steps"],
                    "error_over_rtol": float(np.max(np.abs(y - y_ref) / scale) / rtol), "wall_s": wall})
    return out


def _times(r, kinds=("stick", "slip")):
    return np.array([t for t, kind in r.transitions if kind in kinds])


def events(name, p, t_end, ref_method, repeat, kinds=("stick", "slip")):
    t_ref = _times(simulate(p, t_end, method=ref_method, rtol=1e-13 if ref_method == "dop853" else 1e-12), kinds)
    out = []
    for rtol in (1e-8, 1e-10):
        r, wall = _best(lambda rtol=rtol: simulate(p, t_end, rtol=rtol), repeat)
        t = _times(r, kinds)
        err = float(np.abs(t - t_ref).max() / (rtol * t_end)) if t.size == t_ref.size else float("nan")
        out.append({"case": name, "rtol": rtol, "method": r.stats["method"], "steps": r.stats["n_steps"],
                    "events": int(t.size), "error_over_rtol": err, "wall_s": wall})
    return out


def ageing(repeat):
    from granfric.analysis.hopf import steady_values
    p = load_model("rate-state-ageing").values("lab", k=450.0)
    y0 = np.array(steady_values(p)[0], dtype=float)
    y0[0] *= 1.001
    grid = np.linspace(10.0, 2000.0, 200)

    def cols(r):
        return np.asarray(r.y, dtype=float)

    ref = simulate(p, 2000.0, y0=y0, method="radau", rtol=1e-12, t_eval=grid)
    Y = cols(ref)
    out = []
    for rtol in (1e-8, 1e-10):
        r, wall = _best(lambda rtol=rtol: simulate(p, 2000.0, y0=y0, rtol=rtol, t_eval=grid), repeat)
        err = float(np.max(np.abs(cols(r) - Y) / np.abs(Y).max(axis=0)) / rtol)
        out.append({"case": "ageing", "rtol": rtol, "method": r.stats["method"], "steps": r.stats["n_steps"],
                    "error_over_rtol": err, "wall_s": wall})
    return out


def phase(repeat):
    warnings.simplefilter("ignore")
    grids = {
        "phase dry_fit 6x6": (preset("dry_fit"), np.geomspace(1e-5, 1e-2, 6), np.geomspace(10.0, 1e4, 6)),
        "phase wet 4x4": (preset("wet"), np.geomspace(1e-7, 1e-5, 4), np.geomspace(30.0, 300.0, 4)),
        "phase rate-state-ageing 8x8": (load_model("rate-state-ageing").values("lab"), np.geomspace(1e-7, 1e-5, 8),
                                        np.geomspace(100.0, 2500.0, 8)),
    }
    out = []
    for name, (p, V, k) in grids.items():
        pd, wall = _best(lambda p=p, V=V, k=k: phase_diagram(p, V, k, method="auto", progress=False), repeat)
        out.append({"case": name, "method": pd.method, "steps": int(pd.stats["n_steps"]), "wall_s": wall})
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cases", nargs="+", default=["grazing", "settling", "f2", "f8", "ageing", "phase"])
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--json", default=None)
    args = ap.parse_args()
    print(f"load average {' '.join(f'{x:.2f}' for x in os.getloadavg())}", flush=True)
    rows = []
    for case in args.cases:
        if case == "grazing":
            rows += oscillation(case, 146.8824, args.repeat)
        elif case == "settling":
            rows += oscillation(case, 387.12, args.repeat)
        elif case == "f2":
            rows += events(case, preset("dry").replace(V=110e-6, k=135.0), 20.0, "dop853", args.repeat)
        elif case == "f8":
            rows += events(case, preset("wet").replace(V=0.2e-6, k=110.0), 8000.0, "radau", args.repeat, ("slip",))
        elif case == "ageing":
            rows += ageing(args.repeat)
        elif case == "phase":
            rows += phase(max(1, args.repeat // 2))
        for row in rows:
            if row.get("_printed"):
                continue
            row["_printed"] = True
            err = f" error/rtol {row['error_over_rtol']:8.3g}" if "error_over_rtol" in row else ""
            tol = f" rtol {row['rtol']:g}" if "rtol" in row else ""
            print(f"{row['case']:28s}{tol:11s} {row['method']:14s} steps {row['steps']:8d}{err} "
                  f"wall {row['wall_s'] * 1e3:9.2f} ms", flush=True)
    if args.json:
        with open(args.json, "w") as f:
            json.dump([{k: v for k, v in r.items() if k != "_printed"} for r in rows], f, indent=1)


if __name__ == "__main__":
    main()
