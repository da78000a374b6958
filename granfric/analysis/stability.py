"""The stability summary of one parameter point: fixed point, k*, omega, friction, eigenvalues, l1.

:func:`stability_report` gathers the derived quantities of
:mod:`granfric.analysis.numeric` and the Hopf criticality of
:mod:`granfric.analysis.hopf` into one plain dict (SI units), the JSON contract
of ``granfric stability --json``.
"""
from __future__ import annotations

from granfric.analysis import numeric as N
from granfric.analysis.hopf import hopf_summary
from granfric.model.params import PARAM_INFO, Params

__all__ = ["stability_report"]

_BETA_NOTE = "no genuine Hopf point: beta/R <= nu/eta, the steady state is stable for every k (Sec. IV C)"


def _no_hopf_reason(p: Params) -> str:
    ratio = p.beta * p.eta / (p.R * p.nu)
    if abs(ratio - 1) <= 1e-9:
        return ("degenerate: beta/R = nu/eta to within round-off (Eq. 13): F_c does not depend on V "
                "and there is no Hopf point")
    if ratio < 1:
        return _BETA_NOTE
    return "no genuine Hopf point (k* <= 0, omega^2 <= 0 or a non-negative third eigenvalue)"


def stability_report(p: Params) -> dict:
    """The stability summary of ``granfric stability --json`` as a plain dict (SI units).

    ``l1`` (double route), ``l1_enclosure`` (``[lo, hi]``, ball arithmetic),
    ``criticality`` ('subcritical' / 'supercritical' only when the enclosure
    excludes 0, else 'undecided'; 'degenerate' for the quasi-static centre),
    ``bautin_distance`` (relative distance in V to the nearest Bautin point when
    undecided) and ``criticality_note`` are those of
    :func:`granfric.analysis.hopf.hopf_summary` at k = k*(V).
    """
    fp = N.fixed_point(p)
    inertial = not p.quasistatic
    ev = N.eigenvalues(p)
    k_in = float(N.k_star(p)) if inertial else None
    k_qs = float(N.k_star_quasistatic(p))
    hopf = bool(N.has_hopf(p))
    omega = float(N.hopf_omega(p))
    out = {
        "params": p.as_dict(),
        "units": {**{n: u[0] for n, u in PARAM_INFO.items()}, "fixed_point": "m, m/s", "k_star": "N/m",
                  "omega": "rad/s", "F_c": "N", "dFc_dV": "kg/s", "eigenvalues": "1/s"},
        "model": {"inertia": inertial, "stress_coupled": p.stress_coupled},
        "fixed_point": {key: float(fp[key]) for key in ("s", "l", "v", "z")},
        "k_star": k_in,
        "k_star_quasistatic": k_qs,
        "omega": omega,
        "hopf": {"exists": hopf, "reason": None if hopf else _no_hopf_reason(p)},
        "F_c": float(N.steady_friction(p)),
        "dFc_dV": float(N.steady_friction_slope(p)),
        "eigenvalues": [[float(e.real), float(e.imag)] for e in ev],
        "stable": N.is_stable(p),
    }
    extra = hopf_summary(p) if hopf else {}
    out["l1"] = extra.get("l1")
    out["criticality"] = extra.get("criticality")
    for key in ("l1_enclosure", "bautin_distance", "criticality_note"):
        out[key] = extra.get(key)
    return out
