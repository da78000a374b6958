"""scipy's methods (rk45, dop853, radau, bdf) on any model's compiled functions, against independent routes.

Independent routes: the compiled engine (its own steppers, dense output and event location; radau5 for the
stiff rate-and-state runs, where dp8 needs millions of steps for stability alone, dp8 elsewhere) at rtol
1e-12, and a plain ``solve_ivp`` written here: LSODA on the sliding field and the field at rest lambdified
from the model's equations (``Model.field``, ``Model.evolution``, ``Model.static_friction``), with its own
stick event ``v = 0`` and release event ``k s - F(0, q) = 0``.  Errors are scaled by the tolerance asked for,
``atol + rtol |y|`` per column with the route's own atol.
"""
import math
import re
from pathlib import Path

import numpy as np
import pytest
import sympy as sp
from scipy.integrate import solve_ivp

from granfric import Drive, IntegrationError, ParameterError, load_model, preset, simulate
from granfric.model.catalog import model_from_toml
from granfric.model.spec import Model, Parameter
from granfric.simulation.contract import RunSpec
from granfric.simulation.engine.field_code import compiled_field
from granfric.simulation.engine_run import CannotStickError
from granfric.simulation.methods import implementation
from granfric.simulation.scipy_driver import model_problem

RTOL = 1e-8
REF_RTOL = 1e-12
#: global error of a run in units of its local tolerance (errors accumulate over many steps and phases)
GLOBAL = 100.0
AGEING = load_model("rate-state-ageing")
TWO = load_model("rate-state-two")
#: the ageing law's lab preset: k* = sigma (b - a)/Dc = 500 N/m; 1000 N/m settles, 450 N/m oscillates (a
#: growing cycle, period about 94 s), 100 N/m slips in bursts (v from 1e-11 m/s to 0.04 m/s and back)
STABLE, CYCLING, STICK_SLIP = AGEING.values("lab"), AGEING.values("lab", k=450.0), AGEING.values("lab", k=100.0)
#: a slip of STICK_SLIP: a maximum of v above this (m/s)
SLIP_V = 1e-3
#: a heavy slider: the velocity damping sigma a/(m v) ~ 1e2 1/s, not stiff for the explicit solvers
HEAVY = AGEING.values("lab", m=100.0)
#: the lzh model with a compaction at rest that is not affine in z: the rest phase has no closed form; with
#: eta = 2 s (NONLINEAR_PRESET) the layer is still 18 % dilated when the slider slips again
NONLINEAR_REST = model_from_toml(
    (Path(__file__).parents[2] / "granfric/model/models/lzh.toml").read_text()
    .replace('name = "lzh"', 'name = "lzh-nonlinear-rest"')
    .replace('z = "-z/eta - v*(z - z_m)/R"', 'z = "-z*(1 + z/z_m)/eta - v*(z - z_m)/R"'))
NONLINEAR_PRESET = NONLINEAR_REST.values("dry", eta=2.0)


# ---------------------------------------------------------------- the independent solve_ivp route
def _lambdified(p):
    """The sliding field, its Jacobian, the field at rest and the release function of ``p.model`` as numpy
    functions of the state, from the model's equations."""
    model = p.model
    S = model.symbols
    ys = list(model.state_symbols(True))
    values = {S[n]: p[n] for n in model.parameter_names}
    slide = sp.Matrix(model.field(True)).xreplace(values)
    fun = sp.lambdify([ys], list(slide), "numpy")
    jac = sp.lambdify([ys], slide.jacobian(ys), "numpy")
    field = (lambda t, y: np.array(fun(y), dtype=float), lambda t, y: np.array(jac(y), dtype=float))
    if not model.can_stick:
        return (*field, None, None)
    rest_field = sp.Matrix([S["V"], 0, *(g.subs(S["v"], 0) for g in model.evolution)]).xreplace(values)
    rest = sp.lambdify([ys], list(rest_field), "numpy")
    release = sp.lambdify([ys], (S["k"] * S["s"] - model.static_friction()).xreplace(values), "numpy")
    return (*field, lambda t, y: np.array(rest(y), dtype=float), lambda t, y: float(release(y)))


def _stick(t, y):
    """The stick event: v reaches 0 from above."""
    return y[1]


_stick.terminal, _stick.direction = True, -1


