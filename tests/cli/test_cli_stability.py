"""``granfric stability`` / ``export``: JSON contract, agreement with derivations, errors."""
import json
import subprocess
import sys

import numpy as np
import pytest

import granfric as g
from granfric.analysis.stability import NO_HOPF
from granfric.cli import main

KEYS = {"params", "fixed_point", "k_star", "k_star_quasistatic", "omega", "F_c", "dFc_dV",
        "eigenvalues", "stable", "l1", "criticality", "l1_enclosure", "bautin_distance", "criticality_note"}


def run_json(capsys, *argv):
    assert main(list(argv)) == 0
    return json.loads(capsys.readouterr().out)


def test_dry_json_contract(capsys):
    r = run_json(capsys, "stability", "dry", "--set", "V=110e-6", "--json")
    assert set(r) >= KEYS
    assert set(r["fixed_point"]) == {"s", "v", "z"} and r["model"]["name"] == "lzh"
    p = g.preset("dry", V=110e-6)
    assert r["params"] == dict(p)  # the model file's parameters, then m, k, V
    assert r["k_star"] == pytest.approx(float(g.k_star(p)), rel=1e-14)
    assert r["k_star_quasistatic"] == pytest.approx(float(g.k_star_quasistatic(p)), rel=1e-14)
    # printed Eq. (8) evaluated by hand at the dry preset
    assert r["fixed_point"]["z"] == pytest.approx(8e-6 * 0.1 * 110e-6 / (8e-6 + 0.1 * 110e-6), rel=1e-14)
    assert r["stable"] is False and r["k_star"] > 135  # fig:f2 is in the stick-slip regime
    ev = np.array([complex(a, b) for a, b in r["eigenvalues"]])
    assert np.allclose(np.sort_complex(ev), np.sort_complex(g.eigenvalues(p)))


def test_wet_json(capsys):
    r = run_json(capsys, "stability", "wet", "--set", "V=0.2e-6", "--json")
    p = g.preset("wet", V=0.2e-6)
    assert r["k_star"] == pytest.approx(float(g.k_star(p)), rel=1e-14)
    assert r["omega"] == pytest.approx(float(g.hopf_omega(p)), rel=1e-14)
    assert r["stable"] == (r["k_star"] < 110)


def test_json_label_from_the_enclosure_near_a_bautin_point(capsys):
    # 1e-7 above the wet set's first Bautin point: l1 = +2.336e-5 (50-digit mpmath, tests/analysis/test_enclosure.py),
    # where the double route alone gives the wrong sign
    r = run_json(capsys, "stability", "wet", "--set", "k=50", "--set", f"V={1.79998156057e-6 * (1 + 1e-7)!r}", "--json")
    lo, hi = r["l1_enclosure"]
    assert 2.3361e-5 < lo <= hi < 2.3363e-5 and r["criticality"] == "subcritical"
    assert r["bautin_distance"] is None


def test_quasistatic_has_null_inertial_k_star(capsys):
    r = run_json(capsys, "stability", "dry", "--set", "m=0", "--json")
    assert r["k_star"] is None and r["k_star_quasistatic"] > 0 and len(r["eigenvalues"]) == 2


def test_no_hopf_reported(capsys):
    """relax: beta/R <= nu/eta (Sec. IV C: no Hopf point); the reason states the slope dF_c/dV at this V, here
    positive (velocity strengthening), and that slope is the central difference of F_c in V."""
    r = run_json(capsys, "stability", "relax", "--json")
    p = g.preset("relax")
    assert p.beta / p.R <= p.nu / p.eta
    assert r["hopf"]["exists"] is False and r["k_star"] is None and r["omega"] is None and r["stable"] is True
    h = 1e-4 * p.V
    Fc = [run_json(capsys, "stability", "relax", "--set", f"V={V!r}", "--json")["F_c"] for V in (p.V - h, p.V + h)]
    slope = (Fc[1] - Fc[0]) / (2 * h)
    assert r["dFc_dV"] == pytest.approx(slope, rel=1e-6) and r["dFc_dV"] > 0
    reason = r["hopf"]["reason"]
    assert reason.startswith(NO_HOPF) and "velocity-strengthening" in reason
    assert f"dF_c/dV = {r['dFc_dV']:.6g} kg/s > 0" in reason


def test_table_has_units(capsys):
    assert main(["stability", "wet"]) == 0
    out = capsys.readouterr().out
    assert "N/m" in out and "rad/s" in out and "kg/s" in out


@pytest.mark.parametrize("argv,fragment", [
    (["stability", "sand"], "unknown preset 'sand'; valid presets: dry"),
    (["stability", "dry", "--set", "Q=1"], "unknown parameter 'Q'"),
    (["stability", "dry", "--set", "V"], "malformed --set 'V'"),
    (["stability", "dry", "--set", "V=fast"], "value must be a number"),
    (["stability", "dry", "--set", "k=-3"], "need k > 0"),
    (["stability", "dry", "--set", "eta=nan"], "must be finite"),
])
def test_errors_one_line_exit_2(argv, fragment):
    proc = subprocess.run([sys.executable, "-m", "granfric.cli", *argv], capture_output=True, text=True)
    assert proc.returncode == 2
    assert fragment in proc.stderr
    assert "Traceback" not in proc.stderr and len(proc.stderr.strip().splitlines()) == 1
    assert proc.stdout == ""


def test_help_explains():
    proc = subprocess.run([sys.executable, "-m", "granfric.cli", "stability", "--help"], capture_output=True, text=True)
    assert proc.returncode == 0 and "critical spring stiffness" in proc.stdout and "SI" in proc.stdout


def test_export_format_choices_are_the_export_formats():
    from granfric.cli.stability import EXPORT_CHOICES
    from granfric.model.export import ALL_FORMATS

    assert set(EXPORT_CHOICES) == {*ALL_FORMATS, "all"}


def test_export_pdf_without_tex_is_one_line(monkeypatch, tmp_path, capsys):
    import shutil

    from granfric.cli import main

    real_which = shutil.which
    monkeypatch.setattr(shutil, "which", lambda name, *a, **k: None if "tex" in name else real_which(name, *a, **k))
    rc = main(["export", "--format", "pdf", "--out", str(tmp_path)])
    err = capsys.readouterr().err
    assert rc == 2 and err.startswith("granfric: error: ") and err.count("\n") == 1, err
    assert "texlive-latex-base" in err
    assert not any(tmp_path.iterdir())


@pytest.mark.parametrize("preset", ["dry", "wet", "relax"])
def test_the_paper_preset_and_its_model_file_are_one_summary(capsys, preset):
    # `stability dry` takes the paper's Params, `--model lzh dry` the ModelParams of its file: one output
    plain = run_json(capsys, "stability", preset, "--json")
    name = "lzh-coupled" if preset == "relax" else "lzh"
    assert run_json(capsys, "stability", "--model", name, preset, "--json") == plain


def test_rate_state_summary_has_the_same_keys(capsys):
    plain = run_json(capsys, "stability", "dry", "--json")
    r = run_json(capsys, "stability", "--model", "rate-state-ageing", "lab", "--json")
    assert set(r) == set(plain) and set(r["model"]) == set(plain["model"])
    assert set(r["fixed_point"]) == {"s", "v", "theta"} and r["criticality"] == "subcritical"
