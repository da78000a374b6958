"""Hostile model files are refused while they are parsed, in one line naming the key: numbers and constant
subexpressions outside the range of a double, oversized exponents, oversized or too deeply nested expressions;
and evolution laws whose steady state is not finite or not unique are named as such."""
from __future__ import annotations

import math
import sys

import pytest
import sympy as sp
from _models import AGEING_FRICTION, AGEING_LAW, AGEING_TEMPLATE, lzh_like

from granfric.model.catalog import model_from_toml
from granfric.model.expr import MAX_CONSTANT_EXPONENT, MAX_DEPTH, MAX_EXPONENT, ExpressionError, parse
from granfric.model.linear import steady_state
from granfric.model.spec import Model, ModelError


def model_text(friction: str = AGEING_FRICTION, theta: str = AGEING_LAW) -> str:
    return AGEING_TEMPLATE.format(name="hostile", friction=friction, theta=theta)


SYMBOLS = {n: sp.Symbol(n, positive=True) for n in ("v", "theta", "Dc")}

# the exact values of these constants lie outside the range of a double (|x| <= sys.float_info.max,
# nonzero |x| >= sys.float_info.min): log10 of each is stated independently of the parser
OUT_OF_RANGE = {
    "10**10**10": 1e10,                 # log10(10**(10**10))
    "exp(10**10)": 1e10 / 2.302585092994046,
    "1e400": 400.0,
    "1e-400": -400.0,
    "2.0**1024": 1024 * 0.30102999566398120,
    "1e-300*1e-300": -600.0,
}


@pytest.mark.parametrize("text", sorted(OUT_OF_RANGE))
def test_constants_outside_the_float_range_are_refused_at_parse_time(text):
    log10 = OUT_OF_RANGE[text]
    assert log10 > sys.float_info.max_10_exp or log10 < sys.float_info.min_10_exp     # the premise
    with pytest.raises(ExpressionError, match="float range"):
        parse(f"{text}*v + theta", SYMBOLS)


@pytest.mark.parametrize("friction", ["10**10**10 + " + AGEING_FRICTION, "exp(10**10)*" + AGEING_FRICTION,
                                      AGEING_FRICTION + " + log(0)", AGEING_FRICTION + " + 1/(2 - 2)"])
def test_a_model_file_with_a_hostile_constant_names_the_key(friction):
    with pytest.raises(ModelError) as info:
        model_from_toml(model_text(friction=friction), where="hostile.toml")
    msg = str(info.value)
    assert msg.startswith("hostile.toml: equations.friction:") and "\n" not in msg


def test_constants_inside_the_float_range_stay_exact():
    assert parse("10**-15*v", SYMBOLS) == sp.Rational(1, 10**15) * SYMBOLS["v"]
    assert parse("exp(700)*v", SYMBOLS) == sp.exp(700) * SYMBOLS["v"]
    assert parse("2**1000*v", SYMBOLS) == sp.Integer(2) ** 1000 * SYMBOLS["v"]
    assert parse("(v/Dc)**12", SYMBOLS) == (SYMBOLS["v"] / SYMBOLS["Dc"]) ** 12


@pytest.mark.parametrize("text, what", [
    (f"theta**{MAX_EXPONENT + 1}", "exponent"),
    ("(v**6)**6", "exponent"),                      # sympy folds it into v**36
    (f"1.0001**{MAX_CONSTANT_EXPONENT + 1}", "exponent"),    # in range (about 1.1), but costly exactly
    ("+".join(["v"] * 300), "terms"),
    ("exp(" * (MAX_DEPTH + 1) + "v" + ")" * (MAX_DEPTH + 1), "nests"),
    ("v" + " " * 3000 + "+ v", "characters"),
])
def test_oversized_expressions_are_refused(text, what):
    with pytest.raises(ExpressionError, match=what):
        parse(text, SYMBOLS)


def test_a_model_built_in_python_is_held_to_the_same_bounds():
    v, theta = sp.symbols("v theta", real=True)
    with pytest.raises(ModelError, match=r"equation 'friction'.*float range"):
        Model(name="py", state=("theta",), parameters=(), friction=v + sp.exp(sp.Integer(10) ** 10),
              evolution=(1 - theta,))


