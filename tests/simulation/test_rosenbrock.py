"""The generated Jacobian of the paper's model files and the engine's Rodas4 step, against independent routes.

(a) the compiled ``slide_jac`` of ``lzh`` and ``lzh-coupled`` equals the Jacobian sympy differentiates from
the model's field (inertial), and central differences of the reduced field (quasi-static); (b) the Rodas4
table satisfies the Rosenbrock order conditions (order 4, embedded order 3) and is L-stable; (c) fixed-step
runs converge with order 4 to scipy's DOP853 on the field of the derivation, and the embedded error
estimate falls as h^4; (d) on the stiff wet preset, steps far beyond the fast time scale stay bounded and
relax to the steady state.
"""

import numpy as np
import pytest
import sympy as sp
from scipy.integrate import solve_ivp

from granfric import preset
from granfric.model.equations import PARAM_SYMBOLS, STATE, field, friction, numeric_rhs
from granfric.model.quasistatic import quasistatic
from granfric.simulation import tableaus
from granfric.simulation.engine.field_code import compiled_field
from granfric.simulation.engine.rk4 import rk4_step
from granfric.simulation.engine.rodas4 import ERROR_ORDER as RODAS4_ERROR_ORDER
from granfric.simulation.engine.rodas4 import MATRIX_ROW, rodas4_step
from granfric.simulation.engine.signatures import C_FIELD, C_JAC, C_LU, N_COUNTS
from granfric.simulation.state import fixed_point_state

#: dry preset, stiffer than k* (between 300 and 1000 N/m): smooth sliding relaxing to the steady state
DRY_STABLE = preset("dry").replace(k=1000.0)
#: a stress coupling of the order of the dilatancy (A k s ~ z_m), for the coupled variants
A_COUPLED = 2e-4


def _values(p):
    """Parameter symbols to the values of ``p``."""
    return {sym: getattr(p, str(sym)) for sym in PARAM_SYMBOLS}


def _states(p, n, seed):
    """``n`` random sliding states (s, v, z): v in [0.1, 3] V, z in [0.05, 0.95] z_m, s around k s = F(z, v)."""
    rng = np.random.default_rng(seed)
    F = sp.lambdify(STATE, friction(STATE[2], STATE[1]).subs(_values(p)))
    out = []
    for _ in range(n):
        v = p.V * rng.uniform(0.1, 3.0)
        z = p.z_m * rng.uniform(0.05, 0.95)
        s = F(0.0, v, z) / p.k * rng.uniform(0.5, 1.5)
        out.append((s, v, z))
    return out


# --------------------------------------------------------------------------- (a) the Jacobian
def _functions(p, qs=False):
    """The compiled functions of ``p``'s model file (its quasi-static reduction when ``qs``) and packed ``p``."""
    cf = compiled_field(quasistatic(p.model) if qs else p.model)
    return cf, cf.pack(p)


def _jac(cf, par, V, y):
    out = np.empty((3, 3))
    cf.slide_jac(np.array(y, dtype=float), par, V, out)
    return out


def _rates(cf, par, V, y):
    out = np.empty(3)
    cf.slide(np.array(y, dtype=float), par, V, out)
    return out


@pytest.mark.parametrize("coupled", [False, True])
def test_jac_is_the_sympy_jacobian(coupled):
    """Inertial ``slide_jac`` equals sympy's Jacobian of the field derived from Eqs. (1)-(3)/(7)
    (:func:`granfric.model.equations.field`), lambdified, to 1e-12."""
    p = DRY_STABLE.replace(A=A_COUPLED if coupled else 0.0)
    cf, par = _functions(p)
    exact = sp.Matrix(field(True, coupled)).jacobian(sp.Matrix(STATE)).subs(_values(p))
    ref = sp.lambdify(STATE, exact)
    worst = 0.0
    for y in _states(p, 12, seed=1 + coupled):
        got = _jac(cf, par, p.V, y)
        want = np.array(ref(*y), dtype=float)
        assert np.array_equal(got == 0.0, want == 0.0)
        worst = max(worst, float(np.max(np.abs(got - want) / np.maximum(np.abs(want), 1e-300))))
    assert worst < 1e-12, worst


