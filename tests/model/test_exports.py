"""Closed-form exports: committed outputs are fresh, and the exported code, units and document are right."""
import importlib.util
import json
import re
import shutil
import subprocess
import sys
from fractions import Fraction
from pathlib import Path

import numpy as np
import pytest
import sympy as sp
from _strategies import physical_params
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import granfric as g
from granfric.analysis import numeric
from granfric.model import export as export_mod
from granfric.model.derivation import derive
from granfric.model.equations import PARAM_SYMBOLS, TILDE
from granfric.model.export import ALL_FORMATS, FORMATS, ExportError, export
from granfric.model.paper_quantities import VARIANTS
from granfric.model.paper_tex import fd_check_eq12
from granfric.model.params import PARAM_INFO
from granfric.model.texlayout import Layout, tex, tex_width

ROOT = Path(__file__).resolve().parents[2]
COMMITTED = ROOT / "derivations" / "out"
HAVE_TEX = shutil.which("pdflatex") is not None and shutil.which("pdftotext") is not None
NO_TEX = "pdflatex and pdftotext are not installed (apt-get install texlive-latex-base poppler-utils)"


@pytest.fixture(scope="module")
def fresh(tmp_path_factory):
    out = tmp_path_factory.mktemp("exports")
    return {fmt: export(fmt, out, "lzh") for fmt in FORMATS}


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
        assert mod.paper_k_star_inertial(*args) == pytest.approx(float(g.k_star(p)), rel=1e-13)
        assert mod.paper_k_star_quasistatic(*args) == pytest.approx(float(g.k_star_quasistatic(p)), rel=1e-13)
        assert mod.paper_F_c_inertial(*args) == pytest.approx(float(g.steady_friction(p)), rel=1e-13)
        assert np.allclose(mod.paper_jacobian_inertial(*args), g.jacobian(p), rtol=1e-13)


def test_json_and_latex_content(fresh):
    data = json.loads(fresh["json"].read_text())["paper"]
    assert data["arguments"] == ["nu", "eta", "m", "R", "z_m", "beta", "k", "V", "F_d", "A"]
    assert "Eq. (12)" in data["errata"]
    assert set(data["variants"]) == {"inertial", "quasistatic", "inertial_stress", "quasistatic_stress"}
    tex_text = fresh["latex"].read_text()
    assert tex_text.count(r"\begin{document}") == 1 and "Errata" in tex_text and r"\eta" in tex_text


def test_unknown_format():
    with pytest.raises(ValueError, match="valid formats: latex, python, json"):
        export("html", "/tmp", "lzh")


def test_formats_are_the_committed_text_formats_and_pdf_is_extra():
    assert FORMATS == ("latex", "python", "json")
    assert (*FORMATS, "pdf") == ALL_FORMATS


# ---------------------------------------------------------------- the Python module, on its own

#: runs in a fresh interpreter where sympy and granfric cannot be imported; answers one JSON request a line
_SERVER = r"""
import doctest, importlib.util, json, sys
sys.modules["sympy"] = None
sys.modules["granfric"] = None
import numpy as np
spec = importlib.util.spec_from_file_location("closed_forms", sys.argv[1])
mod = importlib.util.module_from_spec(spec)
spec.loader.exec_module(mod)
loaded = sorted(m for m in sys.modules if m.split(".")[0] in ("sympy", "granfric") and sys.modules[m] is not None)
print(json.dumps({"doctest": list(doctest.testmod(mod)), "loaded": loaded, "all": mod.__all__}), flush=True)
for line in sys.stdin:
    req = json.loads(line)
    args = [np.asarray(req["params"][name]) for name, _unit in mod.ARGUMENTS]
    out = {}
    for fname in req["functions"]:
        value = getattr(mod, fname)(*args)
        out[fname] = [np.asarray(v).tolist() for v in value] if isinstance(value, tuple) else value.tolist()
    print(json.dumps(out), flush=True)
"""


