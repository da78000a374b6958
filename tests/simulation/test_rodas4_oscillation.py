"""The engine's RODAS4 step and its step control on oscillations, against solutions known independently.

Why the grazing case of :mod:`tests.simulation.test_tolerance_honoured` ends about 4e3 tolerances from its
reference although every step honours its tolerance: these tests check each link of the chain.

(a) fixed steps on a damped linear oscillator (exact flow ``expm(t M)``) and on the sliding field of the grazing
case (scipy's DOP853 at rtol 1e-13): the solution converges with order 4, the embedded solution (the numpy step
of :func:`_step`, whose ``y1`` and error norm are the engine's, ``test_engine_rodas4``) with order 3;
(b) one step: the error norm the engine returns is the local error of the embedded solution (their ratio tends to
1), and the local error of the solution carried on is smaller by a factor of order ``h omega``;
(c) the driver's step control is the law written in :mod:`granfric.simulation.engine.hybrid` with the exponent
``-1/4`` of an order-3 estimate (rodas.f's), written out here: the run of the grazing case to 1 s is the
engine's to the bit, and the true local error of each of its steps (against 8 sub-steps) is within its tolerance;
(d) the table is that of Hairer's ``rodas.f`` (``ROCOE``, ``METH = 1``), digit for digit (its order conditions:
``test_rosenbrock``).
"""
import math

import numpy as np
import pytest
from numba import njit
from scipy.integrate import solve_ivp
from scipy.linalg import expm

from granfric import preset, simulate
from granfric.model.equations import numeric_rhs
from granfric.simulation.engine.field_code import compiled_field
from granfric.simulation.engine.rodas4 import MATRIX_ROW, rodas4_step
from granfric.simulation.engine.signatures import FIELD_SIG, JACOBIAN_SIG, N_COUNTS
from granfric.simulation.state import fixed_point_state
from granfric.simulation.tableaus import ROS4_A, ROS4_C, ROS4_GAMMA, ROS4_M, ROS4_MHAT, ROS4_STAGES

#: the damped oscillator y'' + 2 zeta w y' + w^2 y = 0 (one period per second, 2 % damping) over five periods
OMEGA, ZETA, T_OSC = 2.0 * np.pi, 0.02, 5.0
#: the grazing case (test_tolerance_honoured): dry, V = 1e-2 m/s, k = 146.8824 N/m, z0 = z_c - 1e-6 m
GRAZING = preset("dry").replace(V=1e-2, k=146.8824)
#: fixed-step runs of the grazing field: 0.1 s (1.9 periods of 118 rad/s), steps below the fast time scale
#: (1/1332 s at steady sliding, 1/2463 s at the start: h lambda <= 0.31, the asymptotic range)
T_FIELD, FIELD_STEPS = 0.1, (800, 1600, 3200, 6400)


@njit(FIELD_SIG, error_model="numpy")
def _oscillator(y, par, V, out):
    """``(x, x')' = (x', -w^2 x - 2 zeta w x')``, ``par = (w, zeta)``."""
    out[0] = y[1]
    out[1] = -par[0] * par[0] * y[0] - 2.0 * par[1] * par[0] * y[1]


@njit(JACOBIAN_SIG, error_model="numpy")
def _oscillator_jac(y, par, V, out, ld):
    out[0] = 0.0
    out[1] = 1.0
    out[ld] = -par[0] * par[0]
    out[ld + 1] = -2.0 * par[1] * par[0]


