"""Known-answer tests of the Hopf normal-form engine (granfric.analysis.normal_form).

Every expected value comes from a route independent of the engine's
projection formulas: the polar form of a normal form (r' = a r^3 + e r^5),
the Guckenheimer-Holmes planar formula (GH 1983, Eq. 3.4.11) applied after
bringing the system to normal coordinates, an explicit centre-manifold
reduction, or invariance properties.

Normalisation used throughout (see the engine's docstring): unit-norm q,
l1 = Re(c1)/omega.  For x' = -w y + ..., y' = w x + ... with polar form
r' = a r^3 + e r^5 this gives l1 = 2 a / w and l2 = 4 e / w (the unit-norm q
is sqrt(2) times the q of z = x + i y, and c_k scales as |q|^(2k)).
"""
from __future__ import annotations

import numpy as np
import pytest
import sympy as sp
from _reference import gh_centre_manifold_l1, gh_coefficient
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from granfric.analysis.normal_form import (
    HopfNormalForm,
    first_lyapunov_coefficient,
    planar_first_lyapunov_symbolic,
    second_lyapunov_coefficient,
)

x, y, w = sp.symbols("x y w", real=True)
R2 = x**2 + y**2


def hopf_nf(omega, a, b=0.0, e=0.0, f=0.0):
    """Real form of z' = i w z + (a + i b) z|z|^2 + (e + i f) z|z|^4, z = x + i y."""
    return [
        -omega * y + (a * x - b * y) * R2 + (e * x - f * y) * R2**2,
        omega * x + (b * x + a * y) * R2 + (f * x + e * y) * R2**2,
    ]


# ---------------------------------------------------------------------------
# 1. Hopf normal form, chosen l1 (both signs, several omega)
# ---------------------------------------------------------------------------
@pytest.mark.parametrize("omega", [0.5, 1.0, 3.7])
@pytest.mark.parametrize("l1", [-2.0, -0.1, 0.4, 5.0])
def test_hopf_normal_form_returns_chosen_l1(omega, l1):
    a = l1 * omega / 2  # polar form r' = a r^3  <->  l1 = 2a/omega
    res = first_lyapunov_coefficient(hopf_nf(omega, a, b=0.37), (x, y), {x: 0, y: 0})
    assert isinstance(res, HopfNormalForm)
    assert res.l1 == pytest.approx(l1, rel=1e-12, abs=1e-14)
    assert res.omega == pytest.approx(omega, rel=1e-13)
    assert res.c1.real == pytest.approx(omega * l1, rel=1e-12)
    assert res.criticality == ("subcritical" if l1 > 0 else "supercritical")
    assert res.genuine
    # normalisation: unit q, <p, q> = 1, eigen-equations
    A = np.array([[0, -omega], [omega, 0]])
    assert np.linalg.norm(res.q) == pytest.approx(1, abs=1e-14)
    assert np.vdot(res.p, res.q) == pytest.approx(1, abs=1e-14)
    np.testing.assert_allclose(A @ res.q, 1j * omega * res.q, atol=1e-13)
    np.testing.assert_allclose(A.T @ res.p, -1j * omega * res.p, atol=1e-13)


def test_hopf_normal_form_exact_rational_point():
    """Sympy Rationals in the field and in `at` are accepted."""
    om, a = sp.Rational(3, 2), sp.Rational(-1, 3)
    res = first_lyapunov_coefficient(hopf_nf(om, a), (x, y), {"x": sp.Integer(0), "y": 0})
    assert res.l1 == pytest.approx(float(2 * a / om), rel=1e-13)


# ---------------------------------------------------------------------------
# 2. Bautin normal form, chosen l2 (l1 = 0), also after a nonlinear change
# ---------------------------------------------------------------------------
@pytest.mark.parametrize("omega,l2", [(1.0, -1.0), (2.5, 0.8), (0.3, 3.0)])
def test_bautin_normal_form_returns_chosen_l2(omega, l2):
    e = l2 * omega / 4
    res = second_lyapunov_coefficient(hopf_nf(omega, 0.0, b=0.2, e=e, f=-0.4), (x, y), {x: 0, y: 0})
    assert res.l1 == 0.0 or abs(res.l1) < 1e-15
    assert res.l2 == pytest.approx(l2, rel=1e-12)
    # l1 = 0 exactly: its enclosure contains 0, so the sign is undecided (degenerate is kept for
    # l1 = 0 by derivation, the quasi-static centre)
    assert res.l1_enclosure[0] <= 0.0 <= res.l1_enclosure[1]
    assert res.criticality == "undecided"


