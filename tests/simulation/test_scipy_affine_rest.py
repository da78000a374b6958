"""The scipy route's phases at rest: the exact flow where the field at rest is affine, scipy's solver elsewhere.

Independent routes: the closed-form solution of the paper's rest phase written here (``ds/dt = V``,
``dz/dt = -(z - A k s)/eta``: ``z(tau) = A k (s0 + V tau - V eta) + (z0 - A k (s0 - V eta)) e^{-tau/eta}``),
its release ``k s = F(0, z)`` and its extremum of z found by brentq and by the formula, and
``tests/_model_reference.py``: ``solve_ivp`` on the model's lambdified equations with its own stick and release
events.  Errors are scaled by the tolerance asked for.
"""
import math
from pathlib import Path

import numpy as np
import pytest
from _model_reference import model_reference
from scipy.optimize import brentq

from granfric import Drive, load_model, preset, simulate
from granfric.model.catalog import model_from_toml
from granfric.simulation.codes import EXT_MIN, VAR_Z
from granfric.simulation.exact_rest import ExactRest
from granfric.simulation.runstate import RunState
from granfric.simulation.scipy_driver import model_problem
from granfric.simulation.stuck import REST_EXACT_FLOW, REST_NONE, REST_SOLVER, rest_route

RTOL = 1e-8
REF_RTOL = 1e-12
#: global error of a run in units of its local tolerance (errors accumulate over many steps and phases)
GLOBAL = 100.0
#: the exact flow is exact to rounding: relative errors of a few hundred units of the last place
ROUNDING = 1e3 * np.finfo(float).eps
COUPLED = load_model("lzh-coupled")
#: fig:frelax's parameters with a dilated layer's friction F_d = 2 N: a slider at rest long enough for z to turn
#: (it first relaxes, then follows the growing A k s) before the spring beats static friction
TURNING = COUPLED.values("relax", F_d=2.0)
#: the lzh model with a compaction at rest that is not affine in z (no exact flow)
NONLINEAR_REST = model_from_toml(
    (Path(__file__).parents[2] / "granfric/model/models/lzh.toml").read_text()
    .replace('name = "lzh"', 'name = "lzh-nonlinear-rest"')
    .replace('z = "-z/eta - v*(z - z_m)/R"', 'z = "-z*(1 + z/z_m)/eta - v*(z - z_m)/R"'))


class ClosedForm:
    """The paper's phase at rest from ``(s0, z0)`` at drive velocity ``V`` (module docstring)."""

    def __init__(self, p, s0: float, z0: float, V: float) -> None:
        self.p, self.s0, self.z0, self.V = p, s0, z0, V
        self.Ak = p.get("A", 0.0) * p["k"]
        self.C = z0 - self.Ak * (s0 - V * p["eta"])

    def state(self, tau: float) -> np.ndarray:
        s = self.s0 + self.V * tau
        z = self.Ak * (s - self.V * self.p["eta"]) + self.C * math.exp(-tau / self.p["eta"])
        return np.array([s, 0.0, z])

    def g(self, tau: float) -> float:
        """``k s - F(0, z)`` (Eq. 2 at v = 0)."""
        p, (s, _, z) = self.p, self.state(tau)
        return p["k"] * s - p["F_d"] + p["beta"] * (z - p["z_m"]) / p["R"]

    def z_minimum(self) -> float:
        """The time of the minimum of z: ``dz/dt = A k V - C e^{-tau/eta}/eta = 0``."""
        return self.p["eta"] * math.log(self.C / (self.p["eta"] * self.Ak * self.V))


def _scaled_rounding(got: np.ndarray, want: np.ndarray, scale: np.ndarray) -> float:
    """The largest error of ``got`` in units of ROUNDING times ``|want|`` or the column's scale."""
    return float(np.max(np.abs(got - want) / (ROUNDING * np.maximum(np.abs(want), scale))))


def _flow(p, y0, t_end: float, V: float) -> ExactRest:
    """The phase at rest of ``p`` from ``y0`` at t = 0 with drive velocity ``V``, by the exact flow."""
    problem = model_problem(p, t_end, y0=y0, perturbation=0.0, drive=Drive(), stick=True, t_eval=None,
                            max_steps=10**6, rtol=RTOL)
    assert rest_route(problem) == REST_EXACT_FLOW
    return ExactRest(problem.compiled, problem.par, V, 0.0, problem.y0,
                     RunState(t=0.0, y=problem.y0.copy(), phase=problem.phase0))


