"""``granfric cycles``: continuation of stick-slip and smooth cycles in a parameter; the fold-of-cycles curve."""
from __future__ import annotations

import math
import sys

from granfric.cli.common import (
    UsageError,
    add_param_args,
    check_output_paths,
    dump_json,
    model_params_from_args,
    params_from_args,
    write_files,
)
from granfric.model.params import PARAM_INFO, ParameterError

__all__ = ["register"]


def _print_continuation(cont) -> None:
    unit = PARAM_INFO[cont.name][0]
    print(f"cycles in {cont.name} over [{cont.lo:.9g}, {cont.hi:.9g}] {unit}: {len(cont.branches)} branch(es), "
          f"{cont.stats['points']} cycles, {cont.stats['flow_runs']} shooting runs, {cont.wall_time:.2f} s")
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


def _check_range(args, known: bool = False) -> None:
    if not known and args.param not in PARAM_INFO:
        raise ParameterError(f"unknown parameter {args.param!r} for --param: choose one of {', '.join(PARAM_INFO)}")
    if args.lo is None or args.hi is None:
        raise UsageError("--param needs --from A and --to B")
    if not (math.isfinite(args.lo) and math.isfinite(args.hi) and args.lo < args.hi):
        raise ParameterError(f"empty range --from {args.lo!r} --to {args.hi!r}: need finite values with from < to")
    if args.max_points < 2:
        raise ParameterError(f"--max-points must be >= 2, got {args.max_points}")
    if not 0 < args.amplitude < 1:
        raise ParameterError(f"--amplitude must be in (0, 1) (a fraction of V), got {args.amplitude!r}")


def _continuation(args, p) -> int:
    from granfric.cycles.continuation import continue_cycles

    _check_range(args)
    cont = continue_cycles(p, args.param, args.lo, args.hi, start=args.start, amplitude=args.amplitude,
                           max_points=args.max_points, progress=False if args.no_progress else None)
    if args.plot:
        from granfric.report.cycle_plots import bifurcation_plot
        unit = PARAM_INFO[args.param][0]
        write_files([(args.plot, bifurcation_plot(cont, args.plot, f"{args.preset}: cycles in {args.param}",
                                                  xlabel=f"{args.param} ({unit})"))])
    if args.json:
        sys.stdout.write(dump_json({"preset": args.preset, **cont.to_json()}) + "\n")
    else:
        _print_continuation(cont)
    return 0


def _fold_curve(args, p) -> int:
    import numpy as np

    from granfric.cycles.fold_curve import fold_curve

    if args.v_min is None or args.v_max is None:
        raise UsageError("--fold-curve needs --v-min and --v-max")
    if not (args.v_min > 0 and math.isfinite(args.v_max) and args.v_max > args.v_min):
        raise ParameterError(f"need 0 < --v-min < --v-max (m/s), got {args.v_min!r}, {args.v_max!r}")
    if args.n < 1:
        raise ParameterError(f"--n must be >= 1, got {args.n}")
    fc = fold_curve(p, np.geomspace(args.v_min, args.v_max, args.n), progress=False if args.no_progress else None)
    if args.plot:
        from granfric.report.cycle_plots import fold_curve_plot
        write_files([(args.plot, fold_curve_plot(p, fc, args.plot, f"{args.preset}: fold of cycles beside k*(V)"))])
    if args.json:
        sys.stdout.write(dump_json({"preset": args.preset, "units": {"V": "m/s", "k": "N/m", "period": "s",
                                                                     "amplitude": "N"}, **fc.to_json()}) + "\n")
        return 0
    print(f"fold of cycles, preset {args.preset!r} ({fc.wall_time:.1f} s):")
    for k, vh, vf in zip(fc.k, fc.V_hopf, fc.V_fold):
        txt = f"V_F = {vf:.10g} m/s, window {vf / vh - 1:.6e} V_H" if math.isfinite(vf) else "no fold"
        print(f"  k = {k:.6g} N/m: V_H = {vh:.10g} m/s, {txt}")
    for n in fc.notes:
        print(f"  note: {n}")
    return 0


