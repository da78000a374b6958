"""Generated numeric modules: equal to the lambdified and evalf'd derivation, regenerated on a model change.

Independent routes: ``sympy.lambdify(..., cse=True)`` of the derived expressions at run
time (the route the generated text replaces: results must be identical to the bit),
30-digit ``evalf`` of the same expressions, ``sympy.diff`` of the field for the
derivative tensors, and the generic per-point normal-form engine for l1.
"""
import json
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import sympy as sp
from _fresh import loaded_after
from _strategies import physical_params
from hypothesis import given, settings

import granfric as g
from granfric.analysis import generated
from granfric.analysis.compiled import hopf_summary
from granfric.analysis.lyapunov import NumericForms
from granfric.analysis.normal_form import MultilinearForms, first_lyapunov_coefficient
from granfric.model import cache as model_cache
from granfric.model.derivation import derive
from granfric.model.equations import PARAM_SYMBOLS, STATE, SYMBOLS, field, state_symbols
from granfric.model.params import preset

ROOT = Path(__file__).resolve().parents[2]
VARIANTS = [(True, False), (True, True), (False, False), (False, True)]


@pytest.fixture
def fresh_memory():
    generated.clear_memory()
    yield
    generated.clear_memory()


def _args(p):
    return tuple(p.as_dict().values())


def _variant(p, inertia, stress):
    """``p`` as a point of the model variant: m = 0 without inertia, A = 0 without the stress coupling."""
    return p.replace(m=p.m if inertia else 0.0, A=p.A if stress else 0.0)


def _as_array(value):
    return np.array(value, dtype=float)


def _lambdify(expr, args=PARAM_SYMBOLS, cse=True):
    if isinstance(expr, sp.MatrixBase):
        expr = expr.tolist()
    return sp.lambdify(args, expr, modules="numpy", cse=cse)


def _evalf(expr, p):
    sub = dict(zip(PARAM_SYMBOLS, _args(p)))
    if isinstance(expr, sp.MatrixBase):
        expr = expr.tolist()
    if isinstance(expr, (list, tuple)):
        return [_evalf(e, p) for e in expr]
    return float(sp.sympify(expr).evalf(30, subs=sub))


# ---------------------------------------------------------------------------
# the checkers
# ---------------------------------------------------------------------------
@pytest.mark.parametrize("inertia,stress", VARIANTS)
@settings(max_examples=10)
@given(data=physical_params(stress=True))
def test_checkers_equal_runtime_lambdify_bit_for_bit(inertia, stress, data):
    p, d = _variant(data, inertia, stress), derive(inertia, stress)
    mod = generated.module("checkers", inertia, stress)
    assert set(mod.NAMES) == set(d)
    for name, expr in d.items():
        got = _as_array(getattr(mod, name)(*_args(p)))
        want = _as_array(_lambdify(expr)(*_args(p)))
        np.testing.assert_array_equal(got, want, err_msg=name)


@pytest.mark.parametrize("inertia,stress", VARIANTS)
@settings(max_examples=5)
@given(data=physical_params(stress=True))
def test_checkers_equal_evalf(inertia, stress, data):
    p, d = _variant(data, inertia, stress), derive(inertia, stress)
    for name in ("fp_s", "fp_z", "k_star", "omega_sq", "F_c", "dFc_dV", "jacobian", "routh_hurwitz"):
        got = _as_array(g.lambdified(name, inertia, stress)(*_args(p)))
        exact = np.array(_evalf(d[name], p))
        scale = np.max(np.abs(exact)) if exact.size > 1 else np.abs(exact)
        np.testing.assert_allclose(got, exact, rtol=1e-11, atol=1e-13 * scale, err_msg=name)


def test_docstrings_give_arguments_units_and_equation():
    doc = g.lambdified("k_star").__doc__
    assert "Eq. 9" in doc and "N/m" in doc
    assert "nu, eta, m, R, z_m, beta, k, V, F_d, A" in doc and "nu [kg/s]" in doc and "A [m/N]" in doc
    assert "Expression:" in doc
    assert "Eq. 10" in g.lambdified("k_star", inertia=False).__doc__
    assert "Eq. 11" in g.lambdified("F_c").__doc__
    forms_doc = generated.module("hopf", True, False).forms.__doc__
    assert "s [m], v [m/s], z [m]" in forms_doc


def test_unknown_quantity_names_the_available_ones():
    with pytest.raises(KeyError, match=r"no derived quantity 'k_starr'; available: .*k_star"):
        g.lambdified("k_starr")


