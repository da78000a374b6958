"""Helpers shared by the CLI subcommands."""
from __future__ import annotations

from granfric._io import atomic_write, dump_json, to_jsonable
from granfric.model.errors import GranfricError
from granfric.model.params import PARAM_INFO, PRESETS, ParameterError, Params, preset

__all__ = ["UsageError", "add_param_args", "atomic_write", "check_method", "check_output_paths", "dump_json",
           "model_params_from_args", "params_from_args", "parse_sets", "refuse_large_grid", "to_jsonable",
           "write_files"]


class UsageError(GranfricError):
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


def point_from_args(args):
    """The parameter point of ``args``: ``args.preset`` of the model ``args.model`` (the paper's model when
    not given, its :class:`Params`) with ``args.sets`` applied."""
    return model_params_from_args(args)[1] if args.model else params_from_args(args)


#: output options whose path is itself a folder (a Zarr store)
_FOLDER_OUTPUTS = ("store",)


def check_method(method: str | None, methods: tuple[str, ...] | None = None) -> str:
    """``--method`` of a run of a model (default ``auto``): one of ``methods`` (default the engine's adaptive
    steppers and the rule between them, :data:`~granfric.simulation.methods.ENGINE_ADAPTIVE`), or a
    :class:`UsageError` listing them."""
    from granfric.simulation.methods import ENGINE_ADAPTIVE

    method = method or "auto"
    allowed = ENGINE_ADAPTIVE if methods is None else methods
    if method not in allowed:
        raise UsageError(f"--method {method}: not a method of this command; use one of {', '.join(allowed)}")
    return method


def check_output_paths(**paths: str | None) -> None:
    """Refuse, before any work, an output path whose folder does not exist (it is not created).

    ``paths`` maps an option name (``plot``, ``csv``, ``store``) to the path given (None: not
    given); an output file may not be an existing folder (a ``store`` is one).

    Raises
    ------
    UsageError
        Naming the option and the missing folder.
    """
    import os

    for option, path in paths.items():
        if path is None:
            continue
        folder = os.path.dirname(os.path.abspath(path))
        if not os.path.isdir(folder):
            raise UsageError(f"--{option.replace('_', '-')} {path!r}: the folder {folder!r} does not exist "
                             "(create it first)")
        if option not in _FOLDER_OUTPUTS and os.path.isdir(path):
            raise UsageError(f"--{option.replace('_', '-')} {path!r} is a folder: give a file name")


def _duration(seconds: float) -> str:
    for unit, size in (("years", 3.156e7), ("days", 86400.0), ("hours", 3600.0), ("minutes", 60.0)):
        if seconds >= size:
            return f"about {seconds / size:.3g} {unit}"
    return f"about {seconds:.3g} s"


def refuse_large_grid(what: str, n_points: int, limit: int, seconds_per_point: float, force: bool,
                      shape: str = "") -> None:
    """Refuse, before any work, a grid of more than ``limit`` points unless ``force``: one line with its size
    and the estimated cost (``n_points * seconds_per_point`` CPU seconds)."""
    if n_points <= limit or force:
        return
    cost = n_points * seconds_per_point
    raise UsageError(f"{what} of {n_points:.3g} points{f' ({shape})' if shape else ''} is beyond the limit of "
                     f"{limit:.3g} points: estimated {cost:.2g} CPU s ({_duration(cost)}) at "
                     f"{seconds_per_point:g} s per point; pass --force to run it anyway")


def write_files(files: list[tuple[str, bytes | str]]) -> None:
    """Write each ``(path, data)`` atomically; an unwritable path is a :class:`UsageError` naming it."""
    for path, data in files:
        try:
            atomic_write(path, data)
        except OSError as exc:
            raise UsageError(f"cannot write {path!r}: {exc.strerror or exc}") from None
