"""Throughput of the compiled batch kernel: the generated kernels against a reference tree, in one run.

Run:  python benchmarks/bench_kernels.py [--commit C | --base DIR] [--repeat 3] [--n 20] [--t-end 10]

The reference tree is a commit of this repository (``--commit``, default the
last commit with the hand-written kernels, :data:`BASE_COMMIT`), extracted with
``git archive`` into a temporary directory, or a tree ``--base DIR``; either
kernel layout works (the hand-written ``granfric._kernels`` or the generated
``granfric.simulation.kernels``).

Workload (the one of ``bench_integrate.py``): ``simulate_batch`` of the
``dry_fit`` preset on an n x n log grid, V in [1e-5, 1e-1] m/s and k in
[10, 1e4] N/m, ``t_end`` per point, default RK4 step per point.

Each measurement is a fresh subprocess that imports one tree (the reference
through ``PYTHONPATH=<base>``, or this checkout), makes a warm-up call (which
compiles the kernels or loads them from numba's cache), then times one batch.
The two trees alternate, ``--repeat`` times each, and the best time of each is
kept, so that a change of the machine's load affects both alike (the machine
may be shared: only the ratio is meaningful).  Two rates are printed, in
point-steps per second: the kernel call ``run_batch`` alone (the batch kernel:
the compiled RK4 loop, events and summaries) and the whole ``simulate_batch``
(kernel plus the Python set-up of the points).  The reference tree is not
written to: its numba cache goes to a temporary directory and no bytecode is
written.
"""
from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
#: the last commit whose kernels were written by hand (flat layout: granfric._kernels)
BASE_COMMIT = "9b6650a"
#: grid of the workload
V_RANGE, K_RANGE = (1e-5, 1e-1), (10.0, 1e4)
#: duration of the warm-up batch (s) and its points
WARMUP_T_END, WARMUP_POINTS = 0.01, 2
#: a rate within this fraction of the reference counts as kept
TARGET_RATIO = 0.95


def _kernel_module(tree: str):
    """The kernel module that the tree's ``simulate_batch`` calls ``run_batch`` on (either layout)."""
    try:
        from granfric.simulation.kernels import kernels_for
    except ImportError:
        import granfric._kernels as K
        return K
    return kernels_for()


def _timed(fn, log: list):
    """``fn`` that appends the wall time of each call to ``log``."""
    def wrapper(*args):
        t0 = time.perf_counter()
        out = fn(*args)
        log.append(time.perf_counter() - t0)
        return out
    return wrapper


def worker(tree: str, n: int, t_end: float) -> dict:
    """One measurement in this process: warm-up, then one timed batch."""
    import granfric
    from granfric import preset, simulate_batch

    p = preset("dry_fit")
    VV, KK = np.meshgrid(np.logspace(*np.log10(V_RANGE), n), np.logspace(*np.log10(K_RANGE), n))
    K = _kernel_module(tree)
    kernel_times: list[float] = []
    K.run_batch = _timed(K.run_batch, kernel_times)
    simulate_batch(p, WARMUP_T_END, k=KK.ravel()[:WARMUP_POINTS], V=VV.ravel()[:WARMUP_POINTS])
    kernel_times.clear()
    t0 = time.perf_counter()
    b = simulate_batch(p, t_end, k=KK, V=VV)
    wall = time.perf_counter() - t0
    regimes = {str(r): int((b["regime"] == r).sum()) for r in np.unique(b["regime"])}
    return {"tree": tree, "file": granfric.__file__, "steps": int(np.sum(b["n_steps"])), "wall": wall,
            "kernel": sum(kernel_times), "regimes": regimes}


def _run_worker(tree: str, base: Path, args, numba_dir: str) -> dict:
    """One measurement of ``tree`` in a fresh subprocess (the reference imported through PYTHONPATH)."""
    env = dict(os.environ, NUMBA_CACHE_DIR=numba_dir)
    env.pop("PYTHONPATH", None)
    if tree == "base":
        env.update(PYTHONPATH=str(base), PYTHONDONTWRITEBYTECODE="1")
    cmd = [sys.executable, str(Path(__file__).resolve()), "--worker", tree, "--n", str(args.n),
           "--t-end", str(args.t_end)]
    out = subprocess.run(cmd, env=env, cwd=tempfile.gettempdir(), capture_output=True, text=True)
    if out.returncode != 0:
        sys.exit(f"the {tree} worker failed (tree {base if tree == 'base' else ROOT}):\n{out.stderr.strip()}")
    return json.loads(out.stdout.strip().splitlines()[-1])


