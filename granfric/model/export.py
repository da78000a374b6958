"""The closed forms of any :class:`~granfric.model.spec.Model` as LaTeX, Python source, JSON, or a PDF.

One export for every model file.  Its base is what :mod:`granfric.model.linear`
derives from the model's field: the field itself, steady sliding, the Jacobian
there, the characteristic polynomial, the Hurwitz determinants, k* with inertia
and quasi-static, and the steady friction with its slope (:func:`closed_forms`).
A quantity sympy could not put in closed form is ``null`` in the JSON and left
out with a note in the LaTeX and the Python module.

A model may have an *addition*: more content supplied by a module of
:data:`ADDITION_MODULES`, each asked by ``addition(model)`` whether it has one for
that model (the paper's module :mod:`granfric.model.paper_export` has one for its
model files: the dimensionless form, the paper's equation numbers, its erratum,
its notation).  An addition's entries go under its own key in the JSON, its
sections after the base's in the LaTeX, and its functions after the base's in
the Python module.

Formats (:data:`ALL_FORMATS`), each written as ``<model>_closed_forms.<ext>``:

* ``latex``: a document that ``pdflatex`` compiles, long expressions broken over
  lines (:class:`granfric.model.texlayout.Layout`);
* ``python``: a module of numpy functions that needs numpy only;
* ``json``: every expression as sympy and LaTeX text with its unit;
* ``pdf``: the PDF of the LaTeX, compiled by ``pdflatex`` when it is installed.

``derivations/generate.py`` (``make exports``) writes the text formats
(:data:`FORMATS`) of the paper's model to ``derivations/out/``; a test fails
when the committed files are stale.  Text output is deterministic (no time stamps).
"""
from __future__ import annotations

import importlib
import json
import os
import shutil
import subprocess
import tempfile
from pathlib import Path
from typing import TYPE_CHECKING, Protocol

import sympy as sp

from granfric._io import atomic_write
from granfric.model.catalog import load_model
from granfric.model.errors import GranfricError
from granfric.model.linear import linearize, steady_friction, steady_friction_slope
from granfric.model.spec import Model
from granfric.model.texlayout import Layout, tex

if TYPE_CHECKING:
    from collections.abc import Callable

__all__ = ["ADDITION_MODULES", "ALL_FORMATS", "FORMATS", "FORMAT_VERSION", "Addition", "ExportError", "additions",
           "closed_forms", "compile_pdf", "export", "file_name", "to_json", "to_latex", "to_python"]

#: the formats derivations/generate.py writes and the staleness test checks (text, committed)
FORMATS = ("latex", "python", "json")
#: every format :func:`export` accepts
ALL_FORMATS = (*FORMATS, "pdf")
#: version of the layout of the JSON export and of the generated module
FORMAT_VERSION = 3
#: modules that may add to the export of a model: each has ``addition(model) -> Addition | None``
ADDITION_MODULES = ("granfric.model.paper_export",)

#: how to get a TeX engine, for the error raised when pdflatex is missing
TEX_INSTALL_HINT = "apt-get install texlive-latex-base (Debian/Ubuntu), or any TeX Live or MiKTeX with pdflatex"

#: usable line width of the LaTeX document, in the units of :func:`granfric.model.texlayout.tex_width`
#: (A4, 2 cm margins, 10 pt)
WIDTH = 72.0

PREAMBLE = (
    r"\documentclass[10pt,a4paper]{article}",
    r"\usepackage{amsmath,amssymb}",
    r"\usepackage[margin=2cm]{geometry}",
    r"\allowdisplaybreaks",
    r"\setlength{\parindent}{0pt}",
    r"\setlength{\parskip}{0.6ex plus 0.2ex}",
)


class ExportError(GranfricError, RuntimeError):
    """An export could not be produced (no TeX engine, or pdflatex failed); the message is one line."""


class Addition(Protocol):
    """What a module of :data:`ADDITION_MODULES` adds to the export of a model."""

    #: the JSON key of :meth:`json`
    key: str

    def json(self) -> dict:
        """The entries stored under :attr:`key` in the JSON export."""

    def latex(self) -> list[str]:
        """Lines of LaTeX (sections) placed after the base's in the document body."""

    def python_doc(self) -> list[str]:
        """Paragraphs appended to the generated module's docstring."""

    def python_head(self) -> list[str]:
        """Module-level assignments placed after ``import numpy``."""

    def python_names(self) -> list[str]:
        """The public names the addition defines (for ``__all__``)."""

    def python_body(self) -> list[str]:
        """Source lines (helpers, functions) appended to the module."""


