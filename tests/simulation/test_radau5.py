"""The compiled Radau IIA stepper (radau5): its coefficients, its order, and runs against exact and scipy answers.

Independent answers: the collocation and order conditions of the coefficients;
the exact solution of a linear stiff model (``scipy.linalg.expm``); scipy
DOP853 and scipy Radau on the field lambdified from the sympy model.  Errors
are scaled by the tolerance asked.
"""
import numpy as np
import pytest
import scipy.linalg as sl
import sympy as sp
from scipy.integrate import solve_ivp
from scipy.optimize import brentq

from granfric.analysis.hopf import steady_values
from granfric.model.catalog import load_model, model_from_toml
from granfric.simulation.engine import radau5 as R
from granfric.simulation.engine.driver import STEPPERS
from granfric.simulation.engine.field_code import compiled_field
from granfric.simulation.engine.radau5 import FAILED_ERROR, radau5_step, work_shape
from granfric.simulation.engine.rodas4 import rodas4_step
from granfric.simulation.engine_run import default_atol
from granfric.simulation.integrate import simulate

#: a linear law: viscous friction c v and a state that decays on its own; the sliding system is linear
LINEAR = """
name = "linear-damper"
state = ["q"]
[parameters]
c = { unit = "kg/s", value = 10.0, gt = 0.0 }
tau = { unit = "s", value = 0.5, gt = 0.0 }
[equations]
friction = "c*v"
q = "-q/tau"
[presets.stiff]
m = 1e-4
k = 10.0
V = 1e-3
"""
#: largest global error of the linear model in units of atol + rtol |y| (measured: 0.015-0.025 at rtol 1e-5..1e-10)
LINEAR_TOLS = 0.25
#: largest difference of the period from the reference's, in units of rtol times the period
#: (measured: 1.8 at rtol 1e-8, 0.58 at rtol 1e-10)
PERIOD_TOLS = 10.0


def test_the_coefficients_satisfy_the_collocation_and_order_conditions():
    A, c = R.RADAU_A, R.RADAU_C
    b = A[-1]
    for k in range(1, 4):                              # C(3): sum_j a_ij c_j^(k-1) = c_i^k / k
        np.testing.assert_allclose(A @ c ** (k - 1), c ** k / k, rtol=0, atol=1e-15)
    for k in range(1, 6):                              # B(5): sum_j b_j c_j^(k-1) = 1/k
        assert b @ c ** (k - 1) == pytest.approx(1.0 / k, abs=1e-15)
    lam = np.zeros((3, 3))
    lam[0, 0] = R.GAMMA
    lam[1:, 1:] = [[R.ALPHA, -R.BETA], [R.BETA, R.ALPHA]]
    np.testing.assert_allclose(R.RADAU_TI @ np.linalg.inv(A) @ R.RADAU_T, lam, atol=1e-13)
    # the embedded method of order 3: weights (gamma0, bhat) on (f0, F_1..F_3) with gamma0 = 1/gamma,
    # sum bhat_i c_i^(k-1) = 1/k (k = 1, 2, 3, c_0 = 0); the estimate's weights on Z are A^-T (bhat - b)/gamma0
    g0 = 1.0 / R.GAMMA
    V = np.vander(c, 3, increasing=True).T
    bhat = np.linalg.solve(V, np.array([1.0, 0.5, 1.0 / 3.0]) - g0 * np.array([1.0, 0.0, 0.0]))
    np.testing.assert_allclose(np.linalg.solve(A.T, bhat - b) / g0, R.RADAU_D, rtol=1e-13)


def test_the_stepper_is_registered_with_its_error_order():
    st = STEPPERS["radau5"]
    assert st.load() is radau5_step and st.error_order == R.ERROR_ORDER == 3 and st.implicit


@pytest.fixture(scope="module")
def linear():
    model = model_from_toml(LINEAR)
    p = model.values("stiff")
    m, k, V, c, tau = p["m"], p["k"], p["V"], p["c"], p["tau"]
    # y' = M (y, 1): the sliding field (V - v, (k s - c v)/m, -q/tau); eigenvalues -1, -1e5, -2
    M = np.array([[0.0, -1.0, 0.0, V], [k / m, -c / m, 0.0, 0.0], [0.0, 0.0, -1.0 / tau, 0.0], [0.0] * 4])
    y0 = np.array([1.5 * c * V / k, 0.5 * V, 1.0])
    return model, p, M, y0


