"""Compile the engine's functions into numba's on-disk cache before the test suite, in parallel.

On an empty cache (CI) numba compiles each function of the compiled engine when a run first needs it (the
hybrid driver, the steppers, the exact flow at rest, the batch, the sensitivities' block steppers), in every
test worker that needs them first.  This script compiles them in two processes at once, into the cache the
tests read (``GRANFRIC_CACHE_DIR``, the tests' ``.granfric_cache/tests`` by default, see ``tests/conftest.py``),
as the tasks of :func:`tasks`: each marked function of :data:`ENGINE_MODULES` is a task of its own, handed to
whichever process is free (the longest first) once the functions it calls are compiled, so that no function is
compiled twice; then, each once what it calls is compiled, the runs of :data:`GROUPS` through the public API with
the argument types the tests pass (they compile the paper's model functions).  On a warm cache every task only
loads from disk (a few seconds).  Nothing is asserted here: the tests check the results.

    python tools/warm_kernels.py [--jobs 2] [--cache DIR]
"""
from __future__ import annotations

import argparse
import multiprocessing
import os
import sys
import time
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from pathlib import Path

#: the tests' kernel cache (tests/conftest.py: TEST_CACHE)
TEST_CACHE = Path(__file__).resolve().parents[1] / ".granfric_cache" / "tests"


def _batch() -> None:
    """:func:`granfric.simulate_batch` of the paper's model with inertia and quasi-static (t_end per point, as
    the scenes pass it), rk4 and dp8 (the engine batch)."""
    import numpy as np

    from granfric import preset
    from granfric.simulation.batch import simulate_batch
    for method in ("rk4", "dp8"):
        simulate_batch(preset("dry"), 0.5, method=method, start="fixed_point", k=np.array([500.0, 2000.0]))
        simulate_batch(preset("dry"), np.full(2, 0.5), method=method, inertia=False, k=np.array([500.0, 2000.0]))


#: the engine's modules whose marked functions are compiled whether or not the runs below call them (each is
#: compiled on a run's first use, :func:`granfric.simulation.engine.signatures.compiled`): the driver and its
#: plain jump and loops, the batch, the exact flow's loops at rest, each stepper
ENGINE_MODULES = ("granfric.simulation.engine.hybrid", "granfric.simulation.engine.batch",
                  "granfric.simulation.engine.signatures", "granfric.simulation.exact_rest",
                  "granfric.simulation.engine.dp8", "granfric.simulation.engine.rk4",
                  "granfric.simulation.engine.radau5", "granfric.simulation.engine.rodas4",
                  "granfric.simulation.engine.affine")
#: the marked functions that take longest, compiled first (the driver, the batch as soon as the driver is compiled,
#: the implicit steppers)
LONGEST = ("hybrid.run_hybrid", "radau5.radau5_block_kernel", "batch.run_batch", "radau5.radau5_kernel",
           "rodas4.rodas4_block_kernel", "affine.affine_rest_kernel")


def _marked() -> list:
    """Every marked function of :data:`ENGINE_MODULES` (a numba dispatcher with ``first_use``), :data:`LONGEST`
    first."""
    import importlib
    out = [value for module in ENGINE_MODULES for value in vars(importlib.import_module(module)).values()
           if hasattr(value, "first_use") and getattr(value, "__module__", None) == module]
    rank = {name: i for i, name in enumerate(LONGEST)}
    return sorted(out, key=lambda f: rank.get(f"{f.__module__.rsplit('.', 1)[-1]}.{f.__name__}", len(rank)))


def _compile(qualname: str) -> None:
    """Compile (or load) the marked function ``module.name``."""
    import importlib

    from granfric.simulation.engine.signatures import compiled
    module, name = qualname.rsplit(".", 1)
    compiled(getattr(importlib.import_module(module), name))


def _engine() -> None:
    """A run of each method on the paper's model, with inertia and quasi-static."""
    from granfric import preset, simulate

    for inertia in (True, False):
        for method in ("rk4", "dp8", "rodas4", "radau5"):
            simulate(preset("dry"), 0.5, method=method, inertia=inertia)


