"""States of the sliding system: the fixed point (Eq. 8), perturbed as the paper's captions do."""
from __future__ import annotations

import math

import numpy as np

from granfric.model.params import ParameterError, Params

__all__ = ["fixed_point_state"]


def fixed_point_state(params: Params, dz: float = 0.0) -> np.ndarray:
    """Fixed point ``(s_c, v_c, z_c)`` of the sliding system, z shifted by ``dz``.

    Eq. (8) of the paper for A = 0: ``v_c = V``, ``z_c = z_m eta V/(R + eta V)``,
    ``k s_c = F_d + z_m (beta + nu V)/(R + eta V)`` (Eq. 11).  With A != 0
    (Eq. 7) the linear system ``z/eta + V (z - z_m)/R = A k s/eta``,
    ``k s = F_d + c (z_m - z)``, ``c = (beta + nu V)/R`` gives
    ``z_c = (A (F_d + c z_m) + eta V z_m / R) / (1 + eta V / R + A c)``.

    Parameters
    ----------
    params : Params
    dz : float
        Perturbation added to z (the fig:f5 and fig:f7 captions use
        ``z_0 = z_c - epsilon``, i.e. ``dz = -epsilon``).
    """
    p = params
    c = (p.beta + p.nu * p.V) / p.R
    if p.A != 0.0:
        zc = (p.A * (p.F_d + c * p.z_m) + p.eta * p.V * p.z_m / p.R) / (1.0 + p.eta * p.V / p.R + p.A * c)
    else:
        zc = p.z_m * p.eta * p.V / (p.R + p.eta * p.V)
    Fc = p.F_d + c * (p.z_m - zc)
    dz = float(dz)
    if not math.isfinite(dz):
        raise ParameterError(f"dz must be finite, got {dz!r} m")
    return np.array([Fc / p.k, p.V, zc + dz])
