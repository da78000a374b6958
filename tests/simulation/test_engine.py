"""The compiled engine on model files, against an independent scipy route with its own events.

The reference (``tests/_model_reference.py``) lambdifies the model's sympy
expressions itself and runs each phase as one ``solve_ivp`` call with a
terminal event (stick, release) or up to a drive boundary (velocity step,
hold), at rtol 1e-12.  Errors are scaled by the tolerance asked of the engine.
"""
import numpy as np
import pytest
from _model_reference import model_reference
from _models import MEMORY

from granfric.analysis.hopf import steady_values
from granfric.model.catalog import load_model, model_from_toml
from granfric.simulation.drive import Drive
from granfric.simulation.engine_run import default_atol
from granfric.simulation.integrate import simulate
from granfric.simulation.summary import summarize

#: the reference's tolerance
REF_RTOL = 1e-12
#: largest error of a sample, in tolerances asked of the engine (measured: 0.04-0.3 with rodas4 at rtol 1e-6..1e-10)
SAMPLE_TOLS = 10.0
#: largest error of an event time relative to the time, in tolerances (measured: 0.008-0.02 with dp8)
EVENT_TOLS = 1.0


def _scale(model, p):
    return default_atol(model, p, steady_values(p)[0], 1.0)


@pytest.mark.parametrize("rtol", [1e-8, 1e-10])
def test_a_four_dimensional_law_sticks_and_releases_at_the_reference_times(rtol):
    model = model_from_toml(MEMORY)
    p = model.values("dry")
    run = simulate(p, 6.0, y0=(0.0, 0.0, 0.0, 0.0), rtol=rtol)
    ref = model_reference(model, p, (0.0, 0.0, 0.0, 0.0), 6.0, rtol=REF_RTOL, atol=REF_RTOL * _scale(model, p))
    assert [e.kind for e in run.events] == [k for _, k in ref.transitions] and len(run.events) >= 6
    t, t_ref = np.array([e.t for e in run.events]), np.array([t for t, _ in ref.transitions])
    assert np.max(np.abs(t - t_ref) / t_ref) <= EVENT_TOLS * rtol


@pytest.fixture(scope="module")
def ageing_stiff():
    model = load_model("rate-state-ageing")
    p = model.values("lab", k=5000.0)
    return model, p, np.array(steady_values(p)[0], dtype=float)


@pytest.mark.parametrize("rtol", [1e-6, 1e-8])
@pytest.mark.parametrize("protocol", ["velocity step", "hold"])
def test_rate_state_velocity_step_and_hold_follow_the_reference(ageing_stiff, protocol, rtol):
    """A velocity step 1 -> 10 um/s at t = 20 s, and a hold (drive stopped, the spring relaxes by creep)."""
    model, p, y_ss = ageing_stiff
    drive = Drive(segments=((0.0, 1e-6), (20.0, 1e-5))) if protocol == "velocity step" else Drive(hold_from=20.0)
    run = simulate(p, 60.0, y0=y_ss, rtol=rtol, drive=drive, n_out=61)
    assert run.method == ("radau5" if rtol <= 1e-7 else "rodas4")      # auto: stiff (spectrum beyond STIFF_SPREAD)
    sc = _scale(model, p)
    ref = model_reference(model, p, y_ss, 60.0, segments=drive.segments, hold_from=drive.hold_from,
                          rtol=REF_RTOL, atol=REF_RTOL * sc, method="Radau")
    y_ref = ref(run.t)
    assert np.max(np.abs(run.y - y_ref) / (sc + np.abs(y_ref))) <= SAMPLE_TOLS * rtol
    if protocol == "velocity step":
        # 40 s after the step (40 / (Dc/V2) = 4e4 state times): steady sliding at V2, where
        # k s = sigma (mu0 + (a - b) ln(V2/V0)) (the steady state of the ageing law, theta = Dc/V2)
        sigma, a, b, V0 = p["sigma"], p["a"], p["b"], p["V0"]
        assert p["k"] * run.column("s")[-1] == pytest.approx(sigma * (0.6 + (a - b) * np.log(1e-5 / V0)), rel=1e-9)
    else:
        # held: the drive does not move, the slider creeps, the spring force only falls
        assert np.all(np.diff(run.column("s")[20:]) < 0) and np.all(run.column("v")[20:] > 0)


