"""Helpers shared by the CLI subcommands."""
from __future__ import annotations

from granfric._io import atomic_write, dump_json, to_jsonable
from granfric.model.params import PARAM_INFO, PRESETS, ParameterError, Params, preset

__all__ = ["UsageError", "add_param_args", "atomic_write", "dump_json", "model_params_from_args", "params_from_args",
           "parse_sets", "to_jsonable", "write_files"]


class UsageError(Exception):
    """A user error: printed as ``granfric: error: ...``, exit status 2."""


def parse_sets(items: list[str] | None, units: dict[str, str] | None = None) -> dict[str, float]:
    """Parse ``--set NAME=VALUE`` strings into ``{name: float}`` (SI).

    ``units`` maps the valid names to their units (default: the built-in model's parameters).

    Raises
    ------
    ParameterError
        For a malformed item, an unknown name (lists the valid ones) or a value that
        is not a finite number.
    """
    if units is None:
        units = {n: info[0] for n, info in PARAM_INFO.items()}
    out: dict[str, float] = {}
    for item in items or []:
        name, sep, raw = item.partition("=")
        name = name.strip()
        if not sep or not name or not raw.strip():
            raise ParameterError(f"malformed --set {item!r}: expected NAME=VALUE, e.g. --set V=110e-6")
        if name not in units:
            raise ParameterError(f"unknown parameter {name!r} in --set; valid parameters: {', '.join(units)}")
        try:
            val = float(raw)
        except ValueError:
            raise ParameterError(
                f"--set {name}={raw!r}: value must be a number in {units[name]}") from None
        out[name] = val
    return out


def add_param_args(parser, preset_required: bool = True, model: bool = False) -> None:
    """Add the ``PRESET`` positional and ``--set NAME=VALUE`` options (and ``--model`` if asked) to ``parser``."""
    parser.add_argument("preset", metavar="PRESET",
                        help=f"parameter set: {', '.join(f'{n} ({src})' for n, (_p, src) in PRESETS.items())}"
                             + ("; with --model, one of that model's presets" if model else ""))
    if model:
        parser.add_argument("--model", metavar="NAME_OR_PATH",
                            help="a built-in model (granfric models lists them) or a model file (TOML); "
                                 "default: the paper's model with its presets")
    parser.add_argument("--set", dest="sets", action="append", default=[], metavar="NAME=VALUE",
                        help="override a parameter, SI units (repeatable), e.g. --set V=110e-6 --set m=0; "
                             f"names: {', '.join(f'{n} [{u[0]}]' for n, u in PARAM_INFO.items())}")


def params_from_args(args) -> Params:
    """The :class:`Params` named by ``args.preset`` with ``args.sets`` applied."""
    return preset(args.preset, **parse_sets(args.sets))


def model_params_from_args(args):
    """``(model, values)``: the model of ``args.model`` and its preset ``args.preset`` with ``args.sets`` applied."""
    from granfric.model.catalog import load_model

    model = load_model(args.model)
    units = {p.name: p.unit for p in model.all_parameters}
    return model, model.values(args.preset, **parse_sets(args.sets, units))


def write_files(files: list[tuple[str, bytes | str]]) -> None:
    """Write each ``(path, data)`` atomically; an unwritable path is a :class:`UsageError` naming it."""
    for path, data in files:
        try:
            atomic_write(path, data)
        except OSError as exc:
            raise UsageError(f"cannot write {path!r}: {exc.strerror or exc}") from None
