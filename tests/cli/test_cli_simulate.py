"""CLI: granfric simulate / scenes / phase."""
from __future__ import annotations

import csv
import io
import json
import math
import subprocess
import sys

import pytest

from granfric.cli import main
from granfric.scenes.scene import SCENE_DIR
from granfric.simulation.methods import METHODS
from granfric.simulation.summary import SUMMARY_KEYS

CONTRACT = ("scene", "params", "method", "stats", "summary")


def _no_nan(text):
    def bad(c):
        raise AssertionError(f"non-JSON constant {c} in output")
    return json.loads(text, parse_constant=bad)


def run(capsys, *argv):
    rc = main(list(argv))
    out = capsys.readouterr()
    return rc, out.out, out.err


def test_simulate_json_contract(capsys):
    rc, out, err = run(capsys, "simulate", "f2", "--json", "--set", "run.t_end=6")
    assert rc == 0, err
    d = _no_nan(out)
    for key in CONTRACT:
        assert key in d
    assert d["scene"] == "f2"
    assert d["params"] == {"nu": 90.0, "eta": 0.1, "m": 0.01, "R": 8e-6, "z_m": 8e-6,
                           "beta": pytest.approx(3 * 90 * 8e-6 / 0.1), "k": 135.0, "V": 110e-6,
                           "F_d": 0.0, "A": 0.0}
    assert set(d["summary"]) == set(SUMMARY_KEYS)
    s = d["summary"]
    assert s["regime"] == "stick-slip" and s["n_slips"] >= 1
    assert s["spring_force_min"] < s["spring_force_max"]
    assert 0.0 <= s["z_min"] <= s["z_max"] <= 8e-6
    assert d["stats"]["n_steps"] > 0 and d["method"] in METHODS and d["method"] != "auto"


def test_steady_summary_has_nulls(capsys):
    rc, out, _ = run(capsys, "simulate", "f4", "--json")
    d = _no_nan(out)
    assert rc == 0 and d["summary"]["regime"] == "steady" and d["summary"]["period"] is None
    # steady friction = Eq. (11) at the fixed point: F_c = F_d + z_m (beta + nu V)/(R + eta V)
    p = d["params"]
    Fc = p["F_d"] + p["z_m"] * (p["beta"] + p["nu"] * p["V"]) / (p["R"] + p["eta"] * p["V"])
    assert d["summary"]["spring_force_max"] == pytest.approx(Fc, rel=1e-6)


def test_method_and_set_and_text_output(capsys):
    rc, out, _ = run(capsys, "simulate", "f2", "--method", "rk4", "--set", "k=200",
                     "--set", "run.t_end=3")
    assert rc == 0
    assert "method rk4" in out and "regime = stick-slip" in out
    rc, out, _ = run(capsys, "simulate", "f2", "--json", "--set", "k=200", "--set", "run.t_end=3")
    assert _no_nan(out)["params"]["k"] == 200.0


def test_scenes_list_and_show(capsys):
    rc, out, _ = run(capsys, "scenes")
    assert rc == 0
    names = [line.split()[0] for line in out.strip().splitlines()]
    assert names == ["f1", "f2", "f3", "f4", "f5", "f6", "f7", "f8", "f9", "f10", "f11", "f12", "frelax"]
    rc, out, _ = run(capsys, "scenes", "--show", "f8")
    assert rc == 0 and out == (SCENE_DIR / "f8.toml").read_text()
    rc, _, err = run(capsys, "scenes", "--show", "f99")
    assert rc == 2 and err.count("\n") == 1 and "unknown scene 'f99'" in err


def test_csv_and_plot(tmp_path, capsys):
    c, png = tmp_path / "f5.csv", tmp_path / "f5.png"
    rc, _, err = run(capsys, "simulate", "f5", "--set", "run.t_end=0.1", "--csv", str(c), "--plot", str(png))
    assert rc == 0, err
    rows = list(csv.reader(io.StringIO(c.read_text())))
    assert rows[0][:2] == ["run", "t [s]"]
    runs = {r[0] for r in rows[1:]}
    assert len(runs) == 2                                # two perturbations, long format
    t = [float(r[1]) for r in rows[1:] if r[0] == rows[1][0]]
    assert t[0] == 0.0 and all(b >= a for a, b in zip(t, t[1:])) and t[-1] == pytest.approx(0.1)
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["f5.csv", "f5.png"]   # no temp files


def _bad(tmp_path, text, name="bad.toml"):
    f = tmp_path / name
    f.write_text(text)
    return str(f)


