"""States of the sliding system: the fixed point (Eq. 8), perturbed as the paper's captions do."""
from __future__ import annotations

import math
from functools import cache

import numpy as np
import sympy as sp

from granfric.analysis.numeric import lambdified
from granfric.model.equations import PARAM_SYMBOLS, STATE, friction
from granfric.model.params import ParameterError, Params

__all__ = ["fixed_point_state"]

_s, _v, _z = STATE


def fixed_point_state(params: Params, dz: float = 0.0) -> np.ndarray:
    """Fixed point ``(s_c, v_c, z_c)`` of the sliding system, z shifted by ``dz``.

    ``v_c`` and ``z_c`` are the closed form of Eq. (8) (Eq. 7 with A != 0) from
    :func:`granfric.model.derivation.derive`.  ``s_c`` is the force balance at
    that point, ``k s_c = F(z_c, v_c)`` (Eq. 11: the spring carries the steady
    friction), evaluated from the friction of Eq. (2), so that ``dv/dt``
    vanishes at the returned state to the round-off of one evaluation.

    Parameters
    ----------
    params : Params
    dz : float
        Perturbation added to z (m); the fig:f5 and fig:f7 captions use
        ``z_0 = z_c - epsilon``, i.e. ``dz = -epsilon``.

    Returns
    -------
    ndarray
        ``(s_c, v_c, z_c + dz)`` in m, m/s, m.
    """
    dz = float(dz)
    if not math.isfinite(dz):
        raise ParameterError(f"dz must be finite, got {dz!r} m")
    vals = tuple(params.as_dict().values())
    inertia, coupled = not params.quasistatic, params.stress_coupled
    vc = float(lambdified("fp_v", inertia, coupled)(*vals))
    zc = float(lambdified("fp_z", inertia, coupled)(*vals))
    sc = float(_friction()((0.0, vc, zc), vals)) / params.k
    return np.array([sc, vc, zc + dz])


@cache
def _friction():
    """``F(z, v)`` of Eq. (2) as a numpy function of ``((s, v, z), params)``."""
    return sp.lambdify((STATE, PARAM_SYMBOLS), friction(_z, _v), modules="numpy")
