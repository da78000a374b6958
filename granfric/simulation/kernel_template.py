"""The numerical method of the compiled kernels, for any model: hybrid stick-slip RK4.

This is the model-independent half of a kernel module.  :mod:`granfric.simulation.codegen`
writes a module made of this source followed by the *model section* it
generates from the model's sympy expressions; the names used here and defined
there are

``pack``, ``coef``
    the packed coefficient vector of a :class:`~granfric.Params` and its tuple form;
``rhs(par, qs, coupled, V, s, v, z)``, ``v_qs(par, s, z)``
    the sliding field (Eq. 1 with the model's F and G) and the quasi-static velocity;
``g_static(par, s, z)``, ``stuck_dg(par, coupled, V, s, z)``
    the release function ``g = k s - F(z, 0)`` and its rate in the stuck phase;
``stuck_rate(par, coupled)``, ``stuck_state_e(par, coupled, V, s0, z0, tau, e)``, ``stuck_g_coeffs(...)``
    the closed-form stuck phase: ``z(tau) = P0 + P1 tau + (z0 - P0) e`` with
    ``e = exp(c tau)``, ``g(tau) = g_alpha + g_beta tau + g_gamma e``;
``drive_velocity(par)``, ``spring_force(par, s)``
    the packed drive velocity and the spring force ``k s``.

This file is therefore never imported as it is (the linter is told the model
names are defined elsewhere).  Everything is SI.

Phases
------
SLIDE
    State (s, v, z) with s = V t - x.  Quasi-static (``qs``): (s, z) are
    integrated, v is the force balance ``k s = F(z, v)`` solved for v.
    Classical RK4 with fixed step.
STUCK
    v = 0, ds/dt = V, dz/dt = G(s, 0, z), solved in closed form (exact, no
    discretisation error), so the release time (``g`` crossing 0 upwards) is
    the root of an explicit scalar function; ``g`` has at most one extremum,
    so the first crossing is bracketed exactly (no missed release).
HOLD
    The drive is stopped and the plate held (fig:frelax): s and v fixed, z
    relaxes in closed form.

Events inside a step
--------------------
Stick: after an RK4 step of size h whose end has v <= 0, the event time tau in
(0, h] is found by Illinois regula falsi on ``v(RK4(y0, tau))`` (each trial is
one RK4 sub-step from the start of the step, so the located state carries the
RK4 truncation error only), to ``|v| <= vtol`` or until the bracket
collapses; the residual v is returned, then v is set to exactly 0.
Tie rules (deterministic, no chattering): at v = 0 the slider sticks iff the
acceleration ``g / m`` is negative (quasi-static: iff ``dg/dt`` in the stuck
dynamics is <= 0); otherwise it keeps sliding from v = 0.  The release point is
taken on the ``g > 0`` side of the located root, so the released slider starts
with a non-negative acceleration and v grows.

Grazing: a sliding step whose ends have v > 0 but whose continuous solution
(below) has a minimum of v at or below 0 inside holds a stick event: the first
v = 0 before that minimum is located as above (on [0, tau_min]), then the tie
rule applies.

Extrema (contract item 6)
-------------------------
The continuous solution of a sliding RK4 step of length h is the cubic
Hermite interpolant of each component through the values and rates at its
ends (the rate at the end is the next step's first stage, so it costs no
extra evaluation).  A component whose rate has opposite signs at the ends (or
is exactly 0 at the end only) has one extremum inside: the root of the interpolant's rate (a quadratic), the
state there from the interpolants of all three components.  Quasi-static: s
and z are interpolated, v = v_qs(s, z) along them; its extremum is where
``v_qs_rate`` of the interpolated (s, z) and rates vanishes (bisection).
Stuck and held phases: the closed form; dz/dt changes sign at most once
(with A != 0), located exactly.  The state at every phase boundary (t = 0,
each event, each drive change, the end) is recorded as a boundary row.
:func:`run_traj` returns all rows; :func:`_one_point` counts them in its window.
"""
# ruff: noqa: F821
from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from granfric.model.params import ParameterError  # noqa: F401 - raised by the generated pack
from granfric.simulation.codes import (
    EV_HOLD,
    EV_SLIP,
    EV_STICK,
    EVENTS_PER_STEP,
    EXT_BOUNDARY,
    EXT_MAX,
    EXT_MIN,
    HOLD,
    SLIDE,
    ST_CHATTER,
    ST_EVBUF,
    ST_MAXSTEPS,
    ST_NONFINITE,
    ST_OK,
    STUCK,
    VAR_V,
    VAR_Z,
)

#: status codes under the kernels' names
OK, ERR_NONFINITE, ERR_MAXSTEPS, ERR_EVBUF, ERR_CHATTER = ST_OK, ST_NONFINITE, ST_MAXSTEPS, ST_EVBUF, ST_CHATTER
#: most events inside one step before declaring chattering
_EVLOC = EVENTS_PER_STEP
#: relative width below which a bracket counts as collapsed (4 ulp)
BRACKET_RTOL = 4e-16
#: most iterations of a regula falsi
MAX_ITER = 200
#: a remainder of a step below this fraction of the step is dropped
REM_RTOL = 1e-13
#: a boundary closer than this fraction of dt to the next step ends that step
BOUNDARY_RTOL = 1e-9
#: halvings of a bisection locating an extremum inside a step (to the last bit of tau / h)
EXT_ITER = 60
#: columns of an extremum row: time, state (s, v, z), variable (VAR_*, -1 at a boundary), kind (EXT_*)
X_T, X_S, X_V, X_Z, X_VAR, X_KIND = range(6)
N_XCOLS = 6
#: rows of the extremum buffer of one step: per piece (at most _EVLOC + 1) three extrema and an event state
_XLOC = 4 * (_EVLOC + 1)
#: accumulators of a batch point's window (:func:`_one_point`): extremes of s, z, v over the window,
#: v ranges of the early and late half, at rest late, tallies (count, first, last) of slips, sticks and
#: upward crossings of v through V, time stuck
(A_SMIN, A_SMAX, A_ZMIN, A_ZMAX, A_VMAX, A_VMIN1, A_VMAX1, A_VMIN2, A_VMAX2, A_REST, A_SLIPS, A_STICKS, A_UPS,
 A_TSTUCK) = (0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 13, 16, 19)
N_ACC = 20
#: columns of a batch point's result row (see :func:`_one_point`)
(R_REST, R_PERIOD_SLIP, R_PERIOD_UP, R_FMIN, R_FMAX, R_VMAX, R_NSLIPS, R_STICKFRAC, R_ZMIN, R_ZMAX, R_STATUS,
 R_NSTEPS, R_T, R_AMP_EARLY, R_AMP_LATE) = range(15)
N_SUMMARY = 15
#: kinds of a step without an event (:func:`quiet_step`)
QUIET_SLIDE, QUIET_STUCK = 1, 2


@njit(cache=True, inline="always", error_model="numpy")
def stuck_state(par, coupled, V, s0, z0, tau):
    """Exact state (s, z) of the stuck phase after a time tau (:func:`stuck_state_e` with e = exp(c tau))."""
    return stuck_state_e(par, coupled, V, s0, z0, tau, math.exp(stuck_rate(par, coupled) * tau))


