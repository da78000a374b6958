"""``granfric simulate``, ``granfric scenes`` and ``granfric phase``.

JSON contract of ``granfric simulate SCENE --json`` (one object, SI units,
``null`` where undefined):

``scene``
    scene name;
``params``
    every parameter integrated (after ``--set`` and the scene's effects:
    ``m = 0`` when inertia is off, ``A = 0`` when the stress coupling is off);
``method``
    the integration method actually used;
``stats``
    solver statistics of the first run (``n_steps``, ``n_rhs_evals``,
    ``n_rejected``, ``n_events``, ``wall_time``, ...);
``summary``
    of the first run: ``regime``, ``period``, ``spring_force_min``,
    ``spring_force_max``, ``v_max``, ``n_slips``, ``stick_fraction``,
    ``z_min``, ``z_max`` (see :func:`granfric.summarize` for the transient);
plus ``runs`` (every variant when the scene has several), ``analytic``,
``phase`` (phase-diagram scenes), ``notes`` and ``wall_time``.

Output files (``--plot``, ``--csv``) are written only after everything has
been computed, each through a temporary file and a rename, so an error never
leaves a partial file behind.  User errors exit with status 2 and one line.
"""
from __future__ import annotations

import io
import math
import sys
import tomllib

from granfric.cli.common import (
    UsageError,
    add_param_args,
    check_output_paths,
    dump_json,
    parse_sets,
    point_from_args,
    refuse_large_grid,
    write_files,
)
from granfric.model.params import PARAM_INFO, ParameterError

__all__ = ["MAX_PHASE_POINTS", "MODEL_PHASE_SECONDS_PER_POINT", "PHASE_SECONDS_PER_POINT", "parse_scene_sets",
           "register"]

#: the most points (V x k x dz) of a phase diagram run without --force (a 200 x 200 grid)
MAX_PHASE_POINTS = 40_000
#: CPU seconds per point of the paper's model's phase diagram (RK4 batch, dry_fit 16 x 16 with inertia: 21.3 s
#: for 256 points, the README's measured-cost table), for the estimate of a refusal
PHASE_SECONDS_PER_POINT = 0.08
#: CPU seconds per point of a model file's phase diagram (rate-state-ageing 8 x 8: 39 s, the README)
MODEL_PHASE_SECONDS_PER_POINT = 0.6
#: defaults of the options of ``simulate --model`` (None in the parser, so that giving them without --model is seen)
_MODEL_SIMULATE_DEFAULTS = {"rtol": 1e-10, "transient": 0.5}
#: default of ``phase --rtol``
_PHASE_RTOL = 1e-8


def parse_scene_sets(items: list[str] | None) -> dict:
    """``--set`` items: parameter names (``k=200``, SI) via
    :func:`granfric.cli.common.parse_sets`, or ``table.key=VALUE`` scene values
    (``run.t_end=5``, ``initial.dz=[-1e-7]``), VALUE read as a TOML value."""
    params, scene = [], {}
    for item in items or []:
        name, sep, raw = item.partition("=")
        name = name.strip()
        if sep and "." in name:
            try:
                scene[name] = tomllib.loads(f"v = {raw.strip()}")["v"]
            except tomllib.TOMLDecodeError:
                scene[name] = raw.strip()
        else:
            params.append(item)
    out = parse_sets(params)
    out.update(scene)
    return out


