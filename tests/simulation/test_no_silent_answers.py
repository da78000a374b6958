"""Runs that used to return a wrong answer without raising or warning, for every method.

Each case is written as the call a user makes: a growing oscillation below the
amplitude of the old threshold, a run that stops at ``max_steps``, a state
outside the model's range of z.  Every method of ``METHODS`` is run,
so a method added later is tested too.
"""
from __future__ import annotations

import re
import warnings

import numpy as np
import pytest

from granfric import preset, simulate, summarize
from granfric.analysis.numeric import k_star
from granfric.simulation.codes import ST_MAXSTEPS
from granfric.simulation.domain import RangeWarning
from granfric.simulation.methods import AUTO, METHODS
from granfric.simulation.regime import fixed_point_rate
from granfric.simulation.result import IntegrationError
from granfric.simulation.state import fixed_point_state
from granfric.simulation.summary import PartialRunError

DRY = preset("dry")
#: every method of the table (the engine's and scipy's), not the auto rule
CONCRETE = [name for name in METHODS if name != AUTO]


# ------------------------------------------------------------------ a growing oscillation is not steady
@pytest.mark.parametrize("method", CONCRETE)
def test_growing_oscillation_below_the_old_threshold_is_not_steady(method):
    p = DRY.replace(k=0.9 * float(k_star(DRY)))        # below k* (Eq. 9): the fixed point is unstable
    assert fixed_point_rate(p) > 0
    r = simulate(p, 4.0, y0=fixed_point_state(p, dz=-1e-12), method=method)
    v_amp = [np.ptp(r.v[(r.t >= a) & (r.t <= b)]) / p.V for a, b in ((0.0, 0.5), (3.5, 4.0))]
    # growing by more than 10x, from a start so close to the fixed point (dz = 1e-12 m, 1e-7 z_c) that
    # each method's error control seeds it differently: the reference reaches 8.9e-5 V at 4 s, below
    # the 1e-4 V under which the old rule called any sliding run steady
    assert v_amp[1] > 10 * v_amp[0]
    out = summarize(r)
    assert out.regime == "undecided", (out.regime, out.reason)
    assert "still grows" in out.reason


# ------------------------------------------------------------------ a partial run is not a summary
def test_a_run_that_stops_at_max_steps_raises_unless_partial_is_asked():
    # rk4 at its default step needs ~3.6e7 steps for 2000 s of the dry preset
    with pytest.raises(IntegrationError, match=r"max_steps = 10000000 reached at t = 552\.\d+ s.*"
                                               r"t_end = 2000 s not reached \(pass partial=True"):
        simulate(DRY, 2000.0, method="rk4")


@pytest.mark.parametrize("method", CONCRETE)
def test_every_method_raises_on_a_partial_run_and_summarize_refuses_it(method):
    with pytest.raises(IntegrationError, match="not reached"):
        simulate(DRY, 3.0, method=method, max_steps=40)
    r = simulate(DRY, 3.0, method=method, max_steps=40, partial=True)
    assert r.status_code == ST_MAXSTEPS and not r.complete and r.t[-1] < 3.0
    with pytest.raises(PartialRunError, match="partial=True"):
        summarize(r)
    out = summarize(r, partial=True)
    assert out.regime in ("steady", "oscillating", "stick-slip", "undecided")


# ------------------------------------------------------------------ states outside 0 <= z <= z_m
@pytest.mark.parametrize("method", [pytest.param(m, marks=pytest.mark.slow) if m in ("radau", "bdf") else m
                                    for m in CONCRETE])
