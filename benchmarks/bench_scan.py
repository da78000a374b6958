"""Benchmark: parameter scans on Dask into Zarr (``granfric scan``).

Run:  python -u benchmarks/bench_scan.py MODE [--json]

Modes (each prints the load average before and after, ``/proc/loadavg``):

``scaling``
    One grid (dry, inertia, rk4; ``--n`` x ``--n`` over V and k) scanned on an
    embedded LocalCluster of 1 and then 2 worker processes (one numba thread
    each): T1, T2 and the efficiency ``T1 / (2 T2)``; the workers' CPU seconds
    (``cpu_efficiency`` = CPU1 / CPU2: 1 when a step costs the same on both) and
    the cores they obtained on a shared machine; the cost per step.
``overhead``
    Cheap points (dry, rk4, 4000 steps each) as one in-process batch call, and
    as scans of one-point blocks in process and on 2 warm workers: the cost of a
    block beyond its integration (planning, task, transfer, store write).
``wet``
    The wet inertial phase diagram (preset wet, m = 10 g, rodas4, rtol 1e-8,
    V 1e-8..1e-4 m/s, k 1..1000 N/m, ``--n`` x ``--n``) into a store on 2 warm
    workers: wall time, CPU seconds, regime counts, steps; then ``--sample``
    points compared with :func:`granfric.phase_diagram` at those single points,
    and with ``--compare STORE`` every variable against an earlier run's store.
"""
from __future__ import annotations

import argparse
import json
import shutil
import tempfile
import time
from pathlib import Path

import numpy as np

from granfric.model.params import preset
from granfric.scan.engine import run_scan as scan
from granfric.scan.grid import ScanSpec, axis_from_values, parse_axis
from granfric.scan.store import open_scan
from granfric.simulation.codes import REGIME_NAMES


def _load() -> str:
    return Path("/proc/loadavg").read_text().split(" ", 3)[:3].__str__()


def _timed_scan(spec: ScanSpec, store: Path, **kw) -> dict:
    shutil.rmtree(store, ignore_errors=True)
    load0 = _load()
    rep = scan(spec, store, progress=False, **kw)
    return {"wall_time": rep.wall_time, "n_blocks": rep.n_blocks, "n_steps": rep.n_steps,
            "load_before": load0, "load_after": _load()}


def _dry_spec(n: int, chunk: int) -> ScanSpec:
    return ScanSpec(params=preset("dry"), preset="dry", chunk=chunk, method="rk4",
                    axes=(parse_axis(f"k=30:3000:{n}:log"), parse_axis(f"V=1e-5:1e-2:{n}:log")))


def _warm(spec_dict: dict) -> int:
    """Load the kernels in a worker (run one tiny block there)."""
    import os

    from granfric.scan.blocks import run_block
    run_block(_dry_spec(2, 4), 0)
    return os.getpid()


def _on_cluster(spec: ScanSpec, store: Path, workers: int) -> dict:
    """Start a LocalCluster as the scan's engine does, load the kernels in every worker, then time the scan."""
    from granfric.scan.engine import _client
    t0 = time.perf_counter()
    client, cluster = _client("local", workers, 1)
    client.run(_warm, {})
    started = time.perf_counter() - t0
    try:
        cpu0 = client.run(_cpu_seconds)
        out = _timed_scan(spec, store, scheduler=cluster.scheduler_address)
        cpu1 = client.run(_cpu_seconds)
    finally:
        client.close()
        cluster.close()
    out["cluster_start_and_warm_up"] = started
    out["worker_cpu_seconds"] = sum(cpu1[w] - cpu0[w] for w in cpu1 if w in cpu0)
    out["cores_obtained"] = out["worker_cpu_seconds"] / out["wall_time"]
    return out


def _cpu_seconds() -> float:
    """CPU seconds (user + system) of this worker process so far."""
    import resource
    ru = resource.getrusage(resource.RUSAGE_SELF)
    return ru.ru_utime + ru.ru_stime


def scaling(args, tmp: Path) -> dict:
    """T1 and T2 on warm clusters (start-up and kernel loading timed apart), and the embedded default end to end."""
    spec = _dry_spec(args.n, args.chunk)
    scan(_dry_spec(2, 4), tmp / "warm", scheduler="none", progress=False)     # compile / load the kernels
    out: dict = {"grid": list(spec.shape), "chunk": spec.chunk, "n_blocks": spec.n_blocks}
    for w in (1, 2):
        out[f"workers_{w}"] = _on_cluster(spec, tmp / f"w{w}", w)
    t1, t2 = out["workers_1"]["wall_time"], out["workers_2"]["wall_time"]
    out["efficiency"] = t1 / (2 * t2)
    out["cpu_efficiency"] = out["workers_1"]["worker_cpu_seconds"] / out["workers_2"]["worker_cpu_seconds"]
    out["embedded_2_workers_end_to_end"] = _timed_scan(spec, tmp / "e2", scheduler="local", workers=2)
    out["in_process_numba_2_threads"] = _timed_scan(spec, tmp / "p", scheduler="none")
    out["seconds_per_step_per_worker"] = t1 / out["workers_1"]["n_steps"]
    out["steps_per_point"] = out["workers_1"]["n_steps"] / spec.n_points
    return out


