"""The main job: a report of derivations, validations and figures.

``granfric report --out report`` (``make demo``) writes, on the paper's default
parameters:

- ``index.html``: the whole report as one self-contained page (inline style,
  figures as base64 PNG, equations as MathML, no script), in the order of a
  paper: the model, the printed equations checked, linear stability, the Hopf
  normal form, the built-in friction laws, cycles, the figures, the phase diagrams against k*(V), what
  accuracy costs, and links to what lies beside it;
- ``derivations/``: every closed form as LaTeX, Python and JSON;
- ``equations.md``: each printed equation (4)-(14) with ``matches`` / ``erratum``;
- ``stability.md`` / ``stability.json``: the stability summary of every preset;
- ``hopf.md`` and ``hopf_*.png``: criticality along the Hopf curves (normal form);
- ``models.md``: each built-in friction law, its steady sliding, criticality and published checks;
- ``work_precision.md`` / ``.png``: what accuracy costs for each integrator;
- ``figures/``: every figure of the paper, regenerated from the built-in scenes;
- ``notebooks/``: the notebooks (executed with ``--notebooks``) and their HTML (nbconvert);
- ``index.md``: what was produced, with timings.

``quick=True`` (``--quick``) makes coarse phase grids, fewer work-precision
runs and does not execute the notebooks.
"""
from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from granfric._io import atomic_write, dump_json
from granfric.model.errors import GranfricError
from granfric.model.params import PRESETS, ParameterError, preset
from granfric.report.html import Chapter

__all__ = ["HOPF_POINTS", "QUICK_HOPF_POINTS", "NotebookError", "ReportRun", "build_report"]

#: velocities on the Hopf curves (log-spaced, 1e-8 to 1 m/s), full and quick report
HOPF_POINTS = 2000
QUICK_HOPF_POINTS = 400
#: figures that have a chapter of their own in the HTML page (label -> section anchor)
OWN_SECTION = {"f7": "cycles", "f11": "validation", "f12": "validation"}


class NotebookError(GranfricError, RuntimeError):
    """A notebook failed to execute; the report was written all the same (the page says which)."""


@dataclass
class ReportRun:
    """The state of one report build: options, the files made and the chapters of the HTML page."""

    out: Path
    log: Callable[[str], object]
    quick: bool = False
    progress: bool = False
    root: Path = field(default_factory=lambda: Path(__file__).resolve().parents[2])
    sections: list[tuple[str, list[str], float]] = field(default_factory=list)
    chapters: dict[str, Chapter] = field(default_factory=dict)
    figures: dict = field(default_factory=dict)
    notebooks: dict[str, str] = field(default_factory=dict)

    def chapter(self, ch: Chapter, t0: float) -> None:
        """Keep ``ch`` with the wall time since ``t0``."""
        ch.seconds = time.perf_counter() - t0
        self.chapters[ch.anchor] = ch


def _md_table(header: list[str], rows: list[list[str]]) -> str:
    out = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    out += ["| " + " | ".join(str(c) for c in r) + " |" for r in rows]
    return "\n".join(out) + "\n"


def _g(x, unit=""):
    return "—" if x is None or x != x else f"{x:.6g} {unit}".strip()


def _section_derivations(run: ReportRun) -> list[str]:
    from granfric.model.export import FORMATS, export
    from granfric.model.params import paper_model_name
    from granfric.model.verify import verify_equations
    from granfric.report.chapters import equations_chapter, model_chapter

    t0 = time.perf_counter()
    run.chapter(model_chapter(), t0)
    t0 = time.perf_counter()
    files = [export(f, run.out / "derivations", paper_model_name(False)).name for f in FORMATS]
    rows = verify_equations()
    text = "# Printed equations versus derivation\n\n" + _md_table(
        ["equation", "status", "independent check"], [[r["equation"], r["status"], r["check"]] for r in rows])
    atomic_write(run.out / "equations.md", text)
    run.chapter(equations_chapter(rows), t0)
    run.log(f"equations: {sum(r['status'] == 'matches' for r in rows)}/{len(rows)} match, "
            f"{sum(r['status'] != 'matches' for r in rows)} erratum")
    return [f"derivations/{f}" for f in files] + ["equations.md"]


