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

Reported: each parameter with its 1-sigma error from the Jacobian at the optimum (the compiled parameter
sensitivities of the forward model, scaled by the residual variance), the correlation matrix, the residual RMS,
AIC and BIC, and for several --model a comparison table (lowest AIC first).  A parameter the data do not
constrain is listed as undetermined (infinite error).  A fit whose optimiser did not meet its tolerances
says so (converged: no).

Also reported for each fit: the critical stiffness k_c of the fitted law (granfric's Hopf stiffness of the
model file at each load-point velocity; for a one-state law also the quasi-static Ruina formula
sigma (b - a)/Dc), k/k_c with its error from the covariance and the verdict (stable steady sliding, or the
machine would stick-slip); and a model-free a - b from the steady friction levels at the end of the
segments before and after each step, (mu_ss2 - mu_ss1)/ln(V2/V1), against the fitted a - b.

--profile [NAME ...] profiles the likelihood of the named fitted parameters (all without names): each is
held on a grid (--profile-points, default 9) of 5 linear errors on each side or to its bounds, the others
re-optimised; Delta chi^2 (scaled by the residual variance) gives 68 % and 95 % intervals (Delta chi^2 = 1,
3.84), or "unbounded" where the profile stays flat to the end of the grid, and whether the linear error is
trustworthy (both half-widths within 20 % of it).  With --plot the profiles go to FILE's stem +
".profiles" + its suffix.  --per-step mu0|trend fits several steps of one run jointly with an offset of
mu on each segment after the first, or a slope of mu in the load-point displacement on each segment.

--mcmc samples the Bayesian posterior of the fitted parameters with emcee (pip install emcee, or
pip install 'granfric[fit]'): the affine-invariant ensemble sampler (Goodman and Weare 2010; Foreman-Mackey
et al. 2013) on the same compiled forward model, --walkers walkers (default 24) for --steps steps each
(default 600, of which the first --burn, default 200, are discarded), --seed fixing the start and the moves.
The likelihood is Gaussian in the weighted residuals with the noise variance marginalised (a 1/sigma prior:
ln p = -(n/2) ln RSS); the prior is flat inside the model file's parameter ranges (the fit's bounds); the
walkers start in a ball of 0.3 linear errors around the optimum.  Reported per parameter: the median, the
16-84 % and 2.5-97.5 % quantiles against the linear error, emcee's integrated autocorrelation time (with a
warning when the kept chain is shorter than 50 of them), the acceptance fraction and the correlation of the
samples.  With --plot the corner plot (marginals, pair histograms, the optimum and its linear 1-sigma
ellipses) goes to FILE's stem + ".corner" + its suffix.  Each walker step is one forward run (20 ms on
the basalt run, measured on a 2-core machine): the defaults cost 14,400 runs.  A progress bar is shown
when stderr is a terminal.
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


def _fixes_for(model, values: dict[str, float], detrend: bool, per_step: str, n_seg: int) -> dict[str, float]:
    from granfric.fitting.forward import lab_parameters

    names = {p.name for p in lab_parameters(model, detrend, per_step, n_seg)}
    return {n: v for n, v in values.items() if n in names}


def _check_fix_names(models, values: dict[str, float], detrend: bool, per_step: str, n_seg: int) -> None:
    from granfric.fitting.forward import lab_parameters

    known = set().union(*({p.name for p in lab_parameters(m, detrend, per_step, n_seg)} for m in models))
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


def _print_extras(extra: dict) -> None:
    """The profiles, the machine's stability and the model-free a - b of one fit."""
    if extra.get("profiles"):
        print("  profile likelihoods (Delta chi^2 = 1 / 3.84):")
        for p in extra["profiles"].values():
            print(f"    {p.describe()}")
        bad = [n for n, p in extra["profiles"].items() if not p.determined]
        if bad:
            print(f"  not determined by the data (flat profile): {', '.join(bad)}")
    if extra.get("posterior") is not None:
        for line in extra["posterior"].describe():
            print(f"  {line}")
    stab = extra.get("stability")
    print(f"  stability: {stab.describe()}" if stab is not None else f"  stability: {extra['stability_error']}")
    check = extra["a_minus_b"]
    if check is None:
        print(f"  model-free a - b: {extra['a_minus_b_error']}")
        return
    fitted = check["fitted"]
    if fitted is not None:
        err = "?" if fitted["error"] is None else f"{fitted['error']:.2g}"
        print(f"  a - b fitted {fitted['value']:.5f} +- {err}; model-free from the steady levels:")
    for row in check["steps"]:
        amb, t = row["a_minus_b"], row["t"]["value"]
        diff = row.get("difference_in_errors")
        tail = "" if diff is None else f" ({diff:+.2f} combined errors from the fit)"
        print(f"    step at {t:.6g} s ({row['V1']['value']:.4g} -> {row['V2']['value']:.4g} um/s): "
              f"{amb['value']:.5f} +- {amb['error']:.2g}{tail}")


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


