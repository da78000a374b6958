"""The stability summary of one point of any model, as the plain dict of ``granfric stability --model M --json``.

The keys are those of :func:`granfric.analysis.stability.stability_report` (the
built-in model's summary), with ``params`` holding the model's own parameters
and ``m``, ``k``, ``V``, and ``fixed_point`` holding ``s``, ``v`` and each state
variable by name.
"""
from __future__ import annotations

from functools import cache

import numpy as np
import sympy as sp

from granfric.analysis.model_stability import model_stability
from granfric.model.linear import steady_friction, steady_friction_slope
from granfric.model.spec import Model, ModelParams

__all__ = ["NO_HOPF", "model_stability_report"]

#: the ``hopf.reason`` of a point without a Hopf point
NO_HOPF = "no positive k at which a pair crosses the imaginary axis transversally"


@cache
def _friction_fns(model: Model):
    Fc = steady_friction(model)
    if Fc is None:
        return None
    return (sp.lambdify(model.parameter_symbols, Fc, "numpy"),
            sp.lambdify(model.parameter_symbols, steady_friction_slope(model), "numpy"))


def _units(model: Model) -> dict:
    return {**{p.name: p.unit for p in model.all_parameters},
            "fixed_point": "s [m], v [m/s], each state variable in the unit of its evolution law times s",
            "k_star": "N/m", "omega": "rad/s", "F_c": "N", "dFc_dV": "kg/s", "eigenvalues": "1/s"}


def _friction(model: Model, p: ModelParams, fixed_point: dict) -> tuple[float, float | None]:
    fns = _friction_fns(model)
    if fns is None:      # numeric steady state: F_c = k s*, no closed-form slope
        return p["k"] * fixed_point["s"], None
    return float(fns[0](*p.values())), float(fns[1](*p.values()))


def model_stability_report(model: Model, p: ModelParams) -> dict:
    """The summary of ``granfric stability --model``: fixed point, k*, omega, friction, eigenvalues, l1 (SI)."""
    r = model_stability(model, p)
    F_c, slope = _friction(model, p, r.fixed_point)
    hopf = r.k_star is not None
    enclosure = getattr(r, "l1_enclosure", None)
    return {
        "params": dict(p),
        "units": _units(model),
        "model": {"name": model.name, "inertia": p["m"] > 0, "state": list(model.state),
                  "steady_state": r.steady_route, "k_star_route": r.k_star_route,
                  "k_star_route_quasistatic": r.k_star_route_quasistatic, "can_stick": model.can_stick,
                  "reference": model.reference},
        "fixed_point": r.fixed_point,
        "k_star": r.k_star,
        "k_star_quasistatic": r.k_star_quasistatic,
        "omega": r.omega,
        "hopf": {"exists": hopf, "reason": None if hopf else NO_HOPF},
        "F_c": F_c,
        "dFc_dV": slope,
        "eigenvalues": [[float(np.real(e)), float(np.imag(e))] for e in r.eigenvalues],
        "stable": r.stable,
        "l1": r.l1,
        "criticality": r.criticality,
        "l1_enclosure": None if enclosure is None else [float(enclosure[0]), float(enclosure[1])],
        "bautin_distance": None,
        "criticality_note": "; ".join(r.notes) or None,
    }
