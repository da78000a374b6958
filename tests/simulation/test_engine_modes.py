"""The compiled engine's two other modes, for every model: the run without events (``stick=False``) and the
fixed-step ``method="rk4"`` (its default step from the compiled Jacobian, its stability check).

Independent answers: scipy ``solve_ivp`` (DOP853, rtol 1e-12) of the sliding field written here from each
model's equations (its TOML file), with no events, a drive that stops at a hold taken as two pieces; the paper's
own kernels (``granfric.simulate`` of ``preset("dry")``, which run ``lzh`` with ``stick=False`` and ``rk4``);
the RK4 stability function ``R(w) = 1 + w + w^2/2 + w^3/6 + w^4/24`` on the eigenvalues of a finite-difference
Jacobian.  Errors are scaled by the tolerance asked for, ``atol + rtol |y|``.
"""
import math
import warnings

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from granfric import preset, simulate
from granfric.analysis.hopf import steady_values
from granfric.model.catalog import load_model
from granfric.model.params import ParameterError
from granfric.simulation.drive import Drive
from granfric.simulation.engine_run import default_atol, run_engine
from granfric.simulation.result import IntegrationError

REF_RTOL = 1e-12
#: the f2 case of the paper (dry, V = 110 um/s, k = 135 N/m)
V_F2, K_F2 = 110e-6, 135.0


# --------------------------------------------------------------------------- the fields, written from the files
def _lzh_field(p, V):
    """Eqs. (1)-(3) of lzh.toml: F = F_d - beta (z - z_m)/R - nu v (z - z_m)/R, dz/dt = -z/eta - v (z - z_m)/R."""
    def f(t, y):
        s, v, z = y
        F = p["F_d"] - p["beta"] * (z - p["z_m"]) / p["R"] - p["nu"] * v * (z - p["z_m"]) / p["R"]
        return [V - v, (p["k"] * s - F) / p["m"], -z / p["eta"] - v * (z - p["z_m"]) / p["R"]]
    return f


def _ageing_field(p, V):
    """rate-state-ageing.toml: F = sigma (mu0 + a ln(v/V0) + b ln(V0 theta/Dc)), dtheta/dt = 1 - v theta/Dc."""
    def f(t, y):
        s, v, th = y
        F = p["sigma"] * (p["mu0"] + p["a"] * math.log(v / p["V0"]) + p["b"] * math.log(p["V0"] * th / p["Dc"]))
        return [V - v, (p["k"] * s - F) / p["m"], 1.0 - v * th / p["Dc"]]
    return f


def _slip_field(p, V):
    """rate-state-slip.toml: the friction of the ageing law, Ruina's slip law
    dtheta/dt = -(v theta/Dc) ln(v theta/Dc)."""
    def f(t, y):
        s, v, th = y
        F = p["sigma"] * (p["mu0"] + p["a"] * math.log(v / p["V0"]) + p["b"] * math.log(p["V0"] * th / p["Dc"]))
        x = v * th / p["Dc"]
        return [V - v, (p["k"] * s - F) / p["m"], -x * math.log(x)]
    return f


def _two_state_field(p, V):
    """rate-state-two.toml: F = sigma (mu0 + a ln(v/V0) + sum_i b_i ln(V0 theta_i/D_i)), Ruina's slip law
    dtheta_i/dt = -(v theta_i/D_i) ln(v theta_i/D_i)."""
    def f(t, y):
        s, v, t1, t2 = y
        F = p["sigma"] * (p["mu0"] + p["a"] * math.log(v / p["V0"]) + p["b1"] * math.log(p["V0"] * t1 / p["D1"])
                          + p["b2"] * math.log(p["V0"] * t2 / p["D2"]))
        x1, x2 = v * t1 / p["D1"], v * t2 / p["D2"]
        return [V - v, (p["k"] * s - F) / p["m"], -x1 * math.log(x1), -x2 * math.log(x2)]
    return f


