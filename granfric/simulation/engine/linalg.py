"""Dense linear algebra of the implicit steppers, in plain loops numba compiles once for every stepper.

:func:`lu_factor` and :func:`lu_solve` (partial pivoting, in place) serve rodas4's step matrix, radau5's
real and complex matrices and the exact flow of an affine field at rest; :func:`lu_solve_scaled` is
:func:`lu_solve` multiplying by the pivots' reciprocals (:func:`inverse_diagonal`), rodas4's solve of a plain
state; :func:`block_solve` solves an augmented system by its block structure.  Nothing here is compiled at
import, so a run compiles only the steppers it calls.

Augmented systems
-----------------
The augmented state ``Y = (y, Phi, S)`` of the variational equations
(:mod:`granfric.simulation.engine.variational`; ``y`` of ``n_y`` entries,
``Phi`` ``n_y x n_y`` and ``S`` ``n_y x n_p`` row-major after it) has a block
lower triangular ``dF/dY``: each column ``j`` of ``Phi`` (entries
``n_y + j + i n_y``) and of ``S`` (``n_y + n_y^2 + j + i n_p``) is coupled
among itself by the model's own ``J`` (the ``y`` block of ``dF/dY``) and
to ``y`` only (the first ``n_y`` columns of its rows).  So
``M = d I - dF/dY`` is solved by one LU of the ``n_y x n_y`` block
``d I - J``: ``x_y`` first, then each of the ``n_y + n_p`` columns after
moving its coupling ``dF/dY[rows, :n_y] x_y`` to the right-hand side:
``n_y^3/3`` for the factorisation and ``(1 + n_y + n_p)`` small solves,
instead of ``N^3/3`` (``N = n_y (1 + n_y + n_p)``).  The same holds for
radau5's complex matrix, block by block (:func:`block_solve` with ``m = 2``).
Measured (interleaved with the full LU, the same steps, results within
6e-13): ``bench_sensitivity``'s ageing case (4 parameters, rtol 1e-10),
sensitivity run / plain run radau5 14.7 -> 5.1, rodas4 5.5 -> 3.1; the
fit's ``Experiment.friction_jacobian`` on the synthetic step (5
parameters) radau5 77 -> 9.1, rodas4 15.7 -> 6.3 plain runs.

The convention (:func:`block_atol`, and
:func:`~granfric.simulation.engine.signatures.block_structure` to read it) is an
``atol`` of ``N + 1`` entries, the last ``n_y``; the driver reads it and
passes ``n_y`` to every stepper as ``nb`` (0 without it), which the block
steppers use and the others ignore.  Every stepper and the driver read
``atol[j]`` for ``j < N`` only, so the extra entry changes nothing else; a
rodas4 block kernel given an ``atol`` of ``N`` entries (or an impossible
``n_y``) factorises the full matrix, as the plain rodas4 kernel does.  The
structure rides with the tolerances because both are per run and set by
the one caller that knows it (:mod:`~granfric.simulation.engine.sensitivity`),
which selects the block steppers by name (``driver.BLOCK_STEPPERS``).
"""
from __future__ import annotations

import numpy as np
from numba import njit

__all__ = ["block_atol", "block_solve", "inverse_diagonal", "lu_factor", "lu_solve", "lu_solve_scaled"]


@njit(cache=True, error_model="numpy", inline="always")
def lu_factor(a, piv, n):
    """LU factorisation in place of the leading ``n x n`` block of ``a``, partial pivoting (pivots in ``piv``)."""
    for k in range(n):
        p = k
        big = abs(a[k, k])
        for i in range(k + 1, n):
            if abs(a[i, k]) > big:
                big = abs(a[i, k])
                p = i
        piv[k] = p
        if p != k:
            for j in range(n):
                a[k, j], a[p, j] = a[p, j], a[k, j]
        d = a[k, k]
        if d == 0.0:
            continue
        for i in range(k + 1, n):
            a[i, k] /= d
            f = a[i, k]
            if f != 0.0:
                for j in range(k + 1, n):
                    a[i, j] -= f * a[k, j]


