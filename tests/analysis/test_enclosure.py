"""Ball enclosures of l1 and l2 (granfric.analysis.enclosure) against independent 50-digit values.

The reference :func:`mp_lyapunov` is written here with mpmath at 50 digits on
the exact sympy derivatives of the field (dense tensors, mpmath's own
eigen-decomposition and LU solves): it shares the projection formulas
(Kuznetsov 2004, Eq. 3.20; Kuznetsov 1999 for l2) but no code with the ball
route.  Closed forms are used where they exist (Hopf and Bautin normal forms,
the Brusselator).
"""
from fractions import Fraction

import mpmath as mp
import numpy as np
import pytest
import sympy as sp
from _strategies import physical_params
from hypothesis import assume, given, settings

from granfric import preset
from granfric.analysis.compiled import hopf_summary
from granfric.analysis.hopf import bautin_points, hopf_curve
from granfric.analysis.hopf_balls import curve_enclosure
from granfric.analysis.normal_form import first_lyapunov_coefficient, second_lyapunov_coefficient
from granfric.model.derivation import derive
from granfric.model.equations import PARAM_SYMBOLS, field, state_symbols
from granfric.model.params import PARAM_INFO

DPS = 50
x, y, w = sp.symbols("x y w", real=True)


# ---------------------------------------------------------------------------
# the independent 50-digit route
# ---------------------------------------------------------------------------
def _mp(v):
    if isinstance(v, sp.Basic):
        return mp.mpf(sp.Rational(v).p) / sp.Rational(v).q if v.is_Rational else mp.mpf(sp.N(v, DPS + 10))
    return mp.mpf(v)


class MpForms:
    """Dense derivative tensors ``T_k[i][j1]..[jk]`` of a field, k = 1..order, lambdified for mpmath."""

    def __init__(self, fld, state, order):
        self.state, self.n = tuple(state), len(state)
        fld = [sp.sympify(e) for e in fld]
        self.args = list(self.state) + sorted(set().union(*(e.free_symbols for e in fld)) - set(self.state), key=str)

        def nested(e, k):
            return e if k == 0 else [nested(sp.diff(e, s_), k - 1) for s_ in self.state]

        self.fns = [sp.lambdify(self.args, [nested(e, k) for e in fld], modules="mpmath")
                    for k in range(1, order + 1)]

    def at(self, values: dict):
        vals = [_mp(values[a_]) for a_ in self.args]
        return [np.array(f_(*vals), dtype=object) for f_ in self.fns]


def _contract(T, *vs):
    out = T
    for v_ in reversed(vs):
        out = np.tensordot(out, np.array(v_, dtype=object), axes=([out.ndim - 1], [0]))
    return out


