"""Benchmark of compile time and of its on-disk cache across processes.

Run:  python benchmarks/bench_compile.py [--methods rk4 dp8 rodas4]

For each method m, in fresh interpreters (``subprocess.run([sys.executable, "-c", ...])``):

- *cold*: ``GRANFRIC_CACHE_DIR`` set to a new, empty temporary directory (one per
  method, so no method profits from another's compiled functions): the symbolic
  derivations are recomputed, the kernel module is generated into
  ``<dir>/kernels`` and numba compiles every function the run needs;
- *warm cache*: a second fresh interpreter with the same directory: the
  derivations are read from their pickles and numba loads its machine code from
  ``<dir>/kernels/__pycache__`` (its cache sits beside the generated kernel file,
  checked and printed below);
- *in-process*: the same call again inside each of those interpreters.

Timed in the child: ``import granfric``, then the first
``simulate(preset("dry"), 1.0, method=m)``, then the same call again.  Printed:
the three times of each, the ratios cold/warm, and the load average.  Each cold
compile is run once (it takes minutes); the numbers are wall times on a shared
machine, not asserted.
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

#: the child: times of the import, the first call and the second call, and where numba put its cache
CHILD = r"""
import json, time
t0 = time.perf_counter()
import granfric
from granfric import preset, simulate
t1 = time.perf_counter()
simulate(preset("dry"), 1.0, method={m!r})
t2 = time.perf_counter()
simulate(preset("dry"), 1.0, method={m!r})
t3 = time.perf_counter()
print("RESULT " + json.dumps({{"import": t1 - t0, "first": t2 - t1, "again": t3 - t2}}))
"""


def _child(method: str, cache: Path) -> dict:
    """Times of one fresh interpreter (seconds), with the process wall time around it."""
    env = {**os.environ, "GRANFRIC_CACHE_DIR": str(cache)}
    env.pop("NUMBA_CACHE_DIR", None)  # numba's default: __pycache__ beside the source file
    t0 = time.perf_counter()
    cp = subprocess.run([sys.executable, "-c", CHILD.format(m=method)], env=env,
                        capture_output=True, text=True, check=False)
    wall = time.perf_counter() - t0
    line = next((x for x in cp.stdout.splitlines() if x.startswith("RESULT ")), None)
    if cp.returncode != 0 or line is None:
        raise RuntimeError(f"child for {method} failed ({cp.returncode}):\n{cp.stderr[-3000:]}")
    return {**json.loads(line[7:]), "process": wall}


def _cache_files(cache: Path) -> tuple[int, int, int]:
    """(generated kernel files, numba index/data files beside them, numba files elsewhere under the dir)."""
    kern = cache / "kernels"
    py = list(kern.glob("*.py"))
    beside = [f for f in (kern / "__pycache__").glob("*") if f.suffix in (".nbi", ".nbc")]
    every = [f for f in cache.rglob("*") if f.suffix in (".nbi", ".nbc")]
    return len(py), len(beside), len(every) - len(beside)


def main(argv=None) -> None:
    """Run the cold / warm-cache / in-process measurements and print them."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--methods", nargs="+", default=["rk4", "dp8", "rodas4"])
    args = ap.parse_args(argv)
    print(f"load average {' '.join(f'{x:.2f}' for x in os.getloadavg())} (1, 5, 15 min); "
          f"{os.cpu_count()} cores; python {sys.version.split()[0]}")
    rows = []
    with tempfile.TemporaryDirectory(prefix="granfric-bench-compile-") as top:
        for m in args.methods:
            cache = Path(top) / m
            cache.mkdir()
            cold = _child(m, cache)
            n_py, n_beside, n_else = _cache_files(cache)
            warm = _child(m, cache)
            print(f"{m}: cold done, {n_py} generated kernel file(s), {n_beside} numba cache files in "
                  f"kernels/__pycache__, {n_else} elsewhere under the cache dir; load "
                  f"{os.getloadavg()[0]:.2f}", flush=True)
            rows.append((m, cold, warm))
    print()
    print("seconds; first = import granfric + first simulate(dry, 1 s); again = same call in the same process")
    print(f"{'method':7s} {'import':>15s} {'first call':>17s} {'import+first':>17s} {'again':>15s} "
          f"{'process':>15s}  {'cold/warm (import+first)':>24s}")
    print(f"{'':7s} {'cold':>7s} {'warm':>7s} {'cold':>8s} {'warm':>8s} {'cold':>8s} {'warm':>8s} "
          f"{'cold':>7s} {'warm':>7s} {'cold':>7s} {'warm':>7s}")
    for m, c, w in rows:
        ci, wi = c["import"] + c["first"], w["import"] + w["first"]
        print(f"{m:7s} {c['import']:7.2f} {w['import']:7.2f} {c['first']:8.2f} {w['first']:8.2f} "
              f"{ci:8.2f} {wi:8.2f} {c['again']:7.4f} {w['again']:7.4f} {c['process']:7.2f} "
              f"{w['process']:7.2f}  {ci / wi:10.1f}  (first call alone {c['first'] / w['first']:.1f})")
    print(f"load average at the end {os.getloadavg()[0]:.2f}")


if __name__ == "__main__":
    main()
