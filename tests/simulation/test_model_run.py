"""Direct integration of any model file (:func:`granfric.simulate`).

Expected values come from other routes: the built-in integrator of the LZH
form (``granfric.simulate``), the linear stability analysis of the model
(k*, the Hopf frequency, the eigenvector of the Jacobian), and a law that
reduces exactly to LZH when its extra coupling is 0.
"""
import math

import numpy as np
import pytest
import sympy as sp
from _models import MEMORY

from granfric import preset, simulate
from granfric.analysis.hopf import critical_stiffness, jacobian_at, steady_values
from granfric.analysis.stability import stability_point
from granfric.model.catalog import load_model, model_from_toml
from granfric.model.params import ParameterError
from granfric.simulation.engine_run import CannotStickError, default_atol
from granfric.simulation.result import IntegrationError
from granfric.simulation.summary import summarize

#: the f2 scene (granfric/scenes/f2.toml): dry preset, started at rest, 10 s
F2_T_END = 10.0
#: tight tolerance of the round trip
RT_RTOL = 1e-12

#: friction growing without bound as v -> 0: the slider is braked to v = 0 in finite time, and cannot stick
INVERSE = """
name = "inverse-velocity"
state = ["w"]
[parameters]
f0 = { unit = "N", value = 0.5, min = 0.0 }
c = { unit = "N", value = 0.01, gt = 0.0 }
V0 = { unit = "m/s", value = 1e-4, gt = 0.0 }
[equations]
friction = "f0 + c*V0/v"
w = "-w"
[presets.a]
m = 0.01
k = 100.0
V = 1e-4
"""


def _slips_builtin(res) -> np.ndarray:
    return np.array([t for t, kind in res.transitions if kind == "slip"])


@pytest.fixture(scope="module")
def f2_pair():
    """The f2 run by the model file ``lzh`` and by the built-in integrator, both DOP853 at rtol 1e-12."""
    lzh = load_model("lzh")
    run = simulate(lzh.values("dry"), F2_T_END, y0=(0.0, 0.0, 0.0), rtol=RT_RTOL)
    ref = simulate(preset("dry"), F2_T_END, method="dop853", rtol=RT_RTOL)
    return run, ref


# --------------------------------------------------------------------------- round trips
def test_lzh_file_reproduces_the_builtin_f2_period(f2_pair):
    run, ref = f2_pair
    slips, slips_ref = run.event_times("slip"), _slips_builtin(ref)
    assert slips.size == slips_ref.size >= 4
    period, period_ref = np.diff(slips), np.diff(slips_ref)
    # measured: 1.6e-13 relative (slip times 1.4e-13); the two differ in the absolute tolerance of s,
    # and in how events are located (both take the stuck phase in closed form)
    np.testing.assert_allclose(period, period_ref, rtol=1e-11, atol=0)
    np.testing.assert_allclose(slips, slips_ref, rtol=1e-11, atol=0)
    assert summarize(run, transient=2.0 / F2_T_END).period == pytest.approx(float(np.mean(period_ref[1:])), rel=1e-9)


def test_lzh_file_reproduces_the_builtin_stick_times(f2_pair):
    run, ref = f2_pair
    sticks_ref = np.array([t for t, kind in ref.transitions if kind == "stick"])
    np.testing.assert_allclose(run.event_times("stick"), sticks_ref, rtol=1e-9, atol=0)


def test_lzh_coupled_file_reproduces_the_builtin_relax_run():
    model = load_model("lzh-coupled")
    t_end = 0.5
    run = simulate(model.values("relax"), t_end, y0=(0.0, 0.0, 0.0), rtol=1e-11, n_out=4)
    ref = simulate(preset("relax"), t_end, method="dop853", rtol=1e-11, n_out=4)
    assert run.event_times("slip") == pytest.approx(_slips_builtin(ref), rel=1e-9)
    scale = default_atol(model, run.params, steady_values(run.params)[0], 1.0)
    y_ref = np.c_[ref.s, ref.v, ref.z]
    assert np.max(np.abs(run.y - y_ref) / (scale + np.abs(y_ref))) < 1e-8