def mp_lyapunov(fld, state, values, second=False):
    """(l1, l2, omega) at 50 digits: Kuznetsov's formulas on dense mpmath tensors."""
    with mp.workdps(DPS):
        forms = MpForms(fld, state, 5 if second else 3)
        n = forms.n
        raw = forms.at(values)
        A = mp.matrix(raw[0].tolist())
        T = raw[1:]
        B = lambda *v: _contract(T[0], *v)
        C = lambda *v: _contract(T[1], *v)
        E_, EL, ER = mp.eig(A, left=True, right=True)
        j = min((i for i in range(n) if mp.im(E_[i]) > 0), key=lambda i: abs(mp.re(E_[i])) / abs(E_[i]))
        om = mp.im(E_[j])
        q = np.array([ER[i, j] for i in range(n)], dtype=object)
        q = q / mp.sqrt(sum(abs(c) ** 2 for c in q))
        pb = np.array([EL[j, i] for i in range(n)], dtype=object)
        pb = pb / sum(pb * q)
        qb = np.array([mp.conj(c) for c in q], dtype=object)
        I = mp.eye(n)
        sol = lambda M, b: np.array(list(mp.lu_solve(M, mp.matrix(list(b)))), dtype=object)
        h20 = sol(2j * om * I - A, B(q, q))
        h11 = -sol(A, B(q, qb))
        F21 = C(q, q, qb) + B(qb, h20) + 2 * B(q, h11)
        c1 = sum(pb * F21) / 2
        l1 = mp.re(c1) / om
        if not second:
            return l1, None, om
        D = lambda *v: _contract(T[2], *v)
        E = lambda *v: _contract(T[3], *v)
        cj = lambda v: np.array([mp.conj(c) for c in v], dtype=object)
        h30 = sol(3j * om * I - A, C(q, q, q) + 3 * B(q, h20))
        M = mp.matrix(n + 1, n + 1)
        for i in range(n):
            for k in range(n):
                M[i, k] = (1j * om if i == k else 0) - A[i, k]
            M[i, n] = q[i]
            M[n, i] = pb[i]
        h21 = sol(M, list(F21 - 2 * c1 * q) + [0])[:n]
        h20b, h21b = cj(h20), cj(h21)
        h31 = sol(2j * om * I - A, D(q, q, q, qb) + 3 * C(q, q, h11) + 3 * C(q, qb, h20) + 3 * B(h20, h11)
                  + B(qb, h30) + 3 * B(q, h21) - 6 * c1 * h20)
        h22 = -sol(A, D(q, q, qb, qb) + 4 * C(q, qb, h11) + C(qb, qb, h20) + C(q, q, h20b) + 2 * B(h11, h11)
                   + 2 * B(q, h21b) + 2 * B(qb, h21) + B(h20b, h20) - 4 * (c1 + mp.conj(c1)) * h11)
        G32 = (E(q, q, q, qb, qb) + D(q, q, q, h20b) + 3 * D(q, qb, qb, h20) + 6 * D(q, q, qb, h11)
               + C(qb, qb, h30) + 3 * C(q, q, h21b) + 6 * C(q, qb, h21) + 3 * C(q, h20b, h20)
               + 6 * C(q, h11, h11) + 6 * C(qb, h20, h11) + 2 * B(qb, h31) + 3 * B(q, h22)
               + B(h20b, h30) + 3 * B(h21b, h20) + 6 * B(h11, h21))
        return l1, mp.re(sum(pb * G32) / 12) / om, om


def mp_curve_point(params, V, second=False):
    """(l1, l2, omega) at 50 digits at the exact k*(V) (Eq. 9) of the inertial model, V a binary float."""
    st = state_symbols(True)
    d = derive(True, params.stress_coupled)
    with mp.workdps(DPS):
        pv = {s_: mp.mpf(params.as_dict()[n_]) for s_, n_ in zip(PARAM_SYMBOLS, PARAM_INFO)}
        pv[PARAM_SYMBOLS[list(PARAM_INFO).index("V")]] = mp.mpf(V)
        ksym = PARAM_SYMBOLS[list(PARAM_INFO).index("k")]
        pv[ksym] = mp.mpf(1)
        pv[ksym] = sp.lambdify(PARAM_SYMBOLS, d["k_star"], modules="mpmath")(*[pv[s_] for s_ in PARAM_SYMBOLS])
        fp = sp.lambdify(PARAM_SYMBOLS, [d["fp_s"], d["fp_v"], d["fp_z"]], modules="mpmath")(
            *[pv[s_] for s_ in PARAM_SYMBOLS])
        values = {**pv, **dict(zip(st, fp))}
        return mp_lyapunov(field(True, params.stress_coupled), st, values, second=second)


def contains(enc, value) -> bool:
    """``lo <= value <= hi`` with the 50-digit value compared exactly to the binary ends."""
    with mp.workdps(DPS):
        return mp.mpf(enc[0]) <= value <= mp.mpf(enc[1])


def _has_hopf(p) -> bool:
    s = hopf_summary(p, enclose=False)
    return s["k_star"] is not None


