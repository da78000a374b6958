"""The compiled adaptive methods of the kernels, for any model (pasted after :mod:`kernel_template`).

This source is part of every generated kernel module (see
:data:`granfric.simulation.codegen.TEMPLATE_MODULES`): it uses the model
section's names (``rhs``, ``v_qs``, ``g_static``, ``stuck_*``, ``jac``), the
RK4 template's phase pieces (``rates_spec``, ``turns``, ``has_extremum``,
``_keeps_sliding``, ``_stuck_until_release``, ``stuck_extrema``, the output
and event buffers, ``_cross_boundary``) and the Rosenbrock stepper
``ros4_step``.  Everything is SI.

Steppers
--------
``M_DP8``
    Dormand-Prince 8(5,3) (:mod:`granfric.simulation.tableaus`), explicit,
    12 field evaluations per step (FSAL), error estimate of order 7.
``M_ROS4``
    RODAS4 (``ros4_step``), linearly implicit with the generated Jacobian,
    L-stable, for stiff runs; error estimate of order 3.

:func:`astep` takes one step of either from a state and its rates; the
error is the RMS over the integrated components (s, v, z; quasi-static s, z)
of ``err_i / (atol_i + rtol max(|y0_i|, |y1_i|))``, and the step size follows
scipy's controller (:data:`SAFETY`, :data:`MIN_FACTOR`, :data:`MAX_FACTOR`,
exponent ``-1/(order + 1)``; after a rejection the next step does not grow).

Events and extrema on the method's own continuous solution
---------------------------------------------------------
Inside an accepted step from y0 of length h, the solution at ``tau`` in
(0, h] is a *sub-step*: one step of the same method of length tau from y0.
It is a smooth function of tau with the accuracy of the accepted step, so
roots in tau are found by Illinois regula falsi on it:

stick
    v = 0 in a step whose end has v <= 0, or before a grazing minimum (rates of
    v negative then positive at the ends, the located minimum of v at or below
    0), to ``|v| <= vtol``; then the tie rule of the RK4 template (sticks iff
    the acceleration is negative at the located state);
extrema
    every component whose rate turns between the ends (``turns``): the root
    of its rate along the sub-steps, to ``EXT_RTOL`` h, from the extremum of
    the step's cubic Hermite interpolant; an extremum whose excursion beyond
    the step's ends is within ``EXCURSION_SCALES`` error scales keeps that
    first guess.

The stuck and held phases are the closed form of the RK4 template, taken in
one piece up to the next boundary or the exact release (no steps).  Steps
end at the drive boundaries (drive changes, the hold, ``t_end``); requested
output times are sampled inside the pieces (sub-steps, closed form), so the
steps do not depend on them.  Each loop pass takes one step or one
closed-form piece and at most one event.
"""
# ruff: noqa: F821
import math

import numpy as np
from numba import njit, prange

from granfric.simulation.codes import (
    EV_SLIP,
    EV_STICK,
    EVENTS_PER_STEP,
    EXT_MAX,
    EXT_MIN,
    HOLD,
    SLIDE,
    ST_NONFINITE,
    ST_SOLVER_FAILED,
    STUCK,
    VAR_V,
)
from granfric.simulation.tableaus import (
    DOP853_A,
    DOP853_B,
    DOP853_E3,
    DOP853_E5,
    DOP853_ERROR_ORDER,
    DOP853_STAGES,
)

#: codes of the steppers of :func:`astep` (the drivers pass one as ``method``)
M_DP8, M_ROS4 = 0, 1
#: step-size controller (scipy's): safety factor, smallest and largest change of h per step
SAFETY = 0.9
MIN_FACTOR = 0.2
MAX_FACTOR = 10.0
#: a step shorter than this many ulp of t: the step size underflowed (the method gives up)
H_MIN_ULP = 16.0
#: relative width (to the step) at which the bracket of an extremum is accepted
EXT_RTOL = 1e-12
#: most regula falsi iterations locating an extremum on the sub-steps
EXT_MAX_ITER = 60
#: an extremum whose excursion beyond its step's ends is within this multiple of the error scale
#: ``atol + rtol |y|`` keeps the Hermite guess: the method's solution is not defined more finely (an
#: explicit method held at its stability bound, near a stable fixed point, alternates at that level)
EXCURSION_SCALES = 2.0
#: entries of the statistics vector of :func:`run_adaptive`
S_STEPS, S_RHS, S_REJ, S_JAC, S_LU, S_SUB = 0, 1, 2, 3, 4, 5
N_STATS = 6
#: most consecutive events without progress in time before declaring chattering
_CHATTER = EVENTS_PER_STEP


