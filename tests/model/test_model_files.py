"""Model files: the documented ageing-law example loads as written, the built-ins reproduce the hand-written model,
and every kind of bad file gets a one-line error naming the key or expression."""
from __future__ import annotations

import pytest
import sympy as sp

from granfric.model.catalog import builtin_models, load_model, model_from_toml
from granfric.model.equations import STATE, SYMBOLS, dilatancy_rate, friction
from granfric.model.expr import ExpressionError, parse
from granfric.model.params import PRESETS, ParameterError
from granfric.model.spec import ModelError

AGEING = '''
name = "rate-state-ageing"
summary = "Rate-and-state friction, Dieterich ageing law"
reference = "Ruina (1983); Rice and Ruina (1983)"
state = ["theta"]

[parameters]
sigma = { unit = "N", value = 1.0, min = 0.0 }
a = { unit = "1", value = 0.01, min = 0.0 }
b = { unit = "1", value = 0.015, min = 0.0 }
Dc = { unit = "m", value = 1e-5, min = 0.0 }
V0 = { unit = "m/s", value = 1e-6, min = 0.0 }
mu0 = { unit = "1", value = 0.6 }

[equations]
friction = "sigma*(mu0 + a*log(v/V0) + b*log(V0*theta/Dc))"
theta = "1 - v*theta/Dc"

[presets.lab]
m = 0.01
k = 1000.0
V = 1e-6
'''


def test_the_ageing_file_loads_exactly_as_written():
    M = model_from_toml(AGEING)
    S = M.symbols
    sigma, mu0, a, b, V0, Dc, v, theta = (S[n] for n in ("sigma", "mu0", "a", "b", "V0", "Dc", "v", "theta"))
    assert M.name == "rate-state-ageing" and M.state == ("theta",)
    assert sp.simplify(M.friction - sigma * (mu0 + a * sp.log(v / V0) + b * sp.log(V0 * theta / Dc))) == 0
    assert sp.simplify(M.evolution[0] - (1 - v * theta / Dc)) == 0
    assert M.values("lab").as_dict() == {"sigma": 1.0, "a": 0.01, "b": 0.015, "Dc": 1e-5, "V0": 1e-6, "mu0": 0.6,
                                         "m": 0.01, "k": 1000.0, "V": 1e-6}
    assert not M.can_stick          # F(0, theta) = -infinity


def test_the_builtin_ageing_file_is_the_documented_example():
    builtin = load_model("rate-state-ageing")
    mine = model_from_toml(AGEING)
    assert sp.simplify(builtin.friction - mine.friction) == 0
    assert sp.simplify(builtin.evolution[0] - mine.evolution[0]) == 0


def test_builtins_cite_their_source_and_load():
    names = set(builtin_models())
    assert {"lzh", "lzh-coupled", "rate-state-ageing", "rate-state-slip", "rate-state-two"} <= names
    for name in names:
        M = load_model(name)
        assert M.reference and M.summary and M.presets, name
    assert len(load_model("rate-state-two").state) == 2


@pytest.mark.parametrize("name, coupled", [("lzh", False), ("lzh-coupled", True)])
def test_lzh_files_are_the_symbolic_model_exactly(name, coupled):
    """The files' friction is Eq. (2) and their evolution Eq. (7) (``lzh-coupled``) or Eq. (3) (``lzh``: A = 0),
    as written in :mod:`granfric.model.equations`, with ``F_ext = k s``."""
    M = load_model(name)
    s, v, z = STATE
    G = dilatancy_rate(z, v, SYMBOLS["k"] * s if coupled else 0)
    # the file's symbols are the hand-written equations' own (same names, same assumptions)
    assert sp.expand(M.friction - friction(z, v)) == 0
    assert sp.expand(M.evolution[0] - G) == 0
    assert M.can_stick


@pytest.mark.parametrize("model, preset", [("lzh", "dry"), ("lzh", "dry_fit"), ("lzh", "wet"),
                                           ("lzh-coupled", "relax")])
def test_lzh_presets_are_the_papers_parameter_sets(model, preset):
    got = load_model(model).values(preset).as_dict()
    want = PRESETS[preset][0].as_dict()
    if model == "lzh":
        assert want.pop("A") == 0.0
    assert got == want       # the same doubles, bit for bit


def test_parser_reads_text_without_evaluating_it():
    x = sp.Symbol("x")
    assert parse("2*x**2 - 0.5", {"x": x}) == 2 * x**2 - sp.Rational(1, 2)
    for bad, what in [("__import__('os')", "unknown function"), ("x.real", "Attribute"), ("x[0]", "Subscript"),
                      ("x^2", "write '**'"), ("(lambda: 1)()", "plain function names"), ("x < 1", "Compare"),
                      ("'a'", "not a number"), ("log(x, 2)", "1 positional"), ("x +", "syntax error at column")]:
        with pytest.raises(ExpressionError, match=what.replace("(", r"\(").replace("*", r"\*")):
            parse(bad, {"x": x})