def test_a_linear_stiff_model_follows_its_exact_solution_and_the_error_is_proportional_to_rtol(linear):
    _model, p, M, y0 = linear
    rtols = [1e-5, 1e-6, 1e-7, 1e-8, 1e-9]
    errs = []
    for rtol in rtols:
        run = simulate(p, 10.0, y0=y0, rtol=rtol, method="radau5")
        exact = np.array([(sl.expm(M * t) @ np.append(y0, 1.0))[:3] for t in run.t])
        scaled = np.abs(run.y - exact) / (run.atol + rtol * np.abs(exact))
        assert scaled.max() <= LINEAR_TOLS
        errs.append(np.max(np.abs(run.y - exact) / (run.atol / rtol + np.abs(exact))))
    slope = np.polyfit(np.log(rtols), np.log(errs), 1)[0]
    assert 0.8 <= slope <= 1.3                         # measured: 1.00


def test_fixed_steps_converge_with_order_five():
    """A smooth non-stiff rate-state case (m = 1e4 kg: eigenvalues -0.67 and 0.019 +- 0.14i per s) over 20 s."""
    model = load_model("rate-state-ageing")
    p = model.values("lab", k=450.0, m=1e4)
    cf = compiled_field(model)
    par, V = cf.pack(p), p["V"]
    y0 = np.array([p["sigma"] * 0.6 / p["k"], 3.0 * V, 0.5 * p["Dc"] / V])
    ys, subs = model.state_symbols(True), p.subs()
    f = sp.lambdify([ys], [sp.sympify(e).subs(subs) for e in model.field(True)])
    scale = np.abs(y0)
    T = 20.0
    ref = solve_ivp(lambda t, y: f(y), (0.0, T), y0, method="DOP853", rtol=1e-13, atol=1e-15 * scale).y[:, -1]
    n = y0.size
    work, counts = np.zeros(work_shape(n)), np.zeros(3, dtype=np.int64)
    hs, errs = [], []
    for N in (20, 40, 80, 160):
        h = T / N
        y, fy, y1, f1 = y0.copy(), np.empty(n), np.empty(n), np.empty(n)
        cf.slide(y, par, V, fy)
        for _ in range(N):
            radau5_step(cf.slide, cf.slide_jac, y, fy, par, V, h, 1e-12, 1e-12 * scale, y1, f1, work, counts)
            assert not np.array_equal(y1, y)           # the Newton iteration converged (a failure returns y0)
            y, fy = y1.copy(), f1.copy()
        hs.append(h)
        errs.append(np.max(np.abs(y - ref) / scale))
    order = np.polyfit(np.log(hs), np.log(errs), 1)[0]
    assert order == pytest.approx(5.0, abs=0.3)        # measured: 4.95 (successive slopes 4.81, 4.93, 4.98)
    assert errs[-1] < 1e-11


def test_a_step_whose_newton_iteration_fails_is_rejected():
    """A 1 ms step of the stiff ageing law from steady sliding with the spring stretched by 10 %: the first Newton
    update takes v below 0 (log v is not finite there), the iteration fails; y1 = y0 and the error 1e3."""
    model = load_model("rate-state-ageing")
    p = model.values("lab", k=450.0)
    cf = compiled_field(model)
    par, V = cf.pack(p), p["V"]
    y_ss = np.array(steady_values(p)[0], dtype=float)
    y0 = y_ss.copy()
    y0[0] *= 1.1
    n = y0.size
    f0, y1, f1 = np.empty(n), np.empty(n), np.empty(n)
    cf.slide(y0, par, V, f0)
    counts = np.zeros(3, dtype=np.int64)
    err = radau5_step(cf.slide, cf.slide_jac, y0, f0, par, V, 1e-3, 1e-8, default_atol(model, p, y_ss, 1e-8),
                      y1, f1, np.zeros(work_shape(n)), counts)
    assert err == FAILED_ERROR and np.array_equal(y1, y0) and np.array_equal(f1, f0)
    assert counts[1] == 1 and counts[2] == 2           # one Jacobian, two factorisations