# ---------------------------------------------------------------------------
# the granular model: random points of the box, both presets' curves
# ---------------------------------------------------------------------------
@settings(max_examples=12, deadline=None)
@given(p=physical_params(hopf=True, stress=False))
def test_l1_enclosure_contains_50_digit_value_in_the_box(p):
    assume(_has_hopf(p))
    enc = curve_enclosure(p, p.V).bounds("l1")
    ref, _l2, _om = mp_curve_point(p, p.V)
    assert contains(enc, ref), (enc, ref)
    assert enc[1] - enc[0] <= 1e-12 * abs(float(ref))
    # the double route's error estimate is a real one: |l1 - exact| <= l1_err
    s = hopf_summary(p, enclose=False)
    curve = hopf_curve(p, np.array([p.V]), certify="none")
    assert abs(s["l1"] - float(ref)) <= curve.l1_err[0]


@settings(max_examples=4, deadline=None)
@given(p=physical_params(hopf=True, stress=True))
def test_l1_enclosure_stress_coupled(p):
    assume(_has_hopf(p))
    ref = mp_curve_point(p, p.V)[0]
    assert contains(curve_enclosure(p, p.V).bounds("l1"), ref)


@pytest.mark.parametrize("name", ["dry", "wet"])
def test_enclosures_along_the_hopf_curve(name):
    p = preset(name)
    V = np.geomspace(1e-8, 1, 9)
    curve = hopf_curve(p, V, certify="all")
    assert curve.certified.all()
    for i, Vi in enumerate(curve.V):
        ref = mp_curve_point(p, float(Vi))[0]
        assert contains((curve.l1_lo[i], curve.l1_hi[i]), ref), (Vi, ref)
        assert abs(curve.l1[i] - float(ref)) <= curve.l1_err[i]  # the estimate holds
        assert curve.criticality[i] == ("subcritical" if ref > 0 else "supercritical")


@pytest.mark.parametrize("name,V", [("dry", 1e-5), ("dry", 3e-2), ("wet", 2e-7), ("wet", 1e-4)])
def test_l2_enclosure_contains_50_digit_value(name, V):
    p = preset(name)
    enc = curve_enclosure(p, V, second=True)
    l1, l2, om = mp_curve_point(p, V, second=True)
    assert contains(enc.bounds("l1"), l1) and contains(enc.bounds("l2"), l2) and contains(enc.bounds("omega"), om)


# ---------------------------------------------------------------------------
# near the wet set's first Bautin point: the right label or undecided, never a wrong one
# ---------------------------------------------------------------------------
VB_WET = 1.79998156057e-6


@pytest.mark.parametrize("rel", [-1e-5, -1e-6, -1e-7, 1e-7, 1e-6, 1e-5, -1e-10, 1e-10, -1e-13, 1e-13])
def test_labels_near_the_wet_bautin_point(rel):
    V = VB_WET * (1 + rel)
    ref = mp_curve_point(preset("wet"), V)[0]
    s = hopf_summary(preset("wet", k=50.0, V=V))
    right = "subcritical" if ref > 0 else "supercritical"
    assert s["criticality"] in (right, "undecided")
    assert contains(s["l1_enclosure"], ref)
    assert s["criticality"] == right  # balls decide at 1e-13 from V_B already


def test_undecided_carries_the_distance_to_the_bautin_point(monkeypatch):
    """Where the enclosure contains 0 the label is undecided, with the distance to the Bautin point.

    The Bautin intervals are one ulp wide, so every binary V of the presets gets a
    certified label; an enclosure that cannot exclude 0 is imposed at the asked V only.
    """
    import granfric.analysis.compiled as H
    (b,) = bautin_points(preset("wet"), 1e-6, 3e-6, n=20)
    V = b.V_interval[0] * (1 + 1e-9)
    real = H._enclose_l1
    monkeypatch.setattr(H, "_enclose_l1", lambda p_, V_: (-1.0, 1.0) if V_ == V else real(p_, V_))
    s = hopf_summary(preset("wet", V=V), bautin_points=bautin_points)
    assert s["criticality"] == "undecided" and s["l1_enclosure"] == [-1.0, 1.0]
    assert s["bautin_distance"] == pytest.approx(1e-9, rel=1e-3)


