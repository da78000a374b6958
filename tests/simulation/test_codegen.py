"""The compiled functions generated from a model's sympy expressions.

(a) a model with another dilatancy law, as a model file, runs through the compiled engine
(the one ``simulate``) and agrees with scipy's DOP853 on its lambdified field; (b) the
functions generated for the paper's model files (``lzh``, ``lzh-coupled``) agree with the field lambdified from
the derivation of :mod:`granfric.model.equations`, the quasi-static reduction's with the reduced 2-D system;
(c) the generated source documents every function.
"""
import ast

import numpy as np
import pytest
import sympy as sp
from _models import lzh_like
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.integrate import solve_ivp

from granfric import preset, simulate
from granfric.analysis.hopf import steady_values
from granfric.model.catalog import load_model, model_from_toml
from granfric.model.equations import PARAM_SYMBOLS, STATE, numeric_rhs
from granfric.model.quasistatic import quasistatic
from granfric.simulation.engine.field_code import compiled_field, field_source

s, v, z = STATE

DRY = preset("dry")              # fig:f2 caption: stick-slip
T_END = 6.0                      # three stick-slip cycles
#: tolerance of the reference integration
REF_RTOL = 1e-12

#: dilatancy law differing from Eq. (3), as a model file (what the compiled pipeline takes,
#: granfric.simulation.engine) with the DRY preset's values (A = 0): the dilation rate
#: v (z_m^2 - z^2)/(2 R z_m) falls to 0 at full dilation z = z_m as in Eq. (3), but quadratically; at rest it
#: is Eq. (3), so the stuck phase is affine; of its two steady states only one lies in the range of z
QUADRATIC_FILE = lzh_like("quadratic-dilation", "-z/eta - v*(z - z_m)*(z_m + z)/(2*R*z_m)")
QUADRATIC = model_from_toml(QUADRATIC_FILE)
#: the DRY preset's values for the other law
QUADRATIC_DRY = QUADRATIC.values(**{n: getattr(DRY, n) for n in QUADRATIC.parameter_names})


def _file_rhs(model, p):
    """The sliding field ``(ds/dt, dv/dt, dz/dt)`` of the model file ``model`` at the values ``p``: its sympy
    field lambdified by sympy (numpy), not the generated code of the engine."""
    fn = sp.lambdify((model.state_symbols(True), model.parameter_symbols), model.field(True), modules="numpy")
    pv = tuple(float(p[n]) for n in model.parameter_names)
    return lambda y: np.array(fn(tuple(np.asarray(y, dtype=float)), pv), dtype=float)


def _reference(p, model, t_end, rtol=REF_RTOL):
    """Hybrid run from rest with solve_ivp (DOP853), one call per phase: transitions and the final state.

    Sliding: the lambdified field of the model file ``model``; stick when v reaches 0 downwards with
    k s - F(z, 0) <= 0.  Stuck: ds/dt = V, dz/dt = the field's dz/dt at v = 0; release when
    k s - F(z, 0) = m dv/dt at v = 0 rises through 0.
    """
    f = _file_rhs(model, p)
    atol = rtol * np.array([(p.F_d + p.beta * p.z_m / p.R) / p.k, p.V, p.z_m])

    def at_rest(y):
        return f(np.array([y[0], 0.0, y[2]]))

    def stuck(t, y):
        return [p.V, 0.0, at_rest(y)[2]]

    def stop(t, y):
        return y[1]

    def release(t, y):
        return p.m * at_rest(y)[1]

    stop.terminal, stop.direction = True, -1.0
    release.terminal, release.direction = True, 1.0
    t, y, is_stuck, trans = 0.0, np.zeros(3), True, []
    while t < t_end:
        sol = solve_ivp(stuck if is_stuck else (lambda t, y: f(y)), (t, t_end), y, method="DOP853",
                        rtol=rtol, atol=atol, events=release if is_stuck else stop)
        t, y = float(sol.t[-1]), sol.y[:, -1].copy()
        if sol.status == 1 and is_stuck:
            is_stuck = False
            trans.append((t, "slip"))
        elif sol.status == 1:
            y[1] = 0.0
            if release(t, y) <= 0.0:
                is_stuck = True
                trans.append((t, "stick"))
    return trans, y


@pytest.fixture(scope="module")
def quadratic_reference():
    return _reference(QUADRATIC_DRY, QUADRATIC, T_END)


#: tolerances of the compiled runs of the other law (measured errors of the event times: 0.17 and 0.037 rtol
#: t_end with dp8, 0.034 and 0.048 with rodas4)
RTOLS = (1e-8, 1e-10)


