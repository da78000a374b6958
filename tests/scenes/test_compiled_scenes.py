"""Every built-in scene with the compiled adaptive methods against an independent integrator.

The time-series scenes run with ``method="auto"`` (``dp8``, ``rodas4`` or ``radau5``)
and with the scipy method of the same kind (``dop853`` for ``dp8``, ``radau``
for ``rodas4`` and ``radau5``), both at the scene's rtol: the same regimes, the same number of
slips, and the summaries within :data:`GLOBAL_RTOLS` rtol.  That bound is the
global error of error-per-step control over the scenes' runs (up to some
thousand slow time scales, near a Hopf point in f6, where errors are neither
damped nor amplified); measured differences are up to 1.6e-9 at rtol 1e-8.
The velocity maximum of a run that settles is the round-off of its decayed
oscillation and is not compared.  The fig:f7 sweep runs 5 s per point (its
400 s make the scipy reference take minutes); the inertial phase-diagram
scene f12 runs with the adaptive batch kernel against the RK4 batch kernel on
an 8 x 8 grid over its ranges.
"""
from __future__ import annotations

import functools

import numpy as np
import pytest

from granfric import fixed_point_state, preset, simulate
from granfric.scenes.builtin import builtin_scenes
from granfric.scenes.run import run_scene
from granfric.simulation.codes import ST_SOLVER_FAILED

#: summaries agree within this many rtol (module docstring)
GLOBAL_RTOLS = 1e3
#: scipy method of the same kind as each compiled one
REFERENCE = {"dp8": "dop853", "rodas4": "radau", "radau5": "radau"}
PHASE_SCENES = ("f11", "f12")
#: scene overrides that keep the scipy reference short
SHORTER = {"f7": {"run.t_end": 5.0}}
#: the compiled method of a scene that "auto" sends to the RK4 batch kernel (a sweep)
METHOD = {"f7": "dp8"}
#: scenes whose scipy reference takes seconds (stiff, or long): the slow tier
SLOW_SCENES = ("f3", "f7", "f8")
TIME_SERIES = [pytest.param(name, marks=pytest.mark.slow) if name in SLOW_SCENES else name
               for name, *_ in builtin_scenes() if name not in PHASE_SCENES]


@functools.cache
def _rk4_phase(name):
    """The scene's phase diagram on the coarse grid by the RK4 batch kernel (shared by both methods' tests)."""
    return run_scene(name, COARSE, method="rk4", progress=False).phase


def _close(a, b, rtol):
    return a is not None and b is not None and abs(a - b) <= GLOBAL_RTOLS * rtol * abs(b)


@pytest.mark.parametrize("name", TIME_SERIES)
def test_scene_agrees_with_the_scipy_method(name):
    overrides = SHORTER.get(name)
    a = run_scene(name, overrides, method=METHOD.get(name, "auto"), progress=False)
    assert a.method in REFERENCE, a.method
    b = run_scene(name, overrides, method=REFERENCE[a.method], progress=False)
    assert len(a.runs) == len(b.runs) > 0
    for ra, rb in zip(a.runs, b.runs):
        rtol = ra.stats["rtol"]
        sa, sb = ra.summary, rb.summary
        assert sa.regime == sb.regime, ra.label
        assert sa.n_slips == sb.n_slips, ra.label
        keys = ["spring_force_max", "spring_force_min"]
        if sb.regime in ("stick-slip", "oscillating"):
            keys += ["period", "v_max"]
        for key in keys:
            va, vb = getattr(sa, key), getattr(sb, key)
            if vb is None or not np.isfinite(vb):
                continue
            assert _close(va, vb, rtol), (ra.label, key, va, vb)


#: a coarser grid over the scene's ranges keeps the three diagrams short
COARSE = {"phase.n_v": 8, "phase.n_k": 8}


@pytest.mark.slow  # two phase diagrams of f12 (RK4 batch and adaptive batch)
@pytest.mark.parametrize("method", ["dp8", "rodas4"])
def test_phase_scene_with_the_adaptive_batch_agrees_with_rk4(method):
    # f12: dry_fit with inertia; (the quasi-static f11 is not compared: see the test below)
    a = run_scene("f12", COARSE, method=method, progress=False)
    b = _rk4_phase("f12")
    assert a.phase.method.startswith(method) and a.phase.regime.shape == b.regime.shape
    differ = int(np.sum(a.phase.regime != b.regime))
    assert differ == 0, (method, differ, a.phase.regime.size)


def test_the_quasistatic_model_is_singular_where_z_reaches_z_m():
    # f11's corner k = 1 N/m, V = 1e-8 m/s, from the scene's perturbed fixed point: the force balance
    # k s = F(z, v) has dF/dv = nu (z_m - z)/R -> 0 as z -> z_m, and v_qs diverges in finite time.  Every
    # adaptive method stops there, at the same time (the compiled ones and scipy's DOP853); the
    # fixed-step RK4 of the f11 diagram steps over it (a known defect of that diagram's corner)
    p = preset("wet").replace(k=1.0, V=1e-8)
    y0 = fixed_point_state(p.replace(m=0.0), -0.002e-6)
    runs = [simulate(p, 14000.0, method=m, inertia=False, y0=y0, partial=True, rtol=1e-8)
            for m in ("dp8", "rodas4", "dop853")]
    ends = np.array([r.t[-1] for r in runs])
    assert all(r.status_code == ST_SOLVER_FAILED for r in runs)
    assert np.ptp(ends) <= 1e-6 * ends.mean()
    assert all(1.0 - r.z[-1] / p.z_m < 1e-9 for r in runs)
