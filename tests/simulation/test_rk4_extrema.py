"""Located extrema of the RK4 method (contract item 6) and its grazing stick events.

The expected extrema come from the independent hybrid reference of
``tests/_hybrid_reference.py`` (DOP853 at rtol 1e-12, extrema as solve_ivp
events); the stuck-phase extremum of z from solve_ivp on the stuck dynamics.
"""
import numpy as np
import pytest
from _hybrid_reference import reference_run
from scipy.integrate import solve_ivp

from granfric import Drive, preset, simulate
from granfric.model.equations import numeric_rhs
from granfric.simulation.batch import default_rk4_step
from granfric.simulation.codes import EXT_BOUNDARY, EXT_MAX, EXT_MIN, VAR_S, VAR_V, VAR_Z
from granfric.simulation.state import fixed_point_state

DRY = preset("dry")
#: an inertial oscillation around the unstable fixed point (no stick): extrema of s, v and z every cycle
OSC = DRY.replace(V=5e-2)
OSC_T = 1.5
#: the grazing case: v dips to 0 once, just before t = 10 s, for 25 microseconds
GRAZE = DRY.replace(V=1e-2, k=146.8833)
GRAZE_T = 10.0
#: reference extrema closer than this to a transition are the phase boundary itself (s)
AT_TRANSITION = 1e-6
#: step factors of the convergence fit (times the default step) and the order expected
CONV_FACTORS = (4.0, 2.0, 1.0, 0.5)
ORDER = 4.0
ORDER_TOL = 0.5
#: value errors relative to the scales (F_0/k, V, z_m): default step, and the reference's own accuracy
VALUE_RTOL = 1e-7
REF_FLOOR = 1e-11


def _scales(p):
    """The variables' scales (F_0/k, V, z_m)."""
    return np.array([(abs(p.F_d) + p.beta * p.z_m / p.R) / p.k, p.V, p.z_m])


def _kind(word):
    return EXT_MIN if word == "min" else EXT_MAX


def _interior(ref):
    """The reference's smooth extrema inside a phase (not at a transition, not at t = 0)."""
    tt = [t for t, _ in ref.transitions]
    return [e for e in ref.extrema if e[0] > AT_TRANSITION and all(abs(e[0] - t) > AT_TRANSITION for t in tt)]


def _match(ref_ext, ex):
    """For each reference extremum the rk4 one of the same variable and kind nearest in time: (dt, dvalue) arrays."""
    errs = []
    for t, var, word, val in ref_ext:
        sel = np.nonzero((ex.var == var) & (ex.kind == _kind(word)))[0]
        assert sel.size, f"no rk4 {word} of variable {var} (reference at t = {t})"
        j = sel[np.argmin(np.abs(ex.t[sel] - t))]
        errs.append((abs(ex.t[j] - t), abs(ex.y[j, var] - val), var))
    return np.array(errs)


@pytest.fixture(scope="module")
def dry_ref():
    return reference_run(DRY, 6.0, np.zeros(3))


@pytest.fixture(scope="module")
def osc_ref():
    return reference_run(OSC, OSC_T, fixed_point_state(OSC, -1e-7))


def _max_rel_error(p, ref, r):
    """Largest value error of the located extrema relative to the variables' scales."""
    err = _match(_interior(ref), r.extrema)
    return float(np.max(err[:, 1] / _scales(p)[err[:, 2].astype(int)]))


@pytest.mark.parametrize("case", ["dry", "osc"])
@pytest.mark.parametrize("n_out", [None, 201])
def test_extrema_agree_with_the_reference_whatever_the_output_times(case, n_out, dry_ref, osc_ref):
    p, ref, t_end, y0 = ((DRY, dry_ref, 6.0, np.zeros(3)) if case == "dry"
                         else (OSC, osc_ref, OSC_T, fixed_point_state(OSC, -1e-7)))
    r = simulate(p, t_end, y0=y0, method="rk4", n_out=n_out)
    ex = r.extrema
    assert np.all(np.diff(ex.t) >= 0)
    inside = ex.kind != EXT_BOUNDARY
    # one located extremum per reference extremum (the rk4 ones also include z's minimum right
    # after a release, which the reference puts at the release itself when z starts at 0)
    assert inside.sum() >= len(_interior(ref))
    assert _max_rel_error(p, ref, r) < VALUE_RTOL
    # the extremal variable is extremal: its rate vanishes there (inertial field, Hermite accuracy)
    f = numeric_rhs(p, inertia=True)
    for t, y, var in zip(ex.t[inside], ex.y[inside], ex.var[inside]):
        assert abs(f(y)[var]) < 1e-3 * np.max(np.abs(f(y))) + 1e-9, (t, var)


