"""Every adaptive method against the tolerance asked of it: the global error over rtol, measured.

The reference of each case is scipy's DOP853 at rtol 1e-13 on the model's compiled functions, with
granfric's scipy events (its own error at that tolerance is below 1e-12 of the scales here: it agrees
with the paper's compiled DOP853 kernels at rtol 1e-13 to 1.8e-15 t_end on the f2 event times and
8e-11 of the scales on the grazing state; the f2 event times of every other method converge on it as
rtol falls, see the ratios below).  Errors are scaled by the tolerance asked for, so a bound is a
number of tolerances.

- f2 (the dry preset from rest, 10 s, 10 stick and slip events): the error of the event times
  over ``rtol * t_end``.  Measured (12-20): dp8 0.0003, 0.025, 0.010 at rtol 1e-5, 1e-7, 1e-9
  (the engine's dp8 0.012, 0.023, 0.034), rodas4 <= 0.13, dop853 <= 0.065, radau <= 0.039, rk45 <= 0.024,
  bdf 0.35-3.6.
- the grazing case (dry, V = 1e-2 m/s, k = 146.8824 N/m, z0 = z_c - 1e-6 m from the fixed
  point; about 180 lightly damped periods before the first stick at 9.94 s): the state at 9.5 s,
  each component over ``rtol`` times its scale.  Error-per-step control lets the phase error of
  the oscillation accumulate over the periods; measured at rtol 1e-5, 1e-7, 1e-9: dp8 21, 40, 62 (the
  engine's dp8 42.8, 32.1, 31.7); dop853 27.9, 39.2, 39.9; radau 384, 93, 25; rodas4 9.9e3,
  4.2e3, 4.1e3; rk45 2.9e3, 900, 863; bdf 1.3e5, 2.4e5, 4.4e5.  The methods beyond
  :data:`GRAZING_BOUND` are known failures (strict xfail): a method that does not honour its
  tolerance is a defect, recorded here until it is fixed.
"""
import numpy as np
import pytest

from granfric import preset, simulate
from granfric.simulation.state import fixed_point_state

T_F2 = 10.0
#: bounds in tolerances: the event times of f2, and the state of the grazing run
F2_BOUND = {"dp8": 1.0, "rodas4": 1.0, "dop853": 1.0, "radau": 1.0, "rk45": 1.0, "bdf": 10.0}
GRAZING_BOUND = 100.0
#: methods known to exceed GRAZING_BOUND on the grazing run at every tolerance tried, and (method, rtol)
#: cases known to (measured ratios in the module docstring)
GRAZING_FAILS = {"rodas4", "rk45", "bdf"}
GRAZING_FAIL_CASES = {("radau", 1e-5)}
T_GRAZE = 9.5


def _events(r):
    return [k for _, k in r.transitions], np.array([t for t, _ in r.transitions])


@pytest.fixture(scope="module")
def f2_reference():
    return _events(simulate(preset("dry"), T_F2, method="dop853", rtol=1e-13))


@pytest.mark.parametrize("rtol", [1e-5, 1e-7, 1e-9])
@pytest.mark.parametrize("method", sorted(F2_BOUND))
def test_f2_event_times_within_the_tolerance(f2_reference, method, rtol):
    kinds_ref, t_ref = f2_reference
    kinds, t = _events(simulate(preset("dry"), T_F2, method=method, rtol=rtol))
    assert kinds == kinds_ref
    ratio = np.abs(t - t_ref).max() / (rtol * T_F2)
    assert ratio <= F2_BOUND[method], ratio


def _grazing(method, rtol):
    p = preset("dry").replace(V=1e-2, k=146.8824)
    r = simulate(p, T_GRAZE, y0=fixed_point_state(p, -1e-6), method=method, rtol=rtol, t_eval=np.array([T_GRAZE]))
    assert not r.transitions          # the first stick comes at 9.94 s
    return np.array([r.s[-1], r.v[-1], r.z[-1]]), p


@pytest.fixture(scope="module")
def grazing_reference():
    return _grazing("dop853", 1e-13)


def _grazing_params():
    out = []
    for method in ("dp8", "dop853", "rodas4", "radau", "rk45", "bdf"):
        for rtol in ((1e-5, 1e-7, 1e-9) if method in ("dp8", "dop853", "rodas4") else (1e-5, 1e-7)):
            marks = [pytest.mark.xfail(strict=True, reason=f"{method}: the phase error of the lightly damped "
                                       "oscillation accumulates beyond 100 tolerances (module docstring)")] \
                if method in GRAZING_FAILS or (method, rtol) in GRAZING_FAIL_CASES else []
            if method in ("radau", "bdf"):
                marks.append(pytest.mark.slow)
            out.append(pytest.param(method, rtol, marks=marks, id=f"{method}-{rtol:g}"))
    return out


@pytest.mark.parametrize("method, rtol", _grazing_params())
def test_grazing_state_within_the_tolerance(grazing_reference, method, rtol):
    y_ref, p = grazing_reference
    y, _ = _grazing(method, rtol)
    scale = np.array([abs(y_ref[0]), p.V, p.z_m])
    ratio = np.max(np.abs(y - y_ref) / scale) / rtol
    assert ratio <= GRAZING_BOUND, ratio
