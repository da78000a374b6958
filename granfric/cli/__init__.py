"""Command-line interface: ``granfric SUBCOMMAND ...``.

Each subcommand lives in a module ``granfric._cli_<name>`` exposing
``register(subparsers)``, which adds its parser and sets ``func`` (a callable
taking the parsed ``argparse.Namespace`` and returning an exit status).
Errors meant for the user are raised as :class:`UsageError`, or as any other
:class:`granfric.GranfricError` (a bad parameter, model, scene; a run or a
cycle search that could not finish), and printed as one line, exit status 2.
"""
from __future__ import annotations

import argparse
import importlib
import sys

from granfric.model.errors import GranfricError

#: subcommand modules, in the order they appear in ``--help``
SUBCOMMAND_MODULES = [
    "granfric.cli.stability",   # stability, export
    "granfric.cli.hopf",        # hopf
    "granfric.cli.cycles",      # cycles
    "granfric.cli.exponents",   # lyapunov
    "granfric.cli.simulate",    # simulate, scenes, phase
    "granfric.cli.scan",        # scan run, scan plot
    "granfric.cli.report",      # report
    "granfric.cli.models",      # models
    "granfric.cli.fit",         # fit
]


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="granfric",
        description=(
            "Certified answers for spring-slider friction models given as model files (the "
            "dilatancy model of Lacombe, Zapperi & Herrmann (2000), rate-and-state laws, your "
            "own): symbolic stability analysis, Hopf normal form, periodic orbits, and direct "
            "integration with a real stick phase.  All quantities are SI units."
        ),
    )
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for modname in SUBCOMMAND_MODULES:
        importlib.import_module(modname).register(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help()
        return 2
    try:
        return int(args.func(args) or 0)
    except GranfricError as exc:
        print(f"granfric: error: {exc}", file=sys.stderr)
        return 2
    except BrokenPipeError:  # e.g. piped into head
        return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