class _Problem:
    """A field for the engine's step (``F``, ``J``: compiled, pointer or array forms) and in numpy (``f``, ``jac``),
    its state at the start, the scales of the error norm and ``exact(t)`` from the start."""

    def __init__(self, name):
        if name == "oscillator":
            M = np.array([[0.0, 1.0], [-OMEGA**2, -2.0 * ZETA * OMEGA]])
            self.F, self.J, self.par, self.V = _oscillator, _oscillator_jac, np.array([OMEGA, ZETA]), 0.0
            self.y0, self.scale = np.array([1.0, 0.0]), np.array([1.0, OMEGA])
            self.f, self.jac = (lambda y: M @ y), (lambda y: M)
            self.exact = lambda t: expm(t * M) @ self.y0
        else:
            p = GRAZING
            cf = compiled_field(p.model)
            self.F, self.J, self.par, self.V = cf.slide, cf.slide_jac, cf.pack(p), p.V
            self.y0 = fixed_point_state(p, -1e-6)
            self.scale = np.array([abs(self.y0[0]), p.V, p.z_m])
            self.f = lambda y: self._call(cf.slide, y, (3,))
            self.jac = lambda y: self._call(cf.slide_jac, y, (3, 3))
            rhs = numeric_rhs(p, inertia=True)                  # the field of the derivation (sympy)
            self.exact = lambda t: solve_ivp(lambda _, y: rhs(y), (0.0, t), self.y0, method="DOP853", rtol=1e-13,
                                             atol=1e-20 * self.scale).y[:, -1]

    def _call(self, fn, y, shape):
        out = np.empty(shape)
        fn(np.ascontiguousarray(y, dtype=float), self.par, self.V, out)
        return out

    def engine(self, y, f, h, rtol, atol):
        """One step of the engine: ``(y1, f1, err)``."""
        n = y.size
        y1, f1 = np.empty(n), np.empty(n)
        work, counts = np.zeros((MATRIX_ROW + n, n)), np.zeros(N_COUNTS, dtype=np.int64)
        err = rodas4_step(self.F, self.J, y, f, self.par, self.V, h, rtol, atol, y1, f1, work, counts)
        return y1, f1, err


def _step(prob, y0, h):
    """One RODAS4 step in numpy (Hairer & Wanner IV.7, Eq. 7.4'): ``(y1, yhat1)``, the solution and the embedded."""
    n = y0.size
    W = np.eye(n) / (h * ROS4_GAMMA) - prob.jac(y0)
    U = np.zeros((ROS4_STAGES, n))
    for i in range(ROS4_STAGES):
        U[i] = np.linalg.solve(W, prob.f(y0 + ROS4_A[i, :i] @ U[:i]) + ROS4_C[i, :i] @ U[:i] / h)
    return y0 + ROS4_M @ U, y0 + ROS4_MHAT @ U


def _slope(hs, errs):
    return float(np.polyfit(np.log(hs), np.log(errs), 1)[0])


#: (duration, numbers of steps) of the fixed-step runs
FIXED = {"oscillator": (T_OSC, (100, 200, 400, 800, 1600)), "grazing": (T_FIELD, FIELD_STEPS)}


@pytest.mark.parametrize("name", list(FIXED))
def test_fixed_steps_converge_with_order_4_and_the_embedded_with_order_3(name):
    """Global errors (scaled, max norm) of fixed steps: slopes 4 +- 0.25 and 3 +- 0.25 in log h.
    Measured: oscillator 4.00 and 2.99 (1.8e-9 and 6.1e-7 at 1600 steps), grazing 3.84 and 2.92 (2.2e-11 and
    1.9e-8 at 6400 steps)."""
    prob = _Problem(name)
    t_end, steps = FIXED[name]
    ref = prob.exact(t_end)
    errs, errs_hat = [], []
    for n in steps:
        h = t_end / n
        y, y_hat = prob.y0.copy(), prob.y0.copy()
        f = prob.f(y)
        for _ in range(n):
            y, f, _ = prob.engine(y, f, h, 0.0, prob.scale)
            y_hat = _step(prob, y_hat, h)[1]
        errs.append(float(np.max(np.abs(y - ref) / prob.scale)))
        errs_hat.append(float(np.max(np.abs(y_hat - ref) / prob.scale)))
    hs = t_end / np.array(steps)
    assert _slope(hs, errs) == pytest.approx(4.0, abs=0.25), errs
    assert _slope(hs, errs_hat) == pytest.approx(3.0, abs=0.25), errs_hat


#: one step: the steps, and the bound on |est / le3 - 1| at the smallest
ONE_STEP = {"oscillator": (T_OSC / np.array([100, 200, 400, 800]), 1e-3),
            "grazing": (2.5e-4 / 2.0 ** np.arange(4), 0.01)}


