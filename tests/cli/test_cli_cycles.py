"""``granfric cycles``: one cycle, a branch and the fold curve of any model (JSON, text, plot), one-line errors."""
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
    # the last point is located on a bound (past the fold the stable stick-slip branch runs down to the lower
    # one), to the corrector's tolerance
    assert all(p["k"] == 800.0 and 9.8e-5 * (1 - 1e-12) <= p["V"] <= 1.02e-4 * (1 + 1e-12) for p in pts)
    assert min(abs(pts[-1]["V"] / b - 1) for b in (9.8e-5, 1.02e-4)) <= 1e-12
    assert all(len(m) == 2 for p in pts for m in p["multipliers"])
    assert {p["kind"] for p in pts} == {"smooth", "stick-slip"}
    types = [s["type"] for s in data["special_points"]]
    assert types.count("hopf") == 1 and types.count("fold") == 1 and types.count("grazing") == 1
    for s in data["special_points"]:
        assert {"type", "V", "value", "period", "amplitude"} <= set(s)
    assert png.read_bytes()[:4] == b"\x89PNG"


@pytest.mark.parametrize("argv,message", [
    (["--param", "bogus", "--from", "1", "--to", "2"], "unknown parameter 'bogus'"),
    (["--param", "V", "--from", "2e-4", "--to", "1e-4"], "empty range"),
    (["--param", "V", "--from", "2e-4", "--to", "3e-4", "--start", "hopf"], "no Hopf point of model 'lzh'"),
    (["--set", "k=2000", "--param", "V", "--from", "2e-4", "--to", "3e-4", "--start", "cycle"], "no cycle to start"),
    (["--param", "V", "--from", "1e-4"], "--param needs --from A and --to B"),
    (["--param2", "k"], "--param2 is the second parameter of --curve fold"),
    (["--set", "m=0"], "m = 0: cycles are computed in the inertial model"),
])
def test_bad_input_is_one_line_and_exit_2(argv, message, capsys):
    assert main(["cycles", "dry", "--no-progress", *argv]) == 2
    err = capsys.readouterr().err.strip()
    assert message in err and len(err.splitlines()) == 1


