"""The method contract and the pieces around it: method table, batch summaries, tolerances in stats,
the implicit methods' Jacobian at the drive velocity, the RK4 step rule, status messages.

Independent routes: closed forms of the paper (first release from rest k V t = F_0, Sec. II; the
fixed point, Eq. 8), finite-difference Jacobians of the compiled and of the lambdified field, the roots of
the RK4 stability polynomial, and spies that record what the drivers actually pass on."""
import dataclasses
import re

import numpy as np
import pytest
from _fresh import loaded_after

import granfric.simulation.sliding as sliding
import granfric.simulation.stiffness as stiff
from granfric import Drive, ParameterError, fixed_point_state, preset, simulate, simulate_batch, summarize
from granfric.model.equations import numeric_jacobian, numeric_rhs
from granfric.simulation.batch import default_rk4_step
from granfric.simulation.codes import EVENT_NAMES, SLIDE, ST_MAXSTEPS, ST_OK, STUCK
from granfric.simulation.contract import HybridMethod, RunSpec, Trajectory
from granfric.simulation.engine_run import run_engine
from granfric.simulation.methods import METHODS, implementation
from granfric.simulation.runstate import RunState
from granfric.simulation.scipy_driver import model_problem

DRY = preset("dry")                      # fig:f2 caption
F4 = DRY.replace(V=500e-6, k=5000.0)     # fig:f4 caption: steady sliding
CONCRETE = [n for n, e in METHODS.items() if e.concrete]


def _method_problem(name, p, t_end, *, t_eval=None, drive=None, inertia=True):
    """The Problem of method ``name`` from rest, on the model's compiled functions
    (:func:`~granfric.simulation.scipy_driver.model_problem`)."""
    return model_problem(p, t_end, y0=None, perturbation=0.0, drive=Drive() if drive is None else drive, stick=True,
                         t_eval=None if t_eval is None else np.asarray(t_eval, float), max_steps=10**7, rtol=1e-8,
                         inertia=inertia)


def _check_contract(tr, problem):
    assert isinstance(tr, Trajectory)
    n = tr.t.size
    assert tr.y.shape == (n, 3) and tr.stuck.shape == (n,) and tr.stuck.dtype == bool
    assert tr.t[0] == 0.0 and np.all(np.diff(tr.t) >= 0)
    assert np.all(tr.y[tr.stuck, 1] == 0.0) and np.all(tr.y[~tr.stuck, 1] >= 0.0)
    assert np.all(np.isfinite(tr.y))
    assert {"n_steps", "n_rhs_evals", "n_rejected"} <= set(tr.stats)
    times = [e.t for e in tr.transitions]
    assert times == sorted(times)
    assert {e.kind for e in tr.transitions} <= set(EVENT_NAMES.values())
    if problem.t_eval is not None and tr.status == ST_OK:
        assert np.array_equal(tr.t, problem.t_eval)
    elif tr.status == ST_OK:
        assert tr.t[-1] == problem.t_end


# ---------------------------------------------------------------- the method contract
def test_every_registered_method_is_a_hybrid_method_under_its_name():
    assert CONCRETE == ["rk45", "dop853", "radau", "bdf"]
    for name in CONCRETE:
        impl = implementation(name)
        assert isinstance(impl, HybridMethod) and impl.name == name
        assert METHODS[name].load() is impl


@pytest.mark.parametrize("name", CONCRETE)
def test_every_method_satisfies_the_contract(name):
    # from rest, z stays 0 while stuck, so the first release is at k V t = F_0 = F_d + beta z_m / R (Sec. II)
    t1 = (DRY.F_d + DRY.beta * DRY.z_m / DRY.R) / (DRY.k * DRY.V)
    pr = _method_problem(name, DRY, 3.0)
    assert pr.phase0 == STUCK
    tr = implementation(name).run(pr, RunSpec())
    _check_contract(tr, pr)
    assert tr.status == ST_OK and tr.message == "success"
    assert tr.transitions[0].kind == "slip" and tr.transitions[0].t == pytest.approx(t1, rel=1e-12)
    kinds = [e.kind for e in tr.transitions]
    assert all(a != b for a, b in zip(kinds, kinds[1:])) and "stick" in kinds
    # requested output times, the quasi-static system and a held phase
    te = np.linspace(0.0, 3.0, 31)
    pr = _method_problem(name, DRY, 3.0, t_eval=te, drive=Drive(hold_from=2.0))
    tr = implementation(name).run(pr, RunSpec())
    _check_contract(tr, pr)
    assert tr.transitions[-1].kind == "hold" and tr.transitions[-1].t == 2.0 and tr.stuck[te > 2.0].all()
    pr = _method_problem(name, DRY, 3.0, inertia=False)
    _check_contract(implementation(name).run(pr, RunSpec()), pr)


