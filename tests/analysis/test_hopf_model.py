"""Hopf normal form of the granular model (granfric.analysis.hopf): checks from independent routes.

- k*(V) against the paper's printed Eq. (9);
- l1 against an explicit centre-manifold reduction + Guckenheimer-Holmes formula;
- Bautin points: l1 changes sign within V_b (1 +- 1e-8);
- quasi-static model: the Liénard form, the exact first integral, l1 = 0 symbolically;
- direct integration: periodic orbits found by shooting (dry: scipy DOP853, rtol 1e-12; wet, stiff:
  the compiled Radau IIA of granfric.simulation.engine, rtol 1e-10)
  have the amplitude predicted by l1 (within 5 %, error shrinking with |k - k*|).
"""
from __future__ import annotations

import numpy as np
import pytest
import sympy as sp
from _models import lzh_like
from _reference import gh_centre_manifold_l1
from scipy.integrate import solve_ivp
from scipy.optimize import fsolve

from granfric.analysis.compiled import _inertial, _l1_mp, _param_arrays, hopf_summary, quasistatic_k_star
from granfric.analysis.hopf import bautin_points, hopf_curve
from granfric.analysis.normal_form import lyapunov_core
from granfric.analysis.paper import quasistatic_first_integral, quasistatic_l1
from granfric.model.equations import SYMBOLS, field, numeric_rhs, state_symbols
from granfric.model.params import ParameterError, preset

S = SYMBOLS


def k_star_eq9(p, V):
    """Eq. (9) of the paper, transcribed from the printed formula."""
    nu, eta, m, R, zm, beta = p.nu, p.eta, p.m, p.R, p.z_m, p.beta
    num = (zm * nu**2 * eta * R**2 - zm * nu * eta**2 * R * beta + m * R**3 * nu - m * R**2 * eta * beta
           + 2 * m * R**2 * eta * V * nu - 2 * m * R * eta**2 * V * beta + m * R * eta**2 * V**2 * nu
           - V**2 * m * eta**3 * beta)
    return -num / (nu * eta**2 * R**2 * (R + eta * V))


@pytest.mark.parametrize("name", ["dry", "wet", "dry_fit"])
def test_k_star_matches_printed_eq9(name):
    p = preset(name)
    V = np.geomspace(1e-8, 1, 200)
    c = hopf_curve(p, V)
    np.testing.assert_allclose(c.k_star, k_star_eq9(p, c.V), rtol=1e-12)


def test_omega_is_the_imaginary_eigenvalue_of_the_numeric_jacobian():
    """Independent Jacobian: central differences of granfric.model.equations.numeric_rhs."""
    p = preset("dry")
    c = hopf_curve(p, [1e-5, 1e-3, 0.1])
    for V, k, om in zip(c.V, c.k_star, c.omega):
        pk = p.replace(V=V, k=k)
        f = numeric_rhs(pk)
        x0 = np.array([float(x_) for x_ in _inertial(False)["fp_fn"](*_param_arrays(pk))])
        J = np.empty((3, 3))
        for j in range(3):
            h = 1e-6 * abs(x0[j])
            e = np.zeros(3)
            e[j] = h
            J[:, j] = (f(x0 + e) - f(x0 - e)) / (2 * h)
        lam = np.linalg.eigvals(J)
        i = np.argmax(lam.imag)
        assert lam[i].imag == pytest.approx(om, rel=1e-6)
        assert abs(lam[i].real) < 1e-5 * om


@pytest.mark.parametrize("name,V,rtol", [("dry", 1e-4, 1e-8), ("dry", 0.02, 1e-8),
                                         ("wet", 2e-7, 1e-4), ("wet", 1e-4, 1e-6)])
def test_l1_matches_centre_manifold_reduction(name, V, rtol):
    """The wet set is stiff (|lambda| from 4e-2 to 1e5 1/s): both routes lose ~cond * eps,
    observed spread 7e-5 at V = 0.2 um/s between SI and rescaled coordinates."""
    p = preset(name)
    c = hopf_curve(p, [V])
    sym = _inertial(False)
    pk = p.replace(V=V, k=float(c.k_star[0]))
    pd = pk.as_dict()
    x0 = [float(x_) for x_ in sym["fp_fn"](*_param_arrays(pk))]
    fld = [e.subs({S[n]: pd[n] for n in pd}) for e in sym["field"]]
    expected = gh_centre_manifold_l1(fld, sym["state"], x0)
    assert c.l1[0] == pytest.approx(expected, rel=rtol)


