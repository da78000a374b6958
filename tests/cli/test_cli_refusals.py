"""What the command line refuses at once, in one line with exit status 2: hostile model files, evolution laws
without a finite or unique steady state, options that do not apply, impossible durations, output folders that do
not exist, grids too large to finish."""
from __future__ import annotations

from pathlib import Path

import pytest

from granfric.cli import main

MODEL = '''
name = "cli-hostile"
state = ["theta"]

[parameters]
sigma = {{ unit = "N", value = 1.0, gt = 0.0 }}
a = {{ unit = "1", value = 0.01, gt = 0.0 }}
b = {{ unit = "1", value = 0.015, min = 0.0 }}
Dc = {{ unit = "m", value = 1e-5, gt = 0.0 }}
V0 = {{ unit = "m/s", value = 1e-6, gt = 0.0 }}
mu0 = {{ unit = "1", value = 0.6 }}

[equations]
friction = "{friction}"
theta = "{theta}"

[presets.lab]
m = 0.01
k = 1000.0
V = 1e-6
'''
FRICTION = "sigma*(mu0 + a*log(v/V0) + b*log(V0*theta/Dc))"


def _file(tmp_path: Path, friction: str = FRICTION, theta: str = "1 - v*theta/Dc") -> str:
    path = tmp_path / "law.toml"
    path.write_text(MODEL.format(friction=friction, theta=theta))
    return str(path)


def _refused(capsys, *argv: str) -> str:
    """The one line of a refusal (exit status 2)."""
    code = main(list(argv))
    out, err = capsys.readouterr()
    assert code == 2, (out, err)
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("granfric: error: "), err
    return lines[0]


@pytest.mark.parametrize("friction", ["10**10**10 + " + FRICTION, "exp(10**10)*" + FRICTION])
@pytest.mark.parametrize("command", [("stability", "lab"), ("hopf", "lab", "--v-min", "1e-7", "--v-max", "1e-5")])
def test_hostile_constants_are_refused_naming_the_key(capsys, tmp_path, friction, command):
    line = _refused(capsys, *command, "--model", _file(tmp_path, friction=friction))
    assert "law.toml: equations.friction:" in line and "float range" in line


def test_no_finite_steady_state_is_one_line(capsys, tmp_path):
    line = _refused(capsys, "stability", "lab", "--model", _file(tmp_path, theta="theta"))
    assert "model 'cli-hostile' has no finite steady state" in line


def test_two_steady_states_are_named(capsys, tmp_path):
    line = _refused(capsys, "stability", "lab", "--model", _file(tmp_path, theta="(v*theta/Dc - 1)*(v*theta/Dc - 2)"))
    assert "2 steady states" in line and "theta = Dc/V" in line and "theta = 2*Dc/V" in line
