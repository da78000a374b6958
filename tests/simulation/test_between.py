"""The state of a finished run between its recorded points, against the independent reference.

At rest the state comes from the exact flow of the field at rest, so it is as good as the
run's points whatever the output spacing; while sliding it is the cubic Hermite
interpolant of the neighbouring known states with the field's rates, as good as
their spacing allows (every step stored here).
"""
from __future__ import annotations

import numpy as np
import pytest

from granfric import preset, simulate
from granfric.simulation.between import at_rest, state_at

DRY = preset("dry")
#: errors relative to the scales (F_0/k, V, z_m): at rest, measured <= 1.6e-8 (dop853 with n_out = 9);
#: sliding between every-step points, measured <= 6.6e-5 (v of dop853, whose steps are longest)
AT_REST, SLIDING = 1e-7, 1e-3
TIMES = np.linspace(0.5, 7.5, 57)


@pytest.fixture(scope="module")
def reference():
    from _hybrid_reference import reference_run
    return reference_run(DRY, 8.0, np.zeros(3))


def _scaled_error(r, t, ref) -> np.ndarray:
    F_0 = DRY.F_d + DRY.beta * DRY.z_m / DRY.R
    return np.abs(state_at(r, t, DRY.V) - ref.state(t)) / np.array([F_0 / DRY.k, DRY.V, DRY.z_m])


@pytest.mark.parametrize("method", ["rk4", "dop853", "radau"])
def test_state_at_rest_between_coarse_outputs_is_the_closed_form(method, reference):
    r = simulate(DRY, 8.0, method=method, n_out=9)            # one output per second, ~4 cycles
    at = [t for t in TIMES if at_rest(r, t)]
    assert len(at) > 30
    for t in at:
        assert np.all(_scaled_error(r, t, reference) <= AT_REST), t


@pytest.mark.parametrize("method", ["rk4", "dop853", "radau"])
def test_state_while_sliding_between_steps_is_the_hermite_interpolant(method, reference):
    r = simulate(DRY, 8.0, method=method)
    sliding = [t for t in TIMES if not at_rest(r, t)]
    assert sliding
    for t in TIMES:
        assert np.all(_scaled_error(r, t, reference) <= SLIDING), t
