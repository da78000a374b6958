"""Kernels generated from a model's sympy expressions.

(a) a model with another dilatancy law, as a model file, runs through the compiled engine
(``simulate_model`` and the one ``simulate``) and agrees with scipy's DOP853 on its lambdified field; (b) the generated
LZH2000 kernels agree with the field lambdified from the derivation; (c) an
edit of the model reaches the kernels; (d) the generated source names its
coefficients and documents every function.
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
from granfric.model.equations import LZH2000, PARAM_SYMBOLS, STATE, Model, numeric_jacobian, numeric_rhs
from granfric.simulation import codes, kernels
from granfric.simulation.codegen import KernelModelError, fingerprint, kernel_source
from granfric.simulation.kernels import kernels_for
from granfric.simulation.state import fixed_point_state

s, v, z = STATE
nu, eta, m, R, z_m, beta, k, V, F_d, A = PARAM_SYMBOLS

#: dilatancy law differing from Eq. (3): the dilation rate v (z_m^2 - z^2)/(2 R z_m) falls to 0 at full
#: dilation z = z_m as in Eq. (3), but quadratically; at rest it is Eq. (7), so the stuck phase is affine
QUADRATIC = Model("quadratic_dilation", friction=LZH2000.friction,
                  evolution=(A * k * s - z) / eta - v * (z - z_m) * (z_m + z) / (2 * R * z_m))
#: LZH2000 with the velocity-weakening coefficient of Eq. (2) doubled
DOUBLE_NU = Model("lzh2000_double_nu", friction=LZH2000.friction.subs(nu, 2 * nu), evolution=LZH2000.evolution)

DRY = preset("dry")              # fig:f2 caption: stick-slip
T_END = 6.0                      # three stick-slip cycles
#: tolerance of the reference integration
REF_RTOL = 1e-12


def _reference(p, model, t_end, rtol=REF_RTOL):
    """Hybrid run from rest with solve_ivp (DOP853), one call per phase: transitions and the final state.

    Sliding: the lambdified field; stick when v reaches 0 downwards with k s - F(z, 0) <= 0.  Stuck:
    ds/dt = V, dz/dt = the field's dz/dt at v = 0; release when k s - F(z, 0) = m dv/dt at v = 0 rises
    through 0.
    """
    f = numeric_rhs(p, inertia=True, model=model)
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
    return _reference(DRY, QUADRATIC, T_END)


#: the law of QUADRATIC at A = 0 (the DRY preset's) as a model file: what the compiled pipeline takes
#: (granfric.simulation.engine); of its two steady states only one lies in the range of z
QUADRATIC_FILE = lzh_like("quadratic-dilation", "-z/eta - v*(z - z_m)*(z_m + z)/(2*R*z_m)")
#: tolerances of the compiled runs of the other law (measured errors of the event times: 0.17 and 0.037 rtol
#: t_end with dp8, 0.034 and 0.048 with rodas4)
RTOLS = (1e-8, 1e-10)


def _transitions(r):
    return [kind for _, kind in r.transitions], np.array([t for t, _ in r.transitions])


@pytest.mark.parametrize("method", ["dp8", "rodas4"])
def test_other_dilatancy_law_runs_through_the_compiled_kernels(quadratic_reference, method):
    """The other law, as a model file, through the compiled engine (its generated field module and the
    stepper ``method``) agrees with the scipy reference on the lambdified ``QUADRATIC`` within the
    tolerance asked for; and the law matters."""
    from granfric.model.catalog import model_from_toml
    from granfric.simulation.model_run import simulate_model

    trans, y_ref = quadratic_reference
    assert [kind for _, kind in trans] == ["slip", "stick"] * 3
    t_ref = np.array([t for t, _ in trans])
    law = model_from_toml(QUADRATIC_FILE)
    p = law.values(**{n: getattr(DRY, n) for n in law.parameter_names})
    scale = np.array([DRY.F_d + DRY.beta * DRY.z_m / DRY.R, 0.0, 0.0]) / DRY.k + np.array([0.0, DRY.V, DRY.z_m])
    for rtol in RTOLS:
        r = simulate_model(law, p, T_END, y0=(0.0, 0.0, 0.0), method=method, rtol=rtol)
        assert r.method == method
        assert [e.kind for e in r.events] == [kind for _, kind in trans]
        err = np.abs(np.array([e.t for e in r.events]) - t_ref).max() / (rtol * T_END)
        assert err <= 1.0, err
        assert np.all(np.abs(r.y[-1] - y_ref) <= 10 * rtol * scale + 10 * REF_RTOL * scale), (r.y[-1] - y_ref) / scale
    # the law matters: LZH2000 slips at other times, by far more than the error of either run
    _, lzh = _transitions(simulate(DRY, T_END, method="dop853", rtol=RTOLS[-1]))
    assert np.all(np.abs(lzh[1:] - t_ref[1:]) > 1e3 * RTOLS[0] * T_END)


@pytest.mark.parametrize("method, rtol", [("auto", 1e-9), ("auto", 1e-7), ("radau5", 1e-7)])
def test_other_dilatancy_law_through_simulate(quadratic_reference, method, rtol):
    """The other law's model file through ``simulate(p, ...)`` (the engine: the paper's kernels take the
    paper's model only) agrees with the scipy reference on the lambdified ``QUADRATIC``."""
    from granfric.model.catalog import model_from_toml

    trans, _ = quadratic_reference
    law = model_from_toml(QUADRATIC_FILE)
    p = law.values(**{n: getattr(DRY, n) for n in law.parameter_names})
    r = simulate(p, T_END, y0=(0.0, 0.0, 0.0), method=method, rtol=rtol)
    assert r.stats["method"] in ("dp8", "rodas4", "radau5")
    assert [e.kind for e in r.events] == [kind for _, kind in trans]
    # the global error of a tolerance-controlled run
    err = np.abs(np.array([e.t for e in r.events]) - np.array([t for t, _ in trans]))
    assert np.all(err <= rtol * T_END), err