def additions(model: Model) -> list[Addition]:
    """The additions to the export of ``model``, one per module of :data:`ADDITION_MODULES` that has one."""
    found = (importlib.import_module(name).addition(model) for name in ADDITION_MODULES)
    return [a for a in found if a is not None]


# ---------------------------------------------------------------------------------- the base: any model


def closed_forms(model: Model) -> dict[str, object]:
    """Name -> sympy object (expression, list or Matrix), or None where there is no closed form."""
    lin, qs = linearize(model, True), linearize(model, False)
    return {
        "field": list(model.field(True)),
        "steady_state": None if lin.steady is None else [lin.steady[x] for x in model.state_symbols(True)],
        "jacobian": lin.jacobian if lin.steady is not None else None,
        "charpoly": lin.charpoly or None,
        "hurwitz": lin.hurwitz or None,
        "k_star": lin.k_star or None,
        "k_star_quasistatic": qs.k_star or None,
        "steady_friction": steady_friction(model),
        "steady_friction_slope": steady_friction_slope(model),
    }


_TITLES = {
    "field": ("the field (ds/dt, dv/dt, dq/dt)", "state rates"),
    "steady_state": ("steady sliding (s, v, q)", "m, m/s, state units"),
    "jacobian": ("Jacobian at steady sliding", "1/s"),
    "charpoly": ("characteristic polynomial [1, a_1, ..., a_n]", "1/s^j"),
    "hurwitz": ("Hurwitz determinants Delta_1 ... Delta_n", ""),
    "k_star": ("critical stiffness k*, roots of Delta_{n-1} = 0 (with inertia)", "N/m"),
    "k_star_quasistatic": ("critical stiffness k*, quasi-static", "N/m"),
    "steady_friction": ("steady friction F_c(V) = k s*", "N"),
    "steady_friction_slope": ("slope dF_c/dV of the steady friction", "kg/s"),
}


def _items(value) -> list:
    if isinstance(value, sp.MatrixBase):
        return value.tolist()
    return value if isinstance(value, list) else [value]


def file_name(model: Model, fmt: str) -> str:
    """``<model>_closed_forms.<ext>`` (dashes of the model's name as underscores) for a format of :data:`FORMATS`."""
    ext = {"latex": ".tex", "python": ".py", "json": ".json", "pdf": ".pdf"}[fmt]
    return f"{model.name.replace('-', '_')}_closed_forms{ext}"


def to_json(model: Model, extra: list[Addition] | None = None) -> str:
    """Every closed form as text (sympy ``str``) and LaTeX, with its meaning and unit; then the additions.

    ``extra`` defaults to :func:`additions` of ``model``.
    """
    entries = {}
    for name, value in closed_forms(model).items():
        title, unit = _TITLES[name]
        entries[name] = {"description": title, "unit": unit,
                         "sympy": None if value is None else json.loads(json.dumps(_items(value), default=str)),
                         "latex": None if value is None else sp.latex(value)}
    doc = {"format_version": FORMAT_VERSION, "model": model.name, "reference": model.reference,
           "state": ["s", "v", *model.state], "parameters": {p.name: p.unit for p in model.all_parameters},
           "closed_forms": entries}
    for a in additions(model) if extra is None else extra:
        doc[a.key] = a.json()
    return json.dumps(doc, indent=2) + "\n"


def _tex_text(text: str) -> str:
    """Plain text safe in LaTeX (underscores, carets, ampersands escaped)."""
    return text.replace("&", r"\&").replace("_", r"\_").replace("^", r"\^{}")