# ---------------------------------------------------------------------------
# what the Hopf analysis evaluates at a point
# ---------------------------------------------------------------------------
@pytest.mark.parametrize("stress", [False, True])
@settings(max_examples=10)
@given(data=physical_params(stress=True))
def test_hopf_forms_equal_runtime_lambdify_and_diff(stress, data):
    p = data.replace(A=data.A if stress else 0.0)
    mod = generated.module("hopf", True, stress)
    st = state_symbols(True)
    forms = MultilinearForms(field(True, stress), st, order=mod.FORMS_ORDER, params=PARAM_SYMBOLS)
    x0 = [float(v) for v in mod.fixed_point(*_args(p))]
    d = derive(True, stress)
    want_fp = _lambdify([d["fp_s"], d["fp_v"], d["fp_z"]])(*_args(p))
    assert x0 == [float(v) for v in want_fp]
    got = mod.forms(*x0, *_args(p))
    np.testing.assert_array_equal(_as_array(got), _as_array(forms._fn(*x0, *_args(p))))
    # the Jacobian block against sympy.diff of the field, evaluated exactly at the point
    at = {**dict(zip(st, x0)), **dict(zip(PARAM_SYMBOLS, _args(p)))}
    J = sp.Matrix(field(True, stress)).jacobian(st)
    A_got = NumericForms(mod.forms, 3, mod.FORMS_ORDER).evaluate_args(*x0, *_args(p))[1]
    A_exact = np.array(J.evalf(30, subs=at).tolist(), dtype=float)
    np.testing.assert_allclose(A_got, A_exact, rtol=1e-12, atol=1e-14 * np.abs(A_exact).max())


@settings(max_examples=8)
@given(p=physical_params())
def test_hopf_summary_l1_equals_the_per_point_engine(p):
    """Generated route of hopf_summary against first_lyapunov_coefficient (symbolic derivatives per call)."""
    r = hopf_summary(p)
    if r["l1"] is None:
        return
    pk = p.replace(k=r["k_star"])
    d = derive(True, False)
    sub = dict(zip(PARAM_SYMBOLS, _args(pk)))
    at = {x: float(d[f"fp_{x.name}"].evalf(30, subs=sub)) for x in STATE}
    at.update({SYMBOLS[n]: v for n, v in pk.as_dict().items()})
    nf = first_lyapunov_coefficient(field(True, False), STATE, at, tol=1e-7)
    assert r["omega"] == pytest.approx(nf.omega, rel=1e-9)
    assert r["l1"] == pytest.approx(nf.l1, rel=1e-6, abs=10 * nf.l1_err)


def test_quasistatic_hopf_module_equals_runtime_lambdify():
    p = preset("dry", m=0.0)
    d = derive(False, False)
    mod = generated.module("hopf", False, False)
    assert mod.k_star(*_args(p)) == _lambdify(d["k_star"], cse=False)(*_args(p))
    assert mod.det(*_args(p)) == _lambdify(d["charpoly"][-1], cse=False)(*_args(p))
    assert mod.k_star(*_args(p)) == pytest.approx(_evalf(d["k_star"], p), rel=1e-13)


# ---------------------------------------------------------------------------
# the cache: files, fingerprint, cache off
# ---------------------------------------------------------------------------
def test_written_once_and_read_back(tmp_path, monkeypatch, fresh_memory):
    monkeypatch.setenv("GRANFRIC_CACHE_DIR", str(tmp_path))
    first = generated.module("checkers", True, False)
    files = sorted((tmp_path / generated.SUBDIR).glob("checkers-inertia1-A0-*.py"))
    assert len(files) == 1 and first.__file__ == str(files[0])
    generated.clear_memory()
    mtime = files[0].stat().st_mtime_ns
    again = generated.module("checkers", True, False)
    assert again is not first and again.__file__ == first.__file__ and files[0].stat().st_mtime_ns == mtime
    assert again.k_star(*_args(preset("dry"))) == first.k_star(*_args(preset("dry")))


def test_key_is_the_fingerprint_of_model_and_generator(tmp_path, monkeypatch, fresh_memory):
    monkeypatch.setenv("GRANFRIC_CACHE_DIR", str(tmp_path))
    generator = {m: generated._digest(m) for m in generated.GENERATOR_MODULES}
    key = generated._key()
    assert key == model_cache.fingerprint(extra=json.dumps(generator, sort_keys=True))
    assert key != model_cache.fingerprint()    # the generator's sources are part of it
    mod = generated.module("checkers", True, False)
    assert model_cache.fingerprint() == mod.FINGERPRINT
    assert Path(mod.__file__).name == f"checkers-inertia1-A0-{key}.py"


def test_changed_model_regenerates(tmp_path, monkeypatch, fresh_memory):
    """An edited model source changes fingerprint() and writes a new module."""
    monkeypatch.setenv("GRANFRIC_CACHE_DIR", str(tmp_path))
    old = generated.module("checkers", True, False)
    generated.clear_memory()
    real_fingerprint = model_cache.fingerprint
    monkeypatch.setattr(model_cache, "fingerprint", lambda extra="": real_fingerprint("edited equations" + extra))
    new = generated.module("checkers", True, False)
    assert new.__file__ != old.__file__ and Path(old.__file__).exists()
    assert len(list((tmp_path / generated.SUBDIR).glob("checkers-inertia1-A0-*.py"))) == 2
    assert new.k_star(*_args(preset("dry"))) == old.k_star(*_args(preset("dry")))