@pytest.mark.parametrize("name", CONCRETE)
def test_every_method_stops_at_max_steps_with_the_status_sentence(name):
    r = simulate(DRY, 3.0, method=name, max_steps=40, partial=True)
    assert r.status_code == ST_MAXSTEPS
    assert re.fullmatch(r"max_steps = 40 reached at t = [0-9.e+-]+ s \(partial result\)", r.status), r.status
    t_stop = float(r.status.split("at t = ")[1].split(" s")[0])
    assert 0.0 < t_stop < 3.0 and r.stats["n_steps"] == 40


def test_unknown_method_gives_one_line_listing_the_valid_ones():
    want = "unknown method 'euler'; valid methods: auto, rk4, dp8, rodas4, radau5, rk45, dop853, radau, bdf"
    for call in (lambda: simulate(DRY, 1.0, method="euler"), lambda: implementation("euler")):
        with pytest.raises(ParameterError) as ei:
            call()
        assert str(ei.value) == want
    with pytest.raises(ParameterError, match="rule, not an implementation"):
        METHODS["auto"].load()


def test_method_table_loads_no_integrator():
    code = ("from granfric.simulation.methods import METHODS, METHOD_INFO\n"
            "assert 'rk4' in METHODS and ', '.join(METHODS).startswith('auto, rk4')\n"
            "assert set(METHOD_INFO) == set(METHODS)\n")
    loaded, _ = loaded_after(code, heavy=("scipy", "numba", "sympy"))
    assert loaded == []


# ---------------------------------------------------------------- batch summaries
def test_batch_summary_items_equal_attributes_and_keep_the_dict_keys():
    ks, Vs = np.array([135.0, 5000.0]), np.array([110e-6, 500e-6])
    b = simulate_batch(DRY, 6.0, k=ks, V=Vs)
    assert list(b.keys()) == ["regime", "reason", "period", "spring_force_min", "spring_force_max", "v_max",
                              "n_slips", "stick_fraction", "z_min", "z_max", "amp_early", "amp_late", "rest_late",
                              "status", "n_steps", "dt", "method", "k", "V", "t_end"]
    for key in b:
        if key in ("k", "V"):
            assert np.array_equal(b[key], {"k": ks, "V": Vs}[key])
        else:
            assert b[key] is getattr(b, key)
    assert "regime" in b and "inputs" not in b and len(b) == 20 and dict(b.items())["t_end"].tolist() == [6.0, 6.0]
    with pytest.raises(KeyError):
        b["nope"]
    # independent route: the same point through the engine's single run + summarize
    s = summarize(run_engine(DRY.replace(k=135.0, V=110e-6), 6.0, y0=None, perturbation=0.0, drive=Drive(),
                             method="rk4", rtol=1e-8, atol=None, grid=None, max_step=np.inf, max_steps=10_000_000,
                             partial=False, on_range="raise", t_wall=0.0, dt=b.dt[0]))
    assert b.regime[0] == s.regime == "stick-slip"
    assert b["spring_force_max"][0] == pytest.approx(s.spring_force_max, rel=1e-9)


def test_batch_rejects_an_empty_grid():
    with pytest.raises(ParameterError, match="at least one point"):
        simulate_batch(DRY, 1.0, k=np.array([]))


