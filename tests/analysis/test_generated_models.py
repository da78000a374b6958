"""The generated modules of any model (:func:`granfric.analysis.generated.model_module`) and the one stability route.

Independent routes: 30-digit ``evalf`` of the model layer's sympy derivations (what the generated text
prints), the paper's Params against its model file, a fresh process with sympy's symbolic entry points
disabled, and the Bautin points of :func:`granfric.analysis.hopf.bautin_points` for the distance of an
undecided label.
"""
import numpy as np
import pytest
import sympy as sp
from _fresh import loaded_after

import granfric as g
from granfric.analysis import generated, hopf
from granfric.analysis.stability import stability_report
from granfric.model.catalog import BUILTIN_DIR, load_model, model_from_toml
from granfric.model.linear import linearize, steady_friction_slope, steady_state


def _evalf(expr, subs: dict) -> float:
    return float(sp.sympify(expr).evalf(30, subs=subs))


@pytest.mark.parametrize(("preset", "name"), [("dry", "lzh"), ("relax", "lzh-coupled")])
def test_the_papers_params_and_its_model_file_share_one_module(preset, name):
    """The key of a Params is the text of its model file, read without parsing: the same module as the file's."""
    P = g.preset(preset)
    assert generated.model_identity(P) == (name, load_model(name).source)
    assert hopf._point(P) is hopf._point(load_model(name).values(preset))


def test_values_of_any_model_file_are_keyed_on_its_text():
    """ModelParams of a model file give its name and text (the file read independently here); two loads of the
    same text, distinct Model objects, share one module."""
    M = load_model("rate-state-ageing")
    p = M.values("lab")
    text = (BUILTIN_DIR / "rate-state-ageing.toml").read_text()
    assert (p.model_name, p.model_text) == ("rate-state-ageing", text)
    assert generated.model_identity(p) == ("rate-state-ageing", text)
    q = model_from_toml(text).values("lab")
    assert q.model is not M and hopf._point(p) is hopf._point(q)


def test_the_papers_values_read_their_file_text_without_sympy():
    code = "from granfric.model.params import preset\nprint(len(preset('relax').model_text))\n"
    loaded, printed = loaded_after(code, heavy=("sympy",))
    assert loaded == [] and int(printed) == len((BUILTIN_DIR / "lzh-coupled.toml").read_text())


@pytest.mark.parametrize("inertia", [True, False])
def test_generated_functions_are_the_derivation(inertia):
    """Steady sliding, the Jacobian there, its k* roots and dF_c/dV of rate-state-ageing against 30-digit evalf."""
    M = load_model("rate-state-ageing")
    p = M.values("lab", m=0.01 if inertia else 0.0)
    subs = dict(zip(M.parameter_symbols, p.values()))
    steady = steady_state(M)
    y = np.array(hopf._point(p).steady(*p.values()), dtype=float)
    want = [_evalf(steady[x], subs) for x in M.state_symbols(True)]
    np.testing.assert_allclose(y, want, rtol=1e-14)
    lin, mod = linearize(M, inertia), hopf._linear(p, inertia)
    J = np.array(mod.jacobian(*p.values(), *y), dtype=float)
    np.testing.assert_allclose(J, [[_evalf(e, subs) for e in row] for row in lin.jacobian.tolist()], rtol=1e-13,
                               atol=1e-13 * np.abs(J).max())
    roots = np.atleast_1d(mod.k_roots(*p.values()))
    np.testing.assert_allclose(np.sort(roots.real), sorted(_evalf(r, subs) for r in lin.k_star), rtol=1e-13)
    assert hopf.steady_friction_at(p)[1] == pytest.approx(_evalf(steady_friction_slope(M), subs), rel=1e-13)


def test_generated_modules_carry_numpydoc_docstrings():
    p = load_model("rate-state-ageing").values("lab")
    for part, name in (("steady", "steady"), ("steady", "steady_equations"), ("linear1", "jacobian"),
                       ("linear0", "k_roots"), ("forms1", "forms"), ("friction", "dFc_dV")):
        doc = getattr(hopf._point(p, part), name).__doc__
        assert "Parameters\n    ----------" in doc and "Returns\n    -------" in doc, name