@njit(cache=True, inline="always", error_model="numpy")
def _stuck_convex(par, coupled, V, s, z):
    """g = k s - F(z, 0) is convex along the stuck trajectory from (s, z): g'' = g_gamma c^2 e^{c tau} >= 0."""
    return stuck_g_coeffs(par, coupled, V, s, z)[2] >= 0.0


@njit(cache=True, error_model="numpy")
def _stuck_extremum(par, coupled, V, s0, z0):
    """The tau > 0 where g' = g_beta + g_gamma c e^{c tau} vanishes along the stuck trajectory, or -1 if none."""
    _, g_beta, g_gamma = stuck_g_coeffs(par, coupled, V, s0, z0)
    c = stuck_rate(par, coupled)
    d = g_gamma * c
    if d == 0.0:
        return -1.0
    q = -g_beta / d
    if not q > 0.0:
        return -1.0
    tau = math.log(q) / c
    return tau if tau > 0.0 else -1.0


@njit(cache=True, error_model="numpy")
def _release_bracket(par, coupled, V, s0, z0, T):
    """A bracket [a, b] of the first release in (0, T]: (a, g(a), b, g(b)) with g(a) <= 0 < g(b), or b = -1.

    g has at most one extremum (:func:`_stuck_extremum`): the candidate brackets
    [0, tau_ext] and [tau_ext, T] are checked in order.
    """
    a = 0.0
    ga = g_static(par, s0, z0)
    b = -1.0
    gb = 0.0
    text = _stuck_extremum(par, coupled, V, s0, z0)
    if text > 0.0 and text < T:
        se, ze = stuck_state(par, coupled, V, s0, z0, text)
        ge = g_static(par, se, ze)
        if ge > 0.0 and ga <= 0.0:
            b = text
            gb = ge
        else:
            a = text
            ga = ge
    if b < 0.0:
        sT, zT = stuck_state(par, coupled, V, s0, z0, T)
        gT = g_static(par, sT, zT)
        if gT > 0.0 and ga <= 0.0:
            b = T
            gb = gT
    return a, ga, b, gb


@njit(cache=True, error_model="numpy")
def release_time(par, coupled, V, s0, z0, T):
    """First tau in (0, T] where g(tau) = k s - F(z, 0) becomes > 0; -1 if none.

    Illinois regula falsi on the bracket of :func:`_release_bracket`, each trial
    evaluated on the exact stuck trajectory.  The returned tau is on the g > 0
    side of the root (|bracket| <= 4 ulp(T)).
    """
    a, ga, b, gb = _release_bracket(par, coupled, V, s0, z0, T)
    if b < 0.0:
        return -1.0
    if ga > 0.0:
        return a
    side = 0
    for _ in range(MAX_ITER):
        if b - a <= BRACKET_RTOL * (abs(b) + T):
            break
        c = b - gb * (b - a) / (gb - ga)
        if not (c > a and c < b):
            c = 0.5 * (a + b)
        sc, zc = stuck_state(par, coupled, V, s0, z0, c)
        gc = g_static(par, sc, zc)
        if gc == 0.0:
            return c
        if gc > 0.0:
            b = c
            gb = gc
            if side == 1:
                ga *= 0.5
            side = 1
        else:
            a = c
            ga = gc
            if side == -1:
                gb *= 0.5
            side = -1
    return b


@njit(cache=True, inline="always", error_model="numpy")
def rk4_step_k(par, qs, coupled, V, s, v, z, h, k1):
    """One classical RK4 step of the sliding field from its rate ``k1`` at the start; returns (s, v, z).

    The rate at the end of a step is the next step's ``k1`` (the drivers keep it), so a step
    evaluates the field three times here.  Quasi-static: the v entries of the rates are not used.
    """
    a1, b1, c1 = k1
    a2, b2, c2 = rhs(par, qs, coupled, V, s + 0.5 * h * a1, v + 0.5 * h * b1, z + 0.5 * h * c1)
    a3, b3, c3 = rhs(par, qs, coupled, V, s + 0.5 * h * a2, v + 0.5 * h * b2, z + 0.5 * h * c2)
    a4, b4, c4 = rhs(par, qs, coupled, V, s + h * a3, v + h * b3, z + h * c3)
    s1 = s + h / 6.0 * (a1 + 2.0 * a2 + 2.0 * a3 + a4)
    z1 = z + h / 6.0 * (c1 + 2.0 * c2 + 2.0 * c3 + c4)
    if qs:
        v1 = v_qs(par, s1, z1)
    else:
        v1 = v + h / 6.0 * (b1 + 2.0 * b2 + 2.0 * b3 + b4)
    return s1, v1, z1


@njit(cache=True, inline="always", error_model="numpy")
def rk4_step(par, qs, coupled, V, s, v, z, h):
    """One classical RK4 step of the sliding field; returns (s, v, z)."""
    return rk4_step_k(par, qs, coupled, V, s, v, z, h, rhs(par, qs, coupled, V, s, v, z))


@njit(cache=True, inline="always", error_model="numpy")
def rk4_spec(par, qs, coupled, V, s, v, z, h):
    """:func:`rk4_step` with the flags turned into compile-time constants.

    Dispatching on literal flags lets LLVM drop the terms of the disabled
    effects (e.g. the quasi-static division) from the inlined field: the
    field evaluated contains only the enabled terms.
    """
    if qs:
        if coupled:
            return rk4_step(par, True, True, V, s, v, z, h)
        return rk4_step(par, True, False, V, s, v, z, h)
    if coupled:
        return rk4_step(par, False, True, V, s, v, z, h)
    return rk4_step(par, False, False, V, s, v, z, h)


@njit(cache=True, inline="always", error_model="numpy")
def rk4_spec_k(par, qs, coupled, V, s, v, z, h, k1):
    """:func:`rk4_step_k` with the flags turned into compile-time constants (see :func:`rk4_spec`)."""
    if qs:
        if coupled:
            return rk4_step_k(par, True, True, V, s, v, z, h, k1)
        return rk4_step_k(par, True, False, V, s, v, z, h, k1)
    if coupled:
        return rk4_step_k(par, False, True, V, s, v, z, h, k1)
    return rk4_step_k(par, False, False, V, s, v, z, h, k1)


@njit(cache=True, inline="always", error_model="numpy")
def rates(par, qs, coupled, V, s, v, z):
    """Rates (ds/dt, dv/dt, dz/dt) of the sliding solution at (s, v, z).

    Quasi-static: dv/dt is the rate of ``v_qs(s, z)`` along the motion of (s, z)
    (:func:`v_qs_rate`); :func:`rk4_step_k` ignores it.
    """
    a, b, c = rhs(par, qs, coupled, V, s, v, z)
    if qs:
        b = v_qs_rate(par, s, z, a, c)
    return a, b, c


