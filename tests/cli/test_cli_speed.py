"""What the command line imports: heavy libraries only inside the subcommand that needs them.

Each check runs the command in a fresh interpreter and reads ``sys.modules``
afterwards (speed itself is measured in ``benchmarks/bench_cli.py``, never
asserted here).  ``stability_recorded.json`` holds the output of
``granfric stability ... --json`` recorded with the run-time ``sympy.lambdify``
checkers, before they were generated into cached modules; the numbers must
stay the same to 1e-12 relative, except l1, which may move toward its certified
enclosure (``l1_enclosure``, ball arithmetic: the independent route) but not
away from it.  The texts are those of the one stability route for every model
(the paper's own wording of a missing Hopf point and of the quasi-static
degenerate point gave way to the generic one, which states the same facts).
"""
import json
import math
from pathlib import Path

import pytest
from _fresh import loaded_after

from granfric.cli import build_parser

HEAVY = ("sympy", "scipy", "numba", "matplotlib")
RECORDED = json.loads((Path(__file__).with_name("stability_recorded.json")).read_text())


def _loaded(argv: list[str]) -> tuple[list[str], str]:
    """Heavy modules loaded by ``granfric ARGV`` in a new process, and what it printed."""
    code = "import sys\nfrom granfric.cli import main\ntry:\n    main(sys.argv[1:])\nexcept SystemExit:\n    pass\n"
    return loaded_after(code, *argv, heavy=HEAVY)


def _subcommands() -> list[str]:
    parser = build_parser()
    sub = next(a for a in parser._actions if a.dest == "command")
    return list(sub.choices)


def test_every_subcommand_is_checked():
    assert set(_subcommands()) >= {"stability", "export", "hopf", "simulate", "scenes", "phase", "report"}


@pytest.mark.parametrize("argv", [["--help"], *[[name, "--help"] for name in _subcommands()]],
                         ids=lambda a: " ".join(a))
def test_help_loads_no_heavy_library(argv):
    heavy, out = _loaded(argv)
    assert heavy == [], f"granfric {' '.join(argv)} imported {heavy}"
    assert "usage: granfric" in out


@pytest.mark.parametrize("argv", [["scenes"], ["scenes", "--show", "f2"]], ids=lambda a: " ".join(a))
def test_scene_listing_loads_no_heavy_library(argv):
    heavy, out = _loaded(argv)
    assert heavy == [], f"granfric {' '.join(argv)} imported {heavy}"
    assert out.strip()


@pytest.mark.parametrize("case", list(RECORDED), ids=str)
def test_warm_stability_loads_numpy_only(case):
    argv = RECORDED[case]["argv"]
    _loaded(argv)  # fills the (throw-away) derivation cache and the generated modules
    heavy, out = _loaded(argv)
    assert heavy == [], f"granfric {' '.join(argv)} from a warm cache imported {heavy}"
    _assert_same(json.loads(out), RECORDED[case]["output"], case)


def test_warm_stability_table_loads_numpy_only():
    _loaded(["stability", "wet"])
    heavy, out = _loaded(["stability", "wet"])
    assert heavy == [] and "critical stiffness k*" in out


def _outside(x: float, enclosure: list[float]) -> float:
    """How far ``x`` lies outside the interval ``enclosure`` (0 inside)."""
    return max(enclosure[0] - x, x - enclosure[1], 0.0)


def _assert_same(got, want, where):
    if isinstance(want, dict):
        assert set(got) == set(want), where
        for key in want:
            if key == "l1" and isinstance(want[key], float) and want.get("l1_enclosure"):
                # wet V=1e-3: recorded 11994.70480932821, 1.1e-11 above its enclosure's upper end; now 3e-14 below
                # its lower end
                off = _outside(got[key], want["l1_enclosure"])
                assert off <= max(_outside(want[key], want["l1_enclosure"]), 1e-12 * abs(want[key])), (where, got)
                continue
            _assert_same(got[key], want[key], f"{where}.{key}")
    elif isinstance(want, list):
        assert len(got) == len(want), where
        for i, (a, b) in enumerate(zip(got, want)):
            _assert_same(a, b, f"{where}[{i}]")
    elif isinstance(want, float) and not isinstance(want, bool):
        assert isinstance(got, float) and math.isclose(got, want, rel_tol=1e-12, abs_tol=0.0), (where, got, want)
    else:
        assert got == want, (where, got, want)
