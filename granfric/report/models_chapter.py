"""The chapter "Friction laws": one section per built-in model, every number computed in the run.

For each model of :func:`granfric.model.catalog.builtin_models` the section
prints its summary, citation, state variables, whether it can stick, and its
friction and evolution laws as MathML (from the model's sympy expressions);
steady sliding and its stability at each preset
(:func:`granfric.analysis.stability.stability_point`); the criticality
along the Hopf curve with and without inertia and the Bautin points
(:func:`granfric.analysis.hopf.hopf_curve`,
:func:`~granfric.analysis.hopf.bautin_points`) with a plot of
k*(V) coloured by criticality; and a check against a result derived elsewhere:
for ``lzh`` the built-in analysis (:func:`granfric.analysis.stability.stability_report`),
for the one-state rate-and-state laws the critical stiffness of Ruina (1983)
and Rice and Ruina (1983), for the two-state law the spectrum at k*.
"""
from __future__ import annotations

import re
import time
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from granfric.model.params import ParameterError
from granfric.model.spec import Model, ModelError
from granfric.report.html import Chapter, Markup, esc, figure, number, paragraph, table
from granfric.report.mathml import mathml

if TYPE_CHECKING:
    from granfric.analysis.hopf import HopfCurve

__all__ = ["Check", "CurveRun", "ModelSection", "model_section", "model_sections", "models_chapter",
           "models_markdown", "velocity_range"]

#: velocities on each Hopf curve (log-spaced), full and quick report
MODEL_HOPF_POINTS = 400
QUICK_MODEL_HOPF_POINTS = 40
#: criticality -> colour of the k*(V) plots
COLOURS = {"subcritical": "tab:red", "supercritical": "tab:blue", "undecided": "tab:orange", "degenerate": "black"}


@dataclass(frozen=True)
class CurveRun:
    """Criticality along one Hopf curve of a model at one preset.

    Attributes
    ----------
    preset : str
    inertia : bool
    curve : HopfCurve or None
        None when there is no Hopf point in the range (``error`` says why).
    bautin : list of BautinPoint
    error : str or None
    """

    preset: str
    inertia: bool
    curve: HopfCurve | None
    bautin: list
    error: str | None = None

    @property
    def field_name(self) -> str:
        """``"inertial"`` or ``"quasi-static"``."""
        return "inertial" if self.inertia else "quasi-static"


@dataclass(frozen=True)
class Check:
    """One computed quantity against a value derived elsewhere.

    Attributes
    ----------
    preset, quantity, reference : str
        Where, what, and the source of the value it is compared with.
    computed, expected : float
    """

    preset: str
    quantity: str
    reference: str
    computed: float
    expected: float

    @property
    def rel_diff(self) -> float:
        """|computed - expected| / |expected|; |computed| when the expected value is 0."""
        if self.expected == 0:
            return abs(self.computed)
        return abs(self.computed - self.expected) / abs(self.expected)


@dataclass
class ModelSection:
    """Everything the section of one model shows (SI)."""

    name: str
    model: Model
    stability: dict = field(default_factory=dict)
    curves: list[CurveRun] = field(default_factory=list)
    checks: list[Check] = field(default_factory=list)
    check_text: str = ""
    v_range: tuple[float, float] = (1e-9, 1e-2)
    n_points: int = MODEL_HOPF_POINTS
    png: bytes = b""
    seconds: float = 0.0


def velocity_range(model: Model) -> tuple[float, float]:
    """Drive velocities of the Hopf curves: 1e-8 to 1 m/s for the granular laws, 1e-9 to 1e-2 m/s otherwise."""
    return (1e-8, 1.0) if model.name.startswith("lzh") else (1e-9, 1e-2)


def _curve(model: Model, preset: str, inertia: bool, v_range: tuple[float, float], n: int) -> CurveRun:
    from granfric.analysis.hopf import bautin_points, hopf_curve
    p = model.values(preset)
    try:
        curve = hopf_curve(p, np.geomspace(*v_range, n), inertia=inertia, certify="auto")
        bautin = bautin_points(p, *v_range, n=n, inertia=inertia)
    except (ParameterError, ModelError) as exc:
        return CurveRun(preset, inertia, None, [], str(exc))
    return CurveRun(preset, inertia, curve, bautin)