@njit(cache=True, inline="always", error_model="numpy")
def _weighted(K, w, n):
    """``sum_j w[j] K[j]`` over the first n stage rates, per component: (ds, dv, dz)."""
    ds = 0.0
    dv = 0.0
    dz = 0.0
    for j in range(n):
        ds += w[j] * K[j, 0]
        dv += w[j] * K[j, 1]
        dz += w[j] * K[j, 2]
    return ds, dv, dz


@njit(cache=True, inline="always", error_model="numpy")
def _falsi(a, fa, b, fb):
    """The regula falsi point of the bracket [a, b], or its midpoint when rounding puts it outside."""
    c = b - fb * (b - a) / (fb - fa)
    return c if a < c < b else 0.5 * (a + b)


@njit(cache=True, inline="always", error_model="numpy")
def _illinois(a, fa, b, fb, c, r, side):
    """One Illinois update of the bracket [a, b] (fa, fb of opposite signs) by the trial (c, r).

    The end whose value has the sign of r moves to c; when the same end moves twice in a row
    the other end's value is halved, so the regula falsi does not stall.  Returns
    (a, fa, b, fb, side).
    """
    if (r > 0.0) == (fa > 0.0):
        return c, r, b, (0.5 * fb if side == 1 else fb), 1
    return a, (0.5 * fa if side == -1 else fa), c, r, -1


@njit(cache=True, inline="always", error_model="numpy")
def error_order(method):
    """Order of the error estimate of a stepper (the controller's exponent is -1/(order + 1))."""
    return ROS4_ERROR_ORDER if method == M_ROS4 else DOP853_ERROR_ORDER


@njit(cache=True, error_model="numpy")
def _dp8_error(qs, K, h, y0, y1, rtol, atol):
    """Hairer's combined 5th/3rd-order error norm of a DOP853 step (``K``: the 13 stage rates)."""
    e5 = 0.0
    e3 = 0.0
    n = 0
    for i in range(3):
        if qs and i == 1:
            continue
        a5 = 0.0
        a3 = 0.0
        for j in range(DOP853_STAGES + 1):
            a5 += DOP853_E5[j] * K[j, i]
            a3 += DOP853_E3[j] * K[j, i]
        sc = atol[i] + rtol * max(abs(y0[i]), abs(y1[i]))
        e5 += (a5 / sc) ** 2
        e3 += (a3 / sc) ** 2
        n += 1
    if e5 == 0.0 and e3 == 0.0:
        return 0.0
    return abs(h) * e5 / math.sqrt((e5 + 0.01 * e3) * n)


@njit(cache=True, error_model="numpy")
def dp8_step(par, qs, coupled, V, s, v, z, f0, h, rtol, atol, K):
    """One Dormand-Prince 8(5,3) step of the sliding field from (s, v, z) with rates ``f0``.

    ``K`` is a (13, 3) workspace (the stage rates).  Returns (s1, v1, z1, f1, err, n_rhs,
    n_jac, n_lu): the new state (quasi-static: v1 = v_qs(s1, z1)), its rates (the next
    step's first stage), the error norm and the counts (12 field evaluations).
    """
    K[0, 0] = f0[0]
    K[0, 1] = f0[1]
    K[0, 2] = f0[2]
    for i in range(1, DOP853_STAGES):
        ds, dv, dz = _weighted(K, DOP853_A[i], i)
        k_s, k_v, k_z = rhs(par, qs, coupled, V, s + h * ds, v + h * dv, z + h * dz)
        K[i, 0] = k_s
        K[i, 1] = k_v
        K[i, 2] = k_z
    ds, dv, dz = _weighted(K, DOP853_B, DOP853_STAGES)
    s1 = s + h * ds
    z1 = z + h * dz
    v1 = v_qs(par, s1, z1) if qs else v + h * dv
    f1 = rates_spec(par, qs, coupled, V, s1, v1, z1)
    K[DOP853_STAGES, 0] = f1[0]
    K[DOP853_STAGES, 1] = f1[1]
    K[DOP853_STAGES, 2] = f1[2]
    err = _dp8_error(qs, K, h, (s, v, z), (s1, v1, z1), rtol, atol)
    return s1, v1, z1, f1, err, 12.0, 0.0, 0.0


@njit(cache=True, error_model="numpy")
def astep(method, par, qs, coupled, V, s, v, z, f0, h, rtol, atol, K):
    """One step of the stepper ``method`` (``M_DP8`` or ``M_ROS4``): (s1, v1, z1, f1, err, n_rhs, n_jac, n_lu)."""
    if method == M_ROS4:
        s1, v1, z1, f1, err, n_rhs, n_jac, n_lu = ros4_step(par, qs, coupled, V, s, v, z, f0, h, rtol, atol)
        return s1, v1, z1, f1, err, float(n_rhs), float(n_jac), float(n_lu)
    return dp8_step(par, qs, coupled, V, s, v, z, f0, h, rtol, atol, K)


