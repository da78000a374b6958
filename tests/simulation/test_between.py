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


def test_a_long_implicit_step_near_steady_sliding_does_not_make_an_excursion():
    """rate-state-ageing at k = 2000 N/m, V = 1e-7 m/s from perturbed steady sliding (stable, rate -0.0075 /s),
    radau5: its last steps are thousands of seconds long.  Inside one, the state between the two known states is
    against the same run's own sub-step at that time (``t_eval``): v within 1e-12 V of it, where the cubic alone
    was 1.2e-4 V off (0.88 V on the phase diagram's 20962 s run of the same point): its derivative at the step's
    start, round-off times the fast rate, times the step."""
    from granfric import load_model
    from granfric.simulation.batch import fixed_point_start
    from granfric.simulation.between import known_states
    p = load_model("rate-state-ageing").values("lab").replace(V=1e-7, k=2000.0)
    y0 = fixed_point_start(p, -1e-9)
    t_end = 20000.0
    r = simulate(p, t_end, y0=y0, method="radau5", rtol=1e-8)
    tk, _ = known_states(r)
    i = int(np.argmax(np.diff(tk)))
    assert tk[i + 1] - tk[i] > 1000.0, np.diff(tk).max()
    for x in (0.25, 0.5, 0.75):
        t = tk[i] + x * (tk[i + 1] - tk[i])
        sub = simulate(p, t_end, y0=y0, method="radau5", rtol=1e-8, t_eval=np.array([t, t_end]))
        assert abs(state_at(r, t, p["V"])[1] - sub.v[0]) <= 1e-12 * p["V"], t
