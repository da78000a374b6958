"""The package's layering: no import cycles, each layer imports only the layers below it."""
import importlib.util
import subprocess
import sys
from pathlib import Path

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
    code = ("import sys\nfrom granfric.cli import build_parser\n"
            "try:\n    build_parser().parse_args(['--help'])\nexcept SystemExit:\n    pass\n"
            "heavy = [m for m in ('sympy', 'scipy', 'numba', 'matplotlib', 'numpy') if m in sys.modules]\n"
            "print('HEAVY=' + ','.join(heavy))\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.splitlines()[-1] == "HEAVY=", f"--help imported {out.splitlines()[-1]}"


def test_version_comes_from_the_package_metadata():
    from importlib.metadata import version

    import granfric

    assert granfric.__version__ == version("granfric")
    assert "__version__" in dir(granfric)