def overhead(args, tmp: Path) -> dict:
    """Per-block overhead: ``--n`` x ``--n`` dry points of 4000 RK4 steps each (``t_end`` = 0.01 s), as one
    batch call (plan, kernel, analytic columns) and as scans of one-point blocks, in process and on 2 warm workers."""
    from granfric.scan.blocks import analytic_block, plan_block
    from granfric.scenes.phase import run_points

    def spec(chunk: int) -> ScanSpec:
        return ScanSpec(params=preset("dry"), preset="dry", chunk=chunk, t_end=0.01, method="rk4",
                        axes=(parse_axis(f"k=30:3000:{args.n}:log"), parse_axis(f"V=1e-5:1e-2:{args.n}:log")))

    one, tiny = spec(args.n * args.n), spec(1)
    run_points(plan_block(_dry_spec(2, 4), 0))                                  # warm-up
    load0 = _load()
    t0 = time.perf_counter()
    plan = plan_block(one, 0)
    run_points(plan)
    analytic_block(plan)
    t_batch = time.perf_counter() - t0
    out = {"points": one.n_points, "one_batch": {"wall_time": t_batch, "load_before": load0, "load_after": _load()}}
    out["tiny_blocks_in_process"] = _timed_scan(tiny, tmp / "tiny0", scheduler="none")
    out["tiny_blocks_2_warm_workers"] = _on_cluster(tiny, tmp / "tiny2", 2)
    n = tiny.n_blocks
    out["overhead_per_block_in_process"] = (out["tiny_blocks_in_process"]["wall_time"] - t_batch) / n
    out["overhead_per_block_2_workers"] = out["tiny_blocks_2_warm_workers"]["wall_time"] / n
    return out


def wet(args, tmp: Path) -> dict:
    from granfric.scenes.phase import phase_diagram
    V = np.logspace(-8, -4, args.n)
    k = np.logspace(0, 3, args.n)
    base = preset("wet")
    spec = ScanSpec(params=base, preset="wet", method="rodas4", rtol=1e-8, chunk=args.chunk,
                    axes=(axis_from_values("k", k), axis_from_values("V", V)))
    store = Path(args.store) if args.store else tmp / "wet"
    out = {"grid": list(spec.shape), "chunk": spec.chunk, "m": base.m, "store": str(store),
           **_on_cluster(spec, store, 2)}
    ds = open_scan(store).load()
    codes, counts = np.unique(ds.regime.values, return_counts=True)
    out["regimes"] = {REGIME_NAMES.get(int(c), str(int(c))): int(n) for c, n in zip(codes, counts)}
    out["steps_per_point"] = out["n_steps"] / spec.n_points
    rng = np.random.default_rng(1)
    rows, cols = rng.integers(0, args.n, args.sample), rng.integers(0, args.n, args.sample)
    sample = [(int(i), int(j)) for i, j in zip(rows, cols)]
    same = 0
    for i, j in sample:
        pd = phase_diagram(base, V=[V[j]], k=[k[i]], method="rodas4", rtol=1e-8, progress=False)
        r_scan = REGIME_NAMES[int(ds.regime.values[i, j])]
        amp = float(ds.amplitude.values[i, j])
        same += int(pd.regime[0, 0, 0] == r_scan and (amp == pd.amplitude[0, 0, 0]
                                                       or (np.isnan(amp) and np.isnan(pd.amplitude[0, 0, 0]))))
    out["sample_identical"] = f"{same}/{len(sample)}"
    if args.compare:
        ref = open_scan(args.compare).load()
        out["identical_to_" + args.compare] = all(
            np.array_equal(ds[v].values, ref[v].values, equal_nan=ds[v].dtype.kind == "f") for v in ds.data_vars)
    return out


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("mode", choices=("scaling", "overhead", "wet"))
    ap.add_argument("--n", type=int, default=None, help="points per axis (scaling 24, overhead 16, wet 64)")
    ap.add_argument("--chunk", type=int, default=64, help="points per block")
    ap.add_argument("--sample", type=int, default=8, help="wet: points compared with phase_diagram")
    ap.add_argument("--store", default=None, help="wet: keep the store here")
    ap.add_argument("--compare", default=None, help="wet: a store of an earlier run that must be identical")
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    args.n = args.n or {"scaling": 24, "overhead": 16, "wet": 64}[args.mode]
    with tempfile.TemporaryDirectory() as d:
        out = {"scaling": scaling, "overhead": overhead, "wet": wet}[args.mode](args, Path(d))
    print(json.dumps(out, indent=None if args.json else 2, default=str))


if __name__ == "__main__":
    main()