# ---------------------------------------------------------------- tolerances in stats
def test_rtol_and_atol_are_recorded_in_stats():
    r = simulate(DRY, 1.0, method="dop853", rtol=1e-7)
    # default scales (s, v, z): for s the larger of steady sliding's stretch and the stretch F_0/k that starts
    # the slider from rest, compacted (Eq. 2 at v = 0, z = 0: F_0 = F_d + beta z_m/R), V, the width z_m of z's
    # range; steady sliding from Eq. (3) at dz/dt = 0, z_c = V eta z_m / (R + V eta), and Eq. (2),
    # k s_c = F_d + (beta + nu V)(z_m - z_c)/R
    z_c = DRY.V * DRY.eta * DRY.z_m / (DRY.R + DRY.V * DRY.eta)
    s_c = (DRY.F_d + (DRY.beta + DRY.nu * DRY.V) * (DRY.z_m - z_c) / DRY.R) / DRY.k
    s_0 = (DRY.F_d + DRY.beta * DRY.z_m / DRY.R) / DRY.k
    assert s_0 > s_c                                   # the dry preset: the release stretch sets the scale
    assert r.stats["rtol"] == 1e-7
    assert np.allclose(r.stats["atol"], 1e-7 * np.array([max(s_c, s_0), DRY.V, DRY.z_m]), rtol=1e-13, atol=0)
    fast = DRY.replace(V=1e-2)                         # steady sliding's stretch is 3 times smaller there
    z_c = fast.V * fast.eta * fast.z_m / (fast.R + fast.V * fast.eta)
    s_c = (fast.F_d + (fast.beta + fast.nu * fast.V) * (fast.z_m - z_c) / fast.R) / fast.k
    assert simulate(fast, 0.01, method="dop853", rtol=1e-7).stats["atol"][0] == pytest.approx(1e-7 * s_0, rel=1e-13)
    assert s_c < s_0 / 2
    r = simulate(DRY, 1.0, method="radau", rtol=1e-6, atol=1e-13)
    assert r.stats["rtol"] == 1e-6 and r.stats["atol"] == (1e-13, 1e-13, 1e-13)
    assert simulate(DRY, 1.0).stats["rtol"] == 1e-8          # auto -> dop853


def test_the_regime_rule_reads_the_recorded_rtol():
    # the noise floor for adaptive results is 1e3 rtol from stats (1e-12 when absent): a late velocity
    # ripple of 1e-6 V around a stable fixed point is noise at rtol = 1e-5, an oscillation without rtol
    p = preset("dry", k=3000.0, V=1e-4)                       # k > k*: stable fixed point
    r = simulate(p, 2.0, method="dop853", rtol=1e-5, n_out=401, y0=fixed_point_state(p))
    ripple = np.where(r.t >= 1.5, 1e-6 * p.V * np.sin(2 * np.pi * 40 * r.t), 0.0)
    y = r.y.copy()
    y[:, 1] = p.V + ripple
    synth = dataclasses.replace(r, y=y, extrema=None)
    assert summarize(synth).regime == "steady"
    no_rtol = dataclasses.replace(synth, stats={k: v for k, v in r.stats.items() if k != "rtol"})
    assert summarize(no_rtol).regime != "steady"


def test_rk4_stability_limit_is_the_real_root_of_the_stability_polynomial():
    L = stiff.RK4_STABILITY_LIMIT
    assert pytest.approx(2.785293563405282, rel=1e-13) == L     # Hairer & Wanner II, Sec. IV.2
    R = stiff.rk4_amplification
    assert abs(R(-L)) == pytest.approx(1.0, abs=1e-13)
    assert abs(R(-L * (1 + 1e-6))) > 1.0 > abs(R(-L * (1 - 1e-6)))


# ---------------------------------------------------------------- the Jacobian at the drive velocity
def test_implicit_jacobian_is_evaluated_at_the_current_drive_velocity(monkeypatch):
    """The Jacobian scipy's Radau gets (the model's compiled one) is taken at the drive velocity of the segment,
    and equals the symbolic model's there."""
    V1, V2, t_step = 500e-6, 800e-6, 0.5
    seen = []
    real_jac = sliding.SlidingField.jac

    def jac(self, t, y):
        J = real_jac(self, t, y)
        seen.append((t, self.V))
        assert np.allclose(J, numeric_jacobian(F4.replace(V=self.V), np.asarray(y), True), rtol=1e-12, atol=0.0)
        return J

    monkeypatch.setattr(sliding.SlidingField, "jac", jac)
    drive = Drive(segments=((0.0, V1), (t_step, V2)))
    p = F4.replace(V=V1)
    r = simulate(p, 1.0, drive=drive, method="radau", y0=fixed_point_state(p))
    assert r.status == "success" and not r.transitions
    assert any(t < t_step for t, _ in seen) and any(t > t_step for t, _ in seen)
    for t, V in seen:
        if t != t_step:
            assert (V1 if t < t_step else V2) == V, (t, V)


