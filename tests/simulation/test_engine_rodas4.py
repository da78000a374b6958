"""The engine's RODAS4 step (``engine/rodas4.py``) on its own, at every state size: 3 and 4 (the stages and the
step matrix on the stack) and others (in the scratch array).

Independent answers: a Rosenbrock step written here in numpy (the stage systems solved by
``numpy.linalg.solve``), and the exact flow ``expm(h M) y0`` of a linear field (scipy), whose local error
gives the order of the method and of its error estimate from the slope against ``h``.
"""
import numpy as np
import pytest
from numba import njit
from scipy.linalg import expm

from granfric.simulation.engine.rodas4 import FIXED_SIZES, MATRIX_ROW, rodas4_block_step, rodas4_step
from granfric.simulation.engine.signatures import C_FIELD, C_JAC, C_LU, FIELD_SIG, JACOBIAN_SIG, N_COUNTS
from granfric.simulation.tableaus import ROS4_A, ROS4_C, ROS4_GAMMA, ROS4_M, ROS4_STAGES

#: state sizes of the tests: below, at and above the fixed sizes
SIZES = (2, 3, 4, 5, 7)
RTOL = 1e-10


@njit(FIELD_SIG, error_model="numpy")
def _field(y, par, V, out):
    """``out = M y + eps y**2`` (entrywise square), ``par = (n, eps, M row-major)`` (:func:`_numpy_field`)."""
    n = int(par[0])
    for i in range(n):
        acc = par[1] * y[i] * y[i]
        for j in range(n):
            acc += par[2 + i * n + j] * y[j]
        out[i] = acc


@njit(JACOBIAN_SIG, error_model="numpy")
def _jacobian(y, par, V, out, ld):
    """The Jacobian of :func:`_field`: ``M + 2 eps diag(y)``."""
    n = int(par[0])
    for i in range(n):
        for j in range(n):
            out[i * ld + j] = par[2 + i * n + j]
        out[i * ld + i] += 2.0 * par[1] * y[i]


def _problem(n: int, eps: float, fastest: float = 1e4):
    """``(M, par, y0)``: a stable ``M`` (eigenvalues from -1 to ``-fastest``, rotated by a random orthogonal
    matrix, plus a small rotation so that it is not symmetric) and a state of order one."""
    rng = np.random.default_rng(n)
    Q, _ = np.linalg.qr(rng.normal(size=(n, n)))
    M = Q @ np.diag(-np.geomspace(1.0, fastest, n)) @ Q.T + 0.3 * (np.eye(n, k=1) - np.eye(n, k=-1))
    return M, np.concatenate([[n, eps], M.ravel()]), rng.uniform(0.5, 1.5, n)


def _engine_step(step, par, y0, h, atol):
    """``(y1, f1, err, counts)`` of one step of the engine's ``step`` (an ArrayStepper)."""
    n = y0.size
    f0, y1, f1 = np.empty(n), np.empty(n), np.empty(n)
    _numpy_field(par, y0, f0)
    work = np.zeros((MATRIX_ROW + n, n))
    counts = np.zeros(N_COUNTS, dtype=np.int64)
    err = step(_field, _jacobian, y0, f0, par, 0.0, h, RTOL, atol, y1, f1, work, counts)
    return y1, f1, err, counts


def _numpy_field(par, y, out=None):
    """The field of :func:`_field` in numpy (written into ``out`` too when given)."""
    n = int(par[0])
    f = par[2:].reshape(n, n) @ y + par[1] * y * y
    if out is not None:
        out[:] = f
    return f


