"""Hard cases of the integrator: stiffness, degenerate parameters, tiny
perturbations, long runs and chained events.  Expected values come from
independent routes: eigenvalues of the core Jacobian, closed forms, exact
scalings of the equations, another integration method."""
import math

import numpy as np
import pytest

from granfric import (
    Drive,
    IntegrationError,
    ParameterError,
    eigenvalues,
    fixed_point_state,
    k_star,
    preset,
    simulate,
    simulate_batch,
    summarize,
)
from granfric.analysis.numeric import jacobian
from granfric.simulation.engine_run import RADAU_RTOL, run_engine

DRY = preset("dry")       # fig:f2 caption
WET = preset("wet")       # fig:f8 caption


def _fixed_point_closed_form(p):
    """Eq. (8) and Eq. (11) for A = 0."""
    zc = p.z_m * p.eta * p.V / (p.R + p.eta * p.V)
    Fc = p.F_d + p.z_m * (p.beta + p.nu * p.V) / (p.R + p.eta * p.V)
    return zc, Fc


def _check_invariants(r, p):
    assert np.all(np.isfinite(np.c_[r.t, r.s, r.v, r.z]))
    assert np.all(r.v[~r.stuck] >= 0.0) and np.all(r.v[r.stuck] == 0.0)
    assert np.all(r.z >= 0.0) and np.all(r.z <= p.z_m)
    kinds = [k for _, k in r.transitions]
    assert all(a != b for a, b in zip(kinds, kinds[1:])), "stick and slip must alternate"


def _static_residual(p, s, z):
    """k s - F(z, 0) (Eq. 2 at v = 0)."""
    return p.k * s - (p.F_d - p.beta * (z - p.z_m) / p.R)


# ---------------------------------------------------------------- stiff wet parameters
def test_wet_rk4_with_unstable_step_raises_naming_step_and_cause():
    lam = eigenvalues(WET)
    fast = lam[np.argmin(lam.real)].real            # the fast decaying mode, ~ -1e5 1/s
    dt = 5.0 / abs(fast)                             # RK4 is stable only for dt |lambda| <= 2.785
    with pytest.raises(ParameterError, match=rf"dt = {dt:.6g} s: outside the RK4 stability region.*likely cause: "
                                             r"stiff.*method='rodas4'"):
        simulate(WET, 800.0, method="rk4", dt=dt)
    # inside the stability interval it runs and agrees with the implicit method
    r = simulate(WET, 800.0, method="rk4", dt=2.0 / abs(fast), n_out=11, max_steps=10**8)
    assert r.status == "success"
    q = simulate(WET, 800.0, method="radau", rtol=1e-10, n_out=11)
    F0 = WET.beta * WET.z_m / WET.R
    assert np.allclose(r.spring_force, q.spring_force, rtol=0, atol=1e-7 * F0)


def test_wet_auto_is_implicit_and_radau_bdf_stable():
    r = simulate(WET, 1200.0)
    assert r.stats["method"] == ("radau5" if RADAU_RTOL >= 1e-8 else "rodas4")    # auto's stiff stepper at rtol 1e-8
    _check_invariants(r, WET)
    b = simulate(WET, 1200.0, method="bdf", rtol=1e-9)
    _check_invariants(b, WET)
    # first release from rest: z stays 0 while stuck, so k V t = beta z_m / R (closed form)
    t1 = WET.beta * WET.z_m / (WET.R * WET.k * WET.V)
    for res in (r, b):
        assert res.transitions[0][1] == "slip"
        assert res.transitions[0][0] == pytest.approx(t1, rel=1e-12)


# ---------------------------------------------------------------- degenerate parameters
@pytest.mark.slow  # long runs to steady state
@pytest.mark.parametrize("k", [135.0, 1000.0, 1e4])
def test_degenerate_line_has_no_hopf_point_and_reaches_steady_state(k):
    # beta/R = nu/eta exactly (binary-exact R = 2^-17 m, eta = 1/8 s, beta = 720 R): no Hopf
    # point (k* undefined), the fixed point is stable
    R = 2.0 ** -17
    p = DRY.replace(R=R, eta=0.125, beta=720.0 * R, k=k)
    assert p.beta / p.R == p.nu / p.eta
    assert math.isnan(float(k_star(p)))
    assert np.all(eigenvalues(p).real < 0)
    rate = -eigenvalues(p)[0].real
    T = 30.0 / rate                                  # e^-30 of the initial perturbation left
    r = simulate(p, T, y0=fixed_point_state(p, -0.01 * p.z_m), method="dop853", rtol=1e-11, n_out=200)
    zc, Fc = _fixed_point_closed_form(p)
    assert abs(r.z[-1] - zc) <= 1e-9 * p.z_m
    assert abs(r.spring_force[-1] - Fc) <= 1e-9 * Fc
    assert abs(r.v[-1] - p.V) <= 1e-9 * p.V
    assert summarize(r).regime == "steady" and not r.transitions


