r"""Lyapunov exponents of an attractor of any model file, by QR re-orthonormalisation of the tangent flow.

Not to be confused with the Lyapunov *coefficients* ``l1``, ``l2`` of the Hopf
normal form (:mod:`granfric.analysis.lyapunov`, ``granfric hopf``): those
decide the criticality of a Hopf point; the exponents here are the mean
exponential rates (1/s) at which nearby trajectories of an attractor separate
or approach, and tell steady, periodic, quasi-periodic and chaotic motion apart.

Method (Benettin, Galgani, Giorgilli & Strelcyn 1980; Shimada & Nagashima
1979).  After settling onto the attractor with
:func:`~granfric.simulation.integrate.simulate` for ``t_settle``, the
state transition matrix of the hybrid flow over successive intervals of
length :math:`\tau`,

.. math::  Y_k = D^{-1}\,\Phi(t_k + \tau, t_k)\,D, \qquad t_k = t_\mathrm{settle} + k\tau,

comes from :func:`~granfric.simulation.engine.sensitivity.model_sensitivity`
(``params=()``: ``Phi`` only, with the saltation jumps at every stick and
release; ``D`` is the diagonal of the variables' scales, ``|s|``, ``V``,
``|q|`` of steady sliding or the ranges' widths, so the QR works on numbers
of comparable size; the exponents do not depend on a constant change of
coordinates).  With :math:`Q_0` the first ``n`` columns of a fixed
orthonormal frame in general position (:func:`initial_frame`),

.. math::  Y_k Q_{k-1} = Q_k R_k, \qquad
           \Lambda_i(t_k) = \frac{1}{k\tau}\sum_{j=1}^{k} \log |(R_j)_{ii}| \to \lambda_i,

the QR factorisation (Householder, ``numpy.linalg.qr``) re-orthonormalising
the tangent vectors before they align with the most expanding direction.
Each interval restarts the engine from the end state with ``Phi = I`` and the
product with :math:`Q_{k-1}` is formed afterwards: the variational equation
is linear, so this equals integrating the columns of :math:`Q_{k-1}`, and the
engine's error control on ``Phi`` (relative to each column's scale) is the
same in every interval whatever the orientation of the frame.

Stuck phases: while the slider is at rest ``v`` is held at 0, and the stick
jump zeroes the ``v`` row of ``Phi`` (a start at rest has
``Phi(0) = I - e_v e_v^T``).  Over an interval that contains a stuck phase
``det Phi = 0`` exactly, so a stick-slip attractor has one exponent
:math:`-\infty`.  It is reported as ``-inf`` (the last of the full spectrum,
``n`` = the state's dimension, its error 0); the QR of the singular product
still gives an orthonormal frame (its last column completes the others, no
NaN), and the other exponents are those of the directions the stick does not
collapse.  An interval that starts at rest starts in the stuck phase when
``k s - F(0, q) <= 0``, as :func:`~granfric.simulation.integrate.simulate`
decides its initial phase.

Resolution: the entries of ``Phi`` carry absolute errors of about ``rtol``
(in the scaled coordinates), so a stretch :math:`(R_k)_{ii}` below
:data:`RESOLUTION` ``rtol`` (relative to :math:`(R_k)_{11}`) in one interval
is noise: that exponent is marked unresolved (``resolved[i]`` False; take a
shorter ``tau`` or fewer exponents ``n``).  A stiff law (rate-and-state with a
light slider: a rate of 1e6 1/s) can have its full spectrum only with
:math:`\tau` of microseconds; its leading exponents (``n``) need no such step.

Estimate and errors: :math:`\Lambda_i(t)` (the running estimate, kept for a
convergence plot) carries a bias :math:`c_i/t` from the first frame's
orientation, :math:`c_i = O(1)` and not small (4.5 measured on a smooth
cycle).  The frame forgets it at the rates :math:`\lambda_i - \lambda_{i+1}`,
so the exponents reported are the mean increments over the last half of the
intervals,

.. math::  \lambda_i = \frac{2}{K\tau}\sum_{k > K/2} \log |(R_k)_{ii}|,

whose remaining finite-time error is the phase at the two ends of that half
(``log`` of a ratio of stretches along the attractor, over ``t/2``).  The
error given is the larger of the standard error of the :data:`BATCHES` batch
means of those increments (each batch has two ends: it contains that term,
and the noise) and the difference between the means over the last half and
the last quarter (the batch means alone miss the end term when the batches
happen to span whole turns of a rotation: measured on the complex pair of a
stable focus).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from granfric.analysis.hopf import steady_values
from granfric.model.params import ParameterError
from granfric.model.spec import Model, ModelParams
from granfric.simulation.engine.sensitivity import model_sensitivity
from granfric.simulation.engine_run import default_atol, resolve_method
from granfric.simulation.integrate import simulate
from granfric.simulation.result import IntegrationError

__all__ = ["BATCHES", "MIN_INTERVALS", "RESOLUTION", "LyapunovExponents", "initial_frame", "lyapunov_exponents"]

#: batches of the batch-means error over the last half of the intervals
BATCHES = 8
#: fewest re-orthonormalisation intervals of a run (two per batch of the last half)
MIN_INTERVALS = 4 * BATCHES
#: a stretch below this many rtol of the leading one in one interval is not resolved by the run's Phi
RESOLUTION = 1e3
#: seed of the first frame's random orthonormal basis (:func:`initial_frame`): runs are reproducible
FRAME_SEED = 19790101
#: exponents within this many errors of 0 are zero (:meth:`LyapunovExponents.classify`)
ZERO_SIGMAS = 3.0


@dataclass(frozen=True, eq=False)
class LyapunovExponents:
    """The Lyapunov spectrum of an attractor of a model file (:func:`lyapunov_exponents`; 1/s, times in s).

    Attributes
    ----------
    exponents : ndarray, shape (n,)
        :math:`\\lambda_i` (1/s), in the QR's order (largest first once converged); ``-inf`` for the direction
        a stuck phase collapses.
    errors : ndarray, shape (n,)
        Their errors (1/s; module docstring); 0 for ``-inf``.
    t : ndarray, shape (K,)
        Time of the tangent run at the end of each interval, from its start at ``t_settle`` (s).
    running : ndarray, shape (K, n)
        The running estimates :math:`\\sum_{j \\le k} \\log|(R_j)_{ii}| / t_k` (1/s).
    resolved : ndarray of bool, shape (n,)
        False where a stretch fell below the run's resolution (module docstring).
    singular : bool
        The attractor has stuck phases: the state transition matrix is singular over an interval.
    collapse : float
        The largest computed :math:`|(R_k)_{nn}|` of the intervals with a stuck phase (the rounding error of
        the exact 0; NaN when none or ``n`` is less than the dimension).
    y_start : ndarray
        The state ``(s, v, q...)`` after settling, where the tangent run starts.
    names : tuple of str
        ``("s", "v", *model.state)``.
    tau, t_settle, t_total : float
        The interval, the settling time, the total time (s); the tangent run covers ``K tau``.
    n_steps : int
        Accepted steps of the tangent runs.
    method : str
    rtol : float
    model : Model
    params : ModelParams
    """

    exponents: np.ndarray
    errors: np.ndarray
    t: np.ndarray
    running: np.ndarray
    resolved: np.ndarray
    singular: bool
    collapse: float
    y_start: np.ndarray
    names: tuple[str, ...]
    tau: float
    t_settle: float
    t_total: float
    n_steps: int
    method: str
    rtol: float
    model: Model
    params: ModelParams

    def zero_tolerances(self, sigmas: float = ZERO_SIGMAS) -> np.ndarray:
        """``sigmas`` times each exponent's error (1/s): an exponent within it of 0 counts as zero."""
        return sigmas * self.errors

    def classify(self, sigmas: float = ZERO_SIGMAS) -> str:
        """``"steady"`` (all negative), ``"periodic"`` (one zero, the rest negative), ``"quasi-periodic"`` (two
        zeros), ``"chaotic"`` (a positive one), ``"hyperchaotic"`` (two) or ``"undecided"`` (more zeros)."""
        tol = self.zero_tolerances(sigmas)
        lam = self.exponents
        positive = int(np.sum(lam > tol))
        zero = int(np.sum(np.abs(lam) <= tol))
        if positive:
            return "chaotic" if positive == 1 else "hyperchaotic"
        return {0: "steady", 1: "periodic", 2: "quasi-periodic"}.get(zero, "undecided")


