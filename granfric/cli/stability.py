"""``granfric stability`` and ``granfric export``."""
from __future__ import annotations

import math

from granfric.cli.common import add_param_args, dump_json
from granfric.model.params import paper_model_name

__all__ = ["register"]

def _fmt(v, unit=""):
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return "—"
    return f"{v:.6g} {unit}".rstrip()


#: how each route to k* is named in the table
_ROUTES = {"symbolic": "symbolic Hurwitz determinants", "numeric": "numeric: bisection on numpy eigenvalues"}


def _route(route: str | None) -> str:
    return f"   ({_ROUTES[route]})" if route in _ROUTES else ""


def _l1_line(r: dict) -> str:
    enc = r["l1_enclosure"]
    if enc is not None and all(map(math.isfinite, enc)):
        return (f"first Lyapunov coefficient l1 at k*         in [{enc[0]:.10g}, {enc[1]:.10g}] "
                f"({r['criticality']}; ball arithmetic, double route {_fmt(r['l1'])})")
    return f"first Lyapunov coefficient l1 at k*         = {_fmt(r['l1'])} ({r['criticality']})"


def _table(r: dict) -> str:
    units, m = r["units"], r["model"]
    lines = [f"model {m['name']!r} ({m['reference']}); parameters (SI):"]
    lines += [f"  {n:<6} = {_fmt(v, units[n])}" for n, v in r["params"].items()]
    lines += [f"{'inertial' if m['inertia'] else 'quasi-static (m = 0)'}; "
              f"{'can stick' if m['can_stick'] else 'cannot stick: F(0, q) is not finite'}",
              f"steady sliding ({m['steady_state']}): "
              + "   ".join(f"{n} = {_fmt(v)}" for n, v in r["fixed_point"].items()),
              f"critical stiffness k* (with inertia)         = {_fmt(r['k_star'], 'N/m')}"
              + _route(m["k_star_route"] if m["inertia"] else None),
              f"critical stiffness k* (quasi-static)         = {_fmt(r['k_star_quasistatic'], 'N/m')}"
              + _route(m["k_star_route_quasistatic"]),
              f"Hopf angular frequency at k*                = {_fmt(r['omega'], 'rad/s')}"]
    if not r["hopf"]["exists"]:
        lines.append(f"  note: {r['hopf']['reason']}")
    if r["l1"] is not None:
        lines.append(_l1_line(r))
    if r["bautin_distance"] is not None:
        lines.append(f"  nearest Bautin point at relative distance {r['bautin_distance']:.3g} in V")
    lines += [f"steady friction F_c                         = {_fmt(r['F_c'], 'N')}",
              f"slope dF_c/dV                               = {_fmt(r['dFc_dV'], 'kg/s')}",
              "eigenvalues at the given k (1/s): " + ", ".join(f"{re:.6g}{im:+.6g}j" for re, im in r["eigenvalues"]),
              f"steady sliding at k = {r['params']['k']:g} N/m: {'STABLE' if r['stable'] else 'UNSTABLE'}"]
    if r["criticality_note"]:
        lines.append(f"  note: {r['criticality_note']}")
    return "\n".join(lines)


def _stability(args) -> int:
    from granfric.analysis.stability import stability_report
    from granfric.cli.common import point_from_args

    r = stability_report(point_from_args(args))
    print(dump_json(r) if args.json else _table(r))
    return 0


#: values of ``granfric export --format``: the export formats and ``all`` (the text formats)
EXPORT_CHOICES = ("latex", "python", "json", "pdf", "all")


def _export(args) -> int:
    from granfric.cli.common import UsageError
    from granfric.model.export import FORMATS, ExportError, export

    for f in FORMATS if args.format == "all" else (args.format,):
        try:
            print(export(f, args.out, args.model or paper_model_name(False)))
        except ExportError as exc:
            raise UsageError(str(exc)) from None
    return 0


def register(sub) -> None:
    ps = sub.add_parser(
        "stability", help="fixed point, critical stiffness k*, Hopf frequency, friction, eigenvalues",
        description="Linear stability of the steady-sliding state at the given parameters (all SI). "
                    "k* is the critical spring stiffness, with inertia and without (the paper's model: Eqs. 9 and "
                    "10; its Eqs. 8, 11 and 12, the latter corrected, are the steady state, F_c and dF_c/dV): the "
                    "steady state is stable for k > k*.  With --model, the same for any friction law "
                    "(granfric models lists the built-in ones).")
    add_param_args(ps, model=True)
    ps.add_argument("--json", action="store_true",
                    help="print one JSON object (stable keys, SI units, null = undefined; l1_enclosure is a "
                         "rigorous [lo, hi], criticality is certified from it or 'undecided')")
    ps.set_defaults(func=_stability)
    pe = sub.add_parser("export", help="write every derived closed form of a model as LaTeX, PDF, Python or JSON",
                        description="Write the closed forms of a model (steady sliding, Jacobian, characteristic "
                                    "polynomial, Hurwitz determinants, k*, steady friction, ...) as "
                                    "<model>_closed_forms.<ext>; for the paper's model files also its own "
                                    "derivation in its four variants, the dimensionless form and the erratum.  "
                                    "'pdf' compiles the LaTeX with pdflatex (Debian: apt-get install "
                                    "texlive-latex-base); 'all' writes the text formats (latex, python, json).")
    pe.add_argument("--format", choices=EXPORT_CHOICES, default="all",
                    help="latex, pdf, python, json, or all text formats (default: %(default)s)")
    pe.add_argument("--out", default="derivations/out", metavar="DIR", help="output directory (default: %(default)s)")
    pe.add_argument("--model", metavar="NAME_OR_PATH",
                    help="a built-in model (granfric models lists them) or a model file (TOML); "
                         f"default: the paper's model, {paper_model_name(False)}")
    pe.set_defaults(func=_export)