def test_beta_zero_releases_at_once_and_slides_steadily():
    # beta = 0, F_d = 0: no static threshold; from rest g = k s > 0 as soon as s > 0
    p = DRY.replace(beta=0.0)
    assert math.isnan(float(k_star(p))) and np.all(eigenvalues(p).real < 0)
    r = simulate(p, 5.0, method="dop853", rtol=1e-11)
    _check_invariants(r, p)
    assert r.transitions[0][1] == "slip" and r.transitions[0][0] <= 1e-12
    assert not any(k == "stick" for _, k in r.transitions)
    zc, Fc = _fixed_point_closed_form(p)
    assert Fc == pytest.approx(p.z_m * p.nu * p.V / (p.R + p.eta * p.V))
    assert abs(r.spring_force[-1] - Fc) <= 1e-8 * Fc
    assert abs(r.z[-1] - zc) <= 1e-8 * p.z_m


@pytest.mark.parametrize("method", ["rk4", "dop853"])
def test_tiny_z_m_is_the_exact_scaling_of_f2(method):
    # (z_m, R, V, beta, F_d) -> lam (...) maps solutions to lam (s, v, z)(t) at the same times
    # (Eqs. 1-3 are homogeneous of degree 1 in these and the state): the period is unchanged.
    lam = 1e-6
    q = DRY.replace(z_m=DRY.z_m * lam, R=DRY.R * lam, V=DRY.V * lam, beta=DRY.beta * lam)
    kw = {"rtol": 1e-10} if method == "dop853" else {}
    a = simulate(DRY, 12.0, method=method, **kw)
    b = simulate(q, 12.0, method=method, **kw)
    _check_invariants(b, q)
    assert len(a.transitions) == len(b.transitions)
    ta = np.array([t for t, _ in a.transitions])
    tb = np.array([t for t, _ in b.transitions])
    assert np.allclose(tb, ta, rtol=1e-9, atol=0)
    sa, sb = summarize(a), summarize(b)
    assert sb.period == pytest.approx(sa.period, rel=1e-9)
    assert sb.spring_force_max == pytest.approx(lam * sa.spring_force_max, rel=1e-8)
    assert sb.v_max == pytest.approx(lam * sa.v_max, rel=1e-8)


def test_wet_tiny_drive_velocity_sticks_and_releases_correctly():
    p = WET.replace(V=1e-9)
    t1 = p.beta * p.z_m / (p.R * p.k * p.V)         # first release from rest, closed form
    r = simulate(p, t1 + 6000.0, method="radau", rtol=1e-9)
    _check_invariants(r, p)
    assert r.transitions[0][1] == "slip" and r.transitions[0][0] == pytest.approx(t1, rel=1e-12)
    sticks = [t for t, k in r.transitions if k == "stick"]
    slips = [t for t, k in r.transitions if k == "slip"]
    assert len(sticks) >= 4
    F0 = p.beta * p.z_m / p.R
    for (t, kind) in r.transitions[1:]:
        i = np.searchsorted(r.t, t)
        s, z = r.s[i], r.z[i]
        g = _static_residual(p, s, z)
        if kind == "slip":
            assert abs(g) <= 1e-10 * F0                # released on the threshold
        else:
            assert g < 0 and r.v[i] == 0.0               # stuck below it
            # independent release time: root of the closed-form stuck phase (A = 0)
            from scipy.optimize import brentq

            def gs(tau, s=s, z=z):
                return _static_residual(p, s + p.V * tau, z * math.exp(-tau / p.eta))
            nxt = [u for u in slips if u > t]
            if nxt:
                tau = brentq(gs, 0.0, 10 * (nxt[0] - t), xtol=1e-12)
                assert nxt[0] - t == pytest.approx(tau, rel=1e-9)