def test_sliding_field_jacobian_equals_the_model_jacobian_at_that_velocity():
    V2 = 800e-6
    p = F4.replace(V=500e-6)
    y = fixed_point_state(F4.replace(V=V2), -1e-7)
    for inertia in (True, False):
        pr = model_problem(p, 1.0, y0=y, perturbation=0.0, drive=Drive(), stick=True, t_eval=None, max_steps=10,
                           rtol=1e-8, inertia=inertia)
        x = pr.y0
        fld = sliding.SlidingField(pr, V2, RunState(t=0.0, y=x.copy(), phase=SLIDE))
        got = fld.jac(0.0, x)
        if inertia:
            assert np.allclose(got, numeric_jacobian(p.replace(V=V2), x, True), rtol=1e-12, atol=0.0)
        # independent: central differences of the compiled field at V2 (the quasi-static reduction's, in (s, v, z))
        fd = np.empty((x.size, x.size))
        for j in range(x.size):
            h = 1e-6 * max(abs(x[j]), 1e-12)
            e = np.zeros(x.size)
            e[j] = h
            fd[:, j] = (fld.fun(0.0, x + e) - fld.fun(0.0, x - e)) / (2 * h)
        assert np.allclose(got, fd, rtol=1e-6, atol=1e-9 * np.abs(got).max())


# ---------------------------------------------------------------- the RK4 step rule
def _fd_jacobian(f, y, scale=None):
    """Central differences of the field ``f`` at ``y`` (steps ``1e-6`` of ``|y|``, or of ``scale`` where given)."""
    J = np.empty((y.size, y.size))
    for j in range(y.size):
        h = 1e-6 * (max(abs(y[j]), 1e-12) if scale is None else scale[j])
        e = np.zeros(y.size)
        e[j] = h
        J[:, j] = (f(y + e) - f(y - e)) / (2 * h)
    return J


def test_rk4_step_rule_reads_the_sliding_jacobian_at_the_fixed_point_and_the_compacted_state():
    """The default RK4 step is 0.5/max|lambda| and a step beyond 2.7853/|lambda| (Hairer & Wanner II, Sec. IV.2)
    of the fastest decaying real mode is refused, lambda the eigenvalues of central differences of the lambdified
    field (Eqs. 1-3) at the fixed point of Eq. 8 in closed form and at the compacted state (z = 0, v = V,
    k s = F_0)."""
    p = DRY
    zc = p.V * p.eta * p.z_m / (p.R + p.V * p.eta)          # -z/eta - V (z - z_m)/R = 0
    Fc = p.F_d - (p.beta + p.nu * p.V) * (zc - p.z_m) / p.R    # Eq. 2 at (z_c, V)
    F0 = p.F_d + p.beta * p.z_m / p.R
    f = numeric_rhs(p, inertia=True)
    lam = np.concatenate([np.linalg.eigvals(_fd_jacobian(f, y))
                          for y in (np.array([Fc / p.k, p.V, zc]), np.array([F0 / p.k, p.V, 0.0]))])
    fast = np.abs(lam).max()
    assert default_rk4_step(p, 1.0) == pytest.approx(0.5 / fast, rel=1e-6)
    # the fastest mode of these parameters is real and decaying: its step bound is the real-axis limit
    lam_fast = lam[np.argmax(np.abs(lam))]
    assert lam_fast.imag == 0.0 and lam_fast.real < 0.0
    bound = 2.785293563405282 / fast
    y0 = np.array([Fc / p.k, p.V, zc])
    assert simulate(p, 20 * bound, y0=y0, method="rk4", dt=0.99 * bound).complete
    with pytest.raises(ParameterError, match="outside the RK4 stability region"):
        simulate(p, 20 * bound, y0=y0, method="rk4", dt=1.01 * bound)


@pytest.mark.parametrize("name", ["dry", "wet"])
def test_quasistatic_rk4_step_rule_reads_the_reduced_field_at_the_fixed_point_and_the_compacted_state(name):
    """Without inertia the default RK4 step is 0.5/max|lambda| (or t_end/1000), lambda the eigenvalues of central
    differences of the paper's 2-D quasi-static field in (s, z) (Eqs. 2-3 with m = 0, v from the force balance) at
    the fixed point of Eq. 8 in closed form and at the compacted layer about to slip (z = 0, k s = F_0, v = 0)."""
    p = preset(name)
    zc = p.V * p.eta * p.z_m / (p.R + p.V * p.eta)
    Fc = p.F_d - (p.beta + p.nu * p.V) * (zc - p.z_m) / p.R
    F0 = p.F_d + p.beta * p.z_m / p.R
    f = numeric_rhs(p.replace(m=0.0), inertia=False)
    scale = np.array([F0 / p.k, p.z_m])
    lam = np.concatenate([np.linalg.eigvals(_fd_jacobian(f, y, scale)) for y in (np.array([Fc / p.k, zc]),
                                                                                  np.array([F0 / p.k, 0.0]))])
    T = 1e6 / np.abs(lam).max()                      # t_end / 1000 is not the shorter bound
    assert default_rk4_step(p, T, inertia=False) == pytest.approx(0.5 / np.abs(lam).max(), rel=1e-6)
