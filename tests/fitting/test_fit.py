"""The least-squares fit: a synthetic velocity step from the forward model is recovered within its errors."""
import numpy as np
import pytest
from fitting._synthetic import NOISE, TRUTH

from granfric.fitting.lsq import fit
from granfric.model.params import ParameterError


def test_the_forward_model_starts_at_steady_friction_mu0(synthetic):
    _, _, clean = synthetic
    assert clean[0] == pytest.approx(TRUTH["mu0"], abs=1e-12)
    # the new steady state: mu0 + (a - b) ln(V2/V1)
    assert clean[-1] == pytest.approx(TRUTH["mu0"] + (TRUTH["a"] - TRUTH["b"]) * np.log(10.0), abs=1e-5)


def test_a_synthetic_step_is_recovered_within_three_standard_errors(recovered):
    r = recovered
    assert r.converged and not r.undetermined and not r.at_bound
    for name, true in TRUTH.items():
        err = r.errors[name]
        assert abs(r.values[name] - true) < 3 * err, (name, r.values[name], err)
        assert err < 0.2 * abs(true), (name, err)


def test_the_residual_is_the_noise_and_the_mass_does_not_matter(recovered):
    r = recovered
    assert r.rms == pytest.approx(NOISE, rel=0.1)
    assert r.mass_effect < 1e-3 * NOISE          # halving the slider mass
    assert np.allclose(np.diag(r.correlation), 1.0)
    assert r.bic > r.aic


def test_a_fixed_parameter_stays_and_is_reported_fixed(synthetic):
    data, seg, _ = synthetic
    r = fit(data, "rate-state-ageing", segments=seg, fix={"k": TRUTH["k"], "Dc": TRUTH["Dc"]})
    assert r.values["k"] == TRUTH["k"] and "k" in r.fixed and "k" not in r.errors
    assert r.as_dict()["parameters"]["Dc"] == {"value": 8.0, "error": None, "unit": "um", "fixed": True}


@pytest.mark.parametrize("fix, message", [({"k": -1.0}, "parameter 'k' = -1.0 1/um is outside its range"),
                                          ({"Dc": 0.0}, "need Dc > 0"),
                                          ({"nope": 1.0}, "unknown parameter 'nope'")])
def test_a_bad_fixed_value_is_refused_naming_it(synthetic, fix, message):
    data, seg, _ = synthetic
    with pytest.raises(ParameterError, match=message):
        fit(data, "rate-state-ageing", segments=seg, fix=fix)


def test_granfric_fit_is_the_function_beside_the_fitting_subpackage(synthetic):
    import granfric.fitting.labdata  # the subpackage has its own name: granfric.fit stays the function

    data, seg, _ = synthetic
    with pytest.raises(ParameterError, match="unknown parameter 'nope'"):
        granfric.fit(data, "rate-state-ageing", segments=seg, fix={"nope": 1.0})
    assert granfric.FitResult.__name__ == "FitResult"