@pytest.mark.slow
@pytest.mark.xfail(reason="known problem: radau/bdf at rtol <= 1e-10 crawl (steps of ~1e-4 s) in the "
                          "slip after a release at V = 1e-9 m/s on wet; rtol = 1e-9 is fine", strict=False)
def test_wet_tiny_drive_velocity_tight_tolerance_does_not_crawl():
    p = WET.replace(V=1e-9)
    t1 = p.beta * p.z_m / (p.R * p.k * p.V)
    r = simulate(p, t1 + 3000.0, method="radau", rtol=1e-10, max_steps=5000)
    assert r.status == "success"


def test_rodas4_at_tight_tolerance_does_not_crawl_where_radau_does():
    # the case of the xfail above with the compiled Rosenbrock method: 1274 steps
    p = WET.replace(V=1e-9)
    t1 = p.beta * p.z_m / (p.R * p.k * p.V)
    r = simulate(p, t1 + 3000.0, method="rodas4", rtol=1e-10, max_steps=5000)
    assert r.status == "success" and [k for _, k in r.transitions][:1] == ["slip"]

# fig:f8's work-precision case: a slip ends where v and k s - F(0, z) reach 0 together, and the dense output's
# stick state has k s - F(0, z) = +1e-9 N (round-off of a force of 1e-2 N), so the tie rule slides on from v = 0
F8_STIFF = WET.replace(V=0.2e-6, k=110.0)


@pytest.fixture(scope="module")
def f8_stiff_reference():
    """Transition times of the compiled Rosenbrock method at rtol 1e-10 (the independent route)."""
    r = simulate(F8_STIFF, 3000.0, method="rodas4", rtol=1e-10)
    return np.array([t for t, _ in r.transitions]), [k for _, k in r.transitions]


@pytest.mark.parametrize("method, bound", [("radau", 1.0), ("bdf", 50.0)])
def test_scipy_restart_from_v0_at_the_force_balance_goes_on(method, bound, f8_stiff_reference):
    # the first step of Radau (4 ms) from that v = 0 ended below v = 0 from its start; the stick there released
    # at once, and the run went round stick-release-restart at one time without end.  The restart is retaken
    # shorter (sliding.RESTART_SHRINK); the times of all 21 transitions agree with the reference to `bound` tolerances
    # of a period (radau 0.08, bdf 10.3 at rtol 1e-4, measured; bdf's global error grows with the cycles)
    t_ref, kinds = f8_stiff_reference
    rtol = 1e-4
    r = simulate(F8_STIFF, 3000.0, method=method, rtol=rtol)
    assert r.status == "success" and [k for _, k in r.transitions] == kinds and len(kinds) == 21
    period = t_ref[2] - t_ref[0]
    err = np.max(np.abs(np.array([t for t, _ in r.transitions]) - t_ref)) / (period * rtol)
    assert err < bound


def test_scipy_route_stops_a_stick_release_loop_at_one_time(monkeypatch):
    # without the shorter restart the run above goes round stick, release at once, restart at one time: the run
    # stops as chattering after codes.MAX_ZERO_PHASES such phases instead of going round for ever
    import granfric.simulation.sliding as sliding
    monkeypatch.setattr(sliding, "RESTART_TRIES", 0)
    with pytest.raises(IntegrationError, match=r"chatters between stick and slip at t = 1504\.9 s"):
        simulate(F8_STIFF, 3000.0, method="radau", rtol=1e-4)
    r = simulate(F8_STIFF, 3000.0, method="radau", rtol=1e-4, partial=True)
    assert r.status != "success" and 1504.0 < r.t[-1] < 1505.0


# ---------------------------------------------------------------- tiny perturbations
def _leading_mode_amplitude(p, r, yc):
    """|w^H (y - y_c)| for the left eigenvector w of the leading eigenvalue of the core Jacobian."""
    J = jacobian(p)
    lam, W = np.linalg.eig(J.T)          # left eigenvectors of J
    i = int(np.argmax(lam.real))
    dy = np.c_[r.s - yc[0], r.v - yc[1], r.z - yc[2]]
    return np.abs(dy @ W[:, i]), lam[i]