# ---------------------------------------------------------------------------
# simulate
# ---------------------------------------------------------------------------
def _csv_text(result) -> str:
    """CSV of the scene's series (long format: one block per run), or of the
    phase-diagram points, or of the sweep summaries."""
    import numpy as np
    buf = io.StringIO()
    sc = result.scene
    if result.phase is not None:
        ph = result.phase
        buf.write("V,k,dz,regime,amplitude,t_end\n")
        for d_i, dz in enumerate(ph.dz):
            for i, kk in enumerate(ph.k):
                for j, vv in enumerate(ph.V):
                    buf.write(f"{vv!r},{kk!r},{dz!r},{ph.regime[d_i, i, j]},"
                              f"{ph.amplitude[d_i, i, j]!r},{ph.t_end[i, j]!r}\n")
        return buf.getvalue()
    if not result.runs:
        raise UsageError(f"scene {sc.name!r} did no integration (analytic outputs only): nothing for --csv")
    if any(getattr(r.result, "t", None) is None for r in result.runs):
        import csv

        from granfric._io import to_jsonable
        from granfric.simulation.summary import SUMMARY_KEYS
        rows = csv.writer(buf, lineterminator="\n")       # quotes the fields with commas (the reasons)
        rows.writerow(["run", "dz", "sweep_value", *SUMMARY_KEYS])
        for r in result.runs:
            d = to_jsonable(r.summary.as_dict()) if r.summary is not None else {}
            vals = ["" if d.get(k_) is None else str(d[k_]) for k_ in SUMMARY_KEYS]
            rows.writerow([r.label.replace(",", ";"), "" if r.dz is None else r.dz,
                           "" if r.sweep_value is None else r.sweep_value, *vals])
        return buf.getvalue()
    from granfric.scenes.schema import series_names
    cols = list(sc.output.series or series_names(sc.params))
    if "t" not in cols:
        cols = ["t"] + cols
    first = result.runs[0].result
    units = {**_UNITS, **{n: f" [{u}]" for n, u in zip(first.names, first.units)}}
    buf.write("run," + ",".join(f"{c}{units.get(c, '')}" for c in cols) + "\n")
    for r in result.runs:
        arrs = [np.asarray(getattr(r.result, c) if c in _ATTRIBUTES else r.result.column(c)) for c in cols]
        lab = r.label.replace(",", ";")
        for row in zip(*arrs):
            buf.write(lab + "," + ",".join(str(int(x)) if isinstance(x, (bool, np.bool_)) else repr(float(x))
                                          for x in row) + "\n")
    return buf.getvalue()


_UNITS = {"t": " [s]", "s": " [m]", "x": " [m]", "spring_force": " [N]", "v": " [m/s]", "stuck": " [0/1]"}
#: the series that are attributes of a SimResult (the state variables are its columns)
_ATTRIBUTES = ("t", "s", "x", "spring_force", "v", "stuck")


def _fmt(x, unit=""):
    if x is None:
        return "-"
    if isinstance(x, float):
        return f"{x:.6g} {unit}".rstrip()
    return f"{x} {unit}".rstrip()


def _print_text(result) -> None:
    sc = result.scene
    print(f"scene {sc.name}" + (f" ({sc.figure})" if sc.figure else "") + f": {sc.description}")
    print(f"method {result.method}, wall time {result.wall_time:.3g} s")
    if result.analytic:
        for key, val in result.analytic.items():
            print(f"  {key}: {val}")
    units = {"period": "s", "spring_force_min": "N", "spring_force_max": "N", "v_max": "m/s",
             "z_min": "m", "z_max": "m", "transient": "s"}
    for run in result.runs:
        if run.summary is None:
            continue
        s = run.summary.as_dict()
        print(f"[{run.label}] " + ", ".join(f"{k} = {_fmt(v, units.get(k, ''))}" for k, v in s.items()))
    if result.phase is not None:
        _print_phase_grid(result.phase, "phase diagram")
    for note in result.notes:
        print(f"note: {note}")


_SYM = {"steady": ".", "stick-slip": "S", "oscillating": "o", "v reached 0": "0", "bistable": "B", "undecided": "?",
        "failed": "X"}


def _print_phase_grid(pd, label: str) -> None:
    """The phase diagram as a character grid, k decreasing downwards, and its agreement with k*(V)."""
    print(f"{label}: model {pd.params.model.name!r}, {len(pd.k)} k x {len(pd.V)} V x {len(pd.dz)} dz points, "
          f"{pd.method}, {pd.stats.get('n_steps')} steps, {pd.wall_time:.3g} s")
    for i in range(len(pd.k) - 1, -1, -1):
        print(f"  k = {pd.k[i]:9.4g} N/m  " + " ".join(_SYM[c] for c in pd.combined[i]))
    print(f"  V from {pd.V[0]:.3g} to {pd.V[-1]:.3g} m/s (log); . steady, S stick-slip, o oscillating, "
          "0 v reached 0 (cannot stick), B depends on the perturbation (two attractors), ? undecided (run longer), "
          "X failed")
    _wrong, fraction, worst = pd.sides()
    ks = ", ".join("-" if k != k else f"{k:.6g}" for k in pd.boundary)
    print(f"  analytic k*(V) = [{ks}] N/m; on the wrong side of it: {fraction:.3g} of the points "
          f"(largest |k/k* - 1| = {worst:.3g}); on neither side: {pd.n_undecided}")