def test_corrupt_module_is_regenerated(tmp_path, monkeypatch, fresh_memory):
    monkeypatch.setenv("GRANFRIC_CACHE_DIR", str(tmp_path))
    path = Path(generated.module("checkers", True, False).__file__)
    path.write_text("def k_star(:\n")
    generated.clear_memory()
    mod = generated.module("checkers", True, False)
    assert mod.k_star(*_args(preset("dry"))) == pytest.approx(762.6447368421051, rel=1e-14)


def test_cache_off_generates_in_memory(tmp_path, monkeypatch, fresh_memory):
    monkeypatch.setenv("GRANFRIC_CACHE_DIR", str(tmp_path / "on"))
    on = generated.module("hopf", True, False)
    generated.clear_memory()
    monkeypatch.setenv("GRANFRIC_CACHE_DIR", "off")
    monkeypatch.setattr(model_cache, "cache_dir", lambda: None)
    assert generated.cache_dir() is None
    off = generated.module("hopf", True, False)
    assert off.__file__.startswith("<") and not (tmp_path / "off").exists()
    args = (1e-4, 1e-4, 4e-6, *_args(preset("dry")))
    np.testing.assert_array_equal(_as_array(off.forms(*args)), _as_array(on.forms(*args)))


def test_cache_dir_is_the_model_cache_dir(monkeypatch, tmp_path):
    for value in (str(tmp_path), "off", "OFF"):
        monkeypatch.setenv("GRANFRIC_CACHE_DIR", value)
        assert generated.cache_dir() == model_cache.cache_dir()
    monkeypatch.delenv("GRANFRIC_CACHE_DIR")
    assert generated.cache_dir() == model_cache.cache_dir()


def test_bad_kind():
    with pytest.raises(ValueError, match="kind must be one of checkers, hopf"):
        generated.module("kernels")


# ---------------------------------------------------------------------------
# fresh processes
# ---------------------------------------------------------------------------
WARM = ("import sys\nimport granfric as g\np = g.preset('dry')\n"
        "r = g.stability_report(p)\nq = g.stability_report(g.preset('dry', m=0.0))\n"
        "print(repr(r['l1']), repr(q['omega']))\n")
WARM_CURVE = ("import sys\nimport granfric as g\nh = g.hopf_curve(g.preset('dry'), [1e-5, 1e-3])\n"
              "print(repr(float(h.l1[1])))\n")
NOT_WARM = ("sympy", "scipy", "numba", "matplotlib")


def test_warm_process_imports_numpy_only():
    _, first = loaded_after(WARM, heavy=NOT_WARM)
    loaded, second = loaded_after(WARM, heavy=NOT_WARM)
    assert loaded == [], second
    assert first.splitlines()[0] == second.splitlines()[0]


def test_warm_hopf_curve_imports_numpy_only():
    loaded_after(WARM_CURVE, heavy=NOT_WARM)
    loaded, out = loaded_after(WARM_CURVE, heavy=NOT_WARM)
    assert loaded == [], out


@pytest.mark.slow
def test_edited_model_source_regenerates_in_a_new_process(tmp_path):
    """A copy of the package with a changed equations.py: another fingerprint, a new module, the same numbers."""
    code = ("import granfric as g\nfrom granfric.analysis import generated\n"
            "m = generated.module('checkers', True, False)\nprint(m.FINGERPRINT, m.__file__, g.__file__)\n"
            "print(repr(float(g.k_star(g.preset('dry')))))\n")
    cache = tmp_path / "cache"
    env = {"GRANFRIC_CACHE_DIR": str(cache), "PATH": "/usr/bin:/bin", "HOME": str(tmp_path)}
    same = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True, env=env)
    copy = tmp_path / "src"
    shutil.copytree(ROOT / "granfric", copy / "granfric", ignore=shutil.ignore_patterns("__pycache__"))
    eq = copy / "granfric" / "model" / "equations.py"
    eq.write_text(eq.read_text() + "\n# an edit that changes the fingerprint\n")
    # import the copy: ahead on sys.path, and past the editable install's finder of the checkout
    use_copy = (f"import sys\nsys.path.insert(0, {str(copy)!r})\n"
                "sys.meta_path[:] = [f for f in sys.meta_path if not type(f).__module__.startswith('__editable__')]\n")
    edited = subprocess.run([sys.executable, "-c", use_copy + code], capture_output=True, text=True, check=True,
                            env=env)
    (fp0, file0, pkg0), (fp1, file1, pkg1) = (r.stdout.split("\n")[0].split() for r in (same, edited))
    assert pkg1.startswith(str(copy)) and not pkg0.startswith(str(copy))
    assert fp0 != fp1 and file0 != file1 and Path(file0).exists()
    assert same.stdout.split("\n")[1] == edited.stdout.split("\n")[1]
    assert len(list((cache / generated.SUBDIR).glob("checkers-inertia1-A0-*.py"))) == 2
