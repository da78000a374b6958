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
same keys for every model, from :func:`stability_point`, the steady friction and
its slope (Eqs. 11, 12 for the paper's model), where the label of l1 comes from,
the distance to a Bautin point where l1 is undecided, and, without a Hopf
point, the sign of dF_c/dV at this V.  Every number comes from the model's
generated modules (:mod:`granfric.analysis.generated`): a warm process does no
symbolic work.
"""
from __future__ import annotations

from dataclasses import dataclass, field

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
        First Lyapunov coefficient at ``(k*, V)`` (inertial when ``m > 0``) and
        its error estimate, as :func:`granfric.analysis.hopf.reported_l1` states
        them (the double route's, or the midpoint and half-width of
        ``l1_enclosure`` where that excludes the double); and the label: ``subcritical`` / ``supercritical`` only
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
    from granfric.analysis.hopf import critical_stiffness, hopf_curve, hopf_frequency, k_star_route, reported_l1
    where = "inertial" if inertia else "quasi-static"
    out: dict = dict(k=critical_stiffness(p, inertia), omega=None, l1=None, err=None, label=None, enc=None,
                     route=k_star_route(p, inertia))
    if out["k"] is None:
        return out
    out["omega"] = hopf_frequency(p, out["k"], inertia)
    if not normal_form:
        return out
    try:
        c = hopf_curve(p, [p["V"]], inertia, certify="all")
    except (ModelError, ParameterError) as exc:
        notes.append(f"l1 at k* ({where}): {exc}")
        return out
    lo, hi = float(c.l1_lo[0]), float(c.l1_hi[0])
    # the double route loses digits where the spectrum is stiff (wet: -149.79691, its enclosure -149.797503143)
    stated = reported_l1(float(c.l1[0]), float(c.l1_err[0]), lo, hi, bool(c.certified[0]))
    out.update(omega=float(c.omega[0]), l1=stated["l1"], err=stated["l1_err"], label=str(c.criticality[0]),
               enc=(lo, hi))
    if c.degenerate_reason is not None:
        notes.append(f"l1 at k* ({where}): {c.degenerate_reason}")
    return out


_NONE = dict(k=None, omega=None, l1=None, err=None, label=None, enc=None, route=None)


def stability_point(p: ModelParams) -> StabilityPoint:
    """Steady sliding, spectrum, k* (both ways), omega and the certified l1 of ``p.model`` at ``p``."""
    from granfric.analysis.hopf import jacobian_at, model_info, steady_values
    info = model_info(p)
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
    return StabilityPoint(info["name"], dict(p), dict(zip(["s", "v", *info["state"]], map(float, y))), route,
                          list(lam), bool(np.all(lam.real < 0)), main["k"], qs["k"], h["omega"], qs["omega"],
                          h["l1"], h["err"], h["label"], h["enc"], notes, main["route"], qs["route"])


def summary(*, params: dict, units: dict, model: dict, fixed_point: dict, k_star, k_star_quasistatic, omega,
            no_hopf_reason: str | None, F_c, dFc_dV, eigenvalues, stable: bool, l1, criticality, l1_enclosure,
            bautin_distance, criticality_note) -> dict:
    """The dict of :func:`stability_report`, its keys in their order.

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


def _no_hopf_reason(dFc_dV: float | None) -> str:
    """:data:`NO_HOPF`, with the sign of the steady friction's slope at this V where it has a closed form."""
    if dFc_dV is None or not np.isfinite(dFc_dV):
        return NO_HOPF
    kind = ("velocity-strengthening" if dFc_dV > 0 else "velocity-weakening" if dFc_dV < 0
            else "velocity-neutral")
    sign = ">" if dFc_dV > 0 else "<" if dFc_dV < 0 else "="
    return f"{NO_HOPF}; steady friction is {kind} at this V: dF_c/dV = {dFc_dV:.6g} kg/s {sign} 0"


#: relative range of V, each way, searched for a Bautin point near an undecided l1, and the points of the scan
BAUTIN_SPAN, BAUTIN_SCAN = 2.0, 65


def _bautin_distance(p: ModelParams, inertia: bool) -> float | None:
    """``|V - V_B| / V_B`` (an upper bound) to the nearest certified Bautin point within a factor
    :data:`BAUTIN_SPAN` in V (:func:`granfric.analysis.hopf.bautin_points`), or None when there is none."""
    from granfric.analysis.hopf import bautin_points
    V = p["V"]
    near = [b.V_interval for b in bautin_points(p, V / BAUTIN_SPAN, BAUTIN_SPAN * V, n=BAUTIN_SCAN,
                                                inertia=inertia) if b.V_interval]
    return min(max(abs(V - iv[0]), abs(V - iv[1])) / iv[0] for iv in near) if near else None


def _criticality_note(r: StabilityPoint) -> str | None:
    """The notes of ``r`` and where its label comes from: the ball enclosure of l1, or that it contains 0."""
    notes = list(r.notes)
    if r.criticality in ("subcritical", "supercritical") and r.l1_enclosure is not None:
        notes.append("from the ball enclosure of l1")
    elif r.criticality == "undecided":
        notes.append("the enclosure of l1 contains 0: the sign is not certified")
    return "; ".join(notes) or None


def stability_report(p: ModelParams) -> dict:
    """The stability summary of ``granfric stability --json`` as a plain dict (SI units), for any model.

    Keys: ``params``, ``units``, ``model`` (name, inertia, state, how steady sliding and k* were found,
    can_stick, reference), ``fixed_point`` (``s``, ``v`` and each state variable), ``k_star`` (with
    inertia, Eq. 9 for the paper's model; None when ``m = 0``), ``k_star_quasistatic`` (Eq. 10),
    ``omega``, ``hopf`` (``exists``, ``reason``: :data:`NO_HOPF` and the sign of ``dF_c/dV`` where known),
    ``F_c`` (Eq. 11), ``dFc_dV`` (Eq. 12, corrected), ``eigenvalues``, ``stable``, ``l1`` (double route),
    ``criticality`` ('subcritical' / 'supercritical' only when ``l1_enclosure``, a rigorous ``[lo, hi]``,
    excludes 0; 'degenerate' when l1 = 0 by derivation; else 'undecided'), ``l1_enclosure``,
    ``bautin_distance`` (when undecided: relative distance in V to the nearest certified Bautin point within
    a factor :data:`BAUTIN_SPAN`, None if there is none) and ``criticality_note``.
    """
    from granfric.analysis.hopf import model_info, steady_friction_at
    r = stability_point(p)
    info = model_info(p)
    inertia = p["m"] > 0
    fric = steady_friction_at(p)
    F_c, slope = fric if fric is not None else (p["k"] * r.fixed_point["s"], None)
    hopf = (r.k_star if inertia else r.k_star_quasistatic) is not None
    return summary(
        params=dict(p), units=info["units"],
        model={"name": info["name"], "inertia": inertia, "state": info["state"], "steady_state": r.steady_route,
               "k_star_route": r.k_star_route, "k_star_route_quasistatic": r.k_star_route_quasistatic,
               "can_stick": info["can_stick"], "reference": info["reference"]},
        fixed_point=r.fixed_point, k_star=r.k_star, k_star_quasistatic=r.k_star_quasistatic, omega=r.omega,
        no_hopf_reason=None if hopf else _no_hopf_reason(slope), F_c=F_c, dFc_dV=slope, eigenvalues=r.eigenvalues,
        stable=r.stable, l1=r.l1, criticality=r.criticality, l1_enclosure=r.l1_enclosure,
        bautin_distance=_bautin_distance(p, inertia) if r.criticality == "undecided" else None,
        criticality_note=_criticality_note(r))