def model_section(name: str, quick: bool = False) -> ModelSection:
    """Compute the section of the built-in model ``name`` (``quick``: few velocities per Hopf curve)."""
    from granfric.analysis.stability import stability_point
    from granfric.model.catalog import load_model
    t0 = time.perf_counter()
    model = load_model(name)
    sec = ModelSection(name, model, v_range=velocity_range(model),
                       n_points=QUICK_MODEL_HOPF_POINTS if quick else MODEL_HOPF_POINTS)
    sec.stability = {pr: stability_point(model.values(pr)) for pr in model.presets}
    sec.curves = [_curve(model, pr, inertia, sec.v_range, sec.n_points)
                  for pr in model.presets for inertia in (True, False)]
    sec.checks, sec.check_text = _checks(sec)
    sec.png = model_curves_plot(sec)
    sec.seconds = time.perf_counter() - t0
    return sec


def model_sections(quick: bool = False) -> list[ModelSection]:
    """The sections of every built-in model, in the catalogue's order."""
    from granfric.model.catalog import builtin_models
    return [model_section(name, quick) for name in builtin_models()]


# ---------------------------------------------------------------------------
# checks against results derived elsewhere
# ---------------------------------------------------------------------------
def _checks(sec: ModelSection) -> tuple[list[Check], str]:
    if sec.name == "lzh":
        return _lzh_checks(sec), ("The model file's analysis against the paper's closed forms, derived from "
                                  "Eqs. (1)-(3) in granfric.model.derivation: k* (Eq. 9), k*_qs (Eq. 10), the "
                                  "Hopf frequency and the fixed point z_c (Eq. 8) at each preset.")
    if sec.name == "lzh-coupled":
        return _coupled_checks(sec), ("The model file's analysis against the paper's closed forms, derived from "
                                      "Eqs. (1), (2), (7) in granfric.model.derivation: steady sliding (Eq. 8 "
                                      "with the stress coupling) and the eigenvalues of the Jacobian there.")
    if set(sec.model.state) == {"theta"}:
        return _ruina_checks(sec), ("Published critical stiffness: quasi-static k* = sigma (b − a)/Dc (Ruina 1983); "
                                    "with inertia k* = sigma (b − a)/Dc [1 + m V²/(sigma a Dc)] (Rice and Ruina "
                                    "1983), at the preset and along the inertial Hopf curve.")
    if sec.name == "rate-state-two":
        return _spectrum_checks(sec), ("No closed form is published for two state variables here; the check is "
                                       "the spectrum of the Jacobian at k = k* (numpy eigenvalues): the "
                                       "critical pair lies on the imaginary axis, |Re λ|/|Im λ| ≈ 0, and "
                                       "|Im λ| is the Hopf frequency omega.")
    return [], ""


def _lzh_checks(sec: ModelSection) -> list[Check]:
    from granfric.analysis import numeric as N
    from granfric.model.params import preset
    out = []
    for pr, st in sec.stability.items():
        P = preset(pr)
        out += [Check(pr, "k*", "Eq. 9", float(st.k_star), float(N.k_star(P))),
                Check(pr, "k*_qs", "Eq. 10", float(st.k_star_quasistatic), float(N.k_star_quasistatic(P))),
                Check(pr, "omega", "Sec. IV, omega^2 at k = k*", float(st.omega), float(N.hopf_omega(P))),
                Check(pr, "fixed point z", "Eq. 8", st.fixed_point["z"], float(N.fixed_point(P)["z"]))]
    return out


def _coupled_checks(sec: ModelSection) -> list[Check]:
    from granfric.analysis import numeric as N
    from granfric.model.params import preset
    out = []
    for pr, st in sec.stability.items():
        P = preset(pr)
        fp = N.fixed_point(P)
        out += [Check(pr, f"fixed point {key}", "Eq. 8 with Eq. 7", st.fixed_point[key], float(fp[key]))
                for key in ("s", "z")]
        order = lambda e: (e.real, e.imag)
        mine = sorted((complex(e) for e in st.eigenvalues), key=order)
        theirs = sorted((complex(e) for e in N.eigenvalues(P)), key=order)
        for i, (a, b) in enumerate(zip(mine, theirs)):
            out.append(Check(pr, f"Re eigenvalue {i + 1} (1/s)", "Jacobian of Eqs. 1, 2, 7", a.real, b.real))
            if b.imag:
                out.append(Check(pr, f"Im eigenvalue {i + 1} (1/s)", "Jacobian of Eqs. 1, 2, 7", a.imag, b.imag))
    return out


