"""Closed-form exports: committed outputs are fresh, and the exported code is right."""
import importlib.util
import json
from pathlib import Path

import numpy as np
import pytest

import granfric as g
from granfric.model.export import FORMATS, export

ROOT = Path(__file__).resolve().parents[2]
COMMITTED = ROOT / "derivations" / "out"


@pytest.fixture(scope="module")
def fresh(tmp_path_factory):
    out = tmp_path_factory.mktemp("exports")
    return {fmt: export(fmt, out) for fmt in FORMATS}


@pytest.mark.parametrize("fmt", FORMATS)
def test_committed_exports_are_not_stale(fresh, fmt):
    committed = COMMITTED / fresh[fmt].name
    assert committed.exists(), f"run `python derivations/generate.py` to create {committed}"
    assert committed.read_text() == fresh[fmt].read_text(), (
        f"{committed} is stale: run `python derivations/generate.py` and commit the result")


def test_exported_python_matches_lambdified(fresh):
    spec = importlib.util.spec_from_file_location("closed_forms", fresh["python"])
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    for name in ("dry", "wet"):
        p = g.preset(name)
        args = tuple(p.as_dict().values())
        assert mod.k_star_inertial(*args) == pytest.approx(float(g.k_star(p)), rel=1e-13)
        assert mod.k_star_quasistatic(*args) == pytest.approx(float(g.k_star_quasistatic(p)), rel=1e-13)
        assert mod.F_c_inertial(*args) == pytest.approx(float(g.steady_friction(p)), rel=1e-13)
        assert np.allclose(mod.jacobian_inertial(*args), g.jacobian(p), rtol=1e-13)


def test_json_and_latex_content(fresh):
    data = json.loads(fresh["json"].read_text())
    assert data["arguments"] == ["nu", "eta", "m", "R", "z_m", "beta", "k", "V", "F_d", "A"]
    assert "Eq. (12)" in data["errata"]
    assert set(data["variants"]) == {"inertial", "quasistatic", "inertial_stress", "quasistatic_stress"}
    tex = fresh["latex"].read_text()
    assert tex.count(r"\begin{document}") == 1 and "Errata" in tex and r"\eta" in tex


def test_unknown_format():
    with pytest.raises(ValueError, match="valid formats: latex, python, json"):
        export("html", "/tmp")