@njit(cache=True, inline="always", error_model="numpy")
def rates_spec(par, qs, coupled, V, s, v, z):
    """:func:`rates` with the flags turned into compile-time constants (see :func:`rk4_spec`)."""
    if qs:
        if coupled:
            return rates(par, True, True, V, s, v, z)
        return rates(par, True, False, V, s, v, z)
    if coupled:
        return rates(par, False, True, V, s, v, z)
    return rates(par, False, False, V, s, v, z)


@njit(cache=True, inline="always", error_model="numpy")
def hermite(y0, y1, f0, f1, h, th):
    """The cubic Hermite interpolant of one component over a step of length h, at tau = th h.

    Values y0, y1 and rates f0, f1 at the ends: the continuous solution of an RK4 step.
    """
    d = y1 - y0
    return y0 + th * (h * f0 + th * (3.0 * d - h * (2.0 * f0 + f1) + th * (h * (f0 + f1) - 2.0 * d)))


@njit(cache=True, inline="always", error_model="numpy")
def hermite_rate(y0, y1, f0, f1, h, th):
    """d/dtau of :func:`hermite` at tau = th h (a quadratic in th, f0 at 0, f1 at 1)."""
    d = (y1 - y0) / h
    return f0 + th * (2.0 * (3.0 * d - 2.0 * f0 - f1) + 3.0 * th * (f0 + f1 - 2.0 * d))


@njit(cache=True, error_model="numpy")
def hermite_extremum(y0, y1, f0, f1, h):
    """The th in (0, 1) where the rate of :func:`hermite` vanishes, for rates f0 f1 < 0 at the ends.

    The rate is a quadratic with opposite signs at th = 0 and 1, so exactly one root lies in
    between: the stable quadratic formula, or bisection if rounding puts it outside (0, 1).
    """
    d = (y1 - y0) / h
    c1 = 2.0 * (3.0 * d - 2.0 * f0 - f1)
    c2 = 3.0 * (f0 + f1 - 2.0 * d)
    disc = c1 * c1 - 4.0 * c2 * f0
    if disc >= 0.0:
        q = -0.5 * (c1 + math.copysign(math.sqrt(disc), c1))
        if q != 0.0 and 0.0 < f0 / q < 1.0:
            return f0 / q
        if c2 != 0.0 and 0.0 < q / c2 < 1.0:
            return q / c2
    a, b = 0.0, 1.0
    for _ in range(EXT_ITER):
        c = 0.5 * (a + b)
        if (hermite_rate(y0, y1, f0, f1, h, c) < 0.0) == (f0 < 0.0):
            a = c
        else:
            b = c
    return 0.5 * (a + b)


@njit(cache=True, inline="always", error_model="numpy")
def hermite_state(par, qs, y0, y1, f0, f1, h, th):
    """The state (s, v, z) of the continuous solution of a sliding piece at tau = th h.

    s and z from their Hermite cubics; v from its own (inertial) or ``v_qs(s, z)`` (quasi-static).
    """
    s = hermite(y0[0], y1[0], f0[0], f1[0], h, th)
    z = hermite(y0[2], y1[2], f0[2], f1[2], h, th)
    v = v_qs(par, s, z) if qs else hermite(y0[1], y1[1], f0[1], f1[1], h, th)
    return s, v, z


@njit(cache=True, error_model="numpy")
def qs_v_extremum(par, y0, y1, f0, f1, h):
    """Quasi-static: the th in (0, 1) where dv/dt of ``v_qs`` along the Hermite (s, z) vanishes.

    dv/dt (:func:`v_qs_rate` on the Hermite values and rates of s and z) is f0[1] at th = 0 and
    f1[1] at 1, of opposite signs; bisection to the last bit of th (``EXT_ITER`` halvings).
    """
    a, b = 0.0, 1.0
    for _ in range(EXT_ITER):
        c = 0.5 * (a + b)
        s = hermite(y0[0], y1[0], f0[0], f1[0], h, c)
        z = hermite(y0[2], y1[2], f0[2], f1[2], h, c)
        ds = hermite_rate(y0[0], y1[0], f0[0], f1[0], h, c)
        dz = hermite_rate(y0[2], y1[2], f0[2], f1[2], h, c)
        if (v_qs_rate(par, s, z, ds, dz) < 0.0) == (f0[1] < 0.0):
            a = c
        else:
            b = c
    return 0.5 * (a + b)


@njit(cache=True, inline="always", error_model="numpy")
def _extremum_theta(par, qs, i, y0, y1, f0, f1, h):
    """th in (0, 1) of the extremum of component i inside a piece whose end rates differ in sign."""
    if qs and i == VAR_V:
        return qs_v_extremum(par, y0, y1, f0, f1, h)
    return hermite_extremum(y0[i], y1[i], f0[i], f1[i], h)


@njit(cache=True, inline="always", error_model="numpy")
def _row(xb, n, t, s, v, z, var, kind):
    """Write extremum row ``n`` (time, state, variable, kind) to ``xb``; returns n + 1."""
    xb[n, X_T] = t
    xb[n, X_S] = s
    xb[n, X_V] = v
    xb[n, X_Z] = z
    xb[n, X_VAR] = var
    xb[n, X_KIND] = kind
    return n + 1


@njit(cache=True, error_model="numpy")
def piece_extrema(par, qs, t0, h, y0, f0, y1, f1, xb, n):
    """Rows of the smooth extrema of s, v and z inside a sliding piece [t0, t0 + h]; returns the row count.

    ``y0, y1`` are the states at the ends, ``f0, f1`` their :func:`rates`.  A component whose rate
    turns (:func:`turns`: opposite signs at the ends) has one extremum inside, located on the
    piece's continuous solution (:func:`hermite_extremum`, quasi-static v: :func:`qs_v_extremum`);
    the row holds its time, the state there (:func:`hermite_state`), the variable and
    ``EXT_MIN``/``EXT_MAX``.  Two extrema of
    one component inside one piece (same rate sign at both ends) are not resolved: the step would
    then be longer than half a period of that component's oscillation.
    """
    for i in range(3):
        if turns(f0[i], f1[i]):
            th = _extremum_theta(par, qs, i, y0, y1, f0, f1, h)
            s, v, z = hermite_state(par, qs, y0, y1, f0, f1, h, th)
            n = _row(xb, n, t0 + th * h, s, v, z, i, EXT_MIN if f0[i] < 0.0 else EXT_MAX)
    return n


@njit(cache=True, inline="always", error_model="numpy")
def turns(f0, f1):
    """A rate turns inside a piece: opposite signs at its ends, or nonzero at the start and exactly 0 at the end.

    A rate that is exactly 0 at a step end (it is quantised near a fixed point) would otherwise hide
    the extremum from both steps around it; it is counted in the step that ends there (at th -> 1).
    """
    return f0 * f1 < 0.0 or (f1 == 0.0 and f0 != 0.0)


@njit(cache=True, inline="always", error_model="numpy")
def has_extremum(f0, f1):
    """Some component's rate turns inside a piece (:func:`turns`)."""
    return turns(f0[0], f1[0]) or turns(f0[1], f1[1]) or turns(f0[2], f1[2])


