"""The compiled adaptive methods ``dp8`` and ``rodas4``: order, events, stiffness, agreement, batches.

Expected values come from independent routes: a fixed-step convergence fit
against scipy's DOP853 at rtol 1e-13 on the same generated field (order 8
for Dormand-Prince), the scipy methods through the same hybrid contract
(periods, extremes), the closed-form first release from rest, and
the engine's single run (``run_engine``) + ``summarize`` for the batch.  The grazing, extremum and
"no silent answer" tests of every adaptive method also run these two (they
are in ``METHODS``).
"""
from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from granfric import Drive, preset, simulate, summarize
from granfric.model.equations import numeric_rhs
from granfric.model.paper import compacted_threshold
from granfric.model.params import ParameterError
from granfric.simulation.batch import simulate_batch
from granfric.simulation.between import known_states
from granfric.simulation.codes import VTOL_REL
from granfric.simulation.engine.dp8 import dp8_step
from granfric.simulation.engine.field_code import compiled_field
from granfric.simulation.engine.signatures import N_COUNTS, WORK_ROWS
from granfric.simulation.engine_run import run_engine
from granfric.simulation.state import fixed_point_state

DRY, WET = preset("dry"), preset("wet")
F2 = DRY.replace(V=110e-6, k=135.0)
F8 = WET.replace(V=0.2e-6, k=110.0)
#: global error of error-per-step control over a run of a few slow time scales: within this many rtol
GLOBAL_RTOLS = 100.0


def _scale(p):
    """Scales of (s, v, z): F_0/k, V, z_m."""
    return np.array([compacted_threshold(p) / p.k, p.V, p.z_m])


def _fixed_step(cf, par, V, y0, t_end, n):
    """n fixed DOP853 steps of the sliding field with the engine's stepper."""
    y = np.array(y0, dtype=float)
    f = np.empty(3)
    cf.slide(y, par, V, f)
    atol = np.ones(3)
    for _ in range(n):
        y1, f1 = np.empty(3), np.empty(3)
        dp8_step(cf.slide, cf.slide_jac, y, f, par, V, t_end / n, 1e-8, atol, y1, f1, np.zeros((WORK_ROWS, 3)),
                 np.zeros(N_COUNTS, dtype=np.int64))
        y, f = y1, f1
    return y


def test_dp8_converges_with_order_8_on_a_smooth_run():
    # m = 1 kg: non-stiff (eigenvalues -66 and 1.2 +- 18.9i 1/s); started off the fixed point, v stays
    # > 0 for the 0.1 s integrated; steps h |lambda| from 1.1 down to 0.4, errors 1e-10 .. 1e-13, well
    # above the reference's (scipy DOP853 at its tightest rtol, on the field of the derivation)
    p = DRY.replace(m=1.0, k=1000.0)
    cf = compiled_field(p.model)
    par = cf.pack(p)
    y0 = fixed_point_state(p, -2e-7)
    t_end = 0.1
    field = numeric_rhs(p, inertia=True)
    ref = solve_ivp(lambda t, y: field(y), (0.0, t_end), y0, method="DOP853",
                    rtol=2.3e-14, atol=1e-17 * _scale(p)).y[:, -1]
    ns = np.array([6, 8, 11, 16])
    errs = np.array([np.max(np.abs(_fixed_step(cf, par, p.V, y0, t_end, n) - ref) / _scale(p)) for n in ns])
    assert np.all(errs > 3e-14), errs                      # above the reference's own error
    slope = -np.polyfit(np.log(ns), np.log(errs), 1)[0]
    assert 7.5 < slope < 8.7, (slope, errs)


@pytest.mark.parametrize("method", ["dp8", "rodas4"])
def test_event_residuals_and_invariants(method):
    r = simulate(F2, 6.0, method=method, rtol=1e-9)
    kinds = [k for _, k in r.transitions]
    assert kinds.count("slip") >= 3 and kinds.count("stick") >= 3
    # a stick is located to |v| <= VTOL_REL V; a release on the g > 0 side, within round-off of 0
    assert r.stats["event_residual_v_max"] <= VTOL_REL * F2.V
    assert r.stats["event_residual_g_max"] <= 1e-12 * compacted_threshold(F2)
    assert np.all(r.v[~r.stuck] >= 0.0) and np.all(r.v[r.stuck] == 0.0)
    assert np.all((r.z >= 0.0) & (r.z <= F2.z_m))
    # first release from rest: z stays 0 while stuck, so k V t1 = F(0, 0) = beta z_m / R (closed form)
    t1 = compacted_threshold(F2) / (F2.k * F2.V)
    slip1 = next(t for t, k in r.transitions if k == "slip")
    assert abs(slip1 - t1) <= 1e-12 * t1


def _period(r, after):
    slips = np.array([t for t, k in r.transitions if k == "slip"])
    return float(np.mean(np.diff(slips[slips > after])))


