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
    ``e = exp(c tau)``, ``g(tau) = alpha + beta tau + gamma e``;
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

__all__ = ["AMP_TOL", "DECAY", "EV_HOLD", "EV_SLIP", "EV_STICK", "HOLD", "REG_FAILED", "REG_OSC", "REG_STEADY",
           "REG_STICKSLIP", "SLIDE", "STUCK", "advance_events", "release_time", "rk4_spec", "rk4_step",
           "run_batch", "run_traj", "stick_time", "stuck_state"]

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
    """g = k s - F(z, 0) is convex along the stuck trajectory from (s, z): g'' = gamma c^2 e^{c tau}, gamma >= 0."""
    return stuck_g_coeffs(par, coupled, V, s, z)[2] >= 0.0


@njit(cache=True, error_model="numpy")
def _stuck_extremum(par, coupled, V, s0, z0):
    """The tau > 0 where g' = beta + gamma c e^{c tau} vanishes along the stuck trajectory, or -1 if none."""
    _, beta, gamma = stuck_g_coeffs(par, coupled, V, s0, z0)
    c = stuck_rate(par, coupled)
    d = gamma * c
    if d == 0.0:
        return -1.0
    q = -beta / d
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


@njit(cache=True, error_model="numpy")
def advance_events(par, qs, stick, coupled, V, s, v, z, phase, t, h, vtol, ev_t, ev_k, ev_y, ev_r):
    """Advance the hybrid system from t over a step h that may contain events (any number, at most ``_EVLOC``).

    The hot loops of :func:`run_traj` and :func:`_one_point` take the no-event
    fast paths written out inline (sliding with v > 0 at the end of the step;
    stuck with g convex and g <= 0 at the end: an inlined call costs ~30 ns per
    step more than the written-out code in numba 0.68) and call this function
    only for a step in which v changes sign or the slider may be released.
    Events are written to the local buffers ev_*.

    Returns (phase, n_events, status, s, v, z, n_rhs_evals, time_stuck).
    """
    rem = h
    nev = 0
    tloc = t
    nrhs = 0.0
    tst = 0.0
    while rem > 0.0:
        if phase == SLIDE:
            s1, v1, z1 = rk4_spec(par, qs, coupled, V, s, v, z, rem)
            nrhs += 4.0
            if (not stick) or v1 > 0.0:
                s = s1
                v = v1
                z = z1
                tloc += rem
                rem = 0.0
                break
            tau, se, ve, ze, nit = stick_time(par, qs, coupled, V, s, v, z, rem, v1, vtol)
            nrhs += 4.0 * nit
            tloc += tau
            rem -= tau
            if rem < REM_RTOL * h:
                rem = 0.0
            s = se
            z = ze
            v = 0.0
            g = g_static(par, s, z)
            if qs:
                stay = stuck_dg(par, coupled, V, s, z) > 0.0 and g >= 0.0
            else:
                stay = g >= 0.0
            if stay:
                # tie: zero velocity with non-negative acceleration -> keep sliding
                if qs:
                    v = max(v_qs(par, s, z), 0.0)
                if tau == 0.0:
                    # cannot progress in the sliding phase: stick after all
                    stay = False
            if not stay:
                if nev >= _EVLOC:
                    return phase, nev, ERR_CHATTER, s, v, z, nrhs, tst
                ev_t[nev] = tloc
                ev_k[nev] = EV_STICK
                ev_y[nev, 0] = s
                ev_y[nev, 1] = 0.0
                ev_y[nev, 2] = z
                ev_r[nev] = ve
                nev += 1
                phase = STUCK
        elif phase == STUCK:
            # fast path: g convex on the step (A = 0, or C >= 0) and g(end) <= 0 -> no release
            s2, z2 = stuck_state(par, coupled, V, s, z, rem)
            if _stuck_convex(par, coupled, V, s, z) and g_static(par, s2, z2) <= 0.0:
                s = s2
                z = z2
                tst += rem
                tloc += rem
                rem = 0.0
                break
            tr = release_time(par, coupled, V, s, z, rem)
            if tr < 0.0:
                s = s2
                z = z2
                tst += rem
                tloc += rem
                rem = 0.0
                break
            s, z = stuck_state(par, coupled, V, s, z, tr)
            tst += tr
            tloc += tr
            rem -= tr
            if rem < REM_RTOL * h:
                rem = 0.0
            v = max(v_qs(par, s, z), 0.0) if qs else 0.0
            if nev >= _EVLOC:
                return phase, nev, ERR_CHATTER, s, v, z, nrhs, tst
            ev_t[nev] = tloc
            ev_k[nev] = EV_SLIP
            ev_y[nev, 0] = s
            ev_y[nev, 1] = v
            ev_y[nev, 2] = z
            ev_r[nev] = g_static(par, s, z)
            nev += 1
            phase = SLIDE
        else:  # HOLD: s, v fixed, z relaxes towards A k s
            s2, z = stuck_state(par, coupled, 0.0, s, z, rem)
            tst += rem
            tloc += rem
            rem = 0.0
            break
    status = OK
    if not (math.isfinite(s) and math.isfinite(v) and math.isfinite(z)):
        status = ERR_NONFINITE
    return phase, nev, status, s, v, z, nrhs, tst