def _upward_crossings(cf, par, V, run, step, rtol, t_from):
    """Times of v = V from below after ``t_from``, each located on the stepper's own sub-steps (Brent)."""
    t, y = run.t, run.y
    n = y.shape[1]
    work, counts, y1, f1 = np.zeros(work_shape(n)), np.zeros(3, dtype=np.int64), np.empty(n), np.empty(n)
    out = []
    for i in np.flatnonzero((t[:-1] >= t_from) & (y[:-1, 1] < V) & (y[1:, 1] >= V)):
        ya, fa = np.ascontiguousarray(y[i]), np.empty(n)
        cf.slide(ya, par, V, fa)

        def g(tau, ya=ya, fa=fa):
            if tau == 0.0:
                return ya[1] - V
            step(cf.slide, cf.slide_jac, ya, fa, par, V, tau, rtol, run.atol, y1, f1, work, counts)
            return y1[1] - V

        out.append(t[i] + brentq(g, 0.0, t[i + 1] - t[i], xtol=1e-15, rtol=1e-15))
    return np.array(out)


@pytest.fixture(scope="module")
def ageing_reference():
    """rate-state-ageing lab, k = 450 N/m, 2000 s from steady sliding with s scaled by 1.001: scipy Radau at rtol
    1e-12 on the lambdified field and Jacobian, the upward crossings of v = V located by scipy's events."""
    model = load_model("rate-state-ageing")
    p = model.values("lab", k=450.0)
    y_ss = np.array(steady_values(p)[0], dtype=float)
    y0 = y_ss.copy()
    y0[0] *= 1.001
    ys, subs = model.state_symbols(True), p.subs()
    field = sp.Matrix([sp.sympify(e).subs(subs) for e in model.field(True)])
    f = sp.lambdify([ys], list(field), cse=True)
    J = sp.lambdify([ys], field.jacobian(list(ys)).tolist(), cse=True)

    def up(t, y):
        return y[1] - p["V"]

    up.direction = 1.0
    ref = solve_ivp(lambda t, y: f(y), (0.0, 2000.0), y0, method="Radau", rtol=1e-12,
                    atol=default_atol(model, p, y_ss, 1e-12), jac=lambda t, y: np.array(J(y), dtype=float),
                    events=up)
    return model, p, y0, ref.t_events[0]


@pytest.mark.slow
@pytest.mark.parametrize("rtol", [1e-8, 1e-10])
def test_the_stiff_ageing_cycle_has_the_reference_period(ageing_reference, rtol, capsys):
    """The period over the last quarter of the run (the reference: 17 s of scipy Radau, hence slow)."""
    model, p, y0, t_ref = ageing_reference
    cf = compiled_field(model)
    par, V = cf.pack(p), p["V"]
    t_ref = t_ref[t_ref >= 1500.0]
    run = simulate(p, 2000.0, y0=y0, rtol=rtol, method="radau5")
    tc = _upward_crossings(cf, par, V, run, radau5_step, rtol, 1500.0)
    assert tc.size == t_ref.size >= 2
    period, period_ref = np.diff(tc).mean(), np.diff(t_ref).mean()
    assert abs(period - period_ref) <= PERIOD_TOLS * rtol * period_ref
    assert np.max(np.abs(tc - t_ref) / t_ref) <= PERIOD_TOLS * rtol
    other = simulate(p, 2000.0, y0=y0, rtol=rtol, method="rodas4")
    tr = _upward_crossings(cf, par, V, other, rodas4_step, rtol, 1500.0)
    with capsys.disabled():
        print(f"\nrtol {rtol:g}: radau5 {run.n_steps} steps, period error / (rtol P) "
              f"{abs(period - period_ref) / (rtol * period_ref):.3g}; rodas4 {other.n_steps} steps, "
              f"{abs(np.diff(tr).mean() - period_ref) / (rtol * period_ref):.3g}")