@pytest.mark.parametrize("name,count", [("dry", 1), ("wet", 2)])
def test_bautin_intervals_are_certified(name, count):
    p = preset(name)
    pts = bautin_points(p, 1e-8, 1.0, n=600)
    assert len(pts) == count
    for b in pts:
        lo, hi = b.V_interval
        assert b.rel_width <= 1e-12 and hi == np.nextafter(lo, 1.0)  # neighbouring doubles
        l1_lo, l1_hi = mp_curve_point(p, lo)[0], mp_curve_point(p, hi)[0]
        assert l1_lo * l1_hi < 0  # the independent route sees the sign change inside
        _l1, l2, _om = mp_curve_point(p, b.V, second=True)
        assert contains(b.l2_enclosure, l2)


# ---------------------------------------------------------------------------
# closed forms: Hopf and Bautin normal forms, Brusselator; Lorenz at 50 digits
# ---------------------------------------------------------------------------
R2 = x**2 + y**2


def _hopf_nf(omega, a, b=0.0, e=0.0, f=0.0):
    return [-omega * y + (a * x - b * y) * R2 + (e * x - f * y) * R2**2,
            omega * x + (b * x + a * y) * R2 + (f * x + e * y) * R2**2]


def _in(enc, exact: Fraction) -> bool:
    return Fraction(enc[0]) <= exact <= Fraction(enc[1])


@pytest.mark.parametrize("omega,l1", [(0.5, -2.0), (3.7, 0.4), (1.0, 5.0)])
def test_hopf_normal_form_closed_form(omega, l1):
    a = l1 * omega / 2
    res = first_lyapunov_coefficient(_hopf_nf(omega, a, b=0.37), (x, y), {x: 0, y: 0})
    assert _in(res.l1_enclosure, 2 * Fraction(a) / Fraction(omega))  # l1 = 2a/omega, exactly, at the binary a
    assert res.criticality == ("subcritical" if l1 > 0 else "supercritical")


@pytest.mark.parametrize("omega,l2", [(1.0, -1.0), (2.5, 0.8)])
def test_bautin_normal_form_closed_form(omega, l2):
    e = l2 * omega / 4
    res = second_lyapunov_coefficient(_hopf_nf(omega, 0.0, b=0.2, e=e, f=-0.4), (x, y), {x: 0, y: 0})
    assert _in(res.l1_enclosure, Fraction(0)) and res.criticality == "undecided"
    assert _in(res.l2_enclosure, 4 * Fraction(e) / Fraction(omega))  # l2 = 4e/omega


@pytest.mark.parametrize("a", [sp.Rational(3, 10), sp.Integer(1), sp.Integer(2), sp.Rational(15, 2)])
def test_brusselator_closed_form(a):
    b = 1 + a**2
    fld = [a - (b + 1) * x + x**2 * y, b * x - x**2 * y]
    res = first_lyapunov_coefficient(fld, (x, y), {x: a, y: b / a})
    exact = -(a**2 + 2) / (2 * a * (2 * a**2 + 1))  # closed form of tests/analysis/test_normal_form.py
    assert _in(res.l1_enclosure, Fraction(int(exact.p), int(exact.q)))
    assert res.criticality == "supercritical"


def test_lorenz_enclosure_contains_50_digit_value():
    sigma, beta = sp.Integer(10), sp.Rational(8, 3)
    rho = sigma * (sigma + beta + 3) / (sigma - beta - 1)
    xe = sp.sqrt(beta * (rho - 1))
    fld = [sigma * (y - x), rho * x - y - x * w, x * y - beta * w]
    at = {x: xe, y: xe, w: rho - 1}
    res = second_lyapunov_coefficient(fld, (x, y, w), at)
    l1, l2, _om = mp_lyapunov(fld, (x, y, w), at, second=True)
    assert contains(res.l1_enclosure, l1) and contains(res.l2_enclosure, l2)
    assert res.criticality == "subcritical"


