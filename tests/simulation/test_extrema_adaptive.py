"""Located extrema of the adaptive methods (contract item 6) against the independent hybrid reference.

Two runs: dry stick-slip from rest (three slips in 6 s) and a small inertial
oscillation (dry at V = 5e-2 m/s from the fixed point with dz = -1e-7 m, 2 s).
Every extremum of the reference (:func:`_hybrid_reference.reference_run`,
solve_ivp DOP853 at rtol 1e-12, extrema as events) must have an entry of the
same variable and kind (or a phase-boundary row, where the reference's
extremum is a transition state) nearby, with its value within

``C * (E_var + atol_var + rtol |ref|)``,

``E_var`` being the error of the method's own continuous solution (its dense
output, sampled at 201 times of the same run, against the reference).  An
extremum is located on that continuous solution, so it cannot be more accurate
than it, and at the located time the value is first-order insensitive to the
time error; ``C = 2`` covers the sup of the interpolation error between the
samples.  In the stick-slip run E_var is left out: samples next to a
transition compare states across an event-time shift; every slip starts from
a located transition state, so its extrema carry about one slip's error
(``C = 4`` tolerances, for BDF too).

The explicit Runge-Kutta methods (RK45, DOP853) record the state of one step
of the method to the located time, not the dense output's, so in the
oscillation their bound has no ``E_var``: ``C_RK[method] * (atol_var + rtol
|ref|)``.  The state there is as accurate as the step ends (about one
tolerance); what is left is the time located on the dense output's rates:
an error dt costs ``|x''| dt^2 / 2``, and at the shallow extrema of z (an
oscillation of 1e-7 m against the scale z_m of atol_z) DOP853's dense rate
puts t* off by up to half a step (8e-4 s), which the measured maxima show.

The entries must not depend on the output times, and there must be a boundary
row at t = 0, at every transition and at the end.
"""
from __future__ import annotations

import functools

import numpy as np
import pytest
from _hybrid_reference import reference_run

from granfric import preset, simulate
from granfric.simulation.codes import EXT_BOUNDARY, EXT_MAX, EXT_MIN
from granfric.simulation.methods import AUTO, METHODS
from granfric.simulation.state import fixed_point_state

#: the adaptive methods of the table: every entry that follows tolerances (rk4 does not; auto is a rule)
ADAPTIVE = [name for name, entry in METHODS.items() if name != AUTO and entry.adaptive]
#: the reference's kinds as codes
KINDS = {"min": EXT_MIN, "max": EXT_MAX}
#: the runs: name -> (params, duration (s), initial state or None for the fixed point offset by DZ_OSC)
CASES = {"stick-slip": (preset("dry"), 6.0, np.zeros(3)),
         "oscillation": (preset("dry").replace(V=5e-2), 2.0, None)}
DZ_OSC = -1e-7
#: output samples used to measure the error of the continuous solution
N_OUT = 201
#: value tolerance factors (module docstring)
C_DENSE, C_SLIP = 2.0, 4.0
#: oscillation, explicit Runge-Kutta methods: tolerances of the recorded one-step state (module docstring);
#: measured maxima 2.0 (rk45) and 7.9 (dop853, z: the time error), with the dense-output state 2.2 and 32
C_RK = {"rk45": 8.0, "dop853": 30.0}
#: a matched entry lies within this fraction of the spacing of the reference's extrema of its variable
T_MATCH_FRAC = 0.25


@functools.cache
def _case(name: str):
    """Parameters, duration, initial state and the reference run of case ``name``."""
    p, t_end, y0 = CASES[name]
    y0 = fixed_point_state(p, DZ_OSC) if y0 is None else y0
    return p, t_end, y0, reference_run(p, t_end, y0)


@functools.cache
def _runs(method: str, name: str):
    """The run of ``method`` on case ``name`` with every step as output, and with ``N_OUT`` samples."""
    p, t_end, y0, _ = _case(name)
    return simulate(p, t_end, y0=y0, method=method), simulate(p, t_end, y0=y0, method=method, n_out=N_OUT)


def _dense_error(name: str, sampled) -> np.ndarray:
    """Largest error of the samples of ``sampled`` per ``(s, v, z)`` (SI; 0 for the stick-slip run)."""
    if name == "stick-slip":
        return np.zeros(3)
    ref = _case(name)[3]
    y = np.c_[sampled.s, sampled.v, sampled.z]
    y_ref = np.array([ref.state(t) for t in sampled.t])
    return np.max(np.abs(y - y_ref), axis=0)


