"""``granfric fit DATA --model M [--model M2 ...]``: fit friction laws to a laboratory velocity step."""
from __future__ import annotations

from granfric.cli.common import UsageError, check_output_paths, dump_json, write_files
from granfric.model.params import ParameterError

__all__ = ["register"]

DESCRIPTION = """\
Fit one or more friction laws (model files) to a laboratory velocity-step run by weighted least squares.

DATA is a bundled run (sepiolite, basalt: real velocity steps, MIT licence, see granfric/fitting/data/README.md)
or a tab-separated file with a header row and the columns Time(s), Displ(microns) (the load point),
Friction and optionally the normal stress (MPa).  The velocity steps are found from Displ against Time
(a continuous piecewise-linear fit).  The forward model is the model file's spring-slider driven by that
load-point history, from steady sliding at the first velocity, in the experimentalist's units: friction mu,
stiffness k in 1/um (mu per um of load-point displacement), lengths (Dc) in um, velocities in um/s; mu0 is
the steady friction at the first velocity.  Fitted by default: every parameter of the model except sigma
and V0 (for the rate-and-state laws a, b, Dc, mu0), and k; --fix holds any of them.

Reported: each parameter with its 1-sigma error from the Jacobian at the optimum (finite differences of
the compiled forward model, scaled by the residual variance), the correlation matrix, the residual RMS,
AIC and BIC, and for several --model a comparison table (lowest AIC first).  A parameter the data do not
constrain is listed as undetermined (infinite error).  A fit whose optimiser did not meet its tolerances
says so (converged: no).
"""


def _parse_fix(items: list[str]) -> dict[str, float]:
    out: dict[str, float] = {}
    for item in items:
        name, sep, raw = item.partition("=")
        try:
            out[name.strip()] = float(raw)
        except ValueError:
            raise ParameterError(f"--fix {item!r}: expected NAME=VALUE in lab units, e.g. --fix k=0.01") from None
        if not sep or not name.strip():
            raise ParameterError(f"--fix {item!r}: expected NAME=VALUE in lab units, e.g. --fix k=0.01")
    return out


def _fixes_for(model, values: dict[str, float], detrend: bool) -> dict[str, float]:
    from granfric.fitting.forward import lab_parameters

    names = {p.name for p in lab_parameters(model, detrend)}
    return {n: v for n, v in values.items() if n in names}


def _check_fix_names(models, values: dict[str, float], detrend: bool) -> None:
    from granfric.fitting.forward import lab_parameters

    known = set().union(*({p.name for p in lab_parameters(m, detrend)} for m in models))
    for name in values:
        if name not in known:
            raise ParameterError(f"--fix {name}: no model given has this parameter; "
                                 f"their parameters: {', '.join(sorted(known))}")


def _fmt(x: float | None) -> str:
    return "fixed" if x is None else ("inf" if x == float("inf") else f"{x:.3g}")


def _print_fit(r) -> None:
    state = "converged" if r.converged else "NOT CONVERGED"
    print(f"model {r.model!r} on {r.data!r}: {state} ({r.message}), {r.n_forward} forward runs, "
          f"{r.seconds:.3g} s")
    for n in r.values:
        err = r.errors.get(n)
        print(f"  {n:<8} = {r.values[n]:<12.6g} +- {_fmt(err):<8} {r.units[n]}")
    print(f"  residual rms {r.rms:.4g} (friction), n = {r.n}, AIC {r.aic:.2f}, BIC {r.bic:.2f}")
    if r.undetermined:
        print(f"  not determined by the data: {', '.join(r.undetermined)}")
    if r.at_bound:
        print(f"  on a bound of its range: {', '.join(r.at_bound)}")
    print(f"  halving the slider mass ({r.mass:g} kg) changes the fitted mu by at most {r.mass_effect:.2g}")
    print("  correlation (" + ", ".join(r.free) + "):")
    for n, row in zip(r.free, r.correlation):
        print(f"    {n:<8}" + " ".join(f"{c:6.2f}" for c in row))


def _comparison(results) -> list[dict]:
    best = min(r.aic for r in results)
    rows = sorted(results, key=lambda r: r.aic)
    return [{"model": r.model, "n_free": len(r.free), "rms": r.rms, "aic": r.aic, "bic": r.bic,
             "delta_aic": r.aic - best, "converged": r.converged} for r in rows]


def _print_comparison(rows: list[dict]) -> None:
    width = max(len(r["model"]) for r in rows)
    print(f"\n{'model':<{width}}  free  rms (mu)    AIC          BIC          dAIC      converged")
    for r in rows:
        print(f"{r['model']:<{width}}  {r['n_free']:>4}  {r['rms']:<10.4g}  {r['aic']:<11.2f}  {r['bic']:<11.2f}  "
              f"{r['delta_aic']:<8.2f}  {'yes' if r['converged'] else 'no'}")


def _handler(args) -> int:
    from granfric.fitting.labdata import load_velocity_step
    from granfric.fitting.lsq import fit
    from granfric.fitting.steps import find_steps
    from granfric.model.catalog import load_model

    check_output_paths(plot=args.plot)
    fixes = _parse_fix(args.fix)
    models = [load_model(m) for m in (args.model or ["rate-state-ageing"])]
    _check_fix_names(models, fixes, args.detrend)
    data = load_velocity_step(args.data)
    segments = find_steps(data.t, data.displacement)
    results = [fit(data, m, fix=_fixes_for(m, fixes, args.detrend), detrend=args.detrend, segments=segments)
               for m in models]
    files: list[tuple[str, bytes | str]] = []
    if args.plot:
        from granfric.fitting.plot import plot_fits

        fmt = args.plot.rsplit(".", 1)[-1] if "." in args.plot else "png"
        if fmt not in ("png", "pdf", "svg"):
            raise UsageError(f"--plot {args.plot!r}: give a .png, .pdf or .svg file")
        files.append((args.plot, plot_fits(results, fmt)))
    write_files(files)
    comparison = _comparison(results)
    if args.json:
        print(dump_json({"data": data.name, "source": data.source, "n": len(data),
                         "fits": [r.as_dict() for r in results], "comparison": comparison}))
        return 0
    print(f"data {data.name!r} ({len(data)} samples; {data.source})")
    steps = ", ".join(f"{v:.4g} um/s from t = {t:.6g} s" for t, v in zip(segments.t, segments.V))
    print(f"load point: {steps} (displacement rms about the fit {segments.rms:.3g} um)\n")
    for r in results:
        _print_fit(r)
    if len(results) > 1:
        _print_comparison(comparison)
    return 0


def register(subparsers) -> None:
    """Add the ``fit`` subcommand."""
    import argparse

    p = subparsers.add_parser("fit", help="fit friction laws to a laboratory velocity step (lab units)",
                              description=DESCRIPTION, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("data", metavar="DATA", help="a bundled run (sepiolite, basalt) or a tab-separated file")
    p.add_argument("--model", action="append", metavar="NAME_OR_PATH",
                   help="a model file or built-in model (repeatable; default rate-state-ageing)")
    p.add_argument("--fix", action="append", default=[], metavar="NAME=VALUE",
                   help="hold a parameter at a value in lab units (repeatable), e.g. --fix k=0.01 (1/um), "
                        "--fix Dc=10 (um)")
    p.add_argument("--detrend", action="store_true",
                   help="fit a linear trend of mu in the load-point displacement too (trend, 1/um)")
    p.add_argument("--json", action="store_true", help="print the results as one JSON object")
    p.add_argument("--plot", metavar="FILE", help="write data, fits and residuals to FILE (.png, .pdf, .svg)")
    p.set_defaults(func=_handler)
