"""Compiled sensitivities of the hybrid stick-slip flow (pasted after the other templates).

This source is part of every generated kernel module (see
:data:`granfric.simulation.codegen.TEMPLATE_MODULES`).  It uses the model
section's names (``rhs``, ``jac``, ``g_static``, ``stuck_state``,
``stuck_rate``, ``drive_velocity``, ``coef``), the RK4 template's stuck-phase
pieces (``release_time``, ``_stuck_convex``, ``_keeps_sliding``,
``rates_spec``) and the adaptive template's step machinery (``a_initial_step``,
``a_graze``, ``a_stick_time``, ``_controller``, ``_dp8_error``).

:func:`sens_run` integrates the inertial hybrid system with a constant drive
as :func:`run_adaptive` does with ``M_DP8`` (same initial step, controller,
stick location on the method's sub-steps, tie rule, exact stuck phase and
release), and carries along the state transition matrix ``Phi = dy(t)/dy(0)``:

sliding
    DOP853 on the augmented system ``dy/dt = f(y)``, ``dPhi/dt = J(y) Phi``
    (``J``: the generated ``jac``), the error control on both y and Phi
    (:func:`_sens_error`); the y part of a step is arithmetically that of
    ``dp8_step``, the steps are those of ``run_adaptive`` or shorter.
stick (v = 0 reached from above, the tie rule says stuck)
    ``S = I + (f+ - f-) e_v^T / (e_v . f-)``, with f- the sliding field at the
    located state, f+ = (V, 0, G(s, 0, z)) the stuck field: ``S`` zeroes the v row.
stuck
    closed form: ``ds/dt = V``, ``dv/dt = 0``, ``dz/dt = c z + a s + b`` gives
    ``Phi_stuck(tau) = [[1, 0, 0], [0, 0, 0], [a (e^{c tau} - 1)/c, 0, e^{c tau}]]``
    (``a`` = ``jac`` entry (2, 0) at v = 0, ``c`` = ``stuck_rate``).  Its v column is 0:
    the stuck flow does not depend on v (v is pinned at 0), so a stuck start has
    ``dy/dv0 = 0`` and after a stick the v row of the incoming matrix is 0 anyway.
release (g = k s - F(z, 0) crosses 0 upwards)
    ``S = I + (f_slide - f_stuck) grad(g)^T / (grad(g) . f_stuck)``.  The formula is
    invariant to scaling grad(g), and ``jac`` at v = 0 gives ``grad(dv/dt) =
    (k/m, 0, -F_z/m) = grad(g)/m`` (entries (1, 0), (1, 2)), used as it is (no finite
    differences, no new generated function).  As ``f_slide - f_stuck = (0, g/m, 0)``
    with g = 0 at the release, this ``S`` is the identity up to the located residual.
"""
# ruff: noqa: F821
import math

import numpy as np
from numba import njit

from granfric.simulation.codes import (
    EV_SLIP,
    EV_STICK,
    SLIDE,
    ST_CHATTER,
    ST_MAXSTEPS,
    ST_NONFINITE,
    ST_OK,
    ST_SOLVER_FAILED,
    STUCK,
)
from granfric.simulation.tableaus import DOP853_A, DOP853_B, DOP853_E3, DOP853_E5, DOP853_ERROR_ORDER, DOP853_STAGES

#: most accepted steps of :func:`sens_run` before it stops (status ``ST_MAXSTEPS``)
SENS_MAX_STEPS = 100_000_000
#: most consecutive events without progress in time before declaring chattering
SENS_CHATTER = 64
#: initial capacity of the event buffers of :func:`sens_run` (doubled when full)
SENS_EV_CAP = 16


@njit(cache=True, inline="always", error_model="numpy")
def _sens_jp(J, P, KP, i):
    """Row i of the stage workspace ``KP`` (9 entries, row-major) = J P, J a row-major 9-tuple, P (3, 3)."""
    for r in range(3):
        for c in range(3):
            KP[i, 3 * r + c] = J[3 * r] * P[0, c] + J[3 * r + 1] * P[1, c] + J[3 * r + 2] * P[2, c]