def test_an_evolution_law_without_a_finite_steady_state_is_named():
    # dtheta/dt = theta vanishes only at theta = 0, where log(V0 theta/Dc) in the friction diverges
    M = model_from_toml(model_text(theta="theta"))
    with pytest.raises(ModelError) as info:
        steady_state(M)
    msg = str(info.value)
    assert "model 'hostile' has no finite steady state" in msg and "theta = 0" in msg and "\n" not in msg


def test_an_evolution_law_with_two_steady_states_names_both():
    # (x - 1)(x - 2) = 0 with x = V theta/Dc: theta = Dc/V and theta = 2 Dc/V
    M = model_from_toml(model_text(theta="(v*theta/Dc - 1)*(v*theta/Dc - 2)"))
    with pytest.raises(ModelError) as info:
        steady_state(M)
    msg = str(info.value)
    S = M.symbols
    found = {sp.sympify(part.split("=")[1], locals=S) for part in msg.split(": ", 1)[1].split(" (")[0].split("; ")}
    assert found == {S["Dc"] / S["V"], 2 * S["Dc"] / S["V"]}
    assert "2 steady states" in msg


def test_a_steady_state_outside_the_declared_range_is_dropped():
    # (x - 1)(x + 1) = 0 with x = V theta/Dc: theta = Dc/V and theta = -Dc/V; with theta >= 0 declared (and
    # V, Dc > 0 by their own ranges) the second lies outside for every allowed value, so the first is the one
    law = "(v*theta/Dc - 1)*(v*theta/Dc + 1)"
    with pytest.raises(ModelError, match="2 steady states"):
        steady_state(model_from_toml(model_text(theta=law)))
    ranged = model_from_toml(model_text(theta=law).replace("[presets.lab]", '[ranges]\ntheta = ["0", "1e9"]\n\n'
                                                                          "[presets.lab]"))
    S = ranged.symbols
    assert sp.simplify(steady_state(ranged)[S["theta"]] - S["Dc"] / S["V"]) == 0
    # a sign that the parameters' ranges do not decide keeps both, and the refusal names them
    undecided = ranged.source.replace('mu0 = { unit = "1", value = 0.6 }', 'mu0 = { unit = "1", value = 0.6 }\n'
                                      'c = { unit = "1", value = 1.0 }').replace("v*theta/Dc + 1", "v*theta/Dc + c")
    with pytest.raises(ModelError, match="2 steady states"):
        steady_state(model_from_toml(undecided))


#: a dilatancy law sympy cannot solve in closed form (z e^{z/z_m}: its root is a Lambert W of an affine
#: argument only when the rest of the law is affine in z too) and its LambertW twin
EXPO = lzh_like("expo", "LAW", friction="-beta*(z - z_m)/R - nu*v*(z - z_m)/R", ranged=False)


@pytest.mark.parametrize("law, route", [("-z*exp(z/z_m)/eta - v*(z - z_m)/R", "numeric"),
                                        ("-z_m*(exp(z/z_m) - 1)/eta - v*(z - z_m)/R", "symbolic")])
def test_a_steady_state_found_is_a_root_of_the_steady_equations(law, route):
    from granfric.analysis.hopf import steady_values

    M = model_from_toml(EXPO.replace("LAW", law))
    p = M.values("dry")
    (s, v, zz), how = steady_values(p)
    assert how == route and v == p.V
    # the steady equations themselves, each residual against the size of its terms
    dil = {"numeric": zz / p.eta * math.exp(zz / p.z_m), "symbolic": p.z_m * (math.exp(zz / p.z_m) - 1) / p.eta}
    assert 0 < zz < p.z_m
    assert abs(dil[route] - p.V * (p.z_m - zz) / p.R) <= 1e-12 * dil[route]
    F = -p.beta * (zz - p.z_m) / p.R - p.nu * p.V * (zz - p.z_m) / p.R
    assert abs(p.k * s - F) <= 1e-12 * F


def test_two_steady_states_found_numerically_are_both_named():
    from granfric.analysis.hopf import steady_values

    # roots near z = 1e-3 and z = 1e3 (the tanh term moves them by ~1e-12): sympy finds no closed form
    M = model_from_toml(EXPO.replace('z = "LAW"', 'z = "(z - 0.001)*(z - 1000) - 1e-9*tanh(z) + 0*v"'))
    with pytest.raises(ModelError, match=r"2 steady states found numerically.*z = 0\.001.*z = 1000") as info:
        steady_values(M.values("dry"))
    assert "\n" not in str(info.value)
