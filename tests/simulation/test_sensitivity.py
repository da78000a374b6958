"""Sensitivities of the paper's model on the engine (``model_sensitivity`` of ``lzh`` at a ``Params``) against
independent routes.

* the final state of the augmented run against the plain run of another stepper (radau5);
* ``Phi = dy(t)/dy(0)`` against central finite differences of the engine's own final states (Richardson
  extrapolated), column by column: a smooth run, a run across one stick, a run with stick and slip events,
  a stuck start; on the event run ``S = dy(t)/dp`` in nu, beta, k the same way;
* Liouville's formula on a sliding run: ``det Phi = exp(int tr J dt)``, the trace from the sympy field;
* at each event the jump ``Phi+ = M Phi-``, the saltation matrix ``M`` built here from the sympy fields and the
  release function's gradient, the ``v`` row 0 after a stick;
* with the jumps switched off (the stuck pieces then the flow of the field at rest, ``dv`` conserved) the matrix
  of the event run disagrees with the differences;
* invalid arguments refused.
"""
from __future__ import annotations

import numpy as np
import pytest
import sympy as sp
from scipy.integrate import simpson

from granfric import preset, simulate
from granfric.model.params import ParameterError
from granfric.simulation.engine import sensitivity as engine_sensitivity
from granfric.simulation.engine.sensitivity import model_sensitivity
from granfric.simulation.state import fixed_point_state

#: tolerance of the sensitivity runs
RTOL = 1e-12
#: tolerance of the reference runs of the finite differences
RTOL_FD = 1e-13
#: agreement of a finite-difference column with the matrix, relative to the column's largest scaled
#: entry c (entries scaled by the run's atol/rtol = (|s_ss|, V, z_m), perturbations d relative to that
#: scale).  The Richardson combination (4 D(d) - D(2 d))/3 of central differences leaves a truncation
#: O(d^4) and a noise e / (2 d c), e the difference between the global errors of the two perturbed runs.
#: Events run, d = 1e-6: the raw O(d^2) term is 4e-5 (s column: the stuck time moves with s0), so the
#: O(d^4) rest is ~1e-9; e <= 1e-13 x 100 (RTOL_FD, amplified over the run) = 1e-11 and c >= 0.5 give a
#: noise <= 1e-5.  Smooth run (near the fixed point, nearly linear), d = 1e-4: c = 4e-3 in the v column,
#: e <= 1e-11 gives <= 1.3e-5.  Hence FD_TOL = 1e-5
FD_TOL = 1e-5
#: the differences in the parameters (nu, beta, k) of the event run
PARAMS = ("nu", "beta", "k")


def _run(p, y0, t_end, params=(), **kw):
    return model_sensitivity(p.model, p, t_end, params=params, y0=y0, method="dp8", rtol=RTOL, **kw)


def _final(p, y0, t_end, method="dp8", rtol=RTOL_FD):
    r = simulate(p, t_end, y0=tuple(float(x) for x in y0), method=method, rtol=rtol)
    return r.y[-1], [e.kind for e in r.events]


def _scale(r):
    """Scale of (s, v, z): the run's atol/rtol, (|s_ss|, V, z_m)."""
    return r.atol[:3] / r.rtol


def _richardson(f, x0, d):
    """(4 D(d) - D(2 d))/3 of the central differences D(h) = (f(x0 + h) - f(x0 - h))/(2 h)."""
    cols = [(f(x0 + h) - f(x0 - h)) / (2 * h) for h in (d, 2 * d)]
    return (4 * cols[0] - cols[1]) / 3


def _fd_stm(p, y0, t_end, sc, rel, columns=(0, 1, 2)):
    """Central differences of the final state w.r.t. y0_j, Richardson extrapolated (NaN in the other columns)."""
    J = np.full((3, 3), np.nan)
    ref = _final(p, y0, t_end)[1]

    def end(j):
        def f(x):
            y = np.array(y0, float)
            y[j] = x
            yf, kinds = _final(p, y, t_end)
            assert kinds == ref  # the perturbations keep the event sequence
            return yf
        return f

    for j in columns:
        J[:, j] = _richardson(end(j), float(y0[j]), rel * sc[j])
    return J