#: default settling time of a model file's orbit guess, in periods of the least damped linear mode
SETTLE_PERIODS = 200.0


def _settle_time(model, p) -> float:
    """``SETTLE_PERIODS`` periods ``2 pi / omega`` of the least damped oscillatory mode at steady sliding."""
    import numpy as np

    from granfric.analysis.model_stability import jacobian_at

    lam = np.linalg.eigvals(jacobian_at(model, p, True))
    osc = lam[np.abs(lam.imag) > 0]
    if osc.size == 0:
        raise UsageError(f"model {model.name!r}: steady sliding has no oscillatory mode at these values; "
                         "give --settle T (s)")
    return SETTLE_PERIODS * 2 * np.pi / float(np.abs(osc[np.argmax(osc.real)].imag))


def _orbit_json(args, orbit) -> dict:
    names = ("s", "v", *orbit.model.state)
    from granfric.simulation.model_run import state_units

    return {"model": orbit.model.name, "preset": args.preset, "params": dict(orbit.params),
            "period": orbit.period, "kind": orbit.kind, "stable": orbit.stable,
            "multipliers": [[float(m.real), float(m.imag)] for m in orbit.multipliers],
            "section_state": dict(zip(names, map(float, orbit.y0))), "residual": orbit.residual,
            "iterations": orbit.iterations, "method": orbit.method, "rtol": orbit.rtol,
            "units": {"period": "s", **dict(zip(names, state_units(orbit.model)))}}


def _print_branch(args, br) -> None:
    u = br.unit
    st = [pt.stable for pt in br.points]
    print(f"model {br.model.name!r}, preset {args.preset!r}: cycles in {br.name} over [{br.lo:.9g}, {br.hi:.9g}] "
          f"{u}: {len(br.points)} points ({st.count(True)} stable, {st.count(None)} undecided), from a "
          f"{br.start} point, ended: {br.end}; {br.stats['engine_runs']} engine runs, {br.stats['wall_time']:.2f} s")
    for sp in br.special_points:
        note = f"  ({sp.note})" if sp.note else ""
        print(f"  {sp.type:5s} {br.name} = {sp.value:.12g} {u}, period {sp.period:.9g} s, velocity half-range "
              f"{sp.amplitude_v:.6g} m/s, spring-force half-range {sp.amplitude_force:.6g} N{note}")


def _model_branch(args) -> int:
    """``--model --param``: the branch of cycles of a model file from its Hopf point in the range."""
    from granfric.cycles.orbit_branch import continue_orbits

    if args.fold_curve or args.plot or args.settle is not None or args.start == "cycle":
        raise UsageError("--model --param continues the cycles from the Hopf point in the range; --fold-curve, "
                         "--plot, --settle and --start cycle take the paper's model only")
    model, p = model_params_from_args(args)
    if args.param not in model.parameter_names:
        raise ParameterError(f"unknown parameter {args.param!r} for --param with --model {model.name}: choose one "
                             f"of {', '.join(model.parameter_names)}")
    _check_range(args, known=True)
    if not p["m"] > 0:
        raise ParameterError("m = 0: cycles are computed in the inertial model; use --set m=... > 0")
    br = continue_orbits(model, p, args.param, args.lo, args.hi, amplitude=args.amplitude,
                         max_points=args.max_points)
    if args.json:
        sys.stdout.write(dump_json({"preset": args.preset, **br.to_json()}) + "\n")
    else:
        _print_branch(args, br)
    return 0


def _print_fold_curve(args, fb) -> None:
    (n1, n2), (u1, u2) = fb.names, fb.units
    print(f"model {fb.model.name!r}, preset {args.preset!r}: fold of cycles in ({n1}, {n2}), {n1} in "
          f"[{fb.lo:.9g}, {fb.hi:.9g}] {u1}: {len(fb.points)} points, ended: {fb.end}; "
          f"{fb.stats['sensitivity_runs']} sensitivity runs, {fb.stats['wall_time']:.2f} s")
    for pt in fb.points:
        print(f"  {n1} = {pt.p1:.12g} {u1}, {n2} = {pt.p2:.12g} {u2}, period {pt.period:.9g} s, "
              f"velocity half-range {pt.amplitude_v:.6g} m/s")
    for sp in fb.special_points:
        print(f"  {sp.type:6s} {n1} = {sp.p1:.12g} {u1}, {n2} = {sp.p2:.12g} {u2}, period {sp.period:.9g} s"
              + (f"  ({sp.note})" if sp.note else ""))


