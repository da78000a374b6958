"""The Hopf normal form along k*(V) of any model file, against the built-in LZH engine and 50-digit mpmath."""
from __future__ import annotations

from functools import cache

import mpmath as mp
import numpy as np
import pytest
import sympy as sp

from granfric.analysis.hopf import (
    bautin_points,
    hopf_curve,
    jacobian_at,
    planar_l1_vanishes,
)
from granfric.model.catalog import load_model
from granfric.model.linear import linearize, steady_state
from granfric.model.params import ParameterError, preset


@cache
def _mp_functions(M, inertia):
    """k* roots, steady state and the tensors A, B, C (sympy.diff of the field) as mpmath functions."""
    X, f, P = M.state_symbols(inertia), list(M.field(inertia)), M.parameter_symbols
    n, st, args = len(X), steady_state(M), list(X) + list(P)
    idx = range(n)
    return dict(
        k=sp.lambdify(P, linearize(M, inertia).k_star, "mpmath"),
        steady=sp.lambdify(P, [st[x] for x in X], "mpmath"),
        A=sp.lambdify(args, [[sp.diff(fi, xj) for xj in X] for fi in f], "mpmath"),
        B=sp.lambdify(args, [[[sp.diff(f[i], X[j], X[l]) for l in idx] for j in idx] for i in idx], "mpmath"),
        C=sp.lambdify(args, [[[[sp.diff(f[i], X[j], X[l], X[r]) for r in idx] for l in idx] for j in idx]
                             for i in idx], "mpmath"))


def l1_mpmath(M, p, V, inertia, dps=50):
    """l1 at (k*(V), V) in ``dps`` digits: sympy's own derivatives of the field, mpmath's eig and LU solves.

    Shares no code with the ball route or lyapunov_core: the largest real positive k* root, the closed-form
    steady state, the tensors A, B, C by sympy.diff, Kuznetsov's Eq. (3.20) written out here.
    """
    fn, P = _mp_functions(M, inertia), M.parameter_symbols
    n = len(M.state_symbols(inertia))
    idx = range(n)
    with mp.workdps(dps):
        vals = {s.name: mp.mpf(p[s.name]) for s in P}
        vals["V"] = mp.mpf(V)
        roots = fn["k"](*vals.values())
        vals["k"] = max(mp.re(r) for r in roots if abs(mp.im(r)) <= 1e-30 * abs(r) and mp.re(r) > 0)
        at = [*fn["steady"](*vals.values()), *vals.values()]
        A, B, C = mp.matrix(fn["A"](*at)), fn["B"](*at), fn["C"](*at)
        E, EL, ER = mp.eig(A, left=True, right=True)
        jj = min((i for i in idx if mp.im(E[i]) > 0), key=lambda i: abs(mp.re(E[i])) / abs(E[i]))
        om, q = mp.im(E[jj]), ER[:, jj] / mp.norm(ER[:, jj])
        pb = EL[jj, :] / sum(EL[jj, i] * q[i] for i in idx)
        Bf = lambda u, w: mp.matrix([sum(B[i][a][b] * u[a] * w[b] for a in idx for b in idx)
                                     for i in idx])
        Cf = lambda u, w, z: mp.matrix([sum(C[i][a][b][c] * u[a] * w[b] * z[c] for a in idx
                                            for b in idx for c in idx) for i in idx])
        qb = q.apply(mp.conj)
        h20 = mp.lu_solve(2j * om * mp.eye(n) - A, Bf(q, q))
        h11 = -mp.lu_solve(A, Bf(q, qb))
        F21 = Cf(q, q, qb) + Bf(qb, h20) + 2 * Bf(q, h11)
        return mp.re(sum(pb[i] * F21[i] for i in idx) / 2) / om


@pytest.mark.parametrize("name", ["dry", "wet"])
def test_lzh_file_curve_is_the_builtin_curve(name):
    """The lzh model file through the generic route equals hopf.hopf_curve of the hand-derived model."""
    M = load_model("lzh")
    V = np.geomspace(1e-8, 1.0, 40)
    c = hopf_curve(M.values(name), V, certify="all")
    h = hopf_curve(preset(name), V, certify="all")
    np.testing.assert_array_equal(c.V, h.V)
    np.testing.assert_allclose(c.k_star, h.k_star, rtol=1e-12)
    np.testing.assert_allclose(c.omega, h.omega, rtol=1e-12)
    assert c.certified.all() and list(c.criticality) == list(h.criticality)
    assert np.all(c.l1_lo <= h.l1_hi) and np.all(h.l1_lo <= c.l1_hi)          # the enclosures overlap
    np.testing.assert_allclose(0.5 * (c.l1_lo + c.l1_hi), 0.5 * (h.l1_lo + h.l1_hi), rtol=1e-12)
    assert c.segments() == h.segments()