def _ruina_checks(sec: ModelSection) -> list[Check]:
    out = []
    for pr, st in sec.stability.items():
        p = sec.model.values(pr)
        qs = p["sigma"] * (p["b"] - p["a"]) / p["Dc"]
        rr = qs * (1 + p["m"] * p["V"] ** 2 / (p["sigma"] * p["a"] * p["Dc"]))
        out += [Check(pr, "k*_qs", "Ruina (1983)", float(st.k_star_quasistatic), qs),
                Check(pr, "k*", "Rice and Ruina (1983)", float(st.k_star), rr)]
    for run in sec.curves:
        if run.inertia and run.curve is not None:
            p = sec.model.values(run.preset)
            V = run.curve.V
            rr_v = p["sigma"] * (p["b"] - p["a"]) / p["Dc"] * (1 + p["m"] * V ** 2 / (p["sigma"] * p["a"] * p["Dc"]))
            worst = int(np.argmax(np.abs(run.curve.k_star - rr_v) / np.abs(rr_v)))
            out.append(Check(run.preset, f"k*(V) on {V.size} velocities (largest difference, "
                             f"at V = {V[worst]:.3g} m/s)", "Rice and Ruina (1983)",
                             float(run.curve.k_star[worst]), float(rr_v[worst])))
    return out


def _spectrum_checks(sec: ModelSection) -> list[Check]:
    from granfric.analysis.hopf import jacobian_at
    out = []
    for pr, st in sec.stability.items():
        if st.k_star is None:
            continue
        lam = np.linalg.eigvals(jacobian_at(sec.model.values(pr, k=st.k_star), True))
        pair = lam[np.argmax(np.abs(lam.imag))]
        out += [Check(pr, "Re λ / |Im λ| at k*", "0 on the imaginary axis", float(pair.real / abs(pair.imag)), 0.0),
                Check(pr, "|Im λ| at k* (rad/s)", "omega of stability_point", float(abs(pair.imag)), float(st.omega))]
    return out


# ---------------------------------------------------------------------------
# the plot
# ---------------------------------------------------------------------------
def model_curves_plot(sec: ModelSection) -> bytes:
    """k*(V) of each preset, inertial (solid) and quasi-static (dashed), coloured by criticality; PNG bytes."""
    from granfric.report.plots import figure_bytes, pyplot
    plt = pyplot()
    presets = list(sec.model.presets)
    fig, axes = plt.subplots(1, len(presets), figsize=(3.4 * len(presets) + 0.6, 2.9), squeeze=False)
    try:
        for ax, pr in zip(axes[0], presets):
            _plot_preset(ax, [r for r in sec.curves if r.preset == pr], sec.v_range)
            ax.set_title(f"{sec.name}, {pr}", fontsize=9)
        axes[0][0].set_ylabel("k* (N/m)", fontsize=8)
        handles = [plt.Line2D([], [], color=c, lw=2, label=lab) for lab, c in COLOURS.items()]
        handles += [plt.Line2D([], [], color="gray", ls="--", label="quasi-static"),
                    plt.Line2D([], [], color="k", marker="*", ls="", ms=9, label="Bautin")]
        fig.legend(handles=handles, loc="center right", fontsize=7, frameon=False)
        fig.tight_layout(rect=(0, 0, 1 - 1.1 / fig.get_figwidth(), 1))
        return figure_bytes(fig, "png", dpi=80)
    finally:
        plt.close(fig)


def _plot_preset(ax, runs: list[CurveRun], v_range: tuple[float, float]) -> None:
    for run in runs:
        c = run.curve
        if c is None:
            continue
        for lab, col in COLOURS.items():
            sel = c.criticality == lab
            if np.any(sel):
                ax.plot(c.V, np.where(sel, c.k_star, np.nan), color=col, lw=1.8 if run.inertia else 1.2,
                        ls="-" if run.inertia else "--")
        if run.bautin:
            ax.plot([b.V for b in run.bautin], [b.k_star for b in run.bautin], "k*", ms=9)
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlim(*v_range)
    ax.set_xlabel("V (m/s)", fontsize=8)
    ax.tick_params(labelsize=7)


# ---------------------------------------------------------------------------
# HTML
# ---------------------------------------------------------------------------
def _m(expr, lhs=None) -> Markup:
    return Markup(mathml(expr, lhs))