@njit(cache=True, inline="always", error_model="numpy")
def _sub(method, par, qs, coupled, V, y0, f0, tau, rtol, atol, K, st):
    """The continuous solution at tau inside an accepted step: a sub-step of length tau from y0.

    Returns (s, v, z, f) and counts the work in the statistics ``st``.
    """
    s, v, z, f, _, n_rhs, n_jac, n_lu = astep(method, par, qs, coupled, V, y0[0], y0[1], y0[2], f0, tau, rtol,
                                              atol, K)
    st[S_RHS] += n_rhs
    st[S_JAC] += n_jac
    st[S_LU] += n_lu
    st[S_SUB] += 1.0
    return s, v, z, f


@njit(cache=True, error_model="numpy")
def a_initial_step(method, par, qs, coupled, V, s, v, z, f0, span, h_max, rtol, atol, st):
    """First step of a sliding phase (Hairer, Norsett & Wanner I, Sec. II.4, as scipy's ``select_initial_step``)."""
    y = (s, v, z)
    d0 = 0.0
    d1 = 0.0
    n = 0
    for i in range(3):
        if qs and i == 1:
            continue
        sc = atol[i] + rtol * abs(y[i])
        d0 += (y[i] / sc) ** 2
        d1 += (f0[i] / sc) ** 2
        n += 1
    d0 = math.sqrt(d0 / n)
    d1 = math.sqrt(d1 / n)
    h0 = 1e-6 if (d0 < 1e-5 or d1 < 1e-5) else 0.01 * d0 / d1
    h0 = min(h0, span)
    s1, z1 = s + h0 * f0[0], z + h0 * f0[2]
    v1 = v_qs(par, s1, z1) if qs else v + h0 * f0[1]
    f1 = rates_spec(par, qs, coupled, V, s1, v1, z1)
    st[S_RHS] += 1.0
    d2 = 0.0
    for i in range(3):
        if qs and i == 1:
            continue
        sc = atol[i] + rtol * abs(y[i])
        d2 += ((f1[i] - f0[i]) / sc) ** 2
    d2 = math.sqrt(d2 / n) / h0
    if d1 <= 1e-15 and d2 <= 1e-15:
        h1 = max(1e-6, h0 * 1e-3)
    else:
        h1 = (0.01 / max(d1, d2)) ** (1.0 / (error_order(method) + 1.0))
    return min(100.0 * h0, h1, span, h_max)


@njit(cache=True, error_model="numpy")
def a_stick_time(method, par, qs, coupled, V, y0, f0, b, yb, fb_rates, vtol, rtol, atol, K, st):
    """v = 0 inside (0, b] of an accepted sliding step from y0 (v > 0) to its state yb at b (v <= 0).

    Illinois regula falsi on v of the sub-steps, to ``|v| <= vtol`` or a collapsed bracket.
    Returns (tau, s, v_residual, z, rates): the best point found.
    """
    a = 0.0
    fa = y0[1]
    fb = yb[1]
    if fa <= 0.0:
        return 0.0, y0[0], fa, y0[2], f0
    best_t, best_s, best_v, best_z, best_f = b, yb[0], yb[1], yb[2], fb_rates
    side = 0
    for _ in range(MAX_ITER):
        if abs(best_v) <= vtol or b - a <= BRACKET_RTOL * (abs(b) + abs(a)):
            break
        c = _falsi(a, fa, b, fb)
        sc, vc, zc, f = _sub(method, par, qs, coupled, V, y0, f0, c, rtol, atol, K, st)
        if abs(vc) < abs(best_v) or (vc <= 0.0 and best_v > 0.0):
            best_t, best_s, best_v, best_z, best_f = c, sc, vc, zc, f
        a, fa, b, fb, side = _illinois(a, fa, b, fb, c, vc, side)
    return best_t, best_s, best_v, best_z, best_f


