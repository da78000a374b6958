"""Why a run left the finite range: the message of :class:`~granfric.simulation.result.IntegrationError`."""
from __future__ import annotations

import math

from granfric.model.params import Params
from granfric.simulation.result import IntegrationError
from granfric.simulation.stiffness import RK4_STABILITY_LIMIT, stiffness

__all__ = ["ZM_MARGIN", "likely_cause", "nonfinite_error"]

#: a quasi-static state with ``z >= z_m (1 - ZM_MARGIN)`` is at the divergence of the force-balance velocity
ZM_MARGIN = 1e-9


def likely_cause(p: Params, inertia: bool, y, method: str, dt: float | None, stick: bool = True) -> str:
    """The most likely reason why the state ``y = (s, v, z)`` is about to leave the finite range.

    Checked in order: the ``stick=False`` continuation below v = 0 (outside the
    range ``v > 0`` of Eq. 2), the quasi-static velocity at ``z -> z_m`` (Eq. 2
    with m = 0 divides by ``z_m - z``), an RK4 step beyond
    :data:`~granfric.simulation.stiffness.RK4_STABILITY_LIMIT` ``/ lambda_fast``,
    the stress coupling of Eq. (7); else a generic hint.
    """
    _s, v, z = (float(q) for q in y)
    if not stick and v < 0:
        return ("stick=False: the sliding equations are continued to v < 0 (outside the range v > 0 of "
                "Eq. 2), where the continuation diverges; use stick=True")
    if not inertia and (not math.isfinite(z) or z >= p.z_m * (1 - ZM_MARGIN)):
        return "z reached z_m, where the quasi-static velocity R (k s - F(z,0))/(nu (z_m - z)) diverges"
    if method == "rk4" and dt is not None:
        lf = stiffness(p, 1.0, inertia=inertia).lambda_fast
        if dt * lf > RK4_STABILITY_LIMIT:
            return (f"RK4 step dt={dt:.3g} s exceeds the stability limit ~{RK4_STABILITY_LIMIT:.4g}/lambda_fast "
                    f"= {RK4_STABILITY_LIMIT / lf:.3g} s; use a smaller dt or method='rodas4'")
    if p.A != 0.0:
        return "the stress coupling A k s drives z out of [0, z_m] and the state diverges; check A and k"
    return "the parameters drive the state out of the physical range (check k, m and the initial state)"


def nonfinite_error(p: Params, inertia: bool, t: float, y, method: str, dt: float | None,
                    stick: bool = True) -> IntegrationError:
    """The error for a state that became non-finite after time ``t`` (s), ``y`` the last finite state.

    The message names the time, the state ``(s, v, z)``, the method and :func:`likely_cause`.
    """
    y = tuple(float(q) for q in y)
    return IntegrationError(
        f"state became non-finite after t={t:.6g} s, last finite (s, v, z) = ({y[0]:.6g} m, {y[1]:.6g} m/s, "
        f"{y[2]:.6g} m) with method {method!r}: likely cause: "
        f"{likely_cause(p, inertia, y, method, dt, stick)}")
