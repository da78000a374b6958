"""``granfric lyapunov``: the Lyapunov exponents (1/s) of the attractor of a model file, and what they say."""
from __future__ import annotations

import math
import sys

from granfric.cli.common import add_param_args, check_output_paths, dump_json, model_params_from_args, write_files

__all__ = ["register"]

#: the model file when --model is not given: the paper's model as a file
DEFAULT_MODEL = "lzh"


def _json(args, res) -> dict:
    finite = [float(x) if math.isfinite(x) else None for x in res.exponents]
    return {"model": res.model.name, "preset": args.preset, "params": dict(res.params),
            "exponents": finite, "errors": [float(e) for e in res.errors],
            "minus_infinity": [i for i, x in enumerate(res.exponents) if x == -math.inf],
            "zero_tolerances": [float(x) for x in res.zero_tolerances()], "classification": res.classify(),
            "resolved": [bool(r) for r in res.resolved], "singular": res.singular,
            "t_settle": res.t_settle, "t_total": res.t_total, "tau": res.tau, "intervals": int(res.t.size),
            "start_state": dict(zip(res.names, map(float, res.y_start))), "method": res.method, "rtol": res.rtol,
            "units": {"exponents": "1/s", "errors": "1/s", "zero_tolerances": "1/s", "t_settle": "s",
                      "t_total": "s", "tau": "s"}}


def _print(args, res) -> None:
    print(f"Lyapunov exponents (1/s) of model {res.model.name!r}, preset {args.preset!r}: settled {res.t_settle:g} s, "
          f"then {res.t.size} intervals of tau = {res.tau:g} s ({res.method}, rtol {res.rtol:g})")
    tol = res.zero_tolerances()
    for i, (lam, err) in enumerate(zip(res.exponents, res.errors)):
        note = "" if res.resolved[i] else "  (not resolved: a stretch per interval below the run's accuracy)"
        if lam == -math.inf:
            print(f"  lambda_{i + 1} = -inf  (a stuck phase zeroes the v row: exact){note}")
        else:
            print(f"  lambda_{i + 1} = {lam:+.6g} +- {err:.2g}  (zero if |lambda| <= {tol[i]:.2g}){note}")
    print(f"  classification: {res.classify()} (an exponent is zero within 3 errors; steady: all negative, "
          "periodic: one zero, quasi-periodic: two, chaotic: a positive one)")


def _plot(args, res) -> bytes:
    import io

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 4.5))
    for i in range(res.running.shape[1]):
        y = res.running[:, i]
        if math.isfinite(res.exponents[i]):
            ax.plot(res.t, y, label=f"$\\lambda_{i + 1}$ = {res.exponents[i]:.4g} 1/s")
    ax.axhline(0.0, color="0.5", lw=0.8)
    ax.set_xscale("log")
    ax.set_xlabel("time after settling (s)")
    ax.set_ylabel("running estimate (1/s)")
    ax.set_title(f"{res.model.name}, {args.preset}: Lyapunov exponents ({res.classify()})")
    ax.legend()
    buf = io.BytesIO()
    fig.savefig(buf, format=args.plot.rsplit(".", 1)[-1] if "." in args.plot else "png", dpi=120)
    plt.close(fig)
    return buf.getvalue()


def _handler(args) -> int:
    from granfric.cycles.exponents import lyapunov_exponents

    check_output_paths(plot=args.plot)
    if args.model is None:
        args.model = DEFAULT_MODEL
    model, p = model_params_from_args(args)
    res = lyapunov_exponents(model, p, t_settle=args.t_settle, t_total=args.t_total, tau=args.tau,
                             method=args.method, rtol=args.rtol, n=args.n)
    if args.plot:
        write_files([(args.plot, _plot(args, res))])
    if args.json:
        sys.stdout.write(dump_json(_json(args, res)) + "\n")
    else:
        _print(args, res)
    return 0


def register(subparsers) -> None:
    """Add the ``lyapunov`` subcommand."""
    c = subparsers.add_parser(
        "lyapunov", help="Lyapunov exponents (1/s) of the attractor of a model file: steady, periodic, chaotic",
        description="The Lyapunov exponents (1/s: the mean rates at which nearby trajectories separate) of the "
                    "attractor a model file's run settles on: settle --t-settle s from perturbed steady sliding, "
                    "then the state transition matrix of the hybrid flow (variational equations, saltation jumps "
                    "at stick and release) over intervals of --tau s, re-orthonormalised by QR (Benettin et al. "
                    "1980), until --t-total s.  A stuck phase collapses one direction: a stick-slip attractor "
                    "has one exponent -inf.  Not the Lyapunov coefficients l1, l2 of the Hopf normal form: for "
                    "those see granfric hopf.  SI units.")
    add_param_args(c, model=True)
    c.add_argument("--t-settle", type=float, default=20.0, metavar="T",
                   help="time to settle onto the attractor (s, default 20)")
    c.add_argument("--t-total", type=float, default=120.0, metavar="T",
                   help="total time, settling included (s, default 120)")
    c.add_argument("--tau", type=float, default=0.1, metavar="T",
                   help="re-orthonormalisation interval (s, default 0.1); short enough that the strongest "
                        "contraction per interval stays above the tolerance")
    c.add_argument("--n", type=int, default=None, help="number of leading exponents (default all)")
    c.add_argument("--method", default="auto", help="the engine's stepper (default auto)")
    c.add_argument("--rtol", type=float, default=1e-9, help="relative tolerance (default 1e-9)")
    c.add_argument("--json", action="store_true", help="one JSON object on stdout (SI units; -inf as null, "
                                                       "listed in minus_infinity)")
    c.add_argument("--plot", metavar="FILE", help="draw the running estimates against time to FILE")
    c.set_defaults(func=_handler)
