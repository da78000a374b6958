"""``granfric cycles``: the periodic orbit of any model at its values, the branch of orbits in a parameter with its
Hopf, grazing, fold and period-doubling points, and the curve of folds of cycles in two parameters."""
from __future__ import annotations

import math
import sys

from granfric.cli.common import (
    UsageError,
    add_param_args,
    check_output_paths,
    dump_json,
    point_from_args,
    write_files,
)
from granfric.model.params import ParameterError

__all__ = ["register"]


def _check_range(args, p) -> None:
    model = p.model
    for opt, name in (("--param", args.param), ("--param2", args.param2)):
        if name is not None and name not in model.parameter_names:
            raise ParameterError(f"unknown parameter {name!r} for {opt} with --model {model.name}: choose one of "
                                 f"{', '.join(model.parameter_names)}")
    if args.lo is None or args.hi is None:
        raise UsageError("--param needs --from A and --to B")
    if not (math.isfinite(args.lo) and math.isfinite(args.hi) and args.lo < args.hi):
        raise ParameterError(f"empty range --from {args.lo!r} --to {args.hi!r}: need finite values with from < to")
    if args.max_points < 2:
        raise ParameterError(f"--max-points must be >= 2, got {args.max_points}")
    if not 0 < args.amplitude < 1:
        raise ParameterError(f"--amplitude must be in (0, 1) (a fraction of V), got {args.amplitude!r}")


def _print_continuation(args, cont) -> None:
    unit = cont.unit
    print(f"model {cont.params.model.name!r}, preset {args.preset!r}: cycles in {cont.name} over "
          f"[{cont.lo:.9g}, {cont.hi:.9g}] {unit}: {len(cont.branches)} branch(es), {cont.stats['points']} cycles, "
          f"{cont.stats['engine_runs']} engine runs, {cont.wall_time:.2f} s")
    for i, b in enumerate(cont.branches):
        st = [c.stable for c in b.points]
        print(f"  branch {i}: from a {b.start}, {len(b.points)} points, {st.count(True)} stable, "
              f"{st.count(None)} undecided, ended: {b.end}")
    for sp in cont.special_points:
        note = f"  ({sp.note})" if sp.note else ""
        print(f"  {sp.type:16s} {cont.name} = {sp.value:.12g} {unit}, period {sp.period:.9g} s, "
              f"amplitude {sp.amplitude:.6g} N{note}")
    hopf, fold = cont.special("hopf"), cont.special("fold")
    if hopf and fold:
        h, f = hopf[0].value, fold[0].value
        print(f"  window {cont.name}_H .. {cont.name}_F = [{h:.10g}, {f:.10g}] {unit}: width {f - h:.6g} {unit} "
              f"= {(f - h) / h:.6e} of {cont.name}_H")


def _continuation(args, p) -> int:
    """``--param``: the branches of cycles in the range (:func:`granfric.continue_cycles`)."""
    from granfric.cycles.continuation import continue_cycles

    _check_range(args, p)
    cont = continue_cycles(p, args.param, args.lo, args.hi, start=args.start, amplitude=args.amplitude,
                           max_points=args.max_points, progress=False if args.no_progress else None)
    if args.switch == "pd":
        from dataclasses import replace

        from granfric.cycles.period_doubling import switch_at_period_doubling

        doubled = switch_at_period_doubling(cont, max_points=args.max_points,
                                            progress=False if args.no_progress else None)
        stats = {key: cont.stats[key] + doubled.stats[key] for key in ("engine_runs", "points")}
        cont = replace(cont, branches=[*cont.branches, *doubled.branches],
                       special_points=[*cont.special_points, *doubled.special_points[1:]],
                       wall_time=cont.wall_time + doubled.wall_time, stats={**cont.stats, **stats})
    if args.plot:
        from granfric.report.cycle_plots import bifurcation_plot
        write_files([(args.plot, bifurcation_plot(cont, args.plot, f"{args.preset}: cycles in {args.param}",
                                                  xlabel=f"{args.param} ({cont.unit})"))])
    if args.json:
        sys.stdout.write(dump_json({"preset": args.preset, **cont.to_json()}) + "\n")
    else:
        _print_continuation(args, cont)
    return 0