@pytest.mark.parametrize(("name", "expected"), [("wet", [1.79998156057e-6, 4.0836e-3]), ("dry", [3.0416e-3])])
def test_lzh_file_bautin_intervals_are_the_builtin_ones(name, expected):
    M = load_model("lzh")
    mine = bautin_points(M.values(name), 1e-8, 1.0, n=400)
    ref = bautin_points(preset(name), 1e-8, 1.0, n=400)
    assert len(mine) == len(ref) == len(expected)
    for b, r, want in zip(mine, ref, expected):
        lo, hi = b.V_interval
        assert (hi - lo) / lo <= 1e-12
        assert lo <= r.V_interval[1] and r.V_interval[0] <= hi
        assert pytest.approx(want, rel=1e-11 if want < 1e-5 else 1e-4) == b.V
        assert b.l2_enclosure[0] <= r.l2_enclosure[1] and r.l2_enclosure[0] <= b.l2_enclosure[1]
        assert np.sign(b.l2_enclosure[0]) == np.sign(b.l2_enclosure[1]) == np.sign(r.l2)


CASES = [("rate-state-ageing", True, 0.01), ("rate-state-ageing", True, 100.0), ("rate-state-slip", True, 0.01),
         ("rate-state-slip", True, 1.0), ("rate-state-two", True, 0.01),
         pytest.param("rate-state-two", False, 0.0, marks=pytest.mark.slow)]   # 4-D enclosures: the slow tier


@pytest.mark.parametrize(("name", "inertia", "m"), CASES)
def test_every_enclosure_contains_the_50_digit_value(name, inertia, m):
    M = load_model(name)
    p = M.values("lab", m=m)
    V = np.array([1e-8, 1e-6, 1e-4, 3e-3])
    c = hopf_curve(p, V, inertia=inertia, certify="all")
    assert len(c.V) == len(V) and c.certified.all()
    for Vi, lo, hi, label in zip(c.V, c.l1_lo, c.l1_hi, c.criticality):
        ref = l1_mpmath(M, p, Vi, inertia)
        assert mp.mpf(lo) <= ref <= mp.mpf(hi), (Vi, lo, hi, ref)
        assert label == ("subcritical" if ref > 0 else "supercritical")
        assert hi - lo <= 1e-6 * abs(ref)


@pytest.mark.parametrize("name", ["rate-state-ageing", "rate-state-slip", "lzh"])
def test_quasistatic_one_state_laws_have_l1_zero_by_derivation(name):
    """The symbolic reduction proves l1 = 0 along the quasi-static curve; 50 digits see zero too."""
    M = load_model(name)
    assert planar_l1_vanishes(M) and not planar_l1_vanishes(M, inertia=True)
    p = M.values("lab" if name != "lzh" else "dry")
    c = hopf_curve(p, [1e-6, 1e-4], inertia=False)
    assert set(c.criticality) == {"degenerate"} and c.degenerate_reason and np.all(c.l1 == 0.0)
    assert bautin_points(p, 1e-8, 1e-2, inertia=False) == []
    if name != "lzh":
        for Vi in c.V:
            inertial = l1_mpmath(M, p, Vi, True)            # m = 0.01: l1 of order 1e-10 .. 1e-6
            assert abs(l1_mpmath(M, p, Vi, False)) < 1e-30 * abs(inertial)


def _reduced_l1(M, p, V, m):
    """The inertial l1 at mass m, rescaled to the quasi-static state: l1 |(q_s, q_q)|^-2 for unit q."""
    pm = p.replace(m=m)
    c = hopf_curve(pm, [V])
    J = jacobian_at(pm.replace(V=V, k=float(c.k_star[0])), True)
    lam, vec = np.linalg.eig(J)
    q = vec[:, np.argmax(lam.imag)]
    q = q / np.linalg.norm(q)
    return float(c.l1[0]) / np.linalg.norm(np.delete(q, 1)) ** 2


@pytest.mark.parametrize("name", ["rate-state-two", "rate-state-ageing", "rate-state-slip"])
def test_inertial_curve_tends_to_the_quasistatic_one_as_m_goes_to_0(name):
    """On the slow manifold v = v(s, q) the normal form is the quasi-static one, up to the scale of q."""
    M = load_model(name)
    p, V = M.values("lab"), 2e-5
    qs = hopf_curve(p, [V], inertia=False)
    small = [hopf_curve(p.replace(m=m), [V]) for m in (1e-6, 1e-8)]
    for c in small:
        assert c.k_star[0] == pytest.approx(qs.k_star[0], rel=1e-5)
        assert c.omega[0] == pytest.approx(qs.omega[0], rel=1e-5)
    r6, r8 = _reduced_l1(M, p, V, 1e-6), _reduced_l1(M, p, V, 1e-8)
    if qs.degenerate_reason is None:
        assert abs(r8 / float(qs.l1[0]) - 1) < 1e-3 and abs(r8 - qs.l1[0]) < abs(r6 - qs.l1[0])
    else:                                               # l1 = 0 in the limit: the inertial l1 is O(m)
        assert abs(r8) < 2e-2 * abs(r6)


def test_bad_arguments():
    M = load_model("rate-state-ageing")
    p = M.values("lab")
    with pytest.raises(ParameterError):
        hopf_curve(p, [1e-6], certify="sometimes")
    with pytest.raises(ParameterError):
        hopf_curve(p, [-1e-6])
    with pytest.raises(ParameterError):
        hopf_curve(p.replace(m=0.0), [1e-6], inertia=True)
    with pytest.raises(ParameterError):
        bautin_points(p, 1e-2, 1e-6)
