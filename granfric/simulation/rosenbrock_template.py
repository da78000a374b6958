"""The Rosenbrock stepper of the compiled kernels, for any model (pasted after :mod:`adaptive_template`).

This source is part of every generated kernel module (see
:data:`granfric.simulation.codegen.TEMPLATE_MODULES`); it uses the model
section's ``rhs``, ``jac`` and ``v_qs`` and the RK4 template's ``rates_spec``.

Rodas4
------
One step of Hairer & Wanner's RODAS (``rodas.f``; order 4, embedded order 3,
six stages, stiffly accurate, L-stable), in the autonomous form (the sliding
field has no explicit time dependence).  The table and its formulation are
those of :mod:`granfric.simulation.tableaus` (``ROS4_*``): with ``J`` the
generated Jacobian at the start, the stages solve

    (I / (h gamma) - J) u_i = f(y0 + sum_j a_ij u_j) + (1/h) sum_j c_ij u_j,

one LU factorisation (3 x 3, partial pivoting, in scalars) for all six.
``y1 = y0 + sum m_i u_i``; the error estimate is ``y1 - yhat1 = u_6``.

Quasi-static (``qs``): the state is (s, z); ``rhs`` returns dv/dt = 0 and
``jac`` the reduced Jacobian with a zero v row and column, so the v component
of every stage is 0 and the linear systems decouple it; v1 = v_qs(s1, z1).
"""
# ruff: noqa: F821
import math

from numba import njit

from granfric.simulation.tableaus import ROS4_A, ROS4_C, ROS4_E, ROS4_GAMMA, ROS4_M
from granfric.simulation.tableaus import ROS4_ERROR_ORDER as _ROS_TABLE_ERROR_ORDER

#: order of the error estimate of :func:`ros4_step` (a controller uses the exponent -1/(order + 1))
ROS4_ERROR_ORDER = _ROS_TABLE_ERROR_ORDER
#: the table as scalars (compile-time constants of the kernels)
_ROS_GAMMA = float(ROS4_GAMMA)
_ROS_A21 = float(ROS4_A[1, 0])
_ROS_A31, _ROS_A32 = float(ROS4_A[2, 0]), float(ROS4_A[2, 1])
_ROS_A41, _ROS_A42, _ROS_A43 = float(ROS4_A[3, 0]), float(ROS4_A[3, 1]), float(ROS4_A[3, 2])
_ROS_A51, _ROS_A52, _ROS_A53, _ROS_A54 = (float(ROS4_A[4, 0]), float(ROS4_A[4, 1]), float(ROS4_A[4, 2]),
                                          float(ROS4_A[4, 3]))
_ROS_A61, _ROS_A62, _ROS_A63, _ROS_A64, _ROS_A65 = (float(ROS4_A[5, 0]), float(ROS4_A[5, 1]), float(ROS4_A[5, 2]),
                                                    float(ROS4_A[5, 3]), float(ROS4_A[5, 4]))
_ROS_C21 = float(ROS4_C[1, 0])
_ROS_C31, _ROS_C32 = float(ROS4_C[2, 0]), float(ROS4_C[2, 1])
_ROS_C41, _ROS_C42, _ROS_C43 = float(ROS4_C[3, 0]), float(ROS4_C[3, 1]), float(ROS4_C[3, 2])
_ROS_C51, _ROS_C52, _ROS_C53, _ROS_C54 = (float(ROS4_C[4, 0]), float(ROS4_C[4, 1]), float(ROS4_C[4, 2]),
                                          float(ROS4_C[4, 3]))
_ROS_C61, _ROS_C62, _ROS_C63, _ROS_C64, _ROS_C65 = (float(ROS4_C[5, 0]), float(ROS4_C[5, 1]), float(ROS4_C[5, 2]),
                                                    float(ROS4_C[5, 3]), float(ROS4_C[5, 4]))
_ROS_M1, _ROS_M2, _ROS_M3, _ROS_M4, _ROS_M5, _ROS_M6 = (float(x) for x in ROS4_M)
_ROS_E1, _ROS_E2, _ROS_E3, _ROS_E4, _ROS_E5, _ROS_E6 = (float(x) for x in ROS4_E)


