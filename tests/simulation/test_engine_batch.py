"""The engine's batch over parameter points against one run of the hybrid driver per point.

Each point of :func:`granfric.simulation.engine.driver.run_batch` is the run
:func:`~granfric.simulation.engine.driver.run` makes with its arguments: the
steps and the time reached must be the same, and the summary row must be what
numpy reads from that run's samples and events (the reference reduction here).
"""
from __future__ import annotations

import numpy as np
import pytest

from granfric.analysis.hopf import steady_values
from granfric.model.catalog import load_model
from granfric.model.params import ParameterError
from granfric.simulation.codes import EV_SLIP, EV_STICK, SLIDE, ST_MAXSTEPS, ST_OK, STUCK, VTOL_REL
from granfric.simulation.engine import batch as B
from granfric.simulation.engine import driver
from granfric.simulation.engine.field_code import compiled_field
from granfric.simulation.engine.hybrid import EV_EXTREMUM, EV_SECTION, X_V_MAX, X_V_MIN
from granfric.simulation.engine_run import default_atol

RTOL = 1e-8
#: (model, preset, overrides per point, duration per method): rate-state-ageing across k* (steady,
#: oscillating, v reaching 0; stiff: dp8 takes about 1.5e5 steps per second of it), lzh in stick-slip and
#: steady sliding
CASES = {
    "rate-state-ageing": ("lab", [{"k": 200.0}, {"k": 450.0}, {"k": 2000.0}, {"k": 450.0, "V": 3e-6}],
                          {"dp8": 0.05, "radau5": 150.0}),
    "lzh": ("dry", [{}, {"k": 60.0}, {"k": 2000.0, "V": 1e-3}], {"dp8": 0.5, "radau5": 0.5}),
}


def _points(name, preset, overrides):
    model = load_model(name)
    cf = compiled_field(model)
    rows = []
    for ov in overrides:
        p = model.values(preset, **ov)
        y_ss, _route = steady_values(p)
        y0 = np.array(y_ss, dtype=float)
        y0[0] *= 1.001
        rows.append((cf.pack(p), y0, default_atol(model, p, y_ss, RTOL), float(p["V"])))
    pars, y0s, atol, V = (np.array([r[i] for r in rows]) for i in range(4))
    return cf, pars, y0s, atol, V


def _single(cf, par, y0, atol, V, t_end, method, max_steps=10_000_000):
    return driver.run(cf, par, y0, SLIDE, t_end, method, RTOL, atol, np.array([0.0]), np.array([V]), np.inf, None,
                      max_steps, VTOL_REL * V)


def _reference_row(r, t_from, t_mid):
    """The summary columns read by numpy from the samples and events of one run (a window without samples: the
    min +inf and the max -inf, where the batch's accumulator starts)."""
    v, s, t = r.y[:, 1], r.y[:, 0], r.t
    early, late, after = (t >= t_from) & (t <= t_mid), t >= t_mid, t >= t_from
    ext = (r.ev_kind == EV_EXTREMUM) & (r.ev_t >= t_from)
    slips = r.ev_t[(r.ev_kind == EV_SLIP) & (r.ev_t >= t_from)]
    vmax_ext = r.ev_t[ext & (r.ev_residual == X_V_MAX)]
    marks = slips if slips.size >= 2 else vmax_ext
    return {
        B.S_VMIN_E: v[early].min(initial=np.inf), B.S_VMAX_E: v[early].max(initial=-np.inf), B.S_N_E: early.sum(),
        B.S_VMIN_L: v[late].min(initial=np.inf), B.S_VMAX_L: v[late].max(initial=-np.inf), B.S_N_L: late.sum(),
        B.S_VMAX: max(v[after].max(initial=-np.inf), r.ev_y[ext & (r.ev_residual >= X_V_MIN), 1].max(initial=-np.inf)),
        B.S_SMIN: min(s[after].min(initial=np.inf), r.ev_y[ext & (r.ev_residual < X_V_MIN), 0].min(initial=np.inf)),
        B.S_N_STICK: np.sum((r.ev_kind == EV_STICK) & (r.ev_t >= t_from)), B.S_N_SLIP: slips.size,
        B.S_REST_LATE: float(np.any(r.ev_t[r.ev_kind < 3] >= t_mid) or np.any(r.phase[late] == STUCK)),
        B.S_PERIOD: np.mean(np.diff(marks)) if marks.size >= 2 else np.nan,
        B.S_T_LAST: t[-1], B.S_N_SAMPLES: t.size,
    }


