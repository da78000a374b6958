"""``granfric models`` and ``--model`` on the commands: listing, --show round trip, JSON contract, errors."""
from __future__ import annotations

import json
import math

import pytest

from granfric.cli import main
from granfric.model.catalog import builtin_models, load_model, model_from_toml


def _run(capsys, *argv: str) -> tuple[int, str, str]:
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def test_models_lists_every_builtin_with_its_presets(capsys):
    code, out, _ = _run(capsys, "models")
    assert code == 0
    for name in builtin_models():
        assert name in out
    assert "presets: dry, dry_fit, wet" in out and "cannot stick" in out


def test_models_show_prints_a_file_that_loads_back_to_the_same_model(capsys):
    code, out, _ = _run(capsys, "models", "--show", "rate-state-two")
    assert code == 0
    again, builtin = model_from_toml(out), load_model("rate-state-two")
    assert again.state == builtin.state and (again.friction - builtin.friction).expand() == 0


def test_stability_model_json_has_the_builtin_contract(capsys):
    code, out, _ = _run(capsys, "stability", "dry", "--model", "lzh", "--json")
    assert code == 0
    generic = json.loads(out)
    code, out, _ = _run(capsys, "stability", "dry", "--json")
    builtin = json.loads(out)
    assert set(builtin) <= set(generic)
    assert set(generic["fixed_point"]) == {"s", "v", "z"}
    assert list(generic["params"])[-3:] == ["m", "k", "V"]
    for key in ("k_star", "k_star_quasistatic", "omega", "F_c", "dFc_dV"):
        assert generic[key] == pytest.approx(builtin[key], rel=1e-12), key
    assert generic["criticality"] == builtin["criticality"] and generic["stable"] == builtin["stable"]


def test_stability_model_rate_state(capsys, tmp_path):
    code, out, _ = _run(capsys, "stability", "lab", "--model", "rate-state-ageing", "--set", "V=2e-6", "--json")
    r = json.loads(out)
    p = r["params"]
    assert code == 0 and r["model"]["can_stick"] is False
    assert r["fixed_point"]["theta"] == pytest.approx(p["Dc"] / p["V"], rel=1e-14)
    assert r["k_star_quasistatic"] == pytest.approx(p["sigma"] * (p["b"] - p["a"]) / p["Dc"], rel=1e-14)
    assert r["dFc_dV"] == pytest.approx(p["sigma"] * (p["a"] - p["b"]) / p["V"], rel=1e-14)


@pytest.mark.parametrize("argv, message", [
    (("stability", "lab", "--model", "no-such"), "no built-in model or file 'no-such'"),
    (("stability", "dry", "--model", "rate-state-slip"), "has no preset 'dry'; its presets: lab"),
    (("stability", "lab", "--model", "rate-state-slip", "--set", "nu=1"), "unknown parameter 'nu' in --set"),
    (("stability", "lab", "--model", "rate-state-slip", "--set", "a=-1"), "'a' = -1.0 1 is outside its range"),
    (("models", "--show", "nope"), "no built-in model or file 'nope'"),
])
def test_bad_model_arguments_are_one_line_errors(capsys, argv, message):
    code, out, err = _run(capsys, *argv)
    assert code == 2 and out == "" and message in err and err.count("\n") == 1


def test_a_bad_model_file_is_a_one_line_error_with_status_2(capsys, tmp_path):
    path = tmp_path / "bad.toml"
    path.write_text(load_model("rate-state-ageing").source.replace("1 - v*theta/Dc", "1 - v*thet/Dc"))
    code, _out, err = _run(capsys, "stability", "lab", "--model", str(path))
    assert code == 2 and "bad.toml: equations.theta: unknown symbol 'thet'" in err and err.count("\n") == 1


def test_hopf_model_json_labels_and_bautin(capsys):
    code, out, _ = _run(capsys, "hopf", "lab", "--model", "rate-state-ageing", "--v-min", "1e-4", "--v-max", "1e-2",
                        "--n", "20", "--json")
    r = json.loads(out)
    assert code == 0 and r["model"] == "rate-state-ageing" and len(r["points"]) == 20
    labels = {pt["criticality"] for pt in r["points"]}
    assert labels == {"subcritical", "supercritical"}
    for pt in r["points"]:        # a sign label only where the enclosure excludes 0
        lo, hi = pt["l1_enclosure"]
        assert (lo > 0) if pt["criticality"] == "subcritical" else (hi < 0)
    (b,) = r["bautin"]
    lo, hi = b["V_interval"]
    assert 1e-4 < lo <= hi < 1e-2 and (hi - lo) <= 1e-11 * hi


def test_hopf_model_quasistatic_is_degenerate_with_its_reason(capsys):
    code, out, _ = _run(capsys, "hopf", "lab", "--model", "rate-state-slip", "--v-min", "1e-7", "--v-max", "1e-5",
                        "--n", "5", "--quasistatic")
    assert code == 0 and "degenerate" in out and "reduces symbolically to 0" in out


