"""The engine's fixed-step RK4 stepper (``engine/rk4.py``) through the hybrid driver and the batch.

Independent answers: the engine's dp8 at rtol 1e-13 (for the order of convergence fitted from the error
against dt), and the paper's own RK4 kernels (``granfric.simulate`` with ``method="rk4"``) at the same dt.
"""
import numpy as np
import pytest

from granfric import preset, simulate
from granfric.analysis.hopf import steady_values
from granfric.model.catalog import load_model
from granfric.model.params import ParameterError
from granfric.simulation.codes import EV_SLIP, SLIDE, ST_OK, STUCK
from granfric.simulation.engine import driver
from granfric.simulation.engine.field_code import compiled_field

#: the f2 case of the paper (dry, V = 110 um/s, k = 135 N/m), from rest
V, K = 110e-6, 135.0
REF_RTOL = 1e-13


def _lzh():
    model = load_model("lzh")
    p = model.values("dry", V=V, k=K)
    cf = compiled_field(model)
    return cf, cf.pack(p), p


def _run(cf, par, y0, phase0, t_end, method, dt=None, rtol=REF_RTOL, atol=None):
    atol = np.full(3, 1e-12) if atol is None else atol
    return driver.run(cf, par, np.asarray(y0, dtype=float), phase0, t_end, method, rtol, atol, np.array([0.0]),
                      np.array([V]), np.inf, None, 50_000_000, 1e-9 * V, dt=dt)


def _order(dts, errs) -> float:
    return float(np.polyfit(np.log(dts), np.log(errs), 1)[0])


def test_a_smooth_sliding_run_converges_with_order_4():
    """Sliding from steady sliding with v * 1.05 for 2 ms (no stick; v reaches 0 after 4.5 ms): the state at
    the end against dp8 at rtol 1e-13, at steps within RK4's stability region of the inertial time scale."""
    cf, par, p = _lzh()
    y0 = np.array(steady_values(p)[0], dtype=float)
    y0[1] *= 1.05
    T, atol = 2e-3, 1e-13 * np.abs(y0)
    ref = _run(cf, par, y0, SLIDE, T, "dp8", atol=atol).y[-1]
    dts, errs = [], []
    for n in (20, 40, 80, 160):
        r = _run(cf, par, y0, SLIDE, T, "rk4", dt=T / n, atol=atol)
        # n steps of dt may fall an ulp short of T: then one more step of that ulp
        assert r.status == ST_OK and n <= r.n_steps <= n + 1 and r.n_rejected == 0
        assert r.t[-1] == T
        dts.append(T / n)
        errs.append(np.max(np.abs(r.y[-1] - ref) / np.abs(ref)))
    assert _order(dts, errs) == pytest.approx(4.0, abs=0.3)    # measured 4.13 (successive 4.23, 4.12, 4.06)
    assert errs[-1] < 1e-10


def test_the_slip_time_of_a_stick_slip_run_converges_with_order_4():
    """From rest: the located slip times (release of the stuck slider, after a stick on the RK4 sub-steps)
    against dp8 at rtol 1e-13; the located event has the order of the method, 4."""
    cf, par, _ = _lzh()
    T = 4.0
    ref = _run(cf, par, [0.0, 0.0, 0.0], STUCK, T, "dp8")
    t_ref = ref.ev_t[ref.ev_kind == EV_SLIP]
    assert t_ref.size >= 2
    dts, errs = [], []
    for dt in (2e-4, 1e-4, 5e-5):                  # 4e-4 is past the stability limit (a 9 % error)
        r = _run(cf, par, [0.0, 0.0, 0.0], STUCK, T, "rk4", dt=dt)
        t_slip = r.ev_t[r.ev_kind == EV_SLIP]
        assert t_slip.size == t_ref.size
        dts.append(dt)
        errs.append(abs(t_slip[1] - t_ref[1]) / t_ref[1])
    assert _order(dts, errs) == pytest.approx(4.0, abs=0.4)    # measured 3.9 (successive 4.0, 3.8)