def test_cycle_json_of_the_paper_preset_is_the_lzh_file_cycle_and_a_scipy_run_s(capsys):
    """``cycles dry`` and ``cycles dry --model lzh`` are one call; the period is that of a scipy DOP853 run."""
    from granfric import preset, simulate

    assert main(["cycles", "dry", "--json"]) == 0
    paper = json.loads(capsys.readouterr().out)
    assert main(["cycles", "dry", "--model", "lzh", "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["model"] == paper["model"] == "lzh" and data["kind"] == "stick-slip" and data["stable"] is True
    assert data["period"] == pytest.approx(paper["period"], rel=1e-12)
    assert data["units"]["period"] == "s" and set(data["section_state"]) == {"s", "v", "z"}
    r = simulate(preset("dry"), 12.0, method="dop853", rtol=1e-10)     # the multipliers are 4e-7: settled
    sticks = [t for t, k in r.transitions if k == "stick"]
    assert data["period"] == pytest.approx(sticks[-1] - sticks[-2], rel=1e-8)


@pytest.mark.parametrize("argv,message", [
    (["lab", "--model", "rate-state-ageing"], "it settles (steady sliding is stable)"),
    (["lab", "--model", "rate-state-ageing", "--param", "z", "--from", "1", "--to", "2"],
     "unknown parameter 'z' for --param with --model rate-state-ageing: choose one of sigma, a, b, Dc, V0, mu0, m, "
     "k, V"),
    (["lab", "--model", "rate-state-ageing", "--param", "V", "--from", "1e-3"], "--param needs --from A and --to B"),
    (["lab", "--model", "rate-state-ageing", "--param", "k", "--from", "1", "--to", "2"],
     "no cycle to start from at k = 1 (and no Hopf point in the range)"),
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
    assert data["units"]["period"] == "s" and data["units"]["amplitude"] == "N (max - min)"
    (branch,) = data["branches"]
    assert branch["start"] == "hopf" and branch["end"] == "bound"
    pts = branch["points"]
    assert all(1.1505e-3 <= p["V"] <= 1.1525e-3 * (1 + 1e-12) and p["section_state"]["v"] == p["V"] for p in pts)
    assert pts[-1]["V"] == pytest.approx(1.1525e-3, rel=1e-9)
    types = [s["type"] for s in data["special_points"]]
    assert types == ["hopf", "fold"]
    hopf, fold = data["special_points"]
    assert fold["V"] < hopf["V"] and fold["amplitude_v"] > 0 and fold["amplitude"] > 0
    assert min(abs(complex(*m) - 1) for m in fold["multipliers"]) < 1e-6


def test_model_file_branch_text(capsys):
    assert main(["cycles", "lab", "--model", "rate-state-ageing", "--set", "k=566.3", "--param", "V",
                 "--from", "1.1505e-3", "--to", "1.1525e-3", "--max-points", "4"]) == 0
    out = capsys.readouterr().out
    assert "cycles in V over [0.0011505, 0.0011525] m/s: 1 branch(es), 4 cycles" in out and "ended: max_points" in out
    assert "hopf             V = 0.0011515207" in out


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


@pytest.mark.slow  # a fold-of-cycles curve of the paper's model
def test_paper_fold_curve_starts_at_the_fold_of_the_branch_and_keeps_a_unit_multiplier(capsys):
    """``cycles dry --set k=800 --curve fold --param V --param2 k``: the paper's model on the route of every model.

    The start is the fold of the branch in V at k = 800 N/m (README: V_F = 1.0143585680e-4 m/s), which the branch
    from the Hopf point (first cycle at 0.02 V) reaches in 37 points: --max-points covers it.
    """
    assert main(["cycles", "dry", "--set", "k=800", "--curve", "fold", "--param", "V", "--param2", "k",
                 "--from", "1.0e-4", "--to", "1.03e-4", "--max-points", "40", "--json", "--no-progress"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["model"] == "lzh" and data["parameters"] == ["V", "k"]
    pts = data["points"]
    assert pts[0]["k"] == pytest.approx(800.0, rel=1e-8) and pts[0]["V"] == pytest.approx(1.0143585680e-4, rel=1e-8)
    assert all(min(abs(complex(*m) - 1) for m in p["multipliers"]) < 1e-6 for p in pts)


def test_switch_pd_follows_the_doubled_branch(capsys):
    """rate-state-two at its lab values: the period doubling at k = 247.0257 N/m and the period-2 branch from it."""
    argv = ["cycles", "lab", "--model", "rate-state-two", "--param", "k", "--from", "246.5", "--to", "247.5",
            "--start", "cycle", "--switch", "pd", "--max-points", "12", "--json", "--no-progress"]
    assert main(argv) == 0
    data = json.loads(capsys.readouterr().out)
    one, two = data["branches"]
    assert one["start"] == "cycle" and two["start"] == "period_doubling"
    (pd,) = [s for s in data["special_points"] if s["type"] == "period_doubling"]
    assert pd["k"] == pytest.approx(247.0257, abs=1e-3)
    assert all(p["returns"] == 2 and p["k"] < pd["k"] for p in two["points"])
    assert all(p["period"] == pytest.approx(2 * pd["period"], rel=0.01) for p in two["points"])


@pytest.mark.parametrize("argv,message", [
    (["lab", "--model", "rate-state-two", "--param", "k", "--from", "247.2", "--to", "247.5", "--start", "cycle",
      "--switch", "pd"], "no period-doubling point on the branch"),
    (["dry", "--switch", "pd"], "--switch pd follows a branch in --param"),
])
def test_switch_pd_errors_are_one_line_and_exit_2(argv, message, capsys):
    assert main(["cycles", "--no-progress", *argv]) == 2
    err = capsys.readouterr().err.strip()
    assert message in err and len(err.splitlines()) == 1
