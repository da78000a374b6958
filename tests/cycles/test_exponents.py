"""Lyapunov exponents of model files (:func:`granfric.cycles.exponents.lyapunov_exponents`), each against an
independent route:

- a stable focus of rate-state-ageing: the real parts of the Jacobian's eigenvalues at steady sliding (numpy);
- a smooth stable cycle of rate-state-ageing: ``log|mu_i|/T`` of :func:`find_cycle`'s multipliers, 0 along
  the flow, and the orbit's mean divergence (quadrature of the trace of the Jacobian) for the sum;
- the ``lzh`` file's stick-slip cycle from rest: the paper's own kernels' multipliers (:func:`find_cycle`,
  variational equations with saltation matrices), 0 along the flow and ``-inf`` for the stick;
- refusals, and ``granfric lyapunov``.
"""
import json
import math

import numpy as np
import pytest

from granfric import find_cycle, preset
from granfric.analysis.hopf import jacobian_at, steady_values
from granfric.cli import main
from granfric.cycles.exponents import initial_frame, lyapunov_exponents
from granfric.model.catalog import load_model
from granfric.model.errors import GranfricError
from granfric.simulation.engine.field_code import compiled_field
from granfric.simulation.engine_run import default_atol
from granfric.simulation.integrate import simulate


def _plane_condition(vec: np.ndarray, scale: np.ndarray) -> float:
    """Condition of the real basis (Re v, Im v) of a complex eigenvector's plane, in scaled coordinates."""
    w = vec / scale
    B = np.column_stack([w.real, w.imag])
    return float(np.linalg.cond(B))


def test_stable_focus_exponents_are_the_real_parts_of_the_jacobian_eigenvalues():
    model = load_model("rate-state-ageing")
    p = model.values("lab")                               # k = 1000 N/m, twice k* = 500 N/m
    y_ss = steady_values(p)[0]
    lam, vec = np.linalg.eig(jacobian_at(p, True))
    slow = np.argsort(-lam.real)[:2]                      # the focus; the third rate, -1e6 1/s, is out of reach
    t_run = 1000.0
    res = lyapunov_exponents(model, p, t_settle=1.0, t_total=1.0 + t_run, tau=2.0, y0=y_ss, n=2)
    # |log|Phi q| - Re(lam) t| <= log cond(B) in the focus plane; the late-half mean of two such ends, and the
    # second exponent the exact area rate minus the first: 4 log cond(B) / t
    tol = 4 * math.log(_plane_condition(vec[:, slow[0]], default_atol(model, p, y_ss, 1.0))) / t_run
    assert np.all(np.abs(res.exponents - lam.real[slow]) <= tol)          # measured 1.4e-3 of tol 2.8e-3
    assert np.all(np.abs(res.exponents - lam.real[slow]) <= 3 * res.errors)
    assert res.exponents.sum() == pytest.approx(2 * lam.real[slow[0]], rel=1e-6)
    assert res.resolved.all() and not res.singular and res.classify() == "steady"
    assert res.running.shape == (500, 2) and res.t[-1] == pytest.approx(t_run)


def test_a_stretch_below_the_runs_resolution_is_flagged_not_reported_as_an_exponent():
    model = load_model("rate-state-ageing")
    p = model.values("lab")
    res = lyapunov_exponents(model, p, t_settle=1.0, t_total=65.0, tau=2.0, y0=steady_values(p)[0])
    assert res.resolved.tolist() == [True, True, False]   # exp(-1e6 * 2 s) is far below rtol
    assert np.all(np.isfinite(res.exponents)) and np.all(np.isfinite(res.running))


def _mean_divergence(model, p, orbit) -> float:
    """(1/T) * integral of trace J along one period (Simpson on 4001 samples of a plain run)."""
    from scipy.integrate import simpson

    run = simulate(p, orbit.period, y0=orbit.y0, rtol=1e-11, n_out=4001)
    cf, par = compiled_field(model), compiled_field(model).pack(p)
    J = np.empty((cf.n, cf.n))
    tr = []
    for y in run.y:
        cf.slide_jac(np.ascontiguousarray(y), par, float(p["V"]), J)
        tr.append(np.trace(J))
    return float(simpson(tr, x=run.t)) / orbit.period


def test_smooth_cycle_exponents_are_the_floquet_exponents():
    model = load_model("rate-state-ageing")
    p = model.values("lab", V=3e-3, k=900.0)               # supercritical side, k* = 950 N/m: a smooth cycle
    orbit = find_cycle(p, settle=1.0)
    T, mu = orbit.period, orbit.multipliers
    assert orbit.kind == "smooth" and orbit.stable
    # whole periods: the stretch along the flow telescopes over the late half
    res = lyapunov_exponents(model, p, t_settle=10 * T, t_total=210 * T, tau=T / 4, y0=orbit.y0)
    ref = np.log(np.abs(mu[0])) / T                        # -3.563 1/s
    assert abs(res.exponents[0]) <= res.errors[0] and abs(res.exponents[0]) < 1e-4       # measured 5.0e-6
    assert abs(res.exponents[1] - ref) <= res.errors[1]
    assert res.exponents[1] == pytest.approx(ref, rel=1e-5)                              # measured 1.5e-6
    # the fast multiplier (4e-10) is below the differenced map's accuracy: the sum of the exponents is the
    # orbit's mean divergence (Liouville)
    div = _mean_divergence(model, p, orbit)
    assert res.exponents.sum() == pytest.approx(div, rel=1e-6)                      # measured 8e-10
    assert res.resolved.all() and not res.singular and res.classify() == "periodic"