def reference(p, t_end, y0, t_eval, atol, stick=True):
    """``(samples at t_eval, [(t, kind)] of the sticks and slips)``: LSODA phase by phase at REF_RTOL."""
    fun, jac, rest, release = _lambdified(p)

    def slip(t, y):
        """The release event: k s - F(0, q) reaches 0 from below."""
        return release(t, y)

    slip.terminal, slip.direction = True, 1
    t, y, at_rest, pieces, events = 0.0, np.array(y0, dtype=float), False, [], []
    if stick and y[1] == 0.0 and release(0.0, y) <= 0.0:
        at_rest = True
    while t < t_end:
        kw = dict(method="LSODA", rtol=REF_RTOL, atol=atol * REF_RTOL / RTOL, dense_output=True)
        if at_rest:
            sol = solve_ivp(rest, (t, t_end), y, events=[slip], **kw)
        else:
            sol = solve_ivp(fun, (t, t_end), y, jac=jac, events=[_stick] if stick else None, **kw)
        assert sol.status >= 0, sol.message
        pieces.append((t, sol.t[-1], sol.sol, at_rest))
        t, y = float(sol.t[-1]), sol.y[:, -1].copy()
        if sol.status == 1:
            y[1] = 0.0
            if at_rest or release(t, y) < 0.0:
                events.append((t, "slip" if at_rest else "stick"))
                at_rest = not at_rest
    out = np.empty((t_eval.size, len(y0)))
    for i, tq in enumerate(t_eval):
        _t0, _t1, sol, still = next(pc for pc in pieces if pc[0] <= tq <= pc[1])
        out[i] = sol(tq)
        if still:
            out[i, 1] = 0.0
    return out, events


def reference_quasistatic(p, t_end, y0, t_eval, atol):
    """Samples ``(s, v, q...)`` at ``t_eval`` of a quasi-static run of a law that cannot stick: LSODA at REF_RTOL
    on the 2-D field ``Model.field(inertia=False)`` in ``(s, q...)`` (v eliminated from ``k s = F(v, q)`` by
    sympy), v from that solution."""
    model = p.model
    S = model.symbols
    xs = list(model.state_symbols(False))
    values = {S[n]: p[n] for n in model.parameter_names}
    field = sp.Matrix(model.field(False)).xreplace(values)
    fun, jac = sp.lambdify([xs], list(field), "numpy"), sp.lambdify([xs], field.jacobian(xs), "numpy")
    velocity = sp.lambdify([xs], model.quasistatic_velocity().xreplace(values), "numpy")
    keep = [0, *range(2, len(y0))]
    sol = solve_ivp(lambda t, x: np.array(fun(x), dtype=float), (0.0, t_end), np.asarray(y0)[keep], method="LSODA",
                    jac=lambda t, x: np.array(jac(x), dtype=float), rtol=REF_RTOL, atol=atol[keep] * REF_RTOL / RTOL,
                    t_eval=t_eval)
    assert sol.success, sol.message
    x = sol.y.T
    return np.column_stack([x[:, 0], [float(velocity(row)) for row in x], x[:, 1:]])


def scaled(y, y_ref, atol, rtol=RTOL):
    """The largest error of ``y`` against ``y_ref`` in units of ``atol + rtol |y_ref|`` (per column)."""
    return float(np.max(np.abs(np.asarray(y) - y_ref) / (atol + rtol * np.abs(y_ref))))


def _times(events, kinds=("stick", "slip")):
    """``[(t, kind)]`` of the sticks and slips of a run's events or transitions."""
    return [(float(e.t), e.kind) for e in events if e.kind in kinds]


def _same_extrema(got, want, col, atol, t_scale):
    """Located extrema ``(t, state...)`` of column ``col``: the extremal values within GLOBAL tolerances; the
    times within ``sqrt(GLOBAL rtol) t_scale`` (at an extremum a value error ``e`` moves the time by about
    ``sqrt(e / |y''|)``, and with it the other columns: those are not compared)."""
    assert got.shape == want.shape and got.shape[0] >= 1, (got, want)
    assert scaled(got[:, 1 + col], want[:, 1 + col], atol[col]) < GLOBAL
    assert np.max(np.abs(got[:, 0] - want[:, 0])) <= math.sqrt(GLOBAL * RTOL) * t_scale


def _same_events(got, want, t_scale):
    """Same kinds in the same order, times within GLOBAL tolerances of ``t_scale`` (s)."""
    assert [k for _, k in got] == [k for _, k in want]
    dt = max((abs(a - b) for (a, _), (b, _) in zip(got, want)), default=0.0)
    assert dt <= GLOBAL * RTOL * t_scale, dt


