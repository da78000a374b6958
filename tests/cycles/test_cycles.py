"""Cycles as computed objects (granfric.cycles), each checked by an independent route.

- period, amplitude and v_max of the f2 (dry) and f8 (wet, stiff) stick-slip cycles against long runs
  of other integrators (scipy DOP853 through the hybrid driver, compiled RODAS4);
- the Floquet multipliers against finite differences of return maps computed by scipy;
- near the Hopf point the velocity amplitude against the normal form's sqrt(-alpha/(omega l1)) law;
- the side of the branch and the stability of its cycles from the sign of l1;
- the fold of cycles at k = 800 N/m against direct simulation on both sides of it and against the
  window measured by benchmarks/hysteresis_window.py.
"""
from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from granfric import simulate
from granfric.cycles.continuation import continue_cycles
from granfric.cycles.cycle import CYCLE_RTOL, find_cycle
from granfric.cycles.hopf_start import critical_real_part, hopf_points, hopf_start
from granfric.model.equations import numeric_rhs
from granfric.model.params import ParameterError, preset

#: hysteresis window at k = 800 N/m as measured by benchmarks/hysteresis_window.py (README, measured-cost table):
#: V_H = 1.010241e-4 m/s to V_upper = 1.014359e-4 m/s, both printed to 7 digits
BENCH_VH, BENCH_VUPPER = 1.010241e-4, 1.014359e-4


@pytest.fixture(scope="module")
def k800():
    """The continuation in V at k = 800 N/m (dry) from its Hopf point through the fold."""
    p = preset("dry", k=800.0)
    return continue_cycles(p, "V", 0.95e-4, 1.03e-4, progress=False)


def _last_period(r):
    """Period, spring-force range and v_max of the last full cycle of a long run (between its last two sticks).

    The run's transitions are among its samples, so the extremes at the stick and the release are exact.
    """
    sticks = [t for t, k in r.transitions if k == "stick"]
    a, b = sticks[-2], sticks[-1]
    sel = (r.t >= a) & (r.t <= b)
    ext = r.extrema.y[(r.extrema.t >= a) & (r.extrema.t <= b)]
    s_all, v_all = np.concatenate([r.s[sel], ext[:, 0]]), np.concatenate([r.v[sel], ext[:, 1]])
    return b - a, r.params.k * (s_all.max() - s_all.min()), v_all.max()


@pytest.mark.slow  # a long scipy reference
def test_f2_cycle_matches_a_long_scipy_run():
    p = preset("dry", V=110e-6, k=135.0)
    c = find_cycle(p)
    T, amp, vmax = _last_period(simulate(p, 60.0, method="dop853", rtol=1e-10))
    assert c.kind == "stick-slip" and c.stable and c.residual < 1e3 * CYCLE_RTOL
    assert c.period == pytest.approx(T, rel=1e3 * CYCLE_RTOL)
    assert c.amplitude == pytest.approx(amp, rel=1e3 * CYCLE_RTOL)
    assert c.v_max == pytest.approx(vmax, rel=1e3 * CYCLE_RTOL)
    # one stick and one release per period; a strongly attracting cycle with a zero multiplier (the stick
    # collapses v), zero to the tolerance of the monodromy matrix
    assert [k for _t, k in c.events] == ["stick", "slip"]
    assert abs(c.multipliers[0]) < 1e-3 and abs(c.multipliers[1]) < 1e2 * CYCLE_RTOL