def test_errors_exit_2_with_one_line(tmp_path, capsys):
    cases = [
        (["simulate", "nope"], "unknown scene 'nope'"),
        (["simulate", "f2", "--set", "k=abc"], "value must be a number"),
        (["simulate", "f2", "--set", "foo=1"], "unknown parameter 'foo'"),
        (["simulate", "f2", "--set", "run.t_end=0"], "t_end must be a positive duration"),
        (["simulate", _bad(tmp_path, "[run]\nt_end = = 3\n", "syntax.toml")], "line 2, column"),
        (["simulate", _bad(tmp_path, "[params]\npreset='dry'\n[run]\nt_end=1\nsteps=3\n", "key.toml")],
         "unknown key 'steps' in [run]; valid keys: t_end"),
        (["phase", "dry", "--v-min", "1e-3", "--v-max", "1e-4", "--k-min", "1", "--k-max", "2"],
         "V range needs 0 < min < max"),
    ]
    for argv, msg in cases:
        rc, _out, err = run(capsys, *argv)
        assert rc == 2, argv
        assert err.startswith("granfric: error: ") and err.count("\n") == 1, err
        assert msg in err, (msg, err)


def test_no_partial_output_on_error(tmp_path, capsys):
    out_csv, out_png = tmp_path / "out.csv", tmp_path / "out.png"
    # RK4 with a step far outside its stability region: the integration fails
    rc, _, err = run(capsys, "simulate", "f2", "--method", "rk4", "--set", "run.dt=0.01",
                     "--csv", str(out_csv), "--plot", str(out_png))
    assert rc == 2 and err.count("\n") == 1
    assert list(tmp_path.iterdir()) == []
    # the plot fails (unknown format) after the run: the CSV is not written either
    rc, _, err = run(capsys, "simulate", "f4", "--csv", str(out_csv), "--plot", str(tmp_path / "out.xyz"))
    assert rc == 2 and "--plot" in err
    assert list(tmp_path.iterdir()) == []
    # an existing file is left untouched by a failing run
    out_csv.write_text("previous\n")
    rc, _, _ = run(capsys, "simulate", "f2", "--method", "rk4", "--set", "run.dt=0.01", "--csv", str(out_csv))
    assert rc == 2 and out_csv.read_text() == "previous\n"
    assert [p.name for p in tmp_path.iterdir()] == ["out.csv"]


def test_analytic_only_scene_has_no_csv(tmp_path, capsys):
    f = _bad(tmp_path, '[params]\npreset = "dry"\n[output]\nanalytic = ["k_star", "F_c"]\n')
    rc, out, _ = run(capsys, "simulate", f, "--json")
    d = _no_nan(out)
    assert rc == 0 and d["summary"] is None and d["stats"] is None
    assert d["analytic"]["k_star"] == pytest.approx(762.6447368421, rel=1e-9)   # Eq. (9), dry
    rc, _, err = run(capsys, "simulate", f, "--csv", str(tmp_path / "x.csv"))
    assert rc == 2 and "nothing for --csv" in err and not (tmp_path / "x.csv").exists()


def test_phase_cli_json_and_plot(tmp_path, capsys):
    png = tmp_path / "ph.png"
    rc, out, err = run(capsys, "phase", "wet", "--quasistatic", "--v-min", "1e-7", "--v-max", "1e-5",
                       "--k-min", "10", "--k-max", "500", "--n", "3", "--json", "--plot", str(png),
                       "--no-progress")
    assert rc == 0, err
    d = _no_nan(out)
    for key in ("preset", "params", "V", "k", "regime", "combined", "k_star", "k_star_quasistatic",
                "n_points", "wall_time"):
        assert key in d
    assert d["preset"] == "wet" and d["n_points"] == 9 and d["inertia"] is False
    assert math.isclose(d["V"][0], 1e-7) and math.isclose(d["k"][-1], 500.0)
    assert png.read_bytes()[:4] == b"\x89PNG"


@pytest.mark.slow  # a fresh interpreter
def test_fresh_process_console_script():
    r = subprocess.run([sys.executable, "-m", "granfric.cli", "simulate", "f2", "--json",
                        "--set", "run.t_end=4"], capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    d = _no_nan(r.stdout)
    assert list(d)[:5] == list(CONTRACT)


def test_summary_csv_quotes_the_reasons():
    # a summary-only sweep writes one row per run; the regime's reason holds commas
    from types import SimpleNamespace

    from granfric.cli.simulate import _csv_text
    from granfric.simulation.summary import SUMMARY_KEYS, Summary
    summary = Summary(regime="undecided", reason="the v amplitude still grows (late/early = 2): the attractor is "
                                                 "not reached, run longer", period=None, spring_force_min=1.0,
                      spring_force_max=1.0, v_max=1.0, n_slips=1, stick_fraction=1.0, z_min=1.0, z_max=1.0)
    run_ = SimpleNamespace(result=SimpleNamespace(), summary=summary, label="V=1e-4, dz=-2e-9", dz=-2e-9,
                           sweep_value=1e-4)
    text = _csv_text(SimpleNamespace(scene=SimpleNamespace(name="x"), phase=None, runs=[run_]))
    rows = list(csv.reader(io.StringIO(text)))
    assert rows[0] == ["run", "dz", "sweep_value", *SUMMARY_KEYS]
    assert len(rows[1]) == len(rows[0]) and rows[1][4] == summary.reason
