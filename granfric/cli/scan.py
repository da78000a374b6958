"""``granfric scan run`` (an N-dimensional parameter scan into a Zarr store) and ``granfric scan plot``.

``granfric scan run PRESET [--model NAME_OR_PATH]`` scans a model (default the paper's, with its presets):
its axes are the model's parameters, each point a run of the compiled engine planned and named by the
phase diagram's rule (``--method``, ``--rtol``, ``--dz``, ``--periods``, ``--t-end``, ``--quasistatic``).
"""
from __future__ import annotations

import json
import math

from granfric.cli.common import UsageError, add_param_args, check_output_paths, dump_json, point_from_args

__all__ = ["MAX_SCAN_POINTS", "register"]

#: the methods of a scan: the batch rule per point (``auto``) and the batch methods
#: (``granfric.simulation.batch.BATCH_METHODS``, not imported for --help)
SCAN_METHODS = ("auto", "rk4", "dp8", "rodas4", "radau5")
#: default run length of a point, in slowest time scales (``granfric.scan.grid.ScanSpec.periods``)
DEFAULT_PERIODS = 40.0
#: the most points a scan runs without --force: 256^3, the README's estimate of about 2 h on 100 workers
MAX_SCAN_POINTS = 256**3


def _parse_at(items: list[str]) -> dict[str, float]:
    """``--at NAME=VALUE`` items as ``{name: value}``."""
    out: dict[str, float] = {}
    for item in items or []:
        name, sep, raw = item.partition("=")
        try:
            val = float(raw)
        except ValueError:
            val = math.nan
        if not sep or not name.strip() or not math.isfinite(val):
            raise UsageError(f"malformed --at {item!r}: expected NAME=VALUE with a finite number, e.g. --at m=0.01")
        out[name.strip()] = val
    return out


def _refuse_large(items: list[str], force: bool) -> None:
    """Refuse a grid of more than :data:`MAX_SCAN_POINTS` points (unless ``force``) from the counts N of the
    axes as written, before any axis is built."""
    from granfric.cli.common import refuse_large_grid
    from granfric.scan.grid import CPU_SECONDS_PER_POINT

    counts = []
    for item in items:
        parts = item.partition("=")[2].split(":")
        try:
            counts.append(int(parts[2]))
        except (IndexError, ValueError):
            return                       # malformed: parse_axis names the fault
    if all(c >= 1 for c in counts):
        refuse_large_grid("the scan", math.prod(counts), MAX_SCAN_POINTS, CPU_SECONDS_PER_POINT, force,
                          shape=" x ".join(map(str, counts)))


def _axes_given(args) -> None:
    if not args.axes:
        raise UsageError("granfric scan run needs at least one --axis NAME=MIN:MAX:N[:lin|log]")
    check_output_paths(store=args.store)
    _refuse_large(args.axes, args.force)


def _spec(args):
    from granfric.scan.grid import ScanSpec, parse_axis
    if args.t_end is not None and args.periods is not None:
        raise UsageError("--t-end fixes the run length; --periods sets it from the slowest time scale: give one")
    if args.method == "rk4" and args.rtol is not None:
        raise UsageError("--rtol applies to the adaptive methods (--method auto, dp8, rodas4, radau5), not to rk4 "
                         "(fixed steps)")
    _axes_given(args)
    p = point_from_args(args)
    axes = tuple(parse_axis(a, p.model) for a in args.axes)
    return ScanSpec(params=p, preset=args.preset, axes=axes, method=args.method or "auto",
                    rtol=1e-8 if args.rtol is None else float(args.rtol),
                    dz=(None if args.dz is None else float(args.dz),),
                    periods=DEFAULT_PERIODS if args.periods is None else float(args.periods), t_end=args.t_end,
                    inertia=False if args.quasistatic else None, chunk=args.chunk)


def _summary_line(report, ds) -> str:
    import numpy as np
    legend = {int(k): v for k, v in json.loads(ds.regime.attrs["legend"]).items()}
    codes, counts = np.unique(ds.regime.values, return_counts=True)
    regimes = ", ".join(f"{legend[int(c)]} {int(n)}" for c, n in zip(codes, counts))
    return (f"scan {report.store}: {report.n_blocks} blocks ({len(report.computed)} computed, {report.skipped} "
            f"already done) in {report.wall_time:.1f} s, {report.n_steps} steps; regimes: {regimes}")


def _run(args) -> int:
    spec = _spec(args)
    try:
        return _run_spec(args, spec)
    except KeyboardInterrupt:
        import sys

        from granfric.scan.store import prepare_store
        done = int(prepare_store(args.store, spec).done_mask().sum())
        rest = "; run the same command again to compute the rest" if done < spec.n_blocks else ""
        print(f"granfric: interrupted: {done} of {spec.n_blocks} blocks are in {args.store!r}{rest}", file=sys.stderr)
        return 130


def _run_spec(args, spec) -> int:
    from granfric.scan.engine import run_scan
    from granfric.scan.store import open_scan
    report = run_scan(spec, args.store, scheduler=args.scheduler, workers=args.workers, threads=args.threads,
                      retries=args.retries, progress=False if args.no_progress else None)
    ds = open_scan(args.store, chunks=None)
    if args.json:
        print(dump_json({"store": report.store, "n_blocks": report.n_blocks, "computed": report.computed,
                         "skipped": report.skipped, "wall_time": report.wall_time, "n_steps": report.n_steps,
                         "scheduler": report.scheduler, "shape": list(spec.shape),
                         "model": spec.model.name, "method": spec.method}))
    else:
        print(_summary_line(report, ds))
    return 0