def test_the_run_is_the_papers_rk4_run_to_the_accuracy_of_its_order():
    """The f2 scene's 20 s at dt = 1e-4 s through the engine and through the paper's RK4 kernel: the slip
    times agree within a few times the engine's own error against dp8 at rtol 1e-13."""
    cf, par, _ = _lzh()
    T, dt = 20.0, 1e-4
    eng = _run(cf, par, [0.0, 0.0, 0.0], STUCK, T, "rk4", dt=dt)
    ref = _run(cf, par, [0.0, 0.0, 0.0], STUCK, T, "dp8")
    paper = simulate(preset("dry", V=V, k=K), T, method="rk4", dt=dt)
    t_eng, t_ref = eng.ev_t[eng.ev_kind == EV_SLIP], ref.ev_t[ref.ev_kind == EV_SLIP]
    t_paper = np.array([t for t, kind in paper.transitions if kind == "slip"])
    assert t_eng.size == t_paper.size == t_ref.size
    own = np.max(np.abs(t_eng - t_ref) / t_ref)
    assert np.max(np.abs(t_eng - t_paper) / t_paper) <= 10.0 * max(own, 1e-12)


def test_a_batch_of_rk4_points_is_each_points_run():
    """Two points of run_batch with rk4 and their dt: the last state of each is that of driver.run."""
    cf, par, _ = _lzh()
    T = 2.0
    dts = np.array([2e-4, 1e-4])
    b = driver.run_batch(cf, np.tile(par, (2, 1)), np.zeros((2, 3)), STUCK, T, "rk4", 1e-10, 1e-12,
                         np.array([0.0]), V, dt=dts, vtol=1e-9 * V)
    for i, dt in enumerate(dts):
        r = _run(cf, par, [0.0, 0.0, 0.0], STUCK, T, "rk4", dt=float(dt))
        assert b.status[i] == ST_OK and b.n_steps[i] == r.n_steps
        np.testing.assert_array_equal(b.y_last[i], r.y[-1])


def test_rk4_needs_dt_and_the_adaptive_methods_refuse_it():
    cf, par, _ = _lzh()
    with pytest.raises(ParameterError, match="fixed step"):
        _run(cf, par, [0.0, 0.0, 0.0], STUCK, 1.0, "rk4")
    with pytest.raises(ParameterError, match="controls its step"):
        _run(cf, par, [0.0, 0.0, 0.0], STUCK, 1.0, "dp8", dt=1e-4)


@pytest.mark.parametrize("name, h", [("lzh", 1e-5), ("lzh-coupled", 1e-5), ("rate-state-two", 1e-7)])
def test_a_model_s_own_rk4_steps_are_rk4_kernel_s_to_the_bit(name, h):
    """The generated RK4 steps of a model (``rk4_slide_ptr``, ``rk4_rest_ptr``: the fields written in, the
    driver's steppers for ``rk4``) against ``rk4_kernel`` on the model's field functions, 40 steps from the
    steady state of its first preset with v * 1.05: the same states, field values and counts, bit for bit."""
    from granfric.simulation.engine.rk4 import rk4_step
    from granfric.simulation.engine.signatures import N_COUNTS, ArrayStepper

    model = load_model(name)
    cf = compiled_field(model)
    p = model.values(next(iter(model.presets)))
    par, V0 = cf.pack(p), p["V"]
    for own, field in ((ArrayStepper(cf.rk4_slide_ptr), cf.slide), (ArrayStepper(cf.rk4_rest_ptr), cf.rest)):
        runs = []
        for step in (own, rk4_step):
            y = np.array(steady_values(p)[0], dtype=float)
            y[1] *= 1.05
            f = np.empty(cf.n)
            field(y, par, V0, f)
            work, counts, out = np.zeros((16, 3 * cf.n)), np.zeros(N_COUNTS, dtype=np.int64), []
            for _ in range(40):
                y1, f1 = np.empty(cf.n), np.empty(cf.n)
                assert step(field, cf.slide_jac, y, f, par, V0, h, 1e-8, np.ones(cf.n), y1, f1, work, counts) == 0.0
                out.append(np.concatenate([y1, f1]))
                y, f = y1, f1
            runs.append((np.array(out), counts))
        assert np.array_equal(runs[0][0], runs[1][0], equal_nan=True)
        assert np.array_equal(runs[0][1], runs[1][1])
        if field is cf.slide:
            assert np.all(np.isfinite(runs[0][0])) and not np.array_equal(runs[0][0][0], runs[0][0][-1])