@njit(cache=True, error_model="numpy")
def graze_time(par, qs, y0, y1, f0, f1, h):
    """tau of a minimum of v at or below 0 inside a sliding piece whose ends have v > 0 (a grazing contact), or -1.

    The minimum is that of the continuous solution (:func:`piece_extrema`), where the rate of v
    goes from negative to positive.  A piece starting at v = 0 (after a release, or sliding on
    by the tie rule) has no grazing contact: its v leaves 0 upwards.
    """
    if not (y0[1] > 0.0 and y1[1] > 0.0 and f0[1] < 0.0 and f1[1] > 0.0):
        return -1.0
    th = _extremum_theta(par, qs, VAR_V, y0, y1, f0, f1, h)
    _, v, _ = hermite_state(par, qs, y0, y1, f0, f1, h, th)
    return th * h if v <= 0.0 else -1.0


@njit(cache=True, inline="always", error_model="numpy")
def stuck_z_extremum(par, coupled, V, s0, z0, h, e_h):
    """(tau, kind) of the extremum of z inside a stuck piece of length h (e_h = exp(c h)), or (-1, 0).

    dz/dtau = z_lin + c z_exp exp(c tau) (:func:`stuck_dz_coeffs`) is monotone in tau: it vanishes
    inside iff its signs at 0 and h differ, at tau = log(-z_lin / (c z_exp)) / c.
    """
    z_lin, z_exp = stuck_dz_coeffs(par, coupled, V, s0, z0)
    c = stuck_rate(par, coupled)
    d0 = z_lin + c * z_exp
    if not d0 * (z_lin + c * z_exp * e_h) < 0.0:
        return -1.0, 0
    tau = math.log(-z_lin / (c * z_exp)) / c
    return min(max(tau, 0.0), h), (EXT_MIN if d0 < 0.0 else EXT_MAX)


@njit(cache=True, error_model="numpy")
def stuck_extrema(par, coupled, V, t0, s0, z0, h, e_h, xb, n):
    """The row of the extremum of z inside a stuck piece [t0, t0 + h], if any (:func:`stuck_z_extremum`)."""
    tau, kind = stuck_z_extremum(par, coupled, V, s0, z0, h, e_h)
    if tau >= 0.0:
        s, z = stuck_state(par, coupled, V, s0, z0, tau)
        n = _row(xb, n, t0 + tau, s, 0.0, z, VAR_Z, kind)
    return n


@njit(cache=True, error_model="numpy")
def stick_time(par, qs, coupled, V, s0, v0, z0, h, v1, vtol):
    """Locate v = 0 inside a sliding step (v0 >= 0 at tau=0, v1 <= 0 at tau=h).

    Returns (tau, s, v_residual, z, n_rk4_substeps).  Illinois regula falsi; each trial value
    is the v of one RK4 sub-step of length tau from the start of the step.
    """
    a = 0.0
    fa = v0
    b = h
    fb = v1
    if fa <= 0.0:
        return 0.0, s0, fa, z0, 0
    bs, bv, bz = rk4_spec(par, qs, coupled, V, s0, v0, z0, h)
    best_t = h
    best_s = bs
    best_v = bv
    best_z = bz
    side = 0
    nit = 1
    for _ in range(MAX_ITER):
        c = b - fb * (b - a) / (fb - fa)
        if not (c > a and c < b):
            c = 0.5 * (a + b)
        sc, vc, zc = rk4_spec(par, qs, coupled, V, s0, v0, z0, c)
        nit += 1
        if abs(vc) < abs(best_v):
            best_t = c
            best_s = sc
            best_v = vc
            best_z = zc
        if abs(vc) <= vtol:
            break
        if vc > 0.0:
            a = c
            fa = vc
            if side == 1:
                fb *= 0.5
            side = 1
        else:
            b = c
            fb = vc
            if side == -1:
                fa *= 0.5
            side = -1
        if b - a <= BRACKET_RTOL * (abs(b) + h):
            break
    return best_t, best_s, best_v, best_z, nit


@njit(cache=True, inline="always", error_model="numpy")
def _record(ev_t, ev_k, ev_y, ev_r, n, t, kind, s, v, z, residual):
    """Write event ``n`` (time, kind, state, residual) to the buffers; returns n + 1."""
    ev_t[n] = t
    ev_k[n] = kind
    ev_y[n, 0] = s
    ev_y[n, 1] = v
    ev_y[n, 2] = z
    ev_r[n] = residual
    return n + 1


@njit(cache=True, inline="always", error_model="numpy")
def _finite_status(s, v, z):
    """OK, or ERR_NONFINITE when a state component is not finite."""
    return OK if math.isfinite(s) and math.isfinite(v) and math.isfinite(z) else ERR_NONFINITE


@njit(cache=True, inline="always", error_model="numpy")
def _keeps_sliding(par, qs, coupled, V, s, z, tau):
    """Tie rule at v = 0, reached after sliding for tau: (keeps sliding, v to go on with).

    It keeps sliding iff the acceleration g/m is >= 0 (quasi-static: iff g >= 0 and
    dg/dt > 0 in the stuck dynamics), and only if the step progressed (tau > 0).
    """
    g = g_static(par, s, z)
    if qs:
        stay = stuck_dg(par, coupled, V, s, z) > 0.0 and g >= 0.0
    else:
        stay = g >= 0.0
    v = max(v_qs(par, s, z), 0.0) if stay and qs else 0.0
    return stay and tau != 0.0, v


@njit(cache=True, error_model="numpy")
def _locate_stick(par, qs, coupled, V, s, v, z, rem, v1, tg, vtol):
    """The located v = 0 of a sliding piece from (s, v, z): (tau, s, v_residual, z, n_rk4_substeps).

    ``tg < 0``: the end of the piece has ``v1 <= 0``, :func:`stick_time` on [0, rem].  Else a grazing
    contact, a minimum v <= 0 at tg: the first v = 0 before it, by :func:`stick_time` on [0, tg] when
    the RK4 sub-step to tg has v <= 0; otherwise (the minimum touches 0 within the RK4 error only)
    the sub-step's state at tg, its v the residual.
    """
    if tg < 0.0:
        return stick_time(par, qs, coupled, V, s, v, z, rem, v1, vtol)
    sm, vm, zm = rk4_spec(par, qs, coupled, V, s, v, z, tg)
    if vm <= 0.0:
        tau, se, ve, ze, nit = stick_time(par, qs, coupled, V, s, v, z, tg, vm, vtol)
        return tau, se, ve, ze, nit + 1
    return tg, sm, vm, zm, 1


