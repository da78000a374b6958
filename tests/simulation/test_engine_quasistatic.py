"""The quasi-static spring-slider (m = 0, ``inertia=False``) of any model on the compiled engine.

Independent routes: a scipy ``solve_ivp`` of the reduced system in ``(s, q)``
written here, with v solved from the force balance ``k s = F(v, q)`` by
``scipy.optimize.brentq`` at every evaluation and its own stick and release
events; the paper's own kernels (their reduced 2-D system) for ``lzh``; the
closed-form steady friction of rate-and-state laws; the eigenvalues of the
2x2 quasi-static Jacobian of the ageing law, by central differences of the
closed-form reduced field, with Ruina's critical stiffness
``k_c = sigma (b - a)/Dc``.  Errors are scaled by the tolerance asked of the
engine.
"""
import math

import numpy as np
import pytest
import sympy as sp
from scipy.integrate import solve_ivp
from scipy.optimize import brentq

import granfric
from granfric.analysis.hopf import steady_values
from granfric.model.catalog import load_model
from granfric.model.params import ParameterError
from granfric.model.spec import Model, Parameter
from granfric.simulation.contract import EXT_MAX
from granfric.simulation.drive import Drive
from granfric.simulation.engine_run import default_atol

#: the reference's tolerance
REF_RTOL = 1e-12
#: largest error of an event time relative to the time, in tolerances asked of the engine (measured on lzh dry
#: from rest, 6 s: 0.65-1.7 with dp8, rodas4, radau5 at rtol 1e-7 and 1e-10)
EVENT_TOLS = 5.0
#: largest error of the state at an event, in tolerances of the column's scale (measured: 0.05-4)
STATE_TOLS = 10.0
#: largest error of a sample, in tolerances relative to its scale plus its size, where the motion is smooth
#: (measured: rate-state-ageing and rate-state-two after a velocity step, 0.002-2.9)
SAMPLE_TOLS = 10.0
#: the same inside stick-slip or a ringing response, where a sample inherits the error of the phase times its
#: rate (measured: lzh dry 91-231 in v, the slip law after a velocity step 22-190 in v)
PHASE_TOLS = 500.0
#: largest |k s - F(v, q)| while sliding, in tolerances of the force scale.  Each model of the table has a
#: closed-form force-balance velocity, so the reduced field is evaluated there and v is set back on the balance
#: after every accepted step: the samples of those steps keep it to round-off (0.8-7 eps of the force scale
#: at rtol 1e-10); the located events and extrema are states of sub-steps from such a state, within 1.3e-4
#: tolerances (measured: lzh dry dp8 at rtol 1e-6; 2.7e-6 radau5, 2.6e-7 rodas4)
BALANCE_TOLS = 1e-3


class ForceBalance:
    """The reduced quasi-static system of ``model`` at ``p`` in ``(s, q...)``: v from ``k s = F(v, q)`` by
    brentq (0 where the spring does not beat static friction)."""

    def __init__(self, model, p):
        S = model.symbols
        args = (S["v"], *(S[q] for q in model.state))
        sub = {model.symbols[n]: p[n] for n in model.parameter_names if n != "V"}
        self.F = sp.lambdify(args, model.friction.subs(sub), "math")
        self.G = [sp.lambdify((*args, S["s"]), g.subs(sub), "math") for g in model.evolution]
        self.k, self.can_stick = p["k"], model.can_stick

    def v(self, s, q):
        def excess(v):
            return self.k * s - self.F(v, *q)

        if self.can_stick:
            if excess(0.0) <= 0.0:
                return 0.0
            hi = 1e-6
            while excess(hi) > 0.0:
                hi *= 2.0
            return brentq(excess, 0.0, hi, xtol=1e-300, rtol=1e-15)
        u = brentq(lambda u: excess(math.exp(u)), -300.0, 50.0, xtol=1e-15, rtol=1e-15)
        return math.exp(u)

    def slide(self, V):
        def f(t, y):
            v = self.v(y[0], y[1:])
            return [V - v, *(g(v, *y[1:], y[0]) for g in self.G)]
        return f

    def rest(self, V):
        return lambda t, y: [V, *(g(0.0, *y[1:], y[0]) for g in self.G)]

    def release(self, t, y):
        return self.k * y[0] - self.F(0.0, *y[1:])