def _reference_step(par, y0, h, atol):
    """``(y1, err, bound)`` of one RODAS4 step in numpy: the six stages ``(I/(h gamma) - J) u_i = f(y0 + sum_j
    a_ij u_j) + (1/h) sum_j c_ij u_j``, ``y1 = y0 + sum_i m_i u_i``, the error norm the RMS of ``u_6`` scaled by
    ``atol + rtol max(|y0|, |y1|)``; ``bound``, the round-off of ``y1`` (per component) that two
    implementations may differ by: ``16 eps cond(W) (|y0| + sum_i |m_i| |u_i|)``, W the stages' matrix."""
    n = y0.size
    J = par[2:].reshape(n, n) + 2.0 * par[1] * np.diag(y0)
    W = np.eye(n) / (h * ROS4_GAMMA) - J
    U = np.zeros((ROS4_STAGES, n))
    for i in range(ROS4_STAGES):
        rhs = _numpy_field(par, y0 + ROS4_A[i, :i] @ U[:i]) + (ROS4_C[i, :i] @ U[:i]) / h
        U[i] = np.linalg.solve(W, rhs)
    y1 = y0 + ROS4_M @ U
    err = np.sqrt(np.mean((U[-1] / (atol + RTOL * np.maximum(np.abs(y0), np.abs(y1)))) ** 2))
    bound = 16.0 * np.finfo(float).eps * np.linalg.cond(W) * (np.abs(y0) + np.abs(ROS4_M) @ np.abs(U))
    return y1, err, bound


@pytest.mark.parametrize("n", SIZES)
def test_one_step_is_the_numpy_rosenbrock_step(n):
    """A nonlinear stiff field, steps from 1e-4 (the fast scale) to 1 (beyond it): the new state within the
    round-off of the numpy step (measured: at most 0.44 of the bound), the error norm within 1e-6 of its value,
    the field at the new state returned (to the round-off of its sums), one Jacobian, one LU and six field
    values counted."""
    M, par, y0 = _problem(n, eps=0.2)
    atol = np.full(n, 1e-12)
    for h in (1e-4, 1e-2, 1.0):
        y1, f1, err, counts = _engine_step(rodas4_step, par, y0, h, atol)
        ref, ref_err, bound = _reference_step(par, y0, h, atol)
        assert np.all(np.abs(y1 - ref) <= bound)
        assert err == pytest.approx(ref_err, rel=1e-6)
        sums = np.abs(M) @ np.abs(y1) + 0.2 * y1 * y1
        assert np.all(np.abs(f1 - _numpy_field(par, y1)) <= 4 * n * np.finfo(float).eps * sums)
        assert counts[C_FIELD] == ROS4_STAGES and counts[C_JAC] == 1 and counts[C_LU] == 1


@pytest.mark.parametrize("n", SIZES)
def test_local_error_has_order_5_and_its_estimate_order_4(n):
    """The linear field ``M y`` (eigenvalues from -1 to -100): the local error against ``expm(h M) y0`` falls as
    ``h^5`` (order 4) and the error norm as ``h^4`` (the embedded order 3), slopes fitted over h from 2.5e-4 to
    2e-3 (|lambda h| <= 0.2: every mode in the asymptotic range; the smallest error 8e-13, far above the
    round-off).  Measured: 4.93 and 3.86-3.90 at every size."""
    M, par, y0 = _problem(n, eps=0.0, fastest=100.0)
    hs = 2.5e-4 * 2.0 ** np.arange(4)
    atol = np.full(n, 1e-12)
    errs, ests = [], []
    for h in hs:
        y1, _, err, _ = _engine_step(rodas4_step, par, y0, h, atol)
        errs.append(np.max(np.abs(y1 - expm(h * M) @ y0)))
        ests.append(err)
    assert np.polyfit(np.log(hs), np.log(errs), 1)[0] == pytest.approx(5.0, abs=0.2)
    assert np.polyfit(np.log(hs), np.log(ests), 1)[0] == pytest.approx(4.0, abs=0.2)


@pytest.mark.parametrize("n", FIXED_SIZES)
def test_the_step_on_the_stack_is_the_step_in_the_scratch_array_to_the_bit(n):
    """The sizes that keep the stages on the stack against the same arithmetic in the scratch array (the block
    kernel given an ``atol`` without a block structure factorises the full matrix there)."""
    _, par, y0 = _problem(n, eps=0.2)
    atol = np.full(n, 1e-12)
    for h in (1e-4, 1e-2, 1.0):
        a, b = _engine_step(rodas4_step, par, y0, h, atol), _engine_step(rodas4_block_step, par, y0, h, atol)
        assert np.array_equal(a[0], b[0]) and np.array_equal(a[1], b[1]) and a[2] == b[2]