@njit(cache=True, error_model="numpy")
def a_extremum(method, par, qs, coupled, V, i, y0, f0, h, y1, f1, rtol, atol, K, st):
    """The extremum of component i inside an accepted step whose rate of i turns: (tau, s, v, z).

    First guess: the extremum of the step's cubic Hermite interpolant.  When its excursion beyond
    the step's ends is within ``EXCURSION_SCALES`` error scales ``atol_i + rtol |y_i|``, the guess
    is kept (its value is then within the tolerance; near a stable fixed point the rates are
    round-off or the alternation of an explicit method at its stability bound, which sub-steps
    would only resolve as noise).  Otherwise the root of the rate of i along the sub-steps, by Illinois regula
    falsi from the guess, to ``EXT_RTOL`` h.  A rate exactly 0 at the end puts the extremum there.
    """
    if f1[i] == 0.0:
        return h, y1[0], y1[1], y1[2]
    th = _extremum_theta(par, qs, i, y0, y1, f0, f1, h)
    s, v, z = hermite_state(par, qs, y0, y1, f0, f1, h, th)
    y_h = (s, v, z)[i]
    excursion = y_h - max(y0[i], y1[i]) if f0[i] > 0.0 else min(y0[i], y1[i]) - y_h
    if excursion <= EXCURSION_SCALES * (atol[i] + rtol * max(abs(y0[i]), abs(y1[i]))):
        return th * h, s, v, z
    a = 0.0
    fa = f0[i]
    b = h
    fb = f1[i]
    best_t, best_s, best_v, best_z, best_r = h, y1[0], y1[1], y1[2], abs(f1[i])
    side = 0
    c = th * h if 0.0 < th < 1.0 else 0.5 * h
    for _ in range(EXT_MAX_ITER):
        sc, vc, zc, f = _sub(method, par, qs, coupled, V, y0, f0, c, rtol, atol, K, st)
        r = f[i]
        if abs(r) < best_r:
            best_t, best_s, best_v, best_z, best_r = c, sc, vc, zc, abs(r)
        if r == 0.0:
            break
        a, fa, b, fb, side = _illinois(a, fa, b, fb, c, r, side)
        if b - a <= EXT_RTOL * h:
            break
        c = _falsi(a, fa, b, fb)
    return best_t, best_s, best_v, best_z


#: "no located minimum of v" for :func:`a_piece_extrema`
NO_VMIN = (-1.0, 0.0, 0.0, 0.0)


@njit(cache=True, error_model="numpy")
def a_piece_extrema(method, par, qs, coupled, V, t0, y0, f0, h, y1, f1, rtol, atol, K, st, xb, n, vmin):
    """Rows of the extrema of s, v, z inside the piece [t0, t0 + h] of an accepted step; returns the row count.

    ``vmin = (tau, s, v, z)`` is the minimum of v already located in this piece (by
    :func:`a_graze`), reused as its row; ``NO_VMIN`` (tau < 0) when there is none.
    """
    for i in range(3):
        if turns(f0[i], f1[i]):
            if i == VAR_V and vmin[0] >= 0.0:
                tau, s, v, z = vmin
            else:
                tau, s, v, z = a_extremum(method, par, qs, coupled, V, i, y0, f0, h, y1, f1, rtol, atol, K, st)
            n = _row(xb, n, t0 + tau, s, v, z, i, EXT_MIN if f0[i] < 0.0 else EXT_MAX)
    return n


@njit(cache=True, error_model="numpy")
def a_graze(method, par, qs, coupled, V, y0, f0, h, y1, f1, rtol, atol, K, st):
    """A minimum of v at or below 0 inside a step whose ends have v > 0: (tau, s, v, z, rates, vmin), tau = -1 if none.

    ``vmin`` is the minimum of v located on the way (``NO_VMIN`` if the rates did not call for
    one): a minimum above 0 is an ordinary extremum of the step, not to be located again.
    """
    if not (y0[1] > 0.0 and y1[1] > 0.0 and f0[1] < 0.0 and f1[1] > 0.0):
        return -1.0, y1[0], y1[1], y1[2], f1, NO_VMIN
    tau, s, v, z = a_extremum(method, par, qs, coupled, V, VAR_V, y0, f0, h, y1, f1, rtol, atol, K, st)
    if v > 0.0:
        return -1.0, y1[0], y1[1], y1[2], f1, (tau, s, v, z)
    return tau, s, v, z, rates_spec(par, qs, coupled, V, s, v, z), NO_VMIN