def _reference(field, p, y0, pieces, t_eval, scale=None):
    """scipy DOP853 at REF_RTOL over ``pieces`` ``[(t0, t1, V), ...]`` (a drive that changes is a new piece), the
    states at ``t_eval``; atol 1e-3 REF_RTOL of each column's scale (default ``|y0|``)."""
    y, out = np.asarray(y0, dtype=float), []
    atol = 1e-3 * REF_RTOL * (np.abs(y) if scale is None else scale)
    for i, (t0, t1, V) in enumerate(pieces):
        inside = t_eval[(t_eval >= t0) & ((t_eval < t1) | (i == len(pieces) - 1))]
        sol = solve_ivp(field(p, V), (t0, t1), y, method="DOP853", rtol=REF_RTOL, atol=atol, t_eval=inside,
                        dense_output=True)
        assert sol.success, sol.message
        out.append(sol.y.T)
        y = sol.sol(t1)
    return np.concatenate(out)


def _lzh_scale(p):
    """The sizes of lzh's ``(s, v, z)``: the compacted layer's static stretch ``beta z_m / (R k)``, V, z_m."""
    return np.array([p["beta"] * p["z_m"] / p["R"] / p["k"], p["V"], p["z_m"]])


def _engine(p, t_end, **kw):
    """``run_engine`` (the engine's route of simulate, called directly so that lzh runs on it too)."""
    args = dict(y0="steady", perturbation=1e-3, drive=Drive(), method="dp8", rtol=1e-10, atol=None, grid=None,
                max_step=math.inf, max_steps=50_000_000, partial=False, on_range="warn", t_wall=0.0)
    args.update(kw)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")          # a RangeWarning where z leaves [0, z_m] without events
        return run_engine(p, t_end, **args)


def _scaled_error(y, ref, atol, rtol):
    """The largest ``|y - ref| / (atol + rtol |ref|)`` over the samples and columns."""
    return float(np.max(np.abs(y - ref) / (atol + rtol * np.abs(ref))))


# --------------------------------------------------------------------------- stick=False
@pytest.mark.parametrize(("name", "field", "method"), [("rate-state-ageing", _ageing_field, "dp8"),
                                                        ("rate-state-ageing", _ageing_field, "radau5"),
                                                        ("rate-state-slip", _slip_field, "dp8")])
def test_a_rate_state_run_without_events_is_the_sliding_field(name, field, method):
    """A rate-and-state law, lab at V = 100 um/s and k = 450 N/m (below k* = 500 N/m: steady sliding unstable),
    from steady sliding with the stretch scaled by 1.01, through simulate with stick=False: the samples against
    scipy."""
    model = load_model(name)
    p = model.values("lab", V=1e-4, k=450.0)
    T, rtol = 0.5, 1e-9
    grid = np.linspace(0.0, T, 51)
    r = simulate(p, T, y0="steady", perturbation=1e-2, stick=False, method=method, rtol=rtol, t_eval=grid)
    assert r.stats["stick"] is False and r.stats["method"] == method and not r.events
    ref = _reference(field, p, r.y[0], [(0.0, T, p["V"])], grid)
    atol = default_atol(model, p, steady_values(p)[0], rtol)
    assert np.ptp(ref[:, 1]) > p["V"]                    # the run moves: v swings by 3.7 V (ageing), 8.3 V (slip)
    assert _scaled_error(r.y, ref, atol, rtol) < 20.0    # measured 1.1 (dp8), 0.43 (radau5); slip 1.3