@pytest.mark.parametrize("name", list(ONE_STEP))
def test_the_error_norm_is_the_local_error_of_the_embedded_solution(name):
    """From the start: the engine's error norm (rtol 0, atol the scales) over the norm of ``yhat1 - exact`` tends
    to 1 (measured: oscillator 0.9935, 0.9983, 0.9996, 0.99990; grazing 0.963, 0.979, 0.991, 0.996); the local
    error of ``y1`` is a multiple ``c h omega`` of the norm (omega the largest modulus of the Jacobian's oscillating
    eigenvalues), one order more (slope of ``le(y1) / err`` 1 +- 0.2): measured ``c`` = 0.150 (oscillator, at
    every step) and 2.14-1.65 (grazing, its fast mode in the constant), bound ``c < 3``.  So the solution carried
    on is ``c h omega`` of the tolerance more accurate than each step asks, and a run of ``N`` steps sums about
    ``c omega t`` tolerances: independent of the tolerance."""
    prob = _Problem(name)
    hs, tol = ONE_STEP[name]
    omega = float(np.max(np.abs(np.linalg.eigvals(prob.jac(prob.y0)).imag)))
    rms = lambda e: math.sqrt(float(np.mean((e / prob.scale) ** 2)))
    ratios, gains = [], []
    for h in hs:
        _, _, err = prob.engine(prob.y0, prob.f(prob.y0), h, 0.0, prob.scale)
        y1, y_hat = _step(prob, prob.y0, h)
        exact = prob.exact(h)
        ratios.append(err / rms(y_hat - exact))
        gains.append(rms(y1 - exact) / err)
        assert gains[-1] < 3.0 * h * omega, (h, gains)
    assert all(abs(b - 1.0) <= abs(a - 1.0) for a, b in zip(ratios, ratios[1:])), ratios
    assert abs(ratios[-1] - 1.0) < tol, ratios
    assert _slope(hs, gains) == pytest.approx(1.0, abs=0.2), gains


def test_the_driver_controls_the_step_by_the_written_law_and_each_step_honours_its_tolerance():
    """The grazing case to 1 s at rtol 1e-6 with the step law of the hybrid driver's docstring written out here
    (first step ``0.01 |y|/|f|`` bounded by the curvature, ``h_new = h min(5, max(0.2, 0.9 err^(-1/4)))``, a step
    with ``err > 1`` retaken): the same accepted and rejected steps as the engine's run and its state to the bit.
    Each accepted step's true local error (against 8 sub-steps of an eighth, whose own error is 8^-4 of it) is
    within the tolerance: measured at most 0.23 and on average 0.027 of it (1101 steps, 120 rejected; the whole
    9.5 s run at rtol 1e-7: at most 0.22, on average 0.014, summed over its 22286 steps 309 tolerances)."""
    t_end, rtol = 1.0, 1e-6
    prob = _Problem("grazing")
    r = simulate(GRAZING, t_end, y0=prob.y0, method="rodas4", rtol=rtol, t_eval=np.array([t_end]))
    atol = np.array(r.stats["atol"])
    y, f = prob.y0.copy(), prob.f(prob.y0)
    sc = atol + rtol * np.abs(y)
    d0, d1 = math.sqrt(np.mean((y / sc) ** 2)), math.sqrt(np.mean((f / sc) ** 2))
    h = min(1e-6 * t_end if (d0 < 1e-5 or d1 < 1e-5) else 0.01 * d0 / d1, t_end)
    d2 = math.sqrt(np.mean(((prob.f(y + h * f) - f) / sc) ** 2)) / h
    h = min(h, (0.01 / max(d1, d2)) ** 0.25)
    t, accepted, rejected, worst, total = 0.0, 0, 0, 0.0, 0.0
    while t < t_end:
        ht = min(h, t_end - t)
        y1, f1, err = prob.engine(y, f, ht, rtol, atol)
        if err > 1.0:
            rejected += 1
            h = ht * max(0.2, 0.9 * err ** -0.25)
            continue
        yf, ff = y, f
        for _ in range(8):
            yf, ff, _ = prob.engine(yf, ff, ht / 8, rtol, atol)
        local = math.sqrt(np.mean(((y1 - yf) / (atol + rtol * np.maximum(np.abs(y), np.abs(y1)))) ** 2))
        worst, total = max(worst, local), total + local
        accepted += 1
        t = t_end if ht == t_end - t else t + ht
        y, f = y1, f1
        h = ht * min(5.0, max(0.2, 0.9 * err ** -0.25)) if err > 0.0 else 5.0 * ht
    assert (accepted, rejected) == (r.stats["n_steps"], r.stats["n_rejected"])
    assert np.array_equal(y, [r.s[-1], r.v[-1], r.z[-1]])
    assert worst <= 1.0 and total / accepted < 0.1, (worst, total / accepted)