def _print_fold_curve(args, fc) -> None:
    (n1, n2), (u1, u2) = fc.names, fc.units
    print(f"model {fc.model.name!r}, preset {args.preset!r}: fold of cycles in ({n1}, {n2}), {n1} in "
          f"[{fc.lo:.9g}, {fc.hi:.9g}] {u1}: {len(fc.points)} points, ended: {fc.end}; "
          f"{fc.stats['sensitivity_runs']} sensitivity runs, {fc.stats['wall_time']:.2f} s")
    for pt in fc.points:
        print(f"  {n1} = {pt.p1:.12g} {u1}, {n2} = {pt.p2:.12g} {u2}, period {pt.period:.9g} s, "
              f"velocity half-range {pt.amplitude_v:.6g} m/s")
    for sp in fc.special_points:
        print(f"  {sp.type:6s} {n1} = {sp.p1:.12g} {u1}, {n2} = {sp.p2:.12g} {u2}, period {sp.period:.9g} s"
              + (f"  ({sp.note})" if sp.note else ""))


def _fold_curve(args, p) -> int:
    """``--curve fold``: the fold of cycles in (--param, --param2) from the first fold of the branch in --param."""
    from granfric.cycles.continuation import continue_cycles
    from granfric.cycles.fold_curve import fold_curve

    if args.param is None or args.param2 is None:
        raise UsageError("--curve fold needs --param NAME --param2 NAME2 --from A --to B")
    if args.param == args.param2:
        raise ParameterError(f"--param2 {args.param2!r}: must differ from --param")
    _check_range(args, p)
    cont = continue_cycles(p, args.param, args.lo, args.hi, start=args.start, amplitude=args.amplitude,
                           max_points=args.max_points, stop_at="fold", progress=False if args.no_progress else None)
    fc = fold_curve(p, params=(args.param, args.param2), start=cont, lo=args.lo, hi=args.hi,
                    max_points=args.max_points)
    if args.plot:
        from granfric.report.cycle_plots import fold_curve_plot
        write_files([(args.plot, fold_curve_plot(fc, args.plot, f"{args.preset}: fold of cycles"))])
    if args.json:
        sys.stdout.write(dump_json({"preset": args.preset, **fc.to_json()}) + "\n")
    else:
        _print_fold_curve(args, fc)
    return 0


def _cycle(args, p) -> int:
    """No --param: the periodic orbit at the values (:func:`granfric.find_cycle`)."""
    from granfric.cycles.cycle import find_cycle

    if args.plot:
        raise UsageError("--plot draws a branch (--param) or a fold curve (--curve fold); one cycle is printed "
                         "(--json for all of it)")
    if args.settle is not None and not (math.isfinite(args.settle) and args.settle > 0):
        raise ParameterError(f"--settle must be a finite time > 0 (s), got {args.settle!r}")
    c = find_cycle(p, settle=args.settle)
    if args.json:
        from granfric.simulation.engine_run import state_units

        names = ("s", "v", *c.model.state)
        sys.stdout.write(dump_json({"model": c.model.name, "preset": args.preset, "params": dict(c.params),
                                    **c.to_json(), "units": {"period": "s", "amplitude": "N (max - min)",
                                                             **dict(zip(names, state_units(c.model)))}}) + "\n")
        return 0
    mults = ", ".join(f"{abs(m):.6g}" for m in c.multipliers)
    stab = {True: "stable", False: "unstable", None: "undecided (a multiplier within its accuracy of 1)"}
    print(f"model {c.model.name!r}, preset {args.preset!r}: {c.kind} cycle, period {c.period:.12g} s, "
          f"{stab[c.stable]}; |multipliers| {mults}; spring-force amplitude {c.amplitude:.6g} N; "
          f"{c.stats['newton_iterations']} Newton iterations, residual {c.residual:.2g} ({c.stats['method']}, "
          f"rtol {c.stats['rtol']:g})")
    return 0


