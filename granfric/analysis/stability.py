"""Linear stability and the Hopf criticality of one parameter point of any model: the summary of
``granfric stability --json``.

:func:`stability_point` evaluates, from the sympy derivations of
:mod:`granfric.model.linear`: steady sliding (closed form where sympy solved it,
else a numeric root, and the result says which), the Jacobian and its
eigenvalues, the Hurwitz verdict, the critical stiffness k* with inertia and
quasi-static, the Hopf frequency, and the first Lyapunov coefficient at k* with
its ball enclosure and certified label (:func:`granfric.analysis.hopf.hopf_curve`
at the one drive velocity).

:func:`stability_report` is that summary as one plain dict (SI units), with the
same keys for every model.  The model files with generated modules (``lzh`` and
``lzh-coupled``, the paper's Eqs. 1-3 and 7) are evaluated through them
(:mod:`granfric.analysis.compiled`: no sympy in a warm process); every other
model through :func:`stability_point`.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from functools import cache

import numpy as np

from granfric.model.errors import ModelError, ParameterError
from granfric.model.values import ModelParams

__all__ = ["NO_HOPF", "StabilityPoint", "stability_point", "stability_report"]

#: the ``hopf.reason`` of a point without a Hopf point
NO_HOPF = "no positive k at which a pair crosses the imaginary axis transversally"
#: units of the results of :func:`stability_report`
RESULT_UNITS = {"fixed_point": "s [m], v [m/s], each state variable in the unit of its evolution law times s",
                "k_star": "N/m", "omega": "rad/s", "F_c": "N", "dFc_dV": "kg/s", "eigenvalues": "1/s"}


@dataclass(frozen=True)
class StabilityPoint:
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
        Critical stiffness (N/m) with inertia (None when ``m = 0``) and in the quasi-static reduction.
    omega, omega_quasistatic : float or None
        Hopf angular frequency (rad/s) at ``k = k*`` of the field at ``p`` (quasi-static when ``m = 0``),
        and of the quasi-static reduction.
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
        How k* was found (:func:`granfric.analysis.hopf.k_star_route`).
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


def _hopf_at(p: ModelParams, inertia: bool, notes: list, normal_form: bool = True) -> dict:
    """k*, omega and (with ``normal_form``) l1, its estimate, enclosure and label at ``p.V``."""
    from granfric.analysis.hopf import critical_stiffness, hopf_curve, jacobian_at, k_star_route
    where = "inertial" if inertia else "quasi-static"
    out: dict = dict(k=critical_stiffness(p, inertia), omega=None, l1=None, err=None, label=None, enc=None,
                     route=k_star_route(p.model, inertia))
    if out["k"] is None:
        return out
    lam = np.linalg.eigvals(jacobian_at(p.replace(k=out["k"]), inertia))
    out["omega"] = float(np.max(np.abs(lam.imag)))
    if not normal_form:
        return out
    try:
        c = hopf_curve(p, [p["V"]], inertia, certify="all")
    except (ModelError, ParameterError) as exc:
        notes.append(f"l1 at k* ({where}): {exc}")
        return out
    out.update(omega=float(c.omega[0]), l1=float(c.l1[0]), err=float(c.l1_err[0]),
               label=str(c.criticality[0]), enc=(float(c.l1_lo[0]), float(c.l1_hi[0])))
    if c.degenerate_reason is not None:
        notes.append(f"l1 at k* ({where}): {c.degenerate_reason}")
    return out


_NONE = dict(k=None, omega=None, l1=None, err=None, label=None, enc=None, route=None)


def stability_point(p: ModelParams) -> StabilityPoint:
    """Steady sliding, spectrum, k* (both ways), omega and the certified l1 of ``p.model`` at ``p``."""
    from granfric.analysis.hopf import jacobian_at, steady_values
    model = p.model
    inertia = p["m"] > 0
    y, route = steady_values(p)
    lam = np.linalg.eigvals(jacobian_at(p, inertia))
    notes: list[str] = []
    main = _hopf_at(p, True, notes) if inertia else _NONE
    try:
        qs = _hopf_at(p.replace(m=0.0), False, notes, normal_form=not inertia)
    except ModelError as exc:       # no explicit quasi-static velocity
        notes.append(str(exc))
        qs = _NONE
    h = main if inertia else qs
    return StabilityPoint(model.name, dict(p), dict(zip(["s", "v", *model.state], map(float, y))), route,
                          list(lam), bool(np.all(lam.real < 0)), main["k"], qs["k"], h["omega"], qs["omega"],
                          h["l1"], h["err"], h["label"], h["enc"], notes, main["route"], qs["route"])


@cache
def _friction_fns(model):
    import sympy as sp

    from granfric.model.linear import steady_friction, steady_friction_slope
    Fc = steady_friction(model)
    if Fc is None:
        return None
    return (sp.lambdify(model.parameter_symbols, Fc, "numpy"),
            sp.lambdify(model.parameter_symbols, steady_friction_slope(model), "numpy"))


def _friction(p: ModelParams, fixed_point: dict) -> tuple[float, float | None]:
    """Steady friction F_c (Eq. 11) and dF_c/dV (Eq. 12, corrected); without a closed form, ``k s*`` and None."""
    fns = _friction_fns(p.model)
    if fns is None:
        return p["k"] * fixed_point["s"], None
    return float(fns[0](*p.values())), float(fns[1](*p.values()))


def summary(*, params: dict, units: dict, model: dict, fixed_point: dict, k_star, k_star_quasistatic, omega,
            no_hopf_reason: str | None, F_c, dFc_dV, eigenvalues, stable: bool, l1, criticality, l1_enclosure,
            bautin_distance, criticality_note) -> dict:
    """The dict of :func:`stability_report`, its keys in their order (both routes build it here).

    ``model`` holds ``name``, ``inertia``, ``state``, ``steady_state``, ``k_star_route``,
    ``k_star_route_quasistatic``, ``can_stick`` and ``reference``; eigenvalues are sorted by
    decreasing real part; non-finite numbers become None.
    """
    def num(x):
        return None if x is None or not np.isfinite(x) else float(x)

    ev = np.asarray(eigenvalues, dtype=complex)
    ev = ev[np.argsort(-ev.real, kind="stable")]
    return {
        "params": params, "units": {**units, **RESULT_UNITS}, "model": model,
        "fixed_point": {n: float(v) for n, v in fixed_point.items()},
        "k_star": num(k_star), "k_star_quasistatic": num(k_star_quasistatic), "omega": num(omega),
        "hopf": {"exists": no_hopf_reason is None, "reason": no_hopf_reason},
        "F_c": num(F_c), "dFc_dV": num(dFc_dV),
        "eigenvalues": [[float(e.real), float(e.imag)] for e in ev], "stable": bool(stable),
        "l1": num(l1), "criticality": criticality,
        "l1_enclosure": None if l1_enclosure is None else [float(l1_enclosure[0]), float(l1_enclosure[1])],
        "bautin_distance": bautin_distance, "criticality_note": criticality_note,
    }


def _generic_report(p: ModelParams) -> dict:
    r = stability_point(p)
    model = p.model
    F_c, slope = _friction(p, r.fixed_point)
    hopf = (r.k_star if p["m"] > 0 else r.k_star_quasistatic) is not None
    return summary(
        params=dict(p), units={q.name: q.unit for q in model.all_parameters},
        model={"name": model.name, "inertia": p["m"] > 0, "state": list(model.state),
               "steady_state": r.steady_route, "k_star_route": r.k_star_route,
               "k_star_route_quasistatic": r.k_star_route_quasistatic, "can_stick": model.can_stick,
               "reference": model.reference},
        fixed_point=r.fixed_point, k_star=r.k_star, k_star_quasistatic=r.k_star_quasistatic, omega=r.omega,
        no_hopf_reason=None if hopf else NO_HOPF, F_c=F_c, dFc_dV=slope, eigenvalues=r.eigenvalues,
        stable=r.stable, l1=r.l1, criticality=r.criticality, l1_enclosure=r.l1_enclosure, bautin_distance=None,
        criticality_note="; ".join(r.notes) or None)


def stability_report(p: ModelParams) -> dict:
    """The stability summary of ``granfric stability --json`` as a plain dict (SI units), for any model.

    Keys: ``params``, ``units``, ``model`` (name, inertia, state, how steady sliding and k* were found,
    can_stick, reference), ``fixed_point`` (``s``, ``v`` and each state variable), ``k_star`` (with
    inertia, Eq. 9 for the paper's model; None when ``m = 0``), ``k_star_quasistatic`` (Eq. 10),
    ``omega``, ``hopf`` (``exists``, ``reason``), ``F_c`` (Eq. 11), ``dFc_dV`` (Eq. 12, corrected),
    ``eigenvalues``, ``stable``, ``l1`` (double route), ``criticality`` ('subcritical' /
    'supercritical' only when ``l1_enclosure``, a rigorous ``[lo, hi]``, excludes 0; 'degenerate'
    when l1 = 0 by derivation; else 'undecided'), ``l1_enclosure``, ``bautin_distance`` (relative
    distance in V to the nearest Bautin point when undecided, where known) and ``criticality_note``.
    """
    from granfric.analysis.compiled import compiled_params, compiled_report
    fast = compiled_params(p)
    return summary(**compiled_report(fast, _bautin_points)) if fast is not None else _generic_report(p)


def _bautin_points(*args, **kwargs):
    """:func:`granfric.analysis.hopf.bautin_points`, imported (with sympy) only where an l1 is undecided."""
    from granfric.analysis.hopf import bautin_points

    return bautin_points(*args, **kwargs)
