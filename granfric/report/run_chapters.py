"""The chapters of the HTML report that come from integrations and measurements.

Cycles (the subcritical Hopf point at k = 800 N/m and its hysteresis window),
every figure of the paper from its built-in scene, the simulated phase
diagrams against k*(V), what accuracy costs, and the outputs beside the page.
Numbers are computed in the run that builds the page, or quoted with the file
and the date they come from (:class:`BenchmarkQuote`).
"""
from __future__ import annotations

import dataclasses
import re
import time
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from granfric.model.params import PARAM_INFO
from granfric.report.html import Chapter, Markup, esc, figure, link, number, paragraph, table

if TYPE_CHECKING:
    from granfric.scenes.result import SceneResult

__all__ = ["QUICK_PHASE_N", "BenchmarkQuote", "BoundaryCheck", "FigureRun", "boundary_check", "cost_chapter",
           "cycles_chapter", "figures_chapter", "outputs_chapter", "read_benchmarks", "run_figure",
           "validation_chapter"]

#: grid points per axis of the phase diagrams in a quick report
QUICK_PHASE_N = 6
#: stiffness of the hysteresis experiment of fig:f7 (N/m)
F7_K = 800.0


@dataclass
class FigureRun:
    """One figure of the paper regenerated in this run: its scene result, the PNG and the cost."""

    label: str
    path: Path
    png: bytes
    result: SceneResult
    seconds: float


def run_figure(label: str, outdir: Path, quick: bool = False, progress: bool = False) -> FigureRun:
    """Run the built-in scene of ``label`` (coarse phase grids when ``quick``) and save its PNG."""
    from granfric.report.figures import plot_scene, save_figure
    from granfric.scenes.scene import load_scene, run_scene
    t0 = time.perf_counter()
    scene = load_scene(label)
    if quick and scene.phase is not None:
        scene = dataclasses.replace(scene, phase=dataclasses.replace(
            scene.phase, n_v=min(scene.phase.n_v, QUICK_PHASE_N), n_k=min(scene.phase.n_k, QUICK_PHASE_N)))
    result = run_scene(scene, progress=progress)
    path = save_figure(plot_scene(result), Path(outdir) / f"{label}.png")
    return FigureRun(label, path, path.read_bytes(), result, time.perf_counter() - t0)


def _params_text(p) -> str:
    return ", ".join(f"{n} = {getattr(p, n):.4g} {PARAM_INFO[n][0]}" for n in PARAM_INFO)


def figure_caption(fr: FigureRun) -> Markup:
    """Caption: the paper's label, the scene, its parameters and the choices the paper's caption left open."""
    res = fr.result
    sc = res.scene
    bits = [f"{sc.figure or sc.name}: {sc.description}. Scene {sc.name} (granfric/scenes/{sc.name}.toml), "
            f"parameters integrated: {_params_text(res.params)}."]
    if sc.sweep is not None:
        bits.append(f" Sweep of {sc.sweep.param} over {len(sc.sweep.values)} values "
                    f"from {min(sc.sweep.values):.4g} to {max(sc.sweep.values):.4g}.")
    if sc.phase is not None:
        ph = sc.phase
        bits.append(f" Grid {ph.n_v} x {ph.n_k}: V in [{ph.v_min:g}, {ph.v_max:g}] m/s, "
                    f"k in [{ph.k_min:g}, {ph.k_max:g}] N/m; every point starts at its fixed point with "
                    f"dz = {', '.join(f'{d:g} m' for d in ph.dz)}, method {res.method}.")
    else:
        if sc.run.t_end is not None:
            bits.append(f" Duration {sc.run.t_end:g} s, method {res.method}.")
        bits.append(f" Initial state: {sc.initial.state}"
                    + (f", dz = {', '.join(f'{d:g} m' for d in sc.initial.dz)}"
                       if sc.initial.state == "fixed_point" else "") + ".")
    notes = " ".join(sc.notes.split())
    return Markup(esc("".join(bits)) + (f" <em>What the paper's caption leaves open, from the scene's notes "
                                        f"(granfric/scenes/{esc(sc.name)}.toml):</em> {esc(notes)}" if notes else "")
                  + esc(f" ({fr.seconds:.1f} s in this run.)"))