def _near_identity_change(fld, state, h, order=5):
    """Field in y where x = y + h(y): y' = (I + Dh)^-1 f(y + h(y)), Taylor-truncated at `order`.

    The truncation changes only terms of degree > order, which do not enter
    l1 (order 3) or l2 (order 5).
    """
    eps = sp.Symbol("eps")
    sc = {s_: eps * s_ for s_ in state}
    Dh = sp.Matrix(h).jacobian(state)
    Xs = [s_ + hi for s_, hi in zip(state, h)]
    fx = sp.Matrix([fi.subs(dict(zip(state, Xs)), simultaneous=True) for fi in fld])
    n = len(state)
    inv = sp.eye(n)
    term = sp.eye(n)
    for _ in range(order):  # Neumann series (I + Dh)^-1 = sum (-Dh)^k
        term = -term * Dh
        inv = inv + term
    out = []
    for e_ in inv * fx:
        ser = sp.expand(e_.subs(sc, simultaneous=True))
        out.append(sp.expand(sum(ser.coeff(eps, d) for d in range(order + 1))))
    return out


@pytest.mark.slow  # symbolic l2 of a transformed field
def test_bautin_invariant_under_nonlinear_change_and_rotation():
    """l1 = 0 and l2 survive x = y + h(y) with quadratic+cubic h, then a rotation.

    This exercises every term of the l2 formula (B, C, D, E, h20, h11, h30,
    h21, h31, h22), which all vanish for the bare normal form.
    """
    omega, l2 = 1.3, -0.7
    fld = hopf_nf(omega, 0.0, b=0.5, e=l2 * omega / 4, f=0.1)
    h = [sp.Rational(3, 10) * x**2 - sp.Rational(1, 2) * x * y + sp.Rational(1, 5) * y**3,
         sp.Rational(2, 5) * y**2 + sp.Rational(1, 4) * x * y - sp.Rational(1, 3) * x**2 * y]
    g = _near_identity_change(fld, (x, y), h)
    th = 0.6
    Q = sp.Matrix([[sp.cos(th), -sp.sin(th)], [sp.sin(th), sp.cos(th)]])
    Xr = Q * sp.Matrix([x, y])
    g_rot = list(Q.T * sp.Matrix([gi.subs({x: Xr[0], y: Xr[1]}, simultaneous=True) for gi in g]))
    res = second_lyapunov_coefficient(g_rot, (x, y), {x: 0, y: 0})
    assert abs(res.l1) < 1e-12
    assert res.l2 == pytest.approx(l2, rel=1e-10)


def test_l1_invariant_under_nonlinear_change():
    omega, l1 = 2.0, -0.6
    fld = hopf_nf(omega, l1 * omega / 2, b=-0.3)
    h = [x**2 - 2 * x * y + y**2 / 3, -x * y + 0.5 * y**2 + x**3]
    res = first_lyapunov_coefficient(_near_identity_change(fld, (x, y), h, order=3), (x, y), {x: 0, y: 0})
    assert res.l1 == pytest.approx(l1, rel=1e-12)


# ---------------------------------------------------------------------------
# 3. Brusselator: closed form along the Hopf line b = 1 + a^2
# ---------------------------------------------------------------------------
A_ = sp.Symbol("a", positive=True)


def brusselator(a, b):
    return [a - (b + 1) * x + x**2 * y, b * x - x**2 * y]