# ---------------------------------------------------------------- rate-and-state: the law cannot stick
@pytest.mark.parametrize("method", ["radau", "bdf"])
@pytest.mark.parametrize("p", [STABLE, CYCLING], ids=["settles", "oscillates"])
def test_rate_state_ageing_samples_against_the_engine_and_solve_ivp(method, p):
    t_eval = np.linspace(0.0, 50.0, 101)
    r = simulate(p, 50.0, method=method, rtol=RTOL, t_eval=t_eval)
    assert r.stats["method"] == method and r.y.shape == (t_eval.size, 3) and not r.events
    atol = np.array(r.stats["atol"])
    engine = simulate(p, 50.0, method="radau5", rtol=REF_RTOL, t_eval=t_eval)
    ref, _ = reference(p, 50.0, r.y[0], t_eval, atol, stick=False)
    assert scaled(engine.y, ref, atol) < 1.0          # the two references agree far below RTOL
    assert scaled(r.y, engine.y, atol) < GLOBAL
    assert scaled(r.y, ref, atol) < GLOBAL


@pytest.mark.parametrize("method", ["radau", "bdf"])
def test_rate_state_ageing_slip_against_the_engine(method):
    """The slip of a stick-slip run (the maximum of v above SLIP_V, the minima of s and theta within a second
    of it): times and states against the engine's located extrema.  (In the creep after it, v ~ 1e-10 m/s,
    both routes locate a few maxima and minima of v of the size of its atol: those are not compared.)"""
    t_end = 100.0
    r = simulate(STICK_SLIP, t_end, method=method, rtol=RTOL)
    engine = simulate(STICK_SLIP, t_end, method="radau5", rtol=REF_RTOL)
    atol = np.array(r.stats["atol"])
    for col, is_max in ((1, True), (0, False), (2, False)):
        got, want = (_slip_extrema(x, col, is_max) for x in (r, engine))
        assert got.shape == (1, 4), (col, got)
        _same_extrema(got, want, col, atol, t_end)


def _slip_extrema(r, col, is_max):
    """``(t, state...)`` of the located extrema of column ``col`` of ``r`` within 1 s of a slip (a maximum of v
    above SLIP_V)."""
    x, v_max = _extrema(r, col, is_max), _extrema(r, 1, True)
    t_slip = v_max[v_max[:, 2] > SLIP_V, 0]
    return x[np.any(np.abs(x[:, :1] - t_slip[None, :]) < 1.0, axis=1)]


def _extrema(r, col, is_max):
    """``(t, state...)`` rows of the located extrema of column ``col`` of ``r``."""
    from granfric.simulation.codes import EXT_MAX, EXT_MIN

    keep = (r.extrema.var == col) & (r.extrema.kind == (EXT_MAX if is_max else EXT_MIN))
    return np.column_stack([r.extrema.t[keep], r.extrema.y[keep]])


@pytest.mark.parametrize("method", ["rk45", "dop853"])
def test_explicit_methods_on_a_heavy_slider_against_dp8_and_solve_ivp(method):
    t_eval = np.linspace(0.0, 20.0, 81)
    r = simulate(HEAVY, 20.0, method=method, rtol=RTOL, t_eval=t_eval)
    atol = np.array(r.stats["atol"])
    engine = simulate(HEAVY, 20.0, method="dp8", rtol=REF_RTOL, t_eval=t_eval)
    ref, _ = reference(HEAVY, 20.0, r.y[0], t_eval, atol, stick=False)
    assert scaled(engine.y, ref, atol) < 1.0
    assert scaled(r.y, engine.y, atol) < GLOBAL
    assert scaled(r.y, ref, atol) < GLOBAL


def test_rate_state_two_four_columns_against_the_engine():
    p = TWO.values("lab")
    t_eval = np.linspace(0.0, 30.0, 61)
    r = simulate(p, 30.0, method="radau", rtol=RTOL, t_eval=t_eval)
    assert r.y.shape == (t_eval.size, 4) and r.names == ("s", "v", "theta1", "theta2")
    atol = np.array(r.stats["atol"])
    assert atol.shape == (4,)
    engine = simulate(p, 30.0, method="radau5", rtol=REF_RTOL, t_eval=t_eval)
    ref, _ = reference(p, 30.0, r.y[0], t_eval, atol, stick=False)
    assert scaled(engine.y, ref, atol) < 1.0
    assert scaled(r.y, engine.y, atol) < GLOBAL
    assert scaled(r.y, ref, atol) < GLOBAL