@pytest.fixture(scope="module")
def lzh_cycle():
    model = load_model("lzh")
    cycle = find_cycle(preset("dry"))                      # the paper's kernels: monodromy with saltation
    return model, model.values("dry"), cycle


def test_stick_slip_cycle_from_rest_has_a_zero_exponent_a_floquet_one_and_minus_infinity(lzh_cycle):
    model, p, cycle = lzh_cycle
    T = cycle.period
    res = lyapunov_exponents(model, p, t_settle=20.0, t_total=20.0 + 40 * T, tau=T / 8, y0=[0.0, 0.0, 0.0])
    ref = math.log(abs(cycle.multipliers[0])) / T          # -7.706 1/s; the other multiplier is the stick's 0
    assert abs(res.exponents[0]) <= res.errors[0] and abs(res.exponents[0]) < 1e-6       # measured 4e-10
    assert abs(res.exponents[1] - ref) <= res.errors[1]
    assert res.exponents[1] == pytest.approx(ref, rel=1e-6)                              # measured 2.2e-8
    assert res.exponents[2] == -np.inf and res.errors[2] == 0.0 and res.singular
    assert res.collapse < 1e-12                            # the stick's exact 0, computed (measured 9.5e-17)
    assert np.all(res.running[:, 2] == -np.inf) and not np.any(np.isnan(res.running))
    assert res.resolved.all() and res.classify() == "periodic"
    # find_cycle's return map says the same, to its accuracy
    orbit = find_cycle(p, settle=20.0)
    assert res.exponents[1] == pytest.approx(math.log(abs(orbit.multipliers[0])) / orbit.period, rel=1e-3)


def test_stick_slip_exponents_at_any_tau_agree_within_their_errors(lzh_cycle):
    model, p, cycle = lzh_cycle
    res = lyapunov_exponents(model, p, t_settle=20.0, t_total=60.0, tau=0.1, y0=[0.0, 0.0, 0.0])
    ref = np.array([0.0, math.log(abs(cycle.multipliers[0])) / cycle.period])
    assert np.all(np.abs(res.exponents[:2] - ref) <= res.errors[:2])                  # measured 0.02, 0.09
    assert res.exponents[2] == -np.inf


def test_initial_frame_is_orthonormal_and_not_a_coordinate_frame():
    Q = initial_frame(3)
    assert np.allclose(Q.T @ Q, np.eye(3), atol=1e-15)
    assert np.all(np.abs(Q) > 1e-3)


@pytest.mark.parametrize(("kwargs", "needle"), [
    (dict(t_settle=1.0, t_total=2.0, tau=0.0), "tau = 0.0 s: need 0 < tau <= (t_total - t_settle)/32"),
    (dict(t_settle=1.0, t_total=2.0, tau=0.5), "tau = 0.5 s: need 0 < tau <="),
    (dict(t_settle=1.0, t_total=1.0, tau=0.01), "t_total = 1.0 s: need finite t_total > t_settle = 1 s"),
    (dict(t_settle=0.0, t_total=1.0, tau=0.01), "t_settle = 0.0 s: need a finite time > 0"),
    (dict(t_settle=1.0, t_total=math.inf, tau=0.01), "t_total = inf s"),
    (dict(t_settle=1.0, t_total=2.0, tau=0.01, n=4), "n = 4: the number of exponents must be an integer in [1, 3]"),
    (dict(t_settle=1.0, t_total=2.0, tau=0.01, n=0), "in [1, 3]"),
    (dict(t_settle=1.0, t_total=2.0, tau=0.01, method="euler"), "method = 'euler'"),
])
def test_refusals_are_one_line_granfric_errors_naming_the_argument(kwargs, needle):
    model = load_model("lzh")
    with pytest.raises(GranfricError) as info:
        lyapunov_exponents(model, model.values("dry"), **kwargs)
    msg = str(info.value)
    assert needle in msg and "\n" not in msg and isinstance(info.value, ValueError)


def test_cli_lyapunov_prints_the_spectrum_json_and_plot(tmp_path, capsys):
    plot = tmp_path / "run.png"
    args = ["lyapunov", "dry", "--model", "lzh", "--t-settle", "20", "--t-total", "40", "--tau", "0.1"]
    assert main([*args, "--json", "--plot", str(plot)]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["classification"] == "periodic" and out["exponents"][2] is None and out["minus_infinity"] == [2]
    assert out["units"]["exponents"] == "1/s" and len(out["errors"]) == 3
    assert plot.stat().st_size > 1000
    assert main(args) == 0
    text = capsys.readouterr().out
    assert "Lyapunov exponents" in text and "-inf" in text and "periodic" in text and "zero if" in text
    assert main(["lyapunov", "dry", "--model", "lzh", "--tau", "-1"]) == 2
    assert "tau" in capsys.readouterr().err