def _laws(model: Model) -> list[str]:
    import sympy as sp
    t = sp.Symbol("t")
    qs = ", ".join(model.state)
    out: list[str] = [_m(model.friction, f"F(v, {qs})")]
    out += [_m(g, sp.Derivative(model.symbols[q], t)) for q, g in zip(model.state, model.evolution)]
    return out


def _label(lab: str | None) -> Markup:
    cls = {"subcritical": "sub", "supercritical": "sup"}.get(lab or "", "other")
    return Markup(f'<span class="{cls}">{esc(lab or "no Hopf point")}</span>')


def _stability_rows(sec: ModelSection) -> list[list]:
    S = list(sec.stability.values())
    rows = [["k (preset)", *(number(s.params["k"], 5, "N/m") for s in S)],
            ["V (preset)", *(number(s.params["V"], 4, "m/s") for s in S)],
            ["m (preset)", *(number(s.params["m"], 4, "kg") for s in S)],
            ["steady sliding from", *(s.steady_route for s in S)],
            ["fixed point s", *(number(s.fixed_point["s"], 6, "m") for s in S)],
            ["fixed point v", *(number(s.fixed_point["v"], 6, "m/s") for s in S)]]
    rows += [[f"fixed point {q}", *(number(s.fixed_point[q], 6) for s in S)] for q in sec.model.state]
    rows += [["steady friction F = k s", *(number(s.params["k"] * s.fixed_point["s"], 6, "N") for s in S)],
             ["k* with inertia", *(number(s.k_star, 8, "N/m") for s in S)],
             ["k* quasi-static", *(number(s.k_star_quasistatic, 8, "N/m") for s in S)],
             ["Hopf frequency omega", *(number(s.omega, 6, "rad/s") for s in S)],
             ["l1 at k* (SI state units)", *(number(s.l1, 6) for s in S)],
             ["l1 enclosure", *(f"[{s.l1_enclosure[0]:.10g}, {s.l1_enclosure[1]:.10g}]" if s.l1_enclosure
                                else "—" for s in S)],
             ["Hopf criticality at this V", *(_label(s.criticality) for s in S)],
             ["eigenvalues at the fixed point (1/s)", *(", ".join(_complex(e) for e in s.eigenvalues) for s in S)],
             ["steady sliding", *(Markup(f"<strong>{'stable' if s.stable else 'unstable'}</strong>") for s in S)]]
    return rows


def _complex(e) -> str:
    e = complex(e)
    return f"{e.real:.4g}{e.imag:+.4g}i" if e.imag else f"{e.real:.4g}"


def _segment_rows(sec: ModelSection) -> list[list]:
    rows: list[list] = []
    for run in sec.curves:
        if run.curve is None:
            rows.append([run.preset, run.field_name, "—", "—", run.error, "—"])
            continue
        cert = f"{int(np.sum(run.curve.certified))}/{run.curve.V.size}"
        rows += [[run.preset, run.field_name, f"{lo:.4g}", f"{hi:.4g}", _label(lab), cert]
                 for lo, hi, lab in run.curve.segments()]
    return rows


def _bautin_rows(sec: ModelSection) -> list[list]:
    rows = []
    for run in sec.curves:
        for b in run.bautin:
            iv, enc = b.V_interval, b.l2_enclosure
            rows.append([run.preset, run.field_name, f"{b.V:.8g}",
                         f"[{iv[0]:.10g}, {iv[1]:.10g}]" if iv else "—", f"{b.k_star:.6g}", f"{b.omega:.6g}",
                         f"{b.l2:+.4g}", f"[{enc[0]:.6g}, {enc[1]:.6g}]" if enc else "—"])
    return rows


def _check_rows(sec: ModelSection) -> list[list]:
    return [[c.preset, c.quantity, c.reference, f"{c.computed:.12g}", f"{c.expected:.12g}", f"{c.rel_diff:.2e}"]
            for c in sec.checks]


def _degenerate_notes(sec: ModelSection) -> list[str]:
    reasons = {r.curve.degenerate_reason for r in sec.curves if r.curve is not None and r.curve.degenerate_reason}
    return [paragraph("Degenerate by derivation: ", r, ".") for r in sorted(reasons)]


