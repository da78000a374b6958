"""``simulate_batch`` of any model and in every mode against the engine's single run of each point.

Each point of a batch is the run :func:`~granfric.simulation.engine_run.run_engine` makes (the route of
:func:`granfric.simulate` on the engine) with the same method, start and mode; the single run is stored and
read by :func:`granfric.summarize` (its own window measurements), so the regimes, slip counts and extremes
come from an independent reduction of the same trajectory.
"""
from __future__ import annotations

import math

import numpy as np
import pytest
from _models import MEMORY

from granfric import Drive, ParameterError, preset, simulate_batch, summarize
from granfric.model.catalog import load_model, model_from_toml
from granfric.simulation.batch import BatchFallbackWarning
from granfric.simulation.engine_run import run_engine
from granfric.simulation.state import fixed_point_state

DRY = preset("dry")


def _engine(p, t_end, **kw):
    """The engine's single run of ``p`` (every step a sample)."""
    args = dict(y0=None, perturbation=0.0, drive=Drive(), method="rk4", rtol=1e-8, atol=None, grid=None,
                max_step=math.inf, max_steps=10_000_000, partial=False, on_range="raise", t_wall=0.0)
    args.update(kw)
    return run_engine(p, t_end, **args)


def _agree(b, i, r, rel=1e-9):
    s = summarize(r)
    assert b.regime[i] == s.regime, (i, b.reason[i], s.reason)
    assert b.n_slips[i] == s.n_slips, i
    for key in ("spring_force_max", "spring_force_min"):
        assert b[key][i] == pytest.approx(getattr(s, key), rel=rel), (i, key)
    if s.period is not None and np.isfinite(s.period):
        assert b.period[i] == pytest.approx(s.period, rel=1e-6), i


def _window_states(r, t_from):
    """The states of ``r`` after ``t_from``: its samples and its located extrema."""
    keep = r.t >= t_from
    ext = r.extrema.within(t_from, r.t[-1])
    return np.concatenate([r.y[keep], ext[:, :r.y.shape[1]]])


@pytest.mark.parametrize("method", ["rk4", "dp8"])
def test_a_model_file_batch_is_its_single_runs(method):
    """A model with two state variables (a velocity memory on lzh), in stick-slip and in steady sliding: the
    slips and the extremes of the stored single run."""
    model = model_from_toml(MEMORY)
    base = model.values("dry")
    k, t_end = np.array([60.0, 3000.0]), 6.0
    b = simulate_batch(base, t_end, k=k, method=method)
    assert list(b.regime) == ["stick-slip", "steady"]
    for i, kk in enumerate(k):
        p = base.replace(k=float(kk))
        r = _engine(p, t_end, method=method, dt=b.dt[i] if method == "rk4" else None)
        assert b.n_slips[i] == sum(1 for e in r.events if e.kind == "slip" and e.t >= 0.5 * t_end)
        ys = _window_states(r, 0.5 * t_end)
        assert b.spring_force_max[i] == pytest.approx(kk * ys[:, 0].max(), rel=1e-12)
        assert b.z_min[i] <= ys[:, 2].min() and b.z_max[i] >= ys[:, 2].max()
        assert b.z_max[i] - b.z_min[i] <= (1 + 1e-9) * np.ptp(ys[:, 2]) + 1e-15 * p["z_m"]


def test_the_paper_model_without_events_is_its_single_runs():
    k = np.array([1500.0, 3000.0])
    b = simulate_batch(DRY, 4.0, k=k, start="fixed_point", dz=-1e-7, method="dp8", stick=False)
    for i, kk in enumerate(k):
        p = DRY.replace(k=float(kk))
        r = _engine(p, 4.0, y0=fixed_point_state(p, -1e-7), method="dp8", on_range="warn", stick=False)
        _agree(b, i, r)
    assert np.all(np.isnan(b.dt))


def test_a_point_rk4_cannot_follow_is_run_again_by_dp8_and_says_so():
    """Quasi-static wet at V = 1e-5 m/s, k = 10 N/m from rest: a slip passes within 1.4e-9 m of z_m, where the
    force balance is singular; RK4 at its default step chatters there.  The point is the single dp8 run."""
    wet, k = preset("wet"), np.array([10.0, 1000.0])
    with pytest.warns(BatchFallbackWarning, match=r"1 of 2 points failed with RK4 .* run again by dp8"):
        b = simulate_batch(wet, 600.0, V=1e-5, k=k, inertia=False)
    alone = simulate_batch(wet, 600.0, V=1e-5, k=k, inertia=False, fallback=None)
    assert list(b.method) == ["dp8", "rk4"] and np.isnan(b.dt[0]) and b.dt[1] > 0
    assert b.reason[0].startswith(f"RK4 at dt = {alone.dt[0]:.3g} s stopped (chattering); run again by dp8 at rtol "
                                  "1e-08: the slider is at rest in the late half")
    r = _engine(wet.replace(V=1e-5, k=10.0), 600.0, method="dp8", inertia=False)
    _agree(b, 0, r)
    assert b.regime[0] == "stick-slip"
    assert list(alone.regime) == ["failed", b.regime[1]] and alone.status[0] == "chattering"
    with pytest.raises(ParameterError, match=r"fallback = 'rk4'; one of dp8, rodas4, radau5 or None"):
        simulate_batch(wet, 600.0, V=1e-5, k=k, inertia=False, fallback="rk4")


def test_an_unknown_override_names_the_model_and_its_parameters():
    base = load_model("rate-state-ageing").values("lab")
    with pytest.raises(ParameterError, match=r"unknown parameter 'nu' of model 'rate-state-ageing'; valid "
                                             r"parameters: .*Dc"):
        simulate_batch(base, 1.0, nu=[1.0])
    with pytest.raises(ParameterError, match="stick=False without inertia"):
        simulate_batch(model_from_toml(MEMORY).values("dry"), 1.0, k=[100.0], stick=False, m=[0.0])
