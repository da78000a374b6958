"""Scans on Dask and in process: identical stores, a killed worker, an interrupted client, a refused store.

Every scan here is the same small grid (dry with inertia, 4 x 4 over k and V,
rk4, blocks of 4 points): ``serial`` is its in-process store, the reference
every other run must equal exactly (NaN where NaN).
"""
from __future__ import annotations

import hashlib
import os
import signal
from pathlib import Path

import numpy as np
import pytest

from granfric.cli import main
from granfric.model.params import preset
from granfric.scan.blocks import run_block
from granfric.scan.engine import run_scan
from granfric.scan.grid import ScanSpec, parse_axis
from granfric.scan.store import StoreMismatch, open_scan

AXES = ("k=50:2000:4:log", "V=1e-5:1e-3:4:log")
CLI = ["scan", "run", "dry", "--axis", AXES[0], "--axis", AXES[1], "--chunk", "4", "--no-progress"]


def _spec() -> ScanSpec:
    return ScanSpec(params=preset("dry"), preset="dry", axes=tuple(parse_axis(a) for a in AXES), chunk=4)


@pytest.fixture(scope="module")
def serial(tmp_path_factory) -> Path:
    path = tmp_path_factory.mktemp("serial") / "scan.zarr"
    report = run_scan(_spec(), path, scheduler="none", progress=False)
    assert report.computed == [0, 1, 2, 3] and report.skipped == 0
    return path


def assert_same_store(a: Path, b: Path) -> None:
    """Every variable and coordinate equal, exactly, NaN where NaN."""
    da, db = open_scan(a).load(), open_scan(b).load()
    assert sorted(da.variables) == sorted(db.variables)
    for name in da.variables:
        x, y = da[name].values, db[name].values
        assert x.dtype == y.dtype, name
        np.testing.assert_array_equal(x, y, err_msg=name, strict=True)
    assert da.attrs == db.attrs


def _tree_digest(path: Path) -> str:
    h = hashlib.sha256()
    for f in sorted(p for p in path.rglob("*") if p.is_file()):
        h.update(str(f.relative_to(path)).encode())
        h.update(f.read_bytes())
    return h.hexdigest()


def test_serial_store_is_complete(serial):
    ds = open_scan(serial).load()
    assert bool(ds.done.all())
    assert set(np.unique(ds.regime.values)) == {0, 1}            # steady and stick-slip on this grid
    assert np.all(ds.n_steps.values > 0)


@pytest.mark.slow  # starts a Dask cluster
def test_local_cluster_of_two_workers_equals_the_serial_run(serial, tmp_path):
    report = run_scan(_spec(), tmp_path / "local.zarr", scheduler="local", workers=2, progress=False)
    assert sorted(report.computed) == [0, 1, 2, 3]
    assert_same_store(serial, tmp_path / "local.zarr")


@pytest.mark.slow  # starts and kills worker processes
def test_a_worker_killed_mid_block_is_survived(serial, tmp_path):
    marker = tmp_path / "killed"

    def kill_first_attempt(spec, index):
        # a closure: pickled by value to the workers; the first attempt at block 2 kills its worker process
        if index == 2 and not os.path.exists(marker):
            Path(marker).write_text(str(os.getpid()))
            os.kill(os.getpid(), signal.SIGKILL)
        return run_block(spec, index)

    from dask.distributed import LocalCluster
    # an existing cluster, reached by its address (--scheduler ADDRESS); its nanny restarts the killed worker
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=":0") as cluster:
        report = run_scan(_spec(), tmp_path / "killed.zarr", scheduler=cluster.scheduler_address, progress=False,
                          task=kill_first_attempt)
        assert report.scheduler == cluster.scheduler_address
    assert marker.exists()                                     # a worker did die inside block 2
    assert sorted(report.computed) == [0, 1, 2, 3]
    assert_same_store(serial, tmp_path / "killed.zarr")


def test_an_interrupted_client_resumes_with_only_the_missing_blocks(serial, tmp_path):
    path = tmp_path / "resumed.zarr"

    def interrupt(index, n_written):
        if n_written == 2:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        run_scan(_spec(), path, scheduler="none", progress=False, on_block=interrupt)
    assert open_scan(path).done.values.sum() == 2
    report = run_scan(_spec(), path, scheduler="none", progress=False)
    assert report.skipped == 2 and report.computed == [2, 3]
    assert_same_store(serial, path)
    again = run_scan(_spec(), path, scheduler="none", progress=False)
    assert again.computed == [] and again.skipped == 4


def test_a_killed_cli_process_resumes(serial, tmp_path):
    """The CLI in a subprocess, SIGKILLed once a block is written, then rerun to completion."""
    import subprocess
    import sys
    import time

    import zarr
    path = tmp_path / "cli.zarr"
    argv = [sys.executable, "-m", "granfric", "scan", "run", "dry", "--axis", AXES[0], "--axis", AXES[1],
            "--chunk", "1", "--no-progress", "--store", str(path), "--scheduler", "none"]
    proc = subprocess.Popen(argv, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    try:
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline and proc.poll() is None:
            if (path / "done").exists() and zarr.open_group(str(path), mode="r")["done"][...].sum() >= 3:
                break
            time.sleep(0.05)
        proc.send_signal(signal.SIGKILL)
    finally:
        proc.wait()
    written = int(zarr.open_group(str(path), mode="r")["done"][...].sum())
    assert 3 <= written < 16, f"killed after {written} of 16 blocks"
    spec = ScanSpec(params=preset("dry"), preset="dry", axes=tuple(parse_axis(a) for a in AXES), chunk=1)
    report = run_scan(spec, path, scheduler="none", progress=False)
    assert report.skipped == written and len(report.computed) == 16 - written
    ref = open_scan(serial).load()
    got = open_scan(path).load()
    for name in ("regime", "period", "amplitude", "v_max", "stick_fraction", "n_steps", "t_end", "k_star", "l1",
                 "criticality"):
        np.testing.assert_array_equal(got[name].values, ref[name].values, err_msg=name, strict=True)


def test_a_store_from_other_arguments_is_refused(serial, capsys):
    before = _tree_digest(serial)
    with pytest.raises(StoreMismatch, match="other method"):
        run_scan(ScanSpec(params=preset("dry"), preset="dry", axes=_spec().axes, chunk=4, method="dp8"), serial,
                 scheduler="none", progress=False)
    rc = main([*CLI[:4], "k=50:2000:5:log", *CLI[5:], "--store", str(serial), "--scheduler", "none"])
    err = capsys.readouterr().err
    assert rc == 2
    assert err.count("\n") == 1 and "was made by a scan with other axes" in err and str(serial) in err
    rc = main(["scan", "run", "dry", "--set", "m=0.02", *CLI[3:], "--store", str(serial), "--scheduler", "none"])
    err = capsys.readouterr().err
    assert rc == 2 and err.count("\n") == 1 and "other parameter values" in err
    assert _tree_digest(serial) == before