@njit(cache=True, error_model="numpy")
def _slide_until_stick(par, qs, stick, coupled, V, s, v, z, rem, vtol, t0, xb, nx):
    """Slide for at most rem from t0: (tau, s, v, z, sticks, v_residual, n_rhs_evals, n_rows).

    tau = rem if v stays > 0 on the continuous solution (or stick is off); else the located v = 0
    (:func:`_locate_stick`) of an end with v <= 0 or of a grazing contact (:func:`graze_time`).
    The extrema of the piece slid are written to ``xb`` from row ``nx``.
    """
    y0 = (s, v, z)
    f0 = rates_spec(par, qs, coupled, V, s, v, z)
    s1, v1, z1 = rk4_spec_k(par, qs, coupled, V, s, v, z, rem, f0)
    f1 = rates_spec(par, qs, coupled, V, s1, v1, z1)
    tg = graze_time(par, qs, y0, (s1, v1, z1), f0, f1, rem) if stick and v1 > 0.0 else -1.0
    if (not stick) or (v1 > 0.0 and tg < 0.0):
        return rem, s1, v1, z1, False, 0.0, 5.0, piece_extrema(par, qs, t0, rem, y0, f0, (s1, v1, z1), f1, xb, nx)
    tau, se, ve, ze, nit = _locate_stick(par, qs, coupled, V, s, v, z, rem, v1, tg, vtol)
    if tau > 0.0:
        nx = piece_extrema(par, qs, t0, tau, y0, f0, (se, ve, ze), rates_spec(par, qs, coupled, V, se, ve, ze), xb, nx)
    stay, v0 = _keeps_sliding(par, qs, coupled, V, se, ze, tau)
    return tau, se, v0, ze, not stay, ve, 6.0 + 4.0 * nit, nx


@njit(cache=True, error_model="numpy")
def _stuck_until_release(par, qs, coupled, V, s, v, z, rem, t0, xb, nx):
    """Stay stuck for at most rem from t0: (tau, s, v, z, released, n_rows); the exact release by :func:`release_time`.

    No release when g is convex on the step and g(end) <= 0 (g(start) <= 0 while stuck).  The
    extremum of z in the stuck piece is written to ``xb`` from row ``nx`` (:func:`stuck_extrema`).
    """
    s2, z2 = stuck_state(par, coupled, V, s, z, rem)
    tr = -1.0
    if not (_stuck_convex(par, coupled, V, s, z) and g_static(par, s2, z2) <= 0.0):
        tr = release_time(par, coupled, V, s, z, rem)
    tau = tr if tr >= 0.0 else rem
    nx = stuck_extrema(par, coupled, V, t0, s, z, tau, math.exp(stuck_rate(par, coupled) * tau), xb, nx)
    if tr < 0.0:
        return rem, s2, v, z2, False, nx
    s, z = stuck_state(par, coupled, V, s, z, tr)
    return tr, s, (max(v_qs(par, s, z), 0.0) if qs else 0.0), z, True, nx


@njit(cache=True, error_model="numpy")
def advance_events(par, qs, stick, coupled, V, s, v, z, phase, t, h, vtol, ev_t, ev_k, ev_y, ev_r, xb, nx):
    """Advance the hybrid system from t over a step h that may contain events (at most ``_EVLOC``).

    Events are written to the local buffers ev_*, the extrema of the pieces between them and the
    state at each event (a boundary row) to ``xb`` from row ``nx``.  Returns (phase, n_events,
    status, s, v, z, n_rhs_evals, time_stuck, n_rows).
    """
    rem = h
    nev = 0
    tloc = t
    nrhs = 0.0
    tst = 0.0
    while rem > 0.0:
        if phase == HOLD:  # s, v fixed, z relaxes (the drive is stopped)
            nx = stuck_extrema(par, coupled, 0.0, tloc, s, z, rem, math.exp(stuck_rate(par, coupled) * rem), xb, nx)
            _, z = stuck_state(par, coupled, 0.0, s, z, rem)
            tst += rem
            break
        if phase == SLIDE:
            tau, s, v, z, event, residual, n, nx = _slide_until_stick(par, qs, stick, coupled, V, s, v, z, rem, vtol,
                                                                      tloc, xb, nx)
            nrhs += n
            kind, v_event, after = EV_STICK, 0.0, STUCK
        else:
            tau, s, v, z, event, nx = _stuck_until_release(par, qs, coupled, V, s, v, z, rem, tloc, xb, nx)
            tst += tau
            kind, v_event, after = EV_SLIP, v, SLIDE
            residual = g_static(par, s, z)
        tloc += tau
        rem -= tau
        if rem < REM_RTOL * h:
            rem = 0.0
        if event:
            if nev >= _EVLOC:
                return phase, nev, ERR_CHATTER, s, v, z, nrhs, tst, nx
            nev = _record(ev_t, ev_k, ev_y, ev_r, nev, tloc, kind, s, v_event, z, residual)
            nx = _row(xb, nx, tloc, s, v_event, z, -1, EXT_BOUNDARY)
            phase = after
    return phase, nev, _finite_status(s, v, z), s, v, z, nrhs, tst, nx


@njit(cache=True, inline="always", error_model="numpy")
def quiet_step(par, qs, stick, coupled, V, s, v, z, f0, phase, h, e_h):
    """A step of length h without an event, written out: (quiet, s, v, z, f1).

    ``quiet`` is ``QUIET_SLIDE`` for a sliding step whose v stays > 0 on its continuous solution
    (three field evaluations here and one at its end, ``f1``: the next step's ``f0``),
    ``QUIET_STUCK`` for a stuck step without a release, 0 otherwise (:func:`step_events` takes the
    step).  ``f0`` are the :func:`rates` at (s, v, z) when sliding, ``e_h = exp(c h)``.  No array
    is touched here: the hot loop keeps its state in registers.
    """
    if phase == SLIDE:
        s1, v1, z1 = rk4_spec_k(par, qs, coupled, V, s, v, z, h, f0)
        f1 = rates_spec(par, qs, coupled, V, s1, v1, z1)
        if (not stick) or (v1 > 0.0 and not (v > 0.0 and f0[1] < 0.0 and f1[1] > 0.0 and
                                             graze_time(par, qs, (s, v, z), (s1, v1, z1), f0, f1, h) >= 0.0)):
            return QUIET_SLIDE, s1, v1, z1, f1
        return 0, s, v, z, f0
    if phase == STUCK:
        s1, z1 = stuck_state_e(par, coupled, V, s, z, h, e_h)
        if _stuck_convex(par, coupled, V, s, z) and g_static(par, s1, z1) <= 0.0:
            return QUIET_STUCK, s1, v, z1, f0
    return 0, s, v, z, f0


@njit(cache=True, inline="always", error_model="numpy")
def plain_step(quiet, par, coupled, V, s, v, z, h, e_h, f0, f1):
    """A quiet step with nothing to record: no extremum inside (the common case, no array touched)."""
    if quiet == QUIET_SLIDE:
        return not has_extremum(f0, f1)
    if quiet != QUIET_STUCK:
        return False
    return stuck_z_monotone(coupled) or stuck_z_extremum(par, coupled, V, s, z, h, e_h)[0] < 0.0