def main() -> None:
    """Alternate the two trees in subprocesses, or be one measurement (``--worker``)."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--base", type=Path, default=None,
                    help="reference tree (imported through PYTHONPATH)")
    ap.add_argument("--commit", default=BASE_COMMIT,
                    help=f"reference commit, extracted with git archive (default {BASE_COMMIT})")
    ap.add_argument("--repeat", type=int, default=3, help="measurements per tree (the best is kept)")
    ap.add_argument("--n", type=int, default=20, help="grid points per axis")
    ap.add_argument("--t-end", type=float, default=10.0, help="duration per point (s)")
    ap.add_argument("--worker", choices=("base", "current"), help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.worker:
        print(json.dumps(worker(args.worker, args.n, args.t_end)))
        return
    runs: dict[str, list[dict]] = {"base": [], "current": []}
    with tempfile.TemporaryDirectory(prefix="granfric-bench-") as tmp:
        if args.base is None:
            args.base = _extract(args.commit, Path(tmp) / "base")
        if not (args.base / "granfric" / "__init__.py").is_file():
            sys.exit(f"--base {args.base}: not a granfric tree (no granfric/__init__.py)")
        numba_dir = str(Path(tmp) / "numba")
        for _ in range(args.repeat):
            for tree in ("base", "current"):
                runs[tree].append(_run_worker(tree, args.base, args, numba_dir))
    _report(runs, args)


def _extract(commit: str, dest: Path) -> Path:
    """The tree of ``commit`` of this repository, written to ``dest`` (``git archive``)."""
    dest.mkdir(parents=True)
    archive = subprocess.run(["git", "-C", str(ROOT), "archive", commit], capture_output=True, check=False)
    if archive.returncode != 0:
        sys.exit(f"cannot extract the reference commit {commit} (a git checkout with its history is needed; "
                 f"or give --base DIR): {archive.stderr.decode().strip()}")
    subprocess.run(["tar", "-x", "-C", str(dest)], input=archive.stdout, check=True)
    return dest


def _report(runs: dict[str, list[dict]], args) -> None:
    """Print both rates of each tree (best of its runs) and the ratios current/base."""
    best = {tree: {key: min(r[key] for r in rs) for key in ("kernel", "wall")} for tree, rs in runs.items()}
    steps = {tree: rs[0]["steps"] for tree, rs in runs.items()}
    print(f"grid {args.n} x {args.n} (V {V_RANGE[0]:g}..{V_RANGE[1]:g} m/s, k {K_RANGE[0]:g}..{K_RANGE[1]:g} N/m), "
          f"t_end {args.t_end:g} s, dry_fit; best of {args.repeat} alternating runs; cores {os.cpu_count()}")
    for tree, rs in runs.items():
        times = {key: ", ".join(f"{r[key]:.3f}" for r in rs) for key in ("kernel", "wall")}
        print(f"{tree:8s} {rs[0]['file']}")
        print(f"         point-steps {steps[tree]:.4e}, regimes {rs[0]['regimes']}")
        print(f"         run_batch      {steps[tree] / best[tree]['kernel']:.3e} point-steps/s   "
              f"(times {times['kernel']} s)")
        print(f"         simulate_batch {steps[tree] / best[tree]['wall']:.3e} point-steps/s   "
              f"(times {times['wall']} s)")
    for key, label in (("kernel", "run_batch"), ("wall", "simulate_batch")):
        ratio = (steps["current"] / best["current"][key]) / (steps["base"] / best["base"][key])
        verdict = "kept" if ratio >= TARGET_RATIO else "below target"
        print(f"ratio current/base, {label}: {ratio:.3f}  (target >= {TARGET_RATIO}: {verdict})")


if __name__ == "__main__":
    main()
