"""Benchmark: ``granfric simulate f2`` on an empty cache, and where numba spends the time.

Run:  python benchmarks/bench_cold_simulate.py [--runs 3] [--kernels N] [--profile] [--tree DIR]
      [--command simulate f2 --json]

*cold* (``--runs``): the command in a fresh process (``python -m granfric ...`` with ``PYTHONPATH`` the
checkout ``--tree``, default this one) with ``NUMBA_CACHE_DIR`` and ``GRANFRIC_CACHE_DIR`` both new, empty
directories; then *warm*: once more on the caches the last cold run left.  Printed: wall seconds and the CPU
seconds of the process (user + system).

*kernels* (``--kernels N``): N fresh processes on empty caches that compile only the engine functions a dp8 run
of the paper's model needs (the hybrid driver, the exact flow at rest, dp8), each timed (wall and CPU).  To
compare two trees on a shared machine run one of each at the same time (both see the same load) and read the
ratio of their CPU seconds: one after the other, the same tree's times varied by 1.5x at load 6-11.

*profile* (``--profile``): one cold run in process under numba's event recorders (``numba:compile``,
``numba:run_pass``, ``numba:llvm_lock``): per function its inclusive seconds (with the compilation of the
callees it compiles first) and the number of its compilations, its own seconds in numba's passes (without
nested compilations) and with the LLVM lock held (LLVM's optimisation and code generation, which at each
function's finalisation cover the callees linked into its library); then the own seconds per pass, and per
function and pass.

The load average is printed with each run (a shared machine: read the times with it).  Nothing is asserted.
"""
from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

PROFILE_CHILD = r"""
import collections, sys, time
from numba.core import event
from granfric.cli import main
t0 = time.perf_counter()
with event.install_recorder("numba:compile") as rec, event.install_recorder("numba:run_pass") as passes, \
        event.install_recorder("numba:llvm_lock") as llvm:
    try:
        main(sys.argv[1:])
    except SystemExit:
        pass
total = time.perf_counter() - t0
def name_of(kind, data):
    if kind == "numba:llvm_lock":
        return "llvm"
    if kind == "numba:compile":
        f = data["dispatcher"].py_func
        return f.__module__.rsplit(".", 1)[-1] + "." + f.__name__
    return data["module"].rsplit(".", 1)[-1] + "." + data["qualname"]
events = sorted([(ts, ev) for ts, ev in rec.buffer + passes.buffer + llvm.buffer], key=lambda x: x[0])
incl = collections.defaultdict(float)
count = collections.Counter()
own = collections.defaultdict(float)
own_pass = collections.defaultdict(float)
own_fp = collections.defaultdict(float)
llvm_of = collections.defaultdict(float)
outermost = 0.0
stack = []                       # [kind, name, pass, start, child time]
for ts, ev in events:
    kind = ev.kind
    if ev.is_start:
        nm = name_of(kind, ev.data)
        ps = ""
        if kind == "numba:run_pass":
            ps = ev.data["name"].split(" [")[0]
        elif kind == "numba:llvm_lock":
            ps = "llvm (lock held)"
        stack.append([kind, nm, ps, ts, 0.0])
    else:
        k, nm, ps, t_start, child = stack.pop()
        dur = ts - t_start
        if stack:
            stack[-1][4] += dur
        if k == "numba:compile":
            incl[nm] += dur
            count[nm] += 1
            if not any(e[0] == "numba:compile" for e in stack):
                outermost += dur
        elif k == "numba:llvm_lock":
            own_pass[ps] += dur - child
            fn = next((e[1] for e in reversed(stack) if e[0] == "numba:run_pass"), "?")
            llvm_of[fn] += dur - child
        else:
            own[nm] += dur - child
            own_pass[ps] += dur - child
            own_fp[(nm, ps)] += dur - child
print(f"PROFILE total {total:.2f} s in process, of which {outermost:.2f} s compiling", file=sys.stderr)
print("PROFILE inclusive s, count, own s (its passes without nested compilations), function", file=sys.stderr)
for nm, sec in sorted(incl.items(), key=lambda kv: -kv[1])[:30]:
    print(f"PROFILE {sec:8.2f} x{count[nm]:<3d} own {own[nm]:6.2f} (llvm {llvm_of[nm]:6.2f})  {nm}", file=sys.stderr)
print("PROFILE own time per pass:", file=sys.stderr)
for ps, sec in sorted(own_pass.items(), key=lambda kv: -kv[1])[:12]:
    print(f"PROFILE {sec:8.2f}  {ps}", file=sys.stderr)
print("PROFILE own time per function and pass:", file=sys.stderr)
for (nm, ps), sec in sorted(own_fp.items(), key=lambda kv: -kv[1])[:25]:
    print(f"PROFILE {sec:8.2f}  {nm}: {ps}", file=sys.stderr)
"""


