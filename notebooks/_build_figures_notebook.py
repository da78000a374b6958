#!/usr/bin/env python3
"""Build notebooks/figures.ipynb (run: python notebooks/_build_figures_notebook.py).

The notebook is generated so that its source is reviewable here; it is executed
by the tests (tests/report/test_notebooks.py) and by the report.  It is committed
without outputs.  Budget: well under a minute of execution on a loaded machine,
so it runs a representative subset of the figures in full, one phase diagram on
a coarser grid, and lists the others with their notes.
"""
from pathlib import Path

import nbformat as nbf

md, code = nbf.v4.new_markdown_cell, nbf.v4.new_code_cell

#: figures run in full here: the quick ones (a few seconds together)
FULL = (
    ("f1", "Force against velocity during a slip: the hysteretic loop the model was fitted to."),
    ("f2", "The stick-slip cycle of the dry set: spring elongation, position, velocity, dilatancy."),
    ("f3", "Slider velocity during a slip for several drive velocities near the transition."),
    ("f4", "Larger drive velocity and stiffness: evolution to steady sliding."),
    ("f5", "High drive velocity: inertial oscillations whose amplitude depends on the perturbation."),
    ("f6", "Drive-velocity steps: the friction overshoots, then relaxes (rate-and-state behaviour)."),
    ("f9", "Wet set on the line beta = nu R/eta (Eq. 13): steady sliding, friction independent of V."),
    ("f10", "Wet set with beta > nu R/eta at V = 2 um/s: steady sliding."),
    ("frelax", "Stress-coupled dilatancy (Eq. 7): the plate is stopped with the stress held."),
)

cells = [
    md("# The paper's figures, regenerated from granfric's built-in scenes\n\n"
       "Every figure of Lacombe, Zapperi & Herrmann (2000) is a built-in *scene*: a TOML file in "
       "`granfric/scenes/` (named after the figure's LaTeX label, `f1` ... `f12`, `frelax`) giving the "
       "parameters, drive, initial state, effects, duration and plot. A caption rarely fixes everything "
       "(a drive velocity, the perturbation sizes, step times, a grid range): what it left open, and how "
       "granfric chose it, is written in the scene's `notes`, printed above each figure below.\n\n"
       "To stay fast (well under a minute) this notebook runs the quick figures in full, one phase diagram "
       "(`f12`) on a coarser grid **(shortened, see below)**, and lists the expensive ones (`f7`, `f8`, `f11`) "
       "with their notes. `make demo` regenerates every figure at full size into `report/figures/`; "
       "`granfric simulate f7 --plot f7.png` runs one from the command line."),
    code("import time\n_t_start = time.perf_counter()\n"
         "import textwrap, warnings\n"
         "warnings.filterwarnings('ignore', message='IProgress not found')  # tqdm without ipywidgets\n"
         "from IPython.display import Image, display\n"
         "from granfric.report.figures import FIGURE_LABELS, plot_scene\n"
         "from granfric.report.plots import figure_bytes\n"
         "from granfric.scenes.scene import builtin_scenes, load_scene, run_scene\n\n\n"
         "def show(fig):\n"
         "    \"\"\"Display a matplotlib figure as a PNG (works on any backend) and close it.\"\"\"\n"
         "    display(Image(figure_bytes(fig, 'png', close=True)))\n\n\n"
         "def describe(scene):\n"
         "    print(f'{scene.figure}: {scene.description}')\n"
         "    print('What the caption left open, and the choices made (the scene notes):')\n"
         "    print(textwrap.indent(textwrap.dedent(scene.notes).strip(), '    '))\n\n\n"
         "def figure(label, overrides=None):\n"
         "    \"\"\"Run the built-in scene `label` (with `overrides`, if any), draw it and summarise it.\"\"\"\n"
         "    scene = load_scene(label)\n"
         "    describe(scene)\n"
         "    if overrides:\n"
         "        print(f'Shortened in this notebook: {overrides}')\n"
         "    result = run_scene(scene, overrides, progress=False)\n"
         "    show(plot_scene(result))\n"
         "    s = result.summary\n"
         "    if s:\n"
         "        period = f\", period {s.period:.4g} s\" if s.period else ''\n"
         "        print(f\"regime: {s.regime}{period}\")\n"
         "    for note in result.notes:\n"
         "        print('note:', note)\n"
         "    print(f'{len(result.runs) or 1} run(s), method {result.method}, {result.wall_time:.2f} s')\n"
         "    return result"),
    md("## The built-in scenes\n\nOne per figure; the printed figure numbers differ from the LaTeX labels "
       "(`f7` is the amplitude-versus-V figure printed last, `f11` and `f12` are the phase diagrams)."),
    code(f"FULL = {tuple(label for label, _ in FULL)!r}\n"
         "SHORTENED = {'f12': {'phase.n_v': 6, 'phase.n_k': 6}}\n"
         "LISTED = [lab for lab in FIGURE_LABELS if lab not in FULL and lab not in SHORTENED]\n"
         "for name, description, label in builtin_scenes():\n"
         "    how = 'in full' if name in FULL else 'shortened' if name in SHORTENED else 'listed'\n"
         "    print(f'{name:7s} {how:10s} {description}')"),
]

for label, why in FULL:
    cells += [md(f"## `{label}`\n\n{why}"), code(f"_ = figure({label!r})")]

cells += [
    md("## `f12`, on a coarser grid\n\n"
       "The dry (fitted) phase diagram in the (V, k) plane with the analytic critical stiffness of Eqs. (9) "
       "and (10) drawn over the simulated points. The built-in scene uses a 12 x 12 grid (about 3e8 RK4 "
       "steps); here the grid is **6 x 6** (`phase.n_v`, `phase.n_k` overridden), enough to see the "
       "stick-slip zone at low V and k, the steady zone, and the inertial zone at high V."),
    code("_ = figure('f12', SHORTENED['f12'])"),
    md("## Listed only: the expensive figures\n\n"
       "Each of these takes from several seconds to tens of seconds (`f7`: 26 runs of 400 s; `f8`: wet "
       "stick-slip over 8000 s; `f11`: a wet phase diagram). Their notes say what the caption left open:"),
    code("for label in LISTED:\n"
         "    scene = load_scene(label)\n"
         "    describe(scene)\n"
         "    print()"),
    code("print(f'notebook executed in {time.perf_counter() - _t_start:.1f} s')"),
]

nb = nbf.v4.new_notebook(cells=cells, metadata={"kernelspec": {"name": "python3", "display_name": "Python 3",
                                                               "language": "python"}})
out = Path(__file__).with_name("figures.ipynb")
nbf.write(nb, out)
print(out)