def reference(model, p, y0, t_end, t_eval, segments=((0.0, None),), atol=None):
    """The reduced system from ``y0 = (s, q...)`` (stuck where the spring does not beat static friction), with
    stick and release events where the model can stick, each phase one ``solve_ivp`` call; returns the sample
    times and states ``(s, v, q...)`` at ``t_eval`` and the transitions ``[(t, kind, state)]``."""
    fb = ForceBalance(model, p)
    bounds = [*(t for t, _ in segments[1:]), t_end]
    out_t, out_y, events = [], [], []
    t, y, iseg = 0.0, np.array(y0, dtype=float), 0
    stuck = model.can_stick and fb.release(0.0, y) <= 0.0
    while t < t_end:
        V = segments[iseg][1] or p["V"]
        tb = bounds[iseg]
        def ev(t, y):
            return fb.release(t, y)
        ev.terminal, ev.direction = True, (1.0 if stuck else -1.0)
        fun = fb.rest(V) if stuck else fb.slide(V)
        sol = solve_ivp(fun, (t, tb), y, method="DOP853", rtol=REF_RTOL, atol=atol, dense_output=True,
                        events=ev if model.can_stick else None)
        te = t_eval[(t_eval >= t) & (t_eval <= sol.t[-1])]
        out_t.append(te)
        out_y.append(sol.sol(te).T if te.size else np.zeros((0, y.size)))
        t, y = float(sol.t[-1]), sol.y[:, -1]
        if model.can_stick and sol.t_events[0].size:
            events.append((t, "slip" if stuck else "stick", np.insert(y, 1, 0.0)))
            stuck = not stuck
        else:
            iseg += 1
    tt, yy = np.concatenate(out_t), np.concatenate(out_y)
    keep = np.unique(tt, return_index=True)[1]
    tt, yy = tt[keep], yy[keep]
    v = [fb.v(s[0], s[1:]) for s in yy]
    return tt, np.column_stack([yy[:, 0], v, yy[:, 1:]]), events


def _scale(model, p):
    return default_atol(model, p, steady_values(p)[0], 1.0)


def _engine(p, t_end, method, rtol, **kw):
    """A quasi-static run of ``p`` on the engine (``radau5`` is the engine's for the paper's model too)."""
    from granfric.simulation.engine_run import run_engine

    args = dict(y0=None, perturbation=1e-3, drive=Drive(), atol=None, grid=None, max_step=np.inf,
                max_steps=10_000_000, partial=False, on_range="raise", t_wall=0.0)
    args.update(kw)
    return run_engine(p, t_end, method=method, rtol=rtol, inertia=False, **args)


@pytest.fixture(scope="module")
def lzh_dry():
    model = load_model("lzh")
    p = model.values("dry")
    sc = _scale(model, p)
    t_eval = np.linspace(0.0, 6.0, 61)
    return model, p, sc, t_eval, reference(model, p, (0.0, 0.0), 6.0, t_eval, atol=REF_RTOL * sc[[0, 2]])


@pytest.mark.parametrize("rtol", [1e-7, 1e-10])
@pytest.mark.parametrize("method", ["dp8", "rodas4", "radau5"])
def test_lzh_sticks_and_releases_at_the_reference_times_and_states(lzh_dry, method, rtol):
    _model, p, sc, t_eval, (t_ref, y_ref, transitions) = lzh_dry
    run = _engine(p, 6.0, method, rtol, grid=t_eval)
    assert [e.kind for e in run.events] == [k for _, k, _ in transitions] and len(run.events) >= 6
    t = np.array([e.t for e in run.events])
    t_ev = np.array([t for t, _, _ in transitions])
    assert np.max(np.abs(t - t_ev) / t_ev) <= EVENT_TOLS * rtol
    y_ev = np.array([y for _, _, y in transitions])
    assert np.max(np.abs(np.array([e.y for e in run.events]) - y_ev) / sc) <= STATE_TOLS * rtol
    assert np.array_equal(run.t, t_ref)
    assert np.max(np.abs(run.y - y_ref) / (sc + np.abs(y_ref))) <= PHASE_TOLS * rtol
    assert run.stats["inertia"] is False and run.stats["method"] == method


def test_lzh_on_the_engine_matches_the_paper_kernels():
    """The paper's kernels integrate their own reduced 2-D system in (s, z) (v explicit from the force balance)."""
    p = granfric.preset("dry")
    rtol = 1e-10
    kernels = granfric.simulate(p, 20.0, inertia=False, rtol=rtol)
    engine = granfric.simulate(p, 20.0, inertia=False, method="radau5", rtol=rtol)
    assert kernels.stats["method"] != "radau5" and engine.stats["method"] == "radau5"
    assert [e.kind for e in engine.events] == [e.kind for e in kernels.events] and len(engine.events) >= 20
    t_k, t_e = (np.array([e.t for e in r.events]) for r in (kernels, engine))
    assert np.max(np.abs(t_e - t_k) / t_k) <= 2 * EVENT_TOLS * rtol


