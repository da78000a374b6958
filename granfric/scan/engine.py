"""Running a scan: the missing blocks of its store, in process or as Dask tasks.

Every block is a task, :func:`granfric.scan.blocks.run_block` (pure: the same
spec and index give the same arrays anywhere).  The client writes each
finished block to the store as its future completes (one writer), so an
interrupted scan keeps what it finished and a rerun computes only the rest.
``scheduler``: ``"none"`` runs the blocks one after the other in this process;
``"local"`` starts an embedded :class:`dask.distributed.LocalCluster` of
``workers`` processes (one thread each, numba at ``threads`` threads, the
environment passed on so every worker finds the compiled kernels' cache);
anything else is the address of a running Dask scheduler.  A killed worker is
survived: Dask reruns its block on another worker (and ``retries`` reruns a
block whose task raised).
"""
from __future__ import annotations

import logging
import os
import sys
import time
import uuid
from collections.abc import Callable
from dataclasses import dataclass, field

from granfric.model.params import ParameterError
from granfric.scan.blocks import BlockResult, run_block
from granfric.scan.grid import ScanSpec
from granfric.scan.store import prepare_store

__all__ = ["ScanReport", "run_scan"]

#: default reruns of a block whose task raised
DEFAULT_RETRIES = 3
#: environment variables passed to the workers of the embedded cluster when set here
WORKER_ENV = ("GRANFRIC_CACHE_DIR", "NUMBA_CACHE_DIR", "NUMBA_THREADING_LAYER", "PYTHONPATH")

Task = Callable[[ScanSpec, int], BlockResult]


@dataclass
class ScanReport:
    """What a call of :func:`run_scan` did.

    Attributes
    ----------
    store : str
        Path of the store.
    n_blocks : int
        Blocks of the scan.
    computed : list of int
        Blocks computed by this call, in the order they were written.
    skipped : int
        Blocks already in the store.
    wall_time : float
        Seconds.
    n_steps : int
        Integration steps of the computed blocks (all perturbations).
    scheduler : str
        ``"none"``, ``"local"`` or the address used.
    """

    store: str
    n_blocks: int
    computed: list[int] = field(default_factory=list)
    skipped: int = 0
    wall_time: float = 0.0
    n_steps: int = 0
    scheduler: str = "none"


def _bar(total: int, progress: bool | None):
    from tqdm.auto import tqdm
    if progress is None:
        progress = sys.stderr.isatty()
    return tqdm(total=total, disable=not progress, desc="scan", unit="block", file=sys.stderr)


def _worker_env(threads: int) -> dict[str, str]:
    env = {k: os.environ[k] for k in WORKER_ENV if k in os.environ}
    env.update(NUMBA_NUM_THREADS=str(threads), OMP_NUM_THREADS="1")
    return env


def _client(scheduler: str, workers: int | None, threads: int):
    """A Dask client: on an embedded LocalCluster (``"local"``) or at the address ``scheduler``."""
    from dask.distributed import Client, LocalCluster
    if scheduler != "local":
        return Client(scheduler), None
    n = workers or os.cpu_count() or 1
    cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True, dashboard_address=":0",
                           worker_dashboard_address=None, silence_logs=logging.ERROR, env=_worker_env(threads))
    return Client(cluster), cluster


def _run_serial(spec: ScanSpec, todo: list[int], task: Task, done: Callable) -> None:
    for index in todo:
        done(index, task(spec, index))


def _run_dask(spec: ScanSpec, todo: list[int], task: Task, done: Callable, *, scheduler: str,
              workers: int | None, threads: int, retries: int) -> None:
    from dask.distributed import as_completed
    client, cluster = _client(scheduler, workers, threads)
    futures = []
    try:
        tag = uuid.uuid4().hex[:12]                # this call's tasks, never a result of an earlier scan
        futures = [client.submit(task, spec, i, key=f"granfric-scan-{tag}-{i}", retries=retries, pure=False)
                   for i in todo]
        index_of = {f.key: i for f, i in zip(futures, todo)}
        for fut in as_completed(futures):
            done(index_of[fut.key], fut.result())
            fut.release()
    finally:
        client.cancel(futures)
        client.close()
        if cluster is not None:
            cluster.close()


def run_scan(spec: ScanSpec, store: str | os.PathLike, *, scheduler: str = "local", workers: int | None = None,
             threads: int = 1, retries: int = DEFAULT_RETRIES, progress: bool | None = None,
             on_block: Callable[[int, int], None] | None = None, task: Task = run_block) -> ScanReport:
    """Compute the blocks of ``spec`` missing from ``store`` and write them there.

    Parameters
    ----------
    spec : ScanSpec
    store : path
        Zarr store; created if absent, else continued (it must record the same spec).
    scheduler : str
        ``"local"`` (embedded LocalCluster), ``"none"`` (in process), or a scheduler address.
    workers : int, optional
        Worker processes of the embedded cluster (default: the CPU count).
    threads : int
        numba threads per worker of the embedded cluster.
    retries : int
        Reruns of a block whose task raised.
    progress : bool, optional
        tqdm bar over blocks on stderr; default: only when stderr is a terminal.
    on_block : callable, optional
        ``on_block(index, n_written)`` after each block is written (``n_written`` by this call).
    task : callable
        ``task(spec, index) -> BlockResult``; default :func:`~granfric.scan.blocks.run_block`.

    Returns
    -------
    ScanReport

    Raises
    ------
    StoreMismatch
        The store was made by another scan (nothing is written).
    ParameterError
        A bad ``workers``, ``threads`` or ``retries``.
    """
    t0 = time.perf_counter()
    for name, val, low in (("workers", workers, 1), ("threads", threads, 1), ("retries", retries, 0)):
        if val is not None and not (isinstance(val, int) and val >= low):
            raise ParameterError(f"{name} must be an integer >= {low}, got {val!r}")
    st = prepare_store(store, spec)
    todo = st.missing_blocks()
    report = ScanReport(store=st.path, n_blocks=spec.n_blocks, skipped=spec.n_blocks - len(todo),
                        scheduler=scheduler)
    bar = _bar(len(todo), progress)

    def done(index: int, result: BlockResult) -> None:
        st.write_block(index, result)
        report.computed.append(index)
        report.n_steps += int(result.n_steps.sum())
        bar.update(1)
        if on_block is not None:
            on_block(index, len(report.computed))

    try:
        if scheduler == "none" or not todo:
            _run_serial(spec, todo, task, done)
        else:
            _run_dask(spec, todo, task, done, scheduler=scheduler, workers=workers, threads=threads,
                      retries=retries)
    finally:
        bar.close()
        report.wall_time = time.perf_counter() - t0
    return report