@njit(cache=True, error_model="numpy")
def a_after_step(method, par, qs, stick, coupled, V, t, y0, f0, h, y1, f1, vtol, rtol, atol, K, st, xl):
    """The events and extrema of an accepted sliding step [t, t + h] from y0 to y1.

    Returns (tau, s, v, z, f, f_ok, sticks, residual, n_rows): the time slid (h, or the located
    v = 0), the state there (v = 0 or the tie rule's v when it stopped at v = 0), its rates
    (valid iff ``f_ok``), whether the slider sticks, the velocity residual of the located
    v = 0, and the extremum rows written to ``xl``.
    """
    tg, vmin = -1.0, NO_VMIN
    yb, fb = y1, f1
    if stick and y1[1] > 0.0:
        tg, sg, vg, zg, fg, vmin = a_graze(method, par, qs, coupled, V, y0, f0, h, y1, f1, rtol, atol, K, st)
        yb, fb = (sg, vg, zg), fg
    if (not stick) or (y1[1] > 0.0 and tg < 0.0):
        nx = a_piece_extrema(method, par, qs, coupled, V, t, y0, f0, h, y1, f1, rtol, atol, K, st, xl, 0, vmin) \
            if has_extremum(f0, f1) else 0
        return h, y1[0], y1[1], y1[2], f1, True, False, 0.0, nx
    tb = h if tg < 0.0 else tg
    tau, s, v, z, f = a_stick_time(method, par, qs, coupled, V, y0, f0, tb, yb, fb, vtol, rtol, atol, K, st)
    nx = 0
    if tau > 0.0:
        nx = a_piece_extrema(method, par, qs, coupled, V, t, y0, f0, tau, (s, v, z), f, rtol, atol, K, st, xl, 0,
                             NO_VMIN)
    stay, v_on = _keeps_sliding(par, qs, coupled, V, s, z, tau)
    return tau, s, v_on, z, f, False, not stay, v, nx


@njit(cache=True, inline="always", error_model="numpy")
def _controller(err, order, rejected):
    """Factor of the next step size after an accepted step with error ``err`` (scipy's rule)."""
    if err == 0.0:
        factor = MAX_FACTOR
    else:
        factor = min(MAX_FACTOR, SAFETY * err ** (-1.0 / (order + 1.0)))
    return min(1.0, factor) if rejected else factor


@njit(cache=True, error_model="numpy")
def a_slide(method, par, qs, stick, coupled, V, t, tb, s, v, z, f0, h, h_max, rejected, vtol, rtol, atol, K, st,
            xl):
    """Attempt one sliding step from t (at most to the boundary tb) and, if accepted, its events and extrema.

    Returns (accepted, t, s, v, z, f, f_ok, sticks, residual, h_next, rejected, n_rows, status).
    A rejected step (error norm > 1, or a non-finite trial state) leaves the state and shrinks h;
    a step size below ``H_MIN_ULP`` ulp of t stops the run (``ST_SOLVER_FAILED``, or
    ``ST_NONFINITE`` when the trials were not finite).
    """
    rem = tb - t
    hh = min(h, h_max)
    to_b = hh >= rem
    if to_b:
        hh = rem
    s1, v1, z1, f1, err, n_rhs, n_jac, n_lu = astep(method, par, qs, coupled, V, s, v, z, f0, hh, rtol, atol, K)
    st[S_RHS] += n_rhs
    st[S_JAC] += n_jac
    st[S_LU] += n_lu
    finite = math.isfinite(err) and math.isfinite(s1) and math.isfinite(v1) and math.isfinite(z1)
    order = error_order(method)
    if not (finite and err <= 1.0):
        st[S_REJ] += 1.0
        factor = MIN_FACTOR if not finite else max(MIN_FACTOR, SAFETY * err ** (-1.0 / (order + 1.0)))
        h_next = hh * factor
        status = OK
        if h_next < H_MIN_ULP * np.spacing(max(abs(t), 1e-300)):
            status = ST_SOLVER_FAILED if finite else ST_NONFINITE
        return False, t, s, v, z, f0, True, False, 0.0, h_next, True, 0, status
    st[S_STEPS] += 1.0
    h_next = hh * _controller(err, order, rejected)
    if to_b:
        h_next = max(h_next, min(h, h_max))
    tau, s2, v2, z2, f2, f_ok, sticks, residual, nx = a_after_step(
        method, par, qs, stick, coupled, V, t, (s, v, z), f0, hh, (s1, v1, z1), f1, vtol, rtol, atol, K, st, xl)
    t_new = tb if (to_b and tau == hh) else t + tau
    return True, t_new, s2, v2, z2, f2, f_ok, sticks, residual, h_next, False, nx, OK


@njit(cache=True, error_model="numpy")
def a_sample(method, par, qs, coupled, V, phase, t0, y0, f0, t1, y1, phase1, t_eval, ie, out_t, out_y, out_ph, n_out,
             rtol, atol, K, st):
    """Write the requested output times in (t0, t1] of the piece just taken; returns (n_out, ie).

    The piece started at t0 in ``phase`` from y0 (rates f0 when sliding) and ended at t1 in
    y1, ``phase1``: a sliding piece is sampled on its sub-steps from y0, a stuck or held
    piece on its closed form, so the samples do not depend on where the steps end.
    """
    while ie < t_eval.shape[0] and t_eval[ie] <= t1:
        te = t_eval[ie]
        if te == t1:
            s, v, z, ph = y1[0], y1[1], y1[2], phase1
        elif phase == SLIDE:
            s, v, z, _ = _sub(method, par, qs, coupled, V, y0, f0, te - t0, rtol, atol, K, st)
            ph = SLIDE
        else:
            s, z = stuck_state(par, coupled, V if phase == STUCK else 0.0, y0[0], y0[2], te - t0)
            v, ph = y0[1], phase
        n_out = _emit(out_t, out_y, out_ph, n_out, te, s, v, z, ph)
        ie += 1
    return n_out, ie


