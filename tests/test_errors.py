"""One exception hierarchy: every error class granfric defines derives from :class:`granfric.GranfricError`.

The classes are found in the source (every class whose bases include an exception), so a new one is
checked without being listed here; each is imported and its ancestry checked.
"""
import ast
import importlib
from pathlib import Path

import pytest

import granfric
from granfric.model.errors import GranfricError

ROOT = Path(granfric.__file__).resolve().parent


def _exception_classes():
    """``(module, class name)`` of every class in granfric's source with an exception-like base."""
    found = []
    for path in sorted(ROOT.rglob("*.py")):
        tree = ast.parse(path.read_text())
        module = ".".join(("granfric", *path.relative_to(ROOT).with_suffix("").parts)).removesuffix(".__init__")
        for node in ast.walk(tree):
            if isinstance(node, ast.ClassDef):
                bases = [ast.unparse(b) for b in node.bases]
                if any(b.endswith(("Error", "Exception", "Mismatch")) for b in bases):
                    found.append((module, node.name))
    return found


CLASSES = _exception_classes()


def test_the_scan_finds_the_known_errors():
    names = {name for _, name in CLASSES}
    assert {"ModelError", "ParameterError", "IntegrationError", "CycleError", "SceneError", "UsageError",
            "EnclosureError", "ExportError"} <= names


@pytest.mark.parametrize("module, name", CLASSES, ids=[f"{m}.{n}" for m, n in CLASSES])
def test_every_error_derives_from_the_base(module, name):
    cls = getattr(importlib.import_module(module), name)
    assert issubclass(cls, GranfricError), f"{module}.{name} bases {cls.__mro__[1:]}"


def test_a_failed_search_is_not_a_bad_parameter():
    from granfric.cycles.cycle import CycleError
    from granfric.model.params import ParameterError

    assert not issubclass(CycleError, ParameterError) and issubclass(CycleError, RuntimeError)
    assert granfric.GranfricError is GranfricError


def test_the_command_line_prints_any_granfric_error_as_one_line(capsys, monkeypatch):
    from granfric import cli

    def fail(args):
        raise granfric.CycleError("no periodic orbit from here")

    parser = cli.build_parser()
    monkeypatch.setattr(cli, "build_parser", lambda: parser)
    args = parser.parse_args(["stability", "dry"])
    monkeypatch.setattr(parser, "parse_args", lambda argv=None: args)
    monkeypatch.setattr(args, "func", fail)
    assert cli.main(["stability", "dry"]) == 2
    assert capsys.readouterr().err == "granfric: error: no periodic orbit from here\n"