def _plot_bytes(fig, path: str) -> bytes:
    """``fig`` rendered for ``--plot path`` (format from the suffix) and closed."""
    from granfric.report.plots import figure_bytes
    try:
        return figure_bytes(fig, path, close=True)
    except ParameterError as exc:
        raise UsageError(f"--plot: {exc}") from None


def _render_plot(result, path: str) -> bytes:
    from granfric.report.figures import plot_scene
    try:
        fig = plot_scene(result)
    except ValueError as exc:
        raise UsageError(f"--plot: {exc}") from None
    return _plot_bytes(fig, path)


def _check_model_simulate(args) -> None:
    """The options of ``simulate --model``: a positive duration, a tolerance in (0, 1), a transient in [0, 1)."""
    if args.t_end is not None and not (math.isfinite(args.t_end) and args.t_end > 0):
        raise UsageError(f"--t-end must be a duration > 0 s, got {args.t_end!r}")
    for name, default in _MODEL_SIMULATE_DEFAULTS.items():
        if getattr(args, name) is None:
            setattr(args, name, default)
    if not (math.isfinite(args.rtol) and 0 < args.rtol < 1):
        raise UsageError(f"--rtol must be in (0, 1), got {args.rtol!r}")
    if not (math.isfinite(args.transient) and 0 <= args.transient < 1):
        raise UsageError(f"--transient must be a fraction in [0, 1), got {args.transient!r}")


def _check_scene_options(args) -> None:
    """Options of ``simulate --model`` given to a scene: refused, since a scene would ignore them."""
    for name in ("t_end", "rtol", "transient", "steps", "hold_from"):
        if getattr(args, name) is not None:
            flag = f"--{name.replace('_', '-')}"
            if name in ("steps", "hold_from"):
                raise UsageError(f"{flag} applies only with --model; a scene takes its own [drive] table, "
                                 f"e.g. --set drive.{name}=VALUE")
            raise UsageError(f"{flag} applies only with --model; a scene takes its own [run] values, "
                             f"e.g. --set run.{name}=VALUE" if name != "transient" else
                             f"{flag} applies only with --model (the summary of a model run); a scene's summary "
                             "has its own transient")


def _simulate(args) -> int:
    check_output_paths(plot=args.plot, csv=args.csv)
    if args.model:
        from granfric.cli.preset_run import run_preset

        _check_model_simulate(args)
        args.preset = args.scene
        return run_preset(args)
    _check_scene_options(args)
    from granfric.scenes.scene import SceneError, load_scene, run_scene
    from granfric.simulation.integrate import IntegrationError
    try:
        scene = load_scene(args.scene)
        overrides = parse_scene_sets(args.sets)
        result = run_scene(scene, overrides=overrides, method=args.method,
                           progress=False if args.no_progress else None)
    except (SceneError, IntegrationError) as exc:
        raise UsageError(str(exc)) from None
    files: list[tuple[str, bytes | str]] = []
    if args.plot:
        files.append((args.plot, _render_plot(result, args.plot)))
    if args.csv:
        files.append((args.csv, _csv_text(result)))
    text = dump_json(result.to_json()) if args.json else None
    write_files(files)
    if text is not None:
        print(text)
    else:
        _print_text(result)
    return 0


# ---------------------------------------------------------------------------
# scenes
# ---------------------------------------------------------------------------
def _scenes(args) -> int:
    from granfric.scenes.builtin import SceneError, builtin_scenes, scene_text
    if args.show:
        try:
            sys.stdout.write(scene_text(args.show))
        except SceneError as exc:
            raise UsageError(str(exc)) from None
        return 0
    rows = builtin_scenes()
    width = max(len(n) for n, _, _ in rows)
    for name, desc, _fig in rows:
        print(f"{name:<{width}}  {desc}")
    return 0


