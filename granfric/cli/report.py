"""``granfric report``: the main job (``make demo``)."""
from __future__ import annotations

import sys

__all__ = ["register"]


def _report(args) -> int:
    from granfric.report.build import NotebookError, build_report

    try:
        index = build_report(args.out, figures=not args.no_figures, notebooks=args.notebooks, quick=args.quick,
                             progress=sys.stderr.isatty() and not args.quiet,
                             log=(lambda *_: None) if args.quiet else (lambda msg: print(msg, flush=True)))
    except NotebookError as exc:
        print(f"granfric report: {exc}", file=sys.stderr)
        return 1
    print(f"report written: {index.with_suffix('.html')} (and {index.name} beside it)")
    return 0


def register(sub) -> None:
    p = sub.add_parser(
        "report", help="build the report, index.html: derivations, equation checks, stability, Hopf, figures",
        description="Build the report on the paper's default parameters as one self-contained page, "
                    "index.html, with markdown files beside it: closed forms (LaTeX, Python, JSON), the printed "
                    "equations checked against the derivation, the stability of every preset, the Hopf normal "
                    "form, every figure of the paper, the phase diagrams against k*(V) and what accuracy costs. "
                    "Exit status 1 when a notebook fails to execute (the report is written all the same).")
    p.add_argument("--out", default="report", metavar="DIR", help="output directory (default: %(default)s)")
    p.add_argument("--no-figures", action="store_true", help="skip the figures (fast)")
    p.add_argument("--notebooks", action="store_true",
                   help="execute the notebooks (they are rendered to HTML beside index.html in any case)")
    p.add_argument("--quick", action="store_true",
                   help="coarse phase grids, fewer work-precision runs, notebooks not executed (for tests)")
    p.add_argument("--quiet", action="store_true", help="print only the final line")
    p.set_defaults(func=_report)
