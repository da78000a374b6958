"""Velocity steps found from the load-point displacement: synthetic steps with noise, and none."""
import numpy as np
import pytest

from granfric.fitting.steps import Segments, StepError, find_steps

RNG_SEED = 7
NOISE_UM = 0.3


def _displacement(t, times, V, noise=NOISE_UM, seed=RNG_SEED):
    seg = Segments(t=tuple(times), V=tuple(V), rms=0.0)
    return seg.position(t) + np.random.default_rng(seed).normal(0.0, noise, t.size)


def test_one_step_with_noise_is_found():
    t = np.arange(0.0, 200.0, 0.13)
    x = _displacement(t, (0.0, 83.3), (0.5, 3.0))
    s = find_steps(t, x)
    assert len(s.step_times) == 1
    assert abs(s.step_times[0] - 83.3) < 0.2            # 1.5 samples
    assert np.allclose(s.V, (0.5, 3.0), rtol=2e-3)
    assert s.rms == pytest.approx(NOISE_UM, rel=0.05)


def test_two_steps_up_and_down_are_found():
    t = np.arange(0.0, 300.0, 0.1)
    x = _displacement(t, (0.0, 100.0, 210.0), (1.0, 10.0, 3.0))
    s = find_steps(t, x)
    assert np.allclose(s.step_times, (100.0, 210.0), atol=0.1)
    assert np.allclose(s.V, (1.0, 10.0, 3.0), rtol=2e-3)


def test_a_step_at_an_uneven_sampling_is_found():
    t = np.concatenate([np.arange(0.0, 60.0, 0.1), np.arange(60.0, 100.0, 0.01)])
    x = _displacement(t, (0.0, 61.0), (3.0, 10.0), noise=0.5)
    s = find_steps(t, x)
    assert abs(s.step_times[0] - 61.0) < 0.1 and np.allclose(s.V, (3.0, 10.0), rtol=3e-3)


def test_no_step_is_refused():
    t = np.arange(0.0, 100.0, 0.1)
    with pytest.raises(StepError, match="no velocity step found"):
        find_steps(t, _displacement(t, (0.0,), (2.0,)))


def test_a_small_change_is_not_a_step():
    t = np.arange(0.0, 100.0, 0.1)
    with pytest.raises(StepError):
        find_steps(t, _displacement(t, (0.0, 50.0), (2.0, 2.1)), min_change=0.1)