def _lhs(name: str, model: Model, i: int, j: int = 0, n: int = 1) -> str:
    """The left-hand side of entry ``i`` (row ``i``, column ``j``) of the closed form ``name`` of ``n`` entries."""
    state = [tex(x) for x in model.state_symbols(True)]
    if name == "field":
        return f"\\dot{{{state[i]}}}"
    if name == "steady_state":
        return f"{state[i]}^*"
    if name == "jacobian":
        return f"J_{{{i + 1}{j + 1}}}"
    if name == "charpoly":
        return f"a_{{{i}}}"
    if name == "hurwitz":
        return f"\\Delta_{{{i + 1}}}"
    if name in ("k_star", "k_star_quasistatic"):
        sub = ",".join(x for x in ("" if n == 1 else str(i + 1), "" if name == "k_star" else r"\mathrm{qs}") if x)
        return f"k^*_{{{sub}}}" if sub else "k^*"
    return {"steady_friction": "F_c", "steady_friction_slope": r"\frac{dF_c}{dV}"}[name]


def _display(rows: list[tuple[str, object]]) -> list[str]:
    """An ``align*`` of ``(lhs, expression)`` rows, then ``where ...`` defining the factors it had to name."""
    layout = Layout(WIDTH)
    lines = [r for lhs, e in rows for r in layout.rows(lhs, e)]
    out = [r"\begin{align*}", " \\\\\n".join(lines), r"\end{align*}"]
    aux = layout.aux_rows()
    if aux:
        out += ["where", r"\begin{align*}", " \\\\\n".join(aux), r"\end{align*}"]
    return out


def _rows(name: str, model: Model, value) -> list[tuple[str, object]]:
    if isinstance(value, sp.MatrixBase):
        return [(_lhs(name, model, i, j), value[i, j]) for i in range(value.rows) for j in range(value.cols)]
    items = _items(value)
    first = 1 if name == "charpoly" else 0  # the leading coefficient 1 of the monic polynomial is not shown
    return [(_lhs(name, model, i, n=len(items)), e) for i, e in enumerate(items) if i >= first]


def to_latex(model: Model, extra: list[Addition] | None = None) -> str:
    """A LaTeX document (``pdflatex``-ready) with one display per closed form, then the additions' sections.

    ``extra`` defaults to :func:`additions` of ``model``.
    """
    state = ", ".join(tex(x) for x in model.state_symbols(True))
    lines = [*PREAMBLE, r"\begin{document}", rf"\section*{{Closed forms of the model \texttt{{{model.name}}}}}",
             _tex_text(model.reference) + ".",
             "Derived by sympy from the equations of the model file (granfric.model.linear); none is typed in. "
             f"SI units; the state is $({state})$ with the spring stretch $s = Vt - x$. Long expressions name "
             r"their factors $P_1, P_2, \ldots$, defined below them."]
    for name, value in closed_forms(model).items():
        title, unit = _TITLES[name]
        lines.append(rf"\subsection*{{{_tex_text(title[0].upper() + title[1:])}}}")
        if value is None:
            lines.append("No closed form: sympy could not derive it; granfric evaluates it numerically.")
            continue
        if unit:
            lines.append(f"Unit: {_tex_text(unit)}.")
        lines += _display(_rows(name, model, value))
    for a in additions(model) if extra is None else extra:
        lines += a.latex()
    lines.append(r"\end{document}")
    return "\n".join(lines) + "\n"


def to_python(model: Model, extra: list[Addition] | None = None) -> str:
    """A numpy-only module: one documented function per closed form (an expression or a list), then the
    additions' code.  ``extra`` defaults to :func:`additions` of ``model``."""
    extra = additions(model) if extra is None else extra
    args = ", ".join(p.name for p in model.all_parameters)
    units = ", ".join(f"{p.name} [{p.unit}]" for p in model.all_parameters)
    printer = sp.printing.numpy.NumPyPrinter({"fully_qualified_modules": True})
    names: list[str] = []
    functions: list[str] = []
    for name, value in closed_forms(model).items():
        if value is None or name in ("field", "jacobian", "hurwitz"):
            continue
        title, unit = _TITLES[name]
        body = [printer.doprint(x) for x in _items(value)]
        ret = body[0] if len(body) == 1 and name != "steady_state" else "[" + ", ".join(body) + "]"
        names.append(name)
        functions += ["", "", f"def {name}({args}):", f'    """{title} ({unit})."""', f"    return {ret}"]
    doc = [f'"""Closed forms of the friction model {model.name!r}, generated by granfric from its sympy equations.',
           "", f"{model.reference}", "", f"The functions of the model file take ({units}), SI:",
           "", *(f"    {n}" for n in names)]
    for a in extra:
        doc += ["", *a.python_doc()]
    head = ["import numpy", "", f"FORMAT_VERSION = {FORMAT_VERSION}",
            f"PARAMETERS = {tuple((p.name, p.unit) for p in model.all_parameters)!r}"]
    for a in extra:
        head += a.python_head()
        names += a.python_names()
    out = [*doc, '"""', *head, "", "__all__ = [", *(f"    {n!r}," for n in names), "]", *functions]
    for a in extra:
        out += a.python_body()
    return "\n".join(out).rstrip() + "\n"


