"""Stiffness of the sliding system: the auto rule's ratio, the RK4 step and its stability check.

The rates are the eigenvalues of the Jacobian of the sliding field (Eqs. 1-3,
Eq. 7 iff A != 0; the 2-D quasi-static field with m = 0) at the fixed point
(Eq. 8) and at the compacted state ``z = 0, v = V, k s = F_0`` with
``F_0 = F_d + beta z_m / R`` the static threshold of the compacted layer
(Sec. II, after Eq. 2), where the velocity damping ``nu (z_m - z)/(R m)`` is largest.

Classical RK4 is stable for ``h lambda`` inside ``|R(h lambda)| <= 1`` with
``R(w) = 1 + w + w^2/2 + w^3/6 + w^4/24``; on the negative real axis the
region ends at :data:`RK4_STABILITY_LIMIT` (about 2.785; Hairer & Wanner,
*Solving Ordinary Differential Equations II*, Sec. IV.2), computed below as
the real root of ``R(w) = 1``, ``w != 0``.

The RK4 step rule, for any model (:func:`rk4_default_step`, :func:`rk4_amplified_mode`,
:func:`rk4_step_bound`), works on a set of eigenvalues of the sliding
Jacobian: those of the paper's model here (:func:`stiffness`), those of the
compiled Jacobian of any model file in
:func:`granfric.simulation.engine_run.rk4_spectrum`.  The default step
``DEFAULT_STEP_FACTOR / max |lambda|`` is 0.18 of the stability bound
``RK4_STABILITY_LIMIT / |lambda|`` on the negative real axis and ``1/(4 pi)``
of the shortest period ``2 pi / omega`` (``omega = |Im lambda| <= |lambda|``), at
most ``t_end / MIN_STEPS_PER_RUN``.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from granfric.model.equations import numeric_jacobian
from granfric.model.params import Params
from granfric.simulation.result import IntegrationError, ItemAccess
from granfric.simulation.state import fixed_point_state

__all__ = ["DEFAULT_STEP_FACTOR", "MIN_STEPS_PER_RUN", "RK4_STABILITY_LIMIT", "Stiffness", "check_rk4_step",
           "compacted_threshold", "default_dt", "fixed_point_eigenvalues", "rk4_amplification", "rk4_amplified_mode",
           "rk4_default_step", "rk4_step_bound", "sliding_jacobian", "state_scales", "stiffness"]


def _rk4_real_stability_limit() -> float:
    """``|w|`` of the real root of ``R(w) = 1``, ``w != 0``: of ``1 + w/2 + w^2/6 + w^3/24 = 0``."""
    roots = np.roots([1.0 / 24.0, 1.0 / 6.0, 1.0 / 2.0, 1.0])
    return float(-roots[np.argmin(np.abs(roots.imag))].real)


#: RK4 is stable on the negative real axis for ``dt |lambda| <= RK4_STABILITY_LIMIT`` (2.7853)
RK4_STABILITY_LIMIT = _rk4_real_stability_limit()
#: default RK4 step ``DEFAULT_STEP_FACTOR / lambda_fast``: well inside the stability interval,
#: and about 1e-4 local relative error per step on the fastest mode
DEFAULT_STEP_FACTOR = 0.5
#: the default RK4 step is also at most ``t_end / MIN_STEPS_PER_RUN``
MIN_STEPS_PER_RUN = 1000


@dataclass(frozen=True, eq=False)
class Stiffness(ItemAccess):
    """Stiffness estimate of the sliding system (item access ``st["ratio"]`` as for a dict).

    Attributes
    ----------
    lambda_fast : float
        Largest |eigenvalue| (1/s) at the fixed points and compacted states.
    lambda_slow : float
        ``max(min |eigenvalue| at the fixed points, 1/t_end)`` (1/s).
    ratio : float
        ``lambda_fast / lambda_slow``.
    eigenvalues : ndarray of complex
        All eigenvalues considered.
    """

    lambda_fast: float
    lambda_slow: float
    ratio: float
    eigenvalues: np.ndarray


def compacted_threshold(params: Params) -> float:
    """``F_0 = F_d + beta z_m / R`` (N): the static friction of the compacted layer (Sec. II)."""
    p = params
    return p.F_d + p.beta * p.z_m / p.R


def state_scales(params: Params, V: float | None = None) -> np.ndarray:
    """The natural sizes of ``(s, v, z)``: ``(F_0/k, V, z_m)`` (m, m/s, m), ``V`` default ``params.V``.

    ``rtol`` times these is the default absolute tolerance of the adaptive methods.
    """
    p = params
    return np.array([compacted_threshold(p) / p.k, p.V if V is None else float(V), p.z_m])


def sliding_jacobian(params: Params, y, inertia: bool) -> np.ndarray:
    """Jacobian of the sliding field at ``y = (s, v, z)`` (3x3 inertial, 2x2 quasi-static in (s, z)).

    Lambdified from the symbolic model (:func:`granfric.model.equations.numeric_jacobian`),
    at the drive velocity ``params.V``.
    """
    return numeric_jacobian(params, y, inertia)


def fixed_point_eigenvalues(p: Params, inertia: bool) -> np.ndarray:
    """Eigenvalues (1/s) of :func:`sliding_jacobian` at the fixed point (Eq. 8), drive velocity ``p.V``."""
    return np.linalg.eigvals(sliding_jacobian(p, fixed_point_state(p), inertia))


def _drive_eigenvalues(p: Params, inertia: bool) -> tuple[np.ndarray, np.ndarray]:
    """Eigenvalues at the fixed point and at the compacted state, for the drive velocity ``p.V``."""
    y_compact = np.array([compacted_threshold(p) / p.k, p.V, 0.0])
    ev_fixed = fixed_point_eigenvalues(p, inertia)
    ev_compact = np.linalg.eigvals(sliding_jacobian(p, y_compact, inertia))
    return ev_fixed, ev_compact


def stiffness(params: Params, t_end: float, *, inertia: bool | None = None, velocities=None) -> Stiffness:
    """Stiffness estimate used by ``method="auto"`` and for the default RK4 step.

    Parameters
    ----------
    params : Params
    t_end : float
        Duration of the run (s): ``1/t_end`` floors the slow rate.
    inertia : bool, optional
        Default ``params.m > 0``.
    velocities : sequence of float, optional
        Drive velocities (m/s); default ``(params.V,)``.

    Returns
    -------
    Stiffness
        ``lambda_fast`` (max |eigenvalue| of the sliding Jacobian at the fixed
        point and at the compacted state, over the drive velocities),
        ``lambda_slow`` (max(min |eigenvalue| at the fixed points, 1/t_end)),
        ``ratio = lambda_fast / lambda_slow`` and the eigenvalues.
    """
    inertia = params.m > 0 if inertia is None else bool(inertia)
    vels = [params.V] if velocities is None else list(velocities)
    lf, ls = 0.0, math.inf
    allev: list = []
    for V in vels:
        ev_fixed, ev_compact = _drive_eigenvalues(params.replace(V=float(V)), inertia)
        lf = max(lf, float(np.abs(ev_fixed).max()), float(np.abs(ev_compact).max()))
        ls = min(ls, float(np.abs(ev_fixed).min()))
        allev += list(ev_fixed) + list(ev_compact)
    ls = max(ls, 1.0 / float(t_end))
    return Stiffness(lambda_fast=lf, lambda_slow=ls, ratio=lf / ls, eigenvalues=np.array(allev))


def rk4_amplification(w):
    """Stability function of classical RK4, ``R(w) = 1 + w + w^2/2 + w^3/6 + w^4/24``."""
    return 1.0 + w * (1.0 + w / 2.0 * (1.0 + w / 3.0 * (1.0 + w / 4.0)))


def rk4_default_step(eigenvalues, t_end: float) -> float:
    """The default RK4 step ``min(DEFAULT_STEP_FACTOR / max |lambda|, t_end / MIN_STEPS_PER_RUN)`` of a set of
    eigenvalues (1/s) of the sliding Jacobian (module docstring); ``t_end / MIN_STEPS_PER_RUN`` where all are 0."""
    fast = float(np.max(np.abs(eigenvalues), initial=0.0))
    return min(DEFAULT_STEP_FACTOR / fast if fast > 0 else math.inf, float(t_end) / MIN_STEPS_PER_RUN)


def rk4_amplified_mode(eigenvalues, dt: float) -> tuple[complex, float] | None:
    """The decaying mode (``Re lambda < 0``) that RK4 with step ``dt`` amplifies most, with ``|R(dt lambda)|``;
    None where every decaying mode keeps ``|R(dt lambda)| <= 1``."""
    ev = np.asarray(eigenvalues, dtype=complex)
    dec = ev[ev.real < 0]
    if dec.size == 0:
        return None
    amp = np.abs(rk4_amplification(dt * dec))
    i = int(np.argmax(amp))
    return (complex(dec[i]), float(amp[i])) if amp[i] > 1.0 else None


#: points of the scan along a ray that brackets the edge of the RK4 stability region (rk4_step_bound)
_RAY_POINTS = 512


def rk4_step_bound(eigenvalues) -> float:
    """The longest RK4 step that amplifies no decaying mode of ``eigenvalues``: over each ``Re lambda < 0``, the
    first ``h`` where ``|R(h lambda)|`` exceeds 1 (a scan of ``h |lambda|`` up to 4, past the region's edge,
    then bisection); ``inf`` without a decaying mode."""
    ev = np.asarray(eigenvalues, dtype=complex)
    bound = math.inf
    for lam in ev[ev.real < 0]:
        u = lam / abs(lam)
        w = np.linspace(0.0, 4.0, _RAY_POINTS + 1)[1:]
        out = np.nonzero(np.abs(rk4_amplification(w * u)) > 1.0)[0]
        lo, hi = (w[out[0] - 1] if out[0] > 0 else 0.0), w[out[0]]
        for _ in range(60):
            mid = 0.5 * (lo + hi)
            lo, hi = (mid, hi) if abs(rk4_amplification(mid * u)) <= 1.0 else (lo, mid)
        bound = min(bound, lo / abs(lam))
    return bound


def check_rk4_step(params: Params, dt: float, *, inertia: bool | None = None, velocities=None,
                   where: str = "") -> None:
    """Raise :class:`IntegrationError` if RK4 with step dt amplifies a decaying mode.

    The eigenvalues ``lambda`` of the sliding Jacobian at the fixed point and at
    the compacted state (those of :func:`stiffness`) with ``Re lambda < 0`` must
    satisfy ``|R(dt lambda)| <= 1`` (R the RK4 stability function; on the
    negative real axis this is ``dt <= RK4_STABILITY_LIMIT/|lambda|``).  Otherwise the fixed
    step turns a decaying mode into a growing one: the run diverges, or, with
    stick events, chatters between spurious sticks and slips (no NaN to
    notice), so it is refused up front.

    Parameters
    ----------
    params : Params
    dt : float
        The RK4 step (s).
    inertia, velocities
        As in :func:`stiffness`.
    where : str
        Appended to the step in the message (e.g. ``" at point 3"``).
    """
    st = stiffness(params, 1.0, inertia=inertia, velocities=velocities)
    mode = rk4_amplified_mode(st.eigenvalues, dt)
    if mode is not None:
        lam, amp = mode
        lf = st.lambda_fast
        raise IntegrationError(
            f"RK4 step dt={dt:.3g} s{where} is outside the RK4 stability region: the decaying mode "
            f"lambda = {lam.real:.4g}{lam.imag:+.4g}j 1/s of the sliding Jacobian is amplified by "
            f"|R(dt lambda)| = {amp:.3g} per step; likely cause: stiff parameters (fastest rate "
            f"lambda_fast = {lf:.3g} 1/s), the RK4 stability limit is ~{RK4_STABILITY_LIMIT:.4g}/lambda_fast = "
            f"{RK4_STABILITY_LIMIT / lf:.3g} s; use a smaller dt (default {DEFAULT_STEP_FACTOR / lf:.3g} s) "
            f"or method='rodas4'")


def default_dt(params: Params, t_end: float, *, inertia: bool | None = None, velocities=None) -> float:
    """Default RK4 step: ``min(DEFAULT_STEP_FACTOR / lambda_fast, t_end / MIN_STEPS_PER_RUN)``.

    ``0.5/lambda_fast`` is well inside RK4's stability interval
    (``RK4_STABILITY_LIMIT/|lambda|`` on the negative real axis) and resolves the
    fastest mode with ~1e-4 local relative error per step.  Arguments as in
    :func:`stiffness`.
    """
    st = stiffness(params, t_end, inertia=inertia, velocities=velocities)
    return rk4_default_step(st.eigenvalues, t_end)