def test_other_dilatancy_law_fixed_point_is_stationary():
    y = fixed_point_state(DRY, model=QUADRATIC)
    assert y[1] == DRY.V
    f = numeric_rhs(DRY, inertia=True, model=QUADRATIC)(y)
    # round-off scale of each component: the sizes of its terms
    fs = DRY.k * y[0] + DRY.F_d + (DRY.beta + DRY.nu * DRY.V) * DRY.z_m / DRY.R
    size = np.array([DRY.V, fs / DRY.m, DRY.z_m / DRY.eta + DRY.V * DRY.z_m / DRY.R])
    assert np.all(np.abs(f) <= 1e-14 * size), f
    # z/eta = V (z_m^2 - z^2)/(2 R z_m): the positive root of V z^2 + 2 (R z_m/eta) z - V z_m^2 = 0
    c = DRY.R * DRY.z_m / DRY.eta
    assert y[2] == pytest.approx((np.sqrt(c**2 + (DRY.V * DRY.z_m) ** 2) - c) / DRY.V, rel=1e-12)


# ---------------------------------------------------------------------------- (b) LZH2000 against the derivation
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
    f = LZH2000.field(inertia, coupled)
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
def test_lzh2000_field_equals_the_derived_field(factors, zf, sv, coupled, inertia):
    p, s0, v0, z0 = _point(preset("relax") if coupled else DRY, factors, zf, sv)
    K = kernels_for()
    got = np.array(K.rhs(K.pack(p), not inertia, coupled, p.V, s0, v0, z0))
    y = np.array([s0, v0, z0]) if inertia else np.array([s0, z0])
    want = np.ravel(numeric_rhs(p, inertia=inertia)(y))
    size = np.abs(np.ravel(_sizes(inertia, coupled)(tuple(y), tuple(p.as_dict().values()))))
    got = got if inertia else got[[0, 2]]
    # below the normal range (hypothesis tries subnormal velocities) a double has no relative precision left
    assert np.all(np.abs(got - want) <= 1e-12 * size + np.finfo(float).tiny), (got, want, size)


@settings(max_examples=40, deadline=None)
@given(factors=_factors, zf=st.floats(0.0, 0.99), sv=st.tuples(st.floats(-2.0, 2.0), st.floats(0.0, 1.0)),
       coupled=st.booleans())
def test_lzh2000_release_function_and_its_rate_equal_the_derived_field(factors, zf, sv, coupled):
    p, s0, _, z0 = _point(preset("relax") if coupled else DRY, factors, zf, sv)
    K, par, y = kernels_for(), kernels_for().pack(p), np.array([s0, 0.0, z0])
    f, J = numeric_rhs(p, inertia=True)(y), numeric_jacobian(p, y, inertia=True)
    # at v = 0: k s - F(z, 0) = m dv/dt; along the stuck phase d/dt = V d/ds + (dz/dt) d/dz
    g_size = p.k * abs(s0) + p.F_d + p.beta * p.z_m / p.R
    assert abs(K.g_static(par, s0, z0) - p.m * f[1]) <= 1e-13 * g_size
    dg = p.m * (J[1, 0] * p.V + J[1, 2] * f[2])
    dg_size = p.k * p.V + p.beta / p.R * (z0 + abs(p.A * p.k * s0)) / p.eta
    assert abs(K.stuck_dg(par, coupled, p.V, s0, z0) - dg) <= 1e-13 * dg_size


