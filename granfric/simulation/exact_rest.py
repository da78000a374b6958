"""The phase at rest of a model whose field at rest is affine, by its exact flow: the scipy driver's.

For a model whose field at rest ``f(y) = (V, 0, G(0, q, s)...)`` is affine in
the state (:attr:`~granfric.simulation.engine.field_code.CompiledField.rest_affine`,
decided by sympy) the state a time ``tau`` after the phase starts at ``y0`` is

.. math::

    y(\\tau) = y_0 + \\tau\\,\\varphi_1(\\tau A)\\, f(y_0),

exact to rounding: one call of :data:`~granfric.simulation.engine.affine.affine_step`
over ``tau`` from the phase's start (the exponential of an ``(n + 1) x (n + 1)``
matrix), which also gives the field there.  That flow is all this module takes
from the engine; the sampling, the location of the release and of the extrema
and the output are the scipy route's own.

Samples
    the release and the extrema are bracketed on the times
    ``tau_0 = min(GRID_START / lambda, T 2^-GRID_LEVELS)`` (``lambda`` the
    largest modulus of an eigenvalue of the Jacobian at rest, ``T`` the time
    to the phase's bound), ``tau_{j+1} = min(2 tau_j, tau_j + GRID_ANGLE / omega, T)``
    (``omega`` the largest imaginary part of an eigenvalue: no oscillation of
    the flow turns by more than :data:`GRID_ANGLE` between two samples), each
    the exact state from the phase's start.
Release (stuck phases; none while held)
    the first sample where ``g = k s - F(0, q) > 0`` ends the bracket; the
    root in it is located by the Illinois method on the exact flow
    (:func:`locate_release`), to ``4 eps (|t0| + tau)``, the engine's
    tolerance, and the end of the bracket on the ``g > 0`` side is taken, so
    the slider that slips again does not stick at once.
Extrema
    a rate of a state column that changes sign between two samples (the field
    at them, exact) is an extremum, located by
    :func:`~granfric.simulation.dense_extrema.step_extrema` on the exact flow.

Output samples (every step of the run without requested times): equally
spaced times, each an exact step of their spacing from the one before (the
flow's matrix for that spacing is then computed once and reused).

A release or an extremum whose function crosses 0 and back between two
samples is not seen, as with every event located from the signs at the ends
of a step.

Calls: the flow is taken in batches by the compiled loops :func:`flow_at` and
:func:`flow_steps` (the stepper's contract of
:mod:`~granfric.simulation.engine.signatures`), called through the entry
point of their one compilation: a call of a dispatcher types its three
first-class function arguments at each call (measured, numba 0.68: about
80 us a call against 20 us).
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit, types

from granfric.simulation.dense_extrema import Row, sign_changes, step_extrema
from granfric.simulation.engine.affine import affine_rest_kernel, work_shape
from granfric.simulation.engine.field_code import CompiledField
from granfric.simulation.engine.pointers import row_ptr, vec_ptr
from granfric.simulation.engine.signatures import (
    FIELD,
    IVEC,
    JACOBIAN,
    MAT,
    N_COUNTS,
    SCALAR,
    STEP,
    VEC,
    compiled_entry,
    first_class,
    on_first_use,
)
from granfric.simulation.runstate import RunState

__all__ = ["GRID_ANGLE", "GRID_LEVELS", "GRID_START", "ExactRest", "flow_at", "flow_steps", "locate_release"]

#: the first sample: this fraction of the fastest time scale ``1/lambda`` of the field at rest
GRID_START = 1e-3
#: ... and at most ``T 2^-GRID_LEVELS`` (a field at rest with slow or no dynamics)
GRID_LEVELS = 20
#: the largest angle (rad) an oscillating mode of the flow turns by between two samples
GRID_ANGLE = math.pi / 8.0
#: iteration cap of the release location (the Illinois method converges superlinearly: some ten are used)
RELEASE_MAXITER = 200

_FLOW_SIG = types.void(STEP, FIELD, JACOBIAN, VEC, VEC, VEC, types.float64, VEC, MAT, MAT, MAT, IVEC)


@on_first_use(_FLOW_SIG)
@njit(cache=True, error_model="numpy")
def flow_at(step, field, jacobian, y0, f0, par, V, taus, ys, fs, work, counts):
    """Row ``i`` of ``ys`` (of ``fs``): the state (the field) a time ``taus[i] > 0`` after ``(y0, f0)``, one step
    of the exact flow ``step`` each, from ``y0``."""
    n = y0.size
    atol = np.ones(n)           # not read by the exact flow
    for i in range(taus.size):
        step(field, jacobian, n, 0, vec_ptr(y0), vec_ptr(f0), vec_ptr(par), V, taus[i], 1.0, vec_ptr(atol),
             row_ptr(ys, i), row_ptr(fs, i), row_ptr(work, 0), work.shape[1], vec_ptr(counts))


@on_first_use(_FLOW_SIG)
@njit(cache=True, error_model="numpy")
def flow_steps(step, field, jacobian, y0, f0, par, V, h, ys, fs, work, counts):
    """Row ``i`` of ``ys`` (of ``fs``): the state (the field) ``(i + 1) h[0]`` after ``(y0, f0)``, each one step
    of the exact flow ``step`` of length ``h[0]`` from the row before."""
    n = y0.size
    atol = np.ones(n)
    for i in range(ys.shape[0]):
        a, b = (vec_ptr(y0), vec_ptr(f0)) if i == 0 else (row_ptr(ys, i - 1), row_ptr(fs, i - 1))
        step(field, jacobian, n, 0, a, b, vec_ptr(par), V, h[0], 1.0, vec_ptr(atol), row_ptr(ys, i), row_ptr(fs, i),
             row_ptr(work, 0), work.shape[1], vec_ptr(counts))


_RELEASE_SIG = types.float64(STEP, FIELD, JACOBIAN, SCALAR, VEC, VEC, VEC, types.float64, VEC, VEC, VEC, MAT, IVEC)


@on_first_use(_RELEASE_SIG)
@njit(cache=True, error_model="numpy")
def locate_release(step, field, jacobian, release, y0, f0, par, V, bracket, y, f, work, counts):
    """The release in ``(a, b]``, ``bracket = (t0, a, g(a), b, g(b))`` (times from the phase's start ``t0``,
    ``g(a) <= 0 < g(b)``, ``g`` the function ``release``), by the Illinois method on the exact flow ``step`` from
    ``(y0, f0)`` until the bracket is ``4 eps (|t0| + b)`` wide; returns ``b``, whose ``g`` is > 0, with the state
    and the field there in ``y`` and ``f``."""
    n = y0.size
    atol = np.ones(n)
    t0, a, ga, b, gb = bracket[0], bracket[1], bracket[2], bracket[3], bracket[4]
    tiny = 4.0 * np.finfo(np.float64).eps * max(abs(t0) + b, 1e-300)
    side = 0
    for _ in range(RELEASE_MAXITER):
        if b - a <= tiny:
            break
        c = b - gb * (b - a) / (gb - ga)
        if not (a < c < b):
            c = 0.5 * (a + b)
        step(field, jacobian, n, 0, vec_ptr(y0), vec_ptr(f0), vec_ptr(par), V, c, 1.0, vec_ptr(atol), vec_ptr(y),
             vec_ptr(f), row_ptr(work, 0), work.shape[1], vec_ptr(counts))
        gc = release(vec_ptr(y), vec_ptr(par))
        if gc > 0.0:
            b, gb = c, gc
            ga = 0.5 * ga if side == 1 else ga
            side = 1
        else:
            a, ga = c, gc
            gb = 0.5 * gb if side == -1 else gb
            side = -1
    step(field, jacobian, n, 0, vec_ptr(y0), vec_ptr(f0), vec_ptr(par), V, b, 1.0, vec_ptr(atol), vec_ptr(y),
         vec_ptr(f), row_ptr(work, 0), work.shape[1], vec_ptr(counts))
    return b


class ExactRest:
    """The phase at rest from ``(t0, y0)`` at drive velocity ``V``, by the exact flow (module docstring).

    Parameters
    ----------
    cf : CompiledField
        The model's compiled functions; its field at rest is affine (``cf.rest_affine``).
    par : ndarray
        Its packed parameters.
    V : float
        Drive velocity (m/s; 0 while held).
    t0 : float
        Start of the phase (s).
    y0 : ndarray
        ``(s, 0, q...)`` there.
    run : RunState, optional
        Counts the field evaluations (``run.n_rhs``).
    """

    def __init__(self, cf: CompiledField, par: np.ndarray, V: float, t0: float, y0: np.ndarray,
                 run: RunState | None = None) -> None:
        self.cf, self.par, self.V, self.t0, self.run = cf, par, float(V), float(t0), run
        self.y0 = np.array(y0, dtype=float)
        self.f0 = np.empty(cf.n)
        cf.rest(self.y0, self.par, self.V, self.f0)
        self._work = np.zeros(work_shape(cf.n))
        self._counts = np.zeros(N_COUNTS, dtype=np.int64)
        self._fns = tuple(first_class(f) for f in (affine_rest_kernel, cf.rest_ptr, cf.rest_jac_ptr))
        self._release = first_class(cf.release_ptr)
        jac = np.empty((cf.n, cf.n))
        cf.rest_jac(self.y0, self.par, self.V, jac)
        eig = np.linalg.eigvals(jac)
        self._lam = float(np.max(np.abs(eig)))
        self._omega = float(np.max(np.abs(eig.imag)))

    def _count(self, evaluations: int) -> None:
        """Count field evaluations in the run's ``n_rhs``."""
        if self.run is not None:
            self.run.n_rhs += evaluations

    def _flow(self, loop, arg: np.ndarray, rows: int) -> tuple[np.ndarray, np.ndarray]:
        """``rows`` states and fields of ``loop`` (:func:`flow_at` or :func:`flow_steps`) with argument ``arg``."""
        ys, fs = np.empty((rows, self.cf.n)), np.empty((rows, self.cf.n))
        compiled_entry(loop)(*self._fns, self.y0, self.f0, self.par, self.V, arg, ys, fs, self._work, self._counts)
        self._count(rows)
        return ys, fs

    def states(self, taus: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The states and fields (rows) at the times ``taus > 0`` (s) after the phase's start."""
        return self._flow(flow_at, np.ascontiguousarray(taus, dtype=float), len(taus))

    def state_and_rates(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        """``(y, dy/dt)`` at time ``t`` (s) of the phase: the exact flow from its start (one field evaluation)."""
        h = float(t) - self.t0
        if h <= 0.0:
            return self.y0.copy(), self.f0.copy()
        ys, fs = self.states(np.array([h]))
        return ys[0], fs[0]

    def state(self, t: float) -> np.ndarray:
        """``(s, 0, q...)`` at time ``t`` (s) of the phase."""
        return self.state_and_rates(t)[0]

    def uniform(self, h: float, count: int) -> np.ndarray:
        """The states (rows) at ``h, 2 h, ..., count h`` (s) after the phase's start (module docstring)."""
        return self._flow(flow_steps, np.array([float(h)]), count)[0]

    def g(self, y: np.ndarray) -> float:
        """``g = k s - F(0, q)`` (N) at the state ``y``: the release is where it turns positive."""
        return float(self.cf.release(y, self.par))

    def grid(self, T: float) -> np.ndarray:
        """The sample times in ``(0, T]`` (s from the phase's start) that bracket its events (module docstring)."""
        first = T * 2.0 ** -GRID_LEVELS
        taus = [min(first, GRID_START / self._lam) if self._lam > 0.0 else first]
        while taus[-1] < T:
            tau = taus[-1]
            taus.append(min(tau + (tau if self._omega == 0.0 else min(tau, GRID_ANGLE / self._omega)), T))
        return np.array(taus)

    def _release_in(self, ta: float, ga: float, tb: float, gb: float) -> tuple[float, np.ndarray, np.ndarray]:
        """The release in ``(ta, tb]`` (s from the phase's start; ``g(ta) <= 0 < g(tb)``): its time from the
        phase's start, the state and the rates there (:func:`locate_release`)."""
        y, f = np.empty(self.cf.n), np.empty(self.cf.n)
        tau = compiled_entry(locate_release)(*self._fns, self._release, self.y0, self.f0, self.par, self.V,
                                     np.array([self.t0, ta, ga, tb, gb]), y, f, self._work, self._counts)
        self._count(1)
        return float(tau), y, f

    def advance(self, t_bound: float, release: bool) -> tuple[float, np.ndarray, bool, list[Row]]:
        """Sample the phase to ``t_bound`` (s) or, with ``release``, to the first release.

        Returns
        -------
        t1 : float
            The release, or ``t_bound``.
        y1 : ndarray
            The state there (at a release the located one, on the ``g > 0`` side).
        released : bool
        rows : list of (t, y, var, kind)
            The extrema of the state columns in ``(t0, t1)``.
        """
        T = float(t_bound) - self.t0
        ga = self.g(self.y0)
        rows: list[Row] = []
        if release and ga > 0.0:
            return self.t0, self.y0.copy(), True, rows
        if not T > 0.0:
            return float(t_bound), self.y0.copy(), False, rows
        taus = self.grid(T)
        ys, fs = self.states(taus)
        ta, fa = 0.0, self.f0
        for tb, yb, fb in zip(taus.tolist(), ys, fs):
            gb = self.g(yb)
            released = release and gb > 0.0
            if released:
                tb, yb, fb = self._release_in(ta, ga, tb, gb)
            changes = sign_changes(fa, fb)
            if changes:
                rows += step_extrema(changes, lambda tt: self.state_and_rates(tt)[1], self.state, self.t0 + ta,
                                     self.t0 + tb, fa, fb)
            if released:
                return self.t0 + tb, yb, True, rows
            ta, fa, ga = tb, fb, gb
        return float(t_bound), ys[-1], False, rows