@pytest.fixture(scope="module")
def isolated(fresh):
    """The generated module in a subprocess without sympy and granfric: ``call(variant, points) -> results``."""
    proc = subprocess.Popen([sys.executable, "-c", _SERVER, str(fresh["python"])], stdin=subprocess.PIPE,
                            stdout=subprocess.PIPE, text=True)
    hello = json.loads(proc.stdout.readline())

    def call(variant, points):
        quantities = derive(variant.inertia, variant.stress_coupled)
        names = [f"paper_{q}_{variant.key}" for q in quantities]
        assert set(names) <= set(hello["all"])
        params = {name: [getattr(p, name) for p in points] for name in g.PARAM_INFO}
        proc.stdin.write(json.dumps({"params": params, "functions": names}) + "\n")
        proc.stdin.flush()
        return {n[len("paper_"): -len(variant.key) - 1]: np.array(v, dtype=float)
                for n, v in json.loads(proc.stdout.readline()).items()}

    call.hello = hello
    yield call
    proc.stdin.close()
    proc.wait(timeout=30)


def test_generated_module_needs_neither_sympy_nor_granfric(isolated):
    assert isolated.hello["loaded"] == []
    failed, attempted = isolated.hello["doctest"]
    assert attempted >= 1 and failed == 0


def _checkers(points, inertia):
    """granfric's lambdified checkers (granfric.analysis.numeric) at ``points``, evaluated there as arrays."""
    base = points[0]
    over = {name: np.array([getattr(p, name) for p in points]) for name in g.PARAM_INFO}
    fp = numeric.fixed_point(base, **over)
    out = {f"fp_{k}": fp[k] for k in ("s", "l", "v", "z")}
    out["k_star"] = numeric.k_star(base, **over)
    out["omega_sq"] = numeric.hopf_omega(base, **over) ** 2
    out["crossing_speed"] = numeric.crossing_speed(base, **over)
    out["F_c"] = numeric.steady_friction(base, **over)
    out["dFc_dV"] = numeric.steady_friction_slope(base, **over)
    out["jacobian"] = np.moveaxis(np.array([numeric.jacobian(p) for p in points]), 0, -1)
    sc = bool(base.A)
    args = tuple(over.values())
    for name in ("charpoly", "routh_hurwitz", "hopf_condition") + (("third_eigenvalue",) if inertia else ()):
        value = numeric.lambdified(name, inertia, sc)(*args)
        out[name] = np.array(np.broadcast_arrays(*value)) if isinstance(value, tuple) else np.asarray(value)
    return out


def _agree(name, got, want):
    want = np.broadcast_to(np.asarray(want, dtype=float), got.shape)
    ok = np.isfinite(want)
    assert ok.mean() >= 0.5, f"{name}: the checker is undefined at most points"
    np.testing.assert_allclose(got[ok], want[ok], rtol=1e-12, atol=0, err_msg=name)


@pytest.mark.parametrize("variant", VARIANTS, ids=[v.key for v in VARIANTS])
def test_generated_module_equals_lambdified_checkers(isolated, variant):
    strategy = st.lists(physical_params(quasistatic=not variant.inertia, stress=variant.stress_coupled),
                        min_size=12, max_size=12)

    @settings(max_examples=8, deadline=None, suppress_health_check=[HealthCheck.too_slow])
    @given(points=strategy)
    def check(points):
        got = isolated(variant, points)
        want = _checkers(points, variant.inertia)
        assert set(got) == set(derive(variant.inertia, variant.stress_coupled))
        for name, value in want.items():
            _agree(name, got[name], value)

    check()


def test_generated_module_broadcasts(fresh):
    spec = importlib.util.spec_from_file_location("closed_forms", fresh["python"])
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    p = g.preset("dry").as_dict()
    V = np.geomspace(1e-6, 1e-3, 5)[:, None]
    k = np.array([100.0, 200.0, 400.0])[None, :]
    args = [V if n == "V" else k if n == "k" else v for n, v in p.items()]
    assert mod.paper_k_star_inertial(*args).shape == (5, 3)  # k* does not depend on k: broadcast anyway
    assert mod.paper_fp_v_inertial(*args).shape == (5, 3)
    assert mod.paper_jacobian_inertial(*args).shape == (3, 3, 5, 3)
    assert all(c.shape == (5, 3) for c in mod.paper_charpoly_inertial(*args))
    for i in range(5):
        for j in range(3):
            point = {**p, "V": float(V[i, 0]), "k": float(k[0, j])}
            assert mod.paper_jacobian_inertial(*args)[:, :, i, j] == pytest.approx(
                mod.paper_jacobian_inertial(*point.values()), rel=1e-15)
    assert isinstance(mod.paper_k_star_inertial(*p.values()), np.floating)


