"""States of the sliding system: steady sliding of any model, perturbed as the paper's captions do."""
from __future__ import annotations

import math

import numpy as np

from granfric.analysis.hopf import steady_values
from granfric.model.params import ParameterError
from granfric.model.quasistatic import friction_and_slope
from granfric.model.values import ModelParams

__all__ = ["fixed_point_state"]


def fixed_point_state(params: ModelParams, dz: float = 0.0) -> np.ndarray:
    """Steady sliding ``(s_c, V, q_c...)`` of ``params.model``, its first state variable shifted by ``dz``.

    ``v_c`` and ``q_c`` are the steady state of the model's linear analysis,
    :func:`granfric.analysis.hopf.steady_values` (for the paper's model
    ``lzh`` the fixed point of Eq. 8, ``lzh-coupled`` with Eq. 7).  ``s_c`` is
    the force balance there, ``k s_c = F(v_c, q_c)`` (Eq. 11 for the paper's
    model: the spring carries the steady friction), evaluated from the model's
    friction (:func:`~granfric.model.quasistatic.friction_and_slope`), so that
    ``dv/dt`` vanishes at the returned state to the round-off of one evaluation.
    The ranges of the state are not checked
    (:func:`granfric.simulation.batch.fixed_point_start` does).

    Parameters
    ----------
    params : ModelParams
        The values of any model (``granfric.preset("dry")``, ``load_model(name).values(...)``).
    dz : float
        Perturbation added to the first state variable (the paper's z, m); the fig:f5 and
        fig:f7 captions use ``z_0 = z_c - epsilon``, i.e. ``dz = -epsilon``.

    Returns
    -------
    ndarray
        ``(s_c, v_c, q_c + dz, ...)`` in SI (lzh: m, m/s, m).

    Raises
    ------
    ParameterError
        ``dz`` not finite, or ``dz != 0`` for a model without a state variable.
    """
    dz = float(dz)
    if not math.isfinite(dz):
        raise ParameterError(f"dz must be finite, got {dz!r}")
    y = np.array(steady_values(params)[0], dtype=float)
    model = params.model
    F = friction_and_slope(model)(y[1], *y[2:], *(params[n] for n in model.parameter_names))[0]
    y[0] = float(F) / params["k"]
    if y.size < 3:
        if dz != 0.0:
            raise ParameterError(f"dz = {dz!r}, but model {params.model.name!r} has no state variable")
        return y
    y[2] += dz
    return y