@pytest.mark.parametrize("coupled", [False, True])
def test_jac_quasistatic_is_the_reduced_jacobian(coupled):
    """Quasi-static ``slide_jac``: its (s, z) block is the central differences of the reduced field
    (s, z) -> (ds/dt, dz/dt) of the derivation, v = v_qs(s, z); its v column is 0 (the field is evaluated at v_qs)."""
    p = DRY_STABLE.replace(A=A_COUPLED if coupled else 0.0)
    cf, par = _functions(p, qs=True)
    reduced = numeric_rhs(p, inertia=False)

    worst = 0.0
    for s, v, z in _states(p, 10, seed=3 + coupled):
        got = _jac(cf, par, p.V, (s, v, z))
        assert np.all(got[:, 1] == 0.0)
        hs, hz = 1e-5 * abs(s), 1e-5 * p.z_m
        fd = np.column_stack([(reduced(np.array([s + hs, z])) - reduced(np.array([s - hs, z]))) / (2 * hs),
                              (reduced(np.array([s, z + hz])) - reduced(np.array([s, z - hz]))) / (2 * hz)])
        red = got[np.ix_([0, 2], [0, 2])]
        # scale of each row: its largest entry times the step (the entries of a row share the units of a rate)
        scale = np.max(np.abs(fd) * np.array([[abs(s), p.z_m]]), axis=1, keepdims=True)
        worst = max(worst, float(np.max(np.abs(red - fd) * np.array([[abs(s), p.z_m]]) / scale)))
    assert worst < 1e-6, worst


# --------------------------------------------------------------------------- (b) the table
def _original_form():
    """The Rodas4 table in Hairer & Wanner's (alpha_ij, gamma_ij, b_i) form, exact rationals of the stored floats.

    ``Gamma^-1 = diag(1/gamma) - C``, ``alpha = A Gamma``, ``b = m Gamma`` (Hairer & Wanner IV.7, Eq. 7.4').
    """
    n = tableaus.ROS4_STAGES
    q = lambda x: sp.Rational(float(x))
    a = sp.Matrix(n, n, lambda i, j: q(tableaus.ROS4_A[i, j]))
    c = sp.Matrix(n, n, lambda i, j: q(tableaus.ROS4_C[i, j]))
    g = q(tableaus.ROS4_GAMMA)
    big_gamma = (sp.eye(n) / g - c).inv()
    alpha = a * big_gamma
    b = [sum(q(tableaus.ROS4_M[k]) * big_gamma[k, i] for k in range(n)) for i in range(n)]
    bhat = [sum(q(tableaus.ROS4_MHAT[k]) * big_gamma[k, i] for k in range(n)) for i in range(n)]
    return g, alpha, big_gamma, b, bhat


def _order_residuals(b, g, alpha, big_gamma):
    """Residuals of the 8 Rosenbrock order conditions of orders 1-4 (Hairer & Wanner Table IV.7.1), autonomous."""
    n = len(b)
    beta = alpha + big_gamma - sp.diag(*[big_gamma[i, i] for i in range(n)])   # beta_ij = alpha_ij + gamma_ij, j < i
    al = [sum(alpha[i, :]) for i in range(n)]
    bp = [sum(beta[i, :]) for i in range(n)]
    r = range(n)
    return [
        sum(b) - 1,
        sum(b[i] * bp[i] for i in r) - (sp.Rational(1, 2) - g),
        sum(b[i] * al[i] ** 2 for i in r) - sp.Rational(1, 3),
        sum(b[i] * beta[i, k] * bp[k] for i in r for k in r) - (sp.Rational(1, 6) - g + g**2),
        sum(b[i] * al[i] ** 3 for i in r) - sp.Rational(1, 4),
        sum(b[i] * al[i] * alpha[i, k] * bp[k] for i in r for k in r) - (sp.Rational(1, 8) - g / 3),
        sum(b[i] * beta[i, k] * al[k] ** 2 for i in r for k in r) - (sp.Rational(1, 12) - g / 3),
        sum(b[i] * beta[i, k] * beta[k, j] * bp[j] for i in r for k in r for j in r)
        - (sp.Rational(1, 24) - g / 2 + sp.Rational(3, 2) * g**2 - g**3),
    ]