@njit(cache=True, inline="always", error_model="numpy")
def _sens_mm(A, B, out):
    """``out = A B`` for (3, 3) arrays (``out`` must not be B)."""
    for r in range(3):
        for c in range(3):
            out[r, c] = A[r, 0] * B[0, c] + A[r, 1] * B[1, c] + A[r, 2] * B[2, c]


@njit(cache=True, error_model="numpy")
def sens_dp8_step(par, coupled, V, s, v, z, P, f0, h, rtol, atol, K, KP, PS, P1):
    """One DOP853 step of the inertial sliding field and of its variational equation dPhi/dt = J Phi.

    The y part is that of :func:`dp8_step` (``qs`` false).  ``K`` (13, 3), ``KP`` (13, 9) and
    ``PS`` (3, 3) are workspaces; Phi at the end of the step is written to ``P1``.  Returns
    (s1, v1, z1, f1, err): the error norm of :func:`_sens_error`, on y and Phi.
    """
    K[0, 0] = f0[0]
    K[0, 1] = f0[1]
    K[0, 2] = f0[2]
    _sens_jp(jac(par, False, coupled, V, s, v, z), P, KP, 0)
    for i in range(1, DOP853_STAGES):
        ds, dv, dz = _weighted(K, DOP853_A[i], i)
        for r in range(3):
            for c in range(3):
                acc = 0.0
                for j in range(i):
                    acc += DOP853_A[i, j] * KP[j, 3 * r + c]
                PS[r, c] = P[r, c] + h * acc
        si, vi, zi = s + h * ds, v + h * dv, z + h * dz
        k_s, k_v, k_z = rhs(par, False, coupled, V, si, vi, zi)
        K[i, 0] = k_s
        K[i, 1] = k_v
        K[i, 2] = k_z
        _sens_jp(jac(par, False, coupled, V, si, vi, zi), PS, KP, i)
    ds, dv, dz = _weighted(K, DOP853_B, DOP853_STAGES)
    for r in range(3):
        for c in range(3):
            acc = 0.0
            for j in range(DOP853_STAGES):
                acc += DOP853_B[j] * KP[j, 3 * r + c]
            P1[r, c] = P[r, c] + h * acc
    s1 = s + h * ds
    z1 = z + h * dz
    v1 = v + h * dv
    f1 = rates_spec(par, False, coupled, V, s1, v1, z1)
    K[DOP853_STAGES, 0] = f1[0]
    K[DOP853_STAGES, 1] = f1[1]
    K[DOP853_STAGES, 2] = f1[2]
    _sens_jp(jac(par, False, coupled, V, s1, v1, z1), P1, KP, DOP853_STAGES)
    err = _sens_error(K, KP, h, (s, v, z), (s1, v1, z1), P, P1, rtol, atol)
    return s1, v1, z1, f1, err


@njit(cache=True, error_model="numpy")
def _sens_error(K, KP, h, y0, y1, P0, P1, rtol, atol):
    """Hairer's combined 5th/3rd-order error norm of a DOP853 step over the 3 + 9 components of (y, Phi).

    The scale of y_i is ``atol_i + rtol max(|y0_i|, |y1_i|)`` (as :func:`_dp8_error`); that of
    Phi_ij = dy_i/dy0_j is ``rtol (atol_i/atol_j + max(|Phi0_ij|, |Phi1_ij|))``: the y0_j are
    measured in units of their scale atol_j/rtol (CVODES' sensitivity tolerances with
    ``pbar_j = atol_j/rtol``).  Controlling y alone leaves Phi inaccurate when the motion is
    small against |y| (near a fixed point the steps resolve y, not its deviations).
    """
    e5 = 0.0
    e3 = 0.0
    for i in range(12):
        a5 = 0.0
        a3 = 0.0
        for j in range(DOP853_STAGES + 1):
            kj = K[j, i] if i < 3 else KP[j, i - 3]
            a5 += DOP853_E5[j] * kj
            a3 += DOP853_E3[j] * kj
        if i < 3:
            sc = atol[i] + rtol * max(abs(y0[i]), abs(y1[i]))
        else:
            r = (i - 3) // 3
            c = (i - 3) % 3
            sc = rtol * (atol[r] / atol[c] + max(abs(P0[r, c]), abs(P1[r, c])))
        e5 += (a5 / sc) ** 2
        e3 += (a3 / sc) ** 2
    if e5 == 0.0 and e3 == 0.0:
        return 0.0
    return abs(h) * e5 / math.sqrt((e5 + 0.01 * e3) * 12.0)