@njit(cache=True, error_model="numpy", inline="always")
def _substitute(a, piv, b, n, rd, scaled):
    """:func:`lu_solve` (``scaled`` False) or :func:`lu_solve_scaled` (True, ``rd`` the diagonal's reciprocals)."""
    for k in range(n):
        p = int(piv[k])
        if p != k:
            b[k], b[p] = b[p], b[k]
    for i in range(n):
        acc = b[i]
        for j in range(i):
            acc -= a[i, j] * b[j]
        b[i] = acc
    for i in range(n - 1, -1, -1):
        acc = b[i]
        for j in range(i + 1, n):
            acc -= a[i, j] * b[j]
        b[i] = acc * rd[i] if scaled else acc / a[i, i]


@njit(cache=True, error_model="numpy", inline="always")
def lu_solve(a, piv, b, n):
    """Solve ``A x = b`` in place in ``b`` with the factors of :func:`lu_factor`."""
    _substitute(a, piv, b, n, piv, False)


@njit(cache=True, error_model="numpy", inline="always")
def inverse_diagonal(a, rd, n):
    """``rd[i] = 1 / a[i, i]`` for ``i < n``: the reciprocals of the pivots of :func:`lu_factor`'s ``U``."""
    for i in range(n):
        rd[i] = 1.0 / a[i, i]


@njit(cache=True, error_model="numpy", inline="always")
def lu_solve_scaled(a, piv, rd, b, n):
    """:func:`lu_solve` with the pivots' reciprocals ``rd`` of :func:`inverse_diagonal`: the back substitution
    multiplies by them instead of dividing by the pivots (``n`` divisions per solve fewer, on the solve's chain of
    dependent operations; the result equal to :func:`lu_solve`'s to one rounding per component)."""
    _substitute(a, piv, b, n, rd, True)


def block_atol(atol: np.ndarray, n_y: int) -> np.ndarray:
    """``atol`` of an augmented state (``N`` entries) with its structure appended: ``N + 1`` entries, the last
    ``n_y`` (the convention of the module docstring)."""
    atol = np.asarray(atol, dtype=float).ravel()
    return np.concatenate([atol, [float(n_y)]])


@njit(cache=True, error_model="numpy", inline="always")
def block_solve(A, piv, Jf, b, tmp, N, nb, m):
    """Solve ``M x = b`` in place in ``b`` (``m N`` entries), ``M`` the matrix whose factors ``A``, ``piv`` hold.

    ``nb = 0``: ``A`` holds the LU of the whole ``m N x m N`` matrix (:func:`lu_factor`).  ``nb > 0``: ``M`` is
    block lower triangular (module docstring) with ``dF/dY = Jf`` (``N x N``, its first ``nb`` columns the
    coupling to ``y``), and ``A`` holds the LU of its diagonal block, ``nb x nb`` (``m = 1``) or, for the real
    form ``[[a - J, -b], [b, a - J]]`` of a complex matrix acting on ``(u, v)`` (``b`` = ``u`` then ``v``, ``N``
    entries each), ``2 nb x 2 nb`` (``m = 2``); ``tmp`` is scratch of ``m nb`` entries.
    """
    if nb == 0:
        lu_solve(A, piv, b, m * N)
        return
    k = m * nb
    npar = N // nb - 1 - nb
    for r in range(m):
        for i in range(nb):
            tmp[r * nb + i] = b[r * N + i]
    lu_solve(A, piv, tmp, k)
    for r in range(m):
        for i in range(nb):
            b[r * N + i] = tmp[r * nb + i]
    for c in range(nb + npar):
        if c < nb:
            base, stride = nb + c, nb
        else:
            base, stride = nb + nb * nb + c - nb, npar
        for r in range(m):
            o = r * N
            for i in range(nb):
                row = base + i * stride
                acc = b[o + row]
                for q in range(nb):
                    acc += Jf[row, q] * b[o + q]
                tmp[r * nb + i] = acc
        lu_solve(A, piv, tmp, k)
        for r in range(m):
            for i in range(nb):
                b[r * N + base + i * stride] = tmp[r * nb + i]
