"""The exact flow of an affine field at rest (``engine/affine.py``) and the stuck phases the engine integrates by it.

Independent answers: the matrix exponential of the augmented matrix ``h [[A, b], [0, 0]]`` applied to
``(y0, 1)`` by mpmath at 40 digits and by ``scipy.linalg.expm``, for random affine systems; the analytic
stuck phase of ``lzh`` and ``lzh-coupled`` (solved by hand) and the root of its release function by scipy's
``brentq``; the scipy reference route of ``tests/_model_reference.py`` (each phase one ``solve_ivp`` call with
its own events, rtol 1e-12) for whole runs.  Round-off errors are scaled by the machine epsilon and the
sizes involved, integration errors by the tolerance asked of the engine.
"""
import math
from fractions import Fraction

import mpmath
import numpy as np
import pytest
import scipy.linalg as sl
from _model_reference import model_reference
from _models import MEMORY, lzh_like
from numba import njit
from scipy.optimize import brentq

from granfric.analysis.hopf import steady_values
from granfric.model.catalog import load_model, model_from_toml
from granfric.simulation.engine.affine import PADE_13, THETA_13, affine_step, work_shape
from granfric.simulation.engine.field_code import compiled_field
from granfric.simulation.engine.pointers import vec_ptr
from granfric.simulation.engine.signatures import C_FIELD, C_JAC, FIELD_SIG, JACOBIAN_SIG, N_COUNTS
from granfric.simulation.engine_run import default_atol
from granfric.simulation.integrate import simulate

EPS = np.finfo(float).eps
#: largest error of one exact step, in units of eps max(1, h |A|_1) max(|y0|, |y(h)|) (the exponential's
#: condition grows with h |A|); measured on these draws: 1.6 against mpmath, 1.8 against scipy where scipy
#: is accurate (7.5 at worst over 90 draws of each n and spectrum)
ROUNDOFF_UNITS = 8.0
#: digits of mpmath's exponential (the exact flow, rounded to double)
MP_DIGITS = 40
#: h |A|_1 of the random systems: stable ones up to 1000 (about eight squarings), unstable ones up to 30
#: (growth up to e^30)
STABLE_SPANS = (1e-3, 1.0, 10.0, 100.0, 1000.0)
UNSTABLE_SPANS = (1e-3, 1.0, 10.0, 30.0)
#: scipy.linalg.expm's own error on unstable systems at h |A|_1 >= 10 reaches some 600 of these units
#: (measured against mpmath, scipy 1.17): there it is not an answer at the round-off level, mpmath is
SCIPY_SPAN_MAX_UNSTABLE = 1.0
#: largest error of a stuck-phase sample against the analytic solution, in eps of the variable's largest
#: magnitude in the phase (measured: 0.8 for s and 1.1 for z in lzh, 0.7 and 1.3 in lzh-coupled)
STUCK_EPS = 4.0
#: largest distance of the located release from brentq's root of the analytic release function, in eps t:
#: each of the two brackets its root to 4 eps t (measured: 0 in lzh, 0.66 in lzh-coupled)
RELEASE_EPS = 8.0
#: the reference's tolerance
REF_RTOL = 1e-12
#: largest error of an event time relative to the time, and of a sample, in tolerances asked of the engine
#: (as tests/simulation/test_engine.py; measured: events 0.04 (lzh), 0.09 (the law below), samples 6 and 4.5)
EVENT_TOLS = 1.0
SAMPLE_TOLS = 10.0

#: LZH's friction with a dilatancy that recompacts quadratically at rest, dz/dt = -z**2/(eta z_m), and
#: linearly (as LZH's Eq. 3) at steady sliding v = V, so that its steady state is LZH's and unique
NONLINEAR_AT_REST = lzh_like("lzh-quadratic-rest", "-(1 - v/V)*z**2/(eta*z_m) - v*z/(V*eta) - v*(z - z_m)/R")


# --------------------------------------------------------------------------- the stepper on random systems
@njit(FIELD_SIG)
def _affine_field(y, par, V, out):
    """``out = A y + b`` with ``par = (n, A row by row, b)`` (the pointer contract of a model's field)."""
    n = int(par[0])
    for i in range(n):
        acc = par[1 + n * n + i]
        for j in range(n):
            acc += par[1 + i * n + j] * y[j]
        out[i] = acc


@njit(JACOBIAN_SIG)
def _affine_jacobian(y, par, V, out, ld):
    n = int(par[0])
    for i in range(n):
        for j in range(n):
            out[i * ld + j] = par[1 + i * n + j]


@njit
def _field_at(y, par):
    """``_affine_field`` at ``y``, called on the arrays' pointers."""
    out = np.empty(y.size)
    _affine_field(vec_ptr(y), vec_ptr(par), 0.0, vec_ptr(out))
    return out


