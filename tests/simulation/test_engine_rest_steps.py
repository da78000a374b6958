"""The fixed steps of a phase at rest in the hybrid driver (``hybrid._rest_steps``, and in a batch the model's
loop at rest): where they stop.

The paper's f2 case (dry, V = 110 um/s, k = 135 N/m) from rest with ``rk4`` at dt = 1e-4 s: the slider is
stuck from t = 0 on (its first release comes after T_END), every step a fixed step at rest.  Independent
answers: the closed form of the held phase (``V = 0``: ``s' = 0``, the spring stretch constant) and, for a run cut
short by ``max_steps`` or by a bound, the definition of the cut applied to the samples of the full run.
"""
import numpy as np
import pytest

from granfric.model.catalog import load_model
from granfric.simulation.codes import EV_HOLD, EV_SLIP, HOLD, ST_MAXSTEPS, ST_OK, STUCK
from granfric.simulation.engine import batch as B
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


# A batch point folds its samples into the accumulator, and its fixed steps at rest go to the model's loop at rest
# (``rest_run_ptr``, ``hybrid._fused_rest_steps``): the reference is the single run's samples, reduced by numpy.
SS_V, SS_K, SS_T = 300e-6, 60.0, 6.0           # dry, stick-slip: three slips, about 90 % of the steps stuck


def _stick_slip(batch: bool, t_from=0.0, t_mid=0.0, hold_from=np.inf, max_steps=10_000_000, hi=None):
    model = load_model("lzh")
    cf = compiled_field(model)
    par = cf.pack(model.values("dry", V=SS_V, k=SS_K))
    args = (np.zeros(3), STUCK, SS_T, "rk4", 1e-10, np.full(3, 1e-12), np.array([0.0]), np.array([SS_V]))
    if batch:
        return driver.run_batch(cf, par[None], args[0][None], *args[1:], t_from=t_from, t_mid=t_mid,
                                hold_from=hold_from, vtol=1e-9 * SS_V, max_steps=max_steps, hi=hi, dt=DT)
    return driver.run(cf, par, *args, hold_from, None, max_steps, 1e-9 * SS_V, hi=hi, dt=DT)


def _window_at_rest(full):
    """Times for the window's bounds: one on a sample of a stuck phase, one between two samples of another."""
    stuck = np.nonzero(full.phase == STUCK)[0]
    i, j = stuck[stuck.size // 3], stuck[(2 * stuck.size) // 3]
    assert full.t[j] - full.t[i] > 1.0 and full.phase[j + 1] == STUCK
    return float(full.t[i]), 0.5 * float(full.t[j] + full.t[j + 1])


@pytest.mark.parametrize("on_sample", ["t_from", "t_mid"])
def test_a_batch_point_at_rest_is_the_single_run(on_sample):
    """The batch's summary of a stick-slip point with a hold: the accumulator's columns are those numpy reads from
    the single run's samples (the window's bounds in stuck phases, one of them on a sample), and the steps, field
    evaluations, last time and state are the single run's, bit for bit."""
    hold = 5.5
    full = _stick_slip(False, hold_from=hold)
    a, b = _window_at_rest(full)
    t_from, t_mid = (a, b) if on_sample == "t_from" else (a - 0.37 * DT, float(full.t[np.searchsorted(full.t, b)]))
    r = _stick_slip(True, t_from=t_from, t_mid=t_mid, hold_from=hold)
    assert r.status[0] == full.status == ST_OK and np.sum(full.ev_kind == EV_SLIP) >= 3
    assert (r.n_steps[0], r.n_field[0], r.t_last[0]) == (full.n_steps, full.n_field, full.t_last)
    np.testing.assert_array_equal(r.y_last[0], full.y[-1])
    t, v, s = full.t, full.y[:, 1], full.y[:, 0]
    early, late, after = (t >= t_from) & (t <= t_mid), t >= t_mid, t >= t_from
    assert np.any(t == (t_from if on_sample == "t_from" else t_mid))
    expected = {B.S_VMIN_E: v[early].min(), B.S_VMAX_E: v[early].max(), B.S_N_E: early.sum(),
                B.S_VMIN_L: v[late].min(), B.S_VMAX_L: v[late].max(), B.S_N_L: late.sum(), B.S_N_SAMPLES: t.size}
    for col, value in expected.items():
        assert r.summary[0, col] == value, f"column {col}"
    ext = (full.ev_kind == H.EV_EXTREMUM) & (full.ev_t >= t_from) & (full.ev_residual < H.X_V_MIN)
    assert r.summary[0, B.S_SMIN] == min(s[after].min(), full.ev_y[ext, 0].min(initial=np.inf))
    assert r.summary[0, B.S_SMAX] == max(s[after].max(), full.ev_y[ext, 0].max(initial=-np.inf))


def test_a_batch_point_stops_at_rest_where_the_single_run_does():
    """A step budget and a bound on s that end a batch point inside a stuck phase: the status, steps, last time
    and state of the single run cut the same way."""
    full = _stick_slip(False)
    j = int(np.nonzero(full.phase == STUCK)[0][-1000])
    for cut in ({"max_steps": j}, {"hi": np.array([0.5 * (full.y[j, 0] + full.y[j + 1, 0]), np.inf, np.inf])}):
        one, r = _stick_slip(False, **cut), _stick_slip(True, **cut)
        assert r.status[0] == one.status != ST_OK
        assert (r.n_steps[0], r.t_last[0]) == (one.n_steps, one.t_last)
        np.testing.assert_array_equal(r.y_last[0], one.y[-1])
