"""Tests of the hybrid stick-slip integrator."""
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from granfric import (
    Drive,
    IntegrationError,
    ParameterError,
    fixed_point_state,
    preset,
    simulate,
    simulate_batch,
    summarize,
)
from granfric.model.quasistatic import quasistatic
from granfric.simulation.domain import RangeWarning
from granfric.simulation.engine.field_code import compiled_field
from granfric.simulation.engine_run import RADAU_RTOL, run_engine

DRY = preset("dry")                        # fig:f2 caption
F4 = DRY.replace(V=500e-6, k=5000.0)       # fig:f4 caption: steady sliding
F5 = DRY.replace(V=50e-3)                  # fig:f5 caption: inertial oscillations
WET = preset("wet")                        # fig:f8 caption


@pytest.fixture(scope="module")
def f2_runs():
    return {m: simulate(DRY, 12.0, method=m) for m in ("rk4", "dop853", "radau")}


def _check_invariants(r, p):
    sliding = ~r.stuck
    assert np.all(r.v[sliding] >= 0.0)
    assert np.all(r.v[r.stuck] == 0.0)
    if p.A == 0:
        assert np.all(r.z >= 0.0) and np.all(r.z <= p.z_m)
    assert np.all(np.isfinite(np.c_[r.t, r.s, r.x, r.v, r.z]))


# ---------------------------------------------------------------- convergence
def test_rk4_converges_at_order_4():
    y0 = fixed_point_state(F4, -1e-6)      # smooth sliding trajectory, v > 0 throughout
    T = 0.05
    ref = simulate(F4, T, y0=y0, method="dop853", rtol=1e-12, atol=1e-22, t_eval=[T])
    yr = np.array([ref.s[-1], ref.v[-1], ref.z[-1]])
    scale = np.array([abs(yr[0]), F4.V, F4.z_m])
    dts = np.array([2e-4, 1e-4, 5e-5, 2.5e-5])
    errs = []
    for dt in dts:
        r = simulate(F4, T, y0=y0, method="rk4", dt=dt, t_eval=[T])
        assert not r.transitions
        errs.append(np.max(np.abs(np.array([r.s[-1], r.v[-1], r.z[-1]]) - yr) / scale))
    slope = np.polyfit(np.log(dts), np.log(errs), 1)[0]
    assert 3.8 < slope < 4.3, (slope, errs)


def test_methods_agree_on_f2_period(f2_runs):
    per = {m: summarize(r).period for m, r in f2_runs.items()}
    ref = per["dop853"]
    assert 1.0 < ref < 3.0
    # rtol = 1e-8 for the adaptive methods; rk4's default step gives a global
    # error ~ (lambda dt)^4 ~ 1e-5 relative per cycle at worst
    assert abs(per["radau"] - ref) <= 1e-6 * ref
    assert abs(per["rk4"] - ref) <= 1e-5 * ref
    for m, r in f2_runs.items():
        assert summarize(r).regime == "stick-slip", m
        assert r.status == "success"


def test_event_residuals_near_zero(f2_runs):
    F0 = DRY.beta * DRY.z_m / DRY.R
    for m, r in f2_runs.items():
        assert r.stats["n_events"] >= 8
        assert r.stats["event_residual_v_max"] <= 1e-12 * r.v.max(), m  # slip velocity scale
        assert r.stats["event_residual_g_max"] <= 1e-12 * F0, m
        kinds = [k for _, k in r.transitions]
        assert all(a != b for a, b in zip(kinds, kinds[1:])), "stick and slip must alternate"


def test_invariants_f2(f2_runs):
    for r in f2_runs.values():
        _check_invariants(r, DRY)


def test_invariants_quasistatic_and_wet():
    r = simulate(DRY, 6.0, inertia=False, method="dop853")
    _check_invariants(r, DRY)
    assert summarize(r).regime == "stick-slip"
    r = simulate(DRY, 3.0, inertia=False, method="rk4", dt=1e-3)
    _check_invariants(r, DRY)