def _system(rng, n: int, stable: bool) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A random ``A`` shifted so that its spectrum lies left of -0.5 (stable) or right of 0.5, ``b`` and ``y0``."""
    A = rng.standard_normal((n, n))
    re = np.linalg.eigvals(A).real
    A -= (re.max() + 0.5 if stable else re.min() - 0.5) * np.eye(n)
    return A, rng.standard_normal(n), rng.standard_normal(n)


def _exact_flows(A, b, y0, h) -> tuple[np.ndarray, np.ndarray]:
    """``y(h)`` of ``y' = A y + b``: ``e^(hM) (y0, 1)`` with ``M = [[A, b], [0, 0]]``, by mpmath and by scipy."""
    n = y0.size
    M = np.zeros((n + 1, n + 1))
    M[:n, :n] = h * A
    M[:n, n] = h * b
    y0e = np.r_[y0, 1.0]
    with mpmath.workdps(MP_DIGITS):
        exact = mpmath.expm(mpmath.matrix(M.tolist())) * mpmath.matrix(y0e.tolist())
        y_mp = np.array([float(exact[i]) for i in range(n)])
    return y_mp, (sl.expm(M) @ y0e)[:n]


def _step(A, b, y0, h):
    n = y0.size
    par = np.concatenate([[n], A.ravel(), b])
    f0 = A @ y0 + b
    y1, f1 = np.empty(n), np.empty(n)
    counts = np.zeros(N_COUNTS, dtype=np.int64)
    err = affine_step(_affine_field, _affine_jacobian, y0, f0, par, 0.0, h, 1e-8, np.ones(n), y1, f1,
                      np.zeros(work_shape(n)), counts)
    f_check = _field_at(y1, par)
    return err, y1, f1, f_check, counts


def test_the_pade_coefficients_are_those_of_the_degree_13_approximant():
    """b_j = (2m - j)! m! / ((2m)! j! (m - j)!) for m = 13, scaled to b_13 = 1: (26 - j)! / (j! (13 - j)!)."""
    f = math.factorial
    assert [Fraction(float(c)) for c in PADE_13] == [Fraction(f(26 - j), f(j) * f(13 - j)) for j in range(14)]


@pytest.mark.parametrize("stable", [True, False], ids=["stable", "unstable"])
@pytest.mark.parametrize("n", [2, 3, 4])
def test_affine_step_is_the_exact_flow_to_round_off(n, stable):
    rng = np.random.default_rng(100 * n + stable)
    spans = STABLE_SPANS if stable else UNSTABLE_SPANS
    worst_mp = worst_sp = 0.0
    for _ in range(5):
        A, b, y0 = _system(rng, n, stable)
        norm = np.linalg.norm(A, 1)
        for span in spans:
            h = span / norm
            err, y1, f1, f_check, counts = _step(A, b, y0, h)
            assert err == 0.0 and np.array_equal(f1, f_check)
            assert counts[C_FIELD] == 1 and counts[C_JAC] == 1
            y_mp, y_sp = _exact_flows(A, b, y0, h)
            unit = EPS * max(1.0, span) * max(np.max(np.abs(y0)), np.max(np.abs(y_mp)))
            worst_mp = max(worst_mp, np.max(np.abs(y1 - y_mp)) / unit)
            if stable or span <= SCIPY_SPAN_MAX_UNSTABLE:
                worst_sp = max(worst_sp, np.max(np.abs(y1 - y_sp)) / unit)
        if stable:
            # the spectral radius bounds every norm of a similar matrix from below: no balancing brings h A
            # under THETA_13, so the largest steps are taken by scaling and squaring
            assert spans[-1] / norm * np.max(np.abs(np.linalg.eigvals(A))) > THETA_13
    assert worst_mp <= ROUNDOFF_UNITS and worst_sp <= ROUNDOFF_UNITS


# --------------------------------------------------------------------------- which models take it
def test_the_field_at_rest_is_affine_in_the_paper_s_models_only_where_it_is():
    assert compiled_field(load_model("lzh")).rest_affine
    assert compiled_field(load_model("lzh-coupled")).rest_affine     # dz/dt = -(z - A k s)/eta at rest
    assert compiled_field(model_from_toml(MEMORY)).rest_affine       # dw/dt = -w/tau at rest
    assert not compiled_field(model_from_toml(NONLINEAR_AT_REST)).rest_affine
    assert not compiled_field(load_model("rate-state-ageing")).rest_affine   # cannot stick


