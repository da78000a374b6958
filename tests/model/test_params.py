"""Parameter validation and presets."""
import dataclasses
import math

import pytest

from granfric import PRESETS, ParameterError, Params, preset


def test_presets_match_captions():
    dry = preset("dry")
    assert (dry.nu, dry.eta, dry.m, dry.R, dry.z_m) == (90.0, 0.1, 0.01, 8e-6, 8e-6)
    assert dry.beta == pytest.approx(3 * 90 * 8e-6 / 0.1, rel=1e-15)
    assert preset("dry_fit").m == pytest.approx(11.3e-3)
    wet = preset("wet")
    assert (wet.nu, wet.eta, wet.R, wet.z_m) == (1e4, 100.0, 100e-6, 10e-6)
    assert wet.beta == pytest.approx(15 * 1e4 * 100e-6 / 100, rel=1e-15)
    relax = preset("relax")
    assert (relax.eta, relax.m, relax.R, relax.z_m, relax.k, relax.V, relax.A) == (
        30.0, 14.5e-3, 59e-6, 6e-6, 189.5, 28.35e-6, 0.137e-6)
    assert set(PRESETS) == {"dry", "dry_fit", "wet", "relax"}


@pytest.mark.parametrize("name,value,fragment", [
    ("nu", 0.0, "need nu > 0"), ("eta", -1.0, "need eta > 0"), ("m", -1e-3, "need m >= 0"),
    ("k", math.inf, "must be finite"), ("V", math.nan, "must be finite"), ("A", -1.0, "need A >= 0"),
    ("beta", "x", "must be a real number"),
])
def test_bad_values_name_the_parameter(name, value, fragment):
    with pytest.raises(ParameterError) as err:
        preset("dry", **{name: value})
    assert repr(name) in str(err.value) and fragment in str(err.value)


def test_zero_mass_and_zero_A_are_allowed():
    p = preset("dry", m=0.0, A=0.0)
    assert p.quasistatic and not p.stress_coupled


def test_unknown_names_list_valid_ones():
    with pytest.raises(ParameterError, match="valid parameters: nu, eta, m, R, z_m, beta, k, V, F_d, A"):
        preset("dry", mass=1.0)
    with pytest.raises(ParameterError, match="valid presets: dry, dry_fit, wet, relax"):
        preset("sand")


def test_frozen():
    with pytest.raises(dataclasses.FrozenInstanceError):
        preset("dry").k = 1.0  # type: ignore[misc]


def test_dimensionless_groups():
    p = preset("dry")
    d = p.dimensionless()
    assert d["m"] == pytest.approx(p.m * p.k / p.nu**2)
    assert d["V"] == pytest.approx(p.V * p.nu / (p.R * p.k))
    assert Params(**p.as_dict()) == p


@pytest.mark.parametrize("name", ["dry", "relax"])
def test_params_are_the_values_of_the_paper_model_file(name):
    from granfric.model.catalog import load_model
    from granfric.model.params import model_parameter_names
    p = preset(name)
    model = load_model("lzh-coupled" if name == "relax" else "lzh")
    assert p.model is model and model_parameter_names(p.stress_coupled) == model.parameter_names
    assert dict(p) == {n: getattr(p, n) for n in model.parameter_names}
    assert p == model.values(name) and hash(p) == hash(model.values(name))
