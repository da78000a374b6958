"""Independent reference for the first Lyapunov coefficient, shared by the analysis tests.

The Guckenheimer-Holmes planar formula (GH 1983, Eq. 3.4.11) applied after an
explicit reduction to the centre manifold: a route that shares nothing with the
projection formulas of :mod:`granfric.analysis.normal_form`.
"""
from __future__ import annotations

import numpy as np
import sympy as sp


def gh_coefficient(F, G, u1, u2, omega):
    """GH (3.4.11): a for u1' = -w u2 + F, u2' = w u1 + G (F, G at least quadratic)."""
    d = lambda e_, *v: sp.diff(e_, *v).subs({u1: 0, u2: 0})
    return (sp.Rational(1, 16) * (d(F, u1, 3) + d(F, u1, u2, u2) + d(G, u1, u1, u2) + d(G, u2, 3))
            + (d(F, u1, u2) * (d(F, u1, 2) + d(F, u2, 2)) - d(G, u1, u2) * (d(G, u1, 2) + d(G, u2, 2))
               - d(F, u1, 2) * d(G, u1, 2) + d(F, u2, 2) * d(G, u2, 2)) / (16 * omega))


def gh_centre_manifold_l1(field, state, x0):
    """l1 by explicit reduction: eigenbasis, quadratic centre manifold, GH formula.

    Handles planar fields and 3-D fields with one extra real eigenvalue.  The
    result is converted to the engine's normalisation: if x = x0 + T u with
    T = [Re v, -Im v, ...], then z = u1 + i u2 corresponds to the eigenvector
    v/2, so l1 = a / (w |v/2|^2).
    """
    n = len(state)
    sub0 = dict(zip(state, x0))
    J = np.array(sp.Matrix(field).jacobian(state).subs(sub0), dtype=float)
    lam, V = np.linalg.eig(J)
    j = int(np.argmax(lam.imag))
    omega = float(lam[j].imag)
    v = V[:, j]
    cols = [v.real, -v.imag]
    if n == 3:
        k3 = next(i for i in range(3) if abs(lam[i].imag) < 1e-12)
        lam3 = float(lam[k3].real)
        cols.append(V[:, k3].real)
    T = np.column_stack(cols)
    Ti = sp.Matrix(np.linalg.inv(T))
    u1, u2, ww = sp.symbols("u1 u2 ww", real=True)
    us = [u1, u2, ww][:n]
    X = sp.Matrix(x0) + sp.Matrix(T) * sp.Matrix(us)
    Ut = Ti * sp.Matrix([fi.subs(dict(zip(state, X)), simultaneous=True) for fi in field])
    Ut = [sp.expand(e_) for e_ in Ut]
    if n == 3:
        c20, c11, c02 = sp.symbols("c20 c11 c02")
        h = c20 * u1**2 + c11 * u1 * u2 + c02 * u2**2
        W = Ut[2]
        W2 = sum(sp.diff(W, a_, b_).subs({u1: 0, u2: 0, ww: 0}) * a_ * b_ / 2
                 for a_ in (u1, u2) for b_ in (u1, u2))
        inv = sp.expand(lam3 * h + W2 - (sp.diff(h, u1) * (-omega * u2) + sp.diff(h, u2) * (omega * u1)))
        sol = sp.solve([inv.coeff(u1, 2).coeff(u2, 0), inv.coeff(u1, 1).coeff(u2, 1),
                        inv.coeff(u1, 0).coeff(u2, 2)], [c20, c11, c02])
        hs = h.subs(sol)
        Ut = [sp.expand(Ut[0].subs(ww, hs)), sp.expand(Ut[1].subs(ww, hs))]
    F = Ut[0] + omega * u2
    G = Ut[1] - omega * u1
    a = float(gh_coefficient(F, G, u1, u2, omega))
    return a / (omega * (np.linalg.norm(v) / 2) ** 2)
