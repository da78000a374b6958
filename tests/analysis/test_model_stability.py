"""Stability of any model file, against published results and an independent numeric route."""
from __future__ import annotations

import numpy as np
import pytest
import sympy as sp
from scipy.optimize import brentq, root

from granfric.analysis.compiled import _l1_mp
from granfric.analysis.hopf import critical_stiffness, steady_values
from granfric.analysis.numeric import hopf_omega, k_star, k_star_quasistatic
from granfric.analysis.stability import stability_point
from granfric.model.catalog import load_model, model_from_toml
from granfric.model.linear import linearize
from granfric.model.params import preset


@pytest.mark.parametrize("name", ["rate-state-ageing", "rate-state-slip"])
def test_rate_state_critical_stiffness_is_ruinas_and_rice_ruinas(name):
    """Quasi-static k* = sigma (b - a)/Dc (Ruina 1983); with inertia times 1 + m V^2/(sigma a Dc)
    (Rice and Ruina 1983), as exact symbolic equalities."""
    M = load_model(name)
    sigma, a, b, Dc, m, V = (M.symbols[n] for n in ("sigma", "a", "b", "Dc", "m", "V"))
    (k_qs,) = linearize(M, inertia=False).k_star
    (k_in,) = linearize(M, inertia=True).k_star
    assert sp.simplify(k_qs - sigma * (b - a) / Dc) == 0
    assert sp.simplify(k_in - sigma * (b - a) / Dc * (1 + m * V**2 / (sigma * a * Dc))) == 0


@pytest.mark.parametrize("name", ["rate-state-ageing", "rate-state-slip"])
def test_rate_state_hopf_frequency(name):
    """omega = (V/Dc) sqrt((b - a)/a) at k* (Rice and Ruina 1983), with and without inertia."""
    M = load_model(name)
    for m in (0.01, 0.0, 5.0):
        p = M.values("lab", m=m, V=3e-6)
        r = stability_point(p)
        want = p["V"] / p["Dc"] * np.sqrt((p["b"] - p["a"]) / p["a"])
        assert r.omega == pytest.approx(want, rel=1e-10)
        assert r.omega_quasistatic == pytest.approx(want, rel=1e-10)
        assert r.steady_route == "symbolic"
        assert r.fixed_point["theta"] == pytest.approx(p["Dc"] / p["V"], rel=1e-14)


@pytest.mark.parametrize("preset_name", ["dry", "dry_fit", "wet"])
def test_lzh_file_gives_the_builtin_analysis(preset_name):
    """The lzh model file against the paper's closed forms (Eqs. 9, 10 and omega^2 at k*, derived from Eqs. 1-3 in
    granfric.model.derivation) and l1 in 40-digit mpmath from the same derivation."""
    M = load_model("lzh")
    r = stability_point(M.values(preset_name))
    P = preset(preset_name)
    assert r.k_star == pytest.approx(k_star(P), rel=1e-12)
    assert r.k_star_quasistatic == pytest.approx(k_star_quasistatic(P), rel=1e-12)
    assert r.omega == pytest.approx(float(hopf_omega(P)), rel=1e-12)
    l1 = float(_l1_mp(P, P.V))
    lo, hi = r.l1_enclosure
    assert lo - 1e-15 * abs(l1) <= l1 <= hi + 1e-15 * abs(l1) and abs(r.l1 - l1) <= r.l1_err
    assert r.criticality == ("subcritical" if l1 > 0 else "supercritical")


@pytest.mark.parametrize(("name", "label", "l1_50"),
                         [("rate-state-ageing", "subcritical", 5.303295555583448312359927e-10),
                          ("rate-state-slip", "supercritical", -7.954956061293574050812092e-10)])
def test_rate_state_criticality_is_certified_or_degenerate(name, label, l1_50):
    """At V = 1e-6 m/s, m = 0.01 kg: l1 to 25 of its 50 digits from the mpmath route of
    tests/analysis/test_model_hopf.py (sympy.diff, mpmath eig); quasi-static, l1 = 0 by derivation."""
    M = load_model(name)
    r = stability_point(M.values("lab"))
    lo, hi = r.l1_enclosure
    assert r.criticality == label and (lo > 0 if label == "subcritical" else hi < 0)
    assert lo - 1e-15 * abs(l1_50) <= l1_50 <= hi + 1e-15 * abs(l1_50)     # l1_50 rounded to a double
    assert abs(r.l1 - l1_50) <= r.l1_err                      # the double estimate covers its error
    q = stability_point(M.values("lab", m=0.0))
    assert q.criticality == "degenerate" and q.l1_enclosure == (0.0, 0.0) and q.l1 == 0.0
    assert any("reduces symbolically to 0" in n for n in q.notes)


