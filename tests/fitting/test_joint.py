"""Several steps of one run fitted jointly (per-step offsets), and the linear detrend, recovered from synthetic runs."""
import numpy as np
import pytest
from fitting._synthetic import TRUTH, synthetic_run

from granfric.fitting.forward import Experiment
from granfric.fitting.lsq import fit
from granfric.fitting.steps import Segments
from granfric.model.catalog import load_model
from granfric.model.params import ParameterError

TWO_STEPS = Segments(t=(0.0, 40.0, 100.0), V=(1.0, 10.0, 3.0), rms=0.0)
OFFSETS = {"offset_1": 0.002, "offset_2": -0.0015}
TREND = 4e-6            # 1/um: 0.0033 of friction over the run's 820 um


def _check(r, truth):
    assert r.converged and not r.undetermined
    for name, true in truth.items():
        assert abs(r.values[name] - true) < 3 * r.errors[name], (name, r.values[name], r.errors[name])


def test_two_steps_with_different_offsets_are_recovered_jointly():
    t = np.arange(0.0, 160.0, 0.1)
    truth = {**TRUTH, **OFFSETS}
    data, _ = synthetic_run(truth, TWO_STEPS, t, per_step="mu0", seed=11)
    start = {"a": 0.013, "b": 0.010, "Dc": 12.0, "k": 0.008}
    r = fit(data, "rate-state-ageing", segments=TWO_STEPS, per_step="mu0", start=start)
    assert set(r.free) == {"a", "b", "Dc", "mu0", "k", "offset_1", "offset_2"}
    assert r.units["offset_1"] == "1"
    _check(r, truth)


def test_a_linear_trend_is_recovered_by_detrend():
    t = np.arange(0.0, 160.0, 0.1)
    truth = {**TRUTH, "trend": TREND}
    data, _ = synthetic_run(truth, TWO_STEPS, t, detrend=True, seed=13)
    r = fit(data, "rate-state-ageing", segments=TWO_STEPS, detrend=True, start={"Dc": 12.0, "k": 0.008})
    assert r.units["trend"] == "1/um"
    _check(r, truth)
    assert r.errors["trend"] < 0.2 * TREND


def test_per_step_trends_are_continuous_slopes_per_segment():
    t = np.array([0.0, 40.0, 70.0, 100.0, 130.0])
    exp = Experiment(load_model("rate-state-ageing"), TWO_STEPS, t, per_step="trend")
    drift = exp.drift({"trend_0": 1e-5, "trend_1": 2e-5, "trend_2": -1e-5})
    # 40 um at 1e-5, then 600 um at 2e-5 (half at 70 s), then 90 um at -1e-5 by 130 s
    assert drift == pytest.approx([0.0, 4e-4, 4e-4 + 6e-3, 4e-4 + 1.2e-2, 4e-4 + 1.2e-2 - 9e-4])


def test_bad_per_step_choices_are_refused():
    with pytest.raises(ParameterError, match="per_step = 'x': need one of none, mu0, trend"):
        Experiment(load_model("rate-state-ageing"), TWO_STEPS, np.arange(3.0), per_step="x")
    with pytest.raises(ParameterError, match="need one of them"):
        Experiment(load_model("rate-state-ageing"), TWO_STEPS, np.arange(3.0), per_step="trend", detrend=True)