def test_criticality_map_dry_and_wet():
    V = np.geomspace(1e-8, 1, 2000)
    dry = hopf_curve(preset("dry"), V).segments()
    assert [s_[2] for s_ in dry] == ["subcritical", "supercritical"]
    wet = hopf_curve(preset("wet"), V).segments()
    assert [s_[2] for s_ in wet] == ["supercritical", "subcritical", "supercritical"]
    # the paper's dry preset (V = 110 um/s) is on the subcritical part, wet (0.2 um/s) supercritical
    assert hopf_summary(preset("dry"))["criticality"] == "subcritical"
    assert hopf_summary(preset("wet"))["criticality"] == "supercritical"


@pytest.mark.parametrize("name,count", [("dry", 1), ("wet", 2)])
def test_bautin_points_bracket_sign_change_to_1e8(name, count):
    p = preset(name)
    pts = bautin_points(p, 1e-8, 1.0, n=1500)
    assert len(pts) == count
    for b in pts:
        # 40-digit l1 (double precision is noise-limited to ~1e-6 in V for the stiff wet set)
        lo, hi = (float(_l1_mp(p, b.V * (1 + e))) for e in (-1e-8, 1e-8))
        assert np.sign(lo) == -np.sign(hi) != 0
        assert b.k_star == pytest.approx(k_star_eq9(p, b.V), rel=1e-12)
        assert np.isfinite(b.l2) and abs(b.l2) > 1e3 * b.l2_err


def test_hopf_curve_errors():
    with pytest.raises(ParameterError, match="inertia"):
        hopf_curve(preset("dry", m=0.0), [1e-4])
    with pytest.raises(ParameterError, match="V must be"):
        hopf_curve(preset("dry"), [-1.0])
    with pytest.raises(ParameterError, match="v_min"):
        bautin_points(preset("dry"), 1.0, 0.1)
    # beta/R < nu/eta: k* < 0 for every V, no Hopf point
    with pytest.raises(ParameterError, match="no Hopf point"):
        hopf_curve(preset("dry", beta=0.1 * 90 * 8e-6 / 0.1), np.geomspace(1e-8, 1, 20))
    out = hopf_summary(preset("dry", beta=0.1 * 90 * 8e-6 / 0.1))
    assert out["l1"] is None and out["criticality"] is None


# ---------------------------------------------------------------------------
# quasi-static model: a nonlinear centre at k = k*_qs
# ---------------------------------------------------------------------------
nu, eta, R, z_m, beta, k, V = (S[n] for n in ("nu", "eta", "R", "z_m", "beta", "k", "V"))
GAMMA = 1 / eta - beta / (R * nu)
UC = z_m * R / (R + eta * V)
KQ = (beta / R - nu / eta) * z_m / (R + eta * V)  # Eq. (10), printed


def test_quasistatic_model_is_a_lienard_equation():
    """u = z_m - z obeys u'' + (gamma + k R/(nu u)) u' + (k/nu)(V + R/eta)(1 - u_c/u) = 0."""
    f = field(False)
    s, z = state_symbols(False)
    up = -f[1]
    upp = sum(sp.diff(up, x_) * fx for x_, fx in zip((s, z), f))
    u = z_m - z
    lien = upp + (GAMMA + k * R / (nu * u)) * up + (k / nu) * (V + R / eta) * (1 - UC / u)
    assert sp.simplify(lien) == 0


def test_quasistatic_first_integral_is_conserved_at_k_star():
    G = quasistatic_first_integral()
    f = field(False)
    s, z = state_symbols(False)
    logG = sp.expand_log(sp.log(G), force=True)
    dlogG = sum(sp.diff(logG, x_) * fx for x_, fx in zip((s, z), f))
    assert sp.cancel(sp.together(dlogG.subs(k, KQ))) == 0
    # ... but not at another k (the integral is special to the critical stiffness)
    assert sp.cancel(sp.together(dlogG.subs(k, 2 * KQ))) != 0