def _check(model: Model, t_settle, t_total, tau, n) -> tuple[float, float, float, int]:
    t_settle, t_total, tau = float(t_settle), float(t_total), float(tau)
    if not (math.isfinite(t_settle) and t_settle > 0):
        raise ParameterError(f"t_settle = {t_settle!r} s: need a finite time > 0 (the run onto the attractor)")
    if not (math.isfinite(t_total) and t_total > t_settle):
        raise ParameterError(f"t_total = {t_total!r} s: need finite t_total > t_settle = {t_settle:g} s")
    longest = (t_total - t_settle) / MIN_INTERVALS
    if not (math.isfinite(tau) and 0 < tau <= longest):
        raise ParameterError(f"tau = {tau!r} s: need 0 < tau <= (t_total - t_settle)/{MIN_INTERVALS} = "
                             f"{longest:.6g} s (at least {MIN_INTERVALS} intervals)")
    dim = 2 + len(model.state)
    n = dim if n is None else n
    if not (isinstance(n, (int, np.integer)) and 1 <= n <= dim):
        raise ParameterError(f"n = {n!r}: the number of exponents must be an integer in [1, {dim}]")
    return t_settle, t_total, tau, int(n)


def _end_state(t: np.ndarray, y: np.ndarray, stuck: np.ndarray, t_end: float) -> np.ndarray:
    """The last sample, checked to be at ``t_end``; exactly ``v = 0`` at rest (the next run starts stuck).

    The runs keep every step's sample: a sample grid ending at ``t_end`` misses its last point when a
    closed-form stuck phase reaches ``t_end`` (seen on the ``lzh`` file), so none is asked for."""
    if not (t.size and abs(t[-1] - t_end) <= 1e-12 * max(1.0, t_end)):
        raise IntegrationError(f"the run ended at t = {t[-1] if t.size else math.nan:.9g} s, not at its end "
                               f"{t_end:.9g} s")
    out = np.array(y[-1], dtype=float)
    if stuck[-1]:
        out[1] = 0.0
    return out