@njit(cache=True, inline="always", error_model="numpy")
def _ros_lu3(a00, a01, a02, a10, a11, a12, a20, a21, a22):
    """LU factorisation with partial pivoting of a 3 x 3 matrix given row by row.

    Returns ``(p0, p1, p2, l10, l20, l21, u00, u01, u02, u11, u12, u22)``: row ``p_i``
    of the matrix is row i of ``L U`` (L unit lower triangular).  A zero pivot gives
    inf/nan in the solution (error_model numpy), which a step-size controller rejects.
    """
    p0, p1, p2 = 0, 1, 2
    if abs(a10) > abs(a00) and abs(a10) >= abs(a20):
        p0, p1 = 1, 0
        a00, a01, a02, a10, a11, a12 = a10, a11, a12, a00, a01, a02
    elif abs(a20) > abs(a00):
        p0, p2 = 2, 0
        a00, a01, a02, a20, a21, a22 = a20, a21, a22, a00, a01, a02
    l10 = a10 / a00
    l20 = a20 / a00
    b11 = a11 - l10 * a01
    b12 = a12 - l10 * a02
    b21 = a21 - l20 * a01
    b22 = a22 - l20 * a02
    if abs(b21) > abs(b11):
        p1, p2 = p2, p1
        l10, l20 = l20, l10
        b11, b12, b21, b22 = b21, b22, b11, b12
    l21 = b21 / b11
    return p0, p1, p2, l10, l20, l21, a00, a01, a02, b11, b12, b22 - l21 * b12


@njit(cache=True, inline="always", error_model="numpy")
def _ros_solve3(lu, r0, r1, r2):
    """The solution x of ``M x = r`` from the factors ``lu`` of M (:func:`_ros_lu3`)."""
    p0, p1, p2, l10, l20, l21, u00, u01, u02, u11, u12, u22 = lu
    r = (r0, r1, r2)
    y0 = r[p0]
    y1 = r[p1] - l10 * y0
    y2 = r[p2] - l20 * y0 - l21 * y1
    x2 = y2 / u22
    x1 = (y1 - u12 * x2) / u11
    x0 = (y0 - u01 * x1 - u02 * x2) / u00
    return x0, x1, x2


@njit(cache=True, inline="always", error_model="numpy")
def _ros_scaled_sq(e, y0, y1, atol, rtol):
    """``(e / (atol + rtol max(|y0|, |y1|)))^2``: one component of the RMS error norm."""
    q = e / (atol + rtol * max(abs(y0), abs(y1)))
    return q * q