#: the kernels' child: each of the engine functions a dp8 run of the paper's model compiles, timed one after the
#: other in one fresh process on an empty numba cache (a function's time includes its callees not yet compiled)
KERNELS_CHILD = r"""
import time
t0 = time.perf_counter()
from granfric.simulation.engine import affine, dp8, hybrid
from granfric.simulation.engine.signatures import compiled
print(f"KERNEL import {time.perf_counter() - t0:7.2f} s")
for f in (hybrid.run_hybrid, affine.affine_rest_kernel, dp8.dp8_kernel):
    t1, c1 = time.perf_counter(), time.process_time()
    compiled(f)
    print(f"KERNEL {f.__name__} {time.perf_counter() - t1:6.2f} s (cpu {time.process_time() - c1:6.2f})")
print(f"KERNEL total {time.perf_counter() - t0:6.2f} s (cpu {time.process_time():6.2f})")
"""


def _load() -> str:
    return " ".join(f"{x:.2f}" for x in os.getloadavg())


def _env(tree: Path, numba_dir: str, gf_dir: str) -> dict:
    return {**os.environ, "PYTHONPATH": str(tree), "NUMBA_CACHE_DIR": numba_dir, "GRANFRIC_CACHE_DIR": gf_dir}


def _run(cmd: list[str], env: dict) -> tuple[float, float]:
    """Wall seconds of the command and CPU seconds of its process (user + system)."""
    before = os.times()
    t0 = time.perf_counter()
    cp = subprocess.run(cmd, env=env, capture_output=True, text=True, check=False)
    wall = time.perf_counter() - t0
    after = os.times()
    if cp.returncode != 0:
        raise RuntimeError(cp.stderr[-3000:])
    return wall, (after.children_user - before.children_user) + (after.children_system - before.children_system)


def main(argv=None) -> None:
    """Time the cold and warm command, and optionally print the compile profile."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=3)
    ap.add_argument("--profile", action="store_true")
    ap.add_argument("--kernels", type=int, default=0, help="runs of the kernels' compile alone (KERNELS_CHILD)")
    ap.add_argument("--tree", type=Path, default=ROOT)
    ap.add_argument("--against", type=Path, default=None,
                    help="with --kernels: another checkout compiled at the same time (the ratio of CPU seconds)")
    ap.add_argument("--command", nargs="+", default=["simulate", "f2", "--json"])
    args = ap.parse_args(argv)
    cmd = [sys.executable, "-m", "granfric", *args.command]
    print(f"{args.tree}: granfric {' '.join(args.command)}; {os.cpu_count()} cores", flush=True)
    with tempfile.TemporaryDirectory(prefix="gf-cold-") as top:
        colds = []
        for i in range(args.runs):
            nd, gd = tempfile.mkdtemp(dir=top), tempfile.mkdtemp(dir=top)
            before = _load()
            wall, cpu = _run(cmd, _env(args.tree, nd, gd))
            colds.append(wall)
            print(f"cold {i + 1}: {wall:6.2f} s, cpu {cpu:6.2f} s  (load before {before}, after {_load()})", flush=True)
        if colds:
            warm, cpu = _run(cmd, _env(args.tree, nd, gd))
            print(f"warm:   {warm:6.2f} s, cpu {cpu:6.2f} s  (load {_load()})")
            print(f"cold best {min(colds):.2f} s, median {sorted(colds)[len(colds) // 2]:.2f} s")
        for _ in range(args.kernels):
            trees = [args.tree] + ([args.against] if args.against else [])
            before = _load()
            procs = [subprocess.Popen([sys.executable, "-c", KERNELS_CHILD],
                                      env=_env(tree, tempfile.mkdtemp(dir=top), tempfile.mkdtemp(dir=top)),
                                      stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True) for tree in trees]
            cpus = []
            for tree, proc in zip(trees, procs):
                out, err = proc.communicate()
                lines = [x[7:] for x in out.splitlines() if x.startswith("KERNEL ")]
                cpus.append(float(lines[-1].split("cpu")[1].strip(" )")) if lines else float("nan"))
                print(f"kernels {tree}: " + ("; ".join(lines) if lines else err[-3000:]), flush=True)
            ratio = f", CPU ratio {cpus[0] / cpus[1]:.3f}" if len(cpus) == 2 else ""
            print(f"(load {before} -> {_load()}){ratio}", flush=True)
        if args.profile:
            nd, gd = tempfile.mkdtemp(dir=top), tempfile.mkdtemp(dir=top)
            cp = subprocess.run([sys.executable, "-c", PROFILE_CHILD, *args.command],
                                env=_env(args.tree, nd, gd), capture_output=True, text=True, check=False)
            print("\n".join(x[8:] for x in cp.stderr.splitlines() if x.startswith("PROFILE ")) or cp.stderr[-3000:])
            print(f"(load after the profile {_load()})")


if __name__ == "__main__":
    main()