@pytest.mark.slow  # a long stiff reference run
def test_f8_wet_stiff_cycle_matches_a_long_rodas4_run_by_both_steppers():
    """The stiff wet set: auto takes an implicit stepper (the variational equations on it); explicit dp8 agrees."""
    p = preset("wet", V=0.2e-6, k=110.0)
    r = simulate(p, 8000.0, method="rodas4", rtol=1e-10)
    T, amp, vmax = _last_period(r)  # 36 periods: the transient (multiplier 0.41) is below 1e-13
    c = find_cycle(p, guess=[r.s[-1], r.v[-1], r.z[-1]], settle=4 * T)
    assert c.stats["method"] in ("rodas4", "radau5") and c.kind == "stick-slip" and c.stable
    assert c.period == pytest.approx(T, rel=1e3 * CYCLE_RTOL)
    assert c.amplitude == pytest.approx(amp, rel=1e3 * CYCLE_RTOL)
    assert c.v_max == pytest.approx(vmax, rel=1e3 * CYCLE_RTOL)
    v = find_cycle(p, guess=c, method="dp8")
    assert v.period == pytest.approx(c.period, rel=1e2 * CYCLE_RTOL)
    # both from the variational equations: each within its multiplier_tol (1e3 rtol)
    assert abs(v.multipliers[0] - c.multipliers[0]) < v.multiplier_tol + c.multiplier_tol


def _stick_map(p, y_stick, t_max):
    """(s, z) at the next stick from a stuck state, by the scipy hybrid driver (DOP853, rtol 1e-12)."""
    r = simulate(p, t_max, y0=y_stick, method="dop853", rtol=1e-12)
    t_st = next(t for t, k in r.transitions if k == "stick")
    i = int(np.argmin(np.abs(r.t - t_st)))
    return np.array([r.s[i], r.z[i]])


def test_stick_slip_multipliers_match_finite_differences_of_the_stick_map():
    """k = 800 N/m, V = 0.96e-4 m/s: a stick-slip cycle with a multiplier of about 0.38."""
    p = preset("dry", k=800.0, V=0.96e-4)
    c = find_cycle(p)
    assert c.kind == "stick-slip" and 0.1 < abs(c.multipliers[0]) < 0.9
    y_st = c.event_states[[k for _t, k in c.events].index("stick")]
    base = np.array([y_st[0], y_st[2]])
    h = 1e-5 * np.abs(base)
    D = np.empty((2, 2))
    for j in range(2):
        e = np.zeros(2)
        e[j] = h[j]
        yp, ym = base + e, base - e
        fp = _stick_map(p, np.array([yp[0], 0.0, yp[1]]), 1.5 * c.period)
        fm = _stick_map(p, np.array([ym[0], 0.0, ym[1]]), 1.5 * c.period)
        D[:, j] = (fp - fm) / (2 * h[j])
    mu_fd = np.sort(np.abs(np.linalg.eigvals(D)))[::-1]
    assert mu_fd[0] == pytest.approx(abs(c.multipliers[0]), abs=1e-5)
    assert mu_fd[1] < 1e-5


def test_smooth_cycle_multipliers_match_finite_differences_of_the_poincare_map():
    """An unstable smooth cycle (k = 800 N/m, just above V_H): scipy's DOP853 on the smooth field, v = V events."""
    p0 = preset("dry", k=800.0)
    P_H = hopf_points(p0, "V", 0.95e-4, 1.05e-4)[0]
    hs = hopf_start(p0, "V", P_H, amplitude=0.3)
    p = p0.replace(V=hs.first_value)
    c = find_cycle(p, hs.y_first, period=2 * np.pi / hs.omega)
    assert c.kind == "smooth" and not c.stable
    f = numeric_rhs(p)
    atol = 1e-14 * np.array([1e-5, p.V, p.z_m])

    def P(sz):
        ev = lambda t, y: y[1] - p.V
        ev.direction = 1
        sol = solve_ivp(lambda t, y: f(y), (0, 1.5 * c.period), [sz[0], p.V, sz[1]], method="DOP853",
                        rtol=1e-13, atol=atol, events=ev)
        ye = next(y for t, y in zip(sol.t_events[0], sol.y_events[0]) if t > 0.5 * c.period)
        return np.array([ye[0], ye[2]])

    base = np.array([c.y0[0], c.y0[2]])
    assert np.max(np.abs(P(base) - base) / np.array([1e-5, p.z_m])) < 1e-8  # the same cycle
    h = 1e-4 * np.array([c.amplitude / p.k, 1e-3 * p.z_m])
    D = np.column_stack([(P(base + e) - P(base - e)) / (2 * e.sum()) for e in np.diag(h)])
    mu_fd = np.linalg.eigvals(D)
    mu_fd = mu_fd[np.argsort(-np.abs(mu_fd))]
    assert abs(mu_fd[0] - c.multipliers[0]) < 1e-6
    assert abs(mu_fd[1] - c.multipliers[1]) < 1e-6