def test_stick_false_has_no_events_and_v_may_go_negative():
    # (the continuation below v = 0 diverges later on: keep it short)
    # the continuation leaves 0 <= z <= z_m as well: by default a warning, carried by the result
    with pytest.warns(RangeWarning, match=r"crosses the lower bound 0 m .*continued to v < 0"):
        r = simulate(DRY, 0.3, stick=False, method="dop853", y0=fixed_point_state(DRY, -1e-6))
    assert r.transitions == [] and not r.stuck.any()
    assert r.v.min() < 0.0 and len(r.warnings) == 1


# ---------------------------------------------------------------- limits and fixed point
@pytest.mark.slow  # a sequence of ever smaller masses
def test_quasistatic_is_the_small_mass_limit():
    qs = summarize(simulate(DRY, 12.0, inertia=False, method="radau"))
    errs = []
    for m in (1e-5, 1e-6):
        s = summarize(simulate(DRY.replace(m=m), 12.0, method="radau"))
        errs.append(abs(s.period - qs.period) / qs.period)
        assert abs(s.stick_fraction - qs.stick_fraction) < 0.01
    assert errs[1] < errs[0] and errs[1] < 0.01, errs


@pytest.mark.parametrize("method", ["radau", "rk4"])
def test_steady_state_is_the_analytic_fixed_point(method):
    r = simulate(F4, 2.0, method=method, rtol=1e-10, n_out=50)
    zc = F4.z_m * F4.eta * F4.V / (F4.R + F4.eta * F4.V)               # Eq. (8)
    Fc = F4.z_m * (F4.beta + F4.nu * F4.V) / (F4.R + F4.eta * F4.V)     # Eq. (11), F_d = 0
    assert abs(r.z[-1] - zc) <= 1e-9 * F4.z_m
    assert abs(r.spring_force[-1] - Fc) <= 1e-9 * Fc
    assert abs(r.v[-1] - F4.V) <= 1e-9 * F4.V
    assert summarize(r).regime == "steady"


def test_fixed_point_state_with_stress_coupling_is_stationary():
    p = preset("relax")
    y = fixed_point_state(p)
    f = _compiled_rates(p, True, y)
    assert np.allclose(f, 0.0, atol=1e-14 * np.array([p.V, p.V * 1e3, p.z_m]).max())
    assert fixed_point_state(p, -2e-7)[2] == pytest.approx(y[2] - 2e-7, abs=1e-20)


def _compiled_rates(p, inertia, y):
    """The compiled sliding field of ``p``'s model file (its quasi-static reduction without inertia) at ``y``."""
    cf = compiled_field(p.model if inertia else quasistatic(p.model))
    out = np.empty(3)
    cf.slide(np.asarray(y, dtype=float), cf.pack(p), p.V, out)
    return out


# ---------------------------------------------------------------- rhs equality
@settings(max_examples=40, deadline=None)
@given(s=st.floats(-1e-3, 1e-3), v=st.floats(0.0, 1e-2), zf=st.floats(0.0, 0.99),
       coupled=st.booleans(), inertia=st.booleans())
def test_numba_rhs_equals_symbolic_rhs(s, v, zf, coupled, inertia):
    model = pytest.importorskip("granfric.model.equations")
    p = preset("relax") if coupled else DRY
    z = zf * p.z_m
    ref = model.numeric_rhs(p, inertia=inertia)
    a, b, c = _compiled_rates(p, inertia, (s, v, z))
    if inertia:
        want = ref(np.array([s, v, z]))
        got = np.array([a, b, c])
        fs = p.k * abs(s) + p.F_d + (p.beta + p.nu * v) * p.z_m / p.R   # size of the force terms
        scale = np.array([p.V + abs(v), fs / p.m, p.z_m / p.eta + v + abs(p.A * p.k * s) / p.eta])
    else:
        want = ref(np.array([s, z]))
        got = np.array([a, c])
        scale = np.array([p.V + abs(p.V - a), p.z_m / p.eta + abs(p.V - a) + abs(p.A * p.k * s) / p.eta])
    assert np.all(np.abs(got - np.ravel(want)) <= 1e-12 * scale + 1e-300)


