"""Every built-in scene with the compiled adaptive methods against an independent integrator.

The time-series scenes run with ``method="auto"`` (now ``dp8`` or ``rodas4``)
and with the scipy method of the same kind (``dop853`` for ``dp8``, ``radau``
for ``rodas4``), both at the scene's rtol: the same regimes, the same number of
slips, and the summaries within :data:`GLOBAL_RTOLS` rtol.  That bound is the
global error of error-per-step control over the scenes' runs (up to some
thousand slow time scales, near a Hopf point in f6, where errors are neither
damped nor amplified); measured differences are up to 1.6e-9 at rtol 1e-8.
The velocity maximum of a run that settles is the round-off of its decayed
oscillation and is not compared.  The fig:f7 sweep runs 5 s per point (its
400 s make the scipy reference take minutes); the two phase-diagram scenes
run with the adaptive batch kernel against the RK4 batch kernel.
"""
from __future__ import annotations

import functools

import numpy as np
import pytest

from granfric.scenes.builtin import builtin_scenes
from granfric.scenes.run import run_scene

#: summaries agree within this many rtol (module docstring)
GLOBAL_RTOLS = 1e3
#: scipy method of the same kind as each compiled one
REFERENCE = {"dp8": "dop853", "rodas4": "radau"}
PHASE_SCENES = ("f11", "f12")
#: scene overrides that keep the scipy reference short
SHORTER = {"f7": {"run.t_end": 5.0}}
#: the compiled method of a scene that "auto" sends to the RK4 batch kernel (a sweep)
METHOD = {"f7": "dp8"}
TIME_SERIES = [name for name, *_ in builtin_scenes() if name not in PHASE_SCENES]


@functools.cache
def _rk4_phase(name):
    """The scene's phase diagram by the RK4 batch kernel (shared by both methods' tests)."""
    return run_scene(name, method="rk4", progress=False).phase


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
        assert sa["regime"] == sb["regime"], ra.label
        assert sa["n_slips"] == sb["n_slips"], ra.label
        keys = ["spring_force_max", "spring_force_min"]
        if sb["regime"] in ("stick-slip", "oscillating"):
            keys += ["period", "v_max"]
        for key in keys:
            if sb[key] is None or not np.isfinite(sb[key]):
                continue
            assert _close(sa[key], sb[key], rtol), (ra.label, key, sa[key], sb[key])


#: the quasi-static wet diagram: known disagreements (module docstring of the test below)
F11_KNOWN = ("quasi-static f11: the noise of v_qs(s, z) from the tolerance on s and z exceeds the regime "
             "rule's floor at V <= 1e-7 m/s (settled points read as a sustained oscillation), and at k <= 2 N/m "
             "the reduced model's v_qs blows up in finite time (z -> z_m, dF/dv -> 0), where every adaptive "
             "method stops (scipy's DOP853 too) and the fixed-step RK4 steps over it")


@pytest.mark.parametrize("name", [pytest.param("f11", marks=pytest.mark.xfail(reason=F11_KNOWN, strict=True)),
                                  "f12"])
@pytest.mark.parametrize("method", ["dp8", "rodas4"])
def test_phase_scene_with_the_adaptive_batch_agrees_with_rk4(name, method):
    a = run_scene(name, method=method, progress=False)
    b = _rk4_phase(name)
    assert a.phase.method.startswith(method)
    differ = int(np.sum(a.phase.regime != b.regime))
    assert differ == 0, (name, method, differ, a.phase.regime.size)
