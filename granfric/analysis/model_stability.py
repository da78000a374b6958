"""Linear stability and the Hopf normal form of any :class:`~granfric.model.spec.Model`, numerically.

Everything is evaluated from the sympy derivations of :mod:`granfric.model.linear`:
steady sliding (closed form where sympy solved it, else a numeric root, and the
result says which), the Jacobian and its eigenvalues, the Hurwitz verdict,
the critical stiffness k* with inertia and quasi-static, the Hopf frequency,
and the first Lyapunov coefficient at k* with its ball enclosure and certified
label (:func:`granfric.analysis.model_hopf.model_hopf_curve` at the one drive
velocity).  The point machinery (steady sliding, Jacobian, k*) lives in
:mod:`granfric.analysis.model_hopf` and is re-exported here.  No line of this
module knows which model it is given.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from granfric.analysis.model_hopf import jacobian_at, k_star_route, model_hopf_curve, model_k_star, steady_values
from granfric.model.params import ParameterError
from granfric.model.spec import Model, ModelError, ModelParams

__all__ = ["ModelStability", "jacobian_at", "model_k_star", "model_stability", "steady_values"]


@dataclass(frozen=True)
class ModelStability:
    """Steady sliding of a model at one parameter point, and its stability.

    Attributes
    ----------
    model : str
    params : dict of str to float
        Every parameter (the model's, then ``m``, ``k``, ``V``), SI.
    fixed_point : dict of str to float
        ``s`` (m), ``v`` (m/s) and each state variable by name.
    steady_route : str
        ``"symbolic"`` (sympy solved steady sliding) or ``"numeric"``.
    eigenvalues : list of complex
        Of the Jacobian at steady sliding (with inertia when ``m > 0``).
    stable : bool
        Every eigenvalue in the left half-plane.
    k_star, k_star_quasistatic : float or None
        Critical stiffness (N/m) with inertia and in the quasi-static reduction.
    omega, omega_quasistatic : float or None
        Hopf angular frequency (rad/s) at ``k = k*``.
    l1, l1_err, criticality : float, float, str or None
        First Lyapunov coefficient at ``(k*, V)`` (inertial when ``m > 0``), its
        error estimate, and the label: ``subcritical`` / ``supercritical`` only
        when ``l1_enclosure`` excludes 0, ``degenerate`` only when l1 = 0 by
        derivation (the notes say why), else ``undecided``.
    l1_enclosure : (float, float) or None
        Rigorous enclosure of l1 at the exact point on the Hopf curve at this V
        (``(-inf, inf)`` when the ball route could not certify a step).
    notes : list of str
    k_star_route, k_star_route_quasistatic : str or None
        How k* was found (:func:`granfric.analysis.model_hopf.k_star_route`):
        ``"symbolic"`` (roots of the derived Hopf condition) or ``"numeric"``
        (numpy eigenvalues of the numeric Jacobian, for states too large for
        symbolic Hurwitz determinants or without closed-form steady sliding).
    """

    model: str
    params: dict
    fixed_point: dict
    steady_route: str
    eigenvalues: list
    stable: bool
    k_star: float | None
    k_star_quasistatic: float | None
    omega: float | None
    omega_quasistatic: float | None
    l1: float | None
    l1_err: float | None
    criticality: str | None
    l1_enclosure: tuple[float, float] | None = None
    notes: list = field(default_factory=list)
    k_star_route: str | None = None
    k_star_route_quasistatic: str | None = None


def _hopf_at(model: Model, p: ModelParams, inertia: bool, notes: list, normal_form: bool = True) -> dict:
    """k*, omega and (with ``normal_form``) l1, its estimate, enclosure and label at ``p.V``."""
    where = "inertial" if inertia else "quasi-static"
    out: dict = dict(k=model_k_star(model, p, inertia), omega=None, l1=None, err=None, label=None, enc=None,
                     route=k_star_route(model, inertia))
    if out["k"] is None:
        return out
    lam = np.linalg.eigvals(jacobian_at(model, p.replace(k=out["k"]), inertia))
    out["omega"] = float(np.max(np.abs(lam.imag)))
    if not normal_form:
        return out
    try:
        c = model_hopf_curve(model, p, [p["V"]], inertia, certify="all")
    except (ModelError, ParameterError) as exc:
        notes.append(f"l1 at k* ({where}): {exc}")
        return out
    out.update(omega=float(c.omega[0]), l1=float(c.l1[0]), err=float(c.l1_err[0]),
               label=str(c.criticality[0]), enc=(float(c.l1_lo[0]), float(c.l1_hi[0])))
    if c.degenerate_reason is not None:
        notes.append(f"l1 at k* ({where}): {c.degenerate_reason}")
    return out


def model_stability(model: Model, p: ModelParams) -> ModelStability:
    """Steady sliding, spectrum, k* (both ways), omega and the certified l1 of ``model`` at ``p``."""
    inertia = p["m"] > 0
    y, route = steady_values(model, p)
    names = ["s", "v", *model.state]
    lam = np.linalg.eigvals(jacobian_at(model, p, inertia))
    notes: list[str] = []
    main = _hopf_at(model, p, True, notes) if inertia else None
    try:
        qs = _hopf_at(model, p.replace(m=0.0), False, notes, normal_form=not inertia)
    except ModelError as exc:       # no explicit quasi-static velocity
        notes.append(str(exc))
        qs = dict(k=None, omega=None, l1=None, err=None, label=None, enc=None, route=None)
    h = main if main is not None else qs
    return ModelStability(model.name, dict(p), dict(zip(names, map(float, y))), route, list(lam),
                          bool(np.all(lam.real < 0)), h["k"], qs["k"], h["omega"], qs["omega"], h["l1"], h["err"],
                          h["label"], h["enc"], notes, h["route"], qs["route"])