def test_quasistatic_l1_zero_symbolically_on_lienard_form():
    """GH on x' = y - F(x), y' = -h(x): 16 a = -F''' + F'' h''/h' at u_c; F = c H makes it 0."""
    u = sp.Symbol("u", positive=True)
    kk = KQ
    F = GAMMA * u + (kk * R / nu) * sp.log(u)
    h = (kk / nu) * (V + R / eta) * (1 - UC / u)
    assert sp.simplify(sp.diff(F, u).subs(u, UC)) == 0  # Hopf: damping vanishes at u_c
    a16 = (-sp.diff(F, u, 3) + sp.diff(F, u, 2) * sp.diff(h, u, 2) / sp.diff(h, u)).subs(u, UC)
    assert sp.simplify(a16) == 0


@pytest.mark.parametrize("name", ["dry", "dry_fit"])
def test_quasistatic_numeric_l1_and_l2_vanish_to_roundoff(name):
    p = preset(name, m=0.0)
    nf = quasistatic_l1(p, second=True)
    assert abs(nf.l1) <= nf.l1_err and nf.criticality == "degenerate"
    assert abs(nf.l2) <= nf.l2_err
    hs = hopf_summary(p)
    assert {key: hs[key] for key in ("V", "k_star", "omega", "l1", "criticality")} == dict(
        V=p.V, k_star=pytest.approx(quasistatic_k_star(p)), omega=pytest.approx(nf.omega), l1=0.0,
        criticality="degenerate")
    # degenerate by derivation (the exact first integral), not by a small number
    assert hs["l1_enclosure"] == [0.0, 0.0] and "first integral" in hs["criticality_note"]


def test_quasistatic_orbits_are_closed_at_k_star():
    """Direct integration: return map on z = z_c is the identity at k*_qs for several amplitudes."""
    p = preset("dry", m=0.0)
    pk = p.replace(k=quasistatic_k_star(p))
    f = numeric_rhs(pk, inertia=False)
    sc = float(_inertial(False)["fp_fn"](*_param_arrays(pk))[0])
    zc = p.z_m * p.eta * p.V / (p.R + p.eta * p.V)
    ev = lambda t, y: y[1] - zc
    ev.direction = 1
    om = quasistatic_l1(p).omega
    for eps in (1e-3, 1e-2, 5e-2):
        y0 = [sc * (1 + eps), zc]
        sol = solve_ivp(lambda t, y: f(y), (0, 2.5 * 2 * np.pi / om), y0, method="DOP853", rtol=1e-12,
                        atol=[1e-15 * sc, 1e-15 * p.z_m], events=ev)
        # two upward crossings: start at s > s_c going ... take the first full return
        ys = sol.y_events[0]
        assert len(ys) >= 2
        drift = abs(ys[1][0] - ys[0][0]) / (eps * sc)
        assert drift < 1e-7
    # control: off k*, the same return map drifts (the orbits spiral)
    pk2 = p.replace(k=quasistatic_k_star(p) * 1.01)
    f2 = numeric_rhs(pk2, inertia=False)
    sc2 = float(_inertial(False)["fp_fn"](*_param_arrays(pk2))[0])
    sol = solve_ivp(lambda t, y: f2(y), (0, 2.5 * 2 * np.pi / om), [sc2 * 1.01, zc], method="DOP853",
                    rtol=1e-12, atol=[1e-15 * sc2, 1e-15 * p.z_m], events=ev)
    ys = sol.y_events[0]
    assert abs(ys[1][0] - ys[0][0]) / (0.01 * sc2) > 1e-3