# --------------------------------------------------------------------------- stuck phases against the analytic solution
def _lzh_case():
    model = load_model("lzh")
    p = model.values("dry")
    s0, z0 = 4e-5, 4e-6                   # k s0 = F(0, z0) / 2: stuck; z relaxes on eta, s grows until k s = F(0, z)
    V, eta = p["V"], p["eta"]

    def solution(t):
        return s0 + V * t, z0 * np.exp(-t / eta)
    return model, p, (s0, z0), solution, 1.2


def _lzh_coupled_case():
    """At rest ds/dt = V, dz/dt = -(z - A k s)/eta; with s = s0 + V t the particular solution is
    z_p = A k (s - V eta), so z = z_p + (z0 - A k (s0 - V eta)) e^(-t/eta)."""
    model = load_model("lzh-coupled")
    p = model.values("relax", A=0.1, eta=1e-3)     # z follows A k s on the release's own time scale
    s0, z0 = 0.0, 3e-6
    V, eta, Ak = p["V"], p["eta"], p["A"] * p["k"]

    def solution(t):
        s = s0 + V * t
        return s, Ak * (s - V * eta) + (z0 - Ak * (s0 - V * eta)) * np.exp(-t / eta)
    return model, p, (s0, z0), solution, 0.0036


@pytest.mark.parametrize("case", [_lzh_case, _lzh_coupled_case], ids=["lzh", "lzh-coupled"])
def test_a_stuck_phase_is_the_analytic_solution_and_releases_at_its_root(case):
    _model, p, (s0, z0), solution, t_end = case()
    k, F_d, beta, R, z_m = (p[n] for n in ("k", "F_d", "beta", "R", "z_m"))

    def release(t):
        s, z = solution(t)
        return k * s - (F_d - beta * (z - z_m) / R)
    assert release(0.0) < 0.0 < release(t_end)
    t_root = brentq(release, 0.0, t_end, xtol=1e-300, rtol=4 * EPS, maxiter=200)
    runs = [simulate(p, t_end, y0=(s0, 0.0, z0), rtol=1e-10, method=m, n_out=1201)
            for m in ("dp8", "rodas4")]
    for run in runs:
        first = run.events[0]
        assert first.kind == "slip" and abs(first.t - t_root) <= RELEASE_EPS * EPS * t_root
        stuck = run.stuck & (run.t < first.t)
        assert np.count_nonzero(stuck) > 100
        s_an, z_an = solution(run.t[stuck])
        assert np.max(np.abs(run.column("s")[stuck] - s_an)) <= STUCK_EPS * EPS * np.max(np.abs(s_an))
        assert np.max(np.abs(run.column("z")[stuck] - z_an)) <= STUCK_EPS * EPS * np.max(np.abs(z_an))
        assert np.all(run.column("v")[stuck] == 0.0)
    # the stuck phase is the closed form's, whatever the method: the same numbers from dp8 and rodas4
    a, b = runs
    stuck = a.stuck & (a.t < a.events[0].t)
    assert np.array_equal(a.y[stuck], b.y[stuck]) and a.events[0].t == b.events[0].t


# --------------------------------------------------------------------------- whole runs against the reference
def _scale(model, p):
    return default_atol(model, p, steady_values(p)[0], 1.0)


@pytest.fixture(scope="module")
def references():
    out = {}
    for name, model in (("lzh", load_model("lzh")), ("nonlinear", model_from_toml(NONLINEAR_AT_REST))):
        p = model.values("dry")
        out[name] = model, p, model_reference(model, p, (0.0, 0.0, 0.0), 6.0, rtol=REF_RTOL,
                                              atol=REF_RTOL * _scale(model, p))
    return out


@pytest.mark.parametrize("rtol", [1e-8, 1e-10])
@pytest.mark.parametrize("method", ["dp8", "rodas4"])
@pytest.mark.parametrize("name", ["lzh", "nonlinear"])
def test_whole_runs_stick_and_slip_at_the_reference_times(references, name, method, rtol):
    """6 s of the dry preset from rest: lzh's stuck phases in closed form, the other law's by the method."""
    model, p, ref = references[name]
    run = simulate(p, 6.0, y0=(0.0, 0.0, 0.0), rtol=rtol, method=method, n_out=61)
    assert [e.kind for e in run.events] == [k for _, k in ref.transitions] and len(run.events) >= 6
    t, t_ref = np.array([e.t for e in run.events]), np.array([t for t, _ in ref.transitions])
    assert np.max(np.abs(t - t_ref) / t_ref) <= EVENT_TOLS * rtol
    sc = _scale(model, p)
    y_ref = ref(run.t)
    assert np.max(np.abs(run.y - y_ref) / (sc + np.abs(y_ref))) <= SAMPLE_TOLS * rtol