def test_steady_sliding_alone_derives_no_k_star(monkeypatch, tmp_path):
    """steady_values of a four-dimensional law writes the steady module only: no Jacobian, no k* derived."""
    from _models import MEMORY

    from granfric.model.catalog import model_from_toml
    monkeypatch.setenv("GRANFRIC_CACHE_DIR", str(tmp_path))
    generated.clear_memory()
    y, route = hopf.steady_values(model_from_toml(MEMORY).values("dry"))
    assert route == "symbolic" and y.shape == (4,)
    files = [f.name for f in (tmp_path / generated.SUBDIR).glob("*.py")]
    assert len(files) == 1 and files[0].startswith("lzh-memory-steady-"), files


WARM_NO_SYMBOLIC = """
import sympy
def refused(*args, **kwargs):
    raise AssertionError("symbolic work in a warm process")
for name in ("lambdify", "solve", "diff", "simplify", "factor", "cancel"):
    setattr(sympy, name, refused)
sympy.Matrix.diff = sympy.Matrix.jacobian = refused
import granfric as g
from granfric.analysis.stability import stability_report
M = g.load_model("rate-state-ageing")
out = [stability_report(p) for p in (M.values("lab"), M.values("lab", m=0.0))]
out.append(stability_report(g.load_model("rate-state-two").values("lab")))
print(out[0]["criticality"], out[1]["criticality"], out[2]["model"]["steady_state"])
"""
PREPARE = ("import granfric as g\nfrom granfric.analysis.stability import stability_report\n"
           "M = g.load_model('rate-state-ageing')\n[stability_report(p) for p in (M.values('lab'), "
           "M.values('lab', m=0.0))]\nstability_report(g.load_model('rate-state-two').values('lab'))\n")


def test_a_warm_process_does_no_symbolic_work():
    """Once the modules of a model are generated, its stability report calls none of sympy's derivations."""
    loaded_after(PREPARE)
    _loaded, printed = loaded_after(WARM_NO_SYMBOLIC)
    assert printed.split() == ["subcritical", "degenerate", "symbolic"]


def test_warm_report_of_the_papers_preset_imports_no_sympy():
    code = "import granfric as g\nr = g.stability_report(g.preset('wet'))\nprint(r['criticality'])\n"
    loaded_after(code, heavy=("sympy", "scipy"))
    loaded, printed = loaded_after(code, heavy=("sympy", "scipy"))
    assert loaded == [] and printed.strip() == "supercritical"


def test_the_label_of_a_certified_l1_says_where_it_comes_from():
    r = stability_report(g.preset("dry"))
    assert r["criticality"] == "subcritical" and r["l1_enclosure"][0] > 0 and r["bautin_distance"] is None
    assert r["criticality_note"] == "from the ball enclosure of l1"


def test_undecided_carries_the_distance_to_the_bautin_point(monkeypatch):
    """Where the enclosure contains 0 the label is undecided, with the distance to the Bautin point.

    The Bautin intervals are one ulp wide, so every binary V of the presets gets a
    certified label; an enclosure that cannot exclude 0 is imposed at the asked V only.
    """
    (b,) = hopf.bautin_points(g.preset("wet"), 1e-6, 3e-6, n=20)
    V = b.V_interval[0] * (1 + 1e-9)
    real = hopf._enclose

    def enclose(p, V_, root, inertia, *, second=False, omega=None):
        if V_ == V and not second:
            return (-1.0, 1.0), None
        return real(p, V_, root, inertia, second=second, omega=omega)

    monkeypatch.setattr(hopf, "_enclose", enclose)
    r = stability_report(g.preset("wet", V=V))
    assert r["criticality"] == "undecided" and r["l1_enclosure"] == [-1.0, 1.0]
    assert r["bautin_distance"] == pytest.approx(1e-9, rel=1e-3)
    assert r["criticality_note"] == "the enclosure of l1 contains 0: the sign is not certified"
