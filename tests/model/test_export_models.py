"""The one export for any model: the Python module evaluates to the analysis, the JSON parses back, the LaTeX
compiles; the paper's model files get the paper's addition and every other model none."""
from __future__ import annotations

import importlib.util
import json
import shutil
import subprocess

import pytest
import sympy as sp

from granfric.analysis.hopf import critical_stiffness, steady_values
from granfric.model.catalog import load_model
from granfric.model.export import additions, export


def _module(path):
    spec = importlib.util.spec_from_file_location(path.stem, path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


@pytest.mark.parametrize("name, preset", [("rate-state-ageing", "lab"), ("lzh", "dry"), ("rate-state-two", "lab")])
def test_python_export_evaluates_to_the_analysis(tmp_path, name, preset):
    M = load_model(name)
    p = M.values(preset)
    mod = _module(export("python", tmp_path, M))
    assert mod.__doc__ and mod.k_star.__doc__
    assert [n for n, _unit in mod.PARAMETERS] == list(p)
    ks = mod.k_star(*p.values())
    ks = max(ks) if isinstance(ks, list) else ks
    assert float(ks) == pytest.approx(critical_stiffness(p), rel=1e-12)
    y, _route = steady_values(p)
    assert [float(x) for x in mod.steady_state(*p.values())] == pytest.approx(list(y), rel=1e-14)


def test_json_export_parses_back_to_the_derivation(tmp_path):
    M = load_model("rate-state-slip")
    doc = json.loads(export("json", tmp_path, M).read_text())
    assert doc["state"] == ["s", "v", "theta"] and doc["parameters"]["Dc"] == "m"
    (kqs,) = doc["closed_forms"]["k_star_quasistatic"]["sympy"]
    sigma, a, b, Dc = (M.symbols[n] for n in ("sigma", "a", "b", "Dc"))
    assert sp.simplify(sp.sympify(kqs, locals={n: M.symbols[n] for n in ("sigma", "a", "b", "Dc")})
                       - sigma * (b - a) / Dc) == 0


@pytest.mark.parametrize("name", ["rate-state-ageing", "rate-state-slip", "rate-state-two"])
def test_a_model_other_than_the_papers_gets_no_addition(tmp_path, name):
    M = load_model(name)
    assert additions(M) == []
    assert "paper" not in json.loads(export("json", tmp_path, M).read_text())
    assert "__all__" in (text := export("python", tmp_path, M).read_text()) and "paper_" not in text


@pytest.mark.parametrize("name", ["lzh", "lzh-coupled"])
def test_the_papers_model_files_get_the_papers_addition(name):
    assert [a.key for a in additions(load_model(name))] == ["paper"]


def test_lzh_export_holds_both_derivations_and_they_agree(tmp_path):
    """The base (linear analysis of the file lzh) and the addition (the paper's own derivation), two routes."""
    M = load_model("lzh")
    mod = _module(export("python", tmp_path, M))
    p = M.values("dry")
    paper_args = [p.get(n, 0.0) for n, _unit in mod.ARGUMENTS]  # A = 0: the file lzh
    assert float(mod.k_star(*p.values())) == pytest.approx(float(mod.paper_k_star_inertial(*paper_args)), rel=1e-13)
    assert float(mod.k_star_quasistatic(*p.values())) == pytest.approx(
        float(mod.paper_k_star_quasistatic(*paper_args)), rel=1e-13)
    assert float(mod.steady_friction_slope(*p.values())) == pytest.approx(
        float(mod.paper_dFc_dV_inertial(*paper_args)), rel=1e-13)
    doc = json.loads(export("json", tmp_path, M).read_text())
    assert doc["model"] == "lzh" and set(doc["closed_forms"]) >= {"k_star", "jacobian"}
    assert "Eq. (12)" in doc["paper"]["errata"]


def test_export_takes_a_model_name_or_file_and_names_the_file_after_the_model(tmp_path):
    path = export("json", tmp_path, "rate-state-two")
    assert path == tmp_path / "rate_state_two_closed_forms.json" and json.loads(path.read_text())["model"] == \
        "rate-state-two"


@pytest.mark.skipif(shutil.which("pdflatex") is None, reason="pdflatex is not installed (make test installs it)")
@pytest.mark.parametrize("name", ["rate-state-two", "rate-state-ageing"])
def test_latex_export_compiles(tmp_path, name):
    tex = export("latex", tmp_path, load_model(name))
    run = subprocess.run(["pdflatex", "-interaction=nonstopmode", "-halt-on-error", tex.name], cwd=tmp_path,
                         capture_output=True, text=True, timeout=120)
    assert run.returncode == 0, run.stdout[-2000:]