def _extras(r, args) -> dict:
    """Profiles (when asked), the machine's stability and the model-free a - b of the fit ``r``."""
    from granfric.fitting.modelfree import compare_a_minus_b
    from granfric.fitting.profile import profile
    from granfric.fitting.stability import machine_stability
    from granfric.model.errors import GranfricError

    out: dict = {"profiles": None, "stability": None, "a_minus_b": None, "posterior": None}
    if args.profile is not None:
        names = [n for n in args.profile if n in r.free] if args.profile else None
        out["profiles"] = profile(r, names, n=args.profile_points)
    if args.mcmc:
        out["posterior"] = _posterior(r, args)
    try:
        out["stability"] = machine_stability(r)
    except GranfricError as exc:
        out["stability_error"] = f"not computed: {exc}"
    try:
        out["a_minus_b"] = compare_a_minus_b(r)
    except GranfricError as exc:
        out["a_minus_b_error"] = f"not computed: {exc}"
    return out


def _posterior(r, args):
    import sys

    from granfric.fitting.posterior import posterior

    return posterior(r, walkers=args.walkers, steps=args.steps, burn=args.burn, seed=args.seed,
                     progress=sys.stderr.isatty())


def _extras_dict(extra: dict) -> dict:
    prof = extra["profiles"]
    stab = extra["stability"]
    post = extra.get("posterior")
    return {"posterior": None if post is None else post.as_dict(),
            "profiles": None if prof is None else {n: p.as_dict() for n, p in prof.items()},
            "not_determined_by_profile": None if prof is None else [n for n, p in prof.items() if not p.determined],
            "stability": stab.as_dict() if stab is not None else {"error": extra.get("stability_error")},
            "a_minus_b_check": extra["a_minus_b"] or {"error": extra.get("a_minus_b_error")}}


def _check_profile_names(models, names: list[str] | None, args, n_seg: int) -> None:
    from granfric.fitting.forward import lab_parameters

    if not names:
        return
    known = set().union(*({p.name for p in lab_parameters(m, args.detrend, args.per_step, n_seg)} for m in models))
    for name in names:
        if name not in known:
            raise ParameterError(f"--profile {name}: no model given has this parameter; "
                                 f"their parameters: {', '.join(sorted(known))}")
    if args.profile_points < 3 or args.profile_points % 2 == 0:
        raise ParameterError(f"--profile-points {args.profile_points}: need an odd number >= 3")


def _check_mcmc(args) -> None:
    """emcee installed and the chain's sizes valid, before any fit is made (``--mcmc``)."""
    if not args.mcmc:
        return
    from granfric.fitting.posterior import require_emcee

    require_emcee()
    for flag, value, least in (("--walkers", args.walkers, 2), ("--steps", args.steps, 2), ("--burn", args.burn, 0)):
        if value < least:
            raise ParameterError(f"{flag} {value}: need an integer >= {least}")
    if args.burn >= args.steps - 1:
        raise ParameterError(f"--burn {args.burn}: need fewer than --steps - 1 = {args.steps - 1}")


