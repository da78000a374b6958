"""Benchmark: simulated phase diagrams and the two headline scenes.

Run:  python benchmarks/bench_phase.py [--quick] [--json]

Measures, in this process (numba kernels already compiled by a warm-up call):
- ``granfric simulate f2`` and ``f8`` (via run_scene): wall time, steps, summary;
- the phase diagrams of the built-in scenes f12 (dry_fit, with inertia, 12 x 12)
  and f11 (wet, quasi-static, 10 x 10): grid size, RK4 steps, wall time, and the
  agreement of the classification with the analytic k*(V) away from the line.
"""
from __future__ import annotations

import argparse
import json
import time

import numpy as np

from granfric.analysis.numeric import k_star, k_star_quasistatic
from granfric.model.params import preset
from granfric.scenes.phase import phase_diagram
from granfric.scenes.scene import load_scene, run_scene


def _agreement(pd, curve):
    ratio = pd.k[:, None] / curve[None, :]
    ok = np.abs(np.log(ratio)) > 0.1
    sim = pd.regime[0] != "steady"
    return int((sim == (ratio < 1))[ok].sum()), int(ok.sum())


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true", help="6 x 6 grids")
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    phase_diagram(preset("dry"), V=[1e-3], k=[100.0], progress=False)      # warm-up / compile
    out = {}
    for name in ("f2", "f8"):
        t0 = time.perf_counter()
        r = run_scene(name)
        out[name] = {"wall_time": time.perf_counter() - t0, "method": r.method,
                     "n_steps": r.result.stats.get("n_steps"), "summary": r.summary.as_dict() if r.summary else None,
                     "notes": r.notes}
    for name in ("f12", "f11"):
        sc = load_scene(name)
        over = {"phase.n_v": 6, "phase.n_k": 6} if args.quick else None
        t0 = time.perf_counter()
        r = run_scene(sc, overrides=over, progress=False)
        pd = r.phase
        curve = k_star(pd.params, V=pd.V) if pd.inertia else k_star_quasistatic(pd.params, V=pd.V)
        agree, n_ok = _agreement(pd, curve)
        out[name] = {"grid": [len(pd.k), len(pd.V), len(pd.dz)], "n_points": pd.n_points,
                     "n_steps": pd.stats["n_steps"], "wall_time": time.perf_counter() - t0,
                     "method": pd.method, "inertia": pd.inertia,
                     "agree_with_k_star": f"{agree}/{n_ok} points more than 10 % from the line"}
    if args.json:
        print(json.dumps(out, indent=2, default=float))
        return
    for name, d in out.items():
        print(name, {k: v for k, v in d.items() if k not in ("summary", "notes")})
        if "summary" in d:
            print("   summary", d["summary"])


if __name__ == "__main__":
    main()
