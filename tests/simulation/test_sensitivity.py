"""The state transition matrix of the hybrid flow (flow_sensitivity) against independent routes.

* its final state against ``simulate(..., method="dp8")``;
* its matrix against central finite differences of ``simulate``'s final states (Richardson
  extrapolated), column by column, on a smooth run and on a run with stick and slip events;
* the saltation matrices' defining property ``S f- = f+`` and the zero v row after a stick;
* without the saltations (the stuck pieces taken as the flow of the stuck field, v conserved)
  the matrix of the event run disagrees with the differences.
"""
from __future__ import annotations

import numpy as np
import pytest

from granfric import preset, simulate
from granfric.model.params import ParameterError
from granfric.simulation.kernels import kernels_for
from granfric.simulation.sensitivity import flow_sensitivity
from granfric.simulation.state import fixed_point_state
from granfric.simulation.stiffness import compacted_threshold

#: tolerance of the reference runs of the finite differences
RTOL_FD = 1e-13
#: agreement of a finite-difference column with the matrix, relative to the column's largest scaled
#: entry c (entries scaled by (F_0/k, V, z_m), perturbations d relative to that scale).  The
#: Richardson combination (4 D(d) - D(2 d))/3 of central differences leaves a truncation O(d^4) and
#: a noise e / (2 d c), e the difference between the global errors of the two perturbed runs.
#: Events run, d = 1e-6: the raw O(d^2) term is 4e-5 (s column: the stuck time moves with s0), so
#: the O(d^4) rest is ~1e-9; e <= 1e-13 x 100 (RTOL_FD, amplified over the run) = 1e-11 and c >= 0.5
#: give a noise <= 1e-5.  Smooth run (near the fixed point, nearly linear), d = 1e-4: c = 4e-3 in the
#: v column, e <= 1e-11 gives <= 1.3e-5.  Hence FD_TOL = 1e-5 (observed: <= 3e-7)
FD_TOL = 1e-5


def _final(p, y0, t_end, rtol=RTOL_FD):
    r = simulate(p, t_end, y0=tuple(float(x) for x in y0), method="dp8", rtol=rtol)
    return np.array([r.s[-1], r.v[-1], r.z[-1]]), [k for _, k in r.transitions]


def _scale(p):
    """Scale of (s, v, z): (F_0/k, V, z_m), the default atol / rtol."""
    return np.array([compacted_threshold(p) / p.k, p.V, p.z_m])


def _fd_stm(p, y0, t_end, rel, columns=(0, 1, 2)):
    """Central differences of the final state w.r.t. y0_j, Richardson extrapolated (NaN in the other columns)."""
    sc = _scale(p)
    J = np.full((3, 3), np.nan)
    ref = _final(p, y0, t_end)[1]
    for j in columns:
        cols = []
        for d in (rel * sc[j], 2 * rel * sc[j]):
            yp, ym = np.array(y0, float), np.array(y0, float)
            yp[j] += d
            ym[j] -= d
            fp, ep = _final(p, yp, t_end)
            fm, em = _final(p, ym, t_end)
            assert ep == ref and em == ref  # the perturbations keep the event sequence
            cols.append((fp - fm) / (2 * d))
        J[:, j] = (4 * cols[0] - cols[1]) / 3
    return J


def _column_errors(p, A, B, columns=(0, 1, 2)):
    """Largest scaled difference per column, relative to the column's largest scaled entry of A."""
    sc = _scale(p)
    As = A * sc[None, :] / sc[:, None]
    Bs = B * sc[None, :] / sc[:, None]
    return np.array([np.max(np.abs(As[:, j] - Bs[:, j])) / np.max(np.abs(As[:, j])) for j in columns])


def _smooth_case():
    p = preset("dry").replace(k=2000.0)
    y0 = np.array(fixed_point_state(p)) * np.array([1.0, 1.01, 1.0])
    return p, y0, 0.05, 1e-4


def _event_case():
    p = preset("dry").replace(k=135.0)
    y0 = np.array(fixed_point_state(p))
    y0[1] *= 1.5
    return p, y0, 3.2, 1e-6  # ~1.7 periods of ~1.9 s: stick, slip, stick, slip, ends sliding


@pytest.fixture(scope="module")
def event_run():
    p, y0, t_end, rel = _event_case()
    return p, y0, t_end, rel, flow_sensitivity(p, y0, t_end, rtol=1e-12)


@pytest.mark.parametrize("case", [_smooth_case, _event_case], ids=["smooth", "events"])
def test_final_state_matches_simulate(case):
    p, y0, t_end, _ = case()
    fs = flow_sensitivity(p, y0, t_end, rtol=1e-12)
    ref, kinds = _final(p, y0, t_end, rtol=1e-12)
    assert [k for _, k in fs.events] == kinds
    err = np.abs(fs.y - ref) / (np.array(fs.stats["atol"]) + 1e-12 * np.abs(ref))
    assert np.max(err) * 1e-12 <= 1e-9  # relative to the scale atol/rtol + |y|
    assert fs.stats["n_steps"] > 0 and fs.stats["n_rhs"] > 0


