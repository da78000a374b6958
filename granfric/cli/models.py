"""``granfric models``: the built-in friction models, and the model file of one to copy and edit."""
from __future__ import annotations

__all__ = ["register"]


def _handler(args) -> int:
    from granfric.model.catalog import builtin_models, load_model

    if args.show:
        print(load_model(args.show).source, end="")
        return 0
    rows = []
    for name in builtin_models():
        model = load_model(name)
        stick = "sticks" if model.can_stick else "cannot stick"
        rows.append((name, ", ".join(model.state), ", ".join(model.presets), stick, model.summary))
    width = max(len(r[0]) for r in rows)
    for name, state, presets, stick, summary in rows:
        print(f"{name:<{width}}  state ({state}); presets: {presets}; {stick}\n{'':<{width}}  {summary}")
    print("\nshow one as TOML to copy and edit: granfric models --show NAME; use it or your file with "
          "--model NAME_OR_PATH on stability, hopf and simulate")
    return 0


def register(subparsers) -> None:
    """Add the ``models`` subcommand."""
    p = subparsers.add_parser(
        "models", help="list the built-in friction models, or print one as a model file (TOML)",
        description="A model is a friction law F(v, q) with the evolution laws of its state variables q, "
                    "its parameters (unit, value, range) and presets, written as a TOML file. Without "
                    "arguments, list the built-in models; with --show, print one to copy and edit.")
    p.add_argument("--show", metavar="NAME", help="print the model file of the built-in model NAME")
    p.set_defaults(func=_handler)