def test_rodas4_order_conditions():
    """Order 4 (8 conditions) for y1, order 3 (4 conditions) for the embedded solution, which is not of order 4."""
    g, alpha, big_gamma, b, bhat = _original_form()
    # the transcription reproduces rodas.f's nodes C2..C4 and sums D1..D4 of the original form
    n = tableaus.ROS4_STAGES
    assert max(abs(float(sum(alpha[i, :])) - tableaus.ROS4_NODES[i]) for i in range(n)) < 1e-14
    assert max(abs(float(sum(big_gamma[i, :])) - tableaus.ROS4_GAMMA_SUMS[i]) for i in range(n)) < 1e-14
    main = [abs(float(x)) for x in _order_residuals(b, g, alpha, big_gamma)]
    embedded = [abs(float(x)) for x in _order_residuals(bhat, g, alpha, big_gamma)]
    assert max(main) < 1e-14, main
    assert max(embedded[:4]) < 1e-14, embedded
    assert max(embedded[4:]) > 1e-3, embedded
    # stiffly accurate: y1 is the last stage's argument plus u_6, the error estimate is u_6
    assert np.array_equal(tableaus.ROS4_M[:5], tableaus.ROS4_A[5, :5]) and tableaus.ROS4_M[5] == 1.0
    assert np.array_equal(tableaus.ROS4_E, [0, 0, 0, 0, 0, 1])
    assert RODAS4_ERROR_ORDER == tableaus.ROS4_ERROR_ORDER == 3


def _stability(zh):
    """R(z) of the table on y' = lambda y, z = h lambda (array), from the stage equations as ros4_step solves them."""
    a, c, g = tableaus.ROS4_A, tableaus.ROS4_C, tableaus.ROS4_GAMMA
    zh = np.atleast_1d(np.asarray(zh, dtype=complex))
    u = np.zeros((6, zh.size), dtype=complex)
    for i in range(6):
        u[i] = (zh * (1.0 + a[i, :i] @ u[:i]) + c[i, :i] @ u[:i]) / (1.0 / g - zh)
    return 1.0 + tableaus.ROS4_M @ u


def test_rodas4_is_l_stable():
    """|R(iy)| <= 1 on the imaginary axis, |R| < 1 in the left half-plane, R(z) -> 0 as z -> -inf."""
    ys = np.geomspace(1e-3, 1e6, 200)
    assert np.all(np.abs(_stability(1j * ys)) <= 1.0 + 1e-12)
    rng = np.random.default_rng(5)
    zs = -rng.exponential(10.0, 200) + 1j * rng.normal(0.0, 10.0, 200)
    assert np.all(np.abs(_stability(zs)) < 1.0)
    assert abs(_stability(-1e8)[0]) < 1e-6


# --------------------------------------------------------------------------- (c) convergence
#: convergence runs: (mass, quasi-static, duration, numbers of steps).  Dry preset (k = 1000 N/m): the
#: oscillation decays at 3 /s with 25 rad/s, the fast rate nu (z_m - z)/(R m) is 3.8e3 /s, so h lambda
#: runs from 4 down to 0.24 (the transition out of the stiff regime: local rates 3.6 - 4.4); the same run
#: with m = 1 kg (fast rate 38 /s, non-stiff); the quasi-static run over three periods
CONVERGENCE = {
    "inertial": (None, False, 0.1, (100, 200, 400, 800, 1600)),
    "inertial_m1": (1.0, False, 0.75, (60, 120, 240, 480, 960)),
    "quasistatic": (None, True, 0.75, (60, 120, 240, 480, 960)),
}