def test_simulate_model_json(capsys):
    code, out, _ = _run(capsys, "simulate", "lab", "--model", "rate-state-ageing", "--set", "k=600",
                        "--t-end", "200", "--json")
    r = json.loads(out)
    assert code == 0 and r["method"] == "radau5" and r["can_stick"] is False      # stiff: -a sigma/(m V) = -1e6 1/s
    assert r["params"]["k"] == 600.0 and r["stats"]["n_steps"] > 0 and r["events"] == []
    assert r["summary"]["v_max"] > r["params"]["V"]


def test_simulate_model_velocity_step_from_the_command_line(capsys, tmp_path):
    """``--steps 0:1e-6,100:1e-5``: 300 s after the step the spring carries the ageing law's steady friction at
    10 um/s, sigma (mu0 + (a - b) ln(V2/V0)) (defaults of the built-in file: 1, 0.6, 0.01, 0.015, 1e-6)."""
    csv = tmp_path / "step.csv"
    code, out, err = _run(capsys, "simulate", "lab", "--model", "rate-state-ageing", "--t-end", "400",
                          "--steps", "0:1e-6,100:1e-5", "--csv", str(csv), "--json")
    assert code == 0, err
    r = json.loads(out)
    assert r["params"]["V"] == 1e-6
    last = [float(x) for x in csv.read_text().strip().splitlines()[-1].split(",")]
    steady = 1.0 * (0.6 + (0.01 - 0.015) * math.log(1e-5 / 1e-6))
    assert last[0] == 400.0 and r["params"]["k"] * last[1] == pytest.approx(steady, rel=1e-7)
    # the summary's window is the second half, 100 s after the step: the spring force has settled there
    assert r["summary"]["transient"] == 200.0
    assert r["summary"]["spring_force_min"] == pytest.approx(steady, rel=1e-6)
    assert r["summary"]["spring_force_max"] == pytest.approx(steady, rel=1e-6)


@pytest.mark.parametrize("argv, message", [
    (["--steps", "5:1e-6"], "--steps must start at T = 0"),
    (["--steps", "0:1e-6,abc"], "--steps item 'abc'"),
    (["--steps", "0:1e-6,1:-1"], "need V > 0"),
    (["--hold-from", "-1"], "hold_from"),
])
def test_simulate_model_bad_drive_is_one_line(capsys, argv, message):
    code, _out, err = _run(capsys, "simulate", "lab", "--model", "rate-state-ageing", "--t-end", "10", *argv)
    assert code == 2 and message in err and len(err.strip().splitlines()) == 1


def test_simulate_model_errors(capsys):
    code, _out, err = _run(capsys, "simulate", "lab", "--model", "rate-state-ageing")
    assert code == 2 and "--model needs --t-end" in err


def test_simulate_model_takes_scipy_s_methods(capsys):
    """``--method radau`` runs a model file on scipy's Radau: after a velocity step 0 -> 1e-6 -> 1e-5 m/s the
    spring carries the ageing law's steady friction sigma (mu0 + (a - b) ln(V2/V0)) at 10 um/s, as the engine's."""
    code, out, err = _run(capsys, "simulate", "lab", "--model", "rate-state-ageing", "--t-end", "400",
                          "--steps", "0:1e-6,100:1e-5", "--method", "radau", "--rtol", "1e-8", "--json")
    assert code == 0, err
    r = json.loads(out)
    steady = 1.0 * (0.6 + (0.01 - 0.015) * math.log(1e-5 / 1e-6))
    assert r["method"] == "radau" and r["summary"]["spring_force_min"] == pytest.approx(steady, rel=1e-6)
    assert r["summary"]["spring_force_max"] == pytest.approx(steady, rel=1e-6)


def test_a_scene_of_a_model_file_writes_its_csv_and_plot(capsys, tmp_path):
    scene = tmp_path / "ageing.toml"
    scene.write_text('[params]\nmodel = "rate-state-ageing"\npreset = "lab"\nk = 600.0\n\n[run]\nt_end = 50.0\n')
    csv, png = tmp_path / "run.csv", tmp_path / "run.png"
    code, _out, _err = _run(capsys, "simulate", str(scene), "--csv", str(csv), "--plot", str(png))
    assert code == 0 and png.read_bytes()[:4] == b"\x89PNG"
    head, first = csv.read_text().splitlines()[:2]       # the CSV of every scene, with the model's state column
    assert head == "run,t [s],s [m],x [m],spring_force [N],v [m/s],theta [?],stuck [0/1]"
    assert len(first.split(",")) == 8 and first.startswith("ageing,0.0,")


def test_friction_not_finite_at_steady_sliding_is_a_one_line_error(capsys, tmp_path):
    path = tmp_path / "sqrtlaw.toml"        # sqrt(theta - 2 Dc/V) is not real at theta = Dc/V
    path.write_text(load_model("rate-state-ageing").source.replace(
        'friction = "sigma*(mu0 + a*log(v/V0) + b*log(V0*theta/Dc))"',
        'friction = "sigma*(mu0 + a*log(v/V0) + b*sqrt(theta - 2*Dc/V))"'))
    code, _out, err = _run(capsys, "stability", "lab", "--model", str(path))
    assert code == 2 and "the friction is not finite at steady sliding" in err and err.count("\n") == 1