# ---------------------------------------------------------------------------------- files and the PDF


def _engine() -> str:
    """Path of pdflatex; :class:`ExportError` saying how to install it when it is missing."""
    engine = shutil.which("pdflatex")
    if engine is None:
        raise ExportError(f"the pdf export needs pdflatex, which is not installed: {TEX_INSTALL_HINT}")
    return engine


def _first_error(log: str) -> str:
    """The first ``! ...`` line of a TeX log, with its line number when given."""
    lines = log.splitlines()
    for i, line in enumerate(lines):
        if line.startswith("!"):
            where = next((x.split(" ", 1)[0] for x in lines[i + 1:i + 8] if x.startswith("l.")), "")
            return f"{line[1:].strip()} ({where})" if where else line[1:].strip()
    return "no error message in the log"


def compile_pdf(tex_path: str | os.PathLike, timeout: float = 120.0) -> Path:
    """Compile ``tex_path`` with pdflatex in a temporary directory; move the PDF next to it atomically.

    Raises
    ------
    ExportError
        When ``pdflatex`` is not on the ``PATH`` (saying how to install it), or when it fails
        (with the first error of its log).
    """
    engine = _engine()
    tex_path = Path(tex_path)
    with tempfile.TemporaryDirectory(prefix="granfric-tex-") as tmp:
        shutil.copyfile(tex_path, Path(tmp) / tex_path.name)
        env = {**os.environ, "SOURCE_DATE_EPOCH": "0", "FORCE_SOURCE_DATE": "1"}
        cmd = [engine, "-interaction=nonstopmode", "-halt-on-error", "-no-shell-escape", tex_path.name]
        try:
            run = subprocess.run(cmd, cwd=tmp, env=env, capture_output=True, timeout=timeout)
        except subprocess.TimeoutExpired:
            raise ExportError(f"pdflatex did not finish {tex_path.name} within {timeout:g} s") from None
        log_path = (Path(tmp) / tex_path.name).with_suffix(".log")
        pdf = (Path(tmp) / tex_path.name).with_suffix(".pdf")
        if run.returncode != 0 or not pdf.exists():
            log = log_path.read_text(errors="replace") if log_path.exists() else ""
            raise ExportError(f"pdflatex failed on {tex_path}: {_first_error(log)}")
        return atomic_write(tex_path.with_suffix(".pdf"), pdf.read_bytes())


_WRITERS: dict[str, Callable[[Model, list[Addition] | None], str]] = {
    "latex": to_latex, "python": to_python, "json": to_json}


def export(fmt: str, outdir: str | os.PathLike, model: Model | str | Path) -> Path:
    """Write the closed forms of ``model`` in format ``fmt`` (one of :data:`ALL_FORMATS`) to ``outdir``.

    Parameters
    ----------
    fmt : str
        ``latex``, ``python``, ``json`` or ``pdf``.
    outdir : path
        Created if missing; the file is ``<model>_closed_forms.<ext>`` (:func:`file_name`).
    model : Model, str or path
        The model, or a built-in model's name or a model file (:func:`granfric.model.catalog.load_model`).

    Returns
    -------
    Path
        The file written (for ``pdf``, the PDF; the ``.tex`` it comes from is written too).

    Raises
    ------
    ValueError
        For an unknown format.
    ExportError
        For ``pdf`` without pdflatex (nothing is written then) or when pdflatex fails.
    """
    if fmt not in ALL_FORMATS:
        raise ValueError(f"unknown export format {fmt!r}; valid formats: {', '.join(ALL_FORMATS)}")
    model = model if isinstance(model, Model) else load_model(model)
    if fmt == "pdf":
        _engine()  # before writing anything
        return compile_pdf(export("latex", outdir, model))
    path = Path(outdir) / file_name(model, fmt)
    path.parent.mkdir(parents=True, exist_ok=True)
    return atomic_write(path, _WRITERS[fmt](model, None))