def _file(**edits: str) -> str:
    """The ageing file with some lines replaced: key = old line start, value = new line ('' deletes)."""
    lines = AGEING.strip().splitlines()
    for start, new in edits.items():
        idx = [i for i, line in enumerate(lines) if line.startswith(start)]
        assert idx, start
        lines[idx[0]] = new
    return "\n".join(lines)


BAD_FILES = [
    ({"theta =": 'theta = "1 - v*thet/Dc"'}, "equations.theta: unknown symbol 'thet'"),
    ({"theta =": 'theta = "1 - erf(v)"'}, "equations.theta: unknown function 'erf'"),
    ({"theta =": ""}, "state variable 'theta' has no equation"),
    ({"theta =": 'theta = "1"\nphi = "0"'}, "equations.phi is an equation for 'phi', which is not declared"),
    ({"sigma =": 'k = { unit = "N/m", value = 1.0 }'}, "parameter 'k' clashes with the spring-slider symbol"),
    ({"state =": 'state = ["v"]'}, "state variable 'v' clashes"),
    ({"sigma =": 'sigma = { unit = "N", min = 0.0 }'}, "parameters.sigma: has no value"),
    ({"sigma =": 'sigma = { unit = "N", value = -1.0, min = 0.0 }'}, "parameter 'sigma' = -1.0 N is outside"),
    ({"k = 1000.0": "k = -5.0"}, "preset 'lab': parameter 'k' = -5.0 N/m is outside its range: need k > 0"),
    ({"friction =": 'friction = "sigma*(mu0 + a*log(v/V0)"'}, "equations.friction: syntax error at column"),
    ({"friction =": 'friction = "sigma*(mu0 + s)"'}, "must not depend on the spring stretch s"),
    ({"name =": 'nme = "x"'}, "unknown key 'nme'"),
    ({"sigma =": 'sigma = { unit = "N", value = 1.0, minimum = 0.0 }'}, "parameters.sigma: unknown key 'minimum'"),
    ({"m = 0.01": "mass = 0.01"}, "preset 'lab' sets unknown parameter 'mass'"),
]


@pytest.mark.parametrize("edits, message", BAD_FILES)
def test_bad_model_files_get_one_line_errors(edits, message):
    with pytest.raises(ModelError) as info:
        model_from_toml(_file(**edits), where="bad.toml")
    text = str(info.value)
    assert message in text and text.startswith("bad.toml: ") and "\n" not in text


def test_unknown_model_name_lists_the_builtins(tmp_path):
    with pytest.raises(ModelError, match=r"built-in models: .*rate-state-ageing"):
        load_model("no-such-model")
    path = tmp_path / "mine.toml"
    path.write_text(AGEING)
    assert load_model(path).name == "rate-state-ageing"


def test_values_name_the_parameter_and_its_range():
    M = load_model("rate-state-slip")
    with pytest.raises(ParameterError, match=r"'Dc' = 0.0 m is outside its range: need Dc > 0"):
        M.values("lab", Dc=0.0)
    with pytest.raises(ParameterError, match="unknown parameter 'D' of model 'rate-state-slip'"):
        M.values("lab", D=1.0)
    with pytest.raises(ParameterError, match="has no value"):
        M.values()          # no m, k, V without a preset


def test_a_model_built_in_python_equals_the_file():
    import granfric as gf

    P = gf.Parameter
    M = gf.Model("ageing", ("theta",),
                 (P("sigma", "N", 1.0, 0.0), P("a", "1", 0.01, 0.0), P("b", "1", 0.015, 0.0), P("Dc", "m", 1e-5, 0.0),
                  P("V0", "m/s", 1e-6, 0.0), P("mu0", "1", 0.6)),
                 friction="sigma*(mu0 + a*log(v/V0) + b*log(V0*theta/Dc))", evolution=("1 - v*theta/Dc",),
                 presets={"lab": {"m": 0.01, "k": 1000.0, "V": 1e-6}})
    F = model_from_toml(AGEING)
    assert M.friction == F.friction and M.evolution == F.evolution     # same symbols, same expressions
    assert M.values("lab").as_dict() == F.values("lab").as_dict()
    with pytest.raises(ModelError, match="equation 'friction': unknown symbol 'w'"):
        gf.Model("x", ("q",), (), friction="v + w", evolution=("0",))
