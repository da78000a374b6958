"""The batch kernel measures, the one rule decides: ``simulate_batch`` regimes are ``decide`` on the window.

The window measurements are recomputed here independently, from a stored rk4
trajectory of the same point and step on the engine (the single run of
:func:`~granfric.simulation.engine_run.run_engine`, which the batch's points
are; every step and the located extrema):
at rest in the late half from the transitions and the stuck flags, the v
amplitudes of both halves from the samples, the extrema and the states at the
window's start and middle (cubic Hermite through the neighbouring samples,
rates from the lambdified field).
"""
import math

import numpy as np
import pytest

from granfric import Drive, preset, simulate_batch
from granfric.analysis.numeric import k_star
from granfric.model.equations import numeric_rhs
from granfric.simulation.batch import default_rk4_step
from granfric.simulation.engine_run import run_engine
from granfric.simulation.regime import Window, decide, fixed_point_rate, noise_floor
from granfric.simulation.state import fixed_point_state

DRY = preset("dry")
K_STAR = float(k_star(DRY))
TRANSIENT = 0.5
#: (label, k / k*, V / V_dry, start, dz, t_end): stick-slip, steady, oscillating, undecided
POINTS = [
    ("stick-slip", 0.5, 1.0, "rest", 0.0, 6.0),
    ("steady", 2.0, 1.0, "fixed_point", -1e-7, 4.0),
    ("oscillating", 0.9, 450.0, "fixed_point", -1e-7, 1.5),
    ("undecided", 0.9, 1.0, "fixed_point", -1e-12, 4.0),
]


def _engine(p, t_end, y0, dt):
    """The rk4 run of ``p`` from ``y0`` with the step ``dt`` on the engine, every step a sample."""
    return run_engine(p, t_end, y0=y0, perturbation=0.0, drive=Drive(), method="rk4", rtol=1e-8, atol=None,
                      grid=None, max_step=math.inf, max_steps=10_000_000, partial=False, on_range="raise",
                      t_wall=0.0, dt=dt)


def _edge_v(r, f, tx):
    """v at tx on the Hermite interpolant through the samples around it (0 while stuck)."""
    i = int(np.searchsorted(r.t, tx)) - 1
    if r.stuck[i]:
        return 0.0
    y0 = np.array([r.s[i], r.v[i], r.z[i]])
    y1 = np.array([r.s[i + 1], r.v[i + 1], r.z[i + 1]])
    h = r.t[i + 1] - r.t[i]
    th = (tx - r.t[i]) / h
    f0, f1 = f(y0)[1], f(y1)[1]
    d = y1[1] - y0[1]
    return y0[1] + th * (h * f0 + th * (3 * d - h * (2 * f0 + f1) + th * (h * (f0 + f1) - 2 * d)))


def _v_range(r, f, a, b):
    """max v - min v on [a, b]: samples, located extrema and boundary states, the ends."""
    vals = [r.v[(r.t >= a) & (r.t <= b)], r.extrema.within(a, b)[:, 1], [_edge_v(r, f, a), _edge_v(r, f, b)]]
    v = np.concatenate([np.asarray(x, dtype=float) for x in vals])
    return float(v.max() - v.min())


def _rest_late(r, t_mid):
    """At rest in [t_mid, t_end], or a stick or slip in it."""
    if any(t >= t_mid and k in ("stick", "slip") for t, k in r.transitions):
        return True
    return bool(np.any(r.stuck[r.t >= t_mid]))


def _window(p, r, t_end):
    """The window measurements of a stored rk4 run, computed here."""
    f = numeric_rhs(p, inertia=True)
    t_tr = TRANSIENT * t_end
    t_mid = 0.5 * (t_tr + t_end)
    rest = _rest_late(r, t_mid)
    return Window(rest_late=rest, amp_early=_v_range(r, f, t_tr, t_mid), amp_late=_v_range(r, f, t_mid, t_end),
                  V=p.V, floor=noise_floor("rk4", None), sigma=None if rest else fixed_point_rate(p, inertia=True),
                  half=0.5 * (t_end - t_tr))


@pytest.mark.parametrize(("label", "kk", "VV", "start", "dz", "t_end"), POINTS, ids=[pt[0] for pt in POINTS])
def test_batch_regime_is_decide_on_the_window_of_the_stored_trajectory(label, kk, VV, start, dz, t_end):
    p = DRY.replace(k=kk * K_STAR, V=VV * DRY.V)
    dt = default_rk4_step(p, t_end, inertia=True)
    b = simulate_batch(DRY, t_end, k=np.array([p.k]), V=np.array([p.V]), start=start, dz=dz, dt=dt,
                       transient=TRANSIENT)
    y0 = np.zeros(3) if start == "rest" else fixed_point_state(p, dz)
    r = _engine(p, t_end, y0, dt)
    w = _window(p, r, t_end)
    verdict = decide(w)
    assert verdict.regime == label
    assert b.regime[0] == verdict.regime and b.reason[0] == verdict.reason
    assert bool(b.rest_late[0]) == w.rest_late
    assert b.amp_early[0] == pytest.approx(w.amp_early, rel=1e-9, abs=1e-15 * p.V)
    assert b.amp_late[0] == pytest.approx(w.amp_late, rel=1e-9, abs=1e-15 * p.V)
    # the window's extremes count the located extrema too
    t_tr = TRANSIENT * t_end
    assert b.v_max[0] == pytest.approx(max(r.v[r.t >= t_tr].max(), r.extrema.within(t_tr, t_end)[:, 1].max()),
                                       rel=1e-12)


def test_a_growing_oscillation_below_k_star_is_not_steady():
    """k = 0.9 k*, from the fixed point at dz = -1e-12: the v amplitude grows from ~4e-6 V to ~9e-5 V in 4 s."""
    b = simulate_batch(DRY, 4.0, k=np.array([0.9 * K_STAR]), start="fixed_point", dz=-1e-12)
    assert b.regime[0] != "steady"
    assert b.amp_late[0] > 2 * b.amp_early[0]
    assert 1e-6 * DRY.V < b.amp_early[0] < b.amp_late[0] < 1e-3 * DRY.V