@njit(cache=True, error_model="numpy")
def step_events(quiet, par, qs, stick, coupled, V, s, v, z, f0, y1, f1, phase, t, h, e_h, vtol, xl, lt, lk, ly, lr):
    """The rest of a step after :func:`quiet_step`: its extremum rows, or its events (:func:`advance_events`).

    Returns (phase, status, s, v, z, f1, f1_ok, n_rhs_evals, n_events, n_rows, time_stuck): the
    events in ``lt, lk, ly, lr``, the extremum and boundary rows in ``xl``; ``f1_ok`` says ``f1``
    are the rates at the new state (a sliding step without event).
    """
    s1, v1, z1 = y1
    if quiet == QUIET_SLIDE:
        nx = piece_extrema(par, qs, t, h, (s, v, z), f0, y1, f1, xl, 0)
        return phase, _finite_status(s1, v1, z1), s1, v1, z1, f1, True, 4.0, 0, nx, 0.0
    if quiet == QUIET_STUCK:
        nx = stuck_extrema(par, coupled, V, t, s, z, h, e_h, xl, 0)
        return phase, _finite_status(s1, v1, z1), s1, v1, z1, f0, False, 0.0, 0, nx, h
    phase, nl, status, s1, v1, z1, dn, tst, nx = advance_events(par, qs, stick, coupled, V, s, v, z, phase, t, h,
                                                                vtol, lt, lk, ly, lr, xl, 0)
    return phase, status, s1, v1, z1, f0, False, dn, nl, nx, tst


@njit(cache=True, inline="always", error_model="numpy")
def _event_buffers(n):
    """Buffers for n events: times, kinds, states (n, 3), residuals."""
    return np.empty(n), np.empty(n, dtype=np.int64), np.empty((n, 3)), np.empty(n)


@njit(cache=True, inline="always", error_model="numpy")
def _emit(out_t, out_y, out_ph, n, t, s, v, z, phase):
    """Write output sample ``n``; returns n + 1."""
    out_t[n] = t
    out_y[n, 0] = s
    out_y[n, 1] = v
    out_y[n, 2] = z
    out_ph[n] = phase
    return n + 1


@njit(cache=True, inline="always", error_model="numpy")
def _append_events(ev_t, ev_k, ev_y, ev_r, n_ev, lt, lk, ly, lr, nl, status):
    """Append the nl local events to the output buffers: (n_ev, status), ERR_EVBUF when full."""
    for j in range(nl):
        if n_ev >= ev_t.shape[0]:
            return n_ev, ERR_EVBUF
        n_ev = _record(ev_t, ev_k, ev_y, ev_r, n_ev, lt[j], lk[j], ly[j, 0], ly[j, 1], ly[j, 2], lr[j])
    return n_ev, status


@njit(cache=True, inline="always", error_model="numpy")
def _next_boundary(t_end, seg_t, iseg, held, hold_from, t_eval, ie):
    """The next time a step must end at: a drive segment change, the hold, an output time or t_end."""
    tb = t_end
    if iseg + 1 < seg_t.shape[0] and seg_t[iseg + 1] < tb:
        tb = seg_t[iseg + 1]
    if (not held) and hold_from < tb:
        tb = hold_from
    if ie < t_eval.shape[0] and t_eval[ie] < tb:
        tb = t_eval[ie]
    return tb


@njit(cache=True, inline="always", error_model="numpy")
def _initial_output(cap, t_eval, s, v, z, phase):
    """Output buffers for cap samples and the samples at t = 0: one, or one per requested time <= 0.

    Returns (out_t, out_y, out_ph, n_out, index of the next requested time).
    """
    out_t, out_y, out_ph = np.empty(cap), np.empty((cap, 3)), np.empty(cap, dtype=np.int64)
    if t_eval.shape[0] == 0:
        return out_t, out_y, out_ph, _emit(out_t, out_y, out_ph, 0, 0.0, s, v, z, phase), 0
    n = 0
    while n < t_eval.shape[0] and t_eval[n] <= 0.0:
        n = _emit(out_t, out_y, out_ph, n, 0.0, s, v, z, phase)
    return out_t, out_y, out_ph, n, n


@njit(cache=True, error_model="numpy")
def _cross_boundary(t, t_end, seg_t, seg_V, iseg, V, held, hold_from, t_eval, ie, phase, s, v, z,
                    ev_t, ev_k, ev_y, ev_r, n_ev):
    """Switches at a boundary t: the next drive segment, the hold (an EV_HOLD event), a requested output.

    Returns (iseg, V, held, phase, v, n_ev, status, emit, ie, next boundary); status
    ERR_EVBUF if the event buffer is full.
    """
    if iseg + 1 < seg_t.shape[0] and t >= seg_t[iseg + 1]:
        iseg += 1
        V = seg_V[iseg]
    status = OK
    if (not held) and t >= hold_from:
        held, phase, v = True, HOLD, 0.0
        if n_ev >= ev_t.shape[0]:
            status = ERR_EVBUF
        else:
            n_ev = _record(ev_t, ev_k, ev_y, ev_r, n_ev, t, EV_HOLD, s, v, z, 0.0)
    emit = ie < t_eval.shape[0] and t >= t_eval[ie]
    ie += 1 if emit else 0
    return (iseg, V, held, phase, v, n_ev, status, emit, ie,
            _next_boundary(t_end, seg_t, iseg, held, hold_from, t_eval, ie))


@njit(cache=True, inline="always", error_model="numpy")
def _append_rows(xg, n, xl, nl, status):
    """Append the nl rows of ``xl`` to the output rows ``xg``: (n, status), ERR_EVBUF when full."""
    if n + nl > xg.shape[0]:
        return n, ERR_EVBUF
    for j in range(nl):
        xg[n + j] = xl[j]
    return n + nl, status


@njit(cache=True, inline="always", error_model="numpy")
def _append_boundary(xg, n, t, s, v, z, status):
    """Append a boundary row (the state at t) to the output rows ``xg``: (n, status), ERR_EVBUF when full."""
    if n >= xg.shape[0]:
        return n, ERR_EVBUF
    return _row(xg, n, t, s, v, z, -1, EXT_BOUNDARY), status


