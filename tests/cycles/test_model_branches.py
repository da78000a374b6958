r"""Branches of cycles of model files (:func:`granfric.cycles.continuation.continue_cycles`) and the generic
continuer (:mod:`granfric.cycles.continuer`), against independent routes.

- the continuer on ``x^2 + P = 0``: the fold at ``(0, 0)`` and the point on a bound, to Newton's tolerance;
- the ageing law near its Bautin point ``V_B``: the fold of cycles born at a subcritical Hopf point
  ``V_H = V_B (1 - d)`` lies at ``V_F - V_H = alpha_F / alpha'(V)`` with ``alpha_F = omega l1^2 / (4 l2)`` (the
  normal form ``rho' = rho (alpha + omega l1 rho^2 + omega l2 rho^4)``, ``l = Re c / omega``; its cycles are
  ``alpha = -omega (l1 rho^2 + l2 rho^4)``, extreme at ``rho^2 = -l1 / (2 l2)``): ``|V_F - V_H| ~ d^2`` since
  ``l1 ~ d``; l1 and l2 from :func:`second_lyapunov_coefficient` at each Hopf point, ``alpha'`` from central
  differences of the eigenvalues;
- the period and the Floquet multipliers of cycles of the branch against scipy DOP853 with its own section event
  on the lambdified field (in coordinates about steady sliding) and its own differenced return map.
"""
import math

import numpy as np
import pytest
import sympy as sp
from _normal_form import critical_eigenvalue, normal_form_fold_offset
from scipy.integrate import solve_ivp

from granfric.analysis.hopf import hopf_curve, steady_values
from granfric.cycles.continuation import continue_cycles
from granfric.cycles.continuer import Settings, continue_branch
from granfric.model.catalog import load_model

#: the ageing law's lab Bautin point (model_bautin_points; l1 > 0 below it)
V_B = 1.1750369673e-3
#: relative distances below V_B of the Hopf points
DISTANCES = (0.005, 0.01, 0.02, 0.04)


class Parabola:
    """``x^2 + P = 0`` in ``w = (x, P)``: a fold at ``(0, 0)``."""

    parameter_index = 1
    test_names = ("fold",)

    def residual(self, w):
        return np.array([w[0] ** 2 + w[1]])

    def jacobian(self, w):
        return np.array([[2 * w[0], 1.0]])

    def parameter(self, w):
        return float(w[1])

    def measure(self, w, tangent, jacobian):
        return None

    def tests(self, w, tangent, data):
        return [tangent[1]]

    def end(self, w, data):
        return None


@pytest.mark.parametrize("chord", [False, True])
def test_continuer_locates_the_fold_of_a_parabola_to_newton_tolerance(chord):
    s = Settings(ds=0.1, ds_max=0.2, newton_tol=1e-13, locate_tol=1e-12, chord=chord,
                 newton_maxiter=30 if chord else 10, fast_iterations=12 if chord else 3,
                 slow_iterations=20 if chord else 5)
    res = continue_branch(Parabola(), np.array([-1.0, -1.0]), np.array([1.0, 1.0]), bounds=(-2.0, 0.5), settings=s)
    (fold,) = [e for e in res.events if e.name == "fold"]
    # the corrector leaves |x^2 + P| at round-off; on the hyperplane of the location x is fixed to the
    # final bracket (1e-12 in sigma), so P = -x^2 is within Newton's tolerance of 0
    assert abs(fold.point.w[0]) < s.locate_tol and abs(fold.point.w[1]) < s.newton_tol
    assert res.end == "bound"
    end = res.points[-1].w
    assert end[1] == pytest.approx(-2.0, abs=s.newton_tol) and end[0] == pytest.approx(math.sqrt(2), abs=1e-12)
    # a last correction below newton_tol leaves |R| below |R_w| newton_tol, |R_w| <= 2 sqrt(2) + 1 on the branch
    assert all(abs(p.w[0] ** 2 + p.w[1]) < 4 * s.newton_tol for p in res.points)


# ---------------------------------------------------------------------------
# the fold of cycles near the Bautin point
# ---------------------------------------------------------------------------
@pytest.fixture(scope="module")
def ageing():
    model = load_model("rate-state-ageing")
    return model, model.values("lab")


@pytest.fixture(scope="module")
def folds(ageing):
    model, p = ageing
    out = []
    for d in DISTANCES:
        V_H = V_B * (1 - d)
        k = float(hopf_curve(p, [V_H], certify="none").k_star[0])
        q = p.replace(k=k, V=V_H)
        br = continue_cycles(q, "V", V_H * (1 - 1e-3), V_H * (1 + 1e-3), stop_at="fold", progress=False)
        predicted, nf = normal_form_fold_offset(model, q, "V")
        out.append(dict(d=d, k=k, branch=br, predicted=predicted, nf=nf, q=q))
    return out


def test_hopf_points_are_where_the_pair_crosses(folds):
    for f in folds:
        (hopf,) = f["branch"].special("hopf")
        assert hopf.value == pytest.approx(V_B * (1 - f["d"]), rel=1e-9)     # k*(V_H) = k: the same point
        assert f["nf"].l1 > 0 and f["nf"].l2 < 0                                # subcritical, beside a Bautin point