def test_a_law_that_sticks_is_held_at_rest():
    """lzh dry, held from t = 3 s (inside a slip or a stick): v = 0 and s constant from then on, z relaxes."""
    model = load_model("lzh")
    p = model.values("dry")
    run = simulate(p, 6.0, y0=(0.0, 0.0, 0.0), rtol=1e-10, drive=Drive(hold_from=3.0), n_out=61)
    ref = model_reference(model, p, (0.0, 0.0, 0.0), 6.0, hold_from=3.0, rtol=REF_RTOL,
                          atol=REF_RTOL * _scale(model, p))
    held = run.t > 3.0
    assert np.all(run.column("v")[held] == 0.0) and np.ptp(run.column("s")[held]) == 0.0
    assert np.all(run.stuck[held]) and run.events[-1].kind == "hold"
    sc = _scale(model, p)
    y_ref = ref(run.t)
    assert np.max(np.abs(run.y - y_ref) / (sc + np.abs(y_ref))) <= SAMPLE_TOLS * 1e-10


def test_one_method_list_for_model_files():
    """The command line and simulate's engine route accept the same methods: the engine's steppers (one list,
    methods.ENGINE_ADAPTIVE; the driver's table of adaptive steppers is the same names); a scene of any model
    takes every method of simulate (methods.METHODS), those among them."""
    from granfric.scenes.parse import METHODS as SCENE_METHODS
    from granfric.simulation.engine.driver import STEPPERS
    from granfric.simulation.engine_run import METHODS
    from granfric.simulation.methods import ENGINE_ADAPTIVE as CLI_METHODS
    from granfric.simulation.methods import METHODS as SIMULATE_METHODS

    assert METHODS == ("auto", *STEPPERS) == CLI_METHODS
    assert SCENE_METHODS == SIMULATE_METHODS and set(METHODS) <= set(SIMULATE_METHODS)


def test_located_velocity_peaks_agree_with_scipy_and_enter_the_summary():
    """rate-state-ageing, k = 450 N/m < k*: the growing oscillation's velocity peaks, each located by the engine,
    against scipy Radau at rtol 1e-12 with its own event on the acceleration (dv/dt = 0 from above)."""
    import sympy as sp
    from scipy.integrate import solve_ivp

    model = load_model("rate-state-ageing")
    p = model.values("lab", k=450.0)
    y0 = np.array(steady_values(p)[0], dtype=float)
    y0[0] *= 1.001
    rtol = 1e-10
    run = simulate(p, 500.0, y0=y0, rtol=rtol)
    peaks = run.extrema.of("v max")
    ys, subs = model.state_symbols(True), p.subs()
    field = sp.Matrix([sp.sympify(f).subs(subs) for f in model.field(True)])
    f, J = sp.lambdify([ys], list(field)), sp.lambdify([ys], field.jacobian(list(ys)).tolist())

    def accel(t, y):
        return f(y)[1]
    accel.direction = -1.0
    sc = _scale(model, p)
    ref = solve_ivp(lambda t, y: f(y), (0.0, 500.0), y0, method="Radau", rtol=REF_RTOL, atol=REF_RTOL * sc,
                    jac=lambda t, y: np.array(J(y), dtype=float), events=accel)
    v_ref = ref.y_events[0][:, 1]
    assert len(peaks) == len(v_ref) >= 4
    tol = run.atol[1] + rtol * v_ref
    assert np.max(np.abs(peaks[:, 1] - v_ref) / tol) <= SAMPLE_TOLS
    assert abs(summarize(run, transient=0.0).v_max - v_ref.max()) <= SAMPLE_TOLS * tol.max()


