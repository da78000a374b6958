"""The analytic chapters of the HTML report: model, the paper's equations, stability, Hopf normal form.

Each function builds one :class:`granfric.report.html.Chapter` from results
computed in the same run (the equations from :mod:`granfric.model`, the
numbers from :mod:`granfric.analysis`); nothing is typed in.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from granfric.model.params import Params, preset
from granfric.report.html import Chapter, Markup, esc, figure, number, paragraph, table
from granfric.report.mathml import mathml

__all__ = ["Eq12Check", "eq12_check", "equations_chapter", "hopf_chapter", "model_chapter", "stability_chapter"]


def _m(expr, lhs=None, label=None, display=True) -> Markup:
    return Markup(mathml(expr, lhs, label=label, display=display))


def model_chapter() -> Chapter:
    """Eqs. (1)-(3), (7), the autonomous field in (s, v, z) and the dimensionless Eqs. (4)-(6)."""
    import sympy as sp

    from granfric.model.equations import (
        STATE,
        TILDE,
        TILDE_STATE,
        dimensional_equations,
        dimensionless_field,
        field,
        friction,
        quasistatic_velocity,
    )
    s, v, z = STATE
    t = sp.Symbol("t")
    eq1, eq3 = dimensional_equations(False)
    _eq1c, eq7 = dimensional_equations(True)
    ch = Chapter("model", "The model")
    ch.add(paragraph("A slider of mass m is dragged at velocity V through a spring of stiffness k over a granular "
                     "layer whose dilatancy z sets the friction. The equations below are the sympy expressions "
                     "of granfric.model.equations, printed: the equation of motion (1) with the friction (2), "
                     "the dilatancy (3), and its stress-coupled form (7)."),
           _m(eq1, label="(1)"), _m(friction(z, v), lhs="F(z, v)", label="(2)"), _m(eq3, label="(3)"),
           _m(eq7, label="(7)"))
    ds, dv, dz = field(True)
    ch.add(paragraph("With the spring stretch s = V t − x and v = dx/dt the system is autonomous in (s, v, z):"),
           *(_m(rhs, lhs=sp.Derivative(x, t)) for x, rhs in zip((s, v, z), (ds, dv, dz))),
           paragraph("Without inertia (m = 0) the velocity follows from the force balance k s = F(z, v):"),
           _m(quasistatic_velocity(), lhs=v))
    lt, vt, zt = TILDE_STATE
    tt = TILDE["t"]
    dl, mdv, dzt = dimensionless_field(False)
    ch.add(paragraph("The dimensionless form, derived by the substitutions of Sec. II (t = t̃ ν/k, x = R x̃, "
                     "z = R z̃, v = ṽ R k/ν, …; l̃ = Ṽ t̃ − x̃ − F̃_d):"),
           _m(dl, lhs=sp.Derivative(lt, tt), label="(4)"),
           _m(mdv, lhs=TILDE["m"] * sp.Derivative(vt, tt), label="(5)"),
           _m(dzt, lhs=sp.Derivative(zt, tt), label="(6)"))
    return ch


def _printed_and_derived() -> dict[str, tuple]:
    """``{equation: (printed, derived, left-hand sides)}``: sympy expressions or tuples of them (None: not printed)."""
    import sympy as sp

    from granfric.model import paper as P
    from granfric.model.derivation import derive
    from granfric.model.equations import STATE, SYMBOLS, TILDE, TILDE_STATE, dimensionless_field, field, friction
    d = derive(True, False)
    qs = derive(False, False)
    _s, v, z = STATE
    nu, eta, R, beta = (SYMBOLS[n] for n in ("nu", "eta", "R", "beta"))
    on_line = {beta: nu * R / eta}
    tt = TILDE["t"]
    lt, vt, zt = TILDE_STATE
    dz_line = field(True, False)[2].subs(on_line)
    return {
        "Eqs. (4)-(6)": (P.EQ4_6, dimensionless_field(False),
                         (sp.Derivative(lt, tt), TILDE["m"] * sp.Derivative(vt, tt), sp.Derivative(zt, tt))),
        "Eq. (7)": (None, field(True, True)[2], "dz/dt"),
        "Eq. (8)": ((P.EQ8["l"], P.EQ8["v"], P.EQ8["z"]), (d["fp_l"], d["fp_v"], d["fp_z"]),
                    (sp.Symbol("l_c"), sp.Symbol("v_c"), sp.Symbol("z_c"))),
        "Eq. (9)": (P.EQ9, d["k_star"].factor(), "k*"),
        "Eq. (10)": (P.EQ10, qs["k_star"], "k*_qs"),
        "Eq. (11)": (P.EQ11, d["F_c"], sp.Symbol("F_c")),
        "Eq. (12)": (P.EQ12_PRINTED, d["dFc_dV"].factor(), "dF_c/dV"),
        "Eq. (13)": (P.EQ13_FS, (friction(z, v) - dz_line * nu).subs(on_line).simplify(), sp.Symbol("F_s")),
        "Eq. (14)": (P.eq14(z, v), sp.limit(dz_line, eta, sp.oo), "dz/dt"),
    }


def _forms_cell(printed, derived, lhs) -> Markup:
    """Printed above derived, each ``lhs = expr`` (one line per component of a tuple)."""
    def lines(x) -> str:
        if x is None:
            return "<em>not printed as a separate expression (compared in granfric.model.verify)</em>"
        xs, ls = (x, lhs) if isinstance(x, tuple) else ((x,), (lhs,))
        return "".join(mathml(e, left) for e, left in zip(xs, ls))
    return Markup(f'<div class="form"><span class="meta">printed</span><div>{lines(printed)}</div></div>'
                  f'<div class="form"><span class="meta">derived</span><div>{lines(derived)}</div></div>')


@dataclass(frozen=True)
class Eq12Check:
    """The independent check of Eq. (12) at one parameter point: central differences of Eq. (11).

    Attributes
    ----------
    params : Params
    step : float
        Relative step of the central difference in V.
    finite_difference, derived, printed : float
        dF_c/dV (kg/s) by the central difference of the printed Eq. (11), from the
        derivation, and from the printed Eq. (12).
    """

    params: Params
    step: float
    finite_difference: float
    derived: float
    printed: float

    @property
    def derived_error(self) -> float:
        """Relative difference of the derived slope from the finite difference."""
        return abs(self.derived - self.finite_difference) / abs(self.finite_difference)

    @property
    def printed_ratio(self) -> float:
        """Printed slope / finite difference."""
        return self.printed / self.finite_difference


def eq12_check(params: Params | None = None, step: float = 1e-4) -> Eq12Check:
    """Central finite difference of the printed Eq. (11) in V against the derived and printed Eq. (12)."""
    import sympy as sp

    from granfric.analysis.numeric import steady_friction_slope
    from granfric.model import paper as P
    from granfric.model.equations import PARAM_SYMBOLS
    p = params or preset("dry")
    eq11 = sp.lambdify(PARAM_SYMBOLS, P.EQ11, modules="math")
    eq12 = sp.lambdify(PARAM_SYMBOLS, P.EQ12_PRINTED, modules="math")
    h = step * p.V
    hi, lo = p.replace(V=p.V + h).as_dict().values(), p.replace(V=p.V - h).as_dict().values()
    fd = (eq11(*hi) - eq11(*lo)) / (2 * h)
    return Eq12Check(p, step, float(fd), float(steady_friction_slope(p)), float(eq12(*p.as_dict().values())))


def equations_chapter(rows: list[dict]) -> Chapter:
    """The printed equations against the derivation, with the erratum of Eq. (12) and its check."""
    forms = _printed_and_derived()
    status = lambda st: Markup(f'<span class="status-{"matches" if st == "matches" else "erratum"}">'
                               f'{esc("matches" if st == "matches" else "erratum")}</span>')
    body = [[r["equation"], _forms_cell(*forms[r["equation"]]) if r["equation"] in forms else "—",
             status(r["status"]), r["check"]] for r in rows]
    chk = eq12_check()
    ch = Chapter("equations", "The paper's equations, checked")
    ch.add(paragraph("Each printed equation is transcribed in granfric.model.paper and compared with the "
                     "derivation by exact symbolic equality, in this run (granfric.model.verify). "
                     f"{sum(r['status'] == 'matches' for r in rows)} of {len(rows)} match."),
           Markup(table(["equation", "printed and derived forms", "status", "independent check"], body)
                  .replace('class="data"', 'class="data eqs"', 1)),
           Markup('<div class="note">'), paragraph("Erratum, Eq. (12). ", next(
               r["status"] for r in rows if r["equation"] == "Eq. (12)").removeprefix("erratum: ")),
           paragraph(f"Independent check at the dry preset (V = {number(chk.params.V, 4, 'm/s')}): the central "
                     f"difference of the printed Eq. (11) with relative step {chk.step:g} gives dF_c/dV = "
                     f"{number(chk.finite_difference, 8, 'kg/s')}; the derived slope is "
                     f"{number(chk.derived, 8, 'kg/s')} (relative difference {chk.derived_error:.1e}); the "
                     f"printed Eq. (12) gives {number(chk.printed, 8, 'kg/s')}, {chk.printed_ratio:.4g} times "
                     "the finite difference."), Markup("</div>\n"))
    return ch


def _eigs(r: dict) -> str:
    return ", ".join(f"{re:.4g}{im:+.4g}i" if im else f"{re:.4g}" for re, im in r["eigenvalues"])


def _hopf_extra(p: Params) -> str:
    """The certified l1 enclosure and flag of :func:`hopf_summary`, where it reports them."""
    from granfric.analysis.compiled import hopf_summary
    h = hopf_summary(p)
    parts = []
    enc = h.get("l1_enclosure")
    if enc is not None:
        parts.append(f"l1 in [{enc[0]:.12g}, {enc[1]:.12g}]")
    if "certified" in h:
        parts.append("certified" if h["certified"] else "not certified")
    if h.get("criticality_note"):
        parts.append(str(h["criticality_note"]))
    return "; ".join(parts) or "—"


def _stability_rows(reports: dict[str, dict]) -> list[list]:
    """One row per quantity (with its unit), one column per preset."""
    R = list(reports.values())
    fp = lambda key, unit: [number(r["fixed_point"][key], 5, unit) for r in R]
    crit = [r.get("criticality") or "no Hopf point" for r in R]
    return [
        ["k (preset)", *(number(r["params"]["k"], 5, "N/m") for r in R)],
        ["V (preset)", *(number(r["params"]["V"], 4, "m/s") for r in R)],
        ["fixed point s_c (Eq. 8)", *fp("s", "m")], ["fixed point z_c (Eq. 8)", *fp("z", "m")],
        ["k* with inertia (Eq. 9)", *(number(r["k_star"], 6, "N/m") for r in R)],
        ["k*_qs without inertia (Eq. 10)", *(number(r["k_star_quasistatic"], 6, "N/m") for r in R)],
        ["Hopf frequency omega", *(number(r["omega"], 5, "rad/s") for r in R)],
        ["steady friction F_c (Eq. 11)", *(number(r["F_c"], 6, "N") for r in R)],
        ["slope dF_c/dV (derived Eq. 12)", *(number(r["dFc_dV"], 5, "kg/s") for r in R)],
        ["eigenvalues at the fixed point (1/s)", *(_eigs(r) for r in R)],
        ["steady sliding", *(Markup(f"<strong>{'stable' if r['stable'] else 'unstable'}</strong>") for r in R)],
        ["Hopf criticality at this V", *crit],
        ["l1 certificate", *(_hopf_extra(preset(n)) if r["hopf"]["exists"] else "—" for n, r in reports.items())],
    ]


def stability_chapter(reports: dict[str, dict]) -> Chapter:
    """Linear stability of every preset at its default k and V."""
    notes = [f"{name}: {r['hopf']['reason']}." for name, r in reports.items() if not r["hopf"]["exists"]]
    ch = Chapter("stability", "Linear stability of every preset").add(
        paragraph("Fixed point (Eq. 8), critical stiffness with inertia (Eq. 9) and without (Eq. 10), Hopf "
                  "frequency, steady friction (Eq. 11) and its slope (derived Eq. 12), the eigenvalues of the "
                  "Jacobian at the fixed point and the verdict, at each preset's own k and V "
                  "(granfric.analysis.stability.stability_report, this run)."),
        table(["quantity", *reports], _stability_rows(reports)))
    if notes:
        ch.add(paragraph("No Hopf point: ", " ".join(notes)))
    return ch


_LABEL_CLASS = {"subcritical": "sub", "supercritical": "sup"}


def _segments_text(curve) -> Markup:
    """The runs of equal criticality, with how many points a ball enclosure certified (where reported)."""
    parts = [f'<span class="{_LABEL_CLASS.get(lab, "other")}">{esc(lab)}</span> for V in '
             f"[{lo:.4g}, {hi:.4g}] m/s" for lo, hi, lab in curve.segments()]
    text = "; ".join(parts) + ". The labels change between neighbouring grid velocities; the Bautin points below "
    text += "locate the changes."
    cert = np.asarray(getattr(curve, "certified", ()), dtype=bool)
    if cert.size == len(curve.V):
        text += f" {int(cert.sum())} of {cert.size} labels certified by a ball enclosure of l1."
    return Markup(text)


def _bautin_row(name: str, b) -> list[str]:
    """One row of the Bautin table; the certified interval of V and the enclosure of l2 where reported."""
    iv, enc = getattr(b, "V_interval", None), getattr(b, "l2_enclosure", None)
    return [name, f"{b.V:.8g}", f"[{iv[0]:.10g}, {iv[1]:.10g}]" if iv else "—", f"{b.k_star:.6g}",
            f"{b.omega:.6g}", f"{b.l2:+.3g}", f"[{enc[0]:.8g}, {enc[1]:.8g}]" if enc else "—",
            _fold_side(b.l2)]


def _fold_side(l2: float) -> str:
    """The side of the Bautin point the fold of cycles emanates into (the sign of l2)."""
    if not np.isfinite(l2):
        return "l2 not determined: the side of the fold of cycles is unknown"
    return "fold of cycles on the subcritical side" if l2 < 0 else "fold of cycles on the supercritical side"


def hopf_chapter(curves: dict, bautin: dict, pngs: dict[str, bytes], n_points: int) -> Chapter:
    """l1 along k*(V) coloured by criticality, the Bautin points, the quasi-static centre."""
    from granfric.report.plots import l1_curve_plot
    ch = Chapter("hopf", "Hopf normal form: sub- or supercritical")
    ch.add(paragraph(f"The first Lyapunov coefficient l1 along the inertial Hopf curve k = k*(V) of Eq. (9), on "
                     f"{n_points} log-spaced velocities from 1e-8 to 1 m/s (granfric.analysis.hopf.hopf_curve, "
                     "exact multilinear forms, Kuznetsov's formula; l1 > 0 subcritical, l1 < 0 supercritical; only "
                     "the sign is portable between tools)."))
    rows = []
    for name, curve in curves.items():
        ch.add(Markup(f"<h3>preset {esc(name)}</h3>"), paragraph(_segments_text(curve)),
               figure(pngs[name], f"k*(V) of Eq. (9) for the {name} preset, coloured by the sign of l1; stars: "
                                  "Bautin points (l1 = 0)."),
               figure(l1_curve_plot(curve, bautin[name], "l1.png", f"l1 along k*(V), preset {name}"),
                      f"|l1| along the same curve ({name}), coloured by criticality; dotted: the Bautin velocities, "
                      "where l1 changes sign."))
        rows += [_bautin_row(name, b) for b in bautin[name]]
    ch.add(Markup("<h3>Bautin points</h3>"),
           table(["preset", "V (m/s)", "certified V interval", "k* (N/m)", "omega (rad/s)", "l2",
                  "l2 enclosure", "meaning (sign of l2)"], rows,
                 caption="Zeros of l1(V) on the curve, located by bisection (granfric.analysis.hopf.bautin_points)"))
    ch.add(*_quasistatic_centre())
    return ch


def _quasistatic_centre() -> list[str]:
    """Why the quasi-static Hopf point is a centre: the exact first integral and the measured l1."""
    from granfric.analysis.paper import quasistatic_first_integral, quasistatic_l1
    nf = quasistatic_l1(preset("dry").replace(m=0.0))
    l1, err = float(nf.l1), float(nf.l1_err)
    return [Markup("<h3>The quasi-static centre</h3>"),
            paragraph("Without inertia (m = 0) the Hopf point of Eq. (10) is degenerate. With u = z_m − z the "
                      "model is a Liénard equation, and at k = k*_qs it has the exact first integral "
                      "(granfric.analysis.paper.quasistatic_first_integral)"),
            _m(quasistatic_first_integral(), lhs="G"),
            paragraph("whose level sets around the fixed point are closed: the critical quasi-static system is a "
                      "nonlinear centre, so l1 and every higher coefficient vanish exactly (the paper's “reduces "
                      "to zero”, Sec. IV B, holds to all orders) and only inertia decides the criticality. "
                      f"Measured in this run at the dry parameters with m = 0: l1 = {l1:.3g}, at the round-off "
                      f"scale of its computation ({err:.2g})."),
            ]