@pytest.mark.parametrize("name", list(CASES))
@pytest.mark.parametrize("method", ADAPTIVE)
def test_every_reference_extremum_is_located(method, name):
    ref = _case(name)[3]
    r, sampled = _runs(method, name)
    rtol, atol = r.stats["rtol"], np.array(r.stats["atol"])
    err = _dense_error(name, sampled)
    c = C_SLIP if name == "stick-slip" else C_DENSE
    ex = r.extrema
    assert len(ref.extrema) > 0
    for t, var, kind, val in ref.extrema:
        t_same = np.array(sorted(tt for tt, vv, _k, _v in ref.extrema if vv == var))
        spacing = float(np.min(np.diff(t_same))) if t_same.size > 1 else ref.t_end
        cand = np.nonzero(((ex.var == var) & (ex.kind == KINDS[kind])) | (ex.kind == EXT_BOUNDARY))[0]
        assert cand.size, (method, name, t, var, kind)
        i = cand[np.argmin(np.abs(ex.t[cand] - t))]
        assert abs(ex.t[i] - t) <= T_MATCH_FRAC * spacing, (method, name, t, var, kind, ex.t[i])
        tol = c * (err[var] + atol[var] + rtol * abs(val))
        if name == "oscillation" and method in C_RK:
            tol = C_RK[method] * (atol[var] + rtol * abs(val))
        assert abs(ex.y[i, var] - val) <= tol, (method, name, t, var, kind, ex.y[i, var] - val, tol)


@pytest.mark.parametrize("name", list(CASES))
@pytest.mark.parametrize("method", ADAPTIVE)
def test_extrema_do_not_depend_on_the_output_times(method, name):
    r, sampled = _runs(method, name)
    a, b = r.extrema, sampled.extrema
    assert len(a) > 0
    for field in ("t", "y", "var", "kind"):
        assert np.array_equal(getattr(a, field), getattr(b, field)), field


@pytest.mark.parametrize("name", list(CASES))
@pytest.mark.parametrize("method", ADAPTIVE)
def test_boundary_rows_at_start_transitions_and_end(method, name):
    _, t_end, y0, _ = _case(name)
    r, _ = _runs(method, name)
    ex = r.extrema
    bnd = ex.kind == EXT_BOUNDARY
    assert np.all(ex.var[bnd] == -1) and np.all(ex.var[~bnd] >= 0)
    assert np.all(np.diff(ex.t) >= 0.0)
    assert ex.t[0] == 0.0 and bnd[0]
    assert np.array_equal(ex.y[0], np.asarray(y0, dtype=float))
    assert ex.t[-1] == t_end and bnd[-1]
    for t, kind in r.transitions:
        rows = np.nonzero(bnd & (ex.t == t))[0]
        assert rows.size, (kind, t)
        if kind == "stick":
            assert np.all(ex.y[rows, 1] == 0.0)


def test_the_extrema_of_a_long_step_at_steady_sliding_carry_the_solution():
    """rate-state-ageing at twice k* (k = 1000 N/m, V = 1e-7 m/s) settles onto steady sliding, where radau5 takes
    steps of thousands of seconds and the rate of v is round-off: the cubic interpolant of v over such a step
    strays 5e-12 m/s from V.  Every located extremum's v is within 1e-18 m/s of V, as the samples of the same
    run with steps of at most 50 s are (independent route: no step longer than 50 s, no cubic over 6300 s)."""
    from granfric.model.catalog import load_model
    from granfric.simulation.batch import fixed_point_start

    p = load_model("rate-state-ageing").values("lab", k=1000.0, V=1e-7)
    y0 = fixed_point_start(p, -0.025)
    t_end = 25957.0
    fine = simulate(p, t_end, y0=y0, method="radau5", rtol=1e-8, max_step=50.0)
    late = fine.t >= 0.5 * t_end
    assert np.max(np.abs(fine.v[late] - 1e-7)) < 1e-19
    run = simulate(p, t_end, y0=y0, method="radau5", rtol=1e-8)
    assert np.max(np.diff(run.t)) > 5000.0                   # the long steps of the case
    ext = run.extrema
    keep = ext.t >= 0.5 * t_end
    assert keep.sum() >= 1
    assert np.max(np.abs(ext.y[keep, 1] - 1e-7)) < 1e-18, ext.y[keep, 1] - 1e-7