# ---------------------------------------------------------------------------
# phase
# ---------------------------------------------------------------------------
def _check_phase_grid(args) -> None:
    """Grid counts >= 1, an output folder that exists, and a size within :data:`MAX_PHASE_POINTS` (or --force)."""
    check_output_paths(plot=args.plot)
    for name in ("n", "n_v", "n_k"):
        val = getattr(args, name)
        if val is not None and val < 1:
            raise UsageError(f"--{name.replace('_', '-')} must be >= 1 points, got {val}")
    n_v, n_k = args.n_v or args.n, args.n_k or args.n
    n_dz = len(args.dz or (None,))
    refuse_large_grid("the phase diagram", n_v * n_k * n_dz, MAX_PHASE_POINTS,
                      MODEL_PHASE_SECONDS_PER_POINT if args.model else PHASE_SECONDS_PER_POINT, args.force,
                      shape=f"{n_v} V x {n_k} k x {n_dz} dz")


def _phase(args) -> int:
    _check_phase_grid(args)
    if args.rtol is not None and not (math.isfinite(args.rtol) and 0 < args.rtol < 1):
        raise UsageError(f"--rtol must be in (0, 1), got {args.rtol!r}")
    if args.t_end is not None and not (math.isfinite(args.t_end) and args.t_end > 0):
        raise UsageError(f"--t-end must be a duration > 0 s, got {args.t_end!r}")
    if args.t_end is not None and args.periods is not None:
        raise UsageError("--t-end fixes the run length; --periods sets it from the slowest time scale: give one")
    method = args.method or "auto"
    if args.rtol is not None and method == "rk4":
        raise UsageError("--rtol applies to the adaptive methods (--method auto, dp8, rodas4, radau5 or a scipy "
                         "one), not to rk4 (fixed steps)")
    for name in ("v_min", "v_max", "k_min", "k_max"):
        if not (getattr(args, name) > 0):
            raise UsageError(f"--{name.replace('_', '-')} must be > 0, got {getattr(args, name)!r}")
    from granfric.scenes.phase import phase_diagram
    p = point_from_args(args)
    try:
        pd = phase_diagram(p, v_range=(args.v_min, args.v_max, args.n_v or args.n),
                           k_range=(args.k_min, args.k_max, args.n_k or args.n),
                           dz=tuple(args.dz) if args.dz else None, periods=args.periods, t_end=args.t_end,
                           inertia=False if args.quasistatic else None, method=method,
                           rtol=_PHASE_RTOL if args.rtol is None else args.rtol,
                           progress=False if args.no_progress else None)
    except ParameterError as exc:
        raise UsageError(f"--method {method}: {exc}" if "RK4 steps" in str(exc) else str(exc)) from None
    if args.plot:
        from granfric.report.plots import pyplot
        pyplot()
        write_files([(args.plot, _plot_bytes(pd.plot(title=f"{args.preset}: simulated phase diagram").figure,
                                             args.plot))])
    if args.json:
        print(dump_json({"preset": args.preset, **pd.to_json()}))
    else:
        _print_phase_grid(pd, f"{args.preset}: phase diagram")
    return 0