def test_fold_distance_shrinks_like_the_square_of_the_distance_to_bautin(folds):
    d = np.array([f["d"] for f in folds])
    dV = np.array([f["branch"].special("fold")[0].value - f["branch"].special("hopf")[0].value for f in folds])
    assert np.all(dV < 0)                               # the fold lies on the stable side, V_F < V_H
    for f in folds:
        (fold,) = f["branch"].special("fold")
        mu = fold.cycle.multipliers[np.argmin(np.abs(fold.cycle.multipliers - 1))]
        assert abs(mu - 1) < 1e-6                       # a multiplier +1 at the turning point
    # |dV| = C d^2 (1 + c1 d + ...): the fitted log-log slope is 2 + c1 d to first order; with the
    # first-order term fitted too, 2 is left with the O(d^2) terms (below 0.01 over d <= 0.04)
    slope = np.polyfit(np.log(d), np.log(-dV), 1)[0]
    X = np.column_stack([np.ones_like(d), np.log(d), d])
    coef = np.linalg.lstsq(X, np.log(-dV), rcond=None)[0]
    print(f"\n  d {d}\n  V_F - V_H {dV} m/s\n  slope {slope:.5f}, with the O(d) term {coef[1]:.5f}")
    assert slope == pytest.approx(2.0, abs=0.05)
    assert coef[1] == pytest.approx(2.0, abs=0.01)


def test_fold_distance_prefactor_is_the_normal_forms(folds):
    """``(V_F - V_H) / (alpha_F / alpha')`` = 1 + O(d): the quintic normal form's truncation (the next term is
    ``rho^6 ~ d^3`` against ``alpha ~ d^2``) and the parameter dependence of its coefficients."""
    d = np.array([f["d"] for f in folds])
    ratio = np.array([(f["branch"].special("fold")[0].value - f["branch"].special("hopf")[0].value) / f["predicted"]
                      for f in folds])
    b, a = np.polyfit(d, ratio, 1)
    print(f"\n  ratio measured / normal form {ratio}, linear fit {a:.5f} + {b:.4f} d")
    assert np.all(np.abs(ratio - 1) < 3 * d)            # the O(d) correction, |b| measured near 2
    assert a == pytest.approx(1.0, abs=5e-3)            # extrapolated to the Bautin point


# ---------------------------------------------------------------------------
# one cycle of the branch against scipy
# ---------------------------------------------------------------------------
def _scipy_map(model, p, rtol):
    """``x -> (P(x), T(x))`` on v = V (upward) by DOP853 on the field in coordinates ``u = y - y_ss``."""
    y_ss = steady_values(p)[0]
    ys = model.state_symbols(True)
    field = [sp.sympify(f).subs(p.subs()) for f in model.field(True)]
    f = sp.lambdify([ys], field)
    V = p["V"]
    omega = abs(critical_eigenvalue(model, p).imag)
    scale = np.array([V / omega, V, y_ss[2]])

    def section(t, u):
        return u[1]
    section.direction = 1.0

    def run(x, T):
        u0 = np.array([x[0], V, x[1]]) - y_ss
        sol = solve_ivp(lambda t, u: f(y_ss + u), (0.0, 1.5 * T), u0, method="DOP853", rtol=rtol,
                        atol=rtol * scale, events=section, dense_output=False)
        t_ev = sol.t_events[0]
        i = int(np.argmax(t_ev > 0.25 * T))
        y1 = y_ss + sol.y_events[0][i]
        return np.array([y1[0], y1[2]]), float(t_ev[i])

    return run, scale


@pytest.mark.parametrize("which", ["middle", "fold"])
def test_cycle_period_and_multipliers_against_scipy(folds, ageing, which):
    model, _p = ageing
    f = folds[2]                                        # d = 0.02
    br = f["branch"]
    points = br.branches[0].points
    pt = points[len(points) // 2] if which == "middle" else br.special("fold")[0].cycle
    y0 = pt.y0
    q = pt.params
    rtol = 1e-12
    run, scale = _scipy_map(model, q, rtol)
    x0 = np.delete(y0, 1)
    x1, T = run(x0, pt.period)
    # return time: both runs at rtol 1e-12 over one period; measured agreement is quoted in the report
    assert pytest.approx(pt.period, rel=1e-9) == T
    sx = scale[[0, 2]]
    assert np.max(np.abs(x1 - x0) / sx) < 1e-8        # x0 is a fixed point of scipy's map too
    h = 1e-4
    DP = np.empty((2, 2))
    for j in range(2):
        dx = np.zeros(2)
        dx[j] = h * sx[j]
        DP[:, j] = (run(x0 + dx, T)[0] - run(x0 - dx, T)[0]) / (2 * h) / sx
    mu_ref = np.sort(np.abs(np.linalg.eigvals(DP)))[::-1]
    mu = np.abs(pt.multipliers)
    print(f"\n  {which}: V = {q['V']:.12g} T {pt.period:.12g} scipy {T:.12g} (rel {T / pt.period - 1:.2g}); "
          f"|mu| {mu} scipy {mu_ref}")
    # central differences at h = 1e-4 of the scales (truncation (h / amplitude)^2 ~ 1e-7 of a cycle of
    # half-range 0.1 V or more) and round-off rtol / h = 1e-8 on each side
    assert mu[0] == pytest.approx(mu_ref[0], abs=1e-6)
    assert mu[1] < 1e-6 and mu_ref[1] < 1e-6
    if which == "fold":                                 # scipy's map has its multiplier +1 there too
        assert mu_ref[0] == pytest.approx(1.0, abs=1e-6)