# ---------------------------------------------------------------------------
# direct integration: amplitude of the small cycle where l1 < 0
# ---------------------------------------------------------------------------
def _prediction(p, V, d):
    """Fixed point, predicted amplitudes 2|q_j| sqrt(-alpha/(omega l1)) and a start on the cycle."""
    h = hopf_summary(p.replace(V=V), enclose=False)  # the generated route of Eq. (9) and the forms
    ks, om, l1 = h["k_star"], h["omega"], h["l1"]
    sym = _inertial(False)
    pk = p.replace(k=ks * (1 - d), V=V)
    pa = _param_arrays(pk)
    fp = np.array([float(x_) for x_ in sym["fp_fn"](*pa)])
    lam = np.linalg.eigvals(sym["forms"].evaluate_args(*fp, *pa)[1])
    alpha = lam[np.argmax(lam.imag)].real
    pa0 = _param_arrays(p.replace(k=ks, V=V))
    v0 = sym["forms"].evaluate_args(*[float(x_) for x_ in sym["fp_fn"](*pa0)], *pa0)
    q = lyapunov_core(v0[1][None], [v0[2][None], v0[3][None]])["q"][0]
    r = np.sqrt(-alpha / (om * l1))
    th = np.angle(-1j / q[1])  # on the section v = V, v increasing
    x = 2 * r * np.real(q * np.exp(1j * th))
    amp = 2 * np.abs(q) * r
    return pk, fp, amp, np.array([x[0] / amp[0], x[2] / amp[2]]), 2 * np.pi / om


def _scipy_flow(pk, atol, method):
    """``flow(y0, t_end, T)``: scipy's solve_ivp on the lambdified field; the upward crossings of v = V after
    ``T`` (times, states) and, with ``dense``, the interpolant."""
    f = numeric_rhs(pk)
    rtol = 1e-12 if method == "DOP853" else 1e-10

    def ev(t, y):
        return y[1] - pk.V

    ev.direction = 1

    def flow(y0, t_end, t_after, n_dense=0):
        sol = solve_ivp(lambda t, y: f(y), (0, t_end), y0, method=method, rtol=rtol, atol=atol, events=ev,
                        dense_output=n_dense > 0)
        idx = [i for i, t in enumerate(sol.t_events[0]) if t > t_after]
        T, ye = sol.t_events[0][idx[0]], sol.y_events[0][idx[0]]
        return T, ye, (sol.sol(np.linspace(0, T, n_dense)) if n_dense else None)

    return flow


#: Eqs. (2)-(3) in the frame moving at -U: the state v' = v + U and the drive V' = V + U.  The spring
#: stretch obeys ds/dt = V' - v' = V - v, so the flow is the model's own; but v' stays far from 0, where
#: the hybrid engine would stop the slider, while the small cycles of the wet preset near its Hopf point
#: swing v through 0 (their v amplitude is several times V: the normal form describes the smooth field)
LZH_MOVING_FRAME = lzh_like("lzh-moving-frame", "-z/eta - (v - U)*(z - z_m)/R",
                            friction="F_d - beta*(z - z_m)/R - nu*(v - U)*(z - z_m)/R",
                            extra='U = { unit = "m/s", value = 1e-6, min = 0.0 }', ranged=False)


def _engine_flow(pk, atol, method, rtol=1e-12, U=1e-6):
    """The same flow by the compiled engine (``method`` one of its steppers, tolerance ``rtol``), in the
    moving frame of :data:`LZH_MOVING_FRAME`, states returned in the lab frame: the section v = V is the
    engine's located event, the dense samples its own sub-steps."""
    from granfric.model.catalog import model_from_toml
    from granfric.simulation.codes import SLIDE
    from granfric.simulation.engine.driver import run
    from granfric.simulation.engine.field_code import compiled_field

    model = model_from_toml(LZH_MOVING_FRAME)
    cf = compiled_field(model)
    values = {n: getattr(pk, n) for n in model.parameter_names if n not in ("U", "V")}
    par = cf.pack(model.values(**values, U=U, V=pk.V + U))
    seg_t, seg_V = np.zeros(1), np.array([pk.V + U])
    shift = np.array([0.0, U, 0.0])

    def flow(y0, t_end, t_after, n_dense=0):
        y0 = np.asarray(y0, float) + shift
        r = run(cf, par, y0, SLIDE, t_end, method, rtol, atol, seg_t, seg_V, np.inf, None, 10**6, 0.0,
                section=(pk.V + U, 1, t_after))
        assert r.status == 0 and r.t[-1] < t_end, "no return to the section"
        T, ye = float(r.t[-1]), r.y[-1] - shift
        if not n_dense:
            return T, ye, None
        d = run(cf, par, y0, SLIDE, T, method, rtol, atol, seg_t, seg_V, np.inf, np.linspace(0, T, n_dense),
                10**6, 0.0)
        return T, ye, (d.y - shift).T

    return flow