# ---------------------------------------------------------------- units and JSON


def _exponents(unit: str) -> tuple[Fraction, Fraction, Fraction]:
    """(kg, m, s) exponents of a unit string such as ``m/(N s)`` or ``rad^2/s^2``."""
    kg, m, s = sp.symbols("kg m s", positive=True)
    names = {"kg": kg, "m": m, "s": s, "N": kg * m / s**2, "rad": sp.Integer(1)}
    expr = sp.sympify(re.sub(r"(?<=[\w)])\s+(?=[\w(])", "*", unit).replace("^", "**"), locals=names)
    powers = sp.powsimp(expr).as_powers_dict()
    return tuple(Fraction(int(sp.numer(powers.get(x, 0))), int(sp.denom(powers.get(x, 0)))) for x in (kg, m, s))


_DIMS = {"nu": (1, 0, -1), "eta": (0, 0, 1), "m": (1, 0, 0), "R": (0, 1, 0), "z_m": (0, 1, 0),
         "beta": (1, 1, -2), "k": (1, 0, -2), "V": (0, 1, -1), "F_d": (1, 1, -2), "A": (-1, 0, 2)}


def _scaling(expr, rng) -> tuple[float, float, float]:
    """(kg, m, s) exponents of ``expr``, measured: rescale the units by 2, 3, 5 at a random exact point."""
    point = {sym: sp.Rational(int(rng.integers(1, 50)), int(rng.integers(1, 50))) for sym in PARAM_SYMBOLS}
    base = expr.xreplace(point)
    out = []
    for axis in range(3):
        scaled = {sym: val * 2 ** _DIMS[str(sym)][axis] for sym, val in point.items()}
        out.append(float(sp.log(expr.xreplace(scaled) / base, 2)))
    return tuple(out)


def test_json_units_are_the_dimensions_of_the_expressions(fresh):
    doc = json.loads(fresh["json"].read_text())
    assert doc["format_version"] == 3
    data = doc["paper"]
    assert data["units"] == {name: info[0] for name, info in PARAM_INFO.items()}
    rng = np.random.default_rng(7)
    for var in VARIANTS:
        quantities = data["variants"][var.key]["quantities"]
        for name, expr in derive(var.inertia, var.stress_coupled).items():
            unit = quantities[name]["unit"]
            items = list(expr) if isinstance(expr, (sp.MatrixBase, tuple)) else [expr]
            units = [u for row in unit for u in row] if name == "jacobian" else unit if isinstance(unit, list) \
                else [unit]
            assert len(units) == len(items), (var.key, name)
            for e, u in zip(items, units):
                if sp.sympify(e).is_number:
                    continue  # 0 and -1 entries carry no dimension of their own
                want = tuple(float(x) for x in _exponents(u))
                assert _scaling(sp.sympify(e), rng) == pytest.approx(want, abs=1e-9), (var.key, name, u)


def test_json_names_the_python_function_and_the_paper_equation(fresh):
    data = json.loads(fresh["json"].read_text())["paper"]
    inertial, qs = data["variants"]["inertial"]["quantities"], data["variants"]["quasistatic"]["quantities"]
    assert inertial["k_star"]["equation"] == "Eq. (9)" and qs["k_star"]["equation"] == "Eq. (10)"
    assert inertial["fp_z"]["equation"] == "Eq. (8)" and inertial["F_c"]["equation"] == "Eq. (11)"
    assert inertial["crossing_speed"]["equation"] is None
    assert data["variants"]["inertial_stress"]["quantities"]["k_star"]["reference"] == "at A = 0: Eq. (9)"
    names = {q["python"] for v in data["variants"].values() for q in v["quantities"].values()}
    assert {"paper_k_star_inertial", "paper_jacobian_quasistatic_stress"} <= names


