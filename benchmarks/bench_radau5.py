"""Benchmark of the radau5 step: the package's kernel against the one of an earlier commit, in one process.

Run:  python benchmarks/bench_radau5.py [--base COMMIT] [--repeat N] [--rtol 1e-6 1e-8 1e-10] [--case f8 ageing]

The earlier kernel is the module ``granfric/simulation/engine/radau5.py`` of ``--base`` (default
``bc2b002``, the stateless step: one Jacobian and both factorisations per step, Newton from ``Z = 0``),
taken with ``git show`` into a temporary directory and imported from there as ``radau5_base``; the
engine's table of steppers points ``method="radau5"`` at it for the base runs only.  Nothing of it
enters the package.

Cases (``simulate(p, t_end, method=..., rtol=...)``, the default ``atol``):

``f8``
    the paper's wet case ``granfric.preset("wet", V=0.2e-6, k=110.0)``, 8000 s from rest (stick-slip).
``ageing``
    ``load_model("rate-state-ageing").values("lab", k=450.0)``, 2000 s from steady sliding (stiff).

Printed per case and rtol: the CPU time (``time.process_time``, best of ``--repeat`` runs, the base, the new
kernel and ``rodas4`` interleaved, after a warm-up run of each), the steps (rejected), Jacobians, LU
factorisations and field evaluations of each, and the difference between the base and the new run: the last
state in units of its tolerance (``max_i |y_new - y_base| / (atol_i + rtol |y_base|)``) and, where the run has
events, the largest difference of their times (s), both runs having the same events.  Numbers are printed,
not asserted.
"""
from __future__ import annotations

import argparse
import importlib
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

import granfric
from granfric import load_model, simulate
from granfric.simulation.engine import driver

ROOT = Path(__file__).resolve().parents[1]
MODULE = "granfric/simulation/engine/radau5.py"
CASES = {
    "f8": (lambda: granfric.preset("wet", V=0.2e-6, k=110.0), 8000.0),
    "ageing": (lambda: load_model("rate-state-ageing").values("lab", k=450.0), 2000.0),
}


def base_stepper(commit: str) -> driver.Stepper:
    """The radau5 stepper of ``commit``, imported from a temporary copy of its module."""
    source = subprocess.run(["git", "show", f"{commit}:{MODULE}"], cwd=ROOT, check=True, capture_output=True,
                            text=True).stdout
    where = Path(tempfile.mkdtemp(prefix="granfric-radau5-base-"))
    (where / "radau5_base.py").write_text(source)
    sys.path.insert(0, str(where))
    importlib.import_module("radau5_base")
    return driver.Stepper("radau5", "radau5_base", "radau5_step", 3, True)


def run(p, t_end: float, method: str, rtol: float, stepper: driver.Stepper | None = None):
    """``simulate`` with ``method``; ``stepper``: the radau5 stepper it runs (the package's when None)."""
    own = driver.STEPPERS["radau5"]
    if stepper is not None:
        driver.STEPPERS["radau5"] = stepper
    try:
        t0 = time.process_time()
        r = simulate(p, t_end, method=method, rtol=rtol)
        return time.process_time() - t0, r
    finally:
        driver.STEPPERS["radau5"] = own


def counts(r) -> str:
    """Steps (rejected), Jacobians, LUs, field evaluations of a run."""
    s = r.stats
    return (f"{s['n_steps']:7d} ({s['n_rejected']:4d}) {s['n_jac_evals']:7d} {s['n_lu']:7d} "
            f"{s['n_rhs_evals']:8d}")


def difference(base, new, rtol: float) -> str:
    """The last states' difference in tolerance units and the largest difference of the event times."""
    atol = np.asarray(base.stats["atol"], dtype=float)
    yb, yn = base.y[-1], new.y[-1]
    last = float(np.max(np.abs(yn - yb) / (atol + rtol * np.abs(yb))))
    text = f"last state {last:.2g} tol"
    if base.events or new.events:
        if len(base.events) != len(new.events):
            return text + f", events {len(base.events)} vs {len(new.events)}"
        dt = max(abs(a.t - b.t) for a, b in zip(base.events, new.events, strict=True))
        text += f", {len(base.events)} events within {dt:.2g} s"
    return text


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--base", default="bc2b002", help="the commit of the earlier kernel")
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--rtol", type=float, nargs="+", default=[1e-6, 1e-8, 1e-10])
    ap.add_argument("--case", nargs="+", choices=sorted(CASES), default=list(CASES))
    args = ap.parse_args()
    base = base_stepper(args.base)
    print(f"load average {os.getloadavg()[0]:.2f}; base {args.base}; best of {args.repeat} CPU times")
    print(f"{'case':7s} {'rtol':6s} {'kernel':7s} {'ms':>7s} {'steps (rej)':>14s} {'jac':>7s} {'lu':>7s} "
          f"{'field':>8s}")
    for name in args.case:
        make, t_end = CASES[name]
        p = make()
        for rtol in args.rtol:
            kinds = {"base": ("radau5", base), "new": ("radau5", None), "rodas4": ("rodas4", None)}
            best = {k: np.inf for k in kinds}
            result = {}
            for k, (method, stepper) in kinds.items():
                result[k] = run(p, t_end, method, rtol, stepper)[1]
            for _ in range(args.repeat):
                for k, (method, stepper) in kinds.items():
                    best[k] = min(best[k], run(p, t_end, method, rtol, stepper)[0])
            for k in kinds:
                print(f"{name:7s} {rtol:<6.0e} {k:7s} {1e3 * best[k]:7.2f} {counts(result[k])}")
            print(f"{'':15s}new/base {best['new'] / best['base']:.2f}, new/rodas4 {best['new'] / best['rodas4']:.2f};"
                  f" new - base: {difference(result['base'], result['new'], rtol)}")


if __name__ == "__main__":
    main()