def test_amplitude_near_the_hopf_point_follows_the_normal_form():
    p = preset("dry", k=800.0)
    P_H = hopf_points(p, "V", 0.95e-4, 1.05e-4)[0]
    amps = np.array([0.04, 0.02, 0.01])
    errs = []
    for a in amps:
        hs = hopf_start(p, "V", P_H, amplitude=a)
        c = find_cycle(p.replace(V=hs.first_value), hs.y_first, period=2 * np.pi / hs.omega)
        ratio = 0.5 * (c.v_max - c.v_min) / hs.amplitude_v
        errs.append(abs(ratio - 1))
        assert c.period == pytest.approx(2 * np.pi / hs.omega, rel=10 * a**2)
    # the normal form's error is of the next order: relative error ~ amplitude^2 ~ |alpha| (the fitted slope
    # is 2 plus O(amplitude) from the term after it)
    assert errs[0] < 1e-4 and errs[0] > errs[1] > errs[2]
    slope = np.polyfit(np.log(amps), np.log(errs), 1)[0]
    assert slope == pytest.approx(2.0, abs=0.3)


def test_subcritical_branch_leaves_on_the_stable_side_with_unstable_cycles(k800):
    hopf = k800.special("hopf")[0]
    first = k800.branches[0].points[0]
    assert hopf.value < first.params["V"]  # l1 > 0: cycles where the fixed point is stable
    assert critical_real_part(first.params, "V", first.params["V"]) < 0
    assert first.kind == "smooth" and not first.stable and abs(first.multipliers[0]) > 1


def test_supercritical_branch_leaves_on_the_unstable_side_with_stable_cycles():
    p = preset("dry", V=0.01)
    res = continue_cycles(p, "k", 200.0, 300.0, max_points=4, progress=False)
    hopf = res.special("hopf")[0]
    assert "supercritical" in hopf.note
    pts = res.branches[0].points
    assert all(c.params["k"] < hopf.value for c in pts)  # l1 < 0: below k*, where the fixed point is unstable
    assert all(critical_real_part(c.params, "k", c.params["k"]) > 0 for c in pts)
    assert all(c.stable and c.kind == "smooth" for c in pts)


def test_fold_of_cycles_at_k800_bounds_the_bistable_window(k800):
    hopf, fold, graze = k800.special("hopf")[0], k800.special("fold")[0], k800.special("grazing")[0]
    # the benchmark's window, to the 7 digits it prints
    assert hopf.value == pytest.approx(BENCH_VH, abs=5e-11)
    assert fold.value == pytest.approx(BENCH_VUPPER, abs=5e-11)
    # the branch grazes (smooth -> stick-slip) just before it turns; the fold is a multiplier +1
    assert hopf.value < graze.value < fold.value
    assert abs(abs(fold.cycle.multipliers[0]) - 1) < 1e-3 and fold.cycle.kind == "stick-slip"
    assert graze.cycle.grazing_distance == pytest.approx(0.0, abs=1e-4)
    # direct simulation: below the fold the stick-slip cycle persists, above it dies out
    y_fold = fold.cycle.y0
    T = 40.0
    for factor, persists in ((1 - 1e-4, True), (1 + 1e-3, False)):
        r = simulate(fold.cycle.params.replace(V=fold.value * factor), T, y0=y_fold, method="dp8", rtol=1e-10)
        assert any(t > T - 5 and k == "stick" for t, k in r.transitions) == persists, factor