def figures_chapter(runs: dict[str, FigureRun], shown_elsewhere: dict[str, str]) -> Chapter:
    """Every figure of the paper with its caption; those shown in another chapter are referred to."""
    ch = Chapter("figures", "The paper's figures, regenerated")
    ch.add(paragraph(f"{len(runs)} figures, each from its built-in scene (granfric.report.figures), run in this "
                     "report. The captions name the scene and the parameters the paper's caption left open."))
    for label, fr in runs.items():
        if label in shown_elsewhere:
            ch.add(paragraph(Markup(f"{esc(fr.result.scene.figure or label)}: shown in "
                                    f'<a href="#{shown_elsewhere[label]}">its own section</a>.')))
        else:
            ch.add(figure(fr.png, figure_caption(fr), anchor=f"fig-{label}"))
    return ch


def _hopf_velocity(p, v_lo: float, v_hi: float) -> float:
    """The drive velocity where k*(V) = p.k (Eq. 9), by Brent's method on [v_lo, v_hi]."""
    from scipy.optimize import brentq

    from granfric.analysis.numeric import k_star
    return float(brentq(lambda V: float(k_star(p, V=V)) - p.k, v_lo, v_hi, xtol=1e-15, rtol=1e-13))


def cycles_chapter(f7: FigureRun | None, quote: BenchmarkQuote | None, f12: FigureRun | None = None,
                   quick: bool = False, progress: bool = False) -> Chapter:
    """The subcritical Hopf point at k = 800 N/m, its cycles and bistable window (computed), the benchmark (quoted)."""
    from granfric.analysis.compiled import hopf_summary
    from granfric.model.params import preset
    p = preset("dry").replace(k=F7_K)
    vh = _hopf_velocity(p, 50e-6, 200e-6)
    h = hopf_summary(p.replace(V=vh))
    enc = h.get("l1_enclosure")
    ch = Chapter("cycles", "Cycles: the subcritical Hopf point at k = 800 N/m, its branch and the bistable window")
    ch.add(paragraph(f"At k = {F7_K:g} N/m (the dry set of fig:f7) the inertial Hopf point is at V_H = "
                     f"{vh:.7g} m/s, where k*(V_H) = k (Eq. 9, solved by Brent's method in this run); there "
                     f"l1 = {number(h['l1'], 4)} ({h['criticality']}"
                     + (f", ball enclosure [{enc[0]:.12g}, {enc[1]:.12g}]" if enc is not None else "")
                     + "). The steady state is stable above V_H and unstable below."))
    row = quote.find("hysteresis window") if quote else None
    if row is not None and quote is not None:
        m = re.search(r"V_H = ([0-9.eE+-]+)", row[1])
        agree = (f" Its V_H, {m.group(1)} m/s, differs from the one computed here by "
                 f"{abs(float(m.group(1)) - vh) / vh:.1e} (relative).") if m else ""
        ch.add(paragraph(f"Hysteresis window, quoted from {quote.source} ({quote.heading}, measured "
                         f"{quote.dates_text}) with {row[2]}: ", row[1], "." + agree,
                         " A developed stick-slip state, followed with slowly increasing V, persists above V_H "
                         "up to the upper end of the window: the jump of a subcritical bifurcation."))
    else:
        ch.add(paragraph("No recorded result of benchmarks/hysteresis_window.py was found (README.md, "
                         "Measured cost); run make bench to measure the window."))
    from granfric.report.cycles_report import compute_cycles, cycles_parts
    upper = re.search(r"to ([0-9.]+e-?[0-9]+) m/s", row[1]) if row is not None else None
    res = compute_cycles(F7_K, f12, quick=quick, progress=progress)
    for part in cycles_parts(res, f7, f12, vh, float(upper.group(1)) if upper else None):
        ch.add(part)
    if f7 is not None:
        ch.add(figure(f7.png, figure_caption(f7), anchor="fig-f7"))
    return ch