def _section_html(sec: ModelSection) -> Markup:
    m = sec.model
    parts = [f'<div class="model" id="model-{esc(sec.name)}">', f"<h3>{esc(sec.name)}</h3>",
             paragraph(m.summary, ". Reference: ", m.reference, "."),
             paragraph(f"State variables: {', '.join(m.state)}. ",
                       "It can stick (F(0, q) is finite, so a static friction exists)." if m.can_stick else
                       "It cannot stick (the friction is unbounded as v → 0)."),
             *_laws(m),
             table(["quantity", *sec.stability], _stability_rows(sec),
                   caption="Steady sliding at each preset (granfric.analysis.stability.stability_point); "
                           "state variables in the unit of their evolution law times s"),
             table(["preset", "field", "V from (m/s)", "V to (m/s)", "criticality", "certified labels"],
                   _segment_rows(sec), caption=f"Criticality along k*(V), {sec.n_points} log-spaced velocities "
                   f"from {sec.v_range[0]:g} to {sec.v_range[1]:g} m/s (hopf_curve, certify='auto')"),
             *_degenerate_notes(sec)]
    bautin = _bautin_rows(sec)
    parts.append(table(["preset", "field", "V (m/s)", "certified V interval", "k* (N/m)", "omega (rad/s)", "l2",
                        "l2 enclosure"], bautin, caption="Bautin points (l1 = 0), bautin_points")
                 if bautin else paragraph("No Bautin point in the range."))
    parts.append(figure(sec.png, f"k*(V) of {sec.name} at each preset: inertial (solid) and quasi-static (dashed), "
                                 "coloured by criticality; stars: Bautin points."))
    if sec.checks:
        parts += [paragraph(sec.check_text, " Largest relative difference: ",
                            f"{max(c.rel_diff for c in sec.checks):.2e}."),
                  table(["preset", "quantity", "compared with", "computed", "expected",
                         "relative difference (absolute where 0 is expected)"],
                        _check_rows(sec), caption=f"{sec.name}: computed in this run against a result derived "
                                                  "elsewhere")]
    parts.append("</div>\n")
    return Markup("".join(parts))


def models_chapter(sections: list[ModelSection], quick: bool = False) -> Chapter:
    """The chapter: an introduction, then one section per model."""
    n = sections[0].n_points if sections else 0
    ch = Chapter("models", "Friction laws")
    ch.add(paragraph("Each built-in model file (granfric/model/models/) is analysed by the same code, which knows "
                     "no model: steady sliding, the spectrum, k* with inertia and quasi-static, the Hopf frequency "
                     "and the certified first Lyapunov coefficient l1 (granfric.model.linear, "
                     "granfric.analysis.stability, granfric.analysis.hopf). l1 > 0 subcritical, "
                     "l1 < 0 supercritical; 'degenerate' only where l1 = 0 by derivation, 'undecided' where "
                     f"no enclosure decides. Hopf curves on {n} velocities each"
                     + (" (quick mode: few points; the full report uses more)." if quick else ".")),
           paragraph("Models: ", ", ".join(s.name for s in sections), ". ",
                     f"Computed in {sum(s.seconds for s in sections):.1f} s."))
    ch.add(*(_section_html(s) for s in sections))
    return ch


# ---------------------------------------------------------------------------
# markdown
# ---------------------------------------------------------------------------
_TAG = re.compile(r"<[^>]+>")


def _md_table(header: list[str], rows: list[list]) -> list[str]:
    """A markdown table; HTML tags in the cells (labels, emphasis) are dropped."""
    cell = lambda x: _TAG.sub("", str(x)).replace("|", "/")
    return (["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
            + ["| " + " | ".join(cell(c) for c in r) + " |" for r in rows] + [""])


def models_markdown(sections: list[ModelSection]) -> str:
    """``models.md``: per model, steady sliding, the criticality segments and the checks."""
    lines = ["# Friction laws: the built-in models", ""]
    for sec in sections:
        m = sec.model
        lines += [f"## {sec.name}", "", f"{m.summary}. Reference: {m.reference}. State: {', '.join(m.state)}; "
                  f"{'can' if m.can_stick else 'cannot'} stick.", "", f"- friction: `{m.friction}`"]
        lines += [f"- d{q}/dt: `{g}`" for q, g in zip(m.state, m.evolution)] + [""]
        lines += _md_table(["quantity", *sec.stability], _stability_rows(sec))
        lines += _md_table(["preset", "field", "V from (m/s)", "V to (m/s)", "criticality", "certified labels"],
                           _segment_rows(sec))
        if sec.checks:
            lines += [sec.check_text, ""]
            lines += _md_table(["preset", "quantity", "compared with", "computed", "expected", "rel. diff."],
                               _check_rows(sec))
    return "\n".join(lines)
