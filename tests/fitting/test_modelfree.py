"""The model-free a - b from the steady levels before and after each step, against the truth and the fit."""
import math

import numpy as np
from fitting._synthetic import NOISE, TRUTH, synthetic_run

from granfric.fitting.modelfree import compare_a_minus_b, steady_levels
from granfric.fitting.steps import Segments


def test_the_steady_levels_give_a_minus_b_within_three_errors(synthetic):
    data, seg, _ = synthetic
    (step,) = steady_levels(data.t, data.friction, seg)
    true = TRUTH["a"] - TRUTH["b"]
    assert abs(step.a_minus_b - true) < 3 * step.a_minus_b_err
    # the error is the noise's: sd / sqrt(samples in the tail) per level, within a factor 2
    n_tail = 0.3 * 500
    expected = math.hypot(NOISE / math.sqrt(0.3 * 500), NOISE / math.sqrt(0.3 * 1000)) / math.log(10.0)
    assert 0.5 * expected < step.a_minus_b_err < 2 * expected, (step.a_minus_b_err, expected, n_tail)


def test_two_steps_each_give_their_estimate(recovered):
    t = np.arange(0.0, 240.0, 0.1)
    seg = Segments(t=(0.0, 60.0, 150.0), V=(1.0, 10.0, 3.0), rms=0.0)
    data, _ = synthetic_run(TRUTH, seg, t, seed=5)
    steps = steady_levels(data.t, data.friction, seg)
    assert [(s.V1, s.V2) for s in steps] == [(1.0, 10.0), (10.0, 3.0)]
    for s in steps:
        assert abs(s.a_minus_b - (TRUTH["a"] - TRUTH["b"])) < 3 * s.a_minus_b_err


def test_the_fitted_a_minus_b_agrees_with_the_model_free_one(recovered):
    out = compare_a_minus_b(recovered)
    fitted = out["fitted"]
    assert fitted["unit"] == "1" and 0 < fitted["error"] < 1e-4
    (row,) = out["steps"]
    assert abs(row["difference_in_errors"]) < 3
    assert row["a_minus_b"]["unit"] == "1" and row["mu_ss2"]["error"] > 0