@dataclass(frozen=True)
class BoundaryCheck:
    """A simulated phase diagram against the analytic boundary k*(V).

    A point is on the wrong side when it is decided ``steady`` with k < k*(V)
    (linearly unstable) or moving (``stick-slip``, ``oscillating``) with
    k > k*(V).  ``undecided``, ``bistable`` and ``failed`` points and points
    without a Hopf point are not compared; their number is kept.

    Attributes
    ----------
    scene, boundary : str
        The scene and the boundary used (``"k* (Eq. 9)"`` or ``"k*_qs (Eq. 10)"``).
    n_points, n_compared, n_wrong : int
    wrong : list of tuple
        ``(V, k, k*(V), regime)`` of every point on the wrong side.
    """

    scene: str
    boundary: str
    n_points: int
    n_compared: int
    n_wrong: int
    wrong: list

    @property
    def fraction(self) -> float:
        """Fraction of the compared points on the wrong side."""
        return self.n_wrong / self.n_compared if self.n_compared else float("nan")

    @property
    def max_distance(self) -> float:
        """Largest |k - k*(V)| over the wrong points (N/m); 0 when there is none."""
        return max((abs(k - ks) for _V, k, ks, _r in self.wrong), default=0.0)

    @property
    def max_factor(self) -> float:
        """Largest max(k/k*, k*/k) over the wrong points; 1 when there is none."""
        return max((max(k / ks, ks / k) for _V, k, ks, _r in self.wrong), default=1.0)


def boundary_check(scene: str, pd) -> BoundaryCheck:
    """Compare the combined regimes of a :class:`granfric.PhaseDiagram` with its analytic boundary."""
    from granfric.scenes.phase import analytic_boundary
    key, name = ("k_star", "k* (Eq. 9)") if pd.inertia else ("k_star_quasistatic", "k*_qs (Eq. 10)")
    ks = np.asarray(analytic_boundary(pd.params, pd.V)[key], dtype=float)
    comb = pd.combined
    wrong, compared = [], 0
    for i, k in enumerate(pd.k):
        for j, V in enumerate(pd.V):
            reg = str(comb[i, j])
            if reg not in ("steady", "stick-slip", "oscillating") or not np.isfinite(ks[j]) or ks[j] <= 0:
                continue
            compared += 1
            if (reg == "steady") == (k < ks[j]):
                wrong.append((float(V), float(k), float(ks[j]), reg))
    return BoundaryCheck(scene, name, int(comb.size), compared, len(wrong), wrong)


def validation_chapter(runs: dict[str, FigureRun]) -> tuple[Chapter, list[BoundaryCheck]]:
    """The simulated phase diagrams against k*(V): wrong-side fraction and largest distance."""
    ch = Chapter("validation", "Validation: simulated phase diagrams against k*(V)")
    ch.add(paragraph("Each point of the (V, k) grid is integrated from the fixed point with z perturbed and "
                     "classified by the one regime rule (granfric.simulation.regime.decide). A point is on the "
                     "wrong side when it is steady with k < k*(V) (linearly unstable) or moving with k > k*(V). "
                     "Undecided and bistable points are not compared."))
    checks, rows = [], []
    for label, fr in runs.items():
        pd = getattr(fr.result, "phase", None)
        if pd is None:
            continue
        c = boundary_check(label, pd)
        checks.append(c)
        counts = {r: int(np.sum(pd.combined == r)) for r in sorted(set(pd.combined.ravel().tolist()))}
        rows.append([label, c.boundary, f"{len(pd.V)} x {len(pd.k)}", ", ".join(f"{r} {n}" for r, n in counts.items()),
                     f"{c.n_wrong}/{c.n_compared} = {c.fraction:.3f}", number(c.max_distance, 4, "N/m"),
                     f"{c.max_factor:.4g}"])
        ch.add(figure(fr.png, figure_caption(fr), anchor=f"fig-{label}"))
    ch.add(table(["scene", "boundary", "grid (V x k)", "regimes", "wrong side", "largest |k - k*|",
                  "largest k/k* or k*/k"], rows, caption="Disagreement with the analytic boundary, this run"))
    for c in checks:
        if c.wrong:
            ch.add(table(["V (m/s)", "k (N/m)", "k*(V) (N/m)", "simulated"],
                         [[f"{V:.4g}", f"{k:.4g}", f"{ks:.4g}", r] for V, k, ks, r in c.wrong],
                         caption=f"{c.scene}: the points on the wrong side of {c.boundary}"))
    return ch, checks


@dataclass(frozen=True)
class BenchmarkQuote:
    """The recorded ``make bench`` results: a table of a markdown file, with the dates it states.

    Attributes
    ----------
    source, heading : str
        The file (relative to the repository) and the section holding the table.
    intro : str
        The paragraph before the table (where and when the results were measured).
    dates : tuple of str
        The ISO dates named in ``intro``.
    rows : list of list of str
        The table's rows (``what``, ``result``, ``script``), header excluded.
    """

    source: str
    heading: str
    intro: str
    dates: tuple[str, ...]
    rows: list[list[str]]

    @property
    def dates_text(self) -> str:
        return ", ".join(self.dates) or "undated"

    def find(self, prefix: str) -> list[str] | None:
        """The first row whose first cell starts with ``prefix``."""
        return next((r for r in self.rows if r[0].startswith(prefix)), None)