def _figures(args, results, extras) -> list[tuple[str, bytes | str]]:
    if not args.plot:
        return []
    from granfric.fitting.plot import plot_fits, plot_profiles

    stem, dot, fmt = args.plot.rpartition(".")
    if not dot or fmt not in ("png", "pdf", "svg"):
        raise UsageError(f"--plot {args.plot!r}: give a .png, .pdf or .svg file")
    files: list[tuple[str, bytes | str]] = [(args.plot, plot_fits(results, fmt))]
    profiled = [(r.model, e["profiles"]) for r, e in zip(results, extras) if e["profiles"]]
    if profiled:
        files.append((f"{stem}.profiles.{fmt}", plot_profiles(profiled, fmt)))
    sampled = [(r, e["posterior"]) for r, e in zip(results, extras) if e.get("posterior") is not None]
    for r, post in sampled:
        from granfric.fitting.plot import plot_corner

        name = f"{stem}.corner.{fmt}" if len(sampled) == 1 else f"{stem}.corner.{r.model}.{fmt}"
        files.append((name, plot_corner(post, r.covariance, f"{r.model} on {r.data}: posterior", fmt)))
    return files


def _handler(args) -> int:
    from granfric.fitting.labdata import load_velocity_step
    from granfric.fitting.lsq import fit
    from granfric.fitting.steps import find_steps
    from granfric.model.catalog import load_model

    check_output_paths(plot=args.plot)
    _check_mcmc(args)
    if args.plot and args.plot.rpartition(".")[2] not in ("png", "pdf", "svg"):
        raise UsageError(f"--plot {args.plot!r}: give a .png, .pdf or .svg file")
    fixes = _parse_fix(args.fix)
    models = [load_model(m) for m in (args.model or ["rate-state-ageing"])]
    data = load_velocity_step(args.data)
    segments = find_steps(data.t, data.displacement)
    n_seg = len(segments.V)
    _check_fix_names(models, fixes, args.detrend, args.per_step, n_seg)
    _check_profile_names(models, args.profile, args, n_seg)
    results = [fit(data, m, fix=_fixes_for(m, fixes, args.detrend, args.per_step, n_seg), detrend=args.detrend,
                   per_step=args.per_step, segments=segments) for m in models]
    extras = [_extras(r, args) for r in results]
    write_files(_figures(args, results, extras))
    comparison = _comparison(results)
    if args.json:
        fits = [{**r.as_dict(), **_extras_dict(e)} for r, e in zip(results, extras)]
        print(dump_json({"data": data.name, "source": data.source, "n": len(data),
                         "fits": fits, "comparison": comparison}))
        return 0
    print(f"data {data.name!r} ({len(data)} samples; {data.source})")
    steps = ", ".join(f"{v:.4g} um/s from t = {t:.6g} s" for t, v in zip(segments.t, segments.V))
    print(f"load point: {steps} (displacement rms about the fit {segments.rms:.3g} um)\n")
    for r, e in zip(results, extras):
        _print_fit(r)
        _print_extras(e)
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
    p.add_argument("--per-step", choices=("none", "mu0", "trend"), default="none",
                   help="several steps fitted jointly (shared law parameters and k) with an offset of mu on each "
                        "segment after the first (mu0), a slope of mu in the load-point displacement on each "
                        "segment (trend), or neither (none, the default)")
    p.add_argument("--profile", nargs="*", metavar="NAME",
                   help="profile likelihoods of the named fitted parameters (every fitted one without names)")
    p.add_argument("--profile-points", type=int, default=9, metavar="N",
                   help="grid points of each profile, the optimum included (odd, default 9)")
    p.add_argument("--mcmc", action="store_true",
                   help="sample the posterior of the fitted parameters with emcee (needs pip install emcee)")
    p.add_argument("--walkers", type=int, default=24, metavar="N",
                   help="MCMC walkers (even, at least twice the fitted parameters; default 24)")
    p.add_argument("--steps", type=int, default=600, metavar="N",
                   help="MCMC steps of each walker, the burn-in included (default 600)")
    p.add_argument("--burn", type=int, default=200, metavar="N", help="MCMC steps discarded first (default 200)")
    p.add_argument("--seed", type=int, default=0, metavar="N", help="seed of the MCMC start and moves (default 0)")
    p.add_argument("--json", action="store_true", help="print the results as one JSON object")
    p.add_argument("--plot", metavar="FILE", help="write data, fits and residuals to FILE (.png, .pdf, .svg); "
                   "with --profile also FILE.profiles.EXT, with --mcmc FILE.corner.EXT")
    p.set_defaults(func=_handler)