def periodic_orbit(pk, fp, a_sz, guess, period, method="DOP853"):
    """Shooting on v = V (upward) with the fixed point deflated; returns half peak-to-peak per component.

    ``method``: a scipy method (``"DOP853"``), or ``"engine-radau5"`` for the compiled Radau IIA of
    :mod:`granfric.simulation.engine` (on the stiff wet preset scipy's Radau takes minutes per orbit).
    """
    atol = 1e-13 * np.array([a_sz[0], pk.V, a_sz[1]])
    flow = (_engine_flow(pk, atol, method.split("-")[1]) if method.startswith("engine-")
            else _scipy_flow(pk, atol, method))

    def start(xi):
        return np.array([fp[0] + a_sz[0] * xi[0], pk.V, fp[2] + a_sz[1] * xi[1]])

    def G(xi):
        _, ye, _ = flow(start(xi), 2.5 * period, 0.3 * period)
        return np.array([(ye[0] - fp[0]) / a_sz[0], (ye[2] - fp[2]) / a_sz[1]]) - xi

    with np.errstate(all="ignore"):
        xi = fsolve(lambda x_: G(x_) / np.linalg.norm(x_), guess, xtol=1e-12)
    T, _ye, Y = flow(start(xi), 2.5 * period, 0.3 * period, n_dense=4001)
    return (Y.max(1) - Y.min(1)) / 2, T, np.abs(G(xi)).max()


@pytest.mark.parametrize("name,V,method,ds", [
    ("dry", 0.01, "DOP853", (1e-3, 3e-3, 1e-2)), ("dry", 0.05, "DOP853", (1e-3, 3e-3, 1e-2)),
    # wet: |l1| is so small that the normal-form amplitude at |k - k*|/k* = 1e-3 exceeds z_m (it
    # predicts z amplitudes of ~0.7 mm); the weakly nonlinear regime there is |k - k*|/k* <~ 1e-9.
    # Stiff (|lambda| up to 1e6 1/s), hence an implicit method: the engine's compiled Radau IIA.
    ("wet", 1e-8, "engine-radau5", (1e-10, 3e-10, 1e-9)),
])
def test_supercritical_cycle_amplitude_matches_l1(name, V, method, ds):
    p = preset(name)
    assert hopf_curve(p, [V]).l1[0] < 0
    ds = np.array(ds)
    amps, errs = [], []
    for d in ds:
        pk, fp, amp_pred, guess, T = _prediction(p, V, d)
        assert amp_pred[2] < p.z_m  # the prediction stays inside the physical range
        amp, Tm, res = periodic_orbit(pk, fp, amp_pred[[0, 2]], guess, T, method)
        assert res < 1e-9
        assert Tm == pytest.approx(T, rel=0.05)
        rel = np.abs(amp / amp_pred - 1)
        assert np.all(rel < 0.05), (d, amp / amp_pred)
        errs.append(rel.max())
        amps.append(amp[1])
    # amplitude ~ sqrt(|k - k*|): slope of log amplitude vs log d
    slope = np.polyfit(np.log(ds), np.log(amps), 1)[0]
    assert slope == pytest.approx(0.5, abs=0.02)
    if name == "dry":
        # and the prediction error shrinks as the Hopf point is approached (on wet, at
        # |k - k*|/k* ~ 1e-10, the shooting's own precision floor, ~0.5 %, dominates)
        assert errs[0] < errs[-1]


# ---------------------------------------------------------------------------
# CLI
# ---------------------------------------------------------------------------
def test_cli_hopf_json_and_plot(tmp_path, capsys):
    import json

    from granfric.cli import main

    out_png = tmp_path / "k.png"
    assert main(["hopf", "wet", "--v-min", "1e-8", "--v-max", "1", "--n", "50", "--json",
                 "--plot", str(out_png)]) == 0
    data = json.loads(capsys.readouterr().out)
    assert len(data["points"]) == 50
    assert {"V", "k_star", "omega", "l1", "criticality"} <= set(data["points"][0])
    assert [round(b["k_star"], 3) for b in data["bautin"]] == [50.0, 0.091]
    assert out_png.read_bytes()[:4] == b"\x89PNG"
    bad = tmp_path / "k.nosuchformat"
    assert main(["hopf", "dry", "--v-min", "1e-6", "--v-max", "1e-2", "--plot", str(bad)]) == 2
    assert not bad.exists() and not list(tmp_path.glob(".k.nosuchformat*"))
    assert main(["hopf", "dry", "--v-min", "1", "--v-max", "0.1"]) == 2
    assert main(["hopf", "dry", "--set", "bogus=1", "--v-min", "1e-6", "--v-max", "1"]) == 2