def test_a_slider_at_rest_that_beats_static_friction_slides_at_once_from_its_force_balance_velocity():
    model = load_model("lzh")
    p = model.values("dry")
    z = 0.25 * p["z_m"]
    F0 = p["F_d"] - p["beta"] * (z - p["z_m"]) / p["R"]
    F_v = -p["nu"] * (z - p["z_m"]) / p["R"]
    for excess, stuck in ((0.02 * F0, False), (-0.02 * F0, True)):
        s = (F0 + excess) / p["k"]
        run = _engine(p, 0.05, "dp8", 1e-10, y0=(s, 0.0, z))
        assert bool(run.stuck[0]) is stuck
        assert run.y[0, 1] == pytest.approx(0.0 if stuck else excess / F_v, rel=1e-14, abs=0.0)
    free = _engine(p, 0.05, "dp8", 1e-10, y0=(s, z))           # (s, z): v from the force balance as well
    assert np.array_equal(free.y, run.y)


def test_the_release_starts_from_v_zero_on_the_force_balance(lzh_dry):
    model, p, *_ = lzh_dry
    rtol = 1e-10
    run = _engine(p, 6.0, "radau5", rtol)
    fb = ForceBalance(model, p)
    slips = [e for e in run.events if e.kind == "slip"]
    assert len(slips) >= 3
    for e in slips:
        assert e.y[1] == 0.0 and abs(fb.release(e.t, np.delete(e.y, 1))) <= rtol * p["beta"]
        after = run.t > e.t
        assert run.y[after][0, 1] > 0.0 and not run.stuck[after][0]
    assert np.all(run.y[~run.stuck, 1] >= 0.0) and np.all(run.y[run.stuck, 1] == 0.0)


@pytest.mark.parametrize("segments", [((0.0, 1.1e-4), (3.0, 2e-5)), ((0.0, 5e-5), (3.0, 1.1e-4))])
def test_lzh_sticks_at_every_drive_velocity_of_a_velocity_step(segments):
    """The release function reads the drive's largest velocity: sticks and releases in the slower segment too."""
    model = load_model("lzh")
    p = model.values("dry")
    sc = _scale(model, p)
    rtol = 1e-9
    *_, transitions = reference(model, p, (0.0, 0.0), 12.0, np.array([12.0]), segments=segments,
                                atol=REF_RTOL * sc[[0, 2]])
    run = _engine(p, 12.0, "radau5", rtol, drive=Drive(segments=segments))
    assert [e.kind for e in run.events] == [k for _, k, _ in transitions] and len(run.events) >= 6
    t = np.array([e.t for e in run.events])
    t_ev = np.array([t for t, _, _ in transitions])
    assert np.max(np.abs(t - t_ev) / t_ev) <= EVENT_TOLS * rtol
    assert sum(e.kind == "stick" and e.t > 3.0 for e in run.events) >= 1


def test_a_held_quasistatic_slider_stays_at_rest():
    """lzh dry held from t = 3 s: v = 0 and s constant from then on, z relaxes."""
    p = load_model("lzh").values("dry", m=0.0)
    run = granfric.simulate(p, 6.0, y0="rest", rtol=1e-9, method="radau5", drive=Drive(hold_from=3.0), n_out=61)
    held = run.t > 3.0
    assert run.stats["inertia"] is False and run.events[-1].kind == "hold"
    assert np.all(run.column("v")[held] == 0.0) and np.ptp(run.column("s")[held]) == 0.0
    assert np.all(np.diff(run.column("z")[held]) < 0.0)


@pytest.mark.parametrize(("name", "tols"), [("rate-state-ageing", SAMPLE_TOLS), ("rate-state-two", SAMPLE_TOLS),
                                            ("rate-state-slip", PHASE_TOLS)])