def test_finite_differences_decide_the_erratum():
    c = fd_check_eq12("dry")
    p = g.preset("dry")
    assert c["relative_difference"] < 1e-6
    assert c["ratio"] == pytest.approx((p.R + p.eta * p.V) / p.z_m, rel=1e-12)  # the missing factor


# ---------------------------------------------------------------- the LaTeX document


def test_latex_uses_the_papers_symbols_and_numbers(fresh):
    text = fresh["latex"].read_text()
    assert re.search(r"[A-Za-z]~", text) is None  # sympy's names of the tilde symbols (beta~) never leak
    for sym in (r"\tilde{\beta}", r"\tilde{z_{m}}", r"\dot{\tilde{z}}", r"\tilde{m}\,\dot{\tilde{v}}"):
        assert sym in text
    for n in range(4, 13):
        if n != 7:  # Eq. (7) is the model itself
            assert f"\\tag{{{n}}}" in text, n
    for title in re.findall(r"\\paragraph\{([^}]*)\}", text):
        assert "_" not in re.sub(r"\$[^$]*\$", "", title), title


def test_layout_names_factors_without_changing_the_expression():
    expr = derive(True, True)["crossing_speed"]
    layout = Layout(60.0)
    rows = layout.rows("X", expr) + layout.aux_rows()
    assert layout.aux, "a 7000-character expression must be broken"
    assert all(tex_width(r) <= 60.0 + 1e-9 for r in rows)
    back = layout.shorten(expr, 60.0).xreplace({s: e for e, s in layout.aux.items()})
    assert sp.cancel(back - expr) == 0
    assert tex(TILDE["beta"]) == r"\tilde{\beta}" and tex(TILDE["z_m"]) == r"\tilde{z_{m}}"


def _pdflatex(tex_path: Path) -> str:
    subprocess.run(["pdflatex", "-interaction=nonstopmode", "-halt-on-error", tex_path.name], cwd=tex_path.parent,
                   capture_output=True, timeout=120)
    return tex_path.with_suffix(".log").read_text(errors="replace")


@pytest.mark.skipif(not HAVE_TEX, reason=NO_TEX)
def test_latex_compiles_without_errors_or_overfull_lines(fresh, tmp_path):
    tex_path = tmp_path / "lzh_closed_forms.tex"
    shutil.copyfile(fresh["latex"], tex_path)
    log = _pdflatex(tex_path)
    assert [line for line in log.splitlines() if line.startswith("!")] == []
    assert re.findall(r"Overfull \\hbox.*", log) == []
    assert tex_path.with_suffix(".pdf").exists()


@pytest.mark.skipif(not HAVE_TEX, reason=NO_TEX)
def test_pdf_export_shows_equation_numbers_and_the_erratum(tmp_path):
    pdf = export("pdf", tmp_path, "lzh")
    assert pdf == tmp_path / "lzh_closed_forms.pdf" and (tmp_path / "lzh_closed_forms.tex").exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["lzh_closed_forms.pdf", "lzh_closed_forms.tex"]
    text = subprocess.run(["pdftotext", "-layout", str(pdf), "-"], capture_output=True, text=True, check=True).stdout
    for n in range(8, 13):
        assert f"({n})" in text, n
    assert "Errata" in text and "(12), printed" in text and "(12), derived" in text
    assert "finite difference" in text.lower()


def test_pdf_export_without_pdflatex_says_how_to_install_and_writes_nothing(tmp_path, monkeypatch):
    monkeypatch.setattr(export_mod.shutil, "which", lambda name: None)
    with pytest.raises(ExportError, match="apt-get install texlive-latex-base") as err:
        export("pdf", tmp_path / "out", "lzh")
    assert "\n" not in str(err.value)
    assert not (tmp_path / "out").exists()
