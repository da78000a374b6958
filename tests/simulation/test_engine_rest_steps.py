"""The fixed steps of a phase at rest in the hybrid driver (``hybrid._rest_steps``): where they stop.

The paper's f2 case (dry, V = 110 um/s, k = 135 N/m) from rest with ``rk4`` at dt = 1e-4 s: the slider is
stuck from t = 0 on (its first release comes after T_END), every step a fixed step at rest.  Independent
answers: the closed form of the held phase (``V = 0``: ``s' = 0``, the spring stretch constant) and, for a run cut
short by ``max_steps`` or by a bound, the definition of the cut applied to the samples of the full run.
"""
import numpy as np

from granfric.model.catalog import load_model
from granfric.simulation.codes import EV_HOLD, EV_SLIP, HOLD, ST_MAXSTEPS, ST_OK, STUCK
from granfric.simulation.engine import driver
from granfric.simulation.engine import hybrid as H
from granfric.simulation.engine.field_code import compiled_field

V, K, DT, T_END = 110e-6, 135.0, 1e-4, 1.0


def _run(hold_from=np.inf, max_steps=10_000_000, hi=None):
    model = load_model("lzh")
    cf = compiled_field(model)
    par = cf.pack(model.values("dry", V=V, k=K))
    return driver.run(cf, par, np.zeros(3), STUCK, T_END, "rk4", 1e-10, np.full(3, 1e-12), np.array([0.0]),
                      np.array([V]), hold_from, None, max_steps, 1e-9 * V, hi=hi, dt=DT)


def _first_stuck_samples(full) -> int:
    """The number of samples of the full run before its first release (all of them without one), each stuck."""
    slips = full.ev_t[full.ev_kind == EV_SLIP]
    n = int(np.searchsorted(full.t, slips[0])) if slips.size else full.t.size
    assert np.all(full.phase[:n] == STUCK)
    return n


def test_a_step_budget_spent_at_rest_stops_after_that_many_steps():
    """max_steps inside the first stuck phase: the run is the full run's first max_steps steps."""
    full = _run()
    n = _first_stuck_samples(full)
    assert full.status == ST_OK and n > 100
    budget = n // 2
    cut = _run(max_steps=budget)
    assert cut.status == ST_MAXSTEPS and cut.n_steps == budget
    np.testing.assert_array_equal(cut.t, full.t[:budget + 1])
    np.testing.assert_array_equal(cut.y, full.y[:budget + 1])


def test_a_bound_crossed_at_rest_stops_at_the_first_sample_beyond_it():
    """An upper bound on s between two samples of the first stuck phase: the run's last sample is the full run's
    first one above it, and the samples before it are the full run's."""
    full = _run()
    j = _first_stuck_samples(full) // 2
    s_max = 0.5 * (full.y[j, 0] + full.y[j + 1, 0])
    assert full.y[j, 0] < s_max < full.y[j + 1, 0]
    cut = _run(hi=np.array([s_max, np.inf, np.inf]))
    assert cut.status == H.ST_RANGE
    np.testing.assert_array_equal(cut.t, full.t[:j + 2])
    np.testing.assert_array_equal(cut.y, full.y[:j + 2])


def test_a_hold_at_rest_keeps_the_spring_stretch():
    """The hold at a time between two steps of the first stuck phase: a hold event there, and from it on
    v = 0 and the stretch s that of the hold's start (the held field has s' = V = 0)."""
    full = _run()
    n = _first_stuck_samples(full)
    hold_from = full.t[n // 2] + 0.37 * DT
    held = _run(hold_from=hold_from)
    assert held.status == ST_OK and held.t[-1] == T_END
    (e,) = np.nonzero(held.ev_kind == EV_HOLD)[0]
    assert held.ev_t[e] == hold_from
    s_hold = held.ev_y[e, 0]
    after = held.t >= hold_from
    assert after.sum() > 1000
    np.testing.assert_array_equal(held.y[after, 1], 0.0)
    np.testing.assert_allclose(held.y[after, 0], s_hold, rtol=1e-14, atol=0.0)
    np.testing.assert_array_equal(held.phase[held.t > hold_from], HOLD)    # the sample at hold_from: stuck
