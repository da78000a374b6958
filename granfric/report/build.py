"""The main job: a report of derivations, validations and figures.

``granfric report --out report`` (``make demo``) writes, on the paper's default
parameters:

- ``derivations/``: every closed form as LaTeX, Python and JSON;
- ``equations.md``: each printed equation (4)-(14) with ``matches`` / ``erratum``;
- ``stability.md`` / ``stability.json``: the stability summary of every preset;
- ``hopf.md`` and ``hopf_*.png``: criticality along the Hopf curves (normal form);
- ``work_precision.md`` / ``.png``: what accuracy costs for each integrator;
- ``figures/``: every figure of the paper, regenerated from the built-in scenes;
- ``notebooks/``: the notebooks, executed (``--notebooks``);
- ``index.md``: what was produced, with timings.
"""
from __future__ import annotations

import time
from pathlib import Path

from granfric._io import atomic_write, dump_json
from granfric.model.params import PRESETS, preset

__all__ = ["build_report"]


def _md_table(header: list[str], rows: list[list[str]]) -> str:
    out = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    out += ["| " + " | ".join(str(c) for c in r) + " |" for r in rows]
    return "\n".join(out) + "\n"


def _g(x, unit=""):
    return "—" if x is None or x != x else f"{x:.6g} {unit}".strip()


def _section_derivations(out: Path, log) -> list[str]:
    from granfric.model.export import FORMATS, export
    from granfric.model.verify import verify_equations

    files = [export(f, out / "derivations").name for f in FORMATS]
    rows = verify_equations()
    text = "# Printed equations versus derivation\n\n" + _md_table(
        ["equation", "status", "independent check"], [[r["equation"], r["status"], r["check"]] for r in rows])
    atomic_write(out / "equations.md", text)
    log(f"equations: {sum(r['status'] == 'matches' for r in rows)}/{len(rows)} match, "
        f"{sum(r['status'] != 'matches' for r in rows)} erratum")
    return [f"derivations/{f}" for f in files] + ["equations.md"]


def _section_stability(out: Path, log) -> list[str]:
    from granfric.analysis.stability import stability_report

    reports = {name: stability_report(preset(name)) for name in PRESETS}
    atomic_write(out / "stability.json", dump_json(reports))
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
    atomic_write(out / "stability.md", text)
    for row in rows:
        log(f"stability {row[0]:<8} k = {row[1]}, V = {row[2]}: k* = {row[3]} (Eq. 9), {row[4]} (Eq. 10), "
            f"omega = {row[5]}, F_c = {row[6]}, steady sliding {row[8]}, Hopf {row[9]}")
    return ["stability.md", "stability.json"]


def _section_hopf(out: Path, log) -> list[str]:
    """Criticality along the inertial Hopf curves of dry and wet, Bautin points, plots."""
    import numpy as np

    from granfric.analysis.hopf import bautin_points, hopf_curve
    from granfric.report.plots import hopf_curve_plot

    lines = ["# Hopf normal form along the inertial Hopf curve k*(V)", "",
             "First Lyapunov coefficient l1 (sign: - supercritical, + subcritical), V from 1e-8 to 1 m/s.",
             "Only the sign of l1 is portable between tools (normalisation in granfric/_normal_form.py).", ""]
    files = []
    for name in ("dry", "wet"):
        p = preset(name)
        curve = hopf_curve(p, np.geomspace(1e-8, 1.0, 2000))
        bautin = bautin_points(p, 1e-8, 1.0)
        lines.append(f"## {name}\n")
        lines.append(_md_table(["V from (m/s)", "V to (m/s)", "criticality"],
                               [[f"{lo:.5g}", f"{hi:.5g}", lab] for lo, hi, lab in curve.segments()]))
        lines.append(_md_table(["Bautin V (m/s)", "k* (N/m)", "omega (rad/s)", "l2"],
                               [[f"{b.V:.10g}", f"{b.k_star:.8g}", f"{b.omega:.6g}", f"{b.l2:.4g}"]
                                for b in bautin]) if bautin else "no Bautin point\n")
        atomic_write(out / f"hopf_{name}.png", hopf_curve_plot(curve, bautin, "x.png", f"Hopf curve, preset {name}"))
        lines.append(f"![k*(V) coloured by criticality](hopf_{name}.png)\n")
        files.append(f"hopf_{name}.png")
        log(f"hopf {name}: " + "; ".join(f"{lab} on [{lo:.3g}, {hi:.3g}] m/s" for lo, hi, lab in curve.segments())
            + f"; {len(bautin)} Bautin point(s)")
    atomic_write(out / "hopf.md", "\n".join(lines))
    return ["hopf.md", *files]


def _section_work_precision(out: Path, log) -> list[str]:
    from granfric.report.work_precision import write_report_section

    return write_report_section(out, log)


def _section_figures(out: Path, log, progress: bool) -> list[str]:
    from tqdm.auto import tqdm

    from granfric.report.figures import FIGURE_LABELS, make_figure

    made = []
    for label in tqdm(FIGURE_LABELS, desc="figures", disable=not progress):
        t0 = time.perf_counter()
        path = make_figure(label, out / "figures")
        made.append(f"figures/{Path(path).name}")
        log(f"figure {label}: {time.perf_counter() - t0:.1f} s")
    return made


def _section_notebooks(out: Path, log, root: Path) -> list[str]:
    import nbformat
    from nbclient import NotebookClient

    made = []
    for nb_path in sorted((root / "notebooks").glob("*.ipynb")):
        t0 = time.perf_counter()
        nb = nbformat.read(nb_path, as_version=4)
        NotebookClient(nb, timeout=600, kernel_name="python3",
                       resources={"metadata": {"path": str(nb_path.parent)}}).execute()
        dest = out / "notebooks" / nb_path.name
        atomic_write(dest, nbformat.writes(nb))
        made.append(f"notebooks/{nb_path.name}")
        log(f"notebook {nb_path.name}: executed in {time.perf_counter() - t0:.1f} s")
    return made


def build_report(out: str | Path = "report", *, figures: bool = True, notebooks: bool = False,
                 progress: bool = True, log=print) -> Path:
    """Build the report into ``out`` and return the path of its ``index.md``."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    root = Path(__file__).resolve().parents[2]
    sections: list[tuple[str, list[str], float]] = []

    def run(title, fn, *a):
        t0 = time.perf_counter()
        files = fn(out, log, *a)
        sections.append((title, files, time.perf_counter() - t0))

    run("Derivations and the paper's equations", _section_derivations)
    run("Linear stability of the presets", _section_stability)
    run("Hopf normal form", _section_hopf)
    run("Work-precision of the integrators", _section_work_precision)
    if figures:
        run("Figures of the paper", _section_figures, progress)
    if notebooks and (root / "notebooks").is_dir():
        run("Notebooks", _section_notebooks, root)
    lines = ["# granfric report", "",
             "Lacombe, Zapperi & Herrmann (2000), on the paper's parameter sets. All values SI.", ""]
    for title, files, dt in sections:
        lines.append(f"## {title} ({dt:.1f} s)")
        lines += [f"- [{f}]({f})" for f in files]
        lines.append("")
    return atomic_write(out / "index.md", "\n".join(lines))
