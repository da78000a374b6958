"""Tests of summarize() on synthetic trajectories with known answers."""
import math

import numpy as np
import pytest

from granfric import SimResult, preset, summarize
from granfric.simulation.regime import fixed_point_rate

P = preset("dry")


def _result(t, v, s=None, z=None, stuck=None, transitions=(), p=P):
    s = np.full_like(t, 1e-4) if s is None else s
    z = np.full_like(t, 0.5 * p.z_m) if z is None else z
    stuck = np.zeros(t.size, bool) if stuck is None else stuck
    return SimResult.from_states(t, np.column_stack([s, v, z]), p, stuck=stuck, transitions=transitions)


def test_sinusoid_is_oscillating_with_its_period():
    T = 0.0541
    t = np.linspace(0, 20 * T, 200001)
    v = P.V * (1 + 0.5 * np.sin(2 * math.pi * t / T))
    s = 1e-4 + 1e-6 * np.cos(2 * math.pi * t / T)
    out = summarize(_result(t, v, s=s))
    assert out.regime == "oscillating"
    assert out.period == pytest.approx(T, rel=1e-6)
    assert out.v_max == pytest.approx(1.5 * P.V, rel=1e-6)
    assert out.spring_force_max == pytest.approx(P.k * (1e-4 + 1e-6), rel=1e-9)
    assert out.n_slips == 0 and out.stick_fraction == 0.0
    assert out.period_spread < 1e-4 and out.period_from == "v_crossings" and out.n_periods >= 9
    assert out.transient == pytest.approx(10 * T, rel=1e-15)


#: a stable fixed point (k > k*(V) = 804.5 N/m at V = 100 um/s) and its slowest linear rate (1/s)
STABLE = preset("dry", k=1000.0, V=1e-4)
SIGMA_STABLE = fixed_point_rate(STABLE)


def test_decay_at_the_linear_rate_of_a_stable_fixed_point_is_steady():
    assert SIGMA_STABLE < 0
    t = np.linspace(0, 10, 100001)
    v = STABLE.V * (1 + 0.5 * np.exp(SIGMA_STABLE * t) * np.sin(20 * t))
    out = summarize(_result(t, v, p=STABLE))
    assert out.regime == "steady" and out.period is None, out.reason
    assert summarize(_result(t, np.full_like(t, STABLE.V), p=STABLE)).regime == "steady"


def test_the_same_decay_around_an_unstable_fixed_point_is_a_cycle_not_steady():
    # P (dry, k = 135 N/m) has an unstable fixed point: a decaying oscillation approaches a cycle
    assert fixed_point_rate(P) > 0
    t = np.linspace(0, 10, 100001)
    v = P.V * (1 + 0.5 * (1 + np.exp(-t)) * np.sin(20 * t))
    out = summarize(_result(t, v))
    assert out.regime == "oscillating" and "decays onto a cycle" in out.reason
    assert summarize(_result(t, np.full_like(t, P.V))).regime == "undecided"   # unstable and quiet


def test_growing_or_too_slowly_decaying_oscillations_are_undecided():
    t = np.linspace(0, 10, 100001)
    grow = STABLE.V * (1 + 1e-6 * np.exp(0.5 * t) * np.sin(20 * t))
    out = summarize(_result(t, grow, p=STABLE))
    assert out.regime == "undecided" and "still grows" in out.reason
    slow = STABLE.V * (1 + 0.5 * np.exp(0.1 * SIGMA_STABLE * t) * np.sin(20 * t))
    out = summarize(_result(t, slow, p=STABLE))
    assert out.regime == "undecided" and "more slowly" in out.reason


def test_stick_slip_period_and_stick_fraction_from_transitions():
    # slips every 2 s at t = 1, 3, 5, ...; each stick lasts 1.5 s (stick at 2.5, 4.5, ...)
    t = np.linspace(0, 20, 20001)
    trans = []
    for n in range(10):
        trans.append((1.0 + 2 * n, "slip"))
        trans.append((1.5 + 2 * n, "stick"))
    stuck = np.ones(t.size, bool)
    for a, b in zip(trans[::2], trans[1::2]):
        stuck[(t >= a[0]) & (t < b[0])] = False
    v = np.where(stuck, 0.0, P.V)
    out = summarize(_result(t, v, stuck=stuck, transitions=trans))
    assert out.regime == "stick-slip"
    assert out.period == pytest.approx(2.0, rel=1e-12)
    assert out.n_slips == 5          # slips at 11, 13, 15, 17, 19 in the window [10, 20]
    assert out.stick_fraction == pytest.approx(0.75, rel=1e-12)


def test_bad_transient():
    t = np.linspace(0, 1, 11)
    with pytest.raises(ValueError, match="transient"):
        summarize(_result(t, np.full_like(t, P.V)), transient=1.0)