@njit(cache=True, error_model="numpy")
def run_traj(par_a, qs, stick, coupled, y0, phase0, t_end, dt, seg_t, seg_V, hold_from,
             t_eval, stride, cap_out, cap_ev, max_steps, vtol, cap_x):
    """Integrate one trajectory with fixed-step RK4 and located events and extrema.

    Output: every ``stride``-th step (``t_eval`` empty) or exactly the times ``t_eval``; those, the
    drive segment changes ``seg_t`` and the hold at ``hold_from`` are boundaries, where steps end.
    Returns (out_t, out_y, out_ph, n_out, ev_t, ev_k, ev_y, ev_r, n_ev, stats[n_steps, n_rhs], status,
    t_last, state_last, x_rows, n_x); on a non-finite state, the start of the failing step (last
    finite state).  ``x_rows[:n_x]`` are the extremum rows (columns ``X_T .. X_KIND``: time, s, v, z,
    variable, kind; see :func:`piece_extrema`, :func:`stuck_extrema`) and the boundary rows (t = 0,
    each event, each drive change, the end), in the order found (not sorted by time within a step);
    status ERR_EVBUF when the events or the rows fill their buffers (``cap_ev``, ``cap_x``).
    """
    par = coef(par_a)
    rate, s, v, z, phase, t = stuck_rate(par, coupled), y0[0], y0[1], y0[2], phase0, 0.0
    e_dt = math.exp(rate * dt)
    out_t, out_y, out_ph, n_out, ie = _initial_output(cap_out, t_eval, s, v, z, phase)
    (ev_t, ev_k, ev_y, ev_r), (lt, lk, ly, lr) = _event_buffers(cap_ev), _event_buffers(_EVLOC)
    xl, xg = np.empty((_XLOC, N_XCOLS)), np.empty((max(cap_x, 2), N_XCOLS))
    n_x, _ = _append_boundary(xg, 0, 0.0, s, v, z, OK)
    nrhs, n_ev, n_steps, status, iseg, V, held = 0.0, 0, 0, OK, 0, seg_V[0], phase == HOLD
    f0, f_ok = (0.0, 0.0, 0.0), False
    # steps are t_base + i dt from the last boundary t_base, up to the next boundary tb
    t_base, i_base, tb = 0.0, 0, _next_boundary(t_end, seg_t, iseg, held, hold_from, t_eval, ie)
    while t < t_end and n_steps < max_steps:
        tn = t_base + (i_base + 1) * dt
        if tn >= tb - BOUNDARY_RTOL * dt:
            tn = tb
        h = tn - t
        if h > 0.0:
            if phase == SLIDE and not f_ok:
                f0, f_ok, nrhs = rates_spec(par, qs, coupled, V, s, v, z), True, nrhs + 1.0
            e_h = e_dt if h == dt else math.exp(rate * h)
            quiet, s1, v1, z1, f1 = quiet_step(par, qs, stick, coupled, V, s, v, z, f0, phase, h, e_h)
            if plain_step(quiet, par, coupled, V, s, v, z, h, e_h, f0, f1):
                f0, f_ok, dn, status = f1, quiet == QUIET_SLIDE, (4.0 if quiet == QUIET_SLIDE else 0.0), OK
            else:
                phase, status, s1, v1, z1, f0, f_ok, dn, nl, nl_x, _ = step_events(
                    quiet, par, qs, stick, coupled, V, s, v, z, f0, (s1, v1, z1), f1, phase, t, h, e_h, vtol, xl,
                    lt, lk, ly, lr)
                n_ev, status = _append_events(ev_t, ev_k, ev_y, ev_r, n_ev, lt, lk, ly, lr, nl, status)
                n_x, status = _append_rows(xg, n_x, xl, nl_x, status)
            status = _finite_status(s1, v1, z1) if status == OK else status
            nrhs += dn
            n_steps += 1
            if status == ERR_NONFINITE:  # report the last finite state and the start of the failing step
                break
            s, v, z = s1, v1, z1
            if status != OK:
                t = tn
                break
        t, emit = tn, False
        if tn == tb:
            t_base, i_base, drive = tn, 0, (iseg, held)
            iseg, V, held, phase, v, n_ev, status, emit, ie, tb = _cross_boundary(
                t, t_end, seg_t, seg_V, iseg, V, held, hold_from, t_eval, ie, phase, s, v, z, ev_t, ev_k, ev_y, ev_r,
                n_ev)
            if drive != (iseg, held):  # a drive change or the hold: a phase boundary
                f_ok = False
                n_x, status = _append_boundary(xg, n_x, t, s, v, z, status)
            if status != OK:
                break
        else:
            i_base += 1
        if emit or (t_eval.shape[0] == 0 and (n_steps % stride == 0 or t >= t_end) and n_out < cap_out):
            n_out = _emit(out_t, out_y, out_ph, n_out, t, s, v, z, phase)
    if status == OK and t < t_end:
        status = ERR_MAXSTEPS
    n_x, status = _append_boundary(xg, n_x, t, s, v, z, status)
    return (out_t, out_y, out_ph, n_out, ev_t, ev_k, ev_y, ev_r, n_ev, np.array([float(n_steps), nrhs]),
            status, t, np.array([s, v, z]), xg, n_x)


@njit(cache=True, inline="always", error_model="numpy")
def _count(acc, i, t):
    """One more event at t in the tally ``acc[i:i + 3]`` (count, first time, last time)."""
    if acc[i] == 0.0:
        acc[i + 1] = t
    acc[i] += 1.0
    acc[i + 2] = t


@njit(cache=True, inline="always", error_model="numpy")
def _window_point(acc, t, s, v, z, t_tr, t_mid):
    """Count the state (s, v, z) at t in the window's extremes: the whole window, the half (or both) holding t."""
    if t < t_tr:
        return
    acc[A_SMIN], acc[A_SMAX] = min(acc[A_SMIN], s), max(acc[A_SMAX], s)
    acc[A_ZMIN], acc[A_ZMAX], acc[A_VMAX] = min(acc[A_ZMIN], z), max(acc[A_ZMAX], z), max(acc[A_VMAX], v)
    if t <= t_mid:
        acc[A_VMIN1], acc[A_VMAX1] = min(acc[A_VMIN1], v), max(acc[A_VMAX1], v)
    if t >= t_mid:
        acc[A_VMIN2], acc[A_VMAX2] = min(acc[A_VMIN2], v), max(acc[A_VMAX2], v)


@njit(cache=True, error_model="numpy")
def _window_rows(acc, lt, lk, nl, xl, nx, t_tr, t_mid):
    """The located rows (extrema, event states) and the events of one step, counted in the window."""
    for j in range(nx):
        _window_point(acc, xl[j, X_T], xl[j, X_S], xl[j, X_V], xl[j, X_Z], t_tr, t_mid)
    for j in range(nl):
        if lt[j] < t_tr:
            continue
        if lt[j] >= t_mid:
            acc[A_REST] = 1.0
        if lk[j] == EV_SLIP:
            _count(acc, A_SLIPS, lt[j])
        elif lk[j] == EV_STICK:
            _count(acc, A_STICKS, lt[j])


@njit(cache=True, error_model="numpy")
def _window_edges(acc, par, qs, coupled, V, t, h, y0, f0, y1, f1, slid, t_tr, t_mid):
    """The states at the window's start t_tr and middle t_mid when they fall inside a step without events.

    ``slid``: a sliding step (its continuous solution, :func:`hermite_state`); else a stuck one
    (the closed form).  Inside a step with events the edge states are not counted.
    """
    for tx in (t_tr, t_mid):
        if t < tx < t + h:
            if slid:
                s, v, z = hermite_state(par, qs, y0, y1, f0, f1, h, (tx - t) / h)
            else:
                s, z = stuck_state(par, coupled, V, y0[0], y0[2], tx - t)
                v = 0.0
            _window_point(acc, tx, s, v, z, t_tr, t_mid)


@njit(cache=True, inline="always", error_model="numpy")
def _window_start(y0, phase0, t_tr, t_mid):
    """The window accumulators (``A_*``), with the initial state counted when the window starts at 0."""
    acc = np.zeros(N_ACC)
    acc[A_SMIN] = acc[A_ZMIN] = acc[A_VMIN1] = acc[A_VMIN2] = np.inf
    acc[A_SMAX] = acc[A_ZMAX] = acc[A_VMAX] = acc[A_VMAX1] = acc[A_VMAX2] = -np.inf
    _window_point(acc, 0.0, y0[0], y0[1], y0[2], t_tr, t_mid)
    if phase0 != SLIDE and t_mid <= 0.0:
        acc[A_REST] = 1.0
    return acc