def _settle(model: Model, p: ModelParams, t_settle: float, y0, method: str, rtol: float) -> np.ndarray:
    """The state after ``t_settle``."""
    r = simulate(p, t_settle, y0="steady" if y0 is None else y0, method=method, rtol=rtol)
    return _end_state(r.t, r.y, r.stuck, t_settle)


def _interval(model: Model, p: ModelParams, y: np.ndarray, tau: float, method: str, rtol: float,
              scale: np.ndarray) -> tuple[np.ndarray, np.ndarray, bool, int]:
    """``(Y, y_end, singular, steps)``: ``D^-1 Phi(tau) D`` from ``y``, the end state, a stuck phase met."""
    s = model_sensitivity(model, p, tau, params=(), y0=y, method=method, rtol=rtol)
    y_end = _end_state(s.t, s.y, s.stuck, tau)
    singular = bool(s.stuck.any()) or any(e.kind == "stick" for e in s.events)
    return s.Phi[-1] / scale[:, None] * scale[None, :], y_end, singular, s.n_steps


def initial_frame(dim: int) -> np.ndarray:
    """The first frame ``Q_0``: a fixed orthonormal basis in general position (the QR of a matrix of
    :data:`FRAME_SEED`'s normal deviates), not aligned with a coordinate axis: the coordinate frame at a
    start at rest would put the direction the stick collapses (``e_v``) first, where its exact 0 would
    spoil the exponents of the columns after it."""
    return _qr(np.random.default_rng(FRAME_SEED).standard_normal((dim, dim)))[0]