# ---------------------------------------------------------------- errors
def test_nonfinite_state_raises_with_time_state_cause():
    # the v < 0 continuation of stick=False diverges (stable step: the default one)
    with pytest.raises(IntegrationError, match=r"t = 0\.\d+ s: the run without events \(stick=False\) reached "
                                               r"s = \S+ m, v = -\S+ m/s, z = \S+ m, where the field of model 'lzh' "
                                               r"is not finite") as ei:
        simulate(DRY, 1.0, method="rk4", stick=False, y0=fixed_point_state(DRY, -1e-6))
    assert "nan" not in str(ei.value) and "inf" not in str(ei.value)


def test_unstable_rk4_step_is_refused_with_step_and_cause():
    # dt = 2e-3 s: dt * 3830 1/s (the fast real eigenvalue of the dry Jacobian) >> 2.785
    with pytest.raises(ParameterError, match=r"dt = 0\.002 s: outside the RK4 stability region for model 'lzh' "
                                             r"\(the decaying mode lambda = -\d+\S* 1/s .*need 0 < dt <= 0\.000\d+ s"):
        simulate(DRY, 1.0, method="rk4", dt=2e-3, stick=False, y0=fixed_point_state(DRY, -1e-6))
    with pytest.raises(ParameterError, match=r"^point 1: dt = 0\.002 s: outside the RK4 stability region"):
        simulate_batch(DRY, 1.0, dt=[1e-5, 2e-3], k=DRY.k)


def test_bad_arguments():
    with pytest.raises(ParameterError, match="duration"):
        simulate(DRY, -1.0)
    with pytest.raises(ParameterError, match="valid methods"):
        simulate(DRY, 1.0, method="euler")
    with pytest.raises(ParameterError, match="z_m"):
        simulate(DRY, 1.0, y0=(0.0, 0.0, 2 * DRY.z_m))
    with pytest.raises(ParameterError, match="strictly increasing"):
        Drive(segments=((0.0, 1e-4), (0.0, 2e-4)))
    with pytest.raises(ParameterError, match="V > 0"):
        Drive(segments=((0.0, -1e-4),))
    with pytest.raises(ParameterError, match="start at t = 0"):
        Drive(segments=((1.0, 1e-4),))
    with pytest.raises(ParameterError, match="hold_from"):
        Drive(hold_from=float("nan"))


# ---------------------------------------------------------------- stiff wet case
def test_wet_auto_picks_implicit_and_is_stable():
    stiff = "radau5" if RADAU_RTOL >= 1e-8 else "rodas4"     # the stiff stepper of auto at the default rtol
    r = simulate(WET, 1200.0)
    assert r.stats["method"] == stiff and "stiffness ratio" in r.stats["auto_reason"]
    assert r.stats["stiffness_ratio"] > 1e5
    _check_invariants(r, WET)
    s = summarize(r)
    assert s.regime == "stick-slip" and s.n_slips >= 2
    assert simulate(DRY, 1.0).stats["method"] == "dp8"          # k = 135 N/m < k*: stick-slip
    settles = simulate(DRY.replace(k=2000.0), 1.0).stats        # k > k* = 804 N/m at V = 1e-4 m/s
    assert settles["method"] == stiff and settles["fixed_point_rate"] < 0
    assert "linearly stable" in settles["auto_reason"]


def test_wet_radau_and_bdf_agree():
    per = [summarize(simulate(WET, 1200.0, method=m, rtol=1e-9)).period for m in ("radau", "bdf")]
    assert abs(per[0] - per[1]) <= 1e-5 * per[0]