def _section_stability(run: ReportRun) -> list[str]:
    from granfric.analysis.stability import stability_report
    from granfric.report.chapters import stability_chapter

    t0 = time.perf_counter()
    reports = {name: stability_report(preset(name)) for name in PRESETS}
    atomic_write(run.out / "stability.json", dump_json(reports))
    rows = []
    for name, r in reports.items():
        p = r["params"]
        rows.append([name, _g(p["k"], "N/m"), _g(p["V"], "m/s"), _g(r["k_star"], "N/m"),
                     _g(r["k_star_quasistatic"], "N/m"), _g(r["omega"], "rad/s"), _g(r["F_c"], "N"),
                     _g(r["dFc_dV"], "kg/s"), "stable" if r["stable"] else "unstable",
                     r.get("criticality") or "—"])
    text = "# Linear stability at the presets' default k and V\n\n" + _md_table(
        ["preset", "k", "V", "k* (Eq. 9)", "k* (Eq. 10)", "omega", "F_c", "dF_c/dV", "steady state",
         "Hopf criticality"], rows)
    atomic_write(run.out / "stability.md", text)
    run.chapter(stability_chapter(reports), t0)
    for row in rows:
        run.log(f"stability {row[0]:<8} k = {row[1]}, V = {row[2]}: k* = {row[3]} (Eq. 9), {row[4]} (Eq. 10), "
                f"omega = {row[5]}, F_c = {row[6]}, steady sliding {row[8]}, Hopf {row[9]}")
    return ["stability.md", "stability.json"]


def _hopf_markdown(name: str, curve, bautin) -> list[str]:
    return [f"## {name}\n",
            _md_table(["V from (m/s)", "V to (m/s)", "criticality"],
                      [[f"{lo:.5g}", f"{hi:.5g}", lab] for lo, hi, lab in curve.segments()]),
            _md_table(["Bautin V (m/s)", "k* (N/m)", "omega (rad/s)", "l2"],
                      [[f"{b.V:.10g}", f"{b.k_star:.8g}", f"{b.omega:.6g}", f"{b.l2:.4g}"] for b in bautin])
            if bautin else "no Bautin point\n",
            f"![k*(V) coloured by criticality](hopf_{name}.png)\n"]


def _section_hopf(run: ReportRun) -> list[str]:
    """Criticality along the inertial Hopf curves of dry and wet, Bautin points, plots."""
    from granfric.analysis.hopf import bautin_points, hopf_curve
    from granfric.report.chapters import hopf_chapter
    from granfric.report.plots import hopf_curve_plot

    t0 = time.perf_counter()
    n = QUICK_HOPF_POINTS if run.quick else HOPF_POINTS
    lines = ["# Hopf normal form along the inertial Hopf curve k*(V)", "",
             f"First Lyapunov coefficient l1 (sign: - supercritical, + subcritical), {n} velocities from 1e-8 "
             "to 1 m/s.", "Only the sign of l1 is portable between tools (normalisation in "
             "granfric/analysis/normal_form.py).", ""]
    curves, bautins, pngs = {}, {}, {}
    for name in ("dry", "wet"):
        p = preset(name)
        curves[name] = curve = hopf_curve(p, np.geomspace(1e-8, 1.0, n))
        bautins[name] = bautin = bautin_points(p, 1e-8, 1.0)
        pngs[name] = hopf_curve_plot(curve, bautin, "x.png", f"Hopf curve, preset {name}")
        atomic_write(run.out / f"hopf_{name}.png", pngs[name])
        lines += _hopf_markdown(name, curve, bautin)
        run.log(f"hopf {name}: " + "; ".join(f"{lab} on [{lo:.3g}, {hi:.3g}] m/s"
                                             for lo, hi, lab in curve.segments())
                + f"; {len(bautin)} Bautin point(s)")
    atomic_write(run.out / "hopf.md", "\n".join(lines))
    run.chapter(hopf_chapter(curves, bautins, pngs, n), t0)
    return ["hopf.md", "hopf_dry.png", "hopf_wet.png"]


def _section_models(run: ReportRun) -> list[str]:
    """One section per built-in model: its laws, steady sliding, criticality along its Hopf curves, checks."""
    from granfric.report.models_chapter import model_sections, models_chapter, models_markdown

    t0 = time.perf_counter()
    sections = model_sections(quick=run.quick)
    atomic_write(run.out / "models.md", models_markdown(sections))
    run.chapter(models_chapter(sections, quick=run.quick), t0)
    for sec in sections:
        checks = (f"largest relative difference of the checks {max(c.rel_diff for c in sec.checks):.2e}"
                  if sec.checks else "no check against a result derived elsewhere")
        run.log(f"model {sec.name}: " + "; ".join(
            f"{r.preset} {r.field_name}: " + (", ".join(f"{lab} [{lo:.3g}, {hi:.3g}]" for lo, hi, lab in
                                                        r.curve.segments()) if r.curve else "no Hopf point")
            for r in sec.curves) + "; " + checks)
    return ["models.md"]


