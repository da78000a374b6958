"""Derived symbolic results against the paper's printed equations (exact equality).

Each test compares an expression produced by granfric from the model (Eqs. 1-3)
with the transcription of the printed equation in granfric.model.paper.  Where they
differ (Eq. 12) an independent check decides which is right.
"""
import pytest
import sympy as sp

from granfric.model import paper as P
from granfric.model.derivation import derive
from granfric.model.equations import (
    STATE,
    SYMBOLS,
    TILDE,
    dimensional_equations,
    dimensionless_field,
    field,
    friction,
    quasistatic_velocity,
)

nu, eta, m, R, z_m, beta, k, V, F_d, A = SYMBOLS.values()
s, v, z = STATE


def is_zero(e) -> bool:
    return sp.simplify(sp.together(e)) == 0


@pytest.fixture(scope="module")
def inert():
    return derive(True, False)


@pytest.fixture(scope="module")
def qs():
    return derive(False, False)


def test_dimensionless_form_equals_printed_eqs_4_to_6():
    for derived, printed in zip(dimensionless_field(False), P.EQ4_6):
        assert is_zero(derived - printed)


def test_dimensionless_stress_coupled_reduces_to_eqs_4_to_6():
    for derived, printed in zip(dimensionless_field(True), P.EQ4_6):
        assert is_zero(derived.subs(TILDE["A"], 0) - printed)
    assert not is_zero(dimensionless_field(True)[2] - P.EQ4_6[2])


def test_field_is_the_dimensional_equations():
    eq1, eq3 = dimensional_equations(stress_coupled=True)
    ds, dv, dz = field(True, True)
    # rebuild the right-hand sides directly from Eq. (1)-(2), (7) with x = V t - s
    assert is_zero(dv - (k * s - friction(z, v)) / m)
    assert is_zero(dz - (-(z - A * k * s) / eta - v * (z - z_m) / R))
    assert ds == V - v
    assert eq1.lhs.has(m) and eq3.rhs.has(A)


def test_quasistatic_velocity_balances_forces():
    assert is_zero(k * s - friction(z, quasistatic_velocity()))


def test_fixed_point_equals_eq_8(inert, qs):
    for d in (inert, qs):
        assert is_zero(d["fp_l"] - P.EQ8["l"])
        assert is_zero(d["fp_v"] - P.EQ8["v"])
        assert is_zero(d["fp_z"] - P.EQ8["z"])


def test_fixed_point_annihilates_field(inert):
    f = field(True, False)
    sub = {s: inert["fp_s"], v: inert["fp_v"], z: inert["fp_z"]}
    assert all(is_zero(e.subs(sub)) for e in f)


def test_k_star_inertial_equals_eq_9(inert):
    assert is_zero(inert["k_star"] - P.EQ9)


def test_k_star_quasistatic_equals_eq_10(qs):
    assert is_zero(qs["k_star"] - P.EQ10)


def test_quasistatic_k_star_is_the_massless_limit_of_eq_9(inert, qs):
    assert is_zero(sp.limit(inert["k_star"], m, 0) - qs["k_star"])


def test_hopf_frequency_is_mass_independent(inert, qs):
    # derived for both variants separately; their agreement is a non-trivial check
    assert is_zero(inert["omega_sq"] - qs["omega_sq"])
    assert is_zero(qs["omega_sq"] - (beta / R - nu / eta) * (1 / eta + V / R) / nu)


def test_crossing_speed_matches_cubic_identity(inert):
    # independent closed form for a cubic: Re lambda'(k) = -(dH/dk) / (2 (a1 + a2^2)) at the Hopf point
    _, a2, a1, a0 = inert["charpoly"]
    H = a2 * a1 - a0
    expected = (-sp.diff(H, k) / (2 * (a1 + a2**2))).subs(k, inert["k_star"])
    assert is_zero(inert["crossing_speed"] - expected)


def test_steady_friction_equals_eq_11(inert, qs):
    assert is_zero(inert["F_c"] - P.EQ11)
    assert is_zero(qs["F_c"] - P.EQ11)


