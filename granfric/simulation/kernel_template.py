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
"""
# ruff: noqa: F821
from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from granfric.model.params import ParameterError  # noqa: F401 - raised by the generated pack
from granfric.simulation.codes import (
    AMP_TOL,
    DECAY,
    EV_HOLD,
    EV_SLIP,
    EV_STICK,
    EVENTS_PER_STEP,
    HOLD,
    REG_FAILED,
    REG_OSC,
    REG_STEADY,
    REG_STICKSLIP,
    SLIDE,
    ST_CHATTER,
    ST_EVBUF,
    ST_MAXSTEPS,
    ST_NONFINITE,
    ST_OK,
    STUCK,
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
#: columns of a batch summary row (see :func:`_one_point`)
N_SUMMARY = 12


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
def rk4_step(par, qs, coupled, V, s, v, z, h):
    """One classical RK4 step of the sliding field; returns (s, v, z)."""
    a1, b1, c1 = rhs(par, qs, coupled, V, s, v, z)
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


@njit(cache=True, inline="always", error_model="numpy")
def _slide_until_stick(par, qs, stick, coupled, V, s, v, z, rem, vtol):
    """Slide for at most rem: (tau, s, v, z, sticks, v_residual, n_rhs_evals).

    tau = rem if v stays > 0 (or stick is off); else the located v = 0 (:func:`stick_time`).
    """
    s1, v1, z1 = rk4_spec(par, qs, coupled, V, s, v, z, rem)
    if (not stick) or v1 > 0.0:
        return rem, s1, v1, z1, False, 0.0, 4.0
    tau, se, ve, ze, nit = stick_time(par, qs, coupled, V, s, v, z, rem, v1, vtol)
    stay, v0 = _keeps_sliding(par, qs, coupled, V, se, ze, tau)
    return tau, se, v0, ze, not stay, ve, 4.0 + 4.0 * nit


@njit(cache=True, inline="always", error_model="numpy")
def _stuck_until_release(par, qs, coupled, V, s, v, z, rem):
    """Stay stuck for at most rem: (tau, s, v, z, released); the exact release by :func:`release_time`.

    No release when g is convex on the step and g(end) <= 0 (g(start) <= 0 while stuck).
    """
    s2, z2 = stuck_state(par, coupled, V, s, z, rem)
    if _stuck_convex(par, coupled, V, s, z) and g_static(par, s2, z2) <= 0.0:
        return rem, s2, v, z2, False
    tr = release_time(par, coupled, V, s, z, rem)
    if tr < 0.0:
        return rem, s2, v, z2, False
    s, z = stuck_state(par, coupled, V, s, z, tr)
    return tr, s, (max(v_qs(par, s, z), 0.0) if qs else 0.0), z, True


@njit(cache=True, error_model="numpy")
def advance_events(par, qs, stick, coupled, V, s, v, z, phase, t, h, vtol, ev_t, ev_k, ev_y, ev_r):
    """Advance the hybrid system from t over a step h that may contain events (at most ``_EVLOC``).

    Events are written to the local buffers ev_*.  Returns (phase, n_events,
    status, s, v, z, n_rhs_evals, time_stuck).
    """
    rem = h
    nev = 0
    tloc = t
    nrhs = 0.0
    tst = 0.0
    while rem > 0.0:
        if phase == HOLD:  # s, v fixed, z relaxes (the drive is stopped)
            _, z = stuck_state(par, coupled, 0.0, s, z, rem)
            tst += rem
            break
        if phase == SLIDE:
            tau, s, v, z, event, residual, n = _slide_until_stick(par, qs, stick, coupled, V, s, v, z, rem, vtol)
            nrhs += n
            kind, v_event, after = EV_STICK, 0.0, STUCK
        else:
            tau, s, v, z, event = _stuck_until_release(par, qs, coupled, V, s, v, z, rem)
            tst += tau
            kind, v_event, after = EV_SLIP, v, SLIDE
            residual = g_static(par, s, z)
        tloc += tau
        rem -= tau
        if rem < REM_RTOL * h:
            rem = 0.0
        if event:
            if nev >= _EVLOC:
                return phase, nev, ERR_CHATTER, s, v, z, nrhs, tst
            nev = _record(ev_t, ev_k, ev_y, ev_r, nev, tloc, kind, s, v_event, z, residual)
            phase = after
    return phase, nev, _finite_status(s, v, z), s, v, z, nrhs, tst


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


@njit(cache=True, error_model="numpy")
def _event_step(par, qs, stick, coupled, V, s, v, z, phase, t, h, vtol, lt, lk, ly, lr, ev_t, ev_k, ev_y, ev_r,
                n_ev):
    """:func:`advance_events` with its events appended to the output buffers.

    Returns (phase, status, s, v, z, n_rhs_evals, n_ev).
    """
    phase, nl, status, s, v, z, dn, _ = advance_events(par, qs, stick, coupled, V, s, v, z, phase, t, h, vtol,
                                                       lt, lk, ly, lr)
    n_ev, status = _append_events(ev_t, ev_k, ev_y, ev_r, n_ev, lt, lk, ly, lr, nl, status)
    return phase, status, s, v, z, dn, n_ev


@njit(cache=True, error_model="numpy")
def run_traj(par_a, qs, stick, coupled, y0, phase0, t_end, dt, seg_t, seg_V, hold_from,
             t_eval, stride, cap_out, cap_ev, max_steps, vtol):
    """Integrate one trajectory with fixed-step RK4 and located events.

    Output: every ``stride``-th step (``t_eval`` empty) or exactly the times ``t_eval``; those, the
    drive segment changes ``seg_t`` and the hold at ``hold_from`` are boundaries, where steps end.
    Returns (out_t, out_y, out_ph, n_out, ev_t, ev_k, ev_y, ev_r, n_ev, stats[n_steps, n_rhs], status,
    t_last, state_last); on a non-finite state, the start of the failing step (last finite state).
    """
    par = coef(par_a)
    rate, s, v, z, phase, t = stuck_rate(par, coupled), y0[0], y0[1], y0[2], phase0, 0.0
    e_dt = math.exp(rate * dt)
    out_t, out_y, out_ph, n_out, ie = _initial_output(cap_out, t_eval, s, v, z, phase)
    (ev_t, ev_k, ev_y, ev_r), (lt, lk, ly, lr) = _event_buffers(cap_ev), _event_buffers(_EVLOC)
    nrhs, n_ev, n_steps, status, iseg, V, held = 0.0, 0, 0, OK, 0, seg_V[0], phase == HOLD
    # steps are t_base + i dt from the last boundary t_base, up to the next boundary tb
    t_base, i_base, tb = 0.0, 0, _next_boundary(t_end, seg_t, iseg, held, hold_from, t_eval, ie)
    while t < t_end and n_steps < max_steps:
        tn = t_base + (i_base + 1) * dt
        if tn >= tb - BOUNDARY_RTOL * dt:
            tn = tb
        h = tn - t
        if h > 0.0:
            quiet, dn, s1, v1, z1 = False, 4.0, s, v, z  # the no-event cases written out (see advance_events)
            if phase == SLIDE:
                s1, v1, z1 = rk4_spec(par, qs, coupled, V, s, v, z, h)
                quiet = (not stick) or v1 > 0.0
            elif phase == STUCK:
                s1, z1 = stuck_state_e(par, coupled, V, s, z, h, e_dt if h == dt else math.exp(rate * h))
                quiet, dn = _stuck_convex(par, coupled, V, s, z) and g_static(par, s1, z1) <= 0.0, 0.0
            status = _finite_status(s1, v1, z1)
            if not quiet:
                phase, status, s1, v1, z1, dn, n_ev = _event_step(par, qs, stick, coupled, V, s, v, z, phase, t, h,
                                                                  vtol, lt, lk, ly, lr, ev_t, ev_k, ev_y, ev_r, n_ev)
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
            t_base, i_base = tn, 0
            iseg, V, held, phase, v, n_ev, status, emit, ie, tb = _cross_boundary(
                t, t_end, seg_t, seg_V, iseg, V, held, hold_from, t_eval, ie, phase, s, v, z, ev_t, ev_k, ev_y, ev_r,
                n_ev)
            if status != OK:
                break
        else:
            i_base += 1
        if emit or (t_eval.shape[0] == 0 and (n_steps % stride == 0 or t >= t_end) and n_out < cap_out):
            n_out = _emit(out_t, out_y, out_ph, n_out, t, s, v, z, phase)
    if status == OK and t < t_end:
        status = ERR_MAXSTEPS
    return (out_t, out_y, out_ph, n_out, ev_t, ev_k, ev_y, ev_r, n_ev, np.array([float(n_steps), nrhs]),
            status, t, np.array([s, v, z]))


@njit(cache=True, inline="always", error_model="numpy")
def _count(n, first, last, t):
    """A tally (count, first time, last time) with one more event at t."""
    return n + 1.0, (t if n == 0.0 else first), t


@njit(cache=True, error_model="numpy")
def _tally_events(lt, lk, ly, nl, t_tr, ext, slips, sticks):
    """Extremes ``(smin, smax, zmin, zmax)`` and tallies of slips and sticks with the events at t >= t_tr.

    Returns (ext, slips, sticks); a tally is (count, first time, last time).
    """
    smin, smax, zmin, zmax = ext
    for j in range(nl):
        if lt[j] < t_tr:
            continue
        smin, smax = min(smin, ly[j, 0]), max(smax, ly[j, 0])
        zmin, zmax = min(zmin, ly[j, 2]), max(zmax, ly[j, 2])
        if lk[j] == EV_SLIP:
            slips = _count(slips[0], slips[1], slips[2], lt[j])
        elif lk[j] == EV_STICK:
            sticks = _count(sticks[0], sticks[1], sticks[2], lt[j])
    return (smin, smax, zmin, zmax), slips, sticks


@njit(cache=True, error_model="numpy")
def _summarise(res, status, n_steps, t, par, ext, v_ranges, slips, sticks, ups, t_stuck, win, V):
    """Fill the summary row ``res`` of :func:`_one_point`.

    ``ext`` = (smin, smax, zmin, zmax), ``v_ranges`` = (vmin, vmax) of the first
    and second half of the window; ``slips``, ``sticks``, ``ups`` (upward
    crossings of v through V) are tallies (count, first time, last time).
    """
    res[9] = status
    res[10] = n_steps
    res[11] = t
    if status != OK:
        res[0] = REG_FAILED
        res[1:9] = np.nan
        return
    smin, smax, zmin, zmax = ext
    vmin1, vmax1, vmin2, vmax2 = v_ranges
    # k s is monotone in s (k > 0): the extreme spring forces are k smin, k smax
    res[2], res[3] = spring_force(par, smin), spring_force(par, smax)
    res[4] = max(vmax1, vmax2)
    res[5] = slips[0]
    res[6] = t_stuck / win if win > 0 else 0.0
    res[7], res[8] = zmin, zmax
    res[1] = np.nan
    if slips[0] + sticks[0] > 0:
        res[0] = REG_STICKSLIP
        if slips[0] >= 2:
            res[1] = (slips[2] - slips[1]) / (slips[0] - 1)
        elif sticks[0] >= 2:
            res[1] = (sticks[2] - sticks[1]) / (sticks[0] - 1)
    elif vmax2 - vmin2 <= AMP_TOL * V or vmax2 - vmin2 < DECAY * (vmax1 - vmin1):
        res[0] = REG_STEADY
    else:
        res[0] = REG_OSC
        if ups[0] >= 2:
            res[1] = (ups[2] - ups[1]) / (ups[0] - 1)


@njit(cache=True, error_model="numpy")
def _one_point(par_a, qs, stick, coupled, y0, phase0, t_end, dt, t_tr, vtol, max_steps, res):
    """Integrate one point with RK4 and write its summary over the window [t_tr, t_end] to ``res``.

    res: 0 regime, 1 period, 2 fmin, 3 fmax, 4 vmax, 5 n_slips, 6 stick_fraction, 7 zmin, 8 zmax,
    9 status, 10 n_steps, 11 t_fail.  The steps are those of :func:`run_traj` with a constant drive
    (i dt, the last one shortened to end at t_end): both give the same trajectory.
    """
    par = coef(par_a)
    rate = stuck_rate(par, coupled)
    e_dt = math.exp(rate * dt)
    lt, lk, ly, lr = _event_buffers(_EVLOC)
    s, v, z, phase, t, V = y0[0], y0[1], y0[2], phase0, 0.0, drive_velocity(par)
    t_mid = 0.5 * (t_tr + t_end)
    smin = zmin = vmin1 = vmin2 = np.inf
    smax = zmax = vmax1 = vmax2 = -np.inf
    slips = sticks = ups = (0.0, 0.0, 0.0)
    t_stuck, status, n_steps = 0.0, OK, 0
    while t < t_end and n_steps < max_steps:
        tn = (n_steps + 1) * dt
        if tn > t_end - BOUNDARY_RTOL * dt:
            tn = t_end
        h = tn - t
        v_old, t_old = v, t
        nl, tst = -1, 0.0  # the no-event cases written out (see advance_events)
        if phase == SLIDE:
            s1, v1, z1 = rk4_spec(par, qs, coupled, V, s, v, z, h)
            if (not stick) or v1 > 0.0:
                s, v, z, nl = s1, v1, z1, 0
        elif phase == STUCK:
            s1, z1 = stuck_state_e(par, coupled, V, s, z, h, e_dt if h == dt else math.exp(rate * h))
            if _stuck_convex(par, coupled, V, s, z) and g_static(par, s1, z1) <= 0.0:
                s, z, nl, tst = s1, z1, 0, h
        if nl < 0:
            phase, nl, status, s, v, z, _, tst = advance_events(par, qs, stick, coupled, V, s, v, z, phase, t, h,
                                                                vtol, lt, lk, ly, lr)
        else:
            status = _finite_status(s, v, z)
        n_steps += 1
        t = tn
        if status != OK:
            break
        if t >= t_tr:
            t_stuck += tst
            if nl > 0:
                (smin, smax, zmin, zmax), slips, sticks = _tally_events(lt, lk, ly, nl, t_tr, (smin, smax, zmin, zmax),
                                                                        slips, sticks)
            smin, smax, zmin, zmax = min(smin, s), max(smax, s), min(zmin, z), max(zmax, z)
            if t <= t_mid:
                vmin1, vmax1 = min(vmin1, v), max(vmax1, v)
            else:
                vmin2, vmax2 = min(vmin2, v), max(vmax2, v)
            if v >= V and v_old < V and nl == 0 and t_old >= t_tr:
                ups = _count(ups[0], ups[1], ups[2], t_old + (V - v_old) / (v - v_old) * (t - t_old))
    if status == OK and t < t_end:
        status = ERR_MAXSTEPS
    _summarise(res, status, n_steps, t, par, (smin, smax, zmin, zmax), (vmin1, vmax1, vmin2, vmax2), slips, sticks,
               ups, t_stuck, t_end - t_tr, V)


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
