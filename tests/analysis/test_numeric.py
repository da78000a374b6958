"""Lambdified checkers against evalf, numeric eigenvalues and finite differences."""
import numpy as np
import pytest
from _strategies import physical_params
from hypothesis import given

import granfric as g
from granfric.model.derivation import derive
from granfric.model.equations import PARAM_SYMBOLS, STATE, field, numeric_rhs


def _subs(p):
    return dict(zip(PARAM_SYMBOLS, p.as_dict().values()))


@given(physical_params())
def test_lambdified_equals_evalf(p):
    d = derive(True, False)
    sub = _subs(p)
    for name in ("k_star", "omega_sq", "crossing_speed", "F_c", "dFc_dV", "fp_s", "fp_z", "third_eigenvalue"):
        exact = float(d[name].evalf(30, subs=sub))
        got = float(g.lambdified(name)(*p.as_dict().values()))
        assert got == pytest.approx(exact, rel=1e-12, abs=0), name


@given(physical_params())
def test_purely_imaginary_pair_at_k_star(p):
    ks = float(g.k_star(p))
    assert np.isfinite(ks) and ks > 0
    ev = g.eigenvalues(p.replace(k=ks))
    pair = ev[np.argsort(-np.abs(ev.imag))][:2]
    w = float(g.hopf_omega(p))
    assert np.all(np.abs(pair.real) / np.abs(pair) < 1e-9)
    assert np.abs(pair.imag).max() == pytest.approx(w, rel=1e-9)
    assert g.eigenvalues(p.replace(k=ks))[-1].real < 0


@given(physical_params(quasistatic=True))
def test_purely_imaginary_pair_at_k_star_quasistatic(p):
    ks = float(g.k_star(p))
    assert ks == pytest.approx(float(g.k_star_quasistatic(p)), rel=1e-14)
    ev = g.eigenvalues(p.replace(k=ks))
    assert np.all(np.abs(ev.real) / np.abs(ev) < 1e-9)


@given(physical_params(stress=True))
def test_purely_imaginary_pair_stress_coupled(p):
    ks = float(g.k_star(p))
    if not np.isfinite(ks):  # the A F_ext term can remove the Hopf point; then omega^2 <= 0 or k* <= 0
        assert not g.has_hopf(p)
        return
    ev = g.eigenvalues(p.replace(k=ks))
    pair = ev[np.argsort(-np.abs(ev.imag))][:2]
    assert np.all(np.abs(pair.real) / np.abs(pair) < 1e-9)


@given(physical_params())
def test_routh_hurwitz_agrees_with_eigenvalues(p):
    ks = float(g.k_star(p))
    for factor in (0.5, 0.97, 1.03, 2.0):
        q = p.replace(k=ks * factor)
        assert g.is_stable(q) == bool(np.all(g.eigenvalues(q).real < 0)) == (factor > 1)


@given(physical_params())
def test_crossing_speed_by_eigenvector_perturbation(p):
    # independent numeric route: d(lambda)/dk = (w^H J_k v) / (w^H v) with left/right eigenvectors of
    # the numeric Jacobian at k*; J is affine in k so its central difference J_k is exact
    import scipy.linalg as sl

    ks = float(g.k_star(p))
    J = g.jacobian(p.replace(k=ks))
    h = 1e-3 * ks
    Jk = (g.jacobian(p.replace(k=ks + h)) - g.jacobian(p.replace(k=ks - h))) / (2 * h)
    lam, wl, vr = sl.eig(J, left=True, right=True)
    i = int(np.argmax(lam.imag))
    d = (wl[:, i].conj() @ Jk @ vr[:, i]) / (wl[:, i].conj() @ vr[:, i])
    assert d.real == pytest.approx(float(g.crossing_speed(p)), rel=1e-7)


def test_crossing_speed_by_finite_differences_dry():
    p = g.preset("dry")
    ks = float(g.k_star(p))
    h = 1e-4 * ks
    re = lambda kk: g.eigenvalues(p.replace(k=kk))[0].real
    fd = (re(ks + h) - re(ks - h)) / (2 * h)
    assert fd == pytest.approx(float(g.crossing_speed(p)), rel=1e-5)


@pytest.mark.parametrize("rel", [0.0, 1e-15, -1e-15])
def test_degenerate_line_is_not_a_hopf_point(rel):
    # beta/R = nu/eta (Eq. 13), exactly or to round-off: omega^2 is cancellation noise
    p = g.preset("dry", beta=90 * 8e-6 / 0.1 * (1 + rel))
    assert not g.has_hopf(p) and np.isnan(g.k_star(p)) and np.isnan(g.hopf_omega(p))


def test_just_off_the_degenerate_line_is_a_hopf_point():
    p = g.preset("dry", beta=90 * 8e-6 / 0.1 * (1 + 1e-8))
    ks = float(g.k_star(p))
    assert g.has_hopf(p) and ks > 0
    # k* is linear in (beta eta - R nu): Eq. (10) evaluated by hand
    expected = 1e-8 * 90 / 0.1 * 8e-6 / (8e-6 + 0.1 * p.V)
    assert float(g.k_star_quasistatic(p.replace(m=0))) == pytest.approx(expected, rel=1e-6)


def test_broadcast_million_velocities():
    p = g.preset("dry")
    V = np.logspace(-8, 0, 10**6)
    ks = g.k_star(p, V=V)
    assert ks.shape == V.shape and np.all(np.isfinite(ks))
    for i in (0, 123_456, 10**6 - 1):
        assert ks[i] == pytest.approx(float(g.k_star(p.replace(V=float(V[i])))), rel=1e-13)
    grid = g.k_star(p, V=V[:50, None], m=np.linspace(1e-3, 0.1, 7)[None, :])
    assert grid.shape == (50, 7)


def test_bad_overrides_rejected():
    p = g.preset("dry")
    with pytest.raises(g.ParameterError, match="'V' has non-physical value"):
        g.k_star(p, V=np.array([1e-3, -1.0]))
    with pytest.raises(g.ParameterError, match="must be finite"):
        g.k_star(p, k=np.nan)
    with pytest.raises(g.ParameterError, match="unknown parameter 'q'"):
        g.k_star(p, q=1.0)


def test_steady_friction_slope_finite_difference():
    p = g.preset("wet")
    h = 1e-12
    fd = (g.steady_friction(p, V=p.V + h) - g.steady_friction(p, V=p.V - h)) / (2 * h)
    assert float(fd) == pytest.approx(float(g.steady_friction_slope(p)), rel=1e-5)


@given(physical_params(stress=True))
def test_numeric_rhs_equals_evalf(p):
    f = numeric_rhs(p)
    y = np.array([float(g.fixed_point(p)["s"]) * 1.3, p.V * 0.7, p.z_m * 0.4])
    sub = {**_subs(p), **dict(zip(STATE, y))}
    exact = [float(e.evalf(30, subs=sub)) for e in field(True, True)]
    assert np.allclose(f(y), exact, rtol=1e-12, atol=0)


def test_fixed_point_is_a_zero_of_numeric_rhs():
    for name in ("dry", "wet", "relax"):
        p = g.preset(name)
        fp = g.fixed_point(p)
        y = np.array([fp["s"], fp["v"], fp["z"]], dtype=float)
        scale = np.array([p.V, p.V * p.k / (p.m * 1e3) + abs(float(p.k * fp["s"])) / p.m, p.z_m / p.eta])
        assert np.all(np.abs(numeric_rhs(p)(y)) <= 1e-9 * scale)
