"""Grazing contacts: a dip of v below 0 between two step ends is a stick event, for every adaptive method.

The runs: dry, V = 1e-2 m/s, from the fixed point with dz = -1e-6 m; the
oscillation grows until, near t = 9.94 s, a minimum of v falls just below 0
(k = 146.8833 N/m: by about 4e-8 m/s; k = 146.8824 N/m: by about 4e-7 m/s)
inside one step whose both ends have v > 0.  The expected transitions come from
the independent reference :func:`_hybrid_reference.reference_run` (solve_ivp
DOP853 at rtol 1e-12 on the sympy field, grazing minima located as events).

Tolerances.  A stick at a grazing contact is ill-conditioned: an error dv in v
near the dip moves the crossing v = 0 by dv / a, with a = |dv/dt| at the
crossing (a small number at a shallow dip), and a dip shallower than the
method's error in v cannot be decided at all.  So each method's error in v is
measured on the same run, at the last minimum of v before the dip
(``e_v = |v_min - v_min_ref|``, one period earlier), and

- the reference's stick and slip are required when the dip depth d exceeds
  ``DECIDE * (e_v + atol_v)`` (``DECIDE = 2``: the error may grow by another
  period's worth before the dip, and the decision needs the dip beyond it);
- the stick and slip times must agree to ``TIME_C * (e_v + atol_v) / a``
  (``TIME_C = 4``: first-order propagation dv / a; the factor covers the
  second-order term of the parabolic dip and the growth of e_v over one period).

For a method accurate to its tolerance (e_v about atol_v) this is about
``rtol * t``: 1e-7 s here.  scipy's BDF is not accurate to its tolerance on
this long oscillation (e_v is about 1e3 atol_v at rtol = 1e-8), so the dips
are not decidable for it and only the invariants are required.
"""
from __future__ import annotations

import functools

import numpy as np
import pytest
from _hybrid_reference import reference_run
from scipy.integrate import solve_ivp

from granfric import preset, simulate
from granfric.model import equations as eq
from granfric.simulation.codes import EXT_MIN, VAR_V
from granfric.simulation.methods import AUTO, METHODS
from granfric.simulation.state import fixed_point_state

#: the adaptive methods of the table: every entry that follows tolerances (rk4 does not; auto is a rule)
#: scipy's implicit methods step from Python through the long grazing run: the slow tier
SLOW_METHODS = ("radau", "bdf")
ADAPTIVE = [pytest.param(name, marks=pytest.mark.slow) if name in SLOW_METHODS else name
            for name, entry in METHODS.items() if name != AUTO and entry.adaptive]
#: the two grazing runs: stiffness k (N/m), drive velocity (m/s), initial offset of z (m), duration (s)
K_GRAZE = (146.8833, 146.8824)
V_DRIVE, DZ0, T_END = 1e-2, -1e-6, 10.0
#: a required decision needs the dip deeper than this multiple of the method's error in v (module docstring)
DECIDE = 2.0
#: event times agree to this multiple of the propagated error (e_v + atol_v) / a (module docstring)
TIME_C = 4.0
#: the free continuation past the reference stick that holds the dip's minimum (s; the period is 0.058 s)
DIP_WINDOW = 0.01
#: a stick located by brentq to ~1e-15 relative in time leaves |v| <= a * 1e-14 s: far below this fraction of atol_v
RESIDUAL_FRAC = 1e-3


@functools.cache
def _case(k: float):
    """Parameters, initial state and the reference run of the grazing case with stiffness ``k``."""
    p = preset("dry").replace(V=V_DRIVE, k=k)
    y0 = fixed_point_state(p, dz=DZ0)
    return p, y0, reference_run(p, T_END, y0)


@functools.cache
def _run(method: str, k: float):
    """The run of ``method`` on the grazing case ``k`` (default tolerances)."""
    p, y0, _ = _case(k)
    return simulate(p, T_END, y0=y0, method=method)


@functools.cache
def _dip(k: float) -> tuple[float, float]:
    """``(d, a)``: depth of the free dip of v below 0 past the reference stick, and ``|dv/dt|`` at the stick."""
    p, _, ref = _case(k)
    t_stick = next(t for t, kind in ref.transitions if kind == "stick")
    y_stick = ref.state(t_stick)
    f = eq.numeric_rhs(p, inertia=True)

    def turn(t, y):
        return f(y)[1]
    turn.terminal, turn.direction = True, 1
    sol = solve_ivp(lambda t, y: f(y), (t_stick, t_stick + DIP_WINDOW), y_stick, method="DOP853", rtol=1e-12,
                    atol=1e-12 * np.array([1e-4, p.V, p.z_m]), events=[turn])
    return -float(sol.y_events[0][0][1]), abs(float(f(y_stick)[1]))


def _v_error(method: str, k: float) -> float:
    """The method's error in v at the last minimum of v before the reference stick (m/s)."""
    _, _, ref = _case(k)
    t_stick = next(t for t, kind in ref.transitions if kind == "stick")
    t_ref, v_ref = max((t, val) for t, var, kind, val in ref.extrema if var == VAR_V and kind == "min" and t < t_stick)
    ex = _run(method, k).extrema
    mins = (ex.var == VAR_V) & (ex.kind == EXT_MIN)
    i = int(np.argmin(np.abs(ex.t[mins] - t_ref)))
    return abs(float(ex.y[mins][i, VAR_V]) - v_ref)


@pytest.mark.parametrize("k", K_GRAZE)
@pytest.mark.parametrize("method", ADAPTIVE)
def test_grazing_stick_and_slip_agree_with_the_reference(method, k):
    _, _, ref = _case(k)
    r = _run(method, k)
    d, a = _dip(k)
    atol_v = r.stats["atol"][VAR_V]
    e_v = _v_error(method, k)
    if d > DECIDE * (e_v + atol_v):
        assert [kind for _, kind in r.transitions] == [kind for _, kind in ref.transitions]
    tol_t = TIME_C * (e_v + atol_v) / a
    for (t, kind), (t_ref, kind_ref) in zip(r.transitions, ref.transitions):
        assert kind == kind_ref
        assert abs(t - t_ref) <= tol_t, (method, k, kind, t - t_ref, tol_t)


@pytest.mark.parametrize("k", K_GRAZE)
@pytest.mark.parametrize("method", ADAPTIVE)
def test_grazing_run_keeps_v_non_negative_and_locates_its_events(method, k):
    r = _run(method, k)
    atol_v = r.stats["atol"][VAR_V]
    assert np.all(r.v[~r.stuck] >= 0.0)
    assert np.all(r.extrema.y[:, VAR_V] >= 0.0)
    assert r.stats["event_residual_v_max"] <= RESIDUAL_FRAC * atol_v
    for t, kind in r.transitions:
        hits = r.extrema.t[(r.extrema.var == -1)] == t
        assert hits.any(), (kind, t)