def _transitions(r):
    return [kind for _, kind in r.transitions], np.array([t for t, _ in r.transitions])


@pytest.mark.parametrize("method", ["dp8", "rodas4"])
def test_other_dilatancy_law_runs_through_the_compiled_kernels(quadratic_reference, method):
    """The other law, as a model file, through the compiled engine (its generated field module and the
    stepper ``method``) agrees with the scipy reference on the file's lambdified field within the
    tolerance asked for; and the law matters."""
    trans, y_ref = quadratic_reference
    assert [kind for _, kind in trans] == ["slip", "stick"] * 3
    t_ref = np.array([t for t, _ in trans])
    p = QUADRATIC_DRY
    scale = np.array([DRY.F_d + DRY.beta * DRY.z_m / DRY.R, 0.0, 0.0]) / DRY.k + np.array([0.0, DRY.V, DRY.z_m])
    for rtol in RTOLS:
        r = simulate(p, T_END, y0=(0.0, 0.0, 0.0), method=method, rtol=rtol)
        assert r.method == method
        assert [e.kind for e in r.events] == [kind for _, kind in trans]
        err = np.abs(np.array([e.t for e in r.events]) - t_ref).max() / (rtol * T_END)
        assert err <= 1.0, err
        assert np.all(np.abs(r.y[-1] - y_ref) <= 10 * rtol * scale + 10 * REF_RTOL * scale), (r.y[-1] - y_ref) / scale
    # the law matters: the paper's model slips at other times, by far more than the error of either run
    _, lzh = _transitions(simulate(DRY, T_END, method="dop853", rtol=RTOLS[-1]))
    assert np.all(np.abs(lzh[1:] - t_ref[1:]) > 1e3 * RTOLS[0] * T_END)


@pytest.mark.parametrize("method, rtol", [("auto", 1e-9), ("auto", 1e-7), ("radau5", 1e-7)])
def test_other_dilatancy_law_through_simulate(quadratic_reference, method, rtol):
    """The other law's model file through ``simulate(p, ...)`` with the auto rule and radau5 agrees with the
    scipy reference on the file's lambdified field."""
    trans, _ = quadratic_reference
    r = simulate(QUADRATIC_DRY, T_END, y0=(0.0, 0.0, 0.0), method=method, rtol=rtol)
    assert r.stats["method"] in ("dp8", "rodas4", "radau5")
    assert [e.kind for e in r.events] == [kind for _, kind in trans]
    # the global error of a tolerance-controlled run
    err = np.abs(np.array([e.t for e in r.events]) - np.array([t for t, _ in trans]))
    assert np.all(err <= rtol * T_END), err


def test_other_dilatancy_law_steady_sliding_is_stationary():
    """Steady sliding of the model file (granfric.analysis.hopf.steady_values) is a zero of its lambdified
    field, and z there is the closed-form root of the law's steady state."""
    y, _route = steady_values(QUADRATIC_DRY)
    assert y[1] == DRY.V
    f = _file_rhs(QUADRATIC, QUADRATIC_DRY)(y)
    # round-off scale of each component: the sizes of its terms
    fs = DRY.k * y[0] + DRY.F_d + (DRY.beta + DRY.nu * DRY.V) * DRY.z_m / DRY.R
    size = np.array([DRY.V, fs / DRY.m, DRY.z_m / DRY.eta + DRY.V * DRY.z_m / DRY.R])
    assert np.all(np.abs(f) <= 1e-14 * size), f
    # z/eta = V (z_m^2 - z^2)/(2 R z_m): the positive root of V z^2 + 2 (R z_m/eta) z - V z_m^2 = 0
    c = DRY.R * DRY.z_m / DRY.eta
    assert y[2] == pytest.approx((np.sqrt(c**2 + (DRY.V * DRY.z_m) ** 2) - c) / DRY.V, rel=1e-12)


# ------------------------------------------------------------- (b) the lzh model files against the derivation
def _size(e):
    """Round-off scale of ``e``: every sum becomes the sum of the absolute values of its terms.

    A divisor keeps its value (its round-off is covered by the tolerance: the states keep z <= 0.99 z_m,
    so the divisor z - z_m of the quasi-static velocity is conditioned to <= 200).
    """
    if e.is_Add or e.is_Mul:
        return e.func(*(_size(a) for a in e.args))
    if e.is_Pow and e.exp.is_negative:
        return sp.Abs(e)
    if e.is_Pow:
        return _size(e.base) ** e.exp
    return sp.Abs(e)