@njit(cache=True, error_model="numpy")
def run_adaptive(method, par_a, qs, stick, coupled, y0, phase0, t_end, rtol, atol_a, h_max, seg_t, seg_V, hold_from,
                 t_eval, cap_out, cap_ev, max_steps, vtol, cap_x):
    """Integrate one trajectory with the adaptive stepper ``method`` and located events and extrema.

    Arguments and results as :func:`run_traj` (``rtol``, ``atol_a`` per (s, v, z) and the
    largest step ``h_max`` instead of the fixed step), except that without ``t_eval`` every
    accepted step and every event is an output sample (``cap_out`` samples at most: status
    ``ERR_EVBUF`` when full) and the requested times are sampled inside the pieces
    (:func:`a_sample`), not made step ends; the statistics are ``[n_steps, n_rhs, n_rejected, n_jac,
    n_lu, n_substeps]`` (:data:`S_STEPS` ...).
    """
    par = coef(par_a)
    atol = (atol_a[0], atol_a[1], atol_a[2])
    rate, s, v, z, phase, t = stuck_rate(par, coupled), y0[0], y0[1], y0[2], phase0, 0.0
    out_t, out_y, out_ph, n_out, ie = _initial_output(cap_out, t_eval, s, v, z, phase)
    ev_t, ev_k, ev_y, ev_r = _event_buffers(cap_ev)
    xl, xg = np.empty((_XLOC, N_XCOLS)), np.empty((max(cap_x, 2), N_XCOLS))
    n_x, _ = _append_boundary(xg, 0, 0.0, s, v, z, OK)
    st = np.zeros(N_STATS)
    K = np.empty((DOP853_STAGES + 1, 3))
    n_ev, status, iseg, V, held = 0, OK, 0, seg_V[0], phase == HOLD
    f0, f_ok, h, rejected, still = (0.0, 0.0, 0.0), False, -1.0, False, 0
    f_prev = f0
    no_eval = np.empty(0)  # output times are sampled on the pieces, never step ends
    tb = _next_boundary(t_end, seg_t, iseg, held, hold_from, no_eval, 0)
    while t < t_end:
        t_prev, y_prev, ph_prev, V_prev, kind, nx, sample = t, (s, v, z), phase, V, -1, 0, True
        if phase == SLIDE:
            if st[S_STEPS] >= max_steps:
                break
            if not f_ok:
                f0, f_ok = rates_spec(par, qs, coupled, V, s, v, z), True
                st[S_RHS] += 1.0
            f_prev = f0
            if h <= 0.0:
                h = a_initial_step(method, par, qs, coupled, V, s, v, z, f0, t_end - t, h_max, rtol, atol, st)
            accepted, t, s, v, z, f0, f_ok, sticks, residual, h, rejected, nx, status = a_slide(
                method, par, qs, stick, coupled, V, t, tb, s, v, z, f0, h, h_max, rejected, vtol, rtol, atol, K, st,
                xl)
            if status != OK:
                break
            sample = accepted
            if sticks:
                kind, phase, v, f_ok, h = EV_STICK, STUCK, 0.0, False, -1.0
        elif phase == STUCK:
            tau, s, v, z, released, nx = _stuck_until_release(par, qs, coupled, V, s, v, z, tb - t, t, xl, 0)
            t = t + tau if released else tb
            if released:
                kind, phase, residual, f_ok, h = EV_SLIP, SLIDE, g_static(par, s, z), False, -1.0
        else:  # held: s, v fixed, z relaxes in closed form
            nx = stuck_extrema(par, coupled, 0.0, t, s, z, tb - t, math.exp(rate * (tb - t)), xl, 0)
            _, z = stuck_state(par, coupled, 0.0, s, z, tb - t)
            t = tb
        n_x, status = _append_rows(xg, n_x, xl, nx, status)
        if kind >= 0:
            still = still + 1 if t == t_prev else 0
            if still > _CHATTER:
                status = ERR_CHATTER
            elif n_ev >= cap_ev:
                status = ERR_EVBUF
            else:
                v_event = 0.0 if kind == EV_STICK else v
                n_ev = _record(ev_t, ev_k, ev_y, ev_r, n_ev, t, kind, s, v_event, z, residual)
                n_x, status = _append_boundary(xg, n_x, t, s, v_event, z, status)
        status = _finite_status(s, v, z) if status == OK else status
        if status != OK:
            break
        if t >= tb:
            t, drive = tb, (iseg, held)
            iseg, V, held, phase, v, n_ev, status, _, _, tb = _cross_boundary(
                t, t_end, seg_t, seg_V, iseg, V, held, hold_from, no_eval, 0, phase, s, v, z, ev_t, ev_k, ev_y, ev_r,
                n_ev)
            if drive != (iseg, held):  # a drive change or the hold: a phase boundary, a fresh step
                f_ok, h = False, -1.0
                n_x, status = _append_boundary(xg, n_x, t, s, v, z, status)
            if status != OK:
                break
        if t_eval.shape[0] > 0:
            if sample:
                n_out, ie = a_sample(method, par, qs, coupled, V_prev, ph_prev, t_prev, y_prev, f_prev, t, (s, v, z),
                                     phase, t_eval, ie, out_t, out_y, out_ph, n_out, rtol, atol, K, st)
        elif sample:
            if n_out >= cap_out:
                status = ERR_EVBUF
                break
            n_out = _emit(out_t, out_y, out_ph, n_out, t, s, v, z, phase)
    if status == OK and t < t_end:
        status = ERR_MAXSTEPS
    n_x, status = _append_boundary(xg, n_x, t, s, v, z, status)
    return (out_t, out_y, out_ph, n_out, ev_t, ev_k, ev_y, ev_r, n_ev, st, status, t, np.array([s, v, z]), xg, n_x)


