"""Exports of any model's closed forms: the Python module evaluates to the analysis, the JSON parses back,
the LaTeX compiles."""
from __future__ import annotations

import importlib.util
import json
import shutil
import subprocess

import pytest
import sympy as sp

from granfric.analysis.hopf import critical_stiffness, steady_values
from granfric.model.catalog import load_model
from granfric.model.model_export import export_model


def _module(path):
    spec = importlib.util.spec_from_file_location(path.stem, path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


@pytest.mark.parametrize("name, preset", [("rate-state-ageing", "lab"), ("lzh", "dry"), ("rate-state-two", "lab")])
def test_python_export_evaluates_to_the_analysis(tmp_path, name, preset):
    M = load_model(name)
    p = M.values(preset)
    mod = _module(export_model(M, "python", tmp_path))
    assert mod.__doc__ and mod.k_star.__doc__
    ks = mod.k_star(*p.values())
    ks = max(ks) if isinstance(ks, list) else ks
    assert float(ks) == pytest.approx(critical_stiffness(p), rel=1e-12)
    y, _route = steady_values(p)
    assert [float(x) for x in mod.steady_state(*p.values())] == pytest.approx(list(y), rel=1e-14)


def test_json_export_parses_back_to_the_derivation(tmp_path):
    M = load_model("rate-state-slip")
    doc = json.loads(export_model(M, "json", tmp_path).read_text())
    assert doc["state"] == ["s", "v", "theta"] and doc["parameters"]["Dc"] == "m"
    (kqs,) = doc["closed_forms"]["k_star_quasistatic"]["sympy"]
    sigma, a, b, Dc = (M.symbols[n] for n in ("sigma", "a", "b", "Dc"))
    assert sp.simplify(sp.sympify(kqs, locals={n: M.symbols[n] for n in ("sigma", "a", "b", "Dc")})
                       - sigma * (b - a) / Dc) == 0


@pytest.mark.skipif(shutil.which("pdflatex") is None, reason="pdflatex is not installed (make test installs it)")
def test_latex_export_compiles(tmp_path):
    tex = export_model(load_model("rate-state-two"), "latex", tmp_path)
    run = subprocess.run(["pdflatex", "-interaction=nonstopmode", "-halt-on-error", tex.name], cwd=tmp_path,
                         capture_output=True, text=True, timeout=120)
    assert run.returncode == 0, run.stdout[-2000:]