# an invented law, for generality: two state variables, tanh and asinh, steady sliding only numeric
INVENTED = '''
name = "invented"
summary = "A law invented for the test"
reference = "none: a generality test"
state = ["p", "q"]

[parameters]
F0 = { unit = "N", value = 2.0, gt = 0.0 }
c = { unit = "N", value = 0.1, gt = 0.0 }
T = { unit = "s", value = 1.0, gt = 0.0 }
w = { unit = "N", value = 0.5, gt = 0.0 }
L = { unit = "m", value = 1e-4, gt = 0.0 }
u = { unit = "m/s", value = 1e-4, gt = 0.0 }

[equations]
friction = "F0 + c*asinh(v/u) + w*p + 0.2*w*q"
p = "(1 - v*p/L - 0.1*tanh(p)**3)/T"
q = "(tanh(p) - q)*v/L"

[presets.one]
m = 0.05
k = 1000.0
V = 2e-4
'''


def _independent_k_star(M, p, inertia=True):
    """k* by bisection on the largest real part of the eigenvalues of a finite-difference Jacobian."""
    field = sp.lambdify([M.state_symbols(True), M.parameter_symbols], M.field(True), "numpy")
    S = M.symbols
    eqs = [S["k"] * S["s"] - M.friction, *M.evolution]
    unknowns = [S["s"], *(S[q] for q in M.state)]
    f_of = sp.lambdify([unknowns, M.parameter_symbols], [e.subs(S["v"], S["V"]) for e in eqs])
    start = {"x": None, "k": p["k"]}          # continuation in k from the first steady state found

    def steady(vals):
        guesses = [np.full(len(unknowns), g) for g in (1.0, 10.0, 100.0, 0.1)]
        if start["x"] is not None:     # s = F/k scales as 1/k; the internal state does not move with k
            guesses.insert(0, start["x"] * np.r_[start["k"] / vals["k"], np.ones(len(M.state))])
        for guess in guesses:
            sol = root(lambda x: f_of(x, tuple(vals.values())), guess, tol=1e-14)
            if sol.success and np.all(np.isfinite(sol.x)):
                start.update(x=sol.x, k=vals["k"])
                return sol.x
        raise AssertionError("no steady state")

    def rate(k):
        vals = p.replace(k=k)
        x = steady(vals)
        y = np.array([x[0], vals["V"], *x[1:]])
        h = 1e-7 * np.maximum(np.abs(y), 1e-9)
        J = np.column_stack([(np.array(field(y + h[i] * np.eye(len(y))[i], tuple(vals.values())))
                              - np.array(field(y - h[i] * np.eye(len(y))[i], tuple(vals.values())))) / (2 * h[i])
                             for i in range(len(y))])
        return np.max(np.linalg.eigvals(J).real)

    grid = np.geomspace(1.0, 1e9, 91)
    signs = np.sign([rate(k) for k in grid])
    last = np.flatnonzero((signs[:-1] > 0) & (signs[1:] < 0))[-1]     # the stiffest loss of stability
    return brentq(rate, grid[last], grid[last + 1], xtol=1e-10, rtol=1e-12)


def test_an_invented_two_state_law_runs_the_whole_analysis():
    M = model_from_toml(INVENTED)
    p = M.values("one")
    r = stability_point(p)
    assert r.steady_route == "numeric"          # sympy cannot solve tanh(p)**3 against p
    assert len(r.eigenvalues) == 4
    kc = critical_stiffness(p)
    assert kc is not None and kc == pytest.approx(_independent_k_star(M, p), rel=1e-6)
    assert r.omega > 0 and r.l1 is not None and np.isfinite(r.l1)
    y, route = steady_values(p)
    assert route == "numeric" and y[1] == p["V"]


def test_two_state_law_has_a_four_dimensional_spectrum_and_a_k_star_root_of_a_quadratic():
    M = load_model("rate-state-two")
    assert len(linearize(M, True).charpoly) == 5            # lambda^4 + ...
    assert len(linearize(M, True).k_star) == 2
    p = M.values("lab")
    kc = critical_stiffness(p)
    assert kc == pytest.approx(_independent_k_star(M, p), rel=1e-6)