def test_the_exact_flow_its_release_and_its_extremum_against_the_closed_form():
    p = TURNING
    z0 = p["z_m"] / 6.0
    release_after = 300.0                   # s: the spring force grows by k V each second
    s0 = (p["F_d"] + p["beta"] * (p["z_m"] - z0) / p["R"] - release_after * p["k"] * p["V"]) / p["k"]
    ref = ClosedForm(p, s0, z0, p["V"])
    t_release = brentq(ref.g, 0.0, 10.0 * release_after, xtol=1e-13, rtol=4 * np.finfo(float).eps)
    t_min = ref.z_minimum()
    assert 0.0 < t_min < t_release            # the setup: z turns while the slider is at rest
    flow = _flow(p, (s0, 0.0, z0), 1e4, p["V"])
    scale = np.array([abs(s0), 1.0, p["z_m"]])
    for tau in (1e-6, 0.37, 30.0, t_min, 250.0, 2000.0):
        assert _scaled_rounding(flow.state(tau), ref.state(tau), scale) < 1.0, tau
    t1, y1, released, rows = flow.advance(1e4, release=True)
    assert released and t1 == pytest.approx(t_release, rel=1e-13, abs=0.0)
    assert flow.g(y1) > 0.0 and _scaled_rounding(y1, ref.state(t1), np.array([abs(s0), 1.0, p["z_m"]])) < 1.0
    (t_x, y_x, var, kind), = rows
    assert (var, kind) == (VAR_Z, EXT_MIN)
    # at the minimum an error e of the rate moves its time by e / |z''|: the rate is located to rounding
    assert t_x == pytest.approx(t_min, rel=1e-7)
    assert _scaled_rounding(y_x, ref.state(t_x), scale) < 1.0
    # held (V = 0, no release): z relaxes towards A k s0 without turning
    held = _flow(p, (s0, 0.0, z0), 1e4, 0.0)
    t1, _, released, rows = held.advance(1e4, release=False)
    assert (t1, released, rows) == (1e4, False, [])
    assert _scaled_rounding(held.state(5e3), ClosedForm(p, s0, z0, 0.0).state(5e3), scale) < 1.0


def _against_solve_ivp(p, t_end: float, method: str, rest_phase: str, n_events: int) -> None:
    """A run's sticks and slips and its samples at rest against ``model_reference`` (LSODA at REF_RTOL with its
    own events), its phases at rest taken by ``rest_phase``."""
    r = simulate(p, t_end, method=method, rtol=RTOL)
    assert r.stats["rest_phase"] == rest_phase
    atol = np.array(r.stats["atol"])
    ref = model_reference(p.model, p, r.y[0], t_end, rtol=REF_RTOL, atol=atol * REF_RTOL / RTOL, method="LSODA")
    got = [(e.t, e.kind) for e in r.events if e.kind in ("stick", "slip")]
    assert [k for _, k in got] == [k for _, k in ref.transitions] and len(got) >= n_events
    assert max(abs(a - b) for (a, _), (b, _) in zip(got, ref.transitions)) <= GLOBAL * RTOL * t_end
    assert all(abs(e.residual) <= atol[1] for e in r.events if e.kind == "stick")
    assert np.all(r.y[r.stuck, 1] == 0.0)
    # the samples at rest where the reference is at rest too (the two sticks are apart by the events' error)
    both = r.stuck & np.array([any(t0 <= t <= t1 and phase == "stuck" for t0, t1, _, phase in ref.pieces)
                               for t in r.t])
    assert both.sum() >= 20
    want = ref(r.t[both])
    assert float(np.max(np.abs(r.y[both] - want) / (atol + RTOL * np.abs(want)))) < GLOBAL


@pytest.mark.parametrize("method", ["radau", "bdf"])
def test_the_paper_s_model_at_rest_by_the_exact_flow_against_solve_ivp(method):
    _against_solve_ivp(preset("dry"), 6.0, method, REST_EXACT_FLOW, 6)


def test_a_rest_field_that_is_not_affine_is_integrated_by_the_solver():
    _against_solve_ivp(NONLINEAR_REST.values("dry", eta=2.0), 10.0, "radau", REST_SOLVER, 4)


def test_a_hold_by_the_exact_flow_against_the_closed_form():
    """Held (fig:frelax): k s stays, z relaxes as ``z_h e^{-(t - t_h)/eta}`` from the state at the hold."""
    p, t_hold, t_end = preset("dry"), 2.5, 4.0
    t_eval = np.linspace(0.0, t_end, 401)
    r = simulate(p, t_end, method="radau", rtol=RTOL, drive=Drive(hold_from=t_hold), t_eval=t_eval)
    assert r.stats["rest_phase"] == REST_EXACT_FLOW and r.events[-1].kind == "hold"
    at = r.extrema.t == t_hold
    s_h, _, z_h = r.extrema.y[at][-1]
    after = r.t > t_hold
    want = np.array([ClosedForm(p, s_h, z_h, 0.0).state(t - t_hold) for t in r.t[after]])
    assert _scaled_rounding(r.y[after], want, np.array([abs(s_h), 1.0, p["z_m"]])) < 1.0


def test_a_law_that_cannot_stick_has_no_phase_at_rest():
    p = load_model("rate-state-ageing").values("lab")
    problem = model_problem(p, 1.0, y0=None, perturbation=1e-3, drive=Drive(), stick=True, t_eval=None,
                            max_steps=10, rtol=RTOL)
    assert rest_route(problem) == REST_NONE