@settings(max_examples=15, deadline=None)
@given(factors=_factors, zf=st.floats(0.0, 0.99), s_rel=st.floats(-3.0, 0.0), coupled=st.booleans())
def test_lzh2000_stuck_phase_and_release_equal_an_ode_solution(factors, zf, s_rel, coupled):
    p, s0, _, z0 = _point(preset("relax") if coupled else DRY, factors, zf, (s_rel, 0.0))
    K, par = kernels_for(), kernels_for().pack(p)
    f = numeric_rhs(p, inertia=True)
    T = 5 * p.eta + 5 * (p.F_d + p.beta * p.z_m / p.R) / (p.k * p.V)   # long enough to release

    def stuck(t, y):
        return [p.V, f(np.array([y[0], 0.0, y[1]]))[2]]

    def release(t, y):
        return p.m * f(np.array([y[0], 0.0, y[1]]))[1]

    release.terminal, release.direction = True, 1.0
    sol = solve_ivp(stuck, (0.0, T), [s0, z0], method="DOP853", rtol=1e-13, atol=[1e-20, 1e-20],
                    dense_output=True, events=release)
    for tau in np.linspace(0.0, sol.t[-1], 5):
        want = sol.sol(tau)
        got = K.stuck_state(par, coupled, p.V, s0, z0, tau)
        # the closed form is exact to round-off; the reference carries ~100 steps of its 1e-13 tolerance
        assert np.allclose(got, want, rtol=1e-10, atol=1e-10 * np.array([abs(s0) + p.V * T, p.z_m]))
    tr = K.release_time(par, coupled, p.V, s0, z0, T)
    if sol.status == 1 and sol.t_events[0][0] > 0.0:
        assert tr == pytest.approx(sol.t_events[0][0], rel=1e-9)
    else:
        assert tr <= 0.0 or release(0.0, [s0, z0]) > 0.0


# ---------------------------------------------------------------------------- (c) editing the model
def test_a_changed_friction_coefficient_changes_the_kernels():
    assert fingerprint(DOUBLE_NU) != fingerprint(LZH2000)
    K1, K2 = kernels_for(), kernels_for(DOUBLE_NU)
    assert K1 is not K2 and K2.MODEL_NAME == "lzh2000_double_nu"
    for p in (DRY, preset("relax")):
        y = (0.3 * p.k ** -1 * p.beta * p.z_m / p.R, 2 * p.V, 0.4 * p.z_m)
        a = np.array(K1.rhs(K1.pack(p), False, p.stress_coupled, p.V, *y))
        b = np.array(K2.rhs(K2.pack(p), False, p.stress_coupled, p.V, *y))
        # F gains -nu v (z - z_m)/R, so dv/dt = (k s - F)/m gains +nu v (z - z_m)/(R m) (negative here)
        extra = p.nu * y[1] * (y[2] - p.z_m) / (p.R * p.m)
        assert a[0] == b[0] and a[2] == b[2]
        assert b[1] - a[1] == pytest.approx(extra, rel=1e-9)


def test_kernels_are_memoised_and_lzh2000_is_the_module_namespace():
    assert kernels_for() is kernels_for(LZH2000) is kernels_for(None)
    assert kernels.rhs is kernels_for().rhs and kernels.run_batch is kernels_for().run_batch
    K = kernels_for(QUADRATIC)
    # the generated module returns the codes of granfric.simulation.codes (under the kernels' names)
    same = {n: n for n in ("SLIDE", "STUCK", "HOLD", "EV_STICK", "EV_SLIP", "EV_HOLD", "EXT_MIN", "EXT_MAX",
                           "EXT_BOUNDARY", "VAR_V", "VAR_Z")}
    renamed = {"OK": "ST_OK", "ERR_NONFINITE": "ST_NONFINITE", "ERR_MAXSTEPS": "ST_MAXSTEPS", "ERR_EVBUF": "ST_EVBUF",
               "ERR_CHATTER": "ST_CHATTER", "_EVLOC": "EVENTS_PER_STEP"}
    for name, code in {**same, **renamed}.items():
        assert getattr(K, name) == getattr(codes, code), name
    with pytest.raises(AttributeError, match="no attribute 'nonexistent'"):
        _ = kernels.nonexistent