@pytest.mark.parametrize("drive", [Drive(), Drive(hold_from=0.03)], ids=["constant", "hold"])
def test_lzh_without_events_goes_through_negative_velocities(drive):
    """lzh, f2 parameters, from rest through the engine with stick=False: the slider starts backwards (the spring
    is relaxed, friction positive); the samples against scipy, and at a constant drive against the paper's
    kernels (their rodas4); with a hold the drive stops and the slider slides on, the spring relaxing (the
    sliding field with V = 0; the paper's kernels hold the slider at v = 0 there, and are not compared)."""
    p = load_model("lzh").values("dry", V=V_F2, k=K_F2)
    T, rtol = 0.06, 1e-10
    grid = np.linspace(0.0, T, 61)
    r = _engine(p, T, y0="rest", drive=drive, stick=False, rtol=rtol, grid=grid)
    assert r.stats["stick"] is False and not r.stuck.any()
    assert [e.kind for e in r.events] == ([] if drive.hold_from is None else ["hold"])
    assert r.y[:, 1].min() < -1e-3 * V_F2                          # a v < 0 excursion
    pieces = [(0.0, T, V_F2)] if drive.hold_from is None else [(0.0, 0.03, V_F2), (0.03, T, 0.0)]
    scale = _lzh_scale(p)
    ref = _reference(_lzh_field, p, [0.0, 0.0, 0.0], pieces, grid, scale)
    atol = rtol * scale
    assert _scaled_error(r.y, ref, atol, rtol) < 20.0
    if drive.hold_from is None:
        paper = simulate(preset("dry", V=V_F2, k=K_F2), T, stick=False, method="rodas4", rtol=rtol, t_eval=grid,
                         on_range="warn")            # the paper's kernels (their dp8 runs on the engine now)
        assert _scaled_error(r.y, paper.y, atol, rtol) < 20.0


def test_lzh_rk4_without_events_is_the_papers_rk4():
    """The same lzh run with rk4 at dt = 1e-5 s: the engine's route against the paper's RK4 kernels at the same
    step (the same method: agreement far below the method's own error) and against scipy (the method's error)."""
    p = load_model("lzh").values("dry", V=V_F2, k=K_F2)
    T, dt = 0.06, 1e-5
    grid = np.linspace(0.0, T, 61)
    r = _engine(p, T, y0="rest", stick=False, method="rk4", dt=dt, grid=grid)
    assert r.stats["dt"] == dt and r.stats["method"] == "rk4"
    paper = simulate(preset("dry", V=V_F2, k=K_F2), T, stick=False, method="rk4", dt=dt, t_eval=grid,
                     on_range="warn")
    scale = _lzh_scale(p)
    ref = _reference(_lzh_field, p, [0.0, 0.0, 0.0], [(0.0, T, V_F2)], grid, scale)
    own = np.max(np.abs(r.y - ref) / scale)
    assert own < 1e-7                                                         # measured 1.4e-9
    assert np.max(np.abs(r.y - paper.y) / scale) < max(1e-2 * own, 1e-13)    # measured 7e-13


def test_a_rate_state_run_without_events_stops_where_its_friction_is_not_finite():
    """An RK4 step far outside the stability region (check_stability=False) drives v below 0, where
    log(v) is not defined: an IntegrationError naming the time, not NaN samples."""
    p = load_model("rate-state-ageing").values("lab", V=1e-4, k=450.0)
    with pytest.raises(IntegrationError, match=r"^t = \S+ s: the run without events \(stick=False\) reached .*"
                                               r"not finite at v <= 0"):
        simulate(p, 0.1, y0="steady", stick=False, method="rk4", dt=1e-3, check_stability=False)


def test_without_events_the_range_check_warns():
    """stick=False defaults to on_range="warn": lzh from rest leaves z >= 0 backwards and is not stopped."""
    p = load_model("lzh").values("dry", V=V_F2, k=K_F2)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        r = run_engine(p, 0.06, y0="rest", perturbation=1e-3, drive=Drive(), method="dp8", rtol=1e-8, atol=None,
                       grid=None, max_step=math.inf, max_steps=10**6, partial=False, on_range="warn", t_wall=0.0,
                       stick=False)
    assert r.status == "success" and r.y[:, 2].min() < 0.0 and r.warnings
    assert any("z left the model's physical range" in str(w.message) for w in caught)


# --------------------------------------------------------------------------- rk4
def _fd_spectrum(field, p, V, y):
    """Eigenvalues of a central finite-difference Jacobian of ``field`` at ``y``."""
    y = np.asarray(y, dtype=float)
    J = np.empty((y.size, y.size))
    for j in range(y.size):
        h = 1e-6 * abs(y[j])
        e = np.zeros(y.size)
        e[j] = h
        J[:, j] = (np.array(field(p, V)(0.0, y + e)) - np.array(field(p, V)(0.0, y - e))) / (2 * h)
    return np.linalg.eigvals(J)


