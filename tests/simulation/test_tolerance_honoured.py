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
  point; steady sliding is linearly unstable there, 0.24 +- 118i /s, and the oscillation grows through about
  180 periods, v from 0.006 V to 2.3 V, to the first stick at 9.94 s): the state at 9.5 s, each component over
  ``rtol`` times its scale.  Measured at rtol 1e-5, 1e-7, 1e-9: dp8 59.8, 30.4, 43.2 (at 1e-6, 1e-8, 1e-10:
  156, 14.1, 190); dop853 27.9, 39.2, 39.9; radau 384, 93, 25; rodas4 9.9e3, 4.2e3, 4.1e3 (at 1e-6, 1e-8,
  1e-10: 5.6e3, 4.0e3, 4.3e3; steps 6516, 22287, 72393); rk45 2.9e3, 900, 863; bdf 1.3e5, 2.4e5, 4.4e5.
  The methods beyond :data:`GRAZING_BOUND` are known failures of the bound (strict xfail); for rodas4 the cause
  is measured below: neither its step nor its control is at fault, and no change of them within the method meets
  the bound at a cost that dp8 does not beat.

Why rodas4 fails the grazing bound (measured; the stepper and its control are checked in
``test_rodas4_oscillation``: orders 4 and 3, the table digit for digit against rodas.f, the error norm the
local error of the order-3 solution, the driver's step law the written one, exponent -1/4, to the bit; the
order conditions in ``test_rosenbrock``).  Each
step honours its tolerance: its true local error is on average 0.014 of it at rtol 1e-7 (at most 0.22), 0.0054
at 1e-9, because the step carries the order-4 solution while its estimate is that of the order-3 one, about
``h omega`` larger.  Over the run these local errors add up to 309 tolerances at 1e-7 (388 at 1e-9): ``omega t``
is 1120 radians, whatever the tolerance, so the ratio no longer falls with it (4.2e3, 4.0e3, 4.1e3, 4.3e3 from
1e-7 to 1e-10: the error is proportional to rtol).  The flow then amplifies an error of the state: central
differences of scipy's DOP853 runs give a scaled sensitivity of the state at 9.5 s to the state at t of 59-297
for t from 0 to 9 s (a perturbation of the amplitude changes the period of this nonlinear oscillation).  The
error at 9.5 s is a time shift: projected on the field there it is dt = -4.87e-6 s at rtol 1e-7, -4.71e-8 s at
1e-9, and what is left is 48 and 45 tolerances (:func:`test_rodas4_grazing_error_is_a_time_shift`).  A
Python copy of the controller with the engine's step reproduces the engine's run to the bit (to 1 s, in
``test_rodas4_oscillation``; to 9.5 s from another first step it ends 9915 and 4232 tolerances off at 1e-5 and
1e-7), so neither the events nor the sub-steps of the driver play a part.  Error-per-unit-step control would
not change this: with the order-4 solution carried on, the sum of the local errors already grows with the
time run, not with the number of steps.  To stay within 100 tolerances here rodas4 needs a 50 times smaller
rtol (81 and 88 tolerances of 1e-7 and 1e-9 at rtol 2e-9 and 2e-11: 60734 and 193980 steps, warm 23 and 64 ms
against dp8's 8.7 and 10 ms at 1e-7, 1e-9): the run is not stiff (fast rate 1332 /s, stiffness ratio 11.3 at
steady sliding), and ``method="auto"`` gives it to dp8 (steady sliding unstable).  dp8 meets the bound by
the margin of its estimate, not by its control: its ratio wanders from 14 to 190 over rtol 1e-5 to 1e-10.  The
same start with k = 387.12 N/m (steady sliding stable, -0.24 +- 191i /s, the oscillation decaying through about
290 periods in the 9.5 s, 128 periods per decay time): rodas4 539, 542, 548 at rtol 1e-5, 1e-7, 1e-9, dp8 2.4,
36.7, 131, radau5 96, 31, 7.4.  ``auto`` once picked rodas4 there at rtol > 1e-7 (the run settles); its rule now
sends a stable spectrum with an oscillation lasting more than ``SETTLE_PERIODS`` periods to dp8 at rtol > 1e-7
and to radau5 at and below (:mod:`granfric.simulation.engine_run`): 2.4, 31, 7.4 (the settling case below, for
``auto``; the grazing case for ``auto`` is dp8's).
"""
import numpy as np
import pytest

from granfric import preset, simulate
from granfric.simulation.engine.field_code import compiled_field
from granfric.simulation.state import fixed_point_state

T_F2 = 10.0
#: bounds in tolerances: the event times of f2, and the state of the grazing run
F2_BOUND = {"dp8": 1.0, "rodas4": 1.0, "dop853": 1.0, "radau": 1.0, "rk45": 1.0, "bdf": 10.0}
GRAZING_BOUND = 100.0
#: methods known to exceed GRAZING_BOUND on the grazing run at every tolerance tried, and (method, rtol)
#: cases known to (measured ratios in the module docstring, and for rodas4 the cause)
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


K_GRAZE = 146.8824
#: the same start where steady sliding is stable and lightly damped (module docstring)
K_SETTLE = 387.12


def _grazing(method, rtol, k=K_GRAZE):
    p = preset("dry").replace(V=1e-2, k=k)
    r = simulate(p, T_GRAZE, y0=fixed_point_state(p, -1e-6), method=method, rtol=rtol, t_eval=np.array([T_GRAZE]))
    assert not r.transitions          # the first stick comes at 9.94 s
    return np.array([r.s[-1], r.v[-1], r.z[-1]]), p


@pytest.fixture(scope="module")
def grazing_reference():
    return _grazing("dop853", 1e-13)


def _grazing_params():
    out = []
    for method in ("auto", "dp8", "dop853", "rodas4", "radau", "rk45", "bdf"):
        for rtol in ((1e-5, 1e-7, 1e-9) if method in ("auto", "dp8", "dop853", "rodas4") else (1e-5, 1e-7)):
            marks = [pytest.mark.xfail(strict=True, reason=f"{method}: the phase error of the growing "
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


@pytest.fixture(scope="module")
def settling_reference():
    return _grazing("dop853", 1e-13, k=K_SETTLE)


@pytest.mark.parametrize("rtol", [1e-5, 1e-7, 1e-9])
def test_auto_settling_state_within_the_tolerance(settling_reference, rtol):
    """``auto`` on the lightly damped settling run (module docstring): within :data:`GRAZING_BOUND` tolerances of
    scipy's DOP853 at rtol 1e-13 (measured 2.4 by dp8 at 1e-5, 31 and 7.4 by radau5 at 1e-7 and 1e-9; rodas4, the
    former choice at 1e-5, 539)."""
    y_ref, p = settling_reference
    y, _ = _grazing("auto", rtol, k=K_SETTLE)
    scale = np.array([abs(y_ref[0]), p.V, p.z_m])
    ratio = np.max(np.abs(y - y_ref) / scale) / rtol
    assert ratio <= GRAZING_BOUND, ratio


def test_rodas4_grazing_error_is_a_time_shift(grazing_reference):
    """rodas4's error on the grazing run (module docstring) is a shift in time along the orbit: projected on the
    field at the reference state (each component over its scale) it is ``dt f``, ``dt`` proportional to rtol
    (measured -48.7 and -47.1 s per unit rtol at 1e-7 and 1e-9, bound a factor 1.5 apart), and what is left of
    the error is within :data:`GRAZING_BOUND` tolerances (measured 48 and 45)."""
    y_ref, p = grazing_reference
    cf = compiled_field(p.model)
    rate = np.empty(3)
    cf.slide(y_ref, cf.pack(p), p.V, rate)
    scale = np.array([abs(y_ref[0]), p.V, p.z_m])
    rate /= scale
    shifts = []
    for rtol in (1e-7, 1e-9):
        y, _ = _grazing("rodas4", rtol)
        e = (y - y_ref) / scale
        dt = float(e @ rate / (rate @ rate))
        shifts.append(dt / rtol)
        assert np.max(np.abs(e - dt * rate)) / rtol <= GRAZING_BOUND, (rtol, dt)
    assert 1.0 / 1.5 < shifts[1] / shifts[0] < 1.5, shifts