def test_a_stuck_phase_without_closed_form_is_refused():
    bad = Model("quadratic_compaction", friction=LZH2000.friction,
                evolution=-z ** 2 / (eta * z_m) - v * (z - z_m) / R)
    with pytest.raises(KernelModelError, match=r"model 'quadratic_compaction'.*not affine in \(s, z\)"):
        kernels_for(bad)
    quadratic_f = F_d + beta * (z_m - z) ** 2 / (R * z_m) - nu * v * (z - z_m) / R
    bad_f = Model("quadratic_static_friction", friction=quadratic_f, evolution=LZH2000.evolution)
    with pytest.raises(KernelModelError, match=r"F\(z, 0\).*not affine in z"):
        kernels_for(bad_f)


def test_pack_names_the_coefficients_and_zeroes_the_inertial_ones_without_mass():
    K = kernels_for()
    par = K.pack(DRY)
    assert par.shape == (len(K.COEFFICIENTS),) and K.COEFFICIENTS[9] == "V" and par[9] == DRY.V
    named = dict(zip(K.COEFFICIENTS, par))
    assert named["k_over_m"] == DRY.k / DRY.m and named["inv_eta"] == 1 / DRY.eta
    qs = dict(zip(K.COEFFICIENTS, K.pack(DRY.replace(m=0.0))))
    assert qs["k_over_m"] == 0.0 and qs["inv_eta"] == 1 / DRY.eta


# ---------------------------------------------------------------------------- (d) the generated source
GENERATED = ("pack", "coef", "v_qs", "g_static", "rhs", "stuck_dg", "stuck_rate", "stuck_state_e",
             "stuck_g_coeffs", "drive_velocity", "spring_force")


def test_generated_source_has_named_coefficients_and_docstrings():
    tree = ast.parse(kernel_source(LZH2000))
    funcs = {node.name: node for node in ast.walk(tree) if isinstance(node, ast.FunctionDef)}
    assert set(GENERATED) <= set(funcs)
    for name, node in funcs.items():
        assert ast.get_docstring(node), name
    for name in GENERATED:   # what, the expression, the arguments and their units
        doc = ast.get_docstring(funcs[name])
        assert "Parameters\n----------" in doc and "Returns\n-------" in doc, name
    for name in set(GENERATED) - {"coef"}:
        indexed = [n for n in ast.walk(funcs[name]) if isinstance(n, ast.Subscript)]
        assert indexed == [], (name, [ast.unparse(n) for n in indexed])
    rhs_doc = ast.get_docstring(funcs["rhs"])
    assert "Parameters" in rhs_doc and "V : float" in rhs_doc and "(m/s)" in rhs_doc
    assert str(LZH2000.friction) in rhs_doc
    src = ast.unparse(funcs["rhs"])
    assert "k_over_m * s" in src and "/ m" not in src and "/ R" not in src and "/ eta" not in src


@pytest.mark.parametrize("A", [0.0, 0.5])
def test_generated_rates_match_finite_differences(A):
    """``v_qs_rate`` is dv_qs/dt along a motion of (s, z); ``stuck_dz_coeffs`` is dz/dtau of ``stuck_state``."""
    K = kernels_for()
    p = DRY.replace(A=A)
    par = K.pack(p)
    y = fixed_point_state(p, -1e-7)
    ds, dz, h = 1e-4, -3e-6, 1e-6
    fd = (K.v_qs(par, y[0] + h * ds, y[2] + h * dz) - K.v_qs(par, y[0] - h * ds, y[2] - h * dz)) / (2 * h)
    assert K.v_qs_rate(par, y[0], y[2], ds, dz) == pytest.approx(fd, rel=1e-6)
    coupled = A != 0.0
    z_lin, z_exp = K.stuck_dz_coeffs(par, coupled, p.V, y[0], y[2])
    c = K.stuck_rate(par, coupled)
    for tau in (0.01, 0.1, 1.0):
        fd = (K.stuck_state(par, coupled, p.V, y[0], y[2], tau + h)[1]
              - K.stuck_state(par, coupled, p.V, y[0], y[2], tau - h)[1]) / (2 * h)
        assert z_lin + c * z_exp * np.exp(c * tau) == pytest.approx(fd, rel=1e-6, abs=1e-9 * abs(c * z_exp))