@pytest.mark.parametrize("method", ["radau", "bdf"])
def test_quasi_static_rate_state_against_the_engine_and_the_reduced_system(method):
    """m = 0: the reduction of granfric.model.quasistatic in (s, v, theta) against the engine's run of it and
    the 2-D system in (s, theta) with v from the force balance."""
    p, t_eval = AGEING.values("lab", m=0.0, k=450.0), np.linspace(0.0, 50.0, 101)
    r = simulate(p, 50.0, method=method, rtol=RTOL, t_eval=t_eval)
    assert r.stats["inertia"] is False and r.y.shape == (t_eval.size, 3)
    atol = np.array(r.stats["atol"])
    engine = simulate(p, 50.0, method="radau5", rtol=REF_RTOL, t_eval=t_eval)
    ref = reference_quasistatic(p, 50.0, r.y[0], t_eval, atol)
    assert scaled(engine.y, ref, atol) < 1.0
    assert scaled(r.y, engine.y, atol) < GLOBAL
    assert scaled(r.y, ref, atol) < GLOBAL


def test_quasi_static_stick_slip_with_the_engine():
    p, t_end = NONLINEAR_REST.values("dry", eta=2.0, m=0.0), 6.0
    r = simulate(p, t_end, method="radau", rtol=RTOL)
    engine = simulate(p, t_end, method="radau5", rtol=REF_RTOL)
    assert len(r.events) >= 6 and np.all(r.y[r.stuck, 1] == 0.0) and np.all(r.y[:, 1] >= 0.0)
    _same_events(_times(r.events), _times(engine.events), t_end)


# ---------------------------------------------------------------- models that stick
@pytest.mark.parametrize("method", ["rk45", "dop853", "radau", "bdf"])
def test_lzh_through_the_compiled_functions_sticks_and_slips_with_the_engine(method):
    """The paper's model on its compiled functions (not on the paper's kernels), its events against the
    engine's dp8 and solve_ivp's."""
    p, t_end = preset("dry"), 6.0
    problem = model_problem(p, t_end, y0=None, perturbation=1e-3, drive=Drive(), stick=True, t_eval=None,
                            max_steps=10**6, rtol=RTOL)
    assert problem.compiled is not None and compiled_field(p.model).rest_affine
    tr = implementation(method).run(problem, RunSpec(rtol=RTOL))
    assert tr.status == 0 and tr.y.shape[1] == 3
    assert np.all(tr.y[tr.stuck, 1] == 0.0) and np.all(tr.y[:, 1] >= 0.0)
    engine = simulate(p, t_end, method="dp8", rtol=REF_RTOL)
    _, ref = reference(p, t_end, problem.y0, np.zeros(1), np.array(tr.stats["atol"]))
    assert len(ref) >= 6
    _same_events(_times(engine.events), ref, t_end)
    _same_events(_times(tr.transitions), ref, t_end)
    atol_v = tr.stats["atol"][1]
    assert all(abs(e.residual) <= atol_v for e in tr.transitions if e.kind == "stick")


@pytest.mark.parametrize("method", ["radau", "dop853"])
def test_a_rest_phase_without_closed_form_against_the_engine_and_solve_ivp(method):
    p, t_end = NONLINEAR_PRESET, 10.0
    assert not compiled_field(NONLINEAR_REST).rest_affine
    r = simulate(p, t_end, method=method, rtol=RTOL)
    engine = simulate(p, t_end, method="dp8", rtol=REF_RTOL)
    _, ref = reference(p, t_end, r.y[0], np.zeros(1), np.array(r.stats["atol"]))
    assert len(ref) >= 4
    _same_events(_times(engine.events), ref, t_end)
    _same_events(_times(r.events), ref, t_end)
    # the maxima of z (at the end of each slip) and the minima of s (inside each slip)
    for col, is_max in ((2, True), (0, False)):
        _same_extrema(_extrema(r, col, is_max), _extrema(engine, col, is_max), col, np.array(r.stats["atol"]), t_end)