def test_rk4_converges_with_order_4_on_a_smooth_sliding_run():
    """rate-state-two (4-D), lab at V = 100 um/s, from steady sliding with the stretch scaled by 1.01, 20 ms
    through simulate with rk4: the end state against scipy at 4 steps; the order fitted from the slope."""
    p = load_model("rate-state-two").values("lab", V=1e-4)
    T = 0.02
    y0 = np.array(steady_values(p)[0], dtype=float)
    y0[0] *= 1.01
    ref = _reference(_two_state_field, p, y0, [(0.0, T, p["V"])], np.array([T]))[0]
    dts, errs = [], []
    for n in (200, 400, 800, 1600):
        r = simulate(p, T, y0=y0, method="rk4", dt=T / n)
        assert r.t[-1] == T and r.stats["n_steps"] in (n, n + 1)
        dts.append(T / n)
        errs.append(np.max(np.abs(r.y[-1] - ref) / np.abs(ref)))
    order = float(np.polyfit(np.log(dts), np.log(errs), 1)[0])
    assert order == pytest.approx(4.0, abs=0.3)         # measured 4.19 (successive 4.30, 4.18, 4.11)
    assert errs[-1] < 5e-9                               # measured 8.6e-10


def test_rk4_stick_slip_on_the_engine_is_dp8s():
    """lzh, f2 from rest, 4 s with stick on through the engine: rk4 at dt = 5e-5 s and at its default step
    against dp8 at rtol 1e-12, the slip times."""
    p = load_model("lzh").values("dry", V=V_F2, k=K_F2)
    T = 4.0
    ref = _engine(p, T, y0="rest", rtol=1e-12, on_range="raise")
    t_ref = np.array([e.t for e in ref.events if e.kind == "slip"])
    assert t_ref.size >= 2
    for dt in (5e-5, None):
        r = _engine(p, T, y0="rest", method="rk4", dt=dt, on_range="raise")
        t_slip = np.array([e.t for e in r.events if e.kind == "slip"])
        assert t_slip.size == t_ref.size
        # measured 8.6e-12 at 5e-5 s, 1.3e-11 at the default 5.5e-5 s (the compacted start's damping)
        assert np.max(np.abs(t_slip - t_ref) / t_ref) < 1e-10, r.stats["dt"]


def test_the_default_rk4_step_is_the_rule_on_the_models_spectrum():
    """The default step of rate-state-ageing (lab, from steady sliding) is 0.5 / max |lambda| over the
    eigenvalues of a finite-difference Jacobian at steady sliding (the start is steady sliding too), within
    the finite difference's accuracy; it is inside the RK4 stability region."""
    p = load_model("rate-state-ageing").values("lab", V=1e-4)
    T = 0.1                                          # t_end / 1000 = 1e-4 s is not the shorter bound
    r = simulate(p, T, y0="steady", perturbation=0.0, method="rk4")
    lam = _fd_spectrum(_ageing_field, p, p["V"], steady_values(p)[0])
    assert r.stats["dt"] == pytest.approx(0.5 / np.max(np.abs(lam)), rel=1e-5)
    w = r.stats["dt"] * lam
    assert np.all(np.abs(1 + w + w**2 / 2 + w**3 / 6 + w**4 / 24) <= 1.0)


@pytest.mark.parametrize("dt", [1e-3, -1e-4, math.inf])
def test_a_bad_rk4_step_is_refused_with_one_line_naming_dt(dt):
    """dt outside the RK4 stability region of the model's spectrum (1e-3 s: |dt lambda| about 10 on the
    damping rate a sigma/(m V) = 1e4 1/s), negative or infinite: a one-line ParameterError naming dt."""
    p = load_model("rate-state-ageing").values("lab", V=1e-4)
    with pytest.raises(ParameterError, match=r"^dt = ") as err:
        simulate(p, 0.01, method="rk4", dt=dt)
    assert "\n" not in str(err.value)