@pytest.mark.parametrize("A", [0.01, 0.1])
def test_z_outside_its_range_raises_naming_the_bound_time_and_cause(method, A):
    p = DRY.replace(A=A)               # A k s ~ A F_0 = 0.19 mm * (A / 0.01) >> z_m = 8 um
    with pytest.raises(IntegrationError) as exc:
        simulate(p, 20.0, method=method)
    msg = str(exc.value)
    assert "z left the model's physical range" in msg and "upper bound 8e-06 m" in msg
    assert "on_range='warn'" in msg and "\n" not in msg
    # the cause named is the drift of z at rest past z_m: by Eq. (7) at v = 0, dz/dt = -(z - A k s)/eta, positive
    # at z = z_m where the stress coupling's target A F_ext = A k s is above z_m
    cause = re.search(r"at rest \(v = 0\) the model's evolution law drives z past the bound: dz/dt = (\S+) m/s at "
                      r"z = 8e-06 m with the spring stretch s = (\S+) m of the run", msg)
    assert cause is not None, msg
    rate, s = (float(x) for x in cause.groups())
    assert A * p.k * s > p.z_m
    assert rate == pytest.approx(-(p.z_m - A * p.k * s) / p.eta, rel=1e-3)     # both printed to 4 digits
    t_cross = float(msg.split(" at t = ")[1].split(" s")[0])
    assert 0.0 < t_cross < 20.0


def test_the_crossing_time_agrees_between_methods_and_warn_carries_it_into_the_summary():
    p = DRY.replace(A=0.01)
    times = []
    for method in ("rk4", "dop853", "radau"):
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            r = simulate(p, 20.0, method=method, on_range="warn")
        assert [w.category for w in caught] == [RangeWarning]
        assert len(r.warnings) == 1 and summarize(r).warnings == tuple(r.warnings)
        times.append(float(r.warnings[0].split(" at t = ")[1].split(" s")[0]))
        assert r.z.max() > p.z_m
    # the crossing is interpolated between the last point inside and the first outside: it agrees
    # between a fixed-step and two adaptive methods to the spacing of their points near it
    assert np.ptp(times) < 1e-3 * times[0]


def test_inside_the_range_nothing_is_said():
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        r = simulate(DRY, 20.0, method="rk4")
    assert r.warnings == () and summarize(r).warnings == ()
    assert r.z.min() >= 0.0 and r.z.max() <= DRY.z_m


def test_on_range_is_checked():
    from granfric import ParameterError
    with pytest.raises(ParameterError, match="on_range = 'ignore'; valid values: raise, warn"):
        simulate(DRY, 1.0, on_range="ignore")


# ------------------------------------------------------------------ extremes of a summary, whatever n_out is
#: bounds of the summaries' extremes against the reference: adaptive methods in units of their own
#: atol + rtol |x| (measured at most 2.7, bdf; rk45/dop853/radau <= 0.17), rk4 relative to the variable's
#: scale F_0, V, z_m (measured <= 2.8e-9 at its default step); the old sampled extrema were off by up to
#: 2.2e-3 relative at the default n_out and by 16 % with n_out = 2001 on a 2000 s run
ADAPTIVE_TOLS, RK4_SCALE = 10.0, 1e-7
_KEYS = {"v_max": (1, max), "spring_force_min": (0, min), "spring_force_max": (0, max), "z_min": (2, min),
         "z_max": (2, max)}


@pytest.fixture(scope="module")
def dry_reference():
    """Window [10, 20] s extremes of the dry preset from rest, by the independent reference."""
    from _hybrid_reference import reference_run
    ref = reference_run(DRY, 20.0, np.zeros(3))
    out = {}
    for key, (var, pick) in _KEYS.items():
        lo, hi = ref.range_of(var, 10.0, 20.0)
        val = hi if pick is max else lo
        out[key] = DRY.k * val if key.startswith("spring") else val
    return out


@pytest.mark.parametrize("n_out", [None, 21])
@pytest.mark.parametrize("method", CONCRETE)
def test_summary_extremes_match_the_reference_whatever_n_out(method, n_out, dry_reference):
    r = simulate(DRY, 20.0, method=method, n_out=n_out)
    s = summarize(r)
    F_0 = DRY.F_d + DRY.beta * DRY.z_m / DRY.R
    for key, (var, _pick) in _KEYS.items():
        want, err = dry_reference[key], abs(getattr(s, key) - dry_reference[key])
        if "rtol" in r.stats:
            k = DRY.k if key.startswith("spring") else 1.0
            assert err <= ADAPTIVE_TOLS * (k * r.stats["atol"][var] + r.stats["rtol"] * abs(want)), key
        else:
            assert err <= RK4_SCALE * (F_0, DRY.V, DRY.z_m)[var], key