def test_boundary_rows_are_the_start_the_transitions_the_drive_changes_and_the_end():
    drive = Drive(segments=((0.0, DRY.V), (2.5, 2 * DRY.V)))
    r = simulate(DRY, 5.0, method="rk4", drive=drive)
    ex = r.extrema
    b = ex.t[ex.kind == EXT_BOUNDARY]
    expected = np.sort(np.array([0.0, 2.5, 5.0] + [t for t, _ in r.transitions]))
    assert b == pytest.approx(expected, abs=1e-12)
    assert np.all(ex.var[ex.kind == EXT_BOUNDARY] == -1)
    # at a transition the boundary state is the event's state (v = 0 at a stick and at a slip)
    for t, _kind in r.transitions:
        assert ex.y[np.argmin(np.abs(ex.t - t) + (ex.kind != EXT_BOUNDARY))][1] == 0.0


def test_extremum_values_converge_at_order_four(osc_ref):
    y0 = fixed_point_state(OSC, -1e-7)
    d = default_rk4_step(OSC, OSC_T, inertia=True)
    dts = [f * d for f in CONV_FACTORS]     # simulate refuses a step outside the RK4 stability region
    errs = [_max_rel_error(OSC, osc_ref, simulate(OSC, OSC_T, y0=y0, method="rk4", dt=dt)) for dt in dts]
    assert min(errs) > 10 * REF_FLOOR, errs
    slope = np.polyfit(np.log(dts), np.log(errs), 1)[0]
    assert abs(slope - ORDER) < ORDER_TOL, (slope, errs)


def test_a_grazing_contact_is_a_stick_event_at_a_step_several_times_the_default():
    y0 = fixed_point_state(GRAZE, dz=-1e-6)
    ref = reference_run(GRAZE, GRAZE_T, y0).transitions
    assert [k for _, k in ref] == ["stick", "slip"]
    dt = 4.0 * default_rk4_step(GRAZE, GRAZE_T, inertia=True)    # inside the stability region, or refused
    r = simulate(GRAZE, GRAZE_T, y0=y0, method="rk4", dt=dt)
    assert [k for _, k in r.transitions] == ["stick", "slip"]
    # the stick carries the RK4 error of the step (O(dt^4) on v: here ~1e-6 s on the times)
    assert np.array([t for t, _ in r.transitions]) == pytest.approx([t for t, _ in ref], abs=5e-6)


def test_the_extremum_of_z_in_a_stuck_phase_is_located_exactly():
    """With A != 0, z relaxes towards A k s while stuck: from above it passes a minimum."""
    p = DRY.replace(A=0.5)
    z0 = 0.5 * p.z_m
    f = numeric_rhs(p, inertia=True)

    def stuck(t, y):
        return [p.V, f([y[0], 0.0, y[1]])[2]]

    def turn(t, y):
        return stuck(t, y)[1]
    turn.terminal = True
    sol = solve_ivp(stuck, (0.0, 5.0), [0.0, z0], method="DOP853", rtol=1e-12, atol=1e-20, events=turn)
    t_min, z_min = float(sol.t_events[0][0]), float(sol.y_events[0][0][1])
    r = simulate(p, 2.0 * t_min, y0=(0.0, 0.0, z0), method="rk4")
    assert r.transitions == [] or r.transitions[0][0] > t_min
    ex = r.extrema
    sel = (ex.var == VAR_Z) & (ex.kind == EXT_MIN)
    assert sel.sum() == 1
    assert ex.t[sel][0] == pytest.approx(t_min, rel=1e-9)
    assert ex.y[sel][0, VAR_Z] == pytest.approx(z_min, rel=1e-9)
    assert ex.y[sel][0, VAR_V] == 0.0


def test_quasistatic_v_extrema_bound_the_samples_and_converge():
    """Quasi-static runs: v = v_qs(s, z) along the Hermite s and z; its extrema bound the step samples near them."""
    p = DRY.replace(m=0.0, k=800.0)
    y0 = fixed_point_state(p, -1e-7)
    runs = [simulate(p, 2.0, y0=y0, method="rk4", inertia=False, dt=dt) for dt in (None, 4e-4)]
    r, coarse = runs[1], runs[0]
    assert r.transitions == []
    ex = r.extrema
    dt = r.stats["dt"]
    for kind, sign in ((EXT_MAX, 1.0), (EXT_MIN, -1.0)):
        sel = (ex.var == VAR_V) & (ex.kind == kind)
        assert sel.sum() >= 2
        for t, y in zip(ex.t[sel], ex.y[sel]):
            near = np.abs(r.t - t) < 3 * dt
            assert sign * y[VAR_V] >= np.max(sign * r.v[near])
        # the same extrema at the default step, within the RK4 error
        sel_c = (coarse.extrema.var == VAR_V) & (coarse.extrema.kind == kind)
        assert coarse.extrema.y[sel_c][:, VAR_V] == pytest.approx(ex.y[sel][:, VAR_V], abs=1e-8 * p.V)
    assert np.all(ex.var[ex.kind != EXT_BOUNDARY] >= VAR_S)