def test_the_stability_bound_in_the_message_is_the_edge_of_the_region():
    """The bound the refusal names: the step there keeps |R(dt lambda)| <= 1 for the finite-difference
    eigenvalues (to their accuracy), and 1 % more is refused."""
    import re

    p = load_model("rate-state-ageing").values("lab", V=1e-4)
    with pytest.raises(ParameterError) as err:
        simulate(p, 0.01, method="rk4", dt=1e-3)
    bound = float(re.search(r"dt <= (\S+) s", str(err.value)).group(1))
    lam = _fd_spectrum(_ageing_field, p, p["V"], steady_values(p)[0])
    w = bound * (1 - 1e-4) * lam
    assert np.all(np.abs(1 + w + w**2 / 2 + w**3 / 6 + w**4 / 24) <= 1.0)
    with pytest.raises(ParameterError, match=r"^dt = "):
        simulate(p, 0.01, method="rk4", dt=1.01 * bound)


def test_a_start_backwards_is_a_state_only_without_events_and_where_friction_is_finite():
    """y0 with v < 0: lzh runs it with stick=False (and the first sample is that state); with stick on, and for
    rate-and-state (log(v)) without events too, a one-line ParameterError naming y0's v."""
    lzh = load_model("lzh").values("dry", V=V_F2, k=K_F2)
    y0 = [0.0, -V_F2, 0.0]
    r = _engine(lzh, 1e-3, y0=y0, stick=False)
    np.testing.assert_array_equal(r.y[0], y0)
    with pytest.raises(ParameterError, match=r"^y0 v = .* need v >= 0"):
        _engine(lzh, 1e-3, y0=y0)
    ageing = load_model("rate-state-ageing").values("lab")
    with pytest.raises(ParameterError, match=r"^y0 v = -1e-06 m/s: need v > 0 \(the model cannot stick\)$"):
        simulate(ageing, 1e-3, y0=[0.0, -1e-6, 10.0], stick=False)


def test_a_long_rk4_run_without_a_grid_is_sampled_evenly(monkeypatch):
    """More steps than RK4_MAX_SAMPLES: that many samples, evenly spaced over [0, t_end], the end state that of
    the run with every step a sample (the grid's samples are sub-steps of the same steps)."""
    from granfric.simulation import engine_run

    p = load_model("rate-state-ageing").values("lab", V=1e-4)
    T, dt = 0.01, 1e-6
    every = simulate(p, T, y0="steady", method="rk4", dt=dt)
    assert every.t.size >= T / dt
    monkeypatch.setattr(engine_run, "RK4_MAX_SAMPLES", 1000)
    r = simulate(p, T, y0="steady", method="rk4", dt=dt)
    np.testing.assert_allclose(r.t, np.linspace(0.0, T, 1000), rtol=0, atol=1e-15)
    np.testing.assert_allclose(r.y[-1], every.y[-1], rtol=1e-12)


def test_rk4_runs_the_quasi_static_system_and_refuses_it_without_events():
    """rate-state-ageing lab with m = 0: rk4 at its default step (on the reduced field's spectrum, here
    t_end / 1000) against radau5 at rtol 1e-10, the end state (measured 1e-11); stick=False with the
    quasi-static system is refused in one line naming stick."""
    p = load_model("rate-state-ageing").values("lab", m=0.0)
    r = simulate(p, 50.0, method="rk4", y0="steady", perturbation=1e-2)
    ref = simulate(p, 50.0, method="radau5", rtol=1e-10, y0="steady", perturbation=1e-2)
    assert r.stats["inertia"] is False and r.stats["dt"] == pytest.approx(0.05)
    assert np.max(np.abs(r.y[-1] - ref.y[-1]) / np.abs(ref.y[-1])) < 1e-9
    with pytest.raises(ParameterError, match=r"^stick=False with inertia=False") as err:
        simulate(p, 1.0, stick=False)
    assert "\n" not in str(err.value)