def test_branch_points_are_cycles_with_small_residuals_and_stability_changes_only_at_special_points(k800):
    br = k800.branches[0]
    assert br.start == "hopf" and len(br.points) >= 8
    assert max(c.residual for c in br.points) < 1e3 * CYCLE_RTOL
    st = [c.stable for c in br.points]
    assert None not in st  # every multiplier decided: none within its accuracy of the unit circle
    changes = sum(a != b for a, b in zip(st, st[1:]))
    assert changes == 1  # unstable smooth -> stable stick-slip, across the grazing and fold


def test_bad_input_names_the_parameter():
    p = preset("dry", k=800.0)
    with pytest.raises(ParameterError, match="unknown parameter 'bogus'"):
        continue_cycles(p, "bogus", 1.0, 2.0)
    with pytest.raises(ParameterError, match="empty range"):
        continue_cycles(p, "V", 2e-4, 1e-4)
    with pytest.raises(ParameterError, match="no Hopf point of model"):
        continue_cycles(p, "V", 2e-4, 3e-4, start="hopf")
    with pytest.raises(ParameterError, match="m = 0"):
        find_cycle(p.replace(m=0.0))


def test_supercritical_dry_branch_has_a_bistable_window_between_a_smooth_fold_and_its_grazing_corner():
    """dry, V = 0.01 m/s, continuation in k from the supercritical Hopf point down.

    The stable smooth cycles fold at k_F (multiplier +1), come back unstable, graze at k_G > k_F and
    turn there (a corner) into the stable stick-slip branch.  Direct runs (dp8) confirm the window:
    inside it both cycles persist; below k_F the smooth cycle is gone, above k_G the stick-slip one.
    """
    p = preset("dry", V=0.01)
    res = continue_cycles(p, "k", 140.0, 300.0, progress=False)
    folds, graze = res.special("fold"), res.special("grazing")
    smooth_fold = next(f for f in folds if "turning point" in f.note)
    assert len(graze) == 1 and smooth_fold.value < graze[0].value
    kF, kG = smooth_fold.value, graze[0].value
    pts = res.branches[0].points
    smooth = min((c for c in pts if c.kind == "smooth" and c.stable), key=lambda c: abs(c.params["k"] - kF))
    sticky = min((c for c in pts if c.kind == "stick-slip" and c.stable), key=lambda c: abs(c.params["k"] - kG))

    def sticks_late(k, c, n=300):  # long enough for the slow passage past a fold (about 150 periods at 0.5 N/m)
        r = simulate(p.replace(k=k), n * c.period, y0=c.y0, method="dp8", rtol=1e-10)
        return any(t > (n - 10) * c.period and kind == "stick" for t, kind in r.transitions)

    mid = 0.5 * (kF + kG)
    assert not sticks_late(mid, smooth) and sticks_late(mid, sticky)
    assert sticks_late(kF - 0.5, smooth)       # below the smooth fold: no smooth cycle
    assert not sticks_late(kG + 0.5, sticky)   # above the grazing: no stick-slip cycle


def test_the_branch_from_a_simulated_cycle_meets_the_branch_from_the_hopf_point(k800):
    """From the stable stick-slip cycle at 0.95e-4 m/s the continuation turns at the same fold and ends at V_H."""
    p = preset("dry", k=800.0)
    res = continue_cycles(p, "V", 0.95e-4, 1.03e-4, start="cycle", progress=False)
    (br,) = res.branches
    assert br.start == "cycle" and br.end == "hopf"
    assert res.special("fold")[0].value == pytest.approx(k800.special("fold")[0].value, rel=1e-9)
    assert res.special("grazing")[0].value == pytest.approx(k800.special("grazing")[0].value, rel=1e-8)
    assert res.special("hopf")[0].value == pytest.approx(k800.special("hopf")[0].value, rel=1e-12)
