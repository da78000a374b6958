"""``granfric models`` and ``--model`` on the commands: listing, --show round trip, JSON contract, errors."""
from __future__ import annotations

import json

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