def _model_fold_curve(args) -> int:
    """``--model --curve fold``: the fold of cycles in (--param, --param2) from the fold of the branch in --param."""
    from granfric.cycles.fold_branch import continue_folds
    from granfric.cycles.orbit_branch import continue_orbits

    model, p = model_params_from_args(args)
    for opt, name in (("--param", args.param), ("--param2", args.param2)):
        if name not in model.parameter_names:
            raise ParameterError(f"unknown parameter {name!r} for {opt} with --model {model.name}: choose one of "
                                 f"{', '.join(model.parameter_names)}")
    if args.param == args.param2:
        raise ParameterError(f"--param2 {args.param2!r}: must differ from --param")
    _check_range(args, known=True)
    if not p["m"] > 0:
        raise ParameterError("m = 0: cycles are computed in the inertial model; use --set m=... > 0")
    br = continue_orbits(model, p, args.param, args.lo, args.hi, amplitude=args.amplitude,
                         max_points=args.max_points, stop_at=("fold",))
    fb = continue_folds(model, p, params=(args.param, args.param2), start=br, lo=args.lo, hi=args.hi,
                        max_points=args.max_points)
    if args.json:
        sys.stdout.write(dump_json({"preset": args.preset, **fb.to_json()}) + "\n")
    else:
        _print_fold_curve(args, fb)
    return 0


def _model_orbit(args) -> int:
    """``--model``: the periodic orbit of a model file at the preset (:func:`granfric.cycles.orbit.find_orbit`)."""
    from granfric.cycles.orbit import find_orbit

    if args.curve is not None:
        if args.param is None or args.param2 is None:
            raise UsageError("--curve fold needs --param NAME --param2 NAME2 --from A --to B")
        return _model_fold_curve(args)
    if args.param2 is not None:
        raise UsageError("--param2 is the second parameter of --curve fold")
    if args.param is not None:
        return _model_branch(args)
    if args.fold_curve:
        raise UsageError("--model finds one periodic orbit at the given values (its period, kind and Floquet "
                         "multipliers), or with --param their branch; --fold-curve takes the paper's model only")
    check_output_paths(plot=args.plot)
    if args.plot:
        raise UsageError("--plot takes the paper's model only; --model prints the orbit (--json for all of it)")
    model, p = model_params_from_args(args)
    if not p["m"] > 0:
        raise ParameterError("m = 0: cycles are computed in the inertial model; use --set m=... > 0")
    settle = _settle_time(model, p) if args.settle is None else args.settle
    if not (math.isfinite(settle) and settle > 0):
        raise ParameterError(f"--settle must be a finite time > 0 (s), got {settle!r}")
    orbit = find_orbit(model, p, t_settle=settle)
    if args.json:
        sys.stdout.write(dump_json(_orbit_json(args, orbit)) + "\n")
        return 0
    mults = ", ".join(f"{abs(m):.6g}" for m in orbit.multipliers)
    stab = {True: "stable", False: "unstable", None: "undecided (a multiplier within its accuracy of 1)"}
    print(f"model {model.name!r}, preset {args.preset!r}: {orbit.kind} orbit, period {orbit.period:.12g} s, "
          f"{stab[orbit.stable]}; |multipliers| {mults}; {orbit.iterations} Newton iterations, "
          f"residual {orbit.residual:.2g} ({orbit.method}, rtol {orbit.rtol:g})")
    return 0


