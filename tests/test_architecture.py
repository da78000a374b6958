"""The package's layering: no import cycles, each layer imports only the layers below it."""
import importlib.util
from pathlib import Path

from _fresh import loaded_after

ROOT = Path(__file__).resolve().parents[1]


def _architecture():
    spec = importlib.util.spec_from_file_location("architecture", ROOT / "tools" / "architecture.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_no_import_cycles_and_no_upward_imports():
    r = _architecture().measure()
    assert r["cycles"] == []
    assert r["violations"] == []


def test_checker_sees_function_level_imports_and_cycles(tmp_path):
    arch = _architecture()
    known = {"granfric.model.a", "granfric.model.b", "granfric.cli.c"}
    src = tmp_path / "a.py"
    src.write_text("def f():\n    from granfric.model import b\n    from granfric.cli.c import main\n")
    assert arch.imports("granfric.model.a", src, known) == {"granfric.model.b", "granfric.cli.c"}
    graph = {"granfric.model.a": {"granfric.model.b", "granfric.cli.c"}, "granfric.model.b": {"granfric.model.a"},
             "granfric.cli.c": set()}
    assert arch.cycles(graph) == [["granfric.model.a", "granfric.model.b"]]
    assert arch.violations(graph) == [("granfric.model.a", "granfric.cli.c")]


def test_help_loads_no_heavy_library():
    code = ("from granfric.cli import build_parser\n"
            "try:\n    build_parser().parse_args(['--help'])\nexcept SystemExit:\n    pass\n")
    loaded, _ = loaded_after(code)
    assert loaded == [], f"--help imported {loaded}"


def test_version_comes_from_the_package_metadata():
    from importlib.metadata import version

    import granfric

    assert granfric.__version__ == version("granfric")
    assert "__version__" in dir(granfric)


def test_fresh_process_probe_sees_a_loaded_library():
    loaded, printed = loaded_after("import json\nprint('x')\n", heavy=("json", "numba"))
    assert loaded == ["json"] and printed.strip() == "x"