def test_holds_and_velocity_steps_against_the_engine():
    drive = Drive(segments=((0.0, 1.1e-4), (2.5, 2e-4)), hold_from=4.5)
    p, t_end = NONLINEAR_PRESET, 6.0
    r = simulate(p, t_end, method="radau", rtol=RTOL, drive=drive)
    engine = simulate(p, t_end, method="dp8", rtol=REF_RTOL, drive=drive)
    _same_events(_times(r.events, ("stick", "slip", "hold")), _times(engine.events, ("stick", "slip", "hold")), t_end)
    assert r.events[-1].kind == "hold" and np.all(r.y[r.t > 4.5, 1] == 0.0)
    # a law that cannot stick slides on through the hold, the spring relaxing
    t_eval = np.linspace(0.0, 20.0, 41)
    drive = Drive(segments=((0.0, 1e-6), (5.0, 3e-6)), hold_from=12.0)
    r = simulate(HEAVY, 20.0, method="dop853", rtol=RTOL, drive=drive, t_eval=t_eval)
    engine = simulate(HEAVY, 20.0, method="dp8", rtol=REF_RTOL, drive=drive, t_eval=t_eval)
    assert [e.kind for e in r.events] == [e.kind for e in engine.events] == ["hold"]
    assert not r.stuck.any() and r.y[-1, 1] > 0.0
    assert scaled(r.y, engine.y, np.array(r.stats["atol"])) < GLOBAL


@pytest.mark.parametrize("method", ["rk45", "dop853", "radau", "bdf"])
def test_a_law_that_cannot_stick_stops_where_v_reaches_0_with_the_engine(method):
    """``F = f0 + c V0/v`` diverges at v = 0, which the slider reaches in finite time from below steady sliding:
    the explicit solvers step onto v <= 0 (a stick event), the implicit ones fail just before it; both name the
    time, which agrees with the engine's."""
    model = Model(name="inverse-law", state=("w",), parameters=(
        Parameter("f0", "N", 0.5, 0.0, None, False), Parameter("c", "N", 0.01, 0.0, None, True),
        Parameter("V0", "m/s", 1e-4, 0.0, None, True)), friction="f0 + c*V0/v", evolution=("-w",),
        presets={"a": {"m": 0.01, "k": 100.0, "V": 1e-4}})
    p = model.values("a")
    stop = r"^t = ([0-9.e+-]+) s: .*cannot stick.*not finite"
    with pytest.raises(CannotStickError, match=stop) as got:
        simulate(p, 1.0, perturbation=-0.01, method=method, rtol=RTOL)
    with pytest.raises(CannotStickError, match=stop) as want:
        simulate(p, 1.0, perturbation=-0.01, rtol=REF_RTOL, method="dp8", y0="steady")
    t_got, t_want = (float(re.match(stop, str(e.value)).group(1)) for e in (got, want))
    assert t_got == pytest.approx(t_want, rel=1e-4)


@pytest.mark.filterwarnings("ignore::granfric.simulation.domain.RangeWarning")   # z leaves [0, z_m] first
def test_runs_without_events_against_the_engine():
    """stick=False: no events, a hold stops the drive with the slider sliding on; a law whose field stops being
    finite on the way (the lzh variant's z runs away once v < 0) stops where the engine's does."""
    t_eval, drive = np.linspace(0.0, 4.0, 81), Drive(hold_from=3.0)
    r = simulate(HEAVY, 4.0, method="dop853", rtol=RTOL, t_eval=t_eval, stick=False, drive=drive)
    engine = simulate(HEAVY, 4.0, method="dp8", rtol=REF_RTOL, t_eval=t_eval, stick=False, drive=drive)
    assert [e.kind for e in r.events] == [e.kind for e in engine.events] == ["hold"] and not r.stuck.any()
    assert scaled(r.y, engine.y, np.array(r.stats["atol"])) < GLOBAL
    times = []
    for method, rtol in (("radau", RTOL), ("dp8", REF_RTOL)):
        with pytest.raises(IntegrationError) as err:
            simulate(NONLINEAR_PRESET, 4.0, method=method, rtol=rtol, y0="steady", stick=False, on_range="warn")
        times.append(float(re.search(r"t = ([0-9.e+-]+) s", str(err.value)).group(1)))
    assert times[0] == pytest.approx(times[1], rel=1e-4) and 0.0 < times[0] < 4.0


# ---------------------------------------------------------------- bad input
@pytest.mark.parametrize("kw, word", [({"stick": False, "inertia": False}, "stick=False"),
                                      ({"atol": [1e-9, 1e-9]}, "atol"),
                                      ({"y0": (1.0, 2.0)}, "y0")])
def test_bad_input_is_one_line_naming_the_argument(kw, word):
    with pytest.raises(ParameterError) as err:
        simulate(STABLE, 1.0, method="radau", **kw)
    assert word in str(err.value) and "\n" not in str(err.value)