def test_stm_smooth_against_finite_differences():
    p, y0, t_end, rel = _smooth_case()
    fs = flow_sensitivity(p, y0, t_end, rtol=1e-12)
    assert fs.events == [] and fs.saltations == []
    err = _column_errors(p, fs.stm, _fd_stm(p, y0, t_end, rel))
    assert np.all(err < FD_TOL), err


def test_stm_events_against_finite_differences(event_run):
    p, y0, t_end, rel, fs = event_run
    assert [k for _, k in fs.events] == ["stick", "slip", "stick", "slip"]
    fd = _fd_stm(p, y0, t_end, rel)
    err = _column_errors(p, fs.stm, fd)
    assert np.all(err < FD_TOL), err
    # the composition of the pieces and the saltations is the returned matrix
    P = fs.pieces[0]
    for S, Q in zip(fs.saltations, fs.pieces[1:], strict=True):
        P = Q @ S @ P
    np.testing.assert_allclose(P, fs.stm, rtol=1e-12, atol=1e-12 * np.max(np.abs(fs.stm)))


def _fields(p, y):
    """Sliding field at y and stuck field (V, 0, G(s, 0, z)) at (s, z), from the compiled kernels."""
    K = kernels_for()
    par = K.coef(K.pack(p))
    coupled = bool(p.A != 0)
    f_slide = np.array(K.rhs(par, False, coupled, p.V, y[0], y[1], y[2]))
    f_stuck = np.array([p.V, 0.0, K.rhs(par, False, coupled, p.V, y[0], 0.0, y[2])[2]])
    return f_slide, f_stuck


def test_saltation_matrices(event_run):
    p, _, _, _, fs = event_run
    P = np.eye(3)
    for (_, kind), y, S, Q in zip(fs.events, fs.event_states, fs.saltations, fs.pieces[:-1], strict=True):
        f_slide, f_stuck = _fields(p, y)
        f_minus, f_plus = (f_slide, f_stuck) if kind == "stick" else (f_stuck, f_slide)
        np.testing.assert_allclose(S @ f_minus, f_plus, rtol=1e-12, atol=1e-12 * np.abs(f_minus).max())
        P = S @ (Q @ P)
        if kind == "stick":
            assert np.all(P[1] == 0.0) and np.all(S[1] == 0.0)
            assert abs(y[1]) <= 1e-13 * p.V  # the located v = 0
        else:
            np.testing.assert_allclose(S, np.eye(3), atol=1e-9)  # the fields agree at g = 0


def test_saltations_matter(event_run):
    """The stuck pieces as the flow of the stuck field (v conserved): right with the saltations only."""
    p, y0, t_end, rel, fs = event_run
    fd = _fd_stm(p, y0, t_end, rel)
    with_s, without_s = fs.pieces[0], fs.pieces[0]
    for (_, kind), S, Q in zip(fs.events, fs.saltations, fs.pieces[1:], strict=True):
        Qf = Q.copy()
        if kind == "stick":  # the piece after a stick is stuck: the stuck field keeps dv
            assert np.all(Q[1] == 0.0) and np.all(Q[:, 1] == 0.0)
            Qf[1, 1] = 1.0
        with_s = Qf @ S @ with_s
        without_s = Qf @ without_s
    np.testing.assert_allclose(with_s, fs.stm, rtol=1e-12, atol=1e-12 * np.max(np.abs(fs.stm)))
    err = _column_errors(p, fs.stm, without_s)
    assert np.max(err) > 1e3 * FD_TOL, err
    assert np.max(_column_errors(p, without_s, fd)) > 1e3 * FD_TOL


def test_stuck_start():
    """A stuck start: the v column is 0, the others match the differences (s, z perturbed).

    The z column is small (c ~ 5e-5: the stuck relaxation forgets z0), so d = 1e-4 against the noise.
    """
    p = preset("dry").replace(k=135.0)
    y0 = np.array([0.3 * compacted_threshold(p) / p.k, 0.0, 0.5 * p.z_m])
    t_end = 1.5
    fs = flow_sensitivity(p, y0, t_end, rtol=1e-12)
    assert fs.events[0][1] == "slip"
    assert np.all(fs.stm[:, 1] == 0.0)
    err = _column_errors(p, fs.stm, _fd_stm(p, y0, t_end, 1e-4, columns=(0, 2)), columns=(0, 2))
    assert np.all(err < FD_TOL), err


@pytest.mark.parametrize("kw, match", [
    (dict(t_end=0.0), "t_end"),
    (dict(t_end=float("inf")), "t_end"),
    (dict(y0=(1e-5, -1e-6, 1e-6)), "v >= 0"),
    (dict(y0=(1e-5, 1e-6)), "y0"),
    (dict(m=0.0), "inertial"),
])
def test_invalid_inputs(kw, match):
    p = preset("dry")
    if "m" in kw:
        p = p.replace(m=kw["m"])
    with pytest.raises(ParameterError, match=match):
        flow_sensitivity(p, kw.get("y0", (1e-5, 1e-4, 1e-6)), kw.get("t_end", 1.0))
