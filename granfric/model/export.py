"""Export every derived closed form as LaTeX, Python source, JSON, or a PDF compiled from the LaTeX.

The exports are generated from :func:`granfric.model.derivation.derive` and
:func:`granfric.model.equations.dimensionless_field`:

* ``latex``: ``closed_forms.tex``, a document in the paper's notation that
  ``pdflatex`` compiles (:mod:`granfric.model.export_tex`);
* ``python``: ``closed_forms.py``, a module of numpy functions that needs
  numpy only (:mod:`granfric.model.export_py`);
* ``json``: ``closed_forms.json``, every expression as sympy and LaTeX text
  with its unit and equation number (:func:`to_json`);
* ``pdf``: ``closed_forms.pdf`` next to ``closed_forms.tex``, compiled by
  ``pdflatex`` when it is installed.

``derivations/generate.py`` writes the text formats (:data:`FORMATS`) to
``derivations/out/`` and a test fails when the committed files are stale; the
PDF is extra (:data:`ALL_FORMATS`).  Text output is deterministic (no time stamps).
"""
from __future__ import annotations

import json
import os
import shutil
import subprocess
import tempfile
from pathlib import Path

import sympy as sp

from granfric._io import atomic_write
from granfric.model.equations import TILDE_STATE, dimensionless_field, state_symbols
from granfric.model.errors import GranfricError
from granfric.model.export_catalog import ARGUMENTS, QUANTITIES, VARIANTS, closed_forms, reference, unit_of
from granfric.model.export_py import FORMAT_VERSION, function_name, to_python
from granfric.model.export_tex import fd_check_eq12, to_latex
from granfric.model.paper import ERRATA
from granfric.model.texlayout import tex

__all__ = ["ALL_FORMATS", "FORMATS", "FORMAT_VERSION", "VARIANTS", "ExportError", "closed_forms", "compile_pdf",
           "export", "to_json", "to_latex", "to_python"]

#: the formats derivations/generate.py writes and the staleness test checks (text, committed)
FORMATS = ("latex", "python", "json")
#: every format :func:`export` accepts
ALL_FORMATS = (*FORMATS, "pdf")

#: how to get a TeX engine, for the error raised when pdflatex is missing
TEX_INSTALL_HINT = "apt-get install texlive-latex-base (Debian/Ubuntu), or any TeX Live or MiKTeX with pdflatex"


class ExportError(GranfricError, RuntimeError):
    """An export could not be produced (no TeX engine, or pdflatex failed); the message is one line."""


def _as_text(value, fmt):
    """``fmt`` applied to a scalar, element-wise to a tuple (list) and a matrix (nested list)."""
    if isinstance(value, sp.MatrixBase):
        return [[fmt(e) for e in row] for row in value.tolist()]
    if isinstance(value, (tuple, list)):
        return [fmt(e) for e in value]
    return fmt(value)


def _quantity_json(name: str, var, value) -> dict:
    kind, number = reference(name, var)
    return {"description": QUANTITIES[name].description, "symbol": QUANTITIES[name].symbol,
            "unit": unit_of(name, var), "equation": f"Eq. ({number})" if kind == "printed" else None,
            "reference": kind if number is None else f"{kind}: Eq. ({number})",
            "python": function_name(name, var), "sympy": _as_text(value, str), "latex": _as_text(value, tex)}


def to_json() -> str:
    """JSON text of every closed form: ``format_version``, arguments with units, errata, variants."""
    dimensionless = {"equation": "Eqs. (4)-(6)", "state": [str(s) for s in TILDE_STATE],
                     "sympy": [str(e) for e in dimensionless_field(False)],
                     "latex": [tex(e) for e in dimensionless_field(False)]}
    out: dict = {"format_version": FORMAT_VERSION, "generator": "derivations/generate.py (granfric)",
                 "arguments": [name for name, _ in ARGUMENTS], "units": dict(ARGUMENTS),
                 "errata": ERRATA, "erratum_checks": {"Eq. (12)": fd_check_eq12("dry")},
                 "dimensionless": dimensionless, "variants": {}}
    for var in VARIANTS:
        quantities = {name: _quantity_json(name, var, value) for name, value in var.derivation().items()}
        out["variants"][var.key] = {"title": var.title, "inertia": var.inertia,
                                    "stress_coupled": var.stress_coupled,
                                    "state": [str(s) for s in state_symbols(var.inertia)], "quantities": quantities}
    return json.dumps(out, indent=1) + "\n"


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


_WRITERS = {"latex": ("closed_forms.tex", to_latex), "python": ("closed_forms.py", to_python),
            "json": ("closed_forms.json", to_json)}


def export(fmt: str, outdir: str | os.PathLike) -> Path:
    """Write the closed forms in format ``fmt`` (one of :data:`ALL_FORMATS`) to ``outdir``.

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
    if fmt == "pdf":
        _engine()  # before writing anything
        return compile_pdf(export("latex", outdir))
    fname, writer = _WRITERS[fmt]
    return atomic_write(Path(outdir) / fname, writer())