def _sizes(inertia, coupled):
    """Round-off scales of the field of the model file ``lzh`` (``lzh-coupled``), the quasi-static dz/dt
    simplified; the file's symbols are those of granfric.model.equations."""
    f = load_model("lzh-coupled" if coupled else "lzh").field(inertia)
    f = f if inertia else (f[0], sp.simplify(f[1]))
    X = STATE if inertia else (s, z)
    return sp.lambdify((X, PARAM_SYMBOLS), [_size(e) for e in f], modules="numpy")


def _point(base, factors, zf, sv):
    """Parameters of ``base`` scaled by ``factors`` (one per parameter but V), and a state in range."""
    names = ("nu", "eta", "m", "R", "z_m", "beta", "k", "F_d", "A")
    p = base.replace(**{nm: getattr(base, nm) * f for nm, f in zip(names, factors)})
    F0 = p.F_d + p.beta * p.z_m / p.R
    return p, sv[0] * F0 / p.k, sv[1] * p.V, zf * p.z_m


_factors = st.lists(st.floats(0.2, 5.0), min_size=9, max_size=9)


@settings(max_examples=40, deadline=None)
@given(factors=_factors, zf=st.floats(0.0, 0.99), sv=st.tuples(st.floats(-2.0, 2.0), st.floats(0.0, 100.0)),
       coupled=st.booleans(), inertia=st.booleans())
def test_lzh_field_equals_the_derived_field(factors, zf, sv, coupled, inertia):
    p, s0, v0, z0 = _point(preset("relax") if coupled else DRY, factors, zf, sv)
    cf = compiled_field(p.model if inertia else quasistatic(p.model))
    got = np.empty(3)
    cf.slide(np.array([s0, v0, z0]), cf.pack(p), p.V, got)
    y = np.array([s0, v0, z0]) if inertia else np.array([s0, z0])
    want = np.ravel(numeric_rhs(p, inertia=inertia)(y))
    size = np.abs(np.ravel(_sizes(inertia, coupled)(tuple(y), tuple(p.as_dict().values()))))
    got = got if inertia else got[[0, 2]]     # the reduction's field at the force-balance v, whatever y's v
    # below the normal range (hypothesis tries subnormal velocities) a double has no relative precision left
    assert np.all(np.abs(got - want) <= 1e-12 * size + np.finfo(float).tiny), (got, want, size)


@settings(max_examples=40, deadline=None)
@given(factors=_factors, zf=st.floats(0.0, 0.99), sv=st.tuples(st.floats(-2.0, 2.0), st.floats(0.0, 1.0)),
       coupled=st.booleans())
def test_lzh_release_function_and_the_field_at_rest_equal_the_derived_field(factors, zf, sv, coupled):
    p, s0, _, z0 = _point(preset("relax") if coupled else DRY, factors, zf, sv)
    cf = compiled_field(p.model)
    par, y = cf.pack(p), np.array([s0, 0.0, z0])
    f = numeric_rhs(p, inertia=True)(y)
    # at v = 0: k s - F(z, 0) = m dv/dt, and the field at rest is (V, 0, dz/dt at v = 0)
    g_size = p.k * abs(s0) + p.F_d + p.beta * p.z_m / p.R
    assert abs(cf.release(y, par) - p.m * f[1]) <= 1e-13 * g_size
    rest = np.empty(3)
    cf.rest(y, par, p.V, rest)
    assert rest[0] == p.V and rest[1] == 0.0
    # as above: below the normal range (hypothesis tries subnormal z, e.g. zf = 2.2e-311) no relative precision
    assert abs(rest[2] - f[2]) <= 1e-13 * (z0 + abs(p.A * p.k * s0)) / p.eta + np.finfo(float).tiny


# ---------------------------------------------------------------------------- (c) the generated source
@pytest.mark.parametrize("name", ["lzh", "lzh-coupled"])
@pytest.mark.parametrize("inertia", [True, False])
def test_generated_source_documents_every_function(name, inertia):
    from granfric.model.catalog import load_model

    model = load_model(name) if inertia else quasistatic(load_model(name))
    tree = ast.parse(field_source(model))
    funcs = {node.name: node for node in ast.walk(tree) if isinstance(node, ast.FunctionDef)}
    expected = {"slide_ptr", "slide_jac_ptr", "rest_ptr", "rest_jac_ptr", "release_ptr", "rk4_slide_ptr",
                "slide_run_ptr", "rest_run_ptr"} | ({"project_ptr"} if not inertia else set())
    assert expected <= set(funcs), expected - set(funcs)
    for fname, node in funcs.items():
        assert ast.get_docstring(node), fname
    assert repr(model.name) in ast.get_docstring(funcs["slide_ptr"])