def brusselator_l1_closed_form(a):
    """l1 = -(a^2 + 2) / (2 a (2 a^2 + 1)) at x = a, y = b/a, b = 1 + a^2 (omega = a).

    Derived by hand via GH after x - x0 = T u with T = [Re v, -Im v],
    v = (a^2, i a - a^2): the GH coefficient is a_GH = -a^2 (a^2 + 2)/8 and
    |v/2|^2 = (2 a^4 + a^2)/4.  Re-derived symbolically in
    :func:`test_brusselator_closed_form_by_gh_route`.
    """
    return -(a**2 + 2) / (2 * a * (2 * a**2 + 1))


def test_brusselator_closed_form_by_gh_route():
    """Symbolic: GH in normal coordinates gives the closed form exactly."""
    a = A_
    b = 1 + a**2
    u1, u2 = sp.symbols("u1 u2", real=True)
    v = sp.Matrix([a**2, sp.I * a - a**2])
    T = sp.Matrix.hstack(v.applyfunc(sp.re), -v.applyfunc(sp.im))
    X = sp.Matrix([a, b / a]) + T * sp.Matrix([u1, u2])
    U = sp.simplify(T.inv() * sp.Matrix(brusselator(a, b)).subs({x: X[0], y: X[1]}, simultaneous=True))
    assert sp.simplify(U.jacobian([u1, u2]).subs({u1: 0, u2: 0}) - sp.Matrix([[0, -a], [a, 0]])) == sp.zeros(2)
    a_gh = gh_coefficient(U[0] + a * u2, U[1] - a * u1, u1, u2, a)
    assert sp.simplify(a_gh + a**2 * (a**2 + 2) / 8) == 0
    l1 = a_gh / (a * sp.simplify((v.norm() / 2) ** 2))
    assert sp.simplify(l1 - brusselator_l1_closed_form(a)) == 0


def test_brusselator_symbolic_planar_engine_matches_closed_form():
    a = A_
    b = 1 + a**2
    l1 = planar_first_lyapunov_symbolic(brusselator(a, b), (x, y), {x: a, y: b / a}, a)
    assert sp.simplify(l1 - brusselator_l1_closed_form(a)) == 0


@pytest.mark.parametrize("a", [0.3, 1.0, 2.0, 7.5])
def test_brusselator_numeric_along_hopf_line(a):
    b = 1 + a * a
    res = first_lyapunov_coefficient(brusselator(a, b), (x, y), {x: a, y: b / a})
    assert res.omega == pytest.approx(a, rel=1e-12)
    assert res.l1 == pytest.approx(brusselator_l1_closed_form(a), rel=1e-10)
    assert res.criticality == "supercritical"


def test_brusselator_with_parameters_as_symbols():
    a_s, b_s = sp.symbols("a b", positive=True)
    res = first_lyapunov_coefficient(brusselator(a_s, b_s), (x, y), {x: 2.0, y: 2.5, a_s: 2.0, "b": 5.0})
    assert res.l1 == pytest.approx(brusselator_l1_closed_form(2.0), rel=1e-10)


# ---------------------------------------------------------------------------
# 4. Lorenz at its Hopf point (subcritical)
# ---------------------------------------------------------------------------
def lorenz(sigma, rho, beta):
    X, Y, Z = x, y, w
    return [sigma * (Y - X), rho * X - Y - X * Z, X * Y - beta * Z]


def test_lorenz_hopf_subcritical_matches_centre_manifold_reduction():
    sigma, beta = sp.Integer(10), sp.Rational(8, 3)
    rho = sigma * (sigma + beta + 3) / (sigma - beta - 1)  # 470/19
    assert rho == sp.Rational(470, 19)
    xe = sp.sqrt(beta * (rho - 1))
    x0 = (xe, xe, rho - 1)
    fld = lorenz(sigma, rho, beta)
    res = first_lyapunov_coefficient(fld, (x, y, w), dict(zip((x, y, w), x0)))
    # omega^2 = sigma (sigma + 1)... from the cubic: lambda^3 + (s+b+1) l^2 + b(r+s) l + 2 s b (r-1)
    omega2 = float(beta * (rho + sigma))
    assert res.omega == pytest.approx(np.sqrt(omega2), rel=1e-12)
    assert res.genuine
    assert res.l1 > 0 and res.criticality == "subcritical"
    expected = gh_centre_manifold_l1(fld, (x, y, w), [float(c) for c in x0])
    assert res.l1 == pytest.approx(expected, rel=1e-8)