def _fd_params(p, y0, t_end, names, rel):
    """Central differences of the final state in each parameter (step ``rel`` relative), Richardson extrapolated."""
    ref = _final(p, y0, t_end)[1]

    def end(name):
        def f(x):
            yf, kinds = _final(p.replace(**{name: x}), y0, t_end)
            assert kinds == ref
            return yf
        return f

    return np.array([_richardson(end(q), p[q], rel * p[q]) for q in names]).T


def _column_errors(sc_rows, sc_cols, A, B, columns=None):
    """Largest scaled difference per column, relative to the column's largest scaled entry of A."""
    As = A * sc_cols[None, :] / sc_rows[:, None]
    Bs = B * sc_cols[None, :] / sc_rows[:, None]
    columns = range(A.shape[1]) if columns is None else columns
    return np.array([np.max(np.abs(As[:, j] - Bs[:, j])) / np.max(np.abs(As[:, j])) for j in columns])


def _smooth_case():
    p = preset("dry").replace(k=2000.0)
    y0 = np.array(fixed_point_state(p)) * np.array([1.0, 1.01, 1.0])
    return p, y0, 0.05, 1e-4


def _event_case(t_end=3.2):
    p = preset("dry").replace(k=135.0)
    y0 = np.array(fixed_point_state(p))
    y0[1] *= 1.5
    return p, y0, t_end, 1e-6  # ~1.7 periods of ~1.9 s: stick, slip, stick, slip, ends sliding


@pytest.fixture(scope="module")
def event_run():
    p, y0, t_end, rel = _event_case()
    return p, y0, t_end, rel, _run(p, y0, t_end, params=PARAMS)


@pytest.mark.parametrize("case", [_smooth_case, _event_case], ids=["smooth", "events"])
def test_final_state_matches_another_stepper(case):
    """The augmented run's state against the plain radau5 run: within 1e-9 of the scale atol/rtol + |y|."""
    p, y0, t_end, _ = case()
    r = _run(p, y0, t_end)
    ref, kinds = _final(p, y0, t_end, method="radau5", rtol=RTOL)
    assert [e.kind for e in r.events] == kinds
    err = np.abs(r.y[-1] - ref) / (_scale(r) + np.abs(ref))
    print("final state", err)
    assert np.max(err) <= 1e-9
    assert r.n_steps > 0 and r.n_rhs > 0


def test_stm_smooth_against_finite_differences():
    p, y0, t_end, rel = _smooth_case()
    r = _run(p, y0, t_end)
    assert r.events == ()
    sc = _scale(r)
    err = _column_errors(sc, sc, r.Phi[-1], _fd_stm(p, y0, t_end, sc, rel))
    print("smooth Phi", err)
    assert np.all(err < FD_TOL), err


def test_stm_across_a_stick_against_finite_differences():
    """One stick and the stuck phase after it: the saltation zeroes the v row, the differences agree."""
    p, y0, _, rel = _event_case()
    t_end = 1.0
    r = _run(p, y0, t_end)
    assert [e.kind for e in r.events] == ["stick"]
    assert np.all(r.Phi[-1][1] == 0.0)
    sc = _scale(r)
    err = _column_errors(sc, sc, r.Phi[-1], _fd_stm(p, y0, t_end, sc, rel))
    print("across a stick Phi", err)
    assert np.all(err < FD_TOL), err


def test_stm_and_parameters_events_against_finite_differences(event_run):
    p, y0, t_end, rel, r = event_run
    assert [e.kind for e in r.events] == ["stick", "slip", "stick", "slip"]
    sc = _scale(r)
    err = _column_errors(sc, sc, r.Phi[-1], _fd_stm(p, y0, t_end, sc, rel))
    ps = np.array([p[q] for q in PARAMS])
    err_s = _column_errors(sc, ps, r.S[-1], _fd_params(p, y0, t_end, PARAMS, rel))
    print("events Phi", err, "S", err_s)
    assert np.all(err < FD_TOL), err
    assert np.all(err_s < FD_TOL), err_s