# --------------------------------------------------------------------------- batches of points
@njit(cache=True, error_model="numpy")
def a_level_time(method, par, qs, coupled, V, level, y0, f0, h, y1, rtol, atol, K, st):
    """The time in (0, h] where v crosses ``level`` upwards inside an accepted step (v0 < level <= v1).

    Illinois regula falsi on v of the sub-steps, to a collapsed bracket or ``EXT_MAX_ITER`` trials.
    """
    a = 0.0
    fa = y0[1] - level
    b = h
    fb = y1[1] - level
    side = 0
    for _ in range(EXT_MAX_ITER):
        if fb == 0.0 or b - a <= EXT_RTOL * h:
            break
        c = _falsi(a, fa, b, fb)
        _, vc, _, _ = _sub(method, par, qs, coupled, V, y0, f0, c, rtol, atol, K, st)
        if vc == level:
            return c
        a, fa, b, fb, side = _illinois(a, fa, b, fb, c, vc - level, side)
    return b


@njit(cache=True, error_model="numpy")
def _a_window_edges(acc, method, par, qs, coupled, V, phase, t0, y0, f0, t1, t_tr, t_mid, rtol, atol, K, st):
    """Count the states at the window's start t_tr and middle t_mid when they fall inside the piece (t0, t1).

    A sliding piece is evaluated on the method's own continuous solution, a sub-step from its
    start (what ``simulate`` returns for these output times); a stuck one in closed form.  (A
    cubic Hermite interpolant of a long implicit step near a stable fixed point can be off by
    many error scales: rates of the stiff field at slightly-off states are large.)
    """
    for tx in (t_tr, t_mid):
        if t0 < tx < t1:
            if phase == SLIDE:
                s, v, z, _ = _sub(method, par, qs, coupled, V, y0, f0, tx - t0, rtol, atol, K, st)
            else:
                s, z = stuck_state(par, coupled, V, y0[0], y0[2], tx - t0)
                v = 0.0
            _window_point(acc, tx, s, v, z, t_tr, t_mid)


@njit(cache=True, error_model="numpy")
def _a_window_piece(acc, method, par, qs, coupled, V, ph0, t0, y0, f0, t1, y1, kind, xl, nx, t_tr, t_mid, rtol,
                    atol, K, st):
    """Count the piece (t0, t1] just taken in the window: its rows, its end, its event, its edges, its v = V crossing.

    The state at the piece's end is counted too (an adaptive step may be longer than an
    oscillation that has decayed below the tolerance, whose extrema it does not resolve).  A
    piece holding an event and a window edge does not count the edge (as :func:`_one_point`).
    """
    for j in range(nx):
        _window_point(acc, xl[j, X_T], xl[j, X_S], xl[j, X_V], xl[j, X_Z], t_tr, t_mid)
    if kind < 0:
        _window_point(acc, t1, y1[0], y1[1], y1[2], t_tr, t_mid)
    if kind >= 0:
        _window_point(acc, t1, y1[0], 0.0 if kind == EV_STICK else y1[1], y1[2], t_tr, t_mid)
        if t1 >= t_mid:
            acc[A_REST] = 1.0
        _count(acc, A_SLIPS if kind == EV_SLIP else A_STICKS, t1)
    if kind < 0:
        _a_window_edges(acc, method, par, qs, coupled, V, ph0, t0, y0, f0, t1, t_tr, t_mid, rtol, atol, K, st)
    if ph0 == SLIDE and kind < 0 and t0 >= t_tr and y0[1] < V <= y1[1]:
        tau = a_level_time(method, par, qs, coupled, V, V, y0, f0, t1 - t0, y1, rtol, atol, K, st)
        _count(acc, A_UPS, t0 + tau)