# ---------------------------------------------------------------------------
# 5. planar normal form embedded in 3-D by a rotation, extra damped direction
# ---------------------------------------------------------------------------
@pytest.mark.parametrize("l1", [-1.5, 0.8])
def test_embedded_planar_normal_form_3d(l1):
    omega, gamma = 1.7, 2.3
    planar = hopf_nf(omega, l1 * omega / 2, b=0.4)
    # the damped direction is slaved (w' = -gamma w + x^2 + x y) but does not feed back
    fld3 = planar + [-gamma * w + x**2 + x * y]
    Q = sp.Matrix(sp.rot_axis1(0.4)) * sp.Matrix(sp.rot_axis3(1.1)) * sp.Matrix(sp.rot_axis2(-0.7))
    X, Y, W = sp.symbols("X Y W", real=True)
    old = Q.T * sp.Matrix([X, Y, W])  # (x, y, w) = Q^T (X, Y, W)
    rot = list(Q * sp.Matrix([fi.subs({x: old[0], y: old[1], w: old[2]}, simultaneous=True) for fi in fld3]))
    res = first_lyapunov_coefficient(rot, (X, Y, W), {X: 0, Y: 0, W: 0})
    assert res.l1 == pytest.approx(l1, rel=1e-12)
    assert res.genuine
    assert sorted(np.round(res.eigenvalues.real, 12)) == pytest.approx([-gamma, 0, 0], abs=1e-12)
    assert res.l1 == pytest.approx(gh_centre_manifold_l1(rot, (X, Y, W), [0, 0, 0]), rel=1e-9)


def test_centre_manifold_route_with_feedback_3d():
    """A 3-D field where the slaved direction feeds back: engine vs CM + GH."""
    fld = [-y + x * w + x**2 * y, x + y * w - 0.5 * x**3, -w + x**2 + 2 * x * y - y**2]
    res = first_lyapunov_coefficient(fld, (x, y, w), {x: 0, y: 0, w: 0})
    assert res.l1 == pytest.approx(gh_centre_manifold_l1(fld, (x, y, w), [0, 0, 0]), rel=1e-9)


# ---------------------------------------------------------------------------
# 6. degenerate centres: l1 = 0 to round-off
# ---------------------------------------------------------------------------
def test_lotka_volterra_centre():
    """x' = x(1 - y), y' = y(x - 1): first integral x - ln x + y - ln y."""
    fld = [x * (1 - y), y * (x - 1)]
    res = second_lyapunov_coefficient(fld, (x, y), {x: 1, y: 1})
    assert abs(res.l1) < 1e-14
    assert abs(res.l2) < 1e-13
    # l1 = 0 exactly: the enclosure contains 0 and the sign stays undecided (no guess from round-off)
    assert res.l1_enclosure[0] <= 0.0 <= res.l1_enclosure[1]
    assert res.criticality == "undecided"


def test_reversible_centre():
    """x' = -y + x y, y' = x + x^2 - y^2 is reversible under (x, y, t) -> (x, -y, -t)."""
    fld = [-y + x * y, x + x**2 - y**2]
    res = first_lyapunov_coefficient(fld, (x, y), {x: 0, y: 0})
    assert abs(res.l1) < 1e-14


# ---------------------------------------------------------------------------
# 7. property tests: linear changes of coordinates
# ---------------------------------------------------------------------------
def _transform(fld, state, T, x0):
    """x = x0 + T y  ->  y' = T^-1 f(x0 + T y)."""
    Tm = sp.Matrix(T)
    X = sp.Matrix(x0) + Tm * sp.Matrix(state)
    return list(Tm.inv() * sp.Matrix([fi.subs(dict(zip(state, X)), simultaneous=True) for fi in fld]))


finite = st.floats(-2, 2, allow_nan=False, allow_infinity=False)
#: largest condition number of the random change of coordinates (round-off grows with it)
MAX_COND = 20.0