@pytest.mark.parametrize("method", ["dp8", "radau5"])
@pytest.mark.parametrize("name", list(CASES))
def test_each_batch_point_is_the_single_run(name, method):
    preset, overrides, durations = CASES[name]
    t_end = durations[method]
    cf, pars, y0s, atol, V = _points(name, preset, overrides)
    t_from, t_mid = 0.5 * t_end, 0.75 * t_end
    br = driver.run_batch(cf, pars, y0s, SLIDE, t_end, method, RTOL, atol, [0.0], V, t_from=t_from, t_mid=t_mid,
                          vtol=VTOL_REL * V)
    for i in range(len(overrides)):
        r = _single(cf, pars[i], y0s[i], atol[i], V[i], t_end, method)
        assert br.status[i] == r.status
        assert (br.n_steps[i], br.n_rejected[i], br.n_field[i]) == (r.n_steps, r.n_rejected, r.n_field)
        assert br.t_last[i] == r.t_last
        np.testing.assert_array_equal(br.y_last[i], r.y[-1])
        if r.status != ST_OK:
            continue
        for col, expected in _reference_row(r, t_from, t_mid).items():
            np.testing.assert_allclose(br.summary[i, col], expected, rtol=1e-12, atol=0.0, err_msg=f"column {col}")


def test_a_failing_point_reports_its_status_and_spares_the_others():
    preset, overrides, _t_end = CASES["rate-state-ageing"]
    cf, pars, y0s, atol, V = _points("rate-state-ageing", preset, overrides)
    t_ends = np.array([50.0, 1e6, 50.0, 50.0])         # the second runs out of its step budget
    br = driver.run_batch(cf, pars, y0s, SLIDE, t_ends, "radau5", RTOL, atol, [0.0], V, t_from=25.0, t_mid=40.0,
                          vtol=VTOL_REL * V, max_steps=2000)
    assert br.status[1] == ST_MAXSTEPS and br.n_steps[1] == 2000 and br.t_last[1] < 1e6
    for i in (0, 2, 3):
        r = _single(cf, pars[i], y0s[i], atol[i], V[i], t_ends[i], "radau5", max_steps=2000)
        assert br.status[i] == r.status == ST_OK and br.n_steps[i] == r.n_steps
        assert br.summary[i, B.S_VMAX_L] == r.y[r.t >= 40.0, 1].max()


@pytest.mark.parametrize(("change", "names"), [
    ({"y0s": np.zeros((2, 5))}, "y0s"),
    ({"method": "rk45"}, "method"),
    ({"t_ends": -1.0}, "t_end"),
    ({"t_mid": 60.0}, "t_mid"),
    ({"atol": 0.0}, "atol"),
    ({"seg_V": np.ones(3)}, "seg_V"),
])
def test_bad_input_is_refused_with_one_line(change, names):
    cf, pars, y0s, atol, V = _points("rate-state-ageing", "lab", [{}, {"k": 450.0}])
    args = {"pars": pars, "y0s": y0s, "t_ends": 50.0, "method": "dp8", "atol": atol, "seg_V": V, "t_mid": 30.0}
    args.update(change)
    with pytest.raises(ParameterError) as exc:
        driver.run_batch(cf, args["pars"], args["y0s"], SLIDE, args["t_ends"], args["method"], RTOL, args["atol"],
                         [0.0], args["seg_V"], t_from=25.0, t_mid=args["t_mid"])
    assert names in str(exc.value) and "\n" not in str(exc.value)