# ---------------------------------------------------------------------------
# stiff spectra
# ---------------------------------------------------------------------------
@pytest.mark.parametrize("mu_exp", [12, 14, 16])
def test_stiff_embedded_normal_form(mu_exp):
    """Hopf normal form with a fast slaved direction w' = -mu w + x^2 + x y (spread 10^mu_exp)."""
    omega, l1 = 1.0, -0.75
    mu = 10.0**mu_exp
    fld = _hopf_nf(omega, l1 * omega / 2, b=0.3) + [-mu * w + x**2 + x * y]
    res = first_lyapunov_coefficient(fld, (x, y, w), {x: 0, y: 0, w: 0})
    assert _in(res.l1_enclosure, 2 * Fraction(l1 * omega / 2) / Fraction(omega))  # w does not feed back
    assert res.criticality == "supercritical" and res.genuine


@pytest.mark.parametrize("m", [1e-9, 1e-10, 1e-12])
def test_stiff_wet_points_are_accepted(m):
    """Light slider: spreads of 1e13 to 1e16 at small V (these points were rejected as 'no imaginary pair')."""
    p = preset("wet", m=m)
    V = np.array([1e-8, 1e-7, 1e-6])
    curve = hopf_curve(p, V, certify="all")
    assert len(curve.V) == 3 and len(curve.excluded_V) == 0
    for i, Vi in enumerate(V):
        ref = mp_curve_point(p, float(Vi))[0]
        assert contains((curve.l1_lo[i], curve.l1_hi[i]), ref)
        assert abs(curve.l1[i] - float(ref)) <= curve.l1_err[i]


def test_cli_hopf_json_carries_enclosures(capsys):
    import json

    from granfric.cli import main
    assert main(["hopf", "wet", "--v-min", "1e-7", "--v-max", "1e-5", "--n", "12", "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    for pt in data["points"]:
        lo, hi = pt["l1_enclosure"]
        assert pt["certified"] and (lo > 0 or hi < 0)
        assert pt["criticality"] == ("subcritical" if lo > 0 else "supercritical")
    (b,) = data["bautin"]
    assert b["V_interval"][0] < b["V_interval"][1] and b["rel_width"] < 1e-12
    assert b["l2_enclosure"][1] < 0  # l2 < 0 at the first wet Bautin point


@settings(max_examples=5, deadline=None)
@given(p=physical_params(hopf=True, stress=False))
def test_generic_engine_enclosure_at_binary_values(p):
    """first_lyapunov_coefficient(field, state, at) at the double k*(V) and fixed point: the formula at those
    binary values (omega = Im lambda) is what is enclosed."""
    from granfric.analysis.compiled import _at_point, _inertial
    s = hopf_summary(p, enclose=False)
    assume(s["k_star"] is not None)
    sym = _inertial(False)
    at = _at_point(sym, p.replace(k=s["k_star"]))
    res = first_lyapunov_coefficient(sym["field"], sym["state"], at, tol=1e-7)
    ref = mp_lyapunov(sym["field"], sym["state"], at)[0]
    assert contains(res.l1_enclosure, ref)


def test_double_pair_is_not_simple():
    """Two identical rotation blocks: +-i is a double eigenvalue; neither route calls it simple."""
    z = sp.Symbol("z", real=True)
    fld = [-y + x**3, x, -z, w + x**2]  # (x, y) and (w, z) both rotate at omega = 1
    with pytest.raises(ValueError, match="not simple"):
        first_lyapunov_coefficient(fld, (x, y, w, z), {x: 0, y: 0, w: 0, z: 0})