@pytest.mark.slow  # symbolic l1 of a transformed field
@settings(max_examples=12, deadline=None)
@given(st.lists(finite, min_size=4, max_size=4), st.floats(0.4, 3.0))
def test_l1_under_general_linear_change(entries, a):
    """l1_y = l1_x / |T^-1 q_x|^2 (the unit-norm q changes), sign invariant."""
    T = np.array(entries, dtype=float).reshape(2, 2)
    # the identity holds for every invertible T; the tolerances below hold for a well-conditioned one
    assume(abs(np.linalg.det(T)) >= 0.2 and np.linalg.cond(T) <= MAX_COND)
    b = 1 + a * a
    fld = brusselator(a, b)
    rx = first_lyapunov_coefficient(fld, (x, y), {x: a, y: b / a})
    gy = _transform(fld, (x, y), T, [a, b / a])
    ry = first_lyapunov_coefficient(gy, (x, y), {x: 0, y: 0})
    scale = np.linalg.norm(np.linalg.solve(T, rx.q)) ** 2
    assert ry.l1 == pytest.approx(rx.l1 / scale, rel=1e-8)
    assert np.sign(ry.l1) == np.sign(rx.l1)
    assert ry.omega == pytest.approx(rx.omega, rel=1e-10)


@settings(max_examples=8, deadline=None)
@given(st.floats(0, 2 * np.pi), st.floats(0, 2 * np.pi), st.floats(0, 2 * np.pi))
def test_l1_invariant_under_rotation_3d(t1, t2, t3):
    sigma, beta = 10.0, 8.0 / 3.0
    rho = sigma * (sigma + beta + 3) / (sigma - beta - 1)
    xe = np.sqrt(beta * (rho - 1))
    x0 = [xe, xe, rho - 1]
    fld = lorenz(sigma, rho, beta)
    r0 = first_lyapunov_coefficient(fld, (x, y, w), dict(zip((x, y, w), x0)))
    Q = np.array(sp.rot_axis1(t1) * sp.rot_axis2(t2) * sp.rot_axis3(t3), dtype=float)
    r1 = first_lyapunov_coefficient(_transform(fld, (x, y, w), Q, x0), (x, y, w), {x: 0, y: 0, w: 0})
    assert r1.l1 == pytest.approx(r0.l1, rel=1e-8)


# ---------------------------------------------------------------------------
# 8. errors
# ---------------------------------------------------------------------------
def test_not_a_hopf_point_raises_with_eigenvalues():
    with pytest.raises(ValueError, match=r"no purely imaginary pair.*eigenvalues: .*-1"):
        first_lyapunov_coefficient([-x + y, -x - y], (x, y), {x: 0, y: 0})
    # neutral saddle (trace zero, real pair) is not Hopf either
    with pytest.raises(ValueError, match="no purely imaginary pair"):
        first_lyapunov_coefficient([y, x + x**2], (x, y), {x: 0, y: 0})
    # Brusselator off its Hopf line
    with pytest.raises(ValueError, match="eigenvalues"):
        first_lyapunov_coefficient(brusselator(1.0, 1.5), (x, y), {x: 1.0, y: 1.5})


def test_not_an_equilibrium_raises():
    with pytest.raises(ValueError, match="not an equilibrium"):
        first_lyapunov_coefficient(hopf_nf(1.0, 1.0), (x, y), {x: 0.5, y: 0.0})


def test_missing_symbol_raises():
    a_s = sp.Symbol("a")
    with pytest.raises(ValueError, match="no value for symbol"):
        first_lyapunov_coefficient(brusselator(a_s, 2.0), (x, y), {x: 1.0, y: 2.0})


def test_non_genuine_flag_for_extra_centre_direction():
    """A third eigenvalue on the imaginary axis (here 0 would be resonant, use +-2.7i... ) ->

    with a 4-D field whose second pair is also imaginary, the point is not a
    codimension-one Hopf point: genuine is False.
    """
    u, vv = sp.symbols("u vv", real=True)
    fld = hopf_nf(1.0, -0.5) + [-2.7 * vv, 2.7 * u]
    res = first_lyapunov_coefficient(fld, (x, y, u, vv), {x: 0, y: 0, u: 0, vv: 0})
    assert not res.genuine
