"""``granfric hopf``: the Hopf curve k*(V) of any model with its criticality and Bautin points."""
from __future__ import annotations

import math
import sys

from granfric.cli.common import add_param_args, check_output_paths, dump_json, write_files
from granfric.model.params import ParameterError

__all__ = ["MAX_HOPF_POINTS", "register"]

#: largest --n run without --force, and the measured cost of one certified point (12-20: 4000 points of dry
#: with --certify all in 6.1 s)
MAX_HOPF_POINTS = 100_000
SECONDS_PER_POINT = 1.5e-3


def _handler(args) -> int:
    import numpy as np

    from granfric.analysis.hopf import bautin_points, hopf_curve
    from granfric.cli.common import point_from_args, refuse_large_grid

    check_output_paths(plot=args.plot)
    p = point_from_args(args)
    if not (args.v_min > 0 and args.v_max > args.v_min and math.isfinite(args.v_max)):
        raise ParameterError(f"need 0 < --v-min < --v-max (m/s), got {args.v_min!r}, {args.v_max!r}")
    if args.n < 3:
        raise ParameterError(f"--n must be >= 3, got {args.n}")
    refuse_large_grid("the Hopf curve", args.n, MAX_HOPF_POINTS, SECONDS_PER_POINT, args.force)
    V = np.geomspace(args.v_min, args.v_max, args.n)
    inertia = not args.quasistatic
    curve = hopf_curve(p, V, inertia=inertia, certify=args.certify)
    bautin = bautin_points(p, args.v_min, args.v_max, n=max(args.n, 1000), inertia=inertia)
    if args.plot:
        from granfric.report.plots import hopf_curve_plot
        write_files([(args.plot, hopf_curve_plot(curve, bautin, args.plot, f"Hopf curve, preset {args.preset}"))])
    if args.json:
        sys.stdout.write(dump_json(_json(curve, bautin)) + "\n")
        return 0
    print(_text(curve, bautin, args.preset))
    return 0


def _json(curve, bautin) -> dict:
    return dict(model=curve.model, inertia=curve.inertia, points=curve.points(), bautin=[b.as_dict() for b in bautin],
                excluded_V=[float(x) for x in curve.excluded_V], degenerate_reason=curve.degenerate_reason,
                units=dict(V="m/s", k_star="N/m", omega="rad/s",
                           l1="SI state coords (s [m], v [m/s], q...), unit-norm q, Re(c1)/omega",
                           l2="same normalisation, Re(c2)/omega"),
                notes=dict(l1_enclosure="rigorous [lo, hi] from ball arithmetic where certified, else null",
                           l1="the double route's value and error estimate, or where a certified enclosure "
                              "excludes it the enclosure's midpoint and half-width (l1_route says which)",
                           criticality="from l1_enclosure where certified (undecided if it contains 0), "
                                       "else the sign of the double l1 against its error estimate l1_err",
                           V_interval="Bautin point: l1 certified of opposite signs at the two ends",
                           l2_enclosure="rigorous enclosure of l2 over V_interval"))


def _text(curve, bautin, preset: str) -> str:
    kind = "inertial" if curve.inertia else "quasi-static"
    lines = [f"{kind} Hopf curve of model {curve.model!r}, preset {preset!r}: {len(curve.V)} points with a Hopf "
             f"point, {len(curve.excluded_V)} without"]
    lines += [f"  V in [{lo:.4g}, {hi:.4g}] m/s: {lab}" for lo, hi, lab in curve.segments()]
    if curve.degenerate_reason:
        lines.append(f"  degenerate: {curve.degenerate_reason}")
    lines.append(f"  labels from ball enclosures at {int(sum(curve.certified))} of {len(curve.V)} points, elsewhere "
                 "from the double route's error estimate")
    for b in bautin:
        iv = b.V_interval or (b.V, b.V)
        lines.append(f"  Bautin point: V in [{iv[0]:.17g}, {iv[1]:.17g}] m/s, k* = {b.k_star:.10g} N/m, "
                     f"omega = {b.omega:.6g} rad/s, l2 = {b.l2:.6g} +- {b.l2_err:.2g}")
    if not bautin:
        lines.append("  no Bautin point in the range")
    return "\n".join(lines)


def register(subparsers) -> None:
    """Add the ``hopf`` subcommand."""
    p = subparsers.add_parser(
        "hopf", help="criticality (l1) along the inertial Hopf curve k*(V), Bautin points (l2)",
        description="First Lyapunov coefficient along k = k*(V) (Eq. 9) for log-spaced V, its sign "
                    "(subcritical l1 > 0, supercritical l1 < 0) and the Bautin points l1 = 0 with l2. SI units.")
    add_param_args(p, model=True)
    p.add_argument("--quasistatic", action="store_true", help="the quasi-static (m = 0) Hopf curve")
    p.add_argument("--v-min", type=float, required=True, help="smallest drive velocity (m/s)")
    p.add_argument("--v-max", type=float, required=True, help="largest drive velocity (m/s)")
    p.add_argument("--n", type=int, default=400, help="number of log-spaced velocities (default 400)")
    p.add_argument("--certify", choices=("all", "auto", "none"), default="all",
                   help="where to enclose l1 in ball arithmetic: every point (default), only where the double "
                        "route's error estimate cannot decide the sign, or nowhere")
    p.add_argument("--json", action="store_true", help="one JSON object on stdout")
    p.add_argument("--force", action="store_true",
                   help=f"run more than {MAX_HOPF_POINTS} velocities (refused otherwise, with the estimated cost)")
    p.add_argument("--plot", metavar="FILE", help="write k*(V) coloured by criticality (format from suffix)")
    p.set_defaults(func=_handler)