@pytest.mark.parametrize("k, T", [(135.0, 2.5), (2000.0, 3.0)])   # k* = 763 N/m for DRY
def test_tiny_perturbation_grows_or_decays_at_the_eigenvalue_rate(k, T):
    p = DRY.replace(k=k)
    lam = eigenvalues(p)[0]
    assert (lam.real > 0) == (k < float(k_star(p)))
    r = simulate(p, T, y0=fixed_point_state(p, 1e-12 * p.z_m), method="rk4", stick=False, n_out=3001)
    if lam.real < 0:
        # the decay ends on the floating-point equilibrium of the discrete map, ~1e-13 relative
        # (4% of this perturbation) away from the closed form: measure from the converged state
        yc = np.array([r.s[-1], r.v[-1], r.z[-1]])
        assert np.all(np.abs(yc - fixed_point_state(p)) <= 1e-12 * np.array([abs(yc[0]), p.V, p.z_m]))
    else:
        yc = fixed_point_state(p)
    amp, lam_j = _leading_mode_amplitude(p, r, yc)
    assert lam_j == pytest.approx(lam, rel=1e-9)
    a0 = amp[0]
    # after the fast mode (-3.8e3 1/s) has decayed; growth: while still linear (amplitude < 1e6 a0).
    # Decay: the perturbation (8e-18 m) is only ~1e3 above the rounding of the state (eps |y|),
    # and the discrete map lands exactly on its floating-point fixed point by t ~ 0.3 s: the decay
    # is measurable over two decades (amp > 1e-2 a0), which bounds the accuracy of the fitted rate.
    if lam.real > 0:
        use = (r.t > 0.02) & (amp < 1e6 * a0)
        tol = 1e-4
    else:
        use = (r.t > 0.02) & (amp > 1e-2 * a0)
        tol = 0.05
    assert use.sum() > 50
    rate = np.polyfit(r.t[use], np.log(amp[use]), 1)[0]
    assert rate == pytest.approx(lam.real, rel=tol), (rate, lam)
    if lam.real > 0:
        assert amp[-1] > 1e8 * a0
    else:
        assert amp[-1] < 1e-2 * a0


# ---------------------------------------------------------------- long runs
@pytest.mark.slow  # a thousand cycles
def test_thousand_stick_slip_cycles_keep_period_and_invariants():
    T = 1950.0                                        # > 1000 cycles of 1.907 s
    r = simulate(DRY, T, method="rk4", max_steps=10**8)
    assert r.status == "success"
    _check_invariants(r, DRY)
    slips = np.array([t for t, k in r.transitions if k == "slip"])
    sticks = np.array([t for t, k in r.transitions if k == "stick"])
    assert slips.size >= 1000
    assert abs(sticks.size - slips.size) <= 1
    P = np.diff(slips[2:])
    ref = summarize(simulate(DRY, 12.0, method="dop853", rtol=1e-12)).period
    assert np.all(np.abs(P - ref) <= 1e-9 * ref), (P.min(), P.max(), ref)
    # the state at the slip events repeats (no drift): s on the threshold, z from the stick phase (the run's
    # 3.5e7 steps are sampled at RK4_MAX_SAMPLES equally spaced times; the events carry their states)
    y_slip = np.array([e.y for e in r.events if e.kind == "slip"])[2:]
    s_slip, z_slip = y_slip[:, 0], y_slip[:, 2]
    assert np.ptp(s_slip) <= 1e-9 * abs(s_slip).max()
    assert np.ptp(z_slip) <= 1e-9 * DRY.z_m
    # over whole cycles the slider moves exactly as the drive: x(slip_n) - x(slip_0) = V (t_n - t_0)
    x = DRY.V * slips[2:] - s_slip
    assert np.allclose(x - x[0], DRY.V * (slips[2:] - slips[2]), rtol=0, atol=1e-9 * DRY.V * T)
    # the batch integrates the same 1000 cycles as the engine's single run with its step (to round-off), and
    # as this run within the agreement of the two RK4 implementations over 1000 cycles
    b = simulate_batch(DRY, T)
    e = run_engine(DRY, T, y0=None, perturbation=0.0, drive=Drive(), method="rk4", rtol=1e-8, atol=None, grid=None,
                   max_step=math.inf, max_steps=10**8, partial=False, on_range="raise", t_wall=0.0, dt=float(b.dt))
    slips_e = np.array([ev.t for ev in e.events if ev.kind == "slip"])
    assert b["period"][()] == pytest.approx(np.mean(np.diff(slips_e[slips_e >= T / 2])), rel=1e-12)
    assert b["period"][()] == pytest.approx(np.mean(np.diff(slips[slips >= T / 2])), rel=1e-8)