def _sympy_fields(p):
    """The sliding field, the field at rest, the trace of the sliding Jacobian and the release gradient of the
    model of ``p``, as numpy functions of (s, v, z) (the field at rest and the gradient ignore v)."""
    m = p.model
    ys = m.state_symbols(True)
    values = {m.symbols[q]: p[q] for q in m.parameter_names}
    f = sp.Matrix(m.field(True))
    rest = sp.Matrix([m.symbols["V"], 0, *(g.subs(m.symbols["v"], 0) for g in m.evolution)])
    g = m.symbols["k"] * m.symbols["s"] - m.static_friction()
    trace = sum(sp.diff(f[i], y) for i, y in enumerate(ys))
    grad = sp.Matrix([sp.diff(g, y) for y in ys])

    def lam(e):
        fn = sp.lambdify(ys, e.xreplace(values), "numpy")
        return lambda y: np.array(fn(*y), dtype=float).ravel()

    return lam(f), lam(rest), lam(sp.Matrix([trace])), lam(grad)


def test_liouville_on_sliding():
    """Along a sliding run, log det Phi(t) = int_0^t tr J(y) dt: the trace from the sympy Jacobian at the sampled
    states, Simpson's rule on the grid (its error, from the half grid, far below the bound).

    The run lasts 1 ms, about 4 relaxation times m/(dF/dv) of v (tr J ~ -3.8e3 1/s): longer, det Phi falls to the
    absolute tolerance of Phi_vv and log det Phi measures the tolerance.  The bound is the tolerance's own:
    the first-order error of log det, sum_ij |Phi^-1_ji| (atol_ij + rtol |Phi_ij|), times 100 for the global
    error's amplification (as FD_TOL).
    """
    p, y0, _, _ = _event_case()
    t = np.linspace(0.0, 1e-3, 2001)
    r = _run(p, y0, t[-1], t_eval=t)
    assert r.events == ()
    _, _, trace, _ = _sympy_fields(p)
    tr = np.array([trace(y)[0] for y in r.y])
    ks = np.arange(100, t.size, 100)
    integral = np.array([simpson(tr[:k + 1], x=t[:k + 1]) for k in ks])
    half = np.array([simpson(tr[:k + 1:2], x=t[:k + 1:2]) for k in ks])
    logdet = np.array([np.log(np.linalg.det(r.Phi[k])) for k in ks])
    atol_phi = r.atol[3:12].reshape(3, 3)
    bound = np.array([100 * np.sum(np.abs(np.linalg.inv(r.Phi[k]).T) * (atol_phi + r.rtol * np.abs(r.Phi[k])))
                      for k in ks])
    err, quad = np.abs(logdet - integral), np.abs(integral - half)
    print("Liouville", err.max(), "bound", bound.min(), "quadrature", quad.max(), "int tr J", integral[-1])
    assert integral[-1] < -3.0
    assert np.all(quad < 1e-3 * bound) and np.all(err < bound)


