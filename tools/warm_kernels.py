"""Compile the LZH2000 kernels into numba's on-disk cache before the test suite, in parallel.

On an empty cache (CI) numba compiles each kernel entry point on its first call, one after the other
in the test process: the fixed-step RK4 trajectory, the adaptive trajectory (dp8 and rodas4), and the
engine of model files (its driver, batch, steppers and the sensitivities' block steppers, which each
test worker would otherwise compile on its own), which also runs :func:`granfric.simulate_batch`.  This
script compiles them in two processes at once (:data:`CHAINS`, one per core), each group through the
public API with the same argument types the tests pass, into the cache the tests read
(``GRANFRIC_CACHE_DIR``, the tests' ``.granfric_cache/tests`` by default, see
``tests/conftest.py``).  The engine's functions compile when a run first needs them, not at import, so the
engine group also compiles those of :data:`ENGINE_MODULES` that its runs do not call.  On a warm cache
every group only loads from disk (a few seconds).  Nothing is asserted here: the tests check the results.

    python tools/warm_kernels.py [--jobs 2] [--cache DIR]
"""
from __future__ import annotations

import argparse
import multiprocessing
import os
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

#: the tests' kernel cache (tests/conftest.py: TEST_CACHE)
TEST_CACHE = Path(__file__).resolve().parents[1] / ".granfric_cache" / "tests"


def _rk4() -> None:
    from granfric import preset, simulate
    simulate(preset("dry"), 0.5, method="rk4")


def _adaptive() -> None:
    from granfric import preset, simulate
    simulate(preset("dry"), 0.5, method="dp8")
    simulate(preset("dry"), 0.5, method="rodas4")


def _batch() -> None:
    """:func:`granfric.simulate_batch` of the paper's model with rk4 and dp8 (the engine batch, compiled by the
    engine group before it: what is left is the paper's RK4 step rule and the fixed point)."""
    import numpy as np

    from granfric import preset
    from granfric.simulation.batch import simulate_batch
    for method in ("rk4", "dp8"):
        simulate_batch(preset("dry"), 0.5, method=method, start="fixed_point", k=np.array([500.0, 2000.0]))


#: the engine's modules whose marked functions the engine group compiles whether or not its runs call them
#: (each is compiled on a run's first use, :func:`granfric.simulation.engine.signatures.compiled`): the driver
#: and its plain jump and loops, the batch, the exact flow's loops at rest, each stepper but rodas4's (its runs
#: below compile the kernels of their sizes)
ENGINE_MODULES = ("granfric.simulation.engine.hybrid", "granfric.simulation.engine.batch",
                  "granfric.simulation.engine.signatures", "granfric.simulation.exact_rest",
                  "granfric.simulation.engine.dp8", "granfric.simulation.engine.rk4",
                  "granfric.simulation.engine.radau5", "granfric.simulation.engine.affine")


def _engine() -> None:
    """The engine of model files: every marked function of :data:`ENGINE_MODULES` (the hybrid driver, the
    batch, ...), the runs of each stepper, and the block steppers with the lzh file's variational module for
    (nu, beta, k)."""
    import importlib

    from granfric.model.catalog import load_model
    from granfric.simulation.engine.sensitivity import model_sensitivity
    from granfric.simulation.engine.signatures import compiled
    from granfric.simulation.model_run import simulate_model

    for name in ENGINE_MODULES:
        for value in list(vars(importlib.import_module(name)).values()):
            if hasattr(value, "first_use"):
                compiled(value)
    lzh = load_model("lzh")
    p = lzh.values("dry")
    for method in ("dp8", "rodas4", "radau5"):
        simulate_model(lzh, p, 0.5, y0=(0.0, 0.0, 0.0), method=method)
    for method in ("rodas4", "radau5"):
        model_sensitivity(lzh, p, 0.5, params=("nu", "beta", "k"), y0=(0.0, 0.0, 0.0), method=method)


#: the kernel groups in two chains, one per process: a group loads from the cache the compiled helpers it
#: shares with a group that ran before it (the batch, after the engine, its driver and batch) instead of
#: compiling them again.  The paper's groups took (empty caches, 2 cores shared with another job at load
#: 3-4.5) rk4 268.9 s, adaptive 94.5 s, engine 310.5 s
CHAINS = (("rk4", "adaptive"), ("engine", "batch"))
GROUPS = {"rk4": _rk4, "adaptive": _adaptive, "engine": _engine, "batch": _batch}


def _warm(chain: tuple[str, ...]) -> list[tuple[str, float]]:
    """Run the groups of ``chain`` in order: each group's name and seconds."""
    times = []
    for name in chain:
        t0 = time.perf_counter()
        GROUPS[name]()
        times.append((name, time.perf_counter() - t0))
    return times


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--jobs", type=int, default=min(len(CHAINS), os.cpu_count() or 1),
                    help="processes (default: one per chain, at most one per core)")
    ap.add_argument("--cache", type=Path, default=TEST_CACHE, help="cache directory (default: the tests')")
    args = ap.parse_args(argv)
    os.environ["GRANFRIC_CACHE_DIR"] = str(args.cache)
    t0 = time.perf_counter()
    # write the kernel module once here, so that the workers do not race to create it
    from granfric.simulation.kernels import kernels_for
    kernels_for()
    # fresh interpreters (spawn), not forks of this one with numba already loaded
    ctx = multiprocessing.get_context("spawn")
    with ProcessPoolExecutor(max_workers=max(1, args.jobs), mp_context=ctx) as pool:
        for times in pool.map(_warm, CHAINS):
            print("warm_kernels: " + ", then ".join(f"{name} {seconds:.1f} s" for name, seconds in times), flush=True)
    print(f"warm_kernels: {len(GROUPS)} kernel groups in {time.perf_counter() - t0:.1f} s ({args.jobs} jobs), "
          f"cache {args.cache}", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
