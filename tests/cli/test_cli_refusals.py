"""What the command line refuses at once, in one line with exit status 2: hostile model files, evolution laws
without a finite or unique steady state, options that do not apply, impossible durations, output folders that do
not exist, grids too large to finish."""
from __future__ import annotations

from pathlib import Path

import pytest
from _models import AGEING_FRICTION, AGEING_LAW, AGEING_TEMPLATE

from granfric.cli import main


def _file(tmp_path: Path, friction: str = AGEING_FRICTION, theta: str = AGEING_LAW) -> str:
    path = tmp_path / "law.toml"
    path.write_text(AGEING_TEMPLATE.format(name="cli-hostile", friction=friction, theta=theta))
    return str(path)


def _refused(capsys, *argv: str) -> str:
    """The one line of a refusal (exit status 2)."""
    code = main(list(argv))
    out, err = capsys.readouterr()
    assert code == 2, (out, err)
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("granfric: error: "), err
    return lines[0]


@pytest.mark.parametrize("friction", ["10**10**10 + " + AGEING_FRICTION, "exp(10**10)*" + AGEING_FRICTION])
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


# -- options that do not apply, durations, output folders -------------------------------------------------------
@pytest.mark.parametrize("argv, says", [
    (("simulate", "f2", "--t-end", "-5"), "--t-end applies only with --model"),
    (("simulate", "f2", "--t-end", "0.5"), "--set run.t_end=VALUE"),
    (("simulate", "f2", "--rtol", "1e-6"), "--rtol applies only with --model"),
    (("simulate", "f2", "--transient", "0.2"), "--transient applies only with --model"),
    (("simulate", "lab", "--model", "rate-state-ageing", "--t-end", "-5"), "--t-end must be a duration > 0 s"),
    (("simulate", "lab", "--model", "rate-state-ageing", "--t-end", "10", "--rtol", "2"), "--rtol must be in (0, 1)"),
    (("simulate", "lab", "--model", "rate-state-ageing", "--t-end", "10", "--transient", "1.5"),
     "--transient must be a fraction in [0, 1)"),
    (("phase", "dry", "--v-min", "1e-5", "--v-max", "1e-2", "--k-min", "10", "--k-max", "1000", "--t-end", "5",
      "--periods", "8"), "--t-end fixes the run length; --periods"),
    (("phase", "dry", "--v-min", "1e-5", "--v-max", "1e-2", "--k-min", "10", "--k-max", "1000", "--method", "rk4",
      "--rtol", "1e-6"), "not to rk4"),
    (("phase", "dry", "--v-min", "1e-5", "--v-max", "1e-2", "--k-min", "10", "--k-max", "1000", "--n", "0"),
     "--n must be >= 1"),
])
def test_options_that_do_not_apply_are_refused(capsys, argv, says):
    assert says in _refused(capsys, *argv)


@pytest.mark.parametrize("argv", [
    ("simulate", "f2", "--csv", "{missing}/x.csv"),
    ("simulate", "f2", "--plot", "{missing}/x.png"),
    ("simulate", "lab", "--model", "rate-state-ageing", "--t-end", "10", "--csv", "{missing}/x.csv"),
    ("phase", "dry", "--v-min", "1e-5", "--v-max", "1e-2", "--k-min", "10", "--k-max", "1000", "--plot",
     "{missing}/x.png"),
    ("hopf", "dry", "--v-min", "1e-6", "--v-max", "1e-3", "--plot", "{missing}/x.png"),
    ("scan", "run", "dry", "--axis", "V=1e-6:1e-2:4:log", "--store", "{missing}/s.zarr"),
])
def test_an_output_folder_that_does_not_exist_is_refused_not_created(capsys, tmp_path, argv):
    missing = tmp_path / "no" / "such"
    line = _refused(capsys, *(a.format(missing=missing) for a in argv))
    assert "does not exist" in line and str(missing) in line
    assert not (tmp_path / "no").exists()


# -- grids too large to finish ----------------------------------------------------------------------------------
def _estimate(line: str) -> tuple[float, float, float]:
    """``(points, CPU seconds, seconds per point)`` as stated in a refusal."""
    import re
    m = re.search(r"of ([0-9.e+]+) points .* estimated ([0-9.e+]+) CPU s .* at ([0-9.e+-]+) s per point", line)
    assert m, line
    return float(m.group(1)), float(m.group(2)), float(m.group(3))


@pytest.mark.parametrize("model", [(), ("--model", "rate-state-ageing")])
def test_a_phase_grid_of_1e10_points_is_refused_with_its_size_and_cost(capsys, model):
    preset = "lab" if model else "dry"
    line = _refused(capsys, "phase", preset, *model, "--v-min", "1e-7", "--v-max", "1e-5", "--k-min", "10",
                    "--k-max", "1000", "--n", "100000")
    points, cost, per_point = _estimate(line)
    assert points == 100_000 * 100_000 and "100000 V x 100000 k" in line
    assert cost == pytest.approx(points * per_point, rel=0.01) and "--force" in line


def test_a_scan_of_1e8_points_is_refused_with_its_size_and_cost(capsys, tmp_path):
    line = _refused(capsys, "scan", "run", "dry", "--axis", "V=1e-6:1e-2:1000:log", "--axis", "k=10:1000:1000:log",
                    "--axis", "m=0.001:0.1:100", "--store", str(tmp_path / "s.zarr"))
    points, cost, per_point = _estimate(line)
    assert points == 1000 * 1000 * 100 and cost == pytest.approx(points * per_point, rel=0.01)
    assert not (tmp_path / "s.zarr").exists()


def test_a_1e8_point_axis_is_refused_even_with_force(capsys, tmp_path):
    line = _refused(capsys, "scan", "run", "dry", "--axis", "V=1e-6:1e-2:100000000:log", "--store",
                    str(tmp_path / "s.zarr"), "--force")
    assert "N = 1e+08 points" in line and "per axis" in line and "CPU s" in line
