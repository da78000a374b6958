"""Compile the engine's functions into numba's on-disk cache before the test suite, in parallel.

On an empty cache (CI) numba compiles each function of the compiled engine when a run first needs it (the
hybrid driver, the steppers, the exact flow at rest, the batch, the sensitivities' block steppers), in every
test worker that needs it first.  This script compiles them in two processes at once (:data:`CHAINS`, one per
core), each group through the public API with the same argument types the tests pass, into the cache the
tests read (``GRANFRIC_CACHE_DIR``, the tests' ``.granfric_cache/tests`` by default, see
``tests/conftest.py``); the engine group also compiles the marked functions of :data:`ENGINE_MODULES` that its
runs do not call.  On a warm cache every group only loads from disk (a few seconds).  Nothing is asserted
here: the tests check the results.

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


#: the batches get t_end per point, as the scenes and most tests pass it
def _batch() -> None:
    import numpy as np

    from granfric import preset
    from granfric.simulation.batch import simulate_batch
    simulate_batch(preset("dry"), np.full(2, 0.5), k=np.array([500.0, 2000.0]))
    simulate_batch(preset("dry"), np.full(2, 0.5), method="dp8", k=np.array([500.0, 2000.0]))


#: the engine's modules whose marked functions the engine group compiles whether or not its runs call them
#: (each is compiled on a run's first use, :func:`granfric.simulation.engine.signatures.compiled`): the driver
#: and its plain jump and loops, the batch, the exact flow's loops at rest, each stepper but rodas4's (its runs
#: below compile the kernels of their sizes)
ENGINE_MODULES = ("granfric.simulation.engine.hybrid", "granfric.simulation.engine.signatures",
                  "granfric.simulation.exact_rest",
                  "granfric.simulation.engine.dp8", "granfric.simulation.engine.rk4",
                  "granfric.simulation.engine.radau5", "granfric.simulation.engine.affine")


def _engine() -> None:
    """Every marked function of :data:`ENGINE_MODULES` (the hybrid driver, the steppers, ...) and the runs of
    each method on the lzh file, with inertia and quasi-static."""
    import importlib

    from granfric import preset, simulate
    from granfric.simulation.engine.signatures import compiled

    for name in ENGINE_MODULES:
        for value in list(vars(importlib.import_module(name)).values()):
            if hasattr(value, "first_use"):
                compiled(value)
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


#: the groups in two chains, one per process
CHAINS = (("engine", "sensitivity"), ("batch",))
GROUPS = {"engine": _engine, "sensitivity": _sensitivity, "batch": _batch}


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
    # write the lzh file's generated module once here, so that the workers do not race to create it
    from granfric.model.catalog import load_model
    from granfric.simulation.engine.field_code import compiled_field
    compiled_field(load_model("lzh"))
    # fresh interpreters (spawn), not forks of this one with numba already loaded
    ctx = multiprocessing.get_context("spawn")
    with ProcessPoolExecutor(max_workers=max(1, args.jobs), mp_context=ctx) as pool:
        for times in pool.map(_warm, CHAINS):
            print("warm_kernels: " + ", then ".join(f"{name} {seconds:.1f} s" for name, seconds in times), flush=True)
    print(f"warm_kernels: {len(GROUPS)} groups in {time.perf_counter() - t0:.1f} s ({args.jobs} jobs), "
          f"cache {args.cache}", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