def _handler(args) -> int:
    if args.model:
        return _model_orbit(args)
    if args.curve is not None or args.param2 is not None:
        raise UsageError("--curve and --param2 take a model file (--model M)")
    if args.settle is not None:
        raise UsageError("--settle is the settling time of --model's orbit guess; the paper's model's "
                         "continuation starts from its Hopf points or from --start cycle")
    p = params_from_args(args)
    if p.quasistatic:
        raise ParameterError("m = 0: cycles are computed in the inertial model; use --set m=... > 0")
    if args.fold_curve:
        return _fold_curve(args, p)
    if args.param is None:
        raise UsageError("give --param NAME --from A --to B, or --fold-curve --v-min A --v-max B")
    return _continuation(args, p)


def register(subparsers) -> None:
    """Add the ``cycles`` subcommand."""
    c = subparsers.add_parser(
        "cycles", help="continue periodic orbits (smooth and stick-slip) in a parameter; fold-of-cycles curve",
        description="Solve for the periodic orbits of the hybrid stick-slip flow by shooting on the section "
                    "v = V (Newton with the variational equations and saltation matrices at every stick and "
                    "release) and follow them by pseudo-arclength continuation in any parameter, from each Hopf "
                    "point in the range (the normal form gives the first cycle and the side of the branch) or "
                    "from the cycle a run settles on at --from.  Hopf, grazing (the cycle first touches v = 0), "
                    "fold of cycles and period-doubling points are located.  --fold-curve follows the fold "
                    "across the subcritical Hopf points k = k*(V): the edge of the bistable zone.  With --model, "
                    "the periodic orbit of a model file at the given values, by Newton on the return map of the "
                    "section (granfric.find_orbit): period, kind, Floquet multipliers; with --model and --param any "
                    "parameter of the file, the branch of those orbits from the Hopf point in the range, by "
                    "pseudo-arclength continuation with its folds located.  SI units.")
    add_param_args(c, model=True)
    c.add_argument("--settle", type=float, default=None, metavar="T",
                   help="with --model: settle T s from perturbed steady sliding before the orbit's first guess "
                        f"(default {SETTLE_PERIODS:g} periods of the least damped linear mode)")
    c.add_argument("--param", metavar="NAME", help=f"the parameter to vary: {', '.join(PARAM_INFO)} (with --model "
                                                   "any parameter of the file)")
    c.add_argument("--curve", choices=("fold",), default=None,
                   help="with --model, --param and --param2: the curve of folds of cycles in the two parameters, "
                        "by the minimally extended system (granfric.continue_folds), from the fold of the branch in "
                        "--param over [--from, --to], continued towards larger --param within that range; "
                        "prints its points (the parameters, period, amplitude) and special points (its start, and "
                        "a bautin point where it ends on the Hopf curve)")
    c.add_argument("--param2", metavar="NAME2", help="with --curve fold: the second parameter (any of the file's)")
    c.add_argument("--from", dest="lo", type=float, metavar="A", help="lower end of the range (SI)")
    c.add_argument("--to", dest="hi", type=float, metavar="B", help="upper end of the range (SI)")
    c.add_argument("--start", choices=("auto", "hopf", "cycle"), default="auto",
                   help="branch from the Hopf points in the range (hopf), from the cycle a run settles on at "
                        "--from (cycle), or hopf when there is one (auto, default)")
    c.add_argument("--amplitude", type=float, default=0.05,
                   help="first cycle from a Hopf point: velocity half-range as a fraction of V (default 0.05)")
    c.add_argument("--max-points", type=int, default=400, help="points per branch at most (default 400)")
    c.add_argument("--fold-curve", action="store_true",
                   help="the fold of cycles at k = k*(V) for --n log-spaced Hopf velocities in [--v-min, --v-max]")
    c.add_argument("--v-min", type=float, default=None, help="with --fold-curve: smallest Hopf velocity (m/s)")
    c.add_argument("--v-max", type=float, default=None, help="with --fold-curve: largest Hopf velocity (m/s)")
    c.add_argument("--n", type=int, default=8, help="with --fold-curve: number of velocities (default 8)")
    c.add_argument("--json", action="store_true", help="one JSON object on stdout (SI units)")
    c.add_argument("--plot", metavar="FILE", help="write the bifurcation diagram (or the fold curve) to FILE")
    c.add_argument("--no-progress", action="store_true", help="no progress bar")
    c.set_defaults(func=_handler)