def _plot(args) -> int:
    import os

    from granfric.scan.plot import plot_slice
    if not os.path.exists(args.store):
        raise UsageError(f"no scan store at {args.store!r}")
    check_output_paths(out=args.out)
    out = args.out or f"{os.path.splitext(os.path.basename(os.path.normpath(args.store)))[0]}_{args.y}_{args.x}.png"
    try:
        plot_slice(args.store, args.x, args.y, _parse_at(args.at), out=out)
    except OSError as exc:
        raise UsageError(f"cannot write {out!r}: {exc.strerror or exc}") from None
    print(out)
    return 0


def _add_run(sub) -> None:
    r = sub.add_parser(
        "run", help="integrate every point of an N-dimensional grid into a Zarr store",
        description="Integrate every point of the grid of the --axis options (from steady sliding with the "
                    "first state variable shifted by --dz, run length from the slowest time scale, as "
                    "`granfric phase`), in blocks of --chunk points on Dask, and write each block's summaries "
                    "(regime, period, amplitude, v_max, stick fraction, k*, l1, criticality) to the store as it "
                    "completes.  Rerunning the same command computes only the missing blocks.  The model is the "
                    "paper's (presets dry, dry_fit, wet, relax) or, with --model, a model file; the axes are "
                    "the model's parameters.")
    add_param_args(r, model=True)
    r.add_argument("--axis", dest="axes", action="append", default=[], metavar="NAME=MIN:MAX:N[:lin|log]",
                   help="a grid axis (repeatable, first slowest), e.g. --axis V=1e-6:1e-2:64:log; NAME is one "
                        "of the model's parameters")
    r.add_argument("--store", required=True, metavar="PATH", help="Zarr store (created, or continued)")
    r.add_argument("--method", choices=SCAN_METHODS, default=None,
                   help="auto (default: per point rk4 at its step, or radau5 / rodas4 where the spectrum at "
                        "steady sliding is stiff), or rk4, dp8, rodas4, radau5 at every point")
    r.add_argument("--rtol", type=float, default=None,
                   help="relative tolerance of the adaptive methods (default 1e-8)")
    r.add_argument("--dz", type=float, default=None, metavar="DZ",
                   help="perturbation of the first state variable at steady sliding (its unit; default -2.5e-4 "
                        "of its scale, scenes.phase_plan.state_scale: the paper's -0.002e-6 m for dry; write "
                        "--dz=-4e-7)")
    r.add_argument("--periods", type=float, default=None,
                   help=f"run length in slowest time scales (default {DEFAULT_PERIODS:g})")
    r.add_argument("--t-end", type=float, default=None, metavar="T",
                   help="fixed run length of every point (s; default from --periods)")
    r.add_argument("--quasistatic", action="store_true",
                   help="integrate the quasi-static system (m = 0, v from the force balance)")
    r.add_argument("--chunk", type=int, default=64, metavar="N", help="points per block (default 64)")
    r.add_argument("--scheduler", default="local", metavar="ADDRESS",
                   help="'local' (default: an embedded LocalCluster), 'none' (in process, no Dask), "
                        "or the address of a running Dask scheduler, e.g. tcp://10.0.0.1:8786")
    r.add_argument("--workers", type=int, default=None, metavar="N",
                   help="worker processes of the embedded cluster (default: the CPU count)")
    r.add_argument("--threads", type=int, default=1, metavar="N",
                   help="numba threads per worker of the embedded cluster (default 1)")
    r.add_argument("--retries", type=int, default=3, metavar="N", help="reruns of a failed block (default 3)")
    r.add_argument("--no-progress", action="store_true", help="no progress bar (default: on for a terminal)")
    r.add_argument("--json", action="store_true", help="print what was done as one JSON object")
    r.add_argument("--force", action="store_true",
                   help=f"run a grid of more than {MAX_SCAN_POINTS} points (refused by default, with its "
                        "estimated cost)")
    r.set_defaults(func=_run)


def _add_plot(sub) -> None:
    p = sub.add_parser("plot", help="draw a 2-D slice of a scan store",
                       description="Draw the regime over two axes of a scan store, the others fixed at the "
                                   "nearest coordinate to --at; over a (V, k) slice the analytic k*(V) is drawn.")
    p.add_argument("store", metavar="STORE", help="the scan's Zarr store")
    p.add_argument("--x", required=True, metavar="NAME", help="axis along x")
    p.add_argument("--y", required=True, metavar="NAME", help="axis along y")
    p.add_argument("--at", action="append", default=[], metavar="NAME=VALUE",
                   help="fix another axis at its coordinate nearest VALUE (repeatable)")
    p.add_argument("--out", metavar="FILE", help="output file (format from the suffix; default STORE_Y_X.png)")
    p.set_defaults(func=_plot)


def register(subparsers) -> None:
    """Add ``scan`` (``scan run``, ``scan plot``) to the ``granfric`` parser."""
    sp = subparsers.add_parser("scan", help="N-dimensional parameter scans on Dask into a Zarr store",
                               description="Parameter scans: `granfric scan run` integrates a grid into a "
                                           "store (resumable), `granfric scan plot` draws a 2-D slice of it.")
    sub = sp.add_subparsers(dest="scan_command", metavar="ACTION")
    _add_run(sub)
    _add_plot(sub)
    sp.set_defaults(func=lambda args: (sp.print_help(), 2)[1])
