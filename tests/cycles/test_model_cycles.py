"""Periodic orbits of model files (:func:`granfric.cycles.cycle.find_cycle`) against independent routes.

- the paper's ``Params`` and the ``lzh`` file's own values are one call and one cycle;
- a small rate-and-state cycle near a supercritical Hopf point against scipy Radau with its own
  section event (the return time, the return point and a finite-difference return map).
"""
import numpy as np
import pytest
import sympy as sp
from scipy.integrate import solve_ivp

from granfric import find_cycle, preset
from granfric.analysis.hopf import critical_stiffness, jacobian_at, steady_values
from granfric.cycles.cycle import CycleError
from granfric.model.catalog import load_model
from granfric.simulation.engine_run import default_atol


def test_lzh_file_values_and_the_paper_preset_give_one_cycle():
    model = load_model("lzh")
    orbit = find_cycle(model.values("dry"), settle=10.0)
    cycle = find_cycle(preset("dry"))
    assert orbit.kind == cycle.kind == "stick-slip"
    assert orbit.period == pytest.approx(cycle.period, rel=1e-11)
    assert orbit.y0[0] == pytest.approx(cycle.y0[0], rel=1e-8) and orbit.y0[2] == pytest.approx(cycle.y0[2], rel=1e-8)
    # the stick collapses the map almost to a point: the multipliers are tiny (4.15e-7 and 3e-12)
    assert abs(orbit.multipliers[0] - cycle.multipliers[0]) < 1e-8 and orbit.stable


@pytest.fixture(scope="module")
def near_hopf():
    """rate-state-ageing, lab, V = 3 mm/s (l1 < 0: supercritical), k = 0.999 k*."""
    model = load_model("rate-state-ageing")
    p = model.values("lab", V=3e-3)
    k_star = critical_stiffness(p)
    omega = float(np.abs(np.linalg.eigvals(jacobian_at(p.replace(k=k_star))).imag).max())
    return model, p, k_star, 2 * np.pi / omega


def _scipy_return(model, p, y0, T):
    """Return time and point on v = V (upward) by scipy Radau at rtol 1e-12 on the lambdified field."""
    ys, subs = model.state_symbols(True), p.subs()
    field = sp.Matrix([sp.sympify(f).subs(subs) for f in model.field(True)])
    f = sp.lambdify([ys], list(field))
    J = sp.lambdify([ys], field.jacobian(list(ys)).tolist())
    V = p["V"]

    def section(t, y):
        return y[1] - V
    section.direction = 1.0

    atol = 1e-12 * default_atol(model, p, steady_values(p)[0], 1.0)
    sol = solve_ivp(lambda t, y: f(y), (0.0, 1.5 * T), y0, method="Radau", rtol=1e-12, atol=atol,
                    jac=lambda t, y: np.array(J(y), dtype=float), events=section)
    t_ev = sol.t_events[0]
    i = int(np.argmax(t_ev > 0.25 * T))
    return float(t_ev[i]), sol.y_events[0][i]


def test_small_rate_state_cycle_returns_as_scipy_says(near_hopf):
    model, p, k_star, T_lin = near_hopf
    q = p.replace(k=0.999 * k_star)
    orbit = find_cycle(q, settle=200 * T_lin)
    assert orbit.kind == "smooth" and orbit.period == pytest.approx(T_lin, rel=2e-3)
    T_ref, y_ref = _scipy_return(model, q, orbit.y0, orbit.period)
    assert T_ref == pytest.approx(orbit.period, rel=1e-9)                # measured: see the closing table
    sc = default_atol(model, q, steady_values(q)[0], 1.0)
    assert np.max(np.abs(y_ref - orbit.y0) / (sc + np.abs(orbit.y0))) < 1e-8
    # the multiplier against central differences of scipy's return map (steps 1e-6 of each scale)
    x0 = orbit.y0
    DP = np.empty((2, 2))
    for col, i in enumerate((0, 2)):
        d = np.zeros(3)
        d[i] = 1e-6 * sc[i]
        plus, minus = _scipy_return(model, q, x0 + d, orbit.period)[1], _scipy_return(model, q, x0 - d, orbit.period)[1]
        DP[:, col] = (plus - minus)[[0, 2]] / (2 * d[i])
    mu_ref = np.sort(np.abs(np.linalg.eigvals(DP)))[::-1]
    assert np.abs(orbit.multipliers[0]) == pytest.approx(mu_ref[0], abs=1e-4)
    assert orbit.stable is True and np.abs(orbit.multipliers[0]) < 1.0      # supercritical: a stable cycle


def test_no_cycle_on_the_stable_side_of_a_supercritical_hopf_point(near_hopf):
    _model, p, k_star, T_lin = near_hopf
    with pytest.raises(CycleError, match=r"settles|did not converge|no return|converged to steady sliding"):
        find_cycle(p.replace(k=1.001 * k_star), settle=200 * T_lin)


def test_steady_sliding_on_the_section_is_not_reported_as_a_cycle():
    """V = 0.3 mm/s (l1 > 0: subcritical), k = 1.001 k*: steady sliding is linearly stable and the run from it
    settles; steady sliding lies on the section v = V, and Newton's fixed point there is no cycle."""
    model = load_model("rate-state-ageing")
    p = model.values("lab", V=3e-4)
    k_star = critical_stiffness(p)
    T_lin = 2 * np.pi / float(np.abs(np.linalg.eigvals(jacobian_at(p.replace(k=k_star))).imag).max())
    with pytest.raises(CycleError, match="converged to steady sliding, not a cycle"):
        find_cycle(p.replace(k=1.001 * k_star), settle=200 * T_lin)