@njit(cache=True, error_model="numpy")
def run_traj(par_a, qs, stick, coupled, y0, phase0, t_end, dt, seg_t, seg_V, hold_from,
             t_eval, stride, cap_out, cap_ev, max_steps, vtol):
    """Integrate one trajectory with fixed-step RK4 and located events.

    Output: every ``stride``-th step (``t_eval`` empty) or exactly the times
    ``t_eval`` (they become step boundaries; steps never exceed dt).
    Returns (out_t, out_y, out_ph, n_out, ev_t, ev_k, ev_y, ev_r, n_ev,
    stats[n_steps, n_rhs], status, t_last, state_last); on a non-finite state,
    t_last and state_last are the start of the failing step (last finite state).
    """
    par = coef(par_a)
    rate = stuck_rate(par, coupled)
    e_dt = math.exp(rate * dt)
    use_eval = t_eval.shape[0] > 0
    out_t = np.empty(cap_out)
    out_y = np.empty((cap_out, 3))
    out_ph = np.empty(cap_out, dtype=np.int64)
    ev_t = np.empty(cap_ev)
    ev_k = np.empty(cap_ev, dtype=np.int64)
    ev_y = np.empty((cap_ev, 3))
    ev_r = np.empty(cap_ev)
    lt = np.empty(_EVLOC)
    lk = np.empty(_EVLOC, dtype=np.int64)
    ly = np.empty((_EVLOC, 3))
    lr = np.empty(_EVLOC)
    nrhs = 0.0
    s = y0[0]
    v = y0[1]
    z = y0[2]
    phase = phase0
    t = 0.0
    n_out = 0
    n_ev = 0
    n_steps = 0
    status = OK
    # boundaries: drive segment changes, hold, end
    nseg = seg_t.shape[0]
    iseg = 0
    V = seg_V[0]
    ie = 0
    if use_eval:
        while ie < t_eval.shape[0] and t_eval[ie] <= 0.0:
            out_t[n_out] = 0.0
            out_y[n_out, 0] = s
            out_y[n_out, 1] = v
            out_y[n_out, 2] = z
            out_ph[n_out] = phase
            n_out += 1
            ie += 1
    else:
        out_t[0] = 0.0
        out_y[0, 0] = s
        out_y[0, 1] = v
        out_y[0, 2] = z
        out_ph[0] = phase
        n_out = 1
    held = phase == HOLD
    t_base = 0.0  # last boundary; steps are t_base + i*dt
    i_base = 0
    while t < t_end:
        # next boundary
        tb = t_end
        if iseg + 1 < nseg and seg_t[iseg + 1] < tb:
            tb = seg_t[iseg + 1]
        if (not held) and hold_from < tb:
            tb = hold_from
        if use_eval and ie < t_eval.shape[0] and t_eval[ie] < tb:
            tb = t_eval[ie]
        tn = t_base + (i_base + 1) * dt
        if tn >= tb - BOUNDARY_RTOL * dt:
            tn = tb
        h = tn - t
        if h > 0.0:
            s_prev = s
            v_prev = v
            z_prev = z
            # no-event fast paths (see advance_events)
            nl = -1
            if phase == SLIDE:
                s1, v1, z1 = rk4_spec(par, qs, coupled, V, s, v, z, h)
                if (not stick) or v1 > 0.0:
                    s = s1
                    v = v1
                    z = z1
                    nl = 0
                    nrhs += 4.0
            elif phase == STUCK:
                e = e_dt if h == dt else math.exp(rate * h)
                s1, z1 = stuck_state_e(par, coupled, V, s, z, h, e)
                if _stuck_convex(par, coupled, V, s, z) and g_static(par, s1, z1) <= 0.0:
                    s = s1
                    z = z1
                    nl = 0
            if nl < 0:
                phase, nl, status, s, v, z, dn, _ = advance_events(par, qs, stick, coupled, V, s, v, z,
                                                                   phase, t, h, vtol, lt, lk, ly, lr)
                nrhs += dn
            elif not (math.isfinite(s) and math.isfinite(v) and math.isfinite(z)):
                status = ERR_NONFINITE
            n_steps += 1
            for j in range(nl):
                if n_ev >= cap_ev:
                    status = ERR_EVBUF
                    break
                ev_t[n_ev] = lt[j]
                ev_k[n_ev] = lk[j]
                ev_y[n_ev, :] = ly[j, :]
                ev_r[n_ev] = lr[j]
                n_ev += 1
            if status == ERR_NONFINITE:
                # report the last finite state and the start of the failing step
                s = s_prev
                v = v_prev
                z = z_prev
                break
            if status != OK:
                t = tn
                break
        t = tn
        if tn == tb:
            t_base = tn
            i_base = 0
        else:
            i_base += 1
        # switches at the boundary
        if iseg + 1 < nseg and t >= seg_t[iseg + 1]:
            iseg += 1
            V = seg_V[iseg]
        if (not held) and t >= hold_from:
            held = True
            phase = HOLD
            v = 0.0
            if n_ev >= cap_ev:
                status = ERR_EVBUF
                break
            ev_t[n_ev] = t
            ev_k[n_ev] = EV_HOLD
            ev_y[n_ev, 0] = s
            ev_y[n_ev, 1] = v
            ev_y[n_ev, 2] = z
            ev_r[n_ev] = 0.0
            n_ev += 1
        # output
        emit = False
        if use_eval:
            if ie < t_eval.shape[0] and t >= t_eval[ie]:
                emit = True
                ie += 1
        elif n_steps % stride == 0 or t >= t_end:
            emit = n_out < cap_out
        if emit:
            out_t[n_out] = t
            out_y[n_out, 0] = s
            out_y[n_out, 1] = v
            out_y[n_out, 2] = z
            out_ph[n_out] = phase
            n_out += 1
        if n_steps >= max_steps and t < t_end:
            status = ERR_MAXSTEPS
            break
    stats = np.array([float(n_steps), nrhs])
    st = np.array([s, v, z])
    return (out_t, out_y, out_ph, n_out, ev_t, ev_k, ev_y, ev_r, n_ev, stats, status, t, st)