@njit(cache=True, error_model="numpy")
def ros4_step(par, qs, coupled, V, s, v, z, f0, h, rtol, atol):
    """One Rodas4 step of size h of the sliding field from (s, v, z).

    Parameters
    ----------
    par : ndarray or tuple
        Coefficients of :func:`pack`.
    qs, coupled : bool
        Quasi-static (state (s, z), v = v_qs(s, z)); stress coupling on.
    V : float
        Drive velocity (m/s).
    s, v, z : float
        State at the start (quasi-static: v is not used).
    f0 : tuple of float
        ``rates_spec(par, qs, coupled, V, s, v, z)`` at the start (quasi-static: its v entry is not used).
    h : float
        Step (s), > 0.
    rtol : float
        Relative tolerance of the error norm.
    atol : tuple of float
        Absolute tolerances (a_s, a_v, a_z) of the error norm (quasi-static: a_v is not used).

    Returns
    -------
    (s1, v1, z1, f1, err, n_rhs, n_jac, n_lu)
        The state after the step (quasi-static: v1 = v_qs(s1, z1)); ``f1 = rates_spec(...)`` there;
        ``err``, the RMS over the integrated components of the embedded error estimate u_6 divided by
        ``atol_i + rtol max(|y0_i|, |y1_i|)`` (a step is acceptable when err <= 1); field evaluations
        (5 stages and f1), Jacobians (1) and LU factorisations (1).
    """
    j00, j01, j02, j10, j11, j12, j20, j21, j22 = jac(par, qs, coupled, V, s, v, z)
    d = 1.0 / (h * _ROS_GAMMA)
    lu = _ros_lu3(d - j00, -j01, -j02, -j10, d - j11, -j12, -j20, -j21, d - j22)
    ih = 1.0 / h
    fs, fv, fz = f0
    if qs:
        fv = 0.0
    # stage 1: the rate at the start
    u1s, u1v, u1z = _ros_solve3(lu, fs, fv, fz)
    # stage 2
    fs, fv, fz = rhs(par, qs, coupled, V, s + _ROS_A21 * u1s, v + _ROS_A21 * u1v, z + _ROS_A21 * u1z)
    u2s, u2v, u2z = _ros_solve3(lu, fs + ih * _ROS_C21 * u1s, fv + ih * _ROS_C21 * u1v, fz + ih * _ROS_C21 * u1z)
    # stage 3
    fs, fv, fz = rhs(par, qs, coupled, V, s + _ROS_A31 * u1s + _ROS_A32 * u2s, v + _ROS_A31 * u1v + _ROS_A32 * u2v,
                     z + _ROS_A31 * u1z + _ROS_A32 * u2z)
    u3s, u3v, u3z = _ros_solve3(lu, fs + ih * (_ROS_C31 * u1s + _ROS_C32 * u2s),
                                fv + ih * (_ROS_C31 * u1v + _ROS_C32 * u2v),
                                fz + ih * (_ROS_C31 * u1z + _ROS_C32 * u2z))
    # stage 4
    fs, fv, fz = rhs(par, qs, coupled, V, s + _ROS_A41 * u1s + _ROS_A42 * u2s + _ROS_A43 * u3s,
                     v + _ROS_A41 * u1v + _ROS_A42 * u2v + _ROS_A43 * u3v,
                     z + _ROS_A41 * u1z + _ROS_A42 * u2z + _ROS_A43 * u3z)
    u4s, u4v, u4z = _ros_solve3(lu, fs + ih * (_ROS_C41 * u1s + _ROS_C42 * u2s + _ROS_C43 * u3s),
                                fv + ih * (_ROS_C41 * u1v + _ROS_C42 * u2v + _ROS_C43 * u3v),
                                fz + ih * (_ROS_C41 * u1z + _ROS_C42 * u2z + _ROS_C43 * u3z))
    # stage 5
    fs, fv, fz = rhs(par, qs, coupled, V, s + _ROS_A51 * u1s + _ROS_A52 * u2s + _ROS_A53 * u3s + _ROS_A54 * u4s,
                     v + _ROS_A51 * u1v + _ROS_A52 * u2v + _ROS_A53 * u3v + _ROS_A54 * u4v,
                     z + _ROS_A51 * u1z + _ROS_A52 * u2z + _ROS_A53 * u3z + _ROS_A54 * u4z)
    u5s, u5v, u5z = _ros_solve3(lu, fs + ih * (_ROS_C51 * u1s + _ROS_C52 * u2s + _ROS_C53 * u3s + _ROS_C54 * u4s),
                                fv + ih * (_ROS_C51 * u1v + _ROS_C52 * u2v + _ROS_C53 * u3v + _ROS_C54 * u4v),
                                fz + ih * (_ROS_C51 * u1z + _ROS_C52 * u2z + _ROS_C53 * u3z + _ROS_C54 * u4z))
    # stage 6: its argument is the embedded order-3 solution
    fs, fv, fz = rhs(par, qs, coupled, V,
                     s + _ROS_A61 * u1s + _ROS_A62 * u2s + _ROS_A63 * u3s + _ROS_A64 * u4s + _ROS_A65 * u5s,
                     v + _ROS_A61 * u1v + _ROS_A62 * u2v + _ROS_A63 * u3v + _ROS_A64 * u4v + _ROS_A65 * u5v,
                     z + _ROS_A61 * u1z + _ROS_A62 * u2z + _ROS_A63 * u3z + _ROS_A64 * u4z + _ROS_A65 * u5z)
    u6s, u6v, u6z = _ros_solve3(
        lu, fs + ih * (_ROS_C61 * u1s + _ROS_C62 * u2s + _ROS_C63 * u3s + _ROS_C64 * u4s + _ROS_C65 * u5s),
        fv + ih * (_ROS_C61 * u1v + _ROS_C62 * u2v + _ROS_C63 * u3v + _ROS_C64 * u4v + _ROS_C65 * u5v),
        fz + ih * (_ROS_C61 * u1z + _ROS_C62 * u2z + _ROS_C63 * u3z + _ROS_C64 * u4z + _ROS_C65 * u5z))
    s1 = s + (_ROS_M1 * u1s + _ROS_M2 * u2s + _ROS_M3 * u3s + _ROS_M4 * u4s + _ROS_M5 * u5s + _ROS_M6 * u6s)
    z1 = z + (_ROS_M1 * u1z + _ROS_M2 * u2z + _ROS_M3 * u3z + _ROS_M4 * u4z + _ROS_M5 * u5z + _ROS_M6 * u6z)
    es = _ROS_E1 * u1s + _ROS_E2 * u2s + _ROS_E3 * u3s + _ROS_E4 * u4s + _ROS_E5 * u5s + _ROS_E6 * u6s
    ez = _ROS_E1 * u1z + _ROS_E2 * u2z + _ROS_E3 * u3z + _ROS_E4 * u4z + _ROS_E5 * u5z + _ROS_E6 * u6z
    a_s, a_v, a_z = atol
    sq = _ros_scaled_sq(es, s, s1, a_s, rtol) + _ros_scaled_sq(ez, z, z1, a_z, rtol)
    if qs:
        v1 = v_qs(par, s1, z1)
        err = math.sqrt(0.5 * sq)
    else:
        v1 = v + (_ROS_M1 * u1v + _ROS_M2 * u2v + _ROS_M3 * u3v + _ROS_M4 * u4v + _ROS_M5 * u5v + _ROS_M6 * u6v)
        ev = _ROS_E1 * u1v + _ROS_E2 * u2v + _ROS_E3 * u3v + _ROS_E4 * u4v + _ROS_E5 * u5v + _ROS_E6 * u6v
        err = math.sqrt((sq + _ros_scaled_sq(ev, v, v1, a_v, rtol)) / 3.0)
    f1 = rates_spec(par, qs, coupled, V, s1, v1, z1)
    return s1, v1, z1, f1, err, 6, 1, 1