def _qr(A: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(Q, |diag R|)`` of ``A = Q R`` (reduced; the signs of ``Q``'s columns follow ``diag R >= 0``)."""
    Q, R = np.linalg.qr(A)
    d = np.diag(R)
    sign = np.where(d < 0, -1.0, 1.0)
    return Q * sign[None, :], np.abs(d)


def _late_mean(inc: np.ndarray, tau: float) -> tuple[np.ndarray, np.ndarray]:
    """``(lambda, error)`` per exponent: the mean increment of the last half of the intervals, and the larger
    of the standard error of its :data:`BATCHES` batch means and its difference from the last quarter's
    mean (0 for ``-inf``)."""
    K = inc.shape[0]
    tail = inc[-(K // 2):]
    lam = tail.mean(axis=0) / tau
    quarter = inc[-(K // 4):].mean(axis=0) / tau
    err = np.zeros(inc.shape[1])
    for i in np.flatnonzero(np.isfinite(lam)):
        means = np.array([b.mean() for b in np.array_split(tail[:, i], BATCHES)]) / tau
        err[i] = max(float(np.std(means, ddof=1)) / math.sqrt(BATCHES), abs(float(quarter[i] - lam[i])))
    return lam, err


def _tangent_run(model: Model, p: ModelParams, y: np.ndarray, K: int, tau: float, n: int, name: str,
                 rtol: float, scale: np.ndarray) -> tuple[np.ndarray, np.ndarray, bool, float, int]:
    """``(log|R_ii| per interval, resolved, singular, collapse, steps)`` of ``K`` intervals from ``y``."""
    dim = scale.size
    Q = initial_frame(dim)[:, :n]
    inc = np.empty((K, n))
    singular, collapse, steps = False, 0.0, 0
    resolved = np.ones(n, dtype=bool)
    for k in range(K):
        Y, y, stuck, m = _interval(model, p, y, tau, name, rtol, scale)
        Q, r = _qr(Y @ Q)
        steps += m
        with np.errstate(divide="ignore"):
            inc[k] = np.log(r)
        ok = r >= RESOLUTION * rtol * r[0]
        if stuck and n == dim:  # the exact 0 of the stick (module docstring), whatever was computed
            collapse = max(collapse, float(r[-1]))
            inc[k, -1], ok[-1] = -np.inf, True
        if k >= K - K // 2:  # the half the exponents come from
            resolved &= ok
            singular = singular or (stuck and n == dim)
    if singular:  # its -inf is exact, whatever the stretches of the sliding-only intervals were
        resolved[-1] = True
    return inc, resolved, singular, collapse, steps


def lyapunov_exponents(model: Model, p: ModelParams, *, t_settle: float, t_total: float, tau: float, y0=None,
                       method: str = "auto", rtol: float = 1e-9, n: int | None = None) -> LyapunovExponents:
    """The ``n`` leading Lyapunov exponents (1/s) of the attractor of ``model`` at ``p`` (module docstring).

    Parameters
    ----------
    model : Model
    p : ModelParams
        Values with ``m > 0``.
    t_settle : float
        Duration of the run onto the attractor (s), > 0.
    t_total : float
        Total time (s), > ``t_settle``; the tangent run covers ``K = floor((t_total - t_settle)/tau)``
        intervals.
    tau : float
        Re-orthonormalisation interval (s), at most ``(t_total - t_settle)/MIN_INTERVALS``; short enough that
        the ``n``-th stretch per interval stays above the resolution (:attr:`LyapunovExponents.resolved`).
    y0 : array_like, optional
        Initial state of the settling run (as for :func:`~granfric.simulation.integrate.simulate`;
        default perturbed steady sliding).
    method : str
        The engine's stepper, ``"auto"`` resolved once at steady sliding.
    rtol : float
        Tolerance of the settling and tangent runs.
    n : int, optional
        Number of exponents, ``1 <= n <= 2 + len(model.state)``; default all.

    Returns
    -------
    LyapunovExponents

    Raises
    ------
    ParameterError
        A bad argument (named, with its allowed range).
    IntegrationError, CannotStickError
        As for :func:`~granfric.simulation.integrate.simulate`.

    References
    ----------
    Benettin, Galgani, Giorgilli & Strelcyn, Meccanica 15, 9-20 and 21-30 (1980); Shimada & Nagashima,
    Prog. Theor. Phys. 61, 1605 (1979).
    """
    t_settle, t_total, tau, n = _check(model, t_settle, t_total, tau, n)
    name = resolve_method(model, p, method, rtol, periodic=True)
    y = _settle(model, p, t_settle, y0, name, rtol)
    y_start = y.copy()
    scale = default_atol(model, p, steady_values(p)[0], 1.0)
    K = int(math.floor((t_total - t_settle) / tau * (1 + 1e-12)))
    inc, resolved, singular, collapse, steps = _tangent_run(model, p, y, K, tau, n, name, rtol, scale)
    t = tau * np.arange(1, K + 1)
    running = np.cumsum(inc, axis=0) / t[:, None]
    lam, err = _late_mean(inc, tau)
    return LyapunovExponents(exponents=lam, errors=err, t=t,
                             running=running, resolved=resolved, singular=singular,
                             collapse=collapse if singular else math.nan, y_start=y_start,
                             names=("s", "v", *model.state), tau=tau, t_settle=t_settle, t_total=t_total,
                             n_steps=steps, method=name, rtol=float(rtol), model=model, params=p)
