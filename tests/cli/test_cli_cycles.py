"""``granfric cycles``: the JSON of a continuation and of the fold curve, the plot, one-line errors."""
from __future__ import annotations

import json

import pytest

from granfric.cli import main


def test_continuation_json_and_plot(tmp_path, capsys):
    png = tmp_path / "bif.png"
    assert main(["cycles", "dry", "--set", "k=800", "--param", "V", "--from", "9.8e-5", "--to", "1.02e-4",
                 "--json", "--plot", str(png), "--no-progress"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["parameter"] == "V" and data["unit"] == "m/s"
    (branch,) = data["branches"]
    assert branch["start"] == "hopf"
    pts = branch["points"]
    assert {"V", "k", "period", "amplitude", "v_max", "kind", "stable", "multipliers"} <= set(pts[0])
    assert all(p["k"] == 800.0 and 9.8e-5 <= p["V"] <= 1.02e-4 for p in pts)
    assert all(len(m) == 2 for p in pts for m in p["multipliers"])
    assert {p["kind"] for p in pts} == {"smooth", "stick-slip"}
    types = [s["type"] for s in data["special_points"]]
    assert types.count("hopf") == 1 and types.count("fold") == 1 and types.count("grazing") == 1
    for s in data["special_points"]:
        assert {"type", "V", "value", "period", "amplitude"} <= set(s)
    assert png.read_bytes()[:4] == b"\x89PNG"


@pytest.mark.slow  # a fold-of-cycles curve
def test_fold_curve_json(capsys):
    assert main(["cycles", "dry", "--fold-curve", "--v-min", "5e-5", "--v-max", "1e-4", "--n", "2", "--json",
                 "--no-progress"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert len(data["points"]) == 2
    for p in data["points"]:
        assert p["V_fold"] > p["V_hopf"] > 0 and 0 < p["width"] < 0.01


@pytest.mark.parametrize("argv,message", [
    (["--param", "bogus", "--from", "1", "--to", "2"], "unknown parameter 'bogus'"),
    (["--param", "V", "--from", "2e-4", "--to", "1e-4"], "empty range"),
    (["--param", "V", "--from", "2e-4", "--to", "3e-4", "--start", "hopf"], "no Hopf point for V"),
    (["--set", "k=2000", "--param", "V", "--from", "2e-4", "--to", "3e-4", "--start", "cycle"], "no cycle to start"),
    (["--param", "V", "--from", "1e-4"], "--param needs --from A and --to B"),
    (["--fold-curve", "--v-min", "1e-4", "--v-max", "1e-5"], "need 0 < --v-min < --v-max"),
    ([], "give --param NAME"),
])
def test_bad_input_is_one_line_and_exit_2(argv, message, capsys):
    assert main(["cycles", "dry", "--no-progress", *argv]) == 2
    err = capsys.readouterr().err.strip()
    assert message in err and len(err.splitlines()) == 1


def test_model_file_orbit_json_is_the_paper_kernels_cycle(capsys):
    """``cycles dry --model lzh``: the lzh file's orbit by the engine, against find_cycle of the paper's kernels."""
    from granfric import find_cycle, preset

    assert main(["cycles", "dry", "--model", "lzh", "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    cycle = find_cycle(preset("dry"))
    assert data["model"] == "lzh" and data["kind"] == "stick-slip" and data["stable"] is True
    assert data["period"] == pytest.approx(cycle.period, rel=1e-11)
    assert data["units"]["period"] == "s" and set(data["section_state"]) == {"s", "v", "z"}


@pytest.mark.parametrize("argv,message", [
    (["lab", "--model", "rate-state-ageing"], "it settles (steady sliding is stable)"),
    (["dry", "--model", "lzh", "--fold-curve", "--v-min", "1e-5", "--v-max", "1e-4"], "--fold-curve takes the"),
    (["lab", "--model", "rate-state-ageing", "--param", "z", "--from", "1", "--to", "2"],
     "unknown parameter 'z' for --param with --model rate-state-ageing: choose one of sigma, a, b, Dc, V0, mu0, m, "
     "k, V"),
    (["lab", "--model", "rate-state-ageing", "--param", "V", "--from", "1e-3", "--to", "2e-3", "--start", "cycle"],
     "--start cycle take the paper's model only"),
    (["lab", "--model", "rate-state-ageing", "--param", "V", "--from", "1e-3"], "--param needs --from A and --to B"),
    (["lab", "--model", "rate-state-ageing", "--param", "k", "--from", "1", "--to", "2"], "no Hopf point of model"),
    (["dry", "--settle", "5"], "--settle is the settling time of --model"),
    (["dry", "--model", "lzh", "--settle", "-1"], "--settle must be a finite time > 0"),
])
def test_model_orbit_bad_input_is_one_line_and_exit_2(argv, message, capsys):
    assert main(["cycles", *argv]) == 2
    err = capsys.readouterr().err.strip()
    assert message in err and len(err.splitlines()) == 1


def test_model_file_branch_json_has_the_fold_beside_the_hopf_point(capsys):
    """``cycles lab --model rate-state-ageing --param V``: k = 566.3 N/m puts the Hopf point 2 % below the Bautin
    point (subcritical): the branch turns at a fold below V_H, then grows to the upper bound."""
    assert main(["cycles", "lab", "--model", "rate-state-ageing", "--set", "k=566.3", "--param", "V",
                 "--from", "1.1505e-3", "--to", "1.1525e-3", "--json", "--max-points", "30"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["model"] == "rate-state-ageing" and data["parameter"] == "V" and data["unit"] == "m/s"
    assert data["units"]["period"] == "s" and data["units"]["amplitude_force"] == "N"
    assert data["start"] == "hopf" and data["end"] == "bound"
    pts = data["points"]
    assert all(1.1505e-3 <= p["V"] <= 1.1525e-3 and p["section_state"]["v"] == p["V"] for p in pts)
    assert pts[-1]["V"] == pytest.approx(1.1525e-3, rel=1e-9)
    types = [s["type"] for s in data["special_points"]]
    assert types == ["hopf", "fold"]
    hopf, fold = data["special_points"]
    assert fold["V"] < hopf["V"] and fold["amplitude_v"] > 0 and fold["amplitude_force"] > 0
    assert min(abs(complex(*m) - 1) for m in fold["multipliers"]) < 1e-6


def test_model_file_branch_text(capsys):
    assert main(["cycles", "lab", "--model", "rate-state-ageing", "--set", "k=566.3", "--param", "V",
                 "--from", "1.1505e-3", "--to", "1.1525e-3", "--max-points", "4"]) == 0
    out = capsys.readouterr().out
    assert "cycles in V over [0.0011505, 0.0011525] m/s: 4 points" in out and "ended: max_points" in out
    assert "hopf  V = 0.0011515207" in out


def test_model_file_fold_curve_json_follows_the_fold_in_v_and_k(capsys):
    """``--curve fold --param V --param2 k``: from the fold of the branch above, the curve of folds to the range's
    upper bound, k rising with V (the curve runs beside the Hopf curve k*(V) towards the Bautin point)."""
    assert main(["cycles", "lab", "--model", "rate-state-ageing", "--set", "k=566.3", "--curve", "fold",
                 "--param", "V", "--param2", "k", "--from", "1.1505e-3", "--to", "1.1525e-3", "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["parameters"] == ["V", "k"] and data["units"]["k"] == "N/m" and data["end"] == "bound"
    pts = data["points"]
    # the start is the branch's fold corrected onto the curve (on the hyperplane normal to its tangent)
    assert pts[0]["k"] == pytest.approx(566.3, rel=1e-8) and pts[-1]["V"] == pytest.approx(1.1525e-3, rel=1e-9)
    assert all(b["k"] > a["k"] and b["V"] > a["V"] for a, b in zip(pts, pts[1:]))
    assert all(min(abs(complex(*m) - 1) for m in p["multipliers"]) < 1e-8 for p in pts)
    assert [s["type"] for s in data["special_points"]] == ["fold"]


@pytest.mark.parametrize("argv, message", [
    (["--curve", "fold", "--param", "V"], "--curve fold needs --param NAME --param2"),
    (["--curve", "fold", "--param", "V", "--param2", "V", "--from", "1e-3", "--to", "2e-3"], "must differ"),
])
def test_model_fold_curve_bad_input_is_one_line_and_exit_2(argv, message, capsys):
    assert main(["cycles", "lab", "--model", "rate-state-ageing", *argv]) == 2
    err = capsys.readouterr().err
    assert message in err and len(err.strip().splitlines()) == 1