def _sensitivity() -> None:
    """The block steppers, with the lzh file's variational module for (nu, beta, k)."""
    from granfric.model.catalog import load_model
    from granfric.simulation.engine.sensitivity import model_sensitivity

    lzh = load_model("lzh")
    p = lzh.values("dry")
    for method in ("rodas4", "radau5"):
        model_sensitivity(lzh, p, 0.5, params=("nu", "beta", "k"), y0=(0.0, 0.0, 0.0), method=method)


#: the run groups, each after the marked functions it calls (they compile the model's own functions)
GROUPS = {"engine": _engine, "batch": _batch, "sensitivity": _sensitivity}


def _task(task: str) -> tuple[str, float]:
    """Run one task (a group of :data:`GROUPS` or ``compile:module.name``): its name and seconds."""
    t0 = time.perf_counter()
    if task.startswith("compile:"):
        _compile(task.split(":", 1)[1])
    else:
        GROUPS[task]()
    return task, time.perf_counter() - t0


#: the marked functions each run group does not call (it need not wait for them)
GROUP_SKIPS = {"engine": ("batch.run_batch", "radau5.radau5_block_kernel", "rodas4.rodas4_block_kernel"),
               "batch": ("radau5.radau5_block_kernel", "rodas4.rodas4_block_kernel", "radau5.radau5_kernel"),
               "sensitivity": ("batch.run_batch",)}


def tasks() -> dict[str, set[str]]:
    """The tasks, longest first, each with the tasks it waits for: each marked function of
    :data:`ENGINE_MODULES` (a compilation unit of its own: no two processes compile the same function) after its
    marked callees (the batch calls the driver: it then loads the driver from the cache); each run group of
    :data:`GROUPS` (which loads the engine and compiles the model's functions) after the marked functions it
    calls."""
    def task(f) -> str:
        return f"compile:{f.__module__}.{f.__name__}"

    out: dict[str, set[str]] = {task(f): {task(c) for c in f.first_use[1]} for f in _marked()}
    for group in GROUPS:
        out[group] = {t for t in out if t.startswith("compile:") and not t.endswith(GROUP_SKIPS[group])}
    return out


def run_tasks(pool, graph: dict[str, set[str]], jobs: int) -> list[tuple[str, float]]:
    """Run the tasks of ``graph`` on ``pool``, at most ``jobs`` at once: whenever a process is free, the first
    task (in ``graph``'s order) whose tasks waited for are done.  Each task's name and seconds, as they end."""
    pending, done, running, times = list(graph), set(), {}, []
    while pending or running:
        while len(running) < jobs:
            ready = next((t for t in pending if graph[t] <= done), None)
            if ready is None:
                break
            pending.remove(ready)
            running[pool.submit(_task, ready)] = ready
        finished, _ = wait(running, return_when=FIRST_COMPLETED)
        for future in finished:
            times.append(future.result())
            done.add(running.pop(future))
    return times


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--jobs", type=int, default=min(2, os.cpu_count() or 1),
                    help="processes (default: 2, at most one per core)")
    ap.add_argument("--cache", type=Path, default=TEST_CACHE, help="cache directory (default: the tests')")
    args = ap.parse_args(argv)
    os.environ["GRANFRIC_CACHE_DIR"] = str(args.cache)
    t0 = time.perf_counter()
    # write the lzh file's generated module once here, so that the workers do not race
    from granfric.model.catalog import load_model
    from granfric.simulation.engine.field_code import compiled_field
    compiled_field(load_model("lzh"))
    # fresh interpreters (spawn), not forks of this one with numba already loaded
    ctx = multiprocessing.get_context("spawn")
    graph = tasks()
    with ProcessPoolExecutor(max_workers=max(1, args.jobs), mp_context=ctx) as pool:
        times = run_tasks(pool, graph, max(1, args.jobs))
    slowest = sorted(times, key=lambda x: -x[1])[:5]
    longest = ", ".join(f"{name.rsplit('.', 1)[-1]} {sec:.1f} s" for name, sec in slowest)
    print(f"warm_kernels: {len(times)} tasks in {time.perf_counter() - t0:.1f} s ({args.jobs} jobs; longest: "
          f"{longest}), cache {args.cache}", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
