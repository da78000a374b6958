"""Benchmark: which batch method draws a phase diagram's boundary more cheaply, at a stated accuracy.

Run:  python benchmarks/bench_batch_adaptive.py [--n 16] [--rtols 1e-6 1e-8 1e-10] [--wet-n 8]

Part 1, the dry_fit preset with inertia on an n x n (V, k) grid over the ranges
of the built-in scene f12 (``granfric/scenes/f12.toml``: V 1e-5..0.1 m/s,
k 10..1e4 N/m, its perturbation dz and run length), computed by
:func:`granfric.scenes.phase.phase_diagram` with the batch ``rk4`` (each point's
default step) and with the adaptive batch ``dp8`` and ``rodas4`` at each rtol.
Per diagram: wall time, its ratio to rk4's (same process, kernels compiled by a
warm-up diagram first, one run each), total steps, the points on the wrong side
of k*(V) and the largest |k - k*(V)| of a wrong-side point, both measured by the
report's own check (:func:`granfric.report.run_chapters.boundary_check`), and the
number of points whose regime differs from the rk4 diagram.

Part 2, the wet preset with inertia (m = 10 g: stiffness ratio ~3e6) on an
8 x 8 grid over the ranges of scene f11: the batch rk4 refuses it (its
ParameterError is printed); ``rodas4`` at rtol 1e-8 runs it (wall time, steps,
regime counts, and the same boundary check against the inertial k*(V)).

Numbers are printed, not asserted; the machine may be shared (load average printed).
"""
from __future__ import annotations

import argparse
import os
import time

import numpy as np

from granfric.model.params import ParameterError, preset
from granfric.report.run_chapters import boundary_check
from granfric.scenes.phase import phase_diagram
from granfric.scenes.scene import load_scene


def _grid(scene: str, n: int) -> dict:
    """``v_range``, ``k_range`` (n points each) and ``dz`` of a built-in scene's phase section."""
    ph = load_scene(scene).phase
    return {"v_range": (ph.v_min, ph.v_max, n), "k_range": (ph.k_min, ph.k_max, n), "dz": list(ph.dz),
            **({"periods": ph.periods} if ph.periods is not None else {})}


def _counts(pd) -> str:
    """``regime count`` of the combined regimes of a diagram."""
    comb = pd.combined
    return ", ".join(f"{r} {int(np.sum(comb == r))}" for r in sorted(set(comb.ravel().tolist())))


def _wrong_lines(label: str, c, pd) -> list[str]:
    """One line per wrong-side point of a boundary check, with the regime rule's reason."""
    out = []
    for V, k, ks, reg in c.wrong:
        i, j = int(np.argmin(np.abs(pd.k - k))), int(np.argmin(np.abs(pd.V - V)))
        why = "" if pd.reason is None else f": {pd.reason[0, i, j]}"
        out.append(f"  {label} wrong side: V {V:.3g} m/s, k {k:.4g} N/m, k* {ks:.4g} N/m, {reg}{why}")
    return out


def _run(params, grid: dict, method: str, rtol: float | None):
    """(diagram, wall seconds) of one diagram with inertia."""
    kw = {} if rtol is None else {"rtol": rtol}
    t0 = time.perf_counter()
    pd = phase_diagram(params, method=method, inertia=True, progress=False, **grid, **kw)
    return pd, time.perf_counter() - t0


def main(argv=None) -> None:
    """Run both parts and print their tables."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=16, help="grid points per axis of the dry_fit diagram")
    ap.add_argument("--rtols", type=float, nargs="+", default=[1e-6, 1e-8, 1e-10])
    ap.add_argument("--wet-n", type=int, default=8, help="grid points per axis of the wet diagram (0: skip)")
    args = ap.parse_args(argv)
    p = preset("dry_fit")
    grid = _grid("f12", args.n)
    for m in ("rk4", "dp8", "rodas4"):                          # compile / load the batch kernels
        phase_diagram(p, V=[1e-3], k=[100.0], method=m, inertia=True, progress=False)
    print(f"load average {' '.join(f'{x:.2f}' for x in os.getloadavg())} (1, 5, 15 min); {os.cpu_count()} cores")
    print(f"dry_fit, inertia, {args.n} x {args.n} grid over f12: V {grid['v_range'][:2]} m/s, "
          f"k {grid['k_range'][:2]} N/m, dz {grid['dz']}", flush=True)
    ref, w_ref = _run(p, grid, "rk4", None)
    rows = [("rk4", "default dt", ref, w_ref)]
    for m in ("dp8", "rodas4"):
        for rtol in args.rtols:
            pd, w = _run(p, grid, m, rtol)
            rows.append((m, f"{rtol:g}", pd, w))
            print(f"  {m} rtol {rtol:g}: {w:.2f} s", flush=True)
    print(f"{'method':7s} {'rtol':>10s} {'wall (s)':>9s} {'/ rk4':>6s} {'steps':>11s} {'wrong side':>11s} "
          f"{'max |k-k*| (N/m)':>17s} {'max k/k*':>9s} {'!= rk4':>7s}  regimes")
    ref_comb = ref.combined
    for m, tol, pd, w in rows:
        c = boundary_check("f12", pd)
        diff = int(np.sum(pd.combined != ref_comb))
        print(f"{m:7s} {tol:>10s} {w:9.2f} {w / w_ref:6.2f} {pd.stats['n_steps']:11.3e} "
              f"{f'{c.n_wrong}/{c.n_compared}':>11s} {c.max_distance:17.4g} {c.max_factor:9.4g} {diff:7d}  "
              f"{_counts(pd)}")
    for m, tol, pd, _w in rows:
        for line in _wrong_lines(f"{m} {tol}", boundary_check("f12", pd), pd):
            print(line)
    if args.wet_n:
        pw = preset("wet")
        wgrid = _grid("f11", args.wet_n)
        print(f"\nwet, inertia, {args.wet_n} x {args.wet_n} grid over f11: V {wgrid['v_range'][:2]} m/s, "
              f"k {wgrid['k_range'][:2]} N/m, dz {wgrid['dz']}")
        try:
            _run(pw, wgrid, "rk4", None)
            print("  rk4: ran (not refused)")
        except ParameterError as e:
            print(f"  rk4 refused (ParameterError): {e}")
        pd, w = _run(pw, wgrid, "rodas4", 1e-8)
        c = boundary_check("f11 inertial", pd)
        print(f"  rodas4 rtol 1e-8: {w:.2f} s, {pd.stats['n_steps']:.3e} steps, regimes: {_counts(pd)}; "
              f"wrong side of k*(V) {c.n_wrong}/{c.n_compared}, max |k - k*| {c.max_distance:.4g} N/m")
        for line in _wrong_lines("rodas4 1e-8", c, pd):
            print(line)
    print(f"load average at the end {os.getloadavg()[0]:.2f}")


if __name__ == "__main__":
    main()
