"""The RK4 step rule of any model: the default step and the stability bound on a spectrum.

The rule works on a set of eigenvalues ``lambda`` of the Jacobian of the
sliding field: those of the compiled Jacobian of any model file,
:func:`granfric.simulation.engine_run.rk4_spectrum` (at steady sliding, at the
start and at the rest state sliding at the drive velocity; for the paper's
model ``lzh`` the compacted state ``z = 0``, where the velocity damping
``nu (z_m - z)/(R m)`` is largest), applied by
:func:`granfric.simulation.engine_run.rk4_step`.

Classical RK4 is stable for ``h lambda`` inside ``|R(h lambda)| <= 1`` with
``R(w) = 1 + w + w^2/2 + w^3/6 + w^4/24``; on the negative real axis the
region ends at :data:`RK4_STABILITY_LIMIT` (about 2.785; Hairer & Wanner,
*Solving Ordinary Differential Equations II*, Sec. IV.2), computed below as
the real root of ``R(w) = 1``, ``w != 0``.  The default step
``DEFAULT_STEP_FACTOR / max |lambda|`` (:func:`rk4_default_step`) is 0.18 of
the stability bound ``RK4_STABILITY_LIMIT / |lambda|`` on the negative real
axis and ``1/(4 pi)`` of the shortest period ``2 pi / omega``
(``omega = |Im lambda| <= |lambda|``), at most ``t_end / MIN_STEPS_PER_RUN``;
:func:`rk4_amplified_mode` and :func:`rk4_step_bound` say where a given step
leaves the stability region.
"""
from __future__ import annotations

import math

import numpy as np

__all__ = ["DEFAULT_STEP_FACTOR", "MIN_STEPS_PER_RUN", "RK4_STABILITY_LIMIT", "rk4_amplification",
           "rk4_amplified_mode", "rk4_default_step", "rk4_step_bound"]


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