@pytest.mark.parametrize("method", ["radau5", "auto"])
def test_each_phase_diagram_point_is_the_single_run(method):
    """A phase diagram of a model file names each point as the single run from the same start, over the same
    duration, is named by the one regime rule (:func:`~granfric.simulation.summary.summarize`; a stop
    where v reached 0 in both)."""
    from granfric.scenes.phase import CANNOT_STICK, phase_diagram
    from granfric.simulation.batch import fixed_point_start
    from granfric.simulation.engine_run import CannotStickError
    from granfric.simulation.integrate import simulate
    from granfric.simulation.summary import summarize
    model = load_model("rate-state-ageing")
    p = model.values("lab")
    V, k = [1e-7, 2e-6, 1e-5], [150.0, 400.0, 2000.0]
    pd = phase_diagram(p, V, k, method=method, progress=False)
    assert pd.method.startswith("radau5") and len(set(pd.regime.ravel())) >= 2
    from granfric.scenes.phase_plan import default_dz, perturbed_dz
    for i, j in np.ndindex(len(k), len(V)):
        q = p.replace(V=V[j], k=k[i])
        y0 = fixed_point_start(q, perturbed_dz(q, default_dz(q)))
        try:
            run = simulate(q, float(pd.t_end[i, j]), y0=y0, method="radau5", rtol=1e-8)
        except CannotStickError:
            assert pd.regime[0, i, j] == CANNOT_STICK, pd.reason[0, i, j]
            continue
        assert pd.regime[0, i, j] == summarize(run).regime, (k[i], V[j], pd.reason[0, i, j])


def test_phase_diagram_takes_the_values_of_a_model():
    from granfric.scenes.phase import phase_diagram
    with pytest.raises(ParameterError, match="values of a model"):
        phase_diagram({"k": 1.0}, [1e-6], [400.0], progress=False)


def test_each_rk4_batch_point_is_the_single_run():
    """rk4 points of lzh (the model's loops at rest and sliding, ``rest_run_ptr`` and ``slide_run_ptr``, take
    their plain steps): the same steps, field evaluations, last state as the single run; the summary as numpy
    reads it from that run, the upward crossings of a section at V counted from its samples."""
    preset, overrides, _durations = CASES["lzh"]
    cf, pars, y0s, atol, V = _points("lzh", preset, overrides)
    t_end, dt = 6.0, 1e-4
    t_from, t_mid = 0.5 * t_end, 0.75 * t_end
    br, bs = (driver.run_batch(cf, pars, y0s, SLIDE, t_end, "rk4", RTOL, atol, [0.0], V, t_from=t_from, t_mid=t_mid,
                               vtol=VTOL_REL * V, dt=dt, section=section) for section in (None, (V, t_from)))
    n_ups = 0
    for i in range(len(overrides)):
        r = driver.run(cf, pars[i], y0s[i], SLIDE, t_end, "rk4", RTOL, atol[i], np.array([0.0]), np.array([V[i]]),
                       np.inf, None, 10_000_000, VTOL_REL * V[i], dt=dt)
        assert br.status[i] == r.status == ST_OK
        assert (br.n_steps[i], br.n_field[i], br.t_last[i]) == (r.n_steps, r.n_field, r.t_last)
        np.testing.assert_array_equal(br.y_last[i], r.y[-1])
        for col, expected in _reference_row(r, t_from, t_mid).items():
            np.testing.assert_allclose(br.summary[i, col], expected, rtol=1e-12, atol=0.0, err_msg=f"column {col}")
        v, late = r.y[:, 1], r.t[1:] > t_from
        ups = np.sum(late & (v[:-1] < V[i]) & (v[1:] >= V[i]) & (r.phase[1:] == SLIDE))
        assert bs.summary[i, B.S_N_SECTION] == ups
        n_ups += ups
    assert n_ups >= 3