@pytest.mark.parametrize("rtol", [1e-6, 1e-10])
def test_a_rate_state_velocity_step_follows_the_reference_to_the_new_steady_friction(name, tols, rtol):
    """1 -> 10 um/s at t = 20 s, k = 5000 N/m; 280 s later (28 times the longest state time D_i/V2) the spring
    holds the steady friction at V2, sigma (mu0 + (a - sum b) ln(V2/V0)) (theta_i = D_i/V2)."""
    model = load_model(name)
    p = model.values("lab", m=0.0, k=5000.0)
    y_ss = np.array(steady_values(p)[0], dtype=float)
    sc = _scale(model, p)
    segments = ((0.0, 1e-6), (20.0, 1e-5))
    t_eval = np.linspace(0.0, 300.0, 61)
    run = granfric.simulate(p, 300.0, y0=y_ss, rtol=rtol, drive=Drive(segments=segments), t_eval=t_eval)
    assert run.stats["inertia"] is False
    _, y_ref, _ = reference(model, p, np.delete(y_ss, 1), 300.0, t_eval, segments=segments,
                            atol=REF_RTOL * np.delete(sc, 1))
    assert np.max(np.abs(run.y - y_ref) / (sc + np.abs(y_ref))) <= tols * rtol
    b = sum(p[n] for n in p if n in ("b", "b1", "b2"))
    steady = p["sigma"] * (p["mu0"] + (p["a"] - b) * np.log(1e-5 / p["V0"]))
    assert p["k"] * run.column("s")[-1] == pytest.approx(steady, rel=max(1e3 * rtol, 1e-9))


def _ageing_reduced(p):
    """The quasi-static ageing law in (s, theta), v in closed form from k s = F(v, theta)."""
    sigma, a, b, Dc, V0, mu0, k, V = (p[n] for n in ("sigma", "a", "b", "Dc", "V0", "mu0", "k", "V"))

    def field(y):
        s, theta = y
        v = V0 * math.exp((k * s / sigma - mu0 - b * math.log(V0 * theta / Dc)) / a)
        return np.array([V - v, 1.0 - v * theta / Dc])
    return field


def _eigenvalues(field, y):
    """Eigenvalues of the Jacobian of ``field`` at ``y`` by central differences."""
    J = np.empty((y.size, y.size))
    for j in range(y.size):
        h = np.zeros(y.size)
        h[j] = 1e-6 * abs(y[j])
        J[:, j] = (field(y + h) - field(y - h)) / (2 * h[j])
    return np.linalg.eigvals(J)


@pytest.mark.parametrize("ratio", [0.9, 1.1])
def test_ageing_oscillation_grows_below_the_ruina_stiffness_at_the_quasistatic_eigenvalue(ratio):
    """Ruina (1983): k_c = sigma (b - a)/Dc; a perturbation of steady sliding grows for k < k_c and decays for
    k > k_c at the rate Re lambda of the 2x2 Jacobian, with the period 2 pi / Im lambda."""
    model = load_model("rate-state-ageing")
    p = model.values("lab", m=0.0)
    k_c = p["sigma"] * (p["b"] - p["a"]) / p["Dc"]
    y_c = np.array(steady_values(p.replace(k=k_c))[0], dtype=float)[[0, 2]]
    lam_c = _eigenvalues(_ageing_reduced(p.replace(k=k_c)), y_c)
    assert np.max(np.abs(lam_c.real)) <= 1e-6 * np.max(np.abs(lam_c.imag))
    p = p.replace(k=ratio * k_c)
    lam = _eigenvalues(_ageing_reduced(p), np.array(steady_values(p)[0], dtype=float)[[0, 2]])
    rate, omega = float(lam.real.max()), float(np.abs(lam.imag).max())
    assert (rate > 0) == (ratio < 1)
    run = granfric.simulate(p, 300.0, y0="steady", perturbation=1e-5, rtol=1e-10)
    ex = run.extrema
    peaks = (ex.var == 1) & (ex.kind == EXT_MAX)
    t_max, v_max = ex.t[peaks], ex.y[peaks, 1] - p["V"]
    assert t_max.size >= 3
    growth = np.diff(np.log(v_max)) / np.diff(t_max)
    assert np.max(np.abs(growth - rate)) <= 2e-3 * abs(rate)         # the perturbation's own nonlinearity: ~1e-3
    assert np.max(np.abs(np.diff(t_max) * omega / (2 * np.pi) - 1.0)) <= 1e-4


@pytest.mark.parametrize("ratio", [0.9, 1.1])
def test_the_auto_rule_sees_the_spectrum_of_the_quasistatic_system(ratio):
    """The reduced field's Jacobian has the eigenvalues of the 2x2 system and 0 (the force balance's direction),
    which the rule leaves out."""
    from granfric.simulation.engine_run import auto_choice

    p = load_model("rate-state-ageing").values("lab", m=0.0, k=ratio * 500.0)
    lam = _eigenvalues(_ageing_reduced(p), np.array(steady_values(p)[0], dtype=float)[[0, 2]])
    chosen, record = auto_choice(p.model, p, 1e-8, inertia=False)
    assert record["fixed_point_rate"] == pytest.approx(float(lam.real.max()), rel=1e-5)
    assert record["stiffness_ratio"] == pytest.approx(np.abs(lam).max() / np.abs(lam).min(), rel=1e-5)
    assert chosen == ("dp8" if ratio < 1 else "radau5")