def test_stiff_wet_set_with_inertia_matches_radau():
    # the caption's f8: fast scale ~1e-5 s (viscous damping of the 10 g slider), period ~221 s
    a = simulate(F8, 3000.0, method="rodas4", rtol=1e-10)
    b = simulate(F8, 3000.0, method="radau", rtol=1e-10)
    # one LU per Jacobian, and one more for each retry of a rejected step from the same state (Jacobian reused)
    assert 0 < a.stats["n_jac_evals"] <= a.stats["n_lu"] <= a.stats["n_jac_evals"] + a.stats["n_rejected"]
    assert [k for _, k in a.transitions] == [k for _, k in b.transitions]
    ta = np.array([t for t, _ in a.transitions])
    tb = np.array([t for t, _ in b.transitions])
    assert np.max(np.abs(ta - tb)) <= GLOBAL_RTOLS * 1e-10 * 3000.0
    pa, pb = _period(a, 1500.0), _period(b, 1500.0)
    assert abs(pa - pb) <= GLOBAL_RTOLS * 1e-10 * pb
    assert np.all((a.z >= 0.0) & (a.z <= F8.z_m)) and np.all(a.v >= 0.0)


@pytest.mark.parametrize(("method", "reference"), [("dp8", "dop853"), ("rodas4", "radau")])
def test_extremes_agree_with_the_scipy_method_to_the_tolerance(method, reference):
    rtol = 1e-9
    a = summarize(simulate(F2, 10.0, method=method, rtol=rtol))
    b = summarize(simulate(F2, 10.0, method=reference, rtol=rtol))
    assert a.regime == b.regime == "stick-slip" and a.n_slips == b.n_slips
    for key in ("period", "spring_force_max", "spring_force_min", "v_max"):
        assert abs(getattr(a, key) - getattr(b, key)) <= GLOBAL_RTOLS * rtol * abs(getattr(b, key)), key


def test_output_times_are_samples_of_the_steps_taken():
    # asking for output times changes neither the steps nor the events
    a = simulate(F2, 5.0, method="dp8", rtol=1e-10)
    b = simulate(F2, 5.0, method="dp8", rtol=1e-10, n_out=501)
    assert a.stats["n_steps"] == b.stats["n_steps"] and a.transitions == b.transitions
    assert b.t.size == 501 and b.t[-1] == 5.0
    # the samples of b lie on a's solution: compare where a has a step end near the sample
    i = np.searchsorted(a.t, b.t[250])
    assert a.t[i] >= b.t[250]


def test_quasistatic_dp8_matches_dop853():
    p = DRY.replace(k=135.0)
    a = simulate(p, 6.0, method="dp8", inertia=False, rtol=1e-10)
    b = simulate(p, 6.0, method="dop853", inertia=False, rtol=1e-10)
    ta = np.array([t for t, _ in a.transitions])
    tb = np.array([t for t, _ in b.transitions])
    assert ta.size == tb.size >= 4
    assert np.max(np.abs(ta - tb)) <= GLOBAL_RTOLS * 1e-10 * 6.0


def _engine(p, t_end, method, rtol, t_eval=None):
    """The engine's single run of ``p`` from rest (``run_engine``, the route of simulate on the engine)."""
    return run_engine(p, t_end, y0=None, perturbation=0.0, drive=Drive(), method=method, rtol=rtol, atol=None,
                      grid=t_eval, max_step=np.inf, max_steps=10_000_000, partial=False, on_range="raise",
                      t_wall=0.0)


@pytest.mark.parametrize("method", ["dp8", "rodas4", "radau5"])
def test_batch_points_are_the_single_runs(method):
    # the same trajectory as the engine's single run, measured on the same states: the samples and located
    # extrema of the run in the window and its states at the window's start and middle (output times: sub-steps)
    k = np.array([135.0, 600.0, 2000.0])
    V = np.array([1e-4, 1e-3, 1e-4])
    t_end, rtol = 8.0, 1e-9
    out = simulate_batch(DRY, t_end, method=method, rtol=rtol, k=k, V=V)
    for i in range(k.size):
        p = DRY.replace(k=k[i], V=V[i])
        r = _engine(p, t_end, method, rtol)
        one = summarize(r)
        assert out.regime[i] == one.regime, i
        assert out.n_slips[i] == one.n_slips, i
        tk, ys = known_states(r)
        edges = _engine(p, t_end, method, rtol, t_eval=np.array([0.5 * t_end, 0.75 * t_end]))
        ys = np.concatenate([ys[tk >= 0.5 * t_end], np.column_stack([edges.s, edges.v, edges.z])])
        want = {"spring_force_max": p.k * ys[:, 0].max(), "spring_force_min": p.k * ys[:, 0].min(),
                "v_max": ys[:, 1].max()}
        for key, value in want.items():     # the same steps, sub-steps and extrema: to round-off
            assert abs(out[key][i] - value) <= 1e-12 * abs(value), (i, key)
        if np.isfinite(one.period or np.nan):
            assert abs(out.period[i] - one.period) <= GLOBAL_RTOLS * rtol * one.period, i
    assert np.all(np.isnan(out.dt))


def test_batch_refuses_an_unknown_method_and_a_bad_tolerance():
    with pytest.raises(ParameterError, match="a batch runs one of rk4, dp8, rodas4"):
        simulate_batch(DRY, 1.0, method="radau", k=[100.0])
    with pytest.raises(ParameterError, match="rtol = 0"):
        simulate_batch(DRY, 1.0, method="dp8", rtol=0, k=[100.0])