def _continuous_row(r, edges, sec_t, t_from, t_mid):
    """The columns of the continuous solution read by numpy from one run: its samples, the states at its located
    extrema and at the window's bounds (``edges``, the run's samples on the grid ``[t_from, t_mid]``), its slips
    and sticks, and the section crossings ``sec_t``."""
    ext = (r.ev_kind == EV_EXTREMUM) & (r.ev_t >= t_from)
    t = np.concatenate([r.t, r.ev_t[ext], edges.t])
    y = np.concatenate([r.y, r.ev_y[ext], edges.y])
    early, late, after = (t >= t_from) & (t <= t_mid), t >= t_mid, t >= t_from
    slips = r.ev_t[(r.ev_kind == EV_SLIP) & (r.ev_t >= t_from)]
    sticks = r.ev_t[(r.ev_kind == EV_STICK) & (r.ev_t >= t_from)]
    marks = slips if slips.size >= 2 else sticks
    vmax = r.ev_t[ext & (r.ev_residual == X_V_MAX)]
    return {
        B.S_XVMIN_E: y[early, 1].min(), B.S_XVMAX_E: y[early, 1].max(), B.S_XVMIN_L: y[late, 1].min(),
        B.S_XVMAX_L: y[late, 1].max(), B.S_XSMIN: y[after, 0].min(), B.S_XSMAX: y[after, 0].max(),
        B.S_QMIN: y[after, 2].min(), B.S_QMAX: y[after, 2].max(),
        B.S_PERIOD_SLIP: np.mean(np.diff(marks)) if marks.size >= 2 else np.nan,
        B.S_PERIOD_SEC: np.mean(np.diff(sec_t)) if sec_t.size >= 2 else np.nan,
        B.S_PERIOD_VMAX: np.mean(np.diff(vmax)) if vmax.size >= 2 else np.nan,
    }


@pytest.mark.parametrize("method", ["rk4", "dp8", "rodas4"])
@pytest.mark.parametrize(("t_end", "t_from", "t_mid"), [(3.0, 1.50003, 2.250007), (6.0, 3.00003, 4.500007)])
def test_the_continuous_columns_are_those_of_the_single_run(method, t_end, t_from, t_mid):
    """lzh in stick-slip, steady sliding and an oscillation, the window's bounds inside steps (in the shorter
    window the state at its start sets the ranges of s and z): the v range of each half, the ranges of s and z
    over the samples, the located extrema and the states at the bounds (a sample of a grid there), the periods
    of the slips, of the section crossings and of the maxima of v, as numpy reads them from the single run (the
    same steps, field evaluations and time reached)."""
    cf, pars, y0s, atol, V = _points("lzh", "dry", [{}, {"k": 2000.0, "V": 1e-3}, {"k": 300.0, "V": 0.05}])
    dt = 1.3e-4 if method == "rk4" else None
    br = driver.run_batch(cf, pars, y0s, SLIDE, t_end, method, RTOL, atol, [0.0], V, t_from=t_from, t_mid=t_mid,
                          vtol=VTOL_REL * V, dt=dt, section=(V, t_from))
    for i in range(V.size):
        args = (cf, pars[i], y0s[i], SLIDE, t_end, method, RTOL, atol[i], np.array([0.0]), np.array([V[i]]), np.inf)
        r = driver.run(*args, None, 10_000_000, VTOL_REL * V[i], section=(V[i], 1 << 40, t_from), dt=dt)
        edges = driver.run(*args, np.array([t_from, t_mid]), 10_000_000, VTOL_REL * V[i], dt=dt)
        assert br.status[i] == r.status == ST_OK
        assert (br.n_steps[i], br.n_field[i], br.t_last[i]) == (r.n_steps, r.n_field, r.t_last)
        sec_t = r.ev_t[r.ev_kind == EV_SECTION]
        for col, expected in _continuous_row(r, edges, sec_t, t_from, t_mid).items():
            np.testing.assert_allclose(br.summary[i, col], expected, rtol=1e-13, atol=0.0, err_msg=f"column {col}")


def test_points_whose_events_fill_the_buffer_run_again_and_give_the_same_rows(monkeypatch):
    cf, pars, y0s, atol, V = _points("lzh", "dry", [{}, {"k": 300.0, "V": 0.05}])
    args = (cf, pars, y0s, SLIDE, 3.0, "dp8", RTOL, atol, [0.0], V)
    want = driver.run_batch(*args, t_from=1.5, t_mid=2.25, vtol=VTOL_REL * V)
    monkeypatch.setattr(driver, "BATCH_EVENT_BUFFER", 4)
    got = driver.run_batch(*args, t_from=1.5, t_mid=2.25, vtol=VTOL_REL * V)
    np.testing.assert_array_equal(got.summary, want.summary)
    assert np.array_equal(got.n_steps, want.n_steps) and np.all(got.status == ST_OK)