#: Hairer's rodas.f, subroutine ROCOE, METH = 1 (the 16-digit decimals as printed there; the same in KPP's
#: RODAS-4 and OrdinaryDiffEq.jl's Rodas4Tableau): A21 .. A54, C21 .. C65, GAMMA, C2 .. C4, D1 .. D4
RODAS_F = {
    "A": {(1, 0): 0.1544e+01, (2, 0): 0.9466785280815826, (2, 1): 0.2557011698983284,
          (3, 0): 0.3314825187068521e+01, (3, 1): 0.2896124015972201e+01, (3, 2): 0.9986419139977817,
          (4, 0): 0.1221224509226641e+01, (4, 1): 0.6019134481288629e+01, (4, 2): 0.1253708332932087e+02,
          (4, 3): -0.6878860361058950},
    "C": {(1, 0): -0.56688e+01, (2, 0): -0.2430093356833875e+01, (2, 1): -0.2063599157091915,
          (3, 0): -0.1073529058151375, (3, 1): -0.9594562251023355e+01, (3, 2): -0.2047028614809616e+02,
          (4, 0): 0.7496443313967647e+01, (4, 1): -0.1024680431464352e+02, (4, 2): -0.3399990352819905e+02,
          (4, 3): 0.1170890893206160e+02, (5, 0): 0.8083246795921522e+01, (5, 1): -0.7981132988064893e+01,
          (5, 2): -0.3152159432874371e+02, (5, 3): 0.1631930543123136e+02, (5, 4): -0.6058818238834054e+01},
    "gamma": 0.25, "nodes": (0.0, 0.386, 0.21, 0.63, 1.0, 1.0),
    "gamma_sums": (0.25, -0.1043, 0.1035, -0.3620000000000023e-01, 0.0, 0.0),
}


def test_the_table_is_rodas_f_digit_for_digit():
    """Every coefficient equals rodas.f's; the rows of a, the weights and the estimate follow its rules
    (A6j = A5j, A65 = 1; stiffly accurate: m_i = a_6i, m_6 = 1; the estimate the last stage)."""
    from granfric.simulation import tableaus as tb
    a = np.zeros((6, 6))
    for (i, j), v in RODAS_F["A"].items():
        a[i, j] = v
    a[5, :4], a[5, 4] = a[4, :4], 1.0
    c = np.zeros((6, 6))
    for (i, j), v in RODAS_F["C"].items():
        c[i, j] = v
    assert np.array_equal(tb.ROS4_A, a) and np.array_equal(tb.ROS4_C, c)
    gamma = tb.ROS4_GAMMA
    assert gamma == RODAS_F["gamma"]
    assert np.array_equal(tb.ROS4_NODES, RODAS_F["nodes"])
    assert np.array_equal(tb.ROS4_GAMMA_SUMS, RODAS_F["gamma_sums"])
    assert np.array_equal(tb.ROS4_M, [*a[5, :5], 1.0]) and np.array_equal(tb.ROS4_MHAT, [*a[5, :5], 0.0])
    assert np.array_equal(tb.ROS4_E, [0.0, 0.0, 0.0, 0.0, 0.0, 1.0])
    assert (tb.ROS4_ORDER, tb.ROS4_ERROR_ORDER) == (4, 3)