def _start(p):
    """The steady sliding state with z raised 20 %: v stays > 0 while the oscillation decays."""
    return fixed_point_state(p, dz=0.2 * fixed_point_state(p)[2])


def _scale(p, y0):
    """Component scales (s, v, z) of the error norms."""
    return np.array([abs(y0[0]), p.V, p.z_m])


def _reference(p, qs, y0, t_end):
    """scipy DOP853 at rtol 1e-13 on the field of the derivation (quasi-static: (s, z), v = v_qs(s, z))."""
    sc = _scale(p, y0)
    if qs:
        f = numeric_rhs(p, inertia=False)
        sol = solve_ivp(lambda t, y: f(y), (0.0, t_end), [y0[0], y0[2]], method="DOP853", rtol=1e-13,
                        atol=1e-16 * sc[[0, 2]])
        s1, z1 = sol.y[:, -1]
        return np.array([s1, np.nan, z1])
    f = numeric_rhs(p, inertia=True)
    sol = solve_ivp(lambda t, y: f(y), (0.0, t_end), y0, method="DOP853", rtol=1e-13, atol=1e-16 * sc)
    return sol.y[:, -1]


def _step(cf, par, p, y, f, h, rtol, atol):
    """One engine Rodas4 step: ``(y1, f1, err, counts)``."""
    y1, f1 = np.empty(3), np.empty(3)
    work, counts = np.zeros((MATRIX_ROW + 3, 3)), np.zeros(N_COUNTS, dtype=np.int64)
    err = rodas4_step(cf.slide, cf.slide_jac, y, f, par, p.V, h, rtol, atol, y1, f1, work, counts)
    return y1, f1, err, counts


def _fixed_steps(p, qs, y0, t_end, n):
    """n Rodas4 steps of t_end / n; the smallest v met on the way (quasi-static: of the reduced field's v_qs)."""
    cf, par = _functions(p, qs)
    y = np.array(y0, dtype=float)
    f = _rates(cf, par, p.V, y)
    atol = 1e-8 * _scale(p, y0)
    vmin = p.V - f[0]
    for _ in range(n):
        y, f, _, counts = _step(cf, par, p, y, f, t_end / n, 1e-8, atol)
        vmin = min(vmin, p.V - f[0])                  # ds/dt = V - v (v_qs when quasi-static)
    assert (counts[C_FIELD], counts[C_JAC], counts[C_LU]) == (6, 1, 1)
    return y, vmin


def _slope(hs, errs):
    """Least-squares slope of log(err) against log(h)."""
    return float(np.polyfit(np.log(hs), np.log(errs), 1)[0])


@pytest.mark.slow  # a convergence study at six tolerances
@pytest.mark.parametrize("case", list(CONVERGENCE))
def test_rodas4_converges_with_order_4(case):
    """Fixed-step global error against DOP853 falls as h^4 (fitted slope 4 +- 0.3), v staying > 0."""
    m, qs, t_end, steps = CONVERGENCE[case]
    p = DRY_STABLE if m is None else DRY_STABLE.replace(m=m)
    y0 = _start(p)
    ref = _reference(p, qs, y0, t_end)
    sc = _scale(p, y0)
    errs = []
    cols = [0, 2] if qs else [0, 1, 2]              # the reduction's v column only follows (s, z)
    for n in steps:
        y, vmin = _fixed_steps(p, qs, y0, t_end, n)
        assert vmin > 0.0
        errs.append(float(np.max(np.abs(y - ref)[cols] / sc[cols])))
    slope = _slope(t_end / np.array(steps), errs)
    assert abs(slope - 4.0) < 0.3, (slope, errs)
    assert errs[-1] < 1e-8, errs