@njit(cache=True, error_model="numpy")
def _one_point_adaptive(method, par_a, qs, stick, coupled, y0, phase0, t_end, rtol, atol_a, t_tr, vtol, max_steps,
                        res):
    """Integrate one point with the adaptive stepper ``method`` and write its window measurements to ``res``.

    The trajectory is that of :func:`run_adaptive` with a constant drive; the measurements are
    those of :func:`_one_point` (columns ``R_*``, :func:`_measure`), taken on the method's
    continuous solution: the located extrema and events, every step's end, the states at t_tr,
    t_mid (sub-steps) and t_end, the upward crossings of v through V located on the sub-steps.  ``R_NSTEPS`` counts the
    accepted steps.
    """
    par = coef(par_a)
    atol = (atol_a[0], atol_a[1], atol_a[2])
    K = np.empty((DOP853_STAGES + 1, 3))
    st = np.zeros(N_STATS)
    xl = np.empty((_XLOC, N_XCOLS))
    s, v, z, phase, t, V = y0[0], y0[1], y0[2], phase0, 0.0, drive_velocity(par)
    t_mid = 0.5 * (t_tr + t_end)
    acc = _window_start(y0, phase0, t_tr, t_mid)
    status, f0, f_ok, h, rejected, still = OK, (0.0, 0.0, 0.0), False, -1.0, False, 0
    f_prev, t_stuck, rest_late = f0, 0.0, False
    while t < t_end:
        t_prev, y_prev, ph_prev, kind, nx, moved = t, (s, v, z), phase, -1, 0, True
        if phase == SLIDE:
            if st[S_STEPS] >= max_steps:
                break
            if not f_ok:
                f0, f_ok = rates_spec(par, qs, coupled, V, s, v, z), True
            f_prev = f0
            if h <= 0.0:
                h = a_initial_step(method, par, qs, coupled, V, s, v, z, f0, t_end - t, np.inf, rtol, atol, st)
            moved, t, s, v, z, f0, f_ok, sticks, _, h, rejected, nx, status = a_slide(
                method, par, qs, stick, coupled, V, t, t_end, s, v, z, f0, h, np.inf, rejected, vtol, rtol, atol, K,
                st, xl)
            if status != OK:
                break
            if sticks:
                kind, phase, v, f_ok, h = EV_STICK, STUCK, 0.0, False, -1.0
        else:
            tau, s, v, z, released, nx = _stuck_until_release(par, qs, coupled, V, s, v, z, t_end - t, t, xl, 0)
            t = t + tau if released else t_end
            t_stuck += max(0.0, t - max(t_prev, t_tr))
            if released:
                kind, phase, f_ok, h = EV_SLIP, SLIDE, False, -1.0
        if kind >= 0:
            still = still + 1 if t == t_prev else 0
            if still > _CHATTER:
                status = ERR_CHATTER
        status = _finite_status(s, v, z) if status == OK else status
        if status != OK:
            break
        if moved and t >= t_tr:
            _a_window_piece(acc, method, par, qs, coupled, V, ph_prev, t_prev, y_prev, f_prev, t, (s, v, z), kind,
                            xl, nx, t_tr, t_mid, rtol, atol, K, st)
            if t >= t_mid and phase != SLIDE:
                rest_late = True
    _finish_point(res, status, st[S_STEPS], t, s, v, z, par, acc, t_stuck, rest_late, t_tr, t_mid, t_end)


@njit(cache=True, parallel=True, error_model="numpy")
def run_batch_adaptive(method, pars, qs, stick, coupled, y0s, phases, t_ends, rtols, atols, t_trs, vtols, max_steps,
                       order):
    """Summaries of N points in parallel with the adaptive stepper ``method`` (as :func:`run_batch`).

    ``rtols`` per point and ``atols`` (N, 3) per point and component replace the RK4 steps.
    """
    n = pars.shape[0]
    res = np.empty((n, N_SUMMARY))
    for j in prange(n):
        i = order[j]
        _one_point_adaptive(method, pars[i], qs[i], stick, coupled[i], y0s[i], phases[i], t_ends[i], rtols[i],
                            atols[i], t_trs[i], vtols[i], max_steps, res[i])
    return res