@njit(cache=True, error_model="numpy")
def _measure(res, status, n_steps, t, par, acc, win):
    """Fill the row ``res`` of :func:`_one_point` with the window measurements of ``acc``.

    Periods: mean interval between successive slips (successive sticks with fewer than two slips),
    and between successive upward crossings of v through V; NaN with fewer than two.  A half of
    the window holding no state has amplitude 0.
    """
    res[:] = np.nan
    res[R_STATUS], res[R_NSTEPS], res[R_T] = status, n_steps, t
    if status != OK:
        return
    res[R_REST] = acc[A_REST]
    for i, a in ((R_PERIOD_SLIP, A_SLIPS), (R_PERIOD_UP, A_UPS)):
        if acc[a] >= 2.0:
            res[i] = (acc[a + 2] - acc[a + 1]) / (acc[a] - 1.0)
    if acc[A_SLIPS] < 2.0 and acc[A_STICKS] >= 2.0:
        res[R_PERIOD_SLIP] = (acc[A_STICKS + 2] - acc[A_STICKS + 1]) / (acc[A_STICKS] - 1.0)
    # k s is monotone in s (k > 0): the extreme spring forces are k smin, k smax
    res[R_FMIN], res[R_FMAX] = spring_force(par, acc[A_SMIN]), spring_force(par, acc[A_SMAX])
    res[R_VMAX], res[R_NSLIPS], res[R_ZMIN], res[R_ZMAX] = acc[A_VMAX], acc[A_SLIPS], acc[A_ZMIN], acc[A_ZMAX]
    res[R_STICKFRAC] = acc[A_TSTUCK] / win if win > 0 else 0.0
    res[R_AMP_EARLY] = max(acc[A_VMAX1] - acc[A_VMIN1], 0.0)
    res[R_AMP_LATE] = max(acc[A_VMAX2] - acc[A_VMIN2], 0.0)


@njit(cache=True, error_model="numpy")
def _finish_point(res, status, n_steps, t, s, v, z, par, acc, t_stuck, rest_late, t_tr, t_mid, t_end):
    """The end of a batch point at t (state s, v, z): ``ERR_MAXSTEPS`` short of t_end, the time stuck,
    at rest late, the final state counted in the window, and the row ``res`` (:func:`_measure`)."""
    if status == OK and t < t_end:
        status = ERR_MAXSTEPS
    acc[A_TSTUCK] += t_stuck
    if rest_late:
        acc[A_REST] = 1.0
    _window_point(acc, t, s, v, z, t_tr, t_mid)
    _measure(res, status, n_steps, t, par, acc, t_end - t_tr)


@njit(cache=True, error_model="numpy")
def _one_point(par_a, qs, stick, coupled, y0, phase0, t_end, dt, t_tr, vtol, max_steps, res):
    """Integrate one point with RK4 and write its window measurements over [t_tr, t_end] to ``res``.

    res columns ``R_*``: rest_late, the stick-slip and oscillation periods, fmin, fmax, vmax, n_slips,
    stick_fraction, zmin, zmax, status, n_steps, t_fail, amp_early, amp_late (:func:`_measure`).  The
    window's halves are [t_tr, t_mid] and [t_mid, t_end]; their v ranges, like the window's extremes,
    are those of the continuous solution: the located extrema and event states (:func:`step_events`)
    and the states at t_tr, t_mid and t_end (between two of these a variable is monotone, so the step
    ends need not be counted; a step holding an event and a window edge does not count the edge).  The steps
    are those of :func:`run_traj` with a constant drive (i dt, the last one shortened to end at
    t_end): both give the same trajectory.
    """
    par = coef(par_a)
    rate = stuck_rate(par, coupled)
    e_dt = math.exp(rate * dt)
    lt, lk, ly, lr = _event_buffers(_EVLOC)
    xl = np.empty((_XLOC, N_XCOLS))
    s, v, z, phase, t, V = y0[0], y0[1], y0[2], phase0, 0.0, drive_velocity(par)
    t_mid = 0.5 * (t_tr + t_end)
    acc = _window_start(y0, phase0, t_tr, t_mid)
    status, n_steps, f0, f_ok = OK, 0, (0.0, 0.0, 0.0), False
    t_stuck, rest_late = 0.0, False
    while t < t_end and n_steps < max_steps:
        tn = (n_steps + 1) * dt
        if tn > t_end - BOUNDARY_RTOL * dt:
            tn = t_end
        h = tn - t
        if phase == SLIDE and not f_ok:
            f0, f_ok = rates_spec(par, qs, coupled, V, s, v, z), True
        y_old, f_old, v_old, ph_old, e_h = (s, v, z), f0, v, phase, e_dt if h == dt else math.exp(rate * h)
        quiet, s, v, z, f1 = quiet_step(par, qs, stick, coupled, V, s, v, z, f0, phase, h, e_h)
        nl, nx, tst = 0, 0, h if quiet == QUIET_STUCK else 0.0
        if plain_step(quiet, par, coupled, V, y_old[0], y_old[1], y_old[2], h, e_h, f0, f1):
            f0, f_ok, status = f1, quiet == QUIET_SLIDE, _finite_status(s, v, z)
        else:
            phase, status, s, v, z, f0, f_ok, _, nl, nx, tst = step_events(
                quiet, par, qs, stick, coupled, V, y_old[0], y_old[1], y_old[2], f0, (s, v, z), f1, phase, t, h, e_h,
                vtol, xl, lt, lk, ly, lr)
        n_steps += 1
        if status != OK:
            t = tn
            break
        if tn >= t_tr:
            if nl + nx > 0:
                _window_rows(acc, lt, lk, nl, xl, nx, t_tr, t_mid)
            if nl == 0 and (ph_old == STUCK or f_ok) and (t < t_tr < tn or t < t_mid < tn):
                _window_edges(acc, par, qs, coupled, V, t, h, y_old, f_old, (s, v, z), f0, f_ok, t_tr, t_mid)
            t_stuck += tst                   # scalars in the hot loop, into acc after it
            if tn >= t_mid and phase != SLIDE:
                rest_late = True
            if v >= V and v_old < V and nl == 0 and t >= t_tr:
                _count(acc, A_UPS, t + (V - v_old) / (v - v_old) * h)
        t = tn
    _finish_point(res, status, n_steps, t, s, v, z, par, acc, t_stuck, rest_late, t_tr, t_mid, t_end)


@njit(cache=True, parallel=True, error_model="numpy")
def run_batch(pars, qs, stick, coupled, y0s, phases, t_ends, dts, t_trs, vtols, max_steps, order):
    """Summaries of N points in parallel (prange); ``pars`` holds one row of :func:`pack` per point.

    Points are taken in the sequence ``order`` (a permutation of range(N); the
    caller puts the costliest first so that a dynamic schedule balances the threads).
    """
    n = pars.shape[0]
    res = np.empty((n, N_SUMMARY))
    for j in prange(n):
        i = order[j]
        _one_point(pars[i], qs[i], stick, coupled[i], y0s[i], phases[i], t_ends[i], dts[i],
                   t_trs[i], vtols[i], max_steps, res[i])
    return res