def _balance_params():
    out = []
    for name, preset, k, t_end in (("lzh", "dry", 135.0, 50.0), ("rate-state-ageing", "lab", 550.0, 2000.0),
                                   ("rate-state-two", "lab", 450.0, 2000.0)):
        for method in ("dp8", "rodas4", "radau5"):
            for rtol in (1e-6, 1e-10):
                out.append(pytest.param(name, preset, k, t_end, method, rtol,
                                        id=f"{name}-{preset}-{k}-{t_end}-{method}-{rtol:g}"))
    return out


@pytest.mark.parametrize(("name", "preset", "k", "t_end", "method", "rtol"), _balance_params())
def test_the_force_balance_is_kept_while_sliding(name, preset, k, t_end, method, rtol):
    """v is kept on the force balance k s = F(v, q) while sliding (BALANCE_TOLS; lzh: 33 stick-slip cycles;
    ageing at 1.1 k_c: a decaying oscillation; two states at k = 450 N/m: a growing one, 10 % in v)."""
    model = load_model(name)
    p = model.values(preset, m=0.0, k=k)
    y0 = "rest" if model.can_stick else "steady"
    run = _engine(p, t_end, method, rtol, y0=y0, perturbation=1e-2)
    fb = ForceBalance(model, p)
    slide = ~run.stuck
    assert slide.sum() >= 50
    g = p["k"] * run.y[slide, 0] - np.array([fb.F(y[1], *y[2:]) for y in run.y[slide]])
    force = p["beta"] if name == "lzh" else p["sigma"] * p["mu0"]
    assert np.max(np.abs(g)) <= BALANCE_TOLS * rtol * force


def test_a_runaway_quasistatic_slip_is_named():
    """The ageing law at 0.9 k_c: the oscillation grows until v runs away (near t = 1804 s, at 2e5 m/s with dp8)."""
    p = load_model("rate-state-ageing").values("lab", m=0.0, k=450.0)
    with pytest.raises(granfric.IntegrationError, match=r"t = 18\d\d\.\d+ s: the quasi-static slip runs away"):
        granfric.simulate(p, 2000.0, y0="steady", perturbation=1e-3, rtol=1e-8, method="dp8")


def test_m_zero_is_the_quasistatic_run():
    model = load_model("rate-state-ageing")
    massless = granfric.simulate(model.values("lab", m=0.0), 100.0, y0="steady", rtol=1e-8)
    switched = granfric.simulate(model.values("lab"), 100.0, y0="steady", rtol=1e-8, inertia=False)
    inertial = granfric.simulate(model.values("lab"), 100.0, y0="steady", rtol=1e-8)
    assert massless.stats["inertia"] is False and inertial.stats["inertia"] is True
    assert np.array_equal(massless.y, switched.y) and not np.array_equal(massless.t, inertial.t)


def _weakening_direct_effect() -> Model:
    return Model(name="weakening", state=("phi",),
                 parameters=(Parameter("F0", "N", 1.0, 0.0, None, True), Parameter("c", "N s/m", 0.1, 0.0, None,
                                                                                   True)),
                 friction="F0 + phi - c*v", evolution=("v - phi",), presets={"x": {"m": 0.0, "k": 10.0, "V": 1.0}})


def test_refusals_name_the_cause():
    with pytest.raises(ParameterError, match=r"dF/dv = -0.1 N s/m .* needs dF/dv > 0"):
        granfric.simulate(_weakening_direct_effect().values("x"), 1.0)
    p = granfric.preset("dry")
    with pytest.raises(ParameterError, match=r"dF/dv = 0 N s/m at v = 0 m/s, z = 8e-06 m"):
        granfric.simulate(p, 1.0, inertia=False, method="radau5", y0=(0.0, 0.0, p["z_m"]))
    ageing = load_model("rate-state-ageing")
    with pytest.raises(ParameterError, match="stick=False"):
        granfric.simulate(ageing.values("lab", m=0.0), 1.0, stick=False)
    with pytest.raises(ParameterError, match="m > 0"):
        granfric.simulate(ageing.values("lab", m=0.0), 1.0, inertia=True)