def _section_figures(run: ReportRun) -> list[str]:
    from tqdm.auto import tqdm

    from granfric.report.figures import FIGURE_LABELS
    from granfric.report.run_chapters import run_figure

    for label in tqdm(FIGURE_LABELS, desc="figures", disable=not run.progress, leave=False):
        fr = run_figure(label, run.out / "figures", quick=run.quick)
        run.figures[label] = fr
        run.log(f"figure {label}: {fr.seconds:.1f} s")
    return [f"figures/{fr.path.name}" for fr in run.figures.values()]


def _benchmarks(run: ReportRun):
    from granfric.report.run_chapters import read_benchmarks
    return read_benchmarks(run.root / "README.md")


def _section_simulated(run: ReportRun) -> list[str]:
    """The chapters built from the figures' runs: cycles, the figures, the phase diagrams against k*(V)."""
    from granfric.report.run_chapters import cycles_chapter, figures_chapter, validation_chapter

    t0 = time.perf_counter()
    f7 = run.figures.get("f7")
    run.chapter(cycles_chapter(f7, _benchmarks(run), run.figures.get("f12"), quick=run.quick),
                t0 - (f7.seconds if f7 else 0.0))
    if not run.figures:
        return []
    t0 = time.perf_counter()
    own = {lab: OWN_SECTION[lab] for lab in run.figures if lab in OWN_SECTION}
    rest = sum(fr.seconds for lab, fr in run.figures.items() if lab not in own)
    run.chapter(figures_chapter(run.figures, own), t0 - rest)
    t0 = time.perf_counter()
    phase = {lab: fr for lab, fr in run.figures.items() if getattr(fr.result, "phase", None) is not None}
    ch, checks = validation_chapter(phase)
    run.chapter(ch, t0 - sum(fr.seconds for fr in phase.values()))
    for c in checks:
        run.log(f"phase {c.scene} against {c.boundary}: {c.n_wrong}/{c.n_compared} points on the wrong side, "
                f"largest distance {c.max_distance:.4g} N/m (factor {c.max_factor:.4g})")
    return []


def _section_work_precision(run: ReportRun) -> list[str]:
    from granfric.report.run_chapters import cost_chapter
    from granfric.report.work_precision import write_report_section

    t0 = time.perf_counter()
    sec = write_report_section(run.out, run.log, quick=run.quick)
    run.chapter(cost_chapter(sec.rows, (run.out / "work_precision.png").read_bytes(), _benchmarks(run)), t0)
    return sec.files


def _render_notebook(nb, dest: Path) -> None:
    """Write ``nb`` as ``dest`` (.ipynb) and beside it as HTML (nbconvert)."""
    import nbformat
    from nbconvert import HTMLExporter

    atomic_write(dest, nbformat.writes(nb))
    body, _resources = HTMLExporter().from_notebook_node(nb)
    atomic_write(dest.with_suffix(".html"), body)


def _execute(nb, where: Path) -> str:
    """Execute ``nb`` in place; ``"executed in this run"`` or what failed (the notebook keeps its outputs so far)."""
    from nbclient import NotebookClient
    from nbclient.exceptions import CellExecutionError

    try:
        NotebookClient(nb, timeout=600, kernel_name="python3", resources={"metadata": {"path": str(where)}}).execute()
    except CellExecutionError as exc:
        cell = next((i for i, c in enumerate(nb.cells) if c.cell_type == "code"
                     and any(o.get("output_type") == "error" for o in c.get("outputs", []))), None)
        name, value = getattr(exc, "ename", type(exc).__name__), getattr(exc, "evalue", "")
        at = f" in cell {cell + 1}" if cell is not None else ""
        return f"execution failed in this run: {name}{': ' + value if value else ''}{at}"
    return "executed in this run"


def _notebook_section(execute: bool) -> Callable[[ReportRun], list[str]]:
    def section(run: ReportRun) -> list[str]:
        import nbformat

        made = []
        for nb_path in sorted((run.root / "notebooks").glob("*.ipynb")):
            t0 = time.perf_counter()
            nb = nbformat.read(nb_path, as_version=4)
            status = _execute(nb, nb_path.parent) if execute else "not executed in this run"
            _render_notebook(nb, run.out / "notebooks" / nb_path.name)
            made += [f"notebooks/{nb_path.name}", f"notebooks/{nb_path.stem}.html"]
            run.notebooks[f"notebooks/{nb_path.stem}.html"] = status
            run.log(f"notebook {nb_path.name}: rendered, {status.removesuffix(' in this run')} "
                    f"in {time.perf_counter() - t0:.1f} s")
        return made
    return section


#: the chapters of the page, in reading order
CHAPTER_ORDER = ("model", "equations", "stability", "hopf", "models", "cycles", "figures", "validation", "cost",
                 "outputs")