def test_eq_12_erratum(inert):
    derived = inert["dFc_dV"]
    # the derivation is exactly the derivative of the printed Eq. (11) ...
    assert is_zero(derived - sp.diff(P.EQ11, V))
    # ... and differs from the printed Eq. (12) by the factor z_m / (R + eta V)
    assert not is_zero(derived - P.EQ12_PRINTED)
    assert is_zero(derived - P.EQ12_PRINTED * z_m / (R + eta * V))
    # independent numeric check: central finite differences of Eq. (11) at the dry preset
    vals = {nu: 90, eta: 0.1, R: 8e-6, z_m: 8e-6, beta: 3 * 90 * 8e-6 / 0.1, F_d: 0, V: 110e-6}
    f = sp.lambdify(V, P.EQ11.subs({kk: vv for kk, vv in vals.items() if kk is not V}))
    h = 1e-9
    fd = (f(110e-6 + h) - f(110e-6 - h)) / (2 * h)
    assert fd == pytest.approx(float(derived.subs(vals)), rel=1e-6)
    assert abs(fd - float(P.EQ12_PRINTED.subs(vals))) > 0.1 * abs(fd)


def test_eq_13_special_case(inert):
    on_line = {beta: nu * R / eta}
    # F(z, v) = F_s + nu dz/dt with F_s = F_d + nu z_m / eta
    dz = field(True, False)[2]
    assert is_zero((friction(z, v) - (P.EQ13_FS + nu * dz)).subs(on_line))
    # and F_c does not depend on V, the system has no Hopf point
    assert is_zero(inert["dFc_dV"].subs(on_line))
    assert is_zero(inert["omega_sq"].subs(on_line))


def test_eq_14_limit():
    dz = field(True, False)[2].subs(beta, nu * R / eta)
    assert is_zero(sp.limit(dz, eta, sp.oo) - P.eq14(z, v))
    assert sp.limit(nu * R / eta, eta, sp.oo) == 0


def test_stress_coupled_reduces_to_plain_model():
    a, b = derive(True, True), derive(True, False)
    for name in ("fp_s", "fp_z", "k_star", "omega_sq", "crossing_speed", "F_c"):
        assert is_zero(a[name].subs(A, 0) - b[name]), name


def _scaled(expr, a, b, c):
    """expr with units rescaled: kg -> a kg, m -> b m, s -> c s."""
    dims = {nu: a / c, eta: c, m: a, R: b, z_m: b, beta: a * b / c**2, k: a / c**2, V: b / c,
            F_d: a * b / c**2, A: c**2 / a}
    return expr.subs({sym: sym * fac for sym, fac in dims.items()}, simultaneous=True)


@pytest.mark.parametrize("name,unit", [("k_star", (1, 0, -2)), ("omega_sq", (0, 0, -2)),
                                       ("F_c", (1, 1, -2)), ("dFc_dV", (1, 0, -1)),
                                       ("fp_s", (0, 1, 0)), ("crossing_speed", (-1, 0, 1))])
def test_dimensional_consistency(inert, name, unit):
    a, b, c = sp.symbols("a b c", positive=True)
    expr = inert[name]
    assert is_zero(_scaled(expr, a, b, c) - expr * a**unit[0] * b**unit[1] * c**unit[2])


def test_printed_eq_12_is_dimensionally_consistent_too():
    # hence the dimensional check cannot decide the erratum: finite differences do (above)
    a, b, c = sp.symbols("a b c", positive=True)
    assert is_zero(_scaled(P.EQ12_PRINTED, a, b, c) - P.EQ12_PRINTED * a / c)


@pytest.mark.parametrize("inertia", [True, False])
@pytest.mark.parametrize("stress_coupled", [False, True])
def test_model_file_field_equals_the_field_derived_from_eqs_1_3(inertia, stress_coupled):
    """The model file's universal spring-slider form (``lzh``; ``lzh-coupled`` with Eq. 7) gives the field
    derived from Eqs. (1)-(3)/(7) in x(t)."""
    from granfric.model.catalog import load_model
    from granfric.model.equations import field

    derived = field(inertia, stress_coupled)
    universal = load_model("lzh-coupled" if stress_coupled else "lzh").field(inertia)
    assert [sp.simplify(a - b) for a, b in zip(universal, derived)] == [0] * len(derived)