# ---------------------------------------------------------------- drives
def test_velocity_steps_and_hold():
    d = Drive(segments=((0.0, 50e-6), (1.0, 500e-6)))
    r = simulate(F4, 2.0, drive=d, method="dop853", y0=fixed_point_state(F4.replace(V=50e-6)))
    assert r.x[-1] == pytest.approx(50e-6 * 1.0 + 500e-6 * 1.0 - r.s[-1], rel=1e-12)
    i = np.searchsorted(r.t, 0.999)
    assert r.spring_force[i] == pytest.approx(fixed_point_state(F4.replace(V=50e-6))[0] * F4.k, rel=1e-6)
    assert r.spring_force[-1] == pytest.approx(fixed_point_state(F4)[0] * F4.k, rel=1e-6)
    # fig:frelax: stop at t_h keeping the stress: z -> A k s exponentially with time eta
    p = preset("relax")
    th = 60.0
    r = simulate(p, 120.0, drive=Drive(hold_from=th), method="radau", y0=fixed_point_state(p))
    assert r.transitions[-1] == (th, "hold")
    after = (r.t >= th) & r.stuck   # from the hold point on (the last sliding sample at t_h is excluded)
    sh = r.s[after][0]
    zh = r.z[after][0]
    assert np.all(r.s[after] == sh) and np.all(r.v[after] == 0) and r.stuck[after].all()
    tau = r.t[after] - th
    zt = p.A * p.k * sh + (zh - p.A * p.k * sh) * np.exp(-tau / p.eta)
    assert np.allclose(r.z[after], zt, rtol=1e-12, atol=1e-12 * p.z_m)


def test_rk4_output_merges_events_and_respects_t_eval():
    r = simulate(DRY, 5.0, method="rk4", n_out=101)
    assert r.t.size == 101 and np.allclose(r.t, np.linspace(0, 5, 101))
    r2 = simulate(DRY, 5.0, method="rk4")
    for t, kind in r2.transitions:
        i = np.searchsorted(r2.t, t, side="right") - 1      # the last sample at a transition starts the new phase
        assert r2.t[i] == t and r2.stuck[i] == (kind == "stick")


# ---------------------------------------------------------------- batch
def test_batch_matches_single_runs():
    ks = np.array([135.0, 5000.0])
    Vs = np.array([110e-6, 500e-6])
    b = simulate_batch(DRY, 12.0, k=ks, V=Vs)
    for i in range(2):
        p = DRY.replace(k=ks[i], V=Vs[i])
        s = summarize(simulate(p, 12.0, method="rk4"))
        assert b["regime"][i] == s.regime
        assert b["n_slips"][i] == s.n_slips
        for key in ("spring_force_min", "spring_force_max", "z_max"):
            assert b[key][i] == pytest.approx(getattr(s, key), rel=1e-6, abs=1e-12)
        assert b["stick_fraction"][i] == pytest.approx(s.stick_fraction, abs=1e-4)
        if s.period is not None:
            assert b["period"][i] == pytest.approx(s.period, rel=1e-9)
    # inertial oscillation from the perturbed fixed point (fig:f5)
    b = simulate_batch(DRY, 1.0, V=50e-3, start="fixed_point", dz=-1e-7)
    s = summarize(simulate(F5, 1.0, method="rk4", y0=fixed_point_state(F5, -1e-7)))
    assert b["regime"][()] == s.regime == "oscillating"
    assert b["period"][()] == pytest.approx(s.period, rel=1e-6)
    assert s.period == pytest.approx(2 * math.pi * math.sqrt(DRY.m / DRY.k), rel=0.05)


# points of the benchmark grid (dry_fit, 20 x 20 log grid V 1e-5..1e-1 m/s, k 10..1e4 N/m,
# indices (i_k, i_V)), covering the three regimes
_GRID_V = np.logspace(-5, -1, 20)
_GRID_K = np.logspace(1, 4, 20)
_GRID_POINTS = [(5, 9), (5, 7), (3, 14), (9, 15), (8, 13), (18, 3)]