def _steps(figures: bool, notebooks: bool, quick: bool, has_notebooks: bool):
    steps: list[tuple[str, Callable[[ReportRun], list[str]]]] = [
        ("Derivations and the paper's equations", _section_derivations),
        ("Linear stability of the presets", _section_stability),
        ("Hopf normal form", _section_hopf),
        ("Friction laws: the built-in models", _section_models)]
    if figures:
        steps.append(("Figures of the paper", _section_figures))
    steps += [("Cycles, figures and phase diagrams against k*(V)", _section_simulated),
              ("Work-precision of the integrators", _section_work_precision)]
    if has_notebooks:
        steps.append(("Notebooks", _notebook_section(notebooks and not quick)))
    return steps


def _write_html(run: ReportRun, files: list[str], total: float) -> Path:
    import datetime
    import platform

    from granfric.report.html import page
    from granfric.report.run_chapters import outputs_chapter

    t0 = time.perf_counter()
    nbs = [(f, f.removesuffix(".html") + ".ipynb", status) for f, status in run.notebooks.items()]
    exports = [f for f in files if f.startswith("derivations/")]
    md = ["index.md", "equations.md", "stability.md", "hopf.md", "models.md", "work_precision.md"]
    run.chapter(outputs_chapter(run.out, nbs, exports, md), t0)
    when = datetime.datetime.now(datetime.UTC).strftime("%Y-%m-%d %H:%M UTC")
    footer = (f"Built by granfric report{' --quick' if run.quick else ''} on {when} in {total:.1f} s "
              f"(Python {platform.python_version()}, {platform.machine()}). Every number on this page was "
              "computed in that run, except those quoted with the file and date they come from.")
    chapters = [run.chapters[a] for a in CHAPTER_ORDER if a in run.chapters]
    text = page("Dilatancy and friction in sheared granular media: the model of Lacombe, Zapperi & Herrmann "
                "(2000), derived and checked",
                "granfric report" + (" (quick: coarse phase grids, fewer work-precision runs, notebooks not "
                                     "executed)" if run.quick else "") + ". All values SI.", chapters, footer)
    return atomic_write(run.out / "index.html", text)



def build_report(out: str | Path = "report", *, figures: bool = True, notebooks: bool = False, quick: bool = False,
                 progress: bool = True, log=print) -> Path:
    """Build the report into ``out``: ``index.html``, the markdown files and the rest beside them.

    Parameters
    ----------
    out : str or Path
        Output directory (created).
    figures : bool
        Regenerate the paper's figures (and with them the cycles figure and the phase diagrams).
    notebooks : bool
        Execute the notebooks (they are rendered to HTML in any case; not executed when ``quick``).
    quick : bool
        Coarse phase grids, fewer work-precision runs and Hopf-curve points, notebooks not executed.
    progress : bool
        A tqdm progress bar over the sections (and the figures).
    log : callable
        Receives one line per result.

    Returns
    -------
    Path
        ``out/index.md``; ``out/index.html`` lies beside it.

    Raises
    ------
    ParameterError
        When ``out`` is an existing file.
    NotebookError
        After writing everything, when a notebook failed to execute.
    """
    from tqdm.auto import tqdm

    t_start = time.perf_counter()
    run = ReportRun(Path(out), log, quick=quick, progress=progress)
    if run.out.exists() and not run.out.is_dir():
        raise ParameterError(f"out = {str(out)!r} is a file, not a directory")
    run.out.mkdir(parents=True, exist_ok=True)
    steps = _steps(figures, notebooks, quick, (run.root / "notebooks").is_dir())
    for title, fn in tqdm(steps, desc="report", unit="section", disable=not progress):
        t0 = time.perf_counter()
        files = fn(run)
        run.sections.append((title, files, time.perf_counter() - t0))
    made = [f for _t, fs, _s in run.sections for f in fs]
    html_path = _write_html(run, made, time.perf_counter() - t_start)
    log(f"index.html: {html_path.stat().st_size / 1e6:.2f} MB, {len(run.chapters)} sections")
    lines = ["# granfric report", "",
             "Lacombe, Zapperi & Herrmann (2000), on the paper's parameter sets. All values SI.", "",
             "The whole report as one page: [index.html](index.html).", ""]
    for title, files, dt in run.sections:
        if files:
            lines.append(f"## {title} ({dt:.1f} s)")
            lines += [f"- [{f}]({f})" for f in files]
            lines.append("")
    index = atomic_write(run.out / "index.md", "\n".join(lines))
    failed = [f"{name}: {st.removeprefix('execution failed in this run: ')}"
              for name, st in run.notebooks.items() if st.startswith("execution failed")]
    if failed:
        raise NotebookError(f"report written to {index.parent}, but {len(failed)} notebook(s) failed: "
                            + "; ".join(failed))
    return index