_DATE = re.compile(r"\b\d{4}-\d{2}-\d{2}\b")


def read_benchmarks(path: Path, heading: str = "Measured cost") -> BenchmarkQuote | None:
    """The results table under ``## <heading>`` of the markdown file ``path``; None when there is none."""
    if not path.is_file():
        return None
    lines = path.read_text(encoding="utf-8").splitlines()
    try:
        start = lines.index(f"## {heading}") + 1
    except ValueError:
        return None
    end = next((i for i in range(start, len(lines)) if lines[i].startswith("## ")), len(lines))
    block = lines[start:end]
    table_at = [i for i, ln in enumerate(block) if ln.startswith("|")]
    if len(table_at) < 3:
        return None
    paras = [" ".join(g.split()) for g in "\n".join(block[:table_at[0]]).split("\n\n")]
    intro = next((p for p in reversed(paras) if _DATE.search(p)), "").replace("`", "")
    rows = [[c.strip().replace("`", "") for c in block[i].strip().strip("|").split("|")] for i in table_at[2:]]
    return BenchmarkQuote(path.name, heading, intro, tuple(dict.fromkeys(_DATE.findall(intro))), rows)


def _wp_rows(rows: list[dict]) -> list[list[str]]:
    out = []
    for r in rows:
        x = f"dt = {r['tol_or_dt']:.3g} s" if r["method"] == "rk4" else f"rtol = {r['tol_or_dt']:.0e}"
        out.append([r["case"].split(":")[0], r["method"], x, f"{r['error']:.2e}", str(r["n_rhs_evals"]),
                    f"{r['wall_time']:.3g}"])
    return out


def cost_chapter(wp_rows: list[dict], wp_png: bytes, quote: BenchmarkQuote | None) -> Chapter:
    """Work-precision of this run, and the benchmark results quoted with their file and date."""
    import os
    ch = Chapter("cost", "What accuracy costs")
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    ch.add(paragraph("Error against DOP853 at rtol = 1e-13 versus work, measured in this run "
                     f"(load average {load:.2f} on {os.cpu_count()} cores when the page was built; wall times "
                     "depend on it, evaluation counts do not) "
                     "(granfric.report.work_precision): the scaled final-state error of a smooth inertial "
                     "oscillation (fig:f5 parameters) and the relative error of the stick-slip period (fig:f2). "
                     "Errors below 1e-12 are at the accuracy of the reference."),
           figure(wp_png, "Work-precision: error against wall time and against right-hand-side evaluations, "
                          "one line per method (this run)."),
           table(["case", "method", "setting", "error", "RHS evaluations", "wall time (s)"], _wp_rows(wp_rows)))
    if quote is None:
        return ch.add(paragraph("No recorded benchmark results (README.md, Measured cost) were found."))
    ch.add(Markup("<h3>Benchmarks, as recorded</h3>"),
           paragraph(f"Quoted from {quote.source}, section “{quote.heading}” (dates {quote.dates_text}); "
                     f"not measured in this run. The file says: “{quote.intro}”"),
           table(["what", "result", "script"], quote.rows))
    return ch


def outputs_chapter(out: Path, notebooks: list[tuple[str, str, str]], exports: list[str],
                    markdown: list[str]) -> Chapter:
    """Links to the notebooks rendered beside the page (with their status), the exports and the markdown report."""
    ch = Chapter("outputs", "Notebooks, exports and the markdown report")
    if notebooks:
        items = "".join(f"<li>{link(html_name)} ({esc(status)}; source {link(ipynb)})</li>"
                        for html_name, ipynb, status in notebooks)
        ch.add(paragraph("The notebooks, rendered to HTML by nbconvert beside this page:"),
               Markup(f"<ul>{items}</ul>\n"))
    ch.add(paragraph("Every closed form as LaTeX, Python and JSON (granfric export):"),
           Markup("<ul>" + "".join(f"<li>{link(f)}</li>" for f in exports if (out / f).exists()) + "</ul>\n"),
           paragraph("The same results as markdown, for a terminal:"),
           Markup("<ul>" + "".join(f"<li>{link(f)}</li>" for f in markdown if (out / f).exists()) + "</ul>\n"))
    return ch