# ---------------------------------------------------------------------------
def register(subparsers) -> None:
    """Add ``simulate``, ``scenes`` and ``phase`` to the ``granfric`` parser."""
    from granfric.simulation.methods import METHODS
    names = ", ".join(f"{n} [{u[0]}]" for n, u in PARAM_INFO.items())

    sp = subparsers.add_parser(
        "simulate", help="run a scene (built-in name or TOML path), or any model file with --model",
        description="Run a scene: a built-in one (see `granfric scenes`) or a TOML file; or, with --model, "
                    "integrate any friction model from one of its presets.  All values SI.")
    sp.add_argument("scene", metavar="SCENE", help="built-in scene name (f1 ... f12, frelax) or path to a .toml")
    sp.add_argument("--set", dest="sets", action="append", default=[], metavar="NAME=VALUE",
                    help=f"override a parameter (SI; {names}) or a scene value as table.key=VALUE "
                         "(e.g. run.t_end=5); repeatable")
    sp.add_argument("--method", choices=METHODS, default=None, help="integration method (default: the scene's)")
    sp.add_argument("--json", action="store_true", help="print one JSON object (SI units, null where undefined)")
    sp.add_argument("--plot", metavar="FILE", help="write the scene's plot (format from the suffix, e.g. .png)")
    sp.add_argument("--csv", metavar="FILE", help="write the time series (or summaries / grid points) as CSV")
    sp.add_argument("--no-progress", action="store_true", help="no progress bar (phase-diagram scenes)")
    sp.add_argument("--model", metavar="NAME_OR_PATH",
                    help="integrate a model file instead (granfric models lists the built-ins): SCENE then names "
                         "one of its presets, --set takes its parameters, --t-end is required")
    sp.add_argument("--t-end", type=float, default=None, metavar="T",
                    help="with --model only: duration of the run (s, > 0); a scene's is --set run.t_end=T")
    sp.add_argument("--rtol", type=float, default=None,
                    help=f"with --model only: relative tolerance (default {_MODEL_SIMULATE_DEFAULTS['rtol']:g})")
    sp.add_argument("--transient", type=float, default=None, metavar="FRACTION",
                    help="with --model only: fraction of the run left out of the summary "
                         f"(default {_MODEL_SIMULATE_DEFAULTS['transient']:g})")
    sp.add_argument("--steps", metavar="T:V,T:V,...", default=None,
                    help="with --model only: velocity steps of the drive, times (s) and velocities (m/s) from "
                         "T = 0, e.g. 0:1e-6,100:1e-5 (the first velocity is the model's V)")
    sp.add_argument("--hold-from", type=float, default=None, metavar="T",
                    help="with --model only: the drive stops at T (s); a law that can stick is held at rest, "
                         "one that cannot creeps on as the spring relaxes")
    sp.set_defaults(func=_simulate)

    sc = subparsers.add_parser("scenes", help="list the built-in scenes, or print one",
                               description="List the built-in scenes (one per figure of the paper).")
    sc.add_argument("--show", metavar="NAME", help="print the TOML of a built-in scene, to copy and edit")
    sc.set_defaults(func=_scenes)

    ph = subparsers.add_parser(
        "phase", help="simulated (V, k) phase diagram",
        description="Integrate every (V, k) point of a log-spaced grid of the paper's model, or of any model "
                    "file with --model, from steady sliding with the first state variable shifted by dz "
                    "(z0 = z_c + dz) and classify it by its attractor (steady / stick-slip / oscillating / "
                    "v reached 0, or undecided when the run does not reach it: raise --periods); the analytic "
                    "k*(V) is drawn over the plot and the points on its wrong side are counted.")
    add_param_args(ph, model=True)
    ph.add_argument("--v-min", type=float, required=True, metavar="A", help="smallest V (m/s)")
    ph.add_argument("--v-max", type=float, required=True, metavar="B", help="largest V (m/s)")
    ph.add_argument("--k-min", type=float, required=True, metavar="C", help="smallest k (N/m)")
    ph.add_argument("--k-max", type=float, required=True, metavar="D", help="largest k (N/m)")
    ph.add_argument("--n", type=int, default=10, metavar="N", help="points per axis (default 10)")
    ph.add_argument("--n-v", type=int, default=None, help="points along V (default N)")
    ph.add_argument("--n-k", type=int, default=None, help="points along k (default N)")
    ph.add_argument("--dz", type=float, action="append", metavar="DZ",
                    help="perturbation of the first state variable at steady sliding (its unit; the paper's z in m); "
                         "give twice for the fig:f7 perturbation-dependence test (default -2.5e-4 of its size: "
                         "-0.002e-6 m for the dry presets); write negative values as --dz=-4e-7")
    ph.add_argument("--periods", type=float, default=None,
                    help="run length per point in slowest time scales (default 40)")
    ph.add_argument("--quasistatic", action="store_true", help="integrate the quasi-static model (m = 0)")
    ph.add_argument("--method", choices=METHODS, default=None,
                    help="auto (default: rk4 at each point's step, radau5 or rodas4 at --rtol where the spectrum "
                         "is stiff), rk4, dp8, rodas4, radau5: the engine's parallel batch; the scipy methods loop "
                         "over simulate")
    ph.add_argument("--t-end", type=float, default=None, metavar="T",
                    help="duration of every run (s; default --periods slowest time scales per point)")
    ph.add_argument("--rtol", type=float, default=None,
                    help=f"relative tolerance of the adaptive methods, not rk4 (default {_PHASE_RTOL:g})")
    ph.add_argument("--force", action="store_true",
                    help=f"run a grid of more than {MAX_PHASE_POINTS} points (refused by default, with its "
                         "estimated cost)")
    ph.add_argument("--json", action="store_true", help="print one JSON object")
    ph.add_argument("--plot", metavar="FILE", help="write the diagram with the analytic k*(V)")
    ph.add_argument("--no-progress", action="store_true", help="no progress bar")
    ph.set_defaults(func=_phase)