@njit(cache=True, error_model="numpy")
def sens_saltation(f_minus, f_plus, n):
    """Saltation matrix ``S = I + (f+ - f-) n^T / (n . f-)`` (3, 3) of a switching surface with normal n.

    It maps a perturbation just before the event to one just after at the same time; by
    construction ``S f- = f+``.
    """
    den = n[0] * f_minus[0] + n[1] * f_minus[1] + n[2] * f_minus[2]
    S = np.eye(3)
    for r in range(3):
        d = (f_plus[r] - f_minus[r]) / den
        for c in range(3):
            S[r, c] += d * n[c]
    return S


@njit(cache=True, error_model="numpy")
def sens_stuck_stm(par, coupled, V, s, z, tau):
    """The state transition matrix (3, 3) of the stuck flow over tau from (s, z) (v = 0), in closed form.

    ``dz/dt = c z + a s + b`` (``a`` = ``jac`` (2, 0) at v = 0, ``c`` = ``stuck_rate``), s = s0 + V t.
    """
    a = jac(par, False, coupled, V, s, 0.0, z)[6]
    c = stuck_rate(par, coupled)
    ct = c * tau
    phi1 = tau if ct == 0.0 else math.expm1(ct) / c
    P = np.zeros((3, 3))
    P[0, 0] = 1.0
    P[2, 0] = a * phi1
    P[2, 2] = math.exp(ct)
    return P


@njit(cache=True, error_model="numpy")
def _sens_record(ev_t, ev_k, ev_y, sal, pieces, n, t, kind, y, S, Q, P_last):
    """Append an event to the buffers (doubled when full) and compose the matrix: ``P_last <- S Q P_last``.

    Records the time, the kind, the state y, the saltation S and the matrix Q of the piece that ends at the
    event (from the previous event).  Returns the buffers and the new count.
    """
    if n >= ev_t.shape[0]:
        cap = 2 * ev_t.shape[0]
        t2 = np.empty(cap)
        k2 = np.empty(cap, dtype=np.int64)
        s2 = np.empty((cap, 3, 3))
        q2 = np.empty((cap, 3, 3))
        y2 = np.empty((cap, 3))
        y2[:n] = ev_y[:n]
        t2[:n] = ev_t[:n]
        k2[:n] = ev_k[:n]
        s2[:n] = sal[:n]
        q2[:n] = pieces[:n]
        ev_t, ev_k, ev_y, sal, pieces = t2, k2, y2, s2, q2
    ev_t[n] = t
    ev_y[n, 0] = y[0]
    ev_y[n, 1] = y[1]
    ev_y[n, 2] = y[2]
    ev_k[n] = kind
    sal[n] = S
    pieces[n] = Q
    W = np.empty((3, 3))
    _sens_mm(Q, P_last, W)
    _sens_mm(S, W, P_last)
    return ev_t, ev_k, ev_y, sal, pieces, n + 1