@pytest.mark.parametrize("qs", [False, True], ids=["inertial", "quasistatic"])
def test_rodas4_error_estimate_has_order_4(qs):
    """The embedded estimate of one step (local error of the order-3 solution) falls as h^4.

    Inertial: steps below the fast time scale (h lambda <= 0.4), where the estimate is asymptotic.
    """
    p = DRY_STABLE
    cf, par = _functions(p, qs)
    y0 = np.array(_start(p), dtype=float)
    f0 = _rates(cf, par, p.V, y0)
    atol = _scale(p, y0)
    if qs:
        atol[1] = np.inf                             # the reduction's v column only follows (s, z)
    hs = (0.75 / 160 if qs else 1e-4) / 2.0 ** np.arange(5)
    errs = [_step(cf, par, p, y0, f0, h, 0.0, atol)[2] for h in hs]
    slope = _slope(hs, errs)
    assert abs(slope - 4.0) < 0.3, (slope, errs)


# --------------------------------------------------------------------------- (d) stiffness
#: the wet preset stiffer than k* (k = 110 N/m slides unstably): slow rates 0.2 /s and 0.022 /s, fast 8.3e4 /s
WET_STABLE = preset("wet").replace(k=300.0)


@pytest.mark.parametrize("h", [1.0, 10.0])
def test_rodas4_is_stable_on_the_stiff_wet_preset(h):
    """Wet preset with inertia (fast rate nu (z_m - z)/(R m) ~ 8e4 /s): steps of 1 s and 10 s stay within the
    envelope of the exact solution (LSODA), follow its slow modes and relax to the steady state
    (L-stability), where RK4 at the same step blows up."""
    p = WET_STABLE
    cf, par = _functions(p)
    yc = fixed_point_state(p)
    sc = _scale(p, yc)
    y0 = fixed_point_state(p, dz=0.2 * yc[2])
    fast = -np.min(np.real(np.linalg.eigvals(_jac(cf, par, p.V, yc))))
    assert fast * h > 1e4                       # far beyond any explicit method's stability interval
    y = np.array(y0, dtype=float)
    f = _rates(cf, par, p.V, y)
    dev0 = float(np.max(np.abs(np.array(y0) - yc) / sc))
    field = numeric_rhs(p, inertia=True)
    exact = solve_ivp(lambda t, y: field(y), (0.0, 1000.0), y0, method="LSODA", rtol=1e-9, atol=1e-13 * sc,
                      dense_output=True).sol
    # the fast layer (t ~ 0.05 s) turns the z perturbation into one of v (scale V) about 100 times larger
    envelope = float(np.max(np.abs(exact(np.linspace(0.0, 1000.0, 20001)).T - yc) / sc))
    for i in range(round(1000.0 / h)):
        y, f, *_ = _step(cf, par, p, y, f, h, 1e-6, 1e-9 * sc)
        dev = float(np.max(np.abs(y - yc) / sc))
        assert np.isfinite(dev) and dev < 1.1 * envelope and y[1] > 0.0
        if i + 1 == round(100.0 / h):
            assert np.max(np.abs(y - exact(100.0)) / sc) < 1e-4 * h
    # the slow mode decays as exp(-0.022 t): e^-22 after 1000 s
    assert dev < 1e-6 * dev0, (dev, dev0)
    # the explicit contrast: RK4 at the same step leaves any bound within a few steps
    y = np.array(y0, dtype=float)
    with np.errstate(all="ignore"):
        for _ in range(5):
            f = _rates(cf, par, p.V, y)
            y1, f1 = np.empty(3), np.empty(3)
            rk4_step(cf.slide, cf.slide_jac, y, f, par, p.V, h, 0.0, sc, y1, f1, np.zeros((8, 3)),
                     np.zeros(N_COUNTS, dtype=np.int64))
            y = y1
    dev_rk4 = np.max(np.abs(y - yc) / sc)
    assert not dev_rk4 < 1e3