# ---------------------------------------------------------------------------
# subcritical side: bistability and hysteresis at k = 800 N/m (caption of fig:f7)
# ---------------------------------------------------------------------------
@pytest.mark.slow
def test_hysteresis_window_dry_k800():
    """Stick-slip (granfric.simulate, real stick phase) persists past the Hopf point V_H.

    V_H: k*(V_H) = 800 N/m (l1 > 0 there).  At 1.002 V_H the fixed point is
    linearly stable and a small perturbation decays, but a developed
    stick-slip state keeps sticking; at 1.01 V_H it dies out.  Measured upper
    edge (bisection, 80 s runs): 1.00406 V_H.
    """
    from scipy.optimize import brentq

    from granfric import simulate
    from granfric.analysis.compiled import _k_star
    from granfric.simulation.integrate import fixed_point_state

    p = preset("dry", k=800.0)
    VH = brentq(lambda v_: _k_star(p, np.array([v_]))[0] - 800.0, 1e-6, 1e-3, rtol=1e-12)
    assert hopf_summary(p.replace(V=VH))["criticality"] == "subcritical"
    r = simulate(p.replace(V=0.9 * VH), 40.0, y0=fixed_point_state(p.replace(V=0.9 * VH), dz=-0.4e-6),
                 method="rk4")
    yss = np.array([r.s[-1], r.v[-1], r.z[-1]])

    def sticks_late(V, y0, T=80.0):
        rr = simulate(p.replace(V=V), T, y0=y0, method="rk4")
        return any(t > T - 10 and kind == "stick" for t, kind in rr.transitions), rr

    inside = 1.002 * VH
    st, _ = sticks_late(inside, yss)
    assert st
    st_small, rr = sticks_late(inside, fixed_point_state(p.replace(V=inside), dz=-0.002e-6), T=40.0)
    assert not st_small and np.ptp(rr.v[rr.t > 30]) < np.ptp(rr.v[(rr.t > 5) & (rr.t < 15)])
    assert not sticks_late(1.01 * VH, yss)[0]


def test_a_stated_l1_never_contradicts_its_certified_enclosure():
    from granfric.analysis.hopf import reported_l1

    # a double outside the rigorous enclosure is replaced by the enclosure's midpoint and half-width
    r = reported_l1(-1e-20, 1e-22, 1e-25, 3e-25, True)
    assert r["l1"] == 0.5 * (1e-25 + 3e-25) and r["l1_err"] == 0.5 * (3e-25 - 1e-25)
    assert r["l1_route"].startswith("enclosure midpoint")
    # inside it, or without an enclosure, the double and its estimate stand
    assert reported_l1(2e-25, 1e-22, 1e-25, 3e-25, True) == dict(l1=2e-25, l1_err=1e-22, l1_route="double")
    assert reported_l1(-1e-20, 1e-22, 0.0, 0.0, False)["l1"] == -1e-20
    # on a real curve every certified point states an l1 inside its enclosure, with the label's sign
    c = hopf_curve(preset("wet"), np.geomspace(1e-8, 1e-2, 40))
    for pt in c.points():
        if pt["certified"] and pt["criticality"] != "undecided":
            lo, hi = pt["l1_enclosure"]
            assert lo <= pt["l1"] <= hi
            assert (pt["l1"] > 0) == (pt["criticality"] == "subcritical")


def test_cli_hopf_refuses_a_huge_n_before_any_work(capsys):
    from granfric.cli import main
    from granfric.cli.hopf import MAX_HOPF_POINTS

    assert main(["hopf", "dry", "--v-min", "1e-6", "--v-max", "1", "--n", str(10 * MAX_HOPF_POINTS)]) == 2
    err = capsys.readouterr().err
    assert "beyond the limit" in err and "--force" in err and err.count("\n") == 1