# --------------------------------------------------------------------------- invariants
def test_invariants_of_the_f2_run(f2_pair):
    run, _ = f2_pair
    p, v, z = run.params, run.column("v"), run.column("z")
    atol_v = run.atol[1]
    assert np.all(v[~run.stuck] >= -atol_v) and np.all(v[run.stuck] == 0.0)
    assert np.all(z >= 0.0) and np.all(z <= p["z_m"])
    kinds = [e.kind for e in run.events]
    assert kinds == ["slip", "stick"] * (len(kinds) // 2) + ["slip"] * (len(kinds) % 2)
    _check_residuals(run)


def _check_residuals(run) -> None:
    """Each residual within the tolerance of its variable plus what the time's own resolution allows.

    Stick: ``|v|`` within ``atol_v + rtol V + |dv/dt| dt``; slip: ``|k s - F(0, q)|`` within
    ``k (atol_s + rtol |s|) + |dg/dt| dt``, with ``dt = 4 eps t`` (the time is located to a few ulps).
    """
    model, p = run.model, run.params
    S = model.symbols
    ys, subs = model.state_symbols(True), p.subs()
    slide = sp.lambdify([ys], [f.subs(subs) for f in model.field(True)])
    at_rest = [S["V"], 0, *(g.subs(S["v"], 0) for g in model.evolution)]
    rest = sp.lambdify([ys], [sp.sympify(f).subs(subs) for f in at_rest])
    excess = sp.lambdify([ys], (S["k"] * S["s"] - model.static_friction()).subs(subs))
    k, V = p["k"], p["V"]
    eps = np.finfo(float).eps
    for e in run.events:
        dt = 4 * eps * e.t
        if e.kind == "stick":
            rate = abs(slide(e.y)[1])
            assert abs(e.residual) <= run.atol[1] + run.rtol * V + rate * dt
        else:
            h = 1e-6 * e.t
            rate = abs(excess(e.y + h * np.array(rest(e.y), dtype=float)) - excess(e.y)) / h
            assert abs(e.residual) <= k * (run.atol[0] + run.rtol * abs(e.y[0])) + rate * dt
    assert run.events, "no event to check"


def test_columns_units_and_counts(f2_pair):
    run, _ = f2_pair
    assert run.names == ("s", "v", "z") and run.units == ("m", "m/s", "m")
    assert run.y.shape == (run.t.size, 3) and np.all(np.diff(run.t) >= 0)
    assert run.can_stick and run.n_steps > 0 and run.n_rhs > 10 * run.n_steps


# --------------------------------------------------------------------------- rate and state
@pytest.fixture(scope="module")
def ageing():
    model = load_model("rate-state-ageing")
    p = model.values("lab")
    return model, p, critical_stiffness(p, True)


def _v_swing(run, t0: float, t1: float) -> float:
    keep = (run.t >= t0) & (run.t <= t1)
    return float(np.ptp(run.column("v")[keep]))


@pytest.mark.parametrize("factor, grows", [(0.9, True), (1.1, False)])
def test_ageing_law_grows_below_k_star_and_decays_above(ageing, factor, grows):
    _model, p, k_star = ageing
    assert k_star == pytest.approx(500.00005, rel=1e-12)   # sigma (b - a)/Dc (1 + m V^2/(sigma a Dc))
    run = simulate(p.replace(k=factor * k_star), 400.0, rtol=1e-8, method="rodas4", y0="steady")
    early, late = _v_swing(run, 0.0, 100.0), _v_swing(run, 300.0, 400.0)
    assert (late > 1.5 * early) if grows else (late < early / 1.5)
    assert not run.can_stick and not run.events


def test_hopf_frequency_of_the_two_state_law():
    model = load_model("rate-state-two")
    p = model.values("lab")
    k_star = critical_stiffness(p, True)
    omega = stability_point(p.replace(k=k_star)).omega
    q = p.replace(k=k_star * (1 - 1e-5))
    lam, vec = np.linalg.eig(jacobian_at(q, True))
    i = int(np.argmax(lam.imag))
    y_ss, _ = steady_values(q)
    y0 = y_ss + 1e-4 * q["V"] * (vec[:, i] / vec[1, i]).real    # on the Hopf mode, v swings by 1e-4 V
    T = 2 * math.pi / omega
    run = simulate(q, 6 * T, y0=y0, rtol=1e-10, method="rodas4", n_out=20001)
    summ = summarize(run, transient=0.0)
    assert run.y.shape[1] == 4 and summ.period_from == "v_crossings" and summ.n_periods >= 4
    assert summ.period == pytest.approx(T, rel=1e-3)      # measured: 6e-6 relative


def test_a_law_that_cannot_stick_stops_at_v_zero_naming_the_time():
    model = model_from_toml(INVERSE)
    assert not model.can_stick
    stop = r"^t = [0-9.e+-]+ s: .*cannot stick.*not finite"
    with pytest.raises(CannotStickError, match=stop):
        simulate(model.values("a"), 1.0, perturbation=-0.01, y0="steady", rtol=1e-10)
    with pytest.raises(CannotStickError, match=stop):              # simulate's route: the same error
        simulate(model.values("a"), 1.0, perturbation=-0.01, method="dp8")


def test_a_law_that_cannot_stick_refuses_a_start_at_rest():
    model = load_model("rate-state-slip")
    p = model.values("lab")
    y_ss, _ = steady_values(p)
    with pytest.raises(ParameterError, match="cannot stick"):
        simulate(p, 1.0, y0=(y_ss[0], 0.0, y_ss[2]), rtol=1e-10)


# --------------------------------------------------------------------------- an invented law that sticks
def test_invented_two_state_law_sticks_and_releases():
    model = model_from_toml(MEMORY)
    assert model.can_stick
    run = simulate(model.values("dry"), 6.0, y0=(0.0, 0.0, 0.0, 0.0), rtol=1e-10)
    assert len(run.event_times("stick")) >= 3 and len(run.event_times("slip")) >= 3
    _check_residuals(run)
    w = run.column("w")
    assert np.all(w[run.stuck] >= 0) and np.all(run.column("v")[run.stuck] == 0)
    assert 0 < summarize(run, transient=2.0 / 6.0).stick_fraction < 1


def test_invented_law_without_its_coupling_is_lzh(f2_pair):
    model = model_from_toml(MEMORY)
    run = simulate(model.values("dry", c=0.0), F2_T_END, y0=(0.0, 0.0, 0.0, 0.0), rtol=RT_RTOL)
    _, ref = f2_pair
    assert np.diff(run.event_times("slip")) == pytest.approx(np.diff(_slips_builtin(ref)), rel=1e-9)


# --------------------------------------------------------------------------- errors
def test_leaving_the_range_names_variable_bound_and_time():
    model = load_model("lzh-coupled")
    p = model.values("relax", A=1.0)      # z relaxes towards A k s, far above z_m once the spring is loaded
    with pytest.raises(IntegrationError, match=r"^z left the model's physical range: it crosses the upper bound "
                                               r"6e-06 m at t = [0-9.e+-]+ s"):
        simulate(p, 100.0, y0=(0.0, 0.0, 0.0), rtol=1e-10)
    lzh = load_model("lzh")
    with pytest.raises(ParameterError, match=r"y0 z = 9e-06 m outside the physical range \[0, z_m = 8e-06\] m"):
        simulate(lzh.values("dry"), 1.0, y0=(0.0, 1e-3, 9e-6), rtol=1e-10)


def test_a_massless_slider_runs_on_the_force_balance():
    """m = 0 is the quasi-static system: ``k s = F(v, z)`` at every sample (Eq. 2 with m = 0), to a few rtol of
    the force scale, with the spring force from the samples and the friction from the model's own expression."""
    import sympy as sp

    model = load_model("lzh")
    p = model.values("dry").replace(m=0.0)
    run = simulate(p, 2.0, rtol=1e-9, y0="steady")
    assert not run.stats["inertia"]
    S = model.symbols
    F = sp.lambdify((S["v"], *[S[q] for q in model.state], *model.parameter_symbols), model.friction, "numpy")
    par = [p[n] for n in model.parameter_names]
    sliding = ~run.stuck
    balance = p["k"] * run.y[sliding, 0] - F(run.y[sliding, 1], *run.y[sliding, 2:].T, *par)
    assert np.max(np.abs(balance)) <= 10 * 1e-9 * p["k"] * np.max(np.abs(run.y[:, 0]))


def test_bad_arguments_are_named():
    model = load_model("lzh")
    p = model.values("dry")
    with pytest.raises(ParameterError, match="method"):
        simulate(p, 1.0, method="euler", y0="steady", rtol=1e-10)
    with pytest.raises(ParameterError, match="t_end"):
        simulate(p, -1.0, y0="steady", rtol=1e-10)
    with pytest.raises(ParameterError, match="y0"):
        simulate(p, 1.0, y0=(0.0, 0.0), rtol=1e-10)


# --------------------------------------------------------------------------- convergence
#: fitted slope of log(error) against log(rtol), per method: dp8 and rodas4 are tolerance-proportional;
#: radau5 takes the tolerance as given, and its error estimate (of order 3 for an order-5 solution)
#: over-estimates more at loose tolerances, so its error falls faster than rtol (Hairer's radau5.f maps rtol
#: to 0.1 rtol^(2/3) for this reason)
SLOPES = {"dp8": (0.85, 1.15), "rodas4": (0.85, 1.15), "radau5": (1.0, 1.4)}


@pytest.mark.parametrize("method", list(SLOPES))
def test_error_is_proportional_to_rtol(method):
    """Stable sliding (k = 1000 N/m > k* = 763 N/m): error at t = 0.1, 0.2, ... 0.5 s against scipy DOP853 at
    rtol 1e-13 (the built-in integrator's scipy route, another code)."""
    model = load_model("lzh")
    p = model.values("dry", k=1000.0)
    scale = default_atol(model, p, steady_values(p)[0], 1.0)
    ref = simulate(preset("dry", k=1000.0), 0.5, y0=steady_values(p)[0] * [1.001, 1, 1], method="dop853",
                   rtol=1e-13, n_out=6)
    ref_y = np.c_[ref.s, ref.v, ref.z]
    assert not ref.transitions
    rtols = np.array([1e-5, 1e-6, 1e-7, 1e-8, 1e-9])
    errs = []
    for rtol in rtols:
        run = simulate(p, 0.5, rtol=float(rtol), n_out=6, method=method, y0="steady")
        errs.append(np.max(np.abs(run.y - ref_y) / (scale + np.abs(ref_y))))
    slope = np.polyfit(np.log(rtols), np.log(errs), 1)[0]
    lo, hi = SLOPES[method]
    assert lo < slope < hi                          # measured 0.98 (dp8), 1.20 (radau5)
    assert np.all(np.array(errs) / rtols < 100)    # global error within 100 tolerances (measured ~30)