def _handler(args) -> int:
    check_output_paths(plot=args.plot)
    if args.param2 is not None and args.curve is None:
        raise UsageError("--param2 is the second parameter of --curve fold")
    if args.switch is not None and (args.param is None or args.curve is not None):
        raise UsageError("--switch pd follows a branch in --param (not --curve fold)")
    p = point_from_args(args)
    if not p["m"] > 0:
        raise ParameterError("m = 0: cycles are computed in the inertial model; use --set m=... > 0")
    if args.curve is not None:
        return _fold_curve(args, p)
    if args.param is not None:
        return _continuation(args, p)
    return _cycle(args, p)


def register(subparsers) -> None:
    """Add the ``cycles`` subcommand."""
    c = subparsers.add_parser(
        "cycles", help="periodic orbits (smooth and stick-slip) of any model: one, their branch in a parameter, "
                       "the curve of their folds",
        description="Periodic orbits of the paper's model or of any model file (--model), by Newton on the return "
                    "map of the section v = V (the compiled engine with its stick phase; the map's Jacobian from "
                    "the variational equations with their jumps at stick and release).  Without --param: the "
                    "orbit a run from perturbed steady sliding settles on (period, kind, Floquet multipliers).  "
                    "With --param: the branch of orbits in any parameter of the model by pseudo-arclength "
                    "continuation, from each Hopf point in the range (the normal form gives the first cycle and "
                    "the side of the branch) or from the cycle a run settles on at --from, with Hopf, grazing "
                    "(the cycle first touches v = 0), fold of cycles and period-doubling points located.  With "
                    "--curve fold and --param2: the curve of folds of cycles in two parameters (the edge of the "
                    "bistable zone), from the first fold of the branch in --param.  SI units.")
    add_param_args(c, model=True)
    c.add_argument("--settle", type=float, default=None, metavar="T",
                   help="without --param: settle T s from perturbed steady sliding before the orbit's first guess "
                        "(default 200 periods of the least damped linear mode)")
    c.add_argument("--param", metavar="NAME", help="the parameter to vary: any parameter of the model (the "
                                                   "paper's: its friction parameters, m, k, V)")
    c.add_argument("--curve", choices=("fold",), default=None,
                   help="with --param and --param2: the curve of folds of cycles in the two parameters, by the "
                        "minimally extended system (granfric.fold_curve), from the first fold of the branch in "
                        "--param over [--from, --to], continued towards larger --param within that range; "
                        "prints its points (the parameters, period, amplitude) and special points (its start, and "
                        "a bautin point where it ends on the Hopf curve)")
    c.add_argument("--param2", metavar="NAME2", help="with --curve fold: the second parameter")
    c.add_argument("--switch", choices=("pd",), default=None,
                   help="with --param: switch at the branch's first period-doubling point onto the branch of "
                        "period-2 orbits (granfric.cycles.period_doubling) and follow it in the same range; it is "
                        "printed as one more branch (its cycles of two returns, its own special points)")
    c.add_argument("--from", dest="lo", type=float, metavar="A", help="lower end of the range (SI)")
    c.add_argument("--to", dest="hi", type=float, metavar="B", help="upper end of the range (SI)")
    c.add_argument("--start", choices=("auto", "hopf", "cycle"), default="auto",
                   help="branch from the Hopf points in the range (hopf), from the cycle a run settles on at "
                        "--from (cycle), or hopf when there is one (auto, default)")
    c.add_argument("--amplitude", type=float, default=0.02,
                   help="first cycle from a Hopf point: velocity half-range as a fraction of V (default 0.02)")
    c.add_argument("--max-points", type=int, default=400, help="points per branch at most (default 400)")
    c.add_argument("--json", action="store_true", help="one JSON object on stdout (SI units)")
    c.add_argument("--plot", metavar="FILE", help="write the bifurcation diagram (or the fold curve) to FILE")
    c.add_argument("--no-progress", action="store_true", help="no progress bar")
    c.set_defaults(func=_handler)