def test_jumps_are_the_saltation_matrices(event_run):
    """Each event has a sample before and after its jump: ``Phi+ = M Phi-`` with ``M = I + (f+ - f-) w^T /
    (w . f-)`` built here (``M f- = f+``), ``w = e_v`` at a stick, ``grad(k s - F(z, 0))`` at a release; a
    stick's ``v`` row is 0 and its located v is 0 to the rounding of the located time.

    ``Phi+`` against ``M Phi-`` to 1e-10 of each scaled column: at a release the ``v`` row of ``M`` is
    ``(g/m) w^T / (w . f-)``, ``g = 0`` only to its rounding (``eps k s``), which the engine's and sympy's
    evaluations of ``g`` do not share (divided by the small rate ``w . f-``)."""
    p, _, _, _, r = event_run
    slide, rest, _, grad = _sympy_fields(p)
    sc = _scale(r)
    for e in r.events:
        i = int(np.flatnonzero(r.t == e.t)[0])
        assert r.t[i + 1] == e.t and np.array_equal(r.y[i + 1], e.y)
        y = e.y
        if e.kind == "stick":
            f_minus, f_plus, w = slide(y), rest(y), np.array([0.0, 1.0, 0.0])
        else:
            f_minus, f_plus, w = rest(y), slide(y), grad(y)
        M = np.eye(3) + np.outer(f_plus - f_minus, w) / (w @ f_minus)
        assert np.allclose(M @ f_minus, f_plus, rtol=1e-12, atol=1e-12 * np.abs(f_minus).max())
        err = _column_errors(sc, sc, r.Phi[i + 1], M @ r.Phi[i])
        print(e.kind, "Phi+ - M Phi-", err)
        assert np.all(err < 1e-10), err
        if e.kind == "stick":
            assert np.all(r.Phi[i + 1][1] == 0.0) and np.all(r.S[i + 1][1] == 0.0)
            assert abs(e.residual) <= 8 * np.finfo(float).eps * e.t * abs(slide(y)[1])
        else:
            np.testing.assert_allclose(M, np.eye(3), atol=1e-9)  # the fields agree at g = 0


def test_saltations_matter(event_run, monkeypatch):
    """The run without the jumps (the driver's own reset of v only: after a stick the field at rest carries dv
    on) disagrees with the matrix with the jumps and with the differences."""
    p, y0, t_end, rel, r = event_run
    run = engine_sensitivity.driver.run
    monkeypatch.setattr(engine_sensitivity.driver, "run", lambda *a, **kw: run(*a, **{**kw, "jump": None}))
    without = _run(p, y0, t_end)
    assert [e.kind for e in without.events] == [e.kind for e in r.events]
    sc = _scale(r)
    fd = _fd_stm(p, y0, t_end, sc, rel)
    err = _column_errors(sc, sc, r.Phi[-1], without.Phi[-1])
    print("without the jumps", err, _column_errors(sc, sc, without.Phi[-1], fd))
    assert np.max(err) > 1e3 * FD_TOL, err
    assert np.max(_column_errors(sc, sc, without.Phi[-1], fd)) > 1e3 * FD_TOL


def test_stuck_start():
    """A stuck start: the v column is 0, the others match the differences (s, z perturbed).

    The z column is small (c ~ 5e-5: the stuck relaxation forgets z0), so d = 1e-4 against the noise.
    """
    p = preset("dry").replace(k=135.0)
    r0 = _run(p, None, 0.1)           # the scales only
    sc = _scale(r0)
    y0 = np.array([0.3 * sc[0], 0.0, 0.5 * p.z_m])
    t_end = 1.5
    r = _run(p, y0, t_end)
    assert r.events[0].kind == "slip" and r.stuck[0]
    assert np.all(r.Phi[-1][:, 1] == 0.0)
    err = _column_errors(sc, sc, r.Phi[-1], _fd_stm(p, y0, t_end, sc, 1e-4, columns=(0, 2)), columns=(0, 2))
    print("stuck start Phi", err)
    assert np.all(err < FD_TOL), err


@pytest.mark.parametrize("kw, match", [
    (dict(t_end=0.0), "t_end"),
    (dict(t_end=float("inf")), "t_end"),
    (dict(y0=(1e-5, -1e-6, 1e-6)), "v >= 0"),
    (dict(y0=(1e-5, 1e-6)), "y0"),
    (dict(m=0.0), "inertia"),
])
def test_invalid_inputs(kw, match):
    p = preset("dry")
    if "m" in kw:
        p = p.replace(m=kw["m"])
    with pytest.raises(ParameterError, match=match):
        model_sensitivity(p.model, p, kw.get("t_end", 1.0), y0=kw.get("y0", (1e-5, 1e-4, 1e-6)))