@pytest.mark.slow  # a grid of single runs against the batch
def test_batch_agrees_with_simulate_and_summarize_on_the_grid():
    p = preset("dry_fit")
    ks = np.array([_GRID_K[i] for i, _ in _GRID_POINTS])
    Vs = np.array([_GRID_V[j] for _, j in _GRID_POINTS])
    T = 10.0
    b = simulate_batch(p, T, k=ks, V=Vs)
    seen = set()
    for n in range(len(ks)):
        q = p.replace(k=float(ks[n]), V=float(Vs[n]))
        # the engine's single run with the batch's step, trajectory stored: the same numbers up to the rounding
        # of the output; an oscillation's period is the batch's located maxima of v against summarize's
        # linearly interpolated crossings of v = V between stored steps (O(step^2): 1.0e-7 at point 3)
        s = summarize(run_engine(q, T, y0=None, perturbation=0.0, drive=Drive(), method="rk4", rtol=1e-8, atol=None,
                                 grid=None, max_step=math.inf, max_steps=10_000_000, partial=False,
                                 on_range="raise", t_wall=0.0, dt=float(b.dt[n])))
        assert b["regime"][n] == s.regime, (n, b["regime"][n], s.regime)
        assert b["n_slips"][n] == s.n_slips
        if s.period is None:
            assert np.isnan(b["period"][n])
        else:
            assert b["period"][n] == pytest.approx(s.period, rel=1e-6 if s.regime == "oscillating" else 1e-9)
        for key in ("spring_force_min", "spring_force_max", "v_max", "z_min", "z_max"):
            assert b[key][n] == pytest.approx(getattr(s, key), rel=1e-9, abs=1e-15), key
        # independent route: adaptive DOP853 with located events
        d = summarize(simulate(q, T, method="dop853", rtol=1e-9))
        assert b["regime"][n] == d.regime, (n, b["regime"][n], d.regime)
        if d.period is not None:
            # stick-slip periods agree to ~1e-8; the oscillation period is read off linearly
            # interpolated crossings of v = V between stored steps, O(step^2) for the adaptive
            # steps of DOP853 (observed <= 3e-7 relative)
            assert b["period"][n] == pytest.approx(d.period, rel=1e-6), n
        seen.add(s.regime)
    assert seen == {"steady", "stick-slip", "oscillating"}


@pytest.mark.parametrize("name", ["dry", "wet", "relax"])
def test_fixed_point_state_equals_the_derivation(name):
    # fixed_point_state is the generic steady sliding of the model file; the paper's derivation (Eq. 8) decides
    import granfric as g
    from granfric.simulation.integrate import fixed_point_state as fps

    p = g.preset(name, F_d=0.01)
    fp = g.fixed_point(p)
    assert np.allclose(fps(p), [fp["s"], fp["v"], fp["z"]], rtol=1e-13, atol=0)


@pytest.mark.parametrize("name", ["dry", "wet", "dry_fit", "relax"])
def test_fixed_point_state_is_eq_8_in_closed_form(name):
    """Steady sliding of the model file against Eq. (8) solved by hand: ``v_c = V``; the evolution law Eq. (3)
    (Eq. 7 with A != 0: ``dz/dt = -(z - A k s)/eta - v (z - z_m)/R``) at rest in z with ``k s = F(z, V)``,
    ``F = F_d + c (z_m - z)``, ``c = (beta + nu V)/R`` (Eq. 2), is linear in z:
    ``z_c = (A (F_d + c z_m) + V eta z_m / R) / (1 + A c + V eta / R)``, and ``s_c = F(z_c, V)/k``."""
    p = preset(name, F_d=0.01)
    c = (p.beta + p.nu * p.V) / p.R
    zc = (p.A * (p.F_d + c * p.z_m) + p.V * p.eta * p.z_m / p.R) / (1.0 + p.A * c + p.V * p.eta / p.R)
    sc = (p.F_d + c * (p.z_m - zc)) / p.k
    np.testing.assert_allclose(fixed_point_state(p), [sc, p.V, zc], rtol=1e-13, atol=0)
    np.testing.assert_allclose(fixed_point_state(p, -1e-7), [sc, p.V, zc - 1e-7], rtol=1e-13, atol=0)