@pytest.mark.parametrize("name", ["rate-state-ageing", "rate-state-two"])
def test_located_extrema_of_every_state_variable_agree_with_scipy(name):
    """k = 0.95 k*: the growing oscillation's extrema of each state variable q_i (one for the ageing law, two
    for rate-state-two), each located by the engine, against scipy Radau at rtol 1e-12 with its own events on
    dq_i/dt = 0; at each located one the rate dq_i/dt is 0 to the tolerance."""
    import sympy as sp
    from scipy.integrate import solve_ivp

    from granfric.analysis.hopf import critical_stiffness
    from granfric.simulation.codes import EXT_MAX

    model = load_model(name)
    p = model.values("lab")
    p = p.replace(k=0.95 * critical_stiffness(p))
    y0 = np.array(steady_values(p)[0], dtype=float)
    y0[0] *= 1.001
    rtol = 1e-10
    run = simulate(p, 500.0, y0=y0, rtol=rtol)
    ys, subs = model.state_symbols(True), p.subs()
    field = sp.Matrix([sp.sympify(f).subs(subs) for f in model.field(True)])
    f, J = sp.lambdify([ys], list(field)), sp.lambdify([ys], field.jacobian(list(ys)).tolist())

    def rate(j):
        def g(t, y):
            return f(y)[j]
        return g
    columns = range(2, y0.size)
    sc = _scale(model, p)
    ref = solve_ivp(lambda t, y: f(y), (0.0, 500.0), y0, method="Radau", rtol=REF_RTOL, atol=REF_RTOL * sc,
                    jac=lambda t, y: np.array(J(y), dtype=float), events=[rate(j) for j in columns])
    ex = run.extrema
    for i, j in enumerate(columns):
        mine = ex.var == j
        later = ref.t_events[i] > 0.0          # dq/dt = 0 at the start (steady sliding's q): not an extremum
        t_ref, y_ref = ref.t_events[i][later], ref.y_events[i][later]
        assert mine.sum() == t_ref.size >= 4
        tol = run.atol[j] + rtol * np.abs(y_ref[:, j])
        assert np.max(np.abs(ex.y[mine, j] - y_ref[:, j]) / tol) <= SAMPLE_TOLS
        # a maximum where the rate falls through 0 (d2q/dt2 = (J f)_j < 0 at the reference's event), else a minimum
        falling = np.array([(np.array(J(y), dtype=float) @ np.array(f(y), dtype=float))[j] < 0 for y in y_ref])
        assert np.array_equal(ex.kind[mine] == EXT_MAX, falling)
        rates = np.array([f(y)[j] for y in ex.y[mine]])
        assert np.max(np.abs(rates)) <= SAMPLE_TOLS * rtol * np.max(np.abs(np.array([f(y)[j] for y in run.y])))


def test_a_run_that_fills_its_buffers_is_repeated_with_larger_ones_and_returns_the_same(monkeypatch):
    """The lzh dry run from rest (20 events, about 2,000 samples at rtol 1e-6) with buffers of 64 samples and 4
    events: grown by BUFFER_GROWTH and the run repeated; samples, events and counts as with the default capacities."""
    from granfric.simulation.engine import driver

    model = load_model("lzh")
    p = model.values("dry")
    want = simulate(p, 20.0, y0=(0.0, 0.0, 0.0), rtol=1e-6, method="dp8")
    monkeypatch.setattr(driver, "OUTPUT_BUFFER", 64)
    monkeypatch.setattr(driver, "EVENT_BUFFER", 4)
    got = simulate(p, 20.0, y0=(0.0, 0.0, 0.0), rtol=1e-6, method="dp8")
    assert got.t.size == want.t.size > 64 and len(got.events) == len(want.events) > 4
    assert np.array_equal(got.y, want.y) and np.array_equal(got.t, want.t)
    assert [(e.t, e.kind) for e in got.events] == [(e.t, e.kind) for e in want.events]
    assert got.n_steps == want.n_steps


def test_the_last_sample_is_at_t_end_exactly_with_and_without_a_grid():
    """Runs of the lzh file from 60 states of a stick-slip run, for random durations: the grid's last point
    t_end is sampled and a run without a grid ends on a sample at t_end, also where t + (t_end - t) falls an
    ulp short of t_end (found with the closed-form stuck phase of a sensitivity run: 0.4760194314362198 s
    from the state below lost its last grid sample)."""
    from granfric.simulation.engine.sensitivity import model_sensitivity

    model = load_model("lzh")
    p = model.values("dry")
    found = [0.00016819025714447715, 0.00019503925754556155, 3.3752813208560285e-06]
    run = model_sensitivity(model, p, 0.4760194314362198, params=(), y0=found, t_eval=[0.0, 0.4760194314362198])
    assert run.t.tolist() == [0.0, 0.4760194314362198]
    base = simulate(p, 20.0, y0=(0.0, 0.0, 0.0), rtol=1e-8)
    rng = np.random.default_rng(1)
    for j in rng.integers(base.t.size, size=60):
        y = base.y[j].copy()
        y[1] = 0.0 if base.stuck[j] else y[1]
        t_end = float(rng.uniform(1e-3, 0.5))
        grid = simulate(p, t_end, y0=y, rtol=1e-8, t_eval=[0.0, t_end])
        free = simulate(p, t_end, y0=y, rtol=1e-8)
        sens = model_sensitivity(model, p, t_end, params=(), y0=y, rtol=1e-8, t_eval=[0.0, t_end])
        assert grid.t.tolist() == [0.0, t_end] and sens.t.tolist() == [0.0, t_end] and free.t[-1] == t_end