@njit(cache=True, error_model="numpy")
def sens_run(par_a, coupled, y0, phase0, t_end, rtol, atol_a, vtol):
    """Integrate the inertial hybrid system from y0 over [0, t_end] with its state transition matrix.

    Parameters: the packed coefficients ``par_a``, the stress coupling flag, the start state
    ``y0 = (s, v, z)`` in ``phase0`` (``SLIDE`` with v > 0, or ``STUCK``: v is set to 0), the
    end time, the tolerances (``rtol``, ``atol_a`` per (s, v, z); error control on y and Phi,
    :func:`_sens_error`) and the velocity tolerance of the located stick.  The drive is
    ``drive_velocity(par)``.

    Returns (t, y, Phi, ev_t, ev_k, ev_y, sal, pieces, stats, status): the time reached, the
    state there, ``Phi = dy(t)/dy(0)`` (3, 3); the n event times, kinds (``EV_STICK``,
    ``EV_SLIP``), states (n, 3; a stick's v is the located residual) and saltation matrices
    ``sal`` (n, 3, 3); the matrices of the n + 1 smooth pieces (``pieces[i]`` from event i - 1
    to event i, the last one to t), so that ``Phi = pieces[n] sal[n-1] pieces[n-1] ... sal[0]
    pieces[0]``; the statistics ``[n_steps, n_rhs, n_rejected, n_jac, n_lu, n_substeps]``
    (:data:`S_STEPS` ...) and the status code.  The variational equation is integrated for the
    current piece's matrix (the identity after each event).
    """
    par = coef(par_a)
    atol = (atol_a[0], atol_a[1], atol_a[2])
    V = drive_velocity(par)
    s, v, z, phase, t = y0[0], y0[1], y0[2], phase0, 0.0
    if phase != SLIDE:
        phase, v = STUCK, 0.0
    P = np.eye(3)  # the matrix of the current piece, since the last event
    P_last = np.eye(3)  # the whole matrix up to the last event, its saltation included
    P1 = np.empty((3, 3))
    PS = np.empty((3, 3))
    Pe = np.empty((3, 3))
    K = np.empty((DOP853_STAGES + 1, 3))
    KP = np.empty((DOP853_STAGES + 1, 9))
    st = np.zeros(N_STATS)
    ev_t = np.empty(SENS_EV_CAP)
    ev_k = np.empty(SENS_EV_CAP, dtype=np.int64)
    ev_y = np.empty((SENS_EV_CAP, 3))
    sal = np.empty((SENS_EV_CAP, 3, 3))
    pieces = np.empty((SENS_EV_CAP, 3, 3))
    n_ev, status, h, rejected, f_ok, still = 0, ST_OK, -1.0, False, False, 0
    f0 = (0.0, 0.0, 0.0)
    while t < t_end:
        t_prev, kind = t, -1
        if phase == SLIDE:
            if st[S_STEPS] >= SENS_MAX_STEPS:
                break
            if not f_ok:
                f0, f_ok = rates_spec(par, False, coupled, V, s, v, z), True
                st[S_RHS] += 1.0
            if h <= 0.0:
                h = a_initial_step(M_DP8, par, False, coupled, V, s, v, z, f0, t_end - t, np.inf, rtol, atol, st)
            rem = t_end - t
            hh = h
            to_b = hh >= rem
            if to_b:
                hh = rem
            s1, v1, z1, f1, err = sens_dp8_step(par, coupled, V, s, v, z, P, f0, hh, rtol, atol, K, KP, PS, P1)
            st[S_RHS] += 12.0
            st[S_JAC] += 13.0
            finite = math.isfinite(err) and math.isfinite(s1) and math.isfinite(v1) and math.isfinite(z1)
            if not (finite and err <= 1.0):
                st[S_REJ] += 1.0
                factor = MIN_FACTOR if not finite else max(MIN_FACTOR, SAFETY * err ** (-1.0 / (DOP853_ERROR_ORDER
                                                                                                 + 1.0)))
                h = hh * factor
                rejected = True
                if h < H_MIN_ULP * np.spacing(max(abs(t), 1e-300)):
                    status = ST_NONFINITE if not finite else ST_SOLVER_FAILED
                    break
                continue
            st[S_STEPS] += 1.0
            h_next = hh * _controller(err, DOP853_ERROR_ORDER, rejected)
            if to_b:
                h_next = max(h_next, h)
            rejected = False
            ya, yb1 = (s, v, z), (s1, v1, z1)
            tg, yb, fb = -1.0, yb1, f1
            if v1 > 0.0:
                tg, sg, vg, zg, fg, _ = a_graze(M_DP8, par, False, coupled, V, ya, f0, hh, yb1, f1, rtol, atol, K,
                                                st)
                yb, fb = (sg, vg, zg), fg
            if v1 > 0.0 and tg < 0.0:
                t = t_end if to_b else t + hh
                s, v, z, f0 = s1, v1, z1, f1
                P[:, :] = P1
                h = h_next
            else:
                tb = hh if tg < 0.0 else tg
                tau, se, ve, ze, _ = a_stick_time(M_DP8, par, False, coupled, V, ya, f0, tb, yb, fb, vtol, rtol,
                                                   atol, K, st)
                if tau == hh:
                    Pe[:, :] = P1
                elif tau == 0.0:
                    Pe[:, :] = P
                else:
                    sens_dp8_step(par, coupled, V, s, v, z, P, f0, tau, rtol, atol, K, KP, PS, Pe)
                    st[S_RHS] += 12.0
                    st[S_JAC] += 13.0
                    st[S_SUB] += 1.0
                stay, v_on = _keeps_sliding(par, False, coupled, V, se, ze, tau)
                t = t_end if (to_b and tau == hh) else t + tau
                h = h_next
                f_ok = False
                if stay:
                    s, v, z = se, v_on, ze
                    P[:, :] = Pe
                else:
                    f_minus = rhs(par, False, coupled, V, se, ve, ze)
                    f_plus = (V, 0.0, rhs(par, False, coupled, V, se, 0.0, ze)[2])
                    st[S_RHS] += 2.0
                    S = sens_saltation(f_minus, f_plus, (0.0, 1.0, 0.0))
                    s, v, z = se, 0.0, ze
                    kind, phase, h = EV_STICK, STUCK, -1.0
                    ev_t, ev_k, ev_y, sal, pieces, n_ev = _sens_record(ev_t, ev_k, ev_y, sal, pieces, n_ev, t, kind,
                                                                       (se, ve, ze), S, Pe, P_last)
                    P[:, :] = np.eye(3)
        else:
            rem = t_end - t
            s2, z2 = stuck_state(par, coupled, V, s, z, rem)
            tr = -1.0
            if not (_stuck_convex(par, coupled, V, s, z) and g_static(par, s2, z2) <= 0.0):
                tr = release_time(par, coupled, V, s, z, rem)
            tau = tr if tr >= 0.0 else rem
            _sens_mm(sens_stuck_stm(par, coupled, V, s, z, tau), P.copy(), P)
            if tr < 0.0:
                s, z, t = s2, z2, t_end
            else:
                s, z = stuck_state(par, coupled, V, s, z, tr)
                t = t + tr
                f_stuck = (V, 0.0, rhs(par, False, coupled, V, s, 0.0, z)[2])
                f_slide = rhs(par, False, coupled, V, s, 0.0, z)
                J = jac(par, False, coupled, V, s, 0.0, z)
                st[S_RHS] += 2.0
                st[S_JAC] += 1.0
                S = sens_saltation(f_stuck, f_slide, (J[3], 0.0, J[5]))
                kind, phase, v, f_ok, h = EV_SLIP, SLIDE, 0.0, False, -1.0
                ev_t, ev_k, ev_y, sal, pieces, n_ev = _sens_record(ev_t, ev_k, ev_y, sal, pieces, n_ev, t, kind,
                                                                   (s, 0.0, z), S, P, P_last)
                P[:, :] = np.eye(3)
        if kind >= 0:
            still = still + 1 if t == t_prev else 0
            if still > SENS_CHATTER:
                status = ST_CHATTER
                break
        if not (math.isfinite(s) and math.isfinite(v) and math.isfinite(z)):
            status = ST_NONFINITE
            break
    if status == ST_OK and t < t_end:
        status = ST_MAXSTEPS
    Phi = np.empty((3, 3))
    _sens_mm(P, P_last, Phi)
    Q = np.empty((n_ev + 1, 3, 3))
    Q[:n_ev] = pieces[:n_ev]
    Q[n_ev] = P
    return (t, np.array([s, v, z]), Phi, ev_t[:n_ev].copy(), ev_k[:n_ev].copy(), ev_y[:n_ev].copy(),
            sal[:n_ev].copy(), Q, st, status)
