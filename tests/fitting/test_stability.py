"""The machine's stability at the fitted values: the model file's k* is Ruina's sigma (b - a)/Dc, and the verdict."""
import dataclasses

import pytest

from granfric.fitting.stability import critical_stiffness, machine_stability, ruina_k_c


def test_the_model_file_k_star_is_the_ruina_formula_at_a_fitted_point(recovered):
    r = recovered
    assert r.values["b"] > r.values["a"]
    by_v = critical_stiffness(r)
    assert set(by_v) == {1.0, 10.0}
    for k in by_v.values():      # quasi-static limit: m V^2/(sigma a Dc) ~ 1e-8 with the forward model's mass
        assert k == pytest.approx(ruina_k_c(r.values), rel=1e-6)


def test_k_over_k_c_with_its_error_and_a_stable_verdict(recovered):
    s = machine_stability(recovered)
    assert s.k_c == pytest.approx(s.ruina, rel=1e-6) and s.k_c_err == pytest.approx(s.ruina_err, rel=1e-3)
    assert s.ratio == pytest.approx(s.k / s.k_c) and 0 < s.ratio_err < 0.1 * s.ratio
    assert s.stable and s.verdict.startswith("stable steady sliding (k > k_c)")
    out = s.as_dict()
    assert out["k_over_k_c"]["unit"] == "1" and out["k_c"]["unit"] == "1/um" and out["stable"] is True


def test_a_machine_softer_than_k_c_would_stick_slip(recovered):
    soft = dataclasses.replace(recovered, values={**recovered.values, "k": 1e-4})
    s = machine_stability(soft)
    assert not s.stable and s.ratio < 1 and "would stick-slip" in s.verdict


def test_a_velocity_strengthening_law_is_stable_at_any_stiffness(recovered):
    strengthening = dataclasses.replace(recovered, values={**recovered.values, "a": 0.015})
    s = machine_stability(strengthening)
    assert s.k_c is None and s.ratio is None and s.ruina < 0 and s.stable and "at any stiffness" in s.verdict