@njit(cache=True, error_model="numpy")
def _one_point(par_a, qs, stick, coupled, y0, phase0, t_end, dt, t_tr, vtol, max_steps, res):
    """Integrate one point with RK4 and accumulate the summary into ``res``.

    res layout: 0 regime, 1 period, 2 fmin, 3 fmax, 4 vmax, 5 n_slips,
    6 stick_fraction, 7 zmin, 8 zmax, 9 status, 10 n_steps, 11 t_fail.
    The step sequence is the one of :func:`run_traj` with a constant drive
    (steps i dt, the last one shortened to end at t_end), so both give the same
    trajectory.
    """
    par = coef(par_a)
    rate = stuck_rate(par, coupled)
    e_dt = math.exp(rate * dt)
    lt = np.empty(_EVLOC)
    lk = np.empty(_EVLOC, dtype=np.int64)
    ly = np.empty((_EVLOC, 3))
    lr = np.empty(_EVLOC)
    s = y0[0]
    v = y0[1]
    z = y0[2]
    V = drive_velocity(par)
    phase = phase0
    t = 0.0
    t_mid = 0.5 * (t_tr + t_end)
    inf = np.inf
    # extremes of s (k s is monotone in s since k > 0: fmin = k smin exactly)
    smin = inf
    smax = -inf
    zmin = inf
    zmax = -inf
    vmin1 = inf
    vmax1 = -inf
    vmin2 = inf
    vmax2 = -inf
    n_slip = 0
    n_stick = 0
    slip_first = 0.0
    slip_last = 0.0
    stick_first = 0.0
    stick_last = 0.0
    n_up = 0
    up_first = 0.0
    up_last = 0.0
    t_stuck = 0.0
    status = OK
    n_steps = 0
    i = 0
    while t < t_end:
        tn = (i + 1) * dt
        if tn > t_end - BOUNDARY_RTOL * dt:
            tn = t_end
        h = tn - t
        v_old = v
        t_old = t
        # no-event fast paths (see advance_events)
        nl = -1
        if phase == SLIDE:
            s1, v1, z1 = rk4_spec(par, qs, coupled, V, s, v, z, h)
            if (not stick) or v1 > 0.0:
                s = s1
                v = v1
                z = z1
                nl = 0
                tst = 0.0
        elif phase == STUCK:
            e = e_dt if h == dt else math.exp(rate * h)
            s1, z1 = stuck_state_e(par, coupled, V, s, z, h, e)
            if _stuck_convex(par, coupled, V, s, z) and g_static(par, s1, z1) <= 0.0:
                s = s1
                z = z1
                nl = 0
                tst = h
        if nl < 0:
            phase, nl, status, s, v, z, _, tst = advance_events(par, qs, stick, coupled, V, s, v, z,
                                                                phase, t, h, vtol, lt, lk, ly, lr)
        elif not (math.isfinite(s) and math.isfinite(v) and math.isfinite(z)):
            status = ERR_NONFINITE
        n_steps += 1
        i += 1
        t = tn
        if status != OK:
            break
        if t >= t_tr:
            t_stuck += tst
            if nl > 0:
                for j in range(nl):
                    if lt[j] < t_tr:
                        continue
                    smin = min(smin, ly[j, 0])
                    smax = max(smax, ly[j, 0])
                    zmin = min(zmin, ly[j, 2])
                    zmax = max(zmax, ly[j, 2])
                    if lk[j] == EV_SLIP:
                        if n_slip == 0:
                            slip_first = lt[j]
                        slip_last = lt[j]
                        n_slip += 1
                    elif lk[j] == EV_STICK:
                        if n_stick == 0:
                            stick_first = lt[j]
                        stick_last = lt[j]
                        n_stick += 1
            smin = min(smin, s)
            smax = max(smax, s)
            zmin = min(zmin, z)
            zmax = max(zmax, z)
            if t <= t_mid:
                vmin1 = min(vmin1, v)
                vmax1 = max(vmax1, v)
            else:
                vmin2 = min(vmin2, v)
                vmax2 = max(vmax2, v)
            if v >= V and v_old < V and nl == 0 and t_old >= t_tr:
                tc = t_old + (V - v_old) / (v - v_old) * (t - t_old)
                if n_up == 0:
                    up_first = tc
                up_last = tc
                n_up += 1
        if n_steps >= max_steps and t < t_end:
            status = ERR_MAXSTEPS
            break
    res[9] = status
    res[10] = n_steps
    res[11] = t
    if status != OK:
        res[0] = REG_FAILED
        for q in range(1, 9):
            res[q] = np.nan
        return
    win = t_end - t_tr
    res[2] = spring_force(par, smin)
    res[3] = spring_force(par, smax)
    res[4] = max(vmax1, vmax2)
    res[5] = n_slip
    res[6] = t_stuck / win if win > 0 else 0.0
    res[7] = zmin
    res[8] = zmax
    res[1] = np.nan
    if n_slip + n_stick > 0:
        res[0] = REG_STICKSLIP
        if n_slip >= 2:
            res[1] = (slip_last - slip_first) / (n_slip - 1)
        elif n_stick >= 2:
            res[1] = (stick_last - stick_first) / (n_stick - 1)
    else:
        a1 = vmax1 - vmin1
        a2 = vmax2 - vmin2
        if a2 <= AMP_TOL * V or a2 < DECAY * a1:
            res[0] = REG_STEADY
        else:
            res[0] = REG_OSC
            if n_up >= 2:
                res[1] = (up_last - up_first) / (n_up - 1)


@njit(cache=True, parallel=True, error_model="numpy")
def run_batch(pars, qs, stick, coupled, y0s, phases, t_ends, dts, t_trs, vtols, max_steps, order):
    """Summaries of N points in parallel (prange).  pars: (N, 21) rows of :func:`pack`.

    Points are taken in the sequence ``order`` (a permutation of range(N); the
    caller puts the costliest first so that a dynamic schedule balances the threads).
    """
    n = pars.shape[0]
    res = np.empty((n, 12))
    for j in prange(n):
        i = order[j]
        _one_point(pars[i], qs[i], stick, coupled[i], y0s[i], phases[i], t_ends[i], dts[i],
                   t_trs[i], vtols[i], max_steps, res[i])
    return res