# ---------------------------------------------------------------- event chaining
@pytest.mark.parametrize("method", ["rk4", "dop853"])
def test_release_at_t0_is_the_run_from_rest_shifted(method):
    # from rest, z stays 0 while stuck and the slider is released when k s = beta z_m / R, at
    # t1 = s0 / V.  Starting exactly on the threshold, (s0, 0, 0), the stuck phase has zero length
    # and the run is the one from rest shifted by t1.
    s0 = DRY.beta * DRY.z_m / (DRY.R * DRY.k)
    t1 = s0 / DRY.V
    kw = {"rtol": 1e-11} if method == "dop853" else {"dt": t1 / 40000}   # t1 on the step grid
    a = simulate(DRY, t1 + 8.0, method=method, **kw)
    b = simulate(DRY, 8.0, y0=(s0, 0.0, 0.0), method=method, **kw)
    assert b.transitions[0][1] == "slip" and b.transitions[0][0] <= 1e-12
    assert a.transitions[0][0] == pytest.approx(t1, rel=1e-12)
    ta = np.array([t for t, _ in a.transitions]) - t1
    tb = np.array([t for t, _ in b.transitions])
    assert [k for _, k in a.transitions] == [k for _, k in b.transitions]
    tol = 1e-9 if method == "dop853" else 1e-8
    assert np.allclose(ta, tb, rtol=0, atol=tol * 8.0)


def test_output_times_on_the_events_do_not_duplicate_or_move_them():
    a = simulate(DRY, 8.0, method="rk4")
    te = np.array([t for t, _ in a.transitions])
    b = simulate(DRY, 8.0, method="rk4", t_eval=np.r_[0.0, te, 8.0])   # step boundaries at the events
    assert [k for _, k in a.transitions] == [k for _, k in b.transitions]
    tb = np.array([t for t, _ in b.transitions])
    assert np.allclose(tb, te, rtol=0, atol=1e-9)


@pytest.mark.parametrize("method", ["rk4", "radau"])
def test_hold_starting_at_a_stick_event(method):
    a = simulate(DRY, 6.0, method=method)
    t_st = next(t for t, k in a.transitions if k == "stick")
    i = np.searchsorted(a.t, t_st)
    r = simulate(DRY, t_st + 2.0, method=method, drive=Drive(hold_from=t_st))
    kinds = [k for _, k in r.transitions]
    assert kinds[-1] == "hold" and r.transitions[-1][0] == t_st
    assert "slip" not in kinds[kinds.index("hold"):]
    # stick event (if located in the last step before the hold) within round-off of the hold time
    if kinds[-2] == "stick":
        assert abs(r.transitions[-2][0] - t_st) <= 1e-9
    after = r.t >= t_st
    # at rest from the hold on; a sliding row at t_st itself is the state the hold stops, whose v is the stick of
    # run a at t_st to its velocity tolerance (the default rtol times V)
    assert np.all(r.stuck[r.t > t_st]) and np.all(r.v[after & r.stuck] == 0.0)
    assert np.all(np.abs(r.v[after & ~r.stuck]) <= 1e-8 * DRY.V)
    assert np.allclose(r.s[after], a.s[i], rtol=1e-7)
    zh, t_held, z_held = r.z[after][0], r.t[after], r.z[after]
    if method == "rk4":
        # fixed steps dt from the hold: the k-th sample is the flow over k dt, while its time stamp carries the
        # rounding of k additions t + dt (2.5e-12 s after 36,000 steps, 2.5e-11 of z through 1/eta); compare at
        # k dt (the last sample, a shorter step onto t_end, is left out)
        k = np.round((t_held[:-1] - t_st) / r.stats["dt"])
        assert np.all(np.abs(t_st + k * r.stats["dt"] - t_held[:-1]) <= 1e-11)
        t_held, z_held = t_st + k * r.stats["dt"], z_held[:-1]
    assert np.allclose(z_held, zh * np.exp(-(t_held - t_st) / DRY.eta), rtol=1e-12, atol=1e-15 * DRY.z_m)
