"""The one rule of ``method="auto"`` (:func:`granfric.simulation.engine_run.auto_choice`) and its batch variant
(:func:`granfric.scenes.phase.point_method`), against the spectrum at steady sliding computed here by central
differences of the compiled field (not its generated Jacobian)."""
import numpy as np
import pytest

from granfric import preset
from granfric.analysis.hopf import steady_values
from granfric.scenes.phase import point_method
from granfric.simulation.engine.field_code import compiled_field
from granfric.simulation.engine_run import RADAU_RTOL, SETTLE_PERIODS, STIFF_RATIO, auto_choice


def _spectrum(p):
    """Eigenvalues of the central-difference Jacobian of the sliding field at steady sliding."""
    cf = compiled_field(p.model)
    par = cf.pack(p)
    y = np.array(steady_values(p)[0], dtype=float)
    J = np.empty((y.size, y.size))
    f_plus, f_minus = np.empty(y.size), np.empty(y.size)
    for j in range(y.size):
        h = 1e-6 * max(abs(y[j]), 1e-9)
        e = np.zeros(y.size)
        e[j] = h
        cf.slide(y + e, par, p.V, f_plus)
        cf.slide(y - e, par, p.V, f_minus)
        J[:, j] = (f_plus - f_minus) / (2 * h)
    return np.linalg.eigvals(J)


def _periods(lam):
    osc = lam[(lam.real < 0) & (lam.imag != 0)]
    return float(np.max(np.abs(osc.imag) / (2 * np.pi * np.abs(osc.real)))) if osc.size else 0.0


#: (name, params, t_end): a settling spectrum (dry, k = 2000 N/m, P = 0.32), the lightly damped settling run of
#: test_tolerance_honoured (P = 128), the grazing run (unstable), f2 (unstable), the wet preset (stiff)
CASES = {
    "settles": (preset("dry").replace(k=2000.0), 200.0),
    "lasting": (preset("dry").replace(V=1e-2, k=387.12), 9.5),
    "grazing": (preset("dry").replace(V=1e-2, k=146.8824), 9.5),
    "f2": (preset("dry").replace(V=110e-6, k=135.0), 20.0),
    "wet": (preset("wet").replace(V=0.2e-6, k=110.0), 8000.0),
}


def _expected(lam, t_end, rtol, batch=False):
    """The rule of the engine_run module docstring, written out on the spectrum ``lam``."""
    rates = np.abs(lam)
    ratio = rates.max() / max(rates.min(), 1.0 / t_end)
    tight = rtol <= RADAU_RTOL
    if ratio > STIFF_RATIO:
        return "radau5" if tight else "rodas4"
    if batch:
        return "rk4"
    if lam.real.max() < 0:
        if _periods(lam) <= SETTLE_PERIODS:
            return "radau5" if tight else "rodas4"
        return "radau5" if tight else "dp8"
    return "dp8"


@pytest.mark.parametrize("rtol", [1e-5, 1e-8])
@pytest.mark.parametrize("name", sorted(CASES))
def test_auto_choice_follows_the_written_rule(name, rtol):
    p, t_end = CASES[name]
    lam = _spectrum(p)
    chosen, record = auto_choice(p.model, p, rtol, t_end)
    assert record["oscillation_periods"] == pytest.approx(_periods(lam), rel=1e-4)
    assert chosen == _expected(lam, t_end, rtol)
    assert point_method(p, t_end, None, rtol) == _expected(lam, t_end, rtol, batch=True)
    assert auto_choice(p.model, p, rtol, t_end, batch=True)[0] == point_method(p, t_end, None, rtol)


def test_the_lightly_damped_run_is_not_given_to_rodas4():
    """The lasting oscillation (P = 128 > SETTLE_PERIODS): dp8 above RADAU_RTOL, radau5 at and below; the settling
    spectrum (P = 0.32): rodas4 above, radau5 at and below; the reason names the periods."""
    p, t_end = CASES["lasting"]
    assert [auto_choice(p.model, p, r, t_end)[0] for r in (1e-5, 1e-6, 1e-7, 1e-9)] == ["dp8", "dp8", "radau5",
                                                                                       "radau5"]
    assert "lasts P = 128 > 5 periods" in auto_choice(p.model, p, 1e-5, t_end)[1]["auto_reason"]
    q, t_q = CASES["settles"]
    assert [auto_choice(q.model, q, r, t_q)[0] for r in (1e-5, 1e-9)] == ["rodas4", "radau5"]
    assert "the run settles" in auto_choice(q.model, q, 1e-5, t_q)[1]["auto_reason"]
    assert auto_choice(p.model, p, 1e-5, t_end, periodic=True)[0] == "dp8"
